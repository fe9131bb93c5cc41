"""``optimise(toolpath, cell) -> Plan``: the γ optimiser of docs/method.md §5 over the whole path.

Stages (``Plan.stage_seconds``): ``frames`` (tool frames, segments), ``ik`` (flange targets and the
8 OPW branches for every point × γ), ``jacobian`` and ``index`` (only for feasible candidates),
``masks`` (joint-step transitions), ``dp`` (the exact programmes), ``baselines``, ``final``
(exact joint values, κ and deflection of the chosen poses through ``postproc.robot.kinematics`` and
the LAPACK indices of ``stiffness``).

Branch policy (ours, in ``choose``): the IK branch is fixed along every segment.  Without
``constraints.allow_branch_change`` one branch serves the **whole path** (no configuration change at
all, also not between operations: the safest for a spindle in a fixture); with it, every segment
takes its own best branch.  Baselines use the plan's branch of each segment.

Exactness: on the γ grid the plan is the exact optimum of the objective (Viterbi; ``maxmin`` as a
bottleneck programme, then the sum above that floor), over the κ values of the kernel (float32,
xiong within 1e-6 relative of LAPACK); the reported κ, joint values and deflections are then
recomputed exactly at the chosen poses.  Tests compare the programme with brute-force
enumeration of every γ sequence.

Threads: ``THREADS`` (the package's one setting, ``postproc.threads``: ``POSTPROC_THREADS``, default
min(2, usable CPUs)) workers evaluate blocks of points, solve segments and baselines; numpy releases
the GIL in its loops.  On a machine already busy ``POSTPROC_THREADS=1`` is faster.  The result does
not depend on the thread count (tested).

Joint-step time (ours where the spec is silent): ``Δt = max(|Δp| / feed, Δφ / ω_ori)`` with Δφ the
tool-axis turn and ``ω_ori = ORIENTATION_SPEED``, so that a pure reorientation in place is not
"infinitely fast"; the limit is ``joint_speed_fraction · qd_max · Δt``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.cl.toolpath import ToolPath
from postproc.errors import CellError, ResourceError
from postproc.motion import keepout
from postproc.optimise import assemble, baselines, collide, dp, failure, frames, kernel, transitions, turns
from postproc.optimise.choose import PENALTY as PENALTY  # re-exported
from postproc.optimise.plan import Baseline, Plan, Reason
from postproc.optimise.safe import safe_plan
from postproc.optimise.store import CandidateStore, estimate_bytes
from postproc.robot.model import OBJECTIVES, Cell
from postproc.threads import configured_threads

F64 = NDArray[np.float64]
Progress = Callable[[str, int, int], None]

ORIENTATION_SPEED = np.pi / 2  # rad/s tool-axis turn rate assumed for moves without translation
#: poses (CL points × γ values) per kernel call, × 8 branches candidates.  Large enough that the
#: numpy operations are long against the interpreter work between them (which holds the GIL: with
#: 32 points at 1° two threads were slower than one), small enough for the block's temporaries
#: (about 0.5 kB per pose) to stay well below the memory budget.
BLOCK_POSES = 128 * 360
COLLINEAR_DEG = 0.5
#: Smallest γ grid step (rad): 7200 values. Finer grids cost memory and time, not stiffness.
GAMMA_STEP_MIN = np.deg2rad(0.05)
#: Share of the machine's physical memory a run may plan to use.
MEMORY_SHARE = 0.8


def memory_limit() -> int | None:
    """Bytes a run may use: ``MEMORY_SHARE`` of the physical memory (None where unknown)."""
    try:
        return int(MEMORY_SHARE * os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, OSError, ValueError):
        return None


THREADS = configured_threads()  # worker threads of the evaluation, the DP and the baselines


@dataclass
class _Path:
    """Per-point geometry in the robot base."""

    p: F64  # (N, 3) tool tip
    R0: F64  # (N, 3, 3) tool frame at γ = 0
    u: F64 | None  # (N, 3, 3) index vector coefficients in (1, cos γ, sin γ), or None


def gamma_grid(step: float) -> F64:
    """``(M,)`` γ values over [−π, π) with M = round(2π / step)."""
    M = max(1, int(round(2 * np.pi / step)))
    return np.asarray(-np.pi + (2 * np.pi / M) * np.arange(M), dtype=float)


def collinear_warning(cell: Cell) -> str | None:
    """The docs/method.md §1 warning when the tool axis lies on the A6 axis."""
    ft = cell.flange_T_tcp
    z = ft[:3, 2]
    off = np.hypot(ft[0, 3], ft[1, 3])
    if abs(z[2]) > np.cos(np.deg2rad(COLLINEAR_DEG)) and off < 1e-3:
        return (
            "the tool axis is collinear with A6: γ only turns joint 6 and the stiffness cannot change, "
            "so there is nothing to optimise (the plan keeps the joint limits and smoothness only); "
            "milling spindles are mounted with the tool axis off A6"
        )
    return None


def _step_limits(toolpath: ToolPath, cell: Cell, segment: NDArray[np.int32], p: F64, z: F64) -> F64:
    """``(N, 6)`` allowed |Δq_i| from point j−1 to j (inf at segment starts)."""
    n = len(toolpath)
    lim = np.full((n, 6), np.inf)
    if n < 2:
        return lim
    dist = np.linalg.norm(np.diff(p, axis=0), axis=1)
    turn = np.arccos(np.clip(np.sum(z[1:] * z[:-1], axis=1), -1.0, 1.0))
    feed = np.asarray(toolpath.feed[1:], dtype=float)
    feed = np.where(np.isfinite(feed) & (feed > 0), feed, cell.rapid_speed)
    dt = np.maximum(dist / feed, turn / ORIENTATION_SPEED)
    vmax = cell.robot.qd_max * cell.constraints.joint_speed_fraction
    lim[1:] = dt[:, None] * vmax[None, :]
    lim[np.r_[True, segment[1:] != segment[:-1]]] = np.inf
    return lim


def optimise(
    toolpath: ToolPath,
    cell: Cell,
    *,
    index: str | None = None,
    objective: str | None = None,
    gamma_step: float | None = None,
    progress: Progress | None = None,
) -> Plan:
    """Choose γ (and the IK branch per segment) for every CL point; see the module docstring.

    ``index`` one of ``model.INDICES`` (None: the cell's), ``objective`` one of ``model.OBJECTIVES``
    (None: the cell's), ``gamma_step`` rad (None: the cell's; rounded so that it divides 360°, with
    a warning), ``progress(stage, done, total)`` is called for the stages ``"evaluate"`` (blocks of
    points), ``"optimise"`` (segments) and ``"baselines"`` (segments).

    Raises ``UnreachableError`` when no feasible plan exists (the first offending CL points with
    their source lines and reasons, and their count), ``CellError`` when the index needs a
    direction or force the cell does not give, ``ValueError`` for an unknown index or objective.
    """
    return _Optimiser(toolpath, cell, index, objective, gamma_step, progress).run()


class _Optimiser:
    def __init__(
        self,
        toolpath: ToolPath,
        cell: Cell,
        index: str | None,
        objective: str | None,
        gamma_step: float | None,
        progress: Progress | None,
    ) -> None:
        self.tp = toolpath
        self.cell = cell
        self.index = index or cell.stiffness_index.index
        self.objective = objective or cell.objective
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}")
        self.kp = kernel.KernelParams.from_cell(cell, self.index)
        step = gamma_step or cell.gamma_step
        if not GAMMA_STEP_MIN - 1e-12 <= step <= np.pi:
            raise ValueError(f"gamma_step must be in [0.05°, 180°], got {np.rad2deg(step):g}°")
        self.grid = gamma_grid(step)
        self.M = self.grid.size
        self.D = dp.band(cell.constraints.dgamma_max, 2 * np.pi / self.M)
        share = bool(self.kp.wide[3] and self.kp.wide[5])
        need, limit = estimate_bytes(len(toolpath), self.M, dp.mask_dtype(self.D), share), memory_limit()
        if limit is not None and need > limit:
            raise ResourceError(
                f"{toolpath.source}: {len(toolpath)} CL points on a γ grid of {self.M} values "
                f"({360 / self.M:g}°) need about {need / 2**30:.1f} GiB, more than the "
                f"{limit / 2**30:.1f} GiB this machine can give: use a coarser γ step (--gamma-step or "
                "the cell's optimiser.gamma_step_deg) or split the CL file"
            )
        self.progress = progress
        self.threads = THREADS
        self.block = max(1, BLOCK_POSES // self.M)  # CL points per kernel call
        self.seconds: dict[str, float] = {}
        self.warnings: list[str] = []
        self.penalty = 0.0  # set by choose.choose: PENALTY × the store's κ scale
        self._paths: dict[tuple[int, int], NDArray[np.int64]] = {}  # (segment, branch) -> γ path
        self._reach: dict[tuple[int, int], NDArray[np.bool_]] = {}  # (segment, branch) -> (L, M)
        if abs(2 * np.pi / self.M - step) > 1e-9:
            self.warnings.append(
                f"γ step {np.rad2deg(step):g}° does not divide 360°: "
                f"using {360 / self.M:g}° ({self.M} values)"
            )
        if self.D == 0:
            self.warnings.append(
                f"Δγ_max {np.rad2deg(cell.constraints.dgamma_max):g}° is below the γ step "
                f"{360 / self.M:g}°: γ stays constant along every segment"
            )

    # -- helpers ----------------------------------------------------------------------------------
    def _tick(self, stage: str, t0: float) -> float:
        t1 = time.perf_counter()
        self.seconds[stage] = self.seconds.get(stage, 0.0) + (t1 - t0)
        return t1

    def _report(self, stage: str, done: int, total: int) -> None:
        if self.progress is not None:
            self.progress(stage, done, total)

    # -- the stages -------------------------------------------------------------------------------
    def prepare(self) -> None:
        """Tool frames in the base, segments, joint-step limits."""
        t0 = time.perf_counter()
        tp, cell = self.tp, self.cell
        n = len(tp)
        w = collinear_warning(cell)
        if w:
            self.warnings.append(w)
        z = frames.tool_z(tp)
        self.x_ref = x_ref = frames.transported_x_ref(z, tp.op)
        seg = frames.segments(tp)
        self.bTm = bTm = frames.base_T_mcs(tp, cell)
        op = np.asarray(tp.op, dtype=np.int64) if len(tp.operations) else np.zeros(n, dtype=np.int64)
        Rm = bTm[op, :3, :3]
        p = np.einsum("nij,nj->ni", Rm, tp.xyz) + bTm[op, :3, 3]
        zb = np.einsum("nij,nj->ni", Rm, z)
        xb = np.einsum("nij,nj->ni", Rm, x_ref)
        R0 = frames.reference_frames(zb, xb)
        self.path = _Path(p=p, R0=R0, u=self._index_vectors(R0, tp, seg, Rm))
        self.seg = seg
        self.lim = _step_limits(tp, cell, seg, p, zb)
        self.mcs_R0 = frames.reference_frames(z, x_ref)
        self.keepout = keepout.resolve(cell.clearance, tp)
        self.poses = transitions.poses(tp, cell, self.keepout, self.mcs_R0, bTm)
        cand = frames.reconfiguration_candidates(tp)
        self.candidates = cand[np.isfinite(self.poses.retract[cand])]
        self._tick("frames", t0)

    def run_until_evaluated(self) -> None:
        """``prepare`` and the evaluation of every candidate (for the benchmark)."""
        self.prepare()
        if len(self.tp):
            self._evaluate()

    def run(self) -> Plan:
        self.prepare()
        if len(self.tp) == 0:
            return assemble.empty_plan(self, self.bTm)
        self._evaluate()
        t0 = time.perf_counter()
        R0, p = self.path.R0, self.path.p
        points = transitions.retract_points(self.tp)
        for j, why in transitions.retract_reasons(
            self.kp, self.cell, self.poses, R0, p, self.cos_sin, points
        ).items():
            self.store.forbid(j, why)  # only γ whose retract through the clear height is feasible
        self._tick("transitions", t0)
        avoided = collide.avoid(self)  # the lazy collision rounds: the store's colliding candidates
        plan = safe_plan(self)
        return collide.with_summary(plan, avoided)

    def _index_vectors(self, R0: F64, tp: ToolPath, seg: NDArray[np.int32], Rm: F64) -> F64 | None:
        idx = self.index
        params = self.cell.stiffness_index
        if idx in ("feed", "normal"):
            f = np.einsum("nij,nj->ni", Rm, frames.feed_directions(tp, seg))
            u = f if idx == "feed" else np.cross(R0[:, :, 2], f)
            out = np.zeros((u.shape[0], 3, 3))
            out[:, :, 0] = u
            return out
        if idx == "direction":
            if params.direction is None:
                raise CellError(
                    self.cell.source or "<cell>",
                    "stiffness.direction",
                    "index 'direction' needs a direction (a unit vector in the tool frame)",
                )
            d = np.asarray(params.direction, dtype=float)
            return kernel.tool_vector_coeffs(R0, d / np.linalg.norm(d))
        if idx == "force":
            if params.force is None:
                raise CellError(
                    self.cell.source or "<cell>",
                    "stiffness.force_n",
                    "index 'force' needs a cutting force (N, in the tool frame)",
                )
            return kernel.tool_vector_coeffs(R0, np.asarray(params.force, dtype=float))
        return None

    def _blocks(self) -> Iterator[tuple[int, int]]:
        n = len(self.tp)
        for lo in range(0, n, self.block):
            yield lo, min(n, lo + self.block)

    def _kernel(
        self,
        lo: int,
        hi: int,
        branches: NDArray[np.bool_] | None = None,
        timing: dict[str, float] | None = None,
    ) -> kernel.BlockResult:
        P = self.path
        tcp_T_flange = np.asarray(np.linalg.inv(self.cell.flange_T_tcp), dtype=float)
        coeffs = kernel.linear_pose_coeffs(P.R0[lo:hi], P.p[lo:hi], tcp_T_flange)
        u = None if P.u is None else P.u[lo:hi]
        return kernel.evaluate_block(
            self.kp,
            coeffs,
            self.cos_sin,
            P.p[lo:hi],
            P.R0[lo:hi, :, 2],
            u,
            branches,
            timing=timing,
        )

    def _ik(self, lo: int, hi: int, arm: int | None = None) -> tuple[F64, NDArray[np.uint8]]:
        """Joint values ``(8, 6, P, M)`` and pose reasons only (no Jacobian, no index); ``arm``
        restricts the work to one arm solution (branches 2·arm, 2·arm + 1)."""
        P = self.path
        tcp_T_flange = np.asarray(np.linalg.inv(self.cell.flange_T_tcp), dtype=float)
        coeffs = kernel.linear_pose_coeffs(P.R0[lo:hi], P.p[lo:hi], tcp_T_flange)
        return kernel.ik_block(self.kp, np.einsum("pkc,cm->kpm", coeffs, self.cos_sin), arm=arm)

    def _eval_block(
        self, lo: int, hi: int
    ) -> tuple[
        int,
        int,
        kernel.BlockResult,
        dict[int, NDArray[np.unsignedinteger]],
        NDArray[np.bool_],
        dict[int, NDArray[np.float32]],
        dict[str, float],
    ]:
        """One block of points, with the point before it (if in the same segment) for the masks;
        returns the block's result, masks, which branches are feasible somewhere in it and the
        float32 joint values ``(6, P, M)`` of the arms whose even branch got masks."""
        timing: dict[str, float] = {}
        ext = lo > 0 and self.seg[lo] == self.seg[lo - 1]
        start = lo - 1 if ext else lo
        # The wrist-flipped twin (A4 + π, −A5, A6 − π) has the same joint steps when A4 and A6 are
        # compared modulo 2π (wide): one mask per arm solution then (the store shares it), and
        # the twins' joint values are not needed (masks and the store's cache use the even branch).
        share = self.store.share_masks
        res = self._kernel(start, hi, timing=timing)
        t0 = time.perf_counter()
        off = lo - start
        q = res.q  # (8, 6, P(+1), M)
        masks: dict[int, NDArray[np.unsignedinteger]] = {}
        q32: dict[int, NDArray[np.float32]] = {}  # arm -> float32 joint values of its even branch
        feas = (res.reason[:, off:] == Reason.FEASIBLE).reshape(8, -1).any(axis=1)
        for b in range(8):
            if share:
                if b % 2 == 1 or not (feas[b] or feas[b + 1]):
                    continue
            elif not feas[b]:
                continue
            # float32 once per branch (the masks compare in float32; the store's cache keeps it)
            qb = q[b].astype(np.float32)
            prev = qb[:, :-1] if ext else np.concatenate([qb[:, :1], qb[:, :-1]], axis=1)
            masks[b] = dp.step_masks(prev, qb[:, off:], self.lim[lo:hi], self.kp.wide, self.D)
            if b % 2 == 0:
                q32[b // 2] = qb[:, off:]
        timing["masks"] = time.perf_counter() - t0
        return lo, hi, res.sliced(off), masks, feas, q32, timing

    def _evaluate(self) -> None:
        """κ, reasons and transition masks for all candidates (``CandidateStore``), block by
        block on ``THREADS`` worker threads (numpy releases the GIL in its loops); joint values are
        kept only for the block being evaluated."""
        n, M = len(self.tp), self.M
        self.cos_sin = np.stack([np.ones(M), np.cos(self.grid), np.sin(self.grid)])
        share = bool(self.kp.wide[3] and self.kp.wide[5])
        self.store = CandidateStore(n, M, dp.mask_dtype(self.D), share)
        blocks = list(self._blocks())
        with ThreadPoolExecutor(max_workers=THREADS) as pool:
            for done, (lo, hi, res, masks, feas, q32, timing) in enumerate(
                pool.map(lambda b: self._eval_block(*b), blocks)
            ):
                self.store.put(lo, hi, res.reason, res.arm_kappa, masks, q32, feas)
                for k, v in timing.items():
                    self.seconds[k] = self.seconds.get(k, 0.0) + v
                self._report("evaluate", done + 1, len(blocks))

    # -- choosing branches and γ ------------------------------------------------------------------
    def _segments(self, soft: list[int] | None = None) -> list[tuple[int, int]]:
        """The programme's segments with reconfiguration points ``soft`` (default: all candidates)."""
        return frames.dp_ranges(self.seg, self.candidates.tolist() if soft is None else soft)

    def _windup(self, lo: int, hi: int, b: int, pth: NDArray[np.int64]) -> list[tuple[int, float]]:
        return turns.windup(self, lo, hi, b, pth)

    def _reseam(self, lo: int, hi: int, b: int, joints: list[tuple[int, float]]) -> None:
        turns.reseam(self, lo, hi, b, joints)

    def _raise(self, segs: list[tuple[int, int]], _: object) -> None:
        failure.raise_unreachable(self, segs, None)

    # -- result -----------------------------------------------------------------------------------
    def _poses(
        self, gamma: F64, lo: int = 0, hi: int | None = None, points: NDArray[np.int64] | None = None
    ) -> tuple[F64, F64]:
        """``base_T_tcp (L, 4, 4)`` and ``base_T_flange`` for per-point γ of points lo..hi (or of
        the CL point indices ``points (L,)``)."""
        P = self.path
        hi = len(self.tp) if hi is None else hi
        sel: slice | NDArray[np.int64] = slice(lo, hi) if points is None else points
        T = np.zeros((gamma.size, 4, 4))
        T[:, :3, :3] = frames.turned_frames(P.R0[sel], gamma)
        T[:, :3, 3] = P.p[sel]
        T[:, 3, 3] = 1.0
        return T, T @ np.linalg.inv(self.cell.flange_T_tcp)

    def _joints(self, gamma: F64, branch: NDArray[np.int64], segs: list[tuple[int, int]]) -> F64:
        return turns.joints(self, gamma, branch, segs)

    def _joints_at(
        self, gamma: F64, branch: NDArray[np.int64], segs: list[tuple[int, int]], points: NDArray[np.int64]
    ) -> F64:
        return turns.joints(self, gamma, branch, segs, points=points)

    def _exact_kappa(self, q: F64, T_tcp: F64) -> tuple[F64, F64]:
        return assemble.exact_kappa(self, q, T_tcp)

    def _baselines(
        self, segs: list[tuple[int, int]], br: NDArray[np.int64], plan_branch: NDArray[np.int64]
    ) -> dict[str, Baseline]:
        return baselines.baselines(self, segs, br, plan_branch)
