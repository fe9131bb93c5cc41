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
4. **Time with and without obstacles**: ``optimise`` (the lazy collision rounds, the safe-motion
   stage and the motion checker's sweeps included) against ``optimise`` of the same path in the
   same cell without its obstacles, alternating in one process, the min of ``--repeats`` runs each:
   on the shipped sample, and on the 20k-point benchmark (``bench_optimise.make_path(20000)``,
   57.6 M candidates) with the part as a 201 824-triangle mesh 1 mm under the tool tips, the
   sample's fixture (pedestal and clamping plate) and the table.

    python bench/bench_collision.py [--quick] [--json out.json] [--repeats 2]
    python bench/bench_collision.py --only-20k --profile prof.out   # cProfile the obstacle run
    python bench/bench_collision.py --only-sample-time              # the sample's time pair only

Each time pair runs with the distance field cache off (``cold``: the obstacle run builds its
fields, as the first run on a part file does) and filled (``warm``: a later run on the same part
and fixture files); ``--field-cache cold|warm`` runs one of them.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from postproc.cl.reader import read_toolpath
from postproc.cl.toolpath import FEED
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


def bench_cell(folder: Path) -> Path:
    """The fixture cell of the samples with the bench part (``bench_part``, 201 824 triangles) and
    the sample's fixture (the pedestal and the clamping plate up to z = 40 mm, 0-40 mm below the
    part's top) as its meshes, written under ``folder`` -> the cell file's path. (A taller plate
    leaves no clear γ at the passes next to it: the run is refused.)"""
    from make_meshes import fixture_mesh, write_stl

    (folder / "meshes").mkdir(exist_ok=True)
    V, F = bench_part(251, 201)
    write_stl(folder / "meshes" / "part.stl", V, F, "part")
    V2, F2 = fixture_mesh(40.0)
    write_stl(folder / "meshes" / "fixture.stl", V2, F2, "fixture")
    text = (ROOT / "samples" / "cells" / "kr500_fixture.toml").read_text()
    (folder / "cell.toml").write_text(text)
    return folder / "cell.toml"


def timed_pair(tp: object, cell_path: Path, repeats: int, profile: Path | None = None) -> dict[str, object]:
    """``optimise`` of ``tp`` in the cell at ``cell_path`` without its obstacles and with them
    (each run on a freshly loaded cell, so that the obstacle run prepares its distance fields as a
    user's run does), alternating, ``repeats`` times each -> the min of each, their ratio, the
    obstacle run's stages and collision figures; ``profile``: cProfile the first obstacle run."""
    times: dict[str, list[float]] = {"without": [], "with": []}
    cpu: dict[str, list[float]] = {"without": [], "with": []}  # the process's CPU seconds: less
    # sensitive than the wall time to what else runs on a shared machine
    stages: dict[str, float] = {}
    info: dict[str, object] = {}
    kappa: dict[str, float] = {}
    for rep in range(repeats):
        for label in ("without", "with"):
            cell = load_cell(cell_path)
            if label == "without":
                cell = dataclasses.replace(cell, collision=None)
            prof = None
            if profile is not None and label == "with" and rep == 0:
                import cProfile

                prof = cProfile.Profile()
                prof.enable()
            t0, c0 = time.perf_counter(), time.process_time()
            plan = optimise(tp, cell)  # type: ignore[arg-type]
            dt = time.perf_counter() - t0
            cpu[label].append(time.process_time() - c0)
            if prof is not None:
                prof.disable()
                prof.dump_stats(str(profile))
            times[label].append(dt)
            cut = np.asarray(plan.toolpath.kind) == FEED  # the cutting motions
            kappa[label] = float(np.mean(np.asarray(plan.kappa)[cut]))
            if label == "with" and dt <= min(times["with"]):
                by_time = sorted(plan.stage_seconds.items(), key=lambda kv: -kv[1])
                stages = {k: round(v, 2) for k, v in by_time}
                col = dict(plan.collision)
                info = {k: col.get(k) for k in ("rounds", "checked_candidates", "colliding_candidates",
                                                 "points_avoided", "moves_avoided", "seconds")}
                info["motion_min_clearance_mm"] = col.get("motion_min_clearance_mm")
                info["motion_violations"] = plan.motion.get("violations")
            print(f"  {label} obstacles: {dt:.1f} s wall, {cpu[label][-1]:.1f} s CPU", flush=True)
    t_without, t_with = min(times["without"]), min(times["with"])
    pairs = [w / wo for w, wo in zip(times["with"], times["without"], strict=True)]
    return {
        "optimise_without_obstacles_s": round(t_without, 2),
        "optimise_with_obstacles_s": round(t_with, 2),
        "ratio": round(t_with / t_without, 3),
        "ratio_per_pair": [round(x, 3) for x in pairs],
        "cpu_without_s": round(min(cpu["without"]), 2),
        "cpu_with_s": round(min(cpu["with"]), 2),
        "cpu_ratio": round(min(cpu["with"]) / min(cpu["without"]), 3),
        "all_runs_s": {k: [round(x, 1) for x in v] for k, v in times.items()},
        "kappa_mean_without": round(kappa["without"], 4),
        "kappa_mean_with": round(kappa["with"], 4),
        "stages_with_s": stages,
        "collision": info,
    }


@contextlib.contextmanager
def field_cache(mode: str) -> Iterator[None]:
    """``cold``: the distance field cache off (every obstacle run builds its fields, as the first
    run on a part file does); ``warm``: the cache on, in a folder of this run only (a later run on
    the same part and fixture files)."""
    old = {k: os.environ.get(k) for k in ("POSTPROC_FIELD_CACHE", "POSTPROC_CACHE_DIR")}
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["POSTPROC_FIELD_CACHE"] = "on" if mode == "warm" else "off"
        os.environ["POSTPROC_CACHE_DIR"] = tmp
        try:
            yield
        finally:
            for k, v in old.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v


def bench_20k(n: int, repeats: int, profile: Path | None, modes: list[str]) -> dict[str, object]:
    """The issue's measurement: ``optimise`` on ``bench_optimise.make_path(n)`` with the part as a
    201 824-triangle mesh 1 mm under the tool tips (the cutter's flutes touch it, nothing else
    may), the fixture and the table, against ``optimise`` without obstacles, in the same run; per
    field cache mode (``field_cache``)."""
    from bench_optimise import make_path

    tp = make_path(n)
    out: dict[str, object] = {"points": n}
    with tempfile.TemporaryDirectory() as tmp:
        cell_path = bench_cell(Path(tmp))
        for mode in modes:
            with field_cache(mode):
                cell = load_cell(cell_path)
                obstacles = cell.collision.obstacles
                triangles = int(sum(o.faces.shape[0] for o in obstacles if o.faces is not None))
                t0 = time.perf_counter()
                prepare(cell, (0.010, 0.075))  # warm: fills the cache
                t_prep = time.perf_counter() - t0
                one: dict[str, object] = {"mesh_triangles": triangles, "prepare_s": round(t_prep, 2)}
                print(f" field cache {mode}:", flush=True)
                one.update(timed_pair(tp, cell_path, repeats, profile if mode == modes[0] else None))
                out[f"field_cache_{mode}"] = one
    return out


def bench_sample(repeats: int, profile: Path | None, modes: list[str]) -> dict[str, object]:
    """The same pair on the shipped five-axis sample in ``samples/cells/kr500_fixture.toml``."""
    tp = read_toolpath(ROOT / "samples" / "nx_variable_contour.cls")
    cell_path = ROOT / "samples" / "cells" / "kr500_fixture.toml"
    out: dict[str, object] = {"points": len(tp)}
    for mode in modes:
        with field_cache(mode):
            prepare(load_cell(cell_path), cutter_from_toolpath(tp))  # warm: fills the cache
            print(f" field cache {mode}:", flush=True)
            prof = profile if mode == modes[0] else None
            out[f"field_cache_{mode}"] = timed_pair(tp, cell_path, repeats, prof)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--skip-20k", action="store_true")
    ap.add_argument("--only-20k", action="store_true")
    ap.add_argument("--only-sample-time", action="store_true", help="only the fixture sample's time pair")
    ap.add_argument("--repeats", type=int, default=2, help="runs of each side of a time pair (min taken)")
    ap.add_argument("--profile", type=Path, help="cProfile the first obstacle run into this file")
    ap.add_argument("--field-cache", choices=("cold", "warm", "both"), default="both",
                    help="time pairs with the distance field cache off (cold), filled (warm), or both")
    args = ap.parse_args()
    modes = ["cold", "warm"] if args.field_cache == "both" else [args.field_cache]
    cell_path = ROOT / "samples" / "cells" / "kr500_fixture.toml"
    out: dict[str, object] = {}
    cls = ROOT / "samples" / "nx_variable_contour.cls"
    if args.only_sample_time:
        out["sample_time"] = bench_sample(args.repeats, args.profile, modes)
        print(json.dumps(out["sample_time"], indent=1), flush=True)
    elif not args.only_20k:
        out["sample_share"] = share(cell_path, cls, 4 if args.quick else None)
        print(json.dumps(out["sample_share"], indent=1), flush=True)
        out["throughput"] = throughput(cell_path, 2000 if args.quick else 50000)
        print(json.dumps(out["throughput"], indent=1), flush=True)
        out["agreement"] = agreement(100 if args.quick else 400)
        print(json.dumps(out["agreement"], indent=1), flush=True)
        out["sample_time"] = bench_sample(1 if args.quick else args.repeats, None, modes)
        print(json.dumps(out["sample_time"], indent=1), flush=True)
    if not args.skip_20k and not args.only_sample_time:
        out["bench_20k"] = bench_20k(2000 if args.quick else 20000, args.repeats, args.profile, modes)
        print(json.dumps(out["bench_20k"], indent=1), flush=True)
    if args.json:
        args.json.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
