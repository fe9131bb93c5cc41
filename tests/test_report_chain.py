"""Report, plot and progress on the real chain: CL text -> read_toolpath -> load_cell -> optimise ->
report/plot."""

from __future__ import annotations

import hashlib
import io
import json

import numpy as np
import pytest
from conftest import shipped_cell

from postproc.cl.reader import read_toolpath
from postproc.cl.toolpath import RAPID
from postproc.optimise.maps import reduce_map
from postproc.optimise.search import optimise
from postproc.report.plot import MAX_COLUMNS, MAX_ROWS, build_figure, map_rgb, write_plot
from postproc.report.progress import Progress
from postproc.report.report import build_report, write_report
from postproc.report.schema import validate_report
from postproc.report.summary import tcp_deflection


def cl_text(n: int = 90) -> str:
    """An NX CLSF finishing pass in mm: a wavy line with a tilted, turning tool axis, one retract."""
    t = np.linspace(0.0, 1.0, n)
    x, y, z = 300 * t, 100 + 50 * np.sin(4 * np.pi * t), 40 + 20 * np.cos(3 * np.pi * t)
    tilt = np.deg2rad(20 + 15 * np.sin(3 * np.pi * t))
    az = 2 * np.pi * t
    i, j, k = np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)
    lines = [
        "TOOL PATH/FINISH,TOOL,BALL10",
        "TLDATA/MILL,10.0000,5.0000,75.0000,0.0000,0.0000",
        "MSYS/0.0000,0.0000,0.0000,1.0000000,0.0000000,0.0000000,0.0000000,1.0000000,0.0000000",
        "LOAD/TOOL,1",
        "SPINDL/RPM,12000.0000,CLW",
        "RAPID",
        f"GOTO/{x[0]:.4f},{y[0]:.4f},{z[0] + 30:.4f},{i[0]:.7f},{j[0]:.7f},{k[0]:.7f}",
        "FEDRAT/MMPM,2000.0000",
    ]
    for p in range(n):
        if p == n // 2:
            lines += [f"GOTO/{x[p]:.4f},{y[p]:.4f},{z[p] + 20:.4f}", "RAPID"]
        lines.append(f"GOTO/{x[p]:.4f},{y[p]:.4f},{z[p]:.4f},{i[p]:.7f},{j[p]:.7f},{k[p]:.7f}")
    lines += ["END-OF-PATH", ""]
    return "\n".join(lines)


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture(scope="module")
def chain():
    text = cl_text()
    toolpath = read_toolpath(text, name="wave.cls")
    stream = _Tty()
    with Progress(True, stream=stream) as progress:
        plan = optimise(toolpath, shipped_cell(), progress=progress)
    report = build_report(plan, input_name="wave.cls",
                          input_sha256=hashlib.sha256(text.encode()).hexdigest(),
                          options={"target": "krl"}, stage_seconds={"optimise": 1.0})
    return plan, report, stream.getvalue()


def test_real_plan_report_validates_after_writing(chain, tmp_path):
    plan, report, _ = chain
    write_report(report, tmp_path / "r.json")
    data = json.loads((tmp_path / "r.json").read_text(encoding="utf-8"))
    validate_report(data)
    assert data["input"]["points"] == len(plan) == len(data["points"]["q_deg"])
    assert set(data["baselines"]) == set(plan.baselines) and plan.baselines


def test_real_plan_numbers_are_the_plans(chain):
    plan, report, _ = chain
    assert report["points"]["q_deg"] == np.rad2deg(plan.q).tolist()
    assert report["points"]["gamma_deg"] == np.rad2deg(plan.gamma).tolist()
    assert report["points"]["kappa"] == plan.kappa.tolist()
    s = report["summary"]["plan"]
    cutting = plan.toolpath.kind != RAPID  # this path has no FROM/GOHOME
    assert report["summary"]["scope"] == "cutting" and 0 < s["points"] == int(cutting.sum()) < len(plan)
    assert s["kappa_min"] == float(plan.kappa[cutting].min()) and s["feasible"] == s["points"]
    assert s["kappa_mean"] == pytest.approx(float(plan.kappa[cutting].mean()), rel=1e-12)
    assert s["deflection_max_um"] == pytest.approx(float(plan.deflection[cutting].max()) * 1e6, rel=1e-12)
    starts = plan.segment_starts().tolist()
    assert [seg["first"] for seg in report["segments"]] == starts
    assert report["segments"][0]["start"] == "path start"
    # segments start only where the tool may leave the path: never at a rapid itself any more
    starts_at = {seg["start"] for seg in report["segments"][1:]}
    assert starts_at <= {"operation", "tool change", "reconfiguration"}
    assert report["motion"]["violations"] == 0 and report["motion"]["max_deviation_mm"] <= 0.1
    assert [t["before"] for t in report["transitions"]] == [t.before for t in plan.transitions]


def test_baseline_deflection_uses_the_optimisers_formula(chain):
    # The report computes baseline deflections from their joint values; on the plan's own joint
    # values the same function must give the optimiser's deflection.
    plan, _, _ = chain
    np.testing.assert_allclose(tcp_deflection(plan.cell, plan.q), plan.deflection, rtol=1e-9)


def test_report_shows_what_the_optimisation_bought(chain):
    _, report, _ = chain
    gains = report["summary"]["gain"]
    assert gains
    for name, g in gains.items():  # objective sum: the plan's mean κ is the best on the grid
        assert g["kappa_mean_ratio"] >= 1.0 - 1e-6, name


def test_progress_bar_of_the_real_optimiser(chain):
    _, _, text = chain
    assert "optimise" in text and "100%" in text and text.endswith("\n")


def _cell_pixels(plan, img, fig, ax, rows_cols):
    fig.canvas.draw()
    h = fig.canvas.get_width_height()[1]
    grid = np.rad2deg(plan.gamma_grid)
    out = []
    for c, r in rows_cols:
        px, py = ax.transData.transform((c + 1, grid[r]))  # column c is point c (no reduction here)
        out.append(img[int(round(h - py)), int(round(px)), :3].astype(int))
    return np.array(out)


def test_image_shows_the_real_maps_colours_cell_by_cell(chain, tmp_path):
    from matplotlib import colormaps
    from matplotlib.image import imread

    plan, _, _ = chain
    path = tmp_path / "map.png"
    write_plot(plan, path)
    img = np.rint(imread(str(path)) * 255).astype(np.uint8)
    fig, ax, _ = build_figure(plan)
    kappa, reason, pe, _ = reduce_map(plan.gamma_map, MAX_COLUMNS, MAX_ROWS)
    assert len(pe) - 1 == len(plan)  # small path: one column per point
    finite = plan.gamma_map.kappa[np.isfinite(plan.gamma_map.kappa)]
    expected = map_rgb(kappa, reason, float(finite.min()), float(finite.max()), colormaps["viridis"])
    # Cells away from every drawn line (chosen γ, baselines, segment starts) and from the edges.
    grid_deg = np.rad2deg(plan.gamma_grid)
    lines = [np.rad2deg(plan.gamma)] + [np.rad2deg(b.gamma) for b in plan.baselines.values()]
    starts = set(plan.segment_starts().tolist())
    rng = np.random.default_rng(7)
    picks = []
    for c in rng.permutation(np.arange(3, len(plan) - 3)):
        if {c - 1, c, c + 1, c + 2} & starts:
            continue
        for r in rng.permutation(np.arange(10, grid_deg.size - 10))[:40]:
            gap = min(abs((g[c - 1:c + 2] - grid_deg[r] + 180) % 360 - 180).min() for g in lines)
            if gap > 12:
                picks.append((int(c), int(r)))
                break
        if len(picks) >= 40:
            break
    assert len(picks) >= 20
    got = _cell_pixels(plan, img, fig, ax, picks)
    # A 1° row is about 1.3 px tall: the pixel at a row's centre may show its neighbour row.
    want = np.array([[expected[r + d, c] for d in (-1, 0, 1)] for c, r in picks], dtype=int)  # (P, 3, 3)
    err = np.abs(got[:, None, :] - want).max(axis=2).min(axis=1)  # (P,) best of the three rows
    assert err.max() <= 3
