"""Forms found on further real files (issue 10, second pass), each on a case of our own.

NX users save the Information window's tool path listing as their CL file; NX writes no UNITS
record, so an inch part's CLSF says its units only through its feeds; NX helices count their
partial turn in ``TIMES,n``; NX writes each GOTO's contact point as a trailing ``$$`` comment.
The golden test compares the whole ToolPath of each case on both paths; these tests state what
the records mean, with values.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from cl_readers import both, case, refuse

from postproc.cl import fastpath, lexer
from postproc.cl.toolpath import ARC, ToolPath

CASES = Path(__file__).parent / "cases"
INCH = 25.4


# ------------------------------------------------------------------- NX Information-window listing
def test_an_nx_listing_header_and_trailer_are_comments_not_records() -> None:
    tp = case("nx_info_listing")
    # one operation: the trailer "Tool Path Listing has 16 lines." opens none
    assert [op.name for op in tp.operations] == ["FACE_MILLING"]
    assert [op.tool for op in tp.operations] == ["EM_12"]
    np.testing.assert_allclose(tp.xyz[:, 0] * 1e3, [5, 5, 45, 45, 5, 5])
    comments = [e.text for e in tp.events if e.kind == "comment"]
    assert any("Information listing created by" in c for c in comments)
    assert any("Current work part" in c for c in comments)
    assert any("Tool Path Listing has 16 lines." in c for c in comments)
    (note,) = tp.warnings
    assert note.startswith("line 2: NX Information-window listing: its header (lines 2-5)")
    assert "the trailer at line 23" in note and "kept as comments" in note
    assert not any(e.kind == "passthrough" and "Information" in e.text for e in tp.events)


def test_an_nx_listing_that_lost_lines_says_so() -> None:
    text = (CASES / "nx_info_listing.cls").read_text()
    cut = text.replace("GOTO/45.0000,2.0000,0.0000\n", "")
    warnings = both(cut).warnings
    assert any("says it has 16 lines, but 15 lines stand before this one" in w for w in warnings)
    # a listing without the header: N counts from the first line
    body = "TOOL PATH/P1,TOOL,T\nRAPID\nGOTO/1,2,3\nEND-OF-PATH\nTool Path Listing has 4 lines."
    tp = both(body)
    assert len(tp.operations) == 1 and tp.warnings == (
        "line 5: NX Information-window listing: the trailer at line 5 kept as comments, not CL records",
    )


def test_listing_words_inside_a_record_or_a_longer_block_are_not_a_listing() -> None:
    # a PPRINT that mentions the trailer's words is a PPRINT
    tp = both("PPRINT Tool Path Listing has 3 lines.\nRAPID\nGOTO/1,2,3\n")
    assert [e.text for e in tp.events if e.kind == "comment"] == ["Tool Path Listing has 3 lines."]
    assert tp.warnings == ()


# --------------------------------------------------------------------------------- inch CLSF
def test_a_file_without_units_whose_feeds_are_in_inches_is_read_in_inches() -> None:
    tp = case("nx_inch_feeds")
    assert tp.units == "inch"
    assert tp.xyz[0] * 1e3 == pytest.approx([0.5 * INCH, 0.5 * INCH, 1.0 * INCH])
    np.testing.assert_allclose(tp.operations[0].wobj_T_mcs[:3, 3] * 1e3, [1 * INCH, 2 * INCH, 0])
    tool = [e for e in tp.events if e.kind == "tool_data"][0]
    assert tool.data["values"][0] == pytest.approx(0.25 * INCH)  # the diameter, in mm
    assert np.nanmax(tp.feed) * 60e3 == pytest.approx(20 * INCH)  # 20 IPM in mm/min
    # the arc's radius is 0.5 in, in the MCS
    arc = tp.kind == ARC
    r = np.hypot(tp.xyz[arc, 0] - 1.5 * 0.0254, tp.xyz[arc, 1] - 1.0 * 0.0254) * 1e3
    np.testing.assert_allclose(r, 0.5 * INCH, atol=1e-9)
    (note,) = tp.warnings
    assert note.startswith("line 8: UNITS: the file has no UNITS record and its feeds are in inches")


def test_units_stated_in_the_file_win_over_the_feeds() -> None:
    tp = both("UNITS/MM\nFEDRAT/IPM,10\nGOTO/1,2,3\n")
    assert tp.units == "mm" and tp.xyz[0, 0] == pytest.approx(0.001) and tp.warnings == ()
    assert tp.feed[0] * 60e3 == pytest.approx(10 * INCH)
    # an inch drilling cycle alone says it too
    tp = both("CYCLE/DRILL,RAPTO,0.1,FEDTO,-0.5,IPM,8\nGOTO/1,1,0\nCYCLE/OFF\n")
    assert tp.units == "inch" and tp.xyz[0, 0] == pytest.approx(0.0254)
    # millimetre feeds, or none, keep millimetres without a word
    for text in ("FEDRAT/MMPM,100\nGOTO/1,2,3\n", "RAPID\nGOTO/1,2,3\n"):
        tp = both(text)
        assert tp.units == "mm" and tp.warnings == ()


def test_feeds_in_inches_and_millimetres_without_units_are_refused_at_the_inch_feed() -> None:
    message = refuse("FEDRAT/MMPM,100\nGOTO/1,2,3\nFEDRAT / 4, $\n  IPM\nGOTO/2,2,3\n")
    head, context, caret = message.splitlines()
    assert head.startswith("part.cls:4:3: the file has no UNITS record and its feeds are in inches")
    assert "(FEDRAT/IPM, line 4) and in millimetres (line 1)" in head
    assert "add UNITS/MM or UNITS/INCHES" in head
    assert context.strip() == "IPM" and caret.index("^") == context.index("I")


def test_units_mm_after_inches_sets_the_units_back() -> None:
    tp = both("UNITS/INCHES\nFEDRAT/10\nGOTO/1,0,0\nUNITS/MM\nGOTO/1,0,0\n")
    assert tp.units == "mm"
    np.testing.assert_allclose(tp.xyz[:, 0], [0.0254, 0.001])


# ------------------------------------------------------------------------------------- helices
def _turned(tp: ToolPath, lo: int, hi: int, cx: float, cy: float) -> float:
    """Degrees swept about +z (about the point cx, cy, m) from motion lo to motion hi."""
    ang = np.unwrap(np.arctan2(tp.xyz[lo : hi + 1, 1] - cy, tp.xyz[lo : hi + 1, 0] - cx))
    return float(np.degrees(ang[-1] - ang[0]))


def test_nx_helix_times_counts_its_partial_turn_as_one() -> None:
    tp = case("nx_helix_turns")
    lines = (9, 14, 17)  # the CIRCLE records
    helices = [np.append(idx, idx[-1] + 1) for idx in (np.flatnonzero(tp.line == c) for c in lines)]
    sweeps = [_turned(tp, int(h[0]) - 1, int(h[-1]), 0.020, 0.0) for h in helices]
    # TIMES,3 ending 60° past the start: 2 turns + 60°; about -z TIMES,2 from 90° to 0°: 1 turn + 90°
    # clockwise; TIMES,2 ending at the start's angle: 2 full turns
    np.testing.assert_allclose(sweeps, [780, -450, 720], atol=1e-6)
    first = helices[0]
    z = tp.xyz[np.append(first[0] - 1, first), 2] * 1e3
    assert z[0] == pytest.approx(1.0) and z[-1] == pytest.approx(-5.0)
    # the height changes linearly with the angle
    ang = np.unwrap(np.arctan2(tp.xyz[first, 1], tp.xyz[first, 0] - 0.020))
    slope = np.diff(tp.xyz[first, 2]) / np.diff(ang)
    np.testing.assert_allclose(slope, slope[0], rtol=1e-6)


def test_a_fractional_helix_that_misses_its_end_point_is_refused() -> None:
    head = "FEDRAT/MMPM,100\nGOTO/10,0,2\n"
    # 2.5 turns from 0° end at 180°: the end point at 90° is not reached
    message = refuse(head + "CIRCLE/0,0,0,0,0,1,10,0.01,TIMES,2.5\nGOTO/0,10,0\n")
    assert "helix of 2.5 turns does not reach its end point, which is 2.2500 turns from the start" in message
    tp = both(head + "CIRCLE/0,0,0,0,0,1,10,0.01,TIMES,2.5\nGOTO/-10,0,0\n")
    assert _turned(tp, 0, len(tp) - 1, 0.0, 0.0) == pytest.approx(900.0)


# ----------------------------------------------------------------------- trailing comments
def test_trailing_contact_comments_are_kept_and_stay_on_the_fast_path() -> None:
    tp = case("nx_contact_comments")
    comments = [(e.text, e.before) for e in tp.events if e.kind == "comment"]
    # each comment goes before the motion after its record, as a comment record there would
    assert ("10.0000,5.0000,0.0000", 2) in comments and ("19.6000,5.8000,2.1000", 6) in comments
    assert ("engage", 1) in comments and ("leave", 6) in comments
    assert tp.axis[4] == pytest.approx([0.0, -0.2, 0.9797959])
    # no line of the case needs Lark (a trailing comment sent a GOTO there: 0.3 ms a line)
    text = (CASES / "nx_contact_comments.cls").read_text()
    _, _, lark_text = fastpath.scan(lexer.join(lexer.normalise(text), "x").text)
    assert lark_text == ""


# ------------------------------------------------------------------------------- arc direction
def test_nx_circles_run_clockwise_about_their_written_axis_apt_ones_counter_clockwise() -> None:
    body = "FEDRAT/MMPM,100\nGOTO/10,0,0\nCIRCLE/0,0,0,0,0,1,10{words}\nGOTO/0,10,0\n"
    nx = "TOOL PATH/P1,TOOL,T\n{body}END-OF-PATH\n"
    sweeps = {}
    for name, text in (
        ("apt", body.format(words="")),
        ("nx", nx.format(body=body.format(words=""))),
        ("nx CCLW", nx.format(body=body.format(words=",CCLW"))),
        ("apt CLW", body.format(words=",CLW")),
    ):
        tp = both(text)
        sweeps[name] = _turned(tp, 0, len(tp) - 1, 0.0, 0.0)
    assert sweeps == pytest.approx({"apt": 90.0, "nx": -270.0, "nx CCLW": 90.0, "apt CLW": -270.0})


def test_an_nx_arc_is_tangent_to_the_motions_before_and_after_it() -> None:
    # a pass along +x, a quarter arc turning counter-clockwise (seen from the tool) into +y: NX
    # writes its axis as -z (real NX arcs are tangent to their neighbours only read this way)
    tp = case("nx_two_ops")
    arc = np.flatnonzero(tp.kind == ARC)
    before, first, last, after = tp.xyz[arc[0] - 2], tp.xyz[arc[0] - 1], tp.xyz[arc[-1]], tp.xyz[arc[-1] + 1]
    into, start = first - before, tp.xyz[arc[0]] - first
    end, out = last - tp.xyz[arc[-1] - 1], after - last
    cos_in = into @ start / np.linalg.norm(into) / np.linalg.norm(start)
    cos_out = end @ out / np.linalg.norm(end) / np.linalg.norm(out)
    assert cos_in > 0.99 and cos_out > 0.99


# ------------------------------------------------------------------ Creo's multi-point GOTO
def test_creo_point_lines_after_a_circle_go_on_along_it_and_are_straight_otherwise() -> None:
    # PTC (CL Output for Circular Interpolation): "GOTO / x, y, z" after the CIRCLE, then lines of
    # "x, y, z", the last one the arc's end point
    tp = case("creo_arc_points")
    arc = np.flatnonzero((tp.line >= 13) & (tp.line <= 18))  # the CIRCLE, its GOTO and point lines
    assert np.all(tp.kind[arc] == ARC)
    r = np.hypot(tp.xyz[arc, 0] - 0.020, tp.xyz[arc, 1]) * 1e3
    np.testing.assert_allclose(r, 10.0, atol=1e-9)
    assert _turned(tp, int(arc[0]) - 1, int(arc[-1]), 0.020, 0.0) == pytest.approx(180.0)
    # the multi-point GOTO without an arc: three straight motions, the last one with a tool axis
    straight = np.flatnonzero((tp.line >= 20) & (tp.line <= 22))
    assert len(straight) == 3 and not np.any(tp.kind[straight] == ARC)
    np.testing.assert_allclose(tp.xyz[straight] * 1e3, [[10, -8, -2], [18, -8, -2], [18, -8, 5]])
    # Creo's helix: one CIRCLE per orbit at the start's height, its GOTO and points going down
    orbit = np.flatnonzero((tp.line >= 25) & (tp.line <= 29))
    assert _turned(tp, int(orbit[0]) - 1, int(orbit[-1]), 0.020, 0.0) == pytest.approx(360.0)
    z = tp.xyz[orbit, 2] * 1e3
    assert z[-1] == pytest.approx(-4.0) and np.all(np.diff(z) < 0)


def test_a_continuation_dollar_may_carry_a_comment() -> None:
    # PTC's helix example writes "CIRCLE / 8.0, 0.0, -0.625, $ $$ 1ST ORBIT"
    tp = case("creo_arc_points")
    assert ("1ST ORBIT", "comment") in [(e.text, e.kind) for e in tp.events]
    text = "FEDRAT/MMPM,100\nGOTO/1,2,$ $$ split here\n3\nGOTO/4,5,6\n"
    tp = both(text)
    np.testing.assert_allclose(tp.xyz * 1e3, [[1, 2, 3], [4, 5, 6]])
    assert [e.text for e in tp.events if e.kind == "comment"] == ["split here"]


def test_a_line_of_numbers_anywhere_else_is_refused_with_what_it_could_mean() -> None:
    message = refuse("FEDRAT/MMPM,100\nGOTO/1,2,3\nFEDRAT/MMPM,200\n4,5,6\n")
    head, context, caret = message.splitlines()
    assert head == (
        "part.cls:4:1: a line of numbers without a record word: only the further points of a GOTO "
        "stand so (Creo's multi-point GOTO), and this one follows 'FEDRAT'"
    )
    assert context.strip() == "4,5,6" and caret.strip() == "^"
    assert "follows 'the start of the file'" in refuse("1,2,3\n")
    assert "a point line takes numbers only, found 'X'" in refuse("FEDRAT/MMPM,1\nGOTO/1,2,3\n4,X,6\n")
