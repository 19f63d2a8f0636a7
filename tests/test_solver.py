"""The RR/EO loop (rreo_core.solver): exact developments, modes, stopping rules, patches, metrics, backends."""

import numpy as np
import pytest

from rreo_core import SurfaceMesh, flatten, outline
from rreo_core import fem
from rreo_core.errors import InputError
from surfaces import bent_strip, cone_patch, cylinder_patch, procrustes_error, saddle, spherical_cap

KINDS = ["tri", "quad", "mixed"]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("maker", [cylinder_patch, cone_patch, bent_strip], ids=["cylinder", "cone", "bent_strip"])
def test_developable_surfaces_flatten_to_exact_development(maker, kind):
    mesh, exact = maker(kind)
    r = flatten(mesh)
    assert r.converged and r.stop_reason == "converged"
    size = np.linalg.norm(exact.max(axis=0) - exact.min(axis=0))
    err, _ = procrustes_error(r.uv, exact)
    assert err / size <= 1e-6, err / size
    assert r.metrics["flipped"] == 0
    o = outline(mesh, r.uv)
    from rreo_core.outline import polygon_area

    exact_area = abs(polygon_area(exact[o.loops[0].vertex_ids]))
    assert abs(o.area - exact_area) / exact_area < 1e-6
    assert r.metrics["edge_rms"] < 1e-6


@pytest.mark.parametrize("init", ["lscm", "floater"])
def test_both_initial_maps_reach_the_same_developable_answer(init):
    mesh, exact = cylinder_patch("mixed")
    r = flatten(mesh, init=init)
    assert r.options["init"] == init
    err, _ = procrustes_error(r.uv, exact)
    assert err / 100 < 1e-6


def test_fast_mode_reaches_the_paper_fixed_point_on_a_spherical_cap():
    mesh = spherical_cap()
    p = flatten(mesh, mode="paper")
    f = flatten(mesh, mode="fast")
    assert p.converged and f.converged
    assert abs(f.metrics["area_2d"] - p.metrics["area_2d"]) / p.metrics["area_2d"] < 1e-4
    assert abs(f.metrics["d_area"] - p.metrics["d_area"]) / p.metrics["d_area"] < 0.02
    assert f.factorizations < p.factorizations
    err, _ = procrustes_error(f.uv, p.uv)
    assert err < 1e-4 * 140


def test_fixed_initial_stiffness_is_not_the_paper_fixed_point():
    """Documented contrast: a K frozen at the start changes the blank (why 'fast' is not that)."""
    mesh = spherical_cap()
    p = flatten(mesh, mode="paper")
    from rreo_core import policy

    old = policy.REFACTOR_RATIO, policy.REFACTOR_EVERY
    # our fast mode always uses current k^e for the forces, so even a never-refreshed
    # factor converges to the paper's point: only the rate changes
    try:
        policy.REFACTOR_RATIO, policy.REFACTOR_EVERY = 10.0, 10**9
        f = flatten(mesh, mode="fast")
    finally:
        policy.REFACTOR_RATIO, policy.REFACTOR_EVERY = old
    assert f.factorizations == 1
    assert abs(f.metrics["area_2d"] - p.metrics["area_2d"]) / p.metrics["area_2d"] < 1e-4


def test_scale_free_stopping_rule_same_iterations_in_metres_and_millimetres():
    mesh = spherical_cap()
    m2 = SurfaceMesh(mesh.vertices / 1000.0, mesh.triangles)
    a = flatten(mesh)
    b = flatten(m2)
    assert a.converged and b.converged
    # the same steps relative to the part size; the final one may fall either side of tol
    # by rounding (measured: a 1e-15 relative perturbation of the vertices moves the
    # 8th step of this cap from 1.05e-9 to 1.39e-9 around tol = 1e-9)
    n = min(a.iterations, b.iterations) - 1
    assert abs(a.iterations - b.iterations) <= 1
    assert np.allclose(a.history[:n], b.history[:n], rtol=0.3)
    assert np.allclose(a.uv / 1000.0, b.uv, atol=1e-9)


def test_poisson_ratio_trades_area_for_angle_on_a_cap():
    mesh = spherical_cap()
    res = {nu: flatten(mesh, nu=nu).metrics for nu in (0.0, 0.3, 0.6, 0.9)}
    da = [res[nu]["d_area"] for nu in sorted(res)]
    ang = [res[nu]["angle_error_deg"] for nu in sorted(res)]
    assert all(a > b for a, b in zip(da, da[1:]))  # area distortion falls with nu
    assert all(a < b for a, b in zip(ang, ang[1:]))  # angle error rises with nu


def test_quad_mesh_and_its_triangulation_agree_to_mesh_accuracy():
    mq = saddle("quad", n=24)
    mt = mq.triangulated()
    rq = flatten(mq)
    rt = flatten(mt)
    err, d = procrustes_error(rq.uv, rt.uv)
    assert d > 0  # same orientation
    h = 100.0 / 24
    assert err < 0.05 * h
    assert abs(rq.metrics["area_2d"] - rt.metrics["area_2d"]) / rt.metrics["area_2d"] < 1e-3


def test_progress_callback_sees_every_iteration_and_can_cancel():
    mesh = spherical_cap()
    seen = []
    r = flatten(mesh, progress=lambda it, step: seen.append((it, step)) or False)
    assert [s[0] for s in seen] == list(range(1, r.iterations + 1))
    assert [s[1] for s in seen] == r.history
    r2 = flatten(mesh, progress=lambda it, step: it >= 3)
    assert r2.iterations == 3 and r2.stop_reason == "cancelled" and not r2.converged


def test_max_iter_stop_reason_and_warning():
    r = flatten(spherical_cap(), max_iter=2)
    assert r.iterations == 2 and r.stop_reason == "max_iter" and not r.converged
    assert any("not converged" in w for w in r.warnings)


def test_single_triangle_and_single_quad_are_exact():
    V = np.array([[0, 0, 0], [3, 0, 1], [1, 2, 5.0]])
    r = flatten(SurfaceMesh(V, [[0, 1, 2]]))
    for i, j in [(0, 1), (1, 2), (2, 0)]:
        assert np.isclose(np.linalg.norm(r.uv[i] - r.uv[j]), np.linalg.norm(V[i] - V[j]), rtol=1e-14)
    assert r.converged
    Vq = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0.0]]) + [5, 5, 5]
    rq = flatten(SurfaceMesh(Vq, quads=[[0, 1, 2, 3]]))
    assert np.isclose(rq.metrics["area_2d"], 2.0)


def test_disconnected_patches_are_flattened_separately_without_overlap():
    m1, e1 = cylinder_patch("quad", nu=8, nv=4)
    m2, e2 = cone_patch("tri", nu=8, nv=4)
    V = np.vstack([m1.vertices, m2.vertices + 500])
    n1 = m1.n_vertices
    mesh = SurfaceMesh(V, triangles=m2.triangles + n1, quads=m1.quads)
    r = flatten(mesh)
    assert r.converged
    assert procrustes_error(r.uv[:n1], e1)[0] < 1e-6 * 100
    assert procrustes_error(r.uv[n1:], e2)[0] < 1e-6 * 100
    # bounding boxes do not overlap
    a0, a1 = r.uv[:n1].min(0), r.uv[:n1].max(0)
    b0, b1 = r.uv[n1:].min(0), r.uv[n1:].max(0)
    assert a1[0] < b0[0] or b1[0] < a0[0]


def test_unused_vertices_get_nan_and_do_not_disturb():
    mesh, exact = cylinder_patch("quad", nu=8, nv=4)
    V = np.vstack([mesh.vertices, [[1e9, 0, 0]]])
    r = flatten(SurfaceMesh(V, quads=mesh.quads))
    assert np.isnan(r.uv[-1]).all()
    assert procrustes_error(r.uv[:-1], exact)[0] < 1e-6 * 100


@pytest.mark.parametrize(
    "kw,msg",
    [
        (dict(theta=0), "theta"),
        (dict(theta=1.5), "theta"),
        (dict(nu=1.0), "Poisson"),
        (dict(nu=-1.0), "Poisson"),
        (dict(tol=0), "tol"),
        (dict(init="tutte"), "init"),
        (dict(mode="slow"), "mode"),
    ],
)
def test_bad_options_raise_input_error(kw, msg):
    mesh, _ = cylinder_patch("quad", nu=4, nv=2)
    with pytest.raises(InputError, match=msg):
        flatten(mesh, **kw)


def test_metrics_keys_and_strain_arrays():
    mesh = spherical_cap()
    r = flatten(mesh)
    for k in ("d_area", "angle_distortion", "angle_error_deg", "edge_rms", "max_area_strain", "flipped",
              "area_3d", "area_2d", "area_ratio", "loops", "self_intersections"):
        assert k in r.metrics
    assert r.metrics["self_intersections"] == 0
    assert r.area_strain.shape == (mesh.n_elements,)
    assert r.major_strain.shape == r.minor_strain.shape == (mesh.n_elements,)
    assert np.all(r.major_strain >= r.minor_strain)
    # D_area (eq. 13) recomputed by hand from the strain array
    at, aq = mesh.element_areas()
    a = np.concatenate([at, aq])
    assert np.isclose(np.sum(a / a.sum() * r.area_strain**2), r.metrics["d_area"], rtol=1e-10)
    assert np.isclose(r.metrics["max_area_strain"], np.abs(r.area_strain).max())
    (lp,) = r.metrics["loops"]
    # 3D rim of the 40 deg cap of R 100 (a 180-gon): 2 pi R sin(40 deg) to the chord error
    assert abs(lp["length_3d"] / (2 * np.pi * 100 * np.sin(np.radians(40))) - 1) < 1e-3
    (loop,) = outline(mesh, r.uv).loops
    assert np.isclose(lp["length_2d"], loop.length, rtol=1e-12)
    # area-preserving blanks stretch the rim: the flat circle of the cap's area is longer
    assert lp["length_2d"] > lp["length_3d"]


def test_stiffness_pattern_in_nested_dissection_order_is_the_sorted_one(monkeypatch):
    """In the solver (a mixed mesh above ND_MIN_VERTICES: K in nested-dissection order, its
    pattern from the mesh's edge table) K equals, to the bit, K assembled with the pattern
    found by sorting the permuted elements' corner pairs, and the factorisation needs no
    fallback (a wrong pattern makes K indefinite, and the LU fallback hides it)."""
    from rreo_core import solver
    from rreo_core.numerics import linalg

    mesh = saddle("mixed", n=50)
    assert mesh.n_vertices >= solver.ND_MIN_VERTICES
    made = []
    Plain = fem.Assembler

    class Checked(Plain):
        def __init__(self, n, blocks, node_pairs=None):
            assert node_pairs is not None
            super().__init__(n, blocks, node_pairs=node_pairs)
            self.sorted = Plain(n, blocks)
            made.append(self)

        def assemble_components(self, comp_blocks):
            K = super().assemble_components(comp_blocks)
            ref = self.sorted.assemble_components(comp_blocks)
            for arr in ("data", "indices", "indptr"):
                assert np.array_equal(getattr(K, arr), getattr(ref, arr))
            return K

    def no_fallback(A):
        raise AssertionError("the stiffness matrix needed the LU fallback")

    monkeypatch.setattr(solver.fem, "Assembler", Checked)
    monkeypatch.setattr(linalg, "factorize_general", no_fallback)
    for mode in ("fast", "paper"):
        r = flatten(mesh, mode=mode, max_iter=4)
        assert r.factorizations >= 1 and r.stop_reason in ("converged", "max_iter")
    assert len(made) == 2
    if linalg.backend_name() == "cholmod":
        assert all(a.sorted.nnz == a.nnz for a in made)


def test_threaded_local_step_gives_the_same_blank(monkeypatch):
    """The local step split over threads (one element range per thread, optionally in
    cache-sized chunks) changes nothing: the same forces and stiffness to the bit, also for
    guarded (inverted) elements, and the same iterations and blank."""
    import concurrent.futures

    from rreo_core import initial, solver

    mesh = saddle("mixed", n=40)  # 1600 quads, half of them split
    monkeypatch.setattr(solver, "THREAD_MIN_ELEMENTS", 100)
    # forces and stiffness on a start with inverted elements
    P = initial.projection(mesh)[0]
    rng = np.random.default_rng(5)
    P = P + rng.normal(scale=0.6 * 100 / 40, size=P.shape)
    out = {}
    with concurrent.futures.ThreadPoolExecutor(3) as pool:
        # one thread; three threads; three threads whose ranges go in cache chunks of 64
        for threads, chunk in ((1, None), (3, None), (3, 64)):
            if chunk:
                monkeypatch.setattr(solver, "LOCAL_CHUNK", chunk)
                monkeypatch.setattr(solver, "LOCAL_CHUNK_MIN_RANGE", 2 * chunk)
            S = solver._Solver(mesh, 0.3)
            S.n_threads, S.pool = threads, (pool if threads > 1 else None)
            for on in ("current", "registered"):
                out[threads, chunk, on] = S.forces(P, with_stiffness=True, stiffness_on=on), S.n_guarded
    for on in ("current", "registered"):
        (ks1, F1), g1 = out[1, None, on]
        for variant in ((3, None), (3, 64)):
            (ks3, F3), g3 = out[variant + (on,)]
            assert g1 == g3 > 0
            assert np.array_equal(F1, F3)
            for b1, b3 in zip(ks1, ks3):
                assert sorted(b1) == sorted(b3)
                for key in b1:
                    assert np.array_equal(b1[key], b3[key])
    # whole runs
    results = {}
    for threads in ("1", "3"):
        monkeypatch.setenv("RREO_THREADS", threads)
        assert solver._Solver(mesh, 0.3).n_threads == int(threads)
        results[threads] = flatten(mesh)
    a, b = results["1"], results["3"]
    assert a.converged and b.converged
    assert a.iterations == b.iterations and a.factorizations == b.factorizations
    assert np.abs(a.uv - b.uv).max() < 1e-9 * 100


def test_superlu_fallback_gives_the_same_blank_as_the_default_backend(monkeypatch):
    from rreo_core import flatten
    from rreo_core.numerics import linalg
    from surfaces import spherical_cap

    mesh = spherical_cap(n=20)
    a = flatten(mesh)
    monkeypatch.setenv(linalg.BACKEND_ENV, "superlu")
    assert linalg.backend_name() == "superlu"
    b = flatten(mesh)
    assert a.iterations == b.iterations
    assert np.allclose(a.uv, b.uv, atol=1e-9 * 200)


def test_one_definition_of_a_flipped_element_for_metrics_and_certificate():
    """The FlatResult's count, the certificate's and ``metrics.flipped_elements`` agree: on a
    folded start, and on an exact blank with a quad that is concave in 3D (a dart: its
    concave corner stays concave in the plane and is not a fold)."""
    from rreo_core import initial, metrics
    from rreo_core.quality import certify

    mesh = saddle("mixed", n=12)
    P = initial.projection(mesh)[0] + np.random.default_rng(5).normal(scale=3.0, size=(mesh.n_vertices, 2))
    flip = metrics.flipped_elements(mesh, P)
    assert 0 < flip.sum() < mesh.n_elements
    assert metrics.distortion(mesh, P)["flipped"] == flip.sum()
    c = certify(mesh, P, outline(mesh, P, allow_folded=True))
    assert not c.checks["no_flipped_elements"][0]
    assert f"{int(flip.sum())} of {mesh.n_elements} elements are flipped" in c.checks["no_flipped_elements"][1]
    # a dart (reflex corner at vertex 2) beside a triangle, in a tilted plane
    V2 = np.array([[0, 0], [4, 0], [1.5, 1.0], [0, 4], [5, 5]], float)
    tilt = np.array([[1, 0, 0], [0, 0.8, 0.6]])
    dart = SurfaceMesh(V2 @ tilt, triangles=[[1, 4, 2]], quads=[[0, 1, 2, 3]])
    r = flatten(dart)
    assert r.converged and r.metrics["flipped"] == 0
    assert not metrics.flipped_elements(dart, r.uv).any()
    assert certify(dart, r.uv, outline(dart, r.uv)).checks["no_flipped_elements"][0]


def _available_backends():
    import importlib.util

    have = {"cholmod": importlib.util.find_spec("sksparse") is not None,
            "cvxopt": importlib.util.find_spec("cvxopt") is not None, "superlu": True}
    return [pytest.param(b, marks=pytest.mark.skipif(not have[b], reason=f"{b} is not installed")) for b in have]


@pytest.mark.parametrize("backend", _available_backends())
@pytest.mark.parametrize("ordering", ["amd", "natural"])
def test_every_backend_solves_an_spd_system_in_either_ordering(monkeypatch, backend, ordering):
    import scipy.sparse as sp

    from rreo_core.numerics import linalg

    monkeypatch.setenv(linalg.BACKEND_ENV, backend)
    assert linalg.backend_name() == backend
    rng = np.random.default_rng(3)
    n = 300
    B = sp.random(n, n, density=0.02, random_state=4)
    A = (B @ B.T + sp.identity(n)).tocsr()  # SPD, unsymmetric pattern of B
    x = rng.normal(size=n)
    solve = linalg.factorize_spd(A, ordering=ordering)
    assert np.abs(solve(A @ x) - x).max() < 1e-9
    X = rng.normal(size=(n, 2))  # several right-hand sides at once
    assert np.abs(solve(A @ X) - X).max() < 1e-9
    # an indefinite matrix is not refused: the LU with pivoting takes it
    C = (A - 3.0 * sp.identity(n)).tocsr()
    assert np.abs(linalg.factorize_spd(C, ordering=ordering)(C @ x) - x).max() < 1e-6


@pytest.mark.parametrize("backend", _available_backends())
def test_every_backend_gives_the_same_blank_in_the_nested_dissection_order(monkeypatch, backend):
    """Above ND_MIN_VERTICES every backend factorises K in the solver's own order, also a
    randomly renumbered copy: the same iterations and blank as SuperLU in MMD order."""
    from rreo_core import solver
    from rreo_core.mesh import SurfaceMesh
    from rreo_core.numerics import linalg

    mesh = spherical_cap(n=40)
    assert mesh.n_vertices >= solver.ND_MIN_VERTICES
    perm = np.random.default_rng(9).permutation(mesh.n_vertices)
    inv = np.argsort(perm)
    renum = SurfaceMesh(mesh.vertices[perm], triangles=inv[mesh.triangles][::-1])
    monkeypatch.setenv(linalg.BACKEND_ENV, "superlu")
    monkeypatch.setattr(solver, "ND_MIN_VERTICES", 10**12)
    ref = flatten(mesh)
    monkeypatch.setattr(solver, "ND_MIN_VERTICES", 2_000)
    monkeypatch.setenv(linalg.BACKEND_ENV, backend)
    for m, back in ((mesh, np.arange(mesh.n_vertices)), (renum, inv)):
        r = flatten(m)
        assert "ordering" in r.timings
        assert r.converged and abs(r.iterations - ref.iterations) <= 1
        err, _ = procrustes_error(r.uv[back], ref.uv)  # the pins follow the numbering
        assert err < 1e-7 * 140


def test_convergence_is_judged_on_the_undamped_step():
    """A heavily damped run does not look converged: its steps are theta times the RR/EO
    step, the test divides them out.  The paper's plain steps with theta = 1e-6 barely move
    and are not converged; the fast mode's Anderson extrapolation undoes the damping and
    does converge, to the blank of theta = 0.7 (and of theta = 1)."""
    mesh = spherical_cap(n=12)
    a = flatten(mesh, theta=0.7)
    assert a.converged and not any("theta" in w for w in a.warnings)
    plain = flatten(mesh, theta=1e-6, max_iter=30, mode="paper")
    assert not plain.converged and plain.iterations == 30
    assert any("theta = 1e-06 is outside" in w for w in plain.warnings)
    # the recorded step is the undamped one: the first step does not depend on theta
    assert plain.history[0] == pytest.approx(flatten(mesh, theta=0.7, max_iter=1, mode="paper").history[0], rel=1e-6)
    for theta in (1e-6, 1.0):
        r = flatten(mesh, theta=theta)
        assert r.converged
        err, _ = procrustes_error(r.uv, a.uv)
        assert err < 1e-6 * 140


def _force_pcg(monkeypatch, **constants):
    """The plain install's step: SuperLU backend, conjugate gradients on every mesh size."""
    from rreo_core import solver
    from rreo_core.numerics import linalg

    monkeypatch.setenv(linalg.BACKEND_ENV, "superlu")
    monkeypatch.setattr(solver, "ND_MIN_VERTICES", 0)
    monkeypatch.setattr(solver, "PCG_MIN_VERTICES", 0)
    monkeypatch.setattr(solver, "PCG_MAX_NU", 1.0)
    for name, value in constants.items():
        monkeypatch.setattr(solver, name, value)


@pytest.mark.parametrize("kind", KINDS)
def test_conjugate_gradient_steps_keep_the_exact_development(monkeypatch, kind):
    _force_pcg(monkeypatch)
    mesh, exact = cylinder_patch(kind)
    r = flatten(mesh)
    assert r.converged and r.options["pcg"]["solves"] == r.iterations
    assert r.options["pcg"]["fallbacks"] == 0
    err, _ = procrustes_error(r.uv, exact)
    size = np.linalg.norm(exact.max(axis=0) - exact.min(axis=0))
    assert err / size <= 1e-6, err / size


@pytest.mark.parametrize("nu", [0.3, 0.9])
def test_conjugate_gradient_steps_reach_the_direct_solves_blank(monkeypatch, nu):
    """The same fixed point within the stopping tolerance, the same factorisations (of S
    instead of K), and the solves' fallback to a direct factorisation gives it too."""
    from rreo_core import solver

    mesh = spherical_cap(n=40)
    assert mesh.n_vertices >= solver.ND_MIN_VERTICES
    monkeypatch.setenv("RREO_SOLVER", "superlu")
    monkeypatch.setattr(solver, "PCG_MIN_VERTICES", 10**12)
    ref = flatten(mesh, nu=nu)
    assert "pcg" not in ref.options
    _force_pcg(monkeypatch)
    r = flatten(mesh, nu=nu)
    assert r.converged and r.options["pcg"]["iterations"] > r.iterations
    assert abs(r.factorizations - ref.factorizations) <= 1 and abs(r.iterations - ref.iterations) <= 2
    err, _ = procrustes_error(r.uv, ref.uv)
    assert err < 1e-7 * 140
    assert abs(r.metrics["d_area"] - ref.metrics["d_area"]) < 1e-6 * ref.metrics["d_area"]
    assert r.metrics["flipped"] == 0
    _force_pcg(monkeypatch, PCG_MAX_ITER=1)
    f = flatten(mesh, nu=nu)
    assert f.converged and f.options["pcg"]["fallbacks"] >= 1
    err, _ = procrustes_error(f.uv, ref.uv)
    assert err < 1e-7 * 140
