"""A hostile user's trial of the real ``rreo`` command line (issue 18, second round).

Every case makes its files in a fresh folder, runs ``python -m rreo_core.cli`` in a subprocess
(the real exit status, the real signal handling) and judges the outcome: the exit status must be
one of those the case allows, stderr must be at most one line per message without a traceback,
the case's own check must hold (words of the message, files written or not), and no temporary
file may be left.  Prints a Markdown table: case, exit status, first line of stderr, verdict.

Run: ``PYTHONPATH=. python benchmarks/hostile.py [-k WORD] [--real DIR]``.  Cases that need the
real data (``../shared/data/real``) or CadQuery say so in the table when those are absent.
"""

from __future__ import annotations

import argparse
import gzip
import os
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT / ".." / "shared" / "data" / "real"
PANEL = ROOT / "rreo_core" / "samples" / "formed_panel.obj"
MACHINA = "machina-labs__application_engineer_hw_2.stp"
IGES = "occt-testdata__PRO20359-L12.igs"
ROOF = "cosmic-nastran__t01331a_scordelis_lo_roof.nas"
FACE2 = "occt__face2.brep"
TIMEOUT_S = 300

SQUARE = "v 0 0 0\nv 10 0 0\nv 10 10 0\nv 0 10 0\nf 1 2 3 4\n"


def BIG_SADDLE():  # noqa: N802 - a fixture: a saddle of 200 x 200 quads, seconds of solving
    return grid_obj(200, lambda x, y: 0.002 * (x - 100) * (y - 100), size=200.0)


def grid_obj(n=8, z=lambda x, y: 0.0 * x, size=40.0):
    """OBJ text of an n x n quad grid z = f(x, y)."""
    import numpy as np

    x, y = np.meshgrid(np.linspace(0, size, n + 1), np.linspace(0, size, n + 1))
    zz = z(x, y)
    lines = [f"v {a!r} {b!r} {c!r}" for a, b, c in zip(x.ravel().tolist(), y.ravel().tolist(), zz.ravel().tolist())]
    ids = np.arange((n + 1) ** 2).reshape(n + 1, n + 1) + 1
    for i in range(n):  # text of a small fixture
        for j in range(n):
            lines.append(f"f {ids[i, j]} {ids[i, j + 1]} {ids[i + 1, j + 1]} {ids[i + 1, j]}")
    return "\n".join(lines) + "\n"


def damaged(name, how):
    """Bytes of a real file with 4 KB of NULs in its middle, or 40 shuffled lines, or cut at 60 %."""
    import numpy as np

    data = (REAL / name).read_bytes()
    if how == "nul":
        mid = len(data) // 2
        return data[:mid] + b"\0" * 4096 + data[mid + 4096:]
    if how == "cut":
        return data[: int(len(data) * 0.6)] + b"\nEND-ISO-10303-21;\n"
    lines = data.split(b"\n")
    rng = np.random.default_rng(1)
    mid = len(lines) // 2
    for i in range(mid, mid + 40):
        lines[i] = bytes(rng.permutation(np.frombuffer(lines[i], dtype=np.uint8)))
    return b"\n".join(lines)


def tee_step(path):
    """Three planar faces sewn along one edge (a rib standing on a plate)."""
    import cadquery as cq
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Sewing

    quads = [[(0, 0, 0), (20, 0, 0), (20, 20, 0), (0, 20, 0)], [(0, 0, 0), (-20, 0, 0), (-20, 20, 0), (0, 20, 0)],
             [(0, 0, 0), (0, 20, 0), (0, 20, 15), (0, 0, 15)]]
    sew = BRepBuilderAPI_Sewing(1e-6, True, True, True, True)
    for q in quads:
        sew.Add(cq.Face.makeFromWires(cq.Wire.makePolygon(q, close=True)).wrapped)
    sew.Perform()
    cq.exporters.export(cq.Shape.cast(sew.SewedShape()), str(path))


class Case:
    """One hostile case: ``setup(folder) -> argv`` (after ``rreo``), allowed exit codes, a check."""

    def __init__(self, name, setup, codes, words=(), check=None, needs=(), env=None, send=None, stdin=None):
        self.name, self.setup, self.codes, self.words = name, setup, set(codes), words
        self.check, self.needs, self.env, self.send, self.stdin = check, needs, env or {}, send, stdin


def put(folder, name, data):
    p = Path(folder) / name
    p.write_bytes(data.encode() if isinstance(data, str) else data)
    return str(p)


def real(folder, name, as_name=None, data=None):
    return put(folder, as_name or name, data if data is not None else (REAL / name).read_bytes())


def out(folder, *names):
    """-o / --json arguments into ``folder``."""
    args = ["-o", str(Path(folder) / (names[0] if names else "b.dxf"))]
    if len(names) > 1:
        args += ["--json", str(Path(folder) / names[1])]
    return args


def wrote(*names):
    return lambda folder, stderr, stdout: all((Path(folder) / n).is_file() for n in names)


def wrote_nothing(folder, stderr, stdout):
    return not any(p.suffix in (".dxf", ".json", ".svg", ".png") for p in Path(folder).iterdir())


def json_warns(word):
    def check(folder, stderr, stdout):
        import json

        m = json.loads((Path(folder) / "m.json").read_text())
        return any(word in w for w in m["warnings"])

    return check


def cases():
    flat = ["flatten"]
    c = [
        # --- damaged and misnamed CAD files
        Case("STEP with 4 KB of NULs in its middle", lambda d: flat + [real(d, MACHINA, "p.stp", damaged(MACHINA, "nul"))]
             + out(d), [2], ["damaged", "renumbered"], wrote_nothing, needs=("real", "cad")),
        Case("STEP with a garbled entity range", lambda d: flat + [real(d, MACHINA, "p.stp", damaged(MACHINA, "garble"))]
             + out(d), [2], ["damaged", "read error"], wrote_nothing, needs=("real", "cad")),
        Case("STEP cut at 60 % with a forged end marker", lambda d: flat + [real(d, MACHINA, "p.stp", damaged(MACHINA, "cut"))]
             + out(d), [2], ["damaged"], wrote_nothing, needs=("real", "cad")),
        Case("IGES with 4 KB of NULs", lambda d: flat + [real(d, IGES, "p.igs", damaged(IGES, "nul"))] + out(d), [2],
             ["damaged"], wrote_nothing, needs=("real", "cad")),
        Case("IGES data under a .step name", lambda d: flat + [real(d, IGES, "face.step")] + out(d, "b.dxf"), [0],
             check=wrote("b.dxf"), needs=("real", "cad")),
        Case("OBJ mesh under a .step name", lambda d: flat + [put(d, "m.step", grid_obj())] + out(d), [2],
             ["Wavefront OBJ mesh", ".obj"], wrote_nothing, needs=("cad",)),
        Case("STEP under a .obj name", lambda d: flat + [real(d, MACHINA, "part.obj")] + out(d), [2],
             ["STEP", ".step"], wrote_nothing, needs=("real",)),
        Case("zip archive named .step", lambda d: flat + [put(d, "p.step", b"PK\x03\x04" + b"\0" * 200)] + out(d), [2],
             ["p.step"], wrote_nothing, needs=("cad",)),
        Case("three faces on one edge (a rib on a plate)", lambda d: (tee_step(Path(d) / "tee.step"), flat + [str(Path(d) / "tee.step")] + out(d))[1],
             [2], ["Face1, Face2, Face3", "Edge", "mm"], wrote_nothing, needs=("cad",)),
        # --- face selections
        Case("--faces 1-2000000000", lambda d: flat + [str(REAL / MACHINA), "--faces", "1-2000000000"] + out(d), [2],
             ["face 2000000000 does not exist", "largest face number is 16"], wrote_nothing, needs=("real", "cad")),
        Case("--faces 0", lambda d: flat + [str(REAL / FACE2), "--faces", "0"] + out(d), [2], ["face 0"], wrote_nothing,
             needs=("real", "cad")),
        Case("--faces -3", lambda d: flat + [str(REAL / FACE2), "--faces=-3"] + out(d), [2], ["face"], wrote_nothing,
             needs=("real", "cad")),
        Case("--faces 1.5", lambda d: flat + [str(REAL / FACE2), "--faces", "1.5"] + out(d), [2], ["1.5"], wrote_nothing,
             needs=("real", "cad")),
        Case("--faces ''", lambda d: flat + [str(REAL / FACE2), "--faces", ""] + out(d), [2], ["empty face selection"],
             wrote_nothing, needs=("real", "cad")),
        Case("--faces 'Face1,,face1'", lambda d: flat + [str(REAL / FACE2), "--faces", "Face1,,face1"] + out(d, "b.dxf"),
             [0], check=wrote("b.dxf"), needs=("real", "cad")),
        # --- misnamed meshes
        Case("OBJ named .stl", lambda d: flat + [put(d, "m.stl", grid_obj())] + out(d, "b.dxf", "m.json"), [0],
             check=json_warns("holds a Wavefront OBJ file, not STL")),
        Case("binary STL named .obj", lambda d: flat + [_binary_stl(d, "m.obj")] + out(d, "b.dxf", "m.json"), [0],
             check=json_warns("holds a STL file")),
        Case("PLY named .off", lambda d: flat + [_ply(d, "m.off")] + out(d, "b.dxf", "m.json"), [0],
             check=json_warns("holds a PLY file")),
        Case("Nastran deck named .inp", lambda d: flat + [real(d, ROOF, "roof.inp")] + out(d, "b.dxf", "m.json"), [0],
             check=json_warns("Nastran"), needs=("real",)),
        Case("OBJ under an unknown extension .mesh", lambda d: flat + [put(d, "m.mesh", grid_obj())] + out(d, "b.dxf", "m.json"),
             [0], check=json_warns("unknown extension .mesh")),
        Case("gzip-compressed OBJ named .obj", lambda d: flat + [put(d, "m.obj", gzip.compress(grid_obj().encode()))]
             + out(d), [2], ["m.obj"], wrote_nothing),
        Case("UTF-16 OBJ", lambda d: flat + [put(d, "m.obj", grid_obj().encode("utf-16"))] + out(d), [2], ["m.obj"],
             wrote_nothing),
        Case("OBJ with a BOM and CRLF lines", lambda d: flat + [put(d, "m.obj", b"\xef\xbb\xbf" + grid_obj().replace("\n", "\r\n").encode())]
             + out(d, "b.dxf"), [0], check=wrote("b.dxf")),
        # --- values
        Case("coordinates near 1e300", lambda d: flat + [put(d, "m.obj", SQUARE.replace("10", "1e300"))] + out(d), [2],
             ["no part is that large"], wrote_nothing),
        Case("coordinates of 1e-300 mm", lambda d: flat + [put(d, "m.obj", SQUARE.replace("10", "1e-300"))] + out(d, "b.dxf", "m.json"),
             [0, 2, 3], ["m.obj"]),
        Case("a 10 mm part 1e11 mm from the origin", lambda d: flat + [put(d, "m.obj", _offset(SQUARE, 1e11))] + out(d, "b.dxf", "m.json"),
             [0, 2]),
        Case("face index 0 in an OBJ", lambda d: flat + [put(d, "m.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n")] + out(d),
             [2], ["m.obj line 4"], wrote_nothing),
        Case("binary STL header claiming 4294967295 triangles", lambda d: flat + [put(d, "m.stl", b"x" * 80 + struct.pack("<I", 2**32 - 1) + b"\0" * 100)]
             + out(d), [2], ["triangles"], wrote_nothing),
        Case("PLY header claiming 10^12 faces", lambda d: flat + [put(d, "m.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
             "property float y\nproperty float z\nelement face 1000000000000\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")]
             + out(d), [2], ["m.ply"], wrote_nothing),
        Case("OFF with negative counts", lambda d: flat + [put(d, "m.off", "OFF\n-3 -1 0\n0 0 0\n")] + out(d), [2], ["m.off"],
             wrote_nothing),
        Case("warped quads folded 30 degrees", lambda d: flat + [put(d, "m.obj", grid_obj(4, lambda x, y: 0.012 * (x - 20) * (y - 20)))]
             + out(d, "b.dxf", "m.json"), [0], check=json_warns("warped quad")),
        # --- options
        Case("--theta nan", lambda d: flat + [str(PANEL), "--theta", "nan"] + out(d), [2], ["theta"], wrote_nothing),
        Case("--nu 0.5 (incompressible in 3D, valid in plane stress)", lambda d: flat + [str(PANEL), "--nu", "0.5"]
             + out(d, "b.dxf"), [0], check=wrote("b.dxf")),
        Case("--max-iter 0 (the initial map only)", lambda d: flat + [str(PANEL), "--max-iter", "0"] + out(d), [3],
             ["did not converge", "raise max_iter"], wrote_nothing),
        Case("--max-iter 1e9 as text", lambda d: flat + [str(PANEL), "--max-iter", "1e9"] + out(d), [2], ["whole number"],
             wrote_nothing),
        Case("--tol -1", lambda d: flat + [str(PANEL), "--tol", "-1"] + out(d), [2], ["tol"], wrote_nothing),
        Case("--units parsec", lambda d: flat + [str(PANEL), "--units", "parsec"] + out(d), [2], ["parsec"], wrote_nothing),
        Case("--units-scale 1e400", lambda d: flat + [str(PANEL), "--units-scale", "1e400"] + out(d), [2], ["units"],
             wrote_nothing),
        Case("--report x.pdf", lambda d: flat + [str(PANEL), "--report", str(Path(d) / "x.pdf")] + out(d), [2], [".png"],
             wrote_nothing),
        Case("-o B.DXF (upper case)", lambda d: flat + [str(PANEL), "-o", str(Path(d) / "B.DXF")], [0], check=wrote("B.DXF")),
        # --- paths
        Case("output path of 5000 characters", lambda d: flat + [str(PANEL), "-o", d + "/" + "/".join(["d" * 200] * 25) + "/b.dxf"],
             [2], ["File name too long", "for a path"]),
        Case("input name of 300 characters", lambda d: flat + [d + "/" + "n" * 300 + ".obj"] + out(d), [2],
             ["File name too long"], wrote_nothing),
        Case("unicode names (umlaut, CJK, emoji)", lambda d: flat + [put(d, "Blech_\u00fc\u65e5\u672c\U0001f527.obj", grid_obj())]
             + out(d, "\u5c55\u958b_\u00e9.dxf"), [0], check=wrote("\u5c55\u958b_\u00e9.dxf")),
        Case("a newline in the input name", lambda d: flat + [put(d, "two\nlines.obj", grid_obj())] + out(d, "b.dxf"), [0],
             check=wrote("b.dxf")),
        Case("input name starting with '-'", lambda d: (put(d, "-x.obj", grid_obj()), flat + ["-x.obj", "-o", "b.dxf"])[1],
             [2], ["write it as ./-x.obj"], wrote_nothing),
        Case("input through ./-x.obj", lambda d: (put(d, "-x.obj", grid_obj()), flat + ["./-x.obj", "-o", "b.dxf"])[1], [0],
             check=wrote("b.dxf")),
        Case("a symlink loop as input", lambda d: (os.symlink("loop.obj", Path(d) / "loop.obj"), flat + [str(Path(d) / "loop.obj")] + out(d))[1],
             [2], ["loop.obj"], wrote_nothing),
        Case("a dangling symlink as input", lambda d: (os.symlink("gone.obj", Path(d) / "l.obj"), flat + [str(Path(d) / "l.obj")] + out(d))[1],
             [2], ["l.obj"], wrote_nothing),
        Case("a folder named x.obj", lambda d: (os.mkdir(Path(d) / "x.obj"), flat + [str(Path(d) / "x.obj")] + out(d))[1], [2],
             ["folder"], wrote_nothing),
        Case("/dev/zero as input", lambda d: flat + ["/dev/zero"] + out(d), [2], ["not a regular file"], wrote_nothing),
        Case("outputs that are one file through a hard link", lambda d: (put(d, "a.json", "{}"), os.link(Path(d) / "a.json", Path(d) / "b.json"),
             flat + [str(PANEL), "--json", str(Path(d) / "a.json"), "--report", str(Path(d) / "b.json")])[2], [2], ["same file"]),
        Case("--json /dev/full (no space left)", lambda d: flat + [str(PANEL), "--json", "/dev/full"] + out(d), [2],
             ["/dev/full"]),
        Case("--json /dev/stdout", lambda d: flat + [str(PANEL), "--json", "/dev/stdout", "--quiet"] + out(d, "b.dxf"), [0],
             check=lambda d, e, o: o.lstrip().startswith("{") and (Path(d) / "b.dxf").is_file()),
        Case("RREO_MAX_INPUT_MB=0.001", lambda d: flat + [str(PANEL)] + out(d), [2], ["RREO_MAX_INPUT_MB"], wrote_nothing,
             env={"RREO_MAX_INPUT_MB": "0.001"}),
        Case("RREO_MAX_INPUT_MB=lots", lambda d: flat + [str(PANEL)] + out(d), [2], ["RREO_MAX_INPUT_MB"], wrote_nothing,
             env={"RREO_MAX_INPUT_MB": "lots"}),
        # --- signals
        Case("SIGTERM while flattening", lambda d: flat + [put(d, "big.obj", BIG_SADDLE())] + out(d, "b.dxf", "m.json"),
             [128 + signal.SIGTERM], ["SIGTERM"], wrote_nothing, send=signal.SIGTERM),
        Case("SIGHUP while flattening", lambda d: flat + [put(d, "big.obj", BIG_SADDLE())] + out(d, "b.dxf", "m.json"),
             [128 + signal.SIGHUP], ["SIGHUP"], wrote_nothing, send=signal.SIGHUP),
        Case("SIGINT while flattening", lambda d: flat + [put(d, "big.obj", BIG_SADDLE())] + out(d, "b.dxf", "m.json"),
             [130], ["interrupted"], wrote_nothing, send=signal.SIGINT),
    ]
    return c


def _binary_stl(folder, name):
    import numpy as np

    from rreo_core.formats.meshfiles import write_mesh

    v = np.array([[0, 0, 0], [10, 0, 0], [10, 10, 1], [0, 10, 0]], dtype=float)
    p = Path(folder) / "tmp.stl"
    write_mesh(p, v, triangles=[[0, 1, 2], [0, 2, 3]])
    os.replace(p, Path(folder) / name)
    return str(Path(folder) / name)


def _ply(folder, name):
    import numpy as np

    from rreo_core.formats.meshfiles import write_mesh

    p = Path(folder) / "tmp.ply"
    write_mesh(p, np.array([[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0]], dtype=float), quads=[[0, 1, 2, 3]])
    os.replace(p, Path(folder) / name)
    return str(Path(folder) / name)


def _offset(obj, off):
    lines = []
    for ln in obj.splitlines():
        if ln.startswith("v "):
            x, y, z = map(float, ln.split()[1:])
            ln = f"v {x + off!r} {y + off!r} {z!r}"
        lines.append(ln)
    return "\n".join(lines) + "\n"


def _available(need):
    if need == "real":
        return REAL.is_dir()
    if need == "cad":
        try:
            import cadquery  # noqa: F401
        except ImportError:
            return False
        return True
    return True


def _wait_for_solver(pid, timeout=60.0):
    """Return once process ``pid`` has loaded CHOLMOD (it is solving: loaded lazily by the solver), or
    at the timeout: a signal sent while Python is still importing would test the default action, not rreo."""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < timeout:
        try:
            maps = Path(f"/proc/{pid}/maps").read_text()
        except OSError:
            return
        if "cholmod" in maps:
            time.sleep(1.0)
            return
        time.sleep(0.2)


def run_case(case):
    """(exit status, first stderr line, verdict, reason)."""
    missing = [n for n in case.needs if not _available(n)]
    if missing:
        return "-", "", "skipped", f"needs {', '.join(missing)}"
    with tempfile.TemporaryDirectory(prefix="hostile_") as d:
        argv = case.setup(d)
        env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""), **case.env)
        cmd = [sys.executable, "-m", "rreo_core.cli", *argv]
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd, cwd=d, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             errors="replace")
        if case.send is not None:
            _wait_for_solver(p.pid)
            p.send_signal(case.send)
        try:
            so, se = p.communicate(timeout=TIMEOUT_S)
        except subprocess.TimeoutExpired:
            p.kill()
            so, se = p.communicate()
            return "timeout", se.strip()[:200], "BROKE", f"no answer in {TIMEOUT_S} s"
        dt = time.perf_counter() - t0
        lines = [ln for ln in se.splitlines() if ln.strip()]
        first = lines[0] if lines else ""
        problems = []
        if p.returncode not in case.codes:
            problems.append(f"exit {p.returncode}, expected {sorted(case.codes)}")
        if "Traceback" in se or "internal error" in se:
            problems.append("traceback or internal error")
        if p.returncode not in (0, 3) and len([ln for ln in lines if ln.startswith("rreo:")]) != 1:
            problems.append(f"{len(lines)} lines on stderr")
        for w in case.words:
            if w.lower() not in se.lower():
                problems.append(f"{w!r} not said")
        if case.check is not None:
            try:
                ok = case.check(d, se, so)
            except Exception as exc:  # the check's own failure is a verdict, not a crash of the trial
                ok, problems = False, problems + [f"check failed: {type(exc).__name__}: {exc}"]
            if not ok:
                problems.append("outputs not as expected")
        left = [q.name for q in Path(d).rglob("*.part*")] if os.path.isdir(d) else []
        if left:
            problems.append(f"temporary files left: {left}")
        verdict = "held" if not problems else "BROKE"
        return p.returncode, first[:160], verdict, "; ".join(problems) or f"{dt:.1f} s"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-k", default="", help="run only the cases whose name contains this")
    args = ap.parse_args(argv)
    rows = []
    print("| # | case | exit | message (first line of stderr) | verdict |")
    print("|---|---|---|---|---|")
    for i, case in enumerate(c for c in cases() if args.k.lower() in c.name.lower()):
        code, first, verdict, why = run_case(case)
        rows.append(verdict)
        msg = first.replace("|", "\\|").replace("\n", " ")
        print(f"| {i + 1} | {case.name} | {code} | {msg} | {verdict}{'' if verdict == 'held' else ': ' + why} |",
              flush=True)
    broke = rows.count("BROKE")
    print(f"\n{len(rows)} cases: {rows.count('held')} held, {broke} broke, {rows.count('skipped')} skipped")
    return 1 if broke else 0


if __name__ == "__main__":
    sys.exit(main())
