"""Distortion measures of a flat map: exact developments, known scalings, mirror images, strains."""

from __future__ import annotations

import numpy as np
import pytest

from rreo_core import SurfaceMesh
from rreo_core.metrics import distortion, edge_lengths, element_strains, flipped_elements, total_angle_defect

from surfaces import as_kind, cone_patch, cylinder_patch, grid_quads, spherical_cap

KINDS = ["tri", "quad", "mixed"]
EXACT = {"cylinder": cylinder_patch, "cone": cone_patch}


def _developed(surface, kind):
    """A surface of ``surfaces.py`` and its exact development, turned to the mesh's orientation
    (the fixtures give it up to a mirror image)."""
    m, exact = EXACT[surface](kind)
    x = exact[m.triangulated().triangles]
    signed = np.sum((x[:, 1, 0] - x[:, 0, 0]) * (x[:, 2, 1] - x[:, 0, 1]) - (x[:, 2, 0] - x[:, 0, 0]) * (x[:, 1, 1] - x[:, 0, 1]))
    return m, exact * [1.0, np.sign(signed)]


def _rest_blocks(mesh, xy):
    """Rest shapes of a planar mesh: its own flat corner coordinates, per element block."""
    return [xy[el] for _, el, _ in mesh.element_blocks()]


def _planar(kind, seed=0):
    x, y = np.meshgrid(np.linspace(0, 60, 7), np.linspace(0, 30, 5))
    xy = np.stack([x.ravel(), y.ravel()], axis=1)
    xy = xy + np.random.default_rng(seed).uniform(-1.5, 1.5, xy.shape)
    m = as_kind(np.concatenate([xy, np.zeros((len(xy), 1))], axis=1), grid_quads(6, 4), kind)
    return m, xy


@pytest.mark.parametrize("surface", list(EXACT))
@pytest.mark.parametrize("kind", KINDS)
def test_exact_development_has_no_distortion(surface, kind):
    m, exact = _developed(surface, kind)
    d = distortion(m, exact)
    for key in ("d_area", "angle_distortion", "angle_error_deg", "edge_rms", "max_area_strain"):
        assert d[key] < 1e-10, key
    assert d["flipped"] == 0
    assert d["area_ratio"] == pytest.approx(1.0, abs=1e-12)
    assert d["area_3d"] == pytest.approx(m.area(), rel=1e-14)
    (lp,) = d["loops"]
    assert lp["length_2d"] == pytest.approx(lp["length_3d"], rel=1e-12)
    assert not flipped_elements(m, exact).any()


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("s", [0.9, 1.25])
def test_uniform_scaling_gives_known_distortion(kind, s):
    m, exact = _developed("cylinder", kind)
    d = distortion(m, s * exact)
    assert d["edge_rms"] == pytest.approx(abs(s - 1), rel=1e-9)
    assert d["d_area"] == pytest.approx((s * s - 1) ** 2, rel=1e-9)  # every element: A'' / A - 1 = s^2 - 1
    assert d["max_area_strain"] == pytest.approx(abs(s * s - 1), rel=1e-9)
    assert d["area_ratio"] == pytest.approx(s * s, rel=1e-12)
    assert d["angle_distortion"] < 1e-20 and d["angle_error_deg"] < 1e-9  # a similarity keeps angles
    lp = d["loops"][0]
    assert lp["length_2d"] == pytest.approx(s * lp["length_3d"], rel=1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_a_mirrored_map_flips_every_element(kind):
    m, exact = _developed("cone", kind)
    mirrored = exact * [-1.0, 1.0]
    assert flipped_elements(m, mirrored).all()
    assert distortion(m, mirrored)["flipped"] == m.n_elements
    # a mirror image keeps all lengths and unsigned angles: only the flip count sees it
    d = distortion(m, mirrored)
    assert d["edge_rms"] < 1e-10 and d["angle_error_deg"] < 1e-9


def test_one_folded_element_is_found():
    m, xy = _planar("tri")
    uv = xy.copy()
    # push an interior vertex across its fan: the triangles on one side turn over
    v = 2 * 7 + 3
    uv[v] += [25.0, 0.0]
    bad = flipped_elements(m, uv)
    assert 0 < bad.sum() < m.n_elements
    tri = m.triangles[bad]
    assert np.all(np.any(tri == v, axis=1))  # only elements around the moved vertex
    x = uv[m.triangles]
    signed = np.cross(np.pad(x[:, 1] - x[:, 0], ((0, 0), (0, 1))), np.pad(x[:, 2] - x[:, 0], ((0, 0), (0, 1))))[:, 2]
    np.testing.assert_array_equal(bad, signed <= 0)


@pytest.mark.parametrize("kind", KINDS)
def test_strains_of_a_uniform_stretch_are_exact(kind):
    m, xy = _planar(kind)
    sx, sy = 1.3, 0.8
    uv = xy * [sx, sy]
    area, major, minor = element_strains(m, uv, _rest_blocks(m, xy))
    # the bilinear map of a quad is affine here, so the centre's gradient is the stretch itself
    np.testing.assert_allclose(area, sx * sy - 1, atol=1e-12)
    np.testing.assert_allclose(major, sx - 1, atol=1e-12)
    np.testing.assert_allclose(minor, sy - 1, atol=1e-12)


def test_strains_ignore_a_rigid_motion_of_the_rest_shapes():
    m, xy = _planar("mixed", seed=1)
    a = 0.7
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    uv = (xy @ R.T) * 1.1 + [3.0, -8.0]  # a rotated uniform scaling
    area, major, minor = element_strains(m, uv, _rest_blocks(m, xy))
    # equal principal stretches: the closed form's sqrt of a vanishing discriminant resolves
    # them to about sqrt(machine epsilon), not to the last bit
    np.testing.assert_allclose(major, 0.1, atol=1e-7)
    np.testing.assert_allclose(minor, 0.1, atol=1e-7)
    np.testing.assert_allclose(area, 1.21 - 1, atol=1e-12)


def test_edge_lengths_are_the_euclidean_norms():
    rng = np.random.default_rng(3)
    for d in (2, 3):
        x = rng.normal(size=(50, d)) * 10
        e = rng.integers(0, 50, size=(200, 2))
        np.testing.assert_allclose(edge_lengths(x, e), np.linalg.norm(x[e[:, 0]] - x[e[:, 1]], axis=1), rtol=1e-15)
    np.testing.assert_array_equal(edge_lengths([[0, 0], [3, 4]], np.array([[0, 1], [1, 1]])), [5.0, 0.0])


@pytest.mark.parametrize("kind", KINDS)
def test_total_angle_defect_of_a_developable_surface_is_zero(kind):
    m, _ = cone_patch(kind)
    assert total_angle_defect(m) < 1e-10


def test_total_angle_defect_obeys_discrete_gauss_bonnet():
    m = spherical_cap(deg=40.0, n=30)
    # interior defects plus boundary turning angles add up to 2 pi (a disc): the oracle sums the
    # corner angles directly from arccos of the edge vectors
    v = m.vertices[m.triangles]
    ang = np.zeros(m.n_vertices)
    for i in range(3):  # the three corners
        a, b = v[:, (i + 1) % 3] - v[:, i], v[:, (i + 2) % 3] - v[:, i]
        c = np.sum(a * b, axis=1) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1)
        np.add.at(ang, m.triangles[:, i], np.arccos(c))
    (loop,) = m.boundary_loops()
    boundary_turn = np.sum(np.pi - ang[loop])
    assert total_angle_defect(m) == pytest.approx(2 * np.pi - boundary_turn, rel=1e-9)
    # and it approximates the cap's total Gaussian curvature 2 pi (1 - cos 40 deg)
    assert total_angle_defect(m) == pytest.approx(2 * np.pi * (1 - np.cos(np.radians(40))), rel=0.05)


def test_angle_distortion_of_a_shear_is_known():
    # one right isosceles triangle sheared: its corner angles are known in closed form
    m = SurfaceMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    uv = np.array([[0, 0], [1, 0], [1, 1.0]])  # angles 45, 90, 45 deg instead of 90, 45, 45
    d = distortion(m, uv)
    assert d["angle_error_deg"] == pytest.approx((45 + 45 + 0) / 3, rel=1e-12)
    expected = np.mean([((45 - 90) / 90) ** 2, ((90 - 45) / 45) ** 2, 0.0])
    assert d["angle_distortion"] == pytest.approx(expected, rel=1e-12)
    assert d["area_ratio"] == pytest.approx(1.0, rel=1e-12)  # a shear keeps the area
