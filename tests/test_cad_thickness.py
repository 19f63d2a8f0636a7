"""Sheet thickness on CAD solids: the neutral surface from the exact faces, thickness measured.

The bent plate of issue 21 (legs 50 and 40 mm on the inner side, inner radius 10 mm, 90
degrees, t = 2 mm, width 30 mm) built as a CadQuery solid develops to
90 + (10 + K t) pi / 2 x 30 from its inner faces or from its outer faces.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

if os.environ.get("CI", "").lower() == "true":
    import cadquery as cq  # in CI the CAD path is mandatory: fail, do not skip
else:
    cq = pytest.importorskip("cadquery", reason="CadQuery is not installed (pip install rreo[cad])")

from rreo_core.cad.cadquery import flatten_faces
from rreo_core.cli import main
from rreo_core.errors import ThicknessError
from test_thickness import DEVELOPMENT_TOL_MM, LEG_A, LEG_B, R_IN, T, WIDTH, developed, length_width

pytestmark = pytest.mark.cad


def bent_plate(t=T):
    """The plate as a solid: leg A along -x under z = 0, the bend about the axis x = 0, z = R_IN."""
    c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)
    ro = R_IN + t
    return (cq.Workplane("XZ").moveTo(-LEG_A, 0).lineTo(0, 0)
            .threePointArc((R_IN * s, R_IN - R_IN * c), (R_IN, R_IN)).lineTo(R_IN, R_IN + LEG_B)
            .lineTo(ro, R_IN + LEG_B).lineTo(ro, R_IN)
            .threePointArc((ro * s, R_IN - ro * c), (0, -t)).lineTo(-LEG_A, -t).close().extrude(-WIDTH))


def faces_where(part, pred):
    """1-based numbers of the faces whose centre satisfies ``pred(x, y, z, kind)``."""
    return [i + 1 for i, f in enumerate(part.val().Faces()) if pred(*f.Center().toTuple(), f.geomType())]


def inner_faces(part):
    # leg A's top (z = 0), the R 10 cylinder, leg B's inside (x = R_IN)
    return faces_where(part, lambda x, y, z, k: (k == "PLANE" and abs(z) < 1e-6 and x < 0)
                       or (k == "PLANE" and abs(x - R_IN) < 1e-6)
                       or (k == "CYLINDER" and math.hypot(x, z - R_IN) < R_IN))


def outer_faces(part):
    return faces_where(part, lambda x, y, z, k: (k == "PLANE" and abs(z + T) < 1e-6)
                       or (k == "PLANE" and abs(x - R_IN - T) < 1e-6)
                       or (k == "CYLINDER" and math.hypot(x, z - R_IN) > R_IN + 0.5))


@pytest.mark.parametrize("which", ["inner", "outer"])
@pytest.mark.parametrize("thickness,k", [("auto", 0.44), (T, 0.5)])
def test_bent_plate_solid_develops_to_its_neutral_length(which, thickness, k):
    part = bent_plate()
    faces = inner_faces(part) if which == "inner" else outer_faces(part)
    assert len(faces) == 3
    blank = flatten_faces(part, faces, thickness=thickness, k_factor=k)
    length, width = length_width(blank)
    assert abs(length - developed(k)) < DEVELOPMENT_TOL_MM
    assert abs(width - WIDTH) < DEVELOPMENT_TOL_MM
    sheet = blank.metrics["sheet"]
    assert sheet["thickness"] == pytest.approx(T, abs=1e-9)
    assert sheet["thickness_given"] == thickness and sheet["k_factor"] == k
    assert sheet["side"] == "auto" and sheet["detected"] == which and sheet["faces_of_solid"]
    assert abs(sheet["area_neutral"] - developed(k) * WIDTH) < DEVELOPMENT_TOL_MM * WIDTH
    assert blank.metrics["area_3d"] == pytest.approx(sheet["area_neutral"], rel=1e-12)


def test_a_shell_needs_its_side_and_its_thickness():
    part = bent_plate()
    shell = cq.Shell.makeShell([part.val().Faces()[i - 1] for i in inner_faces(part)])
    with pytest.raises(ThicknessError, match="no solid"):
        flatten_faces(shell, thickness=T)
    with pytest.raises(ThicknessError, match="no solid"):
        flatten_faces(shell, thickness="auto", side="inner")
    blank = flatten_faces(shell, thickness=T, k_factor=0.44, side="inner")
    assert abs(length_width(blank)[0] - developed(0.44)) < DEVELOPMENT_TOL_MM
    assert not blank.metrics["sheet"]["faces_of_solid"]


def test_explicit_side_neutral_on_a_solid_keeps_the_faces():
    part = bent_plate()
    blank = flatten_faces(part, inner_faces(part), thickness=T, side="neutral")
    assert abs(length_width(blank)[0] - developed(0.0)) < DEVELOPMENT_TOL_MM


def test_thickness_auto_refuses_a_tapered_wall():
    wedge = cq.Workplane("XZ").polyline([(0, 0), (60, 0), (60, 3), (0, 2)]).close().extrude(-30)
    top = faces_where(wedge, lambda x, y, z, k: z > 1.5 and k == "PLANE" and 0 < x < 60)
    with pytest.raises(ThicknessError, match="not of one thickness"):
        flatten_faces(wedge, top, thickness="auto")


def cone_wall(r1=30.0, r2=70.0, h=50.0, t=T):
    """A full cone frustum of sheet t, its rims cut square to the wall (as a rolled cone is)."""
    a = math.atan2(r2 - r1, h)
    ca, sa = math.cos(a), math.sin(a)
    pts = [(r1, 0), (r2, h), (r2 + t * ca, h - t * sa), (r1 + t * ca, -t * sa)]
    return cq.Workplane("XZ").polyline(pts).close().revolve(360, (0, 0, 0), (0, 1, 0)), a


@pytest.mark.parametrize("which", ["inner", "outer"])
def test_cone_frustum_develops_to_the_annular_sector_of_its_neutral_cone(which):
    """The neutral cone lies K t outside the inner wall: slant radii longer by K t cot(alpha)."""
    r1, r2, k = 30.0, 70.0, 0.44
    part, alpha = cone_wall(r1, r2)
    cones = faces_where(part, lambda x, y, z, kind: kind == "CONE")  # the walls and the square-cut rims
    walls = sorted(cones, key=lambda i: part.val().Faces()[i - 1].Area())[-2:]
    face = walls[0] if which == "inner" else walls[1]
    blank = flatten_faces(part, [face], thickness="auto", k_factor=k)
    d = k * T
    s1, s2 = (r / math.sin(alpha) + d / math.tan(alpha) for r in (r1, r2))
    area = math.pi * math.sin(alpha) * (s2 ** 2 - s1 ** 2)
    perimeter = 2 * math.pi * math.sin(alpha) * (s1 + s2) + 2 * (s2 - s1)
    m = blank.metrics
    assert m["sheet"]["detected"] == which
    # within a band of the accuracy along the outline
    assert abs(m["blank_area"] - area) < DEVELOPMENT_TOL_MM * perimeter


@pytest.mark.parametrize("which", ["inner", "outer"])
def test_spherical_shell_cap_blank_has_its_neutral_area(which):
    R, c, k = 100.0, 60.0, 0.44
    shell = cq.Solid.makeSphere(R).cut(cq.Solid.makeSphere(R - T))
    part = cq.Workplane().add(shell).intersect(cq.Workplane().box(300, 300, 300).translate((0, 0, 150 + c)))
    spheres = faces_where(part, lambda x, y, z, kind: kind == "SPHERE")
    areas = [part.val().Faces()[i - 1].Area() for i in spheres]
    face = spheres[int(np.argmin(areas))] if which == "inner" else spheres[int(np.argmax(areas))]
    blank = flatten_faces(part, [face], thickness="auto", k_factor=k)
    sheet, m = blank.metrics["sheet"], blank.metrics
    # nodes move radially: the neutral cap keeps the given face's polar angle
    r_face = R - T if which == "inner" else R
    rho = R - T + k * T
    exact = 2 * math.pi * rho ** 2 * (1 - c / r_face)
    assert sheet["detected"] == which
    assert sheet["area_neutral"] == pytest.approx(exact, rel=2e-3)  # the tessellation's chords
    change = abs(m["area_2d"] - m["area_3d"])  # the solver's own area change
    assert change > 0
    assert abs(m["blank_area"] - sheet["area_neutral"]) <= change + 1e-6 * exact


def test_cli_step_thickness_auto(tmp_path):
    import ezdxf

    from rreo_core.cad import list_faces, load_shape

    part = bent_plate()
    step = tmp_path / "plate.step"
    cq.exporters.export(part, str(step))
    rows = list_faces(load_shape(str(step)))
    # the STEP keeps CadQuery's face order
    assert [round(r["area"], 6) for r in rows] == [round(f.Area(), 6) for f in part.val().Faces()]
    faces = inner_faces(part)
    out, js = tmp_path / "plate.dxf", tmp_path / "plate.json"
    code = main(["flatten", str(step), "--faces", ",".join(map(str, faces)), "-o", str(out), "--json", str(js),
                 "--thickness", "auto", "--k-factor", "0.44", "--quiet"])
    assert code == 0
    m = json.loads(js.read_text())
    assert m["sheet"]["thickness"] == pytest.approx(T, abs=1e-6) and m["sheet"]["thickness_given"] == "auto"
    assert m["options"]["thickness"] == "auto" and m["options"]["k_factor"] == 0.44
    assert "sheet" not in m["input"]
    doc = ezdxf.readfile(str(out))
    pts = np.array([p[:2] for e in doc.modelspace().query("LWPOLYLINE") if e.dxf.layer == "CUT_OUTER"
                    for p in e.get_points()])
    c = pts - pts.mean(axis=0)
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    length, width = np.sort(np.ptp(c @ vt.T, axis=0))[::-1]
    assert abs(length - developed(0.44)) < DEVELOPMENT_TOL_MM and abs(width - WIDTH) < DEVELOPMENT_TOL_MM
