"""GUI test, run by ``freecad`` under Xvfb (see ``tests/test_freecad.py``).

Activates the workbench, selects a face, runs ``RREO_Flatten``, accepts the task panel,
checks the created objects and Undo, and saves a screenshot of the 3D view (and one of the
whole window with the task panel, ``<shot>_window.png``).  The event
loop starts after this script, so the work is deferred with a timer; the result goes to
``RREO_FC_RESULT`` (JSON) and the process ends with ``os._exit``.

Environment: ``RREO_FC_RESULT`` (JSON output), ``RREO_FC_SHOT`` (PNG path).
"""

import json
import math
import os
import traceback

import FreeCAD as App
import FreeCADGui as Gui
from PySide import QtCore

RESULT = os.environ["RREO_FC_RESULT"]
SHOT = os.environ["RREO_FC_SHOT"]


def check(cond, what, report):
    report["checks"].append([what, bool(cond)])
    if not cond:
        raise AssertionError(what)


def run():
    report = {"checks": [], "ok": False}
    try:
        Gui.activateWorkbench("RreoWorkbench")
        check(Gui.activeWorkbench().name() == "RreoWorkbench", "workbench active", report)
        doc = App.newDocument("rreo_gui")
        cyl = doc.addObject("Part::Cylinder", "Cylinder")
        cyl.Radius, cyl.Height, cyl.Angle = 20.0, 40.0, 150.0
        doc.recompute()
        Gui.SendMsgToActiveView("ViewFit")
        from freecad_workbench import commands, taskpanel

        Gui.Selection.clearSelection()
        check(not commands.FlattenCommand().IsActive(), "Flatten inactive without a face selected", report)
        Gui.Selection.addSelection(doc.Name, cyl.Name, "Face1")
        check(commands.FlattenCommand().IsActive(), "Flatten active with a face selected", report)
        Gui.runCommand("RREO_Flatten")
        panel = taskpanel.ACTIVE
        check(panel is not None, "task panel shown", report)
        panel.set("Deflection", 0.01)
        check(panel.preview(), "preview computed", report)
        # the whole window with the task panel, for a person to look at (fields, units, metrics)
        Gui.updateGui()
        window_shot = os.path.splitext(SHOT)[0] + "_window.png"
        check(Gui.getMainWindow().grab().save(window_shot), "window screenshot written", report)
        check(panel.accept(), "task panel accepted", report)
        blanks = [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == "FlatBlank"]
        check(len(blanks) == 1, "one FlatBlank created", report)
        b = blanks[0]
        sizes = sorted([b.Shape.BoundBox.XLength, b.Shape.BoundBox.YLength])
        report["blank_size"] = sizes
        check(abs(sizes[1] - 2 * math.pi * 20 * 150 / 360) < 0.05 and abs(sizes[0] - 40) < 0.05, "exact development", report)
        check(b.Sketch is not None and len(b.Sketch.Geometry) >= 4, "sketch filled", report)
        check(abs(b.Deflection.Value - 0.01) < 1e-12, "panel value applied", report)
        check("Flatten faces" in doc.UndoNames, "one undo step named 'Flatten faces'", report)
        name = b.Name
        doc.undo()
        check(doc.getObject(name) is None, "undo removes the blank", report)
        doc.redo()
        b = doc.getObject(name)
        check(b is not None, "redo restores the blank", report)
        doc.recompute()
        b.ViewObject.StrainColors = True
        cyl.ViewObject.Transparency = 60
        view = Gui.ActiveDocument.ActiveView
        view.viewIsometric()
        view.fitAll()
        Gui.updateGui()
        view.saveImage(SHOT, 1200, 800, "White")
        check(os.path.getsize(SHOT) > 5000, "screenshot written", report)  # an empty view is ~3 kB
        report["ok"] = True
    except Exception:
        report["error"] = traceback.format_exc()
    with open(RESULT, "w") as fh:
        json.dump(report, fh, indent=1)
    os._exit(0 if report["ok"] else 1)


QtCore.QTimer.singleShot(1500, run)
