"""Cutter geometry (issue 20): entities per loop before and after the line/arc fit, deviation, time.

    python benchmarks/arcs.py [--tolerance 0.01] [--no-cad]

Develops every real mesh of ../shared/data/real that develops, the CAD faces named below and the
built-in demo panel, then fits every loop with :func:`rreo_core.arcfit.fit_outlines` and prints
a Markdown table: chords of the dense loop, entities written as polylines today (Douglas-Peucker
within the tolerance), entities after the fit (lines + arcs, circles), the largest Hausdorff
deviation of the fit measured independently by dense sampling, joints that are not tangent at
smooth vertices, and the CPU time of the fit (least of ``FIT_REPEAT`` runs) next to the CPU
time of the development (``develop`` or ``flatten_faces``, CAD meshing included), as CPU time
because the machine these run on is shared and wall time there measures the neighbours.
"""

import argparse
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))

from benchlib import md_table  # noqa: E402

DATA = next((d for d in (os.path.join(HERE, "..", "..", "shared", "data", "real"), "/work/shared/data/real") if os.path.isdir(d)), "")
MESH_EXT = (".obj", ".off", ".stl", ".inp", ".nas", ".bdf", ".k")
#: Fits timed per part (the least CPU time is reported).
FIT_REPEAT = 3
#: CAD parts: (file, faces, linear deflection in mm or None for the default).
CAD = [
    ("machina-labs__application_engineer_hw_2.stp", [1], 0.1),
    ("ansys-example-data__race_car_nose.stp", [6, 11, 12], 0.1),
    ("occt__face2.brep", None, None),
    ("occt-testdata__PRO20359-L12.igs", None, None),
]


def _polygon_distance(q, poly):
    a, b = poly, np.roll(poly, -1, axis=0)
    d = b - a
    ln2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    out = []
    for s in range(0, len(q), 256):
        rel = q[s : s + 256, None] - a[None]
        t = np.clip(np.einsum("pek,ek->pe", rel, d) / ln2, 0, 1)
        out.append(np.linalg.norm(rel - t[..., None] * d[None], axis=2).min(axis=1))
    return np.concatenate(out)


def hausdorff(f, p):
    """Both-way distance between a fitted loop and the dense loop, by dense sampling (test oracle)."""
    from dxfread import sample_bulge_polyline, sample_circle

    w = sample_circle(f.centre, f.radius, 1e-5) if f.is_circle else sample_bulge_polyline(
        np.column_stack([f.points, f.bulges]), 1e-5)
    mid = 0.5 * (p + np.roll(p, -1, axis=0))
    return max(_polygon_distance(np.concatenate([p, mid]), w).max(), _polygon_distance(w, p).max())


def rows_for(name, blank, solve_s, tol):
    from rreo_core.arcfit import fit_outlines

    outlines = [p.outline for p in blank.parts]
    fit_s = math.inf
    for _ in range(FIT_REPEAT):  # the least CPU time of a few runs: the machine is shared
        t = time.process_time()
        fitted = fit_outlines(outlines, tol, "arcs")
        fit_s = min(fit_s, time.process_time() - t)
    poly = fit_outlines(outlines, tol, "polyline")
    dense = [lp.points for o in outlines for lp in o.loops]
    n_dense = [len(p) for p in dense]
    n_poly = [f.n_entities for f in poly]
    n_arc = [f.n_entities for f in fitted]
    n_arcs = sum(1 if f.is_circle else int(np.count_nonzero(f.bulges)) for f in fitted)
    circles = sum(f.is_circle for f in fitted)
    dev = max(hausdorff(f, p) for f, p in zip(fitted, dense))
    kinks = sum(f.n_kinks for f in fitted)
    return [name, len(dense), sum(n_dense), sum(n_poly), sum(n_arc), n_arcs, circles,
            f"{dev:.4f}", kinks, f"{fit_s:.3f}", f"{solve_s:.2f}", f"{100 * fit_s / solve_s:.1f} %"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tolerance", type=float, default=0.01)
    ap.add_argument("--no-cad", action="store_true")
    ap.add_argument("--skip", nargs="*", default=[], help="file names not to develop (e.g. meshes too slow here)")
    a = ap.parse_args()
    from rreo_core.blank import develop
    from rreo_core.formats.meshfiles import read_mesh
    from rreo_core.samples import FORMED_PANEL

    rows = []
    jobs = [("demo formed_panel.obj", FORMED_PANEL)]
    if os.path.isdir(DATA):
        names = [n for n in os.listdir(DATA) if n.lower().endswith(MESH_EXT) and n not in a.skip]
        # smallest files first, so a run cut short has measured the most parts
        jobs += [(n, os.path.join(DATA, n)) for n in sorted(names, key=lambda n: os.path.getsize(os.path.join(DATA, n)))]
    for name, path in jobs:
        try:
            t = time.process_time()
            blank = develop([read_mesh(path)])
            solve = time.process_time() - t
        except Exception as exc:  # meshes that do not develop are listed, not measured
            print(f"{name}: {type(exc).__name__}: {exc}", file=sys.stderr)
            continue
        rows.append(rows_for(name, blank, solve, a.tolerance))
        print(" | ".join(map(str, rows[-1])), file=sys.stderr)
    if not a.no_cad and os.path.isdir(DATA):
        from rreo_core.cad.cadquery import flatten_faces

        for fname, faces, defl in [c for c in CAD if c[0] not in a.skip]:
            opts = {} if defl is None else {"linear_deflection": defl}
            t = time.process_time()
            try:
                blank = flatten_faces(os.path.join(DATA, fname), faces, **opts)
            except Exception as exc:
                print(f"{fname}: {type(exc).__name__}: {exc}", file=sys.stderr)
                continue
            solve = time.process_time() - t
            label = fname + (f" faces {','.join(map(str, faces))}" if faces else "")
            rows.append(rows_for(label, blank, solve, a.tolerance))
            print(" | ".join(map(str, rows[-1])), file=sys.stderr)
    print(md_table(["part", "loops", "dense chords", "polyline entities (today)", "entities after fit",
                    "arcs", "circles", "max deviation (mm)", "kinks", "fit CPU (s)", "develop CPU (s)", "fit / develop"], rows))


if __name__ == "__main__":
    main()
