"""Shared test helpers: the robots and cells the tests build in code, in one place.

pytest loads this module before the tests; a test module imports what it needs by name
(``from conftest import make_cell``). The other helper modules (not collected, no tests of their
own) build synthetic plans on top of these: ``emit_plans`` (a consistent plan for the emitter and
CLI tests) and ``map_plans`` (a plan with a known γ map for the report and plot tests).

``make_cell`` is the one cell builder: by default the built-in KR 500 R2800-2 with the 90° bracket
spindle (``spindle``) and the part 1.6 m in front of the robot; every field of ``Cell`` can be
overridden. ``make_robot`` is a KR 500-like arm with numbers of our own (for tests that must not
depend on the shipped robot data), ``shipped_cell`` the default cell a user gets. The tests keep
the distance fields they build in a session folder of their own (``POSTPROC_CACHE_DIR``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from postproc.robot.cell import default_cell_path, load_cell
from postproc.robot.library import load_robot
from postproc.robot.model import Cell, OPWParameters, Robot

#: the smallest cell file of the built-in KR 500 (robot, spindle on its bracket, part 1.6 m in front),
#: for the tests that write a cell file and add or change keys in it
CELL_TOML = """\
robot = "kr500_r2800_2"
[tool]
xyz_mm = [250.0, 0.0, 200.0]
abc_deg = [0.0, 90.0, 0.0]
[workpiece]
xyz_mm = [1600.0, -100.0, 300.0]
abc_deg = [0.0, 0.0, 0.0]
"""


@pytest.fixture(autouse=True, scope="session")
def _field_cache_folder(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """The tests keep their distance fields in a folder of their own (not the user's cache)."""
    mp = pytest.MonkeyPatch()
    mp.setenv("POSTPROC_CACHE_DIR", str(tmp_path_factory.mktemp("postproc-cache")))
    yield
    mp.undo()


def spindle() -> np.ndarray:
    """``flange_T_tcp`` of a milling spindle on a 90° bracket: the tool axis (tcp z) along flange
    −x, perpendicular to A6, the tool tip 250 mm out and 120 mm along the flange normal."""
    ft = np.eye(4)
    ft[:3, :3] = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]
    ft[:3, 3] = [0.25, 0.0, 0.12]
    return ft


def rot(axis: str, angle: float) -> np.ndarray:
    """The 3×3 rotation about ``"x"``, ``"y"`` or ``"z"`` by ``angle`` rad."""
    c, s = np.cos(angle), np.sin(angle)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def make_robot(vendor: str = "kuka", name: str | None = None) -> Robot:
    """A KR 500-like arm (numbers of the order of the real one; ours, for tests), named
    ``test_<vendor>`` unless ``name`` says otherwise."""
    opw = OPWParameters(
        a1=0.5, a2=-0.055, b=0.0, c1=1.045, c2=1.3, c3=1.025, c4=0.29,
        offsets=np.array([0.0, -np.pi / 2, 0.0, 0.0, 0.0, 0.0]),
        sign_corrections=np.array([-1.0, 1.0, 1.0, -1.0, 1.0, -1.0]),
    )
    return Robot(
        name=name or f"test_{vendor}", vendor=vendor, opw=opw,
        q_min=np.deg2rad([-185, -130, -100, -350, -120, -350]),
        q_max=np.deg2rad([185, 20, 144, 350, 120, 350]),
        qd_max=np.deg2rad([75, 75, 70, 75, 70, 110]),
        stiffness=np.array([2.3e6, 8.6e6, 2.8e6, 3.0e6, 0.2e6, 0.9e6]),
        stiffness_source="test data", stiffness_estimate=False, wide_joints=(3, 5),
    )


def make_cell(
    robot: Robot | str = "kr500_r2800_2",
    *,
    base_xyz: tuple[float, float, float] = (1.6, -0.3, 0.3),
    **fields: Any,
) -> Cell:
    """A cell for ``robot`` (a ``Robot`` or the name of a built-in one) with the ``spindle`` tool and
    the work object at ``base_xyz`` m in the robot base (no rotation); the joint stiffness is the
    robot's own (1e6 N·m/rad per joint if it has none), ``stiffness_source`` ``"test"``. ``fields``
    override any other field of ``Cell`` (``flange_T_tcp``, ``constraints``, ``objective``, ...)."""
    r = load_robot(robot) if isinstance(robot, str) else robot
    base_T_wobj = np.eye(4)
    base_T_wobj[:3, 3] = base_xyz
    args: dict[str, Any] = dict(
        robot=r,
        flange_T_tcp=spindle(),
        base_T_wobj=base_T_wobj,
        stiffness=r.stiffness if r.stiffness is not None else np.full(6, 1e6),
        stiffness_source="test",
    )
    args.update(fields)
    return Cell(**args)


def shipped_cell(vendor: str = "kuka") -> Cell:
    """The shipped default cell of ``vendor``, as a user gets it (KR 500 with its electro-spindle)."""
    return load_cell(default_cell_path(vendor))
