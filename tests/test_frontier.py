"""Issue 24, "never dominated": the peers get clean meshes, and the nu dial reaches each peer's point."""

import numpy as np
import pytest

import peers
from rreo_core import SurfaceMesh, flatten
from rreo_core.metrics import distortion
from surfaces import cylinder_patch, procrustes_error, saddle, spherical_cap


def _with_unused_vertices(mesh, k=7, seed=3):
    """The same surface with ``k`` far-away vertices no element uses, shuffled in among the others."""
    rng = np.random.default_rng(seed)
    n = mesh.n_vertices
    order = rng.permutation(n + k)  # new position of old vertex i is order[i]; the rest unused
    V = np.empty((n + k, 3))
    V[order[:n]] = mesh.vertices
    V[order[n:]] = rng.normal(scale=1e4, size=(k, 3))
    return SurfaceMesh(V, order[mesh.triangles], order[mesh.quads] if len(mesh.quads) else None), order[:n]


def test_compact_drops_unused_vertices_and_scatter_restores_rows():
    mesh, where = _with_unused_vertices(saddle("mixed", n=6))
    tri, ids = peers.compact(mesh)
    assert len(tri.quads) == 0 and tri.used_vertices.all() and tri.n_vertices == len(where)
    np.testing.assert_array_equal(tri.vertices, mesh.vertices[ids])
    uv = peers.scatter(tri.vertices[:, :2], ids, mesh.n_vertices)
    assert uv.shape == (mesh.n_vertices, 2)
    assert np.isnan(uv[~mesh.used_vertices]).all() and np.isfinite(uv[mesh.used_vertices]).all()


def _peer_runs():
    runs = [("lscm", peers.igl_lscm), ("arap", peers.igl_arap), ("slim", peers.igl_slim)]
    return [pytest.param(n, f, id=n) for n, f in runs]


@pytest.mark.parametrize("name,run", _peer_runs())
def test_libigl_peers_ignore_unused_vertices(name, run):
    pytest.importorskip("igl", reason="libigl is the peer: pip install libigl (test extra)")
    clean = spherical_cap(n=12)
    dirty, _ = _with_unused_vertices(clean)
    tri, ids = peers.compact(dirty)
    b = run(dirty)
    assert np.isnan(b[~dirty.used_vertices]).all()
    np.testing.assert_allclose(b[ids], run(tri), rtol=0, atol=1e-9 * np.sqrt(clean.area()))
    # and the map is the clean mesh's one (the far-away vertices changed nothing)
    mc, md = distortion(clean, run(clean)), distortion(dirty, b)
    assert md["flipped"] == 0
    assert md["angle_error_deg"] == pytest.approx(mc["angle_error_deg"], rel=1e-2)
    assert md["area_ratio"] == pytest.approx(mc["area_ratio"], rel=1e-2)


def test_flatmesh_ignores_unused_vertices():
    if peers.freecadcmd_path() is None:
        pytest.skip("freecadcmd is not installed: FreeCAD's flatmesh is not run")
    clean = spherical_cap(n=12)
    dirty, where = _with_unused_vertices(clean)
    a, _ = peers.freecad_flatmesh(clean)
    b, _ = peers.freecad_flatmesh(dirty)
    da, db = distortion(clean, a), distortion(dirty, b)
    assert db["flipped"] == 0 and abs(db["area_ratio"] - 1) < 1e-2
    assert db["d_area"] == pytest.approx(da["d_area"], rel=1e-6)
    err, det = procrustes_error(b[where], a)
    assert det > 0 and err < 1e-6 * np.sqrt(clean.area())


def test_negative_nu_still_develops_a_developable_surface_exactly():
    mesh, exact = cylinder_patch("mixed")
    for nu in (-0.9, -0.5):
        r = flatten(mesh, nu=nu)
        err, _ = procrustes_error(r.uv, exact)
        assert r.converged and err < 1e-6 * 80.0


def test_nu_towards_minus_one_keeps_angles_at_lscm_level_with_less_area_distortion():
    """nu -> -1: the bulk stiffness vanishes beside the shear one, the conformal end of the dial."""
    pytest.importorskip("igl", reason="libigl is the peer: pip install libigl (test extra)")
    mesh = spherical_cap()
    curve = [flatten(mesh, nu=nu).metrics for nu in (0.0, -0.5, -0.9, -0.999)]
    angle = [m["angle_error_deg"] for m in curve]
    d_area = [m["d_area"] for m in curve]
    assert all(np.diff(angle) < 0) and all(np.diff(d_area) > 0)  # the dial trades one for the other
    lscm = distortion(mesh, peers.igl_lscm(mesh))
    assert angle[-1] <= lscm["angle_error_deg"] and d_area[-1] < lscm["d_area"]
