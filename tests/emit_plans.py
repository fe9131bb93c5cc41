"""Synthetic plans for the emitter and CLI tests (a helper module: no tests here).

``make_plan`` builds a consistent Plan from the committed dataclasses alone: a tool path with two
operations (the second with a rotated, tilted MCS), rapids, feed changes, events (tool change,
spindle, comments with hostile text), tool frames built as docs/method.md §2 prescribes (parallel
transported x_ref, ``mcs_R_tcp = [x_ref, z × x_ref, z] · Rz(γ)``), segments by the optimiser's
rules, and axis values drawn inside the joint limits.
"""

from __future__ import annotations

import numpy as np
from conftest import make_cell, make_robot, rot

from postproc.cl.toolpath import FEED, RAPID, RAPID_KINDS, Event, Operation, ToolPath
from postproc.optimise.maps import full_map
from postproc.optimise.plan import Plan
from postproc.robot.model import Cell

HOSTILE = 'OP\r\nLIN {X 0,Y 0,Z 0,A 0,B 0,C 0}\nENDPROC; "x" ! \\ ;ENDFOLD é\x00'


def emit_cell(vendor: str = "kuka") -> Cell:
    """The cell of these plans: ``make_robot(vendor)`` with the bracket spindle, the part at
    (1.8, −0.3, 0.2) m, a named tool with a load, as a cell file would give it."""
    robot = make_robot(vendor)
    return make_cell(
        robot, base_xyz=(1.8, -0.3, 0.2), stiffness_source=robot.stiffness_source,
        source="/some/where/test_cell.toml", tool_name="HSK63 spindle", tool_mass_kg=45.0,
        tool_cog=(0.1, 0.0, 0.15),
    )


def transport_x_ref(z: np.ndarray) -> np.ndarray:
    """Parallel-transported reference x axes (docs/method.md §2) for tool z axes ``(N, 3)``."""
    n = len(z)
    x = np.empty((n, 3))
    beta = np.arccos(np.clip(z[0, 2], -1, 1))
    alpha = 0.0 if abs(np.sin(beta)) < 1e-9 else np.arctan2(z[0, 1], z[0, 0])
    x0 = rot("z", alpha) @ rot("y", beta) @ np.array([1.0, 0.0, 0.0])
    for j in range(n):
        v = x0 - (x0 @ z[j]) * z[j]
        x0 = v / np.linalg.norm(v)
        x[j] = x0
    return x


def frames(axis: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``mcs_R_tcp (N, 3, 3)`` and ``x_ref (N, 3)`` for tool axes and γ."""
    z = -axis
    x_ref = transport_x_ref(z)
    y_ref = np.cross(z, x_ref)
    base = np.stack([x_ref, y_ref, z], axis=2)  # columns
    rz = np.stack([rot("z", g) for g in gamma])
    return np.einsum("nij,njk->nik", base, rz), x_ref


def make_plan(
    n: int = 60, seed: int = 0, vendor: str = "kuka", *, hostile: bool = False,
    vertical: bool = False, cell: Cell | None = None,
) -> Plan:
    """A consistent synthetic plan of ``n`` motions (``n >= 20``)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n)
    xyz = np.c_[0.3 * t, 0.1 * np.sin(6 * t), 0.02 + 0.001 * rng.standard_normal(n)]
    if vertical:
        axis = np.tile([0.0, 0.0, 1.0], (n, 1))
    else:
        axis = np.c_[0.3 * np.sin(3 * t), 0.3 * np.cos(3 * t), np.ones(n)]
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    kind = np.full(n, FEED, dtype=np.int8)
    second = n // 2
    kind[[0, n // 4, second]] = RAPID
    op = np.zeros(n, dtype=np.int32)
    op[second:] = 1
    feed = np.where(kind == RAPID, np.nan, 0.02)
    feed[n // 8: n // 4] = 0.035  # a feed change inside a segment
    feed[second:] = 0.05
    name0 = HOSTILE if hostile else "ROUGH_5AX"
    mcs1 = np.eye(4)
    mcs1[:3, :3] = rot("z", np.deg2rad(30)) @ rot("x", np.deg2rad(10))
    mcs1[:3, 3] = [0.02, -0.01, 0.005]
    ops = (
        Operation(name=name0, tool="EM12" if not hostile else HOSTILE, wobj_T_mcs=np.eye(4),
                  line=3, tool_number=1),
        Operation(name="FINISH", tool="BALL8", wobj_T_mcs=mcs1, line=10 + 2 * second, tool_number=2),
    )
    line = 10 + 2 * np.arange(n, dtype=np.int64)
    events = [
        Event("tool_change", "LOAD/TOOL,1", 4, 0, {"tool": 1, "adjust": None}),
        Event("spindle", "SPINDL/RPM,12000,CLW", 5, 0, {"rpm": 12000.0, "direction": "CLW", "on": True}),
        Event("comment", HOSTILE if hostile else "rough the pocket", 6, 1, {}),
        Event("coolant", "COOLNT/ON", 7, n // 4, {"mode": "ON"}),
        Event("tool_change", "LOAD/TOOL,2", 9 + 2 * second, second, {"tool": 2, "adjust": 2}),
        Event("spindle", "SPINDL/OFF", 12 + 2 * n, n, {"rpm": None, "direction": None, "on": False}),
    ]
    tp = ToolPath(source="/tmp/x/synthetic.cls", xyz=xyz, axis=axis, line=line, kind=kind, feed=feed,
                  op=op, operations=ops, events=tuple(events), part_name="SYNTH-PART 1")
    # Segments by the optimiser's rules: rapid kinds, operation starts, after a tool change.
    start = np.isin(kind, sorted(RAPID_KINDS))
    start |= np.r_[True, np.diff(op) != 0]
    for ev in events:
        if ev.kind == "tool_change" and ev.before < n:
            start[ev.before] = True
    segment = (np.cumsum(start) - 1).astype(np.int32)
    gamma = np.deg2rad(40.0 * np.sin(5 * t) + rng.uniform(-1, 1, n))
    gamma[second:] += np.deg2rad(-150.0)  # crosses ±180 after wrapping
    gamma = (gamma + np.pi) % (2 * np.pi) - np.pi
    mcs_R_tcp, x_ref = frames(axis, gamma)
    cell = cell or emit_cell(vendor)
    lo, hi = cell.robot.q_min, cell.robot.q_max
    q = lo + (hi - lo) * (0.1 + 0.8 * rng.random((n, 6)))
    q[3, :] = [0.0, -0.5 * np.pi / 180, 0.0, -1e-9, -0.3, np.pi / 2]  # quadrant and sign edges
    base_T_mcs = np.stack([cell.base_T_wobj @ o.wobj_T_mcs for o in ops])
    grid = np.deg2rad(np.arange(-180.0, 180.0, 5.0))
    kappa = 0.3 + 0.2 * rng.random(n)
    return Plan(
        toolpath=tp, cell=cell, gamma=gamma, q=q, kappa=kappa, deflection=500.0 / (kappa * 1e6),
        branch=np.zeros(n, dtype=np.int8), segment=segment, mcs_R_tcp=mcs_R_tcp, x_ref=x_ref,
        base_T_mcs=base_T_mcs, gamma_grid=grid,
        gamma_map=full_map(np.full((n, len(grid)), 0.4, dtype=np.float32),
                           np.zeros((n, len(grid)), dtype=np.uint8)), index="xiong", objective="sum",
    )
