"""Helpers of the add-on's FreeCAD tests (both ``TestRreo`` and ``TestRreoGui``)."""

import contextlib
import sys


@contextlib.contextmanager
def without_module(name):
    """Inside the block ``import name`` fails as for a package that is not installed.

    ``None`` in ``sys.modules`` is Python's own marker for that (ImportError on import); the
    module's previous state is restored afterwards.
    """
    saved = sys.modules.get(name)
    sys.modules[name] = None
    try:
        yield
    finally:
        if saved is None:
            del sys.modules[name]
        else:
            sys.modules[name] = saved
