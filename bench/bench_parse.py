"""CL parsing speed: our reader against a plain Lark LALR parse of the same grammar, same run.

    python bench/bench_parse.py                      # both generated files, 100k GOTOs each
    python bench/bench_parse.py --motions 20000 --repeat 5
    python bench/bench_parse.py --files DIR [DIR ...]  # also the real CL files in DIR (MB/s each)

Two generated inputs of about N GOTOs:

* ``realistic``: what a real NX finishing program looks like: ``PAINT/COLOR`` every 5-40 GOTOs
  (NX marks engage, cut and retract moves that way), a modal tool axis (a 3-value GOTO where the
  axis stays, 6 values where it changes), ``RAPID`` and an engage ``FEDRAT`` between passes, feed
  changes, ``$$`` comments and 2 % of the GOTOs continued with ``$`` (half of them inside a number,
  as CATIA writes them), in several ``TOOL PATH`` operations;
* ``sample``: ``samples/make_samples.py``'s NX variable-contour program scaled to N motions (long
  runs of GOTOs, CIRCLE engage/retract arcs).

Rows per input:

* ``read_toolpath (fast)``: the default reader (regex + numpy for the hot records, Lark for the
  rest, full semantics: arcs linearised, events, operations) -> ToolPath;
* ``read_toolpath (fast=False)``: every record through Lark's LALR parser with our inline
  Transformer, then the same interpreter -> the same ToolPath;
* ``Lark LALR + inline Transformer``: only the parse to records (no semantics);
* ``Lark LALR, tree``: a plain Lark parse of the same grammar building its parse tree, of the
  statement text (continuations joined beforehand, not timed: the grammar reads statements).

MB/s is the file size (UTF-8 bytes) over the best CPU time; ratios are against the plain Lark tree.
"""

from __future__ import annotations

import argparse
import importlib.util
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def sample_text(motions: int) -> str:
    spec = importlib.util.spec_from_file_location("make_samples", ROOT / "samples" / "make_samples.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    text: str = mod.bench_text(motions)
    return text


def _num(v: float) -> str:
    return f"{v:.4f}"


def _axis(v: float) -> str:
    return f"{v:.7f}"


def realistic_text(motions: int, seed: int = 7) -> str:
    """A generated NX-like finishing program of about ``motions`` GOTOs (see the module docstring)."""
    rng = np.random.default_rng(seed)
    lines: list[str] = []
    n_goto = 0
    op = 0
    colors = ("186", "211", "31", "42")
    while n_goto < motions:
        op += 1
        lines += [
            f"TOOL PATH/VC_FINISH_{op},TOOL,BALL_D10",
            "TLDATA/MILL,10.0000,5.0000,75.0000,0.0000,0.0000",
            "MSYS/0.0000,0.0000,0.0000,1.0000000,0.0000000,0.0000000,0.0000000,1.0000000,0.0000000",
            "$$ centerline data",
            "PAINT/PATH",
            "PAINT/SPEED,10",
            f"LOAD/TOOL,{op},ADJUST,{op}",
            "SPINDL/RPM,8000.0000,CLW",
        ]
        x0, y0 = rng.uniform(0, 50, 2)
        for _pass in range(int(rng.integers(20, 60))):
            if n_goto >= motions:
                break
            y = y0 + 2.0 * _pass
            tilt = rng.uniform(0.1, 0.5)
            a = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
            lines += ["PAINT/COLOR,186", "RAPID"]
            lines.append(f"GOTO/{_num(x0)},{_num(y)},{_num(60.0)},{_axis(a[0])},{_axis(a[1])},{_axis(a[2])}")
            lines += ["PAINT/COLOR,211", "FEDRAT/MMPM,250.0000"]
            n_goto += 1
            k = 0
            n_pass = int(rng.integers(100, 400))
            next_paint = int(rng.integers(5, 41))
            feed_set = False
            for k in range(n_pass):
                x = x0 + 0.5 * k
                z = 5.0 + 3.0 * np.sin(0.05 * k + _pass)
                if k == 2 and not feed_set:
                    lines.append("FEDRAT/MMPM,2500.0000")
                    feed_set = True
                if rng.random() < 0.3:  # the tool axis changes: NX writes it
                    tilt += rng.normal(0, 0.01)
                    a = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
                    rec = f"GOTO/{_num(x)},{_num(y)},{_num(z)},{_axis(a[0])},{_axis(a[1])},{_axis(a[2])}"
                else:
                    rec = f"GOTO/{_num(x)},{_num(y)},{_num(z)}"
                if rng.random() < 0.02:  # a continuation: between values or inside a number
                    cut = rec.index(",", 6) + 1 if rng.random() < 0.5 else len(rec) - 3
                    lines += [rec[:cut] + "$", "    " + rec[cut:]]
                else:
                    lines.append(rec)
                n_goto += 1
                next_paint -= 1
                if next_paint == 0:
                    lines.append(f"PAINT/COLOR,{colors[int(rng.integers(0, 4))]}")
                    next_paint = int(rng.integers(5, 41))
                if rng.random() < 0.005:
                    lines.append("$$ engage")
            lines += ["PAINT/COLOR,42", "FEDRAT/MMPM,1000.0000"]
            lines.append(f"GOTO/{_num(x0 + 0.5 * k)},{_num(y)},{_num(40.0)}")
            n_goto += 1
        lines += ["PAINT/SPEED,10", "PAINT/TOOL,NOMORE", "END-OF-PATH"]
    return "\n".join(lines) + "\n"


def _best(fn: Callable[[], object], repeat: int) -> tuple[float, float, object]:
    """Best wall time and best CPU time of ``repeat`` runs (CPU time is what a shared, loaded
    machine distorts least), and the last result."""
    wall, cpu, out = float("inf"), float("inf"), None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu, out


def bench(name: str, text: str, repeat: int, slow_repeat: int) -> None:
    from postproc.cl import grammar, lexer
    from postproc.cl.reader import read_toolpath

    mb = len(text.encode()) / 1e6
    statements = lexer.join(lexer.normalise(text), name).text
    rows: list[tuple[str, float, float, str]] = []
    t, c, tp = _best(lambda: read_toolpath(text), repeat)
    rows.append(("read_toolpath (fast)", t, c, f"{len(tp)} motions"))  # type: ignore[arg-type]
    t, c, tp2 = _best(lambda: read_toolpath(text, fast=False), slow_repeat)
    rows.append(("read_toolpath (fast=False)", t, c, f"{len(tp2)} motions"))  # type: ignore[arg-type]
    t, c, recs = _best(lambda: grammar.parse_records(statements, "bench"), slow_repeat)
    rows.append(("Lark LALR + inline Transformer", t, c, f"{len(recs)} records"))  # type: ignore[arg-type]
    t, c, _ = _best(lambda: grammar.plain_parser().parse(statements), slow_repeat)
    rows.append(("Lark LALR, tree", t, c, "parse tree"))
    ref_c = rows[-1][2]
    print(
        f"{name}: {mb:.2f} MB, {text.count(chr(10))} lines, {text.count('GOTO')} GOTO, "
        f"{text.count('PAINT')} PAINT, {text.count('$' + chr(10))} continuations"
    )
    print(f"  {'':32s} {'wall s':>7s} {'cpu s':>7s} {'MB/s':>7s} {'vs Lark tree':>13s}  result")
    for row, t, c, what in rows:
        print(f"  {row:32s} {t:7.3f} {c:7.3f} {mb / c:7.2f} {ref_c / c:12.1f}x  {what}")


def bench_files(directory: Path, repeat: int) -> None:
    from postproc.cl.reader import read_toolpath
    from postproc.errors import PostprocError

    print(f"real files in {directory} (best of {repeat}, CPU time):")
    skip = (".md", ".txt", ".json", ".toml")
    for path in sorted(p for p in directory.iterdir() if p.is_file() and not p.name.lower().endswith(skip)):
        data = path.read_bytes()
        try:
            _, c, tp = _best(lambda: read_toolpath(path), repeat)  # noqa: B023
        except PostprocError as err:
            print(f"  {path.name:40s} {len(data) / 1e3:9.1f} kB  refused: {str(err).splitlines()[0][:60]}")
            continue
        print(
            f"  {path.name:40s} {len(data) / 1e3:9.1f} kB {len(data) / 1e6 / c:7.2f} MB/s  {len(tp)} motions"
        )  # type: ignore[arg-type]


def main() -> None:
    ap = argparse.ArgumentParser(description="CL parsing speed (MB/s)")
    ap.add_argument("--motions", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--slow-repeat", type=int, default=1, help="repeats of the slow (Lark) rows")
    ap.add_argument("--files", type=Path, nargs="+", help="also time every CL file in these directories")
    args = ap.parse_args()

    from postproc.cl import grammar

    grammar.parser()  # build both parsers outside the timing
    grammar.plain_parser()
    print(
        f"(best of {args.repeat} for the fast reader, {args.slow_repeat} for the others; ratios on CPU time)"
    )
    bench("realistic", realistic_text(args.motions), args.repeat, args.slow_repeat)
    bench("sample", sample_text(args.motions), args.repeat, args.slow_repeat)
    for directory in args.files or ():
        bench_files(directory, args.repeat)


if __name__ == "__main__":
    main()
