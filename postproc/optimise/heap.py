"""Giving freed memory back to the operating system during a long run (docs/method.md §5.5).

A windowed run (``evaluate.WindowedStore``) allocates and frees a segment's candidates (tens of
MB) once per segment, on worker threads. glibc's allocator keeps freed blocks in its per-thread
heaps (and, after such a block is freed, serves blocks up to its size from the heaps rather
than from fresh pages): the process's resident memory then grows with what was freed, not
with what is live, and on a long path that is hundreds of MB above the estimate. A windowed
run therefore calls ``map_large_blocks()`` once: blocks of ``MMAP_BYTES`` or more get pages of
their own, given back when freed (``mallopt(M_MMAP_THRESHOLD)``, which also stops the threshold
from rising; the setting stays for the process: it changes where memory comes from, never a
result), and ``release()`` after each segment it reads returns the free pages of every heap
(``malloc_trim``). Measured on the bench path windowed under a 2 GiB budget: peak RSS 430 MiB at
100k points against 607-673 MiB before, 1347 against 1983 MiB at 1M (with the rounds' smaller
move tables). A run that keeps its store whole does not change the allocator (there the threshold
measured slower). Where the C library is not glibc both do nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util

#: blocks of at least this many bytes get pages of their own in a windowed run: above the
#: kernel's temporaries of a block of points (2.9 MB per (8, 128, 360) float64 array: at 1 MiB
#: each of them was fresh pages, faulted in and zeroed, and a windowed run evaluated a point 1.5-1.8
#: times as slowly as a whole-store run, measured at 10k points on one thread), at most glibc's
#: 32 MiB (a larger threshold is refused)
MMAP_BYTES = 16 << 20
_M_MMAP_THRESHOLD = -3  # glibc's mallopt parameter

_libc: ctypes.CDLL | None = None
_loaded = False


def _glibc() -> ctypes.CDLL | None:
    """The C library when it is glibc (it has ``malloc_trim`` and ``mallopt``), else None."""
    global _libc, _loaded
    if not _loaded:
        _loaded = True
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
            libc.malloc_trim.argtypes = [ctypes.c_size_t]
            libc.malloc_trim.restype = ctypes.c_int
            libc.mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
            libc.mallopt.restype = ctypes.c_int
        except (OSError, AttributeError):
            return None
        _libc = libc
    return _libc


def map_large_blocks() -> None:
    """Blocks of ``MMAP_BYTES`` or more from pages of their own, returned when freed (glibc)."""
    libc = _glibc()
    if libc is not None:
        libc.mallopt(_M_MMAP_THRESHOLD, MMAP_BYTES)


def release() -> None:
    """Return the allocator's free pages to the operating system (glibc; elsewhere a no-op)."""
    libc = _glibc()
    if libc is not None:
        libc.malloc_trim(0)
