"""End-to-end behaviour of ``optimise`` on tool paths built in code."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import make_cell

from postproc.cl.toolpath import FEED, RAPID, Event, Operation, ToolPath
from postproc.errors import UnreachableError
from postproc.optimise import frames
from postproc.optimise.plan import Reason
from postproc.optimise.search import optimise
from postproc.robot import kinematics as K
from postproc.robot.model import Constraints


def wavy_path(n=120, ops=1, rapid_every=0, feed=2.0 / 60, wobj_T_mcs=None) -> ToolPath:
    t = np.linspace(0, 1, n)
    xyz = np.stack([0.3 * t, 0.1 + 0.05 * np.sin(4 * np.pi * t), 0.04 + 0.02 * np.cos(3 * np.pi * t)], 1)
    tilt = np.deg2rad(20 + 15 * np.sin(3 * np.pi * t))
    az = 2 * np.pi * t
    axis = np.stack([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)], 1)
    kind = np.full(n, FEED, np.int8)
    kind[0] = RAPID
    if rapid_every:
        kind[::rapid_every] = RAPID
    op = (np.arange(n) * ops // n).astype(np.int32)
    mcs = np.eye(4) if wobj_T_mcs is None else wobj_T_mcs
    operations = tuple(Operation(f"op{i}", "t", mcs, 1 + i) for i in range(ops))
    fr = np.where(kind == RAPID, np.nan, feed)
    return ToolPath(
        source="wavy.cls",
        xyz=xyz,
        axis=axis,
        line=np.arange(n, dtype=np.int64) * 2 + 10,
        kind=kind,
        feed=fr,
        op=op,
        operations=operations,
    )


@pytest.fixture(scope="module")
def plan_sum():
    return optimise(wavy_path(), make_cell())


def test_plan_poses_reproduce_every_cl_point_and_tool_axis(plan_sum):
    plan = plan_sum
    tp = plan.toolpath
    T = K.fk_tcp(plan.cell.robot, plan.q, plan.cell.flange_T_tcp)
    bTm = plan.base_T_mcs[tp.op]
    p = np.einsum("nij,nj->ni", bTm[:, :3, :3], tp.xyz) + bTm[:, :3, 3]
    np.testing.assert_allclose(T[:, :3, 3], p, atol=1e-9)
    np.testing.assert_allclose(T[:, :3, 2], -np.einsum("nij,nj->ni", bTm[:, :3, :3], tp.axis), atol=1e-9)
    np.testing.assert_allclose(plan.mcs_R_tcp[:, :, 2], -tp.axis, atol=1e-12)
    # the tool frame at γ: x_ref rotated by γ about z
    np.testing.assert_allclose(
        np.sum(plan.mcs_R_tcp[:, :, 0] * plan.x_ref, axis=1), np.cos(plan.gamma), atol=1e-9
    )


def test_plan_respects_limits_singularities_and_joint_speeds(plan_sum):
    plan = plan_sum
    c = plan.cell.constraints
    r = plan.cell.robot
    assert K.within_limits(r, plan.q, c.limit_margin - 1e-9).all()
    wrist, shoulder, elbow = K.singularity_measures(r, plan.q)
    assert (
        (wrist >= c.theta5_min).all() and (shoulder >= c.shoulder_min).all() and (elbow >= c.elbow_min).all()
    )
    tp = plan.toolpath
    dt = np.linalg.norm(np.diff(tp.xyz, axis=0), axis=1) / tp.feed[1:]
    same = plan.segment[1:] == plan.segment[:-1]
    step = np.abs(np.diff(plan.q, axis=0))[same]
    allowed = (dt[same, None] * r.qd_max * c.joint_speed_fraction) + 1e-9
    # Δt has a floor for reorientation; the speed limit can only be looser than |Δp|/feed
    turn = np.arccos(np.clip(np.sum(tp.axis[1:] * tp.axis[:-1], axis=1), -1, 1))[same]
    allowed = np.maximum(allowed, (turn / (np.pi / 2))[:, None] * r.qd_max * c.joint_speed_fraction + 1e-9)
    assert (step <= allowed).all()
    dg = np.abs((np.diff(plan.gamma) + np.pi) % (2 * np.pi) - np.pi)[same]
    assert (dg <= c.dgamma_max + 1e-9).all()
    assert len(set(plan.branch.tolist())) == 1


def test_plan_kappa_is_the_reported_index_and_beats_every_baseline(plan_sum):
    plan = plan_sum
    assert plan.kappa.shape == (len(plan),) and np.all(plan.kappa > 0)
    for name in ("greedy", "constant", "min_motion"):
        b = plan.baselines[name]
        assert b.feasible.all(), name
        assert plan.kappa.sum() >= b.kappa.sum() - 1e-3 * len(plan), name
    # the γ map holds the chosen γ's κ (float32 search value vs exact LAPACK value)
    cols = np.searchsorted(plan.gamma_grid, plan.gamma - 1e-12)
    np.testing.assert_allclose(plan.gamma_map.kappa[np.arange(len(plan)), cols], plan.kappa, rtol=1e-5)
    assert (plan.gamma_map.reason[np.arange(len(plan)), cols] == Reason.FEASIBLE).all()
    # deflection: 500 N in the weakest direction is between 1/κ_max and far beyond
    assert np.all(plan.deflection > 0) and np.all(plan.deflection < 5e-3)
    for stage in ("ik", "jacobian", "index", "dp"):
        assert plan.stage_seconds[stage] >= 0


def test_maxmin_raises_the_worst_point_to_at_least_every_baseline():
    plan = optimise(wavy_path(), make_cell(), objective="maxmin")
    assert plan.objective == "maxmin"
    for b in plan.baselines.values():
        assert plan.kappa.min() >= np.nanmin(b.kappa) - 1e-6
    plan_sum = optimise(wavy_path(), make_cell(), objective="sum")
    assert plan.kappa.min() >= plan_sum.kappa.min() - 1e-6


def test_hard_breaks_are_operations_and_tool_changes_and_reconfiguration_points_end_rapid_runs():
    tp = wavy_path(n=40, ops=2, rapid_every=13)
    tp = dataclasses.replace(tp, events=(Event("tool_change", "LOAD/TOOL,2", 30, 7, {"tool": 2}),))
    seg = frames.segments(tp)
    starts = np.flatnonzero(np.r_[True, seg[1:] != seg[:-1]]).tolist()
    assert starts == [0, 7, 20]  # rapids no longer start a segment: they are linear moves
    rapid = np.flatnonzero(tp.kind == RAPID).tolist()
    cand = frames.reconfiguration_candidates(tp).tolist()
    assert cand == [j for j in rapid if 0 < j < 39 and j + 1 not in (7, 20) and j not in (7, 20)]


def test_gamma_may_jump_only_at_reconfiguration_points_and_joint_steps_are_marked_in_the_map():
    plan = optimise(wavy_path(n=90, rapid_every=30), make_cell())
    recon = [t.before - 1 for t in plan.transitions if t.reason == "reconfigure"]
    assert set(recon) <= {30, 60}
    starts = plan.segment_starts().tolist()
    assert set(starts) <= {0, 31, 61} and starts[0] == 0
    # everywhere else γ moves by at most Δγ_max between neighbours, rapids included
    dg = np.abs((np.diff(plan.gamma) + np.pi) % (2 * np.pi) - np.pi)
    free = np.zeros(dg.size, dtype=bool)
    free[recon] = True
    assert np.all(dg[~free] <= plan.cell.constraints.dgamma_max + 1e-9)
    assert set(np.unique(plan.gamma_map.reason).tolist()) <= {0, 2, 3, 4, 5, 6}
    # joint-step cells are feasible poses that the programme cannot reach
    js = plan.gamma_map.reason == Reason.JOINT_STEP
    assert np.isfinite(plan.gamma_map.kappa[js]).all()


def test_unreachable_path_is_refused_with_points_lines_and_reasons():
    bw = np.eye(4)
    bw[:3, 3] = [4.5, 0.0, 0.3]  # beyond the 2.8 m reach
    with pytest.raises(UnreachableError) as err:
        optimise(wavy_path(n=20), make_cell(base_T_wobj=bw))
    msg = str(err.value)
    assert msg.startswith(
        "wavy.cls: 20 points infeasible; first: point 1 (line 10): out of reach for every γ"
    )
    assert err.value.total == 20 and err.value.points[1].line == 12


def test_joint_speed_too_slow_is_reported_as_joint_step():
    slow = Constraints(joint_speed_fraction=1e-4, dgamma_max=np.deg2rad(5))
    with pytest.raises(UnreachableError, match="joint step"):
        optimise(wavy_path(n=30, feed=0.5), make_cell(constraints=slow))


def test_tool_axis_collinear_with_a6_gives_the_warning():
    ft = np.eye(4)
    ft[2, 3] = 0.3
    plan = optimise(wavy_path(n=30, feed=0.002), make_cell(flange_T_tcp=ft))
    assert any("collinear with A6" in w for w in plan.warnings)
    # and indeed κ does not depend on γ there
    row = plan.gamma_map.kappa[5][np.isfinite(plan.gamma_map.kappa[5])]
    assert row.size > 10 and np.ptp(row) <= 1e-5 * row.max()


def test_mcs_is_applied_per_operation():
    mcs = np.eye(4)
    mcs[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    mcs[:3, 3] = [0.3, 0.0, 0.0]
    plan = optimise(wavy_path(n=40, wobj_T_mcs=mcs), make_cell())
    np.testing.assert_allclose(plan.base_T_mcs[0], plan.cell.base_T_wobj @ mcs)
    T = K.fk_tcp(plan.cell.robot, plan.q, plan.cell.flange_T_tcp)
    p = (plan.base_T_mcs[0] @ np.c_[plan.toolpath.xyz, np.ones(40)].T).T[:, :3]
    np.testing.assert_allclose(T[:, :3, 3], p, atol=1e-9)


def test_progress_is_reported_per_stage():
    calls = []
    optimise(wavy_path(n=50), make_cell(), progress=lambda s, d, t: calls.append((s, d, t)))
    stages = {s for s, _, _ in calls}
    assert {"evaluate", "optimise", "baselines"} <= stages
    last = {s: (d, t) for s, d, t in calls}
    assert all(d == t for d, t in last.values())


def test_vertical_tool_axis_keeps_gamma_reference_continuous():
    n = 50
    z = np.tile([0.0, 0.0, -1.0], (n, 1))
    z[25:] = [np.sin(0.01), 0.0, -np.cos(0.01)]
    x = frames.transported_x_ref(z, np.zeros(n, dtype=np.int32))
    assert np.max(np.linalg.norm(np.diff(x, axis=0), axis=1)) < 0.02
    np.testing.assert_allclose(np.sum(x * z, axis=1), 0, atol=1e-12)


def _bench_module():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "bench" / "bench_optimise.py"
    spec = importlib.util.spec_from_file_location("bench_optimise", path)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_wide_joint_that_would_wind_up_is_kept_within_one_turn():
    """A zigzag without retracts whose lead angle flips at every pass: the modulo-2π programme
    lets A4 wind beyond ±350°; the optimiser re-solves the segment with a seam and warns."""
    bench = _bench_module()
    tp = bench.make_path(600)
    kind = np.full(len(tp), FEED, np.int8)
    kind[0] = RAPID
    tp = dataclasses.replace(tp, kind=kind, feed=np.where(kind == RAPID, np.nan, 2.0 / 60))
    plan = optimise(tp, make_cell())
    assert any("A4 kept within one turn" in w for w in plan.warnings)
    c = plan.cell.constraints
    assert K.within_limits(plan.cell.robot, plan.q, c.limit_margin - 1e-9).all()
    assert np.abs(np.diff(plan.q, axis=0)).max() < np.pi  # no whole-turn jumps anywhere


def test_a_segments_wind_up_is_found_once_per_path_and_again_for_another(monkeypatch):
    """The rounds take every segment's final path again, most of them unchanged: ``windup`` keeps
    its answer per problem, segment, branch and path, the same as computed afresh, and computes
    again for another path (also one with the same indices in another integer type: the same)."""
    from postproc.optimise import turns
    from postproc.optimise.problem import build_problem

    problem = build_problem(_windup_path(), make_cell())
    plan = optimise(_windup_path(), make_cell())
    lo, hi = 0, len(plan.gamma)
    step = problem.grid[1] - problem.grid[0]
    pth = np.rint((np.asarray(plan.gamma) - problem.grid[0]) / step).astype(np.int64) % problem.M
    b = int(plan.branch[0])
    calls = []
    real = turns._windup
    monkeypatch.setattr(turns, "_windup", lambda *a: calls.append(a[1:4]) or real(*a))
    first = turns.windup(problem, lo, hi, b, pth)
    assert first == real(problem, lo, hi, b, pth) and calls == [(lo, hi, b)]
    assert turns.windup(problem, lo, hi, b, pth.astype(np.int16)) == first and len(calls) == 1
    other = pth.copy()
    other[hi // 2] = (other[hi // 2] + 1) % problem.M
    assert turns.windup(problem, lo, hi, b, other) == real(problem, lo, hi, b, other) and len(calls) == 2
    assert turns.windup(build_problem(_windup_path(), make_cell()), lo, hi, b, pth) == first
    assert len(calls) == 3, "another problem: computed again"


def test_flipped_wrist_shares_masks_only_where_they_are_equal():
    """The optimiser copies the no-flip branch's transition masks to the flipped twin; compare
    with masks computed from the flipped joint values themselves."""
    from postproc.optimise import dp
    from postproc.optimise.evaluate import evaluate
    from postproc.optimise.problem import build_problem

    problem = build_problem(wavy_path(n=40), make_cell())
    store = evaluate(problem)
    q, _ = problem.ik(0, 40)
    for arm in range(4):
        b = 2 * arm + 1
        if np.isnan(store.kappa(b)).all():
            continue
        prev = np.concatenate([q[b, :, :1], q[b, :, :-1]], axis=1)
        own = dp.step_masks(prev, q[b], problem.lim[:40], problem.kp.wide, problem.D)
        feas = ~np.isnan(store.kappa(b))
        both = feas & np.roll(feas, 1, axis=0)
        np.testing.assert_array_equal(own[1:][both[1:]], store.masks(b, 1, 40)[both[1:]])


@pytest.mark.parametrize("index", ["tcp", "guo", "axial", "feed", "normal", "force", "direction"])
def test_every_index_can_be_optimised_and_is_reported_at_the_planned_pose(index):
    from postproc.optimise import stiffness as S
    from postproc.robot.model import IndexParams

    params = IndexParams(direction=np.array([0.0, 1.0, 0.0]), force=np.array([300.0, 0.0, -150.0]))
    plan = optimise(wavy_path(n=40), make_cell(stiffness_index=params), index=index, gamma_step=np.deg2rad(2))
    assert plan.index == index and plan.gamma_grid.size == 180
    J = K.jacobian(plan.cell.robot, plan.q, plan.cell.flange_T_tcp)
    T = K.fk_tcp(plan.cell.robot, plan.q, plan.cell.flange_T_tcp)
    if index in ("tcp", "guo", "axial", "force", "direction"):
        u = T[:, :3, :3] @ params.direction if index == "direction" else None
        ref = S.stiffness_index(
            index, J, plan.cell.stiffness, tool_R=T[:, :3, :3], u_base=u, force_tool=params.force
        )
        np.testing.assert_allclose(plan.kappa, ref, rtol=1e-9)
    # the optimum beats the best constant γ on the same index
    assert plan.kappa.sum() >= plan.baselines["constant"].kappa.sum() - 1e-3 * len(plan)


def test_index_needing_a_vector_without_one_is_a_cell_error():
    from postproc.errors import CellError

    with pytest.raises(CellError, match="direction"):
        optimise(wavy_path(n=10), make_cell(), index="direction")


def test_gamma_step_that_does_not_divide_a_turn_is_adjusted_with_a_warning():
    plan = optimise(wavy_path(n=20), make_cell(), gamma_step=np.deg2rad(7.0))
    assert plan.gamma_grid.size == 51
    assert any("does not divide 360" in w for w in plan.warnings)


def test_whole_path_optimum_equals_brute_force_on_a_coarse_grid():
    """Integration of the exact programme: on a 4-point path with a 30° grid, enumerate every γ
    sequence on the plan's branch with the optimiser's own feasibility and joint-step rules."""
    import itertools

    from postproc.optimise.choose import PENALTY
    from postproc.optimise.evaluate import evaluate
    from postproc.optimise.problem import build_problem

    cell = make_cell(constraints=Constraints(dgamma_max=np.deg2rad(60.0)))
    tp = wavy_path(n=4, feed=0.3 / 60)
    plan = optimise(tp, cell, gamma_step=np.deg2rad(30.0))
    problem = build_problem(tp, cell, gamma_step=np.deg2rad(30.0))
    store = evaluate(problem)
    b = int(plan.branch[0])
    kap = store.kappa(b)
    masks = store.masks(b)
    M, D = problem.M, problem.D

    pen = PENALTY * store.kappa_scale()

    def score(seq):
        moves = sum(abs((seq[j - 1] - seq[j] + M // 2) % M - M // 2) for j in range(1, 4))
        return float(sum(kap[j, g] for j, g in enumerate(seq))) - pen * moves

    best = -np.inf
    for seq in itertools.product(range(M), repeat=4):
        if any(np.isnan(kap[j, g]) for j, g in enumerate(seq)):
            continue
        ok = True
        for j in range(1, 4):
            shift = (seq[j - 1] - seq[j] + M // 2) % M - M // 2
            if abs(shift) > D or not (int(masks[j, seq[j]]) >> (shift + D)) & 1:
                ok = False
                break
        if ok:
            best = max(best, score(seq))
    cols = np.round((plan.gamma - plan.gamma_grid[0]) / (2 * np.pi / M)).astype(int) % M
    assert np.isfinite(best)
    assert score(tuple(cols)) == pytest.approx(best, abs=1e-6 * abs(best))


def test_branch_change_between_segments_only_when_allowed():
    tp = wavy_path(n=60, rapid_every=20)
    fixed = optimise(tp, make_cell())
    assert len(set(fixed.branch.tolist())) == 1
    free = optimise(tp, make_cell(constraints=Constraints(allow_branch_change=True)))
    for s in np.unique(free.segment):
        assert len(set(free.branch[free.segment == s].tolist())) == 1
    # freedom can only help the objective
    assert free.kappa.sum() >= fixed.kappa.sum() - 1e-3 * len(tp)
    assert (K.branch_index(free.cell.robot, free.q) == free.branch).all()


def test_min_motion_baseline_is_the_same_with_and_without_the_joint_value_cache(monkeypatch):
    from postproc.optimise import store

    tp = wavy_path(n=70, rapid_every=35)
    cached = optimise(tp, make_cell())
    monkeypatch.setattr(store, "Q_CACHE_BYTES", 0)
    fresh = optimise(tp, make_cell())
    np.testing.assert_array_equal(cached.baselines["min_motion"].gamma, fresh.baselines["min_motion"].gamma)
    np.testing.assert_array_equal(cached.gamma, fresh.gamma)


def test_joint_limits_are_named_with_the_joint_and_the_margin():
    bw = np.eye(4)
    bw[:3, 3] = [0.9, 0.0, -0.8]  # far below the shoulder: A2 cannot reach down
    with pytest.raises(UnreachableError) as err:
        optimise(wavy_path(n=12), make_cell(base_T_wobj=bw))
    assert "point 1 (line 10): joint A2 beyond its limit (margin 2.0°) for every γ" in str(err.value)
    assert err.value.total == 12 and len(err.value.points) == 12


def test_an_empty_tool_path_gives_an_empty_plan_with_a_warning():
    tp = wavy_path(n=4)
    empty = dataclasses.replace(
        tp,
        xyz=tp.xyz[:0],
        axis=tp.axis[:0],
        line=tp.line[:0],
        kind=tp.kind[:0],
        feed=tp.feed[:0],
        op=tp.op[:0],
    )
    plan = optimise(empty, make_cell())
    assert len(plan) == 0 and plan.gamma_map.kappa.shape == (0, 360)
    assert any("no motions" in w for w in plan.warnings)


def test_a_single_point_segment_is_planned():
    plan = optimise(wavy_path(n=1), make_cell())
    assert len(plan) == 1 and np.isfinite(plan.kappa[0])
    assert plan.kappa[0] == pytest.approx(np.nanmax(plan.gamma_map.kappa[0]), rel=1e-5)


def test_wind_up_repair_also_works_for_the_maxmin_objective():
    bench = _bench_module()
    tp = bench.make_path(600)
    kind = np.full(len(tp), FEED, np.int8)
    kind[0] = RAPID
    tp = dataclasses.replace(tp, kind=kind, feed=np.where(kind == RAPID, np.nan, 2.0 / 60))
    plan = optimise(tp, make_cell(), objective="maxmin")
    assert K.within_limits(plan.cell.robot, plan.q, plan.cell.constraints.limit_margin - 1e-9).all()


def test_thread_count_does_not_change_the_plan(monkeypatch):
    from postproc.optimise import search

    tp = wavy_path(n=80, rapid_every=40)
    monkeypatch.setattr(search, "THREADS", 1)
    one = optimise(tp, make_cell())
    monkeypatch.setattr(search, "THREADS", 2)
    two = optimise(tp, make_cell())
    np.testing.assert_array_equal(one.gamma, two.gamma)
    np.testing.assert_array_equal(one.q, two.q)
    np.testing.assert_array_equal(one.gamma_map.reason, two.gamma_map.reason)


def test_the_programme_in_small_batches_gives_the_same_plan(monkeypatch):
    """``choose`` solves the segments in batches of bounded memory; the batch a segment is
    solved in must not change its optimum (each segment alone here, against all at once)."""
    from postproc.optimise import choose

    tp = wavy_path(n=90, rapid_every=30)
    whole = optimise(tp, make_cell())
    monkeypatch.setattr(choose, "SOLVE_CELLS", 1)
    sizes = _counted_solves(monkeypatch)
    alone = optimise(tp, make_cell())
    assert sizes and max(sizes) == 1
    np.testing.assert_array_equal(whole.gamma, alone.gamma)
    np.testing.assert_array_equal(whole.q, alone.q)
    for name, b in whole.baselines.items():
        np.testing.assert_array_equal(b.gamma, alone.baselines[name].gamma)


@pytest.mark.parametrize("deg", [0.01, 0.049, 181.0])
def test_a_gamma_step_outside_its_bounds_is_refused_before_any_work(deg):
    from postproc.optimise.problem import build_problem

    with pytest.raises(ValueError, match=r"gamma_step must be in \[0.05°, 180°\], got "):
        build_problem(wavy_path(n=4), make_cell(), gamma_step=np.deg2rad(deg))


def _windup_path():
    bench = _bench_module()
    tp = bench.make_path(600)
    kind = np.full(len(tp), FEED, np.int8)
    kind[0] = RAPID
    return dataclasses.replace(tp, kind=kind, feed=np.where(kind == RAPID, np.nan, 2.0 / 60))


def _windowed(monkeypatch, cache_bytes: int) -> None:
    from postproc.optimise import store

    monkeypatch.setattr(store, "WHOLE_STORE_BYTES", 0)
    monkeypatch.setattr(store, "WINDOW_CACHE_BYTES", cache_bytes)


@pytest.mark.parametrize(
    "case",
    ["sum", "maxmin", "branch_change", "windup_sum", "windup_maxmin", "binned_sum", "binned_maxmin"],
)
def test_a_store_evaluated_window_by_window_gives_the_same_plan(monkeypatch, case):
    """Paths of any length: a ``WindowedStore`` (candidates evaluated again per window, with a
    cache smaller than one segment here, so that every read evaluates again) must give the plan,
    the γ map and the baselines of the whole store, also where retracts forbid γ, where a wind-up
    seam rewrites masks (the summaries ``choose`` kept of that segment are stale: the last pass
    reads it again) and where the map bins points (the summaries' map pieces meet in its rows)."""
    objective = "maxmin" if "maxmin" in case else "sum"
    if case.startswith("binned"):
        from postproc.optimise import maps

        monkeypatch.setattr(maps, "MAP_ROWS", 11)  # rows of 8-9 points, across the segments' ends
        monkeypatch.setattr(maps, "DISPLAY_COLUMNS", (4,))
    cons = Constraints(allow_branch_change=True) if case == "branch_change" else None
    tp = _windup_path() if case.startswith("windup") else wavy_path(n=90, rapid_every=30)
    cell = make_cell() if cons is None else make_cell(constraints=cons)
    whole = optimise(tp, cell, objective=objective)
    _windowed(monkeypatch, 1)
    win = optimise(tp, cell, objective=objective)
    for field in ("gamma", "q", "kappa", "branch"):
        np.testing.assert_array_equal(getattr(whole, field), getattr(win, field))
    np.testing.assert_array_equal(whole.gamma_map.kappa, win.gamma_map.kappa)
    np.testing.assert_array_equal(whole.gamma_map.reason, win.gamma_map.reason)
    assert whole.warnings == win.warnings
    from postproc.optimise.safe import _key

    assert [_key(t) for t in whole.transitions] == [_key(t) for t in win.transitions]
    for name, b in whole.baselines.items():
        np.testing.assert_array_equal(b.gamma, win.baselines[name].gamma)


@pytest.mark.parametrize("objective", ["sum", "maxmin"])
@pytest.mark.parametrize("room", [True, False])
def test_a_budget_below_the_whole_store_runs_in_windows_with_the_same_plan(monkeypatch, objective, room):
    """A small path under a budget its whole store does not fit (but one segment does) runs
    window by window, unrefused, and gives the whole store's plan, map and baselines; the last
    pass evaluates nothing there, or, without room for the summaries (``store.SUMMARY_BYTES``),
    the plan's arm only."""
    from postproc.optimise import evaluate, search, store, summary

    if not room:
        monkeypatch.setattr(summary, "SUMMARY_BYTES", 0)

    tp = wavy_path(n=90, rapid_every=30)
    cell = make_cell()
    whole = optimise(tp, cell, objective=objective)
    budget = store.BASE_BYTES - (64 << 20)  # the whole store's fixed part alone does not fit
    monkeypatch.setattr(search, "memory_limit", lambda: budget)
    arms: list[int | None] = []
    evaluate_block = evaluate.evaluate_block

    def spied(problem, lo, hi, arm=None):
        assert problem.windowed and problem.memory_bytes == budget
        arms.append(arm)
        return evaluate_block(problem, lo, hi, arm=arm)

    monkeypatch.setattr(evaluate, "evaluate_block", spied)
    win = optimise(tp, cell, objective=objective)
    # every evaluation is of all arms, for the programme: the last pass takes the map and the
    # baselines from what ``choose`` kept of each segment (``summary``), it evaluates nothing
    plan_arms = {int(b) // 2 for b in np.unique(win.branch)}
    assert None in arms and set(arms) - {None} <= (set() if room else plan_arms)
    if objective == "sum" and not room:  # (maxmin's final paths leave the segments' windows cached)
        assert set(arms) - {None} == plan_arms
    for field in ("gamma", "q", "kappa", "branch"):
        np.testing.assert_array_equal(getattr(whole, field), getattr(win, field))
    np.testing.assert_array_equal(whole.gamma_map.kappa, win.gamma_map.kappa)
    np.testing.assert_array_equal(whole.gamma_map.reason, win.gamma_map.reason)
    assert whole.warnings == win.warnings
    for name, b in whole.baselines.items():
        np.testing.assert_array_equal(b.q, win.baselines[name].q)
        np.testing.assert_array_equal(b.kappa, win.baselines[name].kappa)


def test_an_unreachable_path_is_reported_the_same_from_a_windowed_store(monkeypatch):
    bw = np.eye(4)
    bw[:3, 3] = [4.5, 0.0, 0.3]
    with pytest.raises(UnreachableError) as whole:
        optimise(wavy_path(n=20), make_cell(base_T_wobj=bw))
    _windowed(monkeypatch, 1 << 20)
    with pytest.raises(UnreachableError) as win:
        optimise(wavy_path(n=20), make_cell(base_T_wobj=bw))
    assert str(whole.value) == str(win.value)
    assert whole.value.plan is not None and win.value.plan is not None
    np.testing.assert_array_equal(whole.value.plan.gamma_map.reason, win.value.plan.gamma_map.reason)


def test_a_summary_is_used_only_while_the_store_is_unchanged_on_its_points(monkeypatch):
    """``summary.Summaries``: what ``choose`` kept of a segment is given back until the store
    records a write on that segment's points (a forbidden γ, a seam's masks), not after; a write
    elsewhere leaves it valid; the summaries of segments merged away are dropped."""
    from postproc.optimise import evaluate, summary
    from postproc.optimise.problem import build_problem

    _windowed(monkeypatch, 1)
    problem = build_problem(wavy_path(n=60, rapid_every=30), make_cell(), threads=1)
    store = evaluate.evaluate(problem)
    assert isinstance(store, evaluate.WindowedStore)
    kept = summary.Summaries(store)
    (lo, hi), (lo2, hi2) = problem.segments()[:2]  # sharing a reconfiguration point
    for a, z in ((lo, hi), (lo2, hi2)):
        off, w = store.window(a, z, keep=False, one_q=True)
        live = np.flatnonzero(w.alive_in(a - off, z - off)).tolist()
        got = summary.summarise(problem, w, off, a, z, {b: (b, None) for b in live})
        kept.add(a, z, store.version(), got)
    b = live[0]
    assert kept.get(lo, hi, b) is not None and kept.get(lo2, hi2, b) is not None
    assert kept.nbytes() > 0
    # taken again with every branch served by one programme (as wrist twins are): their baseline
    # paths are one array, counted once; the segment's summaries are replaced, not added to
    off, w = store.window(lo2, hi2, keep=False, one_q=True)
    shared = summary.summarise(problem, w, off, lo2, hi2, {c: (live[0], None) for c in live})
    kept.add(lo2, hi2, store.version(), shared)
    room = kept.nbytes()
    again = summary.summarise(problem, w, off, lo2, hi2, {c: (live[0], None) for c in live})
    kept.add(lo2, hi2, store.version(), again)  # replaces ``shared``: as many bytes
    assert kept.get(lo2, hi2, b) is again[b] and kept.nbytes() == room
    exact = summary.Summaries(store, max_bytes=room)  # exactly room for both segments
    exact.add(lo, hi, store.version(), {c: kept.get(lo, hi, c) for c in live})
    exact.add(lo2, hi2, store.version(), shared)
    exact.add(lo2, hi2, store.version(), again)  # replaces ``shared``: fits
    assert exact.get(lo2, hi2, b) is again[b] and exact.nbytes() == room
    why = np.full((8, problem.M), Reason.COLLISION, dtype=np.uint8)
    store.forbid(lo2 + 2, why)  # a point of the second segment only
    assert kept.get(lo2, hi2, b) is None  # stale: the last pass reads that segment again
    assert kept.get(lo, hi, b) is not None
    kept.keep_only([(lo2, hi2)])
    assert kept.get(lo, hi, b) is None
    small = summary.Summaries(store, max_bytes=0)  # no room: nothing kept
    small.add(lo2, hi2, store.version(), got)
    assert small.get(lo2, hi2, b) is None and small.nbytes() == 0


def test_segments_that_come_back_are_not_solved_again_while_their_results_fit(monkeypatch):
    """``choose`` keeps the results of the segments a call does not solve (``AWAY_BYTES``): the
    collision rounds end on segments merged through small reorientations, and the safe-motion
    stage starts again from every reconfiguration point. A segment that comes back is not solved
    again, with the same choice; beyond the budget it is, and in a windowed run (whose memory
    estimate holds the current segments' results only)."""
    from postproc.optimise import choose, evaluate
    from postproc.optimise.problem import Timings, build_problem

    problem = build_problem(wavy_path(n=90, rapid_every=30), make_cell())
    store = evaluate.evaluate(problem, Timings())
    every = problem.segments(sorted(problem.candidates.tolist()))
    merged = problem.segments([])
    assert len(every) == 3 and merged == [(0, 90)]
    solves = _counted_solves(monkeypatch)
    solved: choose.Solved = {}
    first = choose.choose(problem, store, every, solved)
    choose.choose(problem, store, merged, solved)
    before = len(solves)
    again = choose.choose(problem, store, every, solved)
    assert len(solves) == before, "nothing solved again"
    np.testing.assert_array_equal(first.branch, again.branch)
    for key, path in first.paths.items():
        np.testing.assert_array_equal(path, again.paths[key])
    for over_budget in (dataclasses.replace(problem, windowed=True), problem):  # a windowed run keeps none
        if over_budget is problem:
            monkeypatch.setattr(choose, "AWAY_BYTES", 0)
        choose.choose(over_budget, store, merged, solved)  # the three segments' results dropped
        before = len(solves)
        choose.choose(over_budget, store, every, solved)
        assert sum(solves[before:]) >= 3, "solved again"


def test_the_store_counts_a_reason_over_every_point_in_chunks():
    """``CandidateStore.count`` (the report's marked candidates) compares ``COUNT_POINTS`` points at
    a time; the count is that of the whole store, also for a last chunk shorter than the others."""
    from postproc.optimise import evaluate, store
    from postproc.optimise.problem import Timings, build_problem

    problem = build_problem(wavy_path(n=90), make_cell())
    st = evaluate.evaluate(problem, Timings())
    assert problem.n % store.COUNT_POINTS != 0
    reason = np.zeros((8, problem.M), dtype=np.uint8)
    reason[[0, 3], :: 7] = Reason.COLLISION
    for j in (0, 63, 64, 89):
        st.forbid(j, reason)
    whole = int(np.count_nonzero(st.reason == Reason.COLLISION))
    assert whole > 0
    assert st.count(Reason.COLLISION) == whole
    assert st.count(Reason.FEASIBLE) == int(np.count_nonzero(st.reason == Reason.FEASIBLE))


def _counted_solves(monkeypatch):
    """The programmes ``dp.solve_kept`` is given, one item per call (its batch's size)."""
    from postproc.optimise import dp

    sizes: list[int] = []
    solve_kept = dp.solve_kept

    def counted(data, *args, **kwargs):
        sizes.append(len(data))
        return solve_kept(data, *args, **kwargs)

    monkeypatch.setattr(dp, "solve_kept", counted)
    return sizes


def test_a_windowed_store_counts_the_marks_reading_only_the_blocks_a_mark_touched(monkeypatch):
    """The report's count of the collision marks (``count_marked``, a reason only ``forbid``
    writes) from a store kept in windows reads the blocks of the marked points alone, not the
    whole path again, and gives the whole store's count."""
    from postproc.optimise import evaluate
    from postproc.optimise.problem import Timings, build_problem

    problem = dataclasses.replace(build_problem(wavy_path(n=90), make_cell()), block=10)
    whole = evaluate.evaluate(problem, Timings())
    windowed = evaluate.WindowedStore(problem, cache_bytes=1)
    reason = np.zeros((8, problem.M), dtype=np.uint8)
    reason[[0, 1, 4], ::5] = Reason.COLLISION
    for j in (3, 7, 55):
        whole.forbid(j, reason)
        windowed.forbid(j, reason)
    read: list[tuple[int, int]] = []
    evaluate_block = evaluate.evaluate_block

    def counted(p, lo, hi, *args, **kwargs):
        read.append((lo, hi))
        return evaluate_block(p, lo, hi, *args, **kwargs)

    monkeypatch.setattr(evaluate, "evaluate_block", counted)
    want = whole.count(Reason.COLLISION)
    assert want > 0
    assert windowed.count_marked(Reason.COLLISION) == want
    assert sorted({lo for lo, _ in read}) == [0, 50], "the blocks of points 3, 7 and 55 only"
    assert whole.count_marked(Reason.COLLISION) == want
