"""Mesh file readers and the OBJ writer: round trips, real files, coordinate systems, errors."""

from __future__ import annotations

import logging
import os
import struct
from pathlib import Path

import numpy as np
import pytest

from rreo_core.errors import FileFormatError, InputError, MeshError, OutputError
from rreo_core.formats.meshfiles import SUPPORTED_EXTENSIONS, read_mesh, write_obj

REAL = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "real"
needs_real = pytest.mark.skipif(not REAL.is_dir(), reason=f"real test data folder {REAL} is absent")

# A small non-planar mixed mesh: 3 x 3 grid, two triangles and three quads.
VERTS = np.array(
    [[x, y, 0.1 * x * y - 0.25 * x] for y in (0.0, 1.0, 2.5) for x in (0.0, 1.5, 3.0)]
)
TRIS = np.array([[0, 1, 4], [0, 4, 3]])
QUADS = np.array([[1, 2, 5, 4], [3, 4, 7, 6], [4, 5, 8, 7]])


def _write(path, text):
    Path(path).write_bytes(text.encode() if isinstance(text, str) else text)
    return str(path)


def _same_mesh(m, v, t, q):
    np.testing.assert_array_equal(m.vertices, v)
    np.testing.assert_array_equal(m.triangles, np.asarray(t).reshape(-1, 3))
    np.testing.assert_array_equal(m.quads, np.asarray(q).reshape(-1, 4))


# ----------------------------------------------------------------------------- write_obj
def test_write_obj_round_trip_is_bit_identical(tmp_path):
    rng = np.random.default_rng(1)
    v = rng.normal(size=(9, 3)) * np.array([1e-7, 1.0, 1e7])
    p = tmp_path / "m.obj"
    write_obj(p, v, TRIS, QUADS, comment="two lines\nof comment")
    m = read_mesh(p)
    _same_mesh(m, v, TRIS, QUADS)
    text = p.read_text()
    assert text.startswith("# two lines\n# of comment\n")
    assert text.count("\nf ") == 5 and len([ln for ln in text.splitlines() if ln.startswith("f ") and len(ln.split()) == 5]) == 3


def test_write_obj_flat_mesh_gets_z_zero_and_keeps_quads(tmp_path):
    p = tmp_path / "flat.obj"
    write_obj(p, VERTS[:, :2], quads=QUADS)
    m = read_mesh(p)
    np.testing.assert_array_equal(m.vertices[:, :2], VERTS[:, :2])
    assert not m.vertices[:, 2].any() and len(m.triangles) == 0
    np.testing.assert_array_equal(m.quads, QUADS)


def test_write_obj_is_atomic_and_validates(tmp_path):
    p = tmp_path / "keep.obj"
    p.write_text("previous")
    with pytest.raises(MeshError, match="outside"):
        write_obj(p, VERTS, triangles=[[0, 1, 99]])
    with pytest.raises(MeshError, match="NaN"):
        write_obj(p, np.full((3, 3), np.nan), triangles=[[0, 1, 2]])
    assert p.read_text() == "previous" and os.listdir(tmp_path) == ["keep.obj"]
    with pytest.raises(OutputError, match="does not exist"):
        write_obj(tmp_path / "no" / "x.obj", VERTS, TRIS)


# ----------------------------------------------------------------------------- OBJ
def test_obj_index_forms_negative_indices_and_comments(tmp_path):
    lines = ["# header", "o thing", "g group"]
    lines += [f"v {x!r} {y!r} {z!r}  # comment" for x, y, z in VERTS.tolist()]
    lines += ["vt 0 0", "vn 0 0 1", "usemtl steel", "s off"]
    lines += ["f 1/1/1 2/1/1 5/1/1", "f 1//1 5//1 4//1"]
    lines += ["f -8/1 -7/1 -4/1 -5/1", "f 4 5 8 7", "f 5 6 \\", "  9 8"]
    m = read_mesh(_write(tmp_path / "a.OBJ", "\r\n".join(lines) + "\r\n"))
    _same_mesh(m, VERTS, TRIS, QUADS)


def test_obj_negative_indices_count_vertices_defined_so_far(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 1 1 0\nf -3 -1 -2\n"
    m = read_mesh(_write(tmp_path / "rel.obj", text))
    np.testing.assert_array_equal(m.triangles, [[0, 1, 2], [1, 2, 3]][:1] + [[1, 3, 2]])


def _polygon_obj(tmp_path, k):
    ang = 2 * np.pi * np.arange(k) / k
    v = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(k)])
    p = tmp_path / f"gon{k}.obj"
    _write(p, "".join(f"v {a!r} {b!r} 0\n" for a, b, _ in v.tolist()) + "f " + " ".join(map(str, range(1, k + 1))) + "\n")
    return read_mesh(p), 0.5 * k * np.sin(2 * np.pi / k)


@pytest.mark.parametrize("k", [5, 6, 7, 8, 11])
def test_obj_ngons_split_into_quads_and_at_most_one_triangle(tmp_path, k):
    m, area = _polygon_obj(tmp_path, k)
    assert len(m.quads) == (k - 2) // 2 and len(m.triangles) == k % 2
    assert m.area() == pytest.approx(area, rel=1e-12)  # the pieces tile the polygon
    tri = m.triangulated()
    v = m.vertices[tri.triangles]
    normals_z = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])[:, 2]
    assert (normals_z > 0).all()  # orientation kept (polygon is counter-clockwise)
    m.check_topology()  # one manifold disk
    assert len(m.boundary_loops()) == 1


# ----------------------------------------------------------------------------- OFF
def test_off_variants_and_comments(tmp_path):
    body = "".join(f"{x!r} {y!r} {z!r} 0 0 1\n" for x, y, z in VERTS.tolist())
    faces = "3 0 1 4\n3 0 4 3 255 0 0\n4 1 2 5 4\n4 3 4 7 6\n4 4 5 8 7 0 0 255\n"  # colour columns
    m = read_mesh(_write(tmp_path / "a.off", f"# made by hand\nNOFF\n# counts\n9 5 0\n{body}{faces}"))
    _same_mesh(m, VERTS, TRIS, QUADS)
    wrapped = "3 0 1 4 3 0 4 3\n4 1 2 5 4 4 3 4\n7 6\n4 4 5\n8 7\n"  # free-form token stream
    m = read_mesh(_write(tmp_path / "w.off", f"NOFF\n9 5 0\n{body}{wrapped}"))
    _same_mesh(m, VERTS, TRIS, QUADS)
    m2 = read_mesh(_write(tmp_path / "b.off", "OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"))
    assert m2.n_vertices == 3 and len(m2.triangles) == 1


# ----------------------------------------------------------------------------- STL
def _stl_corners(v, t):
    return v[t]  # (t, 3, 3)


def _binary_stl(corners, header=b"binary stl"):
    rec = np.zeros(len(corners), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = corners
    return header.ljust(80, b" ") + struct.pack("<I", len(corners)) + rec.tobytes()


def _ascii_stl(corners):
    out = ["solid test"]
    for tri in np.asarray(corners).tolist():
        out += ["  facet normal 0 0 1", "    outer loop"]
        out += [f"      vertex {a!r} {b!r} {c!r}" for a, b, c in tri]
        out += ["    endloop", "  endfacet"]
    return "\n".join(out + ["endsolid test\n"])


def _all_tris():
    return np.concatenate([TRIS, QUADS[:, [0, 1, 2]], QUADS[:, [0, 2, 3]]])


@pytest.mark.parametrize("kind", ["ascii", "binary", "binary_solid_header"])
def test_stl_welds_back_to_the_shared_vertices(tmp_path, kind):
    v32 = VERTS.astype(np.float32).astype(np.float64)
    t = _all_tris()
    corners = _stl_corners(v32, t)
    data = {
        "ascii": lambda: _ascii_stl(corners),
        "binary": lambda: _binary_stl(corners),
        "binary_solid_header": lambda: _binary_stl(corners, b"solid but binary; facet vertex"),
    }[kind]()
    m = read_mesh(_write(tmp_path / "a.stl", data))
    # welded vertices come in first-occurrence order: remap the expectation the same way
    _, first = np.unique(t.ravel(), return_index=True)
    order = t.ravel()[np.sort(first)]
    rank = np.empty(9, dtype=int)
    rank[order] = np.arange(9)
    _same_mesh(m, v32[order], rank[t], [])


def test_stl_weld_tolerance_merges_near_duplicates_and_drops_degenerate(tmp_path, caplog):
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=float)
    c = np.array([v[[0, 1, 2]], v[[1, 3, 2]] + np.array([[1e-12, 0, 0], [0, 0, 0], [0, -1e-12, 0]])])
    c = np.concatenate([c, [[v[0], v[1], v[1] + [1e-13, 0, 0]]]])  # collapses after welding
    p = _write(tmp_path / "near.stl", _ascii_stl(c))
    with caplog.at_level(logging.WARNING):
        m = read_mesh(p)
    assert m.n_vertices == 4 and len(m.triangles) == 2 and "degenerate" in caplog.text
    exact_all = read_mesh(p, weld_tolerance=0, format="stl")
    assert exact_all.n_vertices == 7 and len(exact_all.triangles) == 3
    exact = read_mesh(_write(tmp_path / "near2.stl", _ascii_stl(c[:2])), weld_tolerance=0)
    assert exact.n_vertices == 6  # two shifted corners stay apart without a tolerance


# ----------------------------------------------------------------------------- PLY
def _ply(fmt, v, t, q, extra_face_prop=True):
    head = [
        "ply", f"format {fmt} 1.0", "comment test", f"element vertex {len(v)}",
        "property double x", "property double y", "property double z", "property uchar red",
        f"element face {len(t) + len(q)}", "property list uchar int vertex_indices",
    ]  # fmt: skip
    if extra_face_prop:
        head.append("property float quality")
    head += ["element edge 1", "property int vertex1", "property int vertex2", "end_header"]
    faces = np.asarray(t).tolist() + np.asarray(q).tolist()
    if fmt == "ascii":
        body = [f"{a!r} {b!r} {c!r} 7" for a, b, c in np.asarray(v).tolist()]
        body += [" ".join(map(str, [len(f)] + f + ([0.5] if extra_face_prop else []))) for f in faces]
        body += ["0 1"]
        return ("\n".join(head + body) + "\n").encode()
    e = "<" if "little" in fmt else ">"
    out = "\n".join(head).encode() + b"\n"
    out += b"".join(struct.pack(e + "dddB", *p, 7) for p in np.asarray(v).tolist())
    for f in faces:
        out += struct.pack(e + "B%di" % len(f), len(f), *f) + (struct.pack(e + "f", 0.5) if extra_face_prop else b"")
    return out + struct.pack(e + "ii", 0, 1)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_ply_round_trip(tmp_path, fmt):
    m = read_mesh(_write(tmp_path / "a.ply", _ply(fmt, VERTS, TRIS, QUADS)))
    _same_mesh(m, VERTS, TRIS, QUADS)
    # many uniform triangles then quads: the run-by-run binary reader
    t = np.tile(TRIS, (300, 1))
    q = np.tile(QUADS, (200, 1))
    m2 = read_mesh(_write(tmp_path / "b.ply", _ply(fmt, VERTS, t, q, False)))
    _same_mesh(m2, VERTS, t, q)


# ----------------------------------------------------------------------------- Abaqus
def test_abaqus_types_continuation_degenerate_and_ignored_keywords(tmp_path):
    ids = 1000 + 7 * np.arange(9)
    nodes = "\n".join(f"{i}, {x!r}, {y!r}, {z!r}" for i, (x, y, z) in zip(ids, VERTS.tolist()))
    e = lambda *n: ", ".join(str(ids[k]) for k in n)  # noqa: E731
    text = f"""** comment
*Heading
 test deck
*node, nset=all
{nodes}
*MATERIAL, NAME=steel
*Elastic
210000., 0.3
*ELEMENT, TYPE=S3R, ELSET=T
1, {e(0, 1, 4)}
*Element, type=s4r
2, {e(0, 4, 3, 3)}
3, {e(1, 2, 5)},
 {ids[4]}
*ELEMENT, TYPE=S8R
4, {e(3, 4, 7, 6)}, 1, 1, 1, 1
*ELEMENT, TYPE=C3D8
9, 1, 2, 3, 4, 5, 6, 7, 8
*ELEMENT, TYPE=M3D4
5, {e(4, 5, 8, 7)}
*END STEP
"""
    m = read_mesh(_write(tmp_path / "deck.INP", text))
    # the S4R with a repeated node comes after the explicit triangles
    _same_mesh(m, VERTS, TRIS, QUADS)


def test_abaqus_parts_and_instances(tmp_path):
    text = """*Part, name=Plate
*Node
1, 0., 0., 0.
2, 1., 0., 0.
3, 1., 1., 0.
4, 0., 1., 0.
*Element, type=S4
1, 1, 2, 3, 4
*End Part
*Assembly, name=A
*Instance, name=P1, part=Plate
*End Instance
*Instance, name=P2, part=Plate
 10., 0., 0.
 10., 0., 0., 10., 0., 1., 90.
*End Instance
*End Assembly
"""
    m = read_mesh(_write(tmp_path / "asm.inp", text))
    assert m.n_vertices == 8 and len(m.quads) == 2
    np.testing.assert_array_equal(m.quads, [[0, 1, 2, 3], [4, 5, 6, 7]])
    # second instance: shifted by 10 in x, then turned 90 degrees about the vertical line x=10, y=0
    np.testing.assert_allclose(m.vertices[4:], [[10, 0, 0], [10, 1, 0], [9, 1, 0], [9, 0, 0]], atol=1e-15)


# ----------------------------------------------------------------------------- Nastran
def test_nastran_fields_continuations_and_coordinate_chains(tmp_path):
    text = """SOL 101
CEND
BEGIN BULK
$ systems: 1 = translated, 2 = cylindrical in 1, 3 = spherical in 2, 4 = rotated
CORD2R         1       0      1.      2.      3.      1.      2.      4.+
+             2.      2.      3.
CORD2C,2,1,0.,0.,0.,0.,0.,1.,+C2
+C2,1.,0.,0.
CORD2S*                3               2             0.0             0.0*
*                    0.0             0.0             0.0             1.0*
*                    1.0             0.0             0.0
CORD2R         4              0.      0.      0.      1.      0.      0.
              0.      1.      0.
GRID           1       2      2.     90.      5.
GRID           2       3      3.     90.     90.
GRID*                  3               4              1.              2.
*                     3.
GRID,4,,1.-3,.5+2,20.0 E+1
GRID           5              0.      0.      0.
CTRIA3        10       1       1       2       3
CQUAD4        11       1       1       2       4       5
CQUAD8        12       1       2       3       4       5       6       7+
+              8       9
GRID           6               1       1       1
GRID           7               1       1       2
GRID           8               1       1       3
GRID           9               1       1       4
ENDDATA
GRID          99       0      0.      0.      0.
"""
    m = read_mesh(_write(tmp_path / "deck.bdf", text))
    expected = [[1, 4, 8], [1, 5, 3], [3, 1, 2], [1e-3, 50, 200], [0, 0, 0]]
    np.testing.assert_array_equal(m.vertices[:5], expected)  # exact, not approximate
    assert m.n_vertices == 9
    np.testing.assert_array_equal(m.triangles, [[0, 1, 2]])
    np.testing.assert_array_equal(m.quads, [[0, 1, 3, 4], [1, 2, 3, 4]])


# ----------------------------------------------------------------------------- LS-DYNA
def test_lsdyna_fixed_free_thickness_and_triangles(tmp_path, caplog):
    ids = 50 + np.arange(9) * 3
    fixed = "\n".join(f"{i:8d}{x:16.9f}{y:16.9f}{z:16.9f}{0:8d}{0:8d}" for i, (x, y, z) in zip(ids[:5], VERTS[:5].tolist()))
    free = "\n".join(f"{i},{x!r},{y!r},{z!r}" for i, (x, y, z) in zip(ids[5:], VERTS[5:].tolist()))
    e = lambda *n: "".join(f"{ids[k]:8d}" for k in n)  # noqa: E731
    text = f"""*KEYWORD
$ comment
*INCLUDE
other.k
*NODE
$#   nid               x               y               z
{fixed}
{free}
*ELEMENT_SHELL
{1:8d}{1:8d}{e(0, 1, 4, 4)}
{2:8d}{1:8d}{e(0, 4, 3)}{0:8d}
*ELEMENT_SHELL_THICKNESS
{3:8d}{1:8d}{e(1, 2, 5, 4)}
     1.0     1.0     1.0     1.0
4,1,{ids[3]},{ids[4]},{ids[7]},{ids[6]}
1.0,1.0,1.0,1.0
*element_shell
{5:8d}{1:8d}{e(4, 5, 8, 7)}
*END
*NODE
99 garbage after end
"""
    with caplog.at_level(logging.WARNING):
        m = read_mesh(_write(tmp_path / "a.k", text))
    assert "INCLUDE" in caplog.text
    np.testing.assert_allclose(m.vertices, VERTS, rtol=0, atol=5e-10)  # fixed lines keep 9 decimals
    np.testing.assert_array_equal(m.vertices[5:], VERTS[5:])
    _same_mesh(m, m.vertices, TRIS, QUADS)


# ----------------------------------------------------------------------------- real files
REAL_COUNTS = [
    # file, vertices in file, vertices used, triangles, quads
    ("dynaexamples__recliner_bracket.k", 1972, 1972, 54, 1811),
    ("dynaexamples__ssd_wheel_rim.k", 11825, 11825, 0, 11553),
    ("vega-cnes__cyl_sol105.bdf", 1345, 1344, 0, 1280),
    ("cosmic-nastran__t01331a_scordelis_lo_roof.nas", 81, 81, 128, 0),
    ("ansys-example-data__class40_deck_DECK.inp", 1614, 1614, 8, 1529),
    ("libigl__camelhead.off", 11381, 11381, 22704, 0),
    ("libigl__lion.off", 8356, 8356, 16674, 0),
    ("libigl__inspired_mesh_quads_Conjugate.off", 1749, 1749, 0, 1633),
    ("libigl__halftunnel.off", 831, 831, 0, 784),
    ("libigl__3holes.off", 3596, 3596, 7200, 0),
    ("libigl__face.obj", 25905, 25905, 51712, 0),
    ("libigl__bump-domain.obj", 4172, 4172, 8058, 0),
    ("libigl__decimated-max.obj", 5272, 5272, 10540, 0),
    ("common3d__stanford-bunny.obj", 35947, 34834, 69451, 0),
    ("compas__hypar.obj", 81, 81, 0, 64),
    ("compas__tubemesh.obj", 200, 200, 0, 171),
    ("compas__mesh.obj", 309, 309, 563, 0),
    ("flatten_surface__sphere_sur_8.STL", 838, 838, 1545, 0),
    ("flatten_surface__test.STL", 78, 78, 76, 0),
    ("flatten_surface__S_flat.STL", 62, 62, 60, 0),
]


@needs_real
@pytest.mark.parametrize("name,n_file,n_used,n_tri,n_quad", REAL_COUNTS)
def test_real_files_load_with_published_counts(name, n_file, n_used, n_tri, n_quad):
    m = read_mesh(REAL / name)
    assert (m.n_vertices, int(m.used_vertices.sum()), len(m.triangles), len(m.quads)) == (
        n_file, n_used, n_tri, n_quad,
    )  # fmt: skip


@needs_real
def test_real_scordelis_roof_grids_lie_on_the_cylinder_and_area_is_developable():
    m = read_mesh(REAL / "cosmic-nastran__t01331a_scordelis_lo_roof.nas")
    v = m.vertices
    # CORD2C 1: origin 0, axis along -x; GRIDs at r = 25
    np.testing.assert_allclose(np.hypot(v[:, 1], v[:, 2]), 25.0, rtol=0, atol=1e-12)
    assert v[:, 0].min() == pytest.approx(-25.0) and v[:, 0].max() == pytest.approx(0.0, abs=1e-12)
    assert m.area() == pytest.approx(436.19, abs=0.005)
    # chord-polygon development: 8 chords of 5 degrees at r = 25 times the length 25
    assert m.area() == pytest.approx(8 * 2 * 25 * np.sin(np.radians(2.5)) * 25, rel=1e-12)


@needs_real
def test_real_vega_cylinder_every_node_at_radius_500():
    m = read_mesh(REAL / "vega-cnes__cyl_sol105.bdf")
    v = m.vertices[m.used_vertices]
    np.testing.assert_allclose(np.hypot(v[:, 0], v[:, 1]), 500.0, rtol=0, atol=1e-12)
    assert v[:, 2].min() == 0 and v[:, 2].max() == 1000


@needs_real
@pytest.mark.parametrize(
    "name",
    ["ansys-example-data__class40_deck_DECK.inp", "libigl__camelhead.off", "flatten_surface__sphere_sur_8.STL",
     "compas__hypar.obj", "compas__mesh.obj"],
)  # fmt: skip
def test_real_files_agree_with_meshio(name):
    meshio = pytest.importorskip("meshio")
    ref = meshio.read(REAL / name)
    m = read_mesh(REAL / name)
    np.testing.assert_array_equal(m.vertices, ref.points[:, :3])
    cells = {c.type: c.data for c in ref.cells}
    np.testing.assert_array_equal(m.triangles, cells.get("triangle", np.zeros((0, 3))))
    np.testing.assert_array_equal(m.quads, cells.get("quad", np.zeros((0, 4))))


@needs_real
def test_real_file_written_as_obj_reads_back_identical(tmp_path):
    m = read_mesh(REAL / "dynaexamples__recliner_bracket.k")
    write_obj(tmp_path / "b.obj", m.vertices, m.triangles, m.quads)
    _same_mesh(read_mesh(tmp_path / "b.obj"), m.vertices, m.triangles, m.quads)


# ----------------------------------------------------------------------------- errors
def test_obj_face_out_of_range_names_file_line_and_counts(tmp_path):
    text = "".join(f"v {i} 0 {i * i}\n" for i in range(9)) + "# faces\nf 1 2 3\nf 1 2 12\n"
    p = _write(tmp_path / "broken.obj", "\n".join(text.split("\n")[:6]) + "\n" + "\n".join(text.split("\n")[6:]))
    with pytest.raises(FileFormatError) as exc:
        read_mesh(p)
    assert str(exc.value) == "broken.obj line 12: face refers to vertex 12 but only 9 vertices are defined"


ERROR_CASES = [
    ("empty.obj", b"   \n\n", "empty"),
    ("garbage.obj", b"hello world\nthis is not a mesh\n", "no vertices"),
    ("garbage2.obj", b"v 1 2 3\nv 1 2 x\nv 0 0 1\nf 1 2 3\n", "line 2: expected a vertex coordinate, found 'x'"),
    ("two.obj", b"v 0 0 0\nv 1 0 0\nf 1 2\n", "line 3: face has 2 vertices"),
    ("zero.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "index 0"),
    ("nan.obj", b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "line 2: vertex 1 has a non-finite"),
    ("inf.off", b"OFF\n3 1 0\n0 0 0\ninf 0 0\n0 1 0\n3 0 1 2\n", "non-finite"),
    ("short.off", b"OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n", "truncated"),
    ("hdr.off", b"MESH\n3 1 0\n", "expected an 'OFF' header"),
    ("bad.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "line 6: face refers to vertex 7 but only 3"),
    ("garbage.stl", bytes(range(256)) * 3, "truncated binary STL"),
    ("trunc.stl", b"\0" * 80 + struct.pack("<I", 10) + b"\0" * 300, "truncated binary STL: the header declares 10"),
    ("tiny.stl", b"solid x\nendsolid x\n", "no 'vertex"),
    ("nan.stl", _binary_stl(np.array([[[0, 0, 0], [np.nan, 0, 0], [0, 1, 0]]])), "non-finite"),
    ("three.stl", b"solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid\n", "3 vertices"),
    ("noply.ply", b"plx\nformat ascii 1.0\nend_header\n", "not a PLY file"),
    ("trunc.ply", _ply("binary_little_endian", VERTS, TRIS, QUADS)[:-40], "truncated binary PLY"),
    ("badidx.ply", _ply("ascii", VERTS, [[0, 1, 40]], []), "face refers to vertex 40 but only 9"),
    ("noel.inp", b"*NODE\n1, 0, 0, 0\n2, 1, 0, 0\n", "no shell elements"),
    ("undef.inp", b"*NODE\n1, 0, 0, 0\n2, 1, 0, 0\n3, 0, 1, 0\n*ELEMENT, TYPE=S3\n1, 1, 2, 4\n", "line 6: element refers to node 4, which is not defined"),
    ("dup.inp", b"*NODE\n1, 0, 0, 0\n1, 1, 0, 0\n3, 0, 1, 0\n*ELEMENT, TYPE=S3\n1, 1, 3, 1\n", "node 1 is defined more than once"),
    ("text.inp", b"just some words\n", "no Abaqus keywords"),
    ("undef.k", b"*NODE\n       1             0.0             0.0             0.0\n*ELEMENT_SHELL\n       1       1       1       2       3       3\n", "line 4: element refers to node 2"),
    ("nan.k", b"*NODE\n1,nan,0,0\n2,1,0,0\n3,0,1,0\n*ELEMENT_SHELL\n1,1,1,2,3,3\n", "line 2: vertex 0 has a non-finite"),
    ("noel.k", b"*KEYWORD\n*NODE\n1,0,0,0\n*END\n", "no shell elements"),
    ("undef.bdf", b"BEGIN BULK\nGRID,1,,0.,0.,0.\nGRID,2,,1.,0.,0.\nCTRIA3,1,1,1,2,3\nENDDATA\n", "line 4: element refers to node 3"),
    ("cp.bdf", b"GRID           1       7      0.      0.      0.\n", "coordinate system 7 is not defined"),
    ("real.bdf", b"GRID           1       0     abc      0.      0.\n", "line 1: expected a real grid coordinate, found 'abc'"),
    ("nogrid.nas", b"BEGIN BULK\nPSHELL  1       1       0.1\nENDDATA\n", "no GRID cards"),
    ("mesh.xyz", b"1 2 3\n", "unknown mesh file extension '.xyz'; supported: .bdf, .dat, .dyn, .inp, .k, .key, .nas, .obj, .off, .ply, .stl"),
]  # fmt: skip


@pytest.mark.parametrize("name,data,words", ERROR_CASES, ids=[c[0] for c in ERROR_CASES])
def test_bad_files_raise_file_format_error_with_location(tmp_path, name, data, words):
    with pytest.raises(FileFormatError) as exc:
        read_mesh(_write(tmp_path / name, data))
    assert str(exc.value).startswith(name + ":") or str(exc.value).startswith(name + " line")
    assert words in str(exc.value)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(FileFormatError, match=r"nothere.obj: no such file"):
        read_mesh(tmp_path / "nothere.obj")
    (tmp_path / "dir.stl").mkdir()
    with pytest.raises(FileFormatError, match="folder"):
        read_mesh(tmp_path / "dir.stl")


def test_mesh_errors_are_prefixed_with_the_file_name(tmp_path):
    with pytest.raises(MeshError, match=r"^rep.obj: .*repeats a vertex"):
        read_mesh(_write(tmp_path / "rep.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 1 3\n"))


def test_supported_extensions_cover_every_reader():
    assert set(SUPPORTED_EXTENSIONS.values()) == {"obj", "off", "stl", "ply", "abaqus", "nastran", "lsdyna"}
    assert issubclass(FileFormatError, InputError)


# ----------------------------------------------------------------------------- vectorised line helpers
def _random_lines(rng, n, alphabet=b"0123456789 .,-+eE$*\tGRIDxyz"):
    lines = []
    same = rng.random() < 0.4
    length = int(rng.integers(0, 90))
    for _ in range(n):
        k = length if same else int(rng.integers(0, 90))
        lines.append(bytes(rng.choice(np.frombuffer(alphabet, dtype=np.uint8), k)))
    return lines


def test_padded_spans_match_python_ljust_and_cut():
    """Every line, blank-padded or cut to the width: the strided fast path (lines of one
    length), the chunked gather (any lengths, chunks of 5 lines here) and spans that skip lines."""
    from rreo_core.formats.readers import _common as C

    rng = np.random.default_rng(7)
    chunk = C.PAD_CHUNK_LINES
    C.PAD_CHUNK_LINES = 5
    try:
        for _ in range(300):
            lines = _random_lines(rng, int(rng.integers(0, 30)))
            text = b"\n".join(lines) + (b"\n" if rng.random() < 0.3 else b"")
            width = int(rng.integers(1, 100))
            expect = [ln[:width].ljust(width) for ln in text.split(b"\n")]
            b = np.frombuffer(text, dtype=np.uint8)
            got = C.padded_spans(b, *C.line_spans(text), width)
            assert [bytes(r) for r in got] == expect
            starts, ends, numbers = C.nonblank_line_spans(text, 10)
            all_lines = text.split(b"\n")
            keep = [i for i, ln in enumerate(all_lines) if ln.strip(b" \t\x0b\x0c")]
            assert list(numbers) == [10 + i for i in keep]
            assert [bytes(b[s:e]) for s, e in zip(starts, ends)] == [all_lines[i] for i in keep]
            assert [bytes(r) for r in C.padded_spans(b, starts, ends, width)] == [
                all_lines[i][:width].ljust(width) for i in keep]
            assert C.spans_text(b, starts, ends) == b"\n".join(all_lines[i] for i in keep)
            has = C.any_in_spans(b == ord(","), starts, ends)
            assert list(has) == [b"," in all_lines[i] for i in keep]
    finally:
        C.PAD_CHUNK_LINES = chunk


def test_fixed_field_values_equal_the_token_path_or_decline():
    """Direct conversion of fixed-width fields gives the numbers of the tokenising path
    bit for bit, blank fields 0, and declines (None) on anything but one plain number per field."""
    from rreo_core.formats.readers import _common as C

    rng = np.random.default_rng(3)
    vals = rng.normal(scale=10.0 ** rng.integers(-6, 7, 400), size=400)
    cells = [("%16.9g" % v).encode() for v in vals[:200]] + [("%16.6e" % v).encode() for v in vals[200:]]
    cells[5] = b" " * 16
    text = b"\n".join(b"".join(cells[i : i + 4]) for i in range(0, 400, 4))
    mat = C.padded_spans(np.frombuffer(text, dtype=np.uint8), *C.line_spans(text), 64)
    got = C.fixed_field_values(mat, [16] * 4)
    src = C.Source("t", text)
    ref, counts = C.numbers_per_line(src, C.fixed_fields_text(mat, [16] * 4))
    assert (counts == 4).all()
    np.testing.assert_array_equal(got, ref.reshape(-1, 4))
    assert got[1, 1] == 0.0  # the blank field
    for bad in (b"   1.5 2.5      ", b"        1_000.0 ", b"         1.5D+03", b"      abc       ", b"1.5\x00"):
        text = bad.ljust(16)
        m = C.padded_spans(np.frombuffer(text, dtype=np.uint8), *C.line_spans(text), 16)
        assert C.fixed_field_values(m, [16]) is None, bad


def test_nastran_free_fields_match_python_split():
    """The vectorised free-field split equals splitting each line at '$' and ',' in Python,
    each field stripped and cut to 16 bytes (field 0: the card name, then 8 data fields)."""
    from rreo_core.formats.readers import fe

    rng = np.random.default_rng(11)
    for _ in range(200):
        lines = _random_lines(rng, int(rng.integers(1, 40)), alphabet=b"0123456789 .,,,-+eE$*\tGRIDxyz")
        body = b"\n".join(lines)
        b = np.frombuffer(body, dtype=np.uint8)
        starts = np.concatenate(([0], np.cumsum([len(x) + 1 for x in lines])[:-1])).astype(np.int64)
        ends = starts + np.array([len(x) for x in lines], dtype=np.int64)
        got = fe._free_fields(b, starts, ends)
        for row, ln in enumerate(lines):
            parts = [p.strip()[:16] for p in ln.split(b"$")[0].split(b",")][:9]
            parts += [b""] * (9 - len(parts))
            assert list(got[row]) == [p.rstrip(b"\x00") for p in parts], ln


def test_large_fe_decks_read_back_exactly(tmp_path):
    """A 20k-element mixed deck in LS-DYNA fixed and free format and Nastran small, large
    and free field: every file reads back to the same mesh, exactly (values printed with 17
    significant digits; coordinates that fit in 8 characters)."""
    rng = np.random.default_rng(5)
    n = 100
    xs, ys = np.meshgrid(np.arange(n + 1) * 1.25, np.arange(n + 1) * 0.75)
    V = np.column_stack([xs.ravel(), ys.ravel(), rng.integers(-4000, 4000, xs.size) / 8.0])
    g = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]).ravel()
    Q = np.column_stack([g, g + 1, g + n + 2, g + n + 1])
    split = rng.random(len(Q)) < 0.5
    T = np.concatenate([Q[split][:, [0, 1, 2]], Q[split][:, [0, 2, 3]]])
    Q = Q[~split]
    ids = np.arange(1, len(V) + 1)
    el = [(i + 1, list(t)) for i, t in enumerate((T + 1).tolist())]
    el += [(len(T) + i + 1, list(q)) for i, q in enumerate((Q + 1).tolist())]
    files = {}
    files["fixed.k"] = "*KEYWORD\n*NODE\n" + "".join(
        "%8d%16s%16s%16s\n" % (i, *("%.10g" % c for c in v)) for i, v in zip(ids, V)) + "*ELEMENT_SHELL\n" + "".join(
        "%8d%8d" % (e, 1) + "".join("%8d" % x for x in (c + [c[-1]] if len(c) == 3 else c)) + "\n" for e, c in el) + "*END\n"
    files["free.k"] = "*KEYWORD\n*NODE\n" + "".join(
        "%d,%r,%r,%r\n" % (i, *v) for i, v in zip(ids, V.tolist())) + "*ELEMENT_SHELL\n" + "".join(
        "%d,1,%s\n" % (e, ",".join(map(str, c + [c[-1]] if len(c) == 3 else c))) for e, c in el) + "*END\n"
    card = lambda e, c: ("CTRIA3" if len(c) == 3 else "CQUAD4")
    files["small.bdf"] = "BEGIN BULK\n" + "".join(
        "GRID    %8d        %8s%8s%8s\n" % (i, *("%.8g" % c for c in v)) for i, v in zip(ids, V)) + "".join(
        "%-8s%8d%8d" % (card(e, c), e, 1) + "".join("%8d" % x for x in c) + "\n" for e, c in el) + "ENDDATA\n"
    files["large.bdf"] = "BEGIN BULK\n" + "".join(
        "GRID*   %16d                %16s%16s\n*       %16s\n" % (i, *("%.10g" % c for c in v)) for i, v in zip(ids, V)) + "".join(
        "%-8s%8d%8d" % (card(e, c), e, 1) + "".join("%8d" % x for x in c) + "\n" for e, c in el) + "ENDDATA\n"
    files["free.bdf"] = "BEGIN BULK\n" + "".join(
        "GRID,%d,,%r,%r,%r\n" % (i, *v) for i, v in zip(ids, V.tolist())) + "".join(
        "%s,%d,1,%s $ shell\n" % (card(e, c), e, ",".join(map(str, c))) for e, c in el) + "ENDDATA\n"
    for name, text in files.items():
        m = read_mesh(_write(tmp_path / name, text))
        np.testing.assert_array_equal(m.vertices, V, err_msg=name)
        np.testing.assert_array_equal(m.triangles, T, err_msg=name)
        np.testing.assert_array_equal(m.quads, Q, err_msg=name)
