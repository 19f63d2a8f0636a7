"""rreo_core.fem (eq. 5-7): the fast kernels against the textbook oracles, the element
stiffness's null space, the patch test, and exact assembly."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import oracles
from rreo_core import SurfaceMesh, fem, local
from rreo_core.errors import InputError
from rreo_core.numerics.linalg import pin
from surfaces import grid_quads, saddle


def _rot(a):
    return np.stack([np.stack([np.cos(a), -np.sin(a)], -1), np.stack([np.sin(a), np.cos(a)], -1)], -2)


def _soa(x):
    """(m, k, 2) -> (k, m) x and y."""
    return np.ascontiguousarray(x[..., 0].T), np.ascontiguousarray(x[..., 1].T)


def _matrices(kind, x, D):
    """The fast kernel's component blocks as (m, 2k, 2k) matrices with interleaved DOFs."""
    comp = fem.stiffness(kind, *_soa(x), D)
    m, k = x.shape[:2]
    k5 = np.empty((m, k, 2, k, 2))
    for (a, b), c in comp.items():
        k5[:, :, a, :, b] = c.transpose(2, 0, 1)
    k5[:, :, 1, :, 0] = comp[(0, 1)].transpose(2, 1, 0)  # (1, 0) is the transpose of (0, 1)
    return k5.reshape(m, 2 * k, 2 * k)


def _random_elements(k, m, rng):
    """(m, k, 2) random triangles, or convex quads near the unit square."""
    if k == 3:
        return rng.normal(size=(m, 3, 2))
    return np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) + rng.uniform(-0.2, 0.2, size=(m, 4, 2))


def test_oracle_shape_derivatives_are_the_kernels():
    assert np.allclose(oracles._DN, fem.Q4_DN, rtol=0, atol=1e-15)


def test_plane_stress_rejects_nu_out_of_range():
    for nu in (-1.0, 1.0, -1.5):
        with pytest.raises(InputError):
            fem.plane_stress(nu)


@pytest.mark.parametrize("k,kind", [(3, "tri"), (4, "quad")])
def test_forces_equal_reference(k, kind):
    rng = np.random.default_rng(7)
    m = 400
    cur = _random_elements(k, m, rng)
    rest = cur + rng.normal(scale=0.05, size=cur.shape)
    rest -= rest.mean(axis=1, keepdims=True)
    D = fem.plane_stress(0.3)
    aligned, _ = oracles.register(rest, cur)
    q_ref = aligned - cur
    f_ref = oracles.element_forces(kind, cur, q_ref, D)
    X, Y = _soa(cur)
    vx, vy = _soa(rest)
    Rx, Ry = local.registered(vx, vy, X, Y, *local.rigid_rotation(vx, vy, X, Y))
    qx, qy = Rx - X, Ry - Y
    assert np.allclose(np.stack([qx.T, qy.T], -1), q_ref, atol=1e-12)
    fx, fy = fem.forces(kind, X, Y, qx, qy, D)
    assert np.allclose(np.stack([fx.T, fy.T], -1), f_ref, atol=1e-11)
    # and the forces equal k @ q with the explicit stiffness matrices
    kmat = oracles.element_stiffness(kind, cur, D)
    f_mat = np.einsum("mij,mj->mi", kmat, q_ref.reshape(m, -1)).reshape(m, k, 2)
    assert np.allclose(f_ref, f_mat, atol=1e-11)


@pytest.mark.parametrize("k,kind", [(3, "tri"), (4, "quad")])
def test_fused_residual_forces_equal_register_then_forces(k, kind):
    # the solver's fused local step (no explicit q) against the reference registration
    # followed by the forces of the explicit q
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
    X, Y = _soa(cur)
    vx, vy = _soa(rest)
    aligned, R = oracles.register(rest, cur)
    qx, qy = (aligned[..., 0] - cur[..., 0]).T, (aligned[..., 1] - cur[..., 1]).T
    c, s = R[:, 0, 0], R[:, 1, 0]
    fx, fy = fem.forces(kind, X, Y, qx, qy, D)
    c2, s2 = local.rigid_rotation(vx, vy, X, Y)
    assert np.allclose(c2, c, atol=1e-14) and np.allclose(s2, s, atol=1e-14)
    gx, gy = fem.residual_forces(kind, X, Y, vx, vy, c2, s2, D)
    scale = np.abs(fx).max()
    assert np.abs(gx - fx).max() < 1e-10 * scale and np.abs(gy - fy).max() < 1e-10 * scale
    Rx, Ry = local.registered(vx, vy, X, Y, c2, s2)
    assert np.allclose(Rx - X, qx, atol=1e-12) and np.allclose(Ry - Y, qy, atol=1e-12)


@pytest.mark.parametrize("k,kind", [(3, "tri"), (4, "quad")])
def test_stiffness_components_equal_reference_matrices(k, kind):
    rng = np.random.default_rng(3)
    m = 60
    cur = _random_elements(k, m, rng)
    D = fem.plane_stress(0.3)
    comp = fem.stiffness(kind, *_soa(cur), D)
    k5 = oracles.element_stiffness(kind, cur, D).reshape(m, k, 2, k, 2)
    scale = np.abs(k5).max()
    assert sorted(comp) == [(0, 0), (0, 1), (1, 1)]  # (1, 0) is the transpose of (0, 1)
    for a, b in comp:
        assert np.abs(k5[:, :, a, :, b].transpose(1, 2, 0) - comp[(a, b)]).max() < 1e-13 * scale
    assert np.abs(k5[:, :, 1, :, 0] - k5[:, :, 0, :, 1].transpose(0, 2, 1)).max() < 1e-13 * scale


@pytest.mark.parametrize("kind", ["tri", "quad"])
@pytest.mark.parametrize("nu", [0.0, 0.3, 0.49, 0.9])
@pytest.mark.parametrize("impl", ["fast", "oracle"])
def test_element_stiffness_symmetric_psd_with_three_zero_modes(kind, nu, impl):
    rng = np.random.default_rng(4)
    D = fem.plane_stress(nu)
    if kind == "tri":
        x = rng.normal(size=(50, 3, 2))
        a = (x[:, 1, 0] - x[:, 0, 0]) * (x[:, 2, 1] - x[:, 0, 1]) - (x[:, 2, 0] - x[:, 0, 0]) * (x[:, 1, 1] - x[:, 0, 1])
        x[a < 0] = x[a < 0][:, ::-1]
    else:  # random convex quads: perturbed squares
        base = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
        x = (base + rng.uniform(-0.2, 0.2, size=(50, 4, 2))) * rng.uniform(0.1, 10, size=(50, 1, 1))
    k = _matrices(kind, x, D) if impl == "fast" else oracles.element_stiffness(kind, x, D)
    assert np.allclose(k, np.swapaxes(k, 1, 2), atol=1e-12 * np.abs(k).max())
    w = np.linalg.eigvalsh(k)
    wmax = w[:, -1:]
    zero = np.abs(w) < 1e-10 * wmax
    assert np.all(zero.sum(axis=1) == 3)
    assert np.all(w > -1e-10 * wmax)
    # the zero modes are the rigid motions of the element
    nn = x.shape[1]
    for m in range(0, 50, 7):
        km = k[m]
        c = x[m] - x[m].mean(axis=0)
        tx = np.tile([1.0, 0.0], nn)
        ty = np.tile([0.0, 1.0], nn)
        rot = np.stack([-c[:, 1], c[:, 0]], axis=1).ravel()
        for mode in (tx, ty, rot):
            assert np.abs(km @ mode).max() < 1e-10 * np.abs(km).max() * max(1.0, np.abs(mode).max())


def test_rotated_stiffness_equals_stiffness_of_rotated_element():
    rng = np.random.default_rng(5)
    D = fem.plane_stress(0.3)
    x = np.array([[0, 0], [2, 0.1], [2.2, 1.4], [-0.1, 1.0]], float)[None].repeat(20, 0)
    R = _rot(rng.uniform(-3, 3, 20))
    xr = np.einsum("mab,mkb->mka", R, x)
    assert np.allclose(oracles.rotate_stiffness(oracles.q4_stiffness(x, D), R), oracles.q4_stiffness(xr, D), atol=1e-12)
    assert np.allclose(oracles.rotate_stiffness(_matrices("quad", x, D), R), _matrices("quad", xr, D), atol=1e-12)


def test_constant_strain_patch_test_mixed_mesh():
    """A linear displacement imposed on the boundary is reproduced exactly inside (tri + quad)."""
    rng = np.random.default_rng(6)
    n = 6
    g = np.linspace(0, 1, n + 1)
    X, Y = np.meshgrid(g, g)
    P = np.stack([X.ravel(), Y.ravel()], axis=1)
    interior = (P[:, 0] > 0) & (P[:, 0] < 1) & (P[:, 1] > 0) & (P[:, 1] < 1)
    P[interior] += rng.uniform(-0.04, 0.04, size=(interior.sum(), 2))  # distorted elements
    Q = grid_quads(n, n)
    split = rng.random(len(Q)) < 0.5
    T = SurfaceMesh(np.column_stack([P, np.zeros(len(P))]), quads=Q[split]).triangulated().triangles
    Q = Q[~split]
    D = fem.plane_stress(0.3)
    asm = fem.Assembler(len(P), [T, Q])
    A = np.array([[0.013, -0.004], [0.007, 0.021]])
    u_exact = P @ A.T + np.array([0.3, -0.2])
    bdof = np.flatnonzero(np.repeat(~interior, 2))
    for K in (asm.assemble([oracles.cst_stiffness(P[T], D), oracles.q4_stiffness(P[Q], D)]),
              asm.assemble_components([fem.cst_stiffness(*_soa(P[T]), D), fem.q4_stiffness(*_soa(P[Q]), D)])):
        u = np.zeros(2 * len(P))
        u[bdof] = u_exact.ravel()[bdof]
        rhs = -(K @ u)
        rhs[bdof] = u[bdof]
        sol = spla.spsolve(pin(K, bdof).tocsc(), rhs)
        assert np.abs(sol - u_exact.ravel()).max() < 1e-12


def _coo_reference(blocks, ks, shape):
    rows, cols, vals = [], [], []
    for el, k in zip(blocks, ks):
        d = fem.element_dofs(el)
        rows.append(np.repeat(d, d.shape[1], 1).ravel())
        cols.append(np.tile(d, (1, d.shape[1])).ravel())
        vals.append(k.ravel())
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=shape).tocsr()


def test_node_level_assembler_equals_plain_coo_assembly():
    mesh = saddle("mixed", n=9)
    D = fem.plane_stress(0.3)
    x = mesh.vertices[:, :2]
    asm = fem.Assembler(mesh.n_vertices, [mesh.triangles, mesh.quads])
    kt = oracles.cst_stiffness(x[mesh.triangles], D)
    kq = oracles.q4_stiffness(x[mesh.quads], D)
    K = asm.assemble([kt, kq])
    ref = _coo_reference((mesh.triangles, mesh.quads), (kt, kq), K.shape)
    assert abs(K - ref).max() < 1e-14
    assert K.has_sorted_indices
    # the same K from the fast kernels' component blocks
    Kc = asm.assemble_components([fem.cst_stiffness(*_soa(x[mesh.triangles]), D), fem.q4_stiffness(*_soa(x[mesh.quads]), D)])
    assert abs(Kc - ref).max() < 1e-13 * abs(ref).max()
    # K is symmetric positive semi-definite with exactly three zero modes (the rigid motions)
    w = np.linalg.eigvalsh(K.toarray())
    assert np.sum(np.abs(w) < 1e-10 * w.max()) == 3
    assert w.min() > -1e-10 * w.max()
    # force scatter (eq. 7)
    f = [np.ones((len(mesh.triangles), 3, 2)), np.ones((len(mesh.quads), 4, 2))]
    F = asm.scatter_vector(f)
    valence = np.bincount(np.concatenate([mesh.triangles.ravel(), mesh.quads.ravel()]), minlength=mesh.n_vertices)
    assert np.allclose(F[0::2], valence) and np.allclose(F[1::2], valence)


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
            pairs, loc = m.node_pairs
            if node_map is not None:
                pairs = node_map[pairs]
            a = fem.Assembler(m.n_vertices, blocks, node_pairs=(pairs, loc))
            b = fem.Assembler(m.n_vertices, blocks)
            x = rng.normal(size=(m.n_vertices, 2))
            ks = [oracles.element_stiffness(name, x[el], D) for (name, _, _), el in zip(m.element_blocks(), blocks)]
            Ka, Kb = a.assemble(ks), b.assemble(ks)
            for arr in ("data", "indices", "indptr"):
                assert np.array_equal(getattr(Ka, arr), getattr(Kb, arr))
            ref = _coo_reference(blocks, ks, Ka.shape)
            assert abs(Ka - ref).max() < 1e-13 * abs(ref).max()
            # both blocks of a pair come from the same sums: K is symmetric to the bit
            assert abs(Ka - Ka.T).max() == 0.0
            assert Ka.has_sorted_indices and Ka.nnz == ref.nnz
