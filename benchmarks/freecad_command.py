"""Time the FreeCAD command path headless: ``freecad_workbench.flatten_faces`` + ``export_dxf``.

    python benchmarks/freecad_command.py [--elements 10000] [--repeat 3]

Inside ``freecadcmd`` a doubly curved face is built (a sphere zone R = 100 mm, latitudes
-25..25 deg, 100 deg of longitude: one face with a boundary), its chord deflection is
chosen so the tessellation has about ``--elements`` triangles, and the same work as the
RREO_Flatten command (tessellate, flatten, build Shape and Sketch in the document) plus a
DXF export is timed.  FreeCAD's start-up is not included.  Prints one Markdown line.
FreeCAD's interpreter gets ezdxf from the venv that ``tests/test_freecad.py`` creates
(``~/.cache/rreo-freecad-venv``; run that test once first, or set RREO_FREECAD_VENV).
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import statistics
import subprocess
import sys
import tempfile

import benchlib as B

SCRIPT = r"""
import json, os, sys, time, traceback
try:
    import FreeCAD as App
    import Part
    import freecad_workbench as rw
    cfg = json.loads(os.environ["RREO_BENCH_CFG"])
    out = []
    face = Part.makeSphere(100.0, App.Vector(0, 0, 0), App.Vector(0, 0, 1), -25.0, 25.0, 100.0).Faces[0]
    doc = App.newDocument("bench")
    obj = doc.addObject("Part::Feature", "Zone")
    obj.Shape = face
    doc.recompute()
    for i in range(cfg["repeat"]):
        t = time.perf_counter()
        b = rw.flatten_faces(obj, ["Face1"], name="Blank%d" % i, Deflection=cfg["deflection"])
        t1 = time.perf_counter()
        rw.export_dxf(b, os.path.join(cfg["dir"], "b%d.dxf" % i))
        t2 = time.perf_counter()
        out.append(dict(flatten_s=t1 - t, dxf_s=t2 - t1, elements=int(b.Elements), iterations=int(b.Iterations),
                        converged=bool(b.Converged), d_area=float(b.AreaDistortion), area3d=float(b.Area3D),
                        area2d=float(b.Area2D), flipped=int(b.FlippedElements)))
    with open(cfg["result"], "w") as fh:
        json.dump(out, fh)
except Exception:
    with open(json.loads(os.environ["RREO_BENCH_CFG"])["result"] + ".err", "w") as fh:
        fh.write(traceback.format_exc())
    os._exit(1)
os._exit(0)
"""

#: Sphere zone area (mm^2) and the deflection -> element count model used to aim at a size:
#: a chord deflection d on radius R gives an edge of about sqrt(8 R d).
ZONE_RADIUS = 100.0
#: OCC's tessellation of the zone is denser than the equilateral model by this factor
#: (benchmarks/RESULTS.md, facts behind the code), so the deflection is scaled by it to hit
#: the target size.
TESSELLATION_DENSITY_FACTOR = 1.9


def deflection_for(elements: int) -> float:
    import math

    area = 2 * math.pi * ZONE_RADIUS ** 2 * 2 * math.sin(math.radians(25.0)) * (100.0 / 360.0)
    edge = math.sqrt(4 * area / (math.sqrt(3) * elements))  # equilateral triangles
    return TESSELLATION_DENSITY_FACTOR * edge ** 2 / (8 * ZONE_RADIUS)


def _env():
    venv = os.environ.get("RREO_FREECAD_VENV") or os.path.join(os.path.expanduser("~"), ".cache", "rreo-freecad-venv")
    site = glob.glob(os.path.join(venv, "lib", "python3*", "site-packages"))
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONPATH"] = os.pathsep.join(site[:1] + [str(B.REPO)])
    return env


def run(elements=10_000, repeat=3) -> dict:
    import peers

    exe = peers.freecadcmd_path()
    if exe is None:
        return dict(error="freecadcmd is not installed")
    with tempfile.TemporaryDirectory() as d:
        script = os.path.join(d, "bench.py")
        with open(script, "w") as fh:
            fh.write(SCRIPT)
        res = os.path.join(d, "res.json")
        env = _env()
        env["RREO_BENCH_CFG"] = json.dumps(dict(repeat=repeat, deflection=deflection_for(elements), dir=d, result=res))
        p = subprocess.run([exe, script], env=env, capture_output=True, text=True, timeout=1800)
        if not os.path.exists(res):
            err = open(res + ".err").read() if os.path.exists(res + ".err") else p.stderr[-1000:]
            return dict(error=err.strip().splitlines()[-1] if err.strip() else f"exit {p.returncode}")
        with open(res) as fh:
            runs = json.load(fh)
    return dict(runs=runs, flatten_med=statistics.median(r["flatten_s"] for r in runs),
                dxf_med=statistics.median(r["dxf_s"] for r in runs))


def markdown(r) -> str:
    if "error" in r:
        return f"**FreeCAD command** (headless `flatten_faces` + `export_dxf`): not run ({r['error']})"
    f = r["runs"][0]
    return (f"**FreeCAD command** (headless `freecad_workbench.flatten_faces` on a sphere-zone face, "
            f"{f['elements']} triangles, as RREO_Flatten does: tessellate, flatten, Shape + Sketch; then "
            f"`export_dxf`): flatten median {r['flatten_med']:.2f} s, DXF export {r['dxf_med']:.3f} s, "
            f"{len(r['runs'])} run(s) in one FreeCAD session (start-up excluded); {f['iterations']} iterations, "
            f"converged {f['converged']}, D_area {f['d_area']:.2e}, area 2D/3D - 1 = {f['area2d'] / f['area3d'] - 1:+.1e}, "
            f"{f['flipped']} flips.")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--elements", type=int, default=10_000)
    p.add_argument("--repeat", type=int, default=3)
    a = p.parse_args(argv)
    print(markdown(run(a.elements, a.repeat)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
