"""Distance fields kept on disk between runs, keyed by their content.

``cached_field(vertices, faces, spacing, band, coarse_band=...) -> DistanceField``: the same field as
``field.build_field`` with those arguments, read from the cache when an earlier run built it and
built (then stored) otherwise. A part or a fixture mesh usually stays the same from one run to the
next while the CL file changes, and its field takes seconds to build (a 200k-triangle part about
1.5 s), the largest fixed cost of a run with obstacles.

* **The key** is a SHA-256 over everything the field depends on: the mesh's vertex and face arrays
  (their bytes, dtype and shape), the grid spacing, the bands and the coarse factor, and the code
  that builds it (this module's and ``field.py``'s source bytes, numpy's and scipy's versions). A
  changed mesh, grid or algorithm gives another key, so a stale field cannot be served. The file
  stores its key again; a file whose stored key, dtype or shape does not match is not used (it is
  rebuilt and replaced).
* **Concurrent runs**: a field is written to a temporary file in the cache folder and renamed onto
  its name (atomic on one file system), so a reader sees a whole file or none; two runs that build
  the same field at once both write a whole file and the last rename wins (the same content).
* **Bounded**: after a write the folder is trimmed to ``LIMIT_BYTES`` by dropping the files least
  recently used (a hit refreshes its file's time).
* **Where / off**: the folder is ``$POSTPROC_CACHE_DIR/fields`` (default ``$XDG_CACHE_HOME/postproc``
  or ``~/.cache/postproc``); ``POSTPROC_FIELD_CACHE=off`` (or ``0``, ``false``, ``no``) switches the
  cache off. A folder that cannot be written leaves the run as it is (the field is built, nothing
  stored).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import scipy
from numpy.typing import NDArray

from postproc.collision import field as field_module
from postproc.collision.field import DistanceField, build_field

FORMAT = b"postproc distance field 1"
LIMIT_BYTES = 2 * 1024**3  # the cache folder is trimmed to this after each write
STALE_TMP_S = 3600.0  # a temporary file this old is a killed run's: removed when trimming
_OFF = {"0", "off", "false", "no"}
_CODE: bytes | None = None


def enabled() -> bool:
    """False when ``POSTPROC_FIELD_CACHE`` switches the cache off."""
    return os.environ.get("POSTPROC_FIELD_CACHE", "").strip().lower() not in _OFF


def folder() -> Path:
    """The cache folder (not created here)."""
    root = os.environ.get("POSTPROC_CACHE_DIR")
    if root:
        return Path(root) / "fields"
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "postproc" / "fields"


def code_version() -> bytes | None:
    """A digest of the code that builds a field: this module, ``field.py``, numpy's and scipy's
    versions (any change to them keys every field anew); None where the sources cannot be read
    (an install without them: then nothing is cached)."""
    global _CODE
    if _CODE is None:
        h = hashlib.sha256(FORMAT)
        try:
            for src in (Path(field_module.__file__), Path(__file__)):
                h.update(src.read_bytes())
        except (OSError, TypeError):
            _CODE = b""
            return None
        h.update(np.__version__.encode())
        h.update(scipy.__version__.encode())
        _CODE = h.digest()
    return _CODE or None


def field_key(
    vertices: NDArray[np.float64],
    faces: NDArray[np.int64],
    spacing: float,
    band: float,
    coarse_band: float,
    coarse_factor: int,
) -> str:
    """The hex SHA-256 of everything ``build_field`` reads (module docstring); the code's digest
    must be known (``code_version``)."""
    code = code_version()
    if code is None:
        raise RuntimeError("the field builder's sources cannot be read: no cache key")
    h = hashlib.sha256(code)
    for arr in (vertices, faces):
        h.update(str(arr.dtype).encode() + repr(arr.shape).encode())
        h.update(np.ascontiguousarray(arr).tobytes())
    h.update(np.array([spacing, band, coarse_band, float(coarse_factor)], dtype=np.float64).tobytes())
    return h.hexdigest()


def cached_field(
    vertices: NDArray[np.float64],
    faces: NDArray[np.integer],
    spacing: float,
    band: float,
    *,
    coarse_band: float = 0.0,
    coarse_factor: int = 4,
) -> DistanceField:
    """``build_field(vertices, faces, spacing, band, coarse_band=, coarse_factor=)``, from the
    cache when it holds this field (module docstring)."""
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64)
    if not enabled() or code_version() is None:
        return build_field(V, F, spacing, band, coarse_band=coarse_band, coarse_factor=coarse_factor)
    key = field_key(V, F, float(spacing), float(band), float(coarse_band), int(coarse_factor))
    path = folder() / f"{key}.npz"
    got = _load(path, key)
    if got is not None:
        with contextlib.suppress(OSError):
            os.utime(path)  # recently used
        return got
    built = build_field(V, F, spacing, band, coarse_band=coarse_band, coarse_factor=coarse_factor)
    _store(path, key, built)
    return built


def _arrays(f: DistanceField, prefix: str) -> dict[str, NDArray[np.generic]]:
    out: dict[str, NDArray[np.generic]] = {
        prefix + "L": f.L,
        prefix + "origin": f.origin,
        prefix + "lo": f.lo,
        prefix + "hi": f.hi,
        prefix + "scalars": np.array([f.h, f.delta, float(f.closed)], dtype=np.float64),
    }
    if f.coarse is not None:
        out.update(_arrays(f.coarse, prefix + "c_"))
    return out


def _field(data: dict[str, NDArray[np.generic]], prefix: str) -> DistanceField:
    L = data[prefix + "L"]
    vecs = [np.asarray(data[prefix + k], dtype=np.float64) for k in ("origin", "lo", "hi")]
    s = np.asarray(data[prefix + "scalars"], dtype=np.float64)
    if L.dtype != np.float32 or L.ndim != 3 or any(v.shape != (3,) for v in vecs) or s.shape != (3,):
        raise ValueError("malformed field")
    coarse = _field(data, prefix + "c_") if prefix + "c_L" in data else None
    return DistanceField(
        L=np.asarray(L), origin=vecs[0], h=float(s[0]), lo=vecs[1], hi=vecs[2], delta=float(s[1]),
        closed=bool(s[2]), coarse=coarse,
    )


def _load(path: Path, key: str) -> DistanceField | None:
    """The field stored at ``path`` if it is whole and carries ``key``; None otherwise."""
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        if str(data.pop("key")) != key:
            return None
        return _field(data, "")
    except FileNotFoundError:
        return None
    except Exception:  # noqa: BLE001 - a damaged or foreign file is rebuilt, never served
        return None


def _store(path: Path, key: str, f: DistanceField) -> None:
    """Write ``f`` to a temporary file beside ``path`` and rename it onto ``path``; then trim the
    folder. A folder that cannot be written is left alone (the run goes on without the cache)."""
    tmp: str | None = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".npz", dir=path.parent)
        with os.fdopen(fd, "wb") as fh:
            arrays: dict[str, Any] = {"key": np.array(key), **_arrays(f, "")}
            np.savez(fh, **arrays)
        os.replace(tmp, path)
        tmp = None
        _trim(path.parent, LIMIT_BYTES)
    except OSError:
        pass
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def _trim(where: Path, limit: int) -> None:
    """Drop the least recently used fields until the folder holds at most ``limit`` bytes."""
    files = []
    now = time.time()
    for p in where.glob("*.npz"):
        with contextlib.suppress(OSError):
            st = p.stat()
            if p.name.startswith(".tmp-"):  # another run's write in progress, or one killed midway
                if now - st.st_mtime > STALE_TMP_S:
                    p.unlink()
                continue
            files.append((st.st_mtime, st.st_size, p))
    total = sum(s for _, s, _ in files)
    for _, size, p in sorted(files, key=lambda x: x[0]):
        if total <= limit:
            break
        with contextlib.suppress(OSError):
            p.unlink()
        total -= size
