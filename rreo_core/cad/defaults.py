"""Tessellation defaults of every CAD front end (the headless CAD path and FreeCAD's adapter).

numpy only, so that the FreeCAD workbench imports the same numbers without OCP.
"""

from __future__ import annotations

import numpy as np

from ..options import DEFAULTS

#: The outline tolerance the default tessellation aims at, in mm (the DXF's default chord
#: tolerance, ``rreo_core.cli.DXF_TOLERANCE_MM``).
DEFAULT_ACCURACY_MM = 0.01
#: ... but never finer than this fraction of the selection's diagonal: a blank cannot be more
#: accurate than its sheet holds its size (aluminium grows by 2.3e-5 of its length per kelvin),
#: so a 46 m fuselage skin is meshed for 0.46 mm, not for 0.01 mm.
ACCURACY_RELATIVE = 1.0e-5
#: Length error of the blank's outer contour per mm of chord deflection (mm / mm).  A chord of
#: sag d on an arc of radius R is shorter than the arc by d / (3 R) of its length, so a loop
#: turning by phi radians loses phi d / 3; measured with benchmarks/meshing.py against the
#: finest mesh: 0.1-0.3 on the race-car nose and IGES faces, 1.5-2.3 on the Machina flange's
#: Face1 (3.6 m of outline turning many times; its six loops together 2.2-4.8).
LENGTH_ERROR_PER_DEFLECTION = 1.5
#: Lower bound of the default linear deflection, in mm (tiny parts would get huge meshes).
DEFAULT_MIN_DEFLECTION_MM = 0.001
#: Default cap on the elements of one selection's default tessellation, the default of the option
#: ``max_elements`` (:class:`rreo_core.options.FlattenOptions`), which lifts it.
DEFAULT_MAX_ELEMENTS = DEFAULTS.max_elements
#: Elements of a quick preview (:func:`deflection_for_elements`): 1-3 s to mesh and develop.
PREVIEW_ELEMENTS = 20_000
#: Element count law of BRepMesh, ``n ~ deflection ** -COUNT_EXPONENT``, measured with
#: benchmarks/meshing.py between the two finest deflections: 0.97-0.98 on the Machina flange's
#: Face1 and the race-car nose's Faces 1 and 5, 0.3-0.5 on small faces whose boundary sets the
#: count (nose Face13, the IGES face); it flattens where the angular deflection takes over.  1
#: errs on the side of more elements.
COUNT_EXPONENT = 1.0
#: The element count of a tessellation is predicted from a trial mesh at this multiple of the
#: deflection (a tenth of the elements; far coarser, the angular deflection governs and the
#: prediction overshoots: Machina Face1 at 1.5 mm predicts 3.5 times the count at 0.01 mm; the
#: IGES face's trial at 0.067 mm predicts 2.4 times the count at 0.0067 mm, a safe error).
TRIAL_DEFLECTION_FACTOR = 10.0
#: ... and at least this fraction of the selection's diagonal, so that the trial of a very fine
#: requested deflection stays cheap (Machina Face1: 0.15 mm, 6.6e3 triangles in 1 s).
TRIAL_RELATIVE_DEFLECTION = 1.0e-4
#: Dihedral angle (degrees) between neighbouring triangles of ONE face beyond which OCC's
#: tessellation is folded: a smooth face meshed at the angular deflection turns by about 11
#: degrees between neighbours (edges between faces may be sharp and are not judged).
FACE_FOLD_DIHEDRAL_DEG = 60.0
#: A default tessellation with folds or near-zero triangles is made again at this multiple of
#: the deflection, at most :data:`REMESH_ATTEMPTS` times; the best one is kept.
REMESH_COARSENING = 3.0
REMESH_ATTEMPTS = 2
#: Near-zero triangles (:data:`rreo_core.meshcheck.TINY_REL_AREA`) call for a new tessellation
#: above this fraction of the triangles: OCC leaves a few slivers on many faces (5 of 1.8e4 on the
#: Machina flange's Face1, more when coarser), harmless; a B-spline pole collects thousands.
REMESH_NEAR_ZERO_FRACTION = 1e-3
#: Default angular deflection between adjacent chords/normals, in radians.
DEFAULT_ANGULAR_DEFLECTION = 0.1
#: Interior deflection (linear and angular) of face interiors, as a multiple of the edge
#: deflection.  Edges carry the blank's outline and get the fine value; the interior only
#: approximates the surface.  Measured on cone faces of 100-150 mm at default settings:
#: development error 0.003 / 0.006 / 0.015 mm for factors 1 / 2 / 5 (with 1.8x / 1x / 0.55x
#: the elements of factor 2); 2 keeps a 3x margin on the 0.02 mm target.
INTERIOR_DEFLECTION_FACTOR = 2.0
#: Relative tolerance (of the part diagonal) for welding coincident nodes by position: on
#: the OCC path when OCC gives no edge polygon to identify them (fallback only), on the gmsh
#: path for the nodes left on seams and poles, in FreeCAD's adapter between faces.
WELD_RELATIVE_TOLERANCE = 1.0e-9


def default_deflection(diagonal: float, tolerance: float | None = None) -> float:
    """Default linear deflection (mm) for faces whose bounding box has this diagonal (mm).

    The deflection that keeps the blank's boundary loops within the accuracy target, the outline
    tolerance (:data:`DEFAULT_ACCURACY_MM` unless given) or :data:`ACCURACY_RELATIVE` of the
    diagonal, whichever is larger, through :data:`LENGTH_ERROR_PER_DEFLECTION`; at least
    :data:`DEFAULT_MIN_DEFLECTION_MM`.  The element cap is applied by the mesher on top of it
    (:func:`capped_deflection`).

    >>> round(default_deflection(1458.0), 4), round(default_deflection(46000.0), 3)
    (0.0097, 0.307)
    """
    tol = DEFAULT_ACCURACY_MM if tolerance is None else float(tolerance)
    target = max(tol, ACCURACY_RELATIVE * float(diagonal))
    return float(max(target / LENGTH_ERROR_PER_DEFLECTION, DEFAULT_MIN_DEFLECTION_MM))


def predicted_elements(trial_elements: int, trial_deflection: float, deflection: float) -> float:
    """Elements of a tessellation at ``deflection`` from a trial one (:data:`COUNT_EXPONENT`)."""
    return float(trial_elements) * (float(trial_deflection) / float(deflection)) ** COUNT_EXPONENT


def deflection_for_elements(trial_elements: int, trial_deflection: float, elements: float) -> float:
    """The deflection (mm) whose tessellation has about ``elements`` elements, from a trial one.

    >>> deflection_for_elements(9654, 0.1, 20_000) > 0.04
    True
    """
    return float(trial_deflection) * (float(trial_elements) / float(elements)) ** (1.0 / COUNT_EXPONENT)


def capped_deflection(deflection: float, trial_elements: int, trial_deflection: float,
                      max_elements: float = DEFAULT_MAX_ELEMENTS) -> float:
    """``deflection``, coarsened where its predicted element count exceeds ``max_elements``."""
    if predicted_elements(trial_elements, trial_deflection, deflection) <= max_elements:
        return float(deflection)
    return max(float(deflection), deflection_for_elements(trial_elements, trial_deflection, max_elements))


def coincident_tolerance(points) -> float:
    """Distance (mm) under which nodes of a CAD tessellation are one node by position.

    :data:`WELD_RELATIVE_TOLERANCE` of the points' bounding-box diagonal (at least of 1 mm).
    """
    p = np.asarray(points, dtype=float)
    diag = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0))) if len(p) else 0.0
    return WELD_RELATIVE_TOLERANCE * max(diag, 1.0)
