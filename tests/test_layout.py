"""rreo_core.layout: parts side by side, left to right, bottom-aligned, a fixed gap apart."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rreo_core.errors import InputError
from rreo_core.layout import side_by_side

coord = st.floats(-1e4, 1e4, allow_nan=False)
box = st.tuples(coord, coord, st.floats(0, 1e3), st.floats(0, 1e3)).map(lambda t: [t[0], t[1], t[0] + t[2], t[1] + t[3]])


@settings(max_examples=200, deadline=None)
@given(st.lists(box, min_size=1, max_size=12), st.floats(0, 100))
def test_placed_boxes_are_in_order_bottom_aligned_and_a_gap_apart(boxes, gap):
    b = np.array(boxes)
    off = side_by_side(b, gap)
    assert off.shape == (len(b), 2)
    placed = b + np.concatenate([off, off], axis=1)
    scale = 1e-12 * (1.0 + np.abs(b).max() + len(b) * (np.ptp(b[:, [0, 2]]) + gap))
    assert np.abs(placed[:, 1]).max() <= scale  # every part on y = 0
    assert abs(placed[0, 0]) <= scale  # the first starts at x = 0
    np.testing.assert_allclose(placed[:, 2] - placed[:, 0], b[:, 2] - b[:, 0], atol=scale)  # translations only
    np.testing.assert_allclose(placed[1:, 0] - placed[:-1, 2], gap, atol=scale)  # left to right, gap apart


def test_equals_the_running_sum_loop_to_the_bit():
    """The cumsum is the sequential ``x += width + gap`` of a placement loop, bit for bit."""
    rng = np.random.default_rng(4)
    lo = rng.normal(size=(50, 2)) * 1e3
    b = np.concatenate([lo, lo + rng.uniform(0, 300, size=(50, 2))], axis=1)
    gap = 0.1 * np.pi
    x, want = 0.0, []
    for xmin, ymin, xmax, _ in b:  # the reference: one part at a time
        want.append([x - xmin, -ymin])
        x += xmax - xmin + gap
    assert np.array_equal(side_by_side(b, gap), np.array(want))


def test_no_parts_and_one_part():
    assert side_by_side(np.zeros((0, 4)), 1.0).shape == (0, 2)
    np.testing.assert_array_equal(side_by_side([[2.0, 3.0, 5.0, 4.0]], 7.0), [[-2.0, -3.0]])


@pytest.mark.parametrize("bounds,gap", [([[0, 0, -1, 1]], 1.0), ([[0, 0, 1, np.nan]], 1.0), ([[0, 0, 1, 1]], -1.0),
                                        ([[0, 0, 1, 1]], np.inf)])
def test_bad_bounds_or_gap_raise_input_error(bounds, gap):
    with pytest.raises(InputError):
        side_by_side(np.array(bounds, dtype=float), gap)
