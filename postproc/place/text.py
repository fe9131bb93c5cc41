"""The search's figures as text: the summary and the table of the top candidates, for the terminal
and for the placed cell file's comment block (the same lines)."""

from __future__ import annotations

import numpy as np

from postproc.place.evaluate import Evaluation
from postproc.place.figures import PlanFigures
from postproc.place.search import FullRun, PlacementResult
from postproc.place.written import written


def _n(x: float, fmt: str) -> str:
    return format(x, fmt) if np.isfinite(x) else "-"


def figures_text(f: PlanFigures) -> str:
    """``κ min 0.2003, mean 0.2408 N/µm, worst deflection 811 µm, joint margin 2.0° (A2)``."""
    ct = f"{f.cycle_time_s:.1f} s" if f.cycle_time_s is not None else "-"
    return (
        f"κ min {_n(f.kappa_min, '.4f')}, mean {_n(f.kappa_mean, '.4f')} N/µm, worst deflection "
        f"{_n(f.deflection_max_um, '.0f')} µm, joint margin {_n(f.margin_deg, '.1f')}° ({f.margin_joint}), "
        f"cycle time {ct}"
    )


def coarse_text(e: Evaluation) -> str:
    if not e.feasible:
        return f"infeasible: {e.why}"
    return (
        f"κ min {e.kappa_min:.4f}, mean {e.kappa_mean:.4f} N/µm, joint margin {_n(e.margin_deg, '.1f')}° "
        f"({e.margin_joint}) (coarse)"
    )


def run_text(r: FullRun) -> str:
    if r.figures is None:
        return f"infeasible in the full run: {r.error.split('; first: ')[-1][:200]}"
    hits = ""
    if r.hits:
        n = sum(r.hits.values())
        first = next(iter(r.hits))
        hits = f"; {n} poses of the plan collide ({first} …)"
    return figures_text(r.figures) + hits


def table(result: PlacementResult) -> list[str]:
    """The top candidates, one row each (coarse figures; the chosen one marked)."""
    tilt = bool(np.any(np.abs([e.v[4:] for e in result.top]) > 1e-9)) if result.top else False
    head = "  #     x mm     y mm     z mm   turn °" + ("  tilt x°  tilt y°" if tilt else "")
    head += "   κ min  κ mean  margin     stage"
    rows = [head]
    for k, e in enumerate(result.top):
        x, y, z = e.v[0] * 1e3, e.v[1] * 1e3, e.T[2, 3] * 1e3
        row = f"{k + 1:3d} {x:8.1f} {y:8.1f} {z:8.1f} {np.rad2deg(e.v[3]):8.2f}"
        if tilt:
            row += f" {np.rad2deg(e.v[4]):8.2f} {np.rad2deg(e.v[5]):8.2f}"
        margin = f"{_n(e.margin_deg, '.1f')} {e.margin_joint}"
        row += f"  {e.kappa_min:.4f}  {e.kappa_mean:.4f}  {margin:>7}  {e.stage:>8}"
        if e is result.chosen.candidate:
            row += "  <- chosen"
        rows.append(row)
    return rows


def at_bounds(result: PlacementResult) -> str:
    """The bounds the chosen placement sits on (within 0.1 % of the range), e.g. ``the lower end
    of placement.x_mm [1000, 2600]``, or ""."""
    b = result.setup.bounds
    v = result.chosen.candidate.v
    out = []
    for i in np.flatnonzero(b.free):
        tol = 1e-3 * (b.hi[i] - b.lo[i])
        if i == 3 and b.hi[i] - b.lo[i] >= 2 * np.pi - 1e-9:
            continue  # a whole turn has no end
        for side, edge in (("lower", b.lo[i]), ("upper", b.hi[i])):
            if abs(v[i] - edge) <= tol:
                out.append(f"the {side} end of {b.describe(int(i))}")
    return ", ".join(out)


def summary(result: PlacementResult, cl_name: str, cell_name: str) -> list[str]:
    """The lines the terminal shows and the placed cell file carries as its comment."""
    s = result.setup
    chosen = result.chosen
    w = chosen.placement
    cell_w = written(s.cell.base_T_wobj, w.quaternion is not None)
    at_bound = at_bounds(result)
    lines = [
        f"placed for {cl_name} in {cell_name} ({s.cell.robot.name}), objective {s.objective}, index "
        f"{s.index or s.cell.stiffness_index.index}, seed {result.settings.seed}",
        f"placement: {w.text()}" + (f" (at {at_bound}: beyond it may be stiffer)" if at_bound else ""),
        f"  full run: {run_text(chosen)}",
        f"the cell's placement before: {cell_w.text()}"
        + ("" if s.input_in_bounds else " (outside the [placement] bounds)"),
    ]
    c = result.compared
    if c is not None and c is not chosen:
        lines.append(f"  full run: {run_text(c)}")
    elif c is chosen:
        lines.append("  the same placement")
    else:
        lines.append(f"  {coarse_text(result.input)}")
    n_pts = len(s.toolpath)
    grid = 360.0 / s.problem.grid.size
    lines.append(
        f"top candidates (coarse: {len(s.sub)} of {n_pts} points, γ every {grid:g}°; κ N/µm, joint margin °):"
    )
    lines.extend(f"  {row}" for row in table(result))
    g, loc = result.stages[0], result.stages[1]
    g_ok = sum(e.feasible for e in g.evaluations if e.stage == g.name)
    rejected = [r for r in result.runs if not r.feasible]
    lines.append(
        f"search: {g.notes.get('draws', 0)} draws, {g.notes.get('passed_screen', 0)} pass the reach and "
        f"keep-out screen, {g.notes.get('evaluated', 0)} evaluated ({g_ok} feasible); local "
        f"{loc.notes.get('method', '-')} {len(loc.evaluations)} ({loc.feasible} feasible); "
        f"{len(result.runs)} full run{'s' if len(result.runs) != 1 else ''}"
        + (f" ({len(rejected)} infeasible)" if rejected else "")
    )
    lines.append("seconds: " + ", ".join(f"{k} {v:.1f}" for k, v in result.seconds.items()))
    if chosen.hits:
        lines.append(
            "warning: the optimiser does not avoid collisions yet: the plan it chooses here touches "
            + ", ".join(f"{k} at {v} poses" for k, v in list(chosen.hits.items())[:3])
            + " (the search found a collision-free γ at every subsample point)"
        )
    return lines
