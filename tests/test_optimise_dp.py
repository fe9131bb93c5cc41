"""The dynamic programmes are exact: they match brute-force enumeration of every γ sequence."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from postproc.optimise import baseline_paths, dp


def random_instance(seed: int, L: int, M: int, D: int, p_infeasible: float = 0.2, p_blocked: float = 0.2):
    rng = np.random.default_rng(seed)
    kappa = rng.uniform(0.1, 1.0, size=(L, M)).astype(np.float32)
    kappa[rng.random((L, M)) < p_infeasible] = np.nan
    bits = rng.random((L, M, 2 * D + 1)) >= p_blocked
    masks = np.zeros((L, M), dtype=np.uint64)
    for k in range(2 * D + 1):
        masks |= bits[..., k].astype(np.uint64) << np.uint64(k)
    return kappa, masks


def allowed(masks, D, M, j, g_prev, g):
    shift = (g_prev - g) % M  # predecessor = g + shift
    if shift > M // 2:
        shift -= M
    if abs(shift) > D:
        return False
    return bool((int(masks[j, g]) >> (shift + D)) & 1)


def cyclic(a, b, M):
    d = abs(a - b) % M
    return min(d, M - d)


def brute(kappa, masks, D, penalty, objective="sum"):
    L, M = kappa.shape
    best, best_seq = -np.inf, None
    for seq in itertools.product(range(M), repeat=L):
        vals = [kappa[j, g] for j, g in enumerate(seq)]
        if any(np.isnan(v) for v in vals):
            continue
        if not all(allowed(masks, D, M, j, seq[j - 1], seq[j]) for j in range(1, L)):
            continue
        s = float(np.sum(np.float32(vals), dtype=np.float32))
        pen = penalty * sum(cyclic(seq[j - 1], seq[j], M) for j in range(1, L))
        score = (min(vals), s - pen) if objective == "maxmin" else s - pen
        if best_seq is None or score > best:
            best, best_seq = score, seq
    return best, best_seq


@pytest.mark.parametrize("seed", range(12))
def test_sum_viterbi_finds_the_brute_force_optimum(seed):
    L, M, D = 5, 7, 2
    kappa, masks = random_instance(seed, L, M, D)
    best, seq = brute(kappa, masks, D, 1e-3)
    value, path = dp.viterbi_sum(kappa[None], masks[None], D, 1e-3)
    if seq is None:
        assert value[0] == -np.inf and (path == -1).all()
        return
    assert value[0] == pytest.approx(best, abs=1e-5)
    # the path the DP returns is feasible and achieves the value
    p = path[0]
    assert all(allowed(masks, D, M, j, p[j - 1], p[j]) for j in range(1, L))
    got = float(np.sum(kappa[np.arange(L), p])) - 1e-3 * sum(cyclic(p[j - 1], p[j], M) for j in range(1, L))
    assert got == pytest.approx(best, abs=1e-5)


@pytest.mark.parametrize("seed", range(12))
def test_maxmin_finds_the_brute_force_lexicographic_optimum(seed):
    L, M, D = 5, 6, 1
    kappa, masks = random_instance(seed + 100, L, M, D, p_infeasible=0.15, p_blocked=0.1)
    best, seq = brute(kappa, masks, D, 0.0, objective="maxmin")
    tau = dp.bottleneck(kappa[None], masks[None], D)[0]
    if seq is None:
        assert tau == -np.inf
        return
    assert tau == pytest.approx(best[0], abs=1e-7)
    value, path = dp.viterbi_sum(kappa[None], masks[None], D, 0.0, floor=tau)
    assert value[0] == pytest.approx(best[1], abs=1e-5)
    assert np.nanmin(kappa[np.arange(L), path[0]]) == pytest.approx(best[0], abs=1e-7)


def test_batch_axis_solves_independent_instances():
    a = random_instance(1, 6, 8, 2)
    b = random_instance(2, 6, 8, 2)
    k = np.stack([a[0], b[0]])
    m = np.stack([a[1], b[1]])
    v, p = dp.viterbi_sum(k, m, 2, 1e-3)
    va, pa = dp.viterbi_sum(a[0][None], a[1][None], 2, 1e-3)
    vb, pb = dp.viterbi_sum(b[0][None], b[1][None], 2, 1e-3)
    assert v[0] == va[0] and v[1] == vb[0]
    np.testing.assert_array_equal(p[0], pa[0])
    np.testing.assert_array_equal(p[1], pb[0])


def test_step_masks_compare_wide_joints_modulo_a_turn():
    # joint 6 (index 5) goes from +179° to -179°: a 2° step for a wide joint, 358° otherwise
    q_prev = np.zeros((6, 1, 3))
    q = np.zeros((6, 1, 3))
    q_prev[5] = np.deg2rad(179.0)
    q[5] = np.deg2rad(-179.0)
    lim = np.full((1, 6), np.deg2rad(3.0))
    wide = np.zeros(6, dtype=bool)
    assert dp.step_masks(q_prev, q, lim, wide, 1)[0, 0] == 0
    wide[5] = True
    # all three predecessor offsets see the same values (constant in g): bits 0..2 set
    assert dp.step_masks(q_prev, q, lim, wide, 1)[0, 0] == 0b111


def test_step_masks_band_offsets_point_at_the_right_predecessor():
    M = 8
    q_prev = np.zeros((6, 1, M))
    q_prev[0, 0, :] = np.arange(M) * 0.1  # joint 1 grows with g
    q = q_prev.copy()
    lim = np.full((1, 6), 0.05)
    m = dp.step_masks(q_prev, q, lim, np.zeros(6, dtype=bool), 2)
    # only the predecessor with the same g (shift 0 -> bit D=2) matches (except wrap-around)
    assert int(m[0, 3]) == 0b00100


def test_greedy_constant_and_min_motion_are_feasible_and_no_better_than_the_dp():
    for seed in range(6):
        kappa, masks = random_instance(seed + 7, 8, 10, 2, p_infeasible=0.1, p_blocked=0.1)
        value, path = dp.viterbi_sum(kappa[None], masks[None], 2, 0.0)
        if not np.isfinite(value[0]):
            continue
        for p in (baseline_paths.greedy(kappa, masks, 2), baseline_paths.best_constant(kappa, masks, 2)):
            ok = p >= 0
            if ok.all():
                assert all(allowed(masks, 2, 10, j, p[j - 1], p[j]) for j in range(1, 8))
                assert float(np.sum(kappa[np.arange(8), p])) <= value[0] + 1e-5
        cost = np.where(
            np.stack([((masks >> np.uint64(k)) & np.uint64(1)).astype(bool) for k in range(5)], axis=1),
            np.float32(1.0),
            np.float32(np.inf),
        ).astype(np.float32)
        feas = ~np.isnan(kappa)
        mm = baseline_paths.min_motion([(cost[:3], feas[:3]), (cost[3:], feas[3:])], 2)
        assert (mm >= 0).all()
        assert all(allowed(masks, 2, 10, j, mm[j - 1], mm[j]) for j in range(1, 8))


def test_best_constant_picks_the_largest_feasible_sum():
    kappa = np.array([[1.0, 2.0, 3.0], [1.0, 2.0, np.nan], [1.0, 2.0, 3.0]], dtype=np.float32)
    masks = np.full((3, 3), 0b111, dtype=np.uint64)
    assert baseline_paths.best_constant(kappa, masks, 1).tolist() == [1, 1, 1]


def test_step_masks_equal_a_direct_comparison_of_every_pair():
    """The bound that skips joints must not change any bit: compare with the definition."""
    rng = np.random.default_rng(5)
    L, M, D = 6, 24, 3
    g = np.linspace(0, 2 * np.pi, M, endpoint=False)
    q_prev = np.stack(
        [np.sin(g * (i + 1) / 2 + rng.uniform(0, 6, size=(L, 1))) * (0.2 + 0.5 * i) for i in range(6)]
    )
    q = q_prev + rng.normal(scale=0.03, size=q_prev.shape)
    wide = np.array([True, False, False, True, False, True])
    for arr in (q, q_prev):
        arr[wide] = (arr[wide] + np.pi) % (2 * np.pi) - np.pi
    lim = rng.uniform(0.01, 0.4, size=(L, 6))
    got = dp.step_masks(q_prev, q, lim, wide, D)
    for j in range(L):
        for gg in range(M):
            for k in range(2 * D + 1):
                gp = (gg + k - D) % M
                d = np.abs(q[:, j, gg] - q_prev[:, j, gp])
                d[wide] = np.minimum(d[wide], 2 * np.pi - d[wide])
                expect = bool(np.all(d <= lim[j] - dp.STEP_SLACK))
                assert bool((int(got[j, gg]) >> k) & 1) == expect


def test_viterbi_reach_output_equals_reachable():
    for seed in range(5):
        kappa, masks = random_instance(seed + 50, 9, 11, 2, p_infeasible=0.3, p_blocked=0.4)
        reach = np.zeros((1, 9, 11), dtype=bool)
        dp.viterbi_sum(kappa[None], masks[None], 2, 1e-3, reach=reach)
        np.testing.assert_array_equal(reach[0], dp.reachable(kappa, masks, 2))


def test_batched_segments_give_the_same_values_and_paths_as_one_by_one():
    jobs = [random_instance(s, L, 9, 2) for s, L in ((1, 3), (2, 5), (3, 7), (4, 12), (5, 1), (6, 6))]
    res = dp.solve_many(jobs, 2, 1e-3, "sum")
    for (k, m), (v, p, r) in zip(jobs, res, strict=True):
        v1, p1 = dp.viterbi_sum(k[None], m[None], 2, 1e-3)
        assert v == pytest.approx(v1[0], abs=1e-5) or (v == v1[0] == -np.inf)
        if np.isfinite(v):
            np.testing.assert_array_equal(p, p1[0])
            np.testing.assert_array_equal(r, dp.reachable(k, m, 2))
    res = dp.solve_many(jobs, 2, 0.0, "maxmin")
    for (k, m), (v, _, _) in zip(jobs, res, strict=True):
        assert v == dp.bottleneck(k[None], m[None], 2)[0]


@pytest.mark.parametrize("D", [1, 5, 7])
def test_the_mask_table_gives_the_numbers_of_the_bit_by_bit_unpacking(D, monkeypatch):
    """The additive masks are read from a table of every mask value (``dp.TABLE_BITS``); the
    programmes' values, paths and reach are those of unpacking them bit by bit, bits beyond the
    band ignored as there."""
    dtype = dp.mask_dtype(D)
    beyond = dtype(1 << (2 * D + 1)) if 2 * D + 1 < 16 else dtype(0)
    jobs = []
    for i, L in enumerate((30, 50)):
        k, m = random_instance(D * 10 + i, L, 40, D, p_infeasible=0.1, p_blocked=0.1)
        jobs.append((k, m.astype(dtype) | beyond))
    table = [dp.solve_many(jobs, D, 1e-3, obj) for obj in ("sum", "maxmin")]
    monkeypatch.setattr(dp, "TABLE_BITS", 0)
    plain = [dp.solve_many(jobs, D, 1e-3, obj) for obj in ("sum", "maxmin")]
    for t_res, p_res in zip(table, plain, strict=True):
        for (v, p, r), (v1, p1, r1) in zip(t_res, p_res, strict=True):
            assert v == v1 or (np.isneginf(v) and np.isneginf(v1))
            if p is not None:
                np.testing.assert_array_equal(p, p1)
                np.testing.assert_array_equal(r, r1)
