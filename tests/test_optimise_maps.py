"""The plan's γ map is bounded for any path length (docs/method.md §6): a path of at most
``MAP_ROWS`` points keeps one row per point, exactly; a longer one at most ``MAP_ROWS`` rows, each
the worst value of its points (smallest κ, most severe reason), with every count over the whole
map exact, built from the store a chunk at a time; the plot, the preview and the report of such a
plan show what the whole map would give."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from map_plans import make_plan
from test_cli_infeasible import FAR
from test_optimise_search import wavy_path

from postproc.cl.reader import read_toolpath
from postproc.errors import UnreachableError
from postproc.optimise import maps
from postproc.optimise.maps import (
    DISPLAY_COLUMNS,
    MAP_ROWS,
    bin_edges,
    full_map,
    gamma_map,
    map_point_edges,
    reduce_map,
)
from postproc.optimise.plan import REASONS, GammaMap, Reason
from postproc.optimise.search import optimise
from postproc.report.report import infeasible_points
from postproc.robot.cell import default_cell_path, load_cell

SEVERITY = [0, 7, 6, 5, 4, 3, 1, 2]  # by code: unreachable worst ... collision, joint step least


def random_map(n: int, m: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``(kappa (n, m) float32, reason (n, m) uint8)`` with every reason, points infeasible for every
    γ, and feasible cells without a κ (not evaluated)."""
    rng = np.random.default_rng(seed)
    kappa = rng.uniform(0.1, 1.0, (n, m)).astype(np.float32)
    reason = rng.choice(8, size=(n, m), p=[0.72, 0.04, 0.04, 0.04, 0.04, 0.04, 0.04, 0.04]).astype(np.uint8)
    dead = rng.choice(n, size=max(n // 50, 1), replace=False)
    reason[dead] = rng.choice([1, 2, 6], size=(dead.size, m)).astype(np.uint8)
    kappa[reason != 0] = np.nan
    kappa[rng.random((n, m)) < 0.01] = np.nan  # feasible but not evaluated
    return kappa, reason


def worst(kappa: np.ndarray, reason: np.ndarray) -> tuple[np.float32, int]:
    """The map's rule by brute force: smallest κ (NaN if none) and most severe reason of a block."""
    k = np.float32(np.nanmin(kappa)) if np.isfinite(kappa).any() else np.float32(np.nan)
    return k, max(reason.ravel().tolist(), key=lambda c: SEVERITY[c])


def assert_each_cell_is_the_worst_of_its_block(k, r, pe, ge, kappa, reason) -> None:  # type: ignore[no-untyped-def]
    """Shown cell (i, j) of ``k, r`` holds the worst of the full map's block ``pe[i]:pe[i+1]`` ×
    ``ge[j]:ge[j+1]`` of ``kappa, reason``."""
    for i in range(pe.size - 1):
        for j in range(ge.size - 1):
            block = np.s_[pe[i]:pe[i + 1], ge[j]:ge[j + 1]]
            want_k, want_r = worst(kappa[block], reason[block])
            np.testing.assert_equal(k[i, j], want_k)
            assert r[i, j] == want_r

def whole(kappa: np.ndarray, reason: np.ndarray, monkeypatch: pytest.MonkeyPatch) -> GammaMap:
    """The map with one row per point, whatever its length (the reference)."""
    with monkeypatch.context() as mp:
        mp.setattr(maps, "MAP_ROWS", kappa.shape[0])
        return full_map(kappa, reason)


def assert_same_counts(got: GammaMap, ref: GammaMap) -> None:
    np.testing.assert_array_equal(got.counts, ref.counts)
    assert got.not_evaluated == ref.not_evaluated and got.kappa_range == ref.kappa_range
    np.testing.assert_array_equal(got.infeasible, ref.infeasible)
    np.testing.assert_array_equal(got.infeasible_counts, ref.infeasible_counts)


def test_a_path_of_at_most_map_rows_points_keeps_its_map_exactly() -> None:
    kappa, reason = random_map(500, 36)
    gmap = full_map(kappa, reason)
    np.testing.assert_array_equal(gmap.kappa, kappa)
    np.testing.assert_array_equal(gmap.reason, reason)
    np.testing.assert_array_equal(gmap.point_edges, np.arange(501))
    np.testing.assert_array_equal(gmap.counts, np.bincount(reason.ravel(), minlength=len(REASONS)))
    assert gmap.not_evaluated == int(np.sum(np.isnan(kappa) & (reason == 0)))
    assert gmap.kappa_range == (float(np.nanmin(kappa)), float(np.nanmax(kappa)))
    dead = np.flatnonzero(np.all(reason != 0, axis=1))
    np.testing.assert_array_equal(gmap.infeasible, dead)
    for p, row in zip(dead, gmap.infeasible_counts, strict=True):
        np.testing.assert_array_equal(row, np.bincount(reason[p], minlength=len(REASONS)))


def test_a_longer_path_has_at_most_map_rows_rows_each_the_worst_of_its_points(monkeypatch) -> None:
    monkeypatch.setattr(maps, "MAP_ROWS", 60)
    monkeypatch.setattr(maps, "DISPLAY_COLUMNS", (14, 5))
    kappa, reason = random_map(1003, 24, seed=1)
    gmap = full_map(kappa, reason)
    edges = gmap.point_edges
    assert gmap.kappa.shape == gmap.reason.shape == (edges.size - 1, 24) and edges.size - 1 <= 60
    assert edges[0] == 0 and edges[-1] == 1003 and gmap.points == 1003
    for i in range(edges.size - 1):  # every row is its bin of the whole map, reduced
        for j in range(24):
            k, r = worst(kappa[edges[i]:edges[i + 1], j], reason[edges[i]:edges[i + 1], j])
            np.testing.assert_equal(gmap.kappa[i, j], k)
            assert gmap.reason[i, j] == r
    assert_same_counts(gmap, whole(kappa, reason, monkeypatch))  # counted over every cell


def test_the_map_rows_of_a_long_path_refine_the_plots_and_the_previews_columns() -> None:
    for n in (MAP_ROWS + 1, 123_457, 1_000_000, 10**7):
        edges = map_point_edges(n)
        assert edges.size - 1 <= MAP_ROWS and edges[0] == 0 and edges[-1] == n
        assert np.all(np.diff(edges) > 0)
        for c in DISPLAY_COLUMNS:
            assert np.isin(bin_edges(n, c), edges).all(), (n, c)
    np.testing.assert_array_equal(map_point_edges(MAP_ROWS), np.arange(MAP_ROWS + 1))


def test_readers_reduce_bins_of_bins_as_from_the_whole_map(monkeypatch) -> None:
    monkeypatch.setattr(maps, "MAP_ROWS", 80)
    monkeypatch.setattr(maps, "DISPLAY_COLUMNS", (14, 5))
    kappa, reason = random_map(2000, 30, seed=2)
    binned, ref = full_map(kappa, reason), whole(kappa, reason, monkeypatch)
    for cols in maps.DISPLAY_COLUMNS:  # the readers' resolutions: exactly the whole map's picture
        for got, want in zip(reduce_map(binned, cols, 7), reduce_map(ref, cols, 7), strict=True):
            np.testing.assert_array_equal(got, want)
    k, r, pe, ge = reduce_map(binned, 33, 7)  # any other: bins of whole rows, still the worst
    assert np.isin(pe, binned.point_edges).all() and pe.size - 1 <= 33
    assert_each_cell_is_the_worst_of_its_block(k, r, pe, ge, kappa, reason)


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 400), m=st.integers(1, 12), rows=st.integers(1, 60), display=st.integers(1, 25),
    cols=st.integers(1, 40), gbins=st.integers(1, 12), seed=st.integers(0, 2**32 - 1),
)
def test_every_shown_cell_of_a_binned_map_is_the_worst_of_its_points(n, m, rows, display, cols, gbins, seed):
    kappa, reason = random_map(n, m, seed)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(maps, "MAP_ROWS", rows)
        mp.setattr(maps, "DISPLAY_COLUMNS", (display,))
        gmap = full_map(kappa, reason)
        k, r, pe, ge = reduce_map(gmap, cols, gbins)
        shown = reduce_map(gmap, display, gbins)[2]
    assert gmap.kappa.shape[0] == n if n <= rows else gmap.kappa.shape[0] <= rows
    assert pe[0] == 0 and pe[-1] == n and pe.size - 1 <= cols and np.isin(pe, gmap.point_edges).all()
    if rows > display or n <= rows:  # room for the display bins: that reader is exact
        np.testing.assert_array_equal(shown, bin_edges(n, display))
    assert_each_cell_is_the_worst_of_its_block(k, r, pe, ge, kappa, reason)


class FakeStore:
    """A store of ``kappa (B, N, M)`` and ``reason (B, N, M)`` that records what is read."""

    def __init__(self, kappa: np.ndarray, reason: np.ndarray) -> None:
        self.k, self.reason, self.M = kappa, reason, kappa.shape[2]
        self.reads: list[tuple[int, int]] = []

    def kappa(self, b: int, lo: int, hi: int) -> np.ndarray:
        return self.k[b, lo:hi]

    def reasons(self, lo: int, hi: int) -> np.ndarray:
        self.reads.append((lo, hi))
        return self.reason[:, lo:hi]  # a view, as the whole store gives


def test_the_map_is_read_from_the_store_a_chunk_at_a_time_and_equals_the_whole_map(monkeypatch) -> None:
    monkeypatch.setattr(maps, "CHUNK", 64)
    monkeypatch.setattr(maps, "MAP_ROWS", 50)
    monkeypatch.setattr(maps, "DISPLAY_COLUMNS", (9, 4))
    rng = np.random.default_rng(3)
    n, m = 1500, 20
    pairs = [random_map(n, m, seed=s) for s in (4, 5)]
    store = FakeStore(np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs]))
    before = store.reason.copy()
    branch = np.repeat([0, 1, 0, 1], [400, 37, 700, 363])
    reach = rng.random((n, m)) < 0.8
    asked: list[tuple[int, int]] = []

    def reach_rows(a: int, z: int) -> np.ndarray:
        asked.append((a, z))
        return reach[a:z]

    gmap = gamma_map(store, branch, reach_rows)  # type: ignore[arg-type]
    # the map the old way: the whole (N, M) arrays, "joint step" where feasible but not reachable
    kappa = store.k[branch, np.arange(n)]
    reason = store.reason[branch, np.arange(n)].copy()
    reason[(reason == Reason.FEASIBLE) & ~reach] = Reason.JOINT_STEP
    ref = full_map(kappa, reason)
    np.testing.assert_array_equal(gmap.kappa, ref.kappa)
    np.testing.assert_array_equal(gmap.reason, ref.reason)
    np.testing.assert_array_equal(gmap.point_edges, ref.point_edges)
    assert_same_counts(gmap, whole(kappa, reason, monkeypatch))
    assert gmap.kappa.shape[0] <= 50
    assert asked == store.reads and max(z - a for a, z in asked) <= 64  # O(CHUNK × M) at a time
    assert sorted(asked) == asked and asked[0][0] == 0 and asked[-1][1] == n
    np.testing.assert_array_equal(store.reason, before)  # the store is never written


def test_a_map_is_refused_when_its_parts_disagree() -> None:
    kappa, reason = random_map(10, 4)
    gmap = full_map(kappa, reason)
    with pytest.raises(ValueError, match="point_edges"):
        dataclasses.replace(gmap, point_edges=np.array([0, 5, 5, 10]))
    with pytest.raises(ValueError, match="counts"):
        dataclasses.replace(gmap, counts=gmap.counts + 1)
    with pytest.raises(ValueError, match="codes outside"):
        full_map(kappa, np.full_like(reason, 9))


# ------------------------------------------------------------------ plans longer than MAP_ROWS


@pytest.fixture
def short_rows(monkeypatch):
    """MAP_ROWS small, so that a test plan of ~100 points is "long"."""
    monkeypatch.setattr(maps, "MAP_ROWS", 40)
    monkeypatch.setattr(maps, "DISPLAY_COLUMNS", (12, 5))
    return monkeypatch


def test_the_optimisers_plan_of_a_long_path_has_a_bounded_map_with_the_whole_maps_counts(short_rows):
    tp = wavy_path(n=120, rapid_every=30)
    with short_rows.context() as mp:
        mp.setattr(maps, "MAP_ROWS", 10**6)
        ref = optimise(tp, load_cell(default_cell_path("kuka")))
    plan = optimise(tp, load_cell(default_cell_path("kuka")))
    np.testing.assert_array_equal(plan.gamma, ref.gamma)  # the map changes nothing else
    gmap, full = plan.gamma_map, ref.gamma_map
    assert full.kappa.shape[0] == 120 and gmap.kappa.shape[0] <= 40 and gmap.points == 120
    assert_same_counts(gmap, full)
    binned = full_map(full.kappa, full.reason)  # the whole map binned afterwards: the same rows
    np.testing.assert_array_equal(gmap.kappa, binned.kappa)
    np.testing.assert_array_equal(gmap.reason, binned.reason)


def test_the_report_of_a_failed_long_path_lists_every_infeasible_point_exactly(short_rows):
    short_rows.setattr(maps, "MAP_ROWS", 3)  # 7 points in 3 rows: no point has its own row
    tp = read_toolpath(FAR, name="far.cls")
    with pytest.raises(UnreachableError) as binned:
        optimise(tp, load_cell(default_cell_path("kuka")))
    short_rows.undo()
    with pytest.raises(UnreachableError) as ref:
        optimise(tp, load_cell(default_cell_path("kuka")))
    plan, full = binned.value.plan, ref.value.plan
    assert plan is not None and full is not None
    assert plan.gamma_map.kappa.shape[0] == 3 and full.gamma_map.kappa.shape[0] == 7
    assert infeasible_points(plan) == infeasible_points(full) != []
    assert_same_counts(plan.gamma_map, full.gamma_map)


def test_plot_and_preview_of_a_long_plan_are_those_of_its_whole_map(monkeypatch) -> None:
    pytest.importorskip("matplotlib")
    from postproc.report.plot import render_plot
    from postproc.report.preview_data import preview_data
    from postproc.report.report import build_report

    monkeypatch.setattr(maps, "MAP_ROWS", 2500)  # 3000 points binned into rows that refine 1400 and 400
    plan = make_plan(n=3000, step_deg=5.0)
    monkeypatch.undo()
    ref = make_plan(n=3000, step_deg=5.0)
    assert plan.gamma_map.kappa.shape[0] <= 2500 < ref.gamma_map.kappa.shape[0]
    assert render_plot(plan, "png", dpi=40) == render_plot(ref, "png", dpi=40)
    got, want = preview_data(plan), preview_data(ref)
    for field in ("map_kappa", "map_reason", "map_point_edges", "map_gamma_edges"):
        np.testing.assert_array_equal(getattr(got, field), getattr(want, field))
    opts = {"input_name": "x.cls", "input_sha256": "0" * 64, "options": {}, "stage_seconds": {}}
    assert build_report(plan, **opts)["infeasible"] == build_report(ref, **opts)["infeasible"]


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 300), m=st.integers(1, 9), rows=st.integers(1, 40), seed=st.integers(0, 2**32 - 1))
def test_a_map_folded_piece_by_piece_is_the_map_of_its_chunks(n, m, rows, seed):
    """``maps.Piece``: any split of the points into consecutive pieces, folded apart (as ``choose``
    folds each segment of a windowed run before the plan's branch is known) and combined, gives the
    map of the whole, rows, counts and the points without a feasible γ included."""
    kappa, reason = random_map(n, m, seed)
    rng = np.random.default_rng(seed)
    cuts = np.unique(np.r_[0, np.sort(rng.integers(1, n + 1, size=rng.integers(0, 6))), n])
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(maps, "MAP_ROWS", rows)
        mp.setattr(maps, "DISPLAY_COLUMNS", (max(1, rows // 3),))
        ref = full_map(kappa, reason)
        spans = zip(cuts[:-1].tolist(), cuts[1:].tolist(), strict=True)
        pieces = [maps.map_piece(n, m, a, kappa[a:z], reason[a:z]) for a, z in spans]
        got = maps.map_of_pieces(n, m, pieces)
        with pytest.raises(ValueError, match="chunk"):  # out of order, or not covering the path
            maps.map_of_pieces(n, m, pieces[::-1] if len(pieces) > 1 else [])
    for f in dataclasses.fields(GammaMap):
        a, b = getattr(ref, f.name), getattr(got, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
        else:
            assert a == b, f.name
