"""Typed errors of rreo.

Every error a user can cause is a subclass of :class:`InputError` (itself a
``ValueError``); the command line turns those into one line on stderr and exit
status 2.  :class:`QualityError` means the blank was computed but failed its
quality certificate (exit status 3).  Anything else is a bug (exit status 1).
"""

from __future__ import annotations


class RreoError(Exception):
    """Base class of all errors raised on purpose by rreo."""


class InputError(RreoError, ValueError):
    """Bad input: the message names the problem, where it is and what to do."""


class MeshError(InputError):
    """The surface mesh is invalid (shape, values, indices).

    ``points`` is None or the (k, 3) positions of what is wrong (the midpoint of a bad edge, a
    bad vertex), so that a caller who made the mesh from CAD faces can name the faces and edges
    there instead of mesh vertex ids.
    """

    def __init__(self, message: str = "", points=None):
        super().__init__(message)
        self.points = points


class EmptyMeshError(MeshError):
    """The mesh has no vertices or no elements."""


class NonManifoldError(MeshError):
    """An edge is shared by more than two elements, or a vertex is a bow-tie."""


class ClosedSurfaceError(MeshError):
    """The surface has no boundary: it cannot be flattened without a cut."""


class OrientationError(MeshError):
    """The surface is not orientable (e.g. a Moebius strip)."""


class FileFormatError(InputError):
    """A file could not be read: unknown extension, truncated, garbage."""


class CadError(InputError):
    """A CAD file or face selection could not be used."""


class MarkError(InputError):
    """A mark (point or curve to carry onto the blank) is off the surface or malformed."""


class ThicknessError(InputError):
    """The sheet's thickness cannot be used: not uniform, not measurable, or an offset that folds the sheet."""


class OutputError(InputError):
    """An output path cannot be written (missing folder, equals the input...)."""


class QualityError(RreoError):
    """The blank was computed but fails its quality certificate.

    ``certificate`` holds the failed checks (see ``rreo_core.quality``).
    """

    def __init__(self, message: str, certificate=None, blank=None):
        super().__init__(message)
        self.certificate = certificate
        self.blank = blank


class Cancelled(RreoError):
    """The progress callback asked the solver to stop."""


class MemoryLimitError(InputError):
    """The input would need more memory than the machine has: mesh more coarsely."""
