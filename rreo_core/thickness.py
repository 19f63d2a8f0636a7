"""Sheet thickness: move a sheet's face to its neutral surface before it is developed.

A bent sheet keeps the length of its *neutral surface*, which lies inside the material at
``K x t`` from the inner (concave) side of each bend and ``(1 - K) x t`` from its outer
(convex) side (``t`` the thickness, ``K`` the K-factor).  A bracket of 2 mm sheet developed
from its inner faces is ``(0.5 - 0) x 2 x pi / 2 ~ 1.6`` mm short per 90 degree bend at
K = 0.5; from its outer faces as much too long.

:func:`neutral_surface` moves every vertex of a surface mesh into the material along its
normal: by ``K t`` where the surface is concave (its centre of curvature lies away from the
material), by ``(1 - K) t`` where it is convex, and on planar regions by the harmonic
interpolation of those offsets (a constant where all bends agree, so that a flange keeps
its development exactly).  The normals are the area-weighted vertex normals of the mesh,
or exact ones from the CAD path (:mod:`rreo_core.cad.thickness`).  The material side comes
from the caller: behind the normals for faces of a solid (their normals point out of the
material), or from ``side`` ("inner" / "outer") and the sign of the integrated mean
curvature for a mesh or shell that is one side of the sheet.

>>> import numpy as np
>>> from rreo_core.mesh import SurfaceMesh
>>> a = np.linspace(0, np.pi / 2, 33)
>>> ring = np.stack([10 * np.cos(a), 10 * np.sin(a)], axis=1)   # the inner side, R = 10
>>> v = np.concatenate([np.column_stack([ring, np.zeros(33)]), np.column_stack([ring, np.full(33, 30.0)])])
>>> i = np.arange(32)
>>> tri = np.concatenate([np.stack([i, i + 1, i + 34], 1), np.stack([i, i + 34, i + 33], 1)])
>>> out, info = neutral_surface(SurfaceMesh(v, tri), 2.0, 0.44, "inner")
>>> round(float(np.linalg.norm(out[16, :2])), 3), info["detected"]
(10.88, 'inner')
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from .errors import ThicknessError
from .mesh import SurfaceMesh

#: The sides of a sheet a surface can be (``side`` option); "auto" is resolved by the caller.
SIDES = ("inner", "outer", "neutral")
#: A vertex is on a planar region when its mean curvature |H| x the part's diagonal is below
#: this: on a planar patch the estimate is zero or rounding noise, on the gentlest formed
#: panel (R = 10 m over 1 m) about 0.07.
PLANAR_CURVATURE_REL = 1e-6
#: An element whose area shrinks below this fraction of its area on the given surface is
#: warned about: the offset exceeds half its radius of curvature (a flipped element, the
#: offset beyond the radius, is refused).
SHRINK_WARNING = 0.5


def vertex_normals(mesh: SurfaceMesh) -> np.ndarray:
    """(n, 3) float unit vertex normals, the area-weighted mean of the element normals.

    Each element contributes its vector area (triangles ``(b - a) x (c - a) / 2``, quads the
    Newell area ``(c - a) x (d - b) / 2``), so large elements weigh more and the normal of a
    vertex between a plane and a bend is the tangent plane's.  Unused vertices get zero.

    On the boundary the mean is one-sided: it is the normal half an element inside, tilted
    by half the element's bend, which would move a curved rim sideways by ``offset x tilt``.
    Such a normal is reflected about the mean normal of the interior vertices it shares an
    element with (``2 n_b - mean(n_j)``, the linear extrapolation to the rim), in the
    direction across the rim only (along the rim both sides are there): exact on a strip of
    a cylinder or cone, nothing on planar rims.  Rim vertices with no interior vertex in
    their elements are then extrapolated from the corrected rim.
    """
    v = mesh.vertices
    acc = np.zeros_like(v)
    for el, (i, j, k, l) in ((mesh.triangles, (0, 1, 0, 2)), (mesh.quads, (0, 2, 1, 3))):
        if len(el) == 0:
            continue
        va = 0.5 * np.cross(v[el[:, j]] - v[el[:, i]], v[el[:, l]] - v[el[:, k]])
        for c in range(el.shape[1]):  # one per corner of the element type
            np.add.at(acc, el[:, c], va)
    n = _unit(acc)
    bhe = mesh.boundary_halfedges()
    rim = np.zeros(len(v), dtype=bool)
    rim[bhe.ravel()] = True
    tangent = np.zeros_like(v)  # along the rim at each rim vertex
    step = v[bhe[:, 1]] - v[bhe[:, 0]]
    np.add.at(tangent, bhe[:, 0], step)
    np.add.at(tangent, bhe[:, 1], step)
    across = _unit(np.cross(_unit(tangent), n))  # in the surface, square to the rim
    pairs = mesh.node_pairs[0]  # vertices sharing an element (quad diagonals too)
    a, b = np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]])
    known = ~rim
    for _ in range(2):  # rim vertices beside the interior, then corners beside those
        inner = ~known[a] & known[b]
        mean = np.zeros_like(v)
        np.add.at(mean, a[inner], n[b[inner]])
        fix = np.flatnonzero(np.linalg.norm(mean, axis=1) > 0)
        tilt = np.einsum("ij,ij->i", n[fix] - _unit(mean[fix]), across[fix])
        n[fix] = _unit(n[fix] + tilt[:, None] * across[fix])
        known[fix] = True
    return n


def _unit(x):
    n = np.linalg.norm(x, axis=1, keepdims=True)
    return np.divide(x, n, out=np.zeros_like(x), where=n > 0)


def _element_vector_areas(vertices, mesh):
    t, q = mesh.triangles, mesh.quads
    v = vertices
    return (np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]),
            np.cross(v[q[:, 2]] - v[q[:, 0]], v[q[:, 3]] - v[q[:, 1]]))


def mean_curvature(mesh: SurfaceMesh, normals: np.ndarray) -> np.ndarray:
    """(n,) float signed mean curvature of each vertex along ``normals`` (1/mm), estimated.

    The mean over the vertex's edges ``(i, j)`` of the normal curvature along the edge,
    ``-(n_j - n_i) . (x_j - x_i) / |x_j - x_i|^2`` (exact on a sphere with exact normals):
    positive where the surface bends towards its normal (the centre of curvature on the
    normal's side), e.g. ``-1/R`` on a sphere with outward normals, zero on a plane.  It needs
    no angles, so slivers (the seam and pole rows of a CAD tessellation) do not upset it; the
    offset needs only its sign and whether it vanishes.
    """
    v = mesh.vertices
    n = np.asarray(normals, dtype=float)
    e = mesh.edge_table[0]
    d = v[e[:, 1]] - v[e[:, 0]]
    len2 = np.einsum("ij,ij->i", d, d)
    k = -np.einsum("ij,ij->i", n[e[:, 1]] - n[e[:, 0]], d) / np.where(len2 > 0, len2, 1.0)
    k[len2 <= 0] = 0.0
    ends = e.ravel()
    total = np.bincount(ends, weights=np.repeat(k, 2), minlength=len(v))
    count = np.bincount(ends, minlength=len(v))
    return np.divide(total, count, out=np.zeros(len(v)), where=count > 0)


def _harmonic_fill(mesh, values, known):
    """``values`` kept where ``known``, harmonic (graph Laplacian) elsewhere.

    A component without any known vertex keeps ``values`` there (a tiny pull towards them
    keeps the system regular).
    """
    edges = mesh.edge_table[0]
    i, j = edges[:, 0], edges[:, 1]
    n = mesh.n_vertices
    A = sp.coo_matrix((np.ones(2 * len(i)), (np.concatenate([i, j]), np.concatenate([j, i]))), shape=(n, n)).tocsr()
    deg = np.asarray(A.sum(axis=1)).ravel()
    L = sp.diags(deg) - A
    free = np.flatnonzero(~known)
    fixed = np.flatnonzero(known)
    pull = 1e-9 * max(float(deg.mean()), 1.0)
    Lff = L[free][:, free] + pull * sp.identity(len(free), format="csr")
    rhs = pull * values[free]
    if len(fixed):
        rhs = rhs - L[free][:, fixed] @ values[fixed]
    out = values.copy()
    out[free] = spsolve(Lff.tocsc(), rhs)
    return out


def neutral_surface(mesh: SurfaceMesh, thickness: float, k_factor: float, side: str, *, normals=None,
                    material=None):
    """The vertices of ``mesh`` moved to the neutral surface of a sheet of ``thickness``.

    Parameters
    ----------
    mesh : SurfaceMesh
        One side of the sheet (or its neutral surface, ``side="neutral"``), mm, consistently
        oriented.
    thickness : float
        Sheet thickness ``t`` (mm, > 0).
    k_factor : float
        Position of the neutral surface in the bends, as a fraction of ``t`` from the inner
        side (0 <= K <= 1).
    side : {"inner", "outer", "neutral"}
        What the surface is where it bends; used only when ``material`` is None.  "inner":
        the material lies away from the centres of curvature; "outer": towards them (the
        sign of the area-integrated mean curvature decides for the whole surface, so a
        reverse bend, whose face is on the other side, gets the other offset).
    normals : (n, 3) float, optional
        Unit vertex normals (exact ones from the CAD path); default :func:`vertex_normals`.
    material : {+1, -1}, optional
        The material lies along (+1) or against (-1) ``normals``: -1 for faces of a solid,
        whose normals point out of it.  Default: from ``side``.

    Returns
    -------
    vertices : (n, 3) float
        The neutral surface (same elements as ``mesh``).
    info : dict
        ``thickness``, ``k_factor``, ``side``, ``detected`` ("inner", "outer", "inner and
        outer" or "flat": what the faces are in their bends), ``offset_inner`` (K t) and
        ``offset_outer`` ((1 - K) t), ``offset_min`` / ``offset_max`` (mm, applied),
        ``area_selected`` and ``area_neutral`` (mm^2), ``warnings``.

    Raises
    ------
    ThicknessError
        The offset folds the sheet (it exceeds a radius of curvature on the concave side:
        thickness, side or units are wrong), or the mesh is not consistently oriented.
    """
    t, k = float(thickness), float(k_factor)
    if not (np.isfinite(t) and t > 0):
        raise ThicknessError(f"thickness must be a positive length in mm, got {thickness!r}")
    if not (0.0 <= k <= 1.0):
        raise ThicknessError(f"k_factor must be in [0, 1], got {k_factor!r}")
    if side not in SIDES:
        raise ThicknessError(f"side must be one of {', '.join(map(repr, SIDES))}, got {side!r}")
    v = mesh.vertices
    info = {"thickness": t, "k_factor": k, "side": side, "offset_inner": k * t, "offset_outer": (1.0 - k) * t,
            "area_selected": mesh.area(), "warnings": []}
    if side == "neutral" and material is None:
        info.update(detected="neutral", offset_min=0.0, offset_max=0.0, area_neutral=info["area_selected"])
        return v.copy(), info
    if not mesh.consistently_oriented:
        raise ThicknessError("the surface is not consistently oriented, so it has no one material side: "
                             "repair it first (repair=True)")
    n = vertex_normals(mesh) if normals is None else _unit(np.asarray(normals, dtype=float))
    h = mean_curvature(mesh, n)
    used = mesh.used_vertices
    curved = used & (np.abs(h) * mesh.scale() > PLANAR_CURVATURE_REL)
    if material is None:
        at = np.zeros(len(v))
        for el, a in zip((mesh.triangles, mesh.quads), mesh.element_areas()):
            np.add.at(at, el.ravel(), np.repeat(a / el.shape[1], el.shape[1]))
        integral = float(np.sum(at * h))
        bend = 1.0 if integral > 0 else -1.0  # the centres of curvature lie mostly on this side of the normals
        material = -bend if side == "inner" else bend
    s = float(np.sign(material)) or -1.0
    towards = s * h > 0  # the centre of curvature on the material's side: the convex face of a bend
    dist = np.full(len(v), k * t)
    dist[curved & towards] = (1.0 - k) * t
    if side == "neutral":
        dist[:] = 0.0
    elif (~curved & used).any() and curved.any():
        dist = _harmonic_fill(mesh, dist, curved | ~used)
    out = v + (s * dist)[:, None] * n
    before = _element_vector_areas(v, mesh)
    after = _element_vector_areas(out, mesh)
    dots = np.concatenate([np.einsum("ij,ij->i", a, b) for a, b in zip(before, after)])
    size0 = np.concatenate([np.einsum("ij,ij->i", a, a) for a in before])
    folded = int(np.count_nonzero((dots <= 0) & (size0 > 0)))  # zero-area elements have no orientation
    if folded:
        raise ThicknessError(
            f"moving the surface {dist.max():.4g} mm into the material folds {folded} element(s): the offset "
            "exceeds the radius of curvature on the concave side there; check the thickness, the side "
            "(inner / outer) and the units"
        )
    shrunk = int(np.count_nonzero((dots < SHRINK_WARNING * size0) & (size0 > 0)))
    if shrunk:
        info["warnings"].append(f"the neutral-surface offset shrinks {shrunk} element(s) to less than "
                                f"{SHRINK_WARNING:g} of their area: it exceeds half their radius of curvature")
    kinds = {bool(x) for x in towards[curved]}
    info["detected"] = ("flat" if not kinds else "inner and outer" if len(kinds) == 2
                        else "outer" if kinds == {True} else "inner")
    info["offset_min"] = float(dist[used].min())
    info["offset_max"] = float(dist[used].max())
    info["area_neutral"] = SurfaceMesh(out, mesh.triangles, mesh.quads).area()
    return out, info


def to_neutral(mesh: SurfaceMesh, thickness, k_factor: float, side: str, *, outward: bool = False, where: str = ""):
    """A mesh moved to its neutral surface, for :func:`rreo_core.blank.develop` (the mesh path).

    Parameters
    ----------
    thickness : float or "auto"
        "auto" is refused: a mesh has no solid to measure (the CAD path measures it).
    side : {"auto", "inner", "outer", "neutral"}
        "auto" needs ``outward``.
    outward : bool
        The mesh is made of faces of a solid, oriented out of it (a CAD tessellation): the
        material lies behind the normals whatever ``side`` says for "auto".
    where : str
        Prefix of error messages (the input's name).

    Returns
    -------
    mesh : SurfaceMesh
    info : dict
        As :func:`neutral_surface`.
    """
    if thickness == "auto":
        raise ThicknessError(f"{where}thickness='auto' measures the solid the faces belong to, and a mesh has no "
                             "solid: give the thickness in mm (--thickness 2)")
    if side == "auto" and not outward:
        raise ThicknessError(f"{where}a mesh does not say which side of the sheet it is: give side='inner', "
                             "'outer' or 'neutral' (--side)")
    material = -1.0 if side == "auto" else None
    v, info = neutral_surface(mesh, thickness, k_factor, "inner" if side == "auto" else side, material=material)
    info["side"] = side
    return SurfaceMesh(v, mesh.triangles, mesh.quads), info


def merge_records(records) -> dict:
    """One record of the neutral surfaces of several meshes (areas summed, sides joined)."""
    if len(records) == 1:
        return dict(records[0])
    out = dict(records[0])
    for key in ("area_selected", "area_neutral"):
        out[key] = float(sum(r[key] for r in records))
    out["offset_min"] = float(min(r["offset_min"] for r in records))
    out["offset_max"] = float(max(r["offset_max"] for r in records))
    out["detected"] = ", ".join(dict.fromkeys(r["detected"] for r in records))
    out["warnings"] = [w for r in records for w in r.get("warnings", [])]
    return out
