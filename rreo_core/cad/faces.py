"""What each face is: surface kind, Gaussian curvature, the seam decision, and the face table of ``rreo faces``."""

from __future__ import annotations

import numpy as np

from .seams import DOUBLY_CURVED_KA, cut_seams_of_face, needs_curvature
from .shapes import face_map, get_faces, require_ocp

#: UV sample grid per direction for the Gaussian curvature test.
CURVATURE_SAMPLES = 7
#: Resolution passed to the local-properties evaluator, in mm.
CURVATURE_RESOLUTION_MM = 1.0e-6

_SURFACE_NAMES = {
    "GeomAbs_Plane": "plane",
    "GeomAbs_Cylinder": "cylinder",
    "GeomAbs_Cone": "cone",
    "GeomAbs_Sphere": "sphere",
    "GeomAbs_Torus": "torus",
    "GeomAbs_BezierSurface": "bezier",
    "GeomAbs_BSplineSurface": "bspline",
    "GeomAbs_SurfaceOfRevolution": "revolution",
    "GeomAbs_SurfaceOfExtrusion": "extrusion",
    "GeomAbs_OffsetSurface": "offset",
    "GeomAbs_OtherSurface": "other",
}
#: Surface types whose Gaussian curvature is zero (or nonzero) by construction.
_DEVELOPABLE = {"plane", "cylinder", "cone"}
_DOUBLY = {"sphere", "torus"}


def max_gaussian_curvature(face, samples: int = CURVATURE_SAMPLES) -> float:
    """Largest |K| (1/mm^2) sampled on a ``samples x samples`` grid inside the face's UV box.

    The grid is shrunk by half a cell so it avoids poles and seams, where the curvature
    evaluator is undefined.
    """
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepLProp import BRepLProp_SLProps
    from OCP.BRepTools import BRepTools

    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    s = (np.arange(samples) + 0.5) / samples
    us, vs = u0 + (u1 - u0) * s, v0 + (v1 - v0) * s
    props = BRepLProp_SLProps(BRepAdaptor_Surface(face), 2, CURVATURE_RESOLUTION_MM)
    kmax = 0.0
    for u in us:  # samples^2 = 49 evaluations per face
        for v in vs:
            props.SetParameters(float(u), float(v))
            if props.IsCurvatureDefined():
                kmax = max(kmax, abs(props.GaussianCurvature()))
    return kmax


def list_faces(shape, faces=None):
    """One row per face of ``shape``, numbered like FreeCAD's ``FaceN``.

    Parameters
    ----------
    shape : TopoDS_Shape
    faces : iterable of int, optional
        1-based numbers of the faces to list (default all).

    Returns
    -------
    list of dict
        ``number`` (1-based), ``type`` (plane, cylinder, cone, sphere, torus, bspline, ...),
        ``area`` (mm^2), ``max_gaussian_curvature`` (1/mm^2), ``doubly_curved`` (bool),
        ``holes`` (wires - 1), ``adjacent`` (numbers of faces sharing an edge), ``reversed``.

    Examples
    --------
    >>> import cadquery as cq                                      # doctest: +SKIP
    >>> [r["type"] for r in list_faces(cq.Solid.makeBox(1, 2, 3).wrapped)][:2]  # doctest: +SKIP
    ['plane', 'plane']
    """
    require_ocp()
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_REVERSED, TopAbs_WIRE
    from OCP.TopExp import TopExp, TopExp_Explorer
    from OCP.TopoDS import TopoDS
    from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape

    numbers, _ = get_faces(shape, faces)
    fmap = face_map(shape)
    anc = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, anc)
    rows = []
    for k in numbers:  # one iteration per face
        face = TopoDS.Face_s(fmap.FindKey(k))
        name = surface_kind(face)
        # BRepGProp's default Gauss integration: its adaptive mode (with an epsilon) is
        # unstable on trimmed faces (race-car nose face 12: 74 628 / 76 558 / 75 945 mm^2 for
        # eps 1e-2 / 1e-4 / 1e-6, the mesh converges to 76 057, the default gives 76 061);
        # the default is off by -0.09 % on the Machina flange skins, which the table accepts
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(face, props)
        area = float(props.Mass())
        if name in _DEVELOPABLE:
            kmax = 0.0
        else:
            kmax = max_gaussian_curvature(face)
        doubly = name in _DOUBLY or kmax * area > DOUBLY_CURVED_KA
        wires = 0
        exp = TopExp_Explorer(face, TopAbs_WIRE)
        while exp.More():
            wires += 1
            exp.Next()
        adjacent = set()
        exp = TopExp_Explorer(face, TopAbs_EDGE)
        while exp.More():  # one iteration per edge
            idx = anc.FindIndex(exp.Current())
            exp.Next()
            if idx == 0:
                continue
            for other in anc.FindFromIndex(idx):
                j = fmap.FindIndex(other)
                if j and j != k:
                    adjacent.add(j)
        rows.append(
            {
                "number": k,
                "type": name,
                "area": area,
                "max_gaussian_curvature": kmax,
                "doubly_curved": bool(doubly),
                "holes": max(wires - 1, 0),
                "adjacent": sorted(adjacent),
                "reversed": face.Orientation() == TopAbs_REVERSED,
            }
        )
    return rows


def format_face_table(rows) -> str:
    """A plain-text table of :func:`list_faces` rows (for ``rreo faces part.step``).

    Examples
    --------
    >>> print(format_face_table([{"number": 1, "type": "plane", "area": 2.0,
    ...     "doubly_curved": False, "holes": 0, "adjacent": [2, 3]}]))
    face  type       area mm^2  doubly curved  holes  adjacent faces
       1  plane          2.000  no                 0  2,3
    """
    head = f"{'face':>4}  {'type':<10} {'area mm^2':>10}  {'doubly curved':<13}  {'holes':>5}  adjacent faces"
    lines = [head]
    for r in rows:
        adj = ",".join(str(a) for a in r["adjacent"]) or "-"
        lines.append(
            f"{r['number']:>4}  {r['type']:<10} {r['area']:>10.3f}  "
            f"{'yes' if r['doubly_curved'] else 'no':<13}  {r['holes']:>5}  {adj}"
        )
    return "\n".join(lines)


def surface_kind(face) -> str:
    """Surface kind of a TopoDS_Face: plane, cylinder, cone, sphere, torus, bspline, ..."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface

    gtype = BRepAdaptor_Surface(face).GetType()
    return _SURFACE_NAMES.get(getattr(gtype, "name", str(gtype)).split(".")[-1], "other")


def seam_cut_faces(faces):
    """The ``seams="auto"`` decision for each face (:func:`rreo_core.cad.seams.cut_seams_of_face`).

    Parameters
    ----------
    faces : list of TopoDS_Face

    Returns
    -------
    (f,) bool
        True where the face's seams are to be cut.
    """
    require_ocp()
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    out = np.zeros(len(faces), dtype=bool)
    for i, face in enumerate(faces):  # one iteration per face
        kind = surface_kind(face)
        ka = None
        if needs_curvature(kind):
            props = GProp_GProps()
            BRepGProp.SurfaceProperties_s(face, props)
            ka = max_gaussian_curvature(face) * float(props.Mass())
        out[i] = cut_seams_of_face(kind, ka)
    return out


# ---------------------------------------------------------------------------------- places
#: Distance (mm) within which a mesh position lies on a face or an edge of the B-rep: the
#: tessellation's chords stay within the linear deflection of their faces, so a few times the
#: default deflection is enough, and far below the size of a face.
PLACE_TOLERANCE_MM = 0.5


def places_on_shape(shape, points, faces=None, tolerance=PLACE_TOLERANCE_MM):
    """The faces and edges of ``shape`` (FreeCAD's ``FaceN`` / ``EdgeN`` numbers) at each point.

    Parameters
    ----------
    shape : TopoDS_Shape
    points : (k, 3) float
        Positions in mm (e.g. ``MeshError.points`` of a tessellation of ``shape``).
    faces : iterable of int, optional
        1-based numbers of the faces to consider (default all): those that were meshed.
    tolerance : float
        Largest distance (mm) from a point to a face or an edge named for it.

    Returns
    -------
    list of (list of int, list of int)
        Per point, the face numbers and the edge numbers within ``tolerance``.
    """
    require_ocp()
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    from OCP.gp import gp_Pnt
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp, TopExp_Explorer
    from OCP.TopTools import TopTools_IndexedMapOfShape

    numbers, fcs = get_faces(shape, faces)
    emap = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_EDGE, emap)

    def near(a, b):
        d = BRepExtrema_DistShapeShape(a, b)
        return d.IsDone() and d.Value() <= tolerance

    out = []
    for p in np.asarray(points, dtype=float).reshape(-1, 3):  # a few places of one error
        vx = BRepBuilderAPI_MakeVertex(gp_Pnt(*map(float, p))).Vertex()
        on = [(k, f) for k, f in zip(numbers, fcs) if near(vx, f)]  # one per selected face
        edges = set()
        for _, f in on:
            exp = TopExp_Explorer(f, TopAbs_EDGE)
            while exp.More():  # the edges of the faces at the point
                if near(vx, exp.Current()):
                    edges.add(emap.FindIndex(exp.Current()))
                exp.Next()
        out.append(([k for k, _ in on], sorted(edges)))
    return out


#: How a command-line or CadQuery user develops fewer faces at once.
FEWER_FACES_CLI = "--faces"


def in_cad_terms(exc, shape, faces=None):
    """A :class:`~rreo_core.errors.CadError` that says a mesh topology error of a tessellation of
    ``shape`` in its faces and edges (FreeCAD's numbering) and a 3D position, or None when the
    error has no position or nothing of the shape is there.

    Parameters
    ----------
    exc : MeshError
        With ``points`` (see :meth:`rreo_core.mesh.SurfaceMesh.check_topology`).
    shape, faces
        The CAD part and the face numbers that were meshed.
    """

    def names_at(point):
        fs, es = places_on_shape(shape, [point], faces)[0]
        return [f"Face{k}" for k in fs], [f"Edge{k}" for k in es]

    return topology_in_cad_terms(exc, names_at)


def topology_in_cad_terms(exc, names_at, fewer_faces=FEWER_FACES_CLI):
    """The topology error ``exc`` said in faces, edges and a 3D position, for any CAD front end.

    Parameters
    ----------
    exc : MeshError
        With ``points`` (see :meth:`rreo_core.mesh.SurfaceMesh.check_topology`).
    names_at : callable
        ``names_at(point (3,) float) -> (face names, edge names)`` of the CAD part at a position
        (``["Face11", "Face12"], ["Edge60"]``), e.g. from :func:`places_on_shape`.
    fewer_faces : str
        How the user develops fewer faces at once, said in parentheses (``"--faces"``).

    Returns
    -------
    CadError or None
        None when the error has no position or no selected face is there.
    """
    from ..errors import CadError, NonManifoldError, OrientationError

    pts = getattr(exc, "points", None)
    if pts is None or len(pts) == 0:
        return None
    fs, es = names_at(np.asarray(pts[0], dtype=float))
    if not fs:
        return None
    faces, edges = ", ".join(fs), ", ".join(es)
    at = "at (" + ", ".join(f"{c:.4g}" for c in np.asarray(pts[0], dtype=float)) + ") mm"
    where = f"{edges} {at}" if es else at
    others = f" ({len(pts) - 1} more such places)" if len(pts) > 1 else ""
    if isinstance(exc, NonManifoldError) and "non-manifold edge" in str(exc):
        text = (f"{faces} all meet at {where}{others}: a blank can only be made of faces "
                f"joined two at a time; flatten fewer faces at once ({fewer_faces}), e.g. leave out the ribs or walls "
                "that stand on the others")
    elif isinstance(exc, NonManifoldError):
        text = (f"{faces} touch only at {where}{others}: flatten them separately ({fewer_faces})")
    elif isinstance(exc, OrientationError):
        text = (f"{faces} meet at {where}{others} with opposite orientations (a fold back onto "
                f"itself): flatten them separately ({fewer_faces})")
    else:
        text = f"{exc} ({faces}, {where})"
    return CadError(text)
