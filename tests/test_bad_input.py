"""Bad and hard input through the real ``rreo`` command line (issue 7).

Every case runs ``rreo_core.cli.main`` (a handful run ``python -m rreo_core.cli`` in a
subprocess to prove the real exit status) and asserts the exact exit status, the key words
of the one-line message on stderr (no traceback), and that no output file was written, or
that an output file that existed before is byte-identical afterwards.

Decisions documented here (see also ``rreo flatten --help``):

- a tube (a cylinder open at both ends) has a boundary, so it is not refused as closed; it
  is flattened and fails its quality certificate: exit 3, the message says to cut it;
- ``--force`` on a failing blank writes the DXF (and the JSON says ``ok: false`` and why)
  but still exits 3, so that no script mistakes a failed blank for a good one.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rreo_core.cli import main
from dxfread import read_dxf_loops
from rreo_core.formats.meshfiles import read_mesh, write_obj
from rreo_core.outline import polygon_area

REAL = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "real"
needs_real = pytest.mark.skipif(not REAL.is_dir(), reason=f"real test data folder {REAL} is absent")
ROOT = Path(__file__).resolve().parents[1]


def _has_cad():
    if os.environ.get("CI", "").lower() == "true":
        return True  # mandatory in CI: the tests fail instead of skipping
    try:
        import OCP  # noqa: F401
    except ImportError:
        return False
    return True


needs_cad = pytest.mark.skipif(not _has_cad(), reason="CadQuery/OCP is not installed (pip install rreo[cad])")

#: Relative accuracy required of an exact development (edge lengths, flat vs 3D).
EXACT_REL = 1e-6


# ----------------------------------------------------------------------------- helpers
def obj_text(v, tris=(), quads=()):
    """OBJ text with full precision; values are written as given (NaN, inf, bad indices)."""
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in np.asarray(v, dtype=float).tolist()]
    lines += ["f " + " ".join(str(int(i) + 1) for i in el) for el in list(tris) + list(quads)]
    return "\n".join(lines) + "\n"


def put(path, content):
    path = Path(path)
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    return str(path)


def grid(nx, ny, f=lambda x, y: 0 * x, sx=10.0, sy=10.0):
    """(n, 3) vertices and (q, 4) CCW quads of a grid z = f(x, y)."""
    x, y = np.meshgrid(np.linspace(0, sx, nx + 1), np.linspace(0, sy, ny + 1))
    v = np.stack([x.ravel(), y.ravel(), f(x, y).ravel()], axis=1)
    ids = np.arange((nx + 1) * (ny + 1)).reshape(ny + 1, nx + 1)
    q = np.stack([ids[:-1, :-1], ids[:-1, 1:], ids[1:, 1:], ids[1:, :-1]], axis=-1).reshape(-1, 4)
    return v, q


def cylinder_grid(R=30.0, phi=2.0, H=20.0, nu=16, nv=5):
    """A cylinder patch (exactly developable quads) and its vertices / quads."""
    a, y = np.meshgrid(np.linspace(0, phi, nu + 1), np.linspace(0, H, nv + 1))
    v = np.stack([R * np.sin(a.ravel()), y.ravel(), R * np.cos(a.ravel())], axis=1)
    _, q = grid(nu, nv)
    return v, q[:, ::-1]


def tube(R=20.0, H=30.0, nu=24, nv=6):
    """A full cylinder open at both ends: two boundary loops, needs a cut to develop."""
    a = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    A, Y = np.meshgrid(a, np.linspace(0, H, nv + 1))
    v = np.stack([R * np.cos(A.ravel()), Y.ravel(), R * np.sin(A.ravel())], axis=1)
    ids = np.arange(nu * (nv + 1)).reshape(nv + 1, nu)
    nxt = np.roll(ids, -1, axis=1)
    q = np.stack([ids[:-1], nxt[:-1], nxt[1:], ids[1:]], axis=-1).reshape(-1, 4)
    return v, q


def edge_lengths(v, tris, quads):
    """Lengths of every element edge, (e,) in a fixed order."""
    out = []
    for el in (np.asarray(tris, dtype=int).reshape(-1, 3), np.asarray(quads, dtype=int).reshape(-1, 4)):
        if len(el):
            out.append(np.linalg.norm(v[np.roll(el, -1, axis=1)] - v[el], axis=2).ravel())
    return np.concatenate(out)


def run(capsys, *args):
    """Run the CLI in-process: (exit status, stderr). Asserts the one-line, no-traceback rule."""
    code = main([str(a) for a in args])
    err = capsys.readouterr().err
    return code, err


def one_line(err):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}:\n{err}"
    assert "Traceback" not in err
    return lines[0]


def assert_nothing_written(folder, before, allowed=()):
    """No file in ``folder`` was added (except ``allowed``), removed or changed; no temp file."""
    after = {p.name: p.read_bytes() for p in Path(folder).iterdir() if p.is_file()}
    assert set(after) - set(allowed) == set(before), f"files changed: {set(after) ^ set(before)}"
    for name, data in before.items():
        assert after[name] == data, f"{name} was modified"
    assert not list(Path(folder).glob("*.part")) and not list(Path(folder).glob(".*.part"))


def snapshot(folder):
    return {p.name: p.read_bytes() for p in Path(folder).iterdir() if p.is_file()}


def expect_refused(capsys, tmp_path, inp, *words, status=2, extra=()):
    """Run ``rreo flatten inp`` with every output; a pre-existing DXF must survive unchanged."""
    out = tmp_path / "out"
    out.mkdir(exist_ok=True)
    old = b"previous blank, must survive\n"
    (out / "blank.dxf").write_bytes(old)
    before = snapshot(out)
    code, err = run(capsys, "flatten", inp, "-o", out / "blank.dxf", "--json", out / "m.json",
                    "--mesh-out", out / "flat.obj", "--surface-out", out / "surf.obj", "--quiet", *extra)
    line = one_line(err)
    assert code == status, line
    for w in words:
        assert w.lower() in line.lower(), f"{w!r} not in {line!r}"
    # a blank that failed its quality check still reports why in the JSON (and only there)
    assert_nothing_written(out, before, allowed={"m.json"} if status == 3 else ())
    if status == 3:
        m = json.loads((out / "m.json").read_text())
        assert m["ok"] is False and m["certificate"]["failures"]
    return line


def flatten_ok(capsys, tmp_path, inp, *extra):
    """Run a flatten that must succeed; returns (stderr, metrics, flat mesh, surface mesh, loops)."""
    o = tmp_path / "o"
    o.mkdir(exist_ok=True)
    code, err = run(capsys, "flatten", inp, "-o", o / "b.dxf", "--json", o / "m.json", "--mesh-out",
                    o / "flat.obj", "--surface-out", o / "surf.obj", *extra)
    assert code == 0, err
    assert "Traceback" not in err
    m = json.loads((o / "m.json").read_text())
    assert m["ok"] is True
    return err, m, read_mesh(o / "flat.obj"), read_mesh(o / "surf.obj"), read_dxf_loops(o / "b.dxf")


def assert_exact(flat, surf, rel=EXACT_REL):
    """Flat and surface OBJ: same elements; every flat edge as long as on the surface."""
    np.testing.assert_array_equal(flat.triangles, surf.triangles)
    np.testing.assert_array_equal(flat.quads, surf.quads)
    assert np.all(flat.vertices[:, 2] == 0)
    l2 = edge_lengths(flat.vertices, flat.triangles, flat.quads)
    l3 = edge_lengths(surf.vertices, surf.triangles, surf.quads)
    err = np.abs(l2 / l3 - 1).max()
    assert err < rel, f"edge length relative error {err:.3g}"


def subprocess_cli(*args, cwd=None, timeout=120):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "rreo_core.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=timeout)


# ----------------------------------------------------------------------------- unreadable files
def test_empty_file(capsys, tmp_path):
    expect_refused(capsys, tmp_path, put(tmp_path / "empty.obj", ""), "empty.obj", "empty")


def test_garbage_text(capsys, tmp_path):
    p = put(tmp_path / "junk.obj", "hello world\nthis is not a mesh\nf a b c\n")
    expect_refused(capsys, tmp_path, p, "junk.obj", "line")


def test_garbage_bytes_stl(capsys, tmp_path):
    p = put(tmp_path / "junk.stl", bytes(np.random.default_rng(0).integers(0, 256, 777, dtype=np.uint8)))
    expect_refused(capsys, tmp_path, p, "junk.stl")


def test_garbage_bytes_obj(capsys, tmp_path):
    p = put(tmp_path / "junk.obj", b"\x00\xff\xfe\x81" * 100)
    expect_refused(capsys, tmp_path, p, "junk.obj")


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_non_finite_coordinates(capsys, tmp_path, bad):
    v, q = grid(2, 2)
    text = obj_text(v, quads=q).replace("v 5.0 5.0 0.0", f"v 5.0 {bad} 0.0")
    assert bad in text
    line = expect_refused(capsys, tmp_path, put(tmp_path / "nan.obj", text), "nan.obj")
    assert "nan" in line.lower() or "finite" in line.lower()


def test_face_index_out_of_range(capsys, tmp_path):
    v, q = grid(2, 2)
    p = put(tmp_path / "idx.obj", obj_text(v, tris=[[0, 1, 42]]))
    expect_refused(capsys, tmp_path, p, "idx.obj", "43")


def test_repeated_index_in_an_element(capsys, tmp_path):
    v, _ = grid(1, 1)
    p = put(tmp_path / "rep.obj", obj_text(v, tris=[[0, 1, 2], [0, 2, 2]]))
    expect_refused(capsys, tmp_path, p, "rep.obj", "repeat")


def test_truncated_obj_face_line(capsys, tmp_path):
    v, q = grid(2, 2)
    p = put(tmp_path / "cut.obj", obj_text(v, quads=q) + "f 1\n")
    expect_refused(capsys, tmp_path, p, "cut.obj", "line")


# ----------------------------------------------------------------------------- topology
def test_non_manifold_edge_names_the_two_vertices(capsys, tmp_path):
    v = [[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1]]
    p = put(tmp_path / "fin.obj", obj_text(v, tris=[[0, 1, 2], [1, 0, 3], [0, 1, 4]]))
    expect_refused(capsys, tmp_path, p, "non-manifold edge", "vertices 0 and 1")


def test_bow_tie_vertex_is_split_into_two_parts(capsys, tmp_path):
    """Two patches touching at a corner are valid geometry (issue 18): each becomes its own part."""
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [-1, 0, 0], [-1, -1, 0]]) * 10.0
    p = put(tmp_path / "bowtie.obj", obj_text(v, tris=[[0, 1, 2], [0, 3, 4]]))
    code, err = run(capsys, "flatten", p, "-o", tmp_path / "b.dxf", "--json", tmp_path / "m.json")
    assert code == 0, err
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["n_parts"] == 2 and any("split 1 vertex" in w for w in m["warnings"])


def test_closed_tetrahedron(capsys, tmp_path):
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
    p = put(tmp_path / "tet.obj", obj_text(v, tris=[[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]))
    expect_refused(capsys, tmp_path, p, "closed", "cut", extra=("--seams", "none"))


def test_closed_cube_of_quads(capsys, tmp_path):
    v = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=float)
    q = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    p = put(tmp_path / "cube.obj", obj_text(v, quads=q))
    expect_refused(capsys, tmp_path, p, "closed", "cut", extra=("--seams", "none"))


@needs_real
@pytest.mark.parametrize("name", ["libigl__decimated-max.obj", "libigl__3holes.off"])
def test_real_closed_surfaces(capsys, tmp_path, name):
    expect_refused(capsys, tmp_path, str(REAL / name), "closed", "cut", extra=("--seams", "none"))


@needs_real
def test_real_wheel_rim_is_non_manifold(capsys, tmp_path):
    expect_refused(capsys, tmp_path, str(REAL / "dynaexamples__ssd_wheel_rim.k"), "non-manifold edge",
                   "between vertices")


def test_generated_tube_needs_a_cut(capsys, tmp_path):
    v, q = tube()
    line = expect_refused(capsys, tmp_path, put(tmp_path / "tube.obj", obj_text(v, quads=q)), "quality",
                          "cut", status=3, extra=("--seams", "none"))  # seams=auto opens it (test_cuts)
    assert "--force" in line


@needs_real
def test_real_nastran_cylinder_needs_a_cut(capsys, tmp_path):
    expect_refused(capsys, tmp_path, str(REAL / "vega-cnes__cyl_sol105.bdf"), "quality", "cut", status=3,
                   extra=("--seams", "none"))


# ----------------------------------------------------------------------------- tolerated and repaired
def _attach_on_boundary(v, q, c):
    """Add a triangle on a boundary edge ``a -> b`` of quad 0, third corner ``c(pa, pb)``."""
    el = np.asarray(q)
    e = np.stack([el, np.roll(el, -1, axis=1)], axis=-1).reshape(-1, 2)
    key = np.sort(e, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    a, b = e[np.flatnonzero(cnt[inv.ravel()] == 1)[0]]  # the first boundary edge, quad 0's
    v = np.vstack([v, c(v[a], v[b])])
    return v, [[b, a, len(v) - 1]]


def test_disconnected_patches_are_two_parts(capsys, tmp_path):
    v1, q1 = grid(3, 2)
    v2, q2 = cylinder_grid()
    v = np.vstack([v1, v2 + [100.0, 0, 0]])
    q = np.vstack([q1, q2 + len(v1)])
    err, m, flat, surf, loops = flatten_ok(capsys, tmp_path, put(tmp_path / "two.obj", obj_text(v, quads=q)))
    assert m["n_parts"] == 2
    outer = [pts for layer, pts in loops if layer == "CUT_OUTER"]
    assert len(outer) == 2 and not [1 for layer, _ in loops if layer == "CUT_INNER"]
    # the plane keeps its 10 x 10 mm, the cylinder its arc length 60 x 20 mm (chords)
    areas = sorted(abs(polygon_area(p)) for p in outer)
    chord = 2 * 30.0 * np.sin(1.0 / 16)
    assert areas == pytest.approx(sorted([100.0, 16 * chord * 20.0]), rel=1e-6)
    assert "separate" in err
    assert_exact(flat, surf)


def _interior_cap(v, q):
    """Triangulate ``q`` and put a zero-area triangle into an interior edge (a T-junction cap)."""
    from rreo_core import SurfaceMesh

    t = SurfaceMesh(v, quads=q).triangulated().triangles
    e = np.stack([t, np.roll(t, -1, axis=1)], axis=-1).reshape(-1, 2)
    rev = {tuple(x): i // 3 for i, x in enumerate(e.tolist())}  # directed edge -> triangle
    i = next(i for i, (a, b) in enumerate(e.tolist()) if (b, a) in rev)
    a, b = e[i]
    t1 = i // 3
    c = t[t1][(t[t1] != a) & (t[t1] != b)][0]
    m = len(v)
    v = np.vstack([v, 0.5 * (v[a] + v[b])])  # the midpoint of edge a-b: the cap has zero area
    t = np.vstack([np.delete(t, t1, axis=0), [[a, m, c], [m, b, c], [a, b, m]]])
    return v, t


def test_zero_area_cap_inside_is_removed_with_warning(capsys, tmp_path):
    v, t = _interior_cap(*cylinder_grid())
    err, m, flat, surf, _ = flatten_ok(capsys, tmp_path, put(tmp_path / "cap.obj", obj_text(v, t)))
    assert any("zero-area" in w for w in m["warnings"]), m["warnings"]
    assert "warning" in err
    assert_exact(flat, surf)
    assert m["area_2d"] == pytest.approx(m["area_3d"], rel=EXACT_REL)


def test_zero_area_ear_on_the_boundary_is_dropped(capsys, tmp_path):
    v, q = cylinder_grid()
    v, t = _attach_on_boundary(v, q, lambda a, b: 0.5 * (a + b))
    err, m, flat, surf, _ = flatten_ok(capsys, tmp_path, put(tmp_path / "ear.obj", obj_text(v, t, q)))
    assert m["warnings"]
    assert m["area_2d"] == pytest.approx(m["area_3d"], rel=1e-6)


def test_needle_element_tolerated_with_warning(capsys, tmp_path):
    v, q = cylinder_grid()
    v, t = _attach_on_boundary(v, q, lambda a, b: a + 1e-8 * (b - a) + [0, -1e-8, 0])
    err, m, flat, surf, _ = flatten_ok(capsys, tmp_path, put(tmp_path / "needle.obj", obj_text(v, t, q)))
    assert m["warnings"], "a needle element must be reported"
    assert m["area_2d"] == pytest.approx(m["area_3d"], rel=1e-6)


def test_flipped_halves_are_reoriented(capsys, tmp_path):
    v, q = cylinder_grid()
    q = q.copy()
    q[::2] = q[::2, ::-1]  # every other element reversed: inconsistent orientation
    err, m, flat, surf, _ = flatten_ok(capsys, tmp_path, put(tmp_path / "flip.obj", obj_text(v, quads=q)))
    assert any("orient" in w for w in m["warnings"]), m["warnings"]
    assert_exact(flat, surf)
    assert m["flipped"] == 0


def test_strongly_non_planar_quad_is_split_with_warning(capsys, tmp_path):
    # corner 2 lifted by 6 mm on a 10 mm square: folded by ~40 degrees along a diagonal
    v = np.array([[0, 0, 0], [10, 0, 0], [10, 10, 6], [0, 10, 0]], dtype=float)
    err, m, flat, surf, loops = flatten_ok(capsys, tmp_path, put(tmp_path / "warp.obj", obj_text(v, quads=[[0, 1, 2, 3]])))
    assert any("non-planar" in w for w in m["warnings"]), m["warnings"]
    # two triangles that share a diagonal unfold exactly
    assert len(surf.triangles) == 2 and len(surf.quads) == 0
    assert_exact(flat, surf)
    assert m["flipped"] == 0 and len(loops) == 1


def test_bow_tie_quad_is_refused(capsys, tmp_path):
    # corners in crossing order: the quad's edges 0-1 and 2-3 cross (a self-intersecting element)
    v = [[0, 0, 0], [10, 10, 0], [10, 0, 0], [0, 10, 0]]
    p = put(tmp_path / "bowq.obj", obj_text(v, quads=[[0, 1, 2, 3]]))
    code, err = run(capsys, "flatten", p, "-o", tmp_path / "b.dxf", "--quiet")
    line = one_line(err)
    assert code in (2, 3), line
    assert "quad" in line.lower() or "quality" in line.lower()
    assert not (tmp_path / "b.dxf").exists()


def test_huge_offset_is_still_exact(capsys, tmp_path):
    v, q = cylinder_grid()
    v = v + [1e7, -1e7, 1e7]
    err, m, flat, surf, _ = flatten_ok(capsys, tmp_path, put(tmp_path / "far.obj", obj_text(v, quads=q)))
    assert_exact(flat, surf)
    assert m["area_2d"] == pytest.approx(m["area_3d"], rel=EXACT_REL)


@pytest.mark.parametrize("tolerance", [[], ["--tolerance", "0"]])
def test_micro_scale_part_is_still_exact(capsys, tmp_path, tolerance):
    v, q = cylinder_grid()
    v = v * (1e-4 / 60.0)  # a 1e-4 mm part: the default 0.01 mm DXF tolerance is capped to its size
    err, m, flat, surf, loops = flatten_ok(capsys, tmp_path, put(tmp_path / "tiny.obj", obj_text(v, quads=q)),
                                           *tolerance)
    assert_exact(flat, surf)
    assert m["area_2d"] == pytest.approx(m["area_3d"], rel=EXACT_REL)
    # every boundary vertex lies on a straight chord: nothing is lost even when simplified
    assert abs(polygon_area(loops[0][1])) == pytest.approx(m["area_3d"], rel=EXACT_REL)
    diag = np.hypot(*np.ptp(flat.vertices[:, :2], axis=0))
    expected = 0.0 if tolerance else 1e-3 * diag
    assert m["dxf"]["tolerance"] == pytest.approx(expected, rel=1e-6)


def test_single_triangle_is_exact(capsys, tmp_path):
    v = [[1.0, 2.0, 3.0], [4.0, 6.0, 3.0], [1.0, 2.0, 8.0]]  # edges 5, 5, sqrt(50)
    err, m, flat, surf, loops = flatten_ok(capsys, tmp_path, put(tmp_path / "one.obj", obj_text(v, tris=[[0, 1, 2]])))
    assert_exact(flat, surf, rel=1e-14)
    assert abs(polygon_area(loops[0][1])) == pytest.approx(12.5, rel=1e-12)
    assert m["flipped"] == 0


# ----------------------------------------------------------------------------- CAD input
@needs_cad
def test_truncated_step(capsys, tmp_path):
    v = "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('x'),'2;1');\nENDSEC;\nDATA;\n#1=CARTESIAN_POINT('',(0.,0."
    expect_refused(capsys, tmp_path, put(tmp_path / "cut.step", v), "cut.step", "truncated")


@needs_cad
@needs_real
def test_face_number_out_of_range(capsys, tmp_path):
    expect_refused(capsys, tmp_path, str(REAL / "machina-labs__application_engineer_hw_2.stp"),
                   "face 99 does not exist: the part has 16 faces", extra=("--faces", "99"))


def _damaged_copy(tmp_path, name, how):
    """A tmp copy of a real CAD file with 4 KB of NUL bytes in its middle, or 40 lines in its
    middle with their bytes shuffled (a garbled entity range)."""
    data = (REAL / name).read_bytes()
    if how == "nul":
        mid = len(data) // 2
        data = data[:mid] + b"\0" * 4096 + data[mid + 4096 :]
    else:
        lines = data.split(b"\n")
        rng = np.random.default_rng(1)
        mid = len(lines) // 2
        for i in range(mid, mid + 40):
            lines[i] = bytes(rng.permutation(np.frombuffer(lines[i], dtype=np.uint8)))
        data = b"\n".join(lines)
    return put(tmp_path / f"{how}_{name}", data)


@needs_cad
@needs_real
@pytest.mark.parametrize("how", ["nul", "garbled"])
@pytest.mark.parametrize("name", ["machina-labs__application_engineer_hw_2.stp", "occt-testdata__PRO20359-L12.igs"])
def test_damaged_cad_file_is_refused(capsys, tmp_path, name, how):
    """Issue 18 item 2: the damaged copy used to load with faces missing and the others
    renumbered (exit 0, a meaningless blank, ``warnings: []``)."""
    line = expect_refused(capsys, tmp_path, _damaged_copy(tmp_path, name, how), "is damaged", "renumbered",
                          "export it again")
    assert "read error" in line


@needs_cad
@needs_real
def test_damaged_step_is_refused_by_load_shape(tmp_path):
    from rreo_core.cad import count_faces, load_shape
    from rreo_core.errors import CadError

    name = "machina-labs__application_engineer_hw_2.stp"
    assert count_faces(load_shape(REAL / name)) == 16  # the intact file: no damage reported
    with pytest.raises(CadError, match=r"(?i)line \d+.*not translated"):
        load_shape(_damaged_copy(tmp_path, name, "nul"))


@needs_cad
@needs_real
@pytest.mark.parametrize("sel, word", [("1-2000000000", "face 2000000000 does not exist"),
                                       ("3,17", "face 17 does not exist"), ("0-3", "face 0 does not exist")])
def test_face_range_checked_before_expansion(capsys, tmp_path, sel, word):
    """Issue 18 item 8: ``--faces 1-2000000000`` was expanded first (MemoryError or 14 s)."""
    line = expect_refused(capsys, tmp_path, str(REAL / "machina-labs__application_engineer_hw_2.stp"), word,
                          "the largest face number is 16", extra=("--faces", sel))
    assert "16 faces" in line


def test_parse_face_list_bounds():
    from rreo_core.cad.shapes import MAX_FACE_NUMBER, parse_face_list
    from rreo_core.errors import CadError

    assert parse_face_list("Face1, 3;5-7", 7) == [1, 3, 5, 6, 7]
    with pytest.raises(CadError, match="face 8 does not exist: the part has 7 faces"):
        parse_face_list("1-8", 7)
    with pytest.raises(CadError, match=f"at most {MAX_FACE_NUMBER}"):
        parse_face_list(f"1-{10 * MAX_FACE_NUMBER}")  # no count given: bounded all the same


def _tee_step(path):
    """Three planar faces sewn along one edge (a plate with a rib standing on it), as STEP."""
    import cadquery as cq
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Sewing

    quads = [[(0, 0, 0), (20, 0, 0), (20, 20, 0), (0, 20, 0)], [(0, 0, 0), (-20, 0, 0), (-20, 20, 0), (0, 20, 0)],
             [(0, 0, 0), (0, 20, 0), (0, 20, 15), (0, 0, 15)]]
    sew = BRepBuilderAPI_Sewing(1e-6, True, True, True, True)  # the last True: non-manifold edges kept
    for q in quads:
        sew.Add(cq.Face.makeFromWires(cq.Wire.makePolygon(q, close=True)).wrapped)
    sew.Perform()
    cq.exporters.export(cq.Shape.cast(sew.SewedShape()), str(path))
    return str(path)


@needs_cad
def test_cad_topology_error_names_faces_edges_and_a_position(capsys, tmp_path):
    """Issue 18 item 9: a CAD user was told about "non-manifold edge between vertices 58 and 87"."""
    from rreo_core.cad import load_shape
    from rreo_core.cad.shapes import face_map

    step = _tee_step(tmp_path / "tee.step")
    line = expect_refused(capsys, tmp_path, step, "Face1, Face2, Face3 all meet at Edge", "at (0, 10, 0) mm",
                          "--faces")
    assert "vertices" not in line
    # the edge named is the one the three faces share, in FreeCAD's EdgeN numbering
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
    from OCP.TopExp import TopExp
    from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape

    shape = load_shape(step)
    k = int(line.split("at Edge")[1].split()[0])
    ef = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, ef)
    assert ef.FindFromIndex(k).Size() == 3 and face_map(shape).Extent() == 3
    code, err = run(capsys, "flatten", step, "--faces", "1,3", "-o", tmp_path / "two.dxf", "--quiet")
    assert code == 0, err  # two of the faces are a valid selection
    # the CadQuery API says it in the same terms
    import rreo_core.cad.cadquery as rc
    from rreo_core.errors import CadError

    with pytest.raises(CadError, match="all meet at Edge") as info:
        rc.flatten_faces(step)
    assert "vertices" not in str(info.value)


@pytest.mark.parametrize("name, text", [
    ("big.obj", "v 0 0 0\nv 1e300 0 0\nv 0 1e300 0\nf 1 2 3\n"),
    ("big.stl", "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1e300 0 0\nvertex 0 1 0\n"
                "endloop\nendfacet\nendsolid a\n"),
    ("big.off", "OFF\n3 1 0\n0 0 0\n-1e200 0 0\n0 1 0\n3 0 1 2\n"),
])  # fmt: skip
def test_huge_coordinates_are_said_as_such(capsys, tmp_path, name, text):
    """Coordinates near 1e300 said "the weld tolerance must be a finite number >= 0, got inf"."""
    line = expect_refused(capsys, tmp_path, put(tmp_path / name, text), name, "vertex 1 has the coordinate",
                          "no part is that large")
    assert "weld" not in line


def test_huge_coordinates_through_the_api():
    from rreo_core.errors import MeshError
    from rreo_core.mesh import MAX_COORDINATE, SurfaceMesh

    SurfaceMesh([[0, 0, 0], [MAX_COORDINATE, 0, 0], [0, 1, 0]], [[0, 1, 2]])  # at the limit: accepted
    with pytest.raises(MeshError, match="vertex 2 has the coordinate"):
        SurfaceMesh([[0, 0, 0], [1, 0, 0], [0, -1e300, 0]], [[0, 1, 2]])


@pytest.mark.parametrize("which", ["input", "output"])
def test_path_longer_than_path_max_says_so(capsys, tmp_path, which):
    deep = str(tmp_path) + "/" + "/".join(["d" * 200] * 25)  # 5000 characters, more than PATH_MAX
    v, q = grid(1, 1)
    good = put(tmp_path / "ok.obj", obj_text(v, quads=q))
    args = (deep + "/x.obj", "-o", tmp_path / "b.dxf") if which == "input" else (good, "-o", deep + "/b.dxf")
    code, err = run(capsys, "flatten", *args)
    line = one_line(err)
    assert code == 2
    assert "File name too long" in line and "for a path" in line and "does not exist" not in line
    assert len(line) < 600  # the path is shown shortened


@needs_cad
@needs_real
def test_step_cut_short_with_a_forged_end_marker(capsys, tmp_path):
    """Hostile trial: OCC's reader refused it and the message was "reader status IFSelect_RetFail"."""
    data = (REAL / "machina-labs__application_engineer_hw_2.stp").read_bytes()
    p = put(tmp_path / "cut.stp", data[: int(len(data) * 0.6)] + b"\nEND-ISO-10303-21;\n")
    expect_refused(capsys, tmp_path, p, "cut.stp", "damaged", "export it again")


def test_mesh_error_after_reading_names_the_file(capsys, tmp_path):
    """Hostile trial: a part of 1e-300 mm was refused by the weld without naming the file."""
    p = put(tmp_path / "tiny.obj", "v 0 0 0\nv 1e-300 0 0\nv 1e-300 1e-300 0\nv 0 1e-300 0\nf 1 2 3 4\n")
    expect_refused(capsys, tmp_path, p, "tiny.obj:", "units")


def test_size_limit_message_has_real_numbers(capsys, tmp_path, monkeypatch):
    """Hostile trial: RREO_MAX_INPUT_MB=0.001 said "is 0 MB, over the 0 MB limit"."""
    monkeypatch.setenv("RREO_MAX_INPUT_MB", "0.001")
    v, q = grid(8, 8)
    line = expect_refused(capsys, tmp_path, put(tmp_path / "g.obj", obj_text(v, quads=q)), "RREO_MAX_INPUT_MB")
    assert "over the 0.001 MB limit" in line and " 0 MB" not in line


def test_input_name_that_reads_as_an_option(capsys, tmp_path, monkeypatch):
    """Hostile trial: ``rreo flatten -x.obj`` said "the following arguments are required: INPUT"."""
    v, q = grid(2, 2)
    put(tmp_path / "-x.obj", obj_text(v, quads=q))
    monkeypatch.chdir(tmp_path)
    code, err = run(capsys, "flatten", "-x.obj", "-o", "b.dxf")
    assert code == 2 and "write it as ./-x.obj" in one_line(err)
    code, err = run(capsys, "flatten", "./-x.obj", "-o", "b.dxf", "--quiet")
    assert code == 0 and (tmp_path / "b.dxf").is_file()


# ----------------------------------------------------------------------------- paths
def test_unknown_extension(capsys, tmp_path):
    """An unknown extension is read by its content where that is unambiguous (and said), else refused."""
    v, q = grid(1, 1)
    err, m, *_ = flatten_ok(capsys, tmp_path, put(tmp_path / "mesh.xyz", obj_text(v, quads=q)))
    assert "mesh.xyz holds a Wavefront OBJ file (unknown extension .xyz)" in m["warnings"][0]
    p = put(tmp_path / "points.xyz", "1 2 3\n4 5 6\n")
    expect_refused(capsys, tmp_path, p, "points.xyz", "extension", ".obj")


def test_missing_input(capsys, tmp_path):
    expect_refused(capsys, tmp_path, str(tmp_path / "nope.obj"), "nope.obj", "does not exist")


def test_input_is_a_folder(capsys, tmp_path):
    (tmp_path / "d.obj").mkdir()
    expect_refused(capsys, tmp_path, str(tmp_path / "d.obj"), "folder")


def test_missing_output_folder(capsys, tmp_path):
    v, q = grid(1, 1)
    p = put(tmp_path / "sq.obj", obj_text(v, quads=q))
    before = snapshot(tmp_path)
    code, err = run(capsys, "flatten", p, "-o", tmp_path / "no" / "such" / "b.dxf")
    line = one_line(err)
    assert code == 2 and "does not exist" in line and "folder" in line
    assert_nothing_written(tmp_path, before)
    assert not (tmp_path / "no").exists()


@pytest.mark.parametrize("opt", ["--surface-out", "--mesh-out"])
def test_output_equal_to_input_is_refused(capsys, tmp_path, opt):
    v, q = grid(1, 1)
    p = put(tmp_path / "sq.obj", obj_text(v, quads=q))
    before = snapshot(tmp_path)
    code, err = run(capsys, "flatten", p, "-o", tmp_path / "b.dxf", opt, p)
    line = one_line(err)
    assert code == 2 and "input" in line and "overwrite" in line
    assert_nothing_written(tmp_path, before)


def test_output_equal_to_input_through_another_spelling(capsys, tmp_path, monkeypatch):
    v, q = grid(1, 1)
    p = put(tmp_path / "sq.obj", obj_text(v, quads=q))
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    code, err = run(capsys, "flatten", p, "-o", "b.dxf", "--mesh-out", "./sub/../sq.obj")
    assert code == 2 and "input" in one_line(err)
    assert_nothing_written(tmp_path, before)


@pytest.mark.parametrize(
    "outputs, word",
    [
        (["--mesh-out", "x.obj", "--surface-out", "x.obj"], "same"),
        (["-o", "b.txt"], ".dxf"),
        (["-o", "b.dxf", "--report", "r.jpg"], ".png"),
        ([], "-o"),
    ],
)
def test_bad_output_names(capsys, tmp_path, monkeypatch, outputs, word):
    v, q = grid(1, 1)
    p = put(tmp_path / "sq.obj", obj_text(v, quads=q))
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    code, err = run(capsys, "flatten", p, *outputs)
    assert code == 2 and word in one_line(err)
    assert_nothing_written(tmp_path, before)


# ----------------------------------------------------------------------------- options
@pytest.mark.parametrize(
    "opts, words",
    [
        (["--nu", "1.0"], ["nu", "(-1, 1)"]),
        (["--nu", "-1.0"], ["nu"]),
        (["--theta", "0"], ["theta", "(0, 1]"]),
        (["--theta", "1.5"], ["theta"]),
        (["--max-iter", "-1"], ["max-iter", "-1"]),
        (["--max-iter", "ten"], ["max-iter", "ten"]),
        (["--tol", "0"], ["tol", "positive"]),
        (["--tolerance", "-1"], ["tolerance"]),
        (["--frobnicate"], ["unrecognized", "--frobnicate"]),
        (["--units", "furlong"], ["--units", "furlong"]),
        (["--dxf-version", "R14"], ["R14"]),
        (["--faces", "1"], ["--faces", "CAD"]),
    ],
)
def test_bad_options(capsys, tmp_path, opts, words):
    v, q = cylinder_grid()
    p = put(tmp_path / "c.obj", obj_text(v, quads=q))
    line = expect_refused(capsys, tmp_path, p, *words, extra=opts)
    assert "--help" in line or "rreo" in line


def test_no_command_is_usage_error(capsys):
    code = main([])
    err = capsys.readouterr().err
    assert code == 2 and "usage" in err.lower()


# ----------------------------------------------------------------------------- --force
def test_force_writes_the_failing_blank_and_exits_3(capsys, tmp_path):
    v, q = tube()
    p = put(tmp_path / "tube.obj", obj_text(v, quads=q))
    code, err = run(capsys, "flatten", p, "-o", tmp_path / "b.dxf", "--json", tmp_path / "m.json", "--force",
                    "--seams", "none", "--quiet")
    line = one_line(err)
    assert code == 3 and "DXF written anyway" in line
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["ok"] is False and m["certificate"]["ok"] is False
    assert m["certificate"]["failures"] and any("cut" in f for f in m["certificate"]["failures"])
    assert read_dxf_loops(tmp_path / "b.dxf")


def test_failing_blank_without_force_writes_json_but_no_dxf(capsys, tmp_path):
    v, q = tube()
    p = put(tmp_path / "tube.obj", obj_text(v, quads=q))
    code, err = run(capsys, "flatten", p, "-o", tmp_path / "b.dxf", "--json", tmp_path / "m.json",
                    "--mesh-out", tmp_path / "f.obj", "--seams", "none", "--quiet")
    assert code == 3 and "no DXF written" in one_line(err)
    assert not (tmp_path / "b.dxf").exists() and not (tmp_path / "f.obj").exists()
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["ok"] is False and m["certificate"]["failures"]


# ----------------------------------------------------------------------------- real exit codes
@pytest.mark.parametrize(
    "make, status, word",
    [
        (lambda d: put(d / "empty.obj", ""), 2, "empty"),
        (lambda d: str(d / "missing.stl"), 2, "does not exist"),
        (lambda d: put(d / "tet.obj", obj_text([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
                                                tris=[[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])), 2, "closed"),
        (lambda d: put(d / "tube.obj", obj_text(*tube()[:1], quads=tube()[1])), 3, "cut"),
    ],
)
def test_real_exit_status_in_a_subprocess(tmp_path, make, status, word):
    inp = make(tmp_path)
    before = snapshot(tmp_path)
    r = subprocess_cli("flatten", inp, "-o", tmp_path / "b.dxf", "--json", tmp_path / "m.json", "--seams", "none",
                       "--quiet")
    assert r.returncode == status, r.stderr
    line = one_line(r.stderr)
    assert word in line.lower()
    assert r.stdout == ""
    written = set(snapshot(tmp_path)) - set(before)
    assert written <= {"m.json"} and (status == 3 or not written)


def test_unknown_option_in_a_subprocess(tmp_path):
    r = subprocess_cli("flatten", "x.obj", "--frobnicate")
    assert r.returncode == 2
    assert "--frobnicate" in one_line(r.stderr)


RUN_SLOW = os.environ.get("CI", "").lower() == "true" or os.environ.get("RREO_SLOW_TESTS") == "1"


@needs_real
@pytest.mark.slow
@pytest.mark.skipif(not RUN_SLOW, reason="slow (16 s to 5 min: 69k triangles that diverge): runs under CI=true "
                    "or RREO_SLOW_TESTS=1")
def test_scanned_bunny_is_not_a_blank(tmp_path):
    r = subprocess_cli("flatten", REAL / "common3d__stanford-bunny.obj", "-o", tmp_path / "b.dxf", "--json",
                       tmp_path / "m.json", "--units", "m", "--quiet", timeout=900)
    assert r.returncode == 3, r.stderr
    line = one_line(r.stderr)
    assert "quality" in line and "non-developable" in line and "cut" in line
    assert not (tmp_path / "b.dxf").exists()
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["ok"] is False and len(m["certificate"]["failures"]) >= 2
    assert f"and {len(m['certificate']['failures']) - 1} more failed checks: listed in" in line
