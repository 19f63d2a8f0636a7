"""The B-rep side of marks: bend lines, feature edges, hole centres and the user's curves of a CAD part.

What :func:`rreo_core.cad.cadquery.flatten_faces` (``marks=``) and ``rreo flatten --marks``
carry onto a blank from the selected faces of a shape:

* ``"auto"``: every edge shared by two selected faces is a **bend** line (the tangent lines
  between a flange and its bend, or a sharp fold), unless both faces lie on one plane (a
  split line, kind **edge**, as are the edges embedded inside a face); every inner wire of
  a selected face made of circles of one centre and radius is a round hole, whose centre is
  a **point** (the area centroid of its developed rim: the centre of the flat hole, where a
  punch or a drill goes);
* user marks: ``cq.Edge`` / ``cq.Wire`` / ``cq.Vertex`` / any OCP shape (its wires, free
  edges and free vertices), ``(x, y, z)`` points, ``(n, 3)`` arrays read as polylines.

Curves are sampled with OCC's ``GCPnts_QuasiUniformDeflection`` at the tessellation's chord
deflection and mapped by :class:`rreo_core.marks.SurfaceMap`.  :func:`project_to_faces` puts
points mapped back from the flat onto the exact surface (``BRepExtrema_DistShapeShape``).
OCP is imported inside the functions.
"""

from __future__ import annotations

import numpy as np

from ..errors import MarkError
from ..marks import SurfaceMap
from .shapes import get_faces, make_compound

#: Relative tolerance under which two circles of a hole's rim have one centre and radius.
HOLE_CIRCLE_RTOL = 1e-6
#: Two planes within this angle (rad) and offset (mm) are one plane (a split line, not a bend).
COPLANAR_ANGLE = 1e-9
COPLANAR_OFFSET_MM = 1e-6


def sample_edge(edge, deflection):
    """(k, 3) points along an OCP edge within ``deflection`` (mm), in the edge's orientation."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.GCPnts import GCPnts_QuasiUniformDeflection
    from OCP.TopAbs import TopAbs_REVERSED

    if BRep_Tool.Degenerated_s(edge):
        return np.zeros((0, 3))
    curve = BRepAdaptor_Curve(edge)
    disc = GCPnts_QuasiUniformDeflection(curve, float(deflection))
    if not disc.IsDone() or disc.NbPoints() < 2:
        raise MarkError("an edge of the marks could not be sampled (a degenerate curve?)")
    pts = np.array([[*disc.Value(i).Coord()] for i in range(1, disc.NbPoints() + 1)])  # OCC's own points
    return pts[::-1] if edge.Orientation() == TopAbs_REVERSED else pts


def _chain(parts):
    """Polylines joined end to end, the repeated joints dropped."""
    P = np.vstack([p for p in parts if len(p)])
    keep = np.concatenate([[True], np.linalg.norm(np.diff(P, axis=0), axis=1) > 1e-12])
    return P[keep]


def wire_polyline(wire, deflection):
    """``(points (k, 3), closed)`` of an OCP wire, its edges in order."""
    from OCP.BRepTools import BRepTools_WireExplorer

    parts = []
    exp = BRepTools_WireExplorer(wire)
    while exp.More():  # one per edge of the wire
        parts.append(sample_edge(exp.Current(), deflection))
        exp.Next()
    if not parts:
        return np.zeros((0, 3)), False
    P = _chain(parts)
    closed = len(P) > 2 and np.linalg.norm(P[0] - P[-1]) <= 1e-7 * max(1.0, float(np.ptp(P, axis=0).max()))
    return (P[:-1], True) if closed else (P, False)


def shape_polylines(shape, deflection):
    """``[(points (k, 3), closed)]`` of an OCP shape: its wires, free edges and free vertices."""
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_VERTEX, TopAbs_WIRE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    out = []
    exp = TopExp_Explorer(shape, TopAbs_WIRE)
    while exp.More():  # one per wire
        P, closed = wire_polyline(TopoDS.Wire_s(exp.Current()), deflection)
        if len(P):
            out.append((P, closed))
        exp.Next()
    exp = TopExp_Explorer(shape, TopAbs_EDGE, TopAbs_WIRE)
    while exp.More():  # one per edge outside every wire
        P = sample_edge(TopoDS.Edge_s(exp.Current()), deflection)
        if len(P):
            out.append((P, False))
        exp.Next()
    exp = TopExp_Explorer(shape, TopAbs_VERTEX, TopAbs_EDGE)
    while exp.More():  # one per vertex outside every edge
        p = BRep_Tool.Pnt_s(TopoDS.Vertex_s(exp.Current()))
        out.append((np.array([[p.X(), p.Y(), p.Z()]]), False))
        exp.Next()
    return out


def item_polylines(items, deflection):
    """``[(source, points (k, 3), closed)]`` of the user's marks (see the module docstring)."""
    try:
        from OCP.TopoDS import TopoDS_Shape
    except ImportError:  # pragma: no cover - the CAD path has OCP
        TopoDS_Shape = ()
    if isinstance(items, (str, bytes)) or not hasattr(items, "__iter__") or hasattr(items, "wrapped"):
        items = [items]
    out = []
    for i, it in enumerate(items):  # one per user mark
        src = f"marks[{i}]"
        if isinstance(it, str) and it == "auto":
            continue  # the automatic marks: cad_marks
        shape = getattr(it, "wrapped", it)
        if isinstance(shape, TopoDS_Shape):
            polys = shape_polylines(shape, deflection)
            if not polys:
                raise MarkError(f"{src}: the shape holds no edge and no vertex to mark")
            out += [(src, P, closed) for P, closed in polys]
            continue
        if hasattr(it, "toTuple") and not isinstance(it, np.ndarray):  # a cq.Vector
            it = it.toTuple()
        try:
            P = np.asarray(it, dtype=float)
        except (TypeError, ValueError):
            raise MarkError(f"{src}: a mark is a cq.Edge / Wire / Vertex, an OCP shape, an (x, y, z) point or "
                            f"an (n, 3) array, got {type(it).__name__}") from None
        out.append((src, P, False))
    return out


def _edge_map(topo):
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp
    from OCP.TopTools import TopTools_IndexedMapOfShape

    emap = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(topo, TopAbs_EDGE, emap)
    return emap


def _one_plane(f1, f2) -> bool:
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_Plane

    s1, s2 = BRepAdaptor_Surface(f1), BRepAdaptor_Surface(f2)
    if s1.GetType() != GeomAbs_Plane or s2.GetType() != GeomAbs_Plane:
        return False
    p1, p2 = s1.Plane(), s2.Plane()
    return bool(p1.Axis().IsParallel(p2.Axis(), COPLANAR_ANGLE) and p1.Distance(p2.Location()) <= COPLANAR_OFFSET_MM)


def _circle_of_wire(wire):
    """True when every edge of the wire is a circle of one centre and radius."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.GeomAbs import GeomAbs_Circle
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    circles = []
    exp = TopExp_Explorer(wire, TopAbs_EDGE)
    while exp.More():  # one per edge of the wire
        c = BRepAdaptor_Curve(TopoDS.Edge_s(exp.Current()))
        if c.GetType() != GeomAbs_Circle:
            return False
        ci = c.Circle()
        circles.append([*ci.Location().Coord(), ci.Radius()])
        exp.Next()
    if not circles:
        return False
    c = np.array(circles)
    return bool(np.abs(c - c[0]).max() <= HOLE_CIRCLE_RTOL * max(1.0, c[0, 3]))


def auto_polylines(topo, numbers, deflection):
    """``[(kind, source, points (k, 3), closed)]`` of the automatic marks of the selected faces.

    Kinds: ``"bend"`` (an edge shared by two selected faces not on one plane), ``"edge"``
    (shared by two faces of one plane, or embedded in a face), ``"hole"`` (the rim of a round
    hole: its centre becomes a point mark).  Sources use FreeCAD's numbering (``EdgeN``, ``FaceN``).
    """
    from OCP.BRep import BRep_Tool
    from OCP.BRepTools import BRepTools
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_INTERNAL, TopAbs_WIRE
    from OCP.TopExp import TopExp, TopExp_Explorer
    from OCP.TopoDS import TopoDS
    from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape

    numbers, faces = get_faces(topo, numbers)
    comp = make_compound(faces)
    anc = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(comp, TopAbs_EDGE, TopAbs_FACE, anc)
    emap = _edge_map(topo)

    def number_of(face):
        return next(n for n, f in zip(numbers, faces) if f.IsSame(face))

    out = []
    for k in range(1, anc.Extent() + 1):  # one per distinct edge of the selected faces
        edge = TopoDS.Edge_s(anc.FindKey(k))
        owners = []
        for f in anc.FindFromIndex(k):
            if not any(f.IsSame(g) for g in owners):
                owners.append(f)
        name = f"edge {emap.FindIndex(edge)}"
        if len(owners) == 2:
            if any(BRep_Tool.IsClosed_s(edge, TopoDS.Face_s(f)) for f in owners):
                continue
            kind = "edge" if _one_plane(TopoDS.Face_s(owners[0]), TopoDS.Face_s(owners[1])) else "bend"
            nos = sorted(number_of(f) for f in owners)
            src = f"{name} (faces {nos[0]}, {nos[1]})"
        elif len(owners) == 1 and _internal_in(edge, owners[0], TopAbs_INTERNAL):
            kind, src = "edge", f"{name} (inside face {number_of(owners[0])})"
        else:
            continue  # the outline, or a seam
        P = sample_edge(edge, deflection)
        if len(P) >= 2:
            out.append((kind, src, P, False))
    for n, face in zip(numbers, faces):  # one per selected face: its round holes
        outer = BRepTools.OuterWire_s(face)
        exp = TopExp_Explorer(face, TopAbs_WIRE)
        while exp.More():  # one per wire of the face
            wire = TopoDS.Wire_s(exp.Current())
            exp.Next()
            if wire.IsSame(outer) or not _circle_of_wire(wire) or _shared(wire, anc):
                continue
            P, _ = wire_polyline(wire, deflection)
            if len(P) >= 3:
                out.append(("hole", f"hole of face {n}", P, True))
    return out


def _internal_in(edge, face, internal) -> bool:
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer

    exp = TopExp_Explorer(face, TopAbs_EDGE)
    while exp.More():  # one per edge of the face
        if exp.Current().IsSame(edge) and exp.Current().Orientation() == internal:
            return True
        exp.Next()
    return False


def _shared(wire, anc) -> bool:
    """True when an edge of the wire belongs to two selected faces (it is not a hole of the blank)."""
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer

    exp = TopExp_Explorer(wire, TopAbs_EDGE)
    while exp.More():  # one per edge of the wire
        owners = []
        for f in anc.FindFromIndex(anc.FindIndex(exp.Current())):
            if not any(f.IsSame(g) for g in owners):
                owners.append(f)
        if len(owners) > 1:
            return True
        exp.Next()
    return False


def cad_marks(blank, topo, numbers, marks="auto", *, deflection, tolerance=None):
    """The marks of a blank developed from faces ``numbers`` of ``topo``.

    Parameters
    ----------
    blank : rreo_core.blank.Blank
    topo : TopoDS_Shape
        The part (mm).
    numbers : list of int or None
        The developed faces (1-based; None: all).
    marks : "auto", "none", or a list of marks
        See the module docstring; a list gives only those marks (add ``"auto"`` as an item to
        get the automatic ones too).
    deflection : float
        Chord deflection (mm) of the curves' sampling.
    tolerance : float, optional
        Largest distance (mm) of a user mark from the surface (default ``blank.mark_tolerance()``).

    Returns
    -------
    list of Mark

    Raises
    ------
    MarkError
        A mark off the surface (named by its index in ``marks`` and its points), or not a mark.
    """
    if isinstance(marks, str) and marks not in ("auto", "none"):
        raise MarkError(f"marks must be 'auto', 'none' or a list of curves and points, got {marks!r}")
    if isinstance(marks, str) and marks == "none":
        return []
    tol = blank.mark_tolerance() if tolerance is None else float(tolerance)
    smap = SurfaceMap.of_blank(blank)
    items = ["auto"] if isinstance(marks, str) else list(marks) if isinstance(marks, (list, tuple)) else [marks]
    auto = any(isinstance(it, str) and it == "auto" for it in items)
    out = []
    if auto:
        for kind, src, P, closed in auto_polylines(topo, numbers, deflection):  # one per automatic mark
            try:
                out += [smap.map_centre(P, src, tol)] if kind == "hole" else smap.map_polyline(P, kind, src, tol)
            except MarkError as exc:  # an automatic mark never fails the blank: it is left out, said
                blank.warnings.append(f"automatic mark left out: {exc}")
    users = any(not (isinstance(it, str) and it == "auto") for it in items)
    return out + (mesh_blank_marks(blank, items, deflection, tol) if users else [])


def project_to_faces(points, faces):
    """(n, 3) closest points of the exact surface ``faces`` (a TopoDS compound) to ``points`` (mm)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    from OCP.gp import gp_Pnt

    P = np.asarray(points, dtype=float).reshape(-1, 3)
    out = np.empty_like(P)
    dist = BRepExtrema_DistShapeShape()
    dist.LoadS2(faces)
    for i, (x, y, z) in enumerate(P.tolist()):  # one OCC projection per point (OCC has no batch call)
        dist.LoadS1(BRepBuilderAPI_MakeVertex(gp_Pnt(x, y, z)).Vertex())
        if not dist.Perform() or dist.NbSolution() == 0:
            raise MarkError(f"point {i} could not be projected onto the faces")
        out[i] = dist.PointOnShape2(1).Coord()
    return out


def attach_marks(blank, topo, info, marks="auto"):
    """Give a blank of faces ``info["faces"]`` of ``topo`` its exact surface and its marks.

    Sets ``blank.surface`` (the compound of the faces, when the blank has that field),
    ``blank.info["surface_deviation"]`` (how far the mesh may lie from the exact surface, mm,
    added to the marks' tolerance) and ``blank.marks`` (:func:`cad_marks`).
    """
    from .defaults import INTERIOR_DEFLECTION_FACTOR

    numbers, faces = get_faces(topo, info.get("faces"))
    if hasattr(blank, "surface"):
        blank.surface = make_compound(faces)
    deflection = float(info["linear_deflection"])
    blank.info["surface_deviation"] = INTERIOR_DEFLECTION_FACTOR * deflection
    blank.marks = cad_marks(blank, topo, numbers, marks, deflection=deflection)
    return blank


def read_marks_file(path):
    """The marks of a STEP/IGES/BREP file of curves and points: ``[shape]`` for :func:`cad_marks`."""
    from .shapes import load_shape

    return [load_shape(path)]


def mesh_blank_marks(blank, items, deflection, tolerance=None):
    """Marks of a blank developed from a mesh file: user items only (a mesh has no B-rep edges)."""
    tol = blank.mark_tolerance() if tolerance is None else float(tolerance)
    smap = SurfaceMap.of_blank(blank)
    out = []
    for src, P, closed in item_polylines(items, deflection):  # one per user polyline
        out += smap.map_polyline(P, "mark", src, tol, closed=closed)
    return out


def faces_projector(path, numbers):
    """``project((n, 3) mm) -> (n, 3)`` onto faces ``numbers`` of the CAD file ``path``."""
    from .shapes import load_shape

    _, faces = get_faces(load_shape(path), numbers)
    comp = make_compound(faces)
    return lambda P: project_to_faces(P, comp)
