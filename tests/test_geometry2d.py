"""Planar geometry: segment intersections and point-in-polygon, against brute-force oracles."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rreo_core.geometry2d import points_in_polygon, segment_pair_points, segments_intersect_any


# ---------------------------------------------------------------------------- oracles
def _orient(a, b, c):
    """Sign of (b - a) x (c - a), exact for integer coordinates (Python ints)."""
    v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    return (v > 0) - (v < 0)


def _on(a, b, p):
    return min(a[0], b[0]) <= p[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= p[1] <= max(a[1], b[1])


def _closed_segments_meet(a, b, c, d):
    o1, o2, o3, o4 = _orient(a, b, c), _orient(a, b, d), _orient(c, d, a), _orient(c, d, b)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True
    return ((o1 == 0 and _on(a, b, c)) or (o2 == 0 and _on(a, b, d))
            or (o3 == 0 and _on(c, d, a)) or (o4 == 0 and _on(c, d, b)))


def _brute_force_pairs(loops):
    """Every pair of segments by the definition of segments_intersect_any, O(s^2)."""
    segs = []
    for li, lp in enumerate(loops):
        lp = [tuple(int(x) for x in p) for p in lp]
        k = len(lp)
        segs += [(li, si, k, lp[si], lp[(si + 1) % k]) for si in range(k)]
    out = []
    for (li, si, k, a, b), (lj, sj, _, c, d) in itertools.combinations(segs, 2):
        adjacent = li == lj and abs(si - sj) in (1, k - 1)
        if adjacent:  # share one vertex: only a collinear turn back counts
            ab = (b[0] - a[0], b[1] - a[1])
            cd = (d[0] - c[0], d[1] - c[1])
            hit = _orient(a, b, c) == 0 and _orient(a, b, d) == 0 and ab[0] * cd[0] + ab[1] * cd[1] < 0
        else:
            hit = _closed_segments_meet(a, b, c, d)
        if hit:
            out.append((li, si, lj, sj))
    return sorted(out)


def _winding_numbers(points, loop):
    """(p,) winding number of each point about a closed polygon, by summing the signed angles."""
    a = loop[None] - points[:, None]
    b = np.roll(loop, -1, axis=0)[None] - points[:, None]
    cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    dot = np.sum(a * b, axis=-1)
    return np.rint(np.arctan2(cross, dot).sum(axis=1) / (2 * np.pi)).astype(int)


# ---------------------------------------------------------------------------- known configurations
SQUARE = [[0, 0], [4, 0], [4, 4], [0, 4]]


@pytest.mark.parametrize(
    "loops, expected",
    [
        ([SQUARE], []),
        ([[[0, 0], [1, 1], [1, 0], [0, 1]]], [(0, 0, 0, 2)]),  # a bow-tie
        ([SQUARE, [[1, 1], [3, 1], [3, 3], [1, 3]]], []),  # a hole inside
        ([SQUARE, [[2, 2], [6, 2], [6, 3], [2, 3]]], [(0, 1, 1, 0), (0, 1, 1, 2)]),  # crossing a side twice
        # collinear overlap of two sides, and the sides ending on it touch it
        ([SQUARE, [[4, 1], [6, 1], [6, 3], [4, 3]]], [(0, 1, 1, 0), (0, 1, 1, 2), (0, 1, 1, 3)]),
        ([SQUARE, [[4, 2], [6, 1], [6, 3]]], [(0, 1, 1, 0), (0, 1, 1, 2)]),  # a vertex touching a side
        # a spike turning back on itself, and the next side starting on the first one
        ([[[0, 0], [4, 0], [2, 0], [2, 3]]], [(0, 0, 0, 1), (0, 0, 0, 2)]),
        ([[[0, 0], [2, 0], [4, 0], [4, 4], [0, 4]]], []),  # collinear neighbours going on are fine
    ],
)
def test_known_configurations(loops, expected):
    assert segments_intersect_any(loops) == expected
    assert _brute_force_pairs(loops) == expected


def test_result_does_not_depend_on_offset_or_size():
    bowtie = np.array([[0, 0], [1, 1], [1, 0], [0, 1]], dtype=float)
    for scale, shift in [(1e-6, 0.0), (1e6, 0.0), (1.0, 1e7)]:
        assert segments_intersect_any([bowtie * scale + shift]) == [(0, 0, 0, 2)]


def test_crossing_point_of_a_proper_crossing():
    bowtie = [[0, 0], [2, 2], [2, 0], [0, 2]]
    pairs = segments_intersect_any([bowtie])
    np.testing.assert_allclose(segment_pair_points([bowtie], pairs), [[1.0, 1.0]], atol=1e-15)
    assert segment_pair_points([bowtie], []).shape == (0, 2)


# ---------------------------------------------------------------------------- random, against the oracle
@pytest.mark.parametrize("seed", range(12))
def test_random_integer_loops_against_brute_force(seed):
    """Small integer grids make touching, collinear overlaps and repeated vertices common."""
    rng = np.random.default_rng(seed)
    loops = []
    for _ in range(rng.integers(1, 4)):
        k = int(rng.integers(3, 12))
        p = rng.integers(0, 6 if seed % 2 else 40, size=(k, 2))
        keep = np.any(p != np.roll(p, -1, axis=0), axis=1)  # no zero-length segment
        p = p[keep]
        if len(p) >= 3 and np.all(np.any(p != np.roll(p, -1, axis=0), axis=1)):
            loops.append(p)
    assert segments_intersect_any(loops) == _brute_force_pairs(loops)


@pytest.mark.parametrize("seed", range(4))
def test_random_float_loops_against_brute_force(seed):
    rng = np.random.default_rng(100 + seed)
    # long and short segments together exercise the levels of the broad-phase grid
    loops = [rng.random((int(rng.integers(3, 60)), 2)) * rng.choice([1.0, 10.0, 0.1]) for _ in range(4)]
    scaled = [np.rint(lp * 2**40).astype(np.int64) for lp in loops]  # exact oracle on the same points
    got = segments_intersect_any([lp / 2**40 for lp in scaled])
    assert got == _brute_force_pairs(scaled)
    assert len(got) > 0


# ---------------------------------------------------------------------------- points in polygon
def test_points_in_a_square_with_a_hole():
    outer = np.array(SQUARE, dtype=float)
    hole = np.array([[1, 1], [1, 3], [3, 3], [3, 1]], dtype=float)
    pts = [[0.5, 0.5], [2, 2], [3.5, 2], [5, 2], [-1, -1]]
    assert points_in_polygon(pts, [outer, hole]).tolist() == [True, False, True, False, False]
    assert points_in_polygon(pts, outer).tolist() == [True, True, True, False, False]
    assert points_in_polygon(np.zeros((0, 2)), outer).shape == (0,)


@pytest.mark.parametrize("seed", range(6))
def test_points_in_random_polygons_against_the_winding_number(seed):
    rng = np.random.default_rng(seed)
    # self-intersecting random polygons: even-odd is the parity of the winding number
    loops = [rng.random((int(rng.integers(3, 25)), 2)) for _ in range(int(rng.integers(1, 3)))]
    pts = rng.random((2000, 2)) * 1.2 - 0.1
    parity = sum(_winding_numbers(pts, lp) for lp in loops) % 2 == 1
    poly = loops[0] if len(loops) == 1 else loops
    np.testing.assert_array_equal(points_in_polygon(pts, poly), parity)


def test_points_in_polygon_in_chunks_agrees_with_one_pass(monkeypatch):
    import rreo_core.geometry2d as g

    rng = np.random.default_rng(9)
    poly = rng.random((40, 2))
    pts = rng.random((3000, 2))
    whole = points_in_polygon(pts, poly)
    monkeypatch.setattr(g, "PIP_CHUNK", 40 * 7)  # 7 points per chunk
    np.testing.assert_array_equal(points_in_polygon(pts, poly), whole)
