"""Plane-stress linear-elastic elements (paper eq. 5-7): stiffness, forces, assembly.

The element kernels work on whole blocks in structure-of-arrays layout: coordinates are
``(k, m)`` arrays, one row per local node, one column per element, x and y apart (sums
over the k nodes are then k - 1 contiguous row additions).  The 3-node constant-strain
triangle (CST) and the 4-node isoparametric quadrilateral (Q4, 2x2 Gauss points):

- :func:`plane_stress`: the elasticity matrix D of eq. (5);
- :func:`cst_stiffness`, :func:`q4_stiffness` (:func:`stiffness`): ``k^e = int B^T D B``,
  eq. (6), as (k, k, m) component blocks;
- :func:`cst_forces`, :func:`q4_forces` (:func:`forces`): ``F^e = k^e q^e``, eq. (6),
  without forming ``k^e``;
- :func:`cst_residual_forces`, :func:`q4_residual_forces` (:func:`residual_forces`): the
  same ``F^e`` for ``q^e = E'' - E_t`` straight from the rigid fit's rotation;
- :class:`Assembler`: ``K = sum k^e`` and ``F_in = sum F^e`` (eq. 7) into global arrays,
  degrees of freedom interleaved per node ``(x0, y0, x1, y1, ...)``.

Young's modulus and thickness are constant factors that cancel in ``K q = theta F`` and are
set to 1.  ``tests/oracles.py`` holds the textbook ``(m, 2k, 2k)`` matrices these are
tested against.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .errors import InputError
from .numerics.keysort import argsort_keys

#: Gauss points of the 2x2 rule on [-1, 1]^2 (weights are all 1).
_G = 1.0 / np.sqrt(3.0)
GAUSS_2X2 = np.array([[-_G, -_G], [_G, -_G], [_G, _G], [-_G, _G]])


def plane_stress(nu: float) -> np.ndarray:
    """Eq. (5): the (3, 3) plane-stress elasticity matrix D for E = 1 (Voigt order xx, yy, 2xy).

    D is positive definite for -1 < nu < 1: its bulk modulus 1 / (2 (1 - nu)) and shear modulus
    1 / (2 (1 + nu)) trade places at the ends, nu -> 1 keeping areas, nu -> -1 keeping angles.
    """
    if not (-1.0 < nu < 1.0):
        raise InputError(f"Poisson's ratio must satisfy -1 < nu < 1 (plane stress), got {nu}")
    c = 1.0 / (1.0 - nu * nu)
    return c * np.array([[1.0, nu, 0.0], [nu, 1.0, 0.0], [0.0, 0.0, 0.5 * (1.0 - nu)]])


def _q4_shape_derivatives():
    """(4 gauss, 2, 4) derivatives of the bilinear shape functions w.r.t. (xi, eta)."""
    xi, eta = GAUSS_2X2[:, 0], GAUSS_2X2[:, 1]
    sx = np.array([-1.0, 1.0, 1.0, -1.0])
    sy = np.array([-1.0, -1.0, 1.0, 1.0])
    dxi = 0.25 * sx[None, :] * (1.0 + sy[None, :] * eta[:, None])
    deta = 0.25 * sy[None, :] * (1.0 + sx[None, :] * xi[:, None])
    return np.stack([dxi, deta], axis=1)


#: Q4 shape-function derivatives at the 2x2 Gauss points, (gauss point, d/dxi or d/deta, node).
Q4_DN = _q4_shape_derivatives()


# --- element kernels, eq. (6) -----------------------------------------------------------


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
    """Eq. (6) for CST: nodal forces ``k(x) q = |A| B^T D B q`` of the displacements ``q``,
    with ``k`` built on the triangles ``X, Y``, (3, m) layout.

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
        dxi = Q4_DN[g, 0][:, None]
        deta = Q4_DN[g, 1][:, None]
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
    """Eq. (6) for Q4: ``k(x) q = sum_g |det J_g| B_g^T D B_g q`` (2x2 Gauss points), (4, m) layout.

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
    """Eq. (6) as a sum over integration points of ``w B_i^T D B_j``, (k, k, m) component blocks.

    ``grads`` is a list of ``(dx, dy, w)`` with (k, m) shape-function gradients and (m,)
    weights.  Returns ``{(a, b): (k, k, m)}`` for (a, b) in (0, 0), (0, 1), (1, 1), with
    0 = x and 1 = y; the (1, 0) block is the transpose of (0, 1) (D is symmetric) and is
    not formed (:meth:`Assembler.assemble_components` does not need it).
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
    """Eq. (6) for CST: ``k = |A| B^T D B`` as (3, 3, m) component blocks (see :func:`_stiffness_from_gradients`)."""
    b, c, _, w = _cst_gradients(X, Y)  # w = |A| / (2A)^2 with gradients scaled by 2A
    return _stiffness_from_gradients([(b, c, w)], D, out)


def q4_stiffness(X, Y, D, out=None):
    """Eq. (6) for Q4: ``k = sum_g |det J_g| B_g^T D B_g`` (2x2 Gauss) as (4, 4, m) component blocks."""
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
# q = E'' - E_t gives the same numbers (to rounding, tested); the solver uses it for the
# guarded elements, whose stiffness is that of E'' rather than E_t.

#: The same derivatives as (gauss point, node) arrays per xi / eta.
_DXI = np.ascontiguousarray(Q4_DN[:, 0, :])
_DETA = np.ascontiguousarray(Q4_DN[:, 1, :])
_DXI_T = np.ascontiguousarray(_DXI.T)
_DETA_T = np.ascontiguousarray(_DETA.T)


def _rows(A, X):
    """``A @ X`` for a small constant ``A`` (4 x 4) and a block ``X`` (4, m), as sums of scaled rows.

    Not ``@``: numpy's matmul hands these products to its BLAS, whose worker threads then spin on
    the cores that the local step's threads and the sparse solver need (a 1e5-element mixed flatten
    took 1.5x as long); the library does not cap BLAS threads for its host, so it avoids BLAS here.
    """
    out = A[:, 0, None] * X[0]
    for j in range(1, A.shape[1]):  # the 4 columns of A, not elements
        out += A[:, j, None] * X[j]
    return out


def _dot(a, b):
    """Column sums of a * b for (k, m) arrays, without the (k, m) temporary."""
    return np.einsum("km,km->m", a, b)


def cst_residual_forces(X, Y, vx, vy, c, s, D):
    """Eq. (6) for CST with ``q = E'' - E_t``: ``k(E_t) (E'' - E_t)`` from the rigid fit's rotation (c, s)
    (:func:`rreo_core.local.rigid_rotation`) and the centred rest shapes ``vx, vy``."""
    b, g, a2, w = _cst_gradients(X, Y)  # a2 = sum_i b_i x_i = sum_i g_i y_i
    bvx, bvy, gvx, gvy = _dot(b, vx), _dot(b, vy), _dot(g, vx), _dot(g, vy)
    exx = c * bvx - s * bvy - a2  # 2A * strain components of q
    eyy = s * gvx + c * gvy - a2
    gxy = c * gvx - s * gvy + s * bvx + c * bvy
    sxx, syy, sxy = _stress(exx, eyy, gxy, w, D)
    return b * sxx + g * sxy, g * syy + b * sxy


def q4_residual_forces(X, Y, vx, vy, c, s, D):
    """Eq. (6) for Q4 with ``q = E'' - E_t``: ``k(E_t) (E'' - E_t)`` (2x2 Gauss) from the rotation (c, s).

    All four Gauss points at once: the Jacobians and the gradients of the rotated rest
    shape are (4 x 4) @ (4, m) products, and so is the scatter back to the nodes.
    """
    ux = c * vx - s * vy
    uy = s * vx + c * vy
    j00, j01, j10, j11 = _rows(_DXI, X), _rows(_DXI, Y), _rows(_DETA, X), _rows(_DETA, Y)  # (gauss, m)
    det = j00 * j11 - j01 * j10
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
    uxi, ueta, vxi, veta = _rows(_DXI, ux), _rows(_DETA, ux), _rows(_DXI, uy), _rows(_DETA, uy)
    exx = (j11 * uxi - j01 * ueta) * inv - 1.0
    eyy = (j00 * veta - j10 * vxi) * inv - 1.0
    gxy = (j00 * ueta - j10 * uxi + j11 * vxi - j01 * veta) * inv
    w = np.abs(det)
    sxx, syy, sxy = _stress(exx, eyy, gxy, w, D)
    # f_i = sum_g B_gi^T sigma_g with dN/dx = (j11 dxi - j01 deta) / det, dN/dy = (j00 deta - j10 dxi) / det
    fx = _rows(_DXI_T, (j11 * sxx - j10 * sxy) * inv) + _rows(_DETA_T, (j00 * sxy - j01 * sxx) * inv)
    fy = _rows(_DXI_T, (j11 * sxy - j10 * syy) * inv) + _rows(_DETA_T, (j00 * syy - j01 * sxy) * inv)
    return fx, fy


#: Scale factors of the exact area strain outside this range are not trusted (an element
#: collapsed or turned inside out by a step): those elements keep the linear strain.
AREA_SCALE_RANGE = (0.5, 2.0)


def exact_area_scale(X, Y, vx, vy, c, s):
    """(m,) float: the scale of the registered rest shapes that makes the linear strain's trace exact.

    The linear strain of ``q = E'' - E_t`` measures the area change by its trace, tr(G) - 2
    with G the gradient of E'' over E_t; under a finite shear that is not det(G) - 1, the true
    relative area change: tr(G) - 2 = 0 lets an element with principal stretches 1 + e and 1 - e
    lose e^2 of its area, so at high nu the blank keeps tr(G) = 2 instead of its areas.  Scaling
    E'' about its centroid by ``(1 + det G) / tr G`` (mean values over the element) makes the
    trace equal det(G) - 1 and leaves the deviatoric strain as it was to second order.

    The means are exact for straight-edged elements: ``A_t tr G`` is the flux of the rotated rest
    positions through the current element's edges, ``A_t det G`` the rest area.

    Parameters
    ----------
    X, Y : (k, m) float
        Current flat element corners.
    vx, vy : (k, m) float
        Centred rest shapes.
    c, s : (m,) float
        Rotation of the rigid fit (:func:`rreo_core.local.rigid_rotation`).
    """
    ux = c * vx - s * vy
    uy = s * vx + c * vy
    Xn, Yn = np.roll(X, -1, axis=0), np.roll(Y, -1, axis=0)
    a_cur, a_rest = signed_area(X, Y), signed_area(vx, vy)
    flux = 0.5 * ((ux + np.roll(ux, -1, axis=0)) * (Yn - Y) - (uy + np.roll(uy, -1, axis=0)) * (Xn - X)).sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = (a_cur + a_rest) / flux
    lo, hi = AREA_SCALE_RANGE
    return np.where((k >= lo) & (k <= hi), k, 1.0)


def mean_gradient(X, Y, vx, vy):
    """(4, m) float: the mean gradient J of the map from the rest shapes to the current elements.

    ``J = [[dX/du, dX/dv], [dY/du, dY/dv]]`` averaged over each rest element, rows
    ``J00, J01, J10, J11``; exact (constant) for triangles.  By Green's theorem
    ``A_rest mean(dX/du) = contour integral of X dv``, a sum over the straight edges.
    """
    vxn, vyn = np.roll(vx, -1, axis=0), np.roll(vy, -1, axis=0)
    Xs, Ys = X + np.roll(X, -1, axis=0), Y + np.roll(Y, -1, axis=0)
    du, dv = vxn - vx, vyn - vy
    a2 = 2.0 * signed_area(vx, vy)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / a2
    return np.stack([_dot(Xs, dv) * inv, -_dot(Xs, du) * inv, _dot(Ys, dv) * inv, -_dot(Ys, du) * inv])


def rest_frame_rotation(X, Y, vx, vy, exact=False):
    """(c, s): the rotation of the elements' mean deformation gradient J (its polar factor).

    For ``stiffness="rest"``: the forces ``k(E'') (E'' - E_t)`` with ``E'' = R E' + T`` and R
    the polar rotation of J (not the corner fit of eq. 1-4, whose rotation differs from it
    on a non-equilateral element) make the fixed point a stationary point of
    ``sum_e A_e W(U_e)``, W the linear-elastic energy of the stretch ``U = R^T J`` minus I on
    the 3D element: at nu = 0 ``|U - I|^2 = |J - R|^2``, ARAP's energy; towards nu = -1 the
    deviatoric part ``(s1 - s2)^2 / 2`` is LSCM's conformal energy.

    ``exact``: R is scaled by ``tr U / (1 + A_t / A_rest)`` (the reciprocal of
    :func:`exact_area_scale`'s in this frame), so that the strain's trace ``tr U / k - 2`` is the
    element's true relative area change ``A_t / A_rest - 1``; scales outside
    :data:`AREA_SCALE_RANGE` are not applied.

    Parameters
    ----------
    X, Y : (k, m) float
        Current flat element corners.
    vx, vy : (k, m) float
        Centred rest shapes.

    Returns
    -------
    c, s : (m,) float
        cos and sin of R, times the scale when ``exact`` (the identity where J vanishes).
    """
    j00, j01, j10, j11 = mean_gradient(X, Y, vx, vy)
    a, b = j00 + j11, j10 - j01
    r = np.hypot(a, b)  # tr U
    ok = r > 0
    r1 = np.where(ok, r, 1.0)
    c, s = np.where(ok, a / r1, 1.0), np.where(ok, b / r1, 0.0)
    if exact:
        with np.errstate(divide="ignore", invalid="ignore"):
            k = r / (1.0 + signed_area(X, Y) / signed_area(vx, vy))
        lo, hi = AREA_SCALE_RANGE
        k = np.where((k >= lo) & (k <= hi), k, 1.0)
        c, s = c * k, s * k
    return c, s


def residual_forces(kind, X, Y, vx, vy, c, s, D):
    """Dispatch to :func:`cst_residual_forces` or :func:`q4_residual_forces`."""
    f = cst_residual_forces if kind == "tri" else q4_residual_forces
    return f(X, Y, vx, vy, c, s, D)


# --- assembly, eq. (7) -------------------------------------------------------------------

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
        """Assemble from component blocks ``{(a, b): (k, k, m)}`` (:func:`stiffness`).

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
        """Eq. (7): sum element vectors (list of (m, d) or (m, k, 2)) into a global (2n,) vector."""
        dofs = np.concatenate([element_dofs(el).ravel() for el in self.blocks])
        f = np.concatenate([np.asarray(x).reshape(-1) for x in f_blocks])
        return np.bincount(dofs, weights=f, minlength=self.n)
