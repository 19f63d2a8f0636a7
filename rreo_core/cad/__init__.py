"""The CAD path: B-rep files and shapes -> conforming SurfaceMeshes (OCP/gmsh imported lazily).

Modules, each importing only those above it:

- :mod:`.defaults` tessellation defaults (numpy only, also read by the FreeCAD workbench)
- :mod:`.seams` which seams to cut, and the cut (numpy + scipy only)
- :mod:`.shapes` reading STEP/IGES/BREP and selecting faces
- :mod:`.faces` surface kind, curvature, the face table of ``rreo faces``
- :mod:`.occmesh` OpenCASCADE's BRepMesh, :mod:`.quadmesh` gmsh (quads, sizes)
- :mod:`.thickness` exact normals, the solid's thickness, the sheet's neutral surface
- :mod:`.meshing` faces -> SurfaceMeshes (weld, orientation, seams), :func:`develop_cad_meshes`
- :mod:`.cadquery` the CadQuery front end
"""

from __future__ import annotations

from .defaults import DEFAULT_ANGULAR_DEFLECTION, default_deflection  # noqa: F401
from .faces import format_face_table, list_faces  # noqa: F401
from .meshing import develop_cad_meshes, load_meshes, mesh_faces  # noqa: F401
from .shapes import count_faces, get_faces, load_shape, parse_face_list  # noqa: F401

__all__ = [
    "load_shape",
    "list_faces",
    "format_face_table",
    "mesh_faces",
    "load_meshes",
    "develop_cad_meshes",
    "parse_face_list",
    "count_faces",
    "default_deflection",
    "DEFAULT_ANGULAR_DEFLECTION",
    "get_faces",
]
