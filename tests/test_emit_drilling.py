"""Drilling cycles as the controller runs them: the reversal points and the hole bottoms of the
pecks are exact stops (KRL: a LIN without C_DIS; RAPID: zone ``fine``), so that no hole comes out
short by the blend distance, and so is the end of each hole's retract (the tool leaves the hole
along its axis before it moves sideways); every other drilling move stays blended. The stops are
the reader's markers (``ToolPath.stop``).

The case is ``tests/cases/cycles.cls`` through the real chain; the expected points are worked out
here from the file's own numbers (hole position, tool axis, depths), not from the tool path.
"""

from __future__ import annotations

import dataclasses
import functools
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from program_readers import read_krl, read_rapid
from test_emit_reread import check_krl, check_rapid

from postproc.cl.reader import read_toolpath
from postproc.cl.toolpath import CYCLE, RAPID, STOP_BOTTOM
from postproc.emit.targets import emit, render
from postproc.optimise.plan import Plan
from postproc.optimise.search import optimise
from postproc.robot.cell import default_cell_path, load_cell

CASES = Path(__file__).parent / "cases"
AXIS_DEEP = np.array([0.0, 0.3420201, 0.9396926])  # the DEEP hole's tool axis (CL file, line 12)


def holes_mm() -> list[tuple[list[np.ndarray], list[np.ndarray]]]:
    """Per hole of cycles.cls: (points that must be exact stops, points that must be blended), mm."""
    drill = [
        # CYCLE/DRILL,RAPTO 3,FEDTO 10: feed to 10 below the point, retract to 3 above
        ([np.array([10.0, 10.0, 10.0]), np.array([10.0, 10.0, 23.0])], []),
        ([np.array([30.0, 10.0, 10.0]), np.array([30.0, 10.0, 23.0])], []),
    ]
    p, a = np.array([50.0, 10.0, 20.0]), AXIS_DEEP
    # CYCLE/DEEP,FEDTO 14,STEP 5,RAPTO 2: pecks to 5, 10, 14, back to the clearance 2 above between
    # them; going back down to the previous depth continues into the next peck (blended)
    deep = ([p - 5 * a, p + 2 * a, p - 10 * a, p + 2 * a, p - 14 * a, p + 2 * a], [p - 5 * a, p - 10 * a])
    # CYCLE/DRILL,8,...,4: depth 8, clearance 4 at (70, 10, 20), vertical
    last = ([np.array([70.0, 10.0, 12.0]), np.array([70.0, 10.0, 24.0])], [])
    return [*drill, deep, last]


@functools.cache
def drilling_plan(vendor: str) -> Plan:
    """cycles.cls optimised on the shipped cell of ``vendor`` (its warnings are not the point here)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return optimise(read_toolpath(CASES / "cycles.cls"), load_cell(default_cell_path(vendor)))


@pytest.mark.parametrize("target", ["krl", "rapid"])
def test_reversal_points_and_hole_bottoms_are_exact_stops(target: str) -> None:
    plan = drilling_plan("kuka" if target == "krl" else "abb")
    files = emit(plan, target, program="cycles")
    motions = (read_krl if target == "krl" else read_rapid)(files, "cycles")[0]
    (check_krl if target == "krl" else check_rapid)(plan, files, "cycles")  # exact flags, poses, order
    # the drilling motions (rapids are linear moves too, and the last motion stops anyway)
    drilling = [m for m in motions if m.kind in ("lin", "movel") and m.n > 0
                and plan.toolpath.kind[m.n - 1] == CYCLE]
    exact = [np.array(m.values[:3]) for m in drilling if not m.approx]
    blended = [np.array(m.values[:3]) for m in drilling if m.approx]
    want_exact = [p for stops, _ in holes_mm() for p in stops]
    want_blended = [p for _, goes_on in holes_mm() for p in goes_on]
    assert len(exact) == len(want_exact)
    for got, want in zip(exact, want_exact, strict=True):
        assert np.max(np.abs(got - want)) < 0.001  # exactly on the point, in mm
    assert len(blended) == len(want_blended)
    for got, want in zip(blended, want_blended, strict=True):
        assert np.max(np.abs(got - want)) < 0.001


def test_krl_drilling_moves_carry_no_c_dis_where_they_stop() -> None:
    plan = drilling_plan("kuka")
    text = emit(plan, "krl", program="cycles")["cycles.src"].decode("cp1252")
    cycle_n = {str(j + 1) for j in np.flatnonzero(plan.toolpath.kind == CYCLE).tolist()}
    lines = [ln for ln in text.split("\r\n") if ln.startswith("LIN ")
             and (note := re.search(r"; n=(\d+) ", ln)) and note.group(1) in cycle_n]
    assert sum(" C_DIS " in ln for ln in lines) == 2  # the two "back down" moves of the DEEP hole
    assert sum(" C_DIS " not in ln for ln in lines) == 12


@pytest.mark.parametrize("target", ["krl", "rapid"])
def test_the_exact_stops_are_the_readers_markers(target: str) -> None:
    """One owner: the emitters stop where ``ToolPath.stop`` says, not where they would guess from
    the geometry. A marker moved from a hole bottom to a rapid moves the exact stop with it."""
    plan = drilling_plan("kuka" if target == "krl" else "abb")
    tp = plan.toolpath
    stop = tp.stop.copy()
    bottom = int(np.flatnonzero(stop == STOP_BOTTOM)[0])
    rapid = int(np.flatnonzero((tp.kind == RAPID) & ~plan.joint_moves())[1])
    stop[bottom], stop[rapid] = 0, STOP_BOTTOM
    moved = dataclasses.replace(plan, toolpath=dataclasses.replace(tp, stop=stop))
    read = read_krl if target == "krl" else read_rapid
    before = {m.n: m.approx for m in read(emit(plan, target, program="cycles"), "cycles")[0] if m.n}
    after = {m.n: m.approx for m in read(emit(moved, target, program="cycles"), "cycles")[0] if m.n}
    assert before[bottom + 1] is False and after[bottom + 1] is True
    assert before[rapid + 1] is True and after[rapid + 1] is False
    assert {n for n in before if before[n] != after[n]} == {bottom + 1, rapid + 1}


@functools.cache
def case_plan(name: str, vendor: str) -> Plan:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return optimise(read_toolpath(CASES / f"{name}.cls"), load_cell(default_cell_path(vendor)))


@pytest.mark.parametrize("target", ["krl", "rapid"])
@pytest.mark.parametrize(
    ("name", "line", "bottom_mm", "seconds"),
    [
        # NX: CYCLE/DRILL,RAPTO,2,FEDTO,-8,RTRCTO,10,DWELL,0.5 at GOTO/20,0,0: bottom 8 below it
        ("cycles_nx", 12, (20.0, 0.0, -8.0), 0.5),
        # SolidWorks: CYCLE/DEEP2,DEPTH,9,...,DWELL,0.25 at GOTO/0,10,0: the last peck reaches 9 below
        ("cycles_other", 8, (0.0, 10.0, -9.0), 0.25),
    ],
)
def test_a_dwell_at_the_hole_bottom_waits_there_after_an_exact_stop(
    target: str, name: str, line: int, bottom_mm: tuple[float, float, float], seconds: float
) -> None:
    """KRL ``WAIT SEC`` (an advance-run stop) and RAPID ``WaitTime \\InPos`` (the time counts from
    the standstill) right after the motion to the hole bottom, which ends exactly there."""
    plan = case_plan(name, "kuka" if target == "krl" else "abb")
    files = emit(plan, target, program=name)
    motions = (check_krl if target == "krl" else check_rapid)(plan, files, name)  # dwell of every motion
    (dwelling,) = [m for m in motions if m.dwell]
    assert (dwelling.line, dwelling.dwell, dwelling.approx) == (line, seconds, False)
    assert np.max(np.abs(np.array(dwelling.values[:3]) - bottom_mm)) < 0.001
    text = files[f"{name}.src" if target == "krl" else f"{name}.mod"].decode("latin-1")
    wait = f"WAIT SEC {seconds:.3f} ; dwell (CL line {line})" if target == "krl" else \
        f"    WaitTime \\InPos, {seconds:.3f}; ! dwell (CL line {line})"
    assert text.count(wait) == 1


def test_a_dwell_comes_after_the_spline_block_that_stops_at_the_hole_bottom() -> None:
    plan = case_plan("cycles_nx", "kuka")
    files = emit(plan, "krl", program="cycles_nx", krl_motion="spline")
    motions = check_krl(plan, files, "cycles_nx")  # read_krl refuses a WAIT SEC inside a block
    assert [m.dwell for m in motions if m.dwell] == [0.5]
    lines = files["cycles_nx.src"].decode("cp1252").split("\r\n")
    at = next(i for i, ln in enumerate(lines) if ln.startswith("WAIT SEC"))
    assert lines[at - 1] == "ENDSPLINE"  # no C_SPL: the block ends at a standstill


def test_the_joints_table_says_it_has_no_dwells() -> None:
    rendered = render(case_plan("cycles_nx", "kuka"), "joints")
    assert rendered.warnings == (
        "the joints table has no column for dwells: 1 dwell is not written (first: motion 6, CL line 12, "
        "0.500 s)",
    )


def test_the_dwell_counts_in_the_cycle_time() -> None:
    ct = case_plan("cycles_nx", "kuka").motion["cycle_time_s"]
    assert ct["dwell"] == 0.5
    parts = ct["cutting"] + ct["rapid"] + ct["added"] + ct["dwell"]
    assert ct["total"] == pytest.approx(parts, abs=0.02)  # each rounded to 0.01 s
