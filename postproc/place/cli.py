"""``postproc place``: argument parsing, I/O and exit codes of the placement search; the work is in
``postproc.place.search.place``.

Exit status: 0 placed; 1 bad input, or no placement within the bounds (the message says which
bound binds); 2 usage error.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import sys
import tomllib
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from postproc.errors import CellError, PostprocError
from postproc.run import read_input

EXIT_OK, EXIT_INPUT, EXIT_USAGE = 0, 1, 2

EPILOG = """\
The search: a scrambled Sobol design over the [placement] bounds of the cell (default: anywhere the
arm could reach, a turn about the base's vertical axis, no tilt), each candidate scored on a
subsample of the path with the optimiser's kernel and joint-step rules (and the cell's obstacles),
a local search from the best few, then the full optimiser on the chosen placement: it is reported
only when the full run is feasible. Same input and options, same placement.

output (-o): the cell file with [workpiece] replaced (comments kept, the search's figures as a
comment); '-' writes it to standard output (the table then goes to standard error). Default:
CLSTEM.placed.toml in the current directory. Files are written to temporary names and renamed.

exit status: 0 placed, 1 bad input or no placement within the bounds (the message says which
bound binds), 2 usage error."""


class UsageError(Exception):
    """A problem with the command line itself (exit status 2)."""


def build_parser() -> argparse.ArgumentParser:
    from postproc.optimise.stiffness import INDICES

    p = argparse.ArgumentParser(
        prog="postproc place",
        description="Find where the part should sit in the cell so that the whole path is reachable "
        "and stiff.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", help="CL file (NX CLSF or APT), or - for standard input")
    p.add_argument("--cell", metavar="CELL.toml", help="work cell file (default: the shipped KR 500 cell)")
    p.add_argument("--robot", metavar="NAME|URDF", help="use this robot instead of the cell's")
    p.add_argument("-o", "--output", metavar="OUT.toml", help="the placed cell file, or - for stdout")
    p.add_argument("--report", metavar="FILE.json", help="write the search's report")
    p.add_argument("--index", choices=INDICES, metavar="INDEX", help="stiffness index (default: the cell's)")
    p.add_argument("--objective", choices=("sum", "maxmin"), help="objective (default: the cell's)")
    p.add_argument("--gamma-step", type=float, metavar="DEG", help="γ grid step of the full runs, degrees")
    p.add_argument("--seed", type=int, default=0, help="seed of the quasi-random design (default 0)")
    p.add_argument(
        "--evaluations", type=int, metavar="N", help="candidates of the design to score (default 192)"
    )
    p.add_argument(
        "--local",
        choices=("pattern", "nelder-mead"),
        default="pattern",
        help="local search: pattern (compass search, batched; default) or nelder-mead",
    )
    p.add_argument(
        "--compare",
        action="store_true",
        help="also run the optimiser at the cell's own placement, for the full comparison",
    )
    p.add_argument("--top", type=int, default=5, metavar="N", help="rows of the candidate table (default 5)")
    loud = p.add_mutually_exclusive_group()
    loud.add_argument("-q", "--quiet", action="store_true", help="no table, only errors and warnings")
    loud.add_argument("-v", "--verbose", action="store_true", help="stage times on stderr")
    return p


def _load_cell(args: argparse.Namespace) -> tuple[Any, Path]:
    from postproc.robot.cell import default_cell_path, load_cell, with_robot
    from postproc.robot.library import load_robot

    robot = load_robot(args.robot) if args.robot else None
    if args.cell:
        path = Path(args.cell)
        if not path.exists():
            raise PostprocError(f"{args.cell}: no such cell file")
    else:
        vendor = robot.vendor if robot is not None and robot.vendor in ("kuka", "abb") else "kuka"
        path = default_cell_path(vendor)
    cell = load_cell(path)
    if robot is not None:
        cell = with_robot(cell, robot)
    return cell, path


def _check(args: argparse.Namespace) -> None:
    if args.gamma_step is not None and not (
        0.05 <= args.gamma_step <= 180 and math.isfinite(args.gamma_step)
    ):
        raise UsageError(f"--gamma-step must be in [0.05, 180] degrees, got {args.gamma_step:.6g}")
    if args.evaluations is not None and not 1 <= args.evaluations <= 100_000:
        raise UsageError(f"--evaluations must be in [1, 100000], got {args.evaluations}")
    if not 1 <= args.top <= 100:
        raise UsageError(f"--top must be in [1, 100], got {args.top}")
    if args.file == "-" and args.output is None:
        raise UsageError("reading the CL file from standard input needs -o (a file, or - for stdout)")


def _output_path(args: argparse.Namespace) -> Path | None:
    if args.output == "-":
        return None
    if args.output:
        return Path(args.output)
    return Path(f"{Path(args.file).stem}.placed.toml")


def run(args: argparse.Namespace, warned: list[str]) -> int:
    from postproc.cl.reader import read_toolpath
    from postproc.emit.files import Staging
    from postproc.place import cellfile
    from postproc.place import report as place_report
    from postproc.place.search import Settings, place
    from postproc.place.text import summary
    from postproc.robot.cell import cell_from_dict

    source, display, raw = read_input(args.file)
    toolpath = read_toolpath(source)
    warned.extend(toolpath.warnings)
    cell, cell_path = _load_cell(args)
    settings = Settings(
        seed=args.seed,
        evaluations=args.evaluations or Settings.evaluations,
        local=args.local,
        compare=bool(args.compare),
        top=args.top,
    )
    result = place(
        toolpath,
        cell,
        index=args.index,
        objective=args.objective,
        gamma_step=None if args.gamma_step is None else math.radians(args.gamma_step),
        settings=settings,
    )
    out = _output_path(args)
    out_dir = (out.parent if out is not None else Path.cwd()).resolve()
    if out is not None and not out_dir.is_dir():
        raise PostprocError(f"{out}: directory {out.parent} does not exist")
    lines = summary(result, display, str(cell_path))
    text = cell_path.read_text(encoding="utf-8")
    placed, _ = cellfile.placed_text(
        text, result.chosen.placement, lines, cell_path.parent, out_dir, str(cell_path)
    )
    # what is written is what the full run checked: read it back as the loader does
    back = cell_from_dict(tomllib.loads(placed), str(out or "<stdout>"), out_dir)
    if not np.allclose(back.base_T_wobj, result.chosen.placement.pose(), rtol=0.0, atol=1e-12):
        raise CellError(str(out), "workpiece", "internal error: the written placement reads back differently")
    with Staging() as stage:
        if out is not None:
            stage.write_all({out: placed.encode("utf-8")})
        if args.report:
            rep = place_report.build_report(
                result,
                input_name=display,
                input_sha256=hashlib.sha256(raw).hexdigest(),
                options={
                    "cell": str(cell_path),
                    "robot": cell.robot.name,
                    "index": args.index,
                    "gamma_step_deg": args.gamma_step,
                    "output": str(out) if out else "-",
                },
                warnings=sorted(set(warned)),
            )
            tmp = stage.path(args.report)
            place_report.write(rep, tmp)
        written = stage.commit()
    if out is None:
        sys.stdout.write(placed)
        sys.stdout.flush()
    if not args.quiet:
        dest = sys.stderr if out is None else sys.stdout
        for line in lines:
            print(line, file=dest)
        for path in written:
            print(f"wrote {path}", file=dest)
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    warned: list[str] = []

    def flush() -> None:
        counts: dict[str, int] = {}
        for w in warned:
            counts[w] = counts.get(w, 0) + 1
        for w, n in counts.items():
            print(f"postproc: warning: {w}" + (f" (x{n})" if n > 1 else ""), file=sys.stderr)
        warned.clear()

    try:
        _check(args)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                return run(args, warned)
            finally:
                warned.extend(str(w.message) for w in caught)
    except UsageError as err:
        parser.print_usage(sys.stderr)
        print(f"postproc place: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except PostprocError as err:
        print(f"postproc: {err}", file=sys.stderr)
        return EXIT_INPUT
    except OSError as err:
        where = f"{err.filename}: " if err.filename else ""
        print(f"postproc: {where}{err.strerror or err}", file=sys.stderr)
        return EXIT_INPUT
    except MemoryError:
        print("postproc: out of memory", file=sys.stderr)
        return EXIT_INPUT
    finally:
        flush()
