"""The frontier per part: this solver's D_area against angle error over nu, with the peers as points.

    python benchmarks/frontier.py                  # every part; writes benchmarks/frontier.png, prints the tables
    python benchmarks/frontier.py --only cap       # parts whose label contains "cap"
    python benchmarks/frontier.py --from-json F    # re-plot and re-tabulate a saved run
    python benchmarks/frontier.py --json F         # save the run

Parts: every mesh of ``../shared/data/real`` (B-rep files: their doubly curved faces,
tessellated by ``rreo_core.cad`` at its defaults) and the generated cap, saddles and four-lobed
free-form disk of ``tests/surfaces.py``.  For each part this solver (default options, fast
mode) runs at the nu of :data:`SWEEP` (:data:`QUICK_SWEEP` above :data:`LARGE` elements) on the
curves of :data:`CURVES`: ``area_strain`` linear (the paper, "paper") or exact, ``stiffness``
current (the paper) or rest; the peers (libigl LSCM, ARAP 50 it, SLIM 50 it, FreeCAD flatmesh)
run once.  Every map is measured by ``rreo_core.metrics.distortion`` on the same triangles: a
quad mesh is triangulated for the peers and for the metrics, and this solver runs on the native
quads (the product) and on the triangles the peers get, and is also measured on the quads.
``--extend F`` adds the curves a saved run lacks, keeping its peers' maps.

For each peer the question is: is there a nu (on some curve) whose blank, converged and unfolded,
is no worse in both D_area and mean angle error?  Angle error grows with nu and D_area falls, so the best candidate is the largest nu
whose angle error is still at most the peer's; it is found by regula falsi on nu between the
sweep points (:func:`match_angle`).  A map counts as no worse when it is within round-off
(:data:`D_FLOOR`, :data:`ANGLE_FLOOR_DEG`) of the peer; otherwise the table says by how much the
peer is better in D_area at its own angle error.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

import benchlib as B

#: nu of the sweep.  Below 0 the dial goes on towards angle preservation: nu -> -1 is a plane
#: stress material with no bulk stiffness left against its shear, i.e. the conformal limit LSCM
#: also aims at.
SWEEP = [-0.9999, -0.999, -0.9, -0.5, 0.0, 0.15, 0.3, 0.45, 0.6, 0.75, 0.9, 0.97]
QUICK_SWEEP = [-0.999, -0.5, 0.0, 0.3, 0.6, 0.9, 0.97]
#: D_area below this is round-off (developable parts): two such maps are equal.
D_FLOOR = 1e-12
#: Mean angle errors closer than this (deg) are equal.
ANGLE_FLOOR_DEG = 1e-6
#: Relative difference below which two measures are reported as a tie (not counted as no worse).
TIE_REL = 1e-3
#: Regula falsi steps on nu per peer.
MATCH_STEPS = 4
#: Parts with more elements run the quick sweep.
LARGE = 30000

PEERS = [("LSCM", "run_igl_lscm", "^", "tab:green"),
         ("ARAP", "run_igl_arap", "s", "tab:red"),
         ("SLIM", "run_igl_slim", "v", "tab:orange"),
         ("flatmesh", "run_flatmesh", "D", "tab:purple")]


def _surfaces():
    return __import__("surfaces")


def _brep(name, faces):
    def load():
        from rreo_core.cad import load_meshes  # lazy: needs cadquery/OCP

        meshes, _ = load_meshes(B.real(name), faces=faces)
        return meshes[0]
    return load


#: (label, loader).  Closed and non-manifold files are kept: their row says what happened.
PARTS = [
    ("cap (generated)", lambda: _surfaces().spherical_cap()),
    ("saddle tri (generated)", lambda: _surfaces().saddle("tri")),
    ("saddle mixed (generated)", lambda: _surfaces().saddle("mixed")),
    ("four-lobed disk (generated)", lambda: _surfaces().four_lobed_disk()),
    ("recliner bracket .k", lambda: B.read_real("dynaexamples__recliner_bracket.k")),
    ("class40 deck .inp", lambda: B.read_real("ansys-example-data__class40_deck_DECK.inp")),
    ("Scordelis-Lo roof .nas", lambda: B.read_real("cosmic-nastran__t01331a_scordelis_lo_roof.nas")),
    ("cylinder tube .bdf", lambda: B.read_real("vega-cnes__cyl_sol105.bdf")),
    ("wheel rim .k", lambda: B.read_real("dynaexamples__ssd_wheel_rim.k")),
    ("inspired quads .off", lambda: B.read_real("libigl__inspired_mesh_quads_Conjugate.off")),
    ("halftunnel .off", lambda: B.read_real("libigl__halftunnel.off")),
    ("bump domain .obj", lambda: B.read_real("libigl__bump-domain.obj")),
    ("decimated max .obj (closed)", lambda: B.read_real("libigl__decimated-max.obj")),
    ("3holes .off (closed)", lambda: B.read_real("libigl__3holes.off")),
    ("hypar .obj", lambda: B.read_real("compas__hypar.obj")),
    ("tubemesh .obj", lambda: B.read_real("compas__tubemesh.obj")),
    ("compas mesh .obj", lambda: B.read_real("compas__mesh.obj")),
    ("eighth sphere .STL", lambda: B.read_real("flatten_surface__sphere_sur_8.STL")),
    ("bent strip test.STL", lambda: B.read_real("flatten_surface__test.STL")),
    ("S strip .STL", lambda: B.read_real("flatten_surface__S_flat.STL")),
    ("Machina flange Face1 .stp", _brep("machina-labs__application_engineer_hw_2.stp", [1])),
    ("race-car nose Face1 .stp", _brep("ansys-example-data__race_car_nose.stp", [1])),
    ("race-car nose Face5 .stp", _brep("ansys-example-data__race_car_nose.stp", [5])),
    ("IGES trimmed face .igs", _brep("occt-testdata__PRO20359-L12.igs", [1])),
    ("planar face, 6 holes .brep", _brep("occt__face2.brep", [1])),
    ("camelhead .off", lambda: B.read_real("libigl__camelhead.off")),
    ("face .obj", lambda: B.read_real("libigl__face.obj")),
    ("lion .off", lambda: B.read_real("libigl__lion.off")),
    ("bunny .obj", lambda: B.read_real("common3d__stanford-bunny.obj")),
]


def _measure(metric, uv):
    """``distortion`` on ``metric`` itself (``B.measure`` would triangulate a quad mesh)."""
    from rreo_core.metrics import distortion

    return distortion(metric, np.asarray(uv, dtype=float))


def _point(mesh, uv, **extra):
    met = _measure(mesh, uv)
    return dict(d_area=float(met["d_area"]), angle=float(met["angle_error_deg"]), flipped=int(met["flipped"]),
                area_ratio=float(met["area_ratio"]), **extra)


def _error(exc):
    return f"{type(exc).__name__}: {str(exc).splitlines()[0][:140] if str(exc) else ''}"


class Curve:
    """This solver's points (nu -> metrics) on one mesh, measured on ``metric`` (the triangles)."""

    def __init__(self, mesh, metric, area_strain, stiffness="current", points=()):
        self.mesh, self.metric, self.area_strain, self.stiffness = mesh, metric, area_strain, stiffness
        self.points = {round(float(p["nu"]), 6): p for p in points}

    def at(self, nu):
        nu = round(float(nu), 6)
        if nu not in self.points:
            try:
                res = B.run_rreo(self.mesh, nu=nu, area_strain=self.area_strain, stiffness=self.stiffness)
                met = _measure(self.metric, res["uv"])
                self.points[nu] = dict(nu=nu, d_area=float(met["d_area"]), angle=float(met["angle_error_deg"]),
                                       flipped=int(met["flipped"]), converged=res["info"]["converged"],
                                       iterations=res["iterations"], time_s=res["time_s"])
            except Exception as exc:  # a failing nu is a result too
                self.points[nu] = dict(nu=nu, error=_error(exc))
        return self.points[nu]

    def ok(self):
        return [p for _, p in sorted(self.points.items()) if "error" not in p]


def valid(ours) -> bool:
    """A blank of ours that counts: converged and without folded elements."""
    return bool(ours.get("converged", True)) and not ours.get("flipped")


def no_worse(ours, peer) -> bool:
    return (valid(ours) and ours["d_area"] <= peer["d_area"] + D_FLOOR
            and ours["angle"] <= peer["angle"] + ANGLE_FLOOR_DEG)


class SavedCurve(Curve):
    """A curve of a saved run: its points only (a nu it lacks is not solved)."""

    def at(self, nu):
        return self.points.get(round(float(nu), 6), dict(nu=nu, error="not in the saved run"))


def rematch(part):
    """The matches of a saved part recomputed from its points (no new solve): :func:`no_worse`
    as it is now, e.g. with :func:`valid`."""
    if "error" in part and not part.get("peers"):
        return part
    out = dict(part, matches={})
    for cname, pts in part["curves"].items():
        c = SavedCurve(None, None, None, points=[p for p in pts if "error" not in p])
        for name, peer in part["peers_quads" if cname in ON_QUADS_CURVES else "peers"].items():
            if "error" in peer or not c.ok():
                continue
            p, ok = match_angle(c, peer)
            out["matches"][f"{cname}|{name}"] = dict(point=p, no_worse=ok)
    return out


def match_angle(curve: Curve, peer, steps=MATCH_STEPS):
    """This solver's point at the largest nu whose angle error is at most the peer's.

    Regula falsi (Illinois) on angle(nu) - peer angle between the sweep points that bracket it;
    the sweep's end point when none does.  Returns the point (a dict with ``nu``) and whether it
    is no worse than the peer in both measures.
    """
    pts = curve.ok()
    if not pts:
        return None, False
    target = peer["angle"] + ANGLE_FLOOR_DEG
    below = [p for p in pts if p["angle"] <= target]
    if not below:
        return pts[0], no_worse(pts[0], peer)
    lo = max(below, key=lambda p: p["nu"])
    above = [p for p in pts if p["nu"] > lo["nu"]]
    if above:
        hi = min(above, key=lambda p: p["nu"])
        flo, fhi = lo["angle"] - target, hi["angle"] - target
        for _ in range(steps):
            if no_worse(lo, peer) or hi["nu"] - lo["nu"] < 1e-4:
                break
            nu = lo["nu"] + (hi["nu"] - lo["nu"]) * flo / (flo - fhi) if fhi != flo else 0.5 * (lo["nu"] + hi["nu"])
            nu = min(max(nu, lo["nu"] + 1e-4), hi["nu"] - 1e-4)
            p = curve.at(nu)
            if "error" in p:
                break
            if p["angle"] <= target:
                lo, flo = p, p["angle"] - target
                fhi *= 0.5
            else:
                hi, fhi = p, p["angle"] - target
                flo *= 0.5
    best = [p for p in curve.ok() if p["angle"] <= target]
    good = [p for p in best if no_worse(p, peer)]
    best = [p for p in best if valid(p)] or best  # a valid blank, dominated, before an invalid one
    return (max(good, key=lambda p: p["nu"]) if good else max(best, key=lambda p: p["nu"])), bool(good)


def make_curves(mesh, metric, saved=None):
    """This solver's curves of one part (:data:`CURVES`), with the points of ``saved`` (a part's
    ``curves`` of an earlier run) already in them."""
    saved = saved or {}
    out = {}
    for name, on, area_strain, stiffness in CURVES:
        if on != "native" and not len(mesh.quads):
            continue
        solve_on = metric if on == "triangulated" else mesh
        measure_on = mesh if on == "quads" else metric
        out[name] = Curve(solve_on, measure_on, area_strain, stiffness,
                          [p for p in saved.get(name, []) if "error" not in p])
    return out


def measure_part(label, load, sweep, with_fc, saved=None):
    """Measure one part; ``saved`` (the part of an earlier run) keeps its peers and points, and
    only the curves it lacks are run."""
    try:
        mesh = load()
    except Exception as exc:
        return dict(label=label, error=f"not loaded: {_error(exc)}")
    metric = B.metric_mesh(mesh)
    out = dict(label=label, mesh=B.describe(mesh), quads=bool(len(mesh.quads)), peers={}, curves={})
    if saved and saved.get("peers"):
        out["peers"] = saved["peers"]
        if len(mesh.quads):
            out["peers_quads"] = saved.get("peers_quads", {})
    B.log(f"{label}: {out['mesh']}")
    curves = make_curves(mesh, metric, saved and saved.get("curves"))
    if len(mesh.quads):
        out.setdefault("peers_quads", {})
    if mesh.n_elements > LARGE:
        sweep = QUICK_SWEEP
    for c in curves.values():
        for nu in sweep:
            p = c.at(nu)
            if "error" in p:
                B.log(f"    nu {nu:+.3f}: {p['error']}")
    if not any(c.ok() for c in curves.values()):  # refused (closed, non-manifold): nothing to compare
        out["error"] = next(iter(curves["paper"].points.values()))["error"]
        out["curves"] = {k: list(c.points.values()) for k, c in curves.items()}
        return out
    for name, runner, _, _ in PEERS:
        if (name == "flatmesh" and not with_fc) or name in out["peers"]:
            continue
        try:
            res = getattr(B, runner)(mesh)
            out["peers"][name] = _point(metric, res["uv"], time_s=res["time_s"])
            if len(mesh.quads):
                out["peers_quads"][name] = _point(mesh, res["uv"], time_s=res["time_s"])
        except Exception as exc:
            out["peers"][name] = dict(error=_error(exc))
            B.log(f"    {name}: {out['peers'][name]['error']}")
    out["matches"] = {}
    for cname, c in curves.items():
        for name, peer in out["peers_quads" if cname in ON_QUADS_CURVES else "peers"].items():
            if "error" in peer or not c.ok():
                continue
            p, ok = match_angle(c, peer)
            out["matches"][f"{cname}|{name}"] = dict(point=p, no_worse=ok)
    out["curves"] = {k: c.ok() + [p for p in c.points.values() if "error" in p] for k, c in curves.items()}
    return out


def verdict(peer, m) -> str:
    """In words: the nu that is no worse, a tie within :data:`TIE_REL`, a peer angle error out
    of this solver's reach (its D_area then lower), or dominated (and by how much)."""
    p = m["point"]
    dd = p["d_area"] / peer["d_area"] - 1 if peer["d_area"] > D_FLOOR else 0.0
    da = p["angle"] - peer["angle"]
    where = f"nu {p['nu']:.4g} ({dd:+.2%} D_area, {da:+.4f} deg)"
    if not valid(p):
        return f"no valid blank of ours there: {where} [ours: {'not converged, ' * (not p.get('converged', True))}{p.get('flipped', 0)} flips]"
    if m["no_worse"]:
        if peer["d_area"] <= D_FLOOR and p["d_area"] <= D_FLOOR:
            return f"nu {p['nu']:.4g}: both at round-off"
        return where
    if dd <= TIE_REL and da <= TIE_REL * peer["angle"]:
        return f"tie within {TIE_REL:.1%}: {where}"
    if dd < 0:
        return f"angle out of reach: {where}"
    return f"**dominated**: {where}"


#: Order of the verdicts from best to worst, for :func:`best_table`.
RANK = ("no worse", "tie", "out of reach", "dominated", "no valid blank of ours")


def _rank(peer, m):
    """(class index in :data:`RANK`, D_area excess) of a match, for sorting."""
    v = verdict(peer, m)
    dd = m["point"]["d_area"] / peer["d_area"] - 1 if peer["d_area"] > D_FLOOR else 0.0
    if m["no_worse"] and valid(m["point"]):
        return 0, dd
    return (1 if v.startswith("tie") else 2 if v.startswith("angle") else 3 if v.startswith("**") else 4), dd


def best_table(parts) -> str:
    """Per part and peer: the best of this solver's settings (curve and nu) and its verdict."""
    peers = [n for n, *_ in PEERS]
    rows = []
    for part in parts:
        if "error" in part and not part.get("peers"):
            continue
        row = [part["label"], part["mesh"] + (" *" if part["quads"] else "")]
        for n in peers:
            cands = []
            for cname in part["curves"]:
                peer = part["peers_quads" if cname in ON_QUADS_CURVES else "peers"].get(n)
                m = part["matches"].get(f"{cname}|{n}")
                if peer and "error" not in peer and m:
                    cands.append((_rank(peer, m), cname, peer, m))
            if not cands:
                row.append("not run")
                continue
            (_, _), cname, peer, m = min(cands, key=lambda c: c[0])
            cell = f"{cname}: {verdict(peer, m)}"
            if peer["flipped"]:
                cell = f"not comparable: the peer folds {peer['flipped']} elements ({cell})"
            row.append(cell)
        rows.append(row)
    return B.md_table(["part", "elements"] + [f"vs {n}" for n in peers], rows)


def tables(parts) -> str:
    peers = [n for n, *_ in PEERS]
    rows, pts = [], []
    for part in parts:
        if "error" in part and not part.get("peers"):
            rows.append([part["label"], "-", "-"] + [part["error"]] + [""] * (len(peers) - 1))
            continue
        for cname in part["curves"]:
            row = [part["label"], part["mesh"] + (" *" if part["quads"] else ""), cname]
            for n in peers:
                peer = part["peers_quads" if cname in ON_QUADS_CURVES else "peers"].get(n)
                m = part["matches"].get(f"{cname}|{n}")
                if peer is None:
                    row.append("not run")
                elif "error" in peer:
                    row.append(f"failed: {peer['error'][:60]}")
                elif m is None:
                    row.append(part.get("error", "ours failed")[:80])
                elif peer["flipped"]:  # a blank with folds is no valid blank: nothing to be no worse than
                    row.append(f"not comparable: the peer folds {peer['flipped']} elements ({verdict(peer, m)})")
                else:
                    row.append(verdict(peer, m))
            rows.append(row)
        for n in peers:
            peer = part["peers"].get(n)
            if peer and "error" not in peer:
                pts.append([part["label"], n, B.fmt_sci(peer["d_area"], 4), f"{peer['angle']:.4f}", peer["flipped"],
                            f"{peer['area_ratio'] - 1:+.2e}", B.fmt_time(peer["time_s"])])
    t1 = B.md_table(["part", "elements", "this solver"] + [f"vs {n}" for n in peers], rows)
    t2 = B.md_table(["part", "peer", "D_area", "angle err (deg)", "flips", "area ratio - 1", "time"], pts)
    return ("The best setting of this solver per part and peer:\n\n" + best_table(parts) + "\n\nEvery curve:\n\n"
            + t1 + "\n\nThe peers' points:\n\n" + t2)


#: The curve whose metrics (and the peers') are taken on the native quads: a Q4 blank is
#: judged on its own elements, not on the triangles of a split it never had.
ON_QUADS = "exact, measured on the quads"
#: This solver's curves: (name, mesh, area_strain, stiffness).  ``mesh`` is "native" (solved on
#: the part's own elements, measured on the triangles), "triangulated" (solved and measured on
#: the triangles the peers get) or "quads" (solved and measured on the native quads); the last
#: two only for quad meshes.  "rest" is ``stiffness="rest"``: the strain measured on the 3D
#: element, whose nu = 0 and nu -> -1 are the energies of ARAP and LSCM.
CURVES = [("paper", "native", "linear", "current"), ("exact", "native", "exact", "current"),
          ("rest", "native", "linear", "rest"), ("rest, exact", "native", "exact", "rest"),
          ("exact, triangulated", "triangulated", "exact", "current"),
          ("rest, triangulated", "triangulated", "linear", "rest"),
          ("rest, exact, triangulated", "triangulated", "exact", "rest"),
          (ON_QUADS, "quads", "exact", "current"), ("rest, exact, measured on the quads", "quads", "exact", "rest")]
#: The curves compared with the peers' maps measured on the native quads.
ON_QUADS_CURVES = {name for name, on, _, _ in CURVES if on == "quads"}
#: (curve, line style, colour) of the plot.
CURVE_STYLES = [("paper", ":.", "tab:gray"), ("exact", "-o", "tab:blue"), ("exact, triangulated", "--.", "tab:cyan"),
                ("rest", ":x", "tab:brown"), ("rest, exact", "-x", "tab:olive"),
                ("rest, triangulated", "--x", "tab:pink")]


def plot(parts, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    parts = [p for p in parts if "error" not in p and any(p.get("curves", {}).values())]
    n = len(parts)
    cols = 5
    rows = max(1, math.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.0 * cols, 3.3 * rows), squeeze=False)
    for ax, part in zip(axes.ravel(), parts):
        for cname, style, colour in CURVE_STYLES:
            c = [p for p in part["curves"].get(cname, []) if "error" not in p]
            if not c:
                continue
            c.sort(key=lambda p: p["nu"])
            y = np.maximum([p["d_area"] for p in c], D_FLOOR)
            ax.plot([p["angle"] for p in c], y, style, color=colour, ms=3, lw=1, label=f"rreo {cname}")
            for p in c:
                if cname == "exact" and p["nu"] in (-0.999, 0.0, 0.9):
                    ax.annotate(f"{p['nu']:g}", (p["angle"], max(p["d_area"], D_FLOOR)), fontsize=6,
                                color="tab:blue", textcoords="offset points", xytext=(3, 3))
        for name, _, marker, colour in PEERS:
            peer = part["peers"].get(name)
            if peer and "error" not in peer:
                ax.plot([peer["angle"]], [max(peer["d_area"], D_FLOOR)], marker, color=colour, ms=7,
                        mec="k", mew=0.5, label=name + (" (flips)" if peer["flipped"] else ""), zorder=4)
        ax.set_yscale("log")
        ax.set_title(f"{part['label']}\n{part['mesh']}", fontsize=8)
        ax.tick_params(labelsize=6)
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize=5, loc="best")
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.supxlabel("mean |corner angle error| (deg)", fontsize=9)
    fig.supylabel("D_area (eq. 13)", fontsize=9)
    fig.suptitle("This solver's frontier over nu, the peers as points (lower-left is better)", fontsize=10)
    fig.tight_layout()
    B.save_figure(fig, path, dpi=90)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--only", metavar="TEXT", help="only parts whose label contains TEXT")
    p.add_argument("--quick", action="store_true", help="fewer nu")
    p.add_argument("--no-freecad", action="store_true")
    p.add_argument("--json", metavar="FILE", help="save the measurements")
    p.add_argument("--resume", action="store_true", help="keep the parts already in --json FILE")
    p.add_argument("--extend", metavar="FILE", help="re-measure the parts of a saved run, keeping its peers and "
                   "points: only the curves it lacks are run")
    p.add_argument("--from-json", metavar="FILE", help="plot and tabulate a saved run instead of measuring")
    p.add_argument("--png", default=str(B.REPO / "benchmarks" / "frontier.png"))
    a = p.parse_args(argv)
    if a.from_json:
        with open(a.from_json) as fh:
            parts = [rematch(p) for p in json.load(fh)]
    else:
        with_fc = B.have_freecad() and not a.no_freecad
        parts = []
        if a.resume and a.json and os.path.exists(a.json):
            with open(a.json) as fh:
                parts = json.load(fh)
        done = {p["label"] for p in parts}
        saved = {}
        if a.extend:
            with open(a.extend) as fh:
                saved = {p["label"]: p for p in json.load(fh)}
        for label, load in PARTS:
            if (a.only and a.only.lower() not in label.lower()) or label in done or (saved and label not in saved):
                continue
            parts.append(measure_part(label, load, QUICK_SWEEP if a.quick else SWEEP, with_fc, saved.get(label)))
            if a.json:  # after every part: a long run interrupted keeps what it measured
                with open(a.json, "w") as fh:
                    json.dump(parts, fh, indent=1)
    plot(parts, a.png)
    print(tables(parts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
