"""What a plan comes to, for ``postproc FILE --summary --plan [--json]``: the stiffness figures, the
cycle time, the moves added between the CL motions (transitions by reason, reconfigurations) and
the motion checker's largest deviation from the CL path and smallest clearance.

``plan_summary_dict`` is JSON-serialisable; ``plan_summary_text`` is the same for people. Every
figure comes from the plan as the optimiser and the motion checker left it (``Plan.transitions``,
``Plan.motion``, ``postproc.report.summary.plan_summaries``), the same numbers as the report's.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from postproc.report.summary import KappaSummary, plan_summaries

if TYPE_CHECKING:
    from postproc.optimise.plan import Plan


def _r(x: Any, nd: int) -> float | None:
    return None if x is None else float(round(float(x), nd)) + 0.0


def _kappa(s: KappaSummary) -> dict[str, Any]:
    return {
        "feasible": s.feasible, "points": s.points,
        "kappa_min": _r(s.kappa_min, 4), "kappa_mean": _r(s.kappa_mean, 4),
        "kappa_min_motion": None if s.kappa_min_index is None else s.kappa_min_index + 1,
        "deflection_max_um": _r(s.deflection_max_um, 2),
    }


def plan_summary_dict(plan: Plan) -> dict[str, Any]:
    """The figures of ``plan`` as plain JSON types (motions 1-based, as the programs number them)."""
    from postproc.optimise.plan import TRANSITION_REASONS

    scope, kappa, baselines = plan_summaries(plan)
    mo = plan.motion
    ct = mo.get("cycle_time_s")
    ct = ct if isinstance(ct, dict) else {}
    by_reason = {r: sum(1 for t in plan.transitions if t.reason == r) for r in TRANSITION_REASONS}
    return {
        "robot": plan.cell.robot.name,
        "index": plan.index,
        "objective": plan.objective,
        "segments": len(plan.segment_starts()),
        "kappa_scope": scope,  # "cutting": over the cutting motions only
        "kappa": _kappa(kappa),
        "baselines": {name: _kappa(s) for name, s in baselines.items()},
        "cycle_time_s": {k: v for k, v in ct.items() if k != "accelerations"},
        "cycle_time_accelerations": ct.get("accelerations"),
        "transitions": len(plan.transitions),
        "transitions_by_reason": {r: n for r, n in by_reason.items() if n},
        "added_moves": sum(len(t.moves) for t in plan.transitions),
        "reconfigurations": by_reason["reconfigure"],
        "kept_continuous": list(mo.get("kept_continuous", [])),
        "motion_check": {
            "moves": mo.get("moves"),
            "max_deviation_mm": mo.get("max_deviation_mm"),
            "max_deviation_at": mo.get("max_deviation_at"),
            "min_clearance_mm": mo.get("min_clearance_mm"),
            "min_clearance_at": mo.get("min_clearance_at"),
            "violations": mo.get("violations"),
        },
        "warnings": len(plan.warnings),
    }


def _num(x: Any, unit: str, nd: int) -> str:
    return "n/a" if x is None else f"{float(x):.{nd}f} {unit}"


def plan_summary_text(d: dict[str, Any]) -> str:
    """``plan_summary_dict`` for people, one fact per line."""
    k = d["kappa"]
    out = [
        f"plan:       {d['robot']}, index {d['index']}, objective {d['objective']}, "
        f"{d['segments']} segment(s)",
        f"kappa:      min {_num(k['kappa_min'], 'N/um', 3)}"
        + (f" (motion {k['kappa_min_motion']})" if k["kappa_min_motion"] else "")
        + f", mean {_num(k['kappa_mean'], 'N/um', 3)}, {k['feasible']}/{k['points']} feasible"
        + f" [{d['kappa_scope']} motions]; worst deflection {_num(k['deflection_max_um'], 'um', 1)}",
    ]
    for name, b in d["baselines"].items():
        out.append(f"  baseline {name}: kappa min {_num(b['kappa_min'], 'N/um', 3)}, "
                   f"mean {_num(b['kappa_mean'], 'N/um', 3)}")
    ct = d["cycle_time_s"]
    if "total" in ct:
        parts = ", ".join(f"{p} {ct[p]:.1f} s" for p in ("cutting", "rapid", "added", "reconfigure", "dwell")
                          if ct.get(p))
        out.append(f"cycle time: {ct['total']:.1f} s" + (f" ({parts})" if parts else ""))
        for name, t in ct.get("baselines", {}).items():
            out.append(f"  baseline {name}: " + ("n/a" if t is None else f"{t:.1f} s"))
    else:
        out.append("cycle time: n/a (no motion check)")
    reasons = ", ".join(f"{r} {n}" for r, n in d["transitions_by_reason"].items())
    out.append(f"transitions: {d['transitions']}" + (f" ({reasons})" if reasons else "")
               + f", {d['added_moves']} added moves, {d['reconfigurations']} reconfiguration(s)")
    if d["kept_continuous"]:
        out.append("kept continuous (no safe reorientation): points "
                   + ", ".join(str(j) for j in d["kept_continuous"]))
    mc = d["motion_check"]
    dev = _num(mc["max_deviation_mm"], "mm", 3) + (
        f" at {mc['max_deviation_at']}" if mc["max_deviation_at"] else ""
    )
    clr = _num(mc["min_clearance_mm"], "mm", 1) + (
        f" at {mc['min_clearance_at']}" if mc["min_clearance_at"] else ""
    )
    out.append(f"motion check: {mc['moves']} moves, largest deviation from the CL path {dev}")
    out.append(f"              smallest clearance of a joint move {clr}, {mc['violations']} violation(s)")
    out.append(f"plan warnings: {d['warnings']}")
    return "\n".join(out) + "\n"
