"""Hostile input to the Python API (issue 18, item 12): every case is a typed error, a subclass of
ValueError as the README promises, with a message that says what was expected."""

from __future__ import annotations

import numpy as np
import pytest

import rreo_core as rr
from rreo_core.errors import InputError, MeshError

SQUARE = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]


@pytest.mark.parametrize(
    "vertices, match",
    [
        ([[0, 0, 0j], [1, 0, 0], [1, 1, 0], [0, 1, 0]], "real numbers, got complex"),
        ([[0, 0, 0], [1, 0], [1, 1, 0], [0, 1, 0]], "rectangular array"),
        ([["0", "0", "0"]] * 4, "real numbers, got strings"),
        ([[True, False, True]] * 4, "real numbers, got booleans"),
        ([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, None]], "real numbers"),
    ],
)
def test_vertices_that_are_not_real_coordinates_are_refused(vertices, match):
    with pytest.raises(MeshError, match=match):
        rr.SurfaceMesh(vertices, quads=[[0, 1, 2, 3]])


@pytest.mark.parametrize(
    "quads, match",
    [
        ([[0, 1, 2, 3j]], "integer vertex indices, got complex"),
        (np.array([[True, False, True, False]]), "integer vertex indices, got booleans"),
        ([[0, 1, 2], [0, 1, 2, 3]], "rectangular array"),
        ([[0, 1, 2, 3.5]], "integer vertex indices"),
    ],
)
def test_elements_that_are_not_vertex_indices_are_refused(quads, match):
    with pytest.raises(MeshError, match=match):
        rr.SurfaceMesh(SQUARE, quads=quads)


def test_errors_are_value_errors():
    assert issubclass(MeshError, ValueError) and issubclass(InputError, ValueError)


def square_mesh():
    return rr.SurfaceMesh(SQUARE, quads=[[0, 1, 2, 3]])


@pytest.mark.parametrize(
    "uv, match",
    [
        (np.zeros((3, 2)), r"must be \(4, 2\)"),
        (np.zeros((4, 3)), r"must be \(4, 2\)"),
        (np.array(SQUARE)[:, :2] * (1 + 0j), "real numbers"),
        (np.where(np.eye(4, 2, dtype=bool), np.nan, np.array(SQUARE)[:, :2]), "not finite"),
    ],
)
def test_outline_refuses_bad_or_folded_uv(uv, match):
    with pytest.raises(InputError, match=match):
        rr.outline(square_mesh(), uv)


def two_squares():
    V = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 0], [2, 1, 0]]
    return rr.SurfaceMesh(V, quads=[[0, 1, 4, 3], [1, 2, 5, 4]])


def test_outline_refuses_a_folded_map_and_gives_it_on_request():
    m = two_squares()
    uv = m.vertices[:, :2].copy()
    uv[[2, 5], 0] = 0.5  # the second square folds back over the first
    with pytest.raises(InputError, match="folds 1 of 2 elements"):
        rr.outline(m, uv)
    loops = rr.outline(m, uv, allow_folded=True)
    assert len(loops.loops) == 1


def test_outline_of_a_mirror_image_is_its_outline():
    m = two_squares()
    o = rr.outline(m, m.vertices[:, :2] * [-1, 1])
    assert o.area == pytest.approx(2.0) and o.loops[0].signed_area > 0


def test_outline_allows_nan_at_unused_vertices():
    m = rr.SurfaceMesh(SQUARE + [[5, 5, 5]], quads=[[0, 1, 2, 3]])
    uv = np.vstack([np.array(SQUARE, dtype=float)[:, :2], [[np.nan, np.nan]]])
    assert rr.outline(m, uv).area == pytest.approx(1.0)
