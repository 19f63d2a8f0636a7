"""SurfaceMesh: validation, half-edges and edge table, fans, boundary loops, components, areas."""

from __future__ import annotations

import numpy as np
import pytest

from rreo_core import SurfaceMesh
from rreo_core.errors import (
    ClosedSurfaceError,
    EmptyMeshError,
    MeshError,
    NonManifoldError,
    OrientationError,
)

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


# ---------------------------------------------------------------------------- planar fixtures
def _square_with_hole():
    """A 3 x 3 grid of unit quads without its centre quad: a square annulus, CCW about +z."""
    x = np.arange(4.0)
    X, Y = np.meshgrid(x, x)
    V = np.stack([X.ravel(), Y.ravel(), np.zeros(16)], axis=1)
    Q = grid_quads(3, 3)
    return SurfaceMesh(V, quads=np.delete(Q, 4, axis=0))


def _loop_signed_area(p):
    return 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - p[:, 1] * np.roll(p[:, 0], -1)))


# ---------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        (dict(vertices=np.zeros((3, 2)), triangles=[[0, 1, 2]]), MeshError, r"vertices must be \(n, 3\)"),
        (dict(vertices=np.zeros((0, 3))), EmptyMeshError, "no vertices"),
        (dict(vertices=np.eye(3)), EmptyMeshError, "no elements"),
        (dict(vertices=np.eye(3), triangles=[[0, 1, 3]]), MeshError, "refers to vertex 3"),
        (dict(vertices=np.eye(3), triangles=[[0, 1, 1]]), MeshError, "repeats a vertex"),
        (dict(vertices=np.eye(3), triangles=[[0, 1, 2, 0]]), MeshError, r"triangles must be \(t, 3\)"),
        (dict(vertices=np.eye(3), triangles=[[0, 1.5, 2]]), MeshError, "integer vertex indices"),
        (dict(vertices=[[0, 0, np.nan], [1, 0, 0], [0, 1, 0]], triangles=[[0, 1, 2]]), MeshError,
         "vertex 0 has a non-finite coordinate"),
    ],
)
def test_bad_meshes_raise_typed_errors(kwargs, error, message):
    with pytest.raises(error, match=message):
        SurfaceMesh(**kwargs)


def test_blocks_are_read_only_int64_and_float_indices_are_accepted():
    m = SurfaceMesh(np.eye(3).tolist(), triangles=np.array([[0.0, 1.0, 2.0]]))
    assert m.triangles.dtype == np.int64 and m.quads.shape == (0, 4)
    assert not m.vertices.flags.writeable and not m.triangles.flags.writeable
    assert m.n_elements == 1 and m.n_vertices == 3


# ---------------------------------------------------------------------------- half-edges and edges
@pytest.mark.parametrize("kind", ["tri", "quad", "mixed"])
def test_edge_table_of_a_grid_satisfies_euler_and_counts(kind):
    nu, nv = 5, 4
    V = np.random.default_rng(2).random(((nu + 1) * (nv + 1), 3))
    m = as_kind(V, grid_quads(nu, nv), kind)
    edges, he_edge, count = m.edge_table
    he, elem, corner = m.halfedges
    assert len(he) == m.triangles.size + m.quads.size
    # every edge is a sorted pair, listed once, and each half-edge maps to its own edge
    assert np.all(edges[:, 0] < edges[:, 1])
    assert len(np.unique(edges, axis=0)) == len(edges)
    np.testing.assert_array_equal(edges[he_edge], np.sort(he, axis=1))
    assert count.sum() == len(he)
    # a disc: V - E + F = 1, and the boundary has 2 (nu + nv) edges
    assert m.n_vertices - len(edges) + m.n_elements == 1
    assert np.count_nonzero(count == 1) == 2 * (nu + nv)
    assert set(np.unique(count)) == {1, 2}
    # the half-edge starts at the element's corner ``corner``
    el_all = [el for _, el, _ in m.element_blocks()]
    starts = np.concatenate([el.ravel() for el in el_all])
    np.testing.assert_array_equal(he[:, 0], starts)
    nt = len(m.triangles)
    tri = elem < nt
    np.testing.assert_array_equal(m.triangles[elem[tri], corner[tri]], he[tri, 0])
    np.testing.assert_array_equal(m.quads[elem[~tri] - nt, corner[~tri]], he[~tri, 0])


def test_node_pairs_are_the_edges_then_the_quad_diagonals():
    m = as_kind(np.random.default_rng(3).random((30, 3)), grid_quads(5, 4), "mixed")
    pairs, local = m.node_pairs
    edges = m.edge_table[0]
    np.testing.assert_array_equal(pairs[: len(edges)], edges)
    assert np.all(pairs[:, 0] < pairs[:, 1]) and len(np.unique(pairs, axis=0)) == len(pairs)
    for (_, el, _), ids in zip(m.element_blocks(), local):
        for (i, j), pid in ids.items():
            np.testing.assert_array_equal(pairs[pid], np.sort(el[:, [i, j]], axis=1))
    # a quad's diagonals are new pairs here: no triangle of the grid joins opposite corners
    q = m.quads
    diag = np.sort(np.concatenate([q[:, [0, 2]], q[:, [1, 3]]]), axis=1)
    extra = {tuple(p) for p in pairs[len(edges):]}
    assert extra == {tuple(d) for d in diag} - {tuple(e) for e in edges}


def test_non_manifold_edge_and_inconsistent_orientation_are_named():
    V = np.random.default_rng(4).random((5, 3))
    with pytest.raises(NonManifoldError, match="non-manifold edge between vertices 0 and 1"):
        SurfaceMesh(V, [[0, 1, 2], [1, 0, 3], [0, 1, 4]]).check_topology()
    with pytest.raises(OrientationError, match="between vertices 1 and 2"):
        SurfaceMesh(V, [[0, 1, 2], [1, 2, 3]]).check_topology()
    SurfaceMesh(V, [[0, 1, 2], [2, 1, 3]]).check_topology()  # consistent: no error


def test_closed_surface_is_refused_unless_no_boundary_is_required():
    # a tetrahedron, consistently oriented
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    m = SurfaceMesh(V, [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    with pytest.raises(ClosedSurfaceError, match="closed"):
        m.check_topology()
    m.check_topology(require_boundary=False)
    assert m.boundary_loops() == []


# ---------------------------------------------------------------------------- boundary loops
@pytest.mark.parametrize("kind", ["tri", "quad", "mixed"])
def test_boundary_loops_of_an_annulus_follow_the_orientation(kind):
    base = _square_with_hole()
    m = as_kind(base.vertices, base.quads, kind)
    loops = m.boundary_loops()
    assert len(loops) == 2
    by_len = sorted(loops, key=len)
    hole, outer = by_len
    assert len(outer) == 12 and len(hole) == 4
    # interior on the left: the outer loop runs CCW, the hole CW
    assert _loop_signed_area(m.vertices[outer]) == pytest.approx(9.0)
    assert _loop_signed_area(m.vertices[hole]) == pytest.approx(-1.0)
    # consecutive loop vertices are boundary half-edges, closing the cycle
    bhe = {tuple(e) for e in m.boundary_halfedges()}
    for lp in loops:
        assert {(a, b) for a, b in zip(lp, np.roll(lp, -1))} <= bhe
    assert sum(len(lp) for lp in loops) == len(bhe)


def test_boundary_loop_of_a_long_strip_is_one_cycle():
    # 2000 quads in a row: the pointer jumping must rank a loop of 4002 half-edges
    m = SurfaceMesh(np.random.default_rng(5).random((2 * 2001, 3)), quads=grid_quads(2000, 1))
    (lp,) = m.boundary_loops()
    assert len(lp) == 4002 and len(np.unique(lp)) == 4002
    he = {tuple(e) for e in m.boundary_halfedges()}
    assert all((a, b) in he for a, b in zip(lp, np.roll(lp, -1)))


# ---------------------------------------------------------------------------- components
def test_split_components_largest_first_with_vertex_ids():
    big = SurfaceMesh(np.random.default_rng(6).random((12, 3)), quads=grid_quads(3, 2))
    V = np.concatenate([big.vertices, [[5, 5, 5], [6, 5, 5], [5, 6, 5]]])
    m = SurfaceMesh(V, triangles=[[12, 13, 14]], quads=big.quads)
    assert m.components[0] == 2
    (m0, ids0), (m1, ids1) = m.split_components()
    assert m0.n_elements == 6 and m1.n_elements == 1
    np.testing.assert_array_equal(m0.vertices, V[ids0])
    np.testing.assert_array_equal(m1.vertices, V[ids1])
    np.testing.assert_array_equal(ids1[m1.triangles], [[12, 13, 14]])
    np.testing.assert_array_equal(ids0[m0.quads], big.quads)


def test_submesh_drops_unused_vertices_and_keeps_orientation():
    m = _square_with_hole()
    keep = np.zeros(len(m.quads), dtype=bool)
    keep[:3] = True
    sub, ids = m.submesh(quad_mask=keep)
    assert sub.n_vertices == 8 and sub.used_vertices.all()
    np.testing.assert_array_equal(ids[sub.quads], m.quads[:3])


# ---------------------------------------------------------------------------- geometry
def test_element_areas_of_known_shapes():
    V = [[0, 0, 0], [3, 0, 0], [3, 4, 0], [0, 4, 0], [0, 0, 2]]
    m = SurfaceMesh(V, triangles=[[0, 1, 4]], quads=[[0, 1, 2, 3]])
    at, aq = m.element_areas()
    np.testing.assert_allclose(at, [3.0], rtol=1e-15)
    np.testing.assert_allclose(aq, [12.0], rtol=1e-15)
    assert m.area() == pytest.approx(15.0, rel=1e-15)
    assert m.scale() == pytest.approx(np.sqrt(9 + 16 + 4), rel=1e-15)


def test_triangulated_keeps_the_area_of_planar_quads_and_the_orientation():
    m = _square_with_hole()
    t = m.triangulated()
    assert len(t.quads) == 0 and len(t.triangles) == 2 * len(m.quads)
    assert t.area() == pytest.approx(m.area(), rel=1e-14)
    t.check_topology()
    v = t.vertices[t.triangles]
    cross_z = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])[:, 2]
    assert np.all(cross_z > 0)
