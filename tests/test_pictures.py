"""Preview PNGs: drawn from the part geometry by generate (fabgen.stages.raster, no matplotlib);
the written DXF rendered for reviews."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
from PIL import Image
from fabrication_samples import rib_part

from fabgen.io.dxf import write_part_dxf
from fabgen.stages.pictures import render_dxf_png


def test_render_part_png(tmp_path: Path):
    dxf = tmp_path / "RB01_mm.dxf"
    png = tmp_path / "RB01.png"
    write_part_dxf(dxf, rib_part())
    render_dxf_png(dxf, png, dpi=60)
    img = mpimg.imread(png)
    assert img.shape[1] > img.shape[0] > 10  # a rib is wide and flat
    rgb = img[..., :3]
    assert np.mean(rgb > 0.95) > 0.8  # white background
    red = (rgb[..., 0] > 0.6) & (rgb[..., 1] < 0.4) & (rgb[..., 2] < 0.4)
    dark = rgb.max(axis=-1) < 0.3
    assert red.sum() > 50 and dark.sum() > 50  # CUT_INNER red, CUT_OUTER black on white


def _colour_masks(png: Path):
    rgb = np.asarray(Image.open(png).convert("RGB"), dtype=np.float64) / 255.0
    red = (rgb[..., 0] - rgb[..., 1] > 0.3) & (rgb[..., 0] - rgb[..., 2] > 0.3)  # thin lines blend
    dark = rgb.max(axis=-1) < 0.45
    return rgb, red, dark


def test_part_preview_from_geometry(tmp_path: Path):
    """Drawn from the part itself (no DXF read back): outer contour black, cut-outs red, with a
    title and a scale bar in mm; a long part also gets an enlarged detail panel. The same part
    gives the same bytes."""
    from fabrication_samples import spar_sheet_part, strip_part

    from fabgen.stages.pictures import part_preview

    for part in (rib_part(), strip_part(), spar_sheet_part()):
        png = tmp_path / f"{part.part_id}.png"
        part_preview(png, part, dpi=80)
        rgb, red, dark = _colour_masks(png)
        assert np.mean(rgb > 0.95) > 0.5 and red.sum() > 50 and dark.sum() > 50
        assert rgb.shape[1] == round(12.0 * 80)  # PREVIEW_WIDTH_IN at the dpi asked for
    # the strip (1000 x 40 mm) has a detail panel, so its picture is taller than a plain one
    strip, rib = (np.asarray(Image.open(tmp_path / f"{n}.png")) for n in ("ST01", "RB01"))
    assert strip.shape[0] > rib.shape[0]
    again = tmp_path / "again.png"
    part_preview(again, strip_part(), dpi=80)
    assert again.read_bytes() == (tmp_path / "ST01.png").read_bytes()


def test_previews_do_not_load_pyplot(tmp_path: Path):
    """The cut-file previews are drawn by Pillow: pyplot (slow to load and draw) stays out; a
    fresh process draws the same bytes as this one."""
    from fabgen.stages.pictures import part_preview

    code = ("import sys; from fabrication_samples import rib_part;"
            " from fabgen.stages.pictures import part_preview;"
            f" part_preview({str(tmp_path / 'p.png')!r}, rib_part(), dpi=60);"
            " assert 'matplotlib.pyplot' not in sys.modules, 'pyplot loaded'")
    tests = str(Path(__file__).resolve().parent)  # the samples' folder, as pytest's pythonpath
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [tests, *filter(None, [os.environ.get("PYTHONPATH")])])}
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1], timeout=120, env=env)
    assert run.returncode == 0, run.stderr[-2000:]
    assert (tmp_path / "p.png").stat().st_size > 1000
    part_preview(tmp_path / "here.png", rib_part(), dpi=60)
    assert (tmp_path / "here.png").read_bytes() == (tmp_path / "p.png").read_bytes()


def test_sheet_preview_from_geometry(tmp_path: Path):
    from fabrication_samples import square_part

    from fabgen.nest import nest_parts
    from fabgen.stages.pictures import sheet_preview

    parts = [rib_part(quantity=4), square_part(quantity=3)]
    (sheet,) = nest_parts(parts, sheet_width_mm=600.0, sheet_height_mm=300.0, spacing_mm=3.0,
                          margin_mm=5.0, backend="rectpack")
    png = tmp_path / "sheet-01.png"
    sheet_preview(png, sheet, {p.part_id: p for p in parts}, n_sheets=1, dpi=80)
    rgb, red, dark = _colour_masks(png)
    blue = (rgb[..., 2] - rgb[..., 0] > 0.3) & (rgb[..., 2] - rgb[..., 1] > 0.2)
    assert rgb.shape[1] > rgb.shape[0] and red.sum() > 50 and dark.sum() > 50 and blue.sum() > 50


def test_flattened_bulge_ring_matches_the_reference():
    from fabgen.parts.flat import flatten_bulge_ring
    from fabgen.stages.pictures import flatten_bulge_ring_closed

    ext, ints = rib_part().bulge_rings()
    for ring in (ext, *ints):
        fast = flatten_bulge_ring_closed(ring, 0.01)
        ref = flatten_bulge_ring(ring, 0.01)
        assert np.allclose(fast[:-1], ref, atol=1e-9) and np.array_equal(fast[0], fast[-1])
