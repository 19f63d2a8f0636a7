"""GUI test of the solves per user action, run by ``freecad`` under Xvfb (``tests/test_freecad.py``).

Drives the real task panel and Sketcher edit mode on a cylinder face and counts the solves
of each action (``freecad_workbench.feature.SOLVES``): 1 for a change, 0 for everything
else.  Then shows the strain map and saves a screenshot.  Result: JSON in ``RREO_FC_RESULT``.
"""

import json
import os
import traceback

import FreeCAD as App
import FreeCADGui as Gui
from PySide import QtCore

RESULT = os.environ["RREO_FC_RESULT"]
SHOT = os.environ["RREO_FC_SHOT"]


def run():
    report = {"solves": {}, "checks": [], "ok": False}
    try:
        from freecad_workbench import feature, taskpanel

        def count(name, action):
            before = feature.SOLVES
            action()
            Gui.updateGui()
            report["solves"][name] = feature.SOLVES - before

        def check(cond, what):
            report["checks"].append([what, bool(cond)])
            if not cond:
                raise AssertionError(what)

        Gui.activateWorkbench("RreoWorkbench")
        doc = App.newDocument("rreo_solves")
        cyl = doc.addObject("Part::Cylinder", "Cylinder")
        cyl.Radius, cyl.Height, cyl.Angle = 20.0, 40.0, 150.0
        doc.recompute()
        Gui.Selection.addSelection(doc.Name, cyl.Name, "Face1")
        count("Flatten (preview)", lambda: Gui.runCommand("RREO_Flatten"))
        count("OK", lambda: taskpanel.ACTIVE.accept())
        b = [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == "FlatBlank"][0]
        count("edit the blank", lambda: Gui.ActiveDocument.setEdit(b, 0))
        check(taskpanel.ACTIVE is not None, "edit panel shown")
        count("Cancel", lambda: taskpanel.ACTIVE.reject())

        def sketch():
            Gui.ActiveDocument.setEdit(b.Sketch.Name)
            Gui.updateGui()
            Gui.ActiveDocument.resetEdit()
            doc.recompute()

        count("open and close the Sketch", sketch)
        check("Touched" not in b.State, "the blank is not touched by its Sketch")

        def change():
            Gui.ActiveDocument.setEdit(b, 0)
            taskpanel.ACTIVE.widgets["PoissonRatio"].setValue(0.35)
            taskpanel.ACTIVE.accept()

        count("edit, change PoissonRatio, OK", change)
        count("recompute the unchanged part", lambda: (cyl.touch(), doc.recompute()))
        check(abs(b.PoissonRatio - 0.35) < 1e-12, "the changed value is kept")
        check(b.Shape.BoundBox.XMin > cyl.Shape.BoundBox.XMax, "the blank lies beside its part")
        b.ViewObject.StrainColors = True
        Gui.updateGui()
        report["legend"] = b.ViewObject.StrainLegend
        check(b.ViewObject.StrainLegend.startswith("area strain"), "strain legend")
        view = Gui.ActiveDocument.ActiveView
        view.viewIsometric()
        view.fitAll()
        Gui.updateGui()
        view.saveImage(SHOT, 1200, 800, "White")
        report["ok"] = True
    except Exception:
        report["error"] = traceback.format_exc()
    with open(RESULT, "w") as fh:
        json.dump(report, fh, indent=1)
    os._exit(0 if report["ok"] else 1)


QtCore.QTimer.singleShot(1500, run)
