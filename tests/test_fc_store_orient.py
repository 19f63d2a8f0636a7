"""The FlatBlank's stored result and orientation (the numpy-only helpers of the workbench)."""

import io
import math

import numpy as np
import pytest

from rreo_core.blank import develop
from rreo_core.errors import InputError
from rreo_core.formats.dxf import write_blank_dxf
from surfaces import cylinder_patch, plate_with_hole

from freecad_workbench import orient, store


def _two_part_blank():
    return develop([cylinder_patch("tri")[0], plate_with_hole()], sources=["cyl", "plate"])


def test_stored_blank_reads_back_identically_and_writes_the_same_dxf(tmp_path):
    b = _two_part_blank()
    back = store.blank_from_bytes(store.blank_to_bytes(b))
    assert back.metrics == b.metrics
    for p, q in zip(b.parts, back.parts):  # one per part
        np.testing.assert_array_equal(p.uv, q.uv)
        np.testing.assert_array_equal(p.result.area_strain, q.result.area_strain)
        np.testing.assert_array_equal(p.mesh.triangles, q.mesh.triangles)
        assert [lp.is_outer for lp in p.outline.loops] == [lp.is_outer for lp in q.outline.loops]
    assert back.certificate.to_dict() == b.certificate.to_dict()
    a, c = tmp_path / "a.dxf", tmp_path / "b.dxf"
    write_blank_dxf(str(a), b)
    write_blank_dxf(str(c), back)
    import ezdxf

    def entities(path):  # file headers hold a time stamp and GUIDs: compare the geometry
        return [(e.dxftype(), e.dxf.layer, [tuple(q) for q in e.get_points()] if e.dxftype() == "LWPOLYLINE"
                 else (tuple(e.dxf.center), e.dxf.radius)) for e in ezdxf.readfile(path).modelspace()
                if e.dxftype() in ("LWPOLYLINE", "CIRCLE")]

    assert entities(str(a)) == entities(str(c)) and len(entities(str(a))) == 3


def test_stored_blank_refuses_other_data():
    with pytest.raises(InputError):
        store.blank_from_bytes(b"not a blank")
    buf = io.BytesIO()
    np.savez(buf, meta=np.frombuffer(b'{"format": 999}', dtype=np.uint8))
    with pytest.raises(InputError, match="format"):
        store.blank_from_bytes(buf.getvalue())


def _rect(w, h):
    return np.array([[0, 0], [w, 0], [w, h], [0, h]], dtype=float)


def test_area_axes_of_a_turned_rectangle_with_a_hole():
    from rreo_core.outline import Loop, Outline

    ang = math.radians(30)
    R = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
    outer = _rect(100, 20) @ R.T + [5, 7]
    hole = (_rect(10, 10)[::-1] + [45, 5]) @ R.T + [5, 7]  # centred on the long axis, clockwise
    c, axis = orient.area_axes(Outline((Loop(outer, np.arange(4), True), Loop(hole, np.arange(4), False))))
    np.testing.assert_allclose(c, R @ [50, 10] + [5, 7], atol=1e-9)
    np.testing.assert_allclose(axis, R[:, 0], atol=1e-9)


def test_orient_lays_the_principal_axis_along_x_and_keeps_a_3d_direction_under_changes():
    (mesh, exact) = cylinder_patch("tri", R=80.0, phi=2.0, H=60.0)  # arc 160 > height 60
    b = develop(mesh)
    turned, d3 = orient.orient(b)
    x0, y0, x1, y1 = turned.outline.bounds()
    assert abs(x0) < 1e-9 and abs(y0) < 1e-9
    assert x1 - x0 == pytest.approx(2 * 80 * math.sin(1.0 / 24) * 24, abs=1e-6)  # the arc along X
    assert turned.outline.area == pytest.approx(b.outline.area, rel=1e-12)
    # the 3D direction along +X is the cylinder's circumferential direction: normal to its axis (y)
    assert abs(d3[1]) < 1e-6 and np.linalg.norm(d3) == pytest.approx(1.0)
    # a shorter arc (the long side is now the height): the same 3D direction stays along X
    short = develop(cylinder_patch("tri", R=20.0, phi=2.0, H=60.0)[0])
    again, _ = orient.orient(short, d3)
    x0, y0, x1, y1 = again.outline.bounds()
    assert x1 - x0 == pytest.approx(2 * 20 * math.sin(1.0 / 24) * 24, abs=1e-6)
    assert y1 - y0 == pytest.approx(60.0, abs=1e-6)
    # without the stored direction the principal axis (the height) goes along X
    fresh, _ = orient.orient(short)
    assert fresh.outline.bounds()[2] == pytest.approx(60.0, abs=1e-6)


def test_orient_moves_every_part_rigidly():
    b = _two_part_blank()
    turned, _ = orient.orient(b)
    for p, q in zip(b.parts, turned.parts):  # one per part: distances between nodes are kept
        i, j = np.triu_indices(20, 1)
        dp = np.linalg.norm(p.uv[i] - p.uv[j], axis=1)
        dq = np.linalg.norm(q.uv[i] - q.uv[j], axis=1)
        np.testing.assert_allclose(dq, dp, atol=1e-9)
        np.testing.assert_allclose(np.concatenate([lp.points for lp in q.outline.loops]),
                                   q.uv[np.concatenate([lp.vertex_ids for lp in q.outline.loops])], atol=1e-9)
