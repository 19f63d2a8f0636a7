"""Reading B-rep files and selecting their faces (OCP, imported inside the functions).

All OCP calls of the headless CAD path live in :mod:`rreo_core.cad`; OCP is imported inside
the functions so that ``import rreo_core`` stays numpy + scipy only.

Face numbers are 1-based and follow ``TopExp.MapShapes(shape, TopAbs_FACE)`` order, which is
FreeCAD's ``FaceN`` numbering and CadQuery's ``.Faces()`` order.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys

import numpy as np

from ..errors import CadError

log = logging.getLogger(__name__)

#: File extensions read by :func:`load_shape`, by reader.
STEP_EXTENSIONS = (".step", ".stp")
IGES_EXTENSIONS = (".iges", ".igs")
BREP_EXTENSIONS = (".brep", ".brp")


def require_ocp():
    """Import OCP lazily with an actionable error."""
    try:
        import OCP  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise CadError(
            f"reading CAD files needs OCP (CadQuery's OpenCASCADE bindings): {exc}; "
            "install it with `pip install cadquery` (or `pip install rreo[cad]`)"
        ) from None


# ---------------------------------------------------------------------------------- reading
@contextlib.contextmanager
def _quiet_stdout():
    """Silence the C-level stdout while OCC readers print their statistics (IGES does)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no real stdout (pytest capture, GUI)
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


def _check_complete(path: str, kind: str):
    """Raise CadError when a STEP/IGES text file is visibly truncated (no end marker)."""
    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        fh.seek(max(0, size - 4096))
        tail = fh.read()
    if kind == "STEP":
        ok = b"END-ISO-10303-21" in tail.upper()
        what = "it does not end with 'END-ISO-10303-21;'"
    else:
        # IGES: the last record is the Terminate section, column 73 = 'T'
        lines = [ln for ln in tail.replace(b"\r", b"").split(b"\n") if ln.strip()]
        ok = bool(lines) and len(lines[-1]) >= 73 and lines[-1][72:73] == b"T"
        what = "its last record is not the IGES Terminate ('T') section"
    if not ok:
        raise CadError(f"{path}: the {kind} file is truncated or damaged ({what}); export it again")


def _content_kind(path, ext) -> str:
    """STEP, IGES or BREP: what the file holds where its first bytes say so, else what its
    extension says; a mesh file under a CAD name is refused with the name it should have."""
    from ..formats.readers.detect import CAD_FORMATS, FORMAT_NAMES, HEAD_BYTES, detect_format

    hinted = "STEP" if ext in STEP_EXTENSIONS else "IGES" if ext in IGES_EXTENSIONS else "BREP"
    try:
        with open(path, "rb") as fh:
            head = fh.read(HEAD_BYTES)
    except OSError as exc:
        raise CadError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    found = detect_format(head, os.path.getsize(path))
    if found is None:
        return hinted
    if found not in CAD_FORMATS:
        ext_of = {"abaqus": "inp", "nastran": "bdf", "lsdyna": "k"}
        raise CadError(f"{path} holds a {FORMAT_NAMES[found]} mesh, not a {hinted} file: give it its mesh "
                       f"extension (.{ext_of.get(found, found)}) to flatten it")
    kind = found.upper()
    if kind != hinted:
        log.warning("%s holds %s data, not %s as its extension says: read as %s", path, kind, hinted, kind)
    return kind


def load_shape(path):
    """Read a STEP, IGES or BREP file into one OCP shape, in millimetres.

    Parameters
    ----------
    path : str or os.PathLike
        ``.step/.stp`` (``STEPControl_Reader``), ``.iges/.igs`` (``IGESControl_Reader``) or
        ``.brep/.brp`` (``BRepTools.Read``).  STEP and IGES lengths are converted to mm by
        OpenCASCADE (a file written in metres comes out in mm); BREP has no unit.

    Returns
    -------
    OCP.TopoDS.TopoDS_Shape

    Raises
    ------
    CadError
        Missing, unreadable or truncated file, unknown extension, or a file without faces.
    """
    require_ocp()
    from OCP.IFSelect import IFSelect_RetDone

    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    known = STEP_EXTENSIONS + IGES_EXTENSIONS + BREP_EXTENSIONS
    if ext not in known:
        raise CadError(
            f"{path}: unknown CAD file extension {ext or '(none)'!r}; expected one of {', '.join(known)}"
        )
    if not os.path.isfile(path):
        raise CadError(f"{path}: no such file")
    if not os.access(path, os.R_OK):
        raise CadError(f"{path}: the file is not readable (permissions)")
    if os.path.getsize(path) == 0:
        raise CadError(f"{path}: the file is empty")
    kind = _content_kind(path, ext)
    if kind == "BREP":
        from OCP.BRep import BRep_Builder
        from OCP.BRepTools import BRepTools
        from OCP.TopoDS import TopoDS_Shape

        shape = TopoDS_Shape()
        try:
            with _quiet_stdout():
                ok = BRepTools.Read_s(shape, path, BRep_Builder())
        except Exception as exc:  # OCC raises Standard_Failure subclasses on garbage
            raise CadError(f"{path}: not a readable BREP file ({exc})") from None
        if not ok or shape.IsNull():
            raise CadError(f"{path}: not a readable BREP file (truncated or not BREP text)")
    else:
        _check_complete(path, kind)
        if kind == "STEP":
            from OCP.STEPControl import STEPControl_Reader as Reader
        else:
            from OCP.IGESControl import IGESControl_Reader as Reader
        reader = Reader()
        with _quiet_stdout():
            try:
                status = reader.ReadFile(path)
            except Exception as exc:
                raise CadError(f"{path}: the {kind} reader failed ({exc})") from None
            if status != IFSelect_RetDone:
                try:
                    why = [w for w in load_damage(reader) if "NOT AVAILABLE" not in w]
                except Exception:  # no model was built: nothing more to quote
                    why = []
                raise CadError(f"{path}: the {kind} file is damaged or not {kind} at all ("
                               + "; ".join(why + [f"reader status {str(status).rsplit('_', 1)[-1]}"]) + "); export it again")
            damage = load_damage(reader)
            n_roots = int(reader.NbRootsForTransfer())
            n_done = int(reader.TransferRoots())
            damage += transfer_damage(reader)
            if n_done < n_roots:
                damage.append(f"{n_roots - n_done} of its {n_roots} root entities were not transferred")
            shape = reader.OneShape()
        if damage:
            raise CadError(
                f"{path}: the {kind} file is damaged ({'; '.join(damage)}): faces would be missing "
                "and the others renumbered, so face numbers would not match the part; export it again"
            )
        if shape is None or shape.IsNull():
            raise CadError(f"{path}: the {kind} file holds no geometry that could be transferred")
    if count_faces(shape) == 0:
        raise CadError(f"{path}: the file holds no faces (only wires, points or nothing)")
    return shape


#: Transfer warnings of OCC that mean a face of the file is not in the shape (not benign repairs
#: such as "Edges were intersecting, corrected").
LOST_FACE_WARNINGS = ("not mapped to TopoDS",)
#: Messages of a damaged file quoted in its error (the count says how many there are in all).
QUOTED_MESSAGES = 2


def _check_messages(checks, lost_warnings=()):
    """Failures of an OCC ``Interface_CheckIterator``: (count, first messages), with the
    warnings that contain one of ``lost_warnings`` counted as failures."""
    count, quoted = 0, []
    checks.Start()
    while checks.More():  # one per entity with a message, only in a damaged file
        c = checks.Value()
        msgs = [c.CFail(i + 1, True) for i in range(c.NbFails())]
        msgs += [w for w in (c.CWarning(i + 1, True) for i in range(c.NbWarnings())) if any(k in w for k in lost_warnings)]
        if msgs and c.HasEntity() and checks.Number() > 0:
            msgs = [f"{c.Entity().DynamicType().Name().split('_', 1)[-1]}: {m.strip()}" for m in msgs]
        count += len(msgs)
        quoted += [m.strip() for m in msgs][: max(0, QUOTED_MESSAGES - len(quoted))]
        checks.Next()
    return count, quoted


def _said(count, quoted, one, many):
    return f"{count} {one if count == 1 else many} (first: {' | '.join(quoted)})" if count else ""


def load_damage(reader) -> list:
    """What went wrong reading a STEP/IGES file (syntax errors, unresolved references, entities
    with illegal parameters), one phrase per kind; empty for a sound file.  Warnings are not
    damage: OCC reports them for sound files too."""
    count, quoted = _check_messages(reader.WS().ModelCheckList(True))
    return [s for s in [_said(count, quoted, "read error", "read errors")] if s]


def transfer_damage(reader) -> list:
    """What went wrong translating a read STEP/IGES file into shapes (entities that failed,
    faces of shells not mapped), after ``TransferRoots``; empty when every entity came through."""
    count, quoted = _check_messages(reader.WS().TransferReader().LastCheckList(), LOST_FACE_WARNINGS)
    return [s for s in [_said(count, quoted, "entity not translated", "entities not translated")] if s]


# ---------------------------------------------------------------------------------- faces
def face_map(shape):
    """The indexed map of the faces of ``shape`` (1-based, FreeCAD's ``FaceN`` order)."""
    require_ocp()
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp
    from OCP.TopTools import TopTools_IndexedMapOfShape

    fmap = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, fmap)
    return fmap


def count_faces(shape) -> int:
    """Number of distinct faces of ``shape``."""
    return int(face_map(shape).Extent())


def get_faces(shape, faces=None):
    """The selected faces as ``(numbers, [TopoDS_Face])``.

    Parameters
    ----------
    shape : TopoDS_Shape
    faces : None or iterable of int
        1-based face numbers; None selects every face.

    Raises
    ------
    CadError
        A number out of range (names the number of faces) or not an integer.
    """
    from OCP.TopoDS import TopoDS

    fmap = face_map(shape)
    n = fmap.Extent()
    if n == 0:
        raise CadError("the shape has no faces")
    if faces is None:
        numbers = list(range(1, n + 1))
    else:
        if isinstance(faces, (int, np.integer)):
            faces = [faces]
        numbers = []
        for f in faces:
            if isinstance(f, str) and f.strip().lower().startswith("face"):
                f = f.strip()[4:]
            try:
                k = int(f)
                if k != float(f):
                    raise ValueError
            except (TypeError, ValueError):
                raise CadError(f"face {f!r} is not a face number (1-based integers, e.g. 1,3)") from None
            if not 1 <= k <= n:
                raise CadError(f"face {k} does not exist: the part has {n} faces")
            if k not in numbers:
                numbers.append(k)
        if not numbers:
            raise CadError("no faces were selected")
    return numbers, [TopoDS.Face_s(fmap.FindKey(k)) for k in numbers]



def bbox_diagonal(shape) -> float:
    """Diagonal (mm) of the bounding box of ``shape``, 0 for an empty box."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box, False)
    if box.IsVoid():
        return 0.0
    x0, y0, z0, x1, y1, z1 = box.Get()
    return float(np.linalg.norm([x1 - x0, y1 - y0, z1 - z0]))


def make_compound(faces):
    """A compound of the given faces (kept as they are: orientation and location)."""
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    comp = TopoDS_Compound()
    b = BRep_Builder()
    b.MakeCompound(comp)
    for f in faces:  # one iteration per face
        b.Add(comp, f)
    return comp


#: Largest face number a selection may name when the part's face count is not given (a range is
#: expanded into a list: 1-2000000000 would need gigabytes before any face is looked at).
MAX_FACE_NUMBER = 1_000_000


def parse_face_list(text: str, n_faces: int | None = None):
    """``"1,3,5-7"`` or ``"Face1,Face3"`` -> [1, 3, 5, 6, 7].

    Parameters
    ----------
    text : str
        Numbers and ranges separated by commas (or semicolons); ``FaceN`` is read as N.
    n_faces : int, optional
        The part's face count: every number and range end is checked against it before a
        range is expanded (default: checked against :data:`MAX_FACE_NUMBER`).

    Raises
    ------
    CadError
        Anything that is not a number or a range, a face number below 1 or above the count.
    """
    largest = MAX_FACE_NUMBER if n_faces is None else int(n_faces)
    pieces = []
    for part in str(text).replace(";", ",").split(","):
        p = part.strip()
        if not p:
            continue
        if p.lower().startswith("face"):
            p = p[4:]
        try:
            if "-" in p[1:]:
                a, b = p.split("-", 1)
                a, b = int(a), int(b)
                if b < a:
                    raise ValueError
            else:
                a = b = int(p)
        except ValueError:
            raise CadError(f"cannot read face selection {text!r}: use numbers and ranges like 1,3,5-7") from None
        if a < 1 or b > largest:
            bad = a if a < 1 else b
            if n_faces is None:
                raise CadError(f"face {bad} does not exist: face numbers run from 1 to at most {largest}")
            raise CadError(f"face {bad} does not exist: the part has {largest} faces (the largest face number is {largest})")
        pieces.append((a, b))
    if not pieces:
        raise CadError(f"empty face selection {text!r}: use numbers and ranges like 1,3,5-7")
    return [k for a, b in pieces for k in range(a, b + 1)]
