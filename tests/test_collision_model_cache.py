"""The run's collision model: prepared once per cell and cutter, also when the search starts the
preparation early on a thread of its own (``prepare_soon``), and its errors reach the caller that
needs the model."""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
import pytest
from conftest import make_cell

from postproc.collision import cache
from postproc.collision.model import CollisionModel
from postproc.collision.setup import CollisionSetup, Obstacle


def _box_cell():  # type: ignore[no-untyped-def]
    T = np.eye(4)
    T[:3, 3] = [1.0, 0.0, 0.2]
    box = Obstacle(name="block", frame="base", pose=T, margin=0.005, part=False, size=np.full(3, 0.1))
    return dataclasses.replace(make_cell(), collision=CollisionSetup(obstacles=(box,)))


def test_an_early_preparation_is_the_model_the_search_gets_and_runs_once(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    cell = _box_cell()
    calls: list[int] = []
    started, release = threading.Event(), threading.Event()
    real = cache.prepare

    def slow(c, cutter=None):  # type: ignore[no-untyped-def]
        calls.append(1)
        started.set()
        assert release.wait(10)
        return real(c, cutter)

    monkeypatch.setattr(cache, "prepare", slow)
    cache.prepare_soon(cell)
    assert started.wait(10)
    cache.prepare_soon(cell)  # under way: not started again
    got: list[CollisionModel | None] = []
    waiter = threading.Thread(target=lambda: got.append(cache.model_for(cell)))
    waiter.start()
    waiter.join(0.2)
    assert waiter.is_alive()  # model_for waits for the preparation under way
    release.set()
    waiter.join(10)
    assert got and isinstance(got[0], CollisionModel)
    assert cache.model_for(cell) is got[0]  # kept: the same model from then on
    assert calls == [1]


def test_an_error_of_the_early_preparation_is_raised_where_the_model_is_needed(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    cell = _box_cell()

    def fails(c, cutter=None):  # type: ignore[no-untyped-def]
        raise ValueError("distance grid too large")

    monkeypatch.setattr(cache, "prepare", fails)
    cache.prepare_soon(cell)
    with pytest.raises(ValueError, match="distance grid too large"):
        cache.model_for(cell)
    monkeypatch.undo()
    assert isinstance(cache.model_for(cell), CollisionModel)  # a failed preparation is not kept


def test_nothing_is_prepared_without_obstacles(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cache, "prepare", lambda *a, **k: pytest.fail("prepared without obstacles"))
    cell = make_cell()
    cache.prepare_soon(cell)
    assert cache.model_for(cell) is None
