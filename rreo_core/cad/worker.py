"""Run a CAD mesher in a forked worker process, so that Ctrl-C or a cancel acts at once.

OpenCASCADE's BRepMesh and gmsh offer no interrupt that Python can reach while they run (OCP has
no constructible ``Message_ProgressIndicator``; gmsh checks its own flag only between stages), so
the caller's process waits on a pipe in steps of :data:`WORKER_POLL_S` and kills the worker when
the user stops: Ctrl-C (``KeyboardInterrupt``), SIGTERM, or a cancel from ``on_wait``.
"""

from __future__ import annotations

import time

from ..errors import CadError, Cancelled, MemoryLimitError

#: How often (s) the caller's process looks at a meshing worker: Ctrl-C and a cancel callback act
#: within this time.
WORKER_POLL_S = 0.1


def run_in_worker(fn, *args, on_wait=None, what="meshing", worker_kwargs=None, **kwargs):
    """``fn(*args, **kwargs)`` in a forked worker; its result, or its exception raised here.

    Parameters
    ----------
    fn : callable
        Its arguments are inherited by the fork (OCC shapes need no pickling); its result and
        exceptions go back through a pipe (pickled).
    on_wait : callable, optional
        ``on_wait(elapsed_s) -> bool`` called at every poll (progress); True cancels.
    what : str
        What the worker does, for the messages ("meshing at 0.01 mm").
    worker_kwargs : dict, optional
        Keyword arguments only the worker passes (``parallel=False`` for OCC: a forked process
        has only the forking thread).

    Raises
    ------
    Cancelled
        ``on_wait`` returned True.
    MemoryLimitError
        The worker was killed by a signal (the kernel's OOM killer) before it answered.
    CadError
        The worker stopped without an answer; or ``fn``'s own errors, passed on.
    """
    import multiprocessing

    if multiprocessing.current_process().daemon:
        # a batch's worker may not have children; its own parent stops it at once
        return fn(*args, **kwargs)
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)

    def work():  # in the worker: the arguments are the parent's, inherited by fork
        try:
            out = ("ok", fn(*args, **kwargs, **(worker_kwargs or {})))
        except BaseException as exc:  # every failure goes back to the caller, typed
            out = ("error", exc)
        send.send(out)

    proc = ctx.Process(target=work, daemon=True)
    t0 = time.monotonic()
    proc.start()
    send.close()
    try:
        while not recv.poll(WORKER_POLL_S):
            if not proc.is_alive() and not recv.poll(0):
                break
            if on_wait is not None and on_wait(time.monotonic() - t0):
                raise Cancelled("meshing was cancelled")
        try:
            status, value = recv.recv()
        except EOFError:
            proc.join()
            if proc.exitcode is not None and proc.exitcode < 0:
                raise MemoryLimitError(
                    f"not enough memory for {what}: the mesher was killed (signal {-proc.exitcode}); "
                    "use --linear-deflection or --size (a coarser tessellation)"
                ) from None
            raise CadError(f"the mesher stopped without an answer ({what}, exit status {proc.exitcode})") from None
    finally:
        recv.close()
        if proc.is_alive():
            proc.kill()
        proc.join()
    if status == "error":
        raise value
    return value
