"""SurfaceMesh topology: fan counts, patch numbering, boundary checks, cached areas."""

from __future__ import annotations

import numpy as np
import pytest

from rreo_core import SurfaceMesh
from rreo_core.errors import ClosedSurfaceError, NonManifoldError

from surfaces import as_kind, grid_quads


def _fan(n, closed, centre=0, first=1, z=0.0):
    """Triangles around ``centre`` over the ring ``first .. first + n - 1`` (a disc if closed)."""
    ring = np.arange(first, first + n)
    nxt = np.roll(ring, -1) if closed else ring[1:]
    ring = ring if closed else ring[:-1]
    return np.stack([np.full(len(ring), centre), ring, nxt], axis=1)


def _ring(n, first, z):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([np.cos(a), np.sin(a), np.full(n, z)], axis=1)


def _meshes():
    """Manifold and bow-tie meshes (oriented, at most two elements per edge)."""
    out = {}
    g = as_kind(np.random.default_rng(1).random((7 * 8, 3)), grid_quads(7, 6), "mixed")
    out["grid"] = g
    # two closed fans (cones) glued at their apex: an interior vertex with two fans
    V = np.concatenate([[[0, 0, 0]], _ring(6, 1, 1.0), _ring(9, 7, -1.0)])
    out["two_cones"] = SurfaceMesh(V, np.concatenate([_fan(6, True), _fan(9, True, first=7)[:, ::-1]]))
    # a closed fan and an open one at the same vertex: one chain and one cycle
    out["cone_and_fan"] = SurfaceMesh(V, np.concatenate([_fan(6, True), _fan(9, False, first=7)[:, ::-1]]))
    # three open fans at one vertex, and a plain bow-tie of two triangles
    V3 = np.concatenate([[[0, 0, 0]], _ring(15, 1, 0.0)])
    out["three_fans"] = SurfaceMesh(V3, np.concatenate([_fan(4, False), _fan(4, False, first=6),
                                                        _fan(5, False, first=11)]))
    out["bowtie"] = SurfaceMesh(V3[:5], [[0, 1, 2], [0, 3, 4]])
    # a vertex of valence 3000 (the doubling compacts to it) with unused vertices around
    V4 = np.concatenate([[[0, 0, 0]], _ring(3000, 1, 0.0), [[5, 5, 5]]])
    big = _fan(3000, True)
    out["big_disc"] = SurfaceMesh(V4, big)
    out["big_two_cones"] = SurfaceMesh(np.concatenate([V4, _ring(700, 0, 2.0)]),
                                       np.concatenate([big, _fan(700, True, first=3002)[:, ::-1]]))
    return out


FANS_AT_0 = {"grid": 1, "two_cones": 2, "cone_and_fan": 2, "three_fans": 3, "bowtie": 2,
             "big_disc": 1, "big_two_cones": 2}


@pytest.mark.parametrize("name", list(FANS_AT_0))
def test_fans_per_vertex(name):
    m = _meshes()[name]
    fans = m.fans_per_vertex()
    assert fans.dtype == np.int64
    assert fans[0] == FANS_AT_0[name]
    assert np.all(fans[1:][m.used_vertices[1:]] == 1)


def test_two_cones_apex_is_a_non_manifold_vertex():
    m = _meshes()["two_cones"]
    assert m.fans_per_vertex()[0] == 2
    with pytest.raises(NonManifoldError, match="non-manifold vertex 0: its elements form 2 separate fans"):
        m.check_topology()


def test_components_are_numbered_by_their_first_element():
    V = np.random.default_rng(0).random((20, 3))
    # patch B's first element comes first, patch A's vertices have the lower ids
    T = np.array([[10, 11, 12], [0, 1, 2], [1, 3, 2], [12, 11, 13], [5, 6, 7]])
    k, lab = SurfaceMesh(V, T).components
    assert k == 3
    np.testing.assert_array_equal(lab, [0, 1, 1, 0, 2])
    assert lab.dtype == np.int64


def test_closed_patch_next_to_an_open_one():
    V = np.concatenate([_ring(4, 0, 0.0), [[0, 0, 1], [0, 0, -1]], _ring(3, 6, 5.0)])
    ring = np.arange(4)
    octa = np.concatenate([np.stack([np.full(4, 4), ring, np.roll(ring, -1)], 1),
                           np.stack([np.full(4, 5), np.roll(ring, -1), ring], 1)])
    m = SurfaceMesh(V, np.concatenate([[[6, 7, 8]], octa]))
    with pytest.raises(ClosedSurfaceError, match="patch 1 of the surface is closed"):
        m.check_topology()


def test_element_areas_are_cached_and_read_only():
    m = _meshes()["grid"]
    at, aq = m.element_areas()
    assert m.element_areas()[0] is at
    assert not at.flags.writeable and not aq.flags.writeable
