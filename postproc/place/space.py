"""Where the part may go: the cell file's ``[placement]`` table and the search space it spans.

``read_placement(r, data) -> PlacementSpace | None`` reads the table (None when the cell has none)
with the cell's ``Reader``, so every error names the file and the key. Every key is optional::

    [placement]
    x_mm = [800.0, 2600.0]       # bounds of [workpiece] xyz_mm's x: the part frame's origin
    y_mm = [-1200.0, 1200.0]     #   in the robot base frame (default: anywhere the arm could reach)
    z_mm = 300.0                 # a fixed height, or bounds [lo, hi]; or instead:
    # table_height_mm = 300.0    # the part stands on a table at this height: the lowest point of
                                 #   the cell's frame = "part" obstacles (part, fixture) sits on it
    turn_deg = [-180.0, 180.0]   # turn about the base's vertical axis (default: a whole turn)
    tilt_x_deg = 0.0             # tilts about the base's x and y axes (default 0: none)
    tilt_y_deg = 0.0
    keepout_radius_mm = 1000.0   # no CL point and no part obstacle closer to the A1 axis than this
                                 #   (default: the robot base's footprint)

A value is one number (fixed) or two (bounds, lo ≤ hi). The placement is
``base_T_wobj = Trans(x, y, z) · Rz(turn) · Ry(tilt_y) · Rx(tilt_x) · R_cell`` with ``R_cell`` the
orientation of the cell's ``[workpiece]``: the search turns and tilts the part as the cell has it.
``resolve(space, robot, p_wobj)`` fills the defaults from the robot and the path (``Bounds``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.robot.cell_values import ANGLE_MAX_DEG, POSITION_MAX_MM, Reader, show

F64 = NDArray[np.float64]

KEYS = (
    "x_mm",
    "y_mm",
    "z_mm",
    "table_height_mm",
    "turn_deg",
    "tilt_x_deg",
    "tilt_y_deg",
    "keepout_radius_mm",
)
#: The search variables, in order, with the cell keys that bound them and their units.
VARIABLES = ("x", "y", "z", "turn", "tilt_x", "tilt_y")
VARIABLE_KEYS = ("x_mm", "y_mm", "z_mm", "turn_deg", "tilt_x_deg", "tilt_y_deg")
TILT_MAX_DEG = 90.0
KEEPOUT_MAX_MM = 10_000.0

Range = tuple[float, float]


@dataclass(frozen=True)
class PlacementSpace:
    """What the cell's ``[placement]`` says, in SI units (m, rad); None where it says nothing
    (``resolve`` puts in the defaults). ``given``: the keys the cell gives."""

    x: Range | None = None
    y: Range | None = None
    z: Range | None = None
    table_height: float | None = None
    turn: Range | None = None
    tilt_x: Range | None = None
    tilt_y: Range | None = None
    keepout_radius: float | None = None
    given: tuple[str, ...] = ()


def read_placement(r: Reader, data: dict[str, Any]) -> PlacementSpace | None:
    """The ``[placement]`` table of a parsed cell file (module docstring), or None without one."""
    if "placement" not in data:
        return None
    t = data["placement"]
    if not isinstance(t, dict):
        raise r.fail("placement", f"expected a table [placement], got {show(t)}")
    for key in t:
        if key not in KEYS:
            raise r.fail(f"placement.{key}", f"unknown key (allowed in [placement]: {', '.join(KEYS)})")
    if "z_mm" in t and "table_height_mm" in t:
        raise r.fail("placement", "give either z_mm or table_height_mm, not both")

    def span(key: str, lo: float, hi: float, scale: float, width: float | None = None) -> Range | None:
        if key not in t:
            return None
        value = t[key]
        where = f"placement.{key}"
        if isinstance(value, list):
            a, b = r.numbers(value, 2, where, lo, hi)
            if b < a:
                raise r.fail(where, f"expected [lower, upper] with lower <= upper, got [{a:g}, {b:g}]")
            if width is not None and b - a > width:
                raise r.fail(where, f"expected a range of at most {width:g}, got {b - a:g}")
            return float(a) * scale, float(b) * scale
        if isinstance(value, int | float) and not isinstance(value, bool):
            x = r.number(value, where, lo, hi)
            return x * scale, x * scale
        raise r.fail(where, f"expected a number (fixed) or [lower, upper], got {show(value)}")

    mm, deg = 1e-3, float(np.pi / 180.0)
    table = None
    if "table_height_mm" in t:
        table = (
            r.number(t["table_height_mm"], "placement.table_height_mm", -POSITION_MAX_MM, POSITION_MAX_MM)
            * mm
        )
    keepout = None
    if "keepout_radius_mm" in t:
        keepout = r.number(t["keepout_radius_mm"], "placement.keepout_radius_mm", 0.0, KEEPOUT_MAX_MM) * mm
    return PlacementSpace(
        x=span("x_mm", -POSITION_MAX_MM, POSITION_MAX_MM, mm),
        y=span("y_mm", -POSITION_MAX_MM, POSITION_MAX_MM, mm),
        z=span("z_mm", -POSITION_MAX_MM, POSITION_MAX_MM, mm),
        table_height=table,
        turn=span("turn_deg", -ANGLE_MAX_DEG, ANGLE_MAX_DEG, deg, width=360.0),
        tilt_x=span("tilt_x_deg", -TILT_MAX_DEG, TILT_MAX_DEG, deg),
        tilt_y=span("tilt_y_deg", -TILT_MAX_DEG, TILT_MAX_DEG, deg),
        keepout_radius=keepout,
        given=tuple(k for k in KEYS if k in t),
    )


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
