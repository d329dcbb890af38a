"""The tip cap plate as a cut part: the section (less the skin) with the tube's bore and the two
holes of the shaft collar it is bolted to, cut from the parts' sheet with the rest.

It closes the tip, from the nose to where the section still holds the minimum feature across it
(a sharp trailing edge's wedge is left off): the tube runs through its bore, the collar clamped on the tube is bolted to it
through the two holes (either side of the tube along the chord, ``torque_tube.collar_bolt_*``),
and it sits on the stringers' and the spar sheet's tip ends (half a cell and their end pads outboard
of the last rib; nothing but the collar holds it there yet: CHANGELOG, issue 25). Its outline is in the section's (x, z) frame [mm]; the 3-D wing
(:mod:`fabgen.model3d`) extrudes the same outline, so the solid, the cut file and the BOM agree.
"""

from __future__ import annotations

import numpy as np
import shapely

from fabgen.errors import SpecError
from fabgen.parts.flat import FlatPart
from fabgen.wing import WingGeometry

#: the tip cap's part id
TIP_CAP_ID = "TC1"


def collar_bolt_circle_mm(wing: WingGeometry) -> float:
    """Centre distance of the collar's two bolt holes [mm]."""
    tt = wing.spec.torque_tube
    return (tt.collar_bolt_circle_mm if tt.collar_bolt_circle_mm is not None
            else tt.outer_diameter_mm + 4 * tt.collar_bolt_hole_mm)


#: the last wings' tip caps (strong references: an entry is this very wing's), so that the 3-D
#: wing, the cut files, the BOM and the job sheet share one part and its review
_MADE: list[tuple[WingGeometry, FlatPart | None]] = []


def tip_cap_part(wing: WingGeometry) -> FlatPart | None:
    """The tip cap plate (None without a tube); a SpecError naming the field when its holes do
    not fit the section with the minimum web round them. Made once per wing."""
    for w, part in _MADE:
        if w is wing:
            return part
    part = _make(wing)
    _MADE.append((wing, part))
    del _MADE[:-4]
    return part


def _make(wing: WingGeometry) -> FlatPart | None:
    spec = wing.spec
    tt = spec.torque_tube
    if not tt.enabled:
        return None
    xt, zt = wing.grid.tube_axis_x_mm, wing.grid.tube_axis_z_mm
    sec = wing.airfoil.inset(spec.skin.thickness_mm)
    section = sec.polygon()
    # ends where the section, measured across, still holds the minimum feature (a sharp
    # trailing edge is a wedge no jet cuts clean)
    web = max(spec.joints.min_feature_mm, spec.machine.kerf_mm) + 0.1  # the review's web + margin
    xs = np.linspace(sec.max_thickness()[0], sec.x_max, 2001)
    slope = np.maximum(np.abs(np.gradient(sec.z_upper(xs), xs)),
                       np.abs(np.gradient(sec.z_lower(xs), xs)))
    ok = (sec.z_upper(xs) - sec.z_lower(xs)) / np.hypot(1.0, slope) >= web
    x_end = float(xs[np.argmin(ok) - 1]) if not ok.all() else float(xs[-1])
    section = section.intersection(shapely.box(sec.x_min - 1.0, -1e4, x_end, 1e4))
    bore = shapely.Point(xt, zt).buffer(tt.outer_diameter_mm / 2 + tt.clearance_mm, quad_segs=32)
    poly = section.difference(bore)
    r = tt.collar_bolt_hole_mm / 2
    c = collar_bolt_circle_mm(wing) / 2
    holes = [(xt - c, zt, r), (xt + c, zt, r)]
    for x, z, _ in holes:
        disc = shapely.Point(x, z).buffer(r + web, quad_segs=16)
        if not poly.contains(disc):
            raise SpecError(f"torque_tube.collar_bolt_circle_mm = {2 * c:g}: the tip cap's collar"
                            f" bolt hole at x = {x:.1f} mm leaves less than {web:g} mm (joints.min_feature_mm"
                            " and a margin) to the tube's bore or the section; set"
                            " collar_bolt_circle_mm (or a smaller collar_bolt_hole_mm)")
    # reviewed and repaired as the lattice's parts are (a cramped nose is closed locally)
    from fabgen.parts.catalog import _flat_part
    from fabgen.parts.outline import Outline
    from fabgen.review import ReviewRules
    from fabgen.spec import spec_to_dict

    rules = ReviewRules.from_spec_dict(spec_to_dict(spec)).waterjet
    outline = Outline(polygon=shapely.orient_polygons(poly), round_holes=np.array(holes),
                      keep_open=bore, room=section)
    return _flat_part(TIP_CAP_ID, outline, spec.machine.min_inside_radius_mm, 1, rules=rules)
