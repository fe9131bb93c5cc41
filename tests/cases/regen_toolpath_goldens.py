"""Regenerate the parse goldens ``tests/cases/<name>.toolpath.json`` on purpose (then read the diff).

    python tests/cases/regen_toolpath_goldens.py           # every tests/cases/*.cls
    python tests/cases/regen_toolpath_goldens.py NAME ...  # only these cases

The golden is compact and readable: one string per motion, event and operation, numbers with
fixed decimals (mm, mm/min, unit axes with 7 decimals), so that a change of the reader shows up as
a readable line diff. ``tests/test_cl_goldens.py`` compares ``golden_of(read_toolpath(case))``
with the file.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent


def _f(v: float, nd: int) -> str:
    s = f"{v:.{nd}f}"
    return s[1:] if s.startswith("-") and float(s) == 0 else s


def golden_of(toolpath: Any) -> dict[str, Any]:
    """The golden dictionary of a ToolPath (JSON types only)."""
    from postproc.cl.toolpath import MOTION_KINDS, STOP_NAMES

    tp = toolpath
    motions = []
    for k in range(len(tp)):
        x, y, z = (_f(v * 1e3, 4) for v in tp.xyz[k])
        i, j, kk = (_f(v, 7) for v in tp.axis[k])
        feed = "-" if np.isnan(tp.feed[k]) else _f(tp.feed[k] * 60e3, 3)
        # a stop or a dwell (drilling cycles) is written only where there is one
        stop = f" stop {STOP_NAMES[int(tp.stop[k])]}" if tp.stop[k] else ""
        dwell = f" dwell {_f(tp.dwell[k], 3)}s" if tp.dwell[k] else ""
        motions.append(
            f"L{int(tp.line[k])} {MOTION_KINDS[int(tp.kind[k])]} op{int(tp.op[k])} "
            f"xyz {x} {y} {z} axis {i} {j} {kk} F {feed}{stop}{dwell}"
        )
    operations = []
    for op in tp.operations:
        T = op.wobj_T_mcs
        rows = [
            "[" + " ".join(_f(T[r, c] * (1e3 if c == 3 else 1.0), 7 if c < 3 else 4) for c in range(4)) + "]"
            for r in range(3)
        ]
        operations.append(
            f"{op.name!r} tool {op.tool!r} T{op.tool_number} line {op.line} wobj_T_mcs(mm) " + " ".join(rows)
        )
    events = [
        f"L{e.line} before {e.before} {e.kind} {e.text!r} {json.dumps(e.data, sort_keys=True)}"
        for e in tp.events
    ]
    return {
        "source": tp.source,
        "units": tp.units,
        "part_name": tp.part_name,
        "motions": motions,
        "operations": operations,
        "events": events,
        "warnings": list(tp.warnings),
    }


def golden_path(case: Path) -> Path:
    return case.with_name(case.stem + ".toolpath.json")


def render(golden: dict[str, Any]) -> str:
    return json.dumps(golden, indent=1, ensure_ascii=False) + "\n"


def regenerate(case: Path) -> Path:
    from postproc.cl.reader import read_toolpath

    tp = read_toolpath(case, name=case.name)
    out = golden_path(case)
    out.write_text(render(golden_of(tp)), encoding="utf-8")
    return out


def main(argv: list[str]) -> None:
    if any(a.startswith("-") for a in argv):  # no options: --help must not start regenerating
        print(__doc__)
        raise SystemExit(0 if argv in (["-h"], ["--help"]) else 2)
    cases = [HERE / f"{n.removesuffix('.cls')}.cls" for n in argv] if argv else sorted(HERE.glob("*.cls"))
    missing = [c.name for c in cases if not c.is_file()]
    if missing:
        raise SystemExit(f"regen_toolpath_goldens: no such case in tests/cases: {', '.join(missing)}")
    for case in cases:
        print(f"wrote {regenerate(case)}")


if __name__ == "__main__":
    main(sys.argv[1:])
