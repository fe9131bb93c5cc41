"""A programme resumed at its first changed row gives what solving it again from its start gives,
bit for bit (values, paths, reachable γ and the forward state kept for the next resume), and a
kept state is never used across a change it did not see."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_cell
from test_optimise_dp import random_instance
from test_optimise_search import wavy_path

from postproc.optimise import choose, collide, dp, evaluate
from postproc.optimise.plan import Reason
from postproc.optimise.problem import Timings, build_problem

D = 2
PENALTY = 1e-3


def _changed(kappa, rng, rows, gain=False):
    """``kappa`` with a few γ of each of ``rows`` made infeasible (and, with ``gain``, one
    infeasible γ of the first made feasible again)."""
    out = kappa.copy()
    M = kappa.shape[1]
    for r in rows:
        out[r, rng.choice(M, size=3, replace=False)] = np.nan
    if gain and rows:
        dead = np.flatnonzero(np.isnan(out[rows[0]]))
        if dead.size:
            out[rows[0], dead[0]] = np.float32(0.5)
    return out


def _instances(seed, lengths, M=9):
    return [random_instance(seed * 100 + i, L, M, D, p_infeasible=0.1, p_blocked=0.1)
            for i, L in enumerate(lengths)]


def _assert_same(got, want, objective):
    (v, p, r), fw, _ = got
    (v1, p1, r1), fw1, _ = want
    assert v == v1 or (np.isneginf(v) and np.isneginf(v1))
    if objective == "sum":
        np.testing.assert_array_equal(p, p1)
        np.testing.assert_array_equal(r, r1)
    assert (fw is None) == (fw1 is None)
    if fw is not None:
        np.testing.assert_array_equal(fw.feasible, fw1.feasible)
        np.testing.assert_array_equal(fw.saved, fw1.saved)
        if objective == "sum":
            np.testing.assert_array_equal(fw.back, fw1.back)
            np.testing.assert_array_equal(fw.path, fw1.path)
            np.testing.assert_array_equal(fw.reach, fw1.reach)
        assert fw.value == fw1.value or (np.isneginf(fw.value) and np.isneginf(fw1.value))


@pytest.mark.parametrize("objective", ["sum", "maxmin"])
@pytest.mark.parametrize("seed", range(8))
def test_a_resumed_batch_equals_the_batch_solved_from_its_start(objective, seed):
    rng = np.random.default_rng(seed)
    lengths = [3, 15, 16, 17, 40, 64, 90, 120, 130]
    jobs = _instances(seed, lengths)
    keep = [True] * len(jobs)
    first = dp.solve_kept(jobs, D, PENALTY, objective, keep=keep)
    forwards = [fw for _, fw, _ in first]
    # changes at random rows: none, the first, the last, several, and one that makes a γ feasible
    changed = []
    for i, (k, m) in enumerate(jobs):
        L = k.shape[0]
        pick = [[], [0], [L - 1], sorted(rng.choice(L, size=min(L, 3), replace=False).tolist())][i % 4]
        changed.append((_changed(k, rng, pick, gain=i % 3 == 0), m))
    got = dp.solve_kept(changed, D, PENALTY, objective, resume=forwards, keep=keep)
    want = dp.solve_kept(changed, D, PENALTY, objective, keep=keep)
    for g, w in zip(got, want, strict=True):
        _assert_same(g, w, objective)
    # the solutions are solve_many's, and each job took only the rows from its checkpoint on
    for (sol, _, rows), plain, (k, _), fw in zip(got, dp.solve_many(changed, D, PENALTY, objective),
                                              changed, forwards, strict=True):
        _assert_same((sol, None, 0), (plain, None, 0), objective)
        r = dp.first_change(fw, k)
        L = k.shape[0]
        assert rows == (0 if r == L else L - dp.CHECKPOINT * ((r - 1) // dp.CHECKPOINT) if r else L)
    assert sum(rows for _, _, rows in got) < sum(rows for _, _, rows in want)


@pytest.mark.parametrize("objective", ["sum", "maxmin"])
def test_resuming_twice_in_a_row_equals_solving_from_the_start(objective):
    rng = np.random.default_rng(7)
    jobs = _instances(7, [70, 80, 100])
    keep = [True] * len(jobs)
    now = dp.solve_kept(jobs, D, PENALTY, objective, keep=keep)
    for _ in range(4):
        jobs = [(_changed(k, rng, [int(rng.integers(k.shape[0]))]), m) for k, m in jobs]
        now = dp.solve_kept(jobs, D, PENALTY, objective, resume=[fw for _, fw, _ in now], keep=keep)
        for g, w in zip(now, dp.solve_kept(jobs, D, PENALTY, objective, keep=keep), strict=True):
            _assert_same(g, w, objective)


def test_a_forward_state_of_other_parameters_or_length_is_not_resumed_from():
    rng = np.random.default_rng(3)
    (k, m), = _instances(3, [60])
    (_, fw, _), = dp.solve_kept([(k, m)], D, PENALTY, "sum", keep=[True])
    k2 = _changed(k, rng, [50])
    assert dp.first_change(fw, k2) == 50
    for args in ((D, PENALTY * 2, "sum", None), (D, PENALTY, "sum", 0.3), (1, PENALTY, "sum", None)):
        (_, _, rows), = dp.solve_kept([(k2, m)], *args, resume=[fw])
        assert rows == 60  # from the start
    (_, _, rows), = dp.solve_kept([(k2[:59], m[:59])], D, PENALTY, "sum", resume=[fw])
    assert rows == 59
    (_, _, rows), = dp.solve_kept([(k2, m)], D, PENALTY, "sum", resume=[fw])
    assert rows == 60 - 48


def _solved_problem():
    problem = build_problem(wavy_path(n=150, rapid_every=50), make_cell(), threads=1)
    store = evaluate.evaluate(problem, Timings())
    segs = problem.segments()
    solved: choose.Solved = {}
    choose.choose(problem, store, segs, solved, keep=True)
    return problem, store, segs, solved


def _mark(store, points, M):
    for j in points:
        reason = np.zeros((8, M), dtype=np.uint8)
        reason[:, ::3] = Reason.COLLISION  # every third γ on every branch (where feasible)
        store.forbid(j, reason)


def _same_choice(a, b):
    np.testing.assert_array_equal(a.branch, b.branch)
    assert a.paths.keys() == b.paths.keys()
    for key in a.paths:
        np.testing.assert_array_equal(a.paths[key], b.paths[key])
        np.testing.assert_array_equal(a.reach[key], b.reach[key])


def test_a_mark_before_the_reported_point_is_not_skipped_by_the_resume(monkeypatch):
    """The collision rounds report the marked points (``collide._drop_stale``); a mark the
    report does not name (here at a row before the named one) must still be solved from: the
    resume row is the first row whose feasible γ changed, whatever was reported."""
    problem, store, segs, solved = _solved_problem()
    rows: list[int] = []
    kept = dp.solve_kept

    def counted(*args, **kwargs):
        out = kept(*args, **kwargs)
        rows.extend(r for _, _, r in out)
        return out

    monkeypatch.setattr(dp, "solve_kept", counted)
    lo, hi = max(segs, key=lambda s: s[1] - s[0])
    early, late = lo + 3, hi - 5
    _mark(store, [early, late], problem.M)
    collide._drop_stale(solved, np.array([late]))  # only the later point named
    got = choose.choose(problem, store, segs, solved, keep=True)
    resumed = list(rows)
    fresh = evaluate.evaluate(problem, Timings())
    _mark(fresh, [early, late], problem.M)
    want = choose.choose(problem, fresh, segs, {}, keep=True)
    _same_choice(got, want)
    assert resumed and max(resumed) == hi - lo  # from the segment's start: row 3 < CHECKPOINT
    # a mark late in the segment alone resumes near its end
    rows.clear()
    _mark(store, [late - 1], problem.M)
    _mark(fresh, [late - 1], problem.M)
    collide._drop_stale(solved, np.array([late - 1]))
    got = choose.choose(problem, store, segs, solved, keep=True)
    assert rows and max(rows) < (hi - lo) // 2
    _same_choice(got, choose.choose(problem, fresh, segs, {}, keep=True))


def test_a_kept_state_is_not_used_once_the_masks_were_edited():
    problem, store, segs, solved = _solved_problem()
    lo, hi = max(segs, key=lambda s: s[1] - s[0])
    b = int(np.flatnonzero(store.alive_in(lo, hi))[0])
    _mark(store, [hi - 3], problem.M)
    m = store.masks(b, lo, hi).copy()
    m[hi - lo - 40 :] &= m.dtype.type(1 << problem.D)  # only "stay" near the end: a real change
    store.set_masks(b, lo, hi, m)
    collide._drop_stale(solved, np.array([hi - 3]))
    got = choose.choose(problem, store, segs, solved, keep=True)
    fresh = evaluate.evaluate(problem, Timings())
    _mark(fresh, [hi - 3], problem.M)
    fresh.set_masks(b, lo, hi, m)
    _same_choice(got, choose.choose(problem, fresh, segs, {}, keep=True))


def test_the_kept_states_stay_within_their_budget(monkeypatch):
    problem = build_problem(wavy_path(n=150, rapid_every=50), make_cell(), threads=1)
    store = evaluate.evaluate(problem, Timings())
    segs = problem.segments()
    one = max(dp.forward_bytes(hi - lo, problem.M, problem.objective) for lo, hi in segs)
    monkeypatch.setattr(choose, "KEEP_BYTES", one)
    solved: choose.Solved = {}
    choose.choose(problem, store, segs, solved, keep=True)
    assert 0 < choose._kept_bytes(solved) <= one
    solved2: choose.Solved = {}
    choose.choose(problem, store, segs, solved2)  # not asked to keep
    assert choose._kept_bytes(solved2) == 0
