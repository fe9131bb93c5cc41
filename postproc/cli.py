"""The ``postproc`` command: argument parsing, I/O and exit codes only; the work is in the stages.

Exit status: 0 done, 1 bad input or no feasible plan, 2 usage error.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import hashlib
import io
import json
import math
import os
import re
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from postproc.errors import PostprocError, TargetError, UnreachableError

EXIT_OK, EXIT_INPUT, EXIT_USAGE = 0, 1, 2
#: Smallest --gamma-step (degrees): 7200 γ values (the cell's optimiser.gamma_step_deg has the same).
GAMMA_STEP_MIN_DEG = 0.05

EPILOG = """\
targets (registered under the entry-point group "postproc.targets"; a package can add its own):
{targets}

output (-o): a directory (existing, ending in '/', or without a suffix) receives the program's
files; a file name picks the directory and the program name (KRL file names must equal the
program name, so a KRL program is written as NAME.src/NAME.dat beside it); '-' writes a
single-file program to standard output. Without -o the files go to the current directory.
Files are written to temporary names and renamed at the end: a failed run leaves no program
behind and the old output untouched. Only when no feasible plan exists and --report, --plot or
--preview was given, the failure report REPORT.failed.json, map PLOT.failed.png and preview
PAGE.failed.html are written beside them to show where and why (a later successful run removes
them). Output is byte-identical for the same input and options.

exit status: 0 done, 1 bad input or no feasible plan (the message names the file, line and
reason), 2 usage error (bad option, unknown target, target for another robot vendor).

postproc place FILE [--cell CELL.toml] [-o placed.toml] finds where the part should sit in the cell
so that the whole path is reachable and stiff (postproc place --help)."""


class UsageError(Exception):
    """A problem with the command line itself (exit status 2)."""


_LONG_NUMBER = re.compile(r"-?\d{13,}(?:\.\d*)?(?:[eE][-+]?\d+)?|-?\d+\.\d{13,}(?:[eE][-+]?\d+)?")


def shorten_numbers(message: str) -> str:
    """A message with every number of more than 12 digits written with 6 significant digits
    (``1000000000000000052504760255204420248704468581108...`` becomes ``1e+300``)."""
    return _LONG_NUMBER.sub(lambda m: f"{float(m.group(0)):.6g}", message)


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


def describe(names: list[str]) -> str:
    from postproc.emit.targets import describe as describe_targets

    return describe_targets(names)


def _target_names() -> list[str]:
    from postproc.emit.targets import available

    return list(available())


def build_parser() -> argparse.ArgumentParser:
    targets = _target_names()
    parser = argparse.ArgumentParser(
        prog="postproc",
        description="Five-axis CL file (NX CLSF, APT) to a stiffness-optimised robot program.",
        epilog=EPILOG.format(targets=describe(targets)),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("file", help="CL file (NX CLSF or APT), or - for standard input")
    parser.add_argument("--summary", action="store_true", help="print a summary of the tool path only")
    parser.add_argument("--json", action="store_true", help="with --summary: as JSON")
    parser.add_argument(
        "-t", "--target", choices=targets, metavar="TARGET",
        help=f"program to write: {', '.join(targets)} (default: the one whose file suffix -o names, "
        "else by the cell robot's vendor: krl for KUKA, rapid for ABB, joints otherwise)",
    )
    parser.add_argument(
        "--cell", metavar="CELL.toml",
        help="work cell file (default: the shipped KR 500 cell; the ABB cell for --target rapid)",
    )
    parser.add_argument("--robot", metavar="NAME|URDF", help="use this robot instead of the cell's")
    parser.add_argument("-o", "--output", metavar="OUT", help="directory, file, or - for stdout")
    from postproc.robot.model import INDICES, OBJECTIVES

    parser.add_argument(
        "--index", choices=INDICES, metavar="INDEX",
        help=f"stiffness index: {', '.join(INDICES)} (default: the cell's; direction and force take "
        "their vector from the cell file)",
    )
    parser.add_argument("--objective", choices=OBJECTIVES, help="optimisation objective")
    parser.add_argument("--gamma-step", type=float, metavar="DEG", help="γ grid step in degrees")
    parser.add_argument(
        "--max-lines", type=int, metavar="N",
        help="split programs into a main program and parts of at most N lines "
        "(default: 1400 for krl, 5000 for rapid)",
    )
    parser.add_argument(
        "--template-dir", metavar="DIR",
        help="templates overriding single built-in files (looked up in DIR/<target>/ and DIR/)",
    )
    parser.add_argument(
        "--krl-motion", choices=("lin", "spline"),
        help="KUKA path moves: lin (LIN ... C_DIS) or spline (SPLINE blocks of SPL/SLIN, KSS 8.3+); "
        "default: the cell's [motion] krl_motion, else lin",
    )
    parser.add_argument(
        "--target-option", action="append", metavar="KEY=VALUE",
        help="an option of the target (repeatable; each target's options are listed below), e.g. "
        "confl=off for rapid, spline_segments=40 for krl",
    )
    parser.add_argument("--newline", choices=("lf", "crlf"), help="line ends (default: the target's)")
    parser.add_argument("--stamp", action="store_true", help="write a time stamp into the program")
    parser.add_argument("--report", metavar="FILE.json", help="write the machine-readable report")
    parser.add_argument("--plot", metavar="FILE.png", help="write the γ map and κ along the path")
    parser.add_argument("--preview", metavar="FILE.html",
                        help="write a self-contained 3D preview page of the robot on the path")
    loud = parser.add_mutually_exclusive_group()
    loud.add_argument("-q", "--quiet", action="store_true", help="no progress bar or information")
    loud.add_argument("-v", "--verbose", action="store_true", help="stage times and a summary on stderr")
    return parser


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
def _captured(messages: Messages) -> Iterator[None]:
    """Python warnings raised by a stage become our warnings (printed once each, at the end)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield
        finally:
            for w in caught:
                messages.warn(str(w.message))


def _read_input(name: str) -> tuple[Any, str, bytes]:
    """``(source for read_toolpath, display name, raw bytes)``."""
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


def _load_cell(st: Stages, args: argparse.Namespace, target_vendor: str | None) -> Any:
    """The cell of ``--cell`` (default: the shipped cell of the target's vendor, else of the
    ``--robot``'s vendor, else KUKA), with ``--robot`` put in."""
    robot = None
    if args.robot:
        from postproc.robot.library import load_robot

        robot = load_robot(args.robot)
    if args.cell:
        if not Path(args.cell).exists():
            raise PostprocError(f"{args.cell}: no such cell file")
        cell = st.load_cell(args.cell)
    else:
        robot_vendor = robot.vendor if robot is not None and robot.vendor != "generic" else None
        vendor = target_vendor or robot_vendor or "kuka"
        cell = st.load_cell(st.default_cell_path(vendor))
    if robot is not None:
        from postproc.robot.cell import with_robot

        cell = with_robot(cell, robot)
    return cell


def _default_target(vendor: str) -> str:
    return {"kuka": "krl", "abb": "rapid"}.get(vendor, "joints")


def _summary(args: argparse.Namespace) -> int:
    from postproc.cl.reader import read_toolpath
    from postproc.cl.summary import summary_dict, summary_text

    source, _, _ = _read_input(args.file)
    toolpath = read_toolpath(source)
    if args.json:
        json.dump(summary_dict(toolpath), sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(summary_text(toolpath))
    return EXIT_OK


def _progress(args: argparse.Namespace) -> Any:
    try:
        from postproc.report.progress import Progress, progress_enabled
    except ImportError:
        return None
    return Progress(progress_enabled(args.quiet, sys.stderr))


def _check_options(args: argparse.Namespace) -> None:
    if args.json and not args.summary:
        raise UsageError("--json needs --summary")
    if args.gamma_step is not None and not (
        GAMMA_STEP_MIN_DEG <= args.gamma_step <= 180 and math.isfinite(args.gamma_step)
    ):
        raise UsageError(
            f"--gamma-step must be in [{GAMMA_STEP_MIN_DEG:g}, 180] degrees, got {args.gamma_step:.6g}"
        )
    if args.max_lines is not None and args.max_lines < 50:
        raise UsageError(f"--max-lines must be at least 50, got {args.max_lines}")
    if args.preview is not None:
        from postproc.report.preview import check_preview_target

        check_preview_target(args.preview)  # a wrong name or a missing extra, before any work
    if args.template_dir is not None and not Path(args.template_dir).is_dir():
        raise UsageError(f"--template-dir {args.template_dir}: not a directory")
    given_options(args)  # the form of every --target-option
    if args.target:
        from postproc.emit.targets import get_target

        target = get_target(args.target)
        target_options(args, target, "")  # before any work
        if args.output == "-" and len(target.suffixes) > 1:
            raise UsageError(f"target {args.target} writes several files; -o - needs a single-file "
                             "target (give a directory)")


#: Options of a target that have a flag of their own.
OPTION_FLAGS = {"krl_motion": "--krl-motion"}


def given_options(args: argparse.Namespace) -> dict[str, str]:
    """The target options on the command line: every ``--target-option KEY=VALUE`` and the flags
    of ``OPTION_FLAGS``, as texts (the target converts them)."""
    out: dict[str, str] = {}
    for item in args.target_option or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise UsageError(f"--target-option {item!r}: expected KEY=VALUE")
        out[key.strip()] = value.strip()
    for key, flag in OPTION_FLAGS.items():
        value = getattr(args, key)
        if value is not None:
            if out.get(key, value) != value:
                raise UsageError(f"{flag} {value} and --target-option {key}={out[key]} disagree")
            out[key] = value
    return out


def target_options(args: argparse.Namespace, target: Any, why: str) -> dict[str, object]:
    """The command line's target options checked against ``target`` (``why``: how the target was
    chosen, for the message); a wrong one is a usage error."""
    from postproc.emit.targets import available, check_options, get_target

    given = given_options(args)
    declared = {o.name for o in target.options}
    for key, flag in OPTION_FLAGS.items():
        if key in given and key not in declared:
            owners = [n for n in available() if any(o.name == key for o in get_target(n).options)]
            raise UsageError(f"{flag} is an option of target {', '.join(owners)}, not of {target.name}{why}")
    try:
        return check_options(target, given)
    except TargetError as err:
        raise UsageError(f"{err}{why}") from None


def _run(args: argparse.Namespace, messages: Messages) -> int:
    from postproc.emit.output import place_files, program_name, target_for_output
    from postproc.emit.targets import check_vendor, get_target
    from postproc.emit.targets import render as render_program
    from postproc.outputs import Extras, RunInfo, failed_name, write_outputs

    stage_seconds: dict[str, float] = {}

    def timed(stage: str, fn: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        try:
            with _captured(messages):
                return fn()
        finally:
            stage_seconds[stage] = time.perf_counter() - t0

    target = get_target(args.target) if args.target else target_for_output(args.output)
    source, display, raw = _read_input(args.file)

    def run_info(plan: Any) -> RunInfo:
        """The run as the report and the preview describe it (stage times and warnings so far)."""
        assert target is not None  # chosen before the optimiser runs
        options = {
            "target": target.name, "cell": cell.source, "robot": cell.robot.name,
            "index": plan.index, "objective": plan.objective,
            "gamma_step_deg": args.gamma_step, "max_lines": args.max_lines,
            "newline": args.newline, "template_dir": args.template_dir,
            "krl_motion": args.krl_motion, "target_options": chosen,
        }
        return RunInfo(display, hashlib.sha256(raw).hexdigest(), options, stage_seconds,
                       messages.warnings, raw)

    st = stages()
    progress = _progress(args)

    def step(stage: str, fn: Callable[[], Any]) -> Any:
        """A stage without its own progress reports: one tick before and after."""
        if progress is not None:
            progress(stage, 0, 1)
        result = timed(stage, fn)
        if progress is not None:
            progress(stage, 1, 1)
        return result

    try:
        toolpath = step("parse", lambda: st.read_toolpath(source))
        for w in toolpath.warnings:
            messages.warn(w)
        cell = timed("cell", lambda: _load_cell(st, args, target.vendor if target else None))
        why = ""
        if target is None:
            target = get_target(_default_target(cell.robot.vendor))
            why = f" (the target chosen for the cell's {cell.robot.vendor.upper()} robot; give --target)"
        elif not args.target:
            why = f" (the target chosen by the suffix of -o {args.output})"
        chosen = target_options(args, target, why)
        try:
            check_vendor(target, cell.robot.vendor, cell.robot.name)
        except TargetError as err:
            raise UsageError(str(err)) from None
        try:
            plan = timed("optimise", lambda: st.optimise(
                toolpath, cell, index=args.index, objective=args.objective,
                gamma_step=None if args.gamma_step is None else math.radians(args.gamma_step),
                progress=progress,
            ))
        except UnreachableError as err:
            # No program, but the γ map, the report and the preview show where and why
            # (docs/method.md §5), under names that say so: those of the last good run stay as they were.
            if err.plan is not None and (args.plot or args.report or args.preview):
                written = write_outputs(None, err.plan, Extras.of(args.report, args.plot, args.preview)
                                        .failed(), run_info(err.plan), timed, [])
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
            plan, target, program=program_name(args.output, toolpath.part_name, display),
            max_lines=args.max_lines, newline=args.newline, template_dir=args.template_dir,
            stamp=args.stamp, **chosen,
        ))
    finally:
        if progress is not None:
            progress.close()
    for w in rendered.warnings:
        messages.warn(w)
    outputs, notes = place_files(args.output, rendered.files, target)
    for note in notes:
        messages.warn(note)
    created: list[Path] = []
    try:
        written = write_outputs(outputs, plan, Extras.of(args.report, args.plot, args.preview),
                                run_info(plan), timed, created)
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
    for extra in (args.report, args.plot, args.preview):
        stale = failed_name(extra) if extra else None
        if stale is not None and stale.is_file():  # the failure report of an earlier run
            with contextlib.suppress(OSError):
                stale.unlink()
                messages.info(f"removed the failure report {stale} of an earlier run")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["place"]:  # the placement search, a command of its own (a CL file named
        from postproc.place.cli import main as place  # "place" is ./place)

        return place(argv[1:])
    parser = build_parser()
    args = parser.parse_args(argv)
    messages = Messages(args.quiet, args.verbose)
    try:
        _check_options(args)
        if args.summary:
            return _summary(args)
        return _run(args, messages)
    except UsageError as err:
        messages.flush()
        parser.print_usage(sys.stderr)
        print(f"postproc: error: {shorten_numbers(str(err))}", file=sys.stderr)
        return EXIT_USAGE
    except PostprocError as err:
        messages.flush()
        print(f"postproc: {shorten_numbers(str(err))}", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:
        # The reader of our stdout went away (`postproc ... -o - | head`): stop quietly.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_INPUT
    except FileNotFoundError as err:
        messages.flush()
        print(f"postproc: {err.filename}: no such file", file=sys.stderr)
        return EXIT_INPUT
    except OSError as err:
        messages.flush()
        where = f"{err.filename}: " if err.filename else ""
        print(f"postproc: {where}{err.strerror or err}", file=sys.stderr)
        return EXIT_INPUT
    except MemoryError:
        messages.flush()
        print("postproc: out of memory (use a coarser --gamma-step or split the CL file)", file=sys.stderr)
        return EXIT_INPUT
    finally:
        messages.flush()


if __name__ == "__main__":
    sys.exit(main())
