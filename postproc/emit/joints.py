"""The ``joints`` target: one CSV row per CL motion with the planned axis values, for any robot.

Header (exactly): ``n,line,op,kind,x_mm,y_mm,z_mm,i,j,k,gamma_deg,a1,a2,a3,a4,a5,a6,kappa_n_per_um``.
``n`` and ``op`` are 1-based, positions in mm (3 decimals) in the operation's MCS, the tool axis
(6 decimals), γ in degrees (4), axis values in the controller's degrees (6), κ in N/µm (4; empty
when the plan has none). Not split (``max_lines`` is ignored).

The moves the plan adds between the CL motions (``Plan.transitions``: start, retract, reorient,
approach, tool change, travel, home) are rows of their own in program order, ``kind`` naming
them, ``n`` and ``line`` those of the CL motion they precede (``n`` = motions + 1 after the last),
the tool axis of their target, ``gamma_deg`` and ``kappa_n_per_um`` empty.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from postproc.emit.numbers import fixed
from postproc.emit.records import AddedMove, AddedStep, Motion, MoveStep, Unit, extend
from postproc.emit.skeleton import ProgramTarget
from postproc.emit.targets import RenderContext
from postproc.optimise.plan import Plan


@dataclass(frozen=True)
class JointsMotion(Motion):
    """A row of a CL motion: the tool axis ``i, j, k``, γ in degrees and κ as text (4 decimals;
    empty where the plan has none)."""

    i: float
    j: float
    k: float
    gamma_text: str
    kappa: str


@dataclass(frozen=True, eq=False)
class JointsAddedMove(AddedMove):
    """A row of an added move: the tool axis of its target; ``gamma_text`` and ``kappa`` empty."""

    i: float
    j: float
    k: float
    gamma_text: str
    kappa: str


class JointsTarget(ProgramTarget):
    name = "joints"
    vendor = None
    description = "joint values per CL motion (CSV, any robot)"
    suffixes = (".csv",)
    newline = "\n"
    encoding = "ascii"
    max_lines = None
    feeds = False  # no feeds in the table: a cutting motion without one is not refused
    splits = False  # one table, whatever --max-lines says

    def setup(self, plan: Plan, ctx: RenderContext, name: str) -> None:
        tp = plan.toolpath
        dwell = np.flatnonzero(tp.dwell > 0.0)
        if dwell.size:
            j = int(dwell[0])
            ctx.warn(f"the joints table has no column for dwells: {dwell.size} dwell"
                     f"{'s are' if dwell.size > 1 else ' is'} not written (first: motion {j + 1}, "
                     f"CL line {int(tp.line[j])}, {tp.dwell[j]:.3f} s)")

    def motions(self, plan: Plan, base: list[Motion], data: None) -> list[JointsMotion]:
        axis = plan.toolpath.axis.tolist()
        kappa = plan.kappa.tolist()
        return [
            extend(JointsMotion, m, i=axis[j][0], j=axis[j][1], k=axis[j][2],
                   gamma_text=fixed(float(np.degrees(m.gamma)), 4),
                   kappa=fixed(kappa[j], 4) if np.isfinite(kappa[j]) else "")
            for j, m in enumerate(base)
        ]

    def added_moves(self, plan: Plan, base: list[AddedMove], data: None) -> list[JointsAddedMove]:
        out = []
        for mv in base:
            a = -np.asarray(mv.R)[:, 2]  # the tool axis: from the tip up the tool
            out.append(extend(JointsAddedMove, mv, i=float(a[0]), j=float(a[1]), k=float(a[2]),
                              gamma_text="", kappa=""))
        return out

    def files(self, unit: Unit, data: None, ctx: RenderContext) -> dict[str, str]:
        rows = [s.m if isinstance(s, MoveStep) else s.mv for s in unit.steps
                if isinstance(s, MoveStep | AddedStep)]
        return {f"{unit.name}.csv": ctx.render("joints.csv.j2", {"motions": rows})}
