"""Issue 24, "never dominated": the peers get clean meshes, and the nu dial reaches each peer's point."""

from pathlib import Path

import numpy as np
import pytest

import peers
from rreo_core import SurfaceMesh, flatten
from rreo_core.metrics import distortion
from surfaces import cylinder_patch, procrustes_error, saddle, spherical_cap

ROOT = Path(__file__).resolve().parents[1]
#: The real test files: ../shared/data/real beside the repository (or beside its worktree folder).
REAL = next((p for p in (ROOT.parent / "shared" / "data" / "real", ROOT.parents[1] / "shared" / "data" / "real")
             if p.is_dir()), ROOT.parent / "shared" / "data" / "real")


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


# --- area_strain="exact": the trace of the strain is the true relative area change ----------

def test_exact_area_strain_keeps_the_total_area_at_every_nu():
    """Equilibrium against a uniform dilation: sum (A_rest - A_flat) = 0 exactly."""
    for mesh in (spherical_cap(), saddle("tri", n=20)):
        for nu in (-0.5, 0.3, 0.9):
            r = flatten(mesh, nu=nu, area_strain="exact")
            assert r.converged and r.metrics["flipped"] == 0
            assert abs(r.metrics["area_ratio"] - 1) < 1e-8, (nu, r.metrics["area_ratio"])
    # the paper's linear strain lets the sheared elements grow: its blank is larger
    assert flatten(spherical_cap(), nu=0.9).metrics["area_ratio"] - 1 > 1e-4


def test_exact_area_strain_develops_developable_surfaces_exactly():
    for make in (lambda: cylinder_patch("mixed"), lambda: cylinder_patch("quad")):
        mesh, exact = make()
        r = flatten(mesh, nu=0.9, area_strain="exact")
        err, _ = procrustes_error(r.uv, exact)
        assert r.converged and err < 1e-6 * 80.0


def test_exact_area_strain_fast_and_paper_modes_agree():
    mesh = saddle("mixed", n=16)
    a = flatten(mesh, nu=0.8, area_strain="exact", mode="fast")
    b = flatten(mesh, nu=0.8, area_strain="exact", mode="paper")
    assert a.converged and b.converged
    assert a.metrics["d_area"] == pytest.approx(b.metrics["d_area"], rel=1e-4)
    assert a.metrics["area_2d"] == pytest.approx(b.metrics["area_2d"], rel=1e-8)


def test_area_strain_is_validated():
    from rreo_core.errors import InputError

    with pytest.raises(InputError, match="area_strain"):
        flatten(spherical_cap(n=4), area_strain="green")


def _largest_nu_within_angle(mesh, metric, target, lo=0.3, hi=0.97, steps=7, **kw):
    """Bisection for the largest nu whose mean angle error is at most ``target``: its metrics."""
    best = None
    for _ in range(steps):
        nu = 0.5 * (lo + hi)
        m = distortion(metric, flatten(mesh, nu=nu, **kw).uv)
        if m["angle_error_deg"] <= target:
            lo, best = nu, m
        else:
            hi = nu
    return best


def test_recliner_bracket_triangles_no_worse_than_flatmesh_with_exact_area_strain():
    """flatmesh (nu 0.9, first-edge registration) lies below the paper's curve here; not below ours."""
    from rreo_core.formats.meshfiles import read_mesh

    if peers.freecadcmd_path() is None:
        pytest.skip("freecadcmd is not installed: FreeCAD's flatmesh is not run")
    path = REAL / "dynaexamples__recliner_bracket.k"
    if not path.exists():
        pytest.skip("real test data absent (../shared/data/real)")
    tri = read_mesh(path).triangulated()
    theirs = distortion(tri, peers.freecad_flatmesh(tri)[0])
    ours = _largest_nu_within_angle(tri, tri, theirs["angle_error_deg"], area_strain="exact")
    assert ours is not None and ours["flipped"] == 0
    assert ours["d_area"] <= theirs["d_area"], (ours["d_area"], theirs["d_area"])
    paper = _largest_nu_within_angle(tri, tri, theirs["angle_error_deg"])
    assert paper["d_area"] > theirs["d_area"]  # the paper's linear strain is dominated there


def test_exact_area_scale_is_one_plus_det_over_trace_of_the_gradient():
    from rreo_core import fem, local

    rng = np.random.default_rng(5)
    m = 50
    vx, vy = rng.normal(size=(3, m)), rng.normal(size=(3, m))
    vx, vy = vx - vx.mean(axis=0), vy - vy.mean(axis=0)
    flip = (vx[1] - vx[0]) * (vy[2] - vy[0]) - (vx[2] - vx[0]) * (vy[1] - vy[0]) < 0
    vx[:, flip], vy[:, flip] = vx[::-1, flip], vy[::-1, flip]
    # current = an affine map near a rotation of the rest shape, plus a translation
    A = np.eye(2)[None] + 0.1 * rng.normal(size=(m, 2, 2))
    X = A[:, 0, 0] * vx + A[:, 0, 1] * vy + 3.0
    Y = A[:, 1, 0] * vx + A[:, 1, 1] * vy - 1.0
    c, s = local.rigid_rotation(vx, vy, X, Y)
    k = fem.exact_area_scale(X, Y, vx, vy, c, s)
    # G = d(R v)/dx = R A^-1
    R = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    G = R @ np.linalg.inv(A)
    expect = (1 + np.linalg.det(G)) / np.trace(G, axis1=1, axis2=2)
    np.testing.assert_allclose(k, expect, rtol=1e-12)
    # an element at its rest shape (rotated and moved) needs no scale; quads too
    q = np.array([[0.0, 2.0, 2.5, -0.5], [0.0, 0.0, 1.5, 1.0]])
    q = q - q.mean(axis=1, keepdims=True)
    a = 0.7
    Xq = np.cos(a) * q[0] - np.sin(a) * q[1] + 5
    Yq = np.sin(a) * q[0] + np.cos(a) * q[1]
    cq, sq = local.rigid_rotation(q[0][:, None], q[1][:, None], Xq[:, None], Yq[:, None])
    assert fem.exact_area_scale(Xq[:, None], Yq[:, None], q[0][:, None], q[1][:, None], cq, sq) == pytest.approx(1.0, abs=1e-14)
