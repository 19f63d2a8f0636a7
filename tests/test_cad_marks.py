"""Marks of CAD faces: bend lines, hole centres, user curves at their exact developed places; to_3d on the B-rep."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

cq = pytest.importorskip("cadquery")

from rreo_core.cad.cadquery import flatten_faces  # noqa: E402
from rreo_core.errors import MarkError  # noqa: E402
from rreo_core.marks import read_points_csv  # noqa: E402

#: Development accuracy the issue asks of marks on developable faces (mm).
EXACT_MM = 0.02


def bent_profile(R, width=100.0, a=50.0, b=30.0, t=2.0):
    """A sheet bent by 90 degrees: plane (a long), inner bend radius R, plane (b long), ``width`` wide.

    Returns the solid and the selector-free face list of its inner (concave) side: the two
    flanges and the bend, found by position.
    """
    s = math.sqrt(0.5)  # the bend's middle, 45 degrees round its axis at (y, z) = (a, R)
    prof = (cq.Workplane("YZ").moveTo(0, 0).lineTo(a, 0).threePointArc((a + R * s, R - R * s), (a + R, R))
            .lineTo(a + R, R + b).lineTo(a + R + t, R + b).lineTo(a + R + t, R)
            .threePointArc((a + (R + t) * s, R - (R + t) * s), (a, -t)).lineTo(0, -t).close())
    solid = prof.extrude(width).val()
    faces = [f for f in solid.Faces() if _inner(f, a, R)]
    return solid, faces


def _inner(face, a, R):
    c = face.Center()
    kind = face.geomType()
    if kind == "PLANE":
        n = face.normalAt(c)
        return (abs(c.z) < 1e-9 and n.z > 0.5) or (abs(c.y - (a + R)) < 1e-9 and n.y < -0.5)
    return kind == "CYLINDER" and abs(face.Area() - 0.5 * math.pi * R * 100.0) < 1e-6 * face.Area()


@pytest.mark.parametrize("R", [5.0, 10.0, 25.0])
def test_bend_lines_of_a_bent_profile_are_straight_parallel_full_width_and_r_pi_2_apart(R):
    solid, faces = bent_profile(R)
    assert len(faces) == 3
    blank = flatten_faces(solid, faces)
    bends = [m for m in blank.marks if m.kind == "bend"]
    assert len(bends) == 2 and all("faces" in m.source for m in bends)
    assert [m.kind for m in blank.marks if m.kind != "bend"] == []
    dirs = []
    for m in bends:
        d = m.points - m.points[0]
        u = d[-1] / np.linalg.norm(d[-1])
        assert np.abs(d[:, 0] * u[1] - d[:, 1] * u[0]).max() < EXACT_MM  # straight
        assert m.length == pytest.approx(100.0, abs=EXACT_MM)  # as long as the sheet is wide
        dirs.append(u)
    assert abs(dirs[0][0] * dirs[1][1] - dirs[0][1] * dirs[1][0]) < EXACT_MM / 100.0  # parallel
    n = np.array([-dirs[0][1], dirs[0][0]])
    gap = abs((bends[1].points - bends[0].points[0]) @ n)
    assert np.abs(gap - R * math.pi / 2).max() < EXACT_MM
    # and the flanges: the bend lines sit 50 mm from one end of the blank and 30 mm from the other
    across = np.concatenate([lp.points for lp in blank.outline.loops]) @ n
    b = sorted([float(bends[0].points[0] @ n), float(bends[1].points[0] @ n)])
    assert sorted([b[0] - across.min(), across.max() - b[1]]) == pytest.approx([30.0, 50.0], abs=EXACT_MM)


def test_a_helix_on_a_cylinder_face_maps_to_a_straight_line_of_its_length():
    R, H = 30.0, 60.0
    cyl = cq.Solid.makeCylinder(R, H)
    helix = cq.Wire.makeHelix(pitch=160.0, height=50.0, radius=R).rotate((0, 0, 0), (0, 0, 1), 20)
    blank = flatten_faces(cyl, "%CYLINDER", marks=[helix])
    (m,) = blank.marks  # less than a turn, away from the seam: one piece
    assert m.kind == "mark" and m.source == "marks[0]"
    d = m.points - m.points[0]
    u = d[-1] / np.linalg.norm(d[-1])
    assert np.abs(d[:, 0] * u[1] - d[:, 1] * u[0]).max() < EXACT_MM
    assert m.length == pytest.approx(helix.Length(), abs=EXACT_MM)


def test_a_helix_across_the_seam_is_split_there_and_keeps_its_length():
    R = 30.0
    blank = flatten_faces(cq.Solid.makeCylinder(R, 60.0), "%CYLINDER", marks=[cq.Wire.makeHelix(40.0, 50.0, R)])
    assert len(blank.marks) == 2
    assert sum(m.length for m in blank.marks) == pytest.approx(math.hypot(2 * math.pi * R * 50 / 40, 50), abs=EXACT_MM)


def test_points_on_a_cylinder_face_keep_their_developed_distances_and_to_3d_is_exact():
    R, H = 40.0, 80.0
    blank = flatten_faces(cq.Solid.makeCylinder(R, H), "%CYLINDER", marks="none")
    assert blank.marks == []
    rng = np.random.default_rng(0)
    th = rng.uniform(0.3, 2 * math.pi - 0.3, 40)
    z = rng.uniform(1, H - 1, 40)
    xyz = np.stack([R * np.cos(th), R * np.sin(th), z], axis=1)
    uv = blank.to_2d(xyz)
    exact = np.stack([R * th, z], axis=1)
    dist = lambda p: np.linalg.norm(p[:, None] - p[None], axis=2)  # noqa: E731
    assert np.abs(dist(uv) - dist(exact)).max() < EXACT_MM
    back = blank.to_3d(uv)
    assert np.abs(back - xyz).max() < 1e-3  # the round trip
    # flat points anywhere in the blank land on the exact cylinder
    x0, y0, x1, y1 = blank.outline.bounds()
    q = np.column_stack([rng.uniform(x0 + 1, x1 - 1, 50), rng.uniform(y0 + 1, y1 - 1, 50)])
    p3 = blank.to_3d(q)
    assert np.abs(np.hypot(p3[:, 0], p3[:, 1]) - R).max() < 1e-7
    assert np.abs(blank.to_2d(p3) - q).max() < 1e-3


def test_hole_centres_are_points_and_user_marks_of_every_kind():
    plate = cq.Workplane().box(80, 50, 2).faces(">Z").workplane().center(10, 5).hole(12)
    line = cq.Edge.makeLine(cq.Vector(-30, -20, 1), cq.Vector(30, 20, 1))
    marks = ["auto", (0, 0, 1), line, np.array([[-39.0, 0, 1], [39.0, 0, 1]]), cq.Vertex.makeVertex(-20, 10, 1)]
    blank = flatten_faces(plate, ">Z", marks=marks)
    by = {}
    for m in blank.marks:
        by.setdefault(m.source, []).append(m)
    x0, y0, _, _ = blank.outline.bounds()
    (hole,) = [m for m in blank.marks if m.source.startswith("hole of face")]
    assert hole.kind == "point" and np.allclose(hole.points[0] - [x0, y0], [50.0, 30.0], atol=1e-6)
    assert np.allclose(by["marks[1]"][0].points[0] - [x0, y0], [40.0, 25.0], atol=1e-6)
    assert by["marks[4]"][0].kind == "point" and np.allclose(by["marks[4]"][0].points[0] - [x0, y0], [20, 35], atol=1e-6)
    # the two lines cross the hole: cut at its rim, 6 mm from its centre (the rim's chords within 0.01 mm)
    for src in ("marks[2]", "marks[3]"):
        pieces = by[src]
        assert len(pieces) == 2 and all(m.kind == "mark" for m in pieces)
        ends = np.array([pieces[0].points[-1], pieces[1].points[0]])
        assert np.abs(np.linalg.norm(ends - hole.points[0], axis=1) - 6.0).max() < 0.01
    assert sum(m.length for m in by["marks[3]"]) == pytest.approx(78.0 - 2 * math.sqrt(36 - 25), abs=0.01)


def test_marks_off_the_surface_are_named_and_bad_marks_refused():
    plate = cq.Workplane().box(80, 50, 2)
    with pytest.raises(MarkError, match=r"marks\[1\].*1 of 1 point.*0 \(4 mm\)"):
        flatten_faces(plate, ">Z", marks=[(0, 0, 1), (0, 0, 5)])
    with pytest.raises(MarkError, match=r"marks\[0\].*2 of 2"):
        flatten_faces(plate, ">Z", marks=[cq.Edge.makeLine(cq.Vector(0, 0, 3), cq.Vector(10, 0, 3))])
    with pytest.raises(MarkError, match="'auto', 'none'"):
        flatten_faces(plate, ">Z", marks="bends")
    with pytest.raises(MarkError, match="marks\\[0\\].*dict"):
        flatten_faces(plate, ">Z", marks=[{"x": 1}])


def test_a_mark_on_a_doubly_curved_face_keeps_its_length_within_the_strain():
    R = 60.0
    cap = cq.Workplane().sphere(R).cut(cq.Workplane().box(4 * R, 4 * R, 4 * R).translate((0, 0, -2 * R + R - 25))).val()
    face = [f for f in cap.Faces() if f.geomType() == "SPHERE"]
    # a meridian arc on the sphere (a circle edge on the exact surface)
    arc = cq.Edge.makeThreePointArc(cq.Vector(-R * math.sin(0.6), 0, R * math.cos(0.6)), cq.Vector(0, 0, R),
                                    cq.Vector(R * math.sin(0.6), 0, R * math.cos(0.6)))
    blank = flatten_faces(cap, face, marks=[arc])
    (m,) = blank.marks
    r = blank.parts[0].result
    strain = max(np.abs(r.major_strain).max(), np.abs(r.minor_strain).max())
    assert strain > 1e-3
    assert abs(m.length / arc.Length() - 1) <= strain


def test_cli_step_marks_dxf_layers_json_and_map_back_onto_the_exact_surface(tmp_path):
    ezdxf = pytest.importorskip("ezdxf")
    from rreo_core.cli import main

    solid, faces = bent_profile(10.0)
    step = tmp_path / "bent.step"
    cq.exporters.export(cq.Workplane().add(solid), str(step))
    numbers = [i + 1 for i, f in enumerate(solid.Faces()) if any(f.isSame(g) for g in faces)]
    out = tmp_path / "b.dxf"
    js = tmp_path / "b.json"
    csvm = tmp_path / "m.csv"
    csvm.write_text("x,y,z\n20,10,0\n20,40,0\n")
    assert main(["flatten", str(step), "--faces", ",".join(map(str, numbers)), "-o", str(out), "--json", str(js),
                 "--marks", "auto", "--marks", str(csvm), "--map-out", str(tmp_path / "b.npz"), "--quiet"]) == 0
    meta = json.loads(js.read_text())
    assert sorted(m["kind"] for m in meta["marks"]) == ["bend", "bend", "mark"]
    doc = ezdxf.readfile(out)
    layers = sorted(e.dxf.layer for e in doc.modelspace().query("LWPOLYLINE") if not e.is_closed)
    assert layers == ["BEND", "BEND", "MARK"]
    # map back: flat points across the bend land on the exact cylinder of radius 10 (axis along x)
    bend = [np.array(m["points"]) for m in meta["marks"] if m["kind"] == "bend"]
    mid = 0.5 * (bend[0][0] + bend[1][0]) + 0.3 * (bend[0][-1] - bend[0][0])
    uv = tmp_path / "uv.csv"
    uv.write_text(f"u,v\n{float(mid[0])!r},{float(mid[1])!r}\n")
    back = tmp_path / "xyz.csv"
    assert main(["map-back", str(js), str(uv), "-o", str(back)]) == 0
    (p,) = read_points_csv(back)
    centre = np.array([50.0, 10.0])  # the bend's axis in (y, z) = (a, R)
    assert abs(np.linalg.norm(p[0, 1:] - centre) - 10.0) < 1e-7
    assert min(abs(p[0, 0] - 30.0), abs(p[0, 0] - 70.0)) < EXACT_MM  # 30 % of the way along the bend line
    # --marks none: no marks, no BEND layer
    assert main(["flatten", str(step), "--faces", ",".join(map(str, numbers)), "-o", str(out), "--marks", "none",
                 "--quiet"]) == 0
    assert "BEND" not in ezdxf.readfile(out).layers
