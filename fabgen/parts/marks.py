"""Where a part's id mark goes: a single-stroke text (:mod:`fabgen.parts.stroke_font`) that the
machine etches (waterjet) or scores (laser) on the part, so that every cut part can be told
apart on the bench.

The mark sits where the material holds its whole box with a margin all round, so that it never
runs onto an edge or into a hole (an etch or a score is shallow, but it does not belong on a
web at the cutting limit): candidate centres on a fine grid inside the material, at least the
margin and half the text's height from its edges, each text box tested whole against the
material; of those that fit, the one farthest from an edge. The largest height that fits wins,
horizontal before vertical; a part with no room for the smallest height is left unmarked (the
BOM says so).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from fabgen.parts.stroke_font import stroke_text, text_size

#: text heights tried, largest first [mm]: below 1 mm a jet's etch does not read
MARK_HEIGHTS_MM = (3.0, 2.5, 2.0, 1.6, 1.2, 1.0)
#: material kept all round a mark's box [mm]
MARK_MARGIN_MM = 0.5
#: candidate centres are tried on this grid [mm]
GRID_MM = 0.5


@dataclass(frozen=True, slots=True, kw_only=True)
class Mark:
    """A placed id mark: the text, its centre (x, y) and height [mm], whether it reads upwards."""

    text: str
    x_mm: float
    y_mm: float
    height_mm: float
    vertical: bool

    def strokes(self) -> list[np.ndarray]:
        """The mark's open polylines, each (k, 2) [mm], in the part's frame."""
        return stroke_text(self.text, self.height_mm, (self.x_mm, self.y_mm), self.vertical)


def place_mark(material: Polygon, text: str, margin_mm: float,
               heights_mm=MARK_HEIGHTS_MM) -> Mark | None:
    """The mark of ``text`` on ``material`` (the finished part, holes cut) with ``margin_mm`` of
    material all round it, or None where no height fits."""
    shapely.prepare(material)
    core = material.buffer(-(margin_mm + min(heights_mm) / 2), join_style="mitre")
    if core.is_empty:
        return None
    x0, y0, x1, y1 = core.bounds
    gx, gy = (a.ravel() for a in np.meshgrid(np.arange(x0, x1 + GRID_MM, GRID_MM),
                                             np.arange(y0, y1 + GRID_MM, GRID_MM),
                                             indexing="ij"))
    inside = shapely.contains_xy(core, gx, gy)
    gx, gy = gx[inside], gy[inside]
    room = shapely.distance(shapely.points(gx, gy), material.boundary)  # to the nearest edge
    for h in heights_mm:
        w, _ = text_size(text, h)
        ok = room >= margin_mm + h / 2
        for vertical in (False, True):
            bw, bh = ((h, w) if vertical else (w, h))
            bw, bh = bw / 2 + margin_mm, bh / 2 + margin_mm
            i = np.flatnonzero(ok)
            fits = shapely.contains(material, shapely.box(gx[i] - bw, gy[i] - bh, gx[i] + bw,
                                                          gy[i] + bh))
            if fits.any():
                i = i[fits]
                k = i[np.argmax(room[i])]  # the roomiest spot
                return Mark(text=text, x_mm=round(float(gx[k]), 3), y_mm=round(float(gy[k]), 3),
                            height_mm=h, vertical=vertical)
    return None
