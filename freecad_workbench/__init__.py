"""rreo's FreeCAD workbench: flatten selected faces into a parametric sheet-metal blank.

Headless use (macros, ``freecadcmd``)::

    import freecad_workbench as rw
    blank = rw.flatten_faces(doc.Cylinder, ["Face1"], PoissonRatio=0.3)
    rw.export_dxf(blank, "/tmp/blank.dxf")

Importing this package needs neither FreeCAD's GUI nor the engine: the work happens in
:mod:`.feature` (App), :mod:`.adapter` (faces -> meshes), :mod:`.commands`,
:mod:`.taskpanel` and :mod:`.viewprovider` (GUI only); :mod:`.common` holds what several
of them share.  Imports run one way: commands -> taskpanel -> common, feature ->
viewprovider -> taskpanel, and none of them imports this package's ``__init__`` except
commands (for :func:`export_dxf`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .common import ICON_DIR, WORKBENCH_ICON, icon, part_labels, recompute_blank  # noqa: F401

#: Gap between blanks written to one DXF file, in mm.
DXF_GAP_MM = 10.0


def _normalise_faces(obj, faces):
    if isinstance(faces, str):
        faces = [faces]
    faces = list(faces or [])
    if not faces:
        from rreo_core.errors import CadError

        raise CadError(f"no faces given for {getattr(obj, 'Label', obj)}: pass names such as ['Face1']")
    return faces


def flatten_faces(obj, faces, *, recompute=True, name="FlatBlank", with_sketch=True, **options):
    """Create a parametric ``FlatBlank`` from faces of one object (or several).

    Parameters
    ----------
    obj : App.DocumentObject or list of (DocumentObject, list of str)
        The part; or a ready link list ``[(obj, ["Face1"]), (other, ["Face2"])]`` (then
        ``faces`` is ignored and may be None).
    faces : list of str
        Face names of ``obj`` (``"Face1"``...).
    recompute : bool
        Recompute the document so the blank's Shape, results and Sketch are filled.
    **options
        FlatBlank properties: ``ElementType``, ``ElementSize``, ``Deflection``, ``Theta``,
        ``PoissonRatio``, ``Tolerance``, ``MaxIterations``, ``InitialMap``, ``SolverMode``,
        ``OutlineMode``, ``OutlineTolerance``.

    Returns
    -------
    App.DocumentObject
        The FlatBlank (``Part::FeaturePython``).

    Raises
    ------
    rreo_core.errors.RreoError
        The engine's typed error when the recompute fails (the object is kept, its ``Status``
        says why, and the same inputs are not solved again).
    """
    from . import feature

    if isinstance(obj, (list, tuple)):
        source = [(o, list(s)) for o, s in obj]
        doc = source[0][0].Document
    else:
        source = [(obj, _normalise_faces(obj, faces))]
        doc = obj.Document
    blank = feature.create(source, name=name, doc=doc, with_sketch=with_sketch, **options)
    if recompute:
        recompute_blank(blank)
    return blank


def _blanks(blank_or_list):
    items = blank_or_list if isinstance(blank_or_list, (list, tuple)) else [blank_or_list]
    from rreo_core.errors import InputError

    out = []
    for b in items:  # one iteration per blank
        if getattr(getattr(b, "Proxy", None), "__class__", None).__name__ != "FlatBlank":
            raise InputError(f"{getattr(b, 'Label', b)!r} is not a FlatBlank: select blanks to export")
        out.append(b)
    if not out:
        raise InputError("no blank to export: select one or more FlatBlank objects")
    return out


def export_dxf(blank_or_list, path, *, version="R2000", tolerance=None):
    """Write one or several FlatBlanks to a DXF file, as the command line does.

    Parameters
    ----------
    blank_or_list : FlatBlank object or list of them
        Several blanks are placed side by side, :data:`DXF_GAP_MM` apart, each part labelled
        with its blank's Label (TEXT on layer ``MARK``).
    path : str
        Output ``.dxf`` (written atomically, millimetres, closed LWPOLYLINE per loop on
        ``CUT_OUTER`` / ``CUT_INNER``).
    version : str
        DXF version, ``"R2000"`` (default) or ``"R12"`` ...
    tolerance : float, optional
        Chord deviation in mm; default each blank's ``OutlineTolerance``.

    Returns
    -------
    dict
        The summary of :func:`rreo_core.formats.dxf.write_dxf` (loops, areas, bounds).
    """
    from rreo_core.formats.dxf import write_dxf

    from .feature import GEOMETRY_OF_MODE

    blanks = _blanks(blank_or_list)
    engine = [b.Proxy.blank(b) for b in blanks]  # as shown: stored results, no solve
    tol = float(blanks[0].OutlineTolerance) if tolerance is None else float(tolerance)
    geometry = GEOMETRY_OF_MODE.get(str(blanks[0].OutlineMode), "arcs")
    if len(engine) == 1:
        from rreo_core.formats.dxf import write_blank_dxf

        return write_blank_dxf(path, engine[0], version=version, tolerance=tol, geometry=geometry)
    from rreo_core.layout import side_by_side

    offsets = side_by_side([eb.outline.bounds() for eb in engine], DXF_GAP_MM)
    outlines = [eb.outline.translated(off) for eb, off in zip(engine, offsets)]
    # several blanks in one file: each part labelled (layer MARK) so the cutter knows which is which
    labels = part_labels([b.Label for b in blanks], outlines)
    # each blank's marks (bend lines, points, the lips of cuts) moved with it
    from rreo_core.formats.dxf import cut_marks

    marks = [dataclasses.replace(m, points=m.points + np.asarray(off, dtype=float))
             for eb, off in zip(engine, offsets) for m in list(eb.marks) + cut_marks(eb)]
    return write_dxf(path, outlines, version=version, tolerance=tol, labels=labels, geometry=geometry, marks=marks)


__all__ = ["flatten_faces", "export_dxf", "recompute_blank", "icon", "WORKBENCH_ICON"]
