"""Planar geometry on closed polylines: segment intersections and point-in-polygon, vectorised.

Used by the quality certificate to prove that a blank's boundary loops neither cross
themselves nor each other and that holes lie inside their outer loop.
"""

from __future__ import annotations

import numpy as np

#: Orientation values with ``|cross| <= ORIENT_REL_TOL * |u| * |v|`` count as collinear
#: (dimensionless; about 1e-3 of a degree is far above float64 noise and far below any real angle).
ORIENT_REL_TOL = 1e-12
#: Elements processed per chunk by :func:`points_in_polygon` (bounds its memory use).
PIP_CHUNK = 2_000_000


def _loop_segments(loops):
    """Concatenate closed polylines into segment arrays.

    Returns ``p0 (s,2), p1 (s,2), loop (s,), seg (s,), size (s,)`` where ``size`` is the
    number of segments of the segment's loop.
    """
    arrs = [np.asarray(lp, dtype=float).reshape(-1, 2) for lp in loops]
    sizes = np.array([len(p) for p in arrs], dtype=np.int64)
    if sizes.sum() == 0:
        z = np.zeros((0, 2))
        e = np.zeros(0, dtype=np.int64)
        return z, z, e, e, e
    p0 = np.concatenate(arrs)
    lid = np.repeat(np.arange(len(arrs)), sizes)
    start = np.cumsum(sizes) - sizes
    sid = np.arange(len(p0)) - start[lid]
    size = sizes[lid]
    nxt = start[lid] + (sid + 1) % size
    return p0, p0[nxt], lid, sid, size


def _cross(u, v):
    return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]


def _sign(u, v):
    """Sign of ``u x v`` with a relative collinearity band: (k,) int in {-1, 0, 1}."""
    c = _cross(u, v)
    band = ORIENT_REL_TOL * np.sqrt(np.einsum("ij,ij->i", u, u) * np.einsum("ij,ij->i", v, v))
    return np.where(c > band, 1, np.where(c < -band, -1, 0))


def _on_segment(a, b, p):
    """(k,) bool: ``p`` (known collinear with a-b) lies within the closed segment a-b."""
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    return np.all((p >= lo) & (p <= hi), axis=1)


def _cell_pairs(lo, hi, ids, lead, h, origin):
    """Pairs of segments sharing a cell of size ``h``; only pairs with a ``lead`` segment.

    ``ids`` are the segments inserted, ``lead`` (same length, bool) marks those whose pairs
    are wanted.  Every segment spans at most a few cells at this size.
    """
    c0 = np.floor((lo[ids] - origin) / h).astype(np.int64)
    c1 = np.floor((hi[ids] - origin) / h).astype(np.int64)
    nx = c1[:, 0] - c0[:, 0] + 1
    ny = c1[:, 1] - c0[:, 1] + 1
    ncell = nx * ny
    ent = np.repeat(np.arange(len(ids)), ncell)
    start = np.cumsum(ncell) - ncell
    local = np.arange(len(ent)) - np.repeat(start, ncell)
    cx = c0[ent, 0] + local % nx[ent]
    cy = c0[ent, 1] + local // nx[ent]
    cell = cy * (int(c1[:, 0].max()) + 2) + cx
    # in each cell the lead entries first; each lead entry pairs with every entry after it
    order = np.lexsort((ent, ~lead[ent], cell))
    cell, ent = cell[order], ent[order]
    brk = np.flatnonzero(np.diff(cell)) + 1
    gstart = np.concatenate([[0], brk])
    gsize = np.diff(np.concatenate([gstart, [len(cell)]]))
    rank = np.arange(len(cell)) - np.repeat(gstart, gsize)
    after = np.where(lead[ent], np.repeat(gsize, gsize) - 1 - rank, 0)
    first = np.repeat(np.arange(len(cell)), after)
    offs = np.arange(len(first)) - np.repeat(np.cumsum(after) - after, after) + 1
    return ids[ent[first]], ids[ent[first + offs]]


def _candidate_pairs(p0, p1):
    """Pairs ``(i, j)``, ``i < j``, of segments whose bounding boxes share a grid cell (deduplicated).

    A multi-level uniform grid: a segment lives on the level whose cell size (the median
    segment size times a power of 4) is at least its own size, and is paired with the
    segments of its own and all finer levels there.  So long segments never cover many
    cells and dense regions of short segments never share a coarse cell.
    """
    s = len(p0)
    lo = np.minimum(p0, p1)
    hi = np.maximum(p0, p1)
    origin = lo.min(axis=0)
    ext = (hi - lo).max(axis=1)
    span = float((hi.max(axis=0) - origin).max())
    h0 = max(float(np.median(ext)), span * 1e-9, 1e-300)
    with np.errstate(divide="ignore"):
        level = np.ceil(np.log(np.maximum(ext, 1e-300) / h0) / np.log(4.0))
    level = np.clip(level, 0, None).astype(np.int64)
    keys = []
    for lev in np.unique(level):  # one iteration per grid level (a few)
        ids = np.flatnonzero(level <= lev)
        i, j = _cell_pairs(lo, hi, ids, level[ids] == lev, h0 * 4.0**lev, origin)
        # exact bounding-box overlap, so only plausible pairs reach the narrow phase
        ov = np.all((lo[i] <= hi[j]) & (lo[j] <= hi[i]), axis=1)
        i, j = i[ov], j[ov]
        keys.append(np.minimum(i, j) * s + np.maximum(i, j))
    key = np.unique(np.concatenate(keys))
    return key // s, key % s


def segments_intersect_any(loops):
    """All pairs of intersecting segments of a set of closed polylines.

    Segment ``k`` of a loop runs from point ``k`` to point ``k + 1`` (the last one back to
    point 0).  Reported are proper crossings, touching (a point of one segment on another)
    and collinear overlaps between segments that are not neighbours in the same loop.
    Neighbouring segments share a vertex, which is not a crossing; they are reported only if
    they overlap collinearly beyond that vertex (the loop turns back on itself).
    Broad phase: a multi-level uniform grid (cells of the median segment size and
    coarser levels for longer segments), so the work grows with the number of segments and
    of nearby pairs, not with its square; the narrow phase is exact up to ``ORIENT_REL_TOL``.

    Parameters
    ----------
    loops : sequence of (k_i, 2) float
        Closed polylines, not repeating the first point at the end.

    Returns
    -------
    list of (loop_i, seg_i, loop_j, seg_j)
        Sorted, each pair once, ``(loop_i, seg_i) < (loop_j, seg_j)``.

    Examples
    --------
    >>> bowtie = [[0, 0], [1, 1], [1, 0], [0, 1]]
    >>> segments_intersect_any([bowtie])
    [(0, 0, 0, 2)]
    >>> segments_intersect_any([[[0, 0], [1, 0], [1, 1], [0, 1]]])
    []
    """
    p0, p1, lid, sid, size = _loop_segments(loops)
    if len(p0) < 2:
        return []
    # work in the unit box: the tests are then independent of offset and size
    origin = np.minimum(p0.min(axis=0), p1.min(axis=0))
    span = float(np.max(np.maximum(p0.max(axis=0), p1.max(axis=0)) - origin))
    span = span if span > 0 and np.isfinite(span) else 1.0
    p0, p1 = (p0 - origin) / span, (p1 - origin) / span
    i, j = _candidate_pairs(p0, p1)
    same = lid[i] == lid[j]
    d = np.abs(sid[i] - sid[j])
    adjacent = same & ((d == 1) | (d == size[i] - 1))
    a, b, c, e = p0[i], p1[i], p0[j], p1[j]
    ab, cd = b - a, e - c
    o1 = _sign(ab, c - a)
    o2 = _sign(ab, e - a)
    o3 = _sign(cd, a - c)
    o4 = _sign(cd, b - c)
    proper = (o1 * o2 < 0) & (o3 * o4 < 0)
    touch = (
        ((o1 == 0) & _on_segment(a, b, c))
        | ((o2 == 0) & _on_segment(a, b, e))
        | ((o3 == 0) & _on_segment(c, e, a))
        | ((o4 == 0) & _on_segment(c, e, b))
    )
    hit = np.where(adjacent, False, proper | touch)
    # neighbours: shared vertex v; they overlap if collinear and pointing the same way from v
    # neighbours share one vertex; they overlap only if collinear and pointing back (a spike)
    coll = (o1 == 0) & (o2 == 0)
    hit |= adjacent & coll & (np.einsum("ij,ij->i", ab, cd) < 0)
    k = np.flatnonzero(hit)
    out = np.stack([lid[i[k]], sid[i[k]], lid[j[k]], sid[j[k]]], axis=1)
    swap = (out[:, 0] > out[:, 2]) | ((out[:, 0] == out[:, 2]) & (out[:, 1] > out[:, 3]))
    out[swap] = out[swap][:, [2, 3, 0, 1]]
    out = out[np.lexsort(out.T[::-1])]
    return [tuple(int(x) for x in r) for r in out]


def segment_pair_points(loops, pairs):
    """A representative point of each intersecting segment pair (for messages).

    Parameters
    ----------
    loops : sequence of (k_i, 2) float
    pairs : list of (loop_i, seg_i, loop_j, seg_j)

    Returns
    -------
    (p, 2) float
        The crossing point of the two segments' lines where they properly cross, otherwise the
        point of segment i closest to segment j's start (overlaps and touches).
    """
    if not pairs:
        return np.zeros((0, 2))
    arrs = [np.asarray(lp, dtype=float).reshape(-1, 2) for lp in loops]
    pr = np.asarray(pairs)

    def ends(li, si):
        a = np.array([arrs[x][y] for x, y in zip(li, si)])  # one per reported pair (few)
        b = np.array([arrs[x][(y + 1) % len(arrs[x])] for x, y in zip(li, si)])
        return a, b

    a, b = ends(pr[:, 0], pr[:, 1])
    c, e = ends(pr[:, 2], pr[:, 3])
    ab, cd = b - a, e - c
    den = _cross(ab, cd)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = _cross(c - a, cd) / den
    ln2 = np.einsum("ij,ij->i", ab, ab)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_near = np.clip(np.einsum("ij,ij->i", c - a, ab) / ln2, 0, 1)
    t = np.where(np.isfinite(t) & (t >= 0) & (t <= 1), t, np.nan_to_num(t_near))
    return a + t[:, None] * ab


def points_in_polygon(points, polygon) -> np.ndarray:
    """Even-odd point-in-polygon test.

    Parameters
    ----------
    points : (p, 2) float
    polygon : (k, 2) float, or a sequence of such loops
        A closed polygon (first point not repeated), or several loops taken together
        (even-odd over all of them: inside an outer loop and outside its holes).

    Returns
    -------
    (p,) bool
        True where the point is inside.  Points exactly on an edge may go either way.

    Examples
    --------
    >>> sq = [[0, 0], [2, 0], [2, 2], [0, 2]]
    >>> points_in_polygon([[1, 1], [3, 1], [1, -0.5]], sq).tolist()
    [True, False, False]
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if isinstance(polygon, np.ndarray) and polygon.ndim == 2:
        loops = [polygon]
    else:
        loops = [np.asarray(polygon, dtype=float)] if _is_single_loop(polygon) else list(polygon)
    p0, p1, _, _, _ = _loop_segments(loops)
    inside = np.zeros(len(pts), dtype=bool)
    if len(p0) == 0 or len(pts) == 0:
        return inside
    step = max(1, PIP_CHUNK // len(p0))
    for s in range(0, len(pts), step):  # chunks of points, bounded memory
        x = pts[s : s + step, 0][:, None]
        y = pts[s : s + step, 1][:, None]
        y0, y1 = p0[None, :, 1], p1[None, :, 1]
        x0, x1 = p0[None, :, 0], p1[None, :, 0]
        straddle = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        crossings = (straddle & (x < xc)).sum(axis=1)
        inside[s : s + step] = crossings % 2 == 1
    return inside


def _is_single_loop(polygon) -> bool:
    try:
        a = np.asarray(polygon, dtype=float)
    except (ValueError, TypeError):
        return False
    return a.ndim == 2 and a.shape[1] == 2
