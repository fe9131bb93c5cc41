"""Is a part placement reachable? γ coverage of tool poses in a cell (batched, our IK).

``gamma_coverage(cell, points, axes, gammas)`` answers, for CL-like tool poses given in the wobj
frame (point in m, tool axis pointing from the tip up the tool), which γ have at least one IK
solution (branch or ±360° twin) inside the joint limits less the cell's margin and outside the
wrist, shoulder and elbow singularity zones (``cell.constraints``). It is how the sample cells'
part placements were chosen and how the tests check them; a cell integrator can run it on a new
placement (``python scripts/check_cell_reach.py cell.toml``).

``beyond_reach(robot, flange_T_tcp, p_tcp)`` bounds how far tool tips lie outside the arm's reach
for *every* tool orientation (a necessary condition, no IK): the placement search
(``postproc.place``) uses it to discard placements cheaply, and the refusal of an unreachable path
says with it where the path lies (``path_location``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from postproc.robot import kinematics as K
from postproc.robot.model import Cell, Robot

F64 = NDArray[np.float64]


def tool_frames(points: F64, axes: F64, gammas: F64) -> F64:
    """``points (P, 3)``, unit tool ``axes (P, 3)`` (tip -> up the tool), ``gammas (M,)`` rad ->
    ``wobj_T_tcp (P, M, 4, 4)`` with z = −axis and x from a fixed reference turned by γ."""
    a = np.asarray(axes, dtype=float)
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    z = -a
    ref = np.where(np.abs(z[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    x = ref - np.sum(ref * z, axis=1, keepdims=True) * z
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    cg, sg = np.cos(gammas), np.sin(gammas)
    T = np.zeros((len(points), len(gammas), 4, 4))
    T[..., :3, 0] = cg[None, :, None] * x[:, None, :] + sg[None, :, None] * y[:, None, :]
    T[..., :3, 1] = -sg[None, :, None] * x[:, None, :] + cg[None, :, None] * y[:, None, :]
    T[..., :3, 2] = z[:, None, :]
    T[..., :3, 3] = np.asarray(points, dtype=float)[:, None, :]
    T[..., 3, 3] = 1.0
    return T


def feasible_configurations(cell: Cell, base_T_flange: F64) -> NDArray[np.bool_]:
    """``base_T_flange (N, 4, 4)`` -> ``(N, 8)`` mask over the IK branches that have a twin within
    the joint limits less the cell's margin and satisfy the singularity constraints."""
    robot, c = cell.robot, cell.constraints
    q = K.ik(robot, base_T_flange)  # (N, 8, 6)
    ok = K.within_limits_any_twin(robot, q, c.limit_margin)
    wrist, shoulder, elbow = K.singularity_measures(robot, np.where(np.isnan(q), 0.0, q))
    good = ok & (wrist >= c.theta5_min) & (shoulder >= c.shoulder_min) & (elbow >= c.elbow_min)
    return np.asarray(good)


def gamma_coverage(cell: Cell, points: F64, axes: F64, gammas: F64) -> NDArray[np.bool_]:
    """``(P, M)`` True where the tool pose at point p with axis a and rotation γ is feasible."""
    wobj_T_tcp = tool_frames(points, axes, gammas)
    flange_T = np.linalg.inv(cell.flange_T_tcp)
    base_T_flange = cell.base_T_wobj @ wobj_T_tcp @ flange_T  # (P, M, 4, 4)
    P, M = wobj_T_tcp.shape[:2]
    ok = feasible_configurations(cell, base_T_flange.reshape(P * M, 4, 4))
    return np.asarray(ok.any(axis=1).reshape(P, M))


def box_samples(
    lo_mm: tuple[float, float, float],
    hi_mm: tuple[float, float, float],
    max_tilt_deg: float,
    n_per_axis: int = 3,
    n_azimuth: int = 8,
) -> tuple[F64, F64]:
    """Points on a grid in a box (mm, wobj) × tool axes up to ``max_tilt_deg`` from +z (0°, half and
    full tilt at ``n_azimuth`` azimuths) -> ``(points (P, 3) m, axes (P, 3))``, every pair."""
    grid = [np.linspace(lo_mm[i], hi_mm[i], n_per_axis) for i in range(3)]
    pts = np.stack(np.meshgrid(*grid, indexing="ij"), axis=-1).reshape(-1, 3) / 1000.0
    dirs = [np.array([0.0, 0.0, 1.0])]
    for tilt in (max_tilt_deg / 2.0, max_tilt_deg):
        t = np.deg2rad(tilt)
        for k in range(n_azimuth):
            phi = 2 * np.pi * k / n_azimuth
            dirs.append(np.array([np.sin(t) * np.cos(phi), np.sin(t) * np.sin(phi), np.cos(t)]))
    ax = np.array(dirs)
    points = np.repeat(pts, len(ax), axis=0)
    axes = np.tile(ax, (len(pts), 1))
    return points, axes


def reach_radius(robot: Robot) -> float:
    """m: the largest distance of the wrist centre from the A2 axis, the arm stretched
    (``c2 + hypot(a2, c3)`` of the OPW parameters)."""
    p = robot.opw
    return float(p.c2 + np.hypot(p.a2, p.c3))


def wrist_offset(robot: Robot, flange_T_tcp: F64) -> float:
    """m: the distance of the wrist centre (``c4`` behind the flange along its z axis) from the
    tool tip; it is the same for every tool orientation."""
    tcp_T_flange = np.linalg.inv(np.asarray(flange_T_tcp, dtype=float))
    wc = tcp_T_flange @ np.array([0.0, 0.0, -robot.opw.c4, 1.0])
    return float(np.linalg.norm(wc[:3]))


def beyond_reach(robot: Robot, flange_T_tcp: F64, p_tcp: F64) -> F64:
    """``p_tcp (..., 3)`` tool tips in the robot base (m) -> ``(...)`` m: a lower bound of how far
    each lies beyond the arm's reach for every tool orientation (> 0: no IK solution exists at any
    γ, whatever the joint limits); ≤ 0 says nothing about orientation or limits.

    The A2 axis passes through a point of the circle of radius ``hypot(a1, b)`` about the A1 axis at
    height ``c1``; the wrist centre must lie within ``reach_radius`` of that point and lies
    ``wrist_offset`` from the tool tip, so a tool tip farther than their sum from the circle is out
    of reach."""
    p = np.asarray(p_tcp, dtype=float)
    o = robot.opw
    rho = np.hypot(p[..., 0], p[..., 1])
    to_circle = np.hypot(rho - np.hypot(o.a1, o.b), p[..., 2] - o.c1)
    return np.asarray(to_circle - wrist_offset(robot, flange_T_tcp) - reach_radius(robot))


def path_location(
    robot: Robot, flange_T_tcp: F64, p_tcp: F64, numbers: NDArray[np.integer] | None = None
) -> str:
    """Where tool tips ``p_tcp (N, 3)`` m (robot base) lie, for a message: their bounding box in
    mm, their horizontal distance from the A1 axis and how far the farthest is beyond (or within)
    the arm's reach (``beyond_reach``); ``numbers (N,)`` name the points (default 1..N)."""
    p = np.asarray(p_tcp, dtype=float).reshape(-1, 3)
    if p.shape[0] == 0:
        return "no points"
    lo, hi = p.min(axis=0) * 1000.0, p.max(axis=0) * 1000.0
    box = " ".join(f"{a} {lo[i]:.0f}..{hi[i]:.0f}" for i, a in enumerate("xyz"))
    rho = np.hypot(p[:, 0], p[:, 1]) * 1000.0
    out = beyond_reach(robot, flange_T_tcp, p)
    k = int(np.argmax(out))
    far = f"point {int(numbers[k]) if numbers is not None else k + 1}"
    if out[k] > 0:
        reach = f"{far} lies {out[k] * 1000:.0f} mm beyond the arm's reach for any tool orientation"
    else:
        reach = (
            f"every point is within the arm's reach (the farthest, {far}, by {-out[k] * 1000:.0f} mm): "
            "orientation and joint limits decide"
        )
    return (
        f"the path lies at {box} mm in the robot base frame, {rho.min():.0f}..{rho.max():.0f} mm from "
        f"the A1 axis; {reach}"
    )
