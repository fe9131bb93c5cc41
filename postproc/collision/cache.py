"""The prepared collision model of a run, built once and shared by the search and the motion checker.

``model_for(cell, toolpath) -> CollisionModel | None``: None when the cell checks no collisions
(no ``[[obstacles]]``, or ``[collision] enabled = false``); otherwise ``model.prepare`` with the
cutter of the CL file. A file with several tools (``TLDATA`` / ``CUTTER`` before each) is checked
with the largest of them (its diameter and its flute length, each the largest): the cutter may
touch the part, so a larger one is only more careful against the fixture and the table.

Preparing builds the meshes' distance fields (seconds for a large mesh), so the model is kept for
as long as the cell object lives (a small cache keyed by the cell's identity and the cutter).

``prepare_soon(cell, toolpath)`` starts that preparation on a thread of its own and returns at once
(the search calls it first thing, so that the fields are built or read while the candidates are
evaluated, which leaves part of a second core idle); the next ``model_for`` of the same key waits
for it and gets its model, or its error raised there as if it had prepared the model itself. Only
one preparation of a key runs at a time: a ``model_for`` that comes first prepares, a later one
waits for it.
"""

from __future__ import annotations

import threading
import weakref
from concurrent.futures import Future
from typing import Any

from postproc.collision.model import CollisionModel, prepare
from postproc.robot.model import Cell

_LOCK = threading.Lock()
Key = tuple[int, tuple[float, float] | None]  # the cell's identity and the cutter (``_key``)
_CACHE: dict[Key, tuple[weakref.ref[Cell], CollisionModel]] = {}
_KEEP = 4  # models kept (cells of one run; the tests build many)
#: preparations under way, by key (the cell held by a weak reference: a dropped cell's entry goes)
_PENDING: dict[Key, tuple[weakref.ref[Cell], Future[CollisionModel]]] = {}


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
    """The prepared model of ``cell`` with the cutter of ``toolpath`` (None: no collision check);
    waits for a preparation of it under way (``prepare_soon``) and raises its error."""
    if not enabled(cell):
        return None
    key = _key(cell, toolpath)
    job, own = _claim(cell, key)
    if own:
        _run(cell, key, job)
    return job.result()


def prepare_soon(cell: Cell, toolpath: Any = None) -> None:
    """Start preparing the model ``model_for(cell, toolpath)`` will return on a daemon thread (a
    run that stops early does not wait for it), unless it is kept or under way already; nothing
    without a collision check."""
    if not enabled(cell):
        return
    key = _key(cell, toolpath)
    job, own = _claim(cell, key)
    if own:
        threading.Thread(target=_run, args=(cell, key, job), name="postproc-collision", daemon=True).start()


def _key(cell: Cell, toolpath: Any) -> Key:
    return (id(cell), cutter_of(toolpath) if toolpath is not None else None)


def _claim(cell: Cell, key: Key) -> tuple[Future[CollisionModel], bool]:
    """``(the preparation of key: done when the model is kept, True when the caller is to run
    it)``."""
    with _LOCK:
        job: Future[CollisionModel] = Future()
        hit = _CACHE.get(key)
        if hit is not None and hit[0]() is cell:
            job.set_result(hit[1])
            return job, False
        for k in [k for k, (ref, _) in _PENDING.items() if ref() is None]:
            del _PENDING[k]
        pending = _PENDING.get(key)
        if pending is not None and pending[0]() is cell:
            return pending[1], False
        _PENDING[key] = (weakref.ref(cell), job)
        return job, True


def _run(cell: Cell, key: Key, job: Future[CollisionModel]) -> None:
    """Prepare the model of ``key`` into ``job`` and keep it (an error goes into ``job``)."""
    try:
        model = prepare(cell, key[1])
    except BaseException as exc:  # raised again by ``job.result()`` in every waiting caller
        with _LOCK:
            _PENDING.pop(key, None)
        job.set_exception(exc)
        return
    with _LOCK:
        for k in [k for k, (ref, _) in _CACHE.items() if ref() is None]:
            del _CACHE[k]
        while len(_CACHE) >= _KEEP:
            del _CACHE[next(iter(_CACHE))]
        _CACHE[key] = (weakref.ref(cell), model)
        _PENDING.pop(key, None)
    job.set_result(model)
