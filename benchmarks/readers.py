"""Mesh-file reading at scale (issue 6): how long ``read_mesh`` takes for 1e5 - 1e6 elements.

    python benchmarks/readers.py                     # 1e5 and 1e6 elements; about 4 min
    python benchmarks/readers.py --sizes 1e5 --repeat 3

The mixed spherical cap of ``scale.py`` (two thirds triangles) is written in every text
format a user brings from an FE pre-processor or a mesher: OBJ, Abaqus ``.inp``, Nastran
small field (8 columns), large field (``GRID*``, 16 columns, continuation lines) and free
field (commas, with a ``$`` comment on each element card), LS-DYNA fixed columns and comma
free format, and binary STL (of the triangulated mesh).  Each file is read in a fresh
process (median of ``--repeat`` reads in it), and checked against the mesh it was written
from: the same element counts, and coordinates equal to the precision the format holds.
The output is Markdown (committed in RESULTS.md).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np

import benchlib as B
import scale

FORMATS = [  # (file name, description)
    ("mesh.obj", "OBJ"),
    ("mesh.inp", "Abaqus .inp"),
    ("small.bdf", "Nastran small field"),
    ("large.bdf", "Nastran large field (GRID*)"),
    ("free.bdf", "Nastran free field"),
    ("fixed.k", "LS-DYNA fixed columns"),
    ("free.k", "LS-DYNA free format"),
    ("mesh.stl", "STL binary (triangulated)"),
]


def _lines(fmt, rows):
    """``fmt % row`` for every row, joined (the writer of this benchmark only)."""
    return "".join(fmt % tuple(r) for r in rows)


def write_all(mesh, folder):
    """Write ``mesh`` in every format of :data:`FORMATS` into ``folder``; return the paths."""
    V = mesh.vertices
    T, Q = mesh.triangles + 1, mesh.quads + 1
    nv, nt = len(V), len(T)
    ids = np.arange(1, nv + 1)
    vid = np.column_stack([ids, V])
    tri_el = np.column_stack([np.arange(1, nt + 1), T])
    quad_el = np.column_stack([np.arange(nt + 1, nt + len(Q) + 1), Q])
    paths = {}

    def put(name, text):
        p = os.path.join(folder, name)
        with open(p, "w") as fh:
            fh.write(text)
        paths[name] = p

    put("mesh.obj", _lines("v %.17g %.17g %.17g\n", V) + _lines("f %d %d %d\n", T) + _lines("f %d %d %d %d\n", Q))
    put("mesh.inp", "*NODE\n" + _lines("%d, %.17g, %.17g, %.17g\n", vid) + "*ELEMENT, TYPE=S3, ELSET=T\n"
        + _lines("%d, %d, %d, %d\n", tri_el) + "*ELEMENT, TYPE=S4R, ELSET=Q\n" + _lines("%d, %d, %d, %d, %d\n", quad_el))
    small = np.char.mod("%8.3f", V)  # 8 columns hold 3 decimals of this part (+-100 mm)
    put("small.bdf", "BEGIN BULK\n" + "".join(
        "GRID    %8d        %s%s%s\n" % (i, *s) for i, s in zip(ids, small.tolist()))
        + _lines("CTRIA3  %8d       1%8d%8d%8d\n", tri_el) + _lines("CQUAD4  %8d       1%8d%8d%8d%8d\n", quad_el)
        + "ENDDATA\n")
    large = np.char.mod("%16.9f", V)
    put("large.bdf", "BEGIN BULK\n" + "".join(
        "GRID*   %16d                %s%s\n*       %s\n" % (i, *s) for i, s in zip(ids, large.tolist()))
        + _lines("CTRIA3  %8d       1%8d%8d%8d\n", tri_el) + _lines("CQUAD4  %8d       1%8d%8d%8d%8d\n", quad_el)
        + "ENDDATA\n")
    put("free.bdf", "BEGIN BULK\n" + _lines("GRID,%d,,%.10g,%.10g,%.10g\n", vid)
        + _lines("CTRIA3,%d,1,%d,%d,%d $ shell\n", tri_el) + _lines("CQUAD4,%d,1,%d,%d,%d,%d $ shell\n", quad_el)
        + "ENDDATA\n")
    fixed = np.char.mod("%16.9f", V)
    put("fixed.k", "*KEYWORD\n*NODE\n" + "".join("%8d%s%s%s\n" % (i, *s) for i, s in zip(ids, fixed.tolist()))
        + "*ELEMENT_SHELL\n" + _lines("%8d       1%8d%8d%8d%8d\n", np.column_stack([tri_el, T[:, 2]]))
        + _lines("%8d       1%8d%8d%8d%8d\n", quad_el) + "*END\n")
    put("free.k", "*KEYWORD\n*NODE\n" + _lines("%d,%.10g,%.10g,%.10g\n", vid) + "*ELEMENT_SHELL\n"
        + _lines("%d,1,%d,%d,%d,%d\n", np.column_stack([tri_el, T[:, 2]])) + _lines("%d,1,%d,%d,%d,%d\n", quad_el)
        + "*END\n")
    tm = mesh.triangulated()
    tri = tm.vertices[tm.triangles].astype("<f4")
    rec = np.zeros(len(tri), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = tri
    p = os.path.join(folder, "mesh.stl")
    with open(p, "wb") as fh:
        fh.write(b"rreo readers benchmark".ljust(80) + struct.pack("<I", len(tri)) + rec.tobytes())
    paths["mesh.stl"] = p
    return paths


CHILD = r"""
import json, statistics, sys, time
import numpy as np
sys.path.insert(0, sys.argv[1])
from rreo_core.formats.meshfiles import read_mesh
path, repeat = sys.argv[2], int(sys.argv[3])
ts = []
for _ in range(repeat):
    t = time.perf_counter()
    m = read_mesh(path)
    ts.append(time.perf_counter() - t)
np.save(sys.argv[4], m.vertices)
print(json.dumps(dict(time=statistics.median(ts), times=ts, tris=len(m.triangles), quads=len(m.quads),
                      vertices=m.n_vertices)))
"""


def read_in_child(path, repeat, out_npy, root=B.REPO):
    p = subprocess.run([sys.executable, "-c", CHILD, str(root), path, str(repeat), out_npy],
                       capture_output=True, text=True, timeout=3600)
    if p.returncode:
        raise RuntimeError(p.stderr[-2000:])
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1e5,1e6")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--baseline", help="another checkout (its folder holding rreo_core) read side by side, "
                    "e.g. of the previous commit: git worktree add /tmp/base HEAD~1")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = []
    for size in [int(float(s)) for s in a.sizes.split(",")]:
        mesh = scale.make_mesh("cap", "mixed", size)
        with tempfile.TemporaryDirectory() as folder:
            paths = write_all(mesh, folder)
            tri_count = len(mesh.triangulated().triangles)
            for name, label in FORMATS:
                base = None
                if a.baseline:
                    base = read_in_child(paths[name], a.repeat, os.path.join(folder, "v.npy"), a.baseline)
                r = read_in_child(paths[name], a.repeat, os.path.join(folder, "v.npy"))
                V = np.load(os.path.join(folder, "v.npy"))
                if name == "mesh.stl":
                    ok = r["tris"] == tri_count and r["quads"] == 0
                    err = float(np.abs(np.sort(V, axis=0) - np.sort(mesh.vertices, axis=0)).max())
                else:
                    ok = (r["tris"], r["quads"]) == (len(mesh.triangles), len(mesh.quads))
                    err = float(np.abs(V - mesh.vertices).max())
                rows.append([f"{mesh.n_elements}", label, f"{os.path.getsize(paths[name]) / 2**20:.0f} MB"]
                            + ([B.fmt_time(base["time"])] if a.baseline else [])
                            + [B.fmt_time(r["time"]), " / ".join(f"{t:.2f}" for t in r["times"]),
                               "yes" if ok else "NO", f"{err:.1e}"])
                B.log(" | ".join(rows[-1]))
    print(B.md_table(["elements", "format", "file size"] + (["baseline read_mesh (median)"] if a.baseline else [])
                     + ["read_mesh (median)", "each read, s", "elements as written", "max coordinate error"], rows))
    print(f"\n_(readers.py took {time.perf_counter() - t0:.0f} s; each file read {a.repeat} times in one "
          "fresh process)_")


if __name__ == "__main__":
    main()
