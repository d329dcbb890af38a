"""The tip cap plate as a cut part: the section (less the skin) with the tube's bore, the two
holes of the shaft collar it is bolted to, and a slot for each pair of stringer tabs, cut from the
parts' sheet with the rest.

It closes the tip, from the nose to where the section still holds the minimum feature across it
(a sharp trailing edge's wedge is left off): the tube runs through its bore, the collar clamped on
the tube is bolted to it through the two holes (either side of the tube along the chord,
``torque_tube.collar_bolt_*``), and it holds the lattice's tip (:mod:`fabgen.tip_tabs`): at every node
of the tip face where a stringer's two halves stand on the spar sheet (their last foot, tied),
each half's end pad runs on outboard as a tab through one slot in the plate. The tabs bear on the
slot's walls across (x) and on its ends (z), so the plate turns the tip with the tube; pushed in,
the plate bears on the spar sheet's end face beside the slot; pulled off, on the band of one cable
tie threaded through both tabs' holes just outboard of it (a tusk tenon whose key is the tie).
Its outline is in the section's (x, z) frame [mm]; the 3-D wing (:mod:`fabgen.model3d`) extrudes
the same outline, so the solid, the cut file and the BOM agree.
"""

from __future__ import annotations

import numpy as np
import shapely

from fabgen.parts.flat import FlatPart
from fabgen.tip_tabs import TipTabs, plate_layout, tab_slot
from fabgen.wing import WingGeometry

#: the tip cap's part id
TIP_CAP_ID = "TC1"


#: the last wings' tip caps (strong references: an entry is this very wing's), so that the 3-D
#: wing, the cut files, the BOM and the job sheet share one part and its review
_MADE: list[tuple[WingGeometry, object, FlatPart | None]] = []


def tip_cap_part(wing: WingGeometry, joints) -> FlatPart | None:
    """The tip cap plate (None without a tube), with a slot at each of ``joints``' tip tabs
    (:class:`fabgen.joints.JointSet`); a SpecError naming the field when its holes do not fit
    the section with the minimum web round them. Made once per wing and joint set."""
    for w, j, part in _MADE:
        if w is wing and j is joints:
            return part
    part = _make(wing, joints)
    _MADE.append((wing, joints, part))
    del _MADE[:-4]
    return part


def _make(wing: WingGeometry, joints) -> FlatPart | None:
    from fabgen.joints import JointKind

    spec = wing.spec
    if not spec.torque_tube.enabled:
        return None
    section, holes, bore, _ = plate_layout(wing)
    poly = section.difference(bore)
    rows = joints.of_kind(JointKind.TIP_TAB)
    tabs = TipTabs.from_sizes(joints.sizes)
    slots = [tab_slot(float(joints.position_mm[r, 0]), float(joints.position_mm[r, 2]), tabs)
             for r in rows]
    keep = shapely.union_all([bore, *slots])
    if slots:
        poly = poly.difference(shapely.union_all(slots))
    # reviewed and repaired as the lattice's parts are (a cramped nose is closed locally)
    from fabgen.parts.catalog import _flat_part
    from fabgen.parts.outline import Outline
    from fabgen.review import ReviewRules
    from fabgen.spec import spec_to_dict

    rules = ReviewRules.from_spec_dict(spec_to_dict(spec)).waterjet
    outline = Outline(polygon=shapely.orient_polygons(poly), round_holes=np.array(holes),
                      keep_open=keep, room=section)
    return _flat_part(TIP_CAP_ID, outline, spec.machine.min_inside_radius_mm, 1, rules=rules)
