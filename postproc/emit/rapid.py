"""ABB RAPID for IRC5/OmniCore: one module ``NAME.mod``, or a main module and part modules, by the
skeleton (``postproc.emit.skeleton``).

- Data named after the program, so that they cannot clash with a task's own data (a global
  ``spindle`` or ``wobj1`` elsewhere in the task would make the program fail to link):
  ``tooldata NAME_tool`` from the cell's ``flange_T_tcp``; one ``wobjdata NAME_wobj<n>`` per
  operation, n = the cell's ``base_number`` + operation index, with ``uframe`` =
  ``world_T_base · base_T_mcs`` (relative to the world frame; ``world_T_base`` is the cell's
  ``[robot_base]``, which must equal the controller's base frame, identity when not given) and an
  identity ``oframe``, so the robtargets are the CL file's own coordinates. ``NAME`` is the program
  name cut to ``DATA_STEM_MAX`` characters.
- ``speeddata NAME_v<k>`` per distinct feed (``[v_tcp mm/s, v_ori °/s, 5000, 1000]``), a
  ``zonedata NAME_zCut`` from the cell's approximation radius, ``fine`` where the move must end
  exactly (``Motion.exact``: the reader's exact stops of drilling cycles, the last motion); a dwell
  is ``WaitTime \\InPos, t`` after its fine point.
- Joint moves: ``MoveAbsJ`` with the planned axis values (a CL motion the plan programs as a joint
  move, and the joint moves of ``Plan.transitions``, at the rapid speed, ``fine``); every other CL
  motion, rapids included, and the linear moves of the transitions: ``MoveL`` with inline
  robtargets: position in mm, quaternion scalar first and normalised, confdata
  ``[cf1, cf4, cf6, cfx]`` from the planned axis values (``postproc.robot.config.abb_confdata``),
  ``fine`` before a transition and in it, with ``ConfL\\On`` (default: the controller stops where
  it cannot keep the planned configuration) or ``ConfL\\Off`` (option ``confl``, else the cell's
  ``[motion] confl = "off"``), both said in the header.
- A program longer than ``max_lines`` becomes a main module ``NAME.mod`` that holds the data and
  loads the part modules ``NAME/NAME_M01.mod``… from the program folder ``HOME:/NAME/`` one after
  the other while it runs (``Load \\Dynamic`` for the first, ``StartLoad``/``WaitLoad`` for the next
  one while the current part runs, then ``UnLoad``), calling each part's procedure ``NAME_P01``…
  late-bound (``%"NAME_P01"%``): the main module links without the parts, and at most two parts
  are in the program memory at a time.
- Names: RAPID identifiers, at most 32 characters. Comments start with ``!``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.cl.toolpath import RAPID_KINDS
from postproc.emit import program
from postproc.emit.common import frame_xyz
from postproc.emit.records import AddedMove, Motion, OperationFrame, PartName, Unit, context, extend
from postproc.emit.rotations import quaternion
from postproc.emit.skeleton import ProgramTarget
from postproc.emit.targets import Option, RenderContext
from postproc.emit.text import comment_text, identifier
from postproc.optimise.plan import Plan

RAPID_NAME_MAX = 32
RAPID_RESERVED = frozenset(
    """ALIAS AND BACKWARD CASE CONNECT CONST DEFAULT DIV DO ELSE ELSEIF ENDFOR ENDFUNC ENDIF
    ENDMODULE ENDPROC ENDRECORD ENDTEST ENDTRAP ENDWHILE ERROR EXIT FALSE FOR FROM FUNC GOTO IF
    INOUT LOCAL MOD MODULE NOSTEPIN NOT NOVIEW OR PERS PROC RAISE READONLY RECORD RETRY RETURN STEP
    SYSMODULE TASK TEST THEN TO TRAP TRUE TRYNEXT UNDO VAR VIEWONLY WHILE WITH XOR MAIN""".split()
)
#: Characters that may not appear in RAPID comment text: quotes and backslashes (string syntax).
RAPID_FORBIDDEN = '"\\'
#: Largest TCP speed of RAPID's speeddata (v7000), m/s.
RAPID_V_TCP_MAX = 7.0
#: Orientation speed of the speeddata, °/s (the value of ABB's predefined v-speeds).
V_ORI = 500.0
#: Longest program-name stem of the data names (``NAME_wobj999`` stays within 32 characters).
DATA_STEM_MAX = 24
#: The controller folder the part modules of a split program are loaded from (``HOME:/NAME/``).
PART_DIR = "HOME:/{name}/"


def rapid_name(text: str, max_len: int = RAPID_NAME_MAX) -> str:
    """A RAPID identifier for ``text``."""
    return identifier(text, max_len=max_len, reserved=RAPID_RESERVED, prefix="m", default="postproc")


@dataclass(frozen=True)
class Pose:
    """A RAPID pose: position m, quaternion ``q`` scalar first (``rotations.quaternion``)."""

    x: float
    y: float
    z: float
    q: tuple[float, ...]


def _pose(T: NDArray[np.float64]) -> Pose:
    return Pose(**frame_xyz(T), q=tuple(quaternion(T[:3, :3]).tolist()))


@dataclass(frozen=True)
class RapidMotion(Motion):
    """A CL motion in RAPID: quaternion ``quat``, confdata ``conf`` [cf1, cf4, cf6, cfx], the names
    of its speeddata and wobjdata."""

    quat: tuple[float, ...]
    conf: tuple[int, ...]
    speed: str
    wobj: str


@dataclass(frozen=True, eq=False)
class RapidAddedMove(AddedMove):
    quat: tuple[float, ...]
    conf: tuple[int, ...]
    speed: str
    wobj: str


@dataclass(frozen=True)
class SpeedData:
    name: str
    v: float  # m/s
    v_ori: float  # deg/s


@dataclass(frozen=True)
class RapidTool:
    var: str
    name: str
    number: int
    frame: Pose
    mass: float  # kg (1 kg at the flange when the cell gives none: ``placeholder``)
    cog: tuple[float, ...]  # m, flange frame
    placeholder: bool


@dataclass(frozen=True)
class Zone:
    name: str
    r: float  # m
    r_ori: float  # m
    zone_ori_deg: float


@dataclass(frozen=True)
class ConfigurationCheck:
    on: bool  # ConfL\On
    header: tuple[str, ...]


@dataclass(frozen=True)
class LoadStep:
    """One statement of a split main module's part loading (:func:`load_sequence`)."""

    op: str  # "load" | "startload" | "waitload" | "call" | "unload"
    file: str
    session: int
    proc: str


@dataclass(frozen=True)
class RapidData:
    """What every module of the program sees (template variables)."""

    stem: str  # the program name cut to DATA_STEM_MAX: the data names' stem
    tool: RapidTool
    zone: Zone
    speeddata: tuple[SpeedData, ...]  # one per distinct path speed, in order of first use
    speed_names: dict[float, str]  # path speed m/s -> speeddata name
    rapid_speed: SpeedData
    confl: ConfigurationCheck


class RapidTarget(ProgramTarget):
    name = "rapid"
    vendor = "abb"
    description = "ABB RAPID for IRC5/OmniCore (.mod)"
    suffixes = (".mod",)
    newline = "\r\n"
    encoding = "latin-1"
    max_lines = 5000
    title = "ABB RAPID (IRC5/OmniCore)"
    forbidden = RAPID_FORBIDDEN
    speed_limit = RAPID_V_TCP_MAX
    controller = "RAPID"
    options = (
        Option("confl", "ConfL\\On (the controller stops where a MoveL cannot keep the planned "
               "configuration) or \\Off; default: the cell's [motion] confl", choices=("on", "off")),
    )

    def program_name(self, requested: str) -> str:
        return rapid_name(requested)

    def setup(self, plan: Plan, ctx: RenderContext, name: str) -> RapidData:
        cell = plan.cell
        stem = name[:DATA_STEM_MAX].rstrip("_")
        speeds = program.path_speeds(plan).tolist()
        linear = ~plan.joint_moves() & ~np.isin(plan.toolpath.kind, sorted(RAPID_KINDS))
        names: dict[float, str] = {}  # speeddata per distinct path speed, in order of first use
        for j in np.flatnonzero(linear).tolist():
            names.setdefault(speeds[j], f"{stem}_v{len(names) + 1}")
        mass = float(cell.tool_mass_kg)
        if mass <= 0.0:
            ctx.warn(
                "the cell gives no tool mass: tooldata gets 1 kg at the flange as a placeholder; "
                "set the spindle's load (or run LoadIdentify) before running the program"
            )
        r = float(cell.approximation_mm) / 1000.0  # m
        return RapidData(
            stem=stem,
            tool=RapidTool(
                f"{stem}_tool", comment_text(cell.tool_name, forbidden=RAPID_FORBIDDEN, max_len=40),
                cell.tool_number, _pose(cell.flange_T_tcp), mass if mass > 0.0 else 1.0,
                tuple(float(v) for v in cell.tool_cog), mass <= 0.0),
            zone=Zone(f"{stem}_zCut", r, 1.5 * r, 0.15 * r * 1000.0),
            speeddata=tuple(SpeedData(n, v, V_ORI) for v, n in names.items()),
            speed_names=names,
            rapid_speed=SpeedData(f"{stem}_vRapid", float(cell.rapid_speed), V_ORI),
            confl=configuration_check(plan, ctx),
        )

    def header(self, plan: Plan, data: RapidData) -> Sequence[str]:
        return data.confl.header

    def _wobj(self, plan: Plan, data: RapidData, op: int) -> str:
        return f"{data.stem}_wobj{plan.cell.base_number + op - 1}"

    def motions(self, plan: Plan, base: list[Motion], data: RapidData) -> list[RapidMotion]:
        from postproc.robot.config import abb_confdata

        quats = quaternion(plan.mcs_R_tcp).tolist()  # (N, 4)
        conf = np.asarray(abb_confdata(plan.cell.robot, plan.q), dtype=np.int64).tolist()  # (N, 4)
        speeds = program.path_speeds(plan).tolist()
        by_rapid = (plan.joint_moves() | np.isin(plan.toolpath.kind, sorted(RAPID_KINDS))).tolist()
        return [
            extend(RapidMotion, m, quat=tuple(quats[j]), conf=tuple(conf[j]),
                   speed=data.rapid_speed.name if by_rapid[j] else data.speed_names[speeds[j]],
                   wobj=self._wobj(plan, data, m.op))
            for j, m in enumerate(base)
        ]

    def operations(self, plan: Plan, base: list[OperationFrame], data: RapidData) -> list[OperationFrame]:
        return [OperationFrame(op.number, op.name, op.tool, self._wobj(plan, data, op.number),
                               _pose(op.frame)) for op in base]

    def added_moves(self, plan: Plan, base: list[AddedMove], data: RapidData) -> list[RapidAddedMove]:
        from postproc.robot.config import abb_confdata

        out = []
        for mv in base:
            conf = np.asarray(abb_confdata(plan.cell.robot, np.asarray(mv.q)[None]))[0]
            out.append(extend(RapidAddedMove, mv, quat=tuple(quaternion(mv.R).tolist()),
                              conf=tuple(int(v) for v in conf), speed=data.rapid_speed.name,
                              wobj=self._wobj(plan, data, mv.op)))
        return out

    def part_names(self, name: str, count: int, data: RapidData) -> list[PartName]:
        width = max(2, len(str(count)))
        return [PartName(f"{data.stem}_M{i + 1:0{width}d}", f"{data.stem}_P{i + 1:0{width}d}")
                for i in range(count)]

    def files(self, unit: Unit, data: RapidData, ctx: RenderContext) -> dict[str, str]:
        split_main = unit.main and bool(unit.calls)
        variables = context(
            data, unit,
            loading=load_sequence([p.name for p in unit.calls], [p.proc for p in unit.calls]),
            part_dir=PART_DIR.format(name=unit.program) if split_main else None,
        )
        path = f"{unit.name}.mod" if unit.main else f"{unit.program}/{unit.name}.mod"
        return {path: ctx.render("module.j2", variables)}


def load_sequence(modules: list[str], procs: list[str]) -> list[LoadStep]:
    """The main module's statements that run the parts in order, as steps for the template.

    Part 1 is loaded (``load``) before it runs; while part k runs, part k+1 is already being loaded
    (``startload`` into the other of two load sessions, ``waitload`` before it is called); after
    part k returns it is unloaded (``unload``). Calls are late-bound (``call``): the main module
    links without the parts. Files are ``NAME_M01.mod``, sessions 1 | 2, procedures ``NAME_P01``.
    """
    steps: list[LoadStep] = []
    n = len(modules)
    for k in range(n):
        file = f"{modules[k]}.mod"
        session = 1 + k % 2
        steps.append(LoadStep("load" if k == 0 else "waitload", file, session, procs[k]))
        if k + 1 < n:
            steps.append(LoadStep("startload", f"{modules[k + 1]}.mod", 1 + (k + 1) % 2, procs[k + 1]))
        steps.append(LoadStep("call", file, session, procs[k]))
        steps.append(LoadStep("unload", file, session, procs[k]))
    return steps


def configuration_check(plan: Plan, ctx: RenderContext) -> ConfigurationCheck:
    """``ConfL\\On`` or ``\\Off`` (option ``confl``, else the cell's ``[motion] confl``) with the
    header lines and warnings that say what it does on this robot."""
    robot = plan.cell.robot
    given = ctx.options.get("confl")
    on = plan.cell.confl_on if given is None else given == "on"
    source = 'cell [motion] confl = "off"' if given is None else 'option confl = "off"'
    unverified = not robot.verified and not robot.source.startswith("URDF ")
    header = []
    if on:
        header.append("ConfL On: the controller checks the confdata of every MoveL and stops the")
        header.append("program where the robot cannot reach a target in the planned configuration")
        if unverified:
            header.append(f"geometry of {robot.name} NOT verified: if it differs from the real robot,")
            header.append("the controller stops at the first MoveL whose configuration does not match")
            ctx.warn(
                f"RAPID: the geometry of {robot.name} is not verified, and ConfL\\On makes the "
                "controller stop the program at the first MoveL whose configuration it cannot reach "
                "as planned; run it in RobotStudio or at reduced speed first, or set [motion] "
                'confl = "off" in the cell (see its own warning)'
            )
    else:
        header.append(f"ConfL Off ({'cell' if given is None else 'option'}): the controller does NOT "
                      "check the MoveL configurations; it")
        header.append("keeps the one it has, set by the MoveAbsJ at each segment start")
        ctx.warn(
            f"RAPID: ConfL\\Off ({source}): the controller no longer checks the "
            "configuration of the MoveL targets and moves each in the configuration nearest the "
            "current one; a wrong configuration (a wrist or elbow flip in the cut) is then not "
            "stopped, so check the program in simulation before cutting"
        )
    return ConfigurationCheck(on, tuple(header))
