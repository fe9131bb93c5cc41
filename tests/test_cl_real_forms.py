"""The forms real CAM systems write (issue 10), each on a small case of our own under tests/cases.

The golden test compares every case's whole ToolPath on both paths; these tests state what the
records mean, with values.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from cl_readers import both, case, refuse_line

from postproc.cl import grammar, lexer, words
from postproc.cl.toolpath import (
    ARC,
    CYCLE,
    NURBS,
    RAPID,
    STOP_BOTTOM,
    STOP_NONE,
    STOP_RETRACT,
    STOP_REVERSAL,
    ToolPath,
)
from postproc.resources import grammar_path

CASES = Path(__file__).parent / "cases"
HEAD = "FEDRAT/MMPM,600\nGOTO/0,0,0\n"


# ------------------------------------------------------------------------------- free format
def test_blanks_slashless_words_empty_values_quotes_and_a_trailing_comma_are_read() -> None:
    tp = case("apt_free_format")
    assert tp.part_name == "CAVITY_WP"
    np.testing.assert_allclose(
        tp.xyz * 1e3, [[0, 0.5, 20], [10, 0.5, 20], [20, 0.5, 10], [30, 0.5, 10], [40, 0.5, 10]]
    )
    assert tp.kind[0] == RAPID
    # FEDRAT without a slash, after MULTAX OFF
    assert tp.feed[-1] * 60e3 == pytest.approx(300.0)
    spindle = [e for e in tp.events if e.kind == "spindle"][0]
    assert spindle.data["rpm"] == 5000.0 and spindle.data["direction"] == "CLW"
    tool = [e for e in tp.events if e.kind == "tool_change"][0]
    assert (tool.data["tool"], tool.data["adjust"]) == (4, 4)
    # a comment after a record is kept, with the record
    assert ("comment", "-> THREAD TOOL", 5) in [(e.kind, e.text, e.line) for e in tp.events]


def test_quoted_part_name_and_empty_values() -> None:
    tp = both("PARTNO/'1001'\nROTABL/0.0,,TABLE,CLW\n" + HEAD)
    assert tp.part_name == "1001"
    rec = grammar.parse_records("ROTABL/0.0,,TABLE,CLW,\n", "x")[0]
    assert rec.params == (0.0, None, "TABLE", "CLW")  # the trailing comma adds nothing


def test_a_bare_cr_inside_an_lf_line_is_a_blank() -> None:
    tp = both(HEAD + "GOTO/1,\r2,3\nGOTO/4,5,6\r\n")
    np.testing.assert_allclose(tp.xyz[-2:] * 1e3, [[1, 2, 3], [4, 5, 6]])
    assert lexer.normalise("A\rB\nC\r\n") == "A B\nC\n"
    assert lexer.normalise("A\rB\r") == "A\nB\n"  # CR line ends only: classic Mac


def test_crlf_and_no_final_newline() -> None:
    tp = both(HEAD.replace("\n", "\r\n") + "GOTO/1,2,3")
    assert tp.line[-1] == 3


# ----------------------------------------------------------------------------- continuations
def test_continuations_inside_numbers_words_comments_and_free_text() -> None:
    tp = case("continuation_split")
    # FROM ...,   1$ / .000000: the axis is (0, 0, 1.000000)
    assert tp.kind_names()[0] == "from"
    np.testing.assert_allclose(tp.axis[0], [0, 0, 1])
    np.testing.assert_allclose(tp.axis[1], [0, 0.6, 0.8])
    assert tp.kind[3] == RAPID  # RAP$ / ID
    texts = {e.line: e.text for e in tp.events}
    assert texts[12] == "(--------------------------------------- SIDE A)"
    assert texts[5].startswith("-> CSYS / 1.0000000000,") and texts[5].endswith("1.0000000000, 0.0000000000")
    cutter = [e for e in tp.events if e.kind == "tool_data"][0]
    assert cutter.data["values"] == [12.0, 1.0, 5.5, 1.0, 0.0, 0.0, 40.0]


def test_an_error_in_a_continuation_line_points_at_that_line() -> None:
    head = refuse_line(HEAD + "GOTO/1,2,$\n  3,BAD\n")
    assert head == "part.cls:4:5: GOTO takes numbers only, found 'BAD'"
    head = refuse_line(HEAD + "GOTO/1,2,$\n  3;4\n")
    assert head.startswith("part.cls:4:4: expected ")


# ----------------------------------------------------------------------------- free text, words
def test_free_text_records_and_nx_tool_path_names_of_any_characters() -> None:
    tp = case("text_records")
    assert [o.name for o in tp.operations] == ["ZLEVEL PROFILE/STEEP.2;Ø10"]
    assert tp.operations[0].tool == "KUGEL_Ø6 R3"
    comments = {(e.data.get("record"), e.text) for e in tp.events if e.kind == "comment"}
    assert ("TPRINT", "T3 BALL D6") in comments and ("REMARK", "THE COMMENT OF CREO") in comments
    assert ("DISPLY", "CHECK THE TOOL LENGTH") in comments and ("OPFEATSTART", "POCKET_1") in comments
    assert [w.split(":")[0] for w in tp.warnings] == ["INSERT"]


def test_machine_words_pass_as_comments_with_one_warning_per_word_and_a_count() -> None:
    tp = case("machine_words")
    passthrough = [e.data["record"] for e in tp.events if e.kind == "passthrough"]
    issue_words = "MACHIN TOOLNO TURRET FIXOFTCO PPWORD PPFUN SYN AICC INTOL OUTTOL AUTOPS CAMERA OP SELCTL"
    for word in (issue_words + " OPSKIP DELAY STOP OPSTOP CLAMP MODE").split():
        assert word in passthrough, word
    warned = [w.split(":")[0] for w in tp.warnings]
    assert len(warned) == len(set(warned))  # one warning per word
    (stop,) = [w for w in tp.warnings if w.startswith("STOP:")]
    assert "2 records kept as comments" in stop and "(lines 19, 23)" in stop
    assert any(w.startswith("GADGET: an unknown record word") for w in tp.warnings)
    assert len(tp) == 2


def test_the_grammar_lists_the_free_text_words_of_the_words_module() -> None:
    lark = grammar_path("clsf.lark").read_text(encoding="utf-8")
    m = re.search(r"TEXTREC\.4: /(\(\?i:[^)]*\))", lark)
    assert m is not None and m.group(1) == words.text_words_regex()


# ----------------------------------------------------------------------------------- circles
def _turned(tp: ToolPath, lo: int, hi: int) -> float:
    """Degrees swept about +z from motion lo to motion hi."""
    ang = np.unwrap(np.arctan2(tp.xyz[lo : hi + 1, 1], tp.xyz[lo : hi + 1, 0]))
    return float(np.degrees(ang[-1] - ang[0]))


def test_circle_forms_six_values_directions_and_nx_helix() -> None:
    tp = case("circle_forms")
    assert tp.kind[0] != ARC and np.all(tp.kind[1:] == ARC)
    # each arc: the motions at its CIRCLE's line, then the one at its end point GOTO's line
    arcs = [np.append(idx, idx[-1] + 1) for idx in (np.flatnonzero(tp.line == c) for c in (5, 8, 11, 14, 17))]
    sweeps = [_turned(tp, int(a[0]) - 1, int(a[-1])) for a in arcs]
    # 6 values CCW 90°, CLW -90°, COUNTERCLOCKWISE about -z: -90°, TIMES 2.25: 810°, full circle 360°
    np.testing.assert_allclose(sweeps, [90, -90, -90, 810, 360], atol=1e-6)
    helix = arcs[3]
    z = tp.xyz[helix, 2] * 1e3
    assert z[0] > z[-1] == pytest.approx(-6.0) and np.all(np.diff(z) < 0)  # height linear in the angle
    r = np.hypot(tp.xyz[helix, 0], tp.xyz[helix, 1]) * 1e3
    np.testing.assert_allclose(r, 10.0, atol=1e-9)


def test_helix_turns_must_be_bounded() -> None:
    head = refuse_line(HEAD.replace("0,0,0", "10,0,5") + "CIRCLE/0,0,0,0,0,1,10,TIMES,1E9\nGOTO/10,0,0\n")
    assert "CIRCLE TIMES 1e+09: the number of turns must be in (0, 1000]" in head
    head = refuse_line(
        HEAD.replace("0,0,0", "10,0,5") + "CIRCLE/0,0,0,0,0,1,10,0.000001,TIMES,900\nGOTO/10,0,0\n"
    )
    assert "arc would need" in head


def test_a_circle_word_that_is_not_a_direction_is_refused() -> None:
    assert "CIRCLE word 'LEFT' not understood" in refuse_line(
        HEAD + "CIRCLE/0,0,0,0,0,1,1,LEFT\nGOTO/1,0,0\n"
    )


# ------------------------------------------------------------------------------------- NURBS
def test_nx_nurbs_is_a_clamped_cubic_from_the_current_point() -> None:
    from scipy.interpolate import BSpline

    tp = case("nurbs_nx")
    nurbs = tp.kind == NURBS
    ctrl = np.array([[0, 0, 0], [5, 8, 0], [15, 10, 1], [25, 4, 2], [32, -2, 2], [40, 0, 2]], float)
    knots = [0, 0, 0, 0, 0.35, 0.7, 1, 1, 1, 1]
    dense = BSpline(knots, ctrl, 3)(np.linspace(0, 1, 200_001))
    pts = tp.xyz[nurbs] * 1e3
    assert np.linalg.norm(pts[-1] - ctrl[-1]) < 1e-9  # ends at the last control point
    d = np.min(np.linalg.norm(pts[:, None, :] - dense[None], axis=2), axis=1)
    assert d.max() < 1e-3  # every point on the curve (µm)
    assert not np.allclose(pts[0], 0.0)  # the start (the current point) is not repeated


def test_explicit_nurbs_form_still_reads() -> None:
    tp = both(HEAD + "NURBS/4\nKNOT/0,0,0,0,1,1,1,1\nCNTRL/0,0,0\nCNTRL/1,2,0\nCNTRL/3,2,0\nCNTRL/4,0,0\n")
    assert np.linalg.norm(tp.xyz[-1] * 1e3 - [4, 0, 0]) < 1e-9


def test_nurbs_size_is_bounded() -> None:
    from postproc.cl import curves

    text = HEAD + "NURBS/\nKNOT/" + ",".join(["1"] * (curves.MAX_CONTROL + 1)) + "\n"
    assert "has more than 10000 knot values" in refuse_line(text)


# ------------------------------------------------------------------------------------ cycles
def _holes(tp: ToolPath) -> list[np.ndarray]:
    """Motion indices of each hole: the RAPID to the rapid-to point, then its CYCLE motions."""
    holes = []
    for k in range(len(tp) - 1):
        if tp.kind[k] == RAPID and tp.kind[k + 1] == CYCLE:
            end = k + 1
            while end < len(tp) and tp.kind[end] == CYCLE:
                end += 1
            holes.append(np.arange(k, end))
    return holes


def test_nx_cycles_signed_fedto_zero_fedto_retract_dwell_and_pecks() -> None:
    tp = case("cycles_nx")
    spot, dwell, deep, brkchp = (tp.xyz[h, 2] * 1e3 for h in _holes(tp))
    np.testing.assert_allclose(spot[:3], [-1, -4, -1])  # FEDTO 0: the GOTO point (z -4) is the bottom
    np.testing.assert_allclose(dwell[:3], [2, -8, 10])  # RTRCTO 10 above the point
    h = _holes(tp)[1]
    assert tp.dwell[h[1]] == 0.5 and tp.stop[h[1]] == STOP_BOTTOM
    np.testing.assert_allclose(deep[:8], [3, -5, 3, -5, -10, 3, -10, -12])
    assert tp.stop[_holes(tp)[2][1:8]].tolist() == [STOP_REVERSAL, STOP_REVERSAL, STOP_NONE] * 2 + [
        STOP_BOTTOM
    ]
    assert any("chip breaking" in w for w in tp.warnings)
    np.testing.assert_allclose(brkchp[-2:], [-6, 3])


def test_creo_cycles_depth_clear_rapto_return_peck_table_and_countersink() -> None:
    tp = case("cycles_creo")
    drill, deep, csink, ream = _holes(tp)
    np.testing.assert_allclose(tp.xyz[drill, 2] * 1e3, [1, -6, 1])  # CLEAR 2 - RAPTO 1
    z = tp.xyz[deep, 2] * 1e3
    np.testing.assert_allclose(z[[1, 4, 7, 10]], [-2, -3.5, -4.5, -5])  # steps 2, 1.5, 1, 1
    np.testing.assert_allclose(tp.feed[deep][[1, 4, 7, 10]] * 60e3, [80, 80, 60, 60])
    assert z[-1] == pytest.approx(20.0)  # RETURN 0: back to the initial level (z 20 at CYCLE)
    assert tp.xyz[csink, 2][-1] * 1e3 == pytest.approx(2.0)  # CLEAR
    np.testing.assert_allclose(tp.xyz[csink, 2] * 1e3, [2, -4, 2])  # D 8 at 90°: 4 deep
    np.testing.assert_allclose(tp.xyz[ream, 2] * 1e3, [2, -4, 2])  # positional: depth, clearance


def test_solidworks_camworks_and_catia_cycle_forms() -> None:
    tp = case("cycles_other")
    deep2, g98, again, catia = _holes(tp)
    z = tp.xyz[deep2, 2] * 1e3
    np.testing.assert_allclose(z[[1, 4, 7]], [-4, -6.5, -9])  # 1STPECK 4, SUBPECK 2.5
    assert z[-1] == pytest.approx(5.0)  # RTRCTO 5 from CYCLE/INIT
    assert tp.dwell[deep2[7]] == 0.25
    assert tp.xyz[again, 2][-1] * 1e3 == pytest.approx(25.0)  # CYCLE/ON repeats G98: back to 25
    np.testing.assert_allclose(tp.xyz[catia, 2] * 1e3, [3, -7, 3])


@pytest.mark.parametrize(
    ("record", "message"),
    [
        ("CYCLE/TAP,10,1.5", "CYCLE/TAP is refused: tapping needs the spindle turning in step with the feed"),
        ("CYCLE/BORE,ORIENT,DEPTH,5", "CYCLE/BORE,ORIENT is refused: boring with an oriented spindle stop"),
        ("CYCLE/BORE,NODRAG,RAPTO,2,FEDTO,-5", "CYCLE/BORE,NODRAG is refused"),
        ("CYCLE/DRILL,RAPTO,3,FEDTO,10,MMPM,100", "must lie below the rapid-to point"),
        ("CYCLE/DRILL,DEPTH,5,TLANGL,200,MMPM,100", None),
        ("CYCLE/CSINK,DIAMETER,8,TLANGL,200,MMPM,100", "point angle must be in (0, 180)°"),
        ("CYCLE/DEEP,DEPTH,1E6,STEP,1,MMPM,100", "more than 10000 pecks"),
        ("CYCLE/DRILL,DEPTH,5,DWELL,1E6,MMPM,100", "dwell 1e+06 s must be in [0, 3600]"),
    ],
)
def test_cycles_a_robot_cannot_do_or_that_are_absurd_are_refused_with_the_reason(
    record: str, message: str | None
) -> None:
    if message is None:  # TLANGL without DIAMETER does nothing (the depth is given)
        both(HEAD + record + "\nGOTO/1,0,0\n")
        return
    assert message in refuse_line(HEAD + record + "\nGOTO/1,0,0\n")


# ------------------------------------------------------------------------------- subroutines
def test_subroutines_with_trans_and_loops_are_expanded() -> None:
    tp = case("subroutines")
    # the subroutine twice: the second time in a frame shifted by TRANS 20 mm
    assert tp.line.tolist() == [3, 5, 6, 8, 5, 6, 8, 14, 16, 17, 16, 17, 16, 17, 19]
    shifts = [op.wobj_T_mcs[:3, 3] * 1e3 for op in tp.operations]
    np.testing.assert_allclose(shifts, [[0, 0, 0], [20, 0, 0], [0, 0, 0]])
    assert [int(o) for o in tp.op] == [0] * 4 + [1] * 3 + [2] * 8
    assert any("LOOP/START,3 repeats lines 16-17 3 times exactly as written" in w for w in tp.warnings)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "LOOP/START,1E9\nGOTO/1,0,0\nLOOP/END\n",
            "LOOP/START needs a whole number of repetitions in 1..10000",
        ),
        ("LOOP/START,3\nGOTO/1,0,0\n", "LOOP/START has no LOOP/END"),
        ("LOOP/END\n", "LOOP/END without LOOP/START"),
        ("CALSUB/7\n", "CALSUB/7 calls a subroutine not defined before it"),
        ("DEFSUB/1\nGOTO/1,0,0\n", "DEFSUB has no ENDSUB"),
        ("ROTATE/AAXIS,INCR,90.0\n", "ROTATE turns the part on the machine's rotary table"),
        ("ROTABL/45,AAXIS\n", "ROTABL turns the machine's rotary table"),
        ("ORIGIN/10,0,0\n", "ORIGIN moves the program origin"),
    ],
)
def test_flow_and_indexing_records_that_cannot_be_expanded_are_refused(text: str, message: str) -> None:
    assert message in refuse_line(HEAD + text)


def test_loop_replay_is_bounded_before_it_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    from postproc.cl import flow

    monkeypatch.setattr(flow, "MAX_REPLAY", 100)
    text = HEAD + "LOOP/START,60\n" + "GOTO/1,0,0\nGOTO/2,0,0\n" + "LOOP/END\n"
    assert "LOOP repetitions would replay more than 100 records" in refuse_line(text)


# -------------------------------------------------------------------------------- turning
@pytest.mark.parametrize("record", ["TOOLNO/1,TURN", "TLDATA/TURN,0.8,55,80", "MODE/TURN"])
def test_turning_files_are_refused_in_one_line(record: str) -> None:
    assert "turning operations are not robot milling" in refuse_line(record + "\n" + HEAD)


# ----------------------------------------------------------------------------- SPINDL words
def test_a_spindl_word_that_is_no_speed_warns_and_leaves_the_speed_unknown() -> None:
    tp = both("SPINDL/900CCLW\n" + HEAD)
    assert "SPINDL word '900CCLW' is not a speed, a direction or a mode" in tp.warnings[0]
    err = refuse_line("SPINDL/900CCLW\nFEDRAT/MMPR,0.1\nGOTO/1,0,0\n")
    assert "needs a spindle speed" in err


def test_cycle_markers_are_only_on_cycle_motions() -> None:
    tp = case("cycles")
    assert np.all(tp.stop[tp.kind != CYCLE] == STOP_NONE)
    assert math.isclose(float(tp.dwell.sum()), 0.0)
    assert tp.stop[tp.kind == CYCLE].tolist().count(STOP_BOTTOM) == 4  # one bottom per hole


@pytest.mark.parametrize("name", ["cycles", "cycles_nx", "cycles_creo", "cycles_other"])
def test_every_hole_ends_with_its_retract_marked_as_an_exact_stop(name: str) -> None:
    """The tool leaves the hole along its axis and stops there before it moves sideways: a blend
    would start the sideways move inside the hole when the retract height is below the blend."""
    tp = case(name)
    holes = _holes(tp)
    assert [int(tp.stop[h[-1]]) for h in holes] == [STOP_RETRACT] * len(holes)
    assert tp.stop.tolist().count(STOP_RETRACT) == len(holes)
    for h in holes:  # the retract runs up the tool axis
        up = tp.xyz[h[-1]] - tp.xyz[h[-2]]
        assert np.dot(up, tp.axis[h[-1]]) == pytest.approx(np.linalg.norm(up))


def test_check_corpus_prints_one_row_per_file(capsys: pytest.CaptureFixture[str]) -> None:
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "scripts" / "check_corpus.py"
    spec = importlib.util.spec_from_file_location("check_corpus", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main([str(CASES)])
    out = capsys.readouterr().out.splitlines()
    rows = [ln for ln in out if ln.startswith("| ") and not ln.startswith("| file")]
    assert len(rows) == len(list(CASES.glob("*.cls")))  # every CL file; goldens and options are passed over
    assert all(r.endswith("| read |") for r in rows)
    (creo,) = [r for r in rows if r.startswith("| cycles_creo.cls |")]
    assert "Creo / Pro/E (Pro/CLfile 8.0)" in creo and creo.endswith("| read |")
    (words_row,) = [r for r in rows if r.startswith("| machine_words.cls |")]
    assert "STOP×2" in words_row
