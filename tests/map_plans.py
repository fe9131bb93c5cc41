"""A crafted Plan for the report/plot tests, built from the committed dataclasses alone (a helper
module: its consistency is tested in ``test_report_synthetic.py``).

``make_plan`` gives a plan whose γ map has a known layout: κ(j, γ) is a smooth wave, points
``UNREACHABLE_SPAN`` are unreachable for every γ, a band of γ is at a joint limit over
``LIMIT_SPAN`` and a wrist-singularity band over ``WRIST_SPAN``. The chosen γ is each point's best
feasible γ (the plan's κ, q and deflection are consistent with the map).
"""

from __future__ import annotations

import numpy as np
from conftest import make_cell, make_robot

from postproc.cl.toolpath import FEED, RAPID, Operation, ToolPath
from postproc.optimise.maps import full_map
from postproc.optimise.plan import Baseline, Plan, Reason
from postproc.robot.model import Cell

UNREACHABLE_SPAN = (120, 160)  # points [a, b), every γ
LIMIT_SPAN = (40, 90)  # points [a, b), γ in LIMIT_GAMMA_DEG
LIMIT_GAMMA_DEG = (60.0, 120.0)
WRIST_SPAN = (250, 300)
WRIST_GAMMA_DEG = (-150.0, -100.0)
NOMINAL_FORCE = 500.0


def map_cell() -> Cell:
    """The plans' cell: the test arm ``make_robot`` (named ``test_kr500``) with the bracket spindle,
    the part at (1.8, −0.3, 0.2) m."""
    robot = make_robot(name="test_kr500")
    return make_cell(robot, base_xyz=(1.8, -0.3, 0.2), stiffness_source=robot.stiffness_source)


def make_toolpath(n: int, seed: int = 0) -> ToolPath:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n)
    xyz = np.c_[0.3 * t, 0.1 * np.sin(6 * t), 0.02 + 0.001 * rng.standard_normal(n)]
    axis = np.c_[0.2 * np.sin(3 * t), 0.2 * np.cos(3 * t), np.ones(n)]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    kind = np.full(n, FEED, dtype=np.int8)
    kind[[0, n // 3, 2 * n // 3]] = RAPID
    op = np.zeros(n, dtype=np.int32)
    op[2 * n // 3:] = 1
    feed = np.where(kind == RAPID, np.nan, 0.05)
    ops = (
        Operation(name="ROUGH", tool="EM12", wobj_T_mcs=np.eye(4), line=3, tool_number=1),
        Operation(name="FINISH", tool="BALL8", wobj_T_mcs=np.eye(4), line=10 + 2 * (2 * n // 3),
                  tool_number=2),
    )
    return ToolPath(source="crafted.cls", xyz=xyz, axis=axis, line=10 + 2 * np.arange(n, dtype=np.int64),
                    kind=kind, feed=feed, op=op, operations=ops, warnings=("crafted warning",),
                    part_name="CRAFTED")


def _kappa_map(n: int, grid: np.ndarray) -> np.ndarray:
    j = np.arange(n)[:, None]
    phase = 2.0 * np.pi * j / 400.0
    return (0.45 + 0.15 * np.cos(grid[None, :] - phase) + 0.05 * np.sin(3 * grid[None, :])).astype(np.float32)


def _band(grid: np.ndarray, lo_deg: float, hi_deg: float) -> np.ndarray:
    g = np.rad2deg(grid)
    return (g >= lo_deg) & (g < hi_deg)


def make_plan(n: int = 400, step_deg: float = 1.0, seed: int = 0, unreachable: bool = True) -> Plan:
    rng = np.random.default_rng(seed)
    grid = np.deg2rad(np.arange(-180.0, 180.0, step_deg))
    m = grid.shape[0]
    kmap = _kappa_map(n, grid)
    reason = np.zeros((n, m), dtype=np.uint8)
    a, b = LIMIT_SPAN
    reason[a:b, _band(grid, *LIMIT_GAMMA_DEG)] = Reason.JOINT_LIMIT
    a, b = WRIST_SPAN
    reason[a:b, _band(grid, *WRIST_GAMMA_DEG)] = Reason.WRIST
    if unreachable:
        a, b = UNREACHABLE_SPAN
        reason[a:b, :] = Reason.UNREACHABLE
    kmap[reason != 0] = np.nan
    tp = make_toolpath(n, seed)
    masked = np.where(np.isfinite(kmap), kmap, -np.inf)
    best = np.argmax(masked, axis=1)
    ok = np.isfinite(kmap).any(axis=1)
    gamma = np.where(ok, grid[best], np.nan)
    kappa = np.where(ok, kmap[np.arange(n), best].astype(np.float64), np.nan)
    q = np.deg2rad([10.0, -60.0, 80.0, 5.0, 45.0, 20.0]) + 0.02 * np.cumsum(
        rng.standard_normal((n, 6)), axis=0) / np.sqrt(n)
    q[~ok] = np.nan
    deflection = NOMINAL_FORCE / (kappa * 1e6)
    starts = np.zeros(n, dtype=bool)
    starts[[0, n // 3, 2 * n // 3]] = True
    segment = (np.cumsum(starts) - 1).astype(np.int32)
    branch = np.zeros(n, dtype=np.int8)
    branch[segment == 2] = 3
    # Baselines: a constant γ (the best one) and minimum motion (γ = 0), kappa read off the map.
    col_score = np.where(np.isfinite(kmap), kmap, 0.0).sum(axis=0)
    g_const = int(np.argmax(col_score))
    k_const = kmap[:, g_const].astype(np.float64)
    k_zero = kmap[:, m // 2].astype(np.float64)
    baselines = {
        "constant": Baseline(name="constant", gamma=np.full(n, grid[g_const]), q=q + 0.01, kappa=k_const,
                             feasible=np.isfinite(k_const)),
        "min_motion": Baseline(name="min_motion", gamma=np.full(n, grid[m // 2]), q=q - 0.01, kappa=k_zero,
                               feasible=np.isfinite(k_zero)),
    }
    cell = map_cell()
    base_T_mcs = np.stack([cell.base_T_wobj] * 2)
    return Plan(
        toolpath=tp, cell=cell, gamma=gamma, q=q, kappa=kappa, deflection=deflection, branch=branch,
        segment=segment, mcs_R_tcp=np.tile(np.eye(3), (n, 1, 1)), x_ref=np.tile([1.0, 0.0, 0.0], (n, 1)),
        base_T_mcs=base_T_mcs, gamma_grid=grid, gamma_map=full_map(kmap, reason), index="xiong",
        objective="sum", baselines=baselines, warnings=("crafted optimiser warning",),
        stage_seconds={"evaluate": 0.5, "dp": 0.1},
    )
