"""The parametric ``FlatBlank`` document object (App side, works headless).

``FlatBlank`` links the source faces, holds the mesh and solver parameters, and on
recompute runs the same engine as the command line (:func:`rreo_core.blank.develop`):
its ``Shape`` is the flat blank (faces with holes on the XY plane) and its ``Sketch``
link points at a ``Sketcher::SketchObject`` rebuilt with the outline.

The proxy class path ``freecad_workbench.feature.FlatBlank`` is stored in saved files:
keep it stable (or leave a shim) so old documents reopen.
"""

from __future__ import annotations


import numpy as np

import FreeCAD as App

from rreo_core.errors import InputError
from rreo_core.options import FlattenOptions, freecad_fields

from .parameters import DEFAULT_OUTLINE_TOLERANCE_MM, ENUMS, OUTLINE_MODES, PARAMETERS, Parameter  # noqa: F401

#: Proxy type tag, stored in files.
TYPE = "RREO::FlatBlank"
#: Progress of a solve is shown after this many seconds ...
PROGRESS_DELAY_S = 1.0
#: ... and then at most this often.
PROGRESS_EVERY_S = 0.25
#: B-spline mode: a turn sharper than this (degrees) between chords is kept as a corner.
CORNER_ANGLE_DEG = 30.0

# read-only results: (type, name, tooltip)
RESULTS = [
    ("App::PropertyInteger", "Iterations", "Solver iterations"),
    ("App::PropertyBool", "Converged", "The solver met its tolerance"),
    ("App::PropertyString", "StopReason", "Why the solver stopped"),
    ("App::PropertyFloat", "AreaDistortion", "D_area, eq. (13)"),
    ("App::PropertyFloat", "AngleDistortion", "Mean squared relative corner-angle error"),
    ("App::PropertyFloat", "MaxAreaStrain", "Largest |A_flat/A_3d - 1| of an element"),
    ("App::PropertyInteger", "FlippedElements", "Elements turned over in the blank"),
    ("App::PropertyArea", "Area3D", "Area of the meshed source faces"),
    ("App::PropertyArea", "Area2D", "Area of the flat mesh"),
    ("App::PropertyInteger", "Elements", "Elements of the mesh"),
    ("App::PropertyStringList", "Warnings", "Warnings of the engine"),
]


class SolverProgress:
    """Progress of a long solve: status bar (GUI, events processed so it repaints) or log.

    Silent for the first :data:`PROGRESS_DELAY_S` seconds, then at most every
    :data:`PROGRESS_EVERY_S`; never asks the solver to stop.
    """

    def __init__(self, label):
        import time

        self.label = label
        self.clock = time.perf_counter
        self.t0 = self.last = self.clock()

    def __call__(self, iteration, step):
        now = self.clock()
        if now - self.t0 < PROGRESS_DELAY_S or now - self.last < PROGRESS_EVERY_S:
            return False
        self.last = now
        text = f"RREO {self.label}: iteration {iteration}, step {step:.1e}, {now - self.t0:.1f} s"
        if App.GuiUp:
            import FreeCADGui as Gui
            from PySide import QtGui  # FreeCAD's shim: PySide2 or PySide6, widgets inside QtGui

            Gui.getMainWindow().statusBar().showMessage(text)
            QtGui.QApplication.processEvents()
        else:
            App.Console.PrintLog(text + "\n")
        return False


class FlatBlank:
    """Proxy of a ``Part::FeaturePython`` holding a developed blank."""

    def __init__(self, obj):
        obj.Proxy = self
        self._blank = None
        self._meshes = None
        self.ensure_properties(obj)

    # ------------------------------------------------------------------ properties
    def ensure_properties(self, obj):
        """Add missing properties (new objects and files from older versions)."""
        have = set(obj.PropertiesList)
        if "Source" not in have:
            obj.addProperty("App::PropertyLinkSubList", "Source", "Blank", "Faces to develop")
        for p in PARAMETERS:  # one iteration per property
            if p.name not in have:
                obj.addProperty(p.type, p.name, p.group, p.tooltip)
                if p.choices:
                    setattr(obj, p.name, list(p.choices))
                setattr(obj, p.name, p.default)
            elif p.choices and list(obj.getEnumerationsOfProperty(p.name)) != list(p.choices):
                # a file saved with fewer choices (InitialMap before "projection"): widen, keep the value
                value = str(getattr(obj, p.name))
                setattr(obj, p.name, list(p.choices))
                setattr(obj, p.name, value if value in p.choices else p.default)
        if "Sketch" not in have:
            obj.addProperty("App::PropertyLink", "Sketch", "Blank", "Sketch holding the outline (rebuilt on recompute)")
        for typ, name, tip in RESULTS:  # one iteration per property
            if name not in have:
                obj.addProperty(typ, name, "Results", tip)
            obj.setEditorMode(name, 1)  # read-only
        from . import marks

        marks.ensure_properties(obj)

    def onDocumentRestored(self, obj):
        self._blank = None
        self._meshes = None
        self.ensure_properties(obj)

    def __getstate__(self):
        return None

    def __setstate__(self, state):
        self._blank = None
        self._meshes = None

    dumps = __getstate__
    loads = __setstate__

    # ------------------------------------------------------------------ recompute
    def options(self, obj) -> FlattenOptions:
        """The :class:`rreo_core.FlattenOptions` of the properties (validated there)."""
        return FlattenOptions(**{f.name: prop.from_property(getattr(obj, prop.name)) for f, prop in freecad_fields()})

    def meshes(self, obj, options=None):
        from . import adapter

        o = options or self.options(obj)
        element = {f.name: prop for f, prop in freecad_fields()}["element"].to_property(o.element)  # "Triangles"
        return adapter.meshes_from_links(obj.Source, element=element, size=o.size or 0.0,
                                         deflection=o.linear_deflection or 0.0, seams=o.seams)

    def execute(self, obj):
        """Mesh the source faces, develop them, and rebuild Shape, results and Sketch."""
        from rreo_core.cad import develop_cad_meshes
        from rreo_core.outline import simplify_outline

        opts = self.options(obj)
        meshes, sources = self.meshes(obj, opts)
        blank = develop_cad_meshes(meshes, options=opts, sources=sources, progress=SolverProgress(obj.Label))
        self._meshes, self._blank = meshes, blank
        from . import marks

        marks.attach(obj, blank, opts.linear_deflection)
        loops = simplify_outline(blank.outline, float(obj.OutlineTolerance)).loops
        obj.Shape = outline_shape(loops)
        self._set_results(obj, blank, meshes)
        if obj.Sketch is not None:
            fill_sketch(obj.Sketch, loops, str(obj.OutlineMode))
            marks.draw_in_sketch(obj.Sketch, blank.marks)

    def _set_results(self, obj, blank, meshes):
        m = blank.metrics
        obj.Iterations = int(m["iterations"])
        obj.Converged = bool(m["converged"])
        obj.StopReason = str(m["stop_reason"])
        obj.AreaDistortion = float(m["d_area"])
        obj.AngleDistortion = float(m["angle_distortion"])
        obj.MaxAreaStrain = float(m["max_area_strain"])
        obj.FlippedElements = int(m["flipped"])
        obj.Area3D = float(m["area_3d"])
        obj.Area2D = float(m["area_2d"])
        obj.Elements = int(sum(mm.n_elements for mm in meshes))
        obj.Warnings = [str(w) for w in blank.warnings]

    @property
    def last_blank(self):
        """The engine's Blank of the last recompute, or None (none since the file was opened)."""
        return self._blank

    def blank(self, obj):
        """The engine's Blank of the last recompute (recomputing when none is cached)."""
        if self._blank is None:
            self.execute(obj)
        return self._blank



# ----------------------------------------------------------------------------- geometry
def _vectors(points):
    return [App.Vector(float(x), float(y), 0.0) for x, y in points]


def outline_shape(loops):
    """Flat faces with holes on the XY plane, one per part (a compound when several).

    Parameters
    ----------
    loops : sequence of rreo_core.outline.Loop
        The simplified loops (:func:`rreo_core.outline.simplify_outline`).
    """
    import Part

    faces = []
    by_part = {}
    for lp in loops:  # one iteration per loop
        v = _vectors(lp.points)
        wire = Part.makePolygon(v + v[:1])
        by_part.setdefault(lp.part, []).append((lp.is_outer, wire))
    for part, wires in by_part.items():  # one iteration per part
        # the bullseye face maker nests holes inside their outer wire
        made = Part.makeFace([w for _, w in wires], "Part::FaceMakerBullseye")
        faces.extend(made.Faces)
    if len(faces) == 1:
        return faces[0]
    return Part.makeCompound(faces)


def _corner_splits(pts):
    """Indices of points where the loop turns by more than :data:`CORNER_ANGLE_DEG`."""
    d_in = pts - np.roll(pts, 1, axis=0)
    d_out = np.roll(pts, -1, axis=0) - pts
    cos = np.einsum("ij,ij->i", d_in, d_out) / (np.linalg.norm(d_in, axis=1) * np.linalg.norm(d_out, axis=1))
    return np.flatnonzero(cos < np.cos(np.radians(CORNER_ANGLE_DEG)))


def fill_sketch(sketch, loops, mode="lines"):
    """Replace the sketch's geometry by the loops, closed with Coincident constraints.

    Parameters
    ----------
    sketch : Sketcher::SketchObject
    loops : sequence of rreo_core.outline.Loop
    mode : {"lines", "bsplines"}
        ``"bsplines"`` interpolates a B-spline between consecutive corners of a loop
        (straight pieces of two points stay lines).
    """
    import Part
    import Sketcher

    sketch.deleteAllGeometry()
    geo, cons = [], []
    for lp in loops:  # one iteration per loop
        pts = lp.points
        k = len(pts)
        first = len(geo)
        if mode == "bsplines":
            cuts = _corner_splits(pts)
            if len(cuts) == 0:
                cuts = np.array([0, k // 3, (2 * k) // 3])
            ring = np.concatenate([pts, pts])
            pieces = [ring[a : (b if b > a else b + k) + 1] for a, b in zip(cuts, np.roll(cuts, -1))]
        else:
            pieces = [np.stack([pts[i], pts[(i + 1) % k]]) for i in range(k)]
        for piece in pieces:  # one iteration per sketch curve
            v = _vectors(piece)
            if len(v) == 2:
                geo.append(Part.LineSegment(v[0], v[1]))
            else:
                bs = Part.BSplineCurve()
                bs.interpolate(v)
                geo.append(bs)
        n = len(geo) - first
        cons.extend(Sketcher.Constraint("Coincident", first + i, 2, first + (i + 1) % n, 1) for i in range(n))
    sketch.addGeometry(geo, False)
    sketch.addConstraint(cons)
    # the blank links the sketch, so the sketch was recomputed before the blank changed
    # it: recompute it now, or it would stay touched after the document's recompute
    sketch.recompute()
    sketch.purgeTouched()


def create(source, name="FlatBlank", doc=None, with_sketch=True, **params):
    """Create a FlatBlank (and its Sketch) in ``doc`` without recomputing.

    Parameters
    ----------
    source : list of (DocumentObject, list of str)
    with_sketch : bool
        Also create the ``Sketcher::SketchObject`` the blank fills.
    **params
        Property values, e.g. ``PoissonRatio=0.45``, ``ElementSize=2``.
    """
    doc = doc or App.ActiveDocument
    obj = doc.addObject("Part::FeaturePython", name)
    FlatBlank(obj)
    obj.Source = [(o, tuple(s)) for o, s in source]
    for key, value in params.items():  # one iteration per option
        if key not in obj.PropertiesList:
            raise InputError(f"unknown FlatBlank parameter {key!r}: use one of {[p.name for p in PARAMETERS]}")
        setattr(obj, key, value)
    if with_sketch:
        sk = doc.addObject("Sketcher::SketchObject", name + "Sketch")
        obj.Sketch = sk
    if App.GuiUp:
        from .viewprovider import ViewProviderFlatBlank

        ViewProviderFlatBlank(obj.ViewObject)
    return obj
