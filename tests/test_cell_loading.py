"""Cell files: every key validated with file/key/what-was-expected messages, sample cells usable."""

from __future__ import annotations

import dataclasses
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
from conftest import CELL_TOML as BASE

from postproc.errors import CellError, PostprocWarning
from postproc.robot import reach
from postproc.robot.cell import abc_to_matrix, default_cell_path, load_cell, quaternion_to_matrix, with_robot
from postproc.robot.library import builtin_path, load_robot


def write(tmp_path: Path, text: str, name: str = "cell.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def error_of(path: Path) -> str:
    with pytest.raises(CellError) as info:
        load_cell(path)
    return str(info.value)


def test_sample_kuka_cell_loads_without_warnings() -> None:
    path = default_cell_path("kuka")
    assert path.name == "kr500_spindle.toml"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cell = load_cell(path)
    assert cell.robot.name == "KUKA KR 500 R2800-2"
    assert np.allclose(cell.flange_T_tcp[:3, 3], [0.25, 0.0, 0.2])
    assert np.allclose(cell.flange_T_tcp[:3, 2], [1.0, 0.0, 0.0])  # tool axis = flange x, ⟂ A6
    assert np.allclose(cell.base_T_wobj[:3, 3], [1.6, -0.1, 0.3])
    assert np.array_equal(cell.stiffness, [2.3e6, 8.6e6, 2.8e6, 3.0e6, 0.2e6, 0.9e6])
    assert not cell.stiffness_override
    assert cell.gamma_step == pytest.approx(np.deg2rad(1.0))
    assert cell.constraints.theta5_min == pytest.approx(np.deg2rad(10.0))
    assert cell.constraints.shoulder_min == pytest.approx(0.15)
    assert cell.tool_mass_kg == 62.0  # spindle with bracket, for $LOAD / loaddata
    assert np.allclose(cell.tool_cog, [0.11, 0.0, 0.15])


def test_sample_abb_cell_warns_that_its_stiffness_is_an_estimate_and_its_geometry_unverified() -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PostprocWarning)
        cell = load_cell(default_cell_path("abb"))
    messages = [str(w.message) for w in caught]
    assert len(messages) == 2
    assert "joint stiffness of ABB IRB 6640-235/2.55 is an estimate" in messages[0]
    assert "the geometry of ABB IRB 6640-235/2.55 is not verified" in messages[1]
    assert "check the programmed axis values against the robot before cutting" in messages[1]
    assert cell.robot.vendor == "abb"
    # The quaternion in the ABB cell is the same 90° turn about y as abc [0, 90, 0].
    assert np.allclose(cell.flange_T_tcp[:3, :3], abc_to_matrix(0.0, 90.0, 0.0), atol=1e-12)


def test_a_verified_robot_and_a_user_urdf_do_not_warn_about_their_geometry(tmp_path: Path) -> None:
    from postproc.robot.cell import with_robot
    from postproc.robot.library import load_robot
    from postproc.robot.urdf_export import urdf_text
    from postproc.robot.urdf_import import load_urdf_robot

    with warnings.catch_warnings():
        warnings.simplefilter("error", PostprocWarning)
        cell = load_cell(default_cell_path("kuka"))  # KR 500: verified data, measured stiffness
        path = tmp_path / "mine.urdf"
        path.write_text(urdf_text(load_robot("irb6640_235"), "mine"), encoding="utf-8")
        # a URDF robot needs the cell's own joint stiffness; the URDF is the user's own source (the
        # shipped cell's home and tool-change axes are the KR 500's: not this robot's, left out)
        clearance = dataclasses.replace(cell.clearance, home=None, tool_change=None)
        mine = with_robot(
            dataclasses.replace(cell, stiffness_override=True, clearance=clearance), load_urdf_robot(path)
        )
    assert mine.robot.name == "mine" and not mine.robot.verified


@pytest.mark.parametrize("vendor", ["kuka", "abb"])
def test_sample_cells_reach_the_sample_boxes_with_margin_and_choice(vendor: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PostprocWarning)
        cell = load_cell(default_cell_path(vendor))
    gammas = np.deg2rad(np.arange(-180.0, 180.0, 5.0))
    boxes = [
        ((0, 0, 0), (300, 200, 80), 45.0),
        ((0, 0, -20), (250, 150, 60), 45.0),
        ((0, 0, 0), (200, 150, 100), 35.0),
    ]
    for lo, hi, tilt in boxes:
        points, axes = reach.box_samples(lo, hi, tilt, n_per_axis=3, n_azimuth=8)
        cover = reach.gamma_coverage(cell, points, axes, gammas).mean(axis=1)
        assert cover.min() >= 0.45, (lo, hi, tilt, cover.min())  # every pose: half the γ circle
        assert cover.mean() >= 0.65
        assert cover.mean() < 0.95  # the limits matter: γ is a real choice, not a free one


def test_kuka_abc_is_intrinsic_z_y_x() -> None:
    def rot(axis: int, deg: float) -> np.ndarray:
        c, s = np.cos(np.deg2rad(deg)), np.sin(np.deg2rad(deg))
        R = np.eye(3)
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
        return R

    expected = rot(2, 30.0) @ rot(1, -20.0) @ rot(0, 110.0)
    assert np.allclose(abc_to_matrix(30.0, -20.0, 110.0), expected)
    # quaternion [w, x, y, z] of 90° about z
    assert np.allclose(quaternion_to_matrix(np.array([np.sqrt(0.5), 0, 0, np.sqrt(0.5)])), rot(2, 90.0))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (BASE.replace("[250.0, 0.0, 200.0]", "[250.0, 0.0]"), "tool.xyz_mm: expected 3 numbers, got 2"),
        (
            BASE.replace("[250.0, 0.0, 200.0]", '[250.0, "a", 1]'),
            "tool.xyz_mm: expected 3 numbers, item 2 is 'a'",
        ),
        (BASE + "spindle = 3\n", "workpiece.spindle: unknown key"),
        ("colour = 1\n" + BASE, "colour: unknown key"),
        (
            BASE.replace("[tool]", "[tool]\nquaternion = [1.0, 0.0, 0.0, 0.0]"),
            "tool: give exactly one of abc_deg or quaternion (both given)",
        ),
        (
            BASE.replace("abc_deg = [0.0, 90.0, 0.0]", "quaternion = [1.0, 0.5, 0.0, 0.0]"),
            "tool.quaternion: expected a unit quaternion",
        ),
        (BASE.replace('"kr500_r2800_2"', '"kr1000"'), "robot: unknown robot 'kr1000'"),
        (BASE.replace('"kr500_r2800_2"', '"missing.toml"'), "robot: robot file"),
        (BASE + '[stiffness]\nindex = "stiffest"\n', "stiffness.index: expected one of xiong, tcp, guo"),
        (BASE + '[stiffness]\nindex = "direction"\n', "stiffness.direction: required for index 'direction'"),
        (BASE + '[stiffness]\nindex = "force"\n', "stiffness.force_n: required for index 'force'"),
        (BASE + "[stiffness]\nrho_mm = 0\n", "stiffness.rho_mm: expected a number in (0, 2000], got 0"),
        (
            BASE + "[optimiser]\ngamma_step_deg = 0.7\n",
            "optimiser.gamma_step_deg: expected a step that divides 360",
        ),
        (
            BASE + '[optimiser]\nobjective = "max"\n',
            "optimiser.objective: expected one of sum, maxmin, got 'max'",
        ),
        (
            BASE + "[constraints]\ntheta5_min_deg = -1\n",
            "constraints.theta5_min_deg: expected a number in [0, 90), got -1",
        ),
        (
            BASE + '[constraints]\nallow_branch_change = "yes"\n',
            "constraints.allow_branch_change: expected true or false",
        ),
        (
            BASE + "[constraints]\njoint_speed_fraction = 1.5\n",
            "constraints.joint_speed_fraction: expected a number in (0, 1]",
        ),
        (
            BASE + "[joint_stiffness]\nk_nm_per_rad = [1, 2, 3]\n",
            "joint_stiffness.k_nm_per_rad: expected 6 numbers, got 3",
        ),
        (
            BASE + "[joint_stiffness]\nk_nm_per_rad = [1e6, 2e6, 3e6, 4e6, 5e6, -6]\n",
            "joint_stiffness.k_nm_per_rad: expected numbers in [1000, 1e+10], item 6 is -6",
        ),
        (
            BASE + "[motion]\nptp_velocity_percent = 150\n",
            "motion.ptp_velocity_percent: expected a number in (0, 100]",
        ),
        (
            BASE.replace("[tool]", "[tool]\nnumber = 17"),
            "tool.number: expected an integer in [1, 16], got 17",
        ),
        (BASE.replace("[tool]", '[tool]\nname = "my tool"'), "tool.name: expected a controller identifier"),
        (
            BASE.replace("[workpiece]\n", "[workpiece]\nbase_number = 1.5\n"),
            "workpiece.base_number: expected an integer",
        ),
        (BASE.split("[workpiece]")[0], "workpiece: missing"),
        ("tool = 3\n" + BASE.split("[tool]")[0], "tool: expected a table [tool], got 3"),
        (BASE.replace("xyz_mm = [1600.0, -100.0, 300.0]\n", ""), "workpiece.xyz_mm: missing"),
        (BASE + "[constraints\n", "not valid TOML"),
        (
            BASE.replace("[tool]", "[tool]\nmass_kg = -3"),
            "tool.mass_kg: expected a number in [0, 10000], got -3",
        ),
        (
            BASE.replace("[tool]", "[tool]\ncog_mm = [0, 0, 100]"),
            "tool.mass_kg: missing: a centre of gravity needs",
        ),
        (BASE + "[robot_base]\nabc_deg = [0, 0, 0]\n", "robot_base.xyz_mm: missing"),
        (BASE + "[robot_base]\nxyz_mm = [0, 0, 500]\n", "robot_base: give exactly one of abc_deg or"),
        (BASE + "[robot_base]\nxyz = [0, 0, 500]\n", "robot_base.xyz: unknown key"),
    ],
)
def test_invalid_cell_files_name_file_key_and_expectation(tmp_path: Path, text: str, message: str) -> None:
    path = write(tmp_path, text)
    got = error_of(path)
    assert got.startswith(f"{path}: ")
    assert message in got


def test_cell_error_reads_like_the_brief_example(tmp_path: Path) -> None:
    path = write(tmp_path, BASE.replace("[250.0, 0.0, 200.0]", "[250.0, 0.0]"))
    assert error_of(path) == f"{path}: tool.xyz_mm: expected 3 numbers, got 2"


def test_overrides_reach_the_cell(tmp_path: Path) -> None:
    text = BASE.replace("[tool]", "[tool]\nmass_kg = 62.0\ncog_mm = [110.0, 0.0, 150.0]") + (
        '[joint_stiffness]\nk_nm_per_rad = [1e6, 2e6, 3e6, 4e6, 5e5, 6e5]\nsource = "bench test"\n'
        "[constraints]\nlimit_margin_deg = 5\ntheta5_min_deg = 15\nshoulder_min_mm = 300\n"
        "elbow_min_deg = 6\ndgamma_max_deg = 2\njoint_speed_fraction = 0.5\nallow_branch_change = true\n"
        '[stiffness]\nindex = "direction"\ndirection = [0, 0, 2]\nrho_mm = 50\nnominal_force_n = 800\n'
        '[optimiser]\nobjective = "maxmin"\ngamma_step_deg = 0.5\n'
        "[motion]\nrapid_speed_mm_s = 250\nptp_velocity_percent = 10\napproximation_mm = 2\n"
    )
    cell = load_cell(write(tmp_path, text))
    assert cell.stiffness_override and cell.stiffness_source == "bench test"
    assert np.array_equal(cell.stiffness, [1e6, 2e6, 3e6, 4e6, 5e5, 6e5])
    c = cell.constraints
    assert (c.limit_margin, c.theta5_min, c.elbow_min, c.dgamma_max) == pytest.approx(
        tuple(np.deg2rad([5.0, 15.0, 6.0, 2.0]))
    )
    assert (c.shoulder_min, c.joint_speed_fraction, c.allow_branch_change) == (0.3, 0.5, True)
    idx = cell.stiffness_index
    assert idx.index == "direction" and idx.direction is not None
    assert (
        np.allclose(idx.direction, [0, 0, 1]) and idx.rho == pytest.approx(0.05) and idx.nominal_force == 800
    )
    assert cell.objective == "maxmin" and cell.gamma_step == pytest.approx(np.deg2rad(0.5))
    assert (cell.rapid_speed, cell.ptp_velocity_percent, cell.approximation_mm) == (0.25, 10.0, 2.0)
    assert cell.tool_mass_kg == 62.0 and cell.tool_cog == pytest.approx((0.11, 0.0, 0.15))


def test_robot_base_in_the_world_defaults_to_the_origin_and_is_read_like_any_frame(tmp_path: Path) -> None:
    assert np.array_equal(load_cell(write(tmp_path, BASE)).world_T_base, np.eye(4))
    riser = "[robot_base]\nxyz_mm = [1000, -250, 600]\nabc_deg = [90, 0, 0]\n"
    cell = load_cell(write(tmp_path, BASE + riser))
    assert np.allclose(cell.world_T_base[:3, 3], [1.0, -0.25, 0.6])
    assert np.allclose(cell.world_T_base[:3, :3], abc_to_matrix(90.0, 0.0, 0.0))
    assert np.array_equal(cell.base_T_wobj, load_cell(write(tmp_path, BASE)).base_T_wobj)  # part: unchanged


def test_tool_axis_collinear_with_a6_warns(tmp_path: Path) -> None:
    text = BASE.replace("[250.0, 0.0, 200.0]", "[0.0, 0.0, 300.0]").replace(
        "[0.0, 90.0, 0.0]", "[30.0, 0.0, 0.0]"
    )
    with pytest.warns(PostprocWarning, match="collinear with A6"):
        load_cell(write(tmp_path, text))


def test_tool_axis_parallel_but_offset_from_a6_does_not_warn(tmp_path: Path) -> None:
    text = BASE.replace("[250.0, 0.0, 200.0]", "[0.0, 150.0, 300.0]").replace(
        "[0.0, 90.0, 0.0]", "[0.0, 0.0, 0.0]"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_cell(write(tmp_path, text))


def test_robot_data_file_relative_to_the_cell_file(tmp_path: Path) -> None:
    (tmp_path / "robots").mkdir()
    shutil.copy(builtin_path("kr240_r2900_2"), tmp_path / "robots" / "my_kr240.toml")
    text = BASE.replace('"kr500_r2800_2"', '"robots/my_kr240.toml"')
    with pytest.warns(PostprocWarning, match="estimate"):
        cell = load_cell(write(tmp_path, text))
    assert cell.robot.name == "KUKA KR 240 R2900-2"


def test_urdf_robot_needs_stiffness_from_the_cell(tmp_path: Path) -> None:
    urdf = load_robot("kr500_r2800_2").urdf
    assert urdf is not None
    shutil.copy(urdf, tmp_path / "arm.urdf")
    text = BASE.replace('"kr500_r2800_2"', '"arm.urdf"')
    got = error_of(write(tmp_path, text))
    assert "joint_stiffness.k_nm_per_rad: robot 'arm' has no joint stiffness data" in got
    cell = load_cell(
        write(tmp_path, text + "[joint_stiffness]\nk_nm_per_rad = [1e6, 1e6, 1e6, 1e6, 1e6, 1e6]\n")
    )
    assert cell.robot.vendor == "generic" and cell.stiffness_override


def test_with_robot_keeps_an_override_and_refuses_a_urdf_without_one(tmp_path: Path) -> None:
    cell = load_cell(default_cell_path("kuka"))
    urdf_robot = load_robot(load_robot("kr240_r2900_2").urdf)  # type: ignore[arg-type]
    with pytest.raises(CellError, match="no joint stiffness data"):
        with_robot(cell, urdf_robot)
    with pytest.warns(PostprocWarning, match="estimate"):
        other = with_robot(cell, load_robot("kr240_r2900_2"))
    assert other.stiffness_source.startswith("estimate")
    text = BASE + "[joint_stiffness]\nk_nm_per_rad = [1e6, 1e6, 1e6, 1e6, 1e6, 1e6]\n"
    overridden = with_robot(load_cell(write(tmp_path, text)), urdf_robot)
    assert np.array_equal(overridden.stiffness, np.full(6, 1e6))


def test_default_cell_for_an_unknown_vendor_is_refused() -> None:
    with pytest.raises(CellError, match="no default cell for vendor 'fanuc'"):
        default_cell_path("fanuc")


ROOT_CELLS = Path(__file__).resolve().parents[1] / "samples" / "cells"


def test_clearance_home_and_tool_change_are_read_and_validated(tmp_path: Path) -> None:
    import math

    from postproc.errors import CellError
    from postproc.robot.cell import load_cell as load

    base = (ROOT_CELLS / "kr500_spindle.toml").read_text()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cell = load(ROOT_CELLS / "kr500_spindle.toml")
    c = cell.clearance
    assert c.margin == 0.02 and math.isclose(c.path_tolerance, 1e-4) and c.spindle_radius == 0.06
    assert c.home is not None and c.tool_change is not None and c.plane_z is None
    bad = {
        "[clearance]\nplane_z_mm = 100.0\nbox_min_mm = [0, 0, 0]\nbox_max_mm = [1, 1, 1]\n": "not both",
        "[clearance]\nbox_min_mm = [0, 0, 0]\n": "clearance.box_max_mm: missing",
        "[clearance]\nbox_min_mm = [0, 0, 5]\nbox_max_mm = [1, 1, 1]\n": "above box_min_mm in z",
        "[clearance]\npath_tolerance_mm = 0\n": "clearance.path_tolerance_mm: expected a number in (0, 10]",
        "[clearance]\nspindle_radius_mm = 50\n": "a spindle radius needs the body's axis",
        "[clearance]\nretract_mm = 100\nretract_max_mm = 50\n": "expected at least retract_mm",
        "[clearance]\nwhatever = 1\n": "clearance.whatever: unknown key",
        "[home]\naxes_deg = [0, 0, 0, 0, 0]\n": "home.axes_deg: expected 6 numbers, got 5",
        "[home]\naxes_deg = [0, 90, 0, 0, 0, 0]\n": "axis A2 = 90° is outside its range",
        "[tool_change]\n": "",
    }
    for extra, message in bad.items():
        # the shipped cell without its clearance tables (they come last), and the table under test
        text = base.split("\n[clearance]")[0] + "\n" + extra
        f = tmp_path / "c.toml"
        f.write_text(text)
        if not message:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                assert load(f).clearance.tool_change is None  # an empty table gives nothing
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                load(f)
        except CellError as err:
            assert message in str(err), (extra, str(err))
        else:
            raise AssertionError(f"accepted: {extra!r}")


def test_another_robot_keeps_home_and_tool_change_only_where_it_can_take_them() -> None:
    from postproc.robot.cell import with_robot
    from postproc.robot.library import load_robot

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PostprocWarning)
        cell = load_cell(default_cell_path("kuka"))
        same_family = with_robot(cell, load_robot("kr240_r2900_2"))  # A2 -90° is in its range too
    assert same_family.clearance.home is not None and same_family.clearance.tool_change is not None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        other = with_robot(cell, load_robot("irb6640_235"))  # axis 2 = -90° is not
    assert other.clearance.home is None and other.clearance.tool_change is None
    assert any("[home] and [tool_change] axis values are outside" in str(w.message) for w in caught)
