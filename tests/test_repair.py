"""Mesh repair: welding, orientation, degenerate elements (rreo_core.repair)."""

import numpy as np
import pytest

from rreo_core.errors import EmptyMeshError, MeshError, OrientationError
from rreo_core.mesh import SurfaceMesh
from rreo_core.repair import (
    DEGENERATE_REL_HEIGHT,
    WELD_REL_TOL,
    orient,
    remove_degenerate,
    repair,
    weld,
)


def grid_mesh(nx=12, ny=9, quads=True, size=1.0, offset=(0.0, 0.0, 0.0)):
    """A curved (cylindrical) grid: the left half quads, the right half triangles."""
    x, y = np.meshgrid(np.linspace(0, size, nx + 1), np.linspace(0, 0.7 * size, ny + 1), indexing="ij")
    r = 2.0 * size
    th = x.ravel() / r
    v = np.stack([r * np.sin(th), y.ravel(), r * (1 - np.cos(th))], axis=1) + np.asarray(offset)
    vid = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    a, b, c, d = vid[:-1, :-1], vid[1:, :-1], vid[1:, 1:], vid[:-1, 1:]
    cells = np.stack([a, b, c, d], axis=-1)  # (nx, ny, 4), counter-clockwise about +Z
    left = cells[: nx // 2].reshape(-1, 4) if quads else np.zeros((0, 4), int)
    right = cells[nx // 2 :].reshape(-1, 4) if quads else cells.reshape(-1, 4)
    tris = np.concatenate([right[:, [0, 1, 2]], right[:, [0, 2, 3]]])
    return SurfaceMesh(v, tris, left)


def explode(mesh):
    """STL style: every element gets its own copies of its corners."""
    v = mesh.vertices
    t, q = mesh.triangles, mesh.quads
    nv = np.concatenate([v[t.ravel()], v[q.ravel()]])
    nt = np.arange(t.size).reshape(-1, 3)
    nq = t.size + np.arange(q.size).reshape(-1, 4)
    return SurfaceMesh(nv, nt, nq)


def same_elements(a, b):
    """Element lists equal as sets of cyclic vertex sequences (same orientation)."""

    def canon(el):
        if len(el) == 0:
            return set()
        k = el.shape[1]
        rots = np.stack([np.roll(el, -s, axis=1) for s in range(k)], axis=1)  # (m, k, k)
        start = np.argmin(el, axis=1)
        return {tuple(r) for r in rots[np.arange(len(el)), start]}

    return canon(a.triangles) == canon(b.triangles) and canon(a.quads) == canon(b.quads)


def relabel(mesh, mapping, out):
    """The input mesh's elements expressed in the welded mesh's vertex ids."""
    return SurfaceMesh(out.vertices, mapping[mesh.triangles], mapping[mesh.quads])


# ------------------------------------------------------------------------------ weld
@pytest.mark.parametrize(
    "size, offset",
    [(1.0, (0, 0, 0)), (100.0, (1e7, -1e7, 1e7)), (1e-4, (0, 0, 0)), (1e-4, (1e3, 2e3, -5e2))],
)
def test_weld_restores_stl_style_duplicates(size, offset):
    base = grid_mesh(size=size, offset=offset)
    soup = explode(base)
    assert soup.n_vertices == 3 * len(base.triangles) + 4 * len(base.quads)
    out, mapping = weld(soup)
    assert out.n_vertices == base.n_vertices
    assert out.n_elements == base.n_elements
    # every input vertex maps to an output vertex at the same place (exactly: duplicates are bitwise)
    np.testing.assert_array_equal(out.vertices[mapping], soup.vertices)
    out.check_topology()
    # topology identical to the mesh before the explosion: match vertices by exact coordinates
    _, inv = np.unique(np.concatenate([base.vertices, out.vertices]), axis=0, return_inverse=True)
    inv = inv.ravel()
    base_of, out_of = inv[: base.n_vertices], inv[base.n_vertices :]
    to_out = np.empty(inv.max() + 1, dtype=np.int64)
    to_out[out_of] = np.arange(out.n_vertices)
    assert same_elements(relabel(base, to_out[base_of], out), out)
    assert len(out.boundary_loops()) == 1
    assert out.area() == pytest.approx(base.area(), rel=1e-12)


def test_weld_merges_near_duplicates_at_huge_offset_and_keeps_close_distinct_vertices():
    base = grid_mesh(size=50.0, offset=(1e7, 1e7, 1e7))
    soup = explode(base)
    rng = np.random.default_rng(1)
    # rounding noise of a few float64 spacings at 1e7 (about 2e-9 each)
    noise = rng.integers(-2, 3, soup.vertices.shape) * np.spacing(1e7)
    noisy = SurfaceMesh(soup.vertices + noise, soup.triangles, soup.quads)
    assert not np.array_equal(noisy.vertices, soup.vertices)
    out, mapping = weld(noisy)
    assert out.n_vertices == base.n_vertices
    out.check_topology()
    assert np.abs(out.vertices[mapping] - noisy.vertices).max() <= 8 * np.spacing(1e7)


def test_weld_is_relative_to_part_size():
    # a 1e-4 mm part whose closest distinct vertices are 1e-9 mm apart (1e-5 of the part) stay apart
    s = 1e-4
    v = np.array([[0, 0, 0], [s, 0, 0], [0, s, 0], [1e-9, s, 0], [s, s, 0]])
    m = SurfaceMesh(v, [[0, 1, 2], [1, 4, 3]])
    out, mapping = weld(m)
    assert out.n_vertices == 5
    # but at 1e-13 (1e-9 of the part) they merge, and the 2 triangles then share an edge
    v2 = v.copy()
    v2[3, 0] = 1e-13 * 0.5
    out2, mapping2 = weld(SurfaceMesh(v2, [[0, 1, 2], [1, 4, 3]]))
    assert out2.n_vertices == 4
    assert mapping2[3] == mapping2[2]


def test_weld_chain_merges_into_one_vertex_and_collapsed_elements_are_dropped():
    # three points 0.6 tol apart in a chain: 0-1 and 1-2 within tol, 0-2 not; all merge.
    tol = 1e-3
    v = np.array([[0, 0, 0], [0.6e-3, 0, 0], [1.2e-3, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    m = SurfaceMesh(v, [[0, 3, 4], [2, 4, 5], [0, 1, 5]])
    out, mapping = weld(m, tol=tol)
    assert mapping[0] == mapping[1] == mapping[2]
    assert out.n_vertices == 4
    assert out.n_elements == 2  # triangle (0, 1, 5) collapsed
    np.testing.assert_array_equal(out.vertices[mapping[0]], v[0])  # lowest id keeps its place


def test_weld_turns_quad_with_one_collapsed_edge_into_triangle():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 0], [2, 0, 0]])
    m = SurfaceMesh(v, [[1, 4, 2]], [[0, 1, 2, 3]])
    out, mapping = weld(m)
    assert len(out.quads) == 0 and len(out.triangles) == 2
    assert out.area() == pytest.approx(1.0)
    out.check_topology()


def test_weld_all_collapsed_raises():
    v = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 1e-20]])
    with pytest.raises(EmptyMeshError, match="collapse"):
        weld(SurfaceMesh(v, [[0, 1, 2]]), tol=1e-6)


def test_weld_drops_duplicated_elements():
    base = grid_mesh(4, 3)
    doubled = SurfaceMesh(base.vertices, np.concatenate([base.triangles, base.triangles[:5, [1, 2, 0]]]), base.quads)
    out, _ = weld(doubled)
    assert out.n_elements == base.n_elements
    out.check_topology()


# ------------------------------------------------------------------------------ orient
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_orient_repairs_random_flipped_subset(seed):
    base = grid_mesh(14, 10)
    rng = np.random.default_rng(seed)
    m = base.n_elements
    flip = rng.random(m) < 0.3
    nt = len(base.triangles)
    t = base.triangles.copy()
    q = base.quads.copy()
    t[flip[:nt]] = t[flip[:nt]][:, [0, 2, 1]]
    q[flip[nt:]] = q[flip[nt:]][:, [0, 3, 2, 1]]
    bad = SurfaceMesh(base.vertices, t, q)
    with pytest.raises(OrientationError):
        bad.check_topology()
    fixed, n = orient(bad)
    fixed.check_topology()
    assert n == flip.sum()  # the minority was flipped back
    assert same_elements(fixed, base)


def test_orient_majority_wins_and_patches_are_independent():
    a = grid_mesh(6, 4, quads=False)
    b = grid_mesh(6, 4, quads=True, offset=(10, 0, 0))
    # patch a: entirely reversed (all agree, so nothing to do); patch b: 2 elements flipped
    n_a = a.n_vertices
    ta = a.triangles[:, [0, 2, 1]]
    tb = b.triangles.copy() + n_a
    tb[:2] = tb[:2][:, [0, 2, 1]]
    m = SurfaceMesh(np.concatenate([a.vertices, b.vertices]), np.concatenate([ta, tb]), b.quads + n_a)
    fixed, n = orient(m)
    assert n == 2
    fixed.check_topology()
    np.testing.assert_array_equal(fixed.triangles[: len(ta)], ta)  # reversed patch left as it is


def test_orient_tie_prefers_plus_z():
    v = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    m = SurfaceMesh(v, [[0, 2, 1], [0, 2, 3]])  # first faces -Z, second +Z
    fixed, n = orient(m)
    assert n == 1
    normal_z = np.cross(fixed.vertices[fixed.triangles[:, 1]] - fixed.vertices[fixed.triangles[:, 0]],
                        fixed.vertices[fixed.triangles[:, 2]] - fixed.vertices[fixed.triangles[:, 0]])[:, 2]
    assert (normal_z > 0).all()


def moebius(n=24, quads=False):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    w = np.array([-0.3, 0.3])
    ang = t[:, None] / 2
    r = 1 + w[None, :] * np.cos(ang)
    v = np.stack([r * np.cos(t)[:, None], r * np.sin(t)[:, None], w[None, :] * np.sin(ang)], axis=-1)
    v = v.reshape(-1, 3)
    i = np.arange(n)
    a, b = 2 * i, 2 * i + 1
    c = 2 * ((i + 1) % n)
    d = c + 1
    # the last strip closes with a half twist: its far side is swapped
    c[-1], d[-1] = 1, 0
    cells = np.stack([a, c, d, b], axis=1)
    if quads:
        return SurfaceMesh(v, None, cells)
    return SurfaceMesh(v, np.concatenate([cells[:, [0, 1, 2]], cells[:, [0, 2, 3]]]))


@pytest.mark.parametrize("quads", [False, True])
def test_moebius_strip_is_not_orientable(quads):
    m = moebius(quads=quads)
    with pytest.raises(OrientationError, match="not orientable"):
        orient(m)
    with pytest.raises(OrientationError):
        repair(m)


# ------------------------------------------------------------------------------ degenerate
def diamond_with_needles(eps=1e-8):
    v = np.array([[0, 0, 0], [1, 0, 0], [1, eps, 0], [2, 0, 0], [1, 1, 0], [1, -1, 0]], float)
    t = [[0, 1, 2], [2, 1, 3], [0, 2, 4], [2, 3, 4], [1, 0, 5], [3, 1, 5]]
    return SurfaceMesh(v, t)


def test_needles_are_collapsed_without_opening_a_hole():
    m = diamond_with_needles()
    m.check_topology()
    out, n = remove_degenerate(m)
    assert n == 2
    assert out.n_elements == 4
    out.check_topology()
    assert out.area() == pytest.approx(2.0, rel=1e-12)
    assert not out.used_vertices[2]  # vertex 2 merged into vertex 1
    assert len(out.boundary_loops()) == 1 and len(out.boundary_loops()[0]) == 4


def cap_mesh():
    # a zero-area cap (a, b, c) with c the midpoint of a-b, the triangle (b, a, d) below it
    a, b, c, d, e = [0, 0, 0], [2, 0, 0], [1, 0, 0], [1, -1, 0], [1, 1, 0]
    f = [3, -1, 0]
    t = [[0, 1, 2], [1, 0, 3], [0, 2, 4], [2, 1, 4], [1, 3, 5]]
    return SurfaceMesh([a, b, c, d, e, f], t)


def test_interior_cap_is_removed_by_edge_flip_keeping_the_surface():
    m = cap_mesh()
    m.check_topology()
    out, n = remove_degenerate(m)
    assert n == 1
    out.check_topology()
    at, _ = out.element_areas()
    assert at.min() > 0.1
    assert out.area() == pytest.approx(m.area(), rel=1e-12)
    assert out.n_elements == m.n_elements
    np.testing.assert_array_equal(np.sort(out.boundary_loops()[0]), np.sort(m.boundary_loops()[0]))


def test_boundary_cap_is_dropped():
    # square (0, 1, 2, 3) and a zero-area flap (1, 4, 2)... with 4 on the boundary edge 1-2
    v = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1, 0.5, 0]]
    m = SurfaceMesh(v, [[0, 1, 4], [0, 4, 2], [0, 2, 3], [1, 2, 4]])
    m.check_topology()
    out, n = remove_degenerate(m)
    assert n == 1 and out.n_elements == 3
    out.check_topology()
    assert out.area() == pytest.approx(1.0)


def test_cap_next_to_a_quad_is_tolerated_and_reported():
    v = [[0, 0, 0], [2, 0, 0], [1, 0, 0], [2, -1, 0], [0, -1, 0], [1, 1, 0]]
    m = SurfaceMesh(v, [[0, 1, 2], [0, 2, 5], [2, 1, 5]], [[0, 4, 3, 1]])
    m.check_topology()
    r = repair(m)
    assert r.mesh.n_elements == 4
    assert any("tolerated" in w for w in r.warnings)


def test_good_mesh_is_left_alone():
    m = grid_mesh()
    out, n = remove_degenerate(m)
    assert n == 0
    np.testing.assert_array_equal(out.triangles, m.triangles)
    np.testing.assert_array_equal(out.quads, m.quads)
    r = repair(m)
    assert r.warnings == []
    np.testing.assert_array_equal(r.vertex_map, np.arange(m.n_vertices))


def test_concave_and_warped_quads_are_split_along_the_good_diagonal():
    # concave "dart": reflex corner at vertex 3
    v = np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [1.5, 0.5, 0], [4, 0, 0], [4, 2, 0]], float)
    m = SurfaceMesh(v, None, [[0, 1, 2, 3], [1, 4, 5, 2]])
    out, _ = remove_degenerate(m)
    assert len(out.quads) == 1 and len(out.triangles) == 2  # the convex quad stays a quad
    np.testing.assert_array_equal(out.quads[0], [1, 4, 5, 2])
    assert {tuple(sorted(t)) for t in out.triangles.tolist()} == {(1, 2, 3), (0, 1, 3)}
    out.check_topology()
    assert out.area() == pytest.approx(m.area(), rel=1e-12)
    # a twisted quad: corner 2 lifted by its size -> strongly non-planar
    w = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 1.0], [0, 1, 0]], float)
    out2, _ = remove_degenerate(SurfaceMesh(w, None, [[0, 1, 2, 3]]))
    assert len(out2.quads) == 0
    # diagonal 1-3 gives the two triangles whose normals agree best (cos 0.58 against 0.5)
    assert {tuple(sorted(t)) for t in out2.triangles.tolist()} == {(1, 2, 3), (0, 1, 3)}
    # a mildly warped quad stays a quad
    w[2, 2] = 0.01
    out3, _ = remove_degenerate(SurfaceMesh(w, None, [[0, 1, 2, 3]]))
    assert len(out3.quads) == 1


def test_bowtie_quad_is_reported():
    v = [[0, 0, 0], [1, 1, 0], [1, 0, 0], [0, 1, 0]]
    with pytest.raises(MeshError, match="quad 0 .*bow-tie"):
        repair(SurfaceMesh(v, None, [[0, 1, 2, 3]]))


# ------------------------------------------------------------------------------ repair
def test_repair_soup_with_flips_and_needles_is_traceable():
    base = grid_mesh(10, 8)
    soup = explode(base)
    rng = np.random.default_rng(7)
    t = soup.triangles.copy()
    flip = rng.random(len(t)) < 0.25
    t[flip] = t[flip][:, [0, 2, 1]]
    m = SurfaceMesh(soup.vertices, t, soup.quads)
    r = repair(m)
    r.mesh.check_topology()
    assert r.warnings[0] == f"welded {soup.n_vertices - base.n_vertices} duplicated vertices"
    assert r.warnings[-1] == f"re-oriented {int(flip.sum())} elements"
    np.testing.assert_array_equal(r.mesh.vertices[r.vertex_map], m.vertices)
    assert r.mesh.area() == pytest.approx(base.area(), rel=1e-12)


def test_tolerances_are_named_and_small():
    assert 0 < WELD_REL_TOL <= 1e-6
    assert 0 < DEGENERATE_REL_HEIGHT <= 1e-4


# ----------------------------------------------------------------- pinched vertices (issue 18 item 9)
def _grid_squares(keep):
    """Unit squares (i, j) of a 3 x 3 grid, those in ``keep``, scaled to 10 mm."""
    ids = np.arange(16).reshape(4, 4)
    x, y = np.meshgrid(np.arange(4.0), np.arange(4.0))
    V = np.column_stack([x.ravel(), y.ravel(), np.zeros(16)]) * 10.0
    Q = [[ids[j, i], ids[j, i + 1], ids[j + 1, i + 1], ids[j + 1, i]] for i, j in keep]
    return SurfaceMesh(V, quads=np.array(Q))


def test_hole_touching_the_outer_boundary_is_developed_as_one_part():
    from rreo_core.blank import develop

    keep = [(i, j) for i in range(3) for j in range(3) if (i, j) not in {(0, 0), (1, 1)}]
    m = _grid_squares(keep)
    assert m.fans_per_vertex().max() == 2  # vertex (1, 1): the hole meets the corner notch there
    b = develop([m])
    assert len(b.parts) == 1 and b.ok
    assert [lp.is_outer for lp in b.outline.loops] == [True]  # the hole is now part of the outline
    assert b.outline.area == pytest.approx(700.0, rel=1e-9)


def test_patches_touching_at_a_corner_become_two_parts():
    from rreo_core.blank import develop

    m = _grid_squares([(0, 0), (1, 1)])
    b = develop([m])
    assert len(b.parts) == 2 and b.ok
    assert sorted(round(p.outline.area, 9) for p in b.parts) == [100.0, 100.0]


def test_split_pinched_vertices_leaves_manifold_meshes_alone():
    from rreo_core.repair import split_pinched_vertices

    m = _grid_squares([(i, j) for i in range(3) for j in range(3)])
    out, n, src = split_pinched_vertices(m)
    assert out is m and n == 0 and np.array_equal(src, np.arange(16))
