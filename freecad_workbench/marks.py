"""Marks on a FreeCAD ``FlatBlank``: bend lines, feature edges, hole centres and linked edges/sketches.

The same marks as the headless CAD path (:mod:`rreo_core.cad.marks`), read from FreeCAD's
``Part`` shapes instead of OCP: with ``AutoMarks`` on, every edge shared by two source faces is
a bend line (a split line where both lie on one plane), every round inner wire of a source face
gives its centre as a point; the ``Marks`` links (edges, vertices or whole sketches of the
part) are the user's marks.  They are mapped by :class:`rreo_core.marks.SurfaceMap`, stored on
the engine's blank (so the DXF export writes them on ``BEND`` / ``MARK``) and drawn as
construction geometry in the blank's Sketch: bend lines as construction lines, the other marks
as construction polylines, points as construction points.

:func:`sketch_to_3d` maps a sketch drawn on the flat blank back onto the 3D faces (a trim line
designed in the flat), :func:`map_sketch_back` adds them to the document (the GUI command
``RREO_MapSketchBack`` in :mod:`freecad_workbench.commands`).
"""

from __future__ import annotations

import numpy as np

import FreeCAD as App

from rreo_core.errors import MarkError
from rreo_core.marks import SAMPLE_FRACTION, SurfaceMap, resample

#: Two planes within this angle (rad) and offset (mm) are one plane (a split line, not a bend).
COPLANAR_ANGLE = 1e-9
COPLANAR_OFFSET_MM = 1e-6
#: Relative tolerance under which the circles of a hole's rim have one centre and radius.
HOLE_CIRCLE_RTOL = 1e-6
#: Chord deflection (mm) of a sketch's curves when they are mapped back onto the surface.
MAP_BACK_DEFLECTION_MM = 0.01
#: ... and their sampling step: half this quantile of the flat mesh's edge lengths.
FINE_EDGE_QUANTILE = 0.01


def ensure_properties(obj):
    """Add the ``Marks`` link list and the ``AutoMarks`` switch (new objects and older files)."""
    have = set(obj.PropertiesList)
    if "Marks" not in have:
        # global, like Source: the part's edges may sit inside an App::Part (FreeCAD 1.0's STEP
        # import), which a plain link list from a top-level blank reports as out of scope
        obj.addProperty("App::PropertyLinkSubListGlobal", "Marks", "Marks",
                        "Edges, vertices or sketches of the part carried onto the blank as marks")
    if "AutoMarks" not in have:
        obj.addProperty("App::PropertyBool", "AutoMarks", "Marks",
                        "Bend lines, feature edges and round-hole centres of the source faces")
        obj.AutoMarks = True


def _points(edge, deflection):
    if edge.Degenerated:
        return np.zeros((0, 3))
    return np.array([(p.x, p.y, p.z) for p in edge.discretize(Deflection=float(deflection))])


def _index_in(shape_list, sub):
    return next((i + 1 for i, s in enumerate(shape_list) if s.isSame(sub)), 0)


def _one_plane(f1, f2) -> bool:
    s1, s2 = f1.Surface, f2.Surface
    if getattr(s1, "TypeId", "") != "Part::GeomPlane" or getattr(s2, "TypeId", "") != "Part::GeomPlane":
        return False
    n1, n2 = f1.normalAt(0, 0), f2.normalAt(0, 0)
    offset = abs((f2.Vertexes[0].Point - f1.Vertexes[0].Point).dot(n1))
    return bool(n1.cross(n2).Length <= COPLANAR_ANGLE and offset <= COPLANAR_OFFSET_MM)


def _round(wire) -> bool:
    c = []
    for e in wire.Edges:  # one per edge of the wire
        curve = e.Curve
        if getattr(curve, "TypeId", "") != "Part::GeomCircle":
            return False
        c.append([curve.Center.x, curve.Center.y, curve.Center.z, curve.Radius])
    c = np.array(c)
    return bool(len(c) and np.abs(c - c[0]).max() <= HOLE_CIRCLE_RTOL * max(1.0, c[0, 3]))


def _wire_points(wire, deflection):
    pts = np.array([(p.x, p.y, p.z) for p in wire.discretize(Deflection=float(deflection))])
    return pts[:-1] if len(pts) > 2 and np.linalg.norm(pts[0] - pts[-1]) < 1e-7 else pts


def auto_polylines(links, deflection):
    """``[(kind, source, points (k, 3), closed)]`` of the source faces (kinds bend, edge, hole)."""
    out = []
    for obj, subs in links:  # one per linked object
        shape = obj.Shape
        names = [s for s in ([subs] if isinstance(subs, str) else subs) if s.startswith("Face")]
        faces = [shape.getElement(n) for n in names]
        owners = {}
        for n, f in zip(names, faces):  # one per source face: group its edges by identity
            for e in f.Edges:
                bucket = owners.setdefault(e.hashCode(), [])
                if not any(e.isSame(x) and n == m for x, m, _ in bucket):
                    bucket.append((e, n, f))
        for bucket in owners.values():  # one per distinct edge
            if len({n for _, n, _ in bucket}) != 2:
                continue  # the outline
            (e, n1, f1), (_, n2, f2) = bucket[:2]
            if e.isSeam(f1) or e.isSeam(f2):
                continue
            kind = "edge" if _one_plane(f1, f2) else "bend"
            pts = _points(e, deflection)
            if len(pts) >= 2:
                out.append((kind, f"{obj.Label} Edge{_index_in(shape.Edges, e)} ({n1}, {n2})", pts, False))
        for n, f in zip(names, faces):  # one per source face: its round holes
            outer = f.OuterWire
            for w in f.Wires:
                shared = any(len({m for _, m, _ in owners.get(e.hashCode(), [])}) > 1 for e in w.Edges)
                if w.isSame(outer) or shared or not _round(w):
                    continue
                out.append(("hole", f"{obj.Label} hole of {n}", _wire_points(w, deflection), True))
    return out


def user_polylines(links, deflection):
    """``[(source, points (k, 3), closed)]`` of the ``Marks`` links (edges, vertices, whole objects)."""
    out = []
    for obj, subs in links:  # one per linked object
        if obj is None:
            raise MarkError("a mark's object was deleted: edit the blank's Marks")
        subs = [s for s in ([subs] if isinstance(subs, str) else subs) if s]
        shape = obj.Shape
        if not subs:  # a whole object (a sketch): its wires and its free vertices
            for w in shape.Wires:
                out.append((obj.Label, _wire_points(w, deflection), w.isClosed()))
            for i, v in enumerate(shape.Vertexes):
                if not any(v.isSame(x) for e in shape.Edges for x in e.Vertexes):
                    out.append((f"{obj.Label} Vertex{i + 1}", np.array([[v.X, v.Y, v.Z]]), False))
            continue
        for s in subs:  # one per linked sub-element
            el = shape.getElement(s)
            if s.startswith("Vertex"):
                out.append((f"{obj.Label} {s}", np.array([[el.X, el.Y, el.Z]]), False))
            elif s.startswith("Edge"):
                out.append((f"{obj.Label} {s}", _points(el, deflection), False))
            else:
                raise MarkError(f"{obj.Label} {s}: a mark is an edge, a vertex or a sketch, not a {s.rstrip('0123456789')}")
    return out


def attach(obj, blank, deflection=None):
    """Compute the marks of ``obj`` (a FlatBlank) onto ``blank.marks``.

    ``deflection`` is the chord deflection (mm) of the source faces' tessellation (None: the
    default of their size): the curves are sampled with it, and twice it is allowed between
    the mesh and the exact faces.
    """
    ensure_properties(obj)
    if not deflection:
        from rreo_core.cad.defaults import default_deflection

        diag = max(o.Shape.BoundBox.DiagonalLength for o, _ in obj.Source)
        deflection = default_deflection(diag)
    blank.info["surface_deviation"] = 2.0 * float(deflection)
    tol = blank.mark_tolerance()
    smap = SurfaceMap.of_blank(blank)
    marks = []
    if obj.AutoMarks:
        for kind, src, pts, closed in auto_polylines(obj.Source, deflection):  # one per automatic mark
            try:
                marks += [smap.map_centre(pts, src, tol)] if kind == "hole" else smap.map_polyline(pts, kind, src, tol)
            except MarkError as exc:  # an automatic mark never fails the blank: it is left out, said
                blank.warnings.append(f"automatic mark left out: {exc}")
    for src, pts, closed in user_polylines(obj.Marks, deflection):  # one per linked mark
        marks += smap.map_polyline(pts, "mark", src, tol, closed=closed)
    blank.marks = marks
    return marks


def draw_in_sketch(sketch, marks):
    """Add the marks to the (already filled) sketch as construction geometry."""
    import Part

    from rreo_core.outline import DEFAULT_TOLERANCE_MM, simplify_open

    geo = []
    for m in marks:  # one per mark
        pts = np.asarray(m.points, dtype=float)
        if len(pts) > 2 and not m.closed:  # the Sketcher is slow with many segments: as the DXF does
            pts = pts[simplify_open(pts, DEFAULT_TOLERANCE_MM)]
        p = [App.Vector(float(x), float(y), 0.0) for x, y in pts]
        if len(p) == 1:
            geo.append(Part.Point(p[0]))
            continue
        ring = p + p[:1] if m.closed else p
        geo.extend(Part.LineSegment(a, b) for a, b in zip(ring[:-1], ring[1:]) if (b - a).Length > 0)
    if geo:
        sketch.addGeometry(geo, True)  # construction: not part of the profile
        sketch.recompute()
        sketch.purgeTouched()


def sketch_to_3d(blank_obj, sketch, deflection=MAP_BACK_DEFLECTION_MM):
    """The wires of a sketch drawn on the flat blank, mapped onto the 3D faces (``Part.Wire`` list).

    The sketch's geometry is read in its own XY plane (the blank's frame, as the blank's own
    Sketch); construction geometry is skipped.
    """
    import Part

    blank = blank_obj.Proxy.blank(blank_obj)
    smap = SurfaceMap.of_blank(blank)
    # a straight flat line is a curve on a bent part: sampled as finely as the finest elements
    # (those across a bend), so that its 3D chords keep its length
    e = np.linalg.norm(smap.uv[smap.triangles] - smap.uv[np.roll(smap.triangles, 1, axis=1)], axis=2)
    step = SAMPLE_FRACTION * float(np.quantile(e[e > 0], FINE_EDGE_QUANTILE))
    inv = sketch.Placement.inverse()
    wires = []
    for w in sketch.Shape.Wires:  # one per wire of the sketch (construction geometry is not in Shape)
        pts = [inv.multVec(p) for p in w.discretize(Deflection=float(deflection))]
        uv = resample(np.array([(p.x, p.y) for p in pts]), step)
        xyz = smap.to_3d(uv, blank.mark_tolerance())
        v = [App.Vector(*map(float, q)) for q in xyz]
        wires.append(Part.makePolygon(v))
    return wires


def map_sketch_back(blank, sketch):
    """Add a ``Part::Feature`` holding ``sketch``'s curves mapped onto ``blank``'s 3D faces (one undo step)."""
    import Part

    doc = blank.Document
    doc.openTransaction("Map sketch back")
    try:
        feat = doc.addObject("Part::Feature", sketch.Name + "On3D")
        feat.Shape = Part.makeCompound(sketch_to_3d(blank, sketch))
        doc.commitTransaction()
    except Exception:  # the document is left as it was; the caller shows the message
        doc.abortTransaction()
        raise
    doc.recompute()
    return feat
