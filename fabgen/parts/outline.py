"""Part outlines: struts buffered to the strut width, caps, node pads, nose and tail, features.

All geometry is 2-D in the part's own coordinates (u, v) [mm] (see
:class:`~fabgen.parts.planes.PlaneFrame`): ribs (x, z), stringers (y, z), spar sheet (x, y).
Corners are left sharp here; the DXF writer fillets every material-side concave corner to the
machine's minimum inside radius with a true arc.

Joints (DESIGN.md): a rib half and a stringer half cross at a top (or bottom) node and interlock
through opposed slots in a pad below the node (the rib keeps the cap side, so rib caps run
unbroken along the chord); rib and stringer halves sit on the spar sheet at the mid-plane nodes,
held by a zip tie through a hole in the half's foot pad and two holes in the sheet beside it.
Halves stop at z_mid +- t/2, on the sheet's faces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Polygon, box

from fabgen.lattice.cells import GRID
from fabgen.parts.features import (add_checked, as_polygon, fill_small_cutouts, rects, slot,
                                   smooth, subtract_checked)
from fabgen.parts.planes import Kind, PartInstance
from fabgen.wing import WingGeometry, foot_pad_height_mm, zip_tie_radius_mm


@dataclass(frozen=True, slots=True, kw_only=True)
class JointSizes:
    """Feature sizes derived from the spec [mm]."""

    strut: float  # strut width w
    sheet: float  # sheet thickness t
    slot_width: float  # t + clearance
    clearance: float
    pad_half: float  # half width of a crossing pad
    slot_gap: float  # vertical gap between the two slots' closed ends (fillet room + clearance)
    zip_r: float  # zip-tie hole radius
    zip_gap: float  # from the mating plate's face to the zip-tie hole's edge
    radius: float  # inside-corner radius
    open_radius: float  # sliver removal: the corner radius, but never a strut's half width
    min_hole: float
    detent_w: float
    detent_h: float

    @classmethod
    def from_wing(cls, wing: WingGeometry) -> "JointSizes":
        s, m = wing.spec.structure, wing.spec.machine
        w, t = s.strut_width_mm, s.sheet_thickness_mm
        return cls(strut=w, sheet=t, slot_width=t + m.slot_clearance_mm,
                   clearance=m.slot_clearance_mm, pad_half=(t + m.slot_clearance_mm) / 2 + 2 * w,
                   slot_gap=m.slot_clearance_mm + m.min_inside_radius_mm,
                   zip_r=zip_tie_radius_mm(wing.spec), zip_gap=0.5,
                   radius=m.min_inside_radius_mm, open_radius=min(m.min_inside_radius_mm, 0.4 * w),
                   min_hole=m.min_hole_mm,
                   detent_w=max(1.2, 2.4 * m.min_inside_radius_mm),
                   detent_h=max(4 * wing.spec.skin.thickness_mm, 1.6 * m.min_inside_radius_mm))


@dataclass(frozen=True, slots=True, kw_only=True)
class Outline:
    """A part's cut geometry: material polygon and round holes (cx, cy, r) [mm]."""

    polygon: Polygon
    round_holes: np.ndarray


def _segments(inst: PartInstance, wing: WingGeometry) -> np.ndarray:
    """(s, 2, 2) strut end points in part coordinates [mm]."""
    ends = wing.lattice.nodes[wing.lattice.struts[inst.struts]]  # (s, 2, 3)
    return inst.frame.to_part(ends.reshape(-1, 3)).reshape(-1, 2, 2)


def _buffer_struts(seg: np.ndarray, width: float) -> Polygon:
    lines = shapely.linestrings(seg)
    return shapely.union_all(shapely.buffer(lines, width / 2, cap_style="square",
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


def _half_setup(inst: PartInstance, wing: WingGeometry):
    """Sizes, grid, mirror sign, z_mid and the struts (s, 2, 2) in the upper-half working frame
    v' = sign (v - z_mid): lower halves are built as upper halves, the sheet face at v' = t/2."""
    sign = 1 if inst.kind.is_upper else -1
    z_mid = wing.grid.z_mid_mm
    seg = _segments(inst, wing)
    seg = np.stack([seg[..., 0], sign * (seg[..., 1] - z_mid)], axis=-1)
    return JointSizes.from_wing(wing), wing.grid, sign, z_mid, seg


def rib_outline(inst: PartInstance, wing: WingGeometry, part: str) -> Outline:
    """A rib half: struts, surface cap, nose, tail with skin detent, pads, slots, bearing."""
    j, grid, sign, z_mid, seg = _half_setup(inst, wing)
    w, t = j.strut, j.sheet
    section = _mirror(_surface_section(wing), z_mid, sign)
    half = section.intersection(box(-1e4, t / 2, 1e4, 1e4))
    frame = [_buffer_struts(seg, w), _band(section, w).intersection(half)]
    # nose and tail: the section ahead of the first strut and behind the last one, framed
    ends = seg.reshape(-1, 2)
    feet = ends[np.abs(ends[:, 1]) < 1e-6]
    tops = ends[ends[:, 1] > 1e-6]
    x_first, x_last = feet[:, 0].min(), feet[:, 0].max()
    top_first = tops[np.argmin(tops[:, 0])]
    top_last = tops[np.argmax(tops[:, 0])]
    big = 1e4
    nose = half.intersection(_left_of((x_first, 0.0), tuple(top_first), big))
    tail = half.intersection(_left_of(tuple(top_last), (x_last, 0.0), big))
    frame += [_band(nose, w), _band(tail, w)]
    # pads: crossing pads under the tops where a stringer crosses, foot pads on the sheet
    crossing_x = _stringer_columns_x(wing)
    top_x = np.unique(np.round(tops[:, 0], 9))
    cross = top_x[np.isin(np.round(top_x, 6), np.round(crossing_x, 6))]
    top_v = {round(x, 6): float(section_top(section, x)) for x in top_x}
    pad_bottom = {}
    for x in cross:
        v_top = top_v[round(x, 6)]
        pad_bottom[x] = _pad_bottom(v_top - w / 2, grid.pitch_mm, j)
        frame.append(box(x - j.pad_half, pad_bottom[x], x + j.pad_half, v_top))
    sheet_nodes_x = _sheet_feet_x(wing, inst)
    foot_hi = foot_pad_height_mm(wing.spec)
    if len(sheet_nodes_x):
        frame.append(rects(sheet_nodes_x, j.zip_r + w, t / 2, foot_hi))
    bearing = wing.spec.torque_tube.enabled
    if bearing:
        tube = wing.spec.torque_tube
        xt = grid.tube_axis_x_mm
        r_in = tube.outer_diameter_mm / 2 + tube.clearance_mm
        ring = shapely.Point(xt, 0.0).buffer(r_in + w, quad_segs=16).difference(
            shapely.Point(xt, 0.0).buffer(r_in, quad_segs=16))
        v_apex = top_v.get(round(xt, 6), r_in + w)
        spoke = box(xt - w / 2, r_in + w / 2, xt + w / 2, v_apex)
        frame += [ring, spoke]
    poly = as_polygon(shapely.union_all(frame).intersection(half), part, "outline")
    if bearing:  # the bore stays open to the sheet gap: it is the tube's bearing
        poly = as_polygon(poly.difference(shapely.Point(xt, 0.0).buffer(r_in, quad_segs=16)),
                          part, "bearing bore")
    poly = smooth(fill_small_cutouts(poly, j.min_hole), j.open_radius, part,
                  close_mm=j.min_hole / 2)
    # slots from the sheet side under each crossing (the stringer's slot comes from the surface)
    for x in cross:
        v_top = top_v[round(x, 6)]
        v_closed = 0.5 * (pad_bottom[x] + v_top) + j.slot_gap / 2
        poly = subtract_checked(poly, slot(x, pad_bottom[x] - 1.0, v_closed, j.slot_width),
                                part, f"slot at x = {x:.2f} mm")
    # skin detent at the tail: a nub on the surface through the strip's detent hole
    tip = max(poly.exterior.coords, key=lambda p: p[0])
    x_d = tip[0] - 6 * w
    v_s = float(section_top(section, x_d))
    nub = box(x_d - j.detent_w / 2, v_s - w / 2, x_d + j.detent_w / 2, v_s + j.detent_h)
    poly = add_checked(poly, nub, part, "skin detent")
    holes = [(x, t / 2 + w + j.zip_r, j.zip_r) for x in sheet_nodes_x]
    return _finish(poly, holes, z_mid, sign)


def stringer_outline(inst: PartInstance, wing: WingGeometry, part: str) -> Outline:
    """A stringer half: struts, a cap between the first and last rib, pads and slots."""
    j, grid, sign, z_mid, seg = _half_setup(inst, wing)
    w, t = j.strut, j.sheet
    ends = seg.reshape(-1, 2)
    tops = np.unique(np.round(ends[ends[:, 1] > 1e-6], 9), axis=0)
    feet = np.unique(np.round(ends[np.abs(ends[:, 1]) < 1e-6, 0], 9))
    v_top = float(tops[:, 1].max()) + w / 2  # the cap's outer face under the skin
    bottoms = np.array([_pad_bottom(v, grid.pitch_mm, j) for v in tops[:, 1]])
    y0, y1 = tops[:, 0].min() - j.pad_half, tops[:, 0].max() + j.pad_half
    frame = [_buffer_struts(seg, w), box(y0, v_top - w, y1, v_top),
             rects(tops[:, 0], j.pad_half, bottoms, v_top),
             rects(feet, j.zip_r + w, t / 2, foot_pad_height_mm(wing.spec))]
    half = box(-1e4, t / 2, 1e4, v_top)
    poly = as_polygon(shapely.union_all(frame).intersection(half), part, "outline")
    poly = smooth(fill_small_cutouts(poly, j.min_hole), j.open_radius, part,
                  close_mm=j.min_hole / 2)
    for y, v_bottom in zip(tops[:, 0], bottoms):
        v_closed = 0.5 * (v_bottom + v_top) - j.slot_gap / 2
        poly = subtract_checked(poly, slot(y, v_top + 1.0, v_closed, j.slot_width), part,
                                f"slot at y = {y:.2f} mm")
    holes = [(y, t / 2 + w + j.zip_r, j.zip_r) for y in feet]
    return _finish(poly, holes, z_mid, sign)


def spar_outline(inst: PartInstance, wing: WingGeometry, part: str) -> Outline:
    """A spar sheet piece: the diagonal strut grid, node pads and zip-tie hole pairs beside the
    rib and stringer halves that sit on it."""
    j = JointSizes.from_wing(wing)
    w, t = j.strut, j.sheet
    seg = _segments(inst, wing)
    lat = wing.lattice
    nodes = np.unique(lat.struts[inst.struts].ravel())
    g = lat.node_grid[nodes]
    uv = inst.frame.to_part(lat.nodes[nodes])
    rib_feet = uv[g[:, 0] % GRID == 0]  # on the chordwise faces: under a rib
    str_feet = uv[g[:, 1] % GRID == 0]  # on the spanwise faces: under a stringer
    off = t / 2 + j.zip_gap + j.zip_r  # hole centre from the mating plate's centre plane
    reach = off + j.zip_r + w
    side = j.zip_r + w
    frame = [_buffer_struts(seg, w)]
    frame += list(shapely.box(rib_feet[:, 0] - side, rib_feet[:, 1] - reach,
                              rib_feet[:, 0] + side, rib_feet[:, 1] + reach))
    frame += list(shapely.box(str_feet[:, 0] - reach, str_feet[:, 1] - side,
                              str_feet[:, 0] + reach, str_feet[:, 1] + side))
    poly = as_polygon(shapely.union_all(frame), part, "outline")
    poly = smooth(fill_small_cutouts(poly, j.min_hole), j.open_radius, part,
                  close_mm=j.min_hole / 2)
    holes = [(u, v + s * off, j.zip_r) for u, v in rib_feet for s in (-1, 1)]
    holes += [(u + s * off, v, j.zip_r) for u, v in str_feet for s in (-1, 1)]
    return Outline(polygon=shapely.orient_polygons(poly), round_holes=np.array(holes).reshape(-1, 3))


def part_outline(inst: PartInstance, wing: WingGeometry, part: str) -> Outline:
    """The outline of any part instance."""
    if inst.kind in (Kind.RIB_UPPER, Kind.RIB_LOWER):
        return rib_outline(inst, wing, part)
    if inst.kind in (Kind.STRINGER_UPPER, Kind.STRINGER_LOWER):
        return stringer_outline(inst, wing, part)
    return spar_outline(inst, wing, part)


# ---------------------------------------------------------------------------------- helpers


def _pad_bottom(v_node: float, pitch: float, j: JointSizes) -> float:
    """Bottom of a crossing pad under a node at height v_node above the sheet plane [mm]: deep
    enough that the pad's sides cross the two struts below the node and end in the cut-out."""
    slope = v_node / (pitch / 2)  # the struts run from the node to feet half a pitch away
    below = j.pad_half * slope + j.strut / 2 * np.hypot(1, slope) + 1.5 * j.strut
    return float(v_node - below)


def section_top(section: Polygon, x: float) -> float:
    """Highest v of ``section`` at u = x [mm]."""
    cut = section.intersection(shapely.LineString([(x, -1e4), (x, 1e4)]))
    return float(cut.bounds[3])


def _left_of(p: tuple, q: tuple, big: float) -> Polygon:
    """The half-plane left of the directed line p -> q, as a big polygon."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    d = (q - p) / np.linalg.norm(q - p)
    n = np.array([-d[1], d[0]])
    a, b = p - d * big, p + d * big
    return Polygon([a, b, b + n * big, a + n * big])


def _stringer_columns_x(wing: WingGeometry) -> np.ndarray:
    """x of the columns that have stringers [mm]."""
    from fabgen.lattice.cells import Family

    lat = wing.lattice
    st = lat.strut_family == Family.STRINGER
    return np.unique(np.round(lat.nodes[lat.struts[st, 0], 0], 9))


def _sheet_feet_x(wing: WingGeometry, inst: PartInstance) -> np.ndarray:
    """x of this rib's mid-plane nodes that sit on the spar sheet [mm]."""
    from fabgen.lattice.cells import Family

    lat = wing.lattice
    spar_nodes = np.unique(lat.struts[lat.strut_family == Family.SPAR].ravel())
    mine = np.unique(lat.struts[inst.struts].ravel())
    feet = np.intersect1d(mine[lat.node_grid[mine, 2] == GRID // 2], spar_nodes)
    return np.sort(lat.nodes[feet, 0])


def _finish(poly: Polygon, holes: list, z_mid: float, sign: int) -> Outline:
    """Back from the upper-half working frame to part coordinates, without needle slivers."""
    despiked = poly.buffer(-1e-3, join_style="mitre").buffer(1e-3, join_style="mitre")
    if isinstance(despiked, Polygon) and len(despiked.interiors) == len(poly.interiors):
        poly = despiked
    poly = _unmirror(poly, z_mid, sign)
    h = np.array(holes, dtype=np.float64).reshape(-1, 3)
    h[:, 1] = z_mid + sign * h[:, 1]
    return Outline(polygon=shapely.orient_polygons(poly), round_holes=h)
