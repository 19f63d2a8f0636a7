"""The local step (paper section 2.1, eq. 1-4): each element in its own plane, rigidly registered.

``rest_shapes`` maps every 3D element isometrically into its own plane once (triangles
exactly; quads onto their best-fit plane through the centroid with the Newell normal),
keeping the element's orientation (counter-clockwise about its normal).
``register`` finds, for all elements of a block at once, the rotation and translation
that best superpose the rest shape E' onto the current flat element E_t.
"""

from __future__ import annotations

import numpy as np


def _frames(e1, n):
    """Orthonormal in-plane bases (e1, e2 = n x e1) for unit normals ``n``."""
    e1 = e1 - np.sum(e1 * n, axis=1, keepdims=True) * n
    ln = np.linalg.norm(e1, axis=1, keepdims=True)
    e1 = np.divide(e1, ln, out=np.zeros_like(e1), where=ln > 0)
    e2 = np.cross(n, e1)
    return e1, e2


def newell_normals(x: np.ndarray) -> np.ndarray:
    """(m, 3) unit Newell normals of (m, k, 3) polygons (zero where degenerate)."""
    nxt = np.roll(x, -1, axis=1)
    n = 0.5 * np.cross(x, nxt).sum(axis=1)
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, ln, out=np.zeros_like(n), where=ln > 0)


def rest_shapes(vertices: np.ndarray, elements: np.ndarray) -> np.ndarray:
    """Map each element into its own plane.

    Parameters
    ----------
    vertices : (n, 3) float
    elements : (m, k) int
        k = 3 (exact isometry) or k = 4 (orthogonal projection onto the plane through the
        centroid normal to the Newell normal: exact for planar quads).

    Returns
    -------
    (m, k, 2) float
        Planar coordinates, centred on the element centroid, counter-clockwise about the
        element normal.
    """
    x = vertices[elements]  # (m, k, 3)
    c = x.mean(axis=1, keepdims=True)
    x = x - c
    n = newell_normals(x)
    # first axis along the longest edge from node 0 (robust for slivers)
    e1, e2 = _frames(x[:, 1] - x[:, 0], n)
    return np.stack([np.einsum("mkd,md->mk", x, e1), np.einsum("mkd,md->mk", x, e2)], axis=2)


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
