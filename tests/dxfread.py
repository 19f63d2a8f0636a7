"""Test oracle: read the closed loops of a DXF back as dense points (lines, bulge arcs, circles).

Used by the tests to compare what the writers wrote with the outline they were given; the product
never reads DXF.  Arcs (polyline bulges, CIRCLE) are sampled densely, so the points returned
follow the written curves to within ``sag`` (a chord's largest distance from its arc); the arc
geometry is worked out here from the DXF definition of a bulge, independently of the writer.
"""

import math
import os

import numpy as np

from rreo_core.errors import FileFormatError

#: A polyline whose last point is within this fraction of the coordinates' magnitude of its first
#: point is closed.
CLOSURE_RTOL = 1e-12
#: Layer of holes: a CIRCLE has no direction, on this layer it comes back clockwise.
HOLE_LAYER = "CUT_INNER"
#: Default largest distance (mm) between a sampled arc and its chords.
SAG_MM = 1e-5


def _arc_steps(r, sweep, sag):
    """Chords needed so that a chord of an arc of radius ``r`` and ``sweep`` deviates <= ``sag``."""
    if r <= sag:
        return 4
    return max(2, int(math.ceil(abs(sweep) / (2 * math.acos(1 - sag / r)))))


def sample_bulge_polyline(xyb, sag=SAG_MM):
    """Points of a closed polyline with bulges, each arc replaced by chords within ``sag``, (k, 2).

    ``xyb`` is (m, 3): x, y and the bulge of the segment from vertex ``j`` to ``j + 1`` (DXF:
    bulge = tan(included angle / 4), positive counter-clockwise).  The closing segment runs from
    the last vertex to the first.
    """
    xyb = np.asarray(xyb, dtype=float)
    out = []
    m = len(xyb)
    for j in range(m):  # one iteration per segment of the written polyline
        a, b, bulge = xyb[j, :2], xyb[(j + 1) % m, :2], xyb[j, 2]
        out.append(a[None])
        if bulge == 0:
            continue
        theta = 4 * math.atan(bulge)
        chord = b - a
        length = math.hypot(*chord)
        left = np.array([-chord[1], chord[0]]) / length
        centre = 0.5 * (a + b) + left * (0.5 * length / math.tan(theta / 2))
        r = math.hypot(*(a - centre))
        n = _arc_steps(r, theta, sag)
        ang = math.atan2(a[1] - centre[1], a[0] - centre[0]) + theta * np.arange(1, n) / n
        out.append(centre + r * np.column_stack([np.cos(ang), np.sin(ang)]))
    return np.concatenate(out)


def sample_circle(centre, r, sag=SAG_MM):
    """Counter-clockwise points of a circle within ``sag`` of it, (k, 2)."""
    n = max(8, _arc_steps(r, 2 * math.pi, sag))
    t = 2 * math.pi * np.arange(n) / n
    return np.asarray(centre, dtype=float)[:2] + r * np.column_stack([np.cos(t), np.sin(t)])


def _closed_points(raw, closed, what):
    """(k, 3) x, y, bulge of a closed polyline, or None when it is open; drops a repeated end point."""
    if len(raw) >= 2:
        scale = max(1.0, float(np.abs(raw[:, :2]).max()))
        if np.linalg.norm(raw[-1, :2] - raw[0, :2]) <= CLOSURE_RTOL * scale:
            raw, closed = raw[:-1], True
    if not closed:
        return None
    if len(raw) < 3 and not np.any(raw[:, 2]):
        raise FileFormatError(f"{what} is closed but has only {len(raw)} points")
    return raw


def read_dxf_entities(path):
    """``(layer, kind, data)`` per closed loop entity: ``("polyline", (m, 3) x y bulge)`` or
    ``("circle", (cx, cy, r))``, in file order; open polylines give ``("open", None)``."""
    import ezdxf

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileFormatError(f"DXF file {path!r} does not exist")
    try:
        doc = ezdxf.readfile(path)
    except (IOError, ezdxf.DXFError, UnicodeDecodeError, ValueError) as exc:
        raise FileFormatError(f"{path!r} is not a readable DXF file: {exc}") from exc
    out = []
    for e in doc.modelspace():  # one iteration per entity
        kind = e.dxftype()
        what = f"{kind} #{e.dxf.handle} on layer {e.dxf.layer!r} in {path!r}"
        if kind == "LWPOLYLINE":
            raw = np.asarray(e.get_points("xyb"), dtype=float).reshape(-1, 3)
            if float(e.dxf.get("elevation", 0.0) or 0.0) != 0.0:
                raise FileFormatError(f"{what} is not at Z = 0")
            closed = e.closed
        elif kind == "POLYLINE":
            if e.is_poly_face_mesh or e.is_polygon_mesh:
                continue
            xyz = np.asarray([tuple(v) for v in e.points()], dtype=float).reshape(-1, 3)
            if np.any(xyz[:, 2] != 0):
                raise FileFormatError(f"{what} is not at Z = 0")
            bulge = [float(v.dxf.get("bulge", 0.0) or 0.0) for v in e.vertices]
            raw = np.column_stack([xyz[:, :2], bulge])
            closed = e.is_closed
        elif kind == "CIRCLE":
            c = e.dxf.center
            if float(c[2]) != 0.0:
                raise FileFormatError(f"{what} is not at Z = 0")
            out.append((str(e.dxf.layer), "circle", (float(c[0]), float(c[1]), float(e.dxf.radius)), what))
            continue
        else:
            continue
        raw = _closed_points(raw, closed, what)
        out.append((str(e.dxf.layer), "polyline" if raw is not None else "open", raw, what))
    return out


def read_dxf_loops(path, *, skip_open=False, sag=SAG_MM):
    """Read the closed loops of a DXF file's modelspace back as dense points.

    Parameters
    ----------
    path : str or os.PathLike
        A DXF file.
    skip_open : bool
        Ignore open polylines instead of raising.
    sag : float
        Largest distance between a written arc and the chords returned for it (mm).

    Returns
    -------
    list of (str, (k, 2) float)
        ``(layer, points)`` per closed ``LWPOLYLINE``, 2D ``POLYLINE`` (bulge arcs sampled) or
        ``CIRCLE`` (counter-clockwise, clockwise on layer ``CUT_INNER`` like the holes rreo
        writes), in file order, the first point not repeated at the end.

    Raises
    ------
    FileFormatError
        Missing or unreadable file, not a DXF, an entity off the Z = 0 plane, or an open
        polyline (unless ``skip_open``).
    """
    out = []
    for layer, kind, data, what in read_dxf_entities(path):  # one iteration per entity
        if kind == "open":
            if skip_open:
                continue
            raise FileFormatError(f"{what} is open: a blank's loops must be closed")
        if kind == "circle":
            p = sample_circle(data[:2], data[2], sag)
            out.append((layer, p[::-1].copy() if layer == HOLE_LAYER else p))
        else:
            out.append((layer, sample_bulge_polyline(data, sag)))
    return out
