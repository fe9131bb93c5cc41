"""Clearance queries against a prepared ``CollisionModel``, vectorised over all candidates.

* ``capsule_clearance(env, a, b, radius, part_ok)``: the clearance of capsules in the base frame
  (m, distance minus the obstacle's margin, ≤ 0 means collision) and which obstacle is nearest;
* ``check_joints(model, qs)``: every capsule of the robot and the tool for joint vectors ``(N, 6)``;
* ``clearance_by_obstacle(model, qs)``: the same for each object on its own (for the report).

The optimiser's blocks of candidates go through ``postproc.collision.block.check_block``.

The clearance is a **lower bound** of the true one. Below ``EXACT_BELOW`` it is within the field's
resolution of it (exact for boxes); above, the broad phase stops early and reports its bound.
Broad phase per capsule and obstacle: the distance of the capsule's bounding sphere (boxes) or
segment (meshes: to their bounding box); then for a mesh the field at samples along the segment,
coarse first (spacing ``COARSE`` × h), fine (spacing h) only where the coarse bound is small.
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.collision.field import DistanceField
from postproc.collision.geometry import point_box_distance, segment_box_distance
from postproc.collision.model import TCP, Capsules, CollisionModel, Environment
from postproc.robot.links import frame_axes
from postproc.threads import configured_threads

Array = NDArray[np.float64]
EXACT_BELOW = 0.05  # m: clearances below this are resolved to the field's resolution
COARSE = 8  # coarse sample spacing in grid spacings
FAR = np.float32(np.inf)


@dataclass(frozen=True)
class Clearance:
    """Per candidate: ``clearance`` m (lower bound; +inf where nothing was checked), ``part``
    index into ``CollisionModel.part_names`` and ``obstacle`` into ``Environment.names`` of the
    nearest pair (−1: none). ``collides = clearance <= 0``. Shapes as the query's candidates."""

    clearance: NDArray[np.float32]
    part: NDArray[np.int16]
    obstacle: NDArray[np.int16]

    @property
    def collides(self) -> NDArray[np.bool_]:
        return np.asarray(self.clearance <= 0)


def _transform(T: Array, x: Array) -> Array:
    out = np.asarray(x @ T[:3, :3].T)
    if out.ndim != 2 or out.shape[0] < 1024:  # small: one call beats three
        return np.asarray(out + T[:3, 3])
    for k in range(3):  # column by column: an (n, 3) + (3,) loop runs 3 elements at a time
        out[:, k] += T[k, 3]
    return out


def _samples(a: Array, b: Array, spacing: float) -> tuple[Array, Array, NDArray[np.int64]]:
    """Points along the segments ``a b (n, 3)`` no more than ``spacing`` apart -> ``(points (n, c, 3)
    for the groups of equal count ..., flattened to (Σc, 3), step (n,), count (n,))``."""
    length = np.linalg.norm(b - a, axis=1)
    count = np.maximum(1, np.ceil(length / spacing).astype(np.int64)) + 1
    start = np.cumsum(count) - count
    owner = np.repeat(np.arange(a.shape[0]), count)
    t = (np.arange(owner.size) - start[owner]) / (count[owner] - 1)
    d = b - a
    pts = np.empty((owner.size, 3))
    for k in range(3):  # coordinate by coordinate: (m, 1) × (m, 3) loops run 3 elements at a time
        pts[:, k] = a[owner, k] + t * d[owner, k]
    return pts, length / (count - 1), count


def _field_bound(
    f: DistanceField, a: Array, b: Array, threshold: Array, contact: Array | None
) -> tuple[Array, Array]:
    """Bounds of the distance of the segments ``a b (n, 3)`` (mesh frame) to the mesh ->
    ``(lower (n,), upper (n,))``. Samples ``COARSE · h`` apart first; where a segment's lower bound
    is below ``threshold (n,)`` (and, if ``contact (n,)`` is given, no sample proves a distance
    below it), the intervals between coarse samples that could hold a point below the threshold are
    sampled again, ``h`` apart. A sample's lower bound minus half the spacing bounds every point of
    its interval, so the result stays a lower bound."""
    n = a.shape[0]
    pts, step, count = _samples(a, b, COARSE * f.h)
    lb, ub = f.bounds(pts)
    start = np.cumsum(count) - count
    lower = np.minimum.reduceat(lb, start) - 0.5 * step
    upper = np.minimum.reduceat(ub, start)
    refine = (lower < threshold) & (count > 1)
    if contact is not None:
        refine &= upper > contact
    if not refine.any():
        return lower, upper
    owner = np.repeat(np.arange(n), count)
    left = np.flatnonzero(refine[owner])
    left = left[left + 1 < start[owner[left]] + count[owner[left]]]  # not a segment's last sample
    own = owner[left]
    interval = np.minimum(lb[left], lb[left + 1]) - 0.5 * step[own]
    hot = np.flatnonzero(interval < threshold[own])
    sub = COARSE + 1  # fine samples per interval, its ends included: spacing <= h
    t = np.linspace(0.0, 1.0, sub)[1:-1]  # the ends are the coarse samples, already looked up
    p0, p1 = pts[left[hot]], pts[left[hot] + 1]
    dp = p1 - p0
    fine = np.empty((sub - 2, hot.size, 3))  # sample-major: each coordinate's loop runs over the intervals
    for k in range(3):
        fine[:, :, k] = p0[None, :, k] + t[:, None] * dp[None, :, k]
    flb, fub = f.bounds(fine)  # (sub - 2, hot)
    at_ends = np.minimum(lb[left[hot]], lb[left[hot] + 1])
    worst = np.minimum(flb.min(axis=0), at_ends)
    interval[hot] = np.maximum(interval[hot], worst - 0.5 * step[own[hot]] / (sub - 1))
    refined = np.full(n, np.inf)
    np.minimum.at(refined, own, interval)
    np.minimum.at(upper, own[hot], fub.min(axis=0))
    lower = np.where(refine, np.maximum(lower, refined), lower)
    return lower, upper


def capsule_clearance(
    env: Environment,
    a: Array,
    b: Array,
    radius: Array,
    part_ok: NDArray[np.bool_],
    exact_below: float = EXACT_BELOW,
    decide: bool = False,
) -> tuple[Array, NDArray[np.int16], Array, NDArray[np.int16]]:
    """``a, b (n, 3)`` m capsule segments in the base frame, ``radius (n,)``, ``part_ok (n,)`` (may
    touch the part) -> ``(clearance (n,) m, obstacle (n,) int16, upper (n,) m, its obstacle (n,))``:
    a lower bound of the smallest distance minus margin over the obstacles each capsule is checked
    against (+inf and −1 when none), and an upper bound of it (+inf where the phases stopped before
    one was known) with the obstacle that gives it. Each phase stops as soon as its bound reaches
    ``exact_below`` (0: decide collision only, the fastest; the value is then resolved only where
    it is ≤ 0). ``decide``: the same decision at ``exact_below`` instead of 0 (a mesh stops
    refining where an upper bound shows the clearance at or below it)."""
    n = a.shape[0]
    best = np.full(n, np.inf)
    upper = np.full(n, np.inf)
    which = np.full(n, -1, dtype=np.int16)
    which_up = np.full(n, -1, dtype=np.int16)
    if n == 0 or len(env) == 0:
        return best, which, upper, which_up
    mid = 0.5 * (a + b)
    half_len = 0.5 * np.linalg.norm(b - a, axis=1)
    # broad phase: one lookup of the union bound at the centre of each capsule
    near_any = np.ones(n, dtype=bool)
    for union, sel in ((env.union, ~part_ok), (env.union_no_part, part_ok)):
        pick = np.flatnonzero(sel)
        if pick.size == 0:
            continue
        if union is None:  # the cutter where every obstacle is the part: nothing to check
            near_any[pick] = False
            continue
        lb = union.lower_bound(mid[pick]) - half_len[pick] - radius[pick]
        far = lb >= exact_below
        best[pick[far]] = lb[far]
        near_any[pick[far]] = False
    # per obstacle a cheap bound first (the capsule's centre to the box / the mesh's bounding box);
    # then, nearest obstacle first, the exact or field bound only where it could still lower the
    # smallest bound so far (a refined bound is never below the cheap one), and not where an upper
    # bound already decided contact
    n_obs = len(env)
    cheap = np.full((n_obs, n), np.inf)
    for j in range(n_obs):
        idx = np.flatnonzero(near_any & (~part_ok if env.part[j] else True))
        r = radius[idx] + env.margin[j]
        if j < env.n_boxes:
            T, half = env.box_T_base[j], env.box_half[j]
        else:
            f = env.fields[j - env.n_boxes]
            T = env.mesh_T_base[j - env.n_boxes]
            half = 0.5 * (f.hi - f.lo)
            T = T.copy()
            T[:3, 3] -= 0.5 * (f.lo + f.hi)  # the mesh's bounding box centred
        cheap[j, idx] = point_box_distance(_transform(T, mid[idx]), half) - half_len[idx] - r
    settled = cheap >= exact_below  # the cheap bound is the answer for that pair
    low = np.where(settled, cheap, np.inf)
    k0 = np.argmin(low, axis=0)
    has = np.isfinite(low[k0, np.arange(n)])
    best[has] = low[k0, np.arange(n)][has]
    which[has] = k0[has]
    decisive = decide or exact_below <= 0
    thr = exact_below if decide else 0.0
    nearest = np.argmin(cheap, axis=0)
    for rank in (0, 1):
        for j in range(n_obs):
            pick = ~settled[j] & (nearest == j if rank == 0 else nearest != j) & (cheap[j] < best)
            if decisive:
                pick &= ~(upper <= thr)
            idx = np.flatnonzero(pick)
            if idx.size == 0:
                continue
            r = radius[idx] + env.margin[j]
            if j < env.n_boxes:
                T, half = env.box_T_base[j], env.box_half[j]
                val = segment_box_distance(_transform(T, a[idx]), _transform(T, b[idx]), half) - r
                ub = val  # exact
            else:
                f = env.fields[j - env.n_boxes]
                T = env.mesh_T_base[j - env.n_boxes]
                # thresholds on the segment's distance: the capsule's clearance plus its radius
                contact = r + exact_below if decide else (r if exact_below <= 0 else None)
                ca, cb = _transform(T, a[idx]), _transform(T, b[idx])
                lo_f, hi_f = _field_bound(f, ca, cb, exact_below + r, contact)
                val = np.maximum(cheap[j, idx], lo_f - r)
                ub = hi_f - r
            better = val < best[idx]
            best[idx[better]] = val[better]
            which[idx[better]] = j
            lower_up = ub < upper[idx]
            upper[idx[lower_up]] = ub[lower_up]
            which_up[idx[lower_up]] = j
    return best, which, upper, which_up


def group_clearance(
    model: CollisionModel, q: Array, caps: Capsules, exact_below: float = EXACT_BELOW, decide: bool = False
) -> tuple[Array, NDArray[np.int16], NDArray[np.int16]]:
    """Min clearance over a group's capsules for joint values ``q (n, 6)`` -> (clearance (n,),
    part, obstacle); ``decide`` as in ``capsule_clearance``."""
    n, K = q.shape[0], len(caps)
    if K == 0 or n == 0:
        return np.full(n, np.inf), np.full(n, -1, np.int16), np.full(n, -1, np.int16)
    A, B = capsule_ends(model, q, caps)
    return _placed_clearance(model.env, A, B, caps, exact_below, decide)


def _placed_clearance(
    env: Environment, A: Array, B: Array, caps: Capsules, exact_below: float, decide: bool = False
) -> tuple[Array, NDArray[np.int16], NDArray[np.int16]]:
    """``group_clearance`` of capsules already placed: ends ``A, B (n, K, 3)``."""
    n, K = A.shape[0], A.shape[1]
    c, o, _, _ = capsule_clearance(
        env,
        A.reshape(-1, 3),
        B.reshape(-1, 3),
        np.tile(caps.radius, n),
        np.tile(caps.part_ok, n),
        exact_below,
        decide,
    )
    c, o = c.reshape(n, K), o.reshape(n, K)
    k = np.argmin(c, axis=1)
    rows = np.arange(n)
    part = np.where(np.isfinite(c[rows, k]), caps.index[k], -1).astype(np.int16)
    return c[rows, k], part, o[rows, k]


def _combine(*items: tuple[Array, NDArray[np.int16], NDArray[np.int16]]) -> Clearance:
    c = np.stack([x[0] for x in items])
    p = np.stack([x[1] for x in items])
    o = np.stack([x[2] for x in items])
    k = np.argmin(c, axis=0)
    cols = np.arange(c.shape[1])
    return Clearance(
        clearance=c[k, cols].astype(np.float32),
        part=p[k, cols].astype(np.int16),
        obstacle=o[k, cols].astype(np.int16),
    )


def spread(
    vals: tuple[Array, NDArray[np.int16], NDArray[np.int16]] | tuple[NDArray[Any], ...],
    where: tuple[NDArray[np.intp], ...],
    shape: tuple[int, ...],
) -> list[Array]:
    """Scatter a group's (clearance, part, obstacle) into arrays of ``shape`` (+inf, −1 elsewhere)."""
    out: list[NDArray[Any]] = [
        np.full(shape, np.inf),
        np.full(shape, -1, np.int16),
        np.full(shape, -1, np.int16),
    ]
    for g, x in zip(out, vals, strict=True):
        g[where] = np.asarray(x)
    return out


def check_joints(model: CollisionModel, qs: Array, exact_below: float = EXACT_BELOW) -> Clearance:
    """``qs (N, 6)`` rad controller axis values -> ``Clearance`` of shape ``(N,)`` over every capsule
    of the robot and the tool (NaN rows: +inf, not checked); clearances below ``exact_below`` m are
    resolved to the fields' resolution, larger ones are lower bounds."""
    q = np.atleast_2d(np.asarray(qs, dtype=float))
    ok = np.isfinite(q).all(axis=1)
    out_c = np.full(q.shape[0], FAR)
    out_p = np.full(q.shape[0], -1, np.int16)
    out_o = np.full(q.shape[0], -1, np.int16)
    if ok.any():
        res = _combine(*(group_clearance(model, q[ok], model.groups[g], exact_below) for g in model.groups))
        out_c[ok], out_p[ok], out_o[ok] = res.clearance, res.part, res.obstacle
    return Clearance(out_c, out_p, out_o)


def only_obstacle(env: Environment, j: int) -> Environment:
    """The environment reduced to obstacle ``j`` (its broad phase still bounds it from below)."""
    nb = env.n_boxes
    box = slice(j, j + 1) if j < nb else slice(0, 0)
    mesh = slice(j - nb, j - nb + 1) if j >= nb else slice(0, 0)
    return dataclasses.replace(
        env,
        box_T_base=env.box_T_base[box],
        box_half=env.box_half[box],
        mesh_T_base=env.mesh_T_base[mesh],
        fields=env.fields[mesh],
        margin=env.margin[j : j + 1],
        part=env.part[j : j + 1],
        names=env.names[j : j + 1],
        union_no_part=None if env.part[j] else env.union_no_part,
    )


def clearance_by_obstacle(
    model: CollisionModel,
    qs: Array,
    exact_below: float = EXACT_BELOW,
    screen: float | None = None,
    hint: Array | None = None,
) -> list[Clearance]:
    """``check_joints`` for each obstacle on its own (in ``Environment.names`` order): the report's
    smallest clearance per object along a plan, and which robot part it is. ``obstacle`` holds the
    obstacle's index in the full environment.

    ``screen`` (m, below ``exact_below``): for the smallest clearance per object only. Every pose is
    first resolved up to ``screen`` only; where an object comes closer than that somewhere, only
    those poses are resolved up to ``exact_below`` and the others keep their bound (at least
    ``screen``, so above the object's smallest clearance); an object that stays beyond ``screen``
    everywhere is resolved up to ``exact_below`` at every pose. Every value is still a lower bound,
    and the smallest per object the same up to the field's resolution.

    ``hint (N,)`` (with ``screen``): lower bounds of the clearance to every object at each pose (the
    plan's pose tables, ``sweep.pose_table``, give them for free): a pose it puts at ``screen`` or
    beyond is not screened and keeps it as its bound (part and obstacle −1), unless its object is
    resolved at every pose."""
    q = np.atleast_2d(np.asarray(qs, dtype=float))
    ok = np.isfinite(q).all(axis=1)
    placed = [(model.groups[g], *capsule_ends(model, q[ok], model.groups[g])) for g in model.groups
              if len(model.groups[g]) and ok.any()]  # the capsules placed once for every object

    def one(j: int) -> Clearance:
        env = only_obstacle(model.env, j)
        c = np.full(q.shape[0], FAR)
        p = np.full(q.shape[0], -1, np.int16)
        o = np.full(q.shape[0], -1, np.int16)
        if placed:
            first = exact_below if screen is None else min(screen, exact_below)
            if first < exact_below and hint is not None:
                bound = np.asarray(hint, dtype=float)[ok]
                look = np.flatnonzero(~(bound >= first))  # the others are beyond the screen already
                cc = bound.astype(np.float32)
                cc = np.where(cc > bound, np.nextafter(cc, np.float32(-np.inf)), cc)  # never above it
                pp = np.full(cc.size, -1, np.int16)
                oo = np.full(cc.size, -1, np.int16)
                if look.size:
                    res = _combine(*(_placed_clearance(env, A[look], B[look], caps, first)
                                     for caps, A, B in placed))
                    cc[look], pp[look], oo[look] = res.clearance, res.part, res.obstacle
            else:
                res = _combine(*(_placed_clearance(env, A, B, caps, first) for caps, A, B in placed))
                cc, pp, oo = res.clearance, res.part, res.obstacle
            if first < exact_below:
                near = cc < first
                redo = np.flatnonzero(near) if near.any() else np.arange(cc.size)
                again = _combine(*(_placed_clearance(env, A[redo], B[redo], caps, exact_below)
                                   for caps, A, B in placed))
                cc, pp, oo = cc.copy(), pp.copy(), oo.copy()
                cc[redo], pp[redo], oo[redo] = again.clearance, again.part, again.obstacle
            c[ok], p[ok], o[ok] = cc, pp, oo
        return Clearance(c, p, np.where(o >= 0, j, -1).astype(np.int16))

    workers = min(configured_threads(), len(model.env))  # the objects on the worker threads
    if workers > 1:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            return list(pool.map(one, range(len(model.env))))
    return [one(j) for j in range(len(model.env))]


def capsule_ends(model: CollisionModel, q: Array, caps: Capsules) -> tuple[Array, Array]:
    """Capsule ends in the base frame for joint values ``q (n, 6)`` -> ``A, B (n, K, 3)``."""
    origins, axes = frame_axes(model.robot, q)  # (7, 3, n), (7, 3, 3, n)
    a, b = caps.a, caps.b
    tcp = caps.frame == TCP
    if tcp.any():
        ft = model.flange_T_tcp
        a, b = a.copy(), b.copy()
        a[tcp] = _transform(ft, a[tcp])
        b[tcp] = _transform(ft, b[tcp])
    f = np.minimum(caps.frame, 6)
    O, R = origins[f], axes[f]  # (K, 3, n), (K, 3, 3, n)
    A = O + np.einsum("kijn,kj->kin", R, a)
    B = O + np.einsum("kijn,kj->kin", R, b)
    return A.transpose(2, 0, 1), B.transpose(2, 0, 1)
