"""Giving freed memory back to the operating system during a long run (docs/method.md §5.5).

A windowed run (``evaluate.WindowedStore``) allocates and frees a segment's candidates (tens of
MB) once per segment, on worker threads. glibc's allocator keeps freed blocks in its per-thread
heaps (and, after such a block is freed, serves blocks up to its size from the heaps rather
than from fresh pages): the process's resident memory then grows with what was freed, not
with what is live, and on a long path that is hundreds of MB above the estimate. ``release()``
returns the free pages of every heap to the system (``malloc_trim``); the stages call it after
each segment they read. Where the C library has no ``malloc_trim`` (not glibc) it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from collections.abc import Callable

_trim: Callable[[int], int] | None = None
_loaded = False


def _load() -> Callable[[int], int] | None:
    global _trim, _loaded
    if not _loaded:
        _loaded = True
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
            fn = libc.malloc_trim
        except (OSError, AttributeError):
            return None
        fn.argtypes = [ctypes.c_size_t]
        fn.restype = ctypes.c_int
        _trim = fn
    return _trim


def release() -> None:
    """Return the allocator's free pages to the operating system (glibc; elsewhere a no-op)."""
    fn = _load()
    if fn is not None:
        fn(0)
