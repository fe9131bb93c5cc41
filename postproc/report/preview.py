"""The 3D preview: one self-contained HTML page of the robot on the path (``--preview FILE.html``).

The page inlines plotly.js from the ``plotly`` package (the optional extra ``preview``; imported only
here) and its own script and style (``preview_page/``), and the data of ``preview_data`` as JSON
with the large arrays as base64 little-endian typed arrays. It opens from a file with no network
access and no server. What it shows is described in the README (section "3D preview").

The page's data can be read back with :func:`read_payload` (the tests check it against the
kinematics, and a user's script may too).
"""

from __future__ import annotations

import base64
import json
import os
import re
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from postproc.errors import TargetError
from postproc.optimise.plan import REASONS, Reason
from postproc.report.atomic import write_bytes_atomic
from postproc.report.plot import BASELINE_STYLES, REASON_COLOURS, gamma_line_xy
from postproc.report.preview_data import PreviewData, preview_data

if TYPE_CHECKING:
    from postproc.optimise.plan import Plan
    from postproc.report.preview_collision import PoseClearance
    from postproc.report.preview_shapes import Solid

#: Version of the page's data layout (``read_payload`` refuses others).
PAYLOAD_VERSION = 1
_DATA_RE = re.compile(r'<script type="application/json" id="preview-data">(.*?)</script>', re.S)


def _plotly_js() -> tuple[str, str]:
    """``(plotly.min.js source, plotly.js version)`` from the installed plotly package."""
    try:
        from plotly.offline import get_plotlyjs, get_plotlyjs_version
    except ImportError as err:
        raise TargetError(
            "--preview needs plotly, which is not installed: pip install 'postproc[preview]'"
        ) from err
    return get_plotlyjs(), get_plotlyjs_version()


def _asset(name: str) -> str:
    return resources.files("postproc.report").joinpath("preview_page", name).read_text(encoding="utf-8")


def _b64(arr: NDArray[Any], dtype: str) -> dict[str, Any]:
    """A typed array for the page: ``{"dtype", "shape", "b64"}``, little-endian."""
    a = np.ascontiguousarray(np.asarray(arr), dtype=np.dtype(dtype).newbyteorder("<"))
    return {"dtype": dtype, "shape": list(a.shape), "b64": base64.b64encode(a.tobytes()).decode("ascii")}


def decode_array(entry: dict[str, Any]) -> NDArray[Any]:
    """The inverse of the page encoding of one array."""
    raw = base64.b64decode(entry["b64"])
    return np.frombuffer(raw, dtype=np.dtype(entry["dtype"]).newbyteorder("<")).reshape(entry["shape"])


def _solid(s: Solid) -> dict[str, Any]:
    return {"name": s.name, "frame": s.frame, "colour": s.colour,
            "vertices": _b64(s.vertices, "f4"), "faces": _b64(s.faces, "i4")}


def _bounds(data: PreviewData) -> list[list[float]]:
    """Axis ranges of the scene, m, fixed so that the view does not rescale as the robot moves: the
    path, the static solids, the base, and every frame origin of both robots at every shown point
    grown by the reach of the solids on that frame."""
    n_frames = data.frames.shape[1]
    reach = np.zeros(n_frames)
    for s in data.solids:
        if s.vertices.size and 0 <= s.frame < n_frames:
            reach[s.frame] = max(reach[s.frame], float(np.linalg.norm(s.vertices, axis=1).max()))
    origins = np.concatenate([data.frames[:, :, :3, 3], data.ghost_frames[:, :, :3, 3]])  # (2K, L, 3)
    pts = [data.path_xyz, np.zeros((1, 3)), *(s.vertices.astype(np.float64) for s in data.static_solids),
           (origins - reach[None, :, None]).reshape(-1, 3), (origins + reach[None, :, None]).reshape(-1, 3)]
    allp = np.concatenate(pts)
    allp = allp[np.all(np.isfinite(allp), axis=1)]
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    lo[2] = min(lo[2], 0.0)
    return [[float(a), float(b)] for a, b in zip(lo, hi, strict=True)]


def _baseline_label(name: str) -> str:
    return BASELINE_STYLES[name][0] if name in BASELINE_STYLES else name


def payload(data: PreviewData) -> dict[str, Any]:
    """The page's data as a JSON-ready dict (large arrays as base64 typed arrays)."""
    starts = data.segment_starts
    lines: dict[str, Any] = {}
    for name, gamma in data.gamma_lines.items():
        x, y = gamma_line_xy(gamma, starts)
        label, colour, dash = ("plan", "#ffffff", "-") if name == "plan" else BASELINE_STYLES.get(
            name, (name, "#607d8b", "-."))
        lines[name] = {"label": label, "colour": colour, "dash": {"-": "solid", "--": "dash", ":": "dot"}
                       .get(dash, "dashdot"), "x": _b64(x, "f4"), "y": _b64(y, "f4")}
    frames = np.asarray(data.frames)[:, :, :3, :].reshape(len(data), -1, 12)  # rows of R | t
    ghost = np.asarray(data.ghost_frames)[:, :, :3, :].reshape(len(data), -1, 12)
    counts = np.bincount(data.map_reason.ravel(), minlength=len(REASONS))
    reasons = [{"code": c, "name": name, "colour": "#{:02x}{:02x}{:02x}".format(*REASON_COLOURS[name]),
                "cells": int(counts[c])} for c, name in enumerate(REASONS) if c != Reason.FEASIBLE]
    return {
        "version": PAYLOAD_VERSION,
        "title": data.title, "robot": data.robot, "index": data.index, "objective": data.objective,
        "joint_names": list(data.joint_names),
        "n_points": int(data.path_xyz.shape[0]),
        "path": {"xyz": _b64(data.path_xyz, "f4"), "kappa": _b64(data.path_kappa, "f4")},
        "segment_starts": data.segment_starts.tolist(),
        "reconfigurations": data.reconfigurations.tolist(),
        "weakest": data.weakest,
        "shown": _b64(data.shown, "i4"),
        "frames": _b64(frames, "f4"),
        "ghost_name": data.ghost_name,
        "ghost_label": _baseline_label(data.ghost_name) if data.ghost_name else None,
        "ghost_frames": _b64(ghost, "f4"),
        "q_deg": _b64(np.rad2deg(data.q), "f8"),
        "ghost_q_deg": _b64(np.rad2deg(data.ghost_q), "f8"),
        "gamma_deg": _b64(np.rad2deg(data.gamma), "f8"),
        "ghost_gamma_deg": _b64(np.rad2deg(data.ghost_gamma), "f8"),
        "kappa": _b64(data.kappa, "f8"),
        "ghost_kappa": _b64(data.ghost_kappa, "f8"),
        "line": _b64(data.line, "i4"),
        "cl_text": list(data.cl_text),
        "clearance_mm": None if data.clearance is None else _b64(data.clearance.smallest() * 1e3, "f8"),
        "clearance": None if data.clearance is None else _clearance(data.clearance),
        "ghost_clearance": None if data.ghost_clearance is None else _clearance(data.ghost_clearance),
        "solids": [_solid(s) for s in data.solids],
        "static_solids": [_solid(s) for s in data.static_solids],
        "bounds": _bounds(data),
        "map": {
            "kappa": _b64(data.map_kappa, "f4"), "reason": _b64(data.map_reason, "u1"),
            "point_edges": data.map_point_edges.tolist(),
            "gamma_edges_deg": np.rad2deg(data.map_gamma_edges).round(6).tolist(),
            "all_reasons": reasons,
            "reasons": [r for r in reasons if r["cells"]],
            "lines": lines,
        },
    }


def _clearance(c: PoseClearance) -> dict[str, Any]:
    """The shown poses' clearance per obstacle for the page: ``mm (K, n)``, the nearest part of
    each ``part (K, n)`` (index into ``parts``, −1: none), and ``exact_below_mm``, from which on a
    value is a lower bound (None: every value is resolved)."""
    exact = round(c.exact_below * 1e3, 6) if np.isfinite(c.exact_below) else None
    return {"obstacles": list(c.obstacles), "parts": list(c.parts), "mm": _b64(c.clearance * 1e3, "f8"),
            "part": _b64(c.part, "i4"), "exact_below_mm": exact}


def _script_json(obj: Any) -> str:
    """JSON safe inside a ``<script>`` element: every ``<`` escaped as ``\\u003c`` (still valid JSON),
    so no text of the CL file can close the element or open a comment."""
    text = json.dumps(obj, ensure_ascii=True, allow_nan=False, separators=(",", ":"))
    return text.replace("<", "\\u003c")


def render_page(data: PreviewData) -> bytes:
    """The self-contained HTML page for ``data``."""
    plotly_js, plotly_version = _plotly_js()
    if "</script" in plotly_js.lower():  # never expected; it would end the inline script
        raise TargetError("--preview: the installed plotly.js cannot be inlined (contains '</script')")
    page = _asset("page.html")
    parts = {
        "{{TITLE}}": _html_text(f"postproc preview: {data.title}"),
        "{{STYLE}}": _asset("page.css"),
        "{{PLOTLY_VERSION}}": plotly_version,
        "{{DATA}}": _script_json(payload(data)),
        "{{PAGE_JS}}": _asset("page.js"),
        "/*{{PLOTLY_JS}}*/": plotly_js,
    }
    # One pass, so that no substituted text is searched again.
    pattern = re.compile("|".join(re.escape(k) for k in parts))
    html = pattern.sub(lambda m: parts[m.group(0)], page)
    return html.encode("utf-8")


def _html_text(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def check_preview_target(path: str | os.PathLike[str]) -> None:
    """Raise ``TargetError`` unless ``path`` names an .html file and plotly is installed."""
    target = Path(path)
    if target.suffix.lower() not in (".html", ".htm"):
        raise TargetError(f"--preview {target}: expected an .html file name")
    _plotly_js()


def write_preview(plan: Plan, path: str | os.PathLike[str], *, source_text: str | None = None,
                  static_solids: tuple[Solid, ...] = (),
                  clearance: Callable[[NDArray[np.float64]], PoseClearance] | None = None) -> Path:
    """Write the preview page of ``plan`` to ``path`` atomically: with the cell's obstacles and the
    clearance of the collision model unless ``static_solids`` / ``clearance`` are given. Raises
    ``TargetError`` without plotly (with the install command) or for a name that does not end in
    .html/.htm."""
    target = Path(path)
    check_preview_target(target)
    from postproc.report.preview_collision import clearance_function, obstacle_solids

    if not static_solids:
        static_solids = obstacle_solids(plan.cell)
    if clearance is None:
        clearance = clearance_function(plan)
    data = preview_data(plan, source_text=source_text, static_solids=static_solids, clearance=clearance)
    return write_bytes_atomic(target, render_page(data))


def read_payload(html: str | bytes) -> dict[str, Any]:
    """The data of a preview page, as :func:`payload` wrote it."""
    text = html.decode("utf-8") if isinstance(html, bytes) else html
    match = _DATA_RE.search(text)
    if match is None:
        raise ValueError("not a postproc preview page: no preview-data element")
    obj: dict[str, Any] = json.loads(match.group(1))
    if obj.get("version") != PAYLOAD_VERSION:
        raise ValueError(f"preview data version {obj.get('version')}, expected {PAYLOAD_VERSION}")
    return obj
