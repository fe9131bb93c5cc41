"""Every CL record type the reader understands, and the semantics a CAM programmer expects."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest

from postproc.cl import lexer
from postproc.cl.reader import read_toolpath
from postproc.cl.toolpath import ARC, CYCLE, FEED, FROM, GOHOME, NURBS, RAPID, ToolPath

CASES = Path(__file__).parent / "cases"


def read(text: str, fast: bool = True) -> ToolPath:
    return read_toolpath(text, fast=fast)


def both(text: str) -> ToolPath:
    """Read with the fast path and the pure grammar; they must agree (checked in detail elsewhere)."""
    a, b = read(text, True), read(text, False)
    assert np.array_equal(a.xyz, b.xyz) and a.events == b.events and a.warnings == b.warnings
    return a


HEAD = "FEDRAT/MMPM,600\n"


def test_three_value_goto_keeps_the_last_tool_axis() -> None:
    tp = both(HEAD + "GOTO/0,0,0,0,0.6,0.8\nGOTO/1,0,0\nGOTO/2,0,0\nGOTO/3,0,0,0,0,1\nGOTO/4,0,0\n")
    np.testing.assert_array_equal(tp.axis[:3], [[0, 0.6, 0.8]] * 3)
    np.testing.assert_array_equal(tp.axis[3:], [[0, 0, 1]] * 2)


def test_tool_axis_is_plus_z_before_any_axis_is_given() -> None:
    tp = both(HEAD + "GOTO/1,2,3\n")
    np.testing.assert_array_equal(tp.axis, [[0.0, 0.0, 1.0]])


def test_rapid_applies_to_the_next_motion_only() -> None:
    tp = both(HEAD + "GOTO/0,0,0\nRAPID\nGOTO/0,0,50\nGOTO/10,0,50\nRAPID/\nGOTO/20,0,50\n")
    assert tp.kind_names() == ["feed", "rapid", "feed", "rapid"]
    assert np.isnan(tp.feed[1]) and np.isnan(tp.feed[3])
    assert tp.feed[2] == pytest.approx(0.01)  # 600 mm/min


def test_feed_is_modal_and_converted_to_metres_per_second() -> None:
    tp = both(
        "UNITS/MM\nFEDRAT/MMPM,1200\nGOTO/0,0,0\nGOTO/1,0,0\nFEDRAT/300,MMPM\nGOTO/2,0,0\nFEDRAT/IPM,10\nGOTO/3,0,0\n"
    )
    np.testing.assert_allclose(tp.feed, [0.02, 0.02, 0.005, 10 * 0.0254 / 60])


def test_feed_without_unit_is_per_minute_in_file_units() -> None:
    tp = both("UNITS/INCHES\nFEDRAT/10\nGOTO/1,0,0\n")
    assert tp.feed[0] == pytest.approx(10 * 0.0254 / 60)
    assert tp.xyz[0, 0] == pytest.approx(0.0254)


def test_feed_per_revolution_uses_the_spindle_speed() -> None:
    tp = both("SPINDL/RPM,2000,CLW\nFEDRAT/MMPR,0.1\nGOTO/1,0,0\n")
    assert tp.feed[0] == pytest.approx(0.1e-3 * 2000 / 60)


def test_inch_file_converts_points_feeds_frames_and_tool_data() -> None:
    tp = both((CASES / "inch_units.cls").read_text())
    assert tp.units == "inch"
    np.testing.assert_allclose(tp.xyz[0], [0.0254, 0.0508, 0.0254])
    np.testing.assert_allclose(tp.feed[1], 20 * 0.0254 / 60)
    np.testing.assert_allclose(tp.operations[1].wobj_T_mcs[:3, 3], [0.0254, 0, 0])
    assert tp.part_name == "INCH_PLATE"


def test_unit_mm_and_units_mm_are_both_understood() -> None:
    for word in ("UNIT/MM", "UNITS/MM"):
        tp = both(f"{word}\nFEDRAT/100,MMPM\nGOTO/1,2,3\n")
        assert tp.units == "mm"
        np.testing.assert_allclose(tp.xyz[0], [1e-3, 2e-3, 3e-3])


def test_tool_path_names_operations_and_tool_change_sets_the_tool() -> None:
    tp = both((CASES / "nx_two_ops.cls").read_text())
    assert [(o.name, o.tool, o.tool_number) for o in tp.operations] == [
        ("VC_ROUGH", "BALL_MILL_D10", 1),
        ("VC_FINISH", "BALL_MILL_D6", 2),
    ]
    changes = [e for e in tp.events if e.kind == "tool_change"]
    assert [(e.data["tool"], e.data["adjust"], e.line) for e in changes] == [(1, 1, 9), (2, 2, 35)]
    # the second tool change is anchored to the first motion of the second operation
    assert changes[1].before == int(np.flatnonzero(tp.op == 1)[0])
    assert [o.line for o in tp.operations] == [3, 32]


def test_msys_sets_the_operation_frame_in_metres() -> None:
    tp = both((CASES / "nx_two_ops.cls").read_text())
    T = tp.operations[1].wobj_T_mcs
    c, s = 0.9961947, 0.0871557
    np.testing.assert_allclose(T[:3, 0], [c, s, 0], atol=1e-7)
    np.testing.assert_allclose(T[:3, 1], [-s, c, 0], atol=1e-7)
    np.testing.assert_allclose(T[:3, 2], [0, 0, 1], atol=1e-7)
    np.testing.assert_allclose(T[:3, 3], [0.020, 0.010, 0.0])
    np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-12)


def test_msys_with_z_pointing_down_is_kept() -> None:
    tp = both((CASES / "msys_z_down.cls").read_text())
    T = tp.operations[0].wobj_T_mcs
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1])
    np.testing.assert_allclose(T[:3, 1], [0, -1, 0])
    np.testing.assert_allclose(T[:3, 3], [0.1, 0, 0.03])
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)


def test_frame_change_after_motions_starts_a_new_operation() -> None:
    tp = both((CASES / "msys_z_down.cls").read_text())
    assert [o.name for o in tp.operations] == ["UNDERSIDE", "UNDERSIDE.2"]
    assert tp.op.tolist() == [0, 0, 0, 1]
    np.testing.assert_allclose(tp.operations[1].wobj_T_mcs, np.eye(4))


def test_csys_is_a_three_by_four_matrix_row_by_row() -> None:
    c, s = math.cos(0.3), math.sin(0.3)
    rec = f"CSYS/{c},{-s},0,10,{s},{c},0,20,0,0,1,30\n"
    tp = both(rec + HEAD + "GOTO/1,0,0\n")
    T = tp.operations[0].wobj_T_mcs
    np.testing.assert_allclose(T[:3, :3], [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [0.01, 0.02, 0.03])


def test_file_without_tool_path_has_one_implicit_operation() -> None:
    tp = both("LOADTL/7\n" + HEAD + "GOTO/1,0,0\nGOTO/2,0,0\n")
    assert len(tp.operations) == 1
    op = tp.operations[0]
    assert (op.name, op.tool, op.tool_number, op.line) == ("OP1", "T7", 7, 0)
    assert tp.op.tolist() == [0, 0]


def test_empty_file_has_one_operation_and_warns() -> None:
    tp = both("$$ nothing here\n")
    assert len(tp) == 0 and len(tp.operations) == 1
    assert any("no motion" in w for w in tp.warnings)


def test_circle_is_linearised_within_its_tolerance_and_ends_on_the_goto() -> None:
    tol = 0.05
    tp = both(HEAD + f"GOTO/10,0,0\nCIRCLE/0,0,0,0,0,1,10,{tol},0,10,0\nGOTO/0,10,0\n")
    arc = tp.xyz[tp.kind == ARC] * 1e3
    assert np.allclose(np.linalg.norm(arc[:, :2], axis=1), 10.0)
    np.testing.assert_allclose(arc[-1], [0, 10, 0])
    # counter-clockwise about +z: the angle grows from 0 to 90°
    ang = np.degrees(np.arctan2(arc[:, 1], arc[:, 0]))
    assert np.all(np.diff(ang) > 0) and ang[-1] == pytest.approx(90)
    # chord error (sagitta) within tolerance, and not absurdly fine
    pts = np.vstack([[10, 0, 0], arc])
    half = np.linalg.norm(np.diff(pts, axis=0), axis=1) / 2
    sagitta = 10 - np.sqrt(10**2 - half**2)
    assert sagitta.max() <= tol + 1e-9
    assert sagitta.max() > tol / 4
    assert tp.line[tp.kind == ARC].tolist() == [3] * (arc.shape[0] - 1) + [4]


def test_circle_without_tolerance_uses_0_01_mm() -> None:
    tp = both(HEAD + "GOTO/50,0,0\nCIRCLE/0,0,0,0,0,1,50\nGOTO/-50,0,0\n")
    pts = np.vstack([[50, 0, 0], tp.xyz[tp.kind == ARC] * 1e3])
    half = np.linalg.norm(np.diff(pts, axis=0), axis=1) / 2
    assert (50 - np.sqrt(50**2 - half**2)).max() <= 0.01 + 1e-9


def test_circle_about_minus_z_runs_clockwise() -> None:
    tp = both(HEAD + "GOTO/10,0,0\nCIRCLE/0,0,0,0,0,-1,10,0.01\nGOTO/0,10,0\n")
    arc = tp.xyz[tp.kind == ARC] * 1e3
    assert arc[0, 1] < 0  # goes through -y: 270° clockwise
    assert np.min(arc[:, 0]) == pytest.approx(-10, abs=0.02)


def test_helical_circle_interpolates_height() -> None:
    tp = both(HEAD + "GOTO/10,0,0\nCIRCLE/0,0,0,0,0,1,10,0.01\nGOTO/-10,0,-4\n")
    z = tp.xyz[tp.kind == ARC, 2] * 1e3
    assert np.all(np.diff(z) < 0) and z[-1] == pytest.approx(-4)


def test_movarc_uses_its_angle_for_a_full_circle() -> None:
    tp = both(HEAD + "GOTO/10,0,0\nMOVARC/0,0,0,0,0,1,10,ANGLE,360\nGOTO/10,0,0\n")
    arc = tp.xyz[tp.kind == ARC] * 1e3
    ang = np.unwrap(np.arctan2(arc[:, 1], arc[:, 0]))
    assert np.degrees(ang[-1]) == pytest.approx(360, abs=1e-6)


def test_movarc_negative_angle_runs_the_other_way() -> None:
    tp = both(HEAD + "GOTO/10,0,0\nMOVARC/0,0,0,0,0,1,10,ANGLE,-90\nGOTO/0,-10,0\n")
    arc = tp.xyz[tp.kind == ARC] * 1e3
    assert np.all(arc[:, 1] <= 1e-9) and arc.shape[0] > 2


def test_arc_tool_axis_turns_smoothly_to_the_end_axis() -> None:
    tp = both(HEAD + "GOTO/10,0,0,0,0,1\nCIRCLE/0,0,0,0,0,1,10,0.01\nGOTO/0,10,0,0,0.5,0.8660254\n")
    a = tp.axis[tp.kind == ARC]
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0)
    assert np.all(np.diff(a[:, 1]) > 0)
    np.testing.assert_allclose(a[-1], [0, 0.5, 0.8660254], atol=1e-7)


def test_nurbs_is_evaluated_within_tolerance_and_ends_at_the_last_control_point() -> None:
    from scipy.interpolate import BSpline

    tp = both((CASES / "nurbs.cls").read_text())
    pts = tp.xyz[tp.kind == NURBS] * 1e3
    np.testing.assert_allclose(pts[-1], [50, -10, 7], atol=1e-9)
    knots = [0, 0, 0, 0, 0.5, 1, 1, 1, 1]
    ctrl = np.array([[0, 0, 5], [10, 20, 5], [30, 20, 6], [40, 0, 7], [50, -10, 7]], float)
    w = np.array([1, 1, 2, 1, 1.0])
    spl = BSpline(knots, np.hstack([ctrl * w[:, None], w[:, None]]), 3)
    u = np.linspace(0, 1, 4001)
    h = spl(u)
    dense = h[:, :3] / h[:, 3:]
    # every dense curve point is within 0.01 mm of the polyline
    poly = np.vstack([[0, 0, 5], pts])
    a, b = poly[:-1], poly[1:]
    ab = b - a
    t = np.clip(
        np.einsum("kij,ij->ki", dense[:, None, :] - a[None], ab) / np.einsum("ij,ij->i", ab, ab), 0, 1
    )
    d = np.linalg.norm(dense[:, None, :] - (a[None] + t[..., None] * ab[None]), axis=2).min(axis=1)
    assert d.max() <= 0.0101
    assert tp.line[tp.kind == NURBS].tolist() == [4] * pts.shape[0]


def test_drill_cycle_is_expanded_into_rapid_feed_and_retract() -> None:
    tp = both((CASES / "cycles.cls").read_text())
    first = tp.line == 8
    assert tp.kind[first].tolist() == [RAPID, CYCLE, CYCLE]
    np.testing.assert_allclose(tp.xyz[first] * 1e3, [[10, 10, 23], [10, 10, 10], [10, 10, 23]])
    np.testing.assert_allclose(tp.feed[first][1:], 250e-3 / 60)


def test_deep_cycle_pecks_along_the_tool_axis() -> None:
    tp = both((CASES / "cycles.cls").read_text())
    hole = tp.line == 12
    a = np.array([0, 0.3420201, 0.9396926])
    top = np.array([50, 10, 20])
    depth = ((top - tp.xyz[hole] * 1e3) @ a).round(6)
    assert depth.tolist() == [-2.0, 5.0, -2.0, 5.0, 10.0, -2.0, 10.0, 14.0, -2.0]
    assert tp.kind[hole][0] == RAPID and np.all(tp.kind[hole][1:] == CYCLE)


def test_positional_drill_cycle_form() -> None:
    tp = both((CASES / "cycles.cls").read_text())
    hole = tp.line == 15
    np.testing.assert_allclose(tp.xyz[hole] * 1e3, [[70, 10, 24], [70, 10, 12], [70, 10, 24]])
    np.testing.assert_allclose(tp.feed[hole][1:], 200e-3 / 60)


def test_from_and_gohome_are_rapid_kinds() -> None:
    tp = both((CASES / "from_gohome_cutcom.cls").read_text())
    assert tp.kind[0] == FROM and tp.kind[-2] == GOHOME and tp.kind[-1] == GOHOME
    np.testing.assert_allclose(tp.xyz[-2], tp.xyz[0])  # bare GOHOME returns to FROM
    np.testing.assert_allclose(tp.xyz[-1] * 1e3, [0, 0, 120])
    assert np.isnan(tp.feed[[0, -2, -1]]).all()


def test_cutcom_warns_for_the_motions_it_covers() -> None:
    tp = both((CASES / "from_gohome_cutcom.cls").read_text())
    (w,) = [w for w in tp.warnings if "CUTCOM" in w]
    assert w.startswith("line 7: CUTCOM/LEFT is active for 2 motions (lines 8-9)")
    assert [e.data["mode"] for e in tp.events if e.kind == "cutcom"] == ["LEFT", "OFF"]


def test_unknown_record_is_kept_as_passthrough_with_a_warning_naming_the_line() -> None:
    tp = both((CASES / "from_gohome_cutcom.cls").read_text())
    (e,) = [e for e in tp.events if e.data.get("unknown")]
    assert (e.kind, e.text, e.line) == ("passthrough", "XYZZY/1,2,PLUGH", 13)
    assert (
        "XYZZY: an unknown record word, no motion effect assumed; "
        "1 record kept as a comment, not acted on (line 13)" in tp.warnings
    )


def test_many_unknown_records_are_summarised_in_one_warning() -> None:
    tp = both("".join(f"FOO/{k}\n" for k in range(8)))
    (w,) = tp.warnings[:1]
    assert w == (
        "FOO: an unknown record word, no motion effect assumed; "
        "8 records kept as comments, not acted on (lines 1, 2, 3, 4, 5 and 3 more)"
    )
    assert sum(e.data.get("unknown", False) for e in tp.events) == 8


def test_display_records_do_not_warn_and_machine_words_warn_once_per_word_with_a_count() -> None:
    tp = both("PAINT/COLOR,186\nPAINT/SPEED,10\nDELAY/2\nOPSTOP\nSTOP\nSTOP/(LOOK)\n" + HEAD + "GOTO/1,0,0\n")
    assert [e.data["record"] for e in tp.events] == ["PAINT", "PAINT", "DELAY", "OPSTOP", "STOP", "STOP"]
    assert [e.data.get("display", False) for e in tp.events] == [True, True, False, False, False, False]
    assert [w.split(":")[0] for w in tp.warnings] == ["DELAY", "OPSTOP", "STOP"]
    assert "2 records kept as comments, not acted on (lines 5, 6)" in tp.warnings[2]


def test_every_record_is_a_motion_or_an_event() -> None:
    """Nothing is dropped: each source line with a record appears as an event or a motion line."""
    for case in sorted(CASES.glob("*.cls")):
        text = case.read_bytes().decode()  # not read_text: a bare CR is no line end
        tp = read_toolpath(case)
        covered = set(tp.line.tolist()) | {e.line for e in tp.events}
        # one statement per line, on its first line (continuations joined)
        lines = lexer.join(lexer.normalise(text), case.name).text.split("\n")
        for k, raw in enumerate(lines, start=1):
            s = raw.strip()
            if not s:
                continue
            head = s.split("/")[0].split()[0].strip().upper()
            if head in ("RAPID", "FEDRAT", "KNOT", "CNTRL", "ENDSUB"):
                continue  # their effect is in kind / feed / the NURBS points / the call
            assert k in covered, f"{case.name}:{k}: {s!r} neither a motion nor an event"


def test_events_are_anchored_to_the_motion_they_precede() -> None:
    tp = both(HEAD + "GOTO/0,0,0\nCOOLNT/ON\nGOTO/1,0,0\nSPINDL/OFF\n")
    cool = [e for e in tp.events if e.kind == "coolant"][0]
    spin = [e for e in tp.events if e.kind == "spindle"][0]
    assert cool.before == 1 and spin.before == 2 == len(tp)
    assert cool.data == {"mode": "ON"} and spin.data == {"rpm": None, "direction": None, "on": False}


def test_spindle_value_first_and_word_first_forms() -> None:
    tp = both("SPINDL/1028,RPM,CLW\nSPINDL/RPM,900,CCLW\n")
    assert [e.data for e in tp.events] == [
        {"rpm": 1028.0, "direction": "CLW", "on": True},
        {"rpm": 900.0, "direction": "CCLW", "on": True},
    ]


def test_tldata_and_cutter_become_tool_data_in_mm() -> None:
    tp = both("TLDATA/MILL,10,5,75,0,0\nUNITS/INCHES\nCUTTER/0.5,0.25\n")
    data = [e.data for e in tp.events if e.kind == "tool_data"]
    assert data[0] == {"type": "MILL", "values": [10.0, 5.0, 75.0, 0.0, 0.0]}
    assert data[1]["type"] == "CUTTER"
    np.testing.assert_allclose(data[1]["values"], [12.7, 6.35])


def test_select_tool_is_a_preselection_not_a_tool_change() -> None:
    tp = both("SELECT/TOOL,4\n")
    (e,) = tp.events
    assert e.kind == "passthrough" and e.data == {"record": "SELECT", "tool": 4, "preselect": True}


def test_pprint_partno_insert_and_comments_keep_their_text() -> None:
    tp = both("PARTNO BRACKET 12\nPPRINT TOOL: D10 $ BALL\nINSERT M08\n$$ note\nPPRINT/slash form\n")
    texts = [(e.kind, e.text, e.data.get("record")) for e in tp.events]
    assert texts == [
        ("comment", "BRACKET 12", "PARTNO"),
        ("comment", "TOOL: D10 $ BALL", "PPRINT"),
        ("comment", "M08", "INSERT"),
        ("comment", "note", None),
        ("comment", "slash form", "PPRINT"),
    ]
    assert tp.part_name == "BRACKET 12"
    assert any("INSERT" in w for w in tp.warnings)


def test_multax_off_forces_a_vertical_axis() -> None:
    tp = both(HEAD + "GOTO/0,0,0,0,0.6,0.8\nMULTAX/OFF\nGOTO/1,0,0\n")
    np.testing.assert_array_equal(tp.axis[1], [0, 0, 1])


def test_motion_after_fini_warns() -> None:
    tp = both(HEAD + "GOTO/0,0,0\nFINI\nGOTO/1,0,0\n")
    assert any("after FINI" in w for w in tp.warnings)


def test_line_numbers_are_right_with_continuations_and_crlf() -> None:
    text = (
        "$$ head\r\nFEDRAT/MMPM,100\r\nGOTO/1,$\r\n  2,3\r\n\r\n"
        "GOTO/4,5,6\r\nGOTO/7,$\r\n8,$\r\n9\r\nGOTO/1,1,1\r\n"
    )
    for fast in (True, False):
        tp = read(text, fast)
        assert tp.line.tolist() == [3, 6, 7, 10]
        np.testing.assert_allclose(tp.xyz * 1e3, [[1, 2, 3], [4, 5, 6], [7, 8, 9], [1, 1, 1]])


def test_crlf_and_lf_files_give_the_same_tool_path() -> None:
    lf = (CASES / "nx_two_ops.cls").read_text()
    a, b = read(lf), read(lf.replace("\n", "\r\n"))
    assert np.array_equal(a.xyz, b.xyz) and np.array_equal(a.line, b.line) and a.events == b.events


def test_number_forms_as_cam_systems_write_them() -> None:
    tp = both(HEAD + "GOTO/-0.5,.984808,3.\nGOTO/0,1.5E-3,+2\nGOTO/1e2,-.5e-1,00012.50\n")
    np.testing.assert_array_equal(
        tp.xyz, np.array([[-0.5, 0.984808, 3.0], [0, 1.5e-3, 2], [100, -0.05, 12.5]]) * 1e-3
    )


def test_blanks_around_slash_and_commas_and_trailing_blanks() -> None:
    tp = both("FEDRAT / 250 , MMPM  \nGOTO / 1 , 2 , 3   \n\t GOTO/4,5,6\t\n")
    np.testing.assert_allclose(tp.xyz * 1e3, [[1, 2, 3], [4, 5, 6]])


def test_source_may_be_a_path_a_str_path_text_or_a_stream(tmp_path: Path) -> None:
    text = HEAD + "GOTO/1,2,3\n"
    f = tmp_path / "part.cls"
    f.write_text(text)
    assert read_toolpath(f).source == str(f) and read_toolpath(f).part_name == "part"
    assert read_toolpath(str(f)).source == str(f)
    assert read_toolpath(text).source == "<string>"
    assert read_toolpath("FROM/1,2,3").source == "<string>"  # a single record is text, not a file name
    assert read_toolpath("COOLNT/ON").events[0].kind == "coolant"
    assert read_toolpath("FEDRAT/250").source == "<string>"
    assert read_toolpath(io.StringIO(text)).source == "<stream>"
    named = io.StringIO(text)
    named.name = "<stdin>"  # type: ignore[misc]
    assert read_toolpath(named).source == "<stdin>"
    assert len(read_toolpath(io.BytesIO(text.encode()))) == 1
    assert read_toolpath(text, name="given.cls").source == "given.cls"
    with pytest.raises(FileNotFoundError):
        read_toolpath(str(tmp_path / "missing.cls"))
    with pytest.raises(FileNotFoundError):
        read_toolpath(tmp_path / "missing")
    with pytest.raises(FileNotFoundError):
        read_toolpath("samples/no_such_part.cls")  # word/name.ext is a file name, not a record


def test_latin1_comments_and_a_byte_order_mark_are_read(tmp_path: Path) -> None:
    f = tmp_path / "de.cls"
    f.write_bytes("\ufeff$$ Schlichten Maß\n".encode() + (HEAD + "GOTO/1,2,3\n").encode())
    tp = read_toolpath(f)
    assert len(tp) == 1 and tp.events[0].text == "Schlichten Maß"
    g = tmp_path / "cp1252.cls"
    g.write_bytes(b"$$ \xe4\xf6\xfc Ma\xdf\n" + (HEAD + "GOTO/1,2,3\n").encode())
    tp = read_toolpath(g)
    assert len(tp) == 1 and tp.events[0].text == "äöü Maß"


def test_feed_motions_keep_kind_feed() -> None:
    tp = both(HEAD + "GOTO/1,2,3\n")
    assert tp.kind.tolist() == [FEED] and tp.kind.dtype == np.int8 and tp.line.dtype == np.int64
    assert tp.op.dtype == np.int32 and tp.xyz.dtype == np.float64


def test_motions_after_end_of_path_go_to_one_implicit_operation_with_a_warning() -> None:
    text = "TOOL PATH/A,TOOL,T1\nFEDRAT/MMPM,600\nGOTO/0,0,0\nEND-OF-PATH\nGOTO/4,5,6\nGOTO/7,8,9\n"
    tp = both(text + "TOOL PATH/B\nGOTO/1,1,1\nEND-OF-PATH\n")
    assert [o.name for o in tp.operations] == ["A", "OP2", "B"]
    assert tp.op.tolist() == [0, 1, 1, 2]
    assert tp.warnings == ("line 5: motion outside TOOL PATH ... END-OF-PATH; kept in an implicit operation",)


def test_tool_change_after_motions_splits_the_operation() -> None:
    text = "TOOL PATH/A,TOOL,T1\nLOAD/TOOL,1\nFEDRAT/MMPM,600\nGOTO/0,0,0\n"
    tp = both(text + "LOAD/TOOL,2\nGOTO/1,0,0\nLOAD/TOOL,3\nGOTO/2,0,0\nEND-OF-PATH\n")
    assert [(o.name, o.tool_number) for o in tp.operations] == [("A", 1), ("A.2", 2), ("A.3", 3)]
    assert tp.op.tolist() == [0, 1, 2]
    tp = both("LOADTL/1\nFEDRAT/MMPM,600\nGOTO/0,0,0\nLOADTL/1\nGOTO/1,0,0\nLOADTL/2\nGOTO/2,0,0\n")
    assert [(o.name, o.tool, o.tool_number) for o in tp.operations] == [("OP1", "T1", 1), ("OP2", "T2", 2)]
    assert tp.op.tolist() == [0, 0, 1]  # loading the same tool again changes nothing


def test_tlaxis_sets_the_modal_tool_axis() -> None:
    tp = both(HEAD + "GOTO/0,0,0\nTLAXIS/0,0.6,0.8\nGOTO/1,0,0\nGOTO/2,0,0\n")
    np.testing.assert_array_equal(tp.axis, [[0, 0, 1], [0, 0.6, 0.8], [0, 0.6, 0.8]])
    assert tp.events[0].data == {"record": "TLAXIS", "axis": [0.0, 0.6, 0.8]}


def test_chord_tolerance_can_be_chosen_for_arcs_without_their_own() -> None:
    text = HEAD + "GOTO/50,0,0\nCIRCLE/0,0,0,0,0,1,50\nGOTO/-50,0,0\n"
    fine = read_toolpath(text, tolerance_mm=0.001)
    coarse = read_toolpath(text, tolerance_mm=0.1)
    n_fine, n_coarse = (int(np.count_nonzero(t.kind == ARC)) for t in (fine, coarse))
    assert n_fine > 3 * n_coarse
    pts = np.vstack([[50, 0, 0], coarse.xyz[coarse.kind == ARC] * 1e3])
    half = np.linalg.norm(np.diff(pts, axis=0), axis=1) / 2
    assert (50 - np.sqrt(50**2 - half**2)).max() <= 0.1 + 1e-9
    # a CIRCLE's own tolerance wins over the default
    own = read_toolpath(HEAD + "GOTO/50,0,0\nCIRCLE/0,0,0,0,0,1,50,0.1\nGOTO/-50,0,0\n", tolerance_mm=0.001)
    assert int(np.count_nonzero(own.kind == ARC)) == n_coarse
    with pytest.raises(ValueError):
        read_toolpath(text, tolerance_mm=0)


def test_cr_only_line_ends_are_read() -> None:
    tp = both("FEDRAT/MMPM,100\rGOTO/1,2,3\rGOTO/4,5,6\r")
    assert tp.line.tolist() == [2, 3]
