"""Reading CL text on both of the reader's paths: the regex fast path and the pure grammar.

Every CL test reads through these helpers, so each case checks that the two paths agree.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from postproc.cl.reader import read_toolpath
from postproc.cl.toolpath import ToolPath
from postproc.errors import PostprocError

CASES = Path(__file__).parent / "cases"


def both(text: str) -> ToolPath:
    """The ToolPath of ``text`` on both paths (they must agree: points, feeds, stops, dwells, events,
    warnings)."""
    a, b = read_toolpath(text, fast=True), read_toolpath(text, fast=False)
    assert np.array_equal(a.xyz, b.xyz) and np.array_equal(a.feed, b.feed, equal_nan=True)
    assert np.array_equal(a.stop, b.stop) and np.array_equal(a.dwell, b.dwell, equal_nan=True)
    assert a.events == b.events and a.warnings == b.warnings
    return a


def case(name: str) -> ToolPath:
    """The ToolPath of ``tests/cases/NAME.cls`` on both paths."""
    return both((CASES / f"{name}.cls").read_bytes().decode())


def refuse_error(text: str, exc: type[PostprocError] = PostprocError) -> PostprocError:
    """The error of type ``exc`` both paths raise for ``text`` (read as ``part.cls``); same message."""
    errors = []
    for fast in (True, False):
        with pytest.raises(exc) as info:
            read_toolpath(text, name="part.cls", fast=fast)
        errors.append(info.value)
    assert str(errors[0]) == str(errors[1])
    return errors[0]


def refuse(text: str) -> str:
    """The message (source line and caret included) both paths give for ``text``."""
    return str(refuse_error(text))


def refuse_line(text: str) -> str:
    """The first line of the message both paths give for ``text`` (without the source line and caret)."""
    return refuse(text).splitlines()[0]
