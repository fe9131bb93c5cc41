"""The coarse evaluation of a placement, and the placement search's only door into the optimiser's
internals: every call into ``postproc.optimise`` other than the public ``optimise()`` is in this
module, so that it is easy to re-point when the optimiser's flow changes.

What it uses (one implementation of each piece of maths, never a copy):

* ``optimise.problem.build_problem``, the optimiser's first stage, run once with the part frame
  as the base (``base_T_wobj = I``): tool tips, tool frames at γ = 0 (the parallel-transported γ
  reference), the index vectors, the segments and the joint-step limits of every point. A placement
  is a rigid motion of all of them: ``p → R p + t``, frames and vectors ``→ R ·``; the step limits
  (path length, tool-axis turn, feed) do not change.
* ``kernel.linear_pose_coeffs`` + ``kernel.evaluate_block``: IK over the γ grid, all 8 branches,
  the reason codes with the cell's margins, κ.  Several placements go into one kernel call (their
  points are just more poses), which keeps the kernel's arrays as long as it is tuned for.
* ``dp.band``, ``dp.step_masks``: the joint-step and Δγ rules between consecutive subsample
  points, with the steps summed over the path points between them (``subsample.summed_steps``) and
  the Δγ band widened by the same factor: a relaxation, so a plan of the whole path passes them.
* ``dp.solve_many`` (bottleneck for ``maxmin``, Viterbi for ``sum``), ``choose.PENALTY``: the exact
  programme per segment and branch; the branch policy is the optimiser's (one branch for the path
  unless ``allow_branch_change``, then the best per segment).
* ``kernel.first_failing_joint``, ``plan.Reason`` and ``REASONS``: which joint binds, the reasons' names.
* ``transitions.retract_lengths``: how far up the tool axis the program retracts to clear the
  keep-out volume (for the moves from and to home, ``place.ends``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.cl.toolpath import ToolPath
from postproc.motion.keepout import KeepOut
from postproc.optimise import dp, kernel
from postproc.optimise import problem as optimiser_problem
from postproc.optimise.choose import PENALTY
from postproc.optimise.plan import REASONS, Reason
from postproc.optimise.problem import gamma_grid
from postproc.optimise.transitions import retract_lengths as _retract_lengths
from postproc.place.subsample import Subsample, summed_steps
from postproc.robot.model import Cell

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]
#: κ scale (N/µm) of the optimiser's |Δγ| tie-break penalty: fixed, so that a placement's score
#: does not depend on which others it is evaluated with.
KAPPA_SCALE = 0.2
#: Widest Δγ band of the coarse programme: ``dp`` packs 2D + 1 transitions into 64 bits.
BAND_MAX = 31


def retract_lengths(
    toolpath: ToolPath, keepout: KeepOut, clearance: float, longest: float, points: NDArray[np.int64]
) -> F64:
    """``(N,)`` m: the optimiser's retract lengths at ``points`` (NaN elsewhere): how far up the
    tool axis the tip is ``clearance`` outside ``keepout`` (0: clear already; NaN: not within
    ``longest``)."""
    return np.asarray(_retract_lengths(toolpath, keepout, clearance, longest, points), dtype=float)


def threads() -> int:
    """The optimiser's worker-thread setting (``POSTPROC_THREADS``)."""
    from postproc.optimise import search

    return int(search.THREADS)


@dataclass(frozen=True)
class PathFrames:
    """The whole path in the part frame (``wobj``), from the optimiser's frames stage:
    ``p (N, 3)`` m tool tips, ``R0 (N, 3, 3)`` tool frames at γ = 0, ``u (N, 3, 3)`` the index
    vector's coefficients in (1, cos γ, sin γ) or None, ``segment (N,)``, ``lim (N, 6)`` rad the
    allowed joint step into each point (inf at segment starts), ``warnings`` of the optimiser."""

    p: F64
    R0: F64
    u: F64 | None
    segment: NDArray[np.int32]
    lim: F64
    warnings: tuple[str, ...]

    @property
    def z(self) -> F64:
        """``(N, 3)`` tool-frame z axes (into the part) in the part frame."""
        return np.asarray(self.R0[:, :, 2])


def path_frames(
    toolpath: ToolPath, cell: Cell, index: str | None, objective: str | None, gamma_step: float
) -> PathFrames:
    """The optimiser's problem stage on ``toolpath`` with the part frame as the robot base (the
    same memory budget as a full run: a path the optimiser would refuse is refused here)."""
    from postproc.optimise import search

    problem = optimiser_problem.build_problem(
        toolpath,
        dataclasses.replace(cell, base_T_wobj=np.eye(4)),
        index=index,
        objective=objective,
        gamma_step=gamma_step,
        threads=search.THREADS,
        memory_bytes=search.memory_limit(),
    )
    return PathFrames(
        p=problem.p, R0=problem.R0, u=problem.u, segment=problem.seg, lim=problem.lim,
        warnings=problem.warnings,
    )


@dataclass(frozen=True)
class CoarseProblem:
    """A placement-independent problem on the subsample: kernel parameters ``kp``, the γ grid
    ``grid (M,)`` rad and its ``cos_sin (3, M)``, the subsample's ``p, R0, u`` in the part frame
    (as ``PathFrames``), ``segment (S,)``, ``lim (S, 6)`` summed step limits, ``weight (S,)``,
    ``D`` the widened Δγ band, the ``objective``, the branch policy and ``tcp_T_flange``."""

    kp: kernel.KernelParams
    grid: F64
    cos_sin: F64
    p: F64
    R0: F64
    u: F64 | None
    segment: NDArray[np.int32]
    lim: F64
    weight: F64
    D: int
    objective: str
    allow_branch_change: bool
    tcp_T_flange: F64
    joint_names: tuple[str, ...]

    @property
    def size(self) -> int:
        return int(self.p.shape[0])


def build_problem(
    frames: PathFrames,
    sub: Subsample,
    cell: Cell,
    index: str | None,
    objective: str | None,
    gamma_step: float,
) -> CoarseProblem:
    """The coarse problem of ``sub`` on a γ grid of ``gamma_step`` rad."""
    idx = index or cell.stiffness_index.index
    obj = objective or cell.objective
    kp = kernel.KernelParams.from_cell(cell, idx)
    grid = gamma_grid(gamma_step)
    M = grid.size
    widest = int(sub.gap.max()) if len(sub) else 1
    D = min(BAND_MAX, M // 2, dp.band(max(1, widest) * cell.constraints.dgamma_max, 2 * np.pi / M))
    i = sub.index
    return CoarseProblem(
        kp=kp,
        grid=grid,
        cos_sin=np.stack([np.ones(M), np.cos(grid), np.sin(grid)]),
        p=frames.p[i],
        R0=frames.R0[i],
        u=None if frames.u is None else frames.u[i],
        segment=frames.segment[i],
        lim=summed_steps(frames.lim, sub),
        weight=sub.weight,
        D=D,
        objective=obj,
        allow_branch_change=bool(cell.constraints.allow_branch_change),
        tcp_T_flange=np.asarray(np.linalg.inv(cell.flange_T_tcp), dtype=float),
        joint_names=tuple(cell.robot.joint_names),
    )


@dataclass(frozen=True)
class Candidates:
    """Every candidate of the subsample at one placement: ``q (8, 6, S, M)`` controller values,
    ``reason (8, S, M)`` codes (``REASONS``), ``kappa (8, S, M)`` float32 N/µm (NaN unless
    feasible), ``p (S, 3)`` the tool tips in the robot base."""

    q: F64
    reason: NDArray[np.uint8]
    kappa: F32
    p: F64


def placed(problem: CoarseProblem, base_T_wobj: F64) -> tuple[F64, F64, F64 | None]:
    """The subsample's tool tips ``(S, 3)``, frames ``(S, 3, 3)`` and index vectors in the robot
    base for the placement ``base_T_wobj (4, 4)``."""
    R, t = base_T_wobj[:3, :3], base_T_wobj[:3, 3]
    p = problem.p @ R.T + t
    R0 = np.einsum("ij,njk->nik", R, problem.R0)
    u = None if problem.u is None else np.einsum("ij,njc->nic", R, problem.u)
    return p, R0, u


def candidates(problem: CoarseProblem, poses: Sequence[F64]) -> list[Candidates]:
    """The kernel on the subsample at each placement of ``poses`` (base_T_wobj), in one call."""
    if not poses:
        return []
    parts = [placed(problem, T) for T in poses]
    p = np.concatenate([x[0] for x in parts])
    R0 = np.concatenate([x[1] for x in parts])
    u = None if problem.u is None else np.concatenate([x[2] for x in parts if x[2] is not None])
    coeffs = kernel.linear_pose_coeffs(R0, p, problem.tcp_T_flange)
    res = kernel.evaluate_block(problem.kp, coeffs, problem.cos_sin, p, R0[:, :, 2], u)
    kap = res.kappa
    S = problem.size
    return [
        Candidates(
            q=res.q[:, :, k * S : (k + 1) * S],
            reason=res.reason[:, k * S : (k + 1) * S],
            kappa=kap[:, k * S : (k + 1) * S],
            p=parts[k][0],
        )
        for k in range(len(poses))
    ]


Masks = dict[int, NDArray[np.unsignedinteger]]


def step_masks(problem: CoarseProblem, cands: Sequence[Candidates]) -> list[Masks]:
    """Transition masks ``(S, M)`` per branch with a feasible candidate, for each placement
    (``dp.step_masks`` between consecutive subsample points with the summed limits and the
    widened band; the placements' rows go through one call per branch)."""
    S = problem.size
    out: list[Masks] = [{} for _ in cands]
    lim = np.tile(problem.lim, (len(cands), 1))
    for b in range(8):
        live = [k for k, c in enumerate(cands) if np.isfinite(c.kappa[b]).any()]
        if not live:
            continue
        qb = np.concatenate([cands[k].q[b] for k in live], axis=1).astype(np.float32)  # (6, kS, M)
        prev = np.concatenate([qb[:, :1], qb[:, :-1]], axis=1)  # rows at segment starts: lim = inf
        m = dp.step_masks(prev, qb, lim[: len(live) * S], problem.kp.wide, problem.D)
        for r, k in enumerate(live):
            out[k][b] = m[r * S : (r + 1) * S]
    return out


@dataclass(frozen=True)
class Choice:
    """The coarse plan at one placement. ``feasible``: every segment has a feasible γ sequence on
    the branch policy's branches. Per subsample point: ``branch (S,)``, ``gamma (S,)`` grid indices
    (−1 where none), ``kappa (S,)`` N/µm (NaN where none), ``pose_ok (S,)`` some feasible
    candidate exists there on the branches considered, ``reach_ok (S,)`` one is reachable through
    the joint-step rules. ``kappa_min``, ``kappa_mean`` (weighted) of the plan, NaN if infeasible."""

    feasible: bool
    branch: NDArray[np.int64]
    gamma: NDArray[np.int64]
    kappa: F64
    pose_ok: NDArray[np.bool_]
    reach_ok: NDArray[np.bool_]
    kappa_min: float
    kappa_mean: float


def _segments(segment: NDArray[np.int32]) -> list[tuple[int, int]]:
    n = segment.size
    starts = np.flatnonzero(np.r_[True, segment[1:] != segment[:-1]]) if n else np.zeros(0, np.int64)
    ends = np.r_[starts[1:], n]
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def choose(
    problem: CoarseProblem,
    cands: Sequence[Candidates],
    masks: Sequence[Masks],
    banned: Sequence[NDArray[np.bool_] | None] | None = None,
) -> list[Choice]:
    """The exact coarse programme per segment and branch and the branch policy, for each placement
    (their segments go through ``dp.solve_many`` together); ``banned[k] (8, S, M)`` candidates
    count as infeasible (the collision rounds)."""
    segs = _segments(problem.segment)
    w = problem.weight.astype(np.float32)[:, None]
    kaps: list[F32] = []
    for k, c in enumerate(cands):
        ban = None if banned is None else banned[k]
        kaps.append(c.kappa if ban is None else np.where(ban, np.float32(np.nan), c.kappa))
    penalty = PENALTY * KAPPA_SCALE
    jobs = [(k, b, si) for k in range(len(cands)) for b in masks[k] for si in range(len(segs))]

    def data(k: int, b: int, si: int, weighted: bool) -> tuple[F32, NDArray[np.unsignedinteger]]:
        lo, hi = segs[si]
        kk = kaps[k][b, lo:hi]
        return (kk * w[lo:hi] if weighted else kk), masks[k][b][lo:hi]

    results = dp.solve_many(
        [data(k, b, si, problem.objective == "sum") for k, b, si in jobs],
        problem.D,
        penalty,
        problem.objective,
    )
    value = np.full((len(cands), 8, len(segs)), -np.inf)
    paths: dict[tuple[int, int, int], NDArray[np.int64]] = {}
    for (k, b, si), (v, pth, _) in zip(jobs, results, strict=True):
        value[k, b, si] = v
        if pth is not None:
            paths[k, b, si] = pth
    policy = [_policy(problem, value[k], kaps[k], len(segs)) for k in range(len(cands))]
    if problem.objective == "maxmin":  # the optimiser's second stage: the sum above the best worst
        second = []
        for k, (feasible, br, _) in enumerate(policy):
            if not feasible:
                continue
            tau = np.float32(value[k, br, np.arange(len(segs))].min())
            for si, (lo, hi) in enumerate(segs):
                kk, m = data(k, int(br[si]), si, False)
                second.append(
                    ((k, int(br[si]), si), (np.where(kk >= tau, kk, np.float32(np.nan)) * w[lo:hi], m))
                )
        for (key, _), (v, pth, _) in zip(
            second, dp.solve_many([d for _, d in second], problem.D, penalty, "sum"), strict=True
        ):
            assert pth is not None and np.isfinite(v)
            paths[key] = pth
    return [
        _choice(
            problem,
            cands[k],
            kaps[k],
            masks[k],
            segs,
            policy[k],
            {(b, si): p for (kk, b, si), p in paths.items() if kk == k},
        )
        for k in range(len(cands))
    ]


def _policy(
    problem: CoarseProblem, value: F64, kap: F32, n_segs: int
) -> tuple[bool, NDArray[np.int64], list[int]]:
    """The optimiser's branch policy on the programme values ``value (8, segments)``: (feasible,
    branch per segment, the branches to report point feasibility on)."""
    if problem.allow_branch_change:
        br = np.argmax(value, axis=0) if n_segs else np.zeros(0, np.int64)
        return bool(np.isfinite(value[br, np.arange(n_segs)]).all()), br, list(range(8))
    total = value.min(axis=1) if problem.objective == "maxmin" else value.sum(axis=1)
    best = int(np.argmax(total))
    feasible = bool(np.isfinite(total[best]))
    counts = np.isfinite(kap).any(axis=2).sum(axis=1)  # points with a feasible γ, per branch
    return feasible, np.full(n_segs, best, dtype=np.int64), [best] if feasible else [int(np.argmax(counts))]


def _choice(
    problem: CoarseProblem,
    cand: Candidates,
    kap: F32,
    masks: Masks,
    segs: list[tuple[int, int]],
    policy: tuple[bool, NDArray[np.int64], list[int]],
    paths: dict[tuple[int, int], NDArray[np.int64]],
) -> Choice:
    feasible, br, considered = policy
    S = problem.size
    pose_ok: NDArray[np.bool_] = np.asarray(np.isfinite(kap[considered]).any(axis=(0, 2)), dtype=bool)
    branch = np.zeros(S, dtype=np.int64)
    for si, (lo, hi) in enumerate(segs):
        branch[lo:hi] = br[si]
    gamma = np.full(S, -1, dtype=np.int64)
    reach_ok = pose_ok.copy()
    if not feasible:
        for lo, hi in segs:
            rr = np.zeros(hi - lo, dtype=bool)
            for b in considered:
                if b in masks:
                    rr |= dp.reachable(kap[b, lo:hi], masks[b][lo:hi], problem.D).any(axis=1)
            reach_ok[lo:hi] &= rr
        nan = np.full(S, np.nan)
        return Choice(False, branch, gamma, nan, pose_ok, reach_ok, float("nan"), float("nan"))
    for si, (lo, hi) in enumerate(segs):
        gamma[lo:hi] = paths[int(br[si]), si]
    kappa = np.asarray(kap[branch, np.arange(S), gamma], dtype=float)
    return Choice(
        feasible=True,
        branch=branch,
        gamma=gamma,
        kappa=kappa,
        pose_ok=pose_ok,
        reach_ok=reach_ok,
        kappa_min=float(kappa.min()),
        kappa_mean=float(np.sum(kappa * problem.weight) / np.sum(problem.weight)),
    )


def joints_along(cand: Candidates, choice: Choice) -> F64:
    """``(S, 6)`` the joint values of the chosen candidates (NaN where none)."""
    S = choice.gamma.size
    ok = choice.gamma >= 0
    out = np.full((S, 6), np.nan)
    j = np.flatnonzero(ok)
    out[j] = cand.q[choice.branch[j], :, j, choice.gamma[j]]
    return out


def binding_joints(problem: CoarseProblem, cand: Candidates) -> dict[str, int]:
    """How many candidates fail at each joint's limit (with the cell's margin): the joint that
    binds, for messages."""
    sel = cand.reason == Reason.JOINT_LIMIT  # (8, S, M)
    if not sel.any():
        return {}
    q = np.moveaxis(cand.q, 1, -1)[sel]  # (n, 6)
    j = kernel.first_failing_joint(problem.kp, q)
    j = j[j >= 0]
    counts = np.bincount(j, minlength=6)
    return {problem.joint_names[i]: int(counts[i]) for i in np.argsort(-counts) if counts[i] > 0}


def reason_counts(cand: Candidates, choice: Choice) -> dict[str, int]:
    """Per reason name, the subsample points whose candidates on the considered branch all fail
    for it (the most common reason of each point without a feasible pose)."""
    out: dict[str, int] = {}
    bad = np.flatnonzero(~choice.pose_ok)
    for j in bad.tolist():
        codes = cand.reason[choice.branch[j], j]
        name = REASONS[int(np.bincount(codes, minlength=len(REASONS)).argmax())]
        out[name] = out.get(name, 0) + 1
    steps = int(np.count_nonzero(choice.pose_ok & ~choice.reach_ok))
    if steps:
        out["joint step"] = steps
    return out
