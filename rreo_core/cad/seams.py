"""Cutting a welded surface mesh open along chosen edges (the seams of periodic faces).

A full cylinder or cone face is, in a B-rep, a rectangle in its (u, v) parameters whose two
sides u = 0 and u = 2 pi are glued along one *seam* edge.  Welded, its mesh is a tube,
which no flat blank can represent; cut along the seam it is a disc that unrolls into the
exact development, as sheet metal is rolled and welded along a seam.  :func:`cut_mesh`
makes that cut topologically: the nodes on the cut edges get one copy per side, all other
connectivity is kept.

Which seams are cut (``seams="auto"``, the default of every front end): the seams of a face
are cut iff the face is developable, i.e. its surface is a plane, cylinder, cone or linear
extrusion (:data:`DEVELOPABLE_SURFACES`), or any other surface except sphere and torus whose
Gaussian curvature, sampled on the face, gives ``max |K| * area <= DOUBLY_CURVED_KA`` (the
tolerance of the "doubly curved" column of ``rreo faces``).  Seams of doubly curved faces
stay welded.

Why: a developable face cut along its seam has an exact development, and welded it has
none.  A full cylinder or cone frustum side (also with holes in its wall) would be a tube; a
pointed cone welded at its apex measured D_area 0.048 and max area strain 0.75, against
2e-11 cut (the slit ends at the apex, which stays one node).  A doubly curved face has no
exact development either way, and a cut only adds a notch: a spherical cap keeps its one rim
loop without a slit (measured with every seam cut: 5x the area distortion, strain 0.89 at
the slit tip), and a doubly curved band (sphere zone, torus fillet ring) stays a ring blank.
This is simpler than, and gives the same outcomes as, "cut a seam only when it runs from rim
to rim of a developable face", except for the pointed cone, where the cut is exact.  The
surface kind and curvature are read by each front end (OCP in :mod:`rreo_core.cad.faces`,
FreeCAD's ``face.Surface`` in ``freecad_workbench.adapter``); the decision is
:func:`cut_seams_of_face`, shared, so both front ends agree.  ``seams="cut"`` cuts every
seam, ``seams="weld"`` none.

numpy + scipy only: this module is shared by the headless CAD path
(:mod:`rreo_core.cad.occmesh`, gmsh in :mod:`rreo_core.cad.quadmesh`) and the FreeCAD workbench
(``freecad_workbench.adapter``), so that every front end cuts the same way.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components


#: Seam handling choices of ``mesh_faces``, ``flatten_faces`` and the FreeCAD adapter.
SEAM_MODES = ("auto", "cut", "weld")
#: A face is "doubly curved" when max |K| * area exceeds this (dimensionless).  K * A is the
#: order of the membrane strain needed to flatten the face; 1e-4 is far below any forming
#: tolerance but far above the K of a developable face sampled numerically (~1e-12).
DOUBLY_CURVED_KA = 1.0e-4
#: Surface kinds with zero Gaussian curvature by construction.
DEVELOPABLE_SURFACES = frozenset({"plane", "cylinder", "cone", "extrusion"})
#: Surface kinds with nonzero Gaussian curvature by construction.
DOUBLY_CURVED_SURFACES = frozenset({"sphere", "torus"})


def needs_curvature(surface: str) -> bool:
    """True when :func:`cut_seams_of_face` needs the sampled ``max |K| * area`` of the face."""
    return surface not in DEVELOPABLE_SURFACES and surface not in DOUBLY_CURVED_SURFACES


def cut_seams_of_face(surface: str, ka=None) -> bool:
    """The ``seams="auto"`` rule: are the seams of this face cut?  (iff it is developable)

    Parameters
    ----------
    surface : str
        Surface kind: plane, cylinder, cone, extrusion, sphere, torus, bspline, revolution...
    ka : float, optional
        ``max |K| * area`` sampled on the face; needed when :func:`needs_curvature`
        (without it such a face counts as doubly curved).

    Returns
    -------
    bool

    Examples
    --------
    >>> cut_seams_of_face("cylinder"), cut_seams_of_face("sphere"), cut_seams_of_face("bspline")
    (True, False, False)
    >>> cut_seams_of_face("revolution", ka=1e-12), cut_seams_of_face("bspline", ka=0.3)
    (True, False)
    """
    if surface in DOUBLY_CURVED_SURFACES:
        return False
    if surface in DEVELOPABLE_SURFACES:
        return True
    return ka is not None and float(ka) <= DOUBLY_CURVED_KA


def edges_of_faces(edges, elements, element_face, keep_face):
    """The edges that are element edges of the kept faces.

    Parameters
    ----------
    edges : (e, 2) int
        Vertex pairs (either order).
    elements : list of (m_k, k) int
        Element blocks (triangles, quads), corners in cyclic order.
    element_face : list of (m_k,) int
        Face index of each element of each block.
    keep_face : (f,) bool

    Returns
    -------
    (e', 2) int
        The rows of ``edges`` bounding at least one element of a kept face.
    """
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    origin, dest, _ = _half_edges([np.asarray(el, dtype=np.int64) for el in elements])
    if len(edges) == 0 or len(origin) == 0:
        return edges[:0]
    he_face = np.concatenate(
        [np.repeat(np.asarray(f, dtype=np.int64), np.asarray(el).shape[1]) for f, el in zip(element_face, elements)]
    )
    n = int(max(origin.max(), edges.max()) + 1)
    kept = np.asarray(keep_face, dtype=bool)[he_face]
    codes = np.minimum(origin, dest)[kept] * n + np.maximum(origin, dest)[kept]
    e = np.sort(edges, axis=1)
    return edges[np.isin(e[:, 0] * n + e[:, 1], codes)]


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


def unique_edges(edges):
    """(e', 2) int: the distinct undirected edges of (e, 2) int, without self-loops."""
    e = np.sort(np.asarray(edges, dtype=np.int64).reshape(-1, 2), axis=1)
    e = e[e[:, 0] != e[:, 1]]
    return np.unique(e, axis=0) if len(e) else e
