"""FreeCAD faces -> :class:`rreo_core.SurfaceMesh` (the first hop of the pipeline).

Triangles come from FreeCAD's own tessellation (OpenCASCADE BRepMesh): all selected faces
of one object are meshed in ONE call on a fresh copy of the shape, so shared edges get
identical nodes and earlier display meshes do not leak in.  Each face is then read back
(FreeCAD welds coincident nodes inside a face, including the two sides of a periodic
seam), oriented along the face's outward normal, cut open along its seam edges, and the
faces are welded together by position.

Seam decision (``seams="auto"``, the default): the same rule as the headless CAD path,
:func:`rreo_core.cad.seams.cut_seams_of_face`, fed with FreeCAD's ``face.Surface`` type and
sampled curvature (:func:`seam_cut_face`): the ``isSeam`` edges of a developable face are
cut, so a full tube face flattens to its rolled blank, the rectangle 2 pi R x H, instead of
an annulus that no flat blank can represent; seams of doubly curved faces stay welded, so a
spherical cap keeps its rim as its only boundary (no slit).  ``"cut"`` / ``"weld"`` cut every
seam / none.

Quadrilaterals come from the headless CAD path (:func:`rreo_core.cad.mesh_faces`, gmsh),
fed with the shape as a BREP file, when that path can be imported in FreeCAD's Python.

A closed selection (a whole Part::Sphere) is meshed again evenly (:func:`rreo_core.remesh.remesh_even`),
as the headless path meshes it again with gmsh, which FreeCAD's Python does not have: relief cuts
into the needle fans of FreeCAD's tessellation at the poles stop short of the strain limit.

Tessellation defaults and the weld are the headless path's (:mod:`rreo_core.cad.defaults`,
:func:`rreo_core.weld.weld_points`), so both mesh alike.  The pure-array helpers
(:func:`subdivide`, :func:`seam_cut_edges`) need only numpy and scipy.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile

import numpy as np

# shared with the headless CAD path: the same defaults, cut, seam rule and weld
from rreo_core.cad.defaults import (
    DEFAULT_MAX_ELEMENTS,
    TRIAL_DEFLECTION_FACTOR,
    WELD_RELATIVE_TOLERANCE,
    capped_deflection,
    default_deflection,
    predicted_elements,
)
from rreo_core.cad.faces import CURVATURE_SAMPLES
from rreo_core.cad.seams import SEAM_MODES, cut_along_edges, cut_seams_of_face, needs_curvature
from rreo_core.errors import CadError
from rreo_core.mesh import SurfaceMesh
from rreo_core.remesh import closed_even_size, closed_surface, remesh_even
from rreo_core.weld import drop_collapsed, weld_points

#: A node lies on a seam edge when closer than this fraction of the chord deflection.
SEAM_DISTANCE_FRACTION = 0.1
#: FreeCAD surface TypeId -> the surface kind names of the CAD path.
SURFACE_KINDS = {
    "Part::GeomPlane": "plane",
    "Part::GeomCylinder": "cylinder",
    "Part::GeomCone": "cone",
    "Part::GeomSphere": "sphere",
    "Part::GeomToroid": "torus",
    "Part::GeomSurfaceOfExtrusion": "extrusion",
    "Part::GeomSurfaceOfRevolution": "revolution",
    "Part::GeomBSplineSurface": "bspline",
    "Part::GeomBezierSurface": "bezier",
    "Part::GeomOffsetSurface": "offset",
}
#: Upper bound on the elements produced by :func:`subdivide` (memory guard).
MAX_ELEMENTS = 400_000
#: Samples per face (per parameter direction) and per edge of the curvature that turns an
#: element size into a chord deflection (:func:`deflection_for_size`).
SIZE_CURVATURE_SAMPLES = 7
#: Significant digits of the numbers of a face's BREP text in :func:`source_digest`: BREP
#: writes 15 and a saved and reopened shape can differ in the last ones.
DIGEST_DIGITS = 12
#: A shape's flags line in BREP text (free, modified, checked, ...: not geometry; they
#: differ between a part as built and as reopened).
_FLAGS = re.compile(r"^[01]{7}$", re.MULTILINE)
#: A number in BREP text.
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")

TRI_EDGES = np.array([[0, 1], [1, 2], [2, 0]])


# ----------------------------------------------------------------------------- pure arrays
def subdivide(vertices, triangles, size):
    """Split every triangle into k x k similar triangles so the typical edge is at most ``size``.

    One global ``k = ceil(median edge / size)`` keeps the mesh conforming (each edge is
    split into k equal parts on both sides).  The median, not the longest edge: a chord
    tessellation has a few long slivers along flat directions, and splitting every triangle
    until those are short multiplied the elements by hundreds.  New nodes lie on the flat triangles: the
    geometry stays the tessellation's (its accuracy is set by the chord deflection); only
    the solver's element size changes.

    Parameters
    ----------
    vertices : (n, 3) float
    triangles : (t, 3) int
    size : float
        Target edge length (mm) of the median edge; <= 0 returns the input.

    Returns
    -------
    vertices : (n', 3) float
    triangles : (t k^2, 3) int

    Raises
    ------
    CadError
        When the result would exceed :data:`MAX_ELEMENTS`.
    """
    v = np.asarray(vertices, dtype=float)
    t = np.asarray(triangles, dtype=np.int64)
    if size is None or size <= 0 or len(t) == 0:
        return v, t
    typical = np.median(np.linalg.norm(v[t[:, TRI_EDGES[:, 1]]] - v[t[:, TRI_EDGES[:, 0]]], axis=2))
    k = int(np.ceil(typical / size - 1e-9))
    if k <= 1:
        return v, t
    if len(t) * k * k > MAX_ELEMENTS:
        raise CadError(
            f"element size {size:g} mm would give {len(t) * k * k} triangles (limit {MAX_ELEMENTS}): "
            "choose a larger element size"
        )
    # barycentric lattice (i, j) with i + j <= k; node weight (k-i-j, i, j)/k of corners (0, 1, 2)
    ii, jj = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
    ok = ii + jj <= k
    ii, jj = ii[ok], jj[ok]
    w = np.stack([k - ii - jj, ii, jj], axis=1) / k
    lid = -np.ones((k + 1, k + 1), dtype=np.int64)
    lid[ii, jj] = np.arange(len(ii))
    i0, j0 = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    up = i0 + j0 <= k - 1
    dn = i0 + j0 <= k - 2
    local = np.concatenate(
        [
            np.stack([lid[i0[up], j0[up]], lid[i0[up] + 1, j0[up]], lid[i0[up], j0[up] + 1]], axis=1),
            np.stack([lid[i0[dn] + 1, j0[dn]], lid[i0[dn] + 1, j0[dn] + 1], lid[i0[dn], j0[dn] + 1]], axis=1),
        ]
    )
    # identify lattice nodes topologically (never by position, so cut seams stay cut):
    # a corner is its vertex, an edge node is (edge, weight at its larger vertex), the
    # rest belong to one triangle
    nt, nl = len(t), len(ii)
    wi = np.stack([k - ii - jj, ii, jj], axis=1)  # (L, 3) integer weights
    nz = (wi > 0).sum(axis=1)
    keys = np.zeros((nt, nl, 4), dtype=np.int64)
    corner = nz == 1
    c_loc = np.argmax(wi, axis=1)
    keys[:, corner, 1] = t[:, c_loc[corner]]
    edge = nz == 2
    # the two corners with non-zero weight of each edge node
    e_loc = np.argsort(wi == 0, axis=1, kind="stable")[:, :2]
    va, vb = t[:, e_loc[edge, 0]], t[:, e_loc[edge, 1]]
    wa, wb = wi[edge, e_loc[edge, 0]], wi[edge, e_loc[edge, 1]]
    lo, hi = np.minimum(va, vb), np.maximum(va, vb)
    keys[:, edge, 0] = 1
    keys[:, edge, 1], keys[:, edge, 2] = lo, hi
    keys[:, edge, 3] = np.where(vb > va, wb[None, :], wa[None, :])
    inner = nz == 3
    keys[:, inner, 0] = 2
    keys[:, inner, 1] = np.arange(nt)[:, None]
    keys[:, inner, 2] = np.flatnonzero(inner)[None, :]
    uniq, first, new_id = np.unique(keys.reshape(-1, 4), axis=0, return_index=True, return_inverse=True)
    pts = np.einsum("lc,tcd->tld", w, v[t]).reshape(-1, 3)
    tri = new_id.ravel()[(local[None, :, :] + (np.arange(nt) * nl)[:, None, None]).reshape(-1, 3)]
    return pts[first], tri


def _point_polyline_distance(points, poly):
    """(n,) float distance of each point to a polyline, and (n,) float arc parameter.

    The parameter is ``segment index + fraction`` of the nearest point on the polyline.
    """
    a = poly[:-1]
    d = poly[1:] - a
    dd = np.maximum(np.einsum("sd,sd->s", d, d), 1e-300)
    best = np.full(len(points), np.inf)
    param = np.zeros(len(points))
    chunk = max(1, 2_000_000 // max(len(a), 1))
    for s in range(0, len(points), chunk):  # chunks of points bound the memory
        p = points[s : s + chunk]
        tt = np.clip(np.einsum("psd,sd->ps", p[:, None, :] - a[None], d) / dd, 0.0, 1.0)
        dist = np.linalg.norm(p[:, None, :] - (a[None] + tt[..., None] * d[None]), axis=2)
        k = np.argmin(dist, axis=1)
        r = np.arange(len(p))
        best[s : s + chunk] = dist[r, k]
        param[s : s + chunk] = k + tt[r, k]
    return best, param


def seam_cut_edges(vertices, triangles, polylines, tolerance):
    """Mesh edges that run along the given seam polylines.

    Parameters
    ----------
    vertices : (n, 3) float
    triangles : (t, 3) int
    polylines : list of (k, 3) float
        Dense discretisations of the face's seam edges.
    tolerance : float
        Distance (mm) under which a node counts as lying on a seam.

    Returns
    -------
    (c, 2) int
        Edges joining nodes that are consecutive along a seam.
    """
    t = np.asarray(triangles, dtype=np.int64)
    edges = np.unique(np.sort(t[:, TRI_EDGES].reshape(-1, 2), axis=1), axis=0)
    n = len(vertices)
    codes = edges[:, 0] * n + edges[:, 1]
    out = []
    for poly in polylines:  # one iteration per seam edge
        lo, hi = poly.min(axis=0) - tolerance, poly.max(axis=0) + tolerance
        cand = np.flatnonzero(np.all((vertices >= lo) & (vertices <= hi), axis=1))
        if len(cand) < 2:
            continue
        dist, par = _point_polyline_distance(vertices[cand], poly)
        on = cand[dist <= tolerance]
        on = on[np.argsort(par[dist <= tolerance], kind="stable")]
        if len(on) < 2:
            continue
        cons = np.stack([on, np.roll(on, -1)], axis=1)
        cons = np.sort(cons, axis=1)
        out.append(cons[np.isin(cons[:, 0] * n + cons[:, 1], codes)])
    return np.concatenate(out) if out else np.zeros((0, 2), dtype=np.int64)


# ----------------------------------------------------------------------------- FreeCAD side
def face_of(shape, name):
    """The face ``name`` ("Face12") of ``shape`` (``Shape.getElement``), with a CadError for anything else."""
    try:
        element = shape.getElement(name) if isinstance(name, str) else None
    except Exception:  # OCCError (index out of range) or ValueError (not an element name)
        element = None
        if isinstance(name, str) and name.startswith("Face"):
            raise CadError(f"{name} does not exist: the shape has {len(shape.Faces)} faces") from None
    if getattr(element, "ShapeType", None) != "Face":
        raise CadError(f"{name!r} is not a face name such as 'Face1': select faces, not edges or vertices")
    return element


def face_numbers(shape, faces):
    """1-based numbers (``FaceN``) of ``faces`` in ``shape.Faces``."""
    number = {f.hashCode(): i + 1 for i, f in enumerate(shape.Faces)}
    return [number[f.hashCode()] for f in faces]


def _arrays(points, facets):
    v = np.array([(p.x, p.y, p.z) for p in points], dtype=float).reshape(-1, 3)
    return v, np.asarray(facets, dtype=np.int64).reshape(-1, 3)


def seam_cut_face(face) -> bool:
    """The ``seams="auto"`` decision for one FreeCAD face (cut its seams iff developable)."""
    kind = SURFACE_KINDS.get(getattr(face.Surface, "TypeId", ""), "other")
    ka = None
    if needs_curvature(kind):
        u0, u1, v0, v1 = face.ParameterRange
        s = (np.arange(CURVATURE_SAMPLES) + 0.5) / CURVATURE_SAMPLES
        kmax = 0.0
        for u in u0 + (u1 - u0) * s:  # 7 x 7 evaluations per face
            for v in v0 + (v1 - v0) * s:
                try:
                    k1, k2 = face.curvatureAt(float(u), float(v))
                except Exception:  # curvature undefined at this point (umbilic, pole)
                    continue
                kmax = max(kmax, abs(k1 * k2))
        ka = kmax * face.Area
    return cut_seams_of_face(kind, ka)


def _max_curvature(faces):
    """Largest sampled |principal curvature| (1/mm) of the faces and of their edges."""
    s = (np.arange(SIZE_CURVATURE_SAMPLES) + 0.5) / SIZE_CURVATURE_SAMPLES
    kmax = 0.0
    for face in faces:  # one iteration per face; 7 x 7 evaluations each
        u0, u1, v0, v1 = face.ParameterRange
        for u in u0 + (u1 - u0) * s:
            for v in v0 + (v1 - v0) * s:
                try:
                    kmax = max(kmax, *(abs(k) for k in face.curvatureAt(float(u), float(v))))
                except Exception:  # curvature undefined at this point (umbilic, pole)
                    continue
        for edge in face.Edges:  # 7 evaluations per edge
            if edge.Degenerated:
                continue
            a, b = edge.ParameterRange
            for t in a + (b - a) * s:
                try:
                    kmax = max(kmax, abs(edge.curvatureAt(float(t))))
                except Exception:  # a straight edge has no curvature to sample
                    continue
    return kmax


def deflection_for_size(faces, size, default):
    """Chord deflection (mm) whose chords on the most curved face or edge are about ``size`` long.

    A chord ``h`` on radius ``r`` deviates ``h^2 / (8 r)`` from its arc; the deflection is that
    for the largest sampled curvature, and never finer than ``default`` (the finer elements
    come from :func:`subdivide`).  Flat faces with straight edges give ``size`` itself.
    """
    kmax = _max_curvature(faces)
    return max(float(default), size * size * kmax / 8.0 if kmax > 0 else float(size))


def selected_faces(shape, face_names):
    """The distinct faces of ``shape`` named ``["Face1", ...]`` (:func:`face_of`), in the order given."""
    faces = []
    for name in face_names:  # one iteration per selected face
        face = face_of(shape, name)
        if not any(face.isSame(f) for f in faces):
            faces.append(face)
    return faces


def faces_of_solids(links) -> bool:
    """True when every linked face belongs to a solid of its object (its outward normal then points
    out of the material, which is what a sheet thickness with ``Side = auto`` needs)."""
    if not links:
        return False
    for obj, subs in links:  # one iteration per linked object
        solids = getattr(obj.Shape, "Solids", [])
        if not solids:
            return False
        for face in selected_faces(obj.Shape, subs):  # one iteration per face
            if not any(face.isSame(f) for sol in solids for f in sol.Faces):
                return False
    return True


def _merged_links(links):
    """``{name: (obj, [face names])}`` of a link list, entries of the same object merged."""
    merged = {}
    for obj, subs in links:  # one iteration per linked object
        if obj is None:
            raise CadError("a source object of the blank was deleted: edit the blank's Source")
        subs = [subs] if isinstance(subs, str) else list(subs)
        merged.setdefault(obj.Name, (obj, []))[1].extend(s for s in subs if s)
    if not merged:
        raise CadError("the blank has no source faces: select faces and run Flatten again")
    return merged


def source_digest(links) -> str:
    """SHA-256 of the selected faces' geometry (BREP text with placement, no display mesh).

    Equal digests mean the same faces in the same place, whatever else of the part, its
    display tessellation or the object's name changed.  The numbers are compared to
    :data:`DIGEST_DIGITS` significant digits, so a saved and reopened part digests alike.
    """
    h = hashlib.sha256()
    for obj, subs in _merged_links(links).values():  # one iteration per object
        shape = getattr(obj, "Shape", None)
        if shape is None or shape.isNull():
            raise CadError(f"{obj.Label} has no shape to flatten")
        for name, face in zip(subs, selected_faces(shape, subs)):  # one iteration per face
            text = _FLAGS.sub("", face.copy(True, False).exportBrepToString())
            numbers = np.array(_NUMBER.findall(text), dtype=float) + 0.0  # + 0.0: -0 is 0
            h.update(name.encode())
            h.update(_NUMBER.sub("#", text).encode())
            h.update(" ".join(np.char.mod(f"%.{DIGEST_DIGITS}g", numbers)).encode())
    return h.hexdigest()


def tessellate_faces(shape, face_names, deflection=None, seams="auto", size=None, max_elements=DEFAULT_MAX_ELEMENTS,
                     report=None):
    """Tessellate named faces of one shape into one welded, oriented, seam-cut triangle mesh.

    Parameters
    ----------
    shape : Part.Shape
        The object's shape (global placement applied).
    face_names : list of str
        ``["Face1", ...]``.
    deflection : float, optional
        Chord deflection in mm; default :func:`default_deflection` of the faces' diagonal.
    seams : {"auto", "cut", "weld"}
        Which ``isSeam`` edges are cut: those of developable faces (:func:`seam_cut_face`),
        all, or none.
    size : float, optional
        Target element size (mm): without ``deflection``, the deflection whose chords are
        about this long on the most curved face or edge (:func:`deflection_for_size`), so a
        large size coarsens the default tessellation.
    max_elements : int
        Element cap of the default deflection (the option contract's ``max_elements``): a trial
        tessellation predicts the count, as in :func:`rreo_core.cad.mesh_faces`.
    report : dict, optional
        Filled with how the deflection was chosen: ``rule`` ("given", "size", "accuracy" or
        "element cap"), ``deflection``, ``accuracy_deflection`` (the outline tolerance's,
        :func:`default_deflection`) and, for the default, ``predicted_elements`` at that one.

    Returns
    -------
    vertices : (n, 3) float
    triangles : (t, 3) int
        Counter-clockwise about each face's outward normal.
    deflection : float
        The deflection used.
    """
    import Part

    if not face_names:
        raise CadError("no faces were selected: select one or more faces of the part")
    if seams not in SEAM_MODES:
        raise CadError(f"seams must be one of {', '.join(repr(m) for m in SEAM_MODES)}, got {seams!r}")
    # a deep copy without triangulation: display meshes must not change the result
    shape = shape.copy(True, False)
    faces = selected_faces(shape, face_names)
    comp = Part.makeCompound(faces)
    diag = comp.BoundBox.DiagonalLength
    accurate = default_deflection(diag)
    defl = accurate if not deflection else float(deflection)
    rule = {"rule": "given" if deflection else "size" if size else "accuracy", "accuracy_deflection": accurate}
    if size and not deflection:
        defl = deflection_for_size(faces, float(size), defl)
    elif not deflection:  # the default: coarsened where it would exceed the element cap
        trial = defl * TRIAL_DEFLECTION_FACTOR
        probe = Part.makeCompound([f.copy(True, False) for f in faces])  # its mesh is thrown away
        probe.tessellate(trial)
        n_trial = max(sum(len(f.tessellate(trial)[1]) for f in probe.Faces), 1)
        rule["predicted_elements"] = int(round(predicted_elements(n_trial, trial, accurate)))
        defl = capped_deflection(defl, n_trial, trial, max_elements)
        if defl > accurate:
            rule.update(rule="element cap", max_elements=int(max_elements))
    if report is not None:
        report.update(rule, deflection=defl)
    comp.tessellate(defl)  # one BRepMesh call for all faces: shared edges conform
    verts, tris, groups = [], [], []
    offset = 0
    for fi, face in enumerate(faces):  # one iteration per face (reuses the mesh above)
        v, t = _arrays(*face.tessellate(defl))
        if len(t) == 0:
            raise CadError(f"{face_names[fi]} could not be meshed by FreeCAD (no triangles)")
        t = _orient_like_face(face, v, t)
        seam_edges = [e for e in face.Edges if e.isSeam(face) and not e.Degenerated]
        if seams == "weld" or (seams == "auto" and seam_edges and not seam_cut_face(face)):
            seam_edges = []
        polylines = [
            np.array([(p.x, p.y, p.z) for p in e.discretize(Deflection=defl * SEAM_DISTANCE_FRACTION / 2)])
            for e in seam_edges
        ]
        if polylines:
            cut = seam_cut_edges(v, t, polylines, defl * SEAM_DISTANCE_FRACTION)
            if len(cut):
                t, src = cut_along_edges(t, cut)
                v = v[src]
        verts.append(v)
        tris.append(t + offset)
        groups.append(np.full(len(v), fi))
        offset += len(v)
    # faces are welded by position, but never inside one face (groups), so a seam cut there
    # stays cut; the two sides can still meet through a node of another face (a slit's end)
    v = np.concatenate(verts)
    w = weld_points(v, WELD_RELATIVE_TOLERANCE * max(diag, 1.0), groups=np.concatenate(groups), exact=False)
    t, _ = drop_collapsed(np.concatenate(tris), w.index)
    return v[w.first], t, defl


def _orient_like_face(face, v, t):
    """Reverse the triangles when they disagree with the face's outward normal.

    The test uses the largest triangle: its normal against ``face.normalAt`` at the
    parameters of its centroid (``normalAt`` includes the face orientation).
    """
    a = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    k = int(np.argmax(np.linalg.norm(a, axis=1)))
    import FreeCAD as App

    c = v[t[k]].mean(axis=0)
    u, w = face.Surface.parameter(App.Vector(*c))
    nrm = face.normalAt(u, w)
    if float(np.dot(a[k], [nrm.x, nrm.y, nrm.z])) < 0:
        return t[:, ::-1].copy()
    return t


def _quad_meshes(shape, face_names, size, deflection, seams="auto", cut_edges=()):
    """Quad-dominant meshes from the headless CAD path, through a BREP file."""
    try:
        from rreo_core.cad import load_shape, mesh_faces

        import OCP  # noqa: F401
    except ImportError as exc:
        raise CadError(
            "quadrilateral elements need rreo's CAD path (OCP and gmsh) in FreeCAD's Python, "
            f"which is not available here ({exc}); use ElementType 'Triangles', or export the part "
            "as STEP and run `rreo flatten part.step --element quad` from the command line"
        ) from None
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "part.brep")
        shape.exportBrep(path)
        occ_shape = load_shape(path)
    numbers = face_numbers(shape, [face_of(shape, n) for n in face_names])
    meshes, _ = mesh_faces(
        occ_shape, numbers, element="quad", size=size or None, linear_deflection=deflection or None, seams=seams,
        cut_edges=cut_edges)
    return meshes


def seam_polylines(seam_links, deflection):
    """``[(label, points (k, 3))]`` of the ``SeamEdges`` links, sampled within a tenth of ``deflection``."""
    out = []
    for obj, subs in seam_links:  # one per linked object
        if obj is None:
            raise CadError("an object of the blank's SeamEdges was deleted: edit SeamEdges")
        for name in [subs] if isinstance(subs, str) else subs:  # one per linked edge
            edge = obj.Shape.getElement(name)
            if getattr(edge, "ShapeType", None) != "Edge":
                raise CadError(f"SeamEdges: {obj.Label} {name} is not an edge")
            if edge.Degenerated:
                continue
            pts = edge.discretize(Deflection=float(deflection) * SEAM_DISTANCE_FRACTION / 2)
            out.append((f"{obj.Label} {name}", np.array([(p.x, p.y, p.z) for p in pts])))
    return out


def cut_user_seams(v, t, polylines, deflection):
    """Cut the welded mesh ``(v, t)`` along the mesh edges on each seam polyline.

    Returns ``(v, t, found)``: the cut mesh and, per polyline, whether any mesh edge lies on it.
    """
    cuts = [seam_cut_edges(v, t, [pts], float(deflection) * SEAM_DISTANCE_FRACTION) for _, pts in polylines]
    found = [len(c) > 0 for c in cuts]
    if any(found):
        t, src = cut_along_edges(t, np.unique(np.concatenate(cuts), axis=0))
        v = v[src]
    return v, t, found


def meshes_from_links(links, element="Triangles", size=0.0, deflection=0.0, seams="auto",
                      max_elements=DEFAULT_MAX_ELEMENTS, reports=None, seam_links=()):
    """One SurfaceMesh per linked object from a ``PropertyLinkSubList`` value.

    Parameters
    ----------
    links : list of (DocumentObject, tuple of str)
        ``[(obj, ("Face1", "Face3")), ...]``; entries of the same object are merged.
    element : {"Triangles", "Quads"}
    size : float
        Target element size in mm, 0 for the default tessellation: coarser than the default
        through the chord deflection (:func:`deflection_for_size`), finer by :func:`subdivide`.
    deflection : float
        Chord deflection in mm, 0 for the default.
    seams : {"auto", "cut", "weld"}
        Seam cutting, as :func:`tessellate_faces` (and ``rreo_core.cad.mesh_faces``).
    max_elements : int
        Element cap of the default tessellation (:func:`tessellate_faces`).
    reports : list, optional
        Receives one ``(label, report)`` per triangle mesh: how its deflection was chosen
        (``report`` of :func:`tessellate_faces`).
    seam_links : list of (DocumentObject, tuple of str)
        The user's seams (``SeamEdges``: edges of the part): the mesh is cut along them, found by
        geometry on the welded tessellation (:func:`cut_user_seams`); pass ``seams="weld"`` so that
        they are the only seams cut.

    Returns
    -------
    meshes : list of SurfaceMesh
    sources : list of str
        ``"Label: Face1, Face3"`` of each mesh.
    """
    merged = _merged_links(links)
    meshes, sources = [], []
    seam_found = {}
    for obj, subs in merged.values():  # one iteration per object
        label = f"{obj.Label}: {', '.join(subs)}"
        shape = getattr(obj, "Shape", None)
        if shape is None or shape.isNull():
            raise CadError(f"{obj.Label} has no shape to flatten")
        if element == "Quads":
            cut_edges = [int(n[4:]) for o, names in seam_links if o is obj
                         for n in ([names] if isinstance(names, str) else names)]
            quad = _quad_meshes(shape, subs, size, deflection, seams, cut_edges)
            meshes.extend(quad)
            sources.extend([label] * len(quad))
            continue
        if element != "Triangles":
            raise CadError(f"ElementType must be 'Triangles' or 'Quads', got {element!r}")
        report = {}
        v, t, defl = tessellate_faces(shape, subs, deflection or None, seams, size=size or None,
                                      max_elements=max_elements, report=report)
        if reports is not None:
            reports.append((label, report))
        if seam_links:
            polylines = seam_polylines(seam_links, defl)
            v, t, found = cut_user_seams(v, t, polylines, defl)
            seam_found.update({lab: seam_found.get(lab, False) or f for (lab, _), f in zip(polylines, found)})
        if seams != "weld" and closed_surface(v, t):
            # a closed selection (a whole sphere) is opened by a slit and relief cuts, which stop short
            # of the strain limit in the needle fans of a pole: an even mesh (of ElementSize if given)
            v, t = remesh_even(v, t, size or closed_even_size(v, t))
            # the even mesh, not the capped tessellation, is what is developed: no note on the cap
            report.update(rule="closed, meshed again evenly", remeshed_even=int(len(t)))
        else:
            v, t = subdivide(v, t, size)
        meshes.append(SurfaceMesh(v, t))
        sources.append(label)
    missing = [lab for lab, f in seam_found.items() if not f]
    if missing:
        raise CadError(f"SeamEdges: {', '.join(missing)} is not an edge of the source faces: pick edges that "
                       "lie on the faces being flattened")
    return meshes, sources
