"""Distortion measures of a flat map, computed on the original elements.

- Area distortion, paper eq. (13): ``D_area = sum_k w_k ((A''_k - A_k) / A_k)^2`` with
  ``w_k = A_k / sum A``.
- Angle distortion: eq. (12) is garbled in the paper's text, so we report the mean over
  element corners of ``((alpha - beta) / beta)^2`` (``angle_distortion``) and the mean
  ``|alpha - beta|`` in degrees (``angle_error_deg``), alpha flat, beta 3D.
- RMS relative edge-length error, max |area strain|, flipped elements, blank area /
  surface area, and per boundary loop its 3D and 2D length.
"""

from __future__ import annotations

import numpy as np

from .local import newell_normals
from .mesh import SurfaceMesh


def _signed_area_2d(x):
    """(m,) signed areas of (m, k, 2) polygons (shoelace)."""
    nxt = np.roll(x, -1, axis=1)
    return 0.5 * (x[..., 0] * nxt[..., 1] - x[..., 1] * nxt[..., 0]).sum(axis=1)


def _corner_angles(x):
    """(m, k) interior corner angles of (m, k, d) polygons (unsigned)."""
    a = np.roll(x, 1, axis=1) - x
    b = np.roll(x, -1, axis=1) - x
    if x.shape[2] == 2:
        cr = np.abs(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0])
    else:
        cr = np.linalg.norm(np.cross(a, b), axis=2)
    dt = np.einsum("mkd,mkd->mk", a, b)
    return np.arctan2(cr, dt)


def _corner_cross_2d(x):
    """(m, k) z of (next - p) x (prev - p) at each corner: > 0 for a CCW convex corner."""
    a = np.roll(x, -1, axis=1) - x
    b = np.roll(x, 1, axis=1) - x
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _corner_cross_3d(x):
    """(m, k) corner cross products of 3D polygons projected on their Newell normal."""
    n = newell_normals(x)
    a = np.roll(x, -1, axis=1) - x
    b = np.roll(x, 1, axis=1) - x
    return np.einsum("mkd,md->mk", np.cross(a, b), n)


def flipped_elements(mesh: SurfaceMesh, uv) -> np.ndarray:
    """(m,) bool: elements whose flat image is inverted (triangles first, then quads).

    A triangle is flipped when its signed flat area is <= 0; a quad when a corner that
    is convex in 3D turns clockwise in the flat map (inverted or bow-tied).
    """
    out = []
    for name, el, _ in mesh.element_blocks():
        x2 = uv[el]
        if name == "tri":
            out.append(_signed_area_2d(x2) <= 0)
        else:
            c2 = _corner_cross_2d(x2)
            c3 = _corner_cross_3d(mesh.vertices[el])
            out.append(np.any((c2 <= 0) & (c3 > 0), axis=1) | (_signed_area_2d(x2) <= 0))
    return np.concatenate(out)


def element_strains(mesh: SurfaceMesh, uv, rest_blocks):
    """Per-element strains of the flat map relative to the rest shapes.

    Parameters
    ----------
    mesh : SurfaceMesh
    uv : (n, 2) float
    rest_blocks : list of (m, k, 2) float
        Rest shapes per element block (``rreo_core.local.rest_shapes``).

    Returns
    -------
    area : (m,) float
        ``A_flat / A_3d - 1`` (A_3d: triangle area, quad Newell area).
    major, minor : (m,) float
        Principal stretches minus one of the deformation gradient (at the quad centre).
    """
    area, major, minor = [], [], []
    v = mesh.vertices
    for (name, el, _), rest in zip(mesh.element_blocks(), rest_blocks):
        x2 = uv[el]
        a2 = _signed_area_2d(x2)
        a3 = 0.5 * np.linalg.norm(np.cross(v[el[:, 2]] - v[el[:, 0]], v[el[:, -1]] - v[el[:, 1]]), axis=1) if name == "quad" else 0.5 * np.linalg.norm(np.cross(v[el[:, 1]] - v[el[:, 0]], v[el[:, 2]] - v[el[:, 0]]), axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            area.append(np.where(a3 > 0, a2 / a3 - 1.0, 0.0))
        if name == "tri":
            dX = np.stack([rest[:, 1] - rest[:, 0], rest[:, 2] - rest[:, 0]], axis=2)
            dx = np.stack([x2[:, 1] - x2[:, 0], x2[:, 2] - x2[:, 0]], axis=2)
        else:  # centre of the bilinear map: average of the two mid-line vectors
            dX = np.stack([0.5 * (rest[:, 1] + rest[:, 2] - rest[:, 0] - rest[:, 3]), 0.5 * (rest[:, 2] + rest[:, 3] - rest[:, 0] - rest[:, 1])], axis=2)
            dx = np.stack([0.5 * (x2[:, 1] + x2[:, 2] - x2[:, 0] - x2[:, 3]), 0.5 * (x2[:, 2] + x2[:, 3] - x2[:, 0] - x2[:, 1])], axis=2)
        det = dX[:, 0, 0] * dX[:, 1, 1] - dX[:, 0, 1] * dX[:, 1, 0]
        ok = np.abs(det) > 0
        inv = np.zeros_like(dX)
        inv[ok] = np.linalg.inv(dX[ok])
        F = dx @ inv
        s = np.linalg.svd(F, compute_uv=False)
        major.append(np.where(ok, s[:, 0] - 1.0, 0.0))
        minor.append(np.where(ok, s[:, 1] - 1.0, 0.0))
    return np.concatenate(area), np.concatenate(major), np.concatenate(minor)


def distortion(mesh: SurfaceMesh, uv, loops=None) -> dict:
    """All distortion measures of the flat map ``uv`` (see the module docstring).

    Parameters
    ----------
    mesh : SurfaceMesh
    uv : (n, 2) float
    loops : list of (k,) int arrays, optional
        Boundary loops (``mesh.boundary_loops()`` if omitted).

    Returns
    -------
    dict
        ``d_area``, ``angle_distortion``, ``angle_error_deg``, ``edge_rms``,
        ``max_area_strain``, ``flipped``, ``area_3d``, ``area_2d``, ``area_ratio``, ``loops``
        (list of ``{"length_3d", "length_2d"}``).
    """
    uv = np.asarray(uv, dtype=float)
    v = mesh.vertices
    a3s, a2s, da, dd = [], [], [], []
    for name, el, _ in mesh.element_blocks():
        x3 = v[el]
        x2 = uv[el]
        if name == "tri":
            a3 = 0.5 * np.linalg.norm(np.cross(x3[:, 1] - x3[:, 0], x3[:, 2] - x3[:, 0]), axis=1)
        else:
            a3 = 0.5 * np.linalg.norm(np.cross(x3[:, 2] - x3[:, 0], x3[:, 3] - x3[:, 1]), axis=1)
        a3s.append(a3)
        a2s.append(_signed_area_2d(x2))
        beta = _corner_angles(x3)
        alpha = _corner_angles(x2)
        da.append((alpha - beta).ravel())
        with np.errstate(divide="ignore", invalid="ignore"):
            dd.append(np.where(beta > 0, (alpha - beta) / beta, 0.0).ravel())
    a3 = np.concatenate(a3s)
    a2 = np.concatenate(a2s)
    good = a3 > 0
    rel = np.zeros_like(a3)
    rel[good] = (a2[good] - a3[good]) / a3[good]
    w = a3 / a3.sum()
    edges, _, _ = mesh.edge_table
    l3 = np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1)
    l2 = np.linalg.norm(uv[edges[:, 0]] - uv[edges[:, 1]], axis=1)
    eg = l3 > 0
    da = np.concatenate(da)
    dd = np.concatenate(dd)
    loops = mesh.boundary_loops() if loops is None else loops
    loop_info = []
    for lp in loops:  # one per boundary loop
        loop_info.append(
            {
                "length_3d": float(np.linalg.norm(np.roll(v[lp], -1, axis=0) - v[lp], axis=1).sum()),
                "length_2d": float(np.linalg.norm(np.roll(uv[lp], -1, axis=0) - uv[lp], axis=1).sum()),
                "n_points": int(len(lp)),
            }
        )
    return {
        "d_area": float(np.sum(w * rel**2)),
        "angle_distortion": float(np.mean(dd**2)),
        "angle_error_deg": float(np.degrees(np.mean(np.abs(da)))),
        "edge_rms": float(np.sqrt(np.mean(((l2[eg] - l3[eg]) / l3[eg]) ** 2))),
        "max_area_strain": float(np.max(np.abs(rel))),
        "flipped": int(flipped_elements(mesh, uv).sum()),
        "area_3d": float(a3.sum()),
        "area_2d": float(a2.sum()),
        "area_ratio": float(a2.sum() / a3.sum()),
        "loops": loop_info,
    }
