"""Part types that are the same outline within the cut tolerance are one type (issue 25: a
technician cannot tell them apart), unless the merged type would put material where a part
has none (a shallower slot would clash where it seats)."""

import numpy as np
from shapely.geometry import box

from fabgen.parts.catalog import _merge_same_outlines
from fabgen.parts.outline import Outline
from fabgen.parts.planes import Kind

HOLES = np.array([[5.0, 3.0, 1.5]])


def _part(slot_root: float, x0: float = 0.0, hole_dx: float = 0.0) -> Outline:
    """A 40 x 10 mm bar with a 2 mm slot from its top down to ``slot_root``, at x0."""
    poly = box(x0, 0, x0 + 40, 10).difference(box(x0 + 19, slot_root, x0 + 21, 10.5))
    return Outline(polygon=poly, round_holes=HOLES + [x0 + hole_dx, 0, 0])


def _groups(*outlines):
    return {(Kind.STRINGER_UPPER, str(i)): [(f"inst{i}", o, False)]
            for i, o in enumerate(outlines)}


def test_a_part_whose_slot_is_shallower_within_the_tolerance_is_cut_from_the_type():
    """Cut from the type, its slot is 0.03 mm deeper: the mating part seats 0.03 mm lower,
    within the seating tolerance."""
    merged = _merge_same_outlines(_groups(_part(5.0), _part(5.03, x0=100.0)), 0.05, True, 0.007)
    assert len(merged) == 1 and len(next(iter(merged.values()))) == 2


def test_a_part_whose_slot_is_deeper_stays_its_own_type():
    """Cut from the type, its slot would be 0.03 mm shallower: the mating part would clash."""
    merged = _merge_same_outlines(_groups(_part(5.0), _part(4.97)), 0.05, True, 0.007)
    assert len(merged) == 2


def test_outlines_further_apart_than_the_tolerance_stay_apart():
    assert len(_merge_same_outlines(_groups(_part(5.0), _part(4.9)), 0.05, True, 0.007)) == 2
    assert len(_merge_same_outlines(_groups(_part(5.0), _part(5.0, hole_dx=0.2)), 0.05, True,
                                    0.007)) == 2


def test_no_two_template_types_are_one_outline(generated):
    """On a template as generated, no part type could be cut from another of its kind."""
    from fabgen.parts.catalog import _at_origin, _same_outline, same_outline_mm
    from fabgen.parts.outline import Outline as O

    result = generated("dmw-2017")
    catalog = result.checked.catalog
    spec = result.checked.wing.spec
    shapes = [(t.kind, _at_origin(O(polygon=t.flat.outline, round_holes=t.flat.round_holes)))
              for t in catalog.types]
    extra = spec.joints.fit_overlap_mm3 / spec.structure.sheet_thickness_mm
    for i, (ka, a) in enumerate(shapes):
        for kb, b in shapes[i + 1:]:
            if ka is kb:
                assert not _same_outline(a, b, same_outline_mm(spec), extra)
                assert not _same_outline(b, a, same_outline_mm(spec), extra)
