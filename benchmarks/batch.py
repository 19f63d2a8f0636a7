"""Batches (issue 23): 100 generated parts through ``rreo batch`` on 1, 2, N local workers and a local Dask cluster.

    PYTHONPATH=. python benchmarks/batch.py [--parts 100] [--workers 1,2,4] [--no-dask]

Every configuration is one ``rreo batch`` command in a fresh process (start-up included), on a
fresh output folder. The parts are small spherical caps and saddles (``tests/surfaces.py``,
2-5k triangles). ``solve`` is the mean of the parts' own ``time_s`` (read, develop, certificate;
what a single ``rreo flatten`` reports), ``in-process`` develops the same parts one after the
other in one warm Python process (the floor for one worker). Overhead per part = workers x
wall / parts - solve: what a part costs beyond its own development (process fork and first
calls, scheduling, writing, the summary).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchlib import REPO, log

from surfaces import saddle, spherical_cap  # noqa: E402  (benchlib puts tests/ on the path)


def make_parts(folder: Path, n: int):
    from rreo_core.formats.meshfiles import write_obj

    for k in range(n):  # one file per part
        if k % 2:
            m = saddle("tri", size=80.0 + k, k=0.003, n=34 + k % 16)
        else:
            m = spherical_cap(R=100.0 + k, deg=30.0 + k % 20, n=20 + k % 9, seed=k)
        write_obj(folder / f"part{k:03d}.obj", m.vertices, m.triangles)


def in_process(folder: Path, out: Path) -> float:
    from rreo_core.cli import main

    out.mkdir()
    t0 = time.perf_counter()
    for f in sorted(folder.glob("*.obj")):  # one flatten per part, as the batch's worker does
        main(["flatten", str(f), "-o", str(out / (f.stem + ".dxf")), "--json", str(out / (f.stem + ".json")), "--quiet"])
    return time.perf_counter() - t0


def batch(folder: Path, out: Path, *extra) -> float:
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "rreo_core.cli", "batch", str(folder), "-o", str(out), "--quiet", *extra],
                       env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"rreo batch {' '.join(extra)} exited {r.returncode}: {r.stderr}")
    return wall


def solve_mean(out: Path) -> tuple[float, int]:
    rows = json.loads((out / "summary.json").read_text())["rows"]
    times = [json.loads((out / f"{r['name']}.json").read_text())["time_s"] for r in rows]
    return sum(times) / len(times), len(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", type=int, default=100)
    ap.add_argument("--workers", default=f"1,2,{2 * len(os.sched_getaffinity(0))}")
    ap.add_argument("--no-dask", action="store_true")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        parts = tmp / "parts"
        parts.mkdir()
        make_parts(parts, a.parts)
        from rreo_core.formats.meshfiles import read_mesh

        sizes = [read_mesh(p).n_elements for p in sorted(parts.glob("*.obj"))]
        log(f"{a.parts} parts, {min(sizes)}-{max(sizes)} triangles")
        rows = []
        wall = in_process(parts, tmp / "inproc")
        solve, n = solve_mean(tmp / "inproc") if (tmp / "inproc" / "summary.json").exists() else (None, a.parts)
        rows.append(("in-process, one after the other", 1, wall))
        configs = [(f"local, --jobs {w}", w, ("--jobs", str(w))) for w in map(int, a.workers.split(","))]
        if not a.no_dask:
            configs.append(("Dask LocalCluster (--scheduler local), 2 workers", 2, ("--scheduler", "local", "--jobs", "2")))
        solves = {}
        for k, (label, w, extra) in enumerate(configs):
            log(label)
            out = tmp / f"out{k}"
            rows.append((label, w, batch(parts, out, *extra)))
            solves[label] = solve_mean(out)[0]
        solve = solves[configs[0][0]]
        print(f"{a.parts} parts of {min(sizes)}-{max(sizes)} triangles; solve per part (mean of the parts' "
              f"time_s, --jobs 1) {solve:.3f} s\n")
        print("| run | workers | wall s | parts/s | wall per part s | overhead per part s |")
        print("|---|---:|---:|---:|---:|---:|")
        for label, w, wall in rows:
            over = w * wall / a.parts - solves.get(label, solve)
            print(f"| {label} | {w} | {wall:.1f} | {a.parts / wall:.2f} | {wall / a.parts:.3f} | {over:+.3f} |")


if __name__ == "__main__":
    main()
