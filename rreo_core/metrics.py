"""Distortion measures of a flat map, computed on the original elements.

- Area distortion, paper eq. (13): ``D_area = sum_k w_k ((A''_k - A_k) / A_k)^2`` with
  ``w_k = A_k / sum A``.
- Angle distortion: eq. (12) is garbled in the paper's text, so we report the mean over
  element corners of ``((alpha - beta) / beta)^2`` (``angle_distortion``) and the mean
  ``|alpha - beta|`` in degrees (``angle_error_deg``), alpha flat, beta 3D.
- RMS relative edge-length error, max |area strain|, flipped elements (the package's one
  definition: :func:`flipped_elements`), blank area / surface area, and per boundary loop
  its 3D and 2D length.
"""

from __future__ import annotations

import numpy as np

from .mesh import SurfaceMesh
from .mesh import chunks as _chunks


#: Flat signed areas (and quad corner areas) must exceed this fraction of the mean absolute
#: flat element area to count as positive (dimensionless): :func:`flipped_elements`.
FLIP_REL_AREA = 1e-12
#: An element is degenerate in 3D when twice its area over its longest edge squared is below
#: this; such an element may have zero flat area without counting as flipped.  The value of
#: ``rreo_core.repair.DEGENERATE_REL_HEIGHT`` (the elements repair drops).
DEGENERATE_REL_HEIGHT = 1e-6
#: The robust maximum of a per-element figure (:func:`robust_max_abs`) is taken over the
#: elements whose 3D area is at least this fraction of the median element area: needles at a
#: hole's sharp corner and near-zero triangles at B-spline poles carry no material, yet their
#: strains reach tens of percent (up to 1962 % on a dome meshed at 0.1 mm).  A real strain peak
#: spans many elements of ordinary size and is kept.
ROBUST_MIN_AREA_FRACTION = 0.1
#: Default radius of the strain disc (:func:`disc_mean`) as a fraction of the part's bounding-box
#: diagonal, when no sheet thickness is known: 3.5 mm on a sphere of R 50, a disc of a few elements
#: of a default CAD mesh, of the order of the circles of a circle-grid strain analysis (2.5-10 mm).
STRAIN_RADIUS_FRACTION = 0.02
#: What ``max_area_strain`` of a blank is, in its JSON (:func:`disc_max_abs`).
STRAIN_FIGURE = ("|A_flat / A_3d - 1| of the disc of strain_radius (mm) around each element (area-weighted "
                 f"mean), largest over the elements of at least {ROBUST_MIN_AREA_FRACTION:g} x the median area")
#: Rows of :func:`disc_mean` per chunk: its memory is these rows times the elements in a disc.
DISC_CHUNK_ROWS = 20_000
#: :func:`disc_max_abs` first averages the discs of this many elements of largest |value|: the
#: largest of those bounds from below the maximum, and only the discs that hold an element above
#: that bound can exceed it.
DISC_SEED_ROWS = 32
#: :func:`disc_max_abs` is exact above this |area strain| and may report less below it: the
#: rounding noise of an exact development (1e-16 .. 1e-12) would otherwise put every element's
#: disc in question (a million-element plate: minutes instead of a second).
DISC_EXACT_FLOOR = 1e-9


def _edge_vectors(c):
    """(k, m) ``c[i + 1] - c[i]`` (cyclic) of one coordinate of (k, m) polygon corners."""
    e = np.empty_like(c)
    np.subtract(c[1:], c[:-1], out=e[:-1])
    np.subtract(c[:1], c[-1:], out=e[-1:])
    return e


def _corner_angles_soa(C):
    """(k, m) unsigned interior corner angles of polygons given as per-coordinate (k, m) arrays.

    With the edge vectors ``E_i = c_{i+1} - c_i`` the corner's vectors are ``-E_{i-1}`` and
    ``E_i``: the dot product is ``0.0 - (E_{i-1} . E_i)`` and the cross product is negated,
    which are exact in IEEE arithmetic (the ``0.0 -`` keeps a zero dot product ``+0``), so
    the angles are those of the two difference vectors, bit for bit, with half the work.
    """
    E = [_edge_vectors(c) for c in C]
    P = [np.concatenate((e[-1:], e[:-1])) for e in E]
    dot = P[0] * E[0]
    for p, e in zip(P[1:], E[1:]):
        dot += p * e
    dot = np.subtract(0.0, dot, out=dot)
    if len(C) == 2:
        cr = np.abs(P[0] * E[1] - P[1] * E[0])
    else:
        cx = P[1] * E[2] - P[2] * E[1]
        cy = P[2] * E[0] - P[0] * E[2]
        cz = P[0] * E[1] - P[1] * E[0]
        cx *= cx
        cy *= cy
        cz *= cz
        cx += cy
        cx += cz
        cr = np.sqrt(cx, out=cx)
    return np.arctan2(cr, dot, out=dot)


def _columns(a):
    """The coordinate columns of an (n, d) array as d contiguous (n,) arrays."""
    return [np.ascontiguousarray(a[:, d]) for d in range(a.shape[1])]


def _gather(cols, el):
    """Per-coordinate (k, c) gathers of the nodes of the (c, k) elements ``el``."""
    elT = np.ascontiguousarray(el.T)
    return [c[elT] for c in cols]


def _twice_signed_area(X, Y):
    """(c,) twice the signed flat area of (k, c) triangles / quads (diagonal cross product)."""
    if X.shape[0] == 3:
        return (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0])
    return (X[2] - X[0]) * (Y[3] - Y[1]) - (X[3] - X[1]) * (Y[2] - Y[0])


def _flip_margin(X, Y, C, a2x2):
    """(c,) the flat area that must be positive for an element of one chunk not to be flipped.

    Triangles: the signed flat area.  Quads: the smallest of the signed flat area and the flat
    corner areas ``(next - p) x (prev - p) / 2`` at the corners that are convex in 3D (about
    the Newell normal); a corner concave in 3D may stay concave.  ``C`` are the 3D
    coordinates, ``a2x2`` :func:`_twice_signed_area`.
    """
    k = X.shape[0]
    s = 0.5 * a2x2
    if k == 3:
        return s
    nrm = [sum(C[(d + 1) % 3][i] * C[(d + 2) % 3][(i + 1) % k] - C[(d + 2) % 3][i] * C[(d + 1) % 3][(i + 1) % k]
               for i in range(k)) for d in range(3)]
    for i in range(k):  # over the four corners
        nx_, pv = (i + 1) % k, (i - 1) % k
        c2 = (X[nx_] - X[i]) * (Y[pv] - Y[i]) - (Y[nx_] - Y[i]) * (X[pv] - X[i])
        a = [C[d][nx_] - C[d][i] for d in range(3)]
        b = [C[d][pv] - C[d][i] for d in range(3)]
        c3 = sum((a[(d + 1) % 3] * b[(d + 2) % 3] - a[(d + 2) % 3] * b[(d + 1) % 3]) * nrm[d] for d in range(3))
        s = np.where(c3 > 0, np.minimum(s, 0.5 * c2), s)
    return s


def _longest_edge_sq(C):
    """(c,) squared length of the longest edge of (k, c) polygons given per coordinate."""
    E = [_edge_vectors(c) for c in C]
    return (sum(e * e for e in E)).max(axis=0, initial=0.0)


def _is_flipped(margin, area_2d, area_3d, lmax_sq):
    """(m,) bool from the flip margins of all elements: see :func:`flipped_elements`."""
    finite = np.abs(area_2d[np.isfinite(area_2d)])
    tol = FLIP_REL_AREA * (finite.mean() if finite.size else 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        deg3d = ~(2 * area_3d / lmax_sq >= DEGENERATE_REL_HEIGHT)
    return (margin < -tol) | ((margin <= tol) & ~deg3d) | ~np.isfinite(margin)


def flipped_elements(mesh: SurfaceMesh, uv) -> np.ndarray:
    """(m,) bool: elements whose flat image is inverted, collapsed or folded (triangles first, then quads).

    The one definition of a flipped element, used by :func:`distortion` (``"flipped"``), the
    quality certificate and the solver's choice of start.  A triangle is flipped when its
    signed flat area is not positive; a quad when its signed flat area, or the flat area of
    a corner that is convex in 3D, is not positive (inverted, bow-tied or folded).
    "Positive" means above ``FLIP_REL_AREA`` times the mean absolute flat element area.
    Elements degenerate already in 3D (:data:`DEGENERATE_REL_HEIGHT`) may have zero flat
    area but must not be negative.  An element with a non-finite flat position is flipped.
    """
    UV, V = _columns(np.asarray(uv, dtype=float)), _columns(mesh.vertices)
    m = mesh.n_elements
    margin, a2, lmax_sq = np.empty(m), np.empty(m), np.empty(m)
    for _, el, first in mesh.element_blocks():
        for s in _chunks(len(el)):
            out = slice(first + s.start, first + s.stop)
            X, Y = _gather(UV, el[s])
            C = _gather(V, el[s])
            a2x2 = _twice_signed_area(X, Y)
            a2[out] = 0.5 * a2x2
            margin[out] = _flip_margin(X, Y, C, a2x2)
            lmax_sq[out] = _longest_edge_sq(C)
    return _is_flipped(margin, a2, np.concatenate(mesh.element_areas()), lmax_sq)


def _principal_stretches(F00, F01, F10, F11):
    """Closed-form singular values (s1 >= s2 >= 0) of batched 2x2 matrices."""
    a = F00 * F00 + F01 * F01 + F10 * F10 + F11 * F11
    det = F00 * F11 - F01 * F10
    disc = np.sqrt(np.maximum(a * a - 4.0 * det * det, 0.0))
    s1 = np.sqrt(np.maximum(0.5 * (a + disc), 0.0))
    s2 = np.sqrt(np.maximum(0.5 * (a - disc), 0.0))
    return s1, s2


def element_strains(mesh: SurfaceMesh, uv, rest_blocks):
    """Per-element strains of the flat map relative to the rest shapes.

    Parameters
    ----------
    mesh : SurfaceMesh
    uv : (n, 2) float
    rest_blocks : list of (m, k, 2) float
        Rest shapes per element block (``rreo_core.local.rest_shapes``).

    Returns
    -------
    area : (m,) float
        ``A_flat / A_3d - 1`` (A_3d: triangle area, quad Newell area).
    major, minor : (m,) float
        Principal stretches minus one of the deformation gradient (at the quad centre).
    """
    m = mesh.n_elements
    area, major, minor = np.empty(m), np.empty(m), np.empty(m)
    a3_all = np.concatenate(mesh.element_areas())
    UV = _columns(np.asarray(uv))
    for (name, el, first), rest in zip(mesh.element_blocks(), rest_blocks):
        for s in _chunks(len(el)):
            out = slice(first + s.start, first + s.stop)
            X, Y = _gather(UV, el[s])
            a2 = 0.5 * _twice_signed_area(X, Y)
            a3 = a3_all[out]
            with np.errstate(divide="ignore", invalid="ignore"):
                area[out] = np.where(a3 > 0, a2 / a3 - 1.0, 0.0)
            RX, RY = rest[s, :, 0].T, rest[s, :, 1].T
            if name == "tri":
                d = [(RX[1] - RX[0], RY[1] - RY[0]), (RX[2] - RX[0], RY[2] - RY[0])]
                e = [(X[1] - X[0], Y[1] - Y[0]), (X[2] - X[0], Y[2] - Y[0])]
            else:  # centre of the bilinear map: the two mid-line vectors
                d = [(0.5 * (RX[1] + RX[2] - RX[0] - RX[3]), 0.5 * (RY[1] + RY[2] - RY[0] - RY[3])),
                     (0.5 * (RX[2] + RX[3] - RX[0] - RX[1]), 0.5 * (RY[2] + RY[3] - RY[0] - RY[1]))]
                e = [(0.5 * (X[1] + X[2] - X[0] - X[3]), 0.5 * (Y[1] + Y[2] - Y[0] - Y[3])),
                     (0.5 * (X[2] + X[3] - X[0] - X[1]), 0.5 * (Y[2] + Y[3] - Y[0] - Y[1]))]
            # F = [e1 e2] [d1 d2]^-1 (columns)
            det = d[0][0] * d[1][1] - d[1][0] * d[0][1]
            ok = np.abs(det) > 0
            inv = 1.0 / np.where(ok, det, 1.0)
            i00, i01, i10, i11 = d[1][1] * inv, -d[1][0] * inv, -d[0][1] * inv, d[0][0] * inv
            F00 = e[0][0] * i00 + e[1][0] * i10
            F01 = e[0][0] * i01 + e[1][0] * i11
            F10 = e[0][1] * i00 + e[1][1] * i10
            F11 = e[0][1] * i01 + e[1][1] * i11
            s1, s2 = _principal_stretches(F00, F01, F10, F11)
            major[out] = np.where(ok, s1 - 1.0, 0.0)
            minor[out] = np.where(ok, s2 - 1.0, 0.0)
    return area, major, minor


def robust_max_abs(values, areas, min_area_fraction: float = ROBUST_MIN_AREA_FRACTION) -> float:
    """Largest |value| over the elements that carry area: the one robust maximum of the package.

    Parameters
    ----------
    values : (m,) float
        A per-element figure (area strain).
    areas : (m,) float
        The elements' 3D areas.
    min_area_fraction : float
        Elements below this fraction of the median area are left out
        (:data:`ROBUST_MIN_AREA_FRACTION`); at least one element always counts.

    Returns
    -------
    float
        0 for no elements.

    >>> robust_max_abs([0.01, -0.02, 5.0], [1.0, 1.0, 1e-6])
    0.02
    """
    v = np.abs(np.asarray(values, dtype=float))
    a = np.asarray(areas, dtype=float)
    if v.size == 0:
        return 0.0
    keep = carrying(a, min_area_fraction)
    return float(v[keep].max()) if keep.any() else float(v.max())


def carrying(areas, min_area_fraction: float = ROBUST_MIN_AREA_FRACTION) -> np.ndarray:
    """(m,) bool: the elements that carry area, those the robust maximum counts
    (``min_area_fraction`` of the median area or more; :data:`ROBUST_MIN_AREA_FRACTION`)."""
    a = np.asarray(areas, dtype=float)
    return a >= min_area_fraction * float(np.median(a)) if a.size else np.zeros(0, dtype=bool)


def element_centres(mesh: SurfaceMesh) -> np.ndarray:
    """(m, 3) float: the mean of each element's corners (triangles first, then quads)."""
    out = [mesh.vertices[el].mean(axis=1) for _, el, _ in mesh.element_blocks()]
    return np.concatenate(out) if out else np.zeros((0, 3))


def disc_mean(points, values, weights, radius, rows=None, tree=None) -> np.ndarray:
    """Weighted mean of a per-element figure over the disc of ``radius`` around each element.

    The disc of element ``i`` holds the elements whose point (centre) is within ``radius`` of
    ``points[i]`` in 3D, ``i`` itself included: on a surface whose curvature radius is large
    against ``radius`` that is the geodesic disc.  With ``weights`` the 3D areas, the mean of
    the area strain is the relative area change of the disc as a whole, a figure that does
    not grow as the elements shrink around a strain concentration (a cut's tip).

    Parameters
    ----------
    points : (m, 3) float
        Element centres (:func:`element_centres`).
    values, weights : (m,) float
    radius : float
        Disc radius (same unit as ``points``); 0 gives ``values`` itself.
    rows : (r,) int, optional
        Only these elements' discs (default all).
    tree : scipy.spatial.cKDTree, optional
        Of ``points``, when the caller has one.

    Returns
    -------
    (r,) float
        ``values[i]`` where the disc's weights sum to 0.

    >>> disc_mean([[0, 0, 0], [1, 0, 0], [5, 0, 0]], [1.0, 3.0, 7.0], [1.0, 1.0, 1.0], 1.5).tolist()
    [2.0, 2.0, 7.0]
    """
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=float)
    v = np.asarray(values, dtype=float)
    w = np.asarray(weights, dtype=float)
    rows = np.arange(len(v)) if rows is None else np.asarray(rows, dtype=np.int64)
    if not radius > 0 or not len(rows):
        return v[rows].copy()
    tree = cKDTree(points) if tree is None else tree
    wv = w * v
    out = np.empty(len(rows))
    for s in range(0, len(rows), DISC_CHUNK_ROWS):  # bounded memory: rows x disc size pairs per chunk
        chunk = rows[s:s + DISC_CHUNK_ROWS]
        pairs = cKDTree(points[chunk]).sparse_distance_matrix(tree, float(radius), output_type="ndarray")
        i, j = pairs["i"], pairs["j"]
        num = np.bincount(i, weights=wv[j], minlength=len(chunk))
        den = np.bincount(i, weights=w[j], minlength=len(chunk))
        out[s:s + len(chunk)] = np.divide(num, den, out=v[chunk].copy(), where=den > 0)
    return out


def disc_max_abs(points, values, areas, radius, min_area_fraction: float = ROBUST_MIN_AREA_FRACTION) -> float:
    """The largest |:func:`disc_mean`| over the elements that carry area (:func:`carrying`).

    The figure a strain limit applies to (``max_area_strain``): the area strain averaged over a
    disc of ``radius`` around each element, area-weighted, the largest over the elements of at
    least ``min_area_fraction`` of the median area.  ``radius`` 0 gives :func:`robust_max_abs`.
    Exact (above :data:`DISC_EXACT_FLOOR`), without averaging every disc: the mean of a disc is
    at most the largest |value| in it, so once some discs give a bound, only those holding a
    larger value are averaged.

    >>> disc_max_abs([[0, 0, 0], [1, 0, 0], [5, 0, 0]], [0.01, 0.03, -0.02], [1.0, 1.0, 1.0], 1.5)
    0.02
    """
    from scipy.spatial import cKDTree

    v = np.asarray(values, dtype=float)
    a = np.asarray(areas, dtype=float)
    if not radius > 0 or v.size == 0:
        return robust_max_abs(v, a, min_area_fraction)
    points = np.asarray(points, dtype=float)
    keep = carrying(a, min_area_fraction)
    if not keep.any():
        keep = np.ones(len(v), dtype=bool)
    tree = cKDTree(points)
    mag = np.abs(v)
    cand = np.flatnonzero(keep)
    seed = cand[np.argsort(-mag[cand], kind="stable")[:DISC_SEED_ROWS]]
    bound = float(np.abs(disc_mean(points, v, a, radius, seed, tree)).max())
    hot = np.flatnonzero(mag > max(bound, DISC_EXACT_FLOOR))
    if not len(hot):
        return bound
    near = cKDTree(points[hot]).sparse_distance_matrix(tree, float(radius), output_type="ndarray")["j"]
    rows = np.unique(near)
    rows = rows[keep[rows]]
    return max(bound, float(np.abs(disc_mean(points, v, a, radius, rows, tree)).max(initial=0.0)))


def default_strain_radius(diagonal, thickness=None) -> float:
    """The radius (mm) the max |area strain| is averaged over when the user gives none: the sheet
    ``thickness`` if known (a shell does not resolve a strain concentration shorter than the
    sheet is thick), else :data:`STRAIN_RADIUS_FRACTION` of the part's ``diagonal``."""
    if thickness is not None and float(thickness) > 0:
        return float(thickness)
    return STRAIN_RADIUS_FRACTION * float(diagonal)


def restate_strain(mesh: SurfaceMesh, result, radius) -> None:
    """Set ``result.metrics["max_area_strain"]`` to the disc figure of ``radius`` (mm,
    :func:`disc_max_abs` of ``result.area_strain``) and ``"strain_radius"`` to ``radius``."""
    result.metrics["max_area_strain"] = disc_max_abs(element_centres(mesh), result.area_strain,
                                                     np.concatenate(mesh.element_areas()), radius)
    result.metrics["strain_radius"] = float(radius)


def edge_lengths(x, edges):
    """(e,) lengths of the ``edges`` (e, 2) in the (n, d) coordinates ``x``, one coordinate at a
    time and in chunks (no (e, d) temporaries)."""
    out = np.empty(len(edges))
    cols = _columns(np.asarray(x, dtype=float))
    for s in _chunks(len(edges)):
        a, b = edges[s, 0], edges[s, 1]
        acc = None
        for c in cols:  # over the d coordinates
            t = c[a] - c[b]
            t *= t
            acc = t if acc is None else acc + t
        out[s] = np.sqrt(acc)
    return out


def _edge_length_errors(v, uv, edges):
    """(e,) 3D edge lengths and squared relative flat length errors (NaN/inf where 0)."""
    l3 = edge_lengths(v, edges)
    l2 = edge_lengths(uv, edges)
    with np.errstate(divide="ignore", invalid="ignore"):
        r2 = ((l2 - l3) / l3) ** 2
    return l3, r2


def distortion(mesh: SurfaceMesh, uv, loops=None) -> dict:
    """All distortion measures of the flat map ``uv`` (see the module docstring).

    Parameters
    ----------
    mesh : SurfaceMesh
    uv : (n, 2) float
    loops : list of (k,) int arrays, optional
        Boundary loops (``mesh.boundary_loops()`` if omitted).

    Returns
    -------
    dict
        ``d_area``, ``angle_distortion``, ``angle_error_deg``, ``edge_rms``,
        ``max_area_strain`` (robust: :func:`robust_max_abs`), ``max_area_strain_raw`` (over every
        element), ``flipped``, ``area_3d``, ``area_2d``, ``area_ratio``, ``loops``
        (list of ``{"length_3d", "length_2d"}``).
    """
    uv = np.asarray(uv, dtype=float)
    v = mesh.vertices
    V, UV = _columns(v), _columns(uv)
    m = mesh.n_elements
    a3 = np.concatenate(mesh.element_areas())
    a2 = np.empty(m)
    margin, lmax_sq = np.empty(m), np.empty(m)
    # per corner (element blocks one after the other, corner-major in each): |alpha - beta|
    # and ((alpha - beta) / beta)^2, reduced over the whole array as before the chunking
    n_corners = sum(el.size for _, el, _ in mesh.element_blocks())
    abs_da, dd2 = np.empty(n_corners), np.empty(n_corners)
    off = 0
    for _, el, first in mesh.element_blocks():
        k = el.shape[1]
        ADA = abs_da[off:off + el.size].reshape(k, -1)
        DD2 = dd2[off:off + el.size].reshape(k, -1)
        off += el.size
        for s in _chunks(len(el)):
            out = slice(first + s.start, first + s.stop)
            C3, C2 = _gather(V, el[s]), _gather(UV, el[s])
            a2x2 = _twice_signed_area(*C2)
            a2[out] = 0.5 * a2x2
            margin[out] = _flip_margin(C2[0], C2[1], C3, a2x2)
            lmax_sq[out] = _longest_edge_sq(C3)
            beta = _corner_angles_soa(C3)
            d = _corner_angles_soa(C2)
            d -= beta
            ADA[:, s] = np.abs(d)
            with np.errstate(divide="ignore", invalid="ignore"):
                DD2[:, s] = np.where(beta > 0, d / beta, 0.0) ** 2
    flipped = _is_flipped(margin, a2, a3, lmax_sq)
    good = a3 > 0
    rel = np.zeros_like(a3)
    rel[good] = (a2[good] - a3[good]) / a3[good]
    w = a3 / a3.sum()
    edges, _, _ = mesh.edge_table
    l3, r2 = _edge_length_errors(v, uv, edges)
    loops = mesh.boundary_loops() if loops is None else loops
    loop_info = []
    for lp in loops:  # one per boundary loop
        loop_info.append(
            {
                "length_3d": float(np.linalg.norm(np.roll(v[lp], -1, axis=0) - v[lp], axis=1).sum()),
                "length_2d": float(np.linalg.norm(np.roll(uv[lp], -1, axis=0) - uv[lp], axis=1).sum()),
                "n_points": int(len(lp)),
            }
        )
    return {
        "d_area": float(np.sum(w * rel**2)),
        "angle_distortion": float(np.mean(dd2)),
        "angle_error_deg": float(np.degrees(np.mean(abs_da))),
        "edge_rms": float(np.sqrt(np.mean(r2[l3 > 0]))),
        "max_area_strain": robust_max_abs(rel, a3),
        "max_area_strain_raw": float(np.max(np.abs(rel))),
        "flipped": int(flipped.sum()),
        "area_3d": float(a3.sum()),
        "area_2d": float(a2.sum()),
        "area_ratio": float(a2.sum() / a3.sum()),
        "loops": loop_info,
    }


def total_angle_defect(mesh: SurfaceMesh) -> float:
    """Sum over interior vertices of |2 pi - sum of corner angles| (radians).

    The discrete total absolute Gaussian curvature: 0 for a developable mesh, 2 pi for a
    hemisphere's worth of curvature.
    """
    s = np.zeros(mesh.n_vertices)
    for _, el, _ in mesh.element_blocks():
        ang = _corner_angles_soa(_gather(_columns(mesh.vertices), el))  # (k, m)
        s += np.bincount(np.ascontiguousarray(el.T).ravel(), weights=ang.ravel(), minlength=mesh.n_vertices)
    interior = mesh.used_vertices.copy()
    interior[mesh.boundary_halfedges()[:, 0]] = False
    return float(np.abs(2.0 * np.pi - s[interior]).sum())
