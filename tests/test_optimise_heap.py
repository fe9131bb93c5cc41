"""A windowed run gives freed memory back to the system (``postproc.optimise.heap``): blocks a
worker thread freed between blocks still in use stay resident in glibc's heaps until they are
trimmed."""

from __future__ import annotations

import os
import platform
import threading

import numpy as np
import pytest

from postproc.optimise import heap

pytestmark = pytest.mark.skipif(
    platform.system() != "Linux" or platform.libc_ver()[0] != "glibc", reason="glibc's allocator only"
)


def _rss_mib() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def test_blocks_freed_between_live_ones_go_back_to_the_system() -> None:
    kept: list[np.ndarray] = []
    freed: list[np.ndarray] = []

    def work() -> None:
        # a freed large block raises glibc's mmap threshold above it (unless fixed by
        # ``map_large_blocks``): the blocks below then come from the thread's heap
        del_me = np.ones(4 << 20, dtype=np.uint8)
        del del_me
        for _ in range(256):  # 256 × 256 KiB = 64 MiB below the mmap threshold, from the heap
            a = np.ones(1 << 15)  # 256 KiB
            freed.append(a)
            kept.append(np.ones(16))  # a small live block after each: the heap cannot shrink
            kept.append(np.ones(4096))

    t = threading.Thread(target=work)
    t.start()
    t.join()
    before = _rss_mib()
    freed.clear()  # free 64 MiB in the middle of the heap
    heap.release()
    after = _rss_mib()
    assert before - after > 32, (before, after)
    assert all(k.sum() > 0 for k in kept)


_CHILD = """
import os, sys, threading
import numpy as np
from postproc.optimise import heap
def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
if sys.argv[1] == "map":
    heap.map_large_blocks()
big = np.ones(30 << 20, dtype=np.uint8)  # above the blocks, below glibc's 32 MiB limit
del big  # without the fixed threshold: the blocks below now come from the heaps
keep = []
def work(k):
    arrs = []
    for i in range(60):  # blocks just above the threshold, a few live at a time, small ones between
        arrs.append(np.ones(heap.MMAP_BYTES // 4 + 1000 * (37 * i + k), dtype=np.float32))
        if i % 3 == 0:
            keep.append(np.ones(10000 + i))
        if len(arrs) > 4:
            arrs.pop(0)
start = rss()
ts = [threading.Thread(target=work, args=(k,)) for k in range(2)]
[t.start() for t in ts]
[t.join() for t in ts]
print(rss() - start)
"""


@pytest.mark.parametrize("mapped", [True, False])
def test_a_windowed_run_gives_freed_large_blocks_back_at_once(mapped: bool) -> None:
    """With ``map_large_blocks`` (a fresh process, as a run is) the blocks of ``MMAP_BYTES`` and
    more that worker threads allocate and free leave the resident memory at once; without it,
    after a larger block was freed, they stay in the threads' heaps."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _CHILD, "map" if mapped else "plain"], capture_output=True,
                         text=True, check=True)
    resident = float(out.stdout.strip())  # MiB still resident after the threads' work
    assert (resident < 32) == mapped, resident
