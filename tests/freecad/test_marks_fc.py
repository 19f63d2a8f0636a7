"""Marks on a FreeCAD FlatBlank, run inside ``freecadcmd`` (``tests/test_cad_marks.py`` starts it)."""

import math
import os
import tempfile
import unittest

import numpy as np

import FreeCAD as App
import Part

from freecad_workbench import feature
from freecad_workbench import marks as fm

EXACT_MM = 0.02


class MarksCase(unittest.TestCase):
    def setUp(self):
        self.doc = App.newDocument("rreo_marks")

    def tearDown(self):
        App.closeDocument(self.doc.Name)

    def box_with_fillet_and_hole(self):
        box = Part.makeBox(100, 60, 40)
        edge = next(e for e in box.Edges if abs(e.BoundBox.ZMin - 40) < 1e-9 and abs(e.BoundBox.YMin - 60) < 1e-9)
        shape = box.makeFillet(10, [edge])
        shape = shape.cut(Part.makeCylinder(4, 100, App.Vector(30, 25, -10)))
        part = self.doc.addObject("Part::Feature", "Part")
        part.Shape = shape
        self.doc.recompute()
        names = []
        for i, f in enumerate(shape.Faces):
            c = f.CenterOfMass
            if f.Surface.TypeId == "Part::GeomCylinder" and abs(f.Surface.Radius - 10) < 1e-9:
                names.append(f"Face{i + 1}")
            elif f.Surface.TypeId == "Part::GeomPlane" and (abs(c.z - 40) < 1e-6 or abs(c.y - 60) < 1e-6):
                names.append(f"Face{i + 1}")
        return part, names

    def test_bend_lines_hole_centre_and_sketch_construction_geometry(self):
        part, names = self.box_with_fillet_and_hole()
        self.assertEqual(len(names), 3)
        blank = feature.create([(part, names)], doc=self.doc)
        self.doc.recompute()
        engine = blank.Proxy.blank(blank)
        bends = [m for m in engine.marks if m.kind == "bend"]
        points = [m for m in engine.marks if m.kind == "point"]
        self.assertEqual(len(bends), 2)
        self.assertEqual(len(points), 1)
        for m in bends:
            self.assertAlmostEqual(m.length, 100.0, delta=EXACT_MM)
        d = bends[0].points[-1] - bends[0].points[0]
        n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
        gap = abs((bends[1].points - bends[0].points[0]) @ n)
        self.assertLess(np.abs(gap - 10 * math.pi / 2).max(), EXACT_MM)
        # the hole centre (x, y) = (30, 25) on the top face: 25 mm from the top's bend line (y = 50)
        self.assertIn("hole of Face", points[0].source)
        self.assertAlmostEqual(min(abs((points[0].points[0] - m.points[0]) @ n) for m in bends), 25.0, delta=EXACT_MM)
        sk = blank.Sketch
        constr = [i for i in range(sk.GeometryCount) if sk.getConstruction(i)]
        self.assertEqual(len(constr), 3)  # two bend lines (two points each) and the centre point

    def test_linked_edge_mark_and_sketch_mapped_back(self):
        part, names = self.box_with_fillet_and_hole()
        blank = feature.create([(part, names)], doc=self.doc)
        line = self.doc.addObject("Part::Feature", "Line")
        line.Shape = Part.makeLine(App.Vector(5, 50, 40), App.Vector(5, 10, 40))
        blank.Marks = [(line, ("Edge1",))]
        blank.AutoMarks = False
        self.doc.recompute()
        engine = blank.Proxy.blank(blank)
        (m,) = engine.marks
        self.assertEqual(m.kind, "mark")
        self.assertAlmostEqual(m.length, 40.0, delta=EXACT_MM)
        # a sketch line drawn on the flat across the bend maps onto the 3D faces
        sk = self.doc.addObject("Sketcher::SketchObject", "Trim")
        a, b = m.points[-1], m.points[0]  # from (5, 10) on the top face towards the bend at y = 50
        far = a + (b - a) / np.linalg.norm(b - a) * 70.0  # 70 mm: over the bend onto the front face
        sk.addGeometry(Part.LineSegment(App.Vector(*a, 0), App.Vector(*far, 0)), False)
        self.doc.recompute()
        (w,) = fm.sketch_to_3d(blank, sk)
        self.assertAlmostEqual(w.Length, 70.0, delta=0.05)
        # its points lie on the part's faces, and it ends 14.3 mm down the front face (y = 60)
        shape = part.Shape
        for v in w.Vertexes[:: max(1, len(w.Vertexes) // 20)]:
            self.assertLess(shape.distToShape(Part.Vertex(v.Point))[0], 0.05)
        end = w.Vertexes[-1].Point
        self.assertAlmostEqual(end.y, 60.0, delta=EXACT_MM)
        self.assertAlmostEqual(end.z, 30.0 - (70.0 - 40.0 - 5 * math.pi), delta=0.05)
        # the document gets it as one undoable feature of the same length
        feat = fm.map_sketch_back(blank, sk)
        self.assertIs(self.doc.getObject(feat.Name), feat)
        self.assertAlmostEqual(feat.Shape.Length, 70.0, delta=0.05)

    def test_a_mark_from_inside_an_assembly_container(self):
        part, names = self.box_with_fillet_and_hole()
        blank = feature.create([(part, names)], doc=self.doc)
        asm = self.doc.addObject("App::Part", "Assembly")  # how FreeCAD 1.0 imports a STEP assembly
        line = self.doc.addObject("Part::Feature", "Line")
        line.Shape = Part.makeLine(App.Vector(5, 50, 40), App.Vector(5, 10, 40))
        asm.addObject(line)
        blank.Marks = [(line, ("Edge1",))]
        blank.AutoMarks = False
        self.doc.recompute()
        self.assertEqual(blank.Status, "ok")
        (m,) = blank.Proxy.blank(blank).marks
        self.assertAlmostEqual(m.length, 40.0, delta=EXACT_MM)

    def test_dxf_export_writes_the_marks(self):
        import ezdxf

        from rreo_core.formats.dxf import write_blank_dxf

        part, names = self.box_with_fillet_and_hole()
        blank = feature.create([(part, names)], doc=self.doc)
        self.doc.recompute()
        path = os.path.join(tempfile.mkdtemp(), "b.dxf")
        write_blank_dxf(path, blank.Proxy.blank(blank))
        msp = ezdxf.readfile(path).modelspace()
        self.assertEqual(len([e for e in msp if e.dxf.layer == "BEND"]), 2)
        self.assertEqual(len(msp.query("POINT")), 1)
        # the workbench's export: one blank as above, two blanks side by side with their marks moved along
        import freecad_workbench as rw

        rw.export_dxf(blank, path)
        msp = ezdxf.readfile(path).modelspace()
        self.assertEqual(len([e for e in msp if e.dxf.layer == "BEND"]), 2)
        other = feature.create([(part, names)], doc=self.doc)
        self.doc.recompute()
        rw.export_dxf([blank, other], path)
        msp = ezdxf.readfile(path).modelspace()
        bends = [e for e in msp if e.dxf.layer == "BEND"]
        self.assertEqual(len(bends), 4)
        self.assertEqual(len(msp.query("POINT")), 2)
        outer = [e for e in msp if e.dxf.layer == "CUT_OUTER"]
        xs = sorted(min(p[0] for p in e.get_points("xy")) for e in outer)
        # two bend lines left of the second blank's outline, two right of its start
        first = [e for e in bends if max(p[0] for p in e.get_points("xy")) < xs[-1]]
        self.assertEqual(len(first), 2)
