"""Sparse factorisations: CHOLMOD when scikit-sparse is installed, SuperLU otherwise.

The stiffness and LSCM systems are symmetric positive definite once their rigid modes are
pinned.  SuperLU is given a symmetric ordering (``MMD_AT_PLUS_A`` with ``SymmetricMode``
and no pivoting threshold), about twice as fast as its default on these systems
(measured in ENVIRONMENT.md); CHOLMOD (optional extra ``rreo[fast]``) is faster again.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import os
import threading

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


#: CHOLMOD 3.x runs a few loops of its supernodal factorisation in OpenMP with a fixed team
#: of this many threads (``CHOLMOD_OMP_NUM_THREADS``), whatever ``OMP_NUM_THREADS`` says.
CHOLMOD_OMP_THREADS = 4


class _HeldSetting:
    """A process-wide integer setting held at a value while any block lasts.

    Blocks nest, also across threads: the outermost one saves the setting and sets it, and
    restores the saved value when it ends, also after an exception.
    """

    def __init__(self):
        self._lock = threading.Lock()
        self._depth = 0
        self._saved = None

    @contextlib.contextmanager
    def hold(self, get, set_, value):
        with self._lock:
            self._depth += 1
            if self._depth == 1:
                self._saved = get()
                set_(value)
        try:
            yield
        finally:
            with self._lock:
                self._depth -= 1
                if self._depth == 0:
                    set_(self._saved)


_omp_levels = _HeldSetting()
_np_blas_threads = _HeldSetting()


def _libgomp():
    """GNU OpenMP's runtime if this process has already loaded it (CHOLMOD links it), else None."""
    try:
        lib = ctypes.CDLL("libgomp.so.1", mode=os.RTLD_NOLOAD | ctypes.RTLD_GLOBAL)
        lib.omp_get_max_active_levels.restype = ctypes.c_int
        lib.omp_set_max_active_levels.argtypes = [ctypes.c_int]
        return lib
    except (OSError, AttributeError):  # not loaded, not GNU OpenMP, or not Linux
        return None


def cpu_count() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def serial_openmp():
    """Run the OpenMP parallel regions started inside the block on one thread, when this
    machine has fewer cores than CHOLMOD's fixed team (:data:`CHOLMOD_OMP_THREADS`).

    Four threads on two cores made CHOLMOD's assembly loops wait on each other (1.2 M futex
    calls in one 1e6-element factorisation): measured here, the factorisation of the 1e5
    triangle K 0.30-0.37 -> 0.19 s in a fresh process, 0.22 -> 0.15 s warm; of the 1e6 mixed K
    4.7 -> 3.9 s warm.  Sets GNU OpenMP's max-active-levels to 0 for the block (the setting is
    process-wide; it is restored afterwards, and blocks nest).  ``RREO_CHOLMOD_OPENMP=1``
    leaves OpenMP alone.
    """
    lib = None
    if cpu_count() < CHOLMOD_OMP_THREADS and os.environ.get("RREO_CHOLMOD_OPENMP", "") != "1":
        lib = _libgomp()
    if lib is None:
        return contextlib.nullcontext()
    return _omp_levels.hold(lib.omp_get_max_active_levels, lib.omp_set_max_active_levels, 0)


_np_blas = None  # (get, set) of numpy's own OpenBLAS, False when there is none to find


def _numpy_openblas():
    """``(get_num_threads, set_num_threads)`` of the OpenBLAS bundled in numpy's wheel, or None."""
    global _np_blas
    if _np_blas is None:
        _np_blas = False
        try:
            libdir = os.path.realpath(os.path.join(os.path.dirname(np.__file__), os.pardir, "numpy.libs"))
            with open("/proc/self/maps") as fh:  # the copy numpy has loaded (Linux)
                paths = {ln.split()[-1] for ln in fh if "openblas" in ln and libdir in ln}
            names = [(p, f) for p in sorted(paths)  # one library, by one of two names
                     for f in ("scipy_openblas_{}_num_threads64_", "openblas_{}_num_threads64_")]
            for path, name in names:
                lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD)
                if hasattr(lib, name.format("get")) and hasattr(lib, name.format("set")):
                    get, set_ = getattr(lib, name.format("get")), getattr(lib, name.format("set"))
                    get.restype = ctypes.c_int
                    set_.argtypes = [ctypes.c_int]
                    _np_blas = (get, set_)
                    break
        except (OSError, AttributeError):  # not Linux, no wheel OpenBLAS
            _np_blas = False
    return _np_blas or None


def serial_numpy_blas():
    """numpy's own BLAS on one thread inside the block (restored afterwards; blocks nest).

    The solver's only numpy BLAS calls are the Q4 kernels' (4 x 4) @ (4, m) products, as fast
    on one thread as on two at the sizes it calls them (the local step is threaded over
    element ranges itself), while a second BLAS thread, once woken, spins on the core the
    other threads and CHOLMOD's BLAS need: measured on the 1e5 mixed cap, a whole flatten
    1.35 -> 1.16 s (median of 5).  The setting is process-wide while the block lasts.
    """
    fns = _numpy_openblas()
    if fns is None:
        return contextlib.nullcontext()
    return _np_blas_threads.hold(*fns, 1)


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
            with serial_openmp():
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


@contextlib.contextmanager
def no_numpy_hugepages():
    """numpy's arrays made inside the block are not advised to use transparent huge pages."""
    try:
        from numpy._core.multiarray import _set_madvise_hugepage
    except ImportError:  # numpy < 2
        try:
            from numpy.core.multiarray import _set_madvise_hugepage
        except ImportError:
            _set_madvise_hugepage = None
    if _set_madvise_hugepage is None:
        yield
        return
    old = _set_madvise_hugepage(False)
    try:
        yield
    finally:
        _set_madvise_hugepage(old)
