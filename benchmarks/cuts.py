"""Relief cuts under a strain limit on real doubly curved parts: cuts, their length, time per cut.

For every part and strain limit: ``develop(mesh, max_strain=S)``, then the number and total
length of the relief cuts, the max |area strain| before and after, whether the limit was met,
the flattens spent and the time per cut.  Also the sphere and hemisphere against the classic
gore pattern.  Writes a Markdown table to stdout and ``benchmarks/cuts.png`` (``cuts_large.png``
with ``--large``: blanks with their cuts, and limit versus cut length).

    PYTHONPATH=. python benchmarks/cuts.py [--quick | --large] [--limits 0.1,0.05] [--budget S] [--only NAME]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchlib import REPO, log, machina_face1, md_table, read_real

from rreo_core.blank import develop

#: The strain limits measured (fractions).
LIMITS = (0.10, 0.05, 0.03, 0.02)


def parts(quick=False, large=False):
    """(name, loader) of the real doubly curved parts: the small ones, and unless ``quick`` the
    large ones (only those with ``large``)."""
    out = [] if large else [
        ("sphere_sur_8.STL (eighth sphere)", lambda: read_real("flatten_surface__sphere_sur_8.STL")),
        ("compas mesh.obj (anticlastic, hole)", lambda: read_real("compas__mesh.obj")),
        ("inspired quads (free form)", lambda: read_real("libigl__inspired_mesh_quads_Conjugate.off")),
        ("compas hypar.obj", lambda: read_real("compas__hypar.obj")),
    ]
    if not quick:
        out += [
            ("Machina flange face 1 (CAD)", machina_face1),
            ("race-car nose face 1 (CAD)", lambda: _cad_face("ansys-example-data__race_car_nose.stp", 1)),
            # the nose's doubly curved skin (total angle defect 4.6 rad each; face 1 is nearly flat)
            ("race-car nose face 134 (CAD)", lambda: _cad_face("ansys-example-data__race_car_nose.stp", 134)),
            ("race-car nose face 136 (CAD)", lambda: _cad_face("ansys-example-data__race_car_nose.stp", 136)),
            ("lion face mask", lambda: read_real("libigl__lion.off")),
            ("Stanford bunny (5 openings)", lambda: read_real("common3d__stanford-bunny.obj")),
        ]
    return out


def _cad_face(name, face):
    from benchlib import real
    from rreo_core.cad import load_meshes

    meshes, _ = load_meshes(real(name), faces=[face])
    return meshes[0]


def run(mesh, limit, **kw):
    t0, c0 = time.perf_counter(), time.process_time()
    b = develop(mesh, max_strain=limit, force=True, **kw)
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    m = b.metrics
    rel = [c for c in m.get("cuts", []) if c["kind"] == "relief"]
    times = m.get("relief_cut_times_s") or []
    return b, {
        "cpu_s": cpu,
        "stop": m.get("relief_stop_reason"),
        "cut_s": float(np.mean(times)) if times else None,
        "limit": limit,
        "before": m.get("max_area_strain_before_cuts"),
        "after": m["max_area_strain"],
        "reached": m.get("strain_limit_reached"),
        "ok": b.ok,
        "n_cuts": len(rel),
        "length": sum(c["length"] for c in rel),
        "flattens": m.get("relief_flattens"),
        "time_s": dt,
        "per_cut_s": dt / max(len(rel), 1),
        "perimeter": sum(lp["length_3d"] for lp in m["loops"] if lp["is_outer"]),
    }


def gores(R=100.0):
    """The classic gore pattern of a sphere of radius R: n separate gores pole to pole.

    Rows (limit, n, cut length): n is the fewest gores whose estimated flattening strain
    ``a^2 / 2`` (a = pi / n, the gore's half-width in radians at the equator) is within the
    limit, and the cuts are the n meridians of length pi R (one of them the seam).
    """
    rows = []
    for limit in LIMITS:  # one per limit
        n = int(np.ceil(np.pi / np.sqrt(2.0 * limit)))
        rows.append((limit, n, n * np.pi * R))  # n meridian cuts of length pi R (pole to pole, one seam among them)
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the small meshes only")
    ap.add_argument("--large", action="store_true", help="the large parts only (CAD faces, lion, bunny), no spheres")
    ap.add_argument("--limits", default=",".join(f"{x:g}" for x in LIMITS), help="strain limits, fractions (comma list)")
    ap.add_argument("--budget", type=float, default=None, help="max_cut_seconds of every run (default: none)")
    ap.add_argument("--only", default="", help="only the parts whose name contains this")
    args = ap.parse_args()
    limits = [float(x) for x in args.limits.split(",")]
    budget = {} if args.budget is None else {"max_cut_seconds": args.budget}
    rows, shown = [], []
    for name, load in [p for p in parts(args.quick, args.large) if args.only.lower() in p[0].lower()]:  # one per part
        try:
            mesh = load()
        except Exception as exc:  # a missing optional dependency or file: say so, go on
            log(f"{name}: skipped ({type(exc).__name__}: {exc})")
            continue
        for limit in limits:  # one per limit
            log(f"{name} at {100 * limit:g} % ...")
            b, r = run(mesh, limit, **budget)
            rows.append((name, mesh.n_elements, r))
            log(f"  {r}")
            if limit == min(limits) and len(shown) < 3:
                shown.append((name, b))
    import sys

    sys.path.insert(0, str(REPO / "tests"))
    from surfaces import spherical_cap
    from test_cuts import sphere

    spheres = () if args.large or args.only else (("hemisphere R100", spherical_cap(R=100, deg=90, n=20), 0.03),
                                     ("closed sphere R100", sphere(1500), 0.05))
    for name, mesh, limit in spheres:  # the gore comparison
        log(f"{name} at {100 * limit:g} % ...")
        b, r = run(mesh, limit)
        rows.append((name, mesh.n_elements, r))
        shown.append((name, b))
    print(md_table(["part", "elements", "limit", "max strain before", "after", "met", "stop", "relief cuts",
                    "cut length mm", "outer perimeter mm", "flattens", "CPU s", "wall s", "s per cut (search)"],
                   [[n, e, f"{100 * r['limit']:g} %", f"{100 * r['before']:.2f} %" if r["before"] is not None else "-",
                     f"{100 * r['after']:.2f} %", "yes" if r["reached"] else "no", r["stop"] or "-", r["n_cuts"],
                     f"{r['length']:.0f}", f"{r['perimeter']:.0f}", r["flattens"], f"{r['cpu_s']:.1f}",
                     f"{r['time_s']:.1f}", f"{r['cut_s']:.2f}" if r["cut_s"] is not None else "-"]
                    for n, e, r in rows]))
    print()
    print(md_table(["limit", "classic gores (n)", "classic cut length mm (R 100)"],
                   [[f"{100 * lim:g} %", n, f"{L:.0f}"] for lim, n, L in gores()]))
    only = "".join(ch if ch.isalnum() else "_" for ch in args.only.lower()).strip("_")
    _picture(shown, rows, f"cuts_{only}.png" if only else "cuts_large.png" if args.large else "cuts.png")


def _picture(shown, rows, filename):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = len(shown)
    fig, axes = plt.subplots(1, k + 1, figsize=(4.2 * (k + 1), 4.4))
    for ax, (name, b) in zip(axes, shown):
        for lp in b.outline.loops:
            p = np.vstack([lp.points, lp.points[:1]])
            ax.plot(p[:, 0], p[:, 1], "k-", lw=0.6)
        for c in b.info.get("cuts", []):
            for lip in c["lips_2d"]:
                q = np.asarray(lip)
                ax.plot(q[:, 0], q[:, 1], "-", color="tab:red" if c["kind"] == "relief" else "tab:blue", lw=0.8)
        m = b.metrics
        ax.set_title(f"{name}\n{len([c for c in m.get('cuts', []) if c['kind'] == 'relief'])} cuts, "
                     f"max strain {100 * m['max_area_strain']:.1f} %", fontsize=8)
        ax.set_aspect("equal")
        ax.axis("off")
    ax = axes[-1]
    names = list(dict.fromkeys(n for n, _, _ in rows))
    for n in names:  # one line per part: filled where the limit was met, hollow where not
        pts = [(r["limit"], r["length"] / max(r["perimeter"], 1e-9), r["reached"]) for nn, _, r in rows if nn == n]
        x, y, met = (np.array(v) for v in zip(*pts))
        line, = ax.plot(100 * x, y, "-", label=n, lw=1)
        ax.plot(100 * x[met], y[met], "o", color=line.get_color())
        ax.plot(100 * x[~met], y[~met], "o", mfc="none", color=line.get_color())
    ax.set_xlabel("strain limit %")
    ax.set_ylabel("cut length / outer perimeter (hollow: limit not met)")
    ax.legend(fontsize=6)
    fig.tight_layout()
    out = REPO / "benchmarks" / filename
    fig.savefig(out, dpi=90)
    log(f"wrote {out}")


if __name__ == "__main__":
    main()
