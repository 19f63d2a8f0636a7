"""The local step (paper section 2.1, eq. 1-4): each element in its own plane, rigidly registered.

``rest_shapes`` maps every 3D element isometrically into its own plane once (triangles
exactly; quads onto their best-fit plane through the centroid with the Newell normal),
keeping the element's orientation (counter-clockwise about its normal).
``register`` finds, for all elements of a block at once, the rotation and translation
that best superpose the rest shape E' onto the current flat element E_t.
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
    # in cache-sized chunks: the dozens of (k, m) temporaries of a 1e6-element block are
    # 16-24 MB each otherwise (667k triangles: 0.12-0.22 s unchunked, 0.07-0.1 s chunked)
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
