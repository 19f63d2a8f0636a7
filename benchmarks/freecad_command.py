"""Time the FreeCAD command path headless: ``freecad_workbench.flatten_faces`` + ``export_dxf``.

    python benchmarks/freecad_command.py [--elements 10000] [--repeat 3]
    python benchmarks/freecad_command.py --interactions [--repo CHECKOUT] [--json OUT]

Inside ``freecadcmd`` a doubly curved face is built (a sphere zone R = 100 mm, latitudes
-25..25 deg, 100 deg of longitude: one face with a boundary), its chord deflection is
chosen so the tessellation has about ``--elements`` triangles, and the same work as the
RREO_Flatten command (tessellate, flatten, build Shape and Sketch in the document) plus a
DXF export is timed.  FreeCAD's start-up is not included.  Prints one Markdown line.
FreeCAD's interpreter gets ezdxf from the venv that ``tests/test_freecad.py`` creates
(``~/.cache/rreo-freecad-venv``; run that test once first, or set RREO_FREECAD_VENV).

``--interactions`` replays what a user does with the task panel on real parts (the Machina
flange Face1, the race-car nose Face7 and Face11, a cylinder, a sphere cap), each with the
default tessellation: Flatten (create + first preview), OK (the panel applies its values and
recomputes), edit + Cancel, a recompute of the untouched part, one parameter change, and
save / reopen / DXF export.  It times each step and counts the solves (calls of
``rreo_core.cad.develop_cad_meshes``) of each; ``--repo`` runs another checkout (e.g. an
older commit exported with ``git archive``) for a before/after comparison.  The table gives the
CPU seconds of FreeCAD's process (wall seconds are in ``--json``: on a shared machine they
measure the neighbours).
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
        m = b.Proxy.engine_blank.metrics
        out.append(dict(flatten_s=t1 - t, dxf_s=t2 - t1, elements=int(b.Elements), iterations=int(b.Iterations),
                        converged=bool(b.Converged), d_area=m["d_area"], area3d=m["area_3d"],
                        area2d=m["area_2d"], flipped=int(b.FlippedElements)))
    with open(cfg["result"], "w") as fh:
        json.dump(out, fh)
except Exception:
    with open(json.loads(os.environ["RREO_BENCH_CFG"])["result"] + ".err", "w") as fh:
        fh.write(traceback.format_exc())
    os._exit(1)
os._exit(0)
"""

INTERACTIONS = r"""
import json, os, sys, time, traceback
import FreeCAD as App
import Part
import rreo_core.cad as rc
import freecad_workbench as rw
from freecad_workbench.parameters import PARAMETERS

cfg = json.loads(os.environ["RREO_BENCH_CFG"])
solves = [0]
real_develop = rc.develop_cad_meshes


def counting(*a, **k):
    solves[0] += 1
    return real_develop(*a, **k)


rc.develop_cad_meshes = counting


def part(doc, case):
    if case["kind"] == "step":
        obj = doc.addObject("Part::Feature", "Part")
        obj.Shape = Part.read(case["path"])
    elif case["kind"] == "cylinder":
        obj = doc.addObject("Part::Cylinder", "Cylinder")
        obj.Radius, obj.Height, obj.Angle = 20.0, 40.0, 150.0
    else:
        obj = doc.addObject("Part::Sphere", "Sphere")
        obj.Radius, obj.Angle1, obj.Angle2 = 100.0, -90.0, -60.0
    doc.recompute()
    return obj


def apply_panel(b):
    # what the task panel's apply() does before each recompute: set every field
    for p in PARAMETERS:
        setattr(b, p.name, getattr(b, p.name))


def step(rows, name, fn):
    if cfg["short"] and len(rows) >= 2:
        return  # --short: Flatten and OK only
    before, t, c = solves[0], time.perf_counter(), time.process_time()
    err = None
    try:
        fn()
    except Exception as exc:
        err = f"{type(exc).__name__}: {exc}"[:200]
    rows.append(dict(action=name, seconds=time.perf_counter() - t, cpu_s=time.process_time() - c,
                     solves=solves[0] - before, error=err))


out = []
for case in cfg["cases"]:
    doc = App.newDocument("bench")
    obj = part(doc, case)
    rows = []
    step(rows, "flatten (first preview)", lambda: rw.flatten_faces(obj, case["faces"], name="Blank"))
    b = doc.getObject("Blank")
    if b is None:
        out.append(dict(case=case["name"], rows=rows, elements=0, warnings=[]))
        continue
    step(rows, "OK", lambda: (apply_panel(b), rw.recompute_blank(b)))

    def edit_cancel():
        doc.openTransaction("Edit blank")
        apply_panel(b)
        try:
            rw.recompute_blank(b)
        finally:
            doc.abortTransaction()
            doc.recompute()

    step(rows, "edit + Cancel", edit_cancel)
    step(rows, "recompute unchanged part", lambda: (obj.touch(), doc.recompute()))
    if b.Sketch is not None:
        step(rows, "open/close the Sketch", lambda: (b.Sketch.touch(), doc.recompute()))
    step(rows, "change PoissonRatio", lambda: (setattr(b, "PoissonRatio", 0.31), rw.recompute_blank(b)))
    path = os.path.join(cfg["dir"], "bench.FCStd")

    def reopen_export():
        global doc
        doc.saveAs(path)
        App.closeDocument(doc.Name)
        doc = App.openDocument(path)
        rw.export_dxf(doc.getObject("Blank"), os.path.join(cfg["dir"], "bench.dxf"))

    step(rows, "save, reopen, export DXF", reopen_export)
    bb = doc.getObject("Blank")
    info = dict(elements=int(getattr(bb, "Elements", 0)), warnings=list(getattr(bb, "Warnings", [])))
    out.append(dict(case=case["name"], rows=rows, **info))
    App.closeDocument(doc.Name)
    with open(cfg["result"], "w") as fh:
        json.dump(out, fh)
os._exit(0)
"""


def interaction_cases():
    flange, nose = str(B.real("machina-labs__application_engineer_hw_2.stp")), str(B.real("ansys-example-data__race_car_nose.stp"))
    return [dict(name="flange Face1", kind="step", path=flange, faces=["Face1"]),
            dict(name="nose Face7", kind="step", path=nose, faces=["Face7"]),
            dict(name="nose Face11", kind="step", path=nose, faces=["Face11"]),
            dict(name="cylinder R20 H40 150 deg", kind="cylinder", faces=["Face1"]),
            dict(name="sphere cap R100 30 deg", kind="sphere", faces=["Face1"])]


def run_interactions(repo=None, names=None, short=False) -> list:
    import peers

    exe = peers.freecadcmd_path()
    if exe is None:
        return [dict(case="all", error="freecadcmd is not installed")]
    with tempfile.TemporaryDirectory() as d:
        script = os.path.join(d, "interactions.py")
        with open(script, "w") as fh:
            fh.write(INTERACTIONS)
        res = os.path.join(d, "res.json")
        env = _env(repo)
        cases = [c for c in interaction_cases() if not names or c["name"].split()[0] in names or c["name"] in names]
        env["RREO_BENCH_CFG"] = json.dumps(dict(cases=cases, dir=d, result=res, short=short))
        p = subprocess.run([exe, script], env=env, capture_output=True, text=True, timeout=7200)
        if not os.path.exists(res):
            return [dict(case="all", error=p.stderr[-1000:] or f"exit {p.returncode}")]
        with open(res) as fh:
            return json.load(fh)


def interactions_markdown(runs) -> str:
    lines = ["| part | elements | " + " | ".join(r["action"] for r in runs[0]["rows"]) + " |",
             "|---|---|" + "---|" * len(runs[0]["rows"])]
    for r in runs:  # one row per part
        cells = [f"{x['cpu_s']:.1f} s / {x['solves']}" + (" (error)" if x["error"] else "") for x in r["rows"]]
        lines.append(f"| {r['case']} | {r['elements']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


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


def _env(repo=None):
    venv = os.environ.get("RREO_FREECAD_VENV") or os.path.join(os.path.expanduser("~"), ".cache", "rreo-freecad-venv")
    site = glob.glob(os.path.join(venv, "lib", "python3*", "site-packages"))
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONPATH"] = os.pathsep.join(site[:1] + [str(repo or B.REPO)])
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
    p.add_argument("--interactions", action="store_true", help="replay the task panel's actions on real parts")
    p.add_argument("--repo", help="checkout to run (default: this one)")
    p.add_argument("--json", help="also write the raw interaction timings here")
    p.add_argument("--cases", nargs="*", help="interaction cases by first word: flange nose cylinder sphere")
    p.add_argument("--short", action="store_true", help="interactions: Flatten and OK only")
    a = p.parse_args(argv)
    if a.interactions:
        runs = run_interactions(a.repo, a.cases, a.short)
        if a.json:
            with open(a.json, "w") as fh:
                json.dump(runs, fh, indent=1)
        print(interactions_markdown(runs) if "rows" in runs[0] else runs[0]["error"])
        return 0
    print(markdown(run(a.elements, a.repeat)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
