"""rreo_core.numerics.keysort: the packed-word argsort equals numpy's stable argsort."""

import numpy as np
import pytest

from rreo_core.numerics.keysort import argsort_keys


@pytest.mark.parametrize(
    "n,bound",
    [(0, 5), (1, 5), (2, 1), (10, 3), (1000, 7), (100_000, 10**12), (5000, 2**40), (300, 2**62)],
)
def test_equals_stable_argsort_including_ties_and_the_fallback(n, bound):
    rng = np.random.default_rng(n)
    key = rng.integers(0, bound, n, dtype=np.int64)
    order, ks = argsort_keys(key, bound)
    ref = np.argsort(key, kind="stable")
    assert order.dtype == np.int64 and ks.dtype == np.int64
    assert np.array_equal(order, ref)
    assert np.array_equal(ks, key[ref])


def test_input_is_left_unchanged():
    key = np.array([5, 3, 3, 9, 0], dtype=np.int64)
    before = key.copy()
    order, _ = argsort_keys(key, 10)
    assert np.array_equal(key, before)
    assert order.tolist() == [4, 1, 2, 0, 3]
