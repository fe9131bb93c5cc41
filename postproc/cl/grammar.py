"""The Lark side of the CL reader: the LALR parser (built once), its Transformer and error wrapping.

Nothing Lark-made leaves this module: the Transformer turns each record into a :class:`Record`
(plain Python values), and every Lark exception becomes a :class:`~postproc.errors.ClsfSyntaxError`.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Sequence
from dataclasses import dataclass

from lark import Lark, Token, Transformer
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from postproc.cl.lexer import Statements, source_line
from postproc.cl.words import text_words_regex
from postproc.errors import ClsfSyntaxError
from postproc.resources import grammar_path


class Quoted(str):
    """A quoted string value (``'1001'``), without its quotes; a ``str`` like a minor word."""

    __slots__ = ()


#: A value of a record: a number, a minor word (as written; compare with ``.upper()``), a
#: :class:`Quoted` string, or None for an empty value (``ROTABL/0.0,,TABLE``).
Param = float | str | None

#: The free-text words (the grammar's TEXTREC lists the same; a test compares them).
TEXT_WORDS = text_words_regex()
_TEXT_WORD = re.compile(TEXT_WORDS)
#: Record words of two words (any other "WORD WORD" is a record word and a minor word: MULTAX ON).
MULTIWORD = frozenset({"TOOL PATH"})
#: The record word of a line of numbers alone: a further point of the GOTO before it (no record
#: in a file has this word; messages say "a point line").
POINT = "+GOTO"


def text_record(text: str) -> tuple[str, str]:
    """``(record word, free text)`` of a free-text record as written: the text after the word
    and an optional "/", blanks trimmed, one pair of enclosing quotes removed."""
    m = _TEXT_WORD.match(text)
    assert m is not None
    word = " ".join(m.group().upper().split())
    rest = text[m.end() :].strip()
    if rest.startswith("/"):
        rest = rest[1:].strip()
    if len(rest) >= 2 and rest[0] == rest[-1] and rest[0] in "'\"" and rest[0] not in rest[1:-1]:
        rest = rest[1:-1]
    return word, rest


def split_major(raw: str) -> tuple[str, tuple[str, ...]]:
    """``(record word, minor words)`` of a MAJOR token: inner blanks collapse to one; a multi-word
    token that is not a known two-word record is the record word and its minor words."""
    words = raw.upper().split()
    major = " ".join(words)
    if len(words) == 1 or major in MULTIWORD:
        return major, ()
    first = raw.split()
    return words[0], tuple(first[1:])


def value(tok_type: str, tok: str) -> Param:
    """The value of a NUMBER, WORD or STRING token."""
    if tok_type == "NUMBER":
        return float(tok)
    if tok_type == "STRING":
        return Quoted(tok[1:-1])
    return str(tok)


def slots(tokens: list[Token]) -> tuple[Param, ...]:
    """The values of a comma-separated list of tokens, None for an empty one; trailing empty
    values (a trailing comma) are dropped."""
    out: list[Param] = [None]
    for tok in tokens:
        if tok.type == "COMMA":
            out.append(None)
        else:
            out[-1] = value(tok.type, str(tok))
    while out and out[-1] is None:
        out.pop()
    return tuple(out)


@dataclass(frozen=True, slots=True)
class Record:
    """One CL record. ``line``/``column`` are 1-based and point at the major word; ``end`` is the
    offset one past the record's last character in the parsed text (for the record's text)."""

    major: str  # upper case, inner blanks collapsed to one: "TOOL PATH", "END-OF-PATH"
    params: tuple[Param, ...]
    line: int
    column: int
    start: int  # offset of the major word in the parsed text
    end: int
    end_line: int
    has_slash: bool = False
    comment: str | None = None  # a trailing "$$" comment, without the "$$"
    free_text: str | None = None  # free-text records (PPRINT, PARTNO, ...): the text after the word
    stop: int = -1  # offset past everything of the record (trailing comment included)
    text: str | None = None  # the record as written, when not taken from the parsed text


@dataclass(frozen=True, slots=True)
class _Params:
    values: tuple[Param, ...]
    end: int
    end_line: int


class _ToRecords(Transformer[Token, list[Record]]):
    """Inline (tree-less) LALR transformer: records and comment lines to :class:`Record`."""

    def start(self, children: list[Record]) -> list[Record]:
        return children

    def params(self, children: list[Token]) -> _Params:
        if not children:
            return _Params((), -1, 0)
        last = children[-1]
        return _Params(slots(children), last.end_pos or 0, last.end_line or 0)

    def comment(self, children: list[Token]) -> Record:
        tok = children[0]
        return Record(
            "$$",
            (),
            tok.line or 0,
            tok.column or 0,
            tok.start_pos or 0,
            tok.end_pos or 0,
            tok.end_line or 0,
            comment=str(tok)[2:],
            stop=tok.end_pos or 0,
        )

    def record(self, children: Sequence[object]) -> Record:
        head = children[0]
        assert isinstance(head, Token)
        line, column, start = head.line or 0, head.column or 0, head.start_pos or 0
        if head.type == "TEXTREC":
            word, rest = text_record(str(head))
            end = head.end_pos or 0
            return Record(word, (), line, column, start, end, head.end_line or 0, free_text=rest, stop=end)
        major, extra = split_major(str(head))
        params: tuple[Param, ...] = extra
        has_slash = False
        comment = None
        end, end_line = head.end_pos or 0, head.end_line or 0
        stop = end
        for child in children[1:]:
            if isinstance(child, _Params):
                params = extra + child.values
                if child.end >= 0:
                    end, end_line = child.end, child.end_line
            elif isinstance(child, Token):
                if child.type == "SLASH":
                    has_slash = True
                elif child.type == "COMMENT":
                    comment = str(child)[2:]
                    stop = child.end_pos or stop
                    continue  # the record's text ends before its comment
                end, end_line = child.end_pos or end, child.end_line or end_line
            stop = max(stop, end)
        return Record(major, params, line, column, start, end, end_line, has_slash, comment, stop=stop)

    def points(self, children: list[Token]) -> Record:
        """A line of numbers alone (``0.0, 10.0, 0.0``): a further point of the GOTO before it."""
        comment = children[-1] if children[-1].type == "COMMENT" else None
        values = children[:-1] if comment is not None else children
        head, last = values[0], values[-1]
        end = last.end_pos or 0
        return Record(
            POINT,
            slots(values),
            head.line or 0,
            head.column or 0,
            head.start_pos or 0,
            end,
            last.end_line or 0,
            False,
            None if comment is None else str(comment)[2:],
            stop=max(end, (comment.end_pos or 0) if comment is not None else 0),
        )

    def bare(self, children: list[Token]) -> Record:
        """Values after the record word without a slash (``SPINDL 1000,CLW``)."""
        comment = children[-1] if children[-1].type == "COMMENT" else None
        values = children[1:-1] if comment is not None else children[1:]
        rec = self.record([children[0]] + ([comment] if comment is not None else []))
        last = values[-1]
        end = last.end_pos or rec.end
        return Record(
            rec.major,
            rec.params + slots(values),
            rec.line,
            rec.column,
            rec.start,
            end,
            last.end_line or rec.end_line,
            False,
            rec.comment,
            stop=max(rec.stop, end),
        )


def _lark(transformer: Transformer | None) -> Lark:
    return Lark(
        grammar_path("clsf.lark").read_text(encoding="utf-8"),
        parser="lalr",
        lexer="contextual",
        propagate_positions=True,
        maybe_placeholders=False,
        transformer=transformer,
    )


@functools.cache
def parser() -> Lark:
    """The LALR parser with the inline Transformer (built once per process)."""
    return _lark(_ToRecords())


@functools.cache
def plain_parser() -> Lark:
    """The same grammar building a Lark tree (no Transformer): the benchmark's reference."""
    return _lark(None)


_NAMES = {
    "NUMBER": "a number",
    "WORD": "a word",
    "MAJOR": "a record word",
    "TEXTREC": "a free-text record (PPRINT, PARTNO, ...)",
    "STRING": "a quoted string",
    "COMMENT": "a '$$' comment",
    "SLASH": "'/'",
    "COMMA": "','",
    "_NL": "end of line",
    "$END": "end of file",
    "BLANKS": "a blank",
}


def _expected(names: set[str] | frozenset[str]) -> str:
    words = sorted({_NAMES.get(n, n) for n in names if n != "BLANKS"})
    if not words:
        return "nothing more"
    if len(words) == 1:
        return words[0]
    return ", ".join(words[:-1]) + " or " + words[-1]


def _found(tok: Token) -> str:
    if tok.type == "$END":
        return "end of file"
    if tok.type == "_NL":
        return "end of line"
    return repr(str(tok))


def parse_records(
    text: str, file: str, statements: Statements | None = None, source: str | None = None
) -> list[Record]:
    """Parse statement ``text`` into records (comments included), in source order.

    ``statements`` maps the columns of joined statements back to the file (see
    :mod:`postproc.cl.lexer`); ``source`` is the file's text for the error context (``text`` may
    have lines blanked out by the fast path: line numbers and columns are the same in both).
    """
    try:
        result = parser().parse(text)
    except UnexpectedInput as err:
        raise _syntax_error(err, text, file, statements, text if source is None else source) from None
    assert isinstance(result, list)
    return result


def _syntax_error(
    err: UnexpectedInput, text: str, file: str, statements: Statements | None, source: str
) -> ClsfSyntaxError:
    line, column = err.line, err.column
    if isinstance(err, UnexpectedCharacters):
        at = err.pos_in_stream or 0
        char = text[at] if at < len(text) else ""
        if char == "$":
            message = "expected a line break after the continuation '$', found " + repr(text[at : at + 2])
        else:
            message = f"expected {_expected(err.allowed or set())}, found {char!r}"
    elif isinstance(err, UnexpectedToken):
        tok = err.token
        message = f"expected {_expected(err.expected)}, found {_found(tok)}"
        if tok.type == "$END":
            line, column = _end_position(text)
        elif tok.type == "_NL":
            # report the end of the offending line, not the start of the next one
            line = tok.line or line
            column = tok.column or column
    elif isinstance(err, UnexpectedEOF):
        line, column = _end_position(text)
        message = f"expected {_expected(set(err.expected))}, found end of file"
    else:  # pragma: no cover - lark has no other UnexpectedInput subclasses
        message = str(err).splitlines()[0]
    if line is None or line < 1:
        line, column = _end_position(text)
    column = column or 1
    message += _comment_hint(source_line(text, line), column)
    if statements is not None:
        line, column = statements.position(line, column)
    return ClsfSyntaxError(file, line, column, message, source_line(source, line))


#: What other languages start a comment with; a CL line starting so is a comment written wrongly.
_FOREIGN_COMMENTS = ("#", "//", ";", "(", "%", "!", "'")


def _comment_hint(stmt: str, column: int) -> str:
    """A hint when the statement starts, at ``column``, with another language's comment mark
    (a line commented out by hand: ``#TOOLNO/13,1``)."""
    lead = len(stmt) - len(stmt.lstrip())
    if column - 1 != lead:
        return ""
    for mark in _FOREIGN_COMMENTS:
        if stmt.startswith(mark, lead):
            return f" (a comment in a CL file starts with '$$'; {mark!r} does not start one)"
    return ""


def _end_position(text: str) -> tuple[int, int]:
    stripped = text.rstrip("\n \t")
    line = stripped.count("\n") + 1
    last = stripped.rsplit("\n", 1)[-1]
    return line, len(last) + 1
