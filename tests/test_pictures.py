"""Preview PNGs render from the written DXF."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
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
