"""The collision model's fast kernels (coordinate by coordinate) give the values of their readable
whole-array forms: the field's and the broad phase's node lookups, the point-box distance and the
block query's capsule motion. They sum the squares in the order numpy's einsum sums them on our
machines (bit for bit there); a CPU whose einsum sums in another order differs in the last bit
only, hence the tolerance of a few ulps."""

from __future__ import annotations

import numpy as np
import trimesh

from postproc.collision.block import _sq_dist
from postproc.collision.broad import UnionBound
from postproc.collision.field import SQRT3_2, DistanceField, build_field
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
