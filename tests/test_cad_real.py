"""CAD path on real public B-rep files (../shared/data/real, see SOURCES.md there)."""

from __future__ import annotations

import os
import pathlib

import numpy as np
import pytest

if os.environ.get("CI", "").lower() == "true":
    import cadquery  # noqa: F401  (mandatory in CI: fail, do not skip)
else:
    pytest.importorskip("cadquery", reason="CadQuery is not installed (pip install rreo[cad])")

from rreo_core.cad import count_faces, list_faces, load_shape
from rreo_core.cad.cadquery import flatten_faces
from dxfread import read_dxf_loops
from rreo_core.outline import polygon_area

pytestmark = pytest.mark.cad

REAL = pathlib.Path(__file__).resolve().parent.parent / ".." / "shared" / "data" / "real"
if not REAL.is_dir():
    pytest.skip(f"real test data folder {REAL} is absent", allow_module_level=True)

FLANGE = REAL / "machina-labs__application_engineer_hw_2.stp"
FACE2 = REAL / "occt__face2.brep"
IGES = REAL / "occt-testdata__PRO20359-L12.igs"
NOSE = REAL / "ansys-example-data__race_car_nose.stp"
#: Coarser chord deflection (mm) for the 1.5 m parts, to keep the test time moderate; the
#: accuracy at default settings is tested on the generated parts in test_cad.py.
LARGE_PART_DEFLECTION_MM = 0.1


def dxf_loops(blank, tmp_path):
    path = tmp_path / "blank.dxf"
    from rreo_core.formats.dxf import write_blank_dxf

    write_blank_dxf(path, blank)
    loops = read_dxf_loops(path)
    outer = [p for layer, p in loops if layer == "CUT_OUTER"]
    inner = [p for layer, p in loops if layer == "CUT_INNER"]
    return outer, inner


@pytest.mark.parametrize("face", [1, 2])
def test_machina_flange_skin_has_five_holes_and_keeps_its_area(face, tmp_path):
    rows = list_faces(load_shape(FLANGE))
    assert len(rows) == 16 and rows[face - 1]["doubly_curved"] and rows[face - 1]["holes"] == 5
    blank = flatten_faces(FLANGE, [face], linear_deflection=LARGE_PART_DEFLECTION_MM)
    outer, inner = dxf_loops(blank, tmp_path)
    assert len(outer) == 1 and len(inner) == 5
    area = abs(polygon_area(outer[0])) - sum(abs(polygon_area(p)) for p in inner)
    assert area == pytest.approx(rows[face - 1]["area"], rel=5e-3)
    assert blank.metrics["flipped"] == 0
    assert blank.metrics["deflection"] == LARGE_PART_DEFLECTION_MM


def test_occt_planar_face_blank_equals_the_face(tmp_path):
    (row,) = list_faces(load_shape(FACE2))
    assert row["type"] == "plane" and row["holes"] == 6
    blank = flatten_faces(FACE2)
    assert blank.outline.area == pytest.approx(26274.25, rel=1e-4)
    assert len(blank.outline.holes) == 6
    outer, inner = dxf_loops(blank, tmp_path)
    assert len(outer) == 1 and len(inner) == 6
    # a plane develops isometrically: every boundary loop keeps its length
    for lp in blank.metrics["loops"]:
        assert lp["length_2d"] == pytest.approx(lp["length_3d"], rel=1e-6)


def test_iges_trimmed_bspline_face():
    (row,) = list_faces(load_shape(IGES))
    assert row["area"] == pytest.approx(14673.26, abs=0.05)
    blank = flatten_faces(IGES)
    assert blank.outline.area == pytest.approx(14673.26, rel=1e-3)
    assert blank.metrics["flipped"] == 0 and len(blank.outline.loops) == 1


def test_race_car_nose_faces_in_millimetres():
    shape = load_shape(NOSE)  # the STEP file is in metres; OCC converts to mm
    assert count_faces(shape) == 141
    faces = [6, 11, 12]  # B-spline skin with a hole, a plane, an extrusion with 2 holes
    rows = list_faces(shape, faces)
    assert [r["type"] for r in rows] == ["bspline", "plane", "extrusion"]
    blank = flatten_faces(shape, faces, linear_deflection=LARGE_PART_DEFLECTION_MM)
    assert blank.metrics["n_parts"] == 3  # separate, unsewn patches
    assert blank.metrics["tessellation"]["groups"] == [[6], [11], [12]]
    for part, row in zip(blank.parts, rows):
        x0, y0, x1, y1 = part.outline.bounds()
        assert 200 < max(x1 - x0, y1 - y0) < 1200  # hundreds of mm, not 0.x (metres)
        assert part.outline.area == pytest.approx(row["area"], rel=5e-3)
    assert [len(p.outline.holes) for p in blank.parts] == [r["holes"] for r in rows]
    # parts laid side by side without overlap
    boxes = np.array([p.outline.bounds() for p in blank.parts])
    order = np.argsort(boxes[:, 0])
    assert np.all(boxes[order[1:], 0] > boxes[order[:-1], 2])
