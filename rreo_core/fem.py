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


class Assembler:
    """COO -> CSR assembly with the sparsity pattern computed once.

    ``assemble(blocks)`` sums the element matrices of all blocks into one CSR matrix of
    shape ``(2n, 2n)`` by a single ``bincount`` over a precomputed scatter map, so
    re-assembly every iteration costs one pass over the element data.

    Parameters
    ----------
    n_vertices : int
    element_blocks : list of (m, k) int arrays
        Vertex ids of each element block (triangles, quads).
    """

    def __init__(self, n_vertices: int, element_blocks):
        self.n = 2 * n_vertices
        rows, cols = [], []
        self.dofs = [element_dofs(el) for el in element_blocks]
        for dof in self.dofs:
            d = dof.shape[1]
            rows.append(np.repeat(dof, d, axis=1).ravel())
            cols.append(np.tile(dof, (1, d)).ravel())
        rows = np.concatenate(rows) if rows else np.zeros(0, np.int64)
        cols = np.concatenate(cols) if cols else np.zeros(0, np.int64)
        key = rows * self.n + cols
        uniq, self._scatter = np.unique(key, return_inverse=True)
        self._scatter = self._scatter.ravel()
        r = uniq // self.n
        c = uniq % self.n
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(r, minlength=self.n))])
        self.indices = c
        self.nnz = len(uniq)

    def assemble(self, k_blocks) -> sp.csr_matrix:
        """Sum the element matrices (list of (m, d, d), same order as the blocks) into CSR."""
        data = np.concatenate([k.reshape(-1) for k in k_blocks])
        vals = np.bincount(self._scatter, weights=data, minlength=self.nnz)
        return sp.csr_matrix((vals, self.indices, self.indptr), shape=(self.n, self.n))

    def scatter_vector(self, f_blocks) -> np.ndarray:
        """Sum element vectors (list of (m, d)) into a global (2n,) vector (eq. 7)."""
        out = np.zeros(self.n)
        for dof, f in zip(self.dofs, f_blocks):
            out += np.bincount(dof.ravel(), weights=f.ravel(), minlength=self.n)
        return out
