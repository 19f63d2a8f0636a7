"""Mesh defects (folds, needles, near-zero elements), tubes, the robust strain maximum, memory."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from surfaces import cylinder_patch, saddle, spherical_cap

from rreo_core.errors import MemoryLimitError
from rreo_core.mesh import SurfaceMesh
from rreo_core.memory import check_memory, memory_guard
from rreo_core.meshcheck import (FOLD_DIHEDRAL_DEG, closure_ratio, dihedral_angles, is_tube, mesh_defects)
from rreo_core.metrics import ROBUST_MIN_AREA_FRACTION, distortion, robust_max_abs
from rreo_core.outline import outline
from rreo_core.quality import certify
from rreo_core.solver import flatten


def plane(n=8):
    x = np.linspace(0.0, 10.0, n + 1)
    X, Y = np.meshgrid(x, x)
    V = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], axis=1)
    ids = np.arange(V.shape[0]).reshape(n + 1, n + 1)
    q = np.stack([ids[:-1, :-1], ids[:-1, 1:], ids[1:, 1:], ids[1:, :-1]], axis=-1).reshape(-1, 4)
    return SurfaceMesh(V, quads=q).triangulated(), ids


def tube(n=48, k=6, r=10.0, h=40.0, turn=2 * np.pi):
    closed = np.isclose(turn, 2 * np.pi)
    th = np.linspace(0, turn, n, endpoint=not closed)
    T, Z = np.meshgrid(th, np.linspace(0, h, k + 1), indexing="ij")
    v = np.stack([r * np.cos(T.ravel()), r * np.sin(T.ravel()), Z.ravel()], axis=1)
    vid = np.arange(v.shape[0]).reshape(n, k + 1)
    nxt = np.roll(vid, -1, axis=0) if closed else vid[1:]
    cur = vid if closed else vid[:-1]
    q = np.stack([cur[:, :-1], nxt[:, :-1], nxt[:, 1:], cur[:, 1:]], axis=-1).reshape(-1, 4)
    return SurfaceMesh(v, quads=q)


# ----------------------------------------------------------------------------- defects
def test_smooth_surfaces_have_no_defects():
    for m in (cylinder_patch("tri")[0], spherical_cap(), saddle("quad")):
        d = mesh_defects(m)
        assert d.ok and d.describe() == ""
        assert 0 <= d.max_dihedral_deg < 20


def test_dihedral_angle_is_the_bend_between_neighbours():
    # two triangles on a hinge, bent by a known angle
    for bend in (0.0, 30.0, 90.0, 150.0):
        a = np.radians(bend)
        v = [[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -np.cos(a), np.sin(a)]]
        m = SurfaceMesh(v, [[0, 1, 2], [1, 0, 3]])
        _, ang, _, _ = dihedral_angles(m)
        assert ang == pytest.approx([bend], abs=1e-9)
        assert (len(mesh_defects(m).folded_edges) == 1) == (bend > FOLD_DIHEDRAL_DEG)


def test_fold_of_a_vertex_pushed_through_its_neighbours_is_found_and_blamed_on_the_mesh():
    m, ids = plane()
    v = m.vertices.copy()
    c = ids[4, 4]
    v[c, :2] += [2.6, 2.6]  # past its neighbours: its fan lies folded back over them
    m = SurfaceMesh(v, m.triangles)
    d = mesh_defects(m)
    assert len(d.folded_edges) > 0 and d.max_dihedral_deg > 170
    assert d.folded[np.any(m.triangles == c, axis=1)].any()
    r = flatten(m, max_iter=30)
    cert = certify(m, r.uv, outline(m, r.uv, allow_folded=True), r)
    assert not cert.checks["no_flipped_elements"][0]
    msg = cert.checks["no_flipped_elements"][1]
    assert "a defect of the 3D mesh, not of the surface" in msg and "folded edges" in msg
    assert "non-developable" not in msg


def test_needles_and_near_zero_elements():
    m, ids = plane()
    v = m.vertices.copy()
    # a vertex moved almost onto the opposite edge of its triangles makes needles, one onto it
    # a near-zero pair
    v[ids[2, 2], 1] = v[ids[1, 2], 1] + 1e-9
    d = mesh_defects(SurfaceMesh(v, m.triangles))
    assert d.tiny.any() or d.needles.any()
    assert not d.ok
    assert set(d.to_dict()) == {"folded_edges", "needles", "near_zero", "max_dihedral_deg", "fold_limit_deg"}


def test_edge_mask_leaves_sharp_edges_between_faces_alone():
    # an L of two flat faces at 150 degrees: a fold for a mesh file, not when the edge is a face edge
    a = np.radians(150.0)
    v = [[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -np.cos(a), np.sin(a)]]
    m = SurfaceMesh(v, [[0, 1, 2], [1, 0, 3]])
    face = np.array([0, 1])
    assert not mesh_defects(m).ok
    assert mesh_defects(m, edge_mask=lambda x, y: face[x] == face[y]).ok


# ----------------------------------------------------------------------------- tubes
def test_tube_is_told_from_open_bands_and_nearly_closed_surfaces():
    assert is_tube(tube()) and closure_ratio(tube()) < 1e-9
    assert not is_tube(tube(turn=np.pi))  # a half cylinder develops
    assert closure_ratio(tube(turn=np.pi)) == pytest.approx(2 / np.pi, rel=0.02)
    assert not is_tube(plane()[0]) and closure_ratio(plane()[0]) == pytest.approx(1.0)
    assert not is_tube(spherical_cap())  # one loop


def test_tube_is_the_headline_of_its_certificate():
    m = tube()
    r = flatten(m, max_iter=20)
    cert = certify(m, r.uv, outline(m, r.uv, allow_folded=True), r)
    assert not cert.ok
    assert cert.failures[0].startswith("the surface is a tube (a closed band with 2 boundary loops)")


# ----------------------------------------------------------------------------- robust strain
def test_robust_max_leaves_out_elements_without_area():
    strain = np.array([0.01, -0.03, 0.02, 5.0])
    area = np.array([1.0, 2.0, 1.5, ROBUST_MIN_AREA_FRACTION * 0.5 * 1.5])
    assert robust_max_abs(strain, area) == pytest.approx(0.03)
    # a peak on ordinary elements is kept, whatever its size
    assert robust_max_abs([0.01, 0.4, 0.02], [1.0, 1.0, 1.0]) == pytest.approx(0.4)
    assert robust_max_abs([], []) == 0.0


def test_distortion_reports_robust_and_raw_maxima():
    m, ids = plane()
    uv = m.vertices[:, :2].copy()
    d = distortion(m, uv)
    assert d["max_area_strain"] == pytest.approx(0.0, abs=1e-12) and d["max_area_strain_raw"] == pytest.approx(0.0, abs=1e-12)
    # a sliver: one vertex almost on the opposite edge in 3D, restored in the blank
    v = m.vertices.copy()
    k = ids[3, 3]
    v[k, 0] = v[ids[3, 2], 0] + 1e-4
    m2 = SurfaceMesh(v, m.triangles)
    d2 = distortion(m2, uv)
    a3 = np.concatenate(m2.element_areas())
    assert d2["max_area_strain_raw"] > 100  # the sliver's area grows by orders of magnitude
    assert d2["max_area_strain"] < d2["max_area_strain_raw"]
    assert d2["max_area_strain"] == pytest.approx(robust_max_abs(
        (np.concatenate([_flat_areas(m2, uv)]) - a3) / a3, a3))


def _flat_areas(m, uv):
    t = m.triangles
    e1, e2 = uv[t[:, 1]] - uv[t[:, 0]], uv[t[:, 2]] - uv[t[:, 0]]
    return 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


# ----------------------------------------------------------------------------- memory
def test_check_memory_names_the_elements_and_the_setting():
    check_memory(1000, 10_000, "flattening", available=1_000_000)
    with pytest.raises(MemoryLimitError, match=r"not enough memory for 2000000 elements: flattening needs about "
                                                r"12 GB, 1 GB are available; use --linear-deflection or --size"):
        check_memory(2e6, 12_000_000_000, "flattening", available=1_000_000_000)


class CholmodOutOfMemoryError(Exception):
    """Stands for scikit-sparse's exception of that name (matched by name, not imported)."""


@pytest.mark.parametrize("exc", [MemoryError(), SystemError("gstrf was called with invalid arguments"),
                                 CholmodOutOfMemoryError("CHOLMOD out of memory")])
def test_allocation_failures_of_solvers_become_memory_limit_errors(exc):
    with pytest.raises(MemoryLimitError, match="not enough memory for 123 elements: use --linear-deflection"):
        with memory_guard(123):
            raise exc
    with pytest.raises(ZeroDivisionError):  # anything else passes unchanged
        with memory_guard(1):
            raise ZeroDivisionError


def test_a_solve_that_runs_out_of_address_space_is_a_memory_limit_error(tmp_path):
    # a real allocation failure: the address space of a child process capped below the solve's need
    code = textwrap.dedent(
        """
        import resource, sys
        sys.path[:0] = ["tests", "."]
        import numpy as np, scipy.sparse.linalg  # noqa: F401  (imported before the cap)
        from surfaces import saddle
        from rreo_core.blank import develop
        from rreo_core.errors import MemoryLimitError
        m = saddle("tri", n=200)
        cur = int(open("/proc/self/statm").read().split()[0]) * resource.getpagesize()
        resource.setrlimit(resource.RLIMIT_AS, (cur + 60_000_000, resource.RLIM_INFINITY))
        try:
            develop([m], force=True)
        except MemoryLimitError as e:
            print("LIMIT", e)
        except MemoryError:
            print("PLAIN")
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    # the failure is either inside the solver (translated) or before it (numpy's own MemoryError,
    # which the CLI reports as exit 2 too); a solver's failure must never leak as anything else
    assert out.stdout.startswith(("LIMIT not enough memory for", "PLAIN")), out.stdout
