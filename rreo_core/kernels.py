"""The per-iteration hot loop in structure-of-arrays layout.

Arrays are ``(k, m)``: one row per local node, one column per element, x and y apart.
Sums over the k nodes are then k - 1 contiguous row additions instead of strided
reductions, which makes the local step several times faster than the ``(m, k, 2)``
reference kernels in :mod:`rreo_core.local` and :mod:`rreo_core.fem` (which the tests
check these against, to rounding).
"""

from __future__ import annotations

import numpy as np

from .fem import _DN


def signed_area(X, Y):
    """(m,) signed area of (k, m) polygons (shoelace)."""
    k = X.shape[0]
    if k == 3:
        return 0.5 * ((X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0]))
    return 0.5 * ((X[2] - X[0]) * (Y[3] - Y[1]) - (X[3] - X[1]) * (Y[2] - Y[0]))


def min_corner_cross(X, Y):
    """(m,) smallest corner cross product (next - p) x (prev - p) of (k, m) polygons."""
    k = X.shape[0]
    out = None
    for i in range(k):  # over the k corners
        n, p = (i + 1) % k, (i - 1) % k
        c = (X[n] - X[i]) * (Y[p] - Y[i]) - (Y[n] - Y[i]) * (X[p] - X[i])
        out = c if out is None else np.minimum(out, c)
    return out


def _stress(exx, eyy, gxy, w, D):
    """Plane-stress stresses (sxx, syy, sxy) of the strains, times the weight ``w``."""
    return (D[0, 0] * exx + D[0, 1] * eyy) * w, (D[1, 0] * exx + D[1, 1] * eyy) * w, D[2, 2] * gxy * w


def _cst_gradients(X, Y):
    """CST shape-function gradients times 2A, ``b`` (d/dx) and ``g`` (d/dy), (3, m) each;
    twice the signed area ``a2`` and the weight ``1 / (2 |a2|)`` (so that ``w b`` etc. are
    the gradients scaled by the area), (m,) each."""
    b = np.stack([Y[1] - Y[2], Y[2] - Y[0], Y[0] - Y[1]])
    g = np.stack([X[2] - X[1], X[0] - X[2], X[1] - X[0]])
    a2 = (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0])
    with np.errstate(divide="ignore", invalid="ignore"):
        w = 1.0 / (2.0 * np.abs(a2))
    return b, g, a2, w


def cst_forces(X, Y, qx, qy, D):
    """``k(E_t) q`` of constant-strain triangles, (3, m) layout.

    Returns
    -------
    fx, fy : (3, m) float
    """
    b, c, _, w = _cst_gradients(X, Y)
    exx = (b * qx).sum(axis=0)
    eyy = (c * qy).sum(axis=0)
    gxy = (c * qx).sum(axis=0) + (b * qy).sum(axis=0)
    sxx, syy, sxy = _stress(exx, eyy, gxy, w, D)
    return b * sxx + c * sxy, c * syy + b * sxy


def _q4_gradients(X, Y):
    """Per Gauss point of the 2x2 rule: shape-function gradients (4, m) and |det J| (m,)."""
    out = []
    for g in range(4):  # over the four Gauss points
        dxi = _DN[g, 0][:, None]
        deta = _DN[g, 1][:, None]
        j00 = (dxi * X).sum(axis=0)
        j01 = (dxi * Y).sum(axis=0)
        j10 = (deta * X).sum(axis=0)
        j11 = (deta * Y).sum(axis=0)
        det = j00 * j11 - j01 * j10
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
        dx = (j11 * inv) * dxi - (j01 * inv) * deta
        dy = (-j10 * inv) * dxi + (j00 * inv) * deta
        out.append((dx, dy, np.abs(det)))
    return out


def q4_forces(X, Y, qx, qy, D):
    """``k(E_t) q`` of Q4 quadrilaterals with 2x2 Gauss points, (4, m) layout.

    Returns
    -------
    fx, fy : (4, m) float
    """
    fx = np.zeros_like(X)
    fy = np.zeros_like(Y)
    for dx, dy, w in _q4_gradients(X, Y):
        exx = (dx * qx).sum(axis=0)
        eyy = (dy * qy).sum(axis=0)
        gxy = (dy * qx).sum(axis=0) + (dx * qy).sum(axis=0)
        sxx, syy, sxy = _stress(exx, eyy, gxy, w, D)
        fx += dx * sxx + dy * sxy
        fy += dy * syy + dx * sxy
    return fx, fy


def forces(kind, X, Y, qx, qy, D):
    """Dispatch to :func:`cst_forces` or :func:`q4_forces`."""
    return cst_forces(X, Y, qx, qy, D) if kind == "tri" else q4_forces(X, Y, qx, qy, D)


def _stiffness_from_gradients(grads, D, out=None):
    """Sum over integration points of w (B_i^T D B_j) as (k, k, m) component blocks.

    ``grads`` is a list of ``(dx, dy, w)`` with (k, m) shape-function gradients and (m,)
    weights.  Returns ``{(a, b): (k, k, m)}`` for (a, b) in (0, 0), (0, 1), (1, 1), with
    0 = x and 1 = y; the (1, 0) block is the transpose of (0, 1) (D is symmetric) and is
    not formed (:meth:`rreo_core.fem.Assembler.assemble_components` does not need it).
    ``out``: the same dict of (k, k, m) arrays (or views) to write into.  Written with
    in-place products: at 1e6 elements every (k, k, m) temporary is 72 MB.
    """
    k, m = grads[0][0].shape
    if out is None:
        out = {key: np.empty((k, k, m)) for key in ((0, 0), (0, 1), (1, 1))}
    o00, o01, o11 = out[(0, 0)], out[(0, 1)], out[(1, 1)]
    for g, (dx, dy, w) in enumerate(grads):
        dxw, dyw = dx * w, dy * w
        A = dxw[:, None] * dx[None, :]  # w dx_i dx_j
        B = dyw[:, None] * dy[None, :]  # w dy_i dy_j
        C = dxw[:, None] * dy[None, :]  # w dx_i dy_j
        tmp = np.multiply(B, D[2, 2])
        if g == 0:
            np.multiply(A, D[0, 0], out=o00)
            o00 += tmp
            np.multiply(B, D[1, 1], out=tmp)
            np.multiply(A, D[2, 2], out=o11)
            o11 += tmp
            np.multiply(C.transpose(1, 0, 2), D[2, 2], out=tmp)  # w dy_i dx_j
            np.multiply(C, D[0, 1], out=o01)
            o01 += tmp
        else:
            o00 += tmp
            o00 += np.multiply(A, D[0, 0], out=tmp)
            o11 += np.multiply(B, D[1, 1], out=tmp)
            o11 += np.multiply(A, D[2, 2], out=tmp)
            o01 += np.multiply(C.transpose(1, 0, 2), D[2, 2], out=tmp)
            o01 += np.multiply(C, D[0, 1], out=tmp)
    return out


def cst_stiffness(X, Y, D, out=None):
    """CST stiffness ``|A| B^T D B`` as (3, 3, m) component blocks (see :func:`_stiffness_from_gradients`)."""
    b, c, _, w = _cst_gradients(X, Y)  # w = |A| / (2A)^2 with gradients scaled by 2A
    return _stiffness_from_gradients([(b, c, w)], D, out)


def q4_stiffness(X, Y, D, out=None):
    """Q4 stiffness (2x2 Gauss) as (4, 4, m) component blocks."""
    return _stiffness_from_gradients(_q4_gradients(X, Y), D, out)


def stiffness(kind, X, Y, D, out=None):
    """Dispatch to :func:`cst_stiffness` or :func:`q4_stiffness`."""
    return cst_stiffness(X, Y, D, out) if kind == "tri" else q4_stiffness(X, Y, D, out)


# --- fused local step: rotation + residual forces without forming q = E'' - E_t ---------
#
# With the rest shapes centred (sum_i v_i = 0) the Kabsch sums need no centring of the
# current element, and the strain of q = R v + centroid - x is (grad of R v) - I, because
# the shape-function gradients of the current element reproduce its own coordinates
# (sum_i dN_i/dx x_i = 1, sum_i dN_i/dx y_i = 0, ...).  ``forces`` with the explicit
# q = ``registered`` - E_t gives the same numbers (to rounding, tested); it is kept for the
# guarded elements, whose stiffness is that of E'' rather than E_t.

#: Q4 shape-function derivatives at the 2x2 Gauss points, (gauss point, node) per xi / eta.
_DXI = np.ascontiguousarray(_DN[:, 0, :])
_DETA = np.ascontiguousarray(_DN[:, 1, :])


def _dot(a, b):
    """Column sums of a * b for (k, m) arrays, without the (k, m) temporary."""
    return np.einsum("km,km->m", a, b)


def rotation(vx, vy, X, Y):
    """cos and sin (m,) of the rotation registering centred rest shapes onto X, Y (eq. 1-4)."""
    a = _dot(vx, X) + _dot(vy, Y)  # H00 + H11
    b = _dot(vx, Y) - _dot(vy, X)  # H01 - H10
    r = np.hypot(a, b)
    ok = r > 0
    r = np.where(ok, r, 1.0)
    return np.where(ok, a / r, 1.0), np.where(ok, b / r, 0.0)


def registered(vx, vy, X, Y, c, s):
    """E'' = R E' + (centroid of E_t): the registered rest shapes, (k, m) x and y."""
    k = X.shape[0]
    return c * vx - s * vy + X.sum(axis=0) / k, s * vx + c * vy + Y.sum(axis=0) / k


def cst_residual_forces(X, Y, vx, vy, c, s, D):
    """``k(E_t) (E'' - E_t)`` of constant-strain triangles from the rotation (c, s)."""
    b, g, a2, w = _cst_gradients(X, Y)  # a2 = sum_i b_i x_i = sum_i g_i y_i
    bvx, bvy, gvx, gvy = _dot(b, vx), _dot(b, vy), _dot(g, vx), _dot(g, vy)
    exx = c * bvx - s * bvy - a2  # 2A * strain components of q
    eyy = s * gvx + c * gvy - a2
    gxy = c * gvx - s * gvy + s * bvx + c * bvy
    sxx, syy, sxy = _stress(exx, eyy, gxy, w, D)
    return b * sxx + g * sxy, g * syy + b * sxy


def q4_residual_forces(X, Y, vx, vy, c, s, D):
    """``k(E_t) (E'' - E_t)`` of Q4 quadrilaterals (2x2 Gauss) from the rotation (c, s).

    All four Gauss points at once: the Jacobians and the gradients of the rotated rest
    shape are (4 x 4) @ (4, m) products, and so is the scatter back to the nodes.
    """
    ux = c * vx - s * vy
    uy = s * vx + c * vy
    j00, j01, j10, j11 = _DXI @ X, _DXI @ Y, _DETA @ X, _DETA @ Y  # (gauss, m)
    det = j00 * j11 - j01 * j10
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
    uxi, ueta, vxi, veta = _DXI @ ux, _DETA @ ux, _DXI @ uy, _DETA @ uy
    exx = (j11 * uxi - j01 * ueta) * inv - 1.0
    eyy = (j00 * veta - j10 * vxi) * inv - 1.0
    gxy = (j00 * ueta - j10 * uxi + j11 * vxi - j01 * veta) * inv
    w = np.abs(det)
    sxx, syy, sxy = _stress(exx, eyy, gxy, w, D)
    # f_i = sum_g B_gi^T sigma_g with dN/dx = (j11 dxi - j01 deta) / det, dN/dy = (j00 deta - j10 dxi) / det
    fx = _DXI.T @ ((j11 * sxx - j10 * sxy) * inv) + _DETA.T @ ((j00 * sxy - j01 * sxx) * inv)
    fy = _DXI.T @ ((j11 * sxy - j10 * syy) * inv) + _DETA.T @ ((j00 * syy - j01 * sxy) * inv)
    return fx, fy


def residual_forces(kind, X, Y, vx, vy, c, s, D):
    """Dispatch to :func:`cst_residual_forces` or :func:`q4_residual_forces`."""
    f = cst_residual_forces if kind == "tri" else q4_residual_forces
    return f(X, Y, vx, vy, c, s, D)
