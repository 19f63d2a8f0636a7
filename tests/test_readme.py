"""The README's examples run (issue 18: its ``b.to_cq().extrude(2.0)`` failed for months).

- Every ```` ```python ```` block runs, in the order of the README, in one fresh folder that holds
  the files the examples name (``part.obj``, ``part.stl``, ``part.k``, ``part.step``, ...), made from
  the built-in sample, the real data and CadQuery.  A block that needs CadQuery or FreeCAD skips
  with a visible reason when they are absent.  A block preceded by ``<!-- readme-test: skip REASON -->``
  is skipped with that reason (for an example that needs what a test cannot have).
- Every ```` ```sh ```` line that calls ``rreo`` is a synopsis: each flag it shows must be a flag of
  that command and each ``a|b|c`` choice list must be what the command accepts; ``rreo --version``
  and the ``--help`` of each command shown run for real.  ``bash tools/...`` lines set up a machine
  (a virtual environment, apt): they are not run here, and the reason is printed.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
REAL = ROOT / ".." / "shared" / "data" / "real"

_FENCE = re.compile(r"(?:<!--\s*readme-test:\s*skip\s*(?P<why>[^>]*?)\s*-->\s*\n)?^```(?P<lang>\w*)[^\n]*\n(?P<body>.*?)^```",
                    re.M | re.S)


def blocks(lang):
    """(line number, code, skip reason or None) of the README's fenced blocks in ``lang``."""
    text = README.read_text(encoding="utf-8")
    out = []
    for m in _FENCE.finditer(text):
        if m.group("lang") == lang:
            out.append((text.count("\n", 0, m.start("body")) + 1, m.group("body"), m.group("why")))
    return out


def _has(module):
    try:
        __import__(module)
    except ImportError:
        return False
    return True


def _fixtures(folder: Path):
    """The files the examples name, made in ``folder``."""
    from rreo_core.formats.meshfiles import read_mesh, write_mesh
    from rreo_core.samples import FORMED_PANEL

    shutil.copy(FORMED_PANEL, folder / "part.obj")
    m = read_mesh(FORMED_PANEL)
    write_mesh(folder / "part.stl", m.vertices, m.triangles, m.quads)
    write_mesh(folder / "part.ply", m.vertices, m.triangles, m.quads)
    if (REAL / "dynaexamples__recliner_bracket.k").is_file():
        shutil.copy(REAL / "dynaexamples__recliner_bracket.k", folder / "part.k")
    else:  # the sample as an LS-DYNA deck, fixed columns
        lines = ["*KEYWORD", "*NODE"] + [f"{i + 1:8d}{x:16.8f}{y:16.8f}{z:16.8f}" for i, (x, y, z) in enumerate(m.vertices)]
        lines += ["*ELEMENT_SHELL"]
        quads = np.concatenate([m.quads, np.column_stack([m.triangles, m.triangles[:, 2]])]) + 1
        lines += [f"{e + 1:8d}{1:8d}" + "".join(f"{int(k):8d}" for k in q) for e, q in enumerate(quads)]
        (folder / "part.k").write_text("\n".join(lines + ["*END"]) + "\n")
    if _has("cadquery"):
        import cadquery as cq
        from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism
        from OCP.gp import gp_Vec

        # a bent sheet: a flat flange and the quarter cylinder of its bend, faces 1 and 2
        wire = cq.Workplane("XZ").moveTo(-40, 0).lineTo(0, 0).radiusArc((20, 20), -20).wire().val()
        shell = BRepPrimAPI_MakePrism(wire.wrapped, gp_Vec(0, 30, 0)).Shape()
        cq.exporters.export(cq.Shape.cast(shell), str(folder / "part.step"))


def _needs(code):
    """Why a block cannot run here, or None."""
    if ("cadquery" in code or "rreo_core.cad" in code or ".step" in code) and not _has("cadquery"):
        return "needs CadQuery/OCP (pip install 'rreo[cad]'), not installed"
    if "import FreeCAD" in code and not _has("FreeCAD"):
        return "needs FreeCAD (run inside freecadcmd), not importable here"
    return None


PY_BLOCKS = blocks("python")


def test_the_readme_has_python_examples():
    assert PY_BLOCKS, "README.md lost its Python examples"


@pytest.mark.parametrize("line, code, why", PY_BLOCKS, ids=[f"README.md:{b[0]}" for b in PY_BLOCKS])
def test_python_example_runs(tmp_path, monkeypatch, line, code, why):
    if why:
        pytest.skip(f"README.md:{line}: {why}")
    need = _needs(code)
    if need:
        pytest.skip(f"README.md:{line}: {need}")
    _fixtures(tmp_path)
    monkeypatch.chdir(tmp_path)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, f"README.md:{line} failed:\n{r.stderr[-3000:]}"
    # what the examples write is really there and readable
    for out in re.findall(r"""["']([\w.-]+\.(?:dxf|svg|json|obj))["']""", code):
        if out.startswith("part."):
            continue  # an input
        p = tmp_path / out
        assert p.is_file() and p.stat().st_size > 0, f"README.md:{line} did not write {out}"
        if out.endswith(".dxf"):
            import ezdxf

            assert len(ezdxf.readfile(p).modelspace()) > 0


def _sh_lines():
    out = []
    for line, body, why in blocks("sh"):
        text = re.sub(r"\\\n", " ", body)
        joined = []
        for ln in text.splitlines():  # continuation lines of a synopsis start with blanks
            if ln.startswith((" ", "\t")) and joined:
                joined[-1] += " " + ln.strip()
            else:
                joined.append(ln)
        out += [(line, ln.split("#")[0].strip(), why) for ln in joined if ln.strip()]
    return out


SH_LINES = _sh_lines()


def _parser_of(command):
    from rreo_core.cli import build_parser

    p = build_parser()
    sub = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction")
    return sub.choices[command]


@pytest.mark.parametrize("line, text, why", SH_LINES, ids=[f"README.md:{b[0]}:{b[1][:30]}" for b in SH_LINES])
def test_shell_line_matches_the_command(line, text, why):
    if why:
        pytest.skip(f"README.md:{line}: {why}")
    words = text.split()
    if words[0] == "bash":
        pytest.skip(f"README.md:{line}: '{text}' sets up a machine (virtual environment, apt): not run by the tests")
    assert words[0] == "rreo", f"README.md:{line}: a shell example that is neither rreo nor a setup script: {text}"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    if words[1].startswith("--"):  # rreo --version | --help
        for flag in re.findall(r"--[\w-]+", text):
            r = subprocess.run([sys.executable, "-m", "rreo_core.cli", flag], capture_output=True, text=True, env=env)
            assert r.returncode == 0, f"README.md:{line}: rreo {flag}: {r.stderr}"
        return
    parser = _parser_of(words[1])
    by_flag = {s: a for a in parser._actions for s in a.option_strings}
    for m in re.finditer(r"(--[\w-]+)(?:\|(--[\w-]+))?(?:[ =]([\w.]+(?:\|[\w.]+)+))?", text):
        for flag in filter(None, m.groups()[:2]):
            assert flag in by_flag or flag.replace("--no-", "--") in by_flag, \
                f"README.md:{line}: rreo {words[1]} has no flag {flag}"
        action = by_flag.get(m.group(1))
        if m.group(3) and action is not None and action.choices:
            shown = set(m.group(3).split("|"))
            assert shown <= set(map(str, action.choices)), \
                f"README.md:{line}: {m.group(1)} shows {sorted(shown)}, accepts {sorted(action.choices)}"
    r = subprocess.run([sys.executable, "-m", "rreo_core.cli", words[1], "--help"], capture_output=True, text=True,
                       env=env)
    assert r.returncode == 0 and "usage" in r.stdout
