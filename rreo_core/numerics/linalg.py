"""Sparse factorisations: CHOLMOD when scikit-sparse is installed, SuperLU otherwise.

The stiffness and LSCM systems are symmetric positive definite once their rigid modes are
pinned.  SuperLU is given a symmetric ordering (``MMD_AT_PLUS_A`` with ``SymmetricMode``
and no pivoting threshold), about twice as fast as its default on these systems
(measured in ENVIRONMENT.md); CHOLMOD (optional extra ``rreo[fast]``) is faster again.
"""

from __future__ import annotations

import logging
import os

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

log = logging.getLogger(__name__)

#: Environment variable forcing a backend: "cholmod", "superlu" (default: best available).
BACKEND_ENV = "RREO_SOLVER"


def _cholmod():
    if os.environ.get(BACKEND_ENV, "").lower() == "superlu":
        return None
    try:
        from sksparse.cholmod import cholesky  # type: ignore
    except Exception:  # pragma: no cover - optional extra
        return None
    return cholesky


def cpu_count() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def backend_name() -> str:
    """Name of the SPD backend that :func:`factorize_spd` uses here."""
    return "cholmod" if _cholmod() is not None else "superlu"


def factorize_spd(A: sp.spmatrix, ordering: str = "amd"):
    """Factorise a sparse symmetric positive definite matrix; return ``solve(b)``.

    A CSR matrix is passed on as the CSC matrix of the same arrays (its transpose, which
    for a symmetric matrix is itself): no conversion copy.  ``ordering="natural"`` keeps
    the given order (the caller has ordered the matrix, e.g. by nested dissection); it
    applies to CHOLMOD, SuperLU always orders by ``MMD_AT_PLUS_A``.
    """
    if sp.isspmatrix_csr(A):
        A = sp.csc_matrix((A.data, A.indices, A.indptr), shape=A.shape)
    else:
        A = sp.csc_matrix(A)
    chol = _cholmod()
    if chol is not None:
        # default AMD: CHOLMOD's METIS / NESDIS give less fill on these 2D-mesh systems but
        # cost more to order than they save; the solver orders K itself (rreo_core.numerics.ordering)
        # and passes "natural"
        try:
            return chol(A, ordering_method=ordering)
        except Exception as exc:  # CholmodNotPositiveDefiniteError on degenerate input
            log.info("CHOLMOD failed (%s): falling back to LU with pivoting", exc)
            return factorize_general(A)
    try:
        lu = spla.splu(
            A,
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
    except RuntimeError as exc:  # a zero pivot without pivoting: use the pivoting LU
        log.info("symmetric-mode SuperLU failed (%s): falling back to LU with pivoting", exc)
        return factorize_general(A)
    return lu.solve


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
