"""The γ map image: reasons are painted in their colours where the plan says, a large path is reduced
without hiding a bad point, and without matplotlib the user is told how to install it."""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from map_plans import (
    LIMIT_GAMMA_DEG,
    LIMIT_SPAN,
    UNREACHABLE_SPAN,
    WRIST_GAMMA_DEG,
    WRIST_SPAN,
    make_plan,
)

from postproc.errors import TargetError
from postproc.optimise.maps import bin_edges, full_map, reduce_map
from postproc.optimise.plan import REASONS, Reason
from postproc.report.plot import MAX_ROWS, REASON_COLOURS, reduce_series, write_plot

mpl_image = pytest.importorskip("matplotlib.image")


def _close(img, rgb, tol=6):
    """(H, W) mask of pixels within ``tol`` of ``rgb`` (0..255)."""
    return np.all(np.abs(img[..., :3].astype(int) - np.array(rgb)) <= tol, axis=-1)


def _read_png(path):
    img = mpl_image.imread(str(path))  # (H, W, 4) float in 0..1
    return np.rint(img * 255).astype(np.uint8)


def _pixel_columns(fig, ax, x0, x1):
    """Pixel columns (image coordinates) of data x in [x0, x1] on ``ax`` (figure already drawn)."""
    (px0, _), (px1, _) = ax.transData.transform([(x0, 0), (x1, 0)])
    return int(np.ceil(px0)), int(np.floor(px1))


def _pixel_rows(fig, ax, y0, y1):
    h = fig.canvas.get_width_height()[1]
    (_, py0), (_, py1) = ax.transData.transform([(1, y0), (1, y1)])
    return int(np.ceil(h - py1)), int(np.floor(h - py0))  # image rows run top-down


@pytest.fixture(scope="module")
def crafted(tmp_path_factory):
    from postproc.report.plot import build_figure

    plan = make_plan(n=400)
    path = tmp_path_factory.mktemp("plot") / "map.png"
    write_plot(plan, path)
    fig, ax, _ = build_figure(plan)
    fig.canvas.draw()
    return plan, _read_png(path), fig, ax


def test_image_has_the_figure_size(crafted):
    _, img, fig, _ = crafted
    w, h = fig.canvas.get_width_height()
    assert img.shape[:2] == (h, w)


def test_unreachable_stretch_is_painted_grey_exactly_there(crafted):
    _, img, fig, ax = crafted
    a, b = UNREACHABLE_SPAN  # 0-based points [a, b) are x = a+1 .. b
    c0, c1 = _pixel_columns(fig, ax, a + 0.5, b + 0.5)
    r0, r1 = _pixel_rows(fig, ax, -170, 170)
    grey = _close(img, REASON_COLOURS["unreachable"])
    inside = grey[r0:r1, c0 + 2:c1 - 2]
    assert inside.mean() > 0.9  # the whole stretch, every γ (white segment lines excepted)
    # Nowhere else on the map: 40 points to the right are feasible for every γ (a few anti-aliased
    # pixels of the white-on-black γ line may come out grey; a painted cell would be thousands).
    d0, d1 = _pixel_columns(fig, ax, b + 20, b + 60)
    assert grey[r0:r1, d0:d1].mean() < 0.002


def test_joint_limit_and_wrist_bands_are_painted_in_their_colours(crafted):
    _, img, fig, ax = crafted
    for span, band, name in ((LIMIT_SPAN, LIMIT_GAMMA_DEG, "joint limit"),
                             (WRIST_SPAN, WRIST_GAMMA_DEG, "wrist singularity")):
        c0, c1 = _pixel_columns(fig, ax, span[0] + 0.5, span[1] + 0.5)
        r0, r1 = _pixel_rows(fig, ax, band[0], band[1])
        mask = _close(img, REASON_COLOURS[name])
        assert mask[r0 + 2:r1 - 2, c0 + 2:c1 - 2].mean() > 0.95, name
        # Outside the band, in the same columns, the colour is absent (legend excluded: map rows only).
        q0, q1 = _pixel_rows(fig, ax, band[1] + 10, band[1] + 40)
        assert not mask[q0:q1, c0:c1].any(), name


def test_legend_shows_only_the_reasons_present(crafted):
    _, img, *_ = crafted
    for name in ("shoulder singularity", "elbow singularity"):
        assert not _close(img, REASON_COLOURS[name], tol=2).any(), name
    assert _close(img, REASON_COLOURS["unreachable"], tol=2).any()


def test_chosen_gamma_is_drawn_as_a_white_line(crafted):
    plan, img, fig, ax = crafted
    h = fig.canvas.get_width_height()[1]
    hits = 0
    for j in (10, 60, 200, 350):
        g = (np.rad2deg(plan.gamma[j]) + 180) % 360 - 180
        px, py = ax.transData.transform((j + 1, g))
        r, c = int(round(h - py)), int(round(px))
        window = img[r - 2:r + 3, c - 1:c + 2, :3].astype(int)
        hits += bool((window.min(axis=-1) > 235).any())
    assert hits == 4


def test_reason_colours_are_far_from_viridis_and_from_each_other():
    from matplotlib import colormaps

    viridis = colormaps["viridis"](np.linspace(0, 1, 256))[:, :3] * 255
    colours = np.array([REASON_COLOURS[r] for r in REASONS[1:]], dtype=float)
    assert colours.shape == (len(REASONS) - 1, 3)
    dist = np.linalg.norm(colours[:, None, :] - viridis[None, :, :], axis=-1).min(axis=1)
    assert dist.min() > 60, dict(zip(REASONS[1:], dist.round(), strict=True))
    pair = np.linalg.norm(colours[:, None] - colours[None, :], axis=-1)
    assert pair[~np.eye(len(REASONS) - 1, dtype=bool)].min() > 60


def test_reduction_keeps_a_single_bad_point_of_a_large_path():
    n, m = 30_000, 360
    kappa = np.full((n, m), 0.5, dtype=np.float32)
    reason = np.zeros((n, m), dtype=np.uint8)
    kappa[12_345, 77] = 0.01
    reason[777, 200] = Reason.JOINT_STEP
    kappa[777, 200] = np.nan
    k, r, pe, ge = reduce_map(full_map(kappa, reason), 1000, MAX_ROWS)
    assert k.shape == r.shape == (len(pe) - 1, m) and len(pe) - 1 <= 1000 and len(ge) - 1 == m
    col = np.searchsorted(pe, 12_345, side="right") - 1
    assert k.min() == np.float32(0.01) and k[col, 77] == np.float32(0.01)
    assert np.count_nonzero(k < 0.5) == 1
    col = np.searchsorted(pe, 777, side="right") - 1
    assert r[col, 200] == Reason.JOINT_STEP and np.count_nonzero(r) == 1
    assert np.isfinite(k[col, 200])  # the other points of the bin are feasible: their min is shown


def test_reduction_shows_the_most_severe_reason_of_a_bin_and_rows_too():
    kappa = np.full((10, 3600), 0.5, dtype=np.float32)
    reason = np.zeros((10, 3600), dtype=np.uint8)
    reason[3, 1000:1003] = [Reason.JOINT_STEP, Reason.UNREACHABLE, Reason.WRIST]
    reason[4, 2000] = Reason.JOINT_LIMIT
    reason[4, 2001] = Reason.WRIST
    k, r, pe, ge = reduce_map(full_map(kappa, reason), 5, 720)
    assert r.shape == (5, 720) and (ge[1] - ge[0]) == 5
    assert r[1, 1000 // 5] == Reason.UNREACHABLE
    assert r[2, 2000 // 5] == Reason.JOINT_LIMIT
    assert np.count_nonzero(r) == 2


def test_reduce_series_keeps_each_bins_minimum():
    v = np.linspace(1.0, 2.0, 1000)
    v[333] = -5.0
    v[600:620] = np.nan
    edges = bin_edges(1000, 100)
    red = reduce_series(v, edges)
    assert red.shape == (100,) and np.nanmin(red) == -5.0 and red[33] == -5.0 and np.isnan(red[61])
    assert bin_edges(7, 10).tolist() == list(range(8))
    assert bin_edges(0, 10).tolist() == [0]


def test_large_plan_is_drawn_with_its_unreachable_stretch_visible(tmp_path):
    from postproc.report.plot import build_figure

    plan = make_plan(n=12_000)
    path = tmp_path / "big.png"
    write_plot(plan, path)
    img = _read_png(path)
    fig, ax, _ = build_figure(plan)
    fig.canvas.draw()
    a, b = UNREACHABLE_SPAN
    c0, c1 = _pixel_columns(fig, ax, a + 0.5, b + 0.5)
    r0, r1 = _pixel_rows(fig, ax, -170, 170)
    # 40 of 12 000 points: a few px wide, yet there, at every γ.
    grey = _close(img, REASON_COLOURS["unreachable"])[r0:r1, max(c0 - 1, 0):c1 + 2]
    assert grey.any(axis=1).mean() > 0.95


def test_without_matplotlib_the_user_is_told_how_to_install_it(monkeypatch, tmp_path):
    for name in ("matplotlib", "matplotlib.figure", "matplotlib.backends.backend_agg"):
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(TargetError, match=r"pip install 'postproc\[plot\]'"):
        write_plot(make_plan(n=50), tmp_path / "m.png")
    assert os.listdir(tmp_path) == []


def test_unknown_image_type_is_refused_and_svg_pdf_work(tmp_path):
    plan = make_plan(n=60)
    with pytest.raises(TargetError, match=r"\.jpg"):
        write_plot(plan, tmp_path / "m.jpg")
    write_plot(plan, tmp_path / "m.svg")
    write_plot(plan, tmp_path / "m.pdf")
    assert (tmp_path / "m.svg").read_text(encoding="utf-8").lstrip().startswith("<?xml")
    assert (tmp_path / "m.pdf").read_bytes()[:5] == b"%PDF-"
    assert sorted(os.listdir(tmp_path)) == ["m.pdf", "m.svg"]


def test_empty_plan_is_refused(tmp_path):
    from postproc.report.plot import render_plot

    plan = make_plan(n=50)
    import dataclasses

    empty = dataclasses.replace(plan, gamma=plan.gamma[:0])
    with pytest.raises(TargetError, match="no points"):
        render_plot(empty)


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 300), m=st.integers(1, 50), cols=st.integers(1, 80), rows=st.integers(1, 20),
    seed=st.integers(0, 2**32 - 1),
)
def test_every_displayed_cell_is_the_worst_of_its_bin(n, m, cols, rows, seed):
    rng = np.random.default_rng(seed)
    kappa = rng.uniform(0.1, 1.0, (n, m)).astype(np.float32)
    reason = rng.choice(8, size=(n, m), p=[0.65, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05]).astype(np.uint8)
    kappa[reason != 0] = np.nan
    k, r, pe, ge = reduce_map(full_map(kappa, reason), cols, rows)
    assert k.shape == (len(pe) - 1, len(ge) - 1) and len(pe) - 1 <= cols and len(ge) - 1 <= rows
    assert pe[0] == 0 and pe[-1] == n and ge[0] == 0 and ge[-1] == m
    severity = [0, 7, 6, 5, 4, 3, 1, 2]  # unreachable worst ... collision, joint step least
    for i in range(len(pe) - 1):
        for j in range(len(ge) - 1):
            block_k = kappa[pe[i]:pe[i + 1], ge[j]:ge[j + 1]]
            block_r = reason[pe[i]:pe[i + 1], ge[j]:ge[j + 1]]
            want = np.nanmin(block_k) if np.isfinite(block_k).any() else np.nan
            np.testing.assert_equal(k[i, j], want)
            assert r[i, j] == max(block_r.ravel().tolist(), key=lambda c: severity[c])
