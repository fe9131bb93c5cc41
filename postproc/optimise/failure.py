"""Why no feasible plan exists: the CL points, their source lines and the reasons, for
``UnreachableError`` (docs/method.md §5: infeasibility is data inside, an error at the boundary)."""

from __future__ import annotations

from collections import Counter
from typing import NoReturn

import numpy as np
from numpy.typing import NDArray

from postproc.collision import cache
from postproc.collision.block import describe_pairs
from postproc.errors import InfeasiblePoint, UnreachableError
from postproc.optimise import dp, kernel
from postproc.optimise.maps import gamma_map
from postproc.optimise.plan import Plan, Reason
from postproc.optimise.problem import Problem
from postproc.optimise.store import CandidateStore

HINT_POINTS = 32  # infeasible points sampled for the joint that binds


def raise_unreachable(
    problem: Problem,
    store: CandidateStore,
    segs: list[tuple[int, int]],
    warnings: tuple[str, ...],
    seconds: dict[str, float],
) -> NoReturn:
    """No feasible plan on the programme's segments ``segs``: name the CL points that have no
    usable γ on the branch that gets furthest (or on any branch when branch changes are allowed).
    ``warnings`` and ``seconds`` go into the failure plan (its γ map is the user's diagnosis)."""
    n = problem.n
    point_feas = np.zeros((8, n), dtype=bool)  # (8, N) a feasible γ at the point, per branch
    for lo in range(0, n, problem.block):
        hi = min(n, lo + problem.block)
        point_feas[:, lo:hi] = (store.reasons(lo, hi) == Reason.FEASIBLE).any(axis=2)
    allowed_any = problem.cell.constraints.allow_branch_change
    if allowed_any:
        branches = list(range(8))
    else:
        counts = point_feas.sum(axis=1)
        branches = [int(np.argmax(counts))]
    points: list[InfeasiblePoint] = []
    bad_idx: list[int] = []
    point_ok: NDArray[np.bool_] = np.asarray(point_feas[branches].any(axis=0), dtype=bool)  # (N,)
    reach_ok = np.ones(n, dtype=bool)
    for lo, hi in segs:
        rr = np.zeros(hi - lo, dtype=bool)
        for b in branches:
            rr |= dp.reachable(store.kappa(b, lo, hi), store.masks(b, lo, hi), problem.D).any(axis=1)
        reach_ok[lo:hi] = rr
    bad = np.flatnonzero(~point_ok | ~reach_ok)
    for j in bad.tolist():
        bad_idx.append(j)
        if len(points) < 20:
            points.append(
                InfeasiblePoint(
                    j,
                    int(problem.toolpath.line[j]),
                    reason_text(problem, store, j, branches, bool(point_ok[j])),
                )
            )
    plan = failure_plan(problem, store, segs, branches, warnings, seconds)
    raise UnreachableError(
        points,
        len(bad_idx),
        file=problem.toolpath.source,
        plan=plan,
        hint=placement_hint(problem, store, bad_idx, branches),
    )


def placement_hint(problem: Problem, store: CandidateStore, bad: list[int], branches: list[int]) -> str:
    """Where the path lies in the robot base (``robot.reach.path_location``: bounding box, distance
    from the A1 axis, how far its farthest point is beyond reach), the joint that binds most often at
    the infeasible points (a sample of at most ``HINT_POINTS`` of them), and the command that finds a
    placement that reaches the path."""
    from postproc.robot.reach import path_location

    n = problem.n
    cell = problem.cell
    where = path_location(cell.robot, cell.flange_T_tcp, problem.p, np.arange(1, n + 1))
    sample = bad[:: max(1, len(bad) // HINT_POINTS)][:HINT_POINTS]
    names = cell.robot.joint_names
    joints: Counter[str] = Counter()
    total = 0
    for j in sample:
        if (store.reasons(j, j + 1)[branches, 0] != Reason.JOINT_LIMIT).all():
            continue
        res = problem.evaluate_block(j, j + 1)
        sel = res.reason[branches][:, 0, :] == Reason.JOINT_LIMIT  # (B, M)
        qs = res.q[branches][:, :, 0, :].transpose(0, 2, 1)[sel]  # (n, 6)
        jj = kernel.first_failing_joint(problem.kp, qs)
        joints.update(names[int(k)] for k in jj[jj >= 0])
        total += int(sel.size)
    binds = ""
    if joints:
        name, count = joints.most_common(1)[0]
        binds = (
            f"; the joint that binds: {name}, beyond its limit at {count / max(total, 1):.0%} of the "
            f"candidates of {len(sample)} infeasible points"
        )
    cell_arg = f" --cell {cell.source}" if cell.source else ""
    command = f"postproc place {problem.toolpath.source}{cell_arg}"
    return f"{where}{binds}; to find a placement of the part that reaches it: {command}"


def failure_plan(
    problem: Problem,
    store: CandidateStore,
    segs: list[tuple[int, int]],
    branches: list[int],
    warnings: tuple[str, ...],
    seconds: dict[str, float],
) -> Plan:
    """The infeasible plan for the γ map: NaN γ, q, κ; per point the map of the branch (among
    ``branches``) with the most feasible γ there, its reason codes, and "joint step" where a pose is
    feasible but no path through the neighbours reaches it."""
    n, m = problem.n, problem.M
    st = store
    feas_count = np.zeros((len(branches), n), dtype=np.int64)  # (B, N)
    for lo in range(0, n, problem.block):
        hi = min(n, lo + problem.block)
        feas_count[:, lo:hi] = (store.reasons(lo, hi)[branches] == Reason.FEASIBLE).sum(axis=2)
    branch = np.asarray(branches, dtype=np.int64)[np.argmax(feas_count, axis=0)]  # (N,)
    reach = np.ones((n, m), dtype=bool)
    for lo, hi in segs:
        for b in np.unique(branch[lo:hi]).tolist():
            mine = branch[lo:hi] == b
            r = dp.reachable(st.kappa(b, lo, hi), st.masks(b, lo, hi), problem.D)  # (L, M)
            reach[lo:hi][mine] = r[mine]
    gmap = gamma_map(store, branch, lambda a, z: reach[a:z])
    nan = np.full(n, np.nan)
    return Plan(
        toolpath=problem.toolpath,
        cell=problem.cell,
        gamma=nan,
        q=np.full((n, 6), np.nan),
        kappa=nan.copy(),
        deflection=nan.copy(),
        branch=branch.astype(np.int8),
        segment=problem.seg,
        mcs_R_tcp=np.full((n, 3, 3), np.nan),
        x_ref=problem.x_ref,
        base_T_mcs=problem.base_T_mcs,
        gamma_grid=problem.grid,
        gamma_map=gmap,
        index=problem.index,
        objective=problem.objective,
        warnings=tuple(warnings),
        stage_seconds=dict(seconds),
    )


def reason_text(problem: Problem, store: CandidateStore, j: int, branches: list[int], pose_ok: bool) -> str:
    """Why CL point j has no usable γ on ``branches``, in one phrase."""
    c = problem.cell.constraints
    if pose_ok:
        f = problem.toolpath.feed[j]
        speed = f"{f * 60000:.0f} mm/min" if np.isfinite(f) else "rapid speed"
        return (
            f"joint step: no γ within Δγ_max {np.rad2deg(c.dgamma_max):.1f}° of the previous point's "
            f"that keeps every joint within {c.joint_speed_fraction:.0%} of its speed at {speed}"
        )
    codes = store.reasons(j, j + 1)[branches, 0].ravel()
    cnt = Counter(codes.tolist())
    parts = []
    unit = "γ" if len(branches) == 1 else "(γ, branch)"
    for code, num in cnt.most_common():
        text = code_text(problem, code, j, branches, store)
        parts.append(text if num == codes.size else f"{text} at {num} of {codes.size} {unit}")
    if len(cnt) == 1:
        return f"{parts[0]} for every γ" + ("" if len(branches) == 1 else " and branch")
    return "no feasible γ: " + ", ".join(parts)


def code_text(
    problem: Problem, code: int, j: int, branches: list[int], store: CandidateStore | None = None
) -> str:
    """The text of reason ``code`` at CL point j (for a joint limit: which joint, mostly)."""
    c = problem.cell.constraints
    names = problem.cell.robot.joint_names
    if code == Reason.JOINT_LIMIT:
        res = problem.evaluate_block(j, j + 1)
        at_limit = res.reason[branches][:, 0, :] == Reason.JOINT_LIMIT
        qs = res.q[branches][:, :, 0, :].transpose(0, 2, 1)[at_limit]
        jj = kernel.first_failing_joint(problem.kp, qs)
        jj = jj[jj >= 0]
        joint = names[int(np.bincount(jj).argmax())] if jj.size else "?"
        return f"joint {joint} beyond its limit (margin {np.rad2deg(c.limit_margin):.1f}°)"
    if code == Reason.WRIST:
        return f"joint A5 within {np.rad2deg(c.theta5_min):.1f}° of singularity"
    if code == Reason.SHOULDER:
        return f"wrist centre within {c.shoulder_min * 1000:.0f} mm of the A1 axis (shoulder singularity)"
    if code == Reason.ELBOW:
        return f"arm stretched within {np.rad2deg(c.elbow_min):.1f}° (elbow singularity)"
    if code == Reason.UNREACHABLE:
        return "out of reach"
    if code == Reason.COLLISION and store is not None:
        model = cache.model_for(problem.cell, problem.toolpath)
        if model is not None:
            mask = np.zeros((8, 1, problem.M), dtype=bool)
            mask[branches, 0] = store.reasons(j, j + 1)[branches, 0] == Reason.COLLISION
            return describe_pairs(model, problem.ik(j, j + 1)[0], mask)
    return Reason(code).label
