"""The 3-D wing and its fit check: every cut part extruded and placed, tested against its joints.

Each part type's finished outline (fillets as arcs flattened to :data:`ARC_TOLERANCE_MM`, round
holes cut) is extruded once to the sheet thickness with manifold3d, centred on its plane, and
every instance is placed by its 4 x 4 placement (:meth:`fabgen.parts.catalog.PartType.placements`).
The torque tube and the tip cap plate are added as solids.

The fit check (:func:`fit_check`), on the placed solids:

* **clashes**: every pair of solids whose bounding boxes overlap is intersected; a volume above
  ``joints.fit_overlap_mm3`` is a clash, located at the intersection's centre and named by the
  nearest joint record;
* **touching**: the two parts of every joint record (crossing: rib and stringer half; foot:
  each half and the sheet; nose and tail tie, bearing: the two rib halves) are at most
  ``joints.fit_gap_mm`` apart (manifold3d's ``min_gap``);
* **seating**: at every slot crossing, the rib's and the stringer's material along the crossing
  line, within the mating plate's thickness, stand the seat's deliberate gap apart
  (``JointSizes.seat_gap``) within ``joints.fit_gap_mm`` (a deeper slot leaves more, a
  shallower one less or an overlap); their other contact is the slot walls, across half the
  slot's clearance each side (the touching check allows a crossing that);
* **snap-fits**: every barb reaches at least half its depth into the stringer's plane, its
  latch face just beyond the stringer tongue's end (within ``snap_gap`` + ``joints.fit_gap_mm``),
  for each stringer cell it retains;
* **connected**: the contact graph (parts as nodes, touching joint pairs as edges, and the
  shaft collar that joins the tip cap to the tube) is one piece.

A failure names both part instances and the location in the wing frame [mm]. The lattice nodes of
the crossings that do not seat (:attr:`FitReport.unseated_nodes`) go to the frame model, which
releases them (:func:`fabgen.analysis.frame.wing_frame`): there rib and stringer share no node.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import shapely
from manifold3d import CrossSection, Manifold
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from shapely.geometry import Polygon

from fabgen.errors import GeometryError
from fabgen.joints import JointKind, JointSet, seat_gaps_mm
from fabgen.parts.catalog import PartCatalog
from fabgen.tolerance import tol
from fabgen.wing import WingGeometry

#: chord error of the flattened fillet arcs in the solids [mm]
ARC_TOLERANCE_MM = 0.01
#: faces closer than this are in contact, not overlapping (slabs shrink by it for volumes) [mm]
CONTACT_MM = 1e-5
#: stations of the overlap-volume integral of two crossing plates [-]
STATIONS = 16
#: farthest gap measured for a joint whose parts do not touch [mm]
SEARCH_MM = 10.0
#: segments of the torque tube's circles [-]
TUBE_SEGMENTS = 64
#: a slot crossing lies on its lattice node within this [mm]
NODE_MATCH_MM = 1e-6


@dataclass(frozen=True, slots=True, kw_only=True)
class PlacedWing:
    """The wing's solids.

    names : (n,) instance names (``"RU@3"``; then ``"tube"`` and ``"tip_cap"`` where present)
    kinds : (n,) part kind names (``"rib_upper"``, ..., ``"torque_tube"``, ``"tip_cap"``)
    type_ids : (n,) part type ids ("" for the tube and cap)
    matrices : (n, 4, 4) float64 placements (identity for the tube and cap)
    solids : (n,) manifold3d solids in the wing frame [mm]
    n_parts : how many of the entries are cut part instances (they come first, in the order of
        the joint set's instances)
    """

    names: tuple[str, ...]
    kinds: tuple[str, ...]
    type_ids: tuple[str, ...]
    matrices: np.ndarray
    solids: tuple
    n_parts: int
    type_polygons: dict = field(default_factory=dict)  # part id -> finished outline (u, v) [mm]
    cap_part: object = None  # the tip cap's cut part (fabgen.parts.tip_cap), None without one

    def moved(self, name: str, offset_mm) -> "PlacedWing":
        """A copy with instance ``name`` translated by ``offset_mm`` (3,) [mm] (for checks)."""
        k = self.names.index(name)
        m = self.matrices.copy()
        m[k, :3, 3] += np.asarray(offset_mm, dtype=np.float64)
        solids = list(self.solids)
        solids[k] = solids[k].translate(tuple(float(v) for v in offset_mm))
        return PlacedWing(names=self.names, kinds=self.kinds, type_ids=self.type_ids, matrices=m,
                          solids=tuple(solids), n_parts=self.n_parts,
                          type_polygons=self.type_polygons, cap_part=self.cap_part)


@dataclass(frozen=True, slots=True, kw_only=True)
class Finding:
    """One fit-check failure: what, the two parts, where [mm], and the measured value."""

    what: str  # "clash", "not touching", "not seated", "snap-fit not engaged"
    parts: tuple[str, str]
    position_mm: tuple[float, float, float]
    value: float  # clash volume [mm^3] or gap [mm]

    def message(self) -> str:
        x, y, z = self.position_mm
        unit = "mm^3" if self.what == "clash" else "mm"
        return (f"{self.what}: {self.parts[0]} / {self.parts[1]} at ({x:.2f}, {y:.2f}, {z:.2f}) mm"
                f" ({self.value:.3g} {unit})")


@dataclass(frozen=True, slots=True, kw_only=True)
class FitReport:
    """The fit check's result and its tolerances.

    unseated_nodes : lattice node indices (ascending) of every slot crossing that does not seat
        (its roots farther apart or closer than the seat's gap by more than the tolerance, an
        overlap, a slot narrower than the mating sheet and its clearance), for the frame model
        to release
    seat_gap_mm : the gap the slot roots are cut apart (``JointSizes.seat_gap``) [mm]
    """

    findings: tuple[Finding, ...]
    pairs_tested: int
    joints_checked: int
    joint_pairs: int
    crossings: int
    crossings_seated: int
    components: int
    seconds: float
    overlap_tol_mm3: float
    gap_tol_mm: float
    seat_gap_mm: float
    solid_volume_mm3: float
    outline_volume_mm3: float
    unseated_nodes: tuple[int, ...] = ()
    snap_fits: int = 0
    snap_fits_engaged: int = 0
    #: the shortest flat latch face under a tongue (:func:`latch_faces`) [mm]; None: no snaps
    latch_face_min_mm: float | None = None

    @property
    def clashes(self) -> tuple[Finding, ...]:
        return tuple(f for f in self.findings if f.what == "clash")

    @property
    def ok(self) -> bool:
        return not self.findings and self.components == 1

    def summary(self) -> str:
        return (f"{len(self.clashes)} clashes in {self.pairs_tested} pairs (> {self.overlap_tol_mm3:g}"
                f" mm^3), {self.joints_checked} joints checked, {self.crossings_seated}/"
                f"{self.crossings} crossings seated (the slot roots {self.seat_gap_mm:.2f} mm"
                f" apart, as cut, +- {self.gap_tol_mm:g} mm),"
                f" {self.snap_fits_engaged}/{self.snap_fits} snap-fit latches engaged"
                + (f" (flat latch face under the tongue >= {self.latch_face_min_mm:.2f} mm),"
                   if self.latch_face_min_mm is not None else ",") +
                f" {self.components} connected piece(s), {self.seconds:.2f} s")

    def record(self) -> dict:
        return {"ok": self.ok, "clashes": len(self.clashes), "pairs_tested": self.pairs_tested,
                "joints_checked": self.joints_checked, "joint_pairs": self.joint_pairs,
                "crossings": self.crossings, "crossings_seated": self.crossings_seated,
                "connected_pieces": self.components,
                "overlap_tolerance_mm3": self.overlap_tol_mm3, "gap_tolerance_mm": self.gap_tol_mm,
                "seat_gap_mm": self.seat_gap_mm,
                "solid_volume_mm3": round(self.solid_volume_mm3, 3),
                "outline_volume_mm3": round(self.outline_volume_mm3, 3),
                "unseated_nodes": list(self.unseated_nodes),
                "snap_fits": self.snap_fits, "snap_fits_engaged": self.snap_fits_engaged,
                **({} if self.latch_face_min_mm is None
                   else {"latch_face_min_mm": round(self.latch_face_min_mm, 3)}),
                "findings": [f.message() for f in self.findings]}


# ------------------------------------------------------------------------------------ solids


def _rings(poly: Polygon) -> list[np.ndarray]:
    poly = shapely.orient_polygons(poly)  # exterior counter-clockwise, holes clockwise
    return [np.asarray(poly.exterior.coords)[:-1]] + [np.asarray(r.coords)[:-1]
                                                      for r in poly.interiors]


def extrude(poly: Polygon, thickness_mm: float) -> Manifold:
    """The plate of ``poly`` (u, v) [mm], ``thickness_mm`` thick, centred on w = 0."""
    return CrossSection(_rings(poly)).extrude(thickness_mm).translate((0.0, 0.0,
                                                                       -thickness_mm / 2))


def _tube_solids(wing: WingGeometry, y_end: float, cap_part) -> list[tuple[str, str, Manifold]]:
    """The torque tube (root to the tip cap's outer face) and the tip cap plate ``cap_part``,
    its inner face at ``y_end`` [mm]."""
    tube = wing.spec.torque_tube
    if not tube.enabled:
        return []
    t = wing.spec.structure.sheet_thickness_mm
    xt, zt = wing.grid.tube_axis_x_mm, wing.grid.tube_axis_z_mm
    r_o, r_i = tube.outer_diameter_mm / 2, tube.outer_diameter_mm / 2 - tube.wall_thickness_mm
    ring = CrossSection.circle(r_o, TUBE_SEGMENTS) - CrossSection.circle(r_i, TUBE_SEGMENTS)
    length = y_end + t
    # (u, v, w) -> (x, y, z) = (xt + u, w, zt - v): the tube's axis along +y (a rotation)
    solid_tube = ring.extrude(length).transform(np.array([[1.0, 0, 0, xt], [0, 0, 1.0, 0.0],
                                                          [0, -1.0, 0, zt]]))
    # the cut part (fabgen.parts.tip_cap) in (x, z) = (u, v), its thickness from y_end to
    # y_end + t: y = y_end + t - w
    cap = CrossSection(_rings(cap_part.cut_polygon(ARC_TOLERANCE_MM))).extrude(t)
    cap = cap.transform(np.array([[1.0, 0, 0, 0], [0, 0, -1.0, y_end + t], [0, 1.0, 0, 0]]))
    return [("tube", "torque_tube", solid_tube), ("tip_cap", "tip_cap", cap)]


def tip_cap_mass_g(placed: "PlacedWing", spec) -> float:
    """The tip cap plate's mass [g]: its solid's volume x the parts' density (0 without one)."""
    if "tip_cap" not in placed.names:
        return 0.0
    volume = placed.solids[placed.names.index("tip_cap")].volume()
    return volume * spec.material.density_kg_m3 * 1e-6


def place_wing(wing: WingGeometry, catalog: PartCatalog) -> PlacedWing:
    """Extrude each part type once and place every instance, plus the tube and tip cap."""
    t = wing.spec.structure.sheet_thickness_mm
    joints = catalog.joints
    order = {id(inst): k for k, inst in enumerate(joints.instances)}
    n = len(joints.instances)
    names, kinds, tids = [None] * n, [None] * n, [None] * n
    mats = np.zeros((n, 4, 4))
    solids: list = [None] * n
    polys = {}
    for ptype in catalog.types:
        poly = ptype.flat.cut_polygon(ARC_TOLERANCE_MM)
        polys[ptype.part_id] = poly
        base = extrude(poly, t)
        for inst, m in zip(ptype.instances, ptype.placements()):
            k = order[id(inst)]
            names[k], kinds[k], tids[k] = joints.names[k], inst.kind.name.lower(), ptype.part_id
            mats[k] = m
            solids[k] = base.transform(m[:3, :4])
    from fabgen.joints import JointKind
    from fabgen.parts.tip_cap import tip_cap_part
    from fabgen.tip_tabs import TipTabs

    cap = tip_cap_part(wing, joints) if wing.spec.torque_tube.enabled else None
    if len(joints.of_kind(JointKind.TIP_TAB)):  # on the sheet's end face, the tabs through it
        y_end = float(wing.lattice.nodes[:, 1].max()
                      + TipTabs.from_sizes(joints.sizes).pad_end)
    else:  # on the parts' tip ends
        y_end = max(s.bounding_box()[4] for s in solids)
    extra = _tube_solids(wing, y_end, cap)
    for name, kind, solid in extra:
        names.append(name)
        kinds.append(kind)
        tids.append("")
        solids.append(solid)
    mats = np.concatenate([mats, np.repeat(np.eye(4)[None], len(extra), axis=0)])
    return PlacedWing(names=tuple(names), kinds=tuple(kinds), type_ids=tuple(tids),
                      matrices=mats, solids=tuple(solids), n_parts=n, type_polygons=polys,
                      cap_part=cap)


# --------------------------------------------------------------------------------- fit check
#
# Every solid is a prism: a polygon in two wing axes extruded along the third (a plate: its
# outline through the sheet thickness; the tube: its annulus along the span). Two prisms along
# the same axis meet in (polygon overlap) x (extent overlap); two along different axes a, b meet
# where, at each station c of the third axis, A's section within B's slab and B's within A's
# both have material: volume = integral over c of len_A(c) len_B(c). That is exact for the
# extruded solids and needs only 2-D booleans, so the check is fast; manifold3d's booleans on
# the same solids agree (tests/test_model3d.py).


@dataclass(frozen=True, slots=True, kw_only=True)
class _Prisms:
    """polys : (n,) polygons in wing axes (axes[k, 0], axes[k, 1]); normal : (n,) the extrusion
    axis; extent : (n, 2) [mm] along it."""

    polys: np.ndarray
    axes: np.ndarray
    normal: np.ndarray
    extent: np.ndarray


def _prisms(wing: WingGeometry, placed: PlacedWing) -> _Prisms:
    """The placed solids as axis-aligned prisms (parts, tube, tip cap)."""
    t = wing.spec.structure.sheet_thickness_mm
    polys, axes, normal, extent = [], [], [], []
    for k in range(placed.n_parts):
        m = placed.matrices[k]
        n_ax = int(np.argmax(np.abs(m[:3, 2])))
        inplane = sorted({0, 1, 2} - {n_ax})
        # wing coordinate on in-plane axis a = m[a, 0] u + m[a, 1] v + m[a, 3]
        a0, a1 = inplane
        poly = shapely.affinity.affine_transform(
            placed.type_polygons[placed.type_ids[k]],
            [m[a0, 0], m[a0, 1], m[a1, 0], m[a1, 1], m[a0, 3], m[a1, 3]])
        polys.append(shapely.orient_polygons(poly))
        axes.append(inplane)
        normal.append(n_ax)
        extent.append((m[n_ax, 3] - t / 2, m[n_ax, 3] + t / 2))
    tube = wing.spec.torque_tube
    for name in placed.names[placed.n_parts:]:
        xt, zt = wing.grid.tube_axis_x_mm, wing.grid.tube_axis_z_mm
        bb = placed.solids[placed.names.index(name)].bounding_box()
        if name == "tube":
            r_o = tube.outer_diameter_mm / 2
            circle = shapely.Point(xt, zt).buffer(r_o, quad_segs=TUBE_SEGMENTS // 4)
            poly = circle.difference(shapely.Point(xt, zt).buffer(
                r_o - tube.wall_thickness_mm, quad_segs=TUBE_SEGMENTS // 4))
        else:  # the tip cap: its cut part's outline
            poly = placed.cap_part.cut_polygon(ARC_TOLERANCE_MM)
        polys.append(poly)
        axes.append([0, 2])
        normal.append(1)
        extent.append((bb[1], bb[4]))
    return _Prisms(polys=np.array(polys, dtype=object), axes=np.array(axes, dtype=np.int64),
                   normal=np.array(normal, dtype=np.int64),
                   extent=np.array(extent, dtype=np.float64))


def _boxes(pr: _Prisms) -> np.ndarray:
    """(n, 6) axis-aligned bounding boxes [mm] (min xyz, max xyz)."""
    n = len(pr.polys)
    b = shapely.bounds(pr.polys)
    out = np.zeros((n, 6))
    rows = np.arange(n)
    out[rows, pr.axes[:, 0]], out[rows, pr.axes[:, 1]] = b[:, 0], b[:, 1]
    out[rows, pr.axes[:, 0] + 3], out[rows, pr.axes[:, 1] + 3] = b[:, 2], b[:, 3]
    out[rows, pr.normal], out[rows, pr.normal + 3] = pr.extent[:, 0], pr.extent[:, 1]
    return out


def _candidate_pairs(boxes: np.ndarray, pad: float) -> np.ndarray:
    """(p, 2) index pairs i < j whose boxes, grown by ``pad`` [mm], overlap."""
    lo, hi = boxes[:, :3] - pad, boxes[:, 3:] + pad
    over = np.all((lo[:, None, :] < hi[None, :, :]) & (lo[None, :, :] < hi[:, None, :]), axis=2)
    i, j = np.nonzero(np.triu(over, 1))
    return np.column_stack([i, j])


def _intervals(geoms: np.ndarray, coord: np.ndarray, solid: bool) -> list[np.ndarray]:
    """For each geometry, the (k, 2) merged intervals of its projection on its coordinate
    ``coord`` (0: first polygon axis, 1: second); ``solid``: pieces with area only."""
    parts, index = shapely.get_parts(geoms, return_index=True)
    if solid:
        keep = shapely.area(parts) > 1e-9
        parts, index = parts[keep], index[keep]
    b = shapely.bounds(parts)
    lo = np.where(coord[index] == 0, b[:, 0], b[:, 1])
    hi = np.where(coord[index] == 0, b[:, 2], b[:, 3])
    out = []
    for k in range(len(geoms)):
        sel = index == k
        iv = np.column_stack([lo[sel], hi[sel]])
        iv = iv[~np.isnan(iv).any(axis=1)]
        iv = iv[np.argsort(iv[:, 0])]
        merged = []
        for a, c in iv:
            if merged and a <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], c)
            else:
                merged.append([a, c])
        out.append(np.array(merged).reshape(-1, 2))
    return out


def _clip(geoms: np.ndarray, x0, y0, x1, y1) -> np.ndarray:
    """Each geometry clipped to its rectangle (GEOS rectangle clipping, linear time), in one
    call: shapely's ``clip_by_rect`` takes one rectangle, its ufunc (``shapely.lib``) one per
    geometry (the same GEOS call on each)."""
    out = shapely.lib.clip_by_rect(np.asarray(geoms, dtype=object), *(
        np.asarray(v, dtype=np.float64) for v in (x0, y0, x1, y1)))
    return np.asarray(out, dtype=object).reshape(-1)


def _interval_gap(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    """(overlap length, gap, overlap midpoint) of two merged interval sets (gap: the shortest
    distance between them, 0 where they overlap or touch; inf where one is empty)."""
    if len(a) == 0 or len(b) == 0:
        return 0.0, np.inf, np.nan
    lo = np.maximum(a[:, None, 0], b[None, :, 0])
    hi = np.minimum(a[:, None, 1], b[None, :, 1])
    over = np.clip(hi - lo, 0.0, None)
    gap = np.clip(lo - hi, 0.0, None).min()
    mid = float(np.mean((lo + hi)[over > 0]) / 2) if over.max() > 0 else np.nan
    return float(over.sum()), float(gap), mid


def _pair_geometry(pr: _Prisms, pairs: np.ndarray, grow: float):
    """For each pair: overlap volume [mm^3] (grow = 0) or gap [mm], and a location [mm]."""
    i, j = pairs[:, 0], pairs[:, 1]
    same = pr.normal[i] == pr.normal[j]
    vol = np.zeros(len(pairs))
    gap = np.full(len(pairs), np.inf)
    where = np.full((len(pairs), 3), np.nan)
    # prisms along the same axis: polygon overlap x extent overlap
    s = np.flatnonzero(same)
    if len(s):
        pa, pb = pr.polys[i[s]], pr.polys[j[s]]
        ea, eb = pr.extent[i[s]], pr.extent[j[s]]
        e_over = np.minimum(ea[:, 1], eb[:, 1]) - np.maximum(ea[:, 0], eb[:, 0])
        inter = shapely.intersection(pa, pb)
        vol[s] = shapely.area(inter) * np.clip(e_over, 0, None)
        gap[s] = np.maximum(shapely.distance(pa, pb), np.clip(-e_over, 0, None))
        c = shapely.centroid(inter)
        xy = shapely.get_coordinates(c, include_z=False) if len(c) else np.zeros((0, 2))
        ok = ~shapely.is_empty(c)
        rows = s[ok]
        where[rows, pr.axes[i[rows], 0]] = xy[:, 0] if len(xy) == ok.sum() else np.nan
        where[rows, pr.axes[i[rows], 1]] = xy[:, 1] if len(xy) == ok.sum() else np.nan
        where[rows, pr.normal[i[rows]]] = (np.maximum(ea[ok, 0], eb[ok, 0])
                                           + np.minimum(ea[ok, 1], eb[ok, 1])) / 2
    # perpendicular prisms: sections within each other's slab, projected on the common axis
    d = np.flatnonzero(~same)
    if len(d):
        na, nb = pr.normal[i[d]], pr.normal[j[d]]
        common = 3 - na - nb
        strips, coords = [], []
        boxes = _boxes(pr)
        c_lo = np.maximum(boxes[i[d], common], boxes[j[d], common]) - grow - 1.0
        c_hi = np.minimum(boxes[i[d], common + 3], boxes[j[d], common + 3]) + grow + 1.0
        for side, other in ((i[d], j[d]), (j[d], i[d])):
            ax = pr.axes[side]
            slab = pr.extent[other] + np.array([-grow, grow])
            first = ax[:, 0] == common  # the common axis is the polygon's first coordinate
            lo0 = np.where(first, c_lo, slab[:, 0])
            hi0 = np.where(first, c_hi, slab[:, 1])
            lo1 = np.where(first, slab[:, 0], c_lo)
            hi1 = np.where(first, slab[:, 1], c_hi)
            strips.append(_clip(pr.polys[side], lo0, lo1, hi0, hi1))
            coords.append(np.where(first, 0, 1))  # the polygon coordinate of the common axis
        ia = _intervals(strips[0], coords[0], solid=grow <= 0)
        ib = _intervals(strips[1], coords[1], solid=grow <= 0)
        hits = []  # (q, lo, hi): each sub-interval of the common axis where both have material
        for q, row in enumerate(d):
            over, g, mid = _interval_gap(ia[q], ib[q])
            gap[row] = g
            if over > 1e-6 and grow <= 0:
                lo = np.maximum(ia[q][:, None, 0], ib[q][None, :, 0]).ravel()
                hi = np.minimum(ia[q][:, None, 1], ib[q][None, :, 1]).ravel()
                hits += [(q, a, b) for a, b in zip(lo, hi) if b - a > 1e-9]
            p = np.full(3, np.nan)
            p[na[q]] = pr.extent[i[row]].mean()
            p[nb[q]] = pr.extent[j[row]].mean()
            p[common[q]] = mid
            where[row] = p
        if hits:
            # volume = integral of len_A(c) len_B(c) over each overlap: midpoint rule on
            # STATIONS stations a sub-interval, len from the area of a thin slice (one
            # vectorised call); stations over the overlaps only, so a thin one is never missed
            q = np.array([h[0] for h in hits])
            lo_c = np.array([h[1] for h in hits])
            hi_c = np.array([h[2] for h in hits])
            cs = lo_c[:, None] + (np.arange(STATIONS) + 0.5) * ((hi_c - lo_c) / STATIONS)[:, None]
            eps = 1e-4
            lens = []
            for strip, cc in ((strips[0], coords[0]), (strips[1], coords[1])):
                first = np.repeat(cc[q] == 0, STATIONS)
                c = cs.ravel()
                x0 = np.where(first, c - eps, -1e6)
                x1 = np.where(first, c + eps, 1e6)
                y0 = np.where(first, -1e6, c - eps)
                y1 = np.where(first, 1e6, c + eps)
                geoms = np.repeat(strip[q], STATIONS)
                sl = shapely.intersection(geoms, shapely.box(x0, y0, x1, y1))
                lens.append(shapely.area(sl).reshape(-1, STATIONS) / (2 * eps))
            np.add.at(vol, d[q], np.sum(lens[0] * lens[1], axis=1) * (hi_c - lo_c) / STATIONS)
    return vol, gap, where


def _joint_pairs(joints: JointSet) -> tuple[np.ndarray, np.ndarray]:
    """(q, 2) instance pairs that joint records say touch, and (q,) the first row of each."""
    rows, pairs = [], []
    for kind, cols in ((JointKind.SLOT_CROSSING, ((0, 1),)),
                       (JointKind.FOOT_ON_SHEET, ((0, 1), (1, 2))),
                       (JointKind.ZIP_TIE, ((0, 1),)), (JointKind.BEARING, ((0, 1),))):
        r = joints.of_kind(kind)
        for a, b in cols:
            p = joints.parts[r][:, [a, b]]
            ok = (p >= 0).all(axis=1)
            pairs.append(np.sort(p[ok], axis=1))
            rows.append(r[ok])
    pairs = np.concatenate(pairs) if pairs else np.zeros((0, 2), np.int64)
    rows = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    uniq, first = np.unique(pairs, axis=0, return_index=True)
    return uniq, rows[first]


def _valid_polygons(placed: PlacedWing, parts: np.ndarray) -> np.ndarray:
    """(k,) object array: each part instance's type outline made valid (``shapely.make_valid``),
    once per type."""
    ids = [placed.type_ids[i] for i in parts]
    valid = {t: shapely.make_valid(placed.type_polygons[t]) for t in dict.fromkeys(ids)}
    return np.array([valid[t] for t in ids], dtype=object)


def _seat_gaps(placed: PlacedWing, joints: JointSet, thickness_mm: float,
               pad_mm: float) -> np.ndarray:
    """(c,) vertical gap [mm] at every slot crossing between the rib's and the stringer's
    material along the crossing line, within the mating plate's thickness (< 0: overlap)."""
    rows = joints.of_kind(JointKind.SLOT_CROSSING)
    if len(rows) == 0:
        return np.zeros(0)
    p = joints.position_mm[rows]
    lo_z = np.minimum(joints.pad_z_mm[rows], joints.surface_z_mm[rows]) - pad_mm
    hi_z = np.maximum(joints.pad_z_mm[rows], joints.surface_z_mm[rows]) + pad_mm
    out = []
    for col in (0, 1):
        k = joints.parts[rows, col]
        inv = np.linalg.inv(placed.matrices[k])  # (c, 4, 4) wing -> type coordinates
        hom = np.column_stack([p, np.ones(len(p))])
        uv = np.einsum("cij,cj->ci", inv, hom)[:, :2]
        # both planes are vertical: v runs along +z or, turned over, -z; the strip spans the
        # mate's thickness
        s = placed.matrices[k, 2, 1][:, None]  # dz / dv = +-1
        v_ends = uv[:, [1]] + s * (np.column_stack([lo_z, hi_z]) - p[:, [2]])
        half = 0.45 * thickness_mm
        strips = shapely.box(uv[:, 0] - half, v_ends.min(axis=1), uv[:, 0] + half,
                             v_ends.max(axis=1))
        polys = _valid_polygons(placed, k)  # an outline touching itself is measured, not a crash
        # the piece of material in the strip nearest the seat: the part's own side of the
        # crossing, not a snap-fit barb reaching into the strip below the pad's end
        pieces, owner = shapely.get_parts(shapely.intersection(polys, strips),
                                          return_index=True)
        v_seat = uv[:, 1] + s[:, 0] * (joints.seat_z_mm[rows] - p[:, 2])
        d = shapely.distance(pieces, shapely.points(uv[owner, 0], v_seat[owner]))
        nearest = np.lexsort((d, owner))
        first = nearest[np.r_[True, owner[nearest][1:] != owner[nearest][:-1]]]
        b = np.full((len(rows), 4), np.nan)  # NaN where empty
        b[owner[first]] = shapely.bounds(pieces[first])
        z = p[:, [2]] + s * (b[:, [1, 3]] - uv[:, [1]])  # back to wing z
        out.append(np.sort(z, axis=1))
    rib, stringer = out
    upper = joints.sign[rows] > 0
    gap = np.where(upper, rib[:, 0] - stringer[:, 1], stringer[:, 0] - rib[:, 1])
    return np.where(np.isnan(gap), np.inf, gap)


def slot_widths(placed: PlacedWing, joints: JointSet, rows: np.ndarray) -> np.ndarray:
    """(c, 2) narrowest width [mm] of the rib's and the stringer's slot at each slot-crossing
    row, as cut (the placed parts' outlines): the void about the crossing's centre line, across
    the part at a quarter, half and three quarters of the slot's depth (from its root: the seat
    on the rib, towards the pad's end, the seat's cut gap beyond it on the stringer, towards
    the surface). What the review measures on the
    written files: a crossing whose slot is narrower than the mating sheet and its clearance
    does not seat, whatever the seat gap says."""
    out = np.full((len(rows), 2), np.inf)
    if len(rows) == 0:
        return out
    p = joints.position_mm[rows]
    reach = 3.0 * joints.sizes.slot_width
    gaps = seat_gaps_mm(joints, rows)
    for col, far in ((0, joints.pad_z_mm[rows]), (1, joints.surface_z_mm[rows])):
        k = joints.parts[rows, col]
        seat = joints.seat_z_mm[rows]
        if col == 1:  # the stringer's root, the seat's gap beyond the rib's
            seat = seat - np.sign(far - seat) * gaps
        inv = np.linalg.inv(placed.matrices[k])  # wing -> type coordinates
        polys = _valid_polygons(placed, k)  # an outline touching itself is measured, not a crash
        for f in (0.25, 0.5, 0.75):
            z = seat + f * (far - seat)
            hom = np.column_stack([p[:, 0], p[:, 1], z, np.ones(len(p))])
            uv = np.einsum("cij,cj->ci", inv, hom)[:, :2]
            u0, v0 = uv[:, 0], uv[:, 1]
            lines = shapely.linestrings(np.stack([np.column_stack([u0 - reach, v0]),
                                                  np.column_stack([u0 + reach, v0])], axis=1))
            void = shapely.difference(lines, polys)
            pieces, owner = shapely.get_parts(void, return_index=True)
            b = shapely.bounds(pieces).reshape(-1, 4)
            holds = (b[:, 0] <= u0[owner] + 1e-6) & (b[:, 2] >= u0[owner] - 1e-6)
            width = np.zeros(len(rows))  # no void about the centre line: no slot
            width[owner[holds]] = (b[holds, 2] - b[holds, 0])
            out[:, col] = np.minimum(out[:, col], width)
    return out


def _material_z(placed: PlacedWing, parts: np.ndarray, at: np.ndarray, half_u: np.ndarray,
                z_lo: np.ndarray, z_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The material of part instances ``parts`` (k,) in a strip of their own plane: centred on
    the point ``at`` (k, 3) [mm] in the wing frame, ``half_u`` (k,) either side of it along the
    part, between wing heights z_lo and z_hi (k,). Returns ((k, 2) its lowest and highest z,
    NaN where there is none, (k,) its width along the part [mm])."""
    inv = np.linalg.inv(placed.matrices[parts])  # wing -> type coordinates
    uv = np.einsum("kij,kj->ki", inv, np.column_stack([at, np.ones(len(at))]))[:, :2]
    s = placed.matrices[parts, 2, 1]  # dz / dv = +-1 (turned over)
    v0, v1 = uv[:, 1] + s * (z_lo - at[:, 2]), uv[:, 1] + s * (z_hi - at[:, 2])
    rect = np.column_stack([uv[:, 0] - half_u, np.minimum(v0, v1), uv[:, 0] + half_u,
                            np.maximum(v0, v1)])
    # each outline clipped to its strip (the strip's box: a clip, not a general overlay)
    ids = np.asarray(placed.type_ids)[parts]
    polys = np.empty(len(ids), dtype=object)
    for t in dict.fromkeys(ids.tolist()):  # a few types: each one's outline where it is placed
        polys[ids == t] = placed.type_polygons[t]
    b = shapely.bounds(_clip(polys, *rect.T)).reshape(-1, 4)  # NaN where empty
    z = at[:, [2]] + s[:, None] * (b[:, [1, 3]] - uv[:, [1]])
    return np.sort(z, axis=1), b[:, 2] - b[:, 0]


def snap_engagement(placed: PlacedWing, joints: JointSet,
                    thickness_mm: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every snap-fit's barb against each stringer cell it retains, on the placed parts: the
    tongue's end (the cell's material along the crossing line nearest the mid-plane) and the
    rib's material inside the stringer's plane just beyond it (the barbs, one from each side).
    Returns (q,) rows, (q,) the shorter barb's reach into the stringer's plane [mm] (NaN: one
    side has none) and (q,) the gap from the tongue's end to the barbs' latch face [mm] (NaN:
    no barb there)."""
    rows = joints.of_kind(JointKind.SNAP_FIT)
    sz = joints.sizes
    rr = np.repeat(rows, 2)
    cell = joints.parts[rows, 1:3].ravel()
    rr, cell = rr[cell >= 0], cell[cell >= 0]
    if len(rr) == 0:
        return rr, np.zeros(0), np.zeros(0)
    p = joints.position_mm[rr]
    sign = joints.sign[rr].astype(np.float64)
    seat, latch = joints.seat_z_mm[rr], joints.pad_z_mm[rr]
    reach = 3.0 * (sz.snap_flat + sz.snap_ramp + sz.snap_gap)
    lo, hi = np.minimum(seat, latch - sign * reach), np.maximum(seat, latch - sign * reach)
    z_cell, _ = _material_z(placed, cell, p, np.full(len(rr), 0.45 * thickness_mm), lo, hi)
    end = np.where(sign > 0, z_cell[:, 0], z_cell[:, 1])  # the tongue's end
    beyond = end - sign * reach
    ribs, z0, z1 = joints.parts[rr, 0], np.minimum(end, beyond), np.maximum(end, beyond)
    z_rib, _ = _material_z(placed, ribs, p, np.full(len(rr), thickness_mm / 2 - 1e-6), z0, z1)
    top = np.where(sign > 0, z_rib[:, 1], z_rib[:, 0])
    # a barb each side of the plane: the reach is the shorter one's (NaN: one is missing)
    quarter = np.full(len(rr), thickness_mm / 4 - 1e-6)
    widths = [_material_z(placed, ribs, p + [side * thickness_mm / 4, 0.0, 0.0], quarter, z0,
                          z1)[1] for side in (-1.0, 1.0)]
    return rr, np.minimum(*widths), sign * (end - top)


#: a latch face is flat where the barb's top is within this of its highest point [mm]
FACE_FLAT_MM = 0.005
#: columns the stringer's thickness is cut into to measure the latch face [-]
FACE_COLUMNS = 61


def latch_faces(placed: PlacedWing, joints: JointSet, thickness_mm: float) -> np.ndarray:
    """(q,) for each of :func:`snap_engagement`'s rows, the length [mm] across the stringer's
    plane over which the barb's top is flat at the latch (within :data:`FACE_FLAT_MM` of its
    highest point) under the tongue's end: the square face that holds, not a slope that would
    cam the arm open. Measured on the placed parts in :data:`FACE_COLUMNS` columns."""
    rows = joints.of_kind(JointKind.SNAP_FIT)
    sz = joints.sizes
    rr = np.repeat(rows, 2)
    cell = joints.parts[rows, 1:3].ravel()
    rr, cell = rr[cell >= 0], cell[cell >= 0]
    q, n = len(rr), FACE_COLUMNS
    if q == 0:
        return np.zeros(0)
    p = joints.position_mm[rr]
    sign = joints.sign[rr].astype(np.float64)
    seat, latch = joints.seat_z_mm[rr], joints.pad_z_mm[rr]
    reach = 3.0 * (sz.snap_flat + sz.snap_ramp + sz.snap_gap)
    lo, hi = np.minimum(seat, latch - sign * reach), np.maximum(seat, latch - sign * reach)
    z_cell, _ = _material_z(placed, cell, p, np.full(q, 0.45 * thickness_mm), lo, hi)
    end = np.where(sign > 0, z_cell[:, 0], z_cell[:, 1])  # the tongue's end
    beyond = end - sign * reach
    du = thickness_mm / n
    at = np.repeat(p, n, axis=0)
    at[:, 0] += np.tile((np.arange(n) + 0.5) * du - thickness_mm / 2, q)  # along the rib
    z, _ = _material_z(placed, np.repeat(joints.parts[rr, 0], n), at, np.full(q * n, du / 2),
                       np.repeat(np.minimum(end, beyond), n), np.repeat(np.maximum(end, beyond), n))
    s = np.repeat(sign, n)
    top = (np.where(s > 0, z[:, 1], z[:, 0]) * s).reshape(q, n)  # highest, either half
    have = np.isfinite(top)
    best = np.where(have, top, -np.inf).max(axis=1)
    flat = have & (np.abs(top - best[:, None]) <= FACE_FLAT_MM)
    return flat.sum(axis=1) * du


def crossing_nodes(wing: WingGeometry, joints: JointSet, rows: np.ndarray) -> np.ndarray:
    """(k,) int64 lattice node index of each slot-crossing row: the lattice node at the joint's
    position (the joint build puts a crossing on its node, so the match is exact to round-off)."""
    if len(rows) == 0:
        return np.zeros(0, np.int64)
    dist, node = cKDTree(wing.lattice.nodes).query(joints.position_mm[rows])
    if np.any(dist > NODE_MATCH_MM):
        bad = int(rows[np.argmax(dist)])
        raise GeometryError(f"slot crossing {joints.names[joints.parts[bad, 0]]} /"
                            f" {joints.names[joints.parts[bad, 1]]} at"
                            f" {tuple(round(float(c), 3) for c in joints.position_mm[bad])} mm"
                            f" is {float(dist.max()):.3g} mm from the nearest lattice node")
    return node.astype(np.int64)


def _nearest_joint(joints: JointSet, a: int, b: int, point: np.ndarray) -> np.ndarray:
    """The position [mm] of the joint record of parts a and b nearest ``point`` (or point)."""
    both = np.any(joints.parts == a, axis=1) & np.any(joints.parts == b, axis=1)
    if not both.any() or np.isnan(point).any():
        return joints.position_mm[both][0] if both.any() else point
    cand = joints.position_mm[both]
    return cand[np.argmin(np.linalg.norm(cand - point, axis=1))]


def seated_crossings(wing: WingGeometry, catalog: PartCatalog, placed: PlacedWing) -> tuple:
    """The slot crossings as the placed parts make them: (their joint rows (c,), seat gaps (c,)
    and slot widths (c, 2) [mm], whether each slot is wide enough (c,) and whether each
    crossing seats (c,): its seat gap within the fit tolerance of the designed one, its slots
    wide enough)."""
    joints = catalog.joints
    t = wing.spec.structure.sheet_thickness_mm
    seat = _seat_gaps(placed, joints, t, wing.spec.structure.strut_width_mm)
    rows = joints.of_kind(JointKind.SLOT_CROSSING)
    widths = slot_widths(placed, joints, rows)
    need = joints.sizes.slot_width - tol.check_slack_mm  # the review's slot rule
    wide = (widths >= need).all(axis=1)
    seated = (np.abs(seat - seat_gaps_mm(joints, rows)) <= wing.spec.joints.fit_gap_mm) & wide
    return rows, seat, widths, wide, seated


def unseated_nodes(wing: WingGeometry, catalog: PartCatalog, placed: PlacedWing) -> np.ndarray:
    """The lattice nodes of the crossings that do not seat (:attr:`FitReport.unseated_nodes`,
    without the rest of the fit check)."""
    rows, _, _, _, seated = seated_crossings(wing, catalog, placed)
    return np.unique(crossing_nodes(wing, catalog.joints, rows[~seated])).astype(np.int64)


def fit_check(wing: WingGeometry, catalog: PartCatalog,
              placed: PlacedWing | None = None) -> FitReport:
    """Clashes, touching joints, seated crossings and connectivity of the placed wing."""
    t0 = time.perf_counter()
    if placed is None:
        placed = place_wing(wing, catalog)
    joints = catalog.joints
    jt = wing.spec.joints
    t = wing.spec.structure.sheet_thickness_mm
    gap_tol, vol_tol = jt.fit_gap_mm, jt.fit_overlap_mm3
    names = placed.names
    findings: list[Finding] = []
    pr = _prisms(wing, placed)
    pairs = _candidate_pairs(_boxes(pr), gap_tol)
    vol, _, where = _pair_geometry(pr, pairs, -CONTACT_MM)
    for (i, j), v, w in zip(pairs[vol > vol_tol], vol[vol > vol_tol], where[vol > vol_tol]):
        at = _nearest_joint(joints, i, j, w) if max(i, j) < placed.n_parts else w
        findings.append(Finding(what="clash", parts=(names[i], names[j]),
                                position_mm=tuple(float(c) for c in at), value=float(v)))
    jpairs, jrows = _joint_pairs(joints)
    # a crossing's halves meet only across the slot's play each side (the seat is cut open)
    sz = joints.sizes
    play = np.where(joints.kind[jrows] == list(JointKind).index(JointKind.SLOT_CROSSING),
                    sz.clearance / 2, 0.0)
    _, gaps, _ = _pair_geometry(pr, jpairs, gap_tol + play.max(initial=0.0))
    touching = gaps <= gap_tol + play
    # the prism test measures along one axis; the few pairs it fails get manifold3d's true gap
    for q in np.flatnonzero(~touching):
        a, b = jpairs[q]
        gaps[q] = placed.solids[a].min_gap(placed.solids[b], SEARCH_MM)
        touching[q] = gaps[q] <= gap_tol + play[q]
    for (a, b), g, r in zip(jpairs[~touching], gaps[~touching], jrows[~touching]):
        findings.append(Finding(what="not touching", parts=(names[a], names[b]),
                                position_mm=tuple(float(c) for c in joints.position_mm[r]),
                                value=float(g)))
    rows, seat, widths, wide, seated = seated_crossings(wing, catalog, placed)
    unseated = np.unique(crossing_nodes(wing, joints, rows[~seated]))
    for r, g, ok, w in zip(rows[~seated], seat[~seated], wide[~seated], widths[~seated]):
        a, b = joints.parts[r, :2]
        where = tuple(float(c) for c in joints.position_mm[r])
        if not ok:
            findings.append(Finding(what="slot too narrow", parts=(names[a], names[b]),
                                    position_mm=where, value=float(w.min())))
        elif g > 0:  # an overlap is a clash: the clash check reports it
            findings.append(Finding(what="not seated", parts=(names[a], names[b]),
                                    position_mm=where, value=float(g)))
    # snap-fits: each barb reaches into the stringer's plane under the tongue's end
    snap_rows, reach, latch_gap = snap_engagement(placed, joints, t)
    faces = latch_faces(placed, joints, t)
    d = joints.sizes.snap_barb
    engaged = (reach >= 0.5 * d) & (faces >= 0.5 * d) & (latch_gap >= -gap_tol) \
        & (latch_gap <= joints.sizes.snap_gap + gap_tol)
    for r, g in zip(snap_rows[~engaged], latch_gap[~engaged]):
        a, b = joints.parts[r, :2]
        findings.append(Finding(what="snap-fit not engaged", parts=(names[a], names[b]),
                                position_mm=tuple(float(c) for c in joints.position_mm[r]),
                                value=float(g) if np.isfinite(g) else float("inf")))
    # contact graph: touching joint pairs, and the tube and cap touching what they meet
    extra = pairs[(pairs >= placed.n_parts).any(axis=1)]
    _, extra_gap, _ = _pair_geometry(pr, extra, gap_tol)
    e = np.concatenate([jpairs[touching], extra[extra_gap <= gap_tol]])
    if "tube" in names and "tip_cap" in names:  # the shaft collar bolted to the cap grips it
        e = np.concatenate([e, [[names.index("tube"), names.index("tip_cap")]]])
    n = len(names)
    graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    n_comp, _ = connected_components(graph, directed=False)
    solid_vol = float(sum(s.volume() for s in placed.solids[:placed.n_parts]))
    outline_vol = float(sum(p.flat.area_mm2 * p.flat.quantity for p in catalog.types) * t)
    checked = [list(JointKind).index(k) for k in (JointKind.SLOT_CROSSING,
                                                  JointKind.FOOT_ON_SHEET, JointKind.ZIP_TIE,
                                                  JointKind.BEARING)]
    return FitReport(findings=tuple(findings), pairs_tested=len(pairs),
                     joints_checked=int(np.isin(joints.kind, checked).sum()),
                     joint_pairs=len(jpairs), crossings=len(rows),
                     crossings_seated=int(seated.sum()), components=int(n_comp),
                     seconds=time.perf_counter() - t0, overlap_tol_mm3=vol_tol,
                     gap_tol_mm=gap_tol, seat_gap_mm=sz.seat_gap, solid_volume_mm3=solid_vol,
                     outline_volume_mm3=outline_vol,
                     unseated_nodes=tuple(int(v) for v in unseated),
                     snap_fits=len(snap_rows), snap_fits_engaged=int(engaged.sum()),
                     latch_face_min_mm=float(faces.min()) if len(faces) else None)


def manifold_clash_volumes(placed: PlacedWing, pairs: np.ndarray) -> np.ndarray:
    """(p,) intersection volumes [mm^3] of solid pairs by manifold3d booleans (a slow
    cross-check of the prism formula)."""
    return np.array([(placed.solids[i] ^ placed.solids[j]).volume() for i, j in pairs])
