"""Reference implementations the fast kernels are tested against (used by tests only).

Textbook array-of-structs forms: element matrices as ``(m, 2k, 2k)`` arrays with interleaved
DOFs ``(x0, y0, x1, y1, ...)``, coordinates as ``(m, k, 2)``; the rigid fit through the
angle of the Kabsch cross-covariance.  Slow and plain on purpose: ``rreo_core.fem`` and
``rreo_core.local`` must agree with them to rounding.
"""

import numpy as np

from rreo_core.fem import GAUSS_2X2


def _q4_derivatives():
    """(4 gauss, 2, 4): d N_a / d(xi, eta) of the bilinear shape functions at the 2x2 Gauss points."""
    corners = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    out = np.empty((4, 2, 4))
    for g, (xi, eta) in enumerate(GAUSS_2X2):  # N_a = (1 + xi_a xi)(1 + eta_a eta) / 4
        out[g, 0] = 0.25 * corners[:, 0] * (1.0 + corners[:, 1] * eta)
        out[g, 1] = 0.25 * corners[:, 1] * (1.0 + corners[:, 0] * xi)
    return out


_DN = _q4_derivatives()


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


def register(rest: np.ndarray, cur: np.ndarray):
    """Best rigid superposition of rest shapes onto current flat elements (eq. 1-4).

    Minimises ``sum_i |p_i - R v'_i - T|^2`` per element.  In 2D the SVD solution of
    eq. (3)-(4) with the reflection fix (det R = +1) has the closed form used here: with
    ``H = sum (v' - vbar)(p - pbar)^T`` the rotation angle is
    ``atan2(H01 - H10, H00 + H11)``; it is exact, never a reflection, and vectorises.

    Parameters
    ----------
    rest : (m, k, 2) float
        Rest shapes E' (centred).
    cur : (m, k, 2) float
        Current flat elements E_t.

    Returns
    -------
    aligned : (m, k, 2) float
        E'' = R E' + T.
    R : (m, 2, 2) float
        The rotations.
    """
    pbar = cur.mean(axis=1, keepdims=True)
    v = rest - rest.mean(axis=1, keepdims=True)
    p = cur - pbar
    h00 = np.einsum("mk,mk->m", v[..., 0], p[..., 0])
    h11 = np.einsum("mk,mk->m", v[..., 1], p[..., 1])
    h01 = np.einsum("mk,mk->m", v[..., 0], p[..., 1])
    h10 = np.einsum("mk,mk->m", v[..., 1], p[..., 0])
    ang = np.arctan2(h01 - h10, h00 + h11)
    c, s = np.cos(ang), np.sin(ang)
    R = np.stack([np.stack([c, -s], axis=1), np.stack([s, c], axis=1)], axis=1)
    aligned = np.einsum("mab,mkb->mka", R, v) + pbar
    return aligned, R
