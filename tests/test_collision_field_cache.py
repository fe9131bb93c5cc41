"""The distance fields kept on disk between runs (``postproc.collision.fieldcache``): a hit is the
very field a build gives; anything the field depends on (the mesh, the grid, the bands, the code)
gives another key; a damaged or foreign file is never served; concurrent writers leave one whole
file; the folder stays bounded; ``POSTPROC_FIELD_CACHE=off`` switches it off."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import numpy as np
import pytest
import trimesh

from postproc.collision import fieldcache
from postproc.collision.field import DistanceField, build_field

SPACING, BAND, COARSE = 0.01, 0.05, 0.2


@pytest.fixture
def cache_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("POSTPROC_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("POSTPROC_FIELD_CACHE", raising=False)
    return tmp_path / "fields"


@pytest.fixture
def builds(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Counts the fields the cache builds (rather than reads)."""
    calls: list[int] = []

    def counting(*args: object, **kw: object) -> DistanceField:
        calls.append(1)
        return build_field(*args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(fieldcache, "build_field", counting)
    return calls


def mesh(shift: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    m = trimesh.creation.box(extents=(0.2, 0.1, 0.05))
    return np.asarray(m.vertices) + shift, np.asarray(m.faces, dtype=np.int64)


def same(a: DistanceField, b: DistanceField) -> None:
    assert np.array_equal(a.L, b.L) and a.L.dtype == b.L.dtype
    for k in ("origin", "lo", "hi"):
        assert np.array_equal(getattr(a, k), getattr(b, k))
    assert (a.h, a.delta, a.closed) == (b.h, b.delta, b.closed)
    assert (a.coarse is None) == (b.coarse is None)
    if a.coarse is not None and b.coarse is not None:
        same(a.coarse, b.coarse)


def test_a_hit_is_the_field_a_build_gives(cache_dir: Path, builds: list[int]) -> None:
    V, F = mesh()
    fresh = build_field(V, F, SPACING, BAND, coarse_band=COARSE)
    first = fieldcache.cached_field(V, F, SPACING, BAND, coarse_band=COARSE)
    second = fieldcache.cached_field(V, F, SPACING, BAND, coarse_band=COARSE)
    assert len(builds) == 1  # the second came from the file
    same(first, fresh)
    same(second, fresh)
    assert len(list(cache_dir.glob("*.npz"))) == 1


@pytest.mark.parametrize("change", ["vertex", "faces", "spacing", "band", "coarse_band", "code"])
def test_anything_the_field_depends_on_gives_another_key(
    change: str, cache_dir: Path, builds: list[int], monkeypatch: pytest.MonkeyPatch
) -> None:
    V, F = mesh()
    fieldcache.cached_field(V, F, SPACING, BAND, coarse_band=COARSE)
    spacing, band, coarse = SPACING, BAND, COARSE
    if change == "vertex":
        V = V.copy()
        V[0, 0] += 1e-9
    elif change == "faces":
        F = F[:, [0, 2, 1]]  # the same triangles, the other orientation
    elif change == "spacing":
        spacing = SPACING * 0.999
    elif change == "band":
        band = BAND + 0.01
    elif change == "coarse_band":
        coarse = COARSE + 0.01
    else:
        monkeypatch.setattr(fieldcache, "_CODE", b"another version of the code")
    got = fieldcache.cached_field(V, F, spacing, band, coarse_band=coarse)
    assert len(builds) == 2
    same(got, build_field(V, F, spacing, band, coarse_band=coarse))
    assert len(list(cache_dir.glob("*.npz"))) == 2


def test_the_code_version_covers_the_field_builder() -> None:
    src = Path(fieldcache.field_module.__file__).read_bytes()
    assert src  # the digest reads the builder's own source
    key = fieldcache.field_key(*mesh(), SPACING, BAND, COARSE, 4)
    assert key == fieldcache.field_key(*mesh(), SPACING, BAND, COARSE, 4)
    assert key != fieldcache.field_key(*mesh(), SPACING, BAND, COARSE, 2)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "foreign", "bad_dtype"])
def test_a_damaged_or_foreign_file_is_never_served(
    damage: str, cache_dir: Path, builds: list[int]
) -> None:
    V, F = mesh()
    fieldcache.cached_field(V, F, SPACING, BAND, coarse_band=COARSE)
    (path,) = cache_dir.glob("*.npz")
    if damage == "garbage":
        path.write_bytes(b"not a field")
    elif damage == "truncated":
        path.write_bytes(path.read_bytes()[:1000])
    else:
        other = mesh(shift=0.5) if damage == "foreign" else mesh()
        f = build_field(other[0], other[1], SPACING, BAND, coarse_band=COARSE)
        arrays = fieldcache._arrays(f, "")
        if damage == "bad_dtype":
            arrays["L"] = arrays["L"].astype(np.float64)
        # another field's file under this field's name (its own key inside), or a wrong dtype
        key = path.stem if damage == "bad_dtype" else fieldcache.field_key(
            other[0], other[1], SPACING, BAND, COARSE, 4)
        np.savez(path, key=np.array(key), **arrays)  # type: ignore[arg-type]
    got = fieldcache.cached_field(V, F, SPACING, BAND, coarse_band=COARSE)
    assert len(builds) == 2  # rebuilt, not read
    same(got, build_field(V, F, SPACING, BAND, coarse_band=COARSE))
    again = fieldcache.cached_field(V, F, SPACING, BAND, coarse_band=COARSE)  # the rebuilt file replaced it
    assert len(builds) == 2
    same(again, got)


def test_concurrent_writers_leave_one_whole_file(cache_dir: Path) -> None:
    V, F = mesh()
    out: list[DistanceField] = []
    def run() -> None:
        out.append(fieldcache.cached_field(V, F, SPACING, BAND, coarse_band=COARSE))

    threads = [threading.Thread(target=run) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    ref = build_field(V, F, SPACING, BAND, coarse_band=COARSE)
    assert len(out) == 4
    for f in out:
        same(f, ref)
    assert [p.name for p in cache_dir.iterdir() if p.name.startswith(".tmp-")] == []
    (path,) = cache_dir.glob("*.npz")
    loaded = fieldcache._load(path, path.stem)
    assert loaded is not None
    same(loaded, ref)


def test_the_folder_is_trimmed_least_recently_used_first(
    cache_dir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    V, F = mesh()
    fieldcache.cached_field(V, F, SPACING, BAND, coarse_band=COARSE)
    (first,) = cache_dir.glob("*.npz")
    size = first.stat().st_size
    monkeypatch.setattr(fieldcache, "LIMIT_BYTES", int(2.5 * size))
    fieldcache.cached_field(*mesh(0.5), SPACING, BAND, coarse_band=COARSE)
    os.utime(first, (1.0, 1.0))  # the first is now the least recently used
    fieldcache.cached_field(*mesh(1.0), SPACING, BAND, coarse_band=COARSE)
    names = {p.name for p in cache_dir.glob("*.npz")}
    assert first.name not in names and len(names) == 2


def test_off_builds_and_writes_nothing(
    cache_dir: Path, builds: list[int], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("POSTPROC_FIELD_CACHE", "off")
    V, F = mesh()
    fieldcache.cached_field(V, F, SPACING, BAND, coarse_band=COARSE)
    fieldcache.cached_field(V, F, SPACING, BAND, coarse_band=COARSE)
    assert len(builds) == 2
    assert not cache_dir.exists()


def test_an_unwritable_folder_leaves_the_run_as_it_is(
    tmp_path: Path, builds: list[int], monkeypatch: pytest.MonkeyPatch
) -> None:
    blocker = tmp_path / "a file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("POSTPROC_CACHE_DIR", str(blocker))
    monkeypatch.delenv("POSTPROC_FIELD_CACHE", raising=False)
    V, F = mesh()
    got = fieldcache.cached_field(V, F, SPACING, BAND, coarse_band=COARSE)
    same(got, build_field(V, F, SPACING, BAND, coarse_band=COARSE))
    assert len(builds) == 1


def test_without_readable_sources_nothing_is_cached(
    cache_dir: Path, builds: list[int], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(fieldcache, "_CODE", b"")  # as when field.py's source could not be read
    V, F = mesh()
    fieldcache.cached_field(V, F, SPACING, BAND, coarse_band=COARSE)
    fieldcache.cached_field(V, F, SPACING, BAND, coarse_band=COARSE)
    assert len(builds) == 2 and not cache_dir.exists()


def test_a_killed_runs_temporary_file_is_removed_a_running_ones_kept(cache_dir: Path) -> None:
    cache_dir.mkdir(parents=True)
    old, fresh = cache_dir / ".tmp-old.npz", cache_dir / ".tmp-fresh.npz"
    old.write_bytes(b"half a field")
    fresh.write_bytes(b"half a field")
    os.utime(old, (1.0, 1.0))  # long before STALE_TMP_S
    fieldcache.cached_field(*mesh(), SPACING, BAND, coarse_band=COARSE)
    assert not old.exists() and fresh.exists()
