"""Warped quads: kept as Q4 elements or split into two triangles, against an exact development.

A cylinder (R 50 mm, 2 rad, 60 mm high) meshed with a skewed quad grid: every corner lies on the
cylinder, so the exact flat position of each vertex is known (R * theta, y), but the quads are
warped by the skew.  The blank of each mesh is developed twice through the real engine
(``rreo_core.blank.develop``): with the folded quads split (what develop does, see
``rreo_core.repair.split_folded_quads``) and with the split turned off.  Printed per mesh: the
largest fold, the largest distance of a blank vertex from its exact position after the best rigid
fit (mirror allowed), and the blank's area error.  Run: ``PYTHONPATH=. python benchmarks/warped_quads.py``.
"""

from __future__ import annotations

from unittest import mock

import numpy as np

from rreo_core import repair
from rreo_core.blank import develop
from rreo_core.local import rigid_fit
from rreo_core.mesh import SurfaceMesh

R, PHI, H, NV = 50.0, 2.0, 60.0, 6
#: (cells around, skew in cells per row): folds from 0 to about 37 degrees.
CASES = [(12, 0.0), (24, 1.0), (12, 0.5), (12, 1.0), (8, 1.0), (8, 1.5), (6, 1.5)]


def skewed_cylinder(nu, skew):
    """Vertices, quads and exact flat positions of the skewed grid."""
    i, j = np.meshgrid(np.arange(nu + 1), np.arange(NV + 1))
    th = (i + skew * j) * PHI / nu
    v = np.stack([R * np.sin(th.ravel()), (j * H / NV).ravel(), R * np.cos(th.ravel())], axis=1)
    ids = np.arange(v.shape[0]).reshape(NV + 1, nu + 1)
    q = np.stack([ids[:-1, :-1], ids[1:, :-1], ids[1:, 1:], ids[:-1, 1:]], axis=-1).reshape(-1, 4)
    return v, q, np.stack([R * th.ravel(), (j * H / NV).ravel()], axis=1)


def distance_to_exact(uv, exact):
    """Largest vertex distance after the best rigid fit, mirror images allowed (mm)."""
    best = np.inf
    for e in (exact, exact * [1.0, -1.0]):
        Rm, t = rigid_fit(uv, e)
        best = min(best, float(np.linalg.norm(uv @ Rm.T + t - e, axis=1).max()))
    return best


def develop_both(mesh):
    split = develop([mesh], force=True, repair=False)
    keep = lambda m, *a, **k: (m, 0, 0.0)  # noqa: E731 - the split turned off
    with mock.patch.object(repair, "split_folded_quads", keep):
        kept = develop([mesh], force=True, repair=False)
    return kept, split


def main():
    exact_area = R * PHI * H
    print("| quads around | skew | largest fold (deg) | kept as quads: max distance (mm) / area error "
          "| split: max distance (mm) / area error |")
    print("|---|---|---|---|---|")
    for nu, skew in CASES:
        v, q, exact = skewed_cylinder(nu, skew)
        mesh = SurfaceMesh(v, quads=q)
        fold = float(repair.quad_folds(mesh)[0].max())
        cells = []
        for b in develop_both(mesh):
            cells.append(f"{distance_to_exact(b.parts[0].uv, exact):.3f} / {b.metrics['blank_area'] / exact_area - 1:+.3%}")
        print(f"| {nu} | {skew} | {fold:.1f} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main()
