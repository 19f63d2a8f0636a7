"""Headless tests of the add-on's FreeCAD conventions, run inside ``freecadcmd`` (``-t TestRreo``).

Face names through ``Shape.getElement``, the Addon Manager's metadata read by FreeCAD itself,
what the add-on can do in this FreeCAD (quads, DXF), the export's folder and part labels.
"""

import importlib
import os
import sys
import tempfile
import unittest

import FreeCAD as App
import Part

import freecad_workbench as rw
from freecad_workbench import adapter, common
from fchelpers import without_module
from rreo_core.errors import CadError

REPO = os.path.dirname(os.path.dirname(os.path.abspath(common.__file__)))
#: Chord deflection of the tests' blanks (mm): coarse, the tests here are about names and files.
DEFLECTION_MM = 0.05


class TestFaceNames(unittest.TestCase):
    def setUp(self):
        self.box = Part.makeBox(10, 20, 30)

    def test_face_of_is_the_shape_s_own_face(self):
        for i, f in enumerate(self.box.Faces):  # 6 faces
            self.assertTrue(adapter.face_of(self.box, f"Face{i + 1}").isSame(f))

    def test_face_numbers_round_trip(self):
        faces = [adapter.face_of(self.box, n) for n in ("Face5", "Face2", "Face6")]
        self.assertEqual(adapter.face_numbers(self.box, faces), [5, 2, 6])

    def test_bad_names_are_refused_with_what_was_wrong(self):
        for name, words in [("Face7", "does not exist: the shape has 6 faces"), ("Face0", "does not exist"),
                            ("Edge1", "not a face"), ("Vertex2", "not a face"), ("Face", "does not exist"),
                            ("nonsense", "not a face"), (3, "not a face")]:
            with self.subTest(name=name):
                with self.assertRaises(CadError) as ctx:
                    adapter.face_of(self.box, name)
                self.assertIn(words, str(ctx.exception))

    def test_a_face_named_twice_is_developed_once(self):
        doc = App.newDocument("rreo_names")
        try:
            c = doc.addObject("Part::Cylinder", "Cylinder")
            c.Angle = 90.0
            doc.recompute()
            once = rw.flatten_faces(c, ["Face1"], Deflection=DEFLECTION_MM, with_sketch=False)
            twice = rw.flatten_faces(c, ["Face1", "Face1"], Deflection=DEFLECTION_MM, with_sketch=False)
            self.assertEqual(once.Elements, twice.Elements)
            self.assertAlmostEqual(once.Shape.Area, twice.Shape.Area, places=9)
        finally:
            App.closeDocument(doc.Name)


class TestAddonMetadata(unittest.TestCase):
    def test_freecad_reads_package_xml_as_the_addon_manager_does(self):
        meta = App.Metadata(os.path.join(REPO, "package.xml"))
        import rreo_core

        self.assertEqual(meta.Version, rreo_core.__version__)
        self.assertEqual(meta.Name, "RREO Blanks")
        self.assertTrue(any(lic["name"] == "LGPL-2.1-or-later" for lic in meta.License))
        (wb,) = meta.Content["workbench"]
        self.assertEqual(wb.Classname, "RreoWorkbench")
        self.assertTrue(os.path.exists(os.path.join(REPO, wb.Subdirectory, "InitGui.py")))
        self.assertTrue(os.path.exists(os.path.join(REPO, wb.Subdirectory, wb.Icon)))
        self.assertTrue(wb.supportsCurrentFreeCAD())
        if hasattr(wb, "PythonMin"):  # FreeCAD 0.21+ reads it
            self.assertEqual(str(wb.PythonMin).split(".")[:2], ["3", "10"])  # "3.10.0" on 1.0
        self.assertGreaterEqual(tuple(sys.version_info[:2]), (3, 10))

    def test_init_registers_the_tests_for_freecadcmd_t(self):
        self.assertIn("TestRreo", App.__unit_test__)


class TestCapabilities(unittest.TestCase):
    def test_quads_are_offered_exactly_when_ocp_and_gmsh_import(self):
        def imports(name):
            try:
                importlib.import_module(name)
                return True
            except Exception:
                return False

        why = common.quads_unavailable()
        missing = [m for m in common.QUAD_MODULES if not imports(m)]
        self.assertEqual(why == "", not missing)
        for m in missing:  # each missing module is named in the reason
            self.assertIn(m, why)

    def test_ezdxf_missing_gives_the_no_deps_install_command(self):
        why = self._hint()
        self.assertIn("--no-deps", why)
        self.assertIn(common.additional_packages_dir(), why)
        self.assertNotIn("numpy", why.split("\n")[-1])  # never installs a numpy beside FreeCAD's

    def test_the_pip_of_the_hint_is_freecad_s_own_python(self):
        import subprocess

        exe = common.python_exe()
        self.assertIn(f'"{exe}" -m pip', self._hint())
        out = subprocess.run([exe, "-c", "import sys; print(sys.version_info[0], sys.version_info[1])"],
                             capture_output=True, text=True, check=True).stdout.split()
        self.assertEqual([int(x) for x in out], list(sys.version_info[:2]))  # compiled wheels must match

    def _hint(self):
        with without_module("ezdxf"):
            return common.ezdxf_unavailable()

    def test_ezdxf_present_is_no_obstacle(self):
        try:
            import ezdxf  # noqa: F401
        except ImportError:
            self.skipTest("ezdxf is not installed in this FreeCAD")
        self.assertEqual(common.ezdxf_unavailable(), "")

    def test_missing_modules_names_only_the_missing_ones(self):
        got = common.missing_modules(["os", "rreo_no_such_module_xyz"])
        self.assertEqual(list(got), ["rreo_no_such_module_xyz"])
        self.assertIn("ModuleNotFoundError", got["rreo_no_such_module_xyz"])


class TestExport(unittest.TestCase):
    def setUp(self):
        self.doc = App.newDocument("rreo_export")
        self.tmp = tempfile.mkdtemp(prefix="rreo_fc_")
        self.param = App.ParamGet(common.GENERAL_PREFERENCES)
        self.saved_folder = self.param.GetString("FileOpenSavePath")

    def tearDown(self):
        self.param.SetString("FileOpenSavePath", self.saved_folder)
        App.closeDocument(self.doc.Name)

    def test_dialog_opens_in_the_document_s_folder_else_the_last_used_one(self):
        last = tempfile.mkdtemp(prefix="rreo_last_")
        common.remember_folder(os.path.join(last, "earlier.dxf"))
        self.assertEqual(common.dialog_folder(self.doc), last)  # unsaved document
        self.doc.saveAs(os.path.join(self.tmp, "part.FCStd"))
        self.assertEqual(common.dialog_folder(self.doc), self.tmp)

    def test_several_blanks_in_one_dxf_are_labelled_on_layer_mark(self):
        import ezdxf

        blanks = []
        for label, angle in (("Lid", 90.0), ("Side", 120.0)):  # two blanks
            c = self.doc.addObject("Part::Cylinder", "Cylinder")
            c.Angle = angle
            self.doc.recompute()
            b = rw.flatten_faces(c, ["Face1"], Deflection=DEFLECTION_MM, with_sketch=False)
            b.Label = label
            blanks.append(b)
        path = os.path.join(self.tmp, "both.dxf")
        summary = rw.export_dxf(blanks, path)
        texts = ezdxf.readfile(path).modelspace().query("TEXT")
        self.assertEqual(sorted(t.dxf.text for t in texts), ["Lid", "Side"])
        self.assertTrue(all(t.dxf.layer == "MARK" for t in texts))
        # each label lies inside its own blank (the blanks are side by side, Lid first)
        lo, hi = summary["bounds"][:2], summary["bounds"][2:]
        xs = {t.dxf.text: t.dxf.align_point[0] for t in texts}
        self.assertTrue(lo[0] < xs["Lid"] < xs["Side"] < hi[0])



class TestElementTypeEnumeration(unittest.TestCase):
    """The property editor offers the element types the task panel offers (one rule, parameters.py)."""

    def setUp(self):
        self.doc = App.newDocument("rreo_enum")
        self.cyl = self.doc.addObject("Part::Cylinder", "Cylinder")
        self.cyl.Angle = 90.0
        self.doc.recompute()
        self.saved = common.QUAD_MODULES

    def tearDown(self):
        common.QUAD_MODULES = self.saved
        common.quads_unavailable.cache_clear()
        for d in list(App.listDocuments().values()):  # this test's documents, also a reopened one
            if d.Name.startswith("rreo_enum"):
                App.closeDocument(d.Name)

    def quads_here(self, possible):
        """Quads possible or not: OCP and gmsh rarely import in FreeCAD's Python, so the rule
        is shown both ways through the modules it tries (``os`` always imports)."""
        common.QUAD_MODULES = ("os",) if possible else ("rreo_no_such_module_xyz",)
        common.quads_unavailable.cache_clear()

    def blank(self):
        return rw.flatten_faces(self.cyl, ["Face1"], recompute=False, with_sketch=False)

    def test_as_this_freecad_can_make_them(self):
        common.quads_unavailable.cache_clear()
        labels = self.blank().getEnumerationsOfProperty("ElementType")
        self.assertEqual(labels, ["Triangles"] if common.quads_unavailable() else ["Triangles", "Quads"])

    def test_quads_leave_the_enumeration_where_they_cannot_be_made(self):
        self.quads_here(False)
        b = self.blank()
        self.assertEqual(b.getEnumerationsOfProperty("ElementType"), ["Triangles"])
        with self.assertRaises(Exception):
            b.ElementType = "Quads"
        self.quads_here(True)
        self.assertEqual(self.blank().getEnumerationsOfProperty("ElementType"), ["Triangles", "Quads"])

    def test_a_file_saved_with_quads_keeps_its_setting_where_they_cannot_be_made(self):
        self.quads_here(True)
        b = self.blank()
        b.ElementType = "Quads"
        name = b.Name
        path = os.path.join(tempfile.mkdtemp(prefix="rreo_enum_"), "quads.FCStd")
        self.doc.saveAs(path)
        App.closeDocument(self.doc.Name)
        self.quads_here(False)
        doc = App.openDocument(path)
        b = doc.getObject(name)
        self.assertEqual(b.ElementType, "Quads")  # the setting is not silently changed
        self.assertEqual(b.getEnumerationsOfProperty("ElementType"), ["Triangles", "Quads"])
        b.ElementType = "Triangles"
        b.Proxy.onDocumentRestored(b)  # as on the next opening: the labels of this FreeCAD
        self.assertEqual(b.getEnumerationsOfProperty("ElementType"), ["Triangles"])



def tee(doc):
    """A plate with a rib standing on it: three planar faces sharing one edge (a Part::Feature)."""
    V = App.Vector

    def quad(pts):
        return Part.Face(Part.makePolygon([V(*p) for p in pts + pts[:1]]))

    plate = quad([(0, 0, 0), (20, 0, 0), (20, 20, 0), (0, 20, 0)])
    shape = plate.fuse([quad([(0, 0, 0), (-20, 0, 0), (-20, 20, 0), (0, 20, 0)]),
                        quad([(0, 0, 0), (0, 20, 0), (0, 20, 15), (0, 0, 15)])])  # shares the edge x = z = 0
    obj = doc.addObject("Part::Feature", "Tee")
    obj.Shape = shape
    doc.recompute()
    return obj


class TestTopologyErrors(unittest.TestCase):
    """Topology errors name faces, edges and a position, as the command line and CadQuery do."""

    def setUp(self):
        self.doc = App.newDocument("rreo_topology")

    def tearDown(self):
        App.closeDocument(self.doc.Name)

    def test_three_faces_on_one_edge_are_named_with_the_edge_and_a_position(self):
        part = tee(self.doc)
        with self.assertRaises(CadError) as ctx:
            rw.flatten_faces(part, ["Face1", "Face2", "Face3"], Deflection=DEFLECTION_MM, with_sketch=False)
        msg = str(ctx.exception)
        self.assertIn("Face1, Face2, Face3 all meet at Edge", msg)
        self.assertIn("at (0, 10, 0) mm", msg)
        self.assertIn("one FlatBlank per selection", msg)
        self.assertNotIn("vertices", msg)
        edge = part.Shape.getElement(msg.split(" all meet at ")[1].split()[0])
        self.assertEqual(len(part.Shape.ancestorsOfType(edge, Part.Face)), 3)  # the edge the three share
        blank = self.doc.getObject("FlatBlank")
        self.assertIn("all meet at Edge", blank.Status)  # the property says the same
        two = rw.flatten_faces(part, ["Face1", "Face3"], Deflection=DEFLECTION_MM, with_sketch=False)
        self.assertAlmostEqual(two.Shape.Area, 400 + 300, places=6)  # two of them are a blank

    def test_faces_of_several_objects_are_named_with_their_object(self):
        from freecad_workbench.places import names_at

        a, b = self.doc.addObject("Part::Box", "A"), self.doc.addObject("Part::Box", "B")
        b.Placement.Base = App.Vector(10, 0, 0)  # B's Face1 (x = 0 of B) lies on A's Face2 (x = 10)
        self.doc.recompute()
        a.Label, b.Label = "Left", "Right"
        point = (10.0, 10.0, 5.0)  # on the edge of A's Face2 and Face4, on the rim of B's Face1
        faces, edges = names_at([(a, ("Face2", "Face4")), (b, ("Face1", "Face5"))], point)
        self.assertEqual(faces, ["Left.Face2", "Left.Face4", "Right.Face1"])
        self.assertEqual(len(edges), 2)
        for name in edges:  # each named edge passes through the point
            label, sub = name.split(".")
            obj = {"Left": a, "Right": b}[label]
            self.assertLess(obj.Shape.getElement(sub).distToShape(Part.Vertex(App.Vector(*point)))[0], 1e-9)


if __name__ == "__main__":
    unittest.main()
