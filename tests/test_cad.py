"""CAD path on CadQuery-generated parts: exact developments, welding, orientation, quads, errors."""

from __future__ import annotations

import importlib.util
import os
import sys

import numpy as np
import pytest

if os.environ.get("CI", "").lower() == "true":
    import cadquery as cq  # in CI the CAD path is mandatory: fail, do not skip
else:
    cq = pytest.importorskip("cadquery", reason="CadQuery is not installed (pip install rreo[cad])")

from rreo_core import flatten
from rreo_core.cad import format_face_table, list_faces, load_meshes, load_shape, mesh_faces
from rreo_core.errors import CadError, ClosedSurfaceError
from rreo_core.outline import outline

pytestmark = pytest.mark.cad

#: Accuracy target of the issue: exact development within 0.02 mm at default settings.
DEVELOPMENT_TOL_MM = 0.02
HAS_GMSH = importlib.util.find_spec("gmsh") is not None
HAS_QUALITY = importlib.util.find_spec("rreo_core.quality") is not None
needs_gmsh = pytest.mark.skipif(not HAS_GMSH and os.environ.get("CI") != "true", reason="gmsh not installed")
needs_develop = pytest.mark.skipif(not HAS_QUALITY, reason="rreo_core.quality (the lead's certificate) not in the tree yet")


def fit_residual(uv, ref):
    """Max distance (mm) between flat points and the exact development after the best rigid fit.

    A mirror image is allowed (the exact map's handedness is arbitrary); flips are tested
    separately through the solver's ``flipped`` count.
    """
    a = uv - uv.mean(axis=0)
    b = ref - ref.mean(axis=0)
    best = np.inf
    for mirror in (1.0, -1.0):
        am = a * [1.0, mirror]
        u, _, vt = np.linalg.svd(am.T @ b)
        d = np.sign(np.linalg.det(u @ vt))
        r = u @ np.diag([1.0, d]) @ vt
        best = min(best, float(np.linalg.norm(am @ r - b, axis=1).max()))
    return best


def angle_around_z(v):
    th = np.arctan2(v[:, 1], v[:, 0])
    return np.where(th < -1e-9, th + 2 * np.pi, th)


def faces_of_type(shape, kind):
    return [i + 1 for i, f in enumerate(shape.Faces()) if f.geomType() == kind]


def filleted_box():
    """Box 100 (x) x 60 (y) x 40 (z) centred, top-front edge (y = 30, z = 20) filleted r = 10."""
    return cq.Workplane().box(100, 60, 40).edges("|X and >Z and >Y").fillet(10).val()


def spherical_cap(R=40.0, h=20.0):
    """Sphere of radius R cut by the plane z = R - h: the cap face of height h."""
    return cq.Workplane().sphere(R).cut(cq.Workplane().box(4 * R, 4 * R, 4 * R).translate((0, 0, R - h - 2 * R))).val()


# ---------------------------------------------------------------------------------- developable faces
@pytest.mark.parametrize("R, H, deg", [(50.0, 150.0, 180.0), (100.0, 120.0, 120.0), (30.0, 100.0, 270.0)])
def test_cylinder_face_flattens_to_exact_rectangle(R, H, deg):
    s = cq.Solid.makeCylinder(R, H, cq.Vector(0, 0, 0), cq.Vector(0, 0, 1), deg)
    (m,), info = mesh_faces(s.wrapped, faces_of_type(s, "CYLINDER"))
    v = m.vertices
    # every node (boundary ones included) lies on the true cylinder
    assert np.abs(np.hypot(v[:, 0], v[:, 1]) - R).max() < 1e-6
    ref = np.stack([R * angle_around_z(v), v[:, 2]], axis=1)
    r = flatten(m)
    assert r.converged and r.metrics["flipped"] == 0
    assert fit_residual(r.uv, ref) < DEVELOPMENT_TOL_MM
    o = outline(m, r.uv)
    assert len(o.loops) == 1
    assert o.area == pytest.approx(R * np.radians(deg) * H, rel=2e-4)
    assert info["source"] == "occ-brepmesh" and 0 < info["linear_deflection"] <= 0.01


@pytest.mark.parametrize("R1, R2, H, deg", [(60.0, 20.0, 100.0, 180.0), (100.0, 40.0, 150.0, 240.0)])
def test_cone_face_flattens_to_exact_annular_sector(R1, R2, H, deg):
    s = cq.Solid.makeCone(R1, R2, H, cq.Vector(0, 0, 0), cq.Vector(0, 0, 1), deg)
    (m,), _ = mesh_faces(s.wrapped, faces_of_type(s, "CONE"))
    v = m.vertices
    z_apex = -R1 * H / (R2 - R1)
    slant = np.hypot(R1 - R2, H)
    rho = np.hypot(np.hypot(v[:, 0], v[:, 1]), v[:, 2] - z_apex)  # distance to the apex
    phi = angle_around_z(v) * abs(R1 - R2) / slant  # development angle
    ref = np.stack([rho * np.cos(phi), rho * np.sin(phi)], axis=1)
    r = flatten(m)
    assert r.converged and r.metrics["flipped"] == 0
    assert fit_residual(r.uv, ref) < DEVELOPMENT_TOL_MM
    # outline: annular sector between slant radii rho1, rho2 over the angle phi
    rho2, rho1 = R2 / (R1 - R2) * slant, R1 / (R1 - R2) * slant
    sector = 0.5 * np.radians(deg) * abs(R1 - R2) / slant * (rho1**2 - rho2**2)
    assert outline(m, r.uv).area == pytest.approx(sector, rel=2e-4)


def test_top_fillet_front_of_a_box_flatten_into_one_exact_rectangle():
    b = filleted_box()
    kinds = [f.geomType() for f in b.Faces()]
    top = [i + 1 for i, f in enumerate(b.Faces()) if f.geomType() == "PLANE" and f.Center().z > 19.9]
    front = [i + 1 for i, f in enumerate(b.Faces()) if f.geomType() == "PLANE" and f.Center().y > 29.9]
    fillet = [kinds.index("CYLINDER") + 1]
    meshes, info = mesh_faces(b.wrapped, top + fillet + front)
    assert len(meshes) == 1 and sorted(info["groups"][0]) == sorted(top + fillet + front)
    m = meshes[0]
    m.check_topology()  # welded and consistently oriented across the shared edges
    v = m.vertices
    # exact development: x stays, s = arc length along the section from the back edge of the top
    r_f = 10.0
    phi = np.arctan2(v[:, 1] - 20.0, v[:, 2] - 10.0)  # 0 on top, pi/2 at the front
    s = np.where(
        v[:, 2] > 10.0 + 1e-9,
        np.where(v[:, 1] <= 20.0 + 1e-9, v[:, 1] + 30.0, 50.0 + r_f * phi),
        50.0 + r_f * np.pi / 2 + (10.0 - v[:, 2]),
    )
    ref = np.stack([v[:, 0], s], axis=1)
    r = flatten(m)
    assert r.metrics["flipped"] == 0
    assert fit_residual(r.uv, ref) < DEVELOPMENT_TOL_MM
    width = 50.0 + r_f * np.pi / 2 + 30.0
    o = outline(m, r.uv)
    assert len(o.loops) == 1 and o.area == pytest.approx(100.0 * width, rel=1e-4)
    # outward normals: every element normal points away from the box
    t = m.triangles
    n = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    c = v[t].mean(axis=1) - [0.0, 20.0, 10.0]  # from the fillet axis, valid on all three faces
    assert np.all(np.einsum("ij,ij->i", n, c) > 0)


def test_spherical_cap_area_and_no_flips():
    cap = spherical_cap()
    k = faces_of_type(cap, "SPHERE")
    # the default (seams="auto") keeps the doubly curved cap an uncut disc (seams="cut"
    # would slit it along the seam, tested in test_seams.py)
    (m,), info = mesh_faces(cap.wrapped, k)
    exact = 2 * np.pi * 40.0 * 20.0
    assert m.area() == pytest.approx(exact, rel=1e-3)
    (loop,) = m.boundary_loops()  # the pole is welded, no seam slit: the loop is the rim
    rim = m.vertices[loop]
    assert np.linalg.norm(np.roll(rim, -1, axis=0) - rim, axis=1).sum() == pytest.approx(
        2 * np.pi * np.sqrt(40.0**2 - 20.0**2), rel=1e-4
    )
    assert info["seam_edges_cut"] == [0] and info["seams"] == "auto"
    with pytest.raises(CadError, match="seams must be one of 'auto', 'cut', 'weld'"):
        mesh_faces(cap.wrapped, k, seams="open")
    r = flatten(m)
    assert r.converged and r.metrics["flipped"] == 0
    assert outline(m, r.uv).area == pytest.approx(exact, rel=0.02)  # doubly curved: some stretch


def test_full_sphere_is_closed_once_welded_and_refused_before_its_seam_is_cut():
    with pytest.raises(ClosedSurfaceError, match="choose the faces"):
        mesh_faces(cq.Solid.makeSphere(30).wrapped, None, linear_deflection=0.05, seams="weld")


# ---------------------------------------------------------------------------------- quads (gmsh)
def quad_quality(m):
    """Min and max corner angle (deg) of all elements, in 3D."""
    out = []
    for el in (m.triangles, m.quads):
        if len(el):
            p = m.vertices[el]
            a, b = np.roll(p, -1, axis=1) - p, np.roll(p, 1, axis=1) - p
            cos = np.einsum("ijk,ijk->ij", a, b) / np.linalg.norm(a, axis=2) / np.linalg.norm(b, axis=2)
            out.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    a = np.concatenate([x.ravel() for x in out])
    return a.min(), a.max()


@needs_gmsh
@pytest.mark.parametrize("which", ["cap", "fillet"])
def test_quad_mode_is_quad_dominant_well_shaped_and_as_good_as_triangles(which):
    if which == "cap":
        shape = spherical_cap()
        faces = faces_of_type(shape, "SPHERE")
    else:
        shape = filleted_box()
        faces = [i + 1 for i, f in enumerate(shape.Faces()) if f.Center().z > 19.9 or f.Center().y > 29.9]
        faces = sorted(set(faces) | set(faces_of_type(shape, "CYLINDER")))
    (mq,), info = mesh_faces(shape.wrapped, faces, element="quad", size=3.0)
    assert info["source"] == "gmsh"
    assert len(mq.quads) / mq.n_elements >= 0.8
    lo, hi = quad_quality(mq)
    assert lo > 25 and hi < 155, (lo, hi)
    mq.check_topology()
    (mt,), _ = mesh_faces(shape.wrapped, faces)
    rq, rt = flatten(mq), flatten(mt)
    assert rq.metrics["flipped"] == 0
    assert rq.metrics["d_area"] <= 2 * rt.metrics["d_area"] + 1e-4
    assert mq.area() == pytest.approx(mt.area(), rel=2e-3)
    # quads follow the OCC face orientation: outward like the triangles
    if which == "cap":
        q = mq.quads
        v = mq.vertices
        n = np.cross(v[q[:, 2]] - v[q[:, 0]], v[q[:, 3]] - v[q[:, 1]])
        assert np.all(np.einsum("ij,ij->i", n, v[q].mean(axis=1)) > 0)


def test_missing_gmsh_gives_install_hint(monkeypatch):
    monkeypatch.setitem(sys.modules, "gmsh", None)  # makes `import gmsh` raise ImportError
    s = cq.Solid.makeBox(10, 10, 10)
    with pytest.raises(CadError, match="pip install gmsh"):
        mesh_faces(s.wrapped, [1], element="quad")


# ---------------------------------------------------------------------------------- faces table
def test_list_faces_numbers_types_holes_and_adjacency():
    plate = cq.Workplane().box(80, 50, 4).faces(">Z").workplane().pushPoints([(-20, 0), (20, 0)]).hole(8).val()
    b = filleted_box()
    rows = list_faces(b.wrapped)
    assert [r["number"] for r in rows] == list(range(1, len(b.Faces()) + 1))
    assert [r["type"] for r in rows] == [f.geomType().lower() for f in b.Faces()]
    assert [r["area"] for r in rows] == pytest.approx([f.Area() for f in b.Faces()], rel=1e-6)
    fil = [r for r in rows if r["type"] == "cylinder"][0]
    assert not fil["doubly_curved"] and len(fil["adjacent"]) == 4  # top, front and two sides
    prow = list_faces(plate.wrapped)
    top = [r for r, f in zip(prow, plate.Faces()) if f.geomType() == "PLANE" and f.Center().z > 1.9][0]
    assert top["holes"] == 2
    cap_rows = list_faces(spherical_cap().wrapped)
    assert [r["doubly_curved"] for r in cap_rows] == [r["type"] == "sphere" for r in cap_rows]
    table = format_face_table(rows)
    assert len(table.splitlines()) == len(rows) + 1 and "cylinder" in table


# ---------------------------------------------------------------------------------- files and errors
def test_step_round_trip_and_file_errors(tmp_path):
    b = filleted_box()
    step = tmp_path / "part.step"
    cq.exporters.export(cq.Workplane().add(b), str(step))
    shape = load_shape(step)
    assert len(list_faces(shape)) == len(b.Faces())
    meshes, info = load_meshes(step, "1")
    assert len(meshes) == 1 and info["n_faces_in_file"] == len(b.Faces())
    n = len(b.Faces())
    with pytest.raises(CadError, match=f"face 99 does not exist: the part has {n} faces"):
        load_meshes(step, [99])
    with pytest.raises(ClosedSurfaceError, match="choose the faces"):
        load_meshes(step, seams="weld")  # a closed solid without a face selection, its seams welded
    data = step.read_bytes()
    cut = tmp_path / "cut.step"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(CadError, match="truncated"):
        load_shape(cut)
    for name, content, msg in [
        ("a.obj", b"v 0 0 0\n", "unknown CAD file extension"),
        ("missing.step", None, "no such file"),
        ("empty.igs", b"", "empty"),
        ("junk.brep", b"not a brep at all\n", "not a readable BREP"),
    ]:
        p = tmp_path / name
        if content is not None:
            p.write_bytes(content)
        with pytest.raises(CadError, match=msg):
            load_shape(p)
    with pytest.raises(CadError, match="cannot read face selection"):
        load_meshes(step, "1,x")


# ---------------------------------------------------------------------------------- CadQuery API
@needs_develop
def test_flatten_faces_with_selectors_to_cq_and_plugin(tmp_path):
    import rreo_core.cad.cadquery as rc

    part = cq.Workplane().box(100, 60, 40).edges("|X and >Z and >Y").fillet(10)
    blank = rc.flatten_faces(part, [">Z", ">Y", "%CYLINDER"])
    width = 50.0 + 10.0 * np.pi / 2 + 30.0
    assert blank.metrics["n_parts"] == 1
    assert blank.outline.area == pytest.approx(100.0 * width, rel=1e-4)
    assert sorted(blank.metrics["size"].values()) == pytest.approx(sorted([100.0, width]), abs=0.02)
    assert 0 < blank.metrics["deflection"] <= 0.01
    face = blank.to_cq()
    assert isinstance(face, cq.Face) and face.isValid()
    assert face.Area() == pytest.approx(100.0 * width, rel=1e-4)
    sheet = cq.Workplane().add(face).extrude(1.5)
    assert sheet.val().Volume() == pytest.approx(1.5 * 100.0 * width, rel=1e-4)
    # plugin: faces selected on the stack; the same blank as by numbers
    b2 = part.faces(">Z").flatten()
    assert b2.metrics["tessellation"]["faces"] == rc.select_faces(part, ">Z")[1]
    assert b2.outline.area == pytest.approx(100.0 * 50.0, rel=1e-6)
    # a plate with holes: to_cq keeps the holes, the DXF has them as inner loops
    plate = cq.Workplane().box(80, 50, 4).faces(">Z").workplane().pushPoints([(-20, 0), (20, 0)]).hole(8)
    pb = rc.flatten_faces(plate, ">Z")
    pf = pb.to_cq()
    assert len(pf.innerWires()) == 2
    # the same fitted geometry as the DXF: true circles for the holes, four lines outside
    assert [e.geomType() for w in pf.innerWires() for e in w.Edges()] == ["CIRCLE", "CIRCLE"]
    assert [e.geomType() for e in pf.outerWire().Edges()] == ["LINE"] * 4
    radii = sorted(e.radius() for w in pf.innerWires() for e in w.Edges())
    assert radii == pytest.approx([4.0, 4.0], abs=0.01)
    assert pf.Area() == pytest.approx(80 * 50 - 2 * np.pi * 16, rel=1e-5)
    poly = pb.to_cq(geometry="polyline")
    assert all(e.geomType() == "LINE" for e in poly.Edges())
    # a plate with rounded corners: four lines and four quarter arcs of the fillet's radius
    rounded = cq.Workplane().box(80, 50, 4).edges("|Z").fillet(6)
    rf = rc.flatten_faces(rounded, ">Z").to_cq()
    kinds = sorted(e.geomType() for e in rf.Edges())
    assert kinds == ["CIRCLE"] * 4 + ["LINE"] * 4
    assert [e.radius() for e in rf.Edges() if e.geomType() == "CIRCLE"] == pytest.approx([6.0] * 4, abs=0.01)
    assert rf.Area() == pytest.approx(80 * 50 - (4 - np.pi) * 36, rel=1e-5)
    # two separate faces -> two parts side by side, a Workplane of two faces
    two = rc.flatten_faces(plate, [">Z", "<Z"])
    assert two.metrics["n_parts"] == 2
    wp = two.to_cq()
    assert isinstance(wp, cq.Workplane) and len(wp.vals()) == 2
    with pytest.raises(CadError, match="matches no face"):
        rc.flatten_faces(part, "%SPHERE")
