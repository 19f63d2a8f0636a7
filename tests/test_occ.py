"""B-rep meshing of selected faces (rreo_core.cad.meshing, rreo_core.cad.occmesh): welds on shared edges, deflection, seams."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

pytest.importorskip("OCP", reason="OCP (OpenCASCADE for Python) is not installed: pip install rreo[cad]")
cq = pytest.importorskip("cadquery", reason="CadQuery builds the test parts: pip install rreo[cad]")

from rreo_core.cad import mesh_faces  # noqa: E402
from rreo_core.errors import CadError, ClosedSurfaceError  # noqa: E402

pytestmark = pytest.mark.cad

R, H = 25.0, 40.0


def _faces(shape, kind):
    return [i + 1 for i, f in enumerate(shape.Faces()) if f.geomType() == kind]


def _coincident(v, tol=1e-9):
    """Pairs of distinct vertices at the same position."""
    return cKDTree(v).query_pairs(tol, output_type="ndarray")


def _box():
    return cq.Workplane().box(40, 30, 20).val()


def _cylinder():
    return cq.Solid.makeCylinder(R, H)  # z from 0 to H, seam at angle 0


def test_box_faces_meeting_at_a_corner_share_their_edge_nodes():
    box = _box()
    # the faces at x = -20, y = -15 and z = -10: three planes around one corner
    centres = np.array([f.Center().toTuple() for f in box.Faces()])
    sel = [int(np.argmin(centres[:, d])) + 1 for d in range(3)]
    (m,), info = mesh_faces(box.wrapped, sel)
    assert info["groups"] == [sorted(sel)] and info["exact"]
    assert len(_coincident(m.vertices)) == 0  # one node per position: welded by topology
    m.check_topology()
    (loop,) = m.boundary_loops()
    assert len(loop) == 6  # the hexagon around the corner: 7 box corners, less the shared one
    assert m.area() == pytest.approx(40 * 30 + 30 * 20 + 40 * 20, rel=1e-12)
    assert info["elements_per_face"] == {f: 2 for f in sorted(sel)}


def test_opposite_box_faces_are_separate_meshes():
    box = _box()
    centres = np.array([f.Center().toTuple() for f in box.Faces()])
    lo, hi = int(np.argmin(centres[:, 2])) + 1, int(np.argmax(centres[:, 2])) + 1
    meshes, info = mesh_faces(box.wrapped, [lo, hi])
    assert len(meshes) == 2 and info["groups"] == [[min(lo, hi)], [max(lo, hi)]]
    for m in meshes:
        assert m.area() == pytest.approx(40 * 30, rel=1e-12)


@pytest.mark.parametrize("lin", [0.5, 0.1, 0.02])
def test_cylinder_face_respects_the_linear_deflection(lin):
    cyl = _cylinder()
    (side,) = _faces(cyl, "CYLINDER")
    # a large angular deflection leaves the chord length to the linear one
    (m,), info = mesh_faces(cyl.wrapped, [side], linear_deflection=lin, angular_deflection=1.0)
    assert info["linear_deflection"] == lin
    v = m.vertices
    np.testing.assert_allclose(np.hypot(v[:, 0], v[:, 1]), R, rtol=1e-12)  # nodes on the surface
    assert v[:, 2].min() == pytest.approx(0.0, abs=1e-9) and v[:, 2].max() == pytest.approx(H, rel=1e-12)
    edges = m.edge_table[0]
    mid = 0.5 * (v[edges[:, 0]] + v[edges[:, 1]])
    sag = R - np.hypot(mid[:, 0], mid[:, 1])  # every edge is a chord of the cylinder
    assert np.all(sag >= -1e-9) and sag.max() <= lin


def test_finer_deflection_gives_more_nodes():
    cyl = _cylinder()
    (side,) = _faces(cyl, "CYLINDER")
    counts = [mesh_faces(cyl.wrapped, [side], linear_deflection=d, angular_deflection=1.0)[0][0].n_vertices
              for d in (0.5, 0.1, 0.02)]
    assert counts[0] < counts[1] < counts[2]


def test_cylinder_seam_is_cut_and_its_rim_welded_to_the_disc():
    cyl = _cylinder()
    (side,) = _faces(cyl, "CYLINDER")
    bottom = next(i + 1 for i, f in enumerate(cyl.Faces()) if f.geomType() == "PLANE" and abs(f.Center().z) < 1e-9)
    (m,), info = mesh_faces(cyl.wrapped, [side, bottom], linear_deflection=0.1)
    assert side in info["seam_faces_cut"] and info["seam_edges_cut"][0] > 0
    m.check_topology()
    assert len(m.boundary_loops()) == 1  # the top rim and the two sides of the cut seam, one loop
    # the only coincident nodes are the two copies of the seam line (angle 0, x = R, y = 0)
    pairs = _coincident(m.vertices)
    assert len(pairs) > 0
    seam = m.vertices[pairs[:, 0]]
    np.testing.assert_allclose(seam[:, :2], np.tile([R, 0.0], (len(seam), 1)), atol=1e-9)
    # the bottom rim (z = 0, r = R) is interior, welded to the disc: one node per position, the
    # seam's cut ends there
    rim = m.vertices[(np.abs(m.vertices[:, 2]) < 1e-9) & (np.abs(np.hypot(m.vertices[:, 0], m.vertices[:, 1]) - R) < 1e-9)]
    assert len(rim) > 0 and len(_coincident(rim)) == 0


def test_welded_seam_leaves_a_tube_and_a_whole_solid_is_refused():
    cyl = _cylinder()
    (side,) = _faces(cyl, "CYLINDER")
    (m,), _ = mesh_faces(cyl.wrapped, [side], seams="weld")
    assert len(m.boundary_loops()) == 2 and len(_coincident(m.vertices)) == 0
    with pytest.raises(ClosedSurfaceError, match="closed surface"):
        mesh_faces(_box().wrapped, None, seams="weld")


def test_bad_face_numbers_and_options_are_cad_errors():
    box = _box()
    with pytest.raises(CadError):
        mesh_faces(box.wrapped, [7])
    with pytest.raises(CadError, match="element must be"):
        mesh_faces(box.wrapped, [1], element="hex")
    with pytest.raises(CadError, match="linear deflection"):
        mesh_faces(box.wrapped, [1], linear_deflection=-1.0)
