"""Why no feasible plan exists: the CL points, their source lines and the reasons, for
``UnreachableError`` (docs/method.md §5: infeasibility is data inside, an error at the boundary)."""

from __future__ import annotations

from collections import Counter
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from postproc.errors import InfeasiblePoint, UnreachableError
from postproc.optimise import assemble, dp, kernel
from postproc.optimise.plan import Plan, Reason

if TYPE_CHECKING:
    from postproc.optimise.search import _Optimiser


def raise_unreachable(opt: _Optimiser, segs: list[tuple[int, int]], _: object) -> None:
    """No feasible plan: name the CL points that have no usable γ on the branch that gets
    furthest (or on any branch when branch changes are allowed)."""
    feas = opt.store.reason == Reason.FEASIBLE  # (8, N, M)
    allowed_any = opt.cell.constraints.allow_branch_change
    if allowed_any:
        branches = list(range(8))
    else:
        counts = feas.any(axis=2).sum(axis=1)
        branches = [int(np.argmax(counts))]
    points: list[InfeasiblePoint] = []
    bad_idx: list[int] = []
    n = len(opt.tp)
    point_ok: NDArray[np.bool_] = np.asarray(feas[branches].any(axis=(0, 2)), dtype=bool)  # (N,)
    reach_ok = np.ones(n, dtype=bool)
    for lo, hi in segs:
        rr = np.zeros(hi - lo, dtype=bool)
        for b in branches:
            st = opt.store
            rr |= dp.reachable(st.kappa(b, lo, hi), st.masks(b, lo, hi), opt.D).any(axis=1)
        reach_ok[lo:hi] = rr
    bad = np.flatnonzero(~point_ok | ~reach_ok)
    for j in bad.tolist():
        bad_idx.append(j)
        if len(points) < 20:
            points.append(
                InfeasiblePoint(j, int(opt.tp.line[j]), reason_text(opt, j, branches, bool(point_ok[j])))
            )
    raise UnreachableError(points, len(bad_idx), file=opt.tp.source, plan=failure_plan(opt, segs, branches))


def failure_plan(opt: _Optimiser, segs: list[tuple[int, int]], branches: list[int]) -> Plan:
    """The infeasible plan for the γ map: NaN γ, q, κ; per point the map of the branch (among
    ``branches``) with the most feasible γ there, its reason codes, and "joint step" where a pose is
    feasible but no path through the neighbours reaches it."""
    n, m = len(opt.tp), opt.M
    st = opt.store
    feas_count = (st.reason[branches] == Reason.FEASIBLE).sum(axis=2)  # (B, N)
    branch = np.asarray(branches, dtype=np.int64)[np.argmax(feas_count, axis=0)]  # (N,)
    reach = np.ones((n, m), dtype=bool)
    for lo, hi in segs:
        for b in np.unique(branch[lo:hi]).tolist():
            mine = branch[lo:hi] == b
            r = dp.reachable(st.kappa(b, lo, hi), st.masks(b, lo, hi), opt.D)  # (L, M)
            reach[lo:hi][mine] = r[mine]
    map_kappa, map_reason = assemble.gamma_map(opt, branch, reach)
    nan = np.full(n, np.nan)
    return Plan(
        toolpath=opt.tp,
        cell=opt.cell,
        gamma=nan,
        q=np.full((n, 6), np.nan),
        kappa=nan.copy(),
        deflection=nan.copy(),
        branch=branch.astype(np.int8),
        segment=opt.seg,
        mcs_R_tcp=np.full((n, 3, 3), np.nan),
        x_ref=opt.x_ref,
        base_T_mcs=opt.bTm,
        gamma_grid=opt.grid,
        map_kappa=map_kappa,
        map_reason=map_reason,
        index=opt.index,
        objective=opt.objective,
        warnings=tuple(opt.warnings),
        stage_seconds=dict(opt.seconds),
    )


def reason_text(opt: _Optimiser, j: int, branches: list[int], pose_ok: bool) -> str:
    c = opt.cell.constraints
    if pose_ok:
        f = opt.tp.feed[j]
        speed = f"{f * 60000:.0f} mm/min" if np.isfinite(f) else "rapid speed"
        return (
            f"joint step: no γ within Δγ_max {np.rad2deg(c.dgamma_max):.1f}° of the previous point's "
            f"that keeps every joint within {c.joint_speed_fraction:.0%} of its speed at {speed}"
        )
    codes = opt.store.reason[branches, j].ravel()
    cnt = Counter(codes.tolist())
    parts = []
    unit = "γ" if len(branches) == 1 else "(γ, branch)"
    for code, num in cnt.most_common():
        text = code_text(opt, code, j, branches)
        parts.append(text if num == codes.size else f"{text} at {num} of {codes.size} {unit}")
    if len(cnt) == 1:
        return f"{parts[0]} for every γ" + ("" if len(branches) == 1 else " and branch")
    return "no feasible γ: " + ", ".join(parts)


def code_text(opt: _Optimiser, code: int, j: int, branches: list[int]) -> str:
    c = opt.cell.constraints
    names = opt.cell.robot.joint_names
    if code == Reason.JOINT_LIMIT:
        res = opt._kernel(j, j + 1)
        at_limit = res.reason[branches][:, 0, :] == Reason.JOINT_LIMIT
        qs = res.q[branches][:, :, 0, :].transpose(0, 2, 1)[at_limit]
        jj = kernel.first_failing_joint(opt.kp, qs)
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
    if code == Reason.COLLISION:
        from postproc.optimise.collide import describe

        return describe(opt, j, branches)
    return Reason(code).label
