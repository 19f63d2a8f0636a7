"""When to factorise K, and how to move to the next iterate: the solver's two policies.

The RR/EO loop (:mod:`rreo_core.solver`) asks its policy three things each iteration:
which stiffness to factorise, if any (:meth:`Policy.stiffness`); whether a step is
rejected, and where to go back to (:meth:`Policy.retreat`); and the next iterate from the
plain RR/EO one (:meth:`Policy.advance`).

- The **paper** policy (``mode="paper"``) factorises ``K`` from the current elements every
  iteration and takes the plain step ``P + q``.
- The **fast** policy (``mode="fast"``) keeps a factorised ``K`` while the iteration
  contracts fast enough, builds it on the registered rest shapes E'' at moderate ``nu``,
  and extrapolates the iterates by Anderson acceleration once the steps are small.  The
  forces are always those of the current elements, so the fixed point ``F_in = 0`` is
  the paper's: ``K`` only preconditions the step, and convergence is judged on the plain
  RR/EO step at the current positions, whatever the age of the factor.  A step that grows
  sends the iteration back to its best iterate with a fresh ``K`` on the current
  elements; growing again right after that switches to the paper policy for the rest of
  the run.
"""

from __future__ import annotations

import numpy as np

#: fast: re-factorise K when the step ratio (this step / previous step) exceeds this...
REFACTOR_RATIO = 0.6
#: ... or at least every this many iterations.
REFACTOR_EVERY = 25
#: fast: Anderson acceleration memory (0 disables it).  The accelerated iterate is a
#: combination of earlier RR/EO steps; convergence is still judged on the plain RR/EO
#: step at the current positions, so the fixed point is unchanged.
ANDERSON_MEMORY = 5
#: fast: Anderson acceleration starts once the step is below this many mean edge lengths
#: (extrapolating the first, large rotations hurts; benchmarks/RESULTS.md has the
#: comparison of thresholds).
ANDERSON_START = 1.0
#: ... or below this fraction of the part size (sqrt of its area), whichever is larger: on a
#: fine mesh one edge length is a tiny deformation.
ANDERSON_START_SIZE = 0.01
#: fast: a step that grows by more than this factor is rejected (back to the best iterate),
#: unless K is fresh from the current elements (the paper's step).
FAST_GROWTH = 1.2
#: fast: after an Anderson extrapolation made the step grow, acceleration waits until the
#: step is this fraction of the best step so far (an extrapolation of the first, nonlinear
#: steps of a doubly curved part overshoots; a smaller step is closer to linear).
ANDERSON_BACKOFF = 0.1
#: fast: below this Poisson's ratio K is factorised on the registered rest shapes E'' (the
#: shape the elements converge to: one factorisation usually suffices); at higher nu on
#: the current elements, as the paper (the registered K makes the first steps overshoot at
#: nu = 0.9 from a projection start).
FAST_REGISTERED_MAX_NU = 0.5


def anderson_coefficients(dF, f):
    """Least-squares ``gamma`` minimising ``|f - sum_j gamma_j dF_j|`` for a few long vectors.

    Through the Gram matrix of the column-scaled ``dF`` (at most ANDERSON_MEMORY columns),
    with ``einsum`` dot products: ``lstsq`` on the tall matrix would call numpy's BLAS,
    whose worker threads then compete with the sparse factorisation's.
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


class Anderson:
    """Anderson acceleration (type II) of the fixed-point map ``P -> P + q(P)``.

    ``mix(P, q)`` returns the extrapolated next iterate from the last ``memory`` pairs of
    residuals ``f = q`` and plain iterates ``g = P + q``; ``reset()`` forgets them (after
    the map changed: a new K).
    """

    def __init__(self, memory: int):
        self.memory = int(memory)
        self.reset()

    def reset(self):
        self.dF, self.dG, self.prev = [], [], None

    def mix(self, P, q):
        g = P + q
        if self.memory <= 0:
            return g
        f = q.ravel()
        if self.prev is not None:
            self.dF.append(f - self.prev[0])
            self.dG.append(g.ravel() - self.prev[1])
            del self.dF[:-self.memory], self.dG[:-self.memory]
        self.prev = (f, g.ravel())
        if not self.dF:
            return g
        gamma = anderson_coefficients(self.dF, f)
        g = g.ravel().copy()  # self.prev holds a view of g
        for c, dg in zip(gamma, self.dG):  # at most ``memory`` columns
            g -= c * dg
        return g.reshape(-1, 2)


class Policy:
    """The stiffness and step policy of one run (see the module docstring).

    Parameters
    ----------
    mode : {"fast", "paper"}
    nu : float
        Poisson's ratio (chooses the fast policy's stiffness geometry).
    h_rel : float
        The mean edge length relative to the part size (the step's unit): the fast policy
        accelerates once the relative step is below ``ANDERSON_START * h_rel`` or
        ``ANDERSON_START_SIZE``, whichever is larger.
    start : (n, 2) float
        The initial map (the iterate a rejected first step returns to).

    Attributes
    ----------
    mode : str
    factorizations : int
    retreats : int
        Steps rejected (the iteration went back to its best iterate).
    """

    def __init__(self, mode: str, nu: float, h_rel: float, start):
        self.mode = mode
        self.fast_on = "registered" if nu < FAST_REGISTERED_MAX_NU else "current"
        self.accelerate_below = max(ANDERSON_START * h_rel, ANDERSON_START_SIZE)
        self.anderson = Anderson(ANDERSON_MEMORY)
        self.factorizations = 0
        self.retreats = 0
        self.age = 0  # plain steps taken with the current factor
        self.stale = True  # the next iteration factorises K
        self.fresh = False  # ... on the current elements (after a rejected step)
        self.on = None  # the geometry of the factor in use
        self.extrapolated = False  # the current iterate is an Anderson extrapolation
        self.paper_phase = False  # the paper's policy until the step is the smallest so far
        self.best_step, self.best_P = np.inf, start

    def stiffness(self):
        """The geometry to factorise K on this iteration (``"current"`` or ``"registered"``), or
        None to keep the factor."""
        if self.mode == "paper":
            return "current"
        if not self.stale:
            return None
        return "current" if self.fresh else self.fast_on

    def factorised(self):
        """Record a new factor of K (on the geometry :meth:`stiffness` returned)."""
        self.on = self.stiffness()
        self.factorizations += 1
        self.age = 0
        self.stale = self.fresh = False
        self.anderson.reset()  # the map changed: restart acceleration

    def retreat(self, it: int, step: float, prev: float, P):
        """The iterate to go back to if the step (``step`` at ``P``; ``prev`` the last one) is
        rejected, else None (and ``P`` is kept if its step is the smallest so far).

        Only the fast policy rejects steps: one that grew by more than FAST_GROWTH, or is not
        finite.  It goes back once per best iterate: a step that grows again before a better
        iterate is found (or that a K fresh from the current elements made: the paper's own
        step) is taken, and the paper's policy (a fresh K every iteration, plain steps) holds
        until the step is the smallest so far; the stopping rules judge those steps.
        """
        grown = not np.isfinite(step) or step > FAST_GROWTH * prev
        if self.mode == "fast" and grown and not self.paper_phase:
            if self.extrapolated:  # the extrapolation overshot: same factor, later acceleration
                self.accelerate_below = ANDERSON_BACKOFF * min(self.accelerate_below, self.best_step)
                self.anderson.reset()
                self.extrapolated = False
                self.retreats += 1
                return self.best_P
            self.paper_phase = True
            self.stale = self.fresh = True
            if not (self.age == 0 and self.on == "current"):  # an older or registered K
                self.retreats += 1
                return self.best_P
        if step < self.best_step:
            self.best_step, self.best_P = step, P
            self.paper_phase = False
        return None

    def advance(self, P, q, step: float, prev: float):
        """The next iterate after the accepted plain RR/EO step ``P + q`` (relative size ``step``)."""
        if self.mode == "fast" and not self.paper_phase and step < self.accelerate_below:
            P = self.anderson.mix(P, q)
            self.extrapolated = bool(self.anderson.dF)
        else:
            P = P + q
            self.extrapolated = False
        self.age += 1
        if self.paper_phase:
            self.stale = self.fresh = True
        if self.mode == "fast" and ((self.age >= 2 and step / prev > REFACTOR_RATIO) or self.age >= REFACTOR_EVERY):
            self.stale = True
        return P
