"""Exact distances between the primitives of the collision model, vectorised over batches.

A capsule is a segment ``a → b`` swept by a sphere of radius ``r``; its distance to anything is the
segment's distance minus ``r``. Everything here is exact (closed form), batch axis first:

* ``segment_segment_distance(a0, b0, a1, b1)``: closest distance of two batches of segments;
* ``point_box_distance(p, half)`` and ``segment_box_distance(a, b, half)``: to an axis-aligned
  box centred at the origin (points and segments already in the box frame), 0 inside;
* ``bounding_capsule(points)``: an enclosing capsule of a point cloud (for meshes of a URDF).

The segment–box distance minimises the convex, piecewise-quadratic ``f(t) = Σ_k max(0, |p_k(t)| −
e_k)²`` over t ∈ [0, 1]: between the (at most six) parameters where a coordinate crosses a face
plane ``f`` is one quadratic, so the minimum is the best of at most seven clipped vertex points.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
_EPS = 1e-300


def point_segment_distance(p: Array, a: Array, b: Array) -> Array:
    """``p, a, b (..., 3)`` -> ``(...)`` distance of ``p`` to the segment ``a b``."""
    d = b - a
    dd = np.einsum("...k,...k->...", d, d)
    t = np.clip(np.einsum("...k,...k->...", p - a, d) / np.maximum(dd, _EPS), 0.0, 1.0)
    return np.asarray(np.linalg.norm(a + t[..., None] * d - p, axis=-1))


def segment_segment_distance(a0: Array, b0: Array, a1: Array, b1: Array) -> Array:
    """``a0, b0, a1, b1 (..., 3)`` -> ``(...)`` closest distance between segments ``a0 b0`` and
    ``a1 b1`` (degenerate segments are points). The clamped closed form of the two-parameter
    least-squares problem, with the boundary cases re-projected."""
    d1 = b0 - a0
    d2 = b1 - a1
    r = a0 - a1
    a = np.einsum("...k,...k->...", d1, d1)
    e = np.einsum("...k,...k->...", d2, d2)
    f = np.einsum("...k,...k->...", d2, r)
    c = np.einsum("...k,...k->...", d1, r)
    b = np.einsum("...k,...k->...", d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-14 * np.maximum(a * e, _EPS), (b * f - c * e) / denom, 0.0)
    s = np.clip(np.nan_to_num(s), 0.0, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(e > _EPS, (b * s + f) / e, 0.0)
    # t outside [0, 1]: clamp it and recompute s for the clamped t
    t_c = np.clip(t, 0.0, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(t != t_c, np.where(a > _EPS, (t_c * b - c) / a, 0.0), s)
    s = np.clip(s, 0.0, 1.0)
    p0 = a0 + s[..., None] * d1
    p1 = a1 + t_c[..., None] * d2
    return np.asarray(np.linalg.norm(p0 - p1, axis=-1))


def point_box_distance(p: Array, half: Array) -> Array:
    """``p (..., 3)`` in the box frame, ``half (..., 3)`` half extents -> ``(...)`` distance, 0
    inside."""
    p, half = np.asarray(p), np.asarray(half)
    # coordinate by coordinate (an (n, 3) loop against a (3,) one runs 3 elements at a time), the
    # squares summed in numpy's einsum order: the same values bit for bit
    x, y, z = (np.maximum(np.abs(p[..., k]) - half[..., k], 0.0) for k in range(3))
    return np.asarray(np.sqrt((x * x + z * z) + y * y))


def segment_box_distance(a: Array, b: Array, half: Array) -> Array:
    """``a, b (..., 3)`` segment ends in the box frame, ``half (..., 3)`` -> ``(...)`` exact
    distance of the segment to the solid box (0 where they meet)."""
    a = np.asarray(a, dtype=float)
    d = np.asarray(b, dtype=float) - a
    half = np.broadcast_to(np.asarray(half, dtype=float), a.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = np.concatenate([(half - a) / d, (-half - a) / d], axis=-1)  # (..., 6)
    cross = np.where(np.isfinite(cross), np.clip(cross, 0.0, 1.0), 0.0)
    knots = np.sort(np.concatenate([np.zeros(a.shape[:-1] + (1,)), cross, np.ones(a.shape[:-1] + (1,))], -1))
    lo, hi = knots[..., :-1], knots[..., 1:]  # (..., 7) intervals
    mid = 0.5 * (lo + hi)
    pm = a[..., None, :] + mid[..., None] * d[..., None, :]  # (..., 7, 3)
    # active faces on each interval: sign of the violated face, 0 where inside the slab
    sign = np.where(pm > half[..., None, :], 1.0, np.where(pm < -half[..., None, :], -1.0, 0.0))
    target = sign * half[..., None, :]  # the face plane each active coordinate is pulled to
    act = sign != 0.0
    dk = np.where(act, d[..., None, :], 0.0)
    num = -np.sum(np.where(act, a[..., None, :] - target, 0.0) * dk, axis=-1)
    den = np.sum(dk * dk, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(den > _EPS, num / den, mid)
    t = np.clip(t, lo, hi)
    pt = a[..., None, :] + t[..., None] * d[..., None, :]
    dist = point_box_distance(pt, half[..., None, :])  # (..., 7)
    return np.asarray(dist.min(axis=-1))


def bounding_capsule(points: Array) -> tuple[Array, Array, float]:
    """``points (n, 3)`` -> ``(a (3,), b (3,), r)``: a capsule that encloses every point, its segment
    along the cloud's principal axis (not the smallest one, but within a few per cent of it for the
    elongated shapes robot links are)."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] == 0:
        raise ValueError(f"expected points (n, 3), got shape {pts.shape}")
    c = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - c, full_matrices=False)
    axis = vt[0]
    t = (pts - c) @ axis
    radial = np.linalg.norm((pts - c) - t[:, None] * axis, axis=1)
    r = float(radial.max())
    # shorten the segment so that the end caps still enclose: a point at (t, ρ) is inside the cap
    # about t_end when (t − t_end)² + ρ² ≤ r², i.e. t_end ≥ t − sqrt(r² − ρ²)
    slack = np.sqrt(np.maximum(r * r - radial * radial, 0.0))
    t_hi = float(np.max(t - slack))
    t_lo = float(np.min(t + slack))
    if t_lo > t_hi:
        t_lo = t_hi = 0.5 * (t_lo + t_hi)
    return c + t_lo * axis, c + t_hi * axis, r
