"""Exact dynamic programmes over the γ grid of one segment (docs/method.md §5).

A segment of L points, a γ grid of M values (circular: [−180°, 180°)), per point and grid value a
stiffness ``κ (L, M)`` float32 (NaN = infeasible pose) and transition masks ``masks (L, M)`` uint64:
bit ``k`` of ``masks[j, g]`` is set when the predecessor ``g' = g + k − D`` (mod M) at point j−1 may
be followed by g at point j: ``|Δγ| ≤ D`` grid steps (``D = floor(Δγ_max / step)``) and every
joint step ``|Δθ_i| ≤ v_max,i·Δt`` (``step_masks``).  ``masks[0]`` is ignored (a segment starts with a
PTP: any feasible γ).

Objectives:

* ``sum`` (the paper's): maximise Σ_j κ_j(γ_j) − ε·Σ|Δγ_j| (ε a tiny penalty per grid step, so that
  flat stretches do not dither) — Viterbi ``V_j(g) = κ_j(g) + max_{g'} (V_{j−1}(g') − ε|g − g'|)``.
* ``maxmin`` (ours): maximise the worst κ along the path, then the sum: a bottleneck Viterbi
  ``W_j(g) = min(κ_j(g), max_{g'} W_{j−1}(g'))`` gives the best achievable worst value τ exactly,
  then the sum programme runs with every κ < τ treated as infeasible (lexicographic optimum).

Everything is vectorised over a leading batch axis (IK branches) and over the grid; the only loop is
over the points.  Memory is O(B·L·M) small numbers: back-pointers int8 (offset k).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

F32 = NDArray[np.float32]
MASK = NDArray[np.unsignedinteger]
NEG = np.float32(-np.inf)


def band(dgamma_max: float, gamma_step: float) -> int:
    """``D``: the number of grid steps of the largest allowed |Δγ| (at most 31)."""
    return int(min(31, np.floor(dgamma_max / gamma_step + 1e-9)))


def mask_dtype(D: int) -> type[np.unsignedinteger]:
    """The smallest unsigned integer with 2D+1 bits."""
    K = 2 * D + 1
    return np.uint16 if K <= 16 else (np.uint32 if K <= 32 else np.uint64)


#: float32 rounding allowance on joint steps (rad): the masks are conservative by this much.
STEP_SLACK = 2e-6


def _dist(x: NDArray[np.floating], y: NDArray[np.floating], wide: bool) -> NDArray[np.floating]:
    d = np.abs(x - y)
    return np.minimum(d, np.float32(2 * np.pi) - d) if wide else d


def step_masks(
    q_prev: NDArray[np.floating],
    q: NDArray[np.floating],
    lim: NDArray[np.floating],
    wide: NDArray[np.bool_],
    D: int,
) -> MASK:
    """Transition masks between consecutive points, for one branch.

    ``q_prev (6, L, M)`` the joint values at points j−1, ``q (6, L, M)`` at points j (canonical
    representatives, NaN where unreachable), ``lim (L, 6)`` the allowed step per joint
    (v_max,i·Δt_j), ``wide (6,)`` joints compared modulo 2π (their ±360° twins: no wind-up; the
    plan is unwrapped continuously afterwards) -> ``(L, M)`` bit masks (see module), computed in
    float32 and conservative by ``STEP_SLACK``.

    Speed: for joint i and point j, ``|q_j(g) − q_{j−1}(g')| ≤ max_g |q_j(g) − q_{j−1}(g)| +
    D · max_g |q_{j−1}(g+1) − q_{j−1}(g)|`` for every |g − g'| ≤ D (triangle inequality along the
    grid, in the circle metric for wide joints); where that bound is within the limit the joint
    cannot forbid any transition of the point and the 2D+1 comparisons are skipped.
    """
    _, L, M = q.shape
    dtype = mask_dtype(D)
    K = 2 * D + 1
    lim32 = (np.asarray(lim, dtype=np.float64) - STEP_SLACK).astype(np.float32)  # (L, 6)
    # allow[k, j, g]: every joint allows predecessor g + k − D; the joints' comparisons are ANDed
    # as booleans and packed into bits once at the end
    allow: NDArray[np.bool_] | None = None
    for i in range(6):
        A = np.asarray(q[i], dtype=np.float32)  # no copy when float32 already (read only here)
        Bp = np.asarray(q_prev[i], dtype=np.float32)
        w = bool(wide[i])
        # slope over the circular grid (includes the step from the last γ back to the first)
        slope = _dist(Bp, np.roll(Bp, -1, axis=1), w).max(axis=1)
        bound = _dist(A, Bp, w).max(axis=1) + np.float32(D) * slope
        with np.errstate(invalid="ignore"):
            rows = np.flatnonzero(~(bound <= lim32[:, i]))
        if rows.size == 0:
            continue
        if allow is None:
            allow = np.ones((K, L, M), dtype=bool)
        whole = rows.size == L
        a, bp, li = (A, Bp, lim32[:, i, None]) if whole else (A[rows], Bp[rows], lim32[rows, i][:, None])
        for k, bpk in enumerate(shifted(bp, D)):  # bpk[:, g] = bp[:, g + k − D]
            with np.errstate(invalid="ignore"):
                ok = _dist(a, bpk, w) <= li
            if whole:
                allow[k] &= ok
            else:
                allow[k, rows] &= ok
    if allow is None:
        return np.full((L, M), (1 << K) - 1, dtype=dtype)
    out = allow[0].astype(dtype)
    for k in range(1, K):
        out |= allow[k].astype(dtype) << dtype(k)
    return out


def _unpack(bits: MASK, K: int) -> NDArray[np.bool_]:
    """``(..., M)`` uint64 -> ``(..., M, K)`` bool."""
    return ((bits[..., None] >> np.arange(K, dtype=bits.dtype)) & bits.dtype.type(1)).astype(bool)


_WINDOW_INDEX: dict[tuple[int, int], NDArray[np.intp]] = {}


def _window_index(M: int, D: int) -> NDArray[np.intp]:
    key = (M, D)
    idx = _WINDOW_INDEX.get(key)
    if idx is None:
        idx = (np.arange(M)[:, None] + np.arange(-D, D + 1)[None, :]) % M
        _WINDOW_INDEX[key] = idx
    return idx


def _windows(V: F32, D: int) -> F32:
    """``V (..., M)`` -> ``(..., M, 2D+1)`` with ``[..., g, k] = V[..., (g + k − D) mod M]``."""
    return V[..., _window_index(V.shape[-1], D)]


def shifted(X: NDArray[np.floating], D: int) -> list[NDArray[np.floating]]:
    """``X (L, M)`` -> the 2D+1 views ``X[:, (g + k − D) mod M]`` (k = 0..2D), without copies."""
    M = X.shape[1]
    ext = np.concatenate([X[:, M - D :], X, X[:, :D]], axis=1) if D else X
    return [ext[:, k : k + M] for k in range(2 * D + 1)]


def _planes(V: F32, D: int, ext: F32) -> F32:
    """``V (B, M)`` -> the read-only view ``(2D+1, B, M)`` with ``[k, b, g] = V[b, (g + k − D) mod M]``
    (``_windows`` with the offset first), through ``ext (B, M + 2D)`` (overwritten)."""
    B, M = V.shape
    ext[:, D : D + M] = V
    ext[:, :D] = V[:, M - D :]
    ext[:, M + D :] = V[:, :D]
    step = ext.strides[1]
    return np.lib.stride_tricks.as_strided(
        ext, shape=(2 * D + 1, B, M), strides=(step, ext.strides[0], step), writeable=False
    )


#: the widest band (2D + 1 offsets) whose additive masks are read from a table of every mask value
#: (2^K entries of K float32: 4 MiB at 16) instead of unpacked bit by bit (4× faster on the 20k
#: bench: 11 offsets)
TABLE_BITS = 16
_TABLES: dict[tuple[int, bytes], F32] = {}


def _table(K: int, pen: F32) -> F32:
    """``(K, 2^K)`` float32: ``[k, bits] = −pen[k]`` where bit k of ``bits`` is set, −inf else."""
    key = (K, pen.tobytes())
    table = _TABLES.get(key)
    if table is None:
        if len(_TABLES) >= 8:
            _TABLES.clear()
        bits = ((np.arange(1 << K)[None, :] >> np.arange(K)[:, None]) & 1).astype(bool)
        table = np.where(bits, -pen[:, None], NEG).astype(np.float32)
        _TABLES[key] = table
    return table


def _offset_planes(masks: MASK, K: int, pen: F32) -> F32:
    """``masks (B, c, M)`` -> ``(K, c, B, M)`` float32, the additive masks (``_additive``) with the
    offsets first, so that the max over them is a fast elementwise reduction."""
    B, c, M = masks.shape
    if K > TABLE_BITS:
        return np.ascontiguousarray(_additive(masks, K, pen).transpose(3, 1, 0, 2))
    table = _table(K, pen)
    idx = masks.transpose(1, 0, 2).astype(np.intp)  # (c, B, M)
    idx &= (1 << K) - 1
    out = np.empty((K, c, B, M), dtype=np.float32)
    for k in range(K):
        np.take(table[k], idx, out=out[k])
    return out


CHUNK_ELEMENTS = 1 << 21  # float32 elements of the unpacked masks held at once (8 MB)


def _chunk(B: int, M: int, K: int) -> int:
    """Points whose masks are unpacked at once."""
    return max(4, min(256, CHUNK_ELEMENTS // max(1, B * M * K)))


def _additive(masks: MASK, K: int, pen: NDArray[np.float32]) -> NDArray[np.float32]:
    """``masks (..., c, M)`` -> ``(..., c, M, K)`` float32: ``−pen[k]`` where bit k is set, −inf
    elsewhere (added to the predecessor window instead of a select)."""
    return np.where(_unpack(masks, K), -pen, NEG).astype(np.float32)


#: rows between the forward values a kept programme holds (``Forward``): a resumed one starts
#: at the last of them before its first changed row, so it solves at most this many rows more than
#: the changed ones (4 / CHECKPOINT bytes per (row, γ) kept: 0.25 at 16, besides 1 of back-pointers)
CHECKPOINT = 16


@dataclass(frozen=True)
class Forward:
    """What a solved segment's programme keeps so that it can be resumed at a changed row instead
    of solved again from its start: the value at rows < r depends only on κ and masks of rows < r.

    ``feasible (L, ceil(M / 8))`` uint8 the γ it counted as feasible per row, bit-packed along γ (κ
    not NaN and not below ``floor``); ``saved (ceil(L / CHECKPOINT) - 1, M)`` float32 the forward
    value ``V`` (sum) or ``W`` (bottleneck) at rows CHECKPOINT, 2·CHECKPOINT, …; ``back (L, M)``
    int8 the back-pointers (sum; None for the bottleneck); ``value``, ``path (L,)`` and the packed
    reach ``reach (L, ceil(M / 8))`` uint8 its result (sum; None for the bottleneck), and the
    programme's parameters (``D``, ``penalty``, ``objective``, ``floor``).

    Resuming is exact only where κ and the masks of the rows before the first changed row are
    those it was solved on: the caller's guarantee for the masks and the κ values; the feasibility
    is compared here (``first_change``)."""

    feasible: NDArray[np.uint8]
    saved: F32
    back: NDArray[np.int8] | None
    value: float
    path: NDArray[np.int64] | None
    reach: NDArray[np.uint8] | None
    D: int
    penalty: float
    objective: str
    floor: float | None

    @property
    def nbytes(self) -> int:
        arrays = (self.feasible, self.saved, self.back, self.path, self.reach)
        return sum(a.nbytes for a in arrays if a is not None)


def _checkpoints(L: int) -> int:
    """The rows of a segment of ``L`` points whose forward values a ``Forward`` keeps: CHECKPOINT,
    2·CHECKPOINT, … below L."""
    return max(0, -(-L // CHECKPOINT) - 1)


def forward_bytes(L: int, M: int, objective: str) -> int:
    """Bytes of the ``Forward`` of a segment of ``L`` points on an ``M``-value grid (at most)."""
    packed = L * ((M + 7) // 8)
    saved = _checkpoints(L) * M * 4
    if objective == "maxmin":
        return packed + saved
    return 2 * packed + saved + L * M + L * 8


def _feasible_bits(kappa: F32, floor: float | None) -> NDArray[np.uint8]:
    """``kappa (L, M)`` -> ``(L, ceil(M / 8))`` the feasible γ per row (as the programmes count
    them: κ not NaN and not below ``floor``), bit-packed along γ."""
    ok = ~np.isnan(kappa)
    if floor is not None:
        ok &= ~(kappa < np.float32(floor))
    return np.packbits(ok, axis=1)


def first_change(forward: Forward, kappa: F32) -> int:
    """The first row of ``kappa (L, M)`` whose feasible γ differ from those ``forward`` was solved
    on (L if none): the row a resumed programme must solve again from."""
    now = _feasible_bits(kappa, forward.floor)
    diff = np.flatnonzero((now != forward.feasible).any(axis=1))
    return int(diff[0]) if diff.size else int(kappa.shape[0])


def _resumable(forward: Forward | None, kappa: F32, D: int, penalty: float, objective: str,
               floor: float | None) -> bool:
    return (
        forward is not None
        and forward.feasible.shape == (kappa.shape[0], (kappa.shape[1] + 7) // 8)
        and forward.saved.shape[1] == kappa.shape[1]
        and forward.D == D
        and forward.penalty == penalty
        and forward.objective == objective
        and forward.floor == floor
    )


def _start_row(r: int) -> int:
    """The row a programme whose first changed row is ``r`` (≥ 1) resumes after: the last row
    with a kept value before r (0: from the segment's start, whose value is its κ)."""
    return CHECKPOINT * ((r - 1) // CHECKPOINT)


def _start_values(
    kap: F32, start: NDArray[np.int64] | None, saved: F32 | None, name: str
) -> tuple[NDArray[np.int64], F32]:
    """``kap (B, L, M)`` (−inf where infeasible) -> ``(start rows (B,), the forward values to go on
    from (B, M))``: a row's κ at point 0, or the values kept at its resume row (``saved``)."""
    B = kap.shape[0]
    starts = np.zeros(B, dtype=np.int64) if start is None else np.asarray(start, dtype=np.int64)
    if np.any(np.diff(starts) < 0):
        raise ValueError(f"{name}: start rows must be ascending")
    V = kap[:, 0].copy()
    for b in np.flatnonzero(starts > 0).tolist():
        assert saved is not None
        V[b] = saved[b, starts[b] // CHECKPOINT - 1]
    return starts, V


def viterbi_sum(
    kappa: F32,
    masks: MASK,
    D: int,
    penalty: float,
    floor: float | None = None,
    reach: NDArray[np.bool_] | None = None,
    *,
    start: NDArray[np.int64] | None = None,
    back: NDArray[np.int8] | None = None,
    saved: F32 | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Sum objective over a segment, for a batch: ``kappa (B, L, M)``, ``masks (B, L, M)``.

    ``floor``: κ below it counts as infeasible (the maxmin programme's second stage).
    ``reach (B, L, M)``: if given, filled with ``V_j(g) > −inf`` — the states reachable from the
    segment start (``reachable`` when ``floor`` is None).
    Resuming (``start (B,)`` rows, ascending; default all 0): row ``b`` is solved from row
    ``start[b] + 1`` on, from the forward values kept at row ``start[b]`` (``saved[b, start[b] //
    CHECKPOINT - 1]``, a multiple of ``CHECKPOINT``), with its back-pointers ``back[b, :start[b] +
    1]`` and reach ``reach[b, :start[b] + 1]`` as the caller filled them. ``back (B, L, M)`` int8
    and ``saved (B, ceil(L / CHECKPOINT) - 1, M)`` float32, if given, are filled with the
    back-pointers and the values at rows CHECKPOINT, 2·CHECKPOINT, … (what a later call resumes
    from). The values are the same numbers as solved from the start.
    Returns ``(value (B,), path (B, L))``: the optimum of Σκ − penalty·Σ|Δg| (−inf and path −1
    where no feasible sequence exists) and the grid index per point.
    """
    B, L, M = kappa.shape
    K = 2 * D + 1
    idx = _window_index(M, D)
    pen = (penalty * np.abs(np.arange(K) - D)).astype(np.float32)
    kap = np.where(np.isnan(kappa), NEG, kappa).astype(np.float32)
    if floor is not None:
        kap[kap < np.float32(floor)] = NEG
    starts, V = _start_values(kap, start, saved, "viterbi_sum")
    back = np.zeros((B, L, M), dtype=np.int8) if back is None else back
    if reach is not None:
        fresh = starts == 0
        reach[fresh, 0] = V[fresh] > NEG
    chunk = _chunk(B, M, K)
    # Fast form (offsets first, max by an elementwise reduction, the first offset that attains it
    # by a comparison): the same numbers as argmax / max over the last axis whenever no candidate
    # is NaN, which needs a +inf κ (+inf + −inf); otherwise the plain form.
    fast = D < M and not np.isposinf(kap).any()
    ext = np.empty((B, M + 2 * D), dtype=np.float32)
    first = int(starts.min(initial=0)) + 1 if B else 1
    for c0 in range(first, L, chunk):
        c1 = min(L, c0 + chunk)
        # the rows of the batch that are solved somewhere in this chunk: those resumed before c1 − 1
        live = int(np.searchsorted(starts, c1 - 1, side="left"))
        if fast:
            addT = _offset_planes(masks[:live, c0:c1], K, pen)  # (K, c, live, M)
        else:
            add = _additive(masks[:live, c0:c1], K, pen)  # (live, c, M, K)
        for j in range(c0, c1):
            n = int(np.searchsorted(starts, j, side="left"))  # the rows solved at row j
            Vn = V[:n]
            if fast:
                cand = _planes(Vn, D, ext[:n]) + addT[:, j - c0, :n]  # (K, n, M)
                best = np.maximum.reduce(cand, axis=0)  # (n, M)
                back[:n, j] = np.argmax(cand == best, axis=0)
            else:
                cand = Vn[:, idx] + add[:n, j - c0]  # (n, M, K)
                back[:n, j] = np.argmax(cand, axis=-1)
                best = cand.max(axis=-1)
            V[:n] = kap[:n, j] + best
            if reach is not None:
                reach[:n, j] = V[:n] > NEG
            if saved is not None and j % CHECKPOINT == 0:
                saved[:n, j // CHECKPOINT - 1] = V[:n]
    end = np.argmax(V, axis=-1)
    value = V[np.arange(B), end].astype(np.float64)
    path = np.empty((B, L), dtype=np.int64)
    path[:, -1] = end
    rows = np.arange(B)
    for j in range(L - 1, 0, -1):
        g = path[:, j]
        path[:, j - 1] = (g + back[rows, j, g].astype(np.int64) - D) % M
    path[~np.isfinite(value)] = -1
    return value, path


def bottleneck(
    kappa: F32,
    masks: MASK,
    D: int,
    *,
    start: NDArray[np.int64] | None = None,
    saved: F32 | None = None,
) -> NDArray[np.float64]:
    """The best achievable worst κ along a segment (B,) (−inf if no feasible sequence exists).
    ``start``, ``saved``: resuming from and keeping the forward values ``W``, as in
    ``viterbi_sum``."""
    B, L, M = kappa.shape
    K = 2 * D + 1
    idx = _window_index(M, D)
    zero = np.zeros(K, dtype=np.float32)
    kap = np.where(np.isnan(kappa), NEG, kappa).astype(np.float32)
    starts, W = _start_values(kap, start, saved, "bottleneck")
    chunk = _chunk(B, M, K)
    ext = np.empty((B, M + 2 * D), dtype=np.float32)
    first = int(starts.min(initial=0)) + 1 if B else 1
    for c0 in range(first, L, chunk):
        c1 = min(L, c0 + chunk)
        live = int(np.searchsorted(starts, c1 - 1, side="left"))
        if D < M:
            addT = _offset_planes(masks[:live, c0:c1], K, zero)  # (K, c, live, M)
        else:
            add = _additive(masks[:live, c0:c1], K, zero)  # (live, c, M, K)
        for j in range(c0, c1):
            n = int(np.searchsorted(starts, j, side="left"))
            if D >= M:  # windows wider than the grid: the plain gather
                W[:n] = np.minimum(kap[:n, j], (W[:n][:, idx] + add[:n, j - c0]).max(axis=-1))
            else:
                # max over the offsets as an elementwise reduction (NaN propagates as in .max)
                best = np.maximum.reduce(_planes(W[:n], D, ext[:n]) + addT[:, j - c0, :n], axis=0)
                W[:n] = np.minimum(kap[:n, j], best)
            if saved is not None and j % CHECKPOINT == 0:
                saved[:n, j // CHECKPOINT - 1] = W[:n]
    return W.max(axis=-1).astype(np.float64)


def reachable(kappa: F32, masks: MASK, D: int) -> NDArray[np.bool_]:
    """``(L, M)`` True where a feasible pose can be reached from the segment start through feasible
    poses and allowed transitions (False where only the joint steps make it unusable)."""
    L, M = kappa.shape
    K = 2 * D + 1
    idx = _window_index(M, D)
    zero = np.zeros(K, dtype=np.float32)
    feas = np.where(np.isnan(kappa), NEG, np.float32(0))
    R = feas[0].copy()
    out = np.zeros((L, M), dtype=bool)
    out[0] = np.isfinite(R)
    chunk = _chunk(1, M, K)
    for c0 in range(1, L, chunk):
        c1 = min(L, c0 + chunk)
        add = _additive(masks[c0:c1], K, zero)
        for j in range(c0, c1):
            R = feas[j] + (R[idx] + add[j - c0]).max(axis=-1)
            out[j] = R == 0
    return out


#: one programme's result in ``solve_many``: value, γ path ``(L,)`` and reachable γ ``(L, M)``
#: (``sum`` only)
Solution = tuple[float, NDArray[np.int64] | None, NDArray[np.bool_] | None]


def solve_many(
    jobs: list[tuple[F32, MASK]],
    D: int,
    penalty: float,
    objective: str,
    floor: float | None = None,
) -> list[Solution]:
    """Solve many independent segments at once: ``jobs`` of ``(kappa (L, M), masks (L, M))``.

    Segments of similar length (within a factor 2) are padded to a common length and solved as
    one batch, so the point loop runs once per bucket instead of once per segment.  Padding is
    transparent: κ = 0 (sum) or +inf (bottleneck) and only the "stay" transition allowed, so a
    value and path are those of the segment itself.  Returns per job ``(value, path, reach)`` —
    for ``objective == "maxmin"`` the bottleneck value and no path; for ``"sum"`` the Viterbi
    value, path and reachable states (``viterbi_sum``).
    """
    return [sol for sol, _, _ in solve_kept(jobs, D, penalty, objective, floor)]


def solve_kept(
    jobs: list[tuple[F32, MASK]],
    D: int,
    penalty: float,
    objective: str,
    floor: float | None = None,
    resume: list[Forward | None] | None = None,
    keep: list[bool] | None = None,
) -> list[tuple[Solution, Forward | None, int]]:
    """``solve_many`` that resumes and keeps programmes: ``resume[i]`` the ``Forward`` job i was
    solved with before (or None), on the same masks and κ values where feasible (the caller's
    guarantee; its feasibility may have changed since: the job resumes at its first changed row,
    ``first_change``, or is solved from its start where the forward state does not fit it);
    ``keep[i]``: return job i's ``Forward`` (default none). -> per job ``(solution, forward or
    None, rows solved)`` (the rows of the programme the job took: L from its start, fewer
    resumed, 0 where nothing changed). A job whose κ holds +inf is neither resumed nor kept
    (the programmes' two forms differ there). The solutions are those of ``solve_many``, bit
    for bit."""
    empty: tuple[Solution, Forward | None, int] = ((-np.inf, None, None), None, 0)
    out = [empty] * len(jobs)
    if not jobs:
        return out
    wants = [False] * len(jobs) if keep is None else keep
    lengths = np.array([k.shape[0] for k, _ in jobs])
    # the row each job resumes after (−1: nothing changed, its kept result is its result)
    start = np.zeros(len(jobs), dtype=np.int64)
    usable: list[Forward | None] = [None] * len(jobs)
    asked = resume is not None or any(wants)
    exact = [asked and not np.isposinf(k).any() for k, _ in jobs]
    for i, (k, _) in enumerate(jobs):
        fw = None if resume is None else resume[i]
        if fw is None or not exact[i] or not _resumable(fw, k, D, penalty, objective, floor):
            continue
        r = first_change(fw, k)
        if r >= k.shape[0]:
            # nothing it was solved on changed: its result as it was
            was = None if fw.reach is None else np.unpackbits(fw.reach, axis=1, count=k.shape[1]).astype(bool)
            sol: Solution = (fw.value, None if fw.path is None else fw.path.copy(), was)
            out[i] = (sol, fw if wants[i] else None, 0)
            start[i] = -1
            continue
        if r >= 1:
            start[i] = _start_row(r)
            usable[i] = fw
    def kept(
        kappa: F32, values: F32, value: float, back_rows: NDArray[np.int8] | None = None,
        path: NDArray[np.int64] | None = None, reach_rows: NDArray[np.bool_] | None = None,
    ) -> Forward:
        """The ``Forward`` of a job just solved (``back_rows``, ``path``, ``reach_rows``: sum only)."""
        return Forward(
            feasible=_feasible_bits(kappa, floor), saved=values.copy(),
            back=None if back_rows is None else back_rows.copy(), value=value,
            path=None if path is None else path.copy(),
            reach=None if reach_rows is None else np.packbits(reach_rows, axis=1),
            D=D, penalty=penalty, objective=objective, floor=floor,
        )

    todo = np.flatnonzero(start >= 0)
    bucket = np.floor(np.log2(np.maximum(lengths, 1))).astype(int)
    for bk in np.unique(bucket[todo]).tolist():
        sel = todo[bucket[todo] == bk]
        members = sel[np.argsort(start[sel], kind="stable")].tolist()  # ascending resume rows
        Lmax = int(lengths[members].max())
        M = jobs[members[0]][0].shape[1]
        stay = jobs[members[0]][1].dtype.type(1 << D)
        pad_k = np.float32(np.inf) if objective == "maxmin" else np.float32(0.0)
        B = len(members)
        K = np.full((B, Lmax, M), pad_k, dtype=np.float32)
        Mk = np.full((B, Lmax, M), stay, dtype=jobs[members[0]][1].dtype)
        for row, i in enumerate(members):
            k, m = jobs[i]
            K[row, : k.shape[0]] = k
            Mk[row, : k.shape[0]] = m
        st = start[members]
        saving = any(wants[i] and exact[i] for i in members) or bool(st.any())
        saved = np.zeros((B, _checkpoints(Lmax), M), dtype=np.float32) if saving else None
        for row, i in enumerate(members):
            fw = usable[i]
            if fw is not None and saved is not None:
                n = int(st[row]) // CHECKPOINT
                saved[row, :n] = fw.saved[:n]
        if objective == "maxmin":
            vals = bottleneck(K, Mk, D, start=st, saved=saved)
            for row, i in enumerate(members):
                L = int(lengths[i])
                fw = None
                if wants[i] and exact[i] and saved is not None:
                    fw = kept(jobs[i][0], saved[row, : _checkpoints(L)], float(vals[row]))
                out[i] = ((float(vals[row]), None, None), fw, L - int(st[row]))
            continue
        reach = np.zeros(K.shape, dtype=bool)
        back = np.zeros((B, Lmax, M), dtype=np.int8)
        for row, i in enumerate(members):
            fw = usable[i]
            if fw is not None:
                s = int(st[row]) + 1
                assert fw.back is not None and fw.reach is not None
                back[row, :s] = fw.back[:s]
                reach[row, :s] = np.unpackbits(fw.reach[:s], axis=1, count=M).astype(bool)
        vals, paths = viterbi_sum(
            K, Mk, D, penalty, floor=floor, reach=reach, start=st, back=back, saved=saved
        )
        for row, i in enumerate(members):
            L = int(lengths[i])
            sol = (float(vals[row]), paths[row, :L].copy(), reach[row, :L].copy())
            fw = None
            if wants[i] and exact[i] and saved is not None:
                fw = kept(jobs[i][0], saved[row, : _checkpoints(L)], sol[0], back[row, :L], sol[1], sol[2])
            out[i] = (sol, fw, L - int(st[row]))
    return out


def path_kappa(kappa: F32, path: NDArray[np.int64]) -> NDArray[np.float64]:
    """``kappa (L, M)``, ``path (L,)`` -> κ along the path (NaN where path is −1)."""
    out = np.full(path.shape, np.nan)
    ok = path >= 0
    out[ok] = kappa[np.flatnonzero(ok), path[ok]]
    return out
