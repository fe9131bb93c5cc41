"""The collision model on the preview page: the robot's capsules and the tool's bodies move with
their link frames, the cell's obstacles sit where the cell puts them, and the clearance the page
shows is the collision query's."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from postproc.cl.reader import read_toolpath
from postproc.collision.model import cutter_from_toolpath, prepare
from postproc.collision.query import EXACT_BELOW, check_joints, clearance_by_obstacle
from postproc.optimise.search import optimise
from postproc.report.preview_collision import clearance_function, obstacle_solids, robot_solids, tool_solids
from postproc.report.preview_data import preview_data
from postproc.report.preview_shapes import STATIC
from postproc.robot.cell import load_cell
from postproc.robot.links import link_frames

ROOT = Path(__file__).resolve().parents[1]
CELL = ROOT / "samples" / "cells" / "kr500_fixture.toml"
SAMPLE = ROOT / "samples" / "nx_3plus2.cls"


@pytest.fixture(scope="module")
def cell():
    return load_cell(CELL)


def test_robot_capsules_and_tool_bodies_become_solids_on_their_frames(cell):
    tp = read_toolpath(SAMPLE)
    arm, tool = robot_solids(cell), tool_solids(cell, cutter_from_toolpath(tp))
    assert arm is not None and tool is not None
    caps = cell.robot.capsules
    assert [s.name for s in arm] == list(caps.names)
    assert {"cutter", "holder", "spindle body", "bracket"} <= {s.name for s in tool}
    assert all(0 <= s.frame <= 6 for s in arm) and all(s.frame == 6 for s in tool)
    solids = arm
    # A capsule's mesh lies on its surface in its link frame: at any pose, in the base frame, every
    # vertex is one radius from the capsule's segment placed by robot.links.
    q = np.deg2rad([10.0, -70.0, 95.0, 20.0, 35.0, -15.0])
    frames = link_frames(cell.robot, q)[0]
    for k in range(len(caps.names)):
        T = frames[int(caps.link[k])]
        a, b = T[:3, :3] @ caps.a[k] + T[:3, 3], T[:3, :3] @ caps.b[k] + T[:3, 3]
        v = solids[k].vertices.astype(float) @ T[:3, :3].T + T[:3, 3]
        u = b - a
        t = np.clip((v - a) @ u / max(u @ u, 1e-12), 0.0, 1.0)
        d = np.linalg.norm(v - (a + t[:, None] * u), axis=1)
        assert np.allclose(d, caps.radius[k], atol=1e-5)


def test_tool_bodies_sit_on_the_tool_axis_where_the_cell_puts_them(cell):
    tool = {s.name: s for s in tool_solids(cell, (0.010, 0.075))}
    ft = cell.flange_T_tcp
    # "spindle body": a 150 mm cylinder from 180 to 360 mm up the tool from the tip
    v = (tool["spindle body"].vertices.astype(float) - ft[:3, 3]) @ ft[:3, :3]  # in the tcp frame
    assert np.allclose(np.hypot(v[:, 0], v[:, 1]).max(), 0.075, atol=1e-6)
    assert np.isclose(v[:, 2].min(), -0.36, atol=1e-6) and np.isclose(v[:, 2].max(), -0.18, atol=1e-6)
    cutter = (tool["cutter"].vertices.astype(float) - ft[:3, 3]) @ ft[:3, :3]
    assert np.isclose(cutter[:, 2].min(), -0.075, atol=1e-6)
    assert np.isclose(cutter[:, 2].max(), 0.0, atol=1e-6)


def test_a_cell_without_collision_keys_gets_capsules_and_simple_spindle_solids():
    from postproc.report.preview_data import default_solids
    from postproc.robot.cell import default_cell_path

    plain = load_cell(default_cell_path("kuka"))
    assert tool_solids(plain, None) is None and obstacle_solids(plain) == ()
    plan = optimise(read_toolpath(SAMPLE), plain)
    names = [s.name for s in default_solids(plan)]
    assert names[: len(plain.robot.capsules.names)] == list(plain.robot.capsules.names)
    assert {"tool", "spindle"} <= set(names)
    assert clearance_function(plan) is None


def test_obstacles_sit_in_the_base_frame_where_the_cell_puts_them(cell):
    solids = {s.name: s for s in obstacle_solids(cell)}
    assert set(solids) == {o.name for o in cell.collision.obstacles}
    assert all(s.frame == STATIC for s in solids.values())
    table = solids["table"].vertices.astype(float)
    # the table: 1400 x 1200 x 300 mm centred at (150, 100, -400) mm in the part frame
    centre = cell.base_T_wobj[:3, :3] @ np.array([0.15, 0.1, -0.4]) + cell.base_T_wobj[:3, 3]
    assert np.allclose(table.mean(axis=0), centre, atol=1e-6)
    assert np.isclose(table[:, 2].max() - table[:, 2].min(), 0.3, atol=1e-6)


def test_page_clearance_is_the_collision_query_at_the_shown_poses(cell):
    # planned without the collision check (the 3+2 sample does not fit this cell at every point),
    # shown with it
    off = dataclasses.replace(cell, collision=dataclasses.replace(cell.collision, enabled=False))
    plan = dataclasses.replace(optimise(read_toolpath(SAMPLE), off), cell=cell)
    clearance = clearance_function(plan)
    assert clearance is not None
    data = preview_data(plan, clearance=clearance)
    model = prepare(cell, cutter_from_toolpath(plan.toolpath))
    q = plan.q[data.shown]
    c = data.clearance
    assert c is not None and c.obstacles == model.env.names and c.parts == model.part_names
    for j, per in enumerate(clearance_by_obstacle(model, q)):  # one column per obstacle
        assert np.allclose(c.clearance[:, j], per.clearance) and np.array_equal(c.part[:, j], per.part)
    # where the query resolves the distance, the nearest obstacle and part are the whole query's
    whole = check_joints(model, q)
    near = whole.clearance < EXACT_BELOW
    assert near.any()
    assert np.allclose(c.smallest()[near], whole.clearance[near], atol=1e-6)
    j = np.argmin(c.clearance, axis=1)
    assert np.array_equal(j[near], whole.obstacle[near])
    assert np.array_equal(c.part[np.arange(len(j)), j][near], whole.part[near])
    # the ghost (minimum joint motion) at the same points, by the same query
    g = data.ghost_clearance
    ghost_q = plan.baselines["min_motion"].q[data.shown]
    has_pose = np.isfinite(ghost_q).all(axis=1)
    assert g is not None and g.obstacles == c.obstacles and has_pose.any()
    for j, per in enumerate(clearance_by_obstacle(model, ghost_q[has_pose])):
        assert np.allclose(g.clearance[has_pose, j], per.clearance)
    assert np.isnan(g.clearance[~has_pose]).all()


@pytest.mark.parametrize("screen", [0.004, 0.01, 0.03])
def test_screened_smallest_clearance_per_object_is_the_full_querys(cell, screen):
    # the report's figure (collide.summary) screens every pose at a small threshold first: the
    # smallest clearance per object, its pose and robot part are those of the full query, and every
    # value is still a lower bound of the full query's resolved one where that one is resolved
    model = prepare(cell, (0.01, 0.05))
    rng = np.random.default_rng(7)
    home = np.deg2rad([0.0, -60.0, 100.0, 0.0, 50.0, 0.0])
    q = home + rng.normal(0.0, np.deg2rad(25.0), (1500, 6))
    q = q[check_joints(model, q).clearance > 0][:300]  # clear poses, as a plan's are
    full = clearance_by_obstacle(model, q)
    screened = clearance_by_obstacle(model, q, screen=screen)
    assert len(full) == len(screened) == len(model.env.names)
    for a, b in zip(full, screened, strict=True):
        k = int(np.argmin(a.clearance))
        assert int(np.argmin(b.clearance)) == k
        assert b.clearance[k] == a.clearance[k] and b.part[k] == a.part[k] and b.obstacle[k] == a.obstacle[k]
        kept = b.clearance != a.clearance  # not resolved again: above the screen and the object's minimum
        assert np.all(b.clearance[kept] >= min(screen, float(a.clearance[k])))
    mins = [float(a.clearance.min()) for a in full]
    assert min(mins) < screen < max(mins)  # objects nearer than the screen and objects beyond it


def test_a_hint_from_the_pose_tables_gives_the_same_smallest_clearance_per_object(cell):
    # collide.summary passes the plan's pose tables' smallest clearance as a hint: the poses it puts
    # beyond the screen are not screened, and the figures per object are those of the full query
    from postproc.collision.sweep import pose_table

    model = prepare(cell, (0.01, 0.05))
    rng = np.random.default_rng(7)
    home = np.deg2rad([0.0, -60.0, 100.0, 0.0, 50.0, 0.0])
    q = home + rng.normal(0.0, np.deg2rad(25.0), (1500, 6))
    q = q[check_joints(model, q).clearance > 0][:300]
    screen = 0.03
    hint = pose_table(model, q, 0.02)[0].min(axis=1)
    assert (hint >= screen).sum() > 50 and (hint < screen).sum() >= 5  # poses skipped and screened
    full = clearance_by_obstacle(model, q)
    hinted = clearance_by_obstacle(model, q, screen=screen, hint=hint)
    for a, b in zip(full, hinted, strict=True):
        k = int(np.argmin(a.clearance))
        assert int(np.argmin(b.clearance)) == k
        assert b.clearance[k] == a.clearance[k] and b.part[k] == a.part[k] and b.obstacle[k] == a.obstacle[k]
        assert np.all(b.clearance <= np.maximum(a.clearance, hint) + 1e-12)  # never above a bound it had
        skipped = b.part < 0
        assert np.all(b.clearance[skipped] <= hint[skipped])  # the hint kept, never above it
