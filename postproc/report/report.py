"""The machine-readable report of a post run (``--report report.json``), schema ``postproc.report/1``.

``build_report(plan, ...)`` gathers, from the Plan and what the CLI knows (input name and SHA-256,
options, time per stage), everything a user needs to audit or compare a run: the cell transforms
actually used, the index, objective, grid and constraints, the segment table, per-point arrays, the
κ/deflection summaries of the plan and every baseline, warnings and the points that are infeasible for
every γ. ``write_report`` writes it atomically. The schema is shipped as
``postproc/report/schema.json`` and documented in ``docs/report.md``; ``postproc.report.schema``
validates a report against it.

Units are in the key names (``_deg``, ``_mm``, ``_um``, ``_N``) wherever they are not the report's
defaults; κ is always N/µm. Point indices are 0-based into the tool path (the CLI's messages count
points from 1); ``line`` is the 1-based source line. Non-finite numbers are ``null``.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.cl.toolpath import MOTION_KINDS, RAPID_KINDS, ToolPath
from postproc.optimise.plan import REASONS, Plan
from postproc.report.atomic import write_bytes_atomic
from postproc.report.summary import KappaSummary, plan_summaries

SCHEMA_ID = "postproc.report/1"
MM_PER_M = 1000.0

#: Kinds of segment start, in the priority used when several apply to the same motion.
SEGMENT_STARTS = (
    "path start", "operation", "tool change", "reconfiguration", "rapid", "from", "gohome", "other"
)


# ----------------------------------------------------------------------------- JSON conversion


def _num(x: Any) -> float | int | None:
    """A JSON number (None for NaN/inf)."""
    if isinstance(x, (bool, np.bool_)):
        raise TypeError("a bool is not a number here")
    if isinstance(x, (int, np.integer)):
        return int(x)
    v = float(x)
    return v if math.isfinite(v) else None


def _floats(arr: Any) -> Any:
    """A float array of any shape as nested lists, NaN/inf as None."""
    a = np.asarray(arr, dtype=np.float64)
    if a.ndim == 0:
        return _num(a)
    out = a.astype(object)
    out[~np.isfinite(a)] = None
    return out.tolist()


def _deg(arr: Any) -> Any:
    """Radians -> degrees for settings (limits, margins), rounded to 1e-9° so that 120° reads 120.0."""
    a = np.round(np.rad2deg(np.asarray(arr, dtype=np.float64)), 9)
    return _floats(a)


def _ints(arr: Any) -> list[Any]:
    return [int(v) for v in np.asarray(arr).reshape(-1)]


def _matrix_mm(T: NDArray[np.float64]) -> list[list[float]]:
    """A homogeneous transform (4, 4) in m as nested lists with the translation in mm."""
    M = np.array(T, dtype=np.float64)
    M[:3, 3] *= MM_PER_M
    M += 0.0  # -0.0 -> 0.0
    return [[float(v) for v in row] for row in M]


def jsonable(obj: Any) -> Any:
    """Options and other user data as JSON values: paths and unknown objects become strings, numpy
    values Python ones, tuples and sets lists, non-finite floats None."""
    if obj is None or isinstance(obj, (str, bool)):
        return obj
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (int, float, np.integer, np.floating)):
        return _num(obj)
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        items = sorted(obj, key=str) if isinstance(obj, (set, frozenset)) else obj
        return [jsonable(v) for v in items]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return str(obj)


# ----------------------------------------------------------------------------- pieces


def count_warnings(messages: Iterable[str]) -> list[tuple[str, int]]:
    """Each distinct message once, in order of first appearance, with how often it occurred."""
    counts: dict[str, int] = {}
    for msg in messages:
        counts[msg] = counts.get(msg, 0) + 1
    return list(counts.items())


def _warnings(plan: Plan, other: Iterable[str]) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    for stage, messages in (("parse", plan.toolpath.warnings), ("optimise", plan.warnings)):
        out.extend({"stage": stage, "message": m, "count": c} for m, c in count_warnings(messages))
    known = {w["message"] for w in out}
    out.extend(
        {"stage": "run", "message": m, "count": c} for m, c in count_warnings(other) if m not in known
    )
    return out


def segment_start_kinds(toolpath: ToolPath, starts: NDArray[np.int64]) -> list[str]:
    """Why each segment starts (one of ``SEGMENT_STARTS``): the path's first motion, a new operation,
    a tool change event just before the motion, the motion after a reconfiguration point (the end
    of a run of rapids), a rapid-kind motion, else "other"."""
    tool_changes = {e.before for e in toolpath.events if e.kind == "tool_change"}
    out = []
    for s in (int(v) for v in starts):
        if s == 0:
            out.append("path start")
        elif toolpath.op[s] != toolpath.op[s - 1]:
            out.append("operation")
        elif s in tool_changes:
            out.append("tool change")
        elif int(toolpath.kind[s - 1]) in RAPID_KINDS and int(toolpath.kind[s]) not in RAPID_KINDS:
            out.append("reconfiguration")
        elif int(toolpath.kind[s]) in RAPID_KINDS:
            out.append(MOTION_KINDS[int(toolpath.kind[s])])
        else:
            out.append("other")
    return out


def _motion(plan: Plan) -> dict[str, Any]:
    """The motion checker's figures (``Plan.motion``): largest deviation from the CL path, smallest
    clearance of a joint move, the keep-out volume, the cycle time of the plan and the baselines."""
    return {str(k): jsonable(v) for k, v in plan.motion.items()}


def _motion_summary(plan: Plan) -> dict[str, Any]:
    """The headline of ``_motion``: deviation, clearance, reconfigurations, cycle times."""
    mo = plan.motion
    ct = mo.get("cycle_time_s", {})
    ct = ct if isinstance(ct, dict) else {}
    return {
        "max_deviation_mm": mo.get("max_deviation_mm"),
        "min_clearance_mm": mo.get("min_clearance_mm"),
        "reconfigurations": int(mo.get("reconfigurations", 0)),
        "cycle_time_s": ct.get("total"),
        "baseline_cycle_time_s": dict(ct.get("baselines", {})),
    }


def _transitions(plan: Plan) -> list[dict[str, Any]]:
    """The moves the plan adds between the CL motions."""
    return [
        {
            "before": int(t.before),
            "reason": t.reason,
            "note": t.note,
            "moves": [
                {
                    "kind": m.kind,
                    "joint": bool(m.joint),
                    "q_deg": _floats(np.rad2deg(m.q)),
                    "xyz_mm": _floats(m.xyz * MM_PER_M),
                    "operation": int(m.op),
                }
                for m in t.moves
            ],
        }
        for t in plan.transitions
    ]


def _branch_labels() -> tuple[str, ...] | None:
    try:
        from postproc.robot.kinematics import BRANCH_LABELS
    except ImportError:
        return None
    return tuple(BRANCH_LABELS)


def _segments(plan: Plan) -> list[dict[str, Any]]:
    tp = plan.toolpath
    n = len(plan)
    starts = plan.segment_starts()
    if starts.size == 0:
        return []
    ends = np.r_[starts[1:], n] - 1
    kinds = segment_start_kinds(tp, starts)
    labels = _branch_labels()
    k_min = np.fmin.reduceat(np.asarray(plan.kappa, dtype=np.float64), starts)
    rows = []
    for i, (a, b, kind) in enumerate(zip(starts.tolist(), ends.tolist(), kinds, strict=True)):
        op = int(tp.op[a])
        branch = int(plan.branch[a])
        rows.append({
            "index": i,
            "segment": int(plan.segment[a]),
            "first": a,
            "last": b,
            "points": b - a + 1,
            "first_line": int(tp.line[a]),
            "last_line": int(tp.line[b]),
            "operation": op,
            "operation_name": tp.operations[op].name if 0 <= op < len(tp.operations) else "",
            "branch": branch,
            "branch_label": labels[branch] if labels and 0 <= branch < len(labels) else str(branch),
            "start": kind,
            "start_motion": MOTION_KINDS[int(tp.kind[a])],
            "kappa_min": _num(k_min[i]),
        })
    return rows


def infeasible_points(plan: Plan) -> list[dict[str, Any]]:
    """The points whose every γ cell of the map is infeasible, with the reasons by number of cells
    (exact for a map of any length: the map keeps these points' counts, ``GammaMap.infeasible``)."""
    gmap = plan.gamma_map
    m = gmap.kappa.shape[1]
    out = []
    for r, row in zip(gmap.infeasible.tolist(), gmap.infeasible_counts, strict=True):
        cells = {REASONS[c]: int(row[c]) for c in np.argsort(-row, kind="stable") if c and row[c]}
        names = list(cells)
        if len(names) == 1:
            message = f"{names[0]} for every γ"
        else:
            message = "infeasible for every γ: " + ", ".join(f"{k} at {v} of {m}" for k, v in cells.items())
        out.append({"index": r, "line": int(plan.toolpath.line[r]), "reason": names[0], "message": message,
                    "cells": cells})
    return out


def _summary(s: KappaSummary, tp: ToolPath) -> dict[str, Any]:
    d = s.as_dict()
    d["kappa_min_line"] = None if s.kappa_min_index is None else int(tp.line[s.kappa_min_index])
    d["deflection_max_line"] = (
        None if s.deflection_max_index is None else int(tp.line[s.deflection_max_index])
    )
    return d


def _ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b == 0:
        return None
    return a / b


def _stiffness(plan: Plan) -> dict[str, Any]:
    cell, robot = plan.cell, plan.cell.robot
    own = robot.stiffness is not None and np.array_equal(robot.stiffness, cell.stiffness)
    return {
        "values_Nm_per_rad": _floats(cell.stiffness),
        "source": cell.stiffness_source,
        "origin": "robot data" if own else "cell file",
        # For a cell-file override, whether it is an estimate is whatever its source says.
        "estimate": bool(robot.stiffness_estimate) if own else None,
    }


def _created() -> str:
    """UTC time of writing, or ``SOURCE_DATE_EPOCH`` when set (reproducible builds convention)."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    when = (
        _dt.datetime.fromtimestamp(int(epoch), _dt.UTC) if epoch.isdigit() else _dt.datetime.now(_dt.UTC)
    )
    return when.replace(microsecond=0).strftime("%Y-%m-%dT%H:%M:%SZ")


# ----------------------------------------------------------------------------- the report


def build_report(
    plan: Plan,
    *,
    input_name: str,
    input_sha256: str,
    options: Mapping[str, Any],
    stage_seconds: Mapping[str, float],
    warnings: Iterable[str] = (),
) -> dict[str, Any]:
    """The report of ``plan`` as a JSON-ready dict (schema ``postproc.report/1``).

    ``input_name`` as the user gave it, ``input_sha256`` the hex digest of the input bytes,
    ``options`` the effective options of the run (echoed, made JSON-safe), ``stage_seconds`` the
    wall time per stage (``parse``, ``optimise``, ``emit``, ...). The optimiser's own breakdown
    (``plan.stage_seconds``) is reported separately as ``optimiser_seconds``. ``warnings``: further
    messages the command collected (cell file, emitters, ...), reported with stage ``run`` unless the
    tool path or the plan already carries the same message.
    """
    from postproc import __version__

    tp, cell, robot = plan.toolpath, plan.cell, plan.cell.robot
    n = len(plan)
    cons, idx = cell.constraints, cell.stiffness_index
    grid_deg = np.rad2deg(np.asarray(plan.gamma_grid, dtype=np.float64))
    step = float(np.median(np.diff(grid_deg))) if grid_deg.size > 1 else float(np.rad2deg(cell.gamma_step))
    scope, s_plan, s_base = plan_summaries(plan)
    op_counts = np.bincount(np.asarray(tp.op, dtype=np.int64), minlength=len(tp.operations)) if n else None
    infeasible = infeasible_points(plan)
    map_counts = plan.gamma_map.counts  # every (point, γ) cell, also of a binned map

    return {
        "schema": SCHEMA_ID,
        "generator": {"name": "postproc", "version": __version__},
        "created": _created(),
        "input": {
            "name": str(input_name),
            "sha256": str(input_sha256).lower(),
            "source": tp.source,
            "part_name": tp.part_name,
            "units": tp.units,
            "points": n,
            "operations": [
                {
                    "index": i,
                    "name": op.name,
                    "tool": op.tool,
                    "tool_number": op.tool_number,
                    "line": int(op.line),
                    "points": int(op_counts[i]) if op_counts is not None and i < op_counts.size else 0,
                    "wobj_T_mcs_mm": _matrix_mm(op.wobj_T_mcs),
                }
                for i, op in enumerate(tp.operations)
            ],
        },
        "robot": {
            "name": robot.name,
            "vendor": robot.vendor,
            "source": robot.source,
            "verified": bool(robot.verified),
            "joint_names": list(robot.joint_names),
            "q_min_deg": _deg(robot.q_min),
            "q_max_deg": _deg(robot.q_max),
            "qd_max_deg_s": _deg(robot.qd_max),
            "wide_joints": [int(j) for j in robot.wide_joints],
            "stiffness": _stiffness(plan),
        },
        "cell": {
            "source": cell.source,
            "tool_name": cell.tool_name,
            "tool_number": int(cell.tool_number),
            "base_number": int(cell.base_number),
            "base_T_wobj_mm": _matrix_mm(cell.base_T_wobj),
            "flange_T_tcp_mm": _matrix_mm(cell.flange_T_tcp),
            "base_T_mcs_mm": [_matrix_mm(T) for T in np.asarray(plan.base_T_mcs).reshape(-1, 4, 4)],
        },
        "index": {
            "name": plan.index,
            "rho_mm": _num(idx.rho * MM_PER_M),
            "direction": None if idx.direction is None else _floats(idx.direction),
            "force_N": None if idx.force is None else _floats(idx.force),
            "nominal_force_N": _num(idx.nominal_force),
        },
        "objective": plan.objective,
        "gamma_grid": {
            "step_deg": step,
            "count": int(grid_deg.size),
            "first_deg": _num(grid_deg[0]) if grid_deg.size else None,
            "last_deg": _num(grid_deg[-1]) if grid_deg.size else None,
        },
        "constraints": {
            "limit_margin_deg": _deg(cons.limit_margin),
            "theta5_min_deg": _deg(cons.theta5_min),
            "shoulder_min_mm": float(cons.shoulder_min * MM_PER_M),
            "elbow_min_deg": _deg(cons.elbow_min),
            "dgamma_max_deg": _deg(cons.dgamma_max),
            "joint_speed_fraction": float(cons.joint_speed_fraction),
            "allow_branch_change": bool(cons.allow_branch_change),
        },
        "options": jsonable(dict(options)),
        "segments": _segments(plan),
        "motion": _motion(plan),
        "collision": {str(k): jsonable(v) for k, v in plan.collision.items()},
        "transitions": _transitions(plan),
        "points": {
            "line": _ints(tp.line),
            "kind": [MOTION_KINDS[int(k)] for k in tp.kind],
            "operation": _ints(tp.op),
            "segment": _ints(plan.segment),
            "gamma_deg": _floats(np.rad2deg(plan.gamma)),
            "kappa": _floats(plan.kappa),
            "deflection_um": _floats(np.asarray(plan.deflection, dtype=np.float64) * 1e6),
            "branch": _ints(plan.branch),
            "q_deg": _floats(np.rad2deg(plan.q)),
        },
        "baselines": {
            name: {
                "gamma_deg": _floats(np.rad2deg(b.gamma)),
                "kappa": _floats(b.kappa),
                "feasible": [bool(v) for v in np.asarray(b.feasible).reshape(-1)],
            }
            for name, b in plan.baselines.items()
        },
        "summary": {
            "scope": scope,
            "plan": _summary(s_plan, tp),
            "baselines": {name: _summary(s, tp) for name, s in s_base.items()},
            "motion": _motion_summary(plan),
            "gain": {
                name: {
                    "kappa_min_ratio": _ratio(s_plan.kappa_min, s.kappa_min),
                    "kappa_mean_ratio": _ratio(s_plan.kappa_mean, s.kappa_mean),
                    "deflection_max_ratio": _ratio(s_plan.deflection_max_um, s.deflection_max_um),
                }
                for name, s in s_base.items()
            },
        },
        "warnings": _warnings(plan, warnings),
        "infeasible": {
            "count": len(infeasible),
            "points": infeasible,
            "map_cells": {REASONS[c]: int(map_counts[c]) for c in range(len(REASONS))},
        },
        "stage_seconds": {str(k): float(v) for k, v in stage_seconds.items()},
        "optimiser_seconds": {str(k): float(v) for k, v in plan.stage_seconds.items()},
    }


# ----------------------------------------------------------------------------- writing


def _is_scalar_list(v: list[Any]) -> bool:
    return all(not isinstance(x, (list, dict)) for x in v)


def _small(v: Any) -> bool:
    return isinstance(v, dict) and len(v) <= 8 and all(not isinstance(x, (list, dict)) for x in v.values())


def dumps(report: Mapping[str, Any]) -> str:
    """The report as JSON text: objects indented, arrays of numbers (and rows of them) and short
    records deep in the tree on one line each, so that a 20 000-point report stays readable and
    diffable. Strict JSON (no NaN)."""

    def enc(v: Any, depth: int) -> str:
        pad, inner = "  " * depth, "  " * (depth + 1)
        if isinstance(v, dict):
            if not v:
                return "{}"
            if depth >= 3 and all(not isinstance(x, (list, dict)) or _small(x) for x in v.values()):
                line = json.dumps(v, ensure_ascii=False, allow_nan=False, separators=(", ", ": "))
                if len(line) <= 160:
                    return line
            items = [
                f"{inner}{json.dumps(str(k), ensure_ascii=False)}: {enc(x, depth + 1)}" for k, x in v.items()
            ]
            return "{\n" + ",\n".join(items) + "\n" + pad + "}"
        if isinstance(v, list):
            if _is_scalar_list(v):
                return json.dumps(v, ensure_ascii=False, allow_nan=False, separators=(", ", ": "))
            if all(isinstance(x, list) and _is_scalar_list(x) for x in v):
                rows = [json.dumps(x, allow_nan=False, separators=(", ", ": ")) for x in v]
                if sum(len(r) for r in rows) < 100:
                    return "[" + ", ".join(rows) + "]"
                return "[\n" + ",\n".join(inner + r for r in rows) + "\n" + pad + "]"
            return "[\n" + ",\n".join(inner + enc(x, depth + 1) for x in v) + "\n" + pad + "]"
        return json.dumps(v, ensure_ascii=False, allow_nan=False)

    return enc(dict(report), 0) + "\n"


def write_report(report: Mapping[str, Any], path: str | os.PathLike[str]) -> Path:
    """Write ``report`` as UTF-8 JSON to ``path`` atomically (temporary file, then rename).
    Raises ``TargetError`` when the file cannot be written, ``ValueError`` for a non-finite number."""
    return write_bytes_atomic(path, dumps(report).encode("utf-8"))
