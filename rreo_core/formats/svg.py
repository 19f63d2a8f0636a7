"""SVG output of a blank for laser software that takes SVG: the same lines, arcs and circles as the DXF.

Conventions:

* ``width`` and ``height`` in millimetres and a ``viewBox`` in millimetres, so one user unit is
  one millimetre in every reader (Inkscape, LightBurn, browsers);
* y up like the DXF and the flat mesh: points are written as ``(x, -y)`` (SVG's y axis points
  down), so the drawing is not mirrored;
* one ``<path>`` per loop (``M``, ``L``, ``A`` commands, closed by ``Z``) and a loop that is a
  circle as ``<circle>``, from :func:`rreo_core.arcfit.fit_outlines`; ``geometry="polyline"``
  writes the dense loops as straight chords instead;
* groups with ids ``CUT_OUTER`` (outer contours), ``CUT_INNER`` (holes), ``BEND`` (bend lines) and
  ``MARK`` (other marks as open ``<polyline>``, points as small ``<circle>``, the lips of cuts),
  stroke only (``fill="none"``), like the DXF layers;
* written atomically (temporary file in the same folder, then rename).
"""

from __future__ import annotations

import math
import os
from xml.sax.saxutils import escape

from .atomic import check_output_path, write_text_atomic
from .dxf import (
    LAYER_BEND,
    LAYER_INNER,
    LAYER_MARK,
    LAYER_OUTER,
    cut_marks,
    geometry_bounds,
    loop_summary,
    mark_geometry,
    written_summary,
)
from ..arcfit import GEOMETRIES, fit_outlines
from ..errors import InputError, OutputError
from ..outline import DEFAULT_TOLERANCE_MM

#: Free margin around the drawing (mm), so strokes on the outermost edges are not clipped.
MARGIN_MM = 1.0
#: Stroke width (mm): thin, the cutter follows the path, not the stroke.
STROKE_MM = 0.1
#: Stroke colours of the groups (the DXF's ACI 7 black, 1 red, 3 green).
STROKES = {LAYER_OUTER: "#000000", LAYER_INNER: "#ff0000", LAYER_BEND: "#0000ff", LAYER_MARK: "#00a000"}
#: Radius (mm) of the small circle that marks a point (a hole centre).
POINT_MARK_MM = 0.5
#: Decimal places written (mm): 1e-6 mm is far below any tolerance.
DIGITS = 6


def _num(x) -> str:
    s = f"{float(x):.{DIGITS}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _xy(p) -> str:
    return f"{_num(p[0])} {_num(-p[1])}"


def loop_path(fl) -> str:
    """The ``d`` attribute of a non-circle fitted loop, in SVG coordinates (y flipped)."""
    s = fl.segments()
    parts = [f"M {_xy(s['start'][0])}"]
    for j in range(len(fl.points)):  # one iteration per segment
        end = s["end"][j]
        if not s["is_arc"][j]:
            parts.append(f"L {_xy(end)}")
            continue
        sweep = s["sweep"][j]
        large = int(abs(sweep) > math.pi)
        # flipping y turns a counter-clockwise arc into SVG's negative-angle direction (flag 0)
        flag = 0 if sweep > 0 else 1
        r = _num(s["radius"][j])
        parts.append(f"A {r} {r} 0 {large} {flag} {_xy(end)}")
    parts.append("Z")
    return " ".join(parts)


def write_svg(path, outlines, *, tolerance=DEFAULT_TOLERANCE_MM, geometry="arcs", marks=()) -> dict:
    """Write the blank's loops to an SVG file in millimetres, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output ``.svg`` file; an existing file is replaced only when the write succeeded.
    outlines : Outline or list of Outline
        Loops already placed side by side in one plane, coordinates in mm.
    tolerance : float
        Largest deviation of the written geometry from the dense loops (mm).
    geometry : {"arcs", "polyline"}
        Lines, arcs and circles (default) or straight chords.
    marks : sequence of Mark, optional
        :class:`rreo_core.marks.Mark`: kind ``"bend"`` in group ``BEND``, the others in ``MARK``
        (polylines simplified within ``tolerance``; a point as a circle of ``POINT_MARK_MM``).

    Returns
    -------
    dict
        ``{"path", "units": "mm", "tolerance", "geometry", "loops": [...] (as
        :func:`rreo_core.formats.dxf.write_dxf`), "n_outer", "n_inner", "blank_area", "bounds",
        "width", "height"}``.

    Raises
    ------
    InputError
        Empty or malformed outline, bad tolerance or geometry.
    OutputError
        The folder is missing, the target is a folder, or writing failed (old file kept).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from rreo_core.outline import Loop, Outline
    >>> sq = Loop(np.array([[0., 0], [10, 0], [10, 5], [0, 5]]), np.arange(4), True)
    >>> s = write_svg(os.path.join(tempfile.mkdtemp(), "b.svg"), Outline((sq,)))
    >>> s["width"], s["blank_area"]
    (12.0, 50.0)
    """
    if geometry not in GEOMETRIES:
        raise InputError(f"geometry must be one of {', '.join(GEOMETRIES)}, got {geometry!r}")
    check_output_path(path)
    fitted = fit_outlines(outlines, tolerance, geometry)
    lo, hi = geometry_bounds(fitted)
    x0, y0 = lo - MARGIN_MM
    w, h = (hi - lo) + 2 * MARGIN_MM
    groups = {LAYER_OUTER: [], LAYER_INNER: []}
    loops = []
    for fl in fitted:  # one iteration per loop
        layer = LAYER_OUTER if fl.is_outer else LAYER_INNER
        if fl.is_circle:
            c = fl.centre
            groups[layer].append(f'<circle cx="{_num(c[0])}" cy="{_num(-c[1])}" r="{_num(fl.radius)}"/>')
        else:
            groups[layer].append(f'<path d="{loop_path(fl)}"/>')
        loops.append(loop_summary(fl, layer))
    groups[LAYER_BEND], groups[LAYER_MARK] = [], []
    for m in marks or ():  # one per mark: bend lines, other marks, points (as the DXF draws them)
        layer, pts, closed = mark_geometry(m, tolerance)
        if len(pts) == 1:
            groups[layer].append(f'<circle cx="{_num(pts[0, 0])}" cy="{_num(-pts[0, 1])}" r="{_num(POINT_MARK_MM)}"/>')
            continue
        tag = "polygon" if closed else "polyline"
        groups[layer].append(f'<{tag} points="{" ".join(f"{_num(x)},{_num(-y)}" for x, y in pts)}"/>')
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        # the viewBox's top is -ymax: y is written flipped
        f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{_num(w)}mm" height="{_num(h)}mm" '
        f'viewBox="{_num(x0)} {_num(-(y0 + h))} {_num(w)} {_num(h)}">',
        f"<title>{escape(os.path.basename(os.fspath(path)))}</title>",
    ]
    for layer in (LAYER_OUTER, LAYER_INNER, LAYER_BEND, LAYER_MARK):
        lines.append(f'<g id="{layer}" fill="none" stroke="{STROKES[layer]}" stroke-width="{_num(STROKE_MM)}">')
        lines += groups.get(layer, [])
        lines.append("</g>")
    lines.append("</svg>")
    try:
        write_text_atomic(path, "\n".join(lines) + "\n")
    except OSError as exc:
        raise OutputError(f"cannot write SVG {os.fspath(path)!r}: {exc}") from exc
    return dict(written_summary(path, tolerance, geometry, loops, lo, hi), width=float(w), height=float(h))


def write_blank_svg(path, blank, *, tolerance=0.01, geometry="arcs", marks=True):
    """Write a :class:`rreo_core.blank.Blank`'s parts to an SVG in mm, see :func:`write_svg`;
    ``marks=True`` writes ``blank.marks`` and the lips of its cuts, as the DXF writer does."""
    return write_svg(path, [p.outline for p in blank.parts], tolerance=tolerance, geometry=geometry,
                     marks=(list(getattr(blank, "marks", ())) + cut_marks(blank)) if marks else ())

