"""Full periodic faces unroll along their seam, caps stay uncut, alike in every front end.

Seams (edges closed on their face) of developable faces are cut after the topological weld
(``seams="auto"``, the default); seams of doubly curved faces, poles and edges shared between
selected faces stay welded.  Expected values are the exact developments:
a full cylinder face R x H is the rectangle 2 pi R x H, a full cone frustum face is the
annular sector of angle 2 pi R / s between the slant radii s1 and s2.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import textwrap

import numpy as np
import pytest

from rreo_core.cad.seams import cut_along_edges, cut_mesh
from rreo_core.mesh import SurfaceMesh

CI = os.environ.get("CI", "").lower() == "true"
if CI:
    import cadquery as cq  # mandatory in CI: fail, do not skip
else:
    cq = pytest.importorskip("cadquery", reason="CadQuery is not installed (pip install rreo[cad])")

from rreo_core.cad import mesh_faces  # noqa: E402
from rreo_core.cad.cadquery import flatten_faces  # noqa: E402
from rreo_core.errors import ClosedSurfaceError  # noqa: E402
from test_cad import fit_residual  # noqa: E402  (best rigid fit, mirror allowed)

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: Accuracy target of issue 4: exact development within 0.02 mm at default settings.
DEVELOPMENT_TOL_MM = 0.02
#: The cylinder of the brief.
R_CYL, H_CYL = 40.0, 120.0
#: The spherical cap of the brief: makeSphere(100, angleDegrees1=50, angleDegrees2=90).
R_CAP, LAT_CAP = 100.0, 50.0
#: Chord deflection (mm) for the R 100 cap: the default (3 um) makes ~100x the elements.
CAP_DEFLECTION_MM = 0.05
#: Coarser chord deflection (mm) for the hemisphere's solve: at the default (3 um) the
#: doubly curved face has ~10x the elements and takes ~20 s to flatten.
SPHERE_DEFLECTION_MM = 0.02


# ---------------------------------------------------------------------------------- helpers
def min_area_rectangle(points):
    """Sorted side lengths (2,) of the smallest-area rectangle around (k, 2) points.

    One side of the optimal rectangle is collinear with a convex-hull edge, so every hull
    edge direction is tried: the dimensions do not depend on how the blank is turned.
    """
    from scipy.spatial import ConvexHull

    h = points[ConvexHull(points).vertices]
    e = np.roll(h, -1, axis=0) - h
    ang = np.arctan2(e[:, 1], e[:, 0])
    c, s = np.cos(ang), np.sin(ang)
    w = np.ptp(h @ np.stack([c, s]), axis=0)
    d = np.ptp(h @ np.stack([-s, c]), axis=0)
    k = int(np.argmin(w * d))
    return np.sort([w[k], d[k]])


def unrolled_angle(mesh):
    """(n,) angle about z in [0, 2 pi] of each vertex, the seam copies told apart.

    A vertex on the seam (angle 0) is put at 2 pi when its elements lie on the 2 pi side,
    which is only possible when the two sides of the seam have separate vertices.
    """
    v = mesh.vertices
    th = np.mod(np.arctan2(v[:, 1], v[:, 0]), 2 * np.pi)
    th = np.where(th > 2 * np.pi - 1e-6, 0.0, th)  # -0.0 and rounding just below the seam
    t = mesh.triangles
    c = v[t].mean(axis=1)
    tc = np.mod(np.arctan2(c[:, 1], c[:, 0]), 2 * np.pi)
    side = np.zeros(len(v))
    np.maximum.at(side, t.ravel(), np.repeat(tc, 3))
    return np.where((th < 1e-6) & (side > np.pi), 2 * np.pi, th)


def n_edges(mesh):
    e = np.concatenate([mesh.triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), mesh.quads[:, [0, 1, 1, 2, 2, 3, 3, 0]].reshape(-1, 2)])
    return len(np.unique(np.sort(e, axis=1), axis=0))


def euler_characteristic(mesh):
    """V - E + F: 1 for a disc, 0 for a tube."""
    return mesh.n_vertices - n_edges(mesh) + mesh.n_elements


# ---------------------------------------------------------------------------------- the cut itself
def test_cut_mesh_opens_a_tube_of_triangles_and_quads_into_a_strip():
    # a ring of 6 quads and 6 triangle pairs around z, welded: a tube (Euler 0)
    k = 6
    ang = 2 * np.pi * np.arange(k) / k
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    v = np.concatenate([np.c_[ring, np.zeros(k)], np.c_[ring, np.ones(k)], np.c_[ring, 2 * np.ones(k)]])
    i = np.arange(k)
    j = (i + 1) % k
    quads = np.stack([i, j, j + k, i + k], axis=1)
    tris = np.concatenate([np.stack([i + k, j + k, j + 2 * k], axis=1), np.stack([i + k, j + 2 * k, i + 2 * k], axis=1)])
    tube = SurfaceMesh(v, tris, quads)
    assert euler_characteristic(tube) == 0 and len(tube.boundary_loops()) == 2
    seam = [[0, k], [k, 2 * k]]  # the generator at angle 0, both rows
    t, q, src = cut_mesh(tris, quads, seam)
    strip = SurfaceMesh(v[src], t, q)
    assert euler_characteristic(strip) == 1 and len(strip.boundary_loops()) == 1
    # exactly the 3 nodes on the seam are doubled, elements keep their order and positions
    assert len(src) == 3 * k + 3 and sorted(np.flatnonzero(np.bincount(src) == 2)) == [0, k, 2 * k]
    np.testing.assert_array_equal(v[src][t], v[tris])
    np.testing.assert_array_equal(v[src][q], v[quads])
    strip.check_topology()  # still consistently oriented, manifold
    # a cut that ends inside the mesh (only the lower row) opens a slit, not a strip
    t1, q1, src1 = cut_mesh(tris, quads, [[k, 0]])
    assert len(src1) == 3 * k + 1  # only node 0 (on the open boundary) is doubled
    # non-edges are ignored; the triangles-only form used by the FreeCAD adapter agrees
    t2, _, src2 = cut_mesh(tris, None, [[0, 2 * k + 3]])
    t3, src3 = cut_along_edges(tris, [[0, 2 * k + 3]])
    np.testing.assert_array_equal(t2, t3)
    np.testing.assert_array_equal(src2, src3)


# ---------------------------------------------------------------------------------- full faces
def test_full_cylinder_face_unrolls_into_the_exact_rectangle():
    solid = cq.Solid.makeCylinder(R_CYL, H_CYL)
    blank = flatten_faces(solid, [1])  # default settings: seams="auto" cuts the cylinder's seam
    assert blank.metrics["tessellation"]["seams"] == "auto"
    assert blank.metrics["tessellation"]["seam_faces_cut"] == [1]
    assert blank.metrics["n_parts"] == 1 and blank.metrics["n_holes"] == 0
    assert blank.info["repair"] is False and blank.info["seam_edges_cut"] > 0
    assert blank.metrics["tessellation"]["exact"] is True
    width, length = min_area_rectangle(blank.outline.outer[0].points)
    assert width == pytest.approx(H_CYL, abs=DEVELOPMENT_TOL_MM)
    assert length == pytest.approx(2 * np.pi * R_CYL, abs=DEVELOPMENT_TOL_MM)
    perimeter = 2 * (H_CYL + 2 * np.pi * R_CYL)
    assert blank.outline.area == pytest.approx(2 * np.pi * R_CYL * H_CYL, abs=DEVELOPMENT_TOL_MM * perimeter)
    # every node where the exact development puts it (the seam copies on opposite ends)
    (part,) = blank.parts
    m = part.mesh
    ref = np.stack([R_CYL * unrolled_angle(m), m.vertices[:, 2]], axis=1)
    assert fit_residual(part.uv, ref) < DEVELOPMENT_TOL_MM
    assert euler_characteristic(m) == 1 and blank.metrics["flipped"] == 0


def test_develop_cad_meshes_keeps_the_cut_seam_open_which_a_repair_would_weld_shut():
    from rreo_core.cad import develop_cad_meshes
    from rreo_core.repair import repair

    solid = cq.Solid.makeCylinder(R_CYL, H_CYL)
    (m,), info = mesh_faces(solid.wrapped, [1])
    assert info["exact"] is True and info["seam_faces_cut"] == [1]
    blank = develop_cad_meshes([m])
    (loop,) = blank.outline.loops  # the rectangle: one loop
    width, length = min_area_rectangle(loop.points)
    assert width == pytest.approx(H_CYL, abs=DEVELOPMENT_TOL_MM)
    assert length == pytest.approx(2 * np.pi * R_CYL, abs=DEVELOPMENT_TOL_MM)
    # what the default spares: the engine's repair welds the seam's two sides together again
    assert len(m.boundary_loops()) == 1 and len(repair(m).mesh.boundary_loops()) == 2


def test_full_cone_face_unrolls_into_the_exact_annular_sector():
    r1, r2, h = 60.0, 30.0, 100.0
    solid = cq.Solid.makeCone(r1, r2, h)
    assert solid.Faces()[0].geomType() == "CONE"
    blank = flatten_faces(solid, [1])
    slant = np.hypot(r1 - r2, h)
    s1, s2 = r1 / (r1 - r2) * slant, r2 / (r1 - r2) * slant  # slant radii from the apex
    phi = 2 * np.pi * r1 / s1  # sector angle
    (part,) = blank.parts
    m = part.mesh
    z_apex = r1 * h / (r1 - r2)
    rho = np.hypot(np.hypot(m.vertices[:, 0], m.vertices[:, 1]), m.vertices[:, 2] - z_apex)
    a = unrolled_angle(m) * r1 / s1
    ref = np.stack([rho * np.cos(a), rho * np.sin(a)], axis=1)
    assert fit_residual(part.uv, ref) < DEVELOPMENT_TOL_MM
    assert np.ptp(a) == pytest.approx(phi, rel=1e-9)
    (loop,) = blank.metrics["loops"]
    exact_perimeter = 2 * (s1 - s2) + phi * (s1 + s2)
    assert loop["length_2d"] == pytest.approx(exact_perimeter, abs=4 * DEVELOPMENT_TOL_MM)
    sector = 0.5 * phi * (s1**2 - s2**2)
    assert blank.outline.area == pytest.approx(sector, abs=DEVELOPMENT_TOL_MM * exact_perimeter)


def test_half_sphere_pole_is_welded_and_the_seam_slit_ends_there():
    r = 40.0
    half = cq.Workplane().sphere(r).cut(cq.Workplane().box(4 * r, 4 * r, 4 * r).translate((0, 0, -2 * r))).val()
    k = [f.geomType() for f in half.Faces()].index("SPHERE") + 1
    exact = 2 * np.pi * r**2
    (m,), info = mesh_faces(half.wrapped, [k], seams="cut")  # every seam cut
    assert m.area() == pytest.approx(exact, rel=1e-3)  # nothing missing at the pole
    assert info["seam_edges_cut"][0] > 0 and euler_characteristic(m) == 1
    (loop,) = m.boundary_loops()
    pole = np.flatnonzero(np.linalg.norm(m.vertices - [0.0, 0.0, r], axis=1) < 1e-9)
    assert len(pole) == 1 and pole[0] in loop  # one pole node: the tip of the slit, no hole
    # the slit runs along the seam: equator + both seam sides (quarter meridians)
    v = m.vertices[loop]
    length = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1).sum()
    assert length == pytest.approx(2 * np.pi * r + np.pi * r, rel=1e-4)
    blank = flatten_faces(half, [k], linear_deflection=SPHERE_DEFLECTION_MM, seams="cut")
    assert blank.ok and blank.metrics["flipped"] == 0 and len(blank.outline.loops) == 1
    # doubly curved: the blank stretches a little (measured +0.2 %)
    assert blank.outline.area == pytest.approx(blank.metrics["area_3d"], rel=1e-2)


def cap_solid():
    return cq.Solid.makeSphere(R_CAP, angleDegrees1=LAT_CAP, angleDegrees2=90)


def test_spherical_cap_gets_no_seam_cut_under_auto():
    solid = cap_solid()
    assert [f.geomType() for f in solid.Faces()][0] == "SPHERE"
    (m,), info = mesh_faces(solid.wrapped, [1], linear_deflection=CAP_DEFLECTION_MM)  # default: auto
    (w,), winfo = mesh_faces(solid.wrapped, [1], linear_deflection=CAP_DEFLECTION_MM, seams="weld")
    assert info["seams"] == "auto" and info["seam_edges_cut"] == [0] and info["seam_faces_cut"] == []
    # exactly the welded mesh: no node doubled along the seam, one loop = the rim
    np.testing.assert_array_equal(m.vertices, w.vertices)
    np.testing.assert_array_equal(m.triangles, w.triangles)
    assert len(np.unique(np.round(m.vertices, 9), axis=0)) == m.n_vertices
    assert euler_characteristic(m) == 1
    (loop,) = m.boundary_loops()
    rim = m.vertices[loop]
    assert np.allclose(rim[:, 2], R_CAP * np.sin(np.radians(LAT_CAP)), atol=1e-9)  # no seam nodes in it
    r_rim = R_CAP * np.cos(np.radians(LAT_CAP))
    chord = CAP_DEFLECTION_MM / (3 * r_rim)  # relative shortening of chords with this sagitta
    length = np.linalg.norm(np.roll(rim, -1, axis=0) - rim, axis=1).sum()
    assert 0 < 2 * np.pi * r_rim - length <= 2 * np.pi * r_rim * chord
    # seams="cut" would slit it from rim to pole: both sides of the 40 degree meridian join the loop
    (c,), cinfo = mesh_faces(solid.wrapped, [1], linear_deflection=CAP_DEFLECTION_MM, seams="cut")
    (cloop,) = c.boundary_loops()
    cv = c.vertices[cloop]
    slit = 2 * R_CAP * np.radians(90 - LAT_CAP)
    assert np.linalg.norm(np.roll(cv, -1, axis=0) - cv, axis=1).sum() == pytest.approx(2 * np.pi * r_rim + slit, rel=chord)
    # the blank: the same as with seams="weld", one loop, area of the cap up to the stretch
    auto = flatten_faces(solid, [1], linear_deflection=CAP_DEFLECTION_MM)
    weld = flatten_faces(solid, [1], linear_deflection=CAP_DEFLECTION_MM, seams="weld")
    assert auto.info["seam_edges_cut"] == 0 and len(auto.outline.loops) == 1
    assert auto.metrics["d_area"] == weld.metrics["d_area"]
    assert auto.outline.area == weld.outline.area
    exact = 2 * np.pi * R_CAP**2 * (1 - np.sin(np.radians(LAT_CAP)))
    # inscribed facets with sagitta <= the interior deflection (2x the edge one) lose < 2 delta / R
    interior = 2 * CAP_DEFLECTION_MM
    assert 0 < exact - auto.metrics["area_3d"] < exact * 2 * interior / R_CAP
    assert auto.outline.area == pytest.approx(auto.metrics["area_3d"], rel=2e-3)  # doubly curved: measured +0.04 %


def test_pointed_cone_is_cut_to_its_apex_and_unrolls_exactly():
    # developable, so auto cuts its seam although the seam ends at the apex (welded there
    # it measured D_area 0.048, max area strain 0.75)
    r, h = 60.0, 100.0
    solid = cq.Solid.makeCone(r, 0.0, h)
    blank = flatten_faces(solid, [1])
    assert blank.info["seam_edges_cut"] > 0 and len(blank.outline.loops) == 1
    s = np.hypot(r, h)
    assert blank.metrics["d_area"] < 1e-6
    (loop,) = blank.metrics["loops"]
    phi = 2 * np.pi * r / s  # sector of radius s
    assert loop["length_2d"] == pytest.approx(2 * s + phi * s, abs=4 * DEVELOPMENT_TOL_MM)
    assert blank.outline.area == pytest.approx(np.pi * r * s, abs=DEVELOPMENT_TOL_MM * (2 + phi) * s)


def test_cylinder_with_a_hole_in_its_wall_is_cut_and_a_torus_fillet_band_stays_a_ring():
    # a hole through the wall (on +y, away from the seam at +x): still a rolled rectangle, one hole
    solid = cq.Solid.makeCylinder(R_CYL, H_CYL)
    drill = cq.Solid.makeCylinder(10.0, 2 * R_CYL, cq.Vector(0, 0, H_CYL / 2), cq.Vector(0, 1, 0))
    holed = solid.cut(drill)
    k = [f.geomType() for f in holed.Faces()]
    side = [i + 1 for i, f in enumerate(holed.Faces()) if k[i] == "CYLINDER" and f.Area() > 1e4]
    blank = flatten_faces(holed, side)
    assert blank.metrics["tessellation"]["seam_faces_cut"] == side
    assert blank.metrics["n_parts"] == 1 and blank.metrics["n_holes"] == 1
    width, length = min_area_rectangle(blank.outline.outer[0].points)
    assert width == pytest.approx(H_CYL, abs=DEVELOPMENT_TOL_MM)
    assert length == pytest.approx(2 * np.pi * R_CYL, abs=DEVELOPMENT_TOL_MM)
    assert blank.metrics["d_area"] < 1e-6
    # a toroidal fillet ring (doubly curved band): welded, an annulus that develops into a ring
    top = cq.Workplane().add(solid).edges(">Z").fillet(8.0).val()
    kt = [i + 1 for i, f in enumerate(top.Faces()) if f.geomType() == "TORUS"]
    (m,), info = mesh_faces(top.wrapped, kt)
    assert info["seam_edges_cut"] == [0] and info["seam_faces_cut"] == []
    assert euler_characteristic(m) == 0 and len(m.boundary_loops()) == 2
    ring = flatten_faces(top, kt, linear_deflection=SPHERE_DEFLECTION_MM, force=True)
    assert ring.metrics["n_parts"] == 1 and ring.metrics["n_holes"] == 1 and ring.metrics["flipped"] == 0


def test_cylinder_and_its_end_disk_weld_on_the_circle_and_cut_at_the_seam():
    solid = cq.Solid.makeCylinder(R_CYL, H_CYL)
    kinds = [f.geomType() for f in solid.Faces()]
    disk = [i + 1 for i, f in enumerate(solid.Faces()) if kinds[i] == "PLANE" and f.Center().z < 1e-9]
    meshes, info = mesh_faces(solid.wrapped, [1] + disk)
    assert len(meshes) == 1 and sorted(info["groups"][0]) == sorted([1] + disk)
    (m,) = meshes
    m.check_topology()
    # a disc: the circle is welded (the disk and the tube share its nodes), the seam cut
    assert euler_characteristic(m) == 1
    (loop,) = m.boundary_loops()
    v = m.vertices[loop]
    length = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1).sum()
    assert length == pytest.approx(2 * np.pi * R_CYL + 2 * H_CYL, rel=1e-4)  # top circle + two seam sides
    # the slit ends on the welded circle: one boundary node at z = 0, the seam's end
    assert np.count_nonzero(np.abs(v[:, 2]) < 1e-9) == 1
    # one blank; a flat disk attached to a rolled rectangle is not developable, so its
    # certificate fails, which force=True accepts
    blank = flatten_faces(solid, [1] + disk, force=True)
    assert blank.metrics["n_parts"] == 1 and blank.metrics["tessellation"]["groups"] == [sorted([1] + disk)]


def test_closed_selections_are_refused_only_with_the_seams_welded():
    solid = cq.Solid.makeCylinder(R_CYL, H_CYL)
    for seams in ("weld",):  # also what --seams none asks of the CAD mesher
        with pytest.raises(ClosedSurfaceError, match="choose the faces"):
            mesh_faces(solid.wrapped, None, seams=seams)
    with pytest.raises(ClosedSurfaceError, match="choose the faces"):
        flatten_faces(solid, None, seams="none")
    (m,), info = mesh_faces(solid.wrapped, None)  # auto: passed on, develop opens it
    assert info["groups"] == [[1, 2, 3]]


@pytest.mark.parametrize("make, genus", [(lambda: cq.Solid.makeSphere(50), 0), (lambda: cq.Solid.makeTorus(60, 20), 1)])
def test_closed_cad_selections_are_cut_open_like_closed_meshes(make, genus):
    from rreo_core import cuts
    from rreo_core.blank import develop

    shape = make()
    coarse = dict(linear_deflection=2.0, angular_deflection=0.6)
    (m,), _ = mesh_faces(shape.wrapped, None, **coarse)
    assert len(m.boundary_loops()) == 0 and cuts.euler_genus(m)[0] == genus  # welded: closed
    # a few iterations: the blank of a whole sphere or torus fails its certificate anyway
    blank = flatten_faces(shape, None, **coarse, max_iter=10, force=True, marks="none")
    (part,) = blank.parts
    assert cuts.is_disk(part.mesh) and part.mesh.n_elements == m.n_elements
    seams = [c for c in blank.info["cuts"] if c["kind"] == "seam"]
    assert len(seams) == 1 + 2 * genus  # a slit, then the two loops of a torus
    # the same rule as for meshes: the welded CAD mesh developed as a mesh gives the same blank
    ref = develop(m, force=True, repair=False, max_iter=10)
    assert np.allclose(np.sort(ref.parts[0].result.area_strain), np.sort(part.result.area_strain))


def _line_edges(shape):
    """The numbers (FreeCAD's EdgeN) of the straight edges of a shape and their start points."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.GeomAbs import GeomAbs_Line
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS
    from OCP.TopTools import TopTools_IndexedMapOfShape

    emap = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape.wrapped, TopAbs_EDGE, emap)
    out = {}
    for i in range(1, emap.Extent() + 1):  # one per edge
        c = BRepAdaptor_Curve(TopoDS.Edge_s(emap.FindKey(i)))
        if c.GetType() == GeomAbs_Line:
            out[i] = np.array(c.Value(c.FirstParameter()).Coord())
    return out


def _half_cylinders_shell():
    """A full cylinder wall R_CYL x H_CYL of two half faces sewn along two straight edges."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Sewing

    half = cq.Solid.makeCylinder(R_CYL, H_CYL, angleDegrees=180).faces("%CYLINDER")
    sew = BRepBuilderAPI_Sewing(1e-6)
    sew.Add(half.wrapped)
    sew.Add(half.rotate((0, 0, 0), (0, 0, 1), 180).wrapped)
    sew.Perform()
    return cq.Shape.cast(sew.SewedShape())


def test_user_seam_on_a_brep_edge_unrolls_a_cylinder_into_its_exact_rectangle():
    shell = _half_cylinders_shell()
    lines = _line_edges(shell)
    assert len(lines) == 2
    (welded,), _ = mesh_faces(shell.wrapped, None)
    assert len(welded.boundary_loops()) == 2  # a tube, and auto cuts no CAD seam of it
    for k, start in lines.items():  # either straight edge: the exact rectangle, cut there
        blank = flatten_faces(shell, None, seams=f"Edge{k}", marks="none")
        tess = blank.metrics["tessellation"]
        assert tess["seam_brep_edges_cut"] == [k] and tess["seam_faces_cut"] == []
        assert blank.metrics["n_parts"] == 1
        (seam,) = blank.info["cuts"]  # the named edge, and nothing else was cut
        assert seam["kind"] == "seam" and seam["length"] == pytest.approx(H_CYL, rel=1e-9)
        (part,) = blank.parts
        bnd = part.mesh.vertices[np.unique(part.mesh.boundary_halfedges())]
        # the chord polygon of the tessellation around, the height along
        ring = np.sort(np.arctan2(bnd[np.abs(bnd[:, 2]) < 1e-9, 1], bnd[np.abs(bnd[:, 2]) < 1e-9, 0]))
        chord = np.sum(2 * R_CYL * np.sin(np.diff(np.concatenate([ring, ring[:1] + 2 * np.pi])) / 2))
        width, length = min_area_rectangle(blank.outline.outer[0].points)
        assert width == pytest.approx(H_CYL, rel=5e-4) and length == pytest.approx(chord, rel=5e-4)
        # cut along the named edge: each of its nodes (and no other) got a second copy
        on = np.linalg.norm(welded.vertices[:, :2] - start[:2], axis=1) < 1e-9
        assert part.mesh.n_vertices == welded.n_vertices + on.sum() and on.sum() >= 2
    both = flatten_faces(shell, None, seams=",".join(f"Edge{k}" for k in lines), marks="none")
    assert both.metrics["n_parts"] == 2  # two half shells
    assert both.outline.area == pytest.approx(flatten_faces(shell, None, marks="none").outline.area, rel=1e-9)


def test_user_brep_seam_is_a_cut_of_the_json_with_its_polyline_and_lips(tmp_path):
    from rreo_core.cli import main

    from rreo_core.cad import load_shape

    step = tmp_path / "tube.step"
    cq.exporters.export(_half_cylinders_shell(), str(step))
    k, start = next(iter(_line_edges(cq.Shape.cast(load_shape(str(step)))).items()))  # the file's numbering
    js = tmp_path / "tube.json"
    assert main(["flatten", str(step), "-o", str(tmp_path / "tube.dxf"), "--json", str(js), "--quiet",
                 "--seams", f"Edge{k}"]) == 0
    rec = json.loads(js.read_text())
    (seam,) = rec["cuts"]
    assert seam["kind"] == "seam" and seam["part"] == 0 and seam["branches"] == 0
    poly = np.array(seam["polyline_3d"])
    assert np.allclose(poly[:, :2], start[:2], atol=1e-9)  # along the named straight edge
    assert np.all(np.diff(poly[:, 2]) > 0) or np.all(np.diff(poly[:, 2]) < 0)  # in order along it
    assert seam["length"] == pytest.approx(H_CYL, rel=1e-9)
    lips = [np.array(q) for q in seam["lips_2d"]]
    assert len(lips) == 2 and all(len(q) == len(poly) for q in lips)
    for q in lips:  # each lip the straight side of the rectangle, as long as the edge
        assert np.linalg.norm(np.diff(q, axis=0), axis=1).sum() == pytest.approx(H_CYL, rel=5e-4)
    # the lips are the two short sides of the blank, a rectangle's width apart
    gap = np.linalg.norm(lips[0].mean(axis=0) - lips[1].mean(axis=0))
    assert gap == pytest.approx(rec["size"]["width"] if rec["size"]["width"] > rec["size"]["height"]
                                else rec["size"]["height"], rel=5e-3)


def blank_outer_points(dxf_path):
    """The points of the one closed polyline on layer CUT_OUTER of a DXF."""
    import ezdxf

    (e,) = [e for e in ezdxf.readfile(dxf_path).modelspace().query("LWPOLYLINE") if e.dxf.layer == "CUT_OUTER"]
    return np.array(e.get_points("xy"))


def test_user_brep_seams_are_checked(tmp_path):
    from rreo_core.errors import CadError, InputError
    from rreo_core.blank import develop
    from rreo_core.cli import main

    shell = _half_cylinders_shell()
    with pytest.raises(CadError, match="Edge99 is not an edge of the shape"):
        flatten_faces(shell, None, seams="Edge99")
    solid = cq.Solid.makeCylinder(R_CYL, H_CYL)
    (seam,) = _line_edges(solid)
    wall = flatten_faces(solid, [1], seams=f"Edge{seam}", marks="none")  # the wall's own seam, named
    assert wall.metrics["tessellation"]["seam_faces_cut"] == [] and wall.ok
    with pytest.raises(CadError, match="not an edge of the selected faces"):
        flatten_faces(solid, [2], seams=f"Edge{seam}")  # the seam line of the wall is not on an end disk
    cap = SurfaceMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    with pytest.raises(InputError, match="B-rep edges"):
        develop(cap, seams="Edge1")
    obj = tmp_path / "tri.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert main(["flatten", str(obj), "-o", str(tmp_path / "t.dxf"), "--seams", "Edge1", "--quiet"]) == 2
    brep = tmp_path / "wall.brep"
    shell.exportBrep(str(brep))
    (k, *_), js = list(_line_edges(shell)), tmp_path / "wall.json"
    assert main(["flatten", str(brep), "-o", str(tmp_path / "w.dxf"), "--seams", f"Edge{k}", "--json", str(js),
                 "--quiet"]) == 0
    m = json.loads(js.read_text())
    assert m["options"]["seams"] == f"Edge{k}" and m["input"]["seam_brep_edges_cut"] == [k]
    width, length = min_area_rectangle(blank_outer_points(tmp_path / "w.dxf"))
    assert width == pytest.approx(H_CYL, rel=5e-4) and length == pytest.approx(2 * np.pi * R_CYL, rel=2e-3)
    with pytest.raises(InputError, match="seams"):
        flatten_faces(shell, None, seams="Edge1,3-4")


@pytest.mark.skipif(
    not CI and __import__("importlib").util.find_spec("gmsh") is None, reason="gmsh not installed"
)
def test_gmsh_quad_mesh_of_a_full_cylinder_is_cut_at_the_seam():
    solid = cq.Solid.makeCylinder(R_CYL, H_CYL)
    (m,), info = mesh_faces(solid.wrapped, [1], element="quad")
    assert info["source"] == "gmsh" and info["seam_edges_cut"][0] > 0 and info["exact"]
    assert euler_characteristic(m) == 1 and len(m.boundary_loops()) == 1
    assert len(m.quads) / m.n_elements >= 0.8
    blank = flatten_faces(solid, [1], element="quad")
    width, length = min_area_rectangle(blank.outline.outer[0].points)
    # gmsh puts boundary nodes on the circle but its chords shorten it (48 per turn: 0.07 %)
    assert width == pytest.approx(H_CYL, abs=DEVELOPMENT_TOL_MM)
    assert length == pytest.approx(2 * np.pi * R_CYL, rel=1e-3)


# ---------------------------------------------------------------------------------- FreeCAD agrees
FREECAD_SCRIPT = textwrap.dedent(
    """
    import json, os, traceback
    out = os.environ["RREO_SEAM_RESULT"]
    try:
        import FreeCAD as App
        import freecad_workbench as rw
        doc = App.newDocument("seams")
        c = doc.addObject("Part::Cylinder", "Cylinder")
        c.Radius, c.Height = float(os.environ["RREO_SEAM_R"]), float(os.environ["RREO_SEAM_H"])
        doc.recompute()
        b = rw.flatten_faces(c, ["Face1"], with_sketch=False)
        eng = b.Proxy.blank(b)
        res = {"ok": True, "outer": eng.outline.outer[0].points.tolist(), "area": b.Shape.Area,
               "n_loops": len(eng.outline.loops), "converged": bool(b.Converged)}
        s = doc.addObject("Part::Sphere", "Cap")
        s.Radius, s.Angle1, s.Angle2 = float(os.environ["RREO_CAP_R"]), float(os.environ["RREO_CAP_LAT"]), 90.0
        doc.recompute()
        names = [f"Face{i + 1}" for i, f in enumerate(s.Shape.Faces) if f.Surface.TypeId == "Part::GeomSphere"]
        cb = rw.flatten_faces(s, names, with_sketch=False, Deflection=float(os.environ["RREO_CAP_DEFL"]))
        ce = cb.Proxy.blank(cb)
        (part,) = ce.parts
        v = part.mesh.vertices
        res["cap"] = {"faces": names, "area": cb.Shape.Area, "n_loops": len(ce.outline.loops),
                      "mesh_loops": len(part.mesh.boundary_loops()), "n_vertices": len(v),
                      "distinct_positions": len({tuple(p) for p in v.round(9).tolist()}),
                      "area_3d": ce.metrics["area_3d"]}
    except BaseException:
        res = {"ok": False, "error": traceback.format_exc()}
    with open(out, "w") as fh:
        json.dump(res, fh)
    os._exit(0)
    """
)


def test_freecad_workbench_gives_the_same_blank_as_the_cadquery_path(tmp_path):
    freecadcmd = shutil.which("freecadcmd")
    if freecadcmd is None or not os.path.exists("/usr/bin/python3"):
        msg = "freecadcmd not found: install FreeCAD (apt-get install freecad) to compare the front ends"
        if CI:
            pytest.fail(msg + " (CI=true: this test is mandatory)")
        pytest.skip(msg)
    script = tmp_path / "seams_fc.py"
    script.write_text(FREECAD_SCRIPT)
    result = tmp_path / "result.json"
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env.update(
        PYTHONPATH=REPO,
        HOME=str(tmp_path),
        RREO_SEAM_RESULT=str(result),
        RREO_SEAM_R=repr(R_CYL),
        RREO_SEAM_H=repr(H_CYL),
        RREO_CAP_R=repr(R_CAP),
        RREO_CAP_LAT=repr(LAT_CAP),
        RREO_CAP_DEFL=repr(CAP_DEFLECTION_MM),
    )
    proc = subprocess.run([freecadcmd, str(script)], env=env, capture_output=True, text=True, timeout=300)
    assert result.exists(), "FreeCAD wrote no result:\n" + proc.stdout[-2000:] + proc.stderr[-2000:]
    fc = json.loads(result.read_text())
    assert fc["ok"], fc.get("error")
    ref = flatten_faces(cq.Solid.makeCylinder(R_CYL, H_CYL), [1])
    assert fc["n_loops"] == 1 and fc["converged"]
    np.testing.assert_allclose(
        min_area_rectangle(np.asarray(fc["outer"])),
        min_area_rectangle(ref.outline.outer[0].points),
        atol=DEVELOPMENT_TOL_MM,
    )
    perimeter = 2 * (H_CYL + 2 * np.pi * R_CYL)
    assert fc["area"] == pytest.approx(ref.outline.area, abs=DEVELOPMENT_TOL_MM * perimeter)
    # the spherical cap: no slit in FreeCAD either (one rim loop, no node doubled), same area
    cap = fc["cap"]
    assert cap["faces"] == ["Face1"] and cap["n_loops"] == 1 and cap["mesh_loops"] == 1
    assert cap["distinct_positions"] == cap["n_vertices"]
    ref_cap = flatten_faces(cap_solid(), [1], linear_deflection=CAP_DEFLECTION_MM)
    # both inscribed meshes lose < 2 delta_interior / R of the exact area (FreeCAD: delta)
    assert cap["area"] == pytest.approx(ref_cap.outline.area, rel=2 * 2 * CAP_DEFLECTION_MM / R_CAP)
