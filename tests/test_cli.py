"""The ``rreo`` command line: help and version, outputs read back, units, JSON, progress bar, Ctrl-C."""

from __future__ import annotations

import io
import json
import os
import pty
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rreo_core import __version__
from rreo_core.cli import PROGRESS_DELAY_S, Progress, Staging, main
from dxfread import read_dxf_loops
from rreo_core.formats.meshfiles import read_mesh, write_obj
from rreo_core.outline import polygon_area
from surfaces import cone_patch, cylinder_patch, saddle
from test_bad_input import assert_exact, edge_lengths, one_line, snapshot, subprocess_cli

JSON_KEYS = {"d_area", "angle_distortion", "edge_rms", "max_area_strain", "flipped", "iterations", "converged",
             "stop_reason", "area_3d", "area_2d", "loops", "time_s", "warnings", "ok", "certificate"}


def _no_nan(s):
    raise AssertionError(f"JSON holds {s}: not valid JSON")


def _flatten(tmp_path, capsys, mesh, *extra, name="part.obj"):
    """Write ``mesh`` as OBJ, run ``rreo flatten`` with every output; return the paths and stderr."""
    inp = tmp_path / name
    write_obj(inp, mesh.vertices, mesh.triangles, mesh.quads)
    out = {k: tmp_path / f for k, f in [("dxf", "b.dxf"), ("json", "m.json"), ("flat", "flat.obj"),
                                        ("surf", "surf.obj")]}
    code = main(["flatten", str(inp), "-o", str(out["dxf"]), "--json", str(out["json"]), "--mesh-out",
                 str(out["flat"]), "--surface-out", str(out["surf"]), *extra])
    err = capsys.readouterr().err
    assert code == 0, err
    return inp, out, err


# ----------------------------------------------------------------------------- help and version
@pytest.mark.parametrize("argv", [["--help"], ["flatten", "--help"], ["faces", "--help"], ["demo", "--help"]])
def test_help_exits_0_in_argparse_style(capsys, argv):
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: rreo")
    assert "--debug" in out


def test_flatten_help_documents_options_and_exit_status(capsys):
    assert main(["flatten", "--help"]) == 0
    out = capsys.readouterr().out
    for opt in ("--json", "--mesh-out", "--surface-out", "--report", "--theta", "--nu", "--tol", "--max-iter",
                "--init", "--units", "--tolerance", "--dxf-version", "--quiet", "--force", "--faces"):
        assert opt in out, opt
    assert "exit status" in out and "130" in out
    # --force: the DXF is written and the status stays 3
    assert "still 3" in out


def test_version_in_a_subprocess():
    r = subprocess_cli("--version")
    assert r.returncode == 0
    assert r.stdout.strip() == f"rreo {__version__}"


def test_console_script_on_path():
    import shutil

    exe = shutil.which("rreo")
    if exe is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("CI=true: the 'rreo' console script is not on PATH (pip install -e .)")
        pytest.skip("the 'rreo' console script is not installed (pip install -e .)")
    r = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "flatten" in r.stdout and "demo" in r.stdout


# ----------------------------------------------------------------------------- outputs read back
@pytest.mark.parametrize("kind", ["tri", "quad", "mixed"])
def test_mesh_and_surface_obj_match_and_develop_exactly(tmp_path, capsys, kind):
    mesh, _ = cylinder_patch(kind, nu=12, nv=5)
    inp, out, _ = _flatten(tmp_path, capsys, mesh, "--tol", "1e-12")  # exact to round-off, not to 1e-7
    flat, surf = read_mesh(out["flat"]), read_mesh(out["surf"])
    # quads stay quads, same faces, same vertex order as the input (nothing to repair)
    np.testing.assert_array_equal(surf.quads, mesh.quads)
    np.testing.assert_array_equal(surf.triangles, mesh.triangles)
    np.testing.assert_array_equal(surf.vertices, mesh.vertices)
    assert_exact(flat, surf, rel=1e-9)
    # and the DXF is the chord development: area of the 12 x 5 grid of rectangles
    loops = read_dxf_loops(out["dxf"])
    chord = 2 * 80.0 * np.sin(1.0 / 12)
    assert [layer for layer, _ in loops] == ["CUT_OUTER"]
    assert abs(polygon_area(loops[0][1])) == pytest.approx(12 * chord * 60.0, rel=1e-9)


def test_obj_outputs_leave_out_unused_vertices(tmp_path, capsys):
    mesh, _ = cylinder_patch("quad", nu=6, nv=3)
    from rreo_core import SurfaceMesh

    v = np.vstack([[1e3, 1e3, 1e3], mesh.vertices])  # vertex 0 is used by no element
    m2 = SurfaceMesh(v, quads=mesh.quads + 1)
    _, out, _ = _flatten(tmp_path, capsys, m2, "--tol", "1e-12")
    flat, surf = read_mesh(out["flat"]), read_mesh(out["surf"])
    assert surf.n_vertices == mesh.n_vertices
    np.testing.assert_array_equal(surf.vertices, mesh.vertices)
    np.testing.assert_array_equal(surf.quads, mesh.quads)
    assert_exact(flat, surf, rel=1e-9)


def test_json_has_the_documented_keys_and_is_strict_json(tmp_path, capsys):
    mesh, _ = cone_patch("mixed", nu=10, nv=4)
    _, out, err = _flatten(tmp_path, capsys, mesh)
    m = json.loads(out["json"].read_text(), parse_constant=_no_nan)
    assert JSON_KEYS <= set(m)
    assert m["ok"] is True and m["certificate"]["ok"] is True and m["certificate"]["failures"] == []
    assert m["converged"] is True and m["stop_reason"] == "converged" and m["flipped"] == 0
    assert m["iterations"] >= 1 and m["time_s"] > 0
    assert m["area_3d"] == pytest.approx(mesh.area(), rel=1e-12)
    assert m["area_2d"] == pytest.approx(m["area_3d"], rel=1e-6)  # a cone of planar trapezoids
    (lp,) = m["loops"]
    assert lp["is_outer"] is True
    # the boundary loop: 2 x nu arcs of chords plus 2 x nv generator segments
    assert lp["length_3d"] == pytest.approx(lp["length_2d"], rel=1e-6)
    assert lp["length_3d"] == pytest.approx(edge_lengths_boundary(mesh), rel=1e-12)
    assert "blank:" in err and "wrote" in err  # the summary when not --quiet


def edge_lengths_boundary(mesh):
    return sum(float(np.linalg.norm(np.diff(mesh.vertices[np.r_[lp, lp[:1]]], axis=0), axis=1).sum())
               for lp in mesh.boundary_loops())


def test_units_m_gives_a_blank_in_mm(tmp_path, capsys):
    mesh, _ = cone_patch("quad", nu=10, nv=4)
    from rreo_core import SurfaceMesh

    in_m = SurfaceMesh(mesh.vertices / 1000.0, quads=mesh.quads)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    _, mm, _ = _flatten(tmp_path / "a", capsys, mesh, "--quiet")
    _, m, _ = _flatten(tmp_path / "b", capsys, in_m, "--units", "m", "--quiet")
    jm, jmm = json.loads(m["json"].read_text()), json.loads(mm["json"].read_text())
    assert jm["input"]["units"] == "m"
    assert jm["area_3d"] == pytest.approx(jmm["area_3d"], rel=1e-12)
    la, lb = read_dxf_loops(mm["dxf"]), read_dxf_loops(m["dxf"])
    assert abs(polygon_area(lb[0][1])) == pytest.approx(abs(polygon_area(la[0][1])), rel=1e-9)
    ext = lambda p: np.ptp(p, axis=0)  # noqa: E731
    np.testing.assert_allclose(ext(lb[0][1]), ext(la[0][1]), rtol=1e-9)
    # the 3D mesh written back is in mm too
    np.testing.assert_allclose(read_mesh(m["surf"]).vertices, mesh.vertices, rtol=1e-12, atol=1e-12)


def test_report_and_json_on_a_failing_blank_but_no_dxf(tmp_path, capsys):
    from test_bad_input import obj_text, tube

    v, q = tube()
    inp = tmp_path / "tube.obj"
    inp.write_text(obj_text(v, quads=q))
    code = main(["flatten", str(inp), "-o", str(tmp_path / "b.dxf"), "--report", str(tmp_path / "r.png"),
                 "--json", str(tmp_path / "m.json"), "--seams", "none", "--quiet"])
    assert code == 3, capsys.readouterr().err
    assert (tmp_path / "r.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (tmp_path / "b.dxf").exists()
    json.loads((tmp_path / "m.json").read_text(), parse_constant=_no_nan)


def test_demo_writes_its_three_files(tmp_path, capsys):
    assert main(["demo", "-o", str(tmp_path / "d"), "--quiet"]) == 0
    names = sorted(p.name for p in (tmp_path / "d").iterdir())
    assert names == ["blank.dxf", "metrics.json", "report.png"]
    m = json.loads((tmp_path / "d" / "metrics.json").read_text())
    assert m["ok"] is True and m["n_holes"] >= 1
    assert {layer for layer, _ in read_dxf_loops(tmp_path / "d" / "blank.dxf")} == {"CUT_OUTER", "CUT_INNER"}


def test_faces_refuses_a_mesh_file(tmp_path, capsys):
    p = tmp_path / "a.obj"
    p.write_text("v 0 0 0\n")
    assert main(["faces", str(p)]) == 2
    assert "CAD" in one_line(capsys.readouterr().err)


# ----------------------------------------------------------------------------- staging
def test_staging_is_all_or_nothing(tmp_path):
    (tmp_path / "a.txt").write_text("old a")
    with pytest.raises(RuntimeError):
        with Staging() as st:
            Path(st.path(tmp_path / "a.txt")).write_text("new a")
            Path(st.path(tmp_path / "b.png")).write_text("new b")
            assert all(p.name.startswith(".") for p in tmp_path.iterdir() if p.name != "a.txt")
            raise RuntimeError("a writer failed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]
    assert (tmp_path / "a.txt").read_text() == "old a"
    with Staging() as st:
        tmp = st.path(tmp_path / "b.png")
        assert tmp.endswith(".png")  # writers that pick the format from the name still work
        Path(tmp).write_text("b")
        Path(st.path(tmp_path / "a.txt")).write_text("new a")
        st.commit()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.png"]
    assert (tmp_path / "a.txt").read_text() == "new a"
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "b.png").stat().st_mode & 0o777 == 0o666 & ~umask


# ----------------------------------------------------------------------------- progress bar
class FakeTTY(io.StringIO):
    def __init__(self, tty=True):
        super().__init__()
        self.tty = tty

    def isatty(self):
        return self.tty


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_progress_bar_only_after_the_delay_and_erased_at_close():
    s, clock = FakeTTY(), Clock()
    p = Progress(True, s, tol=1e-6, max_iter=100, clock=clock)
    assert p(1, 1e-1) is False
    clock.t = PROGRESS_DELAY_S / 2
    p(2, 1e-2)
    assert s.getvalue() == ""  # a short run shows nothing
    clock.t = PROGRESS_DELAY_S + 0.5
    p(3, 1e-3)  # half way from 1e-1 to 1e-6 on a log scale is 3.2e-4: 1e-3 is 40 %
    text = s.getvalue()
    assert text.startswith("\rflattening [") and " 40 %" in text and "iteration 3" in text
    assert text.count("#") == round(0.4 * Progress.WIDTH)
    p(50, 1e-6)
    assert " 100 %" in s.getvalue().rsplit("\r", 1)[-1]
    p.close()
    tail = s.getvalue().rsplit("\r", 2)
    assert tail[-1] == "" and tail[-2].strip() == ""  # the line is blanked


@pytest.mark.parametrize("enabled, tty", [(False, True), (True, False)])
def test_progress_silent_when_quiet_or_not_a_terminal(enabled, tty):
    s, clock = FakeTTY(tty), Clock()
    p = Progress(enabled, s, clock=clock)
    clock.t = 10 * PROGRESS_DELAY_S
    for i in range(5):
        p(i, 10.0 ** -i)
    p.close()
    assert s.getvalue() == ""


# ----------------------------------------------------------------------------- big runs: pty, Ctrl-C
@pytest.fixture(scope="module")
def big_mesh(tmp_path_factory):
    """A 2e5-element saddle for runs that must be interrupted (flattened with ``--mode paper``,
    which re-factorises K every iteration: about 20 s, where the default takes 3 s)."""
    p = tmp_path_factory.mktemp("big") / "saddle.obj"
    m = saddle("tri", n=316)
    write_obj(p, m.vertices, m.triangles)
    return p


def _read_until(fd, needle, timeout):
    buf, t_end = b"", time.monotonic() + timeout
    while needle not in buf and time.monotonic() < t_end:
        r, _, _ = select.select([fd], [], [], 0.2)
        if r:
            try:
                buf += os.read(fd, 4096)
            except OSError:
                break
    return buf


def test_ctrl_c_mid_solve_keeps_previous_outputs(tmp_path, big_mesh):
    out = tmp_path / "out"
    out.mkdir()
    for name, data in [("b.dxf", b"old dxf"), ("m.json", b"{}"), ("flat.obj", b"# old"), ("r.png", b"old")]:
        (out / name).write_bytes(data)
    before = snapshot(out)
    master, slave = pty.openpty()  # stderr on a terminal: the progress bar shows the solve has begun
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.Popen(
        [sys.executable, "-m", "rreo_core.cli", "flatten", str(big_mesh), "--mode", "paper", "-o", str(out / "b.dxf"), "--json",
         str(out / "m.json"), "--mesh-out", str(out / "flat.obj"), "--report", str(out / "r.png")],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=slave, env=env)
    os.close(slave)
    try:
        seen = _read_until(master, b"flattening [", timeout=240)  # generous: a loaded machine imports slowly
        assert b"flattening [" in seen, seen  # the bar appears on a terminal for a long run
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        rest = _read_until(master, b"\n", timeout=5)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(master)
    assert proc.returncode == 130
    msg = rest.decode(errors="replace").replace("\r", "\n").strip().splitlines()[-1]
    assert "interrupted" in msg and "no output file" in msg
    assert snapshot(out) == before  # same names (no temporary left) and same bytes


def _wait_cpu_seconds(proc, seconds, timeout=300.0):
    """Until the process has used ``seconds`` of CPU time (user + system), or ended."""
    tick = os.sysconf("SC_CLK_TCK")
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        try:
            fields = open(f"/proc/{proc.pid}/stat").read().rsplit(")", 1)[1].split()
        except OSError:
            return
        if (int(fields[11]) + int(fields[12])) / tick >= seconds:
            return
        time.sleep(0.05)


def test_no_progress_bar_when_stderr_is_not_a_terminal(tmp_path, big_mesh):
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.Popen([sys.executable, "-m", "rreo_core.cli", "flatten", str(big_mesh), "--mode", "paper",
                             "-o", str(tmp_path / "b.dxf")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    # reading, repair and several solver iterations, past the progress delay: wait for the CPU time
    # that takes on an idle machine rather than for a wall-clock guess, which a loaded machine spends
    # still importing numpy
    _wait_cpu_seconds(proc, 4.0)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    line = one_line(err.decode())
    assert "interrupted" in line and "flattening [" not in line
    assert list(tmp_path.iterdir()) == []
