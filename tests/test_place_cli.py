"""``postproc place``: the placed cell file is the input with [workpiece] replaced (comments, other
keys and layout kept, the figures as one comment block), it loads to the placement the full run
checked, the report matches its schema; refusals and usage errors have their exit status."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from postproc.cli import main
from postproc.place import cellfile
from postproc.place.report import load_schema, validate_report
from postproc.place.written import Written, written
from postproc.report.schema import validate
from postproc.robot.cell import load_cell

ROOT = Path(__file__).resolve().parents[1]
FAST = ["--evaluations", "16"]
SAMPLE = str(ROOT / "samples" / "nx_3plus2.cls")
CELL = ROOT / "samples" / "cells" / "kr500_spindle.toml"


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, Path, Path, str]:
    d = tmp_path_factory.mktemp("place")
    out, rep = d / "placed.toml", d / "place.json"
    code = main(["place", SAMPLE, "--cell", str(CELL), "-o", str(out), "--report", str(rep), "-q", *FAST])
    return code, out, rep, CELL.read_text(encoding="utf-8")


def test_the_placed_cell_is_the_input_with_the_workpiece_replaced(run) -> None:  # type: ignore[no-untyped-def]
    code, out, _, before = run
    assert code == 0
    after = out.read_text(encoding="utf-8")
    old, new = before.splitlines(), after.splitlines()
    ours = [ln for ln in new if ln.startswith(cellfile.COMMENT)]
    rest = [ln for ln in new if not ln.startswith(cellfile.COMMENT)]
    assert len(rest) == len(old)
    changed = [(a, b) for a, b in zip(old, rest, strict=True) if a != b]
    assert [a.split("=")[0].strip() for a, _ in changed] == ["xyz_mm", "abc_deg"]
    assert ours and "full run: κ min" in "\n".join(ours) and "top candidates" in "\n".join(ours)
    a, b = tomllib.loads(before), tomllib.loads(after)
    assert {k: v for k, v in a.items() if k != "workpiece"} == {
        k: v for k, v in b.items() if k != "workpiece"
    }


def test_the_placed_cell_loads_to_the_reported_placement(run) -> None:  # type: ignore[no-untyped-def]
    _, out, rep, _ = run
    report = json.loads(rep.read_text(encoding="utf-8"))
    validate_report(report)
    assert validate(report, load_schema()) == []
    p = report["result"]["placement"]
    expected = Written(tuple(p["xyz_mm"]), tuple(p["abc_deg"])).pose()  # type: ignore[arg-type]
    assert np.allclose(load_cell(out).base_T_wobj, expected, atol=1e-12)
    assert report["full_runs"][-1]["feasible"] and report["result"]["figures"]["kappa_min"] > 0
    # a candidate whose full run fails (no plan, or an unsafe program) is not chosen
    assert all(not r["feasible"] and r["error"] for r in report["full_runs"][:-1])
    names = [s["name"] for s in report["stages"]]
    assert names[:2] == ["global", "local"] and names[-1] == "final"
    assert report["candidates"][0]["stage"] == "cell"


def test_placing_a_placed_cell_again_keeps_one_comment_block(run, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    _, out, _, _ = run
    again = tmp_path / "again.toml"
    assert main(["place", SAMPLE, "--cell", str(out), "-o", str(again), "-q", *FAST]) == 0
    text = again.read_text(encoding="utf-8")
    assert text.count(cellfile.COMMENT + "placed for") == 1


def test_a_refusal_says_which_bound_binds_and_exits_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cell = tmp_path / "far.toml"
    cell.write_text(
        CELL.read_text(encoding="utf-8").replace("x_mm = [1000.0, 2600.0]", "x_mm = [3400.0, 4000.0]")
    )
    code = main(["place", SAMPLE, "--cell", str(cell), "-o", str(tmp_path / "p.toml"), *FAST])
    err = capsys.readouterr().err
    assert code == 1
    assert "no placement within the bounds" in err and "placement.x_mm" in err and "binds" in err
    assert not (tmp_path / "p.toml").exists()


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["place", SAMPLE, "--evaluations", "0"]) == 2
    assert main(["place", "-", "--cell", str(CELL)]) == 2  # stdin needs -o
    assert "postproc place: error" in capsys.readouterr().err


@pytest.mark.parametrize(
    "form",
    [
        "[workpiece]\nxyz_mm = [1, 2, 3]  # keep me\nabc_deg = [0, 0, 0]\n",
        "workpiece = { xyz_mm = [1, 2, 3], abc_deg = [0, 0, 0] }  # inline\n",
        "workpiece.xyz_mm = [1, 2, 3]  # keep me\nworkpiece.abc_deg = [0, 0, 0]\n",
        "[workpiece]\nxyz_mm = [\n  1,  # x\n  2,\n  3,\n]\nquaternion = [1, 0, 0, 0]\n",
    ],
)
def test_every_form_of_the_workpiece_table_is_replaced(form: str, tmp_path: Path) -> None:
    T = np.eye(4)
    T[:3, 3] = [1.2345, -0.5, 0.3]
    T[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    w = written(T, use_quaternion="quaternion" in form)
    text = (
        'robot = "kr500_r2800_2"\n# a comment\n' + form + "[tool]\nxyz_mm = [0, 0, 0]\nabc_deg = [0, 0, 0]\n"
    )
    out, moved = cellfile.placed_text(text, w, ["figures"], tmp_path, tmp_path)
    assert moved == []
    wp = tomllib.loads(out)["workpiece"]
    assert wp["xyz_mm"] == [1234.5, -500.0, 300.0]
    assert ("quaternion" in wp) == ("quaternion" in form) and ("abc_deg" in wp) != ("quaternion" in form)
    assert "# a comment" in out and ("keep me" in out) == ("keep me" in form)
    assert out.count(cellfile.COMMENT + "figures") == 1
    assert np.allclose(w.pose(), T, atol=1e-6)


def test_relative_paths_are_rewritten_for_another_folder(tmp_path: Path) -> None:
    src, dst = tmp_path / "cells", tmp_path / "out" / "deep"
    src.mkdir()
    dst.mkdir(parents=True)
    text = (
        'robot = "robots/my.urdf"\n[workpiece]\nxyz_mm = [1, 2, 3]\nabc_deg = [0, 0, 0]\n'
        '[[obstacles]]\nname = "part"\nmesh = "meshes/part.stl"  # the part\n'
    )
    out, moved = cellfile.placed_text(text, written(np.eye(4)), [], src, dst)
    data = tomllib.loads(out)
    assert data["robot"] == "../../cells/robots/my.urdf"
    assert data["obstacles"][0]["mesh"] == "../../cells/meshes/part.stl"
    assert len(moved) == 2 and "relative path rewritten" in out and "# the part" in out
