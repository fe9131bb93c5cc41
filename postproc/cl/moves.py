"""GOTO, RAPID and FEDRAT: the records of the hot path, one record at a time.

``goto``, ``rapid`` and ``set_feed`` are the semantics that the vectorised hot path
(:mod:`postproc.cl.hot`) reproduces for runs of simple lines. A GOTO ends a pending arc, is a hole
of an active drilling cycle, or is a straight motion (rapid when a RAPID precedes it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

from postproc.cl import curves, cycles
from postproc.cl.grammar import Record
from postproc.cl.modal import FEED_FACTORS, PER_REV, Modal
from postproc.cl.motion import cutting_feed, emit, no_empty, unit_axis, words
from postproc.cl.sink import Sink
from postproc.cl.toolpath import FEED, RAPID


def goto(m: Modal, vals: Sequence[float], line: int, out: Sink) -> Modal:
    """One GOTO (3 or 6 numbers, file units)."""
    n = len(vals)
    if n not in (3, 6):
        raise out.error(line, f"GOTO needs 3 values (x,y,z) or 6 (x,y,z,i,j,k), found {n}")
    if m.nurbs is not None:
        m = curves.finish_nurbs(m, out)
    x, y, z = vals[0], vals[1], vals[2]
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise out.error(line, "GOTO has a coordinate that is not a finite number")
    if n == 6:
        if m.multax is False:
            raise out.error(line, "GOTO with a tool axis while MULTAX/OFF")
        axis = unit_axis(out, vals[3], vals[4], vals[5], line)
    else:
        axis = m.axis
    s = m.scale
    xyz = (x * s, y * s, z * s)
    if m.arc is not None:
        return curves.finish_arc(m, out, xyz, axis, line)
    if m.cycle is not None:
        return cycles.hole(m, out, xyz, axis, line)
    if m.rapid_pending:
        return emit(m, out, xyz, axis, line, RAPID, math.nan)
    return emit(m, out, xyz, axis, line, FEED, cutting_feed(m, out, line))


def rapid(m: Modal, line: int, out: Sink) -> Modal:
    if m.nurbs is not None:
        m = curves.finish_nurbs(m, out)
    return m.updated(rapid_line=line)


def set_feed(m: Modal, f: float, factor: float, line: int, out: Sink) -> Modal:
    if m.nurbs is not None:
        m = curves.finish_nurbs(m, out)
    if not (math.isfinite(f) and f > 0):
        raise out.error(line, f"feed {f:g} must be a positive number")
    return m.updated(feed=f * factor)


def r_goto(m: Modal, rec: Record, out: Sink) -> Modal:
    w = [p for p in rec.params if isinstance(p, str)]
    if w:
        raise out.error(rec.line, f"GOTO takes numbers only, found {w[0]!r}", at=w[0])
    no_empty(out, rec)
    if m.last_arc is not None:
        m = m.updated(last_arc=None)
    return goto(m, [float(p) for p in rec.params if p is not None], rec.line, out)


def r_point(m: Modal, rec: Record, out: Sink) -> Modal:
    """A line of numbers alone: a further point of the GOTO before it. Creo writes an arc so
    (PTC: "GOTO / x, y, z" after the CIRCLE, then "x, y, z" lines, "the last line specifying the
    arc end point"): after an arc the point goes on along the same circle, else it is one more
    straight motion (or hole). Anywhere else a line of numbers is refused."""
    prev = out.ctx.previous_statement(rec.line)
    head = prev.lstrip(" \t\f").upper()
    if not (head.startswith("GOTO") or head[:1] in _POINT_START):
        word = head.split("/")[0].split(",")[0].strip()[:20] or "the start of the file"
        raise out.error(
            rec.line,
            "a line of numbers without a record word: only the further points of a GOTO stand so "
            f"(Creo's multi-point GOTO), and this one follows {word!r}",
        )
    w = [p for p in rec.params if isinstance(p, str)]
    if w:
        raise out.error(rec.line, f"a point line takes numbers only, found {w[0]!r}", at=w[0])
    no_empty(out, rec)
    if m.last_arc is not None and m.arc is None:
        m = m.updated(arc=replace(m.last_arc, line=rec.line), last_arc=None)
    return goto(m, [float(p) for p in rec.params if p is not None], rec.line, out)


#: How a point line starts (a number).
_POINT_START = frozenset("0123456789+-.")


def r_rapid(m: Modal, rec: Record, out: Sink) -> Modal:
    if rec.params:
        raise out.error(rec.line, "RAPID takes no values (it applies to the next motion)")
    return rapid(m, rec.line, out)


def r_fedrat(m: Modal, rec: Record, out: Sink) -> Modal:
    nums = [float(p) for p in rec.params if isinstance(p, float)]
    w = words(rec)
    if len(nums) != 1 or len(w) > 1:
        raise out.error(
            rec.line, f"FEDRAT needs one number and at most one unit word, found {out.ctx.rec_text(rec)!r}"
        )
    f = nums[0]
    unit = w[0] if w else ""
    if unit in FEED_FACTORS:
        return set_feed(m, f, FEED_FACTORS[unit], rec.line, out)
    if unit in PER_REV:
        if not m.spindle_rpm:
            raise out.error(rec.line, f"FEDRAT/{unit} (per revolution) needs a spindle speed (SPINDL) first")
        return set_feed(m, f, PER_REV[unit] * m.spindle_rpm / 60.0, rec.line, out)
    if unit == "":
        return set_feed(m, f, m.scale / 60.0, rec.line, out)
    raise out.error(rec.line, f"FEDRAT unit {unit!r} not understood (MMPM, IPM, MMPR, IPR)", at=unit)
