"""Values kept beside a live object for as long as it lives, by its identity.

The run's big frozen records (``Problem``, ``CollisionModel``) hold numpy arrays, so they cannot be
dictionary keys; what is learnt about one of them during a run (the poses its checks proved clear,
the capsule tables of its poses) is kept here by ``id`` with a weak reference, and goes when the
object is collected. A new object that happens to get the same ``id`` never sees the old value.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")
V = TypeVar("V")


class IdentityMemo(Generic[T, V]):
    """``get(obj, make)``: the value kept for ``obj``, made by ``make()`` on first use. Thread
    safe; the value must not refer to ``obj`` (it would keep it alive)."""

    def __init__(self) -> None:
        self._items: dict[int, tuple[weakref.ref[T], V]] = {}
        # reentrant: the collector may run a drop callback on this thread while it holds the lock
        self._lock = threading.RLock()

    def get(self, obj: T, make: Callable[[], V]) -> V:
        key = id(obj)
        with self._lock:
            hit = self._items.get(key)
            if hit is not None and hit[0]() is obj:
                return hit[1]
            value = make()
            self._items[key] = (weakref.ref(obj, lambda ref: self._drop(key, ref)), value)
            return value

    def _drop(self, key: int, ref: weakref.ref[T]) -> None:
        with self._lock:
            hit = self._items.get(key)
            if hit is not None and hit[0] is ref:
                del self._items[key]

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)
