"""Atomic file output: write to a temporary file beside the target, then rename.

A failed or interrupted write leaves any previous file untouched and no partial file.
"""

from __future__ import annotations

import contextlib
import os
import tempfile

from ..errors import OutputError


def check_output_path(path, inputs=()):
    """Raise :class:`OutputError` if ``path`` cannot be written or would overwrite an input.

    Parameters
    ----------
    path : str or os.PathLike
        The output file.
    inputs : iterable of paths
        Files that must never be overwritten.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise OutputError(f"output folder {folder!r} does not exist: create it or choose another path")
    if os.path.isdir(path):
        raise OutputError(f"output {path!r} is a folder: give a file name")
    for inp in inputs:
        try:
            same = os.path.exists(path) and os.path.samefile(path, inp)
        except OSError:
            same = False
        if same or os.path.abspath(path) == os.path.abspath(os.fspath(inp)):
            raise OutputError(f"output {path!r} is the input file: refusing to overwrite it")


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path in the target's folder; rename it onto ``path`` on success.

    Examples
    --------
    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> with atomic_path(os.path.join(d, "a.txt")) as tmp:
    ...     _ = open(tmp, "w").write("hello")
    >>> open(os.path.join(d, "a.txt")).read()
    'hello'
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    base = os.path.basename(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{base}.", suffix=".part", dir=folder)
    os.close(fd)
    try:
        yield tmp
        # mkstemp creates 0600 files; give the output the permissions a plain open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_bytes_atomic(path, data: bytes):
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)


def write_text_atomic(path, text: str):
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    write_bytes_atomic(path, text.encode("utf-8"))
