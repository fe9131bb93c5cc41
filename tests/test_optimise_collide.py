"""Collisions in the search: the plan avoids what collides, the γ map and the report show it, and a
path that cannot avoid an object is refused with the object and the robot part named."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from conftest import make_cell
from test_optimise_search import wavy_path

from postproc.collision import cache
from postproc.collision.query import check_joints
from postproc.collision.setup import CollisionSetup, Obstacle, ToolBody
from postproc.collision.sweep import check_joint_moves
from postproc.errors import UnreachableError
from postproc.optimise import marking
from postproc.optimise.plan import Reason
from postproc.optimise.search import optimise
from postproc.robot import kinematics as K


def _spindle() -> tuple[ToolBody, ...]:
    return (
        ToolBody(name="spindle body", shape="cylinder", frame="tcp", a=np.array([0.0, 0.0, 0.12]),
                 b=np.array([0.0, 0.0, 0.33]), radius=0.07),
        ToolBody(name="bracket", shape="box", frame="flange", pose=_at([0.02, 0.0, 0.02]),
                 size=np.array([0.16, 0.14, 0.04])),
    )


def _at(xyz: list[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


def _with(cell: object, *obstacles: Obstacle) -> object:
    setup = CollisionSetup(bodies=_spindle(), cutter_diameter=0.012, cutter_length=0.06, obstacles=obstacles)
    return dataclasses.replace(cell, collision=setup)  # type: ignore[type-var]


def long_path():
    """``wavy_path`` stretched to 0.9 m along x: an object placed at its middle is far from the
    retract and approach moves at its ends."""
    tp = wavy_path()
    return dataclasses.replace(tp, xyz=tp.xyz * np.array([3.0, 1.0, 1.0]))


@pytest.fixture(scope="module")
def free():
    """The cell's collision model without obstacles, and the plan without them."""
    cell = _with(make_cell())
    plan = optimise(long_path(), make_cell())
    return cell, plan


def _bracket_box(cell: object, q: np.ndarray) -> Obstacle:
    """A 30 mm box (base frame) 300 mm behind the flange at the joint values ``q (6,)``: in the wrist
    there, 500 mm from the tool axis, so that a turn about the tool axis takes the wrist away."""
    F = K.fk(cell.robot, q[None])[0]  # type: ignore[attr-defined]
    centre = F[:3, :3] @ np.array([0.0, 0.0, -0.3]) + F[:3, 3]
    return Obstacle(name="post", frame="base", pose=_at(list(centre)), margin=0.005, part=False,
                    size=np.array([0.03, 0.03, 0.03]))


def _bracket_case(free):  # type: ignore[no-untyped-def]
    """The free plan, its middle point, a cell with ``_bracket_box`` there, and that cell's
    problem on ``long_path()``, evaluated store and collision model."""
    from postproc.optimise import evaluate
    from postproc.optimise.problem import Timings, build_problem

    cell0, plan0 = free
    mid = len(plan0) // 2
    cell = _with(make_cell(), _bracket_box(cell0, plan0.q[mid]))
    problem = build_problem(long_path(), cell)
    store = evaluate.evaluate(problem, Timings())
    model = cache.model_for(cell, problem.toolpath)
    assert model is not None
    return plan0, mid, cell, problem, store, model


def test_a_cell_without_obstacles_has_no_collision_figures(free):
    _, plan = free
    assert plan.collision == {}
    assert not np.any(plan.gamma_map.reason == Reason.COLLISION)


def test_the_plan_turns_away_from_an_object_where_the_free_plan_would_hit_it(free):
    cell0, plan0 = free
    mid = len(plan0) // 2
    cell = _with(make_cell(), _bracket_box(cell0, plan0.q[mid]))
    model = cache.model_for(cell)
    assert model is not None
    before = check_joints(model, plan0.q, exact_below=0.0)
    assert before.collides[mid]  # the free plan runs its bracket through the box
    plan = optimise(long_path(), cell)
    after = check_joints(model, plan.q, exact_below=0.0)
    assert not after.collides.any()
    moves = check_joint_moves(model, plan.q[:-1], plan.q[1:])
    assert np.all(moves.clearance > 0)  # and the moves between the points are clear along their sweep
    assert abs(np.angle(np.exp(1j * (plan.gamma[mid] - plan0.gamma[mid])))) > np.deg2rad(3)
    # the γ map shows what the search found, in its own code; the report counts and places it
    assert np.any(plan.gamma_map.reason[mid] == Reason.COLLISION)
    info = plan.collision
    assert info["colliding_candidates"] >= int(np.sum(plan.gamma_map.reason == Reason.COLLISION))
    (obj,) = info["objects"]
    assert obj["object"] == "post" and obj["min_clearance_mm"] > 0
    assert obj["robot_part"] in model.part_names and 1 <= obj["point"] <= len(plan)
    assert obj["line"] == int(plan.toolpath.line[obj["point"] - 1])
    # stiffness is the price: never more than the free plan's
    assert plan.kappa.sum() <= plan0.kappa.sum() * (1 + 1e-9)


@pytest.mark.parametrize("windows", [False, True], ids=["whole store", "windowed store"])
def test_an_object_in_the_way_at_every_gamma_is_named_in_the_error(free, windows, monkeypatch):
    """Also from a windowed store (a long path): the error's text reads the marks through the
    store's interface, not its whole-path array."""
    from postproc.optimise import store

    if windows:
        monkeypatch.setattr(store, "WHOLE_STORE_BYTES", 0)
        monkeypatch.setattr(store, "WINDOW_CACHE_BYTES", 1)
    cell0, plan0 = free
    mid = len(plan0) // 2
    # a 20 mm cube on the tool axis 160 mm above the tool tip: the coaxial spindle body meets it at
    # every γ, at this point and its neighbours
    tp = long_path()
    F = K.fk(cell0.robot, plan0.q[mid][None])[0] @ cell0.flange_T_tcp  # type: ignore[attr-defined]
    centre = F[:3, 3] + 0.16 * (-F[:3, 2])
    wall = Obstacle(name="wall", frame="base", pose=_at(list(centre)), margin=0.005, part=False,
                    size=np.array([0.02, 0.02, 0.02]))
    with pytest.raises(UnreachableError) as err:
        optimise(tp, _with(make_cell(), wall))
    pts = err.value.points
    assert re.search(r"(spindle body|flange) against `wall`", pts[0].reason)
    assert abs(pts[0].index - mid) < 20 and all(p.line == int(tp.line[p.index]) for p in pts)
    assert f"point {pts[0].index + 1} (line {pts[0].line}): {pts[0].reason}" in str(err.value)
    assert err.value.plan is not None and np.all(err.value.plan.gamma_map.reason[mid] != Reason.FEASIBLE)


def test_collisions_switched_off_leave_the_plan_as_without_obstacles(free):
    cell0, plan0 = free
    cell = _with(make_cell(), _bracket_box(cell0, plan0.q[len(plan0) // 2]))
    off = dataclasses.replace(cell, collision=dataclasses.replace(cell.collision, enabled=False))
    plan = optimise(long_path(), off)
    np.testing.assert_array_equal(plan.gamma, plan0.gamma)
    assert plan.collision == {}


def test_a_windowed_store_avoids_the_object_as_the_whole_store_does(free, monkeypatch):
    """Paths of any length: the collision marks (``forbid``) are replayed on every window
    evaluated again, so a run whose candidates live in windows gives the same clear plan."""
    from postproc.optimise import store

    cell0, plan0 = free
    cell = _with(make_cell(), _bracket_box(cell0, plan0.q[len(plan0) // 2]))
    whole = optimise(long_path(), cell)
    monkeypatch.setattr(store, "WHOLE_STORE_BYTES", 0)
    monkeypatch.setattr(store, "WINDOW_CACHE_BYTES", 1)
    win = optimise(long_path(), cell)
    for field in ("gamma", "q"):
        np.testing.assert_array_equal(getattr(whole, field), getattr(win, field))
    np.testing.assert_array_equal(whole.gamma_map.kappa, win.gamma_map.kappa)
    np.testing.assert_array_equal(whole.gamma_map.reason, win.gamma_map.reason)
    drop = {"seconds"}  # the time differs, everything else is the same
    assert {k: v for k, v in whole.collision.items() if k not in drop} == {
        k: v for k, v in win.collision.items() if k not in drop
    }


def test_the_rounds_time_counts_what_the_programme_counts_once(free, monkeypatch):
    """``collide_dp`` is the rounds' final paths and rows: the programme's own seconds (``dp`` and
    its evaluation) are counted by it alone, not again under ``collide_dp``."""
    import time

    from postproc.optimise import choose

    cell0, plan0 = free
    cell = _with(make_cell(), _bracket_box(cell0, plan0.q[len(plan0) // 2]))
    real_choose, real_clock = choose.choose, time.perf_counter
    late = [0.0]  # seconds the clock is put forward
    monkeypatch.setattr(time, "perf_counter", lambda: real_clock() + late[0])

    def slow(*args, timings=None, **kw):
        out = real_choose(*args, timings=timings, **kw)
        late[0] += 1000.0  # as if the programme had taken 1000 s more, and counted them
        if timings is not None:
            timings.add("dp", 1000.0)
        return out

    monkeypatch.setattr(choose, "choose", slow)
    plan = optimise(long_path(), cell)
    assert plan.collision["rounds"] >= 2
    assert plan.stage_seconds["dp"] >= 1000.0 * plan.collision["rounds"]
    assert 0 <= plan.stage_seconds["collide_dp"] < 1000.0


def test_the_next_choice_checked_is_the_stiffest_gamma_left_and_returned_only_where_it_collides(free):
    # after marking the intervals around a plan's colliding choices, ``mark`` checks the γ the next
    # programme would most likely take there (the branch's stiffest γ left) as ``find`` checks a
    # plan's pose; with a box the clearances are exact, so "collides" is clearance <= ROOM exactly

    plan0, mid, cell, problem, store, model = _bracket_case(free)
    pts = np.arange(len(plan0), dtype=np.int64)
    br = K.branch_index(cell.robot, plan0.q).astype(np.int64)
    nxt = marking._next_choices(problem, store, model, pts, br)
    best = np.array([np.nanargmax(store.kappa(b, j, j + 1)[0]) for j, b in zip(pts, br, strict=True)])
    q = np.array([problem.ik(j, j + 1)[0][b, :, 0, g] for j, b, g in zip(pts, br, best, strict=True)])
    clear = check_joints(model, q, exact_below=0.05).clearance
    hit = clear <= marking.ROOM + 1e-6
    assert 0 < hit.sum() < pts.size  # near the box only
    np.testing.assert_array_equal(nxt.point, pts[hit])
    np.testing.assert_array_equal(nxt.gamma, best[hit])
    np.testing.assert_array_equal(nxt.branch, br[hit])
    assert not nxt.move.any()


def test_checking_the_next_choices_keeps_the_plan_and_never_adds_a_round(free, monkeypatch):
    cell0, plan0 = free
    cell = _with(make_cell(), _bracket_box(cell0, plan0.q[len(plan0) // 2]))
    ahead = optimise(long_path(), cell)
    monkeypatch.setattr(marking, "PREDICT", 0)
    plain = optimise(long_path(), cell)
    for field in ("gamma", "q", "kappa"):
        np.testing.assert_array_equal(getattr(ahead, field), getattr(plain, field))
    assert ahead.collision["rounds"] <= plain.collision["rounds"]


def test_the_whole_store_reads_and_marks_as_point_by_point():
    """``CandidateStore.kappa_at`` and ``forbid_points`` (one gather / scatter, what the marking
    uses) give what ``kappa`` and ``forbid`` give point by point."""
    from postproc.optimise.store import CandidateStore

    rng = np.random.default_rng(7)
    n, M = 600, 24
    st = CandidateStore(n, M, np.uint8, True)
    st.reason[:] = np.where(rng.random((8, n, M)) < 0.7, Reason.FEASIBLE, Reason.JOINT_LIMIT)
    st.arm_kappa = [rng.random((n, M)).astype(np.float32) for _ in range(3)] + [None]
    pts = np.unique(rng.integers(0, n, 300))
    br = rng.integers(0, 8, pts.size)
    got = st.kappa_at(pts, br)
    want = np.stack([st.kappa(b, j, j + 1)[0] for j, b in zip(pts.tolist(), br.tolist(), strict=True)])
    assert got.dtype == np.float32 and np.isnan(got).any() and np.isfinite(got).any()
    np.testing.assert_array_equal(got, want)
    # marks on more points than one chunk, several per point, some on infeasible candidates
    K = 3 * marking.POINT_CHUNK
    point, branch, gamma = rng.integers(0, n, K), rng.integers(0, 8, K), rng.integers(0, 2 * M, K)
    before = st.reason.copy()
    marking._forbid_cells(st, M, point, branch, gamma)
    ref = CandidateStore(n, M, np.uint8, True)
    ref.reason[:] = before
    for j in np.unique(point).tolist():
        r = np.zeros((8, M), dtype=np.uint8)
        at = point == j
        r[branch[at], gamma[at] % M] = Reason.COLLISION
        ref.forbid(j, r)
    np.testing.assert_array_equal(st.reason, ref.reason)
    assert (st.reason == Reason.COLLISION).any() and (st.reason != before).any()


def test_the_walk_along_the_path_returns_the_next_points_at_that_gamma_while_they_collide(free):
    # from a colliding choice, ``mark`` checks the same γ and branch at the CL points after and
    # before it, as ``find`` checks a plan's pose (a box: exact clearances), one point further while
    # it collides, and marks those too: what the next rounds would otherwise find one at a time

    plan0, mid, cell, problem, store, model = _bracket_case(free)
    b = int(K.branch_index(cell.robot, plan0.q[mid : mid + 1])[0])
    grid = np.asarray(problem.grid)
    g = int(np.argmin(np.abs(np.angle(np.exp(1j * (grid - plan0.gamma[mid]))))))

    def collides(j: int) -> bool:
        if not store.feasible(b, j, j + 1)[0][g]:
            return False
        qj = problem.ik(j, j + 1)[0][b, :, 0, g]
        return bool(check_joints(model, qj[None], exact_below=0.05).clearance[0] <= marking.ROOM + 1e-6)

    assert collides(mid)
    want = []
    for step in (1, -1):
        j = mid + step
        while abs(j - mid) <= marking.WALK and 0 <= j < len(plan0) and collides(j):
            want.append(j)
            j += step
    assert want, "the box reaches the next points at that γ"
    one = np.array([mid], dtype=np.int64)
    pts, gam, br = marking._walk(problem, store, model, one, np.array([g]), np.array([b]))
    assert sorted(pts.tolist()) == sorted(want)
    assert set(gam.tolist()) == {g} and set(br.tolist()) == {b}


def test_the_edges_of_a_marked_interval_are_checked_as_the_plan_is_and_returned_while_they_collide(free):
    # the block query and the pose check bound the clearance at other samples: where the query
    # proved the edge of a colliding interval clear and the pose check cannot, the next round would
    # find it there; ``_edges`` checks the first feasible γ beyond each side of the marked run, and
    # further out while it collides (here the run is marked by hand: γ ± 3 around the choice)

    plan0, mid, cell, problem, store, model = _bracket_case(free)
    M = problem.M
    b = int(K.branch_index(cell.robot, plan0.q[mid : mid + 1])[0])
    grid = np.asarray(problem.grid)
    g = int(np.argmin(np.abs(np.angle(np.exp(1j * (grid - plan0.gamma[mid]))))))
    marking._forbid_cells(store, M, np.full(7, mid), np.full(7, b), g + np.arange(-3, 4))

    def collides(gg: int) -> bool:
        qj = problem.ik(mid, mid + 1)[0][b, :, 0, gg % M]
        return bool(check_joints(model, qj[None], exact_below=0.05).clearance[0] <= marking.ROOM + 1e-6)

    want = []
    for side in (1, -1):
        gg = g + side * 4
        while not store.feasible(b, mid, mid + 1)[0][gg % M]:
            gg += side
        for _ in range(marking.EDGE):
            if not (store.feasible(b, mid, mid + 1)[0][gg % M] and collides(gg)):
                break
            want.append(gg % M)
            gg += side
    assert want, "the box reaches beyond γ ± 3"
    pts, gam, br = marking._edges(problem, store, model, np.array([mid]), np.array([g]), np.array([b]))
    assert set(pts.tolist()) == {mid} and set(br.tolist()) == {b}
    assert sorted(gam.tolist()) == sorted(want)


def test_the_marking_solves_the_ik_of_the_asked_arm_alone_with_the_same_values(free):
    from postproc.optimise import kernel
    from postproc.optimise.problem import build_problem

    cell0, plan0 = free
    problem = build_problem(long_path(), cell0)
    rng = np.random.default_rng(3)
    pts = np.sort(rng.choice(len(problem.toolpath), 40, replace=False))
    cols = rng.integers(0, problem.M, (pts.size, 9))
    coeffs = kernel.linear_pose_coeffs(problem.R0[pts], problem.p[pts], problem.tcp_T_flange)
    E = np.ascontiguousarray(np.einsum("pkc,cpw->kpw", coeffs, problem.cos_sin[:, cols]))
    asked = np.zeros((8, pts.size), dtype=bool)
    b = K.branch_index(cell0.robot, plan0.q[pts]).astype(np.int64)  # the plan's: reachable
    asked[b, np.arange(pts.size)] = True
    asked[b ^ 1, np.arange(pts.size)] = True  # a branch and its wrist twin: one arm
    asked[:, :5] = True  # and some rows asking every branch
    got = marking._arm_ik(problem, E, asked)
    want, _ = kernel.ik_block(problem.kp, E)
    sel = np.broadcast_to(asked[:, None, :, None], want.shape)
    np.testing.assert_array_equal(got[sel], want[sel])
    assert np.isfinite(want[sel]).mean() > 0.5
    assert np.isnan(got[~sel]).all()


def test_the_report_figures_computed_beside_the_last_stage_are_those_computed_after_it(free):
    """``objects_soon`` (the search starts the report's per-object clearances while the last stage
    runs, with two threads) gives the figures ``summary`` computes on its own, and only for the
    poses it was started on."""
    from postproc.optimise import collide

    cell0, plan0 = free
    mid = len(plan0) // 2
    cell = _with(make_cell(), _bracket_box(cell0, plan0.q[mid]))
    plan = optimise(long_path(), cell)
    avoided = collide.Avoidance(enabled=True, rounds=1)
    alone = collide.summary(plan, avoided)
    soon = collide.objects_soon(plan, avoided)
    assert soon is not None
    assert collide.summary(plan, avoided, soon) == alone
    assert alone["objects"][0]["min_clearance_mm"] > 0
    from concurrent.futures import Future

    given: Future[list[dict[str, object]]] = Future()
    given.set_result([{"object": "given"}])
    started = collide.Objects(q=plan.q, job=given)
    assert collide.summary(plan, avoided, started)["objects"] == [{"object": "given"}]
    other = dataclasses.replace(plan, q=plan.q.copy())  # other poses: the figures are computed anew
    assert collide.summary(other, avoided, started)["objects"] == alone["objects"]
    assert collide.objects_soon(plan, collide.Avoidance(enabled=False)) is None


def test_the_motion_check_sweeps_the_linear_moves_beside_the_rest_with_the_same_result(free, monkeypatch):
    """With two threads the motion checker sweeps the linear moves against the objects on a worker
    of its own: the same clearances, and the same violations in the same order, as inline."""
    from postproc.motion import check as C

    cell0, plan0 = free
    mid = len(plan0) // 2
    cell = _with(make_cell(), _bracket_box(cell0, plan0.q[mid]))
    plan = dataclasses.replace(plan0, cell=cell)  # the free plan runs its bracket through the box
    results = []
    for threads in ("1", "2"):
        monkeypatch.setenv("POSTPROC_THREADS", threads)
        results.append(C.check(plan))
    inline, beside = results
    assert any("collides" in v for v in inline.violations)
    assert beside.violations == inline.violations
    assert beside.reasons == inline.reasons
    np.testing.assert_array_equal(beside.collision, inline.collision)


def test_the_plan_and_its_collision_figures_do_not_depend_on_the_thread_count(free, monkeypatch):
    """With one thread nothing runs beside the stages; with two the model is prepared beside the
    evaluation, and the report's and the motion checker's collision work beside the last stage:
    the same plan, the same figures."""
    from postproc.optimise import search

    cell0, plan0 = free
    mid = len(plan0) // 2
    plans = []
    for threads in (1, 2):
        monkeypatch.setenv("POSTPROC_THREADS", str(threads))
        monkeypatch.setattr(search, "THREADS", threads)
        cell = _with(make_cell(), _bracket_box(cell0, plan0.q[mid]))  # a new cell: its model prepared anew
        plans.append(optimise(long_path(), cell))
    one, two = plans
    np.testing.assert_array_equal(one.gamma, two.gamma)
    np.testing.assert_array_equal(one.q, two.q)
    assert one.collision["rounds"] >= 1
    drop = ("seconds",)
    assert {k: v for k, v in one.collision.items() if k not in drop} == {
        k: v for k, v in two.collision.items() if k not in drop
    }
    assert one.motion["violations"] == two.motion["violations"] == 0


def test_the_marking_names_every_point_it_marked_at_so_that_their_segments_go_stale(free):
    """``mark`` returns the CL points it wrote marks at: those of the choices, of the walk along the
    path (which may lie in a segment without a choice) and the point a colliding move leaves (the
    last of the segment before, at a reconfiguration point); the rounds drop the results of the
    segments holding them, so none of them keeps an optimum through a marked candidate."""

    plan0, mid, cell, problem, store, model = _bracket_case(free)
    b = int(K.branch_index(cell.robot, plan0.q[mid : mid + 1])[0])
    grid = np.asarray(problem.grid)
    g = int(np.argmin(np.abs(np.angle(np.exp(1j * (grid - plan0.gamma[mid]))))))
    before = store.reason.copy()
    one = np.array([mid], dtype=np.int64)
    pose = marking.Found(one, np.array([g]), np.array([b]), np.zeros(1, dtype=bool), np.array([-1]),
                         np.full((1, 6), np.nan))
    _, marked, _, written = marking.mark(problem, store, model, pose)
    changed = np.unique(np.nonzero(store.reason != before)[1])
    assert marked > 0 and mid in changed.tolist()
    assert len(changed) > 1, "the walk marked points besides the choice's"
    assert set(changed.tolist()) <= set(written.tolist())
    move = marking.Found(one + 5, np.array([g]), np.array([b]), np.ones(1, dtype=bool), np.array([g]),
                         plan0.q[mid + 4 : mid + 5])
    before = store.reason.copy()
    _, _, _, written = marking.mark(problem, store, model, move)
    changed = np.unique(np.nonzero(store.reason != before)[1])
    assert set(changed.tolist()) <= set(written.tolist()) and {mid + 4, mid + 5} <= set(written.tolist())
