"""Geometry of the CL records that are not straight lines: frames (MSYS, CSYS), arcs (CIRCLE,
MOVARC) and NURBS, all in metres. Each function raises ``ValueError`` with a user-readable reason;
the interpreter turns that into a :class:`~postproc.errors.ClsfError` with the line.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

#: Length and orthogonality tolerance of frame axes (NX writes 7 decimals).
FRAME_TOL = 1e-3
#: Smallest tolerance used to linearise or check curves, m (0.1 µm): guards against a record
#: tolerance of 0 (or 1e-300) that would ask for an unbounded number of points.
MIN_TOL = 1e-7
#: Check tolerance for points that should lie on a curve, m: CAM systems round to 4 decimals.
MIN_CHECK_TOL = 1e-6
#: Largest number of points one arc or NURBS may expand into.
MAX_POINTS = 200_000
#: Arcs with at most this many points are computed with plain floats.
_SMALL = 64


def msys_frame(values: Sequence[float], scale: float) -> NDArray[np.float64]:
    """NX ``MSYS/ox,oy,oz, xi,xj,xk, yi,yj,yk`` -> ``wobj_T_mcs (4, 4)`` m.

    The X and Y axes must be unit and orthogonal within 1e-3; they are then orthonormalised
    (Gram-Schmidt) and z = x × y. A z axis pointing down is kept as it is.
    """
    if len(values) != 9:
        raise ValueError(f"MSYS needs 9 values (origin, X axis, Y axis), found {len(values)}")
    v = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(v)):
        raise ValueError("MSYS has a value that is not a finite number")
    origin, x, y = v[0:3], v[3:6], v[6:9]
    for name, a in (("X", x), ("Y", y)):
        n = float(np.linalg.norm(a))
        if abs(n - 1.0) > FRAME_TOL:
            raise ValueError(f"MSYS {name} axis has length {n:.6g}, not 1 (±{FRAME_TOL:g})")
    if abs(float(x @ y)) > FRAME_TOL:
        raise ValueError(f"MSYS X and Y axes are not orthogonal (x·y = {float(x @ y):.6g})")
    x = x / np.linalg.norm(x)
    y = y - (y @ x) * x
    y = y / np.linalg.norm(y)
    z = np.cross(x, y)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, origin * scale
    return T


def csys_frame(values: Sequence[float], scale: float) -> NDArray[np.float64]:
    """APT ``CSYS/`` 12 values: the 3×4 matrix ``[R | t]`` row by row -> ``(4, 4)`` m.

    R must be a rotation within 1e-3 (orthonormal, det +1); it is then projected onto the
    nearest rotation (SVD).
    """
    if len(values) != 12:
        raise ValueError(f"CSYS needs 12 values (a 3×4 matrix, row by row), found {len(values)}")
    m = np.asarray(values, dtype=np.float64).reshape(3, 4)
    if not np.all(np.isfinite(m)):
        raise ValueError("CSYS has a value that is not a finite number")
    R = m[:, :3]
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if err > FRAME_TOL or np.linalg.det(R) <= 0:
        raise ValueError(
            f"CSYS rotation part is not a rotation (|RᵀR - I| = {err:.3g}, det = {np.linalg.det(R):.4g})"
        )
    u, _, vt = np.linalg.svd(R)
    T = np.eye(4)
    T[:3, :3] = u @ vt
    T[:3, 3] = m[:, 3] * scale
    return T


def unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v)


def arc_points(
    start: NDArray[np.float64],
    end: NDArray[np.float64],
    centre: NDArray[np.float64],
    normal: NDArray[np.float64],
    radius: float,
    tol: float,
    sweep: float | None = None,
    turns: float | None = None,
) -> NDArray[np.float64]:
    """Points (K, 3) after ``start`` along the arc about ``centre`` counter-clockwise about
    ``normal`` (right hand), ending exactly at ``end``; chord error ≤ ``tol`` (all in m).

    ``sweep`` (rad, > 0) if the record gives it (MOVARC ANGLE), else it follows from the points
    (a full circle when start and end coincide). ``turns`` (NX's TIMES,n, > 0): the arc makes
    ⌈n⌉ turns counting its partial turn as one, i.e. the angle from the start to the end point
    plus ⌈n⌉ − 1 full turns (⌈n⌉ full turns when the end is at the start's angle); a fractional
    n that this does not reach within tolerance is refused. A helix (end offset along the normal)
    and a small radius difference between start and end (within tolerance) are interpolated
    linearly.
    """
    if not (radius > 0 and math.isfinite(radius)):
        raise ValueError(f"arc radius {radius * 1e3:.6g} mm is not a positive number")
    # scalar set-up in plain floats (an arc is small; numpy's per-call cost would dominate)
    nx, ny, nz = (float(v) for v in normal)
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if not (nn > 0 and math.isfinite(nn)):
        raise ValueError("arc axis is zero or not a number")
    nx, ny, nz = nx / nn, ny / nn, nz / nn
    check = max(tol, MIN_CHECK_TOL)
    cx, cy, cz = (float(v) for v in centre)
    ux, uy, uz = float(start[0]) - cx, float(start[1]) - cy, float(start[2]) - cz
    wx, wy, wz = float(end[0]) - cx, float(end[1]) - cy, float(end[2]) - cz
    h0 = ux * nx + uy * ny + uz * nz
    h1 = wx * nx + wy * ny + wz * nz
    v0 = (ux - h0 * nx, uy - h0 * ny, uz - h0 * nz)
    v1 = (wx - h1 * nx, wy - h1 * ny, wz - h1 * nz)
    r0 = math.sqrt(v0[0] * v0[0] + v0[1] * v0[1] + v0[2] * v0[2])
    r1 = math.sqrt(v1[0] * v1[0] + v1[1] * v1[1] + v1[2] * v1[2])
    if not (math.isfinite(r0) and math.isfinite(r1)):
        raise ValueError("arc points are not finite")
    if abs(r0 - radius) > check:
        raise ValueError(
            f"arc start point is {abs(r0 - radius) * 1e3:.4f} mm off its circle "
            f"(radius {radius * 1e3:.4f} mm, tolerance {check * 1e3:.4f} mm)"
        )
    if abs(r1 - radius) > check:
        raise ValueError(
            f"arc end point is {abs(r1 - radius) * 1e3:.4f} mm off its circle "
            f"(radius {radius * 1e3:.4f} mm, tolerance {check * 1e3:.4f} mm)"
        )
    e1 = (v0[0] / r0, v0[1] / r0, v0[2] / r0)
    e2 = (ny * e1[2] - nz * e1[1], nz * e1[0] - nx * e1[2], nx * e1[1] - ny * e1[0])
    angle = math.atan2(
        v1[0] * e2[0] + v1[1] * e2[1] + v1[2] * e2[2], v1[0] * e1[0] + v1[1] * e1[1] + v1[2] * e1[2]
    ) % (2 * math.pi)
    closed = math.dist(v0, v1) <= check
    if turns is not None:
        if not (turns > 0 and math.isfinite(turns)):
            raise ValueError("helix turns must be a positive number")
        whole = math.ceil(turns - 1e-9)
        sweep = (2 * math.pi if closed else angle) + 2 * math.pi * (whole - 1)
        if turns != whole and abs(sweep - 2 * math.pi * turns) * radius > check:
            raise ValueError(
                f"helix of {turns:g} turns does not reach its end point, which is "
                f"{math.degrees(sweep) / 360:.4f} turns from the start"
            )
    elif sweep is None:
        sweep = 2 * math.pi if closed else angle
    else:
        if not (sweep > 0 and math.isfinite(sweep)):
            raise ValueError("arc sweep angle must be a positive number")
        expect = sweep % (2 * math.pi)
        diff = abs((angle - expect + math.pi) % (2 * math.pi) - math.pi)
        if diff * radius > check and not (closed and min(expect, 2 * math.pi - expect) * radius <= check):
            raise ValueError(
                f"arc sweep {math.degrees(sweep):.4f}° does not reach its end point "
                f"(the end point is at {math.degrees(angle):.4f}°)"
            )
    n = np.array([nx, ny, nz])
    c = np.array([cx, cy, cz])
    e1a, e2a = np.array(e1), np.array(e2)
    if sweep <= 0:
        return end[None, :].copy()
    lin_tol = max(tol, MIN_TOL)
    step = 2.0 * math.acos(1.0 - lin_tol / radius) if lin_tol < radius else math.pi / 2
    count = max(1, math.ceil(sweep / step - 1e-9)) if step > 0 else MAX_POINTS + 1
    if count > MAX_POINTS:
        raise ValueError(f"arc would need {count} points at tolerance {lin_tol * 1e3:.4g} mm")
    if count <= _SMALL:
        # a typical arc has a dozen points: plain floats are faster than numpy's per-call cost
        rows = []
        for k in range(1, count):
            f = k / count
            rc, rs = (r0 + (r1 - r0) * f) * math.cos(f * sweep), (r0 + (r1 - r0) * f) * math.sin(f * sweep)
            h_ = h0 + (h1 - h0) * f
            rows.append(
                (
                    cx + h_ * nx + rc * e1[0] + rs * e2[0],
                    cy + h_ * ny + rc * e1[1] + rs * e2[1],
                    cz + h_ * nz + rc * e1[2] + rs * e2[2],
                )
            )
        rows.append((float(end[0]), float(end[1]), float(end[2])))
        return np.array(rows)
    t = np.arange(1, count, dtype=np.float64) / count  # (K-1,)
    theta = t * sweep
    rad = r0 + (r1 - r0) * t
    h = h0 + (h1 - h0) * t
    pts = (
        c[None, :]
        + h[:, None] * n[None, :]
        + (rad * np.cos(theta))[:, None] * e1a[None, :]
        + (rad * np.sin(theta))[:, None] * e2a[None, :]
    )
    return np.vstack([pts, end[None, :]])


def interpolate_axes(a0: NDArray[np.float64], a1: NDArray[np.float64], count: int) -> NDArray[np.float64]:
    """``count`` unit axes from just after ``a0`` to exactly ``a1`` (normalised linear blend)."""
    if count <= 0:
        return np.zeros((0, 3))
    if float(a0 @ a1) < -0.999:
        raise ValueError("the tool axis turns over (about 180°) within one arc")
    if float(a0 @ a1) == 1.0 and np.array_equal(a0, a1):
        return np.tile(a1, (count, 1))  # a constant axis (the usual case)
    t = (np.arange(1, count + 1, dtype=np.float64) / count)[:, None]
    a = (1 - t) * a0[None, :] + t * a1[None, :]
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    a[-1] = a1
    return a


def nurbs_points(
    knots: Sequence[float],
    control: NDArray[np.float64],
    weights: NDArray[np.float64],
    tol: float,
    order: int | None = None,
) -> NDArray[np.float64]:
    """Points (K, 3) along a NURBS curve, from its start to its end, with chord error ≤ ``tol``.

    ``control (n, 3)`` m, ``weights (n,)`` > 0, ``knots`` (n + p + 1 values, non-decreasing):
    the degree p follows from the counts; ``order`` (p + 1) if the record states it is checked.
    Evaluated with scipy's BSpline on homogeneous coordinates; intervals are bisected until the
    curve's midpoint is within ``tol`` of the chord.
    """
    t = np.asarray(knots, dtype=np.float64)
    n = control.shape[0]
    p = t.size - n - 1
    if n < 2:
        raise ValueError(f"NURBS needs at least 2 control points, found {n}")
    if p < 1:
        raise ValueError(f"NURBS has {t.size} knots and {n} control points: degree {p} (need ≥ 1)")
    if order is not None and order != p + 1:
        raise ValueError(f"NURBS states order {order} but {t.size} knots and {n} points give order {p + 1}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise ValueError("NURBS knots must be finite and non-decreasing")
    if not np.all(np.isfinite(control)) or not np.all(np.isfinite(weights)) or np.any(weights <= 0):
        raise ValueError("NURBS control points must be finite with positive weights")
    lo, hi = float(t[p]), float(t[n])
    if not hi > lo:
        raise ValueError("NURBS knot vector has an empty parameter range")
    homog = np.hstack([control * weights[:, None], weights[:, None]])  # (n, 4)
    from scipy.interpolate import BSpline  # here: scipy.interpolate costs ~0.4 s at start-up

    spline = BSpline(t, homog, p, extrapolate=False)

    def curve(u: NDArray[np.float64]) -> NDArray[np.float64]:
        h = spline(u)  # (K, 4)
        return np.asarray(h[:, :3] / h[:, 3:4])

    inner = np.unique(t[(t > lo) & (t < hi)])
    u = np.unique(np.concatenate([np.linspace(lo, hi, max(2, 2 * n)), inner]))
    tol = max(tol, MIN_TOL)
    for _ in range(40):
        pts = curve(u)
        mid = 0.5 * (u[:-1] + u[1:])
        mp = curve(mid)
        a, b = pts[:-1], pts[1:]
        ab = b - a
        ll = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
        s = np.clip(np.einsum("ij,ij->i", mp - a, ab) / ll, 0.0, 1.0)
        dev = np.linalg.norm(mp - (a + s[:, None] * ab), axis=1)
        bad = dev > tol
        if not np.any(bad):
            break
        u = np.sort(np.concatenate([u, mid[bad]]))
        if u.size > MAX_POINTS:
            raise ValueError(
                f"NURBS would need more than {MAX_POINTS} points at tolerance {tol * 1e3:.4g} mm"
            )
    pts = curve(u)
    if not np.all(np.isfinite(pts)):
        raise ValueError("NURBS evaluates to a point that is not finite")
    return pts
