"""Options are validated per target: each target declares the options it takes (``Target.options``),
``emit`` refuses any other with a message that says whose option it is, and the command refuses it
as a usage error (exit 2) before any work, also when the target was chosen for the cell's robot."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from emit_plans import make_plan
from test_cli_main import Chain, run

from postproc import cli
from postproc.emit.targets import Option, check_options, emit, get_target, render
from postproc.errors import TargetError

CL_TEXT = "TOOL PATH/OP1,TOOL,EM12\nGOTO/1,2,3\nEND-OF-PATH\n"


def test_each_builtin_target_declares_its_options() -> None:
    assert [o.name for o in get_target("krl").options] == ["krl_motion", "spline_segments"]
    assert [o.name for o in get_target("rapid").options] == ["confl"]
    assert get_target("joints").options == ()


@pytest.mark.parametrize(
    ("target", "vendor", "options", "message"),
    [
        ("rapid", "abb", {"krl_motion": "spline"},
         r"target rapid has no option 'krl_motion' \(krl_motion is an option of target krl\); "
         r"its options: confl"),
        ("krl", "kuka", {"confl": "off"},
         r"target krl has no option 'confl' \(confl is an option of target rapid\)"),
        ("krl", "kuka", {"max_line": 80}, r"target krl has no option 'max_line'; its options: krl_motion, "),
        ("joints", "kuka", {"spline_segments": 4}, r"its options: none"),
        ("krl", "kuka", {"krl_motion": "circ"},
         r"option krl_motion of target krl must be one of lin, spline, got 'circ'"),
        ("krl", "kuka", {"spline_segments": 0},
         r"option spline_segments of target krl must be in \[1, 1000\], got 0"),
        ("krl", "kuka", {"spline_segments": "many"}, r"must be an integer, got 'many'"),
        ("rapid", "abb", {"confl": True}, r"option confl of target rapid must be one of on, off, got True"),
    ],
)
def test_an_option_the_target_does_not_take_is_refused_naming_its_owner(
    target: str, vendor: str, options: dict[str, object], message: str
) -> None:
    with pytest.raises(TargetError, match=message):
        emit(make_plan(30, vendor=vendor), target, **options)


def test_options_from_text_are_converted_and_unset_ones_dropped() -> None:
    krl = get_target("krl")
    assert check_options(krl, {"spline_segments": "40", "krl_motion": None}) == {"spline_segments": 40}
    assert Option("n", "a count", low=1, high=3).value("2", "t") == 2


def test_rapid_confl_option_overrides_the_cell_and_says_so() -> None:
    plan = make_plan(40, vendor="abb")
    off = render(plan, "rapid", confl="off")
    text = off.files["SYNTH_PART_1.mod"].decode("latin-1")
    assert "\r\n    ConfL\\Off;\r\n" in text and "ConfL Off (option):" in text
    assert [w for w in off.warnings if w.startswith('RAPID: ConfL\\Off (option confl = "off")')]
    cell_off = dataclasses.replace(plan, cell=dataclasses.replace(plan.cell, confl_on=False))
    assert "\r\n    ConfL\\Off;\r\n" in emit(cell_off, "rapid")["SYNTH_PART_1.mod"].decode("latin-1")
    on = emit(cell_off, "rapid", confl="on")["SYNTH_PART_1.mod"].decode("latin-1")
    assert "\r\n    ConfL\\On;\r\n" in on  # the option wins over the cell


# -- the command ----------------------------------------------------------------------------------


def test_help_lists_each_targets_options(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    text = capsys.readouterr().out
    assert "--target-option KEY=VALUE" in text
    assert "             krl_motion=lin|spline: " in text and "             confl=on|off: " in text
    assert "             spline_segments=1..1000: " in text


def test_krl_motion_for_rapid_is_a_usage_error_before_any_work(
    tmp_path: Path, capsysbinary: pytest.CaptureFixture[bytes]
) -> None:
    # the CL file does not even exist: the options are checked before the input is read
    code, out, err = run([str(tmp_path / "nope.cls"), "--target", "rapid", "--krl-motion", "spline"],
                         capsysbinary)
    assert code == 2 and out == b""
    assert err.splitlines()[-1] == "postproc: error: --krl-motion is an option of target krl, not of rapid"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--target-option", "confl=off"],
         "target krl has no option 'confl' (confl is an option of target rapid); its options: krl_motion, "
         "spline_segments"),
        (["--target-option", "spline_segments=1001"],
         "option spline_segments of target krl must be in [1, 1000]"),
        (["--target-option", "spline_segments"], "--target-option 'spline_segments': expected KEY=VALUE"),
        (["--krl-motion", "lin", "--target-option", "krl_motion=spline"],
         "--krl-motion lin and --target-option krl_motion=spline disagree"),
    ],
)
def test_bad_target_options_are_usage_errors(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsysbinary: pytest.CaptureFixture[bytes],
    argv: list[str], message: str,
) -> None:
    chain = Chain()
    monkeypatch.setattr(cli, "stages", chain.stages)
    cl_file = tmp_path / "part.cls"
    cl_file.write_text(CL_TEXT)
    code, out, err = run([str(cl_file), "--target", "krl", "-o", f"{tmp_path}/out/", *argv], capsysbinary)
    assert code == 2 and out == b"" and message in err.splitlines()[-1]
    assert "optimise" not in chain.calls and not (tmp_path / "out").exists()


def test_an_option_of_the_other_vendor_is_refused_when_the_cell_chose_the_target(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsysbinary: pytest.CaptureFixture[bytes]
) -> None:
    chain = Chain(vendor="abb")
    monkeypatch.setattr(cli, "stages", chain.stages)
    cl_file = tmp_path / "part.cls"
    cl_file.write_text(CL_TEXT)
    cell = tmp_path / "abb.toml"
    cell.write_text("")
    code, _, err = run([str(cl_file), "--cell", str(cell), "--krl-motion", "spline", "-o", f"{tmp_path}/o/"],
                       capsysbinary)
    assert code == 2
    assert err.splitlines()[-1] == ("postproc: error: --krl-motion is an option of target krl, not of rapid "
                                    "(the target chosen for the cell's ABB robot; give --target)")
    assert "optimise" not in chain.calls


def test_target_options_reach_the_program_and_the_report(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsysbinary: pytest.CaptureFixture[bytes]
) -> None:
    import json

    chain = Chain(vendor="abb")
    monkeypatch.setattr(cli, "stages", chain.stages)
    cl_file = tmp_path / "part.cls"
    cl_file.write_text(CL_TEXT)
    out = tmp_path / "out"
    code, _, err = run([str(cl_file), "--target", "rapid", "--target-option", "confl=off", "-o", f"{out}/",
                        "--report", str(tmp_path / "r.json"), "-q"], capsysbinary)
    assert code == 0, err
    (mod,) = out.iterdir()
    assert b"\r\n    ConfL\\Off;\r\n" in mod.read_bytes()
    assert json.loads((tmp_path / "r.json").read_text())["options"]["target_options"] == {"confl": "off"}
