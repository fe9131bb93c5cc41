"""Write the meshes of the collision sample cell: the part of the five-axis sample and its fixture.

Usage: python samples/make_meshes.py [--out samples/cells/meshes] [--grid 251x201]

* ``part.stl``: the part cut by ``samples/nx_variable_contour.cls``: a block over x −5..305 mm,
  y −5..205 mm from z = 0 up to the sample's surface (the same formula ``make_samples.py`` cuts),
  as a closed triangle mesh; the default grid gives 100 800 triangles on the top alone, the size of
  a real CAM part export.
* ``fixture.stl``: a pedestal under the part (z −250..0) and a clamping plate along its far side
  (y 240..270, x 60..240, up to z 40 by default, 10 mm below the part's top): tall enough that the
  spindle, the bracket and the wrist meet it at some γ on the passes near it, not at every γ.
  Boxes, closed and disjoint.

Millimetres, in the part frame (wobj) of the sample, as a CAM system exports them.
"""

from __future__ import annotations

import argparse
import struct
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_samples import surface  # noqa: E402  (the sample's own surface: one owner)

HERE = Path(__file__).resolve().parent


def write_stl(path: Path, vertices: np.ndarray, faces: np.ndarray, name: str) -> None:
    """Binary STL (little-endian, per-facet normals), written to a temporary name and renamed."""
    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    rec = np.zeros(faces.shape[0], dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    rec["n"] = n
    rec["v"] = tri
    tmp = path.with_suffix(".tmp")
    with tmp.open("wb") as fh:
        fh.write(name.encode("ascii")[:80].ljust(80, b" "))
        fh.write(struct.pack("<I", faces.shape[0]))
        fh.write(rec.tobytes())
    tmp.replace(path)


def box_mesh(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A closed box, 12 outward-facing triangles."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = np.array(
        [
            [x0, y0, z0],
            [x1, y0, z0],
            [x1, y1, z0],
            [x0, y1, z0],
            [x0, y0, z1],
            [x1, y0, z1],
            [x1, y1, z1],
            [x0, y1, z1],
        ]
    )
    f = np.array(
        [
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ]
    )
    return v, f


def merge(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    vs, fs, off = [], [], 0
    for v, f in parts:
        vs.append(v)
        fs.append(f + off)
        off += v.shape[0]
    return np.concatenate(vs), np.concatenate(fs)


def part_mesh(nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    """The sample part: a height field on an ``nx × ny`` grid, closed by walls and a bottom."""
    x = np.linspace(-5.0, 305.0, nx)
    y = np.linspace(-5.0, 205.0, ny)
    X, Y = np.meshgrid(x, y, indexing="ij")
    Z, _ = surface(X.ravel(), Y.ravel(), 0.0)
    top = np.stack([X.ravel(), Y.ravel(), Z], axis=1)
    bottom = top.copy()
    bottom[:, 2] = 0.0
    V = np.concatenate([top, bottom])
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = [np.stack([a, b, c], 1), np.stack([a, c, d], 1)]  # top, normal up
    off = nx * ny
    faces += [np.stack([a + off, c + off, b + off], 1), np.stack([a + off, d + off, c + off], 1)]  # bottom
    # walls along the border, outward
    border = [idx[:, 0], idx[-1, :], idx[::-1, -1], idx[0, ::-1]]
    for ring in border:
        p, q = ring[:-1], ring[1:]
        faces += [np.stack([p, p + off, q + off], 1), np.stack([p, q + off, q], 1)]
    return V, np.concatenate(faces)


def fixture_mesh(wall_height: float) -> tuple[np.ndarray, np.ndarray]:
    """A pedestal under the part (z −250..0, 20 mm wider than the part) and a clamping plate
    along its far side (y 240..270) from the pedestal's foot up to ``wall_height``."""
    pedestal = box_mesh(np.array([-25.0, -25.0, -250.0]), np.array([325.0, 220.0, 0.0]))
    wall = box_mesh(np.array([60.0, 240.0, -250.0]), np.array([240.0, 270.0, wall_height]))
    return merge([pedestal, wall])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE / "cells" / "meshes")
    parser.add_argument("--grid", default="251x201", help="part height-field grid, NXxNY")
    parser.add_argument("--wall", type=float, default=40.0, help="clamping plate height, mm")
    args = parser.parse_args()
    nx, ny = (int(v) for v in args.grid.lower().split("x"))
    args.out.mkdir(parents=True, exist_ok=True)
    V, F = part_mesh(nx, ny)
    write_stl(args.out / "part.stl", V, F, "postproc sample part (nx_variable_contour), mm")
    print(f"part.stl: {F.shape[0]} triangles")
    V, F = fixture_mesh(args.wall)
    write_stl(args.out / "fixture.stl", V, F, "postproc sample fixture: base plate and angle plate, mm")
    print(f"fixture.stl: {F.shape[0]} triangles")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
