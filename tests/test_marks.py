"""Id marks (fabgen.parts.marks, fabgen.parts.stroke_font): single-stroke text placed where the
material holds it with a margin all round."""

import numpy as np
import pytest
import shapely

from fabgen.parts.stroke_font import GLYPHS, stroke_text, text_size
from fabgen.parts.marks import place_mark


def test_the_font_sets_every_id_character_in_its_box():
    for text in ("RU1", "RL12", "SU10", "SL7", "SP2", "S01", "T-3.5", "0123456789"):
        w, h = text_size(text, 2.0)
        strokes = stroke_text(text, 2.0, (5.0, -3.0))
        pts = np.vstack(strokes)  # the ink within the text's box, its full height
        assert np.all(pts >= [5.0 - w / 2 - 1e-9, -3.0 - h / 2 - 1e-9])
        assert np.all(pts <= [5.0 + w / 2 + 1e-9, -3.0 + h / 2 + 1e-9])
        assert np.ptp(pts[:, 1]) == pytest.approx(h) and np.ptp(pts[:, 0]) > w - 0.7
        turned = np.vstack(stroke_text(text, 2.0, (0.0, 0.0), vertical=True))
        assert np.ptp(turned[:, 0]) == pytest.approx(h) and np.ptp(turned[:, 1]) <= w + 1e-9
    assert set("RULSPC0123456789") <= set(GLYPHS)
    with pytest.raises(ValueError, match="no 'Q'"):
        stroke_text("Q1", 2.0)


def test_a_mark_fits_whole_with_its_margin_or_is_not_placed():
    # a 40 x 10 mm plate with a 6 mm hole in its middle: the mark goes beside the hole
    plate = shapely.box(0, 0, 40, 10).difference(shapely.Point(20, 5).buffer(3))
    m = place_mark(plate, "SU10", 0.5)
    assert m is not None and m.height_mm == 3.0 and not m.vertical
    pts = np.vstack(m.strokes())
    w, h = text_size("SU10", m.height_mm)
    box = shapely.box(m.x_mm - w / 2 - 0.5, m.y_mm - h / 2 - 0.5, m.x_mm + w / 2 + 0.5,
                      m.y_mm + h / 2 + 0.5)
    assert plate.contains(box) and shapely.contains_xy(plate, pts[:, 0], pts[:, 1]).all()
    # a tall narrow web takes it upright, smaller; a strut-thin one takes none
    web = shapely.box(0, 0, 3.0, 30.0)
    m = place_mark(web, "SU10", 0.5)
    assert m is not None and m.vertical and m.height_mm <= 2.0
    assert place_mark(shapely.box(0, 0, 1.5, 30.0), "SU10", 0.5) is None


def _brute_force_mark(material, text, margin_mm):
    """The mark by measuring every candidate: what place_mark must choose (its lazy
    measurement is only faster)."""
    import numpy as np
    import shapely

    from fabgen.parts.marks import MARK_HEIGHTS_MM, Mark, candidate_centres
    from fabgen.parts.stroke_font import text_size

    centres = candidate_centres(material, margin_mm)  # the same candidates; every one measured
    if centres is None:
        return None
    gx, gy = centres
    room = shapely.distance(shapely.points(gx, gy), material.boundary)
    for h in MARK_HEIGHTS_MM:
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
                k = i[np.argmax(room[i])]
                return Mark(text=text, x_mm=round(float(gx[k]), 3), y_mm=round(float(gy[k]), 3),
                            height_mm=h, vertical=vertical)
    return None


def test_the_lazy_search_chooses_what_measuring_every_spot_chooses():
    import numpy as np
    from shapely.geometry import Point, Polygon, box

    from fabgen.parts.marks import MARK_MARGIN_MM, place_mark

    rng = np.random.default_rng(7)
    shapes = [box(0, 0, 120, 9), box(0, 0, 40, 40).difference(Point(20, 20).buffer(12)),
              Polygon([(0, 0), (80, 0), (80, 6), (40, 30), (0, 6)])]
    for _ in range(6):  # a strip with holes, as the skin's
        holes = [Point(x, y).buffer(0.4) for x, y in rng.uniform((2, 2), (148, 30), (40, 2))]
        strip = box(0, 0, 150, 32)
        for hole in holes:
            strip = strip.difference(hole)
        shapes.append(strip)
    shapes.append(box(0, 0, 3, 3))  # no room: None both ways
    for shape in shapes:
        assert place_mark(shape, "SU12", MARK_MARGIN_MM) == \
            _brute_force_mark(shape, "SU12", MARK_MARGIN_MM)


def test_the_stroke_font_writes_every_part_kind_s_id():
    """Every kind's prefix (the interior courses' RI and SI too) with its numbers is etched."""
    from fabgen.parts.planes import Kind
    from fabgen.parts.stroke_font import stroke_text

    for kind in Kind:
        assert stroke_text(f"{kind.value}0123456789", 2.0, (0.0, 0.0), False)
