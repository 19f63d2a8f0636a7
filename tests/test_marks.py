"""Marks between 3D and 2D on meshes: exact developments, round trips, splits, errors, files.

The faceted cylinder patch of ``surfaces.cylinder_patch`` is a developable polyhedron whose
exact development is known (chord widths), so a point on it has an exact flat position
and the flat distances between points are its geodesic (developed) distances.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from rreo_core import SurfaceMesh
from rreo_core.blank import develop
from rreo_core.errors import FileFormatError, MarkError
from rreo_core.marks import Mark, SurfaceMap, closest_on_triangles, polygon_centroid, read_points_csv, resample
from surfaces import cylinder_patch, plate_with_hole, procrustes_error, spherical_cap

R, PHI, H, NU, NV = 80.0, 2.0, 60.0, 24, 10


def facet_point(j, f, y):
    """Points on the faceted cylinder: facet j, fraction f across it, height y; and their exact flat (u, v)."""
    a0, a1 = j * PHI / NU, (j + 1) * PHI / NU
    p0 = np.stack([R * np.sin(a0), y, R * np.cos(a0)], axis=-1)
    p1 = np.stack([R * np.sin(a1), y, R * np.cos(a1)], axis=-1)
    chord = 2 * R * np.sin(0.5 * PHI / NU)
    return p0 + f[:, None] * (p1 - p0), np.stack([(j + f) * chord, y], axis=-1)


@pytest.fixture(scope="module")
def cylinder_blank():
    mesh, _ = cylinder_patch("mixed", R=R, phi=PHI, H=H, nu=NU, nv=NV)
    return develop(mesh)


def pairwise(x):
    return np.linalg.norm(x[:, None] - x[None], axis=2)


def test_closest_point_on_a_triangle_against_dense_sampling():
    rng = np.random.default_rng(1)
    a, b, c = rng.normal(size=(3, 200, 3))
    p = rng.normal(size=(200, 3)) * 2
    bary, dist = closest_on_triangles(p, a, b, c)
    assert np.all(bary >= -1e-12) and np.allclose(bary.sum(axis=1), 1)
    q = bary[:, :1] * a + bary[:, 1:2] * b + bary[:, 2:] * c
    assert np.allclose(np.linalg.norm(p - q, axis=1), dist)
    s = rng.dirichlet(np.ones(3), size=4000)  # dense samples of each triangle: none is closer
    samples = s[None, :, :1] * a[:, None] + s[None, :, 1:2] * b[:, None] + s[None, :, 2:] * c[:, None]
    assert np.all(np.linalg.norm(samples - p[:, None], axis=2).min(axis=1) >= dist - 1e-12)


def test_points_on_a_cylinder_keep_their_geodesic_distances(cylinder_blank):
    rng = np.random.default_rng(0)
    n = 60
    xyz, exact = facet_point(rng.integers(0, NU, n), rng.random(n), rng.random(n) * H)
    uv = cylinder_blank.to_2d(xyz)
    assert np.abs(pairwise(uv) - pairwise(exact)).max() < 1e-6
    # and where the blank's own vertices put the development: the same isometry maps both
    _, vexact = cylinder_patch("mixed", R=R, phi=PHI, H=H, nu=NU, nv=NV)
    both = np.vstack([cylinder_blank.parts[0].uv, uv])
    assert procrustes_error(both, np.vstack([vexact, exact]))[0] < 1e-6


def test_round_trips_3d_2d_3d_and_2d_3d_2d(cylinder_blank):
    rng = np.random.default_rng(2)
    xyz, _ = facet_point(rng.integers(0, NU, 200), rng.random(200), rng.random(200) * H)
    assert np.abs(cylinder_blank.to_3d(cylinder_blank.to_2d(xyz)) - xyz).max() < 1e-9
    # flat points inside the blank (its vertices' convex combinations within one element)
    p = cylinder_blank.parts[0]
    q = p.mesh.quads if len(p.mesh.quads) else p.mesh.triangles
    w = rng.dirichlet(np.ones(q.shape[1]), size=len(q))
    uv = np.einsum("nk,nkd->nd", w, p.uv[q])
    assert np.abs(cylinder_blank.to_2d(cylinder_blank.to_3d(uv)) - uv).max() < 1e-9


def test_a_helix_on_the_faceted_cylinder_maps_to_a_straight_line_of_its_length(cylinder_blank):
    t = np.linspace(0.02, 0.98, 400)
    pos = t * NU * 0.999  # one turn of the facets' helix: a straight line in the development
    j = np.floor(pos).astype(int)
    xyz, exact = facet_point(j, pos - j, 5 + t * 50)
    length = np.linalg.norm(exact[-1] - exact[0])  # the helix's length on the facets
    (m,) = cylinder_blank.add_marks([xyz])
    assert m.kind == "mark" and m.source == "marks[0]" and not m.closed
    d = m.points - m.points[0]
    line = d[-1] / np.linalg.norm(d[-1])
    assert np.abs(d[:, 0] * line[1] - d[:, 1] * line[0]).max() < 1e-6  # straight
    assert m.length == pytest.approx(length, abs=1e-6)


def test_a_mark_on_a_doubly_curved_cap_keeps_its_length_within_the_strain():
    mesh = spherical_cap(R=100.0, deg=40.0, n=20)
    blank = develop(mesh)
    smap = SurfaceMap.of_blank(blank)
    # a great-circle arc through the pole, on the faceted cap: its points projected onto the mesh
    th = np.radians(np.linspace(-35, 35, 300))
    arc = np.stack([100 * np.sin(th), np.zeros_like(th), 100 * np.cos(th)], axis=1)
    _, on, _, _ = smap.locate_3d(arc)
    (m,) = smap.map_polyline(on, "mark", "arc", tolerance=1.0)
    dense = resample(on, 0.5 * smap.edge_length)
    length_3d = np.linalg.norm(np.diff(dense, axis=0), axis=1).sum()
    r = blank.parts[0].result
    strain = max(np.abs(r.major_strain).max(), np.abs(r.minor_strain).max())
    assert strain > 1e-4  # the cap is not developable: the test means something
    assert abs(m.length / length_3d - 1) <= strain


def test_a_line_across_a_hole_is_split_at_its_rim():
    r_hole = 12.0
    blank = develop(plate_with_hole(r_hole=r_hole, n_around=96))
    line = np.array([[-39.0, 0.0, 0.0], [39.0, 0.0, 0.0]])
    marks = blank.add_marks([line])
    assert len(marks) == 2
    ends = np.array([marks[0].points[-1], marks[1].points[0]])
    # the rim is the 96-gon: the ends lie on it, between its inscribed radius and r
    c = polygon_centroid(blank.parts[0].outline.holes[0].points)
    rad = np.linalg.norm(ends - c, axis=1)
    assert np.all(rad <= r_hole + 1e-9) and np.all(rad >= r_hole * np.cos(np.pi / 96) - 1e-9)
    assert sum(m.length for m in marks) == pytest.approx(78.0 - rad.sum(), abs=1e-6)


def test_the_hole_centre_is_not_on_the_surface_and_points_off_it_are_named():
    blank = develop(plate_with_hole())
    with pytest.raises(MarkError, match=r"1 of 1 point.*0 \(12"):
        blank.to_2d([0.0, 0.0, 0.0])
    with pytest.raises(MarkError, match=r"mark marks\[1\]: 2 of 2 point.*0 \(5 mm\), 1 \(7 mm\)"):
        blank.add_marks([[20.0, 20.0, 0.0], [[20, 20, 5], [25, 25, -7]]])
    # a line that leaves the surface is cut where it leaves
    (m,) = blank.add_marks([[[-30.0, -30.0, 0.0], [30.0, -30.0, 0.0], [30.0, -30.0, 20.0]]])
    assert m.length == pytest.approx(60.0, abs=1e-6)
    with pytest.raises(MarkError, match="off the blank"):
        blank.to_3d([[1000.0, 0.0]])
    with pytest.raises(MarkError, match=r"\(n, 3\)"):
        blank.to_2d([[1.0, 2.0]])
    assert blank.to_2d([[20.0, 20.0, 0.04]]).shape == (1, 2)  # within the default 0.05 mm


def test_a_mark_across_two_parts_is_split_between_them():
    q = np.array([[0, 1, 2, 3]])
    a = SurfaceMesh([[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0]], quads=q)
    b = SurfaceMesh([[10, 0, 0], [20, 0, 0], [20, 10, 0], [10, 10, 0]], quads=q)
    blank = develop([a, b])  # two separate parts, laid side by side with a gap
    marks = blank.add_marks([[[2.0, 5.0, 0.0], [18.0, 5.0, 0.0]]])
    assert sorted(m.part for m in marks) == [0, 1]
    assert sum(m.length for m in marks) == pytest.approx(16.0, abs=1e-6)


def test_marks_in_metres_and_the_json_list():
    mesh, exact = cylinder_patch("quad", R=R, phi=PHI, H=H, nu=NU, nv=NV)
    blank = develop(SurfaceMesh(mesh.vertices / 1000.0, quads=mesh.quads), units="m")
    xyz, _ = facet_point(np.array([3, 9]), np.array([0.5, 0.25]), np.array([10.0, 40.0]))
    uv = blank.to_2d(xyz / 1000.0)
    assert np.linalg.norm(uv[1] - uv[0]) == pytest.approx(
        np.linalg.norm(facet_point(np.array([9]), np.array([0.25]), np.array([40.0]))[1]
                       - facet_point(np.array([3]), np.array([0.5]), np.array([10.0]))[1]), abs=1e-6)
    assert np.abs(blank.to_3d(uv) - xyz / 1000.0).max() < 1e-9
    blank.add_marks([xyz[0] / 1000.0])
    (d,) = json.loads(json.dumps(blank.metrics["marks"]))
    assert d["kind"] == "point" and d["source"] == "marks[0]" and np.allclose(d["points"], uv[:1])


def test_mark_validates_its_kind_and_points():
    with pytest.raises(MarkError, match="kind"):
        Mark("scribble", [[0, 0]], 0)
    with pytest.raises(MarkError, match="no points"):
        Mark("mark", np.zeros((0, 2)), 0)
    assert Mark("point", [1, 2], 0).is_point


def test_points_csv_header_blank_lines_points_and_errors(tmp_path):
    f = tmp_path / "m.csv"
    f.write_text("x,y,z\n0,0,0\n1,0,0\n\n\n5;5;5\n\n1 2 3\n2\t3\t4\n")
    polys = read_points_csv(f)
    assert [p.shape for p in polys] == [(2, 3), (1, 3), (2, 3)]
    f.write_text("x,y,z\n0,0,0\n1,0\n")
    with pytest.raises(FileFormatError, match="line 3"):
        read_points_csv(f)
    f.write_text("x,y,z\n0,0,0\nfoo,1,2\n")
    with pytest.raises(FileFormatError, match="line 3"):
        read_points_csv(f)
    f.write_text("x,y,z\ncomment\n1,2,3\n")
    with pytest.raises(FileFormatError, match="line 2"):  # a header is the first line only
        read_points_csv(f)
    f.write_text("u,v\n")
    with pytest.raises(FileFormatError, match="no points"):
        read_points_csv(f, dim=2)


def test_dxf_writes_bend_lines_marks_and_points_on_their_layers(tmp_path, cylinder_blank):
    ezdxf = pytest.importorskip("ezdxf")
    from rreo_core.formats.dxf import write_blank_dxf

    b = cylinder_blank
    marks = [Mark("bend", [[1, 1], [1, 50]], 0, "b"), Mark("mark", [[2, 2], [3, 3], [4, 2.5]], 0, "m"),
             Mark("point", [[5, 5]], 0, "p")]
    saved = b.marks
    b.marks = marks
    try:
        for version in ("R2000", "R12"):
            path = tmp_path / f"b{version}.dxf"
            info = write_blank_dxf(path, b, version=version)
            assert [m["layer"] for m in info["marks"]] == ["BEND", "MARK", "MARK"]
            doc = ezdxf.readfile(path)
            assert "BEND" in doc.layers and doc.audit().has_errors is False
            msp = doc.modelspace()
            pts = [tuple(e.dxf.location)[:2] for e in msp.query("POINT")]
            assert pts == [(5.0, 5.0)] and msp.query("POINT")[0].dxf.layer == "MARK"
            kind = "LWPOLYLINE" if version == "R2000" else "POLYLINE"
            open_lines = [e for e in msp.query(kind) if not e.is_closed]
            assert sorted(e.dxf.layer for e in open_lines) == ["BEND", "MARK"]
            bend = next(e for e in open_lines if e.dxf.layer == "BEND")
            xy = [tuple(p)[:2] for p in (bend.get_points("xy") if kind == "LWPOLYLINE" else bend.points())]
            assert np.allclose(xy, [[1, 1], [1, 50]])
        info = write_blank_dxf(tmp_path / "none.dxf", b, marks=False)
        assert info["marks"] == [] and "BEND" not in ezdxf.readfile(tmp_path / "none.dxf").layers
    finally:
        b.marks = saved


def test_cli_marks_csv_json_and_map_back(tmp_path):
    from rreo_core.cli import main
    from rreo_core.formats.meshfiles import write_mesh

    mesh, _ = cylinder_patch("quad", R=R, phi=PHI, H=H, nu=NU, nv=NV)
    src = tmp_path / "cyl.obj"
    write_mesh(src, mesh.vertices, mesh.triangles, mesh.quads)
    xyz, exact = facet_point(np.array([2, 5, 20]), np.array([0.1, 0.5, 0.9]), np.array([5.0, 30.0, 55.0]))
    marks = tmp_path / "m.csv"
    marks.write_text("x,y,z\n" + "\n".join(",".join(f"{c:.12g}" for c in p) for p in xyz[:2]) + "\n\n"
                     + ",".join(f"{c:.12g}" for c in xyz[2]) + "\n")
    out = tmp_path / "b.json"
    assert main(["flatten", str(src), "-o", str(tmp_path / "b.dxf"), "--json", str(out), "--marks", str(marks),
                 "--map-out", str(tmp_path / "maps" / "b.npz"), "--quiet"]) == 2  # no such folder: nothing written
    assert not out.exists()
    assert main(["flatten", str(src), "-o", str(tmp_path / "b.dxf"), "--json", str(out), "--marks", str(marks),
                 "--map-out", str(tmp_path / "b.npz"), "--quiet"]) == 0
    meta = json.loads(out.read_text())
    assert [m["kind"] for m in meta["marks"]] == ["mark", "point"]
    assert os.path.isfile(tmp_path / meta["map_file"])
    line = np.array(meta["marks"][0]["points"])
    pt = np.array(meta["marks"][1]["points"])
    flat = tmp_path / "uv.csv"
    flat.write_text("u,v\n" + "\n".join(f"{u:.12g},{v:.12g}" for u, v in line[[0, -1]]) + "\n\n"
                    + f"{pt[0, 0]:.12g},{pt[0, 1]:.12g}\n")
    back = tmp_path / "xyz.csv"
    assert main(["map-back", str(out), str(flat), "-o", str(back)]) == 0
    rows = read_points_csv(back)
    assert [len(r) for r in rows] == [2, 1]
    assert np.abs(np.vstack(rows) - xyz[[0, 1, 2]]).max() < 1e-6
    # the developed distances: the first and the last point of the development
    assert np.linalg.norm(pt[0] - line[0]) == pytest.approx(np.linalg.norm(exact[2] - exact[0]), abs=1e-6)
    flat.write_text("u,v\n-500,-500\n")
    assert main(["map-back", str(out), str(flat)]) == 2
    assert main(["map-back", str(tmp_path / "m.csv"), str(flat)]) == 2
    # a mark off the surface: exit 2, nothing written
    marks.write_text("0,0,500\n")
    assert main(["flatten", str(src), "-o", str(tmp_path / "c.dxf"), "--marks", str(marks), "--quiet"]) == 2
    assert not os.path.exists(tmp_path / "c.dxf")
