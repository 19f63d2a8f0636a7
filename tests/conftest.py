"""pytest configuration: FreeCAD's own unittest modules run inside freecadcmd (tests/test_freecad.py)."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

# tests/freecad/* import FreeCAD: they are run by tests/test_freecad.py through freecadcmd
collect_ignore_glob = ["freecad/*"]
