"""Test oracle: read the closed polylines of a DXF back as loops (straight segments only).

Used by the tests to compare what the writers wrote with the outline they were given; the product
never reads DXF.
"""

import os

import numpy as np

from rreo_core.errors import FileFormatError

#: A polyline whose last point is within this fraction of the coordinates' magnitude of its first
#: point is closed.
CLOSURE_RTOL = 1e-12


def _closed_points(pts, closed, what):
    """(k, 2) points of a closed polyline, or None when it is open; drops a repeated end point."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    if len(pts) >= 2:
        scale = max(1.0, float(np.abs(pts).max()))
        if np.linalg.norm(pts[-1] - pts[0]) <= CLOSURE_RTOL * scale:
            pts, closed = pts[:-1], True
    if not closed:
        return None
    if len(pts) < 3:
        raise FileFormatError(f"{what} is closed but has only {len(pts)} points")
    return pts


def read_dxf_loops(path, *, skip_open=False):
    """Read the closed polylines of a DXF file's modelspace back as loops.

    Parameters
    ----------
    path : str or os.PathLike
        A DXF file.
    skip_open : bool
        Ignore open polylines instead of raising.

    Returns
    -------
    list of (str, (k, 2) float)
        ``(layer, points)`` per closed ``LWPOLYLINE`` or 2D ``POLYLINE``, in file order, the
        first point not repeated at the end.

    Raises
    ------
    FileFormatError
        Missing or unreadable file, not a DXF, a polyline with arc segments (bulges), a
        3D polyline off the Z = 0 plane, or an open polyline (unless ``skip_open``).
    """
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
            if np.any(raw[:, 2] != 0):
                raise FileFormatError(f"{what} has arc segments (bulges): only straight segments are read")
            if float(e.dxf.get("elevation", 0.0) or 0.0) != 0.0:
                raise FileFormatError(f"{what} is not at Z = 0")
            pts = _closed_points(raw[:, :2], e.closed, what)
        elif kind == "POLYLINE":
            if e.is_poly_face_mesh or e.is_polygon_mesh:
                continue
            raw = np.asarray([tuple(v) for v in e.points()], dtype=float).reshape(-1, 3)
            if any(float(v.dxf.get("bulge", 0.0) or 0.0) != 0.0 for v in e.vertices):
                raise FileFormatError(f"{what} has arc segments (bulges): only straight segments are read")
            if np.any(raw[:, 2] != 0):
                raise FileFormatError(f"{what} is not at Z = 0")
            pts = _closed_points(raw[:, :2], e.is_closed, what)
        else:
            continue
        if pts is None:
            if skip_open:
                continue
            raise FileFormatError(f"{what} is open: a blank's loops must be closed")
        out.append((str(e.dxf.layer), pts))
    return out
