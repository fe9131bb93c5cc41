"""A distance field of a triangle mesh on a regular grid, with a guaranteed lower bound.

``build_field(vertices, faces, spacing, band) -> DistanceField``, prepared once per obstacle:

1. **Inside.** Every grid column (x, y) is intersected with the triangles (scan-line parity of a
   closed mesh): a node is inside the solid when an odd number of crossings lie below it.
2. **Surface.** Each triangle is sampled on a barycentric lattice no coarser than half the grid
   spacing ``h``; the node nearest to each sample is marked. Every point of the surface is then
   within ``h/2 + h√3/2`` of a marked node.
3. **Distance.** The exact Euclidean distance transform (scipy) of the marked and inside nodes
   gives, at every node ``g``, the distance ``d_O(g)`` to the nearest marked node. With
   ``δ = h/2 + h√3/2`` the true distance to the solid satisfies ``d(g) ≥ d_O(g) − δ``; the field
   stores ``L(g) = d_O(g) − δ`` (float32, negative inside).

A query point ``x`` takes its nearest node ``g`` (outside the grid, which spans the mesh's bounding
box plus ``band``, the nearest node on the grid's edge): ``d(x) ≥ L(g) − |x − g|`` (distance is
1-Lipschitz), and never less than the distance to the mesh's bounding box. So ``lower_bound``
never exceeds the true distance, and it is at most ``2δ + h√3/2 ≈ 3.6 h`` below it (beyond the fine
band, the same of the coarse field). Meshes need not be closed for the surface distance; an open
mesh has no inside (its inside test is skipped, with the mesh treated as a shell).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

Array = NDArray[np.float64]
MAX_NODES = 60_000_000  # refuse grids larger than this (memory: 4 bytes per node plus EDT scratch)
SQRT3_2 = float(np.sqrt(3.0) / 2.0)
_RAY_SHIFT = (0.1234567e-3, 0.2345671e-3)  # × h: keeps the inside rays off vertices and edges


@dataclass(frozen=True)
class DistanceField:
    """``L (nx, ny, nz)`` float32 lower bounds of the distance to the solid at the nodes
    ``origin + h · (i, j, k)`` (m, in the mesh's own frame); ``lo, hi (3,)`` the mesh's bounding
    box; ``delta`` m the node error bound (module docstring); ``closed``: the inside was filled."""

    L: NDArray[np.float32]
    origin: Array
    h: float
    lo: Array
    hi: Array
    delta: float
    closed: bool
    coarse: DistanceField | None = None  # a coarser field over a wider band, for points outside this one

    @property
    def shape(self) -> tuple[int, int, int]:
        s = self.L.shape
        return (int(s[0]), int(s[1]), int(s[2]))

    def lower_bound(self, x: Array) -> Array:
        """``x (..., 3)`` m in the mesh frame -> ``(...)`` a lower bound of the distance to the
        solid (negative: inside, or too close to tell)."""
        return self.bounds(x)[0]

    def bounds(self, x: Array) -> tuple[Array, Array]:
        """``x (..., 3)`` -> ``(lower, upper)`` bounds of the distance to the solid. The upper bound
        is the nearest node's ``L + delta + h√3/2`` (a marked node lies within h√3/2 of the surface)
        plus the distance to it, where this grid answers; +inf elsewhere."""
        x = np.asarray(x, dtype=float)
        shape = x.shape[:-1]
        X = x.reshape(-1, 3)
        n = X.shape[0]
        # one coordinate at a time: numpy's loops over an (n, 3) array broadcast against a (3,)
        # one run 3 elements long, which costs twice the arithmetic itself
        dims = self.shape
        stride = (float(dims[1] * dims[2]), float(dims[2]), 1.0)
        flat = np.zeros(n)  # the nearest node's flat index (exact in float64)
        off2 = np.zeros(n)  # squared distance to it, in grid units
        box2 = np.zeros(n)  # squared distance to the mesh's bounding box
        outside = np.zeros(n, dtype=bool)
        node_k = np.empty(n)
        for k in (0, 2, 1):  # the squares summed in numpy's einsum order: the same bounds bit for bit
            xk = X[:, k]
            f = xk - self.origin[k]
            f *= 1.0 / self.h
            c = np.rint(f)
            np.clip(c, 0.0, float(dims[k] - 1), out=node_k)
            outside |= node_k != c
            f -= node_k
            f *= f
            off2 += f
            node_k *= stride[k]
            flat += node_k
            e = self.lo[k] - xk
            np.maximum(e, xk - self.hi[k], out=e)
            np.maximum(e, 0.0, out=e)
            e *= e
            box2 += e
        node = self.L.reshape(-1).take(flat.astype(np.intp)).astype(float)
        off = np.sqrt(off2)
        off *= self.h  # to the nearest node (outside: the grid's edge)
        lower = node - off
        np.maximum(lower, np.sqrt(box2), out=lower)
        np.maximum(node, 0.0, out=node)
        node += self.delta + SQRT3_2 * self.h
        node += off
        upper = node
        if outside.any():
            upper[outside] = np.inf
            if self.coarse is not None:
                lo_c, hi_c = self.coarse.bounds(X[outside])
                lower[outside] = np.maximum(lower[outside], lo_c)
                upper[outside] = hi_c
        return lower.reshape(shape), upper.reshape(shape)

    def error_bound(self, x: Array) -> Array:
        """``x (..., 3)`` -> ``(...)`` m: how far below the true distance ``lower_bound`` may be at
        ``x`` (``2·delta + h√3/2`` of the grid that answers there; the bounding-box distance beyond)."""
        x = np.asarray(x, dtype=float)
        f = (x - self.origin) / self.h
        outside = np.any((f < -0.5) | (f > np.array(self.shape) - 0.5), axis=-1)
        own = 2 * self.delta + SQRT3_2 * self.h
        far = self.coarse.error_bound(x) if self.coarse is not None else np.full(x.shape[:-1], np.inf)
        return np.asarray(np.where(outside, far, own))


def _inside_nodes(tri: Array, origin: Array, h: float, shape: tuple[int, int, int]) -> NDArray[np.bool_]:
    """Scan-line parity along z for every node: True inside a closed mesh."""
    nx, ny, nz = shape
    inside = np.zeros(shape, dtype=bool)
    v0, v1, v2 = tri[:, 0], tri[:, 1], tri[:, 2]
    shift = np.array(_RAY_SHIFT) * h
    lo = np.floor((tri[:, :, :2].min(axis=1) - origin[:2] - shift) / h).astype(np.int64) + 1
    hi = np.floor((tri[:, :, :2].max(axis=1) - origin[:2] - shift) / h).astype(np.int64)
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, [nx - 1, ny - 1])
    cnt_x = np.maximum(hi[:, 0] - lo[:, 0] + 1, 0)
    cnt_y = np.maximum(hi[:, 1] - lo[:, 1] + 1, 0)
    cnt = cnt_x * cnt_y
    if cnt.sum() == 0:
        return inside
    t_idx = np.repeat(np.arange(tri.shape[0]), cnt)
    start = np.repeat(np.cumsum(cnt) - cnt, cnt)
    k = np.arange(t_idx.size) - start
    ci = lo[t_idx, 0] + k // cnt_y[t_idx]
    cj = lo[t_idx, 1] + k % cnt_y[t_idx]
    px = origin[0] + ci * h + shift[0]
    py = origin[1] + cj * h + shift[1]
    a, b, c = v0[t_idx], v1[t_idx], v2[t_idx]
    # barycentric coordinates of (px, py) in the projected triangle
    d = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
    ok = np.abs(d) > 1e-18
    d = np.where(ok, d, 1.0)
    w0 = ((b[:, 1] - c[:, 1]) * (px - c[:, 0]) + (c[:, 0] - b[:, 0]) * (py - c[:, 1])) / d
    w1 = ((c[:, 1] - a[:, 1]) * (px - c[:, 0]) + (a[:, 0] - c[:, 0]) * (py - c[:, 1])) / d
    w2 = 1.0 - w0 - w1
    hit = ok & (w0 >= 0) & (w1 >= 0) & (w2 >= 0)
    z = w0 * a[:, 2] + w1 * b[:, 2] + w2 * c[:, 2]
    col = (ci * ny + cj)[hit]
    zh = (z[hit] - origin[2]) / h  # crossing height in node units
    # node k of a column lies above the crossings with zh < k, i.e. from k = floor(zh) + 1 up: count
    # the crossings starting at each node, sum them up each column, and take the parity
    k0 = np.clip(np.floor(zh) + 1, 0, nz).astype(np.int64)
    starts = np.bincount(col * (nz + 1) + k0, minlength=nx * ny * (nz + 1)).reshape(nx * ny, nz + 1)
    below = np.cumsum(starts[:, :nz], axis=1)
    inside[:] = (below % 2 == 1).reshape(nx, ny, nz)
    return inside


def _surface_nodes(tri: Array, origin: Array, h: float, shape: tuple[int, int, int]) -> NDArray[np.bool_]:
    """Nodes nearest to a lattice of samples on every triangle, spacing <= h/2."""
    marked = np.zeros(shape, dtype=bool)
    edges = np.stack(
        [
            np.linalg.norm(tri[:, 1] - tri[:, 0], axis=1),
            np.linalg.norm(tri[:, 2] - tri[:, 1], axis=1),
            np.linalg.norm(tri[:, 0] - tri[:, 2], axis=1),
        ],
        axis=1,
    ).max(axis=1)
    n_sub = np.maximum(1, np.ceil(edges / (0.5 * h)).astype(np.int64))
    lim = np.array(shape) - 1
    for n in np.unique(n_sub):
        sel = tri[n_sub == n]
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = (i + j) <= n
        u = (i[keep] / n)[None, :, None]
        v = (j[keep] / n)[None, :, None]
        pts = (
            sel[:, None, 0]
            + u * (sel[:, None, 1] - sel[:, None, 0])
            + v * (sel[:, None, 2] - sel[:, None, 0])
        )
        idx = np.rint((pts.reshape(-1, 3) - origin) / h).astype(np.intp)
        idx = np.clip(idx, 0, lim)
        marked[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    return marked


def build_field(
    vertices: Array,
    faces: NDArray[np.integer],
    spacing: float,
    band: float,
    *,
    coarse_band: float = 0.0,
    coarse_factor: int = 4,
) -> DistanceField:
    """``vertices (nv, 3)`` m, ``faces (nf, 3)`` vertex indices, grid ``spacing`` m, ``band`` m the
    margin of the grid around the mesh's bounding box -> ``DistanceField``. With ``coarse_band >
    band`` a second field at ``coarse_factor × spacing`` reaches that far (for the fat capsules of
    the arm, whose axes stay far from the surface). Raises ``ValueError`` for an empty mesh or a
    grid above ``MAX_NODES`` nodes (coarser spacing needed)."""
    coarse = None
    if coarse_band > band:
        coarse = build_field(vertices, faces, spacing * coarse_factor, coarse_band)
    V = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=np.int64)
    if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3 or F.shape[0] == 0:
        raise ValueError("a mesh needs vertices (n, 3) and at least one triangle (m, 3)")
    h = float(spacing)
    lo, hi = V.min(axis=0), V.max(axis=0)
    origin = lo - band
    shape_a = np.floor((hi + band - origin) / h).astype(np.int64) + 2
    shape = (int(shape_a[0]), int(shape_a[1]), int(shape_a[2]))
    nodes = shape[0] * shape[1] * shape[2]
    if nodes > MAX_NODES:
        raise ValueError(
            f"distance grid of {shape[0]}x{shape[1]}x{shape[2]} nodes at {h * 1000:g} mm is too large "
            f"(limit {MAX_NODES}): use a coarser collision resolution"
        )
    tri = V[F]  # (nf, 3, 3)
    occupied = _surface_nodes(tri, origin, h, shape)
    closed = _is_closed(F)
    if closed:
        occupied |= _inside_nodes(tri, origin, h, shape)
    dist = ndimage.distance_transform_edt(~occupied, sampling=h)
    delta = 0.5 * h + SQRT3_2 * h + float(np.hypot(*_RAY_SHIFT)) * h
    L = (np.asarray(dist) - delta).astype(np.float32)
    return DistanceField(L=L, origin=origin, h=h, lo=lo, hi=hi, delta=delta, closed=closed, coarse=coarse)


def _is_closed(F: NDArray[np.int64]) -> bool:
    """Every edge is shared by exactly two triangles (a closed, manifold surface)."""
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    key = e[:, 0] * (int(F.max()) + 1) + e[:, 1]  # one integer per undirected edge (a 1-D sort)
    _, counts = np.unique(key, return_counts=True)
    return bool(np.all(counts == 2))
