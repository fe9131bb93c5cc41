"""One run of the ``postproc`` command over an explicit :class:`Request`: read the CL file, load the
cell, choose the target and check its options, optimise, render and write the files together.

``postproc.cli`` parses the command line into a ``Request`` and maps the exceptions to exit
codes; this module does the work between, through the stage functions of :class:`Stages` (which a
test may substitute) and the :class:`Messages` that collect the warnings for stderr.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import io
import math
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from postproc.errors import PostprocError, TargetError, UnreachableError

#: Options of a target that have a flag of their own on the command line.
OPTION_FLAGS = {"krl_motion": "--krl-motion"}


class UsageError(Exception):
    """A problem with the command line itself (exit status 2)."""


@dataclasses.dataclass(frozen=True)
class Request:
    """What the command was asked to do (the parsed command line; None: not given)."""

    file: str  # the CL file, "-" for standard input
    target: str | None = None
    cell: str | None = None
    robot: str | None = None
    output: str | None = None
    index: str | None = None
    objective: str | None = None
    gamma_step_deg: float | None = None
    max_lines: int | None = None
    template_dir: str | None = None
    target_options: Mapping[str, str] = dataclasses.field(default_factory=dict)  # as texts
    newline: str | None = None
    stamp: bool = False
    report: str | None = None
    plot: str | None = None
    preview: str | None = None
    quiet: bool = False


@dataclasses.dataclass(frozen=True)
class Stages:
    """The stage functions the command runs (imported lazily; a test may substitute them)."""

    read_toolpath: Callable[..., Any]
    load_cell: Callable[..., Any]
    default_cell_path: Callable[..., Any]
    optimise: Callable[..., Any]


def stages() -> Stages:
    from postproc.cl.reader import read_toolpath
    from postproc.optimise.search import optimise
    from postproc.robot.cell import default_cell_path, load_cell

    return Stages(read_toolpath, load_cell, default_cell_path, optimise)


class Messages:
    """Warnings and information for stderr; each distinct warning once, with a count."""

    def __init__(self, quiet: bool, verbose: bool) -> None:
        self.quiet, self.verbose = quiet, verbose
        self.warnings: list[str] = []

    def warn(self, message: str) -> None:
        self.warnings.append(str(message))

    def info(self, message: str) -> None:
        if self.verbose:
            print(f"postproc: {message}", file=sys.stderr)

    def flush(self) -> None:
        counts: dict[str, int] = {}
        for msg in self.warnings:
            counts[msg] = counts.get(msg, 0) + 1
        for msg, n in counts.items():
            suffix = f" (x{n})" if n > 1 else ""
            print(f"postproc: warning: {msg}{suffix}", file=sys.stderr)
        self.warnings.clear()


@contextmanager
def captured(messages: Messages) -> Iterator[None]:
    """Python warnings raised by a stage become our warnings (printed once each, at the end)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield
        finally:
            for w in caught:
                messages.warn(str(w.message))


def read_input(name: str) -> tuple[Any, str, bytes]:
    """``(source for read_toolpath, display name, raw bytes)`` of the CL file ``name`` ("-": stdin)."""
    if name == "-":
        raw = sys.stdin.buffer.read() if hasattr(sys.stdin, "buffer") else sys.stdin.read().encode()
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            text = raw.decode("latin-1")
        stream = io.StringIO(text)
        stream.name = "<stdin>"
        return stream, "<stdin>", raw
    path = Path(name)
    if not path.exists():
        raise PostprocError(f"{name}: no such file")
    if path.is_dir():
        raise PostprocError(f"{name}: is a directory, expected a CL file")
    return path, name, path.read_bytes()


def choose_cell(st: Stages, request: Request, target_vendor: str | None) -> Any:
    """The cell of ``--cell`` (default: the shipped cell of the target's vendor, else of the
    ``--robot``'s vendor, else KUKA), with ``--robot`` put in."""
    robot = None
    if request.robot:
        from postproc.robot.library import load_robot

        robot = load_robot(request.robot)
    if request.cell:
        if not Path(request.cell).exists():
            raise PostprocError(f"{request.cell}: no such cell file")
        cell = st.load_cell(request.cell)
    else:
        robot_vendor = robot.vendor if robot is not None and robot.vendor != "generic" else None
        vendor = target_vendor or robot_vendor or "kuka"
        cell = st.load_cell(st.default_cell_path(vendor))
    if robot is not None:
        from postproc.robot.cell import with_robot

        cell = with_robot(cell, robot)
    return cell


def default_target(vendor: str) -> str:
    """The target for a cell robot of ``vendor``: krl for KUKA, rapid for ABB, joints otherwise."""
    return {"kuka": "krl", "abb": "rapid"}.get(vendor, "joints")


def target_options(given: Mapping[str, str], target: Any, why: str) -> dict[str, object]:
    """The command line's target options ``given`` checked against ``target`` (``why``: how the
    target was chosen, for the message); a wrong one is a usage error."""
    from postproc.emit.targets import available, check_options, get_target

    declared = {o.name for o in target.options}
    for key, flag in OPTION_FLAGS.items():
        if key in given and key not in declared:
            owners = [n for n in available() if any(o.name == key for o in get_target(n).options)]
            raise UsageError(f"{flag} is an option of target {', '.join(owners)}, not of {target.name}{why}")
    try:
        return check_options(target, dict(given))
    except TargetError as err:
        raise UsageError(f"{err}{why}") from None


def _progress(quiet: bool) -> Any:
    try:
        from postproc.report.progress import Progress, progress_enabled
    except ImportError:
        return None
    return Progress(progress_enabled(quiet, sys.stderr))


def run(request: Request, messages: Messages, st: Stages) -> None:
    """Write the program (and the report, map and preview asked for) of ``request``; raise a
    ``UsageError`` or ``PostprocError`` (nothing written) when it cannot."""
    from postproc.emit.output import place_files, program_name, target_for_output
    from postproc.emit.targets import check_vendor, get_target
    from postproc.emit.targets import render as render_program
    from postproc.outputs import Extras, RunInfo, failed_name, write_outputs

    stage_seconds: dict[str, float] = {}

    def timed(stage: str, fn: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        try:
            with captured(messages):
                return fn()
        finally:
            stage_seconds[stage] = time.perf_counter() - t0

    target = get_target(request.target) if request.target else target_for_output(request.output)
    source, display, raw = read_input(request.file)

    def run_info(plan: Any) -> RunInfo:
        """The run as the report and the preview describe it (stage times and warnings so far)."""
        assert target is not None  # chosen before the optimiser runs
        options = {
            "target": target.name, "cell": cell.source, "robot": cell.robot.name,
            "index": plan.index, "objective": plan.objective,
            "gamma_step_deg": request.gamma_step_deg, "max_lines": request.max_lines,
            "newline": request.newline, "template_dir": request.template_dir,
            "krl_motion": request.target_options.get("krl_motion"), "target_options": chosen,
        }
        return RunInfo(display, hashlib.sha256(raw).hexdigest(), options, stage_seconds,
                       messages.warnings, raw)

    progress = _progress(request.quiet)

    def step(stage: str, fn: Callable[[], Any]) -> Any:
        """A stage without its own progress reports: one tick before and after."""
        if progress is not None:
            progress(stage, 0, 1)
        result = timed(stage, fn)
        if progress is not None:
            progress(stage, 1, 1)
        return result

    extras = Extras.of(request.report, request.plot, request.preview)
    try:
        toolpath = step("parse", lambda: st.read_toolpath(source))
        for w in toolpath.warnings:
            messages.warn(w)
        cell = timed("cell", lambda: choose_cell(st, request, target.vendor if target else None))
        why = ""
        if target is None:
            target = get_target(default_target(cell.robot.vendor))
            why = f" (the target chosen for the cell's {cell.robot.vendor.upper()} robot; give --target)"
        elif not request.target:
            why = f" (the target chosen by the suffix of -o {request.output})"
        chosen = target_options(request.target_options, target, why)
        try:
            check_vendor(target, cell.robot.vendor, cell.robot.name)
        except TargetError as err:
            raise UsageError(str(err)) from None
        try:
            plan = timed("optimise", lambda: st.optimise(
                toolpath, cell, index=request.index, objective=request.objective,
                gamma_step=None if request.gamma_step_deg is None else math.radians(request.gamma_step_deg),
                progress=progress,
            ))
        except UnreachableError as err:
            # No program, but the γ map, the report and the preview show where and why
            # (docs/method.md §5), under names that say so: those of the last good run stay as they were.
            if err.plan is not None and any(p is not None for p in extras.paths()):
                written = write_outputs(None, err.plan, extras.failed(), run_info(err.plan), timed, [])
                for path in written:
                    what = {".json": "report", ".html": "preview"}.get(path.suffix.lower(), "map")
                    messages.warn(f"no feasible plan: wrote the failure {what} {path} to show where and why")
            raise
        if not plan.motion:  # a plan from elsewhere: simulate it before anything is written
            from postproc.motion.check import check, require_safe

            require_safe(plan, timed("check", lambda: check(plan)))
        for w in plan.warnings:
            messages.warn(w)
        rendered = step("emit", lambda: render_program(
            plan, target, program=program_name(request.output, toolpath.part_name, display),
            max_lines=request.max_lines, newline=request.newline, template_dir=request.template_dir,
            stamp=request.stamp, **chosen,
        ))
    finally:
        if progress is not None:
            progress.close()
    for w in rendered.warnings:
        messages.warn(w)
    outputs, notes = place_files(request.output, rendered.files, target)
    for note in notes:
        messages.warn(note)
    created: list[Path] = []
    try:
        written = write_outputs(outputs, plan, extras, run_info(plan), timed, created)
    except BaseException:
        for d in reversed(created):  # directories this run made, if still empty
            with contextlib.suppress(OSError):
                d.rmdir()
        raise
    if outputs is None:
        data = next(iter(rendered.files.values()))
        sys.stdout.flush()
        sys.stdout.buffer.write(data)
        sys.stdout.buffer.flush()
    messages.info(
        f"{len(toolpath)} motions, {len(plan.segment_starts())} segments; "
        + ", ".join(f"{k} {v:.2f} s" for k, v in stage_seconds.items())
    )
    mo = plan.motion
    if mo:
        ct = mo.get("cycle_time_s", {})
        messages.info(
            f"motion check: {mo.get('moves')} moves ({mo.get('added_moves')} added, "
            f"{mo.get('reconfigurations')} reconfigurations), largest deviation from the CL path "
            f"{mo.get('max_deviation_mm')} mm, smallest clearance of a joint move "
            f"{mo.get('min_clearance_mm')} mm"
            + (f", cycle time {ct.get('total')} s" if isinstance(ct, dict) else "")
        )
    for path in written:
        messages.info(f"wrote {path}")
    for extra in extras.paths():
        stale = failed_name(extra) if extra is not None else None
        if stale is not None and stale.is_file():  # the failure report of an earlier run
            with contextlib.suppress(OSError):
                stale.unlink()
                messages.info(f"removed the failure report {stale} of an earlier run")


def plan_only(request: Request, messages: Messages, st: Stages) -> tuple[Any, Any]:
    """``(tool path, plan)`` of ``request`` planned as a program run plans them (the same cell,
    robot, index, objective and γ step; the plan simulated by the motion checker), with nothing
    written: for ``--summary --plan``."""
    from postproc.emit.targets import get_target

    target = get_target(request.target) if request.target else None
    source, _, _ = read_input(request.file)
    progress = _progress(request.quiet)
    try:
        with captured(messages):
            toolpath = st.read_toolpath(source)
            cell = choose_cell(st, request, target.vendor if target else None)
            plan = st.optimise(
                toolpath, cell, index=request.index, objective=request.objective,
                gamma_step=None if request.gamma_step_deg is None else math.radians(request.gamma_step_deg),
                progress=progress,
            )
            if not plan.motion:  # a plan from elsewhere: simulate it as a run would
                from postproc.motion.check import check, require_safe

                require_safe(plan, check(plan))
    finally:
        if progress is not None:
            progress.close()
    for w in plan.warnings:
        messages.warn(w)
    return toolpath, plan
