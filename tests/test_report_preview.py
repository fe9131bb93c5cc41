"""The 3D preview page's data: what the page poses at every shown point is the plan's robot on the
CL path (checked with the flange kinematics and the CL file itself, not with the code that wrote it),
every point stays in the κ colouring, the special points are always on the slider, the page is one
self-contained file, and without plotly the user is told what to install."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest

from postproc.cl.reader import read_toolpath
from postproc.errors import TargetError
from postproc.optimise.maps import reduce_map
from postproc.optimise.search import optimise
from postproc.report.preview import decode_array, read_payload, render_page, write_preview
from postproc.report.preview_collision import PoseClearance
from postproc.report.preview_data import (
    MAP_COLUMNS,
    MAP_ROWS,
    MAX_SHOWN,
    path_in_base,
    preview_data,
    reconfiguration_points,
    shown_points,
)
from postproc.report.preview_shapes import STATIC, box, capsule, cylinder, kinematic_solids, robot_scale
from postproc.robot import kinematics
from postproc.robot.cell import default_cell_path, load_cell
from postproc.robot.links import link_frames

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "nx_3plus2.cls"
NEEDS_PLOTLY = "the preview page needs the optional extra 'preview' (plotly)"


@pytest.fixture()
def plotly():
    return pytest.importorskip("plotly", reason=NEEDS_PLOTLY)


@pytest.fixture(scope="module")
def plan():
    return optimise(read_toolpath(SAMPLE), load_cell(default_cell_path("kuka")))


@pytest.fixture(scope="module")
def page(plan, tmp_path_factory):
    pytest.importorskip("plotly", reason=NEEDS_PLOTLY)
    path = tmp_path_factory.mktemp("preview") / "part.html"
    write_preview(plan, path, source_text=SAMPLE.read_text())
    html = path.read_text(encoding="utf-8")
    return html, read_payload(html)


def _frames(payload, key):
    """(K, L, 4, 4) from the page's rows of [R | t]."""
    rows = decode_array(payload[key]).astype(np.float64)  # (K, L, 12)
    out = np.zeros(rows.shape[:2] + (4, 4))
    out[..., :3, :] = rows.reshape(rows.shape[:2] + (3, 4))
    out[..., 3, 3] = 1.0
    return out


def test_page_poses_put_the_tool_tip_on_the_cl_point_with_the_tool_axis(plan, page):
    _, payload = page
    shown = decode_array(payload["shown"]).astype(np.int64)
    frames = _frames(payload, "frames")
    cell, tp = plan.cell, plan.toolpath
    # The flange frame of the page is the robot's flange (forward kinematics, not robot.links).
    flange = kinematics.fk(cell.robot, plan.q[shown])
    assert np.allclose(frames[:, -1], flange, atol=2e-6)  # float32 on the page: ~1e-7 relative
    # ... and the tool frame it carries sits on the CL point of the file, tool axis z = -(i, j, k).
    tcp = frames[:, -1] @ cell.flange_T_tcp
    base_T_mcs = np.asarray(plan.base_T_mcs)[tp.op[shown]]
    tip = np.einsum("kij,kj->ki", base_T_mcs[:, :3, :3], tp.xyz[shown]) + base_T_mcs[:, :3, 3]
    axis = np.einsum("kij,kj->ki", base_T_mcs[:, :3, :3], tp.axis[shown])
    assert np.max(np.linalg.norm(tcp[:, :3, 3] - tip, axis=1)) < 1e-5
    assert np.allclose(tcp[:, :3, 2], -axis, atol=1e-5)
    # The path the page draws is the same points, all of them.
    xyz = decode_array(payload["path"]["xyz"]).reshape(-1, 3)
    assert xyz.shape == (len(plan), 3)
    assert np.allclose(xyz[shown], tip, atol=1e-6)


def test_page_link_frames_are_the_kinematics_of_plan_and_ghost(plan, page):
    _, payload = page
    shown = decode_array(payload["shown"]).astype(np.int64)
    ghost = plan.baselines["min_motion"]
    assert payload["ghost_name"] == "min_motion"
    assert np.allclose(_frames(payload, "frames"), link_frames(plan.cell.robot, plan.q[shown]), atol=2e-6)
    assert np.allclose(_frames(payload, "ghost_frames"), link_frames(plan.cell.robot, ghost.q[shown]),
                       atol=2e-6, equal_nan=True)
    # Consecutive link frames of one pose are joined by the robot's fixed link lengths (rigid links).
    frames = _frames(payload, "frames")
    opw = plan.cell.robot.opw
    assert np.allclose(np.linalg.norm(frames[:, 3, :3, 3] - frames[:, 2, :3, 3], axis=1), opw.c2, atol=1e-5)
    assert np.allclose(np.linalg.norm(frames[:, 6, :3, 3] - frames[:, 5, :3, 3], axis=1), opw.c4, atol=1e-5)


def test_page_text_values_are_the_plan_in_degrees_and_the_cl_lines_of_the_file(plan, page):
    _, payload = page
    shown = decode_array(payload["shown"]).astype(np.int64)
    assert np.array_equal(decode_array(payload["q_deg"]), np.rad2deg(plan.q[shown]))
    assert np.array_equal(decode_array(payload["gamma_deg"]), np.rad2deg(plan.gamma[shown]))
    assert np.array_equal(decode_array(payload["kappa"]), plan.kappa[shown])
    ghost = plan.baselines["min_motion"]
    assert np.array_equal(decode_array(payload["ghost_q_deg"]), np.rad2deg(ghost.q[shown]))
    rows = SAMPLE.read_text().splitlines()
    lines = plan.toolpath.line[shown]
    assert payload["cl_text"] == [rows[ln - 1].strip() for ln in lines]
    assert payload["cl_text"][0].startswith(("GOTO", "RAPID", "FROM"))


def test_special_points_are_always_on_the_slider(plan, page):
    _, payload = page
    shown = decode_array(payload["shown"]).astype(np.int64)
    starts = plan.segment_starts()
    reconf = reconfiguration_points(plan)
    assert payload["segment_starts"] == starts.tolist()
    assert payload["reconfigurations"] == reconf.tolist()
    assert set(starts) <= set(shown) and set(reconf) <= set(shown)
    assert payload["weakest"] in set(shown.tolist())
    cutting = ~np.isin(plan.toolpath.kind, [0, 5, 6])
    assert plan.kappa[payload["weakest"]] == np.nanmin(np.where(cutting, plan.kappa, np.nan))


def test_reconfigurations_are_the_plans_reconfigure_transitions():
    """The page marks where the plan reconfigures (its ``reconfigure`` transitions, at the point
    where the retract leaves the path), not a rule of its own: a tool change that changes the
    branch is not one."""
    plan = optimise(read_toolpath(ROOT / "tests" / "cases" / "emit_two_ops.cls"),
                    load_cell(default_cell_path("kuka")))
    expected = [t.before - 1 for t in plan.transitions if t.reason == "reconfigure"]
    assert expected  # the case reconfigures once
    reconf = reconfiguration_points(plan)
    assert reconf.tolist() == expected
    assert set((reconf + 1).tolist()) <= set(plan.segment_starts().tolist())  # a new segment after it
    tool_changes = {t.before - 1 for t in plan.transitions if t.reason == "tool_change"}
    assert tool_changes and not tool_changes & set(reconf.tolist())
    data = preview_data(plan)
    assert data.reconfigurations.tolist() == expected and set(expected) <= set(data.shown.tolist())


def test_every_point_keeps_its_kappa_while_the_slider_is_subsampled():
    rng = np.random.default_rng(3)
    n = 60_000
    keep = np.r_[17, rng.choice(n, 300, replace=False)]
    shown = shown_points(n, keep, MAX_SHOWN)
    assert len(shown) <= MAX_SHOWN + 2
    assert set(keep) <= set(shown) and shown[0] == 0 and shown[-1] == n - 1
    assert np.all(np.diff(shown) > 0)
    # More special points than the slider can take: the first ones (weakest, reconfigurations) stay.
    many = np.r_[5, 7, np.arange(0, n, 3)]
    shown = shown_points(n, many, 1000)
    assert len(shown) <= 1000 + 2 and {5, 7} <= set(shown)
    assert np.max(np.diff(shown)) < 3 * n / 500  # the rest evenly along the path
    assert np.array_equal(shown_points(10, [4] * 5000, 4), [0, 4, 8, 9])  # repeats count once


def test_large_path_gives_a_bounded_page_with_every_point_in_the_colouring(plotly):
    from map_plans import make_plan

    plan = make_plan(n=30_000)
    data = preview_data(plan)
    assert data.path_xyz.shape == (30_000, 3) and data.path_kappa.shape == (30_000,)
    assert len(data) <= MAX_SHOWN + 2
    assert data.map_kappa.shape[0] <= MAP_COLUMNS and data.map_kappa.shape[1] <= MAP_ROWS
    kappa, reason, _, _ = reduce_map(plan.gamma_map, MAP_COLUMNS, MAP_ROWS)
    assert np.array_equal(data.map_reason, reason)
    assert np.array_equal(data.map_kappa, kappa, equal_nan=True)
    html = render_page(data)
    assert len(html) < 12e6
    payload = read_payload(html)
    assert np.allclose(decode_array(payload["path"]["kappa"]), plan.kappa, equal_nan=True)


def test_page_is_one_self_contained_file(page):
    html, _ = page
    assert not re.search(r"<(script|link|img|iframe)\b[^>]*\b(src|href)\s*=", html, re.I)
    assert "@import" not in html and "url(http" not in html
    assert html.count('id="preview-data"') == 1


def test_cl_text_cannot_break_out_of_the_page_data(plan, plotly):
    evil = "</script><script>alert(1)</script><!--"
    text = "\n".join([evil] * (int(plan.toolpath.line.max()) + 1))
    html = render_page(preview_data(plan, source_text=text)).decode("utf-8")
    assert evil not in html
    assert set(read_payload(html)["cl_text"]) == {evil}


def test_clearance_is_asked_for_the_shown_poses_and_shown_in_mm(plan, plotly):
    robot = plan.cell.robot
    asked = []

    def flange_height(q):  # a stand-in obstacle: the floor at z = 0 of the base
        asked.append(q)
        h = kinematics.fk(robot, q)[:, 2, 3]
        return PoseClearance(h[:, None], np.zeros((len(q), 1), np.int16), ("floor",), ("flange",), np.inf)

    data = preview_data(plan, clearance=flange_height)
    q, ghost_q = asked  # the plan's shown poses, then the ghost's that exist
    assert np.array_equal(q, plan.q[data.shown])
    ghost = plan.baselines["min_motion"].q[data.shown]
    has_pose = np.isfinite(ghost).all(axis=1)
    assert np.array_equal(ghost_q, ghost[has_pose])
    payload = read_payload(render_page(data))
    expected = 1e3 * kinematics.fk(robot, plan.q[data.shown])[:, 2, 3]
    assert np.allclose(decode_array(payload["clearance_mm"]), expected)
    c = payload["clearance"]
    assert c["obstacles"] == ["floor"] and c["parts"] == ["flange"] and c["exact_below_mm"] is None
    assert np.allclose(decode_array(c["mm"]), expected[:, None])
    assert (decode_array(c["part"]) == 0).all()
    g = decode_array(payload["ghost_clearance"]["mm"])[:, 0]
    assert np.allclose(g[has_pose], 1e3 * kinematics.fk(robot, ghost[has_pose])[:, 2, 3])
    assert np.isnan(g[~has_pose]).all()
    bare = read_payload(render_page(preview_data(plan)))
    assert bare["clearance_mm"] is None and bare["clearance"] is None and bare["ghost_clearance"] is None


def test_path_in_base_follows_each_operations_frame(plan):
    tp = plan.toolpath
    xyz = path_in_base(plan)
    for i in (0, len(tp) // 2, len(tp) - 1):
        T = np.asarray(plan.base_T_mcs)[tp.op[i]]
        assert np.allclose(xyz[i], T[:3, :3] @ tp.xyz[i] + T[:3, 3])


def test_capsule_and_cylinder_meshes_lie_on_their_surfaces():
    a, b, r = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.4, 0.1]), 0.07
    u = (b - a) / np.linalg.norm(b - a)

    def dist_to_segment(p):
        t = np.clip((p - a) @ u, 0.0, np.linalg.norm(b - a))
        return np.linalg.norm(p - (a + t[:, None] * u), axis=1)

    cap = capsule("c", 2, a, b, r)
    assert np.allclose(dist_to_segment(cap.vertices.astype(float)), r, atol=1e-6)
    cyl = cylinder("z", 3, a, b, r)
    d = dist_to_segment(cyl.vertices.astype(float))
    assert np.all(d <= r + 1e-6)
    assert cap.faces.max() < len(cap.vertices) and cyl.faces.max() < len(cyl.vertices)


def test_box_mesh_is_closed_faces_outwards_and_sits_on_its_pose():
    pose = np.eye(4)
    c, s = np.cos(0.3), np.sin(0.3)
    pose[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    pose[:3, 3] = [1.0, -0.5, 0.2]
    size = np.array([0.4, 0.2, 0.1])
    b = box("fixture", STATIC, pose, size)
    v = b.vertices.astype(float)
    local = (v - pose[:3, 3]) @ pose[:3, :3]
    assert np.allclose(np.abs(local), size / 2, atol=1e-6)
    tri = v[b.faces]  # (12, 3, 3)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    outward = (tri.mean(axis=1) - pose[:3, 3])
    assert np.all(np.einsum("ij,ij->i", normal, outward) > 0)
    # closed: every edge is shared by exactly two triangles, once in each direction
    edges = np.concatenate([b.faces[:, [0, 1]], b.faces[:, [1, 2]], b.faces[:, [2, 0]]])
    assert len({tuple(e) for e in edges.tolist()}) == 36
    assert {tuple(e) for e in edges.tolist()} == {tuple(e[::-1]) for e in edges.tolist()}


def test_simple_solids_stay_with_their_links_and_span_the_arm(plan):
    robot = plan.cell.robot
    zero = link_frames(robot, np.zeros(6))[0]
    solids = kinematic_solids(zero, robot_scale(robot.opw))
    assert {s.frame for s in solids} == set(range(zero.shape[0]))
    assert all(s.frame != STATIC for s in solids)
    # At any pose, the solids of link 2 (the lower arm) reach from the A2 axis to the A3 axis.
    q = np.deg2rad([20.0, -60.0, 100.0, 30.0, 40.0, -10.0])
    frames = link_frames(robot, q)[0]
    lower = np.concatenate([s.vertices for s in solids if s.frame == 2]).astype(float)
    world = lower @ frames[2, :3, :3].T + frames[2, :3, 3]
    along = (world - frames[2, :3, 3]) @ frames[2, :3, 2]
    assert along.min() < 0.0 and along.max() > robot.opw.c2


def test_missing_plotly_is_a_clear_error_and_writes_nothing(plan, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "plotly", None)
    monkeypatch.setitem(sys.modules, "plotly.offline", None)
    target = tmp_path / "p.html"
    with pytest.raises(TargetError, match=r"pip install 'postproc\[preview\]'"):
        write_preview(plan, target)
    assert not target.exists()


def test_cli_writes_the_preview_beside_the_program(tmp_path, plotly):
    from postproc.cli import main

    out = tmp_path / "out"
    code = main([str(SAMPLE), "-o", f"{out}/", "--preview", str(out / "part.html"), "-q"])
    assert code == 0
    payload = read_payload((out / "part.html").read_text(encoding="utf-8"))
    assert payload["n_points"] == len(read_toolpath(SAMPLE))
    assert any(p.suffix == ".src" for p in out.iterdir())


def test_cli_refuses_a_preview_name_that_is_not_html_before_any_work(tmp_path, capsys):
    from postproc.cli import main

    code = main([str(SAMPLE), "-o", f"{tmp_path}/", "--preview", str(tmp_path / "part.png")])
    err = capsys.readouterr().err
    assert code == 1
    name = tmp_path / "part.png"
    assert err.strip().splitlines() == [f"postproc: --preview {name}: expected an .html file name"]
    assert list(tmp_path.iterdir()) == []
