"""Collision checks along a motion, not only at its ends (the moves between CL points, the joint moves
of the safe-motion work).

* ``check_joint_moves(model, q0, q1)``: joint-linear moves (what a PTP / MoveAbsJ does). A joint
  step Δq moves every point of capsule k by at most ``Σ_i |Δq_i| · lever[k, i]`` (``lever``: a
  bound of the capsule's distance from joint axis i), so a move whose ends keep each capsule clear
  by more than half of that capsule's motion is clear all along (a pose at t has moved at most t·D
  from q0 and (1 − t)·D from q1). Capsule by capsule, the moves this leaves open are cut in half
  in joint space, and the halves again, until each capsule is decided or moves no more than ``step``
  along its piece; such a piece is then bounded as two samples ``step`` apart, so nothing thinner
  than ``step`` can slip between them. ``step`` defaults to the smallest obstacle margin.
* ``check_tool_move(model, T0, T1, q_start)``: a straight tool motion (LIN / MoveL: the tool tip on a
  line, the orientation turning about one axis), sampled so that no tool point moves by more than
  ``step`` between samples, solved on the branch of ``q_start``; between samples the arm moves
  joint-linearly to first order, checked as above.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.collision.model import GROUPS, Capsules, CollisionModel
from postproc.collision.query import capsule_clearance, capsule_ends
from postproc.memo import IdentityMemo
from postproc.robot import kinematics as K
from postproc.threads import configured_threads

Array = NDArray[np.float64]
MAX_SAMPLES = 200_000  # per call: a move that would need more is refused (ValueError)
#: m: the sweeps resolve each capsule's clearance up to this (or their step, if larger) at their
#: samples (a piece is proven clear where its ends keep every capsule clear by more than half of
#: the capsule's motion along it)
CAPSULE_RESOLVE = 0.02
MAX_HALVINGS = 40  # of a piece in ``_refine``: far more than any finite motion needs down to ``step``
#: rad: ``pose_table`` serves a pose from the table of one whose axis values round to the same
#: multiples of this (each capsule's clearance lowered by the most it can move over that much)
POSE_QUANTUM = 1e-9
PARALLEL_ROWS = 2000  # poses per worker thread at least (``capsule_table``)
POSE_MEMO_ROWS = 200_000  # poses kept per model by ``pose_table`` (10 bytes a capsule: 32 MB at 16)
#: rad: ``check_paths`` serves a sampled path from the result of one swept before whose ends round to
#: the same multiples of ``PATH_KEY``, with as many samples, each within ``PATH_TOLERANCE`` of ours on
#: every axis (its clearance lowered by the most a capsule point moves over that much)
PATH_KEY = 1e-6
PATH_TOLERANCE = 1e-7
#: samples of the swept paths kept per model by ``check_paths`` (48 bytes each: 48 MB); on the 20k
#: benchmark the rounds sample about 18 000 and the motion checker finds 2 190 of its 2 399
#: sampled CL motions among them
PATH_MEMO_SAMPLES = 1_000_000


@dataclass(frozen=True)
class SweepClearance:
    """Per move: ``clearance (N,)`` m, a lower bound of the smallest clearance anywhere along it
    (≤ 0: it may touch); ``at (N,)`` in [0, 1], where along the move the worst sample lies;
    ``part``, ``obstacle (N,)`` int16 of that sample (−1: none near); ``samples (N,)`` how many
    poses were checked; ``reachable (N,)`` False where a tool move leaves the arm's reach (its
    clearance is then −inf)."""

    clearance: Array
    at: Array
    part: NDArray[np.int16]
    obstacle: NDArray[np.int16]
    samples: NDArray[np.int64]
    reachable: NDArray[np.bool_]


def default_step(model: CollisionModel) -> float:
    """The sweep's spacing: the smallest obstacle margin (at least 1 mm; 5 mm with no obstacles)."""
    m = model.env.margin
    return float(max(np.min(m), 0.001)) if m.size else 0.005


def joint_move_samples(model: CollisionModel, q0: Array, q1: Array, step: float) -> NDArray[np.int64]:
    """``q0, q1 (N, 6)`` -> ``(N,)`` samples (both ends included) so that no capsule point moves by
    more than ``step`` between two of them."""
    travel = np.abs(np.asarray(q1, dtype=float) - np.asarray(q0, dtype=float)) @ model.reach
    return np.maximum(2, np.ceil(travel / step).astype(np.int64) + 1)


def check_joint_moves(
    model: CollisionModel, q0: Array, q1: Array, step: float | None = None
) -> SweepClearance:
    """Joint-linear moves ``q0 → q1 (N, 6)`` rad (or ``(6,)``) -> ``SweepClearance`` of shape
    ``(N,)``. Raises ``ValueError`` when the moves need more than ``MAX_SAMPLES`` samples."""
    a = np.atleast_2d(np.asarray(q0, dtype=float))
    b = np.atleast_2d(np.asarray(q1, dtype=float))
    if a.shape != b.shape or a.shape[1] != 6:
        raise ValueError(f"moves need q0 and q1 of the same shape (N, 6), got {a.shape} and {b.shape}")
    s = default_step(model) if step is None else float(step)
    if s <= 0:
        raise ValueError("the sweep step must be positive")
    n = a.shape[0]
    caps = all_capsules(model)
    ends, back = np.unique(np.concatenate([a, b]), axis=0, return_inverse=True)  # each pose once
    C, O = capsule_table(model, ends, caps, max(CAPSULE_RESOLVE, s))
    C, O = C[back.ravel()], O[back.ravel()]
    c0, c1, o0, o1 = C[:n], C[n:], O[:n], O[n:]
    # a move whose ends keep every capsule clear by more than half its motion is clear all along;
    # the others are halved where needed (``_refine``), never finer than ``step`` of capsule motion
    open_ = (_piece_bound(c0, c1, np.abs(b - a) @ caps.lever.T) <= 0.5 * s).any(axis=1)
    open_ &= ~(np.minimum(c0, c1) <= 0).any(axis=1)
    if open_.any():
        total = int(joint_move_samples(model, a[open_], b[open_], s).sum())
        if total > MAX_SAMPLES:
            raise ValueError(
                f"the moves need {total} samples at {s * 1000:g} mm (limit {MAX_SAMPLES}): split them"
            )
    low, at, part, obst, evals = _refine(model, caps, a, b, c0, c1, o0, o1, s)
    return SweepClearance(
        clearance=low,
        at=at,
        part=part,
        obstacle=obst,
        samples=2 + evals,
        reachable=np.ones(n, dtype=bool),
    )


def _slerp_rotations(R0: Array, R1: Array, t: Array) -> Array:
    """Rotations from ``R0`` to ``R1 (3, 3)`` at ``t (n,)`` about their relative axis."""
    Rr = R0.T @ R1
    angle = float(np.arccos(np.clip((np.trace(Rr) - 1.0) / 2.0, -1.0, 1.0)))
    if angle < 1e-12:
        return np.broadcast_to(R0, (t.size, 3, 3)).copy()
    if np.pi - angle < 1e-6:  # half turn: the axis from the symmetric part
        w, v = np.linalg.eigh((Rr + Rr.T) / 2.0)
        axis = v[:, int(np.argmax(w))]
    else:
        axis = np.array([Rr[2, 1] - Rr[1, 2], Rr[0, 2] - Rr[2, 0], Rr[1, 0] - Rr[0, 1]]) / (
            2.0 * np.sin(angle)
        )
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    th = angle * t
    Rt = (
        np.eye(3)[None]
        + np.sin(th)[:, None, None] * k[None]
        + (1 - np.cos(th))[:, None, None] * (k @ k)[None]
    )
    return np.asarray(R0[None] @ Rt)


def check_tool_move(
    model: CollisionModel, T0: Array, T1: Array, q_start: Array, step: float | None = None
) -> SweepClearance:
    """A straight tool move from ``base_T_tcp`` ``T0`` to ``T1 (4, 4)``, starting at the joint values
    ``q_start (6,)`` (its IK branch is kept, wide joints follow the nearest twin) -> a
    ``SweepClearance`` of shape ``(1,)``; unreachable on the way: ``reachable`` False."""
    s = default_step(model) if step is None else float(step)
    T0 = np.asarray(T0, dtype=float)
    T1 = np.asarray(T1, dtype=float)
    robot = model.robot
    # tool points: the capsules of the tool and the flange, at most this far from the tcp
    ft = model.flange_T_tcp
    tcp_T_flange = np.linalg.inv(ft)
    far = 0.0
    for g in ("axis", "flange"):
        caps = model.groups[g]
        for k in range(len(caps)):
            ends = np.stack([caps.a[k], caps.b[k]])
            if int(caps.frame[k]) == 6:
                ends = ends @ tcp_T_flange[:3, :3].T + tcp_T_flange[:3, 3]
            far = max(far, float(np.linalg.norm(ends, axis=1).max()))
    Rr = T0[:3, :3].T @ T1[:3, :3]
    angle = float(np.arccos(np.clip((np.trace(Rr) - 1.0) / 2.0, -1.0, 1.0)))
    travel = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3])) + angle * far
    n = max(2, int(np.ceil(travel / s)) + 1)
    if n > MAX_SAMPLES:
        raise ValueError(
            f"the tool move needs {n} samples at {s * 1000:g} mm (limit {MAX_SAMPLES}): split it"
        )
    t = np.linspace(0.0, 1.0, n)
    T = np.zeros((n, 4, 4))
    T[:, :3, :3] = _slerp_rotations(T0[:3, :3], T1[:3, :3], t)
    T[:, :3, 3] = T0[:3, 3] + t[:, None] * (T1[:3, 3] - T0[:3, 3])
    T[:, 3, 3] = 1.0
    q_all = np.ascontiguousarray(K.ik(robot, T @ tcp_T_flange))  # (n, 8, 6)
    branch = int(K.branch_index(robot, np.asarray(q_start, dtype=float)))
    q = q_all[:, branch]
    if not np.isfinite(q).all():
        bad = int(np.flatnonzero(~np.isfinite(q).all(axis=1))[0])
        return SweepClearance(
            clearance=np.array([-np.inf]),
            at=np.array([t[bad]]),
            part=np.array([-1], np.int16),
            obstacle=np.array([-1], np.int16),
            samples=np.array([n]),
            reachable=np.array([False]),
        )
    path = np.empty_like(q)
    prev = np.asarray(q_start, dtype=float)
    for i in range(n):  # wide joints continue from the previous sample (a short loop over samples)
        prev = path[i] = K.nearest_twin(robot, q[i], prev)
    moves = check_joint_moves(model, path[:-1], path[1:], s)
    k = int(np.argmin(moves.clearance))
    return SweepClearance(
        clearance=np.array([moves.clearance[k]]),
        at=np.array([(k + moves.at[k]) / (n - 1)]),
        part=moves.part[k : k + 1],
        obstacle=moves.obstacle[k : k + 1],
        samples=np.array([int(moves.samples.sum())]),
        reachable=np.array([True]),
    )


def check_paths(
    model: CollisionModel,
    q: Array,
    first: NDArray[np.int64],
    count: NDArray[np.int64],
    step: float | None = None,
) -> SweepClearance:
    """Paths through joint space given by their samples ``q (S, 6)`` rad (path k: rows
    ``first[k] … first[k] + count[k] − 1``, e.g. a linear move followed through the inverse
    kinematics), joint-linear between samples -> ``SweepClearance`` of shape ``(K,)``.

    Capsule by capsule (``capsule_table``): a path whose ends keep each capsule clear by more than
    half of that capsule's motion along the whole path is clear all along; in the others, the
    capsules that this leaves open are checked at every sample, each piece between two samples is
    decided the same way, and a piece still undecided is cut in half in joint space, down to pieces
    along which no capsule point moves more than ``step`` (``_refine``: the bound of
    ``check_joint_moves``, but capsule by capsule and only where needed). A path sampled before for
    the same model and step, within ``PATH_TOLERANCE`` at every sample, is served from that result
    (``_PathMemo``: the search and the motion checker sweep the same CL motions)."""
    s = default_step(model) if step is None else float(step)
    q = np.asarray(q, dtype=float)
    first = np.asarray(first, dtype=np.int64)
    count = np.asarray(count, dtype=np.int64)
    K = first.size
    last = first + count - 1
    out_c = np.full(K, np.inf)
    out_at = np.zeros(K)
    out_p = np.full(K, -1, np.int16)
    out_o = np.full(K, -1, np.int16)
    samples = np.full(K, 2, dtype=np.int64)
    if K == 0:
        return SweepClearance(out_c, out_at, out_p, out_o, samples, np.ones(0, dtype=bool))
    caps = all_capsules(model)
    owner = np.repeat(np.arange(K), count)
    dq = np.zeros_like(q)
    dq[1:] = np.abs(np.diff(q, axis=0))
    dq[first] = 0.0  # no travel into a path's first sample
    travel_q = np.zeros((K, 6))
    np.add.at(travel_q, owner, dq)
    # the ends, each pose once (consecutive paths of a program share them)
    ends, back = np.unique(np.concatenate([q[first], q[last]]), axis=0, return_inverse=True)
    ends_c, ends_o = pose_table(model, ends, max(CAPSULE_RESOLVE, s))
    ends_c, ends_o = ends_c[back.ravel()], ends_o[back.ravel()]
    c0, c1 = ends_c[:K], ends_c[K:]
    bound = _piece_bound(c0, c1, travel_q @ caps.lever.T)  # (K, caps)
    kb = np.argmin(bound, axis=1)
    rk = np.arange(K)
    out_c = bound[rk, kb]
    pick0 = c0[rk, kb] <= c1[rk, kb]
    out_at = np.where(pick0, 0.0, 1.0)
    out_p = np.where(np.isfinite(out_c), caps.index[kb], -1).astype(np.int16)
    out_o = np.where(pick0, ends_o[:K][rk, kb], ends_o[K:][rk, kb]).astype(np.int16)
    todo = np.flatnonzero(~(out_c > 0.5 * s) & (count > 1))
    # a path sampled before (the search sweeps the plan's CL motions, the motion checker the same
    # motions of the program) is served from that result
    memo = _PATHS.get(model, _PathMemo)
    todo = memo.serve(q, first, count, todo, s, caps, (out_c, out_at, out_p, out_o, samples))
    if todo.size == 0:
        return SweepClearance(out_c, out_at, out_p, out_o, samples, np.ones(K, dtype=bool))
    rows = _path_rows(first, count, todo)
    # at the samples, only the capsules the whole path's bound leaves open (the others stay clear)
    open_caps = bound <= 0.5 * s  # (K, caps)
    C, O = capsule_table(model, q[rows], caps, max(CAPSULE_RESOLVE, s), open_caps[owner[rows]])
    at_row = np.full(q.shape[0], -1, dtype=np.int64)
    at_row[rows] = np.arange(rows.size)
    pieces = rows[np.isin(rows, first, invert=True)]  # pieces (i−1 → i) of the paths to decide
    ia, ib = at_row[pieces - 1], at_row[pieces]
    low, at, part, obst, _ = _refine(model, caps, q[pieces - 1], q[pieces], C[ia], C[ib], O[ia], O[ib], s)
    piece_owner = owner[pieces]
    worst = np.full(K, np.inf)
    np.minimum.at(worst, piece_owner, low)
    order = np.lexsort((low, piece_owner))  # per path, its worst piece first
    po = piece_owner[order]
    head = order[np.r_[True, po[1:] != po[:-1]]]
    for i in head.tolist():
        k = int(piece_owner[i])
        samples[k] = int(count[k])
        out_c[k] = worst[k]
        j = int(pieces[i])
        out_at[k] = (j - 1 - first[k] + at[i]) / max(1, count[k] - 1)
        out_p[k] = part[i]
        out_o[k] = obst[i]
    memo.add(q, first, count, todo, s, (out_c, out_at, out_p, out_o, samples))
    return SweepClearance(out_c, out_at, out_p, out_o, samples, np.ones(K, dtype=bool))


def _path_rows(first: NDArray[np.int64], count: NDArray[np.int64], ks: NDArray[np.intp]) -> NDArray[np.int64]:
    """The sample rows of the paths ``ks``, path after path (path k: ``first[k] … first[k] +
    count[k] − 1``)."""
    return np.concatenate([np.arange(first[k], first[k] + count[k]) for k in ks.tolist()])


_Results = tuple[Array, Array, NDArray[np.int16], NDArray[np.int16], NDArray[np.int64]]


class _PathMemo:
    """The results of the paths ``check_paths`` sampled for one model: by their step, their number
    of samples and their ends rounded to ``PATH_KEY``, each with its samples, so that a path is
    served only from one that lies within ``PATH_TOLERANCE`` of it at every sample."""

    def __init__(self) -> None:
        self.index: dict[tuple[float, int, bytes], int] = {}
        self.q: list[Array] = []  # per entry its samples (count, 6)
        self.res: list[tuple[float, float, int, int, int]] = []  # clearance, at, part, obstacle, samples
        self.held = 0  # samples kept
        self.lock = threading.Lock()

    @staticmethod
    def _keys(q: Array, first: NDArray[np.int64], count: NDArray[np.int64], ks: NDArray[np.intp],
              step: float) -> list[tuple[float, int, bytes]]:
        ends = np.concatenate([q[first[ks]], q[first[ks] + count[ks] - 1]], axis=1)  # (n, 12)
        r = np.rint(ends / PATH_KEY).astype(np.int64)
        return [(step, int(c), row.tobytes()) for c, row in zip(count[ks].tolist(), r, strict=True)]

    def serve(
        self, q: Array, first: NDArray[np.int64], count: NDArray[np.int64], todo: NDArray[np.intp],
        step: float, caps: Capsules, out: _Results,
    ) -> NDArray[np.intp]:
        """Fill ``out`` (``check_paths``' arrays) for the paths ``todo`` found here -> those left to
        sweep. A served clearance is the kept one less the most any capsule point can
        move between the two paths: joint-linear between samples, both paths lie within their
        largest axis difference at the samples of each other all along."""
        if todo.size == 0 or not self.index:
            return todo
        keys = self._keys(q, first, count, todo, step)
        with self.lock:
            at = np.array([self.index.get(k, -1) for k in keys], dtype=np.int64)
            hit = np.flatnonzero(at >= 0)
            kept = [self.q[e] for e in at[hit].tolist()]
            res = [self.res[e] for e in at[hit].tolist()]
        if hit.size == 0:
            return todo
        ks = todo[hit]
        diff = np.abs(q[_path_rows(first, count, ks)] - np.concatenate(kept))  # (rows, 6)
        starts = np.r_[0, np.cumsum(count[ks])[:-1]].astype(np.intp)
        worst = np.maximum.reduceat(diff, starts, axis=0)  # (hits, 6) per axis, the largest difference
        ok = worst.max(axis=1) <= PATH_TOLERANCE
        shift = (worst @ caps.lever.T).max(axis=1)  # how far a capsule point can be apart
        out_c, out_at, out_p, out_o, samples = out
        for i in np.flatnonzero(ok).tolist():
            k = int(ks[i])
            c, a, p, o, n = res[i]
            out_c[k], out_at[k], out_p[k], out_o[k], samples[k] = c - shift[i], a, p, o, n
        return np.setdiff1d(todo, ks[ok])

    def add(self, q: Array, first: NDArray[np.int64], count: NDArray[np.int64], ks: NDArray[np.intp],
            step: float, out: _Results) -> None:
        """Keep the results ``out`` of the paths ``ks`` just swept (all of them dropped first when
        they would exceed ``PATH_MEMO_SAMPLES``)."""
        n = int(count[ks].sum())
        if ks.size == 0 or n > PATH_MEMO_SAMPLES:
            return
        keys = self._keys(q, first, count, ks, step)
        out_c, out_at, out_p, out_o, samples = out
        with self.lock:
            if self.held + n > PATH_MEMO_SAMPLES:
                self.index.clear()
                self.q.clear()
                self.res.clear()
                self.held = 0
            for key, k in zip(keys, ks.tolist(), strict=True):
                if key in self.index:
                    continue
                self.index[key] = len(self.q)
                self.q.append(q[first[k] : first[k] + count[k]].copy())
                self.res.append(
                    (float(out_c[k]), float(out_at[k]), int(out_p[k]), int(out_o[k]), int(samples[k]))
                )
                self.held += int(count[k])


_PATHS: IdentityMemo[CollisionModel, _PathMemo] = IdentityMemo()  # a model's paths go with it


def all_capsules(model: CollisionModel) -> Capsules:
    """Every capsule of the model in one ``Capsules`` (the groups in ``model.GROUPS`` order)."""
    gs = [model.groups[g] for g in GROUPS if g in model.groups]
    return Capsules(
        frame=np.concatenate([g.frame for g in gs]),
        a=np.concatenate([g.a for g in gs]).reshape(-1, 3),
        b=np.concatenate([g.b for g in gs]).reshape(-1, 3),
        radius=np.concatenate([g.radius for g in gs]),
        part_ok=np.concatenate([g.part_ok for g in gs]),
        index=np.concatenate([g.index for g in gs]),
        lever=np.concatenate([g.lever for g in gs]).reshape(-1, 6),
    )


def capsule_table(
    model: CollisionModel,
    q: Array,
    caps: Capsules,
    exact_below: float,
    mask: NDArray[np.bool_] | None = None,
) -> tuple[Array, NDArray[np.int16]]:
    """Clearance of each capsule ``caps`` (``all_capsules``) for joint values ``q (n, 6)`` ->
    ``(lower bounds (n, K) m, nearest obstacle (n, K))``, resolved below ``exact_below``; ``mask
    (n, K)``: only those (the others +inf, −1). Large tables are split by rows over the worker
    threads (``configured_threads``; the rows are independent, the result the same)."""
    n = q.shape[0]
    workers = min(configured_threads(), n // PARALLEL_ROWS)
    if workers > 1:
        cut = np.linspace(0, n, workers + 1).astype(np.int64).tolist()

        def part(i: int) -> tuple[Array, NDArray[np.int16]]:
            a, b = cut[i], cut[i + 1]
            return _capsule_table(model, q[a:b], caps, exact_below, None if mask is None else mask[a:b])

        with ThreadPoolExecutor(max_workers=workers) as pool:
            parts = list(pool.map(part, range(workers)))
        return np.concatenate([x[0] for x in parts]), np.concatenate([x[1] for x in parts])
    return _capsule_table(model, q, caps, exact_below, mask)


def _capsule_table(
    model: CollisionModel,
    q: Array,
    caps: Capsules,
    exact_below: float,
    mask: NDArray[np.bool_] | None = None,
) -> tuple[Array, NDArray[np.int16]]:
    n, K = q.shape[0], len(caps)
    lo = np.full((n, K), np.inf)
    ob = np.full((n, K), -1, np.int16)
    if n == 0 or K == 0:
        return lo, ob
    sel = np.ones((n, K), dtype=bool) if mask is None else mask
    rows = np.flatnonzero(sel.any(axis=1))
    if rows.size == 0:
        return lo, ob
    A, B = capsule_ends(model, q[rows], caps)  # (r, K, 3)
    m = sel[rows]
    c, o, _, _ = capsule_clearance(
        model.env, A[m], B[m], np.broadcast_to(caps.radius, m.shape)[m],
        np.broadcast_to(caps.part_ok, m.shape)[m], exact_below,
    )
    sub_lo = np.full(m.shape, np.inf)
    sub_ob = np.full(m.shape, -1, np.int16)
    sub_lo[m], sub_ob[m] = c, o
    lo[rows], ob[rows] = sub_lo, sub_ob
    return lo, ob


class _PoseTable:
    """The capsule tables of one resolution: rows in the order they came, the poses' keys (their
    axis values as multiples of ``POSE_QUANTUM``) found through their hashes kept sorted."""

    def __init__(self, K: int) -> None:
        self.n = 0
        self.keys = np.zeros((0, 6), dtype=np.int64)
        self.C: Array = np.zeros((0, K))
        self.O: NDArray[np.int16] = np.zeros((0, K), dtype=np.int16)
        self.hashes = np.zeros(0, dtype=np.uint64)  # sorted
        self.rows = np.zeros(0, dtype=np.int64)  # the row of each sorted hash

    def find(self, key: NDArray[np.int64]) -> NDArray[np.int64]:
        """``key (m, 6)`` -> ``(m,)`` the row of each pose, −1 where it has none."""
        if self.n == 0 or key.shape[0] == 0:
            return np.full(key.shape[0], -1, dtype=np.int64)
        h = _pose_hash(key)
        pos = np.minimum(np.searchsorted(self.hashes, h), self.n - 1)
        row = self.rows[pos]
        ok = (self.hashes[pos] == h) & (self.keys[row] == key).all(axis=1)  # a hash is not a key
        return np.where(ok, row, -1)

    def add(self, key: NDArray[np.int64], C: Array, O: NDArray[np.int16]) -> None:
        """Append the tables ``C, O (u, K)`` of the distinct poses ``key (u, 6)``."""
        u = key.shape[0]
        if self.n + u > self.keys.shape[0]:  # room for twice as many rows
            cap = max(2 * (self.n + u), 1024)
            for name in ("keys", "C", "O"):
                old = getattr(self, name)
                grown = np.empty((cap, old.shape[1]), dtype=old.dtype)
                grown[: self.n] = old[: self.n]
                setattr(self, name, grown)
        self.keys[self.n : self.n + u], self.C[self.n : self.n + u], self.O[self.n : self.n + u] = key, C, O
        h = _pose_hash(key)
        order = np.argsort(h, kind="stable")
        at = np.searchsorted(self.hashes, h[order])
        self.hashes = np.insert(self.hashes, at, h[order])
        self.rows = np.insert(self.rows, at, self.n + order)
        self.n += u


def _pose_hash(key: NDArray[np.int64]) -> NDArray[np.uint64]:
    """``(m, 6)`` int64 -> ``(m,)`` a 64-bit mix of each row (multiplications wrap around)."""
    k = key.view(np.uint64)
    h = np.full(key.shape[0], 0x9E3779B97F4A7C15, dtype=np.uint64)
    for i in range(6):
        h ^= k[:, i]
        h *= np.uint64(0xBF58476D1CE4E5B9)
        h ^= h >> np.uint64(31)
    return h


class _PoseMemo:
    """The capsule tables of the poses ``pose_table`` resolved for one model, by the resolution
    asked for and their axis values rounded to ``POSE_QUANTUM``."""

    def __init__(self) -> None:
        self.tables: dict[float, _PoseTable] = {}
        self.lock = threading.Lock()


_MEMOS: IdentityMemo[CollisionModel, _PoseMemo] = IdentityMemo()  # a model's tables go with it


def pose_table(model: CollisionModel, q: Array, exact_below: float) -> tuple[Array, NDArray[np.int16]]:
    """``capsule_table`` of every capsule (``all_capsules``) at the poses ``q (n, 6)`` (finite),
    resolved below ``exact_below``, each pose computed once per model: the search checks the plan's
    poses, and the CL motions the motion checker sweeps start and end at them. A pose is served
    from the table of a pose whose axis values round to the same multiples of ``POSE_QUANTUM``,
    every clearance lowered by how far its capsule can move over that much (``lever``, about
    1e-8 m), so the table is a lower bound at every pose it serves."""
    caps = all_capsules(model)
    q = np.asarray(q, dtype=float)
    n, K = q.shape[0], len(caps)
    key = np.rint(q / POSE_QUANTUM).astype(np.int64)
    memo = _MEMOS.get(model, _PoseMemo)
    out_c = np.empty((n, K))
    out_o = np.empty((n, K), dtype=np.int16)
    with memo.lock:
        table = memo.tables.get(exact_below)
        if table is None or table.C.shape[1] != K:
            at = np.full(n, -1, dtype=np.int64)
        else:
            at = table.find(key)
            hit = np.flatnonzero(at >= 0)
            out_c[hit], out_o[hit] = table.C[at[hit]], table.O[at[hit]]
    miss = np.flatnonzero(at < 0)
    if miss.size == 0:
        return out_c, out_o
    _, first, inverse = np.unique(key[miss], axis=0, return_index=True, return_inverse=True)
    C, O = capsule_table(model, q[miss[first]], caps, exact_below)
    C = C - POSE_QUANTUM * caps.lever.sum(axis=1)
    out_c[miss], out_o[miss] = C[inverse.ravel()], O[inverse.ravel()]
    with memo.lock:
        held = sum(t.n for t in memo.tables.values())
        table = memo.tables.get(exact_below)
        if held + first.size > POSE_MEMO_ROWS or (table is not None and table.C.shape[1] != K):
            memo.tables.clear()  # full (or another set of capsules): start again
        table = memo.tables.setdefault(exact_below, _PoseTable(K))
        new = key[miss[first]]
        fresh = table.find(new) < 0  # another thread may have added some meanwhile
        table.add(new[fresh], C[fresh], O[fresh])
    return out_c, out_o


def _piece_bound(c0: Array, c1: Array, D: Array) -> Array:
    """Per capsule, a lower bound of its clearance along a piece whose ends have ``c0, c1`` and on
    which none of its points moves more than ``D`` (all ``(..., K)``): at a fraction t a point is
    within t·D of where it was at the start and (1 − t)·D of where it is at the end, so the clearance
    is at least max(c0 − tD, c1 − (1 − t)D) ≥ min(c0, c1, (c0 + c1 − D) / 2)."""
    with np.errstate(invalid="ignore"):
        return np.minimum(np.minimum(c0, c1), 0.5 * (c0 + c1 - D))


def _refine(
    model: CollisionModel,
    caps: Capsules,
    qa: Array,
    qb: Array,
    ca: Array,
    cb: Array,
    oa: NDArray[np.int16],
    ob: NDArray[np.int16],
    step: float,
) -> tuple[Array, Array, NDArray[np.int16], NDArray[np.int16], NDArray[np.int64]]:
    """Joint-linear pieces ``qa → qb (P, 6)`` with their ends' capsule clearances ``ca, cb (P, K)``
    and nearest obstacles ``oa, ob`` -> per piece ``(lower bound of the clearance along it (P,),
    where along it the worst end lies (P,) in [0, 1], its robot part, its obstacle, the poses
    evaluated between its ends)``.

    A capsule is decided on a piece when ``_piece_bound`` exceeds half a ``step`` (clear all
    along), when an end already touches, or when none of its points moves more than ``step`` along
    the piece (then the bound stands, as for two samples ``step`` apart). Pieces with an undecided
    capsule are cut in half (the midpoint evaluated for those capsules only) until everything is
    decided; a piece found touching anywhere stops there."""
    P, K = ca.shape
    low = np.full(P, np.inf)
    at = np.zeros(P)
    part = np.full(P, -1, np.int16)
    obst = np.full(P, -1, np.int16)
    evals = np.zeros(P, dtype=np.int64)
    if P == 0:
        return low, at, part, obst, evals
    lever = caps.lever
    # the work list: leaves of the halving, each a sub-piece [ta, tb] of piece ``own``
    own = np.arange(P)
    ta, tb = np.zeros(P), np.ones(P)
    for _ in range(MAX_HALVINGS + 1):
        D = np.abs(qb - qa) @ lever.T  # (W, K)
        bnd = _piece_bound(ca, cb, D)
        touch: NDArray[np.bool_] = np.asarray((np.minimum(ca, cb) <= 0).any(axis=1))
        # capsules to decide on halves: not proven clear by more than half a step (the resolution
        # of ``check_joint_moves``' samples), while their motion along the piece exceeds a step
        open_ = (bnd <= 0.5 * step) & (D > step) & ~touch[:, None]
        # what is decided counts for the piece: its smallest bound and where (a leaf that touches at
        # an end: the clearances there, which name what touches, not the other capsules' bounds)
        dec = np.where(touch[:, None], np.minimum(ca, cb), np.where(open_, np.inf, bnd))
        k = np.argmin(dec, axis=1)
        w = np.arange(own.size)
        val = dec[w, k]
        better = val < low[own]
        if better.any():
            # the smallest per piece among this level's leaves
            order = np.lexsort((val, own))
            head = order[np.r_[True, own[order][1:] != own[order][:-1]]]
            head = head[val[head] < low[own[head]]]
            pk = own[head]
            kk = k[head]
            first_end = ca[head, kk] <= cb[head, kk]
            low[pk] = val[head]
            at[pk] = np.where(first_end, ta[head], tb[head])
            part[pk] = caps.index[kk]
            obst[pk] = np.where(first_end, oa[head, kk], ob[head, kk])
        go = open_.any(axis=1) & (low[own] > 0)  # a piece already touching needs no more halving
        if not go.any():
            break
        g = np.flatnonzero(go)
        np.add.at(evals, own[g], 1)
        qm = 0.5 * (qa[g] + qb[g])
        mask = open_[g]
        cm, om = capsule_table(model, qm, caps, max(CAPSULE_RESOLVE, step), mask)
        keep_a = np.where(mask, ca[g], np.inf)
        keep_b = np.where(mask, cb[g], np.inf)
        tm = 0.5 * (ta[g] + tb[g])
        qa, qb = np.concatenate([qa[g], qm]), np.concatenate([qm, qb[g]])
        ca, cb = np.concatenate([keep_a, cm]), np.concatenate([cm, keep_b])
        oa, ob = np.concatenate([oa[g], om]), np.concatenate([om, ob[g]])
        ta, tb = np.concatenate([ta[g], tm]), np.concatenate([tm, tb[g]])
        own = np.concatenate([own[g], own[g]])
    else:  # pieces still open after MAX_HALVINGS (cannot happen for finite motions): not proven clear
        low[np.unique(own)] = np.minimum(low[np.unique(own)], 0.0)
    return low, at, part, obst, evals
