"""Where the tip cap plate holds the lattice's tip, and how big its tabs and slots are.

Pure geometry of the wing and its spec (no parts): the cut plate (:mod:`fabgen.parts.tip_cap`),
the joint records (:mod:`fabgen.joints`), the stringer outlines and the frame model
(:mod:`fabgen.analysis.frame`) all read it, so the tabs the parts make are the ones the frame
joins. At every node of the tip face where a stringer's two halves stand on the spar sheet (their
last foot, tied), and the plate holds a slot round them, each half's end pad runs on outboard as
a tab through the slot; one cable tie through the two tabs' holes just outboard of the plate keeps
it on (a tusk tenon whose key is the tie's band). Units: mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from fabgen.errors import SpecError
from fabgen.tolerance import tol
from fabgen.wing import WingGeometry


def collar_bolt_circle_mm(wing: WingGeometry) -> float:
    """Centre distance of the collar's two bolt holes [mm]."""
    tt = wing.spec.torque_tube
    return (tt.collar_bolt_circle_mm if tt.collar_bolt_circle_mm is not None
            else tt.outer_diameter_mm + 4 * tt.collar_bolt_hole_mm)


@dataclass(frozen=True, slots=True, kw_only=True)
class TipTabs:
    """The sizes of a stringer half's tip tab and of the cap's slot for a pair of them [mm].

    pad_end : the end pad's face beyond its node along the span: the cap's inner face (the spar
        sheet's end pad is carried out to it, the plate bears on it)
    top : the tab's edge (and its end pad's) from the sheet's centre plane: the tab is the end
        pad carried on outboard, from the sheet's face to here, so it has no inside corner for the
        jet to round where the cap's slot would meet it
    length : the tab beyond the pad's face; hole_y, hole_v : its tie hole's centre beyond the
        pad's face and from the sheet's centre plane (the hole clear of the plate's outer face by
        the plate's thickness tolerance and the cut's, so the tie's band bears on the plate);
        hole_r : its radius (the cable-tie passage)
    slot_width : across (x): the sheet thickness + the slot clearance; slot_half : half its length
        (z) about the sheet's centre plane: the two tabs and the sheet between them, with half the
        clearance at each end (the play before the tabs bear: the cap turns through
        ``play / lever`` before the nearest tab takes the torque)
    """

    pad_end: float
    top: float
    length: float
    hole_y: float
    hole_v: float
    hole_r: float
    slot_width: float
    slot_half: float

    @classmethod
    def from_sizes(cls, sz) -> "TipTabs":
        """From the joints' feature sizes ``sz`` (:class:`fabgen.joints.JointSizes`)."""
        t, web = sz.sheet, sz.web + tol.web_margin_mm
        top = max(sz.foot_hi, t / 2 + 2 * (sz.tie_r + web))
        hole_y = t + sz.tab_play + sz.tie_r
        return cls(pad_end=sz.tie_r + web, top=top,
                   length=hole_y + sz.tie_r + web, hole_y=hole_y, hole_v=(t / 2 + top) / 2,
                   hole_r=sz.tie_r, slot_width=sz.slot_width, slot_half=top + sz.clearance / 2)


def plate_layout(wing: WingGeometry):
    """(the section the plate fills, its round holes (x, z, r), the bore, the web kept round
    every hole and slot [mm]); a SpecError naming the field when the collar's holes do not fit."""
    spec = wing.spec
    tt = spec.torque_tube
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
    return section, holes, bore, web


def tab_slot(x_mm: float, z_mid_mm: float, tabs: TipTabs):
    """The cap's slot for the tab pair of the stringer at ``x_mm`` (x, z) [mm]."""
    return shapely.box(x_mm - tabs.slot_width / 2, z_mid_mm - tabs.slot_half,
                       x_mm + tabs.slot_width / 2, z_mid_mm + tabs.slot_half)


def slot_fits(wing: WingGeometry, x_mm: np.ndarray, z_mid_mm: float, tabs: TipTabs) -> np.ndarray:
    """(k,) bool: the cap holds a slot at each ``x_mm`` with its web all round, clear of the
    bore and the collar's holes (no tube: none)."""
    if not wing.spec.torque_tube.enabled:
        return np.zeros(len(x_mm), bool)
    section, holes, bore, web = plate_layout(wing)
    solid = section.difference(shapely.union_all([bore] + [
        shapely.Point(x, z).buffer(r, quad_segs=16) for x, z, r in holes]))
    return np.array([solid.contains(tab_slot(float(x), z_mid_mm, tabs).buffer(
        web, join_style="mitre")) for x in x_mm], dtype=bool)


def tab_sites(wing: WingGeometry) -> np.ndarray:
    """(k,) the lattice nodes, by level and x, that take a tab pair through the tip cap: on the
    tip face and a sheet level (a wing with a tube, any number of layers), a stringer course
    standing on the sheet above and below (the surface halves, interior courses), where the
    cap holds the slot (:func:`slot_fits`)."""
    from fabgen.joints import JointSizes
    from fabgen.lattice.cells import GRID, Family

    lat, grid = wing.lattice, wing.grid
    if not wing.spec.torque_tube.enabled:
        return np.zeros(0, np.int64)
    g, z = lat.node_grid, lat.nodes[:, 2]
    halves = np.zeros((lat.n_nodes, 2), bool)  # a stringer strut from the node up, down
    sheet = np.zeros(lat.n_nodes, bool)
    for fam, pairs in ((Family.STRINGER, lat.struts[lat.strut_family == Family.STRINGER]),
                       (Family.SPAR, lat.struts[lat.strut_family == Family.SPAR])):
        for a, b in (pairs.T, pairs[:, ::-1].T):
            if fam == Family.SPAR:
                sheet[a] = True
            else:
                halves[a[z[b] > z[a]], 0] = True
                halves[a[z[b] < z[a]], 1] = True
    level = (g[:, 2] - GRID // 2) // GRID
    end = np.flatnonzero((g[:, 1] == g[:, 1].max()) & (g[:, 2] % GRID == GRID // 2)
                         & (level >= 0) & (level < grid.n_layers) & sheet & halves.all(axis=1))
    end = end[np.lexsort((lat.nodes[end, 0], level[end]))]
    tabs = TipTabs.from_sizes(JointSizes.from_wing(wing))
    planes = grid.layer_mid_planes_mm()
    fits = np.zeros(len(end), bool)
    for k in np.unique(level[end]):
        at = level[end] == k
        fits[at] = slot_fits(wing, lat.nodes[end[at], 0], float(planes[k]), tabs)
    return end[fits]
