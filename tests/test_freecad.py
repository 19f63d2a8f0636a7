"""Run the FreeCAD workbench tests inside real FreeCAD (headless suite and GUI under Xvfb).

FreeCAD uses Debian's ``/usr/bin/python3`` with numpy 1.x; ezdxf comes from a venv made
with ``--system-site-packages`` in ``~/.cache/rreo-freecad-venv`` (created on first use, numpy
pinned below 2 so it never shadows Debian's numpy).  Without FreeCAD the tests are skipped
with a reason; under ``CI=true`` they fail instead.
"""

import json
import os
import shutil
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HERE = os.path.join(REPO, "tests", "freecad")
#: Outside the repository (nothing to git-ignore); override with RREO_FREECAD_VENV.
VENV = os.environ.get("RREO_FREECAD_VENV") or os.path.join(
    os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "rreo-freecad-venv"
)
#: FreeCAD's interpreter on Debian/Ubuntu packages.
FREECAD_PYTHON = "/usr/bin/python3"
#: What the venv installs (numpy<2 keeps Debian's numpy in charge).
VENV_REQUIREMENTS = ["numpy<2", "ezdxf>=1.1"]

pytestmark = pytest.mark.freecad


def _need(program):
    path = shutil.which(program)
    if path is None:
        msg = f"{program} not found: install FreeCAD (apt-get install freecad xvfb) to run the workbench tests"
        if os.environ.get("CI") == "true":
            pytest.fail(msg + " (CI=true: these tests are mandatory)")
        pytest.skip(msg)
    return path


def _venv_site_packages():
    """Create or reuse the venv; return its site-packages folder."""
    py = os.path.join(VENV, "bin", "python")
    if not os.path.exists(py):
        subprocess.run([FREECAD_PYTHON, "-m", "venv", "--system-site-packages", VENV], check=True)
        subprocess.run([py, "-m", "pip", "install", "-q", *VENV_REQUIREMENTS], check=True)
    out = subprocess.run(
        [py, "-c", "import numpy, ezdxf, sysconfig; print(numpy.__version__); print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    assert int(out[0].split(".")[0]) < 2, f"the FreeCAD venv has numpy {out[0]}: delete {VENV}"
    return out[1]


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONPATH"] = os.pathsep.join([_venv_site_packages(), REPO])
    env["RREO_FC_HERE"] = HERE
    env["HOME"] = env.get("RREO_FC_HOME", env.get("HOME", "/tmp"))
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def freecadcmd():
    if not os.path.exists(FREECAD_PYTHON):
        _need("no-such-freecad")
    return _need("freecadcmd")


def test_headless_suite_in_freecadcmd(freecadcmd, tmp_path):
    result = tmp_path / "result.txt"
    env = _env(RREO_FC_RESULT=str(result), RREO_FC_TESTS="test_headless,test_marks_fc,test_cuts_fc", RREO_FC_HOME=str(tmp_path))
    proc = subprocess.run(
        [freecadcmd, os.path.join(HERE, "run_tests.py")], env=env, capture_output=True, text=True, timeout=600
    )
    report = result.read_text() if result.exists() else "(no report)\n" + proc.stdout[-3000:] + proc.stderr[-3000:]
    assert proc.returncode == 0 and "RREO_RESULT OK" in report, report


def _gui(script, tmp_path, min_bytes=5000):
    """Run a GUI script of tests/freecad under Xvfb; its JSON report (checked ok) and screenshot."""
    freecad = _need("freecad")
    xvfb = _need("xvfb-run")
    result, shot = tmp_path / "gui.json", tmp_path / "screenshot.png"
    env = _env(
        RREO_FC_RESULT=str(result), RREO_FC_SHOT=str(shot), QTWEBENGINE_DISABLE_SANDBOX="1", RREO_FC_HOME=str(tmp_path)
    )
    cmd = [xvfb, "-a", "-s", "-screen 0 1600x1000x24", freecad, os.path.join(HERE, script), "-M", REPO]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert result.exists(), "FreeCAD wrote no result:\n" + proc.stdout[-3000:] + proc.stderr[-3000:]
    report = json.loads(result.read_text())
    assert proc.returncode == 0 and report["ok"], json.dumps(report, indent=1)
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > min_bytes
    return report


def test_gui_flatten_command_under_xvfb(freecadcmd, tmp_path):
    _gui("gui_script.py", tmp_path)


def test_gui_one_solve_per_change_under_xvfb(freecadcmd, tmp_path):
    solves = _gui("gui_solves.py", tmp_path)["solves"]
    changes = {"Flatten (preview)", "edit, change PoissonRatio, OK"}
    assert solves == {k: (1 if k in changes else 0) for k in solves} and len(solves) == 7, solves


def test_gui_cuts_a_sphere_under_max_strain_and_a_wall_at_a_picked_edge_under_xvfb(freecadcmd, tmp_path):
    report = _gui("gui_cuts.py", tmp_path)
    assert report["sphere"]["stop"] == "reached" and report["sphere"]["cuts"] >= 5, report["sphere"]
