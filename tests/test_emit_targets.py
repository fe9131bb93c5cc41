"""Targets as plugins, byte-identical output, options, templates, injection and refusals."""

from __future__ import annotations

import dataclasses
import importlib
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from emit_plans import HOSTILE, make_plan

from postproc.emit.targets import available, describe, emit, get_target, render
from postproc.errors import TargetError

JOINTS_HEADER = "n,line,op,kind,x_mm,y_mm,z_mm,i,j,k,gamma_deg,a1,a2,a3,a4,a5,a6,kappa_n_per_um"

ACME_MODULE = '''
from pathlib import Path
from postproc.emit.targets import Target

class AcmeTarget(Target):
    name = "acme"
    vendor = None
    description = "ACME robot language (test plugin)"
    suffixes = (".acme",)
    newline = "\\r\\n"
    encoding = "ascii"

    def template_dirs(self):
        return (Path(__file__).parent / "acme_templates",)

    def render(self, plan, ctx):
        moves = [{"n": j + 1, "q": q} for j, q in enumerate(plan.q.tolist())]
        return {ctx.program + ".acme": ctx.render("prog.j2", {"moves": moves, "name": ctx.program})}
'''

ACME_TEMPLATE = """PROGRAM {{ name }}
{% for m in moves %}
JMOVE {{ m.n }} {% for v in m.q %}{{ v|deg }}{{ " " if not loop.last }}{% endfor %}

{% endfor %}
END
"""


def install_acme(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A third-party distribution on sys.path declaring a target in ``postproc.targets``."""
    (root / "acme_post.py").write_text(ACME_MODULE)
    (root / "acme_templates").mkdir()
    (root / "acme_templates" / "prog.j2").write_text(ACME_TEMPLATE)
    info = root / "acme_post-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: acme-post\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[postproc.targets]\nacme = acme_post:AcmeTarget\n")
    monkeypatch.syspath_prepend(str(root))
    importlib.invalidate_caches()


def test_builtin_targets_are_registered_entry_points() -> None:
    eps = available()
    assert {"krl", "rapid", "joints"} <= set(eps)
    assert eps["krl"].value == "postproc.emit.krl:KrlTarget"
    krl, rapid, joints = get_target("krl"), get_target("rapid"), get_target("joints")
    assert (krl.vendor, krl.suffixes, krl.newline, krl.max_lines) == ("kuka", (".src", ".dat"), "\r\n", 1400)
    assert (rapid.vendor, rapid.suffixes, rapid.max_lines) == ("abb", (".mod",), 5000)
    assert joints.vendor is None and joints.newline == "\n"


def test_third_party_target_is_found_and_renders(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    install_acme(tmp_path, monkeypatch)
    assert "acme" in available()
    plan = make_plan(30, seed=1)
    files = emit(plan, "acme", program="P1")
    text = files["P1.acme"].decode("ascii")
    lines = text.split("\r\n")
    assert lines[0] == "PROGRAM P1" and lines[-2] == "END" and len(lines) == 30 + 3
    assert lines[1] == "JMOVE 1 " + " ".join(f"{v:.4f}" for v in np.degrees(plan.q[0]))
    sys.modules.pop("acme_post", None)


def test_unknown_target_lists_the_available_ones() -> None:
    with pytest.raises(TargetError, match=r"unknown target 'fanuc' \(available: .*krl.*\)"):
        emit(make_plan(20), "fanuc")


@pytest.mark.parametrize(("target", "vendor"), [("krl", "abb"), ("rapid", "kuka")])
def test_target_for_another_vendor_is_refused(target: str, vendor: str) -> None:
    expected = f"target {target} writes .* but the cell's robot .* is {vendor.upper()}"
    with pytest.raises(TargetError, match=expected):
        emit(make_plan(20, vendor=vendor), target)


def test_joints_target_takes_any_robot_and_has_the_exact_header() -> None:
    for vendor in ("kuka", "abb"):
        plan = make_plan(25, seed=2, vendor=vendor)
        (name, data), = emit(plan, "joints").items()
        assert name == "SYNTH-PART_1.csv"
        rows = data.decode("ascii").split("\n")
        assert rows[0] == JOINTS_HEADER and rows[-1] == "" and len(rows) == 25 + 2
        cells = [r.split(",") for r in rows[1:-1]]
        assert all(len(c) == 18 for c in cells)
        assert [int(c[0]) for c in cells] == list(range(1, 26))
        a = np.array([[float(v) for v in c[11:17]] for c in cells])
        assert np.allclose(a, np.degrees(plan.q), atol=0.5e-6 + 1e-12)
        assert all(re.fullmatch(r"-?\d+\.\d{6}", v) for c in cells for v in c[11:17])
        assert [c[3] for c in cells[:2]] == ["rapid", "feed"]
        assert np.allclose([float(c[4]) for c in cells], plan.toolpath.xyz[:, 0] * 1000, atol=5e-4)
        assert np.allclose([float(c[17]) for c in cells], plan.kappa, atol=5e-5)


@pytest.mark.parametrize(("target", "vendor"), [("krl", "kuka"), ("rapid", "abb"), ("joints", "kuka")])
def test_same_plan_gives_identical_bytes_and_no_time_stamp(target: str, vendor: str) -> None:
    a = emit(make_plan(60, seed=3, vendor=vendor), target)
    b = emit(make_plan(60, seed=3, vendor=vendor), target)
    assert a == b
    blob = b"".join(a.values())
    assert not re.search(rb"20\d\d-\d\d-\d\d", blob)
    assert not re.search(rb"(?<![\d.])-0\.0+(?![\d])", blob), "negative zero written"
    assert not re.search(rb"nan|inf", blob, re.I)


def test_stamp_adds_a_time_stamp_only_when_asked(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    files = emit(make_plan(20), "krl", stamp=True)
    assert b"; generated 2023-11-14T22:13:20Z\r\n" in files["SYNTH_PART_1.src"]


def test_newline_option_overrides_the_target_default() -> None:
    plan = make_plan(20)
    lf = emit(plan, "krl", newline="lf")["SYNTH_PART_1.src"]
    crlf = emit(plan, "krl")["SYNTH_PART_1.src"]
    assert b"\r" not in lf and crlf == lf.replace(b"\n", b"\r\n")
    with pytest.raises(TargetError, match="newline"):
        emit(plan, "krl", newline="cr")


def test_user_template_overrides_one_file_and_keeps_the_rest(tmp_path: Path) -> None:
    (tmp_path / "krl").mkdir()
    (tmp_path / "krl" / "hooks.j2").write_text(
        (Path(__file__).parents[1] / "templates" / "krl" / "hooks.j2").read_text().replace(
            '{% macro spindle(e) %}; SPINDLE {{ e.summary }} (CL line {{ e.line }}){% endmacro %}',
            '{% macro spindle(e) %}{% if e.data.on %}SPINDLE_ON({{ e.data.rpm|fixed(0) }}){% else %}'
            'SPINDLE_OFF(){% endif %}{% endmacro %}'))
    plan = make_plan(30)
    files = emit(plan, "krl", template_dir=tmp_path)
    src = files["SYNTH_PART_1.src"].decode("cp1252")
    assert "\r\nSPINDLE_ON(12000)\r\n" in src and "\r\nSPINDLE_OFF()\r\n" in src
    assert files["SYNTH_PART_1.dat"] == emit(plan, "krl")["SYNTH_PART_1.dat"]


def test_template_errors_are_target_errors(tmp_path: Path) -> None:
    (tmp_path / "dat.j2").write_text("DEFDAT {{ nmae }}\n")
    with pytest.raises(TargetError, match="nmae"):
        emit(make_plan(20), "krl", template_dir=tmp_path)
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "dat.j2").write_text("{% for %}\n")
    with pytest.raises(TargetError, match="dat.j2:1: template syntax error"):
        emit(make_plan(20), "krl", template_dir=tmp_path / "bad")
    with pytest.raises(TargetError, match="not a directory"):
        emit(make_plan(20), "krl", template_dir=tmp_path / "missing")


@pytest.mark.parametrize(("target", "vendor", "comment"), [("krl", "kuka", ";"), ("rapid", "abb", "!")])
def test_hostile_cl_text_never_becomes_an_executable_line(target: str, vendor: str, comment: str) -> None:
    """An operation name, tool name and PPRINT holding a newline and a controller statement."""
    plan = make_plan(40, seed=9, vendor=vendor, hostile=True)
    files = emit(plan, target)
    clean = emit(make_plan(40, seed=9, vendor=vendor, hostile=False), target)
    for name, data in files.items():
        lines = data.decode("latin-1").split("\r\n")
        assert len(lines) == len(clean[name].decode("latin-1").split("\r\n")), "a line was added"
        for line in lines:
            if "ENDPROC_" in line or "ENDPROC;" in line or "X 0,Y 0,Z 0" in line:
                assert line.lstrip().startswith(comment), line
            assert all(0x20 <= ord(c) <= 0x7E for c in line), line
        exec_lines = [ln.strip() for ln in lines if ln.strip() and not ln.strip().startswith(comment)]
        assert not any("{X 0,Y 0,Z 0" in ln for ln in exec_lines)
        if target == "krl":
            assert all(ln.count(";") <= 1 for ln in lines if "ENDPROC" in ln)
            assert not any(";ENDFOLD e" in ln for ln in lines)
        else:
            assert not any('"x"' in ln for ln in lines)


def test_a_plan_with_nan_axis_values_is_refused() -> None:
    plan = make_plan(20)
    q = plan.q.copy()
    q[7, 2] = np.nan
    with pytest.raises(TargetError, match="motion 8 has no planned axis values"):
        emit(dataclasses.replace(plan, q=q), "krl")


def test_a_plan_whose_frames_do_not_match_the_cl_axes_is_refused() -> None:
    plan = make_plan(20)
    R = plan.mcs_R_tcp.copy()
    R[5] = np.eye(3)
    with pytest.raises(TargetError, match="motion 6 does not point along the CL tool axis"):
        emit(dataclasses.replace(plan, mcs_R_tcp=R), "krl")


def test_a_cutting_motion_without_feed_is_refused() -> None:
    plan = make_plan(20)
    feed = plan.toolpath.feed.copy()
    feed[3] = np.nan
    tp = dataclasses.replace(plan.toolpath, feed=feed)
    with pytest.raises(TargetError, match=r"synthetic.cls:16: motion 4 \(feed\) has no programmed feed"):
        emit(dataclasses.replace(plan, toolpath=tp), "krl")


def test_krl_program_names_follow_the_identifier_rules() -> None:
    plan = make_plan(20)
    files = emit(plan, "krl", program="3+2 Tasche, Seite #1 (Schlichten) v2.cls")
    (src,) = [n for n in files if n.endswith(".src")]
    stem = src[:-4]
    assert re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,23}", stem), stem
    assert f"DEF {stem}( )".encode() in files[src] and f"DEFDAT {stem}".encode() in files[f"{stem}.dat"]
    files = emit(plan, "krl", program="END")
    assert "P_END.src" in files


def test_tool_load_comes_from_the_cell_and_its_absence_is_warned_about() -> None:
    plan = make_plan(20, vendor="abb")
    assert render(plan, "rapid").warnings == ()
    text = emit(plan, "rapid")["SYNTH_PART_1.mod"]
    assert b"PERS tooldata SYNTH_PART_1_tool:=[TRUE,[[250.000,0.000,120.000]," in text
    assert b"[45.000,[100.000,0.000,150.000],[1,0,0,0],0,0,0]];" in text
    bare = dataclasses.replace(plan, cell=dataclasses.replace(plan.cell, tool_mass_kg=0.0))
    rendered = render(bare, "rapid")
    assert [w for w in rendered.warnings if "no tool mass" in w]
    assert b"! WARNING: tool load is a placeholder" in rendered.files["SYNTH_PART_1.mod"]
    kuka = make_plan(20)
    src = emit(kuka, "krl")
    assert b"\r\n$LOAD = PP_LOAD\r\n" in src["SYNTH_PART_1.src"]
    assert b"DECL LOAD PP_LOAD={M 45.000,CM {X 100.000,Y 0.000,Z 150.000,A 0.0000,B 0.0000,C 0.0000}," in (
        src["SYNTH_PART_1.dat"])
    bare = dataclasses.replace(kuka, cell=dataclasses.replace(kuka.cell, tool_mass_kg=0.0))
    rendered = render(bare, "krl")
    assert [w for w in rendered.warnings if "$LOAD is not set" in w]
    assert b"$LOAD =" not in rendered.files["SYNTH_PART_1.src"]
    assert HOSTILE not in "".join(rendered.warnings)


def test_postproc_emit_is_the_stage_function_even_after_the_package_is_imported() -> None:
    import postproc
    import postproc.emit.krl  # noqa: F401  (binds the package to postproc.emit)

    plan = make_plan(20)
    assert postproc.emit(plan, "joints") == emit(plan, "joints")


def test_feeds_above_the_controller_limit_are_warned_about() -> None:
    plan = make_plan(30)
    feed = plan.toolpath.feed.copy()
    feed[5:9] = 2.5  # m/s = 150 000 mm/min; motion 8 (index 7) is a rapid, a segment start
    tp = dataclasses.replace(plan.toolpath, feed=feed)
    rendered = render(dataclasses.replace(plan, toolpath=tp), "krl")
    assert rendered.warnings == (
        "3 motions are programmed faster than KRC4's path speed limit of 2000 mm/s (first: motion 6, "
        "line 20, 150000 mm/min); the controller will run them slower",
    )
    assert render(make_plan(30), "krl").warnings == ()


def test_a_broken_plugin_is_a_target_error_not_a_crash(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "broken_post.py").write_text(
        "from postproc.emit.targets import Target\n"
        "class NeedsArgs(Target):\n    name = 'needs'\n    def __init__(self, x):\n        pass\n"
        "class NotATarget:\n    pass\n")
    info = tmp_path / "broken_post-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-post\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[postproc.targets]\nneeds = broken_post:NeedsArgs\nalien = broken_post:NotATarget\n"
        "missing = broken_post_nowhere:X\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    with pytest.raises(TargetError, match="target 'needs' .* cannot be created"):
        get_target("needs")
    with pytest.raises(TargetError, match="target 'alien' .* is not a postproc Target"):
        get_target("alien")
    with pytest.raises(TargetError, match="target 'missing' .* cannot be loaded: No module named"):
        get_target("missing")
    listing = describe(["krl", "needs"])
    assert listing.startswith("  krl      KUKA KRL for KRC4") and "  needs    (cannot be loaded: " in listing
    sys.modules.pop("broken_post", None)


def test_the_joints_table_is_never_split() -> None:
    plan = make_plan(200, seed=4)
    assert render(plan, "joints", max_lines=60).files == render(plan, "joints").files
    assert render(plan, "joints", max_lines=60).warnings == ()
