"""A developed :class:`rreo_core.blank.Blank` as bytes and back, so a document keeps its solve.

The FlatBlank stores the engine's result in the document (``App::PropertyFileIncluded``), so
that reopening a file, exporting it or recomputing an unchanged part never solves again.  The
format is numpy's ``.npz`` (arrays) plus one JSON document (everything else), read with
``allow_pickle=False``: a document from elsewhere cannot run code through it.

numpy only (no FreeCAD), so it is tested in plain Python.

>>> from rreo_core import SurfaceMesh
>>> from rreo_core.blank import develop
>>> b = develop(SurfaceMesh([[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0]], quads=[[0, 1, 2, 3]]))
>>> round(blank_from_bytes(blank_to_bytes(b)).outline.area, 9)
100.0
"""

from __future__ import annotations

import io
import json

import numpy as np

from rreo_core.blank import Blank, BlankPart
from rreo_core.errors import InputError
from rreo_core.mesh import SurfaceMesh
from rreo_core.outline import Loop, Outline
from rreo_core.quality import Certificate
from rreo_core.solver import FlatResult

#: Version of the stored layout; a file with another version is solved again, not misread.
FORMAT = 1
#: Per-part arrays of the FlatResult that are stored as arrays (the rest goes to JSON).
RESULT_ARRAYS = ("uv", "area_strain", "major_strain", "minor_strain")


def _plain(x):
    """JSON fallback for numpy scalars and arrays inside metrics dictionaries."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, tuple):
        return list(x)
    raise TypeError(f"cannot store {type(x).__name__} in a blank's metadata")


def blank_to_bytes(blank: Blank) -> bytes:
    """The blank as compressed ``.npz`` bytes (see :func:`blank_from_bytes`)."""
    arrays, parts = {}, []
    for i, p in enumerate(blank.parts):  # one iteration per part
        r = p.result
        arrays[f"p{i}_vertices"] = p.mesh.vertices
        arrays[f"p{i}_triangles"] = p.mesh.triangles
        arrays[f"p{i}_quads"] = p.mesh.quads
        arrays[f"p{i}_transform"] = p.transform
        arrays[f"p{i}_history"] = np.asarray(r.history, dtype=float)
        for name in RESULT_ARRAYS:  # four arrays
            arrays[f"p{i}_{name}"] = getattr(r, name)
        loops = []
        for j, lp in enumerate(p.outline.loops):  # one iteration per loop
            arrays[f"p{i}_l{j}_points"] = lp.points
            arrays[f"p{i}_l{j}_ids"] = lp.vertex_ids
            loops.append([bool(lp.is_outer), int(lp.part)])
        parts.append(dict(source=p.source, loops=loops, iterations=int(r.iterations), converged=bool(r.converged),
                          stop_reason=r.stop_reason, metrics=r.metrics, time_s=float(r.time_s),
                          warnings=list(r.warnings), options=r.options, timings=r.timings,
                          factorizations=int(r.factorizations)))
    cert = blank.certificate
    meta = dict(format=FORMAT, parts=parts, warnings=list(blank.warnings), options=blank.options,
                time_s=float(blank.time_s), info=blank.info,
                certificate=None if cert is None else dict(ok=bool(cert.ok), failures=list(cert.failures),
                                                           checks={k: [bool(a), str(b)] for k, (a, b) in cert.checks.items()}))
    arrays["meta"] = np.frombuffer(json.dumps(meta, default=_plain).encode("utf-8"), dtype=np.uint8)
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def blank_from_bytes(data: bytes) -> Blank:
    """The :class:`Blank` written by :func:`blank_to_bytes`.

    Raises
    ------
    InputError
        Not such data, or another :data:`FORMAT`.
    """
    try:
        z = np.load(io.BytesIO(data), allow_pickle=False)
        meta = json.loads(bytes(z["meta"]).decode("utf-8"))
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(f"the stored blank cannot be read ({exc}): recompute the blank") from None
    if meta.get("format") != FORMAT:
        raise InputError(f"the stored blank has format {meta.get('format')!r}, not {FORMAT}: recompute the blank")
    parts = []
    for i, pm in enumerate(meta["parts"]):  # one iteration per part
        mesh = SurfaceMesh(z[f"p{i}_vertices"], z[f"p{i}_triangles"], z[f"p{i}_quads"])
        result = FlatResult(**{name: z[f"p{i}_{name}"] for name in RESULT_ARRAYS}, history=z[f"p{i}_history"].tolist(),
                            **{k: pm[k] for k in ("iterations", "converged", "stop_reason", "metrics", "time_s",
                                                  "warnings", "options", "timings", "factorizations")})
        loops = tuple(Loop(z[f"p{i}_l{j}_points"], z[f"p{i}_l{j}_ids"], outer, part)
                      for j, (outer, part) in enumerate(pm["loops"]))
        parts.append(BlankPart(mesh, result, z[f"p{i}_transform"], Outline(loops), pm["source"]))
    c = meta["certificate"]
    cert = None if c is None else Certificate(c["ok"], {k: (a, b) for k, (a, b) in c["checks"].items()}, c["failures"])
    return Blank(parts, meta["warnings"], cert, meta["options"], meta["time_s"], meta["info"])


