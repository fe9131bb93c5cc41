"""The vendor-neutral computations over a plan that every target uses, vectorised over the motions.

The plan's checks before anything is written (:func:`check_plan`, :func:`path_speeds`), where a
path move must stop exactly (:func:`exact_stops`: the reader's markers), how much the path turns
(:func:`turn_angles`), the per-motion comment (:func:`annotation`), the sanitised CL events
(:func:`event_view`, :func:`group_events`) and the split into parts (:func:`weights`,
:func:`split`). Splitting happens at segment boundaries; a single segment longer than a file is
cut between two path moves (the configuration is kept along a segment, so the next part continues
with a path move). The skeleton (:mod:`postproc.emit.skeleton`) walks the parts into steps.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.cl.toolpath import MOTION_KINDS, RAPID_KINDS, STOP_NONE, Event
from postproc.emit.numbers import fixed
from postproc.emit.records import CLEvent
from postproc.emit.text import comment_text
from postproc.errors import TargetError
from postproc.optimise.plan import Plan

#: Tolerance of the consistency check between the plan's tool frames and the CL tool axes (rad).
AXIS_TOLERANCE = 1e-6
#: Motions shorter than this have no direction (m).
MIN_MOVE = 1e-9


def check_plan(plan: Plan) -> None:
    """Refuse a plan the emitters cannot write exactly: wrong shapes, NaN poses, frames that do not
    match the CL axes, a segment that spans two operations."""
    tp = plan.toolpath
    n = len(tp)
    shapes: dict[str, tuple[NDArray[Any], tuple[int, ...]]] = {
        "gamma": (plan.gamma, (n,)),
        "q": (plan.q, (n, 6)),
        "kappa": (plan.kappa, (n,)),
        "segment": (plan.segment, (n,)),
        "mcs_R_tcp": (plan.mcs_R_tcp, (n, 3, 3)),
        "base_T_mcs": (plan.base_T_mcs, (len(tp.operations), 4, 4)),
    }
    for name, (arr, shape) in shapes.items():
        if np.shape(arr) != shape:
            raise TargetError(f"plan.{name} has shape {np.shape(arr)}, expected {shape}")
    if n == 0:
        raise TargetError(f"{tp.source}: the tool path has no motion to program")
    bad = ~np.all(np.isfinite(plan.q), axis=1) | ~np.isfinite(plan.gamma)
    if bad.any():
        j = int(np.flatnonzero(bad)[0])
        raise TargetError(
            f"{tp.source}:{int(tp.line[j])}: motion {j + 1} has no planned axis values "
            f"({int(bad.sum())} motions in all); refusing to write a program"
        )
    z = plan.mcs_R_tcp[:, :, 2]  # (N, 3)
    cos = np.einsum("ni,ni->n", z, -tp.axis)
    off = np.arccos(np.clip(cos, -1.0, 1.0)) > AXIS_TOLERANCE
    if off.any():
        j = int(np.flatnonzero(off)[0])
        raise TargetError(
            f"{tp.source}:{int(tp.line[j])}: planned tool frame of motion {j + 1} does not point "
            "along the CL tool axis (plan inconsistent with its tool path)"
        )
    starts = np.r_[True, np.diff(plan.segment) != 0]
    op_change = np.r_[True, np.diff(tp.op) != 0]
    if np.any(op_change & ~starts):
        j = int(np.flatnonzero(op_change & ~starts)[0])
        raise TargetError(f"plan segment of motion {j + 1} spans two operations")


def segment_starts(plan: Plan) -> NDArray[np.bool_]:
    """``(N,)`` True at the first motion of every configuration segment (where parts may split)."""
    return np.r_[True, np.diff(plan.segment) != 0]


def turn_angles(xyz: NDArray[np.float64]) -> NDArray[np.float64]:
    """``xyz (N, 3)`` -> ``(N,)`` rad: the angle between the move into each point and the move out
    of it; 0 at the first and the last point, π where either move is shorter than ``MIN_MOVE``
    (no direction: treated as a full turn)."""
    n = len(xyz)
    out = np.zeros(n)
    if n < 3:
        return out
    step = np.diff(xyz, axis=0)  # (N-1, 3): the move into point j+1
    length = np.linalg.norm(step, axis=1)  # (N-1,)
    d_in, d_out = step[:-1], step[1:]  # (N-2, 3) around points 1 .. N-2
    cos = np.einsum("ni,ni->n", d_in, d_out) / np.maximum(length[:-1] * length[1:], MIN_MOVE**2)
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    out[1:-1] = np.where((length[:-1] <= MIN_MOVE) | (length[1:] <= MIN_MOVE), np.pi, angle)
    return out


def exact_stops(plan: Plan) -> NDArray[np.bool_]:
    """``(N,)`` True where a path move must end in an exact stop instead of being blended.

    Where the reader marks one (``ToolPath.stop``: a drilling cycle's reversal points and hole
    bottoms, where a blend would make the hole short, and the end of its retract out of the hole),
    where the tool dwells (``ToolPath.dwell``: the wait starts when the robot is there) and at the
    last motion of the program. Segment starts are joint moves to exact axis values and stop
    anyway; before a transition the skeleton stops too (``Motion.exact``).
    """
    tp = plan.toolpath
    exact = np.asarray((tp.stop != STOP_NONE) | (tp.dwell > 0.0), dtype=bool)
    exact[-1:] = True
    return exact


def path_speeds(plan: Plan) -> NDArray[np.float64]:
    """``(N,)`` m/s programmed speed of every motion: its feed, or the cell's rapid speed for the
    rapid kinds. A cutting motion without a feed is refused."""
    tp = plan.toolpath
    rapid = np.isin(tp.kind, sorted(RAPID_KINDS))
    speed = np.where(rapid, plan.cell.rapid_speed, tp.feed)
    bad = ~rapid & ~(np.isfinite(speed) & (speed > 0))
    if bad.any():
        j = int(np.flatnonzero(bad)[0])
        raise TargetError(
            f"{tp.source}:{int(tp.line[j])}: motion {j + 1} ({MOTION_KINDS[int(tp.kind[j])]}) has "
            "no programmed feed (no FEDRAT before it)"
        )
    return np.asarray(speed, dtype=float)


def check_speeds(plan: Plan, speeds: NDArray[np.float64], limit: float, controller: str) -> list[str]:
    """Warnings for path speeds above ``limit`` m/s (the controller clamps them); joint moves run
    at the PTP speed and do not count."""
    fast = (speeds > limit) & ~plan.joint_moves()
    if not fast.any():
        return []
    j = int(np.flatnonzero(fast)[0])
    tp = plan.toolpath
    return [
        f"{int(fast.sum())} motions are programmed faster than {controller}'s path speed limit of "
        f"{limit * 1000:.0f} mm/s (first: motion {j + 1}, line {int(tp.line[j])}, "
        f"{speeds[j] * 60000:.0f} mm/min); the controller will run them slower"
    ]


def annotation(plan: Plan) -> list[str]:
    """Per motion ``n=87 line=203 g=31.0 k=0.412`` (1-based CL index, source line, γ °, κ N/µm)."""
    tp = plan.toolpath
    out = []
    for j in range(len(tp)):
        k = float(plan.kappa[j])
        k_text = fixed(k, 3) if np.isfinite(k) else "n/a"
        g = fixed(np.degrees(plan.gamma[j]), 1)
        out.append(f"n={j + 1} line={int(tp.line[j])} g={g} k={k_text}")
    return out


def _event_summary(ev: Event, forbidden: str) -> str:
    d = ev.data
    if ev.kind == "tool_change":
        tool = d.get("tool")
        adjust = d.get("adjust")
        text = f"T{tool}" if tool is not None else "tool"
        if adjust is not None:
            text += f" ADJUST {adjust}"
        return text
    if ev.kind == "spindle":
        if d.get("on") is False:
            return "OFF"
        rpm = d.get("rpm")
        parts = [f"{fixed(rpm, 0)} RPM" if isinstance(rpm, int | float) else "ON"]
        if d.get("direction"):
            parts.append(comment_text(str(d["direction"]), forbidden=forbidden, max_len=8))
        return " ".join(parts)
    if ev.kind == "coolant":
        return comment_text(str(d.get("mode", ev.text)), forbidden=forbidden, max_len=20)
    return comment_text(ev.text, forbidden=forbidden)


def event_view(ev: Event, forbidden: str) -> CLEvent:
    """The sanitised record of an event (``records.CLEvent``): strings of its data sanitised,
    numbers and flags as they are."""
    data: dict[str, Any] = {}
    for key, value in ev.data.items():
        if isinstance(value, str):
            data[str(key)] = comment_text(value, forbidden=forbidden, max_len=40)
        elif value is None or isinstance(value, bool | int | float):
            data[str(key)] = value
        else:
            data[str(key)] = comment_text(str(value), forbidden=forbidden, max_len=60)
    return CLEvent(
        kind=ev.kind,
        line=int(ev.line),
        summary=_event_summary(ev, forbidden),
        text=comment_text(ev.text, forbidden=forbidden),
        data=MappingProxyType(data),
    )


@dataclass(frozen=True)
class PartRange:
    """Motions ``[first, stop)`` of one program file."""

    first: int
    stop: int


def split(
    starts: NDArray[np.bool_],
    weights: NDArray[np.int64],
    budget: int | None,
    single_budget: int | None = None,
) -> list[PartRange]:
    """Cut the motions into parts of at most ``budget`` weighted lines, at segment starts.

    ``weights (N,)`` estimated lines per motion (its own line, the events and settings before
    it). The whole program stays one file when it weighs at most ``single_budget`` (default
    ``budget``; a single file carries the main program's extra lines). Consecutive segments are
    packed greedily; a segment heavier than ``budget`` on its own is cut between motions.
    ``budget`` None: one part.
    """
    n = len(weights)
    if single_budget is None:
        single_budget = budget
    if budget is None or single_budget is None or int(weights.sum()) <= single_budget:
        return [PartRange(0, n)]
    budget = max(int(budget), 1)
    seg_first = np.flatnonzero(starts).tolist() + [n]
    parts: list[PartRange] = []
    cur_first, cur_weight = 0, 0
    for a, b in zip(seg_first[:-1], seg_first[1:], strict=True):
        w = int(weights[a:b].sum())
        if cur_weight and cur_weight + w > budget:
            parts.append(PartRange(cur_first, a))
            cur_first, cur_weight = a, 0
        if w > budget:
            # Cut this long segment between motions; the remainder stays open for packing.
            acc = cur_weight
            for j in range(a, b):
                if acc and acc + int(weights[j]) > budget:
                    parts.append(PartRange(cur_first, j))
                    cur_first, acc = j, 0
                acc += int(weights[j])
            cur_weight = acc
        else:
            cur_weight += w
    parts.append(PartRange(cur_first, n))
    return parts


def is_display_only(ev: Event) -> bool:
    """A record that only steers the CAM system's display (PAINT): no meaning for the robot."""
    return ev.kind == "passthrough" and bool(ev.data.get("display"))


def display_only(plan: Plan) -> int:
    """How many display-only records the program leaves out."""
    return sum(1 for ev in plan.toolpath.events if is_display_only(ev))


def group_events(plan: Plan, view: Callable[[Event], CLEvent]) -> list[list[CLEvent]]:
    """``(N + 1)`` lists: the event views before each motion, the last for events after the end.
    Operation markers are left out (the operation step shows the operation), and so are the CAM
    system's display-only records (NX PAINT): the header counts them (``display_only``)."""
    n = len(plan.toolpath)
    out: list[list[CLEvent]] = [[] for _ in range(n + 1)]
    for ev in plan.toolpath.events:
        if ev.kind == "operation" or is_display_only(ev):
            continue
        out[min(max(int(ev.before), 0), n)].append(view(ev))
    return out


def weights(
    plan: Plan, events_before: Sequence[Sequence[Any]], speeds: NDArray[np.float64]
) -> NDArray[np.int64]:
    """Estimated program lines per motion: the move, its events, an operation change (3 lines),
    a speed change, the moves of a transition before it (two lines each) and a dwell after it."""
    tp = plan.toolpath
    n = len(tp)
    w = np.ones(n, dtype=np.int64)
    for t in plan.transitions:
        w[min(t.before, n - 1)] += 2 * len(t.moves) + 1
    w += np.array([len(events_before[j]) for j in range(n)], dtype=np.int64)
    w += 3 * np.r_[True, np.diff(tp.op) != 0].astype(np.int64)
    w += np.r_[True, np.diff(speeds) != 0].astype(np.int64)
    w += (tp.dwell > 0.0).astype(np.int64)
    return w


def kinds(plan: Plan) -> list[str]:
    return [MOTION_KINDS[int(k)] for k in plan.toolpath.kind]
