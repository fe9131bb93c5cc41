"""The motion checker: a Plan's program simulated as the controller executes it, before it is written.

``moves(plan) -> MoveTable``: every robot move in execution order — the CL motions (linear, or a
joint move where ``plan.joint_moves()`` says) with the ``plan.transitions`` between them — with
where each starts (the previous move's end as the robot reaches it: the Cartesian target of a
linear move, the forward kinematics of a joint move's axis values) and the path it must keep:

* a CL linear move after its CL predecessor (or after a ``reconfigure`` transition, which returns
  to that point): the CL segment between the two CL points;
* a retract or approach, and the first CL motion after a ``start`` / ``tool_change`` transition:
  the tool axis above its CL point (the ray ``p + t·axis``, t ≥ 0);
* a joint move: no path, but the keep-out volume (tool tip, flange, spindle body) when its start
  is known (the program's very first move starts wherever the robot is: its target must be clear).

``check(plan) -> MotionCheck`` samples all linear moves (``sample.lin_poses``, ≤ 1 mm) and all
joint moves (``sample.ptp_axes``, no checked point moves more than 1 mm between samples) at once
and measures per move the largest distance of the tool tip from its path and the smallest
clearance of the body from the keep-out volume. Linear moves are followed through the inverse
kinematics on the IK branch they start on, unwrapped continuously as the controller moves the
axes: every sample must be reachable, within the joint limits, away from the singularities
(``SINGULARITY_SHARE`` of the cell's thresholds), within the rated axis speeds at the move's
speed, and the move must arrive with the axis values the plan expects. ``MotionCheck.violations``
says what fails; a run refuses the program (``UnsafeMotionError``) when it is not empty.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.cl.toolpath import RAPID_KINDS
from postproc.collision import cache, sweep
from postproc.collision.model import CollisionModel
from postproc.collision.query import check_joints
from postproc.errors import UnsafeMotionError
from postproc.motion import keepout as K
from postproc.motion import sample as S
from postproc.motion.timing import lin_duration
from postproc.optimise.plan import Plan
from postproc.robot import kinematics
from postproc.robot.model import Cell, Robot
from postproc.threads import configured_threads

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: Axis values a linear move may arrive with beyond the plan's (rad): rounding only.
ARRIVAL_TOLERANCE = 1e-4
#: A joint move's target must be at least this clear of the keep-out volume when its start is
#: unknown (m): nothing moves from an unknown position to a point near the part.
UNKNOWN_START_CLEARANCE = 0.0
#: Between its CL points a linear move must keep this share of the cell's singularity margins (the
#: plan keeps the whole margin at every CL point; a short cut step bends the wrist by a fraction of
#: a degree between them, a long rapid can cross the singularity itself: ours).
SINGULARITY_SHARE = 0.5
#: The sweep step of the collision check along every move (m): no capsule point moves farther between
#: two checked poses (``postproc.collision.sweep``; the search keeps its poses clear by more).
COLLISION_STEP = 0.001
#: Shown per kind of violation, the rest counted.
SHOWN = 5
#: linear moves sampled at a time (about 6 kB each of working memory, with their samples)
LIN_CHUNK = 8192


@dataclass(frozen=True)
class MoveTable:
    """The program's moves in execution order (K moves), base-frame SI values.

    ``joint (K,)`` bool; ``q_start, q_end (K, 6)`` rad (``q_start`` NaN where the start is unknown);
    ``T_start, T_end (K, 4, 4)`` base_T_tcp (NaN where unknown); ``speed (K,)`` m/s of a linear
    move (NaN for a joint move); ``cl (K,)`` the CL motion (−1 for an added move); ``point (K,)`` the
    CL point a move belongs to (its own for a CL motion, the anchor point for an added one);
    ``transition, step (K,)`` index into ``plan.transitions`` and into its moves (−1 for CL
    motions); ``ref (K,)`` 0 no path, 1 the CL segment ``ref_a -> ref_b``, 2 the tool-axis ray
    from ``ref_a`` along ``ref_b``; ``blended (K,)`` the move is blended into the next one.
    """

    joint: NDArray[np.bool_]
    q_start: F64
    q_end: F64
    T_start: F64
    T_end: F64
    speed: F64
    cl: I64
    point: I64
    transition: I64
    step: I64
    ref: NDArray[np.int8]
    ref_a: F64
    ref_b: F64
    blended: NDArray[np.bool_]

    def __len__(self) -> int:
        return int(self.joint.shape[0])


@dataclass(frozen=True)
class MotionCheck:
    """What the checker measured.

    Per move (``moves``): ``deviation (K,)`` m, the largest distance of the tool tip from its path
    (NaN without a path), ``tolerance (K,)`` m, ``clearance (K,)`` m, the smallest signed distance
    of the tool's body from the keep-out volume along a joint move (negative: inside; NaN for a
    linear move); ``samples`` the number of sampled poses. ``violations`` the messages.
    """

    moves: MoveTable
    deviation: F64
    tolerance: F64
    clearance: F64
    samples: int
    violations: tuple[str, ...]
    keepout: K.KeepOut
    notes: tuple[str, ...] = ()
    reasons: dict[int, str] = field(default_factory=dict)  # move -> its first problem
    #: per move a lower bound of its clearance from the cell's objects (m; NaN: not checked)
    collision: F64 | None = None

    @property
    def ok(self) -> bool:
        return not self.violations

    @property
    def flagged(self) -> tuple[int, ...]:
        """The moves with a problem, in program order."""
        return tuple(sorted(self.reasons))

    def reason_of(self, k: int) -> str:
        return self.reasons.get(k, "")

    def summary(self, plan: Plan | None = None) -> dict[str, Any]:
        """The figures the report, the program header and ``-v`` show (``plan`` names the moves)."""
        dev = self.deviation
        has = np.isfinite(dev)
        lin = ~self.moves.joint
        jm = self.moves.joint & np.isfinite(self.clearance)
        k_dev = int(np.nanargmax(np.where(has, dev, -np.inf))) if has.any() else None
        k_clr = int(np.nanargmin(np.where(jm, self.clearance, np.inf))) if jm.any() else None
        col = self.collision
        k_col = None
        if col is not None and np.isfinite(col).any():
            k_col = int(np.nanargmin(np.where(np.isfinite(col), col, np.inf)))
        extra: dict[str, Any] = {}
        if k_col is not None and col is not None:
            extra = {
                "min_collision_clearance_mm": round(float(col[k_col]) * 1000.0, 3),
                "min_collision_clearance_at": describe(self.moves, k_col, plan),
            }
        return {
            "moves": len(self.moves),
            "linear_moves": int(lin.sum()),
            "joint_moves": int(self.moves.joint.sum()),
            "added_moves": int((self.moves.cl < 0).sum()),
            "samples": self.samples,
            "max_deviation_mm": None if k_dev is None else round(float(dev[k_dev]) * 1000.0, 4),
            "max_deviation_at": None if k_dev is None else describe(self.moves, k_dev, plan),
            "min_clearance_mm": None if k_clr is None else round(float(self.clearance[k_clr]) * 1000.0, 3),
            "min_clearance_at": None if k_clr is None else describe(self.moves, k_clr, plan),
            "keepout": self.keepout.as_dict(),
            "violations": len(self.violations),
            "notes": list(self.notes),
        } | extra


def describe(mv: MoveTable, k: int, plan: Plan | None = None) -> str:
    """``motion 87 (line 203)`` or ``reorient before motion 88`` for move ``k``."""
    line = ""
    if plan is not None and 0 <= int(mv.point[k]) < len(plan.toolpath):
        line = f" (line {int(plan.toolpath.line[int(mv.point[k])])})"
    if mv.cl[k] >= 0:
        return f"motion {int(mv.cl[k]) + 1}{line}"
    if plan is not None:
        t = plan.transitions[int(mv.transition[k])]
        kind = t.moves[int(mv.step[k])].kind
        where = f"motion {t.before + 1}" if t.before < len(plan.toolpath) else "the end"
        return f"{kind} before {where}{line}"
    return f"added move at point {int(mv.point[k]) + 1}"


# ----------------------------------------------------------------------------------------------
# The program's moves
# ----------------------------------------------------------------------------------------------


def _frames(base_T_mcs: F64, op: I64, R: F64, xyz: F64) -> F64:
    """``(K, 4, 4)`` base_T_tcp from tool frames ``R (K, 3, 3)``, ``xyz (K, 3)`` in the MCS of ``op``."""
    T = np.zeros((op.size, 4, 4))
    B = base_T_mcs[op]
    T[:, :3, :3] = np.einsum("kij,kjl->kil", B[:, :3, :3], R)
    T[:, :3, 3] = np.einsum("kij,kj->ki", B[:, :3, :3], xyz) + B[:, :3, 3]
    T[:, 3, 3] = 1.0
    return T


def moves(plan: Plan) -> MoveTable:
    """The program's moves in execution order (see the module docstring)."""
    tp = plan.toolpath
    cell = plan.cell
    n = len(tp)
    bTm = np.asarray(plan.base_T_mcs, dtype=float).reshape(-1, 4, 4)
    op_cl = np.asarray(tp.op, dtype=np.int64) if tp.operations else np.zeros(n, dtype=np.int64)
    jm_cl = plan.joint_moves()
    # CL motions: Cartesian targets (what a linear move goes to)
    T_cl = _frames(bTm, op_cl, np.asarray(plan.mcs_R_tcp, dtype=float), np.asarray(tp.xyz, dtype=float))
    trans = list(plan.transitions)  # ordered by ``before`` (the Plan's invariant)
    if any(a.before > b.before for a, b in zip(trans, trans[1:], strict=False)):
        raise ValueError("plan.transitions must be ordered by their position (before)")
    rows: list[tuple[int, int, int]] = []  # (transition, step, before) of the added moves
    for ti, t in enumerate(trans):
        rows.extend((ti, si, t.before) for si in range(len(t.moves)))
    m = len(rows)
    K_ = n + m
    before = np.array([r[2] for r in rows], dtype=np.int64)
    # position of CL motion j: j + number of added moves anchored at or before j
    pos_cl = np.arange(n) + np.searchsorted(before, np.arange(n), side="right")
    pos_add = np.empty(m, dtype=np.int64)
    if m:
        step = np.array([r[1] for r in rows], dtype=np.int64)
        pos_add = before + np.searchsorted(before, before, side="left") + step

    joint = np.zeros(K_, dtype=bool)
    # a move starts where the one before ends: start and end are two views of one array each
    # (row 0: the unknown start of the first move)
    q_all = np.zeros((K_ + 1, 6))
    T_all = np.zeros((K_ + 1, 4, 4))
    q_all[0], T_all[0] = np.nan, np.nan
    q_start, q_end = q_all[:-1], q_all[1:]
    T_start, T_end = T_all[:-1], T_all[1:]
    speed = np.full(K_, np.nan)
    cl = np.full(K_, -1, dtype=np.int64)
    point = np.zeros(K_, dtype=np.int64)
    tr = np.full(K_, -1, dtype=np.int64)
    st = np.full(K_, -1, dtype=np.int64)
    kind_add = ["" for _ in range(m)]

    rapid = np.isin(tp.kind, sorted(RAPID_KINDS))
    feed = np.where(rapid, cell.rapid_speed, np.asarray(tp.feed, dtype=float))
    feed = np.where(np.isfinite(feed) & (feed > 0), feed, cell.rapid_speed)
    joint[pos_cl] = jm_cl
    q_end[pos_cl] = plan.q
    T_end[pos_cl] = T_cl
    p_cl = T_cl[:, :3, 3].copy()  # (N, 3) CL points in the base frame (the toolpath's own xyz)
    a_cl = -T_cl[:, :3, 2]  # tool axis (tip -> up)
    del T_cl  # (N, 4, 4): not held through the rest (T_end has it)
    speed[pos_cl] = np.where(jm_cl, np.nan, feed)
    cl[pos_cl] = np.arange(n)
    point[pos_cl] = np.arange(n)
    if m:
        mv_list = [trans[ti].moves[si] for ti, si, _ in rows]
        j_add = np.array([mv.joint for mv in mv_list], dtype=bool)
        q_add = np.stack([mv.q for mv in mv_list])
        R_add = np.stack([mv.mcs_R_tcp for mv in mv_list])
        x_add = np.stack([mv.xyz for mv in mv_list])
        op_add = np.array([mv.op for mv in mv_list], dtype=np.int64)
        joint[pos_add] = j_add
        q_end[pos_add] = q_add
        T_end[pos_add] = _frames(bTm, op_add, R_add, x_add)
        speed[pos_add] = np.where(j_add, np.nan, cell.rapid_speed)
        tr[pos_add] = [r[0] for r in rows]
        st[pos_add] = [r[1] for r in rows]
        point[pos_add] = np.clip(before - 1, 0, max(n - 1, 0))
        point[pos_add[before == 0]] = 0
        kind_add = [mv.kind for mv in mv_list]
    # a joint move ends where its axis values put the tool, whatever its Cartesian twin says
    if joint.any():
        T_end[joint] = kinematics.fk(cell.robot, q_end[joint]) @ cell.flange_T_tcp

    # the path each move keeps
    ref = np.zeros(K_, dtype=np.int8)
    ref_a = np.full((K_, 3), np.nan)
    ref_b = np.full((K_, 3), np.nan)
    prev_cl = np.full(K_, -1, dtype=np.int64)
    prev_cl[1:] = cl[:-1]
    # CL motion j: after CL motion j-1 directly, or after a reconfigure transition before j
    # per CL motion: 0 no transition before it, 1 a reconfiguration (back at the CL point before),
    # 2 another one (the tool left through the clear height)
    before_kind = np.zeros(n + 1, dtype=np.int8)
    for t in trans:
        before_kind[t.before] = 1 if t.reason == "reconfigure" else 2
    ks = np.flatnonzero(cl >= 1)
    js = cl[ks]
    on_path = ((prev_cl[ks] == js - 1) & (before_kind[js] != 2)) | (before_kind[js] == 1)
    seg_k, seg_j = ks[on_path], js[on_path]
    ref[seg_k], ref_a[seg_k], ref_b[seg_k] = 1, p_cl[seg_j - 1], p_cl[seg_j]
    up = ~on_path & ~joint[ks]
    ray_k, ray_j = ks[up], js[up]
    ref[ray_k], ref_a[ray_k], ref_b[ray_k] = 2, p_cl[ray_j], a_cl[ray_j]
    k0 = np.flatnonzero((cl == 0) & ~joint)
    if k0.size:
        ref[k0], ref_a[k0], ref_b[k0] = 2, p_cl[0], a_cl[0]
    for i, k in enumerate(pos_add.tolist()):
        if not joint[k] and kind_add[i] in ("retract", "approach") and n:
            j = int(point[k])
            ref[k], ref_a[k], ref_b[k] = 2, p_cl[j], a_cl[j]
    blended = np.zeros(K_, dtype=bool)
    if K_ > 1 and cell.approximation_mm > 0:
        nxt_cl_lin = (cl[1:] >= 0) & ~joint[1:]
        blended[:-1] = (cl[:-1] >= 0) & ~joint[:-1] & nxt_cl_lin
    return MoveTable(
        joint=joint, q_start=q_start, q_end=q_end, T_start=T_start, T_end=T_end, speed=speed,
        cl=cl, point=point, transition=tr, step=st, ref=ref, ref_a=ref_a, ref_b=ref_b,
        blended=blended,
    )


def moves_around(plan: Plan, befores: set[int] | None = None) -> MoveTable:
    """The ``moves`` of ``plan``'s transitions (those placed before the CL motions ``befores``;
    None: all) with the CL motion before and after each, in execution order, and nothing else:
    the table of a check of the added moves only (``check(added_only=True)``), a few rows per
    transition instead of one per CL motion. Its rows are those of ``moves(plan)`` (the same
    values and indices: ``cl``, ``point`` and ``transition`` name the plan's own) where they
    are checked — a transition's moves and the move after it; the CL motion before a transition
    only gives the first move's start."""
    tp = plan.toolpath
    n = len(tp)
    trans = plan.transitions
    kept = [ti for ti, t in enumerate(trans) if befores is None or t.before in befores]
    pts = {0} if befores is None and n else set()  # the first motion (checked when a joint move)
    for ti in kept:
        b = trans[ti].before
        pts.update(j for j in (b - 1, b) if 0 <= j < n)
    J = np.array(sorted(pts), dtype=np.int64)
    sub_tp = dataclasses.replace(
        tp, xyz=tp.xyz[J], axis=tp.axis[J], line=tp.line[J], kind=tp.kind[J], feed=tp.feed[J],
        op=tp.op[J], events=(), stop=tp.stop[J], dwell=tp.dwell[J],
    )
    # positions in the part: a transition before CL motion b comes before its index in J (b is in
    # J, b - 1 right before it: the same neighbours as in the whole program)
    sub_trans = tuple(
        dataclasses.replace(trans[ti], before=int(np.searchsorted(J, trans[ti].before))) for ti in kept
    )
    sub = dataclasses.replace(
        plan, toolpath=sub_tp, gamma=plan.gamma[J], q=plan.q[J], kappa=plan.kappa[J],
        deflection=plan.deflection[J], branch=plan.branch[J], segment=plan.segment[J],
        mcs_R_tcp=plan.mcs_R_tcp[J], x_ref=plan.x_ref[J], joint_move=plan.joint_moves()[J],
        transitions=sub_trans, baselines={},
    )
    mv = moves(sub)
    cl = np.where(mv.cl >= 0, J[np.maximum(mv.cl, 0)], -1)
    tr = np.where(mv.transition >= 0, np.asarray(kept, dtype=np.int64)[np.maximum(mv.transition, 0)], -1)
    point = J[mv.point] if J.size else mv.point
    # blended as in the whole program: a linear CL motion followed by the next CL motion, linear
    blended = np.zeros(len(mv), dtype=bool)
    if plan.cell.approximation_mm > 0 and J.size:
        jm = plan.joint_moves()
        after = np.zeros(n + 1, dtype=bool)  # a transition before CL motion j
        after[[t.before for t in trans]] = True
        j = np.maximum(cl, 0)
        nxt = np.minimum(j + 1, n - 1)
        blended = (cl >= 0) & ~mv.joint & (j + 1 < n) & ~after[j + 1] & ~jm[nxt]
    return dataclasses.replace(mv, cl=cl, point=point, transition=tr, blended=blended)


# ----------------------------------------------------------------------------------------------
# The checks
# ----------------------------------------------------------------------------------------------


def reach_bound(plan: Plan, body: F64) -> F64:
    """``(6,)`` m: per axis a bound of the distance of any checked point from that axis (the links
    beyond it, end to end, plus the farthest body point from the flange), for the PTP sampling."""
    return reach_bound_of(plan.cell.robot, body)


def reach_bound_of(robot: Robot, body: F64) -> F64:
    """``reach_bound`` of ``robot`` with the tool ``body (K, 3)`` m in the flange frame."""
    p = robot.opw
    tool = float(np.max(np.linalg.norm(body, axis=1)))
    wrist = p.c4 + tool
    forearm = p.c3 + abs(p.a2) + wrist
    arm = p.c2 + forearm
    return np.array([abs(p.a1) + abs(p.b) + arm, arm, forearm, wrist, wrist, wrist])


def check(
    plan: Plan,
    keepout: K.KeepOut | None = None,
    added_only: bool = False,
    befores: set[int] | None = None,
    collisions: bool = True,
) -> MotionCheck:
    """Simulate ``plan``'s program (module docstring); never raises for what it finds.
    ``added_only``: only the moves of the transitions and the CL motion after each (for the
    planner's rounds, in which only those change), and of those only the transitions placed
    before the CL motions ``befores`` if given (the result's table holds those and their
    neighbours only: ``moves_around``; its other rows get NaN figures). ``collisions``:
    also sweep every checked move against the cell's objects (``postproc.collision``; a no-op for
    a cell without obstacles). With more than one thread the linear moves' sweeps run on a
    worker of their own beside the rest of the check (the same result)."""
    side = None
    if collisions and cache.enabled(plan.cell) and configured_threads() > 1:
        side = ThreadPoolExecutor(max_workers=1, thread_name_prefix="postproc-check")
    try:
        return _check(plan, keepout, added_only, befores, collisions, side)
    finally:
        if side is not None:
            side.shutdown(wait=True)


def _check(
    plan: Plan,
    keepout: K.KeepOut | None,
    added_only: bool,
    befores: set[int] | None,
    collisions: bool,
    side: ThreadPoolExecutor | None,
) -> MotionCheck:
    """``check`` with the worker ``side`` for the sweeps (None: inline)."""
    cell = plan.cell
    robot = cell.robot
    spec = cell.clearance
    ko = keepout or plan.keepout or K.resolve(spec, plan.toolpath)
    # the added moves only: a table of the transitions and their neighbours, not of the program
    mv = moves_around(plan, befores) if added_only else moves(plan)
    chosen = np.ones(len(mv), dtype=bool)
    if added_only:
        chosen = mv.cl < 0
        if befores is not None:
            at = np.array([plan.transitions[int(t)].before in befores if t >= 0 else False
                           for t in mv.transition.tolist()], dtype=bool)
            chosen &= at
        chosen[1:] |= chosen[:-1].copy()  # the move after an added one starts where it ended
        if len(mv):
            chosen[0] |= bool(mv.joint[0]) and befores is None
    n_mv = len(mv)
    deviation = np.full(n_mv, np.nan)
    clearance = np.full(n_mv, np.nan)
    collision = np.full(n_mv, np.nan)  # lower bound of the clearance from the cell's objects along the move
    model = cache.model_for(cell, plan.toolpath) if collisions else None
    apo = cell.approximation_mm / 1000.0
    tolerance = spec.path_tolerance + np.where(mv.blended, apo, 0.0)
    issues: dict[str, list[tuple[int, str]]] = {}

    reasons: dict[int, str] = {}
    # what the checks find, in the order they find it; the linear moves' sweeps against the objects
    # run on ``side`` beside the rest, their findings taken in their place when all is done: the
    # same figures and messages in the same order
    found: list[tuple[str, int, str] | Future[list[tuple[str, int, str]]]] = []

    def flag(kind: str, k: int, text: str) -> None:
        found.append((kind, k, text))

    def beside(fn: Callable[..., None], *args: Any) -> None:
        """``fn(*args, flag)`` on the side worker (inline without one)."""
        if side is None:
            fn(*args, flag)
            return

        def run() -> list[tuple[str, int, str]]:
            mine: list[tuple[str, int, str]] = []
            fn(*args, lambda kind, k, text: mine.append((kind, k, text)))
            return mine

        found.append(side.submit(run))

    total = 0
    # -- linear moves -----------------------------------------------------------------------------
    lin = np.flatnonzero(~mv.joint & np.isfinite(mv.T_start[:, 0, 0]) & chosen)
    carry = False  # the last sample of the chunk before was unreachable (``_check_lin_axes``)
    # in chunks of LIN_CHUNK moves: the samples' poses and IK are the check's working memory,
    # bounded here instead of growing with the path (each move lies within one chunk)
    for c0 in range(0, lin.size, LIN_CHUNK):
        part = lin[c0 : c0 + LIN_CHUNK]
        Ta, Tb = mv.T_start[part], mv.T_end[part]
        pieces = S.lin_pieces(Ta, Tb)
        big = pieces > S.MAX_SAMPLES
        for i in np.flatnonzero(big).tolist():
            flag("size", int(part[i]), f"too long to sample ({pieces[i]} pieces)")
        pieces = np.minimum(pieces, S.MAX_SAMPLES)
        smp = S.fractions(pieces)
        total += smp.s.size
        T = S.lin_poses(Ta, Tb, smp)  # (S, 4, 4)
        tip = T[:, :3, 3]
        k_of = part[smp.move]
        d = np.full(smp.s.size, np.nan)
        seg = mv.ref[k_of] == 1
        if seg.any():
            d[seg] = S.point_segment_distance(tip[seg], mv.ref_a[k_of[seg]], mv.ref_b[k_of[seg]])
        ray = mv.ref[k_of] == 2
        if ray.any():
            a, u = mv.ref_a[k_of[ray]], mv.ref_b[k_of[ray]]
            far = a + u * 1e3  # a 1 km ray: the segment formula then measures the ray
            d[ray] = S.point_segment_distance(tip[ray], a, far)
        has_ref = mv.ref[part] > 0
        dev = np.full(part.size, np.nan)
        if np.isfinite(d).any():
            dmax = np.full(part.size, -np.inf)
            np.maximum.at(dmax, smp.move[np.isfinite(d)], d[np.isfinite(d)])
            dev = np.where(has_ref, dmax, np.nan)
        deviation[part] = dev
        for i in np.flatnonzero(has_ref & (dev > tolerance[part])).tolist():
            k = int(part[i])
            flag("deviation", k, f"the tool tip leaves its path by {dev[i] * 1000:.3f} mm "
                 f"(tolerance {tolerance[k] * 1000:.3f} mm)")
        q_lin, bad_lin, carry = _check_lin_axes(plan, mv, part, smp, T, flag, carry)
        if model is not None:
            beside(_collide_lin, model, mv, part, smp, q_lin, bad_lin, collision)
    # -- added linear moves at the clear height: their body must stay out of the keep-out volume -----
    body, radii = K.body_points(cell.flange_T_tcp, spec)
    wTb: F64 = np.asarray(np.linalg.inv(cell.base_T_wobj), dtype=float)
    high = [k for k in lin.tolist() if mv.transition[k] >= 0 and
            plan.transitions[int(mv.transition[k])].moves[int(mv.step[k])].kind in ("travel", "reorient")]
    if high:
        ks = np.asarray(high, dtype=np.int64)
        smp_h = S.fractions(np.minimum(S.lin_pieces(mv.T_start[ks], mv.T_end[ks]), S.MAX_SAMPLES))
        Th = S.lin_poses(mv.T_start[ks], mv.T_end[ks], smp_h) @ np.linalg.inv(cell.flange_T_tcp)
        W = wTb @ Th
        pts = np.matmul(W[:, :3, :3], body.T).transpose(0, 2, 1) + W[:, None, :3, 3]
        clr_h = np.min(ko.signed_distance(pts) - radii[None, :], axis=1)
        cmin_h = np.full(ks.size, np.inf)
        np.minimum.at(cmin_h, smp_h.move, clr_h)
        clearance[ks] = cmin_h
        total += smp_h.s.size
        for i in np.flatnonzero(cmin_h < 0.0).tolist():
            flag("keepout", int(ks[i]), f"the linear move at the clear height enters the keep-out volume by "
                 f"{-cmin_h[i] * 1000:.1f} mm ({ko.source})")
    # -- joint moves ------------------------------------------------------------------------------
    jm = np.flatnonzero(mv.joint & chosen)
    known = jm[np.isfinite(mv.q_start[jm, 0])]
    unknown = jm[~np.isfinite(mv.q_start[jm, 0])]
    if known.size:
        pieces = S.ptp_pieces(mv.q_start[known], mv.q_end[known], reach_bound(plan, body))
        for i in np.flatnonzero(pieces > S.MAX_SAMPLES).tolist():
            flag("size", int(known[i]), f"sweeps too far to sample ({pieces[i]} pieces)")
        smp = S.fractions(np.minimum(pieces, S.MAX_SAMPLES))
        total += smp.s.size
        q = S.ptp_axes(mv.q_start[known], mv.q_end[known], smp)
        clr, tip = _clearance(plan, ko, q, body, radii, wTb)  # (S,), (S, 3) base frame
        # a CL motion programmed as a joint move after its CL predecessor must keep the CL segment
        k_of = known[smp.move]
        seg = mv.ref[k_of] == 1
        if seg.any():
            d = S.point_segment_distance(tip[seg], mv.ref_a[k_of[seg]], mv.ref_b[k_of[seg]])
            dmax = np.full(known.size, -np.inf)
            np.maximum.at(dmax, smp.move[seg], d)
            has = mv.ref[known] == 1
            deviation[known[has]] = dmax[has]
            for i in np.flatnonzero(has & (dmax > tolerance[known])).tolist():
                k = int(known[i])
                flag("deviation", k, "the joint move's tool tip leaves the CL path by "
                     f"{dmax[i] * 1000:.1f} mm (tolerance {tolerance[k] * 1000:.3f} mm)")
        cmin = np.full(known.size, np.inf)
        np.minimum.at(cmin, smp.move, clr)
        clearance[known] = cmin
        for i in np.flatnonzero(cmin < 0.0).tolist():
            flag("keepout", int(known[i]), f"the joint move enters the keep-out volume by "
                 f"{-cmin[i] * 1000:.1f} mm ({ko.source})")
        if model is not None:
            sw = sweep.check_joint_moves(model, mv.q_start[known], mv.q_end[known], COLLISION_STEP)
            _flag_collisions(model, known, sw, collision, flag, "joint move")
    notes: list[str] = []
    if unknown.size:
        clr, _ = _clearance(plan, ko, mv.q_end[unknown], body, radii, wTb)
        clearance[unknown] = clr
        for i in np.flatnonzero(clr < UNKNOWN_START_CLEARANCE).tolist():
            flag("keepout", int(unknown[i]), f"a joint move from an unknown position ends "
                 f"{-clr[i] * 1000:.1f} mm inside the keep-out volume ({ko.source})")
        if spec.home is None:
            notes.append("the program's first joint move starts wherever the robot is (no [home] in "
                         "the cell): its path is not checked, only that its target is clear")
    limits = np.flatnonzero(mv.joint & chosen & ~kinematics.within_limits(robot, mv.q_end))
    for k in limits.tolist():
        flag("limits", int(k), "the joint move's target is outside the axis ranges")
    violations: list[str] = []
    if model is not None and unknown.size:
        end = check_joints(model, mv.q_end[unknown], exact_below=COLLISION_STEP)
        collision[unknown] = end.clearance
        for i in np.flatnonzero(end.clearance <= 0).tolist():
            flag("collision", int(unknown[i]), "the joint move's target collides: "
                 f"{_pair(model, int(end.part[i]), int(end.obstacle[i]))}")
    for item in found:  # (each sweep's result waited for in turn)
        for kind, k, text in item.result() if isinstance(item, Future) else (item,):
            issues.setdefault(kind, []).append((k, f"{describe(mv, k, plan)}: {text}"))
            reasons.setdefault(k, text)
    for kind in ("deviation", "keepout", "collision", "arrival", "reach", "limits", "singularity", "speed",
                 "size"):
        items = issues.get(kind, [])
        violations.extend(text for _, text in items[:SHOWN])
        if len(items) > SHOWN:
            violations.append(f"... and {len(items) - SHOWN} more moves with the same kind of problem")
    return MotionCheck(
        moves=mv, deviation=deviation, tolerance=tolerance, clearance=clearance, samples=total,
        violations=tuple(violations), keepout=ko, notes=tuple(notes), reasons=reasons, collision=collision,
    )


def _clearance(plan: Plan, ko: K.KeepOut, q: F64, body: F64, radii: F64, wTb: F64) -> tuple[F64, F64]:
    return body_clearance(plan.cell.robot, ko, q, body, radii, wTb)


def body_clearance(
    robot: Robot, ko: K.KeepOut, q: F64, body: F64, radii: F64, wTb: F64
) -> tuple[F64, F64]:
    """``(S,)`` the smallest clearance of the body points ``body (K, 3)`` (flange frame, radii
    ``(K,)``) from ``ko`` at the axis values ``q (S, 6)``, with ``wTb`` = wobj_T_base, and the
    tool tips ``(S, 3)`` in the base frame."""
    out = np.empty(q.shape[0])
    tips = np.empty((q.shape[0], 3))
    chunk = max(1, 400_000 // max(1, body.shape[0]))
    for lo in range(0, q.shape[0], chunk):
        F = kinematics.fk(robot, q[lo : lo + chunk])  # (s, 4, 4) base_T_flange
        tips[lo : lo + chunk] = F[:, :3, :3] @ body[0] + F[:, :3, 3]
        W = wTb @ F  # wobj_T_flange
        pts = np.matmul(W[:, :3, :3], body.T).transpose(0, 2, 1) + W[:, None, :3, 3]  # (s, K, 3)
        out[lo : lo + chunk] = np.min(ko.signed_distance(pts) - radii[None, :], axis=1)
    return out, tips


def _check_lin_axes(
    plan: Plan, mv: MoveTable, lin: I64, smp: S.Samples, T: F64, flag: Any, carry: bool = False
) -> tuple[F64, NDArray[np.bool_], bool]:
    """IK branch, reach, limits, singularities, axis speeds and arrival of the linear moves ->
    the axis values at the samples as the controller moves them ``(S, 6)``, which moves leave
    their branch's reach ``(L,)`` and whether the last sample is unreachable (the next chunk's
    ``carry``: the sample before the first one, the chunk before's last, was unreachable)."""
    cell = plan.cell
    robot = cell.robot
    c = cell.constraints
    F = T @ np.linalg.inv(cell.flange_T_tcp)
    q_start = mv.q_start[lin]  # (L, 6)
    branch = kinematics.branch_index(robot, q_start)  # (L,)
    sol = kinematics.ik(robot, F)  # (S, 8, 6)
    q = np.asarray(sol[np.arange(smp.s.size), branch[smp.move]])  # (S, 6)
    bad = ~np.all(np.isfinite(q), axis=1)
    # unwrap continuously from each move's start, as the controller moves the axes
    d = np.empty_like(q)
    d[1:] = kinematics.wrap(q[1:] - q[:-1])
    d[smp.first] = kinematics.wrap(q[smp.first] - q_start)
    d[bad] = 0.0
    after_bad = np.zeros(smp.s.size, dtype=bool)
    after_bad[np.minimum(np.flatnonzero(bad) + 1, smp.s.size - 1)] = True
    after_bad[0] |= carry
    d[after_bad & ~bad] = 0.0  # no step across an unreachable stretch (reported below)
    cs = np.cumsum(d, axis=0)
    base = cs[smp.first] - d[smp.first]
    qc = q_start[smp.move] + cs - base[smp.move]  # (S, 6)
    moves_bad = np.zeros(lin.size, dtype=bool)
    np.logical_or.at(moves_bad, smp.move, bad)
    for i in np.flatnonzero(moves_bad).tolist():
        flag("reach", int(lin[i]), "the linear move leaves the reach of its IK branch "
             f"({kinematics.BRANCH_LABELS[branch[i]]}) along its way")
    ok = ~bad
    # joint limits (the robot's own ranges)
    out = ok & ~((qc >= robot.q_min - 1e-9) & (qc <= robot.q_max + 1e-9)).all(axis=1)
    _per_move(out, smp, lin, flag, "limits", lambda i: "an axis leaves its range along the linear move")
    # singularities (the cell's thresholds)
    wrist, shoulder, elbow = kinematics.singularity_measures(robot, qc)
    for name, val, lim, unit in (
        ("wrist", wrist, SINGULARITY_SHARE * c.theta5_min, "°"),
        ("shoulder", shoulder, SINGULARITY_SHARE * c.shoulder_min, " mm"),
        ("elbow", elbow, SINGULARITY_SHARE * c.elbow_min, "°"),
    ):
        sing = ok & (val < lim)
        if sing.any():
            worst = np.full(lin.size, np.inf)
            np.minimum.at(worst, smp.move[sing], val[sing])
            scale = 1000.0 if unit == " mm" else 180.0 / np.pi

            def text(i: int, name: str = name, worst: F64 = worst, lim: float = lim, scale: float = scale,
                     unit: str = unit) -> str:
                return (f"passes the {name} singularity along the linear move ({worst[i] * scale:.1f}{unit} "
                        f"from it; between CL points at least {lim * scale:.1f}{unit})")

            _per_move(sing, smp, lin, flag, "singularity", text)
    # axis speeds at the move's speed
    Ta, Tb = mv.T_start[lin], mv.T_end[lin]
    length = np.linalg.norm(Tb[:, :3, 3] - Ta[:, :3, 3], axis=1)
    turn = S.rotation_angle(Ta[:, :3, :3], Tb[:, :3, :3])
    dur = lin_duration(length, turn, mv.speed[lin])  # (L,) s
    ds = np.diff(smp.s, prepend=0.0)
    interior = np.ones(smp.s.size, dtype=bool)
    interior[smp.first] = False
    dq = np.abs(np.diff(qc, axis=0, prepend=qc[:1]))
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = dq / np.maximum(ds * dur[smp.move], 1e-12)[:, None]  # (S, 6) rad/s
    fast = interior & ok & np.roll(ok, 1) & (rate > robot.qd_max * (1 + 1e-6) + 1e-9).any(axis=1)
    if fast.any():
        ratio = np.max(rate / robot.qd_max, axis=1)
        worst = np.zeros(lin.size)
        np.maximum.at(worst, smp.move[fast], ratio[fast])
        _per_move(fast, smp, lin, flag, "speed",
                  lambda i: f"needs {worst[i]:.1f}x an axis' rated speed along the linear move at its speed")
    # arrival: the axis values the controller ends with are the plan's
    last = smp.first + smp.counts - 1
    arrive = qc[last]  # (L, 6)
    off = np.abs(arrive - mv.q_end[lin])
    wrong = ~moves_bad & (off > ARRIVAL_TOLERANCE).any(axis=1)
    for i in np.flatnonzero(wrong).tolist():
        j = int(np.argmax(off[i]))
        flag("arrival", int(lin[i]), f"the linear move arrives with {robot.joint_names[j]} = "
             f"{np.rad2deg(arrive[i, j]):.2f}°, the plan has {np.rad2deg(mv.q_end[lin][i, j]):.2f}°")
    return qc, moves_bad, (bool(bad[-1]) if bad.size else carry)


def _pair(model: CollisionModel, part: int, obstacle: int) -> str:
    p = model.part_names[part] if 0 <= part < len(model.part_names) else "the robot"
    o = model.env.names[obstacle] if 0 <= obstacle < len(model.env.names) else "an object"
    return f"{p} against `{o}`"


def _flag_collisions(
    model: CollisionModel, ks: I64, sw: sweep.SweepClearance, out: F64, flag: Any, what: str
) -> None:
    out[ks] = sw.clearance
    for i in np.flatnonzero(sw.clearance <= 0).tolist():
        pair = _pair(model, int(sw.part[i]), int(sw.obstacle[i]))
        flag("collision", int(ks[i]), f"the {what} collides on its way ({pair}, {sw.at[i]:.0%} along it)")


def _collide_lin(
    model: CollisionModel, mv: MoveTable, lin: I64, smp: S.Samples, qc: F64, bad: NDArray[np.bool_],
    out: F64, flag: Any,
) -> None:
    """The linear moves' sweeps against the cell's objects: the axis values at their samples, the
    arm joint-linear between them (``sweep.check_paths``); moves out of reach are reported already."""
    ok = np.flatnonzero(~bad)
    if ok.size == 0:
        return
    rows = np.concatenate([np.arange(smp.first[i], smp.first[i] + smp.counts[i]) for i in ok.tolist()])
    first = np.r_[0, np.cumsum(smp.counts[ok])[:-1]].astype(np.int64)
    sw = sweep.check_paths(model, qc[rows], first, smp.counts[ok], COLLISION_STEP)
    _flag_collisions(model, lin[ok], sw, out, flag, "linear move")


def _per_move(mask: NDArray[np.bool_], smp: S.Samples, lin: I64, flag: Any, kind: str, text: Any) -> None:
    hit = np.zeros(lin.size, dtype=bool)
    np.logical_or.at(hit, smp.move, mask)
    for i in np.flatnonzero(hit).tolist():
        flag(kind, int(lin[i]), text(i))


def lin_arrival(cell: Cell, q_start: F64, T_start: F64, T_end: F64) -> F64 | None:
    """``(6,)`` the axis values a linear move from ``q_start`` (at ``T_start``, base_T_tcp) to
    ``T_end`` arrives with, followed as the controller does (the start's IK branch, continuous);
    None where it leaves the branch's reach or the axis ranges on the way."""
    robot = cell.robot
    Ta, Tb = T_start[None], T_end[None]
    smp = S.fractions(np.minimum(S.lin_pieces(Ta, Tb), S.MAX_SAMPLES))
    T = S.lin_poses(Ta, Tb, smp)
    b = int(kinematics.branch_index(robot, q_start[None])[0])
    q = np.asarray(kinematics.ik(robot, T @ np.linalg.inv(cell.flange_T_tcp))[:, b])  # (S, 6)
    if not np.all(np.isfinite(q)):
        return None
    d = kinematics.wrap(np.diff(np.vstack([q_start[None], q]), axis=0))
    qc = q_start + np.cumsum(d, axis=0)
    if not np.all(kinematics.within_limits(robot, qc)):
        return None
    return np.asarray(qc[-1], dtype=float)


def require_safe(plan: Plan, result: MotionCheck) -> None:
    """Raise ``UnsafeMotionError`` if the check found anything."""
    if result.violations:
        raise UnsafeMotionError(result.violations, file=plan.toolpath.source)
