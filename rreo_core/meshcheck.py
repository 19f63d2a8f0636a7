"""Can the solver trust this 3D mesh?  Folds, needles and near-zero elements of a tessellation.

A tessellator can fold a face back on itself (neighbouring triangles whose normals point
against each other, seen by OCC's BRepMesh at the ends of B-spline faces) and leave needles
and near-zero triangles at B-spline poles.  No flattening of such a mesh is free of flipped
elements, however developable the surface: :func:`mesh_defects` finds them, so that the CAD
path can re-mesh and the certificate can say "mesh defect" instead of "non-developable".

Everything is vectorised over elements and edges.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .mesh import SurfaceMesh

#: Dihedral angle (degrees) between the normals of two neighbouring elements beyond which the
#: mesh is folded there.  A smooth face meshed with BRepMesh's default angular deflection turns
#: by about 11 degrees between neighbours; a sharp sheet-metal edge between two faces by up to
#: 90 (a flange at right angles).  Beyond 120 degrees the elements almost lie on each other: no
#: sheet is bent like that, a mesher folded it.
FOLD_DIHEDRAL_DEG = 120.0
#: An element is a needle when its smallest height is below this fraction of its longest edge
#: (twice its area over its longest edge squared).
NEEDLE_REL_HEIGHT = 1e-2
#: An element is near-zero when its area is below this fraction of the median element area.
TINY_REL_AREA = 1e-4


@dataclasses.dataclass(frozen=True)
class MeshDefects:
    """What :func:`mesh_defects` found.

    Attributes
    ----------
    folded_edges : (f, 2) int
        Vertex pairs of the interior edges whose dihedral angle exceeds the limit.
    folded : (m,) bool
        Elements on a folded edge (triangles first, then quads).
    needles, tiny : (m,) bool
        Needle elements and near-zero elements (see :data:`NEEDLE_REL_HEIGHT`,
        :data:`TINY_REL_AREA`).
    max_dihedral_deg : float
        The largest dihedral angle between neighbouring elements (0 without interior edges).
    fold_limit_deg : float
        The limit used.
    """

    folded_edges: np.ndarray
    folded: np.ndarray
    needles: np.ndarray
    tiny: np.ndarray
    max_dihedral_deg: float
    fold_limit_deg: float

    @property
    def bad(self) -> np.ndarray:
        """(m,) bool: elements with any defect."""
        return self.folded | self.needles | self.tiny

    @property
    def ok(self) -> bool:
        """No fold, needle or near-zero element."""
        return not self.bad.any()

    def describe(self) -> str:
        """One clause naming what was found ("" when nothing)."""
        parts = []
        if len(self.folded_edges):
            parts.append(f"{len(self.folded_edges)} folded edges (dihedral angle over {self.fold_limit_deg:g} deg, "
                         f"up to {self.max_dihedral_deg:.0f})")
        if self.needles.any():
            parts.append(f"{int(self.needles.sum())} needle elements")
        if self.tiny.any():
            parts.append(f"{int(self.tiny.sum())} near-zero elements")
        return ", ".join(parts)

    def to_dict(self) -> dict:
        """JSON-ready counts."""
        return {"folded_edges": int(len(self.folded_edges)), "needles": int(self.needles.sum()),
                "near_zero": int(self.tiny.sum()), "max_dihedral_deg": float(self.max_dihedral_deg),
                "fold_limit_deg": float(self.fold_limit_deg)}


def element_normals(mesh: SurfaceMesh) -> np.ndarray:
    """(m, 3) float area vectors (normal times area): triangles by the cross product, quads by
    the Newell formula (half the cross product of the diagonals); triangles first."""
    v = mesh.vertices
    t, q = mesh.triangles, mesh.quads
    nt = 0.5 * np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]).reshape(-1, 3)
    nq = 0.5 * np.cross(v[q[:, 2]] - v[q[:, 0]], v[q[:, 3]] - v[q[:, 1]]).reshape(-1, 3)
    return np.concatenate([nt, nq])


def interior_edge_elements(mesh: SurfaceMesh):
    """The two elements on each interior (manifold) edge.

    Returns
    -------
    edges : (e, 2) int
        Vertex pairs of the interior edges.
    a, b : (e,) int
        The element ids on either side.
    """
    edges, he_edge, count = mesh.edge_table
    _, elem, _ = mesh.halfedges
    order = np.argsort(he_edge, kind="stable")
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    two = np.flatnonzero(count == 2)
    return edges[two], elem[order[start[two]]], elem[order[start[two] + 1]]


def dihedral_angles(mesh: SurfaceMesh):
    """Angles (degrees) between the normals of neighbouring elements, 0 for coplanar ones.

    Returns
    -------
    edges : (e, 2) int
    angle : (e,) float
        NaN where an element has no normal (zero area).
    a, b : (e,) int
        The element ids on either side.
    """
    edges, a, b = interior_edge_elements(mesh)
    n = element_normals(mesh)
    ln = np.linalg.norm(n, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = n / ln[:, None]
        c = np.einsum("ij,ij->i", u[a], u[b])
    return edges, np.degrees(np.arccos(np.clip(c, -1.0, 1.0))), a, b


def relative_heights(mesh: SurfaceMesh):
    """(m,) twice the element area over its longest edge squared (1/sqrt(3)*2 for an equilateral
    triangle's 0.87, 0 for a collapsed one), and (m,) element areas; triangles first."""
    v = mesh.vertices
    area = np.linalg.norm(element_normals(mesh), axis=1)
    lmax = np.zeros(mesh.n_elements)
    for _, el, first in mesh.element_blocks():
        k = el.shape[1]
        for i in range(k):  # over the element's corners
            e = np.linalg.norm(v[el[:, (i + 1) % k]] - v[el[:, i]], axis=1)
            np.maximum(lmax[first:first + len(el)], e, out=lmax[first:first + len(el)])
    with np.errstate(invalid="ignore", divide="ignore"):
        h = np.where(lmax > 0, 2.0 * area / lmax**2, 0.0)
    return h, area


def mesh_defects(mesh: SurfaceMesh, *, fold_limit_deg: float = FOLD_DIHEDRAL_DEG,
                 needle_rel_height: float = NEEDLE_REL_HEIGHT, tiny_rel_area: float = TINY_REL_AREA,
                 edge_mask=None) -> MeshDefects:
    """Folds, needles and near-zero elements of a 3D surface mesh.

    Parameters
    ----------
    mesh : SurfaceMesh
    fold_limit_deg : float
        Dihedral angle beyond which an interior edge is folded (:data:`FOLD_DIHEDRAL_DEG`).
    needle_rel_height, tiny_rel_area : float
        See :data:`NEEDLE_REL_HEIGHT` and :data:`TINY_REL_AREA`.
    edge_mask : callable, optional
        ``edge_mask(a, b) -> (e,) bool`` on the element ids either side of each interior edge:
        only those edges are judged for folds (the CAD path passes "both in the same face", so
        that a sharp edge between two faces is never a fold, and judges face interiors at a
        tighter limit).

    Returns
    -------
    MeshDefects

    Examples
    --------
    >>> m = SurfaceMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.1, 0.1, 0.0]], [[0, 1, 2], [1, 0, 3]])
    >>> d = mesh_defects(m)     # the second triangle lies back on the first
    >>> len(d.folded_edges), d.ok
    (1, False)
    """
    edges, ang, a, b = dihedral_angles(mesh)
    judged = np.ones(len(edges), dtype=bool) if edge_mask is None else np.asarray(edge_mask(a, b), dtype=bool)
    fold = judged & (ang > fold_limit_deg)
    folded = np.zeros(mesh.n_elements, dtype=bool)
    folded[a[fold]] = True
    folded[b[fold]] = True
    h, area = relative_heights(mesh)
    needles = h < needle_rel_height
    med = float(np.median(area)) if len(area) else 0.0
    tiny = area < tiny_rel_area * med
    finite = ang[judged & np.isfinite(ang)]
    return MeshDefects(edges[fold], folded, needles & ~tiny, tiny, float(finite.max(initial=0.0)), float(fold_limit_deg))


def closure_ratio(mesh: SurfaceMesh) -> float:
    """|sum of element area vectors| / sum of element areas: 1 for a flat sheet, about 0.5 for a
    hemisphere, near 0 for a tube or a closed band (its normals cancel)."""
    n = element_normals(mesh)
    total = float(np.linalg.norm(n, axis=1).sum())
    return float(np.linalg.norm(n.sum(axis=0)) / total) if total > 0 else 0.0


#: A surface is a tube (a band around an axis: a full cylinder face, a wing's upper and lower
#: skins together) when its :func:`closure_ratio` is below this (an open half cylinder has
#: 2/pi = 0.64, a full turn 0) ...
TUBE_CLOSURE_RATIO = 0.2
#: ... and its two longest boundary loops (the band's ends) are each at least this multiple of
#: the square root of its area: a cylinder of radius r and length 50 r has 0.35, the Stanford
#: bunny (nearly closed, five small holes: no band) 0.48 and 0.30.
TUBE_LOOP_REL = 0.35


def is_tube(mesh: SurfaceMesh) -> bool:
    """True when the mesh is a band around an axis, which no blank represents without a cut
    (:data:`TUBE_CLOSURE_RATIO`, :data:`TUBE_LOOP_REL`)."""
    loops = mesh.boundary_loops()
    if len(loops) < 2 or closure_ratio(mesh) >= TUBE_CLOSURE_RATIO:
        return False
    v = mesh.vertices
    lengths = np.sort([np.linalg.norm(np.roll(v[lp], -1, axis=0) - v[lp], axis=1).sum() for lp in loops])  # per loop
    return bool(lengths[-2] >= TUBE_LOOP_REL * np.sqrt(mesh.area()))
