"""The verify report's deformed and mode shapes (draw_shape), drawn with fabgen.stages.raster."""

from __future__ import annotations

import io
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image, ImageColor

from fabgen.stages.verify_report import UNDEFORMED, _shape_picture, draw_shape

ROOT = Path(__file__).resolve().parents[1]


def _box_lattice() -> SimpleNamespace:
    """A 0.8 x 0.2 x 0.04 m box frame (chord x, span y, height z), root face held, in metres."""
    xs, ys, zs = np.linspace(0.03, 0.23, 3), np.linspace(0.0, 0.8, 9), np.array([-0.02, 0.02])
    ix, iy, iz = np.meshgrid(np.arange(3), np.arange(9), np.arange(2), indexing="ij")
    nodes = np.column_stack([xs[ix.ravel()], ys[iy.ravel()], zs[iz.ravel()]])
    index = np.arange(len(nodes)).reshape(3, 9, 2)
    pairs = [np.column_stack([index[:-1].ravel(), index[1:].ravel()]),
             np.column_stack([index[:, :-1].ravel(), index[:, 1:].ravel()]),
             np.column_stack([index[:, :, :-1].ravel(), index[:, :, 1:].ravel()]),
             np.column_stack([index[:-1, :-1].ravel(), index[1:, 1:].ravel()])]  # diagonals
    supports = np.zeros((len(nodes), 6), dtype=bool)
    supports[nodes[:, 1] == 0.0] = True
    return SimpleNamespace(nodes=nodes, elements=np.concatenate(pairs).astype(np.int64),
                           supports=supports)


def _bend(model) -> np.ndarray:
    """A tip-down bending shape with some twist [m]: (n, 6)."""
    y = model.nodes[:, 1] / 0.8
    d = np.zeros((len(model.nodes), 6))
    d[:, 2] = -0.002 * y**2
    d[:, 0] = 0.0005 * y * model.nodes[:, 2] / 0.02
    return d


def _rgb(pic) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(pic.png_bytes())).convert("RGB"), dtype=np.int64)


def _frame_mask(shape, panels) -> np.ndarray:
    """Pixels inside the three panels' frames (the legend left out)."""
    mask = np.zeros(shape[:2], dtype=bool)
    for p in panels:
        l, t, r, b = p.view.box
        mask[int(t) + 1:int(b), int(l) + 1:int(r)] = True
    return mask


def test_two_draws_give_the_same_bytes(tmp_path):
    model = _box_lattice()
    loaded = np.flatnonzero(model.nodes[:, 1] == 0.8)
    for name in ("a", "b"):
        draw_shape(tmp_path / f"{name}.png", model, _bend(model), "box: bend", loaded=loaded)
    a, b = (tmp_path / "a.png").read_bytes(), (tmp_path / "b.png").read_bytes()
    assert a == b and a.startswith(b"\x89PNG") and b"tIME" not in a and b"tEXt" not in a
    draw_shape(tmp_path / "m.png", model, _bend(model), "box: mode 1", modal=True)
    assert (tmp_path / "m.png").read_bytes() != a


def test_panels_plan_front_section_with_equal_aspect_where_it_must_be():
    model = _box_lattice()
    _, (plan, front, section), scale = _shape_picture(model, _bend(model), "t")
    assert (plan.h, plan.v, front.h, front.v, section.h, section.v) == (1, 0, 1, 2, 0, 2)
    assert plan.stretch == -1.0 and section.stretch == 1.0  # to scale; plan: chord x down
    assert front.stretch > 1.0 and f"z drawn x{front.stretch:g}" in front.label
    # the layout: plan top left and wide, front under it, section on the right
    pl, fr, se = plan.view.box, front.view.box, section.view.box
    assert pl[3] < fr[1] and pl[0] == fr[0] and se[0] > pl[2] and se[1] == pl[1]
    assert (pl[2] - pl[0]) > 2 * (se[2] - se[0])
    assert scale == pytest.approx(0.06 * 0.8 / 0.002)


def test_undeformed_extreme_nodes_land_where_the_panel_transform_says():
    model = _box_lattice()
    shift = np.zeros((len(model.nodes), 6))
    shift[:, :3] = 0.001  # a rigid shift: the deformed copy moves clear of the undeformed one
    pic, panels, _ = _shape_picture(model, shift, "t")
    rgb = _rgb(pic)
    light = np.array(ImageColor.getrgb(UNDEFORMED))
    mm = model.nodes * 1e3
    checked = 0
    for p in panels:
        for axis in (p.h, p.v):
            for node in (np.argmin(mm[:, axis]), np.argmax(mm[:, axis])):
                x, y = p.px(mm[node])
                patch = rgb[round(y) - 1:round(y) + 2, round(x) - 1:round(x) + 2].reshape(-1, 3)
                # the lines meeting there: white blended towards the undeformed colour
                ink, full = 255 - patch, 255 - light
                share = ink @ full / (full @ full)
                off = np.linalg.norm(ink - share[:, None] * full, axis=1)
                best = np.argmax(share)
                assert share[best] > 0.4 and off[best] < 20, (p.label, node, x, y, patch)
                checked += 1
    assert checked == 12
    # the transforms themselves: plan and section to one scale, leading edge up, z up
    plan, front, section = panels
    lo, hi = mm.min(axis=0), mm.max(axis=0)
    for p in (plan, section):
        (x0, y0), (x1, y1) = p.px(np.array([lo, hi]))
        assert abs(x1 - x0) == pytest.approx((hi[p.h] - lo[p.h]) * p.view.scale)
        assert abs(y1 - y0) == pytest.approx((hi[p.v] - lo[p.v]) * p.view.scale)
    assert plan.px(lo)[1] < plan.px(hi)[1]  # the leading edge (small x) up
    assert section.px(hi)[1] < section.px(lo)[1] and front.px(hi)[1] < front.px(lo)[1]
    (_, y0), (_, y1) = front.px(np.array([lo, hi]))
    assert y0 - y1 == pytest.approx((hi[2] - lo[2]) * front.view.scale * front.stretch)
    # and outside the lattice (left of the plan's root, above the section's top) the page is blank
    plan, section = panels[0], panels[2]
    x, y = plan.px(mm[np.argmin(mm[:, 1])]) - [8, 0]
    assert (rgb[round(y), round(x)] > 230).all()
    x, y = section.px(mm[np.argmax(mm[:, 2])]) - [0, 12]
    assert (rgb[round(y), round(x)] > 230).all()


def test_zero_displacement_draws_the_deformed_lattice_over_the_undeformed():
    model = _box_lattice()
    light = np.array(ImageColor.getrgb(UNDEFORMED))

    def undeformed_pixels(disp):
        pic, panels, scale = _shape_picture(model, disp, "t")
        rgb = _rgb(pic)
        inside = _frame_mask(rgb.shape, panels)
        return int(((rgb == light).all(axis=2) & inside).sum()), scale, panels

    n_zero, scale, panels = undeformed_pixels(np.zeros((len(model.nodes), 6)))
    assert scale == 0.0 and n_zero == 0
    n_bend, *_ = undeformed_pixels(_bend(model))
    assert n_bend > 100


def test_scale_bars_are_their_length_in_mm_times_the_scale():
    model = _box_lattice()
    pic, panels, _ = _shape_picture(model, _bend(model), "t")
    rgb = _rgb(pic).sum(axis=2)
    for p in panels:
        x, y, length_mm, length_px = p.bar
        assert length_px == pytest.approx(length_mm * p.view.scale)
        row = rgb[round(y), :] < 3 * 128  # the bar is black, drawn from x
        run = np.flatnonzero(~row[round(x):])[0]
        assert abs(run - length_px) <= 1.5, (p.label, run, length_px)
    front = panels[1]
    assert front.vbar is not None and panels[0].vbar is None and panels[2].vbar is None
    x, y, length_mm, length_px = front.vbar
    assert length_px == pytest.approx(length_mm * front.view.scale * front.stretch)
    col = rgb[:, round(x)] < 3 * 128  # the vertical bar rises from y
    run = np.flatnonzero(~col[:round(y)][::-1])[0]
    assert abs(run - length_px) <= 1.5, (run, length_px)


def test_drawing_a_shape_never_imports_pyplot(tmp_path):
    code = textwrap.dedent(f"""
        import sys
        from types import SimpleNamespace
        import numpy as np
        from fabgen.stages.verify_report import draw_shape
        nodes = np.array([[0, 0, 0], [0, 1, 0], [0.2, 1, 0.05], [0.2, 0, 0.0]])
        model = SimpleNamespace(nodes=nodes, elements=np.array([[0, 1], [1, 2], [2, 3], [3, 0]]),
                                supports=np.array([[True] * 6, [False] * 6, [False] * 6,
                                                   [True] * 6]))
        disp = np.zeros((4, 6)); disp[1:3, 2] = -0.01
        draw_shape({str(tmp_path / "s.png")!r}, model, disp, "tiny", loaded=np.array([1]))
        print("pyplot" if "matplotlib.pyplot" in sys.modules else "no pyplot",
              "matplotlib" if "matplotlib" in sys.modules else "no matplotlib")
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         check=True)
    assert out.stdout.split() == ["no", "pyplot", "no", "matplotlib"]
    assert (tmp_path / "s.png").read_bytes().startswith(b"\x89PNG")
