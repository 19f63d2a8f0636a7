"""Blank accuracy and element count against the chord deflection, on the real CAD parts of ../shared.

    python benchmarks/meshing.py [--quick] [--json OUT.json]

For each face selection the faces are meshed by OCC's BRepMesh at a series of absolute chord
deflections (mm), each mesh is developed with the defaults, and the blank's rigid-invariant size
figures (outer contour length, blank area, perimeter of every loop) are compared with those of the
finest mesh.  This is the evidence behind :mod:`rreo_core.cad.defaults` (the element-count law
``n ~ deflection ** -p`` and the deflection needed for a blank accurate to the outline tolerance).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))
DATA = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "data", "real"))

#: (label, file, faces, deflections from finest to coarsest, in quick subset)
CASES = [
    ("Machina flange Face1", "machina-labs__application_engineer_hw_2.stp", [1],
     [0.01, 0.03, 0.1, 0.3, 1.0, 3.0], False),
    ("race-car nose Face1", "ansys-example-data__race_car_nose.stp", [1], [0.005, 0.02, 0.05, 0.2, 0.5, 2.0], True),
    ("race-car nose Face5 (hole)", "ansys-example-data__race_car_nose.stp", [5], [0.005, 0.02, 0.05, 0.2, 0.5, 2.0], True),
    ("race-car nose Face13", "ansys-example-data__race_car_nose.stp", [13], [0.002, 0.01, 0.05, 0.2, 1.0], True),
    ("IGES trimmed B-spline", "occt-testdata__PRO20359-L12.igs", None, [0.004, 0.02, 0.1, 0.5, 2.0], True),
    ("planar face, 6 holes", "occt__face2.brep", None, [0.005, 0.05, 0.5, 5.0], True),
]


def _size_figures(blank):
    """Rigid-invariant figures of a blank: outer length, total loop length, area (mm, mm^2)."""
    loops = [lp for p in blank.parts for lp in p.outline.loops]
    outer = sum(lp.length for lp in loops if lp.is_outer)
    return {"outer_length": float(outer), "loop_length": float(sum(lp.length for lp in loops)),
            "blank_area": float(blank.metrics["area_2d"])}


def run_case(path, faces, deflections):
    from rreo_core.cad import develop_cad_meshes, load_shape, mesh_faces

    shape = load_shape(path)
    rows = []
    for d in deflections:  # one per deflection
        t0 = time.perf_counter()
        meshes, info = mesh_faces(shape, faces, linear_deflection=d)
        t1 = time.perf_counter()
        blank = develop_cad_meshes(meshes, force=True)
        t2 = time.perf_counter()
        row = {"deflection": d, "elements": info["n_triangles"] + info["n_quads"], "mesh_s": t1 - t0,
               "develop_s": t2 - t1, "diagonal": info["diagonal"], "ok": bool(blank.ok),
               "d_area": float(blank.metrics["d_area"]), **_size_figures(blank)}
        rows.append(row)
        print(f"  {d:g} mm: {row['elements']} elements, mesh {row['mesh_s']:.2f} s, develop {row['develop_s']:.2f} s,"
              f" outer {row['outer_length']:.4f} mm, area {row['blank_area']:.3f}", file=sys.stderr, flush=True)
    ref = rows[0]
    for r in rows:  # errors against the finest mesh
        r["outer_length_err_mm"] = abs(r["outer_length"] - ref["outer_length"])
        r["loop_length_err_mm"] = abs(r["loop_length"] - ref["loop_length"])
        r["area_rel_err"] = abs(r["blank_area"] / ref["blank_area"] - 1)
    return rows


def count_exponent(rows):
    """p of ``n ~ deflection ** -p`` fitted over the rows (least squares in log-log)."""
    d = np.log([r["deflection"] for r in rows])
    n = np.log([r["elements"] for r in rows])
    return float(-np.polyfit(d, n, 1)[0])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json")
    a = ap.parse_args()
    out = {}
    for label, name, faces, defl, quick in CASES:  # one per selection
        if a.quick and not quick:
            continue
        print(label, file=sys.stderr, flush=True)
        rows = run_case(os.path.join(DATA, name), faces, defl)
        out[label] = {"rows": rows, "count_exponent": count_exponent(rows)}
    print("| part | deflection mm | elements | mesh + develop s | outer contour error mm | loop length error mm |"
          " area error |")
    print("|---|---|---|---|---|---|---|")
    for label, res in out.items():
        for r in res["rows"]:
            print(f"| {label} | {r['deflection']:g} | {r['elements']} | {r['mesh_s'] + r['develop_s']:.2f} |"
                  f" {r['outer_length_err_mm']:.2g} | {r['loop_length_err_mm']:.2g} | {r['area_rel_err']:.1e} |")
        print(f"| {label}: n ~ deflection^-p, p = {res['count_exponent']:.2f} | | | | | | |")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
