"""The first stage of ``optimise``: the problem, built once and never changed (docs/method.md §5.1).

``build_problem(toolpath, cell, ...) -> Problem`` validates the options (index, objective, γ step),
refuses a run whose memory estimate exceeds the budget (``ResourceError``), and computes everything
the later stages read: the path in the robot base (tool tip and tool frame at γ = 0), the γ grid
and its band, the joint-step limits, ``tcp_T_flange``, the segments, the keep-out volume and the
poses of the moves between the CL motions. Every later stage takes the ``Problem`` as an explicit
input and never writes to it.

``Timings`` is the one mutable companion of a run: the stages add their wall seconds to it
(``Plan.stage_seconds``); it carries no data between them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from postproc.cl.toolpath import ToolPath
from postproc.errors import CellError, ResourceError
from postproc.motion import keepout as keepout_mod
from postproc.motion.keepout import KeepOut
from postproc.optimise import dp, frames, kernel, maps, transitions
from postproc.optimise.store import (
    WINDOWED_BASE_BYTES,
    estimate_bytes,
    longest_segment,
    segment_bytes,
    windowed,
)
from postproc.robot.model import OBJECTIVES, Cell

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


class Timings:
    """Wall seconds per stage name, summed (the stages add to it; ``Plan.stage_seconds``)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    def tick(self, stage: str, t0: float) -> float:
        """Add the time since ``t0`` to ``stage``; returns now (the next stage's ``t0``)."""
        t1 = time.perf_counter()
        self.add(stage, t1 - t0)
        return t1

    def add(self, stage: str, seconds: float) -> None:
        self.seconds[stage] = self.seconds.get(stage, 0.0) + seconds


def report(progress: Progress | None, stage: str, done: int, total: int) -> None:
    """Call ``progress(stage, done, total)`` when there is one."""
    if progress is not None:
        progress(stage, done, total)


@dataclass(frozen=True)
class Problem:
    """Everything the stages after ``build_problem`` read (never written after it).

    Per CL point (N of them): ``p (N, 3)`` m tool tip and ``R0 (N, 3, 3)`` tool frame at γ = 0, both
    in the robot base; ``u (N, 3, 3)`` the index vector's coefficients in (1, cos γ, sin γ) or None
    (docs/method.md §4); ``seg (N,)`` the hard segment of each point; ``lim (N, 6)`` rad the allowed
    |Δq| from the point before (inf at a segment start); ``x_ref (N, 3)`` and ``mcs_R0 (N, 3, 3)``
    the γ reference and the tool frames at γ = 0 in each point's MCS (docs/method.md §2).
    ``grid (M,)`` rad the γ values, ``cos_sin (3, M)`` their (1, cos γ, sin γ), ``D`` the
    programme's band (grid steps per Δγ_max), ``mask_dtype`` the masks' integer type,
    ``tcp_T_flange (4, 4)`` once, ``base_T_mcs (n_ops, 4, 4)``, ``candidates`` the points where the
    configuration may change (clear retract above them), ``poses`` the path for the builders of the
    moves between the CL motions, ``threads`` the worker threads, ``block`` CL points per kernel
    call, ``warnings`` what building the problem had to say.
    """

    toolpath: ToolPath
    cell: Cell
    index: str
    objective: str
    kp: kernel.KernelParams
    grid: F64
    cos_sin: F64
    D: int
    mask_dtype: type[np.unsignedinteger]
    share_masks: bool
    p: F64
    R0: F64
    u: F64 | None
    seg: NDArray[np.int32]
    lim: F64
    tcp_T_flange: F64
    x_ref: F64
    base_T_mcs: F64
    mcs_R0: F64
    keepout: KeepOut
    poses: transitions.Poses
    candidates: NDArray[np.int64]
    threads: int
    block: int
    warnings: tuple[str, ...] = field(default=())
    #: the candidates are kept in windows (``evaluate.WindowedStore``), not whole: the whole store
    #: would not fit the memory budget (``store.windowed``)
    windowed: bool = False
    #: the most points a segment of the programme may have within the memory budget
    #: (``store.longest_segment``; None: no budget): ``choose`` refuses a longer one, which the
    #: safe-motion stage makes by merging segments, before reading it
    max_segment: int | None = None
    #: the path's own longest segment of the programme (points), and the run's memory budget
    #: (bytes; None: none), for that message
    longest_segment: int = 0
    memory_bytes: int | None = None

    @property
    def n(self) -> int:
        return len(self.toolpath)

    @property
    def M(self) -> int:
        return int(self.grid.size)

    def blocks(self) -> Iterator[tuple[int, int]]:
        """``(lo, hi)`` CL point ranges of ``block`` points, over the whole path."""
        for lo in range(0, self.n, self.block):
            yield lo, min(self.n, lo + self.block)

    def segments(self, soft: list[int] | None = None) -> list[tuple[int, int]]:
        """The programme's segments with reconfiguration points ``soft`` (default: all candidates)."""
        return frames.dp_ranges(self.seg, self.candidates.tolist() if soft is None else soft)

    def evaluate_block(
        self,
        lo: int,
        hi: int,
        branches: NDArray[np.bool_] | None = None,
        timing: dict[str, float] | None = None,
        arm: int | None = None,
    ) -> kernel.BlockResult:
        """The kernel (IK, Jacobian, index) on every γ of points lo..hi (docs/method.md §5.2);
        ``arm``: only that arm solution's two branches (``kernel.evaluate_block``)."""
        coeffs = kernel.linear_pose_coeffs(self.R0[lo:hi], self.p[lo:hi], self.tcp_T_flange)
        u = None if self.u is None else self.u[lo:hi]
        return kernel.evaluate_block(
            self.kp, coeffs, self.cos_sin, self.p[lo:hi], self.R0[lo:hi, :, 2], u, branches, timing=timing,
            arm=arm,
        )

    def evaluate_points(
        self, points: NDArray[np.int64], timing: dict[str, float] | None = None
    ) -> kernel.BlockResult:
        """``evaluate_block`` on the CL points ``points (P,)`` (the same values: the kernel works
        pose by pose)."""
        coeffs = kernel.linear_pose_coeffs(self.R0[points], self.p[points], self.tcp_T_flange)
        u = None if self.u is None else self.u[points]
        return kernel.evaluate_block(
            self.kp, coeffs, self.cos_sin, self.p[points], self.R0[points, :, 2], u, timing=timing
        )

    def ik(self, lo: int, hi: int, arm: int | None = None) -> tuple[F64, NDArray[np.uint8]]:
        """Joint values ``(8, 6, P, M)`` and pose reasons ``(8, P, M)`` of points lo..hi (no
        Jacobian, no index); ``arm`` restricts the work to branches 2·arm, 2·arm + 1."""
        coeffs = kernel.linear_pose_coeffs(self.R0[lo:hi], self.p[lo:hi], self.tcp_T_flange)
        return kernel.ik_block(self.kp, np.einsum("pkc,cm->kpm", coeffs, self.cos_sin), arm=arm)

    def poses_at(
        self, gamma: F64, lo: int = 0, hi: int | None = None, points: NDArray[np.int64] | None = None
    ) -> tuple[F64, F64]:
        """``base_T_tcp (L, 4, 4)`` and ``base_T_flange (L, 4, 4)`` for per-point γ ``(L,)`` of the
        points lo..hi (or of the CL point indices ``points (L,)``)."""
        hi = self.n if hi is None else hi
        sel: slice | NDArray[np.int64] = slice(lo, hi) if points is None else points
        T = np.zeros((gamma.size, 4, 4))
        T[:, :3, :3] = frames.turned_frames(self.R0[sel], gamma)
        T[:, :3, 3] = self.p[sel]
        T[:, 3, 3] = 1.0
        return T, T @ self.tcp_T_flange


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


def step_limits(toolpath: ToolPath, cell: Cell, segment: NDArray[np.int32], p: F64, z: F64) -> F64:
    """``(N, 6)`` allowed |Δq_i| from point j−1 to j (inf at segment starts), docs/method.md §5.3:
    ``Δt = max(|Δp| / feed, Δφ / ω_ori)``, the limit ``joint_speed_fraction · qd_max · Δt``."""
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


def index_vectors(
    index: str, cell: Cell, R0: F64, tp: ToolPath, seg: NDArray[np.int32], Rm: F64
) -> F64 | None:
    """``(N, 3, 3)`` coefficients of the index's vector in (1, cos γ, sin γ), or None for the
    indices without one (docs/method.md §4)."""
    params = cell.stiffness_index
    if index in ("feed", "normal"):
        f = np.einsum("nij,nj->ni", Rm, frames.feed_directions(tp, seg))
        u = f if index == "feed" else np.cross(R0[:, :, 2], f)
        out = np.zeros((u.shape[0], 3, 3))
        out[:, :, 0] = u
        return out
    if index == "direction":
        if params.direction is None:
            raise CellError(
                cell.source or "<cell>",
                "stiffness.direction",
                "index 'direction' needs a direction (a unit vector in the tool frame)",
            )
        d = np.asarray(params.direction, dtype=float)
        return kernel.tool_vector_coeffs(R0, d / np.linalg.norm(d))
    if index == "force":
        if params.force is None:
            raise CellError(
                cell.source or "<cell>",
                "stiffness.force_n",
                "index 'force' needs a cutting force (N, in the tool frame)",
            )
        return kernel.tool_vector_coeffs(R0, np.asarray(params.force, dtype=float))
    return None


def check_memory(
    toolpath: ToolPath,
    M: int,
    mask_dtype: type[np.unsignedinteger],
    share: bool,
    threads: int,
    memory_bytes: int | None,
) -> tuple[bool, int | None, int]:
    """Whether the run keeps its candidates in windows (``store.windowed``), the most points a
    segment of the programme may have within the budget (``store.longest_segment``; None: no
    budget) and the path's own longest segment. Refuses, before anything is allocated, a run
    whose memory estimate (``store.estimate_bytes``) exceeds the budget ``memory_bytes`` (None: no
    budget): a single segment too long for it is named with its CL points and lines; else the
    whole run with its size and what to change."""
    n = len(toolpath)
    rows = maps.MAP_ROWS
    win = windowed(n, M, mask_dtype, share, memory_bytes, map_rows=rows)
    # the programme's segments (the points between hard breaks, cut at the reconfiguration points)
    cand = frames.reconfiguration_candidates(toolpath).tolist()
    ranges = frames.dp_ranges(frames.segments(toolpath), cand)
    sizes = [hi - lo for lo, hi in ranges] or [0]
    longest = max(sizes)
    if memory_bytes is None:
        return win, None, longest
    if win:
        one = WINDOWED_BASE_BYTES + segment_bytes(longest, M, mask_dtype, share)
        if one > memory_bytes:
            lo, hi = ranges[sizes.index(longest)]
            raise ResourceError(segment_message(toolpath, lo, hi, one, M, memory_bytes))
    need = estimate_bytes(
        n, M, mask_dtype, share, longest=longest, threads=threads, windows=win, map_rows=rows
    )
    if need > memory_bytes:
        raise ResourceError(
            f"{toolpath.source}: {n} CL points on {_grid(M)} need about {need / 2**30:.1f} GiB, more "
            f"than {_budget(memory_bytes)}: use a coarser γ step (--gamma-step or the cell's "
            "optimiser.gamma_step_deg) or split the CL file"
        )
    limit = longest_segment(memory_bytes, n, M, mask_dtype, share, longest, threads, win, map_rows=rows)
    return win, limit, longest


def _grid(M: int) -> str:
    return f"a γ grid of {M} values ({360 / M:g}°)"


def _budget(memory_bytes: int) -> str:
    return f"the run's memory budget of {memory_bytes / 2**30:.1f} GiB"


def segment_message(
    toolpath: ToolPath, lo: int, hi: int, need: int, M: int, memory_bytes: int, kept: list[int] | None = None
) -> str:
    """Why the programme's segment of CL points lo..hi-1 is refused (it needs ``need`` bytes, more
    than the budget); ``kept``: the reconfiguration points inside it that the safe-motion stage had
    to keep continuous (the segment is theirs merged)."""
    lines = toolpath.line
    what = f"{hi - lo} motions without a retract"
    if kept:
        shown = ", ".join(str(j + 1) for j in kept[:5]) + (", …" if len(kept) > 5 else "")
        what = (
            f"{hi - lo} motions: the segments around the reconfiguration points {shown} merged, as "
            "no safe reorientation was found there"
        )
    return (
        f"{toolpath.source}: the segment of CL points {lo + 1}..{hi} (lines {int(lines[lo])}.."
        f"{int(lines[hi - 1])}: {what}) needs about {need / 2**30:.1f} GiB on {_grid(M)}, more than "
        f"{_budget(memory_bytes)}: add a retract (a rapid move clear of the part) in the CAM program, "
        "split the CL file there, or use a coarser γ step (--gamma-step or the cell's "
        "optimiser.gamma_step_deg)"
    )


def build_problem(
    toolpath: ToolPath,
    cell: Cell,
    *,
    index: str | None = None,
    objective: str | None = None,
    gamma_step: float | None = None,
    threads: int = 1,
    memory_bytes: int | None = None,
    timings: Timings | None = None,
) -> Problem:
    """The ``Problem`` of a run (see the module docstring); ``memory_bytes`` the budget (None:
    unknown, nothing refused). Raises ``ValueError`` for an unknown objective or a γ step outside
    [0.05°, 180°], ``ResourceError`` when the run would need more memory than the budget,
    ``CellError`` when the index needs a vector the cell does not give."""
    t0 = time.perf_counter()
    index = index or cell.stiffness_index.index
    objective = objective or cell.objective
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    kp = kernel.KernelParams.from_cell(cell, index)
    step = gamma_step or cell.gamma_step
    if not GAMMA_STEP_MIN - 1e-12 <= step <= np.pi:
        raise ValueError(f"gamma_step must be in [0.05°, 180°], got {np.rad2deg(step):g}°")
    grid = gamma_grid(step)
    M = grid.size
    D = dp.band(cell.constraints.dgamma_max, 2 * np.pi / M)
    share = bool(kp.wide[3] and kp.wide[5])
    win, max_segment, longest = check_memory(toolpath, M, dp.mask_dtype(D), share, threads, memory_bytes)
    warnings: list[str] = []
    if abs(2 * np.pi / M - step) > 1e-9:
        warnings.append(
            f"γ step {np.rad2deg(step):g}° does not divide 360°: using {360 / M:g}° ({M} values)"
        )
    if D == 0:
        warnings.append(
            f"Δγ_max {np.rad2deg(cell.constraints.dgamma_max):g}° is below the γ step "
            f"{360 / M:g}°: γ stays constant along every segment"
        )
    tp = toolpath
    n = len(tp)
    w = collinear_warning(cell)
    if w:
        warnings.append(w)
    z = frames.tool_z(tp)
    x_ref = frames.transported_x_ref(z, tp.op)
    seg = frames.segments(tp)
    bTm = frames.base_T_mcs(tp, cell)
    op = np.asarray(tp.op, dtype=np.int64) if len(tp.operations) else np.zeros(n, dtype=np.int64)
    Rm = bTm[op, :3, :3]
    p = np.einsum("nij,nj->ni", Rm, tp.xyz) + bTm[op, :3, 3]
    zb = np.einsum("nij,nj->ni", Rm, z)
    xb = np.einsum("nij,nj->ni", Rm, x_ref)
    R0 = frames.reference_frames(zb, xb)
    u = index_vectors(index, cell, R0, tp, seg, Rm)
    lim = step_limits(tp, cell, seg, p, zb)
    mcs_R0 = frames.reference_frames(z, x_ref)
    keepout = keepout_mod.resolve(cell.clearance, tp)
    poses = transitions.poses(tp, cell, keepout, mcs_R0, bTm)
    cand = frames.reconfiguration_candidates(tp)
    problem = Problem(
        toolpath=tp,
        cell=cell,
        index=index,
        objective=objective,
        kp=kp,
        grid=grid,
        cos_sin=np.stack([np.ones(M), np.cos(grid), np.sin(grid)]),
        D=D,
        mask_dtype=dp.mask_dtype(D),
        share_masks=share,
        p=p,
        R0=R0,
        u=u,
        seg=seg,
        lim=lim,
        tcp_T_flange=np.asarray(np.linalg.inv(cell.flange_T_tcp), dtype=float),
        x_ref=x_ref,
        base_T_mcs=bTm,
        mcs_R0=mcs_R0,
        keepout=keepout,
        poses=poses,
        candidates=cand[np.isfinite(poses.retract[cand])],
        threads=threads,
        block=max(1, BLOCK_POSES // M),
        warnings=tuple(warnings),
        windowed=win,
        max_segment=max_segment,
        longest_segment=longest,
        memory_bytes=memory_bytes,
    )
    if timings is not None:
        timings.tick("frames", t0)
    return problem
