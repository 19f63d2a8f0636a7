"""Initial flat maps: LSCM, Floater's shape-preserving map with its convex boundary, projection."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import Delaunay

from rreo_core import SurfaceMesh
from rreo_core.initial import average_normal, convex_boundary, floater, lscm, projection

from surfaces import as_kind, cylinder_patch, grid_quads, procrustes_error, spherical_cap


def _rotation_3d(seed):
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q * np.sign(np.linalg.det(q))


def _planar_disc(seed=0, n=200):
    """A Delaunay triangulation of random points in the unit disc, CCW in (x, y), and (x, y)."""
    rng = np.random.default_rng(seed)
    a = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    rim = np.stack([np.cos(a), np.sin(a)], axis=1)
    r, t = np.sqrt(rng.random(n)) * 0.95, rng.random(n) * 2 * np.pi
    p = np.concatenate([rim, np.stack([r * np.cos(t), r * np.sin(t)], axis=1)]) * 50.0
    tri = Delaunay(p).simplices
    e = p[tri]
    tri = np.where((_signed_areas(p, tri) < 0)[:, None], tri[:, ::-1], tri)
    return p, tri


def _signed_areas(uv, el):
    """Signed flat areas of triangles (shoelace)."""
    x = uv[el]
    return 0.5 * np.sum(x[..., 0] * np.roll(x[..., 1], -1, axis=1) - x[..., 1] * np.roll(x[..., 0], -1, axis=1), axis=1)


def _similarity_error(uv, ref):
    """Max residual of the best similarity (rotation, scale, shift) taking ``ref`` to ``uv``, the scale
    and the determinant sign of the rotation (via the complex least-squares fit)."""
    z = (uv[:, 0] + 1j * uv[:, 1]) - (uv[:, 0] + 1j * uv[:, 1]).mean()
    w = (ref[:, 0] + 1j * ref[:, 1]) - (ref[:, 0] + 1j * ref[:, 1]).mean()
    c = np.vdot(w, z) / np.vdot(w, w)  # z ~ c w: orientation preserving
    return float(np.abs(z - c * w).max()), float(abs(c))


# ---------------------------------------------------------------------------- LSCM
@pytest.mark.parametrize("kind", ["tri", "quad", "mixed"])
def test_lscm_of_a_tilted_planar_mesh_is_the_plane_up_to_a_similarity(kind):
    nu, nv = 9, 6
    x, y = np.meshgrid(np.linspace(0, 90, nu + 1) ** 1.1, np.linspace(0, 40, nv + 1))
    flat = np.stack([x.ravel(), y.ravel()], axis=1)
    V = np.concatenate([flat, np.zeros((len(flat), 1))], axis=1) @ _rotation_3d(1).T + [5, -3, 7]
    m = as_kind(V, grid_quads(nu, nv), kind)
    uv = lscm(m)
    err, scale = _similarity_error(uv, flat)
    assert err < 1e-9 * np.ptp(flat)  # orientation-preserving: no mirror image either
    assert scale == pytest.approx(1.0, rel=1e-9)  # pinned at their 3D distance: an isometry


def test_lscm_of_a_planar_disc_keeps_every_triangle_positive():
    p, tri = _planar_disc()
    m = SurfaceMesh(np.concatenate([p, np.zeros((len(p), 1))], axis=1), tri)
    uv = lscm(m)
    assert _similarity_error(uv, p)[0] < 1e-9 * 100
    assert np.all(_signed_areas(uv, tri) > 0)


# ---------------------------------------------------------------------------- Floater
def _assert_convex_ccw(poly):
    e = np.roll(poly, -1, axis=0) - poly
    turn = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    scale = np.linalg.norm(e, axis=1) * np.roll(np.linalg.norm(e, axis=1), -1)
    assert np.all(turn >= -1e-9 * scale)  # collinear points on a side, never a reflex corner
    assert _signed_areas(poly, np.arange(len(poly))[None])[0] > 0


@pytest.mark.parametrize("kind", ["tri", "mixed"])
def test_floater_of_a_disc_is_injective_with_a_convex_boundary(kind):
    if kind == "tri":
        m = spherical_cap(deg=50.0, n=12)
    else:
        m, _ = cylinder_patch("mixed", nu=16, nv=6)
    uv = floater(m)
    assert np.all(np.isfinite(uv))
    for _, el, _ in m.element_blocks():
        if el.shape[1] == 3:
            assert np.all(_signed_areas(uv, el) > 0)
        else:  # every corner of a quad turns left
            x = uv[el]
            a, b = np.roll(x, -1, axis=1) - x, np.roll(x, 1, axis=1) - x
            assert np.all(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0] > 0)
    (loop,) = m.boundary_loops()
    _assert_convex_ccw(uv[loop])
    # the boundary's length is the 3D loop's length: its vertices are placed by arc length on a
    # polygon of that perimeter whose corners are loop vertices
    l3 = np.linalg.norm(np.roll(m.vertices[loop], -1, axis=0) - m.vertices[loop], axis=1).sum()
    l2 = np.linalg.norm(np.roll(uv[loop], -1, axis=0) - uv[loop], axis=1).sum()
    assert l2 == pytest.approx(l3, rel=1e-12)


def test_floater_of_an_annulus_is_injective():
    x = np.arange(6.0)
    X, Y = np.meshgrid(x, x)
    V = np.stack([X.ravel(), Y.ravel(), 0.05 * (X.ravel() - 2.5) ** 2], axis=1)
    Q = np.delete(grid_quads(5, 5), [12], axis=0)  # the centre quad is the hole
    m = SurfaceMesh(V, quads=Q).triangulated()
    uv = floater(m)
    assert np.all(_signed_areas(uv, m.triangles) > 0)
    outer = max(m.boundary_loops(), key=len)
    _assert_convex_ccw(uv[outer])


def test_convex_boundary_of_a_planar_square_is_the_square():
    m = SurfaceMesh(np.array([[0, 0, 0], [2, 0, 0], [4, 0, 0], [4, 4, 0], [0, 4, 0], [2, 2, 0.0]]),
                    [[0, 1, 5], [1, 2, 5], [2, 3, 5], [3, 4, 5], [4, 0, 5]])
    (loop,) = m.boundary_loops()
    pos = convex_boundary(m, loop)
    err, sign = procrustes_error(pos, m.vertices[loop, :2])
    assert err < 1e-12 and sign == 1.0


def test_average_normal_of_a_rotated_plane():
    R = _rotation_3d(7)
    p, tri = _planar_disc(3, 50)
    V = np.concatenate([p, np.zeros((len(p), 1))], axis=1) @ R.T
    np.testing.assert_allclose(average_normal(SurfaceMesh(V, tri)), R[:, 2], atol=1e-14)


# ---------------------------------------------------------------------------- projection
def test_projection_of_a_nearly_planar_patch_is_accepted_and_isometric_on_the_plane():
    x = np.linspace(0, 100, 11)
    X, Y = np.meshgrid(x, x)
    flat = np.stack([X.ravel(), Y.ravel()], axis=1)
    bump = 2.0 * np.sin(X.ravel() / 30.0) * np.cos(Y.ravel() / 40.0)
    V = np.concatenate([flat, bump[:, None]], axis=1) @ _rotation_3d(2).T
    m = SurfaceMesh(V, quads=grid_quads(10, 10))
    uv, ok = projection(m)
    assert ok
    # the projection on the average plane: a rigid image of the (x, y) of the patch, up to the
    # small tilt of the average normal
    assert procrustes_error(uv, flat)[0] < 0.01 * 100


def test_projection_of_an_exact_plane_is_exact():
    R = _rotation_3d(3)
    p, tri = _planar_disc(4, 80)
    m = SurfaceMesh(np.concatenate([p, np.zeros((len(p), 1))], axis=1) @ R.T, tri)
    uv, ok = projection(m)
    assert ok
    err, sign = procrustes_error(uv, p)
    assert err < 1e-10 * 100 and sign == 1.0


def test_projection_of_a_half_cylinder_is_refused():
    m, _ = cylinder_patch("quad", phi=np.pi, nu=24)
    _, ok = projection(m)
    assert not ok
    m, _ = cylinder_patch("tri", phi=np.pi, nu=24)
    assert not projection(m)[1]
    # a shallow arc of the same cylinder projects fine
    m, _ = cylinder_patch("quad", phi=0.5, nu=24)
    assert projection(m)[1]
