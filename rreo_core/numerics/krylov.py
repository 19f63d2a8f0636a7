"""The step solve by conjugate gradients, preconditioned by the factor of one scalar stiffness.

A sparse Cholesky of the interleaved 2n x 2n stiffness K (2 x 2 blocks per vertex pair)
costs about 8 times the flops of one n x n matrix with the same graph, and its factor holds
4 times the nonzeros.  Where the only factorisation available is scipy's SuperLU (the plain
install), that difference dominates a run: one factorisation of K is most of its time.

For an isotropic linear-elastic element the sum of the xx and yy blocks of its stiffness,
``k_xx + k_yy``, is ``(lambda + 3 mu)`` times its scalar stiffness Laplacian (the trace of
the strain energy), whatever the element's orientation.  So ``M = I_2 (x) S`` with
``S = (K_xx + K_yy) / 2`` is a rotation-invariant preconditioner of K: on the continuum its
generalised eigenvalues are ``2 mu / (lambda + 3 mu)`` (divergence-free fields) and
``2 (lambda + 2 mu) / (lambda + 3 mu)`` (curl-free fields), a condition number of
``(lambda + 2 mu) / mu = 2 / (1 - nu)`` in plane stress (2.9 at nu 0.3, 20 at nu 0.9).
One factorisation of S and one two-column solve per CG iteration replace the
factorisation of K; :func:`pcg` solves ``K q = F`` to a relative tolerance.  The solver's
fixed point ``F_in = 0`` does not depend on how accurately each step is solved.

Both functions are plain numpy/scipy: a Python loop over CG iterations (tens), never over
vertices or entries.  Dot products are ``einsum`` (numpy's BLAS ``dot`` would wake its worker
threads, which then compete with the sparse solves' for the cores).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def scalar_part(K: sp.csr_matrix) -> sp.csr_matrix:
    """``(K_xx + K_yy) / 2`` of an interleaved stiffness (DOFs ``2 i``, ``2 i + 1`` of vertex ``i``).

    ``K`` is CSR with sorted indices whose pattern is made of full 2 x 2 vertex blocks (as
    :class:`rreo_core.fem.Assembler` builds it): the xx entries (even row, even column) and
    the yy entries (odd row, odd column) then have the same pattern, in the same order.

    Returns
    -------
    (n, n) CSR matrix with sorted indices, its diagonal in the pattern.
    """
    K = sp.csr_matrix(K)
    N = K.shape[0]
    odd_row = np.repeat((np.arange(N) & 1).astype(bool), np.diff(K.indptr))
    odd_col = (K.indices & 1).astype(bool)
    xx = ~odd_row & ~odd_col
    yy = odd_row & odd_col
    if int(xx.sum()) != int(yy.sum()):
        raise ValueError("scalar_part needs a stiffness made of full 2 x 2 vertex blocks")
    n = N // 2
    indptr = np.zeros(n + 1, dtype=K.indptr.dtype)
    np.cumsum(np.diff(K.indptr)[0::2] // 2, out=indptr[1:])
    S = sp.csr_matrix((0.5 * (K.data[xx] + K.data[yy]), K.indices[xx] // 2, indptr), shape=(n, n))
    S.has_sorted_indices = True
    return S


def dot(u: np.ndarray, v: np.ndarray) -> float:
    """``u . v`` of two vectors, without BLAS threads."""
    return float(np.einsum("i,i->", u, v))


def pcg(matvec, precond, b: np.ndarray, rtol: float, maxiter: int, W=None, AW=None):
    """Preconditioned conjugate gradients for an SPD system ``A x = b``, optionally deflated.

    With a deflation space ``W`` the solution's component in ``span(W)`` is found exactly (a
    Galerkin solve of ``W^T A W``) and every search direction is kept A-orthogonal to ``W``
    (Saad, Yeung, Erhel and Guyomarc'h 2000): eigenvectors of ``M^-1 A`` that ``W`` contains
    no longer slow the iteration, and earlier solutions of the same ``A`` in ``W`` make a
    good start.

    Parameters
    ----------
    matvec, precond : callable (N,) -> (N,)
        ``A v`` and ``M^-1 v`` (M symmetric positive definite).
    b : (N,) float
    rtol : float
        Stop when the residual in the preconditioner's norm, ``sqrt(r^T M^-1 r)``, is below
        ``rtol`` times that of ``b`` (for a good M, close to the relative error in the energy
        norm of A).
    maxiter : int
    W, AW : list of (N,) float, optional
        The deflation space and ``A`` times each of its vectors.

    Returns
    -------
    x : (N,) float
    iterations : int
    converged : bool
    """
    b = np.asarray(b, dtype=np.float64)
    W = list(W or [])
    AW = list(AW or [])
    zb = precond(b)
    target = rtol * rtol * dot(b, zb)
    if target == 0.0:
        return np.zeros_like(b), 0, True
    if W:
        E = np.array([[dot(w, aw) for aw in AW] for w in W])  # k x k, k small
        Einv = np.linalg.pinv(0.5 * (E + E.T), rcond=1e-12)

        def deflate(v):  # v - W E^-1 (AW)^T v: A-orthogonal to span(W)
            c = Einv @ np.array([dot(aw, v) for aw in AW])
            for ci, w in zip(c, W):  # k vectors
                v -= ci * w
            return v

        c = Einv @ np.array([dot(w, b) for w in W])
        x = np.zeros_like(b)
        for ci, w in zip(c, W):
            x += ci * w
        r = b - matvec(x)
        z = precond(r)
    else:
        deflate = None
        x = np.zeros_like(b)
        r = b.copy()
        z = zb
    rz = dot(r, z)
    if rz <= target:
        return x, 0, True
    p = deflate(z.copy()) if deflate else z.copy()
    for it in range(1, maxiter + 1):  # CG iterations
        Ap = matvec(p)
        pAp = dot(p, Ap)
        if not pAp > 0.0:  # breakdown: A not positive definite along p
            return x, it, False
        alpha = rz / pAp
        x += alpha * p  # in place: no temporaries of N beyond alpha * p
        r -= alpha * Ap
        z = precond(r)
        rz_new = dot(r, z)
        if rz_new <= target:
            return x, it, True
        p *= rz_new / rz
        p += deflate(z) if deflate else z
        rz = rz_new
    return x, maxiter, False
