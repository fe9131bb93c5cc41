"""The second stage of ``optimise``: every candidate (CL point × γ × IK branch) evaluated into a
``CandidateStore`` (docs/method.md §5.2).

``evaluate(problem) -> CandidateStore``: κ, reasons and joint-step masks, block by block on
``problem.threads`` worker threads (numpy releases the GIL in its loops); joint values are kept only
for the block being evaluated (and, while they fit, in the store's cache for the baselines).
``forbid_unsafe_retracts(problem, store)`` then marks the γ whose retract through the clear height
is not feasible at the points that must retract (docs/method.md §8).
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.optimise import dp, heap, kernel, transitions
from postproc.optimise import store as store_mod
from postproc.optimise.plan import Reason
from postproc.optimise.problem import Problem, Progress, Timings, report
from postproc.optimise.store import F32, CandidateStore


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


def evaluate_block(problem: Problem, lo: int, hi: int, arm: int | None = None) -> BlockOutcome:
    """One block of points, with the point before it (if in the same segment) for the masks;
    ``arm``: only that arm solution's two branches (the others read as unreachable)."""
    timing: dict[str, float] = {}
    ext = lo > 0 and problem.seg[lo] == problem.seg[lo - 1]
    start = lo - 1 if ext else lo
    # The wrist-flipped twin (A4 + π, −A5, A6 − π) has the same joint steps when A4 and A6 are
    # compared modulo 2π (wide): one mask per arm solution then (the store shares it), and the
    # twins' joint values are not needed (masks and the store's cache use the even branch).
    share = problem.share_masks
    res = problem.evaluate_block(start, hi, timing=timing, arm=arm)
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
    ``progress("evaluate", done, total)`` per block. A path whose whole store would not fit
    (``problem.windowed``) gets a ``WindowedStore`` (``evaluate_windowed``)."""
    if problem.windowed:
        return evaluate_windowed(problem, timings, progress)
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


class WindowedStore(CandidateStore):
    """The ``CandidateStore`` reading interface over windows of points evaluated on demand
    (docs/method.md §5.5, memory): a request ``(lo, hi)`` is served from a cached window that
    contains it, else the points lo..hi are evaluated (``evaluate_block``, the point before
    included for the masks) into a small ``CandidateStore`` of their own; at most
    ``cache_bytes`` of windows are kept. Nothing is evaluated before the first read but the κ
    sample of ``kappa_scale`` (``evaluate_windowed``); the live branches of a range come from
    its window (``alive_in``; the points' summaries are kept, one byte per point). The writes
    (``forbid``, ``set_masks``) are recorded and applied to every window made afterwards, so a
    window evaluated again reads exactly as the whole store would."""

    def __init__(self, problem: Problem, cache_bytes: int | None = None) -> None:
        self.n, self.M = problem.n, problem.M
        self.mask_dtype = problem.mask_dtype
        self.share_masks = problem.share_masks
        self.q_cache = [None] * 4  # the baselines compute joint values again
        self.mask_edits = 0
        self._problem = problem
        self._cache_bytes = store_mod.WINDOW_CACHE_BYTES if cache_bytes is None else cache_bytes
        self._windows: OrderedDict[tuple[int, int], CandidateStore] = OrderedDict()
        self._lock = threading.Lock()
        #: per point the branches with a feasible γ, bit b for branch b (valid where ``_seen``)
        self._live = np.zeros(problem.n, dtype=np.uint8)
        self._seen = np.zeros(problem.n, dtype=bool)
        self._sample: list[list[NDArray[np.float32]]] = [[] for _ in range(4)]
        self._forbids: list[tuple[int, NDArray[np.uint8]]] = []
        self._edits: list[tuple[int, int, int, NDArray[np.unsignedinteger]]] = []

    # -- the κ sample -------------------------------------------------------------------------
    def note(self, res: kernel.BlockResult) -> None:
        """Keep the κ sample of the evaluated sample points (``sample_points``, in order)."""
        feasible = (res.reason == Reason.FEASIBLE).reshape(8, -1).any(axis=1)
        with self._lock:
            for a in range(4):
                ak = res.arm_kappa[a]
                if not (feasible[2 * a] or feasible[2 * a + 1]) or np.isnan(ak).all():
                    continue
                self._sample[a].append(np.array(ak, dtype=np.float32))  # a copy: not the block

    def sample_points(self) -> NDArray[np.int64]:
        """The CL points of the whole store's κ sample (``CandidateStore.kappa_scale``)."""
        return np.arange(0, self.n, max(1, self.n // 2000), dtype=np.int64)

    def alive(self) -> NDArray[np.bool_]:
        """``(8,)`` branches with a feasible candidate at the points read so far."""
        bits = np.bitwise_or.reduce(self._live[self._seen]) if self._seen.any() else np.uint8(0)
        return np.asarray((int(bits) >> np.arange(8)) & 1, dtype=bool)

    def alive_in(self, lo: int, hi: int) -> NDArray[np.bool_]:
        if not self._seen[lo:hi].all():
            self.window(lo, hi)
        bits = int(np.bitwise_or.reduce(self._live[lo:hi])) if hi > lo else 0
        return np.asarray((bits >> np.arange(8)) & 1, dtype=bool)

    def kappa_scale(self) -> float:
        # the whole store's sample: the same rows, NaN where an arm is infeasible (an arm is
        # allocated where it is feasible somewhere; its rows of the blocks where it is not stay NaN)
        vals = [np.concatenate(s) for s in self._sample if s]
        if not vals:
            return 1.0
        v = np.concatenate([x.ravel() for x in vals])
        v = v[np.isfinite(v)]
        return float(np.median(v)) if v.size else 1.0

    # -- windows ------------------------------------------------------------------------------
    def window(
        self, lo: int, hi: int, q_arm: int | None = None, keep: bool = True, arm_only: bool = False,
        one_q: bool = False,
    ) -> tuple[int, CandidateStore]:
        """``(first point, store)`` of a window that holds points lo..hi: a cached one, or lo..hi
        evaluated now (with the joint values of arm ``q_arm`` in its ``q_cache`` while they fit
        ``store.Q_CACHE_BYTES``, or with ``one_q`` those of the first live arm; kept in the cache
        unless ``keep`` is False: read once).
        ``arm_only``: only arm ``q_arm``'s two branches are read (the last pass): only they are
        evaluated, the window is not cached, and the other branches read as unreachable."""
        with self._lock:
            for (wlo, whi), w in self._windows.items():
                if wlo <= lo and hi <= whi:
                    self._windows.move_to_end((wlo, whi))
                    return wlo, w
        p = self._problem
        arm = q_arm if arm_only else None
        keep = keep and arm is None
        # with ``one_q`` the joint values of one arm fit (the first to arrive: the other arms'
        # blocks find the budget spent), as ``store.SEGMENT_BYTES_PER_CELL`` counts them
        budget = store_mod.Q_BYTES_PER_CELL * (hi - lo) * self.M if one_q else None
        w = CandidateStore(hi - lo, self.M, self.mask_dtype, p.share_masks, q_budget=budget)
        for blo in range(lo, hi, p.block):
            out = evaluate_block(p, blo, min(hi, blo + p.block), arm=arm)
            res = out.result
            q: dict[int, NDArray[np.float32]] | None
            if one_q:
                q = out.q32
            else:
                q = {q_arm: out.q32[q_arm]} if q_arm in out.q32 else None
            w.put(blo - lo, out.hi - lo, res.reason, res.arm_kappa, out.masks, q, out.feasible)
        with self._lock:
            for j, why in self._forbids:
                if lo <= j < hi:
                    w.forbid(j - lo, why)
            for b, elo, ehi, values in self._edits:
                a, z = max(lo, elo), min(hi, ehi)
                if a < z:
                    w.set_masks(b, a - lo, z - lo, values[a - elo : z - elo])
            if arm is None:  # the live branches of these points (not known from one arm)
                feas = (w.reason == Reason.FEASIBLE).any(axis=2)  # (8, L)
                self._live[lo:hi] = np.packbits(feas, axis=0, bitorder="little")[0]
                self._seen[lo:hi] = True
            if not keep:
                return lo, w
            self._windows[lo, hi] = w
            size = 0
            drop = []
            for key in reversed(self._windows):  # the newest first
                size += self._windows[key].nbytes()
                if size > self._cache_bytes and key != (lo, hi):
                    drop.append(key)
            for key in drop:
                del self._windows[key]
        return lo, w

    def version(self) -> tuple[int, int]:
        """The writes recorded so far: ``(forbidden points, mask edits)`` (``changed_since``)."""
        with self._lock:
            return len(self._forbids), len(self._edits)

    def changed_since(self, version: tuple[int, int], lo: int, hi: int) -> bool:
        """Whether a write recorded after ``version`` touches points lo..hi."""
        with self._lock:
            forbids, edits = self._forbids[version[0] :], self._edits[version[1] :]
        return any(lo <= j < hi for j, _ in forbids) or any(a < hi and lo < z for _, a, z, _ in edits)

    def forbid(self, j: int, reason: NDArray[np.uint8]) -> None:
        with self._lock:
            self._forbids.append((j, reason.copy()))
            self._seen[j] = False  # its live branches: from the next window that holds it
            for (wlo, whi), w in self._windows.items():
                if wlo <= j < whi:
                    w.forbid(j - wlo, reason)

    def forbid_points(self, js: NDArray[np.integer], reasons: NDArray[np.uint8]) -> None:
        for u, j in enumerate(np.asarray(js).tolist()):  # recorded for the windows made later
            self.forbid(j, reasons[:, u])

    def set_masks(self, b: int, lo: int, hi: int, values: NDArray[np.unsignedinteger]) -> None:
        with self._lock:
            self._edits.append((b, lo, hi, values.copy()))
            self.share_masks = False
            for (wlo, whi), w in self._windows.items():
                a, z = max(lo, wlo), min(hi, whi)
                if a < z:
                    w.set_masks(b, a - wlo, z - wlo, values[a - lo : z - lo])
        self.mask_edits += 1

    # -- reading ------------------------------------------------------------------------------
    def reasons(self, lo: int, hi: int) -> NDArray[np.uint8]:
        wlo, w = self.window(lo, hi)
        return w.reason[:, lo - wlo : hi - wlo]

    def reasons_at(self, points: NDArray[np.int64]) -> NDArray[np.uint8]:
        if not len(points):
            return np.zeros((8, 0, self.M), dtype=np.uint8)
        return np.stack([self.reasons(j, j + 1)[:, 0] for j in points.tolist()], axis=1)

    def count(self, code: int) -> int:
        return self._count_in(code, range(0, self.n, self._problem.block))

    def count_marked(self, code: int) -> int:
        """``count`` of a code only ``forbid`` writes: the blocks of points without a recorded
        forbid are not read (a whole path's evaluation less for the collision report)."""
        step = self._problem.block
        with self._lock:
            starts = sorted({j - j % step for j, _ in self._forbids})
        return self._count_in(code, starts)

    def _count_in(self, code: int, starts: Iterable[int]) -> int:
        """The candidates with reason ``code`` in the blocks starting at ``starts``."""
        step = self._problem.block
        return sum(int(np.count_nonzero(self.reasons(lo, min(self.n, lo + step)) == code)) for lo in starts)

    def feasible(self, b: int, lo: int, hi: int) -> NDArray[np.bool_]:
        wlo, w = self.window(lo, hi)
        return w.feasible(b, lo - wlo, hi - wlo)

    def kappa(self, b: int, lo: int = 0, hi: int | None = None) -> F32:
        hi = self.n if hi is None else hi
        wlo, w = self.window(lo, hi)
        return w.kappa(b, lo - wlo, hi - wlo)

    def kappa_at(self, js: NDArray[np.integer], bs: NDArray[np.integer]) -> F32:
        at = zip(np.asarray(js).tolist(), np.asarray(bs).tolist(), strict=True)
        rows = [self.kappa(b, j, j + 1)[0] for j, b in at]  # each from the window that holds it
        return np.stack(rows) if rows else np.zeros((0, self.M), dtype=np.float32)

    def masks(self, b: int, lo: int = 0, hi: int | None = None) -> NDArray[np.unsignedinteger]:
        hi = self.n if hi is None else hi
        wlo, w = self.window(lo, hi)
        return w.masks(b, lo - wlo, hi - wlo)


def evaluate_windowed(
    problem: Problem, timings: Timings | None = None, progress: Progress | None = None
) -> WindowedStore:
    """A ``WindowedStore`` with its κ sample (every ``n // 2000``-th point through the kernel, in
    blocks): the candidates themselves are evaluated when a later stage reads them, window by
    window. Freed windows go back to the system (``heap``)."""
    heap.map_large_blocks()
    store = WindowedStore(problem)
    pts = store.sample_points()
    blocks = [pts[i : i + problem.block] for i in range(0, pts.size, problem.block)]
    for done, b in enumerate(blocks):
        timing: dict[str, float] = {}
        store.note(problem.evaluate_points(b, timing=timing))
        if timings is not None:
            for k, v in timing.items():
                timings.add(k, v)
        report(progress, "evaluate", done + 1, len(blocks))
    return store
