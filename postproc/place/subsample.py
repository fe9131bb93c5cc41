"""The CL points the coarse search looks at: every segment's first and last point, the path's
extremes (in space and in tool axis), and an even spread over the rest.

A placement is decided by the points nearest the ends of the arm's reach and the most tilted tool
axes, and these are extremes of the path: the points farthest along each of ``DIRECTIONS`` (their
convex hull, approximately) and the points whose tool axis leans farthest along each of them. The
segment ends are kept because the optimiser's branch and γ continuity are per segment. The rest of
the budget goes evenly along the path, so that the worst κ along it is seen too.

Each subsample point stands for the original points nearest to it along its segment (``weight``),
so that a weighted sum over the subsample estimates the sum over the path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: Points the coarse search evaluates, at most (segment ends of a path with more segments are
#: thinned to fit; extremes and segment starts always stay).
BUDGET = 256
MAX_POINTS = 1024


def _directions() -> F64:
    """``(26, 3)`` unit vectors: the faces, edges and corners of a cube."""
    d = np.array(
        [(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1) if (i, j, k) != (0, 0, 0)],
        dtype=float,
    )
    return d / np.linalg.norm(d, axis=1, keepdims=True)


DIRECTIONS = _directions()


@dataclass(frozen=True)
class Subsample:
    """``index (S,)`` sorted indices into the path, ``weight (S,)`` how many path points each
    stands for (they sum to N), ``gap (S,)`` path steps from the previous subsample point of the
    same segment (0 at a segment's first subsample point), ``kind (S,)`` why it was taken:
    bit 0 segment end, bit 1 position extreme, bit 2 tool-axis extreme, bit 3 spread."""

    index: I64
    weight: F64
    gap: I64
    kind: NDArray[np.uint8]

    def __len__(self) -> int:
        return int(self.index.size)


def choose(p: F64, z: F64, segment: NDArray[np.integer], budget: int = BUDGET) -> Subsample:
    """``p (N, 3)`` tool tips and ``z (N, 3)`` tool-frame z axes (any one frame), ``segment (N,)``
    -> the ``Subsample`` (see the module docstring); deterministic."""
    n = p.shape[0]
    if n == 0:
        e = np.zeros(0, dtype=np.int64)
        return Subsample(e, np.zeros(0), e, np.zeros(0, dtype=np.uint8))
    seg = np.asarray(segment)
    kind = np.zeros(n, dtype=np.uint8)
    starts = np.flatnonzero(np.r_[True, seg[1:] != seg[:-1]])
    ends = np.r_[starts[1:] - 1, n - 1]
    kind[starts] |= 1
    room = MAX_POINTS - starts.size
    if ends.size <= room:
        kind[ends] |= 1
    elif room > 0:  # a path of very many segments: their last points thinned evenly
        kind[ends[np.linspace(0, ends.size - 1, room).astype(np.int64)]] |= 1
    kind[np.argmax(p @ DIRECTIONS.T, axis=0)] |= 2
    kind[np.argmax(z @ DIRECTIONS.T, axis=0)] |= 4
    rest = budget - int(np.count_nonzero(kind))
    others = np.flatnonzero(kind == 0)
    if rest > 0 and others.size:
        pick = np.unique(np.linspace(0, others.size - 1, min(rest, others.size)).round().astype(np.int64))
        kind[others[pick]] |= 8
    index = np.flatnonzero(kind).astype(np.int64)
    # each path point goes to the nearest subsample point of its segment (ties to the earlier)
    s_seg = seg[index]
    pos = np.searchsorted(index, np.arange(n), side="right") - 1  # subsample point at or before
    pos = np.maximum(pos, 0)
    nxt = np.minimum(pos + 1, index.size - 1)
    before_ok = s_seg[pos] == seg
    after_ok = (s_seg[nxt] == seg) & (index[nxt] >= np.arange(n))
    d_before = np.where(before_ok, np.arange(n) - index[pos], np.iinfo(np.int64).max)
    d_after = np.where(after_ok, index[nxt] - np.arange(n), np.iinfo(np.int64).max)
    owner = np.where(d_after < d_before, nxt, pos)
    weight = np.bincount(owner, minlength=index.size).astype(float)
    gap = np.zeros(index.size, dtype=np.int64)
    same = np.r_[False, s_seg[1:] == s_seg[:-1]]
    gap[same] = np.diff(index)[same[1:]]
    return Subsample(index=index, weight=weight, gap=gap, kind=kind[index])


def summed_steps(lim: F64, sub: Subsample) -> F64:
    """``lim (N, 6)`` the allowed joint step into each path point (inf at segment starts) ->
    ``(S, 6)`` the allowed step from each subsample point's predecessor to it: the sum over the
    path steps between them (inf at a segment's first subsample point). A plan that keeps every
    step of the path within ``lim`` keeps these too (triangle inequality)."""
    finite = np.where(np.isfinite(lim), lim, 0.0)
    c = np.vstack([np.zeros((1, lim.shape[1])), np.cumsum(finite, axis=0)])  # (N + 1, 6)
    idx = sub.index
    prev = idx - sub.gap
    out = c[idx + 1] - c[prev + 1]
    out[sub.gap == 0] = np.inf
    return np.asarray(out)
