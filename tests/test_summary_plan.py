"""``postproc FILE --summary --plan [--json]``: the tool path's summary and the plan's figures (κ,
cycle time, transitions and reconfigurations, the motion check), through the real chain, with
nothing written; the figures agree with the report of a program run and with the program itself."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from postproc.cli import main

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "tests" / "cases"


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_summary_plan_json_agrees_with_the_report_and_the_program(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    case = CASES / "emit_two_ops.cls"
    monkeypatch.chdir(tmp_path)
    code, out, _ = _run([str(case), "--summary", "--plan", "--json", "-q"], capsys)
    assert code == 0
    assert list(tmp_path.iterdir()) == []  # a summary writes nothing
    d = json.loads(out)
    assert d["motions"] > 0 and d["file"].endswith("emit_two_ops.cls")  # the tool path's summary stays
    p = d["plan"]

    code, _, _ = _run([str(case), "--target", "krl", "-o", "out/", "--report", "r.json", "-q"], capsys)
    assert code == 0
    report = json.loads((tmp_path / "r.json").read_text())
    mo = report["summary"]["motion"]
    assert p["cycle_time_s"]["total"] == mo["cycle_time_s"]
    assert p["cycle_time_s"]["baselines"] == mo["baseline_cycle_time_s"]
    assert p["reconfigurations"] == mo["reconfigurations"]
    assert p["motion_check"]["max_deviation_mm"] == mo["max_deviation_mm"]
    assert p["motion_check"]["min_clearance_mm"] == mo["min_clearance_mm"]
    assert p["transitions"] == len(report["transitions"])
    reasons = [t["reason"] for t in report["transitions"]]
    assert p["transitions_by_reason"] == {r: reasons.count(r) for r in dict.fromkeys(reasons)}
    # two operations with a tool change between them, and one reconfiguration
    assert p["transitions_by_reason"] == {"start": 1, "reconfigure": 1, "tool_change": 1, "end": 1}
    assert p["kappa"]["kappa_min"] == pytest.approx(report["summary"]["plan"]["kappa_min"], abs=1e-4)

    # the added moves are the program's motions that carry no CL index (one comment each)
    (src,) = (tmp_path / "out").glob("*.src")
    notes = [ln.split(";", 1)[1].strip() for ln in src.read_text().splitlines()
             if re.match(r"\s*(PTP|LIN)\b", ln)]
    added = [n for n in notes if not n.startswith("n=")]
    assert p["added_moves"] == len(added) > 0
    assert p["reconfigurations"] == sum(1 for n in added if n.startswith("reorient (reconfigure)")) >= 1
    ct = p["cycle_time_s"]
    assert ct["total"] == pytest.approx(ct["cutting"] + ct["rapid"] + ct["added"] + ct["dwell"], abs=0.03)


def test_summary_plan_counts_the_dwell_written_to_the_program(capsys: pytest.CaptureFixture[str]) -> None:
    case = CASES / "cycles_nx.cls"
    code, out, _ = _run([str(case), "--summary", "--plan", "--json", "-q"], capsys)
    assert code == 0
    ct = json.loads(out)["plan"]["cycle_time_s"]
    golden = (CASES / "cycles_nx.krl" / "cycles_nx.src").read_text()
    waits = [float(w) for w in re.findall(r"^\s*WAIT SEC ([0-9.]+)", golden, flags=re.M)]
    assert waits and ct["dwell"] == pytest.approx(sum(waits))


def test_summary_plan_text_names_the_figures(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run([str(CASES / "emit_raster.cls"), "--summary", "--plan", "-q"], capsys)
    assert code == 0
    assert out.startswith("file:")  # the tool path's summary first
    plan = out[out.index("\nplan:"):]
    assert re.search(r"^cycle time: \d+\.\d s \(cutting \d+\.\d s", plan, flags=re.M)
    assert re.search(r"^transitions: \d+ \(start 1, .*end 1\), \d+ added moves, 0 reconfiguration", plan,
                     flags=re.M)
    assert re.search(r"^motion check: \d+ moves, largest deviation from the CL path \d+\.\d{3} mm", plan,
                     flags=re.M)
    assert re.search(r"smallest clearance of a joint move \d+\.\d mm at .*, 0 violation", plan)


def test_plan_without_summary_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run([str(CASES / "emit_raster.cls"), "--plan"], capsys)
    assert code == 2 and "--plan needs --summary" in err
