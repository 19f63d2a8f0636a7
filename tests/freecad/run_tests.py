"""Run unittest modules inside ``freecadcmd`` (or ``freecad``) and write the report to a file.

FreeCAD's command line swallows exit codes of uncaught exceptions, prints a banner on
stdout and opens extra arguments as files, so everything is passed by environment:

- ``RREO_FC_TESTS``: comma-separated module names in this folder (default ``test_headless``);
- ``RREO_FC_RESULT``: file that receives the unittest report (required);
- ``RREO_FC_HERE``: this folder.

The process exits with status 0 only when every test passed.
"""

import os
import sys
import traceback
import unittest

#: This folder (FreeCAD does not always set ``__file__`` for the script it runs).
HERE = os.environ.get("RREO_FC_HERE") or os.path.dirname(os.path.abspath(__file__))


def main():
    result_path = os.environ["RREO_FC_RESULT"]
    with open(result_path, "w") as out:
        try:
            sys.path.insert(0, HERE)
            names = [n for n in os.environ.get("RREO_FC_TESTS", "test_headless").split(",") if n]
            suite = unittest.defaultTestLoader.loadTestsFromNames(names)
            res = unittest.TextTestRunner(stream=out, verbosity=2).run(suite)
            ok = res.wasSuccessful() and res.testsRun > 0
            out.write(f"\nRREO_RESULT {'OK' if ok else 'FAILED'} ran={res.testsRun}\n")
        except BaseException:
            out.write(traceback.format_exc())
            ok = False
        out.flush()
    os._exit(0 if ok else 1)


main()
