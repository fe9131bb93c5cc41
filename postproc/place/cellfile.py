"""The placed cell file: the input cell file with ``[workpiece]``'s placement replaced, every comment
and every other key kept as written, and the search's figures as a comment block.

The edit goes through tomlkit, a style-preserving TOML library: it replaces the values of
``xyz_mm`` and ``abc_deg`` (or ``quaternion``) wherever and however the file writes the table
(a ``[workpiece]`` header, an inline table, dotted keys), keeps the comments on those lines, and
writes everything else back byte for byte. Relative paths (``robot``, ``[[obstacles]] mesh``) are
rewritten when the new file lives in another directory, so that they still name the same files.
The comment block (lines starting ``COMMENT``) goes right above the ``[workpiece]`` header, or at
the end of the file when the table has no header of its own; a block of an earlier run is removed
first, so placing a placed cell again does not pile them up. The result is checked: read as TOML
it must hold exactly the input's data with the new placement.
"""

from __future__ import annotations

import os
import re
import tomllib
from pathlib import Path
from typing import Any

import tomlkit

from postproc.errors import CellError
from postproc.place.written import Written

COMMENT = "# postproc place | "
_HEADER = re.compile(r"^[ \t]*\[[ \t]*workpiece[ \t]*\][ \t]*(#.*)?$")
_PATH_SUFFIXES = (".toml", ".urdf")


def _moved(ref: str, source_dir: Path, output_dir: Path) -> str:
    """A relative path of the input cell, as seen from ``output_dir``."""
    p = Path(ref)
    if p.is_absolute():
        return ref
    return Path(os.path.relpath((source_dir / p).resolve(), output_dir.resolve())).as_posix()


def placed_text(
    text: str,
    placement: Written,
    comment: list[str],
    source_dir: Path,
    output_dir: Path,
    file: str = "<cell>",
) -> tuple[str, list[str]]:
    """``(the placed cell file's text, the relative paths that were rewritten)`` for the cell file
    ``text`` that lives in ``source_dir`` and will be written to ``output_dir``; ``comment`` the
    block's lines (without the ``COMMENT`` prefix)."""
    lines = [ln for ln in text.splitlines(keepends=True) if not ln.lstrip().startswith(COMMENT.strip())]
    text = "".join(lines)
    try:
        doc = tomlkit.parse(text)
    except Exception as err:  # tomlkit's parse errors; the loader has read this file already
        raise CellError(file, "", f"cannot edit the cell file: {err}") from None
    wp = doc.get("workpiece")
    if wp is None or not hasattr(wp, "__setitem__"):
        raise CellError(file, "workpiece", "missing: nothing to replace")
    wp["xyz_mm"] = [float(v) for v in placement.xyz_mm]
    if placement.quaternion is not None:
        if "abc_deg" in wp:
            del wp["abc_deg"]
        wp["quaternion"] = [float(v) for v in placement.quaternion]
    else:
        assert placement.abc_deg is not None
        if "quaternion" in wp:
            del wp["quaternion"]
        wp["abc_deg"] = [float(v) for v in placement.abc_deg]
    moved: list[str] = []
    if source_dir.resolve() != output_dir.resolve():
        robot = doc.get("robot")
        if isinstance(robot, str) and Path(robot).suffix.lower() in _PATH_SUFFIXES:
            new = _moved(robot, source_dir, output_dir)
            if new != robot:
                doc["robot"] = new
                moved.append(f"robot: {robot} -> {new}")
        obstacles = doc.get("obstacles")
        if isinstance(obstacles, list):
            for ob in obstacles:
                mesh = ob.get("mesh") if hasattr(ob, "get") else None
                if isinstance(mesh, str):
                    new = _moved(mesh, source_dir, output_dir)
                    if new != mesh:
                        ob["mesh"] = new
                        moved.append(f"mesh: {mesh} -> {new}")
    body = tomlkit.dumps(doc)
    notes = [f"relative path rewritten for this file's folder: {m}" for m in moved]
    block = "".join(f"{COMMENT}{line}".rstrip() + "\n" for line in [*comment, *notes])
    out_lines = body.splitlines(keepends=True)
    heads = [i for i, ln in enumerate(out_lines) if _HEADER.match(ln.rstrip("\r\n"))]
    if len(heads) == 1:
        i = heads[0]
        out = "".join(out_lines[:i]) + block + "".join(out_lines[i:])
    else:
        out = body + ("" if body.endswith("\n") or not body else "\n") + block
    _check(text, out, placement, file, moved)
    return out, moved


def _check(before: str, after: str, placement: Written, file: str, moved: list[str]) -> None:
    """The placed text must hold the input's data with only the placement (and moved paths)
    changed."""
    old: dict[str, Any] = tomllib.loads(before)
    new: dict[str, Any] = tomllib.loads(after)
    old_wp = dict(old["workpiece"])
    old_wp.pop("abc_deg", None)
    old_wp.pop("quaternion", None)
    old_wp["xyz_mm"] = list(placement.xyz_mm)
    if placement.quaternion is not None:
        old_wp["quaternion"] = list(placement.quaternion)
    else:
        old_wp["abc_deg"] = list(placement.abc_deg or ())
    old["workpiece"] = old_wp
    if moved:
        old["robot"] = new.get("robot", old.get("robot"))
        for a, b in zip(old.get("obstacles", []), new.get("obstacles", []), strict=False):
            if "mesh" in a:
                a["mesh"] = b.get("mesh")
    if new != old:
        raise CellError(
            file, "workpiece", "internal error: the placed cell file does not read back as written"
        )
