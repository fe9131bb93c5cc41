"""The local stage of the placement search: from the best few placements of the global design,
a compass search (all starts batched: the default) or scipy's bounded Nelder-Mead, over the free
variables scaled to [0, 1] (docs/method.md §10)."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import NDArray

from postproc.place import coarse, evaluate
from postproc.place.evaluate import Evaluation, Setup
from postproc.place.stage import Settings, Stage, distinct

F64 = NDArray[np.float64]
#: The local search stops refining below this step (share of each variable's range).
MIN_STEP = 1.0 / 512


def _nelder_mead(setup: Setup, start: Evaluation, budget: int, step: float) -> list[Evaluation]:
    """Nelder-Mead from ``start`` over the free variables scaled to [0, 1] (bounds kept by scipy's
    bounded variant), at most ``budget`` evaluations; returns them in order."""
    from scipy.optimize import Bounds as SciBounds
    from scipy.optimize import minimize

    b = setup.bounds
    free = np.flatnonzero(b.free)
    span = b.hi[free] - b.lo[free]
    seen: dict[bytes, Evaluation] = {}
    order: list[Evaluation] = []

    def to_v(x: F64) -> F64:
        v = start.v.copy()
        v[free] = b.lo[free] + np.clip(x, 0.0, 1.0) * span
        return v

    def loss(x: F64) -> float:
        key = np.round(np.clip(x, 0.0, 1.0), 9).tobytes()
        if key not in seen:
            if len(order) >= budget:
                return float("inf")
            e = evaluate.evaluate(setup, [to_v(x)], "local")[0]
            seen[key] = e
            order.append(e)
        return seen[key].loss

    x0 = (start.v[free] - b.lo[free]) / span
    d = free.size
    simplex = np.tile(x0, (d + 1, 1))
    for i in range(d):  # step towards the inside of the box
        simplex[i + 1, i] += step if x0[i] + step <= 1.0 else -step
    minimize(
        loss,
        x0,
        method="Nelder-Mead",
        bounds=SciBounds(np.zeros(d), np.ones(d)),
        options={"maxfev": budget, "initial_simplex": simplex, "xatol": 1e-4, "fatol": 1e-6},
    )
    return order


def _pattern_search(
    setup: Setup, starts: list[Evaluation], budget: int, step: float, min_step: float
) -> list[Evaluation]:
    """Compass search from every start at once, over the free variables scaled to [0, 1]: each
    round evaluates x ± h·e_i of every start that is still searching in one batch, moves a start to
    its best neighbour if that is better, else halves its h; a start stops below ``min_step`` or
    after ``budget`` evaluations. Returns the evaluations in order."""
    b = setup.bounds
    free = np.flatnonzero(b.free)
    span = b.hi[free] - b.lo[free]
    d = free.size
    xs = [(s.v[free] - b.lo[free]) / span for s in starts]
    best = list(starts)
    h = [step] * len(starts)
    used = [0] * len(starts)
    order: list[Evaluation] = []
    while True:
        batch: list[tuple[int, F64]] = []
        for k in range(len(starts)):
            if h[k] < min_step or used[k] + 2 * d > budget:
                continue
            for i in range(d):
                for sign in (1.0, -1.0):
                    x = xs[k].copy()
                    x[i] = np.clip(x[i] + sign * h[k], 0.0, 1.0)
                    if x[i] != xs[k][i]:
                        batch.append((k, x))
        if not batch:
            return order
        vs = []
        for k, x in batch:
            v = best[k].v.copy()
            v[free] = b.lo[free] + x * span
            vs.append(v)
        evals = evaluate.evaluate(setup, vs, "local")
        order.extend(evals)
        for k in range(len(starts)):
            mine = [(e, x) for (kk, x), e in zip(batch, evals, strict=True) if kk == k]
            if not mine:
                continue
            used[k] += len(mine)
            e, x = min(mine, key=lambda t: t[0].loss)
            if e.loss < best[k].loss - 1e-12:
                best[k], xs[k] = e, x
            else:
                h[k] *= 0.5


def local_stage(setup: Setup, design: Stage, settings: Settings) -> Stage:
    """A local search from the ``settings.starts`` best distinct placements of ``design`` (feasible
    ones first; the least infeasible when none is): ``settings.local`` "pattern" (compass search,
    all starts batched: the default) or "nelder-mead" (scipy's bounded Nelder-Mead, the starts on
    the optimiser's threads)."""
    t0 = time.perf_counter()
    if not setup.bounds.free.any() or settings.local_evaluations < 1:
        return Stage("local", (), time.perf_counter() - t0, {"starts": 0, "method": settings.local})
    starts = distinct(list(design.evaluations), settings.starts)
    d = int(setup.bounds.free.sum())
    step = float(min(0.1, 0.5 * len(design.evaluations) ** (-1.0 / d)))
    if settings.local == "pattern":
        evals = _pattern_search(setup, starts, settings.local_evaluations, step, MIN_STEP)
    else:
        with ThreadPoolExecutor(max_workers=max(1, coarse.threads())) as pool:
            runs = list(pool.map(lambda s: _nelder_mead(setup, s, settings.local_evaluations, step), starts))
        evals = [e for r in runs for e in r]
    return Stage(
        "local",
        tuple(evals),
        time.perf_counter() - t0,
        {"starts": len(starts), "method": settings.local, "initial_step": step},
    )
