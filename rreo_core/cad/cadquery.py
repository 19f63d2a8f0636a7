"""Headless CadQuery API: develop faces of a CadQuery/OCP shape or a CAD file into a blank.

>>> import cadquery as cq                                                  # doctest: +SKIP
>>> import rreo_core.cad.cadquery as rc                                        # doctest: +SKIP
>>> part = cq.Workplane().box(100, 60, 40).edges("|X and >Z and >Y").fillet(10)  # doctest: +SKIP
>>> blank = rc.flatten_faces(part, [">Z", ">Y", "%CYLINDER"])              # doctest: +SKIP
>>> sheet = cq.Workplane().add(blank.to_cq()).extrude(1.5)                 # doctest: +SKIP

Importing this module also adds ``cq.Workplane.flatten(faces=None, **options)`` in
CadQuery's plugin style: ``part.faces(">Z").flatten()`` develops the selected faces.
CadQuery and OCP are imported lazily (this module imports without them).
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from ..arcfit import fit_outlines
from ..blank import Blank
from ..errors import CadError, MeshError
from ..options import FlattenOptions, cadquery_keywords
from ..outline import DEFAULT_TOLERANCE_MM
from .faces import in_cad_terms
from .meshing import develop_cad_meshes, mesh_faces
from .shapes import face_map, load_shape, parse_face_list

#: Default chord tolerance (mm) when turning outline polylines into CadQuery wires: the
#: outline's own default, as for the DXF and FreeCAD geometry.
DEFAULT_WIRE_TOLERANCE_MM = DEFAULT_TOLERANCE_MM


def _cq():
    try:
        import cadquery as cq
    except ImportError:
        raise CadError("this needs CadQuery: `pip install cadquery` (or `pip install rreo[cad]`)") from None
    return cq


@dataclasses.dataclass(eq=False)
class CadBlank(Blank):
    """A :class:`rreo_core.blank.Blank` made from CAD faces, with :meth:`to_cq`.

    ``metrics`` additionally holds ``deflection`` (the linear deflection used, mm),
    ``angular_deflection``, ``tessellation`` (source, element counts per face, groups).
    ``surface`` is the compound of the developed faces: :meth:`to_3d` lands on it exactly.
    """

    surface: object = None

    def to_3d(self, uv, tolerance=None):
        """:meth:`rreo_core.blank.Blank.to_3d`, then projected onto the exact B-rep faces."""
        xyz = super().to_3d(uv, tolerance)
        if self.surface is None:
            return xyz
        from .marks import project_to_faces

        return project_to_faces(xyz, self.surface)

    def to_dxf(self, path, **kwargs):
        """Write the blank as DXF: :func:`rreo_core.formats.dxf.write_blank_dxf` (same keywords)."""
        from ..formats.dxf import write_blank_dxf

        return write_blank_dxf(path, self, **kwargs)

    def to_svg(self, path, **kwargs):
        """Write the blank as SVG: :func:`rreo_core.formats.svg.write_blank_svg` (same keywords)."""
        from ..formats.svg import write_blank_svg

        return write_blank_svg(path, self, **kwargs)

    def to_cq(self, tolerance: float = DEFAULT_WIRE_TOLERANCE_MM, geometry: str = "arcs"):
        """The flat blank as CadQuery geometry in the XY plane, holes included.

        The edges are those the DXF and SVG writers put into their files: the lines, arcs and
        circles of :func:`rreo_core.arcfit.fit_outlines` within ``tolerance`` mm of the dense
        developed loops (``geometry="polyline"``: straight chords only).  Each part becomes one
        ``cq.Face.makeFromWires(outer, holes)``.

        Returns
        -------
        cq.Face or cq.Workplane
            One face for a one-part blank, else a Workplane holding one face per part;
            either is ready to ``extrude`` to the sheet thickness.
        """
        cq = _cq()
        by_part = {}
        for fl in fit_outlines(self.outline, tolerance, geometry):
            by_part.setdefault(fl.part, []).append(fl)
        faces = []
        for part in sorted(by_part):  # one iteration per part
            wires_out, wires_in = None, []
            for fl in by_part[part]:  # one iteration per loop
                wire = cq.Wire.assembleEdges(_cq_edges(cq, fl))
                if fl.is_outer:
                    wires_out = wire
                else:
                    wires_in.append(wire)
            face = cq.Face.makeFromWires(wires_out, wires_in)
            if not face.isValid():
                face = face.fix()
            faces.append(face)
        if len(faces) == 1:
            return faces[0]
        return cq.Workplane("XY").add(faces)


def _cq_edges(cq, fl):
    """CadQuery edges of one fitted loop: a circle, or its lines and arcs end to end."""
    seg = fl.segments()
    if fl.is_circle:
        cx, cy = seg["centre"][0]
        return [cq.Edge.makeCircle(float(seg["radius"][0]), cq.Vector(float(cx), float(cy), 0.0))]
    start, end, centre = seg["start"], seg["end"], seg["centre"]
    # arc midpoints: the start point turned by half the sweep about the centre
    half = 0.5 * seg["sweep"]
    rel = start - np.nan_to_num(centre)
    cos, sin = np.cos(half), np.sin(half)
    mid = np.nan_to_num(centre) + np.column_stack([cos * rel[:, 0] - sin * rel[:, 1], sin * rel[:, 0] + cos * rel[:, 1]])
    # end points shared exactly between neighbours, so the wire closes without gaps
    pts = [cq.Vector(float(x), float(y), 0.0) for x, y in start]
    edges = []
    for j, is_arc in enumerate(seg["is_arc"].tolist()):  # one iteration per entity (an OCC edge each)
        a, b = pts[j], pts[(j + 1) % len(pts)]
        if is_arc:
            edges.append(cq.Edge.makeThreePointArc(a, cq.Vector(float(mid[j, 0]), float(mid[j, 1]), 0.0), b))
        else:
            edges.append(cq.Edge.makeLine(a, b))
    return edges


def _as_topods(shape):
    """(TopoDS_Shape, cq.Shape or None, pre-selected faces or None) of any accepted input."""
    if isinstance(shape, (str, os.PathLike)):
        return load_shape(shape), None, None
    cq = _cq()
    if isinstance(shape, cq.Workplane):
        vals = shape.vals()
        if not vals:
            raise CadError("the Workplane is empty: nothing to flatten")
        solid = shape.findSolid(searchStack=True, searchParents=True) if _has_solid(shape) else None
        picked = None
        if solid is not None and all(isinstance(v, cq.Face) for v in vals):
            picked = vals  # faces selected on the stack of a solid: number them in the solid
            base = solid
        elif len(vals) == 1 and isinstance(vals[0], cq.Shape):
            base = vals[0]
        else:
            shapes = [v for v in vals if isinstance(v, cq.Shape)]
            if not shapes:
                raise CadError("the Workplane holds no shapes (only points, vectors or locations)")
            base = cq.Compound.makeCompound(shapes)
        return base.wrapped, base, picked
    if isinstance(shape, cq.Shape):
        return shape.wrapped, shape, None
    try:
        from OCP.TopoDS import TopoDS_Shape
    except ImportError:  # pragma: no cover
        TopoDS_Shape = ()
    if isinstance(shape, TopoDS_Shape):
        return shape, None, None
    raise CadError(
        f"cannot flatten a {type(shape).__name__}: give a cq.Workplane, a cq.Shape (Face, Shell, "
        "Solid...), an OCP TopoDS_Shape or a STEP/IGES/BREP file path"
    )


def _has_solid(wp) -> bool:
    try:
        wp.findSolid(searchStack=True, searchParents=True)
        return True
    except ValueError:
        return False


def _numbers_of(topo, faces):
    """1-based face numbers of cq.Face / TopoDS_Face objects inside ``topo``."""
    fmap = face_map(topo)
    out = []
    for f in faces:  # one iteration per selected face
        k = fmap.FindIndex(getattr(f, "wrapped", f))
        if k == 0:
            raise CadError("a selected face is not a face of the shape being flattened")
        out.append(int(k))
    return out


def select_faces(shape, faces=None):
    """Resolve a face selection to ``(TopoDS_Shape, numbers or None)``.

    Parameters
    ----------
    shape : cq.Workplane, cq.Shape, TopoDS_Shape, str or os.PathLike
    faces : None, int, str, cq.Face or a list of those
        None: the faces selected on a Workplane's stack, else all faces.  Integers and
        strings like ``"3"``, ``"Face3"``, ``"1,3,5-7"`` are 1-based face numbers; any other
        string is a CadQuery selector (``">Z"``, ``"%CYLINDER"``, ``"|X and >Y"``).

    Raises
    ------
    CadError
        A selector that matches no face, a number out of range.
    """
    topo, cqshape, picked = _as_topods(shape)
    if faces is None:
        return topo, (_numbers_of(topo, picked) if picked is not None else None)
    items = faces if isinstance(faces, (list, tuple)) else [faces]
    numbers = []
    for it in items:  # one iteration per selection item
        if isinstance(it, str):
            try:
                numbers += parse_face_list(it)
                continue
            except CadError:
                pass
            cq = _cq()
            base = cqshape if cqshape is not None else cq.Shape.cast(topo)
            try:
                sel = cq.Workplane("XY").add(base).faces(it).vals()
            except Exception as exc:
                raise CadError(f"face selector {it!r} is not valid: {exc}") from None
            if not sel:
                raise CadError(f"face selector {it!r} matches no face of the part")
            numbers += _numbers_of(topo, sel)
        elif hasattr(it, "wrapped"):
            numbers += _numbers_of(topo, [it])
        else:
            numbers.append(it)
    return topo, list(dict.fromkeys(numbers))


def flatten_faces(shape, faces=None, *, marks="auto", options: FlattenOptions | None = None, progress=None,
                  **kwargs) -> CadBlank:
    """Develop faces of a CAD shape into a flat blank.

    Parameters
    ----------
    shape : cq.Workplane, cq.Shape (Face, Shell, Solid...), OCP TopoDS_Shape, or a path
        The part, in mm.  A path is read with :func:`rreo_core.cad.load_shape`.
    faces : None, int, str or list
        See :func:`select_faces`: 1-based numbers (FreeCAD's ``FaceN``), selector strings.
    marks : "auto", "none" or list
        Marks carried onto ``blank.marks`` (:mod:`rreo_core.cad.marks`): ``"auto"`` bend lines,
        feature edges and centres of round holes; a list of ``cq.Edge`` / ``cq.Wire`` /
        ``cq.Vertex`` / OCP shapes, ``(x, y, z)`` points and ``(n, 3)`` polylines (the item
        ``"auto"`` adds the automatic ones); points off the surface raise ``MarkError``.
    options : FlattenOptions, optional
        All options at once; ``kwargs`` override single ones.
    progress : callable, optional
        ``progress(iteration, step) -> bool`` of the solver (True cancels).
    **kwargs
        Fields of :class:`rreo_core.FlattenOptions` (not the units, which CAD shapes carry,
        nor the DXF ones, which are arguments of ``to_dxf``): the tessellation's ``element``
        ("tri" | "quad"), ``size`` (mm), ``linear_deflection`` (mm), ``angular_deflection``
        (rad), ``seams`` ("auto" | "cut" | "weld" of :func:`rreo_core.cad.mesh_faces`, "none", or
        the B-rep edges to cut, "Edge12,Edge13", and only those), and
        the solver's ``theta``, ``nu``, ``tol``, ``max_iter``, ``init``, ``mode``, plus
        ``repair`` and ``force`` of :func:`rreo_core.blank.develop`, and the sheet's
        ``thickness`` (mm or "auto": measured on the faces' solid), ``k_factor`` and
        ``side`` ("auto" for faces of a solid): the neutral surface is developed
        (``metrics["sheet"]`` holds its record).  ``repair`` defaults
        to False here: the meshes are welded by topology and cut open along the seams of
        developable faces (a full cylinder face unrolls into its rectangle, a spherical cap
        stays uncut), and a position weld would close those cuts.

    Returns
    -------
    CadBlank
        The blank: ``outline``, ``metrics`` (with ``deflection``, ``repair`` (whether
        the engine's mesh repair ran) and ``seam_edges_cut``), ``to_dxf(path)``, ``to_cq()``.

    Raises
    ------
    InputError
        An unknown keyword (the message lists the valid ones) or a bad option value.
    CadError
        Bad shape or selection, faces that could not be meshed.
    ClosedSurfaceError
        The selected faces are closed (e.g. a whole solid) and ``seams`` is "weld" or "none":
        choose faces (under "auto" and "cut" they are opened along seams).
    QualityError
        The blank fails its quality certificate.
    """
    opts = FlattenOptions.build(options, allowed=cadquery_keywords(), **kwargs)
    topo, numbers = select_faces(shape, faces)
    meshes, info = mesh_faces(topo, numbers, **opts.mesh_kwargs(), **opts.sheet_kwargs())
    sources = [f"faces {','.join(str(n) for n in g)}" for g in info["groups"]]
    repair = False if opts.repair is None else opts.repair  # CAD meshes: see develop_cad_meshes
    try:
        blank = develop_cad_meshes(meshes, options=opts, repair=repair, sources=sources, progress=progress,
                                   neutral=info.pop("sheet", None), seam_polylines=info.pop("seam_brep_polylines", None))
    except MeshError as exc:  # say it in faces and edges, not mesh vertex ids
        raise (in_cad_terms(exc, topo, numbers) or exc) from None
    out = CadBlank(**{f.name: getattr(blank, f.name) for f in dataclasses.fields(blank)})
    out.info = dict(out.info)
    out.info.update(
        {
            "deflection": info["linear_deflection"],
            "angular_deflection": info["angular_deflection"],
            "repair": bool(repair),
            "seam_edges_cut": int(sum(info.get("seam_edges_cut", []))),
            "tessellation": {k: v for k, v in info.items() if k not in ("linear_deflection", "angular_deflection")},
        }
    )
    from .marks import attach_marks

    attach_marks(out, topo, info, marks)
    return out


def _workplane_flatten(self, faces=None, **kwargs):
    """``Workplane.flatten(faces=None, **kwargs)``: :func:`flatten_faces` on this Workplane."""
    return flatten_faces(self, faces, **kwargs)


def register():
    """Add ``cq.Workplane.flatten`` (CadQuery plugin style); a no-op without CadQuery."""
    try:
        import cadquery as cq
    except ImportError:
        return False
    cq.Workplane.flatten = _workplane_flatten
    return True


register()
