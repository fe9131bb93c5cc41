"""No import circles among the package's modules (``scripts/check_imports.py``), except the known
ones listed here, which the optimiser's stage pipeline (issue 14, phase 2) removes.

The list may only shrink: a new cycle fails, and so does a listed cycle that no longer exists (then
delete it from the list). Type-only imports (under ``TYPE_CHECKING``) count, as the script explains.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "check_imports.py"

#: The helper modules of ``optimise.search`` (assemble, baselines, choose, failure, safe, turns)
#: take the running ``_Optimiser`` (a type-only import back into search) and search calls into
#: them. All of them are removed by the stage pipeline (issue 14, phase 2); ``safe`` came with the
#: safe-motion work (issue 11) in the same pattern, ``collide`` with the collision search (issue 12).
KNOWN_CYCLES: frozenset[tuple[str, ...]] = frozenset(
    {
        ("postproc.optimise.assemble", "postproc.optimise.search"),
        ("postproc.optimise.assemble", "postproc.optimise.search", "postproc.optimise.failure"),
        ("postproc.optimise.assemble", "postproc.optimise.search", "postproc.optimise.safe"),
        ("postproc.optimise.baselines", "postproc.optimise.search"),
        ("postproc.optimise.choose", "postproc.optimise.search"),
        ("postproc.optimise.choose", "postproc.optimise.search", "postproc.optimise.safe"),
        ("postproc.optimise.failure", "postproc.optimise.search"),
        ("postproc.optimise.safe", "postproc.optimise.search"),
        ("postproc.optimise.search", "postproc.optimise.turns"),
        ("postproc.optimise.assemble", "postproc.optimise.search", "postproc.optimise.collide"),
        ("postproc.optimise.assemble", "postproc.optimise.search", "postproc.optimise.failure",
         "postproc.optimise.collide"),
        ("postproc.optimise.choose", "postproc.optimise.search", "postproc.optimise.collide"),
        ("postproc.optimise.choose", "postproc.optimise.search", "postproc.optimise.failure",
         "postproc.optimise.collide"),
        ("postproc.optimise.collide", "postproc.optimise.search"),
        ("postproc.optimise.collide", "postproc.optimise.search", "postproc.optimise.failure"),
        ("postproc.optimise.assemble", "postproc.optimise.search",
         "postproc.optimise.safe", "postproc.optimise.collide"),
        ("postproc.optimise.choose", "postproc.optimise.search",
         "postproc.optimise.safe", "postproc.optimise.collide"),
        ("postproc.optimise.collide", "postproc.optimise.search", "postproc.optimise.safe"),
    }
)


def cycles(*options: str) -> set[tuple[str, ...]]:
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--json", *options], capture_output=True, text=True, cwd=ROOT
    )
    assert out.returncode in (0, 1), out.stderr
    found = {tuple(c) for c in json.loads(out.stdout)["cycles"]}
    assert (out.returncode == 1) == bool(found)
    return found


def test_no_import_cycles_beyond_the_known_ones():
    found = cycles()
    new = found - KNOWN_CYCLES
    gone = KNOWN_CYCLES - found
    assert not new, f"new import cycles: {sorted(new)}"
    assert not gone, f"these import cycles are gone, delete them from KNOWN_CYCLES: {sorted(gone)}"


def test_runtime_imports_alone_have_no_cycle():
    assert cycles("--runtime-only") == set()


def test_the_script_finds_a_cycle_and_its_kinds(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from pkg.sub import a\n")  # a package's own module
    (pkg / "sub" / "a.py").write_text("from . import b\n")
    (pkg / "sub" / "b.py").write_text("def f():\n    from pkg.sub.c import g\n")  # deferred
    (pkg / "sub" / "c.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..sub import a\ndef g(): ...\n"
    )
    (pkg / "d.py").write_text("import pkg.sub.a\nimport os\n")
    out = subprocess.run([sys.executable, str(SCRIPT), str(pkg)], capture_output=True, text=True)
    assert out.returncode == 1
    assert "pkg.sub.a -> pkg.sub.b -> pkg.sub.c -> pkg.sub.a" in out.stdout
    assert "sub/b.py:2: imports pkg.sub.c (deferred)" in out.stdout
    assert "sub/c.py:3: imports pkg.sub.a (type)" in out.stdout
    runtime = subprocess.run(
        [sys.executable, str(SCRIPT), "--runtime-only", str(pkg)], capture_output=True, text=True
    )
    assert runtime.returncode == 0 and "no import cycles among 6 modules" in runtime.stdout
