"""The user's seams as B-rep edges: ``seams="Edge12,Edge13"`` on CAD input.

A named edge of the shape (FreeCAD's ``EdgeN``, 1-based in ``TopExp::MapShapes`` order) is
found in the welded tessellation of the selected faces as the chain of mesh edges that lie on
it: the mesher puts the nodes of a face's boundary and seam edges on the exact curve, so the
mesh vertices on the edge are those within a hair of its curve (sampled finely,
:data:`SAMPLE_FRACTION` of the chord deflection), and the mesh edges joining two of them
whose midpoint is within the chord deflection of the curve are the edge's chain.  Those mesh
edges are then cut like a seam (:func:`rreo_core.cad.seams.cut_mesh`).  Only the named edges
are cut: the seams of the faces stay welded (``seams`` of the mesher is ``"weld"``).

Found by geometry rather than through the mesher's edge polygons, so it is the same for
OpenCASCADE's triangles and gmsh's quads.  OCP is imported inside the functions.
"""

from __future__ import annotations

import numpy as np

from ..errors import CadError
from .seams import unique_edges

#: The named edge is sampled at this fraction of the chord deflection: a mesh vertex on the edge
#: is within it of the sampled polyline, one off the edge (an element's height away) is not.
SAMPLE_FRACTION = 1e-3
#: A mesh edge along a curved B-rep edge has its midpoint within this fraction of its length of the
#: curve (a chord over an arc of up to about 110 degrees), if the chord deflection does not allow more.
CHORD_SAGITTA = 0.25
#: Points are compared in chunks of this many point-segment pairs (memory).
CHUNK_PAIRS = 4_000_000


def edge_curves(shape, numbers, deflection):
    """The polylines (k, 3) of the edges ``numbers`` (1-based) of ``shape``, sampled within
    ``SAMPLE_FRACTION * deflection``.

    Raises
    ------
    CadError
        A number outside ``1 .. number of edges``.
    """
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS
    from OCP.TopTools import TopTools_IndexedMapOfShape

    from .marks import sample_edge

    emap = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_EDGE, emap)
    n = emap.Extent()
    out = []
    for k in numbers:  # one per named edge
        if not 1 <= int(k) <= n:
            raise CadError(f"seam Edge{k} is not an edge of the shape: it has Edge1 ... Edge{n}")
        out.append(sample_edge(TopoDS.Edge_s(emap.FindKey(int(k))), SAMPLE_FRACTION * float(deflection)))
    return out


def distance_to_polyline(points, polyline) -> np.ndarray:
    """(p,) float: the distance of each point (p, 3) to a polyline (k, 3) (k >= 1)."""
    points = np.asarray(points, dtype=float)
    a, b = polyline[:-1], polyline[1:]
    if len(a) == 0:
        return np.linalg.norm(points - polyline[0], axis=1)
    d = b - a
    dd = np.maximum(np.einsum("sk,sk->s", d, d), np.finfo(float).tiny)
    best = np.full(len(points), np.inf)
    step = max(1, CHUNK_PAIRS // len(a))
    for lo in range(0, len(points), step):  # chunks of points, all segments at once
        p = points[lo:lo + step]
        t = np.clip(np.einsum("psk,sk->ps", p[:, None, :] - a[None], d) / dd, 0.0, 1.0)
        q = a[None] + t[..., None] * d[None]
        best[lo:lo + step] = np.linalg.norm(p[:, None, :] - q, axis=2).min(axis=1)
    return best


def mesh_edges(triangles, quads) -> np.ndarray:
    """(e, 2) int: the distinct edges of the elements, each as (low id, high id)."""
    sides = [np.stack([el, np.roll(el, -1, axis=1)], axis=2).reshape(-1, 2) for el in (triangles, quads) if len(el)]
    return unique_edges(np.concatenate(sides)) if sides else np.zeros((0, 2), dtype=np.int64)


def brep_edge_chains(shape, numbers, vertices, triangles, quads, deflection, diagonal):
    """The mesh edges lying on each named B-rep edge.

    Parameters
    ----------
    shape : TopoDS_Shape
        The shape whose edge map numbers the edges (the whole part, as FreeCAD's ``EdgeN``).
    numbers : list of int
        1-based edge numbers.
    vertices, triangles, quads : the welded tessellation of the selected faces.
    deflection : float
        The tessellation's chord deflection (mm).
    diagonal : float
        The selection's diagonal (mm): the floor of the distance tolerance.

    Returns
    -------
    list of (c_i, 2) int
        Per named edge, its mesh edges (vertex pairs).

    Raises
    ------
    CadError
        A named edge is not on the selected faces (no mesh edge lies on it).
    """
    edges = mesh_edges(triangles, quads)
    used = np.unique(edges)
    near = SAMPLE_FRACTION * float(deflection) + 1e-9 * float(diagonal)
    out = []
    for k, curve in zip(numbers, edge_curves(shape, numbers, deflection)):  # one per named edge
        lo, hi = curve.min(axis=0) - near, curve.max(axis=0) + near
        cand = used[np.all((vertices[used] >= lo) & (vertices[used] <= hi), axis=1)]
        on = np.zeros(len(vertices), dtype=bool)
        on[cand[distance_to_polyline(vertices[cand], curve) <= near]] = True
        both = edges[on[edges[:, 0]] & on[edges[:, 1]]]
        mid = 0.5 * (vertices[both[:, 0]] + vertices[both[:, 1]])
        # a chord along the curve is within its sagitta of it: the chord deflection, or (gmsh,
        # sized by length) a quarter of its length; a chord across the curve's ends is not
        sag = np.maximum(float(deflection), CHORD_SAGITTA * np.linalg.norm(vertices[both[:, 0]] - vertices[both[:, 1]], axis=1))
        chain = both[distance_to_polyline(mid, curve) <= sag + near] if len(both) else both
        if len(chain) == 0:
            raise CadError(f"seam Edge{k} is not an edge of the selected faces: name an edge on them "
                           "(or select the faces it bounds)")
        out.append(chain)
    return out
