"""What the 3D preview page shows, computed from a Plan: a frozen ``PreviewData`` of numpy arrays.

Everything is in the robot base frame, SI units (m, rad, N/µm). The tool path keeps every point (for
the κ colouring); the robot is posed at the *shown* points only, a subsample of at most
``MAX_SHOWN`` points that always holds the segment starts, the reconfiguration points (the plan's
``reconfigure`` transitions) and the weakest point, so that a large path gives a bounded page. The
link frames come from ``postproc.robot.links`` (one owner for them); the page moves each solid with
its frame. The clearance of the shown poses is given per obstacle, with the robot or tool part
nearest to each (``postproc.report.preview_collision.PoseClearance``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from postproc.optimise.maps import DISPLAY_COLUMNS, reduce_map
from postproc.report.preview_shapes import Solid, kinematic_solids, robot_scale, spindle_solids
from postproc.report.summary import summarise_kappa, summary_scope
from postproc.robot.links import link_frames

if TYPE_CHECKING:
    from postproc.optimise.plan import Plan
    from postproc.report.preview_collision import PoseClearance

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: Most points the slider stops at (each carries two poses of the robot).
MAX_SHOWN = 2000
#: The γ map's resolution on the page (worst value per cell, as in the PNG; the columns are one of
#: the map's ``DISPLAY_COLUMNS``, so a binned map shows exactly as the whole map would).
MAP_COLUMNS, MAP_ROWS = DISPLAY_COLUMNS[1], 180
#: The baseline drawn as a ghost robot: minimum joint motion, what RoboDK-style planners do.
GHOST = "min_motion"
#: CL lines are shown up to this many characters.
MAX_LINE_CHARS = 160


@dataclass(frozen=True)
class PreviewData:
    """The page's content.

    Whole path (N points): ``path_xyz (N, 3)`` m tool tip in the base frame, ``path_kappa (N,)``
    N/µm (NaN where infeasible), ``gamma_lines {name: (N,) rad}`` the plan's and every baseline's γ
    for the map; ``segment_starts (S,)``, ``reconfigurations (R,)`` and ``weakest`` are point
    indices. Shown points (K): ``shown (K,)`` indices into the path; ``frames (K, L, 4, 4)`` m the
    link frames of the plan (``postproc.robot.links.FRAME_NAMES``) and ``ghost_frames`` those of the
    ghost baseline (NaN where it has no feasible pose); ``q``/``ghost_q (K, 6)`` rad axis values,
    ``gamma``/``ghost_gamma (K,)`` rad, ``kappa``/``ghost_kappa (K,)`` N/µm, ``line (K,)`` source
    lines and ``cl_text`` their text; ``clearance`` / ``ghost_clearance`` the shown poses' clearance
    to each obstacle and the part nearest to it, or None without a collision model (or ghost).
    ``solids`` move with their frame, ``static_solids`` stay in the base frame. The γ map:
    ``map_kappa (n, m)`` float32, ``map_reason (n, m)`` uint8 reason codes, ``map_point_edges
    (n+1,)`` point index edges, ``map_gamma_edges (m+1,)`` rad.
    """

    title: str
    robot: str
    index: str
    objective: str
    path_xyz: F64
    path_kappa: F64
    segment_starts: I64
    reconfigurations: I64
    weakest: int | None
    shown: I64
    frames: F64
    ghost_name: str | None
    ghost_frames: F64
    q: F64
    ghost_q: F64
    gamma: F64
    ghost_gamma: F64
    kappa: F64
    ghost_kappa: F64
    line: I64
    cl_text: tuple[str, ...]
    clearance: PoseClearance | None
    ghost_clearance: PoseClearance | None
    solids: tuple[Solid, ...]
    static_solids: tuple[Solid, ...]
    map_kappa: NDArray[np.float32]
    map_reason: NDArray[np.uint8]
    map_point_edges: I64
    map_gamma_edges: F64
    gamma_lines: dict[str, F64]
    joint_names: tuple[str, ...]

    def __len__(self) -> int:
        return int(self.shown.shape[0])


def shown_points(n: int, keep: I64, max_shown: int = MAX_SHOWN) -> I64:
    """The slider's points: every k-th point of ``n`` plus the points ``keep`` (segment starts,
    reconfigurations, the weakest point) and the last point, sorted, at most about ``max_shown``.

    ``keep`` is in priority order. If it has more than ``max_shown // 2`` distinct points, its first
    ``max_shown // 4`` stay and an even selection along the path of the rest fills the half.
    """
    if n <= 0:
        return np.zeros(0, dtype=np.int64)
    must = np.asarray(keep, dtype=np.int64)
    must = must[(must >= 0) & (must < n)]
    _, first = np.unique(must, return_index=True)
    must = must[np.sort(first)]  # distinct, in the given priority order
    half = max(max_shown // 2, 1)
    if must.size > half:
        head, rest = must[: half // 2], np.sort(must[half // 2:])
        pick = np.linspace(0, rest.size - 1, half - head.size).round().astype(np.int64)
        must = np.r_[head, rest[pick]]
    budget = max(max_shown - must.size, 1)
    step = max(-(-n // budget), 1)
    return np.unique(np.r_[np.arange(0, n, step, dtype=np.int64), must, n - 1])


def reconfiguration_points(plan: Plan) -> I64:
    """The points where the robot reconfigures, ``(R,)`` indices: the plan's ``reconfigure``
    transitions (``Plan.transitions``), each at motion ``before − 1``, where its retract leaves the
    path and its approach comes back to it (the γ map marks the same points); the next point starts
    the new segment."""
    n = len(plan)
    return np.array(sorted({t.before - 1 for t in plan.transitions
                            if t.reason == "reconfigure" and 0 < t.before <= n}), dtype=np.int64)


def source_line_texts(source_text: str | None, lines: I64) -> tuple[str, ...]:
    """The text of each 1-based source line in ``lines`` (one line, printable, at most
    ``MAX_LINE_CHARS``), or ``"line N"`` where the source is not at hand."""
    rows = source_text.splitlines() if source_text is not None else []
    out = []
    for ln in np.asarray(lines, dtype=np.int64).tolist():
        if 1 <= ln <= len(rows):
            text = "".join(ch if ch.isprintable() else " " for ch in rows[ln - 1].strip())
            out.append(text if len(text) <= MAX_LINE_CHARS else text[: MAX_LINE_CHARS - 1] + "…")
        else:
            out.append(f"line {ln}")
    return tuple(out)


def _title(plan: Plan) -> str:
    """The CL file's name without its folders (a page is shared; a local path says nothing there)."""
    source = plan.toolpath.source
    name = source.replace("\\", "/").rsplit("/", 1)[-1] if source else ""
    return name or plan.toolpath.part_name or "tool path"


def path_in_base(plan: Plan) -> F64:
    """The tool tip of every point in the robot base frame, ``(N, 3)`` m (each operation's MCS)."""
    tp = plan.toolpath
    T = np.asarray(plan.base_T_mcs).reshape(-1, 4, 4)[np.asarray(tp.op)]  # (N, 4, 4)
    return np.einsum("nij,nj->ni", T[:, :3, :3], tp.xyz) + T[:, :3, 3]


def default_solids(plan: Plan) -> tuple[Solid, ...]:
    """The robot and spindle: the collision model's shapes where the cell has them (the links'
    capsules; the cell's tool bodies and the cutter), else simple solids from the kinematics."""
    from postproc.collision.model import cutter_from_toolpath
    from postproc.report.preview_collision import robot_solids, tool_solids

    cell = plan.cell
    robot = cell.robot
    scale = robot_scale(robot.opw)
    zero = link_frames(robot, np.zeros(6))[0]  # (L, 4, 4)
    cutter = cutter_from_toolpath(plan.toolpath)
    arm = robot_solids(cell) or kinematic_solids(zero, scale)
    tool = tool_solids(cell, cutter)
    if tool is None:
        diameter, length = cutter if cutter is not None else (None, None)
        tool = spindle_solids(cell.flange_T_tcp, zero.shape[0] - 1, diameter, length, scale)
    return arm + tool


def _clearance_at(clearance: Callable[[F64], PoseClearance], q: F64) -> PoseClearance:
    """``clearance`` asked for the poses of ``q (K, 6)`` rad that exist (NaN rows: no pose)."""
    ok = np.all(np.isfinite(q), axis=1)
    got = clearance(q[ok])
    if len(got) != int(ok.sum()):
        raise ValueError(f"the clearance query gave {len(got)} poses for {int(ok.sum())}")
    return got.take(ok, q.shape[0])


def preview_data(
    plan: Plan,
    *,
    source_text: str | None = None,
    solids: Sequence[Solid] | None = None,
    static_solids: Sequence[Solid] = (),
    clearance: Callable[[F64], PoseClearance] | None = None,
    max_shown: int = MAX_SHOWN,
) -> PreviewData:
    """The page's content for ``plan``.

    ``source_text``: the CL file's text, for the CL line of each point. ``solids``: the robot and
    spindle (default: :func:`default_solids`); ``static_solids``: the cell's obstacles and part.
    ``clearance``: when a collision model is given, the function of joint values ``(K, 6)`` rad to
    the distance of robot and tool to each obstacle (``PoseClearance``); it is asked for the shown
    poses of the plan and of the ghost that exist (NaN for the others).
    """
    n = len(plan)
    if n == 0:
        from postproc.errors import TargetError

        raise TargetError("--preview: the plan has no points, nothing to show")
    robot = plan.cell.robot
    starts = plan.segment_starts()
    reconf = reconfiguration_points(plan)
    _, mask = summary_scope(plan)
    weakest = summarise_kappa(plan.kappa, None, mask).kappa_min_index
    keep = np.r_[[] if weakest is None else [weakest], reconf, starts].astype(np.int64)
    shown = shown_points(n, keep, max_shown)
    ghost = plan.baselines.get(GHOST)
    nan_q = np.full((n, 6), np.nan)
    ghost_q = np.asarray(ghost.q, dtype=np.float64) if ghost is not None else nan_q
    ghost_gamma = np.asarray(ghost.gamma, dtype=np.float64) if ghost is not None else nan_q[:, 0]
    ghost_kappa = np.asarray(ghost.kappa, dtype=np.float64) if ghost is not None else nan_q[:, 0]
    q = np.asarray(plan.q, dtype=np.float64)
    kappa_map, reason_map, pe, ge = reduce_map(plan.gamma_map, MAP_COLUMNS, MAP_ROWS)
    grid = np.asarray(plan.gamma_grid, dtype=np.float64)
    step = float(np.median(np.diff(grid))) if grid.shape[0] > 1 else 2 * np.pi
    gamma_edges = grid[0] - step / 2 + step * ge.astype(np.float64)
    shown_clearance = ghost_clearance = None
    if clearance is not None:
        shown_clearance = _clearance_at(clearance, q[shown])
        if ghost is not None:
            ghost_clearance = _clearance_at(clearance, ghost_q[shown])
    lines = np.asarray(plan.toolpath.line, dtype=np.int64)[shown]
    return PreviewData(
        title=_title(plan),
        robot=robot.name,
        index=plan.index,
        objective=plan.objective,
        path_xyz=path_in_base(plan),
        path_kappa=np.asarray(plan.kappa, dtype=np.float64),
        segment_starts=starts.astype(np.int64),
        reconfigurations=reconf.astype(np.int64),
        weakest=weakest,
        shown=shown,
        frames=link_frames(robot, q[shown]),
        ghost_name=GHOST if ghost is not None else None,
        ghost_frames=link_frames(robot, ghost_q[shown]),
        q=q[shown],
        ghost_q=ghost_q[shown],
        gamma=np.asarray(plan.gamma, dtype=np.float64)[shown],
        ghost_gamma=ghost_gamma[shown],
        kappa=np.asarray(plan.kappa, dtype=np.float64)[shown],
        ghost_kappa=ghost_kappa[shown],
        line=lines,
        cl_text=source_line_texts(source_text, lines),
        clearance=shown_clearance,
        ghost_clearance=ghost_clearance,
        solids=tuple(solids) if solids is not None else default_solids(plan),
        static_solids=tuple(static_solids),
        map_kappa=kappa_map,
        map_reason=reason_map,
        map_point_edges=pe,
        map_gamma_edges=gamma_edges,
        gamma_lines={"plan": np.asarray(plan.gamma, dtype=np.float64),
                     **{name: np.asarray(b.gamma, dtype=np.float64) for name, b in plan.baselines.items()}},
        joint_names=tuple(robot.joint_names),
    )
