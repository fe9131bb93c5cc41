"""Motions that are curves: CIRCLE / MOVARC arcs (linearised within tolerance) and NURBS (evaluated).

An arc record waits in the state (:class:`~postproc.cl.modal.PendingArc`) for the GOTO that gives
its end point; a NURBS collects its KNOT and CNTRL records and is expanded at the next other record.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from postproc.cl import geometry
from postproc.cl.grammar import Record
from postproc.cl.modal import Modal, PendingArc, PendingNurbs, Vec3
from postproc.cl.motion import cutting_feed, ensure_op, no_empty, numbers, words
from postproc.cl.sink import Sink
from postproc.cl.toolpath import ARC, NURBS

#: Most points all arcs and NURBS of one file may expand into (a guard against absurd input).
MAX_EXPANDED = 20_000_000


def _arc_start(m: Modal, rec: Record, out: Sink) -> None:
    if m.arc is not None:
        raise out.error(m.arc.line, f"{m.arc.record} has no end point GOTO before the next arc")
    if m.pos is None:
        raise out.error(rec.line, f"{rec.major} with no start point (no motion before it)")
    if m.rapid_pending:
        raise out.error(rec.line, f"RAPID (line {m.rapid_line}) cannot apply to an arc")
    if m.cycle is not None:
        raise out.error(rec.line, f"{rec.major} inside an active CYCLE")
    cutting_feed(m, out, rec.line)


#: Direction words of CIRCLE, about the axis as written (the default depends on the dialect).
_CCW_WORDS = frozenset({"CCLW", "COUNTERCLOCKWISE", "CCW"})
_CW_WORDS = frozenset({"CLW", "CLOCKWISE", "CW"})
#: Most turns a helical CIRCLE/...,TIMES,n may make (a guard against absurd input).
MAX_TURNS = 1000


def r_circle(m: Modal, rec: Record, out: Sink) -> Modal:
    """CIRCLE in the forms CAM systems write, the centre and axis first:

    * 6 values ``x,y,z,i,j,k`` (SolidWorks CAM, CAMWorks): the radius is the current point's
      distance from the axis;
    * 7 values, the radius; 8 to 11 (NX): the radius and the record's chord tolerance (NX's
      further values describe the cutter and are not needed);
    * the direction: counter-clockwise about the axis (right-hand rule) in APT, clockwise about
      it in an NX CLSF (NX writes the axis the other way round, see :mod:`postproc.cl.prescan`);
      the words ``CLW`` / ``CLOCKWISE`` and ``CCLW`` / ``COUNTERCLOCKWISE`` say it about the axis
      as written, in both;
    * NX's trailing ``TIMES,n``: a helix from the current point to the next GOTO that makes n
      turns counting its partial turn as one (NX Open's ``UF_PATH_helical_motion_t.times``, the
      "Number of Turns including partial turn"): n − 1 full turns and the angle from the start to
      the end point (n full turns when the end is at the start's angle); the centre lies in the
      end point's plane and the height changes linearly with the angle
      (:func:`~postproc.cl.geometry.arc_points`).
    """
    no_empty(out, rec)
    vals: list[float] = []
    clockwise = out.ctx.dialect == "nx"
    turns: float | None = None
    params = list(rec.params)
    k = 0
    while k < len(params) and isinstance(v := params[k], float):
        vals.append(v)
        k += 1
    while k < len(params):
        w = str(params[k]).upper()
        if w in _CW_WORDS or w in _CCW_WORDS:
            clockwise = w in _CW_WORDS
            k += 1
        elif w == "TIMES" and k + 1 < len(params) and isinstance(n := params[k + 1], float):
            turns = n
            k += 2
        else:
            raise out.error(
                rec.line,
                f"CIRCLE word {params[k]!r} not understood (CLW, CCLW, COUNTERCLOCKWISE, TIMES,n)",
                at=str(params[k]),
            )
    if not 6 <= len(vals) <= 11:
        raise out.error(
            rec.line, f"CIRCLE needs 6 to 11 values (centre, axis[, radius, tolerance]), found {len(vals)}"
        )
    if not all(math.isfinite(v) for v in vals):
        raise out.error(rec.line, "CIRCLE has a value that is not a finite number")
    if turns is not None and not (0 < turns <= MAX_TURNS):
        raise out.error(
            rec.line, f"CIRCLE TIMES {turns:g}: the number of turns must be in (0, {MAX_TURNS}]", at="TIMES"
        )
    _arc_start(m, rec, out)
    assert m.pos is not None
    s = m.scale
    tol = vals[7] * s if len(vals) > 7 and vals[7] > 0 else out.ctx.tol
    centre = (vals[0] * s, vals[1] * s, vals[2] * s)
    normal: Vec3 = (vals[3], vals[4], vals[5])
    if len(vals) == 6:
        radius = _distance_from_axis(m.pos, centre, normal)
        if not radius > 0:
            raise out.error(rec.line, "CIRCLE without a radius: the current point lies on the circle's axis")
    else:
        radius = vals[6] * s
    if clockwise:
        normal = (-normal[0], -normal[1], -normal[2])
    return m.updated(arc=PendingArc("CIRCLE", rec.line, centre, normal, radius, tol, None, turns))


def _distance_from_axis(p: Vec3, c: Vec3, n: Vec3) -> float:
    nn = math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
    if not nn > 0:
        return math.nan
    u = (n[0] / nn, n[1] / nn, n[2] / nn)
    d = (p[0] - c[0], p[1] - c[1], p[2] - c[2])
    h = d[0] * u[0] + d[1] * u[1] + d[2] * u[2]
    return math.sqrt(max((d[0] - h * u[0]) ** 2 + (d[1] - h * u[1]) ** 2 + (d[2] - h * u[2]) ** 2, 0.0))


def r_movarc(m: Modal, rec: Record, out: Sink) -> Modal:
    nums = [float(p) for p in rec.params if isinstance(p, float)]
    w = words(rec)
    sweep = None
    if w:
        if w != ["ANGLE"] or not isinstance(rec.params[-2], str):
            raise out.error(rec.line, "MOVARC takes centre, axis, radius[, ANGLE, degrees]")
        sweep = math.radians(nums.pop())
    if len(nums) != 7 or not all(math.isfinite(v) for v in nums):
        raise out.error(rec.line, f"MOVARC needs 7 numbers (centre, axis, radius), found {len(nums)}")
    _arc_start(m, rec, out)
    s = m.scale
    normal: Vec3 = (nums[3], nums[4], nums[5])
    if sweep is not None and sweep < 0:
        normal, sweep = (-normal[0], -normal[1], -normal[2]), -sweep
    centre = (nums[0] * s, nums[1] * s, nums[2] * s)
    return m.updated(arc=PendingArc("MOVARC", rec.line, centre, normal, nums[6] * s, out.ctx.tol, sweep))


def finish_arc(m: Modal, out: Sink, end: Vec3, axis: Vec3, line: int) -> Modal:
    """The pending arc up to ``end`` (the GOTO at ``line``)."""
    arc = m.arc
    assert arc is not None and m.pos is not None
    try:
        pts = geometry.arc_points(
            np.array(m.pos),
            np.array(end),
            np.array(arc.centre),
            np.array(arc.normal),
            arc.radius,
            arc.tol,
            arc.sweep,
            arc.turns,
        )
        axes = geometry.interpolate_axes(np.array(m.axis), np.array(axis), pts.shape[0])
    except ValueError as err:
        raise out.error(
            line, f"{err} ({arc.record} at line {arc.line}, end point GOTO at line {line})"
        ) from None
    feed = cutting_feed(m, out, line)
    pts[-1] = end
    axes[-1] = axis
    lines = np.full(pts.shape[0], arc.line, np.int64)
    lines[-1] = line
    out.expand(pts.shape[0], arc.line, MAX_EXPANDED)
    m = ensure_op(m, out, int(lines[0]))
    out.append_block(pts, axes, lines, ARC, feed, m.op)
    # a point line after this GOTO (Creo's multi-point GOTO) goes on along the same circle
    last = replace(arc, turns=None, sweep=None)
    return after_block(m.updated(arc=None, last_arc=last, axis=axis, pos=end), out, int(lines[0]))


def after_block(m: Modal, out: Sink, line: int) -> Modal:
    """The FINI warning of a block of motions starting at ``line``."""
    if m.fini_line:
        out.warn_once("after-fini", line, f"motion after FINI/END (line {m.fini_line})")
    return m


def r_nurbs(m: Modal, rec: Record, out: Sink) -> Modal:
    order = None
    nums = [p for p in rec.params if isinstance(p, float)]
    w = words(rec)
    if w and w not in (["ORDER"], ["DEGREE"]):
        raise out.error(rec.line, f"NURBS word {w[0]!r} not understood (NURBS/[ORDER,]n)", at=w[0])
    if len(nums) > 1:
        raise out.error(rec.line, "NURBS takes at most one number (the order)")
    if nums:
        v = float(nums[0])
        if not (2 <= v <= 20 and v == int(v)):
            raise out.error(rec.line, f"NURBS order {v:g} is not a whole number in 2..20")
        order = int(v) + (1 if w == ["DEGREE"] else 0)
    if m.rapid_pending:
        raise out.error(rec.line, f"RAPID (line {m.rapid_line}) cannot apply to a NURBS")
    if m.cycle is not None:
        raise out.error(rec.line, "NURBS inside an active CYCLE")
    if m.arc is not None:
        raise out.error(m.arc.line, f"{m.arc.record} has no end point GOTO before NURBS")
    return m.updated(nurbs=PendingNurbs(rec.line, order))


#: Most KNOT values or CNTRL points one NURBS may have (a guard against absurd input).
MAX_CONTROL = 10_000


def r_knot(m: Modal, rec: Record, out: Sink) -> Modal:
    if m.nurbs is None:
        raise out.error(rec.line, "KNOT outside a NURBS")
    nb = m.nurbs
    if len(nb.knots) + len(rec.params) > MAX_CONTROL:
        raise out.error(rec.line, f"NURBS (line {nb.line}) has more than {MAX_CONTROL} knot values")
    return m.updated(nurbs=replace(nb, knots=nb.knots + tuple(numbers(out, rec, 1))))


def r_cntrl(m: Modal, rec: Record, out: Sink) -> Modal:
    if m.nurbs is None:
        raise out.error(rec.line, "CNTRL outside a NURBS")
    v = numbers(out, rec, 3, 4)
    w = v[3] if len(v) == 4 else 1.0
    nb = m.nurbs
    if len(nb.ctrl) >= MAX_CONTROL:
        raise out.error(rec.line, f"NURBS (line {nb.line}) has more than {MAX_CONTROL} control points")
    return m.updated(
        nurbs=replace(nb, ctrl=nb.ctrl + ((v[0], v[1], v[2], w),), ctrl_line=nb.ctrl_line or rec.line)
    )


def nx_form(nb: PendingNurbs, start: Vec3 | None, scale: float) -> tuple[list[float], np.ndarray] | None:
    """NX's NURBS (KNOT count = CNTRL count - 2) as an explicit cubic: ``(knots, control (n, 4))``
    in metres with weights, or None if ``nb`` is not in that form.

    NX writes a clamped cubic that starts at the current point: the start is the first control
    point and is not repeated in the CNTRL records, and the KNOT values are the ones after the
    start knot's multiplicity, ending with the end knot (whose multiplicity 4 is implied). The start
    knot is 0.
    """
    n, k = len(nb.ctrl), len(nb.knots)
    if start is None or k != n - 2 or k < 1 or nb.order not in (None, 4):
        return None
    knots = [0.0] * 4 + list(nb.knots[:-1]) + [nb.knots[-1]] * 4
    c = np.array(nb.ctrl, dtype=np.float64)
    c[:, :3] *= scale
    control = np.vstack([[start[0], start[1], start[2], 1.0], c])
    return knots, control


def finish_nurbs(m: Modal, out: Sink) -> Modal:
    """Expand the collected NURBS into motions."""
    nb = m.nurbs
    assert nb is not None
    if not nb.ctrl:
        raise out.error(nb.line, "NURBS without CNTRL points")
    nx = nx_form(nb, m.pos, m.scale)
    if nx is not None:
        knots, control = nx
        order: int | None = 4
    else:
        c = np.array(nb.ctrl, dtype=np.float64)
        knots, control, order = list(nb.knots), np.hstack([c[:, :3] * m.scale, c[:, 3:4]]), nb.order
    try:
        pts = geometry.nurbs_points(knots, control[:, :3], control[:, 3], out.ctx.tol, order)
    except ValueError as err:
        raise out.error(nb.line, str(err)) from None
    feed = cutting_feed(m, out, nb.line)
    if m.pos is not None and float(np.linalg.norm(pts[0] - np.array(m.pos))) <= geometry.MIN_CHECK_TOL * 10:
        pts = pts[1:]
    axes = np.tile(np.array(m.axis), (pts.shape[0], 1))
    out.expand(pts.shape[0], nb.line, MAX_EXPANDED)
    m = m.updated(nurbs=None)
    if pts.shape[0] == 0:
        return m
    m = ensure_op(m, out, nb.line)
    out.append_block(pts, axes, np.full(pts.shape[0], nb.line, np.int64), NURBS, feed, m.op)
    last = pts[-1]
    return after_block(m.updated(pos=(float(last[0]), float(last[1]), float(last[2]))), out, nb.line)
