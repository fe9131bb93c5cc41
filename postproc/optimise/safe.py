"""The stages after the evaluation (docs/method.md §5.4–§5.5, §8): choose γ with reconfiguration
allowed only at points clear of the part, build the final paths and the moves between the CL
motions, simulate the program, and where a reconfiguration's moves are not clear, reorient higher
up or not at all (``plan_motion -> SafeMotion``); then ``finish`` the ``Plan``.

Rounds (at most ``MAX_ROUNDS``): the programme runs with the current set of reconfiguration points
(``frames.dp_ranges``; segments solved in an earlier round are reused); ``assemble.build_transitions``
turns every change of configuration into a retract / joint move / approach; the motion checker
(``postproc.motion.check``) simulates the moves between the CL motions (and the whole program once
at the end). A reconfiguration whose moves the checker refuses is tried ``transitions.LEVEL_STEP``
higher (up to the cell's ``retract_max_mm``), then dropped: the programme runs again with γ kept
continuous through that point, and the plan says so (a warning); a reorientation too small to be
worth its moves is dropped too (``assemble.SMALL_TURN``, in the first ``SMALL_ROUNDS`` rounds). What
remains refused after the rounds (a rapid across a singularity, a start that is not clear) fails
the run with ``UnsafeMotionError``. The baselines are computed once, on the final segments.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from postproc.motion import check as motion_check
from postproc.motion import cycle
from postproc.optimise import assemble, choose, collide, transitions
from postproc.optimise.lastpass import last_pass
from postproc.optimise.plan import Plan, Transition
from postproc.optimise.problem import Problem, Progress, Timings
from postproc.optimise.store import CandidateStore
from postproc.optimise.summary import Summaries

MAX_ROUNDS = 12
SMALL_ROUNDS = 2  # rounds that drop reorientations too small to be worth their moves


@dataclass(frozen=True)
class SafeMotion:
    """The result of the rounds: the ``plan`` of the last round (no baselines, no motion summary,
    no γ map yet), the last round's ``choice``, ``rows`` and ``final`` paths (their reachable γ for
    the map), the reconfiguration points that were
    ``dropped`` (why) and those still allowed (``soft``), how many ``levels`` higher each
    reorients, and the ``warnings`` so far."""

    plan: Plan
    choice: choose.Choice
    rows: assemble.Rows
    final: choose.FinalPaths
    dropped: dict[int, str]
    soft: frozenset[int]
    levels: dict[int, int]
    warnings: tuple[str, ...]


def plan_motion(
    problem: Problem,
    store: CandidateStore,
    *,
    timings: Timings | None = None,
    progress: Progress | None = None,
    solved: choose.Solved | None = None,
    summaries: Summaries | None = None,
) -> SafeMotion:
    """The rounds of the module docstring: ``choose`` -> ``choose.final_paths`` -> ``assemble.rows``
    -> ``assemble.build_transitions`` -> ``assemble.assemble`` -> the motion check, until the moves
    between the CL motions are safe or nothing more can be dropped. ``solved``: segments already
    solved on the store as it is (``collide.avoid``'s last round), not solved again;
    ``summaries``: where ``choose`` keeps what the last pass needs (a windowed run)."""
    timings = Timings() if timings is None else timings
    warnings = list(problem.warnings)
    soft = set(problem.candidates.tolist())
    levels: dict[int, int] = {}
    dropped: dict[int, str] = {}
    plan: Plan | None = None
    choice: choose.Choice | None = None
    rows: assemble.Rows | None = None
    final: choose.FinalPaths | None = None
    solved = {} if solved is None else solved  # segments solved in earlier rounds, by (lo, hi, branch)
    verified: set[bytes] = set()  # transitions the checker passed (their moves, as bytes)
    edits = store.mask_edits
    for rnd in range(MAX_ROUNDS):
        plan = None  # the last round's plan is not held while this one is built (its arrays)
        segs = problem.segments(sorted(soft))
        if store.mask_edits != edits:  # a wind-up seam changed masks: solve everything again
            solved.clear()
            edits = store.mask_edits
        choice = choose.choose(
            problem, store, segs, solved, warnings=tuple(warnings), timings=timings, progress=progress,
            summaries=summaries,
        )
        t0 = time.perf_counter()
        final = choose.final_paths(problem, store, choice)
        warnings.extend(final.warnings)
        timings.tick("dp", t0)
        rows = assemble.rows(problem, store, choice, final, tuple(warnings), timings.seconds)
        for _ in range(collide.MAX_ROUNDS):  # other segments than collide.avoid solved may collide
            if not collide.recheck(problem, store, rows, final.path, solved, timings):
                break
            choice = choose.choose(
                problem, store, segs, solved, warnings=tuple(warnings), timings=timings, summaries=summaries
            )
            final = choose.final_paths(problem, store, choice)
            rows = assemble.rows(problem, store, choice, final, tuple(warnings), timings.seconds)
        base: Plan | None = None  # this round's plan; only its moves change in the loop below
        changed: set[int] | None = None  # transitions (by position) to check again; None: all
        rebuild = False
        while True:
            t0 = time.perf_counter()
            moves, joint_move, failed, small = assemble.build_transitions(
                problem, rows, levels, drop_small=rnd < SMALL_ROUNDS
            )
            timings.tick("transitions", t0)
            for j in failed:
                dropped.setdefault(j, "no clear point within the retract limit")
            if failed or small:
                soft -= set(failed) | set(small)
                rebuild = True
                break
            if base is None:
                moved = (moves, joint_move)
                base = assemble.assemble(problem, store, rows, None, moved, tuple(warnings), timings)
            plan = dataclasses.replace(base, transitions=moves, joint_move=joint_move)
            if changed is None:  # a new round: what earlier rounds passed need not be simulated again
                changed = {t.before for t in moves if _key(t) not in verified}
            t0 = time.perf_counter()
            # the moves between the CL motions only: the CL motions themselves do not change here
            result = motion_check.check(plan, problem.keepout, added_only=True, befores=changed)
            timings.tick("check", t0)
            bad, hard = _refused_transitions(plan, result)
            del result  # its move table is not held through the next round
            refused = {j + 1 for j in bad} | hard
            verified.update(_key(t) for t in moves if t.before in changed and t.before not in refused)
            hard = {j for j in hard if levels.get(j, 0) < 2 * transitions.HARD_LEVELS}
            if not bad and not hard:
                break
            changed = {j + 1 for j in bad} | hard
            for j, why in bad.items():
                levels[j] = levels.get(j, 0) + 1
                dropped.setdefault(j, why)
            for j in hard:
                levels[j] = levels.get(j, 0) + 1
        if not rebuild:
            break
    assert plan is not None and choice is not None and rows is not None
    assert final is not None
    return SafeMotion(
        plan=plan,
        # the branch per segment only: the programmes' paths and reachable γ (bits per point, γ
        # and solved branch) are not held through the last stage (``final`` has the plan's)
        choice=dataclasses.replace(choice, paths={}, reach={}),
        rows=rows,
        final=final,
        dropped=dropped,
        soft=frozenset(soft),
        levels=levels,
        warnings=tuple(warnings),
    )


def finish(
    problem: Problem,
    store: CandidateStore,
    motion: SafeMotion,
    *,
    timings: Timings | None = None,
    progress: Progress | None = None,
    summaries: Summaries | None = None,
) -> Plan:
    """The final ``Plan`` (docs/method.md §6, §8): the whole program checked once (before the last pass:
    its move table and the pass's windows are not held together), the warnings of
    the kept-continuous points and of the joint steps, the baselines on the final segments, the
    motion summary with the cycle times (``summaries``: what ``choose`` kept for the last pass);
    raises ``UnsafeMotionError`` when the checker refuses."""
    timings = Timings() if timings is None else timings
    plan, dropped, soft, levels = motion.plan, motion.dropped, motion.soft, motion.levels
    warnings = list(motion.warnings)
    for j in sorted(dropped):
        if j not in soft or levels.get(j, 0) > 0:
            where = f"point {j + 1} (line {int(problem.toolpath.line[j])})"
            if j not in soft:
                warnings.append(
                    f"{where}: no safe reorientation ({dropped[j]}): γ and the configuration are kept "
                    "continuous through it"
                )
    choice = motion.choice
    warnings += assemble.check_steps(problem, plan.q, sorted(motion.rows.departures))
    t0 = time.perf_counter()
    result = motion_check.check(plan, problem.keepout)  # the whole program, once
    motion_check.require_safe(plan, result)
    summary = result.summary(plan)
    summary["reconfigurations"] = sum(1 for t in plan.transitions if t.reason == "reconfigure")
    summary["kept_continuous"] = sorted(int(j) + 1 for j in dropped if j not in soft)
    times = cycle.plan_time(plan, result.moves)
    del result  # its move table is not held while the last pass reads the candidates
    timings.tick("check", t0)
    # the γ map and the baselines, each segment's candidates read once
    last = last_pass(
        problem, store, choice, motion.final, plan.branch.astype("int64"), timings=timings, progress=progress,
        summaries=summaries,
    )
    t0 = time.perf_counter()
    plan = dataclasses.replace(plan, gamma_map=last.gamma_map, baselines=last.baselines)
    summary["cycle_time_s"] = cycle.summary_of(plan, times)
    timings.tick("cycle", t0)
    plan = dataclasses.replace(
        plan, warnings=tuple(warnings), stage_seconds=dict(timings.seconds), motion=summary
    )
    return plan


def _key(t: Transition) -> bytes:
    """A transition's identity for the checker: where it is and where its moves go."""
    parts = [np.int64(t.before).tobytes()]
    for m in t.moves:
        parts += [m.kind.encode(), bytes([m.joint]), np.round(m.q, 12).tobytes(),
                  np.round(m.xyz, 12).tobytes(), np.round(m.mcs_R_tcp, 12).tobytes()]
    return b"|".join(parts)


def _refused_transitions(plan: Plan, result: motion_check.MotionCheck) -> tuple[dict[int, str], set[int]]:
    """``({reconfiguration point j: why}, {hard breaks j})`` for the transitions the checker
    refused (a refused first motion after a hard break counts for that break)."""
    out: dict[int, str] = {}
    hard: set[int] = set()
    mv = result.moves
    by_before = plan.transitions_before()
    for k in result.flagged:
        ti = int(mv.transition[k])
        if ti >= 0:
            t = plan.transitions[ti]
        elif int(mv.cl[k]) in by_before and int(mv.step[k]) < 0:
            t = by_before[int(mv.cl[k])]
            if t.reason not in ("operation", "tool_change"):
                continue
        else:
            continue
        if t.reason == "reconfigure":
            out[t.before - 1] = result.reason_of(k)
        elif t.reason in ("operation", "tool_change"):
            hard.add(t.before)
    return out, hard
