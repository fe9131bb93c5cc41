"""Wide joints (travel beyond 360°, e.g. KUKA A4/A6 ±350°): the programme compares them modulo 2π
(no wind-up jumps between grid neighbours), then the plan is unwrapped continuously along each
segment and shifted by whole turns into the limits.  If the unwrapped range does not fit (the path
winds the joint up), the segment is solved again with the joint forbidden to cross a *seam* placed
in the largest gap of the angles it visits, inside the limits (ours)."""

from __future__ import annotations

import hashlib

import numpy as np
from numpy.typing import NDArray

from postproc.errors import InfeasiblePoint, UnreachableError
from postproc.memo import IdentityMemo
from postproc.optimise import dp
from postproc.optimise.problem import Problem
from postproc.optimise.store import CandidateStore
from postproc.robot import kinematics

F64 = NDArray[np.float64]


#: (segment, branch, path) results ``windup`` keeps per problem: the rounds of the collision check
#: and of the safe-motion stage take the final paths of every segment again, most of them unchanged
WINDUP_MEMO = 100_000
_Key = tuple[int, int, int, bytes]
_WINDUPS: IdentityMemo[Problem, dict[_Key, tuple[tuple[int, float], ...]]] = IdentityMemo()


def windup(problem: Problem, lo: int, hi: int, b: int, pth: NDArray[np.integer]) -> list[tuple[int, float]]:
    """Wide joints whose continuously unwrapped values along the planned segment (points lo..hi,
    branch b, grid indices ``pth (L,)``) do not fit their limits for any whole-turn shift, each
    with a seam angle for ``reseam``. Computed once per problem, segment, branch and path (the
    path by a 128-bit digest of its indices)."""
    memo = _WINDUPS.get(problem, dict)
    path = np.ascontiguousarray(pth, dtype=np.int64)
    key = (lo, hi, b, hashlib.blake2b(path.tobytes(), digest_size=16).digest())
    known = memo.get(key)
    if known is None:
        if len(memo) >= WINDUP_MEMO:
            memo.clear()
        known = memo[key] = tuple(_windup(problem, lo, hi, b, path))
    return list(known)


def _windup(problem: Problem, lo: int, hi: int, b: int, pth: NDArray[np.int64]) -> list[tuple[int, float]]:
    kp = problem.kp
    _, Tf = problem.poses_at(problem.grid[pth], lo, hi)
    q = kinematics.ik(problem.cell.robot, Tf)[:, b]  # (L, 6) in [-π, π)
    out = []
    for i in np.flatnonzero(kp.wide):
        col = q[0, i] + np.r_[0.0, np.cumsum(kinematics.wrap(np.diff(q[:, i])))]
        if np.floor((kp.hi[i] - col.max()) / (2 * np.pi)) >= np.ceil((kp.lo[i] - col.min()) / (2 * np.pi)):
            continue
        # seam: in the largest gap of the visited angles, moved to where a whole turn above it
        # stays within the limits
        v = np.sort(np.mod(q[:, i], 2 * np.pi))
        gaps = np.diff(np.r_[v, v[0] + 2 * np.pi])
        g = int(np.argmax(gaps))
        mid = v[g] + gaps[g] / 2
        cands = mid + 2 * np.pi * np.arange(-3, 4)
        ok = (cands >= kp.lo[i]) & (cands + 2 * np.pi <= kp.hi[i])
        if ok.any():
            seam = float(cands[ok][0])
        else:
            seam = float(np.clip(mid, kp.lo[i], kp.hi[i] - 2 * np.pi))
        out.append((int(i), seam))
    return out


def reseam(
    problem: Problem, store: CandidateStore, lo: int, hi: int, b: int, joints: list[tuple[int, float]]
) -> None:
    """Recompute the segment's transition masks in ``store`` with the given wide joints represented
    in [seam, seam + 2π) and compared without modulo (they may not cross the seam)."""
    wide = problem.kp.wide.copy()
    q_last: F64 | None = None
    for blo in range(lo, hi, problem.block):
        bhi = min(hi, blo + problem.block)
        q = problem.ik(blo, bhi, arm=b // 2)[0][b]  # (6, P, M)
        for i, seam in joints:
            q[i] = seam + np.mod(q[i] - seam, 2 * np.pi)
            wide[i] = False
        prev = np.concatenate([q[:, :1] if q_last is None else q_last, q[:, :-1]], axis=1)
        q_last = q[:, -1:]
        store.set_masks(b, blo, bhi, dp.step_masks(prev, q, problem.lim[blo:bhi], wide, problem.D))


#: points per piece of ``branch_ik`` (the 8 solutions and their temporaries: about 2 kB per point)
CHUNK = 1 << 15


def branch_ik(problem: Problem, gamma: F64, branch: NDArray[np.int64], points: NDArray[np.int64]) -> F64:
    """``(K, 6)`` rad: the IK solution of branch ``branch (K,)`` (``kinematics.ik``, in [-π, π))
    at γ ``gamma (K,)`` of the CL points ``points (K,)``, ``CHUNK`` points at a time."""
    k = gamma.size
    q = np.empty((k, 6))
    for lo in range(0, k, CHUNK):
        hi = min(k, lo + CHUNK)
        _, Tf = problem.poses_at(gamma[lo:hi], points=points[lo:hi])
        q[lo:hi] = kinematics.ik(problem.cell.robot, Tf)[np.arange(hi - lo), branch[lo:hi]]
    return q


def joints(
    problem: Problem,
    gamma: F64,
    branch: NDArray[np.int64],
    segs: list[tuple[int, int]],
    points: NDArray[np.int64] | None = None,
) -> F64:
    """Exact controller values through ``kinematics.ik``: the branch's solution, non-wide joints
    as the kernel's representative, wide joints unwrapped continuously along each segment and
    shifted by whole turns to fit the limits, nearest to the previous segment's end. ``gamma``,
    ``branch`` are per entry of ``points`` (CL point indices; default: every point once) and
    ``segs`` are ranges of those entries."""
    robot = problem.cell.robot
    q = branch_ik(problem, gamma, branch, np.arange(gamma.size) if points is None else points)
    kp = problem.kp
    ref = kp.centre
    q = ref + kinematics.wrap(q - ref)
    prev_end: F64 | None = None
    for lo, hi in segs:
        for i in np.flatnonzero(kp.wide):
            col = q[lo:hi, i]
            col = col[0] + np.r_[0.0, np.cumsum(kinematics.wrap(np.diff(col)))]
            lo_k = int(np.ceil((kp.lo[i] - col.min()) / (2 * np.pi) - 1e-12))
            hi_k = int(np.floor((kp.hi[i] - col.max()) / (2 * np.pi) + 1e-12))
            if lo_k > hi_k:
                raise UnreachableError(
                    [
                        InfeasiblePoint(
                            int(points[lo]) if points is not None else lo,
                            int(problem.toolpath.line[int(points[lo]) if points is not None else lo]),
                            f"joint {robot.joint_names[i]} would wind up over "
                            f"{np.rad2deg(col.max() - col.min()):.0f}° along the segment, "
                            "beyond its range",
                        )
                    ],
                    1,
                    file=problem.toolpath.source,
                )
            target = 0.0 if prev_end is None else float(prev_end[i])
            ks = np.arange(lo_k, hi_k + 1)
            k = int(ks[np.argmin(np.abs(col[0] + 2 * np.pi * ks - target))])
            q[lo:hi, i] = col + 2 * np.pi * k
        prev_end = q[hi - 1]
    return q
