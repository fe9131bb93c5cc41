"""The placement search: what it reports feasible is feasible in a full run of the optimiser, the
same input gives the same placement, a path that no placement within the bounds can reach is
refused saying which bound binds, obstacles in the base frame constrain the placement and the
part's own move with it, and the coarse evaluation is the optimiser's own maths on the moved part."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from postproc.cl.reader import read_toolpath
from postproc.cl.toolpath import FEED, RAPID, Operation, ToolPath
from postproc.collision.setup import CollisionSetup, Obstacle
from postproc.errors import PlacementError, UnreachableError
from postproc.optimise.problem import build_problem
from postproc.optimise.search import optimise
from postproc.place import coarse, evaluate
from postproc.place.figures import plan_figures
from postproc.place.search import Settings, place
from postproc.robot.cell import load_cell
from postproc.robot.placement import PlacementSpace

ROOT = Path(__file__).resolve().parents[1]
FAST = Settings(draws=512, evaluations=24, starts=2, local_evaluations=16, tries=2, top=3)


@pytest.fixture(scope="module")
def cell():  # type: ignore[no-untyped-def]
    return load_cell(ROOT / "samples" / "cells" / "kr500_spindle.toml")


@pytest.fixture(scope="module")
def toolpath() -> ToolPath:
    return read_toolpath(ROOT / "samples" / "nx_3plus2.cls")


def line_path(length: float, n: int = 200) -> ToolPath:
    """A straight cut along x of ``length`` m, tool vertical, one segment."""
    x = np.linspace(0.0, length, n)
    xyz = np.stack([x, np.zeros(n), np.zeros(n)], axis=1)
    kind = np.full(n, FEED, np.int8)
    kind[0] = RAPID
    return ToolPath(
        source=f"line-{length:g}m",
        xyz=xyz,
        axis=np.tile([0.0, 0.0, 1.0], (n, 1)),
        line=np.arange(n, dtype=np.int64) + 1,
        kind=kind,
        feed=np.where(kind == RAPID, np.nan, 1.0 / 60),
        op=np.zeros(n, np.int32),
        operations=(Operation("cut", "mill", np.eye(4), 1),),
    )


@pytest.fixture(scope="module")
def placed(toolpath, cell):  # type: ignore[no-untyped-def]
    return place(toolpath, cell, settings=FAST)


def test_a_placement_reported_feasible_is_feasible_in_a_full_run(placed, toolpath, cell) -> None:  # type: ignore[no-untyped-def]
    chosen = placed.chosen
    assert chosen.feasible and chosen.figures is not None
    # an independent full run on the placement exactly as the cell file will say it
    again = optimise(toolpath, dataclasses.replace(cell, base_T_wobj=chosen.placement.pose()))
    assert np.isfinite(again.kappa).all()
    assert plan_figures(again) == chosen.figures
    assert chosen.figures.cycle_time_s is not None and chosen.figures.cycle_time_s > 0  # the plan's own


def test_the_placement_is_within_the_cells_bounds(placed) -> None:  # type: ignore[no-untyped-def]
    T = placed.chosen.placement.pose()
    assert 1.0 - 1e-6 <= T[0, 3] <= 2.6 + 1e-6 and -1.2 - 1e-6 <= T[1, 3] <= 1.2 + 1e-6
    assert T[2, 3] == pytest.approx(0.3)  # z_mm is fixed in the shipped cell
    assert np.allclose(T[:3, 2], [0.0, 0.0, 1.0])  # turned about the vertical only


def test_the_found_placement_is_no_worse_than_the_cells_own(placed) -> None:  # type: ignore[no-untyped-def]
    assert placed.input.feasible
    assert placed.chosen.candidate.loss <= placed.input.loss  # sum: the weighted κ mean, coarse


def test_the_same_input_gives_the_same_placement(placed, toolpath, cell) -> None:  # type: ignore[no-untyped-def]
    again = place(toolpath, cell, settings=FAST)
    assert again.chosen.placement == placed.chosen.placement
    assert [e.loss for s in again.stages for e in s.evaluations] == [
        e.loss for s in placed.stages for e in s.evaluations
    ]


def test_the_coarse_problem_is_the_optimisers_frames_moved_rigidly(toolpath, cell) -> None:  # type: ignore[no-untyped-def]
    setup = evaluate.prepare(toolpath, cell)
    v = np.array([1.4, 0.35, 0.3, np.deg2rad(37.0), 0.0, 0.0])
    T = evaluate.pose(setup, v)
    p, R0, _ = coarse.placed(setup.problem, T)
    problem = build_problem(toolpath, dataclasses.replace(cell, base_T_wobj=T), gamma_step=np.deg2rad(10.0))
    i = setup.sub.index
    assert np.allclose(p, problem.p[i], atol=1e-12)
    assert np.allclose(R0, problem.R0[i], atol=1e-12)


def test_an_infeasible_placement_is_graded_towards_feasibility(toolpath, cell) -> None:  # type: ignore[no-untyped-def]
    setup = evaluate.prepare(toolpath, cell)
    near, far = evaluate.evaluate(setup, [np.r_[2.6, 0.0, 0.3, 0, 0, 0], np.r_[3.6, 0.0, 0.3, 0, 0, 0]], "t")
    assert not far.feasible and far.beyond_mm > 0 and "beyond reach" in far.why
    assert near.loss < far.loss


def test_no_placement_within_too_far_bounds_is_refused_naming_the_bound(toolpath, cell) -> None:  # type: ignore[no-untyped-def]
    far = dataclasses.replace(cell, placement=PlacementSpace(x=(3.4, 4.0), y=(-0.5, 0.5), z=(0.3, 0.3)))
    with pytest.raises(PlacementError) as info:
        place(toolpath, far, settings=FAST)
    msg = str(info.value)
    assert "no placement within the bounds" in msg
    assert "the lower end of placement.x_mm [3400, 4000] (3400 mm) binds" in msg
    assert "beyond reach" in msg


def test_a_path_longer_than_the_arm_can_span_is_refused_as_such(cell) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(PlacementError, match=r"the path spans 7000 mm, more than the \d+ mm"):
        place(line_path(7.0), dataclasses.replace(cell, placement=None), settings=FAST)


def test_a_path_out_of_reach_of_the_cell_is_placed_and_its_refusal_says_where_it_lies(cell) -> None:  # type: ignore[no-untyped-def]
    tp = line_path(0.3)
    far = dataclasses.replace(cell, base_T_wobj=cell.base_T_wobj.copy())
    far.base_T_wobj[:3, 3] = [3.6, 0.0, 0.3]
    with pytest.raises(UnreachableError) as info:
        optimise(tp, far)
    msg = str(info.value)
    assert "the path lies at x 3600..3900 y 0..0 z 300..300 mm in the robot base frame" in msg
    assert "mm beyond the arm's reach" in msg and "postproc place line-0.3m" in msg
    res = place(tp, far, settings=FAST)
    assert res.chosen.feasible and not res.input.feasible


def test_the_moves_from_and_to_home_are_measured_as_the_motion_checker_measures_them(toolpath, cell) -> None:  # type: ignore[no-untyped-def]
    from postproc.motion.check import check
    from postproc.place import ends

    plan = optimise(toolpath, cell)
    result = check(plan)
    mv = result.moves
    steps = zip(mv.transition.tolist(), mv.step.tolist(), strict=True)
    kinds = [plan.transitions[t].moves[k].kind if t >= 0 else "" for t, k in steps]
    home = np.array([kind == "home" for kind in kinds])
    assert home.sum() == 2  # to the first cut and back
    theirs = float(np.min(result.clearance[home]))
    setup = evaluate.prepare(toolpath, cell)
    assert setup.ends is not None
    ours = ends.clearance(cell, setup.ends, cell.base_T_wobj, plan.q[0], plan.q[-1])
    # the same moves from the same poses, sampled ten times more sparsely (10 mm of the farthest
    # point): a lower bound of the swept clearance, within the half spacings of both samplings
    assert theirs - 0.0055 - 1e-9 <= ours <= theirs


def test_a_placement_whose_move_home_enters_the_keep_out_is_infeasible(toolpath, cell) -> None:  # type: ignore[no-untyped-def]
    from postproc.errors import UnsafeMotionError

    setup = evaluate.prepare(toolpath, cell)
    e = evaluate.evaluate(setup, [np.r_[1.114, -0.217, 0.3, 1.435, 0.0, 0.0]], "t")[0]
    assert not e.feasible and e.ends_mm > 0 and "home enters the keep-out" in e.why
    # the motion checker refuses the full program there for the same move
    with pytest.raises(UnsafeMotionError, match=r"home before the end \(line 360\): the joint move enters"):
        optimise(toolpath, dataclasses.replace(cell, base_T_wobj=e.T))


def test_base_frame_obstacles_constrain_the_placement(toolpath, cell) -> None:  # type: ignore[no-untyped-def]
    # a block in the base frame over the right half of the table (y < -0.1 m), 1.2 m high
    wall = Obstacle(
        name="wall",
        frame="base",
        pose=_at(1.8, -0.7, 0.6),
        margin=0.01,
        part=False,
        size=np.array([1.6, 1.2, 1.2]),
        source="box",
    )
    walled = dataclasses.replace(cell, collision=CollisionSetup(obstacles=(wall,)))
    setup = evaluate.prepare(toolpath, walled)
    assert setup.collision is not None and setup.collision.base is not None
    inside = evaluate.evaluate(setup, [np.r_[1.6, -0.8, 0.3, 0, 0, 0]], "t")[0]
    assert not inside.feasible and inside.collisions > 0 and "wall" in next(iter(inside.hits))
    # the moves from and to home sweep the lower arm and the A2 gearbox past the wall's edge (home
    # is 2 mm clear of it): few placements keep them clear, so twice FAST's coarse evaluations
    res = place(toolpath, walled, settings=dataclasses.replace(FAST, evaluations=48))
    # the coarse plan at the chosen placement touches nothing, nor do its moves from and to home
    # (the full run that chose it sweeps them); the part sits beside the block
    assert res.chosen.candidate.collisions == 0 and res.chosen.candidate.feasible
    T = res.chosen.placement.pose()
    assert (setup.frames.p @ T[:3, :3].T + T[:3, 3])[:, 1].min() > -0.1  # every CL point
    # placements whose plans touch nothing but whose moves from or to home sweep through the wall
    # were refused in the coarse search already, and say so
    swept = [e for s in res.stages for e in s.evaluations if "home collides" in e.why]
    assert swept and all("wall" in e.why for e in swept)


def test_the_parts_own_obstacles_move_with_it(toolpath, cell) -> None:  # type: ignore[no-untyped-def]
    # a tall block in the part frame right beside the path: where it stands depends on the placement
    block = Obstacle(
        name="block",
        frame="part",
        pose=_at(0.15, 0.1, 0.5),
        margin=0.01,
        part=False,
        size=np.array([0.1, 0.1, 0.2]),
        source="box",
    )
    blocked = dataclasses.replace(cell, collision=CollisionSetup(obstacles=(block,)))
    setup = evaluate.prepare(toolpath, blocked)
    assert setup.collision is not None and setup.collision.part is not None
    # the same arm pose hits the block at one placement and not at another
    from postproc.place import collide

    T1 = evaluate.pose(setup, np.r_[1.6, -0.1, 0.3, 0, 0, 0])
    q = _some_pose_near(T1, cell)
    h1 = collide.check(setup.collision, q, T1)
    T2 = T1.copy()
    T2[1, 3] += 1.0  # the part (and its block) moved 1 m aside
    h2 = collide.check(setup.collision, q, T2)
    assert h1.collides.any() and not h2.collides.any()


def _at(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [x, y, z]
    return T


def _some_pose_near(base_T_wobj: np.ndarray, cell) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Joint values that put the tool tip 0.1 m into the block's place (part frame (0.15, 0.1, 0.5))."""
    from postproc.robot import kinematics

    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # tool pointing down
    T[:3, 3] = base_T_wobj[:3, :3] @ np.array([0.15, 0.1, 0.5]) + base_T_wobj[:3, 3]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        q = kinematics.ik(cell.robot, (T @ np.linalg.inv(cell.flange_T_tcp))[None])[0]
    q = q[np.isfinite(q).all(axis=1)]
    assert q.size
    return q[:1]
