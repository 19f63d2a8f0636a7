"""Why FreeCAD's flatmesh can sit below the paper's nu curve: its registration of the rest shape.

    python benchmarks/frontier_registration.py            # the recliner bracket, triangulated
    python benchmarks/frontier_registration.py --nu 0.9 --part compas__mesh.obj

flatmesh (``MeshFlatteningLscmRelax.cpp``, ``relax``) places each 3D triangle's rest shape on
the flat one by its first edge (corner 0 on corner 0, edge 0-1 along edge 0-1), where RR/EO
uses the least-squares rotation about the centroid.  This script

1. runs flatmesh on the same triangles with their corners cyclically renumbered: its answer
   changes (this solver's does not);
2. runs a small relaxation of its own here (linear CST on the current flat element, K u = f
   to convergence) with either registration, from this solver's blank: with the
   least-squares one it stays on this solver's blank, with the first-edge one it lands on
   flatmesh's fixed point, and with the exact area strain (``area_strain="exact"``) where
   this solver goes.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

import benchlib as B


def rest_in_plane(V, T):
    """(m, 3, 2): each 3D triangle in its own frame (corner 0 at 0, edge 0-1 along x)."""
    e1, e2 = V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]]
    l1 = np.linalg.norm(e1, axis=1)
    ex = e1 / l1[:, None]
    out = np.zeros((len(T), 3, 2))
    out[:, 1, 0] = l1
    out[:, 2, 0] = (e2 * ex).sum(axis=1)
    out[:, 2, 1] = np.linalg.norm(np.cross(e2, ex), axis=1)
    return out


def _rot(c, s):
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def register(rest, x, how):
    """The rest shapes placed on the current flat triangles ``x`` (m, 3, 2)."""
    if how == "first edge":
        d = x[:, 1] - x[:, 0]
        n = np.hypot(d[:, 0], d[:, 1])
        return x[:, :1] + np.einsum("eij,ekj->eki", _rot(d[:, 0] / n, d[:, 1] / n), rest - rest[:, :1])
    r0, x0 = rest.mean(axis=1, keepdims=True), x.mean(axis=1, keepdims=True)
    H = np.einsum("eki,ekj->eij", rest - r0, x - x0)
    a = np.arctan2(H[:, 0, 1] - H[:, 1, 0], H[:, 0, 0] + H[:, 1, 1])
    y = x0 + np.einsum("eij,ekj->eki", _rot(np.cos(a), np.sin(a)), rest - r0)
    if how == "exact area":
        ex = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]], -1)
        ey = np.stack([y[:, 1] - y[:, 0], y[:, 2] - y[:, 0]], -1)
        G = ey @ np.linalg.inv(ex)
        k = (1 + np.linalg.det(G)) / np.trace(G, axis1=1, axis2=2)
        y = x0 + k[:, None, None] * (y - x0)
    return y


def cst(x, D):
    """(m, 6, 6) stiffness of the current flat triangles (E = 1, plane stress ``D``)."""
    v = [x[:, 2] - x[:, 1], x[:, 0] - x[:, 2], x[:, 1] - x[:, 0]]
    a2 = v[2][:, 0] * (-v[1][:, 1]) + v[2][:, 1] * v[1][:, 0]
    Bm = np.zeros((len(x), 3, 6))
    for j in range(3):  # the three corners
        Bm[:, 0, 2 * j] = v[j][:, 1]
        Bm[:, 1, 2 * j + 1] = -v[j][:, 0]
        Bm[:, 2, 2 * j] = -v[j][:, 0]
        Bm[:, 2, 2 * j + 1] = v[j][:, 1]
    Bm /= a2[:, None, None]
    return np.einsum("eai,ab,ebj->eij", Bm, D, Bm) * (0.5 * np.abs(a2))[:, None, None]


def relax(mesh, uv, nu, how, tol=1e-12, max_iter=300):
    """K(x) q = k(x) (E'' - x) to convergence, full steps (flatmesh's relax with weight 1)."""
    V, T = mesh.vertices, mesh.triangles
    rest, n = rest_in_plane(V, T), len(V)
    D = np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]]) / (1 - nu * nu)
    dof = np.stack([2 * T, 2 * T + 1], -1).reshape(-1, 6)
    fix = np.array([2 * T[0, 0], 2 * T[0, 0] + 1, 2 * T[0, 1] + 1])
    free = np.setdiff1d(np.arange(2 * n), fix)
    x = np.array(uv, dtype=float)
    for it in range(max_iter):  # iterations of the fixed point
        xe = x[T]
        Ke = cst(xe, D)
        f = np.einsum("eij,ej->ei", Ke, (register(rest, xe, how) - xe).reshape(-1, 6))
        K = sp.coo_matrix((Ke.ravel(), (np.repeat(dof, 6, 1).ravel(), np.tile(dof, (1, 6)).ravel())),
                          shape=(2 * n, 2 * n)).tocsc()
        F = np.bincount(dof.ravel(), f.ravel(), minlength=2 * n)
        q = np.zeros(2 * n)
        q[free] = sla.spsolve(K[free][:, free], F[free])
        x += q.reshape(-1, 2)
        if np.sqrt((q * q).sum() / n / mesh.area()) < tol:
            break
    return x, it + 1


def main(argv=None):
    import peers
    from rreo_core import SurfaceMesh, flatten

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--part", default="dynaexamples__recliner_bracket.k", help="a file of ../shared/data/real")
    p.add_argument("--nu", type=float, default=0.9)
    a = p.parse_args(argv)
    tri = B.metric_mesh(B.read_real(a.part))
    B.log(f"{a.part}: {B.describe(tri)}")
    rows = []

    def row(label, uv, note=""):
        m = B.measure(tri, uv)
        rows.append([label, f"{m['d_area']:.5e}", f"{m['angle_error_deg']:.5f}", f"{m['area_ratio'] - 1:+.2e}", note])

    for shift in range(3):  # renumber every triangle's corners 0-1-2 -> shift...
        t = np.roll(tri.triangles, -shift, axis=1)
        m2 = SurfaceMesh(tri.vertices, t)
        if B.have_freecad():
            row(f"flatmesh (5 steps), corners shifted by {shift}", peers.freecad_flatmesh(m2)[0])
        row(f"rreo nu {a.nu:g}, corners shifted by {shift}", flatten(m2, nu=a.nu).uv)
    start = flatten(tri, nu=a.nu).uv
    for how in ("least squares", "first edge", "exact area"):
        x, it = relax(tri, start, a.nu, how)
        row(f"relaxation here, {how} registration", x, f"{it} iterations from rreo's blank")
    row(f"rreo nu {a.nu:g}, area_strain='exact'", flatten(tri, nu=a.nu, area_strain="exact").uv)
    print(B.md_table(["map", "D_area", "angle err (deg)", "area ratio - 1", "note"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
