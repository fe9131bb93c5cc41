"""The γ map of a plan (docs/method.md §6): κ and the reason code of every γ at every CL point, on
the branch the plan uses there, with "joint step" where a pose is feasible but not reachable.

The map is bounded for any path length. A path of at most ``MAP_ROWS`` points keeps one row per
point. A longer path's points are binned into at most ``MAP_ROWS`` rows of consecutive points, each
reduced by the one rule every reader of the map uses (``reduce_bins``): per γ the smallest κ of the
bin, and the most severe reason present in it. The bins refine the readers' own (``DISPLAY_COLUMNS``:
the plot's columns and the preview page's), so a reader reduces bins of bins and shows exactly what
it would show from the whole map. What must stay exact over every (point, γ) cell is counted while
the map is built: the cells per reason, the cells not evaluated, the range of κ, and the reason
counts of every point whose every γ is infeasible. The map is built streaming, ``CHUNK`` points at a
time, so its peak beyond the result is O(CHUNK × M).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.optimise.plan import REASONS, GammaMap, Reason
from postproc.optimise.store import CandidateStore

F32 = NDArray[np.float32]
U8 = NDArray[np.uint8]
I64 = NDArray[np.int64]

#: points per read of the store (a ``WindowedStore`` evaluates a chunk outside its windows again)
CHUNK = 4096
#: Most rows of a plan's γ map: a path of more points is binned (a row then covers ~N / MAP_ROWS
#: points). Far above what any reader shows (``DISPLAY_COLUMNS``); 20 000 rows of 360 γ are 36 MB.
MAP_ROWS = 20_000
#: The point resolutions the map is shown at: the plot's columns (``report.plot.MAX_COLUMNS``) and
#: the preview page's (``report.preview_data.MAP_COLUMNS``). The bins of a long path's map refine
#: ``bin_edges(N, c)`` for each, so those readers show exactly what the whole map would give.
DISPLAY_COLUMNS: tuple[int, ...] = (1400, 400)

#: When several reasons fall into one bin, the one kept: higher rank wins.
#: by code: feasible .. joint step, collision (between the pose's own reasons and "joint step")
_REASON_RANK = np.array([0, 7, 6, 5, 4, 3, 1, 2], dtype=np.uint8)
_RANK_TO_CODE = np.argsort(_REASON_RANK).astype(np.uint8)  # rank -> code

#: Bins longer than this are reduced by ``reduceat`` (one pass per position is faster below it).
FOLD_PASSES = 64

ReachRows = Callable[[int, int], NDArray[np.bool_]]


def bin_edges(n: int, max_bins: int) -> I64:
    """Start indices of ``ceil(n / ceil(n / max_bins))`` equal bins over ``n`` items, plus ``n``
    (the last bin possibly shorter)."""
    if n <= 0:
        return np.zeros(1, dtype=np.int64)
    size = -(-n // max(int(max_bins), 1))
    return np.r_[np.arange(0, n, size, dtype=np.int64), n]


def map_point_edges(n: int) -> I64:
    """The point edges ``(K+1,)`` of the rows of the γ map of a path of ``n`` points: ``0..n`` (a
    row per point) when ``n <= MAP_ROWS``, else the union of ``bin_edges(n, c)`` for every
    ``DISPLAY_COLUMNS`` c and of equal bins filling the rest of ``MAP_ROWS`` (K <= MAP_ROWS).
    Where ``MAP_ROWS`` cannot hold the display bins as well (a tiny ``MAP_ROWS``), equal bins."""
    if n <= MAP_ROWS:
        return np.arange(n + 1, dtype=np.int64)
    spare = MAP_ROWS - sum(DISPLAY_COLUMNS)
    if spare < 1:
        return bin_edges(n, MAP_ROWS)
    # k sets of at most b_i bins have at most sum(b_i - 1) interior edges: <= MAP_ROWS rows
    parts = [bin_edges(n, spare), *(bin_edges(n, c) for c in DISPLAY_COLUMNS)]
    return np.unique(np.concatenate(parts))


def reduce_bins(
    kappa: NDArray[np.floating[Any]], reason: NDArray[np.integer[Any]], starts: I64, axis: int
) -> tuple[F32, U8]:
    """The map's one reduction rule: ``kappa`` and ``reason`` (equal shapes) reduced along ``axis``
    over the bins starting at ``starts`` (increasing, the first 0): per bin the smallest κ (NaN only
    if all are NaN) and the most severe reason (unreachable > joint limit > wrist > shoulder >
    elbow > collision > joint step), ``Reason.FEASIBLE`` only if every cell is feasible."""
    k = np.moveaxis(np.asarray(kappa, dtype=np.float32), axis, 0)
    rank = _REASON_RANK[np.moveaxis(np.asarray(reason, dtype=np.uint8), axis, 0)]
    k, rank = _fold(k, rank, np.asarray(starts, dtype=np.int64))
    return np.moveaxis(k, 0, axis), _RANK_TO_CODE[np.moveaxis(rank, 0, axis)]


def _fold(kappa: F32, rank: U8, starts: I64) -> tuple[F32, U8]:
    """``reduce_bins`` along axis 0 on reason ranks: ``(B, ...)`` for the bins that start at
    ``starts (B,)`` (the inputs themselves when every bin has one item). Short bins (the map's rows)
    by one pass per position in a bin, ten times faster than ``reduceat`` along axis 0; long bins
    by ``reduceat``."""
    sizes = np.diff(np.r_[starts, kappa.shape[0]])
    longest = int(sizes.max(initial=1))
    if longest == 1:
        return kappa, rank
    if longest > FOLD_PASSES:
        return np.fmin.reduceat(kappa, starts, axis=0), np.maximum.reduceat(rank, starts, axis=0)
    k, r = kappa[starts], rank[starts]  # (B, ...) copies
    for t in range(1, longest):
        live = np.flatnonzero(sizes > t)
        at = starts[live] + t
        k[live] = np.fmin(k[live], kappa[at])
        r[live] = np.maximum(r[live], rank[at])
    return k, r


def reduce_map(gmap: GammaMap, max_point_bins: int, max_gamma_bins: int) -> tuple[F32, U8, I64, I64]:
    """The map ``gmap`` as a reader shows it: its rows reduced by ``reduce_bins`` to at most
    ``max_point_bins × max_gamma_bins`` cells.

    Returns ``(kappa (n, m) float32, reason (n, m) uint8, point_edges (n+1,), gamma_edges (m+1,))``,
    ``point_edges`` in CL points. The point bins are ``bin_edges(N, max_point_bins)`` wherever the
    rows have those edges (always for a map of one row per point, and for ``DISPLAY_COLUMNS``); an
    edge inside a row moves to the row's start, so a bin is always made of whole rows.
    """
    kap, rea, rows = gmap.kappa, gmap.reason, gmap.point_edges
    k, m = kap.shape
    wanted = bin_edges(gmap.points, max_point_bins)  # in points
    at = np.unique(np.searchsorted(rows, wanted, side="right") - 1)  # row indices, 0 .. K
    ge = bin_edges(m, max_gamma_bins)
    if k and at.size - 1 < k:
        kap, rea = reduce_bins(kap, rea, at[:-1], axis=0)
    if m and ge.size - 1 < m:
        kap, rea = reduce_bins(kap, rea, ge[:-1], axis=1)
    return kap, rea, rows[at], ge


def gamma_map(store: CandidateStore, branch: NDArray[np.int64], reach_rows: ReachRows) -> GammaMap:
    """The γ map of ``branch (N,)`` (each point on its own branch), with "joint step" where a pose
    is feasible but not reachable: ``reach_rows(a, z)`` gives the reachable γ ``(z - a, M)`` bool
    of points a..z-1. Read from the store ``CHUNK`` points at a time, each chunk reduced into the
    map's rows before the next is read."""
    n = int(branch.size)
    starts = np.flatnonzero(np.r_[True, np.diff(branch) != 0]) if n else np.zeros(0, dtype=np.int64)

    def chunks() -> Iterator[tuple[int, F32, U8]]:
        for lo, hi in zip(starts.tolist(), [*starts[1:].tolist(), n], strict=True):
            b = int(branch[lo])
            for a in range(lo, hi, CHUNK):  # in chunks: a windowed store evaluates them again
                z = min(hi, a + CHUNK)
                reason = store.reasons(a, z)[b]  # (L, M), a view of the store: never written
                step = (reason == Reason.FEASIBLE) & ~np.asarray(reach_rows(a, z), dtype=bool)
                yield a, store.kappa(b, a, z), np.where(step, np.uint8(Reason.JOINT_STEP), reason)

    return _build(n, store.M, chunks())


def map_of_chunks(n: int, m: int, chunks: Iterable[tuple[int, F32, U8]]) -> GammaMap:
    """The ``GammaMap`` of ``n`` points on ``m`` γ values folded from ``chunks`` ``(first point,
    kappa (L, m) float32, reason (L, m) uint8)``, in order and covering 0..n, "joint step" already
    set in the reasons: for a stage that reads the store itself."""
    return _build(n, m, chunks)


@dataclass(frozen=True)
class Piece:
    """Points ``a..z-1`` of the γ map of a path of ``n`` points folded into its rows ``i0..i0+K-1``
    (the rows that meet them; a row at either end may hold other points too, which another piece
    folds): ``kappa (K, M)`` float32 the smallest κ per row and γ, ``held (K, M)`` uint8 reason
    codes (a map of one row per point) or their ranks (a binned map), and the counts that stay
    exact over the cells (``_Tally``). Pieces of consecutive points combine into the map in
    ``map_of_pieces``: a stage may fold a part of the map before it knows which pieces the map
    takes (``summary``: every branch of a segment, while its candidates are read)."""

    n: int
    a: int
    z: int
    i0: int
    kappa: F32
    held: U8
    counts: I64
    not_evaluated: int
    kappa_lo: float
    kappa_hi: float
    dead: I64
    dead_counts: NDArray[np.int32]

    def nbytes(self) -> int:
        return int(self.kappa.nbytes + self.held.nbytes + self.dead.nbytes + self.dead_counts.nbytes)


def _edges(n: int) -> I64:
    """``map_point_edges(n)``, computed once per path length and setting (read only)."""
    return _edges_of(n, MAP_ROWS, DISPLAY_COLUMNS)


@functools.lru_cache(maxsize=8)
def _edges_of(n: int, rows: int, columns: tuple[int, ...]) -> I64:
    edges = map_point_edges(n)
    edges.setflags(write=False)
    return edges


def map_piece(n: int, m: int, a: int, kc: F32, rc: U8) -> Piece:
    """The ``Piece`` of points ``a .. a + L - 1`` of a path of ``n`` points: ``kc (L, m)`` κ and
    ``rc (L, m)`` reason codes, "joint step" already set."""
    z = a + kc.shape[0]
    if rc.shape != kc.shape or kc.shape[1:] != (m,) or a < 0 or z > n:
        raise ValueError(f"map chunk of points {a}..{z - 1}: expected {m} γ values within 0..{n - 1}")
    if np.any(rc >= len(REASONS)):
        raise ValueError(f"map reason of points {a}..{z - 1} holds codes outside 0..{len(REASONS) - 1}")
    edges = _edges(n)
    tally = _Tally()
    tally.add(a, kc, rc)
    if edges.size - 1 == n:  # a row per point: the chunk is its rows
        i0, kr, rr = a, np.asarray(kc, dtype=np.float32), np.asarray(rc, dtype=np.uint8)
    else:
        i0 = int(np.searchsorted(edges, a, side="right")) - 1  # the row holding point a
        i1 = int(np.searchsorted(edges, z, side="left"))  # rows i0..i1-1 meet a..z-1
        kr, rr = _fold(kc, np.take(_REASON_RANK, rc), np.maximum(edges[i0:i1], a) - a)
    empty = np.zeros((0, len(REASONS)), dtype=np.int32)
    return Piece(
        n=n, a=a, z=z, i0=i0, kappa=kr, held=rr, counts=tally.counts, not_evaluated=tally.not_evaluated,
        kappa_lo=float(tally.lo), kappa_hi=float(tally.hi),
        dead=np.concatenate(tally.dead) if tally.dead else np.zeros(0, dtype=np.int64),
        dead_counts=np.concatenate(tally.dead_counts) if tally.dead_counts else empty,
    )


def map_of_pieces(n: int, m: int, pieces: Iterable[Piece]) -> GammaMap:
    """The ``GammaMap`` of ``n`` points on ``m`` γ values from ``pieces`` (``map_piece``) in
    order and covering 0..n: the same map as the chunks of those points would give."""
    edges = _edges(n)
    rows = edges.size - 1
    whole = rows == n  # a row per point: the pieces are the map
    kappa = np.full((rows, m), np.nan, dtype=np.float32)  # (K, M)
    held = np.zeros((rows, m), dtype=np.uint8)  # (K, M) reason codes (whole) or their ranks (binned)
    tally = _Tally()
    done = 0
    for pc in pieces:
        if pc.a != done or pc.n != n or pc.kappa.shape[1:] != (m,):
            raise ValueError(
                f"map chunk of points {pc.a}..{pc.z - 1}: expected point {done} on, {m} γ values"
            )
        done = pc.z
        tally.join(pc)
        i1 = pc.i0 + pc.kappa.shape[0]
        if whole:
            kappa[pc.i0 : i1], held[pc.i0 : i1] = pc.kappa, pc.held
            continue
        np.fmin(kappa[pc.i0 : i1], pc.kappa, out=kappa[pc.i0 : i1])  # a row split between pieces
        np.maximum(held[pc.i0 : i1], pc.held, out=held[pc.i0 : i1])
    if done != n:
        raise ValueError(f"the map's chunks cover points 0..{done - 1} of {n}")
    return tally.map(kappa, held if whole else np.take(_RANK_TO_CODE, held), edges)


def full_map(kappa: NDArray[np.floating[Any]], reason: NDArray[np.integer[Any]]) -> GammaMap:
    """The ``GammaMap`` of a whole map ``kappa (N, M)`` float32 N/µm, ``reason (N, M)`` codes (a
    plan made by hand; the reference the tests compare a streamed map with)."""
    kap = np.asarray(kappa, dtype=np.float32)
    rea = np.asarray(reason, dtype=np.uint8)
    if kap.shape != rea.shape or kap.ndim != 2:
        raise ValueError(f"map kappa {kap.shape} and reason {rea.shape} must be equal 2-D shapes")
    n = kap.shape[0]
    return _build(n, kap.shape[1], ((a, kap[a:a + CHUNK], rea[a:a + CHUNK]) for a in range(0, n, CHUNK)))


def empty_map(m: int) -> GammaMap:
    """A map without rows, ``(0, m)`` (a plan whose map is made later, or of no points)."""
    return full_map(np.zeros((0, m), dtype=np.float32), np.zeros((0, m), dtype=np.uint8))


def _build(n: int, m: int, chunks: Iterable[tuple[int, F32, U8]]) -> GammaMap:
    """Fold the chunks ``(first point, kappa (L, M), reason (L, M))``, in order and covering
    0..n, into the rows of ``map_point_edges(n)`` and the exact counts (piece by piece)."""
    return map_of_pieces(n, m, (map_piece(n, m, a, kc, rc) for a, kc, rc in chunks))


class _Tally:
    """The counts of a map that stay exact over every (point, γ) cell, added chunk by chunk."""

    def __init__(self) -> None:
        self.counts = np.zeros(len(REASONS), dtype=np.int64)
        self.not_evaluated = 0
        self.lo, self.hi = np.inf, -np.inf
        self.dead: list[I64] = []
        self.dead_counts: list[NDArray[np.int32]] = []

    def add(self, a: int, kc: F32, rc: U8) -> None:
        """Count points ``a .. a + L - 1``: ``kc (L, M)`` κ, ``rc (L, M)`` reason codes."""
        self.counts += [np.count_nonzero(rc == c) for c in range(len(REASONS))]
        finite = np.isfinite(kc)
        self.not_evaluated += int(np.count_nonzero(~finite & (rc == Reason.FEASIBLE)))
        if kc.size:
            lo, hi = float(np.fmin.reduce(kc, axis=None)), float(np.fmax.reduce(kc, axis=None))
            if not (np.isfinite(lo) and np.isfinite(hi)):  # no κ in the chunk, or an infinite one
                vals = kc[finite]
                lo, hi = (float(vals.min()), float(vals.max())) if vals.size else (np.inf, -np.inf)
            self.lo, self.hi = min(self.lo, lo), max(self.hi, hi)
        dead = np.flatnonzero(np.all(rc != Reason.FEASIBLE, axis=1))
        if dead.size:  # points without a feasible γ: their reasons per point, exactly
            sub = rc[dead]  # (P, M)
            self.dead.append(a + dead)
            per = [np.count_nonzero(sub == c, axis=1) for c in range(len(REASONS))]
            self.dead_counts.append(np.stack(per, axis=1).astype(np.int32))  # (P, R)

    def join(self, pc: Piece) -> None:
        """Count a piece's points (its counts, made by ``add``)."""
        self.counts = self.counts + pc.counts
        self.not_evaluated += pc.not_evaluated
        self.lo, self.hi = min(self.lo, pc.kappa_lo), max(self.hi, pc.kappa_hi)
        if pc.dead.size:
            self.dead.append(pc.dead)
            self.dead_counts.append(pc.dead_counts)

    def map(self, kappa: F32, reason: U8, edges: I64) -> GammaMap:
        """The ``GammaMap`` of the rows ``kappa``, ``reason`` over ``edges`` with these counts."""
        empty = np.zeros((0, len(REASONS)), dtype=np.int32)
        return GammaMap(
            kappa=kappa,
            reason=reason,
            point_edges=edges,
            counts=self.counts,
            not_evaluated=self.not_evaluated,
            kappa_range=(self.lo, self.hi) if self.lo <= self.hi else None,
            infeasible=np.concatenate(self.dead) if self.dead else np.zeros(0, dtype=np.int64),
            infeasible_counts=np.concatenate(self.dead_counts) if self.dead_counts else empty,
        )
