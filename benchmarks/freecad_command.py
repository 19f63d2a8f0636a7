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

``--accuracy`` measures, through the FreeCAD adapter (``freecad_workbench.adapter.meshes_from_links``,
FreeCAD's own BRepMesh), what the element cap ``MaxElements`` costs in blank accuracy on the same
parts: for each cap the elements, the chord deflection, the CPU seconds of tessellating and of
developing, and the blank's size figures (outer contour length, all loops, area) and its outline's
distance (symmetric Hausdorff after the best rigid fit) from the blank of the finest tessellation
of the series.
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

import numpy as np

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

#: The parts of ``--interactions`` and ``--accuracy`` (``case`` of :func:`interaction_cases`), in freecadcmd.
PARTS = r"""
import json, os, sys, time, traceback
import FreeCAD as App
import Part

cfg = json.loads(os.environ["RREO_BENCH_CFG"])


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
"""

INTERACTIONS = PARTS + r"""
import resource
import rreo_core.cad as rc
import freecad_workbench as rw
from freecad_workbench.parameters import PARAMETERS

solves = [0]
develop_cpu = [0.0]
real_develop = rc.develop_cad_meshes


def counting(*a, **k):
    solves[0] += 1
    c = time.process_time()
    try:
        return real_develop(*a, **k)
    finally:
        develop_cpu[0] += time.process_time() - c


rc.develop_cad_meshes = counting


def apply_panel(b):
    # what the task panel's apply() does before each recompute: set every field
    for p in PARAMETERS:
        setattr(b, p.name, getattr(b, p.name))


def step(rows, name, fn):
    if cfg["short"] and len(rows) >= 2:
        return  # --short: Flatten and OK only
    before, t, c, dc = solves[0], time.perf_counter(), time.process_time(), develop_cpu[0]
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    err = None
    try:
        fn()
    except Exception as exc:
        err = f"{type(exc).__name__}: {exc}"[:200]
    rows.append(dict(action=name, seconds=time.perf_counter() - t, cpu_s=time.process_time() - c,
                     develop_cpu_s=develop_cpu[0] - dc, solves=solves[0] - before, error=err,
                     # system time and major page faults: a loaded machine's paging shows here
                     sys_s=resource.getrusage(resource.RUSAGE_SELF).ru_stime - r0.ru_stime,
                     major_faults=resource.getrusage(resource.RUSAGE_SELF).ru_majflt - r0.ru_majflt))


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
    from rreo_core.numerics.linalg import backend_name
    info = dict(elements=int(getattr(bb, "Elements", 0)), warnings=list(getattr(bb, "Warnings", [])),
                backend=backend_name())
    out.append(dict(case=case["name"], rows=rows, **info))
    App.closeDocument(doc.Name)
    with open(cfg["result"], "w") as fh:
        json.dump(out, fh)
os._exit(0)
"""


ACCURACY = PARTS + r"""
import numpy as np
from rreo_core.cad import develop_cad_meshes
from rreo_core.mesh import SurfaceMesh
from rreo_core.options import FlattenOptions
from freecad_workbench import adapter

out = []
for ci, case in enumerate(cfg["cases"]):
    doc = App.newDocument("acc")
    obj = part(doc, case)
    for cap in cfg["caps"]:
        c0 = time.process_time()
        v, t, defl = adapter.tessellate_faces(obj.Shape, case["faces"], max_elements=cap)
        c1 = time.process_time()
        blank = develop_cad_meshes([SurfaceMesh(v, t)], options=FlattenOptions(max_elements=cap, force=True))
        c2 = time.process_time()
        loops = blank.outline.loops
        name = os.path.join(cfg["dir"], "%d_%d.npz" % (ci, cap))
        np.savez(name, *[lp.points for lp in loops])
        m = blank.metrics
        out.append(dict(case=case["name"], cap=cap, elements=len(t), deflection=defl, mesh_cpu_s=c1 - c0,
                        develop_cpu_s=c2 - c1, outer_length=sum(lp.length for lp in loops if lp.is_outer),
                        loop_length=sum(lp.length for lp in loops), area=float(blank.outline.area),
                        iterations=int(m["iterations"]), d_area=float(m["d_area"]),
                        max_area_strain=float(m["max_area_strain"]), ok=bool(blank.ok), loops=name))
        with open(cfg["result"], "w") as fh:
            json.dump(out, fh)
    App.closeDocument(doc.Name)
os._exit(0)
"""

#: Element caps of ``--accuracy`` (the last, the contract's default, is the reference).
ACCURACY_CAPS = (2500, 5000, 10_000, 20_000, 40_000, 200_000)
#: Point spacing (mm) of the outlines compared by :func:`outline_distance` (at most, and as a
#: fraction of their length), and of the subsample the rigid fit iterates on.
COMPARE_SPACING_MM = 0.01
COMPARE_MAX_POINTS = 500_000
FIT_POINTS = 20_000
FIT_ITERATIONS = 20


def _resample(loops, points):
    """About ``points`` points evenly spaced along closed loops ((k, 2) arrays), one array."""
    closed = [np.vstack([lp, lp[:1]]) for lp in loops]
    seg = [np.linalg.norm(np.diff(c, axis=0), axis=1) for c in closed]
    step = sum(x.sum() for x in seg) / points
    out = []
    for c, d in zip(closed, seg):  # one iteration per loop
        s = np.concatenate([[0.0], np.cumsum(d)])
        t = np.arange(0.0, s[-1], step)
        out.append(np.stack([np.interp(t, s, c[:, 0]), np.interp(t, s, c[:, 1])], axis=1))
    return np.concatenate(out)


def outline_distance(ref_loops, loops) -> float:
    """Symmetric Hausdorff distance (mm) of two outlines after the rigid motion that fits them best.

    Start from their centroids and principal axes (of the two turns by pi, the closer), refine by point-to-point
    ICP (Kabsch, proper rotations only) on a subsample against the dense reference; the
    distance is then measured on both outlines resampled at :data:`COMPARE_SPACING_MM` (its
    error is at most half that spacing).
    """
    from scipy.spatial import cKDTree

    length = sum(np.linalg.norm(np.diff(np.vstack([lp, lp[:1]]), axis=0), axis=1).sum() for lp in ref_loops)
    n = int(min(COMPARE_MAX_POINTS, length / COMPARE_SPACING_MM))
    R, P = _resample(ref_loops, n), _resample(loops, n)
    tree = cKDTree(R)
    sub = P[:: max(1, len(P) // FIT_POINTS)]

    def axes(X):
        c = X.mean(axis=0)
        w, v = np.linalg.eigh(np.cov((X - c).T))
        return c, v[:, ::-1] * np.sign(np.linalg.det(v[:, ::-1]))

    cr, ar = axes(R)
    cp, ap = axes(P)
    coarse = cKDTree(R[:: max(1, len(R) // FIT_POINTS)])
    starts = []
    for flip in (1.0, -1.0):  # the principal axis has two directions: start from the closer one
        rot = ar @ np.diag([flip, flip]) @ ap.T
        shift = cr - cp @ rot.T
        starts.append((coarse.query(sub[:: max(1, len(sub) // 1000)] @ rot.T + shift)[0].mean(), flip, rot, shift))
    _, _, rot, shift = min(starts, key=lambda x: x[0])
    for _ in range(FIT_ITERATIONS):  # ICP steps
        X = sub @ rot.T + shift
        _, i = tree.query(X)
        Y = R[i]
        mx, my = X.mean(axis=0), Y.mean(axis=0)
        u, _, vt = np.linalg.svd((X - mx).T @ (Y - my))
        d = np.diag([1.0, np.sign(np.linalg.det(vt.T @ u.T))])
        step = vt.T @ d @ u.T
        rot, shift = step @ rot, step @ (shift - mx) + my
    Q = P @ rot.T + shift
    return float(max(tree.query(Q)[0].max(), cKDTree(Q).query(R)[0].max()))


def run_accuracy(names=None, caps=ACCURACY_CAPS, repo=None) -> list:
    """Rows of ``--accuracy``: each part at each element cap, compared with its finest."""
    with tempfile.TemporaryDirectory() as d:
        rows = _run_cases(ACCURACY, d, repo, names, caps=sorted(caps))
        return rows if "error" in rows[0] else compare_rows(rows)


def compare_rows(rows) -> list:
    """Add to each row of ``--accuracy`` its differences from the finest row of its part."""
    def loops(row):
        with np.load(row["loops"]) as z:
            return [z[k] for k in z.files]

    for case in dict.fromkeys(r["case"] for r in rows):  # one iteration per part
        mine = [r for r in rows if r["case"] == case]
        ref = max(mine, key=lambda r: r["elements"])
        ref_loops = loops(ref)
        for r in mine:  # one iteration per cap
            r["outer_length_diff_mm"] = r["outer_length"] - ref["outer_length"]
            r["loop_length_diff_mm"] = r["loop_length"] - ref["loop_length"]
            r["area_rel_diff"] = r["area"] / ref["area"] - 1
            r["outline_distance_mm"] = 0.0 if r["elements"] == ref["elements"] else outline_distance(ref_loops, loops(r))
    for r in rows:  # the files go with the folder
        r.pop("loops")
    return rows


def accuracy_markdown(rows) -> str:
    lines = ["| part | MaxElements | elements | deflection mm | tessellate CPU s | develop CPU s | outer contour diff mm |"
             " all loops diff mm | area diff | outline distance mm |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:  # one row per part and cap
        lines.append(f"| {r['case']} | {r['cap']} | {r['elements']} | {r['deflection']:.3g} | {r['mesh_cpu_s']:.1f} |"
                     f" {r['develop_cpu_s']:.1f} | {r['outer_length_diff_mm']:+.3f} | {r['loop_length_diff_mm']:+.3f} |"
                     f" {r['area_rel_diff']:+.1e} | {r['outline_distance_mm']:.3f} |")
    return "\n".join(lines)

def interaction_cases():
    flange, nose = str(B.real("machina-labs__application_engineer_hw_2.stp")), str(B.real("ansys-example-data__race_car_nose.stp"))
    return [dict(name="flange Face1", kind="step", path=flange, faces=["Face1"]),
            dict(name="nose Face7", kind="step", path=nose, faces=["Face7"]),
            dict(name="nose Face11", kind="step", path=nose, faces=["Face11"]),
            dict(name="cylinder R20 H40 150 deg", kind="cylinder", faces=["Face1"]),
            dict(name="sphere cap R100 30 deg", kind="sphere", faces=["Face1"])]


def _run_cases(text, d, repo=None, names=None, **cfg) -> list:
    """Run a script of this module in freecadcmd on the cases named (first word or whole name),
    its files in the folder ``d``; its JSON rows, or one row with the error."""
    import peers

    exe = peers.freecadcmd_path()
    if exe is None:
        return [dict(case="all", error="freecadcmd is not installed")]
    script = os.path.join(d, "script.py")
    with open(script, "w") as fh:
        fh.write(text)
    res = os.path.join(d, "res.json")
    env = _env(repo)
    cases = [c for c in interaction_cases() if not names or c["name"].split()[0] in names or c["name"] in names]
    env["RREO_BENCH_CFG"] = json.dumps(dict(cases=cases, dir=d, result=res, **cfg))
    p = subprocess.run([exe, script], env=env, capture_output=True, text=True, timeout=7200)
    if not os.path.exists(res):
        return [dict(case="all", error=p.stderr[-1000:] or f"exit {p.returncode}")]
    if p.returncode:  # the cases before it are kept
        B.log(f"freecadcmd stopped (exit {p.returncode}) after the cases in the table:\n{p.stdout[-2000:]}{p.stderr[-2000:]}")
    with open(res) as fh:
        return json.load(fh)


def run_interactions(repo=None, names=None, short=False) -> list:
    with tempfile.TemporaryDirectory() as d:
        return _run_cases(INTERACTIONS, d, repo, names, short=short)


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


#: Folders put first on FreeCAD's Python path (``--pythonpath``: a private ``pip install --target``
#: of cvxopt, say, so the solve uses its CHOLMOD; never FreeCAD's own site-packages).
EXTRA_PATH = []


def _env(repo=None):
    venv = os.environ.get("RREO_FREECAD_VENV") or os.path.join(os.path.expanduser("~"), ".cache", "rreo-freecad-venv")
    site = glob.glob(os.path.join(venv, "lib", "python3*", "site-packages"))
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONPATH"] = os.pathsep.join(EXTRA_PATH + site[:1] + [str(repo or B.REPO)])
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
    p.add_argument("--accuracy", action="store_true", help="blank accuracy and time against MaxElements")
    p.add_argument("--caps", nargs="*", type=int, default=list(ACCURACY_CAPS), help="accuracy: element caps")
    p.add_argument("--pythonpath", nargs="*", default=[], help="folders put first on FreeCAD's Python path")
    a = p.parse_args(argv)
    EXTRA_PATH[:] = [os.path.abspath(x) for x in a.pythonpath]
    if a.accuracy or a.interactions:
        rows = run_accuracy(a.cases, a.caps, a.repo) if a.accuracy else run_interactions(a.repo, a.cases, a.short)
        if a.json:
            with open(a.json, "w") as fh:
                json.dump(rows, fh, indent=1)
        if "error" in rows[0]:
            print(rows[0]["error"])
        else:
            print(accuracy_markdown(rows) if a.accuracy else interactions_markdown(rows))
        return 0
    print(markdown(run(a.elements, a.repeat)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
