"""The structure-of-arrays hot loop equals the (m, k, 2) reference kernels, and assembly is exact."""

import numpy as np
import pytest
import scipy.sparse as sp

from rreo_core import SurfaceMesh, fem, kernels, local
from surfaces import saddle


def _random_elements(k, m, rng):
    """(m, k, 2) random triangles, or convex quads near the unit square."""
    if k == 3:
        return rng.normal(size=(m, 3, 2))
    return np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) + rng.uniform(-0.2, 0.2, size=(m, 4, 2))


@pytest.mark.parametrize("k,kind", [(3, "tri"), (4, "quad")])
def test_soa_register_and_forces_equal_reference(k, kind):
    rng = np.random.default_rng(7)
    m = 400
    cur = _random_elements(k, m, rng)
    rest = cur + rng.normal(scale=0.05, size=cur.shape)
    rest -= rest.mean(axis=1, keepdims=True)
    D = fem.plane_stress(0.3)
    aligned, _ = local.register(rest, cur)
    q_ref = aligned - cur
    f_ref = fem.element_forces(kind, cur, q_ref, D)
    X, Y = cur[..., 0].T.copy(), cur[..., 1].T.copy()
    vx, vy = rest[..., 0].T.copy(), rest[..., 1].T.copy()
    Rx, Ry = kernels.registered(vx, vy, X, Y, *kernels.rotation(vx, vy, X, Y))
    qx, qy = Rx - X, Ry - Y
    assert np.allclose(np.stack([qx.T, qy.T], -1), q_ref, atol=1e-12)
    fx, fy = kernels.forces(kind, X, Y, qx, qy, D)
    assert np.allclose(np.stack([fx.T, fy.T], -1), f_ref, atol=1e-11)
    # and the forces equal k @ q with the explicit stiffness matrices
    kmat = fem.element_stiffness(kind, cur, D)
    f_mat = np.einsum("mij,mj->mi", kmat, q_ref.reshape(m, -1)).reshape(m, k, 2)
    assert np.allclose(f_ref, f_mat, atol=1e-11)


@pytest.mark.parametrize("k,kind", [(3, "tri"), (4, "quad")])
def test_fused_rotation_and_residual_forces_equal_register_then_forces(k, kind):
    # the solver's fused local step (no explicit q) against the reference registration
    # (rreo_core.local) followed by the forces of the explicit q
    rng = np.random.default_rng(11)
    m = 500
    if k == 3:
        cur = rng.normal(size=(m, 3, 2)) * 10.0 + 100.0  # off-origin, as real parts are
    else:
        cur = 10.0 * (np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) + rng.uniform(-0.2, 0.2, size=(m, 4, 2))) + 100.0
    rest = (cur - cur.mean(axis=1, keepdims=True)) @ np.array([[0.6, -0.8], [0.8, 0.6]]).T
    rest += rng.normal(scale=0.3, size=rest.shape)
    rest -= rest.mean(axis=1, keepdims=True)
    D = fem.plane_stress(0.3)
    X, Y = cur[..., 0].T.copy(), cur[..., 1].T.copy()
    vx, vy = rest[..., 0].T.copy(), rest[..., 1].T.copy()
    aligned, R = local.register(rest, cur)
    qx, qy = (aligned[..., 0] - cur[..., 0]).T, (aligned[..., 1] - cur[..., 1]).T
    c, s = R[:, 0, 0], R[:, 1, 0]
    fx, fy = kernels.forces(kind, X, Y, qx, qy, D)
    c2, s2 = kernels.rotation(vx, vy, X, Y)
    assert np.allclose(c2, c, atol=1e-14) and np.allclose(s2, s, atol=1e-14)
    gx, gy = kernels.residual_forces(kind, X, Y, vx, vy, c2, s2, D)
    scale = np.abs(fx).max()
    assert np.abs(gx - fx).max() < 1e-10 * scale and np.abs(gy - fy).max() < 1e-10 * scale
    Rx, Ry = kernels.registered(vx, vy, X, Y, c2, s2)
    assert np.allclose(Rx - X, qx, atol=1e-12) and np.allclose(Ry - Y, qy, atol=1e-12)


def test_node_level_assembler_equals_plain_coo_assembly():
    mesh = saddle("mixed", n=9)
    D = fem.plane_stress(0.3)
    x = mesh.vertices[:, :2]
    asm = fem.Assembler(mesh.n_vertices, [mesh.triangles, mesh.quads])
    kt = fem.cst_stiffness(x[mesh.triangles], D)
    kq = fem.q4_stiffness(x[mesh.quads], D)
    K = asm.assemble([kt, kq])
    rows, cols, vals = [], [], []
    for el, k in ((mesh.triangles, kt), (mesh.quads, kq)):
        d = fem.element_dofs(el)
        rows.append(np.repeat(d, d.shape[1], 1).ravel())
        cols.append(np.tile(d, (1, d.shape[1])).ravel())
        vals.append(k.ravel())
    ref = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=K.shape).tocsr()
    assert abs(K - ref).max() < 1e-14
    assert K.has_sorted_indices
    # K has exactly three zero modes (the rigid motions) for a connected mesh
    w = np.linalg.eigvalsh(K.toarray())
    assert np.sum(np.abs(w) < 1e-10 * w.max()) == 3
    # force scatter (eq. 7)
    f = [np.ones((len(mesh.triangles), 3, 2)), np.ones((len(mesh.quads), 4, 2))]
    F = asm.scatter_vector(f)
    valence = np.bincount(np.concatenate([mesh.triangles.ravel(), mesh.quads.ravel()]), minlength=mesh.n_vertices)
    assert np.allclose(F[0::2], valence) and np.allclose(F[1::2], valence)


def _coo_reference(blocks, ks, shape):
    rows, cols, vals = [], [], []
    for el, k in zip(blocks, ks):
        d = fem.element_dofs(el)
        rows.append(np.repeat(d, d.shape[1], 1).ravel())
        cols.append(np.tile(d, (1, d.shape[1])).ravel())
        vals.append(k.ravel())
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=shape).tocsr()


def test_assembler_from_the_mesh_edge_table_equals_the_sorted_pattern():
    """The pattern from ``SurfaceMesh.node_pairs`` (edge table + quad diagonals) gives the
    same CSR matrix, to the bit, as the pattern found by sorting every element's corner
    pairs, in a permuted node order too; including a quad whose diagonal is an edge of a
    triangle elsewhere (the pair must not appear twice)."""
    mesh = saddle("mixed", n=7)
    # a quad 0-1-2-3 and a triangle on its diagonal 0-2, sharing no edge with it: (0, 2) is
    # both a quad diagonal and a triangle edge
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 2, 1]], float)
    odd = SurfaceMesh(V, triangles=[[0, 2, 4]], quads=[[0, 1, 2, 3]])
    pairs, _ = odd.node_pairs
    # 4 quad edges, 3 triangle edges (one is the diagonal 0-2), the other diagonal 1-3
    assert len(pairs) == 8 and len(np.unique(pairs, axis=0)) == 8
    rng = np.random.default_rng(3)
    D = fem.plane_stress(0.3)
    for m in (mesh, odd):
        perm = rng.permutation(m.n_vertices)
        inv = np.empty_like(perm)
        inv[perm] = np.arange(m.n_vertices)
        for node_map in (None, inv):
            blocks = [el if node_map is None else node_map[el] for _, el, _ in m.element_blocks()]
            pairs, local = m.node_pairs
            if node_map is not None:
                pairs = node_map[pairs]
            a = fem.Assembler(m.n_vertices, blocks, node_pairs=(pairs, local))
            b = fem.Assembler(m.n_vertices, blocks)
            x = rng.normal(size=(m.n_vertices, 2))
            ks = [fem.element_stiffness(name, x[el], D) for (name, _, _), el in zip(m.element_blocks(), blocks)]
            Ka, Kb = a.assemble(ks), b.assemble(ks)
            for arr in ("data", "indices", "indptr"):
                assert np.array_equal(getattr(Ka, arr), getattr(Kb, arr))
            ref = _coo_reference(blocks, ks, Ka.shape)
            assert abs(Ka - ref).max() < 1e-13 * abs(ref).max()
            # both blocks of a pair come from the same sums: K is symmetric to the bit
            assert abs(Ka - Ka.T).max() == 0.0
            assert Ka.has_sorted_indices and Ka.nnz == ref.nnz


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


@pytest.mark.parametrize("k,kind", [(3, "tri"), (4, "quad")])
def test_soa_stiffness_components_equal_reference_matrices(k, kind):
    rng = np.random.default_rng(3)
    m = 60
    cur = _random_elements(k, m, rng)
    D = fem.plane_stress(0.3)
    comp = kernels.stiffness(kind, cur[..., 0].T.copy(), cur[..., 1].T.copy(), D)
    k5 = fem.element_stiffness(kind, cur, D).reshape(m, k, 2, k, 2)
    scale = np.abs(k5).max()
    assert sorted(comp) == [(0, 0), (0, 1), (1, 1)]  # (1, 0) is the transpose of (0, 1)
    for a, b in comp:
        assert np.abs(k5[:, :, a, :, b].transpose(1, 2, 0) - comp[(a, b)]).max() < 1e-13 * scale
    assert np.abs(k5[:, :, 1, :, 0] - k5[:, :, 0, :, 1].transpose(0, 2, 1)).max() < 1e-13 * scale


def test_cholmod_openmp_is_serial_only_inside_the_factorisation(monkeypatch):
    """``linalg.serial_openmp`` sets GNU OpenMP's max-active-levels to 0 inside (nested
    blocks too) and restores it afterwards, also after an exception; a blank factorised
    with CHOLMOD's OpenMP team is the same as with the serial loops."""
    from rreo_core import flatten
    from rreo_core.numerics import linalg
    from surfaces import spherical_cap

    if linalg.backend_name() != "cholmod":
        pytest.skip("scikit-sparse (CHOLMOD) is not installed: nothing to serialise")
    mesh = spherical_cap(n=40)
    a = flatten(mesh)  # loads CHOLMOD, and with it libgomp
    gomp = linalg._libgomp()
    if gomp is None:
        pytest.skip("this CHOLMOD does not use GNU OpenMP")
    monkeypatch.setattr(linalg, "cpu_count", lambda: 2)
    before = gomp.omp_get_max_active_levels()
    assert before > 0
    with linalg.serial_openmp():
        assert gomp.omp_get_max_active_levels() == 0
        with linalg.serial_openmp():
            assert gomp.omp_get_max_active_levels() == 0
        assert gomp.omp_get_max_active_levels() == 0
    assert gomp.omp_get_max_active_levels() == before
    with pytest.raises(RuntimeError):
        with linalg.serial_openmp():
            raise RuntimeError
    assert gomp.omp_get_max_active_levels() == before
    monkeypatch.setenv("RREO_CHOLMOD_OPENMP", "1")  # CHOLMOD's own team of threads
    b = flatten(mesh)
    assert gomp.omp_get_max_active_levels() == before
    assert a.iterations == b.iterations
    assert np.allclose(a.uv, b.uv, rtol=0, atol=1e-9 * 200)


def test_numpy_blas_is_single_threaded_only_inside_flatten(monkeypatch):
    """``linalg.serial_numpy_blas`` puts numpy's own OpenBLAS on one thread inside (nested
    blocks too) and restores its thread count afterwards, also after an exception; flatten
    runs inside it and leaves the count as it found it."""
    from rreo_core import flatten
    from rreo_core.numerics import linalg
    from surfaces import saddle as saddle_mesh

    fns = linalg._numpy_openblas()
    if fns is None:
        pytest.skip("numpy here does not bundle an OpenBLAS whose threads can be set")
    get, set_ = fns
    orig = get()
    set_(2)
    try:
        if get() != 2:
            pytest.skip("numpy's OpenBLAS cannot run two threads here")
        seen = []
        real = linalg.factorize_spd

        def spy(A, ordering="amd"):
            seen.append(get())
            return real(A, ordering=ordering)

        monkeypatch.setattr(linalg, "factorize_spd", spy)
        flatten(saddle_mesh("mixed", n=12))
        assert seen and set(seen) == {1}
        assert get() == 2
        with linalg.serial_numpy_blas():
            assert get() == 1
            with linalg.serial_numpy_blas():
                assert get() == 1
            assert get() == 1
        assert get() == 2
        with pytest.raises(RuntimeError):
            with linalg.serial_numpy_blas():
                raise RuntimeError
        assert get() == 2
    finally:
        set_(orig)
