"""The third and fourth stages of ``optimise`` (docs/method.md §5.4): ``choose`` solves the exact
programme of every segment for every live IK branch (``dp``) and applies the branch policy (one
branch for the whole path, or per segment with ``constraints.allow_branch_change``), returning a
``Choice``; ``final_paths`` gives the chosen branch's γ path per segment, with the wind-up seam of
``turns``, as ``FinalPaths``.

Segments are the dynamic programme's ranges (``frames.dp_ranges``): two neighbours either are
disjoint (a hard break: the tool leaves through the clear height) or share one point, the
reconfiguration point, which ends the first (its arrival state) and starts the second (its
departure state, γ free): the final γ per point is the arrival, the departures come separately."""

from __future__ import annotations

import time
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.errors import InfeasiblePoint, UnreachableError
from postproc.optimise import dp, failure, turns
from postproc.optimise.problem import Problem, Progress, Timings, report
from postproc.optimise.store import CandidateStore

PENALTY = 1e-4  # |Δγ| penalty per grid step, as a fraction of the median feasible κ


#: (point, γ) cells per batch of the programme (``dp.solve_many``): about 16 bytes each of working
#: memory (κ copy, padded κ and masks, reach, back-pointers) per worker thread
SOLVE_CELLS = 1 << 23


def _batches(
    jobs: list[tuple[int, int]], segs: list[tuple[int, int]], M: int
) -> list[list[tuple[int, int]]]:
    """``jobs`` (segment index, branch) cut, in their order, into runs of at most ``SOLVE_CELLS``
    cells (a longer segment alone in its batch)."""
    out: list[list[tuple[int, int]]] = []
    cells = 0
    for job in jobs:
        lo, hi = segs[job[0]]
        size = (hi - lo) * M
        if not out or cells + size > SOLVE_CELLS:
            out.append([])
            cells = 0
        out[-1].append(job)
        cells += size
    return out


#: programme results by ``(lo, hi, branch)``: value, γ path ``(L,)`` and packed reach (``sum`` only)
Solved = dict[tuple[int, int, int], tuple[float, NDArray[np.int64] | None, NDArray[np.uint8] | None]]


def unpack_reach(packed: NDArray[np.uint8], M: int) -> NDArray[np.bool_]:
    """``(L, ceil(M / 8))`` bits -> ``(L, M)`` bool: the reachable γ of a solved segment (kept
    packed: one bit instead of a byte per point, γ and branch while the rounds run)."""
    return np.unpackbits(packed, axis=1, count=M).astype(bool)


@dataclass(frozen=True)
class Choice:
    """The branch per programme segment: ``segs`` the segments (``frames.dp_ranges``), ``branch
    (S,)``, ``tau`` the plan's worst κ for ``maxmin`` (else None), ``penalty`` the |Δγ| penalty per
    grid step, and for ``sum`` the optimal γ path ``(L,)`` and the reachable γ of every solved
    ``(segment, branch)`` (``paths``; ``reach`` bit-packed along γ, ``(L, ceil(M / 8))`` uint8, see
    ``unpack_reach``; both empty for ``maxmin``)."""

    segs: tuple[tuple[int, int], ...]
    branch: NDArray[np.int64]
    tau: float | None
    penalty: float
    paths: Mapping[tuple[int, int], NDArray[np.int64]]
    reach: Mapping[tuple[int, int], NDArray[np.uint8]]


@dataclass(frozen=True)
class FinalPaths:
    """The chosen branch's γ path ``path (N,)`` (grid indices; the arrival at a reconfiguration
    point), the γ reachable along it ``reach (N, M)``, each segment's first grid index ``first
    (S,)`` (the departure at a reconfiguration point) and the warnings of the wind-up seams."""

    path: NDArray[np.int64]
    reach: NDArray[np.bool_]
    first: NDArray[np.int64]
    warnings: tuple[str, ...]


def choose(
    problem: Problem,
    store: CandidateStore,
    segs: list[tuple[int, int]],
    solved: Solved | None = None,
    *,
    warnings: tuple[str, ...] = (),
    timings: Timings | None = None,
    progress: Progress | None = None,
) -> Choice:
    """Solve every segment ``segs`` (the programme's ranges) for every live branch (the distinct
    ones only: a wrist twin with the same feasibility and masks has the same optimum), then pick
    the branch per segment or for the whole path. ``solved``: results of earlier calls by ``(lo,
    hi, branch)``, reused and added to (the safe-motion rounds solve mostly the same segments
    again). Raises ``UnreachableError`` (with ``warnings`` in its failure plan) when no branch
    serves."""
    timings = Timings() if timings is None else timings
    t0 = time.perf_counter()
    st = store
    penalty = PENALTY * st.kappa_scale()
    alive = st.alive()  # (8,)
    S_ = len(segs)
    values = np.full((8, S_), -np.inf)
    bott = np.full((8, S_), -np.inf)
    ab = np.flatnonzero(alive)
    paths: dict[tuple[int, int], NDArray[np.int64]] = {}
    reaches: dict[tuple[int, int], NDArray[np.uint8]] = {}

    # a branch whose feasibility and masks equal its wrist twin's on a segment has the same
    # optimum (same κ): solve the distinct ones only
    jobs: list[tuple[int, int]] = []
    same: dict[tuple[int, int], int] = {}
    for si, (lo, hi) in enumerate(segs):
        uniq: list[int] = []
        for b in ab.tolist():
            t = b - 1
            if (
                b % 2 == 1
                and t in uniq
                and np.array_equal(st.feasible(b, lo, hi), st.feasible(t, lo, hi))
                and np.array_equal(st.masks(b, lo, hi), st.masks(t, lo, hi))
            ):
                same[si, b] = t
            else:
                uniq.append(b)
        jobs.extend((si, b) for b in uniq)

    memo: Solved = {} if solved is None else solved
    known = [(si, b) for si, b in jobs if (*segs[si], b) in memo]
    jobs = [(si, b) for si, b in jobs if (*segs[si], b) not in memo]

    def solve(
        part: list[tuple[int, int]],
    ) -> list[tuple[float, NDArray[np.int64] | None, NDArray[np.uint8] | None]]:
        # in batches of at most SOLVE_CELLS (point, γ) cells: the batch's κ copies and padded
        # arrays are the programme's working memory, bounded here instead of growing with the path
        out: list[tuple[float, NDArray[np.int64] | None, NDArray[np.uint8] | None]] = []
        for batch in _batches(part, segs, problem.M):
            data = [(st.kappa(b, *segs[si]), st.masks(b, *segs[si])) for si, b in batch]
            for v, pth, rch in dp.solve_many(data, problem.D, penalty, problem.objective):
                out.append((v, pth, None if rch is None else np.packbits(rch, axis=1)))
        return out

    report(progress, "optimise", 0, S_)
    # split the jobs over the worker threads (balanced by points)
    threads = problem.threads
    order = sorted(range(len(jobs)), key=lambda i: segs[jobs[i][0]][1] - segs[jobs[i][0]][0])
    parts = [[jobs[i] for i in order[w::threads]] for w in range(threads)]
    with ThreadPoolExecutor(max_workers=threads) as pool:
        solved_now = list(zip(parts, pool.map(solve, parts), strict=True))
    for si, b in known:
        solved_now.append(([(si, b)], [memo[(*segs[si], b)]]))
    for part, results in solved_now:
        for (si, b), (v, pth, rch) in zip(part, results, strict=True):
            memo[(*segs[si], b)] = (v, pth, rch)
            if problem.objective == "maxmin":
                bott[b, si] = v
            else:
                values[b, si] = v
                assert pth is not None and rch is not None
                paths[si, b] = pth
                reaches[si, b] = rch
    for (si, b), t in same.items():
        bott[b, si], values[b, si] = bott[t, si], values[t, si]
        if (si, t) in paths:
            paths[si, b] = paths[si, t]
            reaches[si, b] = reaches[si, t]
    report(progress, "optimise", S_, S_)
    score = bott if problem.objective == "maxmin" else values
    if problem.cell.constraints.allow_branch_change:
        br = np.argmax(score, axis=0)  # (S,)
        ok = np.isfinite(score[br, np.arange(S_)])
        if not ok.all():
            timings.tick("dp", t0)
            failure.raise_unreachable(problem, store, segs, warnings, timings.seconds)
    else:
        total = score.min(axis=1) if problem.objective == "maxmin" else score.sum(axis=1)
        if not np.isfinite(total).any():
            timings.tick("dp", t0)
            failure.raise_unreachable(problem, store, segs, warnings, timings.seconds)
        if problem.objective == "maxmin":
            # tie on the worst value: the branch with the larger sum decides below
            best = total.max()
            cands = np.flatnonzero(total >= best)
            # a wrist twin identical to its partner on every segment has the same sums
            twin = [
                b for b in cands.tolist() if b - 1 in cands and all((si, b) in same for si in range(S_))
            ]
            cands = np.array([b for b in cands.tolist() if b not in twin], dtype=np.int64)
            br = np.full(S_, cands[0])
            if cands.size > 1:
                sums = []
                for b in cands.tolist():
                    s = 0.0
                    for lo, hi in segs:
                        vv, _ = dp.viterbi_sum(
                            st.kappa(b, lo, hi)[None],
                            st.masks(b, lo, hi)[None],
                            problem.D,
                            0.0,
                            floor=best,
                        )
                        s += float(vv[0])
                    sums.append(s)
                br = np.full(S_, cands[int(np.argmax(sums))])
        else:
            br = np.full(S_, int(np.argmax(total)))
    tau = float(bott[br, np.arange(S_)].min()) if problem.objective == "maxmin" else None
    timings.tick("dp", t0)
    return Choice(segs=tuple(segs), branch=br, tau=tau, penalty=penalty, paths=paths, reach=reaches)


def final_paths(problem: Problem, store: CandidateStore, choice: Choice) -> FinalPaths:
    """The chosen branch's γ path per segment (see ``FinalPaths``); a segment on which a wide
    joint would wind up gets a seam (``turns.reseam``, which rewrites that segment's masks in
    ``store``) and is solved again. Raises ``UnreachableError`` when no plan keeps the joint
    within one turn."""
    segs = choice.segs
    br = choice.branch
    tau = choice.tau
    n = problem.n
    warnings: list[str] = []
    path = np.full(n, -1, dtype=np.int64)
    reach = np.zeros((n, problem.M), dtype=bool)
    first = np.full(len(segs), -1, dtype=np.int64)
    floor = tau if isinstance(tau, float) else None
    prev_hi = 0
    for si, (lo, hi) in enumerate(segs):
        ov = 1 if si > 0 and lo < prev_hi else 0  # shares its first point with the segment before
        prev_hi = hi
        b = int(br[si])
        k = store.kappa(b, lo, hi)[None]
        if floor is None and (si, b) in choice.paths:
            pth = choice.paths[si, b][None]
        else:
            _, pth = dp.viterbi_sum(k, store.masks(b, lo, hi)[None], problem.D, choice.penalty, floor=floor)
        windup = turns.windup(problem, lo, hi, b, pth[0])
        if windup:
            # a wide joint would wind up beyond its range: forbid it to cross a seam and re-solve
            turns.reseam(problem, store, lo, hi, b, windup)
            m = store.masks(b, lo, hi)[None]
            seg_floor = floor
            if floor is not None:
                # the seam may lower this segment's best worst κ (the other segments keep theirs)
                seg_floor = min(floor, float(dp.bottleneck(k, m, problem.D)[0]))
            value, pth = dp.viterbi_sum(k, m, problem.D, choice.penalty, floor=seg_floor)
            names = ", ".join(problem.cell.robot.joint_names[i] for i, _ in windup)
            if not np.isfinite(value[0]):
                raise UnreachableError(
                    [
                        InfeasiblePoint(
                            lo,
                            int(problem.toolpath.line[lo]),
                            f"joint {names} would wind up beyond its range along the segment, and "
                            "no plan that keeps it within one turn exists",
                        )
                    ],
                    1,
                    file=problem.toolpath.source,
                )
            where = f"segment at point {lo + 1} (line {int(problem.toolpath.line[lo])})"
            warnings.append(
                f"{where}: joint {names} kept within one turn "
                "(a free plan would have wound it up beyond its range)"
            )
        path[lo + ov : hi] = pth[0][ov:]
        first[si] = pth[0][0]
        if (si, b) in choice.reach and not windup:
            reach[lo + ov : hi] = unpack_reach(choice.reach[si, b], problem.M)[ov:]
        else:
            reach[lo + ov : hi] = dp.reachable(k[0], store.masks(b, lo, hi), problem.D)[ov:]
    return FinalPaths(path=path, reach=reach, first=first, warnings=tuple(warnings))
