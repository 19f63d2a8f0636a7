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
import tempfile
import threading
import time
import warnings

from . import __version__
from .errors import Cancelled, InputError, OutputError, QualityError, RreoError

#: Input length units and their factor to millimetres.
UNITS = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4, "ft": 304.8, "um": 1e-3}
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


def _arg_type(kind, ok, need):
    """An argparse type: parse with ``kind`` (int or float), then require ``ok(value)``.

    ``need`` says in words what is allowed ("positive", "in (0, 1]"); NaN is never allowed.
    """

    def conv(s):
        try:
            v = kind(s)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected {'a whole number' if kind is int else 'a number'}, got {s!r}"
            ) from None
        if not ok(v):
            raise argparse.ArgumentTypeError(f"must be {need}, got {s!r}")
        return v

    return conv


def _positive(kind):
    return _arg_type(kind, lambda v: v > 0, "positive")


_nonneg_float = _arg_type(float, lambda v: v >= 0, ">= 0")
_count = _arg_type(int, lambda v: v >= 0, ">= 0")
_theta = _arg_type(float, lambda v: 0 < v <= 1, "in (0, 1]")
_poisson = _arg_type(float, lambda v: 0 <= v < 1, "in [0, 1) (plane stress)")


EPILOG = """\
exit status:
  0    success
  1    internal error (a bug: rerun with --debug and report it)
  2    bad input or usage: one line on stderr says what and what to do; nothing is written
  3    the blank failed its quality check: no DXF (the --json and --report files say why);
       with --force the DXF is written anyway and the exit status is still 3
  130  interrupted (Ctrl-C): no output file is changed
"""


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
    f.add_argument("-o", "--output", metavar="OUT.dxf", help="DXF blank to write")
    f.add_argument("--json", metavar="METRICS.json", help="write the metrics as JSON")
    f.add_argument("--mesh-out", metavar="FLAT.obj", help="write the flat mesh (z = 0) as OBJ")
    f.add_argument("--surface-out", metavar="SURFACE.obj", help="write the 3D mesh that was flattened as OBJ")
    f.add_argument("--report", metavar="REPORT.png", help="write a strain-map report (PNG, or SVG by extension)")
    g = f.add_argument_group("solver")
    g.add_argument("--theta", type=_theta, default=0.7, help="load weight / damping in (0, 1] (default 0.7)")
    g.add_argument("--nu", type=_poisson, default=0.3, help="Poisson's ratio in [0, 1): 0 keeps angles (ARAP), "
                   "towards 1 keeps areas (default 0.3, sheet steel)")
    g.add_argument("--tol", type=_positive(float), default=None, help="step tolerance relative to the part size (default 1e-9)")
    g.add_argument("--max-iter", type=_count, default=None, help="iteration cap (default 300)")
    g.add_argument("--init", choices=("auto", "lscm", "floater"), default="auto", help="initial map (default auto)")
    g.add_argument("--mode", choices=("fast", "paper"), default="fast",
                   help="fast (default) or paper-faithful re-factorisation every iteration; same answer")
    o = f.add_argument_group("units and output")
    o.add_argument("--units", choices=sorted(UNITS), default=None,
                   help="length unit of a mesh file (default mm); CAD files carry their own units")
    o.add_argument("--tolerance", type=_nonneg_float, default=None, metavar="MM",
                   help=f"chord deviation allowed when simplifying DXF loops (default {DXF_TOLERANCE_MM} mm, "
                   f"or {DXF_TOLERANCE_REL:g} x the blank's size for parts smaller than that allows)")
    o.add_argument("--dxf-version", choices=("R2000", "R12"), default="R2000", help="DXF version (default R2000)")
    o.add_argument("--labels", action="store_true", help="write part labels on layer MARK")
    o.add_argument("--force", action="store_true",
                   help="write the DXF (and meshes) even if the blank fails its quality check; exit status still 3")
    o.add_argument("--quiet", action="store_true", help="no progress bar and no summary (errors are still printed)")
    c = f.add_argument_group("CAD input (STEP / IGES / BREP)")
    c.add_argument("--faces", metavar="LIST", help="faces to flatten, FreeCAD numbering, e.g. 1,3,5-7 (default all)")
    c.add_argument("--element", choices=("tri", "quad"), default="tri", help="element type (quad needs gmsh)")
    c.add_argument("--size", type=_positive(float), metavar="MM", help="target element size in mm")
    c.add_argument("--linear-deflection", type=_positive(float), metavar="MM", help="chord deflection in mm")
    c.add_argument("--angular-deflection", type=_positive(float), metavar="RAD", help="angular deflection in rad")
    f.add_argument("--debug", action="store_true", help="show tracebacks and debug logging")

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


class Staging:
    """All-or-nothing output files.

    :meth:`path` gives a hidden temporary file beside each target (same extension, so
    writers that pick the format from the name still work); :meth:`commit` renames all of
    them onto their targets (Ctrl-C is ignored during these few renames); :meth:`discard`
    deletes them.  Used as a context manager, an exception discards everything.
    """

    def __init__(self):
        self.items = []

    def path(self, target) -> str:
        target = os.fspath(target)
        folder = os.path.dirname(os.path.abspath(target))
        base = os.path.basename(target)
        fd, tmp = tempfile.mkstemp(prefix=f".{base}.", suffix=".part" + os.path.splitext(base)[1], dir=folder)
        os.close(fd)
        self.items.append((tmp, target))
        return tmp

    def commit(self):
        umask = os.umask(0)
        os.umask(umask)
        main_thread = threading.current_thread() is threading.main_thread()
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main_thread else None
        try:
            for tmp, target in self.items:  # one per output file
                os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files: give plain open()'s mode
                os.replace(tmp, target)
            self.items = []
        finally:
            if main_thread:
                signal.signal(signal.SIGINT, old)

    def discard(self):
        for tmp, _ in self.items:  # one per output file
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        self.items = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.discard()
        return False


def _outputs(args):
    outs = [getattr(args, k) for k in ("output", "json", "mesh_out", "surface_out", "report")]
    return [x for x in outs if x]


def _check_paths(args):
    from .formats.atomic import check_output_path

    if not os.path.exists(args.input):
        raise InputError(f"input file {args.input!r} does not exist")
    if os.path.isdir(args.input):
        raise InputError(f"input {args.input!r} is a folder, not a file")
    outs = _outputs(args)
    if not outs:
        raise UsageError("nothing to write: give -o OUT.dxf (and/or --json, --mesh-out, --surface-out, --report)")
    for o in outs:
        check_output_path(o, [args.input])
    if len({os.path.abspath(o) for o in outs}) != len(outs):
        raise OutputError("two outputs have the same file name: give each output its own path")
    if args.output and os.path.splitext(args.output)[1].lower() not in BLANK_SUFFIXES:
        raise OutputError(f"-o {args.output!r}: the blank is written as DXF or SVG, give a name ending in .dxf or .svg")
    if args.report and os.path.splitext(args.report)[1].lower() not in (".png", ".svg"):
        raise OutputError(f"--report {args.report!r}: give a name ending in .png or .svg")


def _load(args):
    """Read the input: list of SurfaceMesh, their labels, units factor and info."""
    ext = os.path.splitext(args.input)[1].lower()
    name = os.path.basename(args.input)
    if ext in CAD_EXTENSIONS:
        if args.units not in (None, "mm"):
            raise UsageError("--units applies to mesh files; CAD files carry their own units (read as mm)")
        from .cad import load_meshes

        opts = dict(element=args.element, size=args.size, linear_deflection=args.linear_deflection,
                    angular_deflection=args.angular_deflection)
        meshes, info = load_meshes(args.input, faces=args.faces, **opts)
        labels = [f"{name} faces {','.join(map(str, g))}" for g in info.get("groups", [[]] * len(meshes))]
        return meshes, labels, 1.0, {"input": {"path": args.input, "kind": "cad", **_jsonable(info)}}
    for opt in ("faces", "size", "linear_deflection", "angular_deflection"):
        if getattr(args, opt) is not None:
            raise UsageError(f"--{opt.replace('_', '-')} applies to CAD files (STEP/IGES/BREP), not to {ext or 'this'} files")
    if args.element != "tri":
        raise UsageError("--element applies to CAD files; a mesh file is flattened with its own elements")
    from .formats.meshfiles import read_mesh

    mesh = read_mesh(args.input)
    units = args.units or "mm"
    return [mesh], [name], UNITS[units], {"input": {"path": args.input, "kind": "mesh", "units": units}}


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


def _solver_options(args):
    from .solver import DEFAULT_MAX_ITER, DEFAULT_TOL

    return dict(theta=args.theta, nu=args.nu, tol=args.tol or DEFAULT_TOL,
                max_iter=DEFAULT_MAX_ITER if args.max_iter is None else args.max_iter,
                init=args.init, mode=args.mode)


def write_outputs(blank, args, extra):
    """Write every requested output, all or none; returns the metrics dict.

    A blank that failed its quality check gets only its ``--json`` and ``--report`` (they
    say why) unless ``--force``.
    """
    metrics = _jsonable(blank.metrics)
    metrics.update(_jsonable(extra))
    metrics["ok"] = bool(blank.ok)
    metrics["forced"] = bool(args.force and not blank.ok)
    everything = blank.ok or args.force
    with Staging() as stage:
        if args.output and everything:
            # --geometry arcs|polyline (default arcs), when the parser has the flag
            geometry = getattr(args, "geometry", None) or "arcs"
            tol = _dxf_tolerance(blank, args)
            if args.output.lower().endswith(".svg"):
                info = _jsonable(blank.to_svg(stage.path(args.output), tolerance=tol, geometry=geometry))
                key = "svg"
            else:
                info = _jsonable(blank.to_dxf(stage.path(args.output), version=args.dxf_version, tolerance=tol,
                                              labels=args.labels, geometry=geometry))
                key = "dxf"
            info["path"] = args.output
            metrics[key] = info
        if (args.mesh_out or args.surface_out) and everything:
            _write_meshes(blank, args.mesh_out and stage.path(args.mesh_out),
                          args.surface_out and stage.path(args.surface_out))
        if args.report:
            from .formats.report import write_blank_report

            write_blank_report(stage.path(args.report), blank, title=os.path.basename(args.input))
        if args.json:
            text = json.dumps(metrics, indent=2, allow_nan=False) + "\n"
            with open(stage.path(args.json), "w", encoding="utf-8") as fh:
                fh.write(text)
        stage.commit()
    return metrics


def _dxf_tolerance(blank, args) -> float:
    """``--tolerance``, or the default capped relative to the blank's size (mm)."""
    if args.tolerance is not None:
        return args.tolerance
    x0, y0, x1, y1 = blank.outline.bounds()
    return min(DXF_TOLERANCE_MM, DXF_TOLERANCE_REL * math.hypot(x1 - x0, y1 - y0))


def _write_meshes(blank, flat_path, surface_path):
    """The flat (z = 0) and the 3D mesh of all parts, same vertices in the same order, same faces.

    Vertices no element uses (they have no flat position) are left out of both files.
    """
    import numpy as np

    from .formats.meshfiles import write_obj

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
        write_obj(surface_path, V, T, Q, comment="rreo: the 3D mesh that was flattened (mm)")
    if flat_path:
        write_obj(flat_path, np.column_stack([UV, np.zeros(len(UV))]), T, Q,
                  comment="rreo: the flat blank mesh (mm, z = 0), same vertex order as the surface mesh")


def cmd_flatten(args):
    _check_paths(args)
    t0 = time.perf_counter()
    meshes, labels, scale, extra = _load(args)
    from .blank import develop

    opts = _solver_options(args)
    prog = Progress(not args.quiet, tol=opts["tol"], max_iter=opts["max_iter"])
    try:
        # CAD meshes are welded by topology and cut at seams on purpose (info["exact"]): the
        # mesh repair's positional weld would close those cuts again
        exact = bool(extra["input"].get("exact", False))
        blank = develop(meshes, units_scale=scale, force=True, progress=prog, sources=labels, repair=not exact, **opts)
    finally:
        prog.close()
    blank.time_s = time.perf_counter() - t0
    metrics = write_outputs(blank, args, extra)
    if not blank.ok:
        raise QualityError(_quality_message(blank.certificate.failures, args), blank.certificate, blank)
    if not args.quiet:
        _summary(metrics, args)
    return EXIT_OK


def _quality_message(failures, args) -> str:
    """One line for a failed certificate: the first failure in full, the others counted."""
    first = failures[0] if failures else "unknown failure"
    more = ""
    if len(failures) > 1:
        where = f"listed in {args.json}" if args.json else "give --json to list them"
        more = f" (and {len(failures) - 1} more failed check{'s' if len(failures) > 2 else ''}: {where})"
    what = "DXF written anyway (--force)" if args.force else "no DXF written (use --force to write it)"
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
    for w in m["warnings"]:
        lines.append(f"warning: {w}")
    if args.output:
        lines.append(f"wrote {args.output}")
    sys.stderr.write("\n".join(lines) + "\n")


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
    return f"{where}{exc.strerror or exc}: check the path and its permissions"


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
            return _dispatch(argv, debug)
        finally:
            if debug:
                logging.captureWarnings(False)


def _say(text):
    sys.stderr.write(_one_line(text) + "\n")
    sys.stderr.flush()


def _dispatch(argv, debug) -> int:
    try:
        args = build_parser().parse_args(argv)
        if args.command is None:
            build_parser().print_usage(sys.stderr)
            _say("rreo: error: give a command: flatten, faces or demo (see 'rreo --help')")
            return EXIT_INPUT
        return {"flatten": cmd_flatten, "faces": cmd_faces, "demo": cmd_demo}[args.command](args)
    except KeyboardInterrupt:
        _say("rreo: interrupted: no output file was written or changed")
        return EXIT_INTERRUPT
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
    except (FileNotFoundError, PermissionError, IsADirectoryError, NotADirectoryError) as exc:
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
