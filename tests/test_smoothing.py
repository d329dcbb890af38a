"""The outline smoothing keeps the material a joint needs (naca2412-p30's pads lost their corner
beside the slot relief: a 0.936 mm web where 1.0 mm is the minimum) and leaves nothing a jet of
the minimum inside radius cannot cut."""

import shapely
from shapely.geometry import Point, Polygon, box

from fabgen.parts.features import smooth
from fabgen.parts.flat import fillet_ring


def _part_with_clipped_tip():
    """A plate with a triangular cut-out whose sharp tip is clipped by a pad: the pad's side
    is 1.1 mm tall, less than the closing's 1.8 mm."""
    plate = box(0, 0, 40, 20)
    tip = Polygon([(10, 2), (30, 2), (30, 17)])  # tip at (10, 2), 37 deg
    pad = box(8, 0, 11.5, 20)
    return plate.difference(tip.difference(pad)), pad


def test_mitred_closing_alone_takes_the_pad_corner():
    part, pad = _part_with_clipped_tip()
    plain = smooth(part, 0.5, "T", close_mm=0.9)
    assert not plain.contains(Point(11.3, 2.3))  # the pad's corner is gone: the defect


def test_kept_region_restores_the_pad_and_rounds_the_tip():
    part, pad = _part_with_clipped_tip()
    guard = Point(11, 2).buffer(1.5)
    kept = smooth(part, 0.5, "T", close_mm=0.9, keep=guard)
    assert kept.contains(Point(11.3, 2.3))
    # nothing of the part inside the guard is lost
    assert part.intersection(guard).difference(kept).area < 1e-6
    # the cut-out's new tip takes the jet's 0.5 mm fillets everywhere
    oriented = shapely.orient_polygons(kept)
    for ring in (oriented.exterior, *oriented.interiors):
        fillet_ring(shapely.get_coordinates(ring), 0.5, 0.0, "T")
    # and the rest of the outline is as the plain smoothing makes it
    far = box(20, 0, 40, 20)
    plain = smooth(part, 0.5, "T", close_mm=0.9)
    assert plain.intersection(far).symmetric_difference(kept.intersection(far)).area < 1e-6
