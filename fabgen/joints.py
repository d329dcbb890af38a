"""The joint design as data: every joint between the cut parts is a record.

A :class:`JointSet` holds all joints of a wing as plain arrays (kind, the part instances joined,
the position in the wing frame [mm], the crossing's seat and surface heights) built at once from
the decomposition (:func:`fabgen.parts.planes.decompose`); :meth:`JointSet.records` gives them as
frozen :class:`Joint` values. The part outlines are cut from these records
(:mod:`fabgen.parts.outline`), the fit check tests them in 3-D (:mod:`fabgen.model3d`), and the
skin, the BOM and the review read them.

Joint kinds (the paper's Fig. 16 and its assembly sequence):

* ``SLOT_CROSSING``: a rib half and a stringer half interlock through opposed slots in a pad
  under a surface node. The slot depths sum to the interlocked height (the rib's slot from the
  sheet side up to the seat, the stringer's from the surface down to it), and each slot root has
  a T-bone relief so the mating plate bottoms out on the seat.
* ``SNAP_FIT``: the two barbed J-shaped flexures that retain a crossing, one each side of the
  slot (wherever the stringer sits in the slot's play, one of the barbs holds at least half of
  that play less: half the travel a one-sided barb needs). Each leg is a wall of the rib's
  slot, ``snap_width`` wide, standing in the cell below the node on a link that runs to the
  next strut (or foot pad), where it is rooted: on the cell's floor (the sheet's face, with the
  feet), or raised in a deep cell, so that the J is no longer than it must be. Each leg's free
  end, one web under the crossing pad, carries a barb ``snap_barb_depth_mm`` into the
  stringer's plane; its top is the square latch face, under the stringer's tongue (the
  stringer's pad carried down beside the rib's slot, on both cells at an interior rib).
  Pressing the rib home pushes the barbs aside: the legs bend, and the links turn in a
  constant moment, so a barb goes several times as far as a cantilever's at the same strain.
  The strain is computed at the worst case of the slot's play and the stock's and the cut's
  tolerances, with the lead-in's push along the leg (:func:`snap_strain`); a crossing takes a
  snap-fit where its cell holds both Js and their barbs, the strain is within
  ``joints.allowable_strain`` and no bearing sits in either cell, every
  ``joints.snap_fit_every``-th along a rib half. The row's pad height is the latch faces'.
* ``FOOT_ON_SHEET``: an upper and a lower half standing on the spar sheet at a mid-plane node,
  held by one cable tie through both halves' foot holes and the hole pair in the sheet beside
  them (the tie bends on ``joints.zip_tie_bend_radius_mm``).
* ``ZIP_TIE``: the upper and lower halves of a rib butt at the mid-plane ahead of and behind the
  spar sheet (nose, tail); one cable tie through both halves holds them.
* ``BEARING``: the two halves of a rib's bearing ring around the torque tube butt at the
  mid-plane; the tube passes through.
* ``SKIN_PIN``: a pin site on a rib cap (where the skin's retaining pins grip the rib).
* ``SKIN_DETENT``: the nub at the rib tail that mates with the skin strip's detent holes.

A wing more than one layer thick (:mod:`fabgen.parts.planes`: courses) has the same joints at
every course: its surface halves' crossings and snap-fits under the skin, referred to their own
sheet (the top or the bottom level); interior crossings at the node planes between layers
(``sign`` +1: the rib's slot from below, the stringer's from above; -1 over the tube, the other
way round), without snap-fits; feet on every sheet level (upper: the course above, lower: the
course below); the bearing between the courses either side of the tube's sheet; the nose and
tail ties between the surface halves at the wing's centre plane.

Sizes come from the spec (``[joints]``, ``[machine]``, ``[structure]``), in mm.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
import shapely

from fabgen.errors import SpecError
from fabgen.lattice.cells import GRID
from fabgen.parts.planes import Kind, PartInstance
from fabgen.tolerance import tol
from fabgen.wing import (WingGeometry, foot_pad_height_mm, machine_web_mm, rib_cap_width_mm,
                         smoothing_radius_mm, tie_hole_height_mm, zip_tie_radius_mm)


class JointKind(enum.Enum):
    """What a joint is; the value is its name in records and reports."""

    SLOT_CROSSING = "slot_crossing"
    SNAP_FIT = "snap_fit"
    ZIP_TIE = "zip_tie"
    FOOT_ON_SHEET = "foot_on_sheet"
    BEARING = "bearing"
    SKIN_PIN = "skin_pin"
    SKIN_DETENT = "skin_detent"
    TIP_TAB = "tip_tab"


KINDS = tuple(JointKind)


def instance_name(inst: PartInstance) -> str:
    """The stable name of a part instance, e.g. ``"RU@3"`` (kind prefix @ index), a stringer
    cell ``"SU@3.7"`` (its piece number after the dot); an interior course, and a sheet of a
    wing more than one layer thick, has its course or level after the prefix (``"RI1@3"``,
    ``"SP2@0"``)."""
    level = str(inst.course) if inst.kind.is_inner or (inst.stacked
                                                       and inst.kind == Kind.SPAR_SHEET) else ""
    name = f"{inst.kind.value}{level}@{inst.index}"
    return name if inst.piece < 0 else f"{name}.{inst.piece}"


@dataclass(frozen=True, slots=True, kw_only=True)
class JointSizes:
    """Feature sizes of the joints, from the spec [mm].

    strut : strut width w; rib_cap : width of a rib half's surface cap
    (:func:`fabgen.wing.rib_cap_width_mm`); sheet : sheet thickness t; slot_width : t + the fit
    clearance
    pad_half : half width of a crossing pad (a strut, and a web beside the slot's relief);
    relief_ext : how far a slot's T-bone relief reaches
    past each slot wall (far enough that the root fillets clear the mating plate, and at least
    the inside radius so the relief's own corners take their fillets); relief_h : its height
    tie_r : radius of a cable-tie passage (round hole); tie_v : its centre above the sheet's
    centre plane (foot holes) or the butt line (nose and tail); tie_off : sheet holes' centres
    from the mating plate's centre plane; web : material around a tie passage
    radius : inside-corner radius; open_radius : sliver removal; min_hole : smallest cut-out
    min_feature : narrowest material the outlines keep (at least the kerf); machine_web : the
    machine's (:func:`fabgen.wing.machine_web_mm`), a snap-fit arm's and its room's
    detent_w, detent_h : the skin detent nub; snap_* : snap-fit leg and link (``snap_width``
    wide) and barb; snap_length : the least free leg that holds the barb's flat and lead-in and
    a web below them; snap_ramp : the barb's lead-in height (a :data:`SNAP_LEAD_IN_DEG` ramp
    from the leg's face to its tip); snap_flat : the barb tip's flat; snap_gap : the latch face
    below the stringer tongue's end (half the clearance; the latch face is the leg's free end,
    square, with no inside corner for the jet to round); snap_link_v : the link's underside
    above the sheet's centre plane (on the sheet's face, with the feet: a step between them
    would be a corner too cramped for the jet's radius); snap_travel : the
    most the barb is pushed aside going on (the latch face, half the slot clearance + the
    barb: the stringer against the leg); snap_width_max : the leg and link wide by the cut
    tolerance (the strain's worst case);
    tongue_half : half width of the stringer's tongue about the rib's centre plane
    butt_margin : gap between a half's butt extension and the spar sheet's edge
    tab_play : how much thicker the tip cap plate may be than the sheet, and its cut edge out:
        the sheet's thickness tolerance + the cut tolerance (a tip tab's tie hole clears the
        plate by it, :class:`fabgen.parts.tip_cap.TipTabs`)
    seat_gap : the gap cut between a crossing's two slot roots (the stringer's slot that much
        deeper): 2 x the cut tolerance, so that the loop sheet - rib foot - seat - stringer
        foot - sheet, four cut edges, never binds and both halves stand on their feet
        (:mod:`fabgen.stacks`)
    """

    strut: float
    rib_cap: float
    sheet: float
    slot_width: float
    clearance: float
    pad_half: float
    relief_ext: float
    relief_h: float
    tie_r: float
    tie_v: float
    tie_off: float
    web: float
    foot_hi: float
    radius: float
    open_radius: float
    min_hole: float
    min_feature: float
    machine_web: float
    detent_w: float
    detent_h: float
    snap_length: float
    snap_width: float
    snap_barb: float
    snap_ramp: float
    snap_flat: float
    snap_gap: float
    snap_link_v: float
    snap_travel: float
    snap_width_max: float
    tongue_half: float
    butt_margin: float
    tab_play: float
    seat_gap: float

    @classmethod
    def from_wing(cls, wing: WingGeometry) -> "JointSizes":
        spec = wing.spec
        s, m, jt = spec.structure, spec.machine, spec.joints
        w, t = s.strut_width_mm, s.sheet_thickness_mm
        r = m.min_inside_radius_mm
        c = m.slot_clearance_mm
        web = max(jt.min_feature_mm, m.kerf_mm)
        tie_r = zip_tie_radius_mm(spec)
        bend_c = jt.zip_tie_bend_radius_mm + jt.zip_tie_thickness_mm / 2  # band centreline
        snap_w = snap_arm_width_mm(spec)
        barb = snap_barb_depth_mm(spec)
        ramp = (c / 2 + barb) / math.tan(math.radians(SNAP_LEAD_IN_DEG))
        relief_ext = max(r - c / 2 + 0.05, 1.02 * r)
        return cls(strut=w, rib_cap=rib_cap_width_mm(spec), sheet=t, slot_width=t + c,
                   clearance=c, pad_half=(t + c) / 2 + max(w, relief_ext + web),
                   relief_ext=relief_ext, relief_h=2 * r + 0.1,
                   tie_r=tie_r, tie_v=tie_hole_height_mm(spec), tie_off=t / 2 + max(bend_c,
                                                                                   tie_r + c),
                   web=web, foot_hi=foot_pad_height_mm(spec),
                   radius=r, open_radius=smoothing_radius_mm(spec), min_hole=m.min_hole_mm,
                   min_feature=web, machine_web=machine_web_mm(spec),
                   detent_w=max(2 * web, 2.4 * r),
                   detent_h=max(web, 4 * spec.skin.thickness_mm),
                   snap_length=web / 4 + ramp + machine_web_mm(spec), snap_width=snap_w,
                   snap_barb=barb, snap_ramp=ramp, snap_flat=web / 4, snap_gap=c / 2,
                   snap_link_v=t / 2, snap_travel=c / 2 + barb,
                   snap_width_max=snap_w + m.cut_tolerance_mm, tongue_half=max(t / 2 + c, web + tol.web_margin_mm),
                   butt_margin=c,
                   tab_play=s.sheet_thickness_tolerance_mm + m.cut_tolerance_mm,
                   seat_gap=seat_gap_mm(spec))


def seat_gaps_mm(joints: "JointSet", rows: np.ndarray) -> np.ndarray:
    """(k,) the gap cut between each crossing row's slot roots [mm]: ``sizes.seat_gap`` where
    the stringer runs on through the rib, 0 where a stringer cell butts on it (the seat is the
    cell's only hold across the sheet there, its datum: see :mod:`fabgen.stacks`)."""
    rows = np.asarray(rows, dtype=np.int64)
    spans = [joints.instances[int(s)].span_mm for s in joints.parts[rows, 1]]
    y = joints.position_mm[rows, 1]
    butt = np.array([sp is not None and (abs(yy - sp[0]) < 1e-6 or abs(yy - sp[1]) < 1e-6)
                     for sp, yy in zip(spans, y)], dtype=bool)
    return np.where(butt, 0.0, joints.sizes.seat_gap)


def seat_gap_mm(spec) -> float:
    """The deliberate gap between a crossing's slot roots [mm]: each half's seat-to-foot height
    is cut to +- ``machine.cut_tolerance_mm``, so a loop closed at nominal would bind by up to
    twice that; cut open by twice that, it never binds."""
    return 2.0 * spec.machine.cut_tolerance_mm


@dataclass(frozen=True, slots=True, kw_only=True)
class Joint:
    """One joint.

    kind : what it is; parts : the names of the part instances it joins (``"RU@3"``; the tube
    is ``"tube"``); position_mm : (x, y, z) in the wing frame [mm]; hardware : what it takes
    (``""`` for none); sizes : named sizes [mm] (or strain [-])
    """

    kind: JointKind
    parts: tuple[str, ...]
    position_mm: tuple[float, float, float]
    hardware: str
    sizes: tuple[tuple[str, float], ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class JointSet:
    """Every joint of a wing, as arrays (one row per joint).

    instances : the part instances the rows index; names : their names
    kind : (n,) int8 index into :data:`KINDS`
    parts : (n, 3) int64 instance indices, -1 where unused (crossing: rib, stringer; foot: upper
        half, sheet, lower half; tie and bearing: upper, lower rib half (the bearing's third:
        -2, the tube); skin: the rib half; tip tab: upper, lower stringer half, -3 (the tip
        cap))
    position_mm : (n, 3) float64 [mm] in the wing frame
    seat_z_mm, surface_z_mm, pad_z_mm : (n,) float64 [mm] a crossing's seat (where the two slot
        roots meet), the surface over it and its pad's far end (a snap-fit: its crossing's
        seat and surface, and its barb's latch face); NaN for other joints
    sign : (n,) int8, +1 for the upper half's side, -1 for the lower
    tied : (n,) bool, the joint takes its kind's hardware (feet: every ``joints.tie_every``-th
        and each half's last; ties: all)
    arm_mm : (n, 2) float64 [mm] a snap-fit's free leg (link to latch face) and free link (leg
        to root) lengths; NaN for other joints
    sizes : the feature sizes; hardware : per kind, what one joint takes
    sheet_spans_x_mm : (k, 2) float64 [mm] chordwise extents of the sheet pieces
    sheet_level : (k,) int64 the level (layer) of each piece, the rows sorted by level and x
    snap_least_strain : the least worst-case strain [-] of a snap-fit any crossing's cell holds,
        within the allowable or not (NaN: no cell holds one at all)
    """

    instances: tuple[PartInstance, ...]
    names: tuple[str, ...]
    kind: np.ndarray
    parts: np.ndarray
    position_mm: np.ndarray
    seat_z_mm: np.ndarray
    surface_z_mm: np.ndarray
    pad_z_mm: np.ndarray
    sign: np.ndarray
    tied: np.ndarray
    arm_mm: np.ndarray
    sizes: JointSizes
    hardware: dict
    sheet_spans_x_mm: np.ndarray
    sheet_level: np.ndarray
    snap_least_strain: float = float("nan")

    def spans_at(self, level: int) -> np.ndarray:
        """(k, 2) [mm] the chordwise extents of the sheet pieces at ``level``."""
        return self.sheet_spans_x_mm[self.sheet_level == level]

    def __len__(self) -> int:
        return len(self.kind)

    def of_kind(self, kind: JointKind) -> np.ndarray:
        """(k,) row indices of the joints of ``kind``."""
        return np.flatnonzero(self.kind == KINDS.index(kind))

    def rows_of(self, instance: int, kind: JointKind, tied_only: bool = False) -> np.ndarray:
        """(k,) row indices of the ``kind`` joints that ``instance`` takes part in (with
        ``tied_only``, only those that take hardware)."""
        return np.flatnonzero((self.kind == KINDS.index(kind))
                              & np.any(self.parts == instance, axis=1)
                              & (self.tied | (not tied_only)))

    def count(self) -> dict[str, int]:
        """Number of joints per kind name."""
        return {k.value: int(np.sum(self.kind == i)) for i, k in enumerate(KINDS)}

    def hardware_count(self) -> dict[str, int]:
        """Hardware items implied by the joints: {item: quantity}."""
        out: dict[str, int] = {}
        for i, k in enumerate(KINDS):
            item = self.hardware.get(k, "")
            if item:
                out[item] = out.get(item, 0) + int(np.sum((self.kind == i) & self.tied))
        return out

    def records(self) -> tuple[Joint, ...]:
        """Every joint as a frozen :class:`Joint`."""
        out = []
        sz = self.sizes
        common = {
            JointKind.SLOT_CROSSING: (("slot_width_mm", sz.slot_width),
                                      ("relief_mm", sz.relief_ext)),
            JointKind.SNAP_FIT: (("arm_width_mm", sz.snap_width),
                                 ("barb_depth_mm", sz.snap_barb)),
            JointKind.FOOT_ON_SHEET: (("tie_passage_mm", 2 * sz.tie_r),),
            JointKind.ZIP_TIE: (("tie_passage_mm", 2 * sz.tie_r),),
            JointKind.TIP_TAB: (("tie_passage_mm", 2 * sz.tie_r),),
            JointKind.SKIN_DETENT: (("width_mm", sz.detent_w), ("height_mm", sz.detent_h)),
        }
        gaps = np.zeros(len(self))
        cross = self.of_kind(JointKind.SLOT_CROSSING)
        gaps[cross] = seat_gaps_mm(self, cross)
        for row in range(len(self)):
            kind = KINDS[self.kind[row]]
            names = tuple(self.names[i] if i >= 0 else "tube" if i == -2 else "tip_cap"
                          for i in self.parts[row] if i >= 0 or kind == JointKind.BEARING
                          and i == -2 or kind == JointKind.TIP_TAB and i == -3)
            sizes = common.get(kind, ())
            if kind == JointKind.SNAP_FIT:
                leg, link = (float(v) for v in self.arm_mm[row])
                sizes = sizes + (("leg_length_mm", leg), ("link_length_mm", link),
                                 ("worst_strain", float(snap_strain(sz, leg, link))),
                                 ("latch_z_mm", float(self.pad_z_mm[row])))
            if kind == JointKind.SLOT_CROSSING:
                sizes = sizes + (("seat_z_mm", float(self.seat_z_mm[row])),
                                 ("rib_slot_depth_mm", float(abs(self.seat_z_mm[row]
                                                                 - self.pad_z_mm[row]))),
                                 ("stringer_slot_depth_mm",
                                  float(abs(self.surface_z_mm[row] - self.seat_z_mm[row])
                                        + gaps[row])),
                                 ("seat_gap_mm", float(gaps[row])))
            out.append(Joint(kind=kind, parts=names,
                             position_mm=tuple(float(v) for v in self.position_mm[row]),
                             hardware=self.hardware.get(kind, "") if self.tied[row] else "",
                             sizes=sizes))
        return tuple(out)


# ---------------------------------------------------------------------------------- building


def _section(wing: WingGeometry):
    """The section the parts fill: the airfoil less the skin."""
    return wing.airfoil.inset(wing.spec.skin.thickness_mm)


def half_height_mm(wing: WingGeometry, x_mm: np.ndarray, sign: int,
                   z_ref_mm: float | None = None) -> np.ndarray:
    """(k,) height of the part section above (sign = +1) or below (-1) the mid-plane (or the
    plane at ``z_ref_mm``, a surface half's sheet) at x [mm]."""
    sec = _section(wing)
    x = np.asarray(x_mm, dtype=np.float64)
    z_mid = wing.grid.z_mid_mm if z_ref_mm is None else z_ref_mm
    return sec.z_upper(x) - z_mid if sign > 0 else z_mid - sec.z_lower(x)


def pad_depth_mm(v_node_mm: np.ndarray, pitch_mm: float, sz: JointSizes) -> np.ndarray:
    """How far a crossing pad reaches below a node at height v_node above the mid-plane [mm]:
    far enough that the pad's sides cross the two struts below the node and end in the
    cut-out."""
    slope = np.asarray(v_node_mm) / (pitch_mm / 2)  # struts run to feet half a pitch away
    return sz.pad_half * slope + sz.strut / 2 * np.hypot(1, slope) + 1.5 * sz.strut


def _tie_room(wing: WingGeometry, sz: JointSizes, x_mm: np.ndarray,
              z_mm: float | None = None) -> np.ndarray:
    """(k,) bool: a tie hole at x [mm] on both halves (at the mid-plane, or the plane at
    ``z_mm``, +- ``tie_v``) keeps the minimum web and its margin, and a strut-wide cap, to the
    section's surface all round."""
    ring = _section(wing).polygon().exterior
    z_mid = wing.grid.z_mid_mm if z_mm is None else z_mm
    x = np.asarray(x_mm, dtype=np.float64)
    ok = np.ones(len(x), dtype=bool)
    for sign in (1, -1):
        centres = shapely.points(np.column_stack([x, np.full(len(x), z_mid + sign * sz.tie_v)]))
        ok &= shapely.distance(centres, ring) >= sz.tie_r + sz.web + tol.web_margin_mm + sz.strut
    return ok


def _no_tie_room(wing: WingGeometry, sz: JointSizes, x_mm: np.ndarray) -> str:
    """The refusal when no rib foot has room for its tie: the field, and a value that works."""
    ring = _section(wing).polygon().exterior
    z_mid = wing.grid.z_mid_mm
    x = np.asarray(x_mm, dtype=np.float64)
    room = np.min([shapely.distance(shapely.points(np.column_stack(
        [x, np.full(len(x), z_mid + s * sz.tie_v)])), ring) for s in (1, -1)], axis=0)
    web = math.floor(100 * (room.max() - sz.tie_r - tol.web_margin_mm - sz.strut)) / 100
    spec = wing.spec
    text = (f"joints.min_feature_mm = {spec.joints.min_feature_mm:g}: no rib foot has room for"
            f" its {2 * sz.tie_r:.2f} mm tie hole with that web and a strut-wide cap inside"
            f" the section (at most {room.max():.2f} mm from the hole's centre to the surface);")
    if web >= machine_web_mm(spec):
        return text + f" must be <= {web:g} (the ribs' halves would be held by nothing)"
    return text + (" a thicker section, a longer wing.chord_mm or a smaller"
                   " joints.zip_tie_width_mm")


def _tie_station(wing: WingGeometry, sz: JointSizes, lo: float, hi: float,
                 from_hi: bool) -> float | None:
    """x [mm] of a nose (from_hi: nearest ``hi``) or tail tie in [lo, hi] where both halves
    have room for the tie pad under a strut-wide cap; None when there is none."""
    if hi - lo < 2 * (sz.tie_r + sz.web):
        return None
    xs, room = _butt_pad_room(wing, sz, lo, hi)
    ok = room >= _butt_pad_need(sz)
    ok &= _tie_room(wing, sz, xs)  # across: a round nose curves closer to it than its height
    if not ok.any():
        return None
    return float(xs[ok][-1] if from_hi else xs[ok][0])


def _butt_pad_need(sz: JointSizes) -> float:
    """How tall each half must be over a nose or tail tie's pad [mm]: the hole's centre, the
    hole, its web and a strut-wide cap above it."""
    return sz.tie_v + sz.tie_r + sz.web + tol.web_margin_mm + sz.strut


def _butt_pad_room(wing: WingGeometry, sz: JointSizes, lo: float,
                   hi: float) -> tuple[np.ndarray, np.ndarray]:
    """(xs, room): 200 stations [mm] for a tie's centre in [lo, hi] with its pad inside, and the
    height [mm] the shorter half has over the whole pad at each."""
    half = sz.tie_r + sz.web + tol.web_margin_mm
    xs = np.linspace(lo + half, hi - half, 200)
    room = np.min([half_height_mm(wing, xs + dx, sign)
                   for dx in (-half, 0.0, half) for sign in (1, -1)], axis=0)
    return xs, room


#: what a barb holds at the worst case of the tolerances, by default [mm]
SNAP_ENGAGEMENT_MIN_MM = 0.1
#: the barb's lead-in, from the leg's face [deg]: a shallow ramp pushes less along the leg
SNAP_LEAD_IN_DEG = 20.0
#: friction of the barb's ramp on the stringer's tongue, CFRP on CFRP [-]
SNAP_FRICTION = 0.2
#: the link ends this short of where the analytic strut edge or foot pad would be [mm]
LINK_MARGIN_MM = 0.05


def snap_play_mm(spec) -> float:
    """How far the stringer can sit off the slot's centre, both ways together, at the worst
    case [mm]: the slot's clearance, wide by the cut tolerance, the sheet thin by its own."""
    m = spec.machine
    return m.slot_clearance_mm + m.cut_tolerance_mm + spec.structure.sheet_thickness_tolerance_mm


def snap_barb_depth_mm(spec) -> float:
    """How far each of a snap-fit's two barbs reaches into the stringer's plane [mm]: the
    spec's, else the least that holds :data:`SNAP_ENGAGEMENT_MIN_MM` at the worst case of the
    tolerances. A barb each side of the slot, each reaching half the slot clearance + b from
    its wall: wherever the stringer sits in the play p (:func:`snap_play_mm`) one of them holds
    at least c/2 + b - p/2, so b = (dt + tau)/2 + it."""
    jt, m = spec.joints, spec.machine
    if jt.snap_barb_depth_mm is not None:
        return jt.snap_barb_depth_mm
    return round((snap_play_mm(spec) - m.slot_clearance_mm) / 2 + SNAP_ENGAGEMENT_MIN_MM, 6)


def snap_arm_width_mm(spec) -> float:
    """The snap-fit leg's and link's in-plane width [mm]: the spec's, else the machine's
    narrowest material (:func:`fabgen.wing.machine_web_mm`, plus half the web margin: the arm
    is drawn straight, on the 1 µm grid; a flexure, narrower than the outlines' webs), at most
    the strut width. A narrow arm bends further on the same strain."""
    jt = spec.joints
    if jt.snap_arm_width_mm is not None:
        return jt.snap_arm_width_mm
    return min(spec.structure.strut_width_mm, machine_web_mm(spec) + tol.web_margin_mm / 2)


def snap_arm_length_mm(spec) -> float | None:
    """The snap-fit leg's free length, from the link to the latch face [mm]: the spec's, else
    None (the longest each crossing's cell holds: up to one web under the crossing pad)."""
    return spec.joints.snap_arm_length_mm


def check_snap_fit(spec) -> None:
    """The barbs must still hold at the worst case of the tolerances, and a leg of the spec's
    length must hold the barb's flat and lead-in. (The latch face is the leg's free end: no
    inside corner for the jet to round.)"""
    jt, m = spec.joints, spec.machine
    barb = snap_barb_depth_mm(spec)
    latch = m.slot_clearance_mm / 2 + barb
    worst = (snap_play_mm(spec) - m.slot_clearance_mm) / 2
    if barb <= worst + 1e-9:
        raise SpecError(f"joints.snap_barb_depth_mm = {barb:g}: at the worst case of the slot's"
                        f" play, the sheet's and the cut's tolerances the barbs hold"
                        f" {barb - worst:.3g} mm: they may not latch; must be > {worst:.3g} mm"
                        f" (default {worst + SNAP_ENGAGEMENT_MIN_MM:.3g}: they hold"
                        f" {SNAP_ENGAGEMENT_MIN_MM:g} mm)")
    length = snap_arm_length_mm(spec)
    if length is not None:
        web = max(jt.min_feature_mm, m.kerf_mm)
        need = web / 4 + latch / math.tan(math.radians(SNAP_LEAD_IN_DEG)) + machine_web_mm(spec)
        if length < need - 1e-9:
            raise SpecError(f"joints.snap_arm_length_mm = {length:g}: the snap-fit leg must hold"
                            f" the barb's flat and its {SNAP_LEAD_IN_DEG:g} deg lead-in over"
                            f" the {latch:.3g} mm latch face and a web below them; must be >="
                            f" {math.ceil(100 * need) / 100:g} mm (or unset: the longest each"
                            " crossing holds)")


def snap_strain(sz: JointSizes, leg_mm, link_mm) -> np.ndarray:
    """The snap-fit's bending strain at the worst case [-], for free leg and link lengths [mm]
    (arrays broadcast): the barb pushed aside by ``snap_travel`` (the stringer against the
    leg), the leg and link ``snap_width_max`` wide, at the top of the lead-in, where the
    ramp's push (its :data:`SNAP_LEAD_IN_DEG` and :data:`SNAP_FRICTION`) is k times the
    sideways force along the leg. For a force P aside at the barb, L the barb over the link's
    centre line and G the link from the leg's centre line to its root, the barb goes aside
    (P / EI) (L^3/3 + L^2 G + k G^2 L / 2) and the root takes the largest moment
    P (L + k G); strain = M h / (2 EI). The inside radius the jet leaves at the leg's foot and
    at the link's root stiffens that much of each: both are counted that much shorter. A
    cantilever (G = 0, no fillet) gives 1.5 h d / L^2."""
    t = math.tan(math.radians(SNAP_LEAD_IN_DEG))
    k = (t + SNAP_FRICTION) / (1.0 - SNAP_FRICTION * t)
    h = sz.snap_width
    lp = np.asarray(leg_mm, dtype=np.float64) + h / 2 - sz.snap_flat - sz.radius
    gp = np.maximum(np.asarray(link_mm, dtype=np.float64) + h / 2 - sz.radius, 0.0)
    compliance = lp ** 3 / 3 + lp ** 2 * gp + k * gp ** 2 * lp / 2
    return sz.snap_travel * sz.snap_width_max * (lp + k * gp) / (2 * compliance)


@dataclass(frozen=True, slots=True, kw_only=True)
class SnapWorstCase:
    """The snap-fits at the extremes of the slot's play, the stock's thickness and the cut
    (:func:`snap_worst_case`) [mm, -].

    latch_face_mm : the square latch face, from the leg's outer face to the barb's tip (the
        leg's width + half the slot clearance + the barb: the leg's free end, no inside
        corner; the cut moves both edges alike, so it keeps it)
    engagement_nominal_mm : what the barb holds under a centred stringer of nominal thickness
    engagement_min_mm : the least the better of the two barbs holds: the slot wide by the cut
        tolerance, the sheet thin by its own, the stringer anywhere in that play
    deflection_max_mm : the most a barb is pushed aside going on: the stringer against its
        leg, the whole reach (half the slot clearance + the barb)
    strain_max : the largest bending strain then over the snap-fits drawn (NaN: none)
    allowable : ``joints.allowable_strain``
    """

    latch_face_mm: float
    engagement_nominal_mm: float
    engagement_min_mm: float
    deflection_max_mm: float
    strain_max: float
    allowable: float

    @property
    def latches(self) -> bool:
        return self.engagement_min_mm > 0 and not self.strain_max > self.allowable


def snap_worst_case(spec, joints: "JointSet | None" = None) -> SnapWorstCase:
    """The snap-fits' latch face, engagement and strain at the worst case of the slot's
    clearance c, the sheet's thickness tolerance dt and the cut tolerance tau, for barbs b each
    side of the slot: least engagement c/2 + b - (c + dt + tau)/2 (the better of the two, the
    stringer in the middle of its play); most deflection c/2 + b (the stringer against one
    leg), at :func:`snap_strain` of each drawn snap-fit's leg and link (``joints``; without
    them the strain is NaN)."""
    m, jt = spec.machine, spec.joints
    c = m.slot_clearance_mm
    b, h = snap_barb_depth_mm(spec), snap_arm_width_mm(spec)
    strain = float("nan")
    if joints is not None:
        rows = joints.of_kind(JointKind.SNAP_FIT)
        if len(rows):
            strain = float(snap_strain(joints.sizes, joints.arm_mm[rows, 0],
                                       joints.arm_mm[rows, 1]).max())
    return SnapWorstCase(latch_face_mm=h + c / 2 + b, engagement_nominal_mm=b,
                         engagement_min_mm=c / 2 + b - snap_play_mm(spec) / 2,
                         deflection_max_mm=c / 2 + b, strain_max=strain,
                         allowable=jt.allowable_strain)


def _free_link_mm(sz: JointSizes, v_node: np.ndarray, v_hi: np.ndarray,
                  pitch_mm: float) -> np.ndarray:
    """(k,) a link's free length [mm], its top at v_hi: from the leg's outer face to the strut
    below the node (its lower edge a machine web above the link) or the next foot's pad half a
    pitch away, whichever is nearer, less the inside radius and a margin."""
    slope = np.maximum(v_node, 1e-9) / (pitch_mm / 2)  # struts run to feet half a pitch away
    u_strut = (v_node - sz.strut / 2 * np.hypot(1, slope) - (v_hi + sz.machine_web)) / slope
    u_foot = pitch_mm / 2 - max(sz.tie_r + sz.web + tol.web_margin_mm, 2 * sz.strut)
    return np.minimum(u_strut, u_foot) - (sz.slot_width / 2 + sz.snap_width) - sz.radius \
        - LINK_MARGIN_MM


#: a link raised off the cell's floor stands at least this many machine webs and an inside
#: radius above it (a step into a foot pad too small for the jet's radius is a cramped corner)
LINK_RAISE_WEBS = 1.0
#: a raised link's height is found to this [mm]
LINK_STEP_MM = 0.1


def snap_arms_mm(spec, sz: JointSizes, v_node_mm: np.ndarray, v_pad_mm: np.ndarray,
                 pitch_mm: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(k,) the latch face's height, the free leg and the free link [mm] of a snap-fit at
    crossings whose node and pad stand v_node and v_pad above the half's sheet plane. The
    latch face is one machine web under the pad (the tongue a stub); the J is as short as
    ``joints.allowable_strain`` lets it be: its link as high in the cell as a strain within it
    allows (:func:`_free_link_mm`: the cell narrows upwards), else on the cell's floor (the
    sheet's face, ``snap_link_v``), where the strain may exceed it (then no snap-fit fits). With
    the spec's leg, the link is on the floor and the latch face that leg above it."""
    v_node = np.asarray(v_node_mm, dtype=np.float64)
    h = sz.snap_width
    floor = sz.snap_link_v
    fixed = snap_arm_length_mm(spec)
    if fixed is not None:
        v_latch = np.full(len(v_node), floor + h + fixed)
        return v_latch, v_latch - floor - h, _free_link_mm(sz, v_node, v_latch - fixed,
                                                           pitch_mm)
    v_latch = np.asarray(v_pad_mm, dtype=np.float64) - sz.machine_web
    allowable = spec.joints.allowable_strain

    def strain(v_lo):
        link = _free_link_mm(sz, v_node, v_lo + h, pitch_mm)
        return snap_strain(sz, v_latch - v_lo - h, np.maximum(link, 0.0)), link

    # the highest raised link within the allowable: a bisection on the grid of LINK_STEP_MM
    lo = np.full(len(v_node), floor + LINK_RAISE_WEBS * sz.machine_web + sz.radius)
    top = v_latch - h - sz.snap_length
    steps = np.floor(np.maximum(top - lo, -1.0) / LINK_STEP_MM + 1e-9)
    good_lo = (steps >= 0) & (strain(lo)[0] <= allowable)
    a, b = np.zeros(len(v_node)), np.maximum(steps, 0.0)  # a holds, b is the top step
    holds_top = strain(lo + b * LINK_STEP_MM)[0] <= allowable
    a = np.where(holds_top, b, a)
    for _ in range(int(np.ceil(np.log2(max(float(b.max(initial=1.0)), 1.0)))) + 1):
        mid = np.floor((a + b) / 2)
        ok = strain(lo + mid * LINK_STEP_MM)[0] <= allowable
        a, b = np.where(ok, mid, a), np.where(ok, b, mid)
    v_lo = np.where(good_lo, lo + a * LINK_STEP_MM, floor)
    link = _free_link_mm(sz, v_node, v_lo + h, pitch_mm)
    return v_latch, v_latch - v_lo - h, link


def _snap_fits(wing: WingGeometry, sz: JointSizes, n: np.ndarray, cells: np.ndarray,
               rib_of: np.ndarray, v_node: np.ndarray, v_pad: np.ndarray,
               no_snap: np.ndarray):
    """The crossings that take a snap-fit, from one half's crossing rows (``n`` their nodes, the
    rows of a node adjacent; ``cells`` the stringer instance of each, ``rib_of`` the rib
    instance per node, heights above the half's sheet plane [mm]): (the first crossing row of
    each (k,), the stringer cells (k, 2) (-1 where one), latch face heights (k,) [mm], legs and
    links (k, 2) [mm], the least strain of any cell's snap-fit [-]), or where none fits that
    least strain (NaN: no cell holds one) or None (none asked for). A crossing fits where its cell holds the leg with the barb
    (:func:`snap_arms_mm`) and a link, the strain at the worst case is within
    ``joints.allowable_strain``, no bearing ring is in the cell (nor the rib's outline found
    the arm without room: ``no_snap``); every ``snap_fit_every``-th fitting crossing of a rib
    half from the leading edge takes one."""
    spec = wing.spec
    every = spec.joints.snap_fit_every
    if every == 0 or len(n) == 0:
        return None
    node, first, count = np.unique(n, return_index=True, return_counts=True)
    second = np.where(count > 1, cells[np.minimum(first + 1, len(n) - 1)], -1)
    pair = np.column_stack([cells[first], second])
    v_latch, leg, link = snap_arms_mm(spec, sz, v_node[first], v_pad[first], wing.grid.pitch_mm)
    link = np.maximum(link, 0.0)
    strain = snap_strain(sz, leg, link)
    room = (leg >= sz.snap_length - 1e-9) & (v_latch + sz.machine_web <= v_pad[first] + 1e-9)
    room &= (link >= sz.snap_width) & ~np.isin(node, no_snap)
    x = wing.lattice.nodes[node, 0]
    tube = spec.torque_tube
    if tube.enabled:  # the bearing ring: in neither of the two Js' cells
        ring = tube.outer_diameter_mm / 2 + tube.clearance_mm + sz.strut
        d = wing.grid.tube_axis_x_mm - x
        room &= np.abs(d) >= wing.grid.pitch_mm / 2 + ring + sz.machine_web  # both links' cells
    least = float(strain[room].min()) if room.any() else float("nan")
    idx = np.flatnonzero(room & (strain <= spec.joints.allowable_strain))
    if len(idx) == 0:
        return least
    rib = rib_of[node[idx]]
    order = idx[np.lexsort((x[idx], rib))]
    rib = rib_of[node[order]]
    start = np.r_[True, rib[1:] != rib[:-1]]
    group_start = np.maximum.accumulate(np.where(start, np.arange(len(order)), 0))
    chosen = np.sort(order[(np.arange(len(order)) - group_start) % every == 0])
    return first[chosen], pair[chosen], v_latch[chosen], np.column_stack([leg, link])[chosen], least


def build_joints(wing: WingGeometry, instances: tuple[PartInstance, ...],
                 no_snap: np.ndarray | None = None) -> JointSet:
    """All joints of a wing's part instances, any number of layers (vectorised over nodes).
    ``no_snap``: lattice nodes whose crossings take no snap-fit (where a rib's outline found
    the arm's root too near its slot's relief, :func:`fabgen.parts.outline.rib_outline`)."""
    from fabgen.stacks import check_stacks

    no_snap = np.zeros(0, np.int64) if no_snap is None else np.asarray(no_snap, np.int64)
    check_snap_fit(wing.spec)
    check_stacks(wing.spec)
    lat, grid = wing.lattice, wing.grid
    sz = JointSizes.from_wing(wing)
    z_mid = grid.z_mid_mm
    n_layers = grid.n_layers
    z_sheet = grid.layer_mid_planes_mm()
    n_nodes = lat.n_nodes
    kinds = list(Kind)
    inst_kind = np.array([kinds.index(i.kind) for i in instances], dtype=np.int64)
    inst_index = np.array([i.index for i in instances], dtype=np.int64)
    # each instance's place in the stack: rib course c, stringer course c, sheet level k
    RIB = lambda c: c  # noqa: E731
    STR = lambda c: n_layers + 1 + c  # noqa: E731
    SHEET = lambda k: 2 * (n_layers + 1) + k  # noqa: E731
    inst_slot = np.array([RIB(i.course) if i.kind.family.name == "RIB" else
                          STR(i.course) if i.kind.family.name == "STRINGER" else SHEET(i.course)
                          for i in instances], dtype=np.int64)
    strut_inst = np.full(lat.n_struts, -1, dtype=np.int64)
    for k, inst in enumerate(instances):
        strut_inst[inst.struts] = k
    has = strut_inst >= 0
    node = lat.struts[has].ravel()
    owner = np.repeat(strut_inst[has], 2)
    of_node = np.full((SHEET(n_layers), n_nodes), -1, dtype=np.int64)  # instance per slot, node
    of_node[inst_slot[owner], node] = owner
    K = {k: kinds.index(k) for k in kinds}
    g = lat.node_grid
    xyz = lat.nodes
    rows: list[tuple] = []  # (kind, parts (m, 3), positions (m, 3), seat, surface, pad, sign)

    def add(kind, parts, pos, sign, seat=None, surf=None, pad=None, tied=True, arm=None):
        m = len(parts)
        if m == 0:
            return
        nan = np.full(m, np.nan)
        rows.append((np.full(m, KINDS.index(kind), dtype=np.int8),
                     np.asarray(parts, dtype=np.int64).reshape(m, 3),
                     np.asarray(pos, dtype=np.float64).reshape(m, 3),
                     nan if seat is None else seat, nan if surf is None else surf,
                     nan if pad is None else pad, np.broadcast_to(sign, (m,)).astype(np.int8),
                     np.broadcast_to(tied, (m,)).astype(bool),
                     np.full((m, 2), np.nan) if arm is None
                     else np.asarray(arm, dtype=np.float64).reshape(m, 2)))

    # slot crossings (and their snap-fits) at the nodes a rib and a stringer course share: the
    # surface halves' under the skin, then the interior courses' at the node planes between
    # layers; where stringer cells meet at a rib plane, the node is each cell's: a row for each
    pairs = np.unique(np.column_stack([node, owner]), axis=0)  # (node, instance), sorted
    least_strain = []  # the roomiest cell's snap-fit strain, per surface course
    d_inner = max(float(pad_depth_mm(np.array([grid.pitch_mm / 2]), grid.pitch_mm, sz)[0]),
                  2.0 * (sz.relief_h + sz.web + tol.web_margin_mm))
    for course, sign, z_ref in ([(n_layers, 1, z_sheet[-1]), (0, -1, z_sheet[0])]
                                + [(c, 1, np.nan) for c in range(1, n_layers)]):
        mine = pairs[(inst_slot[pairs[:, 1]] == STR(course))
                     & (of_node[RIB(course), pairs[:, 0]] >= 0)]
        n, s_inst = mine[:, 0], mine[:, 1]
        order = np.lexsort((s_inst, xyz[n, 0], xyz[n, 1]))
        n, s_inst = n[order], s_inst[order]
        parts = np.column_stack([of_node[RIB(course), n], s_inst, np.full(len(n), -1)])
        pos = xyz[n]
        if 0 < course < n_layers:
            # an interior crossing: a pad round the node, the rib's slot from below up to the
            # node, the stringer's from above down to it (the rib goes on over the stringer
            # standing on the sheet below, as on a surface half); the sheets above and below
            # hold the courses, so no snap-fit. Over the tube (the course on the tube's sheet,
            # the tube's column) the bearing ring under the rib's slot would have to pass the
            # stringer's pad: there the slots are the other way round (side -1: the rib's from
            # above, the stringer's from below), the stringer going on after the rib
            z = xyz[n, 2]
            over = np.zeros(len(n), bool)
            if wing.spec.torque_tube.enabled and course == grid.tube_layer + 1:
                over = np.abs(xyz[n, 0] - grid.tube_axis_x_mm) < 1e-6
            side = np.where(over, -1, 1)
            add(JointKind.SLOT_CROSSING, parts, pos, side, z, z + side * d_inner,
                z - side * d_inner)
            continue
        v_node = sign * (xyz[n, 2] - z_ref)
        v_top = half_height_mm(wing, xyz[n, 0], sign, z_ref)
        # deep enough that the rib's slot relief (at the seat, halfway) ends the minimum web
        # above the pad's end, where a snap-fit arm leaves it
        v_pad = np.minimum(v_node - pad_depth_mm(v_node, grid.pitch_mm, sz),
                           v_top - 2.0 * (sz.relief_h + sz.web + tol.web_margin_mm))
        v_seat = 0.5 * (v_pad + v_top)
        add(JointKind.SLOT_CROSSING, parts, pos, sign, z_ref + sign * v_seat,
            z_ref + sign * v_top, z_ref + sign * v_pad)
        snap = _snap_fits(wing, sz, n, s_inst, of_node[RIB(course)], v_node, v_pad, no_snap)
        if isinstance(snap, float) or snap is None:
            least_strain.append(np.nan if snap is None else snap)
        else:
            s_rows, cells, v_latch, arm, least = snap
            least_strain.append(least)
            node_s = n[s_rows]
            add(JointKind.SNAP_FIT, np.column_stack([of_node[RIB(course), node_s], cells]),
                xyz[node_s], sign, z_ref + sign * v_seat[s_rows],
                z_ref + sign * v_top[s_rows], z_ref + sign * v_latch, arm=arm)

    # feet on each sheet: one tie through the course above, the sheet and the course below
    every = wing.spec.joints.tie_every
    for slot_of, is_rib in ((RIB, True), (STR, False)):
        for level in range(n_layers):
            sheet = of_node[SHEET(level)]
            upper, lower = of_node[slot_of(level + 1)], of_node[slot_of(level)]
            mid = g[:, 2] == GRID * level + GRID // 2
            n = np.flatnonzero(mid & (sheet >= 0) & ((upper >= 0) | (lower >= 0)))
            n = n[np.lexsort((xyz[n, 0], xyz[n, 1]))]
            # along a rib the feet are the column faces, along a stringer the span faces
            along = g[n, 0] // GRID if is_rib else g[n, 1] // GRID
            last = grid.n_chord if is_rib else grid.n_span
            tied = (along % every == 0) | (along == last)
            if is_rib and len(n):
                # a rib foot's tie needs its web all round inside the section: at a round nose
                # (a drooped one most) the surface curves closer to the hole than its height;
                # the first foot with room is tied instead
                room = _tie_room(wing, sz, xyz[n, 0], z_sheet[level])
                if not room.any():
                    raise SpecError(_no_tie_room(wing, sz, xyz[n, 0]))
                tied = (tied | (along == along[room].min())) & room
            add(JointKind.FOOT_ON_SHEET, np.column_stack([upper[n], sheet[n], lower[n]]), xyz[n],
                1, tied=tied)

    # the tip cap's tabs: at each node of the tip face where both halves of a stringer stand on
    # the spar sheet, one cable tie through the two halves' tabs outboard of the plate
    if wing.spec.torque_tube.enabled:
        from fabgen.tip_tabs import TipTabs, tab_sites

        tabs = TipTabs.from_sizes(sz)
        end = tab_sites(wing)
        level = (g[end, 2] - GRID // 2) // GRID
        upper, lower = of_node[STR(0) + level + 1, end], of_node[STR(0) + level, end]
        ok = (of_node[SHEET(0) + level, end] >= 0) & (upper >= 0) & (lower >= 0)
        end, level, upper, lower = end[ok], level[ok], upper[ok], lower[ok]
        pos = np.column_stack([xyz[end, 0], xyz[end, 1] + tabs.pad_end + tabs.hole_y,
                               z_sheet[level]])
        add(JointKind.TIP_TAB, np.column_stack([upper, lower, np.full(len(end), -3)]), pos, 1)

    # where the sheet is, chordwise: each piece's nodes and its pads
    spans = []
    reach = max(sz.tie_r + sz.web, sz.strut)
    for k in np.flatnonzero(inst_kind == K[Kind.SPAR_SHEET]):
        nx = xyz[lat.struts[instances[k].struts].ravel(), 0]
        spans.append((instances[k].course, nx.min() - reach, nx.max() + reach))
    spans = np.array(sorted(spans), dtype=np.float64).reshape(-1, 3)
    sheet_level = spans[:, 0].astype(np.int64)
    spans = spans[:, 1:].copy()

    # rib halves: nose and tail ties, bearings, skin pin sites and detents
    ribs = {}
    for k in np.flatnonzero(inst_slot <= RIB(n_layers)):
        ribs.setdefault(int(inst_index[k]), {})[int(inst_slot[k])] = int(k)
    j_idx = np.array(sorted(ribs), dtype=np.int64)
    course_of = lambda c: np.array([ribs[j].get(RIB(c), -1) for j in j_idx],  # noqa: E731
                                   dtype=np.int64)
    up, lo = course_of(n_layers), course_of(0)
    y_rib = (j_idx + 0.5) * grid.pitch_mm
    both = (up >= 0) & (lo >= 0)
    sec = _section(wing)
    stations = []
    if len(spans):
        # as near the edges as the tie fits: the nose and the tail are closed loops of cap
        stations.append(_tie_station(wing, sz, sec.x_min, spans[:, 0].min() - sz.butt_margin,
                                     False))
        stations.append(_tie_station(wing, sz, spans[:, 1].max() + sz.butt_margin, sec.x_max,
                                     True))
    for x_tie in stations:
        if x_tie is None or not both.any():
            continue
        pos = np.column_stack([np.full(both.sum(), x_tie), y_rib[both],
                               np.full(both.sum(), z_mid)])
        add(JointKind.ZIP_TIE, np.column_stack([up[both], lo[both], np.full(both.sum(), -1)]),
            pos, 1)
    # the bearing: the rib courses above and below the tube's sheet level close round it
    b_up, b_lo = course_of(grid.tube_layer + 1), course_of(grid.tube_layer)
    ring = (b_up >= 0) & (b_lo >= 0)
    if wing.spec.torque_tube.enabled and ring.any():
        pos = np.column_stack([np.full(ring.sum(), grid.tube_axis_x_mm), y_rib[ring],
                               np.full(ring.sum(), grid.tube_axis_z_mm)])
        add(JointKind.BEARING, np.column_stack([b_up[ring], b_lo[ring],
                                                np.full(ring.sum(), -2)]), pos, 1)
    faces_x = grid.x0_mm + np.arange(grid.n_chord + 1) * grid.pitch_mm
    for sign, half in ((1, up), (-1, lo)):
        have = half >= 0
        if not have.any():
            continue
        jj, xx = np.meshgrid(np.flatnonzero(have), faces_x, indexing="ij")
        z = z_mid + sign * half_height_mm(wing, xx.ravel(), sign)
        pos = np.column_stack([xx.ravel(), y_rib[jj.ravel()], z])
        parts = np.column_stack([half[jj.ravel()], np.full((jj.size, 2), -1)])
        add(JointKind.SKIN_PIN, parts, pos, sign)
        x_end = tail_end_x_mm(wing, sz, sign)
        x_d = _detent_x_mm(wing, sz, sign, x_end - sz.detent_w / 2 - sz.min_feature)
        z_d = z_mid + sign * float(half_height_mm(wing, np.array([x_d]), sign)[0])
        m = int(have.sum())
        pos = np.column_stack([np.full(m, x_d), y_rib[have], np.full(m, z_d)])
        add(JointKind.SKIN_DETENT, np.column_stack([half[have], np.full((m, 2), -1)]), pos, sign)

    if rows:
        cols = [np.concatenate([r[i] for r in rows]) for i in range(9)]
    else:
        cols = [np.zeros(0, np.int8), np.zeros((0, 3), np.int64), np.zeros((0, 3))] + \
               [np.zeros(0)] * 3 + [np.zeros(0, np.int8), np.zeros(0, bool), np.zeros((0, 2))]
    for c in cols:
        c.setflags(write=False)
    spans.setflags(write=False)
    sheet_level.setflags(write=False)
    jt = wing.spec.joints
    tie = f"cable tie {jt.zip_tie_width_mm:g} x {jt.zip_tie_thickness_mm:g} mm"
    return JointSet(instances=tuple(instances), names=tuple(instance_name(i) for i in instances),
                    kind=cols[0], parts=cols[1], position_mm=cols[2], seat_z_mm=cols[3],
                    surface_z_mm=cols[4], pad_z_mm=cols[5], sign=cols[6], tied=cols[7],
                    arm_mm=cols[8], sizes=sz,
                    snap_least_strain=float(np.nanmin(least_strain)) if np.isfinite(
                        least_strain).any() else float("nan"),
                    hardware={JointKind.FOOT_ON_SHEET: tie, JointKind.ZIP_TIE: tie,
                              JointKind.TIP_TAB: tie,
                              JointKind.SKIN_PIN: f"retaining pin"
                                                  f" {wing.spec.skin.pin_diameter_mm:g} mm"},
                    sheet_spans_x_mm=spans, sheet_level=sheet_level)


def snap_fit_summary(joints: JointSet, spec) -> str:
    """One line on the snap-fits: how many at how many crossings, the arm, barb and strain, and
    why the other crossings have none."""
    jt = spec.joints
    if jt.snap_fit_every == 0:
        return "none (joints.snap_fit_every = 0)"
    cross = joints.of_kind(JointKind.SLOT_CROSSING)
    at = np.unique(np.column_stack([joints.parts[cross, 0], joints.position_mm[cross]]), axis=0)
    rows = joints.of_kind(JointKind.SNAP_FIT)
    n = len(rows)
    sz = joints.sizes
    worst = snap_worst_case(spec, joints)
    tols = (f"at the worst case of the slot's play, the sheet's +-"
            f"{spec.structure.sheet_thickness_tolerance_mm:g} mm and the cut's +-"
            f"{spec.machine.cut_tolerance_mm:g} mm")
    if n:
        leg, link = joints.arm_mm[rows, 0], joints.arm_mm[rows, 1]
        text = (f"{n} at {len(at)} crossings (two Js each, one each side of the slot: a"
                f" {sz.snap_width:g} mm leg {leg.min():.1f}-{leg.max():.1f} mm long on a"
                f" {link.min():.1f}-{link.max():.1f} mm link; {sz.snap_barb:.3g} mm barbs, square"
                f" latch faces of {worst.latch_face_mm:.2f} mm; {tols} they hold"
                f" {worst.engagement_min_mm:.2f} mm and strain at most"
                f" {100 * worst.strain_max:.3g} % going on <= {100 * jt.allowable_strain:.3g} %)")
    else:
        best = joints.snap_least_strain
        roomiest = (f" (the roomiest cell's would strain {100 * best:.2f} %: joints."
                    f"allowable_strain >= {math.ceil(1e4 * best) / 1e4:g} gives some, if the"
                    " laminate takes it)") if np.isfinite(best) else ""
        text = (f"none at {len(at)} crossings: no cell under a node holds a leg and link that"
                f" push the {sz.snap_barb:.3g} mm barb aside by {worst.deflection_max_mm:.2f} mm"
                f" ({tols}) within joints.allowable_strain = {jt.allowable_strain:g}{roomiest};"
                " the ties hold the cells")
    if 0 < n < len(at):
        every = f", every {jt.snap_fit_every}-th of those with room" if jt.snap_fit_every > 1 \
            else ""
        text += (f"; {len(at) - n} crossings without one{every} (the cell under a node must"
                 f" hold the leg, its barb and its link above the spar sheet within the"
                 f" allowable strain, clear of the bearing)")
    # what they retain, counted by part: a stringer part latched by one or more snap-fits
    stringers = np.flatnonzero([i.kind in (Kind.STRINGER_UPPER, Kind.STRINGER_LOWER)
                                for i in joints.instances])
    snap = joints.of_kind(JointKind.SNAP_FIT)
    latched = np.isin(stringers, joints.parts[snap, 1])
    feet = joints.of_kind(JointKind.FOOT_ON_SHEET)
    tied_rows = feet[joints.tied[feet]]
    tied = np.isin(stringers, joints.parts[tied_rows][:, [0, 2]])
    text += (f"; they latch {int(latched.sum())} of the {len(stringers)} stringer parts;"
             f" {int((~latched & ~tied).sum())} stringer part(s) have neither a snap-fit nor a"
             " tied foot (held only by the slots of the tied ribs they cross)")
    return text


def butt_tie_summary(wing: WingGeometry, joints: JointSet) -> str:
    """Where a rib's halves butt on the mid-plane ahead of and behind the spar sheet (the nose
    and the tail): tied there through both halves, or why no tie fits and which tied foot
    holds them nearest."""
    spans = joints.sheet_spans_x_mm
    if not len(spans):
        return "no spar sheet between the halves"
    sz = joints.sizes
    sec = _section(wing)
    x_tie = joints.position_mm[joints.of_kind(JointKind.ZIP_TIE), 0]
    feet = joints.of_kind(JointKind.FOOT_ON_SHEET)
    x_foot = joints.position_mm[feet[joints.tied[feet]], 0]
    need = _butt_pad_need(sz)
    nose_lo = max(nose_start_x_mm(wing, sz, 1), nose_start_x_mm(wing, sz, -1), sec.x_min)
    tail_hi = min(tail_end_x_mm(wing, sz, 1), tail_end_x_mm(wing, sz, -1))
    ends = (("nose", nose_lo, float(spans[:, 0].min()) - sz.butt_margin, np.min),
            ("tail", float(spans[:, 1].max()) + sz.butt_margin, tail_hi, np.max))
    words = []
    for name, lo, hi, nearest in ends:
        here = x_tie[(x_tie >= lo - 1e-6) & (x_tie <= hi + 1e-6)]
        if here.size:
            words.append(f"{name} tied through both halves at x = {here[0]:.1f} mm"
                         f" ({here.size} ties)")
            continue
        if hi - lo < sz.min_feature:
            words.append(f"{name}: the halves do not butt there (one half carries it)")
            continue
        held = (f"; the tied foot at x = {nearest(x_foot):.1f} mm holds both halves"
                if x_foot.size else "")
        if hi - lo < 2 * (sz.tie_r + sz.web + tol.web_margin_mm):
            why = f"too short for a tie's {2 * (sz.tie_r + sz.web):.1f} mm pad"
        else:
            xs, room = _butt_pad_room(wing, sz, lo, hi)
            fits = room >= need
            why = (f"the shorter half is at most {max(float(room.max()), 0.0):.1f} mm tall over a"
                   f" tie's pad, which needs {need:.1f} mm on each side of the mid-plane"
                   if not fits.any() else "a tie's pad there comes within a web and a cap of"
                   " the section's surface")
        words.append(f"{name} untied: the halves butt over x = {lo:.1f}-{hi:.1f} mm, {why}"
                     f"{held}")
    return "; ".join(words)


def half_material_mm(wing: WingGeometry, x_mm: np.ndarray, sign: int) -> np.ndarray:
    """(k,) how much of the part section a half holds at x [mm]: from the mid-plane to its
    surface, or, where a cambered section lies wholly on the half's side of the mid-plane, the
    section's own thickness."""
    sec = _section(wing)
    x = np.asarray(x_mm, dtype=np.float64)
    z_mid = wing.grid.z_mid_mm
    if sign > 0:
        return sec.z_upper(x) - np.maximum(sec.z_lower(x), z_mid)
    return np.minimum(sec.z_upper(x), z_mid) - sec.z_lower(x)


def _detent_x_mm(wing: WingGeometry, sz: JointSizes, sign: int, x_max: float) -> float:
    """x [mm] of a rib half's skin detent: as near the tail as ``x_max``, where the half holds
    its cap and a strut of material under the nub (a cambered section's half thins to nothing
    at its tail, and a nub on that wedge would stand apart from the part)."""
    xs = np.linspace(_section(wing).max_thickness()[0], x_max, 1601)
    ok = half_material_mm(wing, xs, sign) >= sz.rib_cap + sz.strut + tol.web_margin_mm
    return float(xs[ok][-1]) if ok.any() else float(x_max)


def nose_start_x_mm(wing: WingGeometry, sz: JointSizes, sign: int) -> float:
    """x [mm] where a rib half's nose starts: -inf where the half reaches the leading edge
    (its material grows past the minimum feature within a strut width of it), else the first
    station from which it holds the minimum feature across it: a cambered section's upper
    half (or a reflexed one's lower) starts where its surface leaves the mid-plane, in a wedge
    too thin to cut at its tip."""
    sec = _section(wing)
    xs = np.linspace(sec.x_min, sec.max_thickness()[0], 4001)
    slope = np.maximum(np.abs(np.gradient(sec.z_upper(xs), xs)),
                       np.abs(np.gradient(sec.z_lower(xs), xs)))
    across = half_material_mm(wing, xs, sign) / np.hypot(1.0, slope)
    ok = across >= sz.min_feature + tol.web_margin_mm
    if not ok.any():
        return float(xs[-1])
    first = float(xs[ok][0])
    return -np.inf if first <= sec.x_min + sz.strut else first


def _held_to_x_mm(wing: WingGeometry, sz: JointSizes, sign: int,
                  whole_from_x: float = np.inf) -> tuple[float, bool]:
    """x [mm] of the last station of the run, from the thickest station aft, where a half
    holds at least the minimum feature of material across it (the whole section aft of
    ``whole_from_x``), and whether it holds that much again further aft."""
    sec = _section(wing)
    # from the thickest station aft: a cambered section's half can end well before the tail
    xs = np.linspace(sec.max_thickness()[0], sec.x_max, 4001)
    # across the material, not vertically: a wedge between a sloping surface and the butt line
    # (or the other surface) is thinner across than its height, by the cosine of the steeper
    slope = np.maximum(np.abs(np.gradient(sec.z_upper(xs), xs)),
                       np.abs(np.gradient(sec.z_lower(xs), xs)))
    held = np.where(xs >= whole_from_x, sec.z_upper(xs) - sec.z_lower(xs),
                    half_material_mm(wing, xs, sign))
    ok = held / np.hypot(1.0, slope) >= sz.min_feature + tol.web_margin_mm
    if ok.all():
        return float(xs[-1]), False
    first_thin = int(np.argmin(ok))  # the run ends there: a tail that thickens again aft of a
    return float(xs[max(first_thin - 1, 0)]), bool(ok[first_thin:].any())  # neck: see below


def tail_takeover_x_mm(wing: WingGeometry, sz: JointSizes, sign: int) -> float | None:
    """x [mm] from which a rib half holds the whole section to its tail, across the mid-plane,
    or None. Where the other half thins below the minimum feature and the tail then droops
    (or rises) through the mid-plane onto the other side (an aft-loaded, supercritical
    section's cusp), the other half's tail would be a separate piece beyond a neck too thin
    to cut: the other half ends at the neck and this one carries the whole tail."""
    (own, _), (other, again) = _held_to_x_mm(wing, sz, sign), _held_to_x_mm(wing, sz, -sign)
    return float(other) if again and own > other + 1e-6 else None


def tail_end_x_mm(wing: WingGeometry, sz: JointSizes, sign: int) -> float:
    """x [mm] where a rib half's tail ends: the last station of the run from the thickest
    station aft where the half holds at least the minimum feature size of material across it
    (it butts its mirror half on the mid-plane there, or, on a cambered section's trailing
    edge, is the whole section; past :func:`tail_takeover_x_mm` it is the whole section)."""
    take = tail_takeover_x_mm(wing, sz, sign)
    return _held_to_x_mm(wing, sz, sign, np.inf if take is None else take)[0]


