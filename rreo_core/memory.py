"""Will it fit?  Memory estimates of meshing and solving, checked before either starts.

An input that does not fit must be refused with a sentence naming the setting to change, not
end in the kernel's OOM killer after many minutes or in SuperLU's "malloc fails ... gstrf was
called with invalid arguments".  :func:`check_memory` compares an estimate (bytes per element,
measured with benchmarks/meshing.py and recorded in benchmarks/RESULTS.md) with the memory this
process can still get (``MemAvailable`` of /proc/meminfo, a cgroup's limit or ``RLIMIT_AS`` when lower, or
``os.sysconf`` physical pages); :func:`memory_guard` turns any allocation failure of a solver
into the same typed error.
"""

from __future__ import annotations

import contextlib
import os

from .errors import MemoryLimitError

#: Peak bytes per element of developing a triangle mesh (flatten, certificate, outline), by
#: sparse backend.  Measured on square saddles of 2e4, 1e5 and 2e5 triangles: SuperLU 2.3, 2.7,
#: 2.85 kB, CHOLMOD 2.0, 1.9, 1.9 kB (benchmarks/RESULTS.md); a fuselage skin of 1.25e6 OCC
#: triangles peaked at 11.7 kB per triangle meshing and solving with SuperLU (issue 24).  About
#: twice the measurements, for long, badly ordered strips.
SOLVE_BYTES_PER_ELEMENT = {"superlu": 6000, "cholmod": 4000}
#: Peak bytes per triangle of OCC's BRepMesh plus the welded arrays: 2.7 kB at 3e4 triangles of
#: the Machina flange's Face1, with a margin of 1.5.
MESH_BYTES_PER_ELEMENT = 4000
#: Fraction of the available memory an estimate may use (the rest for the host and the error
#: of the estimate).
USABLE_FRACTION = 0.8
#: The advice every memory message ends with.
ADVICE = "use --linear-deflection or --size (a coarser tessellation) or select fewer faces"


def available_bytes() -> int | None:
    """Bytes this process can still allocate: ``MemAvailable`` (Linux), lowered to the room left
    under a cgroup v2 limit and under ``RLIMIT_AS``, else free physical pages; None when unknown."""
    avail = None
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:  # a few dozen lines
                if line.startswith("MemAvailable:"):
                    avail = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        avail = None
    if avail is None:
        try:
            avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            avail = None
    for room in (_cgroup_room(), _address_space_room()):  # the tighter of the limits that are set
        if room is not None:
            avail = room if avail is None else min(avail, room)
    return avail


def _address_space_room():
    """Bytes of address space left under this process's ``RLIMIT_AS`` (``ulimit -v``), None
    without a limit: past it every allocation fails, and some (OpenBLAS's buffers inside a
    sparse Cholesky) end the process instead of raising."""
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft == resource.RLIM_INFINITY:
            return None
        with open("/proc/self/statm") as fh:
            size = int(fh.read().split()[0]) * resource.getpagesize()
        return max(int(soft) - size, 0)
    except (ImportError, OSError, ValueError, IndexError):
        return None


def _cgroup_room():
    """Bytes left under this process's cgroup v2 memory limit, None without a limit."""
    try:
        with open("/proc/self/cgroup") as fh:
            rel = next((ln.split(":", 2)[2].strip() for ln in fh if ln.startswith("0::")), None)
        if rel is None:
            return None
        base = os.path.join("/sys/fs/cgroup", rel.lstrip("/"))
        with open(os.path.join(base, "memory.max")) as fh:
            limit = fh.read().strip()
        if limit == "max":
            return None
        with open(os.path.join(base, "memory.current")) as fh:
            used = int(fh.read().strip())
        return max(int(limit) - used, 0)
    except (OSError, ValueError, StopIteration):
        return None


def solve_bytes(n_elements: int, backend: str = "superlu") -> int:
    """Estimated peak bytes of developing ``n_elements`` elements."""
    return int(n_elements) * SOLVE_BYTES_PER_ELEMENT.get(backend, max(SOLVE_BYTES_PER_ELEMENT.values()))


def mesh_bytes(n_elements: float) -> int:
    """Estimated peak bytes of tessellating ``n_elements`` triangles."""
    return int(n_elements * MESH_BYTES_PER_ELEMENT)


def _gb(b) -> str:
    return f"{b / 1e9:.3g} GB"


def check_memory(n_elements: float, need: int, what: str, *, available=None, advice: str = ADVICE):
    """Refuse, before it starts, work that would need more memory than the machine has.

    Parameters
    ----------
    n_elements : float
        Elements of the (predicted) mesh, named in the message.
    need : int
        Estimated peak bytes (:func:`solve_bytes`, :func:`mesh_bytes`).
    what : str
        "meshing" or "flattening".
    available : int, optional
        Bytes available (default :func:`available_bytes`; unknown: no check).
    advice : str
        The setting to change.

    Raises
    ------
    MemoryLimitError
        ``need`` exceeds :data:`USABLE_FRACTION` of the available memory.

    >>> check_memory(1e6, 9_000_000_000, "flattening", available=4_000_000_000)
    Traceback (most recent call last):
    ...
    rreo_core.errors.MemoryLimitError: not enough memory for 1000000 elements: flattening needs about 9 GB, 4 GB are available; use --linear-deflection or --size (a coarser tessellation) or select fewer faces
    """
    avail = available_bytes() if available is None else int(available)
    if avail is None or need <= USABLE_FRACTION * avail:
        return
    raise MemoryLimitError(f"not enough memory for {int(n_elements)} elements: {what} needs about {_gb(need)}, "
                           f"{_gb(avail)} are available; {advice}")


def _is_allocation_failure(exc: BaseException) -> bool:
    """MemoryError, CHOLMOD's out-of-memory error, SuperLU's failed malloc (a SystemError)."""
    if isinstance(exc, MemoryError):
        return True
    name = type(exc).__name__.lower()
    text = str(exc).lower()
    if "outofmemory" in name or "out of memory" in text:
        return True
    return isinstance(exc, SystemError) and ("malloc" in text or "gstrf" in text or "memory" in text)


@contextlib.contextmanager
def memory_guard(n_elements: int, advice: str = ADVICE):
    """Turn an allocation failure inside the block into :class:`MemoryLimitError` (exit 2)."""
    try:
        yield
    except MemoryLimitError:
        raise
    except Exception as exc:  # only allocation failures are translated, the rest re-raised
        if not _is_allocation_failure(exc):
            raise
        raise MemoryLimitError(f"not enough memory for {int(n_elements)} elements: {advice}") from exc


def check_memory_of_parts(part_elements, available=None):
    """:func:`check_memory` of flattening parts one after the other (the largest decides)."""
    from .numerics.linalg import backend_name

    n = max(part_elements, default=0)
    check_memory(n, solve_bytes(n, backend_name()), "flattening", available=available)
