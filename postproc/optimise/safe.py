"""The plan with safe motion between the cuts (issue 11): choose γ with reconfiguration allowed only at
points clear of the part, build the moves between the CL motions, simulate the program, and where
a reconfiguration's moves are not clear, reorient higher up or not at all.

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
from typing import TYPE_CHECKING

import numpy as np

from postproc.motion import check as motion_check
from postproc.motion import cycle
from postproc.optimise import assemble, choose, collide, transitions
from postproc.optimise.plan import Plan, Transition

if TYPE_CHECKING:
    from postproc.optimise.search import _Optimiser

MAX_ROUNDS = 12
SMALL_ROUNDS = 2  # rounds that drop reorientations too small to be worth their moves


def safe_plan(opt: _Optimiser) -> Plan:
    """Choose, build, check (see the module docstring); the checker's summary in ``Plan.motion``."""
    soft = set(opt.candidates.tolist())
    levels: dict[int, int] = {}
    dropped: dict[int, str] = {}
    result: motion_check.MotionCheck | None = None
    plan: Plan | None = None
    choice: dict[str, object] | None = None
    solved: choose.Solved = {}  # segments solved in earlier rounds, by (lo, hi, branch)
    verified: set[bytes] = set()  # transitions the checker passed (their moves, as bytes)
    edits = opt.store.mask_edits
    for rnd in range(MAX_ROUNDS):
        segs = opt._segments(sorted(soft))
        if opt.store.mask_edits != edits:  # a wind-up seam changed masks: solve everything again
            solved.clear()
            edits = opt.store.mask_edits
        choice = choose.choose(opt, segs, solved)
        t0 = time.perf_counter()
        path, reach, first = choose.final_paths(opt, choice)
        opt._tick("dp", t0)
        rows = assemble.rows(opt, choice, path, first)
        for _ in range(collide.MAX_ROUNDS):  # other segments than collide.avoid solved may collide
            if not collide.recheck(opt, rows, path, solved):
                break
            choice = choose.choose(opt, segs, solved)
            path, reach, first = choose.final_paths(opt, choice)
            rows = assemble.rows(opt, choice, path, first)
        base: Plan | None = None  # this round's plan; only its moves change in the loop below
        changed: set[int] | None = None  # transitions (by position) to check again; None: all
        rebuild = False
        while True:
            t0 = time.perf_counter()
            moves, joint_move, failed, small = assemble.build_transitions(
                opt, rows, opt.poses, levels, drop_small=rnd < SMALL_ROUNDS
            )
            opt._tick("transitions", t0)
            for j in failed:
                dropped.setdefault(j, "no clear point within the retract limit")
            if failed or small:
                soft -= set(failed) | set(small)
                rebuild = True
                break
            if base is None:
                base = assemble.assemble(opt, choice, rows, reach, (moves, joint_move), opt.keepout)
            plan = dataclasses.replace(base, transitions=moves, joint_move=joint_move)
            if changed is None:  # a new round: what earlier rounds passed need not be simulated again
                changed = {t.before for t in moves if _key(t) not in verified}
            t0 = time.perf_counter()
            # the moves between the CL motions only: the CL motions themselves do not change here
            result = motion_check.check(plan, opt.keepout, added_only=True, befores=changed)
            opt._tick("check", t0)
            bad, hard = _refused_transitions(plan, result)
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
    assert plan is not None and result is not None and choice is not None
    t0 = time.perf_counter()
    result = motion_check.check(plan, opt.keepout)  # the whole program, once
    opt._tick("check", t0)
    for j in sorted(dropped):
        if j not in soft or levels.get(j, 0) > 0:
            where = f"point {j + 1} (line {int(opt.tp.line[j])})"
            if j not in soft:
                opt.warnings.append(
                    f"{where}: no safe reorientation ({dropped[j]}): γ and the configuration are kept "
                    "continuous through it"
                )
    final_segs = choice["segs"]
    br = choice["branch"]
    assert isinstance(final_segs, list) and isinstance(br, np.ndarray)
    assemble.check_steps(opt, plan.q, sorted(rows.departures))
    t0 = time.perf_counter()
    bases = opt._baselines(final_segs, br, plan.branch.astype("int64"))  # ticks "baselines" itself
    t0 = time.perf_counter()
    summary = result.summary(plan)
    summary["reconfigurations"] = sum(1 for t in plan.transitions if t.reason == "reconfigure")
    summary["kept_continuous"] = sorted(int(j) + 1 for j in dropped if j not in soft)
    plan = dataclasses.replace(plan, baselines=bases)
    summary["cycle_time_s"] = cycle.summary(plan, result.moves)
    opt._tick("cycle", t0)
    plan = dataclasses.replace(
        plan, warnings=tuple(opt.warnings), stage_seconds=dict(opt.seconds), motion=summary
    )
    motion_check.require_safe(plan, result)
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
