"""The optimiser's fused candidate kernel: flange targets → IK (8 branches) → feasibility → Jacobian →
stiffness index, for a block of CL points × the whole γ grid, without per-pose Python loops.

The kinematics are the robot's own: the closed-form IK is ``postproc.robot.ik_fast.ik_rows`` (the
kernel ``kinematics.ik`` runs, entered with plane-major pose rows) and the Jacobian
``postproc.robot.fk_fast.a1_frame_jacobian`` (the one ``kinematics.jacobian`` turns into the base
frame); this module adds what only the optimiser needs, and ``tests/test_optimise_kernel.py``
checks it against ``kinematics`` and the LAPACK indices.  The speed-ups:

* the flange pose is linear in (1, cos γ, sin γ) per point, so all γ of a point come from one small
  matrix product (``linear_pose_coeffs``);
* an arm solution whose A1..A3 are out of reach or outside their limits for a whole chunk of poses
  gets no wrist; candidates outside the joint limits or in a singular zone never reach the Jacobian;
* a pose and its wrist-flipped twin (A4 + π, −A5, A6 − π) have the same compliance: κ is
  computed once per arm solution;
* the Jacobian stays in the frame that turns with A1 and ``λ_max`` of the 6×6 xiong matrix comes
  from a Rayleigh–Ritz step on its translational subspace (``postproc.optimise.fastindex``).

Shapes: ``P`` points of the block, ``M`` γ values, 8 branches.  Joint values are controller values.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.optimise import frames
from postproc.optimise.fastindex import index_a1, lambda_max_ritz
from postproc.optimise.plan import Reason
from postproc.robot import ik_fast, kinematics
from postproc.robot.fk_fast import OPWSines, Vector, a1_frame_jacobian
from postproc.robot.ik_fast import ik_rows
from postproc.robot.model import INDICES, Cell, OPWParameters

F64 = NDArray[np.float64]
TWO_PI = 2.0 * np.pi
CHUNK = 16384  # candidates per array operation in the Jacobian/index stage (measured: 2048 keeps
# the GIL too busy for two threads; above 32768 the temporaries leave the cache; 8192 was 5-10 %
# slower in whole optimiser runs, though faster in a loop over the kernel alone)


@dataclass(frozen=True)
class KernelParams:
    """Everything the kernel needs from the cell, flattened to floats and arrays."""

    opw: OPWParameters
    geo: tuple[float, float, float, float, float, float, float]  # a1, a2, b, c1, c2, c3, c4
    offsets: F64  # (6,)
    signs: F64  # (6,)
    lo: F64  # (6,) q_min + margin
    hi: F64  # (6,) q_max - margin
    wide: NDArray[np.bool_]  # (6,)
    centre: F64  # (6,) joint values are represented within ±π of this: mid-range, 0 for a wide joint
    theta5_min: float
    shoulder_min: float
    elbow_min: float
    k_theta: F64  # (6,)
    index: str
    rho: float

    @classmethod
    def from_cell(cls, cell: Cell, index: str) -> KernelParams:
        if index not in INDICES:
            raise ValueError(f"unknown stiffness index {index!r}; choose one of {', '.join(INDICES)}")
        r = cell.robot
        p = r.opw
        c = cell.constraints
        wide = np.zeros(6, dtype=bool)
        wide[list(r.wide_joints)] = True
        return cls(
            opw=p,
            geo=(float(p.a1), float(p.a2), float(p.b), float(p.c1), float(p.c2), float(p.c3), float(p.c4)),
            offsets=np.asarray(p.offsets, dtype=float),
            signs=np.asarray(p.sign_corrections, dtype=float),
            lo=r.q_min + c.limit_margin,
            hi=r.q_max - c.limit_margin,
            wide=wide,
            centre=np.where(wide, 0.0, 0.5 * (r.q_min + r.q_max)),
            theta5_min=float(c.theta5_min),
            shoulder_min=float(c.shoulder_min),
            elbow_min=float(c.elbow_min),
            k_theta=np.asarray(cell.stiffness, dtype=float),
            index=index,
            rho=float(cell.stiffness_index.rho),
        )


def linear_pose_coeffs(base_R_tcp0: F64, p_tcp: F64, tcp_T_flange: F64) -> F64:
    """``(P, 12, 3)`` coefficients of the flange pose in (1, cos γ, sin γ).

    ``base_R_tcp0 (P, 3, 3)`` the tool frame at γ = 0 (columns x_ref, y_ref, z in base),
    ``p_tcp (P, 3)`` the tool tip in base.  The 12 rows are the top three rows of
    ``base_T_flange`` row-major (r00 r01 r02 px r10 ... pz), the pose rows ``ik_fast.ik_rows``
    takes.  The tool frame's γ rotation is ``frames.turned_frame_coeffs``; here it is composed with
    ``tcp_T_flange`` term by term.
    """
    K = frames.turned_frame_coeffs(base_R_tcp0)  # (P, 3, 3, 3): row, column, term
    Rtf = tcp_T_flange[:3, :3]
    ptf = tcp_T_flange[:3, 3]
    P = K.shape[0]
    out = np.zeros((P, 3, 4, 3))  # point, row of base_T_flange, column, term
    # base_R_flange = base_R_tcp · Rtf and the flange origin p_tcp + base_R_tcp · ptf, per term
    out[:, :, :3] = np.einsum("prjt,jk->prkt", K, Rtf)
    out[:, :, 3] = np.einsum("prjt,j->prt", K, ptf)
    out[:, :, 3, 0] += p_tcp
    return out.reshape(P, 12, 3)


def tool_vector_coeffs(base_R_tcp0: F64, v_tool: F64) -> F64:
    """``(P, 3, 3)`` coefficients in (1, cos γ, sin γ) of ``base_R_tcp(γ) · v_tool`` (base frame)."""
    K = frames.turned_frame_coeffs(base_R_tcp0)
    return np.einsum("prjt,j->prt", K, np.asarray(v_tool, dtype=float))


@dataclass
class BlockResult:
    """The kernel's result for a block: ``q (8, 6, P, M)`` float64 controller values (represented
    within ±π of ``KernelParams.centre``: non-wide joints nearest the middle of their range),
    ``reason (8, P, M)`` uint8 ``Reason`` codes and ``arm_kappa (4, P, M)`` float32 N/µm per arm
    solution (NaN where neither of its two branches is Reason.FEASIBLE); ``kappa`` spreads it over the
    8 branches."""

    q: F64
    reason: NDArray[np.uint8]
    arm_kappa: NDArray[np.float32]

    @property
    def kappa(self) -> NDArray[np.float32]:
        """``(8, P, M)`` float32 N/µm, NaN where the branch's reason is not Reason.FEASIBLE."""
        feas = self.reason == Reason.FEASIBLE
        out = np.empty(feas.shape, dtype=np.float32)
        out[0::2] = np.where(feas[0::2], self.arm_kappa, np.float32(np.nan))
        out[1::2] = np.where(feas[1::2], self.arm_kappa, np.float32(np.nan))
        return out

    def sliced(self, off: int) -> BlockResult:
        """The points from ``off`` on."""
        return BlockResult(
            q=self.q[:, :, off:], reason=self.reason[:, off:], arm_kappa=self.arm_kappa[:, off:]
        )


def ik_block(kp: KernelParams, E: F64, arm: int | None = None) -> tuple[F64, NDArray[np.uint8]]:
    """``E (12, P, M)`` flange poses (rows of ``linear_pose_coeffs``) → ``q (8, 6, P, M)``
    controller values (representatives: non-wide joints within ±π of their range's centre, wide
    joints within ±π) and ``reason (8, P, M)`` (feasibility of the pose alone: unreachable, joint
    limit, wrist, shoulder, elbow).  ``arm`` (0..3) computes only that arm solution's two branches
    (the others: NaN, UNREACHABLE).

    The closed form is ``postproc.robot.ik_fast.ik_rows``, the one ``kinematics.ik`` runs, on
    chunks of ``ik_fast.CHUNK`` poses; an arm solution whose A1..A3 are out of reach or outside
    their limits for every pose of a chunk gets no wrist there (its A4..A6 are NaN)."""
    shape = E.shape[1:]
    n = math.prod(shape)
    rows = E.reshape(12, n)  # a view when E is C-ordered, as evaluate_block makes it
    q = np.empty((8, 6) + shape)
    planes = q.reshape(8, 6, n)  # the storage of q, plane-major
    reason = np.zeros((8, n), dtype=np.uint8)
    for lo in range(0, n, ik_fast.CHUNK):
        hi = min(n, lo + ik_fast.CHUNK)
        _ik_chunk(kp, rows[:, lo:hi], planes[:, :, lo:hi], reason[:, lo:hi], arm)
    return q, reason.reshape((8,) + shape)


def _ik_chunk(kp: KernelParams, rows: F64, planes: F64, reason: NDArray[np.uint8], arm: int | None) -> None:
    """``ik_block`` on one chunk: ``rows (12, n)`` -> ``planes (8, 6, n)``, ``reason (8, n)``."""
    n = rows.shape[1]
    free = kp.wide & ((kp.hi - kp.lo) >= TWO_PI)  # every angle of these has a twin within the limits
    arm_state: dict[int, tuple[NDArray[np.bool_], NDArray[np.bool_]]] = {}  # arm -> (unreachable, limit)
    live: list[int] = []

    def bad_limit(i: int, c: F64) -> NDArray[np.bool_] | None:
        """``c`` outside joint i's limits; None for a wide joint that is never outside them."""
        return None if free[i] else _outside_limits(kp, i, c)

    def wrist_for(pl: F64) -> tuple[slice, slice]:
        """Prune the arm solutions (A1..A3 are in ``pl``) that no pose of the chunk can use."""
        a1_bad: dict[int, NDArray[np.bool_] | None] = {}
        for a in range(4) if arm is None else (arm,):
            unreachable = np.isnan(pl[2 * a, 1])
            if a // 2 not in a1_bad:  # A1 is shared by the two arm solutions of a shoulder side
                a1_bad[a // 2] = bad_limit(0, pl[2 * a, 0])
            limit = np.zeros(n, dtype=bool)
            for bad in (a1_bad[a // 2], bad_limit(1, pl[2 * a, 1]), bad_limit(2, pl[2 * a, 2])):
                if bad is not None:
                    limit |= bad
            arm_state[a] = (unreachable, limit)
            if not (unreachable | limit).all():
                live.append(a)
        if not live:
            return slice(0, 0), slice(0, 0)
        shoulders = [a // 2 for a in live]
        elbows = [a % 2 for a in live]
        return slice(min(shoulders), max(shoulders) + 1), slice(min(elbows), max(elbows) + 1)

    ik_rows(kp.geo, kp.offsets, kp.signs, rows, planes, kp.centre, wrist_for)

    c4 = kp.geo[6]
    with np.errstate(invalid="ignore"):
        shoulder_bad = np.hypot(rows[3] - c4 * rows[2], rows[7] - c4 * rows[6]) < kp.shoulder_min
    elbow_bad: dict[int, NDArray[np.bool_]] = {}
    for a in range(4):
        br = slice(2 * a, 2 * a + 2)
        if a not in arm_state:  # not asked for
            planes[br] = np.nan
            reason[br] = Reason.UNREACHABLE
            continue
        unreachable, arm_limit = arm_state[a]
        if a not in live:
            planes[br, 3:] = np.nan
            reason[br] = np.where(unreachable, Reason.UNREACHABLE, Reason.JOINT_LIMIT)
            continue
        if a // 2 not in elbow_bad:  # the elbow angle is the same for both elbow labels
            elbow = np.abs(kinematics.elbow_angle_of(kp.opw, planes[2 * a, 2]))
            with np.errstate(invalid="ignore"):
                elbow_bad[a // 2] = (elbow < kp.elbow_min) | (elbow > np.pi - kp.elbow_min)
        t5 = np.abs(kinematics.wrist_angle_of(kp.opw, planes[2 * a, 4]))  # the same for both wrists
        with np.errstate(invalid="ignore"):
            wrist_bad = (t5 < kp.theta5_min) | (t5 > np.pi - kp.theta5_min)
        for b in (2 * a, 2 * a + 1):
            lim = arm_limit.copy()
            for i in (3, 4, 5):
                bad = bad_limit(i, planes[b, i])
                if bad is not None:
                    lim |= bad
            r = reason[b]
            r[elbow_bad[a // 2]] = Reason.ELBOW
            r[shoulder_bad] = Reason.SHOULDER
            r[wrist_bad] = Reason.WRIST
            r[lim] = Reason.JOINT_LIMIT
            r[unreachable] = Reason.UNREACHABLE


def evaluate_block(
    kp: KernelParams,
    coeffs: F64,
    cos_sin: F64,
    p_tcp: F64,
    tool_z: F64,
    u_coeffs: F64 | None = None,
    branches: NDArray[np.bool_] | None = None,
    timing: dict[str, float] | None = None,
    arm: int | None = None,
) -> BlockResult:
    """All candidates of a block: ``coeffs (P, 12, 3)`` (``linear_pose_coeffs``), ``cos_sin (3, M)``
    rows (1, cos γ, sin γ), ``p_tcp, tool_z (P, 3)`` base, ``u_coeffs (P, 3, 3)`` the index vector
    in (1, cos γ, sin γ) (directional / force indices; for normal / feed constant in γ), and
    ``branches (8,)`` which branches to evaluate (others: Reason.UNREACHABLE), ``arm`` (0..3) only
    that arm solution's two branches (``ik_block``: the others are not computed; their values are
    those of an unreachable pose).  ``timing`` accumulates seconds per stage ("ik", "jacobian",
    "index")."""
    t0 = time.perf_counter()
    P, M = coeffs.shape[0], cos_sin.shape[1]
    E = np.einsum("pkc,cm->kpm", coeffs, cos_sin, order="C")  # (12, P, M)
    q, reason = ik_block(kp, E, arm=arm)
    if branches is not None:
        reason[~branches] = Reason.UNREACHABLE
    t0 = _tick(timing, "ik", t0)
    # The wrist-flipped twin of a pose (A4 + π, −A5, A6 − π) has the same Jacobian up to the sign
    # of the A5 column, hence the same compliance and the same κ: evaluate once per arm solution.
    feas = reason == Reason.FEASIBLE  # (8, P, M)
    arm_feas = feas[0::2] | feas[1::2]  # (4, P, M)
    sel = np.flatnonzero(arm_feas.reshape(-1))
    arm_k = np.full(4 * P * M, np.nan, dtype=np.float32)
    if sel.size:
        flat_q = q.reshape(8, 6, P * M)
        # cache-sized pieces of equal size (so no tiny last piece)
        pieces = -(-sel.size // CHUNK)
        size = -(-sel.size // pieces)
        for lo in range(0, sel.size, size):
            part = sel[lo : lo + size]
            pm = part % (P * M)  # index into (P, M)
            pts = pm // M
            u = None
            if u_coeffs is not None:
                uc = u_coeffs[pts]  # (n, 3, 3)
                cs = cos_sin[:, pm % M]  # (3, n)
                u = np.einsum("nic,cn->ni", uc, cs)
            qp = flat_q[2 * (part // (P * M)), :, pm]  # (n, 6) the no-flip solution of the arm
            arm_k[part] = kappa_of(kp, qp, p_tcp[pts], tool_z[pts], u, timing)
    return BlockResult(q=q, reason=reason, arm_kappa=arm_k.reshape(4, P, M))


def jacobian_a1_frame(kp: KernelParams, q: F64, p_tcp: F64) -> tuple[list[Vector], list[Vector], F64, F64]:
    """The tcp Jacobian in the frame that turns with A1 (``fk_fast.a1_frame_jacobian``) for ``q (n, 6)``
    controller values and the tool tip ``p_tcp (n, 3)`` in base: (linear columns, angular columns)
    in OPW joint sense, and (sin, cos) of A1's OPW angle for turning other base vectors into that
    frame."""
    t = q * kp.signs.astype(q.dtype) + kp.offsets.astype(q.dtype)  # OPW angles (n, 6), q's dtype
    sines = OPWSines.of(t)
    lin, ang = a1_frame_jacobian(kp.geo, sines, (p_tcp[:, 0], p_tcp[:, 1], p_tcp[:, 2]))
    return lin, ang, sines.s1, sines.c1


def kappa_of(
    kp: KernelParams,
    q: F64,
    p_tcp: F64,
    tool_z: F64 | None = None,
    u: F64 | None = None,
    timing: dict[str, float] | None = None,
) -> F64:
    """Stiffness index ``(n,)`` N/µm at configurations ``q (n, 6)`` with tool tips ``p_tcp (n, 3)``,
    tool z axes ``tool_z (n, 3)`` (xiong, axial) and the index's vector ``u (n, 3)`` in base (the
    direction of the directional indices, the force in N of ``force``)."""
    t0 = time.perf_counter()
    lin, ang, s1, co1 = jacobian_a1_frame(kp, q, p_tcp)
    t0 = _tick(timing, "jacobian", t0)
    try:
        return index_a1(kp.index, kp.k_theta, kp.rho, lin, ang, s1, co1, tool_z, u)
    finally:
        _tick(timing, "index", t0)


def _tick(timing: dict[str, float] | None, stage: str, t0: float) -> float:
    t1 = time.perf_counter()
    if timing is not None:
        timing[stage] = timing.get(stage, 0.0) + (t1 - t0)
    return t1


def _outside_limits(kp: KernelParams, i: int, c: F64) -> NDArray[np.bool_]:
    """Joint i's values ``c`` outside [lo, hi] (its limits less the margin); for a wide joint: with
    no whole-turn twin inside (the largest twin up to hi is below lo). NaN is never outside."""
    with np.errstate(invalid="ignore"):
        if not kp.wide[i]:
            return np.asarray((c < kp.lo[i]) | (c > kp.hi[i]))
        return np.asarray(c + TWO_PI * np.floor((kp.hi[i] - c) * (1.0 / TWO_PI)) < kp.lo[i])


def first_failing_joint(kp: KernelParams, q: F64) -> NDArray[np.int64]:
    """``q (..., 6)`` representatives -> index of the first joint outside its limits (with margin),
    −1 if none (for the error messages)."""
    bad = np.stack([_outside_limits(kp, i, q[..., i]) for i in range(6)], axis=-1)
    return np.where(bad.any(axis=-1), np.argmax(bad, axis=-1), -1)


__all__ = [
    "BlockResult",
    "KernelParams",
    "evaluate_block",
    "first_failing_joint",
    "ik_block",
    "jacobian_a1_frame",
    "kappa_of",
    "lambda_max_ritz",
    "linear_pose_coeffs",
    "tool_vector_coeffs",
]
