"""Keep freed memory in the process while a large solve runs (glibc only).

A solve on 10^6 elements creates and frees hundreds of arrays of tens of MB.  glibc serves
every allocation above its mmap threshold (at most 32 MB) with a fresh ``mmap`` and returns
it with ``munmap`` when the array is freed, so each temporary is page-faulted in again:
4 KiB at a time, and on a VM whose memory the host backs lazily a page never touched
before costs about 10 us.  Measured on this project's machine (ENVIRONMENT: a 2-core
Firecracker VM): touching 500 MB of never-used memory 1.45 s, of reused memory 0.25 s; a
10^6-triangle flatten 22.8 s with the default allocator, 16.1 s with every allocation
served from the heap and freed memory kept for reuse (peak RSS 2.67 -> 2.90 GB).

:func:`heap_reuse` sets exactly that for the duration of a ``with`` block (``M_MMAP_MAX``
0: no mmap; ``M_TRIM_THRESHOLD`` very large: no trimming; ``M_ARENA_MAX`` 1: the solver's
worker threads, started inside, allocate from the same heap instead of arenas of their
own) and afterwards restores glibc's defaults and hands the unused heap back to the system
(``malloc_trim``).  It is a no-op
where glibc's ``mallopt`` is unavailable, and nests (only the outermost block acts).
``RREO_HEAP_REUSE=0`` in the environment turns it off.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys
import threading
from contextlib import contextmanager

#: mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD = -1
_M_MMAP_MAX = -4
_M_ARENA_MAX = -8
#: glibc defaults restored afterwards
_DEFAULT_TRIM_THRESHOLD = 128 * 1024
_DEFAULT_MMAP_MAX = 65536
#: trim threshold while reusing: -1 disables trimming completely (mallopt(3)); a positive
#: int would be at most 2 GiB, and a 10^6-element solve holds more than that
_NO_TRIM = -1

_lock = threading.Lock()
_depth = 0
_libc = None


def _glibc():
    global _libc
    if _libc is None:
        _libc = False
        if sys.platform.startswith("linux"):
            try:
                lib = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
                lib.mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
                lib.mallopt.restype = ctypes.c_int
                lib.malloc_trim.argtypes = [ctypes.c_size_t]
                lib.malloc_trim.restype = ctypes.c_int
                _libc = lib
            except (OSError, AttributeError):  # not glibc (musl has no mallopt)
                _libc = False
    return _libc or None


def enabled() -> bool:
    """True when :func:`heap_reuse` acts here (glibc present and not turned off)."""
    return os.environ.get("RREO_HEAP_REUSE", "1") != "0" and _glibc() is not None


@contextmanager
def heap_reuse():
    """Serve allocations from the heap and keep freed memory for reuse inside the block."""
    global _depth
    lib = _glibc() if enabled() else None
    if lib is None:
        yield
        return
    with _lock:
        _depth += 1
        if _depth == 1:
            lib.mallopt(_M_MMAP_MAX, 0)
            lib.mallopt(_M_TRIM_THRESHOLD, _NO_TRIM)
            lib.mallopt(_M_ARENA_MAX, 1)  # threads started inside share the main heap
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0:
                lib.mallopt(_M_MMAP_MAX, _DEFAULT_MMAP_MAX)
                lib.mallopt(_M_TRIM_THRESHOLD, _DEFAULT_TRIM_THRESHOLD)
                lib.mallopt(_M_ARENA_MAX, 0)  # 0: glibc's default (8 per core)
                lib.malloc_trim(0)
