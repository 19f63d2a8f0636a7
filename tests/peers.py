"""Peer flatteners for side-by-side comparison in tests and benchmarks (not used by the product).

libigl (``pip install libigl``, test extra) is imported lazily; FreeCAD's own ``flatmesh`` is
run through ``freecadcmd`` in a subprocess (it lives in FreeCAD's interpreter).

Every peer gets the triangulated mesh without unused vertices (:func:`compact`): flatmesh
returns garbage for a mesh with a vertex no triangle uses, and libigl's boundary and LSCM
code would see such a vertex as an isolated component.  The ``uv`` returned has a row per
vertex of the mesh given, NaN for the unused ones (as ``rreo_core.flatten`` returns).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np

from rreo_core.mesh import SurfaceMesh


def _igl():
    try:
        import igl  # type: ignore
    except ImportError as exc:  # pragma: no cover - optional
        raise ImportError("libigl is needed for the comparison: pip install libigl") from exc
    return igl


def compact(mesh: SurfaceMesh):
    """The triangulated mesh with unused vertices dropped, and the original id of each vertex.

    Returns
    -------
    tri : SurfaceMesh
        Triangles only, every vertex used.
    ids : (k,) int
        ``tri.vertices[i] == mesh.vertices[ids[i]]``.
    """
    m = mesh.triangulated() if len(mesh.quads) else mesh
    if m.used_vertices.all():
        return m, np.arange(m.n_vertices)
    return m.submesh()


def scatter(uv, ids, n_vertices: int) -> np.ndarray:
    """(n_vertices, 2) float: ``uv`` of the compacted mesh at ``ids``, NaN elsewhere."""
    out = np.full((n_vertices, 2), np.nan)
    out[ids] = np.asarray(uv, dtype=np.float64)[:, :2]
    return out


def _arrays(m: SurfaceMesh):
    return (np.ascontiguousarray(m.vertices, dtype=np.float64),
            np.ascontiguousarray(m.triangles, dtype=np.int64))


def _lscm_compact(m: SurfaceMesh) -> np.ndarray:
    igl = _igl()
    V, F = _arrays(m)
    b = np.asarray(igl.boundary_loop(F), dtype=np.int64)
    a = b[np.argmax(np.linalg.norm(V[b] - V[b[0]], axis=1))]
    c = b[np.argmax(np.linalg.norm(V[b] - V[a], axis=1))]
    bc = np.array([[0.0, 0.0], [np.linalg.norm(V[a] - V[c]), 0.0]])
    uv, _ = igl.lscm(V, F, np.array([a, c], dtype=np.int64), bc)
    return np.asarray(uv)


def igl_lscm(mesh: SurfaceMesh) -> np.ndarray:
    """libigl LSCM (two farthest boundary vertices pinned) on the triangulated mesh."""
    m, ids = compact(mesh)
    return scatter(_lscm_compact(m), ids, mesh.n_vertices)


def igl_arap(mesh: SurfaceMesh, iterations: int = 50, init=None) -> np.ndarray:
    """libigl ARAP parameterisation (free boundary) started from LSCM, as in libigl's tutorial.

    ``init``, if given, is a (n, 2) start for the vertices of ``mesh``.
    """
    igl = _igl()
    m, ids = compact(mesh)
    V, F = _arrays(m)
    uv0 = _lscm_compact(m) if init is None else np.asarray(init, dtype=np.float64)[ids]
    data = igl.ARAPData()
    data.max_iter = int(iterations)
    # one pinned vertex removes the translation mode (the energy is rotation invariant, so
    # the result is the free-boundary ARAP map); with_dynamics=True as in libigl's tutorial
    # barely moves from the start in this binding.
    b = np.zeros(1, dtype=np.int32)
    igl.arap_precomputation(V, F, 2, b, data)
    uv0 = np.ascontiguousarray(uv0, dtype=np.float64)
    return scatter(igl.arap_solve(np.ascontiguousarray(uv0[b]), data, uv0), ids, mesh.n_vertices)


def igl_slim(mesh: SurfaceMesh, iterations: int = 50) -> np.ndarray:
    """libigl SLIM (symmetric Dirichlet energy, free boundary) started from LSCM.

    LSCM's start is scaled to the surface's area first: the symmetric Dirichlet energy is not
    scale invariant and SLIM's local-global steps need a start near the right size.
    """
    igl = _igl()
    m, ids = compact(mesh)
    V, F = _arrays(m)
    uv0 = _lscm_compact(m)
    d1, d2 = uv0[F[:, 1]] - uv0[F[:, 0]], uv0[F[:, 2]] - uv0[F[:, 0]]
    a2 = 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]).sum()
    uv0 = np.asfortranarray(uv0 * np.sqrt(m.area() / a2))
    data = igl.slim_precompute(np.asfortranarray(V), np.asfortranarray(F.astype(np.int32)), uv0,
                               igl.MappingEnergyType.SYMMETRIC_DIRICHLET, np.zeros(0, dtype=np.int32),
                               np.zeros((0, 2), order="F"), 0.0)
    uv = igl.slim_solve(data, int(iterations))
    return scatter(uv, ids, mesh.n_vertices)


FLATMESH_SCRIPT = r"""
import os, sys, json, time, traceback
try:
    import numpy as np
    import flatmesh
    d = np.load(os.environ["RREO_FLATMESH_IN"])
    t = time.perf_counter()
    u = flatmesh.FaceUnwrapper(d["v"].astype(np.float64), d["f"].astype(np.int64))
    u.findFlatNodes(int(os.environ["RREO_FLATMESH_STEPS"]), 0.95)
    uv = np.asarray(u.ze_nodes)
    dt = time.perf_counter() - t
    np.save(os.environ["RREO_FLATMESH_OUT"], uv)
    with open(os.environ["RREO_FLATMESH_OUT"] + ".json", "w") as fh:
        json.dump({"time_s": dt}, fh)
except Exception:
    traceback.print_exc()
    os._exit(1)
os._exit(0)
"""


def freecadcmd_path():
    """Path of ``freecadcmd`` (Debian) or ``FreeCADCmd``, or None."""
    return shutil.which("freecadcmd") or shutil.which("FreeCADCmd")


def freecad_flatmesh(mesh: SurfaceMesh, timeout: float = 600.0, steps: int = 5):
    """FreeCAD's own flattener (LSCM + 5 elastic relaxations, nu = 0.9 hard-coded).

    Runs ``flatmesh.FaceUnwrapper(...).findFlatNodes(steps, 0.95)`` in ``freecadcmd``
    (FreeCAD's Unwrap command uses 5 steps).

    Returns
    -------
    uv : (n, 2) float
    time_s : float
        Time inside FreeCAD, excluding its start-up.
    """
    exe = freecadcmd_path()
    if exe is None:
        raise FileNotFoundError("freecadcmd is not installed")
    m, ids = compact(mesh)
    with tempfile.TemporaryDirectory() as d:
        inp = os.path.join(d, "in.npz")
        out = os.path.join(d, "out.npy")
        script = os.path.join(d, "flat.py")
        np.savez(inp, v=m.vertices, f=m.triangles)
        with open(script, "w") as fh:
            fh.write(FLATMESH_SCRIPT)
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
        env.update(RREO_FLATMESH_IN=inp, RREO_FLATMESH_OUT=out, RREO_FLATMESH_STEPS=str(int(steps)))
        p = subprocess.run([exe, script], env=env, capture_output=True, text=True, timeout=timeout)
        if p.returncode != 0 or not os.path.exists(out):
            raise RuntimeError(f"flatmesh failed: {p.stderr[-2000:]}{p.stdout[-500:]}")
        with open(out + ".json") as fh:
            info = json.load(fh)
        return scatter(np.load(out), ids, mesh.n_vertices), float(info["time_s"])


if __name__ == "__main__":  # pragma: no cover
    sys.exit(0)
