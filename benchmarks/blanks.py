"""Same blanks before and after a change: develop every real mesh of ../shared, save or compare.

    python benchmarks/blanks.py save  OUT.npz [--repo CHECKOUT]   # the flat positions of every part
    python benchmarks/blanks.py check OUT.npz [--rtol 1e-9] [--max-seconds S]
                                                                # this checkout against a saved run

``--repo`` runs another checkout's rreo_core (e.g. a ``git worktree`` of the commit before a
refactoring), so both runs use the same script.  Meshes are developed with the defaults and
``force=True`` (a blank that fails its certificate is still compared).  Relative difference: the
largest change of a flat position divided by the part's size.  ``--max-seconds`` leaves out the
meshes whose development took longer than S in the saved run (a quick check; three of the real
meshes take minutes each).  ``--data`` points at the real files when ``../shared`` is not beside the
checkout.
"""

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.normpath(os.path.join(HERE, "..", "..", "shared", "data", "real"))
MESH_EXT = (".obj", ".off", ".stl", ".inp", ".nas", ".bdf", ".k")
CAD_EXT = (".stp", ".step", ".igs", ".brep")


def _develop_all(repo, data, skip=()):
    sys.path.insert(0, repo)
    import rreo_core  # noqa: F401
    try:
        from rreo_core.formats.meshfiles import read_mesh
    except ImportError:
        from rreo_core.meshfiles import read_mesh
    from rreo_core.blank import develop

    out = {}
    for name in sorted(os.listdir(data)):
        path = os.path.join(data, name)
        if not name.lower().endswith(MESH_EXT) or name in skip:
            continue
        t = time.perf_counter()
        try:
            blank = develop([read_mesh(path)], force=True)
        except Exception as exc:  # a refused mesh is part of the behaviour to keep
            out[name + "/error"] = np.array(type(exc).__name__ + ": " + str(exc))
            print(f"{name}: {type(exc).__name__}", file=sys.stderr)
            out[name + "/seconds"] = np.array(time.perf_counter() - t)
            continue
        for k, p in enumerate(blank.parts):
            out[f"{name}/{k}"] = p.uv
        out[name + "/seconds"] = np.array(time.perf_counter() - t)
        print(f"{name}: {len(blank.parts)} parts, {time.perf_counter() - t:.1f} s", file=sys.stderr)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=("save", "check"))
    ap.add_argument("npz")
    ap.add_argument("--repo", default=os.path.join(HERE, ".."))
    ap.add_argument("--rtol", type=float, default=1e-9)
    ap.add_argument("--max-seconds", type=float, default=np.inf)
    ap.add_argument("--data", default=DATA)
    a = ap.parse_args()
    if not os.path.isdir(a.data):
        sys.exit(f"skipped: {a.data} is absent (give --data)")
    ref = {}
    skip = ()
    if a.what == "check":
        ref = dict(np.load(a.npz))
        skip = {k.rsplit("/", 1)[0] for k, v in ref.items() if k.endswith("/seconds") and float(v) > a.max_seconds}
        ref = {k: v for k, v in ref.items() if k.split("/")[0] not in skip}
        for name in sorted(skip):
            print(f"{name}: left out (took over {a.max_seconds:g} s in the saved run)")
    got = _develop_all(os.path.abspath(a.repo), a.data, skip)
    if a.what == "save":
        np.savez_compressed(a.npz, **got)
        return
    ref = {k: v for k, v in ref.items() if not k.endswith("/seconds")}
    got = {k: v for k, v in got.items() if not k.endswith("/seconds")}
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
        size = float(np.nanmax(np.nanmax(r, axis=0) - np.nanmin(r, axis=0))) if np.isfinite(r).any() else 1.0
        d = np.inf
        if r.shape == g.shape and np.array_equal(np.isnan(r), np.isnan(g)):  # unused vertices stay NaN
            fin = np.isfinite(r)
            d = float(np.abs(r[fin] - g[fin]).max(initial=0.0)) / size
        print(f"{key}: max relative change {d:.2e}")
        bad += not (d <= a.rtol)
    print(f"{bad} of {len(set(ref) | set(got))} differ beyond {a.rtol:g}")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
