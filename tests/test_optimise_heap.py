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
        # ``map_large_blocks`` at 1 MiB): the blocks below then come from the thread's heap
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


def test_a_windowed_run_maps_large_blocks_and_the_calls_repeat_harmlessly() -> None:
    heap.map_large_blocks()
    heap.map_large_blocks()
    big = np.ones(8 << 20, dtype=np.uint8)  # 8 MiB: pages of its own
    before = _rss_mib()
    del big
    assert before - _rss_mib() > 6
    heap.release()
