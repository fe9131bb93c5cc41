"""κ and deflection at chosen poses, exactly (docs/method.md §4): the Jacobian of
``postproc.robot.kinematics`` and the LAPACK indices of ``stiffness``, for the plan and the
baselines (the kernel's float32 κ only ranks the candidates).

The per-point float64 work (poses, Jacobians, the 6 × 6 matrices of the indices) runs
``CHUNK`` points at a time, so its working memory does not grow with the path."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from postproc.optimise import stiffness as S
from postproc.optimise.problem import Problem
from postproc.robot import kinematics

F64 = NDArray[np.float64]
#: points per piece of the exact evaluation (about 3 kB each of float64 temporaries)
CHUNK = 1 << 15


def exact_kappa(
    problem: Problem, q: F64, T_tcp: F64, points: NDArray[np.int64] | None = None
) -> tuple[F64, F64]:
    """``q (K, 6)`` rad, ``T_tcp (K, 4, 4)`` base_T_tcp -> (κ (K,) N/µm, deflection (K,) m);
    ``points (K,)`` the CL points of the rows (default: the points 0..K-1), for the indices whose
    vector is per point."""
    k = q.shape[0]
    kap, defl = np.empty(k), np.empty(k)
    for lo in range(0, k, CHUNK):
        hi = min(k, lo + CHUNK)
        pts = np.arange(lo, hi) if points is None else points[lo:hi]
        kap[lo:hi], defl[lo:hi] = _exact(problem, q[lo:hi], T_tcp[lo:hi], pts)
    return kap, defl


def exact_at(problem: Problem, q: F64, gamma: F64, points: NDArray[np.int64]) -> tuple[F64, F64]:
    """``exact_kappa`` of the poses at γ ``gamma (K,)`` rad of the CL points ``points (K,)`` with
    the joint values ``q (K, 6)``, the tool frames built a piece at a time (``Problem.poses_at``)."""
    k = q.shape[0]
    kap, defl = np.empty(k), np.empty(k)
    for lo in range(0, k, CHUNK):
        hi = min(k, lo + CHUNK)
        T, _ = problem.poses_at(gamma[lo:hi], points=points[lo:hi])
        kap[lo:hi], defl[lo:hi] = _exact(problem, q[lo:hi], T, points[lo:hi])
    return kap, defl


def _exact(problem: Problem, q: F64, T_tcp: F64, points: NDArray[np.int64]) -> tuple[F64, F64]:
    cell = problem.cell
    J = kinematics.jacobian(cell.robot, q, cell.flange_T_tcp)
    u = None
    if problem.u is not None:
        # the index vector at the chosen γ: R0 coefficients again
        R = T_tcp[:, :3, :3]
        if problem.index in ("feed", "normal"):
            u = problem.u[points, :, 0]
        elif problem.index == "direction":
            d = np.asarray(cell.stiffness_index.direction, dtype=float)
            u = R @ (d / np.linalg.norm(d))
    force = cell.stiffness_index.force
    kap = S.stiffness_index(
        problem.index,
        J,
        cell.stiffness,
        tool_R=T_tcp[:, :3, :3],
        u_base=u,
        rho=problem.kp.rho,
        force_tool=None if force is None else np.asarray(force, dtype=float),
    )
    defl = S.deflection(J, cell.stiffness, cell.stiffness_index.nominal_force)
    return kap, defl
