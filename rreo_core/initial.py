"""Initial flat maps: Floater's shape-preserving map (paper 2.2), LSCM (Levy 2002) and the
orthogonal projection on the average plane.

Each returns ``(n, 2)`` positions, counter-clockwise oriented like the mesh, for a
connected mesh with at least one boundary loop; all work on triangles and quads natively.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.spatial import ConvexHull, QhullError

from . import fem
from .numerics import linalg
from .mesh import SurfaceMesh
from .outline import polygon_area, simplify_closed

#: Douglas-Peucker tolerance of the projected outer boundary, relative to its diameter.
BOUNDARY_DP_REL = 0.01
#: Smallest edge length used in weights, relative to the mean edge length (guards slivers).
MIN_EDGE_REL = 1e-9
#: Cotangents are clipped to +-COT_CLIP (needle triangles would make them unbounded).
COT_CLIP = 1e4


def _corner_data(mesh: SurfaceMesh):
    """Per element corner: vertex, previous and next vertex (all blocks concatenated)."""
    ci, cp, cn = [], [], []
    for name, el, _ in mesh.element_blocks():
        k = el.shape[1]
        idx = np.arange(k)
        ci.append(el.ravel())
        cp.append(el[:, (idx - 1) % k].ravel())
        cn.append(el[:, (idx + 1) % k].ravel())
    return np.concatenate(ci), np.concatenate(cp), np.concatenate(cn)


def average_normal(mesh: SurfaceMesh) -> np.ndarray:
    """Area-weighted average unit normal; falls back to the boundary's PCA normal."""
    v = mesh.vertices
    t, q = mesh.triangles, mesh.quads
    s = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]).sum(axis=0)
    s = s + np.cross(v[q[:, 2]] - v[q[:, 0]], v[q[:, 3]] - v[q[:, 1]]).sum(axis=0)
    ln = np.linalg.norm(s)
    tot = mesh.area() * 2.0
    if ln > 1e-3 * tot:
        return s / ln
    # nearly closed around: use the direction of least spread of the vertices
    x = v[mesh.used_vertices]
    x = x - x.mean(axis=0)
    return np.linalg.svd(x, full_matrices=False)[2][-1]


def plane_basis(n):
    """Two unit vectors ``(e1, e2)`` that with the unit normal ``n`` form a right-handed frame."""
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = a - np.dot(a, n) * n
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def convex_boundary(mesh: SurfaceMesh, loop: np.ndarray) -> np.ndarray:
    """Positions of the outer loop's vertices on the paper's automatic convex boundary.

    1. project the loop on the plane of the average normal; 2. Douglas-Peucker;
    3. drop concave points until convex (the convex hull of what remains, in loop order);
    4. place all loop vertices on that polygon by 3D arc length.  Falls back to a circle
    when the projection is degenerate or its hull is not in loop order.

    Returns
    -------
    (k, 2) float
        Counter-clockwise positions of ``loop``'s vertices.
    """
    v = mesh.vertices[loop]
    seg3 = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
    total = seg3.sum()
    arc = np.concatenate([[0.0], np.cumsum(seg3)[:-1]]) / total  # (k,) in [0, 1)
    n = average_normal(mesh)
    e1, e2 = plane_basis(n)
    p = np.stack([(v - v.mean(axis=0)) @ e1, (v - v.mean(axis=0)) @ e2], axis=1)
    if polygon_area(p) < 0:  # loop must run CCW about the normal
        p[:, 1] = -p[:, 1]
    diam = np.linalg.norm(p.max(axis=0) - p.min(axis=0))
    corners = None
    if diam > 0:
        kept = simplify_closed(p, BOUNDARY_DP_REL * diam)
        try:
            hull = ConvexHull(p[kept])
            corners = np.sort(kept[hull.vertices])
            # hull order must equal loop order (CCW both) and span a real area
            ccw = np.array_equal(np.roll(kept[hull.vertices], -np.argmin(kept[hull.vertices])), corners)
            if len(corners) < 3 or not ccw or hull.volume < 1e-6 * diam**2:
                corners = None
        except (QhullError, ValueError):
            corners = None
    if corners is None:
        ang = 2.0 * np.pi * arc
        r = total / (2.0 * np.pi)
        return np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)
    # scale the polygon so its perimeter equals the 3D loop length
    poly = p[corners]
    per = np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1).sum()
    poly = poly * (total / per)
    # place every loop vertex on the polygon side between consecutive corners by arc length
    rolled = np.roll(np.arange(len(loop)), -corners[0])  # loop order starting at a corner
    a = arc[rolled] - arc[rolled[0]]
    a = np.mod(a, 1.0)
    ca = np.mod(arc[corners] - arc[corners[0]], 1.0)
    ca_next = np.append(ca[1:], 1.0)
    side = np.searchsorted(ca, a, side="right") - 1
    frac = (a - ca[side]) / (ca_next[side] - ca[side])
    pa = poly[side]
    pb = poly[(side + 1) % len(poly)]
    pos = pa + frac[:, None] * (pb - pa)
    out = np.empty_like(pos)
    out[rolled] = pos
    return out


def _fill_holes(mesh: SurfaceMesh, holes):
    """Vertices and fan triangles of a virtual centre vertex per hole (initial map only)."""
    n = mesh.n_vertices
    if not holes:
        return mesh.vertices, np.zeros((0, 3), np.int64)
    centres = np.stack([mesh.vertices[h].mean(axis=0) for h in holes])  # one per hole
    tris = [
        np.stack([np.full(len(h), n + i), np.roll(h, -1), h], axis=1) for i, h in enumerate(holes)
    ]
    return np.vstack([mesh.vertices, centres]), np.vstack(tris)


def floater(mesh: SurfaceMesh, loops=None) -> np.ndarray:
    """Floater's shape-preserving map with mean-value weights and the automatic convex boundary.

    Mean-value coordinates (Floater 2003) are computed per element corner from the two
    edges of that corner, so quads need no triangulation.  Holes are filled with a virtual
    centre vertex fanned to each inner loop for this step only.

    Parameters
    ----------
    mesh : SurfaceMesh
        Connected, with at least one boundary loop.
    loops : list of (k,) int arrays, optional
        ``mesh.boundary_loops()`` if already known.

    Returns
    -------
    (n, 2) float
    """
    loops = mesh.boundary_loops() if loops is None else loops
    v3 = mesh.vertices
    lens = [np.linalg.norm(np.roll(v3[lp], -1, axis=0) - v3[lp], axis=1).sum() for lp in loops]
    io = int(np.argmax(lens))
    outer = loops[io]
    holes = [lp for i, lp in enumerate(loops) if i != io]
    verts, fan = _fill_holes(mesh, holes)
    n = len(verts)
    ci, cp, cn = _corner_data(mesh)
    ci = np.concatenate([ci, fan.ravel()])
    cp = np.concatenate([cp, fan[:, [2, 0, 1]].ravel()])
    cn = np.concatenate([cn, fan[:, [1, 2, 0]].ravel()])
    a = verts[cp] - verts[ci]
    b = verts[cn] - verts[ci]
    la = np.linalg.norm(a, axis=1)
    lb = np.linalg.norm(b, axis=1)
    h = max(np.mean(np.concatenate([la, lb])), 1e-300)
    la = np.maximum(la, MIN_EDGE_REL * h)
    lb = np.maximum(lb, MIN_EDGE_REL * h)
    cosang = np.clip(np.einsum("ij,ij->i", a, b) / (la * lb), -1.0, 1.0)
    t = np.tan(0.5 * np.arccos(cosang))
    rows = np.concatenate([ci, ci])
    cols = np.concatenate([cp, cn])
    w = np.concatenate([t / la, t / lb])
    W = sp.coo_matrix((w, (rows, cols)), shape=(n, n)).tocsr()
    W.sum_duplicates()
    is_b = np.zeros(n, dtype=bool)
    is_b[outer] = True
    used = np.zeros(n, dtype=bool)
    used[ci] = True
    fixed = is_b | ~used
    d = np.asarray(W.sum(axis=1)).ravel()
    L = sp.diags(d) - W
    keep = sp.diags((~fixed).astype(float))
    A = (keep @ L + sp.diags(fixed.astype(float))).tocsc()
    rhs = np.zeros((n, 2))
    rhs[outer] = convex_boundary(mesh, outer)
    solve = linalg.factorize_general(A)
    uv = np.stack([solve(rhs[:, 0]), solve(rhs[:, 1])], axis=1)
    return uv[: mesh.n_vertices]


def cotangent_laplacian(mesh: SurfaceMesh) -> sp.csr_matrix:
    """(n, n) cotangent Laplacian (positive semi-definite, rows sum to zero).

    Quads contribute the average of their two diagonal triangulations (no split of the
    mesh: only the Dirichlet energy is integrated that way).
    """
    v = mesh.vertices
    q = mesh.quads
    tris = [mesh.triangles]
    wts = [np.ones(len(mesh.triangles))]
    if len(q):
        tris += [q[:, [0, 1, 2]], q[:, [0, 2, 3]], q[:, [0, 1, 3]], q[:, [1, 2, 3]]]
        wts += [np.full(len(q), 0.5)] * 4
    t = np.vstack(tris)
    w = np.concatenate(wts)
    rows, cols, vals = [], [], []
    for i in range(3):  # the three corners of every triangle
        j, k = (i + 1) % 3, (i + 2) % 3
        a = v[t[:, j]] - v[t[:, i]]
        b = v[t[:, k]] - v[t[:, i]]
        cr = np.linalg.norm(np.cross(a, b), axis=1)
        dt = np.einsum("ij,ij->i", a, b)
        cot = np.clip(np.divide(dt, cr, out=np.zeros_like(dt), where=cr > 0), -COT_CLIP, COT_CLIP)
        rows += [t[:, j], t[:, k]]
        cols += [t[:, k], t[:, j]]
        vals += [-0.5 * cot * w, -0.5 * cot * w]
    n = mesh.n_vertices
    W = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    d = -np.asarray(W.sum(axis=1)).ravel()
    return (W + sp.diags(d)).tocsr()


def lscm(mesh: SurfaceMesh, loops=None) -> np.ndarray:
    """Least-squares conformal map with two pinned boundary vertices (free boundary).

    Energy ``E = E_Dirichlet(u, v) - A(u, v)`` with the cotangent Laplacian and the signed
    image area written as a sum over boundary edges, minimised with the two boundary
    vertices farthest apart pinned at their 3D distance.  The pins fix the scale, so the
    map is not rescaled afterwards: a planar mesh comes out as an isometric copy.

    Returns
    -------
    (n, 2) float
    """
    n = mesh.n_vertices
    L = cotangent_laplacian(mesh)
    bhe = mesh.boundary_halfedges()
    i, j = bhe[:, 0], bhe[:, 1]
    C = sp.coo_matrix(
        (np.concatenate([np.full(len(i), 0.5), np.full(len(i), -0.5)]), (np.concatenate([i, j]), np.concatenate([j, i]))),
        shape=(n, n),
    ).tocsr()
    M = sp.bmat([[L, -C], [-C.T, L]]).tocsr()
    bverts = np.unique(i)
    x = mesh.vertices
    a = bverts[np.argmax(np.linalg.norm(x[bverts] - x[bverts[0]], axis=1))]
    b = bverts[np.argmax(np.linalg.norm(x[bverts] - x[a], axis=1))]
    dist = np.linalg.norm(x[a] - x[b])
    used = mesh.used_vertices
    pinned = np.array([a, b, n + a, n + b])
    z_p = np.array([0.0, dist, 0.0, 0.0])
    unused = np.flatnonzero(~used)
    pins_all = np.concatenate([pinned, unused, n + unused])
    zfull = np.zeros(2 * n)
    zfull[pinned] = z_p
    rhs = -(M @ zfull)
    rhs[pins_all] = 0.0
    rhs[pinned] = z_p
    A = linalg.pin(M, pins_all)
    solve = linalg.factorize_spd(A)
    z = linalg.solve_with(solve, rhs)
    uv = np.stack([z[:n], z[n:]], axis=1)
    return uv


#: The orthogonal projection is a valid start only if every element keeps at least this
#: fraction of its 3D area in projection (no element close to standing on edge).
PROJECTION_MIN_AREA_RATIO = 0.3
#: ``init="auto"`` takes the projection only if every element keeps at least this fraction
#: (tilted by at most about 45 degrees from the average plane).  A steeper wall must rotate
#: by its tilt during the iteration, and its projected elements are shrunk across the
#: slope: on the Machina flange (walls to 60 degrees) the projection start took 20
#: iterations with 4 rejected steps, LSCM's start (rotations already right) 14 with none
#: (benchmarks/RESULTS.md).
AUTO_PROJECTION_MIN_AREA_RATIO = 0.7


def projection(mesh: SurfaceMesh, min_area_ratio: float = PROJECTION_MIN_AREA_RATIO):
    """Orthogonal projection on the plane of the average normal: a free start for height fields.

    Sheet-metal parts are mostly height fields over their average plane; then the
    projection is a fold-free map with no linear solve at all.

    Returns
    -------
    uv : (n, 2) float
    ok : bool
        True when every element projects with positive orientation and keeps at least
        ``min_area_ratio`` of its area.
    """
    n = average_normal(mesh)
    e1, e2 = plane_basis(n)
    v = mesh.vertices - mesh.vertices[mesh.used_vertices].mean(axis=0)
    uv = np.stack([v @ e1, v @ e2], axis=1)
    ok = True
    areas = dict(zip(("tri", "quad"), mesh.element_areas()))
    for name, el, _ in mesh.element_blocks():
        a3 = areas[name]
        X, Y = uv[el, 0].T, uv[el, 1].T
        if name == "quad":  # every corner must stay convex (no bow-tie in projection)
            ok = ok and bool(np.all(fem.min_corner_cross(X, Y) > 0))
        ok = ok and bool(np.all(fem.signed_area(X, Y) >= min_area_ratio * a3))
    return uv, ok
