"""The program's two ends at a placement: the joint move from the cell's home position to the
first cut and the one from the last cut back home must keep the tool out of the path's keep-out
volume, or the motion checker refuses the whole program (docs/method.md §8, §10).

The coarse plan knows the pose at the path's first and last point (both are in every subsample).
The optimiser's program reaches them the way ``optimise.transitions.start`` / ``end`` build it: from
home by a joint move to the clear point up the tool axis above the first point (the retract length
that clears the keep-out, ``retract_lengths``), then down; at the end up the tool axis to the clear
point and a joint move home; where a point is clear already, or no clear point exists up to the
longest retract, the joint move goes to the point itself. This module checks those two joint moves
as the motion checker does (``motion.sample`` joint-linear samples, ten times sparser;
``motion.keepout`` body points; ``motion.check.body_clearance``) at the placement, on the coarse
plan's poses.

It is an estimate, not a relaxation: the full plan may end on another γ than the coarse one (10°
grid), and the moves between operations and to the tool-change position are not modelled; the
full run still decides (``search.final_stage``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.cl.toolpath import ToolPath
from postproc.motion import keepout as K
from postproc.motion import sample as S
from postproc.motion.check import body_clearance, reach_bound_of
from postproc.place import coarse, collide
from postproc.robot import kinematics
from postproc.robot.model import Cell

F64 = NDArray[np.float64]
#: m between the samples of a joint move's furthest point: ten times the motion checker's, for
#: a coarse estimate at a tenth of the cost (an entry shallower than this may be missed)
SPACING = 0.01


@dataclass(frozen=True)
class Ends:
    """What the check needs, all placement-independent: ``home (6,)`` rad, the ``keepout`` volume
    (part frame), ``tips (2, 3)`` m and ``axes (2, 3)`` the first and last point and their unit
    tool axes in the part frame, ``retract (2,)`` m up the axis to the clear point (0: clear
    already, NaN: none), the tool's ``body (K, 3)`` m in the flange frame and its ``radii (K,)``,
    ``reach (6,)`` m the motion checker's per-axis bound for the joint-move sampling."""

    home: F64
    keepout: K.KeepOut
    tips: F64
    axes: F64
    retract: F64
    body: F64
    radii: F64
    reach: F64


def prepare(toolpath: ToolPath, cell: Cell) -> Ends | None:
    """The ends of ``toolpath`` in ``cell``; None without a ``[home]`` position (then the
    program starts and ends wherever the robot is, which the motion checker does not refuse)."""
    spec = cell.clearance
    if spec.home is None or len(toolpath) == 0:
        return None
    ko = K.resolve(spec, toolpath)
    n = len(toolpath)
    idx = np.array([0, n - 1], dtype=np.int64)
    axes = K.axes_wobj(toolpath)[idx]
    body, radii = K.body_points(cell.flange_T_tcp, spec)
    return Ends(
        home=np.asarray(spec.home, dtype=float),
        keepout=ko,
        tips=K.points_wobj(toolpath)[idx],
        axes=axes / np.linalg.norm(axes, axis=1, keepdims=True),
        retract=coarse.retract_lengths(toolpath, ko, spec.retract, spec.retract_max, idx)[idx],
        body=body,
        radii=radii,
        reach=reach_bound_of(cell.robot, body),
    )


def _clear_axes(cell: Cell, ends: Ends, T: F64, k: int, q: F64) -> F64:
    """``(6,)`` the axis values at the clear point above end ``k`` (0 first, 1 last) reached from
    the pose ``q`` straight up the tool axis, on ``q``'s branch and nearest twin; ``q`` itself
    where the point is clear already, has no clear point, or the branch cannot reach it."""
    t = float(ends.retract[k])
    if not np.isfinite(t) or t == 0.0:
        return q
    robot, ft = cell.robot, cell.flange_T_tcp
    tcp = kinematics.fk(robot, q[None])[0] @ ft
    tcp[:3, 3] += t * (T[:3, :3] @ ends.axes[k])
    F = tcp @ np.linalg.inv(ft)
    branch = int(kinematics.branch_index(robot, q[None])[0])
    qc = np.asarray(kinematics.ik(robot, F[None])[0, branch], dtype=float)
    if not np.all(np.isfinite(qc)):
        return q
    qc = kinematics.nearest_twin(robot, qc, q)
    if not bool(kinematics.within_limits(robot, qc[None])[0]):
        return q
    return qc


def moves(cell: Cell, ends: Ends, T: F64, q_first: F64, q_last: F64) -> tuple[F64, F64]:
    """The two joint moves at the placement ``T`` with the coarse plan's poses ``q_first, q_last
    (6,)`` rad at the path's ends -> their starts and their ends ``(2, 6)`` rad: home → the first
    cut's clear point, the last cut's clear point → home."""
    qa = np.stack([ends.home, _clear_axes(cell, ends, T, 1, q_last)])  # (2, 6) starts
    qb = np.stack([_clear_axes(cell, ends, T, 0, q_first), ends.home])  # (2, 6) ends
    return qa, qb


def clearance(cell: Cell, ends: Ends, T: F64, q_first: F64, q_last: F64) -> float:
    """m: a lower bound of the smallest clearance from the keep-out volume of the tool's body
    along the joint moves home → first cut and last cut → home at the placement ``T``
    (base_T_wobj), with the coarse plan's poses ``q_first, q_last (6,)`` rad at the path's ends
    (negative: the deepest entry; the motion checker refuses a program below 0). No checked point
    moves more than ``SPACING`` between two samples, so the sampled minimum less half of it bounds
    the swept one from below."""
    qa, qb = moves(cell, ends, T, q_first, q_last)
    pieces = np.minimum(S.ptp_pieces(qa, qb, ends.reach, SPACING), S.MAX_SAMPLES)
    smp = S.fractions(pieces)
    q = S.ptp_axes(qa, qb, smp)  # (samples, 6)
    wTb = np.asarray(np.linalg.inv(T), dtype=float)  # wobj_T_base
    clr, _ = body_clearance(cell.robot, ends.keepout, q, ends.body, ends.radii, wTb)
    return float(np.min(clr)) - 0.5 * SPACING


def collisions(
    pc: collide.PlacedCollision, cell: Cell, ends: Ends, T: F64, q_first: F64, q_last: F64
) -> tuple[float, dict[str, int]]:
    """The same two joint moves swept against the cell's obstacles at ``T``
    (``collide.sweep_joint_moves``, as the motion checker's collision sweep does) -> (m, a lower
    bound of the smallest clearance along them, ≤ 0: they may touch; ``{"lower arm / wall": moves}``
    the pairs where they touch, ``{}`` when clear)."""
    qa, qb = moves(cell, ends, T, q_first, q_last)
    c, hits = collide.sweep_joint_moves(pc, qa, qb, T)
    return float(np.min(c)), hits.counts(pc)
