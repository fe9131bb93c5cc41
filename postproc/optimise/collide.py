"""Collisions in the search (issue 12, docs/collision.md): the plan never takes a pose in which the
robot, the spindle or the tool touches the part, the fixture or the table, nor a move between CL
points whose sweep does.

Checking every candidate (CL point × γ × branch) up front costs several times the whole
optimisation, and almost all of them are far from where the plan goes. So the check is **lazy**:

1. the dynamic programme runs on the candidates as they are (``choose``), and gives a plan;
2. its poses (and the departures at reconfiguration points) are checked, and the moves between
   consecutive CL points along their sweep as the controller runs them (``_lin_sweep``: the LIN
   sampled, followed through the IK on its branch, ``postproc.collision.sweep.check_paths``);
3. around every colliding pose the candidates that collide are marked (``postproc.optimise.marking``:
   the γ values of its branch and its wrist twin outwards on both sides, the whole colliding
   interval at once; the same γ at the CL points before and after; both poses of a move that
   collides between clear ones; the γ the next programme would most likely take there): those
   candidates get ``Reason.COLLISION`` in the store (the DP never picks them again, the γ map
   shows them, ``UnreachableError`` names them);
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
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.collision import cache
from postproc.collision.model import CollisionModel
from postproc.collision.query import EXACT_BELOW, clearance_by_obstacle
from postproc.collision.sweep import check_paths
from postproc.errors import InfeasiblePoint, UnreachableError
from postproc.memo import IdentityMemo
from postproc.motion import sample as S
from postproc.optimise import assemble, choose
from postproc.optimise.marking import ROOM, Found, mark, name_at, pose_clearance
from postproc.optimise.plan import Plan, Reason
from postproc.optimise.problem import Problem, Timings
from postproc.optimise.store import CandidateStore
from postproc.robot import kinematics

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

FULL_AFTER = 6  # from this round on, colliding points are checked at every γ and branch
MAX_ROUNDS = 12
DROP_ROUNDS = 2  # as ``safe.SMALL_ROUNDS``: the safe-motion stage's rounds that drop small turns
#: the sweep step (m) of the moves between CL points: a move is proven clear by samples whose
#: clearance exceeds half the step (docs/collision.md, Moves)
STEP = 0.001
#: the report's smallest clearance per object resolves every pose up to this first, and only the
#: poses nearer than it up to ``EXACT_BELOW`` (the plan keeps ``ROOM``: the objects it works near
#: come closer than this somewhere, the same figure at a fraction of the cost)
SCREEN = 0.01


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
    c_new = pose_clearance(model, np.vstack([rows.q[todo], q_dep]))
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
    hint = pose_clearance(model, q)
    per_object = clearance_by_obstacle(model, q, exact_below=EXACT_BELOW, screen=SCREEN, hint=hint)
    for res, name in zip(per_object, model.env.names, strict=True):
        j = int(np.argmin(res.clearance)) if res.clearance.size else -1
        c = float(res.clearance[j]) if j >= 0 else float("inf")
        objects.append(
            {
                "object": name,
                "min_clearance_mm": round(c * 1000.0, 1) if np.isfinite(c) else None,
                "resolved": bool(np.isfinite(c) and c < EXACT_BELOW),
                "point": j + 1 if j >= 0 else None,
                "line": int(plan.toolpath.line[j]) if j >= 0 else None,
                "robot_part": name_at(model.part_names, int(res.part[j])) if j >= 0 else None,
            }
        )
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
