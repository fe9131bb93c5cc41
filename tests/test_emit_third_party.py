"""A third vendor is a few lines of hooks on the skeleton: a toy, VAL3-like language written as a
third party would write it, in its own distribution that registers it under ``postproc.targets``.

Its hooks add what is vendor-specific (an orientation as X-Y'-Z'' angles, one option); everything
else comes from the skeleton: the walk of the plan (events, operations, speeds, the plan's added
moves, the CL motions, dwells), header lines, the split into a main program and parts by
``--max-lines`` with the line check, option validation, the command line. The programs are read
back here by a reader of their own and compared with the plan.
"""

from __future__ import annotations

import functools
import importlib
import re
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from emit_plans import make_plan
from scipy.spatial.transform import Rotation
from test_cli_main import Chain, run

from postproc import cli
from postproc.cl.reader import read_toolpath
from postproc.emit.targets import available, describe, emit, render
from postproc.errors import TargetError
from postproc.optimise.plan import Plan
from postproc.optimise.search import optimise
from postproc.robot.cell import default_cell_path, load_cell

CASES = Path(__file__).parent / "cases"

#: The whole third-party module: records, hooks, one option.
TOY_MODULE = '''
from dataclasses import dataclass
from pathlib import Path

from scipy.spatial.transform import Rotation

from postproc.emit.records import AddedMove, Motion, extend
from postproc.emit.skeleton import ProgramTarget
from postproc.emit.targets import Option


@dataclass(frozen=True)
class ToyMotion(Motion):
    rx: float
    ry: float
    rz: float


@dataclass(frozen=True, eq=False)
class ToyAddedMove(AddedMove):
    rx: float
    ry: float
    rz: float


@dataclass(frozen=True)
class ToyData:
    blend: bool


class ToyTarget(ProgramTarget):
    name = "toyval3"
    description = "a VAL3-like toy language (test plugin)"
    suffixes = (".toy",)
    max_lines = 400
    title = "toy VAL3"
    options = (Option("blend", "blend the path moves (mCut) or stop at each (mStop)", choices=("on", "off")),)

    def template_dirs(self):
        return (Path(__file__).parent / "toy_templates",)

    def setup(self, plan, ctx, name):
        return ToyData(blend=ctx.options.get("blend", "on") == "on")

    def motions(self, plan, base, data):
        angles = Rotation.from_matrix(plan.mcs_R_tcp).as_euler("XYZ").tolist()
        return [extend(ToyMotion, m, rx=a[0], ry=a[1], rz=a[2]) for m, a in zip(base, angles)]

    def added_moves(self, plan, base, data):
        return [extend(ToyAddedMove, mv, **dict(zip(("rx", "ry", "rz"),
                       Rotation.from_matrix(mv.R).as_euler("XYZ").tolist()))) for mv in base]
'''

TOY_TEMPLATE = (
    "{% macro pose(m) %}{x {{ m.x|mm }}, y {{ m.y|mm }}, z {{ m.z|mm }}, "
    "rx {{ m.rx|deg }}, ry {{ m.ry|deg }}, rz {{ m.rz|deg }}}{% endmacro %}\n"
    "{% macro joints(q) %}{j1 {{ q[0]|deg }}, j2 {{ q[1]|deg }}, j3 {{ q[2]|deg }}, "
    "j4 {{ q[3]|deg }}, j5 {{ q[4]|deg }}, j6 {{ q[5]|deg }}}{% endmacro %}\n"
) + """\
program {{ name }}
{% for line in header %}
// {{ line }}
{% endfor %}
{% if part %}
// {{ part }}
{% endif %}
begin
{% for c in calls %}
  call {{ c.proc }}()
{% endfor %}
{% for s in steps %}
{% if s.type == "event" %}
  // {{ s.event.kind }} {{ s.event.summary }}
{% elif s.type == "operation" %}
  // operation {{ s.op.number }} {{ s.op.name }}
{% elif s.type == "speed" %}
  mDesc.tvel = {{ s.speed.value|mm }}
{% elif s.type == "dwell" %}
  waitEndMove()
  delay({{ s.seconds|fixed(3) }})
{% elif s.type == "added" %}
{% if s.mv.joint %}
  movej({{ joints(s.mv.q) }}, mStop) // {{ s.mv.note }}
{% else %}
  movel({{ pose(s.mv) }}, mStop) // {{ s.mv.note }}
{% endif %}
{% elif s.m.start %}
  movej({{ joints(s.m.q) }}, mStop) // {{ s.m.note }}
{% else %}
  movel({{ pose(s.m) }}, {{ "mCut" if blend and not s.m.exact else "mStop" }}) // {{ s.m.note }}
{% endif %}
{% endfor %}
end
"""


def install_toy(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The third party's distribution: its module, its template and its entry point."""
    (root / "toy_val3.py").write_text(TOY_MODULE)
    (root / "toy_templates").mkdir()
    (root / "toy_templates" / "program.j2").write_text(TOY_TEMPLATE)
    info = root / "toy_val3-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-val3\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[postproc.targets]\ntoyval3 = toy_val3:ToyTarget\n")
    monkeypatch.syspath_prepend(str(root))
    importlib.invalidate_caches()


@pytest.fixture
def toy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    site = tmp_path / "site"
    site.mkdir()
    install_toy(site, monkeypatch)
    yield
    sys.modules.pop("toy_val3", None)


@functools.cache
def chain_plan(case: str) -> Plan:
    """``case`` through the real chain on the shipped KUKA cell (the toy takes any robot)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return optimise(read_toolpath(CASES / f"{case}.cls"), load_cell(default_cell_path("kuka")))


NUM = r"-?\d+\.\d+"
MOVEL = re.compile(rf"  movel\(\{{x ({NUM}), y ({NUM}), z ({NUM}), rx ({NUM}), ry ({NUM}), rz ({NUM})\}}, "
                   r"(mCut|mStop)\) // (.*)$")
MOVEJ = re.compile(rf"  movej\(\{{j1 ({NUM}), j2 ({NUM}), j3 ({NUM}), j4 ({NUM}), j5 ({NUM}), j6 ({NUM})\}}, "
                   r"mStop\) // (.*)$")
NOTE = re.compile(r"n=(\d+) line=\d+ ")


def read_toy(files: dict[str, bytes], main: str) -> list[dict[str, object]]:
    """The moves of a toy program in execution order, following the calls into the parts."""
    moves: list[dict[str, object]] = []

    def run_file(name: str) -> None:
        lines = files[f"{name}.toy"].decode("ascii").split("\n")
        assert lines[0] == f"program {name}" and lines[-2:] == ["end", ""]
        for line in lines[lines.index("begin") + 1:-2]:
            if m := re.fullmatch(r"  call (\w+)\(\)", line):
                run_file(m.group(1))
            elif m := MOVEL.fullmatch(line):
                note = m.group(8)
                moves.append({"joint": False, "values": [float(v) for v in m.groups()[:6]],
                              "stop": m.group(7) == "mStop", "note": note, "dwell": 0.0})
            elif m := MOVEJ.fullmatch(line):
                moves.append({"joint": True, "values": [float(v) for v in m.groups()[:6]],
                              "note": m.group(7), "dwell": 0.0})
            elif m := re.fullmatch(rf"  delay\(({NUM})\)", line):
                moves[-1]["dwell"] = float(m.group(1))
            else:
                assert re.fullmatch(r"  (//.*|mDesc\.tvel = [\d.]+|waitEndMove\(\))", line), line

    run_file(main)
    return moves


def check_against_plan(plan: Plan, moves: list[dict[str, object]]) -> None:
    """Every CL motion once and in order at its point and orientation, the plan's added moves in
    between, and the dwells where the tool path has them."""
    tp = plan.toolpath
    numbers = [(m, NOTE.match(str(m["note"]))) for m in moves]
    cl = [m for m, note in numbers if note is not None]
    assert [int(note.group(1)) for _, note in numbers if note is not None] == list(range(1, len(tp) + 1))
    assert len(moves) - len(cl) == sum(len(t.moves) for t in plan.transitions)
    for j, m in enumerate(cl):
        values = np.array(m["values"])  # type: ignore[arg-type]
        if m["joint"]:
            assert np.allclose(values, np.degrees(plan.q[j]), atol=0.5e-4 + 1e-9)
            continue
        assert np.max(np.abs(values[:3] - tp.xyz[j] * 1000.0)) <= 0.0005 + 1e-9
        R = Rotation.from_euler("XYZ", np.radians(values[3:])).as_matrix()
        assert np.degrees(np.arccos(np.clip(R[:, 2] @ -tp.axis[j], -1, 1))) < 1e-3
        assert m["dwell"] == pytest.approx(float(tp.dwell[j]))


def test_the_third_party_target_is_registered_and_described(toy: None) -> None:
    assert "toyval3" in available()
    listing = describe(["toyval3"])
    assert listing.splitlines()[0] == "  toyval3  a VAL3-like toy language (test plugin) [any robot]"
    assert "blend=on|off: blend the path moves" in listing


@pytest.mark.parametrize("case", ["emit_two_ops", "cycles_nx"])
def test_it_writes_the_plan_with_its_added_moves_and_dwells(toy: None, case: str) -> None:
    plan = chain_plan(case)
    files = emit(plan, "toyval3", program=case)
    assert list(files) == [f"{case}.toy"]
    text = files[f"{case}.toy"].decode("ascii")
    assert text.startswith(f"program {case}\n// postproc ") and " - toy VAL3\n" in text
    moves = read_toy(files, case)
    check_against_plan(plan, moves)
    stops = [m for m in moves if not m["joint"] and m["stop"]]
    assert len(stops) >= 1 + sum(1 for t in plan.transitions if t.before < len(plan.toolpath))


def test_it_splits_by_max_lines_into_a_main_program_that_calls_the_parts(toy: None) -> None:
    plan = make_plan(300, seed=5)
    rendered = render(plan, "toyval3", program="big", max_lines=60)
    files = rendered.files
    assert len(files) > 6 and list(files)[0] == "big.toy"
    assert all(data.count(b"\n") <= 60 for data in files.values()), "--max-lines"
    assert rendered.warnings == ()
    main = files["big.toy"].decode("ascii")
    calls = re.findall(r"  call (\w+)\(\)", main)
    assert [f"{c}.toy" for c in calls] == list(files)[1:]
    assert re.findall(r"// part (\d+) of (\d+)", b"".join(files.values()).decode()) == [
        (str(i + 1), str(len(calls))) for i in range(len(calls))]
    check_against_plan(plan, read_toy(files, "big"))


def test_its_option_is_checked_and_reaches_the_program(toy: None) -> None:
    plan = make_plan(40, seed=2)
    blended = read_toy(emit(plan, "toyval3", program="p"), "p")
    stopped = read_toy(emit(plan, "toyval3", program="p", blend="off"), "p")
    assert any(not m["stop"] for m in blended if not m["joint"])
    assert all(m["stop"] for m in stopped if not m["joint"])
    with pytest.raises(TargetError, match="option blend of target toyval3 must be one of on, off"):
        emit(plan, "toyval3", blend="maybe")
    with pytest.raises(TargetError, match="target toyval3 has no option 'krl_motion'"):
        emit(plan, "toyval3", krl_motion="spline")


def test_the_command_writes_it(
    toy: None, monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsysbinary: pytest.CaptureFixture[bytes]
) -> None:
    chain = Chain()
    monkeypatch.setattr(cli, "stages", chain.stages)
    cl_file = tmp_path / "part.cls"
    cl_file.write_text("TOOL PATH/OP1,TOOL,EM12\nGOTO/1,2,3\nEND-OF-PATH\n")
    out = tmp_path / "out"
    code, _, err = run([str(cl_file), "--target", "toyval3", "--target-option", "blend=off", "-o", f"{out}/",
                        "-q"], capsysbinary)
    assert code == 0, err
    (written,) = out.iterdir()
    moves = read_toy({written.name: written.read_bytes()}, written.stem)
    check_against_plan(chain.plan, moves)
    code, _, err = run([str(cl_file), "--target", "toyval3", "--krl-motion", "spline"], capsysbinary)
    assert code == 2 and "--krl-motion is an option of target krl, not of toyval3" in err
