"""The one weld of every front end (rreo_core.weld): classes of merged points, collapsed elements."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from rreo_core.errors import MeshError
from rreo_core.weld import Weld, close_pairs, drop_collapsed, unique_rows, weld_points


def brute_force_classes(points, tol, groups=None, pairs=None):
    """Labels of the connected components of "closer than tol (other group) or paired"."""
    p = np.asarray(points, dtype=float)
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    adj = d <= tol
    if groups is not None:
        adj &= groups[:, None] != groups[None, :]  # points of one group never merge directly
    if pairs is not None and len(pairs):
        adj[pairs[:, 0], pairs[:, 1]] = adj[pairs[:, 1], pairs[:, 0]] = True
    return connected_components(sp.csr_matrix(adj), directed=False)[1]


def assert_same_partition(index, labels):
    """index and labels group the points the same way."""
    pairs = np.unique(np.stack([index, labels], axis=1), axis=0)
    assert len(pairs) == len(np.unique(index)) == len(np.unique(labels))


def assert_first_occurrence_numbering(w: Weld):
    n = len(w.index)
    first = np.full(w.n_nodes, n)
    np.minimum.at(first, w.index, np.arange(n))
    np.testing.assert_array_equal(first, w.first)
    assert np.all(np.diff(w.first) > 0)  # nodes numbered in order of their first point


@pytest.mark.parametrize("exact", [True, False])
def test_weld_points_is_the_transitive_closure_of_close_pairs(exact):
    rng = np.random.default_rng(3)
    for _ in range(30):
        n = int(rng.integers(2, 120))
        p = rng.integers(0, 5, (n, 3)).astype(float)
        p += rng.normal(scale=1e-10, size=p.shape) * (rng.random((n, 1)) < 0.5)
        p[rng.random(n) < 0.3] += 0.4e-9  # chains: steps below the tolerance
        w = weld_points(p, 1e-9, exact=exact)
        assert_same_partition(w.index, brute_force_classes(p, 1e-9))
        assert_first_occurrence_numbering(w)


def test_groups_keep_points_of_one_face_apart_but_they_meet_through_another():
    # 0 and 1 are the two sides of a cut seam (equal, one face); 2 belongs to the next face
    p = np.array([[0, 0, 0], [0, 0, 0], [1, 0, 0], [5, 5, 5]], dtype=float)
    w = weld_points(p, 1e-9, groups=np.array([0, 0, 1, 1]), exact=False)
    assert w.index.tolist() == [0, 1, 2, 3]
    w = weld_points(np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0]], float), 1e-9, groups=np.array([0, 0, 1]), exact=False)
    assert w.index.tolist() == [0, 0, 0]  # the slit's end: both sides meet the other face's node
    rng = np.random.default_rng(5)
    for _ in range(20):
        n = int(rng.integers(2, 80))
        p = rng.integers(0, 3, (n, 3)).astype(float)
        g = rng.integers(0, 3, n)
        w = weld_points(p, 1e-9, groups=g, exact=False)
        assert_same_partition(w.index, brute_force_classes(p, 1e-9, groups=g))
        assert_first_occurrence_numbering(w)


def test_known_pairs_merge_whatever_their_distance_and_nothing_else_without_tolerance():
    p = np.array([[0, 0, 0], [9, 9, 9], [0, 0, 0], [3, 3, 3]], dtype=float)
    w = weld_points(p, 0.0, pairs=[[1, 3]], exact=False)
    assert w.index.tolist() == [0, 1, 2, 1]  # equal points 0 and 2 are not paired: kept apart
    w = weld_points(p, 0.0, pairs=[[1, 3]])
    assert w.index.tolist() == [0, 1, 0, 1]  # exact=True merges equal points first


def test_exact_duplicates_merge_with_zero_tolerance_and_signed_zeros_are_equal():
    p = np.array([[0.0, 1, 2], [-0.0, 1, 2], [0, 1, 2 + 1e-15]])
    assert weld_points(p, 0.0).index.tolist() == [0, 0, 1]
    assert weld_points(p, 1e-12).index.tolist() == [0, 0, 0]


def test_mean_is_the_centroid_of_each_node():
    p = np.array([[0, 0, 0], [2, 0, 0], [10, 0, 0], [0, 2, 0]], dtype=float)
    w = weld_points(p, 0.0, pairs=[[0, 1], [1, 3]], exact=False)
    np.testing.assert_allclose(w.mean(p), [[2 / 3, 2 / 3, 0], [10, 0, 0]])


def test_drop_collapsed_renumbers_and_drops_elements_repeating_a_node():
    index = np.array([0, 1, 1, 2, 3])
    el, kept = drop_collapsed([[0, 1, 3], [0, 1, 2], [4, 3, 0]], index)
    assert el.tolist() == [[0, 1, 2], [3, 2, 0]]
    assert kept.tolist() == [True, False, True]
    q, kq = drop_collapsed(np.zeros((0, 4), dtype=np.int64), index)
    assert q.shape == (0, 4) and kq.shape == (0,)


def test_close_pairs_and_bad_tolerances():
    assert close_pairs(np.zeros((1, 3)), 1.0).shape == (0, 2)
    assert close_pairs([[0, 0], [0, 0.5], [3, 0]], 0.6).tolist() == [[0, 1]]
    for bad in (-1.0, np.nan, np.inf):
        with pytest.raises(MeshError, match="weld tolerance"):
            weld_points(np.zeros((3, 3)), bad)
    with pytest.raises(MeshError, match="exact=False"):
        weld_points(np.zeros((3, 3)), 0.0, groups=[0, 1, 2])


def test_unique_rows_is_numpys_unique_rows():
    """The lexsort behind the exact-duplicate pass groups and orders rows as
    ``np.unique(axis=0)`` does, signed zeros and repeated rows included."""
    rng = np.random.default_rng(4)
    for _ in range(200):
        x = rng.integers(-3, 3, (int(rng.integers(1, 60)), 3)) * rng.choice([1.0, 0.5, -0.0], 3)
        x[rng.random(len(x)) < 0.2] = -0.0
        u_ref, inv_ref = np.unique(x, axis=0, return_inverse=True)
        u, inv = unique_rows(x)
        np.testing.assert_array_equal(u, u_ref)
        np.testing.assert_array_equal(inv, inv_ref.ravel())
