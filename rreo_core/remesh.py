"""An even triangle mesh of the same surface: isotropic remeshing without a mesher.

A CAD tessellation meshes a face along its parameters, so a sphere comes with fans of needle
triangles at its poles (a pole vertex of degree 80-90) and rows that narrow towards them.  Relief
cuts into such a mesh stop short of a strain limit that an even mesh of alike triangles meets
(benchmarks/RESULTS.md, "The whole CAD sphere at 5 %").  The headless CAD path meshes a closed
selection again with gmsh; FreeCAD's Python has no gmsh, and its own meshers (MeshPart's Mefisto;
Netgen is not built into Debian's FreeCAD) leave the same fans.  This module makes the even mesh
from the tessellation itself, so every front end can have it.

The method is the isotropic remeshing of Botsch and Kobbelt (2004): split the edges longer than
4/3 of the target length, collapse those shorter than 4/5 of it, flip edges towards valence 6,
move the vertices tangentially towards their neighbours' centroid and back onto the input
surface (the closest point of the input triangles), a few rounds.  Each operation acts at once
on a set of edges chosen so that no two of them touch the same elements (a local maximum of a
priority over the neighbourhood), so every round is a handful of array operations.

Boundary edges and creases (dihedral angle above :data:`CREASE_DEG`) are kept as they are: their
vertices do not move and their edges are not split, collapsed or flipped, so the outline and the
edges between the faces of a part stay those of the tessellation.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

#: Edges longer than this times the target length are split, shorter than ``COLLAPSE`` collapsed
#: (Botsch and Kobbelt's 4/3 and 4/5: a split's halves and a collapse's new edges stay within them).
SPLIT = 4.0 / 3.0
COLLAPSE = 4.0 / 5.0
#: Rounds of split, collapse, flip and smoothing.
ROUNDS = 12
#: At most this many collapse passes per round: a pass collapses edges one vertex apart at least,
#: so a mesh much finer than the target (FreeCAD's 18 000 triangles of a sphere into 4000) takes many.
COLLAPSE_PASSES = 40
#: An edge whose two triangles meet at more than this angle (degrees) is a crease: kept.
CREASE_DEG = 30.0
#: A flip or collapse that turns a triangle's normal by more than this (degrees) is refused.
MAX_TURN_DEG = 30.0
#: Fraction of the way to the neighbours' centroid a vertex moves per round (tangentially).
SMOOTHING = 0.5
#: Input vertices whose incident triangles are searched for a point's closest point on the surface.
NEAREST_VERTICES = 4


#: A closed selection is meshed again with at most about this many even triangles.  It can only
#: be developed with relief cuts, and the relief loop flattens it 15-40 times: a whole sphere at
#: 5 % takes 5.6 CPU s at 1952 triangles, 48 s at 8622 and 202 s at 23 570, and meets the limit at
#: each (the limit applies to the strain of a disc, which does not grow as the mesh is refined:
#: benchmarks/RESULTS.md, "The strain a limit applies to").  So the cap buys time, not the limit;
#: its chords stay fine: on a sphere of R 50 the triangles of 4000 are 4.3 mm long, 0.05 mm from
#: the surface.  A finer mesh is had by giving the element size (``size`` / ElementSize).
CLOSED_MAX_ELEMENTS = 4000


def even_size(vertices, triangles, elements=None) -> float:
    """The edge length of an equilateral triangle of the mesh's mean area: an even mesh of about
    as many triangles as the input (or as ``elements``)."""
    v, t = np.asarray(vertices, float), np.asarray(triangles, np.int64)
    area = 0.5 * np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1).sum()
    return float(np.sqrt(4.0 * area / (len(t) if elements is None else elements) / np.sqrt(3.0)))


def closed_even_size(vertices, triangles) -> float:
    """The edge length to mesh a closed selection again at: as many triangles as its tessellation,
    at most :data:`CLOSED_MAX_ELEMENTS`."""
    return max(even_size(vertices, triangles), even_size(vertices, triangles, CLOSED_MAX_ELEMENTS))


def closed_surface(vertices, triangles) -> bool:
    """True when the triangles cover every vertex and leave no boundary edge (a whole sphere, a solid)."""
    t = np.asarray(triangles, dtype=np.int64)
    if len(t) == 0 or len(np.unique(t)) != len(vertices):
        return False
    return bool(_Edges(t).interior.all())


def remesh_even(vertices, triangles, size=None, rounds=ROUNDS):
    """An even triangle mesh of the surface of ``(vertices, triangles)``, edges about ``size`` long.

    Parameters
    ----------
    vertices : (n, 3) float
    triangles : (t, 3) int
        An oriented manifold triangle mesh (open or closed); its orientation is kept.
    size : float, optional
        Target edge length; default :func:`even_size` (about the input's element count).
    rounds : int

    Returns
    -------
    vertices : (n', 3) float
        On the input triangles (boundary and crease vertices are input vertices).
    triangles : (t', 3) int
    """
    v = np.array(vertices, dtype=float)
    t = np.array(triangles, dtype=np.int64)
    if len(t) == 0:
        return v, t
    size = even_size(v, t) if size is None else float(size)
    surface = _Surface(v, t)
    fixed = _kept_vertices(v, t)
    for _ in range(int(rounds)):  # a few rounds, each vectorised over the mesh
        v, t, fixed = _split_long(v, t, fixed, SPLIT * size, surface)
        v, t, fixed = _collapse_short(v, t, fixed, COLLAPSE * size, SPLIT * size)
        t = _flip(v, t, fixed, _valence_gain)
        v = _smooth(v, t, fixed, surface)
    for _ in range(3):  # angles last: the valences are even, make the triangles Delaunay
        t = _flip(v, t, fixed, _delaunay_gain)
    return v, t


# ----------------------------------------------------------------------------- connectivity
class _Edges:
    """Edges of a triangle mesh: ``e`` (m, 2) sorted pairs, ``of`` (t, 3) the edge of each side
    (side s runs from corner s to s + 1), ``tris`` (m, 2) its triangles (-1: none) and ``side``
    (m, 2) the side it is in each."""

    def __init__(self, t):
        he = np.stack([t, np.roll(t, -1, axis=1)], axis=2).reshape(-1, 2)
        key = np.sort(he, axis=1)
        n = int(t.max()) + 1 if len(t) else 1
        codes, inv = np.unique(key[:, 0] * n + key[:, 1], return_inverse=True)
        self.e = np.stack([codes // n, codes % n], axis=1)
        inv = inv.ravel()
        self.of = inv.reshape(-1, 3)
        order = np.argsort(inv, kind="stable")
        counts = np.bincount(inv, minlength=len(self.e))
        start = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self.tris = np.full((len(self.e), 2), -1, dtype=np.int64)
        self.side = np.full((len(self.e), 2), -1, dtype=np.int64)
        h0 = order[start]
        self.tris[:, 0], self.side[:, 0] = h0 // 3, h0 % 3
        two = counts >= 2
        h1 = order[start[two] + 1]
        self.tris[two, 1], self.side[two, 1] = h1 // 3, h1 % 3
        self.interior = counts == 2


def _normals(v, t):
    """(t, 3) float: triangle normals scaled by twice the area."""
    return np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])


def _kept_vertices(v, t):
    """(n,) bool: the vertices of boundary and crease edges, and those of no triangle."""
    ed = _Edges(t)
    nrm = _normals(v, t)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    crease = ~ed.interior
    i = ed.interior
    cos = np.einsum("ij,ij->i", nrm[ed.tris[i, 0]], nrm[ed.tris[i, 1]])
    crease[np.flatnonzero(i)[cos < np.cos(np.radians(CREASE_DEG))]] = True
    keep = np.ones(len(v), dtype=bool)
    keep[t.ravel()] = False
    keep[ed.e[crease].ravel()] = True
    return keep


def _kept_edges(ed, fixed):
    """(m,) bool: edges that are not split, collapsed or flipped (both ends kept, or a boundary)."""
    return (fixed[ed.e[:, 0]] & fixed[ed.e[:, 1]]) | ~ed.interior


def _adjacency(t, n):
    e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    a = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    a = ((a + a.T) > 0).astype(np.float64)
    return a


def _winners(priority, groups, n_groups):
    """(k,) bool: candidates whose priority is the largest over every group they touch.

    ``groups`` (k, g) int lists the groups (vertices, triangles) of each candidate (-1: none);
    priorities must be distinct, so two winners never share a group.
    """
    best = np.full(n_groups + 1, -np.inf)
    g = np.where(groups < 0, n_groups, groups)
    np.maximum.at(best, g.ravel(), np.repeat(priority, g.shape[1]))
    best[n_groups] = -np.inf
    top = best[g]
    top[groups < 0] = -np.inf
    return np.all(top <= priority[:, None], axis=1)


def _ranked(score):
    """Distinct priorities in the order of ``score`` (ties broken by position)."""
    order = np.lexsort((np.arange(len(score)), score))
    rank = np.empty(len(score))
    rank[order] = np.arange(len(score))
    return rank


# ----------------------------------------------------------------------------- the surface
class _Surface:
    """The input triangles, for the closest point on the surface."""

    def __init__(self, v, t):
        self.v, self.t = v, t
        self.tree = cKDTree(v)
        # the triangles of each vertex, as compressed rows (a pole's fan is one long row)
        corner = t.ravel()
        self.order = np.argsort(corner, kind="stable") // 3
        self.counts = np.bincount(corner, minlength=len(v))
        self.start = np.concatenate([[0], np.cumsum(self.counts)[:-1]])

    def project(self, p):
        """(k, 3) float: the closest points of the input triangles to the points ``p`` (k, 3)."""
        if len(p) == 0:
            return p
        k = min(NEAREST_VERTICES, len(self.v))
        _, near = self.tree.query(p, k=k)
        near = np.asarray(near).reshape(len(p), -1).ravel()
        query = np.repeat(np.arange(len(p)), k)
        # every triangle of the nearest vertices: one (point, triangle) pair per row
        n = self.counts[near]
        rows = np.repeat(np.arange(len(near)), n)
        tri = self.order[np.repeat(self.start[near], n) + np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)]
        who = query[rows]
        q = closest_on_triangles(p[who], self.v[self.t[tri, 0]], self.v[self.t[tri, 1]], self.v[self.t[tri, 2]])
        d = np.linalg.norm(q - p[who], axis=1)
        best = np.lexsort((d, who))
        first = best[np.concatenate([[True], who[best][1:] != who[best][:-1]])]
        return q[first]


def closest_on_triangles(p, a, b, c):
    """(k, 3) float: the closest point of triangle (a, b, c) to p, row by row (Ericson's regions)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.einsum("ij,ij->i", ab, ap), np.einsum("ij,ij->i", ac, ap)
    bp = p - b
    d3, d4 = np.einsum("ij,ij->i", ab, bp), np.einsum("ij,ij->i", ac, bp)
    cp = p - c
    d5, d6 = np.einsum("ij,ij->i", ab, cp), np.einsum("ij,ij->i", ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    tiny = np.finfo(float).tiny
    denom = np.maximum(va + vb + vc, tiny)
    out = a + ab * (vb / denom)[:, None] + ac * (vc / denom)[:, None]  # inside the face
    cases = [  # the regions, the later ones win (each is exclusive of the others)
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), lambda: a + ab * (d1 / np.maximum(d1 - d3, tiny))[:, None]),
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), lambda: a + ac * (d2 / np.maximum(d2 - d6, tiny))[:, None]),
        ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0),
         lambda: b + (c - b) * ((d4 - d3) / np.maximum((d4 - d3) + (d5 - d6), tiny))[:, None]),
        ((d1 <= 0) & (d2 <= 0), lambda: a),
        ((d3 >= 0) & (d4 <= d3), lambda: b),
        ((d6 >= 0) & (d5 <= d6), lambda: c),
    ]
    for mask, point in cases:  # six regions
        if mask.any():
            out = np.where(mask[:, None], point(), out)
    return out


# ----------------------------------------------------------------------------- operations
def _split_long(v, t, fixed, longest, surface):
    """Split, at its midpoint on the surface, each edge longer than ``longest`` that is the
    longest side of both its triangles (so a triangle has at most one split side); repeated."""
    for _ in range(8):  # each pass halves the long edges it meets
        ed = _Edges(t)
        length = np.linalg.norm(v[ed.e[:, 1]] - v[ed.e[:, 0]], axis=1)
        rank = _ranked(np.where(_kept_edges(ed, fixed), -1.0, length))
        side_rank = rank[ed.of]
        top = np.argmax(side_rank, axis=1)  # the longest free side of each triangle
        best_of_tri = ed.of[np.arange(len(t)), top]
        chosen = np.zeros(len(ed.e), dtype=bool)
        chosen[best_of_tri] = True
        both = np.zeros(len(ed.e), dtype=np.int64)
        np.add.at(both, best_of_tri, 1)
        chosen &= (both == np.where(ed.interior, 2, 1)) & (length > longest) & ~_kept_edges(ed, fixed)
        k = np.flatnonzero(chosen)
        if len(k) == 0:
            break
        mid = surface.project(0.5 * (v[ed.e[k, 0]] + v[ed.e[k, 1]]))
        new_id = np.full(len(ed.e), -1, dtype=np.int64)
        new_id[k] = len(v) + np.arange(len(k))
        v = np.concatenate([v, mid])
        fixed = np.concatenate([fixed, np.zeros(len(k), dtype=bool)])
        hit = chosen[best_of_tri]
        s = top[hit]
        rows = np.flatnonzero(hit)
        r = np.arange(3)
        rolled = t[rows[:, None], (s[:, None] + r[None, :]) % 3]  # the split side first
        m = new_id[best_of_tri[hit]]
        t = np.concatenate([t[~hit], np.stack([rolled[:, 0], m, rolled[:, 2]], axis=1),
                            np.stack([m, rolled[:, 1], rolled[:, 2]], axis=1)])
    return v, t, fixed


def _collapse_short(v, t, fixed, shortest, longest):
    """Collapse edges shorter than ``shortest`` into their midpoint (or their kept end), an
    independent set at a time, where no new edge is longer than ``longest``, no triangle turns over
    and the surface stays a manifold (the link condition)."""
    for _ in range(COLLAPSE_PASSES):  # an independent set each pass, until none is left
        ed = _Edges(t)
        n = len(v)
        length = np.linalg.norm(v[ed.e[:, 1]] - v[ed.e[:, 0]], axis=1)
        a, b = ed.e[:, 0], ed.e[:, 1]
        cand = np.flatnonzero((length < shortest) & ed.interior & ~(fixed[a] & fixed[b]))
        if len(cand) == 0:
            break
        adj = _adjacency(t, n)
        # independence: no two collapses within one vertex of each other's ends
        prio = _ranked(-length[cand])
        best_v = np.full(n, -1.0)
        np.maximum.at(best_v, a[cand], prio)
        np.maximum.at(best_v, b[cand], prio)
        best_n = best_v.copy()  # the best over each vertex and its neighbours
        np.maximum.at(best_n, ed.e[:, 0], best_v[ed.e[:, 1]])
        np.maximum.at(best_n, ed.e[:, 1], best_v[ed.e[:, 0]])
        win = prio >= np.maximum(best_n[a[cand]], best_n[b[cand]])
        k = cand[win]
        ka, kb = a[k], b[k]
        # the link condition: the ends share exactly the two opposite vertices
        common = np.asarray(adj[ka].multiply(adj[kb]).sum(axis=1)).ravel()
        opp = t[ed.tris[k], (ed.side[k] + 2) % 3]  # (k, 2)
        deg = np.asarray(adj.sum(axis=1)).ravel()
        ok = (common == 2) & (deg[opp[:, 0]] > 3) & (deg[opp[:, 1]] > 3)
        keep_a = fixed[ka]
        p = np.where(keep_a[:, None], v[ka], np.where(fixed[kb][:, None], v[kb], 0.5 * (v[ka] + v[kb])))
        # the triangles of both ends, with the ends moved to p
        moved = np.full(n, -1, dtype=np.int64)
        moved[ka], moved[kb] = np.arange(len(k)), np.arange(len(k))
        touched = moved[t]  # (t, 3): the collapse each corner belongs to, -1 none
        tri_c = touched.max(axis=1)
        live = tri_c >= 0
        gone = (touched >= 0).sum(axis=1) >= 2  # the two triangles of the edge itself
        tt = t[live]
        c = tri_c[live]
        nv = np.where((touched[live] >= 0)[..., None], p[c][:, None, :], v[tt])
        before = _normals(v, tt)
        after = np.cross(nv[:, 1] - nv[:, 0], nv[:, 2] - nv[:, 0])
        cosang = np.einsum("ij,ij->i", before, after) / np.maximum(
            np.linalg.norm(before, axis=1) * np.linalg.norm(after, axis=1), 1e-300)
        far = np.linalg.norm(nv - p[c][:, None, :], axis=2).max(axis=1)
        bad = (~gone[live]) & ((cosang < np.cos(np.radians(MAX_TURN_DEG))) | (far > longest))
        refused = np.zeros(len(k), dtype=bool)
        np.logical_or.at(refused, c, bad)
        ok &= ~refused
        if not ok.any():
            break
        ka, kb, p = ka[ok], kb[ok], p[ok]
        keep_idx = np.where(fixed[kb] & ~fixed[ka], kb, ka)
        drop_idx = np.where(keep_idx == ka, kb, ka)
        v = v.copy()
        v[keep_idx] = p
        remap = np.arange(n)
        remap[drop_idx] = keep_idx
        t = remap[t]
        t = t[(t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 2] != t[:, 0])]
        v, t, fixed = _compact(v, t, fixed)
    return v, t, fixed


def _compact(v, t, fixed):
    used = np.zeros(len(v), dtype=bool)
    used[t.ravel()] = True
    new = np.cumsum(used) - 1
    return v[used], new[t], fixed[used]


def _valence_gain(v, t, ed, k, a, b, c, d, deg, boundary):
    """How much closer to their ideal valence (6, 4 on the boundary) a flip brings the four vertices."""
    ideal = np.where(boundary, 4, 6)
    quad = np.stack([a, b, c, d], axis=1)
    change = np.array([-1, -1, 1, 1])
    dev0 = np.abs(deg[quad] - ideal[quad]).sum(axis=1)
    dev1 = np.abs(deg[quad] + change - ideal[quad]).sum(axis=1)
    return (dev0 - dev1).astype(float)


def _delaunay_gain(v, t, ed, k, a, b, c, d, deg, boundary):
    """The angles opposite the edge beyond pi (> 0: the flipped edge is the Delaunay one)."""
    def angle(at, p, q):
        u, w = v[p] - v[at], v[q] - v[at]
        return np.arctan2(np.linalg.norm(np.cross(u, w), axis=1), np.einsum("ij,ij->i", u, w))

    return angle(c, a, b) + angle(d, a, b) - np.pi - 1e-9


def _flip(v, t, fixed, gain_of):
    """Flip the edges of positive gain, an independent set (no two in one triangle), where the new
    edge is not already an edge and neither new triangle turns more than :data:`MAX_TURN_DEG`."""
    ed = _Edges(t)
    n = len(v)
    k = np.flatnonzero(ed.interior & ~_kept_edges(ed, fixed))
    if len(k) == 0:
        return t
    t1, t2 = ed.tris[k, 0], ed.tris[k, 1]
    s1, s2 = ed.side[k, 0], ed.side[k, 1]
    a, b = t[t1, s1], t[t1, (s1 + 1) % 3]  # t1 = (a, b, c), t2 = (b, a, d)
    c, d = t[t1, (s1 + 2) % 3], t[t2, (s2 + 2) % 3]
    deg = np.bincount(ed.e.ravel(), minlength=n)
    boundary = np.zeros(n, dtype=bool)
    boundary[ed.e[~ed.interior].ravel()] = True
    gain = gain_of(v, t, ed, k, a, b, c, d, deg, boundary)
    new1, new2 = np.stack([a, d, c], axis=1), np.stack([d, b, c], axis=1)
    n_old1, n_old2 = _normals(v, t[t1]), _normals(v, t[t2])
    ref = n_old1 / np.maximum(np.linalg.norm(n_old1, axis=1, keepdims=True), 1e-300) + \
        n_old2 / np.maximum(np.linalg.norm(n_old2, axis=1, keepdims=True), 1e-300)
    ok = gain > 0
    for nt in (new1, new2):  # both new triangles keep the orientation of the old pair
        nn = _normals(v, nt)
        cosang = np.einsum("ij,ij->i", nn, ref) / np.maximum(np.linalg.norm(nn, axis=1) * np.linalg.norm(ref, axis=1), 1e-300)
        ok &= cosang > np.cos(np.radians(MAX_TURN_DEG))
    ok &= (c != d) & (deg[a] > 3) & (deg[b] > 3)
    key = np.sort(np.stack([c, d], axis=1), axis=1)
    codes = ed.e[:, 0] * n + ed.e[:, 1]
    ok &= ~np.isin(key[:, 0] * n + key[:, 1], codes)  # the new edge must not exist already
    if not ok.any():
        return t
    sel = np.flatnonzero(ok)
    prio = _ranked(gain[sel]) + 1.0
    win = _winners(prio, np.stack([t1[sel], t2[sel]], axis=1), len(t))
    sel = sel[win]
    # two flips of one pass must not make the same new edge
    kc = key[sel, 0] * n + key[sel, 1]
    _, inv, cnt = np.unique(kc, return_inverse=True, return_counts=True)
    sel = sel[cnt[inv.ravel()] == 1]
    t = t.copy()
    t[t1[sel]] = new1[sel]
    t[t2[sel]] = new2[sel]
    return t


def _smooth(v, t, fixed, surface):
    """Move the free vertices tangentially towards their neighbours' centroid, back onto the surface."""
    n = len(v)
    adj = _adjacency(t, n)
    deg = np.asarray(adj.sum(axis=1)).ravel()
    centroid = (adj @ v) / np.maximum(deg, 1)[:, None]
    nrm = np.zeros_like(v)
    fn = _normals(v, t)
    for s in range(3):  # the three corners of every triangle
        np.add.at(nrm, t[:, s], fn)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    step = centroid - v
    step -= np.einsum("ij,ij->i", step, nrm)[:, None] * nrm
    free = ~fixed & (deg > 0)
    out = v.copy()
    out[free] = surface.project(v[free] + SMOOTHING * step[free])
    return out
