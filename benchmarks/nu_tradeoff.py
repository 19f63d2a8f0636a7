"""Poisson's ratio as the dial between angle and area preservation, measured on real parts.

    python benchmarks/nu_tradeoff.py              # writes docs/nu_tradeoff.png and docs/nu_tradeoff.md
    python benchmarks/nu_tradeoff.py --quick --out-dir /tmp

For nu in 0, 0.1, ..., 0.9, 0.95 this solver (default options, fast mode) flattens each part;
its area distortion D_area (paper eq. 13) is plotted against the mean corner-angle error,
with libigl ARAP (50 iterations from LSCM), libigl LSCM and FreeCAD's flatmesh (LSCM + 5
relaxations with nu = 0.9 hard-coded; when ``freecadcmd`` is installed) marked on the same
axes.  All points of a part are measured by ``rreo_core.metrics.distortion`` on the same
mesh (the triangulated mesh when the part has quads; this solver flattens the quads).
"""

from __future__ import annotations

import argparse
import os
import sys

import benchlib as B

NUS = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95]
QUICK_NUS = [0.0, 0.3, 0.9]

#: (label, loader, in quick subset)
#: The camelhead (libigl's parameterisation test, a whole head: sum |K| = 104) was tried
#: and left out: no method gives a usable blank of it (every one flips elements; see
#: compare.py), so it shows no trade-off.  The real eighth-sphere STL takes its place.
PARTS = [
    ("recliner bracket (LS-DYNA .k, quads)", lambda: B.read_real("dynaexamples__recliner_bracket.k"), True),
    ("Machina flange Face1 (STEP, tessellated)", B.machina_face1, False),
    ("eighth of a sphere (STL, real)", lambda: B.read_real("flatten_surface__sphere_sur_8.STL"), False),
    ("spherical cap (generated, R 100, 40 deg)", lambda: __import__("surfaces").spherical_cap(), True),
]

PEERS = [("libigl ARAP (50 it)", B.run_igl_arap, "s", "tab:red"),
         ("libigl LSCM", B.run_igl_lscm, "^", "tab:green"),
         ("FreeCAD flatmesh", B.run_flatmesh, "D", "tab:purple")]


def measure_part(mesh, nus, with_fc):
    curve = []
    for nu in nus:
        try:
            res = B.run_rreo(mesh, nu=nu)
        except Exception as exc:  # record it: a failing nu is a result too
            msg = f"{type(exc).__name__}: {str(exc).splitlines()[0][:120] if str(exc) else ''}"
            curve.append(dict(nu=nu, error=msg))
            B.log(f"    nu {nu:.2f}: FAILED {msg}")
            continue
        met = B.measure(mesh, res["uv"])
        curve.append(dict(nu=nu, time_s=res["time_s"], iterations=res["iterations"], conv=res["info"]["converged"],
                          d_area=met["d_area"], angle=met["angle_error_deg"], edge=met["edge_rms"],
                          flipped=met["flipped"], area_ratio=met["area_ratio"]))
        B.log(f"    nu {nu:.2f}: D_area {met['d_area']:.3e}, angle {met['angle_error_deg']:.3f} deg")
    peers = []
    for label, fn, marker, colour in PEERS:
        if label.startswith("FreeCAD") and not with_fc:
            continue
        if label.startswith("libigl") and not B.have_igl():
            continue
        try:
            res = fn(mesh)
        except Exception as exc:
            B.log(f"    {label}: failed {exc}")
            continue
        met = B.measure(mesh, res["uv"])
        peers.append(dict(label=label, marker=marker, colour=colour, time_s=res["time_s"], d_area=met["d_area"],
                          angle=met["angle_error_deg"], edge=met["edge_rms"], flipped=met["flipped"],
                          area_ratio=met["area_ratio"]))
        B.log(f"    {label}: D_area {met['d_area']:.3e}, angle {met['angle_error_deg']:.3f} deg")
    return curve, peers


def plot(parts, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(parts)
    cols = 2 if n > 1 else 1
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(6.2 * cols, 4.8 * rows), squeeze=False)
    for ax, (label, mesh_text, curve, peers) in zip(axes.ravel(), parts):
        curve = [c for c in curve if "error" not in c]
        x = [c["angle"] for c in curve]
        y = [c["d_area"] for c in curve]
        ax.plot(x, y, "-", color="tab:blue", zorder=2)
        ok = [c for c in curve if c["conv"] and c["flipped"] == 0]
        bad = [c for c in curve if not (c["conv"] and c["flipped"] == 0)]
        ax.plot([c["angle"] for c in ok], [c["d_area"] for c in ok], "o", color="tab:blue",
                label="rreo, nu = 0 ... 0.95", zorder=3)
        if bad:
            ax.plot([c["angle"] for c in bad], [c["d_area"] for c in bad], "o", mfc="none", color="tab:blue",
                    label="rreo, not converged or flipped", zorder=3)
        for c in curve:
            if c["nu"] in (0.0, 0.3, 0.6, 0.9, 0.95):
                ax.annotate(f"nu={c['nu']:g}", (c["angle"], c["d_area"]), textcoords="offset points",
                            xytext=(6, 4), fontsize=8, color="tab:blue")
        for p in peers:
            ax.plot([p["angle"]], [p["d_area"]], p["marker"], color=p["colour"], markersize=9,
                    label=p["label"], zorder=4, markeredgecolor="k")
        ax.set_yscale("log")
        ax.set_xlabel("mean |corner angle error| (deg)")
        ax.set_ylabel("area distortion D_area (eq. 13)")
        ax.set_title(f"{label}\n{mesh_text}", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.suptitle("Poisson's ratio trades angle for area: lower-left is better, the curve is the choice", fontsize=11)
    fig.tight_layout()
    B.save_figure(fig, path, dpi=110)


def table(parts) -> str:
    out = []
    for label, mesh_text, curve, peers in parts:
        out.append(f"\n### {label}: {mesh_text}\n")
        rows = [[f"rreo nu = {c['nu']:g}", "failed", "-", "-", "-", "-", "-", c["error"]] for c in curve if "error" in c]
        rows += [[f"rreo nu = {c['nu']:g}", B.fmt_sci(c["d_area"]), f"{c['angle']:.3f}", B.fmt_sci(c["edge"]),
                 f"{c['area_ratio'] - 1:+.2e}", c["flipped"], str(c["iterations"]) + ("" if c["conv"] else " (not converged)"),
                 B.fmt_time(c["time_s"])] for c in curve if "error" not in c]
        rows.sort(key=lambda r: float(r[0].split("=")[1]) if r[0].startswith("rreo") else 9.0)
        rows += [[p["label"], B.fmt_sci(p["d_area"]), f"{p['angle']:.3f}", B.fmt_sci(p["edge"]),
                  f"{p['area_ratio'] - 1:+.2e}", p["flipped"], "-", B.fmt_time(p["time_s"])] for p in peers]
        out.append(B.md_table(["method", "D_area", "angle err (deg)", "edge RMS", "area ratio - 1", "flips",
                               "iterations", "time"], rows))
    return "\n".join(out)


def reading(parts) -> str:
    """Ratios that say what the plot shows, computed from the same runs (so they stay true)."""
    rows = []
    for label, _, curve, peers in parts:
        by_nu = {c["nu"]: c for c in curve if "error" not in c}
        peer = {p["label"].split(" (")[0]: p for p in peers}
        arap, fm = peer.get("libigl ARAP"), peer.get("FreeCAD flatmesh")

        def ratio(nu, ref):
            c = by_nu.get(nu)
            return "-" if c is None or ref is None or ref["d_area"] <= 0 else f"{c['d_area'] / ref['d_area']:.3f}"

        def dangle(nu, ref):
            c = by_nu.get(nu)
            return "-" if c is None or ref is None else f"{c['angle'] - ref['angle']:+.3f}"

        rows.append([label, ratio(0.0, arap), dangle(0.0, arap), ratio(0.3, arap), ratio(0.9, fm), dangle(0.9, fm)])
    return ("\n### Reading\n\nnu = 0 should reproduce ARAP's blank, nu = 0.9 FreeCAD's flatmesh (which hard-codes it); "
            "0.3 is the default.\n\n" + B.md_table(
                ["part", "D_area nu=0 / ARAP", "angle nu=0 - ARAP (deg)", "D_area nu=0.3 / ARAP",
                 "D_area nu=0.9 / flatmesh", "angle nu=0.9 - flatmesh (deg)"], rows)
            + "\n\nOn a quad mesh this solver flattens the quads while flatmesh and ARAP get the triangulated mesh, "
              "so their points need not lie on its curve.\n")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="two small parts, three nu values")
    p.add_argument("--out-dir", default=str(B.REPO / "docs"), help="where nu_tradeoff.png/.md go (default docs/)")
    p.add_argument("--no-freecad", action="store_true")
    a = p.parse_args(argv)
    nus = QUICK_NUS if a.quick else NUS
    with_fc = B.have_freecad() and not a.no_freecad
    parts, notes = [], []
    for label, load, quick in PARTS:
        if a.quick and not quick:
            continue
        try:
            mesh = load()
        except Exception as exc:
            notes.append(f"{label}: skipped ({type(exc).__name__}: {exc})")
            continue
        text = B.describe(mesh) + (" (metrics on the triangulated mesh)" if len(mesh.quads) else "")
        B.log(f"{label}: {text}")
        curve, peers = measure_part(mesh, nus, with_fc)
        parts.append((label, text, curve, peers))
    os.makedirs(a.out_dir, exist_ok=True)
    png = os.path.join(a.out_dir, "nu_tradeoff.png")
    plot(parts, png)
    md = ["# Poisson's ratio: area against angle distortion\n",
          "Generated by `python benchmarks/nu_tradeoff.py` (see `benchmarks/RESULTS.md` for the machine). "
          "D_area is the paper's area distortion (eq. 13, area-weighted mean squared relative area change); "
          "the angle error is the mean |alpha - beta| over all element corners, in degrees. Every row of a part is "
          "measured by `rreo_core.metrics.distortion` on the same mesh. This solver: default options "
          "(theta 0.7, fast mode, init auto). ARAP: libigl, 50 iterations from LSCM. FreeCAD flatmesh: "
          "`FaceUnwrapper.findFlatNodes(5, 0.95)` (nu = 0.9 hard-coded), time measured inside FreeCAD.\n",
          "![D_area against angle error over nu](nu_tradeoff.png)\n",
          reading(parts),
          table(parts)]
    md += [f"\n- {n}" for n in notes]
    with open(os.path.join(a.out_dir, "nu_tradeoff.md") + ".tmp", "w") as fh:
        fh.write("\n".join(md) + "\n")
    os.replace(os.path.join(a.out_dir, "nu_tradeoff.md") + ".tmp", os.path.join(a.out_dir, "nu_tradeoff.md"))
    print(reading(parts))
    print(table(parts))
    for n in notes:
        print(f"\n- {n}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
