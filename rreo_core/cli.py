"""The ``rreo`` command line.

Exit status: 0 success; 2 bad input or usage (one line on stderr, nothing written);
3 the blank failed its quality check (no DXF unless ``--force``; with ``--force`` the DXF
is written and the status is still 3); 1 internal error; 130 interrupted (Ctrl-C: nothing
written, earlier outputs untouched).

Outputs are all-or-nothing: every file of a run is first written to a hidden temporary
file beside its target and the temporaries are renamed onto their targets together at the
very end, so a failed or interrupted run changes no output file and leaves no partial one.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import math
import os
import re
import signal
import sys
import threading
import time
import warnings

from . import __version__
from .errors import Cancelled, InputError, MeshError, OutputError, QualityError, RreoError
from .formats.atomic import Staging
from .options import UNITS, FlattenOptions, fields_of, spec_of  # noqa: F401  (UNITS: cli.UNITS)

CAD_EXTENSIONS = (".step", ".stp", ".iges", ".igs", ".brep", ".brp")
#: Default chord deviation of the DXF loops (mm) ...
DXF_TOLERANCE_MM = 0.01
#: ... capped at this fraction of the blank's bounding-box diagonal, so that tiny parts keep their shape.
DXF_TOLERANCE_REL = 1e-3
#: File name endings ``-o`` accepts for the blank: DXF or SVG.
BLANK_SUFFIXES = (".dxf", ".svg")
#: Show the progress line only for runs longer than this (seconds).
PROGRESS_DELAY_S = 1.0

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_QUALITY, EXIT_INTERRUPT = 0, 1, 2, 3, 130


class UsageError(InputError):
    """Bad command-line usage."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one clear line, exit 2
        raise UsageError(f"{message} (see '{self.prog} --help')")


#: Argument-group title of each option group (groups with the same title share one).
GROUP_TITLES = {"solver": "solver", "input": "units and output", "output": "units and output",
                "mesh": "CAD input (STEP / IGES / BREP)"}


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def _contract_type(spec):
    """An argparse type of a number option: parse the text, then the contract's own check."""
    kind = int if spec.kind == "count" else float

    def conv(text):
        if text in spec.words:  # --thickness auto
            return text
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected {'a whole number' if kind is int else 'a number'}, got {text!r}"
            ) from None
        value, why = spec.parse(value)
        if why:
            raise argparse.ArgumentTypeError(why)
        return value

    return conv


def add_flatten_arguments(parser, contract=FlattenOptions) -> dict:
    """Add one flag per field of ``contract`` to ``parser`` (field ``max_iter`` -> ``--max-iter``).

    Help text, choices, metavar (the unit), default and validation come from the field's
    :class:`rreo_core.options.OptionSpec`: a bad value is the same one-line exit-2 usage error
    as any other.  Returns the argument groups by title, for the caller's own flags.
    """
    groups = {}
    for f in fields_of(contract):  # one per option
        spec = spec_of(f)
        title = GROUP_TITLES.get(spec.group, spec.group)
        if title not in groups:
            groups[title] = parser.add_argument_group(title)
        g = groups[title]
        said = []
        if spec.kind in ("real", "count"):
            said.append(spec.need() + (f", in {spec.unit}" if spec.unit else ""))
        if f.default is not None and spec.kind != "flag":
            said.append(f"default {f.default:g}" if isinstance(f.default, float) else f"default {f.default}")
        text = spec.doc + (f" ({'; '.join(said)})" if said else "")
        kw = dict(dest=f.name, default=f.default, help=text.replace("%", "%%"))  # argparse formats help with %
        if spec.kind == "flag":
            kw["action"] = argparse.BooleanOptionalAction if spec.optional else "store_true"
        elif spec.kind == "choice" and not spec.pattern:
            kw["choices"] = spec.choices
        elif spec.kind == "choice":  # checked by the contract: choices or the pattern
            kw["metavar"] = "{" + ",".join(spec.choices) + ",EDGES}"
        else:
            metavar = spec.unit.upper() if spec.unit else None
            kw.update(type=_contract_type(spec), metavar="|".join([metavar] + list(spec.words)) if metavar and spec.words else metavar)
        g.add_argument(_flag(f.name), **kw)
    return groups


def options_from_args(args, contract=FlattenOptions):
    """The :class:`FlattenOptions` of parsed arguments (flags made by :func:`add_flatten_arguments`)."""
    return contract(**{f.name: getattr(args, f.name) for f in fields_of(contract)})


EPILOG = """\
exit status:
  0    success
  1    internal error (a bug: rerun with --debug and report it)
  2    bad input or usage: one line on stderr says what and what to do; nothing is written
  3    the blank failed its quality check: no DXF (the --json and --report files say why);
       with --force the DXF is written anyway and the exit status is still 3
  130  interrupted (Ctrl-C): no output file is changed
"""


def _job_count(text):
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number of workers, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected at least 1 worker, got {n}")
    return n


def add_command_arguments(parser):
    """The flatten options plus ``--quiet`` and ``--faces``: what ``rreo flatten`` and ``rreo batch`` share."""
    groups = add_flatten_arguments(parser)
    groups[GROUP_TITLES["output"]].add_argument("--quiet", action="store_true",
                                                help="no progress bar and no summary (errors are still printed)")
    groups[GROUP_TITLES["mesh"]].add_argument("--faces", metavar="LIST", help="faces to flatten, FreeCAD numbering, "
                                              "e.g. 1,3,5-7 (default all)")
    return groups


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="rreo",
        description="Sheet-metal blank development: flatten curved surfaces (meshes or CAD faces) "
        "into a flat blank (DXF) with the RR/EO method.",
        epilog="examples:\n  rreo demo -o out\n  rreo flatten part.obj -o blank.dxf --report blank.png\n"
        "  rreo faces part.step\n  rreo flatten part.step --faces 1,3 -o blank.dxf --json metrics.json\n\n" + EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"rreo {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks and debug logging")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    f = sub.add_parser(
        "flatten",
        help="flatten a mesh or CAD file into a DXF blank",
        description="Flatten a surface given as a mesh file (OBJ, OFF, STL, PLY, Abaqus .inp, Nastran "
        ".bdf/.nas, LS-DYNA .k) or as faces of a CAD file (STEP, IGES, BREP) into a flat blank. "
        "All outputs of a run are written together at the end, or none.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    f.add_argument("input", metavar="INPUT", help="mesh or CAD file")
    f.add_argument("-o", "--output", metavar="OUT.dxf", help="the blank to write: DXF, or SVG by extension")
    f.add_argument("--json", metavar="METRICS.json", help="write the metrics as JSON")
    f.add_argument("--mesh-out", metavar="FLAT.obj", help="write the flat mesh (z = 0) as OBJ")
    f.add_argument("--surface-out", metavar="SURFACE.obj", help="write the 3D mesh that was flattened as OBJ")
    f.add_argument("--report", metavar="REPORT.png", help="write a strain-map report (PNG, or SVG by extension)")
    f.add_argument("--map-out", metavar="MAP.npz", help="write the 2D <-> 3D map of the blank, for 'rreo map-back' "
                   "(named in --json)")
    add_command_arguments(f)
    f.add_argument("--marks", action="append", metavar="auto|none|FILE",
                   help="marks carried onto the blank (DXF layers BEND and MARK, listed in --json): auto (default) "
                   "bend lines, feature edges and round-hole centres of CAD faces; none; or a file of curves and "
                   "points (STEP/IGES/BREP, or CSV x,y,z rows, a blank line between polylines); repeat to combine, "
                   "e.g. --marks auto --marks trim.csv")
    f.add_argument("--debug", action="store_true", help="show tracebacks and debug logging")

    mb = sub.add_parser("map-back", help="map flat points of a blank back onto the 3D surface",
                        description="Map u,v points of a blank (mm, the DXF's frame) back onto the 3D surface "
                        "it was developed from, using the map that 'rreo flatten --json BLANK.json --map-out "
                        "BLANK.npz' wrote. POINTS.csv has u,v rows (a blank line separates polylines); "
                        "the output has x,y,z rows in the same order, in the input's unit, on the exact CAD "
                        "surface when the CAD file is still there.")
    mb.add_argument("blank_json", metavar="BLANK.json")
    mb.add_argument("points", metavar="POINTS.csv")
    mb.add_argument("-o", "--output", metavar="OUT.csv", help="write here (default: standard output)")
    mb.add_argument("--debug", action="store_true", help="show tracebacks")

    b = sub.add_parser(
        "batch",
        help="flatten many files (or every body of a CAD file) into a folder of DXF blanks",
        description="Develop every input (mesh or CAD file; a folder means the mesh and CAD files in it; "
        "a CAD file with several solids or shells gives one blank per body) into OUTDIR/<name>.dxf and "
        "OUTDIR/<name>.json, exactly as 'rreo flatten' would, plus OUTDIR/summary.csv and summary.json. "
        "A bad or refused part never stops the others.",
        epilog="exit status:\n  0    every part ok\n  1    internal error of the batch itself\n"
        "  2    some part had bad input (and none was refused or failed)\n"
        "  3    some part was refused by its quality check or failed (see summary.csv)\n"
        "  130  interrupted (Ctrl-C): finished parts are kept, the summary lists what was done",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    b.add_argument("inputs", nargs="+", metavar="INPUT", help="mesh or CAD files, or folders of them")
    b.add_argument("-o", "--output-dir", required=True, metavar="OUTDIR", help="folder of the blanks (created)")
    b.add_argument("--jobs", type=_job_count, default=None, metavar="N",
                   help="parts developed at the same time (default: the CPUs available)")
    b.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on a Dask scheduler: tcp://HOST:PORT, or 'local' for a local Dask cluster of --jobs "
                   "workers (needs rreo[dask]); default: local processes")
    b.add_argument("--resume", action="store_true",
                   help="skip parts whose outputs are newer than their input and were made with the same options")
    add_command_arguments(b)
    b.add_argument("--debug", action="store_true", help="show tracebacks and debug logging")

    fa = sub.add_parser("faces", help="list the faces of a CAD file", description="List the faces of a STEP/IGES/BREP "
                        "file: number, surface type, area, doubly curved, holes, neighbours.")
    fa.add_argument("input", metavar="CADFILE")
    fa.add_argument("--json", action="store_true", help="print JSON instead of a table")
    fa.add_argument("--debug", action="store_true", help="show tracebacks")

    d = sub.add_parser("demo", help="flatten the built-in sample part", description="Flatten the built-in sample "
                       "(a doubly-curved formed panel with a hole, quads and triangles) and write "
                       "DIR/blank.dxf, DIR/report.png and DIR/metrics.json.")
    d.add_argument("-o", "--output-dir", default="rreo-demo", metavar="DIR", help="output folder (default ./rreo-demo)")
    d.add_argument("--quiet", action="store_true", help="no progress output")
    d.add_argument("--debug", action="store_true", help="show tracebacks")
    return p


class Progress:
    """A one-line progress bar on a terminal, shown only once a run lasts PROGRESS_DELAY_S.

    Used as the solver's ``progress(iteration, step) -> bool`` callback (never asks to stop).
    The bar fills with the larger of ``iteration / max_iter`` and the share of the way, on a
    log scale, from the first step size down to the tolerance ``tol``.

    Parameters
    ----------
    enabled : bool
        False for ``--quiet``.
    stream : file, optional
        Where to draw (default ``sys.stderr``); nothing is drawn unless ``stream.isatty()``.
    tol, max_iter : float, int
        The solver's stopping rule, for the bar's fill.
    clock : callable, optional
        Seconds since an arbitrary origin (default ``time.perf_counter``).
    """

    WIDTH = 24

    def __init__(self, enabled: bool, stream=None, *, label: str = "flattening", tol: float = 1e-9,
                 max_iter: int = 300, clock=time.perf_counter):
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(enabled and isatty is not None and isatty())
        self.clock = clock
        self.t0 = clock()
        self.label = label
        self.tol = float(tol)
        self.max_iter = max(int(max_iter), 1)
        self.first_step = None
        self.shown = False
        self.width = 0

    def fraction(self, iteration, step) -> float:
        """Share of the run done, in [0, 1]."""
        f = min(iteration / self.max_iter, 1.0)
        if self.first_step is None and step > 0 and math.isfinite(step):
            self.first_step = step
        if self.first_step and step > 0 and math.isfinite(step) and self.first_step > self.tol:
            f = max(f, math.log(self.first_step / step) / math.log(self.first_step / self.tol))
        return min(max(f, 0.0), 1.0)

    def __call__(self, iteration, step):
        f = self.fraction(iteration, float(step))
        elapsed = self.clock() - self.t0
        if self.enabled and elapsed > PROGRESS_DELAY_S:
            n = int(round(f * self.WIDTH))
            line = (f"\r{self.label} [{'#' * n}{'-' * (self.WIDTH - n)}] {100 * f:3.0f} %  "
                    f"iteration {iteration}  step {step:.1e}  {elapsed:.1f} s")
            self.width = max(self.width, len(line) - 1)
            self.stream.write(line)
            self.stream.flush()
            self.shown = True
        return False

    def close(self):
        """Erase the bar so that the next message starts on a clean line."""
        if self.shown:
            self.stream.write("\r" + " " * self.width + "\r")
            self.stream.flush()
            self.shown = False


def _outputs(args):
    outs = [getattr(args, k, None) for k in ("output", "json", "mesh_out", "surface_out", "report", "map_out")]
    return [x for x in outs if x]


def _check_paths(args):
    from .formats.atomic import check_input_file, check_outputs

    check_input_file(args.input)
    outs = _outputs(args)
    if not outs:
        raise UsageError("nothing to write: give -o OUT.dxf (and/or --json, --mesh-out, --surface-out, --report)")
    check_outputs(outs, [args.input])
    if args.output and os.path.splitext(args.output)[1].lower() not in BLANK_SUFFIXES:
        raise OutputError(f"-o {args.output!r}: the blank is written as DXF or SVG, give a name ending in .dxf or .svg")
    from .formats.meshfiles import WRITE_EXTENSIONS

    for flag, name in (("--mesh-out", args.mesh_out), ("--surface-out", args.surface_out)):
        if name and os.path.splitext(name)[1].lower() not in WRITE_EXTENSIONS:
            raise OutputError(f"{flag} {name!r}: meshes are written as {', '.join(WRITE_EXTENSIONS)}; "
                              "give a name with one of these extensions")
    if args.report and os.path.splitext(args.report)[1].lower() not in (".png", ".svg"):
        raise OutputError(f"--report {args.report!r}: give a name ending in .png or .svg")


def _meshing_wait(enabled):
    """``on_wait(elapsed_s)`` of CAD meshing: the seconds on a terminal once it lasts PROGRESS_DELAY_S."""
    tty = enabled and sys.stderr.isatty()

    def on_wait(elapsed):
        if tty and elapsed >= PROGRESS_DELAY_S:
            sys.stderr.write(f"\rmeshing the CAD faces: {elapsed:.0f} s ")
            sys.stderr.flush()
        return False

    return on_wait


def _load(args, opts):
    """Read the input: list of SurfaceMesh, their labels, units factor and info."""
    ext = os.path.splitext(args.input)[1].lower()
    name = os.path.basename(args.input)
    if ext in CAD_EXTENSIONS:
        if opts.scale != 1.0:
            raise UsageError("--units and --units-scale apply to mesh files; CAD files carry their own units (read as mm)")
        from .cad import load_meshes

        # meshing in a worker process: Ctrl-C stops OCC's mesher within 0.1 s
        meshes, info = load_meshes(args.input, faces=args.faces, worker=True, on_wait=_meshing_wait(not args.quiet),
                                   **opts.mesh_kwargs(), **opts.sheet_kwargs())
        labels = [f"{name} faces {','.join(map(str, g))}" for g in info.get("groups", [[]] * len(meshes))]
        neutral = info.pop("sheet", None)  # reported by the blank as "sheet"
        polylines = info.pop("seam_brep_polylines", None)  # reported by the blank's "cuts"
        return meshes, labels, {"input": {"path": args.input, "kind": "cad", **_jsonable(info)}, "neutral": neutral,
                                "seam_polylines": polylines}
    if args.faces is not None:
        raise UsageError(f"--faces applies to CAD files (STEP/IGES/BREP), not to {ext or 'this'} files")
    for f in fields_of(type(opts), "mesh"):  # one per meshing option
        if getattr(opts, f.name) != f.default and (f.name != "seams" or opts.seams == "cut"):  # seams open meshes too
            raise UsageError(f"{_flag(f.name)} applies to CAD files (STEP/IGES/BREP); a mesh file "
                             f"({ext or 'no extension'}) is flattened with its own elements")
    from .formats.meshfiles import SUPPORTED_EXTENSIONS, read_mesh
    from .formats.readers.detect import sniff_file

    mesh = read_mesh(args.input)
    fmt, note = sniff_file(args.input, SUPPORTED_EXTENSIONS.get(ext))
    return [mesh], [name], {"input": {"path": args.input, "kind": "mesh", "units": opts.units, "format": fmt,
                                      "notes": [note] if note else []}}


def _jsonable(obj):
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None  # JSON has no NaN / inf
    return obj


def write_outputs(blank, args, extra, opts):
    """Write every requested output, all or none; returns the metrics dict.

    A blank that failed its quality check gets only its ``--json`` and ``--report`` (they
    say why) unless ``--force``.
    """
    metrics = _jsonable(blank.metrics)
    metrics.update(_jsonable(extra))
    metrics["ok"] = bool(blank.ok)
    metrics["forced"] = bool(opts.force and not blank.ok)
    everything = blank.ok or opts.force
    map_out = getattr(args, "map_out", None) if everything else None
    if map_out and args.json:
        metrics["map_file"] = os.path.relpath(os.path.abspath(map_out), os.path.dirname(os.path.abspath(args.json)))
    with Staging(hold_signals=True) as stage:
        if args.output and everything:
            tol = _dxf_tolerance(blank, opts)
            if args.output.lower().endswith(".svg"):
                from .formats.svg import write_blank_svg

                info = _jsonable(write_blank_svg(stage.path(args.output), blank, tolerance=tol, geometry=opts.geometry))
                key = "svg"
            else:
                from .formats.dxf import write_blank_dxf

                info = _jsonable(write_blank_dxf(stage.path(args.output), blank, version=opts.dxf_version, tolerance=tol,
                                              labels=opts.labels, geometry=opts.geometry))
                key = "dxf"
            info["path"] = args.output
            metrics[key] = info
        if (args.mesh_out or args.surface_out) and everything:
            _write_meshes(blank, args.mesh_out and stage.path(args.mesh_out),
                          args.surface_out and stage.path(args.surface_out))
        if args.report:
            from .formats.report import write_blank_report

            write_blank_report(stage.path(args.report), blank, title=os.path.basename(args.input))
        if map_out:
            import numpy as np

            from .marks import SurfaceMap

            with open(stage.path(map_out), "wb") as fh:
                np.savez_compressed(fh, **SurfaceMap.of_blank(blank).arrays())
        if args.json:
            text = json.dumps(metrics, indent=2, allow_nan=False) + "\n"
            with open(stage.path(args.json), "w", encoding="utf-8") as fh:
                fh.write(text)
        stage.commit()
    return metrics


def _read_marks(args, kind):
    """The ``--marks`` values as items for the mark mappers (files read before any flattening)."""
    values = getattr(args, "marks", None) or ["auto"]
    if "none" in values:
        if len(values) > 1:
            raise UsageError("--marks none cannot be combined with other --marks")
        return []
    items = []
    for v in values:  # one per --marks
        if v == "auto":
            items.append("auto")
            continue
        from .formats.atomic import check_input_file

        check_input_file(v)
        if os.path.splitext(v)[1].lower() in CAD_EXTENSIONS:
            from .cad.marks import read_marks_file

            items += read_marks_file(v)
        else:
            from .marks import read_points_csv

            items += read_points_csv(v)
    return items


def _add_marks(blank, args, items, extra, opts):
    """Carry the marks onto the blank (CAD: from the B-rep; mesh: the user's items only)."""
    if not items:
        return
    if extra["input"]["kind"] == "cad":
        from .cad import load_shape
        from .cad.marks import attach_marks

        attach_marks(blank, load_shape(args.input), extra["input"], items)
    elif any(not isinstance(it, str) for it in items):
        from .cad.defaults import DEFAULT_ACCURACY_MM
        from .cad.marks import mesh_blank_marks

        blank.marks = mesh_blank_marks(blank, items, DEFAULT_ACCURACY_MM)


def cmd_map_back(args):
    from .formats.atomic import check_input_file
    from .marks import map_back

    check_input_file(args.blank_json)
    check_input_file(args.points)
    text = map_back(args.blank_json, args.points, project=_exact_surface(args.blank_json))
    if args.output:
        with Staging(hold_signals=True) as stage:
            with open(stage.path(args.output), "w", encoding="utf-8") as fh:
                fh.write(text)
            stage.commit()
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _exact_surface(json_path):
    """A projector onto the CAD faces a blank was developed from, if its CAD file is still there."""
    try:
        with open(json_path, encoding="utf-8") as fh:
            inp = json.load(fh).get("input") or {}
    except (OSError, ValueError, AttributeError):
        return None  # map_back says what is wrong with the file
    path = inp.get("path")
    if inp.get("kind") != "cad" or not path:
        return None
    path = path if os.path.isabs(path) else os.path.join(os.path.dirname(os.path.abspath(json_path)), path)
    if not os.path.isfile(path) and os.path.isfile(inp["path"]):
        path = inp["path"]  # relative to the folder flatten ran in
    if not os.path.isfile(path):
        return None
    from .cad.marks import faces_projector

    return faces_projector(path, inp.get("faces"))


def _dxf_tolerance(blank, opts) -> float:
    """``--tolerance``, or the default capped relative to the blank's size (mm)."""
    if opts.tolerance is not None:
        return opts.tolerance
    x0, y0, x1, y1 = blank.outline.bounds()
    return min(DXF_TOLERANCE_MM, DXF_TOLERANCE_REL * math.hypot(x1 - x0, y1 - y0))


def _write_meshes(blank, flat_path, surface_path):
    """The flat (z = 0) and the 3D mesh of all parts, same vertices in the same order, same faces.

    Vertices no element uses (they have no flat position) are left out of both files.
    """
    import numpy as np

    from .formats.meshfiles import write_mesh

    V, T, Q, UV = [], [], [], []
    off = 0
    for p in blank.parts:  # one per part
        used = p.mesh.used_vertices
        new_id = np.cumsum(used) - 1 + off
        V.append(p.mesh.vertices[used])
        UV.append(p.uv[used])
        T.append(new_id[p.mesh.triangles])
        Q.append(new_id[p.mesh.quads])
        off += int(used.sum())
    V, UV = np.vstack(V), np.vstack(UV)
    T = np.vstack(T).reshape(-1, 3)
    Q = np.vstack(Q).reshape(-1, 4)
    if surface_path:
        write_mesh(surface_path, V, T, Q, comment="rreo: the 3D mesh that was flattened (mm)")
    if flat_path:
        write_mesh(flat_path, np.column_stack([UV, np.zeros(len(UV))]), T, Q,
                  comment="rreo: the flat blank mesh (mm, z = 0), same vertex order as the surface mesh")


def cmd_flatten(args):
    _check_paths(args)
    t0 = time.perf_counter()
    opts = options_from_args(args)
    meshes, labels, extra = _load(args, opts)
    mark_items = _read_marks(args, extra["input"]["kind"])
    # the JSON says what the user asked for, before the CLI's own resolutions below
    extra["options"] = opts.to_dict()
    prog = Progress(not args.quiet, tol=opts.tol, max_iter=opts.max_iter)
    try:
        # force=True: a failing blank is still needed for its --json and --report
        if extra["input"]["kind"] == "cad":
            from .cad import develop_cad_meshes

            repair = False if opts.repair is None else opts.repair
            try:
                blank = develop_cad_meshes(meshes, options=opts, repair=repair, force=True, progress=prog, sources=labels,
                                           neutral=extra.pop("neutral"), seam_polylines=extra.pop("seam_polylines"))
            except MeshError as exc:  # say it in faces and edges, not mesh vertex ids
                from .cad import load_shape
                from .cad.faces import in_cad_terms

                raise (in_cad_terms(exc, load_shape(args.input), extra["input"].get("faces")) or exc) from None
        else:
            from .blank import develop

            repair = True if opts.repair is None else opts.repair
            try:
                blank = develop(meshes, options=opts, force=True, repair=repair, progress=prog, sources=labels)
            except MeshError as exc:  # the message names the file it is about
                name = os.path.basename(args.input)
                if name in str(exc):
                    raise
                raise type(exc)(f"{name}: {exc}", points=exc.points) from None
    finally:
        prog.close()
    _add_marks(blank, args, mark_items, extra, opts)
    blank.time_s = time.perf_counter() - t0
    blank.warnings[:0] = extra["input"].get("notes", [])  # what the reader said about the input file
    metrics = write_outputs(blank, args, extra, opts)
    if not blank.ok:
        raise QualityError(_quality_message(blank.certificate.failures, args, opts), blank.certificate, blank)
    if not args.quiet:
        _summary(metrics, args)
    return EXIT_OK


def _quality_message(failures, args, opts) -> str:
    """One line for a failed certificate: the first failure in full, the others counted."""
    first = failures[0] if failures else "unknown failure"
    more = ""
    if len(failures) > 1:
        where = f"listed in {args.json}" if args.json else "give --json to list them"
        more = f" (and {len(failures) - 1} more failed check{'s' if len(failures) > 2 else ''}: {where})"
    what = "DXF written anyway (--force)" if opts.force else "no DXF written (use --force to write it)"
    return f"the blank failed its quality check: {first}{more}; {what}"


def _summary(m, args):
    s = m["size"]
    lines = [
        f"blank: {s['width']:.2f} x {s['height']:.2f} mm, area {m['blank_area']:.1f} mm^2 "
        f"(surface {m['area_3d']:.1f} mm^2), {m['n_parts']} part(s), {m['n_holes']} hole(s)",
        f"D_area {m['d_area']:.3e}, mean angle error {m['angle_error_deg']:.3f} deg, "
        f"max area strain {100 * m['max_area_strain']:.2f} %, flipped {m['flipped']}, "
        f"{m['iterations']} iterations ({m['stop_reason']}), {m['time_s']:.2f} s",
    ]
    sh = m.get("sheet")
    if sh:
        lines.append(f"sheet: t {sh['thickness']:.4g} mm, K {sh['k_factor']:.3g}, side {sh['side']} "
                     f"({sh['detected']}): neutral surface {sh['area_neutral']:.1f} mm^2, selected surface "
                     f"{sh['area_selected']:.1f} mm^2")
    for w in m["warnings"]:
        lines.append(f"warning: {w}")
    if args.output:
        lines.append(f"wrote {args.output}")
    sys.stderr.write("\n".join(lines) + "\n")


def cmd_batch(args):
    from .batch import run_batch, summary_line
    # the workers import the flatten by module name: `python -m rreo_core.cli` names this module __main__
    from .cli import cmd_flatten as flatten

    defaults = _Parser(add_help=False)
    add_command_arguments(defaults)
    defaults = vars(defaults.parse_args([]))
    options = {k: getattr(args, k) for k in defaults}
    code, rows = run_batch(args.inputs, args.output_dir, flatten=flatten, options=options, defaults=defaults,
                           jobs=args.jobs, scheduler=args.scheduler, resume=args.resume, quiet=args.quiet)
    if not args.quiet:
        _say(summary_line(rows, code) + f"; summary in {os.path.join(args.output_dir, 'summary.csv')}")
    return code


def cmd_faces(args):
    if not os.path.exists(args.input):
        raise InputError(f"input file {args.input!r} does not exist")
    ext = os.path.splitext(args.input)[1].lower()
    if ext not in CAD_EXTENSIONS:
        raise InputError(f"'rreo faces' lists faces of CAD files ({', '.join(CAD_EXTENSIONS)}), got {ext or 'no extension'}")
    from .cad import format_face_table, list_faces, load_shape

    rows = list_faces(load_shape(args.input))
    if args.json:
        sys.stdout.write(json.dumps(_jsonable(rows), indent=2) + "\n")
    else:
        sys.stdout.write(format_face_table(rows) + "\n")
    return EXIT_OK


def cmd_demo(args):
    from .samples import FORMED_PANEL

    out = args.output_dir
    if os.path.exists(out) and not os.path.isdir(out):
        raise OutputError(f"{out!r} exists and is not a folder")
    os.makedirs(out, exist_ok=True)
    ns = build_parser().parse_args(
        ["flatten", FORMED_PANEL, "-o", os.path.join(out, "blank.dxf"), "--report", os.path.join(out, "report.png"),
         "--json", os.path.join(out, "metrics.json")] + (["--quiet"] if args.quiet else [])
    )
    code = cmd_flatten(ns)
    if not args.quiet:
        sys.stderr.write(f"demo outputs in {os.path.abspath(out)}: blank.dxf, report.png, metrics.json\n")
    return code


def _one_line(text) -> str:
    """Collapse a message to one line (messages from libraries may hold newlines)."""
    return re.sub(r"\s+", " ", str(text)).strip()


def _os_error(exc: OSError) -> str:
    where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
    return f"{where}{exc.strerror or exc}: check the path, its permissions and the free space"


def main(argv=None) -> int:
    """Run the command line; returns the exit status (see the module docstring)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    logging.basicConfig(level=logging.DEBUG if debug else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    with warnings.catch_warnings():
        if debug:
            logging.captureWarnings(True)
        else:
            # numerical RuntimeWarnings of a failing solve must not break the one-line rule;
            # the failure itself is reported by the quality check
            warnings.simplefilter("ignore")
        try:
            with _terminate_as_exception():
                return _dispatch(argv, debug)
        finally:
            if debug:
                logging.captureWarnings(False)


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived: unwinds like Ctrl-C, so staged outputs are discarded."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


@contextlib.contextmanager
def _terminate_as_exception():
    """While the command runs, SIGTERM and SIGHUP raise :class:`Terminated` (the CLI owns its
    process; the previous handlers are restored, so ``main()`` called in-process leaves none)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def raise_terminated(signum, frame):
        raise Terminated(signum)

    names = [s for s in ("SIGTERM", "SIGHUP") if hasattr(signal, s)]
    old = [(getattr(signal, s), signal.signal(getattr(signal, s), raise_terminated)) for s in names]
    try:
        yield
    finally:
        for s, h in old:
            signal.signal(s, h)


def _say(text):
    sys.stderr.write(_one_line(text) + "\n")
    sys.stderr.flush()


def _files_like_options(argv):
    """A file whose name starts with '-' is taken for an option: say how to name it instead."""
    for a in argv:
        if a.startswith("-") and a != "-" and os.path.isfile(a):
            raise UsageError(f"{a!r} is a file, but its name reads as an option: write it as ./{a}")


def _dispatch(argv, debug) -> int:
    try:
        try:
            args = build_parser().parse_args(argv)
        except UsageError:
            _files_like_options(argv)
            raise
        if args.command is None:
            build_parser().print_usage(sys.stderr)
            _say("rreo: error: give a command: flatten, batch, faces, demo or map-back (see 'rreo --help')")
            return EXIT_INPUT
        return {"flatten": cmd_flatten, "batch": cmd_batch, "faces": cmd_faces, "demo": cmd_demo,
                "map-back": cmd_map_back}[args.command](args)
    except KeyboardInterrupt:
        _say("rreo: interrupted: no output file was written or changed")
        return EXIT_INTERRUPT
    except Terminated as exc:
        _say(f"rreo: stopped by {signal.Signals(exc.signum).name}: no output file was written or changed")
        return 128 + exc.signum
    except MemoryError:
        if debug:
            raise
        _say("rreo: error: not enough memory for this input: mesh CAD faces more coarsely "
             "(--linear-deflection or --size) or flatten fewer faces at a time")
        return EXIT_INPUT
    except QualityError as exc:
        if debug:
            raise
        _say(f"rreo: {exc}")
        return EXIT_QUALITY
    except Cancelled as exc:
        _say(f"rreo: {exc}: no output file was written or changed")
        return EXIT_INTERRUPT
    except InputError as exc:
        if debug:
            raise
        _say(f"rreo: error: {exc}")
        return EXIT_INPUT
    except RreoError as exc:
        if debug:
            raise
        _say(f"rreo: error: {exc}")
        return EXIT_INTERNAL
    except SystemExit as exc:  # --help / --version
        return int(exc.code or 0)
    except OSError as exc:  # the OS refused a read or a write (full disk, read-only, permissions)
        if debug:
            raise
        _say(f"rreo: error: {_os_error(exc)}")
        return EXIT_INPUT
    except Exception as exc:  # a bug: say so in one line, details with --debug
        if debug:
            raise
        _say(f"rreo: internal error: {type(exc).__name__}: {exc} (rerun with --debug and report it)")
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
