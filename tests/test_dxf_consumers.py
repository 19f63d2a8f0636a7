"""Open our DXF in two independent programs: FreeCAD's C++ DXF importer and LibreCAD.

Skipped with a visible reason when a program is missing; when ``CI=true`` a missing program
is a failure, so CI cannot pass without really opening the files.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import textwrap

import numpy as np
import pytest

pytest.importorskip("ezdxf")

from rreo_core.formats.dxf import write_dxf  # noqa: E402
from rreo_core.outline import Loop, Outline, polygon_area, polygon_length  # noqa: E402

#: Seconds allowed for one external program run.
PROGRAM_TIMEOUT_S = 180

#: Drawing: plate 100 x 60 mm with holes r = 10 and 15 mm (96-gons), and a 40 x 40 mm square
#: with a 10 x 10 mm square hole, 20 mm to its right.
PLATE_W, PLATE_H = 100.0, 60.0
HOLES = ((25.0, 30.0, 10.0), (70.0, 30.0, 15.0))
N_HOLE = 96
SQ_X0, SQ_SIZE, SQ_HOLE = 120.0, 40.0, 10.0


def _ngon_cw(cx, cy, r, n):
    t = -2 * np.pi * np.arange(n) / n
    return np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)])


def _rect(x0, y0, w, h, cw=False):
    p = np.array([[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]], dtype=float)
    return p[::-1].copy() if cw else p


#: Fillet radius of the plate's corners in the drawing written with arcs, and points per fillet.
FILLET, N_FILLET = 6.0, 40
#: Tolerance of the drawing written with arcs (mm).
ARC_TOL = 0.01


def _filleted_rect(x0, y0, w, h, r, n):
    """Counter-clockwise rectangle with its four corners rounded, sampled on the exact arcs."""
    t = np.linspace(0, np.pi / 2, n)
    quarter = np.column_stack([np.cos(t), np.sin(t)]) * r
    centres = [(x0 + w - r, y0 + r, -np.pi / 2), (x0 + w - r, y0 + h - r, 0), (x0 + r, y0 + h - r, np.pi / 2),
               (x0 + r, y0 + r, np.pi)]
    parts = []
    for cx, cy, a in centres:
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        parts.append(quarter @ rot.T + [cx, cy])
    return np.concatenate(parts)


def _drawing(arcs=False):
    outer = _filleted_rect(0, 0, PLATE_W, PLATE_H, FILLET, N_FILLET) if arcs else _rect(0, 0, PLATE_W, PLATE_H)
    plate = [Loop(outer, np.arange(len(outer)), True, 0)]
    plate += [Loop(_ngon_cw(cx, cy, r, N_HOLE), np.arange(N_HOLE), False, 0) for cx, cy, r in HOLES]
    c = SQ_X0 + SQ_SIZE / 2
    square = [
        Loop(_rect(SQ_X0, 0, SQ_SIZE, SQ_SIZE), np.arange(4), True, 1),
        Loop(_rect(c - SQ_HOLE / 2, SQ_SIZE / 2 - SQ_HOLE / 2, SQ_HOLE, SQ_HOLE, cw=True), np.arange(4), False, 1),
    ]
    return Outline(tuple(plate + square))


def _polygon_area_ngon(r, n):
    return 0.5 * n * r**2 * np.sin(2 * np.pi / n)


AREA_OUTER = PLATE_W * PLATE_H + SQ_SIZE**2
AREA_INNER = sum(_polygon_area_ngon(r, N_HOLE) for _, _, r in HOLES) + SQ_HOLE**2
BOUNDS = (0.0, 0.0, SQ_X0 + SQ_SIZE, PLATE_H)
N_LOOPS = {"CUT_OUTER": 2, "CUT_INNER": 3}


def _require(program):
    """Path of ``program``; skip when missing, or fail under CI=true."""
    path = shutil.which(program)
    if path is None:
        msg = f"{program} is not installed (apt-get install it to open the DXF in an independent program)"
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true: {msg}")
        pytest.skip(msg)
    return path


def _clean_env(**extra):
    """Environment for a Debian program: no pip PYTHONPATH (numpy 2 breaks FreeCAD's modules)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.update(extra)
    return env


@pytest.fixture(params=[("R2000", "polyline"), ("R12", "polyline"), ("R2000", "arcs"), ("R12", "arcs")],
                ids=lambda p: "-".join(p))
def dxf_file(request, tmp_path):
    version, geometry = request.param
    path = tmp_path / f"blank_{version}_{geometry}.dxf"
    if geometry == "polyline":
        write_dxf(path, _drawing(), version=version, tolerance=0, labels=["PLATE", "SQ"], geometry="polyline")
    else:
        s = write_dxf(path, _drawing(arcs=True), version=version, tolerance=ARC_TOL, labels=["PLATE", "SQ"])
        # the plate's fillets are arcs of the polyline, the round holes circles
        assert [lp["kind"] for lp in s["loops"]] == ["polyline", "circle", "circle", "polyline", "polyline"]
        assert s["loops"][0]["n_arcs"] == 4 and s["loops"][0]["n_entities"] == 8
    return path


FREECAD_SCRIPT = textwrap.dedent(
    """
    import json, os, traceback
    res = {}
    try:
        import FreeCAD, Part
        prefs = FreeCAD.ParamGet("User parameter:BaseApp/Preferences/Mod/Draft")
        old = prefs.GetBool("groupLayers", False)
        prefs.SetBool("groupLayers", True)  # one object per layer: we can tell outer from inner
        try:
            doc = FreeCAD.newDocument("RreoDxf")
            import importDXF
            importDXF.insert(os.environ["RREO_DXF"], doc.Name)
            doc.recompute()
        finally:
            prefs.SetBool("groupLayers", old)
        res["legacy"] = prefs.GetBool("dxfUseLegacyImporter", False)
        layers = {}
        for obj in doc.Objects:
            if not hasattr(obj, "Shape") or obj.Shape.isNull():
                continue
            wires = []
            for group in Part.sortEdges(obj.Shape.Edges):
                w = Part.Wire(group)
                closed = w.isClosed()
                bb = w.BoundBox
                pts = [[v.x, v.y] for v in w.discretize(Deflection=1e-5)]
                wires.append({"closed": closed, "area": Part.Face(w).Area if closed else 0.0,
                              "bbox": [bb.XMin, bb.YMin, bb.ZMin, bb.XMax, bb.YMax, bb.ZMax],
                              "points": pts, "arcs": sum(e.Curve.TypeId == "Part::GeomCircle" for e in w.Edges)})
            layers[obj.Label] = wires
        res["layers"] = layers
    except Exception:
        res["error"] = traceback.format_exc()
    with open(os.environ["RREO_OUT"], "w") as fh:
        json.dump(res, fh)
    os._exit(0)  # freecadcmd would exit 0 even on an exception, and may hang on teardown
    """
)


def test_freecad_cxx_importer_reads_closed_loops_with_the_right_area(dxf_file, tmp_path):
    exe = _require("freecadcmd")
    script = tmp_path / "import_dxf.py"
    script.write_text(FREECAD_SCRIPT)
    out = tmp_path / "freecad.json"
    proc = subprocess.run(
        [exe, str(script)],
        env=_clean_env(RREO_DXF=str(dxf_file), RREO_OUT=str(out)),
        capture_output=True,
        text=True,
        timeout=PROGRAM_TIMEOUT_S,
        cwd=tmp_path,
    )
    assert out.exists(), f"freecadcmd wrote no result (exit {proc.returncode}): {proc.stderr[-2000:]}"
    res = json.loads(out.read_text())
    assert "error" not in res, res["error"]
    assert res["legacy"] is False  # the C++ importer, not the legacy Python one
    layers = res["layers"]
    assert {k: len(v) for k, v in layers.items()} == N_LOOPS
    wires = [w for ws in layers.values() for w in ws]
    assert all(w["closed"] for w in wires)
    assert all(w["bbox"][2] == 0 and w["bbox"][5] == 0 for w in wires)  # Z = 0
    outer = sum(w["area"] for w in layers["CUT_OUTER"])
    inner = sum(w["area"] for w in layers["CUT_INNER"])
    lo = np.min([w["bbox"][:2] for w in wires], axis=0)
    hi = np.max([w["bbox"][3:5] for w in wires], axis=0)
    if "polyline" in dxf_file.name:
        assert outer == pytest.approx(AREA_OUTER, rel=1e-6)
        assert inner == pytest.approx(AREA_INNER, rel=1e-6)
        assert not any(w["arcs"] for w in wires)
        np.testing.assert_allclose([*lo, *hi], BOUNDS, atol=1e-6)
        return
    # lines and arcs: FreeCAD's curves are within the tolerance of the dense loops, both ways, so
    # the areas agree to the perimeter times the tolerance
    dense = {"CUT_OUTER": [], "CUT_INNER": []}
    for lp in _drawing(arcs=True).loops:
        dense["CUT_OUTER" if lp.is_outer else "CUT_INNER"].append(lp.points)
    for layer, loops in dense.items():
        area = sum(abs(polygon_area(p)) for p in loops)
        perimeter = sum(polygon_length(p) for p in loops)
        got = outer if layer == "CUT_OUTER" else inner
        assert abs(got - area) <= perimeter * ARC_TOL
        for p in loops:  # each dense loop has a FreeCAD wire within the tolerance of it, both ways
            d = min(_hausdorff(p, np.asarray(w["points"])) for w in layers[layer])
            assert d <= ARC_TOL * (1 + 1e-6) + 2e-5
    # 4 fillets and 2 circles came back as circular edges
    assert sum(w["arcs"] for w in layers["CUT_OUTER"]) == 4
    assert sum(w["arcs"] for w in layers["CUT_INNER"]) == 2
    np.testing.assert_allclose([*lo, *hi], BOUNDS, atol=ARC_TOL)


def _distance(q, poly):
    """Distance of points ``q`` to the closed polygon ``poly``, (len(q),)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    d = b - a
    ln2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    rel = q[:, None] - a[None]
    t = np.clip(np.einsum("pek,ek->pe", rel, d) / ln2, 0, 1)
    return np.linalg.norm(rel - t[..., None] * d[None], axis=2).min(axis=1)


def _hausdorff(p, q):
    """Both-way distance between closed polygons ``p`` (chord midpoints included) and ``q``."""
    mid = 0.5 * (p + np.roll(p, -1, axis=0))
    return max(_distance(np.concatenate([p, mid]), q).max(), _distance(q, p).max())


def _render_librecad(dxf, tmp_path):
    """PNG pixels (h, w, 3) in [0, 1] of LibreCAD's headless PDF print of ``dxf``."""
    exe = _require("librecad")
    pdftoppm = _require("pdftoppm")
    outdir = tmp_path / "pdf"
    outdir.mkdir()
    # LibreCAD 2.2 ignores the value of -o here; -t (target folder) works: <name>.pdf inside it
    proc = subprocess.run(
        [exe, "dxf2pdf", "-a", "-t", str(outdir), str(dxf)],
        env=_clean_env(QT_QPA_PLATFORM="offscreen"),
        capture_output=True,
        text=True,
        timeout=PROGRAM_TIMEOUT_S,
        cwd=tmp_path,
    )
    pdfs = sorted(outdir.glob("*.pdf"))
    assert pdfs, f"LibreCAD wrote no PDF (exit {proc.returncode}): {proc.stdout[-1000:]} {proc.stderr[-1000:]}"
    subprocess.run([pdftoppm, "-png", "-r", "100", str(pdfs[0]), str(tmp_path / "page")], check=True, timeout=60)
    pages = sorted(tmp_path.glob("page*.png"))
    assert len(pages) == 1
    import matplotlib.image

    img = matplotlib.image.imread(pages[0])
    return img[..., :3]


def test_librecad_renders_the_drawing_with_its_shape(dxf_file, tmp_path):
    img = _render_librecad(dxf_file, tmp_path)
    ink = img.min(axis=2) < 0.6  # not white
    assert ink.mean() > 1e-3, "LibreCAD rendered a blank page"
    rows, cols = np.flatnonzero(ink.any(axis=1)), np.flatnonzero(ink.any(axis=0))
    h_px, w_px = rows[-1] - rows[0] + 1, cols[-1] - cols[0] + 1
    w_mm, h_mm = BOUNDS[2] - BOUNDS[0], BOUNDS[3] - BOUNDS[1]
    assert w_px / h_px == pytest.approx(w_mm / h_mm, rel=0.03)

    # map drawing mm to pixels through the ink box (the print is fitted, y points down)
    s = (w_px - 1) / w_mm

    def px(x, y):
        return int(round(rows[-1] - y * s)), int(round(cols[0] + x * s))

    def dark_near(x, y, r=2):
        i, j = px(x, y)
        return ink[max(i - r, 0) : i + r + 1, max(j - r, 0) : j + r + 1].any()

    def colour_near(x, y, r=2):
        i, j = px(x, y)
        patch = img[max(i - r, 0) : i + r + 1, max(j - r, 0) : j + r + 1].reshape(-1, 3)
        return patch[np.argmin(patch.sum(axis=1))]

    # plate outline and holes are drawn where they are; hole centres and empty gaps are white
    assert dark_near(PLATE_W / 2, 0) and dark_near(PLATE_W / 2, PLATE_H) and dark_near(PLATE_W, PLATE_H / 2)
    for cx, cy, r in HOLES:
        assert dark_near(cx + r, cy) and dark_near(cx, cy - r)
        assert not dark_near(cx, cy, r=1)
        red = colour_near(cx, cy + r)  # CUT_INNER is red (ACI 1), CUT_OUTER black/white (ACI 7)
        assert red[0] > 0.5 and red[1] < 0.4 and red[2] < 0.4, red
    assert not dark_near((PLATE_W + SQ_X0) / 2, PLATE_H / 2, r=1)
    outer = colour_near(PLATE_W / 2, 0)
    assert outer.max() < 0.4, outer
    assert dark_near(SQ_X0 + SQ_SIZE / 2 + SQ_HOLE / 2, SQ_SIZE / 2)


def test_a_missing_program_skips_locally_and_fails_under_ci(monkeypatch):
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true"):
        _require("rreo-no-such-program")
    monkeypatch.setenv("CI", "false")
    with pytest.raises(pytest.skip.Exception, match="not installed"):
        _require("rreo-no-such-program")
