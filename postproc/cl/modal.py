"""The CL interpreter's modal state: one frozen dataclass, :class:`Modal`.

A CL file is a program for a machine with modes: the units, the tool axis, the feed, whether the
next motion is a rapid, the tool, the machining coordinate system, an arc or a drilling cycle that
waits for its GOTO. Every record handler is a function ``(Modal, Record, Sink) -> Modal``
(:mod:`postproc.cl.interpret` lists them): it reads the state it is given, writes its output
(motions, events, warnings) into the :class:`~postproc.cl.sink.Sink`, and returns the new state,
built once with :meth:`Modal.updated`. Nothing else holds modal state, so what a record depends
on and what it changes is visible in its handler's signature and its ``updated`` call.

Lengths in the state are metres (the file's values times ``scale``), feeds m/s, angles radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

MM = 1e-3
INCH = 0.0254
#: m/s per (unit per minute)
FEED_FACTORS = {"MMPM": MM / 60.0, "IPM": INCH / 60.0}
#: m per revolution unit
PER_REV = {"MMPR": MM, "IPR": INCH}
DEFAULT_TOL_MM = 0.01
#: How far a tool axis may be from unit length before it is refused (it is then normalised).
AXIS_TOL = 1e-3

Vec3 = tuple[float, float, float]
Z_AXIS: Vec3 = (0.0, 0.0, 1.0)


def _identity() -> NDArray[np.float64]:
    return np.eye(4)


@dataclass(frozen=True, slots=True)
class PendingArc:
    """A CIRCLE or MOVARC waiting for the GOTO that gives its end point (m, unit normal)."""

    record: str  # "CIRCLE" or "MOVARC"
    line: int
    centre: Vec3
    normal: Vec3
    radius: float
    tol: float
    sweep: float | None  # rad, MOVARC's ANGLE (else it follows from the end point)
    turns: float | None = None  # NX's CIRCLE/...,TIMES,n (see geometry.arc_points)


@dataclass(frozen=True, slots=True)
class Cycle:
    """An active drilling cycle: every GOTO is a hole. Offsets are m along the tool axis from the
    GOTO point (positive up the tool), the feed m/s, the dwell s (see :mod:`postproc.cl.cycles`)."""

    kind: str  # DRILL (feed in, retract) or DEEP (in pecks)
    bottom: float  # the hole bottom (negative: below the GOTO point)
    rapid_to: float  # the rapid-to point R
    retract: float | None  # the retract point (None: back to the height the tool came from)
    feed: float
    steps: tuple[float, ...]  # peck depths (DEEP); the last repeats
    dwell: float
    line: int
    step_feeds: tuple[float, ...] = ()  # m/s per peck where the record gives them (Creo peck tables)
    origin: Vec3 | None = None  # m, where the tool was when the cycle started (the initial level)


@dataclass(frozen=True, slots=True)
class CycleValues:
    """The values of a cycle record: keyword -> numbers (in order), flag words, positional numbers
    (SolidWorks CAM's CYCLE/INIT keeps them for the cycles that follow)."""

    kw: dict[str, list[float]]
    flags: frozenset[str]
    pos: tuple[float, ...]
    order: tuple[tuple[str, float], ...] = ()  # (word, value) as written

    def first(self, key: str, default: float = math.nan) -> float:
        v = self.kw.get(key)
        return v[0] if v else default


@dataclass(frozen=True, slots=True)
class PendingNurbs:
    """A NURBS record collecting its KNOT and CNTRL records (values in file units)."""

    line: int
    order: int | None
    knots: tuple[float, ...] = ()
    ctrl: tuple[tuple[float, float, float, float], ...] = ()
    ctrl_line: int = 0


@dataclass(frozen=True, slots=True)
class Cutcom:
    """CUTCOM on since record ``line``, when the tool path had ``start`` motions."""

    mode: str
    line: int
    start: int


@dataclass(frozen=True)
class Modal:
    """Everything the meaning of the next record depends on.

    Operations live in the sink (they are output); the state keeps the index of the current one
    and whether it takes the next motion. A handler makes the next state with :meth:`updated`.
    """

    scale: float = MM  # m per file unit (UNITS)
    units: str = "mm"
    axis: Vec3 = Z_AXIS  # unit tool axis of the last motion (modal for 3-value GOTOs)
    pos: Vec3 | None = None  # m, the last motion's point
    feed: float = math.nan  # m/s, modal (FEDRAT)
    rapid_line: int = 0  # > 0: a RAPID at this line applies to the next motion
    multax: bool | None = None  # MULTAX/ON|OFF (None: not stated)
    spindle_rpm: float | None = None
    frame: NDArray[np.float64] = field(default_factory=_identity)  # MSYS / CSYS (4, 4) m, never mutated
    shift: Vec3 = (0.0, 0.0, 0.0)  # m, TRANS: the points that follow are shifted by it
    mcs: NDArray[np.float64] = field(default_factory=_identity)  # wobj_T_mcs = frame · shift (4, 4) m
    tool_number: int | None = None
    tool_name: str = ""
    op: int = -1  # index of the current operation in the sink (-1: none yet)
    op_closed: bool = False  # the current operation takes no more motions
    op_implicit: bool = False  # the current operation was made for motions outside TOOL PATH
    in_path: bool = False  # between TOOL PATH and END-OF-PATH
    seen_tool_path: bool = False
    path_name: str = ""  # the current TOOL PATH's name (for the names of its parts)
    path_parts: int = 1  # how many pieces the current TOOL PATH was split into so far
    arc: PendingArc | None = None
    last_arc: PendingArc | None = None  # the arc the last GOTO ended (a point line goes on along it)
    cycle: Cycle | None = None
    last_cycle: Cycle | None = None  # for CYCLE/ON
    cycle_init: CycleValues | None = None  # SolidWorks CAM CYCLE/INIT
    nurbs: PendingNurbs | None = None
    cutcom: Cutcom | None = None
    home: tuple[Vec3, Vec3] | None = None  # FROM point and axis (GOHOME's default)
    fini_line: int = 0  # line of the first FINI/END
    part_name: str = ""  # PARTNO

    def updated(self, **changes: Any) -> Modal:
        """A copy with ``changes``: what :func:`dataclasses.replace` does, at a tenth of its cost
        (a state is made for most records; no field needs ``__post_init__``)."""
        new = object.__new__(Modal)
        d = new.__dict__
        d.update(self.__dict__)
        d.update(changes)
        if len(d) != _N_FIELDS:
            unknown = sorted(set(changes) - {f.name for f in fields(Modal)})
            raise TypeError(f"Modal has no field {unknown[0]!r}")
        return new

    @property
    def rapid_pending(self) -> bool:
        return self.rapid_line > 0

    def op_ready(self) -> bool:
        """The current operation takes the next motion (else a new one is made for it)."""
        return self.op >= 0 and not self.op_closed and (self.in_path or self.op_implicit)

    def special(self) -> bool:
        """True when a GOTO needs the one-record code (anything but the plain state)."""
        return (
            self.arc is not None
            or self.last_arc is not None
            or self.cycle is not None
            or self.nurbs is not None
            or not self.op_ready()
            or self.fini_line > 0
        )


_N_FIELDS = len(fields(Modal))
