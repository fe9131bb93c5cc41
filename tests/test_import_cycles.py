"""No import circles among the package's modules (``scripts/check_imports.py``): none is allowed.

Type-only imports (under ``TYPE_CHECKING``) count, as the script explains; a new cycle fails with
the modules that form it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "check_imports.py"


def cycles(*options: str) -> set[tuple[str, ...]]:
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--json", *options], capture_output=True, text=True, cwd=ROOT
    )
    assert out.returncode in (0, 1), out.stderr
    found = {tuple(c) for c in json.loads(out.stdout)["cycles"]}
    assert (out.returncode == 1) == bool(found)
    return found


def test_the_package_has_no_import_cycle():
    found = cycles()
    assert not found, "import cycles: " + "; ".join(" -> ".join((*c, c[0])) for c in sorted(found))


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
