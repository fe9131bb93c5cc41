"""Moves are checked along their sweep: an obstacle between two free poses is found."""

from __future__ import annotations

import numpy as np
import pytest

from postproc.collision.model import prepare
from postproc.collision.query import check_joints, clearance_by_obstacle
from postproc.collision.sweep import check_joint_moves, check_paths, check_tool_move, joint_move_samples
from postproc.robot import kinematics as K
from postproc.robot.cell import cell_from_dict


def _cell(wall_mm: float, centre_mm: list[float]) -> object:
    return cell_from_dict(
        {
            "tool": {
                "xyz_mm": [250.0, 0.0, 200.0],
                "abc_deg": [0.0, 90.0, 0.0],
                "cutter_diameter_mm": 10.0,
                "cutter_length_mm": 50.0,
            },
            "workpiece": {"xyz_mm": [1600.0, 0.0, 300.0], "abc_deg": [0.0, 0.0, 0.0]},
            "collision": {"margin_mm": 5.0},
            "obstacles": [
                {
                    "name": "wall",
                    "frame": "base",
                    "box_mm": [wall_mm, 600.0, 600.0],
                    "xyz_mm": centre_mm,
                    "abc_deg": [0.0, 0.0, 0.0],
                },
            ],
        }
    )


Q0 = np.deg2rad([-40.0, -80.0, 100.0, 0.0, 40.0, 0.0])
Q1 = np.deg2rad([40.0, -80.0, 100.0, 0.0, 40.0, 0.0])


@pytest.mark.parametrize("wall_mm", [4.0, 60.0])
def test_a_wall_between_two_free_poses_is_found_however_thin(wall_mm: float) -> None:
    robot_cell = _cell(wall_mm, [0.0, 0.0, 0.0])
    robot = robot_cell.robot  # type: ignore[attr-defined]
    mid = K.fk(robot, (Q0 + Q1)[None] / 2)[0, :3, 3]
    cell = _cell(wall_mm, list(mid * 1000))  # a wall across the flange's path, normal to base x
    model = prepare(cell)
    ends = check_joints(model, np.stack([Q0, Q1]))
    assert np.all(ends.clearance > 0), "both ends are free"
    sweep = check_joint_moves(model, Q0, Q1)
    assert sweep.clearance[0] <= 0
    assert 0.3 < sweep.at[0] < 0.7
    assert model.env.names[sweep.obstacle[0]] == "wall"
    # halved where needed only: never more poses than samples spaced by the margin (no capsule
    # point moving more than 5 mm between two), and far fewer here
    n = joint_move_samples(model, Q0[None], Q1[None], 0.005)[0]
    assert 2 < sweep.samples[0] < n / 4


def test_a_free_move_stays_free_and_the_margin_is_kept() -> None:
    cell = _cell(60.0, [0.0, 3000.0, 500.0])  # far away
    model = prepare(cell)
    sweep = check_joint_moves(model, np.stack([Q0, Q0]), np.stack([Q1, Q0]))
    assert np.all(sweep.clearance > 0)
    assert sweep.samples[1] == 2  # a move of nothing needs only its ends


def test_a_straight_tool_move_through_a_box_collides_and_around_it_does_not() -> None:
    cell = _cell(60.0, [1500.0, 0.0, 500.0])
    model = prepare(cell)
    robot = cell.robot  # type: ignore[attr-defined]
    T0 = np.eye(4)
    T0[:3, :3] = np.diag([1.0, -1.0, -1.0])  # tool pointing down
    T0[:3, 3] = [1.5, -0.6, 0.55]
    T1 = T0.copy()
    T1[:3, 3] = [1.5, 0.6, 0.55]
    q0 = np.ascontiguousarray(K.ik(robot, (T0 @ np.linalg.inv(cell.flange_T_tcp))[None]))[0]  # type: ignore[attr-defined]
    q0 = q0[np.flatnonzero(K.within_limits(robot, q0))[0]]
    through = check_tool_move(model, T0, T1, q0)
    assert through.reachable[0] and through.clearance[0] <= 0
    above = T0.copy()
    above[:3, :3] = np.diag([-1.0, 1.0, -1.0])  # the same axis, γ turned by 180° (reachable up there)
    above[:3, 3] = [1.5, -0.6, 1.35]
    T2 = above.copy()
    T2[:3, 3] = [1.5, 0.6, 1.35]
    qa = np.ascontiguousarray(K.ik(robot, (above @ np.linalg.inv(cell.flange_T_tcp))[None]))[0]  # type: ignore[attr-defined]
    qa = qa[np.flatnonzero(K.within_limits(robot, qa))[0]]
    over = check_tool_move(model, above, T2, qa)
    assert over.reachable[0] and over.clearance[0] > 0


def test_clearance_per_obstacle_reports_each_object_on_its_own() -> None:
    cell = cell_from_dict(
        {
            "tool": {"xyz_mm": [250.0, 0.0, 200.0], "abc_deg": [0.0, 90.0, 0.0]},
            "workpiece": {"xyz_mm": [1600.0, 0.0, 300.0], "abc_deg": [0.0, 0.0, 0.0]},
            "obstacles": [
                {"name": "near", "frame": "base", "box_mm": [100.0, 100.0, 100.0]},
                {"name": "far", "frame": "base", "box_mm": [100.0, 100.0, 100.0]},
            ],
        }
    )
    robot = cell.robot  # type: ignore[attr-defined]
    flange = K.fk(robot, Q0[None])[0, :3, 3]
    data = cell.collision  # type: ignore[attr-defined]
    near, far = data.obstacles
    import dataclasses

    place = np.eye(4)
    place[:3, 3] = flange + [0.0, 0.0, 0.4]  # 40 cm above the flange
    away = np.eye(4)
    away[:3, 3] = [0.0, 3.0, 0.5]
    cell = dataclasses.replace(
        cell,
        collision=dataclasses.replace(
            data, obstacles=(dataclasses.replace(near, pose=place), dataclasses.replace(far, pose=away))
        ),
    )
    model = prepare(cell)
    per = clearance_by_obstacle(model, Q0[None], exact_below=1.0)
    assert [int(p.obstacle[0]) for p in per] == [0, 1]
    assert per[0].clearance[0] < per[1].clearance[0]
    both = check_joints(model, Q0[None], exact_below=1.0)
    assert both.clearance[0] == pytest.approx(min(p.clearance[0] for p in per), abs=1e-6)


@pytest.mark.parametrize("wall_mm", [4.0, 60.0])
def test_a_path_of_few_samples_through_a_thin_wall_is_found_between_its_samples(wall_mm: float) -> None:
    robot = _cell(wall_mm, [0.0, 0.0, 0.0]).robot  # type: ignore[attr-defined]
    mid = K.fk(robot, (Q0 + Q1)[None] / 2)[0, :3, 3]
    model = prepare(_cell(wall_mm, list(mid * 1000)))
    t = np.array([0.0, 0.02, 0.98, 1.0])  # no sample near the wall (at t = 0.5)
    q = Q0 + t[:, None] * (Q1 - Q0)
    assert np.all(check_joints(model, q).clearance > 0)
    sw = check_paths(model, q, np.array([0]), np.array([4]))
    assert sw.clearance[0] <= 0
    assert 0.3 < sw.at[0] < 0.7
    assert model.env.names[sw.obstacle[0]] == "wall"


def _model_below_the_sweep() -> object:
    """A 60 mm wall 250 mm below the flange at the middle of the sweep ``Q0 → Q1``."""
    robot = _cell(60.0, [0.0, 0.0, 0.0]).robot  # type: ignore[attr-defined]
    mid = K.fk(robot, (Q0 + Q1)[None] / 2)[0, :3, 3]
    return prepare(_cell(60.0, list((mid + [0.0, 0.0, -0.25]) * 1000)))


def _random_paths(rng: np.random.Generator, n_paths: int, per: int, far: int = 0) -> np.ndarray:
    """``(n_paths · per, 6)``: random walks of ``per`` samples starting along ``Q0 → Q1``; the last
    ``far`` of them short walks at ``Q0``."""
    start = Q0 + rng.uniform(0, 1, (n_paths, 1)) * (Q1 - Q0) + rng.normal(0, 0.05, (n_paths, 6))
    steps = rng.normal(0, 0.03, (n_paths, per - 1, 6))
    if far:
        start[-far:] = Q0
        steps[-far:] *= 0.001
    return np.concatenate([start[:, None], start[:, None] + np.cumsum(steps, axis=1)], axis=1).reshape(-1, 6)


def test_paths_are_never_called_clear_where_dense_samples_touch() -> None:
    """Random joint paths near a box: the adaptive bound never says clear where poses sampled
    0.2 mm of capsule motion apart find a contact, and a positive bound is never above their
    smallest clearance."""
    model = _model_below_the_sweep()
    rng = np.random.default_rng(7)
    n_paths, per = 40, 5
    q = _random_paths(rng, n_paths, per)
    first = np.arange(n_paths) * per
    sw = check_paths(model, q, first, np.full(n_paths, per))
    dense = np.full(n_paths, np.inf)
    for k in range(n_paths):
        rows = q[first[k] : first[k] + per]
        cnt = joint_move_samples(model, rows[:-1], rows[1:], 0.0002)
        pieces = zip(rows[:-1], rows[1:], cnt, strict=True)
        pts = np.concatenate([a + np.linspace(0, 1, c)[:, None] * (b - a) for a, b, c in pieces])
        dense[k] = float(check_joints(model, pts, exact_below=1.0).clearance.min())
    assert np.any(dense <= 0) and np.any(dense > 0), "the case has both kinds"
    assert not np.any((sw.clearance > 0) & (dense <= 0))
    clear = sw.clearance > 0  # a positive bound is a bound: never above the dense samples' smallest
    assert np.all(sw.clearance[clear] <= dense[clear] + 1e-9)


def test_joint_moves_are_never_called_clear_where_dense_samples_touch() -> None:
    robot = _cell(60.0, [0.0, 0.0, 0.0]).robot  # type: ignore[attr-defined]
    mid = K.fk(robot, (Q0 + Q1)[None] / 2)[0, :3, 3]
    model = prepare(_cell(60.0, list((mid + [0.0, 0.0, -0.25]) * 1000)))
    rng = np.random.default_rng(11)
    a = Q0 + rng.uniform(0, 1, (60, 1)) * (Q1 - Q0) + rng.normal(0, 0.05, (60, 6))
    b = a + rng.normal(0, 0.08, (60, 6))
    sw = check_joint_moves(model, a, b)
    cnt = joint_move_samples(model, a, b, 0.0002)
    dense = np.array(
        [check_joints(model, x + np.linspace(0, 1, c)[:, None] * (y - x), exact_below=1.0).clearance.min()
         for x, y, c in zip(a, b, cnt, strict=True)]
    )
    assert np.any(dense <= 0) and np.any(dense > 0), "the case has both kinds"
    assert not np.any((sw.clearance > 0) & (dense <= 0))
    clear = sw.clearance > 0  # a positive bound is a bound: never above the dense samples' smallest
    assert np.all(sw.clearance[clear] <= dense[clear] + 1e-9)


def test_a_pose_table_is_computed_once_and_stays_a_lower_bound_for_the_poses_it_serves(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The search's plan poses and the motion checker's CL motion ends share one table per pose:
    the same as the capsule table but for a tiny allowance, served again without a query (also for
    axis values within ``POSE_QUANTUM``), and never above the clearance of the pose it serves."""
    from postproc.collision import sweep

    robot_cell = _cell(60.0, [0.0, 0.0, 0.0])
    mid = K.fk(robot_cell.robot, (Q0 + Q1)[None] / 2)[0, :3, 3]  # type: ignore[attr-defined]
    model = prepare(_cell(60.0, list(mid * 1000)))
    q = Q0 + np.linspace(0.0, 1.0, 40)[:, None] * (Q1 - Q0)
    caps = sweep.all_capsules(model)
    C0, O0 = sweep.capsule_table(model, q, caps, 0.02)
    assert (C0 < 0.05).any(), "some poses near the wall"
    C1, O1 = sweep.pose_table(model, q, 0.02)
    allowance = sweep.POSE_QUANTUM * caps.lever.sum(axis=1)
    assert np.all(allowance < 1e-7)
    assert np.allclose(C1, C0 - allowance, rtol=0, atol=1e-12) and np.array_equal(O1, O0)
    queried: list[int] = []
    real = sweep.capsule_table

    def counting(model, q, caps, exact_below, mask=None):  # type: ignore[no-untyped-def]
        queried.append(q.shape[0])
        return real(model, q, caps, exact_below, mask)

    monkeypatch.setattr(sweep, "capsule_table", counting)
    k = np.rint(q / sweep.POSE_QUANTUM)
    near = (k + 0.3) * sweep.POSE_QUANTUM  # the same multiples of the quantum, other axis values
    C2, _ = sweep.pose_table(model, near, 0.02)
    assert queried == [] and np.array_equal(C2, C1), "served from the table"
    own, _ = real(model, near, caps, 0.02)
    assert np.all(C2 <= own + 1e-12), "a lower bound at the pose it serves"
    C3, _ = sweep.pose_table(model, q, 0.05)  # another resolution: another table
    assert queried == [40]
    C4, _ = real(model, q, caps, 0.05)
    assert np.allclose(C3, C4 - allowance, rtol=0, atol=1e-12)


def test_a_sampled_path_is_swept_once_and_served_again_only_within_the_tolerance(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The search sweeps the plan's CL motions, the motion checker the same motions of the
    program: a path sampled before is served from that result (no capsule table queried), less
    the most a capsule can move between the two; one farther than ``PATH_TOLERANCE`` from it at
    any sample, or with another number of samples, is swept again."""
    from postproc.collision import sweep

    model = _model_below_the_sweep()
    rng = np.random.default_rng(5)
    n_paths, per = 30, 5
    q = _random_paths(rng, n_paths, per, far=5)  # and a few short ones far from the box
    first, count = np.arange(n_paths) * per, np.full(n_paths, per)
    fresh = check_paths(model, q, first, count)
    sampled = fresh.samples > 2
    assert sampled.any() and (~sampled).any(), "the case has paths decided at their ends and sampled ones"
    assert np.any(fresh.clearance <= 0), "and colliding ones"
    refined: list[int] = []  # the sampled paths' pieces decided (``_refine``), by how many
    real = sweep._refine

    def counting(model, caps, qa, *rest):  # type: ignore[no-untyped-def]
        refined.append(qa.shape[0])
        return real(model, caps, qa, *rest)

    monkeypatch.setattr(sweep, "_refine", counting)
    # the inner samples up to half the tolerance away, the ends by less than their key's rounding
    near = q + rng.uniform(-1, 1, q.shape) * 0.5 * sweep.PATH_TOLERANCE
    near[first] = q[first] + 1e-12
    near[first + per - 1] = q[first + per - 1] + 1e-12
    again = check_paths(model, near, first, count)
    assert refined == [], "every sampled path served"
    shift = sweep.PATH_TOLERANCE * sweep.all_capsules(model).lever.sum(axis=1).max()
    c_again, c_fresh = again.clearance[sampled], fresh.clearance[sampled]
    assert np.all(c_again <= c_fresh) and np.all(c_again >= c_fresh - shift) and 0 < shift < 1e-6
    assert np.array_equal(again.clearance <= 0, fresh.clearance <= 0)
    monkeypatch.setattr(sweep, "_PATHS", sweep.IdentityMemo())
    own_near = check_paths(model, near, first, count).clearance[sampled]  # swept itself
    assert np.all(c_again <= own_near), "a lower bound for the path it serves"
    assert np.array_equal(again.part, fresh.part) and np.array_equal(again.samples, fresh.samples)
    # farther than the tolerance at one inner sample of each path: swept again, as a fresh memo would
    far = near.copy()
    far[first + 2, 3] += 10 * sweep.PATH_TOLERANCE
    monkeypatch.setattr(sweep, "_PATHS", sweep.IdentityMemo())
    own = check_paths(model, far, first, count)
    monkeypatch.setattr(sweep, "_PATHS", sweep.IdentityMemo())
    check_paths(model, near, first, count)  # the memo holds ``near``
    refined.clear()
    served = check_paths(model, far, first, count)
    assert sum(refined) > 0
    assert np.array_equal(served.clearance, own.clearance) and np.array_equal(served.at, own.at)
    # another number of samples between the same ends: another path
    k = int(np.flatnonzero(sampled)[0])
    rows = near[first[k] : first[k] + per]
    longer = np.concatenate([rows[:2], 0.5 * (rows[1:2] + rows[2:3]), rows[2:]])
    refined.clear()
    check_paths(model, longer, np.array([0]), np.array([per + 1]))
    assert sum(refined) > 0


def test_the_pose_memo_finds_a_pose_by_its_key_never_by_its_hash_alone(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from postproc.collision import sweep

    rng = np.random.default_rng(3)
    keys = rng.integers(-(10**9), 10**9, (50, 6))
    table = sweep._PoseTable(2)
    table.add(keys[:30], rng.normal(size=(30, 2)), np.zeros((30, 2), dtype=np.int16))
    table.add(keys[30:40], rng.normal(size=(10, 2)), np.ones((10, 2), dtype=np.int16))
    assert np.array_equal(table.find(keys), np.r_[np.arange(40), np.full(10, -1)])
    assert np.array_equal(table.O[table.find(keys[35:36])], np.ones((1, 2)))
    # every hash alike: only the key decides
    monkeypatch.setattr(sweep, "_pose_hash", lambda k: np.zeros(k.shape[0], dtype=np.uint64))
    same = sweep._PoseTable(2)
    same.add(keys[:1], np.zeros((1, 2)), np.zeros((1, 2), dtype=np.int16))
    assert same.find(keys[:2]).tolist() == [0, -1]
