"""The parametric ``FlatBlank`` document object (App side, works headless).

``FlatBlank`` links the source faces, holds the mesh and solver parameters, and on
recompute runs the same engine as the command line (:func:`rreo_core.blank.develop`):
its ``Shape`` is the flat blank (faces with holes, lines and arcs, in its own XY plane,
placed beside its part) and its ``Sketch`` holds the same outline as lines and arcs.

**One solve per change.**  The engine's result is cached on the object, keyed by a digest
of its inputs (:func:`cache_key`: the selected faces' geometry with placement, the face
names, every option of the contract).  A recompute with the same key reuses the result
(opening or cancelling the task panel, OK after a preview, an unchanged part, the Sketch);
the result is stored in the document (``ResultData``, :mod:`.store`), so reopening a file
and exporting it does not solve either.  A failure is cached the same way: it is reported
once and not solved again for the same inputs.  :data:`SOLVES` counts the solves.

**Errors.**  Expected errors of the engine (:class:`rreo_core.errors.RreoError`) do not
raise out of ``execute`` (FreeCAD would print a traceback and "Recompute failed"): the
message goes once to the report view and to the ``Status`` property, the Shape is emptied,
and :func:`freecad_workbench.recompute_blank` raises the same error object to its caller.

**The Sketch is an output**: the blank links it without depending on it
(``App::PropertyLinkHidden``), so editing the Sketch never recomputes the blank.  It is
regenerated only when the outline changes; if its geometry differs from what was last
generated (the user edited it), it is left as it is and a new Sketch is made.

The proxy class path ``freecad_workbench.feature.FlatBlank`` is stored in saved files:
keep it stable (or leave a shim) so old documents reopen.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import tempfile
import time

import numpy as np

import FreeCAD as App

from rreo_core.errors import Cancelled, InputError, RreoError
from rreo_core.options import FlattenOptions, freecad_fields

from . import orient, store
from .parameters import DEFAULT_OUTLINE_TOLERANCE_MM, ENUMS, OUTLINE_MODES, PARAMETERS, Parameter  # noqa: F401
from .parameters import offered_choices

#: Proxy type tag, stored in files.
TYPE = "RREO::FlatBlank"
#: A solve shows progress (busy cursor, progress bar that can cancel) after this many seconds ...
PROGRESS_DELAY_S = 0.5
#: ... and logs it headless at most this often.
PROGRESS_EVERY_S = 1.0
#: Version of the cache key: a change of what the key covers solves every blank again.
CACHE_VERSION = 1
#: A new blank is placed this fraction of its part's bounding-box diagonal to the right of
#: the part and of the blanks already in the document (at least :data:`PLACEMENT_GAP_MM`).
PLACEMENT_GAP_FRACTION = 0.05
PLACEMENT_GAP_MM = 10.0
#: The Sketch lies this fraction of the blank's diagonal above the blank (at least
#: :data:`SKETCH_LIFT_MM`), so their coincident edges do not z-fight on screen.
SKETCH_LIFT_FRACTION = 1e-3
SKETCH_LIFT_MM = 0.01
#: FreeCAD's Sketcher solves (and diagnoses) its whole system at every recompute, and its cost
#: grows steeply with the number of arcs (benchmarks/RESULTS.md, "The FlatBlank as a user lives
#: with it"): an outline of up to this many curves gets its joint constraints ...
MAX_CONSTRAINED_CURVES = 100
#: ... up to this many goes in without constraints (its ends meet by construction), and a
#: longer one is not put into the Sketch at all (the Sketch says why; Shape and DXF have it).
MAX_SKETCH_CURVES = 300
#: Sketch joints whose tangents differ by less than this (radians) get a Tangent constraint.
TANGENT_JOINT_RAD = 1e-4
#: Digits of the sketch geometry compared to tell a user's edit from the generated outline.
SKETCH_DIGITS = 6
#: Outline modes -> the geometry of :func:`rreo_core.arcfit.fit_outlines`.
GEOMETRY_OF_MODE = {"arcs": "arcs", "lines": "polyline"}

#: Solves since FreeCAD started (tests and benchmarks count solves per user action).
SOLVES = 0

# read-only results: (type, name, tooltip)
RESULTS = [
    ("App::PropertyString", "Status", "ok, or why there is no blank (error, cancelled)"),
    ("App::PropertyInteger", "Iterations", "Solver iterations"),
    ("App::PropertyBool", "Converged", "The solver met its tolerance"),
    ("App::PropertyString", "StopReason", "Why the solver stopped"),
    ("App::PropertyString", "AreaDistortion", "D_area of eq. (13): area-weighted mean |A_flat/A_3d - 1|"),
    ("App::PropertyString", "AngleDistortion", "Mean squared relative corner-angle error"),
    ("App::PropertyString", "MaxAreaStrain", "Largest |A_flat/A_3d - 1| of an element"),
    ("App::PropertyInteger", "FlippedElements", "Elements turned over in the blank"),
    ("App::PropertyArea", "Area3D", "Area of the meshed source faces"),
    ("App::PropertyArea", "AreaFlat", "Area of the flat blank (its outline, holes removed)"),
    ("App::PropertyInteger", "Elements", "Elements of the mesh"),
    ("App::PropertyStringList", "Warnings", "Warnings of the engine"),
]
#: Hidden bookkeeping: (type, name, tooltip).
HIDDEN = [
    ("App::PropertyString", "CacheKey", "Digest of the inputs of the stored result"),
    ("App::PropertyFileIncluded", "ResultData", "The engine's result for CacheKey (npz, see freecad_workbench.store)"),
    ("App::PropertyString", "CacheError", "CacheKey and message of a failed solve"),
    ("App::PropertyString", "SketchKey", "What the Sketch was last generated from"),
    ("App::PropertyString", "SketchDigest", "Digest of the Sketch's geometry as generated"),
]
#: Results of files saved by older versions that are gone (names changed or types changed).
OBSOLETE = ["Area2D"]


def ratio_text(x):
    """A small ratio as ``1.23e-05 (0.00123 %)``: readable at any magnitude."""
    return f"{x:.3g} ({100 * x:.3g} %)"


class SolverProgress:
    """Progress of a long solve: ``progress(iteration, step) -> bool`` of the solver.

    Silent for the first :data:`PROGRESS_DELAY_S` seconds.  Then, with the GUI, a FreeCAD
    progress indicator (``Base.ProgressIndicator``: the status bar's bar, which repaints and
    lets the user cancel without this code processing events); its abort makes the callback
    return True, which stops the solver (:class:`rreo_core.errors.Cancelled`).  Headless it
    logs every :data:`PROGRESS_EVERY_S`.
    """

    def __init__(self, label, steps):
        self.label = label
        self.steps = max(int(steps), 1)
        self.t0 = self.last = time.perf_counter()
        self.indicator = None
        self.cancelled = False

    def __call__(self, iteration, step):
        now = time.perf_counter()
        if self.cancelled:
            return True
        if now - self.t0 < PROGRESS_DELAY_S:
            return False
        if App.GuiUp:
            if self.indicator is None:
                self.indicator = App.Base.ProgressIndicator()
                self.indicator.start(f"RREO {self.label}: flattening (Esc cancels)", self.steps)
            try:
                self.indicator.next(True)
            except Exception:  # the user cancelled: FreeCAD's indicator raises on abort
                self.indicator = None
                self.cancelled = True
                return True
        elif now - self.last >= PROGRESS_EVERY_S:
            self.last = now
            App.Console.PrintLog(f"RREO {self.label}: iteration {iteration}, step {step:.1e}, {now - self.t0:.1f} s\n")
        return False

    def close(self):
        if self.indicator is not None:
            self.indicator.stop()
            self.indicator = None


class _Busy:
    """Wait cursor over the GUI while solving (restored on exit); nothing headless."""

    def __enter__(self):
        self.on = bool(App.GuiUp)
        if self.on:
            from PySide import QtCore, QtGui

            QtGui.QApplication.setOverrideCursor(QtCore.Qt.WaitCursor)
        return self

    def __exit__(self, *exc):
        if self.on:
            from PySide import QtGui

            QtGui.QApplication.restoreOverrideCursor()
        return False


def cache_key(obj, options, digest=None, group=None) -> str:
    """Digest of everything a solve depends on: faces (geometry, placement, names), options.

    ``digest`` is the faces' :func:`.adapter.source_digest` when already known; ``group``
    (``"mesh"``) keys only the options of that group: the tessellation's key.
    """
    from rreo_core import __version__

    from . import adapter

    # the whole key as before the mesh key existed, so stored results of saved files stay valid
    head = [CACHE_VERSION, __version__, options.to_dict()] if group is None else \
        [CACHE_VERSION, __version__, group, options.group(group)]
    h = hashlib.sha256()
    h.update(json.dumps(head, sort_keys=True).encode())
    h.update((digest or adapter.source_digest(obj.Source)).encode())
    seam_links = getattr(obj, "SeamEdges", None)
    if seam_links:  # which object's edges (the options hold their names only); none keeps older keys
        h.update(repr(sorted((o.Name if o is not None else "", tuple(subs)) for o, subs in seam_links)).encode())
    return h.hexdigest()


def seam_edge_names(obj):
    """The ``EdgeN`` names of the blank's ``SeamEdges`` links, in order, each once."""
    names = []
    for _, subs in getattr(obj, "SeamEdges", None) or ():  # one per linked object
        for name in [subs] if isinstance(subs, str) else subs:
            if name and not re.fullmatch(r"Edge\d+", name):
                raise InputError(f"SeamEdges holds {name}: a seam is an edge of the part (EdgeN), "
                                 "not a face or a vertex")
            if name and name not in names:
                names.append(name)
    return names


def coarse_mesh_note(label, report):
    """The warning of a tessellation that the element cap made coarser than the outline's accuracy
    target (None otherwise): what it costs in accuracy and how to refine it.

    The outline of a coarser mesh differs from the accurate blank by a few times the chord
    deflection (its chords cut the curved edges short, and the strain spreads a little
    differently: 2-6 times on the flange and the race-car nose, benchmarks/RESULTS.md); within the target
    (:func:`rreo_core.cad.defaults.default_deflection` times
    :data:`~rreo_core.cad.defaults.LENGTH_ERROR_PER_DEFLECTION`) there is nothing to say.
    """
    from rreo_core.cad.defaults import LENGTH_ERROR_PER_DEFLECTION

    d = report.get("deflection", 0.0)
    if report.get("rule") != "element cap" or d <= report["accuracy_deflection"] * LENGTH_ERROR_PER_DEFLECTION:
        return None
    predicted = float(f"{report['predicted_elements']:.2g}")  # the trial's prediction: two digits
    return (f"{label}: tessellated for a preview: MaxElements {report['max_elements']} gives a chord "
            f"deflection of {d:.2g} mm, and the outline can differ from the accurate blank's by a few times "
            f"that; the outline tolerance needs a deflection of {report['accuracy_deflection']:.2g} mm (predicted "
            f"{predicted:.0f} elements): raise MaxElements or set Deflection for the final blank")


class FlatBlank:
    """Proxy of a ``Part::FeaturePython`` holding a developed blank."""

    def __init__(self, obj):
        obj.Proxy = self
        self._reset()
        self.ensure_properties(obj)

    def _reset(self):
        self._key = None  # cache key of self._raw
        self._raw = None  # the engine's Blank for self._key
        self._shown = None  # (align, Blank turned as shown)
        self._failure = None  # (key, error) of the last failed solve
        self._mesh = None  # (mesh key, meshes, sources, notes): a solver option's change does not re-mesh
        self.last_error = None  # the error of the last recompute, or None

    # ------------------------------------------------------------------ properties
    def ensure_properties(self, obj):
        """Add missing properties (new objects and files from older versions)."""
        have = set(obj.PropertiesList)
        if "Source" not in have:
            # Global: the faces may lie inside a container (FreeCAD 1.0 imports a STEP into an App::Part)
            obj.addProperty("App::PropertyLinkSubListGlobal", "Source", "Blank", "Faces to develop")
        if "SeamEdges" not in have:
            obj.addProperty("App::PropertyLinkSubListGlobal", "SeamEdges", "Seams",
                            "Edges of the part to cut the blank open along (as --seams Edge12,Edge13 on the "
                            "command line); when any is given, these are the only seams cut, whatever Seams says")
        for p in PARAMETERS:  # one iteration per property
            if p.name not in have:
                obj.addProperty(p.type, p.name, p.group, p.tooltip)
                if p.choices:
                    setattr(obj, p.name, offered_choices(p.name, p.choices))
                setattr(obj, p.name, p.default)
            elif p.choices and list(obj.getEnumerationsOfProperty(p.name)) != offered_choices(
                    p.name, p.choices, str(getattr(obj, p.name))):
                # a file saved with other choices (InitialMap before "projection"), or where quads
                # could be made: the labels of this FreeCAD, keep the value
                value = str(getattr(obj, p.name))
                setattr(obj, p.name, offered_choices(p.name, p.choices, value))
                setattr(obj, p.name, value if value in p.choices else p.default)
        if "Sketch" in have and obj.getTypeIdOfProperty("Sketch") != "App::PropertyLinkHidden":
            # older files linked the sketch as a dependency: the blank recomputed with its own output
            sk = obj.Sketch
            obj.removeProperty("Sketch")
            have.discard("Sketch")
        else:
            sk = None
        if "Sketch" not in have:
            obj.addProperty("App::PropertyLinkHidden", "Sketch", "Blank",
                            "Sketch of the outline (an output: regenerated when the blank changes, never overwritten "
                            "after an edit)")
            obj.Sketch = sk
        if "AlignDirection" not in have:
            obj.addProperty("App::PropertyVector", "AlignDirection", "Blank",
                            "3D direction laid along the blank's +X (set from its principal axis on the first "
                            "solve; (0, 0, 0) = principal axis again)")
        for name in OBSOLETE:  # one iteration per obsolete property
            if name in have:
                obj.removeProperty(name)
        for typ, name, tip in RESULTS:  # one iteration per property
            if name in have and obj.getTypeIdOfProperty(name) != typ:
                obj.removeProperty(name)  # an older type (AreaDistortion was a float shown as "0.00")
                have.discard(name)
            if name not in have:
                obj.addProperty(typ, name, "Results", tip)
            obj.setEditorMode(name, 1)  # read-only
        for typ, name, tip in HIDDEN:  # one iteration per property
            if name not in have:
                obj.addProperty(typ, name, "Cache", tip)
            obj.setEditorMode(name, 2)  # hidden
        from . import marks

        marks.ensure_properties(obj)

    def onDocumentRestored(self, obj):
        self._reset()
        self.ensure_properties(obj)

    def __getstate__(self):
        return None

    def __setstate__(self, state):
        self._reset()

    dumps = __getstate__
    loads = __setstate__

    # ------------------------------------------------------------------ solve
    def options(self, obj) -> FlattenOptions:
        """The :class:`rreo_core.FlattenOptions` of the properties (validated there)."""
        values = {f.name: prop.from_property(getattr(obj, prop.name)) for f, prop in freecad_fields()}
        names = seam_edge_names(obj)
        if names:  # the picked edges are the seams, as the command line's --seams Edge12,Edge13
            values["seams"] = ",".join(names)
        return FlattenOptions(**values)

    def meshes(self, obj, options=None, reports=None):
        from . import adapter

        o = options or self.options(obj)
        element = {f.name: prop for f, prop in freecad_fields()}["element"].to_property(o.element)  # "Triangles"
        return adapter.meshes_from_links(obj.Source, element=element, size=o.size or 0.0,
                                         deflection=o.linear_deflection or 0.0, seams=o.mesh_kwargs()["seams"],
                                         max_elements=o.max_elements, reports=reports,
                                         seam_links=getattr(obj, "SeamEdges", None) or ())

    def _meshes_for(self, obj, options, key):
        """``(meshes, sources, notes)`` of the faces and mesh options keyed by ``key``, meshed once.

        The last tessellation is kept in memory, so a change of a solver option (PoissonRatio,
        Theta, ...) solves without tessellating again (on a large face the tessellation is about
        half of a solve).
        """
        if self._mesh is None or self._mesh[0] != key:
            self._mesh = None  # the old meshes go before the new ones are made
            reports = []
            meshes, sources = self.meshes(obj, options, reports)
            notes = [n for n in (coarse_mesh_note(label, r) for label, r in reports) if n]
            self._mesh = (key, meshes, sources, notes)
        return self._mesh[1:]

    def _stored(self, obj, key):
        """The result stored in the document for ``key``, or None."""
        if key != obj.CacheKey or not obj.ResultData or not os.path.exists(obj.ResultData):
            return None
        try:
            with open(obj.ResultData, "rb") as fh:
                return store.blank_from_bytes(fh.read())
        except (OSError, InputError):
            return None

    def solve(self, obj):
        """The engine's Blank for the current inputs: cached, stored, or solved now.

        Raises the engine's error (cached too: the same inputs do not fail twice).
        """
        from . import adapter

        global SOLVES
        opts = self.options(obj)
        digest = adapter.source_digest(obj.Source)
        key = cache_key(obj, opts, digest)
        if key == self._key and self._raw is not None:
            return self._raw
        if self._failure is not None and self._failure[0] == key:
            raise self._failure[1]
        if obj.CacheError.startswith(key + " "):
            raise RreoError(obj.CacheError[len(key) + 1:])
        blank = self._stored(obj, key)
        if blank is None:
            from rreo_core import cad

            progress = SolverProgress(obj.Label, opts.max_iter)
            try:
                with _Busy():
                    meshes, sources, notes = self._meshes_for(obj, opts, cache_key(obj, opts, digest, "mesh"))
                    SOLVES += 1
                    # faces of a solid know their material side: a thickness with Side = auto uses it
                    outward = opts.thickness is not None and adapter.faces_of_solids(obj.Source)
                    blank = cad.develop_cad_meshes(meshes, options=opts, sources=sources, progress=progress,
                                                   outward=outward)
                    blank.warnings[:0] = notes  # stored with the result: said once per solve, kept on reopening
            except Cancelled:
                raise
            except RreoError as exc:
                from . import places

                exc = places.in_cad_terms(exc, obj.Source) or exc  # faces and edges, not mesh vertex ids
                self._failure = (key, exc)
                raise exc from None
            finally:
                progress.close()
        self._key, self._raw, self._shown = key, blank, None
        return blank

    def prepare(self, obj):
        """Solve before the document's recompute, when the inputs changed.

        Called by :func:`freecad_workbench.recompute_blank` (the task panel, macros): the
        solve then runs outside FreeCAD's recompute, so its progress indicator is the one on
        screen and can cancel.  The result is only cached here; ``execute`` stores it.
        """
        for src in {o.Name: o for o, _ in obj.Source if o is not None}.values():  # one per source object
            if "Touched" in src.State or getattr(src, "MustExecute", False):
                src.recompute(True)  # the faces the key is made of must be current
        try:
            self.solve(obj)
            changed = obj.CacheKey != self._key or self.last_error is not None
        except RreoError:
            changed = True  # cached; execute reports it once
        if changed:
            obj.touch()  # so that the document's recompute shows the new result or the error

    # ------------------------------------------------------------------ recompute
    def execute(self, obj):
        """Develop the faces (or reuse the cached result) and rebuild Shape, results and Sketch."""
        from rreo_core.arcfit import fit_outlines

        self.last_error = None
        try:
            raw = self.solve(obj)
            if obj.CacheKey != self._key or not obj.ResultData:
                self._store(obj, raw)
            shown = self.shown_blank(obj)
            from . import marks

            marks.attach(obj, shown, self.options(obj).linear_deflection)  # in the frame the Shape shows
            geometry = GEOMETRY_OF_MODE.get(str(obj.OutlineMode), "arcs")
            fitted = fit_outlines(shown.outline, float(obj.OutlineTolerance), geometry)  # a too coarse tolerance
        except RreoError as exc:
            self._fail(obj, exc)
            return
        obj.Shape = outline_shape(fitted)
        self._set_results(obj, shown)
        self._update_sketch(obj, fitted, shown)

    def _store(self, obj, raw):
        fd, path = tempfile.mkstemp(prefix="rreo_blank_", suffix=".npz")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(store.blank_to_bytes(raw))
            obj.ResultData = path  # FreeCAD copies it into the document
        finally:
            os.unlink(path)
        obj.CacheKey = self._key
        obj.CacheError = ""
        for w in raw.warnings:  # once per solve, not per recompute
            App.Console.PrintWarning(f"RREO {obj.Label}: {w}\n")

    def _fail(self, obj, exc):
        import Part

        self.last_error = exc
        msg = str(exc)
        cancelled = isinstance(exc, Cancelled)
        status = "cancelled" if cancelled else f"error: {msg}"
        if obj.Status != status:  # the same failure again is not reported again
            if cancelled:
                App.Console.PrintWarning(f"RREO {obj.Label}: cancelled; recompute to solve again\n")
            else:
                App.Console.PrintError(f"RREO {obj.Label}: {msg}\n")
        obj.Status = status
        if self._failure is not None and self._failure[1] is exc:
            obj.CacheError = f"{self._failure[0]} {msg}"
        obj.Shape = Part.Shape()

    def shown_blank(self, obj):
        """The engine's blank turned and moved as the Shape shows it (:func:`.orient.orient`)."""
        v = obj.AlignDirection
        align = (v.x, v.y, v.z)
        if self._shown is None or self._shown[0] != align:
            shown, d3 = orient.orient(self._raw, align if any(align) else None)
            if not any(align):
                obj.AlignDirection = App.Vector(*map(float, d3))
                align = tuple(map(float, d3))
            self._shown = (align, shown)
        return self._shown[1]

    def _set_results(self, obj, blank):
        m = blank.metrics
        obj.Status = "ok" if blank.ok else "forced: " + "; ".join(blank.certificate.failures)
        obj.Iterations = int(m["iterations"])
        obj.Converged = bool(m["converged"])
        obj.StopReason = str(m["stop_reason"])
        obj.AreaDistortion = ratio_text(float(m["d_area"]))
        obj.AngleDistortion = ratio_text(float(m["angle_distortion"]))
        obj.MaxAreaStrain = ratio_text(float(m["max_area_strain"]))
        obj.FlippedElements = int(m["flipped"])
        obj.Area3D = float(m["area_3d"])
        obj.AreaFlat = float(m["blank_area"])
        obj.Elements = int(sum(p.mesh.n_elements for p in blank.parts))
        obj.Warnings = [str(w) for w in blank.warnings]

    def _update_sketch(self, obj, fitted, blank):
        sk = obj.Sketch
        if sk is None:
            return
        x0, y0, x1, y1 = blank.outline.bounds()
        lift = max(SKETCH_LIFT_MM, SKETCH_LIFT_FRACTION * math.hypot(x1 - x0, y1 - y0))
        place = App.Placement(obj.Placement)
        place.move(App.Vector(0, 0, lift))
        key = (f"{self._key} {obj.OutlineTolerance.Value!r} {obj.OutlineMode} {obj.AlignDirection!r} "
               f"{[(m.kind, m.source, len(m.points)) for m in blank.marks]!r} {len(blank.info.get('cuts', ()))}")
        if key == obj.SketchKey:
            if not np.allclose(sk.Placement.toMatrix().A, place.toMatrix().A, rtol=0, atol=1e-12):
                sk.Placement = place
                sk.recompute()
                sk.purgeTouched()
            return
        if obj.SketchDigest and sketch_digest(sk) != obj.SketchDigest:
            # the user edited the generated sketch: keep the edit, put the new outline in a new sketch
            old = sk
            old.Label2 = f"edited copy of the outline of {obj.Label} (no longer updated)"
            sk = obj.Document.addObject("Sketcher::SketchObject", obj.Name + "Sketch")
            obj.Sketch = sk
            App.Console.PrintWarning(f"RREO {obj.Label}: {old.Label} was edited and is kept as it is; "
                                     f"the new outline is in {sk.Label}\n")
        n = sum(lp.n_entities for lp in fitted)
        note = ("" if n <= MAX_CONSTRAINED_CURVES else
                f"; unconstrained: {n} curves" if n <= MAX_SKETCH_CURVES else
                f"; EMPTY: the outline has {n} curves, more than the Sketcher solves in seconds "
                f"({MAX_SKETCH_CURVES}); the blank's Shape and the DXF have it, or raise OutlineTolerance")
        sk.Label2 = f"generated by RREO from {obj.Label}: regenerated when the blank changes (edit a copy){note}"
        if n > MAX_SKETCH_CURVES:
            App.Console.PrintWarning(f"RREO {obj.Label}: {sk.Label} left empty{note[7:]}\n")
        sk.Placement = place
        fill_sketch(sk, fitted if n <= MAX_SKETCH_CURVES else [], constrain=n <= MAX_CONSTRAINED_CURVES)
        from . import marks

        from rreo_core.formats.dxf import cut_marks

        # construction geometry: bend lines, marks, points, and the lips of cuts
        marks.draw_in_sketch(sk, list(blank.marks) + cut_marks(blank))
        obj.SketchKey = key
        obj.SketchDigest = sketch_digest(sk)

    @property
    def last_blank(self):
        """The blank as shown (turned) of the last recompute, or None (none since the file was opened)."""
        return None if self._shown is None else self._shown[1]

    @property
    def engine_blank(self):
        """The engine's own Blank of the last recompute (as the command line lays it out), or None."""
        return self._raw

    def loaded(self, obj):
        """The blank as shown from memory or from the document (never solving), or None."""
        if self._raw is None and obj.CacheKey:
            self._raw = self._stored(obj, obj.CacheKey)
            self._key = obj.CacheKey if self._raw is not None else None
        if self._raw is None or self.last_error is not None:
            return None
        return self.shown_blank(obj)

    def blank(self, obj):
        """The blank as shown, without solving when it is stored (recomputing a touched blank first)."""
        if "Touched" in obj.State or getattr(obj, "MustExecute", False) or "Invalid" in obj.State:
            obj.recompute()
        if self._raw is None:
            self._raw = self._stored(obj, obj.CacheKey)
            self._key = obj.CacheKey if self._raw is not None else None
        if self._raw is None:
            obj.recompute()
        if self.last_error is not None:
            raise self.last_error
        if self._raw is None:
            raise InputError(f"{obj.Label} has no blank: recompute it")
        return self.shown_blank(obj)


# ----------------------------------------------------------------------------- geometry
def _vector(p):
    return App.Vector(float(p[0]), float(p[1]), 0.0)


def loop_curves(loop):
    """Part curves of one :class:`rreo_core.arcfit.FittedLoop`, in the loop's order.

    Returns
    -------
    curves : list of Part.Geometry
        ``Part.LineSegment``, ``Part.ArcOfCircle`` (always counter-clockwise in FreeCAD) or
        one ``Part.Circle``.
    ends : list of (int, int)
        Sketcher vertex positions (1 start, 2 end) of each curve where the loop enters and
        leaves it: ``(2, 1)`` for an arc the loop runs clockwise.
    """
    import Part

    z = App.Vector(0, 0, 1)
    if loop.is_circle:
        return [Part.Circle(_vector(loop.centre), z, float(loop.radius))], [(0, 0)]
    seg = loop.segments()
    curves, ends = [], []
    for a, b, c, r, sweep, arc in zip(seg["start"], seg["end"], seg["centre"], seg["radius"], seg["sweep"],
                                      seg["is_arc"]):  # one iteration per segment
        if not arc:
            curves.append(Part.LineSegment(_vector(a), _vector(b)))
            ends.append((1, 2))
            continue
        t0 = math.atan2(a[1] - c[1], a[0] - c[0])
        lo, hi = (t0, t0 + sweep) if sweep > 0 else (t0 + sweep, t0)
        curves.append(Part.ArcOfCircle(Part.Circle(_vector(c), z, float(r)), lo, hi))
        ends.append((1, 2) if sweep > 0 else (2, 1))
    return curves, ends


def outline_shape(fitted):
    """Flat faces with holes on the XY plane, one per part (a compound when several).

    Parameters
    ----------
    fitted : sequence of rreo_core.arcfit.FittedLoop
        The blank's loops as lines and arcs (:func:`rreo_core.arcfit.fit_outlines`), the
        same geometry as the Sketch and the DXF.
    """
    import Part

    by_part = {}
    for lp in fitted:  # one iteration per loop
        curves, _ = loop_curves(lp)
        by_part.setdefault(lp.part, []).append(Part.Wire([c.toShape() for c in curves]))
    faces = []
    for wires in by_part.values():  # one iteration per part
        # the bullseye face maker nests holes inside their outer wire
        faces.extend(Part.makeFace(wires, "Part::FaceMakerBullseye").Faces)
    if len(faces) == 1:
        return faces[0]
    return Part.makeCompound(faces)


def fill_sketch(sketch, fitted, constrain=True):
    """Replace the sketch's geometry by the loops' lines and arcs, joined by constraints.

    Consecutive curves are joined by an endpoint-to-endpoint ``Tangent`` constraint where the
    fit made them tangent (an arc next to a smooth joint), by ``Coincident`` elsewhere.

    Parameters
    ----------
    sketch : Sketcher::SketchObject
    fitted : sequence of rreo_core.arcfit.FittedLoop
    constrain : bool
        False leaves the curves unconstrained (their ends meet by construction).
    """
    import Sketcher

    sketch.deleteAllGeometry()
    geo, cons = [], []
    for lp in fitted:  # one iteration per loop
        curves, ends = loop_curves(lp)
        first = len(geo)
        geo.extend(curves)
        if lp.is_circle or not constrain:
            continue
        smooth = lp.tangent_mismatch() < TANGENT_JOINT_RAD  # joint j: end of j - 1, start of j
        arc = lp.bulges != 0
        n = len(curves)
        for j in range(n):  # one iteration per joint of the loop
            i = (j - 1) % n
            kind = "Tangent" if smooth[j] and (arc[i] or arc[j]) else "Coincident"
            cons.append(Sketcher.Constraint(kind, first + i, ends[i][1], first + j, ends[j][0]))
    if geo:
        sketch.addGeometry(geo, False)
    if cons:
        sketch.addConstraint(cons)
    # not a dependency of the blank: recompute it here so it is not left touched
    sketch.recompute()
    sketch.purgeTouched()


def sketch_digest(sketch) -> str:
    """Digest of a sketch's curves and constraints, rounded to :data:`SKETCH_DIGITS` digits."""
    rows = []
    for g in sketch.Geometry:  # one iteration per curve
        pts = [getattr(g, "StartPoint", None), getattr(g, "EndPoint", None), getattr(g, "Center", None)]
        rows.append([type(g).__name__, round(float(getattr(g, "Radius", 0.0)), SKETCH_DIGITS)]
                    + [[round(float(c), SKETCH_DIGITS) for c in (p.x, p.y)] for p in pts if p is not None])
    rows.append(sorted(c.Type for c in sketch.Constraints))
    return hashlib.sha256(json.dumps(rows).encode()).hexdigest()


def _assembly_of(obj):
    """The outermost container (``App::Part``, e.g. a STEP assembly as FreeCAD 1.0 imports it)
    holding ``obj``, or ``obj`` itself: a blank goes beside the whole assembly, not among its
    other parts."""
    root = obj
    parent = obj.getParentGeoFeatureGroup()
    while parent is not None:  # one iteration per nesting level
        root, parent = parent, parent.getParentGeoFeatureGroup()
    return root


def _global_box(obj):
    """Bounding box of ``obj``'s shape in document coordinates (its containers' placements applied)."""
    import Part

    try:
        shape = Part.getShape(obj)
    except Exception:  # not a shape holder
        shape = getattr(obj, "Shape", None)
    return None if shape is None or shape.isNull() else shape.BoundBox


def beside(doc, source):
    """Placement of a new blank: right of its part's assembly and of the blanks already in ``doc``."""
    box = App.BoundBox()
    for obj, _ in source:  # one iteration per source object
        part = _global_box(_assembly_of(obj)) or _global_box(obj)
        if part is not None:
            box.add(part)
    if not box.isValid():
        return App.Placement()
    x = box.XMax
    for o in doc.Objects:  # one iteration per object: the blanks already there
        if type(getattr(o, "Proxy", None)).__name__ == "FlatBlank":
            x = max(x, o.Shape.BoundBox.XMax if not o.Shape.isNull() else o.Placement.Base.x)
    gap = max(PLACEMENT_GAP_MM, PLACEMENT_GAP_FRACTION * box.DiagonalLength)
    return App.Placement(App.Vector(x + gap, box.YMin, box.ZMin), App.Rotation())


def create(source, name="FlatBlank", doc=None, with_sketch=True, **params):
    """Create a FlatBlank (and its Sketch) in ``doc`` without recomputing.

    The blank is placed beside its part (:func:`beside`); its ``Placement`` is the user's
    from then on.

    Parameters
    ----------
    source : list of (DocumentObject, list of str)
    with_sketch : bool
        Also create the ``Sketcher::SketchObject`` the blank fills.
    **params
        Property values, e.g. ``PoissonRatio=0.45``, ``ElementSize=2``.
    """
    doc = doc or App.ActiveDocument
    place = beside(doc, source)
    obj = doc.addObject("Part::FeaturePython", name)
    FlatBlank(obj)
    obj.Source = [(o, tuple(s)) for o, s in source]
    for key, value in params.items():  # one iteration per option
        if key not in obj.PropertiesList:
            raise InputError(f"unknown FlatBlank parameter {key!r}: use one of {[p.name for p in PARAMETERS]}")
        setattr(obj, key, value)
    obj.Placement = place
    if with_sketch:
        sk = doc.addObject("Sketcher::SketchObject", name + "Sketch")
        obj.Sketch = sk
    if App.GuiUp:
        from .viewprovider import ViewProviderFlatBlank

        ViewProviderFlatBlank(obj.ViewObject)
    return obj
