"""How far a 1e5-element flatten is from the floor of its parts on this machine (issue 6).

    python benchmarks/floor.py                        # cap, tri and mixed, 1e5 elements; ~2 min
    python benchmarks/floor.py --kinds mixed --repeat 9 --elements 1e5

For each mesh, in one warm process:

1. the whole ``flatten`` REPEAT times: median and best wall time, and the best time of each
   part over those runs (``FlatResult.timings``; 'rest' = wall minus the listed parts:
   topology checks, rest shapes, pins, metrics and strains);
2. the primitives those parts are made of, each alone, best of N:
   - CHOLMOD on the solver's own K (captured from a run, in the solver's node order):
     symbolic analysis and numeric factorisation, their flops (the sum of the squared column
     counts of L) and the rate they run at;
   - one solve with that factor, against the time its bytes take at this machine's memory
     bandwidth (two passes over L, forwards and backwards);
   - one local step (registration + element forces) and one with the element stiffness, on
     the solver's thread pool;
3. the machine: dgemm of 2000 x 2000 and a numpy sum over 400 MB (one and two BLAS threads).

The 'sum of the best parts' is what a run would take if every part ran at its best time in
the same run; it is the floor of this design with these libraries, not of the problem.
The output is Markdown (committed in RESULTS.md).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import statistics
import sys
import time

import numpy as np
import scipy.sparse as sp

import benchlib as B
import scale

PARTS = ("initial", "ordering", "assembly", "factorization", "solve", "local")


def best_of(fn, n):
    """Best and median wall time of ``n`` calls of ``fn``."""
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts), statistics.median(ts)


def _blas_rates():
    """dgemm time and gemv time over 400 MB in this process, best of 5 each."""
    a = np.random.default_rng(0).random((2000, 2000))
    b = np.random.default_rng(1).random((2000, 2000))
    x = np.random.default_rng(2).random(50_000_000)  # 400 MB
    A = x.reshape(5000, 10000)
    v = np.ones(10000)
    a @ b
    t, _ = best_of(lambda: a @ b, 5)
    g, _ = best_of(lambda: A @ v, 5)
    s, _ = best_of(lambda: x.sum(), 5)
    return t, g, s, x.nbytes


def machine_rates():
    """The machine's BLAS on two threads here and on one in a child process
    (``OPENBLAS_NUM_THREADS=1``: the library no longer sets numpy's thread count)."""
    import json
    import os
    import subprocess

    t2, g2, s, nbytes = _blas_rates()
    code = f"import json, sys; sys.path.insert(0, {os.path.dirname(os.path.abspath(__file__))!r}); " \
           "import floor; print(json.dumps(floor._blas_rates()))"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    t1, g1, _, _ = json.loads(out.stdout.strip().splitlines()[-1])
    return dict(dgemm1=2 * 2000 ** 3 / t1 / 1e9, dgemm2=2 * 2000 ** 3 / t2 / 1e9,
                sum_bw=nbytes / s / 1e9, gemv1_bw=nbytes / g1 / 1e9, gemv2_bw=nbytes / g2 / 1e9)


def measure(surface, kind, n_elements, repeat, n_prim):
    from rreo_core import solver
    from rreo_core.numerics import linalg

    mesh = scale.make_mesh(surface, kind, n_elements)
    captured = {}
    real_factorize = linalg.factorize_spd

    def capture_factorize(A, ordering="amd"):
        captured["K"] = sp.csc_matrix(A, copy=True)
        captured["ordering"] = ordering
        return real_factorize(A, ordering=ordering)

    real_forces = solver._Solver.forces

    def capture_forces(self, P, *a, **k):
        captured.setdefault("solver", self)
        captured.setdefault("P", np.array(P, copy=True))
        return real_forces(self, P, *a, **k)

    # warm-up run with the capture hooks, then the timed runs without them
    linalg.factorize_spd, solver._Solver.forces = capture_factorize, capture_forces
    try:
        solver.flatten(mesh)
    finally:
        linalg.factorize_spd, solver._Solver.forces = real_factorize, real_forces
    walls, parts, iters = [], {p: [] for p in PARTS}, set()
    for _ in range(repeat):
        t = time.perf_counter()
        r = solver.flatten(mesh)
        walls.append(time.perf_counter() - t)
        iters.add(r.iterations)
        for p in PARTS:
            parts[p].append(r.timings.get(p, 0.0))
    rest = [w - sum(parts[p][i] for p in PARTS) for i, w in enumerate(walls)]
    n_it = max(iters)
    out = dict(label=f"{surface} {kind}", elements=mesh.n_elements, vertices=mesh.n_vertices,
               iterations=sorted(iters), wall_med=statistics.median(walls), wall_best=min(walls),
               part_best={p: min(v) for p, v in parts.items()}, rest_best=min(rest))
    out["sum_best"] = sum(out["part_best"].values()) + out["rest_best"]

    # --- primitives -------------------------------------------------------------------
    from sksparse.cholmod import analyze  # the solver's backend at this size

    K = captured["K"]
    # the primitives as the solver runs them (the library sets no process-wide thread counts)
    sym = analyze(K, ordering_method=captured["ordering"])
    out["analyze"], _ = best_of(lambda: analyze(K, ordering_method=captured["ordering"]), n_prim)
    out["numeric"], _ = best_of(lambda: sym.cholesky(K), n_prim)
    f = sym.cholesky(K)
    L = f.L()
    cc = np.diff(L.indptr).astype(np.float64)
    out["flops"] = float((cc ** 2).sum())
    out["L_nnz"] = int(L.nnz)
    del L
    b = np.random.default_rng(3).random(K.shape[0])
    out["solve_raw"], _ = best_of(lambda: f(b), n_prim)
    S, P = captured["solver"], captured["P"]
    with concurrent.futures.ThreadPoolExecutor(S.n_threads) as pool:
        S.pool = pool if S.n_threads > 1 else None
        out["forces"], _ = best_of(lambda: S.forces(P), n_prim)
        out["forces_k"], _ = best_of(lambda: S.forces(P, with_stiffness=True, stiffness_on="registered"),
                                     n_prim)
        S.pool = None
    out["threads"] = S.n_threads
    return out


def fmt(t):
    return f"{t * 1e3:.0f} ms" if t < 1 else f"{t:.2f} s"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--elements", default="1e5")
    p.add_argument("--surfaces", default="cap")
    p.add_argument("--kinds", default="tri,mixed")
    p.add_argument("--repeat", type=int, default=7, help="whole flattens per mesh")
    p.add_argument("--prim", type=int, default=7, help="calls per primitive")
    a = p.parse_args(argv)
    n = int(float(a.elements))
    from rreo_core.numerics import linalg

    if linalg.backend_name() != "cholmod":
        raise SystemExit("floor.py measures the CHOLMOD backend: install scikit-sparse (rreo[fast])")
    t0 = time.perf_counter()
    rates = machine_rates()
    rows = [measure(s, k, n, a.repeat, a.prim) for s in a.surfaces.split(",") for k in a.kinds.split(",")]
    print(f"Machine: dgemm 2000^2 {rates['dgemm1']:.0f} GFlop/s on one BLAS thread, {rates['dgemm2']:.0f} on "
          f"two; memory read (numpy sum of 400 MB) {rates['sum_bw']:.1f} GB/s, dgemv over 400 MB "
          f"{rates['gemv1_bw']:.1f} GB/s on one thread, {rates['gemv2_bw']:.1f} on two.\n")
    print(B.md_table(
        ["mesh", "elements", "vertices", "iterations", "wall median", "wall best"]
        + [f"best {p_}" for p_ in PARTS] + ["best rest", "sum of the best parts"],
        [[r["label"], r["elements"], r["vertices"], "/".join(map(str, r["iterations"])), fmt(r["wall_med"]),
          fmt(r["wall_best"])] + [fmt(r["part_best"][p_]) for p_ in PARTS] + [fmt(r["rest_best"]), fmt(r["sum_best"])]
         for r in rows]))
    print()
    print(B.md_table(
        ["mesh", "CHOLMOD analysis", "numeric factorisation", "flops", "rate", "L nonzeros",
         "one solve", "two passes over L at the dgemv rate (1 / 2 threads)", "local step", "local step + stiffness",
         "threads"],
        [[r["label"], fmt(r["analyze"]), fmt(r["numeric"]), f"{r['flops'] / 1e9:.2f} G",
          f"{r['flops'] / r['numeric'] / 1e9:.1f} GFlop/s", f"{r['L_nnz'] / 1e6:.1f} M", fmt(r["solve_raw"]),
          f"{fmt(2 * 8 * r['L_nnz'] / rates['gemv1_bw'] / 1e9)} / {fmt(2 * 8 * r['L_nnz'] / rates['gemv2_bw'] / 1e9)}",
          fmt(r["forces"]), fmt(r["forces_k"]), r["threads"]] for r in rows]))
    print(f"\n_(floor.py took {time.perf_counter() - t0:.0f} s; bytes of L counted as 8 per nonzero "
          "(its values only: a lower bound on what a solve reads)_")


if __name__ == "__main__":
    main()
