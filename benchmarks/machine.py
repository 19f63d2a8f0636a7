"""Print the machine and software the benchmarks ran on, as a Markdown list."""

from __future__ import annotations

import datetime
import os
import platform
import subprocess

import benchlib as B


def _lscpu(field: str) -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return "?"
    for line in out.splitlines():
        if line.startswith(field + ":"):
            return line.split(":", 1)[1].strip()
    return "?"


def _ram_gb() -> str:
    try:
        with open("/proc/meminfo") as fh:
            kb = int(next(ln for ln in fh if ln.startswith("MemTotal")).split()[1])
        return f"{kb / 1024 ** 2:.1f} GiB"
    except (OSError, StopIteration, ValueError):
        return "?"


def _git() -> str:
    def run(*args):
        return subprocess.run(["git", *args], capture_output=True, text=True, cwd=B.REPO).stdout.strip()

    head = run("rev-parse", "--short", "HEAD")
    dirty = run("status", "--porcelain", "--", "rreo_core")
    return head + (" + uncommitted changes in rreo_core" if dirty else "")


def main():
    v = B.versions()
    fc = B.have_freecad()
    lines = [
        f"- date: {datetime.datetime.now().strftime('%Y-%m-%d %H:%M')}; rreo commit {_git()}",
        f"- CPU: {_lscpu('Model name')}, {_lscpu('CPU(s)')} cores ({_lscpu('Thread(s) per core')} thread per core), "
        f"{_lscpu('Hypervisor vendor')} VM; RAM {_ram_gb()}; load average at start {os.getloadavg()[0]:.2f}",
        f"- {platform.platform()}; Python {v['python']}, numpy {v['numpy']}, scipy {v['scipy']}",
        f"- sparse SPD backend (`rreo_core.numerics.linalg.backend_name()`): **{v['backend']}**"
        + (f" (forced by RREO_SOLVER={v['RREO_SOLVER']})" if v["RREO_SOLVER"] else "")
        + f"; scikit-sparse {v['scikit-sparse']}",
        f"- peers: libigl {v['libigl']} (pip); FreeCAD flatmesh via `freecadcmd`: {'yes' if fc else 'not installed'}; "
        f"cadquery {v['cadquery']}; matplotlib {v['matplotlib']}",
    ]
    print("\n".join(lines))


if __name__ == "__main__":
    main()
