"""The optimiser's block query: every candidate of a block of CL points × γ × 8 IK branches.

``check_block(model, q (8, 6, P, M), check (8, P, M)) -> Clearance (8, P, M)``. Each capsule group
is evaluated only as often as it can differ (``postproc.collision.model``: the base once, the tool
axis once per point, the flange once per (point, γ), the arm once per arm solution), and along γ
only every ``STRIDE``-th value in full: the values between take their evaluated neighbours' bounds,
worsened by how far each capsule moved (``_coherent``; the flange's capsules, which turn about the
tool axis with γ, by their chord, without placing them), and are evaluated only where that decides
nothing. The clearances are lower bounds as in ``postproc.collision.query``; with the default
``exact_below = 0`` only the decision (collision or not) is resolved, which is what the search
needs for a reason code.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from postproc.collision.model import TCP, Capsules, CollisionModel
from postproc.collision.query import (
    FAR,
    Clearance,
    capsule_clearance,
    capsule_ends,
    group_clearance,
    spread,
)
from postproc.robot.kinematics import wrap

Array = NDArray[np.float64]
STRIDE = 8  # check_block evaluates every STRIDE-th γ in full and bounds the others from them
ROW_STRIDE = 4  # ... of every ROW_STRIDE-th row first (consecutive CL points), the rows between from them
#: m added to the chord a capsule fixed to the tool moves along γ (``_coherent``'s ``turn``): the
#: poses are placed through the inverse and forward kinematics, each within about 1e-12 m of the
#: turn about the tool axis
CHORD_SLACK = 1e-9


def _pair_bounds(
    model: CollisionModel,
    A: Array,
    B: Array,
    caps: Capsules,
    exact_below: float,
    mask: NDArray[np.bool_] | None = None,
    decide: bool = False,
) -> tuple[Array, Array, NDArray[np.int16], NDArray[np.int16]]:
    """Per pose and capsule, for ends ``A, B (n, K, 3)``: ``(lower (n, K), upper (n, K), obstacle of
    the lower, obstacle of the upper (n, K))``; ``mask (n, K)``: only those pairs (the others: −inf,
    +inf, −1, −1)."""
    n, K = A.shape[0], A.shape[1]
    lo = np.full((n, K), -np.inf)
    hi = np.full((n, K), np.inf)
    ob = np.full((n, K), -1, np.int16)
    oh = np.full((n, K), -1, np.int16)
    if n == 0 or K == 0:
        return lo, hi, ob, oh
    sel = np.ones((n, K), dtype=bool) if mask is None else mask
    r = np.broadcast_to(caps.radius, (n, K))[sel]
    ok = np.broadcast_to(caps.part_ok, (n, K))[sel]
    c, o, u, w = capsule_clearance(model.env, A[sel], B[sel], r, ok, exact_below, decide)
    lo[sel], hi[sel], ob[sel], oh[sel] = c, u, o, w
    return lo, hi, ob, oh


def _sq_dist(X: Array, i: NDArray[np.intp], j: NDArray[np.intp]) -> Array:
    """``X (n, K, 3)`` -> ``(len(i), K)`` squared distances ``|X[i] − X[j]|²``, the squares summed
    in einsum's order (x + z) + y: the same values bit for bit. (``take`` along the first axis
    copies whole rows: five times faster than indexing each coordinate.)"""
    D = X.take(i, axis=0)
    D -= X.take(j, axis=0)
    D *= D
    total = D[..., 0] + D[..., 2]
    total += D[..., 1]
    return total


def _coherent(
    model: CollisionModel,
    caps: Capsules,
    q: Array,
    need: NDArray[np.bool_],
    exact_below: float,
    decide: bool = False,
    near_below: float | None = None,
    fill: bool = False,
    finest: int = 1,
    turn: tuple[Array, Array] | None = None,
) -> tuple[Array, NDArray[np.int16], NDArray[np.int16]]:
    """A group of capsules over rows of the γ grid: ``q (G, M, 6)`` the joint values that place
    them, ``need (G, M)`` which to answer. The capsules are placed where a candidate is first
    evaluated or bounded; every ``STRIDE``-th γ is evaluated; the others take the bounds of their
    two neighbours at that stride (evaluated, or bounded in turn from others: any bound of a pose is
    one), worsened by how far each capsule's ends moved from there (a rigid capsule's points move no
    farther than its ends).
    Those that this leaves undecided (neither clear by ``exact_below`` nor certainly in contact) are
    evaluated halfway, the rest bounded again at half the stride, and so on down to single steps; a
    candidate is evaluated only for the capsules its bounds do not already clear. ``fill``
    (deciding): a candidate whose two neighbours at the current stride are both answered in contact
    is answered in contact too, neither bounded nor refined (its clearance the smaller of theirs,
    not a bound; ``check_block``). ``finest`` (deciding): the halving stops at this stride; what
    is still undecided then keeps its bounds (its clearance a lower bound at or below
    ``exact_below``: not proven clear). ``turn = (ρ (K,) m, γ (G, M) rad)``
    (capsules fixed to the tool, ``_turn_radius``, and the γ of each pose): between two poses of a
    row a capsule turns about the tool axis by their Δγ, so its points move by the chord ``2 ρ
    sin(|Δγ| / 2)``, ρ its ends' largest distance from the axis: the bounds along a row take that
    (with ``CHORD_SLACK``) and need neither pose placed. -> per (g, m): clearance, part, obstacle."""
    G, M = need.shape
    K = len(caps)
    # an upper bound at or below the threshold decides too (``decide``, or 0 deciding collision)
    decisive = decide or exact_below <= 0
    contact = (exact_below if near_below is None else max(near_below, exact_below)) if decide else 0.0
    clear = np.full((G, M), np.inf)
    part = np.full((G, M), -1, np.int16)
    obst = np.full((G, M), -1, np.int16)
    if K == 0 or not need.any():
        return clear, part, obst
    gi, mi = np.nonzero(need)
    n = gi.size
    where = np.full((G, M), -1, dtype=np.int64)
    where[gi, mi] = np.arange(n)
    # the capsules are placed where a candidate is first evaluated or bounded (``place``): those
    # ``fill`` answers never are (the same ends: each row's placement depends on its pose alone)
    A = np.empty((n, K, 3))
    B = np.empty((n, K, 3))
    placed = np.zeros(n, dtype=bool)

    def place(idx: NDArray[np.intp]) -> None:
        new = np.unique(idx[~placed[idx]])
        if new.size:
            A[new], B[new] = capsule_ends(model, q[gi[new], mi[new]], caps)
            placed[new] = True

    lo = np.full((n, K), -np.inf)
    hi = np.full((n, K), np.inf)
    ob = np.full((n, K), -1, np.int16)
    oh = np.full((n, K), -1, np.int16)
    done = np.zeros(n, dtype=bool)  # evaluated
    touch = np.zeros(n, dtype=bool)  # answered in contact, evaluated or by a bound (``fill``)
    valid = np.ones(n, dtype=bool)  # its bounds are bounds (not ``fill``'s)

    def evaluate(idx: NDArray[np.intp]) -> None:
        if idx.size == 0:
            return
        place(idx)
        mask = lo[idx] < exact_below  # capsules already clear by their bounds are not evaluated
        e_lo, e_hi, e_ob, e_oh = _pair_bounds(
            model, A.take(idx, axis=0), B.take(idx, axis=0), caps, exact_below, mask, decide
        )
        lo[idx] = np.where(mask, e_lo, lo[idx])
        hi[idx] = np.where(mask, e_hi, hi[idx])
        ob[idx] = np.where(mask, e_ob, ob[idx])
        oh[idx] = np.where(mask, e_oh, oh[idx])
        done[idx] = True
        touch[idx] = ~(lo[idx].min(axis=1) >= exact_below)

    def bound_from(p: NDArray[np.intp], nb: NDArray[np.int64], along: bool = False) -> None:
        """Bounds of the candidates ``p`` from the bounds of ``nb`` (−1: none; evaluated, or bounded
        in turn: any valid bound will do, not those ``fill`` gave), moved by how far each capsule's
        ends are apart between the two poses (valid for any two poses); ``along`` (with ``turn``):
        ``nb`` lies on the row of ``p``, and the capsules move by their chord."""
        ok = np.flatnonzero(nb >= 0)
        ok = ok[valid[nb[ok]]]
        if ok.size == 0:
            return
        r_, n_ = p[ok], nb[ok]
        if along and turn is not None:
            rho, gam = turn
            turned = np.abs(wrap(gam[gi[r_], mi[r_]] - gam[gi[n_], mi[n_]]))  # |Δγ| in [0, π]
            d = (2.0 * np.sin(0.5 * turned))[:, None] * rho[None, :] + CHORD_SLACK
        else:
            place(r_)
            place(n_)  # a neighbour across the end of a row (``% M``) may not be placed yet
            d = np.sqrt(np.maximum(_sq_dist(A, r_, n_), _sq_dist(B, r_, n_)))
        lo_r, lo_n = lo.take(r_, axis=0), lo.take(n_, axis=0)
        cand = lo_n - d
        better = cand > lo_r
        lo[r_] = np.where(better, cand, lo_r)
        ob[r_] = np.where(better, ob.take(n_, axis=0), ob.take(r_, axis=0))
        hi_r = hi.take(r_, axis=0)
        cand_hi = hi.take(n_, axis=0) + d
        lower_hi = cand_hi < hi_r
        hi[r_] = np.where(lower_hi, cand_hi, hi_r)
        oh[r_] = np.where(lower_hi, oh.take(n_, axis=0), oh.take(r_, axis=0))

    def settle(p: NDArray[np.intp]) -> None:
        free = lo[p].min(axis=1) >= exact_below
        decided = free | ((hi[p].min(axis=1) <= contact) & decisive)
        pending[p[decided]] = False
        touch[p[decided & ~free]] = True

    def fill_between(p: NDArray[np.intp], a: NDArray[np.int64], b: NDArray[np.int64]) -> NDArray[np.bool_]:
        """Answer the candidates ``p`` whose neighbours ``a`` and ``b`` (−1: none) are both answered
        in contact: in contact, with the smaller bounds of the two (and the lower one's obstacle), not
        refined; -> which of ``p`` were."""
        both = (a >= 0) & (b >= 0)
        both[both] = touch[a[both]] & touch[b[both]]
        if not both.any():
            return both
        r_, a_, b_ = p[both], a[both], b[both]
        first = lo[a_] <= lo[b_]
        lo[r_] = np.where(first, lo[a_], lo[b_])
        ob[r_] = np.where(first, ob[a_], ob[b_])
        hi[r_] = np.inf  # not proven: named by the lower bound's capsule
        pending[r_] = False
        touch[r_] = True
        valid[r_] = False
        return both

    # every STRIDE-th γ of every ROW_STRIDE-th row (the rows of a block are consecutive CL points,
    # whose poses at one γ lie close together) first; the rows between take those rows' bounds at
    # the same γ and are evaluated only where that decides nothing
    evaluate(np.flatnonzero((mi % STRIDE == 0) & (gi % ROW_STRIDE == 0)))
    pending = ~done
    p = np.flatnonzero(pending & (mi % STRIDE == 0))
    if p.size:
        r0 = gi[p] - gi[p] % ROW_STRIDE
        bound_from(p, where[r0, mi[p]])
        r1 = r0 + ROW_STRIDE
        inside = np.flatnonzero(r1 < G)
        bound_from(p[inside], where[r1[inside], mi[p[inside]]])
        settle(p)
        evaluate(np.flatnonzero(pending & (mi % STRIDE == 0)))
        pending &= ~done
    stride = STRIDE
    last = max(1, finest) if decide else 1
    while stride > 1 and pending.any():
        p = np.flatnonzero(pending)
        j0 = (mi[p] // stride) * stride
        ends = (where[gi[p], j0], where[gi[p], (j0 + stride) % M])
        if fill and decide:
            keep = ~fill_between(p, *ends)
            p, ends = p[keep], (ends[0][keep], ends[1][keep])
        for nb_ in ends:
            bound_from(p, nb_, along=True)
        settle(p)
        if stride == last:  # (last > 1) the rest stays undecided, not proven clear, named by the
            # bound its neighbours gave it; one whose smallest bound names no object (a bound of the
            # broad phase, or none) is evaluated, so that every answer names what it is near
            rest = np.flatnonzero(pending)
            unnamed = ob[rest, np.argmin(lo[rest], axis=1)] < 0
            evaluate(rest[unnamed])
            break
        stride //= 2
        evaluate(np.flatnonzero(pending & (mi % stride == 0)))  # halfway between: stride / 2
        pending &= ~done
    idx = np.arange(gi.size)
    k = np.argmin(lo, axis=1)
    kh = np.argmin(hi, axis=1)
    proven = hi[idx, kh] <= 0  # a contact proven by an upper bound names that capsule and obstacle
    clear[gi, mi] = lo[idx, k]
    part[gi, mi] = np.where(proven, caps.index[kh], caps.index[k])
    obst[gi, mi] = np.where(proven, oh[idx, kh], ob[idx, k])
    return clear, part, obst


def _turn_radius(model: CollisionModel, caps: Capsules) -> Array:
    """``(K,)`` m: the largest distance of each capsule's ends from the tool axis (the tcp frame's
    z axis), for capsules fixed to the flange or the tcp (the ``flange`` group)."""
    a, b = caps.a.copy(), caps.b.copy()
    on_flange = caps.frame != TCP  # in the flange frame: to the tcp frame
    if on_flange.any():
        tcp_T_flange = np.linalg.inv(model.flange_T_tcp)
        a[on_flange] = a[on_flange] @ tcp_T_flange[:3, :3].T + tcp_T_flange[:3, 3]
        b[on_flange] = b[on_flange] @ tcp_T_flange[:3, :3].T + tcp_T_flange[:3, 3]
    return np.asarray(np.maximum(np.hypot(a[:, 0], a[:, 1]), np.hypot(b[:, 0], b[:, 1])))


def check_block(
    model: CollisionModel,
    q: Array,
    check: NDArray[np.bool_],
    exact_below: float = 0.0,
    decide: bool = False,
    near_below: float | None = None,
    fill: bool = False,
    finest: int = 1,
    gamma: Array | None = None,
) -> Clearance:
    """The optimiser's block: ``q (8, 6, P, M)`` controller values of the 8 IK branches at P points ×
    M γ (a periodic grid over [−π, π); branch order ``kinematics.BRANCH_LABELS``: branches 2a and
    2a + 1 share the arm a), ``check (8, P, M)`` which candidates to check (e.g. the otherwise
    feasible ones) -> ``Clearance`` of shape ``(8, P, M)`` (+inf, −1 where not checked).

    Work per group: the tool-axis capsules once per point, the flange capsules once per (point, γ),
    the arm capsules once per (arm solution, point, γ), the rest per candidate, and in each only
    every ``STRIDE``-th γ in full (``_coherent``). ``exact_below`` (default 0): resolve clearances
    below this; 0 decides collision and stops at the first positive bound, which is what the search
    needs (a reason code). ``decide``: only the decision at ``exact_below`` is wanted (a candidate
    is answered as soon as a bound puts it above, or an upper bound at or below it, and the arm is
    not checked where the tool or the flange is already at or below it; a clearance at or below
    ``exact_below`` is then a lower bound, not resolved, and names the first group found there).
    ``near_below`` (deciding, at least ``exact_below``): a candidate whose upper bound (its own,
    or an evaluated neighbour's worsened by the move) is at or below this is answered without
    refining it further, with its lower bound as it stands; a candidate answered at or below
    ``exact_below`` is then either not proven clear of it or proven within ``near_below`` (the
    default, ``exact_below``: proven within that).

    ``fill`` (deciding): a candidate between two neighbours along γ at the current stride that are
    both answered at or below ``exact_below`` is answered so too without refining it (the marking's
    colliding intervals: their inner γ values cost nothing). That answers at or below it everything
    that the query without ``fill`` answers so, and more: a clear gap narrower than the stride
    between two contacts, or a candidate whose bounds from the two would have cleared it, is taken
    for contact (its clearance then is its neighbours' smaller one, not a bound of its own).

    ``finest`` (deciding, a power of two up to ``STRIDE``): γ is halved down to this stride only;
    a candidate that its two neighbours' bounds at that stride leave undecided (neither clear of
    ``exact_below`` nor within ``near_below``) is answered with those bounds, at or below
    ``exact_below``: not proven clear, unevaluated. Such candidates lie near an object (each
    neighbour within ``exact_below`` of it plus how far the capsules move to it); with
    ``finest = 2`` they are the odd γ values next to the edges of the colliding intervals, and
    next to objects the capsules pass close by.

    ``gamma (P, M)`` rad, the γ of each column (optional): the flange's capsules, which turn about
    the tool axis with γ, are then bounded along a row by the chord each moves (``_coherent``'s
    ``turn``) instead of by placing both poses; the same bounds, up to ``CHORD_SLACK``."""
    nb, _, P, M = q.shape
    chk = np.asarray(check, dtype=bool) & np.isfinite(q).all(axis=1)
    shape = (nb, P, M)
    if not chk.any() or not model.enabled:
        return Clearance(np.full(shape, FAR), np.full(shape, -1, np.int16), np.full(shape, -1, np.int16))
    qq = np.moveaxis(q, 1, -1)  # (8, P, M, 6)
    arm_chk = chk.reshape(nb // 2, 2, P, M)
    rep = np.where(arm_chk[:, 0], 0, 1)[..., None]  # branch of the arm that places it
    q_arm = np.where(rep == 0, qq[0::2], qq[1::2])  # (4, P, M, 6)
    groups = model.groups
    bi, pi, mi = np.nonzero(chk)  # the candidates to answer
    items: list[tuple[Array, NDArray[np.int16], NDArray[np.int16]]] = []
    if len(groups["static"]):  # the base: one pose for all
        st = group_clearance(model, np.zeros((1, 6)), groups["static"], exact_below, decide)
        items.append(tuple(np.full(bi.size, x[0], dtype=x.dtype) for x in st))  # type: ignore[arg-type]
    # the flange (and the tcp) is the same for every branch of a (point, γ)
    pm_any: NDArray[np.bool_] = np.asarray(chk.any(axis=0))  # (P, M)
    first = np.argmax(chk, axis=0)  # (P, M) a branch that is checked there
    q_pm = np.take_along_axis(qq, first[None, :, :, None], axis=0)[0]  # (P, M, 6)
    fl = groups["flange"]
    c, p_, o = _coherent(
        model, fl, q_pm, pm_any, exact_below, decide, near_below, fill, finest,
        turn=None if gamma is None else (_turn_radius(model, fl), np.asarray(gamma, dtype=float)),
    )
    flange = (c[pi, mi], p_[pi, mi], o[pi, mi])
    # the tool axis is the same for every γ of a point
    axis: tuple[Array, NDArray[np.int16], NDArray[np.int16]] | None = None
    has: NDArray[np.bool_] = np.asarray(pm_any.any(axis=1))
    if len(groups["axis"]) and has.any():
        pp = np.flatnonzero(has)
        mm = np.argmax(pm_any[pp], axis=1)
        ax = group_clearance(model, q_pm[pp, mm], groups["axis"], exact_below, decide)
        full = spread(ax, (pp,), (P,))
        axis = (full[0][pi], full[1][pi].astype(np.int16), full[2][pi].astype(np.int16))
    # deciding only: what the tool and the flange already put at or below the threshold needs no arm
    rest = chk
    if decide:
        near = flange[0] <= exact_below
        if axis is not None:
            near |= axis[0] <= exact_below
        rest = chk.copy()
        rest[bi[near], pi[near], mi[near]] = False
    arm_need = rest.reshape(nb // 2, 2, P, M).any(axis=1)  # (4, P, M)
    c, p_, o = _coherent(
        model, groups["arm"], q_arm.reshape(-1, M, 6), arm_need.reshape(-1, M), exact_below, decide,
        near_below, fill, finest,
    )
    rows = (bi // 2) * P + pi
    items.append((c[rows, mi], p_[rows, mi], o[rows, mi]))
    items.append(flange)
    if axis is not None:
        items.append(axis)
    if len(groups["branch"]):
        qb = qq.reshape(-1, M, 6)
        c, p_, o = _coherent(
            model, groups["branch"], qb, rest.reshape(-1, M), exact_below, decide, near_below, fill, finest
        )
        rows = bi * P + pi
        items.append((c[rows, mi], p_[rows, mi], o[rows, mi]))
    cs = np.stack([it[0] for it in items])  # (G, n)
    k = np.argmin(cs, axis=0)
    cols = np.arange(bi.size)
    clear = np.full(shape, FAR)
    part = np.full(shape, -1, np.int16)
    obst = np.full(shape, -1, np.int16)
    clear[bi, pi, mi] = cs[k, cols]
    part[bi, pi, mi] = np.stack([it[1] for it in items])[k, cols]
    obst[bi, pi, mi] = np.stack([it[2] for it in items])[k, cols]
    return Clearance(clear, part, obst)


def describe_pairs(model: CollisionModel, q: Array, mask: NDArray[np.bool_]) -> str:
    """The most frequent (robot part, object) pair among the colliding candidates ``mask (8, P, M)``
    of joint values ``q (8, 6, P, M)``: ``"spindle body against `fixture`"`` (for error messages);
    ``"collision"`` when the block query finds none of them in contact."""
    res = check_block(model, q, mask)
    col = res.collides & mask
    if not col.any():
        return "collision"
    pairs = list(zip(res.part[col].tolist(), res.obstacle[col].tolist(), strict=True))
    pp, oo = max(set(pairs), key=pairs.count)
    part = model.part_names[pp] if 0 <= pp < len(model.part_names) else "the robot"
    obst = model.env.names[oo] if 0 <= oo < len(model.env.names) else "an object"
    return f"{part} against `{obst}`"
