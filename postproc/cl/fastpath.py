"""The fast path of the CL reader: most lines never reach Lark.

A real CL file is mostly ``GOTO/x,y,z[,i,j,k]`` lines with some ``FEDRAT``, ``RAPID``, ``PAINT``
and comments between them. Lark reads about 1 MB/s. Here one regular expression classifies every
statement line (continuations are joined already, see :mod:`postproc.cl.lexer`) in one C-level
``findall`` (one tuple per line, so the index is the line number):

* hot lines (GOTO with 3 or 6 numbers, RAPID, FEDRAT/MMPM|IPM) become columns of numbers
  (:class:`~postproc.cl.hot.HotRecords`) that the interpreter takes in vectorised runs;
* other simple lines (a record word, optional ``/`` and plain values: numbers, words, quoted
  strings, empty values; a ``$$`` comment line; a free-text line) become
  :class:`~postproc.cl.grammar.Record` objects exactly as the grammar's Transformer builds them;
* everything else (trailing comments, values without a slash, anything unusual or wrong) goes to
  Lark, with the other lines emptied so that line numbers and columns stay the same.

Numbers are matched with the grammar's NUMBER pattern and converted with the same ``float``, words
are classified the way the grammar's lexer does (NUMBER before WORD), so both paths see the same
records; tests prove the ToolPaths are equal.
"""

from __future__ import annotations

import operator
import re
import warnings
from itertools import compress
from operator import itemgetter

import numpy as np
from numpy.typing import NDArray

from postproc.cl.grammar import TEXT_WORDS, Param, Quoted, Record, split_major, text_record
from postproc.cl.hot import HotRecords
from postproc.cl.modal import FEED_FACTORS

_NUM = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_N = f"({_NUM})"
_S = r"[ \t]*"
_C = _S + "," + _S
#: Characters of a list of plain numbers. Over this alphabet Python's ``float`` accepts exactly the
#: grammar's NUMBER (sign, digits with an optional point, optional exponent): a piece that float
#: refuses (``1-2``, ``1 2``, ``..``, an empty value) sends its line to the slower reading below.
_NUMS = r"[-+0-9.eE \t,]*"
#: One match per line (so the index is the line number): the numbers of a GOTO, "" for any other line.
LINE = re.compile(rf"^(?:{_S}GOTO{_S}/([-+0-9.eE \t,]+)|.*)$", re.M)
#: RAPID and FEDRAT lines among the other lines.
HOT_OTHER = re.compile(
    rf"{_S}(?:(RAPID){_S}(?:/{_S})?|FEDRAT{_S}/{_S}(?:(MMPM|IPM){_C}{_N}|{_N}{_C}(MMPM|IPM))){_S}"
)
_ALL_NUMBERS = re.compile(_NUMS)
_MAJOR = r"[A-Za-z][A-Za-z0-9_]*(?:(?: +|-)[A-Za-z][A-Za-z0-9_]*)*"
_TEXT = rf"{TEXT_WORDS}(?![A-Za-z0-9_])[^\n]*"
#: A simple non-hot line: a comment line, a free-text line, or MAJOR[/values] without "$" and an
#: optional trailing ``$$`` comment (NX writes each GOTO's contact point that way).
SIMPLE = re.compile(
    rf"({_S})(?:(\$\$[^\n]*)|({_TEXT})|({_MAJOR}){_S}(?:(/){_S}([^$\n\f]*))?(\$\$[^\n]*)?){_S}"
)
_NUMBER_AT = re.compile(_NUM + r"(?![\w.#])")
_WORD = re.compile(r"[\w#][\w.#\-]*")
_STRING = re.compile(r"'[^'\n]*'|\"[^\"\n]*\"")
_BLANKS = " \t"


def _params(raw: str) -> tuple[Param, ...] | None:
    """Values as the grammar reads them, or None if the grammar would not accept them as a plain
    list (then Lark reads the line and reports the error)."""
    pieces = raw.split(",")
    if _ALL_NUMBERS.fullmatch(raw):
        try:
            return tuple(map(float, pieces))
        except ValueError:
            pass  # a piece is not one number: classify piece by piece below (and fail there)
    out: list[Param] = []
    for piece in pieces:
        p = piece.strip(_BLANKS)
        m = _NUMBER_AT.match(p)
        if p == "":
            out.append(None)
        elif m is not None:
            if m.end() != len(p):
                return None
            out.append(float(p))
        elif _WORD.fullmatch(p):
            out.append(p)
        elif _STRING.fullmatch(p):
            out.append(Quoted(p[1:-1]))
        else:
            return None
    while out and out[-1] is None:
        out.pop()
    return tuple(out)


def simple_record(line_text: str, line: int, offset: int) -> Record | None:
    """The Record of a simple line (``offset``: where the line starts in the text), or None."""
    m = SIMPLE.fullmatch(line_text)
    if m is None:
        return None
    col0 = m.end(1)
    comment, free, major_raw = m.group(2), m.group(3), m.group(4)
    if comment is not None:
        end = offset + m.end(2)
        return Record(
            "$$", (), line, col0 + 1, offset + col0, end, line, comment=comment[2:], stop=end, text=comment
        )
    if free is not None:
        end = offset + m.end(3)
        word, rest = text_record(free)
        return Record(word, (), line, col0 + 1, offset + col0, end, line, free_text=rest, stop=end, text=free)
    assert major_raw is not None
    major, extra = split_major(major_raw)
    if m.group(5) is None:
        end_col = m.end(4)
        params: tuple[Param, ...] = extra
        has_slash = False
    elif m.group(6).strip(_BLANKS) == "":
        end_col = m.end(5)
        params = extra
        has_slash = True
    else:
        raw = m.group(6).rstrip(_BLANKS)  # the values end where the grammar's last token does
        end_col = m.start(6) + len(raw)
        parsed = _params(raw)
        has_slash = True
        if parsed is None:
            return None
        params = extra + parsed
    trailing = m.group(7)
    return Record(
        major,
        params,
        line,
        col0 + 1,
        offset + col0,
        offset + end_col,
        line,
        has_slash,
        None if trailing is None else trailing[2:],
        stop=offset + (end_col if trailing is None else m.end(7)),
        text=line_text[col0:end_col],
    )


def _parse(joined: str, count: int) -> NDArray[np.float64] | None:
    """The ``count`` comma-separated numbers of ``joined``, or None unless every piece is one number.

    numpy's text parser reads a number exactly as ``float`` does (both round correctly); it stops
    early, or warns, at anything else (an empty piece, ``1-2``, ``1 2``, ``1.5.3``), and then the
    count does not match and the caller reads the pieces with ``float`` one by one.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            v = np.fromstring(joined, dtype=np.float64, sep=",")
        except (ValueError, DeprecationWarning):
            return None
    return v if v.size == count else None


def _at_line(proto: Record, line: int) -> Record:
    """A copy of a simple line's record for another line with the same text."""
    return Record(
        proto.major,
        proto.params,
        line,
        proto.column,
        proto.start,
        proto.end,
        line,
        proto.has_slash,
        proto.comment,
        proto.free_text,
        proto.stop,
        proto.text,
    )


def _gotos(groups: list[str]) -> tuple[NDArray[np.int64], NDArray[np.float64] | None]:
    """``(values per GOTO, all values in order)`` of the GOTO number groups, or ``(counts, None)``
    when a piece is not one number (then each group is read on its own)."""
    joined = ";".join(groups)
    b = np.frombuffer(joined.encode("ascii"), np.uint8)  # the group alphabet is ASCII
    ends = np.concatenate((np.flatnonzero(b == 59), [b.size]))  # (groups,) where each group ends
    commas = np.searchsorted(np.flatnonzero(b == 44), ends)  # (groups,) commas before each end
    per = np.diff(np.concatenate(([0], commas))) + 1  # (groups,) values in each
    values = _parse(joined.replace(";", ","), int(per.sum()))
    return per, values


def _group_values(group: str) -> list[float] | None:
    try:
        return list(map(float, group.split(",")))
    except ValueError:
        return None


def scan(text: str) -> tuple[HotRecords, list[Record], str]:
    """``(hot records, simple records, text for Lark)``: the Lark text has every line taken here
    emptied (line numbers and columns are kept; offsets are not)."""
    gotos = LINE.findall(text)  # (lines,) the numbers of each GOTO line, "" for the others
    lines = text.split("\n")
    n_lines = len(lines)
    typ_line = np.full(n_lines, -1, np.int8)
    # GOTO lines: hot when their numbers parse and there are 3 or 6 of them
    goto_idx = np.fromiter(compress(range(n_lines), gotos), np.int64)
    v3 = np.zeros((0, 3))
    v6 = np.zeros((0, 6))
    if goto_idx.size:
        groups = list(itemgetter(*goto_idx.tolist())(gotos)) if goto_idx.size > 1 else [gotos[goto_idx[0]]]
        per, values = _gotos(groups)
        if values is not None:
            start = np.concatenate(([0], np.cumsum(per)[:-1]))  # (gotos,) offset of each group's values
            sel3, sel6 = per == 3, per == 6
            v3 = values[start[sel3, None] + np.arange(3)]  # (k, 3)
            v6 = values[start[sel6, None] + np.arange(6)]  # (k, 6)
            typ_line[goto_idx[sel3]] = 0
            typ_line[goto_idx[sel6]] = 1
        else:  # a piece that is not one number: read each group on its own
            rows3: list[list[float]] = []
            rows6: list[list[float]] = []
            for k, g in zip(goto_idx.tolist(), groups, strict=True):
                got = _group_values(g)
                if got is not None and len(got) in (3, 6):
                    (rows3 if len(got) == 3 else rows6).append(got)
                    typ_line[k] = 0 if len(got) == 3 else 1
            v3 = np.array(rows3, dtype=np.float64).reshape(-1, 3)
            v6 = np.array(rows6, dtype=np.float64).reshape(-1, 6)
    # RAPID and FEDRAT lines among the others
    feed_line: dict[int, tuple[float, float]] = {}
    for k in compress(range(n_lines), map(operator.not_, gotos)):
        t = lines[k]
        if t and t[0] in "RF \t":
            m = HOT_OTHER.fullmatch(t)
            if m is not None:
                if m.group(1):
                    typ_line[k] = 2
                else:
                    word, num = (m.group(2), m.group(3)) if m.group(2) else (m.group(5), m.group(4))
                    typ_line[k] = 3
                    feed_line[k] = (float(num), FEED_FACTORS[word])
    hot = typ_line >= 0
    hot_idx = np.flatnonzero(hot)
    typ = typ_line[hot_idx]
    vals = np.full((hot_idx.size, 6), np.nan)
    if len(v3):
        vals[typ == 0, :3] = v3
    if len(v6):
        vals[typ == 1] = v6
    feed = np.full(hot_idx.size, np.nan)
    factor = np.full(hot_idx.size, np.nan)
    fsel = typ == 3
    if np.any(fsel):
        fk = hot_idx[fsel].tolist()
        feed[fsel] = [feed_line[k][0] for k in fk]
        factor[fsel] = [feed_line[k][1] for k in fk]
    hot_records = HotRecords(typ, vals, feed, factor, (hot_idx + 1).astype(np.int64))
    # the other lines: simple records here, the rest to Lark
    hard: list[tuple[int, str]] = []
    blank: list[tuple[int, str]] = []
    seen: dict[str, Record | None] = {}
    simple: list[Record] = []
    for k in np.flatnonzero(~hot).tolist():
        t = lines[k]  # a GOTO line that is not hot after all (4 values, a bad number) comes here too
        if t.strip(" \t\f") == "":
            blank.append((k, t))  # kept verbatim for Lark: error columns stay the same
            continue
        # CL files repeat the same records (PAINT/COLOR,186, FEDRAT/MMPM,2500.0000): parse once
        if t in seen:
            proto = seen[t]
            rec = None if proto is None else _at_line(proto, k + 1)
        else:
            rec = seen[t] = simple_record(t, k + 1, 0)
        if rec is not None:
            simple.append(rec)
            continue
        hard.append((k, t))
    lark_text = ""
    if hard:
        lark_lines = [""] * n_lines
        for k, t in blank + hard:
            lark_lines[k] = t
        lark_text = "\n".join(lark_lines)
    return hot_records, simple, lark_text
