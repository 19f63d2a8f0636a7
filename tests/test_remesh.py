"""The even remesh of a CAD tessellation (rreo_core.remesh): same surface, alike triangles."""

import numpy as np
import pytest

from rreo_core.mesh import SurfaceMesh
from rreo_core.remesh import CLOSED_MAX_ELEMENTS, closed_even_size, closed_surface, remesh_even

R = 50.0


def uv_sphere(n_lat=24, n_lon=64, radius=R):
    """A sphere meshed along its parameters, as CAD tessellators do: a fan of n_lon needles at
    each pole and rows that narrow towards them; outward."""
    lat = np.linspace(-np.pi / 2, np.pi / 2, n_lat + 1)[1:-1]
    lon = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    ring = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1).reshape(-1, 3)
    v = radius * np.concatenate([ring, [[0, 0, -1], [0, 0, 1]]])
    south, north = len(v) - 2, len(v) - 1
    ids = np.arange(len(ring)).reshape(len(lat), n_lon)
    a, b = ids[:-1], np.roll(ids[:-1], -1, axis=1)
    c, d = np.roll(ids[1:], -1, axis=1), ids[1:]
    tris = [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3),
            np.stack([np.full(n_lon, south), np.roll(ids[0], -1), ids[0]], -1),
            np.stack([np.full(n_lon, north), ids[-1], np.roll(ids[-1], -1)], -1)]
    return v, np.concatenate(tris)


def quality(v, t):
    """(t,) float: 4 sqrt(3) area / sum of squared edges, 1 for an equilateral triangle."""
    e = np.linalg.norm(v[t[:, [1, 2, 0]]] - v[t], axis=2)
    area = 0.5 * np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1)
    return 4 * np.sqrt(3) * area / (e ** 2).sum(axis=1)


def valences(t):
    e = np.unique(np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1), axis=0)
    return np.bincount(e.ravel())


def test_a_uv_sphere_becomes_an_even_mesh_of_the_same_closed_outward_sphere():
    v, t = uv_sphere()
    assert closed_surface(v, t) and valences(t).max() == 64 and quality(v, t).min() < 0.2
    v2, t2 = remesh_even(v, t)
    m = SurfaceMesh(v2, t2)
    assert closed_surface(v2, t2)
    assert m.n_vertices - len(valences(t2).nonzero()[0]) == 0
    n_edges = len(np.unique(np.sort(np.concatenate([t2[:, [0, 1]], t2[:, [1, 2]], t2[:, [2, 0]]]), axis=1), axis=0))
    assert m.n_vertices - n_edges + len(t2) == 2  # still a sphere
    # alike triangles: no fan, no needle
    assert valences(t2).max() <= 9 and valences(t2).min() >= 4
    assert quality(v2, t2).min() > 0.4 and np.median(quality(v2, t2)) > 0.9
    # on the input triangles: within their chord deviation of the sphere, never outside it
    r = np.linalg.norm(v2, axis=1)
    e = np.linalg.norm(v[t[:, [1, 2, 0]]] - v[t], axis=2)
    circum = e.prod(axis=1) / (4 * 0.5 * np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1))
    inner = np.sqrt(R ** 2 - circum.max() ** 2)  # no point of a facet is nearer the centre than its plane
    assert r.max() <= R * (1 + 1e-12) and r.min() >= inner * (1 - 1e-12)
    area = lambda v, t: 0.5 * np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1).sum()
    assert area(v2, t2) == pytest.approx(area(v, t), rel=5e-3)
    assert 0.7 * len(t) < len(t2) < 1.3 * len(t)  # about as many triangles
    # every triangle faces out, as the input did
    n = np.cross(v2[t2[:, 1]] - v2[t2[:, 0]], v2[t2[:, 2]] - v2[t2[:, 0]])
    assert np.all(np.einsum("ij,ij->i", n, v2[t2].mean(axis=1)) > 0)


def test_an_open_cap_keeps_its_rim_and_a_closed_can_keeps_its_creases():
    v, t = uv_sphere(n_lat=24, n_lon=48)
    north = v[:, 2] > -1e-9  # the upper half, rim on the equator: an open cap
    keep = np.all(north[t], axis=1)
    used = np.unique(t[keep])
    new = np.full(len(v), -1)
    new[used] = np.arange(len(used))
    cv, ct = v[used], new[t[keep]]
    assert not closed_surface(cv, ct)
    rim = np.unique(SurfaceMesh(cv, ct).boundary_halfedges())
    v2, t2 = remesh_even(cv, ct)
    rim2 = np.unique(SurfaceMesh(v2, t2).boundary_halfedges())
    # the same rim, node for node
    a = cv[rim][np.lexsort(cv[rim].T)]
    b = v2[rim2][np.lexsort(v2[rim2].T)]
    np.testing.assert_array_equal(a, b)
    assert valences(t2).max() <= 9 and quality(v2, t2).min() > 0.3
    # a can: a tube of tall quads split in two and two fan lids, closed, creases at both rims
    n, h = 48, 60.0
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([R * np.cos(ang), R * np.sin(ang)], axis=1)
    cv = np.concatenate([np.c_[ring, np.zeros(n)], np.c_[ring, np.full(n, h)], [[0, 0, 0], [0, 0, h]]])
    i, j = np.arange(n), (np.arange(n) + 1) % n
    ct = np.concatenate([np.stack([i, j, j + n], 1), np.stack([i, j + n, i + n], 1),
                         np.stack([np.full(n, 2 * n), j, i], 1), np.stack([np.full(n, 2 * n + 1), i + n, j + n], 1)])
    assert closed_surface(cv, ct)
    v2, t2 = remesh_even(cv, ct)
    assert closed_surface(v2, t2)
    # the rims are kept node for node, and every node lies on a lid or on the tube's facets
    for z in (0.0, h):
        rim2 = v2[(np.abs(v2[:, 2] - z) < 1e-12) & (np.linalg.norm(v2[:, :2], axis=1) > R * np.cos(np.pi / n) - 1e-9)]
        np.testing.assert_array_equal(np.sort(rim2[:, :2], axis=0), np.sort(ring, axis=0))
    on_lid = (np.abs(v2[:, 2]) < 1e-9) | (np.abs(v2[:, 2] - h) < 1e-9)
    rr = np.linalg.norm(v2[:, :2], axis=1)
    on_tube = (rr >= R * np.cos(np.pi / n) - 1e-9) & (rr <= R + 1e-9)
    assert np.all(on_lid | on_tube)
    # no triangle crosses a rim: each lies in a lid or on the tube
    tri_lid = np.all(np.abs(v2[t2][..., 2] - v2[t2][:, :1, 2]) < 1e-9, axis=1)
    tri_tube = np.all(on_tube[t2], axis=1)
    assert np.all(tri_lid | tri_tube)


def test_a_closed_selection_is_meshed_again_with_at_most_the_closed_cap():
    v, t = uv_sphere(n_lat=48, n_lon=96)  # 9024 triangles, fans of 96 needles
    v2, t2 = remesh_even(v, t, closed_even_size(v, t))
    assert closed_surface(v2, t2) and abs(len(t2) - CLOSED_MAX_ELEMENTS) < 0.1 * CLOSED_MAX_ELEMENTS
    v, t = uv_sphere(n_lat=12, n_lon=32)  # coarser than the cap: its own count
    assert closed_even_size(v, t) > closed_even_size(*uv_sphere(n_lat=48, n_lon=96))
    assert 0.7 * len(t) < len(remesh_even(v, t, closed_even_size(v, t))[1]) < 1.3 * len(t)
