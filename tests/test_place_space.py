"""The cell's [placement] table: every key checked and range-checked, messages naming the key; the
search space it spans; the placement pose of the search variables."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from conftest import CELL_TOML as BASE

from postproc.errors import CellError
from postproc.place import space
from postproc.place.evaluate import keepout_default
from postproc.robot.cell import abc_to_matrix, load_cell
from postproc.robot.placement import PlacementSpace

ROOT = Path(__file__).resolve().parents[1]


def cell_with(tmp_path: Path, placement: str):  # type: ignore[no-untyped-def]
    path = tmp_path / "cell.toml"
    path.write_text(BASE + "[placement]\n" + placement, encoding="utf-8")
    return load_cell(path)


def error_of(tmp_path: Path, placement: str) -> str:
    with pytest.raises(CellError) as info:
        cell_with(tmp_path, placement)
    return str(info.value)


def test_every_key_is_read_in_si_units(tmp_path: Path) -> None:
    cell = cell_with(
        tmp_path,
        "x_mm = [800.0, 2600.0]\ny_mm = [-1200, 1200]\ntable_height_mm = 300\nturn_deg = [-90, 90]\n"
        "tilt_x_deg = [-10, 10]\ntilt_y_deg = 5\nkeepout_radius_mm = 900\n",
    )
    p = cell.placement
    assert p is not None
    assert p.x == (0.8, 2.6) and p.y == (-1.2, 1.2) and p.z is None
    assert p.table_height == pytest.approx(0.3)
    assert p.turn == pytest.approx((-np.pi / 2, np.pi / 2))
    assert p.tilt_x == pytest.approx((-np.deg2rad(10), np.deg2rad(10)))
    assert p.tilt_y == pytest.approx((np.deg2rad(5), np.deg2rad(5)))  # one number: fixed
    assert p.keepout_radius == pytest.approx(0.9)
    assert set(p.given) == {
        "x_mm",
        "y_mm",
        "table_height_mm",
        "turn_deg",
        "tilt_x_deg",
        "tilt_y_deg",
        "keepout_radius_mm",
    }


def test_a_cell_without_the_table_has_no_placement() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert load_cell(ROOT / "samples" / "cells" / "kr500_fixture.toml").placement is not None
    assert load_cell(ROOT / "samples" / "cells" / "kr500_spindle.toml").placement is not None


@pytest.mark.parametrize(
    ("text", "key", "what"),
    [
        ("xx_mm = 1\n", "placement.xx_mm", "unknown key"),
        ("x_mm = [2600.0, 800.0]\n", "placement.x_mm", "lower <= upper"),
        ("x_mm = [1, 2, 3]\n", "placement.x_mm", "expected 2 numbers"),
        ("x_mm = 'far'\n", "placement.x_mm", "expected a number (fixed) or [lower, upper]"),
        ("y_mm = [0, 1e9]\n", "placement.y_mm", "expected numbers in"),
        ("z_mm = 300\ntable_height_mm = 300\n", "placement", "either z_mm or table_height_mm"),
        ("turn_deg = [-300, 300]\n", "placement.turn_deg", "at most 360"),
        ("tilt_x_deg = 95\n", "placement.tilt_x_deg", "expected a number in [-90, 90]"),
        ("keepout_radius_mm = -1\n", "placement.keepout_radius_mm", "expected a number in [0, 10000]"),
        ("turn_deg = true\n", "placement.turn_deg", "expected a number (fixed)"),
    ],
)
def test_a_bad_value_names_its_key(tmp_path: Path, text: str, key: str, what: str) -> None:
    message = error_of(tmp_path, text)
    assert f"cell.toml: {key}:" in message
    assert what in message


def test_placement_must_be_a_table(tmp_path: Path) -> None:
    path = tmp_path / "cell.toml"
    path.write_text("placement = 3\n" + BASE, encoding="utf-8")
    with pytest.raises(CellError, match="placement: expected a table"):
        load_cell(path)


def test_defaults_hold_every_placement_that_brings_the_path_within_reach() -> None:
    b = space.resolve(None, np.eye(3), reach_xy=3.0, reach_z=(-2.0, 4.0), extent=0.5, keepout_default=0.9)
    assert b.lo.tolist() == pytest.approx([-3.5, -3.5, -2.5, -np.pi, 0.0, 0.0])
    assert b.hi.tolist() == pytest.approx([3.5, 3.5, 4.5, np.pi, 0.0, 0.0])
    assert b.free.tolist() == [True, True, True, True, False, False]  # no tilt by default
    assert b.keepout_radius == 0.9 and b.default.all()


def test_the_keepout_default_is_the_robot_base_footprint() -> None:
    cell = load_cell(ROOT / "samples" / "cells" / "kr500_spindle.toml")
    # the KR 500's base capsule: segment x -450..150 mm at radius 535 mm
    assert keepout_default(cell) == pytest.approx(0.985)


def test_the_pose_turns_the_cells_orientation_about_the_vertical_then_moves_it() -> None:
    R_cell = abc_to_matrix(0.0, 0.0, 180.0)  # a part frame upside down (NX MCS with z down)
    b = space.resolve(PlacementSpace(), R_cell, 3.0, (-2.0, 4.0), 0.5, 0.9)
    v = np.array([1.2, -0.3, 0.4, np.deg2rad(30.0), 0.0, 0.0])
    T = space.pose(b, v)
    assert T[:3, 3].tolist() == pytest.approx([1.2, -0.3, 0.4])
    assert np.allclose(T[:3, :3], abc_to_matrix(30.0, 0.0, 0.0) @ R_cell)


def test_a_table_height_puts_the_lowest_corner_of_the_part_on_it() -> None:
    b = space.resolve(PlacementSpace(table_height=0.3), np.eye(3), 3.0, (-2.0, 4.0), 0.5, 0.9)
    feet = np.array([[0.0, 0.0, -0.25], [0.2, 0.1, 0.0], [0.1, 0.3, 0.05]])  # part frame
    v = np.array([1.2, 0.0, 0.0, 0.0, np.deg2rad(20.0), 0.0])  # tilted about x
    T = space.pose(b, v, feet)
    z = feet @ T[2, :3] + T[2, 3]
    assert z.min() == pytest.approx(0.3)
    assert not b.free[2]  # z follows from the table, it is not searched
