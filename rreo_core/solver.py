"""The RR/EO iteration (paper Algorithm 1): local rigid registration + global linear-elastic stitching.

:func:`flatten` checks the mesh, splits it into connected patches and runs, on each, the loop
of ``_run``, each step one call, for all elements of both blocks at once:

1. **register** every rest shape E' onto its current flat element E_t (eq. 1-4,
   :func:`rreo_core.local.rigid_rotation`), giving E'' and ``q^e = E'' - E_t``;
2. **forces** ``F^e = k^e q^e`` with the plane-stress stiffness ``k^e`` of the CURRENT flat
   element (CST / Q4, eq. 5-6, :mod:`rreo_core.fem`), assembled into ``F_in`` (eq. 7);
3. **solve** ``K q = theta F_in`` (eq. 11) with the three rigid-body modes removed exactly
   (three DOFs pinned, then the rigid part of ``q`` projected out: no penalty);
4. **update** ``P <- P + q``;
5. **stop** when the undamped step ``q / theta`` is small relative to the part size (or
   stalls, or diverges).

Which ``K`` is factorised when, and how the update extrapolates, is the policy's
(:mod:`rreo_core.policy`): ``mode="paper"`` re-assembles and re-factorises ``K`` from the
current elements every iteration, as the paper does.  ``mode="fast"`` computes the forces
with the same current ``k^e`` (so its fixed point ``F_in = 0`` is exactly the paper's) but
re-uses the factorised ``K`` of an earlier iterate while the iteration keeps contracting,
and accelerates the iterates (Anderson); convergence is accepted on the plain RR/EO step at
the current positions whatever the age of the factor (a stale ``K`` only slows the steps,
it does not move their fixed point).  ALGORITHM.md notes that a K fixed once at the start
converges to a different point (area -0.16 %) when its ``k^e`` also make the forces; the
fast mode does not do that: only the linear solve is approximate.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import logging
import os
import time

import numpy as np
import scipy.sparse as sp

from . import fem, initial, layout, local, metrics
from .numerics import krylov, linalg, ordering
from .mesh import SurfaceMesh
from .options import DEFAULTS, FlattenOptions
from .policy import Policy

log = logging.getLogger(__name__)

#: An element whose current flat area is below this fraction of its rest area (or is
#: inverted) gets the rotated rest-shape stiffness ``R k(E') R^T`` instead of ``k(E_t)``
#: (zero-area elements of the convex-boundary start would make K singular).
DEGENERATE_AREA_FRACTION = 0.05
#: Stop as diverged when the step grew this many iterations in a row...
DIVERGE_PATIENCE = 8
#: ... or when it exceeds this multiple of the smallest step so far (and one edge length).
DIVERGE_GROWTH = 100.0
#: Stop as stalled when the step has not halved for this many iterations (a converging
#: run shrinks it by 0.3-0.7 per iteration; strongly non-developable input wanders).
STALL_WINDOW = 40
#: From this many vertices on, K is assembled in the nested-dissection order of the flat
#: positions (``rreo_core.numerics.ordering``) and factorised in that order by every backend,
#: instead of CHOLMOD's AMD or SuperLU's MMD, which leave more fill in L on these 2D meshes
#: and depend on the input's vertex numbering (benchmarks/RESULTS.md: from about 1e4
#: elements on the reordering pays for itself).
ND_MIN_VERTICES = 2_000
#: On the SuperLU backend (the plain install: no CHOLMOD), from this many vertices on, the
#: step ``K q = F`` is solved by conjugate gradients preconditioned by the factor of K's
#: scalar part ``(K_xx + K_yy) / 2`` (:mod:`rreo_core.numerics.krylov`), whose SuperLU
#: factorisation costs about a seventh of K's, each CG iteration about half a direct solve.
#: Measured (benchmarks/RESULTS.md, issue 17): 17 % less CPU time at 2.5e5 triangles
#: (125k vertices), even at 1e5, slower at 1e4 and at nu 0.9.  CHOLMOD factorises K fast
#: enough that the direct solve stays.
PCG_MIN_VERTICES = 100_000
#: ... and only below this Poisson's ratio: the preconditioner's condition number grows as
#: 2 / (1 - nu) (20 at nu 0.9), and so do the CG iterations.
PCG_MAX_NU = 0.5
#: The conjugate gradients stop at this relative residual (preconditioner norm): the step
#: is then within about this fraction of the exact one, far below what a kept factor of
#: an earlier K already differs by; convergence is still judged on the step at the current
#: positions, so the fixed point is the same (at 1e-2 the blanks of a 1e5-triangle cap stay
#: within 1.1e-9 of the part size of the direct solve's, one iteration more; at 1e-1 the
#: iterations grow by a third and the refactor rule fires).
PCG_RTOL = 1e-2
#: ... and give up after this many iterations: K is then factorised and solved directly
#: for as long as that stiffness is kept (high nu, badly shaped elements).
PCG_MAX_ITER = 40
#: The deflation space keeps this many earlier solutions of the same K (successive RR/EO
#: steps are close to their span once the iteration contracts).
PCG_RECYCLE = 3
#: The local step runs in one thread per core (at most MAX_THREADS, RREO_THREADS in the
#: environment overrides) when every thread gets at least this many elements of a block.
THREAD_MIN_ELEMENTS = 20_000
MAX_THREADS = 8
#: Relative cost of a quad in the local step, per element, for balancing the threads (a Q4 has
#: four Gauss points against the triangle's one; ratio in benchmarks/RESULTS.md).
QUAD_COST = 2.5
#: Elements per chunk of the local step (cache blocking: a (4, 16384) float64 temporary is 512 kB).
LOCAL_CHUNK = 16_384
#: ... for ranges of at least this many elements (shorter ranges fit the cache anyway, and
#: more, smaller numpy calls from two threads contend for the GIL).
LOCAL_CHUNK_MIN_RANGE = 8 * LOCAL_CHUNK
#: theta outside this range is warned about: the paper uses 0.6-0.8 and 1 is the undamped
#: step; below 0.5 every plain iteration does less than half of its step and the run slows
#: in proportion.
THETA_SENSIBLE = (0.5, 1.0)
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
        Relative step size of every iteration, undamped (divided by theta).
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
    area_strain: str = DEFAULTS.area_strain,
    stiffness: str = DEFAULTS.stiffness,
    progress=None,
    start=None,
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
        Poisson's ratio, ``-1 < nu < 1``: the dial between angle preservation (0 is ARAP,
        towards -1 conformal like LSCM) and area preservation (towards 1).  0.3 is sheet steel.
    tol : float
        Stop when the RMS nodal step, undamped (divided by ``theta``), divided by the part size
        (square root of its area) is below ``tol`` (scale-free: the same part in metres or
        millimetres takes the same steps).
    max_iter : int
        Iteration cap.
    init : {"auto", "lscm", "floater", "projection"}
        Initial map: LSCM (free boundary), the paper's Floater map with the automatic
        convex boundary, or the projection onto the average normal's plane (height fields).
        ``"auto"`` uses LSCM and falls back to Floater if LSCM folds.
    mode : {"fast", "paper"}
        ``"paper"`` re-factorises K from the current elements every iteration; ``"fast"``
        reaches the same fixed point with fewer factorisations (see module docstring).
    area_strain : {"linear", "exact"}
        ``"linear"`` (the paper): the area change of an element is the trace of its linear
        strain.  ``"exact"``: the registered rest shape is scaled so that the trace is the true
        relative area change (:func:`rreo_core.fem.exact_area_scale`); the blank's total area
        then equals the surface's and, at the same angle error, its area distortion is lower.
    stiffness : {"current", "rest"}
        ``"current"`` (the paper): the element forces are ``k(E_t) (E'' - E_t)``, the strain
        measured on the current flat element.  ``"rest"``: ``k(E'') (E'' - E_t)``, measured on the
        3D element with the polar rotation of its deformation gradient
        (:func:`rreo_core.fem.rest_frame_rotation`): the fixed point at nu = 0 is ARAP's map,
        towards nu = -1 LSCM's conformal energy, whose scale is not held: the blank shrinks
        there.  K is then always that of E'' (the forces' own stiffness), in both modes.
    progress : callable, optional
        ``progress(iteration, step) -> bool``, called after every iteration; returning
        True stops the run (``stop_reason == "cancelled"``).
    start : (n, 2) float, optional
        Flat positions to start from instead of ``init`` (a warm start: the blank of a nearly
        equal mesh, e.g. before one more relief cut); ignored unless the mesh is one patch and
        every position is finite.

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
    opts = FlattenOptions(theta=theta, nu=nu, tol=tol, max_iter=max_iter, init=init, mode=mode,
                          area_strain=area_strain, stiffness=stiffness).solver_kwargs()
    mesh.check_topology()
    parts = mesh.split_components()
    if len(parts) == 1:
        res = _flatten_used(mesh, opts, progress, start)
    else:
        res = _flatten_patches(mesh, parts, opts, progress)
    res.time_s = time.perf_counter() - t0
    return res


def _flatten_patches(mesh, parts, opts, progress):
    """Flatten each connected patch and lay them out left to right with a gap."""
    n = mesh.n_vertices
    uv = np.full((n, 2), np.nan)
    results = [(_flatten_used(sub, opts, progress), ids) for sub, ids in parts]
    # each patch moved to its lower-left corner first, so that its layout offset is exact
    shifted = [r.uv - np.nanmin(r.uv, axis=0) for r, _ in results]
    bounds = np.array([np.concatenate([np.nanmin(u, axis=0), np.nanmax(u, axis=0)]) for u in shifted])
    size = float((bounds[:, 2:] - bounds[:, :2]).max())
    for u, (_, ids), off in zip(shifted, results, layout.side_by_side(bounds, PATCH_GAP_REL * size)):
        uv[ids] = u + off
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


def _flatten_used(mesh, opts, progress, start=None):
    """Flatten a connected mesh, ignoring (NaN) vertices no element uses."""
    used = mesh.used_vertices
    if used.all():
        return _flatten_connected(mesh, opts, progress, start)
    sub, ids = mesh.submesh()
    r = _flatten_connected(sub, opts, progress, None if start is None else np.asarray(start)[ids])
    uv = np.full((mesh.n_vertices, 2), np.nan)
    uv[ids] = r.uv
    r.uv = uv
    r.warnings.append(f"{int((~used).sum())} vertices are used by no element and were ignored")
    return r


class _Solver:
    """State of one RR/EO run on a connected mesh whose vertices are all used."""

    def __init__(self, mesh: SurfaceMesh, nu: float, area_strain: str = "linear", stiffness: str = "current"):
        self.mesh = mesh
        self.exact_area = area_strain == "exact"
        self.rest_stiffness = stiffness == "rest"
        self.n = mesh.n_vertices
        self.D = fem.plane_stress(nu)
        self.blocks = []
        for name, el, _ in mesh.element_blocks():
            vx, vy = local.rest_shapes_soa(mesh.vertices, el)  # (k, m), centred
            self.blocks.append(
                dict(name=name, el=el, elT=np.ascontiguousarray(el.T), vx=vx, vy=vy,
                     a0=np.abs(fem.signed_area(vx, vy)))
            )
        self.asm = None  # built at the first factorisation, in the order found from P then
        self.perm = self.inv = None  # node order of K: position -> vertex, vertex -> position
        self.timings = dict(initial=0.0, assembly=0.0, factorization=0.0, solve=0.0, local=0.0)
        self.n_guarded = 0
        self.n_threads = _n_threads() if mesh.n_elements >= 2 * THREAD_MIN_ELEMENTS else 1
        self.pool = None  # a thread pool while a large run lasts (_flatten_connected)
        self.pcg = linalg.backend_name() == "superlu" and self.n >= PCG_MIN_VERTICES and nu < PCG_MAX_NU
        self.pcg_stats = dict(iterations=0, solves=0, fallbacks=0)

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
        """One float64 buffer for the element stiffness blocks of all element blocks of a K."""
        return np.empty(sum(3 * b["elT"].shape[0] ** 2 * b["elT"].shape[1] for b in self.blocks))

    def _element_step(self, b, sl, Px, Py, out, stiffness_on, fx, fy):
        """Forces of the elements ``sl`` of block ``b`` into ``fx``, ``fy`` (and their stiffness
        into ``out``); returns the number of guarded elements.

        Long ranges go in chunks of LOCAL_CHUNK elements, so that the dozens of temporaries
        of the kernels stay in the cache instead of streaming through memory.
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
        if self.rest_stiffness:  # forces k(E'') (E'' - E_t), R the polar rotation of the gradient
            c, s = fem.rest_frame_rotation(X, Y, vx, vy, self.exact_area)
            Rx, Ry = local.registered(vx, vy, X, Y, c, s)
            fx, fy = fem.forces(name, Rx, Ry, Rx - X, Ry - Y, self.D)
            if out is not None:  # K of the forces' own element E'' in either mode: on E_t it diverges at high nu
                fem.stiffness(name, Rx, Ry, self.D, out={key: v[:, :, sl] for key, v in out.items()})
            return fx, fy, 0
        c, s = local.rigid_rotation(vx, vy, X, Y)
        if self.exact_area:  # E'' scaled about its centroid: the rotation's c, s carry the scale
            k = fem.exact_area_scale(X, Y, vx, vy, c, s)
            c, s = c * k, s * k
        fx, fy = fem.residual_forces(name, X, Y, vx, vy, c, s, self.D)
        guard = _degenerate_guard(X, Y, b["a0"][sl])
        guarded = 0
        if guard.any():  # these use the stiffness of their registered shape E''
            guarded = int(guard.sum())
            i = np.flatnonzero(guard)
            Rx, Ry = local.registered(vx[:, i], vy[:, i], X[:, i], Y[:, i], c[i], s[i])
            fx[:, i], fy[:, i] = fem.forces(name, Rx, Ry, Rx - X[:, i], Ry - Y[:, i], self.D)
            if out is not None and stiffness_on != "registered":
                X[:, i], Y[:, i] = Rx, Ry
        if out is not None:
            if stiffness_on == "registered":
                X, Y = local.registered(vx, vy, X, Y, c, s)
            fem.stiffness(name, X, Y, self.D, out={key: v[:, :, sl] for key, v in out.items()})
        return fx, fy, guarded

    @property
    def rest(self):
        """Rest shapes as (m, k, 2) arrays per block (for the strains and single elements)."""
        return [np.stack([b["vx"].T, b["vy"].T], axis=2) for b in self.blocks]

    def _build_assembler(self, P):
        """The K pattern, in nested-dissection order of the flat positions ``P`` when large."""
        blocks = [b["el"] for b in self.blocks]
        pairs, local_pairs = self.mesh.node_pairs  # from the edge table: no sort of element pairs
        if self.n >= ND_MIN_VERTICES:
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

    def step(self, factor, pins, F, P):
        """Solve ``K q = F`` (eq. 11) with the pinned factor and remove the rigid part of ``q``: (n, 2)."""
        rhs = pins.to_frame(F)
        rhs[pins.dofs] = 0.0
        t = time.perf_counter()
        q = pins.from_frame(linalg.solve_with(factor, rhs)).reshape(-1, 2)
        self.timings["solve"] += time.perf_counter() - t
        return _remove_rigid(q, P)

    def factor(self, ks, pins, P):
        """Assemble, pin and factorise K; return ``solve(rhs)`` in vertex order.

        Consumes ``ks`` (the list is emptied once K is assembled): the element matrices are
        freed before the factor is allocated, so the two never take memory at the same time.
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
        S = krylov.scalar_part(K) if self.pcg and inv is not None else None
        K = linalg.pin(pins.transform_matrix(K, inplace=True, node_map=inv),
                       pins.node_dofs(inv), inplace=True)
        if S is not None:
            f = _PCGStep(K, linalg.pin(S, [int(inv[pins.a])], inplace=True), pins, inv, P, self.pcg_stats)
        else:
            f = linalg.factorize_spd(K, ordering="amd" if inv is None else "natural")
        self.timings["factorization"] += time.perf_counter() - t1
        if inv is None:
            return f
        perm = self.perm
        return lambda b: np.asarray(f(b.reshape(-1, 2)[perm].ravel())).reshape(-1, 2)[inv].ravel()


class _PCGStep:
    """``solve(rhs)`` of the pinned stiffness by conjugate gradients (:func:`krylov.pcg`).

    The preconditioner is ``I_2 (x) S`` (S the scalar part of K), held by the same three
    pins as K: node a by S's own pinned row, node b's across direction ``t`` by a Lagrange
    correction with the one precomputed column ``S^-1 e_b``; between the pinned system's
    (along, across) frame at node b and x, y it turns by R.  It is then the inverse of the
    preconditioner restricted to the free DOFs (symmetric positive definite, as CG needs)
    and rotates with the part as the pins do.  The deflation space holds the rotation
    about node a (a zero-energy mode of K that only the pin at b holds, far from zero
    energy for S) and the last PCG_RECYCLE solutions of the same K (the next RR/EO step
    is close to their span).  A solve that does not converge in PCG_MAX_ITER iterations
    factorises K, which then serves the rest of this stiffness's solves directly.

    All in the node order of K (``node_map``: vertex -> position); ``P`` the flat positions
    in vertex order.
    """

    def __init__(self, K, S, pins, node_map, P, stats):
        self.K = K
        self.S = linalg.factorize_spd(S, ordering="natural")
        self.a = int(node_map[pins.a])
        self.b = int(node_map[pins.b])
        self.R = pins.R
        self.t = pins.R[:, 1]  # the across direction at b, in x, y
        eb = np.zeros(S.shape[0])
        eb[self.b] = 1.0
        self.wb = np.asarray(self.S(eb)).ravel()  # S^-1 e_b
        self.pinned = pins.node_dofs(node_map)
        self.stats = stats
        Q = np.empty_like(P)
        Q[node_map] = P  # positions in the node order of K
        rot = np.stack([Q[self.a, 1] - Q[:, 1], Q[:, 0] - Q[self.a, 0]], axis=1)
        rot[self.b] = self.R.T @ rot[self.b]
        rot = rot.ravel()
        rot[self.pinned] = 0.0
        self.W, self.AW = [rot], [K.dot(rot)]
        self.direct = None

    def precond(self, r):
        v = r.copy()
        v[self.pinned] = 0.0
        v = v.reshape(-1, 2)
        v[self.b] = self.R @ v[self.b]
        w = np.asarray(self.S(v)).reshape(-1, 2)
        # the pin of b across: w - mu (t (x) S^-1 e_b), mu making t . w_b zero
        mu = float(self.t @ w[self.b]) / self.wb[self.b]
        w -= mu * self.wb[:, None] * self.t[None, :]
        w[self.b] = self.R.T @ w[self.b]
        w = w.ravel()
        w[self.pinned] = 0.0
        return w

    def __call__(self, b):
        if self.direct is not None:
            return self.direct(b)
        x, its, ok = krylov.pcg(self.K.dot, self.precond, b, PCG_RTOL, PCG_MAX_ITER, W=self.W, AW=self.AW)
        self.stats["iterations"] += its
        self.stats["solves"] += 1
        if not ok:  # too slow here: the direct factorisation serves this K from now on
            log.info("conjugate gradients did not converge in %d iterations: factorising K", its)
            self.stats["fallbacks"] += 1
            self.direct = linalg.factorize_spd(self.K, ordering="natural")
            return self.direct(b)
        self.W.append(x)
        self.AW.append(self.K.dot(x))
        del self.W[1:-PCG_RECYCLE], self.AW[1:-PCG_RECYCLE]
        return x


def _degenerate_guard(X, Y, rest_area):
    """(m,) bool: elements whose stiffness is taken on E'' instead of E_t (the solver's guard).

    Current flat area below DEGENERATE_AREA_FRACTION of the rest area (or inverted), or for
    quads a corner that does not turn counter-clockwise: their ``k(E_t)`` would be singular
    or indefinite.  Not the definition of a flipped element of the result
    (:func:`rreo_core.metrics.flipped_elements`): this one is deliberately wider.
    """
    guard = ~(fem.signed_area(X, Y) > DEGENERATE_AREA_FRACTION * rest_area)
    if X.shape[0] == 4:
        guard |= ~(fem.min_corner_cross(X, Y) > 0)
    return guard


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


def _flatten_connected(mesh: SurfaceMesh, opts, progress, start=None) -> FlatResult:
    S = _Solver(mesh, opts["nu"], opts["area_strain"], opts["stiffness"])
    if S.n_threads == 1:
        return _run(mesh, opts, progress, S, start)
    with concurrent.futures.ThreadPoolExecutor(S.n_threads, thread_name_prefix="rreo-local") as pool:
        S.pool = pool
        try:
            return _run(mesh, opts, progress, S, start)
        finally:
            S.pool = None


class _StopRule:
    """The loop's stopping rules on the relative step: converged, stalled or diverged."""

    def __init__(self, tol: float, h_rel: float):
        self.tol = tol
        self.h_rel = h_rel  # the mean edge length relative to the part size
        self.mark_step, self.mark_it = np.inf, 0  # last time the step halved
        self.grow = 0  # iterations in a row the step grew

    def check(self, it, step, prev, history):
        """``(stop_reason, warning or None)`` if the run stops at this step, else None."""
        if not np.isfinite(step):
            return "diverged", "the iteration produced non-finite positions and was stopped"
        if step <= self.tol:
            return "converged", None
        if step < 0.5 * self.mark_step:
            self.mark_step, self.mark_it = step, it
        if it - self.mark_it > STALL_WINDOW:
            return "stalled", f"the iteration stalled: the step has not halved in {STALL_WINDOW} iterations"
        self.grow = self.grow + 1 if step > prev else 0
        if self.grow >= DIVERGE_PATIENCE or (step > self.h_rel and step > DIVERGE_GROWTH * min(history)):
            return "diverged", "the iteration diverged (the step grew for several iterations)"
        return None


def _initial_map(mesh: SurfaceMesh, init: str, loops, S, warnings):
    """The start P (oriented as the mesh, counter-clockwise) and the name of the map used."""
    if mesh.n_elements == 1:
        # a single element: its rest shape is the exact answer
        el = mesh.triangles[0] if len(mesh.triangles) else mesh.quads[0]
        P = np.zeros((mesh.n_vertices, 2))
        P[el] = S.rest[0][0]
        used = "exact"
    elif init == "floater":
        P, used = initial.floater(mesh, loops), "floater"
    else:
        least = initial.AUTO_PROJECTION_MIN_AREA_RATIO if init == "auto" else initial.PROJECTION_MIN_AREA_RATIO
        P, ok = initial.projection(mesh, least) if init in ("auto", "projection") else (None, False)
        used = "projection"
        if not ok:
            if init == "projection":
                warnings.append("the projection start does not fit this surface (it folds or shrinks it): "
                                "started from LSCM instead")
            P, used = initial.lscm(mesh, loops), "lscm"
        if init == "auto" and used == "lscm" and (
            not np.isfinite(P).all() or metrics.flipped_elements(mesh, P).any()
        ):
            warnings.append("the LSCM start folds over: started from Floater's convex map instead")
            P, used = initial.floater(mesh, loops), "floater"
    if _signed_flat_area(mesh, P) < 0:
        P[:, 0] = -P[:, 0]  # orientation must follow the mesh (CCW)
    return P, used


def _signed_flat_area(mesh: SurfaceMesh, P) -> float:
    """Sum of the signed flat areas of all elements at the positions ``P``."""
    Px, Py = P[:, 0], P[:, 1]
    return float(sum(fem.signed_area(Px[el.T], Py[el.T]).sum() for el in (mesh.triangles, mesh.quads)))


def _run(mesh: SurfaceMesh, opts, progress, S, start=None) -> FlatResult:
    """Algorithm 1 on a connected mesh: start, then register, forces, solve, update, stop."""
    theta, tol, max_iter = opts["theta"], opts["tol"], opts["max_iter"]
    warnings = []
    if not THETA_SENSIBLE[0] <= theta <= THETA_SENSIBLE[1]:
        warnings.append(f"theta = {theta:g} is outside {THETA_SENSIBLE[0]:g}-{THETA_SENSIBLE[1]:g}: each step moves "
                        f"only theta of the way, so the run takes about 1/theta times the iterations "
                        f"(the paper uses 0.6-0.8)")
    size = float(np.sqrt(mesh.area()))  # the stopping rule's length: intrinsic part size
    h_rel = float(np.mean(metrics.edge_lengths(mesh.vertices, mesh.edge_table[0]))) / size
    t = time.perf_counter()
    loops = mesh.boundary_loops()
    if start is not None and np.shape(start) == (mesh.n_vertices, 2) and np.isfinite(start).all():
        P, used_init = np.array(start, dtype=float), "start"
    else:
        P, used_init = _initial_map(mesh, opts["init"], loops, S, warnings)
    S.timings["initial"] = time.perf_counter() - t
    policy = Policy(opts["mode"], opts["nu"], h_rel, P)
    rule = _StopRule(tol, h_rel)
    stop = "max_iter"
    if mesh.n_elements == 1:
        stop, max_iter = "single_element", 0
    history = []
    it = 0
    while it < max_iter:
        on = policy.stiffness()  # None: keep the factor of K
        ks, F = S.forces(P, with_stiffness=on is not None, stiffness_on=on or "current")  # eq. 1-7
        if on is not None:
            pins = _Pins(P)
            factor = S.factor(ks, pins, P)
            policy.factorised()
        q = S.step(factor, pins, theta * F, P)  # eq. 11
        # judged undamped (the step of theta = 1): a strong damping does not make a large
        # residual look converged
        step = float(np.sqrt(np.mean(q**2)) / (theta * size))
        prev = history[-1] if history else np.inf
        it += 1
        history.append(step)
        if progress is not None and progress(it, step):
            stop = "cancelled"
            if np.isfinite(step):
                P = P + q
            break
        back = policy.retreat(it, step, prev, P)
        if back is not None:  # rejected: from an earlier iterate, with a fresh K
            P = back
            continue
        halt = rule.check(it, step, prev, history)
        if halt is not None:
            stop, note = halt
            if np.isfinite(step):
                P = P + q
            if note:
                warnings.append(note)
            break
        P = policy.advance(P, q, step, prev)  # P + q, or its Anderson extrapolation
    if stop == "max_iter":
        warnings.append(f"not converged after {max_iter} iterations (last relative step {history[-1]:.2e})" if history else "no iterations were run")
    met = metrics.distortion(mesh, P, loops)
    met["self_intersections"] = _boundary_crossings(P, loops)
    strains = metrics.element_strains(mesh, P, S.rest)
    options = dict(opts, init=used_init)
    if policy.retreats:
        options["fast_retreats"] = policy.retreats
    if S.pcg_stats["solves"]:
        options["pcg"] = dict(S.pcg_stats)
    return FlatResult(
        uv=P,
        iterations=it,
        converged=stop in ("converged", "single_element"),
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
        factorizations=policy.factorizations,
    )
