"""Where the CL interpreter's output goes: motions, events, operations and warnings.

:class:`Sink` is append-only for the record handlers: they add motions (one at a time or as
numpy blocks), events and warnings, open operations and amend the current one while it has no
motion yet. It also carries the :class:`Context` of the read (file name, texts, tolerance) and
makes the errors, so that every message names file:line:col with the source line and a caret.
:meth:`Sink.toolpath` freezes everything into the :class:`~postproc.cl.toolpath.ToolPath`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.cl.grammar import Param, Record
from postproc.cl.lexer import Statements, source_line
from postproc.cl.modal import MM, Vec3
from postproc.cl.toolpath import Event, Operation, ToolPath
from postproc.errors import ClsfError


def fmt(p: Param) -> str:
    """A parameter as text (numbers in the shortest form)."""
    if isinstance(p, float):
        return f"{p:g}"
    return "" if p is None else p


@dataclass(frozen=True)
class Context:
    """What a read is about: ``file`` (name for messages), ``text`` (the parsed text, for record
    spans), ``statements`` (the joined statements, see :mod:`postproc.cl.lexer`), ``source`` (the
    file's text, for error context), the default chord tolerance ``tol`` (m), the length ``units``
    the records start in, the ``notes`` found before reading them (``(line, warning)``) and the
    ``dialect`` (``"nx"``: CIRCLE axes as NX writes them), see :mod:`postproc.cl.prescan`."""

    file: str
    text: str
    statements: Statements
    source: str
    tol: float = 0.01 * MM
    units: str = "mm"
    notes: tuple[tuple[int, str], ...] = ()
    dialect: str = "apt"

    def error(self, line: int, message: str, at: str | None = None) -> ClsfError:
        """The error for the statement at ``line``: file:line:column with the source line and a
        caret under the first ``at`` after the record word (case-insensitive) if given and found
        there, else under the record. A value on a continuation line is shown on its own line."""
        stmt = source_line(self.statements.text, line)
        column = len(stmt) - len(stmt.lstrip()) + 1
        if at:
            slash = stmt.find("/", column - 1)
            k = stmt.upper().find(at.upper(), column - 1 if slash < 0 else slash + 1)
            if k >= 0:
                column = k + 1
        line, column = self.statements.position(line, column)
        return ClsfError(self.file, line, message, column=column, context=source_line(self.source, line))

    @functools.cached_property
    def _line_starts(self) -> list[int]:
        text = self.statements.text
        starts = [0]
        k = text.find("\n")
        while k >= 0:
            starts.append(k + 1)
            k = text.find("\n", k + 1)
        return starts

    def previous_statement(self, line: int) -> str:
        """The statement before the one at ``line`` (1-based), skipping empty lines (a joined
        statement's other lines are empty) and ``$$`` comment lines; "" at the start."""
        starts, text = self._line_starts, self.statements.text
        k = line - 2
        while k >= 0:
            end = starts[k + 1] - 1 if k + 1 < len(starts) else len(text)
            stmt = text[starts[k] : end]
            if stmt.strip(" \t\f") and not stmt.lstrip(" \t\f").startswith("$$"):
                return stmt
            k -= 1
        return ""

    def rec_text(self, rec: Record) -> str:
        """The record as written (continuations joined)."""
        if rec.text is not None:
            return rec.text.strip()
        return self.text[rec.start : rec.end].strip()


class Sink:
    """The output of one read (see the module docstring). ``ctx`` is the read's context."""

    def __init__(self, ctx: Context) -> None:
        self.ctx = ctx
        self.events: list[Event] = []
        self.warnings: list[str] = []
        self._notes: dict[str, tuple[str, list[int]]] = {}
        self._once: set[str] = set()
        self._ops: list[Operation] = []
        self._op_motions: list[int] = []
        self._count = 0
        self._anchor: int | None = None
        self._expanded = 0
        # motions: python rows (one-record path) flushed into array chunks (vectorised path)
        self._rows: list[
            tuple[float, float, float, float, float, float, int, int, float, int, int, float]
        ] = []
        self._chunks: list[tuple[NDArray[Any], ...]] = []

    # ------------------------------------------------------------------ messages
    def error(self, line: int, message: str, at: str | None = None) -> ClsfError:
        return self.ctx.error(line, message, at)

    def warn(self, line: int, message: str) -> None:
        self.warnings.append(f"line {line}: {message}")

    def warn_once(self, key: str, line: int, message: str) -> None:
        """``warn`` the first time ``key`` is seen."""
        if key not in self._once:
            self._once.add(key)
            self.warn(line, message)

    def not_acted(self, word: str, line: int, meaning: str) -> None:
        """A record kept as a comment that the robot does not act on: one warning per word at the
        end, with the count, the lines and what the word means."""
        self._notes.setdefault(word, (meaning, []))[1].append(line)

    def event(
        self, kind: str, rec: Record, data: dict[str, Any] | None = None, text: str | None = None
    ) -> None:
        """An event for ``rec`` before the next motion; ``text`` defaults to the record as written."""
        text = self.ctx.rec_text(rec) if text is None else text
        self.events.append(Event(kind, text, rec.line, self._before(), data or {}))

    def comment(self, text: str, line: int) -> None:
        self.events.append(Event("comment", text, line, self._before(), {}))

    def anchor(self, before: int | None) -> None:
        """Anchor the events that follow before motion ``before`` (None: before the next motion).
        The hot path appends a run of motions first and then the events of the records between
        them, each before the motion that followed it in the file."""
        self._anchor = before

    def _before(self) -> int:
        return self._count if self._anchor is None else self._anchor

    # ------------------------------------------------------------------ operations
    @property
    def n_ops(self) -> int:
        return len(self._ops)

    def open_op(self, op: Operation) -> int:
        """Append an operation; returns its index."""
        self._ops.append(op)
        self._op_motions.append(0)
        return len(self._ops) - 1

    def op(self, index: int) -> Operation:
        return self._ops[index]

    def op_motions(self, index: int) -> int:
        """Motions of operation ``index`` so far (0 for no operation)."""
        return self._op_motions[index] if index >= 0 else 0

    def amend_op(self, index: int, **changes: Any) -> None:
        """Change fields of operation ``index`` while it has no motion."""
        assert self._op_motions[index] == 0, "an operation with motions is not amended"
        self._ops[index] = replace(self._ops[index], **changes)

    # ------------------------------------------------------------------ motions
    @property
    def count(self) -> int:
        """Motions so far."""
        return self._count

    def expand(self, n: int, line: int, limit: int) -> None:
        """Account for ``n`` points that arcs and NURBS expand into; refuse past ``limit``."""
        self._expanded += n
        if self._expanded > limit:
            raise self.error(line, f"arcs and NURBS expand to more than {limit:,} points; refusing the file")

    def append(
        self,
        xyz: Vec3,
        axis: Vec3,
        line: int,
        kind: int,
        feed: float,
        op: int,
        stop: int = 0,
        dwell: float = 0.0,
    ) -> None:
        """One motion; ``stop`` a ``STOP_*`` code and ``dwell`` s at its end (drilling cycles)."""
        self._rows.append(
            (xyz[0], xyz[1], xyz[2], axis[0], axis[1], axis[2], line, kind, feed, op, stop, dwell)
        )
        self._op_motions[op] += 1
        self._count += 1

    def append_block(
        self,
        xyz: NDArray[np.float64],
        axes: NDArray[np.float64],
        lines: NDArray[np.int64],
        kind: NDArray[np.int8] | int,
        feed: NDArray[np.float64] | float,
        op: int,
    ) -> None:
        """Many motions at once: ``xyz, axes (n, 3)``, ``lines (n,)``, a kind and feed each or one."""
        n = xyz.shape[0]
        if n == 0:
            return
        self._flush_rows()
        kinds = np.full(n, kind, np.int8) if isinstance(kind, int) else kind
        feeds = np.full(n, feed, np.float64) if isinstance(feed, float) else feed
        ops = np.full(n, op, np.int32)
        self._chunks.append(
            (
                xyz,
                axes,
                np.asarray(lines, dtype=np.int64),
                kinds,
                feeds,
                ops,
                np.zeros(n, np.int8),
                np.zeros(n),
            )
        )
        self._op_motions[op] += n
        self._count += n

    def motion_line(self, k: int) -> int:
        """Source line of motion ``k``."""
        self._flush_rows()
        for chunk in self._chunks:
            lines = chunk[2]
            if k < lines.shape[0]:
                return int(lines[k])
            k -= lines.shape[0]
        raise IndexError(k)

    def _flush_rows(self) -> None:
        if not self._rows:
            return
        a = np.array(self._rows, dtype=np.float64)  # (k, 12)
        self._chunks.append(
            (
                a[:, 0:3],
                a[:, 3:6],
                a[:, 6].astype(np.int64),
                a[:, 7].astype(np.int8),
                a[:, 8],
                a[:, 9].astype(np.int32),
                a[:, 10].astype(np.int8),
                a[:, 11],
            )
        )
        self._rows = []

    # ------------------------------------------------------------------ the result
    def toolpath(self, source: str, units: str, part_name: str) -> ToolPath:
        """Freeze the output (after the interpreter's end-of-file checks)."""
        for word, (meaning, lines) in sorted(self._notes.items(), key=lambda kv: kv[1][1][0]):
            n = len(lines)
            shown = ", ".join(str(k) for k in lines[:5])
            more = f" and {n - 5} more" if n > 5 else ""
            kept = "records kept as comments" if n > 1 else "record kept as a comment"
            where = f"line{'s' if n > 1 else ''} {shown}{more}"
            self.warnings.append(f"{word}: {meaning}; {n} {kept}, not acted on ({where})")
        if self._count == 0:
            self.warnings.append("no motion records: the tool path is empty")
        self._flush_rows()
        if self._chunks:
            cols = [np.concatenate([c[i] for c in self._chunks]) for i in range(8)]
        else:
            cols = [
                np.zeros((0, 3)),
                np.zeros((0, 3)),
                np.zeros(0, np.int64),
                np.zeros(0, np.int8),
                np.zeros(0),
                np.zeros(0, np.int32),
                np.zeros(0, np.int8),
                np.zeros(0),
            ]
        xyz, axis, line, kind, feed, op, stop, dwell = cols
        return ToolPath(
            source=source,
            xyz=np.ascontiguousarray(xyz, dtype=np.float64),
            axis=np.ascontiguousarray(axis, dtype=np.float64),
            line=line.astype(np.int64),
            kind=kind.astype(np.int8),
            feed=feed.astype(np.float64),
            op=op.astype(np.int32),
            operations=tuple(self._ops),
            events=tuple(self.events),
            warnings=tuple(self.warnings),
            units=units,
            part_name=part_name,
            stop=stop.astype(np.int8),
            dwell=dwell.astype(np.float64),
        )
