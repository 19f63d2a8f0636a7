"""Toolbar/menu commands of the workbench (GUI only; imported in ``Initialize()``)."""

from __future__ import annotations

import FreeCAD as App
import FreeCADGui as Gui

from .common import icon, report_error

COMMAND_NAMES = ["RREO_Flatten", "RREO_ExportDXF"]


def selected_faces():
    """``[(obj, ["Face1", ...]), ...]`` of the current selection (faces only)."""
    out = []
    for sel in Gui.Selection.getSelectionEx():  # one iteration per selected object
        faces = [n for n in sel.SubElementNames if n.startswith("Face")]
        if faces:
            out.append((sel.Object, faces))
    return out


def selected_blanks():
    return [o for o in Gui.Selection.getSelection() if type(getattr(o, "Proxy", None)).__name__ == "FlatBlank"]


class _Command:
    """Data-only subclasses set NAME, MENU, TIP."""

    NAME = MENU = TIP = ""

    def GetResources(self):
        return {"Pixmap": icon(self.NAME), "MenuText": self.MENU, "ToolTip": self.TIP}


class FlattenCommand(_Command):
    NAME = "RREO_Flatten"
    MENU = "Flatten faces"
    TIP = "Develop the selected faces into a parametric flat blank (select one or more faces)"

    def IsActive(self):
        # cheap: only looks at the selection's sub-element names
        if App.ActiveDocument is None:
            return False
        return any(n.startswith("Face") for s in Gui.Selection.getSelectionEx() for n in s.SubElementNames)

    def Activated(self):
        from . import feature
        from .taskpanel import FlattenTaskPanel

        source = selected_faces()
        if not source:
            report_error("Flatten faces", "select one or more faces first")
            return
        try:
            FlattenTaskPanel.start_new(source, feature.create)
        except Exception as exc:  # shown to the user, the transaction is aborted by the panel
            report_error("Flatten faces", exc)


class ExportDxfCommand(_Command):
    NAME = "RREO_ExportDXF"
    MENU = "Export blank to DXF"
    TIP = "Write the selected blank(s) to a DXF file (mm, closed polylines on CUT_OUTER/CUT_INNER)"

    def IsActive(self):
        return bool(App.ActiveDocument is not None and selected_blanks())

    def Activated(self):
        from PySide2 import QtWidgets

        from . import export_dxf

        blanks = selected_blanks()
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            Gui.getMainWindow(), "Export blank to DXF", blanks[0].Label + ".dxf", "DXF (*.dxf)"
        )
        if not path:
            return
        try:
            summary = export_dxf(blanks, path)
            App.Console.PrintMessage(
                f"RREO: wrote {path}: {summary['n_outer']} outer and {summary['n_inner']} inner loops, "
                f"area {summary['blank_area']:.2f} mm^2\n"
            )
        except Exception as exc:
            report_error("Export blank to DXF", exc)


def register():
    """Add the commands to FreeCAD (idempotent)."""
    for cls in (FlattenCommand, ExportDxfCommand):  # one iteration per command
        Gui.addCommand(cls.NAME, cls())
