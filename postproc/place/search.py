"""The placement search in stages: a global design over the bounds, a local search from its best
placements, and full optimiser runs on the chosen one (docs/method.md §10).

``place(toolpath, cell) -> PlacementResult`` reads as its stages::

    setup = evaluate.prepare(toolpath, cell, ...)     # subsample, coarse problem, bounds, obstacles
    design = global_stage(setup, settings)            # scrambled Sobol draws, screened, evaluated
    local = local_stage(setup, design, settings)      # compass search from the best few (local.py)
    pool, front = front_stage(setup, stages, n)       # turned to the robot's front where symmetric
    runs = final_stage(setup, pool, ...)              # postproc.optimise on the best, until one is
                                                      # feasible in full (never assumed)

Same input, same settings: same placement (the draws are seeded, every other step deterministic and
independent of the thread count).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from postproc.cl.toolpath import ToolPath
from postproc.errors import UnreachableError, UnsafeMotionError
from postproc.place import collide, evaluate, space
from postproc.place.evaluate import Evaluation, Setup
from postproc.place.figures import PlanFigures, plan_figures
from postproc.place.local import local_stage
from postproc.place.refusal import refuse
from postproc.place.stage import Settings, Stage, distinct, near, same
from postproc.place.written import Written, written
from postproc.robot import reach
from postproc.robot.model import Cell

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class FullRun:
    """A full ``optimise`` run at a placement: the candidate, the numbers written for it, the
    ``plan`` (None if infeasible, then ``error``), its ``figures``, the poses of the plan that
    collide (``hits``: robot or tool part / obstacle -> poses) and its seconds."""

    candidate: Evaluation
    placement: Written
    plan: Any
    error: str
    figures: PlanFigures | None
    hits: dict[str, int]
    seconds: float
    label: str = "candidate"

    @property
    def feasible(self) -> bool:
        return self.plan is not None


@dataclass(frozen=True)
class PlacementResult:
    """What the search found: ``chosen`` the full run of the placement it recommends, ``runs``
    every full run in order (the rejected ones, the cell's own placement when compared),
    ``top`` the best distinct coarse candidates, ``stages`` the global and local stages,
    ``input`` the coarse evaluation of the cell's own placement, ``seconds`` per stage."""

    setup: Setup
    stages: tuple[Stage, ...]
    top: tuple[Evaluation, ...]
    runs: tuple[FullRun, ...]
    chosen: FullRun
    input: Evaluation
    compared: FullRun | None
    seconds: dict[str, float]
    settings: Settings


# ----------------------------------------------------------------------------------------------
# Global: a scrambled Sobol design over the free variables, screened without IK
# ----------------------------------------------------------------------------------------------


def _draws(bounds: space.Bounds, n: int, seed: int) -> F64:
    """``(n, 6)`` placements: a scrambled Sobol sequence over the free variables (fixed ones at
    their value)."""
    from scipy.stats import qmc

    free = bounds.free
    V = np.tile(bounds.lo, (n, 1))
    if bounds.table_height is not None:
        V[:, 2] = bounds.table_height
    d = int(free.sum())
    if d:
        u = qmc.Sobol(d, scramble=True, seed=seed).random(n)
        V[:, free] = bounds.lo[free] + u * (bounds.hi[free] - bounds.lo[free])
    return V


def _screen(setup: Setup, V: F64) -> F64:
    """``(n,)`` m without IK: how far the subsample reaches beyond the arm's reach or into the
    keep-out at each placement of ``V (n, 6)`` (0: passes; the full checks come in ``evaluate``)."""
    P = setup.problem.p  # (S, 3) part frame
    pts = P if setup.corners.shape[0] == 0 else np.vstack([P, setup.corners])
    robot, ft = setup.cell.robot, setup.cell.flange_T_tcp
    out = np.empty(V.shape[0])
    for k in range(0, V.shape[0], 512):
        T = np.stack([evaluate.pose(setup, v) for v in V[k : k + 512]])  # (b, 4, 4)
        p = np.einsum("bij,sj->bsi", T[:, :3, :3], P) + T[:, None, :3, 3]
        beyond = np.max(reach.beyond_reach(robot, ft, p), axis=1)
        q = np.einsum("bij,sj->bsi", T[:, :2, :3], pts) + T[:, None, :2, 3]
        depth = setup.bounds.keepout_radius - np.min(np.hypot(q[..., 0], q[..., 1]), axis=1)
        out[k : k + 512] = np.maximum(beyond, 0.0) + np.maximum(depth, 0.0)
    return out


def global_stage(setup: Setup, settings: Settings) -> Stage:
    """``settings.draws`` Sobol placements, the ``settings.evaluations`` first that pass the screen
    (then the least violating) scored by ``evaluate``."""
    t0 = time.perf_counter()
    V = _draws(setup.bounds, settings.draws, settings.seed)
    viol = _screen(setup, V)
    passing = np.flatnonzero(viol <= 0)
    rest = np.flatnonzero(viol > 0)
    rest = rest[np.argsort(viol[rest], kind="stable")]
    order = np.concatenate([passing, rest])[: settings.evaluations]
    evals = evaluate.evaluate(setup, [V[i] for i in order], "global")
    return Stage(
        "global",
        tuple(evals),
        time.perf_counter() - t0,
        {"draws": int(V.shape[0]), "passed_screen": int(passing.size), "evaluated": len(evals)},
    )


# ----------------------------------------------------------------------------------------------
# Final: full optimiser runs
# ----------------------------------------------------------------------------------------------

Optimise = Callable[..., Any]


def full_run(
    setup: Setup, candidate: Evaluation, optimise: Optimise, use_quaternion: bool, label: str = "candidate"
) -> FullRun:
    """``optimise`` (the optimiser's stage function) on the whole path at ``candidate``'s placement
    as the cell file will say it (``written``), and the collision check of its plan."""
    t0 = time.perf_counter()
    w = written(candidate.T, use_quaternion)
    cell = dataclasses.replace(setup.cell, base_T_wobj=w.pose())
    try:
        plan = optimise(
            setup.toolpath, cell, index=setup.index, objective=setup.objective, gamma_step=setup.gamma_step
        )
    except (UnreachableError, UnsafeMotionError) as err:  # no plan, or an unsafe program
        return FullRun(candidate, w, None, str(err), None, {}, time.perf_counter() - t0, label)
    hits: dict[str, int] = {}
    if setup.collision is not None:
        hits = collide.check(setup.collision, plan.q, cell.base_T_wobj).counts(setup.collision)
    return FullRun(candidate, w, plan, "", plan_figures(plan), hits, time.perf_counter() - t0, label)


def symmetric(setup: Setup) -> bool:
    """Whether turning a placement about the A1 axis changes nothing the search measures: no
    obstacles in the base frame, A1 free to turn a whole turn beyond its margins, the turn bounds a
    whole turn and x, y the default bounds (the keep-out and the table height are symmetric)."""
    b = setup.bounds
    kp = setup.problem.kp
    base_obstacles = setup.collision is not None and setup.collision.base is not None
    return (
        not base_obstacles
        and float(kp.hi[0] - kp.lo[0]) >= 2 * np.pi
        and float(b.hi[3] - b.lo[3]) >= 2 * np.pi - 1e-9
        and bool(b.default[0] and b.default[1])
    )


def in_front(setup: Setup, evals: list[Evaluation]) -> tuple[list[Evaluation], list[Evaluation]]:
    """Where ``symmetric``: each placement turned about the A1 axis so that the path's centre lies
    on the base's +x axis, in front of the robot (the one of all equivalent placements a cell
    integrator looks for first), re-evaluated; kept when it scores the same (else the original).
    Returns (the placements, the turned evaluations made)."""
    if not evals or not symmetric(setup):
        return evals, []
    P = setup.frames.p
    centre = 0.5 * (P.min(axis=0) + P.max(axis=0))  # part frame
    vs = []
    for e in evals:
        c = e.T[:3, :3] @ centre + e.T[:3, 3]
        phi = -float(np.arctan2(c[1], c[0]))
        cp, sp = np.cos(phi), np.sin(phi)
        v = e.v.copy()
        v[0], v[1] = cp * e.v[0] - sp * e.v[1], sp * e.v[0] + cp * e.v[1]
        turn = (e.v[3] + phi - setup.bounds.lo[3]) % (2 * np.pi) + setup.bounds.lo[3]
        v[3] = min(turn, setup.bounds.hi[3])
        vs.append(setup.bounds.clip(v))
    turned = evaluate.evaluate(setup, vs, "front")
    out = []
    for e, t in zip(evals, turned, strict=True):
        same = t.feasible and t.loss <= e.loss + 1e-4 * abs(e.loss)
        out.append(t if same else e)
    return out, turned


def front_stage(setup: Setup, stages: tuple[Stage, ...], n: int) -> tuple[list[Evaluation], Stage]:
    """The best ``3 n`` distinct feasible placements of ``stages``, turned to the front where that
    changes nothing (``in_front``), best first, and the stage of those evaluations. Without any: those whose
    only fault is the coarse estimate of the moves from and to home (``_ends_only``), for the full
    runs to decide."""
    t0 = time.perf_counter()
    feasible = [e for s in stages for e in s.evaluations if e.feasible]
    if not feasible:  # the home-move estimate may be wrong where the full plan ends on another γ
        feasible = [e for s in stages for e in s.evaluations if _ends_only(e)]
    pool, turned = in_front(setup, distinct(feasible, 3 * n))
    stage = Stage("front", tuple(turned), time.perf_counter() - t0, {"symmetric": symmetric(setup)})
    return distinct(pool, 3 * n), stage


def _ends_only(e: Evaluation) -> bool:
    """Whether ``e``'s only fault is the coarse estimate of the joint moves from and to home."""
    return not e.feasible and e.ends_mm > 0


def final_stage(
    setup: Setup, pool: list[Evaluation], settings: Settings, optimise: Optimise, use_quaternion: bool
) -> tuple[FullRun | None, tuple[FullRun, ...]]:
    """Full runs on the candidates ``pool`` (best first) until one is feasible, at most
    ``settings.tries``: ``(the chosen run or None, every run)``. After a run fails, candidates
    ``near`` it are passed over (what refuses a full run there, a joint move through the keep-out
    or a rapid beyond the axis speeds, mostly refuses it a few centimetres away too)."""
    runs: list[FullRun] = []
    for cand in pool:
        if len(runs) == settings.tries:
            break
        if any(near(cand.v, r.candidate.v) for r in runs):
            continue
        run = full_run(setup, cand, optimise, use_quaternion)
        runs.append(run)
        if run.feasible:
            return run, tuple(runs)
    return None, tuple(runs)


def place(
    toolpath: ToolPath,
    cell: Cell,
    *,
    index: str | None = None,
    objective: str | None = None,
    gamma_step: float | None = None,
    settings: Settings | None = None,
    optimise: Optimise | None = None,
) -> PlacementResult:
    """Search the placement of ``toolpath``'s part in ``cell`` (module docstring). ``index``,
    ``objective``, ``gamma_step`` as for ``postproc.optimise`` (None: the cell's), ``optimise``
    the stage function of the final runs (default ``postproc.optimise``).

    Raises ``PlacementError`` when no placement within the bounds is feasible, saying which bound
    binds, and when no candidate passes a full run."""
    if optimise is None:
        from postproc.optimise.search import optimise as optimise_stage

        optimise = optimise_stage
    settings = settings or Settings()
    use_q = _uses_quaternion(cell)
    t0 = time.perf_counter()
    setup = evaluate.prepare(toolpath, cell, index, objective, gamma_step)
    seconds = {"prepare": time.perf_counter() - t0}
    input_eval = evaluate.evaluate(setup, [setup.input_v], "cell", [cell.base_T_wobj])[0]
    design = global_stage(setup, settings)
    seconds["global"] = design.seconds
    local = local_stage(setup, design, settings)
    seconds["local"] = local.seconds
    stages: tuple[Stage, ...] = (design, local)
    near = any(_ends_only(e) for s in stages for e in s.evaluations)
    own = input_eval.feasible and setup.input_in_bounds
    if not any(s.feasible for s in stages) and not near and not own:
        refuse(setup, [e for s in stages for e in s.evaluations], input_eval)
    if setup.input_in_bounds and input_eval.feasible:
        stages = (dataclasses.replace(design, evaluations=(input_eval, *design.evaluations)), local)
    pool, front = front_stage(setup, stages, max(settings.tries, settings.top))
    stages = (*stages, front)
    seconds["front"] = front.seconds
    t1 = time.perf_counter()
    chosen, runs = final_stage(setup, pool, settings, optimise, use_q)
    seconds["final"] = time.perf_counter() - t1
    if chosen is None:
        tried = [e for s in stages for e in s.evaluations]
        refuse(setup, tried, input_eval, [(r.candidate, r.error) for r in runs])
    compared = None
    if settings.compare:
        if same(chosen.candidate.v, input_eval.v) and setup.input_in_bounds:
            compared = chosen
        else:
            t1 = time.perf_counter()
            compared = full_run(setup, input_eval, optimise, use_q, label="cell")
            seconds["compare"] = time.perf_counter() - t1
    top = pool[: settings.top]
    if not any(e is chosen.candidate for e in top):
        top = [chosen.candidate, *top[: settings.top - 1]]
    return PlacementResult(
        setup=setup,
        stages=stages,
        top=tuple(top),
        runs=runs,
        chosen=chosen,
        input=input_eval,
        compared=compared,
        seconds=seconds,
        settings=settings,
    )


def _uses_quaternion(cell: Cell) -> bool:
    """Whether the cell file gives ``[workpiece]`` as a quaternion (the output keeps the form)."""
    if not cell.source:
        return False
    try:
        from postproc.robot.cell_values import read_toml

        wp = read_toml(cell.source).get("workpiece", {})
    except Exception:  # a cell built in code, or a file that went away: abc_deg
        return False
    return isinstance(wp, dict) and "quaternion" in wp
