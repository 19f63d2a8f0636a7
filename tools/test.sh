#!/usr/bin/env bash
# Set up everything the tests need (pip extras + FreeCAD, Xvfb, LibreCAD via apt) and run the whole suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh test
# the venv first on PATH, as after activating it: the tests run the installed `rreo` command too
export PATH="$(pwd)/.venv/bin:$PATH"
exec .venv/bin/python -m pytest -q -p no:cacheprovider tests "$@"
