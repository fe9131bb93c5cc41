"""The meaning of CL records: records (and runs of hot records) in source order to a ToolPath.

:func:`interpret` walks the records with one :class:`~postproc.cl.modal.Modal` state: each record
goes to its handler in :data:`HANDLERS`, ``(Modal, Record, Sink) -> Modal``; runs of simple GOTO /
RAPID / FEDRAT lines read by the fast path go to :func:`postproc.cl.hot.take`, which gives the same
result as one record at a time.

Semantics (the CL conventions a CAM programmer expects):
  - the tool axis is modal: a 3-value GOTO keeps the last axis (+z before any);
  - RAPID applies to the next motion only; the feed (FEDRAT) is modal, converted to m/s;
  - MSYS / CSYS set the machining coordinate system of the operation; a change after the
    operation's first motion, or a tool change there, starts a new operation (``name.2``);
  - CIRCLE / MOVARC take their end point from the next GOTO and are linearised within the
    record's tolerance (default 0.01 mm); NURBS (KNOT/CNTRL) are evaluated within 0.01 mm
    (:mod:`postproc.cl.curves`);
  - drilling cycles expand each GOTO into explicit motions with their stops and dwells
    (:mod:`postproc.cl.cycles`); LOOP and subroutines are expanded (:mod:`postproc.cl.flow`);
  - every other record becomes an Event anchored to the next motion; the machine and controller
    words a robot does not act on (:mod:`postproc.cl.words`) and unknown words are counted in one
    warning per word; what would change the motion if ignored is refused (:data:`REFUSED`).

``docs/cl_formats.md`` lists every form and the source of each reading.
"""

from __future__ import annotations

from collections.abc import Callable

from postproc.cl import curves, cycles, hot, motion, moves, records
from postproc.cl.flow import FLOW_WORDS, Flow
from postproc.cl.grammar import POINT, Record
from postproc.cl.hot import HotRecords
from postproc.cl.modal import INCH, Modal
from postproc.cl.motion import tool_label
from postproc.cl.sink import Context, Sink
from postproc.cl.toolpath import Operation, ToolPath
from postproc.cl.words import DISPLAY_WORDS, MACHINE_WORDS

Handler = Callable[[Modal, Record, Sink], Modal]

#: The handler of each record word.
HANDLERS: dict[str, Handler] = {
    "GOTO": moves.r_goto,
    POINT: moves.r_point,
    "RAPID": moves.r_rapid,
    "FEDRAT": moves.r_fedrat,
    "TOOL PATH": records.r_tool_path,
    "END-OF-PATH": records.r_end_of_path,
    "TLDATA": records.r_tool_data,
    "CUTTER": records.r_tool_data,
    "MSYS": records.r_msys,
    "CSYS": records.r_csys,
    "LOAD": records.r_load,
    "LOADTL": records.r_loadtl,
    "SELECT": records.r_select,
    "SPINDL": records.r_spindl,
    "COOLNT": records.r_coolnt,
    "CIRCLE": curves.r_circle,
    "MOVARC": curves.r_movarc,
    "NURBS": curves.r_nurbs,
    "KNOT": curves.r_knot,
    "CNTRL": curves.r_cntrl,
    "CUTCOM": records.r_cutcom,
    "CYCLE": cycles.r_cycle,
    "FROM": motion.r_from,
    "GOHOME": motion.r_gohome,
    "UNITS": records.r_units,
    "UNIT": records.r_units,
    "MULTAX": records.r_multax,
    "TLAXIS": records.r_tlaxis,
    "TRANS": records.r_trans,
    "ROTABL": records.r_rotabl,
    "PPRINT": records.r_pprint,
    "INSERT": records.r_insert,
    "PARTNO": records.r_partno,
    "TPRINT": records.r_text,
    "REMARK": records.r_text,
    "OPFEATSTART": records.r_text,
    "OPFEATEND": records.r_text,
    "DISPLY": records.r_text,
    "$$": records.r_comment,
    "FINI": records.r_fini,
    "END": records.r_fini,
}

#: Records that would change the motion if ignored and that postproc cannot carry out: refused.
REFUSED = {
    "TRACUT": "transforms the motions that follow",
    "COPY": "repeats motions with a transformation",
    "INDEX": "marks motions for COPY",
    "REFSYS": "redefines the reference system",
    "ORIGIN": "moves the program origin, so the points that follow would be shifted by a machine setting",
    "ROTATE": (
        "turns the part on the machine's rotary table (indexing); the motions that follow are in the "
        "turned table's frame, and the robot cell has no rotary table (post the file in the part frame)"
    ),
    "ROTHED": "turns the machine's rotary head; the robot cell has no such axis",
}


#: Records that only add events (and count in warnings): they neither read nor change the modal
#: state (TLDATA reads the units, which hot rows do not change), so the hot path keeps the rows
#: around them in one vectorised run.
_PASSIVE = frozenset(
    {"$$", "PAINT", "PPRINT", "TPRINT", "REMARK", "OPFEATSTART", "OPFEATEND", "DISPLY", "INSERT", "TLDATA",
     "CUTTER", "COOLNT"}
) | frozenset(MACHINE_WORDS)  # fmt: skip


def passive(rec: Record) -> bool:
    """True for a record that only adds events (a known passive word or an unknown word)."""
    major = rec.major
    return major in _PASSIVE or (major not in HANDLERS and major not in REFUSED and major not in FLOW_WORDS)


def step(m: Modal, rec: Record, out: Sink) -> Modal:
    """One record."""
    if m.nurbs is not None and rec.major not in ("KNOT", "CNTRL"):
        m = curves.finish_nurbs(m, out)
    if rec.major in REFUSED:
        raise out.error(
            rec.line, f"{rec.major} {REFUSED[rec.major]}; not supported (post the file without it)"
        )
    handler = HANDLERS.get(rec.major)
    if handler is not None:
        m = handler(m, rec, out)
    elif rec.major in MACHINE_WORDS:
        m = records.r_machine(m, rec, out)
    elif rec.major in DISPLAY_WORDS:
        out.event("passthrough", rec, {"record": rec.major, "display": True})  # left out of programs
    else:
        out.not_acted(rec.major, rec.line, "an unknown record word, no motion effect assumed")
        out.event("passthrough", rec, {"record": rec.major, "unknown": True})
    if rec.comment is not None and rec.major != "$$":
        out.comment(rec.comment.strip(), rec.line)
    return m


def interpret(records: list[Record], h: HotRecords, ctx: Context, part_name: str) -> ToolPath:
    """The ToolPath of ``records`` (source order) merged with the hot rows ``h`` (by line).

    LOOP and subroutine records move the position in both (:class:`~postproc.cl.flow.Flow`)."""
    out = Sink(ctx)
    m = Modal() if ctx.units == "mm" else Modal(scale=INCH, units="inch")
    for line, note in ctx.notes:
        out.warn(line, note)
    lines = h.line
    n_hot, n = len(h), len(records)
    flow: Flow | None = None
    i = k = 0
    while i < n:
        rec = records[i]
        if passive(rec):
            # a block of records that only add events: the hot rows around them stay one run
            b = i + 1
            while b < n and passive(records[b]):
                b += 1
            j = int(lines.searchsorted(records[b].line)) if b < n else n_hot
            m = hot.take(m, h, k, j, out, records[i:b], step)
            i, k = b, j
            continue
        if k < n_hot and lines[k] < rec.line:
            j = int(lines.searchsorted(rec.line))
            m = hot.take(m, h, k, j, out)
            k = j
        if rec.major in FLOW_WORDS:
            if m.nurbs is not None:
                m = curves.finish_nurbs(m, out)
            flow = flow or Flow(records, lines.tolist(), out)
            i, k = flow.step(rec, i, k)
            continue
        m = step(m, rec, out)
        i += 1
    if k < n_hot:
        m = hot.take(m, h, k, n_hot, out)
    if flow is not None:
        flow.finish()
    return finish(m, out, part_name)


def finish(m: Modal, out: Sink, part_name: str) -> ToolPath:
    """The end-of-file checks, then the ToolPath."""
    if m.nurbs is not None:
        m = curves.finish_nurbs(m, out)
    if m.arc is not None:
        raise out.error(m.arc.line, f"{m.arc.record} has no end point GOTO")
    records.end_cutcom(m, out)
    if m.rapid_pending:
        out.warn(m.rapid_line, "RAPID with no motion after it")
    if m.in_path and m.op >= 0:
        out.warn(out.op(m.op).line, f"TOOL PATH {out.op(m.op).name!r} has no END-OF-PATH")
    if out.n_ops == 0:
        out.open_op(Operation("OP1", tool_label(m), m.mcs.copy(), 0, m.tool_number))
    return out.toolpath(out.ctx.file, m.units, m.part_name or part_name)
