"""rreo_core.policy: when K is factorised, which steps are rejected, how the iterates move.

The unit tests drive a Policy with given steps; the runs check that the fast policy is what
makes mode="fast" fast (fewer iterations and factorisations than the paper's policy, at the
paper's fixed point), and that each of its rules fires where it should."""

import numpy as np
import pytest

from rreo_core import flatten, policy
from rreo_core.policy import Anderson, Policy
from surfaces import cylinder_patch, procrustes_error, saddle, spherical_cap

H_REL = 0.05  # the mean edge length in part sizes, for the unit tests


def _P(n=5, seed=0):
    return np.random.default_rng(seed).normal(size=(n, 2))


def test_paper_policy_factorises_the_current_k_every_iteration_and_takes_plain_steps():
    P = _P()
    pol = Policy("paper", 0.3, H_REL, P)
    q = 1e-6 * _P(seed=1)
    for it in range(1, 6):
        assert pol.stiffness() == "current"
        pol.factorised()
        assert pol.retreat(it, 2.0 ** it, 1.0, P) is None  # a growing step is the stopping rule's business
        P2 = pol.advance(P, q, 1e-9, 1e-9)
        assert np.array_equal(P2, P + q)
    assert pol.factorizations == 5 and pol.retreats == 0


@pytest.mark.parametrize("nu,geometry", [(0.0, "registered"), (0.3, "registered"), (0.5, "current"), (0.9, "current")])
def test_fast_policy_factorises_once_then_keeps_the_factor(nu, geometry):
    P = _P()
    pol = Policy("fast", nu, H_REL, P)
    assert pol.stiffness() == geometry
    pol.factorised()
    step = 1.0
    for it in range(1, 1 + policy.REFACTOR_EVERY):  # contracting by 0.3 per iteration
        assert pol.stiffness() is None
        assert pol.retreat(it, 0.3 * step, step, P) is None
        P = pol.advance(P, np.zeros_like(P), 0.3 * step, step)
        step *= 0.3
    assert pol.factorizations == 1
    # ... and refreshes it at least every REFACTOR_EVERY iterations
    assert pol.stiffness() == geometry


def test_refactor_rule_fires_when_the_step_stops_shrinking():
    P = _P()
    pol = Policy("fast", 0.3, H_REL, P)
    pol.factorised()
    z = np.zeros_like(P)
    pol.advance(P, z, 0.5, np.inf)  # age 1: the first step of a factor is never judged
    assert pol.stiffness() is None
    ratio = 0.5 * (1.0 + policy.REFACTOR_RATIO)  # between REFACTOR_RATIO and 1: contracting, slowly
    pol.advance(P, z, 0.5 * ratio, 0.5)
    assert pol.stiffness() == "registered"
    pol.factorised()
    pol.advance(P, z, 0.1, 0.2)
    pol.advance(P, z, 0.1 * 0.9 * policy.REFACTOR_RATIO, 0.1)  # fast enough: kept
    assert pol.stiffness() is None


def test_a_step_grown_with_an_old_factor_goes_back_and_refactorises_on_the_current_elements():
    P0 = _P(seed=2)
    pol = Policy("fast", 0.3, H_REL, P0)
    assert pol.stiffness() == "registered"
    pol.factorised()
    P1 = P0 + 0.1
    assert pol.retreat(1, 1.0, np.inf, P0) is None
    P = pol.advance(P0, P1 - P0, 1.0, np.inf)
    assert pol.retreat(2, 0.5, 1.0, P) is None  # the best so far: P (step 0.5)
    best = P
    P = pol.advance(P, np.full_like(P, 0.01), 0.5, 1.0)
    grown = 2.0 * policy.FAST_GROWTH  # grew by more than FAST_GROWTH after a factor of age 2
    assert pol.retreat(3, grown * 0.5, 0.5, P) is best
    assert pol.retreats == 1
    assert pol.stiffness() == "current"  # a fresh K on the current elements, not E''
    pol.factorised()
    # growing again before a better iterate: taken, with the paper's policy (a fresh K per
    # iteration) until the step is the smallest so far; no going back and forth
    assert pol.retreat(4, 10.0, 0.5, best) is None
    assert pol.mode == "fast" and pol.retreats == 1
    P = pol.advance(best, np.full_like(P, 0.01), 10.0, 0.5)
    prev = 10.0
    for it, step in enumerate([3.0, 1.0, 0.3, 0.1], start=5):
        assert pol.stiffness() == ("current" if prev >= 0.5 else None)
        if prev >= 0.5:
            pol.factorised()
        assert pol.retreat(it, step, prev, P) is None
        P = pol.advance(P, np.zeros_like(P), step, prev)
        prev = step
    # the steps contract below the best (0.5) again: the factor is kept from there on
    assert pol.stiffness() is None
    assert pol.factorizations == 5 and pol.retreats == 1


def test_an_overshooting_extrapolation_goes_back_with_the_same_factor_and_accelerates_later():
    P = _P(n=50, seed=7)
    pol = Policy("fast", 0.3, H_REL, P)
    pol.factorised()
    small = 0.5 * pol.accelerate_below
    rng = np.random.default_rng(8)
    steps = [small, 0.5 * small]
    for it, step in enumerate(steps, start=1):
        assert pol.retreat(it, step, np.inf if it == 1 else steps[0], P) is None
        P = pol.advance(P, 1e-3 * rng.normal(size=P.shape), step, np.inf if it == 1 else steps[0])
    assert pol.extrapolated  # two residuals: the second iterate is extrapolated
    best = pol.best_P
    assert pol.retreat(3, 10 * small, 0.5 * small, P) is best
    assert pol.stiffness() is None  # the factor was not the cause: kept
    assert pol.accelerate_below == pytest.approx(policy.ANDERSON_BACKOFF * 0.5 * small)
    q = 1e-3 * rng.normal(size=P.shape)
    assert np.array_equal(pol.advance(best, q, 0.5 * small, 0.5 * small), best + q)  # plain until smaller


def test_a_non_finite_step_of_a_fresh_current_factor_is_left_to_the_stopping_rule():
    P0 = _P()
    pol = Policy("fast", 0.9, H_REL, P0)  # nu = 0.9: K on the current elements
    pol.factorised()
    assert pol.retreat(1, float("nan"), np.inf, P0) is None  # the paper's step: it diverged


def test_a_non_finite_first_step_returns_to_the_start():
    P0 = _P()
    pol = Policy("fast", 0.3, H_REL, P0)
    pol.factorised()
    assert pol.retreat(1, float("nan"), np.inf, P0) is P0
    assert pol.stiffness() == "current"


def test_anderson_extrapolates_only_once_the_step_is_small():
    P = _P(n=50, seed=3)
    pol = Policy("fast", 0.3, H_REL, P)
    pol.factorised()
    big = 2.0 * max(policy.ANDERSON_START * H_REL, policy.ANDERSON_START_SIZE)
    q = 1e-3 * _P(n=50, seed=4)
    assert np.array_equal(pol.advance(P, q, big, np.inf), P + q)  # large step: plain
    small = 0.5 * pol.accelerate_below
    P1 = pol.advance(P, q, small, big)
    assert np.array_equal(P1, P + q)  # the first accelerated step has no history yet
    q2 = 0.5 * q + 1e-4 * _P(n=50, seed=5)
    P2 = pol.advance(P1, q2, small, small)
    assert not np.allclose(P2, P1 + q2, rtol=0, atol=1e-9)  # extrapolated


def test_anderson_solves_a_linear_fixed_point_much_faster_than_plain_steps():
    rng = np.random.default_rng(6)
    n = 40
    Qm = np.linalg.qr(rng.normal(size=(2 * n, 2 * n)))[0]
    M = Qm @ np.diag(np.linspace(0.1, 0.95, 2 * n)) @ Qm.T  # a contraction, slowest rate 0.95
    b = rng.normal(size=2 * n)
    x_star = np.linalg.solve(np.eye(2 * n) - M, b)

    def steps_to_converge(memory):
        aa = Anderson(memory)
        x = np.zeros((n, 2))
        for k in range(1, 1000):
            q = (M @ x.ravel() + b - x.ravel()).reshape(n, 2)
            if np.abs(q).max() < 1e-10:
                return k
            x = aa.mix(x, q)
        return 1000

    plain, accelerated = steps_to_converge(0), steps_to_converge(5)
    assert plain > 300  # 0.95^k: about 450 steps
    assert accelerated < plain / 4
    aa = Anderson(5)
    x = np.zeros((n, 2))
    for _ in range(200):
        x = aa.mix(x, (M @ x.ravel() + b - x.ravel()).reshape(n, 2))
    assert np.abs(x.ravel() - x_star).max() < 1e-8


# --- whole runs ----------------------------------------------------------------------------


def test_fast_mode_reaches_the_paper_fixed_point_in_fewer_iterations_and_one_factorisation():
    mesh = spherical_cap()
    p = flatten(mesh, mode="paper")
    f = flatten(mesh, mode="fast")
    assert p.converged and f.converged
    err, _ = procrustes_error(f.uv, p.uv)
    assert err < 1e-6 * 140  # the same blank (the cap is 140 across)
    assert f.factorizations <= 2 and p.factorizations == p.iterations
    assert f.iterations < p.iterations  # Anderson: the plain fast steps are not faster than the paper's


def test_anderson_acceleration_saves_iterations(monkeypatch):
    mesh = spherical_cap()
    f = flatten(mesh, mode="fast")
    monkeypatch.setattr(policy, "ANDERSON_MEMORY", 0)
    plain = flatten(mesh, mode="fast")
    assert f.converged and plain.converged
    assert f.iterations < plain.iterations
    err, _ = procrustes_error(f.uv, plain.uv)
    assert err < 1e-6 * 140  # the same fixed point


def test_refactor_rule_fires_in_a_run_and_keeps_the_fixed_point():
    """At nu = 0.9 (K on the current elements) the steps of a saddle slow down after the
    first iterations: the fast policy re-factorises K once, without falling back."""
    mesh = saddle("mixed", n=12)
    f = flatten(mesh, nu=0.9)
    p = flatten(mesh, nu=0.9, mode="paper")
    assert f.converged and p.converged
    assert "fast_retreats" not in f.options
    assert 2 <= f.factorizations < p.factorizations
    err, _ = procrustes_error(f.uv, p.uv)
    assert err < 1e-6 * 100


def test_a_growing_step_goes_back_and_the_development_stays_exact():
    """On the all-triangle cylinder from its projection (the walls tilt to 57 degrees) the
    fast steps overshoot (the step grows): the run goes back to its best iterate with a
    fresh K and still finds the exact development."""
    mesh, exact = cylinder_patch("tri")
    r = flatten(mesh, init="projection")
    assert r.converged
    assert r.options.get("fast_retreats", 0) >= 1
    assert max(np.array(r.history[1:]) / np.array(r.history[:-1])) > policy.FAST_GROWTH  # it did grow
    assert r.factorizations < r.iterations
    err, _ = procrustes_error(r.uv, exact)
    assert err / 100 < 1e-6
