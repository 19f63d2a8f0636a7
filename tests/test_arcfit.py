"""Lines, arcs and circles fitted to closed loops: exact shapes, corners, tangents, the Hausdorff bound."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dxfread import sample_bulge_polyline, sample_circle
from rreo_core.arcfit import fit_loop, fit_outlines
from rreo_core.errors import InputError
from rreo_core.mesh import SurfaceMesh
from rreo_core.outline import Loop, Outline, polygon_area
from surfaces import plate_with_hole

TOL = 0.01


def densify(p, k=8):
    """Closed polyline ``p`` with every chord cut into ``k`` pieces, (k * len(p), 2)."""
    a, b = p, np.roll(p, -1, axis=0)
    f = np.arange(k) / k
    return (a[:, None] + f[None, :, None] * (b - a)[:, None]).reshape(-1, 2)


def polygon_distance(q, poly):
    """Distance of points ``q`` (n, 2) to the closed polygon ``poly`` (m, 2), chunked, (n,)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    d = b - a
    ln2 = np.einsum("ij,ij->i", d, d)
    out = []
    for s in range(0, len(q), 512):
        rel = q[s : s + 512, None] - a[None]
        t = np.clip(np.einsum("pek,ek->pe", rel, d) / ln2, 0, 1)
        out.append(np.linalg.norm(rel - t[..., None] * d[None], axis=2).min(axis=1))
    return np.concatenate(out)


#: Chords of the sampled fitted geometry are within this of it (mm): the measured Hausdorff
#: distance is exact to this much.
SAG = 1e-5


def written(f):
    """Dense points of a fitted loop, worked out by the DXF oracle from points and bulges alone."""
    if f.is_circle:
        return sample_circle(f.centre, f.radius, sag=SAG)
    return sample_bulge_polyline(np.column_stack([f.points, f.bulges]), sag=SAG)


def hausdorff(f, p):
    """Both-way distance between the fitted loop and the dense loop ``p`` (chords densified), to within ``SAG``."""
    w = written(f)
    return max(polygon_distance(densify(p, 4), w).max(), polygon_distance(w, p).max()) - SAG


def circle(cx, cy, r, n, cw=False):
    t = 2 * np.pi * np.arange(n) / n * (-1 if cw else 1)
    return np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)])


def rounded_rectangle(w, h, r, n_arc=60, step=1.0):
    """Counter-clockwise rounded rectangle sampled exactly: quarter circles and straight edges."""
    pts = []
    centres = [(w - r, r, -np.pi / 2), (w - r, h - r, 0.0), (r, h - r, np.pi / 2), (r, r, np.pi)]
    arcs = [np.column_stack([cx + r * np.cos(a0 + np.linspace(0, np.pi / 2, n_arc)),
                             cy + r * np.sin(a0 + np.linspace(0, np.pi / 2, n_arc))]) for cx, cy, a0 in centres]
    for k in range(4):
        pts.append(arcs[k])
        a, b = arcs[k][-1], arcs[(k + 1) % 4][0]
        m = max(1, int(np.linalg.norm(b - a) / step))
        pts.append(a + (b - a) * np.linspace(0, 1, m + 1)[1:-1, None])
    return np.concatenate(pts), [c[:2] for c in centres]


@pytest.mark.parametrize("cw", [False, True])
def test_a_sampled_circle_becomes_one_circle(cw):
    r, c = 37.5, (12.0, -4.0)
    p = circle(*c, r, 200, cw=cw)
    f = fit_loop(p, TOL)
    assert f.is_circle and f.n_entities == 1
    assert np.hypot(*(f.centre - c)) <= TOL
    assert abs(f.radius - r) <= TOL
    assert f.ccw is not cw
    assert f.deviation <= TOL
    assert hausdorff(f, p) <= TOL * (1 + 1e-6)


def test_a_polygon_too_coarse_for_a_circle_stays_chords():
    # a 12-gon of radius 10: its chords are 0.34 mm inside the circle, far beyond 0.01 mm
    p = circle(0, 0, 10, 12)
    f = fit_loop(p, TOL)
    assert not f.is_circle
    assert f.n_entities == 12 and not np.any(f.bulges)
    np.testing.assert_array_equal(f.points, p)


def test_rounded_rectangle_is_four_arcs_and_four_lines_with_tangent_joints():
    w, h, r = 100.0, 60.0, 8.0
    p, centres = rounded_rectangle(w, h, r)
    f = fit_loop(p, TOL)
    assert f.n_entities == 8
    s = f.segments()
    assert list(s["is_arc"]) == [True, False] * 4
    np.testing.assert_allclose(s["radius"][s["is_arc"]], r, atol=1e-6)
    np.testing.assert_allclose(s["centre"][s["is_arc"]], centres, atol=1e-6)
    np.testing.assert_allclose(s["sweep"][s["is_arc"]], np.pi / 2, atol=1e-6)
    assert f.tangent_mismatch().max() <= 1e-6
    assert f.n_kinks == 0
    exact_area = w * h - (4 - np.pi) * r**2
    assert f.area == pytest.approx(exact_area, abs=1e-6)
    assert hausdorff(f, p) <= TOL * (1 + 1e-6)


def test_rectangle_corners_stay_corners():
    w, h = 80.0, 30.0
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], dtype=float)
    f = fit_loop(corners, TOL)
    np.testing.assert_array_equal(f.points, corners)
    assert not np.any(f.bulges)
    # the same rectangle with many points along its edges: still four lines, corner to corner
    dense = densify(corners, 50)
    g = fit_loop(dense, TOL)
    assert g.n_entities == 4 and not np.any(g.bulges)
    assert {tuple(x) for x in g.points} == {tuple(x) for x in corners}
    np.testing.assert_allclose(g.tangent_mismatch(), np.pi / 2, atol=1e-12)


def test_a_filleted_corner_keeps_its_sharp_neighbour():
    # a quarter disc: two straight edges meeting at a right-angle corner, closed by a smooth arc
    r = 20.0
    t = np.linspace(0, np.pi / 2, 120)
    arc = np.column_stack([r * np.cos(t), r * np.sin(t)])
    edge_down = np.column_stack([np.zeros(19), np.linspace(r, 0, 21)[1:-1]])
    edge_right = np.column_stack([np.linspace(0, r, 21)[:-1], np.zeros(20)])
    p = np.concatenate([arc, edge_down, edge_right])
    f = fit_loop(p, TOL)
    s = f.segments()
    assert f.n_entities == 3 and s["is_arc"].sum() == 1
    assert s["radius"][s["is_arc"]][0] == pytest.approx(r, abs=1e-6)
    assert any(np.allclose(x, 0) for x in f.points)  # the corner is a joint
    assert f.area == pytest.approx(np.pi * r**2 / 4, abs=1e-6)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    amps=st.lists(st.floats(0.0, 0.08), min_size=3, max_size=3),
    phases=st.lists(st.floats(0.0, 2 * np.pi), min_size=3, max_size=3),
    n=st.integers(150, 700),
    tol=st.sampled_from([0.003, 0.01, 0.05]),
    jitter=st.floats(0.0, 0.4),
    seed=st.integers(0, 2**31 - 1),
)
def test_random_smooth_loops_meet_the_hausdorff_bound_both_ways(amps, phases, n, tol, jitter, seed):
    rng = np.random.default_rng(seed)
    t = 2 * np.pi * (np.arange(n) + jitter * rng.uniform(-0.5, 0.5, n)) / n
    rad = 30.0 * (1 + sum(a * np.cos((k + 2) * t + ph) for k, (a, ph) in enumerate(zip(amps, phases))))
    p = np.column_stack([rad * np.cos(t), 0.7 * rad * np.sin(t)])
    f = fit_loop(p, tol)
    assert f.deviation <= tol
    assert hausdorff(f, p) <= tol * (1 + 1e-6) + 1e-9
    assert f.n_entities <= n
    assert abs(f.area - polygon_area(p)) <= tol * np.linalg.norm(np.diff(p, axis=0), axis=1).sum() * 1.01


def test_zero_tolerance_keeps_every_chord_and_bad_input_is_refused():
    p = circle(0, 0, 5, 50)
    f = fit_loop(p, 0.0)
    np.testing.assert_array_equal(f.points, p)
    assert not np.any(f.bulges) and f.deviation == 0.0
    with pytest.raises(InputError, match="k >= 3"):
        fit_loop(p[:2], TOL)
    with pytest.raises(InputError, match="NaN"):
        fit_loop(np.array([[0, 0], [1, 0], [np.nan, 1]]), TOL)
    with pytest.raises(InputError, match=">= 0"):
        fit_loop(p, -1.0)
    with pytest.raises(InputError, match="geometry"):
        fit_outlines(Outline((Loop(p, np.arange(50), True),)), TOL, "spline")


def test_a_round_hole_in_a_developed_plane_comes_out_as_a_true_circle():
    from rreo_core.blank import develop

    r_hole = 12.0
    mesh = plate_with_hole(r_hole)
    # tilt the plate in 3D: the development must undo a rigid motion, not just drop z
    a = 0.6
    rot = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    mesh = SurfaceMesh(mesh.vertices @ rot.T + [5.0, -3.0, 20.0], quads=mesh.quads)
    blank = develop([mesh])
    assert blank.ok
    fitted = fit_outlines(blank.outline, TOL)
    outer = [f for f in fitted if f.is_outer]
    holes = [f for f in fitted if not f.is_outer]
    assert len(outer) == 1 and len(holes) == 1
    (hole,) = holes
    assert hole.is_circle and not hole.ccw
    assert abs(hole.radius - r_hole) <= TOL
    # the square's four sides are four lines meeting at its corners
    assert outer[0].n_entities == 4 and not np.any(outer[0].bulges)
    side = np.linalg.norm(outer[0].points - np.roll(outer[0].points, -1, axis=0), axis=1)
    np.testing.assert_allclose(side, 80.0, rtol=1e-6)


def test_the_demo_panels_hole_is_not_round_in_the_flat_and_stays_within_tolerance():
    # the demo panel is doubly curved: its round hole develops 0.4 mm out of round, so no circle
    # is within 0.01 mm of it, and its 72 chords (sagitta 0.02 mm for a 20 mm radius) admit no
    # arc either: the fit keeps it as it is rather than invent a circle
    from rreo_core.blank import develop
    from rreo_core.formats.meshfiles import read_mesh
    from rreo_core.samples import FORMED_PANEL

    blank = develop([read_mesh(FORMED_PANEL)])
    (hole,) = [lp for lp in blank.outline.loops if not lp.is_outer]
    f = fit_loop(hole.points, TOL, is_outer=False)
    assert not f.is_circle
    assert hausdorff(f, hole.points) <= TOL * (1 + 1e-6)
    # at a tolerance the hole's out-of-roundness fits in, it is one circle
    g = fit_loop(hole.points, 0.5, is_outer=False)
    assert g.is_circle and hausdorff(g, hole.points) <= 0.5 * (1 + 1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_the_batched_reach_gives_the_one_start_search_s_segments(monkeypatch, seed):
    """All starts grown together (arcfit.BATCH_REACH chords) make the same spans as growing each start alone."""
    import rreo_core.arcfit as af

    rng = np.random.default_rng(seed)
    n = 150
    t = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = 30 + 4 * np.cos(3 * t + seed) + 1.5 * np.sin(5 * t)
    pts = np.column_stack([r * np.cos(t), r * np.sin(t)])
    pts[:: 37] *= 1.02  # a few corners
    fits = []
    for reach in (af.BATCH_REACH, 1):  # 1: every start open, grown one at a time
        monkeypatch.setattr(af, "BATCH_REACH", reach)
        fits.append(fit_loop(pts, 0.01, tangent=False))
    a, b = fits
    assert a.n_entities == b.n_entities and a.n_entities < n
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_allclose(a.bulges, b.bulges, rtol=1e-12, atol=1e-15)
    assert a.deviation == pytest.approx(b.deviation, rel=1e-9) and a.deviation <= 0.01
