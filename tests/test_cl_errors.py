"""Bad CL input is refused with the file, the line (and column) and what was wrong."""

from __future__ import annotations

import pytest
from cl_readers import refuse_error

from postproc.cl.reader import read_toolpath
from postproc.cli import main
from postproc.errors import ClsfError, ClsfSyntaxError, PostprocError

HEAD = "FEDRAT/MMPM,600\nGOTO/0,0,0\n"


def refuse(text: str, exc: type[PostprocError] = ClsfError) -> PostprocError:
    """Both paths refuse ``text`` with the same message, a ``ClsfError`` unless told otherwise."""
    return refuse_error(text, exc)


def head(err: PostprocError) -> str:
    """The first line of the message (the source line and a caret follow it)."""
    return str(err).splitlines()[0]


def test_syntax_error_names_file_line_column_expected_found_with_caret() -> None:
    err = refuse(HEAD + "GOTO/1,2;3\n", ClsfSyntaxError)
    assert isinstance(err, ClsfSyntaxError)
    lines = str(err).splitlines()
    assert lines[0] == "part.cls:3:9: expected ',', a '$$' comment or end of line, found ';'"
    assert lines[1] == "    GOTO/1,2;3"
    assert lines[2] == "            ^"
    assert (err.file, err.line, err.column) == ("part.cls", 3, 9)


@pytest.mark.parametrize(
    ("text", "line", "col", "message"),
    [
        ("GOTO/1,2 3\n", 1, 10, "expected ',', a '$$' comment or end of line, found '3'"),
        (
            "GOTO/1,2,'3\n",
            1,
            10,
            "expected ',', a '$$' comment, a number, a quoted string, a word or end of line, found \"'\"",
        ),
        (
            "/1,2\n",
            1,
            1,
            "expected a '$$' comment, a free-text record (PPRINT, PARTNO, ...), a number, a record word "
            "or end of line",
        ),
        ("GOTO/1,$x\n", 1, 8, "expected a line break after the continuation '$', found '$x'"),
        ("FEDRAT/MMPM,100\nGOTO/1,2;3\n", 2, 9, "expected ',', a '$$' comment or end of line, found ';'"),
    ],
)
def test_syntax_errors(text: str, line: int, col: int, message: str) -> None:
    err = refuse(text, ClsfSyntaxError)
    assert isinstance(err, ClsfSyntaxError)
    assert (err.line, err.column) == (line, col)
    assert err.message.startswith(message)


def test_binary_file_is_a_syntax_error_not_a_crash() -> None:
    err = refuse("GOTO/1,2,3\x00\x01\n", ClsfSyntaxError)
    assert "NUL" in str(err) and "part.cls:1:11" in str(err)


@pytest.mark.parametrize("values", ["1,2,3,4", "1,2,3,4,5", "1,2", "1,2,3,4,5,6,7", ""])
def test_goto_with_4_or_5_values_is_refused_with_the_line(values: str) -> None:
    err = refuse(HEAD + f"GOTO/{values}\n")
    n = len(values.split(",")) if values else 0
    assert str(err).splitlines() == [
        f"part.cls:3:1: GOTO needs 3 values (x,y,z) or 6 (x,y,z,i,j,k), found {n}",
        f"    GOTO/{values}",
        "    ^",
    ]
    assert (err.line, err.column) == (3, 1)  # type: ignore[attr-defined]


@pytest.mark.parametrize("axis", ["0,0,0", "1e999,0,1", "1e999,-1e999,0"])
def test_zero_or_not_finite_tool_axis_is_refused(axis: str) -> None:
    # a CL file cannot spell NaN; an overflowing number (inf, inf - inf = NaN) is the way in
    err = refuse(HEAD + f"GOTO/1,2,3,{axis}\n")
    assert head(err).startswith("part.cls:3:1: tool axis") and "zero or not a number" in str(err)


def test_nan_word_in_a_goto_is_refused() -> None:
    err = refuse(HEAD + "GOTO/1,2,3,nan,0,1\n")
    assert str(err).splitlines() == [
        "part.cls:3:12: GOTO takes numbers only, found 'nan'",  # the column of the word itself
        "    GOTO/1,2,3,nan,0,1",
        "               ^",
    ]


def test_infinite_coordinate_is_refused() -> None:
    err = refuse(HEAD + "GOTO/1e999,2,3\n")
    assert head(err) == "part.cls:3:1: GOTO has a coordinate that is not a finite number"


def test_tool_axis_longer_than_one_by_more_than_1e_3_is_refused() -> None:
    err = refuse(HEAD + "GOTO/1,2,3,0,0,1.0011\n")
    assert head(err).startswith("part.cls:3:1: tool axis (0, 0, 1.0011) has length 1.0011, not 1")
    ok = read_toolpath(HEAD + "GOTO/1,2,3,0,0,1.0009\n")  # within 1e-3: accepted and normalised
    assert ok.axis[-1].tolist() == [0.0, 0.0, 1.0]


@pytest.mark.parametrize("feed", ["FEDRAT/MMPM,-100", "FEDRAT/-5,MMPM", "FEDRAT/0", "FEDRAT/IPM,0"])
def test_negative_or_zero_feed_is_refused(feed: str) -> None:
    err = refuse(feed + "\nGOTO/1,2,3\n")
    assert head(err).startswith("part.cls:1:1: feed") and "must be a positive number" in str(err)


def test_cutting_motion_without_any_feed_is_refused() -> None:
    err = refuse("RAPID\nGOTO/0,0,50\nGOTO/0,0,0\n")
    assert head(err) == "part.cls:3:1: cutting motion before any FEDRAT: no feed programmed"


def test_arc_end_point_off_its_circle_is_refused() -> None:
    err = refuse(HEAD.replace("0,0,0", "10,0,0") + "CIRCLE/0,0,0,0,0,1,10,0.01\nGOTO/0,10.05,0\n")
    assert head(err).startswith("part.cls:4:1: arc end point is 0.0500 mm off its circle")
    assert "CIRCLE at line 3" in str(err)


def test_arc_start_point_off_its_circle_is_refused() -> None:
    err = refuse(HEAD.replace("0,0,0", "10.2,0,0") + "CIRCLE/0,0,0,0,0,1,10,0.01\nGOTO/0,10,0\n")
    assert "arc start point is 0.2000 mm off its circle" in str(err)


def test_arc_within_tolerance_is_accepted() -> None:
    tp = read_toolpath(HEAD.replace("0,0,0", "10,0,0") + "CIRCLE/0,0,0,0,0,1,10,0.01\nGOTO/0,10.008,0\n")
    assert tp.xyz[-1, 1] == pytest.approx(0.010008)


def test_circle_without_its_end_goto_is_refused() -> None:
    err = refuse(HEAD + "CIRCLE/0,0,0,0,0,1,10,0.01\n")
    assert head(err) == "part.cls:3:1: CIRCLE has no end point GOTO"


def test_circle_without_a_start_point_is_refused() -> None:
    err = refuse("FEDRAT/MMPM,100\nCIRCLE/0,0,0,0,0,1,10,0.01\nGOTO/10,0,0\n")
    assert head(err).startswith("part.cls:2:1: CIRCLE with no start point")


def test_movarc_angle_that_does_not_reach_the_end_point_is_refused() -> None:
    err = refuse(HEAD.replace("0,0,0", "10,0,0") + "MOVARC/0,0,0,0,0,1,10,ANGLE,45\nGOTO/0,10,0\n")
    assert "arc sweep 45.0000° does not reach its end point" in str(err)


def test_unterminated_continuation_is_refused() -> None:
    for text in (HEAD + "GOTO/1,2,3 $\n", HEAD + "GOTO/1,2,$", HEAD + "GOTO/1,2,3 $"):
        err = refuse(text, PostprocError)
        assert "unterminated continuation" in str(err)
        assert "part.cls:3" in str(err)


def test_other_cycles_are_refused_with_the_line() -> None:
    err = refuse(HEAD + "CYCLE/TAP,10,MMPM,100,3\n")
    assert head(err) == (
        "part.cls:3:7: CYCLE/TAP is refused: tapping needs the spindle turning in step with the feed and "
        "reversing at the bottom, which a robot cannot do as plain motions"
    )
    err = refuse(HEAD + "CYCLE/BORE,BACK,RAPTO,3,FEDTO,-10\n")
    assert head(err).startswith("part.cls:3:12: CYCLE/BORE,BACK is refused: back boring needs an oriented")
    err = refuse(HEAD + "CYCLE/PROBE,10\n")
    assert head(err).startswith("part.cls:3:7: CYCLE/PROBE is not a drilling cycle postproc knows (")


@pytest.mark.parametrize(
    ("record", "message"),
    [
        ("CYCLE/DRILL,MMPM,100", "needs a depth > 0"),
        ("CYCLE/DEEP,FEDTO,-10,MMPM,100", "needs a peck STEP > 0"),
        ("CYCLE/DRILL,FEDTO,-10,MMPM,-5", "must be positive"),
        ("CYCLE/DRILL,RAPTO,3,FEDTO,10,MMPM,100", "must lie below the rapid-to point"),
        ("CYCLE/DRILL,DEEP,FEDTO,-1E6,STEP,0.01,MMPM,100", "more than 10000 pecks"),
        ("CYCLE/DRILL,BOGUS,1", "not understood"),
    ],
)
def test_bad_cycle_parameters_are_refused(record: str, message: str) -> None:
    err = refuse(HEAD + record + "\n")
    assert str(err).startswith("part.cls:3:") and message in str(err)


def test_msys_with_axes_that_are_not_orthonormal_is_refused() -> None:
    err = refuse("MSYS/0,0,0,1,0,0,0.1,1,0\n")
    assert head(err).startswith("part.cls:1:1: MSYS")
    err = refuse("MSYS/0,0,0,1,0,0,0,1\n")
    assert "MSYS needs 9 values" in str(err)


def test_csys_that_is_not_a_rotation_is_refused() -> None:
    err = refuse("CSYS/1,0,0,0,0,1,0,0,0,0,-1,0\n")  # a reflection
    assert "CSYS rotation part is not a rotation" in str(err)


def test_records_that_transform_motions_are_refused() -> None:
    err = refuse(HEAD + "TRACUT/1,0,0,10,0,1,0,0,0,0,1,0\n")
    assert head(err).startswith("part.cls:3:1: TRACUT transforms the motions that follow")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("KNOT/0,0,1,1\n", "KNOT outside a NURBS"),
        ("CNTRL/0,0,0\n", "CNTRL outside a NURBS"),
        (HEAD + "NURBS/\nKNOT/0,0,1,1\nCNTRL/0,0,0\nCNTRL/1,0,0\nCNTRL/2,0,0\n", "degree 0"),
        (HEAD + "NURBS/\nKNOT/0,0,1,1\n", "NURBS without CNTRL points"),
        (HEAD + "NURBS/\nKNOT/1,0,0,1\nCNTRL/0,0,0\nCNTRL/1,0,0\n", "non-decreasing"),
        (HEAD + "NURBS/\nKNOT/0,0,1,1\nCNTRL/0,0,0,-1\nCNTRL/1,0,0\n", "positive weights"),
        (HEAD + "NURBS/5\nKNOT/0,0,1,1\nCNTRL/0,0,0\nCNTRL/1,0,0\n", "states order 5"),
    ],
)
def test_bad_nurbs_is_refused(text: str, message: str) -> None:
    err = refuse(text)
    assert message in str(err)


def test_gohome_without_a_point_or_from_is_refused() -> None:
    err = refuse(HEAD + "GOHOME\n")
    assert head(err) == "part.cls:3:1: GOHOME without a point and without an earlier FROM"


def test_rapid_before_an_arc_is_refused() -> None:
    err = refuse(HEAD + "RAPID\nCIRCLE/0,0,0,0,0,1,1\nGOTO/1,0,0\n")
    assert "RAPID (line 3) cannot apply to an arc" in str(err)


def test_tool_axis_with_multax_off_is_refused() -> None:
    err = refuse("MULTAX/OFF\n" + HEAD + "GOTO/1,2,3,0,0,1\n")
    assert head(err) == "part.cls:4:1: GOTO with a tool axis while MULTAX/OFF"


@pytest.mark.parametrize(
    ("text", "column", "message"),
    [
        ("LOADTL/1.5\n", 1, "tool number '1.5' is not a whole number"),
        ("LOAD/1\n", 1, "LOAD needs TOOL"),
        ("UNITS/FURLONGS\n", 7, "unit 'FURLONGS' not understood"),
        ("FEDRAT/MMPM\n", 1, "FEDRAT needs one number"),
        ("FEDRAT/FPM,10\n", 8, "FEDRAT unit 'FPM' not understood"),
        ("FEDRAT/MMPR,0.1\n", 1, "needs a spindle speed"),
        ("TLDATA/MILL,10,5\n", 1, "TLDATA/MILL needs 5 to 10 values, found 2"),
        ("GOTO/1,A,3\n", 8, "GOTO takes numbers only, found 'A'"),
        ("RAPID/1,2\n", 1, "RAPID takes no values"),
        ("  FINI/1\n", 3, "FINI takes no values"),  # the record's column when no word is to blame
    ],
)
def test_impossible_records_are_refused_with_line_and_column(text: str, column: int, message: str) -> None:
    err = refuse(text)
    assert head(err).startswith(f"part.cls:1:{column}: ") and message in head(err)
    lines = str(err).splitlines()
    assert lines[1] == "    " + text.rstrip("\n")
    assert lines[2] == "    " + " " * (column - 1) + "^"


@pytest.mark.parametrize(
    ("record", "first", "caret"),
    [
        ("GOTO/1;2,3", "3:7: expected ',', a '$$' comment or end of line, found ';'", "      ^"),  # syntax
        ("FEDRAT/FPM,10", "3:8: FEDRAT unit 'FPM' not understood", "       ^"),  # meaning
    ],
)
def test_cli_prints_the_error_with_line_column_and_caret_without_a_traceback_and_exits_1(
    tmp_path: object, capsys: pytest.CaptureFixture[str], record: str, first: str, caret: str
) -> None:
    from pathlib import Path

    assert isinstance(tmp_path, Path)
    f = tmp_path / "bad.cls"
    f.write_text(HEAD + record + "\n")
    code = main([str(f), "--summary"])
    captured = capsys.readouterr()
    assert code == 1
    assert f"{f}:{first}" in captured.err
    assert f"    {record}\n    {caret}\n" in captured.err and "Traceback" not in captured.err
    assert captured.out == ""


def test_total_curve_expansion_is_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    from postproc.cl import curves

    monkeypatch.setattr(curves, "MAX_EXPANDED", 50)
    arcs = "".join("CIRCLE/0,0,0,0,0,1,10,0.001\nGOTO/10,0,0\n" for _ in range(3))
    err = refuse("FEDRAT/MMPM,600\nGOTO/10,0,0\n" + arcs)
    assert "expand to more than 50 points" in str(err)
