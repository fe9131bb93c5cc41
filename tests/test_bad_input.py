"""Bad input, as a user or a fault-injection campaign gives it: every case exits 1 or 2 with one
``postproc:`` line naming what is wrong, no traceback, no half-written output and no unbounded work.

Cases: γ steps too fine for the memory (option and cell key), cell files that are not UTF-8 or
nested too deeply, cell values out of their physical range, a URDF urdfdom cannot read (its C++
lines must not reach the terminal), a failed run with --report, a full disk or a file size limit,
numbers too long for a message, a bare CR inside a line. The hypothesis test at the end fuzzes cell
files.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from postproc import cli
from postproc.cl.reader import read_toolpath
from postproc.errors import ResourceError
from postproc.optimise import search
from postproc.robot.cell import default_cell_path

ROOT = Path(__file__).resolve().parents[1]
TINY = """TOOL PATH/T,TOOL,EM10
RAPID
GOTO/0,0,50,0,0,1
FEDRAT/MMPM,1000
GOTO/0,0,10
GOTO/10,0,10
GOTO/10,10,10
END-OF-PATH
"""
FAR = TINY.replace("GOTO/10,10,10", "GOTO/4000,10,10")  # out of reach: no feasible plan


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = cli.main(argv)
    return code, capsys.readouterr().err


def one_message(err: str) -> str:
    """The one ``postproc:`` line of a failed run (warnings aside), checked to be alone."""
    lines = [ln for ln in err.splitlines() if ln.startswith("postproc:") and "warning:" not in ln]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    p = tmp_path / "tiny.cls"
    p.write_text(TINY)
    return p


# -- γ step and memory ---------------------------------------------------------------------------


@pytest.mark.parametrize("step", ["1e-9", "0.001", "0.0499", "0", "-1", "nan", "inf", "181"])
def test_gamma_steps_outside_the_bounds_are_usage_errors(
    step: str, tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, err = run([str(tiny), "--gamma-step", step, "-o", f"{tmp_path}/out/"], capsys)
    assert code == 2
    assert "--gamma-step must be in [0.05, 180] degrees" in one_message(err)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("step", ["1e-9", "0.01"])
def test_a_cell_gamma_step_below_the_bound_names_the_key(
    step: str, tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cell = tmp_path / "cell.toml"
    text = default_cell_path("kuka").read_text(encoding="utf-8")
    cell.write_text(text.replace("gamma_step_deg = 1.0", f"gamma_step_deg = {step}"), encoding="utf-8")
    code, err = run([str(tiny), "--cell", str(cell), "-o", f"{tmp_path}/out/"], capsys)
    assert code == 1
    assert "optimiser.gamma_step_deg: expected a number in [0.05, 180]" in one_message(err)


def test_a_run_that_would_not_fit_in_memory_is_refused_before_it_allocates(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    monkeypatch.setattr(search, "memory_limit", lambda: 1 << 30)  # a 1.25 GiB machine

    def no_store(*args: object, **kwargs: object) -> None:
        raise AssertionError("the candidate store was allocated")

    from postproc.optimise import evaluate

    monkeypatch.setattr(evaluate, "CandidateStore", no_store)
    sample = ROOT / "samples" / "nx_variable_contour.cls"  # 10 546 motions
    code, err = run([str(sample), "--gamma-step", "0.05", "-o", f"{tmp_path}/out/", "-q"], capsys)
    assert code == 1
    msg = one_message(err)
    assert "10546 CL points on a γ grid of 7200 values (0.05°) need about" in msg
    assert "more than the run's memory budget of 1.0 GiB" in msg
    assert "use a coarser γ step (--gamma-step or the cell's optimiser.gamma_step_deg)" in msg


def test_a_long_path_of_short_segments_is_refused_as_a_whole() -> None:
    """Segments that fit one by one, but a path whose whole-path parts (the γ map, the plan)
    do not: the message gives the size of the run."""
    import numpy as np

    from postproc.optimise.problem import check_memory

    tp = _bench().make_path(40000)  # 57 passes of 702 points, a rapid before each
    with pytest.raises(ResourceError, match=(
        r"generated-40000: 40000 CL points on a γ grid of 7200 values \(0.05°\) need about [0-9.]+ GiB, "
        r"more than the run's memory budget of 2.0 GiB: use a coarser γ step"
    )):
        check_memory(tp, 7200, np.uint64, True, 2, 2 << 30)
    check_memory(tp, 360, np.uint16, True, 2, 2 << 30)  # 1°: fits


def test_a_single_segment_beyond_the_budget_is_named_with_its_points_and_lines() -> None:
    """The programme needs a whole segment (the points between retracts) at once: one that does not
    fit the budget is refused before anything is allocated, with where it is and what to change."""
    import dataclasses

    import numpy as np

    from postproc.cl.toolpath import FEED, RAPID
    from postproc.optimise.problem import check_memory

    tp = _bench().make_path(20000)
    kind = np.full(len(tp), FEED, np.int8)
    kind[:2] = RAPID  # one rapid approach, then 19 998 cutting motions without a retract
    tp = dataclasses.replace(tp, kind=kind, feed=np.where(kind == RAPID, np.nan, 2.0 / 60))
    with pytest.raises(ResourceError) as err:
        check_memory(tp, 7200, np.uint64, True, 2, 2 << 30)
    assert str(err.value).startswith(
        "generated-20000: the segment of CL points 2..20000 (lines 2..20000: 19999 motions without a "
        "retract) needs about "
    )
    assert "more than the run's memory budget of 2.0 GiB: add a retract" in str(err.value)


def _bench():  # the benchmark's path generator
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_optimise", ROOT / "bench" / "bench_optimise.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_memory_estimate_follows_the_store() -> None:
    import numpy as np

    from postproc.optimise import store

    n, M = 1000, 360
    fixed = store.BASE_BYTES + n * store.POINT_BYTES
    per_cell = (store.estimate_bytes(n, M, np.uint16, True, map_rows=n) - fixed) / (n * M)
    # reasons, κ of 4 arms, 4 shared masks, the programme's and baselines' rest, the γ map
    assert per_cell == 8 + 16 + 4 * 2 + store.OTHER_BYTES_PER_CELL + store.MAP_BYTES_PER_CELL


def test_a_windowed_run_grows_with_the_path_by_its_per_point_arrays_only() -> None:
    """Paths of any length: beyond the γ map's bounded rows, a windowed run's estimate grows by
    the whole-path arrays (a few bits per point and γ, ``POINT_BYTES`` per point), its windows
    and segments stay the same."""
    import numpy as np

    from postproc.optimise import store
    from postproc.optimise.maps import MAP_ROWS

    n, M = 4 * MAP_ROWS, 360

    def est(k: int) -> int:
        return store.estimate_bytes(
            k, M, np.uint16, True, longest=3000, threads=2, windows=True, map_rows=MAP_ROWS
        )

    assert est(2 * n) - est(n) == n * (M * store.OTHER_BYTES_PER_CELL_WINDOWED + store.POINT_BYTES)
    # the bench's 1M points at 1° (segments of 3 465 points) within 2 GiB
    assert est(1_000_000) < 2 << 30


def test_a_segment_merged_by_the_safe_motion_stage_beyond_the_budget_is_refused_before_it_is_read(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The problem stage refuses a path whose own segments do not fit; keeping γ continuous through
    reconfiguration points merges segments, and one longer than the budget allows (with the
    branches the path has) is refused by ``choose`` with the points, the lines and the
    reconfigurations merged, before its candidates are read."""
    import dataclasses

    from conftest import make_cell

    from postproc.optimise import choose
    from postproc.optimise.evaluate import evaluate
    from postproc.optimise.maps import MAP_ROWS
    from postproc.optimise.problem import build_problem
    from postproc.optimise.store import CandidateStore, merged_run_bytes

    tp = _bench().make_path(2000)  # 12 passes of 167 points, each after a rapid: soft segments
    problem = build_problem(tp, make_cell(), memory_bytes=2 << 30)
    assert problem.max_segment is not None and problem.max_segment > 167
    store = evaluate(problem)
    choose.choose(problem, store, problem.segments())  # every segment within the limit
    # longer than the limit counted with every branch alive, but within the budget with the
    # branches the path has: solved
    small = dataclasses.replace(problem, max_segment=400)
    choose.choose(small, store, small.segments(soft=[]))
    need = merged_run_bytes(
        problem.n, problem.M, problem.mask_dtype, problem.share_masks, problem.longest_segment, 2000,
        problem.threads, problem.windowed, map_rows=MAP_ROWS, alive=store.alive(),
    )
    small = dataclasses.replace(problem, max_segment=400, memory_bytes=need - 1)

    def no_read(*args: object, **kwargs: object) -> None:
        raise AssertionError("the merged segment was read")

    monkeypatch.setattr(CandidateStore, "window", no_read)
    with pytest.raises(ResourceError) as err:
        choose.choose(small, store, small.segments(soft=[]))
    msg = str(err.value)
    assert msg.startswith(
        "generated-2000: the segment of CL points 1..2000 (lines 1..2000: 2000 motions: the segments "
        "around the reconfiguration points "
    )
    assert "merged, as no safe reorientation was found there) needs about " in msg
    assert f"more than the run's memory budget of {(need - 1) / 2**30:.1f} GiB: add a retract" in msg


def test_an_oversized_gamma_grid_is_still_refused_by_the_estimate() -> None:
    import numpy as np

    with pytest.raises(ResourceError):
        cell_path = default_cell_path("kuka")
        from postproc.robot.cell import load_cell

        tp = read_toolpath(ROOT / "samples" / "nx_variable_contour.cls")
        original = search.memory_limit
        try:
            search.memory_limit = lambda: 1 << 30  # type: ignore[assignment]
            search.optimise(tp, load_cell(cell_path), gamma_step=np.deg2rad(0.05))
        finally:
            search.memory_limit = original  # type: ignore[assignment]


# -- cell files -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (b'robot = "kr500\xff_r2800_2"\n', "cell.toml:1:15: not UTF-8 text (byte 0xff)"),
        (b"[tool]\nname = \"sp\xe9ndle\"\n", "cell.toml:2:11: not UTF-8 text (byte 0xe9)"),
        (b"a = " + b"[" * 1000 + b"]" * 1000 + b"\n", "nested too deeply"),
        (b"x = {" * 600 + b"}" * 600, "cell.toml"),
        (b"\x00\x01\x02binary", "cell.toml"),
        (b"#" * (2 << 20), "larger than 1024 kB"),
    ],
)
def test_unreadable_cell_files_are_one_line_errors(
    content: bytes, expected: str, tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cell = tmp_path / "cell.toml"
    cell.write_bytes(content)
    code, err = run([str(tiny), "--cell", str(cell), "-o", f"{tmp_path}/out/"], capsys)
    assert code == 1
    assert expected in one_message(err)


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("xyz_mm = [250.0, 0.0, 200.0]", "xyz_mm = [1e308, 0.0, 200.0]",
         "tool.xyz_mm: expected numbers in"),
        ("xyz_mm = [1600.0, -100.0, 300.0]", "xyz_mm = [1600.0, -1e12, 300.0]", "workpiece.xyz_mm"),
        ("abc_deg = [0.0, 90.0, 0.0]", "abc_deg = [0.0, 1e300, 0.0]",
         "tool.abc_deg: expected numbers in [-360, 360]"),
        ("cog_mm = [110.0, 0.0, 150.0]", "cog_mm = [110.0, 0.0, 1e9]",
         "tool.cog_mm: expected numbers in [-5000, 5000]"),
        ("rapid_speed_mm_s = 500.0", "rapid_speed_mm_s = 1e308",
         "motion.rapid_speed_mm_s: expected a number in"),
        ("approximation_mm = 0.5", "approximation_mm = -1", "motion.approximation_mm"),
        ("spline_segments = 100", "spline_segments = 0",
         "motion.spline_segments: expected an integer in [1, 1000]"),
        ('krl_motion = "lin"', 'krl_motion = "circ"', "motion.krl_motion: expected one of lin, spline"),
        ('confl = "on"', 'confl = "maybe"', "motion.confl: expected one of on, off"),
        ("spline_segments = 100", "spline_segments = 99999999999999999999", "in [1, 1000], got 1e+20"),
    ],
)
def test_cell_values_out_of_range_name_the_key(
    old: str, new: str, key: str, tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = default_cell_path("kuka").read_text(encoding="utf-8")
    assert old in text, old
    cell = tmp_path / "cell.toml"
    cell.write_text(text.replace(old, new, 1), encoding="utf-8")
    code, err = run([str(tiny), "--cell", str(cell), "-o", f"{tmp_path}/out/"], capsys)
    assert code == 1
    msg = one_message(err)
    assert key in msg and len(msg) < 300
    assert not (tmp_path / "out").exists()


def test_a_joint_stiffness_of_1e308_is_refused(
    tiny: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = default_cell_path("kuka").read_text(encoding="utf-8")
    cell = tmp_path / "cell.toml"
    cell.write_text(text + "\n[joint_stiffness]\nk_nm_per_rad = [1e308, 1e6, 1e6, 1e6, 1e6, 1e6]\n",
                    encoding="utf-8")
    code, err = run([str(tiny), "--cell", str(cell), "-o", f"{tmp_path}/out/"], capsys)
    assert code == 1
    assert ("joint_stiffness.k_nm_per_rad: expected numbers in [1000, 1e+10], item 1 is 1e+308"
            in one_message(err))


# -- URDF -----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("urdf", "said"),
    [
        ('<robot name="x"><link name="a"/><joint name="j" type="revolute"><parent link="a"/>'
         '<child link="b"/></joint></robot>', "does not specify limits"),
        ("not xml at all", "XML_ERROR"),
    ],
)
def test_a_broken_urdf_gives_one_line_without_urdfdoms_cpp_lines(
    urdf: str, said: str, tiny: Path, tmp_path: Path
) -> None:
    path = tmp_path / "arm.urdf"
    path.write_text(urdf)
    proc = subprocess.run(  # a subprocess: urdfdom writes to file descriptor 2 itself
        [sys.executable, "-m", "postproc", str(tiny), "--robot", str(path), "-o", f"{tmp_path}/out/"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )
    assert proc.returncode == 1
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"postproc: {path}: not a valid URDF model: "), proc.stderr
    assert said in lines[0] and ".cpp" not in lines[0]


# -- failed runs and their outputs ----------------------------------------------------------------


def test_a_failed_run_keeps_the_old_report_and_writes_a_named_failure_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good, far = tmp_path / "good.cls", tmp_path / "far.cls"
    good.write_text(TINY)
    far.write_text(FAR)
    report = tmp_path / "reports" / "part.json"
    code, err = run([str(good), "-o", f"{tmp_path}/out/", "--report", str(report), "-q"], capsys)
    assert code == 0, err
    before = report.read_bytes()
    code, err = run([str(far), "-o", f"{tmp_path}/out/", "--report", str(report), "-q"], capsys)
    assert code == 1 and "1 point infeasible" in one_message(err)
    assert report.read_bytes() == before, "the report of the good run stays"
    failed = tmp_path / "reports" / "part.failed.json"
    assert failed.is_file() and "no feasible plan: wrote the failure report" in err
    code, err = run([str(good), "-o", f"{tmp_path}/out/", "--report", str(report), "-q"], capsys)
    assert code == 0 and not failed.exists(), "a good run removes the stale failure report"


def _limited(limit_bytes: int) -> None:
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))


@pytest.mark.skipif(not hasattr(resource, "RLIMIT_FSIZE"), reason="no file size limits on this system")
@pytest.mark.parametrize("what", ["program", "report"])
def test_a_write_error_names_the_file_and_leaves_nothing_behind(
    what: str, tiny: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    argv = [sys.executable, "-m", "postproc", str(tiny), "-o", f"{out}/", "-q"]
    if what == "report":
        argv += ["--report", str(out / "r.json")]
    limit = 1000 if what == "program" else 4000  # tiny.src has 1.2 kB, tiny.dat 0.8 kB, its report 8 kB
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=300, cwd=tmp_path,
                          preexec_fn=lambda: _limited(limit))  # Python ignores SIGXFSZ: write() fails
    assert proc.returncode == 1, proc.stderr
    name = "tiny.src" if what == "program" else "r.json"
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"postproc: {out / name}: "), proc.stderr
    assert lines[0].endswith("File too large")
    assert sorted(os.listdir(out)) == [], "no temporary or partial file"


def test_a_huge_number_in_a_message_is_shortened(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cl = tmp_path / "arc.cls"
    cl.write_text("TOOL PATH/X,TOOL,T\nRAPID\nGOTO/0,0,10,0,0,1\nFEDRAT/MMPM,100\nGOTO/1,0,10\n"
                  "CIRCLE/0,0,10,0,0,1,1e300\nGOTO/0,1,10\nEND-OF-PATH\n")
    code, err = run([str(cl), "-o", f"{tmp_path}/out/"], capsys)
    assert code == 1
    msg = one_message(err)
    assert len(msg) - len(str(cl)) < 160 and "is 1e+300 mm off its circle (radius 1e+300 mm" in msg, msg


def test_shorten_numbers_leaves_ordinary_numbers() -> None:
    assert cli.shorten_numbers("point 12 at 1.2345 mm, line 100000") == "point 12 at 1.2345 mm, line 100000"
    assert cli.shorten_numbers("radius 1" + "0" * 300 + ".0000 mm") == "radius 1e+300 mm"
    assert cli.shorten_numbers("x 0.1234567890123456 y") == "x 0.123457 y"


def test_a_bare_cr_inside_a_line_is_a_blank() -> None:
    plain = read_toolpath(TINY, name="t.cls")
    with_cr = read_toolpath(TINY.replace("GOTO/10,0,10", "GOTO/10,\r0,10").replace("RAPID", "RAPID\r"),
                            name="t.cls")
    assert (with_cr.xyz == plain.xyz).all() and (with_cr.line == plain.line).all()


# -- fuzzed cell files ----------------------------------------------------------------------------

KEYS = [
    ("robot", None), ("tool", "name"), ("tool", "number"), ("tool", "xyz_mm"), ("tool", "abc_deg"),
    ("tool", "mass_kg"), ("tool", "cog_mm"), ("workpiece", "base_number"), ("workpiece", "xyz_mm"),
    ("workpiece", "abc_deg"), ("workpiece", "quaternion"), ("robot_base", "xyz_mm"),
    ("joint_stiffness", "k_nm_per_rad"), ("joint_stiffness", "source"), ("constraints", "limit_margin_deg"),
    ("constraints", "theta5_min_deg"), ("constraints", "dgamma_max_deg"),
    ("constraints", "joint_speed_fraction"), ("constraints", "allow_branch_change"),
    ("stiffness", "index"), ("stiffness", "rho_mm"), ("stiffness", "direction"), ("stiffness", "force_n"),
    ("optimiser", "objective"), ("optimiser", "gamma_step_deg"), ("motion", "rapid_speed_mm_s"),
    ("motion", "approximation_mm"), ("motion", "krl_motion"), ("motion", "spline_segments"),
    ("motion", "confl"), ("nonsense", "key"),
]
TOML_VALUES = st.one_of(
    st.sampled_from(["1e308", "-1e308", "0", "-1", "1e-320", "nan", "inf", "-inf", "true", '""', '"x"',
                     "[]", "[1, 2]", "[1e308, 1e308, 1e308]", "[0, 0, 0]", "[1, 2, 3, 4, 5, 6]",
                     "{}", "{a = 1}", '"kr500_r2800_2"', '"missing.urdf"', '"x.toml"', "99999999999999999999",
                     "[[1]]", '"' + "é" * 50 + '"', "1979-05-27", '"spline"', '"off"', "3", "0.05", "180"]),
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.integers(min_value=-(10**20), max_value=10**20).map(str),
    st.lists(st.floats(allow_nan=False, allow_infinity=False, width=32), max_size=7).map(
        lambda v: "[" + ", ".join(repr(x) for x in v) + "]"
    ),
)


def mutate(base: str, table: str, key: str | None, value: str) -> str:
    """``base`` with ``table.key`` (or the top-level ``table`` key) set to the TOML text ``value``."""
    if key is None:
        kept = [ln for ln in base.splitlines() if not ln.startswith(f"{table} =")]
        return f"{table} = {value}\n" + "\n".join(kept)
    out, seen, done = [], None, False
    for ln in base.splitlines():
        if ln.startswith("["):
            if seen == table and not done:
                out.append(f"{key} = {value}")
                done = True
            seen = ln.strip("[] ")
        if seen == table and ln.split("=")[0].strip() == key:
            continue
        out.append(ln)
    if not done:
        out += ([] if seen == table else [f"[{table}]"]) + [f"{key} = {value}"]
    return "\n".join(out) + "\n"


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    edits=st.lists(st.tuples(st.sampled_from(KEYS), TOML_VALUES), min_size=1, max_size=3),
    junk=st.one_of(st.none(), st.binary(max_size=40)),
)
def test_fuzzed_cell_files_exit_1_or_2_with_one_message_and_no_traceback(
    edits: list[tuple[tuple[str, str | None], str]], junk: bytes | None, tiny: Path, tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    text = default_cell_path("kuka").read_text(encoding="utf-8")
    for (table, key), value in edits:
        text = mutate(text, table, key, value)
    cell = tmp_path / "fuzz.toml"
    cell.write_bytes(text.encode("utf-8") + (junk or b""))
    out = tmp_path / "fuzz_out"
    try:
        code = cli.main([str(tiny), "--cell", str(cell), "-o", f"{out}/", "-q"])
    except Exception as exc:  # a traceback for the user
        raise AssertionError(f"{type(exc).__name__}: {exc}\n--- cell ---\n{text}") from exc
    err = capsys.readouterr().err
    assert code in (0, 1, 2), err
    if code != 0:
        one_message(err)
        assert not [p for p in out.glob("*.src")] or out.exists()
    assert not [p for p in tmp_path.rglob(".*.tmp*")], "a temporary file left behind"
