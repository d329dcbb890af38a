"""Part types: identical instances share one type, a short stable id and a quantity.

Ids are the kind prefix (RU/RL upper/lower rib, SU/SL upper/lower stringer, RI/SI a thicker
wing's interior rib/stringer courses, SP spar sheet) and a
number counted from the root and the leading edge in the order types first appear, so the same
spec gives the same ids in every output.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely import affinity
from shapely.geometry import Polygon

from fabgen.errors import GeometryError
from fabgen.isolated import split_map
from fabgen.joints import JointSet, build_joints
from fabgen.parts.flat import CrampedCorner, FlatPart
from fabgen.lattice.cells import CELLS, Family
from fabgen.mass import sheet_mass_g
from fabgen.parts.outline import Outline, SnapArmBlocked, outline_key, part_outline
from fabgen.parts.planes import Kind, PartInstance, decompose
from fabgen.wing import WingGeometry
from fabgen.tolerance import tol


@dataclass(frozen=True, slots=True, kw_only=True)
class PartType:
    """A part type: the flat part to cut and every instance of it in the wing."""

    flat: FlatPart
    kind: Kind
    instances: tuple[PartInstance, ...]
    offsets_mm: np.ndarray  # (n, 2) float64 [mm]: where each instance's outline sits in its
    #                         own plane relative to the type's outline (translated duplicates)
    flipped: np.ndarray | None = None  # (n,) bool: the instance is the type turned over (a
    #                                    lower half cut from its upper half's type)

    @property
    def part_id(self) -> str:
        return self.flat.part_id

    def placements(self) -> np.ndarray:
        """(n, 4, 4) float64: for each instance, the map from the type's outline coordinates
        (u, v, w) [mm] to the wing frame: the in-plane offset, turned over about u (v, w -> -v,
        -w, a rotation) where the instance is flipped, then its plane's matrix."""
        out = np.stack([inst.frame.matrix() for inst in self.instances])
        shift = np.repeat(np.eye(4)[None], len(self.instances), axis=0)
        shift[:, :2, 3] = self.offsets_mm
        if self.flipped is not None and self.flipped.any():
            turn = np.diag([1.0, -1.0, -1.0, 1.0])
            shift[self.flipped] = turn @ shift[self.flipped]
        return out @ shift


@dataclass(frozen=True, slots=True, kw_only=True)
class PartCatalog:
    """All part types of a wing, and for every lattice strut the type that cuts it."""

    types: tuple[PartType, ...]
    strut_part: np.ndarray  # (s,) index into ``types``; -1 for struts no part cuts
    joints: JointSet  # every joint between the instances (fabgen.joints)

    def by_id(self) -> dict[str, FlatPart]:
        return {t.part_id: t.flat for t in self.types}

    @property
    def n_instances(self) -> int:
        return sum(len(t.instances) for t in self.types)

    def mass_by_family_g(self, sheet_thickness_mm: float, density_kg_m3: float) -> dict[Family, float]:
        """Mass of every cut part, finished area x thickness x density, per lattice
        :class:`~fabgen.lattice.cells.Family` (RIB, STRINGER, SPAR) [g]."""
        out = {Family.RIB: 0.0, Family.STRINGER: 0.0, Family.SPAR: 0.0}
        for t in self.types:
            out[t.kind.family] += sheet_mass_g(t.flat.area_mm2 * t.flat.quantity,
                                               sheet_thickness_mm, density_kg_m3)
        return out


def _shape_key(outline: Outline) -> str:
    """A hash of the outline up to translation (rounded to 1 um)."""
    poly = outline.polygon
    x0, y0 = poly.bounds[:2]
    moved = shapely.normalize(shapely.set_precision(affinity.translate(poly, -x0, -y0), 1e-3))
    holes = np.round(outline.round_holes - [x0, y0, 0], 3) + 0.0
    holes = holes[np.lexsort(holes.T[::-1])] if len(holes) else holes
    return hashlib.sha256(shapely.to_wkb(moved) + holes.tobytes()).hexdigest()


#: how many cramped corners one part may have repaired before it is an error
MAX_CORNER_REPAIRS = 200
#: closing radii tried at one cramped corner, in units of the inside radius
REPAIR_FACTORS = (2.0, 3.0, 4.0)


def _closed(poly: Polygon, radius_mm: float, keep_open, near=None, added=None,
            room=None) -> Polygon:
    """``poly`` closed by ``radius_mm`` (round joins: every inside corner and every gap narrower
    than two radii filled, as the jet leaves them), only within ``near`` and ``room`` when
    given, with what must stay open (the slots and their reliefs, a bore) cut back out; no
    needle slivers."""
    if added is None:
        closed = poly.buffer(radius_mm, quad_segs=4).buffer(-radius_mm, quad_segs=4)
        added = closed.difference(poly)
    if near is not None:
        added = added.intersection(near)
    if room is not None:  # never across the butt line into the other half, nor out of the skin
        added = added.intersection(room)
    out = poly.union(added).simplify(0.02 * radius_mm) if radius_mm > 0 else poly.union(added)
    if keep_open is not None and not keep_open.is_empty:
        out = out.difference(keep_open)
    # needles of material and cracks of void along the seams: a 1 µm opening and closing
    out = out.buffer(-1e-3, join_style="mitre").buffer(1e-3, join_style="mitre")
    out = out.buffer(1e-3, join_style="mitre").buffer(-1e-3, join_style="mitre")
    out = shapely.make_valid(out)
    if out.geom_type != "Polygon":
        polys = [g for g in getattr(out, "geoms", []) if g.geom_type == "Polygon"]
        out = max(polys, key=lambda g: g.area) if polys else poly
    return shapely.orient_polygons(out)


#: a gap of the outline narrower than this many slot widths that is not a slot is filled
SLIT_SLOT_WIDTHS = 1.2
#: a filled piece of the closing smaller than this x its radius squared is a corner's, left to
#: the fillet (a 45 deg corner fills 1.2 R^2, a 30 deg one 2.4 R^2, a gap tapering at 10 deg far more)
SLIT_AREA_R2 = 3.0


def _fill_slits(poly: Polygon, gap_mm: float, keep_open, room=None) -> Polygon:
    """``poly`` with every gap narrower than ``gap_mm`` that is not kept open filled: where a
    cambered section's halves meet the tail, the void between two caps tapers to a slit no
    mating part enters, a notch a shop reads as a slot too narrow for its sheet. The closing's
    pieces that are a corner's fill (small), or lie beside what is kept open (a slot, a
    snap-fit arm's room), are left as they are."""
    r = gap_mm / 2.0
    closed = poly.buffer(r, quad_segs=4).buffer(-r, quad_segs=4)
    pieces = shapely.get_parts(closed.difference(poly))
    slits = pieces[shapely.area(pieces) > SLIT_AREA_R2 * r * r] if len(pieces) else pieces
    if len(slits) and keep_open is not None and not keep_open.is_empty:
        slits = slits[shapely.distance(slits, keep_open) > 2.0 * r]  # not beside a slot, an arm
    if len(slits) == 0:
        return poly
    return _closed(poly, 0.0, keep_open, added=shapely.union_all(slits), room=room)


#: findings of material too thin: where closing does not help, the material round the point is
#: grown by the shortfall (+ the web margin) x these factors, within THICKEN_REACH_MM of it
THIN = ("mfg.web", "mfg.hole-edge")
THICKEN_FACTORS = (1.0, 2.0)
THICKEN_REACH_MM = 3.0
#: the review findings a local closing repairs: a corner too sharp for the jet, a gap below the
#: kerf, a notch a shop would read as a slot too narrow for its sheet, a cut-out too small
REPAIRABLE = ("mfg.inside-radius", "mfg.below-kerf", "mfg.slot", "mfg.hole", "mfg.hole-edge",
              "mfg.web", "contour.self-intersection")


#: how many webs below the design's (warnings, not errors) one part may have grown
MAX_WEB_GROWTHS = 40
#: the first reviews of a part repair one finding each (the fewest changes: a later finding
#: may go with an earlier repair; the templates' parts take at most 38, madcat-2019-scale's
#: rib, which batched repairs would change by 4 mm^2 and its stringers' snap-fits with it);
#: from the review after these the findings of one review are repaired together where they
#: lie REPAIR_APART_MM apart [mm]: a repair reaches at most 3 x 4 x the inside radius or
#: THICKEN_REACH_MM from its point, so two repairs this far apart change disjoint material
#: (a rib of 1.0 mm struts and sheet, dozens of thin webs: 397 reviews became ~150)
SINGLE_REPAIR_ROUNDS = 40
REPAIR_APART_MM = 15.0
#: a thin-web warning this near a flexure (a snap-fit arm) is the flexure's own width [mm]
FLEXURE_REACH_MM = 0.3


def _repairable(finding, flexures) -> bool:
    """An error of a :data:`REPAIRABLE` rule, or a web or ligament below the design's width
    (a warning) that is not at a flexure."""
    if finding.rule not in REPAIRABLE:
        return False
    if finding.severity.value == "error":
        return True
    return finding.rule in THIN and (flexures is None or not flexures.contains(
        shapely.Point(finding.x_mm, finding.y_mm)))


def _flat_part(part_id: str, outline: Outline, radius: float, quantity: int, *args,
               **kwargs) -> FlatPart:
    """:func:`_flat_part_drawn`, with the outline's flexures (its snap-fit arms, drawn at the
    machine's web on purpose) kept on the part (``_memo["flexures"]``, part-local [mm]) for
    parts.json, so that the review can tell them from a thin web."""
    flat = _flat_part_drawn(part_id, outline, radius, quantity, *args, **kwargs)
    flat._memo["flexures"] = outline.flexures
    return flat


def _flat_part_drawn(part_id: str, outline: Outline, radius: float, quantity: int,
               slot_width_mm: float | None = None, rules=None,
               kerf_offset_mm: float = 0.0) -> FlatPart:
    """The cut part. Where a junction is too cramped for one tangent arc of ``radius``, the
    outline around it alone is closed by 2 x the radius (what the jet leaves: the gaps it
    cannot enter filled; twice the radius, so that the polyline the closing leaves takes a
    fillet at each vertex with straights between them long enough to keep their direction on
    the 1 µm grid), and by 3, 4 x where it is still cramped. With the waterjet ``rules``, the
    part as it will be written is reviewed by the review's own kernel
    (:func:`fabgen.review.part_findings`) and each :data:`REPAIRABLE` finding is closed so
    too, around it alone; the findings left are kept with the part (``_memo["part_review"]``).
    The slots, their reliefs, the snap-fit arms' room and a bore stay as drawn
    (``outline.keep_open``): a repair never narrows a slot. Raises the cramped corner's error
    when no repair helps."""
    def attempt(poly):
        flat = FlatPart(part_id=part_id, outline=poly, round_holes=outline.round_holes,
                        inside_radius_mm=radius, quantity=quantity)
        flat.bulge_rings()
        return flat

    poly = outline.polygon
    flexures = outline.flexures.buffer(FLEXURE_REACH_MM) if not outline.flexures.is_empty \
        else None
    if slot_width_mm is not None:  # (None: the outline as given, for tests that alter it)
        poly = _fill_slits(poly, SLIT_SLOT_WIDTHS * slot_width_mm, outline.keep_open,
                           outline.room)
    tries: dict[tuple[float, float], int] = {}

    def repair(point, error, short_mm: float = 0.0) -> Polygon | None:
        key = (round(point[0], 1), round(point[1], 1))
        n = tries.get(key, 0)
        thicken = len(THICKEN_FACTORS) if short_mm > 0 else 0
        if n >= len(REPAIR_FACTORS) + thicken:
            if error is not None:
                raise error
            return None
        tries[key] = n + 1
        if n >= len(REPAIR_FACTORS):  # the closings did not help: grow the thin material
            grow = THICKEN_FACTORS[n - len(REPAIR_FACTORS)] * (short_mm + tol.web_margin_mm)
            added = poly.buffer(grow, join_style="mitre").difference(poly)
            return _closed(poly, 0.0, outline.keep_open, added=added, room=outline.room,
                           near=shapely.Point(point).buffer(THICKEN_REACH_MM, quad_segs=8))
        r = REPAIR_FACTORS[n] * radius
        return _closed(poly, r, outline.keep_open, room=outline.room,
                       near=shapely.Point(point).buffer(3.0 * r, quad_segs=8))

    good, good_findings = None, ()  # the last part whose tool path could be reviewed
    good_poly = None  # its outline
    grown = 0  # webs below the design's grown so far (a repair no error asked for)
    rounds = 0  # reviews so far
    done: list[tuple[float, float]] = []  # the points the last round repaired
    broke: set[tuple[float, float]] = set()  # points whose repair broke the outline's rings
    for _ in range(MAX_CORNER_REPAIRS):
        try:
            flat = attempt(poly)
        except CrampedCorner as exc:
            try:
                poly = repair(exc.point, exc)
            except CrampedCorner:
                if grown and good is not None:  # growing a web cramped a corner: before it
                    return _reviewed(good, good_findings)
                raise
            continue
        except GeometryError:  # the last round's repairs folded a ring: back, without them
            if good_poly is None or not done:
                raise
            broke.update((round(x, 1), round(y, 1)) for x, y in done)
            poly, done = good_poly, []
            continue
        if rules is None:
            return flat
        from fabgen.review import part_findings

        try:
            findings = part_findings(flat, rules, kerf_offset_mm=kerf_offset_mm)
        except GeometryError:  # a repair's tool path offset crosses itself: the one before
            return good if good is not None else flat
        good, good_findings, good_poly = flat, tuple(findings), poly
        rounds += 1
        done = []
        for f in findings:
            if f.x_mm is None or not _repairable(f, flexures) \
                    or (round(f.x_mm, 1), round(f.y_mm, 1)) in broke:
                continue
            if done and (rounds <= SINGLE_REPAIR_ROUNDS
                         or any(math.dist((f.x_mm, f.y_mm), p) < REPAIR_APART_MM for p in done)):
                continue  # seen again once the part is reviewed
            error = f.severity.value == "error"
            if not error and grown >= MAX_WEB_GROWTHS:
                continue
            short = (f.allowed - f.measured if f.rule in THIN and f.allowed is not None
                     and f.measured is not None else 0.0)
            try:
                repaired = repair((f.x_mm, f.y_mm), None, short)
            except shapely.errors.GEOSException:
                if error:
                    raise
                repaired = None
            if repaired is not None:
                grown += not error
                poly = repaired
                done.append((f.x_mm, f.y_mm))
        if not done:
            return _reviewed(flat, findings)
    return _reviewed(good, good_findings) if good is not None else attempt(poly)


def _reviewed(flat: FlatPart, findings) -> FlatPart:
    """The part, with the review's findings on it kept (``_memo["part_review"]``)."""
    flat._memo["part_review"] = tuple(findings)
    return flat


def _turned_over(outline: Outline) -> Outline:
    """The outline seen from the other side: (u, v) -> (u, -v)."""
    holes = np.array(outline.round_holes, dtype=np.float64).reshape(-1, 3) * [1.0, -1.0, 1.0]
    poly = shapely.orient_polygons(affinity.scale(outline.polygon, 1.0, -1.0, origin=(0, 0)))
    keep = affinity.scale(outline.keep_open, 1.0, -1.0, origin=(0, 0))
    room = None if outline.room is None else affinity.scale(outline.room, 1.0, -1.0,
                                                            origin=(0, 0))
    return Outline(polygon=poly, round_holes=holes, keep_open=keep, room=room,
                   flexures=affinity.scale(outline.flexures, 1.0, -1.0, origin=(0, 0)))



_UPPER = {Kind.RIB_LOWER: Kind.RIB_UPPER, Kind.STRINGER_LOWER: Kind.STRINGER_UPPER}


def _outlines(wing: WingGeometry, joints: JointSet,
              known: dict | None = None) -> tuple[list[Outline], list[bytes]]:
    """Every instance's outline and its :func:`outline_key`; instances that read the same
    inputs share one (``known``: key -> outline, kept across the catalog's passes)."""
    known = {} if known is None else known
    keys = [outline_key(k, joints, wing) for k in range(len(joints.instances))]
    todo = {}  # key -> the first instance that reads it
    for k, key in enumerate(keys):
        if key not in known:
            todo.setdefault(key, k)
    split_map(lambda k: part_outline(k, joints, wing, joints.names[k]), todo.values(),
              each=lambda k, outline: known.setdefault(keys[k], outline))
    return [known[key] for key in keys], keys


#: how many times the catalog is built again without snap-fits found beside a thin web
SNAP_PASSES = 3
#: more passes for arms with no room to bend (each drops that arm on every rib)
BLOCKED_ARM_PASSES = 12
#: a web finding this near a snap-fit's seat (in the rib's plane) is the arm's [mm]
SNAP_WEB_REACH_MM = 4.0


def _snaps_beside_thin_webs(wing: WingGeometry, catalog: "PartCatalog") -> np.ndarray:
    """Lattice nodes of the snap-fits where the rib half as cut has a web below the minimum
    near the arm (a steep strut brings the cell's void beside the arm up next to the slot's
    relief): measured by the review's own kernel on the part as it will be written, so that
    the parts and the review of their files agree."""
    from fabgen.joints import JointKind
    from fabgen.review import ReviewRules, part_findings
    from fabgen.spec import spec_to_dict

    joints = catalog.joints
    rows = joints.of_kind(JointKind.SNAP_FIT)
    if len(rows) == 0:
        return np.zeros(0, np.int64)
    rules = ReviewRules.from_spec_dict(spec_to_dict(wing.spec)).waterjet
    bad = []
    for t in catalog.types:
        if t.kind not in (Kind.RIB_UPPER, Kind.RIB_LOWER):
            continue
        k0 = joints.instances.index(t.instances[0])
        mine = rows[joints.parts[rows, 0] == k0]
        if len(mine) == 0:
            continue
        found = t.flat._memo.get("part_review")
        if found is None:
            found = part_findings(t.flat, rules)
        webs = [f for f in found if f.rule == "mfg.web" and f.severity.value == "error"]
        if not webs:
            continue
        at = np.array([[f.x_mm, f.y_mm] for f in webs])
        xz = np.column_stack([joints.position_mm[mine, 0], joints.seat_z_mm[mine]])
        if t.flipped[0]:
            xz = xz * [1.0, -1.0]
        near = np.min(np.hypot(xz[:, None, 0] - at[None, :, 0], xz[:, None, 1] - at[None, :, 1]),
                      axis=1) <= SNAP_WEB_REACH_MM
        xs = joints.position_mm[mine[near], 0]
        members = [joints.instances.index(i) for i in t.instances]
        bad.append(rows[np.isin(joints.parts[rows, 0], members)
                        & np.isin(np.round(joints.position_mm[rows, 0], 6), np.round(xs, 6))])
    if not bad or not len(np.concatenate(bad)):
        return np.zeros(0, np.int64)
    _, node = cKDTree(wing.lattice.nodes).query(joints.position_mm[np.concatenate(bad)])
    return np.unique(node).astype(np.int64)


def build_catalog(wing: WingGeometry) -> PartCatalog:
    """Decompose the wing, outline every instance and group identical ones into types.

    With ``joints.share_mirror_types`` a lower half that is its upper half turned over (a
    symmetric section) is cut from the upper half's type and placed flipped."""
    instances = decompose(wing)
    dropped = np.zeros(0, np.int64)
    catalog = None
    cache: dict = {}  # the outlines and flat parts a pass left unchanged are not cut again
    for _ in range(SNAP_PASSES + BLOCKED_ARM_PASSES):
        joints = build_joints(wing, instances, no_snap=dropped)
        try:
            catalog = _catalog(wing, joints, cache)
        except (CrampedCorner, SnapArmBlocked) as exc:  # again without that snap-fit
            if isinstance(exc, SnapArmBlocked):  # and the same arm on every other rib
                near = np.unique(np.concatenate([_snaps_at(wing, joints, p)
                                                 for p in exc.positions_mm]))
            else:  # one whose arm cramps a corner
                near = _snaps_near(wing, joints, exc.point)
            if not len(np.setdiff1d(near, dropped)):
                raise
            dropped = np.union1d(dropped, near)
            continue
        # again without the snap-fits whose arm leaves a web too thin
        cramped = np.setdiff1d(_snaps_beside_thin_webs(wing, catalog), dropped)
        if not len(cramped):
            return catalog
        dropped = np.union1d(dropped, cramped)
    return catalog if catalog is not None else _catalog(wing, build_joints(
        wing, instances, no_snap=dropped))


def _snaps_at(wing: WingGeometry, joints: JointSet, position_mm) -> np.ndarray:
    """Lattice nodes of the snap-fits at this chordwise place and height on any rib [mm]."""
    from fabgen.joints import JointKind

    rows = joints.of_kind(JointKind.SNAP_FIT)
    p = joints.position_mm[rows]
    same = rows[(np.abs(p[:, 0] - position_mm[0]) < 1e-6)
                & (np.abs(p[:, 2] - position_mm[2]) < 1e-6)]
    _, node = cKDTree(wing.lattice.nodes).query(joints.position_mm[same])
    return np.unique(np.atleast_1d(node)).astype(np.int64)


def _snaps_near(wing: WingGeometry, joints: JointSet, point) -> np.ndarray:
    """Lattice nodes of the snap-fits whose arm is within :data:`SNAP_WEB_REACH_MM` of a rib
    part's point (u, v) [mm] (either side up: the part may be a lower half's turned type)."""
    from fabgen.joints import JointKind

    rows = joints.of_kind(JointKind.SNAP_FIT)
    if len(rows) == 0:
        return np.zeros(0, np.int64)
    sz = joints.sizes
    x, latch, seat = joints.position_mm[rows, 0], joints.pad_z_mm[rows], joints.seat_z_mm[rows]
    floor = latch - joints.sign[rows] * (joints.arm_mm[rows, 0] + sz.snap_width)  # the link
    reach = sz.slot_width / 2 + sz.snap_width + joints.arm_mm[rows, 1]  # a J each side
    x_lo, x_hi = x - reach, x + reach
    u, v = point
    du = np.maximum(0.0, np.maximum(x_lo - u, u - x_hi))
    d = np.inf
    for z_a, z_b in ((seat, floor), (-seat, -floor)):  # from the seat down over the whole J
        dv = np.maximum(0.0, np.maximum(np.minimum(z_a, z_b) - v, v - np.maximum(z_a, z_b)))
        d = np.minimum(d, np.hypot(du, dv))
    near = rows[d <= SNAP_WEB_REACH_MM]
    if not len(near):
        return np.zeros(0, np.int64)
    _, node = cKDTree(wing.lattice.nodes).query(joints.position_mm[near])
    return np.unique(node).astype(np.int64)


def _catalog(wing: WingGeometry, joints: JointSet, cache: dict | None = None) -> PartCatalog:
    """The catalog of ``joints``' instances: outlined, grouped into types (``cache``: the
    outlines and flat parts of an earlier pass, by what they are cut from)."""
    from fabgen.review import ReviewRules
    from fabgen.spec import spec_to_dict

    cache = {} if cache is None else cache
    instances = joints.instances
    outlines, inputs = _outlines(wing, joints, cache.setdefault("outlines", {}))
    input_of = {id(inst): key for inst, key in zip(instances, inputs)}
    flats = cache.setdefault("flats", {})
    # the nominal part is reviewed: its shape must not depend on machine.kerf_offset_in_dxf;
    # the ribs and stringers (the spar sheet, a grid of struts and tie pads away from any
    # surface, took no repair on the 322 corpus cases, and is half the review's time)
    rules = ReviewRules.from_spec_dict(spec_to_dict(wing.spec)).waterjet
    radius = wing.spec.machine.min_inside_radius_mm
    share = wing.spec.joints.share_mirror_types
    once = _Once(cache.setdefault("once", {}))
    keys = [once(_shape_key, o) for o in outlines]
    uppers = {(inst.kind, key) for inst, key in zip(instances, keys) if inst.kind.is_upper}
    groups: dict[tuple[Kind, str], list[tuple[PartInstance, Outline, bool]]] = {}
    for inst, outline, key in zip(instances, outlines, keys):
        if share and inst.kind in _UPPER:
            turned = once(_turned_over, outline)
            group = (_UPPER[inst.kind], once(_shape_key, turned))
            if group in uppers:
                groups.setdefault(group, []).append((inst, turned, True))
                continue
        groups.setdefault((inst.kind, key), []).append((inst, outline, False))
    jt = wing.spec.joints
    groups = _merge_same_outlines(groups, same_outline_mm(wing.spec), share,
                                  jt.fit_overlap_mm3 / wing.spec.structure.sheet_thickness_mm, once)
    counters: dict[Kind, int] = {}
    made_of = []
    for (kind, _), members in groups.items():
        counters[kind] = counters.get(kind, 0) + 1
        part_id = f"{kind.value}{counters[kind]}"
        made_of.append((part_id, len(members), input_of[id(members[0][0])], members[0][2]))
    todo = {made: (kind, members) for made, ((kind, _), members) in zip(made_of, groups.items())
            if made not in flats}

    def cut(made: tuple) -> FlatPart:
        kind, members = todo[made]
        return _flat_part(made[0], members[0][1], radius, len(members), joints.sizes.slot_width,
                          rules=None if kind is Kind.SPAR_SHEET else rules)

    split_map(cut, todo, each=flats.setdefault)
    types = []
    strut_part = np.full(wing.lattice.n_struts, -1, dtype=np.int64)
    for made, ((kind, _), members) in zip(made_of, groups.items()):
        flat = flats[made]
        for inst, _, _ in members:
            strut_part[inst.struts] = len(types)
        lows = np.array([m[1].polygon.bounds[:2] for m in members], dtype=np.float64)
        offsets = np.round(lows - lows[0], 9)
        offsets.setflags(write=False)
        flipped = np.array([m[2] for m in members], dtype=bool)
        flipped.setflags(write=False)
        types.append(PartType(flat=flat, kind=kind, instances=tuple(m[0] for m in members),
                              offsets_mm=offsets, flipped=flipped))
    return PartCatalog(types=tuple(types), strut_part=strut_part, joints=joints)


def same_outline_mm(spec) -> float:
    """Two outlines this close everywhere are one part type [mm]: the cut tolerance, at most
    the fit check's seating tolerance (an instance cut from its neighbour's type still seats
    within it)."""
    return min(spec.machine.cut_tolerance_mm, spec.joints.fit_gap_mm)


def _at_origin(outline: Outline) -> tuple[Polygon, np.ndarray]:
    """The outline's material and round holes moved to put its lower-left corner at 0, 0."""
    x0, y0 = outline.polygon.bounds[:2]
    holes = np.asarray(outline.round_holes, dtype=np.float64).reshape(-1, 3) - [x0, y0, 0.0]
    return affinity.translate(outline.polygon, -x0, -y0), holes[np.lexsort(holes.T[::-1])]


def _same_outline(a: tuple[Polygon, np.ndarray], b: tuple[Polygon, np.ndarray],
                  within_mm: float, extra_mm2: float) -> bool:
    """Whether outline ``b`` (at its origin) can be cut from type ``a``: as many cut-outs and
    round holes, sizes, every boundary point (densified Hausdorff distance) and every hole
    within ``within_mm``, and ``a`` has no more than ``extra_mm2`` of material where ``b`` has
    none (what could clash where ``b`` sits: a shallower slot; a deeper one only leaves a gap
    within the seating tolerance)."""
    (pa, ha), (pb, hb) = a, b
    if len(pa.interiors) != len(pb.interiors) or ha.shape != hb.shape:
        return False
    if np.max(np.abs(np.subtract(pa.bounds, pb.bounds))) > within_mm:
        return False
    if len(ha) and np.max(np.abs(ha - hb)) > within_mm:
        return False
    if float(shapely.hausdorff_distance(pa.boundary, pb.boundary, densify=0.05)) > within_mm:
        return False
    return float(pa.difference(pb).area) <= extra_mm2


class _Once:
    """``fn(*objs)`` computed once per function and objects (by identity) over the catalog's
    snap-fit passes: the outlines a pass leaves unchanged are the same objects (the cache keeps
    them, and so their ids, alive)."""

    def __init__(self, memo: dict) -> None:
        self.memo = memo

    def __call__(self, fn, *objs, extra=()):
        key = (fn.__name__, *(id(o) for o in objs), *extra)
        hit = self.memo.get(key)
        if hit is None:
            hit = self.memo[key] = (objs, fn(*objs, *extra))
        return hit[1]


def _same_outline_of(a: Outline, b: Outline, within_mm: float, extra_mm2: float) -> bool:
    """:func:`_same_outline` of two outlines, each at its origin."""
    return _same_outline(_at_origin(a), _at_origin(b), within_mm, extra_mm2)


def _merge_same_outlines(groups: dict, within_mm: float, share: bool, extra_mm2: float,
                         once: _Once | None = None) -> dict:
    """Groups of instances whose outlines are the same part within ``within_mm`` folded into
    the first of them (same kind; a lower half into an upper type turned over when mirror
    types are shared): a technician cannot tell such types apart, so they are one type.
    ``once``: the catalog passes' memo (the same outlines compare the same way)."""
    if within_mm <= 0:
        return groups
    once = _Once({}) if once is None else once
    keys = list(groups)
    first = {k: groups[k][0][1] for k in keys}

    def same(a: Outline, b: Outline) -> bool:
        return once(_same_outline_of, a, b, extra=(within_mm, extra_mm2))

    out: dict = {}
    for key in keys:
        kind = key[0]
        members = groups[key]
        into = None
        for rep in out:
            if rep[0] is kind and same(first[rep], first[key]):
                into = rep
                break
        if into is None and share and kind in _UPPER and not members[0][2]:
            turned = once(_turned_over, members[0][1])
            for rep in out:
                if rep[0] is _UPPER[kind] and same(first[rep], turned):
                    into = rep
                    members = [(inst, once(_turned_over, o), not f) for inst, o, f in members]
                    break
        if into is None:
            out[key] = list(members)
        else:
            out[into].extend(members)
    return out


def flat_parts_reason(wing: WingGeometry) -> str | None:
    """Why the wing's lattice cannot be cut as flat parts, or None when it can.

    Flat parts need every strut in a cell mid-plane (a rib, stringer or spar sheet family), in
    any number of layers; Kelvin and octet cells and the transition struts between them have
    others.
    """
    if np.any(wing.lattice.strut_family == Family.NONE):
        kinds = [c for c in wing.lattice.cell_types if np.any(CELLS[c].families == Family.NONE)]
        return (f"{', '.join(kinds) or 'transition'} struts lie outside the cell mid-planes,"
                " which flat parts cannot hold")
    return None


def parts_catalog(wing: WingGeometry) -> tuple[PartCatalog | None, str]:
    """The wing's part catalog and "", or None and the reason no flat parts are made."""
    reason = flat_parts_reason(wing)
    if reason is not None:
        return None, f"not made: {reason}"
    return build_catalog(wing), ""
