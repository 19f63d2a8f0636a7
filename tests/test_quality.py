"""Quality certificate (rreo_core.quality) and planar geometry (rreo_core.geometry2d)."""

import dataclasses
import pathlib

import numpy as np
import pytest

from rreo_core.geometry2d import points_in_polygon, segments_intersect_any
from rreo_core.mesh import SurfaceMesh
from rreo_core.outline import Loop, Outline, outline
from rreo_core.quality import AREA_RATIO_BOUND, certify, certify_layout, flipped_elements

REAL = pathlib.Path(__file__).resolve().parent.parent / ".." / "shared" / "data" / "real"


def plane_grid(nx=8, ny=6, quads=False, w=1.0, h=1.0, hole=None):
    """Planar grid on [0, w] x [0, h] (z = 0), optionally without the cells in ``hole`` (i0, i1, j0, j1)."""
    x, y = np.meshgrid(np.linspace(0, w, nx + 1), np.linspace(0, h, ny + 1), indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    vid = np.arange(v.shape[0]).reshape(nx + 1, ny + 1)
    cells = np.stack([vid[:-1, :-1], vid[1:, :-1], vid[1:, 1:], vid[:-1, 1:]], axis=-1)
    keep = np.ones((nx, ny), dtype=bool)
    if hole is not None:
        i0, i1, j0, j1 = hole
        keep[i0:i1, j0:j1] = False
    cells = cells[keep]
    if quads:
        return SurfaceMesh(v, None, cells)
    return SurfaceMesh(v, np.concatenate([cells[:, [0, 1, 2]], cells[:, [0, 2, 3]]]))


def signed_tri_areas(mesh, uv):
    a, b, c = (uv[mesh.triangles[:, k]] for k in range(3))
    return 0.5 * ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])


# ------------------------------------------------------------------------------ clean blanks
@pytest.mark.parametrize("quads", [False, True])
def test_planar_mesh_with_uv_equal_xy_passes(quads):
    m = plane_grid(quads=quads, hole=(3, 5, 2, 4))
    uv = m.vertices[:, :2].copy()
    c = certify(m, uv, outline(m, uv, allow_folded=True))
    assert c.ok, c.failures
    assert c.failures == []
    assert set(c.checks) == {
        "finite", "no_flipped_elements", "loops_do_not_self_intersect", "loops_do_not_overlap",
        "holes_inside_outer", "parts_do_not_overlap", "loop_lengths", "area_ratio",
    }
    assert all(p for p, _ in c.checks.values())
    assert "1 holes, all inside" in c.checks["holes_inside_outer"][1]
    d = c.to_dict()
    assert d["ok"] is True and d["checks"]["area_ratio"]["passed"] is True


def test_unused_vertex_with_nan_uv_is_fine_but_used_nan_fails():
    m0 = plane_grid(3, 3)
    m = SurfaceMesh(np.concatenate([m0.vertices, [[9, 9, 9]]]), m0.triangles)
    uv = np.concatenate([m0.vertices[:, :2], [[np.nan, np.nan]]])
    assert certify(m, uv, outline(m, uv, allow_folded=True)).ok
    uv[4] = np.nan
    c = certify(m, uv, outline(m, np.nan_to_num(uv), allow_folded=True))
    assert not c.ok
    assert c.failures == [
        "the flat positions of 1 vertices are NaN or infinite (first: vertex 4): the solver failed; "
        "try another initial map or report it"
    ]
    assert not c.checks["no_flipped_elements"][0]


# ------------------------------------------------------------------------------ flips
def test_planted_flip_is_counted_exactly():
    m = plane_grid(8, 8)
    uv = m.vertices[:, :2].copy()
    k = 4 * 9 + 4  # interior vertex (0.5, 0.5)
    uv[k] += [0.2, 0.17]  # pushed past its neighbours (grid step 0.125)
    expected = int((signed_tri_areas(m, uv) <= 0).sum())
    assert expected >= 2
    c = certify(m, uv, outline(m, uv, allow_folded=True))
    assert not c.ok
    assert not c.checks["no_flipped_elements"][0]
    msg = c.checks["no_flipped_elements"][1]
    assert msg.startswith(f"the blank folds over itself: {expected} of {m.n_elements} elements are flipped, near (")
    assert msg.endswith("the surface is strongly non-developable: cut it into patches")
    assert "mirrored" not in msg
    # the boundary is untouched, so the loop checks pass: the failure is the fold only
    assert c.checks["loops_do_not_self_intersect"][0]
    assert c.failures == [msg]


def test_mirrored_blank_flips_every_element():
    m = plane_grid(4, 3, quads=True)
    uv = m.vertices[:, :2] * [1, -1]
    flip = flipped_elements(m, uv)
    assert flip.all()
    c = certify(m, uv, outline(m, uv, allow_folded=True))
    assert "12 of 12 elements are flipped (the flat pattern is mirrored)" in c.checks["no_flipped_elements"][1]


def test_concave_flat_quad_counts_as_flipped():
    m = plane_grid(4, 4, quads=True)
    uv = m.vertices[:, :2].copy()
    k = 2 * 5 + 2  # interior vertex (0.5, 0.5), grid step 0.25
    uv[k] += [0.2, 0.2]  # into the upper-right quad, past its diagonal: that quad becomes concave
    flip = flipped_elements(m, uv)
    # the upper-right quad (cell (2, 2)) is now a dart: reflex corner at the moved vertex
    assert flip.sum() == 1
    q = m.quads[np.flatnonzero(flip)[0]]
    assert q[0] == k
    assert not certify(m, uv, outline(m, uv, allow_folded=True)).ok


# ------------------------------------------------------------------------------ loops
def bent_strip(turn=1.15, n=120, w=0.1):
    """A straight planar strip and a flat image of it rolled into a ring of ``turn`` turns."""
    length = 2 * np.pi * turn
    m = plane_grid(n, 2, w=length, h=w)
    x, y = m.vertices[:, 0], m.vertices[:, 1]
    r = 1 + w - y  # decreasing radius keeps the orientation
    th = x / (1 + w / 2)
    uv = np.stack([r * np.cos(th), r * np.sin(th)], axis=1)
    return m, uv


def test_self_overlapping_outline_fails_with_place():
    m, uv = bent_strip()
    assert not flipped_elements(m, uv).any()  # every element is fine on its own
    c = certify(m, uv, outline(m, uv, allow_folded=True))
    assert not c.ok
    assert not c.checks["loops_do_not_self_intersect"][0]
    assert c.checks["no_flipped_elements"][0]
    msg = c.checks["loops_do_not_self_intersect"][1]
    assert msg.startswith("boundary loop 0 (outer contour of part 1) crosses itself near (")
    # the places named lie where the ring overlaps its own start (angle below 0.15 turn)
    inner = msg[msg.index("near (") + 5 : msg.index("):")]
    pts = np.array([[float(s) for s in p.strip(" ()").split(",")] for p in inner.split("), (")])
    ang = np.mod(np.arctan2(pts[:, 1], pts[:, 0]), 2 * np.pi)
    assert (ang < 0.15 * 2 * np.pi + 0.05).all()
    # a ring of 0.9 turns does not overlap itself
    m2, uv2 = bent_strip(turn=0.9)
    assert certify(m2, uv2, outline(m2, uv2, allow_folded=True)).ok


def test_hole_outside_and_hole_crossing_outer():
    m = plane_grid(6, 6, hole=(2, 4, 2, 4))
    uv = m.vertices[:, :2].copy()
    ol = outline(m, uv, allow_folded=True)
    outer, hole = ol.outer[0], ol.holes[0]
    moved = dataclasses.replace(hole, points=hole.points + [2.0, 0.0])  # outside, not crossing
    c = certify(m, uv, Outline((outer, moved)))
    assert not c.checks["holes_inside_outer"][0]
    assert c.checks["loops_do_not_overlap"][0]
    assert c.checks["holes_inside_outer"][1].startswith(
        "boundary loop 1 (hole of part 1) lies outside its outer loop or inside another hole (near ("
    )
    crossing = dataclasses.replace(hole, points=hole.points + [0.6, 0.0])  # runs through the outer edge
    c = certify(m, uv, Outline((outer, crossing)))
    assert not c.checks["loops_do_not_overlap"][0]
    assert c.checks["loops_do_not_overlap"][1].startswith(
        "boundary loop 0 (outer contour of part 1) and boundary loop 1 (hole of part 1) overlap near ("
    )


def two_squares(offset):
    a = plane_grid(3, 3)
    b = plane_grid(3, 3)
    v = np.concatenate([a.vertices, b.vertices + [5, 0, 0]])
    m = SurfaceMesh(v, np.concatenate([a.triangles, b.triangles + a.n_vertices]))
    uv = np.concatenate([a.vertices[:, :2], b.vertices[:, :2] + offset])
    return m, uv


@pytest.mark.parametrize(
    "offset, ok, text",
    [
        ((1.5, 0.0), True, "2 parts, none overlapping"),
        ((0.5, 0.5), False, "parts 1 and 2 overlap near ("),
        ((0.25, 0.25), False, "parts 1 and 2 overlap near ("),
    ],
)
def test_parts_of_one_mesh_must_not_overlap(offset, ok, text):
    m, uv = two_squares(offset)
    c = certify(m, uv, outline(m, uv, allow_folded=True))
    assert c.checks["parts_do_not_overlap"][0] is ok
    assert text in c.checks["parts_do_not_overlap"][1]


def square_outline(x0, y0, s, part=0):
    p = np.array([[x0, y0], [x0 + s, y0], [x0 + s, y0 + s], [x0, y0 + s]], float)
    return Outline((Loop(p, np.arange(4), True, part),))


def test_certify_layout_apart_crossing_nested():
    assert certify_layout([square_outline(0, 0, 1), square_outline(2, 0, 1)])[0]
    ok, detail = certify_layout([square_outline(0, 0, 1), square_outline(0.5, 0.5, 1)])
    assert not ok and detail.startswith("parts 1 and 2 overlap near (")
    ok, detail = certify_layout([square_outline(0, 0, 3), square_outline(1, 1, 1)])
    assert not ok and detail == "part 2 lies on top of part 1 (near (1, 1)): move the parts apart"
    # a part inside another part's hole is legitimate nesting
    ring = Outline(
        square_outline(0, 0, 3).loops
        + (Loop(np.array([[0.5, 0.5], [0.5, 2.5], [2.5, 2.5], [2.5, 0.5]]), np.arange(4), False, 0),)
    )
    assert certify_layout([ring, square_outline(1, 1, 1)])[0]


# ------------------------------------------------------------------------------ area, convergence
def test_area_ratio_bound():
    m = plane_grid(4, 4)
    uv = m.vertices[:, :2] * 1.5
    c = certify(m, uv, outline(m, uv, allow_folded=True))
    assert [k for k, (p, _) in c.checks.items() if not p] == ["loop_lengths", "area_ratio"]
    assert c.checks["area_ratio"][1] == "blank area 2.25 = 2.25 x surface area 1 (allowed 1 +- 0.2)"
    assert c.failures[-1:] == [
        "the blank area is 225 % of the surface area (allowed 80 % to 120 %): "
        "the surface is strongly non-developable: cut it into patches"
    ]
    s = np.sqrt(1 + AREA_RATIO_BOUND) * 0.99
    assert certify(m, m.vertices[:, :2] * s, outline(m, m.vertices[:, :2] * s, allow_folded=True)).ok


def test_tube_opened_into_a_ring_fails_on_loop_lengths():
    n, k = 64, 4
    th, z = np.meshgrid(np.linspace(0, 2 * np.pi, n, endpoint=False), np.linspace(0, 1, k + 1), indexing="ij")
    v = np.stack([np.cos(th.ravel()), np.sin(th.ravel()), z.ravel()], axis=1)
    vid = np.arange(v.shape[0]).reshape(n, k + 1)
    nxt = np.roll(vid, -1, axis=0)
    cells = np.stack([vid[:, :-1], nxt[:, :-1], nxt[:, 1:], vid[:, 1:]], axis=-1).reshape(-1, 4)
    m = SurfaceMesh(v, None, cells)
    m.check_topology()
    # ring of 0.9 x the area: radii 0.4 .. 1.4 (outer loop 1.4 x, inner 0.4 x its 3-D length)
    r = 1.4 - z.ravel()
    uv = np.stack([r * np.cos(th.ravel()), r * np.sin(th.ravel())], axis=1)
    assert not flipped_elements(m, uv).any()
    c = certify(m, uv, outline(m, uv, allow_folded=True))
    assert [name for name, (p, _) in c.checks.items() if not p] == ["loop_lengths"]
    # the headline names the tube; the loop-length failure follows from the missing cut
    assert c.failures == [
        "the surface is a tube (a closed band with 2 boundary loops): no blank represents it without a cut from "
        "one boundary loop to another; select fewer faces or cut it open",
        "boundary loop 1 (hole of part 1) is 0.4 times its length on the surface (2 loops change length by "
        "more than 20 %): the blank is badly stretched there; a tube or a closed band needs a cut, a "
        "strongly curved surface must be cut into patches"
    ]


def cylinder_patch(n=16, k=6, radius=10.0, angle=np.pi / 2, height=8.0):
    th, z = np.meshgrid(np.linspace(0, angle, n + 1), np.linspace(0, height, k + 1), indexing="ij")
    v = np.stack([radius * np.cos(th.ravel()), radius * np.sin(th.ravel()), z.ravel()], axis=1)
    vid = np.arange(v.shape[0]).reshape(n + 1, k + 1)
    cells = np.stack([vid[:-1, :-1], vid[1:, :-1], vid[1:, 1:], vid[:-1, 1:]], axis=-1).reshape(-1, 4)
    return SurfaceMesh(v, None, cells)


def test_real_flatten_of_developable_patch_passes_and_unconverged_run_fails():
    from rreo_core.solver import flatten

    m = cylinder_patch()
    r = flatten(m)
    assert r.converged
    c = certify(m, r.uv, outline(m, r.uv, allow_folded=True), r)
    assert c.ok, c.failures
    assert c.checks["converged"] == (True, f"converged after {r.iterations} iterations")
    r1 = flatten(m, max_iter=1, tol=1e-300)
    assert not r1.converged
    c1 = certify(m, r1.uv, outline(m, r1.uv, allow_folded=True), r1)
    assert not c1.checks["converged"][0]
    assert c1.checks["converged"][1] == (
        f"the solver did not converge ({r1.stop_reason} after {r1.iterations} iterations): "
        "raise max_iter, lower theta or check the input surface"
    )


BUNNY = REAL / "common3d__stanford-bunny.obj"


@pytest.mark.skipif(not BUNNY.exists(), reason=f"real test data not found at {BUNNY}")
def test_flattened_bunny_fails_with_a_clear_message():
    from rreo_core.formats.meshfiles import read_mesh
    from rreo_core.repair import repair
    from rreo_core.solver import flatten

    mesh = repair(read_mesh(BUNNY)).mesh
    mesh.check_topology()
    # one iteration suffices: it folds from the start (a full run takes over a minute)
    r = flatten(mesh, max_iter=1)
    c = certify(mesh, r.uv, outline(mesh, r.uv, allow_folded=True), r)
    assert not c.ok
    assert not c.checks["no_flipped_elements"][0]
    assert c.failures[0].startswith("the blank folds over itself: ")
    assert "strongly non-developable: cut it into patches" in c.failures[0]
    n = int(c.failures[0].split(": ")[1].split(" of ")[0])
    assert n > 100


# ------------------------------------------------------------------------------ geometry2d
def star_polygons(g=100, k=10, seed=0):
    """g*g random star-shaped polygons, each inside its own unit cell: none crosses another."""
    rng = np.random.default_rng(seed)
    # jittered angles: gaps below pi, so each polygon is star-shaped about its centre
    t = (np.arange(k) + 0.8 * rng.random((g * g, k))) / k * 2 * np.pi
    r = 0.15 + 0.3 * rng.random((g * g, k))
    cx, cy = np.meshgrid(np.arange(g) + 0.5, np.arange(g) + 0.5)
    pts = np.stack([cx.ravel()[:, None] + r * np.cos(t), cy.ravel()[:, None] + r * np.sin(t)], axis=2)
    return list(pts)


def test_segments_big_clean_set_and_planted_crossing():
    loops = star_polygons()
    assert sum(len(p) for p in loops) == 100_000
    # 1e5 segments: a grid-bucketed search answers in well under a second, a quadratic pair
    # search would take minutes (no timing assert: the machine's load is not the code's)
    assert segments_intersect_any(loops) == []
    # plant: pull one vertex of polygon 4321 deep into its right neighbour (same row)
    loops[4321] = loops[4321].copy()
    j = int(np.argmax(loops[4321][:, 0]))
    loops[4321][j] = [4321 % 100 + 1.5, 4321 // 100 + 0.5]
    hits = segments_intersect_any(loops)
    assert hits
    assert {(a, c) for a, _, c, _ in hits} == {(4321, 4322)}
    k = len(loops[4321])
    assert {b for _, b, _, _ in hits} <= {j, (j - 1) % k}


def test_segment_special_cases():
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    assert segments_intersect_any([sq]) == []
    assert segments_intersect_any([sq + 1e7]) == []  # far from the origin
    assert segments_intersect_any([sq * 1e-6]) == []  # tiny
    # pinch: the loop visits (1, 0) twice (touching, not crossing)
    pinch = np.array([[0, 0], [1, 0], [2, -1], [2, 1], [1, 0], [0, 1]], float)
    assert segments_intersect_any([pinch]) != []
    # spike: the loop turns straight back on itself (adjacent segments overlap)
    spike = np.array([[0, 0], [2, 0], [1, 0], [1, 1]], float)
    assert (0, 0, 0, 1) in segments_intersect_any([spike])
    # two squares sharing part of an edge: the collinear overlap (1, 3) and two touching corners
    other = sq + [1, 0.5]
    assert segments_intersect_any([sq, other]) == [(0, 1, 1, 0), (0, 1, 1, 3), (0, 2, 1, 3)]
    # separate squares far apart: none
    assert segments_intersect_any([sq, sq + 5]) == []


def test_points_in_polygon_even_odd_with_hole():
    outer = np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float)
    hole = np.array([[1, 1], [1, 3], [3, 3], [3, 1]], float)
    rng = np.random.default_rng(3)
    p = rng.uniform(-1, 5, (5000, 2))
    expect = np.all((p > 0) & (p < 4), axis=1) & ~np.all((p > 1) & (p < 3), axis=1)
    np.testing.assert_array_equal(points_in_polygon(p, [outer, hole]), expect)
    np.testing.assert_array_equal(points_in_polygon(p, outer), np.all((p > 0) & (p < 4), axis=1))
    assert points_in_polygon(np.zeros((0, 2)), outer).shape == (0,)
