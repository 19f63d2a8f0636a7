"""The default tessellation of CAD faces: sized to the outline tolerance and the part, capped, fits in memory."""

import os

import numpy as np
import pytest

from rreo_core.cad.defaults import (ACCURACY_RELATIVE, DEFAULT_ACCURACY_MM, DEFAULT_MAX_ELEMENTS,
                                    LENGTH_ERROR_PER_DEFLECTION, capped_deflection, default_deflection,
                                    deflection_for_elements, predicted_elements)
from rreo_core.errors import MemoryLimitError
from rreo_core.options import DEFAULTS

REAL = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "real"))
IGES = os.path.join(REAL, "occt-testdata__PRO20359-L12.igs")
NOSE = os.path.join(REAL, "ansys-example-data__race_car_nose.stp")


def test_default_deflection_follows_the_accuracy_target():
    assert DEFAULTS.max_elements == DEFAULT_MAX_ELEMENTS
    diags = np.geomspace(1.0, 1e5, 40)
    d = np.array([default_deflection(x) for x in diags])
    assert np.all(np.diff(d) >= 0)  # a bigger part never gets a finer default
    target = np.maximum(DEFAULT_ACCURACY_MM, ACCURACY_RELATIVE * diags)
    assert d * LENGTH_ERROR_PER_DEFLECTION == pytest.approx(np.maximum(target, 0.001 * LENGTH_ERROR_PER_DEFLECTION))
    # a 46 m fuselage is meshed for 0.46 mm, a 1.5 m flange still for its 0.015 mm
    assert default_deflection(46000.0) > 30 * default_deflection(1458.0) / 1.5 / 10
    assert default_deflection(46000.0) == pytest.approx(0.46 / LENGTH_ERROR_PER_DEFLECTION)
    # a given outline tolerance moves it
    assert default_deflection(100.0, tolerance=0.1) == pytest.approx(10 * default_deflection(100.0))


def test_cap_law():
    n_t, d_t = 9654, 0.1
    assert predicted_elements(n_t, d_t, 0.01) == pytest.approx(96540)
    assert deflection_for_elements(n_t, d_t, 96540) == pytest.approx(0.01)
    d = capped_deflection(0.01, n_t, d_t, max_elements=20_000)
    assert predicted_elements(n_t, d_t, d) == pytest.approx(20_000)
    assert capped_deflection(0.01, n_t, d_t, max_elements=1e6) == 0.01  # under the cap: unchanged



def test_freecad_differs_from_the_command_line_only_by_the_preview_element_cap():
    """The same meshing rule in every front end; FreeCAD's FlatBlank only starts with a smaller cap."""
    import argparse

    from freecad_workbench.parameters import INTERACTIVE_DEFAULTS, PARAMETERS
    from rreo_core.cad.defaults import PREVIEW_ELEMENTS
    from rreo_core.cli import add_flatten_arguments, options_from_args
    from rreo_core.options import FlattenOptions, freecad_fields

    assert INTERACTIVE_DEFAULTS == {"max_elements": PREVIEW_ELEMENTS}
    assert PREVIEW_ELEMENTS < DEFAULT_MAX_ELEMENTS
    props = dict(freecad_fields())
    for p in PARAMETERS:  # one per FlatBlank parameter
        if p.field is None:
            continue
        field = next(f for f in props if f.name == p.field)
        default = PREVIEW_ELEMENTS if p.field == "max_elements" else field.default
        assert p.default == props[field].to_property(default), p.name
    tip = next(p.tooltip for p in PARAMETERS if p.field == "max_elements")
    assert f"{PREVIEW_ELEMENTS} here" in tip and f"{DEFAULT_MAX_ELEMENTS} on the command line" in tip
    # the command line and CadQuery keep the contract's cap (CadQuery's keywords default to the contract)
    parser = argparse.ArgumentParser()
    add_flatten_arguments(parser)
    assert options_from_args(parser.parse_args([])).max_elements == DEFAULT_MAX_ELEMENTS
    assert FlattenOptions().max_elements == DEFAULT_MAX_ELEMENTS

cad = pytest.importorskip("rreo_core.cad")
needs_files = pytest.mark.skipif(not os.path.exists(IGES), reason="real CAD files of ../shared are absent")
pytest.importorskip("OCP")


@needs_files
def test_default_tessellation_gives_a_blank_accurate_to_the_outline_tolerance():
    # the blank of the default mesh against one of a mesh 4 times finer: loops and area agree
    shape = cad.load_shape(IGES)
    meshes, info = cad.mesh_faces(shape)
    assert info["deflection_rule"] == "accuracy"
    assert info["linear_deflection"] == pytest.approx(default_deflection(info["diagonal"]))
    fine, _ = cad.mesh_faces(shape, linear_deflection=info["linear_deflection"] / 4)
    b, bf = cad.develop_cad_meshes(meshes), cad.develop_cad_meshes(fine)
    length = [sum(lp.length for lp in x.outline.loops) for x in (b, bf)]
    assert abs(length[0] - length[1]) < DEFAULT_ACCURACY_MM
    assert b.metrics["blank_area"] == pytest.approx(bf.metrics["blank_area"], rel=1e-5)
    # the trial's prediction errs on the safe side (more elements), within a factor of three
    assert 0.8 < info["predicted_elements"] / info["n_triangles"] < 3.0


@needs_files
def test_element_cap_coarsens_the_default_and_an_explicit_deflection_is_not_capped():
    shape = cad.load_shape(NOSE)
    _, free = cad.mesh_faces(shape, [1])
    _, capped = cad.mesh_faces(shape, [1], max_elements=3000)
    assert free["n_triangles"] > 6000
    assert capped["deflection_rule"] == "element cap"
    assert capped["linear_deflection"] > free["linear_deflection"]
    assert capped["n_triangles"] < 2 * 3000
    _, given = cad.mesh_faces(shape, [1], linear_deflection=free["linear_deflection"], max_elements=3000)
    assert given["deflection_rule"] == "given"
    assert given["n_triangles"] == free["n_triangles"]


@needs_files
def test_a_deflection_that_would_not_fit_in_memory_is_refused_before_meshing(capsys, tmp_path):
    from rreo_core import memory
    from rreo_core.cli import main

    avail = memory.available_bytes()
    if avail is None:
        pytest.skip("available memory unknown here")
    shape = cad.load_shape(IGES)
    _, info = cad.mesh_faces(shape, linear_deflection=0.05)
    # a deflection whose predicted mesh needs ten times the memory there is
    d = 0.05 * info["n_triangles"] * memory.MESH_BYTES_PER_ELEMENT / (10 * avail)
    with pytest.raises(MemoryLimitError, match="not enough memory for .* elements: meshing needs about"):
        cad.mesh_faces(shape, linear_deflection=d)
    out = tmp_path / "b.dxf"
    assert main(["flatten", IGES, "-o", str(out), "--linear-deflection", f"{d:.3g}", "--quiet"]) == 2
    assert not out.exists()
    err = capsys.readouterr().err.strip()
    assert err.startswith("rreo: error: not enough memory for ") and "--linear-deflection" in err
    assert len(err.splitlines()) == 1


@needs_files
def test_default_tessellation_is_free_of_folds_inside_faces():
    from rreo_core.cad.defaults import FACE_FOLD_DIHEDRAL_DEG

    shape = cad.load_shape(NOSE)
    for face in (1, 13):
        _, info = cad.mesh_faces(shape, [face])
        chosen = [c for c in info["mesh_check"] if c.get("chosen")]
        assert len(chosen) == 1
        assert chosen[0]["deflection"] == info["linear_deflection"]
        assert chosen[0]["fold_limit_deg"] == FACE_FOLD_DIHEDRAL_DEG
        assert chosen[0]["folded_edges"] == 0


@needs_files
def test_meshing_in_a_worker_gives_the_same_mesh_and_stops_on_cancel():
    import multiprocessing

    from rreo_core.cad.occmesh import tessellate, tessellate_in_worker
    from rreo_core.cad.shapes import get_faces
    from rreo_core.errors import Cancelled

    _, faces = get_faces(cad.load_shape(NOSE), [1, 5])
    here = tessellate(faces, 0.05, 0.1)
    there = tessellate_in_worker(faces, 0.05, 0.1)
    for a, b in zip(here, there):  # vertices, triangles, face of each triangle, face pairs, seams
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    seen = []
    with pytest.raises(Cancelled, match="meshing was cancelled"):
        # fine enough to mesh for minutes; the first poll cancels it
        tessellate_in_worker(faces, 1e-4, 0.1, on_wait=lambda s: seen.append(s) or True)
    assert len(seen) == 1
    assert multiprocessing.active_children() == []  # the worker is gone


@needs_files
def test_gmsh_in_a_worker_gives_the_same_mesh_and_stops_on_cancel():
    import multiprocessing

    pytest.importorskip("gmsh", reason="gmsh is not installed: the quad mesher is optional")
    from rreo_core.cad.quadmesh import gmsh_mesh
    from rreo_core.cad.shapes import get_faces
    from rreo_core.cad.worker import run_in_worker
    from rreo_core.errors import Cancelled

    _, faces = get_faces(cad.load_shape(NOSE), [1])
    here = gmsh_mesh(faces, size=20.0, recombine=True)
    there = run_in_worker(gmsh_mesh, faces, size=20.0, recombine=True)
    for a, b in zip(here[:7], there[:7]):  # vertices, triangles, quads, faces of each, face pairs, seams
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    seen = []
    with pytest.raises(Cancelled, match="meshing was cancelled"):
        # fine enough to mesh for minutes; the first poll cancels it
        run_in_worker(gmsh_mesh, faces, size=0.05, recombine=True, on_wait=lambda s: seen.append(s) or True)
    assert len(seen) == 1
    assert multiprocessing.active_children() == []  # the worker is gone


def test_readme_init_projection_is_accepted_by_the_cli(tmp_path):
    import json

    from rreo_core.cli import main
    from rreo_core.samples import FORMED_PANEL

    js = tmp_path / "m.json"
    assert main(["flatten", FORMED_PANEL, "-o", str(tmp_path / "b.dxf"), "--init", "projection", "--json", str(js),
                 "--quiet"]) == 0
    m = json.loads(js.read_text())
    assert m["parts"][0]["init"] == "projection"
    assert 0 < m["max_area_strain"] <= m["max_area_strain_raw"]
