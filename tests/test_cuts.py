"""Seams and relief cuts (rreo_core.cuts, issue 22).

Invariants: a cut along a path from the boundary adds one vertex copy per path vertex but
its tip and keeps every element; an open tube cut along a ruling develops to its exact
rectangle (chord perimeter x length); a closed surface and a surface of higher genus open
into a disk; a hole of a flat plate is no seam's business; relief cuts bring the blank's max
|area strain| under the limit with the certificate passing, the lips of every cut are part
of the outer loop and the DXF carries them on MARK.
"""

from __future__ import annotations

import json
import os

import ezdxf
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from rreo_core import cuts
from rreo_core.blank import develop
from rreo_core.cli import main
from rreo_core.errors import ClosedSurfaceError, InputError, QualityError
from rreo_core.formats.dxf import LAYER_MARK, LAYER_OUTER, write_blank_dxf
from rreo_core.mesh import SurfaceMesh
from rreo_core.metrics import flipped_elements
from rreo_core.options import FlattenOptions
from surfaces import plate_with_hole, saddle, spherical_cap


def tube(R=500.0, H=1000.0, n=96, m=10, kind="quad"):
    """An open tube of n facets around and m rows along, quads or triangles."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    z = np.linspace(0, H, m + 1)
    V = np.stack([np.tile(R * np.cos(a), m + 1), np.tile(R * np.sin(a), m + 1), np.repeat(z, n)], axis=1)
    i = np.arange(n)
    k = np.arange(m)[:, None] * n
    Q = np.stack([k + i, k + (i + 1) % n, k + n + (i + 1) % n, k + n + i], axis=2).reshape(-1, 4)
    if kind == "quad":
        return SurfaceMesh(V, None, Q)
    return SurfaceMesh(V, np.concatenate([Q[:, [0, 1, 2]], Q[:, [0, 2, 3]]]))


def sphere(n=400, R=100.0):
    """A closed triangulated sphere (convex hull of Fibonacci points), outward normals."""
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    th = np.pi * (1 + 5**0.5) * i
    P = R * np.stack([np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)], axis=1)
    T = ConvexHull(P).simplices
    nrm = np.cross(P[T[:, 1]] - P[T[:, 0]], P[T[:, 2]] - P[T[:, 0]])
    T = np.where(((nrm * P[T].mean(axis=1)).sum(axis=1) < 0)[:, None], T[:, ::-1], T)
    return SurfaceMesh(P, T)


def torus(R=100.0, r=30.0, n=40, m=16):
    """A closed torus (genus 1) of quads."""
    u = np.linspace(0, 2 * np.pi, n, endpoint=False)
    v = np.linspace(0, 2 * np.pi, m, endpoint=False)
    U, W = np.meshgrid(u, v, indexing="ij")
    V = np.stack([(R + r * np.cos(W)) * np.cos(U), (R + r * np.cos(W)) * np.sin(U), r * np.sin(W)], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    a, b = i * m + j, ((i + 1) % n) * m + j
    c, d = ((i + 1) % n) * m + (j + 1) % m, i * m + (j + 1) % m
    return SurfaceMesh(V, None, np.stack([a, b, c, d], axis=-1).reshape(-1, 4))


def rectangle_sides(points):
    """The sides of the smallest rectangle around ``points`` aligned with their principal axes."""
    p = points - points.mean(axis=0)
    _, _, vt = np.linalg.svd(p, full_matrices=False)
    q = p @ vt.T
    return np.sort(np.ptp(q, axis=0))


# ---------------------------------------------------------------------------------- splitting
def test_split_along_a_path_from_the_boundary_makes_a_slit():
    cap = spherical_cap(R=100, deg=60, n=8)
    r, _, _ = _flat(cap)
    path = cuts.relief_candidates(cap, r.uv)[0][0]
    out, src = cuts.split_along(cap, cuts.polyline_edges(path))
    assert out.n_vertices == cap.n_vertices + len(path) - 1  # every path vertex but the tip doubles
    assert np.array_equal(out.vertices, cap.vertices[src])
    assert np.array_equal(src[out.triangles], cap.triangles)  # the same elements, in order
    assert cuts.is_disk(out) and len(out.boundary_loops()) == 1
    ids = cuts.lips(out, src, path)
    assert ids.shape == (2, len(path)) and ids[0, -1] == ids[1, -1]  # the lips meet at the tip
    assert np.array_equal(src[ids[0]], path) and np.array_equal(src[ids[1]], path)


def test_split_along_nothing_keeps_the_mesh_and_refuses_a_non_edge():
    cap = spherical_cap(R=100, deg=40, n=5)
    out, src = cuts.split_along(cap, np.zeros((0, 2), dtype=int))
    assert np.array_equal(src, np.arange(cap.n_vertices)) and np.array_equal(out.triangles, cap.triangles)
    with pytest.raises(InputError, match="not an edge"):
        cuts.split_along(cap, [[0, cap.n_vertices - 1]])


def test_path_to_root_follows_the_predecessors():
    pred = np.array([-9999, 0, 1, 2, 3, 4, 5, 6, 7, 1])
    assert cuts.path_to_root(pred, 8).tolist() == [8, 7, 6, 5, 4, 3, 2, 1, 0]
    assert cuts.path_to_root(pred, 9).tolist() == [9, 1, 0]
    assert cuts.path_to_root(pred, 0).tolist() == [0]


# ---------------------------------------------------------------------------------- seams
@pytest.mark.parametrize("kind", ["quad", "tri"])
def test_open_tube_develops_to_its_exact_rectangle(kind):
    t = tube(kind=kind)
    blank = develop(t)
    chord = 96 * 2 * 500 * np.sin(np.pi / 96)
    (outer,) = blank.outline.outer
    short, long = rectangle_sides(outer.points)
    assert abs(long / chord - 1) < 5e-4 and abs(short / 1000 - 1) < 5e-4
    assert abs(blank.outline.area / (chord * 1000) - 1) < 5e-4
    seams = [c for c in blank.info["cuts"] if c["kind"] == "seam"]
    assert len(seams) == 1 and abs(seams[0]["length"] - 1000) < 1e-6  # one straight ruling
    assert len(seams[0]["lips_2d"]) == 2
    assert any("seam" in w for w in blank.warnings)


def test_tube_with_seams_none_is_refused_as_before():
    with pytest.raises(QualityError, match="needs a cut"):
        develop(tube(m=4), seams="none")


def test_closed_surface_with_seams_none_is_refused_and_opens_with_auto():
    s = sphere(200)
    with pytest.raises(ClosedSurfaceError):
        develop(s, seams="none")
    opened, src, made = cuts.open_up(s)
    assert cuts.is_disk(opened) and len(made) == 1
    assert np.array_equal(opened.vertices, s.vertices[src])


def test_closed_sphere_mesh_without_a_strain_limit_is_refused_before_any_solve(tmp_path, capsys, monkeypatch):
    # the same rule as a closed CAD selection: one line, exit 2, and no solve started
    import rreo_core.blank as blank_module

    def no_solve(*a, **k):
        raise AssertionError("a solve was started for a closed sphere without a strain limit")

    monkeypatch.setattr(blank_module, "_develop_once", no_solve)
    monkeypatch.setattr(blank_module, "_attempt", no_solve)
    with pytest.raises(ClosedSurfaceError, match="--max-strain"):
        develop(sphere(200))
    s = sphere(200)
    path = tmp_path / "ball.obj"
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in s.vertices)
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in s.triangles))
    assert main(["flatten", str(path), "-o", str(tmp_path / "ball.dxf")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "ball.obj" in err and "--max-strain" in err
    assert not (tmp_path / "ball.dxf").exists()


def test_closed_torus_without_a_strain_limit_says_closed_in_the_headline():
    # genus 1: its curvature sums to zero, so it is tried; a fat torus still fails, and the
    # headline names the cause, not "strongly non-developable"
    with pytest.raises(QualityError) as exc:
        develop(torus(r=45.0))
    first = exc.value.certificate.failures[0]
    assert first.startswith("the surface is closed (genus 1)") and "--max-strain" in first


def test_torus_opens_into_a_disk_along_two_loops():
    t = torus()
    assert cuts.euler_genus(t) == (1, 0)
    opened, src, made = cuts.open_up(t)
    assert cuts.is_disk(opened)
    assert opened.n_elements == t.n_elements
    # the slit, then the two generators of the cut graph
    assert len(made) == 3


def test_a_hole_of_a_flat_plate_gets_no_seam_and_the_blank_is_unchanged():
    plate = plate_with_hole()
    assert cuts.seam_paths(plate) == []
    a = develop(plate)
    b = develop(plate, seams="none")
    assert np.array_equal(a.parts[0].uv, b.parts[0].uv)
    assert "cuts" not in a.info


def test_user_seam_edges_cut_exactly_those():
    t = tube(m=4)
    n = 96
    ruling = ",".join(f"{k * n}-{(k + 1) * n}" for k in range(4))  # the vertices at angle 0, row to row
    blank = develop(t, seams=ruling)
    chord = 96 * 2 * 500 * np.sin(np.pi / 96)
    short, long = rectangle_sides(blank.outline.outer[0].points)
    assert abs(long / chord - 1) < 5e-4 and abs(short / 1000 - 1) < 5e-4
    with pytest.raises(InputError, match="not an edge"):
        develop(t, seams="0-5")


def test_seams_option_contract():
    assert FlattenOptions(seams="1-2, 3-4").seams == "1-2, 3-4"
    assert FlattenOptions(seams="none").mesh_kwargs()["seams"] == "weld"  # the CAD mesher opens nothing
    assert FlattenOptions(seams="1-2").mesh_kwargs()["seams"] == "weld"
    with pytest.raises(InputError, match="seams"):
        FlattenOptions(seams="everything")
    for bad in (0.0, -0.1):
        with pytest.raises(InputError, match="max_strain"):
            FlattenOptions(max_strain=bad)
    with pytest.raises(InputError, match="kerf"):
        FlattenOptions(kerf=0.0)
    assert cuts.parse_seam_edges("3-4 4-9").tolist() == [[3, 4], [4, 9]]


# ---------------------------------------------------------------------------------- relief cuts
def _flat(mesh, start=None):
    from rreo_core.blank import _develop_once  # the trial flatten develop uses

    return _develop_once(mesh, dict(FlattenOptions().solver_kwargs(), start=start), None)


def _check_relieved(blank, limit, lip_lengths=True):
    m = blank.metrics
    assert blank.ok and m["max_area_strain"] <= limit
    assert m["max_area_strain_before_cuts"] > limit
    assert m["strain_limit_reached"] is True and m["relief_stop_reason"] == "reached"
    assert m["flipped"] == 0 and m["self_intersections"] == 0
    part = blank.parts[0]
    assert flipped_elements(part.mesh, part.uv).sum() == 0
    relief = [c for c in m["cuts"] if c["kind"] == "relief"]
    assert relief and len(m["relief_cut_times_s"]) == len(relief)
    _check_lips(blank, m["cuts"], limit if lip_lengths else None)
    return relief


def _check_lips(blank, records, limit=None):
    """Every cut's lips are pairs of unbroken runs of the outer loop, side by side, as long as
    their span of the cut on the surface (within the strain ``limit``), the last pair meeting
    at the tip; no edge belongs to two cuts."""
    (outer,) = [lp for lp in blank.outline.loops if lp.is_outer]
    at = {tuple(np.round(p, 6)): i for i, p in enumerate(outer.points)}
    n = len(outer.points)
    seen = set()
    for c in records:
        poly = np.array(c["polyline_3d"])
        assert abs(np.linalg.norm(np.diff(poly, axis=0), axis=1).sum() - c["length"]) < 1e-9
        own = {tuple(sorted(map(tuple, np.round(e, 9)))) for e in zip(poly[:-1], poly[1:])}
        assert not own & seen  # a dart that shares a prefix with another one starts where they part
        seen |= own
        pieces = [np.array(lip) for lip in c["lips_2d"]]
        assert len(pieces) % 2 == 0 and c["branches"] == len(pieces) // 2 - 1
        for q in pieces:  # an unbroken run of the outline: consecutive points of the outer loop
            idx = np.array([at[tuple(np.round(p, 6))] for p in q])
            step = np.mod(np.diff(idx), n)
            assert np.all(step == 1) or np.all(step == n - 1)
        pairs = list(zip(pieces[0::2], pieces[1::2]))
        assert sum(len(a) - 1 for a, _ in pairs) == len(poly) - 1  # each side covers the cut once
        start = 0
        for k, (a, b) in enumerate(pairs):
            assert len(a) == len(b)
            span = poly[start:start + len(a)]
            start += len(a) - 1
            if k + 1 < len(pairs):  # the side the branch leaves goes on at the same point
                nxt = pairs[k + 1]
                assert np.allclose(a[-1], nxt[0][0]) or np.allclose(b[-1], nxt[1][0])
            if limit is not None:
                L3 = np.linalg.norm(np.diff(span, axis=0), axis=1).sum()
                for lip in (a, b):
                    assert abs(np.linalg.norm(np.diff(lip, axis=0), axis=1).sum() / L3 - 1) < 2 * limit + 0.02
        assert np.allclose(pairs[-1][0][-1], pairs[-1][1][-1]) or c["kind"] == "seam"  # the lips meet at the tip


def test_hemisphere_at_three_percent():
    cap = spherical_cap(R=100, deg=90, n=14)
    blank = develop(cap, max_strain=0.03)
    relief = _check_relieved(blank, 0.03)
    assert len(relief) >= 4  # a hemisphere at 3 % needs gores
    assert any("relief cut" in w for w in blank.warnings)


def test_closed_sphere_at_five_percent():
    blank = develop(sphere(500), max_strain=0.05)
    _check_relieved(blank, 0.05, lip_lengths=False)
    assert [c["kind"] for c in blank.info["cuts"]][0] == "seam"
    # darts radiate from the short slit and from each other: branched cuts, lips in pairs
    assert any(c["branches"] for c in blank.info["cuts"])


def test_own_paths_give_each_edge_to_one_cut():
    paths = cuts.own_paths([np.array([0, 1, 2, 3]), np.array([0, 1, 2, 5, 6]), np.array([7, 1, 0]), [0, 1]])
    assert [p.tolist() for p in paths] == [[0, 1, 2, 3], [2, 5, 6], [7, 1]]


def test_unreachable_limit_is_reported_with_what_was_reached(monkeypatch):
    cap = spherical_cap(R=100, deg=70, n=6)
    rel = cuts.relieve(cap, _flat, 1e-6, max_cuts=2)
    assert not rel.reached and rel.strain_after < rel.strain_before and len(rel.cuts) <= 2
    blank = develop(cap, max_strain=1e-6, max_cuts=2)  # a blank is still made, and said
    assert blank.ok and blank.info["strain_limit_reached"] is False
    assert blank.info["max_area_strain_after_cuts"] == blank.metrics["max_area_strain"] > 1e-6
    assert blank.info["relief_stop_reason"] in ("max_cuts", "little_gain", "no_gain")
    assert any("cannot reach the strain limit 0.00 %: reached" in w for w in blank.warnings)


def test_a_saddle_is_not_helped_by_darts_and_says_so():
    # negative curvature: the material is in excess at the boundary, a cut's lips would
    # overlap, so no relief cut lowers the strain; the blank without cuts is still made
    m = saddle(n=16, k=0.008)
    blank = develop(m, max_strain=0.01)
    info = blank.info
    assert blank.ok and info["strain_limit_reached"] is False and info["relief_stop_reason"] == "saddle"
    assert info["max_area_strain_after_cuts"] == blank.metrics["max_area_strain"] > 0.01
    (w,) = [w for w in blank.warnings if "strain limit" in w]
    assert w.startswith("cannot reach the strain limit 1.00 %: reached ") and "saddle-shaped" in w
    r, _, _ = _flat(m)
    assert cuts.excess_curvature(m, r.uv, 0.01) < 0
    cap = spherical_cap(R=100, deg=60, n=8)
    r, _, _ = _flat(cap)
    assert cuts.excess_curvature(cap, r.uv, 0.01) > 0


def test_relief_cuts_stop_at_max_cuts_and_at_the_time_budget():
    cap = spherical_cap(R=100, deg=90, n=10)
    rel = cuts.relieve(cap, _flat, 0.001, max_cuts=1)
    assert len(rel.cuts) <= 1 and rel.stop_reason in ("max_cuts", "little_gain", "no_gain")
    rel = cuts.relieve(cap, _flat, 0.001, max_seconds=1e-9)  # only the first flatten
    assert rel.cuts == [] and rel.stop_reason == "time" and rel.flattens == 1 and not rel.reached


def test_a_cap_within_the_limit_gets_no_cut():
    cap = spherical_cap(R=100, deg=20, n=6)
    blank = develop(cap, max_strain=0.05)
    assert blank.info["cuts"] == [] and blank.info["strain_limit_reached"]
    assert blank.info["max_area_strain_before_cuts"] <= 0.05


def test_kerf_keeps_the_lips_apart():
    cap = spherical_cap(R=100, deg=90, n=14)
    blank = develop(cap, max_strain=0.05, kerf=0.5)
    for c in blank.info["cuts"]:
        assert c["lip_gap"] is None or c["lip_gap"] >= 0.5


# ---------------------------------------------------------------------------------- outputs
def test_dxf_has_the_cuts_in_the_outline_and_their_lips_on_mark(tmp_path):
    blank = develop(tube(m=4))
    path = tmp_path / "tube.dxf"
    write_blank_dxf(path, blank, geometry="polyline")
    msp = ezdxf.readfile(path).modelspace()
    outer = [e for e in msp if e.dxf.layer == LAYER_OUTER]
    marks = [e for e in msp.query("LWPOLYLINE") if e.dxf.layer == LAYER_MARK]
    assert len(outer) == 1 and outer[0].closed
    assert len(marks) == 2 and not any(m.closed for m in marks)
    for m, lip in zip(marks, blank.info["cuts"][0]["lips_2d"]):
        lip = np.asarray(lip)
        pts = np.array(m.get_points("xy"))  # the lip simplified within the tolerance: a straight lip is one line
        assert np.allclose(pts[[0, -1]], lip[[0, -1]])
        assert abs(np.linalg.norm(np.diff(lip, axis=0), axis=1).sum() - 1000) < 1e-6
        assert abs(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum() - 1000) < 0.01


def _write_obj(path, mesh):
    with open(path, "w") as fh:
        fh.writelines(f"v {float(x)!r} {float(y)!r} {float(z)!r}\n" for x, y, z in mesh.vertices)
        fh.writelines("f " + " ".join(str(i + 1) for i in q) + "\n" for q in mesh.quads)


def test_cli_tube_opens_by_default_and_is_refused_with_seams_none(tmp_path, capsys):
    obj = tmp_path / "tube.obj"
    _write_obj(obj, tube(m=4))
    js = tmp_path / "m.json"
    assert main([ "flatten", str(obj), "-o", str(tmp_path / "t.dxf"), "--json", str(js), "--quiet"]) == 0
    m = json.loads(js.read_text())
    assert len(m["cuts"]) == 1 and m["cuts"][0]["kind"] == "seam"
    assert main(["flatten", str(obj), "-o", str(tmp_path / "u.dxf"), "--seams", "none", "--quiet"]) == 3
    assert not os.path.exists(tmp_path / "u.dxf")
    assert main(["flatten", str(obj), "-o", str(tmp_path / "v.dxf"), "--max-strain", "-1", "--quiet"]) == 2
    assert main(["flatten", str(obj), "-o", str(tmp_path / "v.dxf"), "--seams", "0-5", "--quiet"]) == 2


#: A whole CAD sphere (R 50 mm) tessellated coarsely enough for a test: OCC's mesh of it is a
#: UV sphere (needle fans at the poles), which the CAD path meshes again evenly since it is closed.
CAD_SPHERE_MESH = dict(linear_deflection=1.5, angular_deflection=0.25)


def test_whole_cad_sphere_at_five_percent_meets_the_limit(tmp_path):
    cq = pytest.importorskip("cadquery")
    pytest.importorskip("gmsh")  # the even mesh of a closed selection
    from rreo_core.cad.cadquery import flatten_faces
    from rreo_core.cad.meshing import mesh_faces

    ball = cq.Workplane().sphere(50)
    (m,), info = mesh_faces(ball.val().wrapped, None, **CAD_SPHERE_MESH)
    assert info["closed_remeshed"] and info["source"] == "gmsh"
    a = m.element_areas()[0]
    assert a.min() > 0.1 * np.median(a)  # no needles left for a dart tip to sit among
    blank = flatten_faces(ball, None, max_strain=0.05, marks="none", **CAD_SPHERE_MESH)
    relief = _check_relieved(blank, 0.05, lip_lengths=False)
    assert [c["kind"] for c in blank.info["cuts"]][0] == "seam"
    assert blank.certificate.ok
    assert abs(blank.parts[0].mesh.area() - 4 * np.pi * 50 ** 2) < 0.01 * 4 * np.pi * 50 ** 2
    assert all(len(c["polyline_3d"]) >= 2 and c["length"] > 0 for c in relief)


def test_whole_cad_sphere_from_a_step_file_through_the_cli(tmp_path):
    cq = pytest.importorskip("cadquery")
    pytest.importorskip("gmsh")
    step = tmp_path / "ball.step"
    cq.exporters.export(cq.Workplane().sphere(50), str(step))
    js = tmp_path / "ball.json"
    args = ["flatten", str(step), "-o", str(tmp_path / "ball.dxf"), "--json", str(js), "--quiet",
            "--linear-deflection", "1.5", "--angular-deflection", "0.25"]
    assert main(args + ["--max-strain", "0.05"]) == 0
    rec = json.loads(js.read_text())
    assert rec["strain_limit_reached"] is True and rec["relief_stop_reason"] == "reached"
    assert rec["max_area_strain_after_cuts"] <= 0.05 < rec["max_area_strain_before_cuts"]
    kinds = [c["kind"] for c in rec["cuts"]]
    assert kinds[0] == "seam" and kinds.count("relief") >= 4
    assert all(len(c["lips_2d"]) >= 2 and len(c["lips_2d"]) % 2 == 0 for c in rec["cuts"])


def test_closed_cad_sphere_without_a_strain_limit_is_refused_at_once_in_one_line():
    cq = pytest.importorskip("cadquery")
    from rreo_core.cad.cadquery import flatten_faces

    with pytest.raises(ClosedSurfaceError) as exc:
        flatten_faces(cq.Workplane().sphere(50), None, marks="none", **CAD_SPHERE_MESH)
    text = str(exc.value)
    assert "\n" not in text and "MaxStrain" in text and "--max-strain" in text and len(text) < 200
