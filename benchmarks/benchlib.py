"""Shared pieces of the benchmark scripts: paths, meshes, method runners, Markdown tables.

The benchmarks call the public API only (``rreo_core.flatten``, ``rreo_core.peers``,
``rreo_core.metrics.distortion``), so they measure whatever solver is installed when run.
Every method's blank is measured by the same function on the same mesh: when a mesh has
quads, the peers (triangle-only) run on ``mesh.triangulated()`` and the metrics of EVERY
method of that row are computed on that triangulated mesh (same vertices, so any ``uv``
applies), while this solver itself runs on the native quads.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
#: Real public test files, ``../shared/data/real`` from the repository root (never copied in).
REAL = (REPO / ".." / "shared" / "data" / "real").resolve()
MACHINA_STEP = REAL / "machina-labs__application_engineer_hw_2.stp"
#: A method whose first run takes longer than this (seconds) is not repeated.
LONG_RUN_S = 30.0
#: libigl ARAP iterations (started from libigl LSCM), as ``peers.igl_arap``.
ARAP_ITERATIONS = 50
#: FreeCAD flatmesh relaxation steps (``findFlatNodes(5, 0.95)`` in ``peers``).
FLATMESH_STEPS = 5

sys.path.insert(0, str(REPO / "tests"))  # tests/surfaces.py: the generated surfaces


def log(*args):
    """Progress to stderr (stdout carries the tables)."""
    print(*args, file=sys.stderr, flush=True)


def real(name: str) -> Path:
    """Path of a real test file; raises FileNotFoundError with the folder when absent."""
    p = REAL / name
    if not p.exists():
        raise FileNotFoundError(f"{p} not found (the real test data folder ../shared/data/real is absent)")
    return p


def machina_face1():
    """The Machina flange Face1 (doubly curved skin, 5 holes) tessellated by ``rreo_core.cad``."""
    from rreo_core.cad import load_meshes  # lazy: needs cadquery/OCP

    meshes, _ = load_meshes(real(MACHINA_STEP.name), faces=[1])
    return meshes[0]


def read_real(name: str):
    from rreo_core.formats.meshfiles import read_mesh

    return read_mesh(real(name))


def describe(mesh) -> str:
    """``"1865 (54 tri + 1811 quad)"`` or ``"22704 tri"``."""
    t, q = len(mesh.triangles), len(mesh.quads)
    if q == 0:
        return f"{t} tri"
    if t == 0:
        return f"{q} quad"
    return f"{t + q} ({t} tri + {q} quad)"


def metric_mesh(mesh):
    """The mesh every method's metrics are computed on (triangulated when it has quads)."""
    return mesh.triangulated() if len(mesh.quads) else mesh


# ---------------------------------------------------------------------------------------------
# methods: each returns dict(uv, time_s, iterations, info); ``time_s`` is wall time of the call
# (for FreeCAD flatmesh: the time inside FreeCAD, without its start-up)


def run_rreo(mesh, mode="fast", init="auto", **options):
    from rreo_core import flatten

    t = time.perf_counter()
    r = flatten(mesh, mode=mode, init=init, **options)
    dt = time.perf_counter() - t
    info = dict(
        stop_reason=r.stop_reason,
        converged=bool(r.converged),
        factorizations=int(getattr(r, "factorizations", 0)),
        timings=dict(getattr(r, "timings", {}) or {}),
        init=r.options.get("init", init) if isinstance(r.options, dict) else init,
        warnings=list(r.warnings),
    )
    return dict(uv=r.uv, time_s=dt, iterations=int(r.iterations), info=info)


def run_igl_lscm(mesh):
    import peers

    t = time.perf_counter()
    uv = peers.igl_lscm(mesh)
    return dict(uv=uv, time_s=time.perf_counter() - t, iterations=None, info={})


def run_igl_arap(mesh, iterations=ARAP_ITERATIONS):
    import peers

    t = time.perf_counter()
    uv = peers.igl_arap(mesh, iterations)
    return dict(uv=uv, time_s=time.perf_counter() - t, iterations=iterations, info={})


def run_igl_slim(mesh, iterations=ARAP_ITERATIONS):
    import peers

    t = time.perf_counter()
    uv = peers.igl_slim(mesh, iterations)
    return dict(uv=uv, time_s=time.perf_counter() - t, iterations=iterations, info={})


def run_flatmesh(mesh):
    import peers

    uv, t_in = peers.freecad_flatmesh(mesh)
    return dict(uv=uv, time_s=t_in, iterations=FLATMESH_STEPS, info={"time_inside_freecad": True})


def have_igl() -> bool:
    try:
        import igl  # noqa: F401
    except ImportError:
        return False
    return True


def have_freecad() -> bool:
    import peers

    return peers.freecadcmd_path() is not None


def measure(mesh, uv) -> dict:
    """``rreo_core.metrics.distortion`` of ``uv`` on :func:`metric_mesh` of ``mesh``."""
    from rreo_core.metrics import distortion

    return distortion(metric_mesh(mesh), np.asarray(uv, dtype=float))


def timed_side_by_side(mesh, methods, repeat=3, long_run_s=LONG_RUN_S):
    """Run all ``methods`` ``repeat`` times, interleaved (one round = every method once).

    Parameters
    ----------
    mesh : SurfaceMesh
    methods : list of (label, callable(mesh) -> dict)
    repeat : int
        Rounds; a method whose first run took more than ``long_run_s`` runs only once.

    Returns
    -------
    dict label -> dict(first run's result, ``times`` list, ``time_med``, ``error`` or None)
    """
    out = {label: dict(times=[], error=None, result=None) for label, _ in methods}
    for rnd in range(max(1, int(repeat))):
        for label, fn in methods:
            slot = out[label]
            if slot["error"] is not None or (rnd > 0 and slot["times"] and slot["times"][0] > long_run_s):
                continue
            try:
                res = fn(mesh)
            except Exception as exc:  # a peer failing must not stop the benchmark
                slot["error"] = f"{type(exc).__name__}: {str(exc).splitlines()[0][:120] if str(exc) else ''}"
                log(f"    {label}: FAILED {slot['error']}")
                continue
            slot["times"].append(res["time_s"])
            if slot["result"] is None:
                slot["result"] = res
            log(f"    {label}: {res['time_s']:.3f} s")
    for slot in out.values():
        slot["time_med"] = statistics.median(slot["times"]) if slot["times"] else None
    return out


# ---------------------------------------------------------------------------------------------
# formatting


def fmt_time(t):
    if t is None:
        return "-"
    if t < 0.01:
        return f"{t * 1000:.2f} ms"
    if t < 10:
        return f"{t:.3f} s"
    return f"{t:.1f} s"


def fmt_sci(x, digits=2):
    return "-" if x is None else f"{x:.{digits}e}"


def md_table(header, rows) -> str:
    """A Markdown table of strings."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def save_figure(fig, path, dpi):
    """Write ``fig`` to ``path`` whole or not at all (a temporary beside it, then a rename), and close it."""
    import matplotlib.pyplot as plt

    tmp = f"{path}.tmp.png"
    fig.savefig(tmp, dpi=dpi)
    plt.close(fig)
    os.replace(tmp, path)


def versions() -> dict:
    import numpy
    import scipy

    from rreo_core.numerics import linalg

    v = dict(python=sys.version.split()[0], numpy=numpy.__version__, scipy=scipy.__version__,
             backend=linalg.backend_name())
    from importlib import metadata

    for dist in ("libigl", "scikit-sparse", "matplotlib", "cadquery"):
        try:
            v[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            v[dist] = "absent"
    v["RREO_SOLVER"] = os.environ.get("RREO_SOLVER", "")
    return v
