"""The last read of the candidates (docs/method.md §5.5, §6): segment by segment in path order,
the γ map's rows of the plan's branch and the baselines' programmes, so that each segment's
candidates are read once (a ``WindowedStore`` evaluates each segment once here, on the worker
threads, instead of once for the map and once more for the baselines). A windowed run's segments
whose ``summary.SegmentSummary`` ``choose`` kept (taken when it read them for the programme) are
not read at all: their map pieces and baseline paths come from there.

``last_pass(problem, store, choice, final) -> LastPass``: the γ map (``maps.GammaMap``, folded
chunk by chunk as the segments arrive: κ and reason codes of the plan's branch, "joint step"
where a pose is feasible but not reachable along the final paths) and the ``Baseline`` of each
of ``baselines.NAMES``."""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.optimise import baselines as base_mod
from postproc.optimise import heap, maps
from postproc.optimise.choose import Choice, FinalPaths
from postproc.optimise.plan import Baseline, GammaMap, Reason
from postproc.optimise.problem import Problem, Progress, Timings, report
from postproc.optimise.store import CandidateStore
from postproc.optimise.summary import Summaries

I64 = NDArray[np.int64]


@dataclass(frozen=True)
class LastPass:
    """The γ map of the plan's branch of each point, and the baselines by name."""

    gamma_map: GammaMap
    baselines: dict[str, Baseline]


@dataclass(frozen=True)
class _Segment:
    """What one segment gives: the baselines' grid paths over its points ``lo..hi``, and the
    map's pieces of its own points ``a..hi`` (``a = lo + 1`` where it shares its first point with
    the segment before, whose row that point is)."""

    lo: int
    a: int
    hi: int
    paths: tuple[NDArray[np.signedinteger], ...]
    pieces: list[maps.Piece]


def last_pass(
    problem: Problem,
    store: CandidateStore,
    choice: Choice,
    final: FinalPaths,
    plan_branch: I64,
    *,
    timings: Timings | None = None,
    progress: Progress | None = None,
    summaries: Summaries | None = None,
) -> LastPass:
    """See the module docstring; ``plan_branch (N,)`` the plan's branch per point (the baselines'
    joint values are on it); ``progress("baselines", done, total)`` per segment; ``summaries``
    those ``choose`` kept (a windowed run)."""
    t0 = time.perf_counter()
    segs, br = choice.segs, choice.branch
    n, M = problem.n, problem.M
    paths = {name: np.full(n, -1, dtype=np.int64) for name in base_mod.NAMES}

    def one(si: int) -> _Segment:
        lo, hi = segs[si]
        b = int(br[si])
        # a segment sharing its first point with the one before (a reconfiguration point) starts
        # there in its departure state: the rows keep the arrival of the segment before
        a = lo + int(si > 0 and lo < segs[si - 1][1])
        kept = None if summaries is None else summaries.get(lo, hi, b)
        if kept is not None:  # taken when ``choose`` read the segment: not read again
            return _Segment(lo, a, hi, kept.paths, kept.pieces(n, first=a == lo))
        # read once (not cached), and only the plan's arm: a windowed store evaluates that alone
        off, w = store.window(lo, hi, q_arm=b // 2, keep=False, arm_only=True)
        got = base_mod.segment_paths(problem, w, off, b, lo, hi)
        kap = w.kappa(b, a - off, hi - off)  # (L, M), NaN where infeasible
        rea = w.reasons(a - off, hi - off)[b]
        step = (rea == Reason.FEASIBLE) & ~final.reach_rows(a, hi)
        rc = np.where(step, np.uint8(Reason.JOINT_STEP), rea)
        return _Segment(lo, a, hi, got, [maps.map_piece(n, M, a, kap, rc)])

    def pieces(pool: ThreadPoolExecutor) -> Iterator[maps.Piece]:
        for done, seg in enumerate(_in_order(pool, one, range(len(segs)), ahead=problem.threads + 1)):
            o = seg.a - seg.lo
            for name, pth in zip(base_mod.NAMES, seg.paths, strict=True):
                paths[name][seg.a : seg.hi] = pth[o:]
            report(progress, "baselines", done + 1, len(segs))
            yield from seg.pieces
            if problem.windowed:
                heap.release()  # the segment's window, freed: its pages back to the system

    with ThreadPoolExecutor(max_workers=problem.threads) as pool:
        gmap = maps.map_of_pieces(n, M, pieces(pool))
    bases = base_mod.from_paths(problem, paths, plan_branch)
    if timings is not None:
        timings.tick("baselines", t0)
    return LastPass(gamma_map=gmap, baselines=bases)


def _in_order(
    pool: ThreadPoolExecutor, fn: Callable[[int], _Segment], items: range, ahead: int
) -> Iterator[_Segment]:
    """``fn`` over ``items`` on ``pool``, the results in order, at most ``ahead`` in flight (each
    holds a segment's candidates: the lookahead bounds the memory)."""
    it = iter(items)
    pending: deque[Future[_Segment]] = deque()
    for x in it:
        pending.append(pool.submit(fn, x))
        if len(pending) >= ahead:
            break
    while pending:
        res = pending.popleft().result()
        nxt = next(it, None)
        if nxt is not None:
            pending.append(pool.submit(fn, nxt))
        yield res
