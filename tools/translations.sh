#!/usr/bin/env bash
# Regenerate the workbench's translation files from the code, so that they never go stale.
#
#   bash tools/translations.sh          rreo.ts (every string marked with translate / QT_TRANSLATE_NOOP),
#                                       each rreo_<lang>.ts merged with it (new strings "unfinished",
#                                       translations kept, vanished ones dropped), each .qm compiled
#
# Needs pyside2-lupdate (Debian: pyside2-tools; it reads Python, Qt 5's lupdate does not), lconvert
# and lrelease (qttools5-dev-tools).  tests/test_addon_package.py fails when rreo.ts lacks a string
# of the code or a language file lacks a translation.
set -euo pipefail
cd "$(dirname "$0")/.."
DIR=freecad_workbench/translations
for tool in pyside2-lupdate lconvert lrelease; do
    command -v "$tool" >/dev/null || { echo "translations: $tool not found (apt-get install pyside2-tools qttools5-dev-tools)" >&2; exit 2; }
done
mapfile -t SOURCES < <(ls InitGui.py freecad_workbench/*.py)
mapfile -t LANGS < <(ls "$DIR"/rreo_*.ts 2>/dev/null || true)
pyside2-lupdate -noobsolete "${SOURCES[@]}" -ts "$DIR/rreo.ts" "${LANGS[@]}"
for ts in "$DIR/rreo.ts" "${LANGS[@]}"; do  # no line numbers: an edit elsewhere in a file changes no .ts
    lconvert -locations none -i "$ts" -o "$ts"
done
for ts in "${LANGS[@]}"; do  # one .qm per language, the file FreeCAD loads
    lrelease -silent "$ts" -qm "${ts%.ts}.qm"
done
