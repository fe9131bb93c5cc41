"""The γ map of a plan (docs/method.md §6): κ and the reason code of every γ at every CL point, on
the branch the plan uses there, with "joint step" where a pose is feasible but not reachable."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from postproc.optimise.plan import Reason
from postproc.optimise.store import CandidateStore


def gamma_map(
    store: CandidateStore, branch: NDArray[np.int64], reach: NDArray[np.bool_]
) -> tuple[NDArray[np.float32], NDArray[np.uint8]]:
    """The γ map of ``branch (N,)``: κ ``(N, M)`` float32 (NaN where infeasible) and reason codes
    ``(N, M)``, with "joint step" where a pose is feasible but not reachable (``reach (N, M)``)."""
    n = branch.size
    map_kappa = np.empty((n, store.M), dtype=np.float32)
    starts = np.flatnonzero(np.r_[True, np.diff(branch) != 0]) if n else np.zeros(0, dtype=np.int64)
    for lo, hi in zip(starts.tolist(), [*starts[1:].tolist(), n], strict=True):
        map_kappa[lo:hi] = store.kappa(int(branch[lo]), lo, hi)
    map_reason = store.reason[branch, np.arange(n)]  # (N, M) copy
    map_reason[(map_reason == Reason.FEASIBLE) & ~reach] = Reason.JOINT_STEP
    return map_kappa, map_reason
