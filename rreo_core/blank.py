"""From surface meshes to a certified blank: the one engine behind the CLI, CadQuery and FreeCAD.

``develop(meshes, options=FlattenOptions(...))`` (or single options as keywords) repairs each mesh (weld, drop degenerate elements, orient),
splits it into connected patches, flattens every patch with :func:`rreo_core.flatten`,
turns it to its principal axes, lays the parts side by side without overlap, and issues a
quality certificate.  A failed certificate triggers a sound recovery (the other initial
map, then stronger damping), recorded in ``warnings``; if that fails too, ``develop``
raises :class:`QualityError` unless ``force=True``.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from .errors import InputError, QualityError
from .metrics import STRAIN_FIGURE
from .layout import side_by_side
from .mesh import SurfaceMesh
from .options import FlattenOptions
from .outline import Outline, outline
from .solver import FlatResult, flatten

#: Gap between parts laid side by side, in output units (mm).
PART_GAP_MM = 10.0
#: A part whose diagonal is outside this range (mm) is probably in another unit: a sheet-metal part
#: under 1 mm or over 100 m is warned about with the --units hint.
PLAUSIBLE_SIZE_MM = (1.0, 1e5)


@dataclasses.dataclass(eq=False)
class BlankPart:
    """One connected piece of a blank.

    Attributes
    ----------
    mesh : SurfaceMesh
        The (repaired) 3D mesh that was flattened, in mm.
    result : FlatResult
        The solver's result (``result.uv`` in the solver's own frame).
    transform : (2, 3) float
        Rigid placement ``uv_placed = uv @ R.T + t`` as ``[R | t]``.
    outline : Outline
        Boundary loops in the common plane of the blank.
    source : str
        Where the part came from (file, face numbers...).
    """

    mesh: SurfaceMesh
    result: FlatResult
    transform: np.ndarray
    outline: Outline
    source: str = ""

    @property
    def uv(self) -> np.ndarray:
        """(n, 2) flat positions placed in the blank's plane."""
        R, t = self.transform[:, :2], self.transform[:, 2]
        return self.result.uv @ R.T + t


@dataclasses.dataclass(eq=False)
class Blank:
    """A developed blank: one or more parts in one plane, with metrics and a certificate."""

    parts: list
    warnings: list
    certificate: object
    options: dict
    time_s: float = 0.0
    info: dict = dataclasses.field(default_factory=dict)
    #: list of :class:`rreo_core.marks.Mark` (bend lines, feature edges, points, user curves)
    marks: list = dataclasses.field(default_factory=list)

    @property
    def ok(self) -> bool:
        return bool(self.certificate is None or self.certificate.ok)

    @property
    def outline(self) -> Outline:
        """All loops of all parts (part index renumbered across the blank)."""
        loops = []
        for i, p in enumerate(self.parts):
            loops += [dataclasses.replace(lp, part=i) for lp in p.outline.loops]
        return Outline(tuple(loops))

    def mark_tolerance(self) -> float:
        """Largest distance (mm) of a mark from the surface: the ``mark_tolerance`` option, or
        :data:`rreo_core.marks.MARK_TOLERANCE_MM` plus the mesh's deviation from the exact surface."""
        from .marks import MARK_TOLERANCE_MM

        given = (self.options or {}).get("mark_tolerance")
        return float(given) if given is not None else MARK_TOLERANCE_MM + float(self.info.get("surface_deviation", 0.0))

    def to_2d(self, xyz, tolerance=None):
        """(n, 2) flat positions (mm, the outline's frame) of points (3,) or (n, 3) on the surface.

        ``xyz`` is in the input's unit; points farther than ``tolerance`` (default
        :meth:`mark_tolerance`) from the surface raise :class:`rreo_core.errors.MarkError`
        naming them.  See :mod:`rreo_core.marks`.
        """
        from .marks import SurfaceMap

        return SurfaceMap.of_blank(self).to_2d(xyz, self.mark_tolerance() if tolerance is None else tolerance)

    def to_3d(self, uv, tolerance=None):
        """(n, 3) surface points (the input's unit) of flat points (2,) or (n, 2) of the blank (mm).

        Points farther than ``tolerance`` (default :meth:`mark_tolerance`) from the blank
        (outside it, inside a hole) raise :class:`rreo_core.errors.MarkError`.
        """
        from .marks import SurfaceMap

        return SurfaceMap.of_blank(self).to_3d(uv, self.mark_tolerance() if tolerance is None else tolerance)

    def add_marks(self, items, tolerance=None, kind="mark"):
        """Map points (3,) and polylines (k, 3) on the surface onto the blank and append them to
        :attr:`marks` (labelled ``marks[i]``, ``i`` the index in ``items``); returns the new marks."""
        from .marks import SurfaceMap, user_marks

        tol = self.mark_tolerance() if tolerance is None else tolerance
        new = user_marks(SurfaceMap.of_blank(self), items, tol, kind)
        self.marks.extend(new)
        return new

    @property
    def metrics(self) -> dict:
        """Metrics of the whole blank (JSON-ready): area-weighted over parts where averaged."""
        ps = [p.result.metrics for p in self.parts]
        a3 = np.array([m["area_3d"] for m in ps])
        w = a3 / a3.sum()
        nel = np.array([p.mesh.n_elements for p in self.parts], dtype=float)
        loops = []
        for i, p in enumerate(self.parts):
            for lp, li in zip(p.outline.loops, _loop_lengths(p)):
                loops.append(dict(li, part=i, is_outer=bool(lp.is_outer), n_points=int(len(lp.points))))
        out = {
            "d_area": float(np.sum(w * [m["d_area"] for m in ps])),
            "angle_distortion": float(np.average([m["angle_distortion"] for m in ps], weights=nel)),
            "angle_error_deg": float(np.average([m["angle_error_deg"] for m in ps], weights=nel)),
            "edge_rms": float(np.sqrt(np.average([m["edge_rms"] ** 2 for m in ps], weights=nel))),
            "max_area_strain": float(max(m["max_area_strain"] for m in ps)),
            "max_area_strain_raw": float(max(m["max_area_strain_raw"] for m in ps)),
            "strain_radius": max((m["strain_radius"] for m in ps if "strain_radius" in m), default=0.0),
            "max_area_strain_figure": STRAIN_FIGURE,
            "flipped": int(sum(m["flipped"] for m in ps)),
            "self_intersections": int(sum(m.get("self_intersections", 0) for m in ps)),
            "iterations": int(max(p.result.iterations for p in self.parts)),
            "converged": bool(all(p.result.converged for p in self.parts)),
            "stop_reason": _join_reasons(p.result.stop_reason for p in self.parts),
            "area_3d": float(a3.sum()),
            "area_2d": float(sum(m["area_2d"] for m in ps)),
            "area_ratio": float(sum(m["area_2d"] for m in ps) / a3.sum()),
            "blank_area": float(self.outline.area),
            "loops": loops,
            "n_parts": len(self.parts),
            "n_holes": int(sum(len(p.outline.holes) for p in self.parts)),
            "size": _size(self.outline),
            "elements": {
                "triangles": int(sum(len(p.mesh.triangles) for p in self.parts)),
                "quads": int(sum(len(p.mesh.quads) for p in self.parts)),
                "vertices": int(sum(p.mesh.n_vertices for p in self.parts)),
            },
            "time_s": float(self.time_s),
            "warnings": list(self.warnings),
            "options": dict(self.options),
            "certificate": None if self.certificate is None else self.certificate.to_dict(),
            "parts": [
                {k: v for k, v in p.result.metrics.items() if k != "loops"}
                | {"iterations": p.result.iterations, "converged": p.result.converged, "stop_reason": p.result.stop_reason, "source": p.source, "init": p.result.options.get("init")}
                for p in self.parts
            ],
        }
        out["marks"] = [m.to_dict() for m in self.marks]
        out.update(self.info)
        return out


def _size(o: Outline):
    x0, y0, x1, y1 = o.bounds()
    return {"width": float(x1 - x0), "height": float(y1 - y0)}


def _join_reasons(reasons):
    rs = list(dict.fromkeys(reasons))
    return rs[0] if len(rs) == 1 else ",".join(rs)


def _loop_lengths(p: BlankPart):
    v = p.mesh.vertices
    uv = p.uv
    out = []
    for lp in p.outline.loops:  # one per loop
        ids = lp.vertex_ids
        out.append(
            {
                "length_3d": float(np.linalg.norm(np.roll(v[ids], -1, axis=0) - v[ids], axis=1).sum()),
                "length_2d": float(np.linalg.norm(np.roll(uv[ids], -1, axis=0) - uv[ids], axis=1).sum()),
            }
        )
    return out


def view_transform(mesh: SurfaceMesh, uv: np.ndarray) -> np.ndarray:
    """(2, 3) rigid transform turning the blank the way the part is seen from its top.

    The part is viewed along its area-weighted average normal with the global X axis
    (or Y, if the normal is close to X) pointing right; the blank is rotated (never
    mirrored) to best match that view (2D Procrustes), so the blank on screen and in the
    DXF looks like the part seen from above.
    """
    from .initial import plane_basis, average_normal
    from .local import rigid_fit

    e1, e2 = plane_basis(average_normal(mesh))
    ok = np.isfinite(uv).all(axis=1)
    p = np.stack([mesh.vertices[ok] @ e1, mesh.vertices[ok] @ e2], axis=1)
    R, t = rigid_fit(uv[ok], p)  # the same rigid registration as eq. (1)-(4)
    return np.hstack([R, t[:, None]])


def _develop_once(mesh, options, progress, radius=None):
    """(result, outline, certificate) of one flatten, without recovery (a relief-cut trial)."""
    r = _attempt(mesh, options, progress, radius)
    ol = outline(mesh, r.uv, allow_folded=True)
    return r, ol, _certify(mesh, r.uv, ol, r)


def _cut_info(opened, placed, opts) -> dict:
    """The blank's ``cuts`` (:func:`rreo_core.cuts.cut_records`) and the strain before and after them."""
    from .cuts import blank_strain

    records = [rec for i, (op, p) in enumerate(zip(opened, placed)) for rec in op.records(p.uv, i)]
    if not records and opts.max_strain is None:
        return {}
    out = {"cuts": records}
    rel = [op.relief for op in opened if op.relief is not None]
    if rel:
        out["max_area_strain_before_cuts"] = max(r.strain_before for r in rel)
        out["max_area_strain_after_cuts"] = max(blank_strain(p.result) for p in placed)
        out["strain_limit_reached"] = bool(out["max_area_strain_after_cuts"] <= opts.max_strain)
        out["relief_flattens"] = int(sum(r.flattens for r in rel))
        out["relief_time_s"] = float(sum(r.time_s for r in rel))
        out["relief_stop_reason"] = ",".join(dict.fromkeys(r.stop_reason for r in rel))
        out["relief_cut_times_s"] = [float(t) for r in rel for t in r.cut_times]
    return out


def _attempt(mesh, options, progress, radius=None):
    """One flatten; with ``radius`` its ``max_area_strain`` is the disc figure of that radius."""
    from .memory import memory_guard
    from .metrics import restate_strain

    with memory_guard(mesh.n_elements):  # a solver's failed allocation is exit 2, not an internal error
        r = flatten(mesh, progress=progress, **options)
    if radius is not None:
        restate_strain(mesh, r, radius)
    return r


def _certify(mesh, uv, ol, result):
    from .quality import certify

    return certify(mesh, uv, ol, result)


#: The advice for a closed surface: relief cuts are what makes a blank of it.
_RELIEF_ADVICE = "give a strain limit (MaxStrain in FreeCAD, --max-strain on the command line), e.g. 0.05"
_CLOSED_STILL_CURVED = ("the surface is closed (genus {genus}): cut open along seams it is still far from "
                        "developable; " + _RELIEF_ADVICE + ", or select fewer faces")


def _refuse_closed_without_relief(mesh: SurfaceMesh, where: str = "") -> None:
    """Raise ClosedSurfaceError for a closed genus-0 patch that is to be developed without relief cuts.

    Its angle defects add up to 4 pi (Gauss-Bonnet) and a seam leaves all of it to be
    stretched into the blank: the solve would take minutes to fail its certificate.  Only
    relief cuts (a strain limit) make a blank of it; ``force`` develops it anyway.  A closed
    surface of higher genus may have little curvature in all (a torus: none), so it is tried.
    """
    from . import cuts as cutting
    from .errors import ClosedSurfaceError

    if len(mesh.boundary_halfedges()) == 0 and cutting.euler_genus(mesh)[0] == 0:
        raise ClosedSurfaceError(f"{where + ': ' if where else ''}a closed surface (a whole sphere or solid) "
                                 "cannot be developed without relief cuts: " + _RELIEF_ADVICE)


def _was_closed(opened) -> bool:
    """The patch had no boundary before its seams were cut."""
    return len(opened.base.boundary_halfedges()) == 0


def develop(meshes, *, options: FlattenOptions | None = None, progress=None, sources=None, neutral=None,
            outward: bool = False, **kwargs) -> Blank:
    """Develop one or more surface meshes into a certified flat blank.

    Parameters
    ----------
    meshes : SurfaceMesh or list of SurfaceMesh
        Each may hold several connected patches; every patch becomes a part.
    options : FlattenOptions, optional
        The options (default :class:`FlattenOptions` ``()``); ``kwargs`` override single ones.
        Used here: the solver group (``theta``, ``nu``, ``tol``, ``max_iter``, ``init``,
        ``mode`` of :func:`flatten`), ``units`` / ``units_scale`` (factor to millimetres,
        1000 for metres), ``repair`` (weld duplicated vertices, drop zero-area elements and
        fix orientation first, each change reported in ``warnings``; None means True here)
        and ``force`` (return a blank that fails its quality certificate instead of raising);
        ``seams`` (a surface that is no disk is opened along seams, :mod:`rreo_core.cuts`),
        ``max_strain`` and ``kerf`` (relief cuts until the max |area strain| holds); the cuts
        are in ``Blank.info["cuts"]``.
    progress : callable, optional
        ``progress(iteration, step) -> bool`` passed to the solver (True cancels).
    sources : list of str, optional
        A label per input mesh (file name, face numbers) kept on the parts.
    neutral : dict, optional
        The CAD path's record (:func:`rreo_core.cad.thickness.neutral_cad_vertices`): the
        meshes are already the neutral surface; kept as ``info["sheet"]``.  Otherwise a
        ``thickness`` option moves each mesh to its neutral surface here
        (:func:`rreo_core.thickness.to_neutral`).
    outward : bool
        The meshes are faces of a solid oriented out of it (CAD tessellations), so
        ``side="auto"`` puts the material behind their normals.
    **kwargs
        Fields of :class:`FlattenOptions`, e.g. ``nu=0.45, repair=False``.

    Returns
    -------
    Blank
        ``options`` holds every option used (:meth:`FlattenOptions.to_dict`).

    Raises
    ------
    InputError
        Bad meshes (closed, non-manifold, ...) or options: the message says what to do.
    QualityError
        The blank fails its certificate after recovery (``force=False``).
    """
    opts = FlattenOptions.build(options, **kwargs)
    flatten_options = opts.solver_kwargs()
    units_scale = opts.scale
    repair = opts.repair is not False
    force = opts.force
    # the CLI passes force=True to keep a failing blank for its --json and --report: whether the
    # user forced the development is the force of the options they gave
    user_force = options.force if options is not None else force
    from . import cuts as cutting

    rule = cutting.seam_rule(opts.seams)
    t0 = time.perf_counter()
    if isinstance(meshes, SurfaceMesh):
        meshes = [meshes]
    meshes = list(meshes)
    if not meshes:
        raise InputError("nothing to flatten: no surface was given")
    sources = list(sources) if sources is not None else [""] * len(meshes)
    warnings = []
    patches = []
    sheets = [] if neutral is None else [neutral]
    warnings += list(neutral.get("warnings", [])) if neutral else []
    for k, mesh in enumerate(meshes):
        if not isinstance(mesh, SurfaceMesh):
            raise InputError(f"item {k} of meshes is {type(mesh).__name__}, not a SurfaceMesh")
    for mesh, src in zip(meshes, sources):  # one per input mesh
        where = f"{src}: " if src else ""
        if units_scale != 1.0:
            mesh = SurfaceMesh(mesh.vertices * float(units_scale), mesh.triangles, mesh.quads)
        size = float(np.linalg.norm(np.ptp(mesh.vertices[mesh.used_vertices], axis=0)))
        if not (PLAUSIBLE_SIZE_MM[0] <= size <= PLAUSIBLE_SIZE_MM[1]):
            warnings.append(f"{where}the part is {size:.3g} mm across: if the file is not in millimetres, "
                            "say its unit (--units m / in / ...)")
        if repair:
            from .repair import repair as repair_mesh

            mesh, w, vmap, *_ = repair_mesh(mesh)
            warnings += [f"{where}{x}" for x in w]
            if rule is not None and not isinstance(rule, str):
                rule = vmap[rule]
        from .repair import QUAD_FOLD_DEG, split_folded_quads, split_pinched_vertices

        mesh, n_warped, fold = split_folded_quads(mesh)
        if n_warped:
            warnings.append(f"{where}split {n_warped} warped quad(s) folded more than {QUAD_FOLD_DEG:g} deg (up to "
                            f"{fold:.1f} deg) into two triangles each: as quads their edges would shrink in the blank")
        mesh, n_split, _ = split_pinched_vertices(mesh)
        if n_split:
            warnings.append(f"{where}split {n_split} vertex(es) where separate fans of elements touch "
                            "(a hole touching the boundary, or parts touching at a corner)")
        mesh.check_topology(require_boundary=rule is None)
        if opts.thickness is not None and neutral is None:
            from .thickness import to_neutral

            mesh, rec = to_neutral(mesh, opts.thickness, opts.k_factor, opts.side, outward=outward, where=where)
            sheets.append(rec)
            warnings += [f"{where}{x}" for x in rec["warnings"]]
        comps = mesh.split_components()
        if len(comps) > 1:
            warnings.append(f"{src + ': ' if src else ''}{len(comps)} separate patches are flattened as separate parts")
        for k, (sub, vids) in enumerate(comps):
            name = src if len(comps) == 1 else f"{src} patch {k + 1}".strip()
            if opts.max_strain is None and not user_force:
                _refuse_closed_without_relief(sub, name)
            patches.append((cutting.open_patch(sub, rule, vids), name))
    warnings += cutting.describe([op for op, _ in patches])
    from .memory import check_memory_of_parts

    check_memory_of_parts([op.mesh.n_elements for op, _ in patches])
    parts = []
    certs = []
    opened = []
    radius = _strain_radius(opts, [op.base for op, _ in patches], sheets)
    for op, src in patches:  # one per part
        if opts.max_strain is not None:
            trial = dict(flatten_options, tol=max(flatten_options["tol"], cutting.TRIAL_TOL))
            op = op.relieved(cutting.relieve(op.mesh, lambda m, uv: _develop_once(m, dict(trial, start=uv), progress,
                                                                                radius),
                                             opts.max_strain, kerf=opts.kerf, max_cuts=opts.max_cuts,
                                             max_seconds=opts.max_cut_seconds, radius=radius))
        opened.append(op)
        sub = op.mesh
        r = _attempt(sub, flatten_options, progress, radius)
        if r.stop_reason == "cancelled":
            from .errors import Cancelled

            raise Cancelled("flattening was cancelled")
        ol = outline(sub, r.uv, allow_folded=True)
        cert = _certify(sub, r.uv, ol, r)
        if not cert.ok and _recovery_is_sound(sub, r):
            for alt in _recoveries(flatten_options, r):
                r2 = _attempt(sub, alt, progress, radius)
                ol2 = outline(sub, r2.uv, allow_folded=True)
                c2 = _certify(sub, r2.uv, ol2, r2)
                if len(c2.failures) < len(cert.failures) or c2.ok:
                    r, ol, cert = r2, ol2, c2
                    r.warnings.append("recovered: " + ", ".join(f"{k}={v}" for k, v in alt.items() if flatten_options.get(k) != v))
                if cert.ok:
                    break
        if not cert.ok and opts.max_strain is None and _was_closed(op):
            # the headline says what is wrong: the other failures follow from the missing relief cuts
            cert.failures.insert(0, _CLOSED_STILL_CURVED.format(genus=cutting.euler_genus(op.base)[0]))
        warnings += [f"{src}: {w}" if src else w for w in r.warnings]
        parts.append((sub, r, ol, src))
        certs.append(cert)
    # place the parts left to right as seen from the top, bottom-aligned at y = 0
    views, bounds = [], []
    for sub, r, ol, _ in parts:
        bid = np.concatenate([lp.vertex_ids for lp in ol.outer])
        T = view_transform(sub, r.uv)
        uvp = (r.uv @ T[:, :2].T + T[:, 2])[bid]
        views.append(T)
        bounds.append(np.concatenate([np.nanmin(uvp, axis=0), np.nanmax(uvp, axis=0)]))
    placed = []
    for (sub, r, ol, src), T, off in zip(parts, views, side_by_side(np.array(bounds).reshape(-1, 4), PART_GAP_MM)):
        T[:, 2] += off
        R, t = T[:, :2], T[:, 2]
        olp = Outline(tuple(dataclasses.replace(lp, points=lp.points @ R.T + t) for lp in ol.loops))
        placed.append(BlankPart(sub, r, T, olp, src))
    cert = _merge_certificates(certs, placed)
    if opts.max_strain is not None:
        warnings += cutting.describe(opened, opts.max_strain)[-1:]
    blank = Blank(placed, warnings, cert, opts.to_dict(), time.perf_counter() - t0, _cut_info(opened, placed, opts))
    if sheets:
        from .thickness import merge_records

        blank.info["sheet"] = merge_records(sheets)
    if not blank.ok and not force:
        raise QualityError("the blank failed its quality check: " + "; ".join(cert.failures), cert, blank)
    return blank


def _strain_radius(opts, meshes, sheets) -> float:
    """The ``strain_radius`` option, or its default (:func:`rreo_core.metrics.default_strain_radius`)
    from the sheet thickness or the largest part's diagonal (mm)."""
    if opts.strain_radius is not None:
        return float(opts.strain_radius)
    from .metrics import default_strain_radius

    given = [r.get("thickness") for r in sheets if isinstance(r.get("thickness"), (int, float))]
    diag = max(float(np.linalg.norm(np.ptp(m.vertices[m.used_vertices], axis=0))) for m in meshes)
    return default_strain_radius(diag, max(given) if given else None)


#: Total absolute angle defect (rad) above which a folded blank is not retried: the
#: surface holds more curvature than a hemisphere (2 pi) and needs cuts, not another start.
HOPELESS_ANGLE_DEFECT = 2.0 * np.pi
#: ... together with this fraction of flipped elements.
HOPELESS_FLIPPED_FRACTION = 0.01


def _recovery_is_sound(mesh, result) -> bool:
    """Another start or damping can help a blank that failed, unless it is hopeless."""
    from .metrics import total_angle_defect

    folded = result.metrics["flipped"] > HOPELESS_FLIPPED_FRACTION * mesh.n_elements
    return not (folded and total_angle_defect(mesh) > HOPELESS_ANGLE_DEFECT)


#: Iteration cap of a recovery attempt: converged runs in benchmarks/RESULTS.md take 8-29
#: iterations, so a start or damping that helps fits well within it; libigl's head-mask
#: mesh (face.obj) spent 40 s of its 109 s in two hopeless retries without the cap.
RECOVERY_MAX_ITER = 60


def _recoveries(options, result):
    """Sound alternatives to try when a blank fails its certificate."""
    init = result.options.get("init")
    cap = min(int(options.get("max_iter", RECOVERY_MAX_ITER)), RECOVERY_MAX_ITER)
    alts = []
    if init != "floater":
        alts.append(dict(options, init="floater", max_iter=cap))
    else:
        alts.append(dict(options, init="lscm", max_iter=cap))
    alts.append(dict(options, theta=0.4, init="floater", max_iter=cap))
    return alts


def _merge_certificates(certs, parts):
    from .quality import Certificate, certify_layout

    checks = {}
    failures = []
    for i, c in enumerate(certs):
        for k, v in c.checks.items():
            key = k if len(certs) == 1 else f"part{i + 1}.{k}"
            checks[key] = v
        failures += [f if len(certs) == 1 else f"part {i + 1}: {f}" for f in c.failures]
    if len(parts) > 1:
        ok, detail = certify_layout([p.outline for p in parts])
        checks["parts_do_not_overlap"] = (ok, detail)
        if not ok:
            failures.append(detail)
    return Certificate(ok=not failures, checks=checks, failures=failures)
