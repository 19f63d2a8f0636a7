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

from .mesh import SurfaceMesh


def _signed_area_2d(x):
    """(m,) signed areas of (m, k, 2) polygons (diagonal cross product; exact for k = 3, 4)."""
    if x.shape[1] == 3:
        return 0.5 * ((x[:, 1, 0] - x[:, 0, 0]) * (x[:, 2, 1] - x[:, 0, 1]) - (x[:, 2, 0] - x[:, 0, 0]) * (x[:, 1, 1] - x[:, 0, 1]))
    if x.shape[1] == 4:
        return 0.5 * ((x[:, 2, 0] - x[:, 0, 0]) * (x[:, 3, 1] - x[:, 1, 1]) - (x[:, 3, 0] - x[:, 1, 0]) * (x[:, 2, 1] - x[:, 0, 1]))
    nxt = np.roll(x, -1, axis=1)
    return 0.5 * (x[..., 0] * nxt[..., 1] - x[..., 1] * nxt[..., 0]).sum(axis=1)


def _coords(a, el):
    """Per-coordinate (k, m) gathers of the element nodes: list of d arrays."""
    elT = np.ascontiguousarray(el.T)
    return [np.ascontiguousarray(a[:, d])[elT] for d in range(a.shape[1])]


def _corner_angles_soa(C):
    """(k, m) unsigned interior corner angles of polygons given as per-coordinate (k, m) arrays."""
    k = C[0].shape[0]
    prv = [np.roll(c, 1, axis=0) - c for c in C]
    nxt = [np.roll(c, -1, axis=0) - c for c in C]
    dot = sum(p * q for p, q in zip(prv, nxt))
    if len(C) == 2:
        cr = np.abs(prv[0] * nxt[1] - prv[1] * nxt[0])
    else:
        cx = prv[1] * nxt[2] - prv[2] * nxt[1]
        cy = prv[2] * nxt[0] - prv[0] * nxt[2]
        cz = prv[0] * nxt[1] - prv[1] * nxt[0]
        cr = np.sqrt(cx * cx + cy * cy + cz * cz)
    del k
    return np.arctan2(cr, dot)


def _area_3d_soa(C):
    """(m,) area of triangles / Newell area of quads from per-coordinate (k, m) arrays."""
    x, y, z = C
    if x.shape[0] == 3:
        ax, ay, az = x[1] - x[0], y[1] - y[0], z[1] - z[0]
        bx, by, bz = x[2] - x[0], y[2] - y[0], z[2] - z[0]
    else:
        ax, ay, az = x[2] - x[0], y[2] - y[0], z[2] - z[0]
        bx, by, bz = x[3] - x[1], y[3] - y[1], z[3] - z[1]
    cx = ay * bz - az * by
    cy = az * bx - ax * bz
    cz = ax * by - ay * bx
    return 0.5 * np.sqrt(cx * cx + cy * cy + cz * cz)


def flipped_elements(mesh: SurfaceMesh, uv) -> np.ndarray:
    """(m,) bool: elements whose flat image is inverted (triangles first, then quads).

    A triangle is flipped when its signed flat area is <= 0; a quad when a corner that
    is convex in 3D turns clockwise in the flat map (inverted or bow-tied).
    """
    out = []
    for name, el, _ in mesh.element_blocks():
        X, Y = _coords(uv, el)
        k = X.shape[0]
        if k == 3:
            a2 = (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0])
            out.append(~(a2 > 0))
            continue
        C = _coords(mesh.vertices, el)
        # Newell normal of the 3D quads
        nrm = [sum(C[(d + 1) % 3][i] * C[(d + 2) % 3][(i + 1) % k] - C[(d + 2) % 3][i] * C[(d + 1) % 3][(i + 1) % k]
                   for i in range(k)) for d in range(3)]
        bad = ~(0.5 * ((X[2] - X[0]) * (Y[3] - Y[1]) - (X[3] - X[1]) * (Y[2] - Y[0])) > 0)
        for i in range(k):  # over the four corners
            nx_, pv = (i + 1) % k, (i - 1) % k
            c2 = (X[nx_] - X[i]) * (Y[pv] - Y[i]) - (Y[nx_] - Y[i]) * (X[pv] - X[i])
            a = [C[d][nx_] - C[d][i] for d in range(3)]
            b = [C[d][pv] - C[d][i] for d in range(3)]
            c3 = sum((a[(d + 1) % 3] * b[(d + 2) % 3] - a[(d + 2) % 3] * b[(d + 1) % 3]) * nrm[d] for d in range(3))
            bad |= (c2 <= 0) & (c3 > 0)
        out.append(bad)
    return np.concatenate(out)


def _principal_stretches(F00, F01, F10, F11):
    """Closed-form singular values (s1 >= s2 >= 0) of batched 2x2 matrices."""
    a = F00 * F00 + F01 * F01 + F10 * F10 + F11 * F11
    det = F00 * F11 - F01 * F10
    disc = np.sqrt(np.maximum(a * a - 4.0 * det * det, 0.0))
    s1 = np.sqrt(np.maximum(0.5 * (a + disc), 0.0))
    s2 = np.sqrt(np.maximum(0.5 * (a - disc), 0.0))
    return s1, s2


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
    for (name, el, _), rest in zip(mesh.element_blocks(), rest_blocks):
        X, Y = _coords(uv, el)
        a2 = _signed_area_2d(np.stack([X.T, Y.T], axis=-1))
        a3 = _area_3d_soa(_coords(mesh.vertices, el))
        with np.errstate(divide="ignore", invalid="ignore"):
            area.append(np.where(a3 > 0, a2 / a3 - 1.0, 0.0))
        RX, RY = rest[..., 0].T, rest[..., 1].T
        if name == "tri":
            d = [(RX[1] - RX[0], RY[1] - RY[0]), (RX[2] - RX[0], RY[2] - RY[0])]
            e = [(X[1] - X[0], Y[1] - Y[0]), (X[2] - X[0], Y[2] - Y[0])]
        else:  # centre of the bilinear map: the two mid-line vectors
            d = [(0.5 * (RX[1] + RX[2] - RX[0] - RX[3]), 0.5 * (RY[1] + RY[2] - RY[0] - RY[3])),
                 (0.5 * (RX[2] + RX[3] - RX[0] - RX[1]), 0.5 * (RY[2] + RY[3] - RY[0] - RY[1]))]
            e = [(0.5 * (X[1] + X[2] - X[0] - X[3]), 0.5 * (Y[1] + Y[2] - Y[0] - Y[3])),
                 (0.5 * (X[2] + X[3] - X[0] - X[1]), 0.5 * (Y[2] + Y[3] - Y[0] - Y[1]))]
        # F = [e1 e2] [d1 d2]^-1 (columns)
        det = d[0][0] * d[1][1] - d[1][0] * d[0][1]
        ok = np.abs(det) > 0
        inv = 1.0 / np.where(ok, det, 1.0)
        i00, i01, i10, i11 = d[1][1] * inv, -d[1][0] * inv, -d[0][1] * inv, d[0][0] * inv
        F00 = e[0][0] * i00 + e[1][0] * i10
        F01 = e[0][0] * i01 + e[1][0] * i11
        F10 = e[0][1] * i00 + e[1][1] * i10
        F11 = e[0][1] * i01 + e[1][1] * i11
        s1, s2 = _principal_stretches(F00, F01, F10, F11)
        major.append(np.where(ok, s1 - 1.0, 0.0))
        minor.append(np.where(ok, s2 - 1.0, 0.0))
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
        C3 = _coords(v, el)
        C2 = _coords(uv, el)
        a3s.append(_area_3d_soa(C3))
        a2s.append(_signed_area_2d(np.stack([C2[0].T, C2[1].T], axis=-1)))
        beta = _corner_angles_soa(C3)
        alpha = _corner_angles_soa(C2)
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


def total_angle_defect(mesh: SurfaceMesh) -> float:
    """Sum over interior vertices of |2 pi - sum of corner angles| (radians).

    The discrete total absolute Gaussian curvature: 0 for a developable mesh, 2 pi for a
    hemisphere's worth of curvature.
    """
    s = np.zeros(mesh.n_vertices)
    for _, el, _ in mesh.element_blocks():
        ang = _corner_angles_soa(_coords(mesh.vertices, el))  # (k, m)
        s += np.bincount(np.ascontiguousarray(el.T).ravel(), weights=ang.ravel(), minlength=mesh.n_vertices)
    interior = mesh.used_vertices.copy()
    interior[mesh.boundary_halfedges()[:, 0]] = False
    return float(np.abs(2.0 * np.pi - s[interior]).sum())
