"""Scale benchmark (issue 6): 1e4 - 1e6 elements, this solver against libigl ARAP and LSCM.

    python benchmarks/scale.py                          # 1e4, 1e5, 1e6; about 25-40 min
    python benchmarks/scale.py --sizes 1e4,1e5 --repeat 3
    python benchmarks/scale.py --quick                  # 1e4 only, once, no end-to-end run

Meshes are generated (a spherical cap: a gnomonic square grid on a sphere R = 100, 30 deg
half-width; the saddle z = 0.004 (x^2 - y^2) of ``tests/surfaces.py``), each all-triangle
(every grid quad split) and mixed (a random half of the quads split).  Every method runs in a
fresh subprocess, so the peak RSS (``ru_maxrss`` of the child) is that method's own; the
child builds the mesh, runs the method ``repeat`` times (median wall time) and only then
computes the metrics (the metrics do not count towards the peak RSS; the mesh does, see the
"RSS mesh only" column, measured after building it).  Wall time is the whole call: initial
map + iterations to convergence (ARAP: its LSCM start + 50 iterations).  At 1e6 elements and
above every method runs once (``--repeat-big``).  Metrics of mixed meshes are computed on the
triangulated mesh for every method (the peers need triangles); this solver flattens the quads.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import benchlib as B

#: Sizes at or above this run once per method (libigl ARAP takes ~90 s at 1e6).
BIG = 1_000_000
#: Largest size for the paper-faithful mode (it re-factorises K every iteration).
PAPER_MAX = 100_000
#: Spherical cap radius and angular half-width of its square parameter grid.
CAP_RADIUS = 100.0
CAP_HALF_ANGLE_DEG = 30.0
#: Saddle as in tests/surfaces.py.
SADDLE_SIZE = 100.0
SADDLE_K = 0.004
#: Timeout of one child run, seconds.
CHILD_TIMEOUT_S = 3600


def grid_side(n_elements: int, kind: str) -> int:
    """Quads per side so the grid has about ``n_elements`` elements of ``kind``."""
    per_quad = 2.0 if kind == "tri" else 1.5  # mixed: half of the quads split in two
    return max(2, int(round(np.sqrt(n_elements / per_quad))))


def make_mesh(surface: str, kind: str, n_elements: int):
    """Generated cap or saddle with about ``n_elements`` elements, ``kind`` "tri" or "mixed"."""
    import surfaces

    n = grid_side(n_elements, kind)
    if surface == "saddle":
        return surfaces.saddle(kind, size=SADDLE_SIZE, k=SADDLE_K, n=n)
    a = np.tan(np.radians(CAP_HALF_ANGLE_DEG))
    x = np.linspace(-a, a, n + 1)
    X, Y = np.meshgrid(x, x)
    d = np.stack([X.ravel(), Y.ravel(), np.ones(X.size)], axis=1)
    V = CAP_RADIUS * d / np.linalg.norm(d, axis=1, keepdims=True)
    return surfaces.as_kind(V, surfaces.grid_quads(n, n), kind)


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def child(spec: dict) -> dict:
    """One method on one generated mesh, in this (fresh) process."""
    t = time.perf_counter()
    mesh = make_mesh(spec["surface"], spec["kind"], spec["n"])
    gen_s = time.perf_counter() - t
    rss_mesh = _rss_mb()
    method = spec["method"]
    if method.startswith("rreo"):
        mode = method.split("-")[1]

        def fn(m):
            return B.run_rreo(m, mode=mode)
    elif method == "arap":
        fn = B.run_igl_arap
    elif method == "lscm":
        fn = B.run_igl_lscm
    else:
        raise ValueError(method)
    times, first = [], None
    for _ in range(spec["repeat"]):
        res = fn(mesh)
        times.append(res["time_s"])
        first = first or res
    rss_peak = _rss_mb()
    met = B.measure(mesh, first["uv"])
    return dict(
        spec, elements=mesh.n_elements, n_tri=len(mesh.triangles), n_quad=len(mesh.quads),
        n_vertices=mesh.n_vertices, gen_s=gen_s, times=times, time_med=statistics.median(times),
        iterations=first["iterations"], info=first["info"], rss_mesh_mb=rss_mesh, rss_peak_mb=rss_peak,
        d_area=met["d_area"], angle_deg=met["angle_error_deg"], flipped=met["flipped"],
        area_ratio=met["area_ratio"],
    )


def run_child(spec: dict) -> dict:
    cmd = [sys.executable, os.path.abspath(__file__), "--child", json.dumps(spec)]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=CHILD_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return dict(spec, error=f"timeout after {CHILD_TIMEOUT_S} s")
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if p.returncode != 0 or not lines:
        tail = (p.stderr.strip().splitlines() or ["?"])[-1]
        return dict(spec, error=f"exit {p.returncode}: {tail[:160]}")
    return json.loads(lines[-1])


METHOD_LABEL = {"rreo-fast": "rreo fast", "rreo-paper": "rreo paper", "arap": "libigl ARAP (50 it)",
                "lscm": "libigl LSCM"}


def end_to_end(repeat: int) -> list:
    """``rreo flatten <Machina STEP> --faces 1 -o x.dxf``, timed as a user runs it."""
    exe = shutil.which("rreo")
    cmd = [exe] if exe else [sys.executable, "-m", "rreo_core.cli"]
    try:
        step = B.real(B.MACHINA_STEP.name)
    except FileNotFoundError as exc:
        return [dict(error=str(exc))]
    out = []
    with tempfile.TemporaryDirectory() as d:
        dxf = os.path.join(d, "x.dxf")
        js = os.path.join(d, "x.json")
        full = cmd + ["flatten", str(step), "--faces", "1", "-o", dxf, "--json", js, "--quiet"]
        for _ in range(repeat):
            if os.path.exists(dxf):
                os.remove(dxf)
            t = time.perf_counter()
            p = subprocess.run(full, capture_output=True, text=True, timeout=CHILD_TIMEOUT_S)
            dt = time.perf_counter() - t
            info = dict(time_s=dt, returncode=p.returncode, dxf_bytes=os.path.getsize(dxf) if os.path.exists(dxf) else 0,
                        stderr=p.stderr.strip().splitlines()[-1:] if p.stderr.strip() else [])
            if os.path.exists(js):
                with open(js) as fh:
                    info["json"] = json.load(fh)
            out.append(info)
            B.log(f"  STEP -> DXF: {dt:.1f} s, exit {p.returncode}")
    return out


def _element_text(r):
    if r["n_quad"] == 0:
        return f"{r['elements']} tri"
    return f"{r['elements']} ({r['n_tri']} tri + {r['n_quad']} quad)"


def report(results: list, e2e: list, args) -> str:
    rows = []
    prof = []
    for r in results:
        label = f"{r['surface']} {r['kind']}"
        if "error" in r:
            rows.append([label, f"~{r['n']:.0e}", METHOD_LABEL[r["method"]], "failed", "-", "-", "-", "-", "-", r["error"]])
            continue
        info = r["info"]
        it = "-" if r["iterations"] is None else str(r["iterations"])
        if "factorizations" in info:
            it += f" ({info['factorizations']} fact.)"
            if not info["converged"]:
                it += f" {info['stop_reason']}"
        t = B.fmt_time(r["time_med"]) + ("" if len(r["times"]) > 1 else " (1 run)")
        rows.append([label, _element_text(r), METHOD_LABEL[r["method"]], t, it, B.fmt_sci(r["d_area"]),
                     f"{r['angle_deg']:.3f}", r["flipped"], f"{r['rss_peak_mb']:.0f} MB", f"{r['rss_mesh_mb']:.0f} MB"])
        if r["method"].startswith("rreo") and info.get("timings"):
            tm = info["timings"]
            known = sum(tm.values())
            prof.append([label, _element_text(r), METHOD_LABEL[r["method"]], B.fmt_time(r["times"][0])]
                        + [B.fmt_time(tm.get(k, 0.0)) for k in ("initial", "ordering", "assembly", "factorization", "solve", "local")]
                        + [B.fmt_time(max(0.0, r["times"][0] - known)), str(info.get("factorizations", "-")),
                           info.get("init", "-")])
    # speed-up and D_area ratio against ARAP on the same mesh
    ratio_rows = []
    by_key = {}
    for r in results:
        if "error" not in r:
            by_key[(r["surface"], r["kind"], r["n"], r["method"])] = r
    for (s, k, n, m), r in by_key.items():
        if not m.startswith("rreo"):
            continue
        a = by_key.get((s, k, n, "arap"))
        if a is None:
            continue
        ratio_rows.append([f"{s} {k}", _element_text(r), METHOD_LABEL[m], f"{a['time_med'] / r['time_med']:.1f}x",
                           f"{r['d_area'] / a['d_area']:.3f}", f"{r['flipped']} / {a['flipped']}"])
    txt = [f"Sizes {args.sizes}; median of {args.repeat} run(s) below {BIG:.0e} elements, "
           f"{args.repeat_big} at and above. Each method in a fresh subprocess; wall time = initial map + "
           f"iterations to convergence. Peak RSS = `ru_maxrss` of the child (mesh included; "
           f"'RSS mesh only' = after building the mesh, before the method).\n",
           B.md_table(["mesh", "elements", "method", "wall time", "iterations", "D_area", "angle err (deg)",
                       "flips", "peak RSS", "RSS mesh only"], rows),
           "\n**Against libigl ARAP on the same mesh, same run** (time ARAP / time rreo; D_area rreo / ARAP; "
           "flips rreo / ARAP):\n",
           B.md_table(["mesh", "elements", "method", "speed-up vs ARAP", "D_area / ARAP", "flips"], ratio_rows),
           "\n**Profile of this solver** (`FlatResult.timings` of the first run; 'ordering' = nested "
           "dissection of the flat start (from 2000 vertices); 'assembly' includes the one-off sparsity "
           "pattern; 'local step' = registration + forces (+ element stiffness when K is rebuilt); "
           "'other' = wall time minus the listed parts: topology checks, rest shapes, metrics, strains):\n",
           B.md_table(["mesh", "elements", "method", "wall", "initial map", "ordering", "assembly", "factorization",
                       "solve", "local step", "other", "factorizations", "init used"], prof)]
    if e2e:
        ok = [e for e in e2e if "time_s" in e]
        if ok:
            med = statistics.median(e["time_s"] for e in ok)
            times = ", ".join(f"{e['time_s']:.1f}" for e in ok)
            txt.append(f"\n**End to end**: `rreo flatten ../shared/data/real/{B.MACHINA_STEP.name} --faces 1 -o x.dxf` "
                       f"(read STEP, tessellate Face1, flatten, certify, write DXF): median {med:.1f} s of {len(ok)} "
                       f"run(s) (times {times} s), exit status "
                       f"{ok[0]['returncode']}, DXF {ok[0]['dxf_bytes']} bytes.")
            if ok[0]["returncode"] != 0:
                txt.append(f"  stderr: `{' '.join(ok[0]['stderr'])}`")
        else:
            txt.append(f"\n**End to end**: not run ({e2e[0].get('error')})")
    return "\n".join(txt)


def parse_sizes(text: str):
    return [int(float(s)) for s in text.split(",") if s.strip()]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--child", help=argparse.SUPPRESS)
    p.add_argument("--sizes", default="1e4,1e5,1e6", help="element counts, comma separated (default 1e4,1e5,1e6)")
    p.add_argument("--repeat", type=int, default=3, help="runs per method below 1e6 elements (median; default 3)")
    p.add_argument("--repeat-big", type=int, default=1, help="runs per method at >= 1e6 elements (default 1)")
    p.add_argument("--surfaces", default="cap,saddle")
    p.add_argument("--kinds", default="tri,mixed")
    p.add_argument("--no-arap-big", action="store_true", help="skip libigl ARAP at >= 1e6 elements (~90 s each)")
    p.add_argument("--no-e2e", action="store_true", help="skip the STEP -> DXF end-to-end run")
    p.add_argument("--quick", action="store_true", help="--sizes 1e4 --repeat 1 --no-e2e")
    p.add_argument("--json-out", metavar="FILE", help="also write the raw results as JSON")
    a = p.parse_args(argv)
    if a.child:
        print(json.dumps(child(json.loads(a.child))))
        return 0
    if a.quick:
        a.sizes, a.repeat, a.no_e2e = "1e4", 1, True
    if not B.have_igl():
        B.log("libigl is not installed: pip install libigl (peer rows missing)")
    results = []
    t0 = time.perf_counter()
    for n in parse_sizes(a.sizes):
        for surface in a.surfaces.split(","):
            for kind in a.kinds.split(","):
                methods = ["rreo-fast"] + (["rreo-paper"] if n <= PAPER_MAX else [])
                if B.have_igl() and not (n >= BIG and a.no_arap_big):
                    methods += ["arap", "lscm"]
                for m in methods:
                    spec = dict(surface=surface, kind=kind, n=n, method=m, repeat=a.repeat_big if n >= BIG else a.repeat)
                    B.log(f"{surface} {kind} {n:.0e} {m} ...")
                    r = run_child(spec)
                    peak = "" if "error" in r else f"peak {r['rss_peak_mb']:.0f} MB"
                    B.log(f"   -> {r.get('error') or B.fmt_time(r['time_med'])} {peak}")
                    results.append(r)
    e2e = [] if a.no_e2e else end_to_end(a.repeat_big)
    if a.json_out:
        with open(a.json_out, "w") as fh:
            json.dump(dict(results=results, e2e=e2e), fh, indent=1)
    print(report(results, e2e, a))
    B.log(f"scale.py took {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
