"""Readers of surface-mesh formats: Wavefront OBJ, OFF, STL (ASCII/binary), PLY.

Each reader takes a :class:`~._common.Source` and returns ``(vertices (n, 3) float64,
triangles (t, 3) int64, quads (q, 4) int64)``; :mod:`rreo_core.formats.meshfiles` builds the
:class:`~rreo_core.mesh.SurfaceMesh`.
"""

from __future__ import annotations

import logging
import re

import numpy as np

from ...weld import weld_points
from ._common import (
    Source,
    as_indices,
    check_finite,
    collapse_degenerate_quads,
    normalise_newlines,
    numbers_per_line,
    split_polygons,
)

log = logging.getLogger(__name__)

#: Vertices of an STL closer than this fraction of the bounding-box diagonal are welded
#: into one (after exact welding).  1e-9 is far below any real element size yet above
#: the round-off of exporters that write the same point through different float paths.
STL_WELD_RELATIVE_TOLERANCE = 1e-9


# ----------------------------------------------------------------------------- helpers
def _ragged_rows(src, values, counts, lines, min_count, what):
    """Row start offsets into ``values`` for lines with numbers; check a minimum count."""
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    short = counts < min_count
    if short.any():
        i = int(np.flatnonzero(short)[0])
        raise src.error(f"{what} needs at least {min_count} numbers, found {int(counts[i])}", lines[i])
    return starts


def _polygons(src, values, starts, ks, lines, n_vertices, base, what="face"):
    """Group polygon index lists by size; validate sizes and index range.

    Parameters
    ----------
    values : (k,) float
        All numbers; polygon i's indices are ``values[starts[i] : starts[i] + ks[i]]``.
    starts, ks, lines : (m,) int
        Offset of the first index, number of corners, file line of each polygon.
    n_vertices : int or (m,) int
        Number of vertices defined (before each polygon, for OBJ relative indices).
    base : int
        1 for one-based files (OBJ), 0 for zero-based (OFF, PLY).

    Returns
    -------
    dict int -> (m_k, k) int64 zero-based indices.
    """
    if (ks < 3).any():
        i = int(np.flatnonzero(ks < 3)[0])
        raise src.error(f"{what} has {int(ks[i])} vertices; a face needs at least 3", lines[i])
    out = {}
    n_vertices = np.broadcast_to(np.asarray(n_vertices, dtype=np.int64), ks.shape)
    for k in np.unique(ks):
        rows = np.flatnonzero(ks == k)
        raw = values[starts[rows, None] + np.arange(k)]
        idx = as_indices(src, raw, "vertex index", lambda p, r=rows, k=k: lines[r[p // k]])
        if base == 1:
            idx = np.where(idx < 0, idx + n_vertices[rows, None] + 1, idx) - 1
            zero = raw == 0
            if zero.any():
                r = rows[np.argwhere(zero)[0][0]]
                raise src.error(f"{what} uses vertex index 0; OBJ indices start at 1", lines[r])
        bad = (idx < 0) | (idx >= n_vertices[rows, None])
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise src.error(
                f"{what} refers to vertex {int(raw[r, c])} but only {int(n_vertices[rows[r]])} "
                f"vertices are defined",
                lines[rows[r]],
            )
        out[int(k)] = idx
    return out


def _finish(src, xyz, polys, line_of_vertex=None):
    """Check coordinates, split polygons and collapse degenerate quads."""
    check_finite(src, xyz, line_of_vertex)
    tris, quads = split_polygons(polys)
    tris, quads = collapse_degenerate_quads(quads, tris)
    return xyz, tris, quads


def _line_numbers_of(data: bytes, pattern: bytes) -> np.ndarray:
    """File line numbers (1-based) of every match of a multi-line regex."""
    pos = np.fromiter((m.start() for m in re.finditer(pattern, data)), dtype=np.int64)
    b = np.frombuffer(data, dtype=np.uint8)
    nl = np.flatnonzero((b == 10) | (b == 11))  # \x0b marks a joined continuation line
    return np.searchsorted(nl, pos) + 1


# ----------------------------------------------------------------------------- OBJ
_OBJ_V = rb"(?m)^[ \t]*v[ \t]+([^\n]*)"
_OBJ_F = rb"(?m)^[ \t]*f[ \t]+([^\n]*)"
_OBJ_VF = rb"(?m)^[ \t]*(v|f)[ \t]"


def read_obj(src: Source):
    """Read a Wavefront OBJ: ``v x y z [w]`` and ``f i[/t[/n]] ...`` (1-based, negative = relative).

    Polygons with more than 4 sides are split by :func:`~._common.split_polygons`.
    Other statements (vt, vn, g, o, usemtl, s, l, ...) are ignored.
    """
    data = normalise_newlines(src.data)
    # a backslash continues the line; \x0b keeps the line count (it is whitespace)
    data = re.sub(rb"#[^\n]*", b"", data).replace(b"\\\n", b" \x0b")
    vrest = re.findall(_OBJ_V, data)
    frest = re.findall(_OBJ_F, data)
    if not vrest:
        raise src.error("no vertices ('v x y z' lines) found: not an OBJ mesh")
    if not frest:
        raise src.error("no faces ('f i j k' lines) found: the OBJ holds no surface")
    cache = {}

    def vline(i):
        if "v" not in cache:
            cache["v"] = _line_numbers_of(data, _OBJ_V)
        return int(cache["v"][i])

    def fline(i):
        if "f" not in cache:
            cache["f"] = _line_numbers_of(data, _OBJ_F)
        return int(cache["f"][i])

    vlines, flines = _LazyLines(vline), _LazyLines(fline)
    vals, counts = numbers_per_line(src, b"\n".join(vrest), vlines, "vertex coordinate")
    starts = _ragged_rows(src, vals, counts, vlines, 3, "vertex line 'v'")
    xyz = vals[starts[:, None] + np.arange(3)]
    # keep only the vertex number of each 'v/vt/vn' corner
    ftext = re.sub(rb"/[^ \t\x0b\n]*", b"", b"\n".join(frest))
    fvals, fcounts = numbers_per_line(src, ftext, flines, "vertex index")
    fstarts = np.concatenate(([0], np.cumsum(fcounts)[:-1]))
    n_before = len(xyz)
    if (fvals < 0).any():  # relative indices count the vertices defined so far
        kinds = np.frombuffer(b"".join(re.findall(_OBJ_VF, data)), dtype=np.uint8)
        n_before = np.cumsum(kinds == ord("v"))[kinds == ord("f")]
    polys = _polygons(src, fvals, fstarts, fcounts, flines, n_before, base=1)
    return _finish(src, xyz, polys, vline)


# ----------------------------------------------------------------------------- OFF
_NONEMPTY = rb"(?m)^[ \t\x0b\x0c]*([^ \t\x0b\x0c\n][^\n]*)"


def read_off(src: Source):
    """Read an OFF file (``OFF``, ``COFF``, ``NOFF``, ``CNOFF``, ``STOFF`` headers; ``#`` comments).

    Layout: header, ``nV nF nE``, nV vertex lines (x y z, extra columns ignored), nF face
    lines (``k i1 .. ik``, extra colour columns ignored), 0-based indices.
    """
    data = re.sub(rb"#[^\n]*", b"", normalise_newlines(src.data))
    lines = re.findall(_NONEMPTY, data)
    if not lines:
        raise src.error("no data: expected an 'OFF' header")
    line_no = None

    def lno(i):
        nonlocal line_no
        if line_no is None:
            line_no = _line_numbers_of(data, _NONEMPTY)
        return int(line_no[i])

    head = lines[0].split()
    kw = head[0].upper()
    if not re.fullmatch(rb"(ST)?C?N?4?OFF", kw):
        raise src.error(f"expected an 'OFF' header, found {head[0][:20].decode('latin-1')!r}", lno(0))
    if b"4" in kw:
        raise src.error("4-dimensional OFF (4OFF) is not supported: convert to 3-D OFF", lno(0))
    if len(head) > 1 and head[1].upper() == b"BINARY":
        raise src.error("binary OFF is not supported: save it as ASCII OFF", lno(0))
    rest = head[1:]
    first = 1
    if len(rest) < 2:
        if len(lines) < 2:
            raise src.error("missing the 'nV nF nE' counts line after the header", lno(0))
        rest = lines[1].split()
        first = 2
    try:
        n_v, n_f = int(rest[0]), int(rest[1])
    except (ValueError, IndexError):
        raise src.error("expected the counts 'nV nF nE' (integers)", lno(first - 1)) from None
    if n_v <= 0 or n_f <= 0:
        raise src.error(f"the header declares {n_v} vertices and {n_f} faces: nothing to read", lno(first - 1))
    body = lines[first:]
    vals, counts = numbers_per_line(src, b"\n".join(body), _LazyLines(lno, first), "number")
    if 3 * n_v + 2 * n_f > vals.size:  # a vertex takes 3 numbers, a face at least 2
        raise src.error(
            f"the header declares {n_v} vertices and {n_f} faces, but the file holds only {vals.size} "
            "numbers (truncated file, or a wrong count)",
            lno(first - 1),
        )
    line_of_value = np.repeat(np.arange(len(body)), counts) + first
    starts = _row_starts(counts)
    vcounts = counts[:n_v]
    if len(vcounts) == n_v and vcounts.min() >= 3 and (vcounts == vcounts[0]).all():
        xyz = vals[starts[:n_v, None] + np.arange(3)]  # one vertex per line, extra columns ignored
        used = int(vcounts.sum())
    else:  # free-form token stream: the header says how many numbers a vertex has
        stride = 3 + 3 * (b"N" in kw) + 4 * (b"C" in kw) + 2 * (b"ST" in kw)
        used = n_v * stride
        if vals.size < used:
            raise src.error(
                f"the header declares {n_v} vertices but the file ends after {vals.size // stride} "
                "(truncated file?)"
            )
        xyz = vals[:used].reshape(n_v, stride)[:, :3]
    fl_first = int(np.searchsorted(np.cumsum(counts), used, side="right"))  # first face line
    fcounts = counts[fl_first : fl_first + n_f]
    fvals = vals[used:]
    if len(fcounts) == n_f and fcounts.min() >= 1 and fl_first < len(starts) and starts[fl_first] == used:
        fst = starts[fl_first : fl_first + n_f] - used
        ks = as_indices(src, fvals[fst], "corner count", lambda i: lno(first + fl_first + i))
    else:
        ks, fst = None, None
    if ks is None or (fcounts < ks + 1).any():  # faces wrap over lines: read the token stream
        ks, fst = _count_prefixed(src, fvals, n_f, lambda p: lno(int(line_of_value[used + p])))
    flines = _LazyLines(lambda i: lno(int(line_of_value[used + fst[int(i)]])))
    polys = _polygons(src, fvals, fst + 1, ks, flines, len(xyz), base=0)
    return _finish(src, xyz, polys, lambda i: None)


def _row_starts(counts):
    return np.concatenate(([0], np.cumsum(counts)[:-1])).astype(np.int64)


def _count_prefixed(src, vals, n, line_of):
    """Split a stream ``k i1 .. ik k i1 .. ik ...`` of ``n`` records, run by run.

    Records of equal k are checked in windows that double while k stays the same,
    so a uniform mesh takes a few vectorised steps.

    Returns
    -------
    ks : (n,) int64
        Corner count of every record.
    starts : (n,) int64
        Offset of every record's count in ``vals``.
    """
    ks = np.empty(n, dtype=np.int64)
    st = np.empty(n, dtype=np.int64)
    pos = done = 0
    window = 64
    while done < n:
        if pos >= vals.size:
            raise src.error(f"the header declares {n} faces but the file ends after {done} (truncated file?)")
        k = vals[pos]
        if not (k == int(k) and 0 <= k <= 1_000_000):
            raise src.error(f"expected a face corner count, found {k:.17g}", line_of(pos))
        k = int(k)
        m = min(window, n - done, (vals.size - pos) // (k + 1))
        if m == 0:
            raise src.error("the last face is cut off (truncated file?)", line_of(pos))
        same = vals[pos : pos + m * (k + 1) : k + 1] == k
        m = m if same.all() else max(int(np.argmin(same)), 1)
        ks[done : done + m] = k
        st[done : done + m] = pos + (k + 1) * np.arange(m)
        pos += m * (k + 1)
        done += m
        window = window * 2 if same.all() else 64
    return ks, st


class _LazyLines:
    """Maps a local row index to a file line number through a lazy function."""

    def __init__(self, fn, offset=0):
        self.fn, self.offset = fn, offset

    def __getitem__(self, i):
        return self.fn(int(i) + self.offset)


# ----------------------------------------------------------------------------- STL
_STL_RECORD = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])


def _stl_is_binary(data: bytes) -> bool:
    """Binary unless it looks like ASCII STL; a binary file may begin with 'solid'."""
    if len(data) >= 84:
        n = int(np.frombuffer(data, dtype="<u4", count=1, offset=80)[0])
        if len(data) == 84 + 50 * n:
            return True
    head = data[:1024].lstrip().lower()
    if head.startswith(b"solid") and (b"facet" in data[:4096].lower() or len(data) < 84):
        return False
    return len(data) >= 84 or not head.startswith(b"solid")


def read_stl(src: Source, weld_tolerance=STL_WELD_RELATIVE_TOLERANCE):
    """Read an ASCII or binary STL and weld its duplicated vertices.

    Parameters
    ----------
    weld_tolerance : float
        Relative to the bounding-box diagonal; see :data:`STL_WELD_RELATIVE_TOLERANCE`.
        0 welds only exactly equal points.
    """
    data = src.data
    if _stl_is_binary(data):
        if len(data) < 84:
            raise src.error(f"binary STL needs an 84-byte header, the file has {len(data)} bytes")
        n = int(np.frombuffer(data, dtype="<u4", count=1, offset=80)[0])
        need = 84 + 50 * n
        if n == 0:
            raise src.error("the binary STL header declares 0 triangles: no surface")
        if len(data) < need:
            raise src.error(
                f"truncated binary STL: the header declares {n} triangles ({need} bytes) "
                f"but the file has {len(data)} bytes"
            )
        if len(data) > need:
            log.warning("%s: %d bytes after the last STL triangle ignored", src.name, len(data) - need)
        rec = np.frombuffer(data, dtype=_STL_RECORD, count=n, offset=84)
        corners = rec["v"].astype(np.float64).reshape(-1, 3)
        check_finite(src, corners, lambda i: None)
    else:
        corners = _read_ascii_stl(src)
    return _weld(src, corners, weld_tolerance)


def _read_ascii_stl(src):
    data = normalise_newlines(src.data)
    text = data.lower()
    n_facets = len(re.findall(rb"\bfacet\b", text)) - len(re.findall(rb"\bendfacet\b", text))
    rest = re.findall(rb"(?m)^[ \t]*vertex[ \t]+([^\n]*)", text)
    if not rest:
        raise src.error("no 'vertex x y z' lines found: not an STL surface")
    vals, counts = numbers_per_line(src, b"\n".join(rest), None, "vertex coordinate")
    if (counts != 3).any() or len(rest) % 3 or (n_facets and n_facets * 3 != len(rest)):
        lines = _line_numbers_of(data.lower(), rb"(?m)^[ \t]*vertex[ \t]")
        bad = np.flatnonzero(counts != 3)
        if bad.size:
            raise src.error(f"a vertex needs 3 coordinates, found {int(counts[bad[0]])}", int(lines[bad[0]]))
        raise src.error(
            f"every STL facet needs exactly 3 vertices: found {len(rest)} vertices for "
            f"{n_facets} facets"
        )
    corners = vals.reshape(-1, 3)
    check_finite(src, corners)
    return corners


def _weld(src, corners, weld_tolerance):
    """Merge equal (then nearly equal) corners; keep first-occurrence order."""
    c = np.asarray(corners, dtype=np.float64) + 0.0  # -0.0 -> +0.0
    diag = float(np.linalg.norm(c.max(axis=0) - c.min(axis=0))) if len(c) else 0.0
    w = weld_points(c, weld_tolerance * diag if weld_tolerance and diag > 0 else 0.0)
    pts, idx = c[w.first], w.index
    tris = idx.reshape(-1, 3)
    s = np.sort(tris, axis=1)
    degenerate = (s[:, 1:] == s[:, :-1]).any(axis=1)
    if degenerate.all():
        raise src.error("every STL triangle is degenerate (repeated corners): no surface")
    if degenerate.any():
        log.warning("%s: %d degenerate STL triangles (repeated corners) dropped", src.name, int(degenerate.sum()))
        tris = tris[~degenerate]
    used = np.zeros(len(pts), dtype=bool)
    used[tris.ravel()] = True
    if not used.all():  # points only used by dropped triangles
        new = np.cumsum(used) - 1
        pts, tris = pts[used], new[tris]
    return pts, tris, np.zeros((0, 4), dtype=np.int64)


# ----------------------------------------------------------------------------- PLY
_PLY_TYPES = {
    b"char": "i1", b"int8": "i1", b"uchar": "u1", b"uint8": "u1",
    b"short": "i2", b"int16": "i2", b"ushort": "u2", b"uint16": "u2",
    b"int": "i4", b"int32": "i4", b"uint": "u4", b"uint32": "u4",
    b"float": "f4", b"float32": "f4", b"double": "f8", b"float64": "f8",
}  # fmt: skip
_PLY_FACE_LISTS = (b"vertex_indices", b"vertex_index")


def _ply_header(src):
    m = re.search(rb"\nend_header[ \t]*\r?\n", src.data[:65536])
    if not src.data.startswith(b"ply") or m is None:
        raise src.error("not a PLY file: expected 'ply' ... 'end_header'")
    header = src.data[: m.start()].replace(b"\r", b"").split(b"\n")
    body = m.end()
    fmt, elements = None, []
    for no, line in enumerate(header, start=1):
        w = line.split()
        if not w or w[0] in (b"ply", b"comment", b"obj_info"):
            continue
        if w[0] == b"format" and len(w) >= 2:
            fmt = w[1]
        elif w[0] == b"element" and len(w) == 3:
            try:
                count = int(w[2])
            except ValueError:
                raise src.error(f"element count must be an integer, found {w[2][:20]!r}", no) from None
            if count < 0:
                raise src.error("negative element count", no)
            elements.append((w[1], count, []))
        elif w[0] == b"property" and elements:
            if len(w) == 5 and w[1] == b"list" and w[2] in _PLY_TYPES and w[3] in _PLY_TYPES:
                elements[-1][2].append((w[4], (_PLY_TYPES[w[2]], _PLY_TYPES[w[3]])))
            elif len(w) == 3 and w[1] in _PLY_TYPES:
                elements[-1][2].append((w[2], _PLY_TYPES[w[1]]))
            else:
                raise src.error(f"cannot read property line {line[:60]!r}", no)
        else:
            raise src.error(f"unexpected header line {line[:60]!r}", no)
    if fmt not in (b"ascii", b"binary_little_endian", b"binary_big_endian"):
        raise src.error("PLY format must be ascii, binary_little_endian or binary_big_endian")
    return fmt, elements, body, len(header) + 1


def read_ply(src: Source):
    """Read a PLY file (ASCII or binary little/big endian).

    Uses the ``vertex`` element's ``x, y, z`` and the ``face`` element's
    ``vertex_indices`` (or ``vertex_index``) list; other elements and properties are
    skipped.
    """
    fmt, elements, body, header_lines = _ply_header(src)
    names = [e[0] for e in elements]
    if b"vertex" not in names or b"face" not in names:
        raise src.error("a PLY mesh needs a 'vertex' and a 'face' element")
    for name, count, props in elements:
        if name == b"vertex":
            pn = [p[0] for p in props]
            if not all(c in pn for c in (b"x", b"y", b"z")):
                raise src.error("the vertex element needs x, y and z properties")
            if any(isinstance(p[1], tuple) for p in props):
                raise src.error("list properties on vertices are not supported")
        if name == b"face" and not any(p[0] in _PLY_FACE_LISTS and isinstance(p[1], tuple) for p in props):
            raise src.error("the face element needs a 'vertex_indices' list property")
    if fmt == b"ascii":
        xyz, polys = _ply_ascii(src, elements, body, header_lines)
    else:
        xyz, polys = _ply_binary(src, elements, body, "<" if fmt == b"binary_little_endian" else ">")
    return _finish(src, xyz, polys)


def _ply_ascii(src, elements, body, header_lines):
    data = src.data[body:].replace(b"\r", b"")
    lines = re.findall(_NONEMPTY, data)
    pos = 0
    xyz = polys = None
    for name, count, props in elements:
        block = lines[pos : pos + count]
        if len(block) < count:
            raise src.error(f"truncated PLY: expected {count} '{name.decode('latin-1')}' lines, found {len(block)}")
        if name == b"vertex":
            vals, counts = numbers_per_line(src, b"\n".join(block), None, "vertex property")
            if (counts != len(props)).any():
                i = int(np.flatnonzero(counts != len(props))[0])
                raise src.error(f"vertex {i} has {int(counts[i])} values, the header declares {len(props)}")
            table = vals.reshape(count, len(props))
            pn = [p[0] for p in props]
            xyz = table[:, [pn.index(b"x"), pn.index(b"y"), pn.index(b"z")]]
            check_finite(src, xyz)
        elif name == b"face":
            vals, counts = numbers_per_line(src, b"\n".join(block), None, "face entry")
            starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
            # offset of the index list: scalars before it; lists before it are not supported
            li = next(i for i, p in enumerate(props) if p[0] in _PLY_FACE_LISTS)
            if any(isinstance(p[1], tuple) for p in props[:li]):
                raise src.error("face properties before 'vertex_indices' must be scalars")
            at = starts + li
            if (counts <= li).any():
                i = int(np.flatnonzero(counts <= li)[0])
                raise src.error(f"face {i} has too few values")
            ks = as_indices(src, vals[at], "corner count")
            if (counts < li + 1 + ks).any():
                i = int(np.flatnonzero(counts < li + 1 + ks)[0])
                raise src.error(f"face {i} says {int(ks[i])} corners but lists fewer")
            polys = _polygons(src, vals, at + 1, ks, _FaceNo(), len(xyz) if xyz is not None else 0, base=0)
        pos += count
    del header_lines
    return xyz, polys


class _FaceNo:
    """Messages for PLY faces name the face number (lines are rarely meaningful)."""

    def __getitem__(self, i):
        return None


def _ply_binary(src, elements, body, endian):
    buf = src.data
    pos = body
    xyz = polys = None
    for name, count, props in elements:
        lists = [p for p in props if isinstance(p[1], tuple)]
        if not lists:
            dt = np.dtype([(p[0].decode("latin-1") + f"_{i}", endian + p[1]) for i, p in enumerate(props)])
            need = dt.itemsize * count
            if pos + need > len(buf):
                raise src.error(
                    f"truncated binary PLY: '{name.decode('latin-1')}' needs {need} bytes, "
                    f"{max(len(buf) - pos, 0)} remain"
                )
            table = np.frombuffer(buf, dtype=dt, count=count, offset=pos)
            if name == b"vertex":
                pn = [p[0] for p in props]
                xyz = np.stack(
                    [table[dt.names[pn.index(c)]].astype(np.float64) for c in (b"x", b"y", b"z")], axis=1
                )
                check_finite(src, xyz)
            pos += need
            continue
        rec = _ply_list_records(src, buf, pos, count, props, endian, name)
        pos = rec["end"]
        if name == b"face":
            ks, idx_rows = rec["ks"], rec["rows"]
            polys = {}
            if (ks < 3).any():
                i = int(np.flatnonzero(ks < 3)[0])
                raise src.error(f"face {i} has {int(ks[i])} vertices; a face needs at least 3")
            nv = len(xyz) if xyz is not None else 0
            for k, rows in idx_rows.items():
                bad = (rows < 0) | (rows >= nv)
                if bad.any():
                    r, c = np.argwhere(bad)[0]
                    raise src.error(f"face refers to vertex {int(rows[r, c])} but only {nv} vertices are defined")
                polys[k] = rows
    return xyz, polys


def _ply_list_records(src, buf, pos, count, props, endian, name):
    """Read ``count`` records holding one list property (plus scalars), run by run.

    Records with the same list length form fixed-size runs read with one structured
    ``np.frombuffer`` each; the window grows while the length stays the same, so a
    uniform mesh is read in a few calls.
    """
    if sum(isinstance(p[1], tuple) for p in props) != 1:
        raise src.error(f"element '{name.decode('latin-1')}' with several list properties is not supported")
    li = next(i for i, p in enumerate(props) if isinstance(p[1], tuple))
    ctype, itype = props[li][1]
    pre = np.dtype([(f"p{i}", endian + p[1]) for i, p in enumerate(props[:li])]) if li else None
    post_props = props[li + 1 :]
    pre_size = pre.itemsize if pre is not None else 0
    csize = np.dtype(ctype).itemsize
    isize = np.dtype(itype).itemsize
    post_size = sum(np.dtype(p[1]).itemsize for p in post_props)
    rows_by_k = {}
    if count * (pre_size + csize + post_size) > len(buf) - pos:  # each record takes at least that
        raise src.error(
            f"truncated binary PLY: the header declares {count} '{name.decode('latin-1')}' records, "
            f"more than the {len(buf) - pos} bytes left can hold"
        )
    ks_all = np.empty(count, dtype=np.int64)
    done, window = 0, 64
    while done < count:
        if pos + pre_size + csize > len(buf):
            raise src.error(f"truncated binary PLY: '{name.decode('latin-1')}' record {done} is cut off")
        k = int(np.frombuffer(buf, dtype=endian + ctype, count=1, offset=pos + pre_size)[0])
        if k < 0 or k > 1_000_000:
            raise src.error(f"binary PLY record {done} claims a list of {k} entries: corrupt file")
        size = pre_size + csize + k * isize + post_size
        avail = (len(buf) - pos) // size
        n = min(window, count - done, avail)
        if n <= 0:
            raise src.error(f"truncated binary PLY: '{name.decode('latin-1')}' record {done} is cut off")
        fields = [("pre", "V%d" % pre_size)] if pre_size else []
        fields += [("k", endian + ctype), ("idx", endian + itype, (k,))]
        if post_size:
            fields.append(("post", "V%d" % post_size))
        dt = np.dtype(fields)
        chunk = np.frombuffer(buf, dtype=dt, count=n, offset=pos)
        same = chunk["k"].astype(np.int64) == k
        m = n if same.all() else int(np.argmin(same))
        ks_all[done : done + m] = k
        if name == b"face":
            rows_by_k.setdefault(k, []).append(chunk["idx"][:m].astype(np.int64).reshape(m, k))
        pos += m * size
        done += m
        window = window * 2 if m == n else 64
    rows = {k: np.concatenate(v) for k, v in rows_by_k.items()}
    return {"end": pos, "ks": ks_all, "rows": rows}
