"""Property tests of ``flatten`` (hypothesis, bounded): invariance and determinism.

- a rigid motion or uniform scaling of the input changes the blank only by a 2D rigid motion
  and the same scale; in ``mode="paper"`` the iteration also takes the same steps (in
  ``mode="fast"`` the re-used factor makes the path, not the answer, depend on the part's
  orientation: a known defect, see ``test_fast_mode_first_step_is_orientation_free``);
- renumbering the vertices or reordering the elements (and the corners inside an element)
  permutes the result the same way;
- the same input gives bit-identical results.

The meshes are small doubly-curved grids (saddle or dome, 10 x 10 cells) as triangles,
quads or a mix.
"""

from __future__ import annotations

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis", reason="hypothesis is not installed (pip install rreo[test])")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from rreo_core import SurfaceMesh, flatten  # noqa: E402
from surfaces import as_kind, grid_quads  # noqa: E402

#: Relative agreement of flat positions after the best 2D similarity (size = blank diagonal):
#: the solver stops at a step of 1e-9 of the part size, so two runs from rotated inputs agree closely.
POSITION_REL = 1e-6
SETTINGS = settings(max_examples=20, deadline=None, derandomize=True, database=None)

kinds = st.sampled_from(["tri", "quad", "mixed"])
curvatures = st.floats(0.0005, 0.005)  # z = k (x^2 +- y^2) on a 100 mm square: up to 25 mm deep


def curved_grid(kind, k, sign, n=10, size=100.0, seed=0):
    """A doubly-curved grid: dome (sign = +1) or saddle (sign = -1), z = k (x^2 + sign y^2)."""
    x = np.linspace(-size / 2, size / 2, n + 1)
    X, Y = np.meshgrid(x, x)
    V = np.stack([X.ravel(), Y.ravel(), k * (X.ravel() ** 2 + sign * Y.ravel() ** 2)], axis=1)
    return as_kind(V, grid_quads(n, n), kind, seed=seed)


def rotation(q):
    """3x3 rotation of the (not necessarily unit) quaternion q."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def similarity_error(a, b):
    """Max distance between ``a`` and the best ``s R b + t`` (R a rotation), relative to a's size.

    Returns ``(relative error, s, det)``; ``det`` is -1 if only a mirror image fits.
    """
    a0, b0 = a - a.mean(axis=0), b - b.mean(axis=0)
    u, sig, vt = np.linalg.svd(b0.T @ a0)
    R = u @ vt  # b0 @ R ~ a0 / s
    s = sig.sum() / np.sum(b0 * b0)
    size = np.linalg.norm(np.ptp(a, axis=0))
    return float(np.linalg.norm(a0 - s * b0 @ R, axis=1).max() / size), float(s), float(np.sign(np.linalg.det(R)))


meshes = st.builds(curved_grid, kinds, curvatures, st.sampled_from([1, -1]), seed=st.integers(0, 3))
quaternions = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1)


def moved(mesh, q, shift, scale):
    return SurfaceMesh(scale * mesh.vertices @ rotation(q).T + np.asarray(shift), mesh.triangles, mesh.quads)


@SETTINGS
@given(mesh=meshes, q=quaternions, shift=st.lists(st.floats(-1e4, 1e4), min_size=3, max_size=3),
       scale=st.floats(1e-2, 1e2), mode=st.sampled_from(["fast", "paper"]))
def test_rigid_motion_and_scaling_only_move_the_blank(mesh, q, shift, scale, mode):
    r0, r1 = flatten(mesh, mode=mode), flatten(moved(mesh, q, shift, scale), mode=mode)
    err, s, det = similarity_error(r1.uv, r0.uv)
    assert det == 1.0  # a proper motion of the input never mirrors the blank
    assert err < POSITION_REL
    assert s == pytest.approx(scale, rel=POSITION_REL)
    assert r1.converged and r0.converged
    if mode == "paper":  # the same iteration, step for step
        assert r1.iterations == r0.iterations
        # steps are relative to the part size: round-off makes them differ by ~1e-15
        np.testing.assert_allclose(r1.history, r0.history, rtol=1e-9, atol=1e-12)
    assert r1.metrics["area_3d"] == pytest.approx(scale**2 * r0.metrics["area_3d"], rel=1e-12)
    for key in ("d_area", "edge_rms", "max_area_strain"):  # dimensionless: unchanged
        assert r1.metrics[key] == pytest.approx(r0.metrics[key], rel=1e-3, abs=1e-9)


@pytest.mark.parametrize("quat", [[1, 0, 0, 1], [0.3, -0.5, 0.2, 0.9], [0, 0, 1, 0.2]])
def test_fast_mode_steps_are_orientation_free(quat):
    """The fast mode's K is only a preconditioner without the exact rotation mode; the pins
    are chosen and oriented with the part, so even its steps are rotation covariant."""
    mesh = curved_grid("quad", 0.004, 1)
    r0 = flatten(mesh, mode="fast")
    r1 = flatten(moved(mesh, quat, [3, -2, 7], 1.0), mode="fast")
    assert r1.iterations == r0.iterations
    assert np.allclose(r1.history, r0.history, rtol=1e-7, atol=1e-12)


@SETTINGS
@given(mesh=meshes, seed=st.integers(0, 2**32 - 1), rotate_corners=st.booleans())
def test_renumbering_permutes_the_result(mesh, seed, rotate_corners):
    rng = np.random.default_rng(seed)
    n = mesh.n_vertices
    perm = rng.permutation(n)  # new vertex i is old vertex perm[i]
    new_id = np.empty(n, dtype=np.int64)
    new_id[perm] = np.arange(n)

    def shuffle(el):
        el = new_id[el][rng.permutation(len(el))]
        if rotate_corners and len(el):  # start every element at a random corner, same cyclic order
            k = rng.integers(0, el.shape[1], len(el))
            el = np.take_along_axis(el, (k[:, None] + np.arange(el.shape[1])) % el.shape[1], axis=1)
        return el

    renumbered = SurfaceMesh(mesh.vertices[perm], shuffle(mesh.triangles), shuffle(mesh.quads))
    r0, r1 = flatten(mesh), flatten(renumbered)
    err, s, det = similarity_error(r1.uv[new_id], r0.uv)
    assert det == 1.0
    assert err < POSITION_REL
    assert s == pytest.approx(1.0, rel=POSITION_REL)
    assert r1.metrics["area_2d"] == pytest.approx(r0.metrics["area_2d"], rel=POSITION_REL)


@settings(max_examples=15, deadline=None, derandomize=True, database=None)
@given(mesh=meshes, init=st.sampled_from(["auto", "lscm", "floater"]), nu=st.sampled_from([0.0, 0.3, 0.45]))
def test_results_are_bit_identical_between_runs(mesh, init, nu):
    a, b = flatten(mesh, init=init, nu=nu), flatten(mesh, init=init, nu=nu)
    assert np.array_equal(a.uv, b.uv, equal_nan=True)
    assert a.iterations == b.iterations and a.history == b.history
    assert np.array_equal(a.area_strain, b.area_strain)
    assert {k: v for k, v in a.metrics.items() if k != "loops"} == {k: v for k, v in b.metrics.items() if k != "loops"}
