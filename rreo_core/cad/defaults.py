"""Tessellation defaults of every CAD front end (the headless CAD path and FreeCAD's adapter).

numpy only, so that the FreeCAD workbench imports the same numbers without OCP.
"""

from __future__ import annotations

import numpy as np

#: Default linear (chord) deflection relative to the bounding-box diagonal of the selected faces.
#: The length of a curved edge of radius R and angle phi shrinks to chords by about
#: ``phi * deflection / 3``; this keeps that below 0.02 mm on a half turn of any radius.
DEFAULT_RELATIVE_DEFLECTION = 2.0e-5
#: Upper bound of the default linear deflection, in mm (the absolute chord error that matters
#: for a cut blank does not grow with the part).
DEFAULT_MAX_DEFLECTION_MM = 0.01
#: Lower bound of the default linear deflection, in mm (tiny parts would get huge meshes).
DEFAULT_MIN_DEFLECTION_MM = 0.001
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


def default_deflection(diagonal: float) -> float:
    """Default linear deflection (mm) for faces whose bounding box has this diagonal (mm)."""
    d = DEFAULT_RELATIVE_DEFLECTION * float(diagonal)
    return float(np.clip(d, DEFAULT_MIN_DEFLECTION_MM, DEFAULT_MAX_DEFLECTION_MM))


def coincident_tolerance(points) -> float:
    """Distance (mm) under which nodes of a CAD tessellation are one node by position.

    :data:`WELD_RELATIVE_TOLERANCE` of the points' bounding-box diagonal (at least of 1 mm).
    """
    p = np.asarray(points, dtype=float)
    diag = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0))) if len(p) else 0.0
    return WELD_RELATIVE_TOLERANCE * max(diag, 1.0)
