"""Sheet thickness on meshes: the neutral surface at K t from the concave side of each bend.

A plate bent through 90 degrees (legs 50 and 40 mm on the inner side, inner radius 10 mm,
t = 2 mm, width 30 mm) develops to 50 + 40 + (10 + K t) pi / 2 whether it is given by its
inner or its outer side; the other surfaces have closed-form neutral surfaces too.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rreo_core import SurfaceMesh
from rreo_core.blank import develop
from rreo_core.cli import main
from rreo_core.errors import InputError, ThicknessError
from rreo_core.formats.meshfiles import write_mesh
from rreo_core.options import FlattenOptions
from rreo_core.thickness import mean_curvature, neutral_surface, vertex_normals
from surfaces import cone_patch, grid_quads, spherical_cap

#: Accuracy target of the issue (mm).
DEVELOPMENT_TOL_MM = 0.02
R_IN, T, LEG_A, LEG_B, WIDTH = 10.0, 2.0, 50.0, 40.0, 30.0


def developed(k):
    return LEG_A + LEG_B + (R_IN + k * T) * math.pi / 2


def profile(radius, offset, n_leg=20, n_arc=32, reverse=None):
    """(m, 2) x-z polyline of a bent plate's side at ``radius`` (inner R_IN, outer R_IN + T).

    Leg A along x ends at the bend, whose centre is (0, R_IN); leg B rises at x = radius.
    ``reverse`` = (length of a middle flat, radius of a second bend the other way) makes a
    joggle: the face that is inner at the first bend is outer at the second.
    """
    a = np.column_stack([np.linspace(-LEG_A, 0.0, n_leg + 1)[:-1], np.full(n_leg, -offset)])
    th = np.linspace(-np.pi / 2, 0.0, n_arc + 1)
    arc = np.column_stack([radius * np.cos(th), R_IN + radius * np.sin(th)])
    b = np.column_stack([np.full(n_leg, radius), R_IN + np.linspace(0.0, LEG_B, n_leg + 1)[1:]])
    return np.vstack([a, arc, b])


def extrude(prof, n_across=6, flip=False, kind="quad"):
    """The profile swept along y over the width, as a quad (or split into triangles) mesh."""
    m = len(prof)
    y = np.linspace(0.0, WIDTH, n_across + 1)
    V = np.column_stack([np.tile(prof[:, 0], n_across + 1), np.repeat(y, m), np.tile(prof[:, 1], n_across + 1)])
    Q = grid_quads(m - 1, n_across)
    if flip:
        Q = Q[:, ::-1]
    mesh = SurfaceMesh(V, quads=Q)
    return mesh.triangulated() if kind == "tri" else mesh


def length_width(blank):
    """The developed rectangle's sides: extents of the flat nodes along their principal axes."""
    uv = np.vstack([p.uv[p.mesh.used_vertices] for p in blank.parts])
    c = uv - uv.mean(axis=0)
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    return np.sort(np.ptp(c @ vt.T, axis=0))[::-1]


@pytest.mark.parametrize("kind", ["quad", "tri"])
@pytest.mark.parametrize("flip", [False, True])
@pytest.mark.parametrize("side,k", [("inner", 0.44), ("outer", 0.44), ("inner", 0.5), ("outer", 0.5)])
def test_bent_plate_develops_to_its_neutral_length(side, k, flip, kind):
    radius, offset = (R_IN, 0.0) if side == "inner" else (R_IN + T, T)
    mesh = extrude(profile(radius, offset), flip=flip, kind=kind)
    blank = develop(mesh, thickness=T, k_factor=k, side=side)
    length, width = length_width(blank)
    assert abs(length - developed(k)) < DEVELOPMENT_TOL_MM
    assert abs(width - WIDTH) < DEVELOPMENT_TOL_MM
    sheet = blank.metrics["sheet"]
    assert sheet["thickness"] == T and sheet["k_factor"] == k and sheet["side"] == side
    assert sheet["detected"] == side
    exact_area = developed(k) * WIDTH
    assert abs(sheet["area_neutral"] - exact_area) < DEVELOPMENT_TOL_MM * WIDTH
    assert abs(sheet["area_selected"] - mesh.area()) < 1e-9 * mesh.area()
    assert abs(blank.metrics["area_3d"] - sheet["area_neutral"]) < 1e-9 * exact_area


def test_without_thickness_the_face_itself_is_developed():
    blank = develop(extrude(profile(R_IN, 0.0)))
    assert abs(length_width(blank)[0] - developed(0.0)) < DEVELOPMENT_TOL_MM
    assert "sheet" not in blank.metrics


def test_side_neutral_keeps_the_surface():
    mesh = extrude(profile(R_IN + 0.44 * T, 0.44 * T))
    blank = develop(mesh, thickness=T, k_factor=0.44, side="neutral")
    assert abs(length_width(blank)[0] - developed(0.44)) < DEVELOPMENT_TOL_MM
    np.testing.assert_array_equal(blank.parts[0].mesh.vertices, mesh.vertices)
    assert blank.metrics["sheet"]["area_neutral"] == blank.metrics["sheet"]["area_selected"]


def test_joggle_offsets_each_bend_from_its_own_concave_side():
    """Two opposite 90-degree bends: the face is the inner side of one and the outer side of the other."""
    r1, r2, flat, k = 10.0, 8.0, 30.0, 0.3
    th = np.linspace(-np.pi / 2, 0.0, 33)
    a = np.column_stack([np.linspace(-LEG_A, 0.0, 21)[:-1], np.zeros(20)])
    arc1 = np.column_stack([r1 * np.cos(th), r1 + r1 * np.sin(th)])
    mid = np.column_stack([np.full(20, r1), r1 + np.linspace(0.0, flat, 21)[1:]])
    # the second bend turns back to +x about a centre on the other side: (r1 + r2, r1 + flat)
    th2 = np.linspace(np.pi, np.pi / 2, 33)[1:]
    arc2 = np.column_stack([r1 + r2 + r2 * np.cos(th2), r1 + flat + r2 * np.sin(th2)])
    b = np.column_stack([r1 + r2 + np.linspace(0.0, LEG_B, 21)[1:], np.full(20, r1 + flat + r2)])
    mesh = extrude(np.vstack([a, arc1, mid, arc2, b]))
    blank = develop(mesh, thickness=T, k_factor=k, side="inner")
    # bend 1 given on its inner side (radius r1), bend 2 on its outer side (radius r2 = R_in2 + t)
    exact = LEG_A + flat + LEG_B + (r1 + k * T) * math.pi / 2 + (r2 - (1 - k) * T) * math.pi / 2
    assert abs(length_width(blank)[0] - exact) < DEVELOPMENT_TOL_MM
    assert blank.metrics["sheet"]["detected"] == "inner and outer"


def test_cone_frustum_develops_to_the_sector_of_its_parallel_cone():
    """The cone's inner side moved K t away from its axis is the parallel cone of the same angle,
    whose slant radii are longer by K t cot(alpha): an annular sector of angle phi sin(alpha)."""
    r1, r2, h, phi, k = 30.0, 70.0, 50.0, 2.5, 0.44
    mesh, _ = cone_patch("quad", r1=r1, r2=r2, h=h, phi=phi, nu=96, nv=16)
    blank = develop(mesh, thickness=T, k_factor=k, side="inner")
    alpha = math.atan2(r2 - r1, h)  # half-angle of the cone
    d = k * T
    s1, s2 = r1 / math.sin(alpha) + d / math.tan(alpha), r2 / math.sin(alpha) + d / math.tan(alpha)
    # the mesh is a fan of 96 planar trapezoids: neighbouring generators meet at gamma
    n = 96
    gamma = 2 * math.asin(math.sin(alpha) * math.sin(phi / n / 2))
    area = n * 0.5 * (s2 ** 2 - s1 ** 2) * math.sin(gamma)
    m = blank.metrics
    assert blank.metrics["sheet"]["detected"] == "inner"
    assert abs(m["blank_area"] - area) < DEVELOPMENT_TOL_MM * (s2 - s1)
    outer = [lp for lp in m["loops"] if lp["is_outer"]][0]
    perimeter = 2 * (s2 - s1) + n * 2 * math.sin(gamma / 2) * (s1 + s2)
    assert abs(outer["length_2d"] - perimeter) < DEVELOPMENT_TOL_MM


def test_spherical_cap_blank_has_the_neutral_area():
    """A cap of radius R given by its outer side: the neutral surface is the cap of radius R - (1 - K) t."""
    R, k = 100.0, 0.44
    cap = spherical_cap(R=R, deg=40.0, n=30)
    blank = develop(cap, thickness=T, k_factor=k, side="outer")
    sheet, m = blank.metrics["sheet"], blank.metrics
    rho = R - (1 - k) * T
    assert sheet["detected"] == "outer"
    assert abs(sheet["area_neutral"] / sheet["area_selected"] - (rho / R) ** 2) < 1e-3
    change = abs(m["area_2d"] - m["area_3d"])  # the solver's own area change
    assert abs(m["blank_area"] - sheet["area_neutral"]) <= change + 1e-6 * sheet["area_neutral"]
    assert change > 0  # a cap cannot develop without one


def test_vertex_normals_and_curvature_of_a_sphere():
    cap = spherical_cap(R=50.0, deg=40.0, n=20)
    n = vertex_normals(cap)
    outward = cap.vertices / 50.0
    interior = np.linalg.norm(cap.vertices[:, :2], axis=1) < 50.0 * math.sin(math.radians(35))
    assert np.all(np.einsum("ij,ij->i", n[interior], outward[interior]) > 0.999)
    h = mean_curvature(cap, n)
    # bends away from its outward normals; barycentric areas make single values rough (20 %)
    assert np.all(h[interior] < 0)
    assert np.mean(h[interior]) == pytest.approx(-1 / 50.0, rel=0.02)


def test_an_offset_beyond_the_radius_is_refused():
    """A 1.5 mm offset towards the axis of a 1 mm bend folds the sheet."""
    th = np.linspace(-np.pi / 2, 0.0, 17)
    prof = np.vstack([np.column_stack([np.linspace(-20, 0, 11)[:-1], np.full(10, -1.0)]),
                      np.column_stack([1.0 * np.cos(th), 1.0 * np.sin(th)]),
                      np.column_stack([np.full(10, 1.0), np.linspace(0, 20, 11)[1:]])])
    with pytest.raises(ThicknessError, match="folds"):
        develop(extrude(prof), thickness=3.0, k_factor=0.5, side="outer")


def test_an_offset_close_to_the_radius_is_warned_about():
    th = np.linspace(-np.pi / 2, 0.0, 17)
    prof = np.vstack([np.column_stack([np.linspace(-20, 0, 11)[:-1], np.full(10, -2.0)]),
                      np.column_stack([2.0 * np.cos(th), 2.0 * np.sin(th)]),
                      np.column_stack([np.full(10, 2.0), np.linspace(0, 20, 11)[1:]])])
    blank = develop(extrude(prof), thickness=2.5, k_factor=0.5, side="outer")
    assert any("half their radius" in w for w in blank.warnings)


@pytest.mark.parametrize("kw,match", [
    (dict(thickness="auto", side="inner"), "no solid"),
    (dict(thickness=2.0), "which side"),
])
def test_a_mesh_must_say_what_it_cannot_know(kw, match):
    with pytest.raises(ThicknessError, match=match):
        develop(extrude(profile(R_IN, 0.0)), **kw)


@pytest.mark.parametrize("kw", [dict(thickness=-1.0), dict(thickness=0.0), dict(thickness="thick"),
                                dict(k_factor=1.5), dict(k_factor=-0.1), dict(side="middle")])
def test_bad_sheet_options_are_refused(kw):
    with pytest.raises(InputError):
        FlattenOptions(**kw)


def test_options_accept_auto_and_numbers():
    assert FlattenOptions(thickness="auto").thickness == "auto"
    assert FlattenOptions(thickness=2).thickness == 2.0
    assert FlattenOptions(thickness=2).sheet_kwargs() == {"thickness": 2.0, "k_factor": 0.5, "side": "auto"}


def test_neutral_surface_planar_plate_moves_without_changing():
    V = np.array([[0, 0, 0], [10, 0, 0], [10, 5, 0], [0, 5, 0]], dtype=float)
    plate = SurfaceMesh(V, quads=[[0, 1, 2, 3]])
    out, info = neutral_surface(plate, 2.0, 0.3, "inner")
    assert info["detected"] == "flat"
    np.testing.assert_allclose(out[:, :2], V[:, :2])
    assert np.ptp(out[:, 2]) == 0 and abs(out[0, 2]) == pytest.approx(0.6)
    assert info["area_neutral"] == pytest.approx(50.0)


def test_cli_states_the_sheet_and_writes_the_neutral_blank(tmp_path):
    import ezdxf

    mesh = extrude(profile(R_IN + T, T), kind="tri")
    src = tmp_path / "plate.obj"
    write_mesh(str(src), mesh.vertices, mesh.triangles, mesh.quads)
    out, js = tmp_path / "plate.dxf", tmp_path / "plate.json"
    code = main(["flatten", str(src), "-o", str(out), "--json", str(js), "--thickness", "2", "--k-factor", "0.44",
                 "--side", "outer", "--quiet"])
    assert code == 0
    m = json.loads(js.read_text())
    assert m["sheet"]["thickness"] == 2.0 and m["sheet"]["k_factor"] == 0.44 and m["sheet"]["side"] == "outer"
    assert m["sheet"]["area_neutral"] < m["sheet"]["area_selected"]
    assert m["options"]["thickness"] == 2.0
    doc = ezdxf.readfile(str(out))
    outer = [e for e in doc.modelspace().query("LWPOLYLINE") if e.dxf.layer == "CUT_OUTER"]
    pts = np.array([p[:2] for e in outer for p in e.get_points()])
    c = pts - pts.mean(axis=0)
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    length, width = np.sort(np.ptp(c @ vt.T, axis=0))[::-1]
    assert abs(length - developed(0.44)) < DEVELOPMENT_TOL_MM and abs(width - WIDTH) < DEVELOPMENT_TOL_MM


@pytest.mark.parametrize("args,match", [(["--thickness", "auto", "--side", "inner"], "no solid"),
                                        (["--thickness", "2"], "which side"),
                                        (["--thickness", "-2", "--side", "inner"], "thickness")])
def test_cli_refuses_in_one_line(tmp_path, capsys, args, match):
    mesh = extrude(profile(R_IN, 0.0))
    src = tmp_path / "plate.obj"
    write_mesh(str(src), mesh.vertices, mesh.triangles, mesh.quads)
    code = main(["flatten", str(src), "-o", str(tmp_path / "p.dxf"), "--quiet"] + args)
    err = capsys.readouterr().err
    assert code == 2 and match in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "p.dxf").exists()


def test_report_and_summary_state_the_sheet(tmp_path, capsys):
    from rreo_core.formats.report import write_blank_report

    blank = develop(extrude(profile(R_IN, 0.0)), thickness=T, k_factor=0.44, side="inner")
    info = write_blank_report(tmp_path / "r.svg", blank)
    rows = dict(map(tuple, info["panel"]))
    assert rows["sheet"] == "t 2 mm, K 0.44, side inner"
    sheet = blank.metrics["sheet"]
    assert rows["area selected / neutral"] == f"{sheet['area_selected']:.2f} / {sheet['area_neutral']:.2f} mm²"
    assert "K 0.44" in (tmp_path / "r.svg").read_text()
    mesh = extrude(profile(R_IN, 0.0))
    src = tmp_path / "plate.obj"
    write_mesh(str(src), mesh.vertices, mesh.triangles, mesh.quads)
    assert main(["flatten", str(src), "-o", str(tmp_path / "p.dxf"), "--thickness", "2", "--side", "inner"]) == 0
    err = capsys.readouterr().err
    assert "sheet: t 2 mm, K 0.5, side inner (inner): neutral surface" in err
