"""From a file's text to statements: line ends, blanks and ``$`` continuations.

APT source and NX CLSF are free-format (the tradition of ISO 3592 / ISO 4343): a statement is one
line unless the line ends with a single ``$``, which continues it on the next line. CAM systems
split statements anywhere, also inside a number or a word (CATIA writes ``..., 0$`` and then
``.839020`` on the next line), and continue ``$$`` comment lines the same way (Creo:
``$$-> CSYS / 1.0, ...,  $``). So continuations are joined here, before any parsing: the ``$``,
the blanks after it, the line break and the next line's leading blanks are removed and the pieces
are glued together. A line that ends in ``$$`` (an empty comment) does not continue.

The result, :class:`Statements`, keeps the line numbers: each joined statement stands on its first
physical line and the lines it swallowed are left empty. ``position`` maps a column of a joined
statement back to the physical line and column, so errors still point at the character in the file.

Line ends: CRLF and LF are line ends; a file with CR only (classic Mac) has CR line ends; a bare
CR anywhere else is a blank (a stray CR inside an LF line is not a reason to refuse a file).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from postproc.errors import ClsfError

#: A ``$`` that continues the line: the last non-blank character, not part of a ``$$``, or followed
#: only by a ``$$`` comment (PTC's Creo example writes ``CIRCLE / 8.0, 0.0, -0.625, $ $$ 1ST ORBIT``;
#: the comment goes to the end of the statement).
_CONTINUED = re.compile(r"\$(?<!\$\$)(?!\$)[ \t\f]*(\$\$[^\n]*)?$", re.M)
_LEAD = " \t\f"

#: (column in the joined statement, physical line, physical column), 0-based columns.
Piece = tuple[int, int, int]


def source_line(text: str, line: int) -> str:
    """Line ``line`` (1-based) of ``text`` without its line ending, for error context; control
    characters are shown as '?' (one character each, so a caret below still points right)."""
    start = 0
    for _ in range(line - 1):
        start = text.find("\n", start) + 1
        if start == 0:
            return ""
    end = text.find("\n", start)
    raw = text[start:] if end < 0 else text[start:end]
    raw = raw.rstrip("\r")[:200]
    return "".join(c if c.isprintable() else ("?" if c != "\t" else " ") for c in raw)


def normalise(text: str) -> str:
    """The text with LF line ends only: BOM dropped, CRLF -> LF, CR-only files -> LF, any other
    CR -> blank. Line numbers and columns are unchanged."""
    if text.startswith("\ufeff"):
        text = text[1:]
    if "\r" not in text:
        return text
    if "\n" not in text:
        return text.replace("\r", "\n")  # classic Mac line ends (CR only)
    return text.replace("\r\n", "\n").replace("\r", " ")


@dataclass(frozen=True)
class Statements:
    """``text``: the statements, one per line on its first physical line (continuation lines
    empty); ``joins``: for each joined statement (by its 1-based first line) its pieces."""

    text: str
    joins: dict[int, tuple[Piece, ...]] = field(default_factory=dict)

    def position(self, line: int, column: int) -> tuple[int, int]:
        """The physical (line, column) of 1-based ``column`` of the statement on ``line``."""
        pieces = self.joins.get(line)
        if not pieces:
            return line, column
        c = column - 1
        for start, pline, pcol in reversed(pieces):
            if c >= start:
                return pline, pcol + (c - start) + 1
        return line, column


def join(text: str, file: str) -> Statements:
    """Join the continuations of ``text`` (normalised). Raises ``ClsfError`` for a ``$`` that
    continues the last line of the file into nothing."""
    if "$" not in text:
        return Statements(text)
    ends: list[int] = []
    said: dict[int, int] = {}  # offset of a continuation '$' followed by a comment -> its '$$'
    for m in _CONTINUED.finditer(text):
        if m.start(1) >= 0:
            bol = text.rfind("\n", 0, m.start()) + 1
            if "$$" in text[bol : m.start()]:
                continue  # a '$' inside a comment line that goes on: not a continuation
            said[m.start()] = m.start(1)
        ends.append(m.start())
    if not ends:
        return Statements(text)
    lines = text.split("\n")
    # 0-based line index of each continuation '$', and of its trailing comment ('$$' column, text)
    where: dict[int, int] = {}
    notes: dict[int, tuple[int, str]] = {}
    line, pos = 0, 0
    for k in ends:
        line += text.count("\n", pos, k)
        pos = k
        bol = text.rfind("\n", 0, k) + 1
        where[line] = k - bol  # column of the '$'
        if k in said:
            c = said[k]
            eol = text.find("\n", c)
            notes[line] = (c - bol, text[c : eol if eol >= 0 else len(text)])
    joins: dict[int, tuple[Piece, ...]] = {}
    done: set[int] = set()
    for first in sorted(where):
        if first in done:
            continue
        pieces: list[Piece] = [(0, first + 1, 0)]
        parts = [lines[first][: where[first]]]
        width = len(parts[0])
        k = first
        while k in where:
            done.add(k)
            k += 1
            if k >= len(lines) or (k == len(lines) - 1 and lines[k] == ""):
                col = where[k - 1]
                raise ClsfError(
                    file,
                    k,
                    "unterminated continuation: '$' at the end of the last record",
                    column=col + 1,
                    context=source_line(text, k),
                )
            raw = lines[k]
            lead = len(raw) - len(raw.lstrip(_LEAD))
            body = raw[lead : where[k]] if k in where else raw[lead:]
            pieces.append((width, k + 1, lead))
            parts.append(body)
            width += len(body)
            lines[k] = ""
        # the comments after continuation '$'s close the statement, each where it stood
        for c in range(first, k):
            if c in notes:
                col, comment = notes[c]
                pieces.append((width, c + 1, col))
                parts.append(comment)
                width += len(comment)
        lines[first] = "".join(parts)
        joins[first + 1] = tuple(pieces)
    return Statements("\n".join(lines), joins)
