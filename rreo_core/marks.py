"""Marks between 3D and 2D: the one map from the part's surface to its blank, and back.

A blank carries more than its outline: bend lines, feature edges, hole centres and the
user's own curves (scribe lines, rosettes, trim lines).  Every front end (the CadQuery
API, the command line, FreeCAD) maps them through :class:`SurfaceMap`, the piecewise-linear
map that the solver's result defines element by element:

* 3D -> 2D: the closest point of the 3D mesh (candidates from a k-d tree over element
  centroids, exact closest point on each candidate triangle), its barycentric coordinates
  in that triangle, the same combination of the triangle's flat corners;
* 2D -> 3D: the flat triangle that holds the point (the same closest-point search in the
  plane), its barycentric coordinates, the same combination of the 3D corners.

Quads are split into two triangles along their 0-2 diagonal for both directions, so a
round trip 3D -> 2D -> 3D returns the closest mesh point to rounding.  The CAD path then
projects 3D results onto the exact B-rep surface (:mod:`rreo_core.cad.marks`).

A polyline maps point by point; between two of its points on one part it is the straight
flat segment (the development of the shortest path between them on the surface), cut where
it leaves the blank (a hole); it is split where it jumps in the flat (a cut seam, another
part) or leaves the surface, the split found by bisection.  A point mark off the surface, or
a polyline with no point on it, is an error that names it.

>>> import numpy as np
>>> from rreo_core import SurfaceMesh
>>> from rreo_core.blank import develop
>>> b = develop(SurfaceMesh([[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0]], quads=[[0, 1, 2, 3]]))
>>> uv = b.to_2d([[5.0, 5.0, 0.0]])
>>> np.allclose(b.to_3d(uv), [[5.0, 5.0, 0.0]])
True
"""

from __future__ import annotations

import csv
import dataclasses
import os

import numpy as np
from scipy.spatial import cKDTree

from .errors import FileFormatError, MarkError
from .outline import simplify_open

#: Kinds of marks: a bend line (edge shared by two developed faces), another feature edge,
#: a point (hole centre, user point), a user's curve, a cut line (issue 22).
MARK_KINDS = ("bend", "edge", "point", "mark", "cut")
#: Default largest distance (mm) of a mark's given points from the surface; farther is an error.
MARK_TOLERANCE_MM = 0.05
#: Polylines are sampled at this fraction of the mesh's median edge length before mapping.
SAMPLE_FRACTION = 0.5
#: A mapped step longer than this multiple of its 3D length (plus the tolerance) jumps a gap
#: of the blank (a cut seam, the space between parts): the mark is split there.
SPLIT_STRETCH = 2.0
#: Douglas-Peucker tolerance (mm) of the points kept on a mapped polyline: far below the
#: development's accuracy, so straight marks keep two points and curves keep their shape.
MARK_SIMPLIFY_MM = 1e-4
#: Where a mark leaves the blank is found to within this (mm).
EDGE_FIND_MM = 1e-6
#: Candidate triangles per point in the first round of the closest-point search.
CANDIDATES = 8
#: A point this close (mm) to a triangle lies on the mesh: no other triangle can be closer by
#: more than this, so the search stops there.
ON_MESH_MM = 1e-9
#: Ratio of triangle sizes (centroid-corner reach) within one tier of the closest-point search.
REACH_TIER = 4.0
#: Point-candidate pairs evaluated at once (bounds the temporaries' memory).
PAIR_CHUNK = 2_000_000


@dataclasses.dataclass(eq=False)
class Mark:
    """A mark on the blank.

    Attributes
    ----------
    kind : str
        One of :data:`MARK_KINDS`.
    points : (k, 2) float
        mm, in the blank's own frame (that of its outline and DXF); one row for a point.
    part : int
        Index of the blank part it lies on.
    source : str
        Where it came from: "edge 7 (faces 3, 4)", "hole of face 2", "marks[1]".
    closed : bool
        The polyline closes on itself (the last point joins the first).
    """

    kind: str
    points: np.ndarray
    part: int
    source: str = ""
    closed: bool = False

    def __post_init__(self):
        if self.kind not in MARK_KINDS:
            raise MarkError(f"mark kind must be one of {', '.join(MARK_KINDS)}, got {self.kind!r}")
        p = np.asarray(self.points, dtype=float).reshape(-1, 2)
        if len(p) == 0:
            raise MarkError(f"mark {self.source!r} has no points")
        self.points = p

    @property
    def is_point(self) -> bool:
        return len(self.points) == 1

    @property
    def length(self) -> float:
        """Length of the polyline in the flat (mm), 0 for a point."""
        p = np.vstack([self.points, self.points[:1]]) if self.closed else self.points
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())

    def to_dict(self) -> dict:
        """JSON-ready: kind, source, part, closed, points as [[x, y], ...]."""
        return {"kind": self.kind, "source": self.source, "part": int(self.part), "closed": bool(self.closed),
                "points": self.points.tolist()}


def triangles_of(triangles, quads) -> np.ndarray:
    """(t + 2q, 3) triangles: the triangles, then each quad split along its 0-2 diagonal."""
    q = np.asarray(quads, dtype=np.int64).reshape(-1, 4)
    return np.concatenate([np.asarray(triangles, dtype=np.int64).reshape(-1, 3), q[:, [0, 1, 2]], q[:, [0, 2, 3]]])


def closest_on_triangles(p, a, b, c):
    """Closest points of triangles ``a b c`` to points ``p``, pairwise.

    Parameters
    ----------
    p, a, b, c : (n, d) float
        Points and triangle corners (d = 2 or 3).

    Returns
    -------
    bary : (n, 3) float
        Barycentric coordinates of the closest point (non-negative, sum 1).
    dist : (n,) float
        Distance from ``p`` to it.
    """
    ab, ac, ap = b - a, c - a, p - a
    d00 = np.einsum("ij,ij->i", ab, ab)
    d01 = np.einsum("ij,ij->i", ab, ac)
    d11 = np.einsum("ij,ij->i", ac, ac)
    d20 = np.einsum("ij,ij->i", ap, ab)
    d21 = np.einsum("ij,ij->i", ap, ac)
    den = d00 * d11 - d01 * d01
    ok = den > 1e-14 * d00 * d11  # degenerate (sliver) triangles: their edges below decide
    safe = np.where(ok, den, 1.0)
    v = (d11 * d20 - d01 * d21) / safe
    w = (d00 * d21 - d01 * d20) / safe
    bary = np.stack([1.0 - v - w, v, w], axis=1)
    inside = ok & (bary >= 0).all(axis=1)
    q = a + v[:, None] * ab + w[:, None] * ac
    dist = np.where(inside, np.linalg.norm(p - q, axis=1), np.inf)
    corners = (a, b, c)
    for i, j in ((0, 1), (1, 2), (2, 0)):  # the three edges, each vectorised over all pairs
        x, e = corners[i], corners[j] - corners[i]
        ee = np.einsum("ij,ij->i", e, e)
        t = np.clip(np.einsum("ij,ij->i", p - x, e) / np.where(ee > 0, ee, 1.0), 0.0, 1.0)
        d = np.linalg.norm(p - (x + t[:, None] * e), axis=1)
        better = ~inside & (d < dist)
        if better.any():
            bb = np.zeros((int(better.sum()), 3))
            bb[:, i] = 1.0 - t[better]
            bb[:, j] = t[better]
            bary[better] = bb
            dist[better] = d[better]
    return bary, dist


class _Locator:
    """Closest-point queries on one triangle soup (3D surface or flat blank).

    No triangle whose centroid is farther than ``d + reach`` from a point (``reach`` its
    largest centroid-corner distance) can hold a point at distance ``d``; the triangles are
    grouped by reach in tiers of :data:`REACH_TIER` (one k-d tree each), so that a few large
    or sliver triangles do not widen the search among the many small ones.
    """

    def __init__(self, X, T):
        self.X, self.T = X, T
        corners = X[T]
        cen = corners.mean(axis=1)
        reach = np.linalg.norm(corners - cen[:, None], axis=2).max(axis=1)
        level = np.floor(np.log(np.maximum(reach, 1e-300) / max(float(reach.max()), 1e-300)) / np.log(REACH_TIER))
        self.tiers = []
        for lv in np.unique(level):  # one per tier of triangle sizes
            ids = np.flatnonzero(level == lv)
            self.tiers.append((ids, float(reach[ids].max()), cKDTree(cen[ids])))

    def locate(self, P):
        """``(triangle (n,) int, bary (n, 3), dist (n,))`` of the closest surface point to each of ``P``."""
        n = len(P)
        tri = np.zeros(n, dtype=np.int64)
        bary = np.zeros((n, 3))
        dist = np.full(n, np.inf)
        for ids_t, reach, tree in self.tiers:  # the tiers, each searched for every point
            nt = len(ids_t)
            todo = np.arange(n)
            k = min(CANDIDATES, nt)
            while len(todo):  # rounds of a doubling candidate count, over the points not yet sure
                rows = max(1, PAIR_CHUNK // k)
                unsure = []
                for s in range(0, len(todo), rows):  # chunks bound the (points, k) temporaries
                    ids = todo[s : s + rows]
                    dc, cand = tree.query(P[ids], k=k)
                    dc, cand = dc.reshape(len(ids), k), ids_t[cand.reshape(len(ids), k)]
                    corners = self.X[self.T[cand.ravel()]]
                    pp = np.repeat(P[ids], k, axis=0)
                    bb, dd = closest_on_triangles(pp, corners[:, 0], corners[:, 1], corners[:, 2])
                    dd = dd.reshape(len(ids), k)
                    best = np.argmin(dd, axis=1)
                    r = np.arange(len(ids))
                    better = dd[r, best] < dist[ids]
                    w = ids[better]
                    tri[w] = cand[r, best][better]
                    dist[w] = dd[r, best][better]
                    bary[w] = bb.reshape(len(ids), k, 3)[r, best][better]
                    sure = (k >= nt) | (dc[:, -1] - reach >= dist[ids]) | (dist[ids] <= ON_MESH_MM)
                    unsure.append(ids[~sure])
                todo = np.concatenate(unsure)
                k = min(2 * k, nt)
        return tri, bary, dist


class SurfaceMap:
    """The map between a blank's 3D surface and its flat parts, both ways.

    Parameters
    ----------
    vertices : (n, 3) float
        3D positions in mm (all parts stacked).
    uv : (n, 2) float
        Placed flat positions in mm (the blank's frame), same rows.
    triangles : (t, 3) int
        The elements as triangles (:func:`triangles_of`), rows of ``vertices``.
    part : (t,) int
        Blank part of each triangle.
    scale : float
        Factor from the caller's length unit to mm (``units_scale`` of a mesh in metres).
    deviation : float
        How far (mm) the mesh may lie from the exact surface its marks come from (the chord
        deviation of a CAD tessellation; 0 for a mesh file, which is the surface): where a
        mark leaves the surface (a hole's rim) is found to within it.
    """

    def __init__(self, vertices, uv, triangles, part, scale=1.0, deviation=0.0):
        self.vertices = np.asarray(vertices, dtype=float)
        self.uv = np.asarray(uv, dtype=float)
        self.triangles = np.asarray(triangles, dtype=np.int64)
        self.part = np.asarray(part, dtype=np.int64)
        self.scale = float(scale)
        self.deviation = float(deviation)
        e = self.vertices[self.triangles] - self.vertices[np.roll(self.triangles, 1, axis=1)]
        #: median 3D edge length (mm): the sampling step of polylines is a fraction of it
        self.edge_length = float(np.median(np.linalg.norm(e, axis=2)))
        self._surface = _Locator(self.vertices, self.triangles)
        self._flat = _Locator(np.column_stack([self.uv, np.zeros(len(self.uv))]), self.triangles)

    @classmethod
    def of_blank(cls, blank):
        """The map of a :class:`rreo_core.blank.Blank` (its parts' meshes and placed flat positions)."""
        V, UV, T, P = [], [], [], []
        off = 0
        for i, p in enumerate(blank.parts):  # one per part
            t = triangles_of(p.mesh.triangles, p.mesh.quads)
            V.append(p.mesh.vertices)
            UV.append(p.uv)
            T.append(t + off)
            P.append(np.full(len(t), i))
            off += p.mesh.n_vertices
        from .options import FlattenOptions

        scale = FlattenOptions(**blank.options).scale if blank.options else 1.0
        deviation = float(blank.info.get("surface_deviation", 0.0))
        return cls(np.vstack(V), np.vstack(UV), np.vstack(T), np.concatenate(P), scale, deviation)

    def arrays(self) -> dict:
        """The arrays that define the map (for a sidecar file: :meth:`from_arrays` rebuilds it)."""
        return {"vertices": self.vertices, "uv": self.uv, "triangles": self.triangles, "part": self.part,
                "scale": np.array(self.scale), "deviation": np.array(self.deviation)}

    @classmethod
    def from_arrays(cls, arrays):
        return cls(arrays["vertices"], arrays["uv"], arrays["triangles"], arrays["part"], float(arrays["scale"]),
                   float(arrays["deviation"]))

    def locate_3d(self, xyz_mm):
        """``(uv (n, 2), xyz on the mesh (n, 3), part (n,), dist (n,))`` of 3D points (mm)."""
        tri, bary, dist = self._surface.locate(xyz_mm)
        corners = self.triangles[tri]
        uv = np.einsum("nk,nkd->nd", bary, self.uv[corners])
        on = np.einsum("nk,nkd->nd", bary, self.vertices[corners])
        return uv, on, self.part[tri], dist

    def locate_2d(self, uv):
        """``(xyz (n, 3) mm, part (n,), dist (n,))`` of flat points (mm, the blank's frame)."""
        tri, bary, dist = self._flat.locate(np.column_stack([uv, np.zeros(len(uv))]))
        corners = self.triangles[tri]
        return np.einsum("nk,nkd->nd", bary, self.vertices[corners]), self.part[tri], dist

    def to_2d(self, xyz, tolerance=MARK_TOLERANCE_MM, *, what="point"):
        """Flat positions (n, 2) mm of 3D points given in the caller's unit.

        Raises
        ------
        MarkError
            Points farther than ``tolerance`` (mm) from the surface, named by index.
        """
        P = _points(xyz, 3, what) * self.scale
        uv, _, _, dist = self.locate_3d(P)
        _check_near(dist, tolerance, what, "surface")
        return uv

    def to_3d(self, uv, tolerance=MARK_TOLERANCE_MM, *, what="point"):
        """3D surface points (n, 3), in the caller's unit, of flat points (mm, the blank's frame).

        Raises
        ------
        MarkError
            Points farther than ``tolerance`` (mm) from the blank (outside it, in a hole), named by index.
        """
        Q = _points(uv, 2, what)
        xyz, _, dist = self.locate_2d(Q)
        _check_near(dist, tolerance, what, "blank")
        return xyz / self.scale

    def map_polyline(self, xyz, kind="mark", source="", tolerance=MARK_TOLERANCE_MM, closed=False):
        """A 3D polyline (or one point) on the surface as marks on the blank.

        Each given point maps to its flat position; between two of them on one part the mark
        is the straight flat segment (the development of the shortest path on the surface),
        cut where it leaves the blank (a hole, a notch); across a gap of the blank (a cut
        seam, another part) or off the surface it is split where it leaves, found by
        bisection along the 3D chord.

        Parameters
        ----------
        xyz : (k, 3) float
            Points in the caller's unit; one row is a point mark.
        kind, source : str
            Of the marks made.
        tolerance : float
            Largest distance (mm) of a point from the surface.
        closed : bool
            The polyline closes on itself (a hole's rim).

        Returns
        -------
        list of Mark
            One per piece on the blank.

        Raises
        ------
        MarkError
            A point mark off the surface, or a polyline with no point on it (named with ``source``).
        """
        what = f"mark {source}" if source else "mark"
        P = _points(xyz, 3, what) * self.scale
        uvP, _, partP, distP = self.locate_3d(P)
        if len(P) == 1 or not (distP <= tolerance).any():
            _check_near(distP, tolerance, what, "surface")
        if len(P) == 1:
            return [Mark("point" if kind == "mark" else kind, uvP, int(partP[0]), source)]
        if closed:
            P, uvP, partP, distP = (np.concatenate([a, a[:1]]) for a in (P, uvP, partP, distP))
        on = distP <= tolerance
        a, b = np.arange(len(P) - 1), np.arange(1, len(P))
        d3 = np.linalg.norm(P[b] - P[a], axis=1)
        d2 = np.linalg.norm(uvP[b] - uvP[a], axis=1)
        flat = on[a] & on[b] & (partP[a] == partP[b]) & (d2 <= SPLIT_STRETCH * d3 + tolerance)
        # stream of flat points keyed by (segment + parameter): given points, samples, crossings
        keys, uvs, parts, kept = [a + 0.0, [len(P) - 1.0]], [uvP], [partP], [on]
        ranks = [np.zeros(len(P))]
        # 1. flat segments: sampled in the flat, cut where they leave the blank
        f = np.flatnonzero(flat)
        n = np.maximum(1, np.ceil(d2[f] / (SAMPLE_FRACTION * self.edge_length)).astype(np.int64))
        seg = np.repeat(f, n - 1)
        t = (np.arange(int((n - 1).sum())) - np.repeat(np.cumsum(n - 1) - (n - 1), n - 1) + 1) / np.repeat(n, n - 1)
        Q = uvP[seg] + t[:, None] * (uvP[seg + 1] - uvP[seg])
        _, qpart, qd = self.locate_2d(Q) if len(Q) else (None, np.zeros(0, np.int64), np.zeros(0))
        inside = qd <= EDGE_FIND_MM
        keys.append(seg + t)
        uvs.append(Q)
        parts.append(qpart)
        kept.append(inside)
        ranks.append(np.zeros(len(Q)))
        # where a flat segment leaves or re-enters the blank: between neighbours of the stream that differ
        sk = np.concatenate([f + 0.0, seg + t])
        order = np.argsort(sk, kind="stable")
        sk, sin_ = sk[order], np.concatenate([np.ones(len(f), bool), inside])[order]
        sseg = np.floor(sk).astype(np.int64)
        nxt = np.concatenate([sk[1:], [np.inf]])
        nxt = np.where(np.concatenate([sseg[1:] == sseg[:-1], [False]]), nxt, sseg + 1.0)
        change = sin_ != np.concatenate([sin_[1:], [True]])
        t0, t1, sg = sk[change] - sseg[change], nxt[change] - sseg[change], sseg[change]
        tc = self._flat_crossing(uvP[sg], uvP[sg + 1], t0, t1, sin_[change])
        keys.append(sg + tc)
        uvs.append(uvP[sg] + tc[:, None] * (uvP[sg + 1] - uvP[sg]))
        parts.append(partP[sg])
        kept.append(np.ones(len(sg), bool))
        ranks.append(np.zeros(len(sg)))
        # 2. other segments: where each side that is on the surface ends, along the 3D chord;
        # in the stream: first side's end (rank 1), a break (rank 2), other side's start (rank 3)
        for ends, rank in ((on[a] & ~flat, 1), (on[b] & ~flat, 3)):  # the two sides of a break
            g = np.flatnonzero(ends)
            src = g if rank == 1 else g + 1
            _, uvE = self._last_joined(P[src], P[2 * g + 1 - src], uvP[src], partP[src], tolerance)
            keys.append(g + 0.5)
            uvs.append(uvE)
            parts.append(partP[src])
            kept.append(np.ones(len(g), bool))
            ranks.append(np.full(len(g), rank))
        gap = np.flatnonzero(~flat)
        keys.append(gap + 0.5)
        uvs.append(np.zeros((len(gap), 2)))
        parts.append(np.zeros(len(gap), np.int64))
        kept.append(np.zeros(len(gap), bool))
        ranks.append(np.full(len(gap), 2))
        K, U, PT, KEEP, RANK = (np.concatenate(x) for x in (keys, uvs, parts, kept, ranks))
        o = np.lexsort((RANK, K))
        K, U, PT, KEEP = K[o], U[o], PT[o], KEEP[o]
        cut = np.flatnonzero(KEEP[1:] != KEEP[:-1]) + 1
        out = []
        whole = bool(KEEP.all())
        for lo, hi in zip(np.concatenate([[0], cut]), np.concatenate([cut, [len(K)]])):  # one per piece
            if not KEEP[lo]:
                continue
            piece = U[lo:hi]
            if whole and closed:
                piece = piece[:-1]  # the closing point repeats the first
            if len(piece) < 2 or np.ptp(piece, axis=0).max() <= EDGE_FIND_MM:
                continue  # a crumb where a line touches a rim
            keep = simplify_open(piece, MARK_SIMPLIFY_MM)
            out.append(Mark(kind, piece[keep], int(PT[lo]), source, closed=whole and closed))
        return out

    def map_centre(self, rim, source="", tolerance=MARK_TOLERANCE_MM):
        """The centre of a hole as a point mark: the area centroid of its rim (k, 3) mapped flat.

        The 3D centre of a hole is not on the surface; the centroid of the developed rim is
        the centre of the flat hole, where a punch or a drill goes.

        Raises
        ------
        MarkError
            A rim point off the surface, or a rim over two parts.
        """
        what = f"mark {source}" if source else "mark"
        uv, _, part, dist = self.locate_3d(_points(rim, 3, what) * self.scale)
        _check_near(dist, tolerance, what, "surface")
        if np.any(part != part[0]):
            raise MarkError(f"{what}: the rim lies on two parts of the blank")
        return Mark("point", polygon_centroid(uv)[None], int(part[0]), source)

    def _flat_crossing(self, A, B, t0, t1, inside0, rounds=50):
        """Parameter on flat segments ``A -> B`` where the blank's boundary lies between ``t0``
        (inside the blank when ``inside0``) and ``t1`` (the other side), by bisection."""
        lo, hi = t0.copy(), t1.copy()  # lo on the side of t0
        for _ in range(rounds if len(A) else 0):  # bisection rounds, vectorised over the crossings
            mid = 0.5 * (lo + hi)
            _, _, d = self.locate_2d(A + mid[:, None] * (B - A))
            same = (d <= EDGE_FIND_MM) == inside0
            lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
        return np.where(inside0, lo, hi)  # the last point inside

    def _last_joined(self, A, B, uvA, partA, tolerance, rounds=40):
        """``(parameter (n,), flat position (n, 2))`` of the last point on each 3D segment ``A -> B``
        (mm) still joined to ``A`` (on the surface, on ``A``'s part, not across a gap of the
        blank), by bisection."""
        lo, hi = np.zeros(len(A)), np.ones(len(A))
        for _ in range(rounds if len(A) else 0):  # bisection rounds, vectorised over the breaks
            mid = 0.5 * (lo + hi)
            M = A + mid[:, None] * (B - A)
            uvM, _, pM, dM = self.locate_3d(M)
            ok = (dM <= tolerance) & (pM == partA)
            ok &= np.linalg.norm(uvM - uvA, axis=1) <= SPLIT_STRETCH * np.linalg.norm(M - A, axis=1) + tolerance
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        if not len(A):
            return lo, np.zeros((0, 2))
        return lo, self.locate_3d(A + lo[:, None] * (B - A))[0]

def resample(P, step, segments=False):
    """The polyline ``P`` (k, d) with points inserted so that no step is longer than ``step``
    (and, with ``segments``, the index of the given segment each point starts on)."""
    seg = np.diff(P, axis=0)
    n = np.maximum(1, np.ceil(np.linalg.norm(seg, axis=1) / max(step, 1e-12)).astype(np.int64))
    first = np.repeat(np.arange(len(seg)), n)
    frac = (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    S = np.vstack([P[first] + frac[:, None] * seg[first], P[-1:]])
    return (S, np.concatenate([first, [len(seg)]])) if segments else S


def polygon_centroid(points) -> np.ndarray:
    """(2,) area centroid of a closed polygon (k, 2) (its vertex mean if it has no area)."""
    p = np.asarray(points, dtype=float)
    q = np.roll(p, -1, axis=0)
    cr = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    a = cr.sum() / 2.0
    if abs(a) <= 1e-12 * max(1.0, float(np.ptp(p, axis=0).max()) ** 2):
        return p.mean(axis=0)
    return ((p + q) * cr[:, None]).sum(axis=0) / (6.0 * a)


def _points(x, d, what):
    try:
        P = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise MarkError(f"{what}: expected numbers, an ({d},) point or an (n, {d}) array") from None
    if P.ndim == 1 and P.shape == (d,):
        P = P[None]
    if P.ndim != 2 or P.shape[1] != d or len(P) == 0:
        raise MarkError(f"{what}: expected an ({d},) point or an (n, {d}) array, got shape {P.shape}")
    if not np.isfinite(P).all():
        raise MarkError(f"{what}: point {int(np.flatnonzero(~np.isfinite(P).all(axis=1))[0])} is not finite")
    return P


def _check_near(dist, tolerance, what, where):
    far = np.flatnonzero(dist > tolerance)
    if len(far):
        shown = ", ".join(f"{i} ({dist[i]:.3g} mm)" for i in far[:5]) + (" ..." if len(far) > 5 else "")
        raise MarkError(f"{what}: {len(far)} of {len(dist)} point(s) are off the {where} by more than the "
                        f"tolerance {tolerance:g} mm: {shown}")


def read_points_csv(path, dim=3):
    """Polylines and points of a CSV file: ``x,y,z`` rows (``u,v`` for ``dim=2``).

    A header line is allowed; a blank line separates polylines; a polyline of one row is a
    point.  Commas, semicolons, tabs or spaces separate the numbers.

    Returns
    -------
    list of (k, dim) float

    Raises
    ------
    FileFormatError
        A row that is not ``dim`` numbers (its line number is given), or no rows at all.
    """
    out, cur, first = [], [], True
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            text = fh.read()
    except OSError as exc:
        raise FileFormatError(f"{os.fspath(path)}: cannot read the points file: {exc.strerror or exc}") from None
    for no, line in enumerate(text.splitlines(), start=1):  # one per line of the file
        cells = [c for c in next(csv.reader([line.replace(";", ",").replace("\t", ",")]), []) if c.strip()]
        if len(cells) == 1:
            cells = cells[0].split()
        if not cells:
            if cur:
                out.append(np.array(cur))
                cur = []
            continue
        header, first = first, False
        try:
            row = [float(c) for c in cells]
        except ValueError:
            if header:
                continue
            raise FileFormatError(f"{os.fspath(path)}: line {no} is not {dim} numbers: {line.strip()!r}") from None
        if len(row) != dim or not np.isfinite(row).all():
            raise FileFormatError(f"{os.fspath(path)}: line {no} has {len(row)} value(s), expected {dim} "
                                  f"({'x,y,z' if dim == 3 else 'u,v'}): {line.strip()!r}")
        cur.append(row)
    if cur:
        out.append(np.array(cur))
    if not out:
        raise FileFormatError(f"{os.fspath(path)}: no points in the file (rows of {'x,y,z' if dim == 3 else 'u,v'})")
    return out


def user_marks(smap, items, tolerance=MARK_TOLERANCE_MM, kind="mark", prefix="marks"):
    """Marks of a list of points ``(3,)`` and polylines ``(k, 3)``, labelled ``prefix[i]``."""
    out = []
    for i, it in enumerate(items):  # one per user mark
        out += smap.map_polyline(it, kind, f"{prefix}[{i}]", tolerance)
    return out


def map_back(json_path, points_path, project=None) -> str:
    """``rreo map-back``: flat points of a CSV mapped onto the surface of a blank, as CSV text.

    Parameters
    ----------
    json_path : str
        The ``--json`` of ``rreo flatten``; its ``map_file`` (the ``--map-out`` file, relative
        to the JSON's folder) holds the map (:meth:`SurfaceMap.arrays`).
    points_path : str
        ``u,v`` rows in mm, the blank's frame (:func:`read_points_csv` with ``dim=2``).
    project : callable, optional
        ``project((n, 3) mm) -> (n, 3) mm`` onto the exact surface (the CAD path).

    Returns
    -------
    str
        ``x,y,z`` rows in the input's unit, a blank line between polylines as in the input.

    Raises
    ------
    FileFormatError
        A JSON without its map file (not written by ``rreo flatten --json``), a bad CSV.
    MarkError
        Points off the blank (outside it or in a hole), named by their index.
    """
    import json

    try:
        with open(json_path, encoding="utf-8") as fh:
            meta = json.load(fh)
        name = meta["map_file"]
    except (OSError, ValueError, KeyError, TypeError):
        raise FileFormatError(f"{os.fspath(json_path)}: not a blank's JSON with its map (write them with "
                              "'rreo flatten ... --json BLANK.json --map-out BLANK.npz')") from None
    path = os.path.join(os.path.dirname(os.path.abspath(json_path)), name)
    try:
        with np.load(path) as z:
            smap = SurfaceMap.from_arrays(dict(z))
    except (OSError, ValueError, KeyError) as exc:
        raise FileFormatError(f"{path}: the blank's map cannot be read ({exc}); flatten again with --map-out") from None
    given = (meta.get("options") or {}).get("mark_tolerance")
    tol = float(given) if given is not None else MARK_TOLERANCE_MM + smap.deviation
    polys = read_points_csv(points_path, dim=2)
    uv = np.vstack(polys)
    xyz = smap.to_3d(uv, tol, what=os.path.basename(os.fspath(points_path)))
    if project is not None:
        xyz = project(xyz * smap.scale) / smap.scale
    rows, k = ["x,y,z"], 0
    for i, p in enumerate(polys):  # one per polyline, blank lines between them
        if i:
            rows.append("")
        rows += [f"{x:.9g},{y:.9g},{z:.9g}" for x, y, z in xyz[k : k + len(p)]]
        k += len(p)
    return "\n".join(rows) + "\n"
