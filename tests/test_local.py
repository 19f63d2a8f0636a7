"""rreo_core.local (eq. 1-4): rest shapes are isometric, the rigid fit recovers rigid motions
exactly and never reflects."""

import numpy as np
import pytest

import oracles
from rreo_core import local
from surfaces import procrustes_error


def _rot(a):
    return np.stack([np.stack([np.cos(a), -np.sin(a)], -1), np.stack([np.sin(a), np.cos(a)], -1)], -2)


def _soa(x):
    return np.ascontiguousarray(x[..., 0].T), np.ascontiguousarray(x[..., 1].T)


def _fit(rest, cur):
    """E'' as (m, k, 2) and R as (m, 2, 2) from the package's rigid fit."""
    vx, vy = _soa(rest)
    X, Y = _soa(cur)
    c, s = local.rigid_rotation(vx, vy, X, Y)
    Rx, Ry = local.registered(vx, vy, X, Y, c, s)
    return np.stack([Rx.T, Ry.T], axis=2), _rot(np.arctan2(s, c))


@pytest.mark.parametrize("k", [3, 4])
@pytest.mark.parametrize("fit", ["fast", "oracle"])
def test_rigid_fit_recovers_random_rigid_motions_exactly(k, fit):
    rng = np.random.default_rng(1)
    rest = rng.normal(size=(500, k, 2)) * rng.uniform(0.01, 100, size=(500, 1, 1))
    rest -= rest.mean(axis=1, keepdims=True)
    ang = rng.uniform(-np.pi, np.pi, 500)
    R = _rot(ang)
    cur = np.einsum("mab,mkb->mka", R, rest) + rng.normal(size=(500, 1, 2)) * 1e3
    aligned, Rf = _fit(rest, cur) if fit == "fast" else oracles.register(rest, cur)
    scale = np.abs(cur).max()
    assert np.abs(aligned - cur).max() <= 1e-12 * scale
    assert np.abs(Rf - R).max() < 1e-12
    assert np.allclose(np.linalg.det(Rf), 1.0)


@pytest.mark.parametrize("fit", ["fast", "oracle"])
def test_rigid_fit_matches_svd_kabsch_with_reflection_fix(fit):
    rng = np.random.default_rng(2)
    rest = rng.normal(size=(200, 4, 2))
    rest -= rest.mean(axis=1, keepdims=True)
    cur = rng.normal(size=(200, 4, 2))  # arbitrary, includes mirror-like targets
    _, R = _fit(rest, cur) if fit == "fast" else oracles.register(rest, cur)
    for m in range(0, 200, 17):  # a sample, against the textbook SVD solution
        H = rest[m].T @ (cur[m] - cur[m].mean(axis=0))
        U, _, Vt = np.linalg.svd(H)
        d = np.sign(np.linalg.det(Vt.T @ U.T))
        Rs = Vt.T @ np.diag([1.0, d]) @ U.T
        assert np.allclose(R[m], Rs, atol=1e-10)


def test_reflections_are_rejected():
    """A mirror image is not reached: the fit stays a rotation and leaves a residual, the
    best rotation's (no rotation fits a mirrored triangle better than the SVD's det-fixed one)."""
    rng = np.random.default_rng(8)
    rest = rng.normal(size=(300, 3, 2))
    rest -= rest.mean(axis=1, keepdims=True)
    mirror = rest * np.array([1.0, -1.0])  # reflected about the x axis
    aligned, R = _fit(rest, mirror)
    assert np.allclose(np.linalg.det(R), 1.0)
    resid = np.linalg.norm(aligned - mirror, axis=(1, 2))
    assert (resid > 1e-6 * np.linalg.norm(rest, axis=(1, 2))).all()
    # no other rotation does better (a sweep of angles)
    for a in np.linspace(-np.pi, np.pi, 73):
        other = np.einsum("ab,mkb->mka", _rot(a), rest)
        assert (np.linalg.norm(other - mirror, axis=(1, 2)) >= resid - 1e-9).all()


def test_rigid_fit_of_one_point_set():
    """``rigid_fit`` (the report's placement) recovers a rotation + translation of a point set."""
    rng = np.random.default_rng(9)
    src = rng.normal(size=(40, 2)) * 50
    R = _rot(np.array(2.1))
    t = np.array([300.0, -12.5])
    Rf, tf = local.rigid_fit(src, src @ R.T + t)
    assert np.abs(Rf - R).max() < 1e-12 and np.abs(tf - t).max() < 1e-10
    Rm, _ = local.rigid_fit(src, src * np.array([-1.0, 1.0]))  # a mirror: still a rotation
    assert np.isclose(np.linalg.det(Rm), 1.0)


def test_rest_shapes_are_isometric_for_triangles_and_planar_quads():
    rng = np.random.default_rng(3)
    V = rng.normal(size=(3, 3))
    tri = np.array([[0, 1, 2]])
    r = local.rest_shapes(V, tri)[0]
    for i, j in [(0, 1), (1, 2), (2, 0)]:
        assert np.isclose(np.linalg.norm(r[i] - r[j]), np.linalg.norm(V[i] - V[j]))
    # a planar quad in a random plane
    q2 = np.array([[0, 0], [3, 0], [4, 2], [-1, 1.5]], float)
    Rr = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    Vq = np.column_stack([q2, np.zeros(4)]) @ Rr.T + 5
    rq = local.rest_shapes(Vq, np.array([[0, 1, 2, 3]]))[0]
    err, d = procrustes_error(rq, q2)
    assert err < 1e-12
    # orientation kept: counter-clockwise about the element normal
    s = 0.5 * np.sum(rq[:, 0] * np.roll(rq[:, 1], -1) - np.roll(rq[:, 0], -1) * rq[:, 1])
    assert s > 0
