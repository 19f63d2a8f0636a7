"""rreo_core.numerics.heap: large temporaries come from the heap (no mmap) inside heap_reuse, and
glibc's behaviour is restored afterwards."""

import ctypes
import threading

import numpy as np
import pytest

from rreo_core import flatten
from rreo_core.numerics import heap
from surfaces import spherical_cap

pytestmark = pytest.mark.skipif(not heap.enabled(), reason="glibc mallopt not available here")


class _MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in
                ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks",
                 "uordblks", "fordblks", "keepcost")]


def _mmapped_blocks() -> int:
    lib = heap._glibc()
    if not hasattr(lib, "mallinfo2"):
        pytest.skip("glibc without mallinfo2")
    lib.mallinfo2.restype = _MallInfo2
    return int(lib.mallinfo2().hblks)


def test_large_arrays_are_not_mmapped_inside_and_are_after():
    n = 64 * 1024 * 1024 // 8  # 64 MB: above glibc's largest mmap threshold (32 MB)
    before = _mmapped_blocks()
    with heap.heap_reuse():
        a = np.ones(n)
        inside = _mmapped_blocks()
        del a
    b = np.ones(n)
    after = _mmapped_blocks()
    del b
    assert inside == before  # served from the heap
    assert after == before + 1  # defaults restored: mmapped again


def test_nested_blocks_restore_only_at_the_outermost():
    n = 64 * 1024 * 1024 // 8
    before = _mmapped_blocks()
    with heap.heap_reuse():
        with heap.heap_reuse():
            pass
        a = np.ones(n)  # still inside the outer block
        assert _mmapped_blocks() == before
        del a


def test_flatten_in_a_thread_gives_the_same_blank():
    mesh = spherical_cap()
    ref = flatten(mesh)
    out = {}
    t = threading.Thread(target=lambda: out.setdefault("r", flatten(mesh)))
    t.start()
    t.join()
    assert np.array_equal(out["r"].uv, ref.uv)
