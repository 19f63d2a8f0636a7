"""The blank's outline: outer loops CCW, holes CW, areas and lengths, vertex ids, simplification."""

from __future__ import annotations

import numpy as np
import pytest

from rreo_core import Outline, SurfaceMesh, outline
from rreo_core.arcfit import chord_deviation
from rreo_core.outline import Loop, polygon_area, polygon_length, simplify_closed, simplify_outline

from surfaces import as_kind, grid_quads


def _square_with_hole(kind="quad", offset=(0.0, 0.0), flip=False):
    """A 30 x 30 square with a 10 x 10 square hole in the middle, from a 3 x 3 grid of quads."""
    x = np.arange(4.0) * 10
    X, Y = np.meshgrid(x, x)
    V = np.stack([X.ravel() + offset[0], Y.ravel() + offset[1], np.zeros(16)], axis=1)
    Q = np.delete(grid_quads(3, 3), 4, axis=0)
    return as_kind(V, Q[:, ::-1] if flip else Q, kind)


@pytest.mark.parametrize("kind", ["tri", "quad", "mixed"])
@pytest.mark.parametrize("flip", [False, True])
def test_square_with_a_hole(kind, flip):
    m = _square_with_hole(kind, flip=flip)
    o = outline(m, m.vertices[:, :2])
    assert isinstance(o, Outline) and len(o.loops) == 2
    outer, hole = o.loops  # the outer loop first, then the holes
    assert outer.is_outer and not hole.is_outer and o.outer == [outer] and o.holes == [hole]
    # orientation does not depend on the mesh's: outer CCW, holes CW
    assert outer.signed_area == pytest.approx(900.0, rel=1e-14)
    assert hole.signed_area == pytest.approx(-100.0, rel=1e-14)
    assert o.area == pytest.approx(800.0, rel=1e-14)
    assert outer.length == pytest.approx(120.0, rel=1e-14) and hole.length == pytest.approx(40.0, rel=1e-14)
    assert o.bounds() == (0.0, 0.0, 30.0, 30.0)
    for lp in o.loops:
        np.testing.assert_array_equal(lp.points, m.vertices[lp.vertex_ids, :2])
        assert len(np.unique(lp.vertex_ids)) == len(lp.vertex_ids) and lp.part == 0
    assert len(outer.points) == 12 and len(hole.points) == 4


def test_loops_of_two_parts_are_grouped_per_part():
    a = _square_with_hole("tri")
    b = _square_with_hole("quad", offset=(50.0, 0.0))
    nv = a.n_vertices
    m = SurfaceMesh(np.concatenate([a.vertices, b.vertices]), a.triangles, b.quads + nv)
    o = outline(m, m.vertices[:, :2])
    assert [(lp.part, lp.is_outer) for lp in o.loops] == [(0, True), (0, False), (1, True), (1, False)]
    assert np.all(o.loops[2].vertex_ids >= nv)
    assert o.area == pytest.approx(1600.0, rel=1e-14)
    assert o.bounds() == (0.0, 0.0, 80.0, 30.0)


def test_translated_moves_every_loop():
    m = _square_with_hole()
    o = outline(m, m.vertices[:, :2])
    t = o.translated([5.0, -2.0])
    assert t.bounds() == (5.0, -2.0, 35.0, 28.0)
    assert t.area == pytest.approx(o.area, rel=1e-14)
    np.testing.assert_array_equal(t.loops[0].vertex_ids, o.loops[0].vertex_ids)


def test_polygon_area_and_length_of_known_polygons():
    tri = [[0, 0], [4, 0], [0, 3]]
    assert polygon_area(tri) == 6.0 and polygon_area(tri[::-1]) == -6.0
    assert polygon_length(tri) == 12.0
    n = 1000
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    circle = np.stack([np.cos(a), np.sin(a)], axis=1)
    assert polygon_area(circle) == pytest.approx(0.5 * n * np.sin(2 * np.pi / n), rel=1e-13)
    assert polygon_length(circle) == pytest.approx(2 * n * np.sin(np.pi / n), rel=1e-13)


def _distance_to_polygon(p, poly):
    """(k,) distance of each point to the closed polygon, brute force over its segments."""
    a, b = poly, np.roll(poly, -1, axis=0)
    d = b - a
    t = np.clip(np.einsum("psi,si->ps", p[:, None] - a[None], d) / np.maximum(np.einsum("si,si->s", d, d), 1e-300), 0, 1)
    return np.linalg.norm(p[:, None] - (a[None] + t[..., None] * d[None]), axis=2).min(axis=1)


@pytest.mark.parametrize("seed", range(5))
def test_simplify_closed_stays_within_tolerance(seed):
    rng = np.random.default_rng(seed)
    a = np.sort(rng.uniform(0, 2 * np.pi, 400))
    r = 50 + 5 * np.sin(7 * a) + rng.normal(0, 0.05, len(a))
    p = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    tol = 0.2
    kept = simplify_closed(p, tol)
    assert np.all(np.diff(kept) > 0) and 3 <= len(kept) < len(p)
    assert _distance_to_polygon(p, p[kept]).max() <= tol * (1 + 1e-12)


def test_simplify_closed_keeps_corners_and_spikes():
    # a square with points along its sides: only the four corners are needed
    side = np.linspace(0, 1, 11)[:-1]
    sq = np.concatenate([np.stack([side, 0 * side], 1), np.stack([1 + 0 * side, side], 1),
                         np.stack([1 - side, 1 + 0 * side], 1), np.stack([0 * side, 1 - side], 1)])
    kept = simplify_closed(sq, 1e-6)
    np.testing.assert_array_equal(kept, [0, 10, 20, 30])
    # a spike out and back along the same line stays (distance to the segment, not to the line)
    spike = np.array([[0, 0], [1, 0], [2, 0], [5, 0], [2, 0.001], [2, 1], [0, 1]], dtype=float)
    assert 3 in simplify_closed(spike, 0.01)
    np.testing.assert_array_equal(simplify_closed(sq, 0.0), np.arange(len(sq)))


# -- simplify_outline: the one place loops become output polylines ---------------------------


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
        assert chord_deviation(a.points, kept) <= tol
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
