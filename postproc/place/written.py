"""A placement as the cell file writes it: ``[workpiece] xyz_mm`` to 0.01 mm and ``abc_deg`` to
0.0001° (or a unit ``quaternion`` to 1e-10), and back. The final full runs use the placement read
back from these rounded numbers, so what is checked is exactly what the file says."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from postproc.emit.rotations import kuka_abc, quaternion
from postproc.robot.cell_values import abc_to_matrix, quaternion_to_matrix

F64 = NDArray[np.float64]
MM_DECIMALS = 2
DEG_DECIMALS = 4
QUAT_DECIMALS = 10


@dataclass(frozen=True)
class Written:
    """``xyz_mm (3,)``, and either ``abc_deg (3,)`` or ``quaternion (4,)`` [w, x, y, z]."""

    xyz_mm: tuple[float, float, float]
    abc_deg: tuple[float, float, float] | None = None
    quaternion: tuple[float, float, float, float] | None = None

    def pose(self) -> F64:
        """``base_T_wobj (4, 4)`` m as the cell loader reads these numbers."""
        T = np.eye(4)
        T[:3, 3] = np.asarray(self.xyz_mm) / 1000.0
        if self.quaternion is not None:
            T[:3, :3] = quaternion_to_matrix(np.asarray(self.quaternion))
        else:
            assert self.abc_deg is not None
            T[:3, :3] = abc_to_matrix(*self.abc_deg)
        return T

    def text(self) -> str:
        """``xyz 1712.30 -88.00 300.00 mm, abc 90.0000 0.0000 0.0000°`` for messages."""
        xyz = " ".join(f"{v:.{MM_DECIMALS}f}" for v in self.xyz_mm)
        if self.quaternion is not None:
            return f"xyz {xyz} mm, quaternion " + " ".join(f"{v:.6f}" for v in self.quaternion)
        assert self.abc_deg is not None
        return f"xyz {xyz} mm, abc " + " ".join(f"{v:.{DEG_DECIMALS}f}" for v in self.abc_deg) + "°"


def _r(x: float, d: int) -> float:
    v = round(float(x), d)
    return 0.0 if v == 0 else v  # no "-0.0" in the file


def written(T: F64, use_quaternion: bool = False) -> Written:
    """The rounded numbers of ``base_T_wobj (4, 4)``."""
    xyz = tuple(_r(v * 1000.0, MM_DECIMALS) for v in T[:3, 3])
    if use_quaternion:
        q = np.asarray(quaternion(T[:3, :3]), dtype=float)
        q = np.asarray(np.round(q / np.linalg.norm(q), QUAT_DECIMALS), dtype=float)
        return Written(xyz_mm=xyz, quaternion=tuple(_r(v, QUAT_DECIMALS) for v in q))  # type: ignore[arg-type]
    abc = np.rad2deg(kuka_abc(T[:3, :3]))
    return Written(xyz_mm=xyz, abc_deg=tuple(_r(v, DEG_DECIMALS) for v in abc))  # type: ignore[arg-type]
