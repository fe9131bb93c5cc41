"""The vectorised hot path: runs of simple GOTO / RAPID / FEDRAT lines in one go.

:func:`run` is the vectorised equivalent of calling :func:`postproc.cl.moves.goto`,
``rapid`` and ``set_feed`` once per line. Whenever the state is not the plain one (a pending arc,
an active cycle, a new operation) or a line would raise, it takes that line with the one-record
code, so both give the same ToolPath (the tests compare them on every case).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.cl import moves
from postproc.cl.grammar import Record
from postproc.cl.modal import AXIS_TOL, Modal
from postproc.cl.motion import ensure_op
from postproc.cl.sink import Sink
from postproc.cl.toolpath import FEED, RAPID

#: Runs of hot records shorter than this are taken one by one (numpy's fixed cost is larger).
SMALL_RUN = 12


@dataclass(frozen=True)
class HotRecords:
    """Simple records read by the fast path, one row each, in source order.

    ``typ``: 0 GOTO with 3 values, 1 GOTO with 6, 2 RAPID, 3 FEDRAT; ``vals (m, 6)`` GOTO values
    (NaN where absent); ``feed (m,)`` the FEDRAT number and ``factor (m,)`` its m/s per unit;
    ``line (m,)`` the 1-based source line.
    """

    typ: NDArray[np.int8]
    vals: NDArray[np.float64]
    feed: NDArray[np.float64]
    factor: NDArray[np.float64]
    line: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.typ.shape[0])

    @functools.cached_property
    def before(self) -> NDArray[np.int64]:
        """``(m + 1, 3)``: FEDRAT, RAPID and 6-value GOTO rows before each row (prefix counts)."""
        counts = np.zeros((len(self) + 1, 3), np.int64)
        for col, t in enumerate((3, 2, 1)):
            np.add.accumulate(self.typ == t, dtype=np.int64, out=counts[1:, col])
        return counts


def no_hot() -> HotRecords:
    return HotRecords(np.zeros(0, np.int8), np.zeros((0, 6)), np.zeros(0), np.zeros(0), np.zeros(0, np.int64))


#: A record's handler (the interpreter's ``step``).
Step = Callable[[Modal, Record, Sink], Modal]


def take(
    m: Modal,
    h: HotRecords,
    lo: int,
    hi: int,
    out: Sink,
    passive: Sequence[Record] = (),
    step: Step | None = None,
) -> Modal:
    """Rows ``lo..hi`` of ``h`` and the ``passive`` records among them (in line order; records that
    only add events, handled by ``step``): the same result as one record at a time."""
    p = 0
    while lo < hi or p < len(passive):
        if p < len(passive) and (lo >= hi or passive[p].line < h.line[lo]):
            assert step is not None
            m = step(m, passive[p], out)
            p += 1
            continue
        if hi - lo < SMALL_RUN or m.special():
            m = one(m, h, lo, out)
            lo += 1
            continue
        m, bad, p = _run(m, h, lo, hi, out, passive, p, step)
        if bad is None:
            lo = hi
            continue
        m = one(m, h, bad, out)  # raises with the one-record message (or was a false alarm)
        lo = bad + 1
    return m


def one(m: Modal, h: HotRecords, k: int, out: Sink) -> Modal:
    """Row ``k`` with the one-record code."""
    t = int(h.typ[k])
    line = int(h.line[k])
    if t <= 1 and m.last_arc is not None:
        m = m.updated(last_arc=None)  # a GOTO record: a point line after it does not go on along an arc
    if t == 0:
        return moves.goto(m, [float(v) for v in h.vals[k, :3]], line, out)
    if t == 1:
        return moves.goto(m, [float(v) for v in h.vals[k]], line, out)
    if t == 2:
        return moves.rapid(m, line, out)
    return moves.set_feed(m, float(h.feed[k]), float(h.factor[k]), line, out)


def _plain(
    m: Modal,
    h: HotRecords,
    lo: int,
    hi: int,
    out: Sink,
    passive: Sequence[Record],
    p: int,
    step: Step | None,
    xyz: NDArray[np.float64],
) -> tuple[Modal, int | None, int]:
    """``_run`` for rows that are all 3-value GOTOs cut at the current feed and tool axis."""
    lines = h.line[lo:hi]
    m = _passive(m, out, passive, p, int(lines[0]), step)
    p = _next(passive, p, int(lines[0]))
    end = _next(passive, p, int(h.line[hi]) if hi < len(h) else None)
    m = ensure_op(m, out, int(lines[0]))
    count0 = out.count
    out.append_block(xyz, np.tile(np.array(m.axis), (xyz.shape[0], 1)), lines, FEED, m.feed, m.op)
    m = _anchored(m, out, passive, p, end, count0, lines, step)
    last = xyz[-1]
    return m.updated(pos=(float(last[0]), float(last[1]), float(last[2]))), None, end


def _next(passive: Sequence[Record], p: int, line: int | None) -> int:
    """The first passive record from ``p`` on at or after ``line`` (None: the end)."""
    while p < len(passive) and (line is None or passive[p].line < line):
        p += 1
    return p


def _passive(m: Modal, out: Sink, passive: Sequence[Record], p: int, line: int, step: Step | None) -> Modal:
    """The passive records from ``p`` before ``line``, before the run's motions."""
    while p < len(passive) and passive[p].line < line:
        assert step is not None
        m = step(m, passive[p], out)
        p += 1
    return m


def _anchored(
    m: Modal,
    out: Sink,
    passive: Sequence[Record],
    p: int,
    end: int,
    count0: int,
    lines: NDArray[np.int64],
    step: Step | None,
) -> Modal:
    """Passive records ``p..end`` among a run's motions (``lines``, the first at ``count0``): each
    one's events go before the motion that followed it in the file."""
    if p < end:
        assert step is not None
        before = count0 + np.searchsorted(lines, [r.line for r in passive[p:end]])
        for rec, b in zip(passive[p:end], before.tolist(), strict=True):
            out.anchor(b)
            m = step(m, rec, out)
        out.anchor(None)
    return m


def _run(
    m: Modal, h: HotRecords, lo: int, hi: int, out: Sink, passive: Sequence[Record], p: int, step: Step | None
) -> tuple[Modal, int | None, int]:
    """Rows lo..hi in one go up to the first row that would raise, and the passive records from
    ``p`` on that lie before that row; returns the state, that row's index (None when all were
    taken) and the next passive record."""
    n_f, n_r, n_6 = (h.before[hi] - h.before[lo]).tolist()
    if not (n_f or n_r or n_6 or m.rapid_pending) and m.feed > 0:
        # only 3-value GOTOs at the current feed and axis (a 3-axis file between its arcs)
        xyz = h.vals[lo:hi, :3]
        if np.isfinite(xyz).all():
            return _plain(m, h, lo, hi, out, passive, p, step, xyz * m.scale)
    typ = h.typ[lo:hi]
    n = typ.shape[0]
    idx = np.arange(n)
    is_g, is_g6, is_r, is_f = typ <= 1, typ == 1, typ == 2, typ == 3
    vals = h.vals[lo:hi]
    # modal feed: the last FEDRAT before each row, else the current feed
    f_raw = h.feed[lo:hi]
    bad = is_f & ~(np.isfinite(f_raw) & (f_raw > 0))
    f_mps = f_raw * h.factor[lo:hi]
    last_f = np.maximum.accumulate(np.where(is_f, idx, -1))
    feed_at = np.where(last_f >= 0, f_mps[np.maximum(last_f, 0)], m.feed)
    # tool axes (the same arithmetic as motion.unit_axis)
    ax = vals[:, 3:6]
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        nrm = np.sqrt(ax[:, 0] * ax[:, 0] + ax[:, 1] * ax[:, 1] + ax[:, 2] * ax[:, 2])
        ok_axis = np.isfinite(nrm) & (nrm > 0) & (np.abs(nrm - 1.0) <= AXIS_TOL)
        unit_ax = ax / nrm[:, None]
    bad |= is_g6 & ~ok_axis
    if m.multax is False:
        bad |= is_g6
    bad |= is_g & ~np.all(np.isfinite(vals[:, :3]), axis=1)
    # RAPID applies to the next GOTO only
    gpos = np.flatnonzero(is_g)
    cr = np.add.accumulate(is_r, dtype=np.int64)  # (n,) RAPIDs so far (cumsum is slow on bool)
    rapid_g = np.zeros(0, bool)
    feed_g = np.zeros(0)
    if gpos.size:
        prev = np.concatenate(([0], cr[gpos[:-1]]))
        rapid_g = (cr[gpos] - prev) > 0
        rapid_g[0] |= m.rapid_pending
        feed_g = np.where(rapid_g, np.nan, feed_at[gpos])
        bad[gpos] |= ~rapid_g & np.isnan(feed_g)
    first: int | None = None
    cut = n
    if np.any(bad):
        first = int(np.argmax(bad))
        cut = first
        if cut == 0:
            return m, lo, p
    # take rows 0..cut, and the passive records before row cut
    p_end = _next(passive, p, int(h.line[lo + cut]) if cut < n else None)
    ng = int(np.searchsorted(gpos, cut))
    last6 = np.maximum.accumulate(np.where(is_g6[:cut], idx[:cut], -1))
    pos, rapid_line = m.pos, m.rapid_line
    if ng:
        g = gpos[:ng]
        lines = h.line[lo:hi][g]
        # the passive records before the first motion keep their place before the operation's start
        first_line = int(lines[0])
        m = _passive(m, out, passive[:p_end], p, first_line, step)
        p = _next(passive[:p_end], p, first_line)
        l6 = last6[g]
        axes = np.where((l6 >= 0)[:, None], unit_ax[np.maximum(l6, 0)], np.array(m.axis))
        kind = np.where(rapid_g[:ng], RAPID, FEED).astype(np.int8)
        xyz = vals[g, :3] * m.scale
        m = ensure_op(m, out, first_line)
        count0 = out.count
        out.append_block(xyz, axes, lines, kind, feed_g[:ng], m.op)
        m = _anchored(m, out, passive, p, p_end, count0, lines, step)
        p = p_end
        last = xyz[-1]
        pos = (float(last[0]), float(last[1]), float(last[2]))
        rapid_pending = bool(cr[cut - 1] - cr[g[-1]] > 0)
    else:
        while p < p_end:
            assert step is not None
            m = step(m, passive[p], out)
            p += 1
        rapid_pending = m.rapid_pending or bool(cr[cut - 1] > 0)
    if rapid_pending:
        r = np.flatnonzero(is_r[:cut])
        if r.size:
            rapid_line = int(h.line[lo + r[-1]])
    else:
        rapid_line = 0
    axis = m.axis
    k6 = int(last6[-1])
    if k6 >= 0:
        a = unit_ax[k6]
        axis = (float(a[0]), float(a[1]), float(a[2]))
    feed = m.feed
    kf = int(last_f[cut - 1])
    if kf >= 0:
        feed = float(f_mps[kf])
    m = m.updated(pos=pos, rapid_line=rapid_line, axis=axis, feed=feed)
    return m, None if first is None else lo + first, p
