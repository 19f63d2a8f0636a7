"""rreo_core.numerics.krylov: the scalar part of K and the (deflated) preconditioned CG."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from rreo_core import fem
from rreo_core.numerics import krylov, linalg
from surfaces import saddle


def _stiffness(mesh, angle=0.0, nu=0.3):
    """K of the mesh's x, y positions turned by ``angle`` (a flat map), from the public kernels."""
    c, s = np.cos(angle), np.sin(angle)
    P = mesh.vertices[:, :2] @ np.array([[c, s], [-s, c]])
    blocks = [el for _, el, _ in mesh.element_blocks()]
    comps = []
    for name, el, _ in mesh.element_blocks():
        X, Y = np.ascontiguousarray(P[el.T, 0]), np.ascontiguousarray(P[el.T, 1])
        comps.append(fem.stiffness(name, X, Y, fem.plane_stress(nu)))
    return fem.Assembler(mesh.n_vertices, blocks).assemble_components(comps)


def test_scalar_part_is_the_rotation_invariant_half_trace_of_k():
    mesh = saddle("mixed", n=12)
    K0, K1 = _stiffness(mesh), _stiffness(mesh, angle=0.7)
    assert abs(K0 - K1).max() > 1e-2 * abs(K0).max()  # K itself turns with the part
    S0, S1 = krylov.scalar_part(K0), krylov.scalar_part(K1)
    assert S0.shape == (mesh.n_vertices, mesh.n_vertices) and S0.has_sorted_indices
    assert abs(S0 - S1).max() < 1e-12 * abs(S0).max()
    dense = K0.toarray()
    assert np.allclose(S0.toarray(), 0.5 * (dense[0::2, 0::2] + dense[1::2, 1::2]), rtol=0, atol=1e-14)
    assert abs(S0 - S0.T).max() == 0.0
    assert np.abs(S0 @ np.ones(mesh.n_vertices)).max() < 1e-12 * abs(S0).max()  # a Laplacian: constants free


def test_scalar_part_refuses_a_pattern_without_full_vertex_blocks():
    A = np.eye(4)
    A[0, 2] = A[2, 0] = 0.5  # x of vertex 0 with x of vertex 1, no y-y twin
    with pytest.raises(ValueError):
        krylov.scalar_part(sp.csr_matrix(A))


def _pinned_problem(nu=0.3):
    mesh = saddle("tri", n=20)
    K = _stiffness(mesh, nu=nu)
    a = 0
    b = mesh.n_vertices - 1
    S = linalg.pin(krylov.scalar_part(K), [a])
    S2 = linalg.pin(krylov.scalar_part(K), [a, b])  # y of b held: x with S, y with S2
    K = linalg.pin(K, [2 * a, 2 * a + 1, 2 * b + 1])
    fS, fS2 = spla.splu(S.tocsc()), spla.splu(S2.tocsc())

    def precond(r):
        r = r.reshape(-1, 2)
        return np.stack([fS.solve(r[:, 0].copy()), fS2.solve(r[:, 1].copy())], axis=1).ravel()

    rhs = np.random.default_rng(1).normal(size=K.shape[0])
    rhs[[2 * a, 2 * a + 1, 2 * b + 1]] = 0.0
    return K, precond, rhs


@pytest.mark.parametrize("rtol", [1e-2, 1e-6])
def test_pcg_solves_the_pinned_stiffness_to_its_tolerance(rtol):
    K, precond, rhs = _pinned_problem()
    exact = spla.spsolve(K.tocsc(), rhs)
    x, its, ok = krylov.pcg(K.dot, precond, rhs, rtol, 200)
    assert ok and 0 < its < 200
    e = x - exact
    err = np.sqrt(e @ (K @ e)) / np.sqrt(exact @ (K @ exact))  # energy norm
    assert err < 3 * rtol
    r = rhs - K @ x
    assert np.sqrt(r @ precond(r)) <= rtol * np.sqrt(rhs @ precond(rhs)) * (1 + 1e-12)


def test_deflation_finds_its_space_exactly_and_saves_iterations():
    K, precond, rhs = _pinned_problem()
    exact = spla.spsolve(K.tocsc(), rhs)
    x, its, ok = krylov.pcg(K.dot, precond, rhs, 1e-8, 200, W=[exact], AW=[K @ exact])
    assert ok and its == 0 and np.abs(x - exact).max() < 1e-10 * np.abs(exact).max()
    _, plain, _ = krylov.pcg(K.dot, precond, rhs, 1e-8, 200)
    # the slowest eigenvectors of the preconditioned operator, deflated, take their iterations with them
    Kd, Md = K.toarray(), np.linalg.inv(np.column_stack([precond(e) for e in np.eye(K.shape[0])]))
    free = np.abs(rhs) > 0
    import scipy.linalg as sl

    w, V = sl.eigh(Kd[np.ix_(free, free)], 0.5 * (Md + Md.T)[np.ix_(free, free)])
    W = []
    for v in V[:, :3].T:  # the three lowest
        full = np.zeros(K.shape[0])
        full[free] = v
        W.append(full)
    _, deflated, ok = krylov.pcg(K.dot, precond, rhs, 1e-8, 200, W=W, AW=[K @ v for v in W])
    assert ok and deflated < plain


def test_pcg_reports_non_convergence_and_breakdown():
    K, precond, rhs = _pinned_problem(nu=0.9)
    x, its, ok = krylov.pcg(K.dot, precond, rhs, 1e-12, 2)
    assert not ok and its == 2
    indefinite = (K - 1e3 * sp.identity(K.shape[0])).tocsr()
    _, _, ok = krylov.pcg(indefinite.dot, precond, rhs, 1e-12, 50)
    assert not ok
    x, its, ok = krylov.pcg(K.dot, precond, np.zeros_like(rhs), 1e-3, 10)
    assert ok and its == 0 and not x.any()
