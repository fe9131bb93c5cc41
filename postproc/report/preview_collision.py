"""The collision model on the 3D preview: the robot's capsules, the tool's bodies and the cell's
obstacles as preview solids, and the clearance of the plan's poses.

``robot_solids`` turns the links' collision capsules (``postproc.robot.capsules``) and
``tool_solids`` the cell's tool bodies and the cutter (``postproc.collision.setup``) into
:class:`Solid`\\ s attached to the frames of ``postproc.robot.links``; ``obstacle_solids`` the cell's
obstacles into solids fixed in the base frame; ``clearance_function`` gives the collision query
(``postproc.collision.query.clearance_by_obstacle``) of the distance of robot and tool to each
obstacle and which part of them is nearest, as a :class:`PoseClearance`. Where the cell has none of
these, they give None and the page draws simple solids from the kinematics instead.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from postproc.report.preview_shapes import (
    OBSTACLE_COLOUR,
    ROBOT_COLOUR,
    SPINDLE_COLOUR,
    STATIC,
    TOOL_COLOUR,
    WRIST_COLOUR,
    Solid,
    box,
    capsule,
    cylinder,
    mesh,
)

if TYPE_CHECKING:
    from postproc.optimise.plan import Plan
    from postproc.robot.model import Cell

F64 = NDArray[np.float64]
I16 = NDArray[np.int16]
FLANGE = 6  # the flange's index in postproc.robot.links.FRAME_NAMES
PART_COLOUR = "#c9b37e"


def _point(T: F64, p: F64) -> F64:
    return np.asarray(T[:3, :3] @ np.asarray(p, dtype=np.float64) + T[:3, 3])


def robot_solids(cell: Cell) -> tuple[Solid, ...] | None:
    """The links' collision capsules (the cell's, else the robot's own), or None without any."""
    setup = cell.collision
    caps = (setup.capsules if setup is not None else None) or cell.robot.capsules
    if caps is None:
        return None
    solids = []
    for k in range(len(caps.names)):
        link = int(caps.link[k])
        colour = WRIST_COLOUR if link in (0, 4, 5, 6) else ROBOT_COLOUR
        solids.append(capsule(caps.names[k], link, caps.a[k], caps.b[k], float(caps.radius[k]), colour))
    return tuple(solids)


def tool_solids(cell: Cell, cutter: tuple[float, float] | None) -> tuple[Solid, ...] | None:
    """The cell's tool bodies (holder, spindle, bracket: cylinders and boxes) and the cutter on the
    flange, or None when the cell gives no tool bodies. ``cutter``: ``(diameter, length)`` m from
    the CL file, where the cell gives none."""
    setup = cell.collision
    if setup is None or not setup.bodies:
        return None
    ft = np.asarray(cell.flange_T_tcp, dtype=np.float64)
    solids = []
    diameter, length = setup.cutter_diameter, setup.cutter_length
    if diameter <= 0 and cutter is not None:
        diameter, length = cutter
    if diameter > 0:
        tip, top = _point(ft, np.zeros(3)), _point(ft, np.array([0.0, 0.0, -length]))
        solids.append(cylinder("cutter", FLANGE, tip, top, diameter / 2, TOOL_COLOUR))
    for body in setup.bodies:
        T = ft if body.frame == "tcp" else np.eye(4)
        if body.shape == "cylinder":
            solids.append(cylinder(body.name, FLANGE, _point(T, body.a), _point(T, body.b), body.radius,
                                   SPINDLE_COLOUR))
        else:
            solids.append(box(body.name, FLANGE, T @ np.asarray(body.pose), body.size, SPINDLE_COLOUR))
    return tuple(solids)


def obstacle_solids(cell: Cell) -> tuple[Solid, ...]:
    """The cell's obstacles in the robot base frame (boxes and meshes; the part in its own colour)."""
    setup = cell.collision
    out = []
    for o in setup.obstacles if setup is not None else ():
        pose = np.asarray(o.pose, dtype=np.float64)
        base_T = np.asarray(cell.base_T_wobj) @ pose if o.frame == "part" else pose
        colour = PART_COLOUR if o.part else OBSTACLE_COLOUR
        if o.size is not None:
            out.append(box(o.name, STATIC, base_T, np.asarray(o.size), colour))
        elif o.vertices is not None and o.faces is not None:
            v = np.asarray(o.vertices, dtype=np.float64) @ base_T[:3, :3].T + base_T[:3, 3]
            out.append(mesh(o.name, STATIC, v, o.faces, colour))
    return tuple(out)


@dataclass(frozen=True)
class PoseClearance:
    """The clearance of K poses to each of n obstacles.

    ``clearance (K, n)`` m (≤ 0: collision; NaN where a pose is missing), a lower bound of the true
    distance where it is at least ``exact_below`` m (the query resolves only smaller ones);
    ``part (K, n)`` the robot or tool part nearest to each obstacle, an index into ``parts`` (−1:
    none); ``obstacles (n,)`` the obstacles' names.
    """

    clearance: F64
    part: I16
    obstacles: tuple[str, ...]
    parts: tuple[str, ...]
    exact_below: float

    def __post_init__(self) -> None:
        c = np.asarray(self.clearance, dtype=np.float64)
        if c.ndim != 2 or c.shape[1] != len(self.obstacles):
            raise ValueError(f"clearance must have shape (K, {len(self.obstacles)}), got {c.shape}")
        if np.shape(self.part) != c.shape:
            raise ValueError(f"part must have shape {c.shape}, got {np.shape(self.part)}")
        object.__setattr__(self, "clearance", c)
        object.__setattr__(self, "part", np.asarray(self.part, dtype=np.int16))

    def __len__(self) -> int:
        return int(self.clearance.shape[0])

    def smallest(self) -> F64:
        """``(K,)`` m the clearance to the nearest obstacle (+inf without obstacles, NaN without pose)."""
        if self.clearance.shape[1] == 0:
            return np.full(len(self), np.inf)
        return np.asarray(np.min(self.clearance, axis=1), dtype=np.float64)

    def take(self, rows: NDArray[np.bool_], count: int) -> PoseClearance:
        """The clearance of ``count`` poses of which the ones where ``rows (count,)`` is true are
        these (in order); NaN and −1 for the others."""
        c = np.full((count, len(self.obstacles)), np.nan)
        p = np.full((count, len(self.obstacles)), -1, dtype=np.int16)
        c[rows], p[rows] = self.clearance, self.part
        return PoseClearance(c, p, self.obstacles, self.parts, self.exact_below)


def clearance_function(plan: Plan) -> Callable[[F64], PoseClearance] | None:
    """The clearance query of the plan's cell: joint values ``(K, 6)`` rad -> the distance of robot
    and tool to each obstacle, and the part nearest to it (``clearance_by_obstacle``); None when
    the cell has no obstacles or no collision geometry."""
    setup = plan.cell.collision
    if setup is None or not setup.obstacles or not setup.enabled:
        return None
    from postproc.collision.model import cutter_from_toolpath, prepare
    from postproc.collision.query import EXACT_BELOW, clearance_by_obstacle

    try:
        model = prepare(plan.cell, cutter_from_toolpath(plan.toolpath))
    except ValueError:
        return None

    def clearance(q: F64) -> PoseClearance:
        per = clearance_by_obstacle(model, q)  # one Clearance (K,) per obstacle
        k = np.atleast_2d(q).shape[0]
        c = np.stack([r.clearance for r in per], axis=1) if per else np.zeros((k, 0))
        p = np.stack([r.part for r in per], axis=1) if per else np.zeros((k, 0), np.int16)
        return PoseClearance(c.astype(np.float64), p, tuple(model.env.names), tuple(model.part_names),
                             EXACT_BELOW)

    return clearance
