"""Plane-stress linear-elastic element stiffness (paper eq. 5-6) and sparse assembly (eq. 7).

Element stiffness matrices are computed for whole blocks at once: ``(m, 6, 6)`` for the
3-node constant-strain triangle (CST) and ``(m, 8, 8)`` for the 4-node isoparametric
quadrilateral (Q4) with 2x2 Gauss points.  Degrees of freedom are interleaved per node:
``(x0, y0, x1, y1, ...)``.  Young's modulus and thickness are constant factors that cancel
in ``K q = theta F`` and are set to 1.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .numerics.keysort import argsort_keys

#: Gauss points of the 2x2 rule on [-1, 1]^2 (weights are all 1).
_G = 1.0 / np.sqrt(3.0)
GAUSS_2X2 = np.array([[-_G, -_G], [_G, -_G], [_G, _G], [-_G, _G]])


def plane_stress(nu: float) -> np.ndarray:
    """(3, 3) plane-stress elasticity matrix D for E = 1 (Voigt order xx, yy, 2xy)."""
    if not (0.0 <= nu < 1.0):
        raise ValueError(f"Poisson's ratio must satisfy 0 <= nu < 1 (plane stress), got {nu}")
    c = 1.0 / (1.0 - nu * nu)
    return c * np.array([[1.0, nu, 0.0], [nu, 1.0, 0.0], [0.0, 0.0, 0.5 * (1.0 - nu)]])


def cst_stiffness(x: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Stiffness of constant-strain triangles.

    Parameters
    ----------
    x : (m, 3, 2) float
        Node positions of each triangle (the geometry the stiffness is built on).
    D : (3, 3) float
        Elasticity matrix.

    Returns
    -------
    (m, 6, 6) float
        ``k = A B^T D B`` (thickness 1); symmetric positive semi-definite with the three
        rigid-body modes of ``x`` as its null space (for a non-degenerate triangle).
    """
    x0, x1, x2 = x[:, 0], x[:, 1], x[:, 2]
    b = np.stack([x1[:, 1] - x2[:, 1], x2[:, 1] - x0[:, 1], x0[:, 1] - x1[:, 1]], axis=1)
    c = np.stack([x2[:, 0] - x1[:, 0], x0[:, 0] - x2[:, 0], x1[:, 0] - x0[:, 0]], axis=1)
    a2 = (x1[:, 0] - x0[:, 0]) * (x2[:, 1] - x0[:, 1]) - (x2[:, 0] - x0[:, 0]) * (x1[:, 1] - x0[:, 1])
    m = len(x)
    B = np.zeros((m, 3, 6))
    B[:, 0, 0::2] = b
    B[:, 1, 1::2] = c
    B[:, 2, 0::2] = c
    B[:, 2, 1::2] = b
    # B holds 2A * (true B); k = |A| B^T D B / (2A)^2 = B^T D B / (4 |A|)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = 1.0 / (2.0 * np.abs(a2))
    k = np.swapaxes(B, 1, 2) @ (D @ B)
    return k * scale[:, None, None]


def _q4_shape_derivatives():
    """(4 gauss, 2, 4) derivatives of the bilinear shape functions w.r.t. (xi, eta)."""
    xi, eta = GAUSS_2X2[:, 0], GAUSS_2X2[:, 1]
    sx = np.array([-1.0, 1.0, 1.0, -1.0])
    sy = np.array([-1.0, -1.0, 1.0, 1.0])
    dxi = 0.25 * sx[None, :] * (1.0 + sy[None, :] * eta[:, None])
    deta = 0.25 * sy[None, :] * (1.0 + sx[None, :] * xi[:, None])
    return np.stack([dxi, deta], axis=1)


_DN = _q4_shape_derivatives()


def q4_stiffness(x: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Stiffness of 4-node isoparametric quadrilaterals, 2x2 Gauss integration.

    Parameters
    ----------
    x : (m, 4, 2) float
        Node positions (cyclic order).
    D : (3, 3) float

    Returns
    -------
    (m, 8, 8) float
        Symmetric positive semi-definite, null space = the three rigid-body modes.
    """
    # Jacobian at each Gauss point: J[m, g] = dN[g] @ x[m]  -> (m, 4, 2, 2)
    J = np.einsum("gan,mnd->mgad", _DN, x)
    det = J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0]
    inv = np.empty_like(J)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv[..., 0, 0] = J[..., 1, 1] / det
        inv[..., 1, 1] = J[..., 0, 0] / det
        inv[..., 0, 1] = -J[..., 0, 1] / det
        inv[..., 1, 0] = -J[..., 1, 0] / det
    # physical derivatives dN/dx = inv(J) @ dN/dxi  -> (m, g, 2, 4)
    dNx = np.einsum("mgda,gan->mgdn", inv, _DN)
    m = len(x)
    B = np.zeros((m, 4, 3, 8))
    B[:, :, 0, 0::2] = dNx[:, :, 0]
    B[:, :, 1, 1::2] = dNx[:, :, 1]
    B[:, :, 2, 0::2] = dNx[:, :, 1]
    B[:, :, 2, 1::2] = dNx[:, :, 0]
    kg = np.swapaxes(B, 2, 3) @ ((D @ B) * np.abs(det)[:, :, None, None])
    return kg.sum(axis=1)


def cst_forces(x: np.ndarray, q: np.ndarray, D: np.ndarray) -> np.ndarray:
    """``k(x) q`` for constant-strain triangles without forming ``k`` (same numbers, O(m)).

    Parameters
    ----------
    x : (m, 3, 2) float
        Geometry the stiffness is built on.
    q : (m, 3, 2) float
        Nodal displacements.
    D : (3, 3) float

    Returns
    -------
    (m, 3, 2) float
        Nodal forces ``|A| B^T D B q``.
    """
    x0, x1, x2 = x[:, 0], x[:, 1], x[:, 2]
    b = np.stack([x1[:, 1] - x2[:, 1], x2[:, 1] - x0[:, 1], x0[:, 1] - x1[:, 1]], axis=1)
    c = np.stack([x2[:, 0] - x1[:, 0], x0[:, 0] - x2[:, 0], x1[:, 0] - x0[:, 0]], axis=1)
    a2 = (x1[:, 0] - x0[:, 0]) * (x2[:, 1] - x0[:, 1]) - (x2[:, 0] - x0[:, 0]) * (x1[:, 1] - x0[:, 1])
    u, v = q[..., 0], q[..., 1]
    exx = np.einsum("mi,mi->m", b, u)
    eyy = np.einsum("mi,mi->m", c, v)
    gxy = np.einsum("mi,mi->m", c, u) + np.einsum("mi,mi->m", b, v)
    # B holds 2A x the true B: stress from (2A) eps, forces |A| B^T sigma / (2A)^2
    sxx = D[0, 0] * exx + D[0, 1] * eyy
    syy = D[1, 0] * exx + D[1, 1] * eyy
    sxy = D[2, 2] * gxy
    with np.errstate(divide="ignore", invalid="ignore"):
        w = 1.0 / (2.0 * np.abs(a2))
    fx = (b * sxx[:, None] + c * sxy[:, None]) * w[:, None]
    fy = (c * syy[:, None] + b * sxy[:, None]) * w[:, None]
    return np.stack([fx, fy], axis=2)


def q4_forces(x: np.ndarray, q: np.ndarray, D: np.ndarray) -> np.ndarray:
    """``k(x) q`` for Q4 quadrilaterals (2x2 Gauss) without forming ``k``.

    Parameters
    ----------
    x, q : (m, 4, 2) float
    D : (3, 3) float

    Returns
    -------
    (m, 4, 2) float
    """
    J = np.einsum("gan,mnd->mgad", _DN, x)  # (m, g, 2, 2)
    det = J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        i00, i11 = J[..., 1, 1] / det, J[..., 0, 0] / det
        i01, i10 = -J[..., 0, 1] / det, -J[..., 1, 0] / det
    # dN/dx, dN/dy at every Gauss point: (m, g, 4)
    dx = i00[..., None] * _DN[None, :, 0, :] + i01[..., None] * _DN[None, :, 1, :]
    dy = i10[..., None] * _DN[None, :, 0, :] + i11[..., None] * _DN[None, :, 1, :]
    u, v = q[..., 0], q[..., 1]
    exx = np.einsum("mgn,mn->mg", dx, u)
    eyy = np.einsum("mgn,mn->mg", dy, v)
    gxy = np.einsum("mgn,mn->mg", dy, u) + np.einsum("mgn,mn->mg", dx, v)
    w = np.abs(det)
    sxx = (D[0, 0] * exx + D[0, 1] * eyy) * w
    syy = (D[1, 0] * exx + D[1, 1] * eyy) * w
    sxy = D[2, 2] * gxy * w
    fx = np.einsum("mgn,mg->mn", dx, sxx) + np.einsum("mgn,mg->mn", dy, sxy)
    fy = np.einsum("mgn,mg->mn", dy, syy) + np.einsum("mgn,mg->mn", dx, sxy)
    return np.stack([fx, fy], axis=2)


def element_forces(kind: str, x: np.ndarray, q: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Dispatch to :func:`cst_forces` or :func:`q4_forces`."""
    return cst_forces(x, q, D) if kind == "tri" else q4_forces(x, q, D)


def element_stiffness(kind: str, x: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Dispatch to :func:`cst_stiffness` (``"tri"``) or :func:`q4_stiffness` (``"quad"``)."""
    return cst_stiffness(x, D) if kind == "tri" else q4_stiffness(x, D)


def rotate_stiffness(k: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``Rb k Rb^T`` with ``Rb`` the block-diagonal of the (m, 2, 2) rotations ``R``.

    The stiffness of a rigidly rotated element: ``k(R x) = Rb k(x) Rb^T``.
    """
    m, d, _ = k.shape
    nn = d // 2
    k4 = k.reshape(m, nn, 2, nn, 2)
    return np.einsum("mab,mibjc,mdc->miajd", R, k4, R).reshape(m, d, d)


def element_dofs(elements: np.ndarray) -> np.ndarray:
    """(m, 2 * nodes) int: interleaved global DOF numbers of each element."""
    return np.stack([2 * elements, 2 * elements + 1], axis=2).reshape(len(elements), -1)


def element_node_pairs(n_vertices: int, element_blocks):
    """The undirected vertex pairs of the elements' corners (one ``np.unique``).

    Returns ``(pairs, local)`` as :class:`Assembler` takes them: ``pairs`` (p, 2) sorted and
    without repeats, ``local`` per block ``{(i, j): (m,) pair id}`` for local corners
    ``i < j``.  (The solver passes :attr:`rreo_core.mesh.SurfaceMesh.node_pairs` instead.)
    """
    n = np.int64(n_vertices)
    keys, slices, off = [], [], 0
    for el in element_blocks:
        m, k = el.shape
        sl = {}
        for i in range(k):  # local corner pairs, not elements
            for j in range(i + 1, k):
                keys.append(np.minimum(el[:, i], el[:, j]) * n + np.maximum(el[:, i], el[:, j]))
                sl[(i, j)] = slice(off, off + m)
                off += m
        slices.append(sl)
    key = np.concatenate(keys) if keys else np.zeros(0, dtype=np.int64)
    ukey, inv = np.unique(key, return_inverse=True)
    local = [{ij: inv[s] for ij, s in sl.items()} for sl in slices]
    return np.stack([ukey // n, ukey % n], axis=1), local


class Assembler:
    """Assembly with the sparsity pattern computed once, at node level.

    The pattern is found on node pairs: every vertex pair that shares an element is a 2x2
    block of K in each direction, plus the diagonal blocks.  ``assemble_components`` sums
    the element data per pair (one ``bincount`` per component, over the entries ``i <= j``
    of the element matrices for the symmetric xx and yy components) and writes every sum
    straight into the sorted CSR arrays, which are built once here.  Both blocks of a pair
    come from the same sums, so K is exactly symmetric.

    Parameters
    ----------
    n_vertices : int
    element_blocks : list of (m, k) int arrays
        Vertex ids of each element block (triangles, quads).
    node_pairs : (pairs, local), optional
        The undirected vertex pairs that share an element, in the labelling of
        ``element_blocks``: ``pairs`` (p, 2) without repeats, and per block a dict
        ``{(i, j): (m,) int}`` giving the pair id of the local corners ``i < j`` of every
        element (:attr:`rreo_core.mesh.SurfaceMesh.node_pairs` derives them from the edge
        table the topology check has already sorted).  Found by one sort when not given.
    """

    def __init__(self, n_vertices: int, element_blocks, node_pairs=None):
        n = int(n_vertices)
        self.n = 2 * n
        self.blocks = [np.asarray(el, dtype=np.int64) for el in element_blocks]
        pairs, local = node_pairs if node_pairs is not None else element_node_pairs(n, self.blocks)
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        lo = np.minimum(pairs[:, 0], pairs[:, 1])
        hi = np.maximum(pairs[:, 0], pairs[:, 1])
        p = len(pairs)
        self.n_pairs = p
        # node row r holds, in column order: its lower blocks (r, c < r), the diagonal
        # block, its upper blocks (r, c > r).  Each part is ordered by one sort of the pairs.
        nup = np.bincount(lo, minlength=n)
        nlow = np.bincount(hi, minlength=n)
        rowlen = nup + nlow + 1
        bptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(rowlen, out=bptr[1:])
        self.nnzb = int(bptr[-1])
        self.nnz = 4 * self.nnzb
        it = np.int32 if self.nnz < 2**31 - 1 else np.int64
        # first CSR position (row 2r) of every block, p0, and its row-(2r + 1) twin p1 =
        # p0 + 2 rowlen[r]; the block at block position k of node row r has p0 = 2 bptr[r] + 2 k
        self.indptr = np.empty(self.n + 1, dtype=it)
        self.indptr[0:-1:2] = 4 * bptr[:-1]
        self.indptr[1::2] = 4 * bptr[:-1] + 2 * rowlen
        self.indptr[-1] = self.nnz
        self.indices = np.empty(self.nnz, dtype=it)
        self._pos = {}

        def place(name, p0, row, col):
            """Keep the block positions (p0, p1) of ``name`` and write their DOF columns."""
            p1 = p0 + 2 * rowlen[row]
            c = (2 * col).astype(it)
            for q in (p0, p1):  # the two DOF rows of each block
                self.indices[q] = c
                self.indices[q + 1] = c + 1
            self._pos[name] = (p0.astype(it), p1.astype(it))

        ar = np.arange(p, dtype=np.int64)
        for name, row, col, first, count in (("up", lo, hi, bptr[:-1] + nlow + 1, nup), ("low", hi, lo, bptr[:-1], nlow)):
            order, _ = argsort_keys(row * np.int64(n) + col, n * n)
            r = row[order]
            start = np.zeros(n, dtype=np.int64)
            np.cumsum(count[:-1], out=start[1:])
            p0 = np.empty(p, dtype=np.int64)
            p0[order] = 2 * (bptr[r] + first[r] - start[r] + ar)
            del order, r, start
            place(name, p0, row, col)
        d = np.arange(n, dtype=np.int64)
        place("diag", 2 * (bptr[:-1] + bptr[:-1] + nlow), d, d)
        del lo, hi, pairs
        # per element block: the pair of every local corner pair i < j (in sorted (i, j)
        # order, so that the sums do not depend on how ``local`` was built) and whether the
        # element's corner i is the pair's lower vertex
        self._pair_of = []
        self._i_is_lo = []
        self._ij = []
        for el, loc in zip(self.blocks, local):
            keys = sorted(loc)
            self._ij.append(keys)
            self._pair_of.append(np.concatenate([np.asarray(loc[key], dtype=np.int64) for key in keys]) if keys else np.zeros(0, np.int64))
            self._i_is_lo.append(np.concatenate([el[:, i] < el[:, j] for i, j in keys]) if keys else np.zeros(0, bool))

    def assemble(self, k_blocks) -> sp.csr_matrix:
        """Sum the element matrices (list of (m, d, d), same order as the blocks) into CSR."""
        comps = []
        for el, k in zip(self.blocks, k_blocks):
            m, kk = el.shape
            k5 = k.reshape(m, kk, 2, kk, 2)
            comps.append({(a, b): k5[:, :, a, :, b].transpose(1, 2, 0) for a in (0, 1) for b in (0, 1)})
        return self.assemble_components(comps)

    def assemble_components(self, comp_blocks) -> sp.csr_matrix:
        """Assemble from component blocks ``{(a, b): (k, k, m)}`` (``rreo_core.kernels``).

        Only the (0, 0), (0, 1) and (1, 1) components are read (the element matrices are
        symmetric: their (1, 0) component is the transpose of (0, 1), and the (0, 0) and
        (1, 1) components are read on ``i <= j``).
        """
        p, nv = self.n_pairs, self.n // 2
        s00 = np.zeros(p)
        s11 = np.zeros(p)
        s01 = np.zeros(2 * p)  # per pair: (lower vertex x, upper vertex y), then (upper x, lower y)
        d00 = np.zeros(nv)
        d01 = np.zeros(nv)
        d11 = np.zeros(nv)
        for el, comp, keys, pid, lo_first in zip(self.blocks, comp_blocks, self._ij, self._pair_of, self._i_is_lo):
            c00, c01, c11 = comp[(0, 0)], comp[(0, 1)], comp[(1, 1)]
            corner = np.arange(el.shape[1])
            elT = el.T.ravel()
            d00 += np.bincount(elT, weights=c00[corner, corner].ravel(), minlength=nv)
            d01 += np.bincount(elT, weights=c01[corner, corner].ravel(), minlength=nv)
            d11 += np.bincount(elT, weights=c11[corner, corner].ravel(), minlength=nv)
            if not keys:
                continue
            ii = [i for i, _ in keys]
            jj = [j for _, j in keys]
            s00 += np.bincount(pid, weights=c00[ii, jj].ravel(), minlength=p)
            s11 += np.bincount(pid, weights=c11[ii, jj].ravel(), minlength=p)
            # c01[i, j] couples x of corner i with y of corner j: the (lo, hi) block's xy
            # entry when corner i is the lower vertex, else the (hi, lo) block's
            b = 2 * pid + ~lo_first
            s01 += np.bincount(b, weights=c01[ii, jj].ravel(), minlength=2 * p)
            b ^= 1
            s01 += np.bincount(b, weights=c01[jj, ii].ravel(), minlength=2 * p)
        data = np.empty(self.nnz)
        up0, up1 = self._pos["up"]
        lw0, lw1 = self._pos["low"]
        dg0, dg1 = self._pos["diag"]
        su, sl = s01[0::2], s01[1::2]  # (lo, hi) block xy; (hi, lo) block xy = (lo, hi) block yx
        for p0, p1, xy, yx in ((up0, up1, su, sl), (lw0, lw1, sl, su)):
            data[p0] = s00
            data[p0 + 1] = xy
            data[p1] = yx
            data[p1 + 1] = s11
        data[dg0] = d00
        data[dg0 + 1] = d01
        data[dg1] = d01
        data[dg1 + 1] = d11
        K = sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))
        K.has_sorted_indices = True  # block columns sorted, each block row-major
        return K

    def scatter_vector(self, f_blocks) -> np.ndarray:
        """Sum element vectors (list of (m, d) or (m, k, 2)) into a global (2n,) vector (eq. 7)."""
        dofs = np.concatenate([element_dofs(el).ravel() for el in self.blocks])
        f = np.concatenate([np.asarray(x).reshape(-1) for x in f_blocks])
        return np.bincount(dofs, weights=f, minlength=self.n)
