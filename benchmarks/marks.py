"""Marks (issue 19): accuracy of bend lines and round trips, and the time of the 2D <-> 3D map.

    python benchmarks/marks.py

1. Bent profiles (plane, 90 degree bend of radius R, plane, 100 mm wide) through
   ``flatten_faces``: the error of the bend lines' distance (R pi / 2), length (100) and
   straightness, and the time of the automatic marks next to the time of the whole flatten.
2. A cylinder patch meshed at several sizes: ``to_2d`` / ``to_3d`` of 10 000 points (time,
   round-trip error) and the distance errors against the exact development.
"""

import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))

from benchlib import md_table  # noqa: E402


def bends():
    import cadquery as cq  # noqa: F401

    from rreo_core.cad.cadquery import flatten_faces
    from rreo_core.cad.marks import attach_marks
    from rreo_core.cad.cadquery import select_faces
    from test_cad_marks import bent_profile

    rows = []
    for R in (2.0, 5.0, 10.0, 25.0, 50.0):
        solid, faces = bent_profile(R)
        t0 = time.perf_counter()
        blank = flatten_faces(solid, faces, marks="none")
        t_flat = time.perf_counter() - t0
        topo, numbers = select_faces(solid, faces)
        t0 = time.perf_counter()
        attach_marks(blank, topo, {"faces": numbers, "linear_deflection": blank.info["deflection"]})
        t_marks = time.perf_counter() - t0
        b = [m for m in blank.marks if m.kind == "bend"]
        d = [(m.points[-1] - m.points[0]) / np.linalg.norm(m.points[-1] - m.points[0]) for m in b]
        n = np.array([-d[0][1], d[0][0]])
        gap = abs((b[1].points - b[0].points[0]) @ n)
        rows.append([f"{R:g}", f"{np.abs(gap - R * math.pi / 2).max():.1e}",
                     f"{max(abs(m.length - 100.0) for m in b):.1e}",
                     f"{abs(d[0][0] * d[1][1] - d[0][1] * d[1][0]):.1e}", f"{t_flat:.2f}", f"{t_marks:.3f}"])
    print(md_table(["R mm", "gap error mm", "length error mm", "sin(angle) between", "flatten s", "auto marks s"],
                   rows))


def mapping():
    from rreo_core.blank import develop
    from surfaces import cylinder_patch

    rows = []
    rng = np.random.default_rng(0)
    R, phi, H = 80.0, 2.0, 60.0
    for nu, nv in ((24, 10), (96, 40), (384, 160)):
        mesh, exact = cylinder_patch("tri", R=R, phi=phi, H=H, nu=nu, nv=nv)
        blank = develop(mesh)
        tri = mesh.triangles[rng.integers(0, len(mesh.triangles), 10_000)]
        w = rng.dirichlet(np.ones(3), size=len(tri))
        xyz = np.einsum("nk,nkd->nd", w, mesh.vertices[tri])
        want = np.einsum("nk,nkd->nd", w, exact[tri])
        t0 = time.perf_counter()
        uv = blank.to_2d(xyz)
        t2 = time.perf_counter() - t0
        t0 = time.perf_counter()
        back = blank.to_3d(uv)
        t3 = time.perf_counter() - t0
        i, j = rng.integers(0, len(uv), (2, 2000))
        derr = np.abs(np.linalg.norm(uv[i] - uv[j], axis=1) - np.linalg.norm(want[i] - want[j], axis=1)).max()
        rows.append([f"{mesh.n_elements}", f"{t2:.3f}", f"{t3:.3f}", f"{np.abs(back - xyz).max():.1e}", f"{derr:.1e}"])
    print(md_table(["triangles", "to_2d 1e4 pts s", "to_3d 1e4 pts s", "round trip mm", "distance error mm"], rows))


if __name__ == "__main__":
    bends()
    print()
    mapping()
