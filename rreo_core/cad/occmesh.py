"""OpenCASCADE's BRepMesh: selected faces -> one welded triangle tessellation (OCP).

The selected faces are meshed together and welded by topology (OCC's edge polygons, never
by distance): the nodes of an edge shared by two selected faces become one, and so do the
duplicates OCC makes at poles (degenerated edges).  The mesh edges along *seam* edges
(closed on their face, ``BRep_Tool.IsClosed_s(edge, face)``: the line u = 0 = 2 pi of a
cylinder) are returned so that :func:`rreo_core.cad.meshing.mesh_faces` can cut them open
again once it has checked the welded surface.
"""

from __future__ import annotations

import logging

import numpy as np

from ..errors import CadError
from ..weld import drop_collapsed, weld_points
from .defaults import INTERIOR_DEFLECTION_FACTOR, coincident_tolerance
from .seams import polyline_edges, unique_edges
from .shapes import make_compound, require_ocp

log = logging.getLogger(__name__)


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


def tessellate(faces, linear_deflection, angular_deflection, parallel=True):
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
    parallel : bool
        Mesh the faces on OCC's thread pool (not in a forked worker: the pool's threads are
        not there).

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
    require_ocp()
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
    params.InParallel = bool(parallel)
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
    tol = 0.0
    if fallback:
        log.warning("OCC edge polygons missing or unequal: welding coincident nodes by position")
        tol = coincident_tolerance(nodes)
    # by topology: nodes OCC made twice (shared edges, poles) are equal but not always the
    # only equal ones, so no exact-duplicate pass
    w = weld_points(nodes, tol, pairs=pairs, exact=False)
    triangles, kept = drop_collapsed(tris, w.index)
    seam_edges = w.index[np.concatenate(seams)] if seams else np.zeros((0, 2), dtype=np.int64)
    return w.mean(nodes), triangles, tri_face[kept], sorted(edge_faces), unique_edges(seam_edges)


def tessellate_in_worker(faces, linear_deflection, angular_deflection, *, on_wait=None):
    """:func:`tessellate` (same arguments and result) in a forked worker process
    (:func:`.worker.run_in_worker`: ``on_wait``, Cancelled, MemoryLimitError, the worker's own
    errors passed on), so that meshing can be stopped at once; the worker meshes without OCC's
    thread pool (a forked process has only the forking thread).
    """
    from .worker import run_in_worker

    return run_in_worker(tessellate, faces, linear_deflection, angular_deflection, on_wait=on_wait,
                         what=f"meshing at {linear_deflection:g} mm", worker_kwargs={"parallel": False})
