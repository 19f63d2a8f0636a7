"""Headless tests of the FreeCAD workbench, run inside ``freecadcmd`` (see ``run_tests.py``).

Expected values come from the geometry: developable faces flatten to their exact
development, doubly curved faces keep their area, DXF files are read back with ezdxf.
"""

import math
import os
import tempfile
import unittest

import numpy as np

import FreeCAD as App
import Part

import freecad_workbench as rw
from freecad_workbench import adapter
from rreo_core.blank import develop
from rreo_core.errors import CadError

#: Exactness asked of developable faces (mm), from the issue.
EXACT_MM = 0.05
#: Chord deflection used by the tests (mm): fine enough for EXACT_MM, fast enough.
DEFLECTION_MM = 0.005


def sorted_size(shape):
    bb = shape.BoundBox
    return sorted([bb.XLength, bb.YLength]), bb.ZLength


class WorkbenchCase(unittest.TestCase):
    def setUp(self):
        self.doc = App.newDocument("rreo_test")
        self.tmp = tempfile.mkdtemp(prefix="rreo_fc_")

    def tearDown(self):
        App.closeDocument(self.doc.Name)

    def cylinder(self, radius=10.0, height=20.0, angle=360.0):
        c = self.doc.addObject("Part::Cylinder", "Cylinder")
        c.Radius, c.Height, c.Angle = radius, height, angle
        self.doc.recompute()
        return c


class TestDevelopable(WorkbenchCase):
    def test_full_cylinder_face_is_cut_at_its_seam_into_the_exact_rectangle(self):
        r, h = 10.0, 20.0
        c = self.cylinder(r, h)
        b = rw.flatten_faces(c, ["Face1"], Deflection=DEFLECTION_MM)
        (w, l), dz = sorted_size(b.Shape)
        self.assertLess(dz, 1e-9)
        self.assertAlmostEqual(w, h, delta=EXACT_MM)
        self.assertAlmostEqual(l, 2 * math.pi * r, delta=EXACT_MM)
        self.assertEqual(len(b.Shape.Faces), 1)
        self.assertEqual(len(b.Shape.Faces[0].Wires), 1)
        self.assertAlmostEqual(b.Shape.Area, 2 * math.pi * r * h, delta=EXACT_MM * (2 * h + 4 * math.pi * r))
        self.assertTrue(b.Converged)
        self.assertEqual(b.FlippedElements, 0)

    def test_result_is_the_engine_result_for_the_same_mesh(self):
        c = self.cylinder(10.0, 20.0, 120.0)
        b = rw.flatten_faces(c, ["Face1"], Deflection=DEFLECTION_MM, PoissonRatio=0.25)
        meshes, _ = adapter.meshes_from_links(b.Source, deflection=DEFLECTION_MM)
        ref = develop(meshes, repair=False, nu=0.25)
        eng = b.Proxy.engine_blank
        self.assertEqual(eng.metrics["area_2d"], ref.metrics["area_2d"])
        self.assertEqual(b.Iterations, ref.metrics["iterations"])
        np.testing.assert_array_equal(eng.outline.loops[0].points, ref.outline.loops[0].points)

    def test_two_adjacent_faces_develop_into_one_blank(self):
        r, h = 10.0, 20.0
        c = self.cylinder(r, h, 90.0)
        lateral = c.Shape.Faces[0]
        side = [
            f"Face{i + 1}"
            for i, f in enumerate(c.Shape.Faces)
            if abs(f.Area - r * h) < 1e-6 and any(e.isSame(g) for e in f.Edges for g in lateral.Edges)
        ][0]
        b = rw.flatten_faces(c, ["Face1", side], Deflection=DEFLECTION_MM)
        self.assertEqual(len(b.Shape.Faces), 1)  # one connected blank
        (w, l), _ = sorted_size(b.Shape)
        self.assertAlmostEqual(w, h, delta=EXACT_MM)
        self.assertAlmostEqual(l, math.pi * r / 2 + r, delta=EXACT_MM)

    def test_face_with_holes_keeps_its_holes(self):
        box = self.doc.addObject("Part::Box", "Plate")
        box.Length, box.Width, box.Height = 100.0, 50.0, 2.0
        holes = []
        for x in (25.0, 75.0):  # two through holes of radius 8
            cy = self.doc.addObject("Part::Cylinder", "Hole")
            cy.Radius, cy.Height = 8.0, 4.0
            cy.Placement.Base = App.Vector(x, 25.0, -1.0)
            holes.append(cy)
        fused = self.doc.addObject("Part::MultiFuse", "Holes")
        fused.Shapes = holes
        cut = self.doc.addObject("Part::Cut", "Cut")
        cut.Base, cut.Tool = box, fused
        self.doc.recompute()
        top = [f"Face{i + 1}" for i, f in enumerate(cut.Shape.Faces) if abs(f.CenterOfMass.z - 2.0) < 1e-9][0]
        b = rw.flatten_faces(cut, [top], Deflection=DEFLECTION_MM)
        face = b.Shape.Faces[0]
        self.assertEqual(len(face.Wires), 3)
        exact = 100.0 * 50.0 - 2 * math.pi * 8.0**2
        perimeter = 300.0 + 4 * math.pi * 8.0
        self.assertAlmostEqual(b.Shape.Area, exact, delta=perimeter * 2 * b.OutlineTolerance.Value + 0.01)
        inner = sorted(w.Length for w in face.Wires)[:2]
        for length in inner:
            self.assertAlmostEqual(length, 2 * math.pi * 8.0, delta=EXACT_MM)


class TestDefaultTessellation(WorkbenchCase):
    def test_the_element_cap_coarsens_the_default_tessellation(self):
        """MaxElements (the contract's max_elements) caps the default mesh, as on the command line."""
        c = self.cylinder(10.0, 20.0, 120.0)
        full = rw.flatten_faces(c, ["Face1"], name="Full")
        capped = rw.flatten_faces(c, ["Face1"], MaxElements=max(200, full.Elements // 4), name="Capped")
        self.assertLess(capped.Elements, 0.5 * full.Elements)
        self.assertLess(capped.Elements, 1.5 * max(200, full.Elements // 4))
        (w, length), _ = sorted_size(capped.Shape)  # still the exact development of the cylinder
        self.assertAlmostEqual(w, 20.0, delta=EXACT_MM)
        self.assertAlmostEqual(length, 10.0 * math.radians(120.0), delta=EXACT_MM)


class TestSheetThickness(WorkbenchCase):
    def test_a_tube_wall_develops_its_neutral_surface_from_either_face(self):
        """Faces of a solid know their material side: Side = auto, K 0.5, the mid-wall circumference."""
        r_in, r_out, h = 20.0, 22.0, 30.0
        tube = self.doc.addObject("Part::Feature", "Tube")
        tube.Shape = Part.makeCylinder(r_out, h).cut(Part.makeCylinder(r_in, h))
        self.doc.recompute()
        faces = {round(f.Surface.Radius, 6): f"Face{i + 1}" for i, f in enumerate(tube.Shape.Faces)
                 if hasattr(f.Surface, "Radius")}
        for r in (r_in, r_out):  # the inner face, then the outer face
            b = rw.flatten_faces(tube, [faces[r]], Deflection=DEFLECTION_MM, Thickness=r_out - r_in)
            (w, length), _ = sorted_size(b.Shape)
            self.assertAlmostEqual(w, h, delta=EXACT_MM)
            self.assertAlmostEqual(length, 2 * math.pi * 0.5 * (r_in + r_out), delta=EXACT_MM)


class TestDoublyCurved(WorkbenchCase):
    def test_spherical_cap_keeps_its_area_without_flips(self):
        s = self.doc.addObject("Part::Sphere", "Sphere")
        s.Radius, s.Angle1, s.Angle2 = 100.0, -90.0, -60.0
        self.doc.recompute()
        b = rw.flatten_faces(s, ["Face1"], Deflection=0.05)
        area = s.Shape.Faces[0].Area
        self.assertLess(abs(b.Shape.Area - area) / area, 1e-3)
        self.assertEqual(b.FlippedElements, 0)
        self.assertGreater(b.Proxy.engine_blank.metrics["d_area"], 0.0)  # a sphere is not developable
        self.assertIn("%", b.AreaDistortion)


class TestParametric(WorkbenchCase):
    def test_changing_the_source_updates_blank_and_sketch(self):
        c = self.cylinder(10.0, 20.0, 120.0)
        b = rw.flatten_faces(c, ["Face1"], Deflection=DEFLECTION_MM)
        sk = b.Sketch
        self.assertAlmostEqual(sorted_size(sk.Shape)[0][0], 20.0, delta=EXACT_MM)
        self.assertAlmostEqual(sorted_size(sk.Shape)[0][1], 2 * math.pi * 10.0 / 3, delta=EXACT_MM)
        c.Height = 35.0
        self.doc.recompute()
        (w, l), _ = sorted_size(b.Shape)
        self.assertAlmostEqual(w, 2 * math.pi * 10.0 / 3, delta=EXACT_MM)
        self.assertAlmostEqual(l, 35.0, delta=EXACT_MM)
        self.assertAlmostEqual(sorted_size(sk.Shape)[0][1], 35.0, delta=EXACT_MM)
        self.assertEqual([o.Name for o in self.doc.Objects if "Invalid" in o.State or "Touched" in o.State], [])

    def test_recompute_is_idempotent(self):
        c = self.cylinder(10.0, 20.0, 120.0)
        b = rw.flatten_faces(c, ["Face1"], Deflection=DEFLECTION_MM)
        first = [v.Point for v in b.Shape.Vertexes]
        n_geo = len(b.Sketch.Geometry)
        b.touch()
        self.doc.recompute()
        self.assertEqual([v.Point for v in b.Shape.Vertexes], first)
        self.assertEqual(len(b.Sketch.Geometry), n_geo)

    def test_sketch_is_lines_and_arcs_joined_by_constraints_and_not_a_dependency(self):
        c = self.cylinder(10.0, 20.0, 120.0)
        box = self.doc.addObject("Part::Box", "Plate")
        hole = self.doc.addObject("Part::Cylinder", "Hole")
        hole.Radius, hole.Height, hole.Placement.Base = 8.0, 20.0, App.Vector(30.0, 25.0, -5.0)
        box.Length, box.Width, box.Height = 100.0, 50.0, 2.0
        cut = self.doc.addObject("Part::Cut", "Cut")
        cut.Base, cut.Tool = box, hole
        self.doc.recompute()
        top = [f"Face{i + 1}" for i, f in enumerate(cut.Shape.Faces) if abs(f.CenterOfMass.z - 2.0) < 1e-9][0]
        for src, faces, mode in ((c, ["Face1"], "arcs"), (c, ["Face1"], "lines"), (cut, [top], "arcs")):
            b = rw.flatten_faces(src, faces, Deflection=0.05, OutlineMode=mode, name="B" + mode)
            sk = b.Sketch
            self.assertNotIn(sk, b.OutList)  # an output, not an input of the blank
            # the outline; construction geometry (marks: bend lines, hole centres) aside
            kinds = [type(g).__name__ for i, g in enumerate(sk.Geometry) if not sk.getConstruction(i)]
            self.assertTrue(set(kinds) <= {"LineSegment", "ArcOfCircle", "Circle"}, kinds)
            joined = [k for k in sk.Constraints if k.Type in ("Coincident", "Tangent")]
            self.assertEqual(len(joined), len(kinds) - kinds.count("Circle"))  # every joint, once
            self.assertEqual(len(sk.Shape.Wires), len(b.Shape.Faces[0].Wires))
            self.assertTrue(all(w.isClosed() for w in sk.Shape.Wires))
            areas = sorted(Part.Face(w).Area for w in sk.Shape.Wires)
            self.assertAlmostEqual(areas[-1] - sum(areas[:-1]), b.Shape.Area, delta=1e-6 * b.Shape.Area)
            self.assertIn("generated by RREO", sk.Label2)
            # above the blank, so their edges do not z-fight
            self.assertGreater(sk.Shape.BoundBox.ZMin, b.Shape.BoundBox.ZMax)
        # the plate's round hole is one circle, as in the DXF
        self.assertEqual(kinds.count("Circle"), 1)
        self.assertEqual(kinds.count("LineSegment"), 4)

    def test_rounded_corners_become_arcs_with_tangent_constraints_that_the_sketcher_keeps(self):
        box = Part.makeBox(100.0, 50.0, 2.0)
        vertical = [e for e in box.Edges if abs(e.Vertexes[0].Point.z - e.Vertexes[1].Point.z) > 1.0]
        plate = self.doc.addObject("Part::Feature", "Rounded")
        plate.Shape = box.makeFillet(8.0, vertical)
        self.doc.recompute()
        top = [f"Face{i + 1}" for i, f in enumerate(plate.Shape.Faces) if abs(f.CenterOfMass.z - 2.0) < 1e-9][0]
        b = rw.flatten_faces(plate, [top], Deflection=0.01)
        sk = b.Sketch
        kinds = [type(g).__name__ for g in sk.Geometry]
        self.assertEqual((kinds.count("LineSegment"), kinds.count("ArcOfCircle")), (4, 4))
        self.assertEqual(sorted(k.Type for k in sk.Constraints), ["Tangent"] * 8)
        self.assertEqual(sk.solve(), 0)  # consistent: the solver does not move anything
        exact = 100.0 * 50.0 - (4 - math.pi) * 8.0**2
        self.assertAlmostEqual(Part.Face(sk.Shape.Wires[0]).Area, exact, delta=1e-3)
        self.assertAlmostEqual(b.Shape.Area, exact, delta=1e-3)
        arcs = [g for g in sk.Geometry if type(g).__name__ == "ArcOfCircle"]
        for g in arcs:  # one per corner
            self.assertAlmostEqual(g.Radius, 8.0, delta=1e-3)
        # long outlines: unconstrained, then not in the Sketch at all (the Sketcher would take minutes)
        from freecad_workbench import feature

        limits = feature.MAX_CONSTRAINED_CURVES, feature.MAX_SKETCH_CURVES
        try:
            for constrained, most, curves, constraints in ((4, 10, 8, 0), (4, 6, 0, 0)):
                feature.MAX_CONSTRAINED_CURVES, feature.MAX_SKETCH_CURVES = constrained, most
                b.OutlineTolerance = b.OutlineTolerance.Value * 1.5  # a new outline for the Sketch
                rw.recompute_blank(b)
                self.assertEqual((len(b.Sketch.Geometry), len(b.Sketch.Constraints)), (curves, constraints))
            self.assertIn("EMPTY", b.Sketch.Label2)
            self.assertAlmostEqual(b.Shape.Area, exact, delta=1e-3)
        finally:
            feature.MAX_CONSTRAINED_CURVES, feature.MAX_SKETCH_CURVES = limits

    def test_save_reopen_recompute(self):
        c = self.cylinder(10.0, 20.0, 120.0)
        b = rw.flatten_faces(c, ["Face1"], Deflection=DEFLECTION_MM, PoissonRatio=0.4)
        area, name = b.Shape.Area, b.Name
        path = os.path.join(self.tmp, "blank.FCStd")
        self.doc.saveAs(path)
        App.closeDocument(self.doc.Name)
        self.doc = App.openDocument(path)
        b = self.doc.getObject(name)
        self.assertEqual(type(b.Proxy).__name__, "FlatBlank")
        self.assertAlmostEqual(b.PoissonRatio, 0.4)
        self.assertAlmostEqual(b.Shape.Area, area, places=6)
        self.doc.getObject("Cylinder").Height = 30.0
        self.doc.recompute()
        self.assertAlmostEqual(sorted_size(b.Shape)[0][1], 30.0, delta=EXACT_MM)
        self.assertEqual(b.getEditorMode("Iterations"), ["ReadOnly"])

    def test_edge_instead_of_face_is_refused_with_a_clear_message(self):
        c = self.cylinder()
        with self.assertRaises(CadError) as ctx:
            rw.flatten_faces(c, ["Edge1"])
        self.assertIn("not a face", str(ctx.exception))


class TestOptionContract(WorkbenchCase):
    """The FlatBlank's parameters are generated from rreo_core.FlattenOptions."""

    def test_properties_are_the_contract_fields_plus_the_outline_ones(self):
        from freecad_workbench import feature
        from rreo_core.options import FlattenOptions, freecad_fields

        c = self.cylinder(10.0, 20.0, 120.0)
        b = feature.create([(c, ["Face1"])], doc=self.doc)
        editable = {n for n in b.PropertiesList if b.getGroupOfProperty(n) in ("Mesh", "Solver", "Outline")}
        self.assertEqual({p.name for p in feature.PARAMETERS}, editable)  # the task panel's fields
        contract = {prop.name: prop for _, prop in freecad_fields()}
        self.assertEqual(editable, set(contract) | {"OutlineMode", "OutlineTolerance"})
        for name, prop in contract.items():  # one per contract property
            self.assertEqual(b.getTypeIdOfProperty(name), prop.type, name)
            self.assertTrue(b.getDocumentationOfProperty(name), name)
        self.assertIn("projection", b.getEnumerationsOfProperty("InitialMap"))
        # a new blank's properties are the contract's defaults, but for the preview's element cap
        from freecad_workbench.parameters import INTERACTIVE_DEFAULTS

        self.assertEqual(b.Proxy.options(b), FlattenOptions(**INTERACTIVE_DEFAULTS))

    def test_bad_property_value_is_refused_by_the_contract(self):
        from rreo_core.errors import InputError

        c = self.cylinder(10.0, 20.0, 120.0)
        b = rw.flatten_faces(c, ["Face1"], Deflection=DEFLECTION_MM, recompute=False)
        b.Theta = 1.5
        with self.assertRaises(InputError) as ctx:
            rw.recompute_blank(b)
        self.assertIn("theta", str(ctx.exception))
        self.assertTrue(b.Shape.isNull())
        self.assertIn("theta", b.Status)

    def test_projection_initial_map_is_accepted_and_develops_the_exact_cylinder(self):
        r, h = 10.0, 20.0
        c = self.cylinder(r, h, 90.0)
        b = rw.flatten_faces(c, ["Face1"], Deflection=DEFLECTION_MM, InitialMap="projection")
        (w, l), _ = sorted_size(b.Shape)
        self.assertAlmostEqual(w, math.pi * r / 2, delta=EXACT_MM)
        self.assertAlmostEqual(l, h, delta=EXACT_MM)
        self.assertEqual(b.Proxy.blank(b).options["init"], "projection")

    def test_document_saved_before_the_contract_reopens_with_the_new_properties(self):
        c = self.cylinder(10.0, 20.0, 120.0)
        b = rw.flatten_faces(c, ["Face1"], Deflection=DEFLECTION_MM, InitialMap="floater")
        area, name = b.Shape.Area, b.Name
        # the property set of the version before the contract: no Seams, InitialMap without projection
        b.removeProperty("Seams")
        b.InitialMap = ["auto", "lscm", "floater"]
        b.InitialMap = "floater"
        path = os.path.join(self.tmp, "old.FCStd")
        self.doc.saveAs(path)
        App.closeDocument(self.doc.Name)
        self.doc = App.openDocument(path)
        b = self.doc.getObject(name)
        self.assertEqual(b.Seams, "auto")
        self.assertEqual(b.getEnumerationsOfProperty("InitialMap"), ["auto", "lscm", "floater", "projection"])
        self.assertEqual(b.InitialMap, "floater")
        b.touch()
        self.doc.recompute()
        self.assertAlmostEqual(b.Shape.Area, area, places=6)


def solves():
    from freecad_workbench import feature

    return feature.SOLVES


def apply_panel(b):
    """What the task panel's apply() does before it recomputes: set every field's value again."""
    from freecad_workbench.parameters import PARAMETERS

    for p in PARAMETERS:  # one per field
        setattr(b, p.name, getattr(b, p.name))


class TestOneSolvePerChange(WorkbenchCase):
    """One solve per change of the inputs, none for anything else (issue 16)."""

    def counted(self, action):
        before = solves()
        action()
        return solves() - before

    def test_solves_per_user_action(self):
        c = self.cylinder(10.0, 20.0, 120.0)
        box = {}
        self.assertEqual(self.counted(lambda: box.setdefault("b", rw.flatten_faces(c, ["Face1"], Deflection=0.01))), 1)
        b = box["b"]
        area = b.Shape.Area
        self.assertEqual(self.counted(lambda: (apply_panel(b), rw.recompute_blank(b))), 0, "OK after the preview")

        def edit_cancel():
            self.doc.openTransaction("Edit blank")
            apply_panel(b)
            rw.recompute_blank(b)
            self.doc.abortTransaction()
            self.doc.recompute()

        self.assertEqual(self.counted(edit_cancel), 0, "opening the panel and Cancel")
        key = b.CacheKey

        self.doc.UndoMode = 1  # as in the GUI

        def preview_cancel():
            self.doc.openTransaction("Edit blank")
            b.PoissonRatio = 0.45
            rw.recompute_blank(b)  # the preview of a change
            self.doc.abortTransaction()
            self.doc.recompute()  # back to the stored result

        self.assertEqual(self.counted(preview_cancel), 1, "a previewed change, then Cancel")
        self.assertAlmostEqual(b.PoissonRatio, 0.3)
        self.assertEqual(b.CacheKey, key)
        self.assertEqual(self.counted(lambda: (apply_panel(b), rw.recompute_blank(b))), 0, "back to the old result")
        self.assertAlmostEqual(b.Shape.Area, area, delta=1e-9 * area)
        self.assertEqual(self.counted(lambda: (c.touch(), self.doc.recompute())), 0, "unchanged part")
        self.assertEqual(self.counted(lambda: (b.Sketch.touch(), self.doc.recompute())), 0, "the Sketch")
        self.assertNotIn("Touched", b.State)
        self.assertEqual(self.counted(lambda: (setattr(b, "OutlineTolerance", 0.05), rw.recompute_blank(b))), 0,
                         "the outline tolerance is not an input of the solve")
        self.assertEqual(self.counted(lambda: (setattr(b, "PoissonRatio", 0.35), rw.recompute_blank(b))), 1)
        self.assertEqual(self.counted(lambda: (setattr(c, "Height", 25.0), self.doc.recompute())), 1, "part changed")
        self.assertAlmostEqual(b.Shape.Area, area * 25 / 20, delta=1e-3 * area)
        name, path = b.Name, os.path.join(self.tmp, "cached.FCStd")
        self.doc.saveAs(path)
        App.closeDocument(self.doc.Name)

        def reopen_export():
            self.doc = App.openDocument(path)
            rw.export_dxf(self.doc.getObject(name), os.path.join(self.tmp, "reopened.dxf"))

        self.assertEqual(self.counted(reopen_export), 0, "reopen and export")
        b = self.doc.getObject(name)
        self.assertEqual(self.counted(lambda: (b.touch(), self.doc.recompute())), 0, "recompute after reopening")
        self.assertAlmostEqual(b.Shape.Area, area * 25 / 20, delta=1e-3 * area)

    def test_a_failure_is_reported_once_and_not_solved_again(self):
        from rreo_core.errors import RreoError

        s = self.doc.addObject("Part::Sphere", "Sphere")  # a closed face: no blank
        s.Radius = 50.0
        self.doc.recompute()
        with self.assertRaises(RreoError) as first:
            rw.flatten_faces(s, ["Face1"], Deflection=0.5)
        b = [o for o in self.doc.Objects if o.Name.startswith("FlatBlank")][0]
        self.assertTrue(b.Status.startswith("error: "), b.Status)
        self.assertTrue(b.Shape.isNull())
        n = solves()
        with self.assertRaises(RreoError) as again:
            apply_panel(b)
            rw.recompute_blank(b)
        self.assertEqual(solves(), n)
        self.assertEqual(str(again.exception), str(first.exception))
        b.PoissonRatio = 0.35  # a change: solved (and refused) again
        with self.assertRaises(RreoError):
            rw.recompute_blank(b)
        self.assertEqual(solves(), n + 1)

    def test_cancel_through_the_progress_callback_keeps_nothing_and_solves_again_later(self):
        from freecad_workbench import feature
        from rreo_core.errors import Cancelled

        c = self.cylinder(10.0, 20.0, 120.0)
        real = feature.SolverProgress.__call__
        feature.SolverProgress.__call__ = lambda self, it, step: True  # the user's click on Cancel
        try:
            with self.assertRaises(Cancelled):
                rw.flatten_faces(c, ["Face1"], Deflection=0.01)
        finally:
            feature.SolverProgress.__call__ = real
        b = self.doc.getObject("FlatBlank")
        self.assertEqual(b.Status, "cancelled")
        self.assertTrue(b.Shape.isNull())
        n = solves()
        rw.recompute_blank(b)
        self.assertEqual(solves(), n + 1)
        self.assertEqual(b.Status, "ok")


class TestPlacementAndResults(WorkbenchCase):
    def test_blanks_lie_beside_the_part_and_beside_each_other(self):
        c = self.cylinder(10.0, 20.0, 120.0)
        b1 = rw.flatten_faces(c, ["Face1"], Deflection=0.01)
        b2 = rw.flatten_faces(c, ["Face1"], Deflection=0.01, name="Second")
        part, first, second = c.Shape.BoundBox, b1.Shape.BoundBox, b2.Shape.BoundBox
        self.assertGreater(first.XMin, part.XMax)
        self.assertGreater(second.XMin, first.XMax)
        self.assertAlmostEqual(first.ZMin, part.ZMin, places=9)
        self.assertAlmostEqual(first.ZLength, 0.0, places=9)

    def test_a_blank_of_a_part_inside_an_assembly_lies_beside_the_whole_assembly(self):
        asm = self.doc.addObject("App::Part", "Assembly")
        asm.Placement.Base = App.Vector(500.0, 0.0, 0.0)  # the shapes' own coordinates are not the document's
        c = self.cylinder(10.0, 20.0, 120.0)
        other = self.doc.addObject("Part::Box", "OtherPart")
        other.Length = other.Width = other.Height = 50.0
        other.Placement.Base = App.Vector(100.0, 0.0, 0.0)
        asm.addObject(c)
        asm.addObject(other)
        self.doc.recompute()
        b = rw.flatten_faces(c, ["Face1"], Deflection=0.01)
        self.assertGreater(b.Shape.BoundBox.XMin, 500.0 + 150.0)  # right of the box, in document coordinates

    def test_orientation_follows_the_part_not_the_proportions(self):
        r, h, angle = 20.0, 40.0, 150.0  # arc 52 mm > height 40: the principal axis is the arc
        c = self.cylinder(r, h, angle)
        b = rw.flatten_faces(c, ["Face1"], Deflection=0.005)
        arc = 2 * math.pi * r * angle / 360
        self.assertAlmostEqual(b.Shape.BoundBox.XLength, arc, delta=EXACT_MM)
        c.Radius = 10.0  # arc 26 mm < 40: the blank keeps the arc along X
        self.doc.recompute()
        self.assertAlmostEqual(b.Shape.BoundBox.XLength, arc / 2, delta=EXACT_MM)
        self.assertAlmostEqual(b.Shape.BoundBox.YLength, h, delta=EXACT_MM)
        b.AlignDirection = App.Vector(0, 0, 0)  # back to the principal axis: now the height
        n = solves()
        self.doc.recompute()
        self.assertEqual(solves(), n)
        self.assertAlmostEqual(b.Shape.BoundBox.XLength, h, delta=EXACT_MM)

    def test_result_properties_have_units_and_readable_values(self):
        c = self.cylinder(10.0, 20.0, 120.0)
        b = rw.flatten_faces(c, ["Face1"], Deflection=0.01)
        self.assertEqual(b.getTypeIdOfProperty("AreaFlat"), "App::PropertyArea")
        self.assertAlmostEqual(b.AreaFlat.getValueAs("mm^2").Value, b.Shape.Area, delta=1e-6 * b.Shape.Area)
        self.assertAlmostEqual(b.Area3D.Value, 2 * math.pi * 10 / 3 * 20, delta=0.5)
        m = b.Proxy.engine_blank.metrics
        self.assertEqual(b.AreaDistortion, f"{m['d_area']:.3g} ({100 * m['d_area']:.3g} %)")
        self.assertEqual(b.Status, "ok")

    def test_element_size_coarsens_and_refines(self):
        s = self.doc.addObject("Part::Sphere", "Sphere")
        s.Radius, s.Angle1, s.Angle2 = 100.0, -90.0, -60.0
        self.doc.recompute()
        default = rw.flatten_faces(s, ["Face1"], name="Default").Elements
        coarse = rw.flatten_faces(s, ["Face1"], ElementSize=20.0, name="Coarse").Elements
        fine = rw.flatten_faces(s, ["Face1"], ElementSize=5.0, name="Fine").Elements
        self.assertLess(coarse, default)
        self.assertLess(coarse, fine)
        area = s.Shape.Faces[0].Area
        self.assertLess(abs(self.doc.getObject("Coarse").Shape.Area - area) / area, 0.02)


class TestSketchEdits(WorkbenchCase):
    def test_an_edited_sketch_is_kept_and_the_new_outline_goes_to_a_new_sketch(self):
        c = self.cylinder(10.0, 20.0, 120.0)
        b = rw.flatten_faces(c, ["Face1"], Deflection=0.01)
        sk = b.Sketch
        n = len(sk.Geometry)
        c.Height = 30.0  # the blank changes: its untouched sketch is regenerated in place
        self.doc.recompute()
        self.assertIs(b.Sketch, sk)
        self.assertAlmostEqual(sk.Shape.BoundBox.YLength, 30.0, delta=EXACT_MM)
        sk.delGeometry(0)  # the user's edit
        sk.recompute()
        edited = sketch_shape = sk.Shape.copy()
        c.Height = 35.0
        self.doc.recompute()
        self.assertIsNot(b.Sketch, sk)
        self.assertEqual(len(sk.Geometry), n - 1)  # the edit is kept
        self.assertTrue(sk.Shape.isSame(edited) or abs(sk.Shape.Length - sketch_shape.Length) < 1e-9)
        self.assertAlmostEqual(b.Sketch.Shape.BoundBox.YLength, 35.0, delta=EXACT_MM)
        self.assertIn("no longer updated", sk.Label2)


class TestDxf(WorkbenchCase):
    def test_export_reads_back_in_mm_with_closed_loops_and_the_blank_area(self):
        import ezdxf

        c = self.cylinder(10.0, 20.0, 120.0)
        b = rw.flatten_faces(c, ["Face1"], Deflection=DEFLECTION_MM)
        b2 = rw.flatten_faces(c, ["Face1"], Deflection=DEFLECTION_MM, name="Second")
        path = os.path.join(self.tmp, "blank.dxf")
        rw.export_dxf(b, path)
        doc = ezdxf.readfile(path)
        self.assertEqual(doc.header["$INSUNITS"], 4)
        polys = doc.modelspace().query("LWPOLYLINE")
        self.assertEqual(len(polys), 1)
        self.assertEqual(polys[0].dxf.layer, "CUT_OUTER")
        self.assertTrue(polys[0].closed)
        p = np.array([q[:2] for q in polys[0].get_points()])
        area = 0.5 * abs(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(p[:, 1], np.roll(p[:, 0], -1)))
        self.assertAlmostEqual(area, b.Shape.Area, delta=1e-6 * area)
        both = os.path.join(self.tmp, "both.dxf")
        summary = rw.export_dxf([b, b2], both)
        self.assertEqual(summary["n_outer"], 2)
        polys = ezdxf.readfile(both).modelspace().query("LWPOLYLINE")
        boxes = [np.array([q[:2] for q in e.get_points()]) for e in polys]
        # side by side, not overlapping
        self.assertLess(min(boxes[0][:, 0].max(), boxes[1][:, 0].max()), max(boxes[0][:, 0].min(), boxes[1][:, 0].min()))



class TestResponsiveDefault(WorkbenchCase):
    """A new blank is a preview in seconds; MaxElements (or Deflection) refines it (issue 16)."""

    def cap(self, radius=100.0):
        """A spherical cap of 60 degrees whose accurate tessellation is about 5 previews."""
        s = self.doc.addObject("Part::Sphere", "Cap")
        s.Radius, s.Angle1, s.Angle2 = radius, -90.0, -30.0
        self.doc.recompute()
        return s

    def test_a_new_blank_is_capped_at_the_preview_size_says_so_and_refines_within_what_it_says(self):
        from rreo_core.cad.defaults import PREVIEW_ELEMENTS

        s = self.cap()
        b = rw.flatten_faces(s, ["Face1"], name="Preview")
        self.assertEqual(b.MaxElements, PREVIEW_ELEMENTS)
        self.assertLessEqual(b.Elements, 1.5 * PREVIEW_ELEMENTS)
        note = [w for w in b.Warnings if "tessellated for a preview" in w]
        self.assertEqual(len(note), 1, b.Warnings)
        self.assertIn(f"MaxElements {PREVIEW_ELEMENTS}", note[0])
        coarse = float(note[0].split("chord deflection of ")[1].split(" mm")[0])
        fine = rw.flatten_faces(s, ["Face1"], name="Fine", MaxElements=3 * PREVIEW_ELEMENTS)
        self.assertGreater(fine.Elements, b.Elements)
        self.assertEqual(b.Status, "ok")
        self.assertEqual(fine.Status, "ok")
        # what the note promises: the preview's outline within about its deflection of the fine one
        (w0, l0), _ = sorted_size(b.Shape)
        (w1, l1), _ = sorted_size(fine.Shape)
        self.assertLess(abs(w1 - w0), 2 * coarse)
        self.assertLess(abs(l1 - l0), 2 * coarse)
        self.assertGreater(fine.Shape.Area, b.Shape.Area)  # chords cut the rim short: finer, larger
        self.assertLess(fine.Shape.Area - b.Shape.Area, coarse * 2 * math.pi * 0.5 * (w1 + l1) / 2)

    def test_a_solver_option_change_solves_without_tessellating_again(self):
        from freecad_workbench import feature

        calls = []
        real = adapter.tessellate_faces

        def counting(*a, **k):
            calls.append(1)
            return real(*a, **k)

        adapter.tessellate_faces = counting
        try:
            c = self.cylinder(10.0, 20.0, 120.0)
            b = rw.flatten_faces(c, ["Face1"], Deflection=0.01)
            self.assertEqual(len(calls), 1)
            before = feature.SOLVES
            b.PoissonRatio = 0.4
            rw.recompute_blank(b)
            self.assertEqual((feature.SOLVES - before, len(calls)), (1, 1), "a solver option: no new mesh")
            b.Deflection = 0.02
            rw.recompute_blank(b)
            self.assertEqual((feature.SOLVES - before, len(calls)), (2, 2), "a mesh option meshes again")
            c.Height = 25.0
            self.doc.recompute()
            self.assertEqual((feature.SOLVES - before, len(calls)), (3, 3), "a changed part meshes again")
        finally:
            adapter.tessellate_faces = real
        # the reused mesh gives what a fresh blank with the same inputs gives
        fresh = rw.flatten_faces(c, ["Face1"], Deflection=0.02, PoissonRatio=0.4, name="Fresh")
        for a, e in zip(b.Proxy.engine_blank.outline.loops, fresh.Proxy.engine_blank.outline.loops):
            np.testing.assert_array_equal(a.points, e.points)


if __name__ == "__main__":
    unittest.main()


class TestClosedSphere(WorkbenchCase):
    """A whole Part::Sphere face is closed: without MaxStrain no blank can be made of it (issue 22)."""

    def test_without_max_strain_it_is_refused_at_once_in_one_line_naming_max_strain(self):
        import time

        from rreo_core.errors import ClosedSurfaceError

        s = self.doc.addObject("Part::Sphere", "Ball")
        s.Radius = 50.0
        self.doc.recompute()
        t0 = time.process_time()
        with self.assertRaises(ClosedSurfaceError) as exc:
            rw.flatten_faces(s, ["Face1"], Deflection=0.5)
        spent = time.process_time() - t0
        text = str(exc.exception)
        self.assertNotIn("\n", text)
        self.assertIn("MaxStrain", text)
        b = [o for o in self.doc.Objects if o.Name.startswith("FlatBlank")][0]
        self.assertTrue(b.Status.startswith("error: "), b.Status)
        self.assertIn("MaxStrain", b.Status)
        print(f"closed sphere refused in {spent:.1f} CPU s")
