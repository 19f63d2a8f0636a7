"""Sparse factorisations: CHOLMOD when available (scikit-sparse or cvxopt), SuperLU otherwise.

The stiffness and LSCM systems are symmetric positive definite once their rigid modes are
pinned.  Three backends, the best available first (``RREO_SOLVER`` forces one):

- ``"cholmod"``: scikit-sparse's CHOLMOD (needs SuiteSparse's headers and a compiler to
  install: Debian's ``libsuitesparse-dev``);
- ``"cvxopt"``: the CHOLMOD (supernodal, with its own OpenBLAS) inside cvxopt's wheels, on
  Linux, macOS and Windows without a compiler (``pip install rreo[fast]``; cvxopt is
  GPL-3, so it is an extra, not a dependency of this LGPL package);
- ``"superlu"``: scipy's SuperLU, always there, given a symmetric ordering
  (``SymmetricMode`` and no pivoting threshold), about twice as fast as its default on
  these systems (measured in ENVIRONMENT.md).

Every backend takes ``ordering="natural"`` for a matrix the caller has ordered (the solver
orders K by nested dissection, :mod:`rreo_core.numerics.ordering`), else its own fill
reducing order (CHOLMOD's AMD, SuperLU's ``MMD_AT_PLUS_A``).
"""

from __future__ import annotations

import logging
import os

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

log = logging.getLogger(__name__)

#: Environment variable forcing a backend: "cholmod", "cvxopt", "superlu" (default: best available).
BACKEND_ENV = "RREO_SOLVER"
#: The backends, best first.
BACKENDS = ("cholmod", "cvxopt", "superlu")


def _forced() -> str:
    return os.environ.get(BACKEND_ENV, "").strip().lower()


def _cholmod():
    if _forced() not in ("", "cholmod"):
        return None
    try:
        from sksparse.cholmod import cholesky  # type: ignore
    except Exception:  # pragma: no cover - optional, built from source
        return None
    return cholesky


def _cvxopt():
    """cvxopt's ``(cholmod, matrix, spmatrix)``, or None when absent or not chosen."""
    if _forced() not in ("", "cvxopt"):
        return None
    try:
        from cvxopt import cholmod, matrix, spmatrix  # type: ignore
    except Exception:  # pragma: no cover - optional extra rreo[fast]
        return None
    return cholmod, matrix, spmatrix


def cpu_count() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def backend_name() -> str:
    """Name of the SPD backend that :func:`factorize_spd` uses here (one of BACKENDS)."""
    if _cholmod() is not None:
        return "cholmod"
    if _cvxopt() is not None:
        return "cvxopt"
    return "superlu"


def factorize_spd(A: sp.spmatrix, ordering: str = "amd"):
    """Factorise a sparse symmetric positive definite matrix; return ``solve(b)``.

    A CSR matrix is passed on as the CSC matrix of the same arrays (its transpose, which
    for a symmetric matrix is itself): no conversion copy.  ``ordering="natural"`` keeps
    the given order (the caller has ordered the matrix, e.g. by nested dissection);
    otherwise each backend applies its own fill-reducing order.  A matrix that turns out
    not to be positive definite (degenerate input) is factorised by LU with pivoting.
    """
    if sp.isspmatrix_csr(A):
        A = sp.csc_matrix((A.data, A.indices, A.indptr), shape=A.shape)
    else:
        A = sp.csc_matrix(A)
    natural = ordering == "natural"
    chol = _cholmod()
    if chol is not None:
        # default AMD: CHOLMOD's METIS / NESDIS give less fill on these 2D-mesh systems but
        # cost more to order than they save; the solver orders K itself and passes "natural"
        try:
            return chol(A, ordering_method=ordering)
        except Exception as exc:  # CholmodNotPositiveDefiniteError on degenerate input
            log.info("CHOLMOD failed (%s): falling back to LU with pivoting", exc)
            return factorize_general(A)
    cvx = _cvxopt()
    if cvx is not None:
        try:
            return _cvxopt_factor(cvx, A, natural)
        except ArithmeticError as exc:  # not positive definite
            log.info("cvxopt's CHOLMOD failed (%s): falling back to LU with pivoting", exc)
            return factorize_general(A)
    try:
        lu = spla.splu(
            A,
            permc_spec="NATURAL" if natural else "MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
    except RuntimeError as exc:  # a zero pivot without pivoting: use the pivoting LU
        log.info("symmetric-mode SuperLU failed (%s): falling back to LU with pivoting", exc)
        return factorize_general(A)
    return lu.solve


def _index_matrix(matrix, a: np.ndarray):
    """An integer cvxopt matrix of ``a`` (its 'i' type is a C long: 32 bits on Windows)."""
    try:
        return matrix(np.ascontiguousarray(a, dtype=np.dtype("l")), tc="i")
    except (TypeError, ValueError):  # pragma: no cover - a cvxopt build without that buffer format
        return matrix(a.tolist(), tc="i")


def _cvxopt_factor(cvx, A: sp.csc_matrix, natural: bool):
    """``solve(b)`` by cvxopt's CHOLMOD on the lower triangle of ``A``.

    The order is given (``p``) when ``natural``, so cvxopt's module-wide ``cholmod.options``
    (shared with anything else in the host process using cvxopt) are never changed.
    """
    cholmod, matrix, spmatrix = cvx
    n = A.shape[0]
    L = sp.tril(A, format="coo")
    M = spmatrix(matrix(np.ascontiguousarray(L.data, dtype=np.float64)), _index_matrix(matrix, L.row),
                 _index_matrix(matrix, L.col), (n, n))
    F = cholmod.symbolic(M, p=_index_matrix(matrix, np.arange(n)), uplo="L") if natural else \
        cholmod.symbolic(M, uplo="L")
    cholmod.numeric(M, F)

    def solve(b):
        b = np.asarray(b, dtype=np.float64)
        B = matrix(np.ascontiguousarray(b.reshape(n, -1)))
        cholmod.solve(F, B)
        return np.asarray(B).reshape(b.shape)

    return solve


def factorize_general(A: sp.spmatrix):
    """Factorise a sparse square (non-symmetric) matrix; return ``solve(b)``."""
    return spla.splu(sp.csc_matrix(A)).solve


def pin(A: sp.spmatrix, pinned: np.ndarray, inplace: bool = False) -> sp.csr_matrix:
    """``A`` with the rows and columns of ``pinned`` DOFs replaced by the identity.

    Solving the result with a zero right-hand side on ``pinned`` fixes those DOFs to zero
    without a penalty: the free block is exactly ``A[free][:, free]``.  With ``inplace``
    (a CSR matrix with sorted indices and its diagonal in the pattern, as the stiffness
    assembler makes) the values are changed where they are, without copies.
    """
    if inplace and sp.isspmatrix_csr(A) and A.has_sorted_indices:
        pinned = np.unique(np.asarray(pinned, dtype=np.int64))
        is_p = np.zeros(A.shape[0], dtype=bool)
        is_p[pinned] = True
        data, ind, ptr = A.data, A.indices, A.indptr
        diag = [ptr[p] + np.searchsorted(ind[ptr[p] : ptr[p + 1]], p) for p in pinned]  # a handful
        if all(d < ptr[p + 1] and ind[d] == p for d, p in zip(diag, pinned)):
            data[is_p[ind]] = 0.0  # pinned columns
            for p, d in zip(pinned, diag):  # pinned rows
                data[ptr[p] : ptr[p + 1]] = 0.0
                data[d] = 1.0
            return A
    A = sp.csr_matrix(A, copy=True)
    A.sum_duplicates()
    pinned = np.unique(np.asarray(pinned, dtype=np.int64))
    n = A.shape[0]
    is_p = np.zeros(n, dtype=bool)
    is_p[pinned] = True
    data = A.data
    data[is_p[A.indices]] = 0.0  # pinned columns
    for p in pinned:  # pinned rows (a handful)
        data[A.indptr[p] : A.indptr[p + 1]] = 0.0
    A.eliminate_zeros()
    return (A + sp.csr_matrix((np.ones(len(pinned)), (pinned, pinned)), shape=(n, n))).tocsr()


def solve_with(factor, b: np.ndarray) -> np.ndarray:
    x = factor(b)
    return np.asarray(x).reshape(b.shape)
