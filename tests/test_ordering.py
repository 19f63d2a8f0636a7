"""Nested-dissection node ordering (rreo_core.numerics.ordering) and its use in the solver."""

import numpy as np
import pytest
import scipy.sparse as sp

from rreo_core import flatten, solver
from rreo_core.numerics import linalg
from rreo_core.numerics.ordering import nested_dissection
from surfaces import saddle, spherical_cap


def _grid_graph(n):
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0))
    xy = np.stack([x.ravel(), y.ravel()], 1)
    ids = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    pairs = np.concatenate([
        np.stack([ids[:, :-1].ravel(), ids[:, 1:].ravel()], 1),
        np.stack([ids[:-1, :].ravel(), ids[1:, :].ravel()], 1),
        np.stack([ids[:-1, :-1].ravel(), ids[1:, 1:].ravel()], 1),  # triangulated
    ])
    return xy, pairs


def test_is_a_permutation_also_with_duplicates_and_reversed_pairs():
    xy, pairs = _grid_graph(40)
    pairs = np.concatenate([pairs, pairs[:, ::-1], pairs[:100]])
    p = nested_dissection(xy, pairs)
    assert np.array_equal(np.sort(p), np.arange(len(xy)))
    assert np.array_equal(nested_dissection(xy[:10], pairs[:0]), np.arange(10))  # tiny


def test_separators_come_last_the_top_cut_splits_the_grid():
    # the last vertices in the order are the top separator: a line across the grid,
    # and the first half of the rest lies on one side of it
    n = 64
    xy, pairs = _grid_graph(n)
    p = nested_dissection(xy, pairs)
    top = p[-(n + 1):]
    assert np.ptp(xy[top, 0]) == 0 or np.ptp(xy[top, 1]) == 0  # one grid line
    axis = 0 if np.ptp(xy[top, 0]) == 0 else 1
    line = xy[top[0], axis]
    pos = np.empty(len(p), dtype=int)
    pos[p] = np.arange(len(p))
    below = pos[xy[:, axis] < line]
    above = pos[xy[:, axis] > line]
    assert min(len(below), len(above)) > 0.4 * len(p)  # balanced halves
    assert below.max() < above.min() or above.max() < below.min()  # one half, then the other


def test_the_cuts_halve_a_graded_mesh_by_vertex_count():
    """On a grid graded towards one side (x = t^3) the top cut still leaves as many vertices
    on each side: it is at the median vertex column, not at the middle of the bounding box
    (where 79 % of the vertices would be on one side)."""
    n = 64
    xy, pairs = _grid_graph(n)
    xy = xy.copy()
    xy[:, 0] = 2 * n * (xy[:, 0] / n) ** 3  # the long, graded side: the top cut is a column
    p = nested_dissection(xy, pairs)
    top = p[-(n + 1):]
    assert np.ptp(xy[top, 0]) == 0
    col = xy[top[0], 0]
    others = np.setdiff1d(np.arange(len(xy)), top)
    assert abs(np.mean(xy[others, 0] < col) - 0.5) < 0.02
    assert col < 0.3 * n  # far left of the middle of the box, 64


@pytest.mark.skipif(linalg.backend_name() != "cholmod", reason="needs scikit-sparse (CHOLMOD) for nnz(L)")
def test_less_fill_than_amd_on_a_grid_laplacian():
    from sksparse.cholmod import cholesky

    n = 150
    xy, pairs = _grid_graph(n)
    N = len(xy)
    A = sp.coo_matrix((-np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(N, N))
    A = (A + A.T).tocsc()
    A = (A + sp.diags(1.0 - np.asarray(A.sum(axis=1)).ravel())).tocsc()
    p = nested_dissection(xy, pairs)
    nd = cholesky(sp.csc_matrix(A[p][:, p]), ordering_method="natural").L().nnz
    amd = cholesky(A, ordering_method="amd").L().nnz
    assert nd < amd


@pytest.mark.parametrize("kind", ["tri", "mixed"])
def test_solver_gives_the_same_blank_with_and_without_the_ordering(monkeypatch, kind):
    mesh = saddle(kind, n=145)  # above ND_MIN_VERTICES
    assert mesh.n_vertices >= solver.ND_MIN_VERTICES
    a = flatten(mesh)
    monkeypatch.setattr(solver, "ND_MIN_VERTICES", 10**12)
    b = flatten(mesh)
    assert a.converged and b.converged
    assert abs(a.iterations - b.iterations) <= 1
    scale = np.sqrt(mesh.area())
    assert np.max(np.abs(a.uv - b.uv)) < 1e-7 * scale
    assert "ordering" in a.timings  # every backend factorises in that order
    assert "ordering" not in b.timings
