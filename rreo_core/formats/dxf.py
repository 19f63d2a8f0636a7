"""DXF output of a blank for cutting software, and a reader for the loops it wrote.

Conventions (what laser, water-jet and punching software expects):

* millimetres: ``$INSUNITS = 4`` and ``$MEASUREMENT = 1`` (R2000 and later; DXF R12 has no
  units header, its coordinates are still millimetres);
* Z = 0, one closed entity per loop: a ``LWPOLYLINE`` with bulges (R2000+) or a 2D ``POLYLINE``
  with bulges (R12), and a loop that is a circle as one ``CIRCLE``.  The lines and arcs come from
  :func:`rreo_core.arcfit.fit_outlines` (within the tolerance of the dense developed loop, both
  ways).  One closed polyline per loop rather than a chain of LINE and ARC entities because
  nesting software (Deepnest, SVGnest) and laser CAM take each closed entity as one contour, while
  a chain has to be joined end to end by the reader, which some do unreliably; a circle as CIRCLE
  lets the laser cut it in one motion.  ``geometry="polyline"`` writes the dense loop as straight
  chords (simplified by Douglas-Peucker within the tolerance), as older rreo did;
* outer contours on layer ``CUT_OUTER``, holes on ``CUT_INNER``, part labels (TEXT) on ``MARK``;
  marks (:mod:`rreo_core.marks`): bend lines on ``BEND``, other marks on ``MARK``, as open
  polylines (simplified within the tolerance), points as ``POINT`` on ``MARK``; cutters keep
  ``BEND`` and ``MARK`` off the cut (SheetMetal's users: bend lines must not be cut);
* never SPLINE (unsupported or approximated by many cutters); no duplicate entities;
* ``audit()`` clean, written atomically (temporary file in the same folder, then rename).

ezdxf is imported inside the functions, so ``import rreo_core`` stays light.  Works with
ezdxf 1.x (PyPI) and 0.18 (Debian's ``python3-ezdxf``, FreeCAD's interpreter).
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterable

import numpy as np

from .atomic import atomic_path, check_output_path
from ..arcfit import GEOMETRIES, fit_outlines
from ..errors import InputError, OutputError
from ..outline import DEFAULT_TOLERANCE_MM, Outline

#: Layer of outer contours, holes and labels, with their ACI colours (7 white/black, 1 red, 3 green).
LAYER_OUTER = "CUT_OUTER"
LAYER_INNER = "CUT_INNER"
LAYER_MARK = "MARK"
LAYER_COLORS = {LAYER_OUTER: 7, LAYER_INNER: 1, LAYER_MARK: 3}
#: Layer of bend lines (ACI 5 blue), made only when a blank has bend lines.
LAYER_BEND = "BEND"
LAYER_BEND_COLOR = 5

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


def loop_summary(fl, layer) -> dict:
    """What a writer reports about one written loop (shared by the DXF and SVG writers)."""
    return {
        "layer": layer,
        "part": fl.part,
        "kind": "circle" if fl.is_circle else "polyline",
        "n_points": 0 if fl.is_circle else int(len(fl.points)),
        "n_entities": fl.n_entities,
        "n_arcs": 1 if fl.is_circle else int(np.count_nonzero(fl.bulges)),
        "n_points_original": fl.n_source,
        "area": fl.area,
        "closed": True,
        "max_deviation": fl.deviation,
        "n_kinks": fl.n_kinks,
    }


def geometry_bounds(fitted):
    """``(lo, hi)`` (2,) corners of the box around fitted loops, arcs included."""
    lo, hi = [], []
    for fl in fitted:  # one iteration per loop
        if fl.is_circle:
            lo.append(fl.centre - fl.radius)
            hi.append(fl.centre + fl.radius)
            continue
        s = fl.segments()
        pts = [fl.points]
        arc = s["is_arc"]
        if arc.any():  # the extreme points of an arc: its ends or where it crosses an axis direction
            c, r = s["centre"][arc], s["radius"][arc]
            th0 = np.arctan2(s["start"][arc, 1] - c[:, 1], s["start"][arc, 0] - c[:, 0])
            ang = np.arange(4) * (np.pi / 2)
            u = np.mod((ang[None] - th0[:, None]) * np.sign(s["sweep"][arc])[:, None], 2 * np.pi)
            hit = u <= np.abs(s["sweep"][arc])[:, None]
            ext = c[:, None] + r[:, None, None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)[None]
            pts.append(ext[hit])
        pts = np.concatenate(pts)
        lo.append(pts.min(axis=0))
        hi.append(pts.max(axis=0))
    return np.min(lo, axis=0), np.max(hi, axis=0)


def write_dxf(path, outlines, *, version="R2000", tolerance=DEFAULT_TOLERANCE_MM, labels=None, geometry="arcs",
              marks=()) -> dict:
    """Write the blank's loops to a DXF file in millimetres, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output ``.dxf`` file; an existing file is replaced only when the write succeeded.
    outlines : Outline or list of Outline
        Loops already placed side by side in one plane, coordinates in mm.
    version : {"R2000", "R12", "R2004", "R2007", "R2010", "R2013", "R2018"}
        DXF version.  R2000+ writes closed ``LWPOLYLINE`` entities, R12 closed 2D ``POLYLINE``,
        both with bulges for arcs; circles are ``CIRCLE``.
    tolerance : float
        Largest deviation of the written geometry from the dense loops (mm); 0 keeps every point.
    labels : sequence of str, optional
        One text per part, written as TEXT on layer ``MARK`` well inside the part.  Parts are
        numbered in order of first appearance of ``(outline index, loop.part)``.
    geometry : {"arcs", "polyline"}
        Lines, arcs and circles fitted within ``tolerance`` (default), or the dense loops as
        straight chords simplified within ``tolerance``.
    marks : sequence of Mark, optional
        :class:`rreo_core.marks.Mark` (or objects with ``kind``, ``points`` (k, 2), ``closed``):
        kind ``"bend"`` on layer ``BEND``, others (``"cut"``: the lips of relief cuts and seams,
        where the welder rejoins them) on ``MARK``; one point as ``POINT``, else an open (or
        closed) polyline simplified within ``tolerance``.

    Returns
    -------
    dict
        ``{"path", "version", "units": "mm", "tolerance", "geometry", "loops": [{"layer",
        "part", "kind" ("polyline" or "circle"), "n_points", "n_entities", "n_arcs",
        "n_points_original", "area", "closed", "max_deviation", "n_kinks"}, ...], "n_outer",
        "n_inner", "blank_area", "bounds": [xmin, ymin, xmax, ymax], "labels": [{"text", "part",
        "x", "y", "height"}, ...], "marks": [{"layer", "kind", "source", "n_points"}, ...]}``.  ``area`` is the signed area enclosed by the written loop
        (outer positive, holes negative, arcs counted exactly), so ``blank_area`` is their sum.

    Raises
    ------
    InputError
        Empty outline, malformed loop, unknown version or geometry, negative tolerance, a loop
        that collapses at ``tolerance``, wrong number of labels.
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

    version = str(version).upper()
    if version not in SUPPORTED_VERSIONS:
        raise InputError(f"DXF version {version!r} is not supported: use one of {', '.join(SUPPORTED_VERSIONS)}")
    if geometry not in GEOMETRIES:
        raise InputError(f"geometry must be one of {', '.join(GEOMETRIES)}, got {geometry!r}")
    check_output_path(path)
    if isinstance(outlines, Outline):
        outlines = [outlines]
    elif isinstance(outlines, Iterable):
        outlines = list(outlines)  # read twice: fitted here, labelled below
    # fit and validate every loop before touching the file system
    fitted = fit_outlines(outlines, tolerance, geometry)
    n_parts = 1 + max(fl.part for fl in fitted)
    if labels is not None:
        labels = [str(t) for t in labels]
        if len(labels) != n_parts:
            raise InputError(f"labels: got {len(labels)} texts for {n_parts} parts: give one per part")
    lo, hi = geometry_bounds(fitted)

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
    loops = []
    for fl in fitted:  # one iteration per loop
        layer = LAYER_OUTER if fl.is_outer else LAYER_INNER
        attribs = {"layer": layer}
        if fl.is_circle:
            msp.add_circle((float(fl.centre[0]), float(fl.centre[1])), float(fl.radius), dxfattribs=attribs)
        else:
            pts = [(float(x), float(y), float(b)) for (x, y), b in zip(fl.points, fl.bulges)]
            if version == "R12":
                msp.add_polyline2d(pts, format="xyb", close=True, dxfattribs=attribs)
            else:
                msp.add_lwpolyline(pts, format="xyb", close=True, dxfattribs=attribs)
        loops.append(loop_summary(fl, layer))

    placed = []
    if labels is not None:
        # the label's clearance is measured to the dense loops (or to the chords written)
        dense = [lp.points for o in outlines for lp in o.loops] if geometry == "arcs" else [fl.points for fl in fitted]
        for i in range(n_parts):  # one iteration per part
            mine = [np.asarray(d, dtype=float) for d, fl in zip(dense, fitted) if fl.part == i and fl.is_outer]
            mine += [np.asarray(d, dtype=float) for d, fl in zip(dense, fitted) if fl.part == i and not fl.is_outer]
            if not mine:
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

    written_marks = _add_marks(doc, msp, marks, version, tolerance)

    auditor = doc.audit()
    if auditor.has_errors:
        msgs = "; ".join(str(e.message) for e in auditor.errors[:3])
        raise OutputError(f"DXF audit found {len(auditor.errors)} errors, nothing written: {msgs}")

    try:
        with atomic_path(path) as tmp:
            doc.saveas(tmp)
    except OSError as exc:
        raise OutputError(f"cannot write DXF {os.fspath(path)!r}: {exc}") from exc

    return dict(written_summary(path, tolerance, geometry, loops, lo, hi), version=version, labels=placed,
                marks=written_marks)


def mark_geometry(mark, tolerance):
    """``(layer, points (k, 2), closed)`` of a mark as every blank writer draws it: bend lines on
    ``BEND``, the rest on ``MARK``; a polyline simplified within ``tolerance``, a point as it is."""
    from ..outline import simplify_open

    layer = LAYER_BEND if mark.kind == "bend" else LAYER_MARK
    pts = np.asarray(mark.points, dtype=float).reshape(-1, 2)
    if len(pts) > 1:
        pts = pts[simplify_open(pts, tolerance)]
    return layer, pts, bool(getattr(mark, "closed", False))


def _add_marks(doc, msp, marks, version, tolerance):
    """Draw marks on their layers; their summaries."""
    out = []
    for m in marks or ():  # one per mark
        layer, pts, closed = mark_geometry(m, tolerance)
        if layer == LAYER_BEND and LAYER_BEND not in doc.layers:
            doc.layers.add(LAYER_BEND, color=LAYER_BEND_COLOR)
        if len(pts) == 1:
            msp.add_point((float(pts[0, 0]), float(pts[0, 1])), dxfattribs={"layer": layer})
        else:
            pts = [(float(x), float(y)) for x, y in pts]
            if version == "R12":
                msp.add_polyline2d(pts, close=closed, dxfattribs={"layer": layer})
            else:
                msp.add_lwpolyline(pts, close=closed, dxfattribs={"layer": layer})
        out.append({"layer": layer, "kind": m.kind, "source": getattr(m, "source", ""), "n_points": len(pts)})
    return out


def written_summary(path, tolerance, geometry, loops, lo, hi) -> dict:
    """What every blank writer (DXF, SVG) reports of the file it wrote: path, units, tolerance,
    geometry, the loops' summaries (:func:`loop_summary`), their counts per layer, the blank area
    (the sum of the loops' signed areas) and the bounds ``[xmin, ymin, xmax, ymax]``."""
    return {
        "path": os.fspath(path),
        "units": "mm",
        "tolerance": float(tolerance),
        "geometry": geometry,
        "loops": loops,
        "n_outer": sum(lp["layer"] == LAYER_OUTER for lp in loops),
        "n_inner": sum(lp["layer"] == LAYER_INNER for lp in loops),
        "blank_area": float(sum(lp["area"] for lp in loops)),
        "bounds": [float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])],
    }


def write_blank_dxf(path, blank, *, version="R2000", tolerance=DEFAULT_TOLERANCE_MM, labels=False, geometry="arcs",
                    marks=True):
    """Write a :class:`rreo_core.blank.Blank`'s parts to a DXF, see :func:`write_dxf`.

    ``labels=True`` writes each part's source (or "part N") on layer MARK; ``marks=True``
    writes ``blank.marks`` on layers BEND and MARK, and the lips of its cuts (:func:`cut_marks`) on MARK.

    Examples
    --------
    >>> import os, tempfile
    >>> from rreo_core import SurfaceMesh
    >>> from rreo_core.blank import develop
    >>> b = develop(SurfaceMesh([[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0]], quads=[[0, 1, 2, 3]]))
    >>> info = write_blank_dxf(os.path.join(tempfile.mkdtemp(), "b.dxf"), b)
    >>> info["n_outer"], info["n_inner"], round(info["blank_area"], 6)
    (1, 0, 100.0)
    """
    lab = [p.source or f"part {i + 1}" for i, p in enumerate(blank.parts)] if labels else None
    return write_dxf(path, [p.outline for p in blank.parts], version=version, tolerance=tolerance, labels=lab,
                     geometry=geometry, marks=(list(getattr(blank, "marks", ())) + cut_marks(blank)) if marks else ())


def cut_marks(blank) -> list:
    """The lips of the blank's cuts (``blank.info["cuts"]``) as marks of kind ``"cut"``: the reference
    lines where the welder rejoins them; the cuts themselves are part of the outline."""
    from ..marks import Mark

    return [Mark("cut", np.asarray(lip, dtype=float), int(c.get("part", 0)), f"cut {i + 1} lip {j + 1}")
            for i, c in enumerate(blank.info.get("cuts", ())) for j, lip in enumerate(c["lips_2d"]) if len(lip)]

