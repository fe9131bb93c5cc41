"""The collision model's fast kernels (coordinate by coordinate) give the values of their readable
whole-array forms: the field's and the broad phase's node lookups, the point-box distance and the
block query's capsule motion. They sum the squares in the order numpy's einsum sums them on our
machines (bit for bit there); a CPU whose einsum sums in another order differs in the last bit
only, hence the tolerance of a few ulps."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy import ndimage

from postproc.collision import field as field_module
from postproc.collision.block import _sq_dist
from postproc.collision.broad import UnionBound
from postproc.collision.field import (
    _RAY_SHIFT,
    SQRT3_2,
    DistanceField,
    _inside_nodes,
    _is_closed,
    build_field,
)
from postproc.collision.geometry import point_box_distance


def _field_bounds_reference(f: DistanceField, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``DistanceField.bounds`` as the formulas read, over whole (..., 3) arrays."""
    fx = (x - f.origin) * (1.0 / f.h)
    ic = np.rint(fx)
    cl = np.clip(ic, 0, np.array(f.shape) - 1)
    outside = np.any(cl != ic, axis=-1)
    node = f.L[tuple(cl.astype(np.intp)[..., k] for k in range(3))].astype(float)
    d = fx - cl
    off = np.sqrt(np.einsum("...k,...k->...", d, d)) * f.h
    e = np.maximum(np.maximum(f.lo - x, x - f.hi), 0.0)
    lower = np.maximum(node - off, np.sqrt(np.einsum("...k,...k->...", e, e)))
    upper = np.where(outside, np.inf, np.maximum(node, 0.0) + (f.delta + SQRT3_2 * f.h) + off)
    if f.coarse is not None and outside.any():
        lo_c, hi_c = _field_bounds_reference(f.coarse, x[outside])
        lower[outside] = np.maximum(lower[outside], lo_c)
        upper[outside] = hi_c
    return lower, upper


def test_field_bounds_are_the_formulas_inside_outside_and_in_the_coarse_band() -> None:
    mesh = trimesh.creation.torus(major_radius=0.2, minor_radius=0.06)
    f = build_field(mesh.vertices, mesh.faces, 0.01, 0.05, coarse_band=0.3)
    rng = np.random.default_rng(7)
    for shape in ((5000, 3), (40, 9, 3), (3,), (0, 3)):
        x = rng.uniform(-0.7, 0.7, shape)  # in the fine grid, the coarse band and beyond both
        lower, upper = f.bounds(x)
        ref_lo, ref_hi = _field_bounds_reference(f, x.reshape(-1, 3))
        assert lower.shape == upper.shape == shape[:-1]
        np.testing.assert_allclose(lower.ravel(), ref_lo, rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(upper.ravel(), ref_hi, rtol=1e-15, atol=1e-15)


def _field_reference(V: np.ndarray, F: np.ndarray, h: float, band: float) -> tuple[np.ndarray, np.ndarray]:
    """``build_field``'s marked nodes and ``L`` as its module docstring reads, over whole arrays:
    each triangle's lattice of samples (m, s, 3) rounded to its nearest node, the inside filled,
    and scipy's distance transform of the rest less ``delta``."""
    lo, hi = V.min(axis=0), V.max(axis=0)
    origin = lo - band
    shape = tuple(int(s) for s in np.floor((hi + band - origin) / h).astype(np.int64) + 2)
    tri = V[F]
    edges = np.linalg.norm(tri - np.roll(tri, -1, axis=1), axis=2).max(axis=1)
    n_sub = np.maximum(1, np.ceil(edges / (0.5 * h)).astype(np.int64))
    marked = np.zeros(shape, dtype=bool)
    for n in np.unique(n_sub):
        sel = tri[n_sub == n]
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = (i + j) <= n
        u, v = (i[keep] / n)[None, :, None], (j[keep] / n)[None, :, None]
        a = sel[:, None, 0]
        pts = a + u * (sel[:, None, 1] - a) + v * (sel[:, None, 2] - a)
        idx = np.clip(np.rint((pts.reshape(-1, 3) - origin) / h).astype(np.intp), 0, np.array(shape) - 1)
        marked[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    occupied = marked | _inside_nodes(tri, origin, h, shape) if _is_closed(F) else marked
    delta = 0.5 * h + SQRT3_2 * h + float(np.hypot(*_RAY_SHIFT)) * h
    L = (np.asarray(ndimage.distance_transform_edt(~occupied, sampling=h)) - delta).astype(np.float32)
    return marked, L


def test_field_build_is_the_formulas(monkeypatch: pytest.MonkeyPatch) -> None:
    """The surface marks coordinate by coordinate and the distances a slab at a time from scipy's
    feature transform: the same nodes and the same float32 values as the whole-array forms (elementwise
    IEEE arithmetic in the same order: no tolerance), with slabs of a few planes and a partial last one."""
    monkeypatch.setattr(field_module, "_SLAB_NODES", 3000)
    torus = trimesh.creation.torus(major_radius=0.2, minor_radius=0.06)
    box = trimesh.creation.box(extents=(0.3, 0.05, 0.11))  # triangles split finely, a straight edge
    shell = trimesh.creation.icosphere(subdivisions=2, radius=0.1)
    shell_F = shell.faces[: len(shell.faces) // 2]  # open: no inside
    for V, F, h, band in (
        (torus.vertices, torus.faces, 0.01, 0.05),
        (torus.vertices + 0.013, torus.faces, 0.0073, 0.031),
        (box.vertices, box.faces, 0.004, 0.02),
        (shell.vertices, shell_F, 0.006, 0.04),
    ):
        marked, L = _field_reference(np.asarray(V, float), np.asarray(F), h, band)
        f = build_field(V, F, h, band)
        assert f.closed == _is_closed(np.asarray(F))
        np.testing.assert_array_equal(f.L, L)
        tri = np.asarray(V, float)[np.asarray(F)]
        np.testing.assert_array_equal(field_module._surface_nodes(tri, f.origin, h, f.shape), marked)
        assert marked.any() and np.all(f.L[marked] < 0)  # the marked nodes: distance 0 less delta
        c = build_field(V, F, h, band, coarse_band=3 * band)
        assert c.coarse is not None and c.coarse.closed == f.closed
        np.testing.assert_array_equal(c.L, L)
        coarse_L = _field_reference(np.asarray(V, float), np.asarray(F), 4 * h, 3 * band)[1]
        np.testing.assert_array_equal(c.coarse.L, coarse_L)


def test_broad_phase_lookup_is_the_formula() -> None:
    rng = np.random.default_rng(8)
    grid = rng.uniform(-0.1, 1.0, (30, 20, 25)).astype(np.float32)
    U = UnionBound(U=grid, origin=np.array([-0.3, 0.1, -0.2]), h=0.04, far=0.5)
    x = rng.uniform(-0.6, 1.6, (4000, 3))
    f = (x - U.origin) / U.h
    ic = np.rint(f)
    inside = np.all((ic >= 0) & (ic <= np.array(U.U.shape) - 1), axis=-1)
    cl = np.clip(ic, 0, np.array(U.U.shape) - 1)
    ii = cl.astype(np.intp)
    ref = np.where(inside, grid[ii[:, 0], ii[:, 1], ii[:, 2]] - np.linalg.norm(f - cl, axis=-1) * U.h, U.far)
    assert inside.any() and not inside.all()
    np.testing.assert_allclose(U.lower_bound(x), ref, rtol=1e-15, atol=1e-15)


def test_point_box_distance_and_capsule_motion_are_the_einsums() -> None:
    rng = np.random.default_rng(9)
    p = rng.normal(size=(3000, 7, 3))
    half = np.abs(rng.normal(size=(3000, 1, 3)))
    q = np.maximum(np.abs(p) - half, 0.0)
    np.testing.assert_allclose(point_box_distance(p, half), np.sqrt(np.einsum("...k,...k->...", q, q)),
                               rtol=1e-15, atol=1e-15)
    X = rng.normal(size=(500, 11, 3))
    i, j = rng.integers(0, 500, 800), rng.integers(0, 500, 800)
    d = X[i] - X[j]
    np.testing.assert_allclose(_sq_dist(X, i, j), np.einsum("nkc,nkc->nk", d, d), rtol=1e-15, atol=1e-15)
