"""The prepared collision model of a run, built once and shared by the search and the motion checker.

``model_for(cell, toolpath) -> CollisionModel | None``: None when the cell checks no collisions
(no ``[[obstacles]]``, or ``[collision] enabled = false``); otherwise ``model.prepare`` with the
cutter of the CL file. A file with several tools (``TLDATA`` / ``CUTTER`` before each) is checked
with the largest of them (its diameter and its flute length, each the largest): the cutter may
touch the part, so a larger one is only more careful against the fixture and the table.

Preparing builds the meshes' distance fields (seconds for a large mesh), so the model is kept for
as long as the cell object lives (a small cache keyed by the cell's identity and the cutter).
"""

from __future__ import annotations

import threading
import weakref
from typing import Any

from postproc.collision.model import CollisionModel, prepare
from postproc.robot.model import Cell

_LOCK = threading.Lock()
_CACHE: dict[tuple[int, tuple[float, float] | None], tuple[weakref.ref[Cell], CollisionModel]] = {}
_KEEP = 4  # models kept (cells of one run; the tests build many)


def cutter_of(toolpath: Any) -> tuple[float, float] | None:
    """``(diameter, flute length)`` m, the largest over the CL file's TLDATA / CUTTER records, or
    None when it states none (``model.cutter_from_toolpath`` reads one record)."""
    from postproc.collision.model import cutter_from_toolpath

    best: tuple[float, float] | None = None
    for ev in getattr(toolpath, "events", ()):
        if ev.kind != "tool_data":
            continue
        one = cutter_from_toolpath(_Single(ev))
        if one is not None:
            best = one if best is None else (max(best[0], one[0]), max(best[1], one[1]))
    return best


class _Single:
    """A stand-in tool path with one event (for ``cutter_from_toolpath``)."""

    def __init__(self, ev: Any) -> None:
        self.events = (ev,)


def enabled(cell: Cell) -> bool:
    """The cell has obstacles and does not switch the check off."""
    setup = cell.collision
    return bool(setup is not None and setup.enabled and setup.obstacles)


def model_for(cell: Cell, toolpath: Any = None) -> CollisionModel | None:
    """The prepared model of ``cell`` with the cutter of ``toolpath`` (None: no collision check)."""
    if not enabled(cell):
        return None
    cutter = cutter_of(toolpath) if toolpath is not None else None
    key = (id(cell), cutter)
    with _LOCK:
        hit = _CACHE.get(key)
        if hit is not None and hit[0]() is cell:
            return hit[1]
    model = prepare(cell, cutter)
    with _LOCK:
        for k in [k for k, (ref, _) in _CACHE.items() if ref() is None]:
            del _CACHE[k]
        while len(_CACHE) >= _KEEP:
            del _CACHE[next(iter(_CACHE))]
        _CACHE[key] = (weakref.ref(cell), model)
    return model
