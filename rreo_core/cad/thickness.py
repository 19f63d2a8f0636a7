"""Sheet thickness of CAD faces: the exact normals, the thickness of the solid, the neutral surface.

The tessellation nodes of the selected faces lie on the exact surfaces; each is moved along
the exact normal of its face (``GeomLProp_SLProps`` at the node's parameters, turned with the
face's orientation) by the offsets of :func:`rreo_core.thickness.neutral_surface`: ``K t``
where the face is the concave side of a bend, ``(1 - K) t`` where it is the convex side.
For faces of a solid the material is the solid's interior, behind the faces' outward
normals, so a face selection says by itself which side of the sheet it is (``side="auto"``);
faces of a shell need ``side``.  ``thickness="auto"`` casts rays from the interior nodes of
the selected faces into the solid along the inward normal and takes the distance to the
first face hit (the opposite side of the sheet); it must be the same everywhere within
:data:`THICKNESS_UNIFORMITY`.

OCP evaluates one point per call, so this module walks the nodes in Python at the OCC API
boundary, as :mod:`.occmesh` does; the offset itself is vectorised.
"""

from __future__ import annotations

import numpy as np

from ..errors import ThicknessError
from ..mesh import SurfaceMesh
from ..thickness import neutral_surface, vertex_normals

#: Largest spread (max - min) / median of the measured thicknesses of ``thickness="auto"``:
#: a sheet modelled as a solid has one thickness; 1 % covers the tolerances of an exported
#: model and refuses a part with a machined step or a tapered wall.
THICKNESS_UNIFORMITY = 0.01
#: Rays cast per selected face for ``thickness="auto"`` (from element centres, evenly chosen).
THICKNESS_RAYS_PER_FACE = 24
#: Hits closer than this fraction of the part's diagonal are the start face itself.
RAY_START_REL = 1e-7
#: A ray has reached the other side of the sheet when the face it leaves through faces the
#: ray within this cosine (about 25 degrees); a ray that leaves through a rim face (a cut
#: edge not square to the sheet) measures nothing.
OPPOSITE_COS = 0.9
#: Share of the rays that must reach the other side.
OPPOSITE_HITS = 0.5


def _opposite_distance(intersector, p, d, eps, diagonal):
    """Distance along the ray ``p + w d`` to the first face it leaves through, if that is the
    sheet's other side (its outward normal within :data:`OPPOSITE_COS` of ``d``), else NaN."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepLProp import BRepLProp_SLProps
    from OCP.gp import gp_Dir, gp_Lin, gp_Pnt
    from OCP.TopAbs import TopAbs_REVERSED

    intersector.Perform(gp_Lin(gp_Pnt(*p), gp_Dir(*d)), eps, 10.0 * diagonal)
    if not intersector.IsDone():
        return np.nan
    w = [(intersector.WParameter(i), i) for i in range(1, intersector.NbPnt() + 1)]
    w = [x for x in w if x[0] > eps]
    if not w:
        return np.nan
    dist, i = min(w)
    face = intersector.Face(i)
    props = BRepLProp_SLProps(BRepAdaptor_Surface(face), intersector.UParameter(i), intersector.VParameter(i), 1, 1e-7)
    if not props.IsNormalDefined():
        return np.nan
    n = np.array(props.Normal().Coord()) * (-1.0 if face.Orientation() == TopAbs_REVERSED else 1.0)
    return dist if float(n @ np.asarray(d)) >= OPPOSITE_COS else np.nan


def solids_of(shape, faces):
    """The solid each face belongs to (TopoDS_Solid), or None for faces of no solid."""
    from OCP.TopAbs import TopAbs_FACE, TopAbs_SOLID
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS
    from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape

    m = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_FACE, TopAbs_SOLID, m)
    out = []
    for f in faces:  # one per selected face
        lst = m.FindFromKey(f) if m.Contains(f) else None
        out.append(TopoDS.Solid_s(lst.First()) if lst is not None and lst.Size() > 0 else None)
    return out


def _face_vertices(blocks, block_faces, n_faces):
    """Vertex ids used by each face."""
    ids = [[] for _ in range(n_faces)]
    for el, fa in zip(blocks, block_faces):
        if len(el) == 0:
            continue
        order = np.argsort(fa, kind="stable")
        cuts = np.searchsorted(fa[order], np.arange(n_faces + 1))
        for f in range(n_faces):  # one per face
            ids[f].append(el[order[cuts[f]:cuts[f + 1]]].ravel())
    return [np.unique(np.concatenate(x)) if x else np.zeros(0, dtype=np.int64) for x in ids]


def _on_face(face, points, tol=1e-7):
    """The points projected on the face's surface, its outward unit normals there, and where defined.

    Outward means along the face's orientation (out of the material for faces of a solid).
    """
    from OCP.BRep import BRep_Tool
    from OCP.GeomLProp import GeomLProp_SLProps
    from OCP.gp import gp_Pnt
    from OCP.ShapeAnalysis import ShapeAnalysis_Surface
    from OCP.TopAbs import TopAbs_REVERSED

    surf = BRep_Tool.Surface_s(face)
    sas = ShapeAnalysis_Surface(surf)
    props = GeomLProp_SLProps(surf, 1, tol)
    sign = -1.0 if face.Orientation() == TopAbs_REVERSED else 1.0
    on = np.zeros((len(points), 3))
    nrm = np.zeros((len(points), 3))
    for r, p in enumerate(np.asarray(points, dtype=float).tolist()):  # one per point (OCC API boundary)
        uv = sas.ValueOfUV(gp_Pnt(*p), tol)
        props.SetParameters(uv.X(), uv.Y())
        on[r] = props.Value().Coord()
        if props.IsNormalDefined():
            nrm[r] = props.Normal().Coord()
    return on, sign * nrm, np.linalg.norm(nrm, axis=1) > 0


def exact_normals(faces, vertices, face_vertices):
    """(n, 3) outward unit normals of the exact faces at the vertices, and (n,) bool where defined.

    A vertex shared by several faces gets the mean of their normals (equal across tangent
    edges); a pole where the surface has no normal stays undefined.
    """
    acc = np.zeros_like(vertices)
    for face, ids in zip(faces, face_vertices):  # one per selected face
        acc[ids] += _on_face(face, vertices[ids])[1]
    n = np.linalg.norm(acc, axis=1)
    ok = n > 0.5  # one normal, or the mean of nearly equal ones
    return np.divide(acc, n[:, None], out=np.zeros_like(acc), where=n[:, None] > 0), ok


def measure_thickness(solids, faces, vertices, blocks, block_faces, diagonal):
    """The thickness of the solid under the selected faces (mm), and its (min, max).

    Rays start at element centres projected on the exact faces (tessellations of planes
    and cylinders have no interior nodes) and run along the inward normal; the first face
    hit is the other side of the sheet if it faces the ray (:data:`OPPOSITE_COS`), else the
    ray left through a rim and is not counted.

    Raises
    ------
    ThicknessError
        No solid, fewer than :data:`OPPOSITE_HITS` of the rays reach the opposite side, or a
        spread above :data:`THICKNESS_UNIFORMITY`.
    """
    from OCP.IntCurvesFace import IntCurvesFace_ShapeIntersector

    if any(s is None for s in solids):
        raise ThicknessError("thickness='auto' measures the solid the faces belong to, and the selected faces "
                             "belong to no solid (a shell or loose faces): give the thickness in mm")
    eps = RAY_START_REL * diagonal
    found = []
    inters = []  # (solid, its intersector)
    for f, solid in enumerate(solids):  # one per selected face
        centres = np.concatenate([vertices[el[fa == f]].mean(axis=1) for el, fa in zip(blocks, block_faces)
                                  if np.any(fa == f)])
        pick = np.unique(np.linspace(0, len(centres) - 1, THICKNESS_RAYS_PER_FACE).round().astype(int))
        points, normals, ok = _on_face(faces[f], centres[pick])
        it = next((i for s, i in inters if s.IsSame(solid)), None)
        if it is None:
            it = IntCurvesFace_ShapeIntersector()
            it.Load(solid, 1e-7)
            inters.append((solid, it))
        for p, d in zip(points[ok].tolist(), (-normals[ok]).tolist()):  # one per ray (OCC API boundary)
            found.append(_opposite_distance(it, p, d, eps, diagonal))
    found = np.array(found)
    hit = found[np.isfinite(found)]
    if len(hit) < OPPOSITE_HITS * max(len(found), 1):
        raise ThicknessError("thickness='auto': the rays into the solid from the selected faces do not reach an "
                             "opposite face (the faces are not one side of a sheet?): give the thickness in mm")
    found = hit
    t = float(np.median(found))
    lo, hi = float(found.min()), float(found.max())
    if hi - lo > THICKNESS_UNIFORMITY * t:
        raise ThicknessError(f"thickness='auto': the solid is not of one thickness under the selected faces "
                             f"({lo:.4g} to {hi:.4g} mm, more than {100 * THICKNESS_UNIFORMITY:g} % apart): select "
                             "the faces of one sheet, or give the thickness in mm")
    return t, (lo, hi)


def neutral_cad_vertices(shape, faces, vertices, blocks, block_faces, *, thickness, k_factor, side, diagonal):
    """The tessellation's vertices moved to the sheet's neutral surface (the CAD path).

    Parameters
    ----------
    shape : TopoDS_Shape
        The part the faces were selected from (finds their solid).
    faces : list of TopoDS_Face
    vertices : (n, 3) float
        Welded tessellation nodes (on the exact faces).
    blocks, block_faces : list of (m, k) int and list of (m,) int
        Triangles and quads with the index into ``faces`` of each element.
    thickness : float or "auto"
    k_factor : float
    side : {"auto", "inner", "outer", "neutral"}
        "auto": faces of a solid offset into it; refused for faces of no solid.
    diagonal : float
        The selection's diagonal (mm), the scale of the ray tolerances.

    Returns
    -------
    vertices : (n, 3) float
    record : dict
        As :func:`rreo_core.thickness.neutral_surface`, plus ``thickness_given`` ("auto" or
        the number), ``thickness_range`` (min, max of the measurement), ``faces_of_solid``
        and ``normals`` ("exact").
    """
    solids = solids_of(shape, faces)
    in_solid = all(s is not None for s in solids)
    if side == "auto" and not in_solid:
        raise ThicknessError("the selected faces belong to no solid, so they do not say which side of the sheet "
                             "they are: give side='inner', 'outer' or 'neutral' (--side)")
    face_vertices = _face_vertices(blocks, block_faces, len(faces))
    normals, defined = exact_normals(faces, vertices, face_vertices)
    whole = SurfaceMesh(vertices, blocks[0], blocks[1])
    # without the collapsed elements at poles (mesh_faces drops them later): they have no normal
    mesh = SurfaceMesh(vertices, *[b[a > 0] for b, a in zip(blocks, whole.element_areas())])
    fallback = vertex_normals(mesh)
    normals = np.where(defined[:, None], normals, _aligned(fallback, normals, defined, mesh))
    record = {"thickness_given": thickness}
    if thickness == "auto":
        thickness, rng = measure_thickness(solids, faces, vertices, blocks, block_faces, diagonal)
        record["thickness_range"] = list(rng)
    material = -1.0 if side == "auto" else None
    out, info = neutral_surface(mesh, thickness, k_factor, "inner" if side == "auto" else side, normals=normals,
                                material=material)
    info["side"] = side
    info.update(record, faces_of_solid=bool(in_solid), normals="exact")
    return out, info


def _aligned(mesh_normals, exact, defined, mesh):
    """Mesh normals turned to agree with the exact (outward) normals of the same mesh."""
    used = defined & mesh.used_vertices
    s = np.sign(np.sum(np.einsum("ij,ij->i", mesh_normals[used], exact[used]))) if used.any() else 1.0
    return mesh_normals * (s or 1.0)
