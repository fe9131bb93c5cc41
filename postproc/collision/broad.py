"""The broad phase: one coarse grid of the whole cell that bounds the clearance to every obstacle.

``build_union(bounds, margins, lo, hi, spacing, band) -> UnionBound``: at each node ``g`` of a grid
over the obstacles' bounding boxes plus ``band``, ``U(g) = min_j (d_j(g) − margin_j)`` from lower
bounds ``d_j`` of each obstacle's distance (exact for boxes, the distance field for meshes). Distance
is 1-Lipschitz, so ``clearance(x) ≥ U(g) − |x − g|`` for the node nearest to ``x``; outside the grid
every obstacle is at least ``band`` away. One lookup per capsule (at its centre, minus half its length
and its radius) then tells whether it can come within ``EXACT_BELOW`` of anything at all.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
MAX_NODES = 8_000_000


@dataclass(frozen=True)
class UnionBound:
    """``U (nx, ny, nz)`` float32 m at ``origin + h · (i, j, k)`` (base frame); ``far`` m: the bound
    for points outside the grid."""

    U: NDArray[np.float32]
    origin: Array
    h: float
    far: float

    def lower_bound(self, x: Array) -> Array:
        """``x (..., 3)`` base frame -> ``(...)`` a lower bound of the clearance (distance minus
        margin) to every obstacle."""
        x = np.asarray(x, dtype=float)
        dims = self.U.shape
        flat = np.zeros(x.shape[:-1])  # the nearest node's flat index (exact in float64)
        off2 = np.zeros(x.shape[:-1])
        inside = np.ones(x.shape[:-1], dtype=bool)
        for k in range(3):  # coordinate by coordinate: (n, 3) against (3,) loops run 3 elements at a time
            f = (x[..., k] - self.origin[k]) / self.h
            ic = np.rint(f)
            inside &= (ic >= 0) & (ic <= dims[k] - 1)
            np.clip(ic, 0, dims[k] - 1, out=ic)
            f -= ic
            f *= f
            off2 += f
            flat += ic * float(np.prod(dims[k + 1 :]))
        node = self.U.reshape(-1).take(flat.astype(np.intp)).astype(float)
        off = np.sqrt(off2) * self.h
        return np.where(inside, node - off, self.far)


def build_union(
    bounds: Sequence[Callable[[Array], Array]],
    margins: Array,
    lo: Array,
    hi: Array,
    spacing: float,
    band: float,
) -> UnionBound:
    """``bounds[j](x (n, 3)) -> (n,)`` lower bounds of the distance to obstacle j (base frame),
    ``margins (n_obstacles,)`` m, ``lo, hi (3,)`` the box that holds every obstacle."""
    h = float(spacing)
    origin = np.asarray(lo, dtype=float) - band
    shape = np.floor((np.asarray(hi, dtype=float) + band - origin) / h).astype(np.int64) + 2
    while int(np.prod(shape)) > MAX_NODES:  # a huge cell: coarser, never refused
        h *= 1.25
        shape = np.floor((np.asarray(hi, dtype=float) + band - origin) / h).astype(np.int64) + 2
    axes = [origin[k] + h * np.arange(shape[k]) for k in range(3)]
    U = np.full(tuple(int(s) for s in shape), np.inf, dtype=np.float32)
    X, Y = np.meshgrid(axes[0], axes[1], indexing="ij")
    for k, z in enumerate(axes[2]):  # one z slice at a time keeps the scratch small
        pts = np.stack([X.ravel(), Y.ravel(), np.full(X.size, z)], axis=1)
        layer = np.full(X.size, np.inf)
        for j, fn in enumerate(bounds):
            layer = np.minimum(layer, fn(pts) - float(margins[j]))
        U[:, :, k] = layer.reshape(X.shape)
    far = float(band - (np.max(margins) if len(margins) else 0.0))
    return UnionBound(U=U, origin=origin, h=h, far=far)
