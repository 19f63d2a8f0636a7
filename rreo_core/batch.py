"""Batches: every part of a folder or an assembly developed in one command (``rreo batch``).

Each part is developed by the very function ``rreo flatten`` runs (handed in by the
command line as ``flatten``), with ``-o OUTDIR/<name>.dxf --json OUTDIR/<name>.json``, so
a part's blank is the one a single ``rreo flatten`` run gives, to the bit.  The batch adds
one key, ``"batch"``, at the end of each part's JSON: the options the part was made with,
the input's size and modification time, and its summary row; ``--resume`` reads it back.

Where the parts run:

* locally (default): every part in its own process, at most ``jobs`` at a time.  The
  processes are forked from a forkserver that has imported rreo, numpy and scipy once, so
  a part costs a fork, not an interpreter start-up.  One process per part (not a
  ``ProcessPoolExecutor``, where one dead worker breaks the whole pool and every part
  running beside it) means a crash or a memory blow-up costs exactly that part, whose row
  then says how its process died;
* on a Dask ``distributed`` scheduler (``scheduler="tcp://HOST:PORT"``, or ``"local"``
  for a ``LocalCluster`` on the loopback interface).  Dask is imported only then.  A part
  whose worker died is re-run by the scheduler on another worker; an exception inside a
  part is never retried (it is the part's answer: bad input, refused).  The inputs and
  OUTDIR must be visible at the same paths on every worker.

CAD files are split before the parts are scheduled (in a worker too, so that a reader
crash costs only that file): one blank per solid, per shell that is not in a solid, and
one for the faces that are in no shell; a file that is one body gives one blank named
after the file, several bodies give ``<stem>_<k>`` (k = the body's 1-based number in the
file, stable whatever ``--faces`` selects).

Layer: beside ``cli.py``'s sub-commands, above ``formats/`` and ``cad/`` (imported lazily);
it never imports the command line, which hands it the flatten function.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import math
import multiprocessing
import multiprocessing.connection
import os
import signal
import sys
import time
import warnings
from dataclasses import dataclass

from .errors import Cancelled, InputError, QualityError

#: Row status -> exit status of a single ``rreo flatten`` run giving it.
STATUS_CODES = {"ok": 0, "refused": 3, "bad input": 2, "error": 1, "cancelled": 130}
#: The columns of summary.csv, in order.
SUMMARY_COLUMNS = ("name", "status", "exit_code", "width_mm", "height_mm", "area_mm2", "d_area",
                   "max_area_strain", "time_s", "message")
#: The JSON key the batch adds to every part's metrics file.
BATCH_KEY = "batch"
#: Flatten options that apply only to CAD inputs / only to mesh inputs; the other kind
#: gets their default, so one batch may mix both kinds of files.
CAD_ONLY_OPTIONS = ("faces", "element", "size", "linear_deflection", "angular_deflection")
MESH_ONLY_OPTIONS = ("units", "units_scale")
CAD_EXTENSIONS = (".step", ".stp", ".iges", ".igs", ".brep", ".brp")
#: How often a Dask task whose worker died is re-run, and how often a part raising an
#: exception that is not a part's answer (a lost connection, a worker restart) is retried.
DASK_RETRIES = 2
#: Seconds to wait for a Dask scheduler to answer.
DASK_CONNECT_TIMEOUT_S = 30
#: Redraw the progress line at most this often (seconds).
PROGRESS_INTERVAL_S = 0.25
#: Seconds to wait for a cancelled local part process to end after SIGTERM before SIGKILL.
TERMINATE_GRACE_S = 2.0
#: Modules the forkserver imports once, so that every part process starts with them loaded
#: (what a flatten of a mesh imports; a module that is not installed is skipped).
PRELOAD = ["numpy", "scipy.sparse", "scipy.sparse.linalg", "sksparse.cholmod", "ezdxf", "rreo_core.cli",
           "rreo_core.blank", "rreo_core.quality", "rreo_core.repair", "rreo_core.geometry2d",
           "rreo_core.formats.dxf", "rreo_core.formats.meshfiles", "rreo_core.formats.readers"]
#: ... and, when the batch holds CAD files, what the CAD path imports.
PRELOAD_CAD = ["rreo_core.cad", "OCP.BRep", "OCP.BRepMesh", "OCP.BRepTools", "OCP.STEPControl", "OCP.IGESControl",
               "OCP.TopExp", "OCP.TopoDS", "OCP.BRepAdaptor", "OCP.BRepGProp", "OCP.BRepLProp"]


@dataclass(frozen=True)
class Part:
    """One blank to develop: ``input`` with ``faces`` (CAD only; None = every face)."""

    name: str
    input: str
    faces: str | None = None


def mesh_extensions():
    from .formats.meshfiles import SUPPORTED_EXTENSIONS

    return tuple(SUPPORTED_EXTENSIONS)


def collect_inputs(paths):
    """The files of a batch: each given file, and the mesh and CAD files directly in each given folder.

    Folders are not searched recursively; hidden files are skipped; the order is the
    order given, each folder's files sorted by name.  A path that does not exist is kept
    (its part is reported as bad input).
    """
    known = mesh_extensions() + CAD_EXTENSIONS
    out = []
    for p in paths:  # one per command-line input
        if os.path.isdir(p):
            names = sorted(n for n in os.listdir(p) if not n.startswith(".") and os.path.splitext(n)[1].lower() in known)
            out.extend(os.path.join(p, n) for n in names if os.path.isfile(os.path.join(p, n)))
        else:
            out.append(p)
    return out


def is_cad(path) -> bool:
    return os.path.splitext(path)[1].lower() in CAD_EXTENSIONS


def part_options(options: dict, defaults: dict, part: Part) -> dict:
    """The flatten options that apply to ``part`` (the ones recorded for ``--resume``)."""
    opts = dict(options)
    for k in MESH_ONLY_OPTIONS if is_cad(part.input) else CAD_ONLY_OPTIONS:
        if k in opts:
            opts[k] = defaults.get(k)
    if is_cad(part.input):
        opts["faces"] = part.faces
    opts.pop("quiet", None)  # no effect on the outputs
    return json.loads(json.dumps(opts))


def cad_bodies(path, faces=None):
    """The face numbers of each body of a CAD file: solids, free shells, then free faces.

    Parameters
    ----------
    path : str
        STEP/IGES/BREP file.
    faces : str, optional
        ``--faces`` selection ("1,3,5-7"); bodies left with no selected face are dropped.

    Returns
    -------
    list of (int, list of int)
        (1-based body number in the file, its selected face numbers in FreeCAD order).
    """
    from OCP.TopAbs import TopAbs_FACE, TopAbs_SHELL, TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer

    from .cad import load_shape, parse_face_list
    from .cad.shapes import face_map

    shape = load_shape(path)
    fmap = face_map(shape)
    chosen = None if faces is None else set(parse_face_list(faces, fmap.Extent()))
    if chosen is not None and max(chosen) > fmap.Extent():
        from .errors import CadError

        raise CadError(f"{path}: face {max(chosen)} does not exist (the file has {fmap.Extent()} faces)")

    def faces_of(sub):
        exp, found = TopExp_Explorer(sub, TopAbs_FACE), []
        while exp.More():  # one per face of the body
            found.append(fmap.FindIndex(exp.Current()))
            exp.Next()
        return sorted(set(found))

    bodies, seen = [], set()
    for kind, avoid in ((TopAbs_SOLID, None), (TopAbs_SHELL, TopAbs_SOLID)):
        exp = TopExp_Explorer(shape, kind) if avoid is None else TopExp_Explorer(shape, kind, avoid)
        while exp.More():  # one per solid / free shell
            group = [k for k in faces_of(exp.Current()) if k not in seen]
            seen.update(group)
            if group:
                bodies.append(group)
            exp.Next()
    loose = [k for k in range(1, fmap.Extent() + 1) if k not in seen]
    if loose:
        bodies.append(loose)
    numbered = [(i + 1, g if chosen is None else [k for k in g if k in chosen]) for i, g in enumerate(bodies)]
    return [(i, g) for i, g in numbered if g]


def split_input(path, faces=None):
    """The parts of one input file: ``{"parts": [(name, faces), ...]}`` or ``{"bad input": message}``.

    Runs in a worker: a CAD reader may crash on a broken file.
    """
    stem = os.path.splitext(os.path.basename(path))[0]
    if not is_cad(path) or not os.path.isfile(path):
        return {"parts": [(stem, None)]}
    try:
        bodies = cad_bodies(path, faces)
    except InputError as exc:
        return {"bad input": _one_line(exc)}
    if len(bodies) == 1:
        return {"parts": [(stem, faces)]}  # exactly what `rreo flatten FILE [--faces ...]` develops
    return {"parts": [(f"{stem}_{i}", ",".join(map(str, g))) for i, g in bodies]}


def _one_line(text) -> str:
    return " ".join(str(text).split())


def _stat(path):
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_ino, st.st_mtime_ns, st.st_size)


def part_paths(outdir, name):
    return os.path.join(outdir, name + ".dxf"), os.path.join(outdir, name + ".json")


def input_stamp(path) -> dict | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return {"path": os.path.abspath(path), "size": st.st_size, "mtime_ns": st.st_mtime_ns}


def develop_part(flatten, options, defaults, part: Part, outdir) -> dict:
    """Develop one part with ``flatten`` (``rreo flatten``'s function); returns its summary row.

    The part's outputs are ``OUTDIR/<name>.dxf`` and ``OUTDIR/<name>.json``; an output
    of an earlier run that this run did not write again (the part now fails) is deleted,
    so that OUTDIR never holds a stale blank beside the summary.
    """
    dxf, js = part_paths(outdir, part.name)
    before = {p: _stat(p) for p in (dxf, js)}
    opts = part_options(options, defaults, part)
    ns = argparse.Namespace(**{**defaults, **opts})
    ns.faces = part.faces if is_cad(part.input) else None
    ns.__dict__.update(command="flatten", input=part.input, output=dxf, json=js, mesh_out=None,
                       surface_out=None, report=None, quiet=True, debug=False)
    stamp = input_stamp(part.input)
    t0 = time.perf_counter()
    status, message = "ok", ""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # as the command line: the quality check reports a failing solve
        try:
            flatten(ns)
        except QualityError as exc:
            status, message = "refused", str(exc)
        except (InputError, FileNotFoundError, PermissionError, IsADirectoryError, NotADirectoryError) as exc:
            status, message = "bad input", str(exc)
        except Cancelled as exc:
            status, message = "cancelled", str(exc)
        except Exception as exc:  # a bug while developing this part: the others go on
            status, message = "error", f"internal error: {type(exc).__name__}: {exc}"
    row = {"name": part.name, "input": part.input, "faces": part.faces, "status": status,
           "exit_code": STATUS_CODES[status], "message": _one_line(message),
           "time_s": time.perf_counter() - t0}
    wrote = {p: _stat(p) != before[p] and _stat(p) is not None for p in (dxf, js)}
    for p in (dxf, js):
        if not wrote[p] and before[p] is not None:
            with contextlib.suppress(OSError):
                os.unlink(p)
    if wrote[js]:
        from .formats.atomic import write_text_atomic

        with open(js, encoding="utf-8") as fh:
            metrics = json.load(fh)
        row.update(metrics_row(metrics))
        if status == "ok" and metrics.get("warnings"):
            row["message"] = _one_line("; ".join(metrics["warnings"]))
        metrics[BATCH_KEY] = {"options": opts, "input": stamp, "row": row}
        write_text_atomic(js, json.dumps(metrics, indent=2, allow_nan=False) + "\n")
    return row


def metrics_row(m) -> dict:
    size = m.get("size") or {}
    return {"width_mm": size.get("width"), "height_mm": size.get("height"), "area_mm2": m.get("blank_area"),
            "d_area": m.get("d_area"), "max_area_strain": m.get("max_area_strain"), "solve_s": m.get("time_s")}


def up_to_date(part: Part, options, defaults, outdir) -> dict | None:
    """The recorded row of ``part`` if ``--resume`` may skip it, else None.

    Skipped when its JSON holds the batch record of the same options and of the input as it
    is now (size and modification time), the JSON (and the DXF, unless the part was
    refused without ``--force``) is newer than the input.
    """
    dxf, js = part_paths(outdir, part.name)
    stamp = input_stamp(part.input)
    if stamp is None or not os.path.isfile(js):
        return None
    try:
        with open(js, encoding="utf-8") as fh:
            rec = json.load(fh).get(BATCH_KEY)
    except (OSError, ValueError, AttributeError):
        return None
    if not isinstance(rec, dict) or rec.get("options") != part_options(options, defaults, part):
        return None
    if rec.get("input") != stamp or os.stat(js).st_mtime_ns < stamp["mtime_ns"]:
        return None
    row = dict(rec.get("row") or {})
    if row.get("status") not in ("ok", "refused"):
        return None
    if row["status"] == "ok" or options.get("force"):  # a DXF was written
        if not os.path.isfile(dxf) or os.stat(dxf).st_mtime_ns < stamp["mtime_ns"]:
            return None
    row["resumed"] = True
    return row


# ------------------------------------------------------------------------------- runners
def _child(conn, fn, args):
    """Body of a local part process: run ``fn(*args)`` and send ("ok", value) or ("raised", text)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the batch cancels its parts itself
    try:
        out = ("ok", fn(*args))
    except BaseException as exc:  # any failure must reach the batch as this task's answer
        out = ("raised", f"{type(exc).__name__}: {exc}")
    conn.send(out)
    conn.close()


def _death(exitcode) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        hint = " (out of memory?)" if -exitcode == signal.SIGKILL else ""
        return f"the part's process was killed by {name}{hint}"
    return f"the part's process ended with exit code {exitcode} before giving a result"


class LocalRunner:
    """Each task in its own process (forked from a preloaded forkserver), ``jobs`` at a time."""

    def __init__(self, jobs: int, cad: bool = False):
        self.jobs = max(int(jobs), 1)
        self.ctx = multiprocessing.get_context("forkserver")
        self.ctx.set_forkserver_preload(PRELOAD + (PRELOAD_CAD if cad else []))
        self.running, self.drained = {}, []

    def run(self, tasks):
        """Yield (key, ("ok", value) | ("raised", text) | ("died", text)) as tasks end."""
        pending = list(tasks)[::-1]
        try:
            while pending or self.running:
                while pending and len(self.running) < self.jobs:
                    key, fn, args = pending.pop()
                    rd, wr = self.ctx.Pipe(duplex=False)
                    proc = self.ctx.Process(target=_child, args=(wr, fn, args), daemon=True)
                    proc.start()
                    wr.close()
                    self.running[rd] = (key, proc)
                ready = multiprocessing.connection.wait(list(self.running), timeout=PROGRESS_INTERVAL_S)
                for rd in ready:  # one per ended task
                    key, proc = self.running.pop(rd)
                    try:
                        out = rd.recv()
                    except (EOFError, OSError):
                        proc.join()
                        out = ("died", _death(proc.exitcode))
                    rd.close()
                    proc.join()
                    yield key, out
                if not ready:
                    yield None, None  # a tick for the progress line
        finally:
            self.cancel()

    def cancel(self):
        """Stop the running tasks; the answers of those that had already finished go to ``drained``."""
        for rd, (key, _) in list(self.running.items()):  # one per running part
            with contextlib.suppress(EOFError, OSError):
                if rd.poll():
                    self.drained.append((key, rd.recv()))
        procs = [proc for _, proc in self.running.values()]
        for proc in procs:  # one per running part
            proc.terminate()
        deadline = time.monotonic() + TERMINATE_GRACE_S
        for proc in procs:
            proc.join(max(deadline - time.monotonic(), 0.0))
            if proc.is_alive():
                proc.kill()
                proc.join()
        for rd in self.running:
            rd.close()
        self.running = {}

    def close(self):
        self.cancel()


class DaskRunner:
    """Tasks on a Dask ``distributed`` scheduler (``tcp://HOST:PORT``, or ``local`` for a LocalCluster)."""

    def __init__(self, address: str, jobs: int):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise InputError("--scheduler needs Dask: pip install 'rreo[dask]' (dask[distributed])") from None
        self.cluster = None
        if address == "local":
            self.cluster = LocalCluster(n_workers=max(int(jobs), 1), threads_per_worker=1, processes=True,
                                        host="127.0.0.1", dashboard_address=None)
            address = self.cluster
        try:
            self.client = Client(address, timeout=DASK_CONNECT_TIMEOUT_S)
        except (OSError, ValueError) as exc:  # unreachable (a TimeoutError is an OSError), or not an address
            if self.cluster is not None:
                self.cluster.close()
            raise InputError(f"cannot reach the Dask scheduler {address!r}: {exc}") from None
        self.futures, self.keys, self.drained = [], {}, []

    def run(self, tasks):
        from distributed import as_completed

        by_future = {}
        for key, fn, args in tasks:
            fut = self.client.submit(fn, *args, pure=False, retries=DASK_RETRIES)
            by_future[fut] = key
        self.futures, self.keys = list(by_future), by_future
        try:
            for fut in as_completed(self.futures):
                key = by_future[fut]
                self.futures.remove(fut)
                try:
                    out = ("ok", fut.result())
                except Exception as exc:  # KilledWorker after the retries, or the task raised
                    out = ("died" if type(exc).__name__ == "KilledWorker" else "raised",
                           _one_line(f"{type(exc).__name__}: {exc}"))
                yield key, out
        finally:
            self.cancel()

    def cancel(self):
        for fut in self.futures:  # answers that arrived before the cancel count
            if fut.status == "finished":
                with contextlib.suppress(Exception):
                    self.drained.append((self.keys[fut], ("ok", fut.result())))
        if self.futures:
            with contextlib.suppress(Exception):
                self.client.cancel(self.futures)
        self.futures = []

    def close(self):
        self.cancel()
        with contextlib.suppress(Exception):
            self.client.close()
        if self.cluster is not None:
            with contextlib.suppress(Exception):
                self.cluster.close()


# ------------------------------------------------------------------------------ progress
class BatchProgress:
    """``parts done/total, failures, ETA`` on one line of a terminal; nothing elsewhere."""

    def __init__(self, total: int, enabled: bool = True, stream=None, clock=time.monotonic):
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(enabled and isatty is not None and isatty())
        self.total, self.done, self.failed = total, 0, 0
        self.clock, self.t0, self.last, self.width = clock, clock(), -math.inf, 0

    def line(self) -> str:
        elapsed = self.clock() - self.t0
        eta = "--"
        if self.done:
            left = elapsed / self.done * (self.total - self.done)
            eta = f"{int(left // 60)}:{int(left % 60):02d}"
        return f"batch: {self.done}/{self.total} parts, {self.failed} failed, {elapsed:.0f} s, about {eta} left"

    def update(self, row=None, force=False):
        if row is not None:
            self.done += 1
            self.failed += row["status"] != "ok"
        now = self.clock()
        if self.enabled and (force or now - self.last >= PROGRESS_INTERVAL_S):
            text = self.line()
            self.width = max(self.width, len(text))
            self.stream.write("\r" + text.ljust(self.width))
            self.stream.flush()
            self.last = now

    def close(self):
        if self.enabled and self.width:
            self.stream.write("\r" + " " * self.width + "\r")
            self.stream.flush()


# --------------------------------------------------------------------------------- batch
def exit_status(rows, interrupted=False) -> int:
    """0 when every part is ok; else the worst part code: 3 (refused or error) over 2 (bad input).

    A part whose development failed for any other reason than its input (its process
    died, a bug) counts as 3: the part was not developed, look at its row.  130 when
    interrupted.
    """
    if interrupted:
        return 130
    codes = {r["exit_code"] for r in rows}
    if codes <= {0}:
        return 0
    return 3 if codes & {1, 3} else 2


def _failed_row(name, path, faces, status, message):
    return {"name": name, "input": path, "faces": faces, "status": status, "exit_code": STATUS_CODES[status],
            "message": _one_line(message), "time_s": 0.0}


def run_batch(inputs, outdir, *, flatten, options: dict, defaults: dict, jobs=None, scheduler=None,
              resume=False, quiet=False, stream=None):
    """Develop every part of ``inputs`` into OUTDIR; write summary.csv and summary.json.

    Parameters
    ----------
    inputs : list of str
        Files and folders.
    outdir : str
        Output folder (created).
    flatten : callable
        ``flatten(namespace)``: what ``rreo flatten`` runs on its parsed arguments.
    options, defaults : dict
        The flatten options of the batch, and their defaults.
    jobs : int, optional
        Parallel parts (default: the CPUs available to this process).
    scheduler : str, optional
        None (local processes), ``"local"`` (Dask LocalCluster) or ``"tcp://HOST:PORT"``.
    resume : bool
        Skip parts whose outputs are up to date (:func:`up_to_date`).

    Returns
    -------
    (int, list of dict)
        The exit status (:func:`exit_status`) and the summary rows in input order.
    """
    jobs = jobs or len(os.sched_getaffinity(0))
    os.makedirs(outdir, exist_ok=True)
    outdir = os.path.abspath(outdir)
    files = collect_inputs(inputs)
    if not files:
        raise InputError("no input files: give mesh or CAD files, or folders holding some")
    runner = DaskRunner(scheduler, jobs) if scheduler else LocalRunner(jobs, cad=any(map(is_cad, files)))
    progress = BatchProgress(len(files), enabled=not quiet, stream=stream)
    rows, interrupted, t0 = {}, False, time.perf_counter()
    order, byname = {}, {}
    try:
        # phase 1: the parts of each file (a CAD file may hold several bodies)
        parts = {}
        cad = [(i, p) for i, p in enumerate(files) if is_cad(p) and os.path.isfile(p)]
        for key, out in runner.run([(i, split_input, (p, options.get("faces"))) for i, p in cad]):
            if key is not None:
                parts[key] = out[1] if out[0] == "ok" else {"error": out[1]}
        todo = []
        for i, path in enumerate(files):
            split = parts.get(i) or {"parts": [(os.path.splitext(os.path.basename(path))[0], None)]}
            if "parts" not in split:  # the file could not be split into bodies
                name = os.path.splitext(os.path.basename(path))[0]
                order.setdefault(name, len(order))
                (status, text), = split.items()
                rows[name] = _failed_row(name, path, None, status, text)
                continue
            for name, faces in split["parts"]:
                order.setdefault(name, len(order))
                todo.append(Part(name, path, faces))
        _check_names(todo)
        progress.total = len(todo) + len(rows)
        for r in rows.values():
            progress.update(r)
        tasks = []
        for part in todo:
            row = up_to_date(part, options, defaults, outdir) if resume else None
            if row is not None:
                rows[part.name] = row
                progress.update(row)
            else:
                tasks.append((part.name, develop_part, (flatten, options, defaults, part, outdir)))
        byname.update((p.name, p) for p in todo)
        for name, out in runner.run(tasks):
            if name is None:
                progress.update()
                continue
            p = byname[name]
            if out[0] == "ok":
                rows[name] = out[1]
            else:
                rows[name] = _failed_row(name, p.input, p.faces, "error", out[1])
                for path in part_paths(outdir, name):  # a half-made part leaves nothing behind
                    with contextlib.suppress(OSError):
                        os.unlink(path)
            progress.update(rows[name])
    except KeyboardInterrupt:
        interrupted = True
    finally:
        runner.close()
        progress.close()
    for name, out in runner.drained:  # parts that had finished when the batch was interrupted
        if out[0] == "ok" and name in byname:
            rows[name] = out[1]
    if interrupted:
        for name in order:
            if name not in rows:
                p = byname.get(name, Part(name, ""))
                rows[name] = _failed_row(name, p.input, p.faces, "cancelled", "not run: the batch was interrupted")
    # a worker killed while writing (a retried Dask task, a cancelled or crashed local part)
    # leaves its temporaries; every local writer of this batch has ended
    remove_temporaries(outdir)
    table = sorted(rows.values(), key=lambda r: order.get(r["name"], len(order)))
    code = exit_status(table, interrupted)
    write_summary(outdir, table, code, time.perf_counter() - t0, scheduler or f"local:{jobs}")
    return code, table


def remove_temporaries(outdir):
    """Delete the temporary files that killed part processes left in ``outdir``
    (:func:`rreo_core.formats.atomic.is_temporary`: every writer stages through it)."""
    from .formats.atomic import is_temporary

    for entry in os.listdir(outdir):  # one per file of OUTDIR
        if is_temporary(entry):
            with contextlib.suppress(OSError):
                os.unlink(os.path.join(outdir, entry))


def _check_names(parts):
    seen = {}
    for p in parts:
        if p.name.lower() == "summary":
            raise InputError(f"{p.input}: a part named 'summary' would overwrite the batch summary: rename the file")
        if p.name in seen:
            raise InputError(f"{seen[p.name]} and {p.input} both give the blank {p.name!r}: rename one of them")
        seen[p.name] = p.input


def _fmt(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def write_summary(outdir, rows, code, elapsed, where):
    """summary.csv (SUMMARY_COLUMNS, one row per part) and summary.json, each written atomically."""
    from .formats.atomic import write_text_atomic

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SUMMARY_COLUMNS)
    for r in rows:  # one per part
        w.writerow([_fmt(r.get(c)) for c in SUMMARY_COLUMNS])
    write_text_atomic(os.path.join(outdir, "summary.csv"), buf.getvalue())
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUS_CODES}
    doc = {"exit_code": code, "parts": len(rows), "counts": counts, "time_s": elapsed, "runner": where,
           "rows": [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()}
                    for r in rows]}
    write_text_atomic(os.path.join(outdir, "summary.json"), json.dumps(doc, indent=2, allow_nan=False) + "\n")


def summary_line(rows, code) -> str:
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUS_CODES}
    done = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
    resumed = sum(bool(r.get("resumed")) for r in rows)
    head = "batch interrupted" if code == 130 else "batch"
    return f"{head}: {len(rows)} part(s): {done}" + (f" ({resumed} up to date, skipped)" if resumed else "")


__all__ = ["Part", "run_batch", "collect_inputs", "cad_bodies", "split_input", "develop_part", "up_to_date",
           "exit_status", "write_summary", "SUMMARY_COLUMNS", "STATUS_CODES"]
