"""The blank's quality certificate: never a silent wrong blank.

:func:`certify` checks a flattened mesh and its outline and says, in words a person can act
on, why a blank must not be cut: folded elements, boundary loops that cross themselves or
each other, holes outside their outer loop, overlapping parts, no convergence, an
implausible blank area, NaN.  :func:`certify_layout` checks that separately flattened parts
placed in one plane do not overlap.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .errors import MeshError
from .geometry2d import points_in_polygon, segment_pair_points, segments_intersect_any
from .mesh import SurfaceMesh
from .meshcheck import is_tube, mesh_defects
from .metrics import flipped_elements

#: Allowed relative deviation of the blank area from the surface area: |A_2d / A_3d - 1|.
#: Sheet metal stretches by a few percent at most; a blank 20 % off is not a development.
AREA_RATIO_BOUND = 0.2
#: Allowed relative change of a boundary loop's length from the surface to the blank:
#: |L_2d / L_3d - 1|.  A tube opened into a ring (it needs a cut) changes its loops by tens of
#: percent; a spherical cap of 60 degrees under area-preserving flattening by about 15 %.
LOOP_LENGTH_BOUND = 0.2
#: At most this many locations are named in one message.
MAX_PLACES = 3

_NON_DEVELOPABLE = "the surface is strongly non-developable: cut it into patches"
#: Flipped elements are blamed on the 3D mesh when at least this fraction of them touch a fold,
#: needle or near-zero element of it (:func:`rreo_core.meshcheck.mesh_defects`).
MESH_DEFECT_FLIP_FRACTION = 0.5
_MESH_DEFECT = ("a defect of the 3D mesh, not of the surface: mesh it again (a coarser --linear-deflection, "
                "or --size for gmsh triangles) or repair the mesh file")
_TUBE = ("the surface is a tube (a closed band with {n} boundary loops): no blank represents it without a cut "
         "from one boundary loop to another; select fewer faces or cut it open")


@dataclasses.dataclass(frozen=True)
class Certificate:
    """Outcome of the quality checks of a blank.

    Attributes
    ----------
    ok : bool
        Every check passed.
    checks : dict
        ``name -> (passed: bool, detail: str)``.
    failures : list of str
        One actionable sentence per failed check.
    """

    ok: bool
    checks: dict
    failures: list

    def to_dict(self) -> dict:
        """A JSON-ready dictionary."""
        return {
            "ok": bool(self.ok),
            "failures": list(self.failures),
            "checks": {k: {"passed": bool(p), "detail": d} for k, (p, d) in self.checks.items()},
        }


def _fmt(p) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in np.asarray(p, dtype=float)) + ")"


def _places(pts) -> str:
    pts = np.asarray(pts)[:MAX_PLACES]
    return ", ".join(_fmt(p) for p in pts)


def _element_centroids(mesh: SurfaceMesh, pts) -> np.ndarray:
    return np.concatenate([pts[mesh.triangles].mean(axis=1), pts[mesh.quads].mean(axis=1)])


# ---------------------------------------------------------------------------- loops
def _loop_checks(loop_points, loop_part, loop_outer, names):
    """Intersections between / within loops and the nesting of holes and parts.

    Returns a dict ``name -> (passed, detail, failure or None)``.
    """
    out = {}
    pairs = segments_intersect_any(loop_points)
    where = segment_pair_points(loop_points, pairs)
    pr = np.asarray(pairs, dtype=np.int64).reshape(-1, 4)
    li, lj = pr[:, 0], pr[:, 2]
    same = li == lj
    part = np.asarray(loop_part)
    between = ~same & (part[li] == part[lj]) if len(pr) else np.zeros(0, bool)
    across = ~same & (part[li] != part[lj]) if len(pr) else np.zeros(0, bool)
    if same.any():
        loops_bad = np.unique(li[same])
        k = loops_bad[0]
        many = f" ({len(loops_bad)} loops cross themselves)" if len(loops_bad) > 1 else ""
        head = f"{names[k]} crosses itself near {_places(where[same][li[same] == k])}{many}"
    else:
        head = None
    out["loops_do_not_self_intersect"] = _verdict(
        head, "the blank overlaps itself at its edge", f"{len(loop_points)} loops, none crosses itself"
    )
    if between.any():
        a, b = li[between][0], lj[between][0]
        n_pairs = len(np.unique(pr[between][:, [0, 2]], axis=0))
        many = f" ({n_pairs} pairs of loops overlap)" if n_pairs > 1 else ""
        head = f"{names[a]} and {names[b]} overlap near {_places(where[between])}{many}"
    else:
        head = None
    out["loops_do_not_overlap"] = _verdict(
        head, "a hole runs into the outer contour or another hole", "no two boundary loops of a part cross or touch"
    )
    # nesting: a hole's first point must be inside the material of its part without the hole
    # (odd count against the part's other loops); loops are known not to cross if the checks
    # above passed, so one point decides
    outer_idx = np.flatnonzero(loop_outer)
    holes = np.flatnonzero(~np.asarray(loop_outer, dtype=bool))
    bad_holes = []
    for k in holes:  # one per hole
        others = [loop_points[j] for j in np.flatnonzero(part == part[k]) if j != k]
        if not points_in_polygon(loop_points[k][:1], others)[0]:
            bad_holes.append(k)
    head = None
    if bad_holes:
        k = bad_holes[0]
        many = f"; {len(bad_holes)} holes are misplaced" if len(bad_holes) > 1 else ""
        head = f"{names[k]} lies outside its outer loop or inside another hole (near {_fmt(loop_points[k][0])}){many}"
    out["holes_inside_outer"] = _verdict(head, "the blank folds over", f"{len(holes)} holes, all inside")
    # parts: no crossing between loops of different parts, no part inside another's material
    msgs = []
    if across.any():
        a, b = li[across][0], lj[across][0]
        msgs.append(f"parts {part[a] + 1} and {part[b] + 1} overlap near {_places(where[across])}")
    parts = np.unique(part)
    if len(parts) > 1:
        firsts = np.array([loop_points[k][0] for k in outer_idx])
        for pp in parts:  # one per part
            mine = [loop_points[j] for j in np.flatnonzero(part == pp)]
            inside = points_in_polygon(firsts, mine) & (part[outer_idx] != pp)
            if inside.any():
                o = outer_idx[np.flatnonzero(inside)[0]]
                msgs.append(f"part {part[o] + 1} lies on top of part {pp + 1} (near {_fmt(loop_points[o][0])})")
    if msgs:
        msg = "; ".join(msgs) + ": move the parts apart"
        out["parts_do_not_overlap"] = (False, msg, msg)
    else:
        out["parts_do_not_overlap"] = (True, f"{len(parts)} parts, none overlapping", None)
    return out


def _loop_length_check(mesh, loops):
    """``(name, passed, detail)``: each loop keeps its length within ``LOOP_LENGTH_BOUND``."""
    v = mesh.vertices
    ratio = np.array(
        [
            lp.length / max(float(np.linalg.norm(np.roll(v[lp.vertex_ids], -1, axis=0) - v[lp.vertex_ids], axis=1).sum()), 1e-300)
            for lp in loops  # one per loop
        ]
    )
    bad = np.flatnonzero(~(np.abs(ratio - 1) < LOOP_LENGTH_BOUND))
    if len(bad) == 0:
        worst = float(np.max(np.abs(ratio - 1)))
        return "loop_lengths", True, f"boundary loop lengths kept within {100 * worst:.3g} %"
    k = int(bad[np.argmax(np.abs(ratio[bad] - 1))])
    names = _loop_names(loops)
    return (
        "loop_lengths",
        False,
        f"{names[k]} is {ratio[k]:.3g} times its length on the surface"
        + (f" ({len(bad)} loops change length by more than {100 * LOOP_LENGTH_BOUND:.0f} %)" if len(bad) > 1 else "")
        + ": the blank is badly stretched there; a tube or a closed band needs a cut, a strongly "
        "curved surface must be cut into patches",
    )


def _verdict(head, why, ok_detail):
    """``(passed, detail, failure)`` of a loop check; ``head`` None means passed."""
    if head is None:
        return True, ok_detail, None
    msg = f"{head}: {why}; {_NON_DEVELOPABLE}"
    return False, msg, msg


def _loop_names(loops):
    names = []
    for i, lp in enumerate(loops):  # one per loop
        names.append(f"boundary loop {i} ({'outer contour' if lp.is_outer else 'hole'} of part {lp.part + 1})")
    return names


def certify_layout(outlines):
    """Check that parts laid out in one plane do not overlap.

    Parameters
    ----------
    outlines : sequence of Outline
        One outline per part, in the common plane.

    Returns
    -------
    (ok: bool, detail: str)
    """
    loops, part, outer = [], [], []
    for k, ol in enumerate(outlines):  # one per part
        for lp in ol.loops:  # one per loop
            loops.append(lp.points)
            part.append(k)
            outer.append(lp.is_outer)
    if not loops:
        return True, "no parts"
    checks = _loop_checks(loops, part, outer, [f"loop {i}" for i in range(len(loops))])
    ok, detail, _ = checks["parts_do_not_overlap"]
    return ok, detail


# ---------------------------------------------------------------------------- certificate
def certify(mesh: SurfaceMesh, uv, outline, result=None) -> Certificate:
    """Check a flat blank; every failure comes with a sentence that says what to do.

    Checks (names of ``Certificate.checks``):

    - ``finite``: no NaN/inf among the flat positions of used vertices.
    - ``no_flipped_elements``: see :func:`rreo_core.metrics.flipped_elements`.
    - ``loops_do_not_self_intersect``, ``loops_do_not_overlap``: boundary loops neither
      cross themselves nor each other (proper crossings, touching, collinear overlaps).
    - ``holes_inside_outer``: every hole lies inside its part's outer loop and in no other hole.
    - ``parts_do_not_overlap``: loops of different parts neither cross nor nest.
    - ``loop_lengths``: every boundary loop keeps its 3-D length within ``LOOP_LENGTH_BOUND``
      (a tube opened into a ring fails here).
    - ``converged``: ``result.converged`` (only when ``result`` is given).
    - ``area_ratio``: ``|A_2d / A_3d - 1| < AREA_RATIO_BOUND`` with ``A_2d`` the sum of signed
      flat element areas.

    Parameters
    ----------
    mesh : SurfaceMesh
    uv : (n, 2) float
        Flat positions (NaN allowed for vertices no element uses).
    outline : Outline
        The loops of the flat blank (:func:`rreo_core.outline.outline`).
    result : FlatResult, optional
        The solver result (``converged``, ``stop_reason``, ``iterations``).

    Returns
    -------
    Certificate

    Examples
    --------
    >>> from rreo_core.outline import outline
    >>> m = SurfaceMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], quads=[[0, 1, 2, 3]])
    >>> uv = m.vertices[:, :2]
    >>> certify(m, uv, outline(m, uv)).ok
    True
    """
    uv = np.asarray(uv, dtype=float)
    if uv.shape != (mesh.n_vertices, 2):
        raise MeshError(f"uv must be (n, 2) with n = {mesh.n_vertices} (the mesh's vertices), got {uv.shape}")
    checks = {}
    failures = []

    def record(name, passed, detail, failure=None):
        # failure: the sentence for ``failures`` (default ``detail``; "" adds none)
        checks[name] = (bool(passed), detail)
        if not passed and failure != "":
            failures.append(detail if failure is None else failure)

    used = mesh.used_vertices
    bad_uv = used & ~np.isfinite(uv).all(axis=1)
    if bad_uv.any():
        msg = (
            f"the flat positions of {int(bad_uv.sum())} vertices are NaN or infinite (first: vertex "
            f"{int(np.flatnonzero(bad_uv)[0])}): the solver failed; try another initial map or report it"
        )
        record("finite", False, msg)
        for name in ("no_flipped_elements", "loops_do_not_self_intersect", "loops_do_not_overlap",
                     "holes_inside_outer", "parts_do_not_overlap", "loop_lengths", "area_ratio"):
            record(name, False, "not checked: the flat positions are not finite", "")
    else:
        record("finite", True, "all flat positions are finite")
        _geometry_checks(mesh, uv, outline, record)
    if result is not None:
        conv = bool(getattr(result, "converged", False))
        reason = getattr(result, "stop_reason", "?")
        its = getattr(result, "iterations", "?")
        if conv:
            record("converged", True, f"converged after {its} iterations")
        else:
            record(
                "converged",
                False,
                f"the solver did not converge ({reason} after {its} iterations): raise max_iter, "
                "lower theta or check the input surface",
            )
    if failures and is_tube(mesh):
        # the headline says what is wrong: every other failure follows from the missing cut
        failures.insert(0, _TUBE.format(n=len(mesh.boundary_loops())))
    return Certificate(ok=not failures, checks=checks, failures=failures)


def _flip_cause(mesh, flip):
    """``(at_defects: bool, clause)``: do the flipped elements sit on folds, needles or near-zero
    elements of the 3D mesh (or share a vertex with one)?"""
    found = mesh_defects(mesh)
    if found.ok:
        return False, ""
    near = np.zeros(mesh.n_vertices, dtype=bool)
    bad = found.bad
    nt = len(mesh.triangles)
    near[mesh.triangles[bad[:nt]].ravel()] = True
    near[mesh.quads[bad[nt:]].ravel()] = True
    touch = np.concatenate([near[mesh.triangles].any(axis=1), near[mesh.quads].any(axis=1)])
    at = int((flip & touch).sum())
    return at >= MESH_DEFECT_FLIP_FRACTION * int(flip.sum()), f"{at} of them at {found.describe()}"


def _geometry_checks(mesh, uv, outline, record):
    m = mesh.n_elements
    flip = flipped_elements(mesh, uv)
    nf = int(flip.sum())
    if nf:
        # name the worst places: most negative flat area first
        cen3 = _element_centroids(mesh, mesh.vertices)[flip]
        cen2 = _element_centroids(mesh, uv)[flip]
        mirrored = " (the flat pattern is mirrored)" if nf > m / 2 else ""
        at_defects, clause = _flip_cause(mesh, flip)
        cause = f" ({clause}): {_MESH_DEFECT}" if at_defects else f"; {_NON_DEVELOPABLE}"
        record(
            "no_flipped_elements",
            False,
            f"the blank folds over itself: {nf} of {m} elements are flipped{mirrored}, near "
            f"{_places(cen3)} on the surface ({_places(cen2)} in the blank){cause}",
        )
    else:
        record("no_flipped_elements", True, f"{m} elements, none flipped")
    loops = list(outline.loops)
    if not loops:
        msg = "the blank has no boundary loop: the surface is closed; select fewer faces or add a cut"
        for name in ("loops_do_not_self_intersect", "loops_do_not_overlap", "holes_inside_outer",
                     "parts_do_not_overlap"):
            record(name, False, msg, msg if name == "loops_do_not_self_intersect" else "")
    else:
        res = _loop_checks(
            [lp.points for lp in loops], [lp.part for lp in loops], [lp.is_outer for lp in loops], _loop_names(loops)
        )
        for name, (passed, detail, failure) in res.items():
            record(name, passed, detail, failure)
    if loops:
        record(*_loop_length_check(mesh, loops))
    a3 = mesh.area()
    t, q = mesh.triangles, mesh.quads
    x, y = uv[:, 0], uv[:, 1]
    a2 = 0.0
    for el in (t, q):  # two blocks: shoelace over each element's corners
        if len(el):
            a2 += 0.5 * float(np.sum(x[el] * y[np.roll(el, -1, axis=1)] - x[np.roll(el, -1, axis=1)] * y[el]))
    ratio = a2 / a3 if a3 > 0 else np.nan
    detail = f"blank area {a2:.6g} = {ratio:.4g} x surface area {a3:.6g} (allowed 1 +- {AREA_RATIO_BOUND})"
    if np.isfinite(ratio) and abs(ratio - 1) < AREA_RATIO_BOUND:
        record("area_ratio", True, detail)
    else:
        record(
            "area_ratio",
            False,
            detail,
            f"the blank area is {100 * ratio:.4g} % of the surface area (allowed {100 * (1 - AREA_RATIO_BOUND):.0f} % to "
            f"{100 * (1 + AREA_RATIO_BOUND):.0f} %): {_NON_DEVELOPABLE}",
        )
