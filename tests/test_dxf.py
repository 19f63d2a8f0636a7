"""DXF output read back with ezdxf: units, layers, closed loops at Z = 0, areas, R12, atomicity."""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

ezdxf = pytest.importorskip("ezdxf")

from dxfread import read_dxf_loops  # noqa: E402
from rreo_core.formats.dxf import write_dxf  # noqa: E402
from rreo_core.errors import FileFormatError, InputError, OutputError  # noqa: E402
from rreo_core.mesh import SurfaceMesh  # noqa: E402
from rreo_core.outline import Loop, Outline, outline, polygon_area  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: Square 100 x 60 mm with holes of radius 10 and 15 mm as 400-gons.
W, H = 100.0, 60.0
HOLES = ((25.0, 30.0, 10.0), (70.0, 30.0, 15.0))
N_HOLE = 400


def ngon(cx, cy, r, n, clockwise=False):
    """Regular n-gon, (n, 2), counter-clockwise unless ``clockwise``."""
    t = 2 * np.pi * np.arange(n) / n
    p = np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)])
    return p[::-1].copy() if clockwise else p


def ngon_area(r, n):
    """Exact area of the regular n-gon inscribed in a circle of radius r."""
    return 0.5 * n * r**2 * np.sin(2 * np.pi / n)


def plate(part=0, offset=(0.0, 0.0)):
    sq = np.array([[0, 0], [W, 0], [W, H], [0, H]], dtype=float)
    loops = [Loop(sq, np.arange(4), True, part)]
    loops += [Loop(ngon(cx, cy, r, N_HOLE, clockwise=True), np.arange(N_HOLE), False, part) for cx, cy, r in HOLES]
    return Outline(tuple(loops)).translated(offset)


PLATE_AREA = W * H - sum(ngon_area(r, N_HOLE) for _, _, r in HOLES)


def polylines(doc):
    return list(doc.modelspace().query("LWPOLYLINE POLYLINE"))


def entity_points(e):
    """(k, 3) points of a written polyline, Z included."""
    if e.dxftype() == "LWPOLYLINE":
        xy = np.asarray(e.get_points("xy"), dtype=float)
        return np.column_stack([xy, np.full(len(xy), float(e.dxf.elevation))])
    return np.asarray([tuple(v) for v in e.points()], dtype=float)


def point_polygon_distance(p, poly):
    """Distance of each point p (k, 2) to the closed polygon poly (j, 2), (k,)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    d = b - a
    rel = p[:, None, :] - a[None]
    t = np.clip(np.einsum("pek,ek->pe", rel, d) / np.einsum("ek,ek->e", d, d), 0, 1)
    return np.linalg.norm(rel - t[..., None] * d[None], axis=2).min(axis=1)


def test_plate_with_holes_reads_back_in_mm_with_layers_and_exact_area(tmp_path):
    path = tmp_path / "plate.dxf"
    summary = write_dxf(path, plate(), tolerance=0)
    doc = ezdxf.readfile(path)
    assert doc.dxfversion == "AC1015"
    assert doc.header["$INSUNITS"] == 4
    assert doc.header["$MEASUREMENT"] == 1
    colours = {name: doc.layers.get(name).color for name in ("CUT_OUTER", "CUT_INNER", "MARK")}
    assert len(set(colours.values())) == 3
    ents = polylines(doc)
    assert [e.dxftype() for e in ents] == ["LWPOLYLINE"] * 3
    assert [e.dxf.layer for e in ents] == ["CUT_OUTER", "CUT_INNER", "CUT_INNER"]
    assert all(e.closed for e in ents)
    pts = [entity_points(e) for e in ents]
    assert all(np.all(p[:, 2] == 0) for p in pts)
    assert [len(p) for p in pts] == [4, N_HOLE, N_HOLE]
    area = sum(abs(polygon_area(p[:, :2])) * (1 if e.dxf.layer == "CUT_OUTER" else -1) for p, e in zip(pts, ents))
    assert area == pytest.approx(PLATE_AREA, rel=1e-9)
    assert summary["blank_area"] == pytest.approx(PLATE_AREA, rel=1e-9)
    assert [lp["n_points"] for lp in summary["loops"]] == [4, N_HOLE, N_HOLE]
    assert summary["n_outer"] == 1 and summary["n_inner"] == 2
    # hole centres survive exactly (no drift from writing)
    np.testing.assert_allclose(pts[1][:, :2].mean(axis=0), HOLES[0][:2], atol=1e-9)


def test_default_tolerance_keeps_area_and_shape(tmp_path):
    path = tmp_path / "plate.dxf"
    s = write_dxf(path, plate(), geometry="polyline")
    loops = read_dxf_loops(path)
    assert [lay for lay, _ in loops] == ["CUT_OUTER", "CUT_INNER", "CUT_INNER"]
    # each dropped point is within 0.01 mm of its chord, so the area moves by at most perimeter * tol
    perimeter = 2 * (W + H) + sum(2 * np.pi * r for _, _, r in HOLES)
    area = sum(polygon_area(p) for _, p in loops)  # holes come back clockwise: negative
    assert abs(area - PLATE_AREA) <= perimeter * 0.01
    assert abs(area - PLATE_AREA) / PLATE_AREA < 1e-3
    assert area == pytest.approx(s["blank_area"], rel=1e-12)
    for (cx, cy, r), (_, p) in zip(HOLES, loops[1:]):
        assert len(p) < N_HOLE
        # kept points are original points: exactly on the circle
        np.testing.assert_allclose(np.hypot(p[:, 0] - cx, p[:, 1] - cy), r, rtol=1e-12)


def test_default_geometry_writes_round_holes_as_circles_and_the_plate_as_four_lines(tmp_path):
    path = tmp_path / "plate.dxf"
    s = write_dxf(path, plate())
    doc = ezdxf.readfile(path)
    ents = list(doc.modelspace())
    assert [e.dxftype() for e in ents] == ["LWPOLYLINE", "CIRCLE", "CIRCLE"]
    assert [e.dxf.layer for e in ents] == ["CUT_OUTER", "CUT_INNER", "CUT_INNER"]
    assert ents[0].closed and len(ents[0]) == 4
    assert not any(b for *_, b in ents[0].get_points("xyseb"))
    assert doc.header["$INSUNITS"] == 4 and doc.header["$MEASUREMENT"] == 1
    for (cx, cy, r), c in zip(HOLES, ents[1:]):
        # the 400-gon's vertices are on the circle and its chords within 0.0004 mm of it
        assert np.hypot(c.dxf.center[0] - cx, c.dxf.center[1] - cy) <= 1e-9
        assert c.dxf.radius == pytest.approx(r, abs=0.01)
    assert [lp["kind"] for lp in s["loops"]] == ["polyline", "circle", "circle"]
    assert [lp["n_entities"] for lp in s["loops"]] == [4, 1, 1]
    assert all(lp["max_deviation"] <= 0.01 for lp in s["loops"])
    perimeter = 2 * (W + H) + sum(2 * np.pi * r for _, _, r in HOLES)
    back = read_dxf_loops(path)
    area = sum(polygon_area(p) for _, p in back)
    assert abs(area - PLATE_AREA) <= perimeter * 0.01
    assert area == pytest.approx(s["blank_area"], rel=1e-6)


@pytest.mark.parametrize("tol", [0.01, 0.001, 0.1])
def test_circle_simplified_within_tolerance(tmp_path, tol):
    r, n = 50.0, 2000
    circle = ngon(0, 0, r, n)
    path = tmp_path / "circle.dxf"
    s = write_dxf(path, Outline((Loop(circle, np.arange(n), True),)), tolerance=tol, geometry="polyline")
    ((layer, back),) = read_dxf_loops(path)
    assert layer == "CUT_OUTER"
    dev = point_polygon_distance(circle, back)
    assert dev.max() <= tol * (1 + 1e-9)
    assert s["loops"][0]["max_deviation"] == pytest.approx(dev.max(), abs=1e-9)
    # kept vertices lie on the circle, so each chord's sagitta is <= tol: at least this many
    # vertices; Douglas-Peucker bisects a circle, so it needs less than twice that
    min_vertices = np.pi / np.arccos(1 - tol / r)
    assert min_vertices <= len(back) <= 2 * min_vertices + 4
    assert len(back) < n
    assert s["loops"][0]["n_points"] == len(back)
    assert s["loops"][0]["n_points_original"] == n


def test_tolerance_zero_keeps_every_point(tmp_path):
    circle = ngon(0, 0, 50, 2000)
    write_dxf(tmp_path / "c.dxf", Outline((Loop(circle, np.arange(2000), True),)), tolerance=0)
    ((_, back),) = read_dxf_loops(tmp_path / "c.dxf")
    np.testing.assert_allclose(back, circle, rtol=0, atol=1e-12)


def test_r12_writes_closed_2d_polylines(tmp_path):
    path = tmp_path / "plate12.dxf"
    s = write_dxf(path, plate(), version="R12", tolerance=0)
    doc = ezdxf.readfile(path)
    assert doc.dxfversion == "AC1009"
    assert s["version"] == "R12"
    assert "$INSUNITS" not in doc.header  # not an R12 header variable
    assert len(doc.modelspace().query("LWPOLYLINE")) == 0
    ents = polylines(doc)
    assert [e.dxftype() for e in ents] == ["POLYLINE"] * 3
    assert all(e.is_closed and e.is_2d_polyline for e in ents)
    assert [e.dxf.layer for e in ents] == ["CUT_OUTER", "CUT_INNER", "CUT_INNER"]
    pts = [entity_points(e) for e in ents]
    assert all(np.all(p[:, 2] == 0) for p in pts)
    area = sum(polygon_area(p[:, :2]) for p in pts)
    assert area == pytest.approx(PLATE_AREA, rel=1e-9)
    assert len(doc.audit().errors) == 0


@pytest.mark.parametrize("version", ["R2000", "R12", "R2018"])
def test_audit_clean_after_reading_back(tmp_path, version):
    path = tmp_path / "a.dxf"
    write_dxf(path, [plate(0), plate(1, offset=(W + 10, 0))], version=version, labels=["A-1", "A-2"])
    doc = ezdxf.readfile(path)
    auditor = doc.audit()
    assert not auditor.has_errors, [str(e.message) for e in auditor.errors]
    assert len(auditor.fixes) == 0


def test_outline_of_a_real_mesh_with_a_hole(tmp_path):
    # planar annulus made of quads (outer radius 40, inner 15), its outline from the mesh
    nr, nt = 4, 64
    r = np.linspace(15, 40, nr + 1)
    t = 2 * np.pi * np.arange(nt) / nt
    rr, tt = np.meshgrid(r, t, indexing="ij")
    v = np.column_stack([(rr * np.cos(tt)).ravel(), (rr * np.sin(tt)).ravel(), np.zeros(rr.size)])
    i, j = np.meshgrid(np.arange(nr), np.arange(nt), indexing="ij")
    a = (i * nt + j).ravel()
    b = (i * nt + (j + 1) % nt).ravel()
    quads = np.column_stack([a, b, b + nt, a + nt])
    mesh = SurfaceMesh(v, quads=quads)
    out = outline(mesh, v[:, :2])
    path = tmp_path / "annulus.dxf"
    s = write_dxf(path, out, tolerance=0)
    loops = read_dxf_loops(path)
    assert [lay for lay, _ in loops] == ["CUT_OUTER", "CUT_INNER"]
    expected = ngon_area(40, nt) - ngon_area(15, nt)
    assert sum(polygon_area(p) for _, p in loops) == pytest.approx(expected, rel=1e-9)
    assert s["blank_area"] == pytest.approx(mesh.area(), rel=1e-9)


def test_several_parts_and_labels_inside_material(tmp_path):
    a = plate(0)
    b = plate(0, offset=(W + 20, 0))  # a second Outline: parts keyed by (outline, part)
    path = tmp_path / "two.dxf"
    s = write_dxf(path, [a, b], labels=["LEFT", "RIGHT"])
    assert [lp["part"] for lp in s["loops"]] == [0, 0, 0, 1, 1, 1]
    doc = ezdxf.readfile(path)
    texts = list(doc.modelspace().query("TEXT"))
    assert sorted(t.dxf.text for t in texts) == ["LEFT", "RIGHT"]
    assert all(t.dxf.layer == "MARK" for t in texts)
    for t in texts:
        x, y = t.dxf.align_point.x, t.dxf.align_point.y
        dx = 0.0 if t.dxf.text == "LEFT" else W + 20
        assert dx < x < dx + W and 0 < y < H
        for cx, cy, r in HOLES:  # never in a hole, and the text clears the hole
            assert np.hypot(x - dx - cx, y - cy) > r + 0.5 * t.dxf.height
    assert len(read_dxf_loops(path)) == 6


def test_wrong_label_count_is_refused(tmp_path):
    with pytest.raises(InputError, match="one per part"):
        write_dxf(tmp_path / "x.dxf", plate(), labels=["A", "B"])
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"version": "R14"}, "not supported"),
        ({"tolerance": -1}, ">= 0"),
        ({"tolerance": float("nan")}, ">= 0"),
        ({"tolerance": "fine"}, "number"),
    ],
)
def test_bad_options_are_refused_before_writing(tmp_path, kwargs, match):
    with pytest.raises(InputError, match=match):
        write_dxf(tmp_path / "x.dxf", plate(), **kwargs)
    assert os.listdir(tmp_path) == []


def test_bad_outlines_are_refused(tmp_path):
    with pytest.raises(InputError, match="empty"):
        write_dxf(tmp_path / "x.dxf", Outline(()))
    with pytest.raises(InputError, match="Outline"):
        write_dxf(tmp_path / "x.dxf", [np.zeros((4, 2))])
    bad = Loop(np.array([[0, 0], [1, 0], [np.nan, 1]]), np.arange(3), True)
    with pytest.raises(InputError, match="NaN"):
        write_dxf(tmp_path / "x.dxf", Outline((bad,)))
    tiny = Outline((Loop(ngon(0, 0, 1, 100), np.arange(100), True),))
    with pytest.raises(InputError, match="collapses"):
        write_dxf(tmp_path / "x.dxf", tiny, tolerance=5, geometry="polyline")
    with pytest.raises(InputError, match="geometry"):
        write_dxf(tmp_path / "x.dxf", plate(), geometry="spline")
    assert os.listdir(tmp_path) == []
    # the same tiny loop is one circle within 5 mm
    assert write_dxf(tmp_path / "x.dxf", tiny, tolerance=5)["loops"][0]["kind"] == "circle"


def test_missing_folder_is_an_output_error(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        write_dxf(tmp_path / "nope" / "x.dxf", plate())


@pytest.mark.parametrize("exc", [OSError("disk full"), RuntimeError("boom")])
def test_failed_write_keeps_the_old_file_and_leaves_no_temp(tmp_path, monkeypatch, exc):
    path = tmp_path / "blank.dxf"
    write_dxf(path, plate())
    before = path.read_bytes()

    def failing_saveas(self, filename, *args, **kwargs):
        with open(filename, "w") as fh:  # a partial file, as a real crash would leave
            fh.write("0\nSECTION\n")
        raise exc

    monkeypatch.setattr(ezdxf.document.Drawing, "saveas", failing_saveas)
    with pytest.raises(OutputError if isinstance(exc, OSError) else RuntimeError):
        write_dxf(path, plate(1, offset=(5, 5)))
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["blank.dxf"]


def test_successful_rewrite_replaces_the_file(tmp_path):
    path = tmp_path / "blank.dxf"
    path.write_bytes(b"old")
    write_dxf(path, plate())
    assert len(read_dxf_loops(path)) == 3
    assert os.listdir(tmp_path) == ["blank.dxf"]


def test_read_dxf_loops_errors(tmp_path):
    with pytest.raises(FileFormatError, match="does not exist"):
        read_dxf_loops(tmp_path / "missing.dxf")
    junk = tmp_path / "junk.dxf"
    junk.write_bytes(b"\x00\x01 this is not a dxf \xff" * 10)
    with pytest.raises(FileFormatError):
        read_dxf_loops(junk)
    doc = ezdxf.new("R2000")
    doc.modelspace().add_lwpolyline([(0, 0), (1, 0), (1, 1)], close=False)
    doc.saveas(tmp_path / "open.dxf")
    with pytest.raises(FileFormatError, match="open"):
        read_dxf_loops(tmp_path / "open.dxf")
    assert read_dxf_loops(tmp_path / "open.dxf", skip_open=True) == []
    doc = ezdxf.new("R2000")
    # a half disc: bulge -1 from (0, 0) to (2, 0) is the clockwise half circle above the chord
    doc.modelspace().add_lwpolyline([(0, 0, 0, 0, -1.0), (2, 0)], close=True)
    doc.saveas(tmp_path / "arc.dxf")
    ((_, p),) = read_dxf_loops(tmp_path / "arc.dxf")
    assert np.all(p[:, 1] >= -1e-12) and p[:, 1].max() == pytest.approx(1.0, abs=1e-5)
    np.testing.assert_allclose(np.hypot(p[:, 0] - 1, p[:, 1])[p[:, 1] > 0], 1.0, rtol=1e-12)
    assert abs(polygon_area(p)) == pytest.approx(np.pi / 2, abs=np.pi * 1e-5)  # chords within 1e-5 of the arc


def test_repeated_end_point_counts_as_closed(tmp_path):
    doc = ezdxf.new("R2000")
    doc.modelspace().add_lwpolyline([(0, 0), (2, 0), (2, 1), (0, 0)], close=False, dxfattribs={"layer": "X"})
    doc.saveas(tmp_path / "rep.dxf")
    ((layer, p),) = read_dxf_loops(tmp_path / "rep.dxf")
    assert layer == "X" and p.shape == (3, 2)


DEBIAN_PYTHON = "/usr/bin/python3"


def _debian_has_ezdxf():
    if not os.path.exists(DEBIAN_PYTHON):
        return False
    r = subprocess.run([DEBIAN_PYTHON, "-c", "import ezdxf, numpy, scipy"], capture_output=True)
    return r.returncode == 0


@pytest.mark.skipif(
    shutil.which(DEBIAN_PYTHON) is None or not _debian_has_ezdxf(),
    reason="Debian's python3 with python3-ezdxf (FreeCAD's interpreter) is not installed",
)
@pytest.mark.parametrize("version", ["R2000", "R12"])
def test_same_output_with_debian_ezdxf(tmp_path, version):
    """FreeCAD's interpreter may only have Debian's older ezdxf: the writer must work there too."""
    path = tmp_path / "deb.dxf"
    code = (
        "import sys, json; sys.path.insert(0, sys.argv[1])\n"
        "import numpy as np, ezdxf\n"
        "from rreo_core.outline import Loop, Outline\n"
        "from rreo_core.formats.dxf import write_dxf\n"
        "t = 2 * np.pi * np.arange(400) / 400\n"
        "sq = Loop(np.array([[0., 0], [100, 0], [100, 60], [0, 60]]), np.arange(4), True)\n"
        "h = Loop(np.column_stack([25 + 10 * np.cos(-t), 30 + 10 * np.sin(-t)]), np.arange(400), False)\n"
        "s = write_dxf(sys.argv[2], Outline((sq, h)), version=sys.argv[3], labels=['P'])\n"
        "print(json.dumps({'v': ezdxf.__version__, 'area': s['blank_area']}))\n"
    )
    r = subprocess.run(
        [DEBIAN_PYTHON, "-c", code, REPO, str(path), version], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    loops = read_dxf_loops(path)  # read with this interpreter's ezdxf
    assert [lay for lay, _ in loops] == ["CUT_OUTER", "CUT_INNER"]
    assert sum(polygon_area(p) for _, p in loops) == pytest.approx(6000 - ngon_area(10, 400), rel=1e-3)
    doc = ezdxf.readfile(path)
    assert not doc.audit().has_errors
    if version == "R2000":
        assert doc.header["$INSUNITS"] == 4


def test_core_import_does_not_pull_ezdxf():
    code = "import sys, rreo_core.formats.dxf; print('ezdxf' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def test_loop_dataclass_replace_keeps_writer_happy(tmp_path):
    # loops with integer points (e.g. from a grid) are written as floats
    lp = Loop(np.array([[0, 0], [3, 0], [3, 4]]), np.arange(3), True)
    s = write_dxf(tmp_path / "i.dxf", Outline((dataclasses.replace(lp, part=7),)))
    assert s["blank_area"] == pytest.approx(6.0)
    assert s["loops"][0]["part"] == 0
