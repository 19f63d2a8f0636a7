"""Generated test surfaces with known exact developments (shared by the tests and benchmarks)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay

from rreo_core import SurfaceMesh


def grid_quads(nu, nv):
    """(nu*nv, 4) quads of a (nv+1) x (nu+1) node grid, node id = i * (nu + 1) + j, CCW in (u, v)."""
    ids = np.arange((nu + 1) * (nv + 1)).reshape(nv + 1, nu + 1)
    return np.stack([ids[:-1, :-1], ids[:-1, 1:], ids[1:, 1:], ids[1:, :-1]], axis=-1).reshape(-1, 4)


def as_kind(V, Q, kind, seed=0):
    """A mesh of the grid quads as 'quad', 'tri' (each quad split) or 'mixed' (a random half split)."""
    if kind == "quad":
        return SurfaceMesh(V, quads=Q)
    if kind == "tri":
        return SurfaceMesh(V, quads=Q).triangulated()
    rng = np.random.default_rng(seed)
    split = rng.random(len(Q)) < 0.5
    t = SurfaceMesh(V, quads=Q[split]).triangulated().triangles
    return SurfaceMesh(V, triangles=t, quads=Q[~split])


def cylinder_patch(kind="quad", R=80.0, phi=2.0, H=60.0, nu=24, nv=10):
    """Cylinder patch and its exact development (chord widths: the mesh's own isometry)."""
    a = np.linspace(0.0, phi, nu + 1)
    y = np.linspace(0.0, H, nv + 1)
    A, Y = np.meshgrid(a, y)
    V = np.stack([R * np.sin(A.ravel()), Y.ravel(), R * np.cos(A.ravel())], axis=1)
    chord = 2 * R * np.sin(0.5 * phi / nu)
    J, _ = np.meshgrid(np.arange(nu + 1), y)
    exact = np.stack([J.ravel() * chord, Y.ravel()], axis=1)
    # orientation: u along the arc, v along y; normal points outward (+z at a=0)
    return as_kind(V, grid_quads(nu, nv)[:, ::-1], kind), exact


def cone_patch(kind="quad", r1=30.0, r2=70.0, h=50.0, phi=2.5, nu=24, nv=8):
    """Cone frustum patch; every quad is a planar trapezoid, so the mesh develops exactly."""
    a = np.linspace(0.0, phi, nu + 1)
    t = np.linspace(0.0, 1.0, nv + 1)
    A, T = np.meshgrid(a, t)
    r = r1 + (r2 - r1) * T
    z = h * T
    V = np.stack([r.ravel() * np.cos(A.ravel()), r.ravel() * np.sin(A.ravel()), z.ravel()], axis=1)
    apex = np.array([0.0, 0.0, -h * r1 / (r2 - r1)])
    g = V - apex
    s = np.linalg.norm(g, axis=1)
    # flat angle between neighbouring generators = their 3D angle
    g0 = g[: nu + 1] / s[: nu + 1, None]
    gam = np.arccos(np.clip(np.sum(g0[:-1] * g0[1:], axis=1), -1, 1))
    ang = np.concatenate([[0.0], np.cumsum(gam)])
    angs = np.tile(ang, nv + 1)
    exact = np.stack([s * np.cos(angs), s * np.sin(angs)], axis=1)
    return as_kind(V, grid_quads(nu, nv), kind), exact


def bent_strip(kind="quad", width=20.0, n_along=60, n_across=4):
    """A strip bent into an S (two opposite cylinder arcs joined by straight parts), developable."""
    # centre line in the x-z plane: polyline with known arc length
    s = np.linspace(0.0, 1.0, n_along + 1)
    theta = np.where(s < 0.5, np.pi * s * 2, np.pi * (1 - (s - 0.5) * 2))  # curvature sign change
    # integrate a curve with heading theta(s) for total length L
    L = 200.0
    ds = L / n_along
    heading = np.pi * np.sin(2 * np.pi * s)  # smooth S
    x = np.concatenate([[0.0], np.cumsum(np.cos(heading[:-1]) * ds)])
    z = np.concatenate([[0.0], np.cumsum(np.sin(heading[:-1]) * ds)])
    del theta
    y = np.linspace(0.0, width, n_across + 1)
    X = np.tile(x, n_across + 1)
    Z = np.tile(z, n_across + 1)
    Y = np.repeat(y, n_along + 1)
    V = np.stack([X, Y, Z], axis=1)
    seg = np.linalg.norm(np.diff(np.stack([x, z], axis=1), axis=0), axis=1)
    u = np.concatenate([[0.0], np.cumsum(seg)])
    exact = np.stack([np.tile(u, n_across + 1), Y], axis=1)
    return as_kind(V, grid_quads(n_along, n_across)[:, ::-1], kind), exact


def ring_disk(n):
    """The unit disk as ``n`` rings of points (6k on ring k, turned 0.37 k) and their Delaunay
    triangles, counter-clockwise in the disk: ``(p (N, 2), tri (M, 3))``."""
    pts = [np.zeros((1, 2))]
    for k in range(1, n + 1):  # one iteration per ring
        m = 6 * k
        a = np.linspace(0, 2 * np.pi, m, endpoint=False) + 0.37 * k
        pts.append(k / n * np.stack([np.cos(a), np.sin(a)], axis=1))
    p = np.vstack(pts)
    tri = Delaunay(p).simplices
    e = p[tri]
    sa = (e[:, 1, 0] - e[:, 0, 0]) * (e[:, 2, 1] - e[:, 0, 1]) - (e[:, 2, 0] - e[:, 0, 0]) * (e[:, 1, 1] - e[:, 0, 1])
    return p, np.where((sa < 0)[:, None], tri[:, ::-1], tri)


def spherical_cap(R=100.0, deg=40.0, n=30, seed=0):
    """Triangulated spherical cap (polar point rings + Delaunay in the parameter disk)."""
    p, tri = ring_disk(n)
    th = np.radians(deg) * np.linalg.norm(p, axis=1)
    ph = np.arctan2(p[:, 1], p[:, 0])
    V = np.stack([R * np.sin(th) * np.cos(ph), R * np.sin(th) * np.sin(ph), R * np.cos(th)], axis=1)
    return SurfaceMesh(V, tri)


def saddle(kind="tri", size=100.0, k=0.004, n=30):
    """z = k (x^2 - y^2) over a square (negative Gaussian curvature)."""
    x = np.linspace(-size / 2, size / 2, n + 1)
    X, Y = np.meshgrid(x, x)
    V = np.stack([X.ravel(), Y.ravel(), k * (X.ravel() ** 2 - Y.ravel() ** 2)], axis=1)
    return as_kind(V, grid_quads(n, n), kind)


def procrustes_error(uv, exact):
    """Max distance between uv and exact after the best isometric alignment.

    Returns the error and det of the alignment (+1 rotation, -1 mirror image).
    """
    a = uv - uv.mean(axis=0)
    b = exact - exact.mean(axis=0)
    u, _, vt = np.linalg.svd(a.T @ b)
    R = u @ vt
    return float(np.linalg.norm(a @ R - b, axis=1).max()), float(np.sign(np.linalg.det(R)))


def plate_with_hole(r_hole=12.0, half=40.0, n_around=96, n_rings=10):
    """A flat square plate with a round hole, meshed in quads: rings from the hole out to the square."""
    t = 2 * np.pi * np.arange(n_around) / n_around
    d = np.column_stack([np.cos(t), np.sin(t)])
    square = d / np.abs(d).max(axis=1, keepdims=True) * half  # the ray's point on the square
    f = np.linspace(0, 1, n_rings + 1)
    xy = (d * r_hole)[None] * (1 - f)[:, None, None] + square[None] * f[:, None, None]
    v = np.column_stack([xy.reshape(-1, 2), np.zeros(xy.shape[0] * xy.shape[1])])
    i = np.arange(n_rings)[:, None] * n_around + np.arange(n_around)[None]
    j = np.arange(n_rings)[:, None] * n_around + (np.arange(n_around)[None] + 1) % n_around
    quads = np.stack([i, j, j + n_around, i + n_around], axis=-1).reshape(-1, 4)
    return SurfaceMesh(v, quads=quads)


def four_lobed_disk(radius=100.0, n=40, lobe=0.35, height=12.0):
    """Free-form disk: boundary r = radius (1 + lobe cos 4a), lifted by a smooth bump of both curvature signs.

    The parameter disk of :func:`ring_disk` scaled by the lobed radius (a radial scaling keeps its
    triangles' orientation), z = height (sin(x/40) cos(y/55) + 0.5 exp(-(x^2 + y^2) / 50^2)) (mm).
    """
    p, tri = ring_disk(n)
    a = np.arctan2(p[:, 1], p[:, 0])
    xy = p * (radius * (1.0 + lobe * np.cos(4 * a)))[:, None]
    x, y = xy[:, 0], xy[:, 1]
    z = height * (np.sin(x / 40.0) * np.cos(y / 55.0) + 0.5 * np.exp(-(x * x + y * y) / 50.0 ** 2))
    return SurfaceMesh(np.stack([x, y, z], axis=1), tri)
