"""``optimise(toolpath, cell) -> Plan``: the γ optimiser of docs/method.md §5 over the whole path.

It reads as its stages (docs/method.md §5.1), each a function of explicit inputs with a frozen
result: ``problem.build_problem`` (``Problem``: the path in the robot base, the γ grid, the step
limits, ``tcp_T_flange``) -> ``evaluate.evaluate`` (``CandidateStore``: κ, reasons and masks of every
candidate) -> ``safe.plan_motion`` (in rounds: ``choose.choose`` -> ``Choice``, the branch and the
programme per segment; ``choose.final_paths`` -> ``FinalPaths``; ``assemble.rows`` and
``assemble.build_transitions``, the moves between the CL motions; the motion check) -> ``safe.finish``
(the ``Plan`` with its baselines and motion summary).

Timed stages (``Plan.stage_seconds``): ``frames`` (the problem: tool frames, segments), ``ik``
(flange targets and the 8 OPW branches for every point × γ), ``jacobian`` and ``index`` (only
for feasible candidates), ``masks`` (joint-step transitions), ``dp`` (the exact programmes),
``baselines``, ``final`` (exact joint values, κ and deflection of the chosen poses through
``postproc.robot.kinematics`` and the LAPACK indices of ``stiffness``), ``transitions`` and
``check`` (the moves between the CL motions and their simulation, docs/method.md §8), ``cycle``.

Branch policy (ours, in ``choose``): the IK branch is fixed along every segment.  Without
``constraints.allow_branch_change`` one branch serves the **whole path** (no configuration change at
all, also not between operations: the safest for a spindle in a fixture); with it, every segment
takes its own best branch.  Baselines use the plan's branch of each segment.

Exactness: on the γ grid the plan is the exact optimum of the objective (Viterbi; ``maxmin`` as a
bottleneck programme, then the sum above that floor), over the κ values of the kernel (float32,
xiong within 1e-6 relative of LAPACK); the reported κ, joint values and deflections are then
recomputed exactly at the chosen poses.  Tests compare the programme with brute-force
enumeration of every γ sequence.

Threads: ``THREADS`` (the package's one setting, ``postproc.threads``: ``POSTPROC_THREADS``, default
min(2, usable CPUs)) workers evaluate blocks of points, solve segments and baselines; numpy releases
the GIL in its loops.  With more than one, the collision model is prepared on a thread of its own
from the start (``collision.cache.prepare_soon``): the evaluation leaves part of a core idle.  On
a machine already busy ``POSTPROC_THREADS=1`` is faster.  The result does not depend on the thread
count (tested).

Joint-step time (ours where the spec is silent, docs/method.md §5.3): ``Δt = max(|Δp| / feed,
Δφ / ω_ori)`` with Δφ the tool-axis turn and ``ω_ori = problem.ORIENTATION_SPEED``, so that a pure
reorientation in place is not "infinitely fast"; the limit is ``joint_speed_fraction · qd_max · Δt``.
"""

from __future__ import annotations

import os
from collections.abc import Callable

from postproc.cl.toolpath import ToolPath
from postproc.collision import cache
from postproc.optimise import assemble, collide, evaluate, safe
from postproc.optimise.choose import PENALTY as PENALTY  # re-exported
from postproc.optimise.plan import Plan
from postproc.optimise.problem import Timings, build_problem
from postproc.optimise.summary import Summaries
from postproc.robot.model import Cell
from postproc.threads import configured_threads

Progress = Callable[[str, int, int], None]

#: Share of the machine's physical memory a run may plan to use.
MEMORY_SHARE = 0.8


def memory_limit() -> int | None:
    """Bytes a run may use: ``MEMORY_SHARE`` of the physical memory (None where unknown)."""
    try:
        return int(MEMORY_SHARE * os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, OSError, ValueError):
        return None


THREADS = configured_threads()  # worker threads of the evaluation, the DP and the baselines


def optimise(
    toolpath: ToolPath,
    cell: Cell,
    *,
    index: str | None = None,
    objective: str | None = None,
    gamma_step: float | None = None,
    progress: Progress | None = None,
) -> Plan:
    """Choose γ (and the IK branch per segment) for every CL point; see the module docstring.

    ``index`` one of ``model.INDICES`` (None: the cell's), ``objective`` one of ``model.OBJECTIVES``
    (None: the cell's), ``gamma_step`` rad (None: the cell's; rounded so that it divides 360°, with
    a warning), ``progress(stage, done, total)`` is called for the stages ``"evaluate"`` (blocks of
    points), ``"optimise"`` (segments) and ``"baselines"`` (segments).

    Raises ``UnreachableError`` when no feasible plan exists (the first offending CL points with
    their source lines and reasons, and their count), ``CellError`` when the index needs a
    direction or force the cell does not give, ``ValueError`` for an unknown index or objective,
    ``ResourceError`` when the run would need more memory than its budget (``memory_limit``).
    """
    timings = Timings()
    if THREADS > 1:  # the collision model (its distance fields) prepared while the candidates are evaluated
        cache.prepare_soon(cell, toolpath)
    problem = build_problem(
        toolpath,
        cell,
        index=index,
        objective=objective,
        gamma_step=gamma_step,
        threads=THREADS,
        memory_bytes=memory_limit(),
        timings=timings,
    )
    if problem.n == 0:
        return assemble.empty_plan(problem, timings)
    store = evaluate.evaluate(problem, timings, progress)
    evaluate.forbid_unsafe_retracts(problem, store, timings)
    avoided, solved = collide.avoid(problem, store, timings)  # the lazy collision rounds (none: no obstacles)
    # a windowed store: the last pass's needs taken while ``choose`` reads each segment
    summaries = Summaries(store) if isinstance(store, evaluate.WindowedStore) else None
    motion = safe.plan_motion(
        problem, store, timings=timings, progress=progress, solved=solved, summaries=summaries
    )
    solved.clear()  # the programmes' results (paths, reachable γ) are not held through the last stage
    # the report's per-object clearances need only the poses, which the last stage keeps
    objects = collide.objects_soon(motion.plan, avoided) if THREADS > 1 else None
    plan = safe.finish(problem, store, motion, timings=timings, progress=progress, summaries=summaries)
    return collide.with_summary(plan, avoided, objects)
