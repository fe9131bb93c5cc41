"""The marking of the lazy collision rounds (docs/collision.md, "In the search"): around every
colliding choice of a plan (``Found``), the candidates that collide get ``Reason.COLLISION`` in the
store, so that the next programme never takes them.

``mark(problem, store, model, found) -> (checked, marked, pairs, points)``: on the choice's branch
and its wrist twin, γ outwards from the choice (``WINDOW`` values at a time, further on a side
while its edge collides; the values between two contacts a stride apart without a check of their
own, ``FILL``; the halving down to every other γ, ``FINEST``); the same γ at the CL points before
and after it while it collides (``WALK``); in the later rounds the first γ beyond each side of a
marked interval (``EDGE``); the next choice at those points (``PREDICT``). A move that collides
between clear poses marks both its poses. The checks of a plan's poses and of those candidates
that stand for the next plan's (``pose_clearance``) resolve every capsule to ``POSE_EXACT``, so
that the motion checker's sweeps find those tables again; a pose within ``ROOM`` collides.

The rounds themselves (``avoid``, ``recheck``, the checks of a plan, the report's figures) are
``postproc.optimise.collide``'s.
"""

from __future__ import annotations

from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.collision.block import check_block
from postproc.collision.model import CollisionModel
from postproc.collision.sweep import CAPSULE_RESOLVE, pose_table
from postproc.optimise import kernel
from postproc.optimise.plan import Reason
from postproc.optimise.problem import Problem
from postproc.optimise.store import CandidateStore

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

WINDOW = 12  # γ values checked on each side of a colliding choice per step
#: after marking the colliding intervals around a plan's choices, the choice the next round's
#: programme would most likely take at each of those points (its branch's stiffest γ left) is
#: checked as the plan's poses are (``collide.find``), and where it collides its interval is marked too, up
#: to this many times: on the 20k bench the next round's choice at 1 427 of the 1 570 points found
#: again (about 150° away on the circle)
PREDICT = 1
POINT_CHUNK = 256  # CL points per batch of marks (``_forbid_cells``: 8 × M bytes each)
#: (CL point, γ) cells per block query: bounds the joint values and capsule ends held at once
#: (about 2 kB a cell with the arm's capsules), large enough that numpy's work per call outweighs
#: its overhead (on the 20k bench's first round 20 % less time than at 6 400)
CELL_CHUNK = 1 << 15
#: clearances of the plan's poses are resolved up to this (m), so that most moves between clear
#: poses are proven clear by their ends alone (``collide.find``)
POSE_EXACT = CAPSULE_RESOLVE  # the sweeps' resolution: their tables of these poses are shared
#: the clearance every pose of the plan keeps beyond the margins (m): room for the sweeps' samples
#: between two poses, whose bounds vary with their place on the distance field's grid (a plan
#: hugging an object at zero clearance could never be proven clear between its points)
ROOM = 0.004
#: the marking does not refine a candidate that an upper bound already puts within this (m): it is
#: marked unless its lower bound clears ``ROOM`` (on the 20k bench's first round not one candidate
#: more is marked than by refining each, with 11 % fewer capsule evaluations)
NEAR = 2 * ROOM
#: the marking's block queries answer a γ between two contacts a stride apart (``block.STRIDE``)
#: as a contact without checking it (``check_block(fill=True)``): they mark everything the exact
#: query marks and some clear γ in between (which only forbids an option: every plan is checked
#: again); on the 20k bench's marking 30 % fewer capsule evaluations (55 % with the bounds from
#: any bounded neighbour, ``block._coherent``)
FILL = True
#: the marking's block queries halve γ down to this stride only (``check_block(finest=...)``):
#: a γ value between two that their bounds leave undecided (near an object, most often next to
#: the edge of a colliding interval) is marked without a check of its own, like ``FILL``'s (on the
#: 20k bench 7 % more candidates marked, 15 % fewer capsule evaluations in the marking, one
#: round fewer, κ −0.07 %)
FINEST = 2
#: from a colliding choice, the same γ and branch at up to this many CL points before and after it
#: are checked as the plan's poses are (``_walk``) while they collide, and marked with their
#: intervals: the next programme would otherwise move along the path at that γ into them, one
#: round at a time (on the 20k bench four rounds of one point each)
WALK = 8
#: in the rounds after the first (a few hundred points, not thousands: each check resolves a
#: pose near an object), the first γ left on either side of a marked interval is checked as the
#: plan's poses are (``_edges``), and up to this many further out while they collide: the block
#: query may prove clear what the pose check cannot, and the next round would find it there
EDGE = 4


@dataclass(frozen=True)
class Found:
    """Colliding choices of one plan: ``point, gamma, branch (K,)`` (grid index of γ, IK branch),
    ``move (K,)`` True where the pose is clear but the move into it is not, ``prev (K,)`` then the
    grid index of γ at the point before (−1 for a pose)."""

    point: I64
    gamma: I64
    branch: I64
    move: NDArray[np.bool_]
    prev: I64
    q_from: F64  # (K, 6) the pose before a colliding move (NaN for a pose)

    def __len__(self) -> int:
        return int(self.point.size)


def pose_clearance(model: CollisionModel, q: F64) -> F64:
    """``(n,)`` the clearance of the poses ``q (n, 6)`` over every capsule, resolved below
    ``POSE_EXACT`` (+inf for a row that is not finite): through ``sweep.pose_table``, whose tables the
    motion checker's sweeps of the CL motions find again at their ends."""
    out = np.full(q.shape[0], np.inf)
    ok = np.flatnonzero(np.isfinite(q).all(axis=1))
    if ok.size:
        C, _ = pose_table(model, q[ok], POSE_EXACT)
        out[ok] = C.min(axis=1) if C.shape[1] else np.inf
    return out


def mark(
    problem: Problem,
    store: CandidateStore,
    model: CollisionModel,
    found: Found,
    full: bool = False,
    seen: dict[int, int] | None = None,
    depth: int = 0,
    edges: bool = False,
) -> tuple[int, int, Counter[tuple[str, str]], I64]:
    """Check around every colliding choice of ``found`` and mark what collides ``Reason.COLLISION``
    in ``store``: on the choice's branch and its wrist twin, γ outwards from the choice
    (``WINDOW`` values a step, further on a side while its edge collides; ``FILL``); ``full``: every
    γ and branch of those points. A move that collides between clear poses marks the pose it
    arrives at. A colliding pose's γ at the points next to it along the path (``_walk``; not from
    the predicted choices) is marked the same way where it collides; ``edges``: so are the γ
    values just outside each marked interval where they collide (``_edges``; the later rounds).
    Then (``depth < PREDICT``) the next choices at those points (``_next_choices``) that collide are
    marked the same way.
    -> ``(candidates checked, candidates marked, marked per (robot part, object), the CL points
    marked at (sorted): the segments holding them go stale)``."""
    M = problem.M
    times: dict[int, int] = {} if seen is None else seen
    st = store
    checked = colliding = 0
    pairs: Counter[tuple[str, str]] = Counter()
    written: list[I64] = []  # the points of the marks
    # a collision along a move between clear poses: both its poses are forbidden, on the branch and
    # its wrist twin (a transition's mask bit would not do: the wind-up seams of ``turns`` recompute
    # a segment's masks); a move found again in a later round forbids a wider band of γ around
    # both ends (2, 4, 8 … grid steps each side): a long move sweeps the same way for nearby γ
    for k in np.flatnonzero(found.move).tolist():
        j, g, b, g0 = int(found.point[k]), int(found.gamma[k]), int(found.branch[k]), int(found.prev[k])
        again = times.get(j, 0)
        times[j] = again + 1
        w = 0 if again == 0 else min(M // 2, 2**again)
        for jj, gg in ((j, g), (j - 1, g0)):
            reason = np.zeros((8, M), dtype=np.uint8)
            reason[[b, b ^ 1], (gg + np.arange(-w, w + 1)[:, None]) % M] = Reason.COLLISION
            st.forbid(jj, reason)
            written.append(np.array([jj], dtype=np.int64))
            colliding += 2 * (2 * w + 1)
    pose = ~found.move
    pts, gam, br = found.point[pose], found.gamma[pose], found.branch[pose]
    if pts.size == 0:
        return checked, colliding, pairs, _points(written)
    if depth == 0:  # (not from the predicted choices: their points' own choices are marked)
        w_pts, w_gam, w_br = _walk(problem, store, model, pts, gam, br)
        pts, gam, br = np.r_[pts, w_pts], np.r_[gam, w_gam], np.r_[br, w_br]
    # the choice itself is marked whatever the block query's bounds (both are lower bounds,
    # computed at other samples) say about it: the plan's check found it colliding. The marks are
    # written once at the end (one ``forbid`` per point): the queries below look only at γ values
    # outside those already checked here, and skip the choices themselves
    cells = _with_twins(model, pts, br, gam)
    order = np.argsort(pts, kind="stable")
    pts, gam, br = pts[order], gam[order], br[order]
    _, first = np.unique(pts, return_index=True)
    pts, gam, br = pts[first], gam[first], br[first]  # one choice per point (a departure shares it)
    branches = np.zeros((8, pts.size), dtype=bool)
    if full:
        branches[:] = True
        every = np.broadcast_to(np.arange(M), (pts.size, M))
        hit, c = _check_rows(problem, store, model, pts, every, branches, pairs, cells, skip=(br, gam))
        written.append(_forbid_cells(st, M, *(np.concatenate(x) for x in zip(*cells, strict=True))))
        return checked + c, colliding + int(hit.sum()), pairs, _points(written)
    idx = np.arange(pts.size)
    branches[br, idx] = True
    branches[br ^ 1, idx] = True
    span = 2 * WINDOW + 1
    left = np.full(pts.size, -WINDOW, dtype=np.int64)  # the outermost offsets checked so far
    right = np.full(pts.size, WINDOW, dtype=np.int64)
    rows = idx  # which choice each query row belongs to
    rel = np.broadcast_to(np.arange(-WINDOW, WINDOW + 1), (pts.size, span))  # offsets from the choice
    skip: tuple[I64, I64] | None = (br, np.full(pts.size, WINDOW, dtype=np.int64))  # the choices
    while rows.size:
        cols = (gam[rows, None] + rel) % M
        hit, c = _check_rows(problem, store, model, pts[rows], cols, branches[:, rows], pairs, cells, skip)
        skip = None
        checked += c
        colliding += int(hit.sum())
        # a side whose outermost γ collides goes on further, until the whole circle is covered
        edge: NDArray[np.bool_] = np.asarray(hit.any(axis=0))  # (R, span)
        room = right[rows] - left[rows] + 1 < M
        lo_hit = edge[np.arange(rows.size), np.argmin(rel, axis=1)] & room & (rel.min(axis=1) == left[rows])
        hi_hit = edge[np.arange(rows.size), np.argmax(rel, axis=1)] & room & (rel.max(axis=1) == right[rows])
        go_l, go_r = np.unique(rows[lo_hit]), np.unique(rows[hi_hit])
        new_rel = [left[go_l, None] - span + np.arange(span), right[go_r, None] + 1 + np.arange(span)]
        left[go_l] -= span
        right[go_r] += span
        rows = np.concatenate([go_l, go_r])
        rel = np.concatenate(new_rel).reshape(-1, span)
    written.append(_forbid_cells(st, M, *(np.concatenate(x) for x in zip(*cells, strict=True))))
    if edges and depth == 0:
        e_pts, e_gam, e_br = _edges(problem, store, model, pts, gam, br)
        if e_pts.size:
            e_cells = _with_twins(model, e_pts, e_br, e_gam)
            written.append(_forbid_cells(st, M, *(np.concatenate(x) for x in zip(*e_cells, strict=True))))
            colliding += e_pts.size * len(e_cells)
    if depth < PREDICT:
        nxt = _next_choices(problem, store, model, pts, br)
        if len(nxt):
            c, k, p, w = mark(problem, store, model, nxt, seen=times, depth=depth + 1)
            checked += c  # the predicted poses themselves are checked as the plan's are: not counted
            colliding += k
            pairs.update(p)
            written.append(w)
    return checked, colliding, pairs, _points(written)


def _poses(problem: Problem, pts: I64, g: I64, br: I64) -> F64:
    """``(P, 6)`` the axis values at CL points ``pts (P,)``, γ grid indices ``g (P,)``, branches
    ``br (P,)``."""
    coeffs = kernel.linear_pose_coeffs(problem.R0[pts], problem.p[pts], problem.tcp_T_flange)  # (P, 12, 3)
    cs = problem.cos_sin[:, g[:, None]]  # (3, P, 1)
    q8, _ = kernel.ik_block(problem.kp, np.ascontiguousarray(np.einsum("pkc,cpw->kpw", coeffs, cs)))
    return np.asarray(q8[br, :, np.arange(pts.size), 0])


def _with_twins(model: CollisionModel, pts: I64, br: I64, gam: I64) -> list[tuple[I64, I64, I64]]:
    """The colliding cells ``(points, branches, γ indices)`` and, where every capsule is placed
    alike for a pose and its wrist twin (the arm's capsules are flip invariant), the twins' too:
    the twin collides as well, and the twins stay equal for the programme, which then solves one
    of them (on the 20k bench 30 % fewer rows of programme in the later rounds)."""
    cells = [(pts, br, gam)]
    if len(model.groups["branch"]) == 0:
        cells.append((pts, br ^ 1, gam))
    return cells


def _collides(problem: Problem, model: CollisionModel, pts: I64, g: I64, br: I64) -> NDArray[np.bool_]:
    """``(P,)`` whether the poses at CL points ``pts``, γ indices ``g``, branches ``br`` collide, as
    ``collide.find`` checks a plan's poses (clearance at most ``ROOM``)."""
    return pose_clearance(model, _poses(problem, pts, g, br)) <= ROOM


def _feasible_at(store: CandidateStore, pts: I64, g: I64, br: I64) -> NDArray[np.bool_]:
    """``(P,)`` whether the candidates (``pts``, ``g``, ``br``) are otherwise feasible."""
    return store.reasons_at(pts)[br, np.arange(pts.size), g] == Reason.FEASIBLE


def _joined(found: list[tuple[I64, I64, I64]]) -> tuple[I64, I64, I64]:
    """The ``(points, γ indices, branches)`` of several steps, one after the other."""
    if not found:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty
    p, g, b = (np.concatenate(x).astype(np.int64) for x in zip(*found, strict=True))
    return p, g, b


def _walk(
    problem: Problem, store: CandidateStore, model: CollisionModel, pts: I64, gam: I64, br: I64
) -> tuple[I64, I64, I64]:
    """From the colliding choices ``(pts, gam, br) (P,)``, the same γ and branch at the CL points
    after and before them (other than ``pts``), one point further while it collides (checked as
    ``collide.find`` checks the plan's poses), up to ``WALK`` points each way -> those that collide
    ``(points, γ indices, branches)``. The next programme would otherwise move along the path at
    that γ into them, one round each."""
    N = len(problem.toolpath)
    out: list[tuple[I64, I64, I64]] = []
    step = np.repeat(np.array([1, -1], dtype=np.int64), pts.size)  # both ways in one batch
    j, g, b = np.r_[pts, pts] + step, np.r_[gam, gam], np.r_[br, br]
    for _ in range(WALK):
        ok = np.flatnonzero((j >= 0) & (j < N))
        ok = ok[~np.isin(j[ok], pts)]  # not into a point whose own choice is marked
        ok = ok[_feasible_at(store, j[ok], g[ok], b[ok])]
        if ok.size == 0:
            break
        j, g, b, step = j[ok], g[ok], b[ok], step[ok]
        hit = np.flatnonzero(_collides(problem, model, j, g, b))
        j, g, b, step = j[hit], g[hit], b[hit], step[hit]
        out.append((j, g, b))
        j = j + step
    return _joined(out)


def _edges(
    problem: Problem, store: CandidateStore, model: CollisionModel, pts: I64, gam: I64, br: I64
) -> tuple[I64, I64, I64]:
    """At the CL points ``pts (P,)`` whose choice ``(gam, br)`` was marked with its interval, the
    first otherwise feasible γ on either side of the marked run on branch ``br`` (where the next
    programme moves to when it stays near: the interval's edge), checked as ``collide.find`` checks the
    plan's poses, one γ further out while it collides, up to ``EDGE`` each side -> those that
    collide ``(points, γ indices, branches)``. The block query and the pose check bound the
    clearance at other samples of the distance field: where they disagree about the edge (the query
    proves it clear, the check cannot), the next round would find it, one γ a round."""
    M = problem.M
    feas = store.reasons_at(pts)[br, np.arange(pts.size)] == Reason.FEASIBLE  # (P, M)
    out: list[tuple[I64, I64, I64]] = []
    for side in (1, -1):
        idx = (gam[:, None] + side * np.arange(1, M)) % M  # (P, M - 1) outwards from the choice
        f = np.take_along_axis(feas, idx, axis=1)
        has = np.flatnonzero(f.any(axis=1))
        j, g, b = pts[has], idx[has, np.argmax(f[has], axis=1)], br[has]
        for _ in range(EDGE):
            if j.size == 0:
                break
            hit = np.flatnonzero(_collides(problem, model, j, g, b))
            j, g, b = j[hit], g[hit], b[hit]
            out.append((j, g, b))
            g = (g + side) % M
            ok = np.flatnonzero(_feasible_at(store, j, g, b))
            j, g, b = j[ok], g[ok], b[ok]
    return _joined(out)


def _next_choices(problem: Problem, store: CandidateStore, model: CollisionModel, pts: I64, br: I64) -> Found:
    """At the CL points ``pts (P,)`` whose choice on branch ``br (P,)`` was found colliding and
    marked, the stiffest γ left on that branch (where the next programme most often goes: the
    plan's other side of the circle), checked as ``collide.find`` checks the plan's poses (``pose_clearance``,
    at most ``ROOM``: colliding) -> those that collide, as a ``Found`` of poses."""
    kap = store.kappa_at(pts, br)
    has = np.isfinite(kap).any(axis=1)  # kap (P, M): NaN where not feasible, the marks included
    pts, br, kap = pts[has], br[has], kap[has]
    empty = np.zeros(0, dtype=np.int64)
    if pts.size == 0:
        return Found(empty, empty, empty, np.zeros(0, dtype=bool), empty, np.zeros((0, 6)))
    g = np.nanargmax(kap, axis=1).astype(np.int64)
    hit = _collides(problem, model, pts, g, br)
    k = int(hit.sum())
    return Found(pts[hit], g[hit], br[hit], np.zeros(k, dtype=bool), np.full(k, -1, dtype=np.int64),
                 np.full((k, 6), np.nan))


def _check_rows(
    problem: Problem,
    store: CandidateStore,
    model: CollisionModel,
    pts: I64,
    cols: I64,
    branches: NDArray[np.bool_],
    pairs: Counter[tuple[str, str]],
    cells: list[tuple[I64, I64, I64]],
    skip: tuple[I64, I64] | None = None,
) -> tuple[NDArray[np.bool_], int]:
    """Check the candidates at CL points ``pts (P,)``, γ grid indices ``cols (P, W)``, of the branches
    ``branches (8, P)`` that are otherwise feasible (and not ``skip = (branch (P,), column (P,))``,
    one per row), and add the colliding ones to ``cells`` as ``(points, branches, γ indices)`` for
    the caller to mark (``_forbid_cells``) -> ``(collides (8, P, W), candidates checked)``. The chunks
    of points are queried by ``problem.threads`` workers (numpy releases the GIL in its loops) on
    the store as it was at the call, so the result does not depend on the thread count."""
    P, W = cols.shape
    hit = np.zeros((8, P, W), dtype=bool)
    if P == 0:
        return hit, 0
    tcp_T_flange = problem.tcp_T_flange
    st = store
    names_p, names_o = model.part_names, model.env.names
    threads = max(1, int(problem.threads))
    size = max(1, CELL_CHUNK // W)  # not by the thread count: the chunks' rows shape the bounds

    def query(lo: int) -> tuple[int, int, NDArray[np.bool_], NDArray[np.int16], NDArray[np.int16]]:
        hi = min(P, lo + size)
        p = pts[lo:hi]
        cc = cols[lo:hi]
        coeffs = kernel.linear_pose_coeffs(problem.R0[p], problem.p[p], tcp_T_flange)  # (p, 12, 3)
        cs = problem.cos_sin[:, cc]  # (3, p, W)
        E = np.ascontiguousarray(np.einsum("pkc,cpw->kpw", coeffs, cs))  # (12, p, W)
        asked = branches[:, lo:hi]
        q = _arm_ik(problem, E, asked)
        reason = np.take_along_axis(st.reasons_at(p), cc[None], axis=2)  # (8, p, W)
        check = (reason == Reason.FEASIBLE) & asked[:, :, None]
        if skip is not None:
            check[skip[0][lo:hi], np.arange(hi - lo), skip[1][lo:hi]] = False
        res = check_block(model, q, check, exact_below=ROOM, decide=True, near_below=NEAR, fill=FILL,
                          finest=FINEST, gamma=problem.grid[cc])
        col = (res.clearance <= ROOM) & check
        return int(check.sum()), hi, col, res.part[col], res.obstacle[col]

    starts = list(range(0, P, size))
    if threads > 1 and len(starts) > 1:
        with ThreadPoolExecutor(max_workers=threads) as pool:
            results = list(pool.map(query, starts))
    else:
        results = [query(lo) for lo in starts]
    checked = 0
    for lo, (c, hi, col, part, obst) in zip(starts, results, strict=True):
        checked += c
        hit[:, lo:hi] = col
        if not col.any():
            continue
        # one key per (robot part, object), counted in numpy (a Counter of 380 000 tuples: 0.04 s)
        span = len(names_o) + 2
        key, num = np.unique((part.astype(np.int64) + 1) * span + obst + 1, return_counts=True)
        for kk, nn in zip(key.tolist(), num.tolist(), strict=True):
            pairs[(name_at(names_p, kk // span - 1), name_at(names_o, kk % span - 1))] += nn
        b, i, w = np.nonzero(col)
        cells.append((pts[lo + i], b, cols[lo + i, w]))
    return hit, checked


def _arm_ik(problem: Problem, E: F64, asked: NDArray[np.bool_]) -> F64:
    """``q (8, 6, P, W)`` of the flange poses ``E (12, P, W)`` on the branches ``asked (8, P)``
    (NaN elsewhere): where a row asks the branches of one arm solution only (the marking asks a
    branch and its wrist twin), ``kernel.ik_block`` computes that arm's two alone for those rows,
    the same values; the other rows get all 8."""
    arms = asked.reshape(4, 2, -1).any(axis=1)  # (4, P)
    one = arms.sum(axis=0) == 1
    if not one.any():
        return kernel.ik_block(problem.kp, E)[0]
    q = np.full((8, 6) + E.shape[1:], np.nan)
    arm = np.argmax(arms, axis=0)
    for a in np.unique(arm[one]).tolist():
        rows = np.flatnonzero(one & (arm == a))
        qa, _ = kernel.ik_block(problem.kp, np.ascontiguousarray(E[:, rows]), arm=a)
        q[2 * a : 2 * a + 2, :, rows] = qa[2 * a : 2 * a + 2]
    rest = np.flatnonzero(~one)
    if rest.size:
        q[:, :, rest] = kernel.ik_block(problem.kp, np.ascontiguousarray(E[:, rest]))[0]
    return q


def _forbid_cells(store: CandidateStore, M: int, point: I64, branch: I64, gamma: I64) -> I64:
    """Mark the candidates ``(point, branch, γ grid index) (K,)`` ``Reason.COLLISION`` (where they
    are feasible: ``forbid``), ``POINT_CHUNK`` points per ``forbid_points`` -> the distinct points."""
    uniq, inv = np.unique(point, return_inverse=True)
    for lo in range(0, uniq.size, POINT_CHUNK):  # (8, 256, M) bytes at a time
        sel = np.flatnonzero((inv >= lo) & (inv < lo + POINT_CHUNK))
        r = np.zeros((8, min(POINT_CHUNK, uniq.size - lo), M), dtype=np.uint8)
        r[branch[sel], inv[sel] - lo, gamma[sel] % M] = Reason.COLLISION
        store.forbid_points(uniq[lo : lo + POINT_CHUNK], r)
    return uniq.astype(np.int64)


def _points(parts: list[I64]) -> I64:
    """The distinct CL points of ``parts``, sorted."""
    return np.unique(np.concatenate(parts)) if parts else np.zeros(0, dtype=np.int64)


def name_at(names: tuple[str, ...], k: int) -> str:
    return names[k] if 0 <= k < len(names) else "?"
