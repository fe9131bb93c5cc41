"""Benchmark and figures of the collision model (README and the issue's closing note), in one run:

1. **Share** on the shipped five-axis sample (``samples/nx_variable_contour.cls``) in the fixture
   cell (``samples/cells/kr500_fixture.toml``): of the optimiser's own candidates (every CL point ×
   the 1° γ grid × 8 branches, its IK and feasibility codes), how many of the otherwise feasible
   ones collide, with which object and robot part, and on how many (point, γ) every feasible branch
   collides; the time of ``check_block`` against the optimiser's candidate evaluation of the same
   blocks (IK + Jacobian + index), timed in turns.
2. **Throughput**: capsule queries per second of ``check_joints`` on random poses near the objects.
3. **Agreement with coal** (exact distances) on random poses of every built-in robot with a box
   and a torus mesh where the arm goes, at the default 4 mm grid: false-free count, our
   clearance never above coal's, the largest and the mean difference where small.
4. **The 20k-point benchmark** (``bench_optimise.make_path(20000)``, 57.6 M candidates) with the
   part as a ≥ 100k-triangle mesh plus the fixture and the table: ``optimise`` without obstacles
   against ``optimise``'s evaluation plus ``check_block`` on its otherwise feasible candidates.

    python bench/bench_collision.py [--quick] [--json out.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from postproc.cl.reader import read_toolpath
from postproc.collision.block import check_block
from postproc.collision.model import cutter_from_toolpath, prepare
from postproc.collision.query import check_joints
from postproc.optimise.plan import Reason
from postproc.optimise.problem import Problem, build_problem
from postproc.optimise.search import optimise
from postproc.robot.cell import load_cell

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT / "samples"))


def blocks_of(problem: Problem) -> list[tuple[int, int]]:
    return list(problem.blocks())


def share(cell_path: Path, cls: Path, limit: int | None) -> dict[str, object]:
    tp = read_toolpath(cls)
    cell = load_cell(cell_path)
    t0 = time.perf_counter()
    model = prepare(cell, cutter_from_toolpath(tp))
    t_prep = time.perf_counter() - t0
    problem = build_problem(tp, cell)
    n_feas = n_coll = 0
    cells_feas = cells_all = 0
    by_obj: dict[str, int] = {}
    by_part: dict[str, int] = {}
    t_eval = t_col = 0.0
    point_share = []
    blocks = blocks_of(problem)[:limit] if limit else blocks_of(problem)
    for lo, hi in blocks:
        t0 = time.perf_counter()
        problem.evaluate_block(lo, hi)  # the optimiser's own evaluation of the block (for the time ratio)
        t1 = time.perf_counter()
        q, reason = problem.ik(lo, hi)
        chk = reason == Reason.FEASIBLE
        t2 = time.perf_counter()
        res = check_block(model, q, chk)
        t3 = time.perf_counter()
        t_eval += t1 - t0
        t_col += t3 - t2
        coll = res.collides & chk
        n_feas += int(chk.sum())
        n_coll += int(coll.sum())
        feas_cell = chk.any(axis=0)
        free_cell = (chk & ~coll).any(axis=0)
        cells_feas += int(feas_cell.sum())
        cells_all += int((feas_cell & ~free_cell).sum())
        with np.errstate(invalid="ignore", divide="ignore"):
            point_share.append((feas_cell & ~free_cell).sum(axis=1) / np.maximum(feas_cell.sum(axis=1), 1))
        for o in np.unique(res.obstacle[coll]):
            name = model.env.names[o] if o >= 0 else "(broad phase)"
            by_obj[name] = by_obj.get(name, 0) + int(np.sum(res.obstacle[coll] == o))
        for p in np.unique(res.part[coll]):
            name = model.part_names[p]
            by_part[name] = by_part.get(name, 0) + int(np.sum(res.part[coll] == p))
    ps = np.concatenate(point_share)
    return {
        "points": int(sum(hi - lo for lo, hi in blocks)),
        "prepare_s": round(t_prep, 3),
        "feasible_candidates": n_feas,
        "colliding_share_of_feasible": round(n_coll / max(n_feas, 1), 4),
        "gamma_cells_with_a_feasible_branch": cells_feas,
        "gamma_cells_all_feasible_branches_collide": round(cells_all / max(cells_feas, 1), 4),
        "points_with_some_colliding_gamma": round(float(np.mean(ps > 0)), 4),
        "points_where_over_half_the_gammas_collide": round(float(np.mean(ps > 0.5)), 4),
        "by_obstacle": by_obj,
        "by_part": dict(sorted(by_part.items(), key=lambda kv: -kv[1])),
        "evaluate_s": round(t_eval, 3),
        "check_block_s": round(t_col, 3),
        "check_over_evaluate": round(t_col / t_eval, 3),
    }


def throughput(cell_path: Path, n: int) -> dict[str, float]:
    cell = load_cell(cell_path)
    model = prepare(cell, (0.01, 0.075))
    rng = np.random.default_rng(3)
    robot = cell.robot
    q = rng.uniform(robot.q_min, robot.q_max, (n, 6))
    q[:, 0] = rng.uniform(-0.4, 0.4, n)  # facing the part
    caps = sum(len(g) for g in model.groups.values())
    check_joints(model, q[:100])
    t0 = time.perf_counter()
    res = check_joints(model, q)
    dt = time.perf_counter() - t0
    return {
        "poses": n,
        "capsules_per_pose": caps,
        "capsule_queries_per_s": round(n * caps * len(model.env) / dt),
        "poses_per_s": round(n / dt),
        "share_within_50mm": round(float(np.mean(res.clearance < 0.05)), 3),
    }


def agreement(n_poses: int) -> dict[str, object]:
    sys.path.insert(0, str(ROOT / "tests"))
    import warnings

    from test_collision_reference import _cell, _coal_min

    from postproc.robot.library import BUILTIN_ROBOTS

    out: dict[str, object] = {}
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in sorted(BUILTIN_ROBOTS):
            cell = _cell(name, Path(tmp))
            cell = dataclasses.replace(
                cell,
                collision=dataclasses.replace(cell.collision, resolution=0.004),  # type: ignore[arg-type]
            )
            model = prepare(cell)
            rng = np.random.default_rng(12)
            q = rng.uniform(cell.robot.q_min, cell.robot.q_max, (n_poses, 6))
            q[: n_poses // 2, 0] = rng.uniform(-0.2, 0.9, n_poses // 2)
            res = check_joints(model, q, exact_below=0.05)
            ours = res.clearance.astype(float)
            ref = _coal_min(model, cell, q)
            contact = ref <= 0
            close = ~contact & (ours < 0.05)
            # which capsule decides: thin ones (radius <= 0.2 m: tool, flange, wrist, forearm) are
            # answered by the fine field, the thick arm capsules by the coarse one beyond its band
            radius = {
                model.part_names[i]: float(g.radius[k])
                for g in model.groups.values()
                for k, i in enumerate(g.index)
            }
            thin = np.array([p >= 0 and radius[model.part_names[p]] <= 0.2 for p in res.part])
            row: dict[str, object] = {
                "poses": n_poses,
                "coal_contact": int(contact.sum()),
                "false_free": int(np.sum((ours > 0) & contact)),
                "ours_above_coal_by_1um": int(np.sum(ours[~contact] > ref[~contact] + 1e-6)),
                "false_contact": int(np.sum((ours <= 0) & ~contact)),
            }
            for label, sel in (("thin", close & thin), ("thick", close & ~thin)):
                diff = ref[sel] - ours[sel]
                row[f"close_{label}"] = int(sel.sum())
                row[f"max_diff_{label}_mm"] = round(float(diff.max()) * 1000, 1) if diff.size else None
                row[f"mean_diff_{label}_mm"] = round(float(diff.mean()) * 1000, 1) if diff.size else None
            out[name] = row
    return out


def bench_part(nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    """The part under ``bench_optimise.make_path``: its surface z = 40 + 20 sin(2πx/300) cos(2πy/200)
    mm (the tool tips lie on it), a closed height-field block from z = 0, 1 mm below the tips."""
    from make_meshes import part_mesh

    V, F = part_mesh(nx, ny)
    top = V[:, 2] > 0
    x, y = V[top, 0], V[top, 1]
    V[top, 2] = 40.0 + 20.0 * np.sin(2 * np.pi * x / 300.0) * np.cos(2 * np.pi * y / 200.0) - 1.0
    return V, F


def bench_20k(n: int) -> dict[str, object]:
    from bench_optimise import make_path
    from make_meshes import fixture_mesh, write_stl

    tp = make_path(n)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "meshes").mkdir()
        V, F = bench_part(251, 201)
        write_stl(folder / "meshes" / "part.stl", V, F, "part")
        V2, F2 = fixture_mesh(230.0)
        write_stl(folder / "meshes" / "fixture.stl", V2, F2, "fixture")
        text = (ROOT / "samples" / "cells" / "kr500_fixture.toml").read_text()
        (folder / "cell.toml").write_text(text)
        cell = load_cell(folder / "cell.toml")
        triangles = int(sum(o.faces.shape[0] for o in cell.collision.obstacles if o.faces is not None))
        t0 = time.perf_counter()
        model = prepare(cell, (0.010, 0.075))
        t_prep = time.perf_counter() - t0
    plain = dataclasses.replace(cell, collision=None)
    t0 = time.perf_counter()
    optimise(tp, plain)
    t_opt = time.perf_counter() - t0
    problem = build_problem(tp, plain)
    M = problem.M
    t_col = t_ik = 0.0
    n_chk = n_coll = 0
    for lo, hi in blocks_of(problem):
        t0 = time.perf_counter()
        q, reason = problem.ik(lo, hi)
        t1 = time.perf_counter()
        chk = reason == Reason.FEASIBLE
        res = check_block(model, q, chk)
        t2 = time.perf_counter()
        t_ik += t1 - t0
        t_col += t2 - t1
        n_chk += int(chk.sum())
        n_coll += int((res.collides & chk).sum())
    return {
        "points": n,
        "candidates": n * M * 8,
        "mesh_triangles": triangles,
        "prepare_s": round(t_prep, 2),
        "optimise_without_obstacles_s": round(t_opt, 2),
        "checked_candidates": n_chk,
        "colliding": n_coll,
        "check_block_s_one_thread": round(t_col, 2),
        "estimated_ratio_one_thread": round((t_opt + t_col + t_prep) / t_opt, 3),
        "estimated_ratio_two_threads": round((t_opt + t_col / 2 + t_prep) / t_opt, 3),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--skip-20k", action="store_true")
    ap.add_argument("--only-20k", action="store_true")
    args = ap.parse_args()
    cell_path = ROOT / "samples" / "cells" / "kr500_fixture.toml"
    out: dict[str, object] = {}
    cls = ROOT / "samples" / "nx_variable_contour.cls"
    if not args.only_20k:
        out["sample_share"] = share(cell_path, cls, 4 if args.quick else None)
        print(json.dumps(out["sample_share"], indent=1), flush=True)
        out["throughput"] = throughput(cell_path, 2000 if args.quick else 50000)
        print(json.dumps(out["throughput"], indent=1), flush=True)
        out["agreement"] = agreement(100 if args.quick else 400)
        print(json.dumps(out["agreement"], indent=1), flush=True)
    if not args.skip_20k:
        out["bench_20k"] = bench_20k(2000 if args.quick else 20000)
        print(json.dumps(out["bench_20k"], indent=1), flush=True)
    if args.json:
        args.json.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
