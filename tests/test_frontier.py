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


# --- stiffness="rest": the strain measured on the 3D element ---------------------------------

def _arap_energy(mesh, uv):
    """sum_e A_e |J_e - R_e|^2 over the triangles, R_e the polar rotation of J_e (ARAP's energy)."""
    from rreo_core import fem, local

    vx, vy = local.rest_shapes_soa(mesh.vertices, mesh.triangles)
    X, Y = uv[mesh.triangles.T, 0], uv[mesh.triangles.T, 1]
    j00, j01, j10, j11 = fem.mean_gradient(X, Y, vx, vy)
    a, b = j00 + j11, j10 - j01
    r = np.hypot(a, b)
    c, s = a / r, b / r
    dev = (j00 - c) ** 2 + (j01 + s) ** 2 + (j10 - s) ** 2 + (j11 - c) ** 2
    return float((np.abs(fem.signed_area(vx, vy)) * dev).sum())


def test_mean_gradient_and_rotation_of_an_affine_map():
    from rreo_core import fem, local

    rng = np.random.default_rng(2)
    for mesh in (saddle("tri", n=6), saddle("quad", n=6)):
        el = mesh.triangles if len(mesh.triangles) else mesh.quads
        vx, vy = local.rest_shapes_soa(mesh.vertices, el)
        m = vx.shape[1]
        J = np.eye(2)[None] + 0.2 * rng.normal(size=(m, 2, 2))
        X = J[:, 0, 0] * vx + J[:, 0, 1] * vy + 4.0
        Y = J[:, 1, 0] * vx + J[:, 1, 1] * vy - 2.0
        got = fem.mean_gradient(X, Y, vx, vy)
        np.testing.assert_allclose(got.T.reshape(m, 2, 2), J, rtol=0, atol=1e-12)
        c, s = fem.rest_frame_rotation(X, Y, vx, vy)
        U, _, Vt = np.linalg.svd(J)
        R = U @ Vt  # the polar rotation (det J > 0 here)
        assert (np.linalg.det(J) > 0).all()
        np.testing.assert_allclose(c, R[:, 0, 0], atol=1e-12)
        np.testing.assert_allclose(s, R[:, 1, 0], atol=1e-12)
        # exact: the scaled stretch's trace is the true area change
        ck, sk = fem.rest_frame_rotation(X, Y, vx, vy, exact=True)
        k = np.hypot(ck, sk)
        trU = np.linalg.svd(J, compute_uv=False).sum(axis=1)
        ratio = fem.signed_area(X, Y) / fem.signed_area(vx, vy)
        np.testing.assert_allclose(trU / k - 2, ratio - 1, rtol=1e-10, atol=1e-12)


def test_rest_stiffness_develops_developable_surfaces_exactly():
    for make in (lambda: cylinder_patch("mixed"), lambda: cylinder_patch("quad")):
        mesh, exact = make()
        for nu, area_strain in ((0.3, "linear"), (0.9, "exact"), (-0.5, "linear")):
            r = flatten(mesh, nu=nu, stiffness="rest", area_strain=area_strain)
            err, _ = procrustes_error(r.uv, exact)
            assert r.converged and err < 1e-6 * 80.0, (nu, area_strain, err)


def test_rest_stiffness_at_nu_zero_is_a_stationary_point_of_the_arap_energy():
    """The fixed point of k(E'') (E'' - E_t) with the polar rotation, at nu = 0, is ARAP's: no small
    move of the vertices lowers sum A |J - R|^2 (at first order), and the paper's blank is higher."""
    mesh = saddle("tri", n=16)
    r = flatten(mesh, nu=0.0, stiffness="rest", tol=1e-12, max_iter=500)
    assert r.converged
    e0 = _arap_energy(mesh, r.uv)
    rng = np.random.default_rng(0)
    h = 1e-4 * np.sqrt(mesh.area())
    for _ in range(5):
        d = rng.normal(size=r.uv.shape) * h
        ep, em = _arap_energy(mesh, r.uv + d), _arap_energy(mesh, r.uv - d)
        # first-order term (ep - em) / 2 vanishes beside the second-order one (ep + em) / 2 - e0
        assert abs(ep - em) / 2 < 1e-3 * ((ep + em) / 2 - e0)
        assert ep > e0 and em > e0
    assert _arap_energy(mesh, flatten(mesh, nu=0.0).uv) > e0 * (1 + 1e-6)


def test_rest_stiffness_at_nu_zero_is_libigl_arap():
    pytest.importorskip("igl", reason="libigl is the peer: pip install libigl (test extra)")
    for mesh in (saddle("tri"), spherical_cap(n=16)):
        ours = flatten(mesh, nu=0.0, stiffness="rest", tol=1e-12, max_iter=500).uv
        theirs = peers.igl_arap(mesh, 1000)
        err, det = procrustes_error(ours, theirs)
        assert det > 0 and err < 1e-6 * np.sqrt(mesh.area()), err


def _similarity_residual(uv, ref):
    """Max distance of ``uv`` from ``ref`` after the best similarity (rotation, scale, shift), over ref's size."""
    a, b = uv - uv.mean(axis=0), ref - ref.mean(axis=0)
    za, zb = a[:, 0] + 1j * a[:, 1], b[:, 0] + 1j * b[:, 1]
    k = np.vdot(za, zb) / np.vdot(za, za)
    return float(np.abs(k * za - zb).max() / np.abs(zb).max())


def test_rest_stiffness_towards_minus_one_nears_lscm_but_does_not_hold_the_scale():
    """nu -> -1 with the strain on the 3D element weighs LSCM's conformal energy sum A (s1 - s2)^2 / 2:
    the map nears LSCM's up to a similarity.  That energy falls with the square of the scale, so
    the blank shrinks (the paper's element, whose conformal part is scale-free, keeps its size)."""
    from rreo_core import initial

    mesh = saddle("tri", n=20)
    ref = initial.lscm(mesh)
    runs = {nu: flatten(mesh, nu=nu, stiffness="rest") for nu in (-0.9, -0.99, -0.999)}
    res = [_similarity_residual(r.uv, ref) for r in runs.values()]
    assert res[0] > res[1] > res[2], res
    ratio = [r.metrics["area_ratio"] for r in runs.values()]
    assert ratio[0] > ratio[1] > ratio[2]
    paper = flatten(mesh, nu=-0.999).metrics["area_ratio"]
    assert 1 - ratio[2] > 3 * abs(1 - paper), (ratio, paper)


def test_rest_stiffness_fast_and_paper_modes_agree():
    mesh = saddle("mixed", n=16)
    for area_strain in ("linear", "exact"):
        a = flatten(mesh, nu=0.6, stiffness="rest", area_strain=area_strain, mode="fast")
        b = flatten(mesh, nu=0.6, stiffness="rest", area_strain=area_strain, mode="paper")
        assert a.converged and b.converged
        assert a.metrics["d_area"] == pytest.approx(b.metrics["d_area"], rel=1e-4)
        assert a.metrics["angle_error_deg"] == pytest.approx(b.metrics["angle_error_deg"], rel=1e-5)


def test_rest_stiffness_converges_at_high_nu_on_a_real_mesh():
    """K is factorised on E'', the forces' own element: on the current element the compas mesh
    diverged at nu 0.97 (120 folded elements)."""
    from rreo_core.formats.meshfiles import read_mesh

    path = REAL / "compas__mesh.obj"
    if not path.exists():
        pytest.skip("real test data absent (../shared/data/real)")
    mesh = read_mesh(path)
    for mode in ("fast", "paper"):
        for area_strain in ("linear", "exact"):
            r = flatten(mesh, nu=0.97, stiffness="rest", area_strain=area_strain, mode=mode)
            assert r.converged and r.metrics["flipped"] == 0, (mode, area_strain, r.stop_reason)
            assert r.metrics["d_area"] < flatten(mesh, nu=0.6, stiffness="rest", mode=mode).metrics["d_area"]


def test_stiffness_is_validated():
    from rreo_core.errors import InputError

    with pytest.raises(InputError, match="stiffness"):
        flatten(spherical_cap(n=4), stiffness="initial")


def test_generated_saddle_not_dominated_by_flatmesh_or_arap_with_rest_stiffness():
    """The cells the paper's element (and the exact strain) lose on the saddle's triangles."""
    if peers.freecadcmd_path() is None:
        pytest.skip("freecadcmd is not installed: FreeCAD's flatmesh is not run")
    pytest.importorskip("igl", reason="libigl is the peer: pip install libigl (test extra)")
    mesh = saddle("tri")
    fm = distortion(mesh, peers.freecad_flatmesh(mesh)[0])
    ours = _largest_nu_within_angle(mesh, mesh, fm["angle_error_deg"], steps=10, stiffness="rest", area_strain="exact")
    assert ours is not None and ours["flipped"] == 0
    assert ours["d_area"] <= fm["d_area"], (ours["d_area"], fm["d_area"])
    paper = _largest_nu_within_angle(mesh, mesh, fm["angle_error_deg"], steps=10, area_strain="exact")
    assert paper["d_area"] > fm["d_area"]  # the current element's strain is dominated there
    arap = distortion(mesh, peers.igl_arap(mesh))
    at0 = distortion(mesh, flatten(mesh, nu=0.0, stiffness="rest", tol=1e-12, max_iter=500).uv)
    assert at0["d_area"] <= arap["d_area"] * (1 + 1e-6) and at0["angle_error_deg"] <= arap["angle_error_deg"] + 1e-6
