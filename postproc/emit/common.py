"""Pieces shared by the targets: the header lines, a frame's position, the renamed-program warning."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

import postproc
from postproc.emit import program
from postproc.emit.numbers import fixed
from postproc.emit.rotations import kuka_abc
from postproc.emit.text import comment_text, windows_reserved
from postproc.optimise.plan import Plan


def header_lines(plan: Plan, target_title: str, forbidden: str) -> list[str]:
    """Sanitised header comment lines (no time stamp: that is the ``stamp`` variable)."""
    tp = plan.toolpath
    cell = plan.cell
    k = plan.kappa[np.isfinite(plan.kappa)]
    kappa = (
        f"kappa min {fixed(k.min(), 3)} mean {fixed(k.mean(), 3)} N/um" if k.size else "kappa n/a"
    )
    cell_name = Path(cell.source).name if cell.source else "(built in code)"
    source = Path(tp.source).name if tp.source else "<string>"
    lines = [
        f"postproc {postproc.__version__} - {target_title}",
        f"source: {source}" + (f" (part {tp.part_name})" if tp.part_name else ""),
        f"robot: {cell.robot.name}, cell: {cell_name}, tool: {cell.tool_name}",
        f"stiffness index: {plan.index}, objective: {plan.objective}, {kappa}",
        f"motions: {len(tp)} in {len(plan.segment_starts())} segments, "
        f"{len(tp.operations)} operation(s), {sum(len(t.moves) for t in plan.transitions)} added moves",
        "each motion: n=CL index line=CL source line g=gamma deg k=stiffness N/um",
    ]
    if not np.allclose(cell.world_T_base, np.eye(4), rtol=0.0, atol=1e-12):
        T = cell.world_T_base
        a, b, c = (float(v) for v in np.rad2deg(kuka_abc(T[:3, :3])))
        x, y, z = (fixed(float(v) * 1000.0, 3) for v in T[:3, 3])
        lines.append(
            f"robot base in world (ROBROOT / base frame, must match): "
            f"X {x} Y {y} Z {z} A {fixed(a, 4)} B {fixed(b, 4)} C {fixed(c, 4)}"
        )
    mo = plan.motion
    if mo:
        dev = mo.get("max_deviation_mm")
        clr = mo.get("min_clearance_mm")
        ct = mo.get("cycle_time_s", {})
        lines.append(
            "motion check: path deviation max "
            + ("n/a" if dev is None else f"{fixed(dev, 3)} mm")
            + ", joint-move clearance min "
            + ("n/a" if clr is None else f"{fixed(clr, 1)} mm")
            + f", {mo.get('reconfigurations', 0)} reconfigurations"
            + (f", cycle ~{fixed(ct['total'], 0)} s" if isinstance(ct, dict) and "total" in ct else "")
        )
    hidden = program.display_only(plan)
    if hidden:
        lines.append(f"display-only CL records (PAINT) not written: {hidden}")
    return [comment_text(s, forbidden=forbidden, max_len=120) for s in lines]


def frame_xyz(T: NDArray[np.float64]) -> dict[str, float]:
    return {"x": float(T[0, 3]), "y": float(T[1, 3]), "z": float(T[2, 3])}


def warn_if_renamed(requested: str, used: str, warn: Callable[[str], None]) -> None:
    """Say so when a program name Windows reserves for devices (``CON``, ``NUL``...) was renamed."""
    if windows_reserved(comment_text(requested, max_len=64)) and used != requested:
        warn(f"program name {comment_text(requested, max_len=64)!r} is a device name Windows reserves "
             f"(no file can have it on a controller or PC): written as {used}")
