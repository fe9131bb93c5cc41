"""The figures a placement is judged by, for the candidate table and the report: the joint-limit
margin of joint values, and the κ / deflection / cycle-time summary of a full plan."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.robot.model import Robot

F64 = NDArray[np.float64]
TWO_PI = 2.0 * np.pi


def joint_margins(robot: Robot, q: F64, twins: bool = False) -> F64:
    """``q (n, 6)`` rad -> ``(n, 6)`` rad, each joint's distance to the nearer of its limits
    (negative outside them, NaN where q is NaN). ``twins``: for the joints with more than a turn of
    travel the best of the value's whole-turn twins (the search's joint values are representatives
    within ±180°, a plan unwraps them)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    lo, hi = robot.q_min, robot.q_max
    out = np.minimum(q - lo, hi - q)
    if twins:
        for i in robot.wide_joints:
            best = out[:, i]
            for k in (-2, -1, 1, 2):
                t = q[:, i] + k * TWO_PI
                best = np.fmax(best, np.minimum(t - lo[i], hi[i] - t))
            out[:, i] = np.where(np.isnan(q[:, i]), np.nan, best)
    return np.asarray(out)


@dataclass(frozen=True)
class PlanFigures:
    """A full plan's worth over its cutting motions: ``kappa_min``, ``kappa_mean`` N/µm,
    ``deflection_max_um``, ``margin_deg`` the smallest joint-limit margin and its joint,
    ``cycle_time_s`` when the plan carries one (else None)."""

    kappa_min: float
    kappa_mean: float
    deflection_max_um: float
    margin_deg: float
    margin_joint: str
    cycle_time_s: float | None

    def as_dict(self) -> dict[str, Any]:
        return {
            "kappa_min": _num(self.kappa_min),
            "kappa_mean": _num(self.kappa_mean),
            "deflection_max_um": _num(self.deflection_max_um),
            "joint_margin_deg": _num(self.margin_deg),
            "joint_margin_joint": self.margin_joint,
            "cycle_time_s": self.cycle_time_s,
        }


def _num(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def cycle_time(plan: Any) -> float | None:
    """The plan's cycle time in s when its optimiser records one (``Plan.motion``), else None."""
    motion = getattr(plan, "motion", None)
    if not isinstance(motion, dict):
        return None
    ct = motion.get("cycle_time_s")
    if isinstance(ct, dict):
        ct = ct.get("total")
    return float(ct) if isinstance(ct, int | float) and not isinstance(ct, bool) else None


def plan_figures(plan: Any) -> PlanFigures:
    """The ``PlanFigures`` of an optimised ``Plan``: κ and deflection as the report sums them up
    (``postproc.report.summary``, over the cutting motions), the joint margin over every motion."""
    from postproc.report.summary import summarise_kappa, summary_scope

    _, mask = summary_scope(plan)
    s = summarise_kappa(plan.kappa, plan.deflection, mask)
    m = joint_margins(plan.cell.robot, plan.q)
    worst = np.nanmin(m, axis=0) if np.isfinite(m).any() else np.full(6, np.nan)
    j = int(np.nanargmin(worst)) if np.isfinite(worst).any() else 0
    return PlanFigures(
        kappa_min=float("nan") if s.kappa_min is None else s.kappa_min,
        kappa_mean=float("nan") if s.kappa_mean is None else s.kappa_mean,
        deflection_max_um=float("nan") if s.deflection_max_um is None else s.deflection_max_um,
        margin_deg=float(np.rad2deg(worst[j])),
        margin_joint=plan.cell.robot.joint_names[j],
        cycle_time_s=cycle_time(plan),
    )
