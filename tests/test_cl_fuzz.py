"""The fast path equals the pure grammar, and mutated CL files never crash or hang the reader.

Property (hypothesis, on mutated samples and cases: bytes, lines, numbers): ``read_toolpath``
returns a ToolPath or raises a ``PostprocError``, never anything else, within a deadline; and the
fast path (regex + numpy for the hot records) gives exactly the result of the pure grammar path:
the same arrays bit for bit, events, operations and warnings, or the same error message.
"""

from __future__ import annotations

import io
import re
from datetime import timedelta
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from postproc.cl.reader import read_toolpath
from postproc.cl.toolpath import ToolPath
from postproc.errors import PostprocError

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = sorted((ROOT / "samples").glob("*.cls"))
CASES = sorted((ROOT / "tests" / "cases").glob("*.cls"))


def assert_same(a: ToolPath, b: ToolPath) -> None:
    for f in ("xyz", "axis", "line", "kind", "feed", "op", "stop", "dwell"):
        x, y = getattr(a, f), getattr(b, f)
        assert x.dtype == y.dtype and x.shape == y.shape, f
        assert np.array_equal(x, y, equal_nan=True), f
    assert a.events == b.events
    assert a.warnings == b.warnings
    assert (a.source, a.units, a.part_name) == (b.source, b.units, b.part_name)
    assert len(a.operations) == len(b.operations)
    for o, p in zip(a.operations, b.operations, strict=True):
        assert (o.name, o.tool, o.line, o.tool_number) == (p.name, p.tool, p.line, p.tool_number)
        assert np.array_equal(o.wobj_T_mcs, p.wobj_T_mcs)


def outcome(text: str, fast: bool) -> ToolPath | PostprocError:
    try:
        return read_toolpath(io.StringIO(text), name="fuzz.cls", fast=fast)
    except PostprocError as err:
        return err


def check(text: str) -> None:
    a, b = outcome(text, True), outcome(text, False)
    if isinstance(a, PostprocError) or isinstance(b, PostprocError):
        assert type(a) is type(b), (a, b)
        assert str(a) == str(b)
        return
    assert_same(a, b)
    assert np.all(np.isfinite(a.xyz)) and np.allclose(np.linalg.norm(a.axis, axis=1), 1.0)
    assert np.all(np.isnan(a.feed) == np.isin(a.kind, [0, 5, 6]))
    assert np.all(a.feed[~np.isnan(a.feed)] > 0)


@pytest.mark.parametrize("path", SAMPLES + CASES, ids=lambda p: p.name)
def test_fast_path_equals_grammar_on_every_sample_and_case(path: Path) -> None:
    a = read_toolpath(path, fast=True)
    b = read_toolpath(path, fast=False)
    assert_same(a, b)
    assert len(a) > 0


def test_fast_path_equals_grammar_on_a_tricky_file() -> None:
    text = (
        "UNITS/MM\nFEDRAT/MMPM,100\nGOTO/1,2,3 $\n\nGOTO/4,5,6\n"  # a continuation into a blank line
        "$$ comment ending in $\nGOTO/7,8,9\nPPRINT text $\nGOTO/1,1,1\n"
        "GOTO/1,1,$\n1\nRAPID\nRAPID\nGOTO/2,2,2\nFEDRAT/ 5 , IPM\nGOTO / 3 , 3 , 3 , 0 , 0 , 1\n"
        "goto/4,4,4\nGOTO/5,5,5,0,0,-1\nFEDRAT/MMPM,50\n" + "GOTO/1,2,3\n" * 30 + "RAPID\n"
    )
    check(text)
    # a comment or free-text line that ends in '$' continues too (Creo, CATIA): 2 GOTOs less
    assert len(read_toolpath(text)) == 37


# ----------------------------------------------------------------------------------- mutations
def _head(path: Path, lines: int) -> str:
    data = path.read_bytes().decode()
    return "".join(data.splitlines(keepends=True)[:lines])


BASES = [_head(p, 260) for p in SAMPLES] + [p.read_bytes().decode() for p in CASES]
POOL = [
    "RAPID",
    "RAPID/",
    "FEDRAT/MMPM,0",
    "FEDRAT/-3,MMPM",
    "FEDRAT/IPM,40",
    "GOTO/1,2,3",
    "GOTO/1,2,3,0,0,1",
    "GOTO/1,2,3,0,0,0",
    "GOTO/1,2,3,4",
    "GOTO/1,2,$",
    "3",
    "$$ comment $",
    "PPRINT text $",
    "CIRCLE/0,0,0,0,0,1,5,0.01",
    "MOVARC/0,0,0,0,0,1,5,ANGLE,90",
    "CYCLE/DRILL,RAPTO,2,FEDTO,-5,MMPM,100",
    "CYCLE/DRILL,RAPTO,2,FEDTO,0,MMPM,100",
    "CYCLE/DRILL,DEEP,RAPTO,2,FEDTO,-9,STEP,2,DWELL,0.5,MMPM,100",
    "CYCLE/OFF",
    "CYCLE/TAP,1,2",
    "NURBS/",
    "KNOT/0,0,1,1",
    "CNTRL/0,0,0",
    "CNTRL/1,1,1",
    "MSYS/0,0,0,1,0,0,0,-1,0",
    "CSYS/1,0,0,5,0,1,0,5,0,0,1,5",
    "UNITS/INCHES",
    "UNIT/MM",
    "MULTAX/OFF",
    "MULTAX/ON",
    "CUTCOM/LEFT",
    "LOAD/TOOL,9",
    "LOADTL/3,ADJUST,3",
    "TOOL PATH/NEW_OP,TOOL,T9",
    "END-OF-PATH",
    "FROM/0,0,100",
    "GOHOME",
    "FINI",
    "SPINDL/MMPR",
    "FEDRAT/MMPR,0.1",
    "FOO/1,BAR",
    "",
    "   ",
    "\t",
    # the forms of real files (issue 10)
    "GOTO / 1 , 2, 0$",
    ".5",
    "GOTO/1,,3",
    "GOTO/1,2,3,",
    "ROTABL/0.0,,TABLE,CLW",
    "PAINT/COLOR,186",
    "STOP/(TURN OVER)",
    "MACHIN / MILL, 1",
    "MULTAX ON",
    "FEDRAT 200,MMPM",
    "PARTNO/'1001'",
    "CIRCLE/0,0,0,0,0,1",
    "CIRCLE/0,0,0,0,0,1,5,CLW",
    "CIRCLE/0,0,-1,0,0,1,5,0.01,1,2,3,TIMES,1.5",
    "KNOT/0.5",
    "CYCLE / DEEP, DEPTH, 3, STEP, 1, MMPM, 50, CLEAR, 1, RETURN, 0",
    "CYCLE/INIT,CLEAR,2",
    "CYCLE/DEEP2,DEPTH,5,1STPECK,2,SUBPECK,1,MMPM,100",
    "CYCLE/ON",
    "LOOP/START,2",
    "LOOP/END",
    "DEFSUB/1",
    "ENDSUB",
    "CALSUB/1",
    "TRANS/1,0,0",
    "GOTO/1,\r2,3",
]
CHARS = list("0123456789,/$.-+eE \t\r\nGOTRAPIDXYZ,;\x00\x0c") + ["é", "\u2028", "\ufeff"]
NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
NUMBERS = [
    "0",
    "-0",
    "1e999",
    "-1e999",
    "1e-300",
    "1e300",
    ".",
    "1.2.3",
    "",
    "1e5",
    "3.",
    "-.5",
    "+7",
    "1e",
    "x",
]


@st.composite
def mutated(draw: st.DrawFn) -> str:
    text = draw(st.sampled_from(BASES))
    for _ in range(draw(st.integers(1, 4))):
        how = draw(
            st.sampled_from(["char", "delete", "line_delete", "line_dup", "line_swap", "insert", "number"])
        )
        lines = text.split("\n")
        if how == "char" and text:
            k = draw(st.integers(0, len(text) - 1))
            text = text[:k] + draw(st.sampled_from(CHARS)) + text[k + 1 :]
        elif how == "delete" and text:
            k = draw(st.integers(0, len(text) - 1))
            text = text[:k] + text[k + draw(st.integers(1, 8)) :]
        elif how == "line_delete" and len(lines) > 1:
            del lines[draw(st.integers(0, len(lines) - 1))]
            text = "\n".join(lines)
        elif how == "line_dup" and lines:
            k = draw(st.integers(0, len(lines) - 1))
            lines.insert(k, lines[k])
            text = "\n".join(lines)
        elif how == "line_swap" and len(lines) > 1:
            i, j = draw(st.integers(0, len(lines) - 1)), draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
            text = "\n".join(lines)
        elif how == "insert":
            k = draw(st.integers(0, len(lines)))
            lines.insert(k, draw(st.sampled_from(POOL)))
            text = "\n".join(lines)
        elif how == "number":
            spans = [m.span() for m in NUMBER.finditer(text)]
            if spans:
                a, b = spans[draw(st.integers(0, len(spans) - 1))]
                new = draw(
                    st.one_of(
                        st.sampled_from(NUMBERS),
                        st.floats(allow_nan=False, allow_infinity=False, width=64).map(repr),
                        st.integers(-(10**6), 10**6).map(str),
                    )
                )
                text = text[:a] + new + text[b:]
    return text


#: The machine is shared: a slow example is a deadline question, not a health-check failure.
RELAXED = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much]


@settings(max_examples=150, deadline=timedelta(seconds=5), suppress_health_check=RELAXED, derandomize=True)
@given(mutated())
def test_mutated_files_give_a_toolpath_or_a_postproc_error_and_both_paths_agree(text: str) -> None:
    check(text)


@settings(max_examples=60, deadline=timedelta(seconds=5), suppress_health_check=RELAXED, derandomize=True)
@given(
    st.lists(
        st.sampled_from(CHARS + ["GOTO/", "RAPID\n", "FEDRAT/MMPM,", "$$", "CIRCLE/", "1.5", "\n"]),
        max_size=120,
    ).map("".join)
)
def test_random_text_never_crashes(text: str) -> None:
    check(text)


@settings(max_examples=40, deadline=timedelta(seconds=5), suppress_health_check=RELAXED, derandomize=True)
@given(st.binary(max_size=400))
def test_random_bytes_never_crash(data: bytes) -> None:
    from io import BytesIO

    for fast in (True, False):
        try:
            read_toolpath(BytesIO(data), fast=fast)
        except PostprocError:
            pass


@settings(max_examples=80, deadline=timedelta(seconds=5), suppress_health_check=RELAXED, derandomize=True)
@given(st.lists(st.sampled_from(POOL), max_size=40).map("\n".join))
def test_random_record_sequences_agree_between_paths(text: str) -> None:
    check("FEDRAT/MMPM,100\nGOTO/5,0,0\n" + text)


def test_the_fast_path_takes_every_line_of_the_samples() -> None:
    """No sample line needs Lark; every GOTO, RAPID and FEDRAT line is a hot record."""
    from postproc.cl import fastpath, lexer

    for path in SAMPLES:
        text = path.read_bytes().decode()
        hot, simple, lark_text = fastpath.scan(lexer.join(lexer.normalise(text), path.name).text)
        lines = [ln.strip() for ln in text.splitlines()]
        n_hot = sum(1 for ln in lines if ln.upper().startswith(("GOTO", "RAPID", "FEDRAT")))
        assert len(hot) == n_hot, path.name
        assert len(simple) == sum(1 for ln in lines if ln) - n_hot, path.name
        assert lark_text == "", path.name
