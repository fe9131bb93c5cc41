"""The refusal when no placement works: how close the best came, and which bound binds.

A bound binds when the best placement found, moved beyond it, gets closer to feasible (a lower
``loss``): each end of each variable's range (both sides of a fixed one) is tried ``PROBE`` beyond
it. Without any binding bound the path itself is the problem: larger than the arm can span, or
out of its reach for a reason the placement cannot change (the joint that binds is named).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NoReturn

import numpy as np

from postproc.errors import PlacementError
from postproc.place import evaluate, space
from postproc.place.evaluate import Evaluation, Setup
from postproc.robot import reach

PROBE_POSITION = 0.3  # m beyond a bound (or a quarter of its range, if larger)
PROBE_ANGLE = np.deg2rad(30.0)


def _value(i: int, x: float) -> str:
    return f"{x * 1000:.0f} mm" if i < 3 else f"{np.rad2deg(x):.0f}°"


def describe(e: Evaluation) -> str:
    """``x 1712 y -88 z 300 mm, turn 90°`` of an evaluation's placement."""
    v = e.v
    text = (
        f"x {v[0] * 1000:.0f} y {v[1] * 1000:.0f} z {e.T[2, 3] * 1000:.0f} mm, turn {np.rad2deg(v[3]):.0f}°"
    )
    if abs(v[4]) > 1e-9 or abs(v[5]) > 1e-9:
        text += f", tilt x {np.rad2deg(v[4]):.0f}° y {np.rad2deg(v[5]):.0f}°"
    return text


def _binding(setup: Setup, best: Evaluation) -> list[str]:
    """The bounds whose relaxation helps, most first (at most two), as text."""
    b = setup.bounds
    probes: list[tuple[int, str, np.ndarray]] = []
    for i in range(6):
        if i == 2 and b.table_height is not None:
            continue
        width = b.hi[i] - b.lo[i]
        step = max(0.25 * width, PROBE_POSITION if i < 3 else PROBE_ANGLE)
        for side, edge, sign in (("lower", b.lo[i], -1.0), ("upper", b.hi[i], 1.0)):
            v = best.v.copy()
            v[i] = edge + sign * step
            probes.append((i, side, v))
    if not probes:
        return []
    found = evaluate.evaluate(setup, [v for _, _, v in probes], "probe")
    out: list[str] = []
    for k in np.argsort([e.loss for e in found], kind="stable")[:2].tolist():
        if not found[k].loss < best.loss - 1e-9:
            break
        i, side, v = probes[k]
        key = space.VARIABLE_KEYS[i]
        edge = b.lo[i] if side == "lower" else b.hi[i]
        what = b.describe(i)
        bound = f"{what}" if b.lo[i] == b.hi[i] else f"the {side} end of {what} ({_value(i, edge)})"
        beyond = f"at {key.rsplit('_', 1)[0]} {_value(i, v[i])}"
        result = "the path is feasible there" if found[k].feasible else f"it gets closer ({found[k].why})"
        out.append(f"{bound} binds: {beyond}, beyond it, {result}")
    return out


def _span(setup: Setup) -> str | None:
    """Text when the path is wider than any placement could reach."""
    p = setup.problem.p
    if p.shape[0] < 2:
        return None
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    span = float(d.max())
    robot = setup.cell.robot
    o = robot.opw
    reach_d = 2.0 * (
        np.hypot(o.a1, o.b) + reach.reach_radius(robot) + reach.wrist_offset(robot, setup.cell.flange_T_tcp)
    )
    if span <= reach_d:
        return None
    return (
        f"the path spans {span * 1000:.0f} mm, more than the {reach_d * 1000:.0f} mm the arm's tool tip "
        "can span: no placement reaches all of it (split the CL file or use a larger robot)"
    )


def refuse(
    setup: Setup,
    evaluations: Sequence[Evaluation],
    input_eval: Evaluation,
    runs: Sequence[tuple[Evaluation, str]] = (),
) -> NoReturn:
    """Raise the ``PlacementError`` that says why no placement was found (module docstring):
    ``evaluations`` every candidate scored, ``runs`` the (candidate, error) of failed full runs."""
    file = setup.toolpath.source or "<path>"
    if runs:
        tried = "; ".join(
            f"{k + 1}. {describe(e)}: {err.split('; first: ')[-1][:300]}" for k, (e, err) in enumerate(runs)
        )
        raise PlacementError(
            f"{file}: {len(runs)} placements pass the coarse search but none is feasible in a full run "
            f"of the optimiser: {tried}"
        )
    evals = [e for e in evaluations if e is not input_eval]
    if setup.input_in_bounds or not evals:
        evals.append(input_eval)
    best = min(evals, key=lambda e: e.loss)
    parts = [f"{file}: no placement within the bounds makes the whole path feasible"]
    parts.append(f"the best found ({describe(best)}) is {best.why}")
    if best.joints:
        j = ", ".join(f"{k} at {v} candidates" for k, v in list(best.joints.items())[:2])
        parts.append(f"joints beyond their limits: {j}")
    span = _span(setup)
    if span:
        parts.append(span)
    else:
        found = _binding(setup, best)
        if found:
            parts.extend(found)
        else:
            given = ", ".join(f"placement.{k}" for k in setup.bounds.given) or "none given: defaults"
            parts.append(
                f"moving beyond no bound helps ([placement]: {given}): the robot, tool or constraints "
                "of the cell cannot take this path"
            )
    raise PlacementError("; ".join(parts))
