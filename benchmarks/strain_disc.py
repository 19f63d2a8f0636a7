"""The strain limit's figure against the mesh: the whole CAD sphere and hemispheres at several mesh sizes.

For each tessellation: ``flatten_faces(..., max_strain=S)`` (CAD) or ``develop(mesh, max_strain=S)``,
then the figure the limit applies to (``max_area_strain``: the area strain of the disc of
``strain_radius`` around each element, the largest), beside the per-element robust maximum
(``robust_max_abs`` of the same blank: what the limit applied to before) and the plain maximum,
the cuts' number and length against the classic gore pattern, flattens and CPU seconds
(``time.process_time``, all threads).  Writes a Markdown table to stdout.

    PYTHONPATH=.:benchmarks:tests python benchmarks/strain_disc.py [--only sphere|hemi] [--radius MM]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchlib import log, md_table

from rreo_core.metrics import robust_max_abs

#: The CAD sphere's angular deflections: 1952, 8622, 23570 and 52796 even triangles (gmsh).
SPHERE_ANGLES = (0.25, 0.1, 0.06, 0.04)
#: The CAD hemisphere's angular deflections (rad; the chord deflection 1.5 mm does not bind).
HEMI_ANGLES = (0.25, 0.1, 0.05)
#: The mesh hemisphere's rings (tests/surfaces.spherical_cap).
HEMI_RINGS = (14, 20, 30)


def gore_cuts(limit, R, whole=True):
    """(n, length) of the classic gore pattern: n gores of strain (pi / n)^2 / 2 <= limit; whole
    sphere: n meridians pole to pole (pi R), hemisphere: n cuts from the rim to the pole (pi R / 2)."""
    n = int(np.ceil(np.pi / np.sqrt(2.0 * limit)))
    return n, n * np.pi * R * (1.0 if whole else 0.5)


def row(name, blank, cpu, limit, R, whole):
    m = blank.metrics
    rel = [c for c in m.get("cuts", []) if c["kind"] == "relief"]
    per_el = max(robust_max_abs(p.result.area_strain, np.concatenate(p.mesh.element_areas())) for p in blank.parts)
    n, L = gore_cuts(limit, R, whole)
    length = sum(c["length"] for c in rel)
    return [name, m["elements"]["triangles"] + m["elements"]["quads"], f"{100 * limit:g} %", f"{m['strain_radius']:.2f}",
            f"{100 * m['max_area_strain_before_cuts']:.2f} %", f"{100 * m['max_area_strain']:.2f} %",
            f"{100 * per_el:.2f} %", f"{100 * m['max_area_strain_raw']:.2f} %",
            "yes" if m["strain_limit_reached"] else "no", m["relief_stop_reason"], len(rel), f"{length:.0f}",
            f"{len(rel) / n:.2f} / {length / L:.2f}", m["relief_flattens"], f"{cpu:.1f}"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="sphere, hemi-cad or hemi-mesh")
    ap.add_argument("--radius", type=float, default=None, help="strain_radius (default: the option's default)")
    ap.add_argument("--angles", default=",".join(map(str, SPHERE_ANGLES)), help="the sphere's angular deflections")
    args = ap.parse_args()
    kw = {} if args.radius is None else {"strain_radius": args.radius}
    rows = []
    if args.only in ("", "sphere"):
        import cadquery as cq
        from rreo_core.cad.cadquery import flatten_faces

        for ang in (float(a) for a in args.angles.split(",")):  # one per tessellation
            c0 = time.process_time()
            b = flatten_faces(cq.Workplane().sphere(50), max_strain=0.05, linear_deflection=1.5, angular_deflection=ang,
                              force=True, marks="none", **kw)
            rows.append(row(f"CAD sphere R50, angular {ang:g}", b, time.process_time() - c0, 0.05, 50.0, True))
            log(rows[-1])
    if args.only in ("", "hemi-cad"):
        import cadquery as cq
        from rreo_core.cad.cadquery import flatten_faces

        r = 50.0
        half = cq.Workplane().sphere(r).cut(cq.Workplane().box(4 * r, 4 * r, 4 * r).translate((0, 0, -2 * r))).val()
        k = [f.geomType() for f in half.Faces()].index("SPHERE") + 1
        for ang in HEMI_ANGLES:  # one per tessellation
            c0 = time.process_time()
            b = flatten_faces(half, [k], max_strain=0.03, linear_deflection=1.5, angular_deflection=ang, force=True,
                              marks="none", **kw)
            rows.append(row(f"CAD hemisphere R50, angular {ang:g}", b, time.process_time() - c0, 0.03, r, False))
            log(rows[-1])
    if args.only in ("", "hemi-mesh"):
        from rreo_core.blank import develop
        from surfaces import spherical_cap

        for n in HEMI_RINGS:  # one per mesh
            mesh = spherical_cap(R=100, deg=90, n=n)
            c0 = time.process_time()
            b = develop(mesh, max_strain=0.03, force=True, **kw)
            rows.append(row(f"mesh hemisphere R100, {n} rings", b, time.process_time() - c0, 0.03, 100.0, False))
            log(rows[-1])
    print(md_table(["part", "elements", "limit", "radius mm", "before", "after (disc)", "after, per element",
                    "after, plain max", "met", "stop", "relief cuts", "cut length mm", "cuts / classic gores (count / length)",
                    "flattens", "CPU s"], rows))


if __name__ == "__main__":
    main()
