"""Shared machinery of the mesh-file readers: vectorised tokenising, errors, id maps.

Every reader works on the whole file as ``bytes``; text is never split into a Python
list of per-line objects on the hot path.  Numbers are found by vectorised byte
classification (:func:`numbers_per_line`) and converted by one ``np.fromstring``
call, so that a million-element file is read in seconds.
"""

from __future__ import annotations

import re
import warnings

import numpy as np

from ...errors import FileFormatError
from ...mesh import huge_coordinates, huge_coordinates_message

#: ASCII whitespace, the token separator of every text format (what ``bytes.split()`` uses).
WHITESPACE_BYTES = np.zeros(256, dtype=bool)
WHITESPACE_BYTES[list(b" \t\r\n\x0b\x0c")] = True

#: Largest absolute vertex index accepted in any file (far beyond any real mesh; keeps
#: int64 arithmetic and float -> int conversion exact).
MAX_INDEX = 2**52


class Source:
    """The file being read: its display name and helpers to raise located errors.

    Parameters
    ----------
    name : str
        Name shown in messages (the file's base name).
    data : bytes
        The whole file content.
    """

    def __init__(self, name: str, data: bytes):
        self.name = name
        self.data = data

    def error(self, message: str, line: int | None = None) -> FileFormatError:
        """Return a :class:`FileFormatError` ``"<name> line <line>: <message>"``."""
        where = f"{self.name} line {int(line)}" if line is not None else self.name
        return FileFormatError(f"{where}: {message}")

    def line_of_offset(self, offset: int) -> int:
        """1-based line number of byte ``offset`` in the original data."""
        return self.data.count(b"\n", 0, int(offset)) + 1


def normalise_newlines(data: bytes) -> bytes:
    """Turn CR LF and lone CR line ends into LF (line numbers are kept)."""
    if b"\r" not in data:
        return data
    return data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")


def line_starts(data: bytes) -> np.ndarray:
    """(L,) int64 byte offset of the first byte of every line (L = newlines + 1)."""
    b = np.frombuffer(data, dtype=np.uint8)
    return np.concatenate(([0], np.flatnonzero(b == 10) + 1)).astype(np.int64)


def numbers_per_line(src: Source, text: bytes, first_line=None, what="number"):
    """Parse whitespace-separated numbers of every line of ``text`` at once.

    Parameters
    ----------
    src : Source
        For error messages.
    text : bytes
        Lines separated by ``b"\\n"``.  Separators other than ASCII whitespace must
        have been replaced beforehand (e.g. commas).
    first_line : (L,) int, optional
        File line number of each line of ``text`` (for messages); default ``1..L``.
    what : str
        What the numbers are, for messages.

    Returns
    -------
    values : (k,) float64
        All numbers in reading order.
    counts : (L,) int64
        How many numbers each line holds.
    """
    b = np.frombuffer(text, dtype=np.uint8)
    newlines = np.flatnonzero(b == 10)
    n_lines = newlines.size + 1
    if b.size == 0:
        return np.zeros(0), np.zeros(n_lines, dtype=np.int64)
    tok = ~WHITESPACE_BYTES[b]
    starts = np.flatnonzero(tok[1:] & ~tok[:-1]) + 1
    if tok[0]:
        starts = np.concatenate(([0], starts))
    line_of_start = np.searchsorted(newlines, starts)
    counts = np.bincount(line_of_start, minlength=n_lines).astype(np.int64)
    values = None
    if starts.size:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", DeprecationWarning)
                values = np.fromstring(text.decode("latin-1"), dtype=np.float64, sep=" ")
        except (ValueError, DeprecationWarning):
            values = None
        if values is not None and values.size != starts.size:
            values = None
    else:
        values = np.zeros(0)
    if values is None:
        _raise_bad_token(src, text, line_of_start, first_line, what)
    return values, counts


def _raise_bad_token(src, text, line_of_start, first_line, what):
    """Find the first token that is not a plain number and raise a located error."""
    tokens = text.split()
    for i, t in enumerate(tokens):
        try:
            float(t)
            ok = re.fullmatch(rb"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|[+-]?(nan|inf|infinity)", t, re.I)
        except ValueError:
            ok = None
        if ok is None:
            local = int(line_of_start[i]) if i < len(line_of_start) else 0
            line = int(first_line[local]) if first_line is not None else local + 1
            shown = t[:40].decode("latin-1")
            raise src.error(f"expected a {what}, found {shown!r}", line)
    raise src.error(f"could not read the {what}s")  # pragma: no cover - defensive


def as_indices(src: Source, values, what: str, line_of=None) -> np.ndarray:
    """Convert float tokens to int64 indices, refusing fractions and absurd sizes.

    Parameters
    ----------
    values : (...,) float
        Parsed numbers that must be integers.
    what : str
        What they are ("vertex index", "node id"), for messages.
    line_of : callable, optional
        ``line_of(flat_position) -> line number`` for messages.
    """
    v = np.asarray(values, dtype=np.float64)
    bad = ~np.isfinite(v) | (np.abs(v) > MAX_INDEX) | (v != np.round(v))
    if bad.any():
        i = int(np.flatnonzero(bad.ravel())[0])
        line = line_of(i) if line_of is not None else None
        raise src.error(f"expected an integer {what}, found {v.ravel()[i]:.17g}", line)
    return v.astype(np.int64)


def check_finite(src: Source, xyz: np.ndarray, line_of=None):
    """Raise a located error if any coordinate is NaN, infinite or beyond ``MAX_COORDINATE``.

    Parameters
    ----------
    xyz : (n, 3) float
    line_of : callable, optional
        ``line_of(vertex_index) -> line number``.
    """
    finite = np.isfinite(xyz).all(axis=1)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        line = line_of(i) if line_of is not None else None
        raise src.error(
            f"vertex {i} has a non-finite coordinate {xyz[i].tolist()} "
            f"({int((~finite).sum())} such vertices): the file is corrupt",
            line,
        )
    huge = huge_coordinates(xyz)
    if huge:
        raise src.error(huge_coordinates_message(xyz, *huge), line_of(huge[0]) if line_of is not None else None)


def map_ids(src: Source, ids: np.ndarray, refs: np.ndarray, line_of_ref=None, what="node"):
    """Map arbitrary integer ids to 0..n-1 in file order.

    Parameters
    ----------
    ids : (n,) int64
        Defined ids in file order; must be unique.
    refs : (m, k) int64
        Ids referenced by the elements.
    line_of_ref : callable, optional
        ``line_of_ref(element_row) -> line number`` for messages.
    what : str
        "node" or "grid" (FE vocabulary), for messages.

    Returns
    -------
    (m, k) int64 indices into ``ids``.
    """
    order = np.argsort(ids, kind="stable")
    sid = ids[order]
    dup = np.flatnonzero(sid[1:] == sid[:-1])
    if dup.size:
        raise src.error(f"{what} {int(sid[dup[0]])} is defined more than once: ids must be unique")
    if sid.size == 0:
        raise src.error(f"no {what}s are defined")
    pos = np.searchsorted(sid, refs)
    pos_c = np.minimum(pos, sid.size - 1)
    missing = sid[pos_c] != refs
    if missing.any():
        e, c = np.argwhere(missing)[0]
        line = line_of_ref(int(e)) if line_of_ref is not None else None
        raise src.error(
            f"element refers to {what} {int(refs[e, c])}, which is not defined "
            f"({sid.size} {what}s are defined)",
            line,
        )
    return order[pos_c]


def split_polygons(polys: dict):
    """Split polygons into triangles and quads, keeping orientation.

    A k-gon is cut along parallel chords into a strip: quads ``(k-1-j, j, j+1, k-2-j)``
    for ``j = 0, 1, ...`` and, for odd k, one closing triangle.  For a convex polygon
    every piece is convex; compared with a fan from one corner, the strip gives pieces
    of similar size and no sliver elements at one vertex (for a regular k-gon the
    chords are parallel).

    Parameters
    ----------
    polys : dict int -> (m, k) int64
        Polygons grouped by side count k >= 3.

    Returns
    -------
    triangles : (t, 3) int64
    quads : (q, 4) int64
    """
    tris, quads = [], []
    for k in sorted(polys):
        f = polys[k]
        if k == 3:
            tris.append(f)
            continue
        if k == 4:
            quads.append(f)
            continue
        left, right = 0, k - 1
        qpat, tpat = [], []
        while right - left + 1 >= 4:
            qpat.append([right, left, left + 1, right - 1])
            left, right = left + 1, right - 1
        if right - left + 1 == 3:
            tpat.append([right, left, left + 1])
        if qpat:
            quads.append(f[:, np.array(qpat)].reshape(-1, 4))
        if tpat:
            tris.append(f[:, np.array(tpat)].reshape(-1, 3))
    t = np.concatenate(tris) if tris else np.zeros((0, 3), dtype=np.int64)
    q = np.concatenate(quads) if quads else np.zeros((0, 4), dtype=np.int64)
    return t, q


def collapse_degenerate_quads(quads: np.ndarray, triangles: np.ndarray):
    """Turn quads with one pair of cyclically adjacent equal corners into triangles.

    FE pre-processors write triangles as quads with a repeated node (``n3 == n4``).

    Parameters
    ----------
    quads : (q, 4) int
    triangles : (t, 3) int

    Returns
    -------
    triangles : (t', 3) int64
        The given triangles followed by the collapsed quads, in quad order.
    quads : (q', 4) int64
        The remaining quads.
    """
    quads = np.asarray(quads, dtype=np.int64).reshape(-1, 4)
    same = quads == np.roll(quads, -1, axis=1)  # same[:, i]: corner i equals corner i+1
    one = same.sum(axis=1) == 1
    if not one.any():
        return np.asarray(triangles, dtype=np.int64).reshape(-1, 3), quads
    deg = quads[one]
    drop = np.argmax(same[one], axis=1)  # drop corner i+1 (equal to corner i)
    keep = np.ones(deg.shape, dtype=bool)
    keep[np.arange(len(deg)), (drop + 1) % 4] = False
    new_tris = deg[keep].reshape(-1, 3)
    tris = np.concatenate([np.asarray(triangles, dtype=np.int64).reshape(-1, 3), new_tris])
    return tris, quads[~one]


#: Lines per chunk in :func:`padded_spans`: its (lines, width) int64 index temporaries stay a
#: few MB whatever the file's length (one gather of all lines needs 8 * width bytes per line,
#: about 1 GB for the 1.7 M lines of a 10^6-element LS-DYNA deck).
PAD_CHUNK_LINES = 4096
#: ... or as many lines as make this many bytes, for narrow matrices.
PAD_CHUNK_BYTES = 1 << 20

#: What a line holds besides blanks to count as non-blank (the readers' blank set).
_BLANK = np.zeros(256, dtype=bool)
_BLANK[list(b" \t\x0b\x0c\n")] = True


def line_spans(data: bytes):
    """(L,) int64 start and end byte offsets of every line of ``data`` (without its newline)."""
    starts = line_starts(data)
    return starts, np.concatenate((starts[1:] - 1, [len(data)])).astype(np.int64)


def nonblank_line_spans(data: bytes, first_line: int = 1):
    """Byte spans of the lines of ``data`` that hold more than blanks (space, tab, VT, FF).

    Returns
    -------
    starts, ends : (k,) int64
        ``data[starts[i]:ends[i]]`` is the i-th non-blank line, without its newline.
    numbers : (k,) int64
        Their line numbers, ``first_line`` for the first line of ``data``.
    """
    b = np.frombuffer(data, dtype=np.uint8)
    starts, ends = line_spans(data)
    keep = any_in_spans(~_BLANK[b], starts, ends)
    return starts[keep], ends[keep], first_line + np.flatnonzero(keep).astype(np.int64)


def any_in_spans(mask: np.ndarray, starts, ends) -> np.ndarray:
    """(k,) bool: whether ``mask[starts[i]:ends[i]]`` has a True (one ``reduceat``: a cumulative
    count would allocate 8 bytes per input byte, hundreds of MB for a large deck)."""
    starts = np.asarray(starts, dtype=np.int64)
    ends = np.asarray(ends, dtype=np.int64)
    if starts.size == 0:
        return np.zeros(0, dtype=bool)
    ext = np.concatenate((mask, [False]))  # an index equal to the size is valid
    pairs = np.empty(2 * starts.size, dtype=np.int64)
    pairs[0::2] = starts
    pairs[1::2] = ends
    out = np.logical_or.reduceat(ext, pairs)[0::2]
    return out & (ends > starts)  # reduceat gives mask[start] for an empty span


def spans_text(b: np.ndarray, starts, ends) -> bytes:
    """The spans joined by newlines, as one ``bytes`` (gathered in chunks of lines, no
    per-line objects)."""
    n = len(starts)
    if n == 0:
        return b""
    lengths = (ends - starts) + 1  # each span and the byte after it, a newline
    out = np.empty(int(lengths.sum()), dtype=np.uint8)
    ext = np.concatenate((b, np.array([ord("\n")], dtype=np.uint8)))  # the last span may end the data
    at = 0
    for lo in range(0, n, PAD_CHUNK_LINES):  # over chunks of lines, not lines
        hi = min(lo + PAD_CHUNK_LINES, n)
        ln = lengths[lo:hi]
        first = np.concatenate(([0], np.cumsum(ln)[:-1]))
        idx = np.arange(int(ln.sum()), dtype=np.int64) + np.repeat(starts[lo:hi] - first, ln)
        np.take(ext, idx, out=out[at : at + idx.size])
        at += idx.size
    out[np.cumsum(lengths) - 1] = ord("\n")
    return out.tobytes()[:-1]


def padded_spans(b: np.ndarray, starts, ends, width: int) -> np.ndarray:
    """(k, width) uint8 matrix of the spans ``b[starts[i]:ends[i]]``, space-padded / truncated.

    Spans of one length that follow each other line by line (what fixed-format writers
    produce) are a strided view of the data; others are gathered in chunks of
    :data:`PAD_CHUNK_LINES`, so the index temporaries stay small and in cache instead of one
    gather over the whole file.
    """
    n = len(starts)
    lengths = ends - starts
    out = np.full((n, width), ord(" "), dtype=np.uint8)
    if n == 0 or b.size == 0:
        return out
    ell = int(lengths[0])
    if (lengths == ell).all() and (np.diff(starts) == ell + 1).all():
        w = min(ell, width)
        if w:
            out[:, :w] = np.lib.stride_tricks.as_strided(
                b[int(starts[0]) :], shape=(n, w), strides=(ell + 1, 1), writeable=False
            )
        return out
    ext = np.concatenate((b, np.array([ord(" ")], dtype=np.uint8)))  # index b.size: a space
    cols = np.arange(width, dtype=np.int64)
    chunk = max(PAD_CHUNK_LINES, PAD_CHUNK_BYTES // max(width, 1))
    for lo in range(0, n, chunk):  # over chunks of lines, not lines
        hi = min(lo + chunk, n)
        idx = starts[lo:hi, None] + cols[None, :]
        np.copyto(idx, b.size, where=cols[None, :] >= lengths[lo:hi, None])
        np.take(ext, idx, out=out[lo:hi])  # in place: no temporary, unlike ext[idx]
    return out


#: Bytes of a fixed-column field that :func:`fixed_field_values` converts directly: digits,
#: sign, point, exponent, blanks, and the letters of nan / inf / infinity.
_NUMBER_BYTES = np.zeros(256, dtype=bool)
_NUMBER_BYTES[list(b"0123456789+-.eE \t\x0b\x0cnaiftyNAIFTY")] = True


def fixed_field_values(matrix: np.ndarray, widths):
    """The fixed-width fields of padded lines as numbers, (L, len(widths)); blank fields 0.

    Each field is converted at once as a column of byte strings (one conversion per column,
    no text to join and tokenise first).  Returns None when a
    field is anything but one plain number; the caller then takes the token path
    (:func:`fixed_fields_text` + :func:`numbers_per_line`), which names the bad field.
    """
    out = np.empty((matrix.shape[0], len(widths)))
    col = 0
    for k, w in enumerate(widths):  # over the few fields of a card
        f = np.array(matrix[:, col : col + w], dtype=np.uint8, order="C", copy=True)
        col += w
        if not _NUMBER_BYTES[f].all():
            return None
        f[WHITESPACE_BYTES[f].all(axis=1), w - 1] = ord("0")  # a blank field is 0
        try:
            out[:, k] = f.view(f"S{w}").ravel().astype(np.float64)
        except ValueError:  # e.g. two numbers in one field
            return None
    return out


def fixed_fields_text(matrix: np.ndarray, widths, blank: bytes = b"0") -> bytes:
    """Re-join fixed-width fields with separating spaces; blank fields become ``blank``.

    Parameters
    ----------
    matrix : (L, W) uint8
        Padded lines (:func:`padded_spans`), W >= sum(widths).
    widths : sequence of int
        Field widths from column 0.
    blank : bytes
        One-byte replacement for an all-blank field (written in its last column).

    Returns
    -------
    bytes
        ``L`` lines of ``len(widths)`` whitespace-separated tokens each (fields that run
        together in the file, such as ``-1.5-2.5``, are separated).
    """
    pieces = []
    col = 0
    for w in widths:
        f = matrix[:, col : col + w].copy()
        empty = np.all(WHITESPACE_BYTES[f] | (f == 0), axis=1)
        f[empty, w - 1] = blank[0]
        pieces.append(f)
        pieces.append(np.full((matrix.shape[0], 1), ord(" "), dtype=np.uint8))
        col += w
    pieces[-1] = np.full((matrix.shape[0], 1), ord("\n"), dtype=np.uint8)
    out = np.concatenate(pieces, axis=1)
    return out.tobytes()[:-1]
