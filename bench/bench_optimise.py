"""Benchmark of the γ optimiser, in one run (README figures):

1. candidate evaluation rate (IK branch + Jacobian + index) of the fused kernel against a naive
   per-pose loop (our scalar IK, Pinocchio FK + frame Jacobian, numpy eigenvalues) on a subset;
2. end-to-end ``optimise`` on a generated 20k-point five-axis path at 1°, all branches, with the
   cost of every stage;
3. peak memory of ``optimise`` for 100k points, measured in a subprocess (``ru_maxrss``).

    python bench/bench_optimise.py            # everything (about a minute on 2 cores; the
                                              # 20k case also once with 1 thread)
    python bench/bench_optimise.py --quick    # smaller sizes, for a smoke test
    python bench/bench_optimise.py --headline # κ of the plan and the baselines on the 5-axis sample
    python bench/bench_optimise.py --modes 100000 [--pairs 2]
                                              # this tree with the candidates kept whole against
                                              # the same run forced into windows, alternating
    python bench/bench_optimise.py --scale 20000,100000,1000000 --baseline ../base [--budget-gib 2]
                                              # wall time and peak RSS of optimise per size, each
                                              # size in its own subprocess, this tree against the
                                              # source tree ``--baseline`` (a checkout of the
                                              # previous revision) in the same run, alternating;
                                              # --budget-gib: the memory budget of the run (a size
                                              # beyond it must be refused early, with its message)

The cell is ``samples/cells/kr500_spindle.toml`` when it exists, else the same KR 500 with a
spindle built in code.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from postproc.cl.toolpath import FEED, RAPID, Operation, ToolPath
from postproc.optimise import kernel
from postproc.optimise.plan import Plan, Reason
from postproc.optimise.search import optimise
from postproc.robot.model import Cell

ROOT = Path(__file__).resolve().parents[1]


def make_cell(root: Path = ROOT) -> Cell:
    path = root / "samples" / "cells" / "kr500_spindle.toml"
    if path.exists():
        from postproc.robot.cell import load_cell

        return load_cell(path)
    from postproc.robot.library import load_robot

    robot = load_robot("kr500_r2800_2")
    ft = np.eye(4)
    ft[:3, :3] = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]
    ft[:3, 3] = [0.25, 0.0, 0.12]
    bw = np.eye(4)
    bw[:3, 3] = [1.6, -0.3, 0.3]
    assert robot.stiffness is not None
    return Cell(
        robot=robot, flange_T_tcp=ft, base_T_wobj=bw, stiffness=robot.stiffness, stiffness_source="robot data"
    )


def make_path(n: int, seed: int = 0) -> ToolPath:
    """A five-axis finish over a wavy 300 × 200 mm surface: passes along x in alternating
    directions (zigzag with a retract: each pass starts with a rapid, so it is a segment), the tool
    tilted 10–40° from the surface normal towards the feed direction, 2 m/min, one operation."""
    rng = np.random.default_rng(seed)
    passes = max(1, int(np.sqrt(n / 12)))
    per = int(np.ceil(n / passes))
    u = np.linspace(0, 1, per)
    pts, axes = [], []
    for k in range(passes):
        x = 0.3 * (u if k % 2 == 0 else u[::-1])
        y = np.full(per, 0.2 * k / max(passes - 1, 1))
        zs = 0.04 + 0.02 * np.sin(2 * np.pi * x / 0.3) * np.cos(2 * np.pi * y / 0.2)
        # surface normal of z = f(x, y)
        fx = 0.02 * (2 * np.pi / 0.3) * np.cos(2 * np.pi * x / 0.3) * np.cos(2 * np.pi * y / 0.2)
        fy = -0.02 * (2 * np.pi / 0.2) * np.sin(2 * np.pi * x / 0.3) * np.sin(2 * np.pi * y / 0.2)
        nrm = np.stack([-fx, -fy, np.ones(per)], 1)
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        tilt = np.deg2rad(25 + 15 * np.sin(2 * np.pi * (x / 0.3 + k / passes)))
        lead = np.stack([np.ones(per) * (1 if k % 2 == 0 else -1), np.zeros(per), np.zeros(per)], 1)
        lead -= np.sum(lead * nrm, axis=1, keepdims=True) * nrm
        lead /= np.linalg.norm(lead, axis=1, keepdims=True)
        a = np.cos(tilt)[:, None] * nrm + np.sin(tilt)[:, None] * lead
        pts.append(np.stack([x, y, zs], 1))
        axes.append(a)
    xyz = np.concatenate(pts)[:n]
    axis = np.concatenate(axes)[:n]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    kind = np.full(n, FEED, np.int8)
    kind[::per] = RAPID
    feed = np.where(kind == RAPID, np.nan, 2.0 / 60)
    del rng
    return ToolPath(
        source=f"generated-{n}",
        xyz=xyz,
        axis=axis,
        line=np.arange(n, dtype=np.int64) + 1,
        kind=kind,
        feed=feed,
        op=np.zeros(n, np.int32),
        operations=(Operation("finish", "ball", np.eye(4), 1),),
    )


def naive_rate(cell: Cell, tp: ToolPath, n_poses: int) -> tuple[float, int]:
    """Per pose: our scalar IK (``kinematics.ik`` on one pose), then per branch within the
    limits Pinocchio FK + frame Jacobian (LOCAL_WORLD_ALIGNED at the tcp) and numpy's eigvalsh of
    the xiong matrix.  Returns candidates per second (8 per pose) and the number evaluated."""
    import pinocchio as pin

    from postproc.optimise import stiffness as S
    from postproc.optimise.problem import gamma_grid
    from postproc.robot import kinematics

    robot = cell.robot
    model = pin.buildModelFromUrdf(str(robot.urdf))
    fid = model.getFrameId("flange")
    placement = pin.SE3(cell.flange_T_tcp[:3, :3], cell.flange_T_tcp[:3, 3])
    frame = pin.Frame("tcp", model.frames[fid].parentJoint, fid, placement, pin.FrameType.OP_FRAME)
    tcp = model.addFrame(frame)
    data = model.createData()
    M = gamma_grid(cell.gamma_step).size
    rng = np.random.default_rng(1)
    z = -tp.axis
    from postproc.optimise import frames

    x_ref = frames.transported_x_ref(z, tp.op)
    R0 = np.stack([x_ref, np.cross(z, x_ref), z], axis=2)
    Rw = cell.base_T_wobj[:3, :3]
    pts = rng.integers(0, len(tp), n_poses)
    gam = gamma_grid(cell.gamma_step)[rng.integers(0, M, n_poses)]
    tcp_T_flange = np.linalg.inv(cell.flange_T_tcp)
    lo, hi = robot.q_min + cell.constraints.limit_margin, robot.q_max - cell.constraints.limit_margin
    t0 = time.perf_counter()
    for j, g in zip(pts.tolist(), gam.tolist(), strict=True):
        c, s = np.cos(g), np.sin(g)
        Rt = R0[j] @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        T = np.eye(4)
        T[:3, :3] = Rw @ Rt
        T[:3, 3] = Rw @ tp.xyz[j] + cell.base_T_wobj[:3, 3]
        qs = kinematics.ik(robot, (T @ tcp_T_flange)[None])[0]
        for q in qs:
            if np.isnan(q).any() or np.any(q < lo) or np.any(q > hi):
                continue
            pin.framesForwardKinematics(model, data, q)
            J = pin.computeFrameJacobian(model, data, q, tcp, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            C = J @ np.diag(1.0 / cell.stiffness) @ J.T
            Ms = S.xiong_metric_sqrt(data.oMf[tcp].rotation[:, 2][None], cell.stiffness_index.rho)[0]
            np.linalg.eigvalsh(Ms @ C @ Ms)
    dt = time.perf_counter() - t0
    return 8 * n_poses / dt, 8 * n_poses


def kernel_rate(cell: Cell, tp: ToolPath, n_points: int) -> dict[str, float]:
    """The optimiser's evaluation stage (IK of all 8 branches, Jacobian and index of the feasible
    candidates, joint-step masks) over ``n_points`` × the 1° grid, threads as in optimise."""
    import dataclasses

    sub = n_points

    small = dataclasses.replace(
        tp,
        xyz=tp.xyz[:sub],
        axis=tp.axis[:sub],
        line=tp.line[:sub],
        kind=tp.kind[:sub],
        feed=tp.feed[:sub],
        op=tp.op[:sub],
    )
    from postproc.optimise import search
    from postproc.optimise.evaluate import evaluate
    from postproc.optimise.problem import build_problem

    t0, c0 = time.perf_counter(), time.process_time()
    problem = build_problem(small, cell, threads=search.THREADS)
    store = evaluate(problem)
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    cands = 8 * sub * problem.M
    feas = float(np.mean(store.reason == Reason.FEASIBLE))
    return {"candidates": cands, "seconds": dt, "cpu": cpu, "rate": cands / dt, "feasible_fraction": feas}


def timed_optimise(tp: ToolPath, cell: Cell) -> tuple[Plan, float, float, float]:
    """``optimise`` with its wall and CPU seconds, and the wall seconds until the evaluation
    stage (every candidate's IK, κ and masks) reported its last block."""
    marks: dict[str, float] = {}

    def progress(stage: str, done: int, total: int) -> None:
        marks[stage] = time.perf_counter()

    t0, c0 = time.perf_counter(), time.process_time()
    plan = optimise(tp, cell, progress=progress)
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    return plan, dt, cpu, marks.get("evaluate", t0) - t0


def memory_child(n: int, budget_gib: float = 0.0, force_windowed: bool = False) -> None:
    """``optimise`` on ``make_path(n)``; prints one JSON line: seconds, peak RSS, κ min (or the
    error when the run is refused). Imports only what every revision of the optimiser has, so
    that the child runs against a previous revision's source tree too (``--baseline``)."""
    import postproc
    from postproc.errors import PostprocError
    from postproc.optimise import search

    if budget_gib:
        search.memory_limit = lambda: int(budget_gib * 2**30)  # type: ignore[assignment]
    if force_windowed:  # every run keeps its candidates in windows (``--modes``)
        from postproc.optimise import store

        store.WHOLE_STORE_BYTES = 0
    cell = make_cell(Path(postproc.__file__).resolve().parents[1])  # the cell file of the tree under test
    tp = make_path(n)
    t0 = time.perf_counter()
    try:
        plan = optimise(tp, cell)
    except PostprocError as e:
        dt = time.perf_counter() - t0
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(json.dumps({"points": n, "seconds": dt, "peak_rss_mib": peak, "refused": str(e)}))
        return
    dt = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # MiB (Linux: KiB)
    print(
        json.dumps({"points": n, "seconds": dt, "peak_rss_mib": peak, "kappa_min": float(plan.kappa.min()),
                    "gamma_sha": __import__("hashlib").sha1(plan.gamma.tobytes()).hexdigest()[:12],
                    "stages": {k: round(v, 2) for k, v in plan.stage_seconds.items()}})
    )


def _load() -> str:
    """The machine's load averages (1, 5, 15 min), printed around every timed comparison."""
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def run_child(
    n: int, tree: Path | None, budget_gib: float, force_windowed: bool = False
) -> dict[str, object]:
    """``memory_child(n)`` in a subprocess, with ``tree``'s ``postproc`` first on the path."""
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(tree), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    cmd = [sys.executable, __file__, "--memory-child", str(n)]
    if budget_gib:
        cmd += ["--budget-gib", str(budget_gib)]
    if force_windowed:
        cmd += ["--force-windowed"]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    result: dict[str, object] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def scale(sizes: list[int], baseline: Path | None, budget_gib: float) -> None:
    """Time and peak RSS per size, this tree and the baseline tree alternating (see the module
    docstring); the ratios are the result, the absolute figures only a hint on a shared machine."""
    print(f"load average before: {_load()} on {os.cpu_count()} cores")
    trees: list[tuple[str, Path | None]] = [("this", ROOT)]
    if baseline is not None:
        trees.append(("baseline", baseline.resolve()))
    for k, n in enumerate(sizes):
        res: dict[str, dict[str, object]] = {}
        for name, tree in trees if k % 2 == 0 else trees[::-1]:
            res[name] = run_child(n, tree, budget_gib)
            r = res[name]
            if "refused" in r:
                print(f"{n:>8} points  {name:8s}  refused after {r['seconds']:.1f} s, peak RSS "
                      f"{r['peak_rss_mib']:.0f} MiB: {r['refused']}")
            else:
                print(f"{n:>8} points  {name:8s}  {r['seconds']:7.1f} s  "
                      f"peak RSS {r['peak_rss_mib']:6.0f} MiB  ({r['seconds'] / n * 1e6:.0f} µs per point)"
                      f"  κ min {r['kappa_min']:.4f}"
                      f"  γ {r.get('gamma_sha', '')}")
                print(f"{'':16s}stage seconds: {r.get('stages')}")
        a, b = res["this"], res.get("baseline")
        if b is not None and "refused" not in a and "refused" not in b:
            print(f"{n:>8} points  this / baseline: time {float(a['seconds']) / float(b['seconds']):.3f}, "
                  f"peak RSS {float(a['peak_rss_mib']) / float(b['peak_rss_mib']):.3f}")
    print(f"load average after: {_load()}")


def modes(n: int, pairs: int) -> None:
    """This tree's ``optimise`` of ``n`` points with its candidates kept whole and forced into
    windows (``evaluate.WindowedStore``), alternating, ``pairs`` times: the windowed mode's cost."""
    print(f"load average before: {_load()} on {os.cpu_count()} cores")
    ratios = []
    for k in range(pairs):
        res: dict[str, dict[str, object]] = {}
        for name in ("whole", "windowed") if k % 2 == 0 else ("windowed", "whole"):
            res[name] = r = run_child(n, ROOT, 0.0, force_windowed=name == "windowed")
            print(f"{n:>8} points  {name:8s}  {r['seconds']:7.1f} s  peak RSS {r['peak_rss_mib']:6.0f} MiB"
                  f"  γ {r.get('gamma_sha', '')}  stage seconds: {r.get('stages')}")
        ratios.append(float(res["windowed"]["seconds"]) / float(res["whole"]["seconds"]))
        print(f"{n:>8} points  windowed / whole: time {ratios[-1]:.3f}, peak RSS "
              f"{float(res['windowed']['peak_rss_mib']) / float(res['whole']['peak_rss_mib']):.3f}")
    print(f"load average after: {_load()}")


def headline(cls: Path, cell_path: Path) -> None:
    """min / mean κ of the plan (both objectives) and of every baseline, and the worst tool-tip
    deflection under the cell's nominal force, for a CL file and a cell."""
    from postproc.cl.reader import read_toolpath
    from postproc.optimise import stiffness as S
    from postproc.robot import kinematics
    from postproc.robot.cell import load_cell

    cell = load_cell(cell_path)
    tp = read_toolpath(cls)
    F = cell.stiffness_index.nominal_force
    print(f"{cls.name} ({len(tp)} CL points) on {cell_path.name}, index {cell.stiffness_index.index}")
    print(f"{'strategy':24s} {'min κ':>8s} {'mean κ':>8s}   worst deflection at {F:.0f} N   cycle time"
          "   reconfigurations")
    from postproc.report.summary import cutting_mask

    cut = cutting_mask(tp)
    for objective in ("sum", "maxmin"):
        plan = optimise(tp, cell, objective=objective)
        ct = plan.motion["cycle_time_s"]
        rows = [(f"plan ({objective})", plan.kappa[cut], plan.deflection[cut], ct["total"],
                 plan.motion["reconfigurations"])]
        if objective == "sum":
            for name, b in plan.baselines.items():
                ok = b.feasible & cut
                J = kinematics.jacobian(cell.robot, b.q[ok], cell.flange_T_tcp)
                rows.append((f"baseline {name}", b.kappa[ok], S.deflection(J, cell.stiffness, F),
                             ct["baselines"].get(name), None))
        for name, kap, defl, t, rec in rows:
            t_text = "n/a" if t is None else f"{t:7.1f} s"
            print(f"{name:24s} {np.min(kap):8.4f} {np.mean(kap):8.4f}   {np.max(defl) * 1e6:6.0f} µm"
                  f"{'':20s}{t_text}   {'' if rec is None else rec}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--headline", action="store_true")
    ap.add_argument("--check-only", action="store_true", help="the motion checker against optimise only")
    ap.add_argument("--threads", type=int, default=0, help="worker threads (default: the optimiser's)")
    ap.add_argument("--memory-child", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--scale", default="", help="comma-separated path sizes: time and peak RSS of each")
    ap.add_argument("--baseline", type=Path, default=None, help="a source tree to compare with (--scale)")
    ap.add_argument("--budget-gib", type=float, default=0.0, help="the run's memory budget (--scale)")
    ap.add_argument("--modes", type=int, default=0,
                    help="points: this tree with the store whole against forced windows, alternating")
    ap.add_argument("--pairs", type=int, default=2, help="pairs of runs (--modes)")
    ap.add_argument("--force-windowed", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.headline:
        headline(
            ROOT / "samples" / "nx_variable_contour.cls", ROOT / "samples" / "cells" / "kr500_spindle.toml"
        )
        return
    if args.check_only:
        cell = make_cell()
        tp = make_path(2000 if args.quick else 20000)
        plan, dt, _, _ = timed_optimise(tp, cell)
        from postproc.motion.check import check

        t0 = time.perf_counter()
        result = check(plan)
        t_check = time.perf_counter() - t0
        in_opt = plan.stage_seconds.get("check", 0.0)
        print(f"optimise {dt:.2f} s (check rounds inside {in_opt:.2f} s); one check {t_check:.2f} s = "
              f"{t_check / (dt - in_opt):.1%} of the rest; {result.samples} samples, ok {result.ok}")
        return
    if args.threads:
        from postproc.optimise import search

        search.THREADS = args.threads
        os.environ["POSTPROC_THREADS"] = str(args.threads)  # for the memory subprocess
    if args.memory_child:
        memory_child(args.memory_child, args.budget_gib, args.force_windowed)
        return
    if args.modes:
        modes(args.modes, args.pairs)
        return
    if args.scale:
        scale([int(x) for x in args.scale.split(",")], args.baseline, args.budget_gib)
        return
    n_e2e = 2000 if args.quick else 20000
    print(f"load average before: {_load()} on {os.cpu_count()} cores")
    n_mem = 5000 if args.quick else 100000
    cell = make_cell()
    tp = make_path(n_e2e)
    print(f"cell: {cell.robot.name}, {cell.source or 'built in code'}; kernel threads: {kernel_threads()}")

    rate_naive, n_naive = naive_rate(cell, tp, 200 if args.quick else 500)
    print(f"naive per-pose loop: {rate_naive / 1e3:.1f} k candidates/s ({n_naive} candidates)")
    kr = kernel_rate(cell, tp, 300 if args.quick else 2000)
    print(
        f"fused kernel: {kr['rate'] / 1e6:.2f} M candidates/s "
        f"({kr['candidates'] / 1e6:.1f} M candidates, "
        f"{kr['feasible_fraction']:.0%} feasible) = {kr['rate'] / rate_naive:.0f}x the naive loop; "
        f"{kr['candidates'] / kr['cpu'] / 1e6:.2f} M candidates per CPU second"
    )

    plan, dt, cpu, t_eval = timed_optimise(tp, cell)
    cands = 8 * len(tp) * plan.gamma_grid.size
    M = plan.gamma_grid.size
    print(f"optimise: {len(tp)} points x {M} γ x 8 branches = {cands / 1e6:.1f} M candidates")
    print(
        f"  wall {dt:.2f} s (evaluation {t_eval:.2f} s), CPU {cpu:.2f} s "
        f"({cands / dt / 1e6:.2f} M candidates/s end to end), {kernel_threads()} threads"
    )
    stages = ", ".join(f"{k} {v:.2f}" for k, v in plan.stage_seconds.items())
    print(f"  stage seconds (evaluation stages summed over worker threads): {stages}")
    print(f"  κ min {plan.kappa.min():.4f} mean {plan.kappa.mean():.4f} N/µm")
    # the motion checker (issue 11): inside optimise (every round of the safe-motion planning),
    # and once more on the final plan, each against the rest of the optimiser in the same run
    from postproc.motion.check import check

    in_opt = plan.stage_seconds.get("check", 0.0)
    t0 = time.perf_counter()
    result = check(plan)
    t_check = time.perf_counter() - t0
    rest = dt - in_opt
    mo = plan.motion
    print(
        f"  motion check: {t_check:.2f} s for one simulation of the plan ({result.samples} samples, "
        f"{len(result.moves)} moves) = {t_check / rest:.1%} of the optimiser's other {rest:.2f} s "
        f"(goal <= 10 %); inside optimise {in_opt:.2f} s over its rounds = {in_opt / rest:.1%}; "
        f"{mo.get('reconfigurations')} reconfigurations, largest deviation {mo.get('max_deviation_mm')} mm, "
        f"smallest clearance {mo.get('min_clearance_mm')} mm"
    )
    if kernel_threads() > 1 and not args.quick:
        from postproc.optimise import search

        threads = search.THREADS
        search.THREADS = 1
        try:
            one, dt1, cpu1, t_eval1 = timed_optimise(tp, cell)
        finally:
            search.THREADS = threads
        same = np.array_equal(one.gamma, plan.gamma) and np.array_equal(one.q, plan.q)
        print(
            f"  with 1 thread: wall {dt1:.2f} s (evaluation {t_eval1:.2f} s), CPU {cpu1:.2f} s; "
            f"plan {'identical' if same else 'DIFFERENT'}"
        )

    out = subprocess.run(
        [sys.executable, __file__, "--memory-child", str(n_mem)], capture_output=True, text=True, check=True
    )
    mem = json.loads(out.stdout.strip().splitlines()[-1])
    print(f"memory: {mem['points']} points: peak RSS {mem['peak_rss_mib']:.0f} MiB, {mem['seconds']:.1f} s")
    print(f"load average after: {_load()}")


def kernel_threads() -> int:
    from postproc.optimise import search

    return search.THREADS


if __name__ == "__main__":
    del kernel
    main()
