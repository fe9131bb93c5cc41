"""The records the templates see are typed and frozen; a target extends them without copying code."""

from __future__ import annotations

import dataclasses

import pytest

from postproc.emit.krl import KrlMotion
from postproc.emit.records import Motion, Unit, context, extend, make

BASE = {"n": 3, "line": 12, "kind": "feed", "op": 1, "segment": 1, "start": False, "last": False,
        "exact": False, "x": 0.1, "y": 0.2, "z": 0.3, "q": (0.0,) * 6, "gamma": 0.5, "dwell": 0.0,
        "note": "n=3 line=12 g=28.6 k=0.400"}


def test_make_builds_the_same_record_as_the_constructor() -> None:
    assert make(Motion, BASE) == Motion(**BASE)


def test_make_refuses_missing_and_unknown_fields() -> None:
    with pytest.raises(TypeError, match=r"Motion: missing fields \['x'\], unknown fields \['xx'\]"):
        make(Motion, {**{k: v for k, v in BASE.items() if k != "x"}, "xx": 1.0})


def test_records_are_frozen() -> None:
    m = make(Motion, BASE)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.x = 1.0  # type: ignore[misc]


def test_extend_keeps_the_base_fields_and_applies_the_defaults() -> None:
    m = extend(KrlMotion, make(Motion, BASE), a=0.1, b=0.2, c=0.3, spline="SPL", continues=True)
    assert isinstance(m, Motion) and (m.n, m.note, m.a, m.spline) == (3, BASE["note"], 0.1, "SPL")
    assert (m.point, m.status, m.turn_text) == ("", 0, "")  # the defaults of a path move
    assert m == KrlMotion(**BASE, a=0.1, b=0.2, c=0.3, spline="SPL", continues=True)


def test_the_template_variables_are_the_fields_of_the_records_the_later_ones_win() -> None:
    unit = Unit(name="P", proc="P", program="P", main=True, part="", header=("h",), steps=(), calls=(),
                operations=(), operations_all=(), points=())
    @dataclasses.dataclass(frozen=True)
    class Data:
        name: str
        tool: str

    variables = context(Data("from data", "T1"), unit, part="part 1 of 2")
    assert variables["tool"] == "T1"
    assert variables["name"] == "P" and variables["part"] == "part 1 of 2" and variables["header"] == ("h",)
