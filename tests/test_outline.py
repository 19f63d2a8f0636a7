"""The blank's outline and its simplification for output geometry (rreo_core.outline)."""

import numpy as np
import pytest

from rreo_core.formats.dxf import simplification_deviation
from rreo_core.outline import Loop, Outline, simplify_closed, simplify_outline


def polygon(n, radius, centre=(0.0, 0.0), ccw=True):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False) * (1 if ccw else -1)
    return np.stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)], axis=1)


def two_part_outline():
    """Part 0: a 400-gon of radius 50 with a 100-gon hole; part 1: a square of 7 points."""
    outer, hole = polygon(400, 50.0), polygon(100, 10.0, ccw=False)
    sq = np.array([[100, 0], [105, 0], [110, 0], [110, 10], [105, 10], [100, 10], [100, 5]], dtype=float)
    loops, start = [], 0
    for pts, is_outer, part in ((outer, True, 0), (hole, False, 0), (sq, True, 1)):
        loops.append(Loop(pts, np.arange(start, start + len(pts)), is_outer, part))
        start += len(pts)
    return Outline(tuple(loops))


@pytest.mark.parametrize("tol", [1e-3, 0.01, 0.1, 1.0])
def test_simplified_loops_stay_within_the_tolerance_of_the_original(tol):
    o = two_part_outline()
    s = simplify_outline(o, tol)
    assert len(s.loops) == len(o.loops)
    for a, b in zip(o.loops, s.loops):
        assert (b.is_outer, b.part) == (a.is_outer, a.part)
        kept = np.flatnonzero(np.isin(a.vertex_ids, b.vertex_ids))
        np.testing.assert_array_equal(a.points[kept], b.points)  # a subset, in loop order
        np.testing.assert_array_equal(kept, simplify_closed(a.points, tol))
        assert simplification_deviation(a.points, kept) <= tol
        assert 3 <= len(b.points) <= len(a.points)
        assert np.sign(b.signed_area) == np.sign(a.signed_area)


def test_simplification_drops_collinear_points_and_zero_tolerance_keeps_all():
    o = two_part_outline()
    s = simplify_outline(o, 0.01)
    assert sorted(map(tuple, s.loops[2].points)) == [(100, 0), (100, 10), (110, 0), (110, 10)]
    assert len(s.loops[0].points) < 400
    assert s.area == pytest.approx(o.area, rel=1e-3)
    z = simplify_outline(o, 0.0)
    for a, b in zip(o.loops, z.loops):
        np.testing.assert_array_equal(a.points, b.points)
        np.testing.assert_array_equal(a.vertex_ids, b.vertex_ids)
