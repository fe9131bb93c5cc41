"""KUKA spline motions (KSS 8.3+): the path moves of a segment in ``SPLINE … ENDSPLINE`` blocks.

A block holds at most ``max_segments`` segments, each ``SPL`` (a smooth curve through the point)
or ``SLIN`` (a straight line to it). The controller plans a block as one motion and never stops
inside it, except where two ``SLIN`` meet at a corner; so:

- ``SLIN`` where the path turns by more than ``CORNER_ANGLE`` at either end of the segment (a real
  corner stays a corner: an ``SPL`` through it would swing wide of the programmed points), for
  drilling moves (straight in and out) and for the segment that ends in an exact stop; ``SPL``
  elsewhere (a dense, smooth CAM path runs through its points without slowing down at each);
- a block ends at an exact stop (drill reversals, the last motion: ``ENDSPLINE`` without
  ``C_SPL``), before anything that is not a path move (a joint move, a transition's moves, an operation's
  ``$BASE``, a feed change's ``$VEL.CP``, a CL event's hook), and at ``max_segments``; it ends with
  ``C_SPL`` (blended into the next block by ``$APO.CDIS``) when the path goes on with a path move.

Joint moves stay ``PTP`` (with exact axis values) in spline mode. A ``SPLINE`` block holds only
``SPL``, ``SLIN`` and ``SCIRC``; an individual ``SPTP`` after it could be blended with ``C_SPL``,
but every joint move and every added move starts from a standstill by the safe-motion rules (its
sweep is checked from that point, ``postproc.motion``), so there is no blend to gain, and ``PTP``
also runs where spline motions are not available.

Functions only compute; ``krl.py`` and the ``src.j2`` template place the result.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from postproc.cl.toolpath import CYCLE
from postproc.emit import program
from postproc.emit.records import MoveStep
from postproc.optimise.plan import Plan

#: A turn of the path sharper than this at a point makes the segments on both sides ``SLIN`` (rad).
CORNER_ANGLE = np.deg2rad(15.0)
#: Default and largest number of segments in one spline block.
MAX_SEGMENTS_DEFAULT = 100
MAX_SEGMENTS_LIMIT = 1000


def turn_angles(plan: Plan) -> NDArray[np.float64]:
    """``(N,)`` rad: how much the path turns at the end point of each motion
    (``program.turn_angles``), 0 where the move into it or out of it is a joint move (a segment
    start: the robot stops there anyway)."""
    starts = plan.joint_moves()
    path_pair = ~starts & np.r_[~starts[1:], False]  # motion j and j+1 both path moves
    return np.where(path_pair, program.turn_angles(plan.toolpath.xyz), 0.0)


def segment_kinds(plan: Plan, exact: NDArray[np.bool_]) -> list[str]:
    """Per motion ``"SPL"`` or ``"SLIN"`` (module docstring; segment starts get ``""``)."""
    tp = plan.toolpath
    n = len(tp)
    starts = plan.joint_moves()
    corner = turn_angles(plan) > CORNER_ANGLE  # (N,) at the end point of each motion
    corner_before = np.r_[False, corner[:-1]]  # at the start point of each motion
    slin = corner | corner_before | (tp.kind == CYCLE) | exact
    return ["" if starts[j] else ("SLIN" if slin[j] else "SPL") for j in range(n)]


def continues(plan: Plan) -> NDArray[np.bool_]:
    """``(N,)`` True where the next motion exists and is a path move right after it (the path goes
    on: no joint move and no move of a transition in between)."""
    starts = plan.joint_moves()
    out = np.r_[~starts[1:], False]
    for t in plan.transitions:
        if 0 < t.before <= len(out) and t.moves:
            out[t.before - 1] = False
    return out


@dataclass(frozen=True)
class SplineStep:
    """``SPLINE``: a block starts before the next segment."""

    type: ClassVar[str] = "spline"


@dataclass(frozen=True)
class EndSplineStep:
    """``ENDSPLINE``, with ``C_SPL`` when ``blend`` (the path goes on with a path move)."""

    blend: bool
    type: ClassVar[str] = "endspline"


def _is_path(step: Any) -> bool:
    return isinstance(step, MoveStep) and not step.m.start


def group_blocks(steps: Sequence[Any], max_segments: int) -> list[Any]:
    """The steps of one file with its path moves wrapped in blocks: a :class:`SplineStep` before a
    block's first segment, an :class:`EndSplineStep` after its last (blend: the path goes on with a
    path move, so the block end is approximated with ``C_SPL``). ``steps`` hold ``KrlMotion``s."""
    out: list[Any] = []
    count = 0
    for i, s in enumerate(steps):
        if not _is_path(s):
            out.append(s)
            continue
        if count == 0:
            out.append(SplineStep())
        out.append(s)
        count += 1
        next_is_path = i + 1 < len(steps) and _is_path(steps[i + 1])
        m = s.m
        if m.exact or count >= max_segments or not next_is_path:
            out.append(EndSplineStep(blend=bool(m.continues and not m.exact)))
            count = 0
    return out


def block_starts(plan: Plan, exact: NDArray[np.bool_], events_before: Sequence[Sequence[Any]],
                 speeds: NDArray[np.float64], max_segments: int) -> NDArray[np.bool_]:
    """``(N,)`` True where a block starts in the whole program (the rules of :func:`group_blocks`
    without part boundaries), for sizing the parts (a block costs two lines)."""
    tp = plan.toolpath
    n = len(tp)
    starts = plan.joint_moves()
    broken = np.r_[True, np.diff(tp.op) != 0] | np.r_[True, np.diff(speeds) != 0]
    broken |= np.array([len(events_before[j]) > 0 for j in range(n)], dtype=bool)
    for t in plan.transitions:  # the moves of a transition are not path moves of a block
        if t.before < n:
            broken[t.before] = True
    out = np.zeros(n, dtype=bool)
    count = 0
    prev_ends = True
    for j in range(n):
        if starts[j]:
            count, prev_ends = 0, True
            continue
        if prev_ends or broken[j] or count >= max_segments:
            out[j] = True
            count = 0
        count += 1
        prev_ends = bool(exact[j])
    return out
