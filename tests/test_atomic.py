"""The file-system policy (rreo_core.formats.atomic) and the command line's use of it.

Every case here broke in a hostile trial (issue 18): special files replaced by regular ones, two
names of one file, signals while writing, devices and giant files read as meshes, OS errors
reported as internal errors.
"""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import threading
import time

import pytest

from rreo_core.errors import InputError, OutputError
from rreo_core.formats import atomic
from rreo_core.cli import main
from test_bad_input import grid, obj_text, put

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def square_obj(tmp_path, name="sq.obj"):
    v, q = grid(4, 4)
    return put(tmp_path / name, obj_text(v, quads=q))


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def private_null(tmp_path):
    """A character device like /dev/null in tmp_path (root only), so a regression cannot break the
    machine's own /dev/null."""
    if os.geteuid() != 0:
        pytest.skip("making a character device needs root (CI runs as root)")
    p = str(tmp_path / "null")
    os.mknod(p, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    return p


def leftovers(folder):
    return [n for n in os.listdir(folder) if n.startswith(".rreo-") or ".part" in n]


# -- outputs ---------------------------------------------------------------------------------


def test_character_device_is_written_in_place_not_replaced(capsys, tmp_path):
    src = square_obj(tmp_path)
    null = private_null(tmp_path)
    code, _, err = run(capsys, "flatten", src, "-o", tmp_path / "b.dxf", "--json", null)
    assert code == 0, err
    assert stat.S_ISCHR(os.stat(null).st_mode)
    assert (tmp_path / "b.dxf").is_file()


def test_same_character_device_may_take_two_outputs(tmp_path):
    null = private_null(tmp_path)
    atomic.check_outputs([null, tmp_path / "b.dxf", null])
    with pytest.raises(OutputError, match="same file"):
        atomic.check_outputs([tmp_path / "b.dxf", tmp_path / "b.dxf"])


def test_dash_writes_json_to_stdout(capsys, tmp_path):
    src = square_obj(tmp_path)
    code, out, err = run(capsys, "flatten", src, "-o", tmp_path / "b.dxf", "--json", "-", "--quiet")
    assert code == 0, err
    assert json.loads(out)["n_parts"] == 1
    assert sorted(os.listdir(tmp_path)) == ["b.dxf", "sq.obj"]


def test_fifo_is_written_in_place(capsys, tmp_path):
    src = square_obj(tmp_path)
    fifo = str(tmp_path / "pipe")
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(open(fifo, "rb").read()))
    reader.start()
    code, _, err = run(capsys, "flatten", src, "-o", tmp_path / "b.dxf", "--json", fifo)
    reader.join(10)
    assert code == 0, err
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert json.loads(got[0])["n_parts"] == 1


def test_socket_target_is_refused(capsys, tmp_path):
    import socket

    src = square_obj(tmp_path)
    path = str(tmp_path / "s.sock")
    s = socket.socket(socket.AF_UNIX)
    s.bind(path)
    try:
        code, _, err = run(capsys, "flatten", src, "-o", tmp_path / "b.dxf", "--json", path)
    finally:
        s.close()
    assert code == 2 and "socket" in err and "\n" not in err.strip()
    assert stat.S_ISSOCK(os.stat(path).st_mode)
    assert not (tmp_path / "b.dxf").exists()


def test_two_names_of_one_file_through_a_link_are_refused(capsys, tmp_path, monkeypatch):
    src = square_obj(tmp_path)
    monkeypatch.chdir(tmp_path)
    os.symlink(".", "here")
    code, _, err = run(capsys, "flatten", src, "-o", "x.dxf", "--json", "here/x.dxf")
    assert code == 2 and "same file" in err
    assert not os.path.exists("x.dxf")


def test_output_through_a_symlink_replaces_the_real_file_and_keeps_the_link(capsys, tmp_path):
    src = square_obj(tmp_path)
    real = tmp_path / "real.json"
    real.write_text("old")
    link = tmp_path / "link.json"
    os.symlink(real, link)
    code, _, err = run(capsys, "flatten", src, "-o", tmp_path / "b.dxf", "--json", link)
    assert code == 0, err
    assert os.path.islink(link)
    assert json.loads(real.read_text())["n_parts"] == 1


def test_long_legal_target_name_is_written(capsys, tmp_path):
    src = square_obj(tmp_path)
    name = "b" * 246 + ".json"  # 251 bytes: legal; the old temporary prefix pushed it over 255
    code, _, err = run(capsys, "flatten", src, "-o", tmp_path / "b.dxf", "--json", tmp_path / name)
    assert code == 0, err
    assert (tmp_path / name).is_file()
    assert leftovers(tmp_path) == []


def test_full_device_is_a_clear_exit_2_and_nothing_else_changes(capsys, tmp_path):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full on this system")
    src = square_obj(tmp_path)
    (tmp_path / "b.dxf").write_text("old")
    code, _, err = run(capsys, "flatten", src, "-o", tmp_path / "b.dxf", "--json", "/dev/full")
    assert code == 2, err
    assert "/dev/full" in err and "internal" not in err and "\n" not in err.strip()
    assert leftovers(tmp_path) == []


def test_read_only_folder_is_a_clear_exit_2(capsys, tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root writes into read-only folders")
    src = square_obj(tmp_path)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    code, _, err = run(capsys, "flatten", src, "-o", ro / "b.dxf")
    assert code == 2 and "internal" not in err


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP"])
def test_termination_signal_leaves_no_temporary_file_and_no_output(tmp_path, signame):
    """A run stopped by SIGTERM or SIGHUP mid-solve: exit 128 + N, nothing written, nothing left.

    stderr is a pseudo-terminal so the progress bar appears once the solve is under way: the
    signal is sent then, not after a guessed delay.
    """
    import pty
    import select

    sig = getattr(signal, signame)
    v, q = grid(150, 150, f=lambda x, y: 0.03 * (x - 5) ** 2 + 0.02 * (y - 5) ** 2)
    src = put(tmp_path / "big.obj", obj_text(v, quads=q))
    env = dict(os.environ, PYTHONPATH=REPO)
    master, slave = pty.openpty()
    p = subprocess.Popen([sys.executable, "-m", "rreo_core.cli", "flatten", src, "-o", str(tmp_path / "b.dxf"),
                          "--json", str(tmp_path / "m.json"), "--mode", "paper"], env=env, stderr=slave)
    os.close(slave)
    seen = b""
    deadline = time.monotonic() + 120
    while b"flattening [" not in seen and p.poll() is None and time.monotonic() < deadline:
        if select.select([master], [], [], 0.5)[0]:
            try:
                seen += os.read(master, 4096)
            except OSError:
                break
    if p.poll() is not None:
        os.close(master)
        pytest.skip("the run finished before its progress bar appeared: nothing to interrupt")
    p.send_signal(sig)
    p.wait(60)
    while select.select([master], [], [], 0.2)[0]:
        try:
            chunk = os.read(master, 4096)
        except OSError:
            break
        if not chunk:
            break
        seen += chunk
    os.close(master)
    assert p.returncode == 128 + sig, seen[-500:]
    assert signame.encode() in seen
    assert sorted(os.listdir(tmp_path)) == ["big.obj"]


def test_commit_holds_signals_only_when_asked(tmp_path):
    seen = []

    def spy(signum, frame):
        seen.append(signum)

    old = signal.signal(signal.SIGTERM, spy)
    try:
        for hold in (False, True):
            with atomic.Staging(hold_signals=hold) as st:
                open(st.path(tmp_path / f"x{hold}.txt"), "w").write("x")
                real_replace = os.replace

                def replace_and_signal(a, b):
                    os.kill(os.getpid(), signal.SIGTERM)
                    real_replace(a, b)

                os.replace = replace_and_signal
                try:
                    st.commit()
                finally:
                    os.replace = real_replace
            assert signal.getsignal(signal.SIGTERM) is spy
        assert seen == [signal.SIGTERM]  # delivered without holding, ignored while held
    finally:
        signal.signal(signal.SIGTERM, old)


# -- inputs ----------------------------------------------------------------------------------


def test_device_behind_a_mesh_name_is_refused_before_reading(capsys, tmp_path):
    link = tmp_path / "zero.obj"
    os.symlink("/dev/zero", link)
    code, _, err = run(capsys, "flatten", link, "-o", tmp_path / "b.dxf")
    assert code == 2 and "not a regular file" in err


def test_fifo_input_does_not_block(capsys, tmp_path):
    fifo = tmp_path / "in.obj"
    os.mkfifo(fifo)
    code, _, err = run(capsys, "flatten", fifo, "-o", tmp_path / "b.dxf")
    assert code == 2 and "FIFO" in err


def test_input_size_limit_is_said_before_reading(capsys, tmp_path, monkeypatch):
    big = tmp_path / "sparse.obj"
    with open(big, "wb") as fh:  # a sparse file: its size costs no disk
        fh.truncate(3 * 2**20)
    monkeypatch.setenv(atomic.MAX_INPUT_ENV, "2")
    code, _, err = run(capsys, "flatten", big, "-o", tmp_path / "b.dxf")
    assert code == 2 and atomic.MAX_INPUT_ENV in err


def test_read_mesh_refuses_devices_too():
    from rreo_core.formats.meshfiles import read_mesh

    with pytest.raises(InputError, match="not a regular file"):
        read_mesh("/dev/null", format="obj")


# -- the module's own contract ---------------------------------------------------------------


def test_check_input_file_kinds(tmp_path):
    f = tmp_path / "a.obj"
    f.write_text("v 0 0 0\n")
    assert atomic.check_input_file(f) == 8
    with pytest.raises(InputError, match="does not exist"):
        atomic.check_input_file(tmp_path / "missing.obj")
    with pytest.raises(InputError, match="folder"):
        atomic.check_input_file(tmp_path)


def test_check_outputs_by_identity(tmp_path):
    a = tmp_path / "a.txt"
    a.write_text("x")
    hard = tmp_path / "hard.txt"
    os.link(a, hard)
    with pytest.raises(OutputError, match="same file"):
        atomic.check_outputs([a, hard])
    with pytest.raises(OutputError, match="input"):
        atomic.check_outputs([tmp_path / "sub" / ".." / "a.txt"], inputs=[a])
    atomic.check_outputs([tmp_path / "b.txt", tmp_path / "c.txt"], inputs=[a])


def test_staging_discards_everything_on_error(tmp_path):
    (tmp_path / "keep.txt").write_text("old")
    with pytest.raises(RuntimeError):
        with atomic.Staging() as st:
            open(st.path(tmp_path / "keep.txt"), "w").write("new")
            open(st.path(tmp_path / "other.txt"), "w").write("new")
            raise RuntimeError("writer failed")
    assert (tmp_path / "keep.txt").read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["keep.txt"]


# -- mesh outputs follow their names (issue 18 item 7) ---------------------------------------


@pytest.mark.parametrize("ext", [".obj", ".stl", ".ply"])
def test_mesh_outputs_are_written_in_the_format_of_their_name(capsys, tmp_path, ext):
    import numpy as np

    from rreo_core.formats.meshfiles import read_mesh

    src = square_obj(tmp_path)
    flat, surf = tmp_path / f"flat{ext}", tmp_path / f"surf{ext}"
    code, _, err = run(capsys, "flatten", src, "-o", tmp_path / "b.dxf", "--mesh-out", flat, "--surface-out", surf)
    assert code == 0, err
    head = flat.read_bytes()[:5]
    assert {".obj": head.startswith(b"#") or head.startswith(b"v"), ".ply": head == b"ply\nf",
            ".stl": not head.lower().startswith(b"solid")}[ext]
    original = read_mesh(src)
    back = read_mesh(surf)
    # STL holds triangles in float32 and is welded on reading; OBJ and PLY are exact, quads kept
    if ext == ".stl":
        assert len(back.triangles) == 2 * len(original.quads)
        assert np.allclose(np.sort(back.vertices, axis=0), np.sort(original.vertices, axis=0), atol=1e-5)
    else:
        assert np.array_equal(back.vertices, original.vertices) and np.array_equal(back.quads, original.quads)
    fl = read_mesh(flat)
    assert np.allclose(fl.vertices[:, 2], 0.0)


def test_mesh_output_with_another_extension_is_refused_before_running(capsys, tmp_path):
    src = square_obj(tmp_path)
    code, _, err = run(capsys, "flatten", src, "-o", tmp_path / "b.dxf", "--mesh-out", tmp_path / "f.vtk")
    assert code == 2 and ".stl" in err
    assert sorted(os.listdir(tmp_path)) == ["sq.obj"]
