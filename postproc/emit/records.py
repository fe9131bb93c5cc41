"""The typed, frozen records the templates see: motions, added moves, events, operations, steps.

The skeleton (:mod:`postproc.emit.skeleton`) builds the vendor-neutral records from the plan; a
target's hooks extend them with what its language needs (``KrlMotion`` adds A, B, C; a RAPID
motion its quaternion and confdata) by subclassing and :func:`extend`. Values are SI (m, rad, m/s,
s) and text is already sanitised; the templates only loop, place and format through the number
filters. A program file is a :class:`Unit`: its steps in execution order, each a record whose
``type`` names it for the template:

============  ====================  ====================================================
``type``      record                what the target writes
============  ====================  ====================================================
``event``     :class:`EventStep`    a CL record that is not a motion (``s.event``): a hook
``operation`` :class:`OperationStep` a new operation starts (``s.op``): its frame
``speed``     :class:`SpeedStep`    the path speed changes (``s.speed.value`` m/s)
``move``      :class:`MoveStep`     one CL motion (``s.m``)
``added``     :class:`AddedStep`    a move the plan adds between the CL motions (``s.mv``)
``dwell``     :class:`DwellStep`    wait ``s.seconds`` at the end of motion ``s.m``
============  ====================  ====================================================
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import NDArray

R = TypeVar("R")


_FIELDS: dict[type, tuple[frozenset[str], dict[str, Any]]] = {}


def _fields(cls: type) -> tuple[frozenset[str], dict[str, Any]]:
    """The field names of a record class and the defaults of those that have one."""
    found = _FIELDS.get(cls)
    if found is None:
        fs = dataclasses.fields(cls)
        if any(f.default_factory is not dataclasses.MISSING for f in fs):
            raise TypeError(f"{cls.__name__}: a record field may not have a default factory")
        found = _FIELDS[cls] = (frozenset(f.name for f in fs),
                                {f.name: f.default for f in fs if f.default is not dataclasses.MISSING})
    return found


def _field_names(cls: type) -> frozenset[str]:
    return _fields(cls)[0]


def fields_of(record: Any) -> dict[str, Any]:
    """The fields of a record as a flat mapping (nested records stay records), for a template."""
    return {name: getattr(record, name) for name in _field_names(type(record))}


def make(cls: type[R], values: Mapping[str, Any]) -> R:
    """A ``cls`` record with exactly the fields ``values``, built without its ``__init__``.

    For the per-motion records of long programs: a frozen dataclass's ``__init__`` sets each field
    through ``object.__setattr__``, which is 2-3 times slower than filling the instance's
    ``__dict__`` at once. The records have no ``__post_init__``; the field names are checked,
    defaults apply, and the record stays frozen.
    """
    names, defaults = _fields(cls)
    obj = object.__new__(cls)
    state = obj.__dict__
    state.update(defaults)
    state.update(values)
    if state.keys() != names:
        missing, extra = sorted(names - state.keys()), sorted(state.keys() - names)
        raise TypeError(f"{cls.__name__}: missing fields {missing}, unknown fields {extra}")
    return obj


def extend(cls: type[R], base: Any, **extra: Any) -> R:
    """A ``cls`` record (a subclass of ``type(base)``) with the fields of ``base`` plus ``extra``."""
    return make(cls, {**base.__dict__, **extra})


def context(*records: Any, **extra: Any) -> dict[str, Any]:
    """A template's variables: the fields of ``records`` (later ones win), then ``extra``."""
    out: dict[str, Any] = {}
    for r in records:
        out.update(fields_of(r))
    out.update(extra)
    return out


@dataclass(frozen=True)
class Motion:
    """One CL motion. ``start``: programmed as a joint move to the exact axis values ``q`` (6,)
    rad (``Plan.joint_moves``), else a linear move to ``x, y, z`` m in the MCS of operation ``op``
    (1-based); ``exact``: ends in an exact stop (the reader's markers, the last motion, before a
    transition); ``dwell`` s to wait at its end; ``segment`` the 1-based number of the joint move it
    follows; ``note`` the comment ``n=87 line=203 g=31.0 k=0.412``."""

    n: int  # 1-based CL index
    line: int  # CL source line
    kind: str  # MOTION_KINDS name
    op: int
    segment: int
    start: bool
    last: bool
    exact: bool
    x: float
    y: float
    z: float
    q: tuple[float, ...]
    gamma: float  # rad
    dwell: float  # s
    note: str


@dataclass(frozen=True, eq=False)
class AddedMove:
    """A move of ``Plan.transitions`` before CL motion ``n`` (``n`` = motions + 1: after the last;
    ``line`` its CL line): ``joint`` a joint move to ``q`` (6,) rad, else a linear move at the rapid
    speed to ``x, y, z`` m and the tool frame ``R`` (3, 3) in the MCS of operation ``op`` (1-based),
    which the target turns into its orientation; ``note`` one sanitised comment line."""

    kind: str  # Move.kind: home, start, retract, reorient, approach, tool_change, travel
    joint: bool
    n: int
    line: int
    op: int
    q: tuple[float, ...]
    x: float
    y: float
    z: float
    R: NDArray[np.float64]
    note: str


@dataclass(frozen=True)
class CLEvent:
    """A CL record that is not a motion, sanitised: ``kind`` (``EVENT_KINDS``), ``line``,
    ``summary`` (one safe line, e.g. ``T2 ADJUST 2``), ``text`` (the record) and ``data`` (strings
    sanitised, numbers and flags as they are)."""

    kind: str
    line: int
    summary: str
    text: str
    data: Mapping[str, Any]


@dataclass(frozen=True)
class OperationFrame:
    """Operation ``number`` (1-based) with its sanitised ``name`` and ``tool``, the name ``var`` of
    its frame in the program and the target's record of that frame (``world_T_mcs``)."""

    number: int
    name: str
    tool: str
    var: str
    frame: Any


@dataclass(frozen=True)
class Speed:
    value: float  # m/s


@dataclass(frozen=True)
class EventStep:
    event: CLEvent
    type: ClassVar[str] = "event"


@dataclass(frozen=True)
class OperationStep:
    op: OperationFrame
    type: ClassVar[str] = "operation"


@dataclass(frozen=True)
class SpeedStep:
    speed: Speed
    type: ClassVar[str] = "speed"


@dataclass(frozen=True)
class MoveStep:
    m: Motion
    type: ClassVar[str] = "move"


@dataclass(frozen=True)
class AddedStep:
    mv: AddedMove
    type: ClassVar[str] = "added"


@dataclass(frozen=True)
class DwellStep:
    m: Motion
    type: ClassVar[str] = "dwell"

    @property
    def seconds(self) -> float:
        return self.m.dwell


@dataclass(frozen=True)
class PartName:
    """How a split program's main calls one part: the part's ``name`` (program or module) and the
    routine ``proc`` it runs (the same name where the language has no separate one)."""

    name: str
    proc: str


@dataclass(frozen=True)
class Unit:
    """One unit of a program's layout, written as one file or a few (KRL's .src + .dat).

    The whole program (``main``, with steps), or, when it is split, the main program (``main``, no
    steps, ``calls`` its parts in order) and each part (``part`` its label, ``part 2 of 5: motions
    101..200``). ``operations`` are those its steps set and ``points`` its joint-move motions
    (what its data declare); ``operations_all`` every operation of the program.
    """

    name: str
    proc: str
    program: str  # the program's name (a part's file may go in a folder of that name)
    main: bool
    part: str
    header: tuple[str, ...]
    steps: tuple[Any, ...]
    calls: tuple[PartName, ...]
    operations: tuple[OperationFrame, ...]
    operations_all: tuple[OperationFrame, ...]
    points: tuple[Motion, ...]
