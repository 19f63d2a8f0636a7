"""Mesh files in and OBJ out: :func:`read_mesh` and :func:`write_obj`.

Pure numpy (and scipy for STL welding); no meshio at run time.  The format readers
live in :mod:`rreo_core.formats.readers`.
"""

from __future__ import annotations

import io
import os
import warnings

import numpy as np

from .atomic import atomic_path, check_input_file, check_output_path
from ..errors import FileFormatError, InputError, MeshError, OutputError
from ..mesh import SurfaceMesh
from .readers import fe, surface
from .readers._common import Source
from .readers.detect import CAD_FORMATS, FORMAT_NAMES, HEAD_BYTES, UTF8_BOM, choose_format, encoding_problem
from .readers.surface import STL_WELD_RELATIVE_TOLERANCE

__all__ = ["read_mesh", "write_obj", "SUPPORTED_EXTENSIONS", "STL_WELD_RELATIVE_TOLERANCE"]

#: File extension (lower case, with dot) -> format name understood by :func:`read_mesh`.
SUPPORTED_EXTENSIONS = {
    ".obj": "obj",
    ".off": "off",
    ".stl": "stl",
    ".ply": "ply",
    ".inp": "abaqus",
    ".bdf": "nastran",
    ".nas": "nastran",
    ".dat": "nastran",
    ".k": "lsdyna",
    ".key": "lsdyna",
    ".dyn": "lsdyna",
}

_READERS = {
    "obj": surface.read_obj,
    "off": surface.read_off,
    "stl": surface.read_stl,
    "ply": surface.read_ply,
    "abaqus": fe.read_abaqus,
    "nastran": fe.read_nastran,
    "lsdyna": fe.read_lsdyna,
}


def read_mesh(path, *, format=None, weld_tolerance=STL_WELD_RELATIVE_TOLERANCE) -> SurfaceMesh:
    """Read a surface mesh file into a :class:`~rreo_core.mesh.SurfaceMesh`.

    The format follows the extension (case-insensitive) unless ``format`` is given:

    - ``.obj`` Wavefront OBJ: ``v`` and ``f`` (``i``, ``i/t``, ``i//n``, ``i/t/n``;
      negative = relative).  Polygons with k > 4 sides become ``(k-2)//2`` quads plus,
      for odd k, one triangle, cut along parallel chords (see
      :func:`rreo_core.formats.readers._common.split_polygons`).
    - ``.off`` OFF / COFF / NOFF / CNOFF / STOFF (ASCII).
    - ``.stl`` ASCII or binary (detected from the size; a binary file may start with
      ``solid``).  Duplicated corners are welded: exactly equal ones, then those closer
      than ``weld_tolerance`` times the bounding-box diagonal.  Triangles that become
      degenerate are dropped (logged).
    - ``.ply`` ASCII, binary little or big endian: vertex ``x y z`` and face
      ``vertex_indices`` / ``vertex_index``.
    - ``.inp`` Abaqus: ``*NODE`` and shell/membrane/plane ``*ELEMENT`` types (S3, S3R,
      S4, S4R, S4R5, S8R, CPS3, CPS4, CPE4, M3D3, M3D4, STRI3, STRI65, SFM3D4, R3D4, ...;
      quadratic elements give their corner nodes), ``*PART`` / ``*INSTANCE``
      (translation and rotation lines), ``**`` comments.
    - ``.bdf`` / ``.nas`` / ``.dat`` Nastran bulk data: GRID, CTRIA3, CTRIAR, CTRIA6,
      CQUAD4, CQUADR, CQUAD8, CSHEAR; small, large (``*``) and free (comma) fields with
      continuations; GRID points in ``CORD2R`` / ``CORD2C`` / ``CORD2S`` systems (any
      reference chain) are converted to the basic system.
    - ``.k`` / ``.key`` / ``.dyn`` LS-DYNA keyword: ``*NODE`` and ``*ELEMENT_SHELL``
      (``_THICKNESS``, ``_BETA``, ``_MCID``, ``_OFFSET``, ``_DOF`` variants), fixed
      columns or comma free format; ``n3 == n4`` is a triangle.

    Node / element ids of FE files are mapped to 0..n-1 in file order; unreferenced
    nodes are kept.  FE quads with a repeated corner (``n3 == n4``) become triangles.

    Parameters
    ----------
    path : str or os.PathLike
        The mesh file.
    format : str, optional
        One of ``SUPPORTED_EXTENSIONS.values()`` to override the extension.
    weld_tolerance : float
        STL only: relative weld distance (0 = exactly equal points only).

    Returns
    -------
    SurfaceMesh

    Raises
    ------
    FileFormatError
        Missing, empty, unknown or unreadable file; the message names the file, the
        line where possible, and what was expected.
    MeshError
        The file was read but the mesh is invalid (message prefixed with the file name).

    Examples
    --------
    >>> import os, tempfile
    >>> p = os.path.join(tempfile.mkdtemp(), "square.obj")
    >>> write_obj(p, [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], quads=[[0, 1, 2, 3]])
    >>> read_mesh(p)
    SurfaceMesh(4 vertices, 0 triangles, 1 quads)
    """
    path = os.fspath(path)
    name = os.path.basename(path) or path
    detect = format is None
    if detect:
        ext = os.path.splitext(path)[1].lower()
        format = SUPPORTED_EXTENSIONS.get(ext)
    elif format not in _READERS:
        raise FileFormatError(f"unknown mesh format {format!r}; supported: {', '.join(sorted(_READERS))}")
    if os.path.exists(path) and not os.path.isdir(path):
        try:  # devices, FIFOs and oversized files are refused before anything is read
            check_input_file(path)
        except InputError as exc:
            raise FileFormatError(f"{name}: {exc}") from None
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except FileNotFoundError:
        raise FileFormatError(f"{name}: no such file ({path})") from None
    except IsADirectoryError:
        raise FileFormatError(f"{name}: is a folder, not a mesh file") from None
    except OSError as exc:
        raise FileFormatError(f"{name}: cannot be read ({exc.strerror or exc})") from None
    if data.startswith(UTF8_BOM):  # a text editor's mark, not part of the first line
        data = data[len(UTF8_BOM):]
    if not data.strip():
        raise FileFormatError(f"{name}: the file is empty")
    problem = encoding_problem(data[:HEAD_BYTES], len(data))
    if problem:
        raise FileFormatError(f"{name}: {problem}")
    if detect:  # the content decides where it is unambiguous, the extension is a hint
        format = _detected(name, ext, data, format)
    src = Source(name, data)
    if format == "stl":
        v, t, q = surface.read_stl(src, weld_tolerance)
    else:
        v, t, q = _READERS[format](src)
    if len(t) + len(q) == 0:
        raise src.error("no surface elements (triangles or quads) found")
    try:
        return SurfaceMesh(v, t, q)
    except MeshError as exc:
        raise type(exc)(f"{name}: {exc}") from None


def _detected(name, ext, data, hinted):
    """The format of ``data`` (:func:`~rreo_core.formats.readers.detect.choose_format`); a
    mismatch with the extension is logged, a CAD file or an unknown format refused."""
    fmt, note = choose_format(name, data[:HEAD_BYTES], len(data), hinted)
    if fmt is None:
        exts = ", ".join(sorted(SUPPORTED_EXTENSIONS))
        raise FileFormatError(f"{name}: unknown mesh file extension {ext or '(none)'!r}; supported: {exts}")
    if fmt in CAD_FORMATS:
        raise FileFormatError(f"{name} holds a {FORMAT_NAMES[fmt]} file, a CAD part, not a mesh: give it the "
                              f"extension {CAD_FORMATS[fmt]} to develop its faces")
    if note:  # the command line puts it in the JSON's warnings (detect.sniff_file)
        warnings.warn(note, stacklevel=3)
    return fmt


#: Mesh writers by extension (``--mesh-out`` / ``--surface-out`` follow the name they are given).
WRITE_EXTENSIONS = (".obj", ".stl", ".ply")


def write_mesh(path, vertices, triangles=None, quads=None, *, comment=None):
    """Write a mesh in the format its name says: OBJ, STL or PLY, atomically.

    - ``.obj``: :func:`write_obj` (full precision, quads stay quads).
    - ``.ply``: binary little-endian PLY, ``double`` coordinates (bit-exact) and one face list
      (quads stay quads).
    - ``.stl``: binary STL; quads are split along their 0-2 diagonal (STL has triangles only)
      and coordinates are float32, as the format defines them.

    Raises
    ------
    OutputError
        Another extension: the name would promise a format that is not written.
    MeshError
        Invalid arrays.
    """
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext not in WRITE_EXTENSIONS:
        raise OutputError(f"{os.fspath(path)!r}: meshes are written as {', '.join(WRITE_EXTENSIONS)}; "
                          "give a name with one of these extensions")
    if ext == ".obj":
        return write_obj(path, vertices, triangles, quads, comment=comment)
    v, blocks = _checked_mesh(vertices, triangles, quads)
    check_output_path(path)
    if ext == ".ply":
        data = _ply_bytes(v, blocks, comment)
    else:
        data = _stl_bytes(v, blocks, comment)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)


def _ply_bytes(v, blocks, comment) -> bytes:
    n_faces = sum(len(b) for b in blocks)
    lines = ["ply", "format binary_little_endian 1.0"]
    lines += [f"comment {c}" for c in (str(comment).splitlines() if comment else [])]
    lines += [f"element vertex {len(v)}", "property double x", "property double y", "property double z",
              f"element face {n_faces}", "property list uchar int vertex_indices", "end_header"]
    out = [("\n".join(lines) + "\n").encode("ascii"), v.astype("<f8").tobytes()]
    for b in blocks:  # one per element block (triangles, quads)
        rec = np.zeros(len(b), dtype=[("k", "u1"), ("ids", "<i4", (b.shape[1],))])
        rec["k"] = b.shape[1]
        rec["ids"] = b
        out.append(rec.tobytes())
    return b"".join(out)


def _stl_bytes(v, blocks, comment) -> bytes:
    tris = [b for b in blocks if b.shape[1] == 3]
    tris += [b[:, [0, 1, 2]] for b in blocks if b.shape[1] == 4]
    tris += [b[:, [0, 2, 3]] for b in blocks if b.shape[1] == 4]
    t = np.vstack(tris) if tris else np.zeros((0, 3), dtype=np.int64)
    c = v[t]
    n = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    rec = np.zeros(len(t), dtype=[("n", "<f4", 3), ("c", "<f4", (3, 3)), ("attr", "<u2")])
    rec["n"] = n
    rec["c"] = c
    header = (str(comment).splitlines()[0] if comment else "rreo mesh").encode("ascii", "replace")[:80]
    # an ASCII STL starts with "solid": a binary header must not, or readers take it for ASCII
    if header.lower().startswith(b"solid"):
        header = b"rreo " + header
    return header[:80].ljust(80, b" ") + np.uint32(len(t)).tobytes() + rec.tobytes()


def _checked_mesh(vertices, triangles, quads):
    """Validated (n, 3) float64 vertices and the non-empty element blocks, 0-based int64."""
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] not in (2, 3):
        raise MeshError(f"vertices must be (n, 3) or (n, 2) float, got shape {v.shape}")
    if not np.isfinite(v).all():
        raise MeshError("vertices hold NaN or infinite values: refusing to write them")
    if v.shape[1] == 2:
        v = np.column_stack([v, np.zeros(len(v))])
    blocks = []
    for arr, width, what in ((triangles, 3, "triangles"), (quads, 4, "quads")):
        if arr is None or np.size(arr) == 0:
            continue
        a = np.asarray(arr)
        if a.ndim != 2 or a.shape[1] != width or not np.issubdtype(a.dtype, np.integer):
            raise MeshError(f"{what} must be (k, {width}) int, got {a.dtype} shape {a.shape}")
        if a.min() < 0 or a.max() >= len(v):
            raise MeshError(f"{what} refer to vertices outside 0..{len(v) - 1}")
        blocks.append(a.astype(np.int64))
    return v, blocks


def write_obj(path, vertices, triangles=None, quads=None, *, comment=None):
    """Write a mesh as Wavefront OBJ, atomically, with full float precision.

    Vertices are written in the given order as ``v x y z`` with ``%.17g`` (so reading
    the file back gives bit-identical coordinates); triangles then quads as ``f`` lines
    (1-based), quads stay quads.

    Parameters
    ----------
    path : str or os.PathLike
        Output file (replaced atomically: a failure leaves any previous file intact).
    vertices : (n, 3) or (n, 2) float
        Coordinates; 2-D points get z = 0 (a flat mesh).
    triangles : (t, 3) int, optional
    quads : (q, 4) int, optional
    comment : str, optional
        Written as ``#`` lines at the top.

    Raises
    ------
    MeshError
        Invalid arrays (shape, non-finite values, indices out of range).
    OutputError
        The output folder does not exist or the path is a folder.
    """
    v, blocks = _checked_mesh(vertices, triangles, quads)
    blocks = [b + 1 for b in blocks]
    check_output_path(path)
    buf = io.StringIO()
    if comment:
        for line in str(comment).splitlines():
            buf.write(f"# {line}\n")
    # one C-level %-format per block: much faster than np.savetxt's per-row loop
    buf.write(("v %.17g %.17g %.17g\n" * len(v)) % tuple(v.ravel().tolist()))
    for b in blocks:
        buf.write((("f" + " %d" * b.shape[1] + "\n") * len(b)) % tuple(b.ravel().tolist()))
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="ascii", newline="\n") as fh:
            fh.write(buf.getvalue())
