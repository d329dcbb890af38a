"""Bill of materials and assembly order, counted from the parts, the joint records and the 3-D wing.

Nothing here is typed in: every quantity is counted from the model.

* **Parts**: one row per cut part type (waterjet, from :class:`~fabgen.parts.catalog.PartCatalog`)
  and per skin strip type (laser, from :class:`~fabgen.skin.Skin`): quantity, finished area, cut
  length (true arcs) and pierces (one per closed contour), mass each and in all.
* **Hardware**: cable ties (one per tied foot and per nose / tail tie, by size), retaining pins
  (one per skin pin site; each takes two holes in its strip), the torque tube (length and mass
  from its solid in the 3-D wing), the tip cap plate (from its solid) and the shaft collars (one
  gripping the tube at the tip cap, one at the drive end in the fuselage). Masses of bought items
  come from ``[assembly]``.
* **Sheets**: every nested waterjet and film sheet with its utilisation, cut length and pierces;
  the waterjet cut time is the tool path at ``machine.cut_speed_mm_min``, slowed on arcs
  tighter than ``machine.slow_arc_radius_mm`` (:func:`feed_time_s`), + pierces x
  ``machine.pierce_time_s``.
* **Assembly order** (:func:`assembly_steps`): numbered steps following the paper's sequence
  ("(1) snap fit and zip tie rib on stringer, (2) fill in rib with appropriate stringer cells,
  (3) repeat until all ribs are in place, (4) zip tie top and bottom spar, (5) zip tie to
  fuselage, (6) clip on skin panels"), adapted to fabgen's split parts: the spar sheet first;
  rib by rib from the root, the upper halves pushed down over the upper stringer halves (a
  stringer half enters with the first rib that crosses it); the wing turned over and the lower
  halves rib by rib, each rib then tied at its nose, tail and feet; the stringers' feet tied;
  the torque tube slid through the bearings, the tip cap and its collar, the fuselage; the
  lower skin layer, then the upper. Each step's time is the sum of ``[assembly]`` hand times
  over the parts it places and the joints it makes.
* **Buildability** (:func:`check_order`), on the joint graph alone, for any order of steps: a
  joint is made only when every part it joins is in place (no step needs a part a later step
  provides), and every precedence the joints imply holds: at a slot crossing the stringer half is
  in before its rib half (both are inserted towards the spar sheet; the rib's slot opens towards
  the sheet, so a stringer half inserted after the rib would have to slide through the rib's
  closed slot), a half is put on the spar sheet it stands on, the tip cap comes after the tube
  its collar grips, and an upper-layer skin strip after the lower-layer strips it laps over.

Units: mm, mm^2, g, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fabgen.errors import CheckFailed
from fabgen.joints import KINDS, JointKind, JointSet
from fabgen.mass import sheet_mass_g
from fabgen.parts.planes import Kind

#: the paper's assembly time for its wing [s] ("Assembly time is 8 h")
PAPER_ASSEMBLY_S = 8 * 3600.0

#: the paper's six assembly steps, quoted
PAPER_STEPS = {1: "snap fit and zip tie rib on stringer",
               2: "fill in rib with appropriate stringer cells",
               3: "repeat until all ribs are in place", 4: "zip tie top and bottom spar",
               5: "zip tie to fuselage", 6: "clip on skin panels"}

TUBE, TIP_CAP = "tube", "tip_cap"


class AssemblyOrderError(CheckFailed):
    """An assembly order that cannot be built (names the step, the parts and the joint)."""

    label = "assembly order"


# ------------------------------------------------------------------------------ rows


@dataclass(frozen=True, slots=True, kw_only=True)
class PartRow:
    """One part type in the BOM.

    kind : part kind name (``rib_upper`` ... ``spar_sheet``, ``skin_strip``); process :
    ``waterjet`` or ``laser``; thickness_mm [mm]; dxf : the part's DXF file in the output
    area_mm2 : finished area of one [mm^2]; cut_length_mm : tool path of one [mm] (arcs true);
    pierces : closed contours of one [-]; mass_each_g [g]; feed_time_s : the jet's time along
    one's tool path, slowed on tight arcs (:func:`feed_time_s`; waterjet parts) [s]
    """

    part_id: str
    kind: str
    process: str
    material: str
    thickness_mm: float
    dxf: str
    quantity: int
    area_mm2: float
    cut_length_mm: float
    pierces: int
    mass_each_g: float
    looks_like: tuple[tuple[str, float], ...] = ()  # (type id, outline distance [mm]) < 0.5 mm
    feed_time_s: float = 0.0

    @property
    def mass_total_g(self) -> float:
        return self.mass_each_g * self.quantity


#: two types of one kind whose outlines lie within this of each other could be swapped [mm]
LOOK_ALIKE_MM = 0.5


def look_alikes(catalog) -> dict[str, tuple[tuple[str, float], ...]]:
    """For each part type, the types of its kind a technician could take it for: outlines of
    the same size within :data:`LOOK_ALIKE_MM` everywhere (Hausdorff distance of the finished
    parts, each at its own lower-left corner) [mm]."""
    import shapely

    polys = [shapely.affinity.translate(t.flat.cut_polygon(0.05), *(-np.array(
        t.flat.cut_polygon(0.05).bounds[:2]))) for t in catalog.types]
    size = np.array([np.subtract(p.bounds[2:], p.bounds[:2]) for p in polys]).reshape(-1, 2)
    kind = np.array([t.kind.value for t in catalog.types])
    near = (np.abs(size[:, None, :] - size[None, :, :]).max(axis=2) <= LOOK_ALIKE_MM) \
        & (kind[:, None] == kind[None, :])
    np.fill_diagonal(near, False)
    out: dict[str, list] = {}
    for i, j in zip(*np.nonzero(np.triu(near))):
        d = max(_vertex_distance(polys[i], polys[j]), _vertex_distance(polys[j], polys[i]))
        if d <= LOOK_ALIKE_MM:
            a, b = catalog.types[i].part_id, catalog.types[j].part_id
            out.setdefault(a, []).append((b, d))
            out.setdefault(b, []).append((a, d))
    return {k: tuple(v) for k, v in out.items()}


def _vertex_distance(a, b) -> float:
    """The farthest vertex of polygon ``a`` from the rings of polygon ``b`` [mm]: one half of
    GEOS's discrete Hausdorff distance (``shapely.hausdorff_distance`` is the larger of the two
    directions, the same values), with ``b``'s edges in an R-tree instead of tried each against
    each vertex (dmw-2017's two stringers of 2 000 vertices: 0.21 -> 0.05 s)."""
    import shapely

    ra = [a.exterior, *a.interiors]
    rb = [np.asarray(r.coords) for r in (b.exterior, *b.interiors)]
    vertices = np.concatenate([np.asarray(r.coords)[:-1] for r in ra])
    edges = shapely.linestrings(np.concatenate([np.stack([r[:-1], r[1:]], axis=1) for r in rb]))
    _, d = shapely.STRtree(edges).query_nearest(shapely.points(vertices), return_distance=True)
    return float(d.max())


@dataclass(frozen=True, slots=True, kw_only=True)
class HardwareRow:
    """One hardware item: quantity (pieces), its size, where the count comes from, mass each and
    in all [g]; length_mm for cut-to-length stock (the tube) [mm], else None."""

    item: str
    quantity: int
    size: str
    counted_from: str
    mass_each_g: float
    length_mm: float | None = None

    @property
    def mass_total_g(self) -> float:
        return self.mass_each_g * self.quantity


@dataclass(frozen=True, slots=True, kw_only=True)
class SheetRow:
    """One nested sheet: stock (``waterjet`` CFRP or ``film``), its DXF, size [mm], utilisation
    [-], part instances on it, their cut length [mm] and pierces, and the cut time [s] (waterjet
    only; None for film)."""

    stock: str
    dxf: str
    size_mm: tuple[float, float]
    utilisation: float
    parts: int
    cut_length_mm: float
    pierces: int
    cut_time_s: float | None


@dataclass(frozen=True, slots=True, kw_only=True)
class Move:
    """How one part goes in: its instance name, its type, and the unit vector it travels along
    into its seat (wing frame; None for a film strip, wrapped round the section)."""

    part: str
    type_id: str
    direction: tuple[float, float, float] | None


@dataclass(frozen=True, slots=True, kw_only=True)
class Step:
    """One assembly step.

    number : 1-based; paper : the paper's step numbers it stands for; title, action : what to do
    parts : the part instances it places, in order (``"RU@3"``, ``"tube"``, ``"skin@03"``)
    joints : (k,) int64 joint rows (:class:`~fabgen.joints.JointSet`) it makes
    hardware : ((item, quantity), ...) what it uses; time_s : the estimated time [s]
    moves : one :class:`Move` per part placed, in order; wing_up : the wing's up direction
    during the step (wing frame); fixture : what holds the work (``"build stand"``: the spar
    sheet clamped at its ends, nothing under the wing; ``"board"``: a flat board under it)
    """

    number: int
    paper: tuple[int, ...]
    title: str
    action: str
    parts: tuple[str, ...]
    joints: np.ndarray
    hardware: tuple[tuple[str, int], ...]
    time_s: float
    moves: tuple[Move, ...] = ()
    wing_up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    fixture: str = "build stand"


@dataclass(frozen=True, slots=True, kw_only=True)
class Bom:
    """The BOM, the sheets, the totals and the assembly order of one wing."""

    parts: tuple[PartRow, ...]
    hardware: tuple[HardwareRow, ...]
    sheets: tuple[SheetRow, ...]
    steps: tuple[Step, ...]
    totals: dict
    problems: tuple[str, ...] = ()  # why the order cannot be carried out on the solids

    @property
    def assembly_time_s(self) -> float:
        return float(sum(s.time_s for s in self.steps))


# ------------------------------------------------------------------------ geometry sums


def bulge_segments_mm(ring: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n,) length [mm] and (n,) radius [mm] (inf for a straight) of each segment of a closed
    bulge ring (x, y, bulge), arcs as true arcs."""
    xy = np.asarray(ring, dtype=np.float64)[:, :2]
    b = np.asarray(ring, dtype=np.float64)[:, 2]
    c = np.hypot(*(np.roll(xy, -1, axis=0) - xy).T)
    sweep = 4.0 * np.arctan(np.abs(b))
    arc = (b != 0.0) & (c > 0.0)
    out = c.copy()
    radius = np.full(len(c), np.inf)
    half = np.sin(sweep[arc] / 2.0)
    out[arc] = c[arc] * (sweep[arc] / 2.0) / half  # r |sweep|
    radius[arc] = c[arc] / (2.0 * half)
    return out, radius


def bulge_ring_length_mm(ring: np.ndarray) -> float:
    """Length of a closed bulge ring (x, y, bulge) [mm], arcs as true arcs."""
    return float(np.sum(bulge_segments_mm(ring)[0]))


#: the feed on an arc of radius r is the straight feed x max(this, r / machine.slow_arc_radius_mm)
MIN_FEED_FRACTION = 0.2


def feed_time_s(lengths_mm: np.ndarray, radii_mm: np.ndarray, machine) -> float:
    """The time [s] to cut these segments: the straight feed ``machine.cut_speed_mm_min``,
    slowed on an arc of radius r below ``machine.slow_arc_radius_mm`` to r / that radius of it
    (at least :data:`MIN_FEED_FRACTION`): a jet lags on a tight arc and CAM slows it there."""
    frac = np.clip(np.asarray(radii_mm) / machine.slow_arc_radius_mm, MIN_FEED_FRACTION, 1.0)
    return float(np.sum(np.asarray(lengths_mm) / frac)) / machine.cut_speed_mm_min * 60.0


def _flat_cut(flat, machine) -> tuple[float, int, float]:
    """Cut length [mm], pierces and feed time [s] of one waterjet part as drawn (nominal): a
    bridged outer contour is cut in one open piece a bridge, each pierced, less the gaps (at
    full feed: they break straight edges)."""
    from fabgen.bridges import bridges_for, gap_mm

    ext, ints = flat.bulge_rings()
    segs = [bulge_segments_mm(r) for r in (ext, *ints)]
    r_hole = flat.round_holes[:, 2]
    lengths = np.concatenate([s[0] for s in segs] + [2 * math.pi * r_hole])
    radii = np.concatenate([s[1] for s in segs] + [r_hole])
    pierces = 1 + len(ints) + len(flat.round_holes)
    bridges = bridges_for(flat, machine)
    if bridges is not None and bridges.count:
        gaps = bridges.count * gap_mm(machine)
        pierces += bridges.count - 1
        return float(lengths.sum()) - gaps, pierces, \
            feed_time_s(lengths, radii, machine) - feed_time_s([gaps], [np.inf], machine)
    return float(lengths.sum()), pierces, feed_time_s(lengths, radii, machine)


def _strip_cut(st) -> tuple[float, int]:
    """Cut length [mm] and pierces of one skin strip."""
    length = bulge_ring_length_mm(st.outline) + sum(bulge_ring_length_mm(h) for h in st.holes)
    length += float(np.sum(2 * math.pi * np.asarray(st.circles).reshape(-1, 3)[:, 2]))
    return length, 1 + len(st.holes) + len(st.circles)


def part_rows(catalog, spec, skin=None, extra=()) -> tuple[PartRow, ...]:
    """One row per waterjet part type (``extra``: (flat part, kind) outside the catalog: the
    tip cap), then per skin strip type."""
    t = spec.structure.sheet_thickness_mm
    rho = spec.material.density_kg_m3
    rows = []
    alike = look_alikes(catalog)
    for p in catalog.types:
        f = p.flat
        length, pierces, feed_s = _flat_cut(f, spec.machine)
        rows.append(PartRow(part_id=f.part_id, kind=p.kind.name.lower(), process="waterjet",
                            material=spec.material.name, thickness_mm=t,
                            dxf=f"parts/{f.part_id}_mm.dxf", quantity=len(p.instances),
                            area_mm2=f.area_mm2, cut_length_mm=length, pierces=pierces,
                            feed_time_s=feed_s,
                            mass_each_g=float(sheet_mass_g(f.area_mm2, t, rho)),
                            looks_like=alike.get(f.part_id, ())))
    for f, kind in extra:
        length, pierces, feed_s = _flat_cut(f, spec.machine)
        rows.append(PartRow(part_id=f.part_id, kind=kind, process="waterjet",
                            material=spec.material.name, thickness_mm=t,
                            dxf=f"parts/{f.part_id}_mm.dxf", quantity=1, area_mm2=f.area_mm2,
                            cut_length_mm=length, pierces=pierces, feed_time_s=feed_s,
                            mass_each_g=float(sheet_mass_g(f.area_mm2, t, rho))))
    if skin is not None:
        sk = spec.skin
        for i, st in enumerate(skin.types):
            length, pierces = _strip_cut(st)
            rows.append(PartRow(part_id=st.type_id, kind="skin_strip", process="laser",
                                material="Kapton (polyimide film)", thickness_mm=sk.thickness_mm,
                                dxf=f"skin/strip-{i + 1:02d}_mm.dxf", quantity=st.quantity,
                                area_mm2=st.area_mm2, cut_length_mm=length, pierces=pierces,
                                mass_each_g=float(sheet_mass_g(st.area_mm2, sk.thickness_mm,
                                                               sk.density_kg_m3))))
    return tuple(rows)


def _tied_count(joints: JointSet, kind: JointKind) -> int:
    return int(np.sum((joints.kind == KINDS.index(kind)) & joints.tied))


def hardware_rows(joints: JointSet, placed, spec) -> tuple[HardwareRow, ...]:
    """The hardware counted from the joint records and the 3-D wing's tube and tip cap."""
    from fabgen.part_mass import hardware_each_g

    a = spec.assembly
    each = hardware_each_g(spec)  # what the modes put on the joints' nodes too
    jt = spec.joints
    rows = []
    ties_feet = _tied_count(joints, JointKind.FOOT_ON_SHEET)
    ties_butt = _tied_count(joints, JointKind.ZIP_TIE)
    ties_tip = _tied_count(joints, JointKind.TIP_TAB)
    item = joints.hardware  # the joint records' own names: "cable tie 2.5 x 1 mm", ...
    if ties_feet + ties_butt + ties_tip:
        tip = f", {ties_tip} tip cap tab pairs" if ties_tip else ""
        rows.append(HardwareRow(item=item[JointKind.FOOT_ON_SHEET],
                                quantity=ties_feet + ties_butt + ties_tip,
                                size=f"{jt.zip_tie_width_mm:g} mm wide, {jt.zip_tie_thickness_mm:g}"
                                     " mm thick nylon",
                                counted_from=f"{ties_feet} tied feet on the spar sheet,"
                                             f" {ties_butt} nose and tail ties{tip}",
                                mass_each_g=each[JointKind.FOOT_ON_SHEET]))
    pins = _tied_count(joints, JointKind.SKIN_PIN)
    if pins:
        sk, sz = spec.skin, joints.sizes
        spacing = (sk.pin_leg_spacing_mm if sk.pin_leg_spacing_mm is not None
                   else spec.structure.sheet_thickness_mm + sk.pin_diameter_mm)
        # through two films (a seam's overlap, or a splice) and down the rib cap's faces
        legs = 4 * sk.thickness_mm + sz.rib_cap + 1.0
        rows.append(HardwareRow(item=item[JointKind.SKIN_PIN], quantity=pins,
                                size=f"{sk.pin_diameter_mm:g} mm two-leg steel, legs at"
                                     f" {spacing:g} mm centres, at least {legs:.1f} mm long",
                                counted_from=f"{pins} skin pin sites (2 strip holes each)",
                                mass_each_g=each[JointKind.SKIN_PIN]))
    names = tuple(placed.names) if placed is not None else ()
    if TUBE in names:
        tube = placed.solids[names.index(TUBE)]
        bb = tube.bounding_box()
        tt = spec.torque_tube
        rows.append(HardwareRow(item="torque tube", quantity=1,
                                size=f"{tt.outer_diameter_mm:g} x {tt.wall_thickness_mm:g} mm"
                                     " CFRP tube",
                                counted_from=f"{len(joints.of_kind(JointKind.BEARING))} bearings"
                                             ", root to the tip cap's outer face",
                                mass_each_g=tube.volume() * tt.density_kg_m3 * 1e-6,
                                length_mm=float(bb[4] - bb[1])))
    if TUBE in names:
        rows.append(HardwareRow(item="shaft collar", quantity=2,
                                size=f"for {spec.torque_tube.outer_diameter_mm:g} mm tube",
                                counted_from="the tube's two ends: tip cap, drive arm",
                                mass_each_g=a.shaft_collar_mass_g))
    return tuple(rows)


def sheet_rows(waterjet_sheets, film_sheets, rows: tuple[PartRow, ...],
               spec) -> tuple[SheetRow, ...]:
    """Each nested sheet (:class:`~fabgen.nest.SheetLayout`) with its cut length [mm], pierces
    and (waterjet) cut time [s]."""
    by_id = {r.part_id: r for r in rows}
    m = spec.machine
    out = []
    for stock, sheets, folder in (("waterjet", waterjet_sheets, "sheets"),
                                  ("film", film_sheets, "skin")):
        for s in sheets or ():
            length = float(sum(by_id[p.part_id].cut_length_mm for p in s.placements))
            pierces = int(sum(by_id[p.part_id].pierces for p in s.placements))
            time_s = (sum(by_id[p.part_id].feed_time_s for p in s.placements)
                      + pierces * m.pierce_time_s if stock == "waterjet" else None)
            out.append(SheetRow(stock=stock, dxf=f"{folder}/sheet-{s.sheet_index + 1:02d}_mm.dxf",
                                size_mm=(s.width_mm, s.height_mm), utilisation=s.utilisation,
                                parts=len(s.placements), cut_length_mm=length, pierces=pierces,
                                cut_time_s=time_s))
    return tuple(out)


# ------------------------------------------------------------------------ assembly order


@dataclass(frozen=True, slots=True, kw_only=True)
class _Graph:
    """The joint graph as the order check needs it.

    names : every part instance (cut parts, tube, tip cap, strips)
    row_parts : per joint row, the names it joins (skin rows: the rib half and its strip)
    before : ((a, b, why, row), ...) a must be in before b (row: a joint row or -1)
    """

    names: tuple[str, ...]
    row_parts: tuple[tuple[str, ...], ...]
    before: tuple[tuple[str, str, str, int], ...]


def _graph(joints: JointSet, skin=None, has_tube: bool = False) -> _Graph:
    names = list(joints.names)
    rib_strip = {}
    if has_tube:
        names += [TUBE, TIP_CAP]
    if skin is not None:
        names += [s.name for s in skin.strips]
        for s in skin.strips:
            rib_strip.setdefault(s.rib, []).append(s.name)
    inst = joints.instances
    row_parts = []
    before = []
    k_cross = KINDS.index(JointKind.SLOT_CROSSING)
    k_foot = KINDS.index(JointKind.FOOT_ON_SHEET)
    skin_kinds = (KINDS.index(JointKind.SKIN_PIN), KINDS.index(JointKind.SKIN_DETENT))
    for row in range(len(joints)):
        idx = joints.parts[row]
        kind = int(joints.kind[row])
        got = tuple(joints.names[i] if i >= 0 else TUBE if i == -2 else TIP_CAP for i in idx
                    if i >= 0 or (i in (-2, -3) and has_tube))
        if kind in skin_kinds:
            got = got + tuple(rib_strip.get(inst[idx[0]].index, ()))
        row_parts.append(got)
        if kind == k_cross and inst[idx[0]].kind.is_inner and joints.sign[row] < 0:
            # over the tube: the rib's slot opens up, away from the sheet it stands on
            before.append((joints.names[idx[0]], joints.names[idx[1]],
                           "the rib's slot opens upwards over the tube, so the stringer goes"
                           " on after it", row))
        elif kind == k_cross:
            before.append((joints.names[idx[1]], joints.names[idx[0]],
                           "the rib's slot opens towards the spar sheet, so the stringer half"
                           " would have to slide through it", row))
        elif kind == k_foot:
            for i in (idx[0], idx[2]):
                if i >= 0 and i == idx[2] and inst[i].kind.is_inner:
                    # an interior course is in before the sheet lowered onto its top feet
                    before.append((joints.names[i], joints.names[idx[1]],
                                   "the sheet is lowered onto the interior course under it",
                                   row))
                elif i >= 0:
                    before.append((joints.names[idx[1]], joints.names[i],
                                   "the half is put on the spar sheet it stands on", row))
    if has_tube:
        before.append((TUBE, TIP_CAP, "the tip cap's collar grips the tube", -1))
        tip = max((i.index for i in inst if i.kind in (Kind.RIB_UPPER, Kind.RIB_LOWER)),
                  default=None)
        for i, p in enumerate(inst):
            if p.kind in (Kind.RIB_UPPER, Kind.RIB_LOWER) and p.index == tip:
                before.append((joints.names[i], TIP_CAP, "the tip cap sits on the tip rib", -1))
    if skin is not None:
        layer = {s.rib: skin.by_id()[s.type_id].layer for s in skin.strips}
        for s in skin.strips:
            for nb in (s.rib - 1, s.rib + 1):
                if nb in layer and layer[nb] < layer[s.rib]:
                    before += [(n, s.name, "the upper-layer strip laps over the lower strip's"
                                " edge", -1) for n in rib_strip[nb]]
            if s.piece > 0:
                before.append((rib_strip[s.rib][s.piece - 1], s.name, "a splice's piece nearer"
                               " the leading edge laps over the piece before it", -1))
    return _Graph(names=tuple(names), row_parts=tuple(row_parts), before=tuple(before))


def _hardware_of(joints: JointSet, rows: np.ndarray) -> dict[str, int]:
    out: dict[str, int] = {}
    for row in rows:
        item = joints.hardware.get(KINDS[joints.kind[row]], "") if joints.tied[row] else ""
        if item:
            out[item] = out.get(item, 0) + 1
    return out


def _step_time_s(spec, joints: JointSet, parts: tuple[str, ...], rows: np.ndarray,
                 extra_s: float = 0.0) -> float:
    """Hand time of a step [s]: per part placed and per joint made (``[assembly]``)."""
    a = spec.assembly
    per_kind = {JointKind.SLOT_CROSSING: a.slot_crossing_s, JointKind.SNAP_FIT: a.snap_fit_s,
                JointKind.BEARING: a.bearing_s, JointKind.SKIN_PIN: a.skin_pin_s}
    tie_kinds = (JointKind.FOOT_ON_SHEET, JointKind.ZIP_TIE, JointKind.TIP_TAB)
    t = extra_s
    for p in parts:
        if p.startswith("skin@"):
            t += a.skin_strip_s
        elif p == TIP_CAP:
            t += a.tip_cap_s
        else:
            t += a.part_place_s
    for row in rows:
        kind = KINDS[joints.kind[row]]
        if kind in tie_kinds:
            t += a.zip_tie_s if joints.tied[row] else 0.0
        else:
            t += per_kind.get(kind, 0.0)
    return float(t)


def _list(names) -> str:
    names = list(names)
    return ", ".join(names) if len(names) <= 8 else ", ".join(names[:6]) + f", ... ({len(names)})"


#: the way each kind of part goes in [unit vector, wing frame]: the upper halves down onto the
#: sheet, the lower halves up to it, the tube in from the root, the tip cap onto its end
DIRECTION = {Kind.SPAR_SHEET: (0.0, 0.0, -1.0), Kind.RIB_UPPER: (0.0, 0.0, -1.0),
             Kind.STRINGER_UPPER: (0.0, 0.0, -1.0), Kind.RIB_LOWER: (0.0, 0.0, 1.0),
             Kind.STRINGER_LOWER: (0.0, 0.0, 1.0), Kind.RIB_INNER: (0.0, 0.0, -1.0),
             Kind.STRINGER_INNER: (0.0, 0.0, -1.0)}
TUBE_DIRECTION, TIP_CAP_DIRECTION = (0.0, 1.0, 0.0), (0.0, -1.0, 0.0)


def _stacked_core(joints: JointSet, by_kind: dict, cross: np.ndarray, placed_str: set,
                  add, tube_step) -> None:
    """The steps of a wing more than one layer thick up to its surface halves, layer by layer
    from the bottom: the bottom sheet in the stand; then for each interior course, rib by rib
    from the root, its stringer courses stood on the sheet below and the rib pushed down over
    them, and the next level's sheet lowered onto the course (the tube slid in once its
    sheet is down: the course above closes the bearings round it)."""
    inst = joints.instances
    levels = sorted({inst[i].course for i in by_kind.get(Kind.SPAR_SHEET, [])})
    sheets = {lev: [joints.names[i] for i in by_kind.get(Kind.SPAR_SHEET, [])
                    if inst[i].course == lev] for lev in levels}
    tube_level = len(levels) // 2
    add(f"Sheet, level {levels[0]}", f"Clamp the bottom sheet piece(s) {_list(sheets[levels[0]])} flat in"
        " the build stand by their root and tip ends: the first interior course stands on it,"
        " the lower surface halves go up against it last.", (1,), sheets[levels[0]])
    if tube_step is not None and tube_level == levels[0]:
        tube_step()
    inner_ribs = by_kind.get(Kind.RIB_INNER, [])
    inner_str = by_kind.get(Kind.STRINGER_INNER, [])
    for lev in levels[1:]:
        course = lev  # the interior course between sheet levels lev - 1 and lev
        ribs = [r for r in inner_ribs if inst[r].course == course]
        # the stringers over the tube cross the ribs the other way round: they go on after them
        over = cross & (joints.sign < 0) & np.isin(joints.parts[:, 0], ribs)
        after = [int(s) for s in dict.fromkeys(joints.parts[over, 1].tolist())]
        for n_rib, rib in enumerate(sorted(ribs, key=lambda r: inst[r].index)):
            rows = np.flatnonzero(cross & (joints.parts[:, 0] == rib))
            new = [int(s) for s in dict.fromkeys(joints.parts[rows, 1].tolist())
                   if int(s) not in placed_str and int(s) not in after]
            if n_rib == 0:  # stringer courses that no rib crosses go in with the first rib
                new += [s for s in inner_str if inst[s].course == course and s not in new
                        and not np.any(cross & (joints.parts[:, 1] == s))]
            placed_str.update(new)
            stand = (f"Stand the course's stringer part(s) {_list(joints.names[s] for s in new)}"
                     f" on the level {lev - 1} sheet; p" if new else "P")
            ties = (" Its feet on the bottom sheet are tied when the lower surface halves go"
                    " on, last." if lev == 1 else " Then tie its tied feet, and the new"
                    " stringers', through the sheet below and the course under it.")
            add(f"Course {course}, rib {inst[rib].index + 1}",
                f"{stand}ush {joints.names[rib]} down over the stringers through its"
                f" {len(np.unique(joints.position_mm[rows], axis=0))} slot crossing(s)"
                f" until its feet meet the sheet.{ties}", (1, 2, 4), [joints.names[s] for s in new]
                + [joints.names[rib]])
        if after:
            placed_str.update(after)
            add(f"Course {course}, over the tube", f"Lower {_list(joints.names[s] for s in after)}"
                " onto the ribs over the tube until its feet meet the sheet (there the ribs' slots open"
                " upwards: the bearing rings under them must not pass the stringer).",
                (1, 2), [joints.names[s] for s in after])
        for s in inner_str:
            if inst[s].course == course and s not in placed_str:
                placed_str.add(s)
                add(f"Stringer {joints.names[s]}", f"Stand {joints.names[s]} on the level"
                    f" {lev - 1} sheet and tie its feet.", (2, 4), [joints.names[s]])
        add(f"Sheet, level {lev}", f"Lower the sheet piece(s) {_list(sheets[lev])} onto the"
            f" top feet of course {course}, the tie hole pairs beside each foot.", (1,),
            sheets[lev])
        if tube_step is not None and tube_level == lev:
            tube_step()


def _butt_ties(joints: JointSet, halves: list[int]) -> str:
    """' its nose and tail through both halves,' (or the nose or the tail alone), from the
    nose and tail tie rows of the rib whose half instances are ``halves``; '' where the rib has
    none (no tie pad fits where its halves butt: the summary says why)."""
    kind = joints.kind
    mine = np.isin(joints.parts[:, 0], halves)
    ties = joints.position_mm[mine & (kind == KINDS.index(JointKind.ZIP_TIE)), 0]
    feet = joints.position_mm[mine & (kind == KINDS.index(JointKind.FOOT_ON_SHEET)), 0]
    if not ties.size:
        return ""
    mid = feet.mean() if feet.size else float(np.mean(ties))
    ends = [w for w, here in (("nose", ties < mid), ("tail", ties > mid)) if here.any()]
    return f" its {' and '.join(ends)} through both halves,"


def _moves(parts, direction: dict[str, tuple | None], types: dict[str, str]) -> tuple[Move, ...]:
    return tuple(Move(part=p, type_id=types.get(p, p), direction=direction[p]) for p in parts)


def assembly_steps(joints: JointSet, spec, skin=None, has_tube: bool = False,
                   types: dict[str, str] | None = None) -> tuple[Step, ...]:
    """The assembly order (see the module docstring), in the build stand, wing up: the spar
    sheet, the tube, then rib by rib from the root both halves with their stringer cells, each
    rib tied as it goes on; the tip cap, the fuselage, the skin. Every joint row is made in
    exactly one step (the one whose parts complete it) and every part instance placed in
    exactly one, with its move (``types``: instance name -> part type id)."""
    types = types or {}
    inst = joints.instances
    k = {kind: KINDS.index(kind) for kind in KINDS}
    by_kind: dict[Kind, list[int]] = {}
    for i, p in enumerate(inst):
        by_kind.setdefault(p.kind, []).append(i)
    for v in by_kind.values():
        v.sort(key=lambda i: inst[i].index)
    direction: dict[str, tuple | None] = {joints.names[i]: DIRECTION[p.kind]
                                          for i, p in enumerate(inst)}
    direction[TUBE], direction[TIP_CAP] = TUBE_DIRECTION, TIP_CAP_DIRECTION
    if skin is not None:
        direction.update({s.name: None for s in skin.strips})
    plan: list[dict] = []  # title, action, paper, parts, extra_s, hardware extra

    def add(title, action, paper, parts, extra_s=0.0, extra_hw=()):
        plan.append(dict(title=title, action=action, paper=paper, parts=tuple(parts),
                         extra_s=extra_s, extra_hw=tuple(extra_hw)))

    stacked = any(p.stacked for p in inst)
    cross = joints.kind == k[JointKind.SLOT_CROSSING]
    placed_str: set[int] = set()

    def tube_step():
        n_b = len(joints.of_kind(JointKind.BEARING))
        if stacked:
            add("Torque tube", "Slide the torque tube in from the root along the tube's sheet"
                f" gap, in the {n_b} lower bearing halves standing under it, and hold it in the"
                " stand's root and tip collars: the course above closes the bearings round it.",
                (4,), [TUBE])
            return
        add("Torque tube", "Slide the torque tube in from the root along the spar sheet's tube"
            f" gap and hold it in the stand's root and tip collars: it is the spine the {n_b}"
            " bearing halves close round.", (4,), [TUBE])

    if not stacked:
        sheets = [joints.names[i] for i in by_kind.get(Kind.SPAR_SHEET, [])]
        add("Spar sheet", f"Clamp the spar sheet piece(s) {_list(sheets)} flat in the build"
            " stand by their root and tip ends, upper side up, both faces open: the halves"
            " stand on them from above and below.", (1,), sheets)
        if has_tube:
            tube_step()
    else:
        _stacked_core(joints, by_kind, cross, placed_str, add, tube_step if has_tube else None)
    ribs = sorted({inst[r].index for r in by_kind.get(Kind.RIB_UPPER, [])
                   + by_kind.get(Kind.RIB_LOWER, [])})
    sheet_word = {"upper": "top sheet", "lower": "bottom sheet"} if stacked else \
        {"upper": "spar sheet", "lower": "spar sheet"}
    for n_rib, j in enumerate(ribs):
        parts, words = [], []
        for side, rib_kind, str_kind, verb in (
                ("upper", Kind.RIB_UPPER, Kind.STRINGER_UPPER, "down"),
                ("lower", Kind.RIB_LOWER, Kind.STRINGER_LOWER, "up")):
            rib = next((r for r in by_kind.get(rib_kind, []) if inst[r].index == j), None)
            if rib is None:
                continue
            rows = np.flatnonzero(cross & (joints.parts[:, 0] == rib))
            new = [int(s) for s in dict.fromkeys(joints.parts[rows, 1].tolist())
                   if int(s) not in placed_str]
            if n_rib == 0:  # stringer halves that no rib crosses still go in with the first rib
                new += [s for s in by_kind.get(str_kind, []) if s not in new
                        and not np.any(cross & (joints.parts[:, 1] == s))]
            placed_str.update(new)
            what = "stringer cell(s)" if any(inst[s].piece >= 0 for s in new) \
                else "stringer half(s)"
            n_snap = int(np.sum((joints.kind == k[JointKind.SNAP_FIT])
                                & (joints.parts[:, 0] == rib)))
            snaps = (f", its {n_snap} snap-fit(s) clicking under the stringers' tongues"
                     if n_snap else "")
            hold = "stand" if side == "upper" else "hold"
            where = "on" if side == "upper" else "up against"
            stand = (f"{hold.capitalize()} the {side} {what}"
                     f" {_list(joints.names[s] for s in new)} {where} the {sheet_word[side]}; "
                     if new else "")
            words.append(f"{stand}push {joints.names[rib]} {verb} over them through its"
                         f" {len(np.unique(joints.position_mm[rows], axis=0))} slot crossing(s)"
                         f" until its feet meet the {sheet_word[side]}{snaps}")
            parts += [joints.names[s] for s in new] + [joints.names[rib]]
        tube = " closing its bearing round the tube" if has_tube and not stacked else ""
        ends = _butt_ties(joints, [r for r in by_kind.get(Kind.RIB_UPPER, [])
                                   + by_kind.get(Kind.RIB_LOWER, []) if inst[r].index == j])
        ties = (" Then tie the rib's tied feet through the upper half, the sheet and the lower"
                f" half,{ends} and the new stringer cells' tied feet to the sheet before the"
                " next rib closes the bay." if not stacked else
                " Then tie the halves' tied feet through the half, its sheet and the interior"
                f" course beyond it,{ends} and the new stringers' tied feet before the next rib"
                " closes the bay.")
        add(f"Rib {j + 1}", ". ".join(w[0].upper() + w[1:] for w in words) + f"{tube}.{ties}",
            (1, 2, 4), parts)
    for kind in (Kind.STRINGER_UPPER, Kind.STRINGER_LOWER):
        for s in by_kind.get(kind, []):
            if s not in placed_str:  # no rib of this side: place it on its own
                add(f"Stringer {joints.names[s]}", f"Stand {joints.names[s]} on the spar sheet"
                    " and tie its feet.", (2, 4), [joints.names[s]])
    if has_tube:
        n_tab = len(joints.of_kind(JointKind.TIP_TAB))
        tabs = (f" over the {2 * n_tab} stringer tabs through its {n_tab} slots until it bears on"
                " the spar sheet's end, tie each slot's pair of tabs together through their holes"
                " outboard of the plate (the tie's band keeps the plate on)" if n_tab else
                " against the tip rib")
        add("Tip cap", f"Slide the tip cap plate onto the tube's end{tabs} and bolt it to a"
            " shaft collar clamped on the tube.", (4,), [TIP_CAP],
            extra_hw=(("shaft collar", 1),))
        add("Fuselage", "Tie the root to the fuselage and clamp the drive arm's shaft collar on"
            " the tube.", (5,), [], extra_s=spec.assembly.fuselage_s,
            extra_hw=(("shaft collar", 1),))
    else:
        add("Fuselage", "Tie the root to the fuselage.", (5,), [],
            extra_s=spec.assembly.fuselage_s)
    if skin is not None:
        layer = {s.rib: skin.by_id()[s.type_id].layer for s in skin.strips}
        for lay, word in ((0, "lower"), (1, "upper")):
            strips = [s.name for s in skin.strips if layer[s.rib] == lay]
            spliced = any(s.pieces > 1 for s in skin.strips if layer[s.rib] == lay)
            splice = (" A spliced strip goes on piece by piece from the lower trailing edge,"
                      " each piece lapped over the one before at its splice pin."
                      if spliced else "")
            if strips:
                add(f"Skin, {word} layer", f"Wrap the {word}-layer strips {_list(strips)} round"
                    " their ribs from the trailing edge, catch each hook end on the tail"
                    f" detent and set the retaining pins.{splice}", (6,), strips)
    graph = _graph(joints, skin, has_tube)
    # every joint row is made at the step its last part goes in
    where = {}
    for n, step in enumerate(plan):
        for p in step["parts"]:
            where[p] = n
    made = np.array([max(where[p] for p in graph.row_parts[row]) for row in range(len(joints))],
                    dtype=np.int64)
    steps = []
    for n, s in enumerate(plan):
        rows = np.flatnonzero(made == n)
        rows.setflags(write=False)
        hw = _hardware_of(joints, rows)
        for item, q in s["extra_hw"]:
            hw[item] = hw.get(item, 0) + q
        steps.append(Step(number=n + 1, paper=s["paper"], title=s["title"], action=s["action"],
                          parts=s["parts"], joints=rows, hardware=tuple(sorted(hw.items())),
                          time_s=_step_time_s(spec, joints, s["parts"], rows, s["extra_s"]),
                          moves=_moves(s["parts"], direction, types)))
    return tuple(steps)


def check_order(steps, joints: JointSet, skin=None, has_tube: bool = False) -> tuple[str, ...]:
    """Why ``steps``, done in the given order, cannot be built (empty when they can).

    Checked on the joint graph: every part instance is placed exactly once; every joint is made
    once, and not before all the parts it joins are in; and every precedence the joints imply
    (see the module docstring) holds.
    """
    graph = _graph(joints, skin, has_tube)
    problems = []
    rank: dict[str, tuple[int, int]] = {}
    label = {}
    for n, step in enumerate(steps):
        for q, p in enumerate(step.parts):
            if p in rank:
                problems.append(f"{p} is placed twice (steps {label[p]} and {step.number})")
            rank[p] = (n, q)
            label[p] = step.number
    for p in graph.names:
        if p not in rank:
            problems.append(f"{p} is placed in no step")
    made_in = np.full(len(joints), -1, dtype=np.int64)
    for n, step in enumerate(steps):
        for row in step.joints:
            if made_in[row] >= 0:
                problems.append(f"joint {row} ({KINDS[joints.kind[row]].value}) is made twice")
            made_in[row] = n
            late = [p for p in graph.row_parts[row] if p in rank and rank[p][0] > n]
            if late:
                x, y, z = joints.position_mm[row]
                problems.append(
                    f"step {step.number} makes the {KINDS[joints.kind[row]].value} at"
                    f" ({x:.1f}, {y:.1f}, {z:.1f}) mm but needs {', '.join(late)}, which step"
                    f" {label[late[0]]} provides")
    for row in np.flatnonzero(made_in < 0):
        problems.append(f"joint {row} ({KINDS[joints.kind[row]].value}) is made in no step")
    for a, b, why, row in graph.before:
        if a in rank and b in rank and not rank[a] < rank[b]:
            at = ""
            if row >= 0:
                x, y, z = joints.position_mm[row]
                at = f" at ({x:.1f}, {y:.1f}, {z:.1f}) mm"
            problems.append(f"step {label[b]} puts in {b} before {a} (step {label[a]}){at}: {why}")
    return tuple(problems)


def require_buildable(steps, joints: JointSet, skin=None, has_tube: bool = False) -> None:
    """Raise :class:`AssemblyOrderError` naming the first problems of :func:`check_order`."""
    problems = check_order(steps, joints, skin, has_tube)
    if problems:
        more = f" (and {len(problems) - 3} more)" if len(problems) > 3 else ""
        raise AssemblyOrderError("; ".join(problems[:3]) + more)


def renumbered(steps) -> tuple[Step, ...]:
    """``steps`` numbered 1.. in their given order (to try other orders)."""
    from dataclasses import replace

    return tuple(replace(s, number=n + 1) for n, s in enumerate(steps))


def instance_types(catalog, skin=None) -> dict[str, str]:
    """Instance name -> part type id, for every cut part (and strip, tube and tip cap)."""
    joints = catalog.joints
    name = {id(inst): joints.names[k] for k, inst in enumerate(joints.instances)}
    out = {name[id(inst)]: t.part_id for t in catalog.types for inst in t.instances}
    if skin is not None:
        out.update({s.name: s.type_id for s in skin.strips})
    from fabgen.parts.tip_cap import TIP_CAP_ID

    out.update({TUBE: TUBE, TIP_CAP: TIP_CAP_ID})
    return out


# ---------------------------------------------------------------------------------- all


def build_bom(spec, catalog, *, placed=None, skin=None, waterjet_sheets=(),
              film_sheets=(), wing=None) -> Bom:
    """The BOM, sheets, totals and the checked assembly order.

    catalog : the cut parts; placed : the 3-D wing (:class:`~fabgen.model3d.PlacedWing`; the
    tube and tip cap come from it); skin : the strips; *_sheets : the nested sheets
    """
    joints = catalog.joints
    has_tube = placed is not None and TUBE in placed.names
    extra = ()
    if has_tube and wing is not None:  # the tip cap is a cut part (fabgen.parts.tip_cap)
        from fabgen.parts.tip_cap import tip_cap_part

        extra = ((tip_cap_part(wing, joints), "tip_cap"),)
    rows = part_rows(catalog, spec, skin, extra)
    hardware = hardware_rows(joints, placed, spec)
    sheets = sheet_rows(waterjet_sheets, film_sheets, rows, spec)
    steps = assembly_steps(joints, spec, skin, has_tube, types=instance_types(catalog, skin))
    require_buildable(steps, joints, skin, has_tube)
    problems = ()
    if placed is not None and wing is not None:  # the order replayed on the solids
        from fabgen.buildability import replay

        problems = replay(steps, placed, wing, joints, _graph(joints, skin, has_tube).row_parts,
                          skin)
    lattice_g = sum(r.mass_total_g for r in rows if r.process == "waterjet"
                    and r.kind != "tip_cap")
    cap_g = sum(r.mass_total_g for r in rows if r.kind == "tip_cap")
    skin_g = sum(r.mass_total_g for r in rows if r.process == "laser")
    hardware_g = sum(h.mass_total_g for h in hardware)
    wj = [s for s in sheets if s.stock == "waterjet"]
    totals = {
        "part_types": sum(r.process == "waterjet" for r in rows),
        "parts": sum(r.quantity for r in rows if r.process == "waterjet"),
        "strip_types": sum(r.process == "laser" for r in rows),
        "strips": sum(r.quantity for r in rows if r.process == "laser"),
        "hardware_items": sum(h.quantity for h in hardware),
        "lattice_mass_g": lattice_g, "tip_cap_mass_g": cap_g, "skin_mass_g": skin_g,
        "hardware_mass_g": hardware_g, "mass_g": lattice_g + cap_g + skin_g + hardware_g,
        "waterjet_sheets": len(wj), "film_sheets": len(sheets) - len(wj),
        "waterjet_cut_length_mm": sum(s.cut_length_mm for s in wj),
        "waterjet_pierces": sum(s.pierces for s in wj),
        "waterjet_cut_time_s": sum(s.cut_time_s for s in wj),
        "film_cut_length_mm": sum(s.cut_length_mm for s in sheets if s.stock == "film"),
        "steps": len(steps), "assembly_time_s": float(sum(s.time_s for s in steps)),
        "paper_assembly_time_s": PAPER_ASSEMBLY_S,
    }
    return Bom(parts=rows, hardware=hardware, sheets=sheets, steps=steps, totals=totals,
               problems=problems)
