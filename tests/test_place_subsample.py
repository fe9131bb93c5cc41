"""The coarse search's subsample keeps every segment's ends, the path's extremes in position and in
tool axis, and spreads the rest; its weights and summed joint-step limits are exact."""

from __future__ import annotations

import numpy as np

from postproc.place.subsample import DIRECTIONS, choose, summed_steps


def path(n: int = 3000, seed: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    p = np.cumsum(rng.normal(0.0, 0.002, (n, 3)), axis=0)
    z = rng.normal(0.0, 0.3, (n, 3)) + np.array([0.0, 0.0, -1.0])
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    seg = np.cumsum(rng.random(n) < 0.01).astype(np.int32)
    return p, z, seg


def test_every_segment_keeps_its_first_and_last_point() -> None:
    p, z, seg = path()
    sub = choose(p, z, seg)
    starts = np.flatnonzero(np.r_[True, seg[1:] != seg[:-1]])
    ends = np.r_[starts[1:] - 1, len(seg) - 1]
    assert set(starts) <= set(sub.index.tolist()) and set(ends) <= set(sub.index.tolist())


def test_the_extremes_in_position_and_tool_axis_are_kept() -> None:
    p, z, seg = path()
    sub = choose(p, z, seg)
    kept = set(sub.index.tolist())
    for d in DIRECTIONS:
        assert int(np.argmax(p @ d)) in kept
        assert int(np.argmax(z @ d)) in kept
    # so the subsample reaches as far as the path along every direction
    assert np.allclose((p[sub.index] @ DIRECTIONS.T).max(axis=0), (p @ DIRECTIONS.T).max(axis=0))


def test_weights_count_every_point_once_within_its_segment() -> None:
    p, z, seg = path()
    sub = choose(p, z, seg, budget=200)
    assert sub.weight.sum() == len(p)
    assert 200 <= len(sub) <= 200 + 2 * (seg.max() + 1) + 2 * len(DIRECTIONS)
    # the gap is the distance to the previous subsample point of the same segment
    same = np.r_[False, seg[sub.index][1:] == seg[sub.index][:-1]]
    assert np.array_equal(sub.gap[same], np.diff(sub.index)[same[1:]])
    assert (sub.gap[~same] == 0).all()


def test_summed_steps_are_the_sums_over_the_skipped_path_steps() -> None:
    p, z, seg = path(800)
    rng = np.random.default_rng(0)
    lim = rng.random((len(p), 6))
    lim[np.r_[True, seg[1:] != seg[:-1]]] = np.inf  # the optimiser's limits: inf at segment starts
    sub = choose(p, z, seg, budget=60)
    got = summed_steps(lim, sub)
    for k, j in enumerate(sub.index.tolist()):
        if sub.gap[k] == 0:
            assert np.isinf(got[k]).all()
        else:
            assert np.allclose(got[k], lim[j - sub.gap[k] + 1 : j + 1].sum(axis=0))


def test_the_subsample_is_deterministic() -> None:
    p, z, seg = path()
    a, b = choose(p, z, seg), choose(p.copy(), z.copy(), seg.copy())
    assert np.array_equal(a.index, b.index) and np.array_equal(a.weight, b.weight)
