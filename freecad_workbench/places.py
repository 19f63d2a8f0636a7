"""Mesh topology errors said in the FreeCAD user's terms: faces, edges and a 3D position.

The engine finds a non-manifold or inconsistently oriented place in the mesh and names mesh
vertex ids, which mean nothing in FreeCAD.  :func:`in_cad_terms` says the same place as the
command line and CadQuery do ("Face1, Face2, Face3 all meet at Edge5 at (0, 10, 0) mm ..."),
through the one wording of :func:`rreo_core.cad.faces.topology_in_cad_terms`; only the lookup
of the faces and edges at a position is FreeCAD's here (``Shape.getElement``, ``distToShape``).
"""

from __future__ import annotations

from rreo_core.cad.faces import PLACE_TOLERANCE_MM, topology_in_cad_terms

#: How a FreeCAD user develops fewer faces at once.
FEWER_FACES_FREECAD = "one FlatBlank per selection"


def names_at(links, point, tolerance=PLACE_TOLERANCE_MM):
    """The selected faces and their edges within ``tolerance`` of ``point``, in FreeCAD's names.

    Parameters
    ----------
    links : list of (DocumentObject, tuple of str)
        The blank's ``Source`` (``[(obj, ("Face1", "Face3")), ...]``).
    point : (3,) float
        A position in mm, in the document's coordinates (those of the tessellated ``obj.Shape``).
    tolerance : float
        Largest distance (mm) from the point to a face or an edge named for it.

    Returns
    -------
    faces, edges : list of str
        ``"Face11"``, ``"Edge60"``; prefixed with the object's Label (``"Body.Face11"``) when the
        blank's faces come from several objects.
    """
    import FreeCAD as App
    import Part

    vertex = Part.Vertex(App.Vector(*(float(c) for c in point)))
    objects = {}
    for obj, subs in links:  # one iteration per link
        names = objects.setdefault(obj.Name, (obj, []))[1]
        names.extend(s for s in dict.fromkeys(subs) if s not in names)
    several = len(objects) > 1
    faces, edges = [], []
    for obj, subs in objects.values():  # one iteration per linked object
        shape, prefix = obj.Shape, (f"{obj.Label}." if several else "")
        all_edges = shape.Edges
        found = set()
        for name in subs:  # the selected faces: a few
            face = shape.getElement(name)
            if face.distToShape(vertex)[0] > tolerance:
                continue
            faces.append(prefix + name)
            for e in face.Edges:  # the edges of a face at the point
                if e.distToShape(vertex)[0] <= tolerance:
                    found.update(k + 1 for k, other in enumerate(all_edges) if other.isSame(e))
        edges.extend(f"{prefix}Edge{k}" for k in sorted(found))
    return faces, edges


def in_cad_terms(exc, links):
    """A :class:`~rreo_core.errors.CadError` saying the mesh topology error ``exc`` of the faces
    ``links`` in faces, edges and a position, or None when it has no position on them.
    """
    return topology_in_cad_terms(exc, lambda p: names_at(links, p), FEWER_FACES_FREECAD)
