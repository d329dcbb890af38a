"""Bridges (tabs) that hold a small part in the sheet's skeleton while the jet cuts round it.

A small part cut free can tip into the jet or drop between the bed's slats. A bridge is a
short length of its outer contour left uncut: the outer contour is drawn as open pieces with a
gap at each bridge (FABRICATION.md: off by default, 0.5-1 mm, drawn into the contour). The jet
stops with its centre on a piece's end and eats half the kerf beyond it, so the gap drawn is
``machine.bridge_width_mm`` (the material left) plus the kerf. The shop snaps the part out and
files the stubs flush.

Where: on the longest straight edges of the part's convex outline (where a file reaches the
stub: never inside a slot, a notch or between feet), centred on the edge and at least a corner
radius and a bridge width from its ends, spread round the part (each next bridge as far from
the others as the edges allow). Only the sheet files carry them: the part's own file is the
part.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

#: how far a bridge edge must lie on the part's convex outline [mm]: the hull's edges are the
#: part's own, to the output grid
ON_HULL_MM = 1e-3
#: the next bridge goes on an edge at least this fraction of the longest candidate's length
#: where there is one (a bridge on each long side holds a part better than one on its end)
LONG_EDGE = 0.5


@dataclass(frozen=True, slots=True, kw_only=True)
class Bridges:
    """The bridges of one part type's outer contour, in part-local coordinates.

    edges : (k,) indices of the exterior ring's straight edges that carry one
    centres_mm : (k, 2) each bridge's centre on its edge [mm]
    width_mm : the gap left uncut along the edge [mm]
    """

    edges: np.ndarray
    centres_mm: np.ndarray
    width_mm: float

    @property
    def count(self) -> int:
        return int(len(self.edges))


def is_small(part, below_mm: float) -> bool:
    """A part whose longer side is under ``below_mm`` [mm] (it can drop through the bed)."""
    x0, y0, x1, y1 = part.outline.bounds
    return max(x1 - x0, y1 - y0) < below_mm


def place_bridges(ring: np.ndarray, width_mm: float, count: int,
                  corner_mm: float) -> Bridges:
    """Up to ``count`` bridges on the exterior bulge ring ``ring`` ((n, 3) x, y, bulge, closed,
    counter-clockwise) [mm]: straight edges on the convex outline at least ``width_mm`` + 2 x
    (``corner_mm`` + ``width_mm``) long, the longest first, each next the farthest from those
    chosen among the edges at least :data:`LONG_EDGE` of the longest (all, where none is left;
    ties: the longer, then the lower index). Fewer where fewer edges qualify."""
    xy = ring[:, :2]
    nxt = np.roll(xy, -1, axis=0)
    length = np.hypot(*(nxt - xy).T)
    hull = shapely.convex_hull(shapely.multipoints(xy)).exterior
    mid = (xy + nxt) / 2
    on_hull = (shapely.distance(shapely.points(xy), hull) <= ON_HULL_MM) \
        & (shapely.distance(shapely.points(nxt), hull) <= ON_HULL_MM) \
        & (shapely.distance(shapely.points(mid), hull) <= ON_HULL_MM)
    ok = (ring[:, 2] == 0) & on_hull & (length >= width_mm + 2 * (corner_mm + width_mm))
    cand = np.flatnonzero(ok)
    chosen: list[int] = []
    if cand.size and count > 0:
        order = cand[np.lexsort((cand, -length[cand]))]
        chosen.append(int(order[0]))
        while len(chosen) < count:
            rest = np.array([c for c in order if c not in chosen], dtype=np.int64)
            if not rest.size:
                break
            long_ = rest[length[rest] >= LONG_EDGE * length[order[0]]]
            rest = long_ if long_.size else rest
            d = np.min(np.hypot(*(mid[rest][:, None, :] - mid[chosen][None, :, :]).transpose(2, 0, 1)),
                       axis=1)
            best = np.lexsort((rest, -length[rest], -np.round(d, 6)))[0]
            chosen.append(int(rest[best]))
    edges = np.array(sorted(chosen), dtype=np.int64)
    return Bridges(edges=edges, centres_mm=mid[edges].reshape(-1, 2), width_mm=float(width_mm))


def open_pieces(ring: np.ndarray, bridges: Bridges) -> list[np.ndarray]:
    """The exterior ring ``ring`` ((n, 3) x, y, bulge, closed) cut open at each bridge: one
    (m, 3) open polyline a bridge, from the far side of one gap round to the near side of the
    next, the last vertex's bulge 0 [mm, -]. [ring] itself without bridges."""
    if not bridges.count:
        return [ring]
    n = len(ring)
    xy = ring[:, :2]
    half = bridges.width_mm / 2
    pieces = []
    k = bridges.count
    for i in range(k):
        e0, e1 = int(bridges.edges[i]), int(bridges.edges[(i + 1) % k])
        d0 = xy[(e0 + 1) % n] - xy[e0]
        d1 = xy[(e1 + 1) % n] - xy[e1]
        start = bridges.centres_mm[i] + half * d0 / np.hypot(*d0)  # the gap's far side
        end = bridges.centres_mm[(i + 1) % k] - half * d1 / np.hypot(*d1)  # the next's near
        span = (e1 - e0) % n or n  # the vertices after e0 up to and including e1
        idx = (e0 + 1 + np.arange(span)) % n
        body = ring[idx]
        pieces.append(np.vstack([[start[0], start[1], 0.0], body, [end[0], end[1], 0.0]]))
    return pieces


def bridged_ring_area(pieces: list[np.ndarray]) -> float:
    """The area [mm^2] the pieces enclose once each gap is closed by a straight line (the
    bulges flattened), for checks."""
    pts = np.vstack([p[:, :2] for p in pieces])
    return float(Polygon(pts).area)


def gap_mm(machine) -> float:
    """The gap drawn in the contour at a bridge [mm]: the material left plus the kerf."""
    return float(machine.bridge_width_mm) + float(machine.kerf_mm)


def bridges_for(part, machine, kerf_offset_mm: float | None = None) -> Bridges | None:
    """The bridges of ``part`` (a :class:`~fabgen.parts.flat.FlatPart`) under ``machine``'s
    settings, on its outer contour as the files draw it (``kerf_offset_mm``; None: the
    machine's, half the kerf when ``machine.kerf_offset_in_dxf``), or None: bridges off, or a
    part too large to need them. Kept on the part."""
    if machine.bridge_width_mm <= 0 or not is_small(part, machine.bridge_parts_under_mm):
        return None
    if kerf_offset_mm is None:
        kerf_offset_mm = machine.kerf_mm / 2 if machine.kerf_offset_in_dxf else 0.0
    key = ("bridges", float(machine.bridge_width_mm), float(machine.kerf_mm),
           int(machine.bridges_per_part), float(kerf_offset_mm))
    if key not in part._memo:
        ext, _ = part.bulge_rings(kerf_offset_mm)
        part._memo[key] = place_bridges(ext, gap_mm(machine), int(machine.bridges_per_part),
                                        max(part.inside_radius_mm, machine.min_inside_radius_mm))
    return part._memo[key]
