"""Quad-dominant (and size-controlled triangle) meshes of selected faces, made by gmsh.

OpenCASCADE's BRepMesh makes triangles only and has no element size control.  gmsh
(https://gmsh.info, GPL-2+ with a linking exception) is a well-kept mesher that imports
OCC B-reps and recombines triangles into quads (frontal-Delaunay triangles + Blossom
matching).  It is an OPTIONAL dependency (``pip install gmsh`` or ``rreo[cad]``), imported
only here and only when asked for, so the core stays permissively licensed.

gmsh carries its own OpenCASCADE, so shapes cannot pass in memory: the selected faces are
written as one BREP compound (shared edges stay shared) into a temporary folder and meshed
together, so the mesh conforms across shared edges.

Periodic faces: gmsh meshes a seam curve (one that bounds its surface twice, with both
signs, e.g. u = 0 = 2 pi of a cylinder) once and uses its nodes on both sides, so a full
cylinder face comes out as a tube, and it keeps a single node at a pole.  The line elements
of every seam curve are returned so that :func:`rreo_core.cad.meshing.mesh_faces` cuts the mesh
open along them, exactly as on the OpenCASCADE path.
"""

from __future__ import annotations

import os
import tempfile

import numpy as np

from ..errors import CadError
from ..weld import drop_collapsed, weld_points
from .defaults import coincident_tolerance
from .seams import unique_edges
from .shapes import make_compound, require_ocp

#: Default element size as a fraction of the selection's bounding-box diagonal.
DEFAULT_RELATIVE_SIZE = 0.02
#: Smallest element gmsh may make, as a fraction of the target size (curvature refinement).
MIN_SIZE_FRACTION = 0.1
#: Elements per full turn (2 pi) of curvature: curved edges get at most 2 pi / N per element,
#: so the chord shortening of an arc is below (2 pi / N)^2 / 24 = 0.07 % for N = 48.
ELEMENTS_PER_TURN = 48
#: gmsh 2-D algorithm: 6 = frontal-Delaunay, recombined by Blossom.  Measured on a half
#: cylinder R 50 (size 5) and on the Machina flange skin (size 10): algorithm 6 honours the
#: size and gives quad angles 46-135 deg; algorithm 8 (frontal-Delaunay for quads) ignored
#: the size on the periodic face (58 quads) and left 178 deg corners on the flange.
ALGORITHM_QUAD = 6
ALGORITHM_TRI = 6
#: gmsh element type codes.
GMSH_LINE = 1
GMSH_TRIANGLE = 2
GMSH_QUAD = 3


def _gmsh():
    try:
        import gmsh
    except ImportError:
        raise CadError(
            "quad-dominant meshing (and --size) needs gmsh, which is not installed: "
            "`pip install gmsh` (or `pip install rreo[cad]`)"
        ) from None
    return gmsh


def gmsh_mesh(faces, *, size=None, diagonal=None, recombine=True):
    """Mesh the faces together with gmsh and return welded, consistently oriented arrays.

    Parameters
    ----------
    faces : list of TopoDS_Face
        The selected faces (from one shape, so shared edges are shared).
    size : float, optional
        Target element size in mm; default :data:`DEFAULT_RELATIVE_SIZE` x ``diagonal``.
    diagonal : float, optional
        Bounding-box diagonal of the selection (mm), for the default size.
    recombine : bool
        True: quad-dominant mesh (Blossom recombination); False: triangles.

    Returns
    -------
    vertices : (n, 3) float
    triangles : (t, 3) int
    quads : (q, 4) int
    tri_face, quad_face : (t,) int, (q,) int
        Index into ``faces`` of each element.
    edge_faces : list of (int, int)
        Pairs of face indices that share mesh edges.
    seam_edges : (s, 2) int
        Vertex pairs of the mesh edges along seam curves (to be cut open).
    info : dict
        ``size``, ``mesher`` (gmsh version), ``algorithm``.

    Raises
    ------
    CadError
        gmsh missing, or a face without elements.
    """
    gmsh = _gmsh()
    require_ocp()
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Copy
    from OCP.BRepTools import BRepTools

    if size is None:
        size = DEFAULT_RELATIVE_SIZE * float(diagonal)
    comp = BRepBuilderAPI_Copy(make_compound(faces), True, False).Shape()
    own = not gmsh.isInitialized()
    with tempfile.TemporaryDirectory(prefix="rreo_gmsh_") as tmp:
        path = os.path.join(tmp, "faces.brep")
        BRepTools.Write_s(comp, path)
        if own:
            gmsh.initialize(interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.model.add("rreo_faces")
            gmsh.model.occ.importShapes(path, highestDimOnly=True)
            gmsh.model.occ.synchronize()
            gmsh.option.setNumber("Mesh.Algorithm", ALGORITHM_QUAD if recombine else ALGORITHM_TRI)
            gmsh.option.setNumber("Mesh.RecombineAll", 1 if recombine else 0)
            gmsh.option.setNumber("Mesh.RecombinationAlgorithm", 1)  # Blossom
            gmsh.option.setNumber("Mesh.MeshSizeMax", float(size))
            gmsh.option.setNumber("Mesh.MeshSizeMin", float(size) * MIN_SIZE_FRACTION)
            gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", ELEMENTS_PER_TURN)
            gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 1)
            try:
                gmsh.model.mesh.generate(2)
            except Exception as exc:
                raise CadError(f"gmsh could not mesh the selected faces: {exc}") from None
            node_tags, coords, _ = gmsh.model.mesh.getNodes()
            surfaces = [tag for _, tag in gmsh.model.getEntities(2)]
            blocks = []
            for tag in surfaces:  # one iteration per face
                types, _, enodes = gmsh.model.mesh.getElements(2, tag)
                blocks.append({int(t): np.asarray(n, dtype=np.int64) for t, n in zip(types, enodes)})
            seam_lines = _seam_lines(gmsh, surfaces)
            version = gmsh.__version__
        finally:
            gmsh.model.remove()
            if own:
                gmsh.finalize()
    node_tags = np.asarray(node_tags, dtype=np.int64)
    coords = np.asarray(coords, dtype=float).reshape(-1, 3)
    lookup = np.full(node_tags.max() + 1, -1, dtype=np.int64)
    lookup[node_tags] = np.arange(len(node_tags))
    if len(surfaces) != len(faces):
        raise CadError(
            f"gmsh made {len(surfaces)} surfaces out of {len(faces)} selected faces: "
            "the faces could not be transferred to gmsh one to one"
        )
    face_of_surface = _match_surfaces(faces, coords, lookup, blocks)
    tris, quads, tri_face, quad_face = [], [], [], []
    for s, blk in enumerate(blocks):  # one iteration per face
        f = face_of_surface[s]
        t = lookup[blk.get(GMSH_TRIANGLE, np.zeros(0, dtype=np.int64))].reshape(-1, 3)
        q = lookup[blk.get(GMSH_QUAD, np.zeros(0, dtype=np.int64))].reshape(-1, 4)
        if len(t) + len(q) == 0:
            raise CadError(f"gmsh made no elements on face {f + 1} of the selection: try a smaller --size")
        if _needs_flip(faces[f], coords, t, q):
            t, q = t[:, ::-1], q[:, ::-1]
        tris.append(t)
        quads.append(q)
        tri_face.append(np.full(len(t), f, dtype=np.int64))
        quad_face.append(np.full(len(q), f, dtype=np.int64))
    tris, quads = np.concatenate(tris), np.concatenate(quads)
    tri_face, quad_face = np.concatenate(tri_face), np.concatenate(quad_face)
    # gmsh shares nodes on shared curves already; weld coincident nodes left on seams/poles
    w = weld_points(coords, coincident_tolerance(coords), exact=False)
    vertices = w.mean(coords)
    tri_w, tkeep = drop_collapsed(tris, w.index)
    quad_w, qkeep = drop_collapsed(quads, w.index)
    tri_face, quad_face = tri_face[tkeep], quad_face[qkeep]
    edge_faces = _edge_face_pairs(tri_w, quad_w, tri_face, quad_face)
    seam_edges = unique_edges(w.index[lookup[seam_lines]])
    info = {"size": float(size), "mesher": f"gmsh {version}", "algorithm": ALGORITHM_QUAD if recombine else ALGORITHM_TRI}
    return vertices, tri_w, quad_w, tri_face, quad_face, edge_faces, seam_edges, info


def _seam_lines(gmsh, surfaces):
    """(s, 2) int gmsh node tags of the line elements on seam curves of the surfaces.

    A seam curve appears twice (with opposite signs) in the boundary of its surface.
    """
    out = [np.zeros((0, 2), dtype=np.int64)]
    for tag in surfaces:  # one iteration per face
        bnd = gmsh.model.getBoundary([(2, tag)], combined=False, oriented=True)
        curves, count = np.unique(np.abs([c for _, c in bnd]).astype(np.int64), return_counts=True)
        for c in curves[count >= 2].tolist():  # one iteration per seam curve (usually one)
            types, _, enodes = gmsh.model.mesh.getElements(1, c)
            for t, nodes in zip(types, enodes):  # one iteration per element type
                if int(t) == GMSH_LINE:
                    out.append(np.asarray(nodes, dtype=np.int64).reshape(-1, 2))
    return np.concatenate(out)


def _face_points(face, points):
    """Closest surface parameters and unit normals (face orientation applied) of points.

    Parameters
    ----------
    face : TopoDS_Face
    points : (k, 3) float

    Returns
    -------
    dist : (k,) float
        Distance of each point to the face's surface.
    normals : (k, 3) float
    """
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepLProp import BRepLProp_SLProps
    from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf
    from OCP.gp import gp_Pnt
    from OCP.TopAbs import TopAbs_REVERSED

    surf = BRep_Tool.Surface_s(face)
    props = BRepLProp_SLProps(BRepAdaptor_Surface(face), 1, 1e-9)
    sign = -1.0 if face.Orientation() == TopAbs_REVERSED else 1.0
    dist, normals = [], []
    for p in points:  # a handful of sample points per face
        proj = GeomAPI_ProjectPointOnSurf(gp_Pnt(*map(float, p)), surf)
        if proj.NbPoints() == 0:
            dist.append(np.inf)
            normals.append((0.0, 0.0, 0.0))
            continue
        u, v = proj.LowerDistanceParameters()
        dist.append(proj.LowerDistance())
        props.SetParameters(u, v)
        n = props.Normal() if props.IsNormalDefined() else None
        normals.append((sign * n.X(), sign * n.Y(), sign * n.Z()) if n is not None else (0.0, 0.0, 0.0))
    return np.asarray(dist), np.asarray(normals)


def _sample_elements(coords, t, q, k=5):
    """Centroids (k', 3) and normals (k', 3) of up to ``k`` of the largest elements."""
    cents, norms = [], []
    if len(t):
        p = coords[t]
        cents.append(p.mean(axis=1))
        norms.append(0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]))
    if len(q):
        p = coords[q]
        cents.append(p.mean(axis=1))
        norms.append(0.5 * np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]))
    c, n = np.concatenate(cents), np.concatenate(norms)
    pick = np.argsort(-np.linalg.norm(n, axis=1))[:k]
    return c[pick], n[pick]


def _match_surfaces(faces, coords, lookup, blocks):
    """(s,) int: the selected face each gmsh surface came from (by distance of its elements)."""
    n = len(faces)
    best = np.zeros(len(blocks), dtype=np.int64)
    for s, blk in enumerate(blocks):  # one iteration per surface
        t = lookup[blk.get(GMSH_TRIANGLE, np.zeros(0, dtype=np.int64))].reshape(-1, 3)
        q = lookup[blk.get(GMSH_QUAD, np.zeros(0, dtype=np.int64))].reshape(-1, 4)
        if len(t) + len(q) == 0:
            best[s] = s if s < n else 0
            continue
        c, _ = _sample_elements(coords, t, q, k=3)
        # gmsh keeps the compound's order; check it first and search only if it is off
        order = [s] + [f for f in range(n) if f != s] if s < n else list(range(n))
        scale = max(float(np.ptp(coords, axis=0).max()), 1.0)
        found = None
        for f in order:  # usually one iteration
            d, _ = _face_points(faces[f], c)
            if np.all(d < 1e-3 * scale):
                found = f
                break
        best[s] = s if found is None else found
    return best


def _needs_flip(face, coords, t, q) -> bool:
    """True when the gmsh elements point against the OCC face's outward normal."""
    c, n = _sample_elements(coords, t, q)
    _, fn = _face_points(face, c)
    return float(np.sum(np.einsum("ij,ij->i", n, fn))) < 0


def _edge_face_pairs(tris, quads, tri_face, quad_face):
    """Pairs of face indices that share at least one mesh edge."""
    he = np.concatenate([tris[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), quads[:, [0, 1, 1, 2, 2, 3, 3, 0]].reshape(-1, 2)])
    hf = np.concatenate([np.repeat(tri_face, 3), np.repeat(quad_face, 4)])
    key = np.sort(he, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    k, f = key[order], hf[order]
    same = np.all(k[1:] == k[:-1], axis=1) & (f[1:] != f[:-1])
    a, b = f[:-1][same], f[1:][same]
    pairs = np.unique(np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1), axis=0)
    return [tuple(p) for p in pairs.tolist()]
