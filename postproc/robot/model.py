"""Robot and cell parameters: frozen dataclasses, validated on construction.

Angles are radians, lengths metres, in the controller's own axis values (KUKA A1..A6 as the pendant
shows them, ABB axes 1..6). The kinematics of a ``Robot`` are functions of it in
``postproc.robot.kinematics`` (``fk(robot, qs)``, ``ik(robot, base_T_flange)``, ``jacobian(robot, qs,
flange_T_tcp)``); this module holds data only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from postproc.robot.clearance import ClearanceSpec

if TYPE_CHECKING:
    from postproc.collision.setup import CollisionSetup
    from postproc.robot.capsules import LinkCapsules
    from postproc.robot.placement import PlacementSpace

VENDORS = ("kuka", "abb", "generic")
#: The stiffness indices a cell or ``--index`` may choose (``IndexParams.index``); their formulas
#: are in ``postproc.optimise.stiffness`` (docs/method.md §4).
INDICES: tuple[str, ...] = ("xiong", "tcp", "guo", "axial", "normal", "feed", "direction", "force")
#: The optimiser's objectives (``Cell.objective``, docs/method.md §5): the sum of κ along the path,
#: or the smallest κ first, then the sum.
OBJECTIVES: tuple[str, ...] = ("sum", "maxmin")


@dataclass(frozen=True)
class OPWParameters:
    """Ortho-parallel wrist geometry, named as Brandstötter, Angerer and Hofbaur (2014) name it.

    ``a1, a2, b, c1, c2, c3, c4`` in m. ``offsets (6,)`` rad and ``sign_corrections (6,)`` (±1) map
    the OPW model's joint angles to the controller's axis values:
    ``q_opw = sign_corrections * q_controller + offsets``.
    """

    a1: float
    a2: float
    b: float
    c1: float
    c2: float
    c3: float
    c4: float
    offsets: NDArray[np.float64]
    sign_corrections: NDArray[np.float64]

    def __post_init__(self) -> None:
        offsets = np.asarray(self.offsets, dtype=float)
        signs = np.asarray(self.sign_corrections, dtype=float)
        if offsets.shape != (6,) or signs.shape != (6,):
            raise ValueError("OPW offsets and sign_corrections must have 6 values each")
        if not np.all(np.isin(signs, (-1.0, 1.0))):
            raise ValueError(f"OPW sign_corrections must be ±1, got {signs.tolist()}")
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "sign_corrections", signs)


@dataclass(frozen=True)
class Robot:
    """A six-axis arm with an ortho-parallel spherical wrist.

    ``q_min, q_max (6,)`` rad and ``qd_max (6,)`` rad/s in controller axis values.
    ``stiffness (6,)`` N·m/rad joint springs K_θ, or None when the data has none (user URDF).
    ``wide_joints``: 0-based indices of joints whose travel exceeds 360° (their ±2π twins matter).
    """

    name: str
    vendor: str
    opw: OPWParameters
    q_min: NDArray[np.float64]
    q_max: NDArray[np.float64]
    qd_max: NDArray[np.float64]
    stiffness: NDArray[np.float64] | None
    stiffness_source: str
    stiffness_estimate: bool
    wide_joints: tuple[int, ...]
    joint_names: tuple[str, ...] = ("A1", "A2", "A3", "A4", "A5", "A6")
    urdf: Path | None = None
    source: str = ""  # where the geometry and limits come from
    verified: bool = True
    qdd_max: NDArray[np.float64] | None = None  # (6,) rad/s² rated axis accelerations (None: not known)
    accel_source: str = ""  # where qdd_max comes from ("estimate: ..." when it is one)
    capsules: LinkCapsules | None = None  # the links' collision capsules (postproc.robot.capsules)

    def __post_init__(self) -> None:
        if self.vendor not in VENDORS:
            raise ValueError(f"robot vendor must be one of {VENDORS}, got {self.vendor!r}")
        if self.qdd_max is not None:
            acc = np.asarray(self.qdd_max, dtype=float)
            if acc.shape != (6,) or np.any(acc <= 0):
                raise ValueError("robot qdd_max must be 6 positive values (rad/s²)")
            object.__setattr__(self, "qdd_max", acc)
        for name in ("q_min", "q_max", "qd_max"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (6,):
                raise ValueError(f"robot {name} must have 6 values, got shape {arr.shape}")
            object.__setattr__(self, name, arr)
        if np.any(self.q_min >= self.q_max):
            raise ValueError("robot q_min must be below q_max for every joint")
        if self.stiffness is not None:
            k = np.asarray(self.stiffness, dtype=float)
            if k.shape != (6,) or np.any(k <= 0):
                raise ValueError("robot stiffness must be 6 positive values (N·m/rad)")
            object.__setattr__(self, "stiffness", k)


@dataclass(frozen=True)
class Constraints:
    """Feasibility bounds of the optimiser (cell file ``[constraints]``)."""

    limit_margin: float = float(np.deg2rad(2.0))  # rad kept away from every joint limit
    theta5_min: float = float(np.deg2rad(10.0))  # rad, wrist singularity |A5| >= theta5_min
    shoulder_min: float = 0.15  # m, wrist centre distance from the A1 axis
    elbow_min: float = float(np.deg2rad(3.0))  # rad, arm not stretched within this angle
    dgamma_max: float = float(np.deg2rad(5.0))  # rad, |Δγ| between neighbouring points of a segment
    joint_speed_fraction: float = 0.8  # share of qd_max the plan may use at the programmed feed
    allow_branch_change: bool = False  # between segments only


@dataclass(frozen=True)
class IndexParams:
    """Which stiffness index and its parameters (cell file ``[stiffness]``)."""

    index: str = "xiong"  # one of INDICES
    rho: float = 0.1  # m, radius of the three points of the xiong index
    direction: NDArray[np.float64] | None = None  # (3,) unit, tool frame, for index "direction"
    force: NDArray[np.float64] | None = None  # (3,) N, tool frame, for index "force"
    nominal_force: float = 500.0  # N, for the predicted deflection in the report


@dataclass(frozen=True)
class Cell:
    """A work cell: robot, spindle mount, part placement and the optimiser's settings.

    ``flange_T_tcp (4, 4)`` m, ``base_T_wobj (4, 4)`` m. ``stiffness (6,)`` N·m/rad is the K_θ in
    force: the cell file's override, else the robot's own data. ``world_T_base (4, 4)`` m: where
    the robot base sits in the controller's world frame (KUKA ``$ROBROOT``, ABB base frame), which
    the programs' base frames and work objects are relative to; identity unless the cell says.
    """

    robot: Robot
    flange_T_tcp: NDArray[np.float64]
    base_T_wobj: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    stiffness_source: str
    source: str = ""  # the cell file's path ("" for a cell built in code)
    tool_name: str = "spindle"
    tool_number: int = 1
    base_number: int = 1  # KUKA $BASE index / ABB wobj name suffix for the first operation
    constraints: Constraints = field(default_factory=Constraints)
    stiffness_index: IndexParams = field(default_factory=IndexParams)
    objective: str = "sum"  # one of OBJECTIVES
    gamma_step: float = float(np.deg2rad(1.0))  # rad
    rapid_speed: float = 0.5  # m/s TCP speed for rapids (the PTPs use a share of axis speed)
    ptp_velocity_percent: float = 30.0  # KUKA PTP $VEL_AXIS / ABB v for MoveAbsJ
    approximation_mm: float = 0.5  # KUKA $APO.CDIS / ABB zone radius
    stiffness_override: bool = False  # True when the cell file's [joint_stiffness] gave ``stiffness``
    tool_mass_kg: float = 0.0  # spindle + bracket load (0: not given; RAPID loaddata, KUKA LOAD_DATA)
    tool_cog: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, its centre of gravity in the flange frame
    world_T_base: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    confl_on: bool = True  # ABB ConfL\On (the controller checks MoveL configurations) or \Off
    krl_motion: str = "lin"  # KUKA path moves: "lin" (LIN ... C_DIS) or "spline" (SPLINE blocks)
    spline_segments: int = 100  # KUKA: most segments in one SPLINE block
    clearance: ClearanceSpec = field(default_factory=ClearanceSpec)  # keep-out, home, tool change
    collision: CollisionSetup | None = None  # tool solids, obstacles (postproc.collision.setup)
    placement: PlacementSpace | None = None  # where ``postproc place`` may put the part

    def __post_init__(self) -> None:
        if self.krl_motion not in ("lin", "spline"):
            raise ValueError(f"krl_motion must be 'lin' or 'spline', got {self.krl_motion!r}")
        for name in ("flange_T_tcp", "base_T_wobj", "world_T_base"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (4, 4):
                raise ValueError(f"cell {name} must be a 4x4 matrix, got shape {arr.shape}")
            object.__setattr__(self, name, arr)
        k = np.asarray(self.stiffness, dtype=float)
        if k.shape != (6,) or np.any(k <= 0):
            raise ValueError("cell stiffness must be 6 positive values (N·m/rad)")
        object.__setattr__(self, "stiffness", k)
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}")
        if not 0 < self.gamma_step <= np.pi:
            raise ValueError("gamma_step must be in (0, 180°]")
