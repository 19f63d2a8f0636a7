"""How a FlatBlank lies in its plane: turned to a stable direction, its corner at the origin.

The engine lays a blank out as its part is seen from above (:func:`rreo_core.blank.view_transform`).
In a document that changes with the parameters (a cylinder's blank turns when its radius
changes), so the workbench turns the blank once more:

- the first time, so that its **principal axis** (the major axis of the blank's area, holes
  taken out) lies along +X, turning by the smaller of the two angles that do;
- then it remembers the **3D direction** that went to +X (:func:`pullback`, the area-weighted
  mean over the elements of the inverse of the flattening's Jacobian) and from then on turns
  the blank so that this direction goes to +X again (:func:`pushforward`).  A parameter change
  keeps the blank's orientation on the part instead of jumping with its proportions.

Then the blank is moved so that its bounding box starts at the origin (the document object's
``Placement`` puts it beside its part).

numpy only (no FreeCAD).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from rreo_core.outline import Outline

#: A stored 3D direction is used only when it maps to at least this fraction of its length,
#: averaged over the blank (a direction almost normal to the surface says nothing).
MIN_PUSHFORWARD = 0.1


def area_axes(outline: Outline):
    """Centroid ``(2,)`` and the unit major axis ``(2,)`` of the blank's area (holes removed).

    Exact second moments of the loops as polygons; the axis is the eigenvector of the
    largest eigenvalue of the area's covariance, with ``x >= 0``.
    """
    pts = [lp.points for lp in outline.loops]
    p = np.concatenate(pts)
    q = np.concatenate([np.roll(a, -1, axis=0) for a in pts])  # one roll per loop
    c = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    area = c.sum() / 2
    cx = ((p[:, 0] + q[:, 0]) * c).sum() / (6 * area)
    cy = ((p[:, 1] + q[:, 1]) * c).sum() / (6 * area)
    sxx = ((p[:, 0] ** 2 + p[:, 0] * q[:, 0] + q[:, 0] ** 2) * c).sum() / 12 - area * cx * cx
    syy = ((p[:, 1] ** 2 + p[:, 1] * q[:, 1] + q[:, 1] ** 2) * c).sum() / 12 - area * cy * cy
    sxy = ((p[:, 0] * q[:, 1] + 2 * p[:, 0] * p[:, 1] + 2 * q[:, 0] * q[:, 1] + q[:, 0] * p[:, 1]) * c).sum() / 24 \
        - area * cx * cy
    w, v = np.linalg.eigh(np.array([[sxx, sxy], [sxy, syy]]))
    axis = v[:, int(np.argmax(w))]
    return np.array([cx, cy]), axis if axis[0] >= 0 else -axis


def _jacobian_parts(mesh, uv):
    """Per triangle: area (t,), 3D edges E (t, 3, 2) and flat edges U (t, 2, 2)."""
    m = mesh.triangulated()
    t = m.triangles
    x, u = m.vertices[t], uv[t]
    E = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]], axis=2)
    U = np.stack([u[:, 1] - u[:, 0], u[:, 2] - u[:, 0]], axis=2)
    area = 0.5 * np.linalg.norm(np.cross(E[:, :, 0], E[:, :, 1]), axis=1)
    ok = (area > 0) & (np.abs(np.linalg.det(U)) > 0) & np.isfinite(U).all(axis=(1, 2))
    return area[ok], E[ok], U[ok]


def pushforward(mesh, uv, direction):
    """(2,) area-weighted mean image of a 3D direction under the flattening, per unit area.

    Per triangle the affine map from the 3D triangle to the flat one is ``J = U (E^T E)^-1 E^T``;
    the components of ``direction`` normal to the triangle map to zero.
    """
    area, E, U = _jacobian_parts(mesh, uv)
    d = np.asarray(direction, dtype=float)
    coef = np.linalg.solve(np.einsum("tki,tkj->tij", E, E), np.einsum("tki,k->ti", E, d)[..., None])[..., 0]
    v = np.einsum("tij,tj->ti", U, coef)
    return (area[:, None] * v).sum(axis=0) / max(area.sum(), 1e-300)


def pullback(mesh, uv, direction):
    """(3,) area-weighted mean 3D tangent direction that the flattening maps to ``direction`` (2,)."""
    area, E, U = _jacobian_parts(mesh, uv)
    coef = np.linalg.solve(U, np.broadcast_to(np.asarray(direction, dtype=float), (len(U), 2))[..., None])[..., 0]
    return (area[:, None] * np.einsum("tij,tj->ti", E, coef)).sum(axis=0) / max(area.sum(), 1e-300)


def _rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def orient(blank, direction=None):
    """The blank turned as the module describes, and the 3D direction now along +X.

    Parameters
    ----------
    blank : rreo_core.blank.Blank
    direction : (3,) float, optional
        The 3D direction to lay along +X; None (or one that maps to almost nothing) turns
        the principal axis to +X instead.

    Returns
    -------
    blank : Blank
        Parts turned about the origin and moved so the bounding box starts at (0, 0).
    direction : (3,) float
        Unit 3D direction along +X of the result (stored to keep the orientation).
    """
    angle = None
    if direction is not None and np.linalg.norm(direction) > 0:
        d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        area = np.array([p.result.metrics["area_3d"] for p in blank.parts])
        v = sum(a * pushforward(p.mesh, p.uv, d) for a, p in zip(area, blank.parts)) / area.sum()
        if np.linalg.norm(v) >= MIN_PUSHFORWARD:
            angle = -np.arctan2(v[1], v[0])
    if angle is None:
        _, axis = area_axes(blank.outline)
        angle = -np.arctan2(axis[1], axis[0])
    R = _rotation(angle)
    lo = np.concatenate([lp.points for lp in blank.outline.loops]) @ R.T
    shift = -lo.min(axis=0)
    parts = []
    for p in blank.parts:  # one iteration per part
        T = np.hstack([R @ p.transform[:, :2], (R @ p.transform[:, 2] + shift)[:, None]])
        loops = tuple(dataclasses.replace(lp, points=lp.points @ R.T + shift) for lp in p.outline.loops)
        parts.append(dataclasses.replace(p, transform=T, outline=Outline(loops)))
    info = blank.info
    if info.get("cuts"):  # the lips of the cuts are drawn on the turned blank: turned with it
        info = dict(info, cuts=[dict(c, lips_2d=[(np.asarray(lip, dtype=float).reshape(-1, 2) @ R.T + shift).tolist()
                                                 for lip in c["lips_2d"]]) for c in info["cuts"]])
    turned = dataclasses.replace(blank, parts=parts, info=info)
    area = np.array([p.result.metrics["area_3d"] for p in parts])
    d3 = sum(a * pullback(p.mesh, p.uv, [1.0, 0.0]) for a, p in zip(area, parts))
    n = np.linalg.norm(d3)
    return turned, (d3 / n if n > 0 else np.zeros(3))
