"""The weld: which points of a tessellation are one node (numpy + scipy only).

Every front end merges duplicated nodes: mesh repair (by distance), the STL reader (equal
corners, then by distance), the OCC and gmsh CAD meshers (by topology: node pairs named by
OCC's edge polygons, by distance only as a fallback) and the FreeCAD adapter (by distance,
never inside one face, so a seam cut inside the face stays cut).  They differ only in what
they pass: the tolerance, the known pairs, the groups that must not merge inside.  This
module is the one implementation of the rest: classes of merged points (connected
components, so chains of close points become one node), numbered in order of their first
point, and the elements that collapse.

Each caller keeps its own policy (tolerance relative to what, which coordinates a merged
node keeps, what to do with collapsed elements); see :func:`rreo_core.repair.weld`,
:func:`rreo_core.formats.readers.surface.read_stl`, :mod:`rreo_core.cad.occmesh`.
"""

from __future__ import annotations

import typing

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .errors import MeshError


class Weld(typing.NamedTuple):
    """Which input point became which node.

    Attributes
    ----------
    index : (n,) int64
        Node of each input point; nodes are numbered in order of their first input point.
    first : (k,) int64
        The first (smallest) input point of each node, increasing.
    """

    index: np.ndarray
    first: np.ndarray

    @property
    def n_nodes(self) -> int:
        return int(len(self.first))

    def mean(self, points) -> np.ndarray:
        """(k, d) float: the mean position of the points merged into each node."""
        p = np.asarray(points, dtype=float)
        k = self.n_nodes
        counts = np.bincount(self.index, minlength=k).astype(float)
        out = np.stack([np.bincount(self.index, weights=p[:, c], minlength=k) for c in range(p.shape[1])], axis=1)
        return out / counts[:, None]


def unique_rows(x):
    """``np.unique(x, axis=0, return_inverse=True)`` for a float (n, d) array.

    A lexsort of the columns (0.15 s instead of 0.49 s for 667k points: ``unique(axis=0)``
    sorts the rows as structured records).  +0.0 and -0.0 are equal.

    Returns
    -------
    unique : (u, d) float
        The distinct rows, sorted.
    inverse : (n,) int64
        ``unique[inverse] == x``.
    """
    x = np.asarray(x)
    if len(x) == 0:
        return x[:0], np.zeros(0, dtype=np.int64)
    order = np.lexsort(x.T[::-1])  # by the first column, then the next, ...
    s = x[order]
    new = np.empty(len(s), dtype=bool)
    new[0] = True
    np.any(s[1:] != s[:-1], axis=1, out=new[1:])
    inv = np.empty(len(x), dtype=np.int64)
    inv[order] = np.cumsum(new) - 1
    return s[new], inv


def close_pairs(points, tolerance) -> np.ndarray:
    """(p, 2) int64 pairs ``i < j`` of points at most ``tolerance`` apart (a k-d tree)."""
    p = np.asarray(points, dtype=float)
    if len(p) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    return np.asarray(cKDTree(p).query_pairs(float(tolerance), output_type="ndarray"), dtype=np.int64).reshape(-1, 2)


def weld_points(points, tolerance=0.0, *, pairs=None, groups=None, exact=True) -> Weld:
    """Merge points that are one node: equal, closer than ``tolerance``, or paired.

    Parameters
    ----------
    points : (n, d) float
    tolerance : float
        Points at most this far apart merge (0: none by distance).  Merging is transitive:
        a chain of close points becomes one node.
    pairs : (p, 2) int, optional
        Point pairs known to be one node (e.g. by topology), merged whatever their distance.
    groups : (n,) int, optional
        Group of each point: points of one group never merge by distance (they can still
        merge through a point of another group, or through ``pairs``).  Needs
        ``exact=False``.
    exact : bool
        Merge exactly equal points first (always, also with ``tolerance=0``; the distance
        search then runs on the distinct points only, which is faster on tessellations
        that repeat every node).

    Returns
    -------
    Weld
        ``index`` (node of each point, in order of first occurrence) and ``first``.

    Raises
    ------
    MeshError
        A tolerance that is negative or not finite.

    Examples
    --------
    >>> w = weld_points([[0, 0], [1, 0], [0, 0], [1, 1e-12]], 1e-9)
    >>> w.index.tolist(), w.first.tolist()
    ([0, 1, 0, 1], [0, 1])
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    tol = float(tolerance)
    if not np.isfinite(tol) or tol < 0:
        raise MeshError(f"the weld tolerance must be a finite number >= 0, got {tol}")
    if groups is not None and exact:
        raise MeshError("weld_points: groups keep equal points of one group apart, so they need exact=False")
    if exact:
        q, base = unique_rows(p)
    else:
        q, base = p, np.arange(n, dtype=np.int64)
    edges = [np.zeros((0, 2), dtype=np.int64)]
    if tol > 0:
        e = close_pairs(q, tol)
        if groups is not None:
            g = np.asarray(groups)
            e = e[g[e[:, 0]] != g[e[:, 1]]]
        edges.append(e)
    if pairs is not None:
        edges.append(base[np.asarray(pairs, dtype=np.int64).reshape(-1, 2)])
    e = np.concatenate(edges)
    m = len(q)
    if len(e):
        graph = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(m, m))
        _, lab = connected_components(graph, directed=False)
        lab = lab[base]
    else:
        lab = base
    # number the nodes in order of their first point
    _, first, inv = np.unique(lab, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return Weld(rank[inv.ravel()].astype(np.int64), first[order].astype(np.int64))


def drop_collapsed(elements, index):
    """Renumber elements to the welded nodes and drop those that repeat a node.

    Parameters
    ----------
    elements : (m, k) int
    index : (n,) int
        :attr:`Weld.index`.

    Returns
    -------
    elements : (m', k) int64
    kept : (m,) bool
        Which input elements were kept.
    """
    el = np.asarray(index, dtype=np.int64)[np.asarray(elements, dtype=np.int64)]
    if el.ndim != 2 or el.shape[1] < 2:
        return el, np.ones(len(el), dtype=bool)
    s = np.sort(el, axis=1)
    kept = np.all(s[:, 1:] != s[:, :-1], axis=1)
    return el[kept], kept
