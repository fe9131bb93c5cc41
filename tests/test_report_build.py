"""The JSON report: it validates against the shipped schema, its numbers are the plan's, it is
written atomically as strict JSON."""

from __future__ import annotations

import copy
import dataclasses
import json
import os
from pathlib import Path

import numpy as np
import pytest
from map_plans import UNREACHABLE_SPAN, make_plan

from postproc.cl.toolpath import Event
from postproc.errors import TargetError
from postproc.optimise.maps import full_map
from postproc.report import atomic
from postproc.report.report import SCHEMA_ID, build_report, count_warnings, dumps, jsonable, write_report
from postproc.report.schema import ReportError, validate_report
from postproc.robot import kinematics

SHA = "ab" * 32


def _report(plan=None, **kw):
    plan = make_plan() if plan is None else plan
    return build_report(plan, input_name="crafted.cls", input_sha256=SHA,
                        options=kw.get("options", {"target": "krl", "gamma_step_deg": 1.0}),
                        stage_seconds=kw.get("stage_seconds", {"parse": 0.25, "optimise": 1.5}))


def _strict_load(text: str):
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


def _nan_to_none(a):
    a = np.asarray(a, dtype=float)
    out = a.astype(object)
    out[~np.isfinite(a)] = None
    return out.tolist()


@pytest.fixture(scope="module")
def plan():
    return make_plan()


@pytest.fixture(scope="module")
def written(plan, tmp_path_factory):
    path = tmp_path_factory.mktemp("report") / "report.json"
    write_report(_report(plan), path)
    return _strict_load(path.read_text(encoding="utf-8"))


def test_written_report_validates_against_the_shipped_schema(written):
    assert written["schema"] == SCHEMA_ID
    validate_report(written)


def test_per_point_numbers_equal_the_plans(plan, written):
    pts = written["points"]
    assert pts["gamma_deg"] == _nan_to_none(np.rad2deg(plan.gamma))
    assert pts["kappa"] == _nan_to_none(plan.kappa)
    assert pts["q_deg"] == _nan_to_none(np.rad2deg(plan.q))
    assert pts["deflection_um"] == _nan_to_none(plan.deflection * 1e6)
    assert pts["branch"] == plan.branch.tolist()
    assert pts["segment"] == plan.segment.tolist()
    assert pts["line"] == plan.toolpath.line.tolist()
    assert pts["kind"][:2] == ["rapid", "feed"]
    for name, base in plan.baselines.items():
        assert written["baselines"][name]["kappa"] == _nan_to_none(base.kappa)
        assert written["baselines"][name]["gamma_deg"] == _nan_to_none(np.rad2deg(base.gamma))


def test_summary_equals_independent_arithmetic_on_the_plan(plan, written):
    s = written["summary"]["plan"]
    assert written["summary"]["scope"] == "cutting"
    cut = np.array([k not in ("rapid", "from", "gohome") for k in plan.toolpath.kind_names()])
    assert cut.sum() == len(plan) - 3  # the crafted path has three rapids
    kappa = np.where(cut, plan.kappa, np.nan)  # rapids do not count
    ok = np.isfinite(kappa)
    assert s["points"] == int(cut.sum()) and s["feasible"] == int(ok.sum())
    assert s["kappa_min"] == float(np.nanmin(kappa))
    assert s["kappa_min_index"] == int(np.nanargmin(kappa))
    assert s["kappa_min_line"] == int(plan.toolpath.line[np.nanargmin(kappa)])
    assert s["kappa_mean"] == pytest.approx(float(np.nanmean(kappa)), rel=1e-12)
    assert s["kappa_max"] == float(np.nanmax(kappa))
    defl = np.where(cut, plan.deflection, np.nan)
    assert s["deflection_max_um"] == pytest.approx(float(np.nanmax(defl)) * 1e6, rel=1e-12)
    assert s["deflection_max_index"] == int(np.nanargmax(defl))
    for name, base in plan.baselines.items():
        b = written["summary"]["baselines"][name]
        assert b["kappa_min"] == float(np.nanmin(np.where(cut, base.kappa, np.nan)))
        assert b["points"] == s["points"]
        gain = written["summary"]["gain"][name]
        assert gain["kappa_min_ratio"] == pytest.approx(s["kappa_min"] / b["kappa_min"], rel=1e-12)
        assert gain["deflection_max_ratio"] == pytest.approx(
            s["deflection_max_um"] / b["deflection_max_um"], rel=1e-12)


def test_a_rapid_with_the_worst_kappa_does_not_set_the_summary(plan):
    kappa = plan.kappa.copy()
    kappa[plan.segment_starts()[1]] = 0.001  # a rapid (air move): no cutting force there
    s = _report(dataclasses.replace(plan, kappa=kappa))["summary"]["plan"]
    assert s["kappa_min"] == float(np.nanmin(np.delete(plan.kappa, plan.segment_starts())))
    kappa[5] = 0.002  # a cutting point does
    s = _report(dataclasses.replace(plan, kappa=kappa))["summary"]["plan"]
    assert (s["kappa_min"], s["kappa_min_index"]) == (0.002, 5)


def test_a_path_of_rapids_only_is_summarised_over_all_points(plan):
    from postproc.cl.toolpath import RAPID

    tp = dataclasses.replace(plan.toolpath, kind=np.full(len(plan), RAPID, dtype=np.int8))
    r = _report(dataclasses.replace(plan, toolpath=tp))
    assert r["summary"]["scope"] == "all" and r["summary"]["plan"]["points"] == len(plan)
    validate_report(json.loads(json.dumps(r)))


def test_baseline_deflection_is_the_worst_tcp_compliance_times_the_nominal_force(plan, written):
    # Independent route: λ_max(J_v K⁻¹ J_vᵀ) = σ_max(J_v K^-½)², one pose at a time.
    cell = plan.cell
    base = plan.baselines["constant"]
    worst = 0.0
    for q in base.q[np.all(np.isfinite(base.q), axis=1)][::7]:
        jv = kinematics.jacobian(cell.robot, q[None, :], cell.flange_T_tcp)[0, :3, :]
        sigma = np.linalg.svd(jv / np.sqrt(cell.stiffness), compute_uv=False)[0]
        worst = max(worst, cell.stiffness_index.nominal_force * sigma**2 * 1e6)
    reported = written["summary"]["baselines"]["constant"]["deflection_max_um"]
    assert 100.0 < worst <= reported * (1 + 1e-9)  # a plausible size for a large robot, in µm
    assert reported == pytest.approx(worst, rel=0.02)  # every 7th pose sampled: close to the max


def test_cell_transforms_are_reported_in_millimetres(plan, written):
    cell = written["cell"]
    np.testing.assert_allclose(np.array(cell["base_T_wobj_mm"])[:3, 3], plan.cell.base_T_wobj[:3, 3] * 1000)
    np.testing.assert_allclose(np.array(cell["flange_T_tcp_mm"])[:3, :3], plan.cell.flange_T_tcp[:3, :3])
    np.testing.assert_allclose(np.array(cell["flange_T_tcp_mm"])[:3, 3], [250.0, 0.0, 120.0])
    assert len(cell["base_T_mcs_mm"]) == 2
    assert written["robot"]["stiffness"] == {
        "values_Nm_per_rad": plan.cell.stiffness.tolist(), "source": "test data",
        "origin": "robot data", "estimate": False,
    }
    assert written["robot"]["q_max_deg"][4] == 120.0
    assert written["constraints"]["theta5_min_deg"] == 10.0
    assert written["gamma_grid"] == {"step_deg": 1.0, "count": 360, "first_deg": -180.0, "last_deg": 179.0}
    assert written["input"]["sha256"] == SHA and written["input"]["points"] == len(plan)


def test_stiffness_override_from_the_cell_is_not_called_measured(plan):
    cell = dataclasses.replace(plan.cell, stiffness=plan.cell.stiffness * 2, stiffness_source="cell file x")
    report = _report(dataclasses.replace(plan, cell=cell))
    assert report["robot"]["stiffness"]["origin"] == "cell file"
    assert report["robot"]["stiffness"]["estimate"] is None


def test_segment_table_names_how_each_segment_starts(plan, written):
    segs = written["segments"]
    n = len(plan)
    assert [(s["first"], s["last"]) for s in segs] == [(0, n // 3 - 1), (n // 3, 2 * n // 3 - 1),
                                                       (2 * n // 3, n - 1)]
    assert [s["start"] for s in segs] == ["path start", "rapid", "operation"]
    assert [s["operation_name"] for s in segs] == ["ROUGH", "ROUGH", "FINISH"]
    assert [s["branch"] for s in segs] == [0, 0, 3]
    assert segs[1]["first_line"] == int(plan.toolpath.line[n // 3])
    assert segs[0]["kappa_min"] == float(np.nanmin(plan.kappa[: n // 3]))


def test_a_tool_change_start_is_named(plan):
    n = len(plan)
    k = n // 2
    kind = plan.toolpath.kind.copy()
    tp = dataclasses.replace(plan.toolpath, kind=kind,
                             events=(Event(kind="tool_change", text="LOAD/TOOL,2", line=5, before=k,
                                           data={"tool": 2, "adjust": None}),))
    segment = plan.segment.copy()
    segment[k:2 * n // 3] = 7
    report = _report(dataclasses.replace(plan, toolpath=tp, segment=segment))
    assert [s["start"] for s in report["segments"]] == ["path start", "rapid", "tool change", "operation"]


def test_points_infeasible_for_every_gamma_are_listed_with_reason_and_line(plan, written):
    inf = written["infeasible"]
    a, b = UNREACHABLE_SPAN
    assert inf["count"] == b - a
    assert [p["index"] for p in inf["points"]] == list(range(a, b))
    assert inf["points"][0] == {"index": a, "line": int(plan.toolpath.line[a]), "reason": "unreachable",
                                "message": "unreachable for every γ", "cells": {"unreachable": 360}}
    counts = np.bincount(plan.gamma_map.reason.ravel(), minlength=7)
    assert inf["map_cells"]["joint limit"] == int(counts[2]) > 0
    assert sum(inf["map_cells"].values()) == plan.gamma_map.reason.size


def test_mixed_reasons_for_every_gamma_are_counted(plan):
    reason = plan.gamma_map.reason.copy()
    reason[5, :100] = 2
    reason[5, 100:] = 6
    p = dataclasses.replace(plan, gamma_map=full_map(plan.gamma_map.kappa, reason))
    pts = {q["index"]: q for q in _report(p)["infeasible"]["points"]}
    assert pts[5]["cells"] == {"joint step": 260, "joint limit": 100}
    assert pts[5]["reason"] == "joint step"
    assert pts[5]["message"] == "infeasible for every γ: joint step at 260 of 360, joint limit at 100 of 360"


def test_warnings_are_reported_once_each_with_a_count(plan):
    p = dataclasses.replace(plan, warnings=("A5 close", "tool axis collinear", "A5 close", "A5 close"))
    w = _report(p)["warnings"]
    assert w == [
        {"stage": "parse", "message": "crafted warning", "count": 1},
        {"stage": "optimise", "message": "A5 close", "count": 3},
        {"stage": "optimise", "message": "tool axis collinear", "count": 1},
    ]
    assert count_warnings(["b", "a", "b"]) == [("b", 2), ("a", 1)]
    est = "cell: stiffness is an estimate"
    r = build_report(p, input_name="c.cls", input_sha256=SHA, options={}, stage_seconds={},
                     warnings=[est, "A5 close", est])
    assert r["warnings"][-1] == {"stage": "run", "message": est, "count": 2}
    assert len(r["warnings"]) == 4  # "A5 close" is the optimiser's, reported once under its stage
    validate_report(r)


def test_options_and_stage_times_are_echoed_as_json(plan):
    opts = {"output": Path("out/x.src"), "step": np.float64(0.5), "axes": (1, 2), "flag": np.bool_(True),
            "nan": float("nan")}
    r = _report(plan, options=opts, stage_seconds={"parse": 0.1, "emit": np.float64(0.02)})
    assert r["options"] == {"output": "out/x.src", "step": 0.5, "axes": [1, 2], "flag": True, "nan": None}
    assert r["stage_seconds"] == {"parse": 0.1, "emit": 0.02}
    assert r["optimiser_seconds"] == {"evaluate": 0.5, "dp": 0.1}
    assert jsonable({1: {3, 2}}) == {"1": [2, 3]}


def test_report_text_is_strict_json_with_nulls_for_nan(plan, tmp_path):
    path = tmp_path / "r.json"
    write_report(_report(plan), path)
    text = path.read_text(encoding="utf-8")
    assert "NaN" not in text and "Infinity" not in text
    data = _strict_load(text)
    a = UNREACHABLE_SPAN[0]
    assert data["points"]["kappa"][a] is None and data["points"]["q_deg"][a] == [None] * 6
    assert text.count("\n") < 300 + len(plan)  # arrays of numbers and short records: one line each
    with pytest.raises(ValueError):
        dumps({"x": float("nan")})


def test_write_report_is_atomic(plan, tmp_path, monkeypatch):
    path = tmp_path / "report.json"
    path.write_text("previous\n")

    def boom(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic.os, "replace", boom)
    with pytest.raises(TargetError, match="No space left"):
        write_report(_report(plan), path)
    assert path.read_text() == "previous\n"
    assert sorted(os.listdir(tmp_path)) == ["report.json"]  # no temporary file left behind
    monkeypatch.undo()
    write_report(_report(plan), path)
    assert _strict_load(path.read_text())["schema"] == SCHEMA_ID
    assert sorted(os.listdir(tmp_path)) == ["report.json"]


def test_write_report_into_a_missing_directory_is_a_target_error(plan, tmp_path):
    with pytest.raises(TargetError, match="does not exist"):
        write_report(_report(plan), tmp_path / "nope" / "r.json")


def test_a_report_whose_arrays_disagree_is_rejected(written):
    broken = copy.deepcopy(written)
    broken["points"]["kappa"] = broken["points"]["kappa"][:-1]
    with pytest.raises(ReportError, match="/points/kappa: 399 values for 400 points"):
        validate_report(broken)


def test_created_time_follows_source_date_epoch(plan, monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    assert _report(plan)["created"] == "2023-11-14T22:13:20Z"
    monkeypatch.delenv("SOURCE_DATE_EPOCH")
    assert _report(plan)["created"].endswith("Z")
