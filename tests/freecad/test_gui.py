"""GUI tests of the workbench, run inside ``freecad`` (``freecad -t TestRreoGui``, under Xvfb in CI).

Commands with icons and tooltips, the context menu, task-panel fields with units generated from
the option contract, quads offered only where they can be made, and the DXF export checking
ezdxf before its file dialog opens in the document's folder.
"""

import os
import tempfile
import unittest

import FreeCAD as App
import FreeCADGui as Gui
from PySide import QtCore, QtGui

from fchelpers import without_module
from freecad_workbench import common
from freecad_workbench.parameters import PARAMETERS

#: Chord deflection of the tests' blanks (mm): coarse, these tests are about the GUI.
DEFLECTION_MM = 0.05
#: How long a test waits for a modal dialog before giving up (ms).
MODAL_WAIT_MS = 200


def close_next_modal(seen, answer=None):
    """Record and close the next modal dialog (message box or file dialog) once it is up.

    A file dialog is answered with the file ``answer`` when given, else cancelled.
    """

    def grab():
        w = QtGui.QApplication.activeModalWidget()
        if w is None:
            QtCore.QTimer.singleShot(MODAL_WAIT_MS, grab)
            return
        seen.append({"class": type(w).__name__, "text": w.text() if hasattr(w, "text") else "",
                     "folder": w.directory().absolutePath() if hasattr(w, "directory") else None})
        if answer and isinstance(w, QtGui.QFileDialog):
            w.setDirectory(os.path.dirname(answer))
            w.selectFile(answer)
            edit = w.findChild(QtGui.QLineEdit)  # Qt's own dialog: what a user types is the name field
            if edit is not None:
                edit.setText(os.path.basename(answer))
            w.accept()
        else:
            w.reject()

    QtCore.QTimer.singleShot(MODAL_WAIT_MS, grab)


class GuiCase(unittest.TestCase):
    def setUp(self):
        Gui.activateWorkbench("RreoWorkbench")
        self.doc = App.newDocument("rreo_gui_test")
        self.tmp = tempfile.mkdtemp(prefix="rreo_gui_")
        c = self.doc.addObject("Part::Cylinder", "Cylinder")
        c.Radius, c.Height, c.Angle = 20.0, 40.0, 150.0
        self.doc.recompute()
        self.cyl = c

    def tearDown(self):
        from freecad_workbench import taskpanel

        if taskpanel.ACTIVE is not None:
            taskpanel.ACTIVE.reject()
        Gui.Selection.clearSelection()
        App.closeDocument(self.doc.Name)

    def select_face(self):
        Gui.Selection.clearSelection()
        Gui.Selection.addSelection(self.doc.Name, self.cyl.Name, "Face1")

    def open_panel(self):
        from freecad_workbench import taskpanel

        self.select_face()
        return taskpanel.FlattenTaskPanel.start_new([(self.cyl, ["Face1"])], _create)


def _create(source, doc):
    from freecad_workbench import feature

    return feature.create(source, doc=doc, Deflection=DEFLECTION_MM)


class TestCommands(GuiCase):
    def test_commands_have_icons_tooltips_and_menu_texts(self):
        from freecad_workbench import commands

        self.assertTrue(set(commands.COMMAND_NAMES) <= set(Gui.listCommands()))
        for cmd in commands.COMMANDS:  # each command
            res = cmd.GetResources()
            self.assertTrue(os.path.getsize(res["Pixmap"]) > 100, res["Pixmap"])
            self.assertTrue(res["MenuText"] and len(res["ToolTip"]) > len(res["MenuText"]))

    def test_context_menu_offers_what_applies_to_the_selection(self):
        from freecad_workbench import commands

        Gui.Selection.clearSelection()
        self.assertEqual(commands.context_commands(), [])
        self.select_face()
        self.assertEqual(commands.context_commands(), ["RREO_Flatten"])

    def test_right_click_in_the_tree_offers_flatten(self):
        self.select_face()
        tree = [t for t in Gui.getMainWindow().findChildren(QtGui.QTreeWidget) if t.isVisible()][0]
        seen = []

        def grab():
            menu = QtGui.QApplication.activePopupWidget()
            if menu is None:
                QtCore.QTimer.singleShot(MODAL_WAIT_MS, grab)
                return
            seen.extend(a.text() for a in menu.actions())
            menu.close()

        QtCore.QTimer.singleShot(MODAL_WAIT_MS, grab)
        pos = tree.viewport().rect().center()
        event = QtGui.QContextMenuEvent(QtGui.QContextMenuEvent.Mouse, pos, tree.viewport().mapToGlobal(pos))
        QtGui.QApplication.sendEvent(tree.viewport(), event)
        self.assertIn("Flatten faces", seen)


class TestTaskPanel(GuiCase):
    def test_fields_are_the_contract_s_with_units_on_lengths(self):
        panel = self.open_panel()
        self.assertEqual(set(panel.widgets), {p.name for p in PARAMETERS})
        for p in PARAMETERS:  # each field
            w = panel.widgets[p.name]
            self.assertTrue(w.toolTip(), p.name)
            if p.type == "App::PropertyLength":
                self.assertEqual(w.metaObject().className(), "Gui::QuantitySpinBox", p.name)
                shown = App.Units.Quantity(w.text()).getValueAs("mm")  # in the user's unit schema
                self.assertAlmostEqual(float(shown), getattr(panel.obj, p.name).Value, delta=0.01 * shown + 1e-12)
        self.assertEqual(panel.widgets["Tolerance"].text(), "1e-09")  # not 0.000000001000
        panel.set("Tolerance", 2.5e-10)
        self.assertEqual(panel.field("Tolerance"), 2.5e-10)
        labels = {panel.form.layout().labelForField(w).text(): n for n, w in panel.widgets.items()}
        self.assertEqual(labels["Deflection (0 = auto)"], "Deflection")
        self.assertEqual(labels["Element size (0 = auto)"], "ElementSize")
        panel.set("Deflection", 0.02)
        self.assertAlmostEqual(panel.field("Deflection"), 0.02)
        self.assertTrue(panel.preview())
        self.assertAlmostEqual(panel.obj.Deflection.Value, 0.02)
        self.assertEqual(panel.obj.Tolerance, 2.5e-10)

    def test_quads_are_offered_only_where_they_can_be_made(self):
        panel = self.open_panel()
        box = panel.widgets["ElementType"]
        items = [box.itemText(i) for i in range(box.count())]
        why = common.quads_unavailable()
        if why:
            self.assertEqual(items, ["Triangles"])
            self.assertIn(why, box.toolTip())
        else:
            self.assertEqual(items, ["Triangles", "Quads"])


class TestExport(GuiCase):
    def setUp(self):
        super().setUp()
        self.param = App.ParamGet(common.GENERAL_PREFERENCES)
        self.saved_folder = self.param.GetString("FileOpenSavePath")

    def tearDown(self):
        self.param.SetString("FileOpenSavePath", self.saved_folder)
        super().tearDown()

    def blank(self):
        import freecad_workbench as rw

        b = rw.flatten_faces(self.cyl, ["Face1"], Deflection=DEFLECTION_MM, with_sketch=False)
        Gui.Selection.clearSelection()
        Gui.Selection.addSelection(b)
        return b

    def test_without_ezdxf_the_hint_comes_before_any_file_dialog(self):
        self.blank()
        seen = []
        with without_module("ezdxf"):
            close_next_modal(seen)
            Gui.runCommand("RREO_ExportDXF")
        self.assertEqual([s["class"] for s in seen], ["QMessageBox"])
        self.assertIn("--no-deps", seen[0]["text"])

    def test_file_dialog_opens_in_the_document_s_folder_and_writes_the_dxf(self):
        try:
            import ezdxf
        except ImportError:
            self.skipTest("ezdxf is not installed in this FreeCAD")
        self.doc.saveAs(os.path.join(self.tmp, "part.FCStd"))
        b = self.blank()
        seen = []
        close_next_modal(seen, answer=os.path.join(self.tmp, "flat"))  # typed without the suffix
        Gui.runCommand("RREO_ExportDXF")
        self.assertEqual(len(seen), 1)
        self.assertEqual(os.path.realpath(seen[0]["folder"]), os.path.realpath(self.tmp))
        polys = ezdxf.readfile(os.path.join(self.tmp, "flat.dxf")).modelspace().query("LWPOLYLINE")
        self.assertEqual(len(polys), len(b.Shape.Wires))
        other = App.newDocument("rreo_unsaved")
        try:
            self.assertEqual(common.dialog_folder(other), self.tmp)  # remembered as FreeCAD's last folder
        finally:
            App.closeDocument(other.Name)


class TestMarksOnTheBlank(GuiCase):
    def test_bend_lines_and_the_hole_centre_are_drawn_over_the_blank_in_their_colours(self):
        import Part

        from freecad_workbench import feature
        from freecad_workbench.viewprovider import MARK_COLOURS, OTHER_MARK_COLOUR

        box = Part.makeBox(100, 60, 40)
        edge = next(e for e in box.Edges if abs(e.BoundBox.ZMin - 40) < 1e-9 and abs(e.BoundBox.YMin - 60) < 1e-9)
        shape = box.makeFillet(10, [edge]).cut(Part.makeCylinder(4, 100, App.Vector(30, 25, -10)))
        part = self.doc.addObject("Part::Feature", "Bent")
        part.Shape = shape
        self.doc.recompute()
        names = [f"Face{i + 1}" for i, f in enumerate(shape.Faces)
                 if (f.Surface.TypeId == "Part::GeomCylinder" and abs(f.Surface.Radius - 10) < 1e-9)
                 or (f.Surface.TypeId == "Part::GeomPlane"
                     and (abs(f.CenterOfMass.z - 40) < 1e-6 or abs(f.CenterOfMass.y - 60) < 1e-6))]
        blank = feature.create([(part, names)], doc=self.doc)
        self.doc.recompute()
        vp = blank.ViewObject.Proxy
        self.assertEqual(vp.marks_switch.whichChild.getValue(), 0)
        sep = vp.marks_switch.getChild(0)
        kinds = sorted(m.kind for m in blank.Proxy.loaded(blank).marks)
        self.assertEqual(kinds, ["bend", "bend", "point"])
        nodes = [sep.getChild(i) for i in range(sep.getNumChildren())]
        lines = [n for n in nodes if n.getTypeId().getName() == "LineSet"]
        points = [n for n in nodes if n.getTypeId().getName() == "PointSet"]
        self.assertEqual(len(lines), 1)
        self.assertEqual(len(points), 1)
        self.assertEqual(lines[0].numVertices.getNum(), 2)  # the two bend lines
        mats = [n for n in nodes if n.getTypeId().getName() == "Material"]
        bend = [tuple(round(c, 3) for c in mats[0].diffuseColor[i].getValue()) for i in range(2)]
        self.assertEqual(bend, [tuple(round(c, 3) for c in MARK_COLOURS["bend"])] * 2)
        dot = tuple(round(c, 3) for c in mats[1].diffuseColor[0].getValue())
        self.assertEqual(dot, tuple(round(c, 3) for c in OTHER_MARK_COLOUR))



class TestTranslations(GuiCase):
    """The shipped German translation, loaded FreeCAD's way (``addLanguagePath`` in InitGui.py)."""

    def setUp(self):
        super().setUp()
        lang, known = Gui.getLocale(), Gui.supportedLocales()  # {"German": "de", ...}
        # the language to come back to ("C" without a locale, which FreeCAD shows in English)
        self.language = lang if lang in known or lang in known.values() else "English"

    def tearDown(self):
        self.speak(self.language)
        super().tearDown()

    @staticmethod
    def speak(language):
        """Switch FreeCAD's language, as its preferences do, and let the widgets retranslate."""
        Gui.setLocale(language)
        QtGui.QApplication.processEvents()  # Qt posts the LanguageChange events

    def test_german_translates_commands_panel_rows_and_messages_and_english_comes_back(self):
        from freecad_workbench import commands, taskpanel

        self.speak("German")  # finds rreo_de.qm in the folder InitGui.py added
        self.assertEqual(App.Qt.translate("RREO_Flatten", commands.FlattenCommand.MENU), "Flächen abwickeln")
        self.assertEqual(taskpanel.field_label("ElementSize"), "Elementgröße (0 = auto)")
        self.assertEqual(taskpanel.field_label("KFactor"), "K-Faktor")
        # FreeCAD's own action of the command shows it in German (translated in the command's context)
        (action,) = [a for a in Gui.getMainWindow().findChildren(QtGui.QAction) if a.objectName() == "RREO_Flatten"]
        self.assertEqual(action.text(), "Flächen abwickeln")
        panel = self.open_panel()
        self.assertEqual(panel.preview_button.text(), "Vorschau")
        self.assertIn(" Elemente, ", panel.metrics.text())
        self.speak(self.language)
        self.assertEqual(taskpanel.field_label("ElementSize"), "Element size (0 = auto)")
        self.assertEqual(action.text(), "Flatten faces")


def report_view_text():
    """What FreeCAD's report view shows (its dock's text widget)."""
    (view,) = [w for w in Gui.getMainWindow().findChildren(QtGui.QTextEdit) if w.objectName() == "Report view"]
    return view.toPlainText()


class TestFailures(GuiCase):
    def test_a_failed_flatten_is_said_once_in_the_report_view_and_at_the_top_of_the_panel(self):
        from freecad_workbench import taskpanel
        from test_conventions import tee

        part = tee(self.doc)
        before = report_view_text().count("all meet at Edge")
        panel = taskpanel.FlattenTaskPanel.start_new([(part, ["Face1", "Face2", "Face3"])], _create)
        seen = []
        close_next_modal(seen)
        self.assertFalse(panel.accept())  # OK on a failed blank: a message box, the panel stays
        self.assertEqual([s["class"] for s in seen], ["QMessageBox"])
        self.assertIn("all meet at Edge", seen[0]["text"])
        self.assertIn("all meet at Edge", panel.warnings.text())  # the first row of the panel
        self.assertNotIn("all meet at Edge", panel.metrics.text())  # not twice in the panel
        QtGui.QApplication.processEvents()
        self.assertEqual(report_view_text().count("all meet at Edge") - before, 1)


class TestPanelLayout(GuiCase):
    def test_the_result_rows_come_before_the_parameters(self):
        panel = self.open_panel()
        lay = panel.form.layout()
        first_field = min(lay.getWidgetPosition(w)[0] for w in panel.widgets.values())
        for w in (panel.warnings, panel.metrics, panel.preview_button):  # seen without scrolling
            self.assertLess(lay.getWidgetPosition(w)[0], first_field)
        self.assertIn(" elements, ", panel.metrics.text())

    def test_zero_says_off_where_it_switches_something_off(self):
        from freecad_workbench.taskpanel import field_label

        self.assertEqual(field_label("Thickness"), "Thickness (0 = off)")
        self.assertEqual(field_label("MaxStrain"), "Max strain (0 = off)")
        self.assertEqual(field_label("Deflection"), "Deflection (0 = auto)")


class TestStrainLegend(GuiCase):
    def test_the_strain_map_shows_its_legend_in_the_3d_view(self):
        import freecad_workbench as rw

        b = rw.flatten_faces(self.cyl, ["Face1"], Deflection=DEFLECTION_MM, with_sketch=False)
        b.ViewObject.StrainColors = True
        vp = b.ViewObject.Proxy
        self.assertEqual(vp.switch.whichChild.getValue(), 0)
        texts = []

        def walk(node):  # every SoText2 under the strain map's switch
            if node.getTypeId().getName() == "Text2":
                texts.append(node.string.getValues()[0])
            for i in range(node.getNumChildren() if hasattr(node, "getNumChildren") else 0):
                walk(node.getChild(i))

        walk(vp.switch)
        self.assertEqual(texts, [b.ViewObject.StrainLegend])
        self.assertTrue(texts[0].startswith("area strain: blue -"))
        b.ViewObject.StrainColors = False
        self.assertEqual(vp.switch.whichChild.getValue(), -1)  # hidden with the map


class TestContainers(GuiCase):
    def test_faces_inside_an_app_part_are_linked_without_a_scope_warning(self):
        """FreeCAD 1.0 imports a STEP into an App::Part; the blank lies at the document's root."""
        import freecad_workbench as rw

        part = self.doc.addObject("App::Part", "Part")
        part.addObject(self.cyl)
        self.doc.recompute()
        before = report_view_text().count("out of the allowed scope")
        b = rw.flatten_faces(self.cyl, ["Face1"], Deflection=DEFLECTION_MM, with_sketch=False)
        QtGui.QApplication.processEvents()
        self.assertEqual(b.Status, "ok")
        self.assertEqual(report_view_text().count("out of the allowed scope"), before)
