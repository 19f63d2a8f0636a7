"""DXF output of a blank for cutting software, and a reader for the loops it wrote.

Conventions (what laser, water-jet and punching software expects):

* millimetres: ``$INSUNITS = 4`` and ``$MEASUREMENT = 1`` (R2000 and later; DXF R12 has no
  units header, its coordinates are still millimetres);
* Z = 0, one closed polyline per loop: ``LWPOLYLINE`` for R2000+, 2D ``POLYLINE`` for R12;
* outer contours on layer ``CUT_OUTER``, holes on ``CUT_INNER``, part labels (TEXT) on ``MARK``;
* no SPLINE, no arcs: loops are the outline's points, simplified only within a chord tolerance;
* ``audit()`` clean, written atomically (temporary file in the same folder, then rename).

ezdxf is imported inside the functions, so ``import rreo_core`` stays light.  Works with
ezdxf 1.x (PyPI) and 0.18 (Debian's ``python3-ezdxf``, FreeCAD's interpreter).
"""

from __future__ import annotations

import logging
import os

import numpy as np

from .atomic import atomic_path, check_output_path
from ..errors import InputError, OutputError
from ..outline import DEFAULT_TOLERANCE_MM, Outline, polygon_area, simplify_closed

#: Layer of outer contours, holes and labels, with their ACI colours (7 white/black, 1 red, 3 green).
LAYER_OUTER = "CUT_OUTER"
LAYER_INNER = "CUT_INNER"
LAYER_MARK = "MARK"
LAYER_COLORS = {LAYER_OUTER: 7, LAYER_INNER: 1, LAYER_MARK: 3}

#: DXF versions accepted: R12 (2D POLYLINE) and the LWPOLYLINE-capable ones.
LWPOLYLINE_VERSIONS = ("R2000", "R2004", "R2007", "R2010", "R2013", "R2018")
SUPPORTED_VERSIONS = ("R12",) + LWPOLYLINE_VERSIONS

#: DXF unit code of millimetres ($INSUNITS) and metric measurement ($MEASUREMENT).
INSUNITS_MM = 4
MEASUREMENT_METRIC = 1

#: Label text height: this fraction of the free distance around the label point, capped (mm).
LABEL_HEIGHT_FRACTION = 0.4
LABEL_HEIGHT_MAX_MM = 10.0
#: Candidate grid (per side) searched for a label point well inside each part.
LABEL_GRID = 24

#: Point-edge pairs evaluated at once when measuring label clearance (bounds memory).
DISTANCE_CHUNK = 2_000_000



def _as_outlines(outlines):
    """Normalise ``outlines`` to a non-empty list of :class:`Outline`."""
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
    return outlines


def _loop_points(lp, where):
    """Validated (k, 2) float copy of a loop's points."""
    p = np.asarray(lp.points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
        raise InputError(f"{where}: points must be (k, 2) with k >= 3, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InputError(f"{where}: points contain NaN or infinity")
    return p


def _segment_distance(p, a, b):
    """Distance of points ``p`` (k, 2) to segments ``a``-``b`` (k, 2) each, (k,)."""
    d = b - a
    ln2 = np.einsum("ij,ij->i", d, d)
    t = np.einsum("ij,ij->i", p - a, d) / np.where(ln2 > 0, ln2, 1.0)
    t = np.clip(np.where(ln2 > 0, t, 0.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * d), axis=1)


def simplification_deviation(points, kept) -> float:
    """Largest distance of the original points from the simplified closed polygon's chords.

    Parameters
    ----------
    points : (k, 2) float
        Original closed polygon (first point not repeated).
    kept : (j,) int
        Sorted indices of the points kept (as from ``simplify_closed``), containing 0.

    Returns
    -------
    float
        Max over every original point of its distance to the chord that replaced it.
    """
    p = np.asarray(points, dtype=float)
    kept = np.asarray(kept, dtype=np.int64)
    seg = np.searchsorted(kept, np.arange(len(p)), side="right") - 1
    a = p[kept[seg]]
    b = p[kept[(seg + 1) % len(kept)]]
    return float(_segment_distance(p, a, b).max()) if len(p) else 0.0


def _min_segment_distance(q, a, b):
    """Distance of each point ``q`` (P, 2) to the nearest of the segments ``a``-``b`` (E, 2), (P,)."""
    d = b - a
    ln2 = np.einsum("ij,ij->i", d, d)
    safe = np.where(ln2 > 0, ln2, 1.0)
    out = np.empty(len(q))
    step = max(1, DISTANCE_CHUNK // max(1, len(a)))
    for s in range(0, len(q), step):  # chunks bound the (P, E) temporaries' memory
        rel = q[s : s + step, None, :] - a[None]
        t = np.clip(np.einsum("pek,ek->pe", rel, d) / safe, 0.0, 1.0)
        out[s : s + step] = np.linalg.norm(rel - t[..., None] * d[None], axis=2).min(axis=1)
    return out


def _points_in_polygons(q, loops):
    """Even-odd inside test of points ``q`` (P, 2) against all ``loops`` together, (P,) bool."""
    inside = np.zeros(len(q), dtype=bool)
    for p in loops:  # one iteration per loop of one part; points and edges vectorised
        a, b = p, np.roll(p, -1, axis=0)
        ya, yb = a[None, :, 1], b[None, :, 1]
        y = q[:, None, 1]
        crosses = (ya > y) != (yb > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = a[None, :, 0] + (y - ya) * (b[None, :, 0] - a[None, :, 0]) / (yb - ya)
        inside ^= (np.count_nonzero(crosses & (q[:, None, 0] < xint), axis=1) % 2).astype(bool)
    return inside


def label_point(loops):
    """A point well inside a part (outer loop minus holes) and its distance to the boundary.

    Searches a grid over the part's bounding box for the inside point farthest from every
    edge (an approximate pole of inaccessibility), so a label never sits in a hole.

    Parameters
    ----------
    loops : list of (k, 2) float
        The part's outer loop first, then its holes.

    Returns
    -------
    ((2,) float, float)
        The point and its clearance (distance to the nearest edge).
    """
    outer = loops[0]
    lo, hi = outer.min(axis=0), outer.max(axis=0)
    g = (np.arange(LABEL_GRID) + 0.5) / LABEL_GRID
    gx, gy = np.meshgrid(lo[0] + g * (hi[0] - lo[0]), lo[1] + g * (hi[1] - lo[1]))
    q = np.column_stack([gx.ravel(), gy.ravel()])
    inside = _points_in_polygons(q, loops)
    if not inside.any():  # sliver narrower than the grid: use a vertex-adjacent midpoint
        return outer[:2].mean(axis=0), 0.0
    q = q[inside]
    a = np.concatenate(loops)
    b = np.concatenate([np.roll(p, -1, axis=0) for p in loops])
    d = _min_segment_distance(q, a, b)
    k = int(np.argmax(d))
    return q[k], float(d[k])


def _layer_setup(doc):
    for name, color in LAYER_COLORS.items():
        if name not in doc.layers:
            doc.layers.add(name, color=color)


def write_dxf(path, outlines, *, version="R2000", tolerance=DEFAULT_TOLERANCE_MM, labels=None) -> dict:
    """Write the blank's loops to a DXF file in millimetres, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output ``.dxf`` file; an existing file is replaced only when the write succeeded.
    outlines : Outline or list of Outline
        Loops already placed side by side in one plane, coordinates in mm.
    version : {"R2000", "R12", "R2004", "R2007", "R2010", "R2013", "R2018"}
        DXF version.  R2000+ writes closed ``LWPOLYLINE`` entities, R12 closed 2D ``POLYLINE``.
    tolerance : float
        Maximum chord deviation when simplifying loops (mm); 0 keeps every point.
    labels : sequence of str, optional
        One text per part, written as TEXT on layer ``MARK`` well inside the part.  Parts are
        numbered in order of first appearance of ``(outline index, loop.part)``.

    Returns
    -------
    dict
        ``{"path", "version", "units": "mm", "tolerance", "loops": [{"layer", "part",
        "n_points", "n_points_original", "area", "closed", "max_deviation"}, ...],
        "n_outer", "n_inner", "blank_area", "bounds": [xmin, ymin, xmax, ymax], "labels":
        [{"text", "part", "x", "y", "height"}, ...]}``.  ``area`` is the signed area of the
        written polygon (outer positive, holes negative), so ``blank_area`` is their sum.

    Raises
    ------
    InputError
        Empty outline, malformed loop, unknown version, negative tolerance, a loop that
        collapses at ``tolerance``, wrong number of labels.
    OutputError
        The folder is missing, the target is a folder, or writing failed (old file kept).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from rreo_core.outline import Loop, Outline
    >>> sq = Loop(np.array([[0., 0], [10, 0], [10, 5], [0, 5]]), np.arange(4), True)
    >>> s = write_dxf(os.path.join(tempfile.mkdtemp(), "b.dxf"), Outline((sq,)))
    >>> s["loops"][0]["layer"], s["blank_area"]
    ('CUT_OUTER', 50.0)
    """
    import ezdxf

    outlines = _as_outlines(outlines)
    version = str(version).upper()
    if version not in SUPPORTED_VERSIONS:
        raise InputError(f"DXF version {version!r} is not supported: use one of {', '.join(SUPPORTED_VERSIONS)}")
    try:
        tolerance = float(tolerance)
    except (TypeError, ValueError):
        raise InputError(f"tolerance must be a number of mm, got {tolerance!r}") from None
    if not np.isfinite(tolerance) or tolerance < 0:
        raise InputError(f"tolerance must be >= 0 mm, got {tolerance}")
    check_output_path(path)

    # simplify and validate every loop before touching the file system
    written = []  # (layer, part key, points, summary)
    part_keys = []
    for oi, o in enumerate(outlines):
        for li, lp in enumerate(o.loops):
            where = f"outline {oi} loop {li}"
            p = _loop_points(lp, where)
            kept = simplify_closed(p, tolerance)
            if len(kept) < 3:
                raise InputError(
                    f"{where} collapses to {len(kept)} points at tolerance {tolerance} mm: use a smaller --tolerance"
                )
            q = p[kept]
            key = (oi, int(lp.part))
            if key not in part_keys:
                part_keys.append(key)
            layer = LAYER_OUTER if lp.is_outer else LAYER_INNER
            written.append(
                (
                    layer,
                    key,
                    q,
                    {
                        "layer": layer,
                        "part": part_keys.index(key),
                        "n_points": int(len(q)),
                        "n_points_original": int(len(p)),
                        "area": polygon_area(q),
                        "closed": True,
                        "max_deviation": simplification_deviation(p, kept),
                    },
                )
            )
    if labels is not None:
        labels = [str(t) for t in labels]
        if len(labels) != len(part_keys):
            raise InputError(f"labels: got {len(labels)} texts for {len(part_keys)} parts: give one per part")

    allp = np.concatenate([w[2] for w in written])
    lo, hi = allp.min(axis=0), allp.max(axis=0)

    if version == "R12":
        # R12 has no $INSUNITS / $MEASUREMENT; ezdxf.new() still sets its default units and
        # logs a warning about that, which says nothing useful here
        quiet = logging.getLogger("ezdxf")
        level = quiet.level
        quiet.setLevel(logging.ERROR)
        try:
            doc = ezdxf.new("R12")
        finally:
            quiet.setLevel(level)
    else:
        doc = ezdxf.new(version, units=ezdxf.units.MM)
        doc.header["$INSUNITS"] = INSUNITS_MM
        doc.header["$MEASUREMENT"] = MEASUREMENT_METRIC
    doc.header["$EXTMIN"] = (float(lo[0]), float(lo[1]), 0.0)
    doc.header["$EXTMAX"] = (float(hi[0]), float(hi[1]), 0.0)
    _layer_setup(doc)
    msp = doc.modelspace()
    for layer, _, q, _ in written:  # one iteration per loop
        pts = [(float(x), float(y)) for x, y in q]
        if version == "R12":
            msp.add_polyline2d(pts, close=True, dxfattribs={"layer": layer})
        else:
            msp.add_lwpolyline(pts, format="xy", close=True, dxfattribs={"layer": layer})

    placed = []
    if labels is not None:
        for i, key in enumerate(part_keys):  # one iteration per part
            mine = [w[2] for w in written if w[1] == key and w[0] == LAYER_OUTER]
            mine += [w[2] for w in written if w[1] == key and w[0] == LAYER_INNER]
            if not mine or mine[0] is None:
                continue
            pt, clear = label_point(mine)
            h = min(LABEL_HEIGHT_MAX_MM, LABEL_HEIGHT_FRACTION * clear) or LABEL_HEIGHT_MAX_MM
            xy = (float(pt[0]), float(pt[1]))
            # halign 1 = centre, valign 2 = middle: the align point is the text's centre
            msp.add_text(
                labels[i],
                dxfattribs={"layer": LAYER_MARK, "height": h, "insert": xy, "align_point": xy, "halign": 1, "valign": 2},
            )
            placed.append({"text": labels[i], "part": i, "x": xy[0], "y": xy[1], "height": h})

    auditor = doc.audit()
    if auditor.has_errors:
        msgs = "; ".join(str(e.message) for e in auditor.errors[:3])
        raise OutputError(f"DXF audit found {len(auditor.errors)} errors, nothing written: {msgs}")

    try:
        with atomic_path(path) as tmp:
            doc.saveas(tmp)
    except OSError as exc:
        raise OutputError(f"cannot write DXF {os.fspath(path)!r}: {exc}") from exc

    loops = [w[3] for w in written]
    return {
        "path": os.fspath(path),
        "version": version,
        "units": "mm",
        "tolerance": tolerance,
        "loops": loops,
        "n_outer": sum(lp["layer"] == LAYER_OUTER for lp in loops),
        "n_inner": sum(lp["layer"] == LAYER_INNER for lp in loops),
        "blank_area": float(sum(lp["area"] for lp in loops)),
        "bounds": [float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])],
        "labels": placed,
    }
