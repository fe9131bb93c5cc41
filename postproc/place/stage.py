"""The placement search's settings, its stages' results, and what makes two placements the same
candidate."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.place.evaluate import Evaluation

F64 = NDArray[np.float64]
#: Two placements are the same candidate when closer than this (m, rad).
SAME_POSITION = 0.05
SAME_ANGLE = np.deg2rad(5.0)
#: After a failed full run, the next one is tried at least this far away (m, rad; ``near``).
AWAY_POSITION = 0.2
AWAY_ANGLE = np.deg2rad(20.0)
LOCAL_METHODS = ("pattern", "nelder-mead")


@dataclass(frozen=True)
class Settings:
    """How hard to search: ``draws`` Sobol points (a power of two) screened without IK,
    ``evaluations`` of them scored with the kernel, ``starts`` local searches of at most
    ``local_evaluations`` each, ``tries`` full runs before giving up, ``top`` rows of the table,
    ``seed`` of the scrambled Sobol sequence, ``compare``: also run the cell's own placement,
    ``local``: the local method (``LOCAL_METHODS``)."""

    seed: int = 0
    draws: int = 4096
    evaluations: int = 192
    starts: int = 3
    local_evaluations: int = 60
    tries: int = 3
    top: int = 5
    compare: bool = False
    local: str = "pattern"

    def __post_init__(self) -> None:
        if self.draws < 1 or self.draws & (self.draws - 1):
            raise ValueError(f"draws must be a power of two, got {self.draws}")
        if self.local not in LOCAL_METHODS:
            raise ValueError(f"local must be one of {', '.join(LOCAL_METHODS)}, got {self.local!r}")
        for name in ("evaluations", "starts", "tries", "top"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1")


@dataclass(frozen=True)
class Stage:
    """One stage's evaluations (in the order they were made), its seconds and its figures."""

    name: str
    evaluations: tuple[Evaluation, ...]
    seconds: float
    notes: dict[str, Any] = field(default_factory=dict)

    @property
    def best(self) -> Evaluation | None:
        return min(self.evaluations, key=lambda e: e.loss) if self.evaluations else None

    @property
    def feasible(self) -> int:
        return sum(e.feasible for e in self.evaluations)


def _within(a: F64, b: F64, position: float, angle: float) -> bool:
    d = np.abs(a - b)
    d[3] = abs((a[3] - b[3] + np.pi) % (2 * np.pi) - np.pi)
    return bool(np.all(d[:3] < position) and np.all(d[3:] < angle))


def same(a: F64, b: F64) -> bool:
    """Whether the placements ``a, b (6,)`` are the same candidate (``SAME_*``)."""
    return _within(a, b, SAME_POSITION, SAME_ANGLE)


def near(a: F64, b: F64) -> bool:
    """Whether ``a`` lies within ``AWAY_*`` of ``b`` (``(6,)`` each)."""
    return _within(a, b, AWAY_POSITION, AWAY_ANGLE)


def distinct(evals: list[Evaluation], n: int) -> list[Evaluation]:
    """The best ``n`` of ``evals`` (by loss), no two the same placement (``SAME_*``)."""
    out: list[Evaluation] = []
    for e in sorted(evals, key=lambda e: e.loss):
        if not any(same(e.v, o.v) for o in out):
            out.append(e)
            if len(out) == n:
                break
    return out
