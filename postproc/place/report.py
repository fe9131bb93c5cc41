"""The search's machine-readable report (``postproc place --report place.json``), schema
``postproc.place/1`` (``schema.json`` beside this module, checked with the main report's
validator ``postproc.report.schema.validate``; documented in docs/method.md §10).

It holds what went in (CL file and SHA-256, cell, robot, the bounds in force, the subsample), the
settings, every candidate tried with its figures and the stage that tried it, the objective by
stage, every full optimiser run (the chosen placement, the rejected ones, the cell's own when
compared) and the time per stage. Units in the key names (``_mm``, ``_deg``, ``_um``, ``_s``);
κ is N/µm; numbers that do not exist are ``null``.
"""

from __future__ import annotations

import functools
import json
import math
import os
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from postproc.place.evaluate import Evaluation
from postproc.place.search import FullRun, PlacementResult
from postproc.place.space import VARIABLE_KEYS
from postproc.place.written import Written
from postproc.report.report import _created, write_report
from postproc.report.schema import validate

SCHEMA_ID = "postproc.place/1"


def _num(x: Any) -> float | None:
    v = float(x)
    return v if math.isfinite(v) else None


def _deg(x: float) -> float:
    return round(float(np.rad2deg(x)), 9)


def _candidate(e: Evaluation) -> dict[str, Any]:
    v = e.v
    return {
        "stage": e.stage,
        "x_mm": round(float(v[0]) * 1e3, 6),
        "y_mm": round(float(v[1]) * 1e3, 6),
        "z_mm": round(float(e.T[2, 3]) * 1e3, 6),
        "turn_deg": _deg(v[3]),
        "tilt_x_deg": _deg(v[4]),
        "tilt_y_deg": _deg(v[5]),
        "feasible": bool(e.feasible),
        "loss": _num(e.loss),
        "kappa_min": _num(e.kappa_min),
        "kappa_mean": _num(e.kappa_mean),
        "joint_margin_deg": _num(e.margin_deg),
        "joint": e.margin_joint,
        "beyond_reach_mm": _num(e.beyond_mm),
        "keepout_mm": _num(e.keepout_mm),
        "bad_points": int(e.bad_points),
        "collisions": int(e.collisions),
        "why": e.why,
    }


def _placement(w: Written) -> dict[str, Any]:
    return {
        "xyz_mm": list(w.xyz_mm),
        "abc_deg": None if w.abc_deg is None else list(w.abc_deg),
        "quaternion": None if w.quaternion is None else list(w.quaternion),
    }


def _run(r: FullRun) -> dict[str, Any]:
    return {
        "label": r.label,
        "placement": _placement(r.placement),
        "feasible": r.feasible,
        "error": r.error,
        "figures": None if r.figures is None else r.figures.as_dict(),
        "collisions": dict(r.hits),
        "seconds": round(r.seconds, 3),
    }


def _objective(e: Evaluation | None) -> float | None:
    return None if e is None or not e.feasible else _num(-e.loss)


def build_report(
    result: PlacementResult,
    *,
    input_name: str,
    input_sha256: str,
    options: dict[str, Any],
    warnings: list[str],
) -> dict[str, Any]:
    """The report of ``result`` (module docstring)."""
    from postproc import __version__

    s = result.setup
    b = s.bounds
    evals: list[Evaluation] = [result.input] + [
        e for st in result.stages for e in st.evaluations if e is not result.input
    ]
    index_of = {id(e): i for i, e in enumerate(evals)}
    bounds: dict[str, Any] = {}
    for i, key in enumerate(VARIABLE_KEYS):
        scale = 1e3 if key.endswith("_mm") else 180.0 / np.pi
        bounds[key] = [round(float(b.lo[i]) * scale, 9), round(float(b.hi[i]) * scale, 9)]
    bounds["table_height_mm"] = None if b.table_height is None else round(b.table_height * 1e3, 9)
    bounds["keepout_radius_mm"] = round(b.keepout_radius * 1e3, 9)
    bounds["given"] = [f"placement.{k}" for k in b.given]
    bounds["free"] = [VARIABLE_KEYS[i] for i in np.flatnonzero(b.free)]
    stages = []
    for st in result.stages:
        mine = [e for e in st.evaluations if e.stage == st.name]
        best = min(mine, key=lambda e: e.loss) if mine else None
        stages.append(
            {
                "name": st.name,
                "seconds": round(st.seconds, 3),
                "evaluated": len(mine),
                "feasible": sum(e.feasible for e in mine),
                "best_objective": _objective(best),
                "best": None if best is None else index_of[id(best)],
                "notes": {k: v for k, v in st.notes.items()},
            }
        )
    final_best = result.chosen.figures
    stages.append(
        {
            "name": "final",
            "seconds": round(result.seconds.get("final", 0.0), 3),
            "evaluated": len(result.runs),
            "feasible": sum(r.feasible for r in result.runs),
            "best_objective": None
            if final_best is None
            else _num(final_best.kappa_min if s.objective == "maxmin" else final_best.kappa_mean),
            "best": index_of.get(id(result.chosen.candidate)),
            "notes": {},
        }
    )
    runs = list(result.runs)
    if result.compared is not None and not any(r is result.compared for r in runs):
        runs.append(result.compared)
    return {
        "schema": SCHEMA_ID,
        "generator": {"name": "postproc", "version": __version__},
        "created": _created(),
        "input": {"file": input_name, "sha256": input_sha256, "points": len(s.toolpath)},
        "cell": {
            "file": s.cell.source,
            "robot": s.cell.robot.name,
            "base_T_wobj_mm": _pose_mm(s.cell.base_T_wobj),
            "input_in_bounds": s.input_in_bounds,
        },
        "objective": s.objective,
        "index": s.index or s.cell.stiffness_index.index,
        "bounds": bounds,
        "subsample": {
            "points": len(s.sub),
            "gamma_step_deg": round(360.0 / s.problem.grid.size, 9),
            "indices": [int(i) for i in s.sub.index],
            "weights": [float(w) for w in s.sub.weight],
        },
        "settings": {
            **{k: getattr(result.settings, k) for k in result.settings.__dataclass_fields__},
            **options,
        },
        "stages": stages,
        "candidates": [_candidate(e) for e in evals],
        "top": [index_of[id(e)] for e in result.top if id(e) in index_of],
        "full_runs": [_run(r) for r in runs],
        "result": {
            "placement": _placement(result.chosen.placement),
            "candidate": index_of.get(id(result.chosen.candidate)),
            "figures": None if final_best is None else final_best.as_dict(),
            "collisions": dict(result.chosen.hits),
            "compared": None
            if result.compared is None or result.compared.figures is None
            else result.compared.figures.as_dict(),
        },
        "seconds": {k: round(v, 3) for k, v in result.seconds.items()},
        "warnings": list(warnings),
    }


def _pose_mm(T: Any) -> list[list[float]]:
    A = np.array(T, dtype=float)
    A[:3, 3] *= 1e3
    return [[round(float(x), 9) for x in row] for row in A]


@functools.cache
def _schema_text() -> str:
    return resources.files("postproc.place").joinpath("schema.json").read_text(encoding="utf-8")


def load_schema() -> dict[str, Any]:
    schema: dict[str, Any] = json.loads(_schema_text())
    return schema


class PlaceReportError(ValueError):
    """A placement report does not conform to its schema; ``errors`` lists every problem."""

    def __init__(self, errors: list[str]) -> None:
        self.errors = errors
        super().__init__(f"report does not match {SCHEMA_ID}:\n  " + "\n  ".join(errors))


def validate_report(report: Any) -> None:
    """Raise ``PlaceReportError`` unless ``report`` matches ``schema.json`` and its indices point into
    its candidates."""
    errors = validate(report, load_schema())
    if not errors:
        n = len(report["candidates"])
        refs = [("/top", i) for i in report["top"]] + [
            (f"/stages/{k}/best", st["best"])
            for k, st in enumerate(report["stages"])
            if st["best"] is not None
        ]
        if report["result"]["candidate"] is not None:
            refs.append(("/result/candidate", report["result"]["candidate"]))
        errors = [
            f"{where}: {i} is not a candidate index (0..{n - 1})" for where, i in refs if not 0 <= i < n
        ]
    if errors:
        raise PlaceReportError(errors)


def write(report: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """Validate and write ``report`` atomically."""
    validate_report(report)
    return write_report(report, path)
