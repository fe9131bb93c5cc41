"""What the reader learns from the whole text before it reads a record.

Three facts about a CL file are not in any one record:

* **NX Information-window listings.** NX shows a tool path in its Information window (Tool Path →
  List), and users save that window as their CL file. The listing wraps the CLSF in lines of
  its own: a header (``Information listing created by <user>``, ``Date <date>``, ``Current work
  part <path>``, ``Node name <host>``, then a blank line) and a trailer ``Tool Path Listing has N
  lines.``, where N counts the listing's lines from its first record to the trailer. Those lines
  are not CL records (read as records, the trailer would open an operation named ``Listing has N
  lines.``): :func:`unwrap_listing` turns them into ``$$`` comments, keeps their lines, and checks
  N against the lines in front of the trailer, so a listing that lost or gained lines says so.
* **The length units of a file with no UNITS record.** NX writes no UNITS record in its CLSF: its
  lengths are in the part's units, and so are its feeds (NX's feed units are "per minute" or
  "per revolution" of the part's unit, NX Open's ``CamFeedrateUnit``), which NX writes as
  ``FEDRAT/IPM`` or ``IPR`` for an inch part and ``MMPM`` or ``MMPR`` for a metric one.
  :func:`start_units` reads a file without UNITS whose feeds are all in inches as an inch file,
  with a warning (read as millimetres, an inch part would come out 25.4 times too small), and
  refuses one whose feeds mix inches and millimetres: its lengths cannot be told.
* **The dialect's arc direction.** APT's CIRCLE runs counter-clockwise about its axis (the
  right-hand rule; PTC's Creo documentation states it, and Creo's real arcs are tangent to their
  neighbours that way). NX's CLSF writes the axis the other way round: its arcs run clockwise
  about the written axis (on every real NX file found, the arcs are tangent to the motions before
  and after them only that way, and an NX helical ramp then climbs at exactly the 3° its
  operation set). :func:`dialect` tells an NX CLSF by its NX-only records (``TOOL PATH``,
  ``END-OF-PATH``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from postproc.cl.lexer import Statements, source_line
from postproc.errors import ClsfError

#: The first line of an NX Information-window listing.
_HEADER = re.compile(r"[ \t]*Information listing created by\b", re.I)
#: The trailer of an NX tool path listing.
_TRAILER = re.compile(r"^[ \t]*Tool Path Listing has[ \t]+(\d+)[ \t]+lines?\.?[ \t]*$", re.I | re.M)
#: Most header lines NX writes (user, date, part, node: four); a longer block is not a header.
_MAX_HEADER = 12

#: The feed unit words in a (lower-case) FEDRAT or CYCLE statement.
_FEED_UNIT = re.compile(r"\b(ipm|ipr|mmpm|mmpr)\b")


@dataclass(frozen=True)
class Notes:
    """Warnings found before the records are read: ``(line, message)`` in line order."""

    items: tuple[tuple[int, str], ...] = ()

    def __add__(self, other: Notes) -> Notes:
        return Notes(tuple(sorted(self.items + other.items)))


def unwrap_listing(text: str) -> tuple[str, Notes]:
    """``text`` (LF line ends) with the header and trailer lines of an NX Information-window
    listing turned into ``$$`` comments, and the warnings about them (see the module docstring).
    Any other text is returned unchanged."""
    if "isting" not in text:
        return text, Notes()
    head = len(text) - len(text.lstrip())
    header = _HEADER.match(text, head) is not None
    trailers = list(_TRAILER.finditer(text))
    if not header and not trailers:
        return text, Notes()
    lines = text.split("\n")
    notes: list[tuple[int, str]] = []
    kept: list[str] = []  # what was turned into comments, for the one warning
    body = text.count("\n", 0, head)  # the listing's first line (0-based; N counts from it)
    where = body + 1
    if header:
        first = body
        end = first
        while end < len(lines) and lines[end].strip() and end - first < _MAX_HEADER:
            end += 1
        if end - first < _MAX_HEADER:
            for k in range(first, end):
                lines[k] = "$$ " + lines[k]
            kept.append(f"its header (lines {first + 1}-{end})")
            body = end
            while body < len(lines) and not lines[body].strip():
                body += 1
    for t in trailers:
        k = text.count("\n", 0, t.start())
        lines[k] = "$$ " + lines[k]
        if not kept:
            where = k + 1
        kept.append(f"the trailer at line {k + 1}")
        said, has = int(t.group(1)), k - body
        if said != has:
            notes.append(
                (
                    k + 1,
                    f"NX tool path listing says it has {said} lines, but {has} lines stand before this "
                    "one: lines were removed from or added to the listing, check the file",
                )
            )
        body = k + 1
    if not kept:
        return text, Notes()
    notes.append(
        (
            where,
            "NX Information-window listing: "
            + (", ".join(kept[:-1]) + " and " + kept[-1] if len(kept) > 1 else kept[0])
            + " kept as comments, not CL records",
        )
    )
    return "\n".join(lines), Notes(tuple(sorted(notes)))


def _statement_starts(low: str, word: str) -> list[int]:
    """Offsets in ``low`` (lower-case statements) where a statement begins with ``word`` followed
    by a non-word character (plain string searches: a regex over a whole file costs more than
    its parse)."""
    found = []
    k = low.find(word)
    while k >= 0:
        line = low.rfind("\n", 0, k) + 1
        after = low[k + len(word) : k + len(word) + 1]
        if not low[line:k].strip(" \t\f") and not (after.isalnum() or after == "_"):
            found.append(k)
        k = low.find(word, k + 1)
    return found


def dialect(stm: Statements) -> str:
    """``"nx"`` for an NX CLSF (a statement starts with ``TOOL PATH`` or ``END-OF-PATH``), else
    ``"apt"``."""
    low = stm.text.lower()
    if _statement_starts(low, "tool path") or _statement_starts(low, "end-of-path"):
        return "nx"
    return "apt"


def start_units(stm: Statements, source: str, file: str) -> tuple[str, Notes]:
    """The length units (``"mm"`` or ``"inch"``) the file's records start in, from its joined
    statements ``stm`` (``source``: the file's text, for the error context), and the warning that
    says why when they were inferred.

    With a UNITS record anywhere, the records say it themselves: ``"mm"`` until it. Without one,
    a file whose feeds (FEDRAT, CYCLE) are all per inch is read in inches; feeds in both inches
    and millimetres raise :class:`~postproc.errors.ClsfError` at the first inch feed's unit word."""
    text = stm.text
    low = text.lower()
    if "ip" not in low or ("ipm" not in low and "ipr" not in low):
        return "mm", Notes()
    if _statement_starts(low, "unit") or _statement_starts(low, "units"):
        return "mm", Notes()
    inch: tuple[int, int, str] | None = None  # (line, column, "FEDRAT/IPM") of the first inch feed
    mm_line = 0
    for start in sorted(_statement_starts(low, "fedrat") + _statement_starts(low, "cycle")):
        end = low.find("\n", start)
        stmt = low[start : end if end >= 0 else len(low)]
        for u in _FEED_UNIT.finditer(stmt):
            word = u.group(1).upper()
            if word in ("IPM", "IPR"):
                if inch is None:
                    at = start + u.start()
                    line = text.count("\n", 0, at) + 1
                    column = at - (text.rfind("\n", 0, at) + 1) + 1
                    inch = (line, column, f"{stmt.split('/')[0].split()[0].upper()}/{word}")
            elif not mm_line:
                mm_line = text.count("\n", 0, start) + 1
        if inch is not None and mm_line:
            line, column = stm.position(inch[0], inch[1])
            raise ClsfError(
                file,
                line,
                f"the file has no UNITS record and its feeds are in inches ({inch[2]}, line {line}) "
                f"and in millimetres (line {stm.position(mm_line, 1)[0]}): the file's length units cannot be "
                "told; add UNITS/MM or UNITS/INCHES before the first motion",
                column=column,
                context=source_line(source, line),
            )
    if inch is None:
        return "mm", Notes()
    line = stm.position(inch[0], inch[1])[0]
    return "inch", Notes(
        (
            (
                line,
                f"UNITS: the file has no UNITS record and its feeds are in inches ({inch[2]}), "
                "so its lengths are read in inches too (NX writes a part's lengths and feeds in the "
                "part's units); add UNITS/INCHES or UNITS/MM to the file to say it",
            ),
        )
    )
