"""The add-on's FreeCAD tests, for ``freecadcmd -t TestRreo`` (registered in Init.py).

They live in ``tests/freecad/`` beside the other suites; this module only puts them where
FreeCAD's test runner looks (a module on the Mod folder's path).
"""

import os
import sys

_HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "tests", "freecad")
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)

from test_conventions import *  # noqa: E402,F401,F403  (the test cases, for unittest's loader)
from test_cuts_fc import *  # noqa: E402,F401,F403
from test_headless import *  # noqa: E402,F401,F403
