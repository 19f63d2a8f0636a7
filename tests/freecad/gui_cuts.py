"""GUI trial of cuts (issue 22), run by ``freecad`` under Xvfb as a new user would work.

A Part::Sphere: select its face, Flatten, set MaxStrain 0.05 in the task panel, Preview, OK: the
blank comes cut, its lips drawn.  A cylinder wall of two half faces: select both, Flatten, select one
of its straight edges in the 3D view and press "Use selected edges": the blank is the wall's
rectangle.  Screenshots of the 3D view and of the window
with the panel go next to ``RREO_FC_SHOT`` (``<shot>`` (the sphere's blank), ``<shot>_sphere_window.png``,
``<shot>_seam_window.png``); the report to ``RREO_FC_RESULT`` (JSON).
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


def shot(name):
    return os.path.splitext(SHOT)[0] + f"_{name}.png"


def run():
    report = {"checks": [], "ok": False}
    try:
        Gui.activateWorkbench("RreoWorkbench")
        from freecad_workbench import taskpanel

        doc = App.newDocument("rreo_cuts")
        ball = doc.addObject("Part::Sphere", "Sphere")
        ball.Radius = 50.0
        doc.recompute()
        Gui.SendMsgToActiveView("ViewFit")
        Gui.Selection.clearSelection()
        Gui.Selection.addSelection(doc.Name, ball.Name, "Face1")
        Gui.runCommand("RREO_Flatten")
        panel = taskpanel.ACTIVE
        check(panel is not None, "task panel shown", report)
        report["first_preview_error"] = panel.last_error  # without MaxStrain: refused, in words
        check("MaxStrain" in panel.last_error, "a closed sphere without MaxStrain is refused naming MaxStrain", report)
        panel.set("MaxStrain", 0.05)
        check(panel.preview(), "preview with MaxStrain 0.05 computed", report)
        Gui.updateGui()
        Gui.getMainWindow().grab().save(shot("sphere_window"))
        check(panel.accept(), "task panel accepted", report)
        b = [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == "FlatBlank"][0]
        eng = b.Proxy.engine_blank
        report["sphere"] = {"status": b.Status, "max_strain": b.MaxAreaStrain, "elements": b.Elements,
                            "cuts": len(eng.info.get("cuts", [])), "stop": eng.info.get("relief_stop_reason"),
                            "warnings": list(b.Warnings)}
        check(eng.info.get("relief_stop_reason") == "reached", "the limit is met", report)
        ball.ViewObject.Visibility = False
        view = Gui.ActiveDocument.ActiveView
        view.viewTop()
        view.fitAll()
        Gui.updateGui()
        view.saveImage(SHOT, 1200, 900, "White")
        # a seam edge picked on a cylinder wall of two half faces
        import Part

        half = Part.makeCylinder(20, 30, App.Vector(), App.Vector(0, 0, 1), 180).Faces[0]
        other = half.copy()
        other.rotate(App.Vector(), App.Vector(0, 0, 1), 180)
        shell = Part.Shell([half, other])
        shell.sewShape()
        wall = doc.addObject("Part::Feature", "Wall")
        wall.Shape = shell
        wall.Placement.Base = App.Vector(0, 200, 0)
        doc.recompute()
        Gui.Selection.clearSelection()
        Gui.Selection.addSelection(doc.Name, wall.Name, "Face1")
        Gui.Selection.addSelection(doc.Name, wall.Name, "Face2")
        Gui.runCommand("RREO_Flatten")
        panel = taskpanel.ACTIVE
        line = next(f"Edge{i + 1}" for i, e in enumerate(wall.Shape.Edges) if e.Curve.TypeId == "Part::GeomLine")
        Gui.Selection.clearSelection()
        Gui.Selection.addSelection(doc.Name, wall.Name, line)
        check(panel.pick_seam_edges(), "the picked edge is taken as a seam", report)
        report["seam_label"] = panel.seam_label.text()
        check(panel.preview(), "preview with the seam edge", report)
        Gui.updateGui()
        Gui.getMainWindow().grab().save(shot("seam_window"))
        check(panel.accept(), "seam panel accepted", report)
        w = [o for o in doc.Objects if type(getattr(o, "Proxy", None)).__name__ == "FlatBlank"][-1]
        sizes = sorted([w.Shape.BoundBox.XLength, w.Shape.BoundBox.YLength])
        report["wall_size"] = sizes
        check(abs(sizes[0] - 30) < 0.05 and abs(sizes[1] - 2 * math.pi * 20) < 0.5, "the wall's rectangle", report)
        report["ok"] = True
    except Exception:
        report["error"] = traceback.format_exc()
    with open(RESULT, "w") as fh:
        json.dump(report, fh, indent=1)
    os._exit(0 if report["ok"] else 1)


QtCore.QTimer.singleShot(1500, run)
