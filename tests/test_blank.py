"""develop(): parts laid side by side without overlap, sources kept, the certificate enforced, units."""

from __future__ import annotations

import numpy as np
import pytest

from rreo_core import SurfaceMesh
from rreo_core.blank import PART_GAP_MM, Blank, develop
from rreo_core.errors import InputError, QualityError

from surfaces import bent_strip, cone_patch, cylinder_patch, procrustes_error, spherical_cap

#: Distance of a converged development from the exact one, relative to the part's size: the
#: solver stops at its tolerance, far below what a cut blank can show.
DEVELOPMENT_REL_TOL = 1e-6


@pytest.fixture(scope="module")
def three_parts():
    meshes = [cylinder_patch("quad"), cone_patch("tri"), bent_strip("mixed", n_along=30)]
    sources = ["cylinder.obj", "cone.stl", "strip.inp"]
    return develop([m for m, _ in meshes], sources=sources), meshes, sources


def test_parts_keep_their_sources_and_develop_exactly(three_parts):
    blank, meshes, sources = three_parts
    assert isinstance(blank, Blank) and blank.ok and blank.certificate.ok
    assert [p.source for p in blank.parts] == sources
    for part, (mesh, exact) in zip(blank.parts, meshes):
        np.testing.assert_array_equal(part.mesh.vertices, mesh.vertices)
        size = np.ptp(exact, axis=0).max()
        assert procrustes_error(part.uv, exact)[0] < DEVELOPMENT_REL_TOL * size
    assert blank.metrics["flipped"] == 0 and blank.metrics["n_parts"] == 3


def test_parts_are_side_by_side_without_overlap(three_parts):
    blank, _, _ = three_parts
    boxes = np.array([p.outline.bounds() for p in blank.parts])  # xmin, ymin, xmax, ymax
    assert boxes[0, 0] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(boxes[:, 1], 0.0, atol=1e-9)  # bottom-aligned on y = 0
    # left to right, each the gap after the previous one's right edge
    np.testing.assert_allclose(boxes[1:, 0] - boxes[:-1, 2], PART_GAP_MM, rtol=1e-12)
    assert blank.certificate.checks["parts_do_not_overlap"][0]


def test_outline_points_are_the_placed_flat_vertices(three_parts):
    blank, _, _ = three_parts
    for i, part in enumerate(blank.parts):
        uv = part.uv
        R = part.transform[:, :2]
        np.testing.assert_allclose(R @ R.T, np.eye(2), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)  # turned, never mirrored
        for lp in part.outline.loops:
            np.testing.assert_allclose(lp.points, uv[lp.vertex_ids], atol=1e-9)
    parts = [lp.part for lp in blank.outline.loops]
    assert parts == sorted(parts) and set(parts) == {0, 1, 2}
    assert blank.outline.area == pytest.approx(sum(p.outline.area for p in blank.parts), rel=1e-12)


def test_units_scale_converts_to_millimetres():
    mesh, exact = cylinder_patch("quad", nu=12, nv=4)
    in_metres = SurfaceMesh(mesh.vertices / 1000.0, mesh.triangles, mesh.quads)
    blank = develop(in_metres, units_scale=1000.0)
    (part,) = blank.parts
    np.testing.assert_allclose(part.mesh.vertices, mesh.vertices, rtol=1e-12)
    assert blank.metrics["area_3d"] == pytest.approx(mesh.area(), rel=1e-12)
    assert procrustes_error(part.uv, exact)[0] < DEVELOPMENT_REL_TOL * 160
    assert blank.options["units_scale"] == 1000.0


def test_separate_patches_of_one_mesh_become_parts():
    a, _ = cylinder_patch("quad", nu=12, nv=4)
    b, _ = cone_patch("quad", nu=12, nv=4)
    n = a.n_vertices
    both = SurfaceMesh(np.concatenate([a.vertices, b.vertices + [500.0, 0, 0]]), quads=np.concatenate([a.quads, b.quads + n]))
    blank = develop(both, sources=["two.obj"])
    assert [p.source for p in blank.parts] == ["two.obj patch 1", "two.obj patch 2"]
    assert any("2 separate patches" in w for w in blank.warnings)
    assert blank.ok


def test_a_failing_certificate_raises_unless_forced():
    cap = spherical_cap(deg=80.0, n=10)  # far from developable: its rim must stretch by a third
    with pytest.raises(QualityError, match="failed its quality check") as info:
        develop(cap)
    err = info.value
    assert err.certificate is not None and not err.certificate.ok and err.certificate.failures
    assert err.blank is not None and not err.blank.ok
    forced = develop(cap, force=True)
    assert not forced.ok and forced.certificate.failures == err.certificate.failures
    assert len(forced.parts) == 1 and np.all(np.isfinite(forced.parts[0].uv))


def test_nothing_to_develop_is_an_input_error():
    with pytest.raises(InputError, match="nothing to flatten"):
        develop([])
