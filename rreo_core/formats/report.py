"""The blank report image: flat mesh coloured by area strain, outline, dimensions, metrics.

One picture a person can read at a glance: blue where the sheet is compressed (flat element
smaller than on the part), red where it is stretched, white where it keeps its area; the
outline and the overall width x height on top; the solver's main figures beside it.

matplotlib is imported inside the functions (Agg canvas, no pyplot state), so
``import rreo_core`` stays light and no display is needed.
"""

from __future__ import annotations

import os

import numpy as np

from .atomic import atomic_path, check_output_path
from ..errors import InputError, OutputError
from ..local import rigid_fit
from ..mesh import SurfaceMesh

#: Output formats by file name ending.
FORMATS = {".png": "png", ".svg": "svg"}

#: Figure size (inches) and resolution (dots per inch) of the report.
FIGSIZE_IN = (11.0, 7.5)
DPI = 150

#: Colour range floor (percent): below it a map of tiny strains would look falsely alarming.
STRAIN_RANGE_MIN_PCT = 0.1
#: Diverging colour map: blue negative (compressed), white zero, red positive (stretched).
CMAP = "RdBu_r"

#: In SVG, strain maps with more elements than this are embedded as an image (file size).
RASTERIZE_ABOVE = 2000

#: Free space around the blank for the dimension lines, as a fraction of its larger side.
MARGIN_FRACTION = 0.12

#: Axes rectangles in figure fractions: strain map, colour bar, metrics panel.
MAP_RECT = (0.05, 0.08, 0.64, 0.82)
CBAR_RECT = (0.71, 0.14, 0.016, 0.70)
PANEL_RECT = (0.80, 0.08, 0.19, 0.82)


def _format_for(path):
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext not in FORMATS:
        raise InputError(f"report {os.fspath(path)!r}: the name must end with .png or .svg, got {ext or 'no extension'!r}")
    return FORMATS[ext]


def _piece(mesh, uv, strain, where):
    """Validated ``(triangle verts (t,3,2), quad verts (q,4,2), strain_t, strain_q)`` of one mesh."""
    if not isinstance(mesh, SurfaceMesh):
        raise InputError(f"{where}: mesh must be a SurfaceMesh, got {type(mesh).__name__}")
    uv = np.asarray(uv, dtype=float)
    if uv.shape != (mesh.n_vertices, 2):
        raise InputError(f"{where}: uv must be ({mesh.n_vertices}, 2) for this mesh, got {uv.shape}")
    strain = np.asarray(strain, dtype=float)
    nt, nq = len(mesh.triangles), len(mesh.quads)
    if strain.shape != (nt + nq,):
        raise InputError(f"{where}: area_strain must be ({nt + nq},) (triangles then quads), got {strain.shape}")
    tv, qv = uv[mesh.triangles], uv[mesh.quads]
    # elements touching a vertex without flat position (NaN: unused) cannot be drawn
    tok = np.isfinite(tv).all(axis=(1, 2)) & np.isfinite(strain[:nt])
    qok = np.isfinite(qv).all(axis=(1, 2)) & np.isfinite(strain[nt:])
    return tv[tok], qv[qok], strain[:nt][tok], strain[nt:][qok]


def _placed_uv(part):
    """Flat positions of a blank part moved to where its placed outline is."""
    uv = np.asarray(part.result.uv, dtype=float)
    ids = np.concatenate([np.asarray(lp.vertex_ids, dtype=np.int64) for lp in part.outline.loops])
    dst = np.concatenate([np.asarray(lp.points, dtype=float) for lp in part.outline.loops])
    ok = (ids >= 0) & (ids < len(uv))
    src = uv[ids[ok]]
    good = np.isfinite(src).all(axis=1)
    if good.sum() < 2:
        return uv + np.asarray(getattr(part, "offset", (0.0, 0.0)), dtype=float)
    r, t = rigid_fit(src[good], dst[ok][good])
    return uv @ r.T + t


def _fmt(value, spec, suffix=""):
    if value is None:
        return "n/a"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    try:
        return format(value, spec) + suffix
    except (TypeError, ValueError):
        return str(value)


def _panel_lines(metrics, width, height, units, n_elements, n_parts):
    m = metrics or {}
    conv = m.get("converged")
    conv_txt = _fmt(conv, "")
    if m.get("stop_reason") and m.get("stop_reason") != "converged":
        conv_txt += f" ({m['stop_reason']})"
    rows = [
        ("blank W x H", f"{width:.2f} x {height:.2f} {units}"),
        ("area 3D", _fmt(m.get("area_3d"), ".2f", f" {units}²")),
        ("area 2D", _fmt(m.get("area_2d"), ".2f", f" {units}²")),
        ("D_area", _fmt(m.get("d_area"), ".3g")),
        ("angle error", _fmt(m.get("angle_error_deg"), ".3f", "° mean")),
        ("max |area strain|", _fmt(None if m.get("max_area_strain") is None else 100 * m["max_area_strain"], ".2f", " %")),
        ("flipped", _fmt(m.get("flipped"), "d")),
        ("iterations", _fmt(m.get("iterations"), "d")),
        ("converged", conv_txt),
        ("elements", f"{n_elements}" + (f" in {n_parts} parts" if n_parts > 1 else "")),
    ]
    sheet = m.get("sheet")
    if sheet:  # the neutral surface was developed: say from what
        rows += [
            ("sheet", f"t {sheet['thickness']:.4g} {units}, K {sheet['k_factor']:.3g}, side {sheet['side']}"
             + (f" ({sheet['detected']})" if sheet.get("detected") not in (None, sheet["side"]) else "")),
            ("area selected / neutral", f"{sheet['area_selected']:.2f} / {sheet['area_neutral']:.2f} {units}²"),
        ]
    return rows


def _dimension(ax, p0, p1, text, offset, vertical):
    """Dimension line with arrows between p0 and p1, shifted by ``offset``, and its text."""
    (x0, y0), (x1, y1) = p0, p1
    if vertical:
        a, b = (x0 + offset, y0), (x1 + offset, y1)
        ax.plot([x0, a[0]], [y0, y0], color="0.35", lw=0.6)
        ax.plot([x1, b[0]], [y1, y1], color="0.35", lw=0.6)
    else:
        a, b = (x0, y0 + offset), (x1, y1 + offset)
        ax.plot([x0, x0], [y0, a[1]], color="0.35", lw=0.6)
        ax.plot([x1, x1], [y1, b[1]], color="0.35", lw=0.6)
    ax.annotate("", xy=b, xytext=a, arrowprops={"arrowstyle": "<|-|>", "color": "0.15", "lw": 0.8, "shrinkA": 0, "shrinkB": 0})
    mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    ax.text(
        *mid,
        text,
        rotation=90 if vertical else 0,
        ha="center",
        va="center",
        fontsize=9,
        bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none"},
    )


def _render(path, pieces, loops, metrics, title, units):
    """Draw and write the report; return its plain-data summary."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    fmt = _format_for(path)
    check_output_path(path)

    tri = [p[0] for p in pieces]
    quad = [p[1] for p in pieces]
    st = np.concatenate([p[2] for p in pieces]) * 100.0
    sq = np.concatenate([p[3] for p in pieces]) * 100.0
    tri = np.concatenate(tri) if tri else np.zeros((0, 3, 2))
    quad = np.concatenate(quad) if quad else np.zeros((0, 4, 2))
    n_el = len(tri) + len(quad)
    if n_el == 0:
        raise InputError("report: no element has a flat position to draw")
    allpts = np.concatenate([tri.reshape(-1, 2), quad.reshape(-1, 2)] + [lp for lp, _ in loops])
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    if loops:
        lpts = np.concatenate([lp for lp, _ in loops])
        blo, bhi = lpts.min(axis=0), lpts.max(axis=0)
    else:
        blo, bhi = lo, hi
    width, height = float(bhi[0] - blo[0]), float(bhi[1] - blo[1])
    span = max(width, height, float(np.max(hi - lo)), 1e-12)

    # the robust maximum (rreo_core.metrics.robust_max_abs): needles beyond it are drawn at the ends
    robust = metrics.get("max_area_strain")
    top = 100.0 * robust if isinstance(robust, (int, float)) and np.isfinite(robust) else np.abs(np.concatenate([st, sq])).max()
    vmax = max(float(top), STRAIN_RANGE_MIN_PCT)
    norm = Normalize(-vmax, vmax)

    with matplotlib.rc_context({"svg.fonttype": "none", "font.size": 9}):
        fig = Figure(figsize=FIGSIZE_IN, dpi=DPI)
        FigureCanvasAgg(fig)
        ax = fig.add_axes(MAP_RECT)
        raster = fmt == "svg" and n_el > RASTERIZE_ABOVE
        for verts, vals in ((tri, st), (quad, sq)):  # one collection per element type
            if len(verts):
                pc = PolyCollection(verts, array=vals, cmap=CMAP, norm=norm, edgecolors="face", linewidths=0.2)
                pc.set_rasterized(raster)
                ax.add_collection(pc)
        outer = [np.vstack([p, p[:1]]) for p, is_outer in loops if is_outer]
        holes = [np.vstack([p, p[:1]]) for p, is_outer in loops if not is_outer]
        if outer:
            ax.add_collection(LineCollection(outer, colors="black", linewidths=1.2, zorder=3))
        if holes:
            ax.add_collection(LineCollection(holes, colors="black", linewidths=1.0, zorder=3))

        m = MARGIN_FRACTION * span
        box = np.array([[blo[0], blo[1]], [bhi[0], blo[1]], [bhi[0], bhi[1]], [blo[0], bhi[1]], [blo[0], blo[1]]])
        ax.plot(box[:, 0], box[:, 1], color="0.6", lw=0.6, ls=(0, (4, 3)), zorder=2)
        _dimension(ax, (blo[0], blo[1]), (bhi[0], blo[1]), f"{width:.2f} {units}", -0.55 * m, vertical=False)
        _dimension(ax, (blo[0], blo[1]), (blo[0], bhi[1]), f"{height:.2f} {units}", -0.55 * m, vertical=True)
        ax.set_xlim(min(lo[0], blo[0]) - m, max(hi[0], bhi[0]) + 0.3 * m)
        ax.set_ylim(min(lo[1], blo[1]) - m, max(hi[1], bhi[1]) + 0.3 * m)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(f"x [{units}]")
        ax.set_ylabel(f"y [{units}]")
        ax.tick_params(labelsize=8)
        ax.set_title(title or "rreo blank: area strain of the flat sheet", fontsize=12)

        cax = fig.add_axes(CBAR_RECT)
        sm = ScalarMappable(norm=norm, cmap=CMAP)
        cb = fig.colorbar(sm, cax=cax)
        cb.set_label("area strain  A_flat / A_3D - 1  [%]")
        cax.text(0.5, 1.02, "stretched", transform=cax.transAxes, ha="center", va="bottom", color="#b2182b", fontsize=9)
        cax.text(0.5, -0.02, "compressed", transform=cax.transAxes, ha="center", va="top", color="#2166ac", fontsize=9)

        pax = fig.add_axes(PANEL_RECT)
        pax.set_axis_off()
        rows = _panel_lines(metrics, width, height, units, n_el, len(pieces))
        y = 0.98
        pax.text(0.0, y, "metrics", fontsize=11, fontweight="bold", va="top", transform=pax.transAxes)
        for label, value in rows:  # one iteration per metric row
            y -= 0.075
            pax.text(0.0, y, label, fontsize=8.5, color="0.3", va="top", transform=pax.transAxes)
            pax.text(0.0, y - 0.028, value, fontsize=9.5, va="top", family="monospace", transform=pax.transAxes)

        fig.canvas.draw()  # final layout: the map's pixel box and limits are now fixed
        bb = ax.get_window_extent()
        hpx = fig.bbox.height
        map_px = [float(bb.x0), float(hpx - bb.y1), float(bb.x1), float(hpx - bb.y0)]
        limits = [*map(float, ax.get_xlim()), *map(float, ax.get_ylim())]
        try:
            with atomic_path(path) as tmp:
                fig.savefig(tmp, format=fmt, dpi=DPI)
        except OSError as exc:
            raise OutputError(f"cannot write report {os.fspath(path)!r}: {exc}") from exc

    return {
        "path": os.fspath(path),
        "format": fmt,
        "width_px": int(round(fig.bbox.width)),
        "height_px": int(round(hpx)),
        "map_pixel_bbox": map_px,
        "map_data_limits": limits,
        "strain_range_pct": [-vmax, vmax],
        "dimensions": [width, height],
        "n_elements": n_el,
        "panel": [list(r) for r in rows],
    }


def _outline_loops(outline):
    if outline is None:
        return []
    return [(np.asarray(lp.points, dtype=float), bool(lp.is_outer)) for lp in outline.loops]


def write_report(path, mesh, result, outline, *, title=None, units="mm") -> dict:
    """Write the strain map report of one flattened mesh (PNG, or SVG when the name ends .svg).

    Parameters
    ----------
    path : str or os.PathLike
        ``.png`` or ``.svg`` file, written atomically.
    mesh : SurfaceMesh
        The mesh that was flattened.
    result : FlatResult
        Its flattening: ``uv (n, 2)``, ``area_strain (m,)`` (triangles first, then quads),
        ``metrics``, ``iterations``, ``converged``.
    outline : Outline or None
        Loops in the same plane as ``result.uv`` (outer and holes), drawn on top.
    title : str, optional
    units : str
        Length unit written on the dimensions and axes.

    Returns
    -------
    dict
        ``{"path", "format", "width_px", "height_px", "map_pixel_bbox": [x0, y0, x1, y1]``
        (image pixels, origin top left), ``"map_data_limits": [xmin, xmax, ymin, ymax],
        "strain_range_pct": [lo, hi], "dimensions": [width, height], "n_elements"}``.

    Raises
    ------
    InputError
        Unknown extension, arrays that do not fit the mesh.
    OutputError
        The folder is missing or writing failed (an old file is kept).
    """
    piece = _piece(mesh, result.uv, result.area_strain, "report")
    metrics = dict(getattr(result, "metrics", None) or {})
    metrics.setdefault("iterations", getattr(result, "iterations", None))
    metrics.setdefault("converged", getattr(result, "converged", None))
    metrics.setdefault("stop_reason", getattr(result, "stop_reason", None))
    return _render(path, [piece], _outline_loops(outline), metrics, title, units)


def _blank_metrics(blank):
    """Metrics for the panel: the blank's own where it has them, else combined from its parts."""
    parts = list(blank.parts)
    res = [p.result for p in parts]
    pm = [dict(r.metrics or {}) for r in res]
    a3 = np.array([m.get("area_3d", np.nan) for m in pm], dtype=float)
    w = a3 / a3.sum() if np.all(np.isfinite(a3)) and a3.sum() > 0 else np.full(len(pm), 1.0 / max(len(pm), 1))

    def wmean(key):
        vals = np.array([m.get(key, np.nan) for m in pm], dtype=float)
        return float(w @ vals) if np.all(np.isfinite(vals)) else None

    def total(key):
        vals = np.array([m.get(key, np.nan) for m in pm], dtype=float)
        return float(vals.sum()) if np.all(np.isfinite(vals)) else None

    combined = {
        "area_3d": total("area_3d"),
        "area_2d": total("area_2d"),
        "d_area": wmean("d_area"),
        "angle_error_deg": wmean("angle_error_deg"),
        "max_area_strain": max((m.get("max_area_strain", -np.inf) for m in pm), default=None),
        "flipped": int(sum(m.get("flipped", 0) for m in pm)),
        "iterations": max((int(r.iterations) for r in res), default=None),
        "converged": all(bool(r.converged) for r in res),
    }
    bad = [r.stop_reason for r in res if getattr(r, "stop_reason", "converged") != "converged"]
    combined["stop_reason"] = bad[0] if bad else "converged"
    own = dict(getattr(blank, "metrics", None) or {})
    for key, value in combined.items():  # a handful of keys
        if not isinstance(own.get(key), (int, float, bool, np.number)):
            own[key] = value
    return own


def write_blank_report(path, blank, *, title=None, units="mm") -> dict:
    """Write the strain map report of a developed :class:`~rreo_core.blank.Blank` (all parts).

    Each part's flat mesh is drawn where its placed outline is (the rigid motion from its
    own flat positions to ``part.outline`` is fitted, so any placement convention works).

    Parameters
    ----------
    path : str or os.PathLike
        ``.png`` or ``.svg``.
    blank : Blank
        With ``.parts`` (each ``.mesh``, ``.result``, ``.outline``) and ``.metrics``.
    title, units
        As in :func:`write_report`.

    Returns
    -------
    dict
        As :func:`write_report`.
    """
    parts = list(getattr(blank, "parts", ()))
    if not parts:
        raise InputError("report: the blank has no parts")
    pieces, loops = [], []
    for i, part in enumerate(parts):  # one iteration per part
        pieces.append(_piece(part.mesh, _placed_uv(part), part.result.area_strain, f"report part {i}"))
        loops += _outline_loops(part.outline)
    return _render(path, pieces, loops, _blank_metrics(blank), title, units)
