"""Seams and relief cuts: cutting a surface mesh open along its edges so that it develops.

Two kinds of cut, both along mesh edges and both made by :func:`split_along` (the vertices
on a cut get one copy per side, the second lip; every other connection is kept):

* **Seams** (:func:`seam_paths`) turn a surface that no blank can represent into one that a
  blank can: a closed surface is slit from one of two far points towards the other, a boundary loop that cannot be a
  hole of the blank (a tube's second rim) is joined to the outline by the cheapest path, and a
  surface of higher genus gets a cut graph from a tree-cotree decomposition.  The cost of an
  edge is its length divided by ``1 + CURVATURE_WEIGHT * rho`` (``rho``: the Gaussian
  curvature at its ends relative to a sphere of the same area, :func:`edge_costs`), so on a
  developable surface the seams are geodesics (the straight rulings of a tube, whose blank is
  then its exact rectangle) and elsewhere they run through the most curved regions.
* **Relief cuts** (:func:`relieve`) lower the blank's maximum |area strain| below a limit:
  first a set of darts evenly spread around the part from the boundary (or a seam) towards the
  point farthest from it, their number and depth chosen by trial as the shortest set that meets
  the limit (the gores of a cap); then, while the limit still fails, greedily single cuts from
  the boundary along the cheapest path into the region of highest strain, the cut and its
  length chosen by trial as the one removing the most strain above the limit per unit of cut
  length, until the limit holds or no trial cut helps.

Which loop is a hole: by Gauss-Bonnet the geodesic turning of a boundary loop
(``sum(pi - corner angles)`` over its vertices) is 2 pi for the outline and -2 pi for a hole of
a flat plate, and 0 for both rims of a tube; a loop turning by more than
:data:`HOLE_TURNING` (beside the outline, the loop turning most) is not a hole and gets a seam.

numpy + scipy only (``scipy.sparse.csgraph``): shared by the mesh path and the CAD path
(:func:`rreo_core.blank.develop`).
"""

from __future__ import annotations

import dataclasses
import re
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra, minimum_spanning_tree

from .errors import InputError
from .mesh import SurfaceMesh
from .metrics import carrying, disc_mean, element_centres
from .options import SEAM_BREP_PATTERN

#: Weight of the Gaussian curvature in the cost of a seam edge (dimensionless): an edge where
#: the curvature is that of a sphere of the surface's area costs half its length.
CURVATURE_WEIGHT = 1.0
#: A boundary loop whose geodesic turning (rad) is above this is not a hole of the blank (a hole
#: of a flat plate turns by -2 pi, a tube's rim by 0): it is joined to the outline by a seam.
HOLE_TURNING = -np.pi
#: A closed surface is slit along this fraction of the cheapest path between two far vertices,
#: from one of them: a short slit that relief cuts can radiate from (the gores of a sphere,
#: joined around the far vertex), where a slit from end to end would leave them no direction.
CLOSED_SLIT_FRACTION = 0.1
#: Relief cuts: at most this many (each one costs a few flattens).
MAX_RELIEF_CUTS = 40
#: Relief cuts: the fractions of a candidate path's length tried as cut lengths.
TRIAL_FRACTIONS = (0.4, 0.7, 1.0)
#: Relief cuts: the numbers of evenly spaced darts tried first, and the fractions of their
#: length (towards the point farthest from the boundary) tried for each.
DART_COUNTS = (2, 3, 4, 6, 8, 10, 12, 16, 20, 24)
DART_FRACTIONS = (0.5, 0.7, 0.85)
#: Relief cuts: the dart stage gives up after this many sets in a row that do not improve on the
#: best so far (or on no darts): where darts do not help, more and deeper ones do not either.
DART_PATIENCE = 6
#: Relief cuts: half-width of the ring of dart tips, as a fraction of the part's depth.
DART_RING = 0.03
#: Relief cuts: a cut reaches at least this fraction of the part's depth (the largest distance
#: from the boundary, along the cost of the path): short notches relieve one element at a time.
MIN_CUT_DEPTH = 0.3
#: Relief cuts: candidate cuts start near this many of the worst places (each farther than the
#: part's depth from the others).
RELIEF_STARTS = 3
#: Relief cuts: the solver's step tolerance of a trial (relative): ranking trials needs their
#: strain to a few 1e-3 of itself, not to the final blank's accuracy.
TRIAL_TOL = 1e-5
#: Relief cuts: a trial whose blank fails its certificate counts as this much extra strain.
FAILED_PENALTY = 10.0
#: Relief cuts: weight of the element strain (relative to the limit) in the cost of a path edge,
#: so that a cut runs through the strained region rather than beside it.
STRAIN_WEIGHT = 1.0
#: Relief cuts: a greedy round whose best cut lowers the strain excess (:func:`strain_excess`)
#: by less than this fraction of it ends the cuts: where the maximum sits in a few elements no
#: cut relieves, every further cut would buy a sliver of excess for a whole round of flattens.
MIN_ROUND_GAIN = 0.05


# ------------------------------------------------------------------------------ geometry
def _corner_angles(mesh: SurfaceMesh):
    """[(m, k) float] interior angle at every corner of every element block."""
    out = []
    for _, el, _ in mesh.element_blocks():
        p = mesh.vertices[el]
        a = np.roll(p, -1, axis=1) - p
        b = np.roll(p, 1, axis=1) - p
        out.append(np.arctan2(np.linalg.norm(np.cross(a, b), axis=2), np.einsum("mkd,mkd->mk", a, b)))
    return out


def angle_sums(mesh: SurfaceMesh) -> np.ndarray:
    """(n,) float: the sum of corner angles around each vertex (rad)."""
    s = np.zeros(mesh.n_vertices)
    for (_, el, _), ang in zip(mesh.element_blocks(), _corner_angles(mesh)):
        s += np.bincount(el.ravel(), weights=ang.ravel(), minlength=mesh.n_vertices)
    return s


def boundary_mask(mesh: SurfaceMesh) -> np.ndarray:
    """(n,) bool: the vertex is on a boundary edge."""
    b = np.zeros(mesh.n_vertices, dtype=bool)
    b[mesh.boundary_halfedges().ravel()] = True
    return b


def vertex_curvature(mesh: SurfaceMesh) -> np.ndarray:
    """(n,) float: |Gaussian curvature| at each interior vertex relative to a sphere of equal area.

    The angle defect over a third (a quarter) of the area of the elements around the vertex,
    times ``area / (4 pi)``: 1 everywhere on a sphere, 0 on a developable surface and on the
    boundary.
    """
    n = mesh.n_vertices
    va = np.zeros(n)
    areas = dict(zip(("tri", "quad"), mesh.element_areas()))
    for name, el, _ in mesh.element_blocks():
        a = areas[name]
        va += np.bincount(el.ravel(), weights=np.repeat(a / el.shape[1], el.shape[1]), minlength=n)
    rho = np.abs(2.0 * np.pi - angle_sums(mesh)) * mesh.area() / (4.0 * np.pi)
    rho = np.divide(rho, va, out=np.zeros(n), where=va > 0)
    rho[boundary_mask(mesh)] = 0.0
    return rho


def edge_costs(mesh: SurfaceMesh) -> np.ndarray:
    """(e,) float: the cost of cutting each edge of ``mesh.edge_table`` (mm).

    ``length / (1 + CURVATURE_WEIGHT * rho)``, ``rho`` the mean :func:`vertex_curvature` of its
    ends: the length on a developable surface, less where the surface is curved.
    """
    edges = mesh.edge_table[0]
    rho = vertex_curvature(mesh)
    length = np.linalg.norm(mesh.vertices[edges[:, 0]] - mesh.vertices[edges[:, 1]], axis=1)
    cost = length / (1.0 + CURVATURE_WEIGHT * 0.5 * (rho[edges[:, 0]] + rho[edges[:, 1]]))
    return np.maximum(cost, np.finfo(float).tiny)


def _graph(n, edges, cost, keep=None):
    """Symmetric sparse (n, n) graph of the edges (where ``keep``) weighted by ``cost``."""
    if keep is not None:
        edges, cost = edges[keep], cost[keep]
    r = np.concatenate([edges[:, 0], edges[:, 1]])
    c = np.concatenate([edges[:, 1], edges[:, 0]])
    return sp.csr_matrix((np.concatenate([cost, cost]), (r, c)), shape=(n, n))


def path_to_root(pred, t) -> np.ndarray:
    """(k,) int: the vertices from ``t`` to the source of its shortest-path tree, in order.

    ``pred`` is scipy's predecessor array (negative at the sources).  The path is built by
    pointer doubling, ``log2(k)`` whole-array steps.

    >>> path_to_root(np.array([-9999, 0, 1, 2]), 3).tolist()
    [3, 2, 1, 0]
    """
    pred = np.asarray(pred)
    n = len(pred)
    jump = np.where(pred < 0, np.arange(n), pred)
    seq = np.array([int(t)])
    while pred[seq[-1]] >= 0:
        seq = np.concatenate([seq, jump[seq]])
        jump = jump[jump]
    root = np.flatnonzero(pred[seq] < 0)[0]
    return seq[: root + 1]


def polyline_edges(path) -> np.ndarray:
    """(k-1, 2) int: the edges between consecutive vertices of a path (k,) int."""
    path = np.asarray(path, dtype=np.int64)
    return np.stack([path[:-1], path[1:]], axis=1)


def polyline_length(points) -> float:
    """Length of a polyline (k, d) (mm)."""
    return float(np.linalg.norm(np.diff(np.asarray(points), axis=0), axis=1).sum())


def path_length(vertices, path) -> float:
    """Length of a vertex path along the mesh (mm)."""
    return polyline_length(np.asarray(vertices)[np.asarray(path, dtype=np.int64)])


# ------------------------------------------------------------------------------ splitting
def edge_ids(mesh: SurfaceMesh, pairs) -> np.ndarray:
    """(c,) int: the ids in ``mesh.edge_table`` of vertex pairs (c, 2), -1 where no such edge."""
    edges = mesh.edge_table[0]
    pairs = np.sort(np.asarray(pairs, dtype=np.int64).reshape(-1, 2), axis=1)
    n = np.int64(mesh.n_vertices)
    key = edges[:, 0] * n + edges[:, 1]  # ascending: the table is sorted
    want = pairs[:, 0] * n + pairs[:, 1]
    at = np.minimum(np.searchsorted(key, want), len(key) - 1)
    return np.where(key[at] == want, at, -1)


def split_along(mesh: SurfaceMesh, pairs):
    """Cut the mesh open along edges: their vertices get one copy per side.

    Two corners of a vertex stay one vertex when their elements are connected around it
    through edges that are not cut; each other fan of corners gets its own copy.  A path of
    cut edges from the boundary therefore becomes a slit with two lips that meet at its tip.

    Parameters
    ----------
    mesh : SurfaceMesh
    pairs : (c, 2) int
        Vertex pairs of the edges to cut (either order); boundary edges are cut already.

    Returns
    -------
    mesh : SurfaceMesh
        The same elements in the same order on the new vertices; unused vertices dropped.
    source : (n',) int
        The vertex of ``mesh`` each new vertex is a copy of (ascending).

    Raises
    ------
    InputError
        A pair is not an edge of the mesh.

    Examples
    --------
    >>> m = SurfaceMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    >>> cut, src = split_along(m, [[2, 0]])
    >>> src.tolist()   # 0 and 2 doubled: the two triangles share no edge now
    [0, 0, 1, 2, 2, 3]
    """
    ids = edge_ids(mesh, pairs)
    if (ids < 0).any():
        a, b = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)[np.argmax(ids < 0)]
        raise InputError(f"seam edge {a}-{b} is not an edge of the mesh: give pairs of vertex ids joined by an element side")
    he, _, corner = mesh.halfedges
    _, he_edge, count = mesh.edge_table
    h = len(he)
    nt3 = mesh.triangles.size
    k = np.where(np.arange(h) < nt3, 3, 4)
    nxt = np.arange(h) - corner + (corner + 1) % k  # the next half-edge of the same element
    cut = np.zeros(len(count), dtype=bool)
    cut[ids] = True
    order = np.argsort(he_edge, kind="stable")
    first = np.searchsorted(he_edge[order], np.arange(len(count)))
    joined = np.flatnonzero((count == 2) & ~cut)
    a, b = order[first[joined]], order[first[joined] + 1]
    # half-edge a runs u -> v and b runs v -> u: the corner of a at u is a, that of b is nxt[b]
    rows = np.concatenate([a, b])
    cols = np.concatenate([nxt[b], nxt[a]])
    g = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(h, h))
    _, lab = connected_components(g, directed=False)
    # number the copies by (old vertex, first corner): an uncut mesh keeps its numbering
    nl = int(lab.max()) + 1
    first_corner = np.full(nl, h)
    np.minimum.at(first_corner, lab, np.arange(h))
    src_of_label = he[first_corner, 0]
    rank = np.empty(nl, dtype=np.int64)
    rank[np.lexsort((first_corner, src_of_label))] = np.arange(nl)
    new = rank[lab]
    source = np.sort(src_of_label)
    tris = new[:nt3].reshape(-1, 3)
    quads = new[nt3:].reshape(-1, 4)
    return SurfaceMesh(mesh.vertices[source], tris, quads), source


def euler_genus(mesh: SurfaceMesh):
    """``(genus, n_boundary_loops)`` of a connected mesh (χ = V - E + F = 2 - 2 genus - loops)."""
    loops = len(mesh.boundary_loops())
    chi = int(mesh.used_vertices.sum()) - len(mesh.edge_table[0]) + mesh.n_elements
    return (2 - chi - loops) // 2, loops


def is_disk(mesh: SurfaceMesh) -> bool:
    """A connected mesh with one boundary loop and genus 0."""
    return euler_genus(mesh) == (0, 1)


# ------------------------------------------------------------------------------ seams
def loop_turning(mesh: SurfaceMesh, loops, sums=None) -> np.ndarray:
    """(b,) float: the geodesic turning ``sum(pi - angle sum)`` of each boundary loop (rad)."""
    sums = angle_sums(mesh) if sums is None else sums
    return np.array([float(np.sum(np.pi - sums[lp])) for lp in loops])  # one per loop


def _far_pair_path(mesh, g):
    """A shortest path between two far vertices (double sweep of the weighted graph)."""
    start = int(np.flatnonzero(mesh.used_vertices)[0])
    d0 = dijkstra(g, indices=start)
    a = int(np.argmax(np.where(np.isfinite(d0), d0, -1.0)))
    da, pa = dijkstra(g, indices=a, return_predecessors=True)
    b = int(np.argmax(np.where(np.isfinite(da), da, -1.0)))
    return path_to_root(pa, b)[::-1]


def _join_loops(mesh, edges, cost, current, loops, join):
    """Shortest paths joining the loops ``join`` to the vertices ``current``, nearest first."""
    n = mesh.n_vertices
    kept = np.zeros(n, dtype=bool)  # holes that stay holes: no seam runs through them
    for i in set(range(len(loops))) - set(join):
        kept[loops[i]] = True
    kept &= ~current
    g = _graph(n, edges, cost, ~(kept[edges[:, 0]] | kept[edges[:, 1]]))
    lab = np.full(n, -1)
    for i in join:
        lab[loops[i]] = i
    paths = []
    todo = set(join)
    while todo:  # one per loop to join
        dist, pred, _ = dijkstra(g, indices=np.flatnonzero(current), min_only=True, return_predecessors=True)
        cand = np.flatnonzero(np.isin(lab, list(todo)))
        t = int(cand[np.argmin(dist[cand])])
        if not np.isfinite(dist[t]):
            break
        path = path_to_root(pred, t)[::-1]
        paths.append(path)
        current = current.copy()
        current[path] = True
        current[loops[lab[t]]] = True
        todo.discard(int(lab[t]))
    return paths


def _interior_duals(mesh):
    """(p,) edge ids and (p, 2) element pairs of the interior edges."""
    _, elem, _ = mesh.halfedges
    _, he_edge, count = mesh.edge_table
    order = np.argsort(he_edge, kind="stable")
    first = np.searchsorted(he_edge[order], np.arange(len(count)))
    inner = np.flatnonzero(count == 2)
    return inner, np.stack([elem[order[first[inner]]], elem[order[first[inner] + 1]]], axis=1)


def cut_graph(mesh: SurfaceMesh, cost=None):
    """Tree-cotree cut graph of a mesh with boundary: the edges whose cut leaves a disk.

    A shortest-path forest ``T`` grows from the boundary; a spanning tree ``C`` of the
    elements across the other interior edges (the longest loops first, as in Erickson and
    Whittlesey's greedy system of loops) is kept whole; every other interior edge closes a
    loop ``edge + its two tree paths to the boundary``.  Those loops, together, are the cut.

    Returns
    -------
    pairs : (c, 2) int
        Vertex pairs to cut (empty for a disk).
    paths : list of (k,) int
        One polyline per loop, from the boundary to the boundary.
    """
    edges = mesh.edge_table[0]
    cost = edge_costs(mesh) if cost is None else cost
    n = mesh.n_vertices
    bnd = boundary_mask(mesh)
    g = _graph(n, edges, cost)
    dist, pred, _ = dijkstra(g, indices=np.flatnonzero(bnd), min_only=True, return_predecessors=True)
    has = pred >= 0
    in_tree = np.zeros(len(edges), dtype=bool)
    tid = edge_ids(mesh, np.stack([np.flatnonzero(has), pred[has]], axis=1))
    in_tree[tid] = True
    inner, duals = _interior_duals(mesh)
    loop = dist[edges[inner, 0]] + dist[edges[inner, 1]] + cost[inner]
    big = 2.0 * float(loop.max(initial=0.0)) + 1.0
    w = np.where(in_tree[inner], 3.0 * big, 2.0 * big - loop)
    m = mesh.n_elements
    d = sp.coo_matrix((w, (duals[:, 0], duals[:, 1])), shape=(m, m)).tocsr()
    mst = minimum_spanning_tree(d).tocoo()
    dk = np.minimum(duals[:, 0], duals[:, 1]) * np.int64(m) + np.maximum(duals[:, 0], duals[:, 1])
    tk = np.minimum(mst.row, mst.col).astype(np.int64) * m + np.maximum(mst.row, mst.col)
    in_c = np.isin(dk, tk)
    # a pair of elements sharing two edges: only one of them is the tree's
    uniq = np.unique(dk[in_c], return_index=True)[1]
    keep_c = np.zeros(len(inner), dtype=bool)
    keep_c[np.flatnonzero(in_c)[uniq]] = True
    cut = inner[~keep_c]
    # prune the dangling branches: an interior vertex on one cut edge closes its slit again
    while len(cut):
        e = edges[cut]
        deg = np.bincount(e.ravel(), minlength=n)
        leaf = (deg == 1) & ~bnd
        drop = leaf[e[:, 0]] | leaf[e[:, 1]]
        if not drop.any():
            break
        cut = cut[~drop]
    left = inner[~keep_c & ~in_tree[inner]]
    paths = [np.concatenate([path_to_root(pred, u)[::-1], path_to_root(pred, v)]) for u, v in edges[left]]  # one per loop
    return edges[cut], paths


@dataclasses.dataclass(eq=False)
class Cut:
    """One cut of a blank, in the vertex ids of the mesh before any cut.

    Attributes
    ----------
    kind : {"seam", "relief"}
    path : (k,) int
        The polyline along mesh edges (a relief cut: from the boundary to its tip).
    """

    kind: str
    path: np.ndarray


def parse_seam_edges(text):
    """(c, 2) int of a seam list ``"a-b,c-d ..."`` (vertex ids of the input mesh), or None.

    >>> parse_seam_edges("3-4, 4-9").tolist()
    [[3, 4], [4, 9]]
    """
    pairs = re.findall(r"(\d+)\s*-\s*(\d+)", text or "")
    if not pairs:
        return None
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


def seam_paths(mesh: SurfaceMesh):
    """The seams that make a connected mesh developable as one blank (``seams="auto"``).

    Returns
    -------
    list of (k,) int
        Polylines of vertex ids, in cutting order: first a slit between two far vertices of a
        closed surface, then paths joining to the outline each loop that is not a hole
        (:data:`HOLE_TURNING`).  Cut them with :func:`split_along`; a surface of higher genus
        then still needs :func:`cut_graph` (see :func:`open_up`).
    """
    edges = mesh.edge_table[0]
    cost = edge_costs(mesh)
    loops = mesh.boundary_loops()
    current = np.zeros(mesh.n_vertices, dtype=bool)
    if not loops:
        path = _prefix(mesh.vertices, _far_pair_path(mesh, _graph(mesh.n_vertices, edges, cost)), CLOSED_SLIT_FRACTION)
        if len(path) < 3:  # a slit of one edge opens nothing: two sides of an element instead
            el = mesh.triangles[0] if len(mesh.triangles) else mesh.quads[0]
            path = el[:3]
        return [path]
    turning = loop_turning(mesh, loops)
    outer = int(np.argmax(turning))
    current[loops[outer]] = True
    join = [i for i in range(len(loops)) if i != outer and turning[i] > HOLE_TURNING]
    return _join_loops(mesh, edges, cost, current, loops, join) if join else []


def open_up(mesh: SurfaceMesh, seams="auto"):
    """Cut a connected mesh along its seams so that a blank can represent it.

    Parameters
    ----------
    mesh : SurfaceMesh
        One connected patch.
    seams : "auto" or (c, 2) int
        The rule of :func:`seam_paths` and :func:`cut_graph`, or the user's edges.

    Returns
    -------
    mesh : SurfaceMesh
        Cut open (``mesh`` itself when nothing was cut).
    source : (n',) int
        The vertex of the input each vertex copies.
    cuts : list of Cut
    """
    source = np.arange(mesh.n_vertices)
    if not isinstance(seams, str):
        pairs = np.asarray(seams, dtype=np.int64).reshape(-1, 2)
        out, src = split_along(mesh, pairs)
        return out, src, [Cut("seam", p) for p in pairs]
    paths = seam_paths(mesh)
    cuts = [Cut("seam", p) for p in paths]
    if paths:
        mesh, source = split_along(mesh, np.concatenate([polyline_edges(p) for p in paths]))
    genus, _ = euler_genus(mesh)
    if genus > 0:
        pairs, loops = cut_graph(mesh)
        mesh, s2 = split_along(mesh, pairs)
        cuts += [Cut("seam", source[p]) for p in loops]
        source = source[s2]
    return mesh, source, cuts


# ------------------------------------------------------------------------------ relief cuts
def element_area_strain(mesh: SurfaceMesh, uv) -> np.ndarray:
    """(m,) float: ``A_flat / A_3d - 1`` of every element (triangles, then quads)."""
    out = []
    areas = dict(zip(("tri", "quad"), mesh.element_areas()))
    for name, el, _ in mesh.element_blocks():
        a3 = areas[name]
        p = np.asarray(uv)[el]
        x, y = p[..., 0], p[..., 1]
        a2 = 0.5 * np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)
        out.append(np.divide(a2, a3, out=np.ones_like(a2), where=a3 > 0) - 1.0)
    return np.concatenate(out)


def blank_strain(result) -> float:
    """The figure a strain limit applies to: ``metrics["max_area_strain"]`` of the part.

    In :func:`rreo_core.blank.develop` the largest |area strain| of the disc of ``strain_radius``
    around an element (:func:`rreo_core.metrics.disc_max_abs`), over the elements that carry
    area: a needle at a hole's corner or a sliver at a B-spline pole neither calls for a cut nor
    keeps the cuts going, and the concentration at a cut's tip does not grow as the mesh is refined.
    """
    return float(result.metrics["max_area_strain"])


def _element_areas(mesh: SurfaceMesh) -> np.ndarray:
    """(m,) float: 3D element areas, triangles then quads (the order of :func:`element_area_strain`)."""
    return np.concatenate([a for a in mesh.element_areas()]) if mesh.n_elements else np.zeros(0)


def strain_field(mesh: SurfaceMesh, uv, radius=None) -> np.ndarray:
    """(m,) float: the |area strain| the limit applies to at each element, 0 on the elements that
    carry no area (:func:`rreo_core.metrics.carrying`).

    That of the disc of ``radius`` (mm) around the element (:func:`rreo_core.metrics.disc_mean`),
    the element's own without a radius: its largest value is the blank's ``max_area_strain``.
    """
    a3 = _element_areas(mesh)
    s = element_area_strain(mesh, uv)
    if radius:
        s = disc_mean(element_centres(mesh), s, a3, radius)
    return np.where(carrying(a3), np.abs(s), 0.0)


def strain_excess(mesh: SurfaceMesh, uv, limit, radius=None) -> float:
    """The area-weighted mean of ``max(strain - limit, 0)`` of the :func:`strain_field`: what
    relief cuts lower.

    A cut relieves the strain around it, not the maximum elsewhere on the part, so trials are
    compared by how much of the strain above the limit they remove.
    """
    a3 = _element_areas(mesh)
    over = np.maximum(strain_field(mesh, uv, radius) - limit, 0.0)
    return float(np.sum(a3 * over) / max(float(a3.sum()), np.finfo(float).tiny))


def excess_curvature(mesh: SurfaceMesh, uv, limit, radius=None) -> float:
    """The signed angle defect (rad) at the vertices of the elements above ``limit``.

    Positive where the strain comes from a dome (the material is short at the boundary: a
    dart from the boundary opens and relieves it), negative where it comes from a saddle (the
    material is in excess: a cut's lips would have to overlap, no dart helps).
    """
    over = strain_field(mesh, uv, radius) > limit
    hot = np.zeros(mesh.n_vertices, dtype=bool)
    for _, el, first in mesh.element_blocks():
        hot[el[over[first:first + len(el)]].ravel()] = True
    hot &= ~boundary_mask(mesh)
    return float(np.sum(2.0 * np.pi - angle_sums(mesh)[hot]))


def _badness(mesh, result, cert, limit, radius=None) -> float:
    return strain_excess(mesh, result.uv, limit, radius) + (0.0 if cert.ok else FAILED_PENALTY)


def _holds(result, cert, limit) -> bool:
    return bool(cert.ok and blank_strain(result) <= limit)


@dataclasses.dataclass(eq=False)
class _Field:
    """The strain of a flat map and the shortest paths relief cuts are chosen from."""

    strain: np.ndarray  # (m,) |area strain| per element
    centre: np.ndarray  # (m, 3) element centres
    corners: np.ndarray  # (m, 4) corner ids (a triangle's last one repeated)
    boundary: np.ndarray  # (n,) bool
    depth: np.ndarray  # (n,) path cost from the boundary, -1 where unreachable
    pred: np.ndarray  # predecessors of the paths from the boundary
    deep: int  # the vertex farthest from the boundary
    from_deep: np.ndarray  # predecessors of the paths from ``deep`` into the boundary
    reach: np.ndarray  # (n,) bool: a boundary vertex such a path reaches


def _field(mesh: SurfaceMesh, uv, radius=None) -> _Field:
    """Path edges cost their length divided by ``1 + STRAIN_WEIGHT * strain / max strain``
    (the largest strain of the elements at their ends), so that cheap paths run through the
    strained region; paths from the deepest vertex leave no interior vertex for a boundary one."""
    n = mesh.n_vertices
    strain = strain_field(mesh, uv, radius)
    vs = np.zeros(n)
    for (_, el, first) in mesh.element_blocks():
        np.maximum.at(vs, el.ravel(), np.repeat(strain[first:first + len(el)], el.shape[1]))
    edges = mesh.edge_table[0]
    length = np.linalg.norm(mesh.vertices[edges[:, 0]] - mesh.vertices[edges[:, 1]], axis=1)
    top = max(float(vs.max()), np.finfo(float).tiny)
    cost = np.maximum(length / (1.0 + STRAIN_WEIGHT * 0.5 * (vs[edges[:, 0]] + vs[edges[:, 1]]) / top),
                      np.finfo(float).tiny)
    bnd = boundary_mask(mesh)
    inner = ~(bnd[edges[:, 0]] & bnd[edges[:, 1]])
    dist, pred, _ = dijkstra(_graph(n, edges, cost, inner), indices=np.flatnonzero(bnd), min_only=True,
                             return_predecessors=True)
    depth = np.where(np.isfinite(dist) & mesh.used_vertices, dist, -1.0)
    deep = int(np.argmax(depth))
    e2 = np.concatenate([edges[inner], edges[inner][:, ::-1]])
    c2 = np.concatenate([cost[inner], cost[inner]])
    ok = ~bnd[e2[:, 0]]  # edges run out of interior vertices only
    gd = sp.csr_matrix((c2[ok], (e2[ok, 0], e2[ok, 1])), shape=(n, n))
    dd, pd = dijkstra(gd, directed=True, indices=deep, return_predecessors=True)
    corners = np.concatenate([mesh.triangles[:, [0, 1, 2, 2]], mesh.quads])
    return _Field(strain, mesh.vertices[corners].mean(axis=1), corners, bnd, depth, pred, deep, pd,
                  bnd & np.isfinite(dd) & (depth[deep] > 0))


def _nearest_reached(mesh, f: _Field, element):
    b = np.flatnonzero(f.reach)
    return int(b[np.argmin(np.linalg.norm(mesh.vertices[b] - f.centre[element], axis=1))])


def relief_candidates(mesh: SurfaceMesh, uv, radius=None):
    """Candidate relief cut paths, each from the boundary into the most strained region.

    Near each of :data:`RELIEF_STARTS` worst places (apart from each other): the path from
    the boundary vertex nearest it to the vertex farthest from the boundary (a gore's cut,
    from the rim towards the pole), and the path from the boundary to its corner farthest
    from the boundary if that is deep enough (:data:`MIN_CUT_DEPTH`).  See :func:`_field`.

    Returns
    -------
    list of ((k,) int, tuple of float)
        Vertex paths starting on the boundary (k >= 2, no other vertex on it) and the fractions
        of their length to try.
    """
    f = _field(mesh, uv, radius)
    out = []
    if not f.reach.any():
        return out
    left = f.strain.copy()
    for _ in range(RELIEF_STARTS):  # the worst places, apart from each other
        worst = int(np.argmax(left))
        if left[worst] <= 0:
            break
        out.append((path_to_root(f.from_deep, _nearest_reached(mesh, f, worst)), TRIAL_FRACTIONS))
        el = f.corners[worst]
        tip = int(el[np.argmax(f.depth[el])])
        if f.depth[tip] > MIN_CUT_DEPTH * f.depth[f.deep] and tip != f.deep:
            out.append((path_to_root(f.pred, tip)[::-1], (1.0,)))
        left[np.linalg.norm(f.centre - f.centre[worst], axis=1) < f.depth[f.deep]] = 0.0
    return out


def dart_paths(mesh: SurfaceMesh, uv, count, fraction, radius=None):
    """``count`` darts from the boundary, evenly spread around the part, ``fraction`` deep.

    The tips lie on the ring of vertices at ``fraction`` of the part's depth (the largest
    distance from the boundary), at equal angles around the deepest vertex in the flat map
    ``uv``, the first in the direction of the worst element; each dart is the cheapest path
    from the boundary to its tip (:func:`_field`).  On a cap they are the cuts between gores;
    on a sphere slit from pole to pole, cuts along the parallels (the zone development).

    Returns
    -------
    list of (k,) int
        Vertex paths from the boundary (fewer than ``count`` where tips coincide).
    """
    f = _field(mesh, uv, radius)
    top = f.depth[f.deep]
    if top <= 0:
        return []
    uv = np.asarray(uv)
    off = np.abs(f.depth - fraction * top)
    ring = np.flatnonzero((f.depth > 0) & (off <= max(DART_RING * top, float(np.min(off[f.depth > 0])))))
    d = uv[ring] - uv[f.deep]
    ang = np.arctan2(d[:, 1], d[:, 0])
    w2 = uv[f.corners[int(np.argmax(f.strain))]].mean(axis=0) - uv[f.deep]
    want = np.arctan2(w2[1], w2[0]) + 2.0 * np.pi * np.arange(count) / count
    gap = np.abs(np.angle(np.exp(1j * (ang[None, :] - want[:, None]))))  # (count, ring)
    tips = dict.fromkeys(ring[np.argmin(gap, axis=1)].tolist())
    return [path_to_root(f.pred, t)[::-1] for t in tips]  # one per dart


def _prefix(vertices, path, fraction):
    """The first vertices of ``path`` covering ``fraction`` of its length (at least one edge)."""
    seg = np.linalg.norm(np.diff(vertices[path], axis=0), axis=1)
    cum = np.cumsum(seg)
    k = int(np.searchsorted(cum, fraction * cum[-1] * (1 - 1e-12))) + 1
    return path[: max(k, 1) + 1]


def own_paths(paths):
    """The paths without the edges an earlier one has: disjoint edge sets.

    Darts found together run along one shortest-path tree from the boundary, so two of them
    may share their first edges; cut once, those edges belong to the first dart, and the
    later one branches off it where they part (it keeps that vertex as its start).  A path
    whose shared edges are not a prefix gives one path per run of its own edges.

    >>> [p.tolist() for p in own_paths([np.array([0, 1, 2, 3]), np.array([0, 1, 4])])]
    [[0, 1, 2, 3], [1, 4]]
    """
    out, seen = [], set()
    for p in paths:  # one per path
        p = np.asarray(p, dtype=np.int64)
        keys = [tuple(e) for e in np.sort(polyline_edges(p), axis=1).tolist()]
        mine = np.array([k not in seen for k in keys], dtype=bool)
        edge_runs = np.split(np.arange(len(keys)), np.flatnonzero(np.diff(mine.astype(np.int8))) + 1)
        out += [p[r[0]:r[-1] + 2] for r in edge_runs if len(r) and mine[r[0]]]
        seen.update(keys)
    return out


def lips(mesh: SurfaceMesh, source, path):
    """The two lips of a cut in a cut mesh.

    Parameters
    ----------
    mesh : SurfaceMesh
        The mesh after the cuts.
    source : (n',) int
        The vertex before the cuts of each of its vertices.
    path : (k,) int
        The cut, in vertex ids before the cuts.

    Returns
    -------
    (2, k) int or None
        The copies of the path's vertices on either side (the lip along which the boundary
        runs from the path's start, then the other); None if an edge of the path is not a
        boundary edge on both sides.  Where another cut branches off, a side has two copies
        of the branch vertex and this gives one of them (see :func:`lip_pieces`).
    """
    he = _lip_halfedges(mesh, source, path)
    if he is None:
        return None
    f, b = he
    return np.stack([np.concatenate([f[:, 0], f[-1:, 1]]), np.concatenate([b[:, 1], b[-1:, 0]])])


def lip_pieces(mesh: SurfaceMesh, source, path):
    """The lips of a cut as pairs of unbroken runs of boundary edges (as :func:`lips`).

    Where another cut branches off at a vertex of the path, the outline leaves this cut's lip
    on that side to run along the branch and back, so that side is two runs there.  The cut
    is split at every such vertex into spans, and each span gives its two lips, side by side
    (``[side 1 of span 1, side 2 of span 1, side 1 of span 2, ...]``, from the start to the
    tip): every piece is an unbroken run of the outline, and the two of a pair are the lines
    the welder rejoins.  The lips of the last span meet at the tip.

    Returns
    -------
    list of (k_i,) int
        Two runs for a cut nothing branches off, two more per branch vertex.  Empty if an
        edge of the path is not a boundary edge on both sides.
    """
    he = _lip_halfedges(mesh, source, path)
    if he is None:
        return []
    sides = (he[0], he[1][:, ::-1])  # per side: (copy of p_i, copy of p_i+1) of each edge
    brk = np.flatnonzero(np.any([s[:-1, 1] != s[1:, 0] for s in sides], axis=0)) + 1
    out = []
    for span in zip(*(np.split(s, brk) for s in sides)):  # one per span between branch vertices
        out += [np.concatenate([run[:1, 0], run[:, 1]]) for run in span]
    return out


def _lip_halfedges(mesh, source, path):
    """The boundary half-edges along a cut: (k-1, 2) forward (p_i -> p_i+1) and backward, or None."""
    bhe = mesh.boundary_halfedges()
    s = source[bhe]
    n = np.int64(max(int(source.max()) + 1, int(np.max(path)) + 1))
    key = s[:, 0] * n + s[:, 1]
    order = np.argsort(key, kind="stable")
    ks = key[order]
    p = np.asarray(path, dtype=np.int64)
    fwd, back = p[:-1] * n + p[1:], p[1:] * n + p[:-1]
    i, j = np.searchsorted(ks, fwd), np.searchsorted(ks, back)
    if len(ks) == 0 or (i >= len(ks)).any() or (j >= len(ks)).any():
        return None
    if (ks[i] != fwd).any() or (ks[j] != back).any():
        return None
    return bhe[order[i]], bhe[order[j]]


def lip_gap(uv, lip_ids) -> float:
    """The smallest distance between the lips of a cut away from its tip (None: no such point)."""
    if lip_ids is None or lip_ids.shape[1] < 3:
        return None
    a, b = np.asarray(uv)[lip_ids[0, :-1]], np.asarray(uv)[lip_ids[1, :-1]]
    return float(np.linalg.norm(a - b, axis=1).min())


#: Why :func:`relieve` stopped (``Relief.stop_reason``), and what :func:`describe` says of it.
STOP_REASONS = {
    "reached": "the limit holds",
    "little_gain": "the best further cut lowered the strain above the limit by less than "
                   f"{100 * MIN_ROUND_GAIN:g} %",
    "no_gain": "no further cut from the boundary lowers the strain",
    "max_cuts": "the cut count reached max_cuts",
    "time": "the time budget max_cut_seconds ran out",
    "saddle": "the strain sits where the surface is saddle-shaped (negative Gaussian curvature): a cut from "
              "the boundary opens where material is short, but here it is in excess, so no relief cut helps",
}


@dataclasses.dataclass(eq=False)
class Relief:
    """Outcome of :func:`relieve`.

    Attributes
    ----------
    mesh : SurfaceMesh
        The mesh with the relief cuts.
    source : (n',) int
        The vertex of the input mesh each vertex copies.
    cuts : list of Cut
        In vertex ids of the input mesh.
    strain_before, strain_after : float
        The blank's max |area strain| (:func:`blank_strain`) without and with the cuts.
    reached : bool
        ``strain_after <= limit``.
    flattens : int
        Flattens spent (trials included).
    time_s : float
    stop_reason : str
        A key of :data:`STOP_REASONS`.
    cut_times : list of float
        Seconds spent finding each cut (its round of trials; a set of darts found at once
        shares its stage's time equally).
    """

    mesh: SurfaceMesh
    source: np.ndarray
    cuts: list
    strain_before: float
    strain_after: float
    reached: bool
    flattens: int
    time_s: float
    stop_reason: str = "reached"
    cut_times: list = dataclasses.field(default_factory=list)


def relieve(mesh: SurfaceMesh, develop_part, limit, *, kerf=None, max_cuts=None, max_seconds=None, radius=None):
    """Relief cuts until the blank's max |area strain| is at most ``limit`` (greedy).

    First a set of evenly spaced darts (:func:`dart_paths`), the shortest set by trial that
    meets the limit or else the one that lowers the :func:`strain_excess` most.  Then rounds
    of single cuts: each round tries the :func:`relief_candidates` at the lengths
    :data:`TRIAL_FRACTIONS`, flattens each trial from the current blank (a warm start: the cut
    changes the blank near it only), and keeps the one that lowers the excess most per mm of
    cut (a blank failing its certificate counts :data:`FAILED_PENALTY` more), among those whose
    lips stay, with a ``kerf``, at least a kerf apart away from the tip.  It stops when the
    limit holds (:func:`blank_strain`, certificate passed), when the best cut of a round
    lowers the excess by less than :data:`MIN_ROUND_GAIN` of it, when no trial lowers it, after
    ``max_cuts``, or when ``max_seconds`` have passed (checked before each trial).  A limit
    that fails where the strained region is saddle-shaped (:func:`excess_curvature` < 0) is
    reported as such (``stop_reason="saddle"``).

    Parameters
    ----------
    mesh : SurfaceMesh
        A connected patch with a boundary.
    develop_part : callable
        ``develop_part(mesh, start) -> (FlatResult, Outline, Certificate)``, ``start`` flat
        positions to begin from or None.
    limit : float
        The largest |area strain| allowed (fraction).
    kerf : float, optional
        Width of the cutting beam (mm).
    max_cuts : int, optional
        At most this many cuts (default :data:`MAX_RELIEF_CUTS`).
    max_seconds : float, optional
        Time budget of the trials (default: none).
    radius : float, optional
        The strain disc's radius (mm, :func:`strain_field`), that of the ``max_area_strain``
        ``develop_part`` reports; none: the elements' own strain.

    Returns
    -------
    Relief
    """
    t0 = time.perf_counter()
    max_cuts = MAX_RELIEF_CUTS if max_cuts is None else int(max_cuts)
    deadline = np.inf if max_seconds is None else t0 + float(max_seconds)
    source = np.arange(mesh.n_vertices)
    r, _, cert = develop_part(mesh, None)
    flattens = 1
    before = blank_strain(r)
    bad = _badness(mesh, r, cert, limit, radius)
    done = _holds(r, cert, limit)
    cuts, cut_times = [], []
    stop = "reached" if done else None
    if not done:  # first a set of evenly spaced darts, their number and length by trial
        t_stage = time.perf_counter()
        trials = sorted(((k, f) for k in DART_COUNTS for f in DART_FRACTIONS), key=lambda kf: kf[0] * kf[1])
        best, idle = None, 0
        for k, f in trials:
            if time.perf_counter() > deadline:
                stop = "time"
                break
            if idle >= DART_PATIENCE:
                break
            subs = dart_paths(mesh, r.uv, k, f, radius)[: max_cuts]
            if not subs:
                break
            m2, s2 = split_along(mesh, np.concatenate([polyline_edges(p) for p in subs]))
            if m2.components[0] != 1:
                continue
            r2, _, c2 = develop_part(m2, r.uv[s2])
            flattens += 1
            b2 = _badness(m2, r2, c2, limit, radius)
            idle += 1
            if b2 < bad and (best is None or b2 < best[4]):
                best, idle = (subs, m2, s2, r2, b2, _holds(r2, c2, limit)), 0
            if best is not None and best[5]:
                break
        if best is not None:
            subs, mesh, s2, r, bad, done = best
            subs = own_paths(subs)
            cuts += [Cut("relief", source[p]) for p in subs]
            cut_times += [(time.perf_counter() - t_stage) / len(subs)] * len(subs)
            source = source[s2]
    while not done and stop is None:  # one per cut
        if len(cuts) >= max_cuts:
            stop = "max_cuts"
            break
        t_round = time.perf_counter()
        best = None
        for path, fractions in relief_candidates(mesh, r.uv, radius):
            for f in fractions:
                if time.perf_counter() > deadline:
                    stop = "time"
                    break
                sub = _prefix(mesh.vertices, path, f)
                m2, s2 = split_along(mesh, polyline_edges(sub))
                r2, _, c2 = develop_part(m2, r.uv[s2])
                flattens += 1
                b2 = _badness(m2, r2, c2, limit, radius)
                gap = lip_gap(r2.uv, lips(m2, s2, sub))
                if kerf and gap is not None and gap < kerf:
                    continue
                gain = (bad - b2) / max(path_length(mesh.vertices, sub), np.finfo(float).tiny)
                if b2 < bad and (best is None or gain > best[0]):
                    best = (gain, sub, m2, s2, r2, b2, _holds(r2, c2, limit))
        if best is None:
            stop = stop or "no_gain"
            break
        if not best[6] and bad - best[5] < MIN_ROUND_GAIN * bad:
            stop = stop or "little_gain"
            break
        _, sub, mesh, s2, r, bad, done = best
        cuts.append(Cut("relief", source[sub]))
        cut_times.append(time.perf_counter() - t_round)
        source = source[s2]
    if done:
        stop = "reached"
    elif stop in ("no_gain", "little_gain") and excess_curvature(mesh, r.uv, limit, radius) < 0:
        stop = "saddle"
    after = blank_strain(r)
    return Relief(mesh, source, cuts, before, after, done, flattens, time.perf_counter() - t0, stop, cut_times)


def cut_records(base: SurfaceMesh, mesh: SurfaceMesh, source, cuts, uv, part=0):
    """JSON-ready records of the cuts of one part.

    Parameters
    ----------
    base : SurfaceMesh
        The part before any cut (the ids of ``cuts``).
    mesh, source : the part after the cuts and the base vertex of each of its vertices.
    cuts : list of Cut
    uv : (n', 2) float
        Placed flat positions of ``mesh``.

    Returns
    -------
    list of dict
        ``kind``, ``part``, ``length`` (mm, on the surface), ``polyline_3d`` (k, 3),
        ``lips_2d``: the two lips (k, 2), start to tip (:func:`lip_pieces`: two more, a pair
        per span, where another cut branches off), ``lip_gap`` (:func:`lip_gap`, None where
        branched), ``branches`` (the number of spans less one).
    """
    return [_record(c.kind, part, base.vertices[c.path], mesh, source, c.path, uv) for c in cuts]  # one per cut


def _record(kind, part, polyline, mesh, source, path, uv):
    """The JSON record of one cut (:func:`cut_records`) whose vertices before the cuts are ``path``
    and lie at ``polyline`` (k, 3)."""
    pieces = lip_pieces(mesh, source, path)
    ids = lips(mesh, source, path) if len(pieces) == 2 else None
    return {
        "kind": kind,
        "part": int(part),
        "length": polyline_length(polyline),
        "polyline_3d": np.asarray(polyline).tolist(),
        "lips_2d": [np.asarray(uv)[q].tolist() for q in pieces],
        "lip_gap": lip_gap(uv, ids),
        "branches": max(len(pieces) // 2 - 1, 0),
    }


#: :func:`polyline_records`: a mesh vertex lies on a cut's polyline within this fraction of the
#: part's diagonal (the mesh vertices of a cut made while meshing are copies of its nodes).
POLYLINE_MATCH_FRACTION = 1e-9


def chain_order(pairs) -> np.ndarray:
    """(k,) int: the vertices of a chain of edges (c, 2) in order along it; a closed chain
    ends where it starts.

    >>> chain_order([[5, 2], [7, 9], [2, 7]]).tolist()
    [5, 2, 7, 9]
    >>> chain_order([[0, 1], [1, 2], [2, 0]]).tolist()
    [0, 2, 1, 0]
    """
    from scipy.sparse.csgraph import breadth_first_order

    e = np.unique(np.sort(np.asarray(pairs, dtype=np.int64).reshape(-1, 2), axis=1), axis=0)
    ids, inv = np.unique(e, return_inverse=True)
    e = inv.reshape(-1, 2)
    deg = np.bincount(e.ravel(), minlength=len(ids))
    ends = np.flatnonzero(deg == 1)
    start = int(ends[0]) if len(ends) else int(e[0, 0])
    keep = np.ones(len(e), dtype=bool)
    if not len(ends):  # a loop: open it at its first edge, close the polyline again below
        keep[0] = False
    g = _graph(len(ids), e, np.ones(len(e)), keep)
    order = breadth_first_order(g, start, directed=False, return_predecessors=False)
    return ids[np.concatenate([order, order[:1]]) if not len(ends) else order]


def polyline_records(mesh: SurfaceMesh, uv, polylines, part=0, kind="seam"):
    """JSON records (as :func:`cut_records`) of cuts made before the mesh came here, known by
    their polylines: the user's B-rep seams, cut while meshing (:mod:`rreo_core.cad.edgeseams`).

    Parameters
    ----------
    mesh : SurfaceMesh
        One part, cut open.
    uv : (n, 2) float
        Its placed flat positions.
    polylines : list of (k, 3) float
        Each cut's nodes in order; the part's vertices on a lip are copies of them.

    Returns
    -------
    list of dict
        One per polyline whose edges are boundary edges of ``mesh`` on both sides (the others
        belong to another part).
    """
    from scipy.spatial import cKDTree

    n = mesh.n_vertices
    tree = cKDTree(mesh.vertices)
    tol = POLYLINE_MATCH_FRACTION * float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))
    out = []
    for poly in polylines:  # one per cut
        poly = np.asarray(poly, dtype=float)
        closed = len(poly) > 2 and np.array_equal(poly[0], poly[-1])
        k = len(poly) - 1 if closed else len(poly)
        hits = cKDTree(poly[:k]).sparse_distance_matrix(tree, tol, output_type="ndarray")
        source = np.arange(n)
        source[hits["j"]] = n + hits["i"]
        path = n + np.concatenate([np.arange(k), [0]] if closed else [np.arange(k)])
        rec = _record(kind, part, poly, mesh, source, path, uv)
        if rec["lips_2d"]:
            out.append(rec)
    return out


# ------------------------------------------------------------------------------ develop's use
#: ``seams`` values that open no mesh: ``none``, and ``weld`` (keep the CAD seams welded).
NO_MESH_SEAMS = ("none", "weld")


def seam_rule(seams):
    """What ``seams`` asks of a mesh: None (open nothing), ``"auto"``, or (c, 2) int user edges.

    Raises
    ------
    InputError
        ``seams`` names B-rep edges (``Edge12``): a mesh has none (the CAD path cuts them
        while meshing, :mod:`rreo_core.cad.edgeseams`, and develops with ``"none"``).
    """
    if seams in NO_MESH_SEAMS:
        return None
    if isinstance(seams, str) and re.fullmatch(SEAM_BREP_PATTERN, seams):
        raise InputError(f"seams {seams.strip()!r} names B-rep edges, which only CAD input (STEP, IGES, BREP) has: "
                         "give a mesh its seams as vertex-id pairs 'a-b,c-d'")
    if seams in ("auto", "cut"):
        return "auto"
    return parse_seam_edges(seams)


@dataclasses.dataclass(eq=False)
class Opened:
    """A patch and its cuts (seams, then relief cuts).

    Attributes
    ----------
    base : SurfaceMesh
        The patch before any cut (the ids of ``cuts``).
    mesh : SurfaceMesh
        The patch after the cuts.
    source : (n',) int
        The vertex of ``base`` each vertex of ``mesh`` copies.
    cuts : list of Cut
    relief : Relief or None
    """

    base: SurfaceMesh
    mesh: SurfaceMesh
    source: np.ndarray
    cuts: list
    relief: object = None

    def relieved(self, relief: Relief) -> "Opened":
        """This patch with the relief cuts of ``relief`` (made on :attr:`mesh`)."""
        cuts = self.cuts + [Cut(c.kind, self.source[c.path]) for c in relief.cuts]
        return Opened(self.base, relief.mesh, self.source[relief.source], cuts, relief)

    def records(self, uv, part=0):
        """:func:`cut_records` of the placed flat positions ``uv`` of :attr:`mesh`."""
        return cut_records(self.base, self.mesh, self.source, self.cuts, uv, part)


def open_patch(mesh: SurfaceMesh, rule, vertex_ids=None) -> Opened:
    """Open one connected patch by the :func:`seam_rule` ``rule``.

    Parameters
    ----------
    mesh : SurfaceMesh
        A connected patch (of a mesh whose topology was checked without requiring a boundary).
    rule : None, "auto" or (c, 2) int
        The user's edges are in the vertex ids of the whole mesh; ``vertex_ids`` maps the
        patch's vertices to them (ascending, as :meth:`SurfaceMesh.split_components` gives).

    Raises
    ------
    ClosedSurfaceError
        The patch is closed and the rule leaves it so.
    """
    if rule is None:
        out = Opened(mesh, mesh, np.arange(mesh.n_vertices), [])
    elif isinstance(rule, str):
        out = Opened(mesh, *open_up(mesh))
    else:
        ids = np.arange(mesh.n_vertices) if vertex_ids is None else np.asarray(vertex_ids)
        at = np.clip(np.searchsorted(ids, rule), 0, len(ids) - 1)
        inside = (ids[at] == rule).all(axis=1)
        out = Opened(mesh, *open_up(mesh, at[inside])) if inside.any() else Opened(mesh, mesh, np.arange(mesh.n_vertices), [])
    out.mesh.check_topology()
    return out


def describe(opened: list, limit=None) -> list:
    """Warnings (sentences) about the cuts made in the patches ``opened``."""
    out = []
    seams = [c for o in opened for c in o.cuts if c.kind == "seam"]
    if seams:
        total = sum(path_length(o.base.vertices, c.path) for o in opened for c in o.cuts if c.kind == "seam")
        out.append(f"cut {len(seams)} seam(s), {total:.1f} mm in all, so that the surface opens into a blank")
    rel = [o.relief for o in opened if o.relief is not None]
    if rel and limit is not None:
        n = sum(len(r.cuts) for r in rel)
        total = sum(path_length(o.base.vertices, c.path) for o in opened for c in o.cuts if c.kind == "relief")
        before, after = max(r.strain_before for r in rel), max(r.strain_after for r in rel)
        if all(r.reached for r in rel):
            out.append(f"{n} relief cut(s), {total:.1f} mm in all, keep the max area strain at {100 * after:.2f} % "
                       f"(limit {100 * limit:.2f} %, {100 * before:.2f} % without them)")
        else:
            why = "; ".join(dict.fromkeys(STOP_REASONS[r.stop_reason] for r in rel if not r.reached))
            out.append(f"cannot reach the strain limit {100 * limit:.2f} %: reached {100 * after:.2f} % with {n} "
                       f"relief cut(s), {total:.1f} mm in all ({100 * before:.2f} % without them), since {why}; "
                       "cut the surface into patches or allow more strain")
    return out
