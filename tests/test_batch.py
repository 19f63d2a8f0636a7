"""``rreo batch``: a folder of real and generated parts (some broken) on local processes and on a
real Dask scheduler, compared part by part with single ``rreo flatten`` runs."""

import csv
import io
import json
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from surfaces import saddle, spherical_cap

from rreo_core import cli
from rreo_core.batch import SUMMARY_COLUMNS, BatchProgress, exit_status
from rreo_core.formats.meshfiles import write_obj

ROOT = Path(__file__).resolve().parents[1]
#: The real test files: ../shared/data/real beside the repository (or beside its worktree folder).
REAL = next((p for p in (ROOT.parent / "shared" / "data" / "real", ROOT.parents[1] / "shared" / "data" / "real")
             if p.is_dir()), ROOT.parent / "shared" / "data" / "real")
ENV = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
#: Header variables and comments that change from one write to the next (dates, GUIDs, ezdxf stamp).
VOLATILE_HEADER = {"$TDCREATE", "$TDUCREATE", "$TDUPDATE", "$TDUUPDATE", "$TDINDWG", "$TDUSRTIMER",
                   "$FINGERPRINTGUID", "$VERSIONGUID"}
STAMP = re.compile(r"^\d+\.\d+\.\d+(\S*)? @ \d{4}-\d\d-\d\dT")
R_CYL, PHI_CYL, H_CYL = 40.0, 1.5, 30.0


def dxf_pairs(path):
    """The DXF's (group code, value) pairs with the values that differ between identical runs blanked."""
    lines = Path(path).read_text().splitlines()
    pairs = list(zip(lines[0::2], lines[1::2]))
    out, blank_next = [], False
    for code, value in pairs:  # one per DXF tag
        if blank_next or STAMP.match(value.strip()):
            value = "*"
        blank_next = code.strip() == "9" and value.strip() in VOLATILE_HEADER
        out.append((code, value))
    return out


def geometry(path):
    """A part's JSON without what differs between runs (time, paths, the batch record)."""
    m = json.loads(Path(path).read_text())
    m.pop("batch", None)
    m.pop("time_s")
    m.get("dxf", {}).pop("path", None)
    for k in ("path", "time_s"):  # the input's path and meshing time
        m["input"].pop(k, None)
    return m


def run_cli(*args, timeout=300, **kw):
    return subprocess.run([sys.executable, "-m", "rreo_core.cli", *map(str, args)], capture_output=True, text=True,
                          env=ENV, timeout=timeout, **kw)


def read_summary(outdir):
    with open(outdir / "summary.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == SUMMARY_COLUMNS
    return {r[0]: dict(zip(SUMMARY_COLUMNS, r)) for r in rows[1:]}


def two_shell_brep(path):
    """A BREP compound of two open shells: a cylinder wall (exact development R*phi x H) and a cone wall."""
    cq = pytest.importorskip("cadquery")
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound, TopoDS_Shell

    cyl = cq.Solid.makeCylinder(R_CYL, H_CYL, cq.Vector(0, 0, 0), cq.Vector(0, 0, 1), math.degrees(PHI_CYL))
    cone = cq.Solid.makeCone(30.0, 50.0, 20.0, cq.Vector(200, 0, 0), cq.Vector(0, 0, 1), 120.0)
    builder, comp = BRep_Builder(), TopoDS_Compound()
    builder.MakeCompound(comp)
    for solid, kind in ((cyl, "CYLINDER"), (cone, "CONE")):
        shell = TopoDS_Shell()
        builder.MakeShell(shell)
        builder.Add(shell, [f for f in solid.Faces() if f.geomType() == kind][0].wrapped)
        builder.Add(comp, shell)
    cq.Shape.cast(comp).exportBrep(str(path))
    return path


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    if not REAL.is_dir():
        pytest.skip(f"real test data folder {REAL} is absent")
    d = tmp_path_factory.mktemp("parts")
    for name in ("compas__hypar.obj", "dynaexamples__recliner_bracket.k", "libigl__3holes.off"):
        shutil.copy(REAL / name, d / name)  # 3holes is closed: bad input with --seams none
    m = saddle("tri", n=16)
    write_obj(d / "saddle.obj", m.vertices, m.triangles)
    c = spherical_cap(n=12)
    write_obj(d / "cap.obj", c.vertices, c.triangles)
    (d / "broken.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 7\n")  # a face naming a vertex that is not there
    (d / "notes.txt").write_text("not a part: a folder's other files are left alone\n")
    try:
        two_shell_brep(d / "shells.brep")
    except pytest.skip.Exception:
        pass
    return d


@pytest.fixture(scope="module")
def local_run(inputs, tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "blanks"
    r = run_cli("batch", inputs, "-o", out, "--jobs", "2", "--seams", "none")
    return r, out


def test_local_batch_summary_and_exit_status(inputs, local_run):
    r, out = local_run
    assert r.returncode == 2, r.stderr  # bad inputs, nothing refused: the worst code is 2
    rows = read_summary(out)
    names = {"compas__hypar", "dynaexamples__recliner_bracket", "libigl__3holes", "saddle", "cap", "broken"}
    if (inputs / "shells.brep").exists():
        names |= {"shells_1", "shells_2"}
    assert set(rows) == names
    assert rows["libigl__3holes"]["status"] == "bad input" and "closed" in rows["libigl__3holes"]["message"]
    assert rows["broken"]["status"] == "bad input" and rows["broken"]["exit_code"] == "2"
    for name in names - {"libigl__3holes", "broken"}:
        row = rows[name]
        assert (row["status"], row["exit_code"]) == ("ok", "0"), row
        assert (out / f"{name}.dxf").is_file() and (out / f"{name}.json").is_file()
        m = json.loads((out / f"{name}.json").read_text())
        assert float(row["width_mm"]) == m["size"]["width"] and float(row["area_mm2"]) == m["blank_area"]
        assert float(row["d_area"]) == m["d_area"] and float(row["max_area_strain"]) == m["max_area_strain"]
    assert not (out / "libigl__3holes.dxf").exists() and not (out / "notes.dxf").exists()
    doc = json.loads((out / "summary.json").read_text())
    assert doc["exit_code"] == 2 and doc["counts"]["bad input"] == 2 and len(doc["rows"]) == len(names)
    assert "batch:" in r.stderr.splitlines()[-1]  # no progress line (not a terminal), one summary line


def test_each_blank_is_the_one_rreo_flatten_writes(inputs, local_run, tmp_path):
    _, out = local_run
    rows = read_summary(out)
    for name, row in rows.items():
        if row["status"] != "ok":
            continue
        rec = json.loads((out / f"{name}.json").read_text())["batch"]
        args = ["flatten", rec["row"]["input"], "-o", tmp_path / f"{name}.dxf", "--json", tmp_path / f"{name}.json",
                "--seams", "none", "--quiet"]  # the batch's options
        if rec["row"]["faces"]:
            args += ["--faces", rec["row"]["faces"]]
        assert cli.main(list(map(str, args))) == 0
        assert dxf_pairs(out / f"{name}.dxf") == dxf_pairs(tmp_path / f"{name}.dxf"), name
        assert geometry(out / f"{name}.json") == geometry(tmp_path / f"{name}.json"), name


def test_several_shells_give_one_exact_blank_each(inputs, local_run):
    if not (inputs / "shells.brep").exists():
        pytest.skip("CadQuery is not installed: no CAD test part")
    _, out = local_run
    rec = json.loads((out / "shells_1.json").read_text())
    assert rec["batch"]["row"]["faces"] == "1" and rec["n_parts"] == 1
    w, h = sorted([rec["size"]["width"], rec["size"]["height"]])
    assert w == pytest.approx(H_CYL, rel=2e-3) and h == pytest.approx(R_CYL * PHI_CYL, rel=2e-3)
    assert json.loads((out / "shells_2.json").read_text())["batch"]["row"]["faces"] == "2"


def test_resume_skips_up_to_date_parts_and_reruns_changed_ones(inputs, local_run, tmp_path):
    _, first = local_run
    out = tmp_path / "blanks"
    shutil.copytree(first, out)
    before = {p.name: p.stat().st_mtime_ns for p in out.glob("*.dxf")}
    later = time.time()
    os.utime(inputs / "saddle.obj", (later, later))  # as if the part had been edited
    try:
        r = run_cli("batch", inputs, "-o", out, "--jobs", "2", "--resume", "--seams", "none")
        assert r.returncode == 2, r.stderr
        after = {p.name: p.stat().st_mtime_ns for p in out.glob("*.dxf")}
        changed = {n for n in before if after[n] != before[n]}
        assert changed == {"saddle.dxf"}
        doc = json.loads((out / "summary.json").read_text())
        resumed = {row["name"] for row in doc["rows"] if row.get("resumed")}
        assert resumed == {n[:-4] for n in before} - {"saddle"}
        assert read_summary(out)["libigl__3holes"]["status"] == "bad input"  # a failed part is tried again

        r = run_cli("batch", inputs / "cap.obj", inputs / "compas__hypar.obj", "-o", out, "--resume", "--theta", "0.6")
        assert r.returncode == 0, r.stderr
        doc = json.loads((out / "summary.json").read_text())
        assert [row["name"] for row in doc["rows"]] == ["cap", "compas__hypar"]
        assert not any(row.get("resumed") for row in doc["rows"])
        rec = json.loads((out / "cap.json").read_text())
        assert rec["batch"]["options"]["theta"] == 0.6 and rec["options"]["theta"] == 0.6
    finally:
        os.utime(inputs / "saddle.obj")


def test_a_part_whose_process_is_killed_costs_that_part_only(tmp_path):
    psutil = pytest.importorskip("psutil")
    d = tmp_path / "in"
    d.mkdir()
    big = saddle("tri", n=70)  # slow enough to be killed while it runs
    write_obj(d / "a_big.obj", big.vertices, big.triangles)
    small = saddle("tri", n=10)
    for k in range(3):
        write_obj(d / f"small{k}.obj", small.vertices, small.triangles)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "rreo_core.cli", "batch", str(d), "-o", str(out), "--jobs", "1"],
                            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and proc.poll() is None and time.monotonic() < deadline:
        for child in psutil.Process(proc.pid).children(recursive=True):  # forkserver, then its part processes
            if child.ppid() != proc.pid:
                killed = child.pid
                os.kill(killed, signal.SIGKILL)  # what the kernel's OOM killer does
                break
        time.sleep(0.02)
    _, err = proc.communicate(timeout=300)
    assert killed is not None
    assert proc.returncode == 3, err
    rows = read_summary(out)
    assert rows["a_big"]["status"] == "error" and "SIGKILL" in rows["a_big"]["message"]
    assert not (out / "a_big.dxf").exists()
    assert all(rows[f"small{k}"]["status"] == "ok" for k in range(3))


def test_ctrl_c_keeps_finished_parts_and_writes_the_summary(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    small, big = saddle("tri", n=10), saddle("tri", n=120)  # big enough to be mid-solve on a quick machine
    write_obj(d / "a_small.obj", small.vertices, small.triangles)
    for k in range(3):
        write_obj(d / f"b_big{k}.obj", big.vertices, big.triangles)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "rreo_core.cli", "batch", str(d), "-o", str(out), "--jobs", "1"],
                            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    done = out / "a_small.json"
    while proc.poll() is None and time.monotonic() < deadline and not (done.exists() and "batch" in done.read_text()):
        time.sleep(0.02)  # until the part's last step, the batch record in its JSON
    time.sleep(0.2)
    assert proc.poll() is None
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    rows = read_summary(out)
    assert rows["a_small"]["status"] == "ok" and (out / "a_small.dxf").exists()
    assert {rows[f"b_big{k}"]["status"] for k in range(3)} <= {"ok", "cancelled"}
    assert "cancelled" in {rows[f"b_big{k}"]["status"] for k in range(3)}
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no temporary file left


def test_exit_status_rule():
    row = lambda code: {"exit_code": code}  # noqa: E731
    assert exit_status([row(0), row(0)]) == 0
    assert exit_status([row(0), row(2)]) == 2
    assert exit_status([row(2), row(3), row(0)]) == 3
    assert exit_status([row(0), row(1)]) == 3  # a part that crashed was not developed
    assert exit_status([row(0)], interrupted=True) == 130


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_line_on_a_terminal_only():
    now = [0.0]
    term = Terminal()
    bar = BatchProgress(10, stream=term, clock=lambda: now[0])
    for k, status in enumerate(["ok", "bad input", "ok", "ok"]):
        now[0] = 2.0 * (k + 1)
        bar.update({"status": status})
    line = term.getvalue().split("\r")[-1]
    assert "4/10 parts, 1 failed" in line and "about 0:12 left" in line  # 2 s a part, 6 to go
    bar.close()
    assert term.getvalue().endswith("\r")
    pipe = io.StringIO()
    quiet = BatchProgress(10, stream=pipe)
    quiet.update({"status": "ok"}, force=True)
    quiet.close()
    assert pipe.getvalue() == ""


def test_batch_usage_errors(tmp_path):
    assert cli.main(["batch", str(tmp_path / "none"), "-o", str(tmp_path / "o"), "--quiet"]) == 2
    (tmp_path / "empty").mkdir()
    assert cli.main(["batch", str(tmp_path / "empty"), "-o", str(tmp_path / "o")]) == 2
    assert cli.main(["batch", str(tmp_path), "-o", str(tmp_path / "o"), "--jobs", "0"]) == 2


# ---------------------------------------------------------------------------------------- Dask
def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster(tmp_path):
    pytest.importorskip("distributed", reason="dask[distributed] is not installed (pip install 'rreo[dask]')")
    dask = shutil.which("dask", path=os.path.dirname(sys.executable)) or shutil.which("dask")
    if dask is None:
        pytest.skip("the 'dask' command is not on PATH")
    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    logs = open(tmp_path / "dask.log", "w")
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=ENV, stdout=logs, stderr=logs)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen([dask, "worker", addr, "--nworkers", "1", "--nthreads", "1", "--no-nanny",
                                           "--host", "127.0.0.1", "--no-dashboard"], env=ENV, stdout=logs, stderr=logs))
        from distributed import Client

        with Client(addr, timeout=60) as c:
            c.wait_for_workers(2, timeout=120)
        yield addr, procs[1:]
    finally:
        for p in procs[::-1]:
            p.kill()
            p.wait()
        logs.close()


def test_dask_batch_survives_a_killed_worker_with_the_same_blanks(inputs, local_run, dask_cluster, tmp_path):
    addr, workers = dask_cluster
    _, local = local_run
    out = tmp_path / "dask"
    proc = subprocess.Popen([sys.executable, "-m", "rreo_core.cli", "batch", str(inputs), "-o", str(out),
                             "--scheduler", addr, "--seams", "none"], env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while proc.poll() is None and not list(out.glob("*.json")) and time.monotonic() < deadline:
        time.sleep(0.05)  # kill once the batch is under way
    assert proc.poll() is None, "the batch ended before a worker could be killed: give it more work"
    workers[0].send_signal(signal.SIGKILL)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 2, err
    rows, expected = read_summary(out), read_summary(local)
    assert {n: r["status"] for n, r in rows.items()} == {n: r["status"] for n, r in expected.items()}
    for name, row in rows.items():
        if row["status"] == "ok":
            assert dxf_pairs(out / f"{name}.dxf") == dxf_pairs(local / f"{name}.dxf"), name
            assert geometry(out / f"{name}.json") == geometry(local / f"{name}.json"), name
    assert np.isfinite([float(r["area_mm2"]) for r in rows.values() if r["status"] == "ok"]).all()
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # the killed worker's temporaries are gone
