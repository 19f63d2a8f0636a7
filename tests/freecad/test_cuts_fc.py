"""Cuts on a FreeCAD FlatBlank (issue 22): a whole Part::Sphere under MaxStrain, the user's seam edges,
and the cuts in the blank's Shape, Sketch and DXF.  Run inside ``freecadcmd`` (``TestRreo``)."""

import math
import os
import unittest

import numpy as np

import FreeCAD as App
import Part

import freecad_workbench as rw
from rreo_core.errors import CadError, RreoError
from test_headless import WorkbenchCase

R_CYL, H_CYL = 20.0, 30.0


def _distance_to_polyline(p, poly):
    """(k,) distance of the points p (k, 2) to the closed polyline poly (m, 2)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    d = b - a
    t = np.clip(np.einsum("kmd,md->km", p[:, None] - a[None], d) / np.maximum((d * d).sum(1), 1e-300), 0, 1)
    return np.linalg.norm(p[:, None] - (a[None] + t[..., None] * d[None]), axis=2).min(axis=1)


def _min_area_rectangle(points):
    """(short side, long side) of the smallest rectangle around 2D points (rotating calipers on the hull)."""
    from scipy.spatial import ConvexHull

    hull = points[ConvexHull(points).vertices]
    best = None
    for e in np.diff(np.vstack([hull, hull[:1]]), axis=0):  # one per hull edge
        u = e / np.linalg.norm(e)
        x, y = hull @ u, hull @ np.array([-u[1], u[0]])
        sides = sorted([x.max() - x.min(), y.max() - y.min()])
        if best is None or sides[0] * sides[1] < best[0] * best[1]:
            best = sides
    return best


class TestWholeSphereUnderAStrainLimit(WorkbenchCase):
    def test_a_part_sphere_at_max_strain_5_percent_gets_its_cut_blank_with_the_cuts_shown(self):
        s = self.doc.addObject("Part::Sphere", "Ball")
        s.Radius = 50.0
        self.doc.recompute()
        b = rw.flatten_faces(s, ["Face1"], MaxStrain=0.05)
        eng = b.Proxy.engine_blank
        self.assertEqual(b.Status, "ok")
        self.assertEqual(eng.info["relief_stop_reason"], "reached")
        self.assertLessEqual(eng.metrics["max_area_strain"], 0.05)
        self.assertEqual(b.FlippedElements, 0)
        cuts = eng.info["cuts"]
        self.assertGreaterEqual(len(cuts), 5)  # a whole sphere takes several darts
        # about the sphere's area (the blank keeps it within the strain limit)
        self.assertAlmostEqual(b.Area3D.Value, 4 * math.pi * 50.0 ** 2, delta=0.01 * 4 * math.pi * 50.0 ** 2)
        shown = b.Proxy.last_blank
        # the cuts are in the outline: each lip runs along the Shape's one outer wire (CUT_OUTER)
        (face,) = b.Shape.Faces
        inv = b.Placement.inverse()  # the Shape is placed, the lips are in the blank's own plane
        outer = np.array([(q.x, q.y) for q in map(inv.multVec, face.OuterWire.discretize(Deflection=0.005))])
        tol = 2 * b.OutlineTolerance.Value + 1e-6
        lips = [np.asarray(lip) for c in shown.info["cuts"] for lip in c["lips_2d"] if len(lip)]
        self.assertGreaterEqual(len(lips), 2 * len(cuts) - len(cuts))  # a pair per cut (a branch shares one)
        for lip in lips:  # one per lip
            self.assertLess(_distance_to_polyline(lip, outer).max(), tol)
        # ... and in the Sketch as construction lines where the welder rejoins them
        sketch_lines = [g for i, g in enumerate(b.Sketch.Geometry) if b.Sketch.getConstruction(i)]
        marked = np.array([[(g.StartPoint.x + g.EndPoint.x) / 2, (g.StartPoint.y + g.EndPoint.y) / 2]
                           for g in sketch_lines if hasattr(g, "StartPoint")])
        near_lip = [_distance_to_polyline(lip, marked).min() if len(marked) else np.inf for lip in lips]
        self.assertTrue(all(d < 10.0 for d in near_lip))
        # the DXF export: the outline with its cuts on CUT_OUTER, each lip on MARK
        import ezdxf

        path = os.path.join(self.tmp, "ball.dxf")
        rw.export_dxf(b, path)
        doc = ezdxf.readfile(path)
        msp = doc.modelspace()
        (poly,) = [e for e in msp.query("LWPOLYLINE") if e.dxf.layer == "CUT_OUTER"]
        mark = [e for e in msp if e.dxf.layer == "MARK" and e.dxftype() in ("LWPOLYLINE", "LINE", "POLYLINE")]
        self.assertGreaterEqual(len(mark), len(lips))
        from ezdxf import path as dxf_path

        dxf_outer = np.array([(q.x, q.y) for q in dxf_path.make_path(poly).flattening(0.001)])  # its arcs too
        # the DXF is the engine's layout; its outline has the engine blank's perimeter with the cuts in it
        length = np.linalg.norm(np.diff(np.vstack([dxf_outer, dxf_outer[:1]]), axis=0), axis=1).sum()
        cut_length = sum(c["length"] for c in cuts)
        self.assertGreater(length, 2 * cut_length * 0.9)
        self.assertAlmostEqual(length, face.OuterWire.Length, delta=0.01 * length)
        for e in mark:  # each lip's reference line lies on the outline it was cut into
            pts = np.array(e.get_points("xy") if e.dxftype() == "LWPOLYLINE" else [e.dxf.start[:2], e.dxf.end[:2]])
            self.assertLess(_distance_to_polyline(pts, dxf_outer).max(), tol)


class TestSeamEdges(WorkbenchCase):
    def half_cylinders(self):
        """A cylinder wall of two half faces sewn along two straight edges, as one Part::Feature."""
        half = Part.makeCylinder(R_CYL, H_CYL, App.Vector(0, 0, 0), App.Vector(0, 0, 1), 180).Faces[0]
        other = half.copy()
        other.rotate(App.Vector(0, 0, 0), App.Vector(0, 0, 1), 180)
        shell = Part.Shell([half, other])
        shell.sewShape()
        feat = self.doc.addObject("Part::Feature", "Wall")
        feat.Shape = shell
        self.doc.recompute()
        lines = {f"Edge{i + 1}": e for i, e in enumerate(feat.Shape.Edges) if e.Curve.TypeId == "Part::GeomLine"}
        self.assertEqual(len(lines), 2)
        return feat, lines

    def test_a_picked_straight_edge_unrolls_the_wall_into_its_exact_chord_rectangle_cut_there(self):
        wall, lines = self.half_cylinders()
        faces = [f"Face{i + 1}" for i in range(len(wall.Shape.Faces))]
        for k, (name, edge) in enumerate(lines.items()):  # either straight edge
            b = rw.flatten_faces(wall, faces, Deflection=0.01, SeamEdges=[(wall, (name,))], name=f"Cut{k}")
            self.assertEqual(b.Status, "ok")
            eng = b.Proxy.engine_blank
            self.assertEqual(eng.options["seams"], name)
            self.assertFalse(eng.info.get("cuts"))  # nothing but the picked edge was cut
            (part,) = eng.parts
            m = part.mesh
            bnd = m.vertices[np.unique(m.boundary_halfedges())]
            ring = np.sort(np.arctan2(bnd[np.abs(bnd[:, 2]) < 1e-9, 1], bnd[np.abs(bnd[:, 2]) < 1e-9, 0]))
            chord = np.sum(2 * R_CYL * np.sin(np.diff(np.concatenate([ring, ring[:1] + 2 * np.pi])) / 2))
            width, length = _min_area_rectangle(eng.outline.outer[0].points)
            self.assertAlmostEqual(width, H_CYL, delta=5e-4 * H_CYL)
            self.assertAlmostEqual(length, chord, delta=5e-4 * chord)
            # cut along the picked edge: its nodes, and no others, come twice
            p = np.array([edge.Vertexes[0].X, edge.Vertexes[0].Y])
            on = np.linalg.norm(m.vertices[:, :2] - p, axis=1) < 1e-6
            pairs = np.unique(np.round(m.vertices, 9), axis=0, return_counts=True)[1]
            self.assertEqual(int((pairs == 2).sum()), int(on.sum() // 2))
            self.assertGreaterEqual(on.sum(), 4)

    def test_seam_edges_that_are_not_edges_of_the_source_faces_are_refused_in_words(self):
        wall, lines = self.half_cylinders()
        other = self.doc.addObject("Part::Box", "Box")
        self.doc.recompute()
        faces = [f"Face{i + 1}" for i in range(len(wall.Shape.Faces))]
        with self.assertRaises(CadError) as exc:
            rw.flatten_faces(wall, faces, SeamEdges=[(other, ("Edge1",))], name="Off")
        self.assertIn("Box Edge1 is not an edge of the source faces", str(exc.exception))
        with self.assertRaises(RreoError) as exc:
            rw.flatten_faces(wall, faces, SeamEdges=[(wall, ("Face1",))], name="Face")
        self.assertIn("not a face", str(exc.exception))


if __name__ == "__main__":
    unittest.main()
