"""The RR/EO iteration: local rigid registration + global linear-elastic stitching.

One iteration (paper Algorithm 1, eq. 1-11), for all elements of both blocks at once:

1. register every rest shape E' onto its current flat element E_t (``local.register``),
   giving E'' and the per-node displacements ``q^e = E'' - E_t``;
2. element forces ``F^e = k^e q^e`` with the plane-stress stiffness ``k^e`` of the CURRENT
   flat element (CST / Q4), assembled into ``F_in`` (eq. 7);
3. solve ``K q = theta F_in`` (eq. 11) with the three rigid-body modes removed exactly
   (three DOFs pinned, then the rigid part of ``q`` projected out: no penalty);
4. ``P <- P + q``; stop when the step is small relative to the part size.

Modes
-----
``mode="paper"`` re-assembles and re-factorises ``K`` from the current elements every
iteration, as the paper does.  ``mode="fast"`` computes the forces with the same current
``k^e`` (so its fixed point ``F_in = 0`` is exactly the paper's) but re-uses the factorised
``K`` of an earlier iterate as long as the iteration keeps contracting; it re-factorises
when the step stops shrinking fast enough and before accepting convergence if the factor
is stale.  ALGORITHM.md notes that a K fixed once at the start converges to a different
point (area -0.16 %); the fast mode does not do that: only the linear solve is approximate.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import logging
import os
import time

import numpy as np
import scipy.sparse as sp

from . import fem, initial, kernels, local, metrics
from .numerics import linalg, ordering
from .mesh import SurfaceMesh
from .options import DEFAULTS, FlattenOptions
from .numerics.heap import heap_reuse

log = logging.getLogger(__name__)

#: An element whose current flat area is below this fraction of its rest area (or is
#: inverted) gets the rotated rest-shape stiffness ``R k(E') R^T`` instead of ``k(E_t)``
#: (zero-area elements of the convex-boundary start would make K singular).
DEGENERATE_AREA_FRACTION = 0.05
#: fast mode: re-factorise K when the step ratio (this step / previous step) exceeds this.
REFACTOR_RATIO = 0.6
#: fast mode: re-factorise at least every this many iterations.
REFACTOR_EVERY = 25
#: Stop as diverged when the step grew this many iterations in a row...
DIVERGE_PATIENCE = 8
#: ... or when it exceeds this multiple of the smallest step so far (and one edge length).
DIVERGE_GROWTH = 100.0
#: fast mode: Anderson acceleration memory (0 disables it).  The accelerated iterate is a
#: combination of earlier RR/EO steps; convergence is still judged on the plain RR/EO
#: step at the current positions, so the fixed point is unchanged.
ANDERSON_MEMORY = 5
#: fast mode: Anderson acceleration starts once the step is below this many mean edge lengths
#: (extrapolating the first, large rotations hurts).  Measured (this session's compare set):
#: 1.0 instead of 0.05 saves one of 9 iterations on the 1e5 caps and saddles and takes the
#: recliner bracket from 24 iterations / 15 factorisations to 15 / 2, same blanks; always-on
#: (no threshold) added flips to a diverging cylinder run.
ANDERSON_START = 1.0
#: ... or below this fraction of the part size (sqrt of its area), whichever is larger: on a
#: fine mesh one edge length is a tiny deformation (1e6 triangles: Anderson from the first
#: step, 8 iterations instead of 9; coarse meshes are unchanged).
ANDERSON_START_SIZE = 0.01
#: fast mode: a step that grows by more than this factor sends the iteration back to its
#: best iterate with a fresh K from the current elements; growing again right after a
#: fresh K switches to the paper's policy for the rest of the run.
FAST_GROWTH = 1.2
#: fast mode: below this Poisson's ratio K is factorised on the registered rest shapes E''
#: (the shape the elements converge to: one factorisation usually suffices); at higher nu
#: on the current elements, as the paper (measured: the registered K makes the first
#: steps overshoot at nu = 0.9 from a projection start).
FAST_REGISTERED_MAX_NU = 0.5
#: Stop as stalled when the step has not halved for this many iterations (a converging
#: run shrinks it by 0.3-0.7 per iteration; strongly non-developable input wanders).
STALL_WINDOW = 40
#: From this many vertices on (with CHOLMOD), K is assembled in the nested-dissection order
#: of the flat positions (``rreo_core.numerics.ordering``) and factorised in that order instead of
#: CHOLMOD's AMD: on the 1e6-triangle cap 108 M nonzeros in L instead of 137 M; measured faster
#: from 1e4 elements (5k vertices) up.
ND_MIN_VERTICES = 2_000
#: The local step runs in one thread per core (at most MAX_THREADS, RREO_THREADS in the
#: environment overrides) when every thread gets at least this many elements of a block.
THREAD_MIN_ELEMENTS = 20_000
MAX_THREADS = 8
#: From this many vertices on (with CHOLMOD) the element stiffness blocks are carved out of
#: a buffer as large as the expected factor, which the factor then reuses (``_stiffness_region``).
REGION_MIN_VERTICES = 100_000
#: ... whose size is this many entries per ``N log2 N`` (N unknowns).  CHOLMOD's supernodal
#: factor (with the zeros of its relaxed supernodes) needed more than 6 and at most 7 on the
#: 1e6-element mixed cap, at most 7 on the other 1e6 meshes of ``benchmarks/scale.py``.  A
#: factor that does not fit is allocated elsewhere, as without the buffer; the part of the
#: buffer it does not use is never touched, but later allocations may land there (fresh
#: memory), so the estimate is not made larger than needed (8: 100 MB more fresh memory
#: in the iterations at 1e6 mixed).
FACTOR_ENTRIES_PER_NLOGN = 7.0
#: Relative cost of a quad in the local step, per element, for balancing the threads (measured
#: on one thread at 1e5 mixed elements: 0.52 us per Q4, 0.21 us per triangle).
QUAD_COST = 2.5
#: Elements per chunk of the local step (cache blocking: a (4, 16384) float64 temporary is 512 kB).
LOCAL_CHUNK = 16_384
#: ... for ranges of at least this many elements (measured at 1e5 elements: no gain from
#: chunks, and a loss with two threads, whose small numpy calls then contend for the GIL).
LOCAL_CHUNK_MIN_RANGE = 8 * LOCAL_CHUNK
#: Gap between separate patches laid side by side, relative to the larger patch size.
PATCH_GAP_REL = 0.05

@dataclasses.dataclass(eq=False)
class FlatResult:
    """Result of :func:`flatten`.

    Attributes
    ----------
    uv : (n, 2) float
        Flat positions in the input's vertex order (NaN for vertices no element uses).
    iterations : int
    converged : bool
    stop_reason : str
        ``"converged"``, ``"max_iter"``, ``"cancelled"``, ``"diverged"``, ``"stalled"`` or
        ``"single_element"``.
    metrics : dict
        See :func:`rreo_core.metrics.distortion`, plus ``self_intersection`` when computed.
    area_strain, major_strain, minor_strain : (m,) float
        Per element (triangles first, then quads).
    history : list of float
        Relative step size of every iteration.
    time_s : float
    warnings : list of str
    options : dict
        The solver options used (after resolving ``"auto"``).
    timings : dict
        Seconds spent in ``initial``, ``assembly``, ``factorization``, ``solve``, ``local``.
    """

    uv: np.ndarray
    iterations: int
    converged: bool
    stop_reason: str
    metrics: dict
    area_strain: np.ndarray
    major_strain: np.ndarray
    minor_strain: np.ndarray
    history: list
    time_s: float
    warnings: list
    options: dict
    timings: dict
    factorizations: int = 0


def flatten(
    mesh: SurfaceMesh,
    *,
    theta: float = DEFAULTS.theta,
    nu: float = DEFAULTS.nu,
    tol: float = DEFAULTS.tol,
    max_iter: int = DEFAULTS.max_iter,
    init: str = DEFAULTS.init,
    mode: str = DEFAULTS.mode,
    progress=None,
) -> FlatResult:
    """Flatten a surface mesh by RR/EO.

    Parameters
    ----------
    mesh : SurfaceMesh
        Manifold, consistently oriented, with a boundary.  Several disconnected patches
        are flattened separately and laid side by side.
    theta : float
        Weight of the nodal load in eq. (10)-(11), a damping of the step (paper: 0.6-0.8).
    nu : float
        Poisson's ratio, ``0 <= nu < 1``: the dial between angle preservation (0, equal to
        ARAP) and area preservation (towards 1).  0.3 is sheet steel.
    tol : float
        Stop when the RMS nodal step divided by the part size (square root of its area) is below ``tol``
        (scale-free: the same part in metres or millimetres takes the same steps).
    max_iter : int
        Iteration cap.
    init : {"auto", "lscm", "floater", "projection"}
        Initial map: LSCM (free boundary), the paper's Floater map with the automatic
        convex boundary, or the projection onto the average normal's plane (height fields).
        ``"auto"`` uses LSCM and falls back to Floater if LSCM folds.
    mode : {"fast", "paper"}
        ``"paper"`` re-factorises K from the current elements every iteration; ``"fast"``
        reaches the same fixed point with fewer factorisations (see module docstring).
    progress : callable, optional
        ``progress(iteration, step) -> bool``, called after every iteration; returning
        True stops the run (``stop_reason == "cancelled"``).

    Returns
    -------
    FlatResult

    Raises
    ------
    MeshError
        Non-manifold, inconsistently oriented or closed surfaces (typed subclasses).

    Examples
    --------
    >>> import numpy as np
    >>> x, y = np.meshgrid(np.linspace(0, 1, 4), np.linspace(0, 1, 3))
    >>> ang = x.ravel() * 1.0
    >>> V = np.stack([np.sin(ang), y.ravel(), np.cos(ang)], axis=1)   # a cylinder patch
    >>> ids = np.arange(12).reshape(3, 4)
    >>> Q = np.stack([ids[:-1, :-1], ids[:-1, 1:], ids[1:, 1:], ids[1:, :-1]], -1).reshape(-1, 4)
    >>> r = flatten(SurfaceMesh(V, quads=Q))
    >>> r.converged, round(r.metrics["area_2d"], 6)
    (True, 1.0)
    """
    t0 = time.perf_counter()
    opts = FlattenOptions(theta=theta, nu=nu, tol=tol, max_iter=max_iter, init=init, mode=mode).solver_kwargs()
    # large temporaries: reuse freed memory instead of faulting in new; numpy's BLAS on one
    # thread (the solver threads the local step itself)
    with heap_reuse(), linalg.serial_numpy_blas():
        mesh.check_topology()
        parts = mesh.split_components()
        if len(parts) == 1:
            res = _flatten_used(mesh, opts, progress)
        else:
            res = _flatten_patches(mesh, parts, opts, progress)
    res.time_s = time.perf_counter() - t0
    return res


def _flatten_patches(mesh, parts, opts, progress):
    """Flatten each connected patch and lay them out left to right with a gap."""
    n = mesh.n_vertices
    uv = np.full((n, 2), np.nan)
    results = [(_flatten_used(sub, opts, progress), ids) for sub, ids in parts]
    size = max(float((np.nanmax(r.uv, axis=0) - np.nanmin(r.uv, axis=0)).max()) for r, _ in results)
    x = 0.0
    for r, ids in results:  # one per patch
        lo = np.nanmin(r.uv, axis=0)
        hi = np.nanmax(r.uv, axis=0)
        uv[ids] = r.uv - lo + np.array([x, 0.0])
        x += hi[0] - lo[0] + PATCH_GAP_REL * size
    # per-element arrays in the original element order, in one go on the whole mesh
    rest = [local.rest_shapes(mesh.vertices, el) for _, el, _ in mesh.element_blocks()]
    strains = metrics.element_strains(mesh, uv, rest)
    met = metrics.distortion(mesh, uv)
    met["self_intersections"] = int(sum(r.metrics.get("self_intersections", 0) for r, _ in results))
    warnings = [f"the surface has {len(parts)} separate patches: flattened separately, laid side by side"]
    for r, _ in results:
        warnings += [w for w in r.warnings if w not in warnings]
    conv = all(r.converged for r, _ in results)
    reasons = sorted({r.stop_reason for r, _ in results})
    timings = {}
    for r, _ in results:
        for k, v in r.timings.items():
            timings[k] = timings.get(k, 0.0) + v
    return FlatResult(
        uv=uv,
        iterations=max(r.iterations for r, _ in results),
        converged=conv,
        stop_reason="converged" if conv else ",".join(s for s in reasons if s != "converged"),
        metrics=met,
        area_strain=strains[0],
        major_strain=strains[1],
        minor_strain=strains[2],
        history=results[0][0].history,
        time_s=0.0,
        warnings=warnings,
        options=results[0][0].options,
        timings=timings,
        factorizations=sum(r.factorizations for r, _ in results),
    )


def _flatten_used(mesh, opts, progress):
    """Flatten a connected mesh, ignoring (NaN) vertices no element uses."""
    used = mesh.used_vertices
    if used.all():
        return _flatten_connected(mesh, opts, progress)
    sub, ids = mesh.submesh()
    r = _flatten_connected(sub, opts, progress)
    uv = np.full((mesh.n_vertices, 2), np.nan)
    uv[ids] = r.uv
    r.uv = uv
    r.warnings.append(f"{int((~used).sum())} vertices are used by no element and were ignored")
    return r


class _Solver:
    """State of one RR/EO run on a connected mesh whose vertices are all used."""

    def __init__(self, mesh: SurfaceMesh, nu: float):
        self.mesh = mesh
        self.n = mesh.n_vertices
        self.D = fem.plane_stress(nu)
        self.blocks = []
        for name, el, _ in mesh.element_blocks():
            vx, vy = local.rest_shapes_soa(mesh.vertices, el)  # (k, m), centred
            self.blocks.append(
                dict(name=name, el=el, elT=np.ascontiguousarray(el.T), vx=vx, vy=vy,
                     a0=np.abs(kernels.signed_area(vx, vy)))
            )
        self.asm = None  # built at the first factorisation, in the order found from P then
        self.perm = self.inv = None  # node order of K: position -> vertex, vertex -> position
        self.timings = dict(initial=0.0, assembly=0.0, factorization=0.0, solve=0.0, local=0.0)
        self.n_guarded = 0
        self.n_threads = _n_threads() if mesh.n_elements >= 2 * THREAD_MIN_ELEMENTS else 1
        self.pool = None  # a thread pool while a large run lasts (_flatten_connected)

    def forces(self, P, with_stiffness=False, stiffness_on="current"):
        """Registration + element forces with the current stiffness (eq. 1-7).

        Elements whose current flat shape is degenerate or inverted use the stiffness
        of their registered rest shape E'' (= R k(E') R^T, ALGORITHM.md's guard).  On large
        meshes the elements are split into one contiguous range per core, computed in
        threads (numpy releases the GIL in its loops); the result does not depend on it.

        Returns
        -------
        ks : list of dict
            Element stiffness component blocks ``{(a, b): (k, k, m)}`` for K (only when ``with_stiffness``): on the
            current elements (``stiffness_on="current"``, the paper) or on the registered
            rest shapes E'' (``"registered"``: the fast mode's preconditioner, which is
            what the current elements tend to at convergence).
        F : (2n,) float
            Internal forces ``F_in``, interleaved.
        """
        t = time.perf_counter()
        Px = np.ascontiguousarray(P[:, 0])
        Py = np.ascontiguousarray(P[:, 1])
        Fx = np.zeros(self.n)
        Fy = np.zeros(self.n)
        ks = []
        pool = self.pool
        tasks, outs = [], []
        region = self._stiffness_region() if with_stiffness else None
        at = 0
        for b in self.blocks:
            kk, m = b["elT"].shape
            out = None
            if with_stiffness:
                out = {}
                for key in ((0, 0), (0, 1), (1, 1)):
                    out[key] = region[at : at + kk * kk * m].reshape(kk, kk, m)
                    at += kk * kk * m
                ks.append(out)
            fx = np.empty((kk, m))
            fy = np.empty((kk, m))
            outs.append((b, fx, fy))
            nranges = self.n_threads if m >= THREAD_MIN_ELEMENTS * self.n_threads else 1
            bounds = np.linspace(0, m, nranges + 1).astype(np.int64)
            cost = QUAD_COST if kk == 4 else 1.0
            tasks += [(cost * (hi - lo), (b, slice(int(lo), int(hi)), Px, Py, out, stiffness_on, fx, fy))
                      for lo, hi in zip(bounds[:-1], bounds[1:])]
        if len(tasks) == 1 or pool is None:
            guarded = sum(self._element_step(*a) for _, a in tasks)
        else:
            # all blocks' ranges in one batch, largest first: on a mixed mesh the quad block
            # runs beside the triangle block instead of after it
            tasks.sort(key=lambda t: -t[0])
            guarded = sum(pool.map(lambda a: self._element_step(*a), [a for _, a in tasks]))
        for b, fx, fy in outs:  # one per element block
            Fx += np.bincount(b["elT"].ravel(), weights=fx.ravel(), minlength=self.n)
            Fy += np.bincount(b["elT"].ravel(), weights=fy.ravel(), minlength=self.n)
        self.n_guarded = guarded
        F = np.empty(2 * self.n)
        F[0::2] = Fx
        F[1::2] = Fy
        self.timings["local"] += time.perf_counter() - t
        return ks, F

    def _stiffness_region(self):
        """One float64 buffer for all element stiffness blocks of a K.

        On large meshes with CHOLMOD it is made as large as the factor is expected to be:
        the blocks are freed once K is assembled, and the factor's one big allocation then
        reuses this block, whose first part the stiffness has already touched.  Memory never
        touched before costs about 2-3 ms per MB on this project's VM; the untouched rest of
        the block costs nothing.  numpy would advise huge pages for it; that is switched off
        for this block (huge-page faults on fresh memory were the slow case here).  Measured
        on the 1e6 mixed cap, fresh processes alternating: factorisation 5.0-5.5 -> 4.2-4.4 s.
        """
        blocks = sum(3 * b["elT"].shape[0] ** 2 * b["elT"].shape[1] for b in self.blocks)
        size = blocks
        if self.n >= REGION_MIN_VERTICES and linalg.backend_name() == "cholmod":
            dofs = 2.0 * self.n
            size = max(size, int(FACTOR_ENTRIES_PER_NLOGN * dofs * np.log2(dofs)))
        with linalg.no_numpy_hugepages():  # the factor's pages, 4 KiB as CHOLMOD's own
            try:
                return np.empty(size)
            except MemoryError:  # address space refused (strict overcommit): the blocks only
                return np.empty(blocks)

    def _element_step(self, b, sl, Px, Py, out, stiffness_on, fx, fy):
        """Forces of the elements ``sl`` of block ``b`` into ``fx``, ``fy`` (and their stiffness
        into ``out``); returns the number of guarded elements.

        Long ranges go in chunks of LOCAL_CHUNK elements, so that the dozens of temporaries
        of the kernels stay in the cache (measured on one thread at 1e6: rotation + forces
        2.3x faster for triangles, 2.7x for quads; with two threads the mixed local step
        0.34 -> 0.22 s, with the stiffness 0.89 -> 0.52 s).
        """
        lo, hi = sl.start, sl.stop
        step = LOCAL_CHUNK if hi - lo >= LOCAL_CHUNK_MIN_RANGE else hi - lo
        guarded = 0
        for a in range(lo, hi, max(step, 1)):  # over cache-sized chunks, not elements
            c = slice(a, min(a + step, hi))
            fx[:, c], fy[:, c], g = self._element_chunk(b, c, Px, Py, out, stiffness_on)
            guarded += g
        return guarded

    @np.errstate(divide="ignore", invalid="ignore", over="ignore")  # per thread: set here
    def _element_chunk(self, b, sl, Px, Py, out, stiffness_on):
        """:meth:`_element_step` on one chunk: returns its forces and guarded count."""
        name = b["name"]
        elT = b["elT"][:, sl]
        vx, vy = b["vx"][:, sl], b["vy"][:, sl]
        X = Px[elT]
        Y = Py[elT]
        c, s = kernels.rotation(vx, vy, X, Y)
        fx, fy = kernels.residual_forces(name, X, Y, vx, vy, c, s, self.D)
        a = kernels.signed_area(X, Y)
        bad = ~(a > DEGENERATE_AREA_FRACTION * b["a0"][sl])
        if name == "quad":
            bad |= ~(kernels.min_corner_cross(X, Y) > 0)
        guarded = 0
        if bad.any():  # these use the stiffness of their registered shape E''
            guarded = int(bad.sum())
            i = np.flatnonzero(bad)
            Rx, Ry = kernels.registered(vx[:, i], vy[:, i], X[:, i], Y[:, i], c[i], s[i])
            fx[:, i], fy[:, i] = kernels.forces(name, Rx, Ry, Rx - X[:, i], Ry - Y[:, i], self.D)
            if out is not None and stiffness_on != "registered":
                X[:, i], Y[:, i] = Rx, Ry
        if out is not None:
            if stiffness_on == "registered":
                X, Y = kernels.registered(vx, vy, X, Y, c, s)
            kernels.stiffness(name, X, Y, self.D, out={key: v[:, :, sl] for key, v in out.items()})
        return fx, fy, guarded

    @property
    def rest(self):
        """Rest shapes as (m, k, 2) arrays per block (for the strains and single elements)."""
        return [np.stack([b["vx"].T, b["vy"].T], axis=2) for b in self.blocks]

    def _build_assembler(self, P):
        """The K pattern, in nested-dissection order of the flat positions ``P`` when large."""
        blocks = [b["el"] for b in self.blocks]
        pairs, local_pairs = self.mesh.node_pairs  # from the edge table: no sort of element pairs
        if self.n >= ND_MIN_VERTICES and linalg.backend_name() == "cholmod":
            t = time.perf_counter()
            self.perm = ordering.nested_dissection(P, pairs)
            self.inv = np.empty_like(self.perm)
            self.inv[self.perm] = np.arange(self.n)
            blocks = [self.inv[el] for el in blocks]
            pairs = self.inv[pairs]
            self.timings["ordering"] = time.perf_counter() - t
        t = time.perf_counter()
        self.asm = fem.Assembler(self.n, blocks, node_pairs=(pairs, local_pairs))
        self.timings["assembly"] += time.perf_counter() - t  # the pattern: once per run

    def factor(self, ks, pins, P):
        """Assemble, pin and factorise K; return ``solve(rhs)`` in vertex order.

        Consumes ``ks`` (the list is emptied once K is assembled): the element matrices are
        freed before CHOLMOD allocates the factor, which then reuses their memory.
        """
        if self.asm is None:
            self._build_assembler(P)
        t = time.perf_counter()
        K = self.asm.assemble_components(ks)
        ks.clear()
        t1 = time.perf_counter()
        self.timings["assembly"] += t1 - t
        # K is ours (freshly assembled): rotate node b's frame and pin in place, no copies
        inv = self.inv
        K = linalg.pin(pins.transform_matrix(K, inplace=True, node_map=inv),
                       pins.node_dofs(inv), inplace=True)
        f = linalg.factorize_spd(K, ordering="amd" if inv is None else "natural")
        self.timings["factorization"] += time.perf_counter() - t1
        if inv is None:
            return f
        perm = self.perm
        return lambda b: np.asarray(f(b.reshape(-1, 2)[perm].ravel())).reshape(-1, 2)[inv].ravel()


def _n_threads() -> int:
    """Threads for the local step: RREO_THREADS, else the CPUs this process may use."""
    env = os.environ.get("RREO_THREADS", "")
    if env.strip().isdigit() and int(env) > 0:
        return min(int(env), MAX_THREADS)
    return max(1, min(linalg.cpu_count(), MAX_THREADS))


def _boundary_crossings(P, loops) -> int:
    """Number of crossing segment pairs among the flat boundary loops (0 for a valid blank)."""
    from .geometry2d import segments_intersect_any

    if not np.isfinite(P).all():
        return -1
    return len(segments_intersect_any([P[lp] for lp in loops]))


class _Pins:
    """Three constraints that remove the rigid modes, chosen independently of orientation.

    Node ``a`` (nearest the centroid) is held in x and y; node ``b`` (farthest from ``a``)
    is held in the direction perpendicular to ``b - a``: its two DOFs are expressed in the
    (along, across) frame ``R = [d, t]`` and the "across" DOF is pinned.  Rotating the
    part rotates the frame with it, so the pinned system (and the step) is exactly
    covariant, also in the fast mode whose K is only a preconditioner.
    """

    def __init__(self, P):
        c = P.mean(axis=0)
        self.a = int(np.argmin(np.einsum("ij,ij->i", P - c, P - c)))
        r = P - P[self.a]
        self.b = int(np.argmax(np.einsum("ij,ij->i", r, r)))
        d = r[self.b] / np.linalg.norm(r[self.b])
        self.R = np.array([[d[0], -d[1]], [d[1], d[0]]])  # columns: along, across
        self.dofs = self.node_dofs()

    def node_dofs(self, node_map=None):
        """The pinned DOFs (a x, a y, b across) in a matrix whose node order is ``node_map[vertex]``."""
        a, b = (self.a, self.b) if node_map is None else (int(node_map[self.a]), int(node_map[self.b]))
        return np.array([2 * a, 2 * a + 1, 2 * b + 1])

    def transform_matrix(self, K, inplace=False, node_map=None):
        """``T^T K T`` with T the identity but R on node b (CSR with both DOFs of a node)."""
        K = K if (inplace and sp.isspmatrix_csr(K)) else sp.csr_matrix(K, copy=True)
        K.sort_indices()
        b = self.b if node_map is None else int(node_map[self.b])
        b0, b1 = 2 * b, 2 * b + 1
        data, ind, ptr = K.data, K.indices, K.indptr
        R = self.R
        # columns of node b, in every row: the 2b+1 entry follows the 2b entry
        p0 = np.flatnonzero(ind == b0)
        p1 = p0 + 1
        c0, c1 = data[p0].copy(), data[p1].copy()
        data[p0] = c0 * R[0, 0] + c1 * R[1, 0]
        data[p1] = c0 * R[0, 1] + c1 * R[1, 1]
        # rows of node b (same column pattern)
        r0 = data[ptr[b0] : ptr[b0 + 1]].copy()
        r1 = data[ptr[b1] : ptr[b1 + 1]].copy()
        data[ptr[b0] : ptr[b0 + 1]] = R[0, 0] * r0 + R[1, 0] * r1
        data[ptr[b1] : ptr[b1 + 1]] = R[0, 1] * r0 + R[1, 1] * r1
        return K

    def to_frame(self, F):
        """``T^T F`` (forces of node b in its along/across frame)."""
        F = F.copy()
        F[2 * self.b : 2 * self.b + 2] = self.R.T @ F[2 * self.b : 2 * self.b + 2]
        return F

    def from_frame(self, z):
        """``T z`` (back to x, y)."""
        z = z.copy()
        z[2 * self.b : 2 * self.b + 2] = self.R @ z[2 * self.b : 2 * self.b + 2]
        return z


def _anderson_coefficients(dF, f):
    """Least-squares ``gamma`` minimising ``|f - sum_j gamma_j dF_j|`` for a few long vectors.

    Through the Gram matrix of the column-scaled ``dF`` (at most ANDERSON_MEMORY columns),
    with ``einsum`` dot products: numpy's own BLAS (which ``lstsq`` on the tall matrix would
    use) starts worker threads that then spin and take the second core from CHOLMOD's.
    """
    k = len(dF)
    G = np.empty((k, k))
    r = np.empty(k)
    for i in range(k):  # k <= ANDERSON_MEMORY
        r[i] = np.einsum("i,i->", dF[i], f)
        for j in range(i + 1):
            G[i, j] = G[j, i] = np.einsum("i,i->", dF[i], dF[j])
    d = np.sqrt(np.diag(G))
    d[d == 0] = 1.0
    gs = np.linalg.lstsq(G / np.outer(d, d), r / d, rcond=1e-12)[0]
    return gs / d


def _remove_rigid(q, P):
    """Project the (n, 2) step ``q`` onto the complement of the rigid modes about ``P``."""
    n = len(q)
    # column means by einsum: a mean over axis 0 of an (n, 2) array runs n inner loops of 2
    q = q - np.einsum("ij->j", q) / n
    r = P - np.einsum("ij->j", P) / n
    # rotation mode rot = (-r_y, r_x): its component of q and its squared norm, without
    # forming rot (the translations are already removed and sum(rot) = 0)
    nr = np.einsum("ij,ij->", r, r)
    if nr > 0:
        w = (np.einsum("i,i->", q[:, 1], r[:, 0]) - np.einsum("i,i->", q[:, 0], r[:, 1])) / nr
        q[:, 0] += w * r[:, 1]
        q[:, 1] -= w * r[:, 0]
    return q


def _flatten_connected(mesh: SurfaceMesh, opts, progress) -> FlatResult:
    S = _Solver(mesh, opts["nu"])
    if S.n_threads == 1:
        return _run(mesh, opts, progress, S)
    with concurrent.futures.ThreadPoolExecutor(S.n_threads, thread_name_prefix="rreo-local") as pool:
        S.pool = pool
        try:
            return _run(mesh, opts, progress, S)
        finally:
            S.pool = None


def _run(mesh: SurfaceMesh, opts, progress, S) -> FlatResult:
    theta, tol, max_iter, mode = opts["theta"], opts["tol"], opts["max_iter"], opts["mode"]
    warnings = []
    h = float(np.mean(metrics.edge_lengths(mesh.vertices, mesh.edge_table[0])))
    size = float(np.sqrt(mesh.area()))  # the stopping rule's length: intrinsic part size
    h_rel = h / size  # the mean edge length in those units (for the heuristics below)
    t = time.perf_counter()
    loops = mesh.boundary_loops()
    init = opts["init"]
    if mesh.n_elements == 1:
        # a single element: its rest shape is the exact answer
        el = mesh.triangles[0] if len(mesh.triangles) else mesh.quads[0]
        P = np.zeros((mesh.n_vertices, 2))
        P[el] = S.rest[0][0]
        used_init = "exact"
    elif init == "floater":
        P = initial.floater(mesh, loops)
        used_init = "floater"
    else:
        P, ok = initial.projection(mesh) if init == "auto" else (None, False)
        used_init = "projection"
        if not ok:
            P = initial.lscm(mesh, loops)
            used_init = "lscm"
        if init == "auto" and used_init == "lscm" and (
            not np.isfinite(P).all() or metrics.flipped_elements(mesh, P).any()
        ):
            warnings.append("the LSCM start folds over: started from Floater's convex map instead")
            P = initial.floater(mesh, loops)
            used_init = "floater"
    if metrics._signed_area_2d(P[mesh.triangles]).sum() + metrics._signed_area_2d(P[mesh.quads]).sum() < 0:
        P[:, 0] = -P[:, 0]  # orientation must follow the mesh (CCW)
    S.timings["initial"] = time.perf_counter() - t
    history = []
    stop = "max_iter"
    converged = False
    factor = None
    factor_age = 0
    n_fact = 0
    grow = 0
    it = 0
    # fast mode runs the "fast" policy (rare factorisations of K built on the registered
    # shapes, Anderson acceleration); if the step ever grows it returns to the best iterate
    # and continues with the paper's policy (K from the current elements every iteration)
    policy = mode
    fallback_at = None
    best_step, best_P = np.inf, P
    aa_dF, aa_dG, aa_prev = [], [], None
    fresh = False  # the next K is built on the current elements (after a growth)
    mark_step, mark_it = np.inf, 0  # last time the step halved
    fast_on = "registered" if opts["nu"] < FAST_REGISTERED_MAX_NU else "current"
    if mesh.n_elements == 1:
        stop, converged, max_iter = "single_element", True, 0
    while it < max_iter:
        need_k = factor is None or policy == "paper"
        on = fast_on if (policy == "fast" and not fresh) else "current"
        ks, F = S.forces(P, with_stiffness=need_k, stiffness_on=on)
        if need_k:
            pins = _Pins(P)
            factor = S.factor(ks, pins, P)
            factor_age = 0
            n_fact += 1
            fresh = False
            aa_dF, aa_dG, aa_prev = [], [], None  # the map changed: restart acceleration
        rhs = pins.to_frame(theta * F)
        rhs[pins.dofs] = 0.0
        ts = time.perf_counter()
        q = pins.from_frame(linalg.solve_with(factor, rhs)).reshape(-1, 2)
        S.timings["solve"] += time.perf_counter() - ts
        q = _remove_rigid(q, P)
        step = float(np.sqrt(np.mean(q**2)) / size)
        prev = history[-1] if history else np.inf
        it += 1
        history.append(step)
        if progress is not None and progress(it, step):
            stop = "cancelled"
            if np.isfinite(step):
                P = P + q
            break
        if not np.isfinite(step) or (policy == "fast" and step > FAST_GROWTH * prev):
            if policy == "fast":
                # back to the best iterate with a fresh K; if K was already fresh, continue
                # with paper-faithful steps from there
                if factor_age <= 1:
                    policy, fallback_at = "paper", it
                factor, fresh = None, True
                P = best_P
                continue
            stop = "diverged"
            warnings.append("the iteration produced non-finite positions and was stopped")
            break
        if step < best_step:
            best_step, best_P = step, P
        if step <= tol:
            P = P + q
            stop, converged = "converged", True
            break
        if step < 0.5 * mark_step:
            mark_step, mark_it = step, it
        if it - mark_it > STALL_WINDOW:
            stop = "stalled"
            warnings.append(f"the iteration stalled: the step has not halved in {STALL_WINDOW} iterations")
            P = P + q
            break
        grow = grow + 1 if step > prev else 0
        if grow >= DIVERGE_PATIENCE or (step > h_rel and step > DIVERGE_GROWTH * min(history)):
            stop = "diverged"
            warnings.append("the iteration diverged (the step grew for several iterations)")
            P = P + q
            break
        g = P + q
        if policy == "fast" and ANDERSON_MEMORY > 0 and step < max(ANDERSON_START * h_rel, ANDERSON_START_SIZE):
            f = q.ravel()
            if aa_prev is not None:
                aa_dF.append(f - aa_prev[0])
                aa_dG.append(g.ravel() - aa_prev[1])
                del aa_dF[:-ANDERSON_MEMORY], aa_dG[:-ANDERSON_MEMORY]
            aa_prev = (f, g.ravel())
            if aa_dF:
                gamma = _anderson_coefficients(aa_dF, f)
                g = g.ravel().copy()  # aa_prev holds a view of g
                for c, dg in zip(gamma, aa_dG):  # at most ANDERSON_MEMORY columns
                    g -= c * dg
                g = g.reshape(-1, 2)
        P = g
        factor_age += 1
        if policy == "fast" and (
            (factor_age >= 2 and step / prev > REFACTOR_RATIO) or factor_age >= REFACTOR_EVERY
        ):
            factor = None
    if stop == "max_iter":
        warnings.append(f"not converged after {max_iter} iterations (last relative step {history[-1]:.2e})" if history else "no iterations were run")
    met = metrics.distortion(mesh, P, loops)
    met["self_intersections"] = _boundary_crossings(P, loops)
    strains = metrics.element_strains(mesh, P, S.rest)
    options = dict(opts, init=used_init)
    if fallback_at is not None:
        options["fast_fallback_at"] = fallback_at
    return FlatResult(
        uv=P,
        iterations=it,
        converged=converged,
        stop_reason=stop,
        metrics=met,
        area_strain=strains[0],
        major_strain=strains[1],
        minor_strain=strains[2],
        history=history,
        time_s=0.0,
        warnings=warnings,
        options=options,
        timings=S.timings,
        factorizations=n_fact,
    )
