"""The result of the CL stage: a ``ToolPath`` of numpy arrays in SI units.

Everything downstream (optimiser, emitters, report) reads only this module's types; no Lark object
leaves ``postproc.cl``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: Motion kinds, in code order: ``ToolPath.kind`` holds indices into this tuple.
MOTION_KINDS: tuple[str, ...] = ("rapid", "feed", "arc", "nurbs", "cycle", "from", "gohome")
RAPID, FEED, ARC, NURBS, CYCLE, FROM, GOHOME = range(len(MOTION_KINDS))
#: Kinds that move at rapid speed and start a new segment (the robot gets a PTP there).
RAPID_KINDS: frozenset[int] = frozenset({RAPID, FROM, GOHOME})

#: ``ToolPath.stop`` codes: where the robot must stop exactly at the end of a motion (no blending).
STOP_NAMES: tuple[str, ...] = ("none", "reversal", "bottom", "retract")
#: A motion that ends where the tool reverses along its axis (a drilling cycle's peck depth or the
#: top of a peck's retract), one that ends at the bottom of a hole (final depth, before any dwell),
#: and the retract out of a hole, after which the tool moves sideways: a blend there would start
#: the sideways move up to the blend distance below the retract point, inside the hole when the
#: retract height is smaller than that distance.
STOP_NONE, STOP_REVERSAL, STOP_BOTTOM, STOP_RETRACT = range(len(STOP_NAMES))

#: Event kinds, the non-motion records kept in order.
EVENT_KINDS: tuple[str, ...] = (
    "tool_change",  # LOAD/TOOL, LOADTL, SELECT/TOOL; data: {"tool": int, "adjust": int | None}
    "tool_data",  # TLDATA, CUTTER; data: {"values": [...]} (mm)
    "spindle",  # SPINDL; data: {"rpm": float | None, "direction": "CLW"|"CCLW"|None, "on": bool}
    "coolant",  # COOLNT; data: {"mode": "ON"|"OFF"|"FLOOD"|"MIST"|...}
    "comment",  # $$ comments, PPRINT, INSERT; data: {}
    "cutcom",  # CUTCOM; data: {"mode": ...}
    "operation",  # TOOL PATH / END-OF-PATH markers; data: {"op": int, "end": bool}
    "passthrough",  # any other record, kept verbatim (warned about when unknown)
)


@dataclass(frozen=True)
class Operation:
    """One operation of the CL file (NX ``TOOL PATH/…`` … ``END-OF-PATH``).

    ``wobj_T_mcs`` (4, 4) m: the operation's machining coordinate system in the CAM system's
    absolute frame of the part (NX ``MSYS/``, APT ``CSYS/``); identity when the file has none.
    The ToolPath's points of this operation are expressed in that MCS.
    """

    name: str
    tool: str
    wobj_T_mcs: NDArray[np.float64]
    line: int  # 1-based line where the operation starts (0 for an implicit operation)
    tool_number: int | None = None


@dataclass(frozen=True)
class Event:
    """A non-motion record, anchored before motion ``before`` (``len(toolpath)`` if at the end)."""

    kind: str  # one of EVENT_KINDS
    text: str  # the record as written (one line, continuations joined), for comments the comment
    line: int  # 1-based source line
    before: int  # index of the motion this event precedes
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ToolPath:
    """A parsed CL file: one row per motion, SI units, in each operation's MCS.

    Arrays (N = number of motions):
      ``xyz (N, 3)`` m, tool tip in the operation's MCS;
      ``axis (N, 3)`` unit tool axis, from the tip up the tool;
      ``line (N,)`` int64, 1-based source line of the record that produced the point;
      ``kind (N,)`` int8, index into ``MOTION_KINDS``;
      ``feed (N,)`` m/s, programmed feed (NaN for rapid kinds);
      ``op (N,)`` int32, index into ``operations``;
      ``stop (N,)`` int8, a ``STOP_*`` code: the motion ends at a point where the robot must stop
      exactly (a drilling cycle's reversal points and hole bottoms, where blending would make the
      hole short, and the end of its retract out of the hole), 0 elsewhere;
      ``dwell (N,)`` s, how long to wait at the end of the motion (a cycle's dwell at the bottom).
    ``stop`` and ``dwell`` default to zeros (a ToolPath built without them, or replaced with other
    motions while it had no stops, has none).
    """

    source: str  # file name as given by the user ("<stdin>" / "<string>" otherwise)
    xyz: NDArray[np.float64]
    axis: NDArray[np.float64]
    line: NDArray[np.int64]
    kind: NDArray[np.int8]
    feed: NDArray[np.float64]
    op: NDArray[np.int32]
    operations: tuple[Operation, ...]
    events: tuple[Event, ...] = ()
    warnings: tuple[str, ...] = ()
    units: str = "mm"  # units of the source file ("mm" or "inch"); arrays are SI regardless
    part_name: str = ""  # PARTNO or the file stem
    stop: NDArray[np.int8] = field(default_factory=lambda: np.zeros(0, np.int8))
    dwell: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        # a ToolPath made without stops (or replaced with other motions and the stops of none) has none
        n = int(self.xyz.shape[0])
        if self.stop.shape[0] != n:
            if self.stop.any():
                raise ValueError(f"ToolPath.stop has {self.stop.shape[0]} rows, expected {n}")
            object.__setattr__(self, "stop", np.zeros(n, np.int8))
        if self.dwell.shape[0] != n:
            if self.dwell.any():
                raise ValueError(f"ToolPath.dwell has {self.dwell.shape[0]} rows, expected {n}")
            object.__setattr__(self, "dwell", np.zeros(n))

    def __len__(self) -> int:
        return int(self.xyz.shape[0])

    def kind_names(self) -> list[str]:
        """``kind`` as strings."""
        return [MOTION_KINDS[k] for k in self.kind]
