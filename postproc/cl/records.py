"""Handlers of the non-motion CL records: operations, tools, frames, spindle, coolant, units, text.

Each is ``(Modal, Record, Sink) -> Modal`` (see :mod:`postproc.cl.modal`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from postproc.cl import geometry
from postproc.cl.grammar import Param, Record
from postproc.cl.modal import INCH, MM, Z_AXIS, Cutcom, Modal
from postproc.cl.motion import close_if_started, numbers, unit_axis, words
from postproc.cl.sink import Sink, fmt
from postproc.cl.toolpath import Operation
from postproc.cl.words import MACHINE_WORDS


def r_tool_path(m: Modal, rec: Record, out: Sink) -> Modal:
    if m.in_path and m.op >= 0:
        out.warn(rec.line, f"TOOL PATH starts before END-OF-PATH of {out.op(m.op).name!r}")
    # NX: TOOL PATH/name,TOOL,tool name; both are free text (NX allows '/', '.', ';', blanks and
    # letters of any script in names), so the record is a free-text record split at its commas
    p = [v.strip() for v in (rec.free_text or "").split(",")] if rec.free_text else []
    name = p[0] if p and p[0] else f"OP{out.n_ops + 1}"
    tool = ""
    up = [s.upper() for s in p]
    if "TOOL" in up[1:]:
        k = up.index("TOOL", 1)
        tool = ",".join(p[k + 1 :])
    op = out.open_op(Operation(name, tool, m.mcs.copy(), rec.line, m.tool_number))
    out.event("operation", rec, {"op": op, "end": False, "name": name, "tool": tool})
    return m.updated(
        seen_tool_path=True,
        in_path=True,
        tool_name=tool,
        op=op,
        op_closed=False,
        op_implicit=False,
        path_name=name,
        path_parts=1,
    )


def r_end_of_path(m: Modal, rec: Record, out: Sink) -> Modal:
    if m.arc is not None:
        raise out.error(m.arc.line, f"{m.arc.record} has no end point GOTO before END-OF-PATH")
    if not m.in_path:
        out.warn(rec.line, "END-OF-PATH without TOOL PATH")
    out.event("operation", rec, {"op": out.n_ops - 1, "end": True})
    return m.updated(in_path=False)


def r_tool_data(m: Modal, rec: Record, out: Sink) -> Modal:
    w = [p for p in rec.params if isinstance(p, str)]
    nums = [float(p) for p in rec.params if isinstance(p, float)]
    if rec.major == "TLDATA":
        if not w or not isinstance(rec.params[0], str):
            raise out.error(rec.line, "TLDATA needs a tool type first (TLDATA/MILL,...)")
        ttype = w[0].upper()
        if ttype in _LATHE_TOOLS:
            raise out.error(
                rec.line, f"TLDATA/{ttype} is a lathe tool: turning operations are not robot milling"
            )
        if ttype == "MILL" and not 5 <= len(nums) <= 10:
            raise out.error(rec.line, f"TLDATA/MILL needs 5 to 10 values, found {len(nums)}")
    else:
        ttype = "CUTTER"
        if not nums:
            raise out.error(rec.line, "CUTTER needs at least the tool diameter")
    if not all(math.isfinite(v) for v in nums):
        raise out.error(rec.line, f"{rec.major} has a value that is not a finite number")
    mm = m.scale / MM
    out.event("tool_data", rec, {"type": ttype, "values": [v * mm for v in nums]})
    return m


#: NX TLDATA tool types of turning.
_LATHE_TOOLS = frozenset({"TURN", "GROOVE", "THREAD", "FORM"})


def _with_mcs(m: Modal, out: Sink, T: NDArray[np.float64]) -> Modal:
    """A new MCS: it becomes the current operation's if that has no motion yet; a different MCS
    after the first motion closes the operation (the next motion opens a part of it)."""
    if m.op >= 0 and out.op_motions(m.op) == 0 and not m.op_closed:
        out.amend_op(m.op, wobj_T_mcs=T.copy())
    elif m.op >= 0 and not np.allclose(out.op(m.op).wobj_T_mcs, T, rtol=0, atol=1e-12):
        m = close_if_started(m, out)
    return m.updated(mcs=T)


def _shifted(frame: NDArray[np.float64], shift: tuple[float, float, float]) -> NDArray[np.float64]:
    if shift == (0.0, 0.0, 0.0):
        return frame
    T = frame.copy()
    T[:3, 3] += frame[:3, :3] @ np.array(shift)
    return T


def r_msys(m: Modal, rec: Record, out: Sink) -> Modal:
    vals = numbers(out, rec, 9, 9)
    try:
        T = geometry.msys_frame(vals, m.scale)
    except ValueError as err:
        raise out.error(rec.line, str(err)) from None
    out.event("passthrough", rec, {"record": "MSYS"})
    return _with_mcs(m, out, _shifted(T, m.shift)).updated(frame=T)


def r_csys(m: Modal, rec: Record, out: Sink) -> Modal:
    vals = numbers(out, rec, 12, 12)
    try:
        T = geometry.csys_frame(vals, m.scale)
    except ValueError as err:
        raise out.error(rec.line, str(err)) from None
    out.event("passthrough", rec, {"record": "CSYS"})
    return _with_mcs(m, out, _shifted(T, m.shift)).updated(frame=T)


def r_trans(m: Modal, rec: Record, out: Sink) -> Modal:
    """TRANS/dx,dy,dz (Pro/E, with a subroutine call): the points that follow are shifted by the
    vector (in the current MCS) until TRANS/0,0,0. Folded into the operation's frame, so arcs,
    cycles and NURBS shift with it (a new frame after the first motion starts an operation part)."""
    x, y, z = numbers(out, rec, 3, 3)
    s = m.scale
    shift = (x * s, y * s, z * s)
    out.event("passthrough", rec, {"record": "TRANS", "shift_mm": [x * s / MM, y * s / MM, z * s / MM]})
    return _with_mcs(m, out, _shifted(m.frame, shift)).updated(shift=shift)


def r_rotabl(m: Modal, rec: Record, out: Sink) -> Modal:
    """ROTABL/angle,... turns the machine's rotary table: refused unless the angle is 0."""
    nums = [p for p in rec.params if isinstance(p, float)]
    if not nums or any(v != 0.0 for v in nums[:1]):
        raise out.error(
            rec.line,
            "ROTABL turns the machine's rotary table; the motions that follow are in the turned table's "
            "frame, and the robot cell has no rotary table; refused (post the file in the part frame)",
        )
    out.not_acted("ROTABL", rec.line, "a rotary table move to 0°, no turn")
    out.event("passthrough", rec, {"record": "ROTABL"})
    return m


def _tool_number(out: Sink, rec: Record, value: Param) -> int:
    if not isinstance(value, float) or not (0 <= value <= 1e9) or value != int(value):
        raise out.error(rec.line, f"tool number {fmt(value)!r} is not a whole number ≥ 0")
    return int(value)


def _tool_change(m: Modal, rec: Record, out: Sink, params: Sequence[Param]) -> Modal:
    if not params:
        raise out.error(rec.line, f"{rec.major} needs a tool number")
    n = _tool_number(out, rec, params[0])
    adjust = None
    up = [fmt(p).upper() for p in params]
    if "ADJUST" in up:
        k = up.index("ADJUST")
        if k + 1 >= len(params):
            raise out.error(rec.line, "ADJUST needs a number")
        adjust = _tool_number(out, rec, params[k + 1])
    if out.op_motions(m.op) > 0 and n != m.tool_number:
        m = close_if_started(m, out)
    if m.op >= 0 and out.op_motions(m.op) == 0 and not m.op_closed:
        op = out.op(m.op)
        out.amend_op(m.op, tool_number=n, tool=op.tool or f"T{n}")
    out.event("tool_change", rec, {"tool": n, "adjust": adjust})
    return m.updated(tool_number=n)


def r_load(m: Modal, rec: Record, out: Sink) -> Modal:
    if not rec.params or fmt(rec.params[0]).upper() != "TOOL":
        raise out.error(rec.line, "LOAD needs TOOL: LOAD/TOOL,n[,ADJUST,m]")
    return _tool_change(m, rec, out, rec.params[1:])


def r_loadtl(m: Modal, rec: Record, out: Sink) -> Modal:
    return _tool_change(m, rec, out, rec.params)


def r_select(m: Modal, rec: Record, out: Sink) -> Modal:
    # a pre-selection for the tool changer: no tool is changed here, so no segment break
    if len(rec.params) < 2 or fmt(rec.params[0]).upper() != "TOOL":
        raise out.error(rec.line, "SELECT needs TOOL: SELECT/TOOL,n")
    n = _tool_number(out, rec, rec.params[1])
    out.event("passthrough", rec, {"record": "SELECT", "tool": n, "preselect": True})
    return m


_SPINDL_WORDS = ("RPM", "CLW", "CCLW", "ON", "OFF", "SFM", "SMM", "MAXRPM", "RANGE")


def r_spindl(m: Modal, rec: Record, out: Sink) -> Modal:
    w = words(rec)
    nums = [float(p) for p in rec.params if isinstance(p, float)]
    direction = next((x for x in w if x in ("CLW", "CCLW")), None)
    on = "OFF" not in w
    rpm: float | None = None
    unknown = [x for x in w if x not in _SPINDL_WORDS]
    if unknown:
        # the spindle speed does not move the robot; a word we cannot read leaves it unknown
        out.warn(
            rec.line,
            f"SPINDL word {unknown[0]!r} is not a speed, a direction or a mode: the record is kept as a "
            "comment and the spindle speed is unknown from here (feeds per revolution need a new SPINDL)",
        )
        out.event("spindle", rec, {"rpm": None, "direction": direction, "on": on, "unread": True})
        return m.updated(spindle_rpm=None)
    if nums and "SFM" not in w and "SMM" not in w:
        rpm = nums[0]
        if not (math.isfinite(rpm) and rpm >= 0):
            raise out.error(rec.line, f"spindle speed {rpm:g} must be a number ≥ 0")
    out.event("spindle", rec, {"rpm": rpm, "direction": direction, "on": on})
    if not on:
        return m.updated(spindle_rpm=None)
    if rpm is not None:
        return m.updated(spindle_rpm=rpm)
    return m


def r_coolnt(m: Modal, rec: Record, out: Sink) -> Modal:
    mode = ",".join(fmt(p).upper() for p in rec.params) or "ON"
    out.event("coolant", rec, {"mode": mode})
    return m


def r_cutcom(m: Modal, rec: Record, out: Sink) -> Modal:
    w = words(rec)
    mode = w[0] if w else "ON"
    end_cutcom(m, out)
    out.event("cutcom", rec, {"mode": mode})
    return m.updated(cutcom=Cutcom(mode, rec.line, out.count) if mode != "OFF" else None)


def end_cutcom(m: Modal, out: Sink) -> None:
    """The warning for the motions a CUTCOM that ends here was active for."""
    cc = m.cutcom
    if cc is None:
        return
    n = out.count - cc.start
    if n:
        first, last = out.motion_line(cc.start), out.motion_line(out.count - 1)
        out.warn(
            cc.line,
            f"CUTCOM/{cc.mode} is active for {n} motions (lines {first}-{last}): a robot cannot "
            "compensate the cutter radius; the path is used as programmed",
        )


def r_units(m: Modal, rec: Record, out: Sink) -> Modal:
    w = words(rec)
    if len(w) != 1 or len(rec.params) != 1:
        raise out.error(rec.line, f"{rec.major} needs one unit word (MM or INCHES)")
    if w[0] in ("MM", "MILLIMETERS", "MILLIMETRES", "METRIC"):
        m = m.updated(scale=MM, units="mm")
    elif w[0] in ("INCH", "INCHES", "IN"):
        m = m.updated(scale=INCH, units="inch")
    else:
        raise out.error(rec.line, f"unit {w[0]!r} not understood (MM or INCHES)", at=w[0])
    out.event("passthrough", rec, {"record": "UNITS", "units": "inch" if m.scale == INCH else "mm"})
    return m


def r_multax(m: Modal, rec: Record, out: Sink) -> Modal:
    w = words(rec)
    mode = w[0] if w else "ON"
    if mode not in ("ON", "OFF") or len(rec.params) > 1:
        raise out.error(rec.line, "MULTAX takes ON or OFF")
    out.event("passthrough", rec, {"record": "MULTAX", "on": mode == "ON"})
    if mode == "OFF":
        return m.updated(multax=False, axis=Z_AXIS)
    return m.updated(multax=True)


def r_pprint(m: Modal, rec: Record, out: Sink) -> Modal:
    out.event("comment", rec, {"record": "PPRINT"}, text=rec.free_text or "")
    return m


def r_insert(m: Modal, rec: Record, out: Sink) -> Modal:
    out.not_acted("INSERT", rec.line, "machine-tool code, not executed on the robot")
    out.event("comment", rec, {"record": "INSERT"}, text=rec.free_text or "")
    return m


def r_text(m: Modal, rec: Record, out: Sink) -> Modal:
    """TPRINT, REMARK (Creo's comment), OPFEATSTART/END: comments."""
    out.event("comment", rec, {"record": rec.major}, text=rec.free_text or "")
    return m


def text_values(rec: Record) -> list[str]:
    """The comma-separated values of a free-text record, upper case."""
    return [v.strip().upper() for v in (rec.free_text or "").split(",")]


#: Minor words that make a file a turning program.
_TURNING = frozenset({"TURN", "LATHE"})


def r_machine(m: Modal, rec: Record, out: Sink) -> Modal:
    """A machine or controller word (:data:`postproc.cl.words.MACHINE_WORDS`): a comment."""
    if rec.major in ("TOOLNO", "MODE") and _TURNING & set(text_values(rec)):
        raise out.error(
            rec.line, f"{rec.major} selects a lathe tool: turning operations are not robot milling"
        )
    out.not_acted(rec.major, rec.line, MACHINE_WORDS[rec.major])
    out.event("passthrough", rec, {"record": rec.major})
    return m


def r_partno(m: Modal, rec: Record, out: Sink) -> Modal:
    out.event("comment", rec, {"record": "PARTNO"}, text=rec.free_text or "")
    return m.updated(part_name=(rec.free_text or "").strip())


def r_comment(m: Modal, rec: Record, out: Sink) -> Modal:
    out.event("comment", rec, {}, text=(rec.comment or "").strip())
    return m


def r_fini(m: Modal, rec: Record, out: Sink) -> Modal:
    if rec.params:
        raise out.error(rec.line, f"{rec.major} takes no values")
    op = out.n_ops - 1 if out.n_ops else None
    out.event("operation", rec, {"op": op, "end": True, "program_end": True})
    return m.updated(fini_line=m.fini_line or rec.line)


def r_tlaxis(m: Modal, rec: Record, out: Sink) -> Modal:
    """TLAXIS/i,j,k (CATIA, 3-axis posts): sets the modal tool axis for the GOTOs that follow."""
    i, j, k = numbers(out, rec, 3, 3)
    if m.multax is False and (i, j, k) != (0.0, 0.0, 1.0):
        raise out.error(rec.line, "TLAXIS other than +z while MULTAX/OFF")
    axis = unit_axis(out, i, j, k, rec.line)
    out.event("passthrough", rec, {"record": "TLAXIS", "axis": list(axis)})
    return m.updated(axis=axis)
