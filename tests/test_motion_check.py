"""The motion checker: the program's moves simulated as the controller executes them.

Its interpolation is checked against independent references (Pinocchio's forward kinematics on our
URDF for the joint moves, scipy's Slerp for the linear moves), and it must refuse a hand-made
program whose joint move sweeps the tool through the part, and the old programs of the issue
(a PTP at every rapid).
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation, Slerp

from postproc.cl.reader import read_toolpath
from postproc.errors import UnsafeMotionError
from postproc.motion import check as C
from postproc.motion import keepout as KO
from postproc.motion import sample as S
from postproc.optimise.plan import Plan
from postproc.optimise.search import optimise
from postproc.robot import kinematics
from postproc.robot.cell import load_cell

ROOT = Path(__file__).resolve().parents[1]
KUKA_CELL = ROOT / "samples" / "cells" / "kr500_spindle.toml"


def _cell(path: Path = KUKA_CELL):  # type: ignore[no-untyped-def]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_cell(path)


@pytest.fixture(scope="module")
def raster_plan() -> Plan:
    return optimise(read_toolpath(ROOT / "tests" / "cases" / "emit_raster.cls"), _cell())


def test_joint_move_samples_are_joint_linear_and_their_tips_are_pinocchios() -> None:
    cell = _cell()
    robot = cell.robot
    rng = np.random.default_rng(3)
    q_a = rng.uniform(robot.q_min, robot.q_max, (5, 6)) * 0.5
    q_b = rng.uniform(robot.q_min, robot.q_max, (5, 6)) * 0.5
    body, _ = KO.body_points(cell.flange_T_tcp, cell.clearance)
    reach = np.array([4.0, 3.0, 2.0, 1.0, 1.0, 1.0])
    smp = S.fractions(S.ptp_pieces(q_a, q_b, reach))
    q = S.ptp_axes(q_a, q_b, smp)
    # synchronised: every axis is the same fraction of its way at every sample
    frac = (q - q_a[smp.move]) / (q_b - q_a)[smp.move]
    assert np.allclose(frac, smp.s[:, None], atol=1e-12)
    # the tool tips the checker measures are Pinocchio's forward kinematics of those axis values
    plan_like = dataclasses.make_dataclass("P", [("cell", object)])(cell)
    ko = KO.KeepOut("plane", np.full(3, -np.inf), np.array([np.inf, np.inf, -10.0]), "test")
    clr, tips = C._clearance(plan_like, ko, q, body, np.zeros(len(body)), np.linalg.inv(cell.base_T_wobj))  # type: ignore[arg-type]
    assert robot.urdf is not None
    model = pin.buildModelFromUrdf(str(robot.urdf))
    data = model.createData()
    flange = model.getFrameId("flange")
    pick = rng.choice(q.shape[0], 400, replace=False)
    for k in pick.tolist():
        pin.forwardKinematics(model, data, q[k])
        pin.updateFramePlacements(model, data)
        tip = data.oMf[flange].homogeneous @ cell.flange_T_tcp[:, 3]
        assert np.abs(tips[k] - tip[:3]).max() < 1e-9
    # no checked point moves more than 1 mm between samples (the tip here)
    step = np.linalg.norm(np.diff(tips, axis=0), axis=1)
    same = smp.move[1:] == smp.move[:-1]
    assert step[same].max() <= S.SPACING + 1e-12
    assert np.all(clr > 0)  # a plane 10 m below the part frame is never reached


def test_linear_move_samples_are_a_straight_line_and_a_slerp() -> None:
    rng = np.random.default_rng(5)
    Ra, Rb = Rotation.random(2, random_state=7).as_matrix()
    Ta, Tb = np.eye(4), np.eye(4)
    Ta[:3, :3], Tb[:3, :3] = Ra, Rb
    Ta[:3, 3], Tb[:3, 3] = rng.normal(size=3), rng.normal(size=3)
    smp = S.fractions(S.lin_pieces(Ta[None], Tb[None]))
    T = S.lin_poses(Ta[None], Tb[None], smp)
    ref = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([Ra, Rb])))(smp.s).as_matrix()
    assert np.abs(T[:, :3, :3] - ref).max() < 1e-9
    line = Ta[:3, 3] + smp.s[:, None] * (Tb[:3, 3] - Ta[:3, 3])
    assert np.abs(T[:, :3, 3] - line).max() < 1e-12
    assert np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1).max() <= S.SPACING + 1e-12
    assert S.rotation_angle(T[:-1, :3, :3], T[1:, :3, :3]).max() <= S.MAX_ANGLE + 1e-12


def test_the_box_distance_is_signed_and_the_plane_is_a_half_space() -> None:
    box = KO.KeepOut("box", np.zeros(3), np.ones(3), "test")
    p = np.array([[0.5, 0.5, 0.9], [0.5, 0.5, 1.5], [2.0, 2.0, 0.5], [0.5, -0.25, 0.5]])
    assert np.allclose(box.signed_distance(p), [-0.1, 0.5, np.sqrt(2.0), 0.25])
    plane = KO.KeepOut("plane", np.full(3, -np.inf), np.array([np.inf, np.inf, 0.2]), "test")
    assert np.allclose(plane.signed_distance(p), [0.7, 1.3, 0.3, 0.3])


def test_a_planned_program_passes_and_reports_its_figures(raster_plan: Plan) -> None:
    result = C.check(raster_plan)
    assert result.ok, result.violations
    assert raster_plan.motion["violations"] == 0
    lin = np.isfinite(result.deviation)
    assert lin.any() and np.all(result.deviation[lin] <= result.tolerance[lin])
    jm = np.isfinite(result.clearance)
    assert jm.any() and np.all(result.clearance[jm] >= 0.0)
    s = result.summary(raster_plan)
    assert s["max_deviation_mm"] <= 0.1 and s["min_clearance_mm"] >= 0.0
    assert raster_plan.motion["cycle_time_s"]["total"] > raster_plan.motion["cycle_time_s"]["cutting"] > 0


def _reoriented(plan: Plan, j: int, turn: float) -> Plan:
    """``plan`` with CL motion j programmed as a joint move to the same tool tip, γ turned by ``turn``."""
    cell = plan.cell
    g = plan.gamma[j] + turn
    R0 = plan.mcs_R_tcp[j] @ np.array([[np.cos(-plan.gamma[j]), -np.sin(-plan.gamma[j]), 0],
                                        [np.sin(-plan.gamma[j]), np.cos(-plan.gamma[j]), 0], [0, 0, 1]])
    R = R0 @ np.array([[np.cos(g), -np.sin(g), 0], [np.sin(g), np.cos(g), 0], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, plan.toolpath.xyz[j]
    F = plan.base_T_mcs[int(plan.toolpath.op[j])] @ T @ np.linalg.inv(cell.flange_T_tcp)
    sol = kinematics.ik(cell.robot, F[None])[0]
    q = sol[int(plan.branch[j])]
    assert np.all(np.isfinite(q))
    q = kinematics.nearest_twin(cell.robot, q, plan.q[j])
    qs = plan.q.copy()
    qs[j] = q
    jm = plan.joint_moves().copy()
    jm[j] = True
    gam = plan.gamma.copy()
    gam[j] = g
    Rs = plan.mcs_R_tcp.copy()
    Rs[j] = R
    return dataclasses.replace(plan, q=qs, joint_move=jm, gamma=gam, mcs_R_tcp=Rs)


def test_a_hand_made_joint_move_through_the_part_is_refused(raster_plan: Plan) -> None:
    tp = raster_plan.toolpath
    cut = np.flatnonzero(tp.kind == 1)  # a feed motion in the middle of a pass
    j = int(cut[len(cut) // 2])
    bad = _reoriented(raster_plan, j, np.deg2rad(150.0))
    result = C.check(bad)
    assert not result.ok
    text = " ".join(result.violations)
    assert f"motion {j + 1} (line {int(tp.line[j])})" in text
    assert "leaves the CL path by" in text and "enters the keep-out volume by" in text
    k = int(np.flatnonzero(result.moves.cl == j)[0])
    assert result.deviation[k] > 0.01 and result.clearance[k] < 0.0
    with pytest.raises(UnsafeMotionError, match=f"motion {j + 1} \\(line {int(tp.line[j])}\\)"):
        C.require_safe(bad, result)


def test_the_old_program_with_a_ptp_at_every_rapid_is_refused() -> None:
    tp = read_toolpath(ROOT / "samples" / "nx_3plus2.cls")
    plan = optimise(tp, _cell())
    # the programs: a joint move at every rapid, from wherever the previous point left it,
    # to axis values of another γ (here: the plan's own, turned by 90° at the rapid ends)
    rapid = np.flatnonzero(np.isin(tp.kind, [0]))[1:]
    old = plan
    for j in rapid.tolist():
        try:
            old = _reoriented(old, j, np.deg2rad(90.0))
        except AssertionError:
            continue
    result = C.check(old)
    assert not result.ok
    assert any("keep-out" in v or "leaves the CL path" in v for v in result.violations)


def test_a_linear_move_that_would_arrive_with_other_axis_values_is_refused(raster_plan: Plan) -> None:
    j = len(raster_plan) // 2
    q = raster_plan.q.copy()
    q[j, 5] += 2 * np.pi  # A6 a whole turn off: the controller's LIN cannot get there
    result = C.check(dataclasses.replace(raster_plan, q=q))
    assert any(f"motion {j + 1}" in v and "arrives with A6" in v for v in result.violations)


def test_a_long_rapid_through_the_wrist_singularity_is_refused_though_its_ends_are_fine(
    raster_plan: Plan,
) -> None:
    plan = raster_plan
    cell = plan.cell
    robot = cell.robot
    # two poses on either side of the wrist singularity (A5 = ±25°, all else equal): at both ends
    # the wrist is 25° away from it, the straight line between them passes through A5 = 0
    qa = np.deg2rad([0.0, -60.0, 90.0, 40.0, 25.0, 0.0])
    qb = np.deg2rad([0.0, -60.0, 90.0, 40.0, -25.0, 0.0])
    j = len(plan) // 2
    tp = plan.toolpath
    xyz, axis, R, q = tp.xyz.copy(), tp.axis.copy(), plan.mcs_R_tcp.copy(), plan.q.copy()
    mcs_T_base = np.linalg.inv(plan.base_T_mcs[int(tp.op[j])])
    for k, qk in ((j - 1, qa), (j, qb)):
        T = mcs_T_base @ kinematics.fk(robot, qk[None])[0] @ cell.flange_T_tcp
        xyz[k], R[k], axis[k], q[k] = T[:3, 3], T[:3, :3], -T[:3, 2], qk
    bad = dataclasses.replace(plan, toolpath=dataclasses.replace(tp, xyz=xyz, axis=axis), mcs_R_tcp=R, q=q)
    wrist, _, _ = kinematics.singularity_measures(robot, np.stack([qa, qb]))
    assert np.all(wrist > np.deg2rad(20.0))
    result = C.check(bad)
    assert any(v.startswith(f"motion {j + 1} ") and "wrist singularity" in v for v in result.violations), (
        result.violations
    )


def test_the_linear_moves_checked_in_small_chunks_give_the_same_result(
    raster_plan: Plan, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The check samples the linear moves chunk by chunk (bounded memory on long paths); the
    chunks must not change a figure or a finding, also where moves are refused."""
    j = len(raster_plan) // 2
    q = raster_plan.q.copy()
    q[j, 5] += 2 * np.pi  # an arrival finding
    bad = _reoriented(dataclasses.replace(raster_plan, q=q), j + 7, np.deg2rad(150.0))
    whole = C.check(bad)
    monkeypatch.setattr(C, "LIN_CHUNK", 5)
    chunked = C.check(bad)
    assert not whole.ok and whole.violations == chunked.violations
    assert whole.reasons == chunked.reasons and whole.samples == chunked.samples
    np.testing.assert_array_equal(whole.deviation, chunked.deviation)
    np.testing.assert_array_equal(whole.clearance, chunked.clearance)


@pytest.fixture(scope="module")
def ops_plan() -> Plan:  # three operations and a tool change: transitions inside the program
    return optimise(read_toolpath(ROOT / "samples" / "nx_3plus2.cls"), _cell())


@pytest.mark.parametrize("which", ["all", "one"])
def test_the_added_moves_checked_on_their_own_table_give_the_figures_of_the_whole_table(
    ops_plan: Plan, monkeypatch: pytest.MonkeyPatch, which: str
) -> None:
    """The planner's rounds check the added moves only, on a table of the transitions and their
    neighbours (``moves_around``, bounded by the transitions, not the path): every checked move
    must get the figures, the findings and the messages it gets on the whole program's table,
    also where a move after a transition is refused."""
    trans = [t for t in ops_plan.transitions if 0 < t.before < len(ops_plan)]
    assert len(trans) >= 2
    # a joint move of a transition beyond the axis ranges, and the linear move after one arriving
    # with other axis values than the plan's
    t = trans[1]
    k = next(i for i, m in enumerate(t.moves) if m.joint)
    q = t.moves[k].q.copy()
    q[0] = ops_plan.cell.robot.q_max[0] + 0.5
    moves = tuple(dataclasses.replace(m, q=q) if i == k else m for i, m in enumerate(t.moves))
    j = trans[0].before
    qs = ops_plan.q.copy()
    qs[j, 5] += 2 * np.pi
    bad = dataclasses.replace(
        ops_plan, q=qs,
        transitions=tuple(dataclasses.replace(x, moves=moves) if x is t else x for x in ops_plan.transitions),
    )
    befores = None if which == "all" else {j, t.before}
    small = C.check(bad, added_only=True, befores=befores)
    assert len(small.moves) < len(C.moves(bad)) // 2
    monkeypatch.setattr(C, "moves_around", lambda plan, befores=None: C.moves(plan))
    whole = C.check(bad, added_only=True, befores=befores)

    def keyed(res: C.MotionCheck) -> dict[tuple[int, int, int], tuple[object, ...]]:
        mv = res.moves

        def num(x: float) -> float | None:  # NaN (not measured) compares equal to NaN here
            return None if np.isnan(x) else float(x)

        return {
            (int(mv.transition[k]), int(mv.step[k]), int(mv.cl[k])): (
                num(res.deviation[k]), num(res.clearance[k]), float(res.tolerance[k]), res.reason_of(k),
            )
            for k in range(len(mv))
            if np.isfinite(res.deviation[k]) or np.isfinite(res.clearance[k]) or k in res.reasons
        }

    got, want = keyed(small), keyed(whole)
    assert want and got == want
    assert not whole.ok and small.violations == whole.violations and small.samples == whole.samples
    assert any(int(small.moves.cl[i]) == j for i in small.flagged)
    assert any(int(small.moves.transition[i]) == ops_plan.transitions.index(t) for i in small.flagged)
