"""The plan's γ map: its peak memory and time for a long path, against the whole (N, M) map the
plan kept before the map was bounded (the baseline, built here as it was built then), both in fresh
subprocesses in the same run.

    python bench/bench_map.py                        # 200 000 points at 1°
    python bench/bench_map.py --points 1000000 --only bounded   # the whole map would take 1.7 GB

The store is a stand-in that makes each chunk's candidates when asked (as a windowed store evaluates
a range again), so the figures are the map's own: ``peak`` is tracemalloc's peak of the build (numpy
reports its buffers to tracemalloc) beyond the inputs (the branch and reachable-γ arrays exist
before it starts, as in the optimiser), ``result`` the bytes of the map the plan keeps, ``readers``
the peak of what the report and the plot then compute from it (counts, infeasible points, the
plot's reduction). Rows:

* ``whole map``: ``(N, M)`` float32 κ + uint8 reasons, filled chunk by chunk (the previous revision);
* ``bounded map``: ``maps.gamma_map``, at most ``maps.MAP_ROWS`` rows.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import tracemalloc

import numpy as np

CHILD = "--child"


class ChunkStore:
    """Candidates of ``n`` points × ``m`` γ × 8 branches, made per request (deterministic)."""

    def __init__(self, n: int, m: int) -> None:
        self.n, self.M = n, m
        self._g = np.linspace(-np.pi, np.pi, m, endpoint=False, dtype=np.float32)

    def reasons(self, lo: int, hi: int) -> np.ndarray:
        j = np.arange(lo, hi, dtype=np.float32)[:, None]
        wave = np.sin(self._g[None, :] * 2 + j * 1e-3)  # (L, M)
        one = np.where(wave > 0.8, 2, np.where(wave < -0.95, 3, 0)).astype(np.uint8)
        one[(np.arange(lo, hi) % 10_007) == 0] = 1  # a few points unreachable for every γ
        return np.broadcast_to(one, (8, *one.shape))

    def kappa(self, b: int, lo: int, hi: int) -> np.ndarray:
        j = np.arange(lo, hi, dtype=np.float32)[:, None]
        k = (0.4 + 0.1 * np.cos(self._g[None, :] + j * 1e-4 + b)).astype(np.float32)
        k[self.reasons(lo, hi)[b] != 0] = np.nan
        return k


def whole_map(store: ChunkStore, branch: np.ndarray, reach: np.ndarray, chunk: int) -> tuple:
    """The map as the previous revision built it: whole ``(N, M)`` arrays."""
    n = branch.size
    kappa = np.empty((n, store.M), dtype=np.float32)
    reason = np.empty((n, store.M), dtype=np.uint8)
    for a in range(0, n, chunk):
        z = min(n, a + chunk)
        kappa[a:z] = store.kappa(0, a, z)
        reason[a:z] = store.reasons(a, z)[0]
    reason[(reason == 0) & ~reach] = 6
    return kappa, reason


def child(variant: str, n: int, step: float) -> dict[str, float]:
    from postproc.optimise import maps

    m = int(round(360.0 / step))
    store = ChunkStore(n, m)
    branch = np.zeros(n, dtype=np.int64)
    reach = np.ones((n, m), dtype=bool)
    reach[:, ::7] = False
    tracemalloc.start()
    t0 = time.perf_counter()
    if variant == "whole":
        kappa, reason = whole_map(store, branch, reach, maps.CHUNK)
        result = kappa.nbytes + reason.nbytes
    else:
        gmap = maps.gamma_map(store, branch, lambda a, z: reach[a:z])  # type: ignore[arg-type]
        result = gmap.kappa.nbytes + gmap.reason.nbytes + gmap.infeasible_counts.nbytes
    seconds = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.reset_peak()
    base, _ = tracemalloc.get_traced_memory()
    t0 = time.perf_counter()
    if variant == "whole":  # what report.py and plot.py computed from the whole map
        np.bincount(reason.ravel(), minlength=8)
        np.flatnonzero(np.all(reason != 0, axis=1))
        gm = maps.GammaMap(kappa=kappa, reason=reason, point_edges=np.arange(n + 1),
                           counts=np.bincount(reason.ravel(), minlength=8), not_evaluated=0,
                           kappa_range=None, infeasible=np.zeros(0, np.int64),
                           infeasible_counts=np.zeros((0, 8), np.int32))
        maps.reduce_map(gm, 1400, 720)
    else:
        maps.reduce_map(gmap, 1400, 720)
    reader_s = time.perf_counter() - t0
    _, reader_peak = tracemalloc.get_traced_memory()
    return {"peak": peak, "result": result, "seconds": seconds, "readers": reader_peak - base,
            "reader_seconds": reader_s}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=200_000)
    ap.add_argument("--step", type=float, default=1.0, help="γ grid step, degrees")
    ap.add_argument("--only", choices=("whole", "bounded"), default=None, help="run one row only")
    ap.add_argument(CHILD, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.points, args.step)))
        return
    rows = {}
    for variant in (args.only,) if args.only else ("whole", "bounded"):
        out = subprocess.run([sys.executable, __file__, CHILD, variant, "--points", str(args.points),
                              "--step", str(args.step)], check=True, capture_output=True, text=True)
        rows[variant] = json.loads(out.stdout)
    mib = 1 << 20
    print(f"γ map of {args.points} points at {args.step:g}° ({int(round(360 / args.step))} γ values)")
    head = ("peak MiB", 10), ("result MiB", 12), ("build s", 9), ("readers MiB", 13), ("readers s", 11)
    print(" " * 14 + "".join(f"{h:>{w}s}" for h, w in head))
    names = {"whole": "whole map", "bounded": "bounded map"}
    for variant, r in rows.items():
        print(f"{names[variant]:14s}{r['peak'] / mib:10.1f}{r['result'] / mib:12.1f}{r['seconds']:9.2f}"
              f"{r['readers'] / mib:13.1f}{r['reader_seconds']:11.2f}")
    if len(rows) < 2:
        return
    w, b = rows["whole"], rows["bounded"]
    print(f"bounded / whole: peak {b['peak'] / w['peak']:.3f}, build time {b['seconds'] / w['seconds']:.2f}, "
          f"readers' peak {b['readers'] / max(w['readers'], 1):.3f}")


if __name__ == "__main__":
    main()
