"""Bounded fuzz of the mesh-file readers: any bytes give a mesh or an InputError, nothing else."""

from __future__ import annotations

import struct

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rreo_core.errors import InputError
from rreo_core.formats.meshfiles import SUPPORTED_EXTENSIONS, read_mesh
from rreo_core.mesh import SurfaceMesh

FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck), database=None)

V = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.5), (1.0, 1.0, 0.0), (0.0, 1.0, 0.25), (2.0, 0.5, 0.0)]
VALID = {
    ".obj": b"# c\nv 0 0 0\nv 1 0 0.5\nv 1 1 0\nv 0 1 0.25\nv 2 0.5 0\nf 1/1 2/1 3/1 4/1\nf -4 -1 -3\n",
    ".off": b"OFF\n5 2 0\n0 0 0\n1 0 0.5\n1 1 0\n0 1 0.25\n2 0.5 0\n4 0 1 2 3\n3 1 4 2\n",
    ".stl": b"solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0.5\nvertex 1 1 0\n"
    b"endloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 1 0 0.5\nvertex 2 0.5 0\nvertex 1 1 0\n"
    b"endloop\nendfacet\nendsolid s\n",
    ".ply": b"ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n"
    b"element face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0.5\n1 1 0\n"
    b"0 1 0.25\n2 0.5 0\n4 0 1 2 3\n3 1 4 2\n",
    ".inp": b"*NODE\n1, 0, 0, 0\n2, 1, 0, 0.5\n3, 1, 1, 0\n4, 0, 1, 0.25\n5, 2, 0.5, 0\n"
    b"*ELEMENT, TYPE=S4R\n1, 1, 2, 3, 4\n*ELEMENT, TYPE=S3\n2, 2, 5, 3\n",
    ".bdf": b"BEGIN BULK\nCORD2C         1       0      0.      0.      0.      0.      0.      1.+\n"
    b"+             1.      0.      0.\nGRID           1       1      1.     90.      0.\n"
    b"GRID*                  2               0              1.              0.\n*                     .5\n"
    b"GRID,3,,1.,1.,0.\nGRID           4              0.      1.     .25\nGRID           5              2.     .5      0.\n"
    b"CQUAD4         1       1       1       2       3       4\nCTRIA3         2       1       2       5       3\n"
    b"ENDDATA\n",
    ".k": b"*KEYWORD\n*NODE\n       1             0.0             0.0             0.0\n"
    b"       2             1.0             0.0             0.5\n3,1.0,1.0,0.0\n"
    b"       4             0.0             1.0            0.25\n       5             2.0             0.5             0.0\n"
    b"*ELEMENT_SHELL\n       1       1       1       2       3       4\n       2       1       2       5       3       3\n*END\n",
}


def _binary_stl():
    tris = np.array([[V[0], V[1], V[2]], [V[1], V[4], V[2]]], dtype="<f4")
    rec = b"".join(b"\0" * 12 + t.tobytes() + b"\0\0" for t in tris)
    return b"solid binary".ljust(80) + struct.pack("<I", 2) + rec


def _binary_ply(endian):
    head = (
        "ply\nformat binary_%s_endian 1.0\nelement vertex 5\nproperty double x\nproperty double y\n"
        "property double z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
    ) % ("little" if endian == "<" else "big")
    body = b"".join(struct.pack(endian + "ddd", *p) for p in V)
    body += struct.pack(endian + "B4i", 4, 0, 1, 2, 3) + struct.pack(endian + "B3i", 3, 1, 4, 2)
    return head.encode() + body


SAMPLES = sorted(VALID.items()) + [(".stl", _binary_stl()), (".ply", _binary_ply("<")), (".ply", _binary_ply(">"))]


def _read(tmp_path, ext, data):
    p = tmp_path / ("fuzz" + ext)
    p.write_bytes(data)
    try:
        m = read_mesh(p)
    except InputError:
        return None
    assert isinstance(m, SurfaceMesh)
    return m


def test_valid_samples_read(tmp_path):
    for ext, data in SAMPLES:
        m = _read(tmp_path, ext, data)
        assert m is not None and m.n_elements == 2 and m.n_vertices == (4 if ext == ".stl" else 5), ext


@FUZZ
@given(ext=st.sampled_from(sorted(SUPPORTED_EXTENSIONS)), data=st.binary(max_size=600))
def test_random_bytes(tmp_path_factory, ext, data):
    _read(tmp_path_factory.mktemp("r"), ext, data)


_TOKENS = [b"\n", b" ", b",", b"*", b"$", b"-", b"+", b".", b"e", b"nan", b"1e999", b"/", b"#", b"\\\n",
           b"99999999999999999999", b"-1", b"0", b"\x00", b"\xff", b"\t", b"solid", b"end_header\n"]  # fmt: skip


@st.composite
def _mutated(draw):
    ext, data = draw(st.sampled_from(SAMPLES))
    buf = bytearray(data)
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(["truncate", "flip", "insert", "delete", "dup"]))
        pos = draw(st.integers(0, max(len(buf) - 1, 0)))
        if op == "truncate":
            del buf[pos:]
        elif op == "flip" and buf:
            buf[pos] = draw(st.integers(0, 255))
        elif op == "insert":
            buf[pos:pos] = draw(st.sampled_from(_TOKENS))
        elif op == "delete":
            del buf[pos : pos + draw(st.integers(1, 12))]
        elif op == "dup":
            buf[pos:pos] = buf[pos : pos + draw(st.integers(1, 40))]
    return ext, bytes(buf)


@settings(FUZZ, max_examples=250)
@given(case=_mutated())
def test_mutated_valid_files(tmp_path_factory, case):
    ext, data = case
    _read(tmp_path_factory.mktemp("m"), ext, data)


def test_huge_declared_counts_are_refused_without_allocating(tmp_path):
    """Found by the mutation fuzz: a count in a header far beyond what the file holds (OFF
    faces, binary PLY faces) is an InputError, not a numpy ValueError from allocating it."""
    import pytest

    off = tmp_path / "huge.off"
    off.write_bytes(VALID[".off"].replace(b"5 2 0", b"5 999999999999999999992 0"))
    with pytest.raises(InputError, match="file holds only"):
        read_mesh(off)
    head = (b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            b"property float z\nelement face 99999999999999\nproperty list uchar int vertex_indices\nend_header\n")
    body = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<B3i", 3, 0, 1, 2)
    ply = tmp_path / "huge.ply"
    ply.write_bytes(head + body)
    with pytest.raises(InputError, match="truncated binary PLY"):
        read_mesh(ply)
