"""Same blanks before and after a change: develop every real mesh of ../shared, save or compare.

    python benchmarks/blanks.py save  OUT.npz [--repo CHECKOUT]   # the flat positions of every part
    python benchmarks/blanks.py check OUT.npz [--rtol 1e-9]       # this checkout against a saved run

``--repo`` runs another checkout's rreo_core (e.g. a ``git worktree`` of the commit before a
refactoring), so both runs use the same script.  Meshes are developed with the defaults and
``force=True`` (a blank that fails its certificate is still compared).  Relative difference: the
largest change of a flat position divided by the part's size.
"""

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "..", "shared", "data", "real")
MESH_EXT = (".obj", ".off", ".stl", ".inp", ".nas", ".bdf", ".k")
CAD_EXT = (".stp", ".step", ".igs", ".brep")


def _develop_all(repo):
    sys.path.insert(0, repo)
    import rreo_core  # noqa: F401
    try:
        from rreo_core.formats.meshfiles import read_mesh
    except ImportError:
        from rreo_core.meshfiles import read_mesh
    from rreo_core.blank import develop

    out = {}
    for name in sorted(os.listdir(DATA)):
        path = os.path.join(DATA, name)
        if not name.lower().endswith(MESH_EXT):
            continue
        t = time.perf_counter()
        try:
            blank = develop([read_mesh(path)], force=True)
        except Exception as exc:  # a refused mesh is part of the behaviour to keep
            out[name + "/error"] = np.array(type(exc).__name__ + ": " + str(exc))
            print(f"{name}: {type(exc).__name__}", file=sys.stderr)
            continue
        for k, p in enumerate(blank.parts):
            out[f"{name}/{k}"] = p.uv
        print(f"{name}: {len(blank.parts)} parts, {time.perf_counter() - t:.1f} s", file=sys.stderr)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=("save", "check"))
    ap.add_argument("npz")
    ap.add_argument("--repo", default=os.path.join(HERE, ".."))
    ap.add_argument("--rtol", type=float, default=1e-9)
    a = ap.parse_args()
    if not os.path.isdir(DATA):
        sys.exit(f"skipped: {DATA} is absent")
    got = _develop_all(os.path.abspath(a.repo))
    if a.what == "save":
        np.savez_compressed(a.npz, **got)
        return
    ref = dict(np.load(a.npz))
    bad = 0
    for key in sorted(set(ref) | set(got)):
        if key not in ref or key not in got:
            print(f"{key}: only in {'the saved run' if key in ref else 'this run'}")
            bad += 1
            continue
        r, g = ref[key], got[key]
        if r.dtype.kind == "U":
            same = str(r) == str(g)
            print(f"{key}: {'same error' if same else f'error changed: {r} -> {g}'}")
            bad += not same
            continue
        size = float(np.nanmax(np.ptp(r, axis=0))) if np.isfinite(r).any() else 1.0
        d = float(np.nanmax(np.abs(r - g))) / size if r.shape == g.shape else np.inf
        print(f"{key}: max relative change {d:.2e}")
        bad += not (d <= a.rtol)
    print(f"{bad} of {len(set(ref) | set(got))} differ beyond {a.rtol:g}")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
