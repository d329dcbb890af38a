"""fabgen.stages.raster: the cut-file drawing module (Pillow PNG, plain SVG)."""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from PIL import Image

from fabgen.stages.raster import Picture, View, dashed, font_path, nice_length

SVG = "{http://www.w3.org/2000/svg}"


def _rgb(pic: Picture) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(pic.png_bytes())).convert("RGB"), dtype=np.int64)


def _drawing() -> tuple[Picture, View, list[np.ndarray]]:
    """A 100 x 50 mm window at 2 px/mm: a rectangle, a circle loop, a label, a scale bar."""
    pic = Picture(200, 130)
    view = View.fit((0.0, 0.0, 100.0, 50.0), (0, 0, 200, 100))
    t = np.linspace(0.0, 2 * np.pi, 41)
    loops = [np.array([[10, 10], [90, 10], [90, 40], [10, 40], [10, 10]], dtype=np.float64),
             np.column_stack([60 + 5 * np.cos(t), 25 + 5 * np.sin(t)])]
    pic.polylines(view.px_many(loops[:1]), colour="#000000", width=2.0)
    pic.polylines(view.px_many(loops[1:]), colour="#d62728", width=2.0)
    pic.circles(view.px(np.array([[30.0, 25.0]])), 3.0 * view.scale, colour="#1f77b4")
    pic.text(100, 110, "part P1 x2", size=11)
    pic.scale_bar(view, 10, 120, max_px=60, size=9)
    return pic, view, loops


def test_font_is_matplotlibs_dejavu_sans():
    p = font_path()
    assert p.name == "DejaVuSans.ttf" and p.is_file() and "mpl-data" in p.parts


@pytest.mark.parametrize("max_mm, nice", [(0.7, 0.5), (1.0, 1.0), (3.0, 2.0), (99.0, 50.0),
                                          (100.0, 100.0), (0.012, 0.01), (260.0, 200.0)])
def test_nice_length(max_mm, nice):
    assert nice_length(max_mm) == nice


def test_two_renders_give_the_same_bytes():
    a, b = _drawing()[0], _drawing()[0]
    assert a.png_bytes() == b.png_bytes()
    assert a.svg_text() == b.svg_text()
    png = a.png_bytes()
    assert png.startswith(b"\x89PNG") and b"tIME" not in png and b"tEXt" not in png


def test_contour_pixels_land_where_the_transform_says():
    pic, view, loops = _drawing()
    rgb = _rgb(pic)
    assert rgb.shape == (130, 200, 3)
    # the rectangle: x 10..90 mm, y 10..40 mm -> px x 20..180, y (50 - 40) * 2 = 20 .. 80
    (x0, y0), (x1, y1) = view.px(np.array([[10.0, 40.0], [90.0, 10.0]]))
    assert (x0, y0, x1, y1) == (20.0, 20.0, 180.0, 80.0)
    black = rgb.max(axis=2) < 100
    black[95:, :] = False  # leave out the text and the scale bar
    ys, xs = np.nonzero(black)
    assert xs.min() == pytest.approx(x0, abs=1.5) and xs.max() == pytest.approx(x1, abs=1.5)
    assert ys.min() == pytest.approx(y0, abs=1.5) and ys.max() == pytest.approx(y1, abs=1.5)
    assert black[79:82, 100].any() and black[19:22, 100].any()  # the long edges, mid-way
    assert (rgb[50, 100] == 255).all()  # inside: white
    # the red circle loop about (60, 25) mm -> (120, 50) px, radius 10 px
    red = (rgb[..., 0] - rgb[..., 1] > 60) & (rgb[..., 0] - rgb[..., 2] > 60)
    ys, xs = np.nonzero(red)
    assert xs.mean() == pytest.approx(120, abs=1) and ys.mean() == pytest.approx(50, abs=1)
    assert np.hypot(xs - 120, ys - 50).mean() == pytest.approx(10, abs=1)
    # the blue circle primitive about (30, 25) mm -> (60, 50) px, radius 6 px
    blue = (rgb[..., 2] - rgb[..., 0] > 40) & (rgb[..., 2] > 150)
    ys, xs = np.nonzero(blue)
    assert xs.mean() == pytest.approx(60, abs=1) and ys.mean() == pytest.approx(50, abs=1)


def test_scale_bar_length_is_its_mm_times_the_scale():
    pic = Picture(400, 60)
    view = View(0.0, 0.0, 100.0, 10.0, 3.7, 0.0, 0.0)
    length_mm, length_px = pic.scale_bar(view, 20, 30, max_px=200, size=10)
    assert length_mm == 50.0 and length_px == pytest.approx(50.0 * 3.7)
    row = _rgb(pic)[30].max(axis=1) < 128
    assert row[20:22].all()
    run = np.argmin(row[20:]) if not row[20:].all() else len(row) - 20  # dark pixels from x = 20
    assert run == pytest.approx(length_px, abs=1.5)
    svg = ET.fromstring(pic.svg_text())
    assert any(t.text == "50 mm" for t in svg.iter(f"{SVG}text"))


def test_svg_parses_and_holds_one_element_per_contour():
    pic, _, loops = _drawing()
    root = ET.fromstring(pic.svg_text())
    assert root.tag == f"{SVG}svg" and root.get("viewBox") == "0 0 200 130"
    polylines = list(root.iter(f"{SVG}polyline"))
    assert len(polylines) == len(loops)
    first = np.array([p.split(",") for p in polylines[0].get("points").split()], dtype=float)
    assert np.allclose(first, [[20, 80], [180, 80], [180, 20], [20, 20], [20, 80]])
    assert len(list(root.iter(f"{SVG}circle"))) == 1
    texts = [t.text for t in root.iter(f"{SVG}text")]
    assert "part P1 x2" in texts


def test_many_contours_one_element_each():
    pic = Picture(300, 300)
    view = View.fit((0, 0, 100, 100), (0, 0, 300, 300))
    rng = np.random.default_rng(1)
    loops = [rng.uniform(0, 100, size=(rng.integers(2, 30), 2)) for _ in range(57)]
    pic.polylines(view.px_many(loops[:20]), colour="#000000")
    pic.polylines(view.px_many(loops[20:]), colour="#d62728", width=0.5)
    root = ET.fromstring(pic.svg_text())
    assert len(list(root.iter(f"{SVG}polyline"))) == 57


def test_clip_keeps_a_detail_inside_its_box():
    pic = Picture(200, 100)
    box = (50, 20, 150, 80)
    zoom = View.fit((0, 0, 10, 6), box)  # 10 px/mm: a long line runs far past the box
    pic.clip(box).polylines(zoom.px_many([np.array([[-100.0, 3.0], [100.0, 3.0]])]),
                            colour="#000000", width=2)
    dark = _rgb(pic).max(axis=2) < 128
    cols = np.nonzero(dark.any(axis=0))[0]
    assert cols.min() >= 49 and cols.max() <= 150 and dark[50, 60:140].all()
    root = ET.fromstring(pic.svg_text())
    inner = root.find(f"{SVG}svg")
    assert inner is not None and inner.get("viewBox") == "50.00 20.00 100.00 60.00"


def test_dashes_and_vertical_text():
    dashes = dashed(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]), 3.0, 2.0)
    assert len(dashes) == 4  # starts at 0, 5, 10, 15 along 20 px
    assert np.allclose(dashes[2], [[10, 0], [10, 3]])  # one dash turns the corner at 10 px
    assert np.allclose(dashes[1], [[5, 0], [8, 0]])
    pic = Picture(120, 120)
    pic.text(60, 60, "VERTICAL", size=14, anchor="mm", vertical=True, halo="#ffffff")
    ys, xs = np.nonzero(_rgb(pic).max(axis=2) < 128)
    assert ys.max() - ys.min() > 3 * (xs.max() - xs.min())  # it reads upwards
    assert ys.mean() == pytest.approx(60, abs=3) and xs.mean() == pytest.approx(60, abs=3)


def test_dash_lengths_add_up():
    rng = np.random.default_rng(3)
    line = np.cumsum(rng.uniform(-20, 20, size=(12, 2)), axis=0)
    length = np.hypot(*np.diff(line, axis=0).T).sum()
    dashes = dashed(line, 4.0, 3.0)
    starts = np.arange(0.0, length, 7.0)
    assert len(dashes) == len(starts)
    got = [np.hypot(*np.diff(d, axis=0).T).sum() for d in dashes]
    assert np.allclose(got, np.minimum(starts + 4.0, length) - starts)
    assert all(np.allclose(d[0], line[0]) for d in dashes[:1])
