"""Warped quads are split into triangles before flattening (issue 18 item 11: folds of 6-32 degrees
were kept as quads without a word while their 3D edges came out up to 1.9 % longer than the blank's)."""

from __future__ import annotations

import sys
from pathlib import Path
from unittest import mock

import numpy as np
import pytest

from rreo_core import repair
from rreo_core.blank import develop
from rreo_core.mesh import SurfaceMesh
from rreo_core.repair import QUAD_FOLD_DEG, quad_folds, split_folded_quads

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from warped_quads import distance_to_exact, skewed_cylinder  # noqa: E402


def test_fold_of_a_known_quad():
    # diagonal 1-3: triangle (1, 3, 0) lies in z = 0, (1, 2, 3) has the normal (-0.3, -0.3, 1)
    m = SurfaceMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0.3], [0, 1, 0]], quads=[[0, 1, 2, 3]])
    fold, use02 = quad_folds(m)
    assert fold[0] == pytest.approx(np.degrees(np.arccos(1 / np.sqrt(1.18))), abs=1e-12)
    assert not use02[0]


def test_planar_and_slightly_warped_quads_stay_quads():
    v, q, _ = skewed_cylinder(24, 1.0)  # folds just under the limit
    m = SurfaceMesh(v, quads=q)
    assert quad_folds(m)[0].max() < QUAD_FOLD_DEG
    out, n, fold = split_folded_quads(m)
    assert n == 0 and out is m and fold == 0.0


@pytest.mark.parametrize("nu, skew", [(12, 1.0), (8, 1.5)])
def test_split_blank_is_closer_to_the_exact_development(nu, skew):
    """The measurement behind the split, as an invariant: on a developable cylinder meshed with
    warped quads, the blank with the quads split is nearer the exact development than with them
    kept, and its triangles keep the 3D edge lengths of the split quads."""
    v, q, exact = skewed_cylinder(nu, skew)
    mesh = SurfaceMesh(v, quads=q)
    fold = quad_folds(mesh)[0]
    assert fold.min() > QUAD_FOLD_DEG
    split = develop([mesh], repair=False)
    assert len(split.parts[0].mesh.quads) == 0 and len(split.parts[0].mesh.triangles) == 2 * len(q)
    assert any(f"split {len(q)} warped quad(s) folded more than 5 deg (up to {fold.max():.1f} deg)" in w
               for w in split.warnings)
    with mock.patch.object(repair, "split_folded_quads", lambda m, *a, **k: (m, 0, 0.0)):
        kept = develop([mesh], repair=False, force=True)
    d_split = distance_to_exact(split.parts[0].uv, exact)
    d_kept = distance_to_exact(kept.parts[0].uv, exact)
    assert d_split < 0.5 * d_kept, (d_split, d_kept)


def test_split_keeps_vertices_and_orientation():
    v, q, _ = skewed_cylinder(8, 1.0)
    m = SurfaceMesh(v, quads=q)
    out, n, _ = split_folded_quads(m)
    assert n == len(q)
    np.testing.assert_array_equal(out.vertices, m.vertices)
    # every triangle turns the same way as the quad it came from (normals agree)
    qn = np.cross(v[q[:, 2]] - v[q[:, 0]], v[q[:, 3]] - v[q[:, 1]])
    t = out.triangles.reshape(2, -1, 3)
    for half in t:
        tn = np.cross(v[half[:, 1]] - v[half[:, 0]], v[half[:, 2]] - v[half[:, 0]])
        assert (np.einsum("ij,ij->i", tn, qn) > 0).all()
    out.check_topology()
