"""Part outlines: struts buffered to their widths, caps, node pads, nose and tail, features.

All geometry is 2-D in the part's own coordinates (u, v) [mm] (see
:class:`~fabgen.parts.planes.PlaneFrame`): ribs (x, z), stringers (y, z), spar sheet (x, y).
Corners are left sharp here; the DXF writer fillets every material-side concave corner to the
machine's minimum inside radius with a true arc.

Joints: every feature is cut from the wing's joint records (:mod:`fabgen.joints`). A rib half
and a stringer half cross at a surface node and interlock through opposed slots in a pad under
the node (the rib keeps the cap side, so rib caps run unbroken along the chord): the rib's slot
runs from the sheet side up to the crossing's seat, the stringer's from the surface down to
the seat's deliberate gap below it (``JointSizes.seat_gap``: the loop of sheet, rib foot, seat
and stringer foot never binds, and both halves stand on their feet), and both slot roots have
a T-bone relief so the mating plate's corners clear them. Where the cell under the node has room, the rib's slot wall runs on
as a snap-fit arm whose barb latches under the stringer's tongue (:class:`SnapArm`). Halves
stand on the spar sheet's faces (z_mid +- t/2), held by one cable tie through both halves' foot
holes and the hole pair in the sheet. A rib half's surface cap (``rib_cap`` wide) runs from the
leading to the trailing edge; ahead of and behind the sheet it is the nose and the tail, closed
by a tie post at each end (as near the edge as the tie fits) that reaches down to the mid-plane
and butts the mirror half, and by the halves meeting at both edges; the bearing half rings butt
around the torque tube. The tail runs to where a half holds the minimum feature of material.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Polygon, box

from fabgen.errors import GeometryError
from fabgen.joints import (JointKind, JointSet, JointSizes, nose_start_x_mm, seat_gaps_mm,
                           tail_end_x_mm, tail_takeover_x_mm)
from fabgen.parts.features import (add_checked, as_polygon, fill_small_cutouts, rects, slot,
                                   smooth, subtract_checked)
from fabgen.parts.planes import Kind, PartInstance
from fabgen.tolerance import tol
from fabgen.wing import WingGeometry, stringer_cap_width_mm, strut_widths_mm


@dataclass(frozen=True, slots=True, kw_only=True)
class Outline:
    """A part's cut geometry: material polygon and round holes (cx, cy, r) [mm], what must
    stay open whatever later repairs add (its slots with their reliefs, a bearing bore), and
    the region its material may take at all (``room``: a rib half's share of the section, a
    stringer half's; None: anywhere), which no repair crosses, and its flexures (the snap-fit
    arms, drawn narrower than the design's webs on purpose: no repair grows them)."""

    polygon: Polygon
    round_holes: np.ndarray
    keep_open: Polygon = Polygon()
    room: Polygon | None = None
    flexures: Polygon = Polygon()


def _segments(inst: PartInstance, wing: WingGeometry) -> np.ndarray:
    """(s, 2, 2) strut end points in part coordinates [mm]."""
    ends = wing.lattice.nodes[wing.lattice.struts[inst.struts]]  # (s, 2, 3)
    return inst.frame.to_part(ends.reshape(-1, 3)).reshape(-1, 2, 2)


def _strut_widths(inst: PartInstance, wing: WingGeometry) -> np.ndarray:
    """(s,) in-plane width [mm] of each of the part's struts (:func:`fabgen.wing.strut_widths_mm`)."""
    return strut_widths_mm(wing.spec, wing.lattice)[inst.struts]


def _buffer_struts(seg: np.ndarray, widths: np.ndarray) -> Polygon:
    """The struts (s, 2, 2) [mm] buffered to their widths (s,) [mm], square-ended and mitred."""
    lines = shapely.linestrings(seg)
    return shapely.union_all(shapely.buffer(lines, np.asarray(widths) / 2, cap_style="square",
                                            join_style="mitre"))


def _band(poly: Polygon, width: float) -> Polygon:
    """The ring of ``poly`` within ``width`` of its boundary."""
    return poly.difference(poly.buffer(-width, join_style="mitre"))


def _surface_section(wing: WingGeometry) -> Polygon:
    """The section the parts fill: the airfoil offset inward by the skin thickness, (x, z)."""
    return wing.airfoil.inset(wing.spec.skin.thickness_mm).polygon()


def _mirror(geom, z_mid: float, sign: int):
    """Map (u, v) to (u, sign * (v - z_mid)): lower halves are built as upper halves."""
    return affinity.affine_transform(geom, [1, 0, 0, sign, 0, -sign * z_mid])


def _unmirror(geom, z_mid: float, sign: int):
    return affinity.affine_transform(geom, [1, 0, 0, sign, 0, z_mid])


def sheet_z_mm(inst: PartInstance, wing: WingGeometry) -> float:
    """z [mm] of the sheet a surface half stands on (upper) or hangs from (lower): a one-layer
    wing's mid-plane, else the top or the bottom layer's."""
    planes = wing.grid.layer_mid_planes_mm()
    return float(planes[-1] if inst.kind.is_upper else planes[0])


def _half_setup(inst: PartInstance, wing: WingGeometry):
    """Sizes, grid, mirror sign, the half's sheet z and the struts (s, 2, 2) in the upper-half
    working frame v' = sign (v - z_sheet): lower halves are built as upper halves, the sheet
    face at v' = t/2."""
    sign = 1 if inst.kind.is_upper else -1
    z_mid = sheet_z_mm(inst, wing)
    seg = _segments(inst, wing)
    seg = np.stack([seg[..., 0], sign * (seg[..., 1] - z_mid)], axis=-1)
    return JointSizes.from_wing(wing), wing.grid, sign, z_mid, seg


def _free_x(joints: JointSet, x_lo: float, x_hi: float,
            level: int = 0) -> list[tuple[float, float]]:
    """Chordwise intervals [mm] in [x_lo, x_hi] clear of the sheet at ``level`` (by the butt
    margin): where a rib half may reach down to the butt line and butt its mirror half."""
    m = joints.sizes.butt_margin
    spans = joints.spans_at(level)
    edges = [x_lo] + [v for a, b in spans for v in (a - m, b + m)] + [x_hi]
    return [(a, b) for a, b in zip(edges[::2], edges[1::2]) if b > a]


def _relief(u: float, v_seat: float, toward: int, sz: JointSizes) -> Polygon:
    """The T-bone relief at a slot root: the slot widened by ``relief_ext`` each side over
    ``relief_h`` from the seat v_seat towards the slot's open end (toward = +1 up, -1 down), so
    the root's fillets clear the mating plate's corners and it bottoms out on the seat."""
    half = sz.slot_width / 2 + sz.relief_ext
    lo, hi = sorted((v_seat, v_seat + toward * sz.relief_h))
    return box(u - half, lo, u + half, hi)


def _crossing_cols(joints: JointSet, rows: np.ndarray, z_mid: float, sign: int):
    """(k,) seat, surface and pad heights [mm] of crossing rows in the upper-half working frame."""
    return (sign * (joints.seat_z_mm[rows] - z_mid), sign * (joints.surface_z_mm[rows] - z_mid),
            sign * (joints.pad_z_mm[rows] - z_mid))


def rib_outline(k: int, joints: JointSet, wing: WingGeometry, part: str) -> Outline:
    """A rib half: struts, surface cap, nose, tail and the features of its joint records
    (crossing pads and slots with T-bone relief, foot pads and tie passages, the nose and tail
    butt and ties, the bearing half ring, the skin detent)."""
    inst = joints.instances[k]
    sz, grid, sign, z_mid, seg = _half_setup(inst, wing)
    w, t = sz.strut, sz.sheet
    level = 0 if sign < 0 else grid.n_layers - 1  # the half's sheet
    # the butt line, where the halves meet ahead of and behind the sheets: the wing's centre
    # plane (a one-layer wing's mid-plane, v' = 0; below the sheet of a thicker wing's half)
    v_butt = sign * (grid.z_mid_mm - z_mid)
    section = _mirror(_surface_section(wing), z_mid, sign)
    x_end = tail_end_x_mm(wing, sz, sign)
    x_start = max(nose_start_x_mm(wing, sz, sign), -1e4)
    x0, x1 = section.bounds[0], section.bounds[2]
    # the half: above the sheet, and down to the mid-plane where no sheet is (the butt line)
    zone = [box(x_start, t / 2, x_end, 1e4)]
    take = tail_takeover_x_mm(wing, sz, sign)
    if take is not None:  # the other half ends at a thin neck: this one holds the whole tail
        zone.append(box(take, -1e4, x_end, 1e4))

    zone += [box(max(a, x_start), v_butt, min(b, x_end), 1e4)
             for a, b in _free_x(joints, x0 - 1, x1 + 1, level)
             if min(b, x_end) > max(a, x_start)]
    half = section.intersection(shapely.union_all(zone))
    # the surface cap runs from the leading to the trailing edge; ahead of the first strut and
    # behind the last one it is the nose and the tail, closed by the nose and tail ties' posts
    # (below) and by the halves meeting at both edges, where the section is thinner than w
    frame = [_buffer_struts(seg, _strut_widths(inst, wing)),
             _band(section, sz.rib_cap).intersection(half),
             _butt_corners(section, half, sz.rib_cap, grid.pitch_mm, v_butt),
             _solid_ends(wing, sz, sign, half)]
    # crossing pads under the surface nodes a stringer crosses
    cross = joints.rows_of(k, JointKind.SLOT_CROSSING)
    cx = joints.position_mm[cross, 0]
    v_seat, v_top, v_pad = _crossing_cols(joints, cross, z_mid, sign)
    arms = _snap_arms(joints, k, cx, v_pad, z_mid, sign)
    if len(cross):  # (a snap-fit's leg stands one web under its pad, free of it)
        frame.append(rects(cx, sz.pad_half, v_pad, v_top + w))
    # foot pads on the sheet, tie pads at the nose and tail butt
    feet_x = joints.position_mm[joints.rows_of(k, JointKind.FOOT_ON_SHEET, tied_only=True), 0]
    if len(feet_x):
        frame.append(rects(feet_x, sz.tie_r + sz.web + WEB_MARGIN_MM, t / 2, sz.foot_hi))
    loose_x = joints.position_mm[_untied_feet(joints, k), 0]
    if len(loose_x):  # the struts' V meets the sheet face: keep a web under the opening
        frame.append(rects(loose_x, 2 * w, t / 2, _loose_foot_top(sz)))
    tie_x = joints.position_mm[joints.rows_of(k, JointKind.ZIP_TIE), 0]
    if len(tie_x):  # a post from the butt line up to the cap, with the tie's passage
        frame.append(rects(tie_x, sz.tie_r + sz.web + WEB_MARGIN_MM, v_butt, 1e4))
    bearing = len(joints.rows_of(k, JointKind.BEARING)) > 0
    if bearing:
        tube = wing.spec.torque_tube
        xt = grid.tube_axis_x_mm
        vt = sign * (grid.tube_axis_z_mm - z_mid)  # 0: the tube lies in the half's sheet
        r_in = tube.outer_diameter_mm / 2 + tube.clearance_mm
        ring = shapely.Point(xt, vt).buffer(r_in + w, quad_segs=16).difference(
            shapely.Point(xt, vt).buffer(r_in, quad_segs=16))
        v_apex = float(section_top(section, xt))
        spoke = box(xt - w / 2, vt + r_in + w / 2, xt + w / 2, v_apex)
        frame += [ring, spoke]
    poly = as_polygon(shapely.union_all(frame).intersection(half), part, "outline")
    if bearing:  # the bore stays open to the mid-plane: the half ring is the tube's bearing
        poly = as_polygon(poly.difference(shapely.Point(xt, vt).buffer(r_in, quad_segs=16)),
                          part, "bearing bore")
    tie_v = np.r_[np.full(len(feet_x), sz.tie_v), np.full(len(tie_x), v_butt + sz.tie_v)]
    poly = _smooth_keeping(poly, [_relief(x, vs, -1, sz) for x, vs in zip(cx, v_seat)],
                           sz, part, ties=np.concatenate([feet_x, tie_x]), tie_v=tie_v)
    # the mitred opening restores a wedge's tip where its two long edges meet: at a nose that
    # starts in a wedge on the butt line, below it, into the other half (oaf128 at 600 mm:
    # 0.17 mm, a clash); the half keeps to its own side
    if not half.contains(poly):
        poly = as_polygon(poly.intersection(half), part, "outline")
    # slots from the sheet side up to each crossing's seat, relieved at the root
    v_open = v_pad - 1.0
    for a in arms:
        v_open[a.crossing] = min(v_open[a.crossing], a.v_lo - 1.0)
    keep = []
    for x, vs, vo in zip(cx, v_seat, v_open):
        cut = shapely.union_all([slot(x, vo, vs, sz.slot_width), _relief(x, vs, -1, sz)])
        poly = subtract_checked(poly, cut, part, f"slot at x = {x:.2f} mm")
        keep.append(cut)
    if bearing:
        keep.append(shapely.Point(xt, vt).buffer(r_in, quad_segs=16))
    rooms = [a.rooms(sz.machine_web) for a in arms]
    links = [a.link(poly, grid.pitch_mm) for a in arms]
    # an arm bends only if nothing but its link's root touches it: the minimum web all round
    blocked = [a for a, room, link in zip(arms, rooms, links)
               if link is None or poly.intersection(room).area > 1e-6]
    if blocked:
        raise SnapArmBlocked(f"part {part}: the snap-fit arm at x = {blocked[0].u:.2f} mm runs"
                             f" within {sz.machine_web:g} mm of other material of the part, or"
                             " its link finds no strut to root in; set"
                             " joints.snap_fit_every = 0 or a shorter joints.snap_arm_length_mm",
                             positions_mm=joints.position_mm[[a.row for a in blocked]])
    bodies = [a.polygon.union(link) for a, link in zip(arms, links)]
    for a, body, room in zip(arms, bodies, rooms):  # the snap-fit arms, cut as drawn
        poly = add_checked(poly, body, part, f"snap-fit at x = {a.u:.2f} mm")
        keep.append(room.difference(body))  # the room it bends in: no repair fills it
    # skin detent: a nub on the surface near the tail, through the strip's detent holes
    room = half
    for x_d in joints.position_mm[joints.rows_of(k, JointKind.SKIN_DETENT), 0]:
        v_s = float(section_top(section, x_d))
        nub = box(x_d - sz.detent_w / 2, v_s - w / 2, x_d + sz.detent_w / 2, v_s + sz.detent_h)
        poly = add_checked(poly, nub, part, "skin detent")
        room = room.union(nub.buffer(sz.detent_w, join_style="mitre"))  # its roots' fillets
    holes = [(x, v, sz.tie_r) for x, v in zip(np.concatenate([feet_x, tie_x]), tie_v)]
    # the spar sheet's place under the half: no repair may fill it
    keep += [box(a - sz.butt_margin, -1e4, b + sz.butt_margin, t / 2)
             for a, b in joints.spans_at(level)]
    if arms:  # the barbs reach into their slots
        keep = [shapely.union_all(keep).difference(shapely.union_all(bodies))]
    # the flexures: each leg with its barb and its free link
    flexures = [a.flexure() for a in arms]
    return _finish(poly, holes, z_mid, sign, keep, room=room, flexures=flexures)


#: material kept beyond the minimum web next to a slot relief or around a tie passage [mm]
WEB_MARGIN_MM = tol.web_margin_mm


def _smooth_keeping(poly: Polygon, reliefs: list[Polygon], sz: JointSizes, part: str,
                    ties: np.ndarray = np.zeros(0), tie_v: np.ndarray | None = None) -> Polygon:
    """Small cut-outs filled and the outline smoothed, with the minimum web kept between each
    slot relief and the cut-outs and round each tie hole (``ties``: (k,) u of the holes at
    ``tie_v``, default ``sz.tie_v``): the mitred closing can take a pad's corner, or run a strut V's opening down
    into a foot pad (see :func:`~fabgen.parts.features.smooth`); where it left less than
    ``web``, the material within ``web + WEB_MARGIN_MM`` of that relief or hole is put back."""
    filled = fill_small_cutouts(poly, sz.min_hole)
    smoothed = smooth(filled, sz.open_radius, part, close_mm=sz.min_hole / 2)
    guards = []
    if reliefs and smoothed.interiors:
        voids = shapely.MultiLineString([r.coords for r in smoothed.interiors])
        guards += [r for r in reliefs if r.distance(voids) < sz.web]
    v = np.full(len(ties), sz.tie_v) if tie_v is None else np.asarray(tie_v, dtype=np.float64)
    discs = shapely.buffer(shapely.points(np.column_stack([ties, v])),
                           sz.tie_r + sz.web, quad_segs=8) if len(ties) else []
    guards += [d for d in discs if not smoothed.contains(d) and filled.contains(d)]
    if not guards:
        return smoothed
    guard = shapely.union_all(guards).buffer(sz.web + WEB_MARGIN_MM, quad_segs=4)
    return smooth(filled, sz.open_radius, part, close_mm=sz.min_hole / 2, keep=guard)


def _butt_corners(section: Polygon, half: Polygon, w: float, reach_max: float,
                  v_butt: float = 0.0) -> Polygon:
    """Where the surface meets the butt line (v' = ``v_butt``: the leading and trailing edges,
    and where a cambered section's surface crosses the mid-plane) the cap would end in a wedge
    thinner than w: there the half's own band runs along the butt line too, far enough that the
    cap leaves the butt line by w (w / slope + w, at most ``reach_max``) [mm]."""
    ring = section.exterior
    hits = ring.intersection(shapely.LineString([(-1e4, v_butt), (1e4, v_butt)]))
    points = [g for g in getattr(hits, "geoms", [hits]) if g.geom_type == "Point"]
    band = _band(half, w)
    pieces = []
    for pt in points:
        d = ring.project(pt)
        a, b = ring.interpolate(d - 0.5 * w), ring.interpolate(d + 0.5 * w)
        du, dv = abs(b.x - a.x), abs(b.y - a.y)
        reach = min(reach_max, w + w * du / dv) if dv > 1e-9 else reach_max
        pieces.append(band.intersection(box(pt.x - reach, v_butt - 1.0, pt.x + reach,
                                            v_butt + w)))
    return shapely.union_all(pieces) if pieces else Polygon()


def _solid_ends(wing: WingGeometry, sz: JointSizes, sign: int, half: Polygon) -> Polygon:
    """The half solid behind the lattice where it is too thin to hold two caps
    and a void a slot's width and more between them: there the caps' void would be a slit no
    jet leaves clean, open at a blunt trailing edge, which cuts the lower cap off the part."""
    from fabgen.joints import half_material_mm

    grid = wing.grid
    x_hi = grid.x0_mm + grid.n_chord * grid.pitch_mm
    sec = wing.airfoil
    xs = np.linspace(sec.x_min, sec.x_max, 2001)
    thin = (half_material_mm(wing, xs, sign) < 2.0 * sz.rib_cap + 1.2 * sz.slot_width) \
        & (xs > x_hi)
    if not thin.any():
        return Polygon()
    step = xs[1] - xs[0]
    edges = np.flatnonzero(np.diff(np.r_[False, thin, False].astype(np.int8)))
    boxes = [box(xs[a] - step, -1e4, xs[b - 1] + step, 1e4) for a, b in zip(edges[::2],
                                                                          edges[1::2])]
    return shapely.union_all(boxes).intersection(half)


def _loose_foot_top(sz: JointSizes) -> float:
    """Top of the web kept under an untied foot's opening [mm]: the minimum feature above the
    sheet face, plus what the outline's smoothing (an opening of ``open_radius``) eats."""
    return sz.sheet / 2 + max(sz.web, 2 * sz.open_radius) + sz.radius


#: a snap-fit link's end face is looked for this far into its root, in steps [mm, -]
LINK_ROOT_STEP_MM = 0.1
LINK_ROOT_STEPS = 21


@dataclass(frozen=True, slots=True, kw_only=True)
class SnapArm:
    """One of a snap-fit's two J-shaped flexures on a rib half, in the upper-half working frame
    [mm]: the crossing it retains (index into the half's crossing rows), the slot's centre u,
    the side of the slot it stands on (+1: +u, -1: -u), the leg's inner and outer faces' and
    the free link's end's distances from u, the link's underside and top, the latch face (the
    leg's free end), and the leg's polygon (from the link's underside up to the latch face, with
    the barb: latch face on top, a flat, the lead-in)."""

    crossing: int
    row: int  # its joint row
    u: float
    side: int
    d_in: float
    d_out: float
    d_free: float
    v_lo: float
    v_hi: float
    v_latch: float
    v_pad: float
    polygon: Polygon

    def at(self, d: float) -> float:
        """u [mm] of the point ``d`` from the slot's centre on this arm's side."""
        return self.u + self.side * d

    def box(self, d0: float, v0: float, d1: float, v1: float) -> Polygon:
        """The box between distances d0..d1 from the slot's centre on this side, v0..v1."""
        a, b = sorted((self.at(d0), self.at(d1)))
        return box(a, v0, b, v1)

    def rooms(self, web: float) -> Polygon:
        """Where nothing but the arm may be for it to bend: a web round its leg (its half of
        the slot included: the barb's way) up to its crossing's pad, and over its free link."""
        leg = self.box(0.0, self.v_lo - web, self.d_out + web, max(self.v_latch + web, self.v_pad))
        return leg.union(self.box(self.d_out, self.v_lo - web, self.d_free, self.v_hi + web))

    def link(self, poly: Polygon, reach: float) -> Polygon | None:
        """The link: from the leg's inner face along the cell's floor to where the part's
        material beyond the free length (a strut or a foot pad) takes its whole end face,
        0.05 mm into it (no sliver of the link standing out past the root); None where no
        material within ``reach`` does."""
        hit = poly.intersection(self.box(self.d_free, self.v_lo + 1e-3, self.d_free + reach,
                                         self.v_lo + 2e-3))
        if hit.is_empty:
            return None
        d_hit = abs((hit.bounds[0] if self.side > 0 else hit.bounds[2]) - self.u)
        for step in range(LINK_ROOT_STEPS):
            d_end = d_hit + 0.05 + LINK_ROOT_STEP_MM * step
            face = shapely.LineString([(self.at(d_end), self.v_lo), (self.at(d_end), self.v_hi)])
            if poly.buffer(1e-6).covers(face):
                return self.box(self.d_in, self.v_lo, d_end, self.v_hi)
        return None

    def flexure(self) -> Polygon:
        """The leg with its barb and its free link."""
        return self.polygon.union(self.box(self.d_in, self.v_lo, self.d_free, self.v_hi))


class SnapArmBlocked(GeometryError):
    """A snap-fit arm that has no room to bend: the part is built again without it."""

    def __init__(self, message: str, positions_mm: np.ndarray) -> None:
        super().__init__(message)
        self.positions_mm = np.asarray(positions_mm, dtype=np.float64).reshape(-1, 3)

    def __reduce__(self):  # whole from a pickle (a forked child's error)
        return type(self), (str(self), self.positions_mm)


def _snap_arms(joints: JointSet, k: int, cx: np.ndarray, v_pad: np.ndarray, z_mid: float,
               sign: int) -> list[SnapArm]:
    """The snap-fit arms of rib half ``k`` (see :mod:`fabgen.joints`, ``SNAP_FIT``): two per
    snap-fit, one each side of the slot, each leg with its barb (the links are found against
    the part: :meth:`SnapArm.link`)."""
    rows = joints.rows_of(k, JointKind.SNAP_FIT)
    sz = joints.sizes
    out = []
    for r in rows:
        u = float(joints.position_mm[r, 0])
        i = int(np.argmin(np.abs(cx - u)))
        leg, link = (float(v) for v in joints.arm_mm[r])
        v_latch = sign * (joints.pad_z_mm[r] - z_mid)
        v_hi = v_latch - leg
        v_lo = v_hi - sz.snap_width
        d_in, d_out = sz.slot_width / 2, sz.slot_width / 2 + sz.snap_width
        d_barb = sz.sheet / 2 - sz.snap_barb  # the barb's tip, inside the stringer's plane
        v_flat = v_latch - sz.snap_flat
        v_tip = v_flat - sz.snap_ramp
        for side in (1, -1):
            at = lambda d: u + side * d  # noqa: E731
            barb = Polygon([(at(d_out), v_latch), (at(d_barb), v_latch), (at(d_barb), v_flat),
                            (at(d_in), v_tip), (at(d_out), v_tip)])
            leg_box = box(min(at(d_in), at(d_out)), v_lo, max(at(d_in), at(d_out)), v_latch)
            out.append(SnapArm(crossing=i, row=int(r), u=u, side=side, d_in=d_in, d_out=d_out,
                               d_free=d_out + link, v_lo=v_lo, v_hi=v_hi, v_latch=v_latch,
                               v_pad=float(v_pad[i]),
                               polygon=shapely.orient_polygons(leg_box.union(barb))))
    return out


def _tip_tab(row: int, joints: JointSet, sz: JointSizes, v_sheet: float, side: float):
    """A stringer course's tip tab at tip tab ``row`` (:mod:`fabgen.tip_tabs`): its end foot
    pad carried on outboard through the tip cap, on the ``side`` (+1 above, -1 below) of the
    sheet whose centre plane is at ``v_sheet`` in the part's frame, as (the tab and the end pad
    under it, its tie hole (u, v, r)) [mm]."""
    from fabgen.tip_tabs import TipTabs

    tabs = TipTabs.from_sizes(sz)
    y_face = float(joints.position_mm[row, 1]) - tabs.hole_y
    v0, v1 = sorted((v_sheet + side * sz.sheet / 2, v_sheet + side * tabs.top))
    return (box(y_face - tabs.pad_end, v0, y_face + tabs.length, v1),
            (y_face + tabs.hole_y, v_sheet + side * tabs.hole_v, tabs.hole_r))


def _untied_feet(joints: JointSet, k: int) -> np.ndarray:
    """Rows of instance ``k``'s feet on the sheet that take no tie (no foot pad of their own)."""
    rows = joints.rows_of(k, JointKind.FOOT_ON_SHEET)
    return rows[~joints.tied[rows]]


def stringer_outline(k: int, joints: JointSet, wing: WingGeometry, part: str) -> Outline:
    """A stringer half: struts, a cap (``structure.stringer_cap_width_mm``, default strut-wide)
    between the first and last rib, crossing pads and slots
    (from the surface down to each seat, relieved at the root), foot pads and tie passages."""
    inst = joints.instances[k]
    sz, grid, sign, z_mid, seg = _half_setup(inst, wing)
    w, t = sz.strut, sz.sheet
    cross = joints.rows_of(k, JointKind.SLOT_CROSSING)
    cy = joints.position_mm[cross, 1]
    v_seat, v_tops, v_pad = _crossing_cols(joints, cross, z_mid, sign)
    feet = joints.position_mm[joints.rows_of(k, JointKind.FOOT_ON_SHEET, tied_only=True), 1]
    v_top = float(v_tops.max())  # the cap's outer face under the skin
    y0, y1 = cy.min() - sz.pad_half, cy.max() + sz.pad_half
    cap = stringer_cap_width_mm(wing.spec)
    frame = [_buffer_struts(seg, _strut_widths(inst, wing)), box(y0, v_top - cap, y1, v_top),
             rects(cy, sz.pad_half, v_pad, v_top)]
    if len(feet):
        frame.append(rects(feet, sz.tie_r + sz.web + WEB_MARGIN_MM, t / 2, sz.foot_hi))
    loose = joints.position_mm[_untied_feet(joints, k), 1]
    if len(loose):  # the struts' V meets the sheet face: keep a web under the opening
        frame.append(rects(loose, 2 * w, t / 2, _loose_foot_top(sz)))
    tab_holes = []
    for r in joints.rows_of(k, JointKind.TIP_TAB):  # on the sheet at v = 0 (the working frame)
        tab, hole = _tip_tab(r, joints, sz, 0.0, 1.0)
        frame.append(tab)
        tab_holes.append(hole)
    lo, hi = inst.span_mm if inst.span_mm is not None else (-1e4, 1e4)
    half = box(max(lo, -1e4), t / 2, min(hi, 1e4), v_top)  # a stringer cell ends at rib planes
    poly = as_polygon(shapely.union_all(frame).intersection(half), part, "outline")
    # the slot's root the seat's deliberate gap below the rib's where the half runs on through
    # the rib: the crossing's loop never binds, the half stands on its feet (a cell's butt
    # keeps its seat: its datum across the sheet)
    v_root = v_seat - seat_gaps_mm(joints, cross)
    poly = _smooth_keeping(poly, [_relief(y, vs, 1, sz) for y, vs in zip(cy, v_root)],
                           sz, part, ties=np.asarray(feet, dtype=np.float64))

    keep = []
    for y, vs in zip(cy, v_root):
        cut = shapely.union_all([slot(y, v_top + 1.0, vs, sz.slot_width), _relief(y, vs, 1, sz)])
        poly = subtract_checked(poly, cut, part, f"slot at y = {y:.2f} mm")
        keep.append(cut)
    # snap-fit tongues: the pad carried down beside the rib's slot, to just above the barb
    for r in joints.rows_of(k, JointKind.SNAP_FIT):
        y = float(joints.position_mm[r, 1])
        i = int(np.argmin(np.abs(cy - y)))
        v_end = sign * (joints.pad_z_mm[r] - z_mid) + sz.snap_gap
        tongue = box(max(y - sz.tongue_half, lo), v_end, min(y + sz.tongue_half, hi),
                     v_pad[i] + 0.01)
        poly = add_checked(poly, tongue, part, f"snap-fit tongue at y = {y:.2f} mm")
    holes = [(y, sz.tie_v, sz.tie_r) for y in feet] + tab_holes
    keep.append(box(-1e4, -1e4, 1e4, t / 2))  # the spar sheet's place under the half
    return _finish(poly, holes, z_mid, sign, keep, room=half)


def course_outline(k: int, joints: JointSet, wing: WingGeometry, part: str) -> Outline:
    """An interior course of a wing more than one layer thick, rib or stringer: a row of X
    shapes between the sheet of layer c - 1 (below) and the one of layer c (above). Struts, a
    pad round each crossing node with its slot (a rib's from below up to the node, a
    stringer's from above down to it, each relieved at the root), foot pads with their tie
    passages on both sheets, and the bearing half ring where one of them is the tube's."""
    inst = joints.instances[k]
    sz, grid = joints.sizes, wing.grid
    w, t = sz.strut, sz.sheet
    rib = inst.kind == Kind.RIB_INNER
    ax = 0 if rib else 1  # u is x along a rib, y along a stringer
    planes = grid.layer_mid_planes_mm()
    z_lo, z_hi = float(planes[inst.course - 1]), float(planes[inst.course])
    lo, hi = inst.span_mm if inst.span_mm is not None else (-1e4, 1e4)
    lo, hi = max(lo, -1e4), min(hi, 1e4)
    # between the sheets' faces, and, where a level has no sheet (the tube's gap), to its
    # centre plane, where the course butts the one beyond it
    zone = [box(lo, z_lo + t / 2, hi, z_hi - t / 2)]
    if rib:
        zone += [box(a, z_lo, b, z_hi - t / 2)
                 for a, b in _free_x(joints, -1e4, 1e4, inst.course - 1)]
        zone += [box(a, z_lo + t / 2, b, z_hi) for a, b in _free_x(joints, -1e4, 1e4, inst.course)]
    zone = shapely.union_all(zone).intersection(box(lo, -1e4, hi, 1e4))
    cross = joints.rows_of(k, JointKind.SLOT_CROSSING)
    cu = joints.position_mm[cross, ax]
    seat, top, pad = (joints.seat_z_mm[cross], joints.surface_z_mm[cross],
                      joints.pad_z_mm[cross])
    frame = [_buffer_struts(_segments(inst, wing), _strut_widths(inst, wing))]
    if len(cross):
        frame.append(rects(cu, sz.pad_half, pad, top))
    feet = joints.rows_of(k, JointKind.FOOT_ON_SHEET)
    fu = joints.position_mm[feet, ax]
    on_lo = joints.parts[feet, 0] == k  # the course stands on the sheet below at these feet
    tied = joints.tied[feet]
    side = sz.tie_r + sz.web + WEB_MARGIN_MM
    loose = _loose_foot_top(sz)
    # (mask, the pad's and the untied foot's web's extents): on the sheet below, under the one
    # above
    for mask, pad_v, web_v in ((on_lo, (z_lo + t / 2, z_lo + sz.foot_hi),
                                (z_lo + t / 2, z_lo + loose)),
                               (~on_lo, (z_hi - sz.foot_hi, z_hi - t / 2),
                                (z_hi - loose, z_hi - t / 2))):
        if (mask & tied).any():
            frame.append(rects(fu[mask & tied], side, *pad_v))
        if (mask & ~tied).any():  # the struts' V meets the sheet face: a web under the opening
            frame.append(rects(fu[mask & ~tied], 2 * w, *web_v))
    tab_holes = []
    for r in joints.rows_of(k, JointKind.TIP_TAB):  # stands on this sheet, or under it
        tab, hole = _tip_tab(r, joints, sz, float(joints.position_mm[r, 2]),
                             1.0 if joints.parts[r, 0] == k else -1.0)
        frame.append(tab)
        tab_holes.append(hole)
    bearing = len(joints.rows_of(k, JointKind.BEARING)) > 0
    if bearing:
        tube = wing.spec.torque_tube
        xt, zt = grid.tube_axis_x_mm, grid.tube_axis_z_mm
        r_in = tube.outer_diameter_mm / 2 + tube.clearance_mm
        ring = shapely.Point(xt, zt).buffer(r_in + w, quad_segs=16).difference(
            shapely.Point(xt, zt).buffer(r_in, quad_segs=16))
        # two spokes from the ring square to the X's arms round the tube (the crossing node
        # over or under the tube takes the stringer's slot, which a spoke to it would cut)
        up = 1.0 if zt < z_hi - 1e-6 else -1.0
        reach = grid.pitch_mm / (2 * np.sqrt(2))  # the arms' centre lines from the axis
        spokes = [shapely.LineString([(xt + s * c * (r_in + w / 2), zt + up * c * (r_in + w / 2)),
                                      (xt + s * c * reach, zt + up * c * reach)])
                  for s in (-1, 1) for c in (np.sqrt(0.5),)]
        frame += [ring, *shapely.buffer(spokes, w / 2, cap_style="flat")]
    poly = as_polygon(shapely.union_all(frame).intersection(zone), part, "outline")
    if bearing:  # the bore stays open to the sheet: the half ring is the tube's bearing
        poly = as_polygon(poly.difference(shapely.Point(xt, zt).buffer(r_in, quad_segs=16)),
                          part, "bearing bore")
    # a rib's slot opens towards its pad's end (down, or up over the tube), a stringer's towards
    # the far end of its pad
    far = pad if rib else top
    toward = np.sign(far - seat)
    if not rib:  # a stringer's root the seat's deliberate gap beyond the rib's
        seat = seat - toward * seat_gaps_mm(joints, cross)
    reliefs = [_relief(u, vs, int(d), sz) for u, vs, d in zip(cu, seat, toward)]
    tie_u = fu[tied]
    tie_v = np.where(on_lo[tied], z_lo + sz.tie_v, z_hi - sz.tie_v)
    poly = _smooth_keeping(poly, reliefs, sz, part, ties=tie_u, tie_v=tie_v)
    keep = []
    for u, vs, v_far, d, relief in zip(cu, seat, far, toward, reliefs):
        cut = shapely.union_all([slot(u, v_far + d * 1.0, vs, sz.slot_width), relief])
        poly = subtract_checked(poly, cut, part, f"slot at u = {u:.2f} mm")
        keep.append(cut)
    if bearing:
        keep.append(shapely.Point(xt, zt).buffer(r_in, quad_segs=16))
    # the sheets' places above and below the course: no repair may fill them
    if rib:
        m = sz.butt_margin
        keep += [box(a - m, -1e4, b + m, z_lo + t / 2) for a, b in joints.spans_at(inst.course - 1)]
        keep += [box(a - m, z_hi - t / 2, b + m, 1e4) for a, b in joints.spans_at(inst.course)]
    else:  # a stringer runs along the span, over a sheet everywhere
        keep += [box(-1e4, -1e4, 1e4, z_lo + t / 2), box(-1e4, z_hi - t / 2, 1e4, 1e4)]
    holes = np.vstack([np.column_stack([tie_u, tie_v, np.full(len(tie_u), sz.tie_r)]),
                       np.array(tab_holes, dtype=np.float64).reshape(-1, 3)])
    return Outline(polygon=shapely.orient_polygons(poly), round_holes=holes.reshape(-1, 3),
                   keep_open=shapely.union_all(keep), room=zone)


def spar_outline(k: int, joints: JointSet, wing: WingGeometry, part: str) -> Outline:
    """A spar sheet piece: the diagonal strut grid, and at every foot that stands on it a pad
    with the tie's hole pair beside the half (the tie loops through both halves' foot holes)."""
    inst = joints.instances[k]
    sz = joints.sizes
    seg = _segments(inst, wing)
    rows = joints.of_kind(JointKind.FOOT_ON_SHEET)
    rows = rows[(joints.parts[rows, 1] == k) & joints.tied[rows]]
    other = np.where(joints.parts[rows, 0] >= 0, joints.parts[rows, 0], joints.parts[rows, 2])
    is_rib = np.array([joints.instances[i].kind.family.name == "RIB" for i in other], dtype=bool)
    uv = inst.frame.to_part(joints.position_mm[rows])
    rib_feet, str_feet = uv[is_rib], uv[~is_rib]
    off = sz.tie_off  # hole centre from the mating plate's centre plane
    reach = off + sz.tie_r + sz.web
    side = sz.tie_r + sz.web
    frame = [_buffer_struts(seg, _strut_widths(inst, wing))]
    frame += list(shapely.box(rib_feet[:, 0] - side, rib_feet[:, 1] - reach,
                              rib_feet[:, 0] + side, rib_feet[:, 1] + reach))
    frame += list(shapely.box(str_feet[:, 0] - reach, str_feet[:, 1] - side,
                              str_feet[:, 0] + reach, str_feet[:, 1] + side))
    tabs = joints.of_kind(JointKind.TIP_TAB)
    if len(tabs):  # at the tip cap's slots the end pads run out to the plate's inner face
        from fabgen.tip_tabs import TipTabs

        tt = TipTabs.from_sizes(sz)
        node = inst.frame.to_part(joints.position_mm[tabs] - [0.0, tt.pad_end + tt.hole_y, 0.0])
        near = np.linalg.norm(str_feet[:, None, :] - node[None, :, :], axis=2) < 1e-6
        mine = str_feet[near.any(axis=1)]
        out = np.sign(inst.frame.to_part(np.array([[0.0, 1.0, 0.0]]))[0, 1]
                      - inst.frame.to_part(np.zeros((1, 3)))[0, 1])  # the tip's way along v
        frame += list(shapely.box(mine[:, 0] - reach, np.minimum(mine[:, 1] - side,
                                                                 mine[:, 1] + out * tt.pad_end),
                                  mine[:, 0] + reach, np.maximum(mine[:, 1] + side,
                                                                 mine[:, 1] + out * tt.pad_end)))
    poly = as_polygon(shapely.union_all(frame), part, "outline")
    poly = smooth(fill_small_cutouts(poly, sz.min_hole), sz.open_radius, part,
                  close_mm=sz.min_hole / 2)
    holes = [(u, v + s * off, sz.tie_r) for u, v in rib_feet for s in (-1, 1)]
    holes += [(u + s * off, v, sz.tie_r) for u, v in str_feet for s in (-1, 1)]
    return Outline(polygon=shapely.orient_polygons(poly), round_holes=np.array(holes).reshape(-1, 3))


_KIND_INDEX = {kind: i for i, kind in enumerate(Kind)}


def outline_key(k: int, joints: JointSet, wing: WingGeometry) -> bytes:
    """Everything :func:`part_outline` reads of instance ``k``, in its own part coordinates:
    its kind, its struts and their widths, and each of its joint records (kind, tie, side, every part's kind and
    which one ``k`` is, position and heights). Two instances with the same key have the same
    outline (ribs of a rectangular wing: one outline for all), so it is computed once. The rest
    it reads (the section, the sizes, the sheet's extent) is the same for the whole wing."""
    inst = joints.instances[k]
    rows = np.flatnonzero(np.any(joints.parts == k, axis=1))
    kinds = np.array([[_KIND_INDEX[joints.instances[i].kind] if i >= 0 else -1, i == k]
                      for i in joints.parts[rows].ravel()], dtype=np.float64).reshape(len(rows), -1)
    uv = inst.frame.to_part(joints.position_mm[rows]) if len(rows) else np.zeros((0, 2))
    cols = np.column_stack([joints.kind[rows], joints.tied[rows], joints.sign[rows], kinds, uv,
                            joints.seat_z_mm[rows], joints.surface_z_mm[rows],
                            joints.pad_z_mm[rows]]).astype(np.float64)
    seg = _segments(inst, wing)
    missing = np.isnan(cols)
    span = np.array(inst.span_mm if inst.span_mm is not None else (np.nan, np.nan))
    widths = _strut_widths(inst, wing)
    return b"|".join([inst.kind.value.encode(), str(inst.course).encode(),
                      np.round(seg, 9).tobytes(),
                      np.round(widths, 9).tobytes(), missing.tobytes(),
                      np.round(np.where(missing, 0.0, cols), 9).tobytes(), span.tobytes()])


def part_outline(k: int, joints: JointSet, wing: WingGeometry, part: str) -> Outline:
    """The outline of part instance ``joints.instances[k]``, cut from its joint records."""
    kind = joints.instances[k].kind
    if kind.is_inner:
        return course_outline(k, joints, wing, part)
    if kind in (Kind.RIB_UPPER, Kind.RIB_LOWER):
        return rib_outline(k, joints, wing, part)
    if kind in (Kind.STRINGER_UPPER, Kind.STRINGER_LOWER):
        return stringer_outline(k, joints, wing, part)
    return spar_outline(k, joints, wing, part)


# ---------------------------------------------------------------------------------- helpers


def section_top(section: Polygon, x: float) -> float:
    """Highest v of ``section`` at u = x [mm]."""
    cut = section.intersection(shapely.LineString([(x, -1e4), (x, 1e4)]))
    return float(cut.bounds[3])


def _finish(poly: Polygon, holes: list, z_mid: float, sign: int,
            keep_open: list[Polygon] = (), room: Polygon | None = None,
            flexures: list[Polygon] = ()) -> Outline:
    """Back from the upper-half working frame to part coordinates, without needle slivers."""
    despiked = poly.buffer(-1e-3, join_style="mitre").buffer(1e-3, join_style="mitre")
    if isinstance(despiked, Polygon) and len(despiked.interiors) == len(poly.interiors):
        poly = despiked
    poly = _unmirror(poly, z_mid, sign)
    h = np.array(holes, dtype=np.float64).reshape(-1, 3)
    h[:, 1] = z_mid + sign * h[:, 1]
    keep = _unmirror(shapely.union_all(list(keep_open)), z_mid, sign) if len(keep_open) \
        else Polygon()
    flex = _unmirror(shapely.union_all(list(flexures)), z_mid, sign) if len(flexures) \
        else Polygon()
    return Outline(polygon=shapely.orient_polygons(poly), round_holes=h, keep_open=keep,
                   room=None if room is None else _unmirror(room, z_mid, sign),
                   flexures=flex)

