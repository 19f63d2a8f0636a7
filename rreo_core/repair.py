"""Mesh repair: weld duplicated vertices, make orientation consistent, remove degenerate elements.

Everything here is vectorised over vertices and elements (numpy + scipy); the only Python
loops run over a handful of repair *rounds*.  Every function returns a new
:class:`~rreo_core.mesh.SurfaceMesh` (meshes are immutable) plus what it changed, so that
:func:`repair` can tell the user in plain words what was done to their input.

Vertex ids stay traceable: :func:`weld` returns, for each input vertex, the id of the output
vertex it became; the other repairs keep vertex ids (they only rewrite elements, which may
leave some vertices unused).
"""

from __future__ import annotations

import dataclasses
import typing

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .errors import EmptyMeshError, MeshError, OrientationError
from .mesh import SurfaceMesh
from .metrics import edge_lengths
from .weld import weld_points

#: Default weld distance relative to the bounding-box diagonal of the part (dimensionless).
#: Tessellators produce bit-identical or ~1e-12-relative duplicates; 1e-9 stays far below any
#: real feature of a sheet-metal part (1e-6 mm on a 1 m part).
WELD_REL_TOL = 1e-9
#: Floor of the weld distance in units of the float64 spacing at the largest absolute coordinate:
#: coordinates 1e7 mm from the origin carry ~2e-9 mm of rounding noise that must still weld.
WELD_ULP_FACTOR = 8.0
#: An element is degenerate when twice its area over its longest edge squared (its smallest
#: height relative to the longest edge, up to a factor) is below this (dimensionless).
DEGENERATE_REL_HEIGHT = 1e-6
#: An element is also degenerate when its area is below this fraction of the mean element area.
DEGENERATE_REL_AREA = 1e-12
#: A degenerate element whose shortest edge is below this fraction of its longest edge is a
#: needle: the short edge is collapsed (its end vertices merged).  Otherwise it is a cap (one
#: vertex lies on the opposite edge) and the long edge is flipped with the neighbour across it.
NEEDLE_EDGE_REL = 1e-3
#: A quad is strongly non-planar when its corners lie farther than this fraction of the
#: square root of its area from its Newell plane (0.1 is a fold of ~11 degrees on a square).
QUAD_WARP_REL = 0.1
#: A quad folded by more than this (degrees, the angle between the normals of the two triangles of
#: its flatter diagonal) is split into those two triangles before flattening.  Measured on a
#: developable cylinder meshed with skewed (warped) quads, whose exact development is known: kept as
#: Q4 elements, quads folded 5-37 degrees give blanks 2-4x farther from the exact development than
#: the same mesh with those quads split (benchmarks/RESULTS.md, "Warped quads").
QUAD_FOLD_DEG = 5.0
#: Rounds of conflict-free edge flips tried on caps before the rest are tolerated.
MAX_FLIP_ROUNDS = 8
#: Relative size below which the +Z tie-break of :func:`orient` counts as undecided.
ORIENT_Z_REL = 1e-9


class Repaired(typing.NamedTuple):
    """Result of :func:`repair`.

    Attributes
    ----------
    mesh : SurfaceMesh
        The repaired mesh.
    warnings : list of str
        One human sentence per change made.
    vertex_map : (n_in,) int
        Output vertex id of each input vertex.
    """

    mesh: SurfaceMesh
    warnings: list
    vertex_map: np.ndarray


@dataclasses.dataclass(frozen=True)
class _WeldStats:
    merged: int
    collapsed: int
    to_triangle: int
    duplicates: int
    tol: float


# ---------------------------------------------------------------------------------- weld
def _default_weld_tol(v_used: np.ndarray) -> float:
    lo, hi = v_used.min(axis=0), v_used.max(axis=0)
    diag = float(np.linalg.norm(hi - lo))
    ulp = float(np.spacing(np.abs(v_used).max()))
    return max(WELD_REL_TOL * diag, WELD_ULP_FACTOR * ulp)


def _remap_elements(tris: np.ndarray, quads: np.ndarray, rep: np.ndarray):
    """Apply a vertex map to both blocks; drop collapsed elements, turn quads with one collapsed
    edge into triangles.

    Returns ``(tris, quads, n_collapsed, n_quads_to_tri)``.
    """
    t = rep[tris]
    tri_ok = (t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 2] != t[:, 0])
    q = rep[quads]
    eq_next = q == np.roll(q, -1, axis=1)  # corner k equals corner k+1
    eq_opp = (q[:, 0] == q[:, 2]) | (q[:, 1] == q[:, 3])
    n_eq = eq_next.sum(axis=1)
    q_ok = (n_eq == 0) & ~eq_opp
    # exactly one collapsed edge k -> k+1: drop corner k+1, keep the cyclic order
    q_tri = (n_eq == 1) & ~eq_opp
    k = np.argmax(eq_next[q_tri], axis=1)
    keep = (k[:, None] + 1 + np.arange(1, 4)[None, :]) % 4  # the three corners after k+1
    new_t = np.take_along_axis(q[q_tri], keep, axis=1)
    n_collapsed = int((~tri_ok).sum() + (~q_ok & ~q_tri).sum())
    return np.concatenate([t[tri_ok], new_t]), q[q_ok], n_collapsed, int(q_tri.sum())


def _drop_duplicate_elements(tris: np.ndarray, quads: np.ndarray):
    """Remove elements that repeat the vertex set of an earlier element of the same type."""
    out, n_dup = [], 0
    for el in (tris, quads):  # two blocks
        if len(el) == 0:
            out.append(el)
            continue
        _, first = np.unique(np.sort(el, axis=1), axis=0, return_index=True)
        first = np.sort(first)
        n_dup += len(el) - len(first)
        out.append(el[first])
    return out[0], out[1], n_dup


def _weld(mesh: SurfaceMesh, tol=None):
    v = mesh.vertices
    used = mesh.used_vertices
    v_used = v[used]
    if tol is None:
        tol = _default_weld_tol(v_used)
    tol = float(tol)
    # coordinates shifted to the bounding-box centre, so that the tree and the distances
    # see the part's own size, not its distance from the origin
    centre = 0.5 * (v_used.min(axis=0) + v_used.max(axis=0))
    w = weld_points(v - centre, tol)  # exact duplicates always merge, also with tol = 0
    # each node keeps the exact coordinates of its smallest input vertex id
    keep_ids, mapping = w.first, w.index
    t, q, n_collapsed, n_to_tri = _remap_elements(mesh.triangles, mesh.quads, mapping)
    t, q, n_dup = _drop_duplicate_elements(t, q)
    if len(t) + len(q) == 0:
        raise EmptyMeshError(
            f"all {mesh.n_elements} elements collapse when vertices closer than {tol:.3g} are welded: "
            "the mesh has no area; check its units or pass a smaller weld tolerance"
        )
    merged = int(used.sum() - np.unique(mapping[used]).size)
    stats = _WeldStats(merged, n_collapsed, n_to_tri, n_dup, tol)
    return SurfaceMesh(v[keep_ids], t, q), mapping, stats


def weld(mesh: SurfaceMesh, tol=None):
    """Merge vertices closer than ``tol``; drop elements that collapse.

    Parameters
    ----------
    mesh : SurfaceMesh
    tol : float, optional
        Weld distance in the mesh's length unit.  Default: ``WELD_REL_TOL`` times the
        bounding-box diagonal of the used vertices (at least ``WELD_ULP_FACTOR`` float64
        spacings of the largest coordinate).  Exact duplicates are always merged, also with
        ``tol=0``.  Chains of close vertices merge into one (connected components).

    Returns
    -------
    mesh : SurfaceMesh
        Welded mesh.  Each merged group keeps the coordinates of its lowest input vertex id.
        Triangles with a repeated vertex are dropped; a quad with one collapsed edge becomes a
        triangle; elements repeating another element's vertices are dropped.
    mapping : (n,) int
        Output vertex id of each input vertex.

    Raises
    ------
    EmptyMeshError
        Every element collapses.

    Examples
    --------
    >>> m = SurfaceMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]],
    ...                 [[0, 1, 2], [3, 4, 5]])
    >>> w, mapping = weld(m)
    >>> w.n_vertices, mapping.tolist()
    (4, [0, 1, 2, 1, 3, 2])
    """
    out, mapping, _ = _weld(mesh, tol)
    return out, mapping


# ---------------------------------------------------------------------------------- orient
def _vector_areas(mesh: SurfaceMesh) -> np.ndarray:
    """(m,3) float: area-weighted normals, triangles then quads (quads by the Newell formula)."""
    v = mesh.vertices
    t, q = mesh.triangles, mesh.quads
    nt = 0.5 * np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    nq = 0.5 * np.cross(v[q[:, 2]] - v[q[:, 0]], v[q[:, 3]] - v[q[:, 1]])
    return np.concatenate([nt.reshape(-1, 3), nq.reshape(-1, 3)])


def _flip_elements(mesh: SurfaceMesh, flip: np.ndarray) -> SurfaceMesh:
    nt = len(mesh.triangles)
    t = mesh.triangles.copy()
    q = mesh.quads.copy()
    ft, fq = flip[:nt], flip[nt:]
    t[ft] = t[ft][:, [0, 2, 1]]
    q[fq] = q[fq][:, [0, 3, 2, 1]]
    return SurfaceMesh(mesh.vertices, t, q)


def orient(mesh: SurfaceMesh):
    """Make the element orientation consistent within each connected patch.

    A graph on ``2 m`` nodes ("element e as is", "element e flipped") links, for every edge
    shared by exactly two elements e and f, the states that agree: opposite half-edges link
    e with f (and flipped e with flipped f), equal half-edges link e with flipped f.  Its
    connected components come in mirror pairs, one pair per orientable patch.  Each patch
    keeps the orientation that leaves most elements unchanged; ties go to the one whose
    summed vector area points to +Z, then to the one keeping the lowest element id.
    Edges shared by more than two elements are ignored here (``check_topology`` reports them).

    Parameters
    ----------
    mesh : SurfaceMesh

    Returns
    -------
    mesh : SurfaceMesh
        Same vertices; flipped triangles ``(a, b, c) -> (a, c, b)``, quads
        ``(a, b, c, d) -> (a, d, c, b)``.
    n_flipped : int

    Raises
    ------
    OrientationError
        A patch is not orientable (a Moebius strip): the message names an element of it.

    Examples
    --------
    >>> m = SurfaceMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 3, 2]])
    >>> fixed, n = orient(m)
    >>> n, fixed.triangles.tolist()
    (1, [[0, 1, 2], [0, 2, 3]])
    """
    m = mesh.n_elements
    he, elem, _ = mesh.halfedges
    _, he_edge, count = mesh.edge_table
    inner = np.flatnonzero(count[he_edge] == 2)
    inner = inner[np.argsort(he_edge[inner], kind="stable")]
    a, b = inner[0::2], inner[1::2]
    e, f = elem[a], elem[b]
    same_dir = he[a, 0] == he[b, 0]
    # consistent (opposite) half-edges: e~f and e'~f'; same direction: e~f' and e'~f
    rows = np.concatenate([e, e + m])
    cols = np.concatenate([np.where(same_dir, f + m, f), np.where(same_dir, f, f + m)])
    g = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(2 * m, 2 * m))
    n_lab, lab = connected_components(g, directed=False)
    keep_lab, flip_lab = lab[:m], lab[m:]
    bad = keep_lab == flip_lab
    if bad.any():
        el = int(np.flatnonzero(bad)[0])
        raise OrientationError(
            f"the surface is not orientable (like a Moebius strip): element {el} and "
            f"{int(bad.sum()) - 1} others cannot be oriented consistently; cut the surface into "
            "orientable patches"
        )
    # score of choosing component L as "as is": elements left unchanged, +Z of the vector area
    unchanged = np.bincount(keep_lab, minlength=n_lab)
    nz = _vector_areas(mesh)[:, 2]
    z = np.bincount(keep_lab, weights=nz, minlength=n_lab) - np.bincount(
        flip_lab, weights=nz, minlength=n_lab
    )
    # patch size of |z| (equal for a component and its mirror), for the undecided band
    absz = np.abs(nz)
    zscale = ORIENT_Z_REL * (
        np.bincount(keep_lab, weights=absz, minlength=n_lab) + np.bincount(flip_lab, weights=absz, minlength=n_lab)
    )
    first = np.full(n_lab, m)
    np.minimum.at(first, keep_lab, np.arange(m))
    ka, kb = keep_lab, flip_lab  # option A leaves e as is, option B flips it
    z_diff = z[kb] - z[ka]
    flip = (unchanged[kb] > unchanged[ka]) | (
        (unchanged[kb] == unchanged[ka])
        & ((z_diff > zscale[ka]) | ((np.abs(z_diff) <= zscale[ka]) & (first[kb] < first[ka])))
    )
    n_flipped = int(flip.sum())
    if n_flipped == 0:
        return mesh, 0
    return _flip_elements(mesh, flip), n_flipped


# ---------------------------------------------------------------------------------- degenerate
def _edge_lengths(v, el):
    """(m, k) lengths of the k edges of each element (corner i to i + 1), by
    :func:`rreo_core.metrics.edge_lengths` (one coordinate at a time: the (m, k, 3) temporaries
    of a norm over gathered corners took 0.76 s of a 1e6-element repair)."""
    m, k = el.shape
    edges = np.stack([el, np.roll(el, -1, axis=1)], axis=2).reshape(-1, 2)
    return edge_lengths(v, edges).reshape(m, k)


def _degenerate_masks(mesh: SurfaceMesh, rel_area: float):
    """Masks of degenerate triangles / quads, plus the triangles' edge lengths."""
    v = mesh.vertices
    at, aq = mesh.element_areas()
    mean = (at.sum() + aq.sum()) / max(mesh.n_elements, 1)
    lt = _edge_lengths(v, mesh.triangles)
    lq = _edge_lengths(v, mesh.quads)
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = (2 * at / lt.max(axis=1, initial=0) ** 2 < DEGENERATE_REL_HEIGHT) | (at < rel_area * mean)
        dq = (2 * aq / lq.max(axis=1, initial=0) ** 2 < DEGENERATE_REL_HEIGHT) | (aq < rel_area * mean)
    return dt, dq, lt, lq


def _collapse_needles(mesh, dt, dq, lt, lq):
    """Merge the end vertices of the shortest edge of each degenerate needle element."""
    pairs = []
    for el, deg, ln in ((mesh.triangles, dt, lt), (mesh.quads, dq, lq)):  # two blocks
        k = el.shape[1]
        short = deg & (ln.min(axis=1, initial=np.inf) < NEEDLE_EDGE_REL * ln.max(axis=1, initial=0))
        j = np.argmin(ln[short], axis=1)
        rows = el[short]
        pairs.append(np.stack([rows[np.arange(len(j)), j], rows[np.arange(len(j)), (j + 1) % k]], axis=1))
    pairs = np.concatenate(pairs)
    if len(pairs) == 0:
        return mesh, 0, 0, np.arange(mesh.n_vertices)
    w = weld_points(mesh.vertices, pairs=pairs, exact=False)
    rep = w.first[w.index]  # the smallest vertex id of each merged group
    t, q, n_collapsed, n_to_tri = _remap_elements(mesh.triangles, mesh.quads, rep)
    t, q, n_dup = _drop_duplicate_elements(t, q)
    if len(t) + len(q) == 0:
        raise EmptyMeshError("every element of the mesh is degenerate (zero area): check its units")
    return SurfaceMesh(mesh.vertices, t, q), n_collapsed + n_dup, n_to_tri, rep


def _fix_caps(mesh: SurfaceMesh, rel_area: float):
    """Edge-flip interior cap triangles with their neighbour, drop boundary caps.

    Returns ``(mesh, n_flipped_pairs, n_dropped, n_left)``.
    """
    n_flip = n_drop = 0
    for _ in range(MAX_FLIP_ROUNDS):  # rounds of conflict-free flips, not elements
        dt, dq, lt, _ = _degenerate_masks(mesh, rel_area)
        caps = np.flatnonzero(dt)
        if len(caps) == 0:
            break
        t = mesh.triangles
        j = np.argmax(lt[caps], axis=1)  # the long edge j -> j+1, the apex j+2
        a = t[caps, j]
        b = t[caps, (j + 1) % 3]
        c = t[caps, (j + 2) % 3]
        # neighbour across a->b: the triangle holding the half-edge b->a
        he, elem, _ = mesh.halfedges
        nt3 = 3 * len(t)
        the, telem = he[:nt3], elem[:nt3]
        key = the[:, 0] * mesh.n_vertices + the[:, 1]
        order = np.argsort(key, kind="stable")
        want = b * mesh.n_vertices + a
        pos = np.clip(np.searchsorted(key[order], want), 0, max(nt3 - 1, 0))
        has_nb = key[order][pos] == want
        nb = np.where(has_nb, telem[order][pos], -1)
        # count how many triangles use edge a-b (boundary if only the cap)
        _, he_edge, count = mesh.edge_table
        ab_count = count[he_edge[3 * caps + j]]
        boundary_cap = ab_count == 1
        # the apex d of the neighbour: the corner that is neither a nor b
        tn = t[np.maximum(nb, 0)]
        d = np.where((tn != a[:, None]) & (tn != b[:, None]), tn, -1).max(axis=1)
        ok_flip = has_nb & (ab_count == 2) & ~dt[np.maximum(nb, 0)] & (d != c)
        # the new edge c-d must not exist yet
        edges = mesh.edge_table[0]
        ekey = edges[:, 0] * mesh.n_vertices + edges[:, 1]
        cd = np.minimum(c, d) * mesh.n_vertices + np.maximum(c, d)
        ok_flip &= ~np.isin(cd, ekey)
        # new triangles (c, a, d), (c, d, b) must be proper
        v = mesh.vertices
        n1 = np.cross(v[a] - v[c], v[d] - v[c])
        n2 = np.cross(v[d] - v[c], v[b] - v[c])
        ok_flip &= np.einsum("ij,ij->i", n1, n2) > 0
        # one flip per triangle per round
        cand = np.flatnonzero(ok_flip)
        _, first_per_nb = np.unique(nb[cand], return_index=True)
        ok_flip[:] = False
        ok_flip[cand[first_per_nb]] = True
        # a boundary cap is dropped unless its apex is already on the boundary (pinch)
        bverts = np.zeros(mesh.n_vertices, dtype=bool)
        bverts[mesh.boundary_halfedges().ravel()] = True
        ok_drop = boundary_cap & ~bverts[c]
        # an "ear": both short edges on the boundary, the apex used by this cap only;
        # dropping it makes the long edge the boundary and changes no other element
        ear = (count[he_edge[3 * caps + (j + 1) % 3]] == 1) & (count[he_edge[3 * caps + (j + 2) % 3]] == 1)
        ok_drop |= ear & ~ok_flip
        if not (ok_flip.any() or ok_drop.any()):
            break
        remove = np.zeros(len(t), dtype=bool)
        remove[caps[ok_flip | ok_drop]] = True
        remove[nb[ok_flip]] = True
        new_t = np.concatenate(
            [
                np.stack([c, a, d], axis=1)[ok_flip],
                np.stack([c, d, b], axis=1)[ok_flip],
            ]
        )
        n_flip += int(ok_flip.sum())
        n_drop += int(ok_drop.sum())
        mesh = SurfaceMesh(mesh.vertices, np.concatenate([t[~remove], new_t]), mesh.quads)
    dt, dq, _, _ = _degenerate_masks(mesh, rel_area)
    return mesh, n_flip, n_drop, int(dt.sum() + dq.sum())


def _split_bad_quads(mesh: SurfaceMesh):
    """Split non-convex or strongly non-planar quads into two triangles along the better diagonal.

    Returns ``(mesh, n_split)``.  Raises MeshError for quads that fold over whichever way they
    are split (bow-ties).
    """
    q = mesh.quads
    if len(q) == 0:
        return mesh, 0
    v = mesh.vertices
    p = v[q]  # (q,4,3)
    nrm = 0.5 * np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])
    area = np.linalg.norm(nrm, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = nrm / area[:, None]
    centre = p.mean(axis=1)
    warp = np.abs(np.einsum("qkj,qj->qk", p - centre[:, None], unit)).max(axis=1)
    nonplanar = warp > QUAD_WARP_REL * np.sqrt(area)
    # corner convexity about the Newell normal
    e_in = p - np.roll(p, 1, axis=1)
    e_out = np.roll(p, -1, axis=1) - p
    corner = np.einsum("qkj,qj->qk", np.cross(e_in, e_out), unit)
    nonconvex = ~(corner > 0).all(axis=1)
    bad = nonplanar | nonconvex  # a zero-area quad (NaN unit normal) counts as non-convex
    if not bad.any():
        return mesh, 0
    pb = p[bad]

    def agreement(i, j, k, l):  # noqa: E741 - corner names of the two triangles
        n1 = np.cross(pb[:, j] - pb[:, i], pb[:, k] - pb[:, i])
        n2 = np.cross(pb[:, k] - pb[:, i], pb[:, l] - pb[:, i])
        den = np.linalg.norm(n1, axis=1) * np.linalg.norm(n2, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(den > 0, np.einsum("ij,ij->i", n1, n2) / den, -1.0)

    s02 = agreement(0, 1, 2, 3)  # triangles (0,1,2), (0,2,3)
    s13 = agreement(1, 2, 3, 0)  # triangles (1,2,3), (1,3,0)
    if ((s02 <= 0) & (s13 <= 0)).any():
        i = int(np.flatnonzero(bad)[np.flatnonzero((s02 <= 0) & (s13 <= 0))[0]])
        raise MeshError(
            f"quad {i} (vertices {q[i].tolist()}) crosses itself (bow-tie), folds over or has no area: "
            "fix its node order or remesh that region"
        )
    use02 = s02 >= s13
    qb = q[bad]
    t1 = np.where(use02[:, None], qb[:, [0, 1, 2]], qb[:, [1, 2, 3]])
    t2 = np.where(use02[:, None], qb[:, [0, 2, 3]], qb[:, [1, 3, 0]])
    t = np.concatenate([mesh.triangles, t1, t2])
    return SurfaceMesh(v, t, q[~bad]), int(bad.sum())


def _remove_degenerate(mesh: SurfaceMesh, rel_area: float):
    mesh, n_needle, n_to_tri, rep = _collapse_needles(mesh, *_degenerate_masks(mesh, rel_area))
    mesh, n_split = _split_bad_quads(mesh)
    mesh, n_flip, n_drop, n_left = _fix_caps(mesh, rel_area)
    info = dict(needles=n_needle, quads_to_tri=n_to_tri, split=n_split, flipped=n_flip,
                dropped=n_drop, left=n_left)
    return mesh, info, rep


def remove_degenerate(mesh: SurfaceMesh, rel_area: float = DEGENERATE_REL_AREA):
    """Remove zero-area and needle elements without opening holes in the surface.

    An element is degenerate when ``2 A / L_max**2 < DEGENERATE_REL_HEIGHT`` (its smallest
    height is tiny relative to its longest edge) or ``A < rel_area * mean area``.

    - *Needles* (shortest edge below ``NEEDLE_EDGE_REL`` of the longest): the short edge is
      collapsed, i.e. its two vertices are merged in every element; elements that then repeat
      a vertex are dropped (a quad with one collapsed edge becomes a triangle).
    - *Caps* (one vertex on the opposite edge): the long edge is flipped with the triangle
      across it, which keeps the surface and its area; a cap on the boundary is dropped.
      Caps that cannot be fixed this way are kept (tolerated) and counted.
    - Quads that are not convex about their Newell normal or are strongly non-planar
      (``QUAD_WARP_REL``) are split into two triangles along the diagonal whose triangles
      agree best in normal.  Only those quads are split; good quads stay quads.

    Vertex ids are unchanged (merged vertices become unused).

    Parameters
    ----------
    mesh : SurfaceMesh (consistently oriented, see :func:`orient`)
    rel_area : float
        Relative area threshold (fraction of the mean element area).

    Returns
    -------
    mesh : SurfaceMesh
    n_removed : int
        Number of degenerate elements removed (dropped, collapsed or flipped away).

    Raises
    ------
    MeshError
        A quad folds over whichever diagonal it is split along (bow-tie).
    """
    out, info, _ = _remove_degenerate(mesh, rel_area)
    return out, info["needles"] + info["flipped"] + info["dropped"]


# ---------------------------------------------------------------------------------- warped quads
def _fold_deg(p, i, j, k, l):  # noqa: E741 - corner names of the triangles (i, j, k), (i, k, l)
    n1 = np.cross(p[:, j] - p[:, i], p[:, k] - p[:, i])
    n2 = np.cross(p[:, k] - p[:, i], p[:, l] - p[:, i])
    den = np.linalg.norm(n1, axis=1) * np.linalg.norm(n2, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(den > 0, np.einsum("ij,ij->i", n1, n2) / den, -1.0)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def quad_folds(mesh: SurfaceMesh):
    """(q,) fold of every quad in degrees and (q,) bool "split along the 0-2 diagonal".

    The fold is the angle between the normals of the two triangles of the flatter diagonal (0 for
    a planar quad); that diagonal is the one to split along.
    """
    p = mesh.vertices[mesh.quads]
    f02 = _fold_deg(p, 0, 1, 2, 3)
    f13 = _fold_deg(p, 1, 2, 3, 0)
    return np.minimum(f02, f13), f02 <= f13


def split_folded_quads(mesh: SurfaceMesh, max_fold_deg: float = QUAD_FOLD_DEG):
    """Split the quads folded by more than ``max_fold_deg`` into two triangles each.

    A warped quad is flattened as one Q4 element on its best-fit plane, which shortens its edges
    (up to 1.9 % on a real deck); its two triangles keep their 3D edge lengths exactly.  The split
    runs along the flatter diagonal.

    Returns
    -------
    mesh : SurfaceMesh
        Same vertices; the split quads' triangles appended after the triangles.
    n_split : int
    max_fold : float
        The largest fold among the split quads (degrees), 0 if none.

    Examples
    --------
    >>> m = SurfaceMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0.3], [0, 1, 0]], quads=[[0, 1, 2, 3]])
    >>> out, n, fold = split_folded_quads(m)
    >>> n, out.triangles.tolist(), round(fold, 1)
    (1, [[1, 2, 3], [1, 3, 0]], 23.0)
    """
    if len(mesh.quads) == 0:
        return mesh, 0, 0.0
    fold, use02 = quad_folds(mesh)
    bad = fold > float(max_fold_deg)
    if not bad.any():
        return mesh, 0, 0.0
    q, d = mesh.quads[bad], use02[bad][:, None]
    t1 = np.where(d, q[:, [0, 1, 2]], q[:, [1, 2, 3]])
    t2 = np.where(d, q[:, [0, 2, 3]], q[:, [1, 3, 0]])
    out = SurfaceMesh(mesh.vertices, np.concatenate([mesh.triangles, t1, t2]), mesh.quads[~bad])
    return out, int(bad.sum()), float(fold[bad].max())


# ---------------------------------------------------------------------------------- repair
def split_pinched_vertices(mesh: SurfaceMesh):
    """Give every fan of elements around a vertex its own copy of that vertex.

    A vertex where separate fans meet is legal geometry, not a mesh defect: a hole that touches
    the outer boundary of a B-rep face at one point, two patches that touch at a corner.  After
    the split the surface is manifold there: a touching hole becomes a notch of the outline, two
    touching patches become two parts.  Needs an edge-manifold, consistently oriented mesh (it
    returns the mesh unchanged otherwise, for :meth:`SurfaceMesh.check_topology` to report).

    Returns
    -------
    mesh : SurfaceMesh
    n_split : int
        Vertices that were split.
    source : (n_out,) int
        The input vertex of each output vertex (new copies are appended at the end).

    Examples
    --------
    >>> bowtie = SurfaceMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]],
    ...                      [[0, 1, 2], [0, 3, 4]])
    >>> m, n, src = split_pinched_vertices(bowtie)
    >>> n, m.n_vertices, src.tolist()
    (1, 6, [0, 1, 2, 3, 4, 0])
    """
    identity = np.arange(mesh.n_vertices)
    _, _, count = mesh.edge_table
    if (count > 2).any() or not mesh.consistently_oriented:
        return mesh, 0, identity
    fans = mesh.fans_per_vertex()
    if (fans <= 1).all():
        return mesh, 0, identity
    he, _, _ = mesh.halfedges
    rep = mesh.corner_fans()
    reps = np.flatnonzero(rep == np.arange(len(rep)))  # one corner per fan
    fan_vertex = he[reps, 0]
    order = np.lexsort((reps, fan_vertex))
    first = np.ones(len(reps), dtype=bool)
    first[order[1:]] = fan_vertex[order[1:]] != fan_vertex[order[:-1]]  # a vertex's first fan keeps its id
    new_id = fan_vertex.copy()
    extra = np.flatnonzero(~first)
    new_id[extra] = mesh.n_vertices + np.arange(len(extra))
    corner_id = new_id[np.searchsorted(reps, rep)]
    nt = mesh.triangles.size
    out = SurfaceMesh(
        np.concatenate([mesh.vertices, mesh.vertices[fan_vertex[extra]]]),
        corner_id[:nt].reshape(-1, 3),
        corner_id[nt:].reshape(-1, 4),
    )
    return out, int((fans > 1).sum()), np.concatenate([identity, fan_vertex[extra]])


def repair(mesh: SurfaceMesh, weld_tol=None, rel_area: float = DEGENERATE_REL_AREA) -> Repaired:
    """Weld, orient and remove degenerate elements, saying what was done.

    Parameters
    ----------
    mesh : SurfaceMesh
    weld_tol : float, optional
        See :func:`weld`.
    rel_area : float
        See :func:`remove_degenerate`.

    Returns
    -------
    Repaired
        ``(mesh, warnings, vertex_map)``: the repaired mesh, one sentence per change
        ("welded 312 duplicated vertices"), and the output vertex id of each input vertex.
        Unused vertices may remain in the output (they do not disturb flattening).

    Raises
    ------
    OrientationError, MeshError, EmptyMeshError
        See :func:`orient`, :func:`remove_degenerate`, :func:`weld`.

    Examples
    --------
    >>> m = SurfaceMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 0], [1, 1, 0], [0, 1, 0]],
    ...                 [[0, 1, 2], [3, 5, 4]])
    >>> r = repair(m)
    >>> r.warnings
    ['welded 2 duplicated vertices', 're-oriented 1 element']
    """
    out, vmap, ws = _weld(mesh, weld_tol)
    out, n_flip = orient(out)
    out, info, rep = _remove_degenerate(out, rel_area)
    vmap = rep[vmap]
    # (count, sentence with {} for "<count> <noun>", singular noun, plural noun or None)
    changes = [
        (ws.merged, "welded {}", "duplicated vertex", "duplicated vertices"),
        (ws.collapsed, "dropped {} that collapsed when welding", "element", None),
        (ws.to_triangle, "turned {} with a collapsed edge into triangles", "quad", None),
        (ws.duplicates, "dropped {}", "duplicated element", None),
        (info["needles"], "removed {} by collapsing their short edge", "needle element", None),
        (info["quads_to_tri"], "turned {} into triangles", "degenerate quad", None),
        (info["split"], "split {} into two triangles each", "non-convex or strongly non-planar quad", None),
        (info["flipped"], "removed {} by an edge flip", "zero-area triangle", None),
        (info["dropped"], "dropped {} on the boundary", "zero-area triangle", None),
        (info["left"], "kept {} that could not be removed safely (tolerated)", "zero-area element", None),
        (n_flip, "re-oriented {}", "element", None),
    ]
    warnings = [text.format(_n(k, one, many)) for k, text, one, many in changes if k]
    return Repaired(out, warnings, vmap)


def _n(k: int, one: str, many: str | None = None) -> str:
    return f"{k} {one if k == 1 else (many or one + 's')}"
