"""The optimiser-block query agrees with the per-candidate one, and both with coal where it matters."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from collision_reference import box, capsule_distance
from test_collision_reference import _cell

from postproc.collision.block import check_block
from postproc.collision.model import prepare
from postproc.collision.query import check_joints
from postproc.robot import kinematics as K


def _block(cell: object, P: int, M: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``q (8, 6, P, M)`` and ``check (8, P, M)``: P tool tips near the cell's block and ring, the
    tool axis tilted up to 40°, γ on a grid of M values, all 8 IK branches within the limits."""
    rng = np.random.default_rng(seed)
    robot = cell.robot  # type: ignore[attr-defined]
    tips = np.array([1.3, 0.1, 0.9]) + rng.uniform(-0.35, 0.35, (P, 3))
    tilt = rng.uniform(0, np.deg2rad(40), P)
    az = rng.uniform(-np.pi, np.pi, P)
    z = np.stack([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), -np.cos(tilt)], 1)  # into the part
    x0 = np.cross(z, [0.0, 1.0, 0.0])
    x0 /= np.linalg.norm(x0, axis=1, keepdims=True)
    y0 = np.cross(z, x0)
    g = -np.pi + 2 * np.pi * np.arange(M) / M
    c, s = np.cos(g), np.sin(g)
    T = np.zeros((P, M, 4, 4))
    T[..., :3, 0] = c[None, :, None] * x0[:, None] + s[None, :, None] * y0[:, None]
    T[..., :3, 1] = -s[None, :, None] * x0[:, None] + c[None, :, None] * y0[:, None]
    T[..., :3, 2] = z[:, None]
    T[..., :3, 3] = tips[:, None]
    T[..., 3, 3] = 1.0
    flange = T.reshape(-1, 4, 4) @ np.linalg.inv(cell.flange_T_tcp)  # type: ignore[attr-defined]
    q = np.ascontiguousarray(K.ik(robot, flange))  # (P*M, 8, 6)
    check = K.within_limits(robot, q)  # (P*M, 8)
    q = q.reshape(P, M, 8, 6).transpose(2, 3, 0, 1)
    return np.ascontiguousarray(q), np.ascontiguousarray(check.reshape(P, M, 8).transpose(2, 0, 1))


@pytest.mark.filterwarnings("ignore:.*not verified:postproc.errors.PostprocWarning")
@pytest.mark.parametrize("name", ["kr500_r2800_2", "irb6640_235"])
def test_block_query_never_frees_what_a_candidate_query_finds_in_contact(name: str, tmp_path: Path) -> None:
    cell = _cell(name, tmp_path)
    model = prepare(cell, coarse_band=0.6)
    q, check = _block(cell, 10, 72, seed=4)
    assert check.sum() > 1000
    res = check_block(model, q, check)
    assert res.clearance.shape == check.shape
    assert np.all(np.isinf(res.clearance[~check]))
    qs = np.moveaxis(q, 1, -1)[check]  # (n, 6) the checked candidates
    one = check_joints(model, qs, exact_below=0.2)
    blk = res.clearance[check].astype(float)
    err = 2 * model.env.fields[0].coarse.delta + 0.87 * model.env.fields[0].coarse.h  # type: ignore[union-attr]
    # free in the block => not in contact for the refined per-candidate query (up to its error)
    assert np.all(one.clearance[blk > 0] > -err)
    # clearly free per candidate => free in the block
    assert np.all(blk[one.clearance > err] > 0)
    # a real mix of contact and free candidates
    assert 0.05 < np.mean(blk <= 0) < 0.95
    # where the block says contact against the box, coal agrees within the bound
    env = model.env
    on_box = np.flatnonzero((blk <= 0) & (res.obstacle[check] == 0))
    assert on_box.size > 0
    T = np.linalg.inv(env.box_T_base[0])
    from postproc.robot.links import link_frames

    frames = link_frames(model.robot, qs[on_box[:50]])
    for n, k in enumerate(on_box[:50]):
        part = model.part_names[res.part[check][k]]
        grp = next(g for g in model.groups.values() if part in [model.part_names[i] for i in g.index])
        dmin = np.inf
        for c in np.flatnonzero([model.part_names[i] == part for i in grp.index]):
            f = int(grp.frame[c])
            Fr = frames[n, min(f, 6)] @ (cell.flange_T_tcp if f == 7 else np.eye(4))  # type: ignore[attr-defined]
            a, b = Fr[:3, :3] @ grp.a[c] + Fr[:3, 3], Fr[:3, :3] @ grp.b[c] + Fr[:3, 3]
            dmin = min(dmin, capsule_distance(a, b, float(grp.radius[c]), box(2 * env.box_half[0]), T))
        assert dmin - env.margin[0] <= 1e-9, (k, part, dmin)


@pytest.mark.filterwarnings("ignore:.*not verified:postproc.errors.PostprocWarning")
def test_deciding_with_a_near_band_marks_only_what_is_unproven_clear_or_proven_within_it(
    tmp_path: Path,
) -> None:
    """The search's marking asks ``check_block(..., decide=True)`` at its room and does not refine a
    candidate that an upper bound puts within a near band (``near_below``): what it answers within
    the room and refining would not is within the band by the resolved per-candidate query, and
    nothing that query puts beyond the band (by more than the field's error) is answered within."""
    cell = _cell("kr500_r2800_2", tmp_path)
    model = prepare(cell, coarse_band=0.6)
    q, check = _block(cell, 10, 72, seed=4)
    room, near = 0.004, 0.008
    plain = check_block(model, q, check, exact_below=room, decide=True)
    banded = check_block(model, q, check, exact_below=room, decide=True, near_below=near)
    hit_plain = (plain.clearance <= room) & check
    hit_band = (banded.clearance <= room) & check
    assert 0.05 < hit_plain[check].mean() < 0.95, "a real mix"
    resolved = np.full(check.shape, np.inf)
    resolved[check] = check_joints(model, np.moveaxis(q, 1, -1)[check], exact_below=0.2).clearance
    extra = hit_band & ~hit_plain
    assert np.all(resolved[extra] <= near), "an extra answer is within the near band"
    f = model.env.fields[0]
    err = 2 * f.delta + 0.87 * f.h  # how far below the truth a resolved lower bound may be
    assert not np.any(hit_band & (resolved > room + err)), "nothing clear beyond it is answered within"
    assert hit_band.sum() >= 0.99 * hit_plain.sum()


@pytest.mark.filterwarnings("ignore:.*not verified:postproc.errors.PostprocWarning")
def test_filling_between_contacts_marks_all_the_query_marks_and_the_rest_only_between_contacts(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``check_block(..., fill=True)`` (the search's marking) answers a γ between two contacts a
    stride apart as a contact without refining it: it answers within the room everything the query
    without it answers so, each further answer lies between two answered contacts of its point less
    than ``STRIDE`` γ steps away on either side, and it evaluates fewer capsules."""
    from postproc.collision import block

    cell = _cell("kr500_r2800_2", tmp_path)
    model = prepare(cell, coarse_band=0.6)
    q, check = _block(cell, 10, 360, seed=4)  # the search's 1° grid
    room, near = 0.004, 0.008
    evaluated = _count_evaluations(monkeypatch)
    hits = []
    for fill in (False, True):
        evaluated.append(0)
        res = check_block(model, q, check, exact_below=room, decide=True, near_below=near, fill=fill)
        hits.append((res.clearance <= room) & check)
    exact, filled = hits
    assert 0.05 < exact[check].mean() < 0.95, "a real mix"
    assert not np.any(exact & ~filled), "every candidate the query answers within the room is"
    extra = np.argwhere(filled & ~exact)
    assert extra.shape[0] > 0
    near_point = exact.any(axis=0)  # (P, M): a contact at some branch of (point, γ)
    M, S = check.shape[2], block.STRIDE
    for _, p, m in extra.tolist():
        assert any(near_point[p, (m - d) % M] for d in range(1, S)), (p, m)
        assert any(near_point[p, (m + d) % M] for d in range(1, S)), (p, m)
    assert evaluated[1] < evaluated[0]


@pytest.mark.filterwarnings("ignore:.*not verified:postproc.errors.PostprocWarning")
def test_stopping_the_halving_at_every_other_gamma_marks_more_only_at_the_values_it_skips(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``check_block(..., finest=2)`` (the search's marking) halves γ down to every other value only:
    it answers within the room everything the query down to single steps answers so; each further
    answer is a γ value of the skipped level (odd on the grid), which the bounds of its two
    neighbours left undecided: not proven clear (its clearance at or below the room), a few per
    cent of the answers at most; every answer names its robot part and object; and it evaluates
    fewer capsules."""

    cell = _cell("kr500_r2800_2", tmp_path)
    model = prepare(cell, coarse_band=0.6)
    q, check = _block(cell, 10, 360, seed=4)
    room, near = 0.004, 0.008
    evaluated = _count_evaluations(monkeypatch)
    hits, clear = [], []
    for finest in (1, 2):
        evaluated.append(0)
        res = check_block(model, q, check, exact_below=room, decide=True, near_below=near, finest=finest)
        hits.append((res.clearance <= room) & check)
        clear.append(res.clearance)
    exact, coarse = hits
    assert np.all(res.obstacle[coarse] >= 0) and np.all(res.part[coarse] >= 0), "each names what it is near"
    assert 0.05 < exact[check].mean() < 0.95, "a real mix"
    assert not np.any(exact & ~coarse), "every candidate the query answers within the room is"
    extra = coarse & ~exact
    assert 0 < extra.sum() <= 0.03 * coarse.sum()
    assert np.all(np.argwhere(extra)[:, 2] % 2 == 1), "only the skipped level's values"
    assert np.all(clear[1][extra] <= room)
    assert evaluated[1] < evaluated[0]


@pytest.mark.filterwarnings("ignore:.*not verified:postproc.errors.PostprocWarning")
def test_bounding_the_flange_along_gamma_by_its_chord_answers_as_placing_it_and_places_fewer(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Given the γ of its columns, the search's marking bounds the flange's capsules along γ by the
    chord each moves turning about the tool axis, not by placing both poses: the same answers and
    clearances (up to the chord's slack), with fewer poses placed. The chord is what the capsules'
    ends placed through the kinematics move, never less."""
    from postproc.collision import block, query

    cell = _cell("kr500_r2800_2", tmp_path)
    model = prepare(cell, coarse_band=0.6)
    P, M = 10, 360
    q, check = _block(cell, P, M, seed=4)
    gamma = np.broadcast_to(-np.pi + 2 * np.pi * np.arange(M) / M, (P, M))
    placed: list[int] = []
    ends = query.capsule_ends

    def counted(model_: object, qq: np.ndarray, caps: object) -> object:
        placed[-1] += qq.shape[0]
        return ends(model_, qq, caps)  # type: ignore[arg-type]

    monkeypatch.setattr(block, "capsule_ends", counted)
    out = []
    for g in (None, gamma):
        placed.append(0)
        out.append(check_block(model, q, check, exact_below=0.004, decide=True, near_below=0.008, fill=True,
                               finest=2, gamma=g))
    plain, turned = out
    assert 0.05 < plain.collides[check].mean() < 0.95, "a real mix"
    assert np.array_equal(plain.clearance <= 0.004, turned.clearance <= 0.004)
    assert np.allclose(plain.clearance[check], turned.clearance[check], rtol=0, atol=1e-8)
    assert placed[1] < placed[0]
    # the chord bounds how far the flange's capsule ends move between neighbouring γ of a point
    fl = model.groups["flange"]
    rho = block._turn_radius(model, fl)
    qq = np.moveaxis(q, 1, -1)[0]  # (P, M, 6) branch 0
    ok = np.isfinite(qq).all(axis=-1)
    for step in (1, 2, 8):
        both = ok & np.roll(ok, -step, axis=1)
        A0, B0 = ends(model, qq[both], fl)
        A1, B1 = ends(model, np.roll(qq, -step, axis=1)[both], fl)
        moved = np.maximum(np.linalg.norm(A1 - A0, axis=-1), np.linalg.norm(B1 - B0, axis=-1))
        chord = 2 * rho * np.sin(step * np.pi / M)
        assert np.all(moved <= chord + block.CHORD_SLACK)
        assert np.all(moved >= chord - 1e-9), "and it is tight"


def _count_evaluations(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The capsule evaluations of the block queries, counted into the list's last item (the caller
    appends a 0 before each query)."""
    from postproc.collision import block

    evaluated: list[int] = []
    pair_bounds = block._pair_bounds

    def counted(*args: object, **kw: object) -> object:
        mask = args[5] if len(args) > 5 else kw.get("mask")
        evaluated[-1] += int(np.sum(mask))  # type: ignore[call-overload]
        return pair_bounds(*args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(block, "_pair_bounds", counted)
    return evaluated
