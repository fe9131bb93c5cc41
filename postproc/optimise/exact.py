"""κ and deflection at chosen poses, exactly (docs/method.md §4): the Jacobian of
``postproc.robot.kinematics`` and the LAPACK indices of ``stiffness``, for the plan and the
baselines (the kernel's float32 κ only ranks the candidates)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from postproc.optimise import stiffness as S
from postproc.optimise.problem import Problem
from postproc.robot import kinematics

F64 = NDArray[np.float64]


def exact_kappa(problem: Problem, q: F64, T_tcp: F64) -> tuple[F64, F64]:
    """``q (K, 6)`` rad, ``T_tcp (K, 4, 4)`` base_T_tcp -> (κ (K,) N/µm, deflection (K,) m)."""
    cell = problem.cell
    J = kinematics.jacobian(cell.robot, q, cell.flange_T_tcp)
    u = None
    if problem.u is not None:
        # the index vector at the chosen γ: R0 coefficients again
        R = T_tcp[:, :3, :3]
        if problem.index in ("feed", "normal"):
            u = problem.u[:, :, 0]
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
