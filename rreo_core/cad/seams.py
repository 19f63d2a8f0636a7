"""Cutting a welded surface mesh open along chosen edges (the seams of periodic faces).

A full cylinder or cone face is, in a B-rep, a rectangle in its (u, v) parameters whose two
sides u = 0 and u = 2 pi are glued along one *seam* edge.  Welded, its mesh is a tube,
which no flat blank can represent; cut along the seam it is a disc that unrolls into the
exact development, as sheet metal is rolled and welded along a seam.  :func:`cut_mesh`
makes that cut topologically: the nodes on the cut edges get one copy per side, all other
connectivity is kept.

numpy + scipy only: this module is shared by the headless CAD path
(:mod:`rreo_core.cad.occ`, gmsh in :mod:`rreo_core.cad.quadmesh`) and the FreeCAD workbench
(``freecad_workbench.adapter``), so that every front end cuts the same way.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components


def _half_edges(blocks):
    """Half-edges of several element blocks.

    Parameters
    ----------
    blocks : list of (m_k, k) int
        Element blocks (triangles, quads...), corners in cyclic order.

    Returns
    -------
    origin, dest : (h,) int
        Start and end vertex of each half-edge; half-edge ``j`` of element ``e`` of a block
        runs from corner ``j`` to corner ``j + 1``, so each half-edge is also the corner at
        its origin.
    nxt : (h,) int
        The next half-edge of the same element (the corner at ``dest``).
    """
    origin, dest, nxt = [], [], []
    base = 0
    for el in blocks:  # one iteration per element block (two at most)
        m, k = el.shape
        if m == 0:
            continue
        origin.append(el.ravel())
        dest.append(np.roll(el, -1, axis=1).ravel())
        local = np.arange(m * k).reshape(m, k)
        nxt.append((np.roll(local, -1, axis=1) + base).ravel())
        base += m * k
    if not origin:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty
    return np.concatenate(origin), np.concatenate(dest), np.concatenate(nxt)


def cut_mesh(triangles, quads, cut_edges, n_vertices=None):
    """Split vertices so that the given edges become boundary edges.

    Two corners of the same vertex stay one vertex when they are connected through uncut
    edges around it (elements that share an uncut edge join their corners at both of its
    ends); every other fan of corners gets its own copy of the vertex.  Cutting a seam
    therefore doubles the nodes along it, ends the slit where the seam meets an uncut edge
    (a pole, or an edge shared with another face), and also splits bow-tie vertices.

    Parameters
    ----------
    triangles : (t, 3) int
    quads : (q, 4) int or None
    cut_edges : (c, 2) int
        Vertex pairs (either order) of the edges to cut; pairs that are not mesh edges are
        ignored.
    n_vertices : int, optional
        Number of vertices (default: largest index + 1).

    Returns
    -------
    triangles : (t, 3) int
    quads : (q, 4) int
        The same elements, in the same order, on the new vertex numbering.
    source : (n', ) int
        Old vertex id of each new vertex (``vertices[source]`` are the new vertices).
        Vertices used by no element are dropped.

    Examples
    --------
    >>> t, q, src = cut_mesh(np.array([[0, 1, 2], [0, 2, 3]]), None, [[2, 0]])
    >>> src.tolist()    # 0 and 2 doubled: the two triangles now share no edge
    [0, 0, 1, 2, 2, 3]
    """
    tris = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    qs = np.zeros((0, 4), dtype=np.int64) if quads is None else np.asarray(quads, dtype=np.int64).reshape(-1, 4)
    origin, dest, nxt = _half_edges([tris, qs])
    h = len(origin)
    if h == 0:
        return tris, qs, np.zeros(0, dtype=np.int64)
    n = int(max(origin.max() + 1, n_vertices or 0))
    lo, hi = np.minimum(origin, dest), np.maximum(origin, dest)
    code = lo * n + hi
    cut = np.sort(np.asarray(cut_edges, dtype=np.int64).reshape(-1, 2), axis=1)
    is_cut = np.isin(code, cut[:, 0] * n + cut[:, 1])
    # corner of each half-edge at its lower / higher vertex (orientation-independent)
    at_lo = np.where(origin == lo, np.arange(h), nxt)
    at_hi = np.where(origin == lo, nxt, np.arange(h))
    keep = np.flatnonzero(~is_cut)
    order = keep[np.argsort(code[keep], kind="stable")]
    same = code[order[1:]] == code[order[:-1]]  # consecutive half-edges of one uncut edge
    a, b = order[:-1][same], order[1:][same]
    rows = np.concatenate([at_lo[a], at_hi[a]])
    cols = np.concatenate([at_lo[b], at_hi[b]])
    g = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(h, h))
    _, lab = connected_components(g, directed=False)
    uniq, new_id = np.unique(np.stack([origin, lab], axis=1), axis=0, return_inverse=True)
    new_id = new_id.ravel()
    nt = 3 * len(tris)
    return new_id[:nt].reshape(-1, 3), new_id[nt:].reshape(-1, 4), uniq[:, 0]


def cut_along_edges(triangles, cut_edges):
    """Triangles-only form of :func:`cut_mesh`.

    Parameters
    ----------
    triangles : (t, 3) int
    cut_edges : (c, 2) int

    Returns
    -------
    triangles : (t, 3) int
        The same triangles on the new vertex numbering.
    source : (n', ) int
        Old vertex id of each new vertex.

    Examples
    --------
    >>> tris = np.array([[0, 1, 2], [0, 2, 3]])
    >>> new, src = cut_along_edges(tris, [[0, 2]])
    >>> len(src)   # two triangles that now share no edge: 0 and 2 are doubled
    6
    """
    t, _, src = cut_mesh(triangles, None, cut_edges)
    return t, src


def polyline_edges(ids):
    """(k-1, 2) int edges between consecutive node ids of a polyline (k,) int."""
    ids = np.asarray(ids, dtype=np.int64).ravel()
    return np.stack([ids[:-1], ids[1:]], axis=1)
