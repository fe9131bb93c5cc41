"""``read_toolpath``: a CL file (NX CLSF or APT) to a :class:`~postproc.cl.toolpath.ToolPath`.

The text is first cut into statements (:mod:`postproc.cl.lexer`: line ends, ``$`` continuations;
:mod:`postproc.cl.prescan`: an NX Information-window listing's own lines, the units of a file
without UNITS, the dialect's arc direction), then read in one of two ways through the same
grammar and the same interpreter:

* ``fast=True`` (default): the hot GOTO / RAPID / FEDRAT lines are read by one regular expression
  (:mod:`postproc.cl.fastpath`) and interpreted in vectorised runs; Lark parses everything else.
* ``fast=False``: Lark parses every record; the interpreter takes them one at a time.

Both give the same ToolPath (tests compare them on every sample and on fuzzed input).
"""

from __future__ import annotations

import heapq
import os
import re
from pathlib import Path
from typing import IO

import numpy as np

from postproc.cl import fastpath, lexer, prescan
from postproc.cl.grammar import Record, parse_records
from postproc.cl.hot import no_hot
from postproc.cl.interpret import interpret
from postproc.cl.modal import MM
from postproc.cl.sink import Context
from postproc.cl.toolpath import ToolPath
from postproc.errors import ClsfSyntaxError

Source = str | os.PathLike[str] | IO[str] | IO[bytes]

#: A single-line string that is not an existing file is CL text (not a file name) when it looks
#: like a record with values ("GOTO/1,2,3"), a comment, a free-text record or a bare record word,
#: or a "WORD/values" record that does not end like a file name ("FEDRAT/250", not "dir/part.cls").
_RECORD_LIKE = re.compile(
    r"\s*(?:\$\$.*|(?i:PPRINT|PARTNO|INSERT)\b.*|[A-Za-z][A-Za-z0-9 _-]*\s*/[^/\\]*,.*|"
    r"(?i:RAPID|FINI|END|END-OF-PATH|GOHOME|STOP|OPSTOP)\s*)"
)
_SLASH_RECORD = re.compile(r"\s*[A-Za-z][A-Za-z0-9 _-]*\s*/[^/\\]*")
_FILE_SUFFIX = re.compile(r"\.[A-Za-z][A-Za-z0-9_]{0,7}\s*$")


def _decode(data: bytes) -> str:
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")  # CAM comments in a Windows code page: every byte is a char
    return text


def _is_text(source: str) -> bool:
    if "\n" in source or "\r" in source:
        return True
    if source == "":
        return True
    if os.path.exists(source):
        return False
    if _RECORD_LIKE.fullmatch(source) is not None:
        return True
    return _SLASH_RECORD.fullmatch(source) is not None and _FILE_SUFFIX.search(source) is None


def read_source(source: Source, name: str | None = None) -> tuple[str, str, str]:
    """(text, display name, part name fallback) of a path, a text or a text stream."""
    if isinstance(source, os.PathLike) or (isinstance(source, str) and not _is_text(source)):
        path = Path(source)
        text = _decode(path.read_bytes())
        return text, name or str(source), path.stem
    if isinstance(source, str):
        return source, name or "<string>", ""
    data = source.read()
    text = _decode(data) if isinstance(data, bytes) else data
    if not isinstance(text, str):
        raise TypeError(f"read_toolpath: stream returned {type(data).__name__}, not text")
    stream_name = getattr(source, "name", None)
    display = name or (stream_name if isinstance(stream_name, str) else "<stream>")
    return text, display, Path(display).stem if not display.startswith("<") else ""


def read_toolpath(
    source: Source, *, name: str | None = None, fast: bool = True, tolerance_mm: float = 0.01
) -> ToolPath:
    """Read a CL file into a ToolPath (SI units, one row per motion).

    ``source``: a ``pathlib.Path`` (always a file), a ``str`` (text when it contains a line break
    or looks like a CL record such as ``"GOTO/1,2,3"``, else a file name), or a text/binary stream.
    ``name`` is the file name used in messages (default: the path, ``<string>``, the stream's name).
    ``fast=False`` parses every record with the grammar (slower; the reference for the fast path).
    ``tolerance_mm`` is the chord tolerance for arcs that state none (a CIRCLE's own tolerance
    wins), MOVARC and NURBS (default 0.01 mm).

    Raises ``ClsfSyntaxError`` (file:line:col, expected/found, the line and a caret) when the
    text does not follow the grammar, ``ClsfError`` (file:line:col, the line and a caret under the
    offending word or the record) when a record is impossible, and
    ``FileNotFoundError`` for a missing file.
    """
    text, display, stem = read_source(source, name)
    # overflow to inf (a fuzzed 1e300) is caught by the finiteness checks, not by numpy warnings
    with np.errstate(all="ignore"):
        return _read(text, display, stem, fast, tolerance_mm)


def _read(text: str, display: str, stem: str, fast: bool, tolerance_mm: float) -> ToolPath:
    if not (0 < tolerance_mm < 10):
        raise ValueError(f"tolerance_mm must be in (0, 10), got {tolerance_mm!r}")
    text = lexer.normalise(text)
    nul = text.find("\x00")
    if nul >= 0:
        line = text.count("\n", 0, nul) + 1
        col = nul - (text.rfind("\n", 0, nul) + 1) + 1
        raise ClsfSyntaxError(
            display,
            line,
            col,
            "expected text, found a NUL byte (binary file?)",
            lexer.source_line(text, line),
        )
    text, listing = prescan.unwrap_listing(text)
    stm = lexer.join(text, display)
    units, inferred = prescan.start_units(stm, text, display)
    dialect = prescan.dialect(stm)
    if fast:
        hot, simple, lark_text = fastpath.scan(stm.text)
        records = parse_records(lark_text, display, stm, text) if lark_text else []
        if simple:
            records = list(heapq.merge(records, simple, key=_line_of))
    else:
        hot, lark_text = no_hot(), stm.text
        records = parse_records(lark_text, display, stm, text)
    notes = (listing + inferred).items
    ctx = Context(display, lark_text, stm, text, tolerance_mm * MM, units, notes, dialect)
    return interpret(records, hot, ctx, stem)


def _line_of(rec: Record) -> int:
    return rec.line
