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


def row_chords(polygon, xs: np.ndarray, ys: np.ndarray):
    """The grid points ``xs`` x ``ys`` inside ``polygon`` by the even-odd rule along each row
    (each edge taken half-open in y): (rows, first x index, past the last x index) of each
    chord between two edge crossings, without testing every point of a big lattice's box."""
    polys = shapely.get_parts(polygon)
    rings = [np.asarray(r.coords) for p in polys for r in (p.exterior, *p.interiors)]
    a = np.concatenate([c[:-1] for c in rings])
    b = np.concatenate([c[1:] for c in rings])
    y_lo, y_hi = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    r0 = np.searchsorted(ys, y_lo, side="left")  # the rows with y_lo <= y < y_hi
    r1 = np.searchsorted(ys, y_hi, side="left")
    n = np.maximum(r1 - r0, 0)
    edge = np.repeat(np.arange(len(a)), n)
    row = np.repeat(r0 - np.cumsum(n) + n, n) + np.arange(n.sum())
    t = (ys[row] - a[edge, 1]) / (b[edge, 1] - a[edge, 1])
    x_cross = a[edge, 0] + t * (b[edge, 0] - a[edge, 0])
    order = np.lexsort((x_cross, row))
    row, x_cross = row[order], x_cross[order]
    # crossings pair up along each row: (1st, 2nd), (3rd, 4th), ...
    first = np.r_[True, row[1:] != row[:-1]]
    rank = np.arange(len(row)) - np.maximum.accumulate(np.where(first, np.arange(len(row)), 0))
    start = rank % 2 == 0
    start_i = np.flatnonzero(start)
    end_i = start_i + 1
    ok = end_i < len(row)
    start_i, end_i = start_i[ok], end_i[ok]
    ok = row[end_i] == row[start_i]
    start_i, end_i = start_i[ok], end_i[ok]
    lo = np.searchsorted(xs, x_cross[start_i], side="right")  # first x > the chord's start
    hi = np.searchsorted(xs, x_cross[end_i], side="left")  # past the last x < its end
    return row[start_i], lo, np.maximum(hi, lo)


def candidate_centres(material: Polygon, margin_mm: float, heights_mm=MARK_HEIGHTS_MM):
    """(x, y) (k,) [mm]: the :data:`GRID_MM` grid points at least the margin and half the
    smallest text height inside ``material``, where a mark's centre may go; None where there
    is no such room."""
    core = material.buffer(-(margin_mm + min(heights_mm) / 2), join_style="mitre")
    if core.is_empty:
        return None
    x0, y0, x1, y1 = core.bounds
    xs, ys = np.arange(x0, x1 + GRID_MM, GRID_MM), np.arange(y0, y1 + GRID_MM, GRID_MM)
    rows, lo, hi = row_chords(core, xs, ys)
    count = hi - lo
    ix = np.repeat(lo - np.cumsum(count) + count, count) + np.arange(count.sum())
    iy = np.repeat(rows, count)
    # in the order the full grid had them (x-major): the choice's tie-break is the first
    order = np.lexsort((iy, ix))
    gx, gy = xs[ix[order]], ys[iy[order]]
    shapely.prepare(core)
    inside = shapely.contains_xy(core, gx, gy)  # not on an edge the row runs along
    return gx[inside], gy[inside]


def room_bound(material: Polygon, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """(k,) an upper bound on each point's distance [mm] to the nearest edge of ``material``
    (the points inside it): the distance to the nearest point of a :data:`GRID_MM` grid over
    the material's box (one cell beyond it) that lies outside it by the even-odd rule, which
    the straight way there crosses an edge to reach (a Euclidean distance transform of the
    grid's inside mask; within a cell's half-diagonal of the exact distance where the outside
    is wider than a cell)."""
    from scipy.ndimage import distance_transform_edt

    mx0, my0, mx1, my1 = material.bounds
    ox, oy = float(gx.min()), float(gy.min())  # the grid's origin on a candidate
    i0 = int(np.floor((mx0 - ox) / GRID_MM)) - 1
    j0 = int(np.floor((my0 - oy) / GRID_MM)) - 1
    xs = ox + GRID_MM * np.arange(i0, int(np.ceil((mx1 - ox) / GRID_MM)) + 2)
    ys = oy + GRID_MM * np.arange(j0, int(np.ceil((my1 - oy) / GRID_MM)) + 2)
    rows, lo, hi = row_chords(material, xs, ys)
    steps = np.zeros((len(ys), len(xs) + 1), np.int32)
    np.add.at(steps, (rows, lo), 1)
    np.add.at(steps, (rows, hi), -1)
    inside = np.cumsum(steps[:, :-1], axis=1) > 0
    dist = distance_transform_edt(inside, sampling=GRID_MM)
    ix = np.clip(np.rint((gx - ox) / GRID_MM).astype(np.int64) - i0, 0, len(xs) - 1)
    iy = np.clip(np.rint((gy - oy) / GRID_MM).astype(np.int64) - j0, 0, len(ys) - 1)
    # the grid's points and the candidates agree to round-off: a nanometre of slack
    return dist[iy, ix] + 1e-6


def _segment_tree(rings) -> shapely.STRtree:
    """The rings' edges as a tree of segments (the distance to a ring is to its nearest)."""
    coords = [np.asarray(r.coords) for r in rings]
    seg = np.concatenate([np.stack([c[:-1], c[1:]], axis=1) for c in coords])
    return shapely.STRtree(shapely.linestrings(seg))


def _nearest(tree: shapely.STRtree, points: np.ndarray) -> np.ndarray:
    """(k,) distance [mm] from each point to the nearest segment in ``tree``."""
    idx, dist = tree.query_nearest(points, return_distance=True, all_matches=False)
    out = np.empty(len(points))
    out[idx[0]] = dist
    return out


class _Room:
    """The distance from each candidate centre to the nearest edge of the material, measured
    only where it can decide the choice: an upper bound on every candidate's room
    (:func:`room_bound`) orders them, and they are measured exactly in chunks, in that order,
    until no unmeasured one can beat the best found. The choice is the one a full
    measurement gives: the roomiest centre whose box the material holds, ties to the first in
    grid order."""

    CHUNK = 512

    def __init__(self, material: Polygon, gx: np.ndarray, gy: np.ndarray) -> None:
        self.material, self.gx, self.gy = material, gx, gy
        self._all = _segment_tree([material.exterior, *material.interiors])
        self.upper = room_bound(material, gx, gy)
        self.order = np.argsort(-self.upper, kind="stable")
        self.room = np.full(len(gx), np.nan)

    def _measure(self, i: np.ndarray) -> np.ndarray:
        todo = i[np.isnan(self.room[i])]
        if len(todo):
            self.room[todo] = _nearest(self._all, shapely.points(self.gx[todo], self.gy[todo]))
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
