"""A picture of one snap-fit crossing as the placed parts make it: ``preview/joints/snap-fit.png``.

Two sections through the same crossing, drawn from the part solids' outlines placed by their
4 x 4 transforms (what the fit check tests), so a builder sees how the parts meet before cutting:

* in the rib's plane (x, z): the rib half, and the stringer cells' material where they pass
  through the rib's thickness (the tongue in the rib's slot, the barb latching under its end);
* in the stringer's plane (y, z): the stringer cells, and the rib's material where it passes
  through the stringers' thickness (the rib above the seat, the barb under the tongues).

The title gives the arm, the barb and the latch as measured (:func:`fabgen.model3d.snap_engagement`).
"""

from __future__ import annotations

import os

import numpy as np
import shapely
from shapely.geometry import LineString, box

from fabgen.joints import JointKind, JointSet
from fabgen.model3d import PlacedWing, snap_engagement

RIB_FILL, STRINGER_FILL, EDGE = "#9fb8d6", "#e8a0a0", "#333333"
#: the window around the node [mm]: half its width, and below the latch / above the surface
HALF_WIDTH_MM, BELOW_MM, ABOVE_MM = 8.0, 2.0, 1.5


def _in_plane(placed: PlacedWing, k: int, h_row: int) -> shapely.Geometry:
    """Instance ``k``'s material in its own plane as (wing coordinate ``h_row``, z) [mm]."""
    m = placed.matrices[k]
    poly = placed.type_polygons[placed.type_ids[k]]
    return shapely.affinity.affine_transform(poly, [m[h_row, 0], m[h_row, 1], m[2, 0], m[2, 1],
                                                    m[h_row, 3], m[2, 3]])


def _through(poly: shapely.Geometry, at: float, half: float, window) -> list[np.ndarray]:
    """Where ``poly`` (another part, in its own plane) passes through a plate of thickness 2 half
    centred on ``at``: its material along the two faces, as rectangles in the viewed plane
    (across the plate: at +- half) [mm]."""
    out = []
    for face in (at - half + 1e-3, at + half - 1e-3):
        cut = poly.intersection(LineString([(face, window[1]), (face, window[3])]))
        for g in getattr(cut, "geoms", [cut]):
            if g.length > 0:
                lo, hi = g.bounds[1], g.bounds[3]
                out.append((lo, hi))
    merged = shapely.union_all([box(-half, lo, half, hi) for lo, hi in out]) if out else None
    if merged is None or merged.is_empty:
        return []
    return [np.asarray(g.exterior.coords) for g in getattr(merged, "geoms", [merged])]


def _loops(geom) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(exteriors, holes) of a (multi)polygon as coordinate arrays."""
    ext, holes = [], []
    for g in getattr(geom, "geoms", [geom]):
        if g.geom_type != "Polygon" or g.is_empty:
            continue
        ext.append(np.asarray(g.exterior.coords))
        holes += [np.asarray(r.coords) for r in g.interiors]
    return ext, holes


def snap_fit_picture(path: str | os.PathLike, placed: PlacedWing, joints: JointSet,
                     thickness_mm: float, dpi: int = 150) -> bool:
    """Draw the first upper snap-fit crossing, one at an interior rib where there is one (see
    the module docstring); False when the wing has none."""
    from fabgen.stages.raster import Picture, View

    rows, reach, gap = snap_engagement(placed, joints, thickness_mm)
    upper = [i for i, r in enumerate(rows) if joints.sign[r] > 0]
    if not upper:
        return False
    both = [i for i in upper if joints.parts[rows[i], 2] >= 0]  # an interior rib: two cells
    i = (both or upper)[0]
    r = int(rows[i])
    rib, cells = int(joints.parts[r, 0]), [int(c) for c in joints.parts[r, 1:3] if c >= 0]
    x, y, _ = joints.position_mm[r]
    sz = joints.sizes
    t = thickness_mm
    z_lo = joints.pad_z_mm[r] - sz.snap_flat - sz.snap_ramp - BELOW_MM
    z_hi = joints.surface_z_mm[r] + ABOVE_MM
    pt = dpi / 72.0
    W, H = round(8.0 * dpi), round(4.9 * dpi)
    top, bottom, margin = 1.0 * dpi, H - 0.45 * dpi, 0.25 * dpi
    pic = Picture(W, H)
    panels = (("in the rib's plane", 0, x, [rib], cells, 1),
              ("in the stringers' plane", 1, y, cells, [rib], 0))
    for n, (what, h_row, centre, mine, others, o_row) in enumerate(panels):
        window = (centre - HALF_WIDTH_MM, z_lo, centre + HALF_WIDTH_MM, z_hi)
        left = margin + n * W / 2
        view = View.fit(window, (left, top, left + W / 2 - 2 * margin, bottom))
        clip = box(*window)
        own = shapely.union_all([_in_plane(placed, k, h_row) for k in mine]).intersection(clip)
        ext, holes = _loops(own)
        pic.polygons(view.px_many(ext), fill=RIB_FILL if h_row == 0 else STRINGER_FILL,
                     colour=EDGE, width=0.6 * pt)
        pic.polygons(view.px_many(holes), fill="#ffffff", colour=EDGE, width=0.6 * pt)
        # the other parts' material where it passes through this part's thickness
        at = joints.position_mm[r, o_row]
        for k in others:
            seen = _in_plane(placed, k, o_row)
            loops = _through(seen, at, t / 2, (0, window[1], 0, window[3]))
            loops = [lp + [centre, 0.0] for lp in loops]
            pic.polygons(view.px_many(loops), fill=STRINGER_FILL if h_row == 0 else RIB_FILL,
                         colour=EDGE, width=0.6 * pt)
        pic.text(left + (W / 2 - 2 * margin) / 2, top - 0.08 * dpi, what, size=8 * pt,
                 anchor="md")
        pic.scale_bar(view, left, bottom + 0.2 * dpi, max_px=0.3 * (W / 2), size=7 * pt)
    names = joints.names
    title = (f"snap-fit: {names[rib]} on {' + '.join(names[c] for c in cells)} at"
             f" x = {x:.1f}, y = {y:.1f} mm")
    sub = (f"arm {sz.snap_width:g} x {sz.snap_length:g} mm, barb {reach[i]:.2f} mm into the"
           f" stringers' plane, {gap[i]:.2f} mm under the tongue's end (measured); strain"
           f" {sz.snap_strain:.2g}")
    pic.text(W / 2, 0.08 * dpi, title, size=9.5 * pt, anchor="ma")
    pic.text(W / 2, 0.33 * dpi, sub, size=7.5 * pt, anchor="ma")
    pic.legend(W - margin, 0.58 * dpi, [("rib half", RIB_FILL, 6 * pt, False),
                                        ("stringer cells", STRINGER_FILL, 6 * pt, False)],
               size=7 * pt)
    pic.write_png(path)
    return True
