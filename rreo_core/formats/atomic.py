"""The file-system policy of every reader and writer: what may be read, and how outputs land.

Inputs are regular files of bounded size (a device, a FIFO or a sparse giant behind a mesh name
would otherwise be read until the machine runs out of memory, or block forever).

Outputs are staged: each is written to a short-named temporary file beside its real target, and
:meth:`Staging.commit` moves all of them onto their targets at once, so an interrupted or failed
run leaves every earlier file untouched and no partial file.  A target that already exists and is
not a regular file is never replaced by one: a character device or a FIFO (``/dev/null``,
``/dev/stdout``, a pipe) is written in place at commit time, ``-`` means standard output, and
anything else (a folder, a socket, a block device) is refused.  Outputs are compared by identity
(same inode, or the same real path for files still to be made), so two names of one file through
a link are caught before anything runs.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import stat
import sys
import tempfile
import threading

from ..errors import InputError, OutputError

#: Environment variable that sets the largest input file read, in MB.
MAX_INPUT_ENV = "RREO_MAX_INPUT_MB"
#: Default largest input file (MB): a 1e6-element Nastran deck in large fields is about 120 MB,
#: so this leaves room for 10x that while refusing what could not be meshed in memory anyway.
DEFAULT_MAX_INPUT_MB = 4096
#: Extensions longer than this are not repeated in a temporary file's name (writers that pick a
#: format from the name only know short ones; a long one could push the name over NAME_MAX).
MAX_TEMP_EXTENSION = 16
#: Start and mark of every temporary file's name (``.rreo-XXXXXXXX.part.dxf``): short, so any
#: legal target name can be staged, and recognisable, so that a killed writer's leftovers can be
#: found (:func:`is_temporary`).
TEMP_PREFIX = ".rreo-"
TEMP_MARK = ".part"


def is_temporary(name) -> bool:
    """True for the name of a temporary file of :class:`Staging` (what a killed writer leaves)."""
    return os.path.basename(os.fspath(name)).startswith(TEMP_PREFIX) and TEMP_MARK in os.fspath(name)
#: Signals held off while the staged files are moved onto their targets (a few renames), so that
#: a run ends with all of its outputs new or all old.
COMMIT_SIGNALS = tuple(getattr(signal, s) for s in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, s))

STDOUT = "-"


#: Paths longer than this are shown shortened (start ... end) in messages.
SHOWN_PATH_CHARS = 160


def shown(path) -> str:
    """``path`` quoted for a message, its middle left out when it is longer than SHOWN_PATH_CHARS."""
    path = os.fspath(path)
    if len(path) <= SHOWN_PATH_CHARS:
        return repr(path)
    half = SHOWN_PATH_CHARS // 2
    return repr(f"{path[:half]}...{path[-half:]}") + f" ({len(path)} characters)"


def os_reason(path, exc: OSError) -> str:
    """The OS's reason for refusing ``path``, with the limits when the name is too long."""
    import errno

    why = exc.strerror or str(exc)
    if exc.errno == errno.ENAMETOOLONG:
        try:
            name_max = os.pathconf(os.path.dirname(os.path.abspath(path)) or "/", "PC_NAME_MAX")
        except (OSError, ValueError):
            name_max = 255
        longest = max((len(os.fsencode(x)) for x in os.fspath(path).split(os.sep)), default=0)
        why += (f" (the path has {len(os.fsencode(path))} bytes, its longest name {longest}; this system allows "
                f"{os.pathconf('/', 'PC_PATH_MAX') if hasattr(os, 'pathconf') else 4096} for a path and {name_max} "
                "for one name)")
    return why


def max_input_bytes() -> int:
    """The input size limit: ``RREO_MAX_INPUT_MB`` (MB) or :data:`DEFAULT_MAX_INPUT_MB`."""
    raw = os.environ.get(MAX_INPUT_ENV, "").strip()
    try:
        mb = float(raw) if raw else float(DEFAULT_MAX_INPUT_MB)
    except ValueError:
        raise InputError(f"{MAX_INPUT_ENV}={raw!r} is not a number of MB") from None
    return int(round(mb * 1024 * 1024))


def check_input_file(path) -> int:
    """Raise :class:`InputError` unless ``path`` is a regular file within the size limit.

    Returns its size in bytes.  Called before a file is opened, so a device, a FIFO with no
    writer or a 40 GB file is refused at once with the setting to change.
    """
    path = os.fspath(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputError(f"input file {path!r} does not exist") from None
    except OSError as exc:
        raise InputError(f"input {shown(path)} cannot be read: {os_reason(path, exc)}") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"input {path!r} is a folder, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"input {path!r} is not a regular file ({_kind(st.st_mode)}): save the data to a file first")
    limit = max_input_bytes()
    if st.st_size > limit:
        raise InputError(
            f"input {path!r} is {st.st_size / 2**20:.3g} MB, over the {limit / 2**20:.3g} MB limit: "
            f"set {MAX_INPUT_ENV} to read larger files"
        )
    return int(st.st_size)


def _kind(mode) -> str:
    for test, name in ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"), (stat.S_ISDIR, "a folder")):
        if test(mode):
            return name
    return "not a regular file"


def output_kind(path) -> str:
    """How ``path`` is written: ``"file"`` (replaced atomically), ``"stream"`` (written in place:
    a character device or FIFO), or ``"stdout"``; raises :class:`OutputError` for anything else."""
    path = os.fspath(path)
    if path == STDOUT:
        return "stdout"
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "file"
    except OSError as exc:
        raise OutputError(f"output {shown(path)} cannot be checked: {os_reason(path, exc)}") from None
    if stat.S_ISREG(st.st_mode):
        return "file"
    if stat.S_ISCHR(st.st_mode) or stat.S_ISFIFO(st.st_mode):
        return "stream"
    if stat.S_ISDIR(st.st_mode):
        raise OutputError(f"output {path!r} is a folder: give a file name")
    raise OutputError(f"output {path!r} is {_kind(st.st_mode)}: refusing to write over it")


def _identity(path) -> set:
    """Keys two names of one file share: its inode if it exists, its real path, its normalised path
    (``sub/../x`` is ``x`` even when ``sub`` does not exist)."""
    if path == STDOUT:
        return {("stdout",)}
    keys = {("path", os.path.realpath(path)), ("path", os.path.normpath(os.path.abspath(path)))}
    try:
        st = os.stat(path)
        keys.add(("inode", st.st_dev, st.st_ino))
    except OSError:
        pass
    return keys


def check_output_path(path, inputs=()):
    """Raise :class:`OutputError` if ``path`` cannot be written or is one of the ``inputs``.

    Parameters
    ----------
    path : str or os.PathLike
        The output file (``-`` for standard output).
    inputs : iterable of paths
        Files that must never be overwritten (compared by inode and real path).
    """
    path = os.fspath(path)
    kind = output_kind(path)
    if kind == "file":
        folder = os.path.dirname(os.path.realpath(path))
        if not os.path.isdir(folder):
            raise OutputError(f"output folder {os.path.dirname(os.path.abspath(path))!r} does not exist: "
                              "create it or choose another path")
    if kind == "stdout":
        return
    me = _identity(path)
    for inp in inputs:
        if _identity(os.fspath(inp)) & me:
            raise OutputError(f"output {path!r} is the input file: refusing to overwrite it")


def check_outputs(paths, inputs=()):
    """Check every output (:func:`check_output_path`) and that no two of them are one file.

    Character devices may repeat (``--json /dev/null --report /dev/null``): writing one twice loses
    nothing.
    """
    seen = []
    for p in paths:
        p = os.fspath(p)
        check_output_path(p, inputs)
        ident = _identity(p)
        for q, other in seen:
            if ident & other and output_kind(p) != "stream":
                raise OutputError(f"outputs {q!r} and {p!r} are the same file: give each output its own path")
        seen.append((p, ident))


class Staging:
    """All-or-nothing output files.

    :meth:`path` gives a hidden temporary file beside each target's real path (with the target's
    extension, so writers that pick the format from the name still work); :meth:`commit` moves
    all of them onto their targets; :meth:`discard` deletes them.  Used as a context manager, an
    exception discards everything.

    Parameters
    ----------
    hold_signals : bool
        Ignore SIGINT, SIGTERM and SIGHUP during :meth:`commit` (restored after), so that an
        interrupted run ends with all of its outputs new or all old.  For the command line, which
        owns its process; a library caller (FreeCAD's GUI) keeps its own handlers.

    Examples
    --------
    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> with Staging() as st:
    ...     _ = open(st.path(os.path.join(d, "a.txt")), "w").write("hello")
    ...     st.commit()
    >>> open(os.path.join(d, "a.txt")).read(), sorted(os.listdir(d))
    ('hello', ['a.txt'])
    """

    def __init__(self, hold_signals: bool = False):
        self.items = []
        self.hold_signals = hold_signals

    def path(self, target) -> str:
        """A temporary file to write ``target``'s content to."""
        target = os.fspath(target)
        kind = output_kind(target)
        real = os.path.realpath(target) if kind == "file" else target
        # streams stage in the temporary folder: /dev has no room for them
        folder = os.path.dirname(real) if kind == "file" else None
        ext = os.path.splitext(os.path.basename(target))[1]
        suffix = TEMP_MARK + (ext if len(ext) <= MAX_TEMP_EXTENSION else "")
        try:
            fd, tmp = tempfile.mkstemp(prefix=TEMP_PREFIX, suffix=suffix, dir=folder)
        except OSError as exc:
            raise OutputError(f"cannot write {target!r}: {exc.strerror or exc}") from None
        os.close(fd)
        self.items.append((tmp, target, real, kind))
        return tmp

    def commit(self):
        """Move every staged file onto its target."""
        umask = os.umask(0)
        os.umask(umask)
        held = []
        if self.hold_signals and threading.current_thread() is threading.main_thread():
            held = [(s, signal.signal(s, signal.SIG_IGN)) for s in COMMIT_SIGNALS]
        try:
            for tmp, target, real, kind in self.items:  # one per output file
                try:
                    if kind == "file":
                        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files: give plain open()'s mode
                        os.replace(tmp, real)
                    else:
                        _copy_into(tmp, target, kind)
                        os.unlink(tmp)
                except OSError as exc:
                    raise OutputError(f"cannot write {target!r}: {exc.strerror or exc}") from None
            self.items = []
        finally:
            for s, old in held:
                signal.signal(s, old)

    def discard(self):
        """Delete the staged files that were not committed."""
        for tmp, *_ in self.items:  # one per output file
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        self.items = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.discard()
        return False


def _copy_into(tmp, target, kind):
    with open(tmp, "rb") as src:
        if kind == "stdout":
            sys.stdout.flush()
            shutil.copyfileobj(src, sys.stdout.buffer)
            sys.stdout.buffer.flush()
        else:
            with open(target, "wb") as dst:
                shutil.copyfileobj(src, dst)


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path; on success move it onto ``path`` (see :class:`Staging`).

    Examples
    --------
    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> with atomic_path(os.path.join(d, "a.txt")) as tmp:
    ...     _ = open(tmp, "w").write("hello")
    >>> open(os.path.join(d, "a.txt")).read()
    'hello'
    """
    with Staging() as st:
        yield st.path(path)
        st.commit()


def write_bytes_atomic(path, data: bytes):
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)


def write_text_atomic(path, text: str):
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    write_bytes_atomic(path, text.encode("utf-8"))
