#!/usr/bin/env bash
# Set up rreo and flatten the built-in sample: writes rreo-demo/blank.dxf, report.png, metrics.json.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh core
.venv/bin/rreo demo -o rreo-demo
