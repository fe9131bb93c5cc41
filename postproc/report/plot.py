"""The γ map (the "optimisation map" of robot-machining software) and κ along the path, as an image.

Top: κ over (CL point × γ) in a perceptual colour map (viridis) with a labelled colour bar in N/µm;
cells where no pose is feasible are painted in a fixed colour per reason (none of them occurs in
viridis); the chosen γ is the white line, the baselines thin lines; dashed verticals mark segment
boundaries. Bottom: κ along the path for the plan and each baseline.

A path with more points than the image has columns is reduced without hiding a bad point: the points
are binned into columns and each column keeps its worst value (the smallest κ, and an infeasibility
reason whenever any point of the bin has one in that γ row), by the map's own rule
(``postproc.optimise.maps.reduce_map``; the map of a long path is binned already, its bins refine
these columns, so the image is the one the whole map would give). matplotlib is the optional extra
``plot``; it is imported only here, and only the object-oriented Agg canvas is used (no pyplot, no
global backend switch).
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from postproc.errors import TargetError
from postproc.optimise.maps import DISPLAY_COLUMNS, reduce_map
from postproc.optimise.plan import REASONS, Reason
from postproc.report.atomic import write_bytes_atomic
from postproc.report.summary import plan_summaries

if TYPE_CHECKING:
    from postproc.optimise.plan import Plan

#: Fill colour of each infeasibility reason (RGB 0..255), indexed by reason code. Chosen far from
#: every colour of viridis (checked by a test) and from each other.
REASON_COLOURS: dict[str, tuple[int, int, int]] = {
    "unreachable": (160, 160, 160),  # grey
    "joint limit": (228, 26, 28),  # red
    "wrist singularity": (255, 127, 0),  # orange
    "shoulder singularity": (247, 129, 191),  # pink
    "elbow singularity": (166, 86, 40),  # brown
    "joint step": (0, 0, 0),  # black
    "collision": (152, 78, 163),  # purple
}
#: A cell with neither κ nor reason (not evaluated).
NO_DATA_COLOUR = (255, 255, 255)

#: Line styles of the baselines: (label, colour, dash pattern).
BASELINE_STYLES: dict[str, tuple[str, str, Any]] = {
    "greedy": ("greedy, point by point", "#00c8e0", "--"),
    "constant": ("best constant γ", "#e040fb", "--"),
    "min_motion": ("minimum joint motion", "#1565c0", ":"),
}
_OTHER_BASELINE: tuple[str, Any] = ("#607d8b", "-.")

#: Point columns of the map image at most (one of the map's ``DISPLAY_COLUMNS``: shown exactly).
MAX_COLUMNS = DISPLAY_COLUMNS[0]
#: Above this many segments their starts are marked by ticks above the map, not lines through it.
MAX_SEGMENT_LINES = 40
#: Operations are named on the κ plot when there are at most this many.
MAX_OPERATION_LABELS = 12
#: γ rows of the map image at most.
MAX_ROWS = 720
PLOT_FORMATS = ("png", "svg", "pdf")


def reduce_series(values: NDArray[np.floating[Any]], edges: NDArray[np.int64]) -> NDArray[np.float64]:
    """The smallest finite value of ``values (N,)`` in each bin ``edges (n+1,)`` (NaN if none)."""
    v = np.asarray(values, dtype=np.float64)
    if len(edges) - 1 == v.shape[0]:
        return v
    return np.fmin.reduceat(v, edges[:-1])


def _wrap_deg(gamma: NDArray[np.float64]) -> NDArray[np.float64]:
    """γ in degrees wrapped into [-180, 180)."""
    return (np.rad2deg(np.asarray(gamma, dtype=np.float64)) + 180.0) % 360.0 - 180.0


def gamma_line_xy(
    gamma: NDArray[np.float64], starts: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """x = 1-based point number, y = wrapped γ in degrees, broken (NaN) at every wrap of ±180° and
    at every segment start ``starts`` (γ may jump there: the robot moves there with a PTP)."""
    g = _wrap_deg(gamma)
    x = np.arange(1, g.shape[0] + 1, dtype=np.float64)
    jumps = np.union1d(np.flatnonzero(np.abs(np.diff(g)) > 180.0) + 1, starts[starts > 0])
    return np.insert(x, jumps, np.nan), np.insert(g, jumps, np.nan)


def _lone_points(n: int, starts: NDArray[np.int64]) -> NDArray[np.int64]:
    """Indices of one-point segments (a line cannot show them; they get a dot)."""
    bounds = np.r_[starts, n]
    return starts[np.diff(bounds) == 1] if starts.size else np.zeros(0, dtype=np.int64)


def map_rgb(
    kappa: NDArray[np.float32], reason: NDArray[np.uint8], vmin: float, vmax: float, cmap: Any
) -> NDArray[np.uint8]:
    """``(n, m)`` reduced map -> ``(m, n, 3)`` uint8 image, γ rows, point columns."""
    span = vmax - vmin if vmax > vmin else 1.0
    norm = np.clip((kappa.astype(np.float64) - vmin) / span, 0.0, 1.0)
    rgb = (np.asarray(cmap(np.nan_to_num(norm)))[..., :3] * 255.0 + 0.5).astype(np.uint8)  # (n, m, 3)
    rgb[~np.isfinite(kappa)] = NO_DATA_COLOUR
    for code, name in enumerate(REASONS):
        if code == Reason.FEASIBLE:
            continue
        rgb[reason == code] = REASON_COLOURS[name]
    return np.ascontiguousarray(rgb.transpose(1, 0, 2))


def _import_matplotlib() -> Any:
    try:
        import matplotlib  # noqa: F401
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as err:
        raise TargetError(
            "--plot needs matplotlib, which is not installed: pip install 'postproc[plot]'"
        ) from err
    return Figure, FigureCanvasAgg


def render_plot(
    plan: Plan, fmt: str = "png", *, dpi: int = 110, max_columns: int = MAX_COLUMNS
) -> bytes:
    """The γ map and κ plot of ``plan`` as image bytes in ``fmt`` (png, svg or pdf)."""
    fig, _, _ = build_figure(plan, dpi=dpi, max_columns=max_columns)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt)
    return buf.getvalue()


def build_figure(plan: Plan, *, dpi: int = 110, max_columns: int = MAX_COLUMNS) -> tuple[Any, Any, Any]:
    """``(figure, map axes, κ axes)`` on an Agg canvas; the map's data coordinates are
    x = 1-based CL point, y = γ in degrees."""
    figure_cls, canvas_cls = _import_matplotlib()
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from matplotlib.patheffects import Normal, Stroke

    n = len(plan)
    if n == 0:
        raise TargetError("--plot: the plan has no points, nothing to draw")
    grid = np.rad2deg(np.asarray(plan.gamma_grid, dtype=np.float64))
    gmap = plan.gamma_map
    if grid.shape[0] != gmap.kappa.shape[1]:
        raise ValueError("plan.gamma_grid does not match the γ columns of plan.gamma_map")
    if gmap.points != n:
        raise ValueError(f"plan.gamma_map covers {gmap.points} points, the plan has {n}")
    step = float(np.median(np.diff(grid))) if grid.shape[0] > 1 else 360.0
    kappa_r, reason_r, pe, ge = reduce_map(gmap, max_columns, MAX_ROWS)
    vmin, vmax = gmap.kappa_range if gmap.kappa_range is not None else (0.0, 1.0)  # of every cell
    cmap = colormaps["viridis"]
    rgb = map_rgb(kappa_r, reason_r, vmin, vmax, cmap)
    counts = gmap.counts  # every (point, γ) cell, also of a binned map

    fig = figure_cls(figsize=(13.0, 8.2), dpi=dpi, layout="constrained")
    canvas_cls(fig)
    gs = fig.add_gridspec(2, 2, height_ratios=(3.0, 1.45), width_ratios=(1.0, 0.018))
    ax = fig.add_subplot(gs[0, 0])
    cax = fig.add_subplot(gs[0, 1])
    ax2 = fig.add_subplot(gs[1, 0], sharex=ax)
    fig.add_subplot(gs[1, 1]).set_axis_off()

    # Point p (0-based) is drawn at x = p + 1; bin [a, b) spans x in [a + 0.5, b + 0.5).
    # Row r of the grid spans γ_r ± step/2; reduced rows are bins of equal size (ge).
    y0 = grid[0] - step / 2.0
    y1 = grid[-1] + step / 2.0
    y_img = y0 + step * float(ge[1] - ge[0]) * (len(ge) - 1)  # >= y1 when the last bin is short
    # Columns have equal width except the last: draw them on the uniform grid of the first bin.
    # (Columns made of a binned map's rows at a resolution it was not binned for are unequal by
    # less than a row: spread evenly over the path.)
    width = float(pe[1] - pe[0])
    sizes = np.diff(pe)[:-1]
    x_img = 0.5 + width * (len(pe) - 1) if np.all(sizes == sizes[:1]) else n + 0.5
    ax.imshow(
        rgb,
        origin="lower",
        aspect="auto",
        interpolation="nearest",
        extent=(0.5, x_img, y0, y_img),
    )
    ax.set_xlim(0.5, n + 0.5)
    ax.set_ylim(y0, y1)
    index_name = plan.index
    fig.colorbar(
        ScalarMappable(norm=Normalize(vmin, vmax), cmap=cmap),
        cax=cax,
        label=f"κ ({index_name} index), N/µm",
    )

    all_starts = plan.segment_starts()
    starts = all_starts[1:]
    ticks_only = starts.size > MAX_SEGMENT_LINES
    if starts.size and not ticks_only:
        ax.vlines(starts + 0.5, y0, y1, colors="white", linestyles="--", linewidth=0.7, alpha=0.8)
        ax2.vlines(starts + 0.5, 0, 1, transform=ax2.get_xaxis_transform(), colors="0.55",
                   linestyles="--", linewidth=0.7, alpha=0.8)
    elif starts.size:  # many segments: short ticks above the map instead of lines through it
        ax.vlines(starts + 0.5, 1.0, 1.025, transform=ax.get_xaxis_transform(), colors="black",
                  linewidth=0.8, clip_on=False)
        ax2.vlines(starts + 0.5, 0.97, 1.0, transform=ax2.get_xaxis_transform(), colors="0.35",
                   linewidth=0.6)

    handles: list[Any] = []
    for name, base in plan.baselines.items():
        label, colour, dash = BASELINE_STYLES.get(name, (name, *_OTHER_BASELINE))
        bx, by = gamma_line_xy(base.gamma, all_starts)
        ax.plot(bx, by, color=colour, linestyle=dash, linewidth=0.9)
        handles.append(Line2D([], [], color=colour, linestyle=dash, linewidth=1.2, label=label))
    px, py = gamma_line_xy(plan.gamma, all_starts)
    ax.plot(px, py, color="white", linewidth=1.6,
            path_effects=[Stroke(linewidth=3.0, foreground="black"), Normal()])
    lone = _lone_points(n, all_starts)
    if lone.size:
        ax.plot(lone + 1.0, _wrap_deg(plan.gamma[lone]), linestyle="none", marker="o", markersize=2.5,
                markerfacecolor="white", markeredgecolor="black", markeredgewidth=0.6)
    handles.insert(0, Line2D([], [], color="white", linewidth=1.6, label=f"plan ({plan.objective})",
                             path_effects=[Stroke(linewidth=3.0, foreground="black"), Normal()]))
    # reconfiguration points: where the plan retracts, turns by a joint move and comes back
    recon = np.array([t.before - 1 for t in plan.transitions if t.reason == "reconfigure"], dtype=np.int64)
    if recon.size:
        ax.plot(recon + 1.0, _wrap_deg(plan.gamma[recon]), linestyle="none", marker="D", markersize=5,
                markerfacecolor="#ffd92f", markeredgecolor="black", markeredgewidth=0.8, zorder=5)
        handles.insert(1, Line2D([], [], linestyle="none", marker="D", markersize=5,
                                 markerfacecolor="#ffd92f", markeredgecolor="black",
                                 label=f"reconfiguration ({_count(int(recon.size))})"))
    if starts.size:
        where = ", ticks on top" if ticks_only else ""
        label = f"segment start ({_count(starts.size + 1)} segments{where})"
        handles.append(Line2D([], [], color="0.4", linestyle="-" if ticks_only else "--", linewidth=0.8,
                              label=label))
    for code, name in enumerate(REASONS):
        if code != Reason.FEASIBLE and counts[code]:
            label = f"{name} ({_share(counts[code], counts.sum())})"
            if code == Reason.COLLISION:  # the search checks lazily: only near the plan
                label = f"collision near the plan ({_share(counts[code], counts.sum())}; rest unchecked)"
            handles.append(Patch(facecolor=_hex(REASON_COLOURS[name]), edgecolor="0.3", label=label))
    no_data = gmap.not_evaluated
    if no_data:
        handles.append(Patch(facecolor=_hex(NO_DATA_COLOUR), edgecolor="0.3",
                             label=f"not evaluated ({_share(no_data, counts.sum())})"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.0, -0.015), ncol=min(len(handles), 5),
              fontsize=8, frameon=False, borderaxespad=0.0)
    ax.set_ylabel("γ about the tool axis (deg)")
    ax.tick_params(labelbottom=False)
    reduced = len(pe) - 1 < n
    note = (
        f"; {_count(n)} points shown as {_count(len(pe) - 1)} columns, worst value per column"
        if reduced
        else ""
    )
    robot = plan.cell.robot
    ax.set_title(
        f"γ map: {plan.toolpath.source or 'tool path'} on {robot.name}, index {plan.index}, "
        f"objective {plan.objective}, grid {step:g}°" + (f"\n{note.lstrip('; ')}" if note else ""),
        fontsize=10,
        pad=12,
    )

    # κ along the path.
    centres = (pe[:-1] + pe[1:] - 1) / 2.0 + 1.0 if reduced else np.arange(1, n + 1, dtype=np.float64)
    scope, s_plan, s_base = plan_summaries(plan)  # the report's numbers, by the same code
    for name, base in plan.baselines.items():
        label, colour, dash = BASELINE_STYLES.get(name, (name, *_OTHER_BASELINE))
        s = s_base[name]
        ax2.plot(centres, reduce_series(base.kappa, pe), color=colour, linestyle=dash, linewidth=1.0,
                 label=f"{label}: {_summary_text(s)}")
    # Infeasible points of a series (gaps in a line, or hidden by a column minimum) as a rug at the bottom.
    series = [(base.kappa, BASELINE_STYLES.get(name, (name, *_OTHER_BASELINE))[1])
              for name, base in plan.baselines.items()]
    for rank, (values, colour) in enumerate([(plan.kappa, "black"), *series]):
        bad = ~np.isfinite(np.asarray(values, dtype=np.float64))
        if bad.any():
            bad_cols = np.logical_or.reduceat(bad, pe[:-1]) if reduced else bad
            ax2.plot(centres[bad_cols], np.full(int(bad_cols.sum()), 0.02 + 0.035 * rank), marker="|",
                     linestyle="none", color=colour, markersize=6, transform=ax2.get_xaxis_transform())
    ax2.plot(centres, reduce_series(plan.kappa, pe), color="black", linewidth=1.4,
             label=f"plan ({plan.objective}): {_summary_text(s_plan)}")
    if s_plan.kappa_min_index is not None and s_plan.kappa_min is not None:
        i = s_plan.kappa_min_index
        ax2.plot([i + 1], [s_plan.kappa_min], marker="v", color="#e41a1c", markersize=7, linestyle="none")
        right_half = i + 1 > n / 2
        ax2.annotate(f"min {s_plan.kappa_min:.3f} at point {i + 1} (line {int(plan.toolpath.line[i])})",
                     (i + 1, s_plan.kappa_min), textcoords="offset points",
                     xytext=(-8, -4) if right_half else (8, -4), ha="right" if right_half else "left",
                     va="top", fontsize=8, color="#b71c1c", annotation_clip=False)
    # Operation names at their first point (the segment table in the report has the details).
    ops = np.asarray(plan.toolpath.op)
    op_starts = np.flatnonzero(np.r_[True, np.diff(ops) != 0]) if n else np.zeros(0, dtype=np.int64)
    if 1 < op_starts.size <= MAX_OPERATION_LABELS:
        for start in op_starts.tolist():
            k = int(ops[start])
            name = plan.toolpath.operations[k].name if 0 <= k < len(plan.toolpath.operations) else str(k)
            ax2.axvline(start + 0.5, color="0.25", linewidth=0.9)
            ax2.text(start + 0.5, 0.97, f" {name[:24]}", transform=ax2.get_xaxis_transform(), fontsize=7,
                     va="top", ha="left", color="0.2", clip_on=True)
    ax2.set_xlabel("CL point")
    ax2.set_ylabel("κ (N/µm)" + (", min per column" if reduced else ""))
    ax2.grid(True, color="0.88", linewidth=0.6)
    scope_text = "over the cutting motions" if scope == "cutting" else "over all points"
    ax2.legend(loc="upper left", bbox_to_anchor=(0.0, -0.2), ncol=2, fontsize=8, frameon=False,
               borderaxespad=0.0, title=f"κ and worst deflection under {_force(plan)} {scope_text}",
               title_fontsize=8, alignment="left")

    return fig, ax, ax2


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def _count(n: int) -> str:
    return f"{n:,}".replace(",", " ")


def _share(count: int, total: int) -> str:
    pct = 100.0 * count / total if total else 0.0
    return f"{pct:.1f}% of cells" if pct >= 0.1 else "<0.1% of cells"


def _force(plan: Plan) -> str:
    return f"{plan.cell.stiffness_index.nominal_force:g} N"


def _summary_text(s: Any) -> str:
    if s.kappa_min is None:
        return "no feasible point"
    text = f"min {s.kappa_min:.3f}, mean {s.kappa_mean:.3f} N/µm"
    if s.deflection_max_um is not None:
        text += f", {s.deflection_max_um:.0f} µm"
    if s.feasible < s.points:
        text += f", {s.points - s.feasible} infeasible"
    return text


def write_plot(plan: Plan, path: str | os.PathLike[str], *, dpi: int = 110) -> Path:
    """Write the γ map and κ plot of ``plan`` to ``path`` (format from the suffix: .png, .svg, .pdf),
    atomically. Raises ``TargetError`` without matplotlib (with the install command) or for an
    unknown suffix."""
    target = Path(path)
    fmt = target.suffix.lower().lstrip(".")
    if fmt not in PLOT_FORMATS:
        raise TargetError(f"--plot {target}: unknown image type {target.suffix!r}; use .png, .svg or .pdf")
    data = render_plot(plan, fmt, dpi=dpi)
    return write_bytes_atomic(target, data)
