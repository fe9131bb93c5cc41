"""A part of the last stage of ``optimise`` (docs/method.md §6): the baselines of the report, on
the same robot, path, constraints and branch as the plan:
greedy point by point, the best constant γ per segment (a simple post) and minimum joint motion
(what Descartes-style planners and RoboDK optimise).  Their κ is evaluated exactly (LAPACK) at
their poses; their joint values are the IK solution of the plan's branch (not unwrapped)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import NDArray

from postproc.optimise import dp
from postproc.optimise.exact import exact_kappa
from postproc.optimise.plan import Baseline
from postproc.optimise.problem import Problem, Progress, Timings, report
from postproc.optimise.store import CandidateStore
from postproc.robot import kinematics

F64 = NDArray[np.float64]


def baselines(
    problem: Problem,
    store: CandidateStore,
    segs: tuple[tuple[int, int], ...] | list[tuple[int, int]],
    br: NDArray[np.int64],
    plan_branch: NDArray[np.int64],
    *,
    timings: Timings | None = None,
    progress: Progress | None = None,
) -> dict[str, Baseline]:
    """The three baselines on the programme's segments ``segs`` with the branch ``br (S,)`` of
    each; their joint values on ``plan_branch (N,)``; ``progress("baselines", done, total)`` per
    segment."""
    t0 = time.perf_counter()
    n = problem.n
    D = problem.D
    paths = {name: np.full(n, -1, dtype=np.int64) for name in ("greedy", "constant", "min_motion")}

    def one(si: int) -> tuple[int, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
        lo, hi = segs[si]
        b = int(br[si])
        k = store.kappa(b, lo, hi)
        m = store.masks(b, lo, hi)
        return (
            si,
            dp.greedy(k, m, D),
            dp.best_constant(k, m, D),
            dp.min_motion(motion_blocks(problem, store, b, lo, hi), D),
        )

    # a segment sharing its first point with the one before (a reconfiguration point) starts
    # there in its departure state: the rows keep the arrival of the segment before
    ov = [0] + [int(segs[i][0] < segs[i - 1][1]) for i in range(1, len(segs))]
    with ThreadPoolExecutor(max_workers=problem.threads) as pool:
        for done, (si, g, c, mm) in enumerate(pool.map(one, range(len(segs)))):
            lo, hi = segs[si]
            o = ov[si]
            paths["greedy"][lo + o : hi] = g[o:]
            paths["constant"][lo + o : hi] = c[o:]
            paths["min_motion"][lo + o : hi] = mm[o:]
            report(progress, "baselines", done + 1, len(segs))
    out = {}
    for name, pth in paths.items():
        ok = pth >= 0
        gamma = np.where(ok, problem.grid[np.maximum(pth, 0)], np.nan)
        q = np.full((n, 6), np.nan)
        kap = np.full(n, np.nan)
        if ok.any():
            gam = np.asarray(np.where(ok, gamma, 0.0), dtype=float)
            T, Tf = problem.poses_at(gam)
            qa = kinematics.ik(problem.cell.robot, Tf[ok])[np.arange(int(ok.sum())), plan_branch[ok]]
            q[ok] = qa
            kap[ok], _ = exact_kappa(problem, qa, T[ok])
        out[name] = Baseline(name=name, gamma=gamma, q=q, kappa=kap, feasible=ok)
    if timings is not None:
        timings.tick("baselines", t0)
    return out


def motion_blocks(
    problem: Problem, store: CandidateStore, b: int, lo: int, hi: int
) -> Iterator[tuple[NDArray[np.float32], NDArray[np.bool_]]]:
    """Transition costs of the min-motion baseline block by block: joint values from the store's
    cache when the evaluation kept them, else from the IK again (one arm only)."""
    cache = store.q_cache[b // 2] if store.share_masks else None
    weights = 1.0 / (problem.cell.robot.qd_max * problem.cell.constraints.joint_speed_fraction)
    q_last: NDArray[np.floating] | None = None
    step = 128 if cache is not None else problem.block
    for blo in range(lo, hi, step):
        bhi = min(hi, blo + step)
        q: NDArray[np.floating]
        q = cache[:, blo:bhi] if cache is not None else problem.ik(blo, bhi, arm=b // 2)[0][b]  # (6, P, M)
        prev = np.concatenate([q[:, :1] if q_last is None else q_last, q[:, :-1]], axis=1)
        q_last = q[:, -1:]
        cost = dp.motion_cost(prev, q, weights, problem.kp.wide, store.masks(b, blo, bhi), problem.D)
        yield cost, store.feasible(b, blo, bhi)
