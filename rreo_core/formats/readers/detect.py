"""What a file holds, from its first bytes: the format detected from the content, the
extension only a hint.

A mesh or CAD file is often misnamed (an OBJ saved as ``.stl``, a Nastran deck shipped as
``.inp``, a STEP file as ``.txt``).  Read by its extension it gives a misleading error
("truncated binary STL, 892744247 triangles"); read by its content it just works, and the
mismatch is said.  Detection is conservative: content overrides the extension only when its
signature is unambiguous; a file whose first bytes match no signature (or match several FE
formats, e.g. a bare ``*NODE`` block) is read as its extension says.
"""

from __future__ import annotations

import os
import re

import numpy as np

#: Bytes of a file's start that :func:`detect_format` looks at.
HEAD_BYTES = 65536

#: Format name -> what it is called in messages.
FORMAT_NAMES = {
    "obj": "Wavefront OBJ",
    "off": "OFF",
    "stl": "STL",
    "ply": "PLY",
    "abaqus": "Abaqus input",
    "nastran": "Nastran bulk data",
    "lsdyna": "LS-DYNA keyword",
    "step": "STEP",
    "iges": "IGES",
    "brep": "OpenCASCADE BREP",
}

#: Formats read as B-rep by :mod:`rreo_core.cad`, and the extension each should have.
CAD_FORMATS = {"step": ".step", "iges": ".iges", "brep": ".brep"}

_OFF = re.compile(rb"\A\s*(?:#[^\n]*\n\s*)*(?:ST)?C?N?4?n?OFF(?:\s|\Z)")
_STL_ASCII = re.compile(rb"\A\s*solid\b[^\n]*\n\s*(?:facet|endsolid)\b", re.I)
_OBJ_V = re.compile(rb"(?m)^[ \t]*v[ \t]+[-+.0-9]")
_ABAQUS = re.compile(rb"(?mi)^\*(?:heading\b|element\s*,\s*type\s*=|part\s*,\s*name\s*=|instance\s*,)")
_LSDYNA = re.compile(rb"(?mi)^\*(?:keyword\b|element_shell\b|part\s*$|end\s*$)")
_NASTRAN = re.compile(rb"(?mi)^(?:begin\s+bulk\b|grid[ *,]|cquad4[ *,]|ctria3[ *,]|cquad8[ *,]|ctria6[ *,]|sol\s+\d)")


UTF8_BOM = b"\xef\xbb\xbf"
#: First bytes of what no mesh reader reads, and what to do instead.
_WRAPPED = (
    (b"\x1f\x8b", "the file is gzip-compressed: decompress it first (gunzip)"),
    (b"PK\x03\x04", "the file is a ZIP archive: extract the mesh from it first"),
    (b"BZh", "the file is bzip2-compressed: decompress it first (bunzip2)"),
    (b"\xfd7zXZ\x00", "the file is xz-compressed: decompress it first (unxz)"),
    (b"\xff\xfe", "the file is UTF-16 text: save it as UTF-8 or ASCII"),
    (b"\xfe\xff", "the file is UTF-16 text: save it as UTF-8 or ASCII"),
)


def encoding_problem(head: bytes, size: int | None = None):
    """Why a file's bytes are no mesh format at all (compressed, an archive, UTF-16), or None.
    A binary STL, whose 80-byte header may start with anything, is recognised by its size first."""
    if _binary_stl(head, len(head) if size is None else int(size)):
        return None
    for magic, why in _WRAPPED:
        if head.startswith(magic):
            return why
    return None


def _binary_stl(head: bytes, size: int) -> bool:
    """The size is exactly what the triangle count of an 84-byte header says."""
    if size < 84 + 50 or len(head) < 84:
        return False
    n = int(np.frombuffer(head, dtype="<u4", count=1, offset=80)[0])
    return size == 84 + 50 * n


def _iges(head: bytes) -> bool:
    """IGES: 80-column records, the first in the Start ('S') or a Flag ('F', compressed) section."""
    first = head.split(b"\n", 1)[0].rstrip(b"\r")
    return len(first) == 80 and first[72:73] in (b"S", b"F") and first[73:80].strip().isdigit()


def detect_format(head: bytes, size: int | None = None):
    """The format of a file from its first bytes, or None when no signature is unambiguous.

    Parameters
    ----------
    head : bytes
        The file's first bytes (:data:`HEAD_BYTES` are enough).
    size : int, optional
        The file's size in bytes (binary STL is recognised by it); default ``len(head)``.

    Returns
    -------
    str or None
        A key of :data:`FORMAT_NAMES`.

    Examples
    --------
    >>> detect_format(b"v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nf 1 2 3\\n")
    'obj'
    >>> detect_format(b"ISO-10303-21;\\nHEADER;\\n")
    'step'
    >>> detect_format(b"*NODE\\n1, 0, 0, 0\\n") is None  # Abaqus and LS-DYNA both start so
    True
    """
    size = len(head) if size is None else int(size)
    text = head[len(UTF8_BOM):] if head.startswith(UTF8_BOM) else head
    start = text.lstrip()[:32]
    if re.match(rb"ply\r?\n", text):
        return "ply"
    if start.upper().startswith(b"ISO-10303-21"):
        return "step"
    if start.startswith((b"DBRep_DrawableShape", b"CASCADE Topology")):
        return "brep"
    if _iges(text):
        return "iges"
    if _binary_stl(head, size):
        return "stl"
    if _STL_ASCII.match(text):
        return "stl"
    if _OFF.match(text):
        return "off"
    if b"\0" in text[:4096]:
        return None  # binary, and no binary signature above
    if _OBJ_V.search(text):
        return "obj"  # vertex lines: the faces of a large OBJ come after its first 64 KB
    fe = [name for name, rx in (("abaqus", _ABAQUS), ("lsdyna", _LSDYNA), ("nastran", _NASTRAN)) if rx.search(text)]
    return fe[0] if len(fe) == 1 else None


def choose_format(name: str, head: bytes, size: int, hinted: str | None):
    """The format to read a file as, and a sentence when its content contradicts its extension.

    Parameters
    ----------
    name : str
        The file's name, for the sentence.
    head, size
        As :func:`detect_format`.
    hinted : str or None
        The format its extension says (None: an unknown extension).

    Returns
    -------
    fmt : str or None
        The detected format where the content is unambiguous, else ``hinted``.
    note : str or None
        E.g. "part.stl holds Wavefront OBJ text, not STL as its extension says: read as OBJ".
    """
    found = detect_format(head, size)
    if found is None or found == hinted:
        return hinted, None
    ext = os.path.splitext(name)[1] or "(none)"
    said = f", not {FORMAT_NAMES[hinted]} as its extension {ext} says" if hinted else f" (unknown extension {ext})"
    return found, f"{name} holds a {FORMAT_NAMES[found]} file{said}: read as {FORMAT_NAMES[found]}"


def sniff_file(path, hinted: str | None):
    """:func:`choose_format` of a file on disk (reads its first :data:`HEAD_BYTES` bytes only).

    Returns ``(hinted, None)`` for anything that cannot be opened as a regular file: the
    reader then reports the problem in its own words.
    """
    path = os.fspath(path)
    try:
        if not os.path.isfile(path):
            return hinted, None
        with open(path, "rb") as fh:
            head = fh.read(HEAD_BYTES)
        size = os.path.getsize(path)
    except OSError:
        return hinted, None
    return choose_format(os.path.basename(path) or path, head, size, hinted)
