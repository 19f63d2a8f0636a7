#!/usr/bin/env bash
# Set up rreo in ./.venv on Debian/Ubuntu (Python >= 3.10).
#   bash tools/setup.sh          core install (numpy, scipy, ezdxf, matplotlib)
#   bash tools/setup.sh test     + CAD extras, test tools, FreeCAD, Xvfb, LibreCAD (apt)
# Idempotent: re-running only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
what="${1:-core}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
PY="${PYTHON:-python3}"

apt_install() {
    local missing=()
    for p in "$@"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    if [ "${#missing[@]}" -gt 0 ]; then
        echo "setup: apt-get install ${missing[*]}" >&2
        $SUDO apt-get update -q >&2
        DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}" >&2
    fi
}

if ! "$PY" -c "import venv, ensurepip" 2>/dev/null; then
    apt_install python3-venv python3-pip
fi
if [ "$what" = "test" ]; then
    # FreeCAD (its own Python with Debian's numpy 1.24 and ezdxf), a virtual screen, two DXF consumers,
    # libGL for OCP/CadQuery, PDF rasteriser for the LibreCAD check, Qt's translation tools (the .qm
    # check, tools/translations.sh); SuiteSparse for CHOLMOD, whose
    # supernodal factorisation runs in BLAS: OpenBLAS (threaded), not Debian's reference BLAS
    apt_install freecad python3-ezdxf xvfb xauth librecad poppler-utils libgl1 libglu1-mesa libxcursor1 libxinerama1 libxft2 \
        libsuitesparse-dev libopenblas0-pthread build-essential qttools5-dev-tools pyside2-tools
fi
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --disable-pip-version-check --upgrade pip >&2
if [ "$what" = "test" ]; then
    .venv/bin/python -m pip install -q --disable-pip-version-check -e ".[all]" >&2
    # optional CHOLMOD backend (builds against Debian's SuiteSparse); scipy's SuperLU otherwise
    .venv/bin/python -c "import sksparse.cholmod" 2>/dev/null \
        || .venv/bin/python -m pip install -q --disable-pip-version-check "scikit-sparse==0.4.16" >&2 \
        || echo "setup: scikit-sparse did not build: the solver uses scipy's SuperLU" >&2
else
    .venv/bin/python -m pip install -q --disable-pip-version-check -e . >&2
fi
