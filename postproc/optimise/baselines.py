"""A part of the last stage of ``optimise`` (docs/method.md §6): the baselines of the report, on
the same robot, path, constraints and branch as the plan:
greedy point by point, the best constant γ per segment (a simple post) and minimum joint motion
(what Descartes-style planners and RoboDK optimise).  Their κ is evaluated exactly (LAPACK) at
their poses; their joint values are the IK solution of the plan's branch (not unwrapped).

``segment_paths`` solves them on one segment (``lastpass`` calls it while it reads the segment's
candidates for the γ map too), ``from_paths`` evaluates the poses of the whole path."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from postproc.optimise import baseline_paths, turns
from postproc.optimise.exact import exact_at
from postproc.optimise.plan import Baseline
from postproc.optimise.problem import Problem
from postproc.optimise.store import CandidateStore

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
#: the baselines, in the report's order
NAMES: tuple[str, ...] = ("greedy", "constant", "min_motion")


def segment_paths(
    problem: Problem, store: CandidateStore, off: int, b: int, lo: int, hi: int
) -> tuple[I64, ...]:
    """The grid paths ``(L,)`` of the ``NAMES`` baselines on the segment of CL points lo..hi on
    branch b, read from ``store`` at indices less ``off`` (a window's first point; 0 for the
    whole store); −1 where a baseline has no feasible pose."""
    k = store.kappa(b, lo - off, hi - off)
    m = store.masks(b, lo - off, hi - off)
    D = problem.D
    return (
        baseline_paths.greedy(k, m, D),
        baseline_paths.best_constant(k, m, D),
        baseline_paths.min_motion(motion_blocks(problem, store, off, b, lo, hi), D),
    )


def from_paths(problem: Problem, paths: dict[str, I64], plan_branch: I64) -> dict[str, Baseline]:
    """The ``Baseline`` of each grid path ``paths[name] (N,)`` (−1: none): exact joint values on
    ``plan_branch (N,)`` and κ at those poses."""
    n = problem.n
    out = {}
    for name, pth in paths.items():
        ok = pth >= 0
        gamma = np.where(ok, problem.grid[np.maximum(pth, 0)], np.nan)
        q = np.full((n, 6), np.nan)
        kap = np.full(n, np.nan)
        if ok.any():
            pts = np.flatnonzero(ok)
            qa = turns.branch_ik(problem, gamma[pts], plan_branch[pts], pts)
            q[ok] = qa
            kap[ok], _ = exact_at(problem, qa, gamma[pts], pts)
        out[name] = Baseline(name=name, gamma=gamma, q=q, kappa=kap, feasible=ok)
    return out


def motion_blocks(
    problem: Problem, store: CandidateStore, off: int, b: int, lo: int, hi: int
) -> Iterator[tuple[NDArray[np.float32], NDArray[np.bool_]]]:
    """Transition costs of the min-motion baseline on CL points lo..hi, block by block (``store``
    read at indices less ``off``): joint values from the store's cache when the evaluation kept
    them, else from the IK again (one arm only)."""
    cache = store.q_cache[b // 2] if store.share_masks else None
    weights = 1.0 / (problem.cell.robot.qd_max * problem.cell.constraints.joint_speed_fraction)
    q_last: NDArray[np.floating] | None = None
    step = 128 if cache is not None else problem.block
    for blo in range(lo, hi, step):
        bhi = min(hi, blo + step)
        q: NDArray[np.floating]
        if cache is not None:
            q = cache[:, blo - off : bhi - off]
        else:
            q = problem.ik(blo, bhi, arm=b // 2)[0][b]  # (6, P, M)
        prev = np.concatenate([q[:, :1] if q_last is None else q_last, q[:, :-1]], axis=1)
        q_last = q[:, -1:]
        masks = store.masks(b, blo - off, bhi - off)
        cost = baseline_paths.motion_cost(prev, q, weights, problem.kp.wide, masks, problem.D)
        yield cost, store.feasible(b, blo - off, bhi - off)
