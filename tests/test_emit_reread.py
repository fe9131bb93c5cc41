"""An independent re-read of emitted KRL and RAPID, checked against the plan and the tool path.

The programs are parsed back with regular expressions written here (not with the emitter's code),
and the poses are rebuilt with rotation formulas written here. For every CL motion, in order and
exactly once: the position within 0.001 mm, the tool z axis equal to −(i, j, k) within 0.001°, the
rotation about it equal to the planned γ (measured from the plan's x_ref), PTP/MoveAbsJ axis values
equal to the plan, S/T and confdata equal to the labels of the planned axis values, the frames
($TOOL/$BASE, tooldata/wobjdata) equal to the cell's and the plan's (base frames and work objects
relative to the world: the cell's robot base placement times the plan's base_T_mcs), and the
programmed speeds. The moves the plan adds between the CL motions (its transitions: start,
retract, reorient, approach, tool change, travel, home) are read back too, in order, and compared
with ``Plan.transitions`` (axis values of the joint moves, poses and configuration data of the
linear ones, and that a CL motion before a transition is an exact stop).
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from emit_plans import frames, make_plan
from program_readers import (
    NUM,
    Motion,
    parse_frame,
    parse_pose,
    parse_rapid_module,
    read_krl,
    read_rapid,
    run_rapid,
)

from postproc.cl.toolpath import RAPID_KINDS
from postproc.emit.targets import emit
from postproc.optimise.plan import Plan
from postproc.robot.model import Robot

POS_TOL_MM = 0.001
ANG_TOL_DEG = 0.001


def rz(a: float) -> np.ndarray:
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def ry(a: float) -> np.ndarray:
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def rx(a: float) -> np.ndarray:
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def from_abc(a: float, b: float, c: float) -> np.ndarray:
    """KUKA: intrinsic Z-Y'-X'' in degrees."""
    return rz(np.radians(a)) @ ry(np.radians(b)) @ rx(np.radians(c))


def from_quat(q: list[float]) -> np.ndarray:
    w, x, y, z = q
    return np.array([
        [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
    ])


def arm_geometry(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per pose ``(wrist centre x in the A1 frame, lower-arm vector, upper-arm vector)`` in the arm
    plane (x forward, z up), from the robot's ortho-parallel lengths with arithmetic of its own:
    A2 sits at (a1, c1); the lower arm (length c2) leans q2 from vertical; from A3 the wrist centre
    is c3 along the upper arm plus the A3-A4 offset a2 across it."""
    p = robot.opw
    qo = q * p.sign_corrections + p.offsets  # (N, 6) ortho-parallel joint angles
    q2, q23 = qo[:, 1], qo[:, 1] + qo[:, 2]
    lower = np.stack([p.c2 * np.sin(q2), p.c2 * np.cos(q2)], axis=1)  # (N, 2) A2 -> A3
    upper = np.stack([p.c3 * np.sin(q23) + p.a2 * np.cos(q23),
                      p.c3 * np.cos(q23) - p.a2 * np.sin(q23)], axis=1)  # (N, 2) A3 -> wrist
    wrist_x = p.a1 + lower[:, 0] + upper[:, 0]
    return wrist_x, lower, upper


def expected_status_turn(robot: Robot, q: np.ndarray) -> tuple[list[int], list[int]]:
    """KUKA S and T from the axis values (docs/method.md §7): S bit 0 wrist centre behind A1, bit 1
    elbow up (the upper arm turned forward of the lower-arm line: A3 >= phi), bit 2 A5 in
    [-180°, 0°) or >= 180°; T bit i axis i+1 negative."""
    wrist_x, lower, upper = arm_geometry(robot, q)
    up = lower[:, 0] * upper[:, 1] - lower[:, 1] * upper[:, 0] < 0  # turning from lower to upper arm
    a5 = np.degrees(q[:, 4])
    flip = ((a5 >= -180.0) & (a5 < 0.0)) | (a5 >= 180.0)
    status = (wrist_x < 0).astype(int) + 2 * up.astype(int) + 4 * flip.astype(int)
    turn = [sum(1 << i for i in range(6) if row[i] < 0) for row in q]
    return status.tolist(), turn


def expected_confdata(robot: Robot, q: np.ndarray) -> list[list[int]]:
    """ABB [cf1, cf4, cf6, cfx]: quadrants floor(deg / 90); cfx 4 wrist centre behind axis 1,
    2 wrist centre behind the lower arm (the upper arm turned back of the lower-arm line), 1 axis 5
    negative."""
    wrist_x, lower, upper = arm_geometry(robot, q)
    behind_arm = lower[:, 0] * upper[:, 1] - lower[:, 1] * upper[:, 0] > 0
    deg = np.degrees(q)
    out = []
    for j in range(len(q)):
        cfx = 4 * int(wrist_x[j] < 0) + 2 * int(behind_arm[j]) + int(deg[j, 4] < 0)
        out.append([int(np.floor(deg[j, i] / 90.0)) for i in (0, 3, 5)] + [cfx])
    return out


def expected_exact(plan: Plan) -> list[bool]:
    """Which path moves must stop exactly: the last one, and the drilling moves (kind ``cycle``)
    that end where the tool's travel along its axis turns round (a hole bottom, the top of a peck)
    or where the drilling ends. Travel along the axis: the change of ``xyz · axis``."""
    tp = plan.toolpath
    n = len(tp)
    cycle = [k == "cycle" for k in tp.kind_names()]
    along = np.einsum("ni,ni->n", tp.xyz, tp.axis)  # (N,) m, position along the tool axis
    out = []
    for j in range(n):
        if j == n - 1:
            out.append(True)
        elif not cycle[j]:
            out.append(False)
        else:
            here = np.sign(along[j] - along[j - 1]) if j > 0 else 0.0
            after = np.sign(along[j + 1] - along[j])
            out.append(not (cycle[j + 1] and tp.op[j + 1] == tp.op[j] and here != 0 and here == after))
    return out


def angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(u, v)), np.dot(u, v))))


def wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def check_frame(values: list[float], T: np.ndarray) -> None:
    assert np.allclose(values[:3], T[:3, 3] * 1000.0, atol=POS_TOL_MM)
    R = from_abc(*values[3:])
    assert angle_deg(R[:, 0], T[:3, 0]) < ANG_TOL_DEG and angle_deg(R[:, 2], T[:3, 2]) < ANG_TOL_DEG


def check_pose(plan: Plan, j: int, xyz_mm: list[float], R: np.ndarray) -> None:
    tp = plan.toolpath
    assert np.max(np.abs(np.array(xyz_mm) - tp.xyz[j] * 1000.0)) <= POS_TOL_MM
    assert angle_deg(R[:, 2], -tp.axis[j]) <= ANG_TOL_DEG
    z = -tp.axis[j]
    x_ref = plan.x_ref[j]
    gamma = np.degrees(np.arctan2(np.dot(np.cross(x_ref, R[:, 0]), z), np.dot(x_ref, R[:, 0])))
    assert abs(wrap_deg(gamma - np.degrees(plan.gamma[j]))) <= ANG_TOL_DEG


def check_sequence(plan: Plan, motions: list[Motion]) -> tuple[list[Motion], list[Motion]]:
    """The CL motions, every one once and in order, and the added moves in the plan's order:
    ``(cl, added)``; every CL motion followed by added moves is an exact stop."""
    tp = plan.toolpath
    cl = [m for m in motions if not m.kind.startswith("added-")]
    added = [m for m in motions if m.kind.startswith("added-")]
    assert [m.n for m in cl] == list(range(1, len(tp) + 1))
    assert [m.line for m in cl] == tp.line.tolist()
    expected = [mv.kind for t in plan.transitions for mv in t.moves]
    assert [m.kind[len("added-"):] for m in added] == expected
    # position in the program: the moves of the transition before motion j come right before it
    order = [(t.before, i) for t in plan.transitions for i in range(len(t.moves))]
    k = 0
    seen_cl = 0
    for m in motions:
        if m.kind.startswith("added-"):
            assert order[k][0] == seen_cl, f"added move {k} out of place"
            k += 1
        else:
            seen_cl += 1
    return cl, added


def expected_speed(plan: Plan, j: int) -> float:
    tp = plan.toolpath
    return float(plan.cell.rapid_speed if int(tp.kind[j]) in RAPID_KINDS else tp.feed[j])


def before_transition(plan: Plan) -> list[bool]:
    """The CL motions a transition follows (they end in an exact stop: the moves after them start
    from a standstill)."""
    n = len(plan.toolpath)
    stop = [False] * n
    for t in plan.transitions:
        if 0 < t.before <= n and t.moves:
            stop[t.before - 1] = True
    return stop


def check_added(plan: Plan, added: list[Motion], krl: bool) -> None:
    """Axis values of the added joint moves, poses (and confdata) of the added linear moves."""
    moves = [mv for t in plan.transitions for mv in t.moves]
    conf = expected_confdata(plan.cell.robot, np.array([mv.q for mv in moves])) if moves and not krl else None
    for i, (m, mv) in enumerate(zip(added, moves, strict=True)):
        joint = m.point == "PTP" if krl else m.frame.startswith("absj:")
        if mv.joint:
            assert joint, f"added move {i} should be a joint move"
            assert np.allclose(m.values[:6], np.degrees(mv.q), atol=0.5e-4 + 1e-9)
        else:
            assert not joint, f"added move {i} should be a linear move"
            assert np.allclose(m.values[:3], mv.xyz * 1000.0, atol=POS_TOL_MM)
            quat = np.array(m.values[3:7])
            R = from_abc(*m.values[3:]) if krl else from_quat(list(quat / np.linalg.norm(quat)))
            assert angle_deg(R[:, 2], mv.mcs_R_tcp[:, 2]) < ANG_TOL_DEG
            assert angle_deg(R[:, 0], mv.mcs_R_tcp[:, 0]) < ANG_TOL_DEG
            assert m.speed is not None and abs(m.speed - plan.cell.rapid_speed) <= 0.5e-6
            if conf is not None:
                assert m.conf == conf[i]


def check_krl(plan: Plan, files: dict[str, bytes], main: str) -> list[Motion]:
    every, decls = read_krl(files, main)
    motions, added = check_sequence(plan, every)
    check_added(plan, added, krl=True)
    cell = plan.cell
    loads = [v for v in decls["$LOAD"].split(",") if v]
    if cell.tool_mass_kg > 0:
        assert loads, "$LOAD never set"
        for var in loads:
            lm = re.fullmatch(rf"\{{M ({NUM}),CM \{{X ({NUM}),Y ({NUM}),Z ({NUM}),A 0\.0000,B 0\.0000,"
                              r"C 0\.0000\},J \{X 0\.0,Y 0\.0,Z 0\.0\}\}", decls[var])
            assert lm, decls[var]
            assert abs(float(lm.group(1)) - cell.tool_mass_kg) < 5e-4
            assert np.allclose([float(v) for v in lm.groups()[1:]], np.array(cell.tool_cog) * 1000, atol=5e-4)
    else:
        assert not loads
    tp = plan.toolpath
    starts = plan.joint_moves()
    exact = [e or b for e, b in zip(expected_exact(plan), before_transition(plan), strict=True)]
    if any(m.segment for m in motions):
        # Spline blocks (motion planner 2) cannot be blended into a PTP (planner 1): the path
        # stops before every joint move.
        exact = [e or bool(j + 1 < len(tp) and starts[j + 1]) for j, e in enumerate(exact)]
    status, turn = expected_status_turn(plan.cell.robot, plan.q)
    for j, m in enumerate(motions):
        assert m.kind == ("ptp" if starts[j] else "lin"), f"motion {j + 1}"
        module = m.frame.split(".")[0]
        check_frame(parse_frame(decls[m.frame]), plan.cell.world_T_base @ plan.base_T_mcs[int(tp.op[j])])
        assert m.frame == f"{module}.PP_BASE{int(tp.op[j]) + 1}"
        check_frame(parse_frame(decls[m.tool]), plan.cell.flange_T_tcp)
        if m.kind == "ptp":
            axis = decls[m.point]
            got = re.fullmatch(
                r"\{A1 (\S+),A2 (\S+),A3 (\S+),A4 (\S+),A5 (\S+),A6 (\S+),E1 0.0,E2 0.0,E3 0.0,"
                r"E4 0.0,E5 0.0,E6 0.0\}", axis)
            assert got, axis
            assert np.allclose([float(v) for v in got.groups()], np.degrees(plan.q[j]), atol=0.5e-4 + 1e-9)
            pose = decls[m.point.replace(".XS", ".PS")]
            pm = re.fullmatch(rf"\{{X ({NUM}),Y ({NUM}),Z ({NUM}),A ({NUM}),B ({NUM}),C ({NUM}),"
                              r"S 'B([01]{3})',T 'B([01]{6})',E1 0.0,E2 0.0,E3 0.0,E4 0.0,E5 0.0,"
                              r"E6 0.0\}", pose)
            assert pm, pose
            vals = [float(v) for v in pm.groups()[:6]]
            check_pose(plan, j, vals[:3], from_abc(*vals[3:]))
            assert (int(pm.group(7), 2), int(pm.group(8), 2)) == (status[j], turn[j]), f"motion {j + 1}"
        else:
            check_pose(plan, j, m.values[:3], from_abc(*m.values[3:]))
            assert m.speed is not None and abs(m.speed - expected_speed(plan, j)) <= 0.5e-6
            assert m.approx == (not exact[j]), f"motion {j + 1}"
        assert m.dwell == pytest.approx(float(tp.dwell[j]), abs=5e-4), f"motion {j + 1}: its dwell"
    return motions


def check_rapid_frame(text: str, T: np.ndarray) -> None:
    xyz, q = parse_pose(text)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-5
    assert np.allclose(xyz, T[:3, 3] * 1000.0, atol=POS_TOL_MM)
    R = from_quat(q)
    assert angle_deg(R[:, 0], T[:3, 0]) < ANG_TOL_DEG and angle_deg(R[:, 2], T[:3, 2]) < ANG_TOL_DEG


def check_rapid(plan: Plan, files: dict[str, bytes], main: str) -> list[Motion]:
    every, decls = read_rapid(files, main)
    motions, added = check_sequence(plan, every)
    check_added(plan, added, krl=False)
    tp = plan.toolpath
    starts = plan.joint_moves()
    conf = expected_confdata(plan.cell.robot, plan.q)
    exact = [e or b for e, b in zip(expected_exact(plan), before_transition(plan), strict=True)]
    stem = main[:24]
    tool_var = f"{stem}_tool"  # data named after the program
    tool = decls[tool_var]
    assert tool.startswith("[TRUE,")
    check_rapid_frame(tool[len("[TRUE,"):], plan.cell.flange_T_tcp)
    load = re.search(rf"\]\],\[({NUM}),\[({NUM}),({NUM}),({NUM})\],\[1,0,0,0\],0,0,0\]\]$", tool)
    assert load, tool
    mass = plan.cell.tool_mass_kg if plan.cell.tool_mass_kg > 0 else 1.0  # 1 kg: the flagged placeholder
    assert abs(float(load.group(1)) - mass) < 5e-4
    assert np.allclose([float(v) for v in load.groups()[1:]], np.array(plan.cell.tool_cog) * 1000, atol=5e-4)
    for j, m in enumerate(motions):
        assert m.tool == tool_var
        wobj = decls[m.frame]
        assert m.frame == f"{stem}_wobj{plan.cell.base_number + int(tp.op[j])}"
        assert wobj.startswith('[FALSE,TRUE,"",') and wobj.endswith(",[[0,0,0],[1,0,0,0]]]")
        world_T_mcs = plan.cell.world_T_base @ plan.base_T_mcs[int(tp.op[j])]
        check_rapid_frame(wobj[len('[FALSE,TRUE,"",'):], world_T_mcs)
        if starts[j]:
            assert m.kind == "absj"
            assert np.allclose(m.values, np.degrees(plan.q[j]), atol=0.5e-4 + 1e-9)
        else:
            assert m.kind == "movel"
            q = m.values[3:]
            assert abs(np.linalg.norm(q) - 1.0) < 1e-5 and q[0] >= 0
            check_pose(plan, j, m.values[:3], from_quat(list(np.array(q) / np.linalg.norm(q))))
            assert m.conf == conf[j], f"motion {j + 1}"
            assert m.speed is not None and abs(m.speed - expected_speed(plan, j)) <= 0.5e-6
            assert m.approx == (not exact[j]), f"motion {j + 1}"
        assert m.dwell == pytest.approx(float(tp.dwell[j]), abs=5e-4), f"motion {j + 1}: its dwell"
    return motions


@pytest.mark.parametrize("vertical", [False, True])
def test_krl_program_reads_back_as_the_plan(vertical: bool) -> None:
    plan = make_plan(80, seed=4, vertical=vertical)
    files = emit(plan, "krl", program="reread")
    assert list(files) == ["reread.src", "reread.dat"]
    motions = check_krl(plan, files, "reread")
    assert sum(m.kind == "ptp" for m in motions) == int(plan.joint_moves().sum())


@pytest.mark.parametrize("vertical", [False, True])
def test_rapid_program_reads_back_as_the_plan(vertical: bool) -> None:
    plan = make_plan(80, seed=5, vendor="abb", vertical=vertical)
    files = emit(plan, "rapid", program="reread")
    assert list(files) == ["reread.mod"]
    motions = check_rapid(plan, files, "reread")
    assert sum(m.kind == "absj" for m in motions) == int(plan.joint_moves().sum())


@pytest.mark.parametrize("target", ["krl", "rapid"])
def test_a_robot_base_away_from_the_world_origin_moves_the_base_frames_not_the_poses(target: str) -> None:
    plan = make_plan(60, seed=7, vendor="kuka" if target == "krl" else "abb")
    world_T_base = np.eye(4)
    world_T_base[:3, :3] = rz(np.radians(180.0)) @ ry(np.radians(5.0))
    world_T_base[:3, 3] = [1.2, -0.4, 0.75]  # a robot on a riser, turned to face the part
    moved = dataclasses.replace(plan, cell=dataclasses.replace(plan.cell, world_T_base=world_T_base))
    files = emit(moved, target, program="riser")
    check = check_krl if target == "krl" else check_rapid
    motions = check(moved, files, "riser")  # frames = world_T_base · base_T_mcs, poses unchanged
    same = check(plan, emit(plan, target, program="riser"), "riser")
    assert [(m.kind, m.values) for m in motions] == [(m.kind, m.values) for m in same]
    text = b"".join(files.values()).decode()
    head = next(line for line in text.splitlines() if "robot base in world" in line)
    assert head.endswith("(ROBROOT / base frame, must match): X 1200.000 Y -400.000 Z 750.000 "
                         "A 180.0000 B 5.0000 C 0.0000")


def test_split_krl_program_calls_every_part_once_in_order() -> None:
    plan = make_plan(400, seed=6)
    files = emit(plan, "krl", program="big", max_lines=80)
    parts = [n for n in files if n.startswith("big_P") and n.endswith(".src")]
    assert len(parts) >= 5
    main = files["big.src"].decode("cp1252")
    assert re.findall(r"^(big_P\d+)\( \)\r$", main, re.M) == [p[:-4] for p in parts]
    for name, data in files.items():
        assert data.count(b"\r\n") <= 80, name
    check_krl(plan, files, "big")


def test_split_rapid_program_loads_calls_and_unloads_every_part_in_order() -> None:
    """The main module links alone and runs the parts as the controller would: each procedure it
    calls is defined in a module it loaded before the call and unloads after it, parts in order,
    at most two in memory at a time, all unloaded at the end."""
    plan = make_plan(400, seed=7, vendor="abb")
    files = emit(plan, "rapid", program="big", max_lines=60)
    parts = [n for n in files if n != "big.mod"]
    assert len(parts) >= 5 and all(re.fullmatch(r"big/big_M\d\d\.mod", n) for n in parts)
    for name in parts:
        assert files[name].count(b"\r\n") <= 60, name
    run = run_rapid(files, "big")
    calls = [e for e in run.log if e[0] == "call"]
    assert [c[1] for c in calls] == [f"big_P{i:02d}" for i in range(1, len(parts) + 1)]
    for k, (_, proc, module) in enumerate(calls):
        at = run.log.index(("call", proc, module))
        assert module == f"big_M{k + 1:02d}"
        assert ("load", module) in run.log[:at], f"{proc} called before {module} is loaded"
        assert ("unload", module) in run.log[at:], f"{module} never unloaded after {proc}"
    assert [e[1] for e in run.log if e[0] == "load"] == ["big"] + [c[2] for c in calls]
    assert run.most_parts_loaded == 2
    check_rapid(plan, files, "big")
    main = parse_rapid_module(files["big.mod"].decode("latin-1"))
    assert not any(re.fullmatch(r"big_P\d+;", s) for s in main.procs["main"]), "a static call to a part"


def test_rapid_reread_catches_a_part_that_is_never_loaded() -> None:
    plan = make_plan(400, seed=7, vendor="abb")
    files = emit(plan, "rapid", program="big", max_lines=60)
    main = files["big.mod"].decode("latin-1")
    broken = re.sub(r'    Load \\Dynamic, ppPartDir \\File:="big_M01.mod";\r\n', "", main)
    assert broken != main
    with pytest.raises(AssertionError, match="big_P01 is defined in 0 loaded modules"):
        run_rapid({**files, "big.mod": broken.encode("latin-1")}, "big")


def test_reread_catches_a_wrong_pose() -> None:
    """The checker itself can fail: a program with one axis value changed is rejected."""
    plan = make_plan(40, seed=8)
    files = emit(plan, "krl", program="bad")
    dat = files["bad.dat"].decode("cp1252")
    first = re.search(r"A1 (-?\d+\.\d+)", dat)
    assert first
    files["bad.dat"] = dat.replace(first.group(0), f"A1 {float(first.group(1)) + 0.01:.4f}", 1).encode()
    with pytest.raises(AssertionError):
        check_krl(plan, files, "bad")
    src = emit(plan, "krl", program="bad")["bad.src"].decode("cp1252")
    files = emit(plan, "krl", program="bad")
    files["bad.src"] = re.sub(r"B (-?\d+)\.(\d)", lambda m: f"B {m.group(1)}.{(int(m.group(2)) + 1) % 10}",
                              src, count=1).encode("cp1252")
    with pytest.raises(AssertionError):
        check_krl(plan, files, "bad")


@pytest.mark.parametrize("max_lines", [50, 57, 71, 97, 150, 400])
@pytest.mark.parametrize(("target", "vendor"), [("krl", "kuka"), ("rapid", "abb")])
def test_every_file_respects_max_lines_and_the_program_stays_complete(
    max_lines: int, target: str, vendor: str
) -> None:
    plan = make_plan(300, seed=max_lines, vendor=vendor)
    files = emit(plan, target, program="lim", max_lines=max_lines)
    for name, data in files.items():
        if target == "rapid" and name == "lim.mod" and len(files) > 1:
            # A split RAPID main module holds the data and no motion: ConfJ, ConfL, and per part
            # Load or WaitLoad, StartLoad of the next one (not for the last), the call, UnLoad;
            # past --max-lines only for very many parts.
            main = parse_rapid_module(data.decode("latin-1"))
            assert len(main.procs["main"]) == 2 + 4 * (len(files) - 1) - 1
            continue
        if target == "krl" and name == "lim.src" and len(files) > 2:
            # A split KRL main program has no motion and one call line per part.
            text = data.decode("cp1252")
            calls = re.findall(r"^lim_P\d+\( \)\r$", text, re.M)
            assert len(calls) == (len(files) - 2) // 2 and "\nPTP " not in text
            continue
        assert data.count(b"\r\n") <= max_lines, name
    (check_krl if target == "krl" else check_rapid)(plan, files, "lim")
    if max_lines == 400:
        assert len(files) == (2 if target == "krl" else 1)  # fits: no split


def with_frames(plan: Plan, axis: np.ndarray, gamma: np.ndarray) -> Plan:
    """``plan`` with other tool axes and γ (frames rebuilt the way docs/method.md §2 prescribes)."""
    R, x_ref = frames(axis, gamma)
    tp = dataclasses.replace(plan.toolpath, axis=axis)
    return dataclasses.replace(plan, toolpath=tp, gamma=gamma, mcs_R_tcp=R, x_ref=x_ref)


@pytest.mark.parametrize(("target", "vendor"), [("krl", "kuka"), ("rapid", "abb")])
def test_any_tool_orientation_reads_back_including_the_gimbal_lock(target: str, vendor: str) -> None:
    rng = np.random.default_rng(12)
    plan = make_plan(120, seed=12, vendor=vendor)
    axis = rng.standard_normal((120, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    gamma = rng.uniform(-np.pi, np.pi, 120)
    plan = with_frames(plan, axis, gamma)
    # Make the tool x axis exactly vertical at some points: KUKA B = ±90°, the gimbal lock.
    R = plan.mcs_R_tcp.copy()
    g = plan.gamma.copy()
    for j, sign in ((10, 1.0), (11, -1.0), (50, 1.0)):
        z = np.array([np.cos(j), np.sin(j), 0.0])  # a horizontal tool axis
        x = np.array([0.0, 0.0, sign])
        R[j] = np.stack([x, np.cross(z, x), z], axis=1)
        xr = plan.x_ref[j] - np.dot(plan.x_ref[j], z) * z
        xr /= np.linalg.norm(xr)
        g[j] = np.arctan2(np.dot(np.cross(xr, x), z), np.dot(xr, x))
    axis = plan.toolpath.axis.copy()
    axis[[10, 11, 50]] = -R[[10, 11, 50], :, 2]
    x_ref = plan.x_ref.copy()
    for j in (10, 11, 50):
        z = R[j][:, 2]
        v = x_ref[j] - np.dot(x_ref[j], z) * z
        x_ref[j] = v / np.linalg.norm(v)
    plan = dataclasses.replace(plan, toolpath=dataclasses.replace(plan.toolpath, axis=axis),
                               mcs_R_tcp=R, gamma=g, x_ref=x_ref)
    files = emit(plan, target, program="any")
    (check_krl if target == "krl" else check_rapid)(plan, files, "any")
    if target == "krl":
        text = files["any.src"].decode("cp1252")
        locked = [ln for ln in text.split("\r\n") if re.search(r"B -?90\.0000,C 0\.0000\}", ln)]
        assert len(locked) >= 2  # the gimbal points were written with C = 0
