"""The skeleton every program target shares: it walks the plan and calls small vendor hooks.

:class:`ProgramTarget` is a :class:`~postproc.emit.targets.Target` whose ``render`` is
:func:`write_program`. The skeleton owns what every robot language needs in the same way:

1. refuse a plan that cannot be written exactly (``program.check_plan``), name the program
   (hook :meth:`~ProgramTarget.program_name`), warn about a renamed device name and about path
   speeds above the controller's limit (``speed_limit``);
2. the target's per-program data (hook :meth:`~ProgramTarget.setup`: options, tool, load, zones);
3. the records of the motions, operations, added moves and events (:mod:`postproc.emit.records`;
   hooks :meth:`~ProgramTarget.motions`, :meth:`~ProgramTarget.operations`,
   :meth:`~ProgramTarget.added_moves` extend them with the target's orientation and names) and the
   header lines (hook :meth:`~ProgramTarget.header` adds the target's own);
4. the split into parts at segment boundaries by the ``--max-lines`` budget, sized by rendering the
   target's empty files (hooks :meth:`~ProgramTarget.weights`, :meth:`~ProgramTarget.part_reserve`);
5. the steps of each file in execution order (:func:`steps`): events, operation frames, speed
   changes, the moves of a transition around the events they carry, the CL motions and the dwells
   at their ends (``ToolPath.dwell``: a drilling cycle's dwell at the hole bottom); the
   target may regroup them (hook :meth:`~ProgramTarget.arrange`: KRL's spline blocks);
6. the files of each :class:`~postproc.emit.records.Unit` (hook :meth:`~ProgramTarget.files`,
   names of the parts :meth:`~ProgramTarget.part_names`), then the ``--max-lines`` check.

A target that keeps every default writes one file per unit from its template ``program.j2`` with
the base records; ``tests/test_emit_third_party.py`` shows one written as a third party would.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from postproc.emit import program
from postproc.emit.common import header_lines, warn_if_renamed
from postproc.emit.records import (
    AddedMove,
    AddedStep,
    CLEvent,
    DwellStep,
    EventStep,
    Motion,
    MoveStep,
    OperationFrame,
    OperationStep,
    PartName,
    Speed,
    SpeedStep,
    Unit,
    context,
    make,
)
from postproc.emit.targets import RenderContext, Target
from postproc.emit.text import comment_text, windows_reserved
from postproc.errors import TargetError
from postproc.optimise.plan import Plan

#: Lines a split budget keeps free in the main file (a whole program) and in each part, which
#: re-states its operation (2 lines) and speed (1) before its first motion.
MAIN_RESERVE = 2
PART_RESERVE = 5
#: Longest header line or comment of an added move (sanitised text).
NOTE_MAX = 120


class ProgramTarget(Target):
    """A target written by the skeleton: declare the class variables, override the hooks you need."""

    title: ClassVar[str] = ""  # the header's first line: "postproc 1.0 - <title>"
    forbidden: ClassVar[str] = ""  # characters comment text must not hold (the comment's end...)
    speed_limit: ClassVar[float | None] = None  # m/s path speed limit of the controller, or None
    controller: ClassVar[str] = ""  # the controller's name in the speed warning
    feeds: ClassVar[bool] = True  # the program carries feeds (a cutting motion without one is refused)
    template: ClassVar[str] = "program.j2"  # the default :meth:`files` renders this per unit
    splits: ClassVar[bool] = True  # split by --max-lines (False: one file, max_lines ignored)

    def render(self, plan: Plan, ctx: RenderContext) -> dict[str, str]:
        return write_program(self, plan, ctx)

    # -- hooks (each default is what a plain target needs) --------------------------------------
    def program_name(self, requested: str) -> str:
        """The program's name in the target's language: ``[A-Za-z0-9_.-]`` only, not a name
        Windows reserves for a device."""
        stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", comment_text(requested, max_len=64)).strip("._")
        stem = stem or "program"
        return f"P_{stem}" if windows_reserved(stem) else stem

    def setup(self, plan: Plan, ctx: RenderContext, name: str) -> Any:
        """The target's data for the whole program (a frozen record; its fields become template
        variables of every file); validate the target's options and warn here."""
        return None

    def header(self, plan: Plan, data: Any) -> Sequence[str]:
        """More header lines after the common ones (the skeleton sanitises them)."""
        return ()

    def motions(self, plan: Plan, base: list[Motion], data: Any) -> Sequence[Motion]:
        """The target's records of the CL motions, one per motion (``extend`` the base ones)."""
        return base

    def operations(self, plan: Plan, base: list[OperationFrame], data: Any) -> Sequence[OperationFrame]:
        """The target's records of the operations (base: ``var`` ``FRAME<n>``, ``frame`` the
        ``world_T_mcs`` (4, 4) m of the operation)."""
        return base

    def added_moves(self, plan: Plan, base: list[AddedMove], data: Any) -> Sequence[AddedMove]:
        """The target's records of the moves of ``Plan.transitions``, in program order."""
        return base

    def weights(self, plan: Plan, base: NDArray[np.int64], events: Sequence[Sequence[CLEvent]],
                speeds: NDArray[np.float64], data: Any) -> NDArray[np.int64]:
        """``(N,)`` estimated program lines per motion, for the split (base: ``program.weights``
        of the motions with the ``events`` before each and their path ``speeds`` m/s)."""
        return base

    def part_reserve(self, data: Any) -> int:
        """Lines a part may need beyond its steps and ``PART_RESERVE`` (a block it opens)."""
        return 0

    def arrange(self, steps: list[Any], data: Any) -> list[Any]:
        """The steps of one file as the target writes them (regrouped, wrapped); default as they are."""
        return steps

    def part_names(self, name: str, count: int, data: Any) -> list[PartName]:
        """How the main program calls its ``count`` parts (``NAME_P01``...)."""
        width = max(2, len(str(count)))
        return [PartName(f"{name}_P{i + 1:0{width}d}", f"{name}_P{i + 1:0{width}d}") for i in range(count)]

    def files(self, unit: Unit, data: Any, ctx: RenderContext) -> dict[str, str]:
        """The files of one unit, the one holding its steps first: ``template`` with the fields of
        ``data`` and ``unit`` as variables."""
        records = (data, unit) if data is not None else (unit,)
        return {f"{unit.name}{self.suffixes[0]}": ctx.render(self.template, context(*records))}


def base_motions(plan: Plan) -> list[Motion]:
    """The vendor-neutral record of every CL motion (``records.Motion``)."""
    tp = plan.toolpath
    n = len(tp)
    starts = plan.joint_moves()
    exact = program.exact_stops(plan).tolist()
    kinds = program.kinds(plan)
    notes = program.annotation(plan)
    seg_number = np.cumsum(starts).tolist()  # (N,) 1-based numbers of the joint-move motions
    followed = {t.before for t in plan.transitions}
    xyz, q, gamma = tp.xyz.tolist(), plan.q.tolist(), plan.gamma.tolist()
    op, line, dwell, start = tp.op.tolist(), tp.line.tolist(), tp.dwell.tolist(), starts.tolist()
    return [
        make(Motion, {
            "n": j + 1, "line": int(line[j]), "kind": kinds[j], "op": int(op[j]) + 1,
            "segment": int(seg_number[j]), "start": bool(start[j]), "last": j == n - 1,
            # an exact stop (no blending): the reader's markers, the last motion, before a transition
            "exact": bool(exact[j]) or (j + 1) in followed,
            "x": xyz[j][0], "y": xyz[j][1], "z": xyz[j][2], "q": tuple(q[j]), "gamma": float(gamma[j]),
            "dwell": float(dwell[j]), "note": notes[j],
        })
        for j in range(n)
    ]


def base_added_moves(plan: Plan, forbidden: str) -> list[AddedMove]:
    """The vendor-neutral record of every move of ``plan.transitions``, in program order."""
    tp = plan.toolpath
    n = len(tp)
    out = []
    for t in plan.transitions:
        where = f"before n={t.before + 1} line={int(tp.line[t.before])}" if t.before < n else \
            "after the last motion"
        for mv in t.moves:
            text = f"{mv.kind} ({t.reason}) {where}"
            if mv.kind == "reorient" and t.note:
                text += f": {t.note}"
            out.append(AddedMove(
                kind=mv.kind, joint=bool(mv.joint), n=t.before + 1, line=int(tp.line[min(t.before, n - 1)]),
                op=int(mv.op) + 1, q=tuple(mv.q.tolist()), x=float(mv.xyz[0]), y=float(mv.xyz[1]),
                z=float(mv.xyz[2]), R=mv.mcs_R_tcp,
                note=comment_text(f"{text} [{'PTP' if mv.joint else 'LIN'}]", forbidden=forbidden,
                                  max_len=NOTE_MAX),
            ))
    return out


def base_operations(plan: Plan, forbidden: str) -> list[OperationFrame]:
    world_T_mcs = plan.world_T_mcs()
    return [
        OperationFrame(
            number=i + 1,
            name=comment_text(op.name, forbidden=forbidden, max_len=60),
            tool=comment_text(op.tool, forbidden=forbidden, max_len=40),
            var=f"FRAME{i + 1}",
            frame=world_T_mcs[i],
        )
        for i, op in enumerate(plan.toolpath.operations)
    ]


def write_program(target: ProgramTarget, plan: Plan, ctx: RenderContext) -> dict[str, str]:
    """File name -> text (``"\\n"`` newlines) of ``plan`` in ``target``'s language (module docstring)."""
    program.check_plan(plan)
    tp = plan.toolpath
    n = len(tp)
    name = target.program_name(ctx.program)
    warn_if_renamed(ctx.program, name, ctx.warn)
    speed_arr = program.path_speeds(plan) if target.feeds else np.zeros(n)
    if target.speed_limit is not None:
        for w in program.check_speeds(plan, speed_arr, target.speed_limit, target.controller):
            ctx.warn(w)
    data = target.setup(plan, ctx, name)
    fb = target.forbidden
    motions = list(target.motions(plan, base_motions(plan), data))
    operations = tuple(target.operations(plan, base_operations(plan, fb), data))
    events = program.group_events(plan, lambda ev: program.event_view(ev, fb))
    base_added = base_added_moves(plan, fb)
    added = list(target.added_moves(plan, base_added, data))
    for what, got, want in (("motions", len(motions), n), ("operations", len(operations), len(tp.operations)),
                            ("added moves", len(added), len(base_added))):
        if got != want:
            raise TargetError(f"target {target.name} made {got} records of {want} {what}")
    header = tuple(header_lines(plan, target.title, fb)
                   + [comment_text(s, forbidden=fb, max_len=NOTE_MAX) for s in target.header(plan, data)])
    rec = Records(tp.op.tolist(), motions, operations, [Speed(float(v)) for v in speed_arr], events,
                  _by_transition(plan, added), Speed(float(plan.cell.rapid_speed)))

    def unit(uname: str, proc: str, main: bool, part: str, rng: program.PartRange | None,
             trailing: bool, calls: tuple[PartName, ...] = ()) -> Unit:
        raw = steps(rec, rng, trailing) if rng is not None else []
        used = sorted({s.op.number for s in raw if isinstance(s, OperationStep)})
        return Unit(
            name=uname, proc=proc, program=name, main=main, part=part, header=header,
            steps=tuple(target.arrange(raw, data)), calls=calls,
            operations=tuple(operations[i - 1] for i in used), operations_all=operations,
            points=tuple(s.m for s in raw if isinstance(s, MoveStep) and s.m.start),
        )

    def lines(u: Unit) -> int:
        return next(iter(target.files(u, data, ctx).values())).count("\n")

    weights = target.weights(plan, program.weights(plan, events, speed_arr), events, speed_arr, data)
    starts = program.segment_starts(plan)
    max_lines = ctx.max_lines if target.splits else None
    if max_lines is None:
        parts = program.split(starts, weights, None)
    else:
        probe = target.part_names(name, 1, data)[0]
        main_lines = lines(unit(name, name, True, "", None, False)) + MAIN_RESERVE
        part_lines = (lines(unit(probe.name, probe.proc, False, "part 00 of 00", None, False))
                      + PART_RESERVE + target.part_reserve(data))
        parts = program.split(starts, weights, max_lines - part_lines, max_lines - main_lines)
    files: dict[str, str] = {}

    def write(u: Unit) -> None:
        for fname, text in target.files(u, data, ctx).items():
            if fname in files:
                raise TargetError(f"target {target.name} writes {fname} twice")
            files[fname] = text

    if len(parts) == 1:
        write(unit(name, name, True, "", parts[0], True))
    else:
        names = target.part_names(name, len(parts), data)
        write(unit(name, name, True, "", None, False, tuple(names)))
        for i, (rng, pn) in enumerate(zip(parts, names, strict=True)):
            label = f"part {i + 1} of {len(parts)}: motions {rng.first + 1}..{rng.stop}"
            write(unit(pn.name, pn.proc, False, label, rng, i == len(parts) - 1))
    if max_lines is not None:
        for fname, text in files.items():
            count = text.count("\n")
            if count > max_lines:
                ctx.warn(f"{fname} has {count} lines, more than --max-lines {max_lines}")
    return files


def _by_transition(plan: Plan, added: list[AddedMove]) -> dict[int, tuple[int, list[AddedMove]]]:
    """``{before: (events_after, moves)}`` of the transitions, from the flat list of added moves."""
    out: dict[int, tuple[int, list[AddedMove]]] = {}
    k = 0
    for t in plan.transitions:
        out[t.before] = (int(t.events_after), added[k:k + len(t.moves)])
        k += len(t.moves)
    return out


@dataclass(frozen=True)
class Records:
    """The records of one program that the steps are made of (``operations`` by index, the event
    lists before each motion and after the last, the transitions by the motion they precede)."""

    op: list[int]  # (N,) operation index of each motion
    motions: list[Motion]
    operations: tuple[OperationFrame, ...]
    speeds: list[Speed]
    events: list[list[CLEvent]]  # (N + 1) lists
    added: dict[int, tuple[int, list[AddedMove]]]  # before -> (events_after, moves)
    rapid: Speed


def steps(rec: Records, part: program.PartRange, trailing: bool) -> list[Any]:
    """The steps of the motions ``[part.first, part.stop)`` in execution order (``trailing``: and
    the events and moves after the last motion). A transition's first ``events_after`` moves come
    before the events anchored at its motion (and before the new operation's frame), the others
    after them; its linear moves run at the rapid speed. A motion with a dwell is followed by a
    dwell step. Every part re-states its operation and speed before its first motion."""
    out: list[Any] = []
    cur_op: int | None = None
    cur_speed: float | None = None

    def moves(mvs: Sequence[AddedMove]) -> None:
        nonlocal cur_speed
        for mv in mvs:
            if not mv.joint and cur_speed != rec.rapid.value:
                out.append(SpeedStep(rec.rapid))
                cur_speed = rec.rapid.value
            out.append(AddedStep(mv))

    def around(j: int) -> tuple[list[AddedMove], list[AddedMove]]:
        split_at, mvs = rec.added.get(j, (0, []))
        return mvs[:split_at], mvs[split_at:]

    for j in range(part.first, part.stop):
        before, after = around(j)
        moves(before)
        out.extend(EventStep(ev) for ev in rec.events[j])
        if rec.op[j] != cur_op:
            out.append(OperationStep(rec.operations[rec.op[j]]))
            cur_op = rec.op[j]
        moves(after)
        m = rec.motions[j]
        if not m.start and rec.speeds[j].value != cur_speed:
            out.append(SpeedStep(rec.speeds[j]))
            cur_speed = rec.speeds[j].value
        out.append(MoveStep(m))
        if m.dwell > 0.0:
            out.append(DwellStep(m))
    if trailing:
        n = len(rec.motions)
        before, after = around(n)
        moves(before)
        out.extend(EventStep(ev) for ev in rec.events[n])
        moves(after)
    return out
