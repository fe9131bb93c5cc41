"""KUKA KRL for KRC4: ``NAME.src`` + ``NAME.dat`` (and numbered parts when split), by the skeleton.

- ``$TOOL`` = the cell's ``flange_T_tcp``; ``$BASE`` = ``world_T_base · base_T_mcs`` of each
  operation, so the LIN positions are the CL file's own coordinates (frames declared in the
  ``.dat``, relative to ``$WORLD``; ``world_T_base`` is the cell's ``[robot_base]``, which must
  equal the controller's ``$ROBROOT``, identity when not given).
- Every joint move is a ``PTP`` with exact axis values (LIN ignores S and T, so the configuration is
  fixed by the PTPs and kept along the linear moves): a CL motion programmed as a joint move
  (``Plan.joint_moves``) goes to a named ``E6AXIS`` of the ``.dat``, which also holds its Cartesian
  equivalent as an ``E6POS`` with Status and Turn (``postproc.robot.config.kuka_status_turn``), for
  re-teaching; the moves of ``Plan.transitions`` (start, reorientation, tool change, end) are
  inline ``PTP {A1 ..}`` and ``LIN {X ..}`` at the rapid speed, each with a comment saying why.
- CL motions, rapids included (option ``krl_motion`` "lin", the default): ``LIN {X,Y,Z,A,B,C}
  C_DIS`` with A, B, C intrinsic Z-Y′-X″; no ``C_DIS`` where the move must end exactly
  (``Motion.exact``: the reader's exact stops of drilling cycles, the last motion, before a
  transition); a dwell is ``WAIT SEC t`` after its exact stop (an advance-run stop). ``krl_motion``
  "spline" (KSS 8.3+): the path moves in ``SPLINE … ENDSPLINE`` blocks of ``SPL``/``SLIN`` segments
  (``postproc.emit.krl_spline``, option ``spline_segments``). ``$VEL.CP`` (m/s) whenever the speed
  changes, ``$APO.CDIS`` from the cell; PTPs at the cell's PTP speed.
- Every file (the main program and each part) starts with the INI fold (``BAS (#INITMOV,0 )``), so
  a part can also be selected and started alone, and sets ``$ADVANCE`` (``KRL_ADVANCE``): the
  advance run looks that many motions ahead, which approximation needs.
- Names follow KRL's rules: at most 24 characters, a letter first, then ``[A-Za-z0-9_]``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.emit import krl_spline, program
from postproc.emit.common import frame_xyz
from postproc.emit.records import (
    AddedMove,
    CLEvent,
    Motion,
    OperationFrame,
    PartName,
    Unit,
    context,
    extend,
)
from postproc.emit.rotations import kuka_abc
from postproc.emit.skeleton import ProgramTarget
from postproc.emit.targets import Option, RenderContext
from postproc.emit.text import comment_text, identifier
from postproc.errors import TargetError
from postproc.optimise.plan import Plan

KRL_NAME_MAX = 24
#: KRL keywords a program name must not be (compared case-insensitively).
KRL_RESERVED = frozenset(
    """AND ANIN ANOUT AXIS B_AND B_EXOR B_NOT B_OR BOOL BRAKE CASE CAST_FROM CAST_TO CHAR CIRC
    CIRC_REL CONST CONTINUE DECL DEF DEFAULT DEFDAT DEFFCT DELAY DIGIN DISTANCE DO E6AXIS E6POS
    ELSE END ENDDAT ENDFCT ENDFOR ENDIF ENDLOOP ENDSWITCH ENDWHILE ENUM EXIT EXOR EXT EXTFCT FALSE
    FOR FRAME GLOBAL GOTO HALT IF IMPORT INT INTERRUPT IS LIN LIN_REL LOOP MAXIMUM MINIMUM NOT
    OR POS PRIO PTP PTP_REL PUBLIC REAL REPEAT RESUME RETURN SEC SIGNAL STRUC SWITCH THEN TO
    TRIGGER TRUE UNTIL WAIT WHEN WHILE SPLINE ENDSPLINE SPL SLIN SCIRC SPTP""".split()
)
#: Largest $VEL.CP a KRC4 accepts by default ($VEL_MA.CP), m/s.
KRL_VEL_CP_MAX = 2.0
KRL_FORBIDDEN = ";"  # a ';FOLD' / ';ENDFOLD' inside a comment would confuse the editor's folds
#: $ADVANCE of every program and part: motions the advance run reads ahead (KUKA's default 3;
#: approximation needs at least 1, and a spline block counts as one motion).
KRL_ADVANCE = 3
MOTIONS = ("lin", "spline")


def krl_name(text: str, max_len: int = KRL_NAME_MAX) -> str:
    """A KRL program/module name for ``text``."""
    return identifier(text, max_len=max_len, reserved=KRL_RESERVED, prefix="P", default="POSTPROC")


@dataclass(frozen=True)
class Frame:
    """A KRL ``FRAME``: position m, A, B, C rad (``rotations.kuka_abc``)."""

    x: float
    y: float
    z: float
    a: float
    b: float
    c: float


def _frame(T: NDArray[np.float64]) -> Frame:
    abc = kuka_abc(T[:3, :3])
    return Frame(**frame_xyz(T), a=float(abc[0]), b=float(abc[1]), c=float(abc[2]))


@dataclass(frozen=True)
class KrlMotion(Motion):
    """A CL motion in KRL: its orientation ``a, b, c`` rad; ``spline`` ``"SPL"`` | ``"SLIN"`` in a
    spline block, ``""`` for LIN / PTP; ``continues`` a path move follows right after it; a joint
    move's ``point`` (E6AXIS) and ``pose`` (E6POS) names in the .dat with its Status and Turn."""

    a: float
    b: float
    c: float
    spline: str
    continues: bool
    point: str = ""
    pose: str = ""
    status: int = 0
    turn: int = 0
    status_text: str = ""
    turn_text: str = ""


@dataclass(frozen=True, eq=False)
class KrlAddedMove(AddedMove):
    a: float
    b: float
    c: float


@dataclass(frozen=True)
class KrlTool:
    var: str
    name: str
    number: int
    frame: Frame


@dataclass(frozen=True)
class KrlLoad:
    var: str
    mass: float  # kg; 0: the cell gives none, $LOAD is not set
    cog: Frame  # centre of gravity in the flange frame


@dataclass(frozen=True)
class KrlData:
    """What every KRL file of the program sees (template variables)."""

    tool: KrlTool
    load: KrlLoad
    apo_mm: float
    ptp_percent: float
    advance: int
    spline: bool  # path moves in SPLINE blocks
    max_segments: int  # most segments in one block


class KrlTarget(ProgramTarget):
    name = "krl"
    vendor = "kuka"
    description = "KUKA KRL for KRC4 (.src + .dat)"
    suffixes = (".src", ".dat")
    newline = "\r\n"
    encoding = "cp1252"
    max_lines = 1400
    title = "KUKA KRL (KRC4)"
    forbidden = KRL_FORBIDDEN
    speed_limit = KRL_VEL_CP_MAX
    controller = "KRC4"
    options = (
        Option("krl_motion", "path moves as LIN ... C_DIS, or in SPLINE blocks of SPL/SLIN (KSS 8.3 "
               "or newer); default: the cell's [motion] krl_motion", choices=MOTIONS, flag="--krl-motion"),
        Option("spline_segments", "most segments in one SPLINE block; default: the cell's [motion] "
               "spline_segments", low=1, high=krl_spline.MAX_SEGMENTS_LIMIT),
    )

    def program_name(self, requested: str) -> str:
        return krl_name(requested)

    def setup(self, plan: Plan, ctx: RenderContext, name: str) -> KrlData:
        cell = plan.cell
        motion_type = str(ctx.options.get("krl_motion", cell.krl_motion))
        max_segments = int(ctx.options.get("spline_segments", cell.spline_segments))
        mass = float(cell.tool_mass_kg)
        if mass <= 0.0:
            ctx.warn("the cell gives no tool mass: $LOAD is not set, the controller's load data stays "
                     "in force; give [tool] mass_kg and cog_mm in the cell file")
        x, y, z = (float(v) for v in cell.tool_cog)
        cog = Frame(x=x, y=y, z=z, a=0.0, b=0.0, c=0.0)
        return KrlData(
            tool=KrlTool("PP_TOOL", comment_text(cell.tool_name, forbidden=KRL_FORBIDDEN, max_len=40),
                         cell.tool_number, _frame(cell.flange_T_tcp)),
            load=KrlLoad("PP_LOAD", mass, cog),
            apo_mm=cell.approximation_mm,
            ptp_percent=cell.ptp_velocity_percent,
            advance=KRL_ADVANCE,
            spline=motion_type == "spline",
            max_segments=max_segments,
        )

    def header(self, plan: Plan, data: KrlData) -> Sequence[str]:
        if not data.spline:
            return ()
        return (f"path moves: SPLINE blocks of SPL/SLIN (KSS 8.3 or newer), at most "
                f"{data.max_segments} segments each",)

    def motions(self, plan: Plan, base: list[Motion], data: KrlData) -> list[KrlMotion]:
        from postproc.robot.config import kuka_status_string, kuka_status_turn, kuka_turn_string

        start_idx = np.flatnonzero(plan.joint_moves())
        status, turn = kuka_status_turn(plan.cell.robot, plan.q[start_idx])
        if np.any(np.asarray(status) < 0) or np.any(np.asarray(turn) < 0):
            raise TargetError("Status/Turn undefined for a segment start (axis values not finite)")
        st = {int(j): (int(s), int(t)) for j, s, t in zip(start_idx, status, turn, strict=True)}
        abc = kuka_abc(plan.mcs_R_tcp).tolist()  # (N, 3) rad
        n = len(base)
        kinds = krl_spline.segment_kinds(plan, program.exact_stops(plan)) if data.spline else [""] * n
        goes_on = krl_spline.continues(plan).tolist()
        out = []
        for j, m in enumerate(base):
            extra: dict[str, Any] = {"a": abc[j][0], "b": abc[j][1], "c": abc[j][2], "spline": kinds[j],
                                     "continues": goes_on[j]}
            if m.start:
                s, t = st[j]
                extra.update(point=f"XS{m.segment}", pose=f"PS{m.segment}", status=s, turn=t,
                             status_text=kuka_status_string(s), turn_text=kuka_turn_string(t))
            out.append(extend(KrlMotion, m, **extra))
        return out

    def operations(self, plan: Plan, base: list[OperationFrame], data: KrlData) -> list[OperationFrame]:
        return [dataclasses.replace(op, var=f"PP_BASE{op.number}", frame=_frame(op.frame)) for op in base]

    def added_moves(self, plan: Plan, base: list[AddedMove], data: KrlData) -> list[KrlAddedMove]:
        abc = [[float(v) for v in kuka_abc(mv.R)] for mv in base]
        return [extend(KrlAddedMove, mv, a=a, b=b, c=c) for mv, (a, b, c) in zip(base, abc, strict=True)]

    def weights(self, plan: Plan, base: NDArray[np.int64], events: Sequence[Sequence[CLEvent]],
                speeds: NDArray[np.float64], data: KrlData) -> NDArray[np.int64]:
        if not data.spline:
            return base
        blocks = krl_spline.block_starts(plan, program.exact_stops(plan), events, speeds, data.max_segments)
        return base + 2 * blocks  # a block opens and closes: two lines

    def part_reserve(self, data: KrlData) -> int:
        return 2 if data.spline else 0  # a part may open one more block at its start

    def arrange(self, steps: list[Any], data: KrlData) -> list[Any]:
        return krl_spline.group_blocks(steps, data.max_segments) if data.spline else steps

    def part_names(self, name: str, count: int, data: KrlData) -> list[PartName]:
        width = max(2, len(str(count)))
        stem = name[: KRL_NAME_MAX - 2 - width]
        return [PartName(f"{stem}_P{i + 1:0{width}d}", f"{stem}_P{i + 1:0{width}d}") for i in range(count)]

    def files(self, unit: Unit, data: KrlData, ctx: RenderContext) -> dict[str, str]:
        variables = context(data, unit, calls=[p.proc for p in unit.calls])
        return {f"{unit.name}.src": ctx.render("src.j2", variables),
                f"{unit.name}.dat": ctx.render("dat.j2", variables)}
