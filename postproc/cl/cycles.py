"""Drilling cycles as CAM systems write them, expanded into the motions a robot makes.

After ``CYCLE/name,...`` every GOTO is a hole at its *control point* P (the GOTO point) on the tool
axis a, until ``CYCLE/OFF``. A hole is a rapid to the rapid-to point R = P + r·a, a feed to the
bottom B = P + f·a (in pecks for deep drilling: each peck feeds to its depth, retracts to R and
feeds back down to the depth reached), an optional dwell at the bottom, and a retract at the cycle
feed to T = P + t·a (R unless the record says otherwise). The peck depths, the bottom and the top of
a peck's retract are reversal points, marked in ``ToolPath.stop`` (the robot must stop exactly
there: a blended reversal drills the hole short), and so is the end of the retract out of the hole
(the tool leaves the hole along its axis before it moves sideways); the dwell is ``ToolPath.dwell``.

The dialects (``docs/cl_formats.md`` has the sources):

* NX: ``CYCLE/DRILL[,DEEP|BRKCHP],RAPTO,r,FEDTO,f,RTRCTO,t|AUTO,MMPM,feed``. RAPTO, FEDTO and RTRCTO
  are signed offsets along the tool axis from the GOTO point (NX's post computes the feed-to point as
  the GOTO point plus FEDTO times the tool axis). FEDTO is negative below the point; ``FEDTO,0``
  means the GOTO point is the hole bottom. RTRCTO,AUTO (or none) retracts to the rapid-to point.
* Creo / Pro/E (couplet format): ``CYCLE/DRILL|THRU|REAM|FACE|BORE|CSINK|DEEP|BRKCHP, DEPTH, d,
  [STEP, s, ...,] MMPM, feed, CLEAR, c[, RAPTO, e][, RETURN, g][, DWELL, w]``: DEPTH below the control
  point, CLEAR above it, RAPTO a further rapid advance from CLEAR toward the point, RETURN a retract
  point other than CLEAR (0: back to the height the tool came from); CSINK may give DIAMETER and
  TLANGL (the tool's point angle) instead of DEPTH. The fixed format is positional (below).
* Positional (APT, CATIA, Creo's fixed format): ``CYCLE/DRILL, depth[, clearance[, step]]`` with the
  feed as ``MMPM, f`` anywhere.
* SolidWorks CAM: ``CYCLE/INIT,...`` states values for the cycle record that follows; ``DEEP2`` pecks with
  ``1STPECK`` and ``SUBPECK``; ``RTRCTO`` the retract and ``DWELL`` the dwell.
* CAMWorks: ``CYCLE/ON`` repeats the last cycle; ``G98`` retracts to the initial level (where the
  tool was when the cycle started), ``G99`` to the rapid-to point.

Refused, with the reason: tapping (the spindle must turn in step with the feed and reverse at the
bottom), boring with an oriented spindle stop or back boring, and any other cycle name.
"""

from __future__ import annotations

import math
from dataclasses import replace

from postproc.cl.grammar import Param, Record
from postproc.cl.modal import FEED_FACTORS, MM, PER_REV, Cycle, CycleValues, Modal, Vec3
from postproc.cl.motion import cutting_feed, emit, no_empty
from postproc.cl.sink import Sink
from postproc.cl.toolpath import CYCLE, RAPID, STOP_BOTTOM, STOP_RETRACT, STOP_REVERSAL

#: Most pecks one hole may take (a guard against absurd input).
MAX_PECKS = 10_000

#: Cycles a robot does as plain motions (feed in, retract): name -> what it is.
_PLAIN = {
    "DRILL": "drilling",
    "THRU": "drilling through",
    "REAM": "reaming",
    "FACE": "spot facing",
    "SPOT": "spot drilling",
    "CSINK": "countersinking",
    "BORE": "boring (feed in, feed out)",
    "DEEP": "deep drilling in pecks",
    "DEEP2": "deep drilling in pecks",
    "BRKCHP": "chip-breaking drilling (expanded with a full retract per peck)",
}
#: Cycles refused: name -> why a robot cannot do them as plain motions.
_REFUSED = {
    "TAP": "tapping needs the spindle turning in step with the feed and reversing at the bottom",
    "RTAP": "rigid tapping needs the spindle turning in step with the feed and reversing at the bottom",
    "THREAD": "threading needs the spindle turning in step with the feed",
    "BACK": "back boring needs an oriented spindle stop and a shift of the tool off the hole axis",
    "NODRAG": "boring without drag needs an oriented spindle stop and a shift off the hole wall",
    "ORIENT": "boring with an oriented spindle stop needs the spindle stopped at an angle and shifted",
    "DRAG": "boring with drag retracts with the spindle stopped",
    "MANUAL": "boring with a manual retract stops the program for the operator",
}
#: Words that take a number.
_VALUED = frozenset(
    {"FEDTO", "DEPTH", "RAPTO", "CLEAR", "RTRCTO", "RETURN", "STEP", "INCR", "PECK", "1STPECK", "SUBPECK",
     "DWELL", "REV", "BACK", "TIMES", "DIAMETER", "TLANGL", "MMPM", "IPM", "MMPR", "IPR"}
)  # fmt: skip
#: Words without a number.
_FLAGS = frozenset({"G98", "G99", "ON", "AUTO"})


def _values(out: Sink, rec: Record, name: str, params: list[Param]) -> CycleValues:
    kw: dict[str, list[float]] = {}
    flags: set[str] = set()
    pos: list[float] = []
    order: list[tuple[str, float]] = []
    k = 0
    while k < len(params):
        p = params[k]
        if isinstance(p, float):
            pos.append(p)
            k += 1
            continue
        w = str(p).upper()
        if w in _REFUSED:
            raise _refuse(out, rec, f"{name},{w}", _REFUSED[w], at=str(p))
        nxt = params[k + 1] if k + 1 < len(params) else None
        if w == "RTRCTO" and isinstance(nxt, str) and nxt.upper() in ("AUTO", "MANUAL"):
            flags.add("RTRCTO_" + nxt.upper())
            k += 2
        elif w in _VALUED and isinstance(nxt, float):
            kw.setdefault(w, []).append(nxt)
            order.append((w, nxt))
            k += 2
        elif w in _FLAGS or w in _PLAIN:
            flags.add(w)
            k += 1
        else:
            raise out.error(rec.line, f"CYCLE/{name} word {p!r} not understood or without a value", at=str(p))
    bad = [v for vs in kw.values() for v in vs] + pos
    if not all(math.isfinite(v) for v in bad):
        raise out.error(rec.line, f"CYCLE/{name} has a value that is not a finite number")
    return CycleValues(kw, frozenset(flags), tuple(pos), tuple(order))


def _refuse(out: Sink, rec: Record, what: str, why: str, at: str | None = None) -> Exception:
    return out.error(
        rec.line, f"CYCLE/{what} is refused: {why}, which a robot cannot do as plain motions", at=at
    )


def r_cycle(m: Modal, rec: Record, out: Sink) -> Modal:
    if not rec.params or not isinstance(rec.params[0], str):
        raise out.error(rec.line, "CYCLE needs a cycle name (DRILL, DEEP, OFF, ...)")
    no_empty(out, rec)
    name = rec.params[0].upper()
    if name == "OFF":
        out.event("passthrough", rec, {"record": "CYCLE", "cycle": "OFF"})
        return m.updated(cycle=None)
    if name == "ON" and len(rec.params) == 1:
        if m.last_cycle is None:
            raise out.error(rec.line, "CYCLE/ON without an earlier cycle")
        out.event("passthrough", rec, {"record": "CYCLE", "cycle": "ON"})
        return m.updated(cycle=replace(m.last_cycle, origin=m.pos))
    if name in _REFUSED:
        raise _refuse(out, rec, name, _REFUSED[name], at=name)
    if m.arc is not None:
        raise out.error(m.arc.line, f"{m.arc.record} has no end point GOTO before CYCLE")
    if name == "INIT":
        # SolidWorks CAM: values for the cycles that follow
        v = _values(out, rec, name, list(rec.params[1:]))
        out.event("passthrough", rec, {"record": "CYCLE", "cycle": "INIT"})
        return m.updated(cycle_init=v)
    if name not in _PLAIN:
        raise out.error(
            rec.line,
            f"CYCLE/{name} is not a drilling cycle postproc knows ({', '.join(sorted(_PLAIN))}; "
            f"refused: {', '.join(sorted(_REFUSED))})",
            at=name,
        )
    v = _values(out, rec, name, list(rec.params[1:]))
    if m.cycle_init is not None:
        init = m.cycle_init
        v = CycleValues({**init.kw, **v.kw}, init.flags | v.flags, v.pos or init.pos, init.order + v.order)
    cycle = _cycle(m, out, rec, name, v)
    data: dict[str, object] = {
        "record": "CYCLE",
        "cycle": name,
        "depth_mm": -cycle.bottom / MM,
        "clearance_mm": cycle.rapid_to / MM,
    }
    if cycle.dwell:
        data["dwell"] = cycle.dwell
    out.event("passthrough", rec, data)
    return m.updated(cycle=cycle, last_cycle=cycle, cycle_init=None)


def _cycle(m: Modal, out: Sink, rec: Record, name: str, v: CycleValues) -> Cycle:
    s = m.scale
    sub = {w for w in v.flags if w in _PLAIN}
    pecking = name in ("DEEP", "DEEP2", "BRKCHP") or bool(sub & {"DEEP", "BRKCHP"})
    if name == "BRKCHP" or "BRKCHP" in sub:
        out.warn(
            rec.line,
            f"CYCLE/{name}: chip breaking retracts a machine-set distance after each peck; the robot "
            "retracts fully to the rapid-to point instead (the same hole, a little slower)",
        )
    kind = "DEEP" if pecking else "DRILL"
    # the rapid-to point r, the bottom f (signed offsets from the control point along the axis)
    if "FEDTO" in v.kw:  # NX
        bottom = v.first("FEDTO")
        rapid_to = v.first("RAPTO", 0.0)
    else:
        depth = v.first("DEPTH")
        if math.isnan(depth) and "DIAMETER" in v.kw:
            angle = v.first("TLANGL", 90.0)
            if not 0 < angle < 180:
                raise out.error(
                    rec.line, f"CYCLE/{name} TLANGL {angle:g}: the tool's point angle must be in (0, 180)°"
                )
            depth = v.first("DIAMETER") / 2 / math.tan(math.radians(angle) / 2)
        if math.isnan(depth):
            depth = v.pos[0] if v.pos else math.nan
        clear = v.first("CLEAR", v.pos[1] if len(v.pos) > 1 else math.nan)
        if math.isnan(clear):
            clear = v.first("RAPTO", 0.0)
            rapid_to = clear
        else:
            rapid_to = clear - v.first("RAPTO", 0.0)  # Creo: a further rapid from CLEAR toward the point
        if not (math.isfinite(depth) and depth > 0):
            raise out.error(rec.line, f"CYCLE/{name} needs a depth > 0 (DEPTH, FEDTO or the first value)")
        if clear < 0:
            raise out.error(rec.line, f"CYCLE/{name} needs a clearance ≥ 0")
        bottom = -depth
    if not bottom < rapid_to:
        raise out.error(
            rec.line,
            f"CYCLE/{name}: the hole bottom ({bottom:g}) must lie below the rapid-to point ({rapid_to:g})"
            " along the tool axis (NX writes FEDTO as the offset from the GOTO point, negative below it)",
        )
    # the retract point: RTRCTO (NX, SolidWorks), RETURN (Creo; 0: where the tool came from), G98
    retract: float | None = rapid_to
    if "RTRCTO" in v.kw:
        retract = v.first("RTRCTO")
    elif "RETURN" in v.kw:
        retract = v.first("RETURN") or None
    if "G98" in v.flags:
        retract = None
    if retract is not None and retract < bottom:
        raise out.error(rec.line, f"CYCLE/{name}: the retract point lies below the hole bottom")
    # pecks
    steps = v.kw.get("STEP", []) + v.kw.get("INCR", []) + v.kw.get("PECK", [])
    if "1STPECK" in v.kw or "SUBPECK" in v.kw:
        steps = v.kw.get("1STPECK", []) + v.kw.get("SUBPECK", v.kw.get("1STPECK", []))
    if pecking and not steps and len(v.pos) > 2:
        steps = [v.pos[2]]
    if pecking:
        if not steps or not all(x > 0 for x in steps):
            raise out.error(rec.line, f"CYCLE/{name} needs a peck STEP > 0")
        total = rapid_to - bottom
        if math.ceil(total / min(steps)) > MAX_PECKS:
            raise out.error(rec.line, f"CYCLE/{name} would need more than {MAX_PECKS} pecks")
    feed = _feed(m, out, rec, name, v)
    step_feeds = _step_feeds(m, v, len(steps), feed) if pecking else ()
    dwell = v.first("DWELL", 0.0)
    if "REV" in v.kw:
        if not m.spindle_rpm:
            raise out.error(rec.line, f"CYCLE/{name} dwell in revolutions (REV) needs a spindle speed first")
        dwell = v.first("REV") * 60.0 / m.spindle_rpm
    if not (0 <= dwell <= 3600):
        raise out.error(rec.line, f"CYCLE/{name} dwell {dwell:g} s must be in [0, 3600]")
    return Cycle(
        kind,
        bottom * s,
        rapid_to * s,
        None if retract is None else retract * s,
        feed,
        tuple(x * s for x in steps) if pecking else (),
        dwell,
        rec.line,
        step_feeds,
        m.pos,
    )


def _step_feeds(m: Modal, v: CycleValues, n: int, feed: float) -> tuple[float, ...]:
    """The feed of each STEP (Creo's peck tables: a feed written after some STEP values is theirs,
    ``STEP,.38,STEP,.33,IPM,12,STEP,.1,IPM,10``); steps without a feed after them take ``feed``."""
    feeds: list[float | None] = []
    for word, value in v.order:
        if word in ("STEP", "INCR", "PECK"):
            feeds.append(None)
        elif word in FEED_FACTORS or word in PER_REV:
            f = (
                value * FEED_FACTORS[word]
                if word in FEED_FACTORS
                else value * PER_REV[word] * (m.spindle_rpm or 0) / 60
            )
            feeds = [f if x is None else x for x in feeds]
    if len(feeds) != n or all(x is None for x in feeds):
        return ()
    return tuple(feed if x is None else x for x in feeds)


def _feed(m: Modal, out: Sink, rec: Record, name: str, v: CycleValues) -> float:
    feed = math.nan
    for unit, factor in FEED_FACTORS.items():
        if unit in v.kw:
            if not v.first(unit) > 0:
                raise out.error(rec.line, f"CYCLE feed {v.first(unit):g} must be positive")
            feed = v.first(unit) * factor
    for unit, per in PER_REV.items():
        if unit in v.kw:
            if not m.spindle_rpm:
                raise out.error(rec.line, f"CYCLE feed {unit} (per revolution) needs a spindle speed first")
            feed = v.first(unit) * per * m.spindle_rpm / 60.0
    if math.isnan(feed):
        feed = cutting_feed(m, out, rec.line)
    if not (feed > 0 and math.isfinite(feed)):
        raise out.error(rec.line, f"CYCLE/{name} feed must be a positive number")
    return feed


def _at(p: Vec3, a: Vec3, d: float) -> Vec3:
    return p[0] + d * a[0], p[1] + d * a[1], p[2] + d * a[2]


def hole(m: Modal, out: Sink, p: Vec3, axis: Vec3, line: int) -> Modal:
    """The motions of one hole at control point ``p`` (m) with tool axis ``axis``."""
    cy = m.cycle
    assert cy is not None
    r = _at(p, axis, cy.rapid_to)
    m = emit(m, out, r, axis, line, RAPID, math.nan)
    if not cy.steps:
        m = emit(m, out, _at(p, axis, cy.bottom), axis, line, CYCLE, cy.feed, STOP_BOTTOM, cy.dwell)
        return _retract(m, out, p, axis, line)
    depth = -cy.bottom  # below the control point
    d, k = 0.0, 0
    while True:
        j = min(k, len(cy.steps) - 1)
        d = min(d + cy.steps[j], depth)
        feed = cy.step_feeds[j] if cy.step_feeds else cy.feed
        k += 1
        last = d >= depth
        stop, dwell = (STOP_BOTTOM, cy.dwell) if last else (STOP_REVERSAL, 0.0)
        m = emit(m, out, _at(p, axis, -d), axis, line, CYCLE, feed, stop, dwell)
        if last:
            break
        m = emit(m, out, r, axis, line, CYCLE, cy.feed, STOP_REVERSAL)
        m = emit(m, out, _at(p, axis, -d), axis, line, CYCLE, cy.feed)  # back down to continue
    return _retract(m, out, p, axis, line)


def _retract(m: Modal, out: Sink, p: Vec3, axis: Vec3, line: int) -> Modal:
    """The retract after the hole's bottom, at the cycle feed; it ends in an exact stop (the tool
    leaves the hole along its axis before it moves sideways)."""
    cy = m.cycle
    assert cy is not None
    if cy.retract is None:
        # back to the initial level: where the tool was when the cycle started (G98, Creo RETURN 0)
        back = cy.rapid_to
        if cy.origin is not None:
            back = max(back, sum((cy.origin[i] - p[i]) * axis[i] for i in range(3)))
        return emit(m, out, _at(p, axis, back), axis, line, CYCLE, cy.feed, STOP_RETRACT)
    return emit(m, out, _at(p, axis, cy.retract), axis, line, CYCLE, cy.feed, STOP_RETRACT)
