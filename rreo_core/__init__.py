"""rreo: sheet-metal blank development by rigid registration and energy optimisation (RR/EO).

Pure numpy + scipy.  The pipeline is plain data::

    SurfaceMesh -> flatten() -> FlatResult -> outline() -> Outline -> DXF / Sketch

CAD adapters (``rreo_core.cad.cadquery``) import OCP/CadQuery lazily; nothing here imports
FreeCAD or Qt.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import (  # noqa: F401
    Cancelled,
    CadError,
    ClosedSurfaceError,
    EmptyMeshError,
    FileFormatError,
    InputError,
    MeshError,
    NonManifoldError,
    OrientationError,
    OutputError,
    QualityError,
    RreoError,
    ThicknessError,
)
from .mesh import SurfaceMesh  # noqa: F401
from .options import FlattenOptions  # noqa: F401
from .outline import Loop, Outline, outline  # noqa: F401
from .solver import FlatResult, flatten  # noqa: F401

__all__ = [
    "SurfaceMesh",
    "FlattenOptions",
    "flatten",
    "FlatResult",
    "outline",
    "Outline",
    "Loop",
    "InputError",
    "MeshError",
    "QualityError",
    "__version__",
]
