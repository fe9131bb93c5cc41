"""The search space of ``postproc place``: the bounds in force and the placement pose of the variables.

``resolve(space, R_cell, ...) -> Bounds`` fills in what the cell's ``[placement]`` table
(``postproc.robot.placement.PlacementSpace``) leaves open with defaults from the robot and the path;
``pose(bounds, v)`` is the placement ``base_T_wobj = Trans(x, y, z) · Rz(turn) · Ry(tilt_y) ·
Rx(tilt_x) · R_cell`` of the search variables ``v``, with ``R_cell`` the orientation of the cell's
``[workpiece]``: the search turns and tilts the part as the cell has it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.robot.placement import PlacementSpace, Range

F64 = NDArray[np.float64]

#: The search variables, in order, with the cell keys that bound them and their units.
VARIABLES = ("x", "y", "z", "turn", "tilt_x", "tilt_y")
VARIABLE_KEYS = ("x_mm", "y_mm", "z_mm", "turn_deg", "tilt_x_deg", "tilt_y_deg")


@dataclass(frozen=True)
class Bounds:
    """The search space in force: ``lo, hi (6,)`` of ``VARIABLES`` (m, rad; ``lo == hi``: fixed),
    ``table_height`` m (z then follows from the part's geometry and is not a variable),
    ``keepout_radius`` m, ``R_cell (3, 3)`` the cell's part orientation the turn and tilts act on,
    ``default (6,)`` which bounds are defaults, and ``given`` the cell keys that set them."""

    lo: F64
    hi: F64
    table_height: float | None
    keepout_radius: float
    R_cell: F64
    default: NDArray[np.bool_]
    given: tuple[str, ...]

    @property
    def free(self) -> NDArray[np.bool_]:
        """``(6,)`` the variables the search moves."""
        out = np.asarray(self.hi > self.lo)
        if self.table_height is not None:
            out = out.copy()
            out[2] = False
        return out

    def clip(self, v: F64) -> F64:
        return np.clip(np.asarray(v, dtype=float), self.lo, self.hi)

    def describe(self, i: int) -> str:
        """``placement.x_mm [800, 2600]`` (or ``(default)``), for messages."""
        key = VARIABLE_KEYS[i]
        scale = 1e3 if key.endswith("_mm") else 180.0 / np.pi
        lo, hi = self.lo[i] * scale, self.hi[i] * scale
        what = f"{lo:.0f}" if lo == hi else f"[{lo:.0f}, {hi:.0f}]"
        return f"placement.{key} {what}" + (" (default)" if self.default[i] else "")


def rotation(v: F64, R_cell: F64) -> F64:
    """``(3, 3)`` base_R_wobj of the variables ``v (6,)``: ``Rz(turn) Ry(tilt_y) Rx(tilt_x) R_cell``."""
    _, _, _, t, a, b = (float(x) for x in v)
    ct, st, ca, sa, cb, sb = np.cos(t), np.sin(t), np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    Rz = np.array([[ct, -st, 0.0], [st, ct, 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[cb, 0.0, sb], [0.0, 1.0, 0.0], [-sb, 0.0, cb]])
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    return np.asarray(Rz @ Ry @ Rx @ np.asarray(R_cell, dtype=float))


def pose(bounds: Bounds, v: F64, feet_wobj: F64 | None = None) -> F64:
    """``base_T_wobj (4, 4)`` of the variables ``v (6,)``. With a table height, z is such that the
    lowest of ``feet_wobj (K, 3)`` (the part obstacles' corners in the part frame) sits on it."""
    T = np.eye(4)
    T[:3, :3] = rotation(v, bounds.R_cell)
    T[:3, 3] = np.asarray(v, dtype=float)[:3]
    if bounds.table_height is not None:
        if feet_wobj is None or len(feet_wobj) == 0:
            raise ValueError("a table height needs the part's own geometry (part-frame obstacles)")
        T[2, 3] = bounds.table_height - float((np.asarray(feet_wobj) @ T[2, :3]).min())
    return T


def resolve(
    space: PlacementSpace | None,
    R_cell: F64,
    reach_xy: float,
    reach_z: tuple[float, float],
    extent: float,
    keepout_default: float,
) -> Bounds:
    """The bounds in force: the cell's where it gives them, else the defaults: x and y within
    ``reach_xy + extent`` of the A1 axis, z within ``reach_z`` (lowest and highest tool tip the arm
    can reach, m) widened by ``extent``, a whole turn, no tilt, ``keepout_default``. ``extent`` m:
    the largest distance of a CL point from the part frame's origin (so the default box holds
    every placement that brings the path within reach)."""
    s = space or PlacementSpace()
    far = reach_xy + extent
    defaults: tuple[Range, ...] = (
        (-far, far),
        (-far, far),
        (reach_z[0] - extent, reach_z[1] + extent),
        (-np.pi, np.pi),
        (0.0, 0.0),
        (0.0, 0.0),
    )
    given = (s.x, s.y, s.z, s.turn, s.tilt_x, s.tilt_y)
    lo = np.array([g[0] if g is not None else d[0] for g, d in zip(given, defaults, strict=True)])
    hi = np.array([g[1] if g is not None else d[1] for g, d in zip(given, defaults, strict=True)])
    default = np.array([g is None for g in given])
    if s.table_height is not None:
        lo[2] = hi[2] = s.table_height
        default[2] = False
    return Bounds(
        lo=lo,
        hi=hi,
        table_height=s.table_height,
        keepout_radius=keepout_default if s.keepout_radius is None else s.keepout_radius,
        R_cell=np.asarray(R_cell, dtype=float),
        default=default,
        given=s.given,
    )
