"""Selected faces of a B-rep -> conforming SurfaceMeshes ready to develop.

Welding and seams.  The selected faces are meshed together (OCC's BRepMesh,
:mod:`.occmesh`, or gmsh, :mod:`.quadmesh`) and welded by topology: the nodes of an edge
shared by two selected faces become one, and so do the duplicates at poles.  A *seam* edge,
which is closed on its face (it appears twice in the face's wires, e.g. the line
u = 0 = 2 pi of a cylinder), is CUT when the face needs it (``seams="auto"``, the rule of
:mod:`rreo_core.cad.seams`: developable face): its nodes keep one copy per side
(:func:`rreo_core.cad.seams.cut_mesh`).  So a full cylinder or cone face unrolls along its
seam, as sheet metal is rolled and welded along a seam, into its exact development (the
rectangle 2 pi R x H, an annular sector), while a spherical cap stays an uncut disc.  A
selection that is closed once welded (a whole solid, a whole sphere) is refused before any
cut.

Such meshes are exact: the engine's mesh repair, a weld by position, would close the cut
seams again.  :func:`develop_cad_meshes` is the one place that knows it; every front end
develops CAD meshes through it (the CadQuery API, the FreeCAD workbench).
"""

from __future__ import annotations

import functools
import logging
import os
import re
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..blank import develop
from ..cuts import chain_order
from ..errors import CadError, ClosedSurfaceError, QualityError
from ..options import SEAM_BREP_PATTERN
from ..mesh import SurfaceMesh
from ..remesh import closed_even_size, closed_surface
from ..repair import remove_degenerate
from ..memory import check_memory, mesh_bytes, solve_bytes
from ..meshcheck import mesh_defects
from .defaults import (DEFAULT_ANGULAR_DEFLECTION, DEFAULT_MAX_ELEMENTS, FACE_FOLD_DIHEDRAL_DEG,
                       REMESH_COARSENING, REMESH_ATTEMPTS, REMESH_NEAR_ZERO_FRACTION, TRIAL_DEFLECTION_FACTOR,
                       TRIAL_RELATIVE_DEFLECTION, capped_deflection,
                       default_deflection, predicted_elements)
from .faces import seam_cut_faces
from .occmesh import tessellate, tessellate_in_worker
from .quadmesh import gmsh_mesh
from .seams import SEAM_MODES, cut_mesh, edges_of_faces
from .shapes import bbox_diagonal, count_faces, get_faces, load_shape, make_compound, parse_face_list

log = logging.getLogger(__name__)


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
    thickness=None,
    k_factor=0.5,
    side="auto",
    max_elements=DEFAULT_MAX_ELEMENTS,
    worker=False,
    on_wait=None,
    cut_edges=(),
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
        Chord deflection in mm; default :func:`default_deflection` of the selection's diagonal
        (a blank accurate to the outline tolerance), coarsened where a trial tessellation
        predicts more than ``max_elements`` elements.  A default tessellation that OCC folds
        (dihedral angles over :data:`FACE_FOLD_DIHEDRAL_DEG` inside a face) or fills with
        near-zero triangles (B-spline poles) is made again at a coarser deflection
        (:func:`rreo_core.meshcheck.mesh_defects`; ``info["mesh_check"]``).
    angular_deflection : float, optional
        Angular deflection in rad; default :data:`DEFAULT_ANGULAR_DEFLECTION`.
    seams : {"auto", "cut", "weld"}
        ``"auto"`` (default): cut the seams of developable faces whose seams run rim to rim
        (a full cylinder or cone frustum unrolls into its exact development), weld all
        others (a spherical cap stays an uncut disc); the rule is
        :func:`rreo_core.cad.seams.cut_seams_of_face`.  ``"cut"``: open every seam (a cap
        gets a slit from rim to pole).  ``"weld"``: keep every seam closed (a full cylinder
        face stays a tube, which no blank can represent).
    thickness : float or "auto", optional
        Sheet thickness (mm): the nodes are moved along the exact face normals to the
        sheet's neutral surface (:func:`rreo_core.cad.thickness.neutral_cad_vertices`, with
        ``k_factor`` and ``side``); "auto" measures it on the faces' solid.  Develop the
        meshes with ``develop_cad_meshes(..., neutral=info["sheet"])``.
    k_factor : float
    side : {"auto", "inner", "outer", "neutral"}
    max_elements : int
        Element cap of the default tessellation (:data:`DEFAULT_MAX_ELEMENTS`); an explicit
        ``linear_deflection`` is not capped but is still refused when it would not fit in
        memory (:class:`rreo_core.errors.MemoryLimitError`).
    worker : bool
        Run OCC's mesher (or gmsh) in a forked worker process (:func:`.worker.run_in_worker`), so
        that Ctrl-C or ``on_wait`` stop it within 0.1 s (the command line does).
    on_wait : callable, optional
        ``on_wait(elapsed_s) -> bool`` while a worker meshes (progress); True cancels
        (:class:`rreo_core.errors.Cancelled`).
    cut_edges : iterable of int
        B-rep edges of ``shape`` (1-based, FreeCAD's ``EdgeN``) to cut as seams
        (:mod:`rreo_core.cad.edgeseams`; the option ``seams="Edge12,Edge13"``), whatever
        ``seams`` says of the faces' own seams.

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
        ``exact`` (True: welded by topology with the seams cut; develop these meshes
        with :func:`develop_cad_meshes`), ``sheet`` when a thickness was given,
        ``deflection_rule`` (how the deflection was chosen:
        ``"given"``, ``"accuracy"``, ``"element cap"``), ``predicted_elements`` and
        ``mesh_check`` (the defects of each tessellation tried, OCC path).

    Raises
    ------
    CadError
        Face number out of range, unknown element type, faces that could not be meshed.
    ClosedSurfaceError
        A group of selected faces is closed (e.g. a whole solid) and ``seams="weld"`` with no
        ``cut_edges``: choose the faces.  Under ``"auto"`` and ``"cut"`` a closed group is
        passed on, and :func:`rreo_core.blank.develop` opens it along seams as it opens a
        closed mesh (the same rule for meshes and CAD).
    """
    t0 = time.perf_counter()
    if element not in ("tri", "quad"):
        raise CadError(f"element must be 'tri' or 'quad', got {element!r}")
    if seams not in SEAM_MODES:
        raise CadError(f"seams must be one of {', '.join(repr(m) for m in SEAM_MODES)}, got {seams!r}")
    numbers, fcs = get_faces(shape, faces)
    comp = make_compound(fcs)
    diag = bbox_diagonal(comp)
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
        if worker:  # gmsh has no interrupt Python reaches mid-mesh: a forked worker stops at once
            from .worker import run_in_worker

            gm = functools.partial(run_in_worker, gmsh_mesh, on_wait=on_wait, what="meshing with gmsh")
        else:
            gm = gmsh_mesh
        vertices, triangles, quads, tri_face, quad_face, edge_faces, seam_edges, ginfo = gm(
            fcs, size=size, diagonal=diag, recombine=(element == "quad")
        )
        info.update(ginfo)
        info["source"] = "gmsh"
    else:
        tess = functools.partial(tessellate_in_worker, on_wait=on_wait) if worker else tessellate
        lin, info_rule = _occ_deflection(tess, fcs, lin, ang, linear_deflection is not None, max_elements, diag)
        info.update(info_rule)
        vertices, triangles, tri_face, edge_faces, seam_edges, checks = _trusted_tessellation(
            tess, fcs, lin, ang, retry=linear_deflection is None)
        info["mesh_check"] = checks
        info["linear_deflection"] = next(c["deflection"] for c in checks if c.get("chosen"))
        quads = np.zeros((0, 4), dtype=np.int64)
        quad_face = np.zeros(0, dtype=np.int64)
        info["source"] = "occ-brepmesh"
        even = _even_size_if_closed(vertices, triangles, seams, cut_edges)
        if even is not None:
            vertices, triangles, quads, tri_face, quad_face, edge_faces, seam_edges, ginfo = gmsh_mesh(
                fcs, size=even, diagonal=diag, recombine=False)
            info.update(ginfo)
            info["source"] = "gmsh"
            info["closed_remeshed"] = True
    nf = len(fcs)
    # orientation consistency between faces (on the triangles + triangulated quads)
    qt = quads[:, [0, 1, 2, 0, 2, 3]].reshape(-1, 3)
    flip = orient_faces(np.concatenate([triangles, qt]), np.concatenate([tri_face, np.repeat(quad_face, 2)]), nf)
    if flip.any():
        log.info("flipped faces %s to agree with their neighbours", [numbers[i] for i in np.flatnonzero(flip)])
        triangles = np.where(flip[tri_face][:, None], triangles[:, ::-1], triangles)
        quads = np.where(flip[quad_face][:, None], quads[:, ::-1], quads)
    info["flipped_faces"] = [numbers[i] for i in np.flatnonzero(flip)]
    cut_edges = [int(k) for k in cut_edges]
    user_seams, chains = np.zeros((0, 2), dtype=np.int64), []
    if cut_edges:  # on the exact nodes, before a thickness moves them
        from .edgeseams import brep_edge_chains

        chains = brep_edge_chains(shape, cut_edges, vertices, triangles, quads, info["linear_deflection"], diag)
        user_seams = np.concatenate(chains)
    if thickness is not None:  # on the welded nodes, before the seams are cut: one normal per node
        from .thickness import neutral_cad_vertices

        vertices, info["sheet"] = neutral_cad_vertices(shape, fcs, vertices, [triangles, quads], [tri_face, quad_face],
                                                       thickness=thickness, k_factor=k_factor, side=side, diagonal=diag)
    if seams == "weld" or len(seam_edges) == 0:
        cut_face = np.zeros(nf, dtype=bool)
    elif seams == "cut":
        cut_face = np.ones(nf, dtype=bool)
    else:
        cut_face = seam_cut_faces(fcs)
    seam_edges = edges_of_faces(seam_edges, [triangles, quads], [tri_face, quad_face], cut_face)
    seam_edges = np.concatenate([seam_edges.reshape(-1, 2), user_seams]) if len(user_seams) else seam_edges
    info["seam_brep_edges_cut"] = cut_edges
    info["seam_brep_polylines"] = [vertices[chain_order(c)] for c in chains]  # for the blank's "cuts"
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
        if seams == "weld" and not len(cut_edges) and len(m.boundary_halfedges()) == 0:
            raise ClosedSurfaceError(
                f"faces {_ranges(members)} form a closed surface (no boundary), it cannot be "
                "flattened with its seams welded: choose the faces to develop (e.g. --faces 1,3; list them "
                "with `rreo faces FILE`), or let the seams be cut (--seams auto)"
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
    # welded by topology, oriented, seams cut: develop_cad_meshes (a position weld
    # would close the cut seams again)
    info["exact"] = True
    info["n_vertices"] = int(sum(m.n_vertices for m in meshes))
    info["n_triangles"] = int(sum(len(m.triangles) for m in meshes))
    info["n_quads"] = int(sum(len(m.quads) for m in meshes))
    info["time_s"] = time.perf_counter() - t0
    return meshes, info


def _even_size_if_closed(vertices, triangles, seams, cut_edges):
    """The element size (mm) to mesh a closed selection again at, evenly; None to keep OCC's mesh.

    OCC meshes a sphere along its parameters: fans of needles at the poles and rows that
    narrow towards them.  A closed selection is opened by a slit and relief cuts, and a dart
    tip in such a row puts the strain into a few needles; an even mesh of alike triangles
    serves the relief loop better.  The size keeps the element count, at most
    :data:`rreo_core.remesh.CLOSED_MAX_ELEMENTS` (the loop's time)
    (:func:`rreo_core.remesh.closed_even_size`).  Without gmsh (an optional dependency) OCC's
    mesh is kept.
    """
    import importlib.util

    if seams not in ("auto", "cut") or len(cut_edges) or len(triangles) == 0 or importlib.util.find_spec("gmsh") is None:
        return None
    return closed_even_size(vertices, triangles) if closed_surface(vertices, triangles) else None


def _occ_deflection(tessellate, faces, lin, ang, given, max_elements, diagonal):
    """The deflection to mesh at and how it was chosen, from a trial tessellation.

    The trial (at :data:`TRIAL_DEFLECTION_FACTOR` times ``lin``, about a tenth of the elements,
    or :data:`TRIAL_RELATIVE_DEFLECTION` of the diagonal if coarser) predicts the element count;
    a default deflection is coarsened to ``max_elements``, and meshing or flattening that would
    not fit in memory is refused before it starts.
    """
    trial = max(lin * TRIAL_DEFLECTION_FACTOR, TRIAL_RELATIVE_DEFLECTION * diagonal)
    _, t_tris, *_ = tessellate(faces, trial, ang)
    rule = "given" if given else "accuracy"
    if not given:
        capped = capped_deflection(lin, len(t_tris), trial, max_elements)
        if capped > lin:
            log.warning("default deflection %.3g mm would give about %d elements: coarsened to %.3g mm "
                        "(the element cap %d; max_elements lifts it)", lin,
                        predicted_elements(len(t_tris), trial, lin), capped, max_elements)
            rule = "element cap"
        lin = capped
    n = predicted_elements(len(t_tris), trial, lin)
    check_memory(n, mesh_bytes(n), "meshing")
    check_memory(n, solve_bytes(n), "flattening")
    return lin, {"deflection_rule": rule, "predicted_elements": int(round(n))}


def _trusted_tessellation(tessellate, faces, lin, ang, retry):
    """OCC's tessellation at ``lin``, made again coarser while it has folds or many near-zero
    triangles (over :data:`REMESH_NEAR_ZERO_FRACTION` of them).

    Returns :func:`tessellate`'s arrays of the first clean tessellation (or of the finest, when
    none is clean) and, per attempt, its deflection and defects
    (:meth:`rreo_core.meshcheck.MeshDefects.to_dict`, ``chosen`` on the one returned).
    """
    first, checks = None, []
    for k in range(1 + (REMESH_ATTEMPTS if retry else 0)):  # a few attempts at most
        d = lin * REMESH_COARSENING**k
        out = tessellate(faces, d, ang)
        vertices, triangles, tri_face = out[:3]
        found = mesh_defects(SurfaceMesh(vertices, triangles), fold_limit_deg=FACE_FOLD_DIHEDRAL_DEG,
                             edge_mask=lambda a, b: tri_face[a] == tri_face[b])
        rec = {"deflection": d, **found.to_dict()}
        checks.append(rec)
        first = first or (out, rec)
        if rec["folded_edges"] == 0 and rec["near_zero"] <= REMESH_NEAR_ZERO_FRACTION * len(triangles):
            rec["chosen"] = True
            return (*out, checks)
        log.warning("the tessellation at %.3g mm has %s%s", d, found.describe(),
                    ": meshing again more coarsely" if retry and k < REMESH_ATTEMPTS else "")
    # defects at every deflection stay where the face itself is creased or pinched: keep the
    # finest tessellation, the certificate names the places if the blank folds there
    out, rec = first
    rec["chosen"] = True
    return (*out, checks)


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
        True: develop the meshes with :func:`develop_cad_meshes`, so the cut seams
        stay open.
    """
    shape = load_shape(path)
    if isinstance(faces, str):
        faces = parse_face_list(faces, count_faces(shape))
    meshes, info = mesh_faces(shape, faces, **mesh_options)
    info["path"] = os.fspath(path)
    info["n_faces_in_file"] = count_faces(shape)
    return meshes, info


def develop_cad_meshes(meshes, *, repair=False, seam_polylines=None, **options):
    """Develop meshes of a CAD tessellation: :func:`rreo_core.blank.develop` without repair.

    Meshes from :func:`mesh_faces` (and from FreeCAD's adapter) are welded by topology,
    oriented, and cut open along the seams of developable faces.  The engine's mesh repair
    welds by position and would close those cuts again (a full cylinder face would become a
    tube that no blank can represent), so it does not run here.

    Parameters
    ----------
    meshes : SurfaceMesh or list of SurfaceMesh
    repair : bool
        False (the default) for every mesh of the CAD path; True only to run the repair on
        purpose (a mesh that was not made by this package).
    seam_polylines : list of (k, 3) float, optional
        The user's B-rep seams, cut while meshing (``info["seam_brep_polylines"]`` of
        :func:`mesh_faces`): they join the blank's ``cuts`` (:func:`rreo_core.cuts.polyline_records`).
    **options
        The other keyword arguments of :func:`rreo_core.blank.develop` (``theta``, ``nu``,
        ``tol``, ``max_iter``, ``init``, ``force``, ``sources``, ``progress``...).

    Returns
    -------
    rreo_core.blank.Blank
    """
    opts = options.get("options")
    seams = options.get("seams", getattr(opts, "seams", None))
    if not (isinstance(seams, str) and re.fullmatch(SEAM_BREP_PATTERN, seams)):
        return develop(meshes, repair=bool(repair), **options)
    # the user's B-rep edges were cut while meshing (mesh_faces' cut_edges): nothing else is
    options["seams"] = "none"
    try:
        blank = develop(meshes, repair=bool(repair), **options)
    except QualityError as exc:
        if exc.blank is not None:
            exc.blank.options["seams"] = seams
        raise
    blank.options["seams"] = seams
    if seam_polylines:
        from ..cuts import polyline_records

        seams_cut = [r for i, p in enumerate(blank.parts) for r in polyline_records(p.mesh, p.uv, seam_polylines, i)]
        blank.info["cuts"] = seams_cut + list(blank.info.get("cuts", []))
    return blank
