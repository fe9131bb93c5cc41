"""The preview page in a real browser: headless Chromium (the Debian package) opens it from a file URL
with the network off, draws the robot in the 3D canvas, and the slider shows the plan's CL line and
axis values. Driven by Playwright's Python client with the system's Chromium (no browser download).
Skipped, with the reason, where Chromium or Playwright is not installed; `.ci/run` installs both.
"""

from __future__ import annotations

import dataclasses
import io
import re
from pathlib import Path

import numpy as np
import pytest
from chromium import READY, find_chromium, open_chromium

from postproc.cl.reader import read_toolpath
from postproc.optimise.search import optimise
from postproc.robot.cell import default_cell_path, load_cell

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "nx_3plus2.cls"
CHROMIUM = find_chromium()

if CHROMIUM is None:
    pytest.skip("no Chromium installed (Debian: apt-get install chromium); .ci/run installs it",
                allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed (test extras)")
pytest.importorskip("plotly", reason="the preview page needs the optional extra 'preview' (plotly)")
mpl_image = pytest.importorskip("matplotlib.image")

from postproc.report.preview import decode_array, read_payload, write_preview  # noqa: E402


@pytest.fixture(scope="module")
def plan():
    return optimise(read_toolpath(SAMPLE), load_cell(default_cell_path("kuka")))


@pytest.fixture(scope="module")
def page_file(plan, tmp_path_factory):
    path = tmp_path_factory.mktemp("browser") / "part.html"
    write_preview(plan, path, source_text=SAMPLE.read_text())
    return path


@pytest.fixture(scope="module")
def browser_page(page_file, tmp_path_factory):
    """The page opened in headless Chromium, offline; yields (page, requests, errors)."""
    profile = tmp_path_factory.mktemp("chromium-profile")
    with sync_api.sync_playwright() as pw:
        context = open_chromium(pw, profile, CHROMIUM)
        requests: list[str] = []
        errors: list[str] = []
        context.on("request", lambda r: requests.append(r.url))
        page = context.new_page()
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(page_file.as_uri())
        page.wait_for_function(READY, timeout=60_000)
        yield page, requests, errors
        context.close()


def _png(data: bytes) -> np.ndarray:
    return np.rint(mpl_image.imread(io.BytesIO(data))[..., :3] * 255).astype(np.int16)


def _robot_pixels(img: np.ndarray) -> int:
    """Pixels of the robot's orange (shaded: red well above blue, green between)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(np.count_nonzero((r - b > 90) & (g > b + 20) & (r > g + 30)))


def _select(page, k: int) -> dict[str, str]:
    """Move the slider to ``k`` through the DOM (an input event, as a user's drag) and read the
    texts the page shows then, in the same call (the page writes them in the event handler)."""
    return page.evaluate("""k => { const s = document.getElementById('slider');
        s.value = String(k); s.dispatchEvent(new Event('input', {bubbles: true}));
        const out = {slider: s.value};
        for (const id of ['where', 'cl-line', 'v-gamma', 'v-kappa', 'v-q0', 'v-q1', 'v-q2', 'v-q3',
                          'v-q4', 'v-q5', 'g-q0', 'g-q1', 'g-q2', 'g-q3', 'g-q4', 'g-q5'])
            out[id] = document.getElementById(id).textContent;
        return out; }""", k)


def _point(where: str) -> int:
    """The 0-based CL point of the page's "point P of N" line."""
    match = re.match(r"point ([\d ]+) of", where)
    assert match, where
    return int(match.group(1).replace(" ", "")) - 1


def test_page_opens_offline_from_the_file_alone(browser_page, page_file):
    page, requests, errors = browser_page
    assert errors == []
    assert page.evaluate("document.documentElement.dataset.error") is None
    assert set(requests) == {page_file.as_uri()}


def test_scene_canvas_shows_the_robot_and_the_path(browser_page, plan):
    page, _, _ = browser_page
    img = _png(page.locator("#view3d").screenshot())
    background = np.median(img.reshape(-1, 3), axis=0)
    drawn = np.any(np.abs(img - background) > 40, axis=-1)
    assert drawn.mean() > 0.05, f"only {drawn.mean():.1%} of the 3D view differs from its background"
    assert _robot_pixels(img) > 2000
    # The path's κ colours (viridis: green-blue, r low) are there too.
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    assert np.count_nonzero((g > r + 40) & (b > r) & (g > 80)) > 20


def test_slider_shows_the_cl_line_and_axis_values_of_the_plan(browser_page, plan):
    page, _, _ = browser_page
    rows = SAMPLE.read_text().splitlines()
    ghost = plan.baselines["min_motion"]
    count = page.evaluate("window.postprocPreview.count")
    for k in (0, count // 3, count - 1):
        shown = _select(page, k)
        p = _point(shown["where"])
        assert shown["slider"] == str(k)
        assert shown["cl-line"] == rows[plan.toolpath.line[p] - 1].strip()
        for j in range(6):
            assert shown[f"v-q{j}"] == f"{np.rad2deg(plan.q[p, j]):.3f}"
            assert shown[f"g-q{j}"] == f"{np.rad2deg(ghost.q[p, j]):.3f}"
        assert shown["v-gamma"] == f"{np.rad2deg(plan.gamma[p]):.2f}"
        assert shown["v-kappa"] == f"{plan.kappa[p]:.4f}"
    assert p == len(plan) - 1


def _shot(page, k: int) -> np.ndarray:
    """The 3D view after the page has drawn shown point ``k`` (show() resolves after the draw)."""
    page.evaluate("k => window.postprocPreview.show(k)", k)
    page.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    return _png(page.locator("#view3d").screenshot())


def test_slider_moves_the_robot_in_the_canvas(browser_page, page_file, plan):
    page, _, _ = browser_page
    shown = decode_array(read_payload(page_file.read_bytes())["shown"]).astype(np.int64)
    a1 = plan.q[shown, 0]
    a, b = np.unravel_index(np.argmax(np.abs(a1[:, None] - a1[None, :])), (len(shown), len(shown)))
    assert abs(a1[a] - a1[b]) > np.deg2rad(5)  # the arm swings between them
    before, after = _shot(page, int(a)), _shot(page, int(b))
    assert _point(page.text_content("#where") or "") == shown[b]
    changed = np.any(np.abs(after - before) > 40, axis=-1).mean()
    assert changed > 0.002, f"the 3D view changed in {changed:.2%} of its pixels"
    assert _robot_pixels(after) > 2000


def test_play_advances_the_slider_and_pause_stops_it(browser_page):
    page, _, _ = browser_page
    page.evaluate("window.postprocPreview.show(0)")
    page.evaluate("document.getElementById('play').click()")  # through the DOM, as a user's click
    page.wait_for_function("+document.getElementById('slider').value >= 2", timeout=30_000)
    assert page.text_content("#play").strip().endswith("pause")
    page.evaluate("document.getElementById('play').click()")
    stopped = page.input_value("#slider")
    page.wait_for_timeout(500)
    assert page.input_value("#slider") == stopped
    assert page.text_content("#play").strip().endswith("play")


def test_clearance_text_says_no_obstacles_in_a_cell_without_them(browser_page):
    page, _, _ = browser_page
    page.evaluate("window.postprocPreview.show(0)")
    assert page.text_content("#clearance") == "clearance: no obstacles in this cell"
    assert page.text_content("#ghost-clearance") == ""


def _expected_clearance(c, s: int) -> str:
    """The clearance line for shown pose ``s``: nearest obstacle first with its nearest part, then
    the others; a value at or above the query's exact range is a bound (≥, no part named), one ≤ 0
    a collision."""
    order = np.argsort(c.clearance[s], kind="stable")
    items = []
    for j in order:
        v = float(c.clearance[s, j])
        bound = v >= c.exact_below
        items.append((v, bound, c.obstacles[j], None if bound else c.parts[c.part[s, j]]))

    def mm(v: float, bound: bool) -> str:
        return ("≥ " if bound else "") + f"{v * 1e3:.1f} mm"

    v, bound, obstacle, part = items[0]
    who = f"{part} to {obstacle}" if part else obstacle
    out = (f"collision: {part} in {obstacle}, {-v * 1e3:.1f} mm deep" if v <= 0
           else f"clearance {mm(v, bound)}: {who}")
    for v, bound, obstacle, part in items[1:]:
        out += f" · {obstacle}" + (f": collision, {-v * 1e3:.1f} mm deep" if v <= 0 else f" {mm(v, bound)}")
        out += f" ({part})" if part else ""
    return out


def test_clearance_text_names_the_nearest_part_and_obstacle(browser_page, tmp_path):
    from postproc.report.preview_collision import clearance_function
    from postproc.report.preview_data import preview_data

    cell = load_cell(ROOT / "samples" / "cells" / "kr500_fixture.toml")
    # planned without the collision check (the 3+2 sample does not fit this cell at every point),
    # shown with it
    off = dataclasses.replace(cell, collision=dataclasses.replace(cell.collision, enabled=False))
    plan = dataclasses.replace(optimise(read_toolpath(SAMPLE), off), cell=cell)
    path = tmp_path / "fixture.html"
    write_preview(plan, path, source_text=SAMPLE.read_text())
    data = preview_data(plan, clearance=clearance_function(plan))
    c, g = data.clearance, data.ghost_clearance
    assert c is not None and g is not None and set(c.obstacles) == {"table", "part", "fixture"}
    lowest = int(np.argmin(c.smallest()))
    picks = sorted({0, lowest, len(c) // 2, len(c) - 1})
    page = browser_page[0].context.new_page()  # a second page in the same offline browser
    try:
        page.goto(path.as_uri())
        page.wait_for_function(READY, timeout=60_000)
        for s in picks:
            page.evaluate("k => window.postprocPreview.show(k)", s)
            assert page.text_content("#clearance") == _expected_clearance(c, s)
            ghost = page.text_content("#ghost-clearance")
            if np.isnan(g.clearance[s]).all():
                assert ghost == "ghost: clearance: no pose at this point"
            else:
                assert ghost == "ghost: " + _expected_clearance(g, s)
    finally:
        page.close()
