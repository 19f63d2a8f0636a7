"""SVG output parsed back as XML: mm size and viewBox, y up, groups, arcs and circles against the outline."""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from rreo_core.errors import InputError, OutputError
from rreo_core.formats.svg import write_svg
from surfaces import plate_with_hole
from rreo_core.outline import Loop, Outline, polygon_area

NS = {"s": "http://www.w3.org/2000/svg"}
TOL = 0.01
W, H = 100.0, 60.0
HOLE = (30.0, 25.0, 10.0)
FILLET = 8.0


def rounded_plate():
    """Counter-clockwise 100 x 60 plate with one 8 mm fillet (top right), a round hole (CW)."""
    t = np.linspace(0, np.pi / 2, 90)
    fillet = np.column_stack([W - FILLET + FILLET * np.cos(t), H - FILLET + FILLET * np.sin(t)])
    right = np.column_stack([np.full(49, W), np.linspace(0, H - FILLET, 50)[:-1]])
    top = np.column_stack([np.linspace(W - FILLET, 0, 50)[1:], np.full(49, H)])
    outer = np.concatenate([[[0.0, 0.0]], right, fillet, top])
    n = 300
    a = -2 * np.pi * np.arange(n) / n
    hole = np.column_stack([HOLE[0] + HOLE[2] * np.cos(a), HOLE[1] + HOLE[2] * np.sin(a)])
    return Outline((Loop(outer, np.arange(len(outer)), True), Loop(hole, np.arange(n), False)))


def _arc_points(p0, p1, r, large, sweep):
    """Centre-parameterised SVG arc (rx = ry = r, no rotation), per the SVG implementation notes F.6.5."""
    x1, y1 = (p0 - p1) / 2
    lam = (x1 * x1 + y1 * y1) / (r * r)
    if lam > 1:
        r *= math.sqrt(lam)
    sq = math.sqrt(max(0.0, (r * r * r * r - r * r * (x1 * x1 + y1 * y1)) / (r * r * (x1 * x1 + y1 * y1))))
    sign = -1 if large == sweep else 1
    c1 = sign * sq * np.array([y1, -x1])
    c = c1 + (p0 + p1) / 2
    a0 = math.atan2(p0[1] - c[1], p0[0] - c[0])
    a1 = math.atan2(p1[1] - c[1], p1[0] - c[0])
    d = a1 - a0
    if sweep and d < 0:
        d += 2 * math.pi
    if not sweep and d > 0:
        d -= 2 * math.pi
    n = max(2, int(abs(d) * r / 0.001) + 1)
    ang = a0 + d * np.arange(1, n + 1) / n
    return c + r * np.column_stack([np.cos(ang), np.sin(ang)])


def sample_path(d):
    """Points of an SVG path made of M, L, A and Z commands (absolute), in SVG coordinates."""
    tokens = re.findall(r"[MLAZ]|-?\d+(?:\.\d+)?(?:e-?\d+)?", d)
    pts, cur, i = [], None, 0
    while i < len(tokens):
        cmd = tokens[i]
        if cmd == "M":
            cur = np.array([float(tokens[i + 1]), float(tokens[i + 2])])
            pts.append(cur[None])
            i += 3
        elif cmd == "L":
            nxt = np.array([float(tokens[i + 1]), float(tokens[i + 2])])
            f = np.linspace(0, 1, max(2, int(np.linalg.norm(nxt - cur) / 0.01)))[1:, None]
            pts.append(cur + f * (nxt - cur))
            cur = nxt
            i += 3
        elif cmd == "A":
            r, _, _, large, sweep, x, y = (float(t) for t in tokens[i + 1 : i + 8])
            nxt = np.array([x, y])
            pts.append(_arc_points(cur, nxt, r, int(large), int(sweep)))
            cur = nxt
            i += 8
        elif cmd == "Z":
            i += 1
        else:
            raise AssertionError(f"unexpected path token {cmd!r}")
    return np.concatenate(pts)[:-1]


def polygon_distance(q, poly):
    a, b = poly, np.roll(poly, -1, axis=0)
    d = b - a
    rel = q[:, None] - a[None]
    t = np.clip(np.einsum("pek,ek->pe", rel, d) / np.einsum("ek,ek->e", d, d), 0, 1)
    return np.linalg.norm(rel - t[..., None] * d[None], axis=2).min(axis=1)


def read_svg(path):
    root = ET.parse(path).getroot()
    groups = {g.get("id"): g for g in root.findall("s:g", NS)}
    loops = {}
    for gid, g in groups.items():
        loops[gid] = []
        for e in g:
            tag = e.tag.split("}")[1]
            if tag == "path":
                p = sample_path(e.get("d"))
            else:
                assert tag == "circle"
                cx, cy, r = (float(e.get(k)) for k in ("cx", "cy", "r"))
                t = np.linspace(0, 2 * np.pi, 4000, endpoint=False)  # chords within 3e-5 mm for r = 10
                p = np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)])
            loops[gid].append((tag, p * [1, -1]))  # back to y up
    return root, loops


def test_svg_has_mm_size_groups_and_the_outline_within_tolerance(tmp_path):
    o = rounded_plate()
    path = tmp_path / "b.svg"
    s = write_svg(path, o)
    root, loops = read_svg(path)
    assert root.get("width").endswith("mm") and root.get("height").endswith("mm")
    w, h = float(root.get("width")[:-2]), float(root.get("height")[:-2])
    vb = [float(x) for x in root.get("viewBox").split()]
    assert vb[2:] == pytest.approx([w, h])
    # y up: the viewBox spans -ymax .. -ymin, and the drawing lies inside it
    assert vb[0] <= 0 and vb[0] + vb[2] >= W and vb[1] <= -H and vb[1] + vb[3] >= 0
    assert set(loops) == {"CUT_OUTER", "CUT_INNER", "BEND", "MARK"} and loops["MARK"] == loops["BEND"] == []
    for g in root.findall("s:g", NS):
        assert g.get("fill") == "none" and g.get("stroke")
    ((kind_o, outer),) = loops["CUT_OUTER"]
    ((kind_h, hole),) = loops["CUT_INNER"]
    assert kind_o == "path" and kind_h == "circle"
    d = root.find("s:g[@id='CUT_OUTER']/s:path", NS).get("d")
    assert d.count("A ") == 1 and d.count("L ") == 4  # the fillet and four sides (one closes by Z)
    dense_outer, dense_hole = (lp.points for lp in o.loops)
    for back, dense in ((outer, dense_outer), (hole, dense_hole)):
        assert polygon_distance(dense, back).max() <= TOL * (1 + 1e-6) + 1e-6
        assert polygon_distance(back, dense).max() <= TOL * (1 + 1e-6) + 1e-6
    # not mirrored: the outer loop still runs counter-clockwise with y up, with the exact area
    assert polygon_area(outer) == pytest.approx(W * H - (1 - np.pi / 4) * FILLET**2, abs=1e-3)
    assert s["blank_area"] == pytest.approx(W * H - (1 - np.pi / 4) * FILLET**2 - np.pi * HOLE[2] ** 2, abs=0.05)
    assert [lp["kind"] for lp in s["loops"]] == ["polyline", "circle"]


def test_polyline_geometry_writes_chords_only(tmp_path):
    path = tmp_path / "p.svg"
    s = write_svg(path, rounded_plate(), geometry="polyline")
    text = path.read_text()
    assert "A " not in text and "<circle" not in text
    _, loops = read_svg(path)
    assert [k for k, _ in loops["CUT_INNER"]] == ["path"]
    assert s["loops"][1]["n_points"] < 300


def test_bad_input_and_atomic_failure(tmp_path, monkeypatch):
    with pytest.raises(InputError, match="empty"):
        write_svg(tmp_path / "x.svg", Outline(()))
    with pytest.raises(InputError, match="geometry"):
        write_svg(tmp_path / "x.svg", rounded_plate(), geometry="bezier")
    with pytest.raises(OutputError, match="does not exist"):
        write_svg(tmp_path / "nope" / "x.svg", rounded_plate())
    path = tmp_path / "b.svg"
    write_svg(path, rounded_plate())
    before = path.read_bytes()

    import rreo_core.formats.atomic as atomic

    def boom(tmp, *a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(atomic.os, "replace", boom)
    with pytest.raises(OutputError, match="disk full"):
        write_svg(path, rounded_plate(), tolerance=0.1)
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["b.svg"]


def test_cli_writes_svg_for_an_svg_output_name_and_refuses_other_endings(tmp_path, capsys):
    import json

    from rreo_core.cli import main
    from rreo_core.formats.meshfiles import write_obj

    r_hole = 12.0
    m = plate_with_hole(r_hole=r_hole, half=40.0, n_around=96, n_rings=8)  # a flat plate, round hole
    inp = tmp_path / "plate.obj"
    write_obj(inp, m.vertices, quads=m.quads)
    out, js = tmp_path / "blank.svg", tmp_path / "m.json"
    assert main(["flatten", str(inp), "-o", str(out), "--json", str(js)]) == 0
    m = json.loads(js.read_text())
    assert m["svg"]["path"] == str(out) and "dxf" not in m
    _, loops = read_svg(out)
    ((kind, hole),) = loops["CUT_INNER"]
    assert kind == "circle"
    centre = hole.mean(axis=0)
    np.testing.assert_allclose(np.hypot(*(hole - centre).T), r_hole, atol=TOL)
    ((kind, outer),) = loops["CUT_OUTER"]
    assert kind == "path" and abs(polygon_area(outer)) == pytest.approx(80.0**2, rel=1e-6)
    capsys.readouterr()
    assert main(["flatten", str(inp), "-o", str(tmp_path / "blank.txt")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ".svg" in err[0]


def test_marks_go_to_their_groups_as_in_the_dxf(tmp_path):
    """Bend lines in group BEND, other marks as open polylines and points as small circles in MARK."""
    from rreo_core.formats.svg import POINT_MARK_MM
    from rreo_core.marks import Mark

    sq = Loop(np.array([[0.0, 0], [100, 0], [100, 50], [0, 50]]), np.arange(4), True)
    bend = Mark("bend", np.array([[30.0, 0], [30.0, 50]]), 0, "edge 3 (faces 1, 2)")
    # a straight scribe line sampled densely: simplified to its two ends within the tolerance
    scribe = Mark("mark", np.column_stack([np.linspace(10, 90, 50), np.full(50, 25.0)]), 0, "marks[0]")
    centre = Mark("point", np.array([[70.0, 10.0]]), 0, "hole of face 2")
    path = tmp_path / "m.svg"
    write_svg(path, Outline((sq,)), marks=[bend, scribe, centre])
    root = ET.parse(path).getroot()
    ns = {"s": "http://www.w3.org/2000/svg"}
    g = {e.get("id"): e for e in root.findall("s:g", ns)}
    (bl,) = g["BEND"].findall("s:polyline", ns)
    assert [tuple(map(float, p.split(","))) for p in bl.get("points").split()] == [(30.0, -0.0), (30.0, -50.0)]
    (sl,) = g["MARK"].findall("s:polyline", ns)
    assert [tuple(map(float, p.split(","))) for p in sl.get("points").split()] == [(10.0, -25.0), (90.0, -25.0)]
    (c,) = g["MARK"].findall("s:circle", ns)
    assert (float(c.get("cx")), float(c.get("cy")), float(c.get("r"))) == (70.0, -10.0, POINT_MARK_MM)
    assert g["BEND"].get("stroke") != g["MARK"].get("stroke")
