"""The second stage of ``optimise``: every candidate (CL point × γ × IK branch) evaluated into a
``CandidateStore`` (docs/method.md §5.2).

``evaluate(problem) -> CandidateStore``: κ, reasons and joint-step masks, block by block on
``problem.threads`` worker threads (numpy releases the GIL in its loops); joint values are kept only
for the block being evaluated (and, while they fit, in the store's cache for the baselines).
``forbid_unsafe_retracts(problem, store)`` then marks the γ whose retract through the clear height
is not feasible at the points that must retract (docs/method.md §8).
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.optimise import dp, kernel, transitions
from postproc.optimise.plan import Reason
from postproc.optimise.problem import Problem, Progress, Timings, report
from postproc.optimise.store import CandidateStore


@dataclass(frozen=True)
class BlockOutcome:
    """One evaluated block of points lo..hi: the kernel's result, the masks per branch that has
    any (for shared wrist twins the even branch's only), ``feasible (8,)`` whether each branch is
    feasible somewhere in the block, the float32 joint values ``(6, P, M)`` per arm whose even
    branch got masks, and the kernel's seconds per sub-stage."""

    lo: int
    hi: int
    result: kernel.BlockResult
    masks: dict[int, NDArray[np.unsignedinteger]]
    feasible: NDArray[np.bool_]
    q32: dict[int, NDArray[np.float32]]
    timing: dict[str, float]


def evaluate_block(problem: Problem, lo: int, hi: int) -> BlockOutcome:
    """One block of points, with the point before it (if in the same segment) for the masks."""
    timing: dict[str, float] = {}
    ext = lo > 0 and problem.seg[lo] == problem.seg[lo - 1]
    start = lo - 1 if ext else lo
    # The wrist-flipped twin (A4 + π, −A5, A6 − π) has the same joint steps when A4 and A6 are
    # compared modulo 2π (wide): one mask per arm solution then (the store shares it), and the
    # twins' joint values are not needed (masks and the store's cache use the even branch).
    share = problem.share_masks
    res = problem.evaluate_block(start, hi, timing=timing)
    t0 = time.perf_counter()
    off = lo - start
    q = res.q  # (8, 6, P(+1), M)
    masks: dict[int, NDArray[np.unsignedinteger]] = {}
    q32: dict[int, NDArray[np.float32]] = {}  # arm -> float32 joint values of its even branch
    feas = (res.reason[:, off:] == Reason.FEASIBLE).reshape(8, -1).any(axis=1)
    for b in range(8):
        if share:
            if b % 2 == 1 or not (feas[b] or feas[b + 1]):
                continue
        elif not feas[b]:
            continue
        # float32 once per branch (the masks compare in float32; the store's cache keeps it)
        qb = q[b].astype(np.float32)
        prev = qb[:, :-1] if ext else np.concatenate([qb[:, :1], qb[:, :-1]], axis=1)
        masks[b] = dp.step_masks(prev, qb[:, off:], problem.lim[lo:hi], problem.kp.wide, problem.D)
        if b % 2 == 0:
            q32[b // 2] = qb[:, off:]
    timing["masks"] = time.perf_counter() - t0
    return BlockOutcome(lo, hi, res.sliced(off), masks, feas, q32, timing)


def evaluate(
    problem: Problem, timings: Timings | None = None, progress: Progress | None = None
) -> CandidateStore:
    """κ, reasons and transition masks of every candidate (see the module docstring); calls
    ``progress("evaluate", done, total)`` per block."""
    store = CandidateStore(problem.n, problem.M, problem.mask_dtype, problem.share_masks)
    blocks = list(problem.blocks())
    with ThreadPoolExecutor(max_workers=problem.threads) as pool:
        for done, out in enumerate(pool.map(lambda b: evaluate_block(problem, *b), blocks)):
            res = out.result
            store.put(out.lo, out.hi, res.reason, res.arm_kappa, out.masks, out.q32, out.feasible)
            if timings is not None:
                for k, v in out.timing.items():
                    timings.add(k, v)
            report(progress, "evaluate", done + 1, len(blocks))
    return store


def forbid_unsafe_retracts(problem: Problem, store: CandidateStore, timings: Timings | None = None) -> None:
    """Only γ whose retract through the clear height is feasible stay feasible at the points that
    always retract (``transitions.retract_points``); the reason says why (docs/method.md §8)."""
    t0 = time.perf_counter()
    points = transitions.retract_points(problem.toolpath)
    reasons = transitions.retract_reasons(
        problem.kp, problem.cell, problem.poses, problem.R0, problem.p, problem.cos_sin, points
    )
    for j, why in reasons.items():
        store.forbid(j, why)
    if timings is not None:
        timings.tick("transitions", t0)
