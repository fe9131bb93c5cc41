"""A path without a feasible plan writes no program, but the γ map and the report show where and why
(docs/method.md §5: "the γ map shows where")."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from postproc import cli
from postproc.cl.reader import read_toolpath
from postproc.errors import UnreachableError
from postproc.optimise.plan import Reason
from postproc.optimise.search import optimise
from postproc.report.schema import validate_report
from postproc.robot.cell import default_cell_path, load_cell

# Points 4 and 5 (lines 8, 9) lie 2.5 m beyond the part: out of the KR 500's reach for every γ.
FAR = """TOOL PATH/FAR,TOOL,BALL10
LOAD/TOOL,1
FEDRAT/MMPM,1000
RAPID
GOTO/50,50,80,0,0,1
GOTO/50,50,20
GOTO/100,50,20
GOTO/2500,50,20
GOTO/2600,50,20
GOTO/150,50,20
GOTO/200,50,20
END-OF-PATH
"""


def test_unreachable_error_carries_the_gamma_map_of_the_failed_path() -> None:
    tp = read_toolpath(FAR, name="far.cls")
    with pytest.raises(UnreachableError) as info:
        optimise(tp, load_cell(default_cell_path("kuka")))
    err = info.value
    assert [p.line for p in err.points[:2]] == [8, 9]
    plan = err.plan
    assert plan is not None and len(plan) == len(tp) == 7
    assert np.all(np.isnan(plan.gamma)) and np.all(np.isnan(plan.q))
    assert plan.gamma_map.reason.shape == (7, plan.gamma_grid.size)
    assert np.all(plan.gamma_map.reason[3:5] == Reason.UNREACHABLE)
    assert np.all(plan.gamma_map.reason[:3] == Reason.FEASIBLE)  # the first three points are fine everywhere
    assert np.all(np.isfinite(plan.gamma_map.kappa[:3])) and np.all(np.isnan(plan.gamma_map.kappa[3:5]))
    # after the gap nothing is reachable along the segment: feasible poses become "joint step"
    assert not np.any(plan.gamma_map.reason[5:] == Reason.FEASIBLE)
    assert np.any(plan.gamma_map.reason[5:] == Reason.JOINT_STEP)


def test_cli_writes_map_and_report_but_no_program_for_an_infeasible_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cl = tmp_path / "far.cls"
    cl.write_text(FAR)
    out = tmp_path / "out"
    code = cli.main(
        [
            str(cl),
            "--target",
            "krl",
            "-o",
            f"{out}/",
            "--plot",
            str(tmp_path / "map.png"),
            "--report",
            str(tmp_path / "report.json"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 1
    assert "4 points infeasible; first: point 4 (line 8): out of reach for every γ" in err
    assert not out.exists(), "no program for an infeasible path"
    # the failure report and map, named so; nothing under the names a good run writes
    assert not (tmp_path / "report.json").exists() and not (tmp_path / "map.png").exists()
    report = json.loads((tmp_path / "report.failed.json").read_text())
    validate_report(report)
    assert report["infeasible"]["count"] == 4
    assert [p["line"] for p in report["infeasible"]["points"][:2]] == [8, 9]
    assert report["infeasible"]["points"][0]["reason"] == "unreachable"
    png = (tmp_path / "map.failed.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert "wrote the failure map" in err and "map.failed.png" in err
    assert "wrote the failure report" in err and "report.failed.json" in err
