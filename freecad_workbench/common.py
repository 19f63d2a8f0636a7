"""Helpers shared by the workbench's modules: icons, recompute, error reporting.

It imports nothing of the workbench (and FreeCAD only inside the functions), so every other
module may import it without making an import circle.
"""

from __future__ import annotations

import os

ICON_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "icons")
WORKBENCH_ICON = os.path.join(ICON_DIR, "rreo_workbench.svg")


def icon(name: str) -> str:
    """Absolute path of ``icons/<name>.svg``."""
    return os.path.join(ICON_DIR, name + ".svg")


def recompute_blank(blank):
    """Recompute a blank and its document; raise the engine's error of that recompute.

    The blank solves first when its inputs changed (``prepare``: outside the document's
    recompute, so its progress can be cancelled), then the document recomputes with the
    cached result.  A failure is raised from the cache, never by solving again.
    """
    proxy = blank.Proxy
    if hasattr(proxy, "prepare"):
        proxy.prepare(blank)
    blank.Document.recompute()
    error = getattr(proxy, "last_error", None)
    if error is not None:
        raise error
    return blank


def report_error(title, exc):
    """Show an error in the report view and in a dialog (never only a console traceback)."""
    import FreeCAD as App

    App.Console.PrintError(f"{title}: {exc}\n")
    if App.GuiUp:
        import FreeCADGui as Gui
        from PySide2 import QtWidgets

        QtWidgets.QMessageBox.critical(Gui.getMainWindow(), title, str(exc))
