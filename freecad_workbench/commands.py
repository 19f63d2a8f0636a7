"""Toolbar, menu and context-menu commands of the workbench (GUI only; imported in ``Initialize()``).

Command texts are marked with ``QT_TRANSLATE_NOOP`` in the command's own context (its name),
where FreeCAD looks them up; messages go through :func:`common.translate`.  ``lupdate`` reads
only plain calls: no translated text inside an f-string, no comma after a call's last argument.
"""

from __future__ import annotations

import functools

import FreeCAD as App
import FreeCADGui as Gui

from .common import QT_TRANSLATE_NOOP, dialog_folder, ezdxf_unavailable, icon, remember_folder, report_error, translate

COMMAND_NAMES = ["RREO_Flatten", "RREO_ExportDXF", "RREO_MapSketchBack"]
#: Title of the workbench's menu and toolbar.
MENU = QT_TRANSLATE_NOOP("Workbench", "&RREO")
TOOLBAR = QT_TRANSLATE_NOOP("Workbench", "RREO")


def selected_faces():
    """``[(obj, ["Face1", ...]), ...]`` of the current selection (faces only)."""
    out = []
    for sel in Gui.Selection.getSelectionEx():  # one iteration per selected object
        faces = [n for n in sel.SubElementNames if n.startswith("Face")]
        if faces:
            out.append((sel.Object, faces))
    return out


def selected_edges():
    """``[(obj, ("Edge1", ...)), ...]`` of the current selection (edges only): the seams of a new blank."""
    out = []
    for sel in Gui.Selection.getSelectionEx():  # one iteration per selected object
        edges = tuple(n for n in sel.SubElementNames if n.startswith("Edge"))
        if edges:
            out.append((sel.Object, edges))
    return out


def selected_blanks():
    return [o for o in Gui.Selection.getSelection() if type(getattr(o, "Proxy", None)).__name__ == "FlatBlank"]


def context_commands():
    """The commands the context menu offers for the current selection (cheap, like ``IsActive``)."""
    return [cmd.NAME for cmd in COMMANDS if cmd.IsActive()]


class _Command:
    """Data-only subclasses set NAME, MENU, TIP (marked for translation in their NAME context)."""

    NAME = MENU = TIP = ""

    def GetResources(self):
        return {"Pixmap": icon(self.NAME), "MenuText": self.MENU, "ToolTip": self.TIP}


class FlattenCommand(_Command):
    NAME = "RREO_Flatten"
    MENU = QT_TRANSLATE_NOOP("RREO_Flatten", "Flatten faces")
    TIP = QT_TRANSLATE_NOOP(
        "RREO_Flatten",
        "Develop the selected faces into a parametric flat blank with its Sketch.\n"
        "Select one or more faces (Ctrl+click, several objects are fine), then set the mesh and "
        "solver parameters in the task panel. Edges selected with the faces are the seams the blank "
        "is cut open along."
    )

    def IsActive(self):
        # cheap: only looks at the selection's sub-element names
        if App.ActiveDocument is None:
            return False
        return any(n.startswith("Face") for s in Gui.Selection.getSelectionEx() for n in s.SubElementNames)

    def Activated(self):
        from . import feature
        from .taskpanel import FlattenTaskPanel

        title = translate("RREO", "Flatten faces")
        source = selected_faces()
        if not source:
            report_error(title, translate("RREO", "select one or more faces first"))
            return
        seams = selected_edges()
        create = functools.partial(feature.create, SeamEdges=seams) if seams else feature.create
        try:
            FlattenTaskPanel.start_new(source, create)
        except Exception as exc:  # shown to the user, the transaction is aborted by the panel
            report_error(title, exc)


class ExportDxfCommand(_Command):
    NAME = "RREO_ExportDXF"
    MENU = QT_TRANSLATE_NOOP("RREO_ExportDXF", "Export blank to DXF")
    TIP = QT_TRANSLATE_NOOP(
        "RREO_ExportDXF",
        "Write the selected blank(s) to one DXF file: millimetres, closed polylines on CUT_OUTER / "
        "CUT_INNER; several blanks side by side, each labelled on layer MARK. Needs ezdxf."
    )

    def IsActive(self):
        return bool(App.ActiveDocument is not None and selected_blanks())

    def Activated(self):
        from PySide import QtGui  # FreeCAD's shim: PySide2 or PySide6, widgets inside QtGui

        from . import export_dxf

        title = translate("RREO", "Export blank to DXF")
        # before the file dialog: a user must not choose a file only to learn it cannot be written
        why = ezdxf_unavailable()
        if why:
            report_error(title, why)
            return
        blanks = selected_blanks()
        start = dialog_folder(blanks[0].Document)
        path, _ = QtGui.QFileDialog.getSaveFileName(
            Gui.getMainWindow(), title, f"{start}/{blanks[0].Label}.dxf", translate("RREO", "DXF drawing (*.dxf)")
        )
        if not path:
            return
        if not path.lower().endswith(".dxf"):  # Qt's own dialog keeps a name typed without the suffix
            path += ".dxf"
        remember_folder(path)
        try:
            summary = export_dxf(blanks, path)
        except Exception as exc:
            report_error(title, exc)
            return
        App.Console.PrintMessage(
            translate("RREO", "RREO: wrote {path}: {outer} outer and {inner} inner loops, area {area:.2f} mm^2").format(
                path=path, outer=summary["n_outer"], inner=summary["n_inner"], area=summary["blank_area"]
            )
            + "\n"
        )


class MapSketchBackCommand(_Command):
    NAME = "RREO_MapSketchBack"
    MENU = QT_TRANSLATE_NOOP("RREO_MapSketchBack", "Map sketch back to 3D")
    TIP = QT_TRANSLATE_NOOP(
        "RREO_MapSketchBack",
        "Map a sketch drawn on a flat blank back onto its 3D faces (trim lines designed in the flat).\n"
        "Select one flat blank and one sketch."
    )

    @staticmethod
    def _picked():
        sel = Gui.Selection.getSelection()
        blanks = [o for o in sel if type(getattr(o, "Proxy", None)).__name__ == "FlatBlank"]
        sketches = [o for o in sel if o.TypeId == "Sketcher::SketchObject"]
        return blanks, sketches

    def IsActive(self):
        blanks, sketches = self._picked()
        return len(blanks) == 1 and len(sketches) == 1

    def Activated(self):
        from .marks import map_sketch_back

        title = translate("RREO", "Map sketch back to 3D")
        blanks, sketches = self._picked()
        if len(blanks) != 1 or len(sketches) != 1:
            report_error(title, translate("RREO", "select one flat blank and one sketch drawn on it"))
            return
        try:
            feat = map_sketch_back(blanks[0], sketches[0])
        except Exception as exc:
            report_error(title, exc)
            return
        App.Console.PrintMessage(translate("RREO", "RREO: mapped {sketch} onto the 3D faces as {feat}").format(
            sketch=sketches[0].Label, feat=feat.Label) + "\n")


#: One instance of each command, in the order of :data:`COMMAND_NAMES`.
COMMANDS = [FlattenCommand(), ExportDxfCommand(), MapSketchBackCommand()]


def register():
    """Add the commands to FreeCAD (idempotent)."""
    for cmd in COMMANDS:  # one iteration per command
        Gui.addCommand(cmd.NAME, cmd)
