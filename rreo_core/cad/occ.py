"""Reading B-rep files and tessellating selected faces into conforming SurfaceMeshes (OCP).

All OCP calls of the CAD path live in this package; OCP is imported inside the functions so
that ``import rreo_core`` stays numpy + scipy only.

Face numbers are 1-based and follow ``TopExp.MapShapes(shape, TopAbs_FACE)`` order, which is
FreeCAD's ``FaceN`` numbering and CadQuery's ``.Faces()`` order.

Welding and seams.  The selected faces are meshed together and welded by topology (OCC's edge
polygons, never by distance): the nodes of an edge shared by two selected faces become one,
and so do the duplicates OCC makes at poles (degenerated edges).  A *seam* edge, which is
closed on its face (``BRep_Tool.IsClosed_s(edge, face)``: it appears twice in the face's
wires, e.g. the line u = 0 = 2 pi of a cylinder), is CUT when the face needs it
(``seams="auto"``, the rule of :mod:`rreo_core.cad.seams`: developable face, seam running
rim to rim): its nodes keep one copy per side (:func:`rreo_core.cad.seams.cut_mesh`).  So a
full cylinder or cone face unrolls along its seam, as sheet metal is rolled and welded along
a seam, into its exact development (the rectangle 2 pi R x H, an annular sector), while a
spherical cap stays an uncut disc.  A selection that is closed once welded (a whole solid, a
whole sphere) is refused before any cut.  The meshes come out exact (``info["exact"]``):
develop them with ``rreo_core.blank.develop(..., repair=False)``, since a position weld
would close the seams again.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..errors import CadError, ClosedSurfaceError
from ..mesh import SurfaceMesh
from .seams import SEAM_MODES, cut_mesh, edges_of_faces, polyline_edges

log = logging.getLogger(__name__)

#: File extensions read by :func:`load_shape`, by reader.
STEP_EXTENSIONS = (".step", ".stp")
IGES_EXTENSIONS = (".iges", ".igs")
BREP_EXTENSIONS = (".brep", ".brp")

#: Default linear (chord) deflection relative to the bounding-box diagonal of the selected faces.
#: The length of a curved edge of radius R and angle phi shrinks to chords by about
#: ``phi * deflection / 3``; this keeps that below 0.02 mm on a half turn of any radius.
DEFAULT_RELATIVE_DEFLECTION = 2.0e-5
#: Upper bound of the default linear deflection, in mm (the absolute chord error that matters
#: for a cut blank does not grow with the part).
DEFAULT_MAX_DEFLECTION_MM = 0.01
#: Lower bound of the default linear deflection, in mm (tiny parts would get huge meshes).
DEFAULT_MIN_DEFLECTION_MM = 0.001
#: Default angular deflection between adjacent chords/normals, in radians.
DEFAULT_ANGULAR_DEFLECTION = 0.1
#: Interior deflection (linear and angular) of face interiors, as a multiple of the edge
#: deflection.  Edges carry the blank's outline and get the fine value; the interior only
#: approximates the surface.  Measured on cone faces of 100-150 mm at default settings:
#: development error 0.003 / 0.006 / 0.015 mm for factors 1 / 2 / 5 (with 1.8x / 1x / 0.55x
#: the elements of factor 2); 2 keeps a 3x margin on the 0.02 mm target.
INTERIOR_DEFLECTION_FACTOR = 2.0
#: Relative tolerance (of the part diagonal) for welding coincident nodes when OCC gives no
#: edge polygon to identify them (fallback only).
WELD_RELATIVE_TOLERANCE = 1.0e-9


def _ocp():
    """Import OCP lazily with an actionable error."""
    try:
        import OCP  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise CadError(
            f"reading CAD files needs OCP (CadQuery's OpenCASCADE bindings): {exc}; "
            "install it with `pip install cadquery` (or `pip install rreo[cad]`)"
        ) from None


# ---------------------------------------------------------------------------------- reading
@contextlib.contextmanager
def _quiet_stdout():
    """Silence the C-level stdout while OCC readers print their statistics (IGES does)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no real stdout (pytest capture, GUI)
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


def _check_complete(path: str, kind: str):
    """Raise CadError when a STEP/IGES text file is visibly truncated (no end marker)."""
    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        fh.seek(max(0, size - 4096))
        tail = fh.read()
    if kind == "STEP":
        ok = b"END-ISO-10303-21" in tail.upper()
        what = "it does not end with 'END-ISO-10303-21;'"
    else:
        # IGES: the last record is the Terminate section, column 73 = 'T'
        lines = [ln for ln in tail.replace(b"\r", b"").split(b"\n") if ln.strip()]
        ok = bool(lines) and len(lines[-1]) >= 73 and lines[-1][72:73] == b"T"
        what = "its last record is not the IGES Terminate ('T') section"
    if not ok:
        raise CadError(f"{path}: the {kind} file is truncated or damaged ({what}); export it again")


def load_shape(path):
    """Read a STEP, IGES or BREP file into one OCP shape, in millimetres.

    Parameters
    ----------
    path : str or os.PathLike
        ``.step/.stp`` (``STEPControl_Reader``), ``.iges/.igs`` (``IGESControl_Reader``) or
        ``.brep/.brp`` (``BRepTools.Read``).  STEP and IGES lengths are converted to mm by
        OpenCASCADE (a file written in metres comes out in mm); BREP has no unit.

    Returns
    -------
    OCP.TopoDS.TopoDS_Shape

    Raises
    ------
    CadError
        Missing, unreadable or truncated file, unknown extension, or a file without faces.
    """
    _ocp()
    from OCP.IFSelect import IFSelect_RetDone

    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    known = STEP_EXTENSIONS + IGES_EXTENSIONS + BREP_EXTENSIONS
    if ext not in known:
        raise CadError(
            f"{path}: unknown CAD file extension {ext or '(none)'!r}; expected one of {', '.join(known)}"
        )
    if not os.path.isfile(path):
        raise CadError(f"{path}: no such file")
    if not os.access(path, os.R_OK):
        raise CadError(f"{path}: the file is not readable (permissions)")
    if os.path.getsize(path) == 0:
        raise CadError(f"{path}: the file is empty")
    if ext in BREP_EXTENSIONS:
        from OCP.BRep import BRep_Builder
        from OCP.BRepTools import BRepTools
        from OCP.TopoDS import TopoDS_Shape

        shape = TopoDS_Shape()
        try:
            with _quiet_stdout():
                ok = BRepTools.Read_s(shape, path, BRep_Builder())
        except Exception as exc:  # OCC raises Standard_Failure subclasses on garbage
            raise CadError(f"{path}: not a readable BREP file ({exc})") from None
        if not ok or shape.IsNull():
            raise CadError(f"{path}: not a readable BREP file (truncated or not BREP text)")
    else:
        kind = "STEP" if ext in STEP_EXTENSIONS else "IGES"
        _check_complete(path, kind)
        if kind == "STEP":
            from OCP.STEPControl import STEPControl_Reader as Reader
        else:
            from OCP.IGESControl import IGESControl_Reader as Reader
        reader = Reader()
        with _quiet_stdout():
            try:
                status = reader.ReadFile(path)
            except Exception as exc:
                raise CadError(f"{path}: the {kind} reader failed ({exc})") from None
            if status != IFSelect_RetDone:
                raise CadError(f"{path}: not a readable {kind} file (reader status {status})")
            reader.TransferRoots()
            shape = reader.OneShape()
        if shape is None or shape.IsNull():
            raise CadError(f"{path}: the {kind} file holds no geometry that could be transferred")
    if count_faces(shape) == 0:
        raise CadError(f"{path}: the file holds no faces (only wires, points or nothing)")
    return shape


# ---------------------------------------------------------------------------------- faces
def face_map(shape):
    """The indexed map of the faces of ``shape`` (1-based, FreeCAD's ``FaceN`` order)."""
    _ocp()
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp
    from OCP.TopTools import TopTools_IndexedMapOfShape

    fmap = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, fmap)
    return fmap


def count_faces(shape) -> int:
    """Number of distinct faces of ``shape``."""
    return int(face_map(shape).Extent())


def get_faces(shape, faces=None):
    """The selected faces as ``(numbers, [TopoDS_Face])``.

    Parameters
    ----------
    shape : TopoDS_Shape
    faces : None or iterable of int
        1-based face numbers; None selects every face.

    Raises
    ------
    CadError
        A number out of range (names the number of faces) or not an integer.
    """
    from OCP.TopoDS import TopoDS

    fmap = face_map(shape)
    n = fmap.Extent()
    if n == 0:
        raise CadError("the shape has no faces")
    if faces is None:
        numbers = list(range(1, n + 1))
    else:
        if isinstance(faces, (int, np.integer)):
            faces = [faces]
        numbers = []
        for f in faces:
            if isinstance(f, str) and f.strip().lower().startswith("face"):
                f = f.strip()[4:]
            try:
                k = int(f)
                if k != float(f):
                    raise ValueError
            except (TypeError, ValueError):
                raise CadError(f"face {f!r} is not a face number (1-based integers, e.g. 1,3)") from None
            if not 1 <= k <= n:
                raise CadError(f"face {k} does not exist: the part has {n} faces")
            if k not in numbers:
                numbers.append(k)
        if not numbers:
            raise CadError("no faces were selected")
    return numbers, [TopoDS.Face_s(fmap.FindKey(k)) for k in numbers]


def _bbox_diagonal(shape) -> float:
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box, False)
    if box.IsVoid():
        return 0.0
    x0, y0, z0, x1, y1, z1 = box.Get()
    return float(np.linalg.norm([x1 - x0, y1 - y0, z1 - z0]))


def default_deflection(diagonal: float) -> float:
    """Default linear deflection (mm) for faces whose bounding box has this diagonal (mm)."""
    d = DEFAULT_RELATIVE_DEFLECTION * float(diagonal)
    return float(np.clip(d, DEFAULT_MIN_DEFLECTION_MM, DEFAULT_MAX_DEFLECTION_MM))


def make_compound(faces):
    """A compound of the given faces (kept as they are: orientation and location)."""
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    comp = TopoDS_Compound()
    b = BRep_Builder()
    b.MakeCompound(comp)
    for f in faces:  # one iteration per face
        b.Add(comp, f)
    return comp


def _trsf_matrix(loc):
    """(3, 4) float affine matrix of a TopLoc_Location."""
    t = loc.Transformation()
    return np.array([[t.Value(r, c) for c in range(1, 5)] for r in range(1, 4)])


def _triangulation_arrays(face):
    """Nodes (n, 3) in global coordinates and 0-based triangles (t, 3) of a meshed face.

    OCP offers only per-node accessors; this list comprehension is the one place where the
    CAD path walks nodes in Python (the OCC API boundary).
    """
    from OCP.BRep import BRep_Tool
    from OCP.TopLoc import TopLoc_Location

    loc = TopLoc_Location()
    tri = BRep_Tool.Triangulation_s(face, loc)
    if tri is None or tri.NbTriangles() == 0:
        return None, None, loc, None
    nodes = np.array([tri.Node(i).Coord() for i in range(1, tri.NbNodes() + 1)], dtype=float)
    tris = np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)], dtype=np.int64) - 1
    if not loc.IsIdentity():
        m = _trsf_matrix(loc)
        nodes = nodes @ m[:, :3].T + m[:, 3]
    return nodes, tris, loc, tri


def tessellate(faces, linear_deflection, angular_deflection):
    """Mesh the faces in ONE ``BRepMesh_IncrementalMesh`` call and return welded arrays.

    The faces are copied into a compound first (so the caller's shape keeps its own
    triangulation) with shared edges kept shared, then meshed together: the nodes of a
    shared edge are identical on both faces.  They, seam duplicates and pole nodes are
    welded by the identity of OCC's edge polygons (``Poly_PolygonOnTriangulation``); the
    mesh edges along seams are returned so that the caller can cut them open again
    (:func:`rreo_core.cad.seams.cut_mesh`) once it has checked the welded surface.

    Parameters
    ----------
    faces : list of TopoDS_Face
    linear_deflection, angular_deflection : float
        Absolute chord deflection (mm) and angular deflection (rad).

    Returns
    -------
    vertices : (n, 3) float
        Welded vertices.
    triangles : (t, 3) int
        Triangles oriented along the outward normal of each face (reversed faces flipped).
    tri_face : (t,) int
        Index into ``faces`` of each triangle.
    edge_faces : list of (int, int)
        Pairs of face indices that share an edge.
    seam_edges : (s, 2) int
        Welded vertex pairs of the mesh edges along seam edges (closed on their face).
    """
    _ocp()
    from OCP.BRep import BRep_Tool
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Copy
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.IMeshTools import IMeshTools_Parameters
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_REVERSED
    from OCP.TopExp import TopExp, TopExp_Explorer
    from OCP.TopoDS import TopoDS, TopoDS_Iterator
    from OCP.TopTools import TopTools_IndexedMapOfShape

    comp = make_compound(faces)
    comp = BRepBuilderAPI_Copy(comp, True, False).Shape()
    copied = []
    it = TopoDS_Iterator(comp)
    while it.More():  # one iteration per face
        copied.append(TopoDS.Face_s(it.Value()))
        it.Next()
    params = IMeshTools_Parameters()
    params.Deflection = float(linear_deflection)
    params.Angle = float(angular_deflection)
    params.DeflectionInterior = float(linear_deflection) * INTERIOR_DEFLECTION_FACTOR
    params.AngleInterior = float(angular_deflection) * INTERIOR_DEFLECTION_FACTOR
    params.Relative = False
    params.InParallel = True
    mesher = BRepMesh_IncrementalMesh(comp, params)
    if not mesher.IsDone():
        raise CadError("OpenCASCADE could not mesh the selected faces (BRepMesh failed)")
    emap = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(comp, TopAbs_EDGE, emap)

    all_nodes, all_tris, tri_face = [], [], []
    first_seen = {}  # edge index -> global node ids of its first polygon
    pairs = []  # (a, b) global node ids to weld
    seams = []  # (a, b) global node ids of mesh edges along seams
    edge_owner = {}
    edge_faces = set()
    fallback = False
    offset = 0
    for fi, face in enumerate(copied):  # one iteration per face
        nodes, tris, loc, tri = _triangulation_arrays(face)
        if nodes is None:
            raise CadError(
                f"face {fi + 1} of the selection could not be meshed by OpenCASCADE "
                "(no triangulation): check the face in the CAD program or choose other faces"
            )
        if face.Orientation() == TopAbs_REVERSED:
            tris = tris[:, ::-1]
        exp = TopExp_Explorer(face, TopAbs_EDGE)
        while exp.More():  # one iteration per edge of the face
            edge = TopoDS.Edge_s(exp.Current())
            exp.Next()
            ei = emap.FindIndex(edge)
            poly = BRep_Tool.PolygonOnTriangulation_s(edge, tri, loc)
            if poly is None:
                if not BRep_Tool.Degenerated_s(edge):
                    fallback = True
                continue
            arr = poly.Nodes()
            ids = np.array([arr.Value(i) for i in range(arr.Lower(), arr.Upper() + 1)], dtype=np.int64)
            ids = ids - 1 + offset
            if not BRep_Tool.Degenerated_s(edge) and BRep_Tool.IsClosed_s(edge, face):
                # a seam: both of its polygons (one per side) are welded below, then cut
                seams.append(polyline_edges(ids))
            if BRep_Tool.Degenerated_s(edge):
                # a pole: every node of the degenerated edge is the same point
                pairs.append(np.stack([np.full(len(ids) - 1, ids[0]), ids[1:]], axis=1))
                continue
            prev = first_seen.get(ei)
            if prev is None:
                first_seen[ei] = ids
                edge_owner[ei] = fi
            elif len(prev) == len(ids):
                pairs.append(np.stack([prev, ids], axis=1))
                if edge_owner[ei] != fi:
                    edge_faces.add((edge_owner[ei], fi))
            else:
                fallback = True
                if edge_owner[ei] != fi:
                    edge_faces.add((edge_owner[ei], fi))
        all_nodes.append(nodes)
        all_tris.append(tris + offset)
        tri_face.append(np.full(len(tris), fi, dtype=np.int64))
        offset += len(nodes)
    nodes = np.concatenate(all_nodes)
    tris = np.concatenate(all_tris)
    tri_face = np.concatenate(tri_face)
    pairs = np.concatenate(pairs) if pairs else np.zeros((0, 2), dtype=np.int64)
    if fallback:
        log.warning("OCC edge polygons missing or unequal: welding coincident nodes by position")
        pairs = np.concatenate([pairs, _coincident_pairs(nodes)])
    vertices, triangles, kept, new_id = weld(nodes, tris, pairs)
    seam_edges = new_id[np.concatenate(seams)] if seams else np.zeros((0, 2), dtype=np.int64)
    return vertices, triangles, tri_face[kept], sorted(edge_faces), _unique_edges(seam_edges)


def _unique_edges(edges):
    """(e', 2) int: the distinct undirected edges of (e, 2) int, without self-loops."""
    e = np.sort(np.asarray(edges, dtype=np.int64).reshape(-1, 2), axis=1)
    e = e[e[:, 0] != e[:, 1]]
    return np.unique(e, axis=0) if len(e) else e


def _coincident_pairs(nodes):
    """(p, 2) int pairs of nodes closer than the weld tolerance."""
    from scipy.spatial import cKDTree

    diag = float(np.linalg.norm(nodes.max(axis=0) - nodes.min(axis=0)))
    tol = WELD_RELATIVE_TOLERANCE * max(diag, 1.0)
    return np.asarray(cKDTree(nodes).query_pairs(tol, output_type="ndarray"), dtype=np.int64).reshape(-1, 2)


def weld(nodes, elements, pairs):
    """Merge the node pairs and drop elements that collapse.

    Parameters
    ----------
    nodes : (n, 3) float
    elements : (m, k) int
    pairs : (p, 2) int
        Nodes to merge (transitively).

    Returns
    -------
    vertices : (n', 3) float
        One vertex per merged class (the mean position), in order of first occurrence.
    elements : (m', k) int
        Remapped elements without those that repeat a vertex (collapsed at poles).
    kept : (m,) bool
        Which input elements were kept.
    new_id : (n,) int
        Output vertex of each input node.
    """
    n = len(nodes)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    g = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    # renumber classes in order of their first node
    _, first, inv = np.unique(lab, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    new_id = rank[inv.ravel()]
    k = len(order)
    counts = np.bincount(new_id, minlength=k).astype(float)
    vertices = np.stack([np.bincount(new_id, weights=nodes[:, c], minlength=k) for c in range(3)], axis=1)
    vertices /= counts[:, None]
    el = new_id[np.asarray(elements, dtype=np.int64)]
    s = np.sort(el, axis=1)
    ok = np.all(s[:, 1:] != s[:, :-1], axis=1)
    return vertices, el[ok], ok, new_id


def face_groups(n_faces, edge_faces):
    """(n_faces,) int group label of each face: faces sharing an edge are in one group."""
    e = np.asarray(edge_faces, dtype=np.int64).reshape(-1, 2)
    g = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n_faces, n_faces))
    _, lab = connected_components(g, directed=False)
    return lab


def orient_faces(triangles, tri_face, n_faces):
    """Flip whole faces so that neighbouring faces agree in orientation.

    OCC face orientation is already applied; this repairs selections from unsewn or
    inconsistently oriented shells.  The first face of each group keeps its orientation.

    Parameters
    ----------
    triangles : (t, 3) int
    tri_face : (t,) int
    n_faces : int

    Returns
    -------
    flip : (n_faces,) bool
        True for faces whose triangles must be reversed.
    """
    he = triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    hf = np.repeat(tri_face, 3)
    key = np.sort(he, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    two = np.flatnonzero(cnt[inv] == 2)
    two = two[np.argsort(inv[two], kind="stable")]
    a, b = two[0::2], two[1::2]
    cross = hf[a] != hf[b]
    a, b = a[cross], b[cross]
    same_dir = he[a, 0] == he[b, 0]  # consistent neighbours traverse a shared edge oppositely
    fa, fb = hf[a], hf[b]
    flip = np.zeros(n_faces, dtype=bool)
    if len(fa) == 0:
        return flip
    # parity graph: edge weight 1 = must differ, 2 = must agree (0 would vanish in sparse)
    w = np.where(same_dir, 1, 2)
    pairs = np.unique(np.stack([np.minimum(fa, fb), np.maximum(fa, fb), w], axis=1), axis=0)
    adj = {}
    for u, v, ww in pairs.tolist():  # one iteration per face pair
        adj.setdefault(u, []).append((v, ww == 1))
        adj.setdefault(v, []).append((u, ww == 1))
    seen = np.zeros(n_faces, dtype=bool)
    for s in range(n_faces):  # breadth-first over faces
        if seen[s] or s not in adj:
            continue
        seen[s] = True
        queue = [s]
        while queue:
            u = queue.pop()
            for v, differ in adj[u]:
                if not seen[v]:
                    seen[v] = True
                    flip[v] = flip[u] ^ differ
                    queue.append(v)
    return flip


def mesh_faces(
    shape,
    faces=None,
    *,
    element="tri",
    size=None,
    linear_deflection=None,
    angular_deflection=None,
    seams="auto",
):
    """Tessellate selected faces into one conforming SurfaceMesh per connected group.

    Parameters
    ----------
    shape : TopoDS_Shape
        The part (millimetres).
    faces : None or iterable of int
        1-based face numbers (FreeCAD's ``FaceN``); None takes every face.
    element : {"tri", "quad"}
        ``"tri"``: OpenCASCADE's BRepMesh (boundary nodes on the true edges).  ``"quad"``:
        a quad-dominant mesh from gmsh (optional dependency, see :mod:`.quadmesh`).
    size : float, optional
        Target element size in mm.  Used by gmsh (quad mode, or tri mode when given: the OCC
        mesher has no size control); None lets the quad mesher pick 2 % of the diagonal.
    linear_deflection : float, optional
        Chord deflection in mm; default :func:`default_deflection` of the selection's diagonal.
    angular_deflection : float, optional
        Angular deflection in rad; default :data:`DEFAULT_ANGULAR_DEFLECTION`.
    seams : {"auto", "cut", "weld"}
        ``"auto"`` (default): cut the seams of developable faces whose seams run rim to rim
        (a full cylinder or cone frustum unrolls into its exact development), weld all
        others (a spherical cap stays an uncut disc); the rule is
        :func:`rreo_core.cad.seams.cut_seams_of_face`.  ``"cut"``: open every seam (a cap
        gets a slit from rim to pole).  ``"weld"``: keep every seam closed (a full cylinder
        face stays a tube, which no blank can represent).

    Returns
    -------
    meshes : list of SurfaceMesh
        One per group of selected faces connected through shared edges, in order of their
        first face.  Triangles/quads follow each face's outward orientation.
    info : dict
        ``faces`` (selected numbers), ``groups`` (face numbers per mesh), ``linear_deflection``,
        ``angular_deflection``, ``size``, ``element``, ``source`` (``"occ-brepmesh"`` or
        ``"gmsh"``), ``elements_per_face`` ({number: count}), ``time_s``,
        ``seam_edges_cut`` (mesh edges cut along seams, per mesh), ``seam_faces_cut``
        (numbers of the faces whose seams were cut), ``degenerate_removed``,
        and ``exact`` (True: welded by topology with the seams cut; develop these meshes
        with ``repair=False``).

    Raises
    ------
    CadError
        Face number out of range, unknown element type, faces that could not be meshed.
    ClosedSurfaceError
        A group of selected faces is closed (e.g. a whole solid): choose the faces.
    """
    t0 = time.perf_counter()
    if element not in ("tri", "quad"):
        raise CadError(f"element must be 'tri' or 'quad', got {element!r}")
    if seams not in SEAM_MODES:
        raise CadError(f"seams must be one of {', '.join(repr(m) for m in SEAM_MODES)}, got {seams!r}")
    numbers, fcs = get_faces(shape, faces)
    comp = make_compound(fcs)
    diag = _bbox_diagonal(comp)
    lin = default_deflection(diag) if linear_deflection is None else float(linear_deflection)
    ang = DEFAULT_ANGULAR_DEFLECTION if angular_deflection is None else float(angular_deflection)
    if not (np.isfinite(lin) and lin > 0):
        raise CadError(f"linear deflection must be a positive length in mm, got {linear_deflection!r}")
    if not (np.isfinite(ang) and 0 < ang < np.pi):
        raise CadError(f"angular deflection must be in (0, pi) radians, got {angular_deflection!r}")
    if size is not None:
        size = float(size)
        if not (np.isfinite(size) and size > 0):
            raise CadError(f"element size must be a positive length in mm, got {size!r}")
    info = {
        "faces": numbers,
        "element": element,
        "linear_deflection": lin,
        "angular_deflection": ang,
        "size": size,
        "diagonal": diag,
        "seams": seams,
    }
    if element == "quad" or size is not None:
        from .quadmesh import gmsh_mesh

        vertices, triangles, quads, tri_face, quad_face, edge_faces, seam_edges, ginfo = gmsh_mesh(
            fcs, size=size, diagonal=diag, recombine=(element == "quad")
        )
        info.update(ginfo)
        info["source"] = "gmsh"
    else:
        vertices, triangles, tri_face, edge_faces, seam_edges = tessellate(fcs, lin, ang)
        quads = np.zeros((0, 4), dtype=np.int64)
        quad_face = np.zeros(0, dtype=np.int64)
        info["source"] = "occ-brepmesh"
    nf = len(fcs)
    # orientation consistency between faces (on the triangles + triangulated quads)
    qt = quads[:, [0, 1, 2, 0, 2, 3]].reshape(-1, 3)
    flip = orient_faces(np.concatenate([triangles, qt]), np.concatenate([tri_face, np.repeat(quad_face, 2)]), nf)
    if flip.any():
        log.info("flipped faces %s to agree with their neighbours", [numbers[i] for i in np.flatnonzero(flip)])
        triangles = np.where(flip[tri_face][:, None], triangles[:, ::-1], triangles)
        quads = np.where(flip[quad_face][:, None], quads[:, ::-1], quads)
    info["flipped_faces"] = [numbers[i] for i in np.flatnonzero(flip)]
    if seams == "weld" or len(seam_edges) == 0:
        cut_face = np.zeros(nf, dtype=bool)
    elif seams == "cut":
        cut_face = np.ones(nf, dtype=bool)
    else:
        from .faces import seam_cut_faces

        cut_face = seam_cut_faces(fcs)
    seam_edges = edges_of_faces(seam_edges, [triangles, quads], [tri_face, quad_face], cut_face)
    info["seam_faces_cut"] = [numbers[i] for i in np.flatnonzero(cut_face)]
    ntri = np.bincount(tri_face, minlength=nf)
    nquad = np.bincount(quad_face, minlength=nf)
    info["elements_per_face"] = {numbers[i]: int(ntri[i] + nquad[i]) for i in range(nf)}
    info["triangles_per_face"] = {numbers[i]: int(ntri[i]) for i in range(nf)}
    info["quads_per_face"] = {numbers[i]: int(nquad[i]) for i in range(nf)}
    lab = face_groups(nf, edge_faces)
    _, first = np.unique(lab, return_index=True)
    meshes, groups, seams_cut, degenerate = [], [], [], 0
    for g in lab[np.sort(first)]:  # one iteration per group of faces
        in_g = lab == g
        t = triangles[in_g[tri_face]]
        q = quads[in_g[quad_face]]
        ids = np.unique(np.concatenate([t.ravel(), q.ravel()]))
        remap = np.full(len(vertices), -1, dtype=np.int64)
        remap[ids] = np.arange(len(ids))
        m = SurfaceMesh(vertices[ids], remap[t], remap[q])
        members = [numbers[i] for i in np.flatnonzero(in_g)]
        if len(m.boundary_halfedges()) == 0:
            raise ClosedSurfaceError(
                f"faces {_ranges(members)} form a closed surface (no boundary), it cannot be "
                "flattened: choose the faces to develop (e.g. --faces 1,3; list them with "
                "`rreo faces FILE`)"
            )
        m, n_cut = _cut_seams(m, remap[seam_edges])
        m, n_bad = _remove_degenerate(m)
        meshes.append(m)
        groups.append(members)
        seams_cut.append(n_cut)
        degenerate += n_bad
    info["groups"] = groups
    info["seam_edges_cut"] = seams_cut
    info["degenerate_removed"] = degenerate
    # welded by topology, oriented, seams cut: develop with repair=False (a position weld
    # would close the cut seams again)
    info["exact"] = True
    info["n_vertices"] = int(sum(m.n_vertices for m in meshes))
    info["n_triangles"] = int(sum(len(m.triangles) for m in meshes))
    info["n_quads"] = int(sum(len(m.quads) for m in meshes))
    info["time_s"] = time.perf_counter() - t0
    return meshes, info


def _cut_seams(mesh, seam_edges):
    """Cut a welded group mesh open along its seam mesh edges.

    Parameters
    ----------
    mesh : SurfaceMesh
    seam_edges : (s, 2) int
        Seam edges on the vertex numbering of ``mesh``, -1 where the edge belongs to
        another group.

    Returns
    -------
    mesh : SurfaceMesh
    n_cut : int
        Number of mesh edges cut.
    """
    e = seam_edges[np.all(seam_edges >= 0, axis=1)]
    if len(e) == 0:
        return mesh, 0
    t, q, src = cut_mesh(mesh.triangles, mesh.quads, e, mesh.n_vertices)
    return SurfaceMesh(mesh.vertices[src], t, q), int(len(e))


def _remove_degenerate(mesh):
    """Drop zero-area elements without welding (meshes from the CAD path skip ``repair``)."""
    from ..repair import remove_degenerate

    out, n = remove_degenerate(mesh)
    if n:
        log.info("removed %d degenerate elements of the tessellation", n)
    return out, int(n)


def _ranges(numbers):
    """'1-3, 7' for [1, 2, 3, 7]."""
    out, start, prev = [], None, None
    for k in sorted(numbers):
        if start is None:
            start = prev = k
        elif k == prev + 1:
            prev = k
        else:
            out.append(f"{start}-{prev}" if prev > start else f"{start}")
            start = prev = k
    if start is not None:
        out.append(f"{start}-{prev}" if prev > start else f"{start}")
    return ", ".join(out)


def load_meshes(path, faces=None, **mesh_options):
    """Read a CAD file and tessellate the selected faces (for the command line).

    Parameters
    ----------
    path : str or os.PathLike
        STEP/IGES/BREP file.
    faces : None, iterable of int, or str
        1-based face numbers, or a comma list such as ``"1,3,5-7"``.
    **mesh_options
        ``element``, ``size``, ``linear_deflection``, ``angular_deflection``, ``seams`` of
        :func:`mesh_faces`.

    Returns
    -------
    meshes : list of SurfaceMesh
    info : dict
        As :func:`mesh_faces`, plus ``path`` and ``n_faces_in_file``.  ``info["exact"]`` is
        True: develop the meshes with ``develop(meshes, repair=False)``, so the cut seams
        stay open.
    """
    shape = load_shape(path)
    if isinstance(faces, str):
        faces = parse_face_list(faces)
    meshes, info = mesh_faces(shape, faces, **mesh_options)
    info["path"] = os.fspath(path)
    info["n_faces_in_file"] = count_faces(shape)
    return meshes, info


def parse_face_list(text: str):
    """``"1,3,5-7"`` or ``"Face1,Face3"`` -> [1, 3, 5, 6, 7].

    Raises
    ------
    CadError
        Anything that is not a number or a range.
    """
    out = []
    for part in str(text).replace(";", ",").split(","):
        p = part.strip()
        if not p:
            continue
        if p.lower().startswith("face"):
            p = p[4:]
        try:
            if "-" in p[1:]:
                a, b = p.split("-", 1)
                a, b = int(a), int(b)
                if b < a:
                    raise ValueError
                out.extend(range(a, b + 1))
            else:
                out.append(int(p))
        except ValueError:
            raise CadError(f"cannot read face selection {text!r}: use numbers and ranges like 1,3,5-7") from None
    if not out:
        raise CadError(f"empty face selection {text!r}: use numbers and ranges like 1,3,5-7")
    return out
