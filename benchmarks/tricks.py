"""What the process-wide tricks removed by issue 15 cost or saved: a checkout with them against one without.

    python benchmarks/tricks.py --base /tmp/work/base [--this CHECKOUT] [--repeat 5] [--n 1e5] [--out tricks.json]

The baseline checkout still has the tricks (glibc ``mallopt`` around ``flatten``, CHOLMOD's
OpenMP team serialised through libgomp, numpy's OpenBLAS on one thread, the factor-sized
stiffness buffer without huge pages); two of them can be switched off there by environment
variables, which isolates their effect:

- ``base``: every trick;
- ``base -heap``: ``RREO_HEAP_REUSE=0`` (no ``mallopt``);
- ``base -omp``: ``RREO_CHOLMOD_OPENMP=1`` (CHOLMOD's OpenMP left alone);
- ``this``: this checkout (no trick at all);
- ``this OMP_THREAD_LIMIT=1``: the same with the standard OpenMP environment variable that
  caps CHOLMOD's OpenMP team from outside (a user's choice, not the library's).

Every run is a fresh process (the mesh is built there, then one ``flatten`` is timed: a CLI
call), and the configurations alternate run by run so that the machine's drift hits all of
them alike.  The spherical cap of ``benchmarks/scale.py``, triangles and mixed, with CHOLMOD
and with SuperLU (``RREO_SOLVER``).  Prints medians and the min-max spread.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

CHILD = r"""
import json, sys, time
sys.path[:0] = [{bench!r}, {tests!r}]
import scale
from rreo_core import solver
mesh = scale.make_mesh("cap", {kind!r}, {n})
t = time.perf_counter()
r = solver.flatten(mesh)
wall = time.perf_counter() - t
print(json.dumps(dict(wall=wall, it=r.iterations, fact=r.factorizations,
                      fz=r.timings.get("factorization", 0.0))))
"""


def configs(base, this=ROOT):
    return [
        ("base", base, {}),
        ("base -heap", base, {"RREO_HEAP_REUSE": "0"}),
        ("base -omp", base, {"RREO_CHOLMOD_OPENMP": "1"}),
        ("this", this, {}),
        ("this OMP_THREAD_LIMIT=1", this, {"OMP_THREAD_LIMIT": "1"}),
    ]


def run_one(repo, env_extra, kind, n, backend):
    env = dict(os.environ, PYTHONPATH=repo, **env_extra)
    env.pop("RREO_SOLVER", None)
    if backend == "superlu":
        env["RREO_SOLVER"] = "superlu"
    code = CHILD.format(bench=HERE, tests=os.path.join(ROOT, "tests"), kind=kind, n=n)
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd="/tmp")
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if p.returncode or not lines:
        raise RuntimeError(p.stderr[-400:])
    return json.loads(lines[-1])


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", required=True)
    ap.add_argument("--this", default=ROOT, help="checkout without the tricks (default: this one)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--n", type=float, default=1e5)
    ap.add_argument("--kinds", default="tri,mixed")
    ap.add_argument("--backends", default="cholmod,superlu")
    ap.add_argument("--out", default="")
    ap.add_argument("--configs", default="", help="comma-separated subset of the configuration names")
    a = ap.parse_args(argv)
    chosen = [c for c in configs(a.base, a.this) if not a.configs or c[0] in a.configs.split(",")]
    res = {}
    for backend in a.backends.split(","):
        for kind in a.kinds.split(","):
            for rep in range(a.repeat):
                for name, repo, env in chosen:  # alternating, run by run
                    r = run_one(repo, env, kind, int(a.n), backend)
                    res.setdefault(f"{backend} {kind} | {name}", []).append(r)
                    print(backend, kind, name, rep, json.dumps(r), flush=True)
    if a.out:
        with open(a.out, "w") as fh:
            json.dump(res, fh)
    print("\n| backend, mesh | configuration | iterations / factorisations | flatten s, median (min-max) | factorisation s, median |")
    print("|---|---|---|---|---|")
    for key, rs in res.items():
        w = [r["wall"] for r in rs]
        f = [r["fz"] for r in rs]
        case, name = key.split(" | ")
        print(f"| {case} | {name} | {rs[0]['it']} / {rs[0]['fact']} | {statistics.median(w):.3f} "
              f"({min(w):.3f}-{max(w):.3f}) | {statistics.median(f):.3f} |")


if __name__ == "__main__":
    t0 = time.time()
    main()
    print(f"# {time.time() - t0:.0f} s", file=sys.stderr)
