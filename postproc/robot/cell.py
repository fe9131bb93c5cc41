"""The work-cell file (TOML): robot, spindle mount, part placement and the optimiser's settings.

``load_cell(path) -> Cell``. Every key is validated; an error names the file, the key path and
what was expected (``CellError("cell.toml", "tool.xyz_mm", "expected 3 numbers, got 2")``), and an
unknown key is an error naming it. The keys (all documented in ``samples/cells/kr500_spindle.toml``)::

    robot = "kr500_r2800_2"           # built-in name, or a .toml / .urdf path relative to this file
    [tool]        name, number, xyz_mm, abc_deg | quaternion          -> flange_T_tcp
                  mass_kg, cog_mm                                     -> tool load
    [workpiece]   base_number, xyz_mm, abc_deg | quaternion           -> base_T_wobj
    [robot_base]  xyz_mm, abc_deg | quaternion (optional)             -> world_T_base ($ROBROOT)
    [joint_stiffness]  k_nm_per_rad, source                           -> K_θ override
    [constraints] limit_margin_deg, theta5_min_deg, shoulder_min_mm, elbow_min_deg,
                  dgamma_max_deg, joint_speed_fraction, allow_branch_change
    [stiffness]   index, rho_mm, direction, force_n, nominal_force_n  -> IndexParams
    [optimiser]   objective, gamma_step_deg
    [motion]      rapid_speed_mm_s, ptp_velocity_percent, approximation_mm,
                  krl_motion ("lin" | "spline"), spline_segments, confl ("on" | "off")
    [clearance]   plane_z_mm | box_min_mm + box_max_mm, margin_mm, path_tolerance_mm,
                  retract_mm, retract_max_mm, spindle_from_mm, spindle_to_mm, spindle_radius_mm
    [home]        axes_deg (optional)                                 -> program start and end
    [tool_change] axes_deg (optional)                                 -> tool-change position
    [placement]   where ``postproc place`` may put the part (``postproc.robot.placement``)

Orientations are KUKA A, B, C in degrees (intrinsic Z-Y'-X'': ``R = Rz(A) Ry(B) Rx(C)``) or a unit
quaternion ``[w, x, y, z]`` (scalar first, as RAPID writes it). Positions are mm.

Warnings (``PostprocWarning``): the tool axis is collinear with A6 (γ then only turns A6 and
cannot change the stiffness, docs/method.md §1); the joint stiffness in force is an estimate; the robot's
data file says its geometry is not verified.
"""

from __future__ import annotations

import dataclasses
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.collision.setup import TOOL_KEYS, read_collision
from postproc.errors import CellError, PostprocWarning, RobotModelError
from postproc.robot.cell_values import Reader, abc_to_matrix, quaternion_to_matrix, read_toml, show
from postproc.robot.clearance import CLEARANCE_KEYS, POSITION_KEYS, clearance_from_tables
from postproc.robot.library import BUILTIN_ROBOTS, load_robot
from postproc.robot.model import INDICES, OBJECTIVES, Cell, Constraints, IndexParams, Robot
from postproc.robot.placement import read_placement

__all__ = [
    "abc_to_matrix",
    "cell_from_dict",
    "default_cell_path",
    "load_cell",
    "quaternion_to_matrix",
    "tool_axis_collinearity",
    "with_robot",
]

KRL_MOTIONS = ("lin", "spline")
SPLINE_SEGMENTS_MAX = 1000  # segments in one KUKA SPLINE block
COLLINEAR_ANGLE = np.deg2rad(1.0)  # rad: tool axis within this of A6 ...
COLLINEAR_OFFSET = 0.005  # m: ... and the tool tip within this of the A6 axis
#: Ranges of the physical values (the message names the key and the range):
STIFFNESS_RANGE = (1e3, 1e10)  # N·m/rad per joint (milling robots: 1e5 .. 1e7)
COG_MAX_MM = 5000.0  # tool centre of gravity from the flange
FORCE_MAX_N = 1e6  # cutting force components, nominal force
DIRECTION_MAX = 1e6  # components of a direction (normalised afterwards)
#: Smallest γ grid step (degrees): 7200 values; finer grids only cost memory and time.
GAMMA_STEP_MIN_DEG = 0.05

_SCHEMA: dict[str, set[str] | None] = {
    "robot": None,
    "tool": {"name", "number", "xyz_mm", "abc_deg", "quaternion", "mass_kg", "cog_mm"} | TOOL_KEYS,
    "workpiece": {"base_number", "xyz_mm", "abc_deg", "quaternion"},
    "robot_base": {"xyz_mm", "abc_deg", "quaternion"},
    "joint_stiffness": {"k_nm_per_rad", "source"},
    "constraints": {
        "limit_margin_deg",
        "theta5_min_deg",
        "shoulder_min_mm",
        "elbow_min_deg",
        "dgamma_max_deg",
        "joint_speed_fraction",
        "allow_branch_change",
    },
    "stiffness": {"index", "rho_mm", "direction", "force_n", "nominal_force_n"},
    "optimiser": {"objective", "gamma_step_deg"},
    "motion": {
        "rapid_speed_mm_s",
        "ptp_velocity_percent",
        "approximation_mm",
        "krl_motion",
        "spline_segments",
        "confl",
    },
    "obstacles": None,  # [[obstacles]] and [collision]: checked by postproc.collision.setup
    "collision": None,
    "clearance": CLEARANCE_KEYS,
    "home": POSITION_KEYS,
    "tool_change": POSITION_KEYS,
    "placement": None,  # checked by postproc.robot.placement
}
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,31}")

_CELLS_DIR_CANDIDATES = (
    Path(__file__).resolve().parent.parent / "samples" / "cells",  # installed wheel
    Path(__file__).resolve().parent.parent.parent / "samples" / "cells",  # source checkout
)
DEFAULT_CELLS = {"kuka": "kr500_spindle.toml", "abb": "irb6640_spindle.toml"}


def default_cell_path(vendor: str = "kuka") -> Path:
    """The sample cell shipped for ``vendor`` ("kuka": KR 500 with a spindle, "abb": IRB 6640)."""
    if vendor not in DEFAULT_CELLS:
        raise CellError("<default cell>", "", f"no default cell for vendor {vendor!r}; use --cell")
    for folder in _CELLS_DIR_CANDIDATES:
        path = folder / DEFAULT_CELLS[vendor]
        if path.is_file():
            return path
    raise CellError(DEFAULT_CELLS[vendor], "", "default cell file not found next to the package; use --cell")


def _table(r: Reader, data: dict[str, Any], key: str) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise r.fail(key, f"expected a table [{key}], got {show(value)}")
    allowed = _SCHEMA[key]
    assert allowed is not None
    for sub in value:
        if sub not in allowed:
            raise r.fail(f"{key}.{sub}", f"unknown key (allowed in [{key}]: {', '.join(sorted(allowed))})")
    return value


# ----------------------------------------------------------------------------------------------
# The cell
# ----------------------------------------------------------------------------------------------


def load_cell(path: str | Path) -> Cell:
    """Read and validate a cell file. Raises ``CellError`` (or ``RobotModelError`` for a user URDF
    that is not an OPW arm); warns ``PostprocWarning`` as described in the module docstring."""
    path = Path(path)
    return cell_from_dict(read_toml(path, "cell file"), str(path), path.parent)


def cell_from_dict(data: dict[str, Any], file: str = "<cell>", folder: Path | None = None) -> Cell:
    """Build a ``Cell`` from a parsed cell file; relative robot paths are taken from ``folder``."""
    r = Reader(file)
    for key in data:
        if key not in _SCHEMA:
            raise r.fail(key, f"unknown key (allowed: {', '.join(_SCHEMA)})")

    # robot
    robot_ref = r.string(data.get("robot", "kr500_r2800_2"), "robot", max_len=4096)
    robot = _load_robot(r, robot_ref, folder)
    kuka = robot.vendor == "kuka"

    # tool -> flange_T_tcp
    tool = _table(r, data, "tool")
    if not tool:
        raise r.fail("tool", "missing: the spindle mount [tool] with xyz_mm and abc_deg or quaternion")
    flange_T_tcp = r.pose(tool, "tool")
    tool_name = r.string(tool.get("name", "spindle"), "tool.name", max_len=100)
    if not _IDENT.fullmatch(tool_name):
        raise r.fail(
            "tool.name",
            f"expected a controller identifier (letter, then letters/digits/_, max 32), got {tool_name!r}",
        )
    tool_number = r.integer(tool.get("number", 1), "tool.number", 1, 16 if kuka else 999)
    mass = r.number(tool.get("mass_kg", 0.0), "tool.mass_kg", 0.0, 10000.0)
    cog = r.numbers(tool.get("cog_mm", [0.0, 0.0, 0.0]), 3, "tool.cog_mm", -COG_MAX_MM, COG_MAX_MM) / 1000.0
    if "cog_mm" in tool and "mass_kg" not in tool:
        raise r.fail("tool.mass_kg", "missing: a centre of gravity needs the mass it belongs to")

    # workpiece -> base_T_wobj
    wp = _table(r, data, "workpiece")
    if not wp:
        raise r.fail(
            "workpiece", "missing: the part placement [workpiece] with xyz_mm and abc_deg or quaternion"
        )
    base_T_wobj = r.pose(wp, "workpiece")
    base_number = r.integer(wp.get("base_number", 1), "workpiece.base_number", 1, 32 if kuka else 999)
    # robot base in the controller's world (KUKA $ROBROOT, ABB base frame) -> world_T_base
    rb = _table(r, data, "robot_base")
    world_T_base = r.pose(rb, "robot_base") if rb else np.eye(4)

    # joint stiffness
    js = _table(r, data, "joint_stiffness")
    override = bool(js)
    if override:
        if "k_nm_per_rad" not in js:
            raise r.fail("joint_stiffness.k_nm_per_rad", "missing (6 joint springs in N·m/rad)")
        k = r.numbers(js["k_nm_per_rad"], 6, "joint_stiffness.k_nm_per_rad", *STIFFNESS_RANGE)
        source = r.string(js.get("source", f"cell file {file}"), "joint_stiffness.source", max_len=500)
    elif robot.stiffness is None:
        raise r.fail(
            "joint_stiffness.k_nm_per_rad",
            f"robot {robot.name!r} has no joint stiffness data (user URDF): give 6 values in N·m/rad here",
        )
    else:
        k = robot.stiffness
        source = robot.stiffness_source

    # constraints
    cs = _table(r, data, "constraints")
    d = Constraints()

    def angle(key: str, default: float, hi: float, **open_ends: bool) -> float:
        """``constraints.<key>`` in degrees within [0, hi] -> rad (default given in rad)."""
        value = cs.get(key, np.rad2deg(default))
        return float(np.deg2rad(r.number(value, f"constraints.{key}", 0.0, hi, **open_ends)))

    constraints = Constraints(
        limit_margin=angle("limit_margin_deg", d.limit_margin, 30.0, hi_open=True),
        theta5_min=angle("theta5_min_deg", d.theta5_min, 90.0, hi_open=True),
        shoulder_min=r.number(
            cs.get("shoulder_min_mm", d.shoulder_min * 1000.0), "constraints.shoulder_min_mm", 0.0, 2000.0
        )
        / 1000.0,
        elbow_min=angle("elbow_min_deg", d.elbow_min, 90.0, hi_open=True),
        dgamma_max=angle("dgamma_max_deg", d.dgamma_max, 180.0, lo_open=True),
        joint_speed_fraction=r.number(
            cs.get("joint_speed_fraction", d.joint_speed_fraction),
            "constraints.joint_speed_fraction",
            0.0,
            1.0,
            lo_open=True,
        ),
        allow_branch_change=r.boolean(
            cs.get("allow_branch_change", d.allow_branch_change), "constraints.allow_branch_change"
        ),
    )
    half_travel = float(np.min(robot.q_max - robot.q_min)) / 2.0
    if constraints.limit_margin >= half_travel:
        raise r.fail(
            "constraints.limit_margin_deg",
            f"leaves no travel on some axis (half travel {np.rad2deg(half_travel):.1f}°)",
        )

    # stiffness index
    st = _table(r, data, "stiffness")
    di = IndexParams()
    index = r.choice(st.get("index", di.index), "stiffness.index", INDICES)
    rho = r.number(st.get("rho_mm", di.rho * 1000.0), "stiffness.rho_mm", 0.0, 2000.0, lo_open=True) / 1000.0
    direction = None
    if "direction" in st:
        direction = r.numbers(st["direction"], 3, "stiffness.direction", -DIRECTION_MAX, DIRECTION_MAX)
        norm = float(np.linalg.norm(direction))
        if norm < 1e-9:
            raise r.fail("stiffness.direction", "expected a non-zero direction in the tool frame")
        direction = direction / norm
    elif index == "direction":
        raise r.fail("stiffness.direction", "required for index 'direction' (3 numbers, tool frame)")
    force = None
    if "force_n" in st:
        force = r.numbers(st["force_n"], 3, "stiffness.force_n", -FORCE_MAX_N, FORCE_MAX_N)
        if float(np.linalg.norm(force)) < 1e-9:
            raise r.fail("stiffness.force_n", "expected a non-zero cutting force in N (tool frame)")
    elif index == "force":
        raise r.fail("stiffness.force_n", "required for index 'force' (3 numbers in N, tool frame)")
    nominal = r.number(
        st.get("nominal_force_n", di.nominal_force), "stiffness.nominal_force_n", 0.0, FORCE_MAX_N,
        lo_open=True,
    )
    index_params = IndexParams(index=index, rho=rho, direction=direction, force=force, nominal_force=nominal)

    # optimiser
    op = _table(r, data, "optimiser")
    objective = r.choice(op.get("objective", "sum"), "optimiser.objective", OBJECTIVES)
    step_deg = r.number(op.get("gamma_step_deg", 1.0), "optimiser.gamma_step_deg", GAMMA_STEP_MIN_DEG, 180.0)
    cells = 360.0 / step_deg
    if abs(cells - round(cells)) > 1e-6:
        raise r.fail(
            "optimiser.gamma_step_deg", f"expected a step that divides 360° evenly, got {step_deg:g}"
        )

    # motion
    mo = _table(r, data, "motion")
    dc = Cell.__dataclass_fields__
    rapid = (
        r.number(
            mo.get("rapid_speed_mm_s", dc["rapid_speed"].default * 1000.0),  # type: ignore[operator]
            "motion.rapid_speed_mm_s",
            0.0,
            10000.0,
            lo_open=True,
        )
        / 1000.0
    )
    ptp = r.number(
        mo.get("ptp_velocity_percent", dc["ptp_velocity_percent"].default),
        "motion.ptp_velocity_percent",
        0.0,
        100.0,
        lo_open=True,
    )
    apo = r.number(
        mo.get("approximation_mm", dc["approximation_mm"].default), "motion.approximation_mm", 0.0, 1000.0
    )
    krl_motion = r.choice(mo.get("krl_motion", "lin"), "motion.krl_motion", KRL_MOTIONS)
    spline_segments = r.integer(mo.get("spline_segments", dc["spline_segments"].default),
                                "motion.spline_segments", 1, SPLINE_SEGMENTS_MAX)
    confl = r.choice(mo.get("confl", "on"), "motion.confl", ("on", "off"))

    # clearance model, home and tool-change positions (postproc.robot.clearance)
    clearance = clearance_from_tables(
        r, _table(r, data, "clearance"), _table(r, data, "home"), _table(r, data, "tool_change"),
        robot.q_min, robot.q_max, robot.joint_names,
    )

    cell = Cell(
        robot=robot,
        flange_T_tcp=flange_T_tcp,
        base_T_wobj=base_T_wobj,
        world_T_base=world_T_base,
        stiffness=np.asarray(k, dtype=float),
        stiffness_source=source,
        source=file,
        tool_name=tool_name,
        tool_number=tool_number,
        base_number=base_number,
        constraints=constraints,
        stiffness_index=index_params,
        objective=objective,
        gamma_step=float(np.deg2rad(step_deg)),
        rapid_speed=rapid,
        ptp_velocity_percent=ptp,
        approximation_mm=apo,
        stiffness_override=override,
        tool_mass_kg=mass,
        tool_cog=(float(cog[0]), float(cog[1]), float(cog[2])),
        krl_motion=krl_motion,
        spline_segments=spline_segments,
        confl_on=confl == "on",
        collision=read_collision(r, data, folder),
        clearance=clearance,
        placement=read_placement(r, data),
    )
    _warn_about(cell, file)
    return cell


def _load_robot(r: Reader, ref: str, folder: Path | None) -> Robot:
    if ref in BUILTIN_ROBOTS:
        return load_robot(ref)
    path = Path(ref)
    if path.suffix.lower() not in (".toml", ".urdf"):
        raise r.fail(
            "robot",
            f"unknown robot {ref!r}: expected one of {', '.join(BUILTIN_ROBOTS)} or a .toml/.urdf path",
        )
    if not path.is_absolute() and folder is not None:
        path = folder / path
    if not path.is_file():
        raise r.fail("robot", f"robot file {str(path)!r} not found")
    try:
        return load_robot(path)
    except RobotModelError:
        raise
    except CellError as exc:
        raise r.fail("robot", str(exc)) from None


def tool_axis_collinearity(flange_T_tcp: NDArray[np.float64]) -> tuple[float, float]:
    """(angle between the tool axis and A6 in rad, distance of the tool tip from the A6 axis in m)."""
    z = flange_T_tcp[:3, 2]
    angle = float(np.arccos(min(1.0, abs(float(z[2])))))
    offset = float(np.hypot(flange_T_tcp[0, 3], flange_T_tcp[1, 3]))
    return angle, offset


def _warn_about(cell: Cell, file: str) -> None:
    angle, offset = tool_axis_collinearity(cell.flange_T_tcp)
    if angle < COLLINEAR_ANGLE and offset < COLLINEAR_OFFSET:
        warnings.warn(
            f"{file}: tool axis is collinear with A6 ({np.rad2deg(angle):.2f}° apart, tool tip "
            f"{offset * 1000:.1f} mm off the A6 axis): turning the tool about its axis only turns A6, "
            "so the stiffness cannot change with γ; only joint limits and smoothness decide",
            PostprocWarning,
            stacklevel=3,
        )
    if not cell.stiffness_override and cell.robot.stiffness_estimate:
        warnings.warn(
            f"{file}: joint stiffness of {cell.robot.name} is an estimate ({cell.robot.stiffness_source}); "
            "absolute stiffness and deflection figures are approximate, give measured values in "
            "[joint_stiffness]",
            PostprocWarning,
            stacklevel=3,
        )
    _warn_if_unverified(cell.robot, f"{file}: ")


def _warn_if_unverified(robot: Robot, where: str = "") -> None:
    """A robot data file marked ``verified = false`` (geometry not checked against the maker's
    specification or a controller) warns; a user's URDF is the user's own source and does not."""
    if robot.verified or robot.source.startswith("URDF "):
        return
    warnings.warn(
        f"{where}the geometry of {robot.name} is not verified against the manufacturer's "
        "specification or a controller (its data file does not say verified = true): check the "
        "programmed axis values against the robot before cutting",
        PostprocWarning,
        stacklevel=3,
    )


def with_robot(cell: Cell, robot: Robot) -> Cell:
    """The cell with another robot (``--robot``): the cell file's joint-stiffness override stays in
    force; otherwise the robot's own data, and a robot without any (user URDF) is refused."""
    if cell.stiffness_override:
        stiffness, source = cell.stiffness, cell.stiffness_source
    elif robot.stiffness is None:
        raise CellError(
            cell.source or "<cell>",
            "joint_stiffness.k_nm_per_rad",
            f"robot {robot.name!r} has no joint stiffness data (user URDF): give 6 values in N·m/rad "
            "in the cell file's [joint_stiffness]",
        )
    else:
        stiffness, source = robot.stiffness, robot.stiffness_source
    clearance = cell.clearance
    outside = [
        name
        for name, q in (("home", clearance.home), ("tool_change", clearance.tool_change))
        if q is not None and not np.all((q >= robot.q_min - 1e-9) & (q <= robot.q_max + 1e-9))
    ]
    if outside:
        # axis values of the cell's robot that the other robot cannot take: not a position of it
        clearance = dataclasses.replace(
            clearance,
            home=None if "home" in outside else clearance.home,
            tool_change=None if "tool_change" in outside else clearance.tool_change,
        )
        warnings.warn(
            f"the cell's [{'] and ['.join(outside)}] axis values are outside the ranges of {robot.name}: "
            "not used (the program then starts with a joint move from wherever the robot stands)",
            PostprocWarning,
            stacklevel=2,
        )
    new = dataclasses.replace(
        cell, robot=robot, stiffness=stiffness, stiffness_source=source, clearance=clearance
    )
    if not new.stiffness_override and robot.stiffness_estimate:
        warnings.warn(
            f"joint stiffness of {robot.name} is an estimate ({robot.stiffness_source})",
            PostprocWarning,
            stacklevel=2,
        )
    _warn_if_unverified(robot)
    return new
