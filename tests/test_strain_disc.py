"""The figure a strain limit applies to: the area strain of a disc around each element.

Exact invariants of :func:`rreo_core.metrics.disc_mean` / :func:`disc_max_abs` (a constant field,
radius 0, the disc's own area change, the pruned maximum against every disc), the option and its
default, developable surfaces staying exact, and the whole sphere meeting its limit at two mesh
sizes with a similar set of cuts.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from rreo_core.blank import develop
from rreo_core.cli import main
from rreo_core.errors import InputError
from rreo_core.mesh import SurfaceMesh
from rreo_core.metrics import (STRAIN_RADIUS_FRACTION, carrying, disc_max_abs, disc_mean, element_centres,
                               robust_max_abs)
from rreo_core.options import FlattenOptions
from surfaces import cone_patch, cylinder_patch, spherical_cap


def _cloud(m, seed):
    rng = np.random.default_rng(seed)
    return rng.random((m, 3)) * [100.0, 60.0, 5.0], rng.random(m) + 0.05, rng


@pytest.mark.parametrize("radius", [0.0, 3.0, 20.0, 1e4])
def test_disc_mean_of_a_constant_field_is_that_constant(radius):
    p, w, _ = _cloud(500, 1)
    assert np.allclose(disc_mean(p, np.full(500, -0.037), w, radius), -0.037, rtol=0, atol=1e-15)


def test_radius_zero_gives_the_element_figure():
    p, w, rng = _cloud(400, 2)
    v = rng.normal(size=400)
    w[:7] = 1e-9  # needles: the robust maximum leaves them out either way
    v[:7] = 50.0
    assert np.array_equal(disc_mean(p, v, w, 0.0), v)
    assert disc_max_abs(p, v, w, 0.0) == robust_max_abs(v, w)
    # a radius shorter than any distance between centres: each disc is its own element
    d = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(400) * 1e9
    assert disc_max_abs(p, v, w, 0.5 * d.min()) == pytest.approx(robust_max_abs(v, w), rel=1e-15)  # w v / w


def test_disc_mean_is_the_weighted_mean_over_the_ball():
    p, w, rng = _cloud(300, 3)
    v = rng.normal(size=300)
    r = 12.0
    inside = np.linalg.norm(p[:, None] - p[None], axis=2) <= r
    want = (inside * (w * v)).sum(axis=1) / (inside * w).sum(axis=1)
    rows = rng.choice(300, 40, replace=False)
    assert np.allclose(disc_mean(p, v, w, r), want, rtol=1e-12, atol=1e-15)
    assert np.allclose(disc_mean(p, v, w, r, rows), want[rows], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("seed", range(6))
def test_the_pruned_maximum_equals_the_maximum_over_every_disc(seed):
    p, w, rng = _cloud(800, seed)
    v = rng.normal(size=800) * rng.random(800) ** 4  # a few peaks, many small values
    w[rng.random(800) < 0.02] = 1e-8  # needles with large values
    v[w < 1e-6] = 10.0
    for r in (2.0, 7.0, 25.0):
        every = np.abs(disc_mean(p, v, w, r))[carrying(w)].max()
        assert disc_max_abs(p, v, w, r) == pytest.approx(every, rel=1e-13, abs=0)


def test_area_strain_of_a_disc_is_its_relative_area_change():
    """Flat triangles stretched by their own factors: the disc figure is sum(A') / sum(A) - 1."""
    cap = spherical_cap(R=100, deg=30, n=12)
    a3 = np.concatenate(cap.element_areas())
    s = np.linspace(-0.05, 0.08, len(a3))
    c = element_centres(cap)
    r = 9.0
    got = disc_mean(c, s, a3, r)
    inside = np.linalg.norm(c[:, None] - c[None], axis=2) <= r
    want = (inside * (a3 * (1 + s))).sum(axis=1) / (inside * a3).sum(axis=1) - 1
    assert np.allclose(got, want, rtol=0, atol=1e-14)


def test_strain_radius_option_and_its_default():
    with pytest.raises(InputError, match="strain_radius"):
        FlattenOptions(strain_radius=-1.0)
    with pytest.raises(InputError, match="strain_radius"):
        FlattenOptions(strain_radius=0.0)
    assert FlattenOptions(strain_radius=2.5).strain_radius == 2.5
    cap = spherical_cap(R=100, deg=40, n=14)
    diag = float(np.linalg.norm(np.ptp(cap.vertices, axis=0)))
    auto = develop(cap).metrics
    assert auto["strain_radius"] == pytest.approx(STRAIN_RADIUS_FRACTION * diag, rel=1e-12)
    assert "strain_radius" in auto["max_area_strain_figure"]
    assert develop(cap, thickness=1.5, side="neutral").metrics["strain_radius"] == 1.5
    given = develop(cap, strain_radius=4.0).metrics
    assert given["strain_radius"] == 4.0
    # never above the plain per-element maximum, which stays as it was
    assert given["max_area_strain"] <= given["max_area_strain_raw"]
    assert given["max_area_strain_raw"] == auto["max_area_strain_raw"]


@pytest.mark.parametrize("make", [cylinder_patch, cone_patch])
def test_developable_surfaces_stay_exact_and_get_no_cut(make):
    mesh, _ = make("tri")
    blank = develop(mesh, max_strain=0.001, strain_radius=10.0)
    m = blank.metrics
    assert m["max_area_strain"] < 1e-9 and m["max_area_strain_raw"] < 1e-9
    assert [c for c in m["cuts"] if c["kind"] == "relief"] == []
    assert m["strain_limit_reached"] is True


def test_cli_json_names_the_figure_and_the_radius(tmp_path):
    cap = spherical_cap(R=100, deg=40, n=14)
    obj = tmp_path / "cap.obj"
    obj.write_text("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in cap.vertices)
                   + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in cap.triangles))
    js = tmp_path / "cap.json"
    assert main(["flatten", str(obj), "-o", str(tmp_path / "cap.dxf"), "--json", str(js), "--quiet",
                 "--strain-radius", "3"]) == 0
    rec = json.loads(js.read_text())
    assert rec["strain_radius"] == 3.0 and "disc" in rec["max_area_strain_figure"]
    assert 0 < rec["max_area_strain"] <= rec["max_area_strain_raw"]
    assert main(["flatten", str(obj), "-o", str(tmp_path / "x.dxf"), "--strain-radius", "-2"]) == 2


def _cad_sphere(angular):
    cq = pytest.importorskip("cadquery")
    pytest.importorskip("gmsh")  # the even mesh of a closed selection
    from rreo_core.cad.cadquery import flatten_faces

    return flatten_faces(cq.Workplane().sphere(50), None, max_strain=0.05, marks="none", linear_deflection=1.5,
                         angular_deflection=angular).metrics


@pytest.mark.slow
def test_the_cad_sphere_meets_its_limit_at_two_mesh_sizes_with_cuts_like_the_classic_gores():
    """1952 and about 4000 even triangles (the closed selection's cap, rreo_core.remesh): both meet
    5 % at the default radius, with a length of cuts within a band around the 10 classic gores (10
    meridians of pi R = 1571 mm).  The count follows the dart sets tried (2 ... 24, then single
    cuts), so only its order is asserted."""
    for angular in (0.25, 0.1):
        m = _cad_sphere(angular)
        assert m["strain_limit_reached"] is True and m["max_area_strain"] <= 0.05 and m["certificate"]["ok"]
        assert m["strain_radius"] == pytest.approx(STRAIN_RADIUS_FRACTION * 100 * np.sqrt(3), rel=0.01)
        rel = [c for c in m["cuts"] if c["kind"] == "relief"]
        assert 5 <= len(rel) <= 30
        assert 0.5 * 1571 <= sum(c["length"] for c in rel) <= 1.5 * 1571
