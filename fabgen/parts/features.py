"""Joint features cut into or added to part outlines, each checked for topology.

A feature must never cut through a strut or open a cut-out to the outside: after each one the
outline must still be one valid polygon with the same number of cut-outs, or a
:class:`~fabgen.errors.GeometryError` names the part and the feature.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, box

from fabgen.errors import GeometryError


def as_polygon(geom, part: str, feature: str) -> Polygon:
    """``geom`` as one valid Polygon, or a GeometryError naming ``part`` and ``feature``."""
    if isinstance(geom, MultiPolygon):
        pieces = [g for g in geom.geoms if g.area > 1e-6]
        if len(pieces) == 1:
            geom = pieces[0]
        else:
            where = ", ".join(f"{g.area:.3g} mm^2 at x {g.bounds[0]:.1f}-{g.bounds[2]:.1f}"
                              for g in pieces[:3])
            raise GeometryError(f"part {part}: {feature} leaves {len(pieces)} separate pieces"
                                f" ({where})")
    if geom.geom_type == "GeometryCollection":
        polys = [g for g in geom.geoms if g.geom_type == "Polygon" and g.area > 1e-6]
        if len(polys) != 1:
            raise GeometryError(f"part {part}: {feature} does not give one polygon")
        geom = polys[0]
    if not isinstance(geom, Polygon) or geom.is_empty:
        raise GeometryError(f"part {part}: {feature} gives no material")
    if not geom.is_valid:
        raise GeometryError(f"part {part}: {feature} gives an invalid outline"
                            f" ({shapely.is_valid_reason(geom)})")
    return geom


def fill_small_cutouts(poly: Polygon, min_hole_mm: float) -> Polygon:
    """Fill every cut-out whose inscribed circle is smaller than ``min_hole_mm`` [mm]."""
    keep = [ring for ring in poly.interiors
            if not Polygon(ring).buffer(-min_hole_mm / 2, join_style="mitre").is_empty]
    return Polygon(poly.exterior, keep)


def smooth(poly: Polygon, radius_mm: float, part: str, *, close_mm: float | None = None,
           keep=None) -> Polygon:
    """Morphological opening (``radius_mm``) then closing (``close_mm``, default the same) with
    mitred joins: removes slivers and steps that leave no room for an inside-corner fillet and
    the tips of cut-outs narrower than 2 x close_mm; real corners stay sharp (the DXF writer
    rounds them with true arcs).

    A mitred closing is not extensive: where it fills a cut-out's tip clipped by a straight edge
    and erodes back, the mitre restores the tip to where its two long edges meet, taking material
    that was there. Where that happens next to ``keep`` (a region, optional), the round closing's
    result is used instead: the clipped tip filled up to where the cut-out is 2 x close_mm wide,
    ending in an arc of close_mm (whole pieces, so no step is left where ``keep`` ends)."""
    r, c = radius_mm, close_mm or radius_mm
    opened = poly.buffer(-r, join_style="mitre").buffer(r, join_style="mitre")
    closed = opened.buffer(c, join_style="mitre").buffer(-c, join_style="mitre")
    if keep is not None and opened.intersection(keep).difference(closed).area > 1e-6:
        rounded = opened.buffer(c, quad_segs=8).buffer(-c, quad_segs=8)
        extra = rounded.difference(closed)
        pieces = [g for g in getattr(extra, "geoms", [extra]) if g.geom_type == "Polygon"
                  and g.area > 1e-2 and g.intersects(keep)]  # not the crumbs [mm^2]
        if pieces:  # the seams closed by a 1 µm closing: no needle cracks along them
            closed = closed.union(shapely.union_all(pieces)).buffer(
                1e-3, join_style="mitre").buffer(-1e-3, join_style="mitre")
    if isinstance(closed, MultiPolygon):  # crumbs the opening cut off a thin neck: not part
        pieces = sorted(closed.geoms, key=lambda g: g.area, reverse=True)  # of the part
        if sum(g.area for g in pieces[1:]) <= CRUMB_MM2:
            closed = pieces[0]
    return as_polygon(closed, part, "smoothing")


#: material the smoothing may separate from a part and leave out (a tip beyond a neck too
#: thin to cut; 5 mm^2 with 1 mm webs, 12 with the 1.5 mm default: e325's nose at 200 mm
#: chord leaves 5.1) [mm^2]
CRUMB_MM2 = 12.0


def round_inside_corners(poly: Polygon, radius_mm: float, part: str) -> Polygon:
    """Closing with round joins: every concave corner becomes an arc of ``radius_mm`` (as a
    fine polyline). The fallback for junctions too cramped for a single tangent arc."""
    out = poly.buffer(radius_mm, quad_segs=8).buffer(-radius_mm, quad_segs=8, join_style="mitre")
    out = out.simplify(0.02 * radius_mm)  # drop the micro-segments erosion leaves at convex corners
    return as_polygon(out, part, "corner rounding")


def subtract_checked(poly: Polygon, cut, part: str, feature: str) -> Polygon:
    """``poly - cut`` keeping one polygon and the number of cut-outs."""
    out = as_polygon(poly.difference(cut), part, feature)
    if len(out.interiors) != len(poly.interiors):
        raise GeometryError(f"part {part}: {feature} changes the cut-outs"
                            f" ({len(poly.interiors)} -> {len(out.interiors)}): it would cut"
                            " through a strut or open a cut-out")
    return out


def add_checked(poly: Polygon, extra, part: str, feature: str) -> Polygon:
    """``poly | extra`` keeping one polygon and the number of cut-outs."""
    out = as_polygon(poly.union(extra), part, feature)
    if len(out.interiors) != len(poly.interiors):
        raise GeometryError(f"part {part}: {feature} changes the cut-outs"
                            f" ({len(poly.interiors)} -> {len(out.interiors)})")
    return out


def slot(u_mm: float, v_open_mm: float, v_bottom_mm: float, width_mm: float) -> Polygon:
    """A slot of ``width_mm`` centred on u, from the open end v_open (past the part's edge) to
    its closed end v_bottom. The closed end's corners get the inside-radius fillet; the mating
    slot stops short by that radius (see :mod:`fabgen.parts.outline`), so the parts seat."""
    lo, hi = sorted((v_open_mm, v_bottom_mm))
    return box(u_mm - width_mm / 2, lo, u_mm + width_mm / 2, hi)


def rects(centres: np.ndarray, half_u: float, v_lo: np.ndarray | float,
          v_hi: np.ndarray | float) -> Polygon:
    """Union of axis-aligned rectangles [u - half_u, u + half_u] x [v_lo, v_hi] (vectorised)."""
    centres = np.asarray(centres, dtype=np.float64)
    v_lo = np.broadcast_to(v_lo, centres.shape)
    v_hi = np.broadcast_to(v_hi, centres.shape)
    return shapely.union_all(shapely.box(centres - half_u, v_lo, centres + half_u, v_hi))


def swept(geom, shift) -> Polygon:
    """The exact Minkowski sum of a polygon (or several) and the segment [0, shift] (2-D):
    the region it passes through as it moves by ``shift`` [mm].

    A point x is in it when the segment [x - shift, x] meets the polygon: x itself or x - shift
    is in it, or the segment leaves it through an edge facing along ``shift``, so the polygon,
    its copy moved by ``shift`` and what its front edges sweep make it. Consecutive front edges
    run one way across ``shift`` (each one's outward normal is along it): each run sweeps a
    band, the run and its copy, one simple polygon."""
    shift = np.asarray(shift, dtype=np.float64)
    pieces = [geom, shapely.affinity.translate(geom, *shift)]
    for poly in shapely.get_parts(geom):
        poly = shapely.geometry.polygon.orient(poly, sign=1.0)  # material left of every edge
        for ring in (poly.exterior, *poly.interiors):
            c = np.asarray(ring.coords)[:-1]
            d = np.roll(c, -1, axis=0) - c
            front = d[:, 1] * shift[0] - d[:, 0] * shift[1] > 0  # the outward normal (dy, -dx)
            if not front.any():
                continue
            if front.all():  # cannot be: a closed ring turns back across the shift
                front[np.argmin(d[:, 1] * shift[0] - d[:, 0] * shift[1])] = False
            at = int(np.flatnonzero(~front)[0]) + 1  # start just after a back edge
            c, front = np.roll(c, -at, axis=0), np.roll(front, -at)
            starts = np.flatnonzero(front & ~np.r_[False, front[:-1]])
            ends = np.flatnonzero(front & ~np.r_[front[1:], False])
            n = len(c)
            for i, j in zip(starts, ends):
                run = c[np.arange(i, j + 2) % n]  # the run's edges' vertices
                pieces.append(shapely.Polygon(np.concatenate([run, run[::-1] + shift])))
    return shapely.union_all(pieces)
