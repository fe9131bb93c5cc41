"""The ``postproc`` command: argument parsing and exit codes only. The parsed command line becomes a
``postproc.run.Request``, which ``postproc.run.run`` carries out through the stages.

Exit status: 0 done, 1 bad input or no feasible plan, 2 usage error.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
from collections.abc import Sequence
from pathlib import Path

from postproc.errors import PostprocError
from postproc.run import (  # noqa: F401  (Stages, stages: what a test substitutes)
    OPTION_FLAGS,
    Messages,
    Request,
    Stages,
    UsageError,
    plan_only,
    read_input,
    run,
    stages,
    target_options,
)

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


_LONG_NUMBER = re.compile(r"-?\d{13,}(?:\.\d*)?(?:[eE][-+]?\d+)?|-?\d+\.\d{13,}(?:[eE][-+]?\d+)?")


def shorten_numbers(message: str) -> str:
    """A message with every number of more than 12 digits written with 6 significant digits
    (``1000000000000000052504760255204420248704468581108...`` becomes ``1e+300``)."""
    return _LONG_NUMBER.sub(lambda m: f"{float(m.group(0)):.6g}", message)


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
    parser.add_argument(
        "--summary", action="store_true",
        help="print a summary of the tool path (with --plan: and of its plan) and write nothing",
    )
    parser.add_argument(
        "--plan", action="store_true",
        help="with --summary: also plan the path as a program run would (--cell, --robot, --target, "
        "--index, --objective, --gamma-step) and print the plan's figures: kappa, cycle time, "
        "transitions and reconfigurations, the motion check's largest deviation and smallest clearance",
    )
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


def _summary(args: argparse.Namespace, messages: Messages) -> int:
    from postproc.cl.reader import read_toolpath
    from postproc.cl.summary import summary_dict, summary_text

    plan = None
    if args.plan:
        toolpath, plan = plan_only(request(args), messages, stages())
    else:
        source, _, _ = read_input(args.file)
        toolpath = read_toolpath(source)
    if plan is not None:
        from postproc.report.plan_summary import plan_summary_dict, plan_summary_text
    if args.json:
        d = summary_dict(toolpath)
        if plan is not None:
            d["plan"] = plan_summary_dict(plan)
        json.dump(d, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(summary_text(toolpath))
        if plan is not None:
            sys.stdout.write(plan_summary_text(plan_summary_dict(plan)))
    return EXIT_OK


def _check_options(args: argparse.Namespace) -> None:
    if args.json and not args.summary:
        raise UsageError("--json needs --summary")
    if args.plan and not args.summary:
        raise UsageError("--plan needs --summary")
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
    given = given_options(args)  # the form of every --target-option
    if args.target:
        from postproc.emit.targets import get_target

        target = get_target(args.target)
        target_options(given, target, "")  # before any work
        if args.output == "-" and len(target.suffixes) > 1:
            raise UsageError(f"target {args.target} writes several files; -o - needs a single-file "
                             "target (give a directory)")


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


def request(args: argparse.Namespace) -> Request:
    """The run that the parsed command line ``args`` asks for."""
    return Request(
        file=args.file, target=args.target, cell=args.cell, robot=args.robot, output=args.output,
        index=args.index, objective=args.objective, gamma_step_deg=args.gamma_step,
        max_lines=args.max_lines, template_dir=args.template_dir, target_options=given_options(args),
        newline=args.newline, stamp=args.stamp, report=args.report, plot=args.plot,
        preview=args.preview, quiet=args.quiet,
    )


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
            return _summary(args, messages)
        run(request(args), messages, stages())
        return EXIT_OK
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
