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
    """Recompute a blank and its document; raise the engine's error instead of a silent mark."""
    doc = blank.Document
    doc.recompute()
    if "Invalid" in blank.State or blank.Shape.isNull():
        # re-run to surface the typed error (FreeCAD only logs exceptions from execute)
        blank.Proxy.execute(blank)
    return blank


def report_error(title, exc):
    """Show an error in the report view and in a dialog (never only a console traceback)."""
    import FreeCAD as App

    App.Console.PrintError(f"{title}: {exc}\n")
    if App.GuiUp:
        import FreeCADGui as Gui
        from PySide2 import QtWidgets

        QtWidgets.QMessageBox.critical(Gui.getMainWindow(), title, str(exc))
