"""Scale benchmark (issue 17): this solver against a converged libigl ARAP, as ratios, per install.

    python benchmarks/scale.py                               # 1e4, 1e5, 2.5e5; generated + real meshes
    python benchmarks/scale.py --sizes 1e4,1e5 --repeat 3 --install plain=/tmp/plainvenv/bin/python
    python benchmarks/scale.py --quick                       # 1e4 only, one round

Every (mesh, method) run is a fresh subprocess, interleaved by rounds (one round = every
method once on that mesh; every other round in the reverse order, ABBA), so a busy machine
slows both sides of a ratio alike; the ratios are per round, reported as the median and
the min-max spread over the rounds.  ``--compare-steps`` adds every install twice more, with
the step solved by a factorisation of K where the install would use conjugate gradients
(``NAME/direct``) and by conjugate gradients on every size (``NAME/cg``), and a table of how
far each variant's blank is from its install's own (largest vertex distance after the best
rigid alignment, in part sizes).  ``--nu`` sets Poisson's ratio of every rreo run.

Methods:

- **rreo** under each install given by ``--install NAME=PYTHON`` (default: this interpreter
  as "full"; a fresh venv from the checkout, ``python -m venv /tmp/plainvenv &&
  /tmp/plainvenv/bin/pip install .``, is the plain install a user gets, SuperLU; add
  ``.[fast]`` for cvxopt's CHOLMOD).  Wall time = ``flatten`` (initial map + iterations to
  convergence).  The same child then times the **floor**: one factorisation of the K the
  run factorised first (same backend, same order) plus as many solves as the run made.
- **ARAP**: libigl's ARAP (free boundary) from libigl's LSCM, run to convergence: chunks of
  ARAP_CHUNK iterations until the largest vertex move over a chunk is below
  ARAP_MOVE_TOL * sqrt(area), at most ARAP_MAX_ITER iterations; on the triangulated mesh
  when the mesh has quads.  Always under this interpreter (it needs libigl).

Meshes, each built once in the parent (CAD faces need cadquery/OCP and gmsh) and passed to
the children as .npz: the project's own gnomonic spherical cap (``cap``), an independent
o-grid cap (``ogrid``: a square core and graded rings mapped onto a sphere, R 150 mm, 38
degrees), each all-triangle and mixed; real faces of ../shared tessellated by OCC and by
gmsh, and FE decks; and of every mesh a randomly renumbered copy (``+renum``: vertices and
elements shuffled).  D_area and flips of every method are measured on the same
(triangulated) mesh.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import benchlib as B

#: Spherical cap of the project's own generator: radius and half-width of its gnomonic grid.
CAP_RADIUS = 100.0
CAP_HALF_ANGLE_DEG = 30.0
#: Saddle as in tests/surfaces.py.
SADDLE_SIZE = 100.0
SADDLE_K = 0.004
#: Independent o-grid cap: radius, half-angle, core half-width (of the unit disk) and the
#: growth of the ring widths from the core outwards.
OGRID_RADIUS = 150.0
OGRID_HALF_ANGLE_DEG = 38.0
OGRID_CORE = 0.5
OGRID_GRADING = 1.03
#: Converged ARAP: iterations per chunk, the largest vertex move per chunk that ends it (in
#: part sizes sqrt(area)), and the cap.
ARAP_CHUNK = 10
ARAP_MOVE_TOL = 1e-9
ARAP_MAX_ITER = 100
#: Timeout of one child run, seconds.
CHILD_TIMEOUT_S = 3600
#: Real meshes: name -> (file in ../shared/data/real, faces, mesher options or None for a mesh file).
REAL_MESHES = {
    "machina-occ": ("machina-labs__application_engineer_hw_2.stp", [1], {}),
    "machina-gmsh": ("machina-labs__application_engineer_hw_2.stp", [1], dict(size=4.0)),
    "pro20359-occ": ("occt-testdata__PRO20359-L12.igs", None, dict(linear_deflection=0.02)),
    "nose-f1-gmsh": ("ansys-example-data__race_car_nose.stp", [1], dict(size=4.0)),
    "nose-f9-occ": ("ansys-example-data__race_car_nose.stp", [9], {}),
    "nose-f9-gmsh": ("ansys-example-data__race_car_nose.stp", [9], dict(size=3.0)),
    "deck-inp": ("ansys-example-data__class40_deck_DECK.inp", None, None),
    "roof-nas": ("cosmic-nastran__t01331a_scordelis_lo_roof.nas", None, None),
    "face-obj": ("libigl__face.obj", None, None),
}


def grid_side(n_elements: int, kind: str) -> int:
    """Quads per side so the grid has about ``n_elements`` elements of ``kind``."""
    per_quad = 2.0 if kind == "tri" else 1.5  # mixed: half of the quads split in two
    return max(2, int(round(np.sqrt(n_elements / per_quad))))


def ogrid_disk(m: int, k: int, core: float = OGRID_CORE, grading: float = OGRID_GRADING):
    """An o-grid quad mesh of the unit disk: an (m x m) square core of half-width ``core`` and
    ``k`` rings of 4m quads out to the circle, ring widths growing by ``grading``.

    Returns (points (n, 2), quads (q, 4)), counter-clockwise; the core's boundary nodes are the
    first ring's inner nodes, so the mesh is conforming without a weld.
    """
    c = np.linspace(-core, core, m + 1)
    X, Y = np.meshgrid(c, c)
    pts = np.stack([X.ravel(), Y.ravel()], 1)
    ids = np.arange((m + 1) ** 2).reshape(m + 1, m + 1)
    q_core = np.stack([ids[:-1, :-1], ids[:-1, 1:], ids[1:, 1:], ids[1:, :-1]], -1).reshape(-1, 4)
    ring0 = np.concatenate([ids[0, :-1], ids[:-1, -1], ids[-1, :0:-1], ids[:0:-1, 0]])  # CCW, 4m nodes
    s = pts[ring0] / core  # on the square of half-width 1
    w = (grading ** np.arange(k + 1) - 1) / (grading ** k - 1) if grading != 1 else np.arange(k + 1) / k
    inner, outer = core * s, s / np.linalg.norm(s, axis=1, keepdims=True)
    rings = (1 - w[1:, None, None]) * inner[None] + w[1:, None, None] * outer[None]  # (k, 4m, 2)
    loops = np.vstack([ring0[None], len(pts) + np.arange(k * len(ring0)).reshape(k, -1)])
    nxt = np.roll(loops, -1, axis=1)
    q_ring = np.stack([loops[:-1], loops[1:], nxt[1:], nxt[:-1]], -1).reshape(-1, 4)
    return np.vstack([pts, rings.reshape(-1, 2)]), np.vstack([q_core, q_ring])


def ogrid_cap(n_elements: int, kind: str):
    """The o-grid disk mapped onto a sphere (polar angle proportional to the disk radius)."""
    import surfaces

    nq = n_elements / (2.0 if kind == "tri" else 1.5)
    m = max(2, int(round(np.sqrt(nq / 5))))  # core m^2 + rings 4 m k with k ~ m quads
    k = max(2, int(round((nq - m * m) / (4 * m))))
    p, Q = ogrid_disk(m, k)
    phi = np.radians(OGRID_HALF_ANGLE_DEG) * np.linalg.norm(p, axis=1)
    al = np.arctan2(p[:, 1], p[:, 0])
    V = OGRID_RADIUS * np.stack([np.sin(phi) * np.cos(al), np.sin(phi) * np.sin(al), np.cos(phi)], 1)
    return surfaces.as_kind(V, Q, kind)


def make_mesh(surface: str, kind: str, n_elements: int):
    """Generated ``cap``, ``saddle`` or ``ogrid`` with about ``n_elements`` elements, ``kind`` "tri" or "mixed"."""
    import surfaces

    if surface == "ogrid":
        return ogrid_cap(n_elements, kind)
    n = grid_side(n_elements, kind)
    if surface == "saddle":
        return surfaces.saddle(kind, size=SADDLE_SIZE, k=SADDLE_K, n=n)
    a = np.tan(np.radians(CAP_HALF_ANGLE_DEG))
    x = np.linspace(-a, a, n + 1)
    X, Y = np.meshgrid(x, x)
    d = np.stack([X.ravel(), Y.ravel(), np.ones(X.size)], axis=1)
    V = CAP_RADIUS * d / np.linalg.norm(d, axis=1, keepdims=True)
    return surfaces.as_kind(V, surfaces.grid_quads(n, n), kind)


def renumbered(mesh, seed: int = 1):
    """The same mesh with its vertices and elements in a random order."""
    from rreo_core import SurfaceMesh

    rng = np.random.default_rng(seed)
    perm = rng.permutation(mesh.n_vertices)  # new id -> old id
    inv = np.argsort(perm)
    kw = {}
    if len(mesh.triangles):
        kw["triangles"] = inv[mesh.triangles][rng.permutation(len(mesh.triangles))]
    if len(mesh.quads):
        kw["quads"] = inv[mesh.quads][rng.permutation(len(mesh.quads))]
    return SurfaceMesh(mesh.vertices[perm], **kw)


def real_mesh(name: str, data_dir):
    """A real mesh of ../shared: a CAD face tessellated (OCC, or gmsh when a size is given) or a mesh file."""
    fname, faces, opts = REAL_MESHES[name]
    path = os.path.join(data_dir, fname)
    if opts is None:
        from rreo_core.formats.meshfiles import read_mesh

        mesh = read_mesh(path)
    else:
        from rreo_core.cad import load_meshes

        meshes, _ = load_meshes(path, faces=faces, **opts)
        mesh = max(meshes, key=lambda m: m.n_elements)
    parts = mesh.split_components()
    if len(parts) > 1:  # the largest patch: one blank per row
        mesh = max((sub for sub, _ in parts), key=lambda m: m.n_elements)
    return mesh


def save_mesh(mesh, path):
    np.savez(path, v=mesh.vertices, t=mesh.triangles, q=mesh.quads)


def load_mesh(path):
    from rreo_core import SurfaceMesh

    d = np.load(path)
    return SurfaceMesh(d["v"], triangles=d["t"] if len(d["t"]) else None, quads=d["q"] if len(d["q"]) else None)


# --- children ----------------------------------------------------------------------------------


def converged_arap(mesh):
    """libigl ARAP from libigl's LSCM, in chunks of ARAP_CHUNK iterations until converged.

    Returns (uv, iterations)."""
    import igl  # type: ignore
    import peers

    m = mesh.triangulated() if len(mesh.quads) else mesh
    V = np.ascontiguousarray(m.vertices, dtype=np.float64)
    F = np.ascontiguousarray(m.triangles, dtype=np.int64)
    uv = np.ascontiguousarray(peers.igl_lscm(m), dtype=np.float64)
    data = igl.ARAPData()
    data.max_iter = ARAP_CHUNK
    b = np.zeros(1, dtype=np.int32)  # one pin: the translation (the energy is rotation invariant)
    igl.arap_precomputation(V, F, 2, b, data)
    limit = ARAP_MOVE_TOL * np.sqrt(m.area())
    it = 0
    while it < ARAP_MAX_ITER:  # over chunks of iterations
        new = np.asarray(igl.arap_solve(np.ascontiguousarray(uv[b]), data, uv))
        it += ARAP_CHUNK
        move = float(np.sqrt(np.einsum("ij,ij->i", new - uv, new - uv)).max())
        uv = np.ascontiguousarray(new)
        if move < limit:
            break
    return uv, it


def _rreo_with_floor(mesh, step=None, nu=0.3):
    """One flatten, timed, then the floor: one factorisation of its first K and as many solves.

    ``step``: ``"direct"`` solves the step by a factorisation of K also where the install
    would use conjugate gradients (``solver.PCG_MIN_VERTICES``), ``"cg"`` uses conjugate
    gradients on every mesh in nested-dissection order (SuperLU only); None: the install's
    own choice."""
    from rreo_core import flatten, solver
    from rreo_core.numerics import linalg

    if step == "direct":
        solver.PCG_MIN_VERTICES = 10 ** 12
    elif step == "cg":
        solver.PCG_MIN_VERTICES = 0
    first = {}
    real, real_factor = linalg.factorize_spd, solver._Solver.factor
    pcg_step = getattr(solver, "_PCGStep", None)
    real_pcg_init = pcg_step.__init__ if pcg_step else None

    def keep_first(A, ordering="amd"):
        f = real(A, ordering)
        if first.get("in_factor") and "A" not in first:  # K, not the LSCM system of the start
            first.update(A=A, ordering=ordering)
        return f

    def factor(self, *a, **kw):
        first["in_factor"] = True
        try:
            return real_factor(self, *a, **kw)
        finally:
            first["in_factor"] = False

    def pcg_init(self, K, *a, **kw):  # the floor is K's factorisation, not that of its scalar part
        first.setdefault("A", K)
        first.setdefault("ordering", "natural")
        return real_pcg_init(self, K, *a, **kw)

    linalg.factorize_spd, solver._Solver.factor = keep_first, factor
    if pcg_step:
        pcg_step.__init__ = pcg_init
    try:
        t = time.perf_counter()
        r = flatten(mesh, nu=nu)
        dt = time.perf_counter() - t
    finally:
        linalg.factorize_spd, solver._Solver.factor = real, real_factor
        if pcg_step:
            pcg_step.__init__ = real_pcg_init
    floor = floor_cpu = None
    if "A" in first:
        b = np.random.default_rng(0).normal(size=first["A"].shape[0])
        t, c = time.perf_counter(), time.process_time()
        solve = real(first["A"], first["ordering"])
        for _ in range(r.iterations):  # as many solves as the run made
            linalg.solve_with(solve, b)
        floor, floor_cpu = time.perf_counter() - t, time.process_time() - c
    info = dict(iterations=int(r.iterations), factorizations=int(r.factorizations), converged=bool(r.converged),
                stop_reason=r.stop_reason, init=r.options.get("init"), backend=linalg.backend_name(), floor_s=floor,
                cg_iterations=(r.options.get("pcg") or {}).get("iterations", 0),
                floor_cpu_s=floor_cpu,
                timings={k: float(v) for k, v in r.timings.items()})
    return r.uv, dt, info


def child(spec: dict) -> dict:
    """One method on one mesh (.npz), in this fresh process."""
    mesh = load_mesh(spec["mesh"])
    c = time.process_time()
    if spec["method"] == "rreo":
        uv, dt, info = _rreo_with_floor(mesh, step=spec.get("step"), nu=spec.get("nu", 0.3))
        cpu = time.process_time() - c - (info["floor_cpu_s"] or 0.0)
        if spec.get("uv_out"):
            np.save(spec["uv_out"], uv)
    else:
        t = time.perf_counter()
        uv, it = converged_arap(mesh)
        dt = time.perf_counter() - t
        cpu = time.process_time() - c
        info = dict(iterations=it)
    met = B.measure(mesh, uv)
    return dict(time_s=dt, cpu_s=cpu, info=info, d_area=float(met["d_area"]), flipped=int(met["flipped"]),
                elements=mesh.n_elements, n_quad=len(mesh.quads))


def run_child(python: str, spec: dict) -> dict:
    cmd = [python, os.path.abspath(__file__), "--child", json.dumps(spec)]
    env = dict(os.environ)
    if spec.get("isolated"):  # the install's own rreo_core, not a checkout on PYTHONPATH
        env.pop("PYTHONPATH", None)
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=CHILD_TIMEOUT_S, env=env)
    except subprocess.TimeoutExpired:
        return dict(error=f"timeout after {CHILD_TIMEOUT_S} s")
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if p.returncode != 0 or not lines:
        tail = (p.stderr.strip().splitlines() or ["?"])[-1]
        return dict(error=f"exit {p.returncode}: {tail[:160]}")
    return json.loads(lines[-1])


# --- report ------------------------------------------------------------------------------------


def _spread(values, fmt="{:.1f}"):
    if not values:
        return "-"
    med = statistics.median(values)
    if len(values) == 1:
        return fmt.format(med) + " (1 round)"
    return f"{fmt.format(med)} ({fmt.format(min(values))}-{fmt.format(max(values))})"


def report(rows: list, installs: list, args) -> str:
    table = []
    for row in rows:
        arap = [r for r in row["runs"]["arap"] if "error" not in r]
        a_it = arap[0]["info"]["iterations"] if arap else "-"
        for name in installs:
            runs = row["runs"][name]
            ok = [r for r in runs if "error" not in r]
            if not ok:
                table.append([row["mesh"], row["elements"], name, "failed: " + runs[0].get("error", "?")]
                             + ["-"] * 9)
                continue
            info = ok[0]["info"]
            # per round: ARAP time / rreo time (the rounds interleave both sides)
            ratios = [a["time_s"] / r["time_s"] for a, r in zip(row["runs"]["arap"], runs)
                      if "error" not in a and "error" not in r]
            cpu_ratios = [a["cpu_s"] / r["cpu_s"] for a, r in zip(row["runs"]["arap"], runs)
                          if "error" not in a and "error" not in r]
            floor = [r["time_s"] / r["info"]["floor_s"] for r in ok if r["info"].get("floor_s")]
            # the best speed-up the run's direct method could reach: ARAP against the floor alone
            arap_floor = [a["cpu_s"] / r["info"]["floor_cpu_s"] for a, r in zip(row["runs"]["arap"], runs)
                          if "error" not in a and "error" not in r and r["info"].get("floor_cpu_s")]
            cg = f", {info['cg_iterations']} CG" if info.get("cg_iterations") else ""
            it = f"{info['iterations']} ({info['factorizations']} fact.{cg})" + ("" if info["converged"] else f" {info['stop_reason']}")
            d_ratio = f"{ok[0]['d_area'] / arap[0]['d_area']:.3f}" if arap and arap[0]["d_area"] > 0 else "-"
            flips = f"{ok[0]['flipped']} / {arap[0]['flipped'] if arap else '-'}"
            table.append([row["mesh"], row["elements"], f"{name} ({info['backend']})", it, str(a_it),
                          _spread(ratios) + "x", _spread(cpu_ratios) + "x", d_ratio, flips, _spread(floor, "{:.2f}") + "x",
                          _spread(arap_floor) + "x", info["init"]])
    head = ["mesh", "elements", "install (backend)", "rreo iterations", "ARAP iterations",
            "speed-up vs converged ARAP, wall (median, min-max)", "same, process CPU time", "D_area / ARAP", "flips rreo / ARAP",
            "rreo / floor", "ARAP / floor, CPU", "init"]
    txt = [f"{args.repeat} round(s) per mesh, rreo at nu {args.nu:g}, each method in a fresh subprocess, "
           f"interleaved; ratios per round "
           f"(median, min-max). ARAP: libigl, LSCM start, chunks of {ARAP_CHUNK} iterations until the largest "
           f"vertex move < {ARAP_MOVE_TOL:g} sqrt(area), at most {ARAP_MAX_ITER}. Floor: one factorisation of the "
           f"run's K + as many solves as it made, same child ('ARAP / floor': the speed-up a run that "
           f"took only its floor would have). Targets: >= 2x at 1e4, >= 3x at 1e5 and 2.5e5, "
           f"D_area <= 0.6x ARAP, no flips, rreo / floor <= 2. Process CPU time (all threads) is the "
           f"steadier measure on a shared machine; wall time is what a user waits.\n",
           B.md_table(head, table)]
    return "\n".join(txt)


def blank_differences(rows, variants) -> str:
    """Markdown: per mesh, how far each variant's blank (first round) is from its install's own."""
    import surfaces

    table = []
    for row in rows:
        for name, _, step in variants:
            base = name.split("/")[0]
            if step is None or not row["uv"].get(name) or not row["uv"].get(base):
                continue
            a, b = np.load(row["uv"][name]), np.load(row["uv"][base])
            err, _ = surfaces.procrustes_error(a, b)
            size = float(np.sqrt(load_mesh(row["path"]).area()))
            table.append([row["mesh"], name, f"{err / size:.1e}"])
    if not table:
        return ""
    return "\n" + B.md_table(["mesh", "variant", "blank difference to the install's own, / part size"], table)


def build_meshes(args, tmp):
    """(label, elements text, npz path) of every mesh of the run, built in this process."""
    out = []

    def add(label, mesh):
        for lab, m in ((label, mesh), (label + " +renum", renumbered(mesh))) if args.renumbered else ((label, mesh),):
            path = os.path.join(tmp, f"m{len(out)}.npz")
            save_mesh(m, path)
            el = f"{m.n_elements}" if not len(m.quads) else f"{m.n_elements} ({len(m.quads)} quad)"
            out.append((lab, el, path))

    for n in parse_sizes(args.sizes):
        for surface in args.surfaces.split(","):
            for kind in args.kinds.split(","):
                add(f"{surface} {kind} ~{n:.2g}", make_mesh(surface, kind, n))
    for name in [s for s in args.real.split(",") if s]:
        try:
            add(name, real_mesh(name, args.data))
        except Exception as exc:  # a missing file or CAD package must not stop the benchmark
            B.log(f"{name}: not built ({type(exc).__name__}: {exc})")
    return out


def parse_sizes(text: str):
    return [int(float(s)) for s in text.split(",") if s.strip()]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--child", help=argparse.SUPPRESS)
    p.add_argument("--sizes", default="1e4,1e5,2.5e5", help="element counts of the generated meshes")
    p.add_argument("--repeat", type=int, default=3, help="rounds per mesh (default 3)")
    p.add_argument("--surfaces", default="cap,ogrid", help="generated surfaces: cap, ogrid, saddle")
    p.add_argument("--kinds", default="tri,mixed")
    p.add_argument("--real", default=",".join(REAL_MESHES), help="real meshes: " + ", ".join(REAL_MESHES))
    p.add_argument("--data", default=str(B.REAL) if B.REAL.exists() else "/work/shared/data/real",
                   help="folder of the real test files")
    p.add_argument("--no-renumbered", dest="renumbered", action="store_false", help="skip the renumbered copies")
    p.add_argument("--install", action="append", default=[], metavar="NAME=PYTHON",
                   help="an install to run rreo under (repeatable); default: full=this interpreter")
    p.add_argument("--compare-steps", action="store_true",
                   help="also run every install with the step solved by a factorisation of K (NAME/direct) "
                        "and by conjugate gradients on every size (NAME/cg)")
    p.add_argument("--nu", type=float, default=0.3, help="Poisson's ratio of the rreo runs (default 0.3)")
    p.add_argument("--quick", action="store_true", help="--sizes 1e4 --repeat 1 --real '' --no-renumbered")
    p.add_argument("--json-out", metavar="FILE", help="also write the raw results as JSON")
    p.add_argument("--md-out", metavar="FILE", help="also write the table after every mesh")
    a = p.parse_args(argv)
    if a.child:
        print(json.dumps(child(json.loads(a.child))))
        return 0
    if a.quick:
        a.sizes, a.repeat, a.real, a.renumbered = "1e4", 1, "", False
    installs = [tuple(s.split("=", 1)) for s in a.install] or [("full", sys.executable)]
    variants = [(name, py, None) for name, py in installs]
    if a.compare_steps:
        variants += [(f"{name}/{step}", py, step) for name, py in installs for step in ("direct", "cg")]
    t0 = time.perf_counter()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        meshes = build_meshes(a, tmp)
        for label, el, path in meshes:
            row = dict(mesh=label, elements=el, path=path, uv={},
                       runs={name: [] for name, _, _ in variants} | {"arap": []})
            for rnd in range(a.repeat):
                # ABBA: every other round runs the methods in the reverse order, so a load that
                # rises or falls during a round does not favour one side
                order = [("rreo", v) for v in variants] + [("arap", None)]
                for method, v in (order if rnd % 2 == 0 else order[::-1]):
                    if method == "arap":
                        r = run_child(sys.executable, dict(mesh=path, method="arap"))
                        row["runs"]["arap"].append(r)
                        B.log(f"{label} round {rnd + 1} ARAP: {r.get('error') or B.fmt_time(r['time_s'])}")
                        continue
                    name, py, step = v
                    uv_out = os.path.join(tmp, f"uv{len(rows)}_{len(row['uv'])}.npy") if rnd == 0 else None
                    r = run_child(py, dict(mesh=path, method="rreo", isolated=py != sys.executable, step=step,
                                           nu=a.nu, uv_out=uv_out))
                    if uv_out and "error" not in r:
                        row["uv"][name] = uv_out
                    row["runs"][name].append(r)
                    B.log(f"{label} round {rnd + 1} rreo {name}: {r.get('error') or B.fmt_time(r['time_s'])}")
            rows.append(row)
            if a.md_out:  # the table so far: a long run shows its rows as they come
                with open(a.md_out, "w") as fh:
                    fh.write(report(rows, [n for n, _, _ in variants], a) + "\n")
        diffs = blank_differences(rows, variants)  # while the blanks' files exist
    if a.json_out:
        with open(a.json_out, "w") as fh:
            json.dump(rows, fh, indent=1)
    print(report(rows, [n for n, _, _ in variants], a))
    print(diffs)
    B.log(f"scale.py took {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
