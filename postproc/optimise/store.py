"""Compact storage of the evaluated candidates: κ, reasons and transition masks per (point, γ, branch).

Memory is what decides whether a 100k-point file fits: ``κ`` is kept once per *arm solution*
(a pose and its wrist-flipped twin have the same κ, ``kernel.evaluate_block``), masks once per arm
when the twins' joint steps are equal (A4 and A6 compared modulo 2π), and both only for arms that
are feasible somewhere (allocated on first use).  The reasons (uint8) are kept for all 8 branches:
they say which twin is feasible and fill the γ map.

Per arm: ``N·M`` float32 κ + ``N·M`` uint16 masks (6 bytes per point and γ); reasons 8 bytes.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from postproc.optimise.plan import Reason

F32 = NDArray[np.float32]


Q_CACHE_BYTES = 256 << 20  # joint-value cache for the baselines (bytes)
#: Bytes per (CL point, γ value) outside the store of a run that keeps it whole: the dynamic
#: programme's back-pointers, the reachable γ and the baselines' work (measured on the NX sample).
OTHER_BYTES_PER_CELL = 11
#: Bytes per row and γ value of the plan's γ map (float32 κ + uint8 reason; ``maps.MAP_ROWS`` rows
#: at most, ``map_rows``).
MAP_BYTES_PER_CELL = 5
#: Bytes per CL point of the whole-path arrays of any run (the problem's frames and limits, the
#: plan, its rows and baselines, the motion checker's move table; measured, see WINDOWED below).
#: Measured (``bench_optimise.py --scale 1000000 --budget-gib 2`` and ``--modes 100000``, the bench
#: path at 1°, windowed): peak RSS 1532 MiB at 1 000 000 points where the estimate says 1.77 GiB,
#: 456-458 MiB at 100 000 where it says 871 MiB: the estimate is above the run at both (it assumes
#: every arm alive).
POINT_BYTES = 700
#: Fixed memory of a run besides the per-point arrays (interpreter, libraries, caches, blocks).
BASE_BYTES = (400 << 20) + Q_CACHE_BYTES


#: A run whose whole-path ``CandidateStore`` would exceed this many bytes (or whose whole-store
#: estimate exceeds the memory budget) is evaluated window by window (``evaluate.WindowedStore``).
WHOLE_STORE_BYTES = 8 << 30
#: Bytes of evaluated windows a ``WindowedStore`` keeps (least recently used dropped first); the
#: stages that read every segment (``choose``, ``lastpass``) read each window once, uncached.
WINDOW_CACHE_BYTES = 64 << 20
COUNT_POINTS = 64  # points per comparison of ``CandidateStore.count`` (8 × 64 × M bytes)
#: Bytes per (CL point, γ value) outside the windows of a windowed run: the reachable γ of the
#: final paths and of every solved (segment, branch), one bit each (measured: ``bench_optimise.py
#: --scale 100000,200000 --budget-gib 2``, see docs/method.md §5.5).
OTHER_BYTES_PER_CELL_WINDOWED = 1
#: Bytes per (point, γ) cell of one arm's joint values (6 float32) in a store's ``q_cache``.
Q_BYTES_PER_CELL = 24
#: Working memory per (point, γ) cell of a segment being read, beyond its candidates: the
#: programme's (κ copies, padded batch, back-pointers, reach: 16 bytes) and the joint values of one
#: arm that its window keeps for the min-motion baseline (``Q_BYTES_PER_CELL``: ``choose`` takes
#: the baselines and the γ map's part in the same read, ``summary``; the other arms' are computed
#: again).
SEGMENT_BYTES_PER_CELL = 16 + Q_BYTES_PER_CELL
#: (point, γ) cells of windows a worker of a windowed run holds until their programmes are solved
#: (the summaries need the results: ``choose`` solves several short segments in one batch).
SUMMARY_CELLS = 1 << 20
#: Most bytes of the summaries a windowed run keeps for its last pass (``summary.Summaries``: each
#: live branch's part of the γ map, at most ``maps.MAP_ROWS`` rows, and the baselines' paths); the
#: segments beyond it are read again by the last pass.
SUMMARY_BYTES = 128 << 20
#: the window store of a windowed run keeps no joint-value cache of its own (the windows do)
WINDOWED_BASE_BYTES = 400 << 20


Alive = NDArray[np.bool_] | None  # the live branches (8,) where known (None: every branch)


def _counts(alive: Alive) -> tuple[int, int]:
    """``(arms, branches)`` live: those with a feasible candidate (all where ``alive`` is None)."""
    if alive is None:
        return 4, 8
    live = np.asarray(alive, dtype=bool).reshape(4, 2)
    return int(live.any(axis=1).sum()), int(live.sum())


def store_bytes(
    n: int, M: int, mask_dtype: type[np.unsignedinteger], share_masks: bool, alive: Alive = None
) -> int:
    """Bytes of a ``CandidateStore`` of ``n`` points with the branches ``alive`` (default every
    one): reasons 8, κ 4 per live arm, masks the mask size per live arm (shared twins) or branch
    per point and γ (κ and masks are allocated for the arms that are feasible somewhere)."""
    arms, branches = _counts(alive)
    masks = (arms if share_masks else branches) * np.dtype(mask_dtype).itemsize
    return int(n) * int(M) * (8 + 4 * arms + masks)


def windowed(
    n: int,
    M: int,
    mask_dtype: type[np.unsignedinteger],
    share_masks: bool,
    memory_bytes: int | None = None,
    map_rows: int | None = None,
) -> bool:
    """Whether a run of ``n`` points keeps its candidates in windows: when the whole store would
    exceed ``WHOLE_STORE_BYTES`` or the whole-store estimate the budget ``memory_bytes`` (else the
    store is kept whole: evaluated once, the fastest)."""
    if store_bytes(n, M, mask_dtype, share_masks) > WHOLE_STORE_BYTES:
        return True
    need = estimate_bytes(n, M, mask_dtype, share_masks, map_rows=map_rows)
    return memory_bytes is not None and need > memory_bytes


def segment_bytes(
    n: int, M: int, mask_dtype: type[np.unsignedinteger], share_masks: bool, alive: Alive = None
) -> int:
    """Memory one worker needs for a segment of ``n`` points: its window of candidates and the
    working memory of the stage that reads it (``SEGMENT_BYTES_PER_CELL``)."""
    return store_bytes(n, M, mask_dtype, share_masks, alive) + int(n) * int(M) * SEGMENT_BYTES_PER_CELL


def _held_points(n: int, M: int, longest: int) -> int:
    """Points of the windows one worker of a windowed run holds at once: its longest segment, or
    the windows of shorter ones that wait for their programmes (``SUMMARY_CELLS``)."""
    return min(n, max(longest, SUMMARY_CELLS // max(1, M)))


def estimate_bytes(
    n: int,
    M: int,
    mask_dtype: type[np.unsignedinteger],
    share_masks: bool,
    longest: int | None = None,
    threads: int = 1,
    windows: bool = False,
    map_rows: int | None = None,
    alive: Alive = None,
) -> int:
    """Memory an optimisation of ``n`` points on an ``M``-value γ grid needs at most (bytes): the
    store with every arm alive kept whole (``store_bytes``) and ``OTHER_BYTES_PER_CELL`` or, with
    ``windows``, the window cache, one segment of ``longest`` points (default ``n``; at least
    ``SUMMARY_CELLS``) per worker thread (``segment_bytes``), the summaries (``SUMMARY_BYTES`` at
    most) and ``OTHER_BYTES_PER_CELL_WINDOWED``; in both the γ map of
    ``map_rows`` rows (default ``n``), ``POINT_BYTES`` per point and the fixed memory. ``alive``
    (windows): the live branches (8,) where the run knows them (after its first programme: then
    the windows, the reachable γ bits and the summaries are counted for those only)."""
    n, M = int(n), int(M)
    rows = n if map_rows is None else min(n, int(map_rows))
    fixed = rows * M * MAP_BYTES_PER_CELL + n * POINT_BYTES
    if windows:
        longest = n if longest is None else longest
        held = _held_points(n, M, longest)
        work = WINDOW_CACHE_BYTES + max(1, threads) * segment_bytes(held, M, mask_dtype, share_masks, alive)
        _, branches = _counts(alive)
        # the summaries: each live branch's part of the γ map, at most SUMMARY_BYTES
        summaries = min(SUMMARY_BYTES, branches * rows * M * MAP_BYTES_PER_CELL)
        # the reachable γ bits: the final paths' and each solved branch's (at most 8 bits)
        reach = n * M * OTHER_BYTES_PER_CELL_WINDOWED * max(1, branches) // 8
        return work + summaries + reach + fixed + WINDOWED_BASE_BYTES
    return store_bytes(n, M, mask_dtype, share_masks) + n * M * OTHER_BYTES_PER_CELL + fixed + BASE_BYTES


def merged_run_bytes(
    n: int, M: int, mask_dtype: type[np.unsignedinteger], share_masks: bool,
    longest: int, merged: int, threads: int, windows: bool, map_rows: int | None = None,
    alive: Alive = None,
) -> int:
    """``estimate_bytes`` of a run whose own longest programme segment has ``longest`` points when
    one worker holds a segment of ``merged`` points instead (the others their own segments): a
    segment the safe-motion stage made by merging (in a whole store: that segment's working
    memory on top); ``alive`` the live branches where known (``estimate_bytes``)."""
    M = int(M)
    if windows:
        base = estimate_bytes(n, M, mask_dtype, share_masks, longest, threads, True, map_rows, alive)
        held = _held_points(n, M, longest)
        own = segment_bytes(held, M, mask_dtype, share_masks, alive)
        return base + max(0, segment_bytes(merged, M, mask_dtype, share_masks, alive) - own)
    base = estimate_bytes(n, M, mask_dtype, share_masks, map_rows=map_rows)
    return base + int(merged) * M * SEGMENT_BYTES_PER_CELL


def longest_segment(
    budget: int, n: int, M: int, mask_dtype: type[np.unsignedinteger], share_masks: bool,
    longest: int, threads: int, windows: bool, map_rows: int | None = None,
) -> int:
    """The most points a segment of the programme may have for ``merged_run_bytes`` to stay
    within ``budget`` bytes (at least the path's own ``longest``, which the problem stage checked:
    the segment bytes are linear in the points)."""
    if windows:
        own = segment_bytes(_held_points(n, M, longest), M, mask_dtype, share_masks)
        room = budget - estimate_bytes(n, M, mask_dtype, share_masks, longest, threads, True, map_rows) + own
        per_point = segment_bytes(1, M, mask_dtype, share_masks)
    else:
        room = budget - estimate_bytes(n, M, mask_dtype, share_masks, map_rows=map_rows)
        per_point = int(M) * SEGMENT_BYTES_PER_CELL
    return max(int(longest), room // max(1, per_point))


class CandidateStore:
    """κ, reasons and masks of an N × M γ grid, 8 branches (4 arm solutions × wrist flip)."""

    def __init__(
        self, n: int, M: int, mask_dtype: type[np.unsignedinteger], share_masks: bool,
        q_budget: int | None = None,
    ) -> None:
        self.n, self.M = n, M
        self.mask_dtype = mask_dtype
        self.share_masks = share_masks
        self.reason = np.zeros((8, n, M), dtype=np.uint8)
        self.arm_kappa: list[F32 | None] = [None] * 4
        self._masks: list[NDArray[np.unsignedinteger] | None] = [None] * 8
        self._lock = threading.Lock()
        #: joint values ``(6, N, M)`` float32 per arm solution (its no-flip branch), kept while
        #: they fit ``Q_CACHE_BYTES`` so that the min-motion baseline needs no second IK pass;
        #: the flipped twin's joint steps are the same (A4, A6 modulo 2π, |ΔA5| = |Δ(−A5)|).
        self.q_cache: list[NDArray[np.float32] | None] = [None] * 4
        self._q_budget = (Q_CACHE_BYTES if q_budget is None else q_budget) if share_masks else 0
        self._alive = np.zeros(8, dtype=bool)  # branches with a feasible candidate (``put``)
        self.mask_edits = 0  # how often ``set_masks`` changed masks (results solved before are stale)

    # -- writing ------------------------------------------------------------------------------
    def put(
        self,
        lo: int,
        hi: int,
        reason: NDArray[np.uint8],
        arm_kappa: F32,
        masks: dict[int, NDArray[np.unsignedinteger]],
        q: Mapping[int, NDArray[np.floating]] | None = None,
        feasible: NDArray[np.bool_] | None = None,
    ) -> None:
        """Store a block: ``reason (8, P, M)``, ``arm_kappa (4, P, M)`` (κ per arm solution, NaN
        where neither of its branches is feasible: ``kernel.BlockResult``), ``masks`` per branch
        that has any (for a shared twin only the even branch's), the joint values for the cache
        ``q[arm] (6, P, M)`` (the arm's no-flip branch; stored as float32) and ``feasible (8,)``
        whether each branch has a feasible candidate in the block (from ``reason`` if not given)."""
        self.reason[:, lo:hi] = reason
        if feasible is None:
            feasible = (reason == Reason.FEASIBLE).reshape(8, -1).any(axis=1)
        with self._lock:
            self._alive |= feasible
            for a in range(4):
                ak = arm_kappa[a]
                if not (feasible[2 * a] or feasible[2 * a + 1]) or np.isnan(ak).all():
                    continue
                if self.arm_kappa[a] is None:
                    self.arm_kappa[a] = np.full((self.n, self.M), np.nan, dtype=np.float32)
                arr = self.arm_kappa[a]
                assert arr is not None
                arr[lo:hi] = ak
                if q is not None and a in q:
                    qc = self.q_cache[a]
                    size = 6 * self.n * self.M * 4
                    if qc is None and size <= self._q_budget:
                        self._q_budget -= size
                        qc = self.q_cache[a] = np.zeros((6, self.n, self.M), dtype=np.float32)
                    if qc is not None:
                        qc[:, lo:hi] = q[a]
            for b, m in masks.items():
                self._mask_array(b)[lo:hi] = m

    def _mask_array(self, b: int) -> NDArray[np.unsignedinteger]:
        key = b - 1 if (self.share_masks and b % 2 == 1) else b
        arr = self._masks[key]
        if arr is None:
            arr = np.zeros((self.n, self.M), dtype=self.mask_dtype)
            self._masks[key] = arr
        return arr

    def set_masks(self, b: int, lo: int, hi: int, values: NDArray[np.unsignedinteger]) -> None:
        """Overwrite branch b's masks on lo..hi (un-sharing it from its twin first)."""
        if self.share_masks:
            # from now on the twins keep their own arrays (and the cache, valid for both, is dropped)
            with self._lock:
                self.q_cache = [None] * 4
                for a in range(4):
                    src = self._masks[2 * a]
                    self._masks[2 * a + 1] = None if src is None else src.copy()
                self.share_masks = False
        self._mask_array(b)[lo:hi] = values
        self.mask_edits += 1

    def forbid(self, j: int, reason: NDArray[np.uint8]) -> None:
        """Point j's candidates become infeasible where ``reason (8, M)`` is not ``Reason.FEASIBLE`` (a
        condition beyond the pose itself, such as the retract above it; the reason is kept)."""
        self.reason[:, j] = _forbidden(self.reason[:, j], reason)

    def forbid_points(self, js: NDArray[np.integer], reasons: NDArray[np.uint8]) -> None:
        """``forbid`` at each of the distinct points ``js (P,)`` with ``reasons (8, P, M)``, in one
        gather and scatter (a ``WindowedStore`` records them point by point)."""
        self.reason[:, js] = _forbidden(self.reason[:, js], reasons)

    # -- reading ------------------------------------------------------------------------------
    def window(
        self, lo: int, hi: int, q_arm: int | None = None, keep: bool = True, arm_only: bool = False,
        one_q: bool = False,
    ) -> tuple[int, CandidateStore]:
        """``(first point, store)`` of a store that holds points lo..hi, read with indices less
        that first point: this store itself (a ``WindowedStore`` evaluates a window; ``q_arm``
        asks it to keep that arm's joint values in the window's ``q_cache``, ``one_q`` those of
        the first live arm, ``keep`` False: not cached, read once; ``arm_only``: only arm
        ``q_arm``'s branches are read)."""
        return 0, self

    def reasons(self, lo: int, hi: int) -> NDArray[np.uint8]:
        """``(8, L, M)`` reason codes of points lo..hi (a view where the store keeps them whole)."""
        return self.reason[:, lo:hi]

    def reasons_at(self, points: NDArray[np.int64]) -> NDArray[np.uint8]:
        """``(8, P, M)`` reason codes of the CL points ``points (P,)`` (a copy)."""
        return self.reason[:, points]

    def count(self, code: int) -> int:
        """How many candidates (point, γ, branch) have reason ``code`` (``COUNT_POINTS`` points at a
        time: the comparison's array stays in the cache)."""
        return sum(
            int(np.count_nonzero(self.reason[:, lo : lo + COUNT_POINTS] == code))
            for lo in range(0, self.n, COUNT_POINTS)
        )

    def count_marked(self, code: int) -> int:
        """``count`` of a reason that only ``forbid`` writes, never the evaluation (the marks of
        ``Reason.COLLISION``): a ``WindowedStore`` reads only the points a forbid touched."""
        return self.count(code)

    def feasible(self, b: int, lo: int, hi: int) -> NDArray[np.bool_]:
        return self.reason[b, lo:hi] == Reason.FEASIBLE

    def kappa(self, b: int, lo: int = 0, hi: int | None = None) -> F32:
        """``(L, M)`` float32 κ of branch b, NaN where that branch is infeasible."""
        hi = self.n if hi is None else hi
        arr = self.arm_kappa[b // 2]
        if arr is None:
            return np.full((hi - lo, self.M), np.nan, dtype=np.float32)
        return np.where(self.feasible(b, lo, hi), arr[lo:hi], np.float32(np.nan))

    def kappa_at(self, js: NDArray[np.integer], bs: NDArray[np.integer]) -> F32:
        """``(P, M)`` float32 κ of branch ``bs[i]`` at point ``js[i]`` (NaN where infeasible), as
        ``kappa(bs[i], js[i], js[i] + 1)[0]``, in one gather per arm."""
        kap = np.full((len(js), self.M), np.nan, dtype=np.float32)
        arm = np.asarray(bs) // 2
        for a in np.unique(arm).tolist():
            arr = self.arm_kappa[a]
            if arr is None:
                continue
            sel = np.flatnonzero(arm == a)
            j, b = js[sel], bs[sel]
            kap[sel] = np.where(self.reason[b, j] == Reason.FEASIBLE, arr[j], np.float32(np.nan))
        return kap

    def kappas(self, bs: list[int], lo: int, hi: int) -> F32:
        return np.stack([self.kappa(b, lo, hi) for b in bs])

    def masks(self, b: int, lo: int = 0, hi: int | None = None) -> NDArray[np.unsignedinteger]:
        hi = self.n if hi is None else hi
        key = b - 1 if (self.share_masks and b % 2 == 1) else b
        arr = self._masks[key]
        if arr is None:
            return np.zeros((hi - lo, self.M), dtype=self.mask_dtype)
        return arr[lo:hi]

    def masks_of(self, bs: list[int], lo: int, hi: int) -> NDArray[np.unsignedinteger]:
        return np.stack([self.masks(b, lo, hi) for b in bs])

    def nbytes(self) -> int:
        """Bytes of the store's arrays (reasons, κ, masks, the joint-value cache)."""
        arrays = [self.reason, *self.arm_kappa, *self._masks, *self.q_cache]
        return sum(a.nbytes for a in arrays if a is not None)

    def alive(self) -> NDArray[np.bool_]:
        """``(8,)`` branches with a feasible candidate somewhere (kept up to date by ``put``)."""
        return self._alive.copy()

    def alive_in(self, lo: int, hi: int) -> NDArray[np.bool_]:
        """``(8,)`` branches with a feasible candidate among points lo..hi (now: after ``forbid``)."""
        return np.asarray((self.reasons(lo, hi) == Reason.FEASIBLE).any(axis=(1, 2)), dtype=bool)

    def kappa_scale(self) -> float:
        """A typical κ (median of a sample of the feasible values), for the |Δγ| penalty."""
        vals = [a[:: max(1, self.n // 2000)].ravel() for a in self.arm_kappa if a is not None]
        if not vals:
            return 1.0
        v = np.concatenate(vals)
        v = v[np.isfinite(v)]
        return float(np.median(v)) if v.size else 1.0


def _forbidden(cur: NDArray[np.uint8], reason: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """The reason codes ``cur`` with ``reason`` written where a feasible candidate gets a reason
    (an infeasible one keeps its own)."""
    return np.where((cur == Reason.FEASIBLE) & (reason != Reason.FEASIBLE), reason, cur)
