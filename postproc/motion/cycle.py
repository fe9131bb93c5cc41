"""The program's cycle time (an estimate): cutting moves at their programmed feed, rapids and the
added linear moves at the cell's rapid speed (``timing.lin_duration``), joint moves from the axes'
speeds (the cell's PTP share of the rated speed) and accelerations (``timing.ptp_duration``;
the robot data file's rated accelerations, or an estimate where it has none), and the dwells.
Acceleration phases of linear moves, blending and the controller's look-ahead are not modelled."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from postproc.cl.toolpath import RAPID_KINDS
from postproc.motion import sample as S
from postproc.motion.timing import lin_duration, ptp_duration

if TYPE_CHECKING:
    from postproc.motion.check import MoveTable
    from postproc.optimise.plan import Baseline, Plan
    from postproc.robot.model import Cell

F64 = NDArray[np.float64]
#: ramp time assumed for an axis without a rated acceleration (s from standstill to full speed)
RAMP_ESTIMATE = 0.5


def axis_limits(cell: Cell) -> tuple[F64, F64]:
    """``(qd (6,), qdd (6,))`` of the joint moves: the PTP share of the rated speeds, and the rated
    accelerations (or ``qd_max / RAMP_ESTIMATE`` where the robot data has none)."""
    robot = cell.robot
    qd = robot.qd_max * (cell.ptp_velocity_percent / 100.0)
    qdd = robot.qdd_max if robot.qdd_max is not None else robot.qd_max / RAMP_ESTIMATE
    return qd, np.asarray(qdd, dtype=float)


def move_times(plan: Plan, mv: MoveTable) -> F64:
    """``(K,)`` s per move of ``mv`` (0 for the first move, which starts wherever the robot is)."""
    out = np.zeros(len(mv))
    lin = ~mv.joint & np.isfinite(mv.T_start[:, 0, 0])
    if lin.any():
        Ta, Tb = mv.T_start[lin], mv.T_end[lin]
        length = np.linalg.norm(Tb[:, :3, 3] - Ta[:, :3, 3], axis=1)
        turn = S.rotation_angle(Ta[:, :3, :3], Tb[:, :3, :3])
        out[lin] = lin_duration(length, turn, mv.speed[lin])
    jm = mv.joint & np.isfinite(mv.q_start[:, 0])
    if jm.any():
        qd, qdd = axis_limits(plan.cell)
        out[jm] = ptp_duration(mv.q_end[jm] - mv.q_start[jm], qd, qdd)
    return out


def plan_time(plan: Plan, mv: MoveTable) -> dict[str, float]:
    """The plan's cycle time, s: ``total``, ``cutting`` (CL cutting motions), ``rapid`` (CL rapid
    motions), ``added`` (the moves between the CL motions), ``reconfigure`` (those of
    reconfigurations, part of ``added``), ``dwell`` (the waits at the ends of motions,
    ``ToolPath.dwell``)."""
    t = move_times(plan, mv)
    tp = plan.toolpath
    is_cl = mv.cl >= 0
    rapid_cl = np.zeros(len(mv), dtype=bool)
    rapid_cl[is_cl] = np.isin(tp.kind[mv.cl[is_cl]], sorted(RAPID_KINDS))
    recon = np.zeros(len(mv), dtype=bool)
    for k in np.flatnonzero(~is_cl).tolist():
        recon[k] = plan.transitions[int(mv.transition[k])].reason == "reconfigure"
    dwell = float(np.sum(tp.dwell))
    return {
        "total": float(t.sum()) + dwell,
        "cutting": float(t[is_cl & ~rapid_cl].sum()),
        "rapid": float(t[rapid_cl].sum()),
        "added": float(t[~is_cl].sum()),
        "reconfigure": float(t[recon].sum()),
        "dwell": dwell,
    }


def baseline_time(plan: Plan, times: dict[str, float], baseline: Baseline) -> float | None:
    """A baseline's cycle time on the plan's path (s): the same CL motions and the same start, end
    and operation changes, with the plan's reconfigurations replaced by the baseline's own: at
    every point where the plan may reconfigure, a baseline whose γ jumps beyond Δγ_max or whose
    configuration changes retracts, turns by a joint move and comes back like the plan."""
    if not np.all(baseline.feasible):
        return None
    cell = plan.cell
    qd, qdd = axis_limits(cell)
    seg = np.asarray(plan.segment)
    hard = {t.before for t in plan.transitions if t.reason in ("operation", "tool_change")}
    js = [j for j in (np.flatnonzero(np.diff(seg) != 0)).tolist() if j + 1 not in hard]
    extra = 0.0
    dg_max = cell.constraints.dgamma_max
    for j in js:
        dg = abs((baseline.gamma[j + 1] - baseline.gamma[j] + np.pi) % (2 * np.pi) - np.pi)
        if dg <= dg_max + 1e-9:
            continue
        dq = baseline.q[j + 1] - baseline.q[j]
        retract = 2.0 * cell.clearance.retract / cell.rapid_speed
        extra += float(ptp_duration(dq[None], qd, qdd)[0]) + retract
    return times["total"] - times["reconfigure"] + extra


def summary(plan: Plan, mv: MoveTable) -> dict[str, Any]:
    """Cycle times for the report: the plan's parts and each baseline's total (s, 2 decimals)."""
    return summary_of(plan, plan_time(plan, mv))


def summary_of(plan: Plan, times: dict[str, float]) -> dict[str, Any]:
    """``summary`` from the plan's ``plan_time`` (the move table need not be kept for it)."""
    out: dict[str, Any] = {k: round(v, 2) for k, v in times.items()}
    base: dict[str, float | None] = {}
    for name, b in plan.baselines.items():
        v = baseline_time(plan, times, b)
        base[name] = None if v is None else round(v, 2)
    out["baselines"] = base
    robot = cell_accel_note(plan.cell)
    out["accelerations"] = robot
    return out


def cell_accel_note(cell: Cell) -> str:
    r = cell.robot
    if r.qdd_max is None:
        return f"estimate: {RAMP_ESTIMATE:g} s ramp to the rated speed on every axis (no rated accelerations)"
    return r.accel_source
