"""The local step (paper section 2.1, eq. 1-4): each element in its own plane, rigidly registered.

``rest_shapes`` maps every 3D element isometrically into its own plane once (triangles
exactly; quads onto their best-fit plane through the centroid with the Newell normal),
keeping the element's orientation (counter-clockwise about its normal).
``rigid_rotation`` and ``registered`` find, for all elements of a block at once, the rotation
and translation that best superpose the rest shape E' onto the current flat element E_t
(the one rigid fit of the package: ``rigid_fit`` applies it to a single point set).
"""

from __future__ import annotations

import numpy as np

from .mesh import chunks


def rest_shapes(vertices: np.ndarray, elements: np.ndarray) -> np.ndarray:
    """Map each element into its own plane: :func:`rest_shapes_soa` as one (m, k, 2) array."""
    u, v = rest_shapes_soa(vertices, elements)
    return np.stack([u.T, v.T], axis=2)


def rest_shapes_soa(vertices: np.ndarray, elements: np.ndarray):
    """Map each element into its own plane, as (k, m) x and y arrays (the solver's layout).

    Parameters
    ----------
    vertices : (n, 3) float
    elements : (m, k) int
        k = 3 (exact isometry) or k = 4 (orthogonal projection onto the plane through the
        centroid normal to the Newell normal: exact for planar quads).

    Returns
    -------
    u, v : (k, m) float
        Planar coordinates, centred on the element centroid, counter-clockwise about the
        element normal; the first axis runs from node 0 to node 1.
    """
    elements = np.asarray(elements)
    m, k = elements.shape
    cols = [np.ascontiguousarray(vertices[:, d]) for d in range(3)]
    # in cache-sized chunks: unchunked, the dozens of (k, m) temporaries of a large block
    # are tens of MB each and stream through memory
    u = np.empty((k, m))
    v = np.empty((k, m))
    for s in chunks(m):  # over chunks, not elements
        u[:, s], v[:, s] = _rest_shapes_chunk(cols, elements[s])
    return u, v


def _rest_shapes_chunk(cols, elements):
    """:func:`rest_shapes_soa` of one chunk, from the vertex coordinate columns."""
    elT = np.ascontiguousarray(elements.T)
    k = elT.shape[0]
    C = [c[elT] for c in cols]  # 3 x (k, m)
    C = [c - c.sum(axis=0) / k for c in C]
    # Newell normal: sum over edges of p_i x p_{i+1}
    nx = sum(C[1][i] * C[2][(i + 1) % k] - C[2][i] * C[1][(i + 1) % k] for i in range(k))
    ny = sum(C[2][i] * C[0][(i + 1) % k] - C[0][i] * C[2][(i + 1) % k] for i in range(k))
    nz = sum(C[0][i] * C[1][(i + 1) % k] - C[1][i] * C[0][(i + 1) % k] for i in range(k))
    ln = np.sqrt(nx * nx + ny * ny + nz * nz)
    ln = np.where(ln > 0, ln, 1.0)
    nx, ny, nz = nx / ln, ny / ln, nz / ln
    # first in-plane axis: edge 0 -> 1 with its normal component removed
    ex, ey, ez = C[0][1] - C[0][0], C[1][1] - C[1][0], C[2][1] - C[2][0]
    dn = ex * nx + ey * ny + ez * nz
    ex, ey, ez = ex - dn * nx, ey - dn * ny, ez - dn * nz
    le = np.sqrt(ex * ex + ey * ey + ez * ez)
    le = np.where(le > 0, le, 1.0)
    ex, ey, ez = ex / le, ey / le, ez / le
    fx, fy, fz = ny * ez - nz * ey, nz * ex - nx * ez, nx * ey - ny * ex  # n x e1
    u = C[0] * ex + C[1] * ey + C[2] * ez
    v = C[0] * fx + C[1] * fy + C[2] * fz
    return u, v


def _dot(a, b):
    """Column sums of a * b for (k, m) arrays, without the (k, m) temporary."""
    return np.einsum("km,km->m", a, b)


def rigid_rotation(vx, vy, X, Y):
    """The rigid fit of eq. (1)-(4): the rotations that best superpose rest shapes onto flat elements.

    Minimises ``sum_i |p_i - R v'_i - T|^2`` per element.  In 2D the SVD solution of
    eq. (3)-(4) with the reflection fix (det R = +1) has a closed form: with
    ``H = sum_i v'_i (p_i - pbar)^T`` the rotation angle is ``atan2(H01 - H10, H00 + H11)``;
    it is exact, never a reflection, and vectorises.  With the rest shapes centred
    (``sum_i v'_i = 0``) the current elements need no centring.

    Parameters
    ----------
    vx, vy : (k, m) float
        Centred rest shapes E' (:func:`rest_shapes_soa`).
    X, Y : (k, m) float
        Current flat elements E_t.

    Returns
    -------
    c, s : (m,) float
        cos and sin of the rotation R (the identity where the fit is undetermined).
    """
    a = _dot(vx, X) + _dot(vy, Y)  # H00 + H11
    b = _dot(vx, Y) - _dot(vy, X)  # H01 - H10
    r = np.hypot(a, b)
    ok = r > 0
    r = np.where(ok, r, 1.0)
    return np.where(ok, a / r, 1.0), np.where(ok, b / r, 0.0)


def registered(vx, vy, X, Y, c, s):
    """E'' = R E' + T (eq. 4 with T the centroid of E_t): the registered rest shapes, (k, m) x and y."""
    k = X.shape[0]
    return c * vx - s * vy + X.sum(axis=0) / k, s * vx + c * vy + Y.sum(axis=0) / k


def rigid_fit(src, dst):
    """The rigid fit of eq. (1)-(4) for one point set: ``R`` (2, 2), ``t`` (2,) minimising
    ``|src @ R.T + t - dst|`` (a rotation, never a reflection); see :func:`rigid_rotation`."""
    src = np.asarray(src, dtype=float)
    dst = np.asarray(dst, dtype=float)
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    v = src - cs
    c, s = rigid_rotation(v[:, :1], v[:, 1:], dst[:, :1] - cd[0], dst[:, 1:] - cd[1])
    R = np.array([[c[0], -s[0]], [s[0], c[0]]])
    return R, cd - R @ cs
