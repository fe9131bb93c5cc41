"""The plan from the final paths (docs/method.md §5.5, §6): ``rows`` (exact joint values of the
chosen γ path, the departures at the reconfiguration points) -> ``build_transitions`` (the moves
between the CL motions, ``transitions``) -> ``assemble`` (the ``Plan``: κ and deflection exactly at
the chosen poses, ``exact``, and the γ map, ``maps``) -> ``check_steps`` (the exact plan keeps the
joint-step limits). Functions of the ``Problem``, the ``CandidateStore`` and the earlier stages'
results; none keeps state."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.optimise import failure, frames, transitions, turns
from postproc.optimise.choose import Choice, FinalPaths
from postproc.optimise.exact import exact_kappa
from postproc.optimise.maps import empty_map, gamma_map
from postproc.optimise.plan import Plan, Transition
from postproc.optimise.problem import Problem, Timings
from postproc.optimise.store import CandidateStore
from postproc.robot import kinematics

F64 = NDArray[np.float64]
#: a reconfiguration that keeps the branch and turns γ by at most this many Δγ_max is not made:
#: the programme runs again with γ continuous through the point (ours: a retract and a joint move
#: for a few degrees cost more time than the stiffness they buy)
SMALL_TURN = 3.0


@dataclass(frozen=True)
class Rows:
    """The plan per CL point, and the departure states of the reconfiguration points.

    ``gamma (N,)`` rad, ``q (N, 6)`` rad, ``branch (N,)``, ``segment (N,)`` (programme segment of
    each row), ``departures {j: (γ, q (6,))}`` at every reconfiguration point j (the state the next
    segment starts from at point j), ``hard (list)`` the hard-break points (a segment starts there).
    """

    gamma: F64
    q: F64
    branch: NDArray[np.int64]
    segment: NDArray[np.int32]
    departures: dict[int, tuple[float, F64]]
    hard: list[int]


def rows(
    problem: Problem,
    store: CandidateStore,
    choice: Choice,
    final: FinalPaths,
    warnings: tuple[str, ...] = (),
    seconds: dict[str, float] | None = None,
) -> Rows:
    """Exact joint values of the chosen path: each programme segment unwrapped on its own, its
    first point (at a reconfiguration point: the departure) included."""
    segs = list(choice.segs)
    br = choice.branch
    path, first = final.path, final.first
    if (path < 0).any():  # cannot happen after choose; keep the boundary honest
        failure.raise_unreachable(problem, store, segs, warnings, dict(seconds or {}))
    n = problem.n
    grid = problem.grid
    pts, gam, bra, ext_segs = [], [], [], []
    segment = np.zeros(n, dtype=np.int32)
    branch = np.zeros(n, dtype=np.int64)
    overlap: list[bool] = []
    prev_hi, pos = 0, 0
    for si, (lo, hi) in enumerate(segs):
        ov = si > 0 and lo < prev_hi
        prev_hi = hi
        g = grid[path[lo:hi]].copy()
        g[0] = grid[first[si]]
        pts.append(np.arange(lo, hi))
        gam.append(g)
        bra.append(np.full(hi - lo, int(br[si]), dtype=np.int64))
        ext_segs.append((pos, pos + hi - lo))
        pos += hi - lo
        segment[lo + int(ov) : hi] = si
        branch[lo + int(ov) : hi] = int(br[si])
        overlap.append(ov)
    ext_pts = np.concatenate(pts)
    ext_g = np.concatenate(gam)
    q_ext = turns.joints(problem, ext_g, np.concatenate(bra), ext_segs, points=ext_pts)
    q = np.empty((n, 6))
    gamma = grid[path]
    departures: dict[int, tuple[float, F64]] = {}
    hard: list[int] = []
    for si, (lo, hi) in enumerate(segs):
        a, b = ext_segs[si]
        o = int(overlap[si])
        q[lo + o : hi] = q_ext[a + o : b]
        if o:
            departures[lo] = (float(ext_g[a]), q_ext[a].copy())
        elif lo > 0:
            hard.append(lo)
    return Rows(gamma=gamma, q=q, branch=branch, segment=segment, departures=departures, hard=hard)


def build_transitions(
    problem: Problem, r: Rows, levels: dict[int, int], drop_small: bool = True
) -> tuple[tuple[Transition, ...], NDArray[np.bool_], list[int], list[int]]:
    """The moves between the CL motions for rows ``r``: ``(transitions, joint_move (N,), failed,
    small)``, ``failed`` the reconfiguration points without a clear point, ``small`` those whose
    change (same branch, |Δγ| ≤ ``SMALL_TURN`` · Δγ_max, no axis beyond four times that) is not
    worth one, when ``drop_small`` (else they get their moves) (``levels[j]``: how many
    ``transitions.LEVEL_STEP`` higher than the shortest clear retract point j reorients, or the
    hard break before motion j passes)."""
    cell = problem.cell
    P = problem.poses
    n = problem.n
    out: list[Transition] = []
    joint_move = np.zeros(n, dtype=bool)
    t0, joint_move[0] = transitions.start(cell, P, float(r.gamma[0]), r.q[0])
    if t0 is not None:
        out.append(t0)
    changes = frames.tool_changes(problem.toolpath)
    events = {j: (float(r.gamma[j]), r.q[j]) for j in r.hard}
    failed: list[int] = []
    small: list[int] = []
    for j in sorted(set(r.departures) | set(events)):
        if j in events:
            t = None
            level = levels.get(j, 0)
            while t is None:  # the highest level that is still within the retract limit
                t, joint_move[j] = transitions.hard_break(
                    cell, P, j, (float(r.gamma[j - 1]), r.q[j - 1]), events[j], bool(changes[j]), level
                )
                level -= 1
            out.append(t)
            continue
        g_d, q_d = r.departures[j]
        if np.abs(q_d - r.q[j]).max() < 1e-9:
            continue  # the next segment starts in the arrival state: nothing to move
        dg = abs((g_d - float(r.gamma[j]) + np.pi) % (2 * np.pi) - np.pi)
        same = _branch_of(problem, q_d) == _branch_of(problem, r.q[j])
        near = float(np.abs(q_d - r.q[j]).max()) <= SMALL_TURN * cell.constraints.dgamma_max * 4
        if drop_small and same and near and dg <= SMALL_TURN * cell.constraints.dgamma_max + 1e-9:
            small.append(j)  # not worth a retract and a joint move: keep γ continuous instead
            continue
        t = transitions.reconfigure(cell, P, j, (float(r.gamma[j]), r.q[j]), (g_d, q_d), levels.get(j, 0))
        if t is None:
            failed.append(j)
        else:
            out.append(t)
    t_end = transitions.end(cell, P, float(r.gamma[-1]), r.q[-1], n)
    if t_end is not None:
        out.append(t_end)
    out.sort(key=lambda t: t.before)
    return tuple(out), joint_move, failed, small


def _branch_of(problem: Problem, q: F64) -> int:
    return int(kinematics.branch_index(problem.cell.robot, q[None])[0])


def assemble(
    problem: Problem,
    store: CandidateStore,
    r: Rows,
    reach: NDArray[np.bool_] | None,
    moves: tuple[tuple[Transition, ...], NDArray[np.bool_]],
    warnings: tuple[str, ...],
    timings: Timings,
) -> Plan:
    """The Plan of rows ``r`` with the moves between them and the γ map of the reachable γ
    ``reach (N, M)`` (no baselines and no motion summary yet: ``safe.finish``); ``reach`` None:
    an empty map ``(0, M)`` (the safe-motion rounds: the map of the last round is made once, in
    ``safe.finish``, a windowed store evaluates the candidates again for it)."""
    t0 = time.perf_counter()
    q, gamma = r.q, r.gamma
    T, _ = problem.poses_at(gamma)
    kap, defl = exact_kappa(problem, q, T)
    gmap = empty_map(problem.M) if reach is None else gamma_map(store, r.branch, lambda a, z: reach[a:z])
    mcs_R = frames.turned_frames(problem.mcs_R0, gamma)
    timings.tick("final", t0)
    return Plan(
        toolpath=problem.toolpath,
        cell=problem.cell,
        gamma=gamma,
        q=q,
        kappa=kap,
        deflection=defl,
        branch=r.branch.astype(np.int8),
        segment=r.segment,
        mcs_R_tcp=mcs_R,
        x_ref=problem.x_ref,
        base_T_mcs=problem.base_T_mcs,
        gamma_grid=problem.grid,
        gamma_map=gmap,
        index=problem.index,
        objective=problem.objective,
        warnings=tuple(warnings),
        stage_seconds=dict(timings.seconds),
        joint_move=moves[1],
        transitions=moves[0],
        keepout=problem.keepout,
    )


def check_steps(problem: Problem, q: F64, free: list[int]) -> list[str]:
    """The exact float64 plan must keep the joint-step limits the float32 search used (not into
    the points after the reconfiguration points ``free``, whose steps start from the departure);
    returns the warning when it does not (a rounding of the γ search), else nothing."""
    if len(q) < 2:
        return []
    lim = problem.lim
    d = np.abs(np.diff(q, axis=0))
    over = d > lim[1:] * (1 + 1e-6) + 1e-9
    if free:
        over[np.asarray(free, dtype=np.int64)] = False
    if over.any():
        j = int(np.flatnonzero(over.any(axis=1))[0]) + 1
        return [
            f"point {j + 1} (line {int(problem.toolpath.line[j])}): a joint step exceeds the speed limit by "
            f"{np.rad2deg((d - lim[1:])[over].max()):.4f}° (rounding of the γ search)"
        ]
    return []


def empty_plan(problem: Problem, timings: Timings) -> Plan:
    """The plan of a tool path without motions (a warning says so)."""
    M = problem.M
    return Plan(
        toolpath=problem.toolpath,
        cell=problem.cell,
        gamma=np.zeros(0),
        q=np.zeros((0, 6)),
        kappa=np.zeros(0),
        deflection=np.zeros(0),
        branch=np.zeros(0, dtype=np.int8),
        segment=np.zeros(0, dtype=np.int32),
        mcs_R_tcp=np.zeros((0, 3, 3)),
        x_ref=np.zeros((0, 3)),
        base_T_mcs=problem.base_T_mcs,
        gamma_grid=problem.grid,
        gamma_map=empty_map(M),
        index=problem.index,
        objective=problem.objective,
        warnings=problem.warnings + ("the tool path has no motions",),
        stage_seconds=dict(timings.seconds),
    )
