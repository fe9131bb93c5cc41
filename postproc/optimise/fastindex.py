"""The stiffness indices of the fused kernel, on batches of feasible candidates, from the Jacobian in
the frame that turns with A1 (``postproc.robot.fk_fast.a1_frame_jacobian``; every index is invariant
to a rotation of the base frame, ``tests/test_stiffness_indices.py``).  ``λ_max`` of the 6×6 xiong
matrix comes from a Rayleigh–Ritz step on its dominant translational subspace (``lambda_max_ritz``).
Tested against the LAPACK reference indices of ``postproc.optimise.stiffness`` in
``tests/test_optimise_kernel.py``.  All arrays are ``(n,)`` per matrix entry (batch last,
elementwise numpy).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from postproc.optimise.stiffness import DIRECTIONAL, PER_MICRON
from postproc.robot.fk_fast import Vector

F64 = NDArray[np.float64]


def lambda_max_ritz(C: list[list[F64]]) -> F64:
    """Largest eigenvalue of the xiong matrix ``C̃ = M^½ C M^½`` (6×6, nested lists of ``(n,)``
    arrays, symmetric) by Rayleigh–Ritz on the subspace ``C̃^1.5·[e1 e2 e3]``: the largest
    eigenvalue of the 3×3 pencil ``(C̃⁴, C̃³)`` restricted to the translational coordinates.

    Why this is accurate: C̃'s three largest eigenvalues are the translational ones; the fourth is
    below 2.5 % of the first on random in-limit poses of the built-in robots (rotations enter only
    through ρ²/2).  The powers of C̃ turn the translational start subspace into the top eigenspace
    up to (λ4/λ3)^1.5, and the Ritz value's error is quadratic in that angle: < 1e-6 relative
    against LAPACK in ``tests/test_optimise_kernel.py`` (2.4e-7 worst on 7 000 random in-limit
    KR 500 poses; a lower bound of λ_max, so κ is over-estimated by at most that).  One 6×6·6×3
    product and two 3×3 Gram matrices after C̃: about 40 % of a general 6×6 eigenvalue's work.
    The plan's reported κ is recomputed with LAPACK (``stiffness``).
    """
    A = C  # no normalisation: callers pass matrices with entries near 1 (see ``index_a1``)

    def col_mul(Vm: list[list[F64]]) -> list[list[F64]]:
        out = []
        for r in range(6):
            row = []
            for c in range(3):
                v = A[r][0] * Vm[0][c]
                for s in range(1, 6):
                    v = v + A[r][s] * Vm[s][c]
                row.append(v)
            out.append(row)
        return out

    V = [[A[r][c] for c in range(3)] for r in range(6)]  # A [:, 0:3]
    W = col_mul(V)  # A² [:, 0:3]

    def gram(U: list[list[F64]], V: list[list[F64]], a: int, b: int) -> F64:
        v = U[0][a] * V[0][b]
        for r in range(1, 6):
            v = v + U[r][a] * V[r][b]
        return v

    # pencil (A⁴, A³) on span(e1, e2, e3): the Ritz values of A on span(A^1.5 [e1 e2 e3])
    h00, h01, h02 = gram(V, W, 0, 0), gram(V, W, 0, 1), gram(V, W, 0, 2)
    h11, h12, h22 = gram(V, W, 1, 1), gram(V, W, 1, 2), gram(V, W, 2, 2)
    k00, k01, k02 = gram(W, W, 0, 0), gram(W, W, 0, 1), gram(W, W, 0, 2)
    k11, k12, k22 = gram(W, W, 1, 1), gram(W, W, 1, 2), gram(W, W, 2, 2)
    K = [[k00, k01, k02], [k01, k11, k12], [k02, k12, k22]]
    # Cholesky H = L Lᵀ; S = L⁻¹ K L⁻ᵀ (K symmetric in exact arithmetic: symmetrise)
    l00 = np.sqrt(h00)
    l10 = h01 / l00
    l20 = h02 / l00
    l11 = np.sqrt(h11 - l10 * l10)
    l21 = (h12 - l20 * l10) / l11
    l22 = np.sqrt(h22 - l20 * l20 - l21 * l21)

    def lsolve(v0: F64, v1: F64, v2: F64) -> tuple[F64, F64, F64]:
        x0 = v0 / l00
        x1 = (v1 - l10 * x0) / l11
        x2 = (v2 - l20 * x0 - l21 * x1) / l22
        return x0, x1, x2

    X = [lsolve(K[0][b], K[1][b], K[2][b]) for b in range(3)]  # X[b] = column b of L⁻¹K
    Xr = [[X[b][a] for b in range(3)] for a in range(3)]  # rows of L⁻¹K
    S = [lsolve(*Xr[a]) for a in range(3)]  # S[a] = row a of (L⁻¹K)L⁻ᵀ
    lam = _lambda_max_sym3(
        S[0][0],
        0.5 * (S[0][1] + S[1][0]),
        0.5 * (S[0][2] + S[2][0]),
        S[1][1],
        0.5 * (S[1][2] + S[2][1]),
        S[2][2],
    )
    return lam


def _lambda_max_sym3(a00: F64, a01: F64, a02: F64, a11: F64, a12: F64, a22: F64) -> F64:
    """Largest eigenvalue of symmetric 3×3 matrices (closed form, trigonometric)."""
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1
    p = np.sqrt(p2 / 6.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)
        r = np.where(p > 0, det / (2.0 * p**3), 0.0)
    phi = np.arccos(np.clip(r, -1.0, 1.0)) / 3.0
    return q + 2.0 * p * np.cos(phi)


def rot_a1(s1: F64, co1: F64, v: F64) -> Vector:
    """Base vectors ``v (n, 3)`` into the A1 frame (``s1, co1``: sin and cos of A1's OPW angle)."""
    return (co1 * v[:, 0] + s1 * v[:, 1], co1 * v[:, 1] - s1 * v[:, 0], v[:, 2])


def index_a1(
    idx: str,
    k_theta: F64,
    rho: float,
    lin: list[Vector],
    ang: list[Vector],
    s1: F64,
    co1: F64,
    tool_z: F64 | None,
    u: F64 | None,
) -> F64:
    """Stiffness index ``idx`` ``(n,)`` N/µm from the A1-frame Jacobian columns ``lin, ang`` (OPW
    joint sense: the signs cancel in every index) with ``k_theta (6,)`` N·m/rad, the xiong radius
    ``rho`` m, the tool z axes ``tool_z (n, 3)`` (xiong, axial) and the index's vector ``u (n, 3)``
    (direction, force), both in base; ``s1, co1`` turn them into the A1 frame."""
    w = [float(v) for v in 1.0 / np.sqrt(k_theta)]
    kth = [float(v) for v in k_theta]
    if idx == "xiong":
        assert tool_z is not None
        zx, zy, zz = rot_a1(s1, co1, tool_z)
        # B = M^½ J K^-½ / √3 with the weights scaled by 1e3 (so C̃' = B Bᵀ = 1e6·C̃/3, numbers
        # near 1): λ_max(C̃) = 3e-6·λ_max(C̃') and κ = 1e-6 / λ_max(C̃) = 1 / (3 λ_max(C̃')).
        # Structural zeros of the A1-frame Jacobian (A1 linear z, A2/A3 linear y) are None.
        rs = rho / math.sqrt(2.0)
        g = math.sqrt(2.0) - 1.0
        ws = [1e3 * v for v in w]
        cols: list[list[F64 | None]] = []
        u0 = (g * zz * zx, g * zz * zy, 1.0 + g * zz * zz)  # (I + g z zᵀ) e_z: A1 axis
        u1 = (g * zy * zx, 1.0 + g * zy * zy, g * zy * zz)  # (I + g z zᵀ) e_y: A2 and A3 axes
        for i in range(6):
            l = lin[i]
            wi, twi = ws[i], rs * ws[i]
            if i == 0:
                trans: list[F64 | None] = [wi * l[0], wi * l[1], None]
                rot: list[F64 | None] = [twi * u0[0], twi * u0[1], twi * u0[2]]
            elif i in (1, 2):
                trans = [wi * l[0], None, wi * l[2]]
                rot = [twi * u1[0], twi * u1[1], twi * u1[2]]
            else:
                a = ang[i]
                gza = g * (zx * a[0] + zy * a[1] + zz * a[2])
                trans = [wi * l[0], wi * l[1], wi * l[2]]
                rot = [twi * (a[0] + gza * zx), twi * (a[1] + gza * zy), twi * (a[2] + gza * zz)]
            cols.append(trans + rot)
        Ct: list[list[F64]] = [[u0[0]] * 6 for _ in range(6)]
        for r in range(6):
            for c in range(r, 6):
                v: F64 | None = None
                for col in cols:
                    x, y = col[r], col[c]
                    if x is None or y is None:
                        continue
                    v = x * y if v is None else v + x * y
                assert v is not None
                Ct[r][c] = v
                Ct[c][r] = v
        return 1.0 / (3.0 * lambda_max_ritz(Ct))
    if idx in ("tcp", "guo"):
        kinv = [1.0 / v for v in kth]
        C = {}
        for r, s in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
            v = lin[0][r] * lin[0][s] * kinv[0]
            for i in range(1, 6):
                v = v + lin[i][r] * lin[i][s] * kinv[i]
            C[r, s] = v
        if idx == "tcp":
            lam = _lambda_max_sym3(C[0, 0], C[0, 1], C[0, 2], C[1, 1], C[1, 2], C[2, 2])
            return PER_MICRON / lam
        det = (
            C[0, 0] * (C[1, 1] * C[2, 2] - C[1, 2] ** 2)
            - C[0, 1] * (C[0, 1] * C[2, 2] - C[1, 2] * C[0, 2])
            + C[0, 2] * (C[0, 1] * C[1, 2] - C[1, 1] * C[0, 2])
        )
        return PER_MICRON * det ** (-1.0 / 3.0)
    if idx in DIRECTIONAL or idx == "force":
        vec = tool_z if idx == "axial" else u
        assert vec is not None
        ux, uy, uz = rot_a1(s1, co1, vec)
        if idx == "force":
            vx = vy = vz = np.zeros_like(ux)
            for i in range(6):
                l = lin[i]
                t = (l[0] * ux + l[1] * uy + l[2] * uz) / kth[i]
                vx = vx + t * l[0]
                vy = vy + t * l[1]
                vz = vz + t * l[2]
            return PER_MICRON * np.sqrt((ux * ux + uy * uy + uz * uz) / (vx * vx + vy * vy + vz * vz))
        nrm2 = ux * ux + uy * uy + uz * uz
        acc = np.zeros_like(ux)
        for i in range(6):
            l = lin[i]
            t = l[0] * ux + l[1] * uy + l[2] * uz
            acc = acc + t * t / kth[i]
        return PER_MICRON * nrm2 / acc
    raise ValueError(f"unknown stiffness index {idx!r}")
