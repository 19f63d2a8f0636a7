"""Format detection from the content, the extension a hint (issue 18: an OBJ named ``.stl`` said
"truncated binary STL, 892744247 triangles")."""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np
import pytest

from rreo_core.cli import main
from rreo_core.errors import CadError, FileFormatError
from rreo_core.formats.meshfiles import SUPPORTED_EXTENSIONS, read_mesh, write_mesh
from rreo_core.formats.readers.detect import HEAD_BYTES, choose_format, detect_format

REAL = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "real"
needs_real = pytest.mark.skipif(not REAL.is_dir(), reason=f"real test data folder {REAL} is absent")
CAD = {".stp": "step", ".step": "step", ".igs": "iges", ".iges": "iges", ".brep": "brep"}


@needs_real
def test_every_real_file_is_detected_as_what_it_is():
    """The content signature of each real file agrees with its (corrected) extension."""
    seen = set()
    for p in sorted(REAL.iterdir()):
        ext = p.suffix.lower()
        want = SUPPORTED_EXTENSIONS.get(ext) or CAD.get(ext)
        if want is None:
            continue
        with open(p, "rb") as fh:
            head = fh.read(HEAD_BYTES)
        assert detect_format(head, p.stat().st_size) == want, p.name
        seen.add(want)
    assert seen == {"obj", "off", "stl", "abaqus", "nastran", "lsdyna", "step", "iges", "brep"}


def _strip():
    """A bent strip (quads and triangles), exactly developable."""
    a = np.linspace(0, 1.5, 7)
    x, y = np.meshgrid(a, np.linspace(0, 20, 4))
    v = np.stack([30 * np.sin(x.ravel()), y.ravel(), 30 * np.cos(x.ravel())], axis=1)
    ids = np.arange(v.shape[0]).reshape(4, 7)
    q = np.stack([ids[:-1, :-1], ids[1:, :-1], ids[1:, 1:], ids[:-1, 1:]], axis=-1).reshape(-1, 4)
    return v, q[:-2], np.concatenate([q[-2:, [0, 1, 2]], q[-2:, [0, 2, 3]]])


@pytest.mark.parametrize("written", [".obj", ".stl", ".ply"])
@pytest.mark.parametrize("named", [".obj", ".stl", ".ply", ".off", ".inp"])
def test_a_misnamed_mesh_is_read_by_its_content(tmp_path, written, named):
    v, q, t = _strip()
    good = tmp_path / f"m{written}"
    write_mesh(good, v, t, q)
    ref = read_mesh(good)
    bad = tmp_path / f"misnamed{named}"
    bad.write_bytes(good.read_bytes())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = read_mesh(bad)
    np.testing.assert_array_equal(got.vertices, ref.vertices)
    np.testing.assert_array_equal(got.triangles, ref.triangles)
    np.testing.assert_array_equal(got.quads, ref.quads)
    said = [str(w.message) for w in caught]
    if named == written:
        assert not said
    else:
        assert said and "misnamed" in said[0] and f"its extension {named} says" in said[0]


def test_cli_says_the_mismatch_in_the_json(capsys, tmp_path):
    v, q, t = _strip()
    write_mesh(tmp_path / "m.obj", v, t, q)
    os.replace(tmp_path / "m.obj", tmp_path / "part.stl")
    code = main(["flatten", str(tmp_path / "part.stl"), "-o", str(tmp_path / "b.dxf"), "--json",
                 str(tmp_path / "m.json"), "--quiet"])
    assert code == 0, capsys.readouterr().err
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["input"]["format"] == "obj"
    assert any("part.stl holds a Wavefront OBJ file, not STL" in w for w in m["warnings"])
    assert m["ok"] and m["area_2d"] == pytest.approx(m["area_3d"], rel=1e-9)


def test_unknown_extension_with_a_known_content(tmp_path):
    v, q, t = _strip()
    write_mesh(tmp_path / "m.ply", v, t, q)
    os.replace(tmp_path / "m.ply", tmp_path / "scan.dat3")
    with pytest.warns(UserWarning, match=r"scan.dat3 holds a PLY file \(unknown extension .dat3\): read as PLY"):
        assert read_mesh(tmp_path / "scan.dat3").n_elements == len(q) + len(t)
    (tmp_path / "notes.txt").write_text("1 2 3\n")
    with pytest.raises(FileFormatError, match="unknown mesh file extension '.txt'"):
        read_mesh(tmp_path / "notes.txt")


@needs_real
def test_cad_content_under_a_mesh_name_and_back(tmp_path, capsys):
    step = tmp_path / "part.obj"
    step.write_bytes((REAL / "machina-labs__application_engineer_hw_2.stp").read_bytes())
    with pytest.raises(FileFormatError, match="part.obj holds a STEP file, a CAD part, not a mesh: give it the extension .step"):
        read_mesh(step)
    assert main(["flatten", str(step), "-o", str(tmp_path / "b.dxf"), "--quiet"]) == 2
    pytest.importorskip("OCP", reason="CadQuery/OCP is not installed (pip install rreo[cad])")
    from rreo_core.cad import count_faces, load_shape

    obj = tmp_path / "mesh.step"
    obj.write_bytes((REAL / "compas__hypar.obj").read_bytes())
    with pytest.raises(CadError, match="holds a Wavefront OBJ mesh, not a STEP file"):
        load_shape(obj)
    iges = tmp_path / "face.step"  # IGES content under a STEP name: read as IGES
    iges.write_bytes((REAL / "occt-testdata__PRO20359-L12.igs").read_bytes())
    assert count_faces(load_shape(iges)) == 1


@pytest.mark.parametrize("head, want", [
    (b"ply\nformat ascii 1.0\n", "ply"),
    (b"\xef\xbb\xbfOFF\n3 1 0\n", "off"),
    (b"# comment\nOFF\n", "off"),
    (b"solid x\n  facet normal 0 0 1\n", "stl"),
    (b"solid x\nendsolid x\n", "stl"),
    (b"*HEADING\n*NODE\n", "abaqus"),
    (b"*NODE\n1,0,0,0\n*ELEMENT, TYPE=S3\n", "abaqus"),
    (b"*KEYWORD\n*NODE\n", "lsdyna"),
    (b"BEGIN BULK\nGRID,1,,0.,0.,0.\n", "nastran"),
    (b"GRID*   1\n", "nastran"),
    (b"*NODE\n1, 0, 0, 0\n", None),           # Abaqus and LS-DYNA both
    (b"\x00\x01\x02" * 40, None),             # binary, no signature
    (b"hello world\n", None),
])  # fmt: skip
def test_signatures(head, want):
    assert detect_format(head) == want


def test_binary_stl_is_known_by_its_size():
    head = b"solid but binary".ljust(80) + np.uint32(2).tobytes() + bytes(100)
    assert detect_format(head) == "stl"
    assert detect_format(head[:-1]) is None  # one byte short: no size signature, text 'solid' without facets
    fmt, note = choose_format("x.obj", head, len(head), "obj")
    assert fmt == "stl" and "x.obj holds a STL file, not Wavefront OBJ" in note


@pytest.mark.parametrize("wrap, word", [
    (lambda b: __import__("gzip").compress(b), "gzip-compressed: decompress it first"),
    (lambda b: __import__("bz2").compress(b), "bzip2-compressed"),
    (lambda b: b.decode().encode("utf-16"), "UTF-16 text: save it as UTF-8"),
])  # fmt: skip
def test_compressed_or_utf16_file_is_said_as_such(tmp_path, wrap, word):
    """Hostile trial: a gzip or UTF-16 OBJ said "no vertices ('v x y z' lines) found"."""
    p = tmp_path / "m.obj"
    p.write_bytes(wrap(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"))
    with pytest.raises(FileFormatError, match=f"m.obj: the file is {word}"):
        read_mesh(p)


def test_utf8_bom_and_crlf_obj_reads_every_vertex(tmp_path):
    """Hostile trial: the BOM hid the first vertex ("face refers to vertex 81 but only 80 ...")."""
    p = tmp_path / "m.obj"
    p.write_bytes(b"\xef\xbb\xbfv 0 0 0\r\nv 1 0 0\r\nv 1 1 0\r\nv 0 1 0\r\nf 1 2 3 4\r\n")
    m = read_mesh(p)
    assert m.n_vertices == 4 and len(m.quads) == 1
    np.testing.assert_array_equal(m.vertices[0], [0, 0, 0])


def test_binary_stl_header_may_start_like_an_archive(tmp_path):
    head = b"PK\x03\x04 a binary STL header".ljust(80) + np.uint32(1).tobytes()
    rec = np.zeros(1, dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    p = tmp_path / "m.stl"
    p.write_bytes(head + rec.tobytes())
    assert read_mesh(p).n_elements == 1
