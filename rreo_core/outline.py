"""The blank's outline: boundary loops of the flat mesh, outer CCW and holes CW."""

from __future__ import annotations

import dataclasses

import numpy as np

from .errors import InputError
from .mesh import SurfaceMesh

#: Default chord deviation allowed when simplifying loops for output, in mm.
DEFAULT_TOLERANCE_MM = 0.01


@dataclasses.dataclass(frozen=True, eq=False)
class Loop:
    """One closed boundary loop of a blank.

    Attributes
    ----------
    points : (k, 2) float
        Flat coordinates, not repeating the first point at the end.
    vertex_ids : (k,) int
        Mesh vertex id of each point.
    is_outer : bool
        Outer contour (counter-clockwise) or hole (clockwise).
    part : int
        Index of the connected patch the loop bounds.
    """

    points: np.ndarray
    vertex_ids: np.ndarray
    is_outer: bool
    part: int = 0

    @property
    def signed_area(self) -> float:
        return polygon_area(self.points)

    @property
    def length(self) -> float:
        return polygon_length(self.points)


@dataclasses.dataclass(frozen=True, eq=False)
class Outline:
    """The boundary loops of a blank, each part's outer loop first, then its holes.

    Attributes
    ----------
    loops : tuple of Loop
    """

    loops: tuple

    @property
    def outer(self):
        return [lp for lp in self.loops if lp.is_outer]

    @property
    def holes(self):
        return [lp for lp in self.loops if not lp.is_outer]

    @property
    def area(self) -> float:
        """Blank area: outer areas minus hole areas."""
        return float(sum(lp.signed_area for lp in self.loops))

    def bounds(self):
        """``(xmin, ymin, xmax, ymax)`` of all loops."""
        p = np.concatenate([lp.points for lp in self.loops])
        return (*p.min(axis=0), *p.max(axis=0))

    def translated(self, offset) -> "Outline":
        off = np.asarray(offset, dtype=float)
        return Outline(tuple(dataclasses.replace(lp, points=lp.points + off) for lp in self.loops))


def polygon_area(p) -> float:
    """Signed area of a closed polygon (shoelace), positive when counter-clockwise."""
    p = np.asarray(p, dtype=float)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def polygon_length(p) -> float:
    """Perimeter of a closed polygon."""
    p = np.asarray(p, dtype=float)
    return float(np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1).sum())


def outline(mesh: SurfaceMesh, uv, *, allow_folded: bool = False) -> Outline:
    """The boundary loops of the flat mesh ``uv``, in order: per part the outer loop, then holes.

    Parameters
    ----------
    mesh : SurfaceMesh
        The (manifold, oriented) surface mesh.
    uv : (n, 2) float
        Flat coordinates in the mesh's vertex order (NaN only at vertices no element uses).
    allow_folded : bool
        Give the loops of a map with flipped elements too.  The engine does, to certify and
        report a failed blank; a caller who takes the loops as a blank's outline should not.

    Raises
    ------
    InputError
        ``uv`` is not (n, 2) real numbers, is not finite at a used vertex, or (unless
        ``allow_folded``) turns an element over: the loops of a folded map are no outline.

    Returns
    -------
    Outline
        Outer loops counter-clockwise, holes clockwise, each with the vertex ids of its points.

    Examples
    --------
    >>> m = SurfaceMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], quads=[[0, 1, 2, 3]])
    >>> o = outline(m, m.vertices[:, :2])
    >>> round(o.area, 6), len(o.loops)
    (1.0, 1)
    """
    uv = _checked_uv(mesh, uv, allow_folded)
    loops = mesh.boundary_loops()
    _, lab = mesh.components
    # part of each loop: the component of any element on it; look up via the vertex
    he, elem, _ = mesh.halfedges
    vert_part = np.full(mesh.n_vertices, -1)
    vert_part[he[:, 0]] = lab[elem]
    raw = []
    for ids in loops:  # one iteration per boundary loop
        pts = uv[ids]
        raw.append((int(vert_part[ids[0]]), abs(polygon_area(pts)), ids, pts))
    out = []
    for part in sorted({r[0] for r in raw}):
        mine = sorted([r for r in raw if r[0] == part], key=lambda r: -r[1])
        for k, (_, _, ids, pts) in enumerate(mine):
            is_outer = k == 0
            a = polygon_area(pts)
            if (a < 0) == is_outer:  # enforce outer CCW, holes CW
                ids, pts = ids[::-1], pts[::-1]
            out.append(Loop(np.ascontiguousarray(pts), np.ascontiguousarray(ids), is_outer, part))
    return Outline(tuple(out))


def _checked_uv(mesh, uv, allow_folded):
    try:
        a = np.asarray(uv)
    except (TypeError, ValueError) as exc:
        raise InputError(f"uv must be an (n, 2) array of numbers: {exc}") from None
    if a.dtype.kind not in "iuf":
        raise InputError(f"uv must be real numbers, got dtype {a.dtype}")
    if a.shape != (mesh.n_vertices, 2):
        raise InputError(f"uv must be ({mesh.n_vertices}, 2), one flat point per vertex of the mesh; got shape {a.shape}")
    a = a.astype(float)
    bad = mesh.used_vertices & ~np.isfinite(a).all(axis=1)
    if bad.any():
        raise InputError(f"uv is not finite at {int(bad.sum())} vertices used by elements (first: vertex {int(np.flatnonzero(bad)[0])})")
    if not allow_folded:
        from .metrics import flipped_elements

        # a part whose elements are all turned over is a mirror image, which has an outline; a
        # part with some elements turned over and some not is folded
        flipped = flipped_elements(mesh, a)
        _, part = mesh.components
        n_flipped = np.bincount(part, weights=flipped, minlength=part.max() + 1)
        n_all = np.bincount(part, minlength=part.max() + 1)
        folded = (n_flipped > 0) & (n_flipped < n_all)
        if folded.any():
            bad = flipped & (folded[part] & (n_flipped[part] <= n_all[part] / 2))
            bad = bad | (~flipped & folded[part] & (n_flipped[part] > n_all[part] / 2))
            raise InputError(f"uv folds {int(bad.sum())} of {mesh.n_elements} elements over the others (first: element "
                             f"{int(np.flatnonzero(bad)[0])}): a folded map has no outline; pass allow_folded=True to get its loops anyway")
    return a


def simplify_closed(points, tolerance: float) -> np.ndarray:
    """Indices of the points of a closed polygon kept by Douglas-Peucker within ``tolerance``.

    Every removed point lies within ``tolerance`` of the chord that replaces it, so the
    simplified loop deviates from the original by at most ``tolerance``.

    Parameters
    ----------
    points : (k, 2) float
    tolerance : float
        Maximum chord deviation (same unit as the points); 0 keeps every point.

    Returns
    -------
    (j,) int
        Sorted indices of kept points (at least 3 for a non-degenerate loop).
    """
    p = np.asarray(points, dtype=float)
    k = len(p)
    if tolerance <= 0 or k <= 4:
        return np.arange(k)
    # split the closed loop at point 0 and the point farthest from it
    far = int(np.argmax(np.linalg.norm(p - p[0], axis=1)))
    keep = np.zeros(k + 1, dtype=bool)
    keep[[0, far, k]] = True
    q = np.concatenate([p, p[:1]])
    _douglas_peucker(q, keep, [(0, far), (far, k)], tolerance)
    idx = np.flatnonzero(keep[:k])
    return idx


def simplify_open(points, tolerance: float) -> np.ndarray:
    """Indices of the points of an open polyline kept by Douglas-Peucker within ``tolerance``.

    Both ends are always kept, so the simplified line starts and ends where the original does.

    Parameters
    ----------
    points : (k, 2) float
    tolerance : float
        Maximum chord deviation (same unit as the points); 0 keeps every point.

    Returns
    -------
    (j,) int
        Sorted indices of kept points.

    Examples
    --------
    >>> simplify_open(np.array([[0, 0], [1, 0], [2, 0], [2, 1]], dtype=float), 0.01).tolist()
    [0, 2, 3]
    """
    p = np.asarray(points, dtype=float)
    k = len(p)
    if tolerance <= 0 or k <= 2:
        return np.arange(k)
    keep = np.zeros(k, dtype=bool)
    keep[[0, k - 1]] = True
    _douglas_peucker(p, keep, [(0, k - 1)], tolerance)
    return np.flatnonzero(keep)


def _douglas_peucker(q, keep, stack, tolerance):
    """Mark in ``keep`` the points of ``q`` that spans ``(i, j)`` of ``stack`` need within ``tolerance``."""
    while stack:  # one iteration per kept point; distances are vectorised
        i, j = stack.pop()
        if j - i < 2:
            continue
        a, b = q[i], q[j]
        seg = q[i + 1 : j]
        d = b - a
        ln = np.hypot(*d)
        if ln == 0:
            dist = np.linalg.norm(seg - a, axis=1)
        else:
            # distance to the segment (not the infinite line), so spikes are kept
            t = np.clip(((seg - a) @ d) / ln**2, 0, 1)
            dist = np.linalg.norm(seg - (a + t[:, None] * d), axis=1)
        m = int(np.argmax(dist))
        if dist[m] > tolerance:
            keep[i + 1 + m] = True
            stack.append((i, i + 1 + m))
            stack.append((i + 1 + m, j))


def simplify_outline(outline: Outline, tolerance: float) -> Outline:
    """The outline as the geometry writers draw it: every loop simplified within ``tolerance``.

    The one place where a blank's loops become the polylines of its output geometry (the
    FreeCAD Shape and Sketch, CadQuery wires); a better curve fit replaces it here for all.

    Parameters
    ----------
    outline : Outline
    tolerance : float
        Maximum chord deviation (mm), :func:`simplify_closed`; 0 keeps every point.

    Returns
    -------
    Outline
        The same loops, in the same order, keeping the points (and their ``vertex_ids``)
        chosen by :func:`simplify_closed`.

    Examples
    --------
    >>> sq = np.array([[0, 0], [1, 0], [2, 0], [2, 2], [0, 2]], dtype=float)
    >>> o = Outline((Loop(sq, np.arange(5), True),))
    >>> simplify_outline(o, 0.01).loops[0].vertex_ids.tolist()
    [0, 2, 3, 4]
    """
    loops = []
    for lp in outline.loops:  # one iteration per loop; the simplification is vectorised
        keep = simplify_closed(lp.points, tolerance)
        loops.append(dataclasses.replace(lp, points=lp.points[keep], vertex_ids=lp.vertex_ids[keep]))
    return Outline(tuple(loops))
