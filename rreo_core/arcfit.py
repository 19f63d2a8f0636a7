"""Cutter geometry: lines, arcs and full circles fitted to a blank's closed loops within a tolerance.

Nesting and cutting software (Deepnest, SVGnest, laser and water-jet CAM) wants lines and arcs,
not thousands of chords, and a round hole as one circle.  This module is the one place where a
developed loop becomes that geometry; the DXF and SVG writers (and the FreeCAD Sketch and the
CadQuery face) take its :class:`FittedLoop` and never simplify on their own.

The fit
-------
1. **Corners.**  A vertex whose turn angle (between its two chords) is at least
   ``CORNER_ANGLE_DEG``, or at least ``CORNER_MIN_DEG`` and ``CORNER_RATIO`` times the discrete
   curvature (turn / mean chord length) of both neighbours, is a corner: a smooth curve sampled
   finely turns little and about as much as its neighbours, a corner turns sharply at one vertex.
   Segments join at corners and never span them.
2. **Circle.**  A loop without corners whose least-squares circle is within ``tol`` of it, both
   ways, and whose points go round it once in order, becomes one circle.
3. **Greedy longest spans.**  From each corner (or vertex 0 of a smooth loop) the span to the
   farthest vertex is grown by doubling and bisection, each candidate checked at once for all its
   points: the chord (a line) if it is within ``tol``, otherwise the least-squares arc through the
   span's two end vertices (closed form, :func:`_arc_bulge`).  Joints are vertices of the loop, so
   the loop closes exactly.
4. **Tangent joints.**  Where two segments meet at a smooth vertex, both are turned to the common
   tangent (the mean of their two tangents, or the line's own direction next to a line): an arc
   with a prescribed end tangent is refitted as a biarc (two arcs through a joint point, the
   classic equal-parameter construction) when that stays within ``tol``, otherwise the joint is
   left as it was and counted in :attr:`FittedLoop.n_kinks`.

Every segment's deviation is measured both ways against the dense loop: the dense loop's vertices
and chords (exactly: the distance to a line or circle is extreme at vertices or at the foot of
the centre on a chord) against the segment, and the segment against the chords it replaces
(exactly for lines, at ``ARC_SAMPLES`` points per chord for arcs).  The loop's Hausdorff deviation
is the largest of these; it is at most ``tol``.

Only numpy; loops run over produced segments and over the doubling and bisection steps (which
check every start of a loop at once up to ``BATCH_REACH`` chords), never over points.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .errors import InputError

#: A turn of at least this much at one vertex is a corner whatever its neighbours do (degrees).
CORNER_ANGLE_DEG = 30.0
#: Smallest turn that can be a corner by comparison with its neighbours (degrees).
CORNER_MIN_DEG = 5.0
#: A turn is a corner when its curvature (turn / mean chord) is this many times both neighbours'.
CORNER_RATIO = 4.0
#: Points per chord at which an arc is compared with the chord it replaces.
ARC_SAMPLES = 6
#: Largest sweep of one arc segment (radians): beyond it an arc's end points are too close to
#: define it well, and one full turn is a circle.
MAX_SWEEP = 1.5 * math.pi
#: Fewest points a loop needs to become one circle.
MIN_CIRCLE_POINTS = 8
#: Fraction of the tolerance the greedy spans use when joints are made tangent afterwards: the
#: rest is the room the tangent arcs need to move within the tolerance.
TANGENT_SLACK = 0.5
#: Tangent mismatch (radians) below which a constructed arc ends along its prescribed tangent.
TANGENT_EPS = 1e-9
#: One arc is tangent at both ends when its end tangent is within this angle (radians) of the
#: prescribed one; otherwise two arcs (a biarc) are used.
TANGENT_ARC_RAD = 1e-6
#: A joint at a smooth vertex whose tangents differ by more than this (radians) is a kink.
KINK_ANGLE = 1e-4
#: Two arcs are one circle when centres and radii agree to this fraction of the tolerance.
SAME_CIRCLE_RTOL = 0.05
#: Vertices by which a joint may move back along a line so that the arc after it is tangent.
MAX_JOINT_SHIFT = 2


@dataclasses.dataclass(frozen=True, eq=False)
class FittedLoop:
    """One closed loop as lines and arcs (a closed polyline with bulges), or one full circle.

    Attributes
    ----------
    points : (m, 2) float
        Start point of each segment; segment ``j`` ends at ``points[(j + 1) % m]``.  Empty
        (0, 2) for a circle.
    bulges : (m,) float
        ``tan(sweep / 4)`` of each segment (DXF's bulge): 0 for a line, positive for an arc
        turning counter-clockwise from its start to its end.
    centre : (2,) float or None
        Centre of the circle when the loop is one full circle.
    radius : float
        The circle's radius (0 when the loop is not a circle).
    ccw : bool
        Orientation of the loop (outer loops counter-clockwise, holes clockwise).
    is_outer : bool
    part : int
    deviation : float
        Hausdorff distance, both ways, between this geometry and the dense loop it replaces.
    n_source : int
        Number of points of the dense loop.
    n_kinks : int
        Joints next to an arc, at smooth vertices of the dense loop, that could not be made
        tangent within the tolerance.
    """

    points: np.ndarray
    bulges: np.ndarray
    centre: np.ndarray | None
    radius: float
    ccw: bool
    is_outer: bool
    part: int
    deviation: float
    n_source: int
    n_kinks: int = 0

    @property
    def is_circle(self) -> bool:
        return self.centre is not None

    @property
    def n_entities(self) -> int:
        """Lines, arcs or circle that make this loop."""
        return 1 if self.is_circle else len(self.points)

    def segments(self) -> dict:
        """Each segment as plain arrays, for writers that want centres and angles.

        Returns
        -------
        dict
            ``start``, ``end`` (m, 2); ``centre`` (m, 2) (NaN for lines); ``radius`` (m,) (0 for
            lines); ``sweep`` (m,) signed included angle, positive counter-clockwise (0 for
            lines); ``is_arc`` (m,) bool.  A circle is one segment from and to its point at angle
            0 with sweep +-2 pi.
        """
        if self.is_circle:
            s = self.centre + np.array([self.radius, 0.0])
            return {"start": s[None], "end": s[None], "centre": self.centre[None].copy(),
                    "radius": np.array([self.radius]), "sweep": np.array([2 * math.pi if self.ccw else -2 * math.pi]),
                    "is_arc": np.array([True])}
        a = self.points
        b = np.roll(a, -1, axis=0)
        c, r, _, sweep = _arc_params(a, b, self.bulges)
        return {"start": a, "end": b, "centre": c, "radius": r, "sweep": sweep, "is_arc": self.bulges != 0}

    def sample(self, step: float) -> np.ndarray:
        """Dense points along the geometry, at most ``step`` apart along arcs, (k, 2), not closed."""
        if self.is_circle:
            n = max(MIN_CIRCLE_POINTS, int(math.ceil(2 * math.pi * self.radius / step)))
            t = 2 * math.pi * np.arange(n) / n * (1 if self.ccw else -1)
            return self.centre + self.radius * np.column_stack([np.cos(t), np.sin(t)])
        s = self.segments()
        lens = np.where(s["is_arc"], np.abs(s["sweep"]) * s["radius"], np.linalg.norm(s["end"] - s["start"], axis=1))
        counts = np.maximum(1, np.ceil(lens / step).astype(np.int64))
        seg = np.repeat(np.arange(len(counts)), counts)
        tau = (np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)) / counts[seg]
        line = s["start"][seg] + tau[:, None] * (s["end"][seg] - s["start"][seg])
        c = np.nan_to_num(s["centre"][seg])
        a0 = np.arctan2(s["start"][seg, 1] - c[:, 1], s["start"][seg, 0] - c[:, 0]) + tau * s["sweep"][seg]
        arc = c + s["radius"][seg, None] * np.column_stack([np.cos(a0), np.sin(a0)])
        return np.where(s["is_arc"][seg, None], arc, line)

    @property
    def area(self) -> float:
        """Signed area enclosed (positive counter-clockwise), exact for lines and arcs."""
        if self.is_circle:
            return math.pi * self.radius**2 * (1 if self.ccw else -1)
        a = self.points
        b = np.roll(a, -1, axis=0)
        poly = 0.5 * float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]))
        _, r, _, th = _arc_params(a, b, self.bulges)
        return poly + float(np.sum(0.5 * r**2 * (th - np.sin(th))))

    def tangent_mismatch(self) -> np.ndarray:
        """Angle (radians) between the end tangent of segment ``j - 1`` and the start tangent of ``j``, (m,)."""
        if self.is_circle:
            return np.zeros(1)
        a = self.points
        b = np.roll(a, -1, axis=0)
        t0, t1 = _end_tangents(a, b, self.bulges)
        t_in = np.roll(t1, 1, axis=0)
        return np.abs(np.arctan2(_cross(t_in, t0), np.einsum("ij,ij->i", t_in, t0)))


def _cross(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _perp(u):
    return np.stack([-u[..., 1], u[..., 0]], axis=-1)


def _arc_params(a, b, bulge):
    """Centre (NaN for lines), radius (0 for lines), start angle and sweep of bulge segments."""
    a, b, bulge = np.atleast_2d(a), np.atleast_2d(b), np.atleast_1d(np.asarray(bulge, dtype=float))
    d = b - a
    h = 0.5 * np.hypot(d[:, 0], d[:, 1])
    is_arc = bulge != 0
    safe = np.where(is_arc, bulge, 1.0)
    n = _perp(d) / np.where(h > 0, 2 * h, 1.0)[:, None]
    c = 0.5 * (a + b) + n * (h * (1 - safe**2) / (2 * safe))[:, None]
    c = np.where(is_arc[:, None], c, np.nan)
    r = np.where(is_arc, h * (1 + bulge**2) / (2 * np.abs(safe)), 0.0)
    th0 = np.arctan2(a[:, 1] - c[:, 1], a[:, 0] - c[:, 0])
    return c, r, th0, 4 * np.arctan(bulge)


def _end_tangents(a, b, bulge):
    """Unit tangents at the start and the end of bulge segments, each (m, 2)."""
    d = b - a
    u = d / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-300)[:, None]
    half = 2 * np.arctan(bulge)  # half the sweep

    def rot(v, ang):
        ca, sa = np.cos(ang), np.sin(ang)
        return np.column_stack([ca * v[:, 0] - sa * v[:, 1], sa * v[:, 0] + ca * v[:, 1]])

    return rot(u, -half), rot(u, half)


def _segment_distance(p, a, b):
    """Distance of points ``p`` (..., 2) to segments ``a``-``b`` broadcast against them."""
    # written with elementwise ufuncs only: these arrays are small and called often, so numpy's
    # per-call overhead (norm, clip, sum with axis) costs more than the arithmetic
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    px, py = p[..., 0] - a[..., 0], p[..., 1] - a[..., 1]
    ln2 = dx * dx + dy * dy
    t = (px * dx + py * dy) / np.where(ln2 > 0, ln2, 1.0)
    t = np.minimum(np.maximum(t, 0.0), 1.0)
    return np.hypot(px - t * dx, py - t * dy)


def corners(points) -> np.ndarray:
    """Boolean mask of the corner vertices of a closed loop (see the module docstring), (k,)."""
    p = np.asarray(points, dtype=float)
    e = np.roll(p, -1, axis=0) - p  # chord i -> i + 1
    ln = np.linalg.norm(e, axis=1)
    e_in = np.roll(e, 1, axis=0)
    turn = np.abs(np.arctan2(_cross(e_in, e), np.einsum("ij,ij->i", e_in, e)))
    kappa = turn / np.maximum(0.5 * (ln + np.roll(ln, 1)), 1e-300)
    nb = np.maximum(np.roll(kappa, 1), np.roll(kappa, -1))
    return (turn >= math.radians(CORNER_ANGLE_DEG)) | ((turn >= math.radians(CORNER_MIN_DEG)) & (kappa >= CORNER_RATIO * nb))


def _arc_param(q, c, r, th0, sweep):
    """Position (0..1) of points ``q`` along the arc by angle, and whether they fall inside it."""
    u = (np.arctan2(q[:, 1] - c[1], q[:, 0] - c[0]) - th0) * math.copysign(1.0, sweep)
    u = np.mod(u, 2 * math.pi)
    w = abs(sweep)
    inside = u <= w
    # outside the sweep: the nearer end by angle
    tau = np.where(inside, u / w, np.where(u - w < 2 * math.pi - u, 1.0, 0.0))
    return tau, inside


def _arc_point(c, r, th0, sweep, tau):
    ang = th0 + tau * sweep
    return np.stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang)], axis=-1)


def _distance_to_arc(x, c, r, th0, sweep, a, b):
    """Distance of points ``x`` (k, 2) to the arc (exact)."""
    _, inside = _arc_param(x, c, r, th0, sweep)
    radial = np.abs(np.hypot(x[:, 0] - c[0], x[:, 1] - c[1]) - r)
    ends = np.minimum(np.hypot(x[:, 0] - a[0], x[:, 1] - a[1]), np.hypot(x[:, 0] - b[0], x[:, 1] - b[1]))
    return np.where(inside, radial, ends)


def _line_deviation(q, tol=math.inf) -> float:
    """Hausdorff distance, both ways, between the chord ``q[0]``-``q[-1]`` and the polyline ``q``."""
    a, b = q[0], q[-1]
    d = b - a
    ln2 = float(d @ d)
    if ln2 == 0:
        return math.inf
    t = np.minimum(np.maximum(((q - a) @ d) / ln2, 0.0), 1.0)
    foot = a + t[:, None] * d
    # polyline -> line: distance to a segment is convex along a chord, extreme at its vertices
    d1 = np.hypot(q[:, 0] - foot[:, 0], q[:, 1] - foot[:, 1]).max()
    if d1 > tol:
        return float(d1)
    # line -> polyline: the line's piece between the feet of chord k's ends against chord k
    # (also convex, so its two ends bound it); the pieces cover the whole line
    d2 = np.maximum(_segment_distance(foot[:-1], q[:-1], q[1:]), _segment_distance(foot[1:], q[:-1], q[1:])).max()
    return float(max(d1, d2))


def _arc_deviation(q, c, r, th0, sweep, tol=math.inf) -> float:
    """Hausdorff distance, both ways, between an arc from ``q[0]`` to ``q[-1]`` and the polyline ``q``."""
    a, b = q[0], q[-1]
    d0 = _distance_to_arc(q, c, r, th0, sweep, a, b).max()
    if d0 > tol:
        return float(d0)
    # polyline -> arc: along a chord |x - c| is convex, so the distance to the circle is extreme
    # at the chord's ends or at the foot of the centre on it
    d = q[1:] - q[:-1]
    ln2 = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
    t = ((c[0] - q[:-1, 0]) * d[:, 0] + (c[1] - q[:-1, 1]) * d[:, 1]) / np.where(ln2 > 0, ln2, 1.0)
    feet = q[:-1] + np.minimum(np.maximum(t, 0.0), 1.0)[:, None] * d
    d1 = max(d0, _distance_to_arc(feet, c, r, th0, sweep, a, b).max())
    # arc -> polyline: the arc between the angles of chord k's ends, sampled, against chord k
    tau, _ = _arc_param(q, c, r, th0, sweep)
    tau[0], tau[-1] = 0.0, 1.0
    f = np.linspace(0.0, 1.0, ARC_SAMPLES + 2)
    tt = tau[:-1, None] + (tau[1:] - tau[:-1])[:, None] * f[None]
    x = _arc_point(c, r, th0, sweep, tt)
    d2 = _segment_distance(x, q[:-1, None], q[1:, None]).max()
    return float(max(d1, d2))


def _arc_bulge(q) -> float:
    """Bulge of the least-squares arc through ``q[0]`` and ``q[-1]`` (algebraic fit, closed form).

    With the centre ``m + s n`` on the chord's bisector (``m`` the chord's midpoint, ``n`` its
    left normal, ``h`` half its length), ``|x - c|^2 - r^2 = |x - m|^2 - h^2 - 2 s (x - m).n``
    is linear in ``s``; its least-squares zero is ``s``.
    """
    a, b = q[0], q[-1]
    m = 0.5 * (a + b)
    h = 0.5 * float(np.linalg.norm(b - a))
    if h == 0:
        return math.nan
    n = _perp(b - a) / (2 * h)
    rel = q[1:-1] - m
    w = rel @ n
    g = np.einsum("ij,ij->i", rel, rel) - h * h
    ww = float(w @ w)
    if ww == 0:
        return 0.0
    s = float(w @ g) / (2 * ww)
    r = math.hypot(h, s)
    side = 1.0 if w.sum() >= 0 else -1.0
    # signed sagitta towards the left normal, without cancellation when the centre is far
    sag = side * (h * h / (r + abs(s)) if side * s < 0 else r + abs(s))
    return -sag / h


def _fit_span(q, tol):
    """``(bulge, deviation)`` of the best segment for the span ``q`` within ``tol``, or None."""
    dl = _line_deviation(q, tol)
    if dl <= tol:
        return 0.0, dl
    if len(q) < 3:
        return None
    bulge = _arc_bulge(q)
    if not np.isfinite(bulge) or abs(4 * math.atan(bulge)) > MAX_SWEEP:
        return None
    c, r, th0, sweep = _arc_params(q[0], q[-1], bulge)
    da = _arc_deviation(q, c[0], r[0], th0[0], sweep[0], tol)
    return (bulge, da) if da <= tol else None


def _two_chord_spans(p, tol):
    """Vertices ``i`` from which a segment over two chords (to ``i + 2``) may fit within ``tol``, (k,) bool.

    A lower bound of both fits, for every vertex at once: the line misses the middle vertex by its
    distance to the chord ``i``-``i + 2``; the arc through the three points (the least-squares
    arc through the ends, exact here) misses the chords by their sagitta.  Where both exceed the
    tolerance the greedy keeps the single chord without trying longer spans.
    """
    a, m, b = p, np.roll(p, -1, axis=0), np.roll(p, -2, axis=0)
    line = _segment_distance(m, a, b)
    u, v = m - a, b - a
    cr = _cross(u, v)
    uu, vv, ww = np.einsum("ij,ij->i", u, u), np.einsum("ij,ij->i", v, v), np.einsum("ij,ij->i", b - m, b - m)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.sqrt(uu * vv * ww) / (2 * np.abs(cr))  # circumradius
        sag = r - np.sqrt(np.maximum(r * r - 0.25 * np.maximum(uu, ww), 0.0))
    return (line <= tol) | ~(sag > tol)


def _fit_spans(p, starts, lens, tol):
    """:func:`_fit_span` for many spans at once: ``(ok, bulge, dev)``, each (S,).

    Span ``s`` runs over ``lens[s] >= 1`` chords from vertex ``starts[s]`` (cyclic).  The spans
    are padded to the longest by repeating their end vertex: a repeated end adds zero-length
    chords at the end, which change no distance and add nothing to the arc's least-squares sums.
    """
    n = len(p)
    width = int(lens.max()) + 1
    q = p[(starts[:, None] + np.minimum(np.arange(width)[None], lens[:, None])) % n]  # (S, width, 2)
    a, b = q[:, 0], q[:, -1]
    d = b - a
    ln2 = d[:, 0] ** 2 + d[:, 1] ** 2
    safe = np.where(ln2 > 0, ln2, 1.0)
    # the line: both ways, as in _line_deviation
    t = ((q[..., 0] - a[:, None, 0]) * d[:, None, 0] + (q[..., 1] - a[:, None, 1]) * d[:, None, 1]) / safe[:, None]
    foot = a[:, None] + np.minimum(np.maximum(t, 0.0), 1.0)[..., None] * d[:, None]
    d1 = np.hypot(q[..., 0] - foot[..., 0], q[..., 1] - foot[..., 1]).max(axis=1)
    c0, c1 = q[:, :-1], q[:, 1:]
    d2 = np.maximum(_segment_distance(foot[:, :-1], c0, c1), _segment_distance(foot[:, 1:], c0, c1)).max(axis=1)
    line = np.where(ln2 > 0, np.maximum(d1, d2), math.inf)
    ok = line <= tol
    bulge = np.zeros(len(starts))
    dev = np.where(ok, line, math.inf)
    arc = ~ok & (lens >= 2) & (ln2 > 0)
    if not arc.any():
        return ok, bulge, dev
    q, a, b, d, ln2 = q[arc], a[arc], b[arc], d[arc], ln2[arc]
    # the least-squares arc through the ends, as in _arc_bulge
    m = 0.5 * (a + b)
    h = 0.5 * np.sqrt(ln2)
    nrm = _perp(d) / (2 * h)[:, None]
    rx, ry = q[:, 1:-1, 0] - m[:, None, 0], q[:, 1:-1, 1] - m[:, None, 1]
    w = rx * nrm[:, None, 0] + ry * nrm[:, None, 1]
    g = rx * rx + ry * ry - (h * h)[:, None]
    ww = (w * w).sum(axis=1)
    sc = (w * g).sum(axis=1) / (2 * np.where(ww > 0, ww, 1.0))
    r = np.hypot(h, sc)
    side = np.where(w.sum(axis=1) >= 0, 1.0, -1.0)
    sag = side * np.where(side * sc < 0, h * h / (r + np.abs(sc)), r + np.abs(sc))
    bul = np.where(ww > 0, -sag / h, 0.0)
    good = (bul != 0) & np.isfinite(bul) & (np.abs(4 * np.arctan(bul)) <= MAX_SWEEP)
    c, rad, th0, sweep = _arc_params(a, b, np.where(good, bul, 1.0))
    # both ways, as in _arc_deviation
    sgn = np.where(sweep >= 0, 1.0, -1.0)
    wabs = np.abs(sweep)

    def to_arc(x):  # distance of points x (S', k, 2) to each span's arc, and their angle parameter
        u = np.mod((np.arctan2(x[..., 1] - c[:, None, 1], x[..., 0] - c[:, None, 0]) - th0[:, None]) * sgn[:, None], 2 * math.pi)
        inside = u <= wabs[:, None]
        radial = np.abs(np.hypot(x[..., 0] - c[:, None, 0], x[..., 1] - c[:, None, 1]) - rad[:, None])
        ends = np.minimum(np.hypot(x[..., 0] - a[:, None, 0], x[..., 1] - a[:, None, 1]),
                          np.hypot(x[..., 0] - b[:, None, 0], x[..., 1] - b[:, None, 1]))
        tau = np.where(inside, u / wabs[:, None], np.where(u - wabs[:, None] < 2 * math.pi - u, 1.0, 0.0))
        return np.where(inside, radial, ends), tau

    dq, tau = to_arc(q)
    e = q[:, 1:] - q[:, :-1]
    el2 = e[..., 0] ** 2 + e[..., 1] ** 2
    te = ((c[:, None, 0] - q[:, :-1, 0]) * e[..., 0] + (c[:, None, 1] - q[:, :-1, 1]) * e[..., 1]) / np.where(el2 > 0, el2, 1.0)
    feet = q[:, :-1] + np.minimum(np.maximum(te, 0.0), 1.0)[..., None] * e
    da1 = np.maximum(dq.max(axis=1), to_arc(feet)[0].max(axis=1))
    tau[:, 0] = 0.0
    tau[np.arange(q.shape[1])[None] >= lens[arc][:, None]] = 1.0  # the end and its padding
    f = np.linspace(0.0, 1.0, ARC_SAMPLES + 2)
    tt = tau[:, :-1, None] + (tau[:, 1:] - tau[:, :-1])[..., None] * f
    ang = th0[:, None, None] + tt * sweep[:, None, None]
    x = np.stack([c[:, None, None, 0] + rad[:, None, None] * np.cos(ang), c[:, None, None, 1] + rad[:, None, None] * np.sin(ang)], axis=-1)
    da2 = _segment_distance(x, q[:, :-1, None], q[:, 1:, None]).max(axis=(1, 2))
    da = np.where(good, np.maximum(da1, da2), math.inf)
    fits = da <= tol
    where = np.flatnonzero(arc)
    ok[where] = fits
    bulge[where] = np.where(fits, bul, 0.0)
    dev[where] = np.where(fits, da, math.inf)
    return ok, bulge, dev


#: Span lengths (chords) the reach of every vertex is found for at once; longer spans are grown
#: one start at a time, where the walk needs them.
BATCH_REACH = 16


def _reach_table(p, tol, limit, can_grow):
    """For every vertex, the longest span the greedy would take from it, up to ``BATCH_REACH`` chords.

    The same doubling-then-bisection as the one-start search of :func:`_greedy`, run for all
    starts together (one :func:`_fit_spans` call per step): ``(reach, bulge, dev, open)``, where
    ``open`` marks starts whose span still fits at ``BATCH_REACH`` chords and short of ``limit``.
    """
    n = len(p)
    reach = np.ones(n, dtype=np.int64)
    bulge = np.zeros(n)
    dev = np.zeros(n)
    bad = np.full(n, -1, dtype=np.int64)
    alive = can_grow & (limit >= 2)
    step = 2
    while alive.any() and step <= BATCH_REACH:  # one batched check per doubling
        i = np.flatnonzero(alive)
        k = np.minimum(limit[i], step)
        ok, bu, de = _fit_spans(p, i, k, tol)
        good, fail = i[ok], i[~ok]
        reach[good], bulge[good], dev[good] = k[ok], bu[ok], de[ok]
        bad[fail] = k[~ok]
        alive[fail] = False
        alive[good[reach[good] >= limit[good]]] = False
        step *= 2
    open_ = alive.copy()
    todo = (bad > 0) & (bad - reach > 1)
    while todo.any():  # one batched check per bisection step
        i = np.flatnonzero(todo)
        k = (reach[i] + bad[i]) // 2
        ok, bu, de = _fit_spans(p, i, k, tol)
        good, fail = i[ok], i[~ok]
        reach[good], bulge[good], dev[good] = k[ok], bu[ok], de[ok]
        bad[fail] = k[~ok]
        todo = (bad > 0) & (bad - reach > 1)
    return reach, bulge, dev, open_


def _greedy(p, start, length, tol, max_len, can_grow, table):
    """Spans ``[(i, j, bulge, dev)]`` covering vertices ``start .. start + length`` (cyclic).

    ``table`` is :func:`_reach_table` for these limits; a span that is still open there is grown
    further here by the same doubling and bisection.
    """
    n = len(p)
    reach, t_bulge, t_dev, t_open = table
    out = []
    cur = 0
    while cur < length:  # one iteration per produced segment
        limit = min(length, cur + max_len)
        i0 = (start + cur) % n
        if not can_grow[i0] or limit - cur < 2:
            out.append([i0, (i0 + 1) % n, 0.0, 0.0])
            cur += 1
            continue
        ok_k, ok = cur + int(reach[i0]), (float(t_bulge[i0]), float(t_dev[i0]))
        if t_open[i0]:

            def fit(k):
                return _fit_span(p[(start + np.arange(cur, k + 1)) % n], tol)

            step = 2 * BATCH_REACH
            bad_k = None
            while ok_k < limit:  # doubling, then bisection: O(log span) checks
                k = min(limit, cur + step)
                r = fit(k)
                if r is None:
                    bad_k = k
                    break
                ok_k, ok = k, r
                step *= 2
            while bad_k is not None and bad_k - ok_k > 1:
                k = (ok_k + bad_k) // 2
                r = fit(k)
                if r is None:
                    bad_k = k
                else:
                    ok_k, ok = k, r
        out.append([i0, (start + ok_k) % n, ok[0], ok[1]])
        cur = ok_k
    return out


def _span(p, i, j):
    n = len(p)
    return p[(i + np.arange((j - i) % n + 1)) % n] if j != i else np.concatenate([p[i:], p[:i + 1]])


def _fit_circle(p, tol, ccw):
    """``(centre, radius, deviation)`` when the loop is within ``tol`` of a circle, else None."""
    x, y = p[:, 0], p[:, 1]
    mu = p.mean(axis=0)
    A = np.column_stack([2 * (x - mu[0]), 2 * (y - mu[1]), np.ones(len(p))])
    rhs = (x - mu[0]) ** 2 + (y - mu[1]) ** 2
    sol, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    c = mu + sol[:2]
    r2 = sol[2] + sol[0] ** 2 + sol[1] ** 2
    if not np.isfinite(r2) or r2 <= 0:
        return None
    rad = np.hypot(x - c[0], y - c[1])
    # the loop's distance from the centre ranges from the nearest point of a chord to the
    # farthest vertex; the radius halfway between is within half that range of all of it
    feet = _segment_distance(c, p, np.roll(p, -1, axis=0))
    r = 0.5 * float(rad.max() + feet.min())
    if 0.5 * float(rad.max() - feet.min()) > tol:
        return None
    sign = 1.0 if ccw else -1.0
    ang = np.unwrap(np.arctan2(y - c[1], x - c[0]))
    if not np.all(np.diff(ang) * sign > 0) or abs(ang[-1] - ang[0]) >= 2 * math.pi:
        return None  # not once round in order
    th0 = float(ang[0])
    q = np.concatenate([p, p[:1]])
    dev = _arc_deviation(q, c, r, th0, sign * 2 * math.pi)
    return (c, r, dev) if dev <= tol else None


def _joint_tangents(p, spans, corner):
    """Common tangent at every joint of ``spans`` that is a smooth vertex, NaN at corners."""
    a = p[[s[0] for s in spans]]
    b = p[[s[1] for s in spans]]
    bul = np.array([s[2] for s in spans])
    t0, t1 = _end_tangents(a, b, bul)
    t_in = np.roll(t1, 1, axis=0)
    is_line = bul == 0
    line_in = np.roll(is_line, 1)
    t = t_in + t0
    t = np.where(is_line[:, None], t0, np.where(line_in[:, None], t_in, t))
    t /= np.maximum(np.linalg.norm(t, axis=1), 1e-300)[:, None]
    smooth = ~corner[[s[0] for s in spans]] & ~(is_line & line_in)
    return np.where(smooth[:, None], t, np.nan), t0, t1


def _arc_from_tangent(a, t, b):
    """Bulge of the arc leaving ``a`` along the unit tangent ``t`` and ending at ``b``."""
    d = b - a
    return math.tan(math.atan2(float(_cross(t, d)), float(t @ d)) / 2)


def _biarc(a, ta, b, tb):
    """Joint point of the equal-parameter biarc from ``(a, ta)`` to ``(b, tb)``, or None."""
    v = b - a
    t = ta + tb
    vt = float(v @ t)
    den = 2 * (1 - float(ta @ tb))
    if abs(den) < 1e-12:
        vtb = float(v @ tb)
        if abs(vtb) < 1e-12:
            return None
        dd = float(v @ v) / (4 * vtb)
    else:
        dd = (-vt + math.sqrt(vt * vt + den * float(v @ v))) / den
    if not dd > 0:
        return None
    return 0.5 * (a + dd * ta + b - dd * tb)


def _chain_deviation(q, pts, bul) -> float:
    """Hausdorff distance, both ways, between a chain of bulge segments and the polyline ``q``."""
    a, b = pts[:-1], pts[1:]
    c, r, th0, sw = _arc_params(a, b, bul)
    # chain -> polyline: sample every piece against every chord of the span
    f = np.linspace(0.0, 1.0, ARC_SAMPLES + 2)
    xs = []
    dists = []
    for k in range(len(bul)):  # one iteration per piece (two for a biarc)
        if bul[k] == 0:
            xs.append(a[k] + f[:, None] * (b[k] - a[k]))
        else:
            xs.append(_arc_point(c[k], r[k], th0[k], sw[k], np.linspace(0, 1, 2 * len(q) + ARC_SAMPLES)))
    x = np.concatenate(xs)
    d2 = _segment_distance(x[:, None], q[None, :-1], q[None, 1:]).min(axis=1).max()
    # polyline -> chain: vertices and chord midpoints against the nearest piece
    m = np.concatenate([q, 0.5 * (q[1:] + q[:-1])])
    for k in range(len(bul)):
        dk = _distance_to_arc(m, c[k], r[k], th0[k], sw[k], a[k], b[k]) if bul[k] != 0 else _segment_distance(m, a[k], b[k])
        dists.append(dk)
    d1 = np.min(dists, axis=0).max()
    return float(max(d1, d2))


def _unit(v):
    return v / max(float(np.hypot(*v)), 1e-300)


def _tangent_fit(q, a, ta, b, tb, tol, biarc):
    """``[(start, bulge)]`` of one arc (or, if ``biarc``, two) from ``(a, ta)`` to ``(b, tb)`` within ``tol``, or None."""
    if not biarc:
        one = _arc_from_tangent(a, ta, b)
        _, t_end = _end_tangents(a[None], b[None], np.array([one]))
        if abs(_cross(t_end[0], tb)) <= TANGENT_ARC_RAD and float(t_end[0] @ tb) > 0:
            c, r, th0, sw = _arc_params(a, b, one)
            d = _arc_deviation(q, c[0], r[0], th0[0], sw[0], tol)
            if d <= tol and abs(4 * math.atan(one)) <= MAX_SWEEP:
                return [(a, one)], d
        return None
    jp = _biarc(a, ta, b, tb)
    if jp is None:
        return None
    b1 = _arc_from_tangent(a, ta, jp)
    b2 = -_arc_from_tangent(b, -tb, jp)
    if max(abs(4 * math.atan(b1)), abs(4 * math.atan(b2))) > MAX_SWEEP:
        return None
    d = _chain_deviation(q, np.array([a, jp, b]), np.array([b1, b2]))
    return ([(a, b1), (jp, b2)], d) if d <= tol else None


def _make_tangent(p, spans, corner, tol):
    """Arcs (or biarcs) that meet their neighbours tangentially at smooth joints.

    Next to a line an arc leaves along the line; between two arcs both turn to the mean of their
    tangents.  A greedy line may reach a few vertices into the curve that follows it (within the
    tolerance), or an arc a few vertices into the line; the joint is then moved along the loop by
    up to ``MAX_JOINT_SHIFT`` vertices either way until the tangent arc fits.

    Returns
    -------
    (list of (start point, bulge), float)
        The segments in loop order and their largest deviation.
    """
    n = len(p)
    m = len(spans)
    tj, _, _ = _joint_tangents(p, spans, corner)
    spans = [list(s) for s in spans]
    is_line = [s[2] == 0 for s in spans]
    smooth = [bool(np.all(np.isfinite(t))) for t in tj]
    for _ in range(2):  # the second pass sees the lines as the first pass moved their ends
        before = [tuple(sp[:2]) for sp in spans]
        out = [None] * m
        for j in range(m):  # one iteration per segment
            if is_line[j]:
                continue
            i, k = spans[j][0], spans[j][1]
            jn = (j + 1) % m
            prev_line = smooth[j] and is_line[j - 1]
            next_line = smooth[jn] and is_line[jn]
            room1 = (spans[j - 1][1] - spans[j - 1][0]) % n - 1 if prev_line else 0
            room2 = (spans[jn][1] - spans[jn][0]) % n - 1 if next_line else 0
            inner = (k - i) % n - 2  # the arc keeps at least two chords
            r1 = range(-min(MAX_JOINT_SHIFT, inner), min(MAX_JOINT_SHIFT, room1) + 1) if prev_line else [0]
            r2 = range(-min(MAX_JOINT_SHIFT, inner), min(MAX_JOINT_SHIFT, room2) + 1) if next_line else [0]
            shifts = sorted(((s1, s2) for s1 in r1 for s2 in r2 if -s1 - s2 <= inner), key=lambda x: abs(x[0]) + abs(x[1]))
            t0, t1 = _end_tangents(p[i][None], p[k][None], np.array([spans[j][2]]))
            if not (smooth[j] or smooth[jn]):
                continue
            # one arc at every shift, then a biarc at the smallest shifts: at most 25 + 3 tries
            tries = [(False, sh) for sh in shifts] + [(True, sh) for sh in shifts if abs(sh[0]) + abs(sh[1]) <= 1]
            for biarc, (s1, s2) in tries:
                i2, k2 = (i - s1) % n, (k + s2) % n
                # a line that grows over the arc's old end must still be a line within tol
                if s1 < 0 and _line_deviation(_span(p, spans[j - 1][0], i2), tol) > tol:
                    continue
                if s2 < 0 and _line_deviation(_span(p, k2, spans[jn][1]), tol) > tol:
                    continue
                a, b = p[i2], p[k2]
                ta = _unit(a - p[spans[j - 1][0]]) if prev_line else (tj[j] if smooth[j] else t0[0])
                tb = _unit(p[spans[jn][1]] - b) if next_line else (tj[jn] if smooth[jn] else t1[0])
                r = _tangent_fit(_span(p, i2, k2), a, ta, b, tb, tol, biarc)
                if r is not None:
                    spans[j][0], spans[j][1] = i2, k2
                    if prev_line:
                        spans[j - 1][1] = i2
                    if next_line:
                        spans[jn][0] = k2
                    out[j] = r
                    break
        if [tuple(sp[:2]) for sp in spans] == before:
            break
    pieces, dev = [], 0.0
    for j in range(m):  # one iteration per segment
        if out[j] is not None:
            pieces += out[j][0]
            dev = max(dev, out[j][1])
        elif is_line[j]:
            pieces.append((p[spans[j][0]], 0.0))
            dev = max(dev, _line_deviation(_span(p, spans[j][0], spans[j][1])))
        else:
            pieces.append((p[spans[j][0]], spans[j][2]))
            dev = max(dev, spans[j][3])
    return pieces, dev


def _merge_same_circle(pts, bul, tol):
    """Join consecutive arcs of one circle (a biarc whose halves agree) into one arc."""
    m = len(pts)
    if m < 3:
        return pts, bul
    c, r, _, sw = _arc_params(pts, np.roll(pts, -1, axis=0), bul)
    nxt = np.roll(np.arange(m), -1)
    same = ((bul != 0) & (bul[nxt] != 0) & (np.sign(bul) == np.sign(bul[nxt]))
            & (np.linalg.norm(c - c[nxt], axis=1) <= SAME_CIRCLE_RTOL * tol)
            & (np.abs(r - r[nxt]) <= SAME_CIRCLE_RTOL * tol) & (np.abs(sw + sw[nxt]) <= MAX_SWEEP))
    keep = np.ones(m, dtype=bool)
    out_b = bul.copy()
    j = 0
    while j < m:  # one iteration per segment; a merged pair is not merged again
        if same[j] and keep[j] and keep[nxt[j]] and nxt[j] != j and np.count_nonzero(keep) > 2:
            out_b[j] = math.tan((sw[j] + sw[nxt[j]]) / 4)
            keep[nxt[j]] = False
            j += 2
        else:
            j += 1
    return pts[keep], out_b[keep]


def fit_loop(points, tol: float, *, is_outer: bool = True, part: int = 0, tangent: bool = True) -> FittedLoop:
    """Lines, arcs or one circle within ``tol`` (Hausdorff, both ways) of a closed loop.

    Parameters
    ----------
    points : (k, 2) float
        The dense closed loop, first point not repeated.
    tol : float
        Largest deviation allowed (same unit as the points, mm for a blank); 0 keeps every chord.
    is_outer, part
        Carried into the result for the writers.
    tangent : bool
        Make joints at smooth vertices tangent (biarcs); False leaves the greedy spans as they are.

    Returns
    -------
    FittedLoop

    Raises
    ------
    InputError
        Fewer than 3 points, non-finite coordinates, negative tolerance.

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    >>> f = fit_loop(np.column_stack([3 + 10 * np.cos(t), 10 * np.sin(t)]), 0.01)
    >>> f.is_circle, round(f.radius, 6), f.centre.round(6).tolist()
    (True, 10.0, [3.0, 0.0])
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
        raise InputError(f"loop points must be (k, 2) with k >= 3, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InputError("loop points contain NaN or infinity")
    tol = float(tol)
    if not tol >= 0:
        raise InputError(f"tolerance must be >= 0, got {tol}")
    n = len(p)
    area = 0.5 * float(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(p[:, 1], np.roll(p[:, 0], -1)))
    ccw = area >= 0
    common = dict(ccw=ccw, is_outer=bool(is_outer), part=int(part), n_source=n)
    if tol == 0:
        return FittedLoop(p.copy(), np.zeros(n), None, 0.0, deviation=0.0, **common)
    corner = corners(p)
    idx = np.flatnonzero(corner)
    if len(idx) == 0 and n >= MIN_CIRCLE_POINTS:
        circ = _fit_circle(p, tol, ccw)
        if circ is not None:
            return FittedLoop(np.empty((0, 2)), np.empty(0), circ[0], circ[1], deviation=circ[2], **common)
    gtol = tol * TANGENT_SLACK if tangent else tol
    grow = _two_chord_spans(p, gtol)
    # chords from each vertex to the next break (corner, or vertex 0 of a smooth loop), capped
    # as the greedy caps them
    brk = idx if len(idx) else np.zeros(1, dtype=np.int64)
    nxt = brk[np.searchsorted(brk, np.arange(n), side="right") % len(brk)]
    limit = np.minimum((nxt - np.arange(n)) % n, n - 1)
    limit[limit == 0] = n - 1
    table = _reach_table(p, gtol, limit, grow)
    if len(idx) == 0:
        spans = _greedy(p, 0, n, gtol, n - 1, grow, table)
        if len(spans) >= 3:  # the seam at vertex 0 is arbitrary: join the last and first spans if they fit
            i, k = spans[-1][0], spans[0][1]
            r = _fit_span(_span(p, i, k), gtol)
            if r is not None:
                spans = [[i, k, r[0], r[1]]] + spans[1:-1]
    else:
        spans = []
        for s, e in zip(idx, np.roll(idx, -1)):  # one iteration per corner
            length = (e - s) % n or n
            spans += _greedy(p, s, length, gtol, n - 1, grow, table)
    if tangent and len(spans) >= 2:
        pieces, dev = _make_tangent(p, spans, corner, tol)
    else:
        pieces, dev = [(p[s[0]], s[2]) for s in spans], max(s[3] for s in spans)
    pts, bul = _merge_same_circle(np.array([pc[0] for pc in pieces]), np.array([pc[1] for pc in pieces], dtype=float), tol)
    # kinks: joints next to an arc, at smooth vertices of the dense loop, whose tangents differ
    # (a joint of two lines is a vertex of the dense loop itself, turning as much as it does)
    mism = FittedLoop(pts, bul, None, 0.0, deviation=0.0, **common).tangent_mismatch()
    smooth_joint = ~np.all(pts[:, None] == p[idx][None], axis=2).any(axis=1)
    next_to_arc = (bul != 0) | (np.roll(bul, 1) != 0)
    kinks = int(np.count_nonzero(smooth_joint & next_to_arc & (mism > KINK_ANGLE)))
    return FittedLoop(pts, bul, None, 0.0, deviation=float(dev), n_kinks=kinks, **common)


def polyline_loop(points, kept, deviation, *, is_outer=True, part=0) -> FittedLoop:
    """A :class:`FittedLoop` of straight chords through ``points[kept]`` (the dense-polyline output)."""
    p = np.asarray(points, dtype=float)
    q = p[np.asarray(kept)]
    ccw = 0.5 * float(np.dot(q[:, 0], np.roll(q[:, 1], -1)) - np.dot(q[:, 1], np.roll(q[:, 0], -1))) >= 0
    return FittedLoop(q, np.zeros(len(q)), None, 0.0, ccw=ccw, is_outer=bool(is_outer), part=int(part),
                      deviation=float(deviation), n_source=len(p))


#: Output geometries: fitted lines, arcs and circles, or the dense loop simplified to chords.
GEOMETRIES = ("arcs", "polyline")


def fit_outlines(outlines, tol: float, geometry: str = "arcs"):
    """The geometry every writer puts into a file, one :class:`FittedLoop` per loop, in loop order.

    Parameters
    ----------
    outlines : Outline or sequence of Outline
        Loops placed side by side in one plane (mm).
    tol : float
        Largest deviation from the dense loops (mm); 0 keeps every chord.
    geometry : {"arcs", "polyline"}
        ``"arcs"``: lines, arcs and circles (:func:`fit_loop`); ``"polyline"``: the dense loop
        simplified by Douglas-Peucker within ``tol`` (:func:`rreo_core.outline.simplify_closed`).

    Returns
    -------
    list of FittedLoop
        ``part`` numbers the parts over all outlines in order of first appearance of
        ``(outline index, loop.part)``.

    Raises
    ------
    InputError
        Not outlines, empty, a malformed loop, bad ``tol`` or ``geometry``, a loop that collapses
        to fewer than three chords at ``tol``.
    """
    from .outline import Outline, simplify_closed

    if geometry not in GEOMETRIES:
        raise InputError(f"geometry must be one of {', '.join(GEOMETRIES)}, got {geometry!r}")
    try:
        tol = float(tol)
    except (TypeError, ValueError):
        raise InputError(f"tolerance must be a number of mm, got {tol!r}") from None
    if not np.isfinite(tol) or tol < 0:
        raise InputError(f"tolerance must be >= 0 mm, got {tol}")
    if isinstance(outlines, Outline):
        outlines = [outlines]
    try:
        outlines = list(outlines)
    except TypeError:
        raise InputError(f"outlines must be an Outline or a list of them, got {type(outlines).__name__}") from None
    for i, o in enumerate(outlines):
        if not isinstance(o, Outline):
            raise InputError(f"outlines[{i}] must be an Outline, got {type(o).__name__}")
    if not any(len(o.loops) for o in outlines):
        raise InputError("no loops to write: the outline is empty (was the mesh flattened?)")
    out, keys = [], {}
    for oi, o in enumerate(outlines):
        for li, lp in enumerate(o.loops):  # one iteration per loop
            where = f"outline {oi} loop {li}"
            p = np.asarray(lp.points, dtype=float)
            if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
                raise InputError(f"{where}: points must be (k, 2) with k >= 3, got shape {p.shape}")
            if not np.all(np.isfinite(p)):
                raise InputError(f"{where}: points contain NaN or infinity")
            part = keys.setdefault((oi, int(lp.part)), len(keys))
            if geometry == "polyline":
                kept = simplify_closed(p, tol)
                if len(kept) < 3:
                    raise InputError(f"{where} collapses to {len(kept)} points at tolerance {tol} mm: use a smaller --tolerance")
                fl = polyline_loop(p, kept, chord_deviation(p, kept), is_outer=lp.is_outer, part=part)
            else:
                fl = fit_loop(p, tol, is_outer=lp.is_outer, part=part)
                if not fl.is_circle and fl.n_entities < 3 and not np.any(fl.bulges):
                    raise InputError(f"{where} collapses to {fl.n_entities} lines at tolerance {tol} mm: use a smaller --tolerance")
            out.append(fl)
    return out


def chord_deviation(points, kept) -> float:
    """Largest distance of a closed polygon's points from the chords that keep only ``points[kept]``.

    Parameters
    ----------
    points : (k, 2) float
        Original closed polygon (first point not repeated).
    kept : (j,) int
        Sorted indices of the points kept (as from ``simplify_closed``), containing 0.
    """
    p = np.asarray(points, dtype=float)
    kept = np.asarray(kept, dtype=np.int64)
    seg = np.searchsorted(kept, np.arange(len(p)), side="right") - 1
    a = p[kept[seg]]
    b = p[kept[(seg + 1) % len(kept)]]
    return float(_segment_distance(p, a, b).max()) if len(p) else 0.0
