"""Argsort of non-negative integer keys by one ``np.sort`` of packed (key, index) words.

numpy's ``argsort`` moves (value, index) pairs through its sort; ``np.sort`` of plain int64
is several times faster (vectorised quicksort on current x86).  When the key range times the
number of keys fits in 63 bits, each key is packed with its index into one int64,
``key * 2^b + index``: sorting those sorts by key, ties by index (a stable argsort), and
the low bits are the order.  Otherwise it falls back to a stable ``argsort``.
"""

from __future__ import annotations

import numpy as np


def argsort_keys(key: np.ndarray, key_bound: int):
    """Stable argsort of ``key`` (int, ``0 <= key < key_bound``) and the sorted keys.

    Returns
    -------
    order : (len(key),) int64
        ``key[order]`` is sorted; equal keys keep their original order.
    sorted_keys : (len(key),) int64
    """
    key = np.asarray(key, dtype=np.int64)
    n = len(key)
    bits = max(1, int(n - 1).bit_length())
    if n == 0 or int(key_bound - 1).bit_length() + bits > 63:
        order = np.argsort(key, kind="stable")
        return order, key[order]
    packed = key << np.int64(bits)
    packed |= np.arange(n, dtype=np.int64)
    packed.sort()
    order = packed & np.int64((1 << bits) - 1)
    packed >>= np.int64(bits)
    return order, packed
