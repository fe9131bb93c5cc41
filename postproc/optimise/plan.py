"""The result of the optimiser: a ``Plan`` of per-point arrays, ready for the emitters and the report."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from postproc.cl.toolpath import ToolPath
from postproc.robot.model import Cell

if TYPE_CHECKING:
    from postproc.motion.keepout import KeepOut


class Reason(IntEnum):
    """Why a candidate pose (CL point × γ × IK branch) cannot be used: the uint8 codes of
    ``Plan.gamma_map`` and of the optimiser's candidates (docs/method.md §5). ``FEASIBLE`` (0) means
    usable. The values are part of the report's format: never renumber them."""

    FEASIBLE = 0
    UNREACHABLE = 1  # the arm cannot reach the flange pose
    JOINT_LIMIT = 2  # some axis beyond its limit less the cell's margin
    WRIST = 3  # |A5| within theta5_min of the wrist singularity
    SHOULDER = 4  # wrist centre within shoulder_min of the A1 axis
    ELBOW = 5  # arm stretched or folded within elbow_min
    JOINT_STEP = 6  # feasible pose, but no path through the neighbours reaches it
    COLLISION = 7  # the robot, the spindle or the tool touches an obstacle (postproc.optimise.collide)

    @property
    def label(self) -> str:
        """The reason in the report's and the γ map's words, e.g. ``"joint limit"``."""
        return REASONS[self]


#: ``Reason.label`` of every code, in code order (the report's ``map_cells`` keys, the plot legend).
REASONS: tuple[str, ...] = (
    "feasible",
    "unreachable",
    "joint limit",
    "wrist singularity",
    "shoulder singularity",
    "elbow singularity",
    "joint step",
    "collision",
)


#: Kinds of the moves a Plan adds between the CL motions (``Move.kind``):
#: ``home`` a joint move to the cell's home position; ``start`` the joint move to the clear point
#: above the first cut; ``retract`` a linear move up the tool axis to the clear height;
#: ``reorient`` a joint move at a clear point to another γ or IK branch (tool tip back where it
#: was); ``approach`` the linear move back down the tool axis; ``tool_change`` the joint move to
#: the cell's tool-change position; ``travel`` the joint move from there (or from the clear point
#: above the last cut) to the clear point above the next cut.
MOVE_KINDS: tuple[str, ...] = ("home", "start", "retract", "reorient", "approach", "tool_change", "travel")
#: Why a Plan inserts moves (``Transition.reason``).
TRANSITION_REASONS: tuple[str, ...] = ("start", "reconfigure", "operation", "tool_change", "end")


@dataclass(frozen=True)
class Move:
    """One robot move that is not a CL motion.

    ``joint``: True for a joint move (KRL ``PTP``, RAPID ``MoveAbsJ``) to the axis values ``q``,
    False for a linear move (``LIN`` / ``MoveL``) at the cell's rapid speed to the tool frame
    ``xyz (3,)`` m and ``mcs_R_tcp (3, 3)`` in the MCS of operation ``op`` (``q (6,)`` rad are then
    the axis values the controller reaches by continuity, for its configuration data).
    """

    kind: str
    joint: bool
    q: NDArray[np.float64]
    xyz: NDArray[np.float64]
    mcs_R_tcp: NDArray[np.float64]
    op: int

    def __post_init__(self) -> None:
        if self.kind not in MOVE_KINDS:
            raise ValueError(f"move kind must be one of {MOVE_KINDS}, got {self.kind!r}")
        for name, shape in (("q", (6,)), ("xyz", (3,)), ("mcs_R_tcp", (3, 3))):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != shape:
                raise ValueError(f"move {name} must have shape {shape}, got {arr.shape}")
            object.__setattr__(self, name, arr)


@dataclass(frozen=True)
class Transition:
    """Moves inserted before CL motion ``before`` (``len(toolpath)``: after the last motion).

    ``reason`` one of ``TRANSITION_REASONS``; the CL events anchored before that motion (a tool
    change, spindle commands) are written after the first ``events_after`` moves (at the clear
    height or the tool-change position); ``note`` says what changes (for the program's comment).
    A ``reconfigure`` transition starts and ends at the tool tip of motion ``before − 1``.
    """

    before: int
    reason: str
    moves: tuple[Move, ...]
    events_after: int = 0
    note: str = ""

    def __post_init__(self) -> None:
        if self.reason not in TRANSITION_REASONS:
            raise ValueError(f"transition reason must be one of {TRANSITION_REASONS}, got {self.reason!r}")
        if not 0 <= self.events_after <= len(self.moves):
            raise ValueError("transition events_after must be within its moves")


@dataclass(frozen=True)
class Baseline:
    """A reference strategy on the same robot, path and constraints.

    ``gamma (N,)`` rad, ``q (N, 6)`` rad, ``kappa (N,)`` N/µm; NaN where the baseline found no
    feasible pose (``feasible (N,)`` bool).
    """

    name: str  # "greedy" | "constant" | "min_motion"
    gamma: NDArray[np.float64]
    q: NDArray[np.float64]
    kappa: NDArray[np.float64]
    feasible: NDArray[np.bool_]


@dataclass(frozen=True)
class GammaMap:
    """The γ map of a plan (docs/method.md §6), bounded for any path length (``optimise.maps``).

    Rows: ``kappa (K, M)`` float32 N/µm on the plan's branch of each point (NaN where infeasible)
    and ``reason (K, M)`` uint8 ``Reason`` codes; row i covers the CL points ``point_edges[i]`` ..
    ``point_edges[i+1] - 1`` (``point_edges (K+1,)`` int64, 0 up to N, increasing) and holds per γ
    the smallest κ of those points and the most severe reason (``maps.reduce_bins``). A path of at
    most ``maps.MAP_ROWS`` points has one row per point (K = N, the map itself); a longer one at
    most ``MAP_ROWS`` rows.
    Exact over every (point, γ) cell of the whole map: ``counts (len(REASONS),)`` int64 cells per
    reason code; ``not_evaluated`` feasible cells without a κ; ``kappa_range`` the smallest and the
    largest finite κ (None without one); ``infeasible (P,)`` int64 the points whose every γ is
    infeasible, increasing, and ``infeasible_counts (P, len(REASONS))`` int32 their cells per reason.
    """

    kappa: NDArray[np.float32]
    reason: NDArray[np.uint8]
    point_edges: NDArray[np.int64]
    counts: NDArray[np.int64]
    not_evaluated: int
    kappa_range: tuple[float, float] | None
    infeasible: NDArray[np.int64]
    infeasible_counts: NDArray[np.int32]

    def __post_init__(self) -> None:
        k, m = np.shape(self.kappa) if np.ndim(self.kappa) == 2 else (-1, -1)
        edges = np.asarray(self.point_edges)
        if k < 0 or np.shape(self.reason) != (k, m):
            raise ValueError(f"map kappa {np.shape(self.kappa)} and reason {np.shape(self.reason)} "
                             "must be equal 2-D shapes")
        if np.any(np.asarray(self.reason) >= len(REASONS)):
            raise ValueError(f"map reason holds codes outside 0..{len(REASONS) - 1}")
        if edges.shape != (k + 1,) or edges[0] != 0 or np.any(np.diff(edges) <= 0):
            raise ValueError(f"map point_edges must rise from 0 in {k + 1} steps, got {edges.shape}")
        if np.shape(self.counts) != (len(REASONS),) or int(np.sum(self.counts)) != int(edges[-1]) * m:
            raise ValueError(f"map counts must give the {int(edges[-1])} × {m} cells by reason")
        if np.shape(self.infeasible_counts) != (np.size(self.infeasible), len(REASONS)):
            raise ValueError("map infeasible_counts must have a row of reason counts per infeasible point")

    @property
    def points(self) -> int:
        """N, the CL points the map covers."""
        return int(self.point_edges[-1])


@dataclass(frozen=True)
class Plan:
    """The optimised plan for a ToolPath on a Cell.

    Per CL point (N = len(toolpath)):
      ``gamma (N,)`` rad, rotation about the tool axis from the parallel-transported reference;
      ``q (N, 6)`` rad, controller axis values (wide joints unwrapped, continuous along a segment);
      ``kappa (N,)`` N/µm, the chosen stiffness index at the planned pose;
      ``deflection (N,)`` m, predicted tool-tip deflection under the nominal force (worst direction);
      ``branch (N,)`` int8, IK branch index (``postproc.robot.kinematics.BRANCH_LABELS``);
      ``segment (N,)`` int32, configuration segment: the IK branch is one along a segment and γ
        continuous; a new segment starts after a ``reconfigure`` or ``tool_change`` transition;
      ``joint_move (N,)`` bool, True where the CL motion itself is programmed as a joint move with
        exact axis values (the first motion, or the first after a tool change, when its point is
        clear of the keep-out volume); every other CL motion is a linear move, rapids included;
      ``mcs_R_tcp (N, 3, 3)`` the tool frame in the operation's MCS (z = -axis), for LIN/MoveL poses;
      ``x_ref (N, 3)`` the parallel-transported reference x axis in the MCS (γ = 0 direction).
    Per operation: ``base_T_mcs (n_ops, 4, 4)`` m.
    The γ map, for the plot and the report: ``gamma_grid (M,)`` rad, ``gamma_map`` κ and the
    ``Reason`` codes (``REASONS`` names them) over CL point × γ on the chosen branch of each point's
    segment, at most ``maps.MAP_ROWS`` rows of points (``GammaMap``).
    The moves between the CL motions: ``transitions`` (ordered by ``before``), the ``keepout``
    volume they were planned against, and ``motion``: the motion checker's summary (largest
    deviation from the CL path, smallest clearance, cycle time; ``postproc.motion.check``);
    ``collision``: the collision check's figures (empty without obstacles; smallest clearance per
    object along the plan and where, colliding candidates found; ``postproc.optimise.collide``).
    """

    toolpath: ToolPath
    cell: Cell
    gamma: NDArray[np.float64]
    q: NDArray[np.float64]
    kappa: NDArray[np.float64]
    deflection: NDArray[np.float64]
    branch: NDArray[np.int8]
    segment: NDArray[np.int32]
    mcs_R_tcp: NDArray[np.float64]
    x_ref: NDArray[np.float64]
    base_T_mcs: NDArray[np.float64]
    gamma_grid: NDArray[np.float64]
    gamma_map: GammaMap
    index: str
    objective: str
    baselines: dict[str, Baseline] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    stage_seconds: dict[str, float] = field(default_factory=dict)
    joint_move: NDArray[np.bool_] | None = None  # None: only the first motion (a plan built by hand)
    transitions: tuple[Transition, ...] = ()
    keepout: KeepOut | None = None
    motion: dict[str, Any] = field(default_factory=dict)
    collision: dict[str, Any] = field(default_factory=dict)  # postproc.optimise.collide.summary

    def joint_moves(self) -> NDArray[np.bool_]:
        """``(N,)`` True where the CL motion is programmed as a joint move (see ``joint_move``)."""
        if self.joint_move is not None:
            return np.asarray(self.joint_move, dtype=bool)
        out = np.zeros(len(self), dtype=bool)
        out[:1] = True
        return out

    def transitions_before(self) -> dict[int, Transition]:
        """``{CL motion index: transition}`` (at most one transition per position)."""
        return {t.before: t for t in self.transitions}

    def __len__(self) -> int:
        return int(self.gamma.shape[0])

    def segment_starts(self) -> NDArray[np.int64]:
        """Indices of the first motion of every segment, ``(n_segments,)``."""
        if len(self) == 0:
            return np.zeros(0, dtype=np.int64)
        return np.flatnonzero(np.r_[True, np.diff(self.segment) != 0])

    def world_T_mcs(self) -> NDArray[np.float64]:
        """The operations' frames in the controller's world, ``(n_operations, 4, 4)`` m:
        ``cell.world_T_base · base_T_mcs``, what a program's base frames / work objects are."""
        return np.asarray(self.cell.world_T_base @ np.asarray(self.base_T_mcs).reshape(-1, 4, 4))
