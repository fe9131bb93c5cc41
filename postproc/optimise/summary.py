"""What the last pass needs of a segment, taken while the programme reads its candidates
(docs/method.md §5.5): a windowed run (``evaluate.WindowedStore``) evaluates a segment's
candidates when ``choose`` reads them; instead of evaluating them once more for the γ map and the
baselines (``lastpass``), ``choose`` keeps per (segment, live branch) the baselines' grid paths and
the segment's part of the γ map already folded into the map's rows (``maps.Piece``): small beside
the candidates (the map has at most ``maps.MAP_ROWS`` rows), and combined once the plan's branch
is known. A summary is used only while nothing the store recorded since (a forbidden γ, a wind-up
seam's masks) touches its points; else the last pass reads that segment again.

``summarise(problem, w, off, lo, hi, branches)`` makes the summaries of one segment; ``Summaries``
keeps them by ``(lo, hi, branch)``."""

from __future__ import annotations

import threading
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.optimise import baselines, dp, maps
from postproc.optimise.evaluate import WindowedStore
from postproc.optimise.plan import Reason
from postproc.optimise.problem import Problem
from postproc.optimise.store import SUMMARY_BYTES, CandidateStore

F32 = NDArray[np.float32]
U8 = NDArray[np.uint8]
I64 = NDArray[np.int64]
#: a store's writes so far: (forbidden points, mask edits) (``WindowedStore.version``)
Version = tuple[int, int]


@dataclass(frozen=True)
class SegmentSummary:
    """One (segment ``lo``..hi, branch): the grid paths ``(L,)`` of the ``baselines.NAMES`` (−1 where
    none), the map row of its first point ``head_kappa``, ``head_reason`` ``(M,)`` (a segment that
    shares its first point with the one before leaves that row to it) and the ``maps.Piece`` of
    its other points (None for a segment of one point). The reasons carry "joint step" where a pose
    is feasible but not reachable along the segment (as the final paths' reach gives)."""

    lo: int
    paths: tuple[NDArray[np.signedinteger], ...]
    head_kappa: F32
    head_reason: U8
    rest: maps.Piece | None

    def nbytes(self) -> int:
        rest = 0 if self.rest is None else self.rest.nbytes()
        return sum(p.nbytes for p in self.paths) + self.head_kappa.nbytes + self.head_reason.nbytes + rest

    def pieces(self, n: int, first: bool) -> list[maps.Piece]:
        """The map pieces of the segment's points, its first point's row with them when ``first``."""
        out = []
        if first:
            M = self.head_kappa.size
            out.append(maps.map_piece(n, M, self.lo, self.head_kappa[None], self.head_reason[None]))
        if self.rest is not None:
            out.append(self.rest)
        return out


def summarise(
    problem: Problem,
    w: CandidateStore,
    off: int,
    lo: int,
    hi: int,
    branches: Mapping[int, tuple[int, NDArray[np.uint8] | None]],
) -> dict[int, SegmentSummary]:
    """The summaries of segment lo..hi from its window ``w`` (read at indices less ``off``):
    ``branches[b] = (u, reach)`` for every live branch b, u the branch whose programme serves it
    (itself, or its identical wrist twin) and ``reach`` u's reachable γ bit-packed along γ
    (``(L, ceil(M / 8))``; None: computed here, as the final paths do for ``maxmin``)."""
    a, z = lo - off, hi - off
    n, M = problem.n, problem.M
    paths: dict[int, tuple[NDArray[np.signedinteger], ...]] = {}
    reach: dict[int, NDArray[np.bool_]] = {}
    small = np.int16 if M < 1 << 15 else np.int64
    out: dict[int, SegmentSummary] = {}
    reasons = w.reasons(a, z)
    for b, (u, packed) in sorted(branches.items()):
        if u not in paths:
            got = baselines.segment_paths(problem, w, off, u, lo, hi)
            paths[u] = tuple(p.astype(small) for p in got)
            if packed is None:
                reach[u] = dp.reachable(w.kappa(u, a, z), w.masks(u, a, z), problem.D)
            else:
                reach[u] = np.unpackbits(packed, axis=1, count=M).astype(bool)
        kap = w.kappa(b, a, z)  # (L, M), NaN where infeasible
        rea = reasons[b]
        rc = np.where((rea == Reason.FEASIBLE) & ~reach[u], np.uint8(Reason.JOINT_STEP), rea)
        rest = maps.map_piece(n, M, lo + 1, kap[1:], rc[1:]) if hi - lo > 1 else None
        out[b] = SegmentSummary(lo, paths[u], kap[0].copy(), rc[0].copy(), rest)
    return out


class Summaries:
    """The ``SegmentSummary`` of every (segment, branch) that ``choose`` read from a
    ``WindowedStore``, with the store's ``Version`` at the read (thread-safe)."""

    def __init__(self, store: WindowedStore, max_bytes: int | None = None) -> None:
        self.store = store
        self.max_bytes = SUMMARY_BYTES if max_bytes is None else max_bytes
        self._kept: dict[tuple[int, int, int], tuple[Version, SegmentSummary]] = {}
        self._bytes = 0
        self._lock = threading.Lock()

    def add(self, lo: int, hi: int, version: Version, got: Mapping[int, SegmentSummary]) -> None:
        """Keep the summaries of segment lo..hi taken at ``version`` (in place of those kept for
        the same branches before), unless they would take the kept bytes beyond ``max_bytes``
        (``store.SUMMARY_BYTES``: the last pass reads it again)."""
        size = _bytes(got.values())
        with self._lock:
            old = [self._kept[lo, hi, b][1] for b in got if (lo, hi, b) in self._kept]
            freed = _bytes(old)
            if self._bytes - freed + size > self.max_bytes:
                return
            for b, s in got.items():
                self._kept[lo, hi, b] = (version, s)
            self._bytes += size - freed

    def get(self, lo: int, hi: int, b: int) -> SegmentSummary | None:
        """The summary of segment lo..hi on branch b if the store has not changed on its points
        since it was taken, else None."""
        with self._lock:
            kept = self._kept.get((lo, hi, b))
        if kept is None or self.store.changed_since(kept[0], lo, hi):
            return None
        return kept[1]

    def keep_only(self, segs: Iterable[tuple[int, int]]) -> None:
        """Drop the summaries of segments not among ``segs`` (merged away by the rounds)."""
        keep = set(segs)
        with self._lock:
            for key in [key for key in self._kept if (key[0], key[1]) not in keep]:
                del self._kept[key]
            self._bytes = self._count()

    def nbytes(self) -> int:
        """Bytes of the kept summaries (a path array shared by wrist twins counted once)."""
        with self._lock:
            return self._count()

    def _count(self) -> int:
        return _bytes(s for _, s in self._kept.values())


def _bytes(got: Iterable[SegmentSummary]) -> int:
    """Bytes of the summaries ``got``, a path array shared by wrist twins counted once."""
    got = list(got)
    paths = {id(p): p.nbytes for s in got for p in s.paths}
    return sum(paths.values()) + sum(s.nbytes() - sum(p.nbytes for p in s.paths) for s in got)
