"""This solver against libigl LSCM/ARAP and FreeCAD's flatmesh on generated and real meshes.

Prints one Markdown table (stdout; progress goes to stderr)::

    python benchmarks/compare.py            # all meshes, 3 timed rounds, medians
    python benchmarks/compare.py --quick    # small meshes only, 1 round

For each mesh all methods run side by side in the same process, interleaved round by round;
times are medians of the rounds (a method whose first run took > 30 s runs once).  Metrics
come from ``rreo_core.metrics.distortion`` on the same mesh for every method; a mesh with
quads is measured on its triangulated version for all methods (the peers need triangles),
while this solver flattens the native quads.
"""

from __future__ import annotations

import argparse
import sys

import benchlib as B

#: (label, loader, in quick subset)
MESHES = [
    ("spherical cap (generated)", lambda: __import__("surfaces").spherical_cap(), True),
    ("saddle, tri (generated)", lambda: __import__("surfaces").saddle("tri"), True),
    ("saddle, mixed (generated)", lambda: __import__("surfaces").saddle("mixed"), False),
    ("recliner bracket .k", lambda: B.read_real("dynaexamples__recliner_bracket.k"), True),
    ("camelhead .off", lambda: B.read_real("libigl__camelhead.off"), False),
    ("libigl face .obj", lambda: B.read_real("libigl__face.obj"), False),
    ("Scordelis-Lo roof .nas", lambda: B.read_real("cosmic-nastran__t01331a_scordelis_lo_roof.nas"), True),
    ("class40 deck .inp", lambda: B.read_real("ansys-example-data__class40_deck_DECK.inp"), False),
    ("compas hypar .obj", lambda: B.read_real("compas__hypar.obj"), True),
    ("compas mesh .obj", lambda: B.read_real("compas__mesh.obj"), True),
    ("Machina flange Face1 (STEP)", B.machina_face1, False),
]

#: Below this ARAP D_area the part is developable and no ratio to ARAP is printed.
DEVELOPABLE_D_AREA = 1e-12

HEADER = ["mesh", "elements", "method", "time", "iterations", "D_area", "D_area / ARAP",
          "angle err (deg)", "edge RMS", "flips", "area ratio - 1"]


def methods(with_freecad: bool, with_igl: bool):
    ms = []
    for mode in ("fast", "paper"):
        for init in ("lscm", "floater"):
            ms.append((f"rreo {mode}/{init}", lambda m, mode=mode, init=init: B.run_rreo(m, mode=mode, init=init)))
    if with_igl:
        ms.append(("libigl LSCM", B.run_igl_lscm))
        ms.append((f"libigl ARAP ({B.ARAP_ITERATIONS} it)", B.run_igl_arap))
    if with_freecad:
        ms.append(("FreeCAD flatmesh (nu 0.9)", B.run_flatmesh))
    return ms


def rows_for(label, mesh, results, repeat):
    arap = next((s for k, s in results.items() if k.startswith("libigl ARAP") and s["result"] is not None), None)
    arap_d = B.measure(mesh, arap["result"]["uv"])["d_area"] if arap else None
    if arap_d is not None and arap_d < DEVELOPABLE_D_AREA:
        arap_d = None  # a developable part: the ratio of two round-off values means nothing
    rows = []
    elements = B.describe(mesh) + (" *" if len(mesh.quads) else "")
    for name, slot in results.items():
        if slot["result"] is None:
            rows.append([label, elements, name, "failed", "-", "-", "-", "-", "-", "-", slot["error"] or "-"])
            continue
        res = slot["result"]
        met = B.measure(mesh, res["uv"])
        it = res["iterations"]
        info = res["info"]
        it_s = "-" if it is None else str(it)
        if "factorizations" in info:
            it_s += f" ({info['factorizations']} fact.)"
            if not info["converged"]:
                it_s += f" {info['stop_reason']}"
        if name.startswith("rreo") and info.get("init") and info["init"] not in name:
            it_s += f" [init {info['init']}]"
        t = B.fmt_time(slot["time_med"])
        if repeat > 1 and len(slot["times"]) == 1:
            t += " (1 run)"
        if info.get("time_inside_freecad"):
            t += " in FreeCAD"
        ratio = "-" if not arap_d else f"{met['d_area'] / arap_d:.3f}"
        rows.append([label, elements, name, t, it_s, B.fmt_sci(met["d_area"]), ratio,
                     f"{met['angle_error_deg']:.3f}", B.fmt_sci(met["edge_rms"]), met["flipped"],
                     f"{met['area_ratio'] - 1:+.2e}"])
    return rows


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="small meshes only, one round")
    p.add_argument("--repeat", type=int, default=None, help="timed rounds (default 3, --quick 1)")
    p.add_argument("--no-freecad", action="store_true", help="skip FreeCAD flatmesh even if installed")
    p.add_argument("--only", metavar="TEXT", help="only meshes whose label contains TEXT")
    a = p.parse_args(argv)
    repeat = a.repeat or (1 if a.quick else 3)
    with_fc = B.have_freecad() and not a.no_freecad
    with_igl = B.have_igl()
    notes = []
    if not with_igl:
        notes.append("libigl is not installed (`pip install libigl`): its rows are missing.")
    if not with_fc:
        notes.append("FreeCAD's flatmesh was not run (`freecadcmd` not found or --no-freecad).")
    rows = []
    for label, load, quick in MESHES:
        if a.quick and not quick:
            continue
        if a.only and a.only.lower() not in label.lower():
            continue
        try:
            mesh = load()
        except Exception as exc:  # absent data folder, cadquery missing...
            notes.append(f"{label}: skipped ({type(exc).__name__}: {exc})")
            B.log(f"{label}: skipped: {exc}")
            continue
        B.log(f"{label}: {B.describe(mesh)}")
        res = B.timed_side_by_side(mesh, methods(with_fc, with_igl), repeat=repeat)
        rows += rows_for(label, mesh, res, repeat)
    print(f"Median of {repeat} interleaved round(s) per mesh (a method whose first run took more than "
          f"{B.LONG_RUN_S:.0f} s ran once). Time is wall time of the call: initial map + iterations "
          f"(ARAP includes its LSCM start; FreeCAD's flatmesh time is measured inside FreeCAD, without "
          f"its start-up). `*` = quad or mixed mesh: this solver flattens the native quads, the peers "
          f"and ALL metrics of that row use `mesh.triangulated()`. Iterations of rreo: RR/EO iterations "
          f"(number of K factorisations); flatmesh: relaxation steps.\n")
    print(B.md_table(HEADER, rows))
    for n in notes:
        print(f"\n- {n}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
