"""The add-on as FreeCAD users install it, on FreeCAD 0.20 (Debian 12) and 1.0 (Debian 13 chroot).

Installed as a user Mod (``$HOME/.local/share/FreeCAD/Mod/rreo`` -> the checkout), FreeCAD runs
``Init.py``, which registers ``TestRreo``; ``freecadcmd -t TestRreo`` then runs the add-on's own
FreeCAD tests and must report OK; ``InitGui.py`` registers ``TestRreoGui``, which ``freecad -t``
runs under Xvfb.  On 1.0 the GUI script also runs and leaves a screenshot.  Skipped with a
reason where FreeCAD (or the 1.0 chroot, built by ``bash tools/freecad1.sh build``) is absent;
mandatory under ``CI=true``.
"""

import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHROOT = os.environ.get("RREO_FREECAD1_ROOT", "/var/cache/rreo/freecad1-trixie")

pytestmark = pytest.mark.freecad


def _absent(msg):
    if os.environ.get("CI") == "true":
        pytest.fail(msg + " (CI=true: these tests are mandatory)")
    pytest.skip(msg)


def _unittest_ok(text):
    """unittest's verdict in FreeCAD's output: 'Ran N tests' with N > 0, then 'OK'."""
    ran = re.findall(r"^Ran (\d+) tests? in", text, flags=re.M)
    return bool(ran) and int(ran[-1]) > 0 and re.search(r"^OK\b", text, flags=re.M) is not None


def _user_mod_env(tmp_path):
    """The environment of a fresh user whose Mod folder links the checkout (nothing on PYTHONPATH)."""
    mod = tmp_path / "home" / ".local" / "share" / "FreeCAD" / "Mod"
    mod.mkdir(parents=True)
    os.symlink(REPO, mod / "rreo")
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["HOME"] = str(tmp_path / "home")
    return env


def test_freecad_0_20_runs_TestRreo_as_a_user_mod(tmp_path):
    exe = shutil.which("freecadcmd")
    if exe is None:
        _absent("freecadcmd not found: apt-get install freecad")
    env = _user_mod_env(tmp_path)
    proc = subprocess.run([exe, "-t", "TestRreo"], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    out = proc.stdout + proc.stderr
    assert _unittest_ok(out), out[-4000:]


def test_freecad_0_20_runs_TestRreoGui_under_xvfb_as_a_user_mod(tmp_path):
    exe, xvfb = shutil.which("freecad"), shutil.which("xvfb-run")
    if exe is None or xvfb is None:
        _absent("freecad or xvfb-run not found: apt-get install freecad xvfb")
    env = _user_mod_env(tmp_path)
    env["QTWEBENGINE_DISABLE_SANDBOX"] = "1"  # as root the Start page aborts without it
    cmd = [xvfb, "-a", "-s", "-screen 0 1600x1000x24", exe, "-t", "TestRreoGui"]
    proc = subprocess.run(cmd, env=env, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    out = proc.stdout + proc.stderr
    assert _unittest_ok(out), out[-4000:]


def _drawn(png) -> float:
    """Fraction of a screenshot's pixels that differ from its corner's background colour.

    A PNG's byte size says little (a flat-shaded blank compresses to under 10 kB); an empty
    view or a black window is what this tells apart.
    """
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB"), dtype=np.int16)
    return float((np.abs(img - img[0, 0]).sum(axis=2) > 30).mean())


def test_freecad_1_0_headless_and_gui_in_its_chroot(tmp_path):
    if os.geteuid() != 0:
        _absent("the FreeCAD 1.0 chroot needs root")
    if not os.access(os.path.join(CHROOT, "usr", "bin", "freecadcmd"), os.X_OK):
        _absent(f"no FreeCAD 1.0 chroot at {CHROOT}: run 'bash tools/freecad1.sh build'")
    out = tmp_path / "fc1"
    subprocess.run(["bash", os.path.join(REPO, "tools", "freecad1.sh"), "test", str(out)], check=True, timeout=1200)
    version = (out / "version.txt").read_text()
    assert version.startswith("FreeCAD 1."), version
    headless = (out / "headless.txt").read_text(errors="replace")
    assert _unittest_ok(headless), headless[-4000:]
    gui_tests = (out / "guitests.txt").read_text(errors="replace")
    assert _unittest_ok(gui_tests), gui_tests[-4000:]
    assert (out / "gui.json").exists(), (out / "gui.txt").read_text(errors="replace")[-3000:]
    report = json.loads((out / "gui.json").read_text())
    assert report["ok"], json.dumps(report, indent=1)
    assert _drawn(out / "screenshot.png") > 0.02  # the blank covers a part of the 3D view
    assert _drawn(out / "screenshot_window.png") > 0.02  # the window with the task panel
    keep = os.environ.get("RREO_FREECAD1_SHOT")
    if keep:  # CI keeps the screenshots for a person to look at
        shutil.copy(out / "screenshot.png", keep)
        shutil.copy(out / "screenshot_window.png", os.path.splitext(keep)[0] + "_window.png")
