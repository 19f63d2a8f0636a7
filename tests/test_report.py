"""The report image of real flattened meshes: valid files, colours where the strain is."""

from __future__ import annotations

import os
import types
import xml.etree.ElementTree as ET

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
import matplotlib.image  # noqa: E402
from matplotlib import colormaps  # noqa: E402

from rreo_core import flatten  # noqa: E402
from rreo_core.errors import InputError, OutputError  # noqa: E402
from rreo_core.mesh import SurfaceMesh  # noqa: E402
from rreo_core.outline import outline  # noqa: E402
from rreo_core.formats.report import CMAP, write_blank_report, write_report  # noqa: E402

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: Colour difference (RGB in [0, 1]) allowed between a pixel and the colour map of its element.
COLOUR_TOL = 0.12


def spherical_cap(radius=100.0, phi_max=0.6, n_rings=10, n_around=32, hole=0.0):
    """Cap of a sphere as rings of quads, with a triangle fan at the pole unless ``hole`` > 0.

    Returns the mesh and, per element, its polar angle (triangles first, then quads).
    """
    phis = np.linspace(hole, phi_max, n_rings + 1)
    rings = phis[1:] if hole == 0 else phis
    t = 2 * np.pi * np.arange(n_around) / n_around
    P, T = np.meshgrid(rings, t, indexing="ij")
    v = np.column_stack(
        [radius * np.sin(P).ravel() * np.cos(T).ravel(), radius * np.sin(P).ravel() * np.sin(T).ravel(), radius * np.cos(P).ravel()]
    )
    i, j = np.meshgrid(np.arange(len(rings) - 1), np.arange(n_around), indexing="ij")
    a = (i * n_around + j).ravel()
    b = (i * n_around + (j + 1) % n_around).ravel()
    quads = np.column_stack([a, a + n_around, b + n_around, b])
    quad_phi = ((rings[:-1] + rings[1:]) / 2)[i.ravel()]
    tris, tri_phi = None, np.zeros(0)
    if hole == 0:
        c = len(v)
        v = np.vstack([v, [0.0, 0.0, radius]])
        k = np.arange(n_around)
        tris = np.column_stack([np.full(n_around, c), k, (k + 1) % n_around])
        tri_phi = np.full(n_around, rings[0] / 2)
    return SurfaceMesh(v, triangles=tris, quads=quads), np.concatenate([tri_phi, quad_phi])


def cylinder_patch(radius=50.0, angle=1.5, length=60.0, n_around=20, n_along=8):
    th = np.linspace(0, angle, n_around + 1)
    z = np.linspace(0, length, n_along + 1)
    TH, Z = np.meshgrid(th, z, indexing="ij")
    v = np.column_stack([(radius * np.cos(TH)).ravel(), (radius * np.sin(TH)).ravel(), Z.ravel()])
    i, j = np.meshgrid(np.arange(n_around), np.arange(n_along), indexing="ij")
    a = (i * (n_along + 1) + j).ravel()
    return SurfaceMesh(v, quads=np.column_stack([a, a + n_along + 1, a + n_along + 2, a + 1]))


@pytest.fixture(scope="module")
def cap():
    mesh, phi = spherical_cap()
    res = flatten(mesh)
    return mesh, res, outline(mesh, res.uv), phi


def element_centroids(mesh, uv):
    return np.concatenate([uv[mesh.triangles].mean(axis=1), uv[mesh.quads].mean(axis=1)])


def to_pixel(summary, xy):
    """Image (row, col) of data points xy (k, 2) using the report's map box and limits."""
    x0, top, x1, bottom = summary["map_pixel_bbox"]
    xmin, xmax, ymin, ymax = summary["map_data_limits"]
    col = x0 + (xy[:, 0] - xmin) / (xmax - xmin) * (x1 - x0)
    row = bottom - (xy[:, 1] - ymin) / (ymax - ymin) * (bottom - top)
    return np.round(row).astype(int), np.round(col).astype(int)


def read_png(path):
    return matplotlib.image.imread(path)[..., :3]


def test_png_report_of_a_spherical_cap_shows_compression_and_stretch_where_they_are(cap, tmp_path):
    mesh, res, out, phi = cap
    strain = res.area_strain
    # the physics, checked on the real result: a flattened cap is compressed in the middle
    # and stretched at the rim (or the reverse, which would flip the expected colours below)
    centre = phi == phi.min()
    rim = phi == phi.max()
    assert np.all(strain[centre] < 0) and np.all(strain[rim] > 0)

    path = tmp_path / "cap.png"
    s = write_report(path, mesh, res, out, title="cap")
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE
    assert 20_000 < len(data) < 5_000_000
    img = read_png(path)
    assert img.shape[:2] == (s["height_px"], s["width_px"])
    assert s["width_px"] >= 1000 and s["height_px"] >= 700

    rows, cols = to_pixel(s, element_centroids(mesh, res.uv))
    colours = img[rows, cols]
    red_minus_blue = colours[:, 0] - colours[:, 2]
    assert np.all(red_minus_blue[centre] < -0.3)  # blue: compressed
    assert np.all(red_minus_blue[rim] > 0.3)  # red: stretched
    # every sampled element shows the colour map's colour of its own strain
    lo, hi = s["strain_range_pct"]
    assert hi == pytest.approx(100 * np.abs(strain).max()) and lo == -hi
    expected = colormaps[CMAP]((100 * strain - lo) / (hi - lo))[:, :3]
    assert np.abs(colours - expected).max(axis=1).mean() < COLOUR_TOL / 2
    assert np.median(np.abs(colours - expected).max(axis=1)) < COLOUR_TOL

    # the outline is drawn on top: outer loop points are near black
    r, c = to_pixel(s, out.outer[0].points[::4])
    assert np.median(img[r, c].max(axis=1)) < 0.35

    # the dimensions are the outline's bounding box
    xmin, ymin, xmax, ymax = out.bounds()
    assert s["dimensions"] == pytest.approx([xmax - xmin, ymax - ymin])


def test_hole_is_left_empty_and_colours_follow_the_strain_sign(tmp_path):
    mesh, phi = spherical_cap(hole=0.2, n_rings=8)
    res = flatten(mesh)
    out = outline(mesh, res.uv)
    assert len(out.holes) == 1
    s = write_report(tmp_path / "ring.png", mesh, res, out)
    img = read_png(tmp_path / "ring.png")
    centre = res.uv[out.holes[0].vertex_ids].mean(axis=0)
    r, c = to_pixel(s, centre[None])
    assert img[r[0], c[0]].min() > 0.95  # white: no material in the hole
    rows, cols = to_pixel(s, element_centroids(mesh, res.uv))
    warm = (img[rows, cols, 0] - img[rows, cols, 2]) > 0.1
    cool = (img[rows, cols, 2] - img[rows, cols, 0]) > 0.1
    strong = np.abs(res.area_strain) > 0.3 * np.abs(res.area_strain).max()
    np.testing.assert_array_equal(warm[strong], res.area_strain[strong] > 0)
    np.testing.assert_array_equal(cool[strong], res.area_strain[strong] < 0)
    assert warm.any() and cool.any()
    assert not np.any(warm & (res.area_strain < 0)) and not np.any(cool & (res.area_strain > 0))


def test_developable_patch_is_near_white(tmp_path):
    mesh = cylinder_patch()
    res = flatten(mesh)
    assert np.abs(res.area_strain).max() < 1e-3  # a cylinder develops without strain
    s = write_report(tmp_path / "cyl.png", mesh, res, outline(mesh, res.uv))
    assert s["strain_range_pct"] == [-0.1, 0.1]  # the floor: tiny strains are not shown as alarming
    img = read_png(tmp_path / "cyl.png")
    rows, cols = to_pixel(s, element_centroids(mesh, res.uv))
    assert img[rows, cols].min() > 0.85


def test_svg_report_keeps_text_and_dimensions(cap, tmp_path):
    mesh, res, out, _ = cap
    path = tmp_path / "cap.svg"
    s = write_report(path, mesh, res, out)
    assert s["format"] == "svg"
    root = ET.parse(path).getroot()
    assert root.tag.endswith("svg")
    texts = " ".join("".join(t.itertext()) for t in root.iter() if t.tag.endswith("text"))
    w, h = s["dimensions"]
    assert f"{w:.2f} mm" in texts and f"{h:.2f} mm" in texts
    assert "area strain" in texts and "converged" in texts
    assert f"{100 * res.metrics['max_area_strain']:.2f} %" in texts
    # elements are vector polygons at this size (below the rasterising threshold)
    n_paths = sum(e.tag.endswith("path") for e in root.iter())
    assert n_paths >= mesh.n_elements


def test_large_svg_embeds_the_strain_map_as_an_image(tmp_path):
    mesh, _ = spherical_cap(n_rings=40, n_around=64)
    res = flatten(mesh)
    path = tmp_path / "big.svg"
    write_report(path, mesh, res, outline(mesh, res.uv))
    root = ET.parse(path).getroot()
    n_paths = sum(e.tag.endswith("path") for e in root.iter())
    n_images = sum(e.tag.endswith("image") for e in root.iter())
    assert n_paths < mesh.n_elements / 4 and n_images >= 2  # strain map and colour bar
    assert os.path.getsize(path) < 3_000_000


def test_blank_with_two_parts(cap, tmp_path):
    mesh1, res1, out1, _ = cap
    mesh2 = cylinder_patch()
    res2 = flatten(mesh2)
    out2 = outline(mesh2, res2.uv)
    b1, b2 = out1.bounds(), out2.bounds()
    shift = np.array([b1[2] - b2[0] + 15.0, b1[1] - b2[1]])
    parts = [
        types.SimpleNamespace(mesh=mesh1, result=res1, outline=out1, offset=np.zeros(2)),
        types.SimpleNamespace(mesh=mesh2, result=res2, outline=out2.translated(shift), offset=shift),
    ]
    blank = types.SimpleNamespace(parts=parts, metrics={})
    s = write_blank_report(tmp_path / "blank.png", blank)
    assert s["n_elements"] == mesh1.n_elements + mesh2.n_elements
    xmin, xmax = b1[0], b2[2] + shift[0]
    assert s["dimensions"][0] == pytest.approx(xmax - xmin)
    img = read_png(tmp_path / "blank.png")
    # each part's elements are drawn where its placed outline is
    r, c = to_pixel(s, element_centroids(mesh2, res2.uv + shift))
    assert img[r, c].min() > 0.85 and np.all(img[r, c].max(axis=1) < 1.0 + 1e-9)
    r, c = to_pixel(s, element_centroids(mesh1, res1.uv))
    assert np.mean(np.abs(img[r, c, 0] - img[r, c, 2]) > 0.1) > 0.5  # coloured, not blank


def test_blank_report_from_develop(tmp_path):
    blank_mod = pytest.importorskip("rreo_core.blank", reason="rreo_core.blank (develop) is not in this tree yet")
    mesh, _ = spherical_cap(hole=0.2, n_rings=6)
    blank = blank_mod.develop([mesh, cylinder_patch()])
    s = write_blank_report(tmp_path / "dev.png", blank)
    assert s["n_elements"] == sum(p.mesh.n_elements for p in blank.parts)
    xmin, ymin, xmax, ymax = blank.outline.bounds()
    assert s["dimensions"] == pytest.approx([xmax - xmin, ymax - ymin])
    img = read_png(tmp_path / "dev.png")
    for part in blank.parts:  # each part's outline is drawn where develop() placed it
        r, c = to_pixel(s, part.outline.outer[0].points)
        assert np.median(img[r, c].max(axis=1)) < 0.35


def test_bad_inputs_write_nothing(cap, tmp_path):
    mesh, res, out, _ = cap
    with pytest.raises(InputError, match=r"\.png or \.svg"):
        write_report(tmp_path / "r.jpg", mesh, res, out)
    short = types.SimpleNamespace(uv=res.uv, area_strain=res.area_strain[:-1], metrics={})
    with pytest.raises(InputError, match="area_strain"):
        write_report(tmp_path / "r.png", mesh, short, out)
    wrong_uv = types.SimpleNamespace(uv=res.uv[:-1], area_strain=res.area_strain, metrics={})
    with pytest.raises(InputError, match="uv"):
        write_report(tmp_path / "r.png", mesh, wrong_uv, out)
    with pytest.raises(OutputError, match="does not exist"):
        write_report(tmp_path / "no" / "r.png", mesh, res, out)
    assert os.listdir(tmp_path) == []


def test_failed_save_keeps_the_old_report(cap, tmp_path, monkeypatch):
    mesh, res, out, _ = cap
    path = tmp_path / "r.png"
    write_report(path, mesh, res, out)
    before = path.read_bytes()
    from matplotlib.figure import Figure

    def failing(self, fname, *a, **k):
        with open(fname, "wb") as fh:
            fh.write(PNG_SIGNATURE)  # partial output, then the crash
        raise OSError("disk full")

    monkeypatch.setattr(Figure, "savefig", failing)
    with pytest.raises(OutputError, match="disk full"):
        write_report(path, mesh, res, out)
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["r.png"]
