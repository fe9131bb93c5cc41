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

import threading
import time
from collections.abc import Iterable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.errors import InfeasiblePoint, ResourceError, UnreachableError
from postproc.optimise import dp, failure, heap, maps, summary, turns
from postproc.optimise.problem import Problem, Progress, Timings, report, segment_message
from postproc.optimise.store import SUMMARY_CELLS, CandidateStore, merged_run_bytes
from postproc.optimise.summary import Summaries, Version

PENALTY = 1e-4  # |Δγ| penalty per grid step, as a fraction of the median feasible κ


#: (point, γ) cells per batch of the programme (``dp.solve_many``): about 16 bytes each of working
#: memory (κ copy, padded κ and masks, reach, back-pointers) per worker thread
SOLVE_CELLS = 1 << 23


#: bytes of forward state (``dp.Forward``: back-pointers, the values every ``dp.CHECKPOINT`` rows,
#: the feasible γ and reach bits, about 1.4 bytes per (point, γ) for ``sum``) the programmes of
#: the collision rounds keep (``choose(..., keep=True)``), so that a segment a mark changed is
#: resumed at its first changed row instead of solved again from its start (``stale``); beyond
#: it a segment is solved from its start as without. The 20k-point bench keeps 10.5 MiB at most
#: (its 40 segments of 501 points, one programme each at M = 360: 274 kB each)
KEEP_BYTES = 64 << 20
#: bytes of the results of segments that a ``choose`` call does not solve, kept for a later call
#: that solves them again (the 20k-point bench: about 1 MiB; none in a windowed run)
AWAY_BYTES = 64 << 20


#: a programme's kept forward state and the store's ``mask_edits`` when it was solved
Kept = tuple[dp.Forward, int]
#: one programme's result: value, γ path ``(L,)`` (grid indices, int16 on grids below 32 768
#: values), packed reach (``sum`` only) and its kept forward state (or None); a *stale* result
#: (value NaN: a mark changed its segment since, ``stale``) holds only the forward state, which
#: the next call resumes from
Result = tuple[float, NDArray[np.signedinteger] | None, NDArray[np.uint8] | None, Kept | None]
#: programme results by ``(lo, hi, branch)``; under branch −1 the segment's live branches (those
#: with a feasible candidate on it: ``CandidateStore.alive_in``) as ``(0.0, None, live (8,) uint8,
#: None)``
Solved = dict[tuple[int, int, int], Result]
#: programmes to solve by ``(segment index, branch)``
Jobs = list[tuple[int, int]]


def stale(solved: Solved, key: tuple[int, int, int]) -> None:
    """The result ``solved[key]`` is out of date (its segment's candidates changed): dropped, and
    its forward state, if kept, left behind for the next ``choose`` to resume from (at the first
    row whose feasible γ differ: ``dp.first_change``)."""
    res = solved.pop(key)
    if res[3] is not None:
        solved[key] = (np.nan, None, None, res[3])


def _is_stale(res: Result | None) -> bool:
    return res is not None and bool(np.isnan(res[0]))


def _result_bytes(results: Iterable[Result]) -> int:
    """Bytes held by ``results`` (their paths, packed reach and forward states)."""
    held = (x for res in results for x in (res[1], res[2], None if res[3] is None else res[3][0]))
    return _distinct_bytes(held)


def _kept_bytes(solved: Solved) -> int:
    """Bytes of the forward states kept in ``solved``."""
    return _distinct_bytes(res[3][0] for res in solved.values() if res[3] is not None)


def _distinct_bytes(held: Iterable[np.ndarray | dp.Forward | None]) -> int:
    """The ``nbytes`` of the distinct objects of ``held`` (None: nothing; an array or state that
    wrist twins share counted once)."""
    seen = {id(x): int(x.nbytes) for x in held if x is not None}
    return sum(seen.values())


class _Budget:
    """What is left of ``KEEP_BYTES`` for the forward states of one ``choose`` call (its workers
    take from it)."""

    def __init__(self, left: int) -> None:
        self.left = left
        self._lock = threading.Lock()

    def take(self, nbytes: int) -> bool:
        with self._lock:
            if nbytes > self.left:
                return False
            self.left -= nbytes
            return True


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
    paths: Mapping[tuple[int, int], NDArray[np.signedinteger]]
    reach: Mapping[tuple[int, int], NDArray[np.uint8]]


@dataclass(frozen=True)
class FinalPaths:
    """The chosen branch's γ path ``path (N,)`` (grid indices; the arrival at a reconfiguration
    point), the γ reachable along it bit-packed along γ, ``reach_bits (N, ceil(M / 8))`` uint8 (one
    bit per point and γ: ``reach_rows``), each segment's first grid index ``first (S,)`` (the
    departure at a reconfiguration point) and the warnings of the wind-up seams."""

    path: NDArray[np.int64]
    reach_bits: NDArray[np.uint8]
    first: NDArray[np.int64]
    warnings: tuple[str, ...]
    M: int

    def reach_rows(self, a: int, z: int) -> NDArray[np.bool_]:
        """``(z - a, M)`` bool: the reachable γ of points a..z-1."""
        return unpack_reach(self.reach_bits[a:z], self.M)


def choose(
    problem: Problem,
    store: CandidateStore,
    segs: list[tuple[int, int]],
    solved: Solved | None = None,
    *,
    warnings: tuple[str, ...] = (),
    timings: Timings | None = None,
    progress: Progress | None = None,
    summaries: Summaries | None = None,
    keep: bool = False,
) -> Choice:
    """Solve every segment ``segs`` (the programme's ranges) for every live branch (the distinct
    ones only: a wrist twin with the same feasibility and masks has the same optimum), then pick
    the branch per segment or for the whole path. ``solved``: results of earlier calls by ``(lo,
    hi, branch)``, reused and added to (the safe-motion rounds solve mostly the same segments
    again). ``summaries`` (a windowed store): what the last pass needs of each segment read here
    is kept there (``summary``), so that the last pass does not evaluate it again. ``keep``: the
    programmes' forward states are kept with their results (``KEEP_BYTES`` at most; not with a
    windowed store), so that a segment whose result went ``stale`` is resumed at its first changed
    row; a stale result's state is used only on the masks it was solved on (``mask_edits``), and
    gives the same numbers as a solve from the start. Raises ``UnreachableError`` (with
    ``warnings`` in its failure plan) when no branch serves."""
    timings = Timings() if timings is None else timings
    t0 = time.perf_counter()
    st = store
    penalty = PENALTY * st.kappa_scale()
    S_ = len(segs)
    values = np.full((8, S_), -np.inf)
    bott = np.full((8, S_), -np.inf)
    paths: dict[tuple[int, int], NDArray[np.signedinteger]] = {}
    reaches: dict[tuple[int, int], NDArray[np.uint8]] = {}

    memo: Solved = {} if solved is None else solved
    # results of segments that are not among these are kept while they fit in ``AWAY_BYTES``:
    # they may come back (``collide.avoid`` ends on the segments its rounds merged, and the
    # safe-motion stage starts again from every reconfiguration point); beyond it they are
    # dropped, so that the packed reach kept does not grow with the rounds. A windowed run keeps
    # none (nor their summaries): its memory estimate holds the current segments' results only
    current = set(segs)
    away = [key for key in memo if (key[0], key[1]) not in current]
    if problem.windowed or _result_bytes(memo[key] for key in away) > AWAY_BYTES:
        for key in away:
            del memo[key]
        if summaries is not None:
            summaries.keep_only(current)
    edits = st.mask_edits
    budget = _Budget(KEEP_BYTES - _kept_bytes(memo) if keep and not problem.windowed else 0)

    def solve(part: list[int]) -> tuple[Jobs, dict[tuple[int, int], int], list[Result], Solved]:
        # segment by segment (each segment's candidates read once: a windowed store evaluates
        # them again), the programmes in batches of at most SOLVE_CELLS (point, γ) cells: the
        # batch's κ copies and padded arrays are the programme's working memory, bounded here
        # instead of growing with the path. A branch whose feasibility and masks equal its
        # wrist twin's on a segment has the same optimum (same κ): only the distinct ones are
        # solved, and those solved in earlier calls are reused.
        uniq_jobs: list[tuple[int, int]] = []
        twins: dict[tuple[int, int], int] = {}
        lives: Solved = {}  # the live branches of the segments read here (see ``Solved``)
        new: dict[tuple[int, int], Result] = {}
        todo: list[tuple[int, int]] = []
        data: list[tuple[NDArray[np.float32], NDArray[np.unsignedinteger]]] = []
        resume: list[dp.Forward | None] = []  # the stale results' forward states
        keeps: list[bool] = []
        cells = 0
        # windows whose summaries wait for their programmes: (segment, first point, window,
        # store version, {live branch: the branch whose programme serves it})
        waiting: list[tuple[int, int, CandidateStore, Version, dict[int, int]]] = []
        held = 0  # their cells

        def flush() -> None:
            nonlocal cells, held
            solutions = dp.solve_kept(data, problem.D, penalty, problem.objective, resume=resume, keep=keeps)
            for job, ((v, pth, rch), fw, _) in zip(todo, solutions, strict=True):
                # kept small while the rounds run: the grid index as int16, the reach as bits
                small: NDArray[np.signedinteger] | None = None
                if pth is not None:
                    small = pth.astype(np.int16) if problem.M < 1 << 15 else pth
                if fw is not None and fw.reach is not None:
                    packed: NDArray[np.uint8] | None = fw.reach  # the same bits, held once
                else:
                    packed = None if rch is None else np.packbits(rch, axis=1)
                new[job] = (v, small, packed, None if fw is None else (fw, edits))
            todo.clear()
            data.clear()
            resume.clear()
            keeps.clear()
            cells = 0
            if summaries is not None:
                for si, off, w, version, serves in waiting:
                    lo, hi = segs[si]
                    got = {b: (u, _result(si, u)[2]) for b, u in serves.items()}
                    summaries.add(lo, hi, version, summary.summarise(problem, w, off, lo, hi, got))
                waiting.clear()
                held = 0
            if problem.windowed:
                heap.release()  # the batch's arrays, freed

        def _result(si: int, b: int) -> Result:
            return new[si, b] if (si, b) in new else memo[(*segs[si], b)]

        for si in part:
            lo, hi = segs[si]
            uniq: list[int] = []
            done = memo.get((lo, hi, -1))
            if done is not None:
                # solved in an earlier call: its twins are the branches that share their twin's
                # result (the same object), and the store need not be read (windows) again
                assert done[2] is not None
                for b in np.flatnonzero(done[2]).tolist():
                    if b % 2 == 1 and b - 1 in uniq and memo[lo, hi, b] is memo[lo, hi, b - 1]:
                        twins[si, b] = b - 1
                    else:
                        uniq.append(b)
                uniq_jobs.extend((si, b) for b in uniq)
                continue
            # the branches feasible somewhere on the segment (the others have no plan on it:
            # value −inf, as their programme would give), kept in the memo under branch −1
            size = (hi - lo) * problem.M
            if waiting and held + size > SUMMARY_CELLS:
                flush()  # the waiting windows' summaries, before this window is evaluated
            version = summaries.store.version() if summaries is not None else (0, 0)
            # read once (a windowed store: evaluated now, with one arm's joint values for the
            # summaries' min-motion baseline)
            off, w = st.window(lo, hi, keep=False, one_q=summaries is not None)
            a, z = lo - off, hi - off
            live = w.alive_in(a, z)
            lives[lo, hi, -1] = (0.0, None, np.asarray(live, dtype=np.uint8), None)
            serves: dict[int, int] = {}  # live branch -> the branch whose programme serves it
            for b in np.flatnonzero(live).tolist():
                t = b - 1
                if (
                    b % 2 == 1
                    and t in uniq
                    and np.array_equal(w.feasible(b, a, z), w.feasible(t, a, z))
                    and np.array_equal(w.masks(b, a, z), w.masks(t, a, z))
                ):
                    twins[si, b] = serves[b] = t
                else:
                    uniq.append(b)
                    serves[b] = b
            for b in uniq:
                uniq_jobs.append((si, b))
                res = memo.get((lo, hi, b))
                if res is not None and not _is_stale(res):
                    continue
                if todo and cells + size > SOLVE_CELLS:
                    flush()
                todo.append((si, b))
                data.append((w.kappa(b, a, z), w.masks(b, a, z)))
                kept = None if res is None else res[3]
                # a forward state serves only on the masks it was solved on (a wind-up seam
                # rewrites them: then every result is dropped anyway)
                resume.append(kept[0] if kept is not None and kept[1] == edits else None)
                keeps.append(budget.take(dp.forward_bytes(hi - lo, problem.M, problem.objective)))
                cells += size
            if summaries is not None:
                waiting.append((si, off, w, version, serves))
                held += size
            elif problem.windowed:
                del w
                heap.release()  # the segment's window, freed: its pages back to the system
        if todo or waiting:
            flush()
        results = [new[job] if job in new else memo[(*segs[job[0]], job[1])] for job in uniq_jobs]
        return uniq_jobs, twins, results, lives

    refuse_long_segments(problem, st, segs, memo)
    report(progress, "optimise", 0, S_)
    # split the segments over the worker threads (balanced by points)
    threads = problem.threads
    order = sorted(range(S_), key=lambda si: segs[si][1] - segs[si][0])
    parts = [order[w::threads] for w in range(threads)]
    same: dict[tuple[int, int], int] = {}
    with ThreadPoolExecutor(max_workers=threads) as pool:
        solved_now = list(pool.map(solve, parts))
    for part, twins, results, lives in solved_now:
        memo.update(lives)
        same.update(twins)
        by_job = dict(zip(part, results, strict=True))
        for (si, b), t in twins.items():  # a twin shares its partner's result object (see ``solve``)
            memo[(*segs[si], b)] = by_job[si, t]
        for (si, b), res in by_job.items():
            memo[(*segs[si], b)] = res
            v, pth, rch, _ = res
            if problem.objective == "maxmin":
                bott[b, si] = v
            else:
                values[b, si] = v
                assert pth is not None and rch is not None
                paths[si, b] = pth
                reaches[si, b] = rch
    # the stale results left are those of branches no longer live on their segment
    for key in [key for key, res in memo.items() if _is_stale(res)]:
        del memo[key]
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
                        off, w = st.window(lo, hi, keep=False)
                        vv, _ = dp.viterbi_sum(
                            w.kappa(b, lo - off, hi - off)[None],
                            w.masks(b, lo - off, hi - off)[None],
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


def refuse_long_segments(
    problem: Problem, store: CandidateStore, segs: list[tuple[int, int]], solved: Solved
) -> None:
    """Raise ``ResourceError`` for a segment not solved yet that is longer than the memory budget
    allows: the safe-motion stage makes one by keeping γ continuous through reconfiguration points
    (it merges their segments); the problem stage refused every longer segment of the path itself
    already. Longer than ``Problem.max_segment`` (counted with every branch alive) is measured
    again with the branches the path has (``store.alive()``, known once every point was read)."""
    limit = problem.max_segment
    if limit is None or problem.memory_bytes is None:
        return
    for lo, hi in segs:
        if hi - lo <= limit or (lo, hi, -1) in solved:
            continue
        need = merged_run_bytes(
            problem.n, problem.M, problem.mask_dtype, problem.share_masks, problem.longest_segment,
            hi - lo, problem.threads, problem.windowed, map_rows=maps.MAP_ROWS, alive=store.alive(),
        )
        if need <= problem.memory_bytes:
            continue
        cand = problem.candidates
        kept = cand[(cand > lo) & (cand < hi - 1)].tolist()
        raise ResourceError(
            segment_message(problem.toolpath, lo, hi, need, problem.M, problem.memory_bytes, kept)
        )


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
    reach = np.zeros((n, (problem.M + 7) // 8), dtype=np.uint8)  # bit-packed along γ
    first = np.full(len(segs), -1, dtype=np.int64)
    floor = tau if isinstance(tau, float) else None
    prev_hi = 0
    for si, (lo, hi) in enumerate(segs):
        ov = 1 if si > 0 and lo < prev_hi else 0  # shares its first point with the segment before
        prev_hi = hi
        b = int(br[si])
        k: NDArray[np.float32] | None = None  # read from the store only where needed (windows)
        if floor is None and (si, b) in choice.paths:
            pth = choice.paths[si, b][None]
        else:
            k = store.kappa(b, lo, hi)[None]
            _, pth = dp.viterbi_sum(k, store.masks(b, lo, hi)[None], problem.D, choice.penalty, floor=floor)
        windup = turns.windup(problem, lo, hi, b, pth[0])
        if windup:
            k = store.kappa(b, lo, hi)[None] if k is None else k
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
            reach[lo + ov : hi] = choice.reach[si, b][ov:]
        else:
            k = store.kappa(b, lo, hi)[None] if k is None else k
            r = dp.reachable(k[0], store.masks(b, lo, hi), problem.D)
            reach[lo + ov : hi] = np.packbits(r[ov:], axis=1)
    return FinalPaths(path=path, reach_bits=reach, first=first, warnings=tuple(warnings), M=problem.M)
