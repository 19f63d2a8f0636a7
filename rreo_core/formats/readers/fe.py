"""Readers of finite-element decks: Abaqus ``.inp``, Nastran bulk data, LS-DYNA keyword.

Only what describes a shell surface is read (nodes and shell / membrane / plane
elements); every other keyword or card is skipped.  Node ids are arbitrary integers,
mapped to 0..n-1 in file order.  Work is vectorised per keyword block: the Python-level
loops run over keywords, element types, coordinate systems and chunks of lines, never
over nodes or elements.  Data lines are byte spans of the file (no per-line objects);
fixed-column fields are converted a column at a time, free-field Nastran lines split at
their commas all at once.
"""

from __future__ import annotations

import logging
import re

import numpy as np

from ._common import (
    Source,
    as_indices,
    check_finite,
    WHITESPACE_BYTES,
    collapse_degenerate_quads,
    any_in_spans,
    fixed_field_values,
    fixed_fields_text,
    nonblank_line_spans,
    normalise_newlines,
    numbers_per_line,
    padded_spans,
    spans_text,
)

log = logging.getLogger(__name__)


def _abaqus_data(block: bytes, first_line: int):
    """The non-blank lines of a keyword's data block with commas as blanks, and their line numbers."""
    starts, ends, numbers = nonblank_line_spans(block, first_line)
    text = spans_text(np.frombuffer(block, dtype=np.uint8), starts, ends).replace(b",", b" ")
    return text, numbers


def _row_starts(counts):
    return np.concatenate(([0], np.cumsum(counts)[:-1])).astype(np.int64)


def _take_padded(values, starts, counts, first, width, fill=0.0):
    """(m, width) matrix of ``values[starts + first + j]`` for j < counts - first, else ``fill``."""
    j = np.arange(width)
    have = j[None, :] < (counts - first)[:, None]
    idx = np.where(have, starts[:, None] + first + j[None, :], 0)
    out = values[idx] if values.size else np.zeros(idx.shape)
    return np.where(have, out, fill)


def _assemble(src, parts):
    """Join per-scope (ids, xyz, lines, tris_ids, quads_ids, tri_lines, quad_lines) into arrays."""
    verts, tris, quads = [], [], []
    offset = 0
    for p in parts:
        ids, xyz = p["ids"], p["xyz"]
        for key, out in (("tris", tris), ("quads", quads)):
            refs = p[key]
            if len(refs):
                lines = p[key + "_lines"]
                loc = _map(src, ids, refs, lines)
                out.append(loc + offset)
        verts.append(xyz)
        offset += len(ids)
    if not verts or offset == 0:
        raise src.error("no nodes found")
    xyz = np.concatenate(verts)
    t = np.concatenate(tris) if tris else np.zeros((0, 3), dtype=np.int64)
    q = np.concatenate(quads) if quads else np.zeros((0, 4), dtype=np.int64)
    if len(t) + len(q) == 0:
        raise src.error("no shell elements (3- or 4-node surface elements) found")
    t, q = collapse_degenerate_quads(q, t)
    return xyz, t, q


def _map(src, ids, refs, lines):
    from ._common import map_ids

    return map_ids(src, ids, refs, lambda e: int(lines[e]), "node")


# ============================================================================ Abaqus
#: Abaqus element types read as surface elements: name -> (corner count, node count).
ABAQUS_TYPES = {}
for _n, _c, _k in [
    ("S3", 3, 3), ("S3R", 3, 3), ("S3RS", 3, 3), ("STRI3", 3, 3), ("STRI65", 3, 6),
    ("CPS3", 3, 3), ("CPE3", 3, 3), ("CPE3H", 3, 3), ("CPS6", 3, 6), ("CPS6M", 3, 6),
    ("CPE6", 3, 6), ("CPE6M", 3, 6), ("CPE6H", 3, 6), ("M3D3", 3, 3), ("M3D6", 3, 6),
    ("SFM3D3", 3, 3), ("SFM3D6", 3, 6), ("R3D3", 3, 3), ("DS3", 3, 3), ("DS6", 3, 6),
    ("S4", 4, 4), ("S4R", 4, 4), ("S4R5", 4, 4), ("S4RS", 4, 4), ("S4RSW", 4, 4),
    ("S8R", 4, 8), ("S8R5", 4, 8), ("S9R5", 4, 9), ("CPS4", 4, 4), ("CPS4R", 4, 4),
    ("CPS4I", 4, 4), ("CPE4", 4, 4), ("CPE4R", 4, 4), ("CPE4I", 4, 4), ("CPE4H", 4, 4),
    ("CPE4RH", 4, 4), ("CPS8", 4, 8), ("CPS8R", 4, 8), ("CPE8", 4, 8), ("CPE8R", 4, 8),
    ("M3D4", 4, 4), ("M3D4R", 4, 4), ("M3D8", 4, 8), ("M3D8R", 4, 8), ("M3D9", 4, 9),
    ("M3D9R", 4, 9), ("SFM3D4", 4, 4), ("SFM3D4R", 4, 4), ("SFM3D8", 4, 8),
    ("SFM3D8R", 4, 8), ("R3D4", 4, 4), ("DS4", 4, 4), ("DS8", 4, 8),
]:  # fmt: skip
    ABAQUS_TYPES[_n] = (_c, _k)

_ABQ_KEYWORD = rb"(?m)^[ \t]*\*(?!\*)([^\n]*)"
_ABQ_GENERATORS = {"NGEN", "NFILL", "NCOPY", "ELGEN", "ELCOPY", "NMAP"}


def _keyword_params(text: str):
    parts = [p.strip() for p in text.split(",")]
    name = parts[0].upper()
    params = {}
    for p in parts[1:]:
        if p:
            k, _, v = p.partition("=")
            params[k.strip().upper()] = v.strip()
    return name, params


def _rotation(axis, angle_deg):
    """(3, 3) rotation matrix about unit ``axis`` by ``angle_deg`` (Rodrigues)."""
    c, s = _cos_sin_deg(np.array([angle_deg]))
    c, s = float(c[0]), float(s[0])
    x, y, z = axis
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return c * np.eye(3) + s * k + (1 - c) * np.outer(axis, axis)


def read_abaqus(src: Source):
    """Read nodes and shell elements of an Abaqus input file (see ``ABAQUS_TYPES``)."""
    data = normalise_newlines(src.data)
    data = re.sub(rb"(?m)^[ \t]*\*\*[^\n]*", b"", data)  # comment lines, newline kept
    kws = list(re.finditer(_ABQ_KEYWORD, data))
    if not kws:
        raise src.error("no Abaqus keywords (*NODE, *ELEMENT) found")
    nl = np.flatnonzero(np.frombuffer(data, dtype=np.uint8) == 10)
    scopes = {}  # scope -> {"nodes": [...], "elems": [...]}
    order = []
    instances = []
    part = None
    instance = None
    skipped = {}

    def scope(key):
        if key not in scopes:
            scopes[key] = {"nodes": [], "tris": [], "quads": []}
            order.append(key)
        return scopes[key]

    for i, m in enumerate(kws):
        name, params = _keyword_params(m.group(1).decode("latin-1"))
        kw_line = int(np.searchsorted(nl, m.start())) + 1
        end = kws[i + 1].start() if i + 1 < len(kws) else len(data)
        block = data[m.end() + 1 : end] if m.end() < len(data) else b""
        current = ("instance", instance) if instance is not None else ("part", part) if part is not None else ("top", "")
        if name == "PART":
            part = params.get("NAME", f"part{i}").upper()
        elif name == "END PART":
            part = None
        elif name == "INSTANCE":
            instance = params.get("NAME", f"instance{i}").upper()
            tr = _instance_transform(src, block, kw_line + 1)
            instances.append((instance, params.get("PART", "").upper(), tr, kw_line))
        elif name == "END INSTANCE":
            instance = None
        elif name == "NODE":
            system = params.get("SYSTEM", "R").upper()
            if system != "R":
                raise src.error(f"*NODE, SYSTEM={system} is not supported: use rectangular coordinates", kw_line)
            scope(current)["nodes"].append(_abaqus_nodes(src, block, kw_line + 1))
        elif name == "ELEMENT":
            etype = params.get("TYPE", "").upper()
            if etype not in ABAQUS_TYPES:
                skipped[etype or "(no TYPE)"] = skipped.get(etype, 0) + 1
                continue
            corners, n_nodes = ABAQUS_TYPES[etype]
            refs, lines = _abaqus_elements(src, block, kw_line + 1, n_nodes, etype)
            scope(current)["tris" if corners == 3 else "quads"].append((refs[:, :corners], lines))
        elif name in _ABQ_GENERATORS or name == "INCLUDE":
            log.warning("%s line %d: *%s is not supported and was ignored", src.name, kw_line, name)
    if skipped:
        log.info("%s: element types ignored (not surfaces): %s", src.name, ", ".join(sorted(skipped)))
    parts = []
    if instances:
        for inst, part_name, (shift, rot), line in instances:
            sc = [scopes.get(("part", part_name)), scopes.get(("instance", inst))]
            if sc[0] is None and part_name:
                raise src.error(f"*INSTANCE {inst} refers to part {part_name!r}, which is not defined", line)
            p = _scope_arrays([s for s in sc if s is not None])
            p["xyz"] = (p["xyz"] + shift) if rot is None else _rotate(p["xyz"] + shift, *rot)
            parts.append(p)
        for key in order:
            if key[0] == "top":
                parts.insert(0, _scope_arrays([scopes[key]]))
    else:
        parts = [_scope_arrays([scopes[k]]) for k in order]
    return _assemble(src, parts)


def _rotate(xyz, a, b, angle):
    axis = b - a
    n = np.linalg.norm(axis)
    if n == 0 or angle == 0:
        return xyz
    return (xyz - a) @ _rotation(axis / n, angle).T + a


def _instance_transform(src, block, first_line):
    spans, ends, numbers = nonblank_line_spans(block, first_line)
    shift, rot = np.zeros(3), None
    if len(spans):
        b = np.frombuffer(block, dtype=np.uint8)
        text = spans_text(b, spans[:2], ends[:2]).replace(b",", b" ")
        vals, counts = numbers_per_line(src, text, numbers, "number")
        starts = _row_starts(counts)
        if counts[0] >= 3:
            shift = vals[:3]
        if len(spans) > 1:
            if counts[1] < 7:
                raise src.error("instance rotation needs 7 values: point a, point b, angle", numbers[1])
            r = vals[starts[1] : starts[1] + 7]
            rot = (r[:3], r[3:6], float(r[6]))
    return shift, rot


def _scope_arrays(scs):
    ids = [n[0] for s in scs for n in s["nodes"]]
    xyz = [n[1] for s in scs for n in s["nodes"]]
    out = {
        "ids": np.concatenate(ids) if ids else np.zeros(0, dtype=np.int64),
        "xyz": np.concatenate(xyz) if xyz else np.zeros((0, 3)),
    }
    for key, w in (("tris", 3), ("quads", 4)):
        blocks = [e for s in scs for e in s[key]]
        out[key] = np.concatenate([b[0] for b in blocks]) if blocks else np.zeros((0, w), dtype=np.int64)
        out[key + "_lines"] = np.concatenate([b[1] for b in blocks]) if blocks else np.zeros(0, dtype=np.int64)
    return out


def _abaqus_nodes(src, block, first_line):
    """(ids (n,), xyz (n, 3)) of a *NODE block; missing coordinates are 0."""
    text, numbers = _abaqus_data(block, first_line)
    if not len(numbers):
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3))
    vals, counts = numbers_per_line(src, text, numbers, "node number")
    starts = _row_starts(counts)
    if (counts < 2).any():
        i = int(np.flatnonzero(counts < 2)[0])
        raise src.error("a *NODE line needs 'id, x[, y[, z]]'", numbers[i])
    ids = as_indices(src, vals[starts], "node id", lambda i: int(numbers[i]))
    xyz = _take_padded(vals, starts, counts, 1, 3)
    check_finite(src, xyz, lambda i: int(numbers[i]))
    return ids, xyz


def _abaqus_elements(src, block, first_line, n_nodes, etype):
    """(node ids (m, n_nodes), line of each element) of an *ELEMENT block."""
    text, numbers = _abaqus_data(block, first_line)
    if not len(numbers):
        return np.zeros((0, n_nodes), dtype=np.int64), np.zeros(0, dtype=np.int64)
    vals, counts = numbers_per_line(src, text, numbers, "node number")
    per = n_nodes + 1
    if vals.size % per:
        # locate the first line where the element data stops lining up
        ends = np.cumsum(counts)
        bad = np.flatnonzero((ends % per != 0) & (counts % per == 0))
        line = int(numbers[bad[0]]) if bad.size else int(numbers[-1])
        raise src.error(
            f"{etype} elements need an id and {n_nodes} nodes each; {vals.size} numbers in this "
            f"*ELEMENT block are not a multiple of {per}",
            line,
        )
    line_of_value = np.repeat(numbers, counts)
    table = as_indices(src, vals.reshape(-1, per), "node number", lambda p: int(line_of_value[p]))
    return table[:, 1:], line_of_value[::per]


# ============================================================================ LS-DYNA
_DYNA_KEYWORD = rb"(?m)^\*([^\n]*)"


def read_lsdyna(src: Source):
    """Read ``*NODE`` and ``*ELEMENT_SHELL[_option]`` of an LS-DYNA keyword file."""
    data = normalise_newlines(src.data)
    data = re.sub(rb"(?m)^\$[^\n]*", b"", data)
    kws = list(re.finditer(_DYNA_KEYWORD, data))
    if not kws:
        raise src.error("no LS-DYNA keywords (*NODE, *ELEMENT_SHELL) found")
    nl = np.flatnonzero(np.frombuffer(data, dtype=np.uint8) == 10)
    nodes, tris, quads = [], [], []
    for i, m in enumerate(kws):
        words = m.group(1).decode("latin-1").split()
        if not words:
            continue
        name = words[0].upper()
        suffix = words[1] if len(words) > 1 else ""
        kw_line = int(np.searchsorted(nl, m.start())) + 1
        end = kws[i + 1].start() if i + 1 < len(kws) else len(data)
        block = data[m.end() + 1 : end] if m.end() < len(data) else b""
        if name == "END":
            break
        if name.startswith("INCLUDE"):
            log.warning("%s line %d: *%s ignored: the included file is not read", src.name, kw_line, name)
            continue
        if name == "KEYWORD" and re.search(r"LONG\s*=\s*[YS]", m.group(1).decode("latin-1"), re.I):
            raise src.error("long-format keyword files (LONG=Y) are not supported: write standard format", kw_line)
        if name in ("NODE", "ELEMENT_SHELL") or name.startswith("ELEMENT_SHELL_"):
            if name.endswith("+") or suffix == "+":
                raise src.error(f"*{name} in long format (+) is not supported: write standard format", kw_line)
            wide = name.endswith("%") or suffix == "%"
            name = name.rstrip("%+-")
        if name == "NODE":
            nodes.append(_dyna_nodes(src, block, kw_line + 1, wide))
        elif name == "ELEMENT_SHELL" or name.startswith("ELEMENT_SHELL_"):
            opts = set(name.split("_")[2:])
            if opts & {"COMPOSITE", "LONG"} or not opts <= {"THICKNESS", "BETA", "MCID", "OFFSET", "DOF", "TITLE"}:
                log.warning("%s line %d: *%s is not supported and was ignored", src.name, kw_line, name)
                continue
            extra = int(bool(opts & {"THICKNESS", "BETA", "MCID"})) + int("OFFSET" in opts) + int("DOF" in opts)
            t, q = _dyna_shells(src, block, kw_line + 1, extra, wide)
            tris.append(t)
            quads.append(q)
    if not nodes:
        raise src.error("no *NODE block found")
    ids = np.concatenate([n[0] for n in nodes])
    xyz = np.concatenate([n[1] for n in nodes])
    part = {"ids": ids, "xyz": xyz}
    for key, blocks, w in (("tris", tris, 3), ("quads", quads, 4)):
        part[key] = np.concatenate([b[0] for b in blocks]) if blocks else np.zeros((0, w), dtype=np.int64)
        part[key + "_lines"] = np.concatenate([b[1] for b in blocks]) if blocks else np.zeros(0, dtype=np.int64)
    return _assemble(src, [part])


def _dyna_table(src, b, starts, ends, numbers, widths, what):
    """Numbers of LS-DYNA card lines (the spans ``b[starts:ends]``): fixed columns, or comma
    free format per line.

    Returns (m, len(widths)) float; blank or missing fields are 0.
    """
    out = np.zeros((len(starts), len(widths)))
    if len(starts) == 0:
        return out
    free = any_in_spans(b == ord(","), starts, ends)
    fixed = ~free
    if fixed.any():
        mat = padded_spans(b, starts[fixed], ends[fixed], sum(widths))
        vals = fixed_field_values(mat, widths)
        if vals is None:  # not all plain numbers: the token path finds and names the bad one
            vals, counts = numbers_per_line(src, fixed_fields_text(mat, widths), numbers[fixed], what)
            if (counts != len(widths)).any():
                i = int(np.flatnonzero(counts != len(widths))[0])
                raise src.error(f"cannot split the fixed-column fields (a {what} has a space inside?)",
                                numbers[fixed][i])
            vals = vals.reshape(-1, len(widths))
        out[fixed] = vals
    if free.any():
        text = spans_text(b, starts[free], ends[free])
        text = re.sub(rb"(?m)(^|,)[ \t]*(?=,|$)", rb"\g<1>0", text).replace(b",", b" ")
        vals, counts = numbers_per_line(src, text, numbers[free], what)
        out[free] = _take_padded(vals, _row_starts(counts), counts, 0, len(widths))
    return out


def _dyna_nodes(src, block, first_line, wide):
    starts, ends, numbers = nonblank_line_spans(block, first_line)
    b = np.frombuffer(block, dtype=np.uint8)
    widths = [10 if wide else 8, 16, 16, 16]
    table = _dyna_table(src, b, starts, ends, numbers, widths, "number in a *NODE line")
    ids = as_indices(src, table[:, 0], "node id", lambda i: int(numbers[i]))
    xyz = table[:, 1:4]
    check_finite(src, xyz, lambda i: int(numbers[i]))
    return ids, xyz


def _dyna_shells(src, block, first_line, extra, wide):
    starts, ends, numbers = nonblank_line_spans(block, first_line)
    per = 1 + extra
    if len(starts) % per:
        raise src.error(
            f"*ELEMENT_SHELL with this option needs {per} lines per element; the block has {len(starts)}",
            int(numbers[-1]),
        )
    starts, ends, numbers = starts[::per], ends[::per], numbers[::per]
    b = np.frombuffer(block, dtype=np.uint8)
    table = _dyna_table(src, b, starts, ends, numbers, [10 if wide else 8] * 10, "number in an *ELEMENT_SHELL line")
    refs = as_indices(src, table[:, 2:6], "node id", lambda p: int(numbers[p // 4]))
    refs[:, 3] = np.where(refs[:, 3] == 0, refs[:, 2], refs[:, 3])  # n4 = 0: a triangle
    tri = refs[:, 2] == refs[:, 3]
    return (refs[tri, :3], numbers[tri]), (refs[~tri], numbers[~tri])


# ============================================================================ Nastran
_NAS_ELEMENTS = {  # card -> (corner count, first grid field)
    "CTRIA3": 3, "CTRIAR": 3, "CTRIA6": 3, "CQUAD4": 4, "CQUADR": 4, "CQUAD8": 4, "CSHEAR": 4,
}  # fmt: skip
#: Nastran real without 'E' (``1.-3``, ``.5+2``) or with Fortran 'D' (``1.0D3``).
_NAS_REAL = re.compile(rb"^([+-]?(?:\d+\.?\d*|\.\d+))(?:[eEdD]([+-]?\d+)|([+-]\d+))$")


def _cos_sin_deg(deg):
    """cos and sin of angles in degrees, exact at multiples of 90 degrees.

    Parameters
    ----------
    deg : (n,) float

    Returns
    -------
    (n,) float, (n,) float
    """
    deg = np.asarray(deg, dtype=np.float64)
    quarter = np.round(deg / 90.0)
    r = np.deg2rad(deg - 90.0 * quarter)
    c0, s0 = np.cos(r), np.sin(r)
    q = np.mod(quarter, 4)
    c = np.select([q == 0, q == 1, q == 2], [c0, -s0, -c0], s0)
    s = np.select([q == 0, q == 1, q == 2], [s0, c0, -s0], -c0)
    return c, s


def _local_to_cartesian(kind, p):
    """Local (x, y, z) / (r, theta, z) / (r, theta, phi) coordinates to local cartesian."""
    if kind == "R":
        return p
    if kind == "C":
        c, s = _cos_sin_deg(p[:, 1])
        return np.column_stack([p[:, 0] * c, p[:, 0] * s, p[:, 2]])
    ct, st = _cos_sin_deg(p[:, 1])
    cp, sp = _cos_sin_deg(p[:, 2])
    return np.column_stack([p[:, 0] * st * cp, p[:, 0] * st * sp, p[:, 0] * ct])


class _CoordSystems:
    """Nastran CORD2R/C/S systems resolved to the basic system through their RID chains."""

    def __init__(self, src, cards):
        self.src = src
        self.cards = cards  # cid -> (kind, rid, A, B, C, line)
        self.done = {0: ("R", np.zeros(3), np.eye(3))}

    def resolve(self, cid, line=None, chain=()):
        if cid in self.done:
            return self.done[cid]
        if cid not in self.cards:
            raise self.src.error(f"coordinate system {cid} is not defined (only CORD2R/C/S are read)", line)
        if cid in chain:
            raise self.src.error(f"coordinate systems refer to each other in a loop: {list(chain) + [cid]}", line)
        kind, rid, a, b, c, cline = self.cards[cid]
        abc = self.to_basic(np.array([a, b, c]), rid, cline, chain + (cid,))
        ez = abc[1] - abc[0]
        ey = np.cross(ez, abc[2] - abc[0])
        if np.linalg.norm(ez) == 0 or np.linalg.norm(ey) == 0:
            raise self.src.error(f"coordinate system {cid}: points A, B, C are collinear or equal", cline)
        ez = ez / np.linalg.norm(ez)
        ey = ey / np.linalg.norm(ey)
        ex = np.cross(ey, ez)
        self.done[cid] = (kind, abc[0], np.column_stack([ex, ey, ez]))
        return self.done[cid]

    def to_basic(self, p, cid, line=None, chain=()):
        """(n, 3) coordinates given in system ``cid`` -> basic rectangular coordinates."""
        kind, origin, axes = self.resolve(cid, line, chain)
        return origin + _local_to_cartesian(kind, p) @ axes.T


def _nas_lines(src, data):
    """Bulk-data lines -> (names (L,), is_start (L,), fields (L, 8) S16, n_fields (L,), line_no (L,))."""
    start = re.search(rb"(?mi)^[ \t]*BEGIN[ \t]+(BULK|SUPER)[^\n]*(\n|$)", data)
    first = start.end() if start else 0
    stop = re.search(rb"(?mi)^[ \t]*ENDDATA", data[first:])
    body = data[first : first + stop.start()] if stop else data[first:]
    first_line = data.count(b"\n", 0, first) + 1
    body = re.sub(rb"(?m)^[ \t]*\$[^\n]*", b"", body).expandtabs(8)
    starts, ends, numbers = nonblank_line_spans(body, first_line)
    if not len(starts):
        raise src.error("no Nastran bulk data found")
    b = np.frombuffer(body, dtype=np.uint8)
    free = any_in_spans(b == ord(","), starts, np.minimum(ends, starts + 80))
    f0 = padded_spans(b, starts, ends, 8)  # the name field of every line
    large = (f0 == ord("*")).any(axis=1)
    fields = np.zeros((len(starts), 8), dtype="S16")
    nf = np.where(large, 4, 8)
    fx = np.flatnonzero(~free)
    mat = padded_spans(b, starts[fx], ends[fx], 80)  # fixed-field lines: columns 9-72
    lg = large[fx]
    fields[fx[~lg]] = np.ascontiguousarray(mat[~lg, 8:72]).view("S8").reshape(-1, 8)
    fields[fx[lg], :4] = np.ascontiguousarray(mat[lg, 8:72]).view("S16").reshape(-1, 4)
    del mat
    first_field = np.ascontiguousarray(f0).view("S8").ravel()
    if free.any():
        fi = np.flatnonzero(free)
        split = _free_fields(b, starts[fi], ends[fi])  # (k, 9) S16: the name, 8 fields
        first_field[fi] = split[:, 0]  # its first 8 bytes
        lg = (split[:, 0:1].view(np.uint8).reshape(len(fi), 16) == ord("*")).any(axis=1)
        nf[fi] = np.where(lg, 4, 8)
        fields[fi[~lg]] = split[~lg, 1:9]
        fields[fi[lg], :4] = split[lg, 1:5]
    c0 = f0[:, 0]
    head = np.char.strip(first_field)
    cont = (c0 == ord("+")) | (c0 == ord("*")) | (c0 == ord(",")) | (head == b"")
    if cont[0]:
        raise src.error("continuation line without a card before it", numbers[0])
    names = np.char.upper(np.char.rstrip(head, b"*"))
    return names, ~cont, fields, nf, numbers


#: Fields kept of a free-field line: the card name and eight data fields.
_FREE_FIELDS = 9
#: Lines per chunk of :func:`_free_fields`: its per-byte index arrays grow with the chunk,
#: and one pass over all lines of a 10^6-element deck would need gigabytes of them.
FREE_CHUNK_LINES = 16384


def _free_fields(b, starts, ends):
    """Comma-separated fields of free-field lines, each stripped and cut to 16 bytes.

    Text from a ``$`` on is a comment.  Works on all the lines' bytes at once: a byte's
    field is the number of commas before it in its line; each field keeps the bytes from
    its first to its last non-blank one.

    Returns
    -------
    (k, 9) S16
        Field 0 is the card name, fields 1-8 its data fields (``b""`` where absent).
    """
    k = len(starts)
    out = np.zeros((k, _FREE_FIELDS, 16), dtype=np.uint8)
    for lo in range(0, k, FREE_CHUNK_LINES):  # over chunks of lines: per-byte temporaries stay small
        hi = min(lo + FREE_CHUNK_LINES, k)
        _free_fields_into(out[lo:hi], b, starts[lo:hi], ends[lo:hi])
    return out.view("S16").reshape(k, _FREE_FIELDS)


def _free_fields_into(out, b, starts, ends):
    """:func:`_free_fields` of one chunk of lines into ``out`` ((k, 9, 16) uint8, zeros)."""
    k = len(starts)
    lengths = ends - starts
    total = int(lengths.sum())
    if total == 0:
        return
    row = np.repeat(np.arange(k, dtype=np.int64), lengths)
    row_first = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    rf = row_first[row]  # index of the first byte of each byte's line
    pos = np.arange(total, dtype=np.int64) - rf  # position in the line
    byte = b[starts[row] + pos]

    def before_in_line(mask):  # how many bytes of ``mask`` precede each byte in its line
        c = np.cumsum(mask, dtype=np.int64) - mask
        return c - c[rf]

    keep = (before_in_line(byte == ord("$")) == 0) & (byte != ord("$"))
    field = before_in_line(byte == ord(","))
    keep &= (byte != ord(",")) & (field < _FREE_FIELDS)
    solid = keep & ~WHITESPACE_BYTES[byte]
    group = row * _FREE_FIELDS + np.minimum(field, _FREE_FIELDS - 1)  # (later fields are not kept)
    g_solid = group[solid]  # non-decreasing: bytes in line order, fields in order
    p_solid = pos[solid]
    first = np.full(k * _FREE_FIELDS, -1, dtype=np.int64)
    last = np.full(k * _FREE_FIELDS, -2, dtype=np.int64)
    if g_solid.size:  # the first and last non-blank byte of each field
        change = np.flatnonzero(g_solid[1:] != g_solid[:-1])
        heads = np.concatenate(([0], change + 1))
        tails = np.concatenate((change, [g_solid.size - 1]))
        first[g_solid[heads]] = p_solid[heads]
        last[g_solid[tails]] = p_solid[tails]
    off = pos - first[group]
    inside = keep & (off >= 0) & (pos <= last[group]) & (off < 16)
    out.reshape(-1, 16)[group[inside], off[inside]] = byte[inside]


def _nas_int(src, arr, lines, what, default=0):
    s = np.char.strip(arr)
    s = np.where(s == b"", str(default).encode(), s)
    try:
        return s.astype(np.int64)
    except (ValueError, OverflowError):
        for i, v in enumerate(s):  # error path only: find the bad field
            if not re.fullmatch(rb"[+-]?\d{1,15}", v):
                raise src.error(f"expected an integer {what}, found {v.decode('latin-1')!r}", lines[i]) from None
        raise src.error(f"bad integer {what}") from None


def _nas_real(src, arr, lines, what):
    """Nastran reals, including legacy forms ``1.-3``, ``.5+2``, ``20.0 E+7``, ``1.0D3``."""
    s = np.char.replace(np.char.strip(arr), b" ", b"")
    s = np.where(s == b"", b"0", s)
    try:
        with np.errstate(all="ignore"):
            return s.astype(np.float64)
    except (ValueError, OverflowError):
        pass
    uniq, inv = np.unique(s, return_inverse=True)
    out = np.empty(len(uniq))
    for j, v in enumerate(uniq):  # distinct strings only (legacy forms and the error path)
        m = _NAS_REAL.match(v)
        try:
            out[j] = float(m.group(1) + b"e" + (m.group(2) or m.group(3))) if m else float(v)
        except ValueError:
            i = int(np.flatnonzero(inv.ravel() == j)[0])
            raise src.error(f"expected a real {what}, found {v.decode('latin-1')!r}", lines[i]) from None
    return out[inv.ravel()].reshape(s.shape)


def read_nastran(src: Source):
    """Read GRID and shell elements of Nastran bulk data, converting GRID CP coordinates."""
    data = normalise_newlines(src.data)
    names, is_start, fields, nf, numbers = _nas_lines(src, data)
    card_of_line = np.cumsum(is_start) - 1
    flat_mask = np.arange(8)[None, :] < nf[:, None]
    flat = fields[flat_mask]
    line_start = _row_starts(nf)
    starts = np.flatnonzero(is_start)
    card_first = line_start[starts]
    card_nf = np.bincount(card_of_line, weights=nf).astype(np.int64)
    card_names = names[starts]
    card_lines = numbers[starts]

    def field(sel, j):
        have = card_nf[sel] > j
        idx = np.where(have, card_first[sel] + j, 0)
        return np.where(have, flat[idx], b"")

    def cards(name):
        return np.flatnonzero(card_names == name.encode())

    # coordinate systems
    systems = {}
    for kind in "RCS":
        sel = cards("CORD2" + kind)
        if sel.size:
            ln = card_lines[sel]
            cid = _nas_int(src, field(sel, 0), ln, "coordinate system id")
            rid = _nas_int(src, field(sel, 1), ln, "reference system id")
            abc = np.stack([_nas_real(src, field(sel, j), ln, "coordinate") for j in range(2, 11)], axis=1)
            for k in range(sel.size):  # few systems
                if cid[k] in systems or cid[k] == 0:
                    raise src.error(f"coordinate system {int(cid[k])} is defined more than once", ln[k])
                systems[int(cid[k])] = (kind, int(rid[k]), abc[k, 0:3], abc[k, 3:6], abc[k, 6:9], int(ln[k]))
    cs = _CoordSystems(src, systems)
    # grids
    sel = cards("GRID")
    if sel.size == 0:
        raise src.error("no GRID cards found")
    gl = card_lines[sel]
    ids = _nas_int(src, field(sel, 0), gl, "grid id")
    cp = _nas_int(src, field(sel, 1), gl, "CP coordinate system id")
    local = np.stack([_nas_real(src, field(sel, j), gl, "grid coordinate") for j in (2, 3, 4)], axis=1)
    check_finite(src, local, lambda i: int(gl[i]))
    xyz = local.copy()
    for c in np.unique(cp):
        rows = cp == c
        if c != 0:
            xyz[rows] = cs.to_basic(local[rows], int(c), int(gl[np.flatnonzero(rows)[0]]))
    check_finite(src, xyz, lambda i: int(gl[i]))
    part = {"ids": ids, "xyz": xyz}
    blocks = {3: [], 4: []}
    for card, corners in _NAS_ELEMENTS.items():
        sel = cards(card)
        if sel.size:
            el = card_lines[sel]
            refs = np.stack([_nas_int(src, field(sel, j), el, "grid id") for j in range(2, 2 + corners)], axis=1)
            blocks[corners].append((refs, el))
    for key, corners in (("tris", 3), ("quads", 4)):
        b = blocks[corners]
        part[key] = np.concatenate([x[0] for x in b]) if b else np.zeros((0, corners), dtype=np.int64)
        part[key + "_lines"] = np.concatenate([x[1] for x in b]) if b else np.zeros(0, dtype=np.int64)
    return _assemble(src, [part])
