"""The CAD path: B-rep files and shapes -> conforming SurfaceMeshes (OCP/gmsh imported lazily)."""

from __future__ import annotations

from .faces import format_face_table, list_faces  # noqa: F401
from .occ import (  # noqa: F401
    count_faces,
    default_deflection,
    get_faces,
    load_meshes,
    load_shape,
    mesh_faces,
    parse_face_list,
)

__all__ = [
    "load_shape",
    "list_faces",
    "format_face_table",
    "mesh_faces",
    "load_meshes",
    "parse_face_list",
    "count_faces",
    "default_deflection",
    "get_faces",
]
