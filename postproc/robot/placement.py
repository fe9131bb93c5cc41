"""The cell file's ``[placement]`` table: where ``postproc place`` may put the part.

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
``postproc.place.space.resolve`` fills in the defaults from the robot and the path.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from postproc.robot.cell_values import ANGLE_MAX_DEG, POSITION_MAX_MM, Reader, show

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
