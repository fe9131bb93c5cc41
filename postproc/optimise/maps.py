"""The γ map of a plan (docs/method.md §6): κ and the reason code of every γ at every CL point, on
the branch the plan uses there, with "joint step" where a pose is feasible but not reachable."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from postproc.optimise.plan import Reason
from postproc.optimise.store import CandidateStore

#: points per read of the store (a ``WindowedStore`` evaluates a chunk outside its windows again)
CHUNK = 4096


def gamma_map(
    store: CandidateStore, branch: NDArray[np.int64], reach: NDArray[np.bool_]
) -> tuple[NDArray[np.float32], NDArray[np.uint8]]:
    """The γ map of ``branch (N,)``: κ ``(N, M)`` float32 (NaN where infeasible) and reason codes
    ``(N, M)``, with "joint step" where a pose is feasible but not reachable (``reach (N, M)``)."""
    n = branch.size
    map_kappa = np.empty((n, store.M), dtype=np.float32)
    starts = np.flatnonzero(np.r_[True, np.diff(branch) != 0]) if n else np.zeros(0, dtype=np.int64)
    map_reason = np.empty((n, store.M), dtype=np.uint8)
    for lo, hi in zip(starts.tolist(), [*starts[1:].tolist(), n], strict=True):
        for a in range(lo, hi, CHUNK):  # in chunks: a windowed store evaluates them again
            z = min(hi, a + CHUNK)
            b = int(branch[lo])
            map_kappa[a:z] = store.kappa(b, a, z)
            map_reason[a:z] = store.reasons(a, z)[b]
    map_reason[(map_reason == Reason.FEASIBLE) & ~reach] = Reason.JOINT_STEP
    return map_kappa, map_reason
