"""The baselines' paths over the γ grid of one segment, on the same robot, path, constraints and
branch as the plan (``postproc.optimise.baselines`` evaluates them): greedy point by point, one
constant γ (what a simple post does), minimum weighted joint motion (Descartes / RoboDK style).
The arrays are those of ``postproc.optimise.dp``: ``kappa (L, M)`` float32 (NaN infeasible),
``masks (L, M)`` the transition bits of predecessor ``g + k − D``."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from postproc.optimise import dp
from postproc.optimise.dp import F32, MASK


def greedy(kappa: F32, masks: MASK, D: int) -> NDArray[np.int64]:
    """Point by point: the stiffest feasible γ at the first point, then at each next point the
    stiffest γ reachable from the previous choice.  When it gets stuck (no reachable feasible γ)
    the point is marked −1 and the search restarts at the next point with any feasible γ."""
    L, M = kappa.shape
    kap = np.where(np.isnan(kappa), -np.inf, kappa.astype(np.float64))
    path = np.full(L, -1, dtype=np.int64)
    prev = -1
    offs = np.arange(-D, D + 1)
    for j in range(L):
        if prev < 0:
            g = int(np.argmax(kap[j]))
            if np.isfinite(kap[j, g]):
                path[j] = prev = g
            continue
        # candidates g = prev - shift for shift = k - D: predecessor prev = g + shift
        gs = (prev - offs) % M
        ks = offs + D  # bit index of predecessor shift (prev - g) = offs
        bits = (masks[j, gs].astype(np.int64) >> ks) & 1
        ok = bits.astype(bool) & np.isfinite(kap[j, gs])
        if not ok.any():
            prev = -1
            g = int(np.argmax(kap[j]))
            if np.isfinite(kap[j, g]):
                path[j] = prev = g
            continue
        vals = np.where(ok, kap[j, gs] - 1e-9 * np.abs(offs), -np.inf)
        g = int(gs[int(np.argmax(vals))])
        path[j] = prev = g
    return path


def best_constant(kappa: F32, masks: MASK, D: int) -> NDArray[np.int64]:
    """One γ for the whole segment (what a simple post does): the feasible constant γ (every pose
    feasible and every joint step within limits at Δγ = 0) with the largest Σκ; −1 if none."""
    L, M = kappa.shape
    ok = ~np.isnan(kappa)
    if L > 1:
        stay = ((masks[1:].astype(np.int64) >> D) & 1).astype(bool)
        ok_all = ok.all(axis=0) & stay.all(axis=0)
    else:
        ok_all = ok.all(axis=0)
    if not ok_all.any():
        return np.full(L, -1, dtype=np.int64)
    total = np.where(ok_all, np.nansum(kappa.astype(np.float64), axis=0), -np.inf)
    return np.full(L, int(np.argmax(total)), dtype=np.int64)


def min_motion(blocks: Iterable[tuple[NDArray[np.float32], NDArray[np.bool_]]], D: int) -> NDArray[np.int64]:
    """Minimum weighted joint motion (Descartes / RoboDK style): minimise Σ_j cost_j(g', g) over
    feasible sequences.  ``blocks`` yields consecutive pieces of the segment: ``cost (Lb, 2D+1, M)``
    float32, the transition cost from predecessor ``g + k − D`` (inf where not allowed; ignored for
    the segment's first point, whose γ is free) and ``feasible (Lb, M)``.  Returns the grid index
    per point, −1 everywhere if infeasible."""
    INF = np.float32(np.inf)
    backs: list[NDArray[np.int8]] = []
    C: NDArray[np.float32] | None = None
    ext = win = cand = k = None
    for cost, feasible in blocks:
        Lb, M = feasible.shape
        if ext is None:
            # C[(g + k − D) mod M] for all (k, g) as a strided view of C extended by D each side
            ext = np.empty(M + 2 * D, dtype=np.float32)
            win = np.lib.stride_tricks.as_strided(ext, (2 * D + 1, M), (ext.itemsize, ext.itemsize))
            cand = np.empty((2 * D + 1, M), dtype=np.float32)
            k = np.empty(M, dtype=np.intp)
        assert win is not None and cand is not None and k is not None
        back = np.zeros((Lb, M), dtype=np.int8)
        infeasible = ~feasible
        for j in range(Lb):
            if C is None:
                C = np.where(feasible[j], np.float32(0), INF).astype(np.float32)
                continue
            ext[D : D + M] = C
            ext[:D] = C[M - D :]
            ext[D + M :] = C[:D]
            np.add(win, cost[j], out=cand)  # (K, M)
            np.argmin(cand, axis=0, out=k)
            back[j] = k
            np.min(cand, axis=0, out=C)
            C[infeasible[j]] = INF
        backs.append(back)
    if C is None:
        return np.zeros(0, dtype=np.int64)
    allback = np.concatenate(backs)
    L, M = allback.shape
    path = np.full(L, -1, dtype=np.int64)
    end = int(np.argmin(C))
    if not np.isfinite(C[end]):
        return path
    path[-1] = end
    for j in range(L - 1, 0, -1):
        g = path[j]
        path[j - 1] = (g + int(allback[j, g]) - D) % M
    return path


def motion_cost(
    q_prev: NDArray[np.floating],
    q: NDArray[np.floating],
    weights: NDArray[np.floating],
    wide: NDArray[np.bool_],
    masks: MASK,
    D: int,
) -> NDArray[np.float32]:
    """``(L, 2D+1, M)`` float32 Σ_i w_i|Δq_i| from predecessor ``g + k − D`` to g (inf where the
    mask forbids it); ``q_prev, q (6, L, M)``. Summed per shift k over the joints in order, in
    preallocated (L, M) buffers (the same float32 sums as joint by joint)."""
    _, L, M = q.shape
    K = 2 * D + 1
    out = np.empty((L, K, M), dtype=np.float32)
    A = q.astype(np.float32)
    shifted = [dp.shifted(q_prev[i].astype(np.float32), D) for i in range(6)]
    w = [np.float32(weights[i]) for i in range(6)]
    acc, d, e = (np.empty((L, M), dtype=np.float32) for _ in range(3))
    two_pi = np.float32(2 * np.pi)
    for k in range(K):
        acc.fill(0.0)
        for i in range(6):
            np.subtract(A[i], shifted[i][k], out=d)
            np.abs(d, out=d)
            if wide[i]:
                np.subtract(two_pi, d, out=e)
                np.minimum(d, e, out=d)
            d *= w[i]
            acc += d
        out[:, k] = acc
    one = masks.dtype.type(1)
    ok = ((masks[:, None, :] >> np.arange(K, dtype=masks.dtype)[None, :, None]) & one).astype(bool)
    out[~(ok & np.isfinite(out))] = np.inf
    return out
