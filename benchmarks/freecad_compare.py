"""FreeCAD side of the benchmark: our RREO_Flatten path vs FreeCAD's own ``flatmesh``.

Run inside FreeCAD (its numpy, the venv's ezdxf on PYTHONPATH, see tests/test_freecad.py)::

    RREO_BENCH_OUT=/tmp/fc_bench.json PYTHONPATH=<venv site-packages>:<repo> \\
        freecadcmd benchmarks/freecad_compare.py

Face: a spherical cap (R 100 mm, 40 deg half-angle), a doubly curved face, meshed by the
workbench's adapter to about 1e4 triangles.  Measured:

- ``rreo``: the time of ``flatten_faces`` (tessellation + develop + Shape + Sketch, what the
  command does on OK) and the engine's metrics;
- ``flatmesh``: FreeCAD's ``FaceUnwrapper(nodes, tris).findFlatNodes(5, 0.95)`` (LSCM + 5
  relaxation steps) on the SAME mesh, its time and the same metrics computed by
  :func:`rreo_core.metrics.distortion`.

Writes JSON to ``RREO_BENCH_OUT`` (FreeCAD prints a banner on stdout).
"""

import json
import os
import time
import traceback


def main():
    import numpy as np

    import FreeCAD as App
    import flatmesh

    import freecad_workbench as rw
    from freecad_workbench import adapter
    from rreo_core.metrics import distortion

    out = {}
    doc = App.newDocument("bench")
    s = doc.addObject("Part::Sphere", "Cap")
    s.Radius, s.Angle1, s.Angle2 = 100.0, -90.0, -50.0
    doc.recompute()
    deflection = float(os.environ.get("RREO_BENCH_DEFLECTION", "0.03"))
    t0 = time.perf_counter()
    b = rw.flatten_faces(s, ["Face1"], Deflection=deflection)
    m = b.Proxy.engine_blank.metrics  # the properties are text for reading (AreaDistortion "3.2e-05 (...)")
    out["rreo"] = {
        "time_s": time.perf_counter() - t0,
        "elements": b.Elements,
        "iterations": b.Iterations,
        "d_area": m["d_area"],
        "angle_distortion": m["angle_distortion"],
        "flipped": b.FlippedElements,
        "area_ratio": m["area_2d"] / m["area_3d"],
    }
    (mesh,), _ = adapter.meshes_from_links(b.Source, deflection=deflection)
    eng = b.Proxy.blank(b)
    out["rreo"]["angle_error_deg"] = eng.metrics["angle_error_deg"]
    nodes = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    tris = np.ascontiguousarray(mesh.triangles, dtype=np.int64)
    t0 = time.perf_counter()
    fu = flatmesh.FaceUnwrapper(nodes, tris)
    fu.findFlatNodes(5, 0.95)
    uv = np.asarray(fu.ze_nodes, dtype=float)
    t_fm = time.perf_counter() - t0
    m = distortion(mesh, uv)
    out["flatmesh"] = {
        "time_s": t_fm,
        "elements": mesh.n_elements,
        "d_area": m["d_area"],
        "angle_distortion": m["angle_distortion"],
        "angle_error_deg": m["angle_error_deg"],
        "flipped": m["flipped"],
        "area_ratio": m["area_2d"] / m["area_3d"],
    }
    out["face"] = "spherical cap R100 mm, 40 deg half-angle"
    out["freecad"] = ".".join(App.Version()[:3])
    return out


if __name__ in ("__main__", "freecad_compare"):
    path = os.environ.get("RREO_BENCH_OUT", "freecad_compare.json")
    code = 0
    try:
        res = main()
    except Exception:
        res = {"error": traceback.format_exc()}
        code = 1
    with open(path, "w") as fh:
        json.dump(res, fh, indent=1)
    os._exit(code)
