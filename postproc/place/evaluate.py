"""What one placement is worth: the coarse evaluation of candidate placements (docs/method.md §10).

``prepare(toolpath, cell, ...) -> Setup`` once per search: the path in the part frame, the
subsample, the coarse problem, the bounds, the collision models. ``evaluate(setup, vs, stage)``
then scores placements (vectors of ``space.VARIABLES``), in order:

1. cheap checks without IK: every CL point and every corner of the part obstacles outside the
   keep-out cylinder about the A1 axis, and no subsample point beyond the arm's reach for every
   tool orientation (``robot.reach.beyond_reach``);
2. the optimiser's kernel and joint-step rules on the subsample (``coarse``), the exact coarse
   programme per segment and the branch policy;
3. with obstacles: the poses of that programme's plan checked against every obstacle at the
   placement (``collide.check``); colliding candidates (the pose's γ ± one grid step on its branch
   and its wrist twin) are removed and the programme solved again, up to ``COLLISION_ROUNDS``
   times;
4. with a home position in the cell: the joint moves from home to the first cut and from the last
   cut home, on the coarse plan's poses there, must keep the tool out of the path's keep-out
   volume (``ends.clearance``) and, with obstacles, clear of every one of them
   (``ends.collisions``, swept as the motion checker sweeps them), or the motion checker would
   refuse the program.

The score is one number to minimise, ``loss``: −objective for a feasible placement (``maxmin``:
κ_min + ``TIE`` · κ_mean; ``sum``: the weighted κ mean), and above ``INFEASIBLE`` for an
infeasible one, growing with how far it is from feasible (beyond reach, inside the keep-out,
share of points without a usable pose, share of colliding poses, how deep the moves from and to
home enter the keep-out or an obstacle), so that the local search is led
towards feasibility where no candidate is feasible yet.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from postproc.cl.toolpath import ToolPath
from postproc.place import coarse, collide, ends, space, subsample
from postproc.place.figures import joint_margins
from postproc.robot import reach
from postproc.robot.model import Cell

F64 = NDArray[np.float64]
COARSE_STEP = np.deg2rad(10.0)  # rad, the coarse γ grid
COLLISION_ROUNDS = 8
TIE = 1e-3  # weight of the mean behind the minimum (maxmin)
INFEASIBLE = 10.0
#: Placements per kernel call (their subsample points are evaluated together).
BATCH = 8


@dataclass(frozen=True)
class Setup:
    """Everything the stages share, built once (``prepare``)."""

    toolpath: ToolPath
    cell: Cell
    index: str | None
    objective: str
    gamma_step: float | None  # of the final full runs (None: the cell's)
    frames: coarse.PathFrames
    sub: subsample.Subsample
    problem: coarse.CoarseProblem
    bounds: space.Bounds
    collision: collide.PlacedCollision | None
    corners: F64  # (K, 3) the part obstacles' hull points in the part frame
    input_v: F64  # (6,) the cell's own placement in the search's variables
    input_in_bounds: bool
    ends: ends.Ends | None = None  # the moves from and to home (None: no home in the cell)


@dataclass(frozen=True)
class Evaluation:
    """A scored placement. ``v (6,)`` the variables, ``T (4, 4)`` base_T_wobj, ``stage`` where it
    was tried; ``loss`` (module docstring); ``kappa_min``, ``kappa_mean`` N/µm of the coarse plan
    (NaN if infeasible); ``margin_deg`` and ``margin_joint`` the smallest joint-limit margin along
    it; ``beyond_mm`` how far the farthest subsample point is beyond reach (≤ 0: within),
    ``keepout_mm`` how deep the path or the part reaches into the keep-out (0: clear),
    ``bad_points`` subsample points without a usable pose, ``reasons`` their reasons,
    ``collisions`` colliding poses left and ``hits`` which parts and obstacles (where the plan's
    poses are clear: which ones a move from or to home touches, per move), ``joints`` the
    joints that bind (candidates beyond each joint's limit), ``ends_mm`` how deep the joint moves
    from and to home enter the keep-out volume (0: clear)."""

    v: F64
    T: F64
    stage: str
    feasible: bool
    loss: float
    kappa_min: float = float("nan")
    kappa_mean: float = float("nan")
    margin_deg: float = float("nan")
    margin_joint: str = ""
    beyond_mm: float = 0.0
    keepout_mm: float = 0.0
    bad_points: int = 0
    reasons: dict[str, int] = field(default_factory=dict)
    collisions: int = 0
    hits: dict[str, int] = field(default_factory=dict)
    joints: dict[str, int] = field(default_factory=dict)
    ends_mm: float = 0.0

    @property
    def why(self) -> str:
        """Why it is infeasible, in a few words ("" if feasible)."""
        if self.feasible:
            return ""
        if self.keepout_mm > 0:
            return f"inside the keep-out by {self.keepout_mm:.0f} mm"
        if self.beyond_mm > 0:
            return f"{self.beyond_mm:.0f} mm beyond reach"
        if self.bad_points:
            parts = ", ".join(f"{k} {v}" for k, v in self.reasons.items())
            return f"{self.bad_points} points without a pose ({parts})"
        if self.collisions:
            first = next(iter(self.hits), "")
            return f"{self.collisions} poses collide ({first})"
        if self.ends_mm > 0:
            return f"the joint move from or to home enters the keep-out by {self.ends_mm:.0f} mm"
        if self.hits:
            return f"the joint move from or to home collides ({next(iter(self.hits))})"
        return "infeasible"


def keepout_default(cell: Cell) -> float:
    """m: the robot base's footprint, the largest horizontal distance of its base capsules from
    the A1 axis; without capsules the A1-A2 offset."""
    caps = cell.robot.capsules
    if caps is not None and np.any(caps.link == 0):
        sel = caps.link == 0
        ends = np.concatenate([caps.a[sel], caps.b[sel]])
        r = np.concatenate([caps.radius[sel], caps.radius[sel]])
        return float(np.max(np.hypot(ends[:, 0], ends[:, 1]) + r))
    return float(np.hypot(cell.robot.opw.a1, cell.robot.opw.b))


def _variables(cell: Cell) -> tuple[F64, F64]:
    """The cell's own placement as search variables (x, y, z, no turn, no tilt), and R_cell."""
    T = np.asarray(cell.base_T_wobj, dtype=float)
    v = np.zeros(6)
    v[:3] = T[:3, 3]
    return v, T[:3, :3].copy()


def prepare(
    toolpath: ToolPath,
    cell: Cell,
    index: str | None = None,
    objective: str | None = None,
    gamma_step: float | None = None,
    budget: int = subsample.BUDGET,
) -> Setup:
    """The search's shared data for ``toolpath`` in ``cell`` (its ``[placement]`` bounds)."""
    frames = coarse.path_frames(toolpath, cell, index, objective, COARSE_STEP)
    sub = subsample.choose(frames.p, frames.z, frames.segment, budget)
    problem = coarse.build_problem(frames, sub, cell, index, objective, COARSE_STEP)
    robot = cell.robot
    wo = reach.wrist_offset(robot, cell.flange_T_tcp)
    o = robot.opw
    r_tip = np.hypot(o.a1, o.b) + reach.reach_radius(robot) + wo  # farthest tool tip from A1
    extent = float(np.max(np.linalg.norm(frames.p, axis=1))) if len(frames.p) else 0.0
    v_in, R_cell = _variables(cell)
    bounds = space.resolve(
        cell.placement, R_cell, r_tip, (o.c1 - r_tip, o.c1 + r_tip), extent, keepout_default(cell)
    )
    pc = collide.prepare_collision(cell, toolpath)
    corners = collide.part_corners(cell.collision)
    if bounds.table_height is not None and corners.shape[0] == 0:
        from postproc.errors import CellError

        raise CellError(
            cell.source or "<cell>",
            "placement.table_height_mm",
            'a table height needs the part\'s own geometry: [[obstacles]] with frame = "part" '
            "(the part, its fixture); or give z_mm",
        )
    v_in_b = v_in.copy()
    if bounds.table_height is not None:
        v_in_b[2] = bounds.table_height
    inside = bool(np.all((v_in >= bounds.lo - 1e-9) & (v_in <= bounds.hi + 1e-9)))
    n = len(toolpath)
    at_ends = n > 0 and int(sub.index[0]) == 0 and int(sub.index[-1]) == n - 1
    return Setup(
        toolpath=toolpath,
        cell=cell,
        index=index,
        objective=problem.objective,
        gamma_step=gamma_step,
        frames=frames,
        sub=sub,
        problem=problem,
        bounds=bounds,
        collision=pc,
        corners=corners,
        input_v=v_in,
        input_in_bounds=inside,
        ends=ends.prepare(toolpath, cell) if at_ends else None,
    )


def pose(setup: Setup, v: F64) -> F64:
    """base_T_wobj of the variables ``v (6,)`` (the table height puts the part's lowest point on
    the table)."""
    return space.pose(setup.bounds, v, setup.corners)


def _keepout_depth(setup: Setup, T: F64) -> float:
    """m: how far the path's points or the part's corners reach into the keep-out cylinder."""
    r = setup.bounds.keepout_radius
    if r <= 0:
        return 0.0
    pts = setup.frames.p if setup.corners.shape[0] == 0 else np.vstack([setup.frames.p, setup.corners])
    xy = pts[:, :2] @ T[:2, :2].T + pts[:, 2:3] @ T[:2, 2:3].T + T[:2, 3]
    return float(max(0.0, r - np.min(np.hypot(xy[:, 0], xy[:, 1])))) if len(xy) else 0.0


def _figures(setup: Setup, cand: coarse.Candidates, choice: coarse.Choice) -> tuple[float, str]:
    q = coarse.joints_along(cand, choice)
    m = joint_margins(setup.cell.robot, q, twins=True)  # (S, 6)
    if not np.isfinite(m).any():
        return float("nan"), ""
    worst = np.nanmin(m, axis=0)
    j = int(np.nanargmin(worst))
    return float(np.rad2deg(worst[j])), setup.cell.robot.joint_names[j]


def _collision_rounds(
    setup: Setup, T: F64, cand: coarse.Candidates, masks: coarse.Masks, choice: coarse.Choice
) -> tuple[coarse.Choice, int, dict[str, int]]:
    """Check the poses of ``choice`` against the obstacles at ``T``; remove the colliding
    candidates and solve again, up to ``COLLISION_ROUNDS`` times -> (choice, colliding poses left,
    which parts hit which obstacles)."""
    pc = setup.collision
    if pc is None or not choice.feasible:
        return choice, 0, {}
    problem = setup.problem
    banned = np.zeros(cand.kappa.shape, dtype=bool)
    M = problem.grid.size
    hits = collide.check(pc, coarse.joints_along(cand, choice), T)
    for _ in range(COLLISION_ROUNDS):
        bad = np.flatnonzero(hits.collides)
        if bad.size == 0:
            return choice, 0, {}
        b = choice.branch[bad]
        g = choice.gamma[bad]
        for dg in (-1, 0, 1):
            gg = (g + dg) % M
            banned[b, bad, gg] = True
            banned[b ^ 1, bad, gg] = True
        choice = coarse.choose(problem, [cand], [masks], [banned])[0]
        if not choice.feasible:
            return choice, int(bad.size), hits.counts(pc)
        hits = collide.check(pc, coarse.joints_along(cand, choice), T)
    return choice, int(np.count_nonzero(hits.collides)), hits.counts(pc)


def _ends_entry(
    setup: Setup, T: F64, cand: coarse.Candidates, choice: coarse.Choice
) -> tuple[float, float, dict[str, int]]:
    """The joint moves from and to home at ``T`` on the poses of ``choice`` at the path's ends ->
    (m how deep they enter the keep-out, 0: clear; m how deep they may touch an obstacle, 0: clear;
    which parts touch which obstacles). All 0 and ``{}`` without a home in the cell; the obstacles
    are swept only where the keep-out is clear."""
    if setup.ends is None:
        return 0.0, 0.0, {}
    q = coarse.joints_along(cand, choice)  # (S, 6)
    if not (np.all(np.isfinite(q[0])) and np.all(np.isfinite(q[-1]))):
        return 0.0, 0.0, {}
    entry = max(0.0, -ends.clearance(setup.cell, setup.ends, T, q[0], q[-1]))
    if entry > 0 or setup.collision is None:
        return entry, 0.0, {}
    c, hits = ends.collisions(setup.collision, setup.cell, setup.ends, T, q[0], q[-1])
    return 0.0, (max(0.0, -c) if c <= 0 else 0.0), (hits if c <= 0 else {})


def evaluate(
    setup: Setup, vs: Sequence[F64], stage: str, poses: Sequence[F64] | None = None
) -> list[Evaluation]:
    """Score the placements ``vs`` (each ``(6,)``) as the module docstring says; ``poses`` their
    base_T_wobj when given (the cell's own placement), else ``pose(setup, v)``."""
    out: list[Evaluation | None] = [None] * len(vs)
    Ts = list(poses) if poses is not None else [pose(setup, np.asarray(v, dtype=float)) for v in vs]
    robot, ft = setup.cell.robot, setup.cell.flange_T_tcp
    live: list[int] = []
    for i, (v, T) in enumerate(zip(vs, Ts, strict=True)):
        depth = _keepout_depth(setup, T)
        p = setup.problem.p @ T[:3, :3].T + T[:3, 3]
        beyond = float(np.max(reach.beyond_reach(robot, ft, p))) if len(p) else -np.inf
        if depth > 0 or beyond > 0:
            loss = INFEASIBLE + 10.0 + 100.0 * (depth + max(beyond, 0.0))
            out[i] = Evaluation(
                np.asarray(v, float),
                T,
                stage,
                False,
                loss,
                beyond_mm=beyond * 1e3,
                keepout_mm=depth * 1e3,
                bad_points=len(setup.sub),
            )
        else:
            live.append(i)
    S = setup.problem.size
    for lo in range(0, len(live), BATCH):
        part = live[lo : lo + BATCH]
        cands = coarse.candidates(setup.problem, [Ts[i] for i in part])
        all_masks = coarse.step_masks(setup.problem, cands)
        choices = coarse.choose(setup.problem, cands, all_masks)
        for i, cand, masks, first in zip(part, cands, all_masks, choices, strict=True):
            choice, n_col, hits = _collision_rounds(setup, Ts[i], cand, masks, first)
            beyond = float(np.max(reach.beyond_reach(robot, ft, cand.p))) * 1e3
            entry, touch, end_hits = (
                _ends_entry(setup, Ts[i], cand, choice) if choice.feasible and n_col == 0 else (0.0, 0.0, {})
            )
            if end_hits:  # a move from or to home may touch an obstacle: the full run would refuse it
                out[i] = Evaluation(
                    np.asarray(vs[i], float),
                    Ts[i],
                    stage,
                    False,
                    INFEASIBLE + min(touch, 1.0),
                    beyond_mm=beyond,
                    hits=end_hits,
                )
                continue
            if entry > 0:
                out[i] = Evaluation(
                    np.asarray(vs[i], float),
                    Ts[i],
                    stage,
                    False,
                    INFEASIBLE + min(entry, 1.0),
                    beyond_mm=beyond,
                    ends_mm=entry * 1e3,
                )
                continue
            if choice.feasible and n_col == 0:
                km, kmean = choice.kappa_min, choice.kappa_mean
                obj = km + TIE * kmean if setup.objective == "maxmin" else kmean
                margin, joint = _figures(setup, cand, choice)
                out[i] = Evaluation(
                    np.asarray(vs[i], float),
                    Ts[i],
                    stage,
                    True,
                    -obj,
                    kappa_min=km,
                    kappa_mean=kmean,
                    margin_deg=margin,
                    margin_joint=joint,
                    beyond_mm=beyond,
                )
                continue
            ok = choice.pose_ok & choice.reach_ok
            bad = int(S - np.count_nonzero(ok))
            loss = INFEASIBLE + 10.0 * bad / max(S, 1) + 10.0 * n_col / max(S, 1)
            out[i] = Evaluation(
                np.asarray(vs[i], float),
                Ts[i],
                stage,
                False,
                loss,
                beyond_mm=beyond,
                bad_points=bad,
                reasons=coarse.reason_counts(cand, choice) if bad else {},
                collisions=n_col,
                hits=hits,
                joints=coarse.binding_joints(setup.problem, cand) if bad else {},
            )
    return [e for e in out if e is not None]
