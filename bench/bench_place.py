"""Benchmark and figures of the placement search (``postproc place``), in one run (README figures):

1. time of ``place`` on the 20k-point benchmark path of ``bench_optimise.py`` (its generator and
   cell), split by stage, against one full ``optimise`` of the same path timed in the same run;
2. on each shipped sample and on a generated path placed deliberately out of reach: the placement
   found and the full run's κ min / mean and worst deflection there, against the shipped cell's
   placement (same robot, tool and constraints), for both objectives;
3. how the design size and the local method change the result (``--methods``).

    python bench/bench_place.py              # 1 and 2 (several minutes on 2 shared cores)
    python bench/bench_place.py --timing     # 1 only
    python bench/bench_place.py --figures    # 2 only
    python bench/bench_place.py --methods    # 3 only
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_optimise import make_cell, make_path  # noqa: E402

from postproc.cl.reader import read_toolpath  # noqa: E402
from postproc.errors import UnreachableError  # noqa: E402
from postproc.optimise.search import optimise  # noqa: E402
from postproc.place.figures import plan_figures  # noqa: E402
from postproc.place.search import Settings, place  # noqa: E402
from postproc.place.written import written  # noqa: E402

SAMPLES = ("nx_variable_contour.cls", "nx_3plus2.cls", "fusion_apt.cls")


def timing(n: int) -> None:
    cell = make_cell()
    tp = make_path(n)
    t0, c0 = time.perf_counter(), time.process_time()
    optimise(tp, cell)
    t_opt, c_opt = time.perf_counter() - t0, time.process_time() - c0
    t0, c0 = time.perf_counter(), time.process_time()
    res = place(tp, cell)
    t_place, c_place = time.perf_counter() - t0, time.process_time() - c0
    s = res.seconds
    search = s["prepare"] + s["global"] + s["local"] + s.get("front", 0.0)
    print(
        f"{n} points, {len(res.setup.sub)} in the subsample; one full optimise: {t_opt:.1f} s "
        f"({c_opt:.1f} s CPU)"
    )
    print(
        f"place: {t_place:.1f} s = {t_place / t_opt:.2f}x one optimise ({c_place:.1f} s CPU: "
        f"{c_place / c_opt:.2f}x its CPU time); search {search:.1f} s "
        f"({search / t_opt:.2f}x), final full run(s) {s['final']:.1f} s ({s['final'] / t_opt:.2f}x)"
    )
    print("  stages: " + ", ".join(f"{k} {v:.1f} s" for k, v in s.items()))
    g, lo = res.stages[0], res.stages[1]
    print(
        f"  global {g.notes['evaluated']} evaluated ({g.feasible} feasible), local {len(lo.evaluations)}: "
        f"{len(res.runs)} full run(s); {res.chosen.placement.text()}"
    )


def _full(tp, cell, objective: str):  # type: ignore[no-untyped-def]
    try:
        return plan_figures(optimise(tp, cell, objective=objective)), ""
    except UnreachableError as err:
        return None, str(err).split("; first: ")[0]


def _row(label: str, f, note: str = "") -> str:  # type: ignore[no-untyped-def]
    if f is None:
        return f"| {label} | infeasible | | | {note} |"
    return f"| {label} | {f.kappa_min:.4f} | {f.kappa_mean:.4f} | {f.deflection_max_um:.0f} | {note} |"


def figures() -> None:
    from postproc.robot.cell import load_cell

    cell = load_cell(ROOT / "samples" / "cells" / "kr500_spindle.toml")
    cases = [(name, read_toolpath(ROOT / "samples" / name), cell) for name in SAMPLES]
    far = dataclasses.replace(cell, base_T_wobj=cell.base_T_wobj.copy())
    far.base_T_wobj[:3, 3] = [3.3, -0.1, 0.3]  # 1.7 m farther than the shipped placement: out of reach
    cases.append(("generated 2000 points, part at x 3300 mm", make_path(2000), far))
    print("| path, objective | min κ (N/µm) | mean κ (N/µm) | worst deflection (µm) | placement |")
    print("|---|---|---|---|---|")
    for name, tp, c in cases:
        for objective in ("sum", "maxmin"):
            here, err = _full(tp, c, objective)
            t0 = time.perf_counter()
            res = place(tp, c, objective=objective)
            dt = time.perf_counter() - t0
            w = written(c.base_T_wobj)
            print(
                _row(f"{name}, {objective}: cell's placement", here, w.text() + (f" ({err})" if err else ""))
            )
            print(
                _row(
                    f"{name}, {objective}: **placed**",
                    res.chosen.figures,
                    f"{res.chosen.placement.text()}, {dt:.0f} s",
                )
            )


def methods() -> None:
    from postproc.robot.cell import load_cell

    cell = load_cell(ROOT / "samples" / "cells" / "kr500_spindle.toml")
    tp = read_toolpath(ROOT / "samples" / "nx_variable_contour.cls")
    print("| design evaluations | local | coarse objective | full κ min | full κ mean | seconds |")
    print("|---|---|---|---|---|---|")
    for objective in ("sum", "maxmin"):
        for ev in (64, 192):
            for local in ("pattern", "nelder-mead"):
                t0 = time.perf_counter()
                res = place(
                    tp,
                    cell,
                    objective=objective,
                    settings=Settings(evaluations=ev, local=local, compare=False),
                )
                dt = time.perf_counter() - t0
                f = res.chosen.figures
                assert f is not None
                print(
                    f"| {objective} {ev} | {local} | {-res.chosen.candidate.loss:.4f} | {f.kappa_min:.4f} | "
                    f"{f.kappa_mean:.4f} | {dt:.0f} |"
                )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timing", action="store_true")
    parser.add_argument("--figures", action="store_true")
    parser.add_argument("--methods", action="store_true")
    parser.add_argument("--points", type=int, default=20000)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    everything = not (args.timing or args.figures or args.methods)
    if args.timing or everything:
        timing(args.points)
    if args.figures or everything:
        figures()
    if args.methods:
        methods()
    np.seterr(all="ignore")


if __name__ == "__main__":
    main()
