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
    centres = candidate_centres(material, margin_mm, heights_mm)
    if centres is None:
        return None
    gx, gy = centres
    room = _Room(material, gx, gy)
    for h in heights_mm:
        w, _ = text_size(text, h)
        for vertical in (False, True):
            bw, bh = ((h, w) if vertical else (w, h))
            k = room.best_fit(margin_mm + h / 2, bw / 2 + margin_mm, bh / 2 + margin_mm)
            if k is not None:
                return Mark(text=text, x_mm=round(float(gx[k]), 3), y_mm=round(float(gy[k]), 3),
                            height_mm=h, vertical=vertical)
    return None


def candidate_centres(material: Polygon, margin_mm: float, heights_mm=MARK_HEIGHTS_MM):
    """(x, y) (k,) [mm]: the :data:`GRID_MM` grid points at least the margin and half the
    smallest text height inside ``material``, where a mark's centre may go; None where there
    is no such room."""
    core = material.buffer(-(margin_mm + min(heights_mm) / 2), join_style="mitre")
    if core.is_empty:
        return None
    x0, y0, x1, y1 = core.bounds
    gx, gy = (a.ravel() for a in np.meshgrid(np.arange(x0, x1 + GRID_MM, GRID_MM),
                                             np.arange(y0, y1 + GRID_MM, GRID_MM),
                                             indexing="ij"))
    shapely.prepare(core)
    inside = shapely.contains_xy(core, gx, gy)
    return gx[inside], gy[inside]


class _Room:
    """The distance from each candidate centre to the nearest edge of the material, measured
    only where it can decide the choice: the distance to the outer contour alone bounds it from
    above, so candidates are taken in the order of that bound and measured in chunks until no
    unmeasured one can beat the best found. The choice is the one a full measurement gives: the
    roomiest centre whose box the material holds, ties to the first in grid order."""

    CHUNK = 512

    def __init__(self, material: Polygon, gx: np.ndarray, gy: np.ndarray) -> None:
        self.material, self.gx, self.gy = material, gx, gy
        self.points = shapely.points(gx, gy)
        self.boundary = material.boundary
        self.upper = shapely.distance(self.points, material.exterior)  # >= the room
        self.order = np.argsort(-self.upper, kind="stable")
        self.room = np.full(len(gx), np.nan)

    def _measure(self, i: np.ndarray) -> np.ndarray:
        todo = i[np.isnan(self.room[i])]
        if len(todo):
            self.room[todo] = shapely.distance(self.points[todo], self.boundary)
        return self.room[i]

    def best_fit(self, least_room: float, half_w: float, half_h: float) -> int | None:
        """The roomiest candidate with at least ``least_room`` whose box (half sizes) fits."""
        best, best_room = None, -np.inf
        n, pos, chunk = len(self.order), 0, self.CHUNK
        while pos < n:
            i = self.order[pos:pos + chunk]
            if self.upper[i[0]] < max(best_room, least_room):
                break  # nothing left can reach the best found, or the least room
            r = self._measure(i)
            take = (r >= least_room) & (r >= best_room)
            j, rj = i[take], r[take]
            if len(j):
                fits = shapely.contains(self.material, shapely.box(
                    self.gx[j] - half_w, self.gy[j] - half_h, self.gx[j] + half_w,
                    self.gy[j] + half_h))
                jf, rf = j[fits], rj[fits]
                if len(jf):
                    top = rf.max()
                    k = int(jf[rf == top].min())
                    if top > best_room or (top == best_room and k < best):
                        best, best_room = k, float(top)
            pos += len(i)
            chunk = min(2 * chunk, 1 << 16)
        return best
