"""Collisions in the search (issue 12, docs/collision.md): the plan never takes a pose in which the
robot, the spindle or the tool touches the part, the fixture or the table, nor a move between CL
points whose sweep does.

Checking every candidate (CL point × γ × branch) up front costs several times the whole
optimisation, and almost all of them are far from where the plan goes. So the check is **lazy**:

1. the dynamic programme runs on the candidates as they are (``choose``), and gives a plan;
2. its poses (and the departures at reconfiguration points) are checked, and the moves between
   consecutive CL points along their sweep as the controller runs them (``_lin_sweep``: the LIN
   sampled, followed through the IK on its branch, ``postproc.collision.sweep.check_paths``);
3. around every colliding pose the γ values of its branch and its wrist twin are checked outwards
   on both sides (``WINDOW`` values at a time, further while the edge still collides), so the
   whole colliding interval is marked at once (the γ values between two contacts a stride apart
   are marked without a check of their own, ``FILL``); those candidates get ``Reason.COLLISION``
   in the store (the DP never picks them again, the γ map shows them, ``UnreachableError`` names
   them); the same γ on the same branch at the CL points before and after is checked as a plan's
   pose is, further along the path while it collides, and marked so too (``WALK``);
   a move that collides between two clear poses marks both its poses, in a wider band of γ each
   time the same move is found again; then the γ the next programme would most likely take at
   those points (the branch's stiffest γ left, ``PREDICT``) is checked as a plan's pose is, and
   where it collides its interval is marked too, which saves a round;
4. the affected segments are solved again, until the plan is clear. After ``FULL_AFTER`` rounds
   the colliding points are checked at every γ and branch; a plan still colliding after
   ``MAX_ROUNDS`` is refused (``UnreachableError``, naming the points and the objects).

``avoid(problem, store, timings) -> (Avoidance, Solved)`` runs the rounds before the safe-motion
stage (``safe.plan_motion``, which starts from the segments the last round solved and whose rounds
call ``recheck`` on their own plans),
which then plans the moves between the cuts on the cleared store; the motion checker checks those
moves and the executed CL motion against the same model (``postproc.motion.check``).
``summary(plan, avoidance)`` gives the report's figures: the smallest clearance per object along the
plan and where (CL point, line, robot part), and what the lazy passes found.

The γ map therefore shows the collisions **the lazy passes found** (near the plan, on its branch and
its twin), not every colliding candidate: the other cells were never checked.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections import Counter
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.collision import cache
from postproc.collision.block import check_block
from postproc.collision.model import CollisionModel
from postproc.collision.query import EXACT_BELOW, clearance_by_obstacle
from postproc.collision.sweep import (
    CAPSULE_RESOLVE,
    MAX_SAMPLES,
    check_joint_moves,
    check_paths,
    joint_move_samples,
    pose_table,
)
from postproc.errors import InfeasiblePoint, UnreachableError
from postproc.memo import IdentityMemo
from postproc.motion import sample as S
from postproc.optimise import assemble, choose, kernel
from postproc.optimise.plan import Plan, Reason
from postproc.optimise.problem import Problem, Timings
from postproc.optimise.store import CandidateStore
from postproc.robot import kinematics

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

WINDOW = 12  # γ values checked on each side of a colliding choice per step
FULL_AFTER = 6  # from this round on, colliding points are checked at every γ and branch
MAX_ROUNDS = 12
#: after marking the colliding intervals around a plan's choices, the choice the next round's
#: programme would most likely take at each of those points (its branch's stiffest γ left) is
#: checked as the plan's poses are (``find``), and where it collides its interval is marked too, up
#: to this many times: on the 20k bench the next round's choice at 1 427 of the 1 570 points found
#: again (about 150° away on the circle)
PREDICT = 1
DROP_ROUNDS = 2  # as ``safe.SMALL_ROUNDS``: the safe-motion stage's rounds that drop small turns
POINT_CHUNK = 256  # CL points per batch of marks (``_forbid_cells``: 8 × M bytes each)
#: (CL point, γ) cells per block query: bounds the joint values and capsule ends held at once
#: (about 2 kB a cell with the arm's capsules), large enough that numpy's work per call outweighs
#: its overhead (on the 20k bench's first round 20 % less time than at 6 400)
CELL_CHUNK = 1 << 15
#: clearances of the plan's poses are resolved up to this (m), so that most moves between clear
#: poses are proven clear by their ends alone (``find``)
POSE_EXACT = CAPSULE_RESOLVE  # the sweeps' resolution: their tables of these poses are shared
#: the sweep step (m) of the moves between CL points: a move is proven clear by samples whose
#: clearance exceeds half the step (docs/collision.md, Moves)
STEP = 0.001
#: the clearance every pose of the plan keeps beyond the margins (m): room for the sweeps' samples
#: between two poses, whose bounds vary with their place on the distance field's grid (a plan
#: hugging an object at zero clearance could never be proven clear between its points)
ROOM = 0.004
#: the marking does not refine a candidate that an upper bound already puts within this (m): it is
#: marked unless its lower bound clears ``ROOM`` (on the 20k bench's first round not one candidate
#: more is marked than by refining each, with 11 % fewer capsule evaluations)
NEAR = 2 * ROOM
#: the report's smallest clearance per object resolves every pose up to this first, and only the
#: poses nearer than it up to ``EXACT_BELOW`` (the plan keeps ``ROOM``: the objects it works near
#: come closer than this somewhere, the same figure at a fraction of the cost)
SCREEN = 0.01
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
class Avoidance:
    """What the lazy passes did. ``rounds``: programmes solved; ``checked``: candidates checked by
    the block query (besides the plan's own poses); ``colliding``: candidates found colliding and
    marked ``Reason.COLLISION``; ``points``: CL points with a marked candidate; ``moves``: moves
    between CL points found colliding between clear poses; ``pairs``: marked candidates per
    ``(robot part, object)``; ``seconds``: time spent (also in ``Plan.stage_seconds['collide']``)."""

    enabled: bool
    rounds: int = 0
    checked: int = 0
    colliding: int = 0
    points: int = 0
    moves: int = 0
    pairs: dict[tuple[str, str], int] = field(default_factory=dict)
    seconds: float = 0.0
    warnings: tuple[str, ...] = ()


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


def avoid(problem: Problem, store: CandidateStore, timings: Timings) -> tuple[Avoidance, choose.Solved]:
    """The lazy rounds (module docstring) on the candidate ``store``; a no-op without obstacles.
    -> ``(what they did, the segments their last round solved on the store as it now is)`` (the
    safe-motion stage starts from those). Raises ``UnreachableError`` when no clear plan exists
    (the programme's own error, which names collisions as a reason) or the plan still collides
    after ``MAX_ROUNDS``."""
    model = cache.model_for(problem.cell, problem.toolpath)
    if model is None or len(problem.toolpath) == 0:
        return Avoidance(enabled=model is not None), {}
    t_start = time.perf_counter()
    segs = problem.segments()
    solved: choose.Solved = {}
    edits = store.mask_edits
    checked = colliding = n_moves = 0
    marked_points: set[int] = set()
    pairs: Counter[tuple[str, str]] = Counter()
    rounds = 0
    seen: dict[int, int] = {}  # CL point -> rounds in which the move into it collided
    empty = np.zeros(0, dtype=np.int64)
    found = Found(empty, empty, empty, np.zeros(0, dtype=bool), empty, np.zeros((0, 6)))
    soft = set(problem.candidates.tolist())
    rnd = 0
    for outer in range(DROP_ROUNDS + 1):
        # the segments the safe-motion stage will end with: it drops the reconfigurations too small to
        # be worth their moves and those without a clear point, and solves again (``safe.safe_plan``)
        segs = problem.segments(sorted(soft))
        while True:
            if store.mask_edits != edits:
                solved.clear()
                edits = store.mask_edits
            t0, counted = time.perf_counter(), sum(timings.seconds.values())
            choice = choose.choose(problem, store, segs, solved, timings=timings, keep=True)
            final = choose.final_paths(problem, store, choice)
            path = final.path
            rows = assemble.rows(problem, store, choice, final, (), timings.seconds)
            # the round's final paths and rows; what choose counts itself (dp, evaluation) stays there
            inner = sum(timings.seconds.values()) - counted
            timings.add("collide_dp", time.perf_counter() - t0 - inner)
            rounds += 1
            t0 = time.perf_counter()
            found = find(model, problem, rows, path)
            if len(found) == 0 or rnd == MAX_ROUNDS:
                timings.tick("collide", t0)
                break
            n_moves += int(found.move.sum())
            full = rnd + 1 >= FULL_AFTER
            rnd += 1
            c, k, p, written = mark(problem, store, model, found, full, seen, edges=rnd > 1)
            checked += c
            colliding += k
            pairs.update(p)
            marked_points |= set(found.point.tolist())
            edits = store.mask_edits  # our own mask edits: only the segments they touch go stale
            # segments holding a marked point are solved again; the others keep their results
            _drop_stale(solved, written)
            timings.tick("collide", t0)
        if len(found) or outer == DROP_ROUNDS:
            break
        t0 = time.perf_counter()
        _, _, failed, small = assemble.build_transitions(problem, rows, {}, drop_small=True)
        timings.tick("collide", t0)
        if not failed and not small:
            break
        soft -= set(failed) | set(small)
    if len(found):
        _refuse(problem, found)
    notes = _warnings(marked_points, n_moves)
    del colliding  # counted with repeats; the store holds the marks
    if store.mask_edits != edits:
        solved = {}
    return Avoidance(
        enabled=True,
        rounds=rounds,
        checked=checked,
        colliding=store.count_marked(Reason.COLLISION),
        points=len(marked_points),
        moves=n_moves,
        pairs=dict(pairs),
        seconds=time.perf_counter() - t_start,
        warnings=tuple(notes),
    ), solved


def recheck(
    problem: Problem,
    store: CandidateStore,
    rows: assemble.Rows,
    path: I64,
    solved: choose.Solved,
    timings: Timings,
) -> bool:
    """The safe-motion stage's hook: its rounds may end with other segments than ``avoid`` solved
    (a reconfiguration whose moves collide is dropped), so each round's plan is checked as in
    ``avoid``; True when something collided and was marked (then the segments holding a marked
    point are dropped from ``solved`` and the caller solves again)."""
    model = cache.model_for(problem.cell, problem.toolpath)
    if model is None or len(problem.toolpath) == 0:
        return False
    t0 = time.perf_counter()
    found = find(model, problem, rows, path)
    if len(found):
        _, _, _, written = mark(
            problem, store, model, found, seen={int(j): 1 for j in found.point[found.move]}, edges=True
        )
        _drop_stale(solved, written)
    timings.tick("collide", t0)
    return bool(len(found))


def _drop_stale(solved: choose.Solved, points: I64) -> None:
    """The results in ``solved`` of the segments ``[lo, hi)`` holding one of ``points`` go stale
    (``choose.stale``: solved again, resumed where their forward state was kept)."""
    pts = np.unique(points)
    for key in list(solved):
        at = int(np.searchsorted(pts, key[0]))  # the first marked point at or after lo
        if at < pts.size and pts[at] < key[1]:
            choose.stale(solved, key)


class _Proven:
    """What the checks of one run's plans proved clear, so that a later round (or the safe-motion
    stage's rechecks) does not check it again: the plan's poses by ``(point, γ index, branch)``
    with their clearance, the moves between CL points by ``(point, γ index before, γ index at it,
    branch)``. A pose depends only on these (its twins of A4 / A6 by ±360° place every capsule
    alike), a move as the controller runs it too. Kept per ``Problem`` (``_proven``)."""

    def __init__(self) -> None:
        self.pose_keys = np.zeros(0, dtype=np.int64)
        self.pose_clear = np.zeros(0)
        self.move_keys = np.zeros(0, dtype=np.int64)

    def poses(self, keys: I64) -> tuple[NDArray[np.bool_], F64]:
        """``(known (n,), clearance (n,))`` of the poses ``keys``."""
        if self.pose_keys.size == 0:
            return np.zeros(keys.size, dtype=bool), np.full(keys.size, np.nan)
        at = np.minimum(np.searchsorted(self.pose_keys, keys), self.pose_keys.size - 1)
        known = self.pose_keys[at] == keys
        return known, np.where(known, self.pose_clear[at], np.nan)

    def add_poses(self, keys: I64, clear: F64) -> None:
        k = np.concatenate([self.pose_keys, keys])
        c = np.concatenate([self.pose_clear, clear])
        k, first = np.unique(k, return_index=True)
        self.pose_keys, self.pose_clear = k, c[first]

    def moves(self, keys: I64) -> NDArray[np.bool_]:
        return np.isin(keys, self.move_keys)

    def add_moves(self, keys: I64) -> None:
        self.move_keys = np.union1d(self.move_keys, keys)


_PROVEN: IdentityMemo[Problem, _Proven] = IdentityMemo()


def _proven(problem: Problem) -> _Proven:
    """The memo of ``problem`` (dropped with it)."""
    return _PROVEN.get(problem, _Proven)


def find(model: CollisionModel, problem: Problem, rows: assemble.Rows, path: I64) -> Found:
    """The colliding choices of a plan: its poses ``rows.q (N, 6)`` (grid indices ``path (N,)``),
    the departures at its reconfiguration points, and the moves between consecutive CL points of a
    segment (joint-linear; the moves through the clear height are the safe-motion stage's). What an
    earlier plan of the same problem proved clear is not checked again (``_Proven``)."""
    n = len(problem.toolpath)
    M = problem.M
    memo = _proven(problem)
    dep = sorted(rows.departures)
    q_dep = np.array([rows.departures[j][1] for j in dep]).reshape(-1, 6)
    branch = np.asarray(rows.branch, dtype=np.int64)
    pose_key = (np.arange(n, dtype=np.int64) * M + path) * 8 + branch
    known, c_known = memo.poses(pose_key)
    todo = np.flatnonzero(~known)
    c_new = _pose_clearance(model, np.vstack([rows.q[todo], q_dep]))
    c_pose = c_known.copy()
    c_pose[todo] = c_new[: todo.size]
    c_dep = c_new[todo.size :]
    need = ROOM  # a pose this close is refused too (the sweeps need the room)
    clear_new = todo[c_pose[todo] > need]
    memo.add_poses(pose_key[clear_new], c_pose[clear_new])
    bad = np.flatnonzero(c_pose <= need)
    pts = [bad]
    gam = [path[bad]]
    br = [rows.branch[bad]]
    mv = [np.zeros(bad.size, dtype=bool)]
    prev = [np.full(bad.size, -1, dtype=np.int64)]
    q_from = [np.full((bad.size, 6), np.nan)]
    if dep:
        d = np.asarray(dep, dtype=np.int64)
        hit = c_dep <= need
        g = np.array([rows.departures[j][0] for j in dep])
        dg = problem.grid[1] - problem.grid[0] if problem.M > 1 else 1.0
        gi = np.rint((g - problem.grid[0]) / dg).astype(np.int64)
        pts.append(d[hit])
        gam.append(gi[hit] % problem.M)
        br.append(kinematics.branch_index(problem.cell.robot, q_dep[hit]).astype(np.int64))
        mv.append(np.zeros(int(hit.sum()), dtype=bool))
        prev.append(np.full(int(hit.sum()), -1, dtype=np.int64))
        q_from.append(np.full((int(hit.sum()), 6), np.nan))
    # moves j-1 -> j inside a segment (from the departure where j-1 is a reconfiguration point)
    if n > 1:
        j = np.arange(1, n)
        keep = ~np.isin(j, np.asarray(rows.hard, dtype=np.int64))
        j = j[keep]
        q0 = rows.q[j - 1].copy()
        c0 = c_pose[j - 1].copy()
        g0 = path[j - 1].copy()
        plain = np.ones(j.size, dtype=bool)  # the move starts at the CL pose (not a departure)
        for i, jd in enumerate(dep):
            at = np.flatnonzero(j - 1 == jd)
            q0[at] = q_dep[i]
            c0[at] = c_dep[i]
            g0[at] = gi[i] % problem.M
            plain[at] = False
        q1, c1 = rows.q[j], c_pose[j]
        move_key = ((j * M + g0) * M + path[j]) * 8 + branch[j]
        both = (c0 > need) & (c1 > need) & ~(plain & memo.moves(move_key))
        j, q0, q1, c0, c1, g0 = j[both], q0[both], q1[both], c0[both], c1[both], g0[both]
        plain, move_key = plain[both], move_key[both]
        D = np.abs(q1 - q0) @ model.reach
        unsure = 0.5 * (c0 + c1 - D) <= 0  # clear all along otherwise (docs/collision.md, Moves)
        memo.add_moves(move_key[plain & ~unsure])
        if unsure.any():
            g1 = path[j[unsure]]
            sc = _lin_sweep(problem, model, j[unsure], g0[unsure], g1, q0[unsure])
            bad_mv = sc <= 0
            memo.add_moves(move_key[unsure][plain[unsure] & ~bad_mv])
            into = j[unsure][bad_mv]
            pts.append(into)
            gam.append(path[into])
            br.append(rows.branch[into])
            mv.append(np.ones(into.size, dtype=bool))
            prev.append(g0[unsure][bad_mv])
            q_from.append(q0[unsure][bad_mv])
    point = np.concatenate(pts).astype(np.int64)
    return Found(
        point=point,
        gamma=np.concatenate(gam).astype(np.int64),
        branch=np.concatenate(br).astype(np.int64),
        move=np.concatenate(mv),
        prev=np.concatenate(prev).astype(np.int64),
        q_from=np.concatenate(q_from),
    )


def _pose_clearance(model: CollisionModel, q: F64) -> F64:
    """``(n,)`` the clearance of the poses ``q (n, 6)`` over every capsule, resolved below
    ``POSE_EXACT`` (+inf for a row that is not finite): through ``sweep.pose_table``, whose tables the
    motion checker's sweeps of the CL motions find again at their ends."""
    out = np.full(q.shape[0], np.inf)
    ok = np.flatnonzero(np.isfinite(q).all(axis=1))
    if ok.size:
        C, _ = pose_table(model, q[ok], POSE_EXACT)
        out[ok] = C.min(axis=1) if C.shape[1] else np.inf
    return out


def _lin_sweep(problem: Problem, model: CollisionModel, j: I64, g0: I64, g1: I64, q0: F64) -> F64:
    """``(K,)`` lower bounds of the clearance along the linear moves from CL point ``j − 1`` at γ grid
    index ``g0`` (axis values ``q0 (K, 6)``) to ``j`` at ``g1``, as the controller moves them: the
    tool frame sampled (``motion.sample``, ≤ 1 mm, ≤ 0.5°), followed through the inverse kinematics
    on the start's branch, the arm joint-linear between samples (``sweep.check_paths``). A move
    that leaves its branch's reach gets −inf (the motion checker reports it)."""
    Ta, _ = problem.poses_at(problem.grid[g0], points=j - 1)
    Tb, _ = problem.poses_at(problem.grid[g1], points=j)
    smp = S.fractions(np.minimum(S.lin_pieces(Ta, Tb), S.MAX_SAMPLES))
    T = S.lin_poses(Ta, Tb, smp) @ problem.tcp_T_flange
    robot = problem.cell.robot
    branch = kinematics.branch_index(robot, q0)
    q = np.asarray(kinematics.ik(robot, T)[np.arange(smp.s.size), branch[smp.move]])  # (S, 6)
    d = np.empty_like(q)
    d[1:] = kinematics.wrap(q[1:] - q[:-1])
    d[smp.first] = kinematics.wrap(q[smp.first] - q0)
    qc = q0[smp.move] + np.cumsum(np.nan_to_num(d), axis=0)
    qc -= (np.cumsum(np.nan_to_num(d), axis=0)[smp.first] - np.nan_to_num(d)[smp.first])[smp.move]
    lost = np.zeros(j.size, dtype=bool)
    np.logical_or.at(lost, smp.move, ~np.isfinite(q).all(axis=1))
    out = np.full(j.size, -np.inf)
    ok = np.flatnonzero(~lost)
    if ok.size:
        rows = np.concatenate([np.arange(smp.first[i], smp.first[i] + smp.counts[i]) for i in ok.tolist()])
        first = np.r_[0, np.cumsum(smp.counts[ok])[:-1]].astype(np.int64)
        out[ok] = check_paths(model, qc[rows], first, smp.counts[ok], STEP).clearance
    return out


def _sweep(model: CollisionModel, q0: F64, q1: F64, step: float = STEP) -> F64:
    """``(K,)`` lower bounds of the clearance along the joint-linear moves ``q0 → q1 (K, 6)``
    sampled ``step`` apart, in chunks of at most ``sweep.MAX_SAMPLES`` samples."""
    count = joint_move_samples(model, q0, q1, step)
    out = np.empty(q0.shape[0])
    lo = 0
    while lo < count.size:
        csum = np.cumsum(count[lo:])
        hi = lo + max(1, int(np.searchsorted(csum, MAX_SAMPLES, side="right")))
        out[lo:hi] = check_joint_moves(model, q0[lo:hi], q1[lo:hi], step).clearance
        lo = hi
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
    ``find`` checks a plan's poses (clearance at most ``ROOM``)."""
    return _pose_clearance(model, _poses(problem, pts, g, br)) <= ROOM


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
    ``find`` checks the plan's poses), up to ``WALK`` points each way -> those that collide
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
    programme moves to when it stays near: the interval's edge), checked as ``find`` checks the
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
    plan's other side of the circle), checked as ``find`` checks the plan's poses (``_pose_clearance``,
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
            pairs[(_name(names_p, kk // span - 1), _name(names_o, kk % span - 1))] += nn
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


def _name(names: tuple[str, ...], k: int) -> str:
    return names[k] if 0 <= k < len(names) else "?"


def _refuse(problem: Problem, found: Found) -> None:
    """The plan still collides after ``MAX_ROUNDS``: name the points."""
    points: list[InfeasiblePoint] = []
    for k in range(min(len(found), 20)):
        j = int(found.point[k])
        what = "the move into it" if found.move[k] else "the pose"
        points.append(
            InfeasiblePoint(
                j,
                int(problem.toolpath.line[j]),
                f"collision: {what} still collides after {MAX_ROUNDS} rounds of avoidance",
            )
        )
    raise UnreachableError(points, len(np.unique(found.point)), file=problem.toolpath.source)


def _warnings(points: set[int], moves: int) -> list[str]:
    if not points:
        return []
    return [
        f"collision check: the plan avoids colliding poses at {len(points)} CL points"
        + (f" ({moves} of them for the move into them)" if moves else "")
    ]


def summary(plan: Plan, avoidance: Avoidance, objects: Objects | None = None) -> dict[str, Any]:
    """The report's figures (``Plan.collision``): per object the smallest clearance at the plan's
    poses (mm; resolved below ``EXACT_BELOW``, else a lower bound), where (CL point, line, robot
    part), and what the lazy passes found. Empty without obstacles. ``objects``: the per-object
    figures under way (``objects_soon``), used when they are of this plan's poses."""
    if not avoidance.enabled:
        return {}
    model = cache.model_for(plan.cell, plan.toolpath)
    if model is None:
        return {}
    if objects is not None and objects.q is plan.q:
        per_object = objects.job.result()
    else:
        per_object = _objects(model, plan)
    return {
        "objects": per_object,
        "colliding_candidates": avoidance.colliding,
        "checked_candidates": avoidance.checked,
        "points_avoided": avoidance.points,
        "moves_avoided": avoidance.moves,
        "rounds": avoidance.rounds,
        "by_pair": {f"{p} / {o}": n for (p, o), n in sorted(avoidance.pairs.items(), key=lambda x: -x[1])},
        "seconds": round(avoidance.seconds, 3),
        "motion_min_clearance_mm": plan.motion.get("min_collision_clearance_mm"),
        "motion_min_clearance_at": plan.motion.get("min_collision_clearance_at"),
        "map": "collisions found by the search's checks near the plan (its branch and wrist twin); "
        "other candidates unchecked",
    }


def _objects(model: CollisionModel, plan: Plan) -> list[dict[str, Any]]:
    """Per object of the model: the smallest clearance at the plan's poses and where."""
    objects = []
    q = np.asarray(plan.q, dtype=float)
    # the plan's poses were resolved capsule by capsule in the rounds (their tables are kept): their
    # smallest clearance to any object spares the screening of the poses beyond ``SCREEN``
    hint = _pose_clearance(model, q)
    for res in clearance_by_obstacle(model, q, exact_below=EXACT_BELOW, screen=SCREEN, hint=hint):
        j = int(np.argmin(res.clearance)) if res.clearance.size else -1
        c = float(res.clearance[j]) if j >= 0 else float("inf")
        oi = int(res.obstacle[j]) if j >= 0 else -1
        objects.append(
            {
                "object": _name(model.env.names, oi) if oi >= 0 else None,
                "min_clearance_mm": round(c * 1000.0, 1) if np.isfinite(c) else None,
                "resolved": bool(np.isfinite(c) and c < EXACT_BELOW),
                "point": j + 1 if j >= 0 else None,
                "line": int(plan.toolpath.line[j]) if j >= 0 else None,
                "robot_part": _name(model.part_names, int(res.part[j])) if j >= 0 else None,
            }
        )
    for o, name in zip(objects, model.env.names, strict=True):
        o["object"] = name
    return objects


@dataclass(frozen=True)
class Objects:
    """The report's per-object figures of the poses ``q`` being computed on a thread of their own
    (``objects_soon``): ``job.result()`` gives them (or raises their error)."""

    q: F64
    job: Future[list[dict[str, Any]]]


def objects_soon(plan: Plan, avoidance: Avoidance) -> Objects | None:
    """Start the report's per-object figures of ``plan``'s poses on a daemon thread (the safe-motion
    stage's last part, which does not change the poses, runs meanwhile: its motion check leaves a
    core idle) -> their ``Objects`` for ``with_summary``; None without obstacles."""
    model = cache.model_for(plan.cell, plan.toolpath) if avoidance.enabled else None
    if model is None:
        return None
    job: Future[list[dict[str, Any]]] = Future()

    def run() -> None:
        try:
            job.set_result(_objects(model, plan))
        except BaseException as exc:  # raised again by ``job.result()`` in ``summary``
            job.set_exception(exc)

    threading.Thread(target=run, name="postproc-collision-report", daemon=True).start()
    return Objects(q=plan.q, job=job)


def with_summary(plan: Plan, avoidance: Avoidance, objects: Objects | None = None) -> Plan:
    """``plan`` with ``collision = summary(plan, avoidance, objects)`` and the lazy passes' time in
    its ``stage_seconds`` (the plan itself unchanged; without obstacles ``plan`` as it is)."""
    if not avoidance.enabled:
        return plan
    t0 = time.perf_counter()
    info = summary(plan, avoidance, objects)
    seconds = dict(plan.stage_seconds)
    seconds["collide"] = seconds.get("collide", 0.0) + time.perf_counter() - t0
    return dataclasses.replace(
        plan, collision=info, stage_seconds=seconds, warnings=tuple(plan.warnings) + avoidance.warnings
    )
