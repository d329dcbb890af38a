"""Nesting flat parts onto sheets, behind one small interface.

:func:`nest_parts` places every instance (``part.quantity`` of each :class:`FlatPart`) on as
few rectangular sheets as it can and returns one :class:`SheetLayout` per sheet. Backends:

* ``"spyrrow"``: irregular strip packing (sparrow/jagua-rs). The strip height is the usable sheet
  height; instances are split across sheets first-fit-decreasing by area and each sheet is
  re-solved until its strip fits the usable sheet width (FABRICATION.md §3). spyrrow has no
  holes, so parts are never nested inside another part's cut-outs.
* ``"rectpack"``: bounding boxes (MaxRects), pure Python, fast and robust; wastes concavities.
* ``"auto"``: rectpack when its layout already uses the fewest sheets possible
  (:func:`sheet_bound`: the area, and the sections of the parts that must cross a middle line of
  the sheet; no nester can use fewer, so sheets and utilisation are as good as spyrrow's)
  or the job has more than :data:`AUTO_SPYRROW_MAX_INSTANCES` instances, else spyrrow,
  falling back to rectpack (with a warning) if spyrrow fails. spyrrow preprocesses
  every part type for half a second per solve, so this saves most of the nesting time on the
  usual one- or two-sheet jobs. spyrrow skips a solve only where no layout can fit
  (:func:`_strip_lower_bound`: the areas, and the cross-sections, not the boxes, of the parts
  that must cross a middle line of the sheet: interlocking parts share rows their boxes cannot).

Determinism: the result never depends on wall-clock time or machine speed. rectpack is exact
integer arithmetic; spyrrow runs with one worker, a fixed ``seed`` and the work bounded by
``max_evaluations`` (sparrow's early termination counts failed attempts, not seconds). Its time
limit is set to :data:`SPYRROW_TIME_LIMIT_S`, far beyond any solve here, and a solve that still
comes near it raises :class:`~fabgen.errors.GeometryError` instead of returning a layout that a
faster machine would have improved.

Every layout is re-validated with shapely (:func:`validate_layout`): each footprint inside the sheet
minus its margin, and every pair of parts at least ``spacing_mm`` apart.

Rotations: ``rotations_deg`` for every part, ``part_rotations_deg`` per part id where a part may
turn less (a part whose laminate direction is fixed: 0 and 180 deg, a half turn keeps it), in every
backend.

Placement convention: the placed part is the part-local geometry rotated by ``rotation_deg``
(counter-clockwise, about the part-local origin) and then translated by ``(dx_mm, dy_mm)``; the
sheet spans ``[0, width_mm] × [0, height_mm]``.
"""

from __future__ import annotations

import math
import warnings
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Polygon, box

from fabgen.errors import GeometryError, SpecError
from fabgen.parts.flat import FlatPart

#: a cross-section (:func:`_min_chord`) is taken this much short, for rounding [mm]
CHORD_TOL_MM = 1e-6
#: slack allowed on containment and gap checks [mm]
VALIDATION_TOL_MM = 1e-3
#: extra separation asked of the irregular nester, so validation passes with margin [mm]
SEPARATION_PAD_MM = 5e-3
#: chord tolerance of the footprints handed to the nester and to validation [mm]
FOOTPRINT_TOL_MM = 0.02
#: first-fit-decreasing starts by filling this fraction of the usable sheet area [-]
FILL_START = 0.78
#: on a failed sheet the next try holds at most this fraction of the failed one's area (less
#: where its strip was longer than that over the sheet) [-]
FILL_SHRINK = 0.88
#: a sheet that fitted is filled further up to this fraction of the usable area [-]
FILL_MAX = 0.95
#: at most this many extra solves per sheet while filling it further
GROW_SOLVES = 10
#: spyrrow separator effort: iterations without improvement per strike, strikes per attempt.
#: Lower than sparrow's defaults (200/100 and 3/5): infeasible sheets are rejected in under a
#: second instead of several, with no loss measured on the test sets.
SPYRROW_ITER_NO_IMPROVEMENT = 50
SPYRROW_STRIKES = 2
#: spyrrow simplifies each part's footprint, only ever growing it, by at most this fraction of its
#: area (sparrow's default 0.001; the shape given stays the one validated). On long filleted
#: parts (naca2412-p30's 59 instances, 600 mm stringers of 1000 vertices) a solve takes 7.5 s
#: instead of 21 s for a strip 0.2 % longer; a 100-instance sample set: the same two sheets.
SPYRROW_SIMPLIFY = 0.01
BACKENDS = ("auto", "spyrrow", "rectpack")
#: spyrrow's own time limit per solve [s]: so large that it never binds (solves take seconds);
#: the evaluation budget bounds the work. 80 % of it goes to exploration, 20 % to compression.
SPYRROW_TIME_LIMIT_S = 3600
#: ``"auto"`` leaves a job of more instances than this to rectpack: each spyrrow solve costs
#: about half a second per part type and a sheet takes up to a dozen solves, so a wing of
#: several hundred lattice parts (open frames that cannot nest in each other's cut-outs:
#: their boxes lose little) would nest for tens of minutes to save a sheet or two
AUTO_SPYRROW_MAX_INSTANCES = 120
#: a solve shorter than this fraction of :data:`SPYRROW_TIME_LIMIT_S` cannot have been cut by time
#: (neither phase can have run into its share, the smaller being compression's 20 %); a longer
#: one is an error
SPYRROW_TIME_GUARD = 0.2


@dataclass(frozen=True, slots=True, kw_only=True)
class Placement:
    """One part instance on a sheet.

    part_id : the part type
    instance_index : 0 .. quantity - 1, unique per part type over all sheets
    rotation_deg : counter-clockwise rotation about the part-local origin [deg]
    dx_mm, dy_mm : translation applied after the rotation [mm]
    """

    part_id: str
    instance_index: int
    rotation_deg: float
    dx_mm: float
    dy_mm: float


@dataclass(frozen=True, slots=True, kw_only=True)
class SheetLayout:
    """The parts on one sheet.

    sheet_index : 0-based position in the returned list
    width_mm, height_mm : sheet size [mm]
    margin_mm : edge margin kept free [mm]
    spacing_mm : smallest gap between two parts [mm]
    placements : instances on this sheet
    utilisation : finished part area / sheet area [-]
    backend : the nester that produced it (``spyrrow`` or ``rectpack``)
    """

    sheet_index: int
    width_mm: float
    height_mm: float
    margin_mm: float
    spacing_mm: float
    placements: tuple[Placement, ...]
    utilisation: float
    backend: str


def placed_footprint(footprint: Polygon, placement: Placement) -> Polygon:
    """A part-local polygon moved to its place on the sheet [mm]."""
    g = affinity.rotate(footprint, placement.rotation_deg, origin=(0.0, 0.0))
    return affinity.translate(g, placement.dx_mm, placement.dy_mm)


def validate_layout(
    sheet: SheetLayout,
    parts_by_id: dict[str, FlatPart],
    *,
    tolerance_mm: float = VALIDATION_TOL_MM,
) -> None:
    """Raise :class:`GeometryError` unless every part is inside the margin and ``spacing_mm`` apart."""
    usable = box(
        sheet.margin_mm, sheet.margin_mm, sheet.width_mm - sheet.margin_mm, sheet.height_mm - sheet.margin_mm
    ).buffer(tolerance_mm, join_style="mitre")
    feet = [placed_footprint(parts_by_id[p.part_id].footprint(FOOTPRINT_TOL_MM), p) for p in sheet.placements]
    for p, f in zip(sheet.placements, feet):
        if not usable.contains(f):
            raise GeometryError(
                f"sheet {sheet.sheet_index}: part {p.part_id}#{p.instance_index} leaves the usable area "
                f"(bounds {tuple(round(v, 3) for v in f.bounds)} mm, margin {sheet.margin_mm} mm)"
            )
    tree = shapely.STRtree(feet)
    gap = sheet.spacing_mm - tolerance_mm
    pairs = tree.query(feet, predicate="dwithin", distance=max(gap, 0.0))
    for i, j in pairs.T:
        if i >= j:
            continue
        d = feet[i].distance(feet[j])
        if d < gap or feet[i].intersects(feet[j]):
            a, b = sheet.placements[i], sheet.placements[j]
            raise GeometryError(
                f"sheet {sheet.sheet_index}: parts {a.part_id}#{a.instance_index} and "
                f"{b.part_id}#{b.instance_index} are {d:.4f} mm apart, spacing is {sheet.spacing_mm} mm"
            )


# ---------------------------------------------------------------------- the interface


def nest_parts(
    parts: Sequence[FlatPart],
    *,
    sheet_width_mm: float,
    sheet_height_mm: float,
    spacing_mm: float,
    margin_mm: float,
    backend: str = "auto",
    seed: int = 0,
    rotations_deg: Sequence[float] = (0.0, 90.0, 180.0, 270.0),
    part_rotations_deg: Mapping[str, Sequence[float]] | None = None,
    max_evaluations: int = 20_000,
    progress: Callable[[str], None] | None = None,
) -> list[SheetLayout]:
    """Nest ``part.quantity`` instances of every part on sheets.

    parts : part types (ids unique)
    sheet_width_mm, sheet_height_mm : sheet size along x and y [mm]
    spacing_mm : smallest gap between two parts [mm] (cover the kerf)
    margin_mm : free band along the sheet edges [mm]
    backend : ``"auto"``, ``"spyrrow"`` or ``"rectpack"``
    seed : random seed of the irregular nester
    rotations_deg : allowed rotations, multiples of 90 [deg]
    part_rotations_deg : part id -> its allowed rotations instead of ``rotations_deg``, multiples
        of 90 [deg] (e.g. ``(0, 180)``: the part keeps its direction on the sheet)
    max_evaluations : work budget of one spyrrow solve (bounds its work; deterministic)
    progress : told of each irregular solve before it starts (they take seconds each, a
        dozen or more a sheet: a wing of many part types nests for minutes)

    Returns the sheets in order; raises :class:`GeometryError` when a part does not fit the usable
    sheet area in any allowed orientation or a layout fails validation, :class:`SpecError` on bad
    arguments.
    """
    if backend not in BACKENDS:
        raise SpecError(f"nesting backend {backend!r} is not one of {', '.join(BACKENDS)}")
    job = _make_job(parts, sheet_width_mm=sheet_width_mm, sheet_height_mm=sheet_height_mm,
                    spacing_mm=spacing_mm, margin_mm=margin_mm, rotations_deg=rotations_deg,
                    part_rotations_deg=part_rotations_deg)
    if job is None:
        return []
    boxes = None
    if backend == "auto":
        boxes = _nest_rectpack(job)
        if len(boxes) <= _bound(job).sheets \
                or len(_instances(job)) > AUTO_SPYRROW_MAX_INSTANCES:
            return _finish(job, boxes, "rectpack")
    if backend in ("auto", "spyrrow"):
        try:
            sheets = _nest_spyrrow(job, seed=seed, max_evaluations=max_evaluations,
                                   beat=None if boxes is None else len(boxes),
                                   progress=progress)
            if sheets is None:  # it cannot use fewer sheets than rectpack's layout
                return _finish(job, boxes, "rectpack")
            return _finish(job, sheets, "spyrrow")
        except Exception as exc:  # noqa: BLE001 - any solver failure falls back in auto mode
            if backend == "spyrrow":
                raise
            warnings.warn(f"spyrrow nesting failed ({exc}); falling back to rectpack", RuntimeWarning,
                          stacklevel=2)
    return _finish(job, _nest_rectpack(job), "rectpack")


@dataclass(frozen=True, slots=True, kw_only=True)
class CrossingBound:
    """The sheets that the parts crossing one middle line of the sheet need, wherever they lie.

    A part longer than half the usable length along one axis, in every rotation it may take,
    crosses the line through the sheet's middle across that axis; on it the part takes at
    least its narrowest cross-section there plus the spacing (:func:`_crossings`), and one
    sheet's line holds its usable width plus one spacing.

    sheets : the fewest sheets those sections fit on (0: no part crosses) [-]
    parts : the part types that cross it
    instances : how many parts that is [-]
    section_mm : their sections plus spacings, summed over every instance [mm]
    per_sheet_mm : what one sheet's middle line holds [mm]
    length_mm : the usable length the parts are longer than half of [mm]
    """

    sheets: int
    parts: tuple[str, ...]
    instances: int
    section_mm: float
    per_sheet_mm: float
    length_mm: float


@dataclass(frozen=True, slots=True, kw_only=True)
class SheetBound:
    """The fewest sheets any layout of a job can use, and what sets that number.

    sheets : the bound: the largest of the three below [-]
    by_area : the parts' footprint area over a sheet's usable area, rounded up [-]
    area_mm2, usable_mm2 : the summed footprints and one sheet's usable area [mm^2]
    across : the parts longer than half the sheet (along x) crossing its middle line
    along : the parts taller than half the sheet (along y) crossing its other middle line
    """

    sheets: int
    by_area: int
    area_mm2: float
    usable_mm2: float
    across: CrossingBound
    along: CrossingBound

    def reason(self, *, sheet: str = "sheet") -> str:
        """Why no layout uses fewer sheets, in words (for the BOM and the job sheet)."""
        line = max((self.across, self.along), key=lambda b: b.sheets)
        if line.sheets > self.by_area:
            return (f"{line.instances} parts ({', '.join(line.parts)}) are longer than half the"
                    f" {sheet}'s usable {line.length_mm:g} mm in every way they may lie, so each"
                    f" crosses its middle line; their narrowest sections there and the spacing"
                    f" add up to {line.section_mm:.0f} mm, and one {sheet} holds"
                    f" {line.per_sheet_mm:.0f} mm")
        return (f"the parts' footprints cover {self.area_mm2 / self.usable_mm2:.2f} of one"
                f" {sheet}'s usable area")


def sheet_bound(parts: Sequence[FlatPart], *, sheet_width_mm: float, sheet_height_mm: float,
                spacing_mm: float, margin_mm: float,
                rotations_deg: Sequence[float] = (0.0, 90.0, 180.0, 270.0),
                part_rotations_deg: Mapping[str, Sequence[float]] | None = None) -> SheetBound:
    """The fewest sheets any nester can lay ``parts`` out on, with the same arguments as
    :func:`nest_parts`: by area, and by the cross-sections of the parts that must cross a middle
    line of the sheet (:class:`CrossingBound`). A layout of that many sheets is the best there
    is; one of more says how far from it the nester stayed."""
    job = _make_job(parts, sheet_width_mm=sheet_width_mm, sheet_height_mm=sheet_height_mm,
                    spacing_mm=spacing_mm, margin_mm=margin_mm, rotations_deg=rotations_deg,
                    part_rotations_deg=part_rotations_deg)
    if job is None:
        none = CrossingBound(sheets=0, parts=(), instances=0, section_mm=0.0, per_sheet_mm=0.0,
                             length_mm=0.0)
        return SheetBound(sheets=0, by_area=0, area_mm2=0.0, usable_mm2=1.0, across=none,
                          along=none)
    return _bound(job)


# ---------------------------------------------------------------------- internals


def _make_job(parts: Sequence[FlatPart], *, sheet_width_mm: float, sheet_height_mm: float,
              spacing_mm: float, margin_mm: float, rotations_deg: Sequence[float],
              part_rotations_deg: Mapping[str, Sequence[float]] | None) -> _Job | None:
    """The checked job of :func:`nest_parts` (None for no parts); raises as it documents."""
    for name, v in (("sheet_width_mm", sheet_width_mm), ("sheet_height_mm", sheet_height_mm)):
        if not (math.isfinite(v) and v > 0):
            raise SpecError(f"{name} must be > 0, got {v}")
    if not (spacing_mm >= 0 and margin_mm >= 0):
        raise SpecError(f"spacing_mm and margin_mm must be >= 0, got {spacing_mm}, {margin_mm}")
    ids = [p.part_id for p in parts]
    dupes = sorted(k for k, n in Counter(ids).items() if n > 1)
    if dupes:
        raise SpecError(f"part ids must be unique, repeated: {dupes}")
    own = dict(part_rotations_deg or {})
    unknown = sorted(set(own) - set(ids))
    if unknown:
        raise SpecError(f"part_rotations_deg names parts that are not nested: {unknown}")
    default = _rotation_set(rotations_deg, "rotations_deg")
    rots = {pid: _rotation_set(own[pid], f"part_rotations_deg[{pid!r}]") if pid in own else default
            for pid in ids}
    usable_w = sheet_width_mm - 2.0 * margin_mm
    usable_h = sheet_height_mm - 2.0 * margin_mm
    if usable_w <= 0 or usable_h <= 0:
        raise SpecError(f"margin {margin_mm} mm leaves no usable area on a {sheet_width_mm} × {sheet_height_mm} mm sheet")
    by_id = {p.part_id: p for p in parts}
    feet = {p.part_id: p.footprint(FOOTPRINT_TOL_MM) for p in parts}
    for p in parts:
        _check_fits(p.part_id, feet[p.part_id], rots[p.part_id], usable_w, usable_h, sheet_width_mm,
                    sheet_height_mm, margin_mm)
    if not parts:
        return None
    job = _Job(
        by_id=by_id, feet=feet, rots=rots, usable_w=usable_w, usable_h=usable_h,
        sheet_w=sheet_width_mm, sheet_h=sheet_height_mm, spacing=spacing_mm, margin=margin_mm,
        crossings=_crossings(feet, rots, usable_w, usable_h, spacing_mm),
    )
    return job


@dataclass(frozen=True, slots=True, kw_only=True)
class _Job:
    by_id: dict[str, FlatPart]
    feet: dict[str, Polygon]
    rots: dict[str, tuple[float, ...]]  # part id -> allowed rotations [deg]
    usable_w: float
    usable_h: float
    sheet_w: float
    sheet_h: float
    spacing: float
    margin: float
    crossings: dict[str, tuple[float, float]]  # part id -> see :func:`_crossings` [mm]


def _rotation_set(rotations_deg: Sequence[float], name: str) -> tuple[float, ...]:
    """Sorted distinct rotations in [0, 360) [deg]; :class:`SpecError` unless multiples of 90."""
    rots = tuple(sorted({float(r) % 360.0 for r in rotations_deg})) or (0.0,)
    if any(r % 90.0 for r in rots):
        raise SpecError(f"{name} must be multiples of 90, got {tuple(rotations_deg)}")
    return rots


def _check_fits(part_id, foot, rots, uw, uh, sw, sh, margin) -> None:
    x0, y0, x1, y1 = foot.bounds
    w, h = x1 - x0, y1 - y0
    ok = any((w, h)[int(r) // 90 % 2] <= uw + 1e-9 and (h, w)[int(r) // 90 % 2] <= uh + 1e-9 for r in rots)
    if not ok:
        raise GeometryError(
            f"part {part_id} ({w:.1f} × {h:.1f} mm) does not fit the usable area "
            f"{uw:.1f} × {uh:.1f} mm of a {sw:.1f} × {sh:.1f} mm sheet with {margin:.1f} mm margin "
            f"in any allowed rotation {rots}"
        )


def _finish(job: _Job, sheets: list[list[Placement]], backend: str) -> list[SheetLayout]:
    """Number instances, compute utilisation and validate every sheet (and every rotation)."""
    counters: Counter[str] = Counter()
    out = []
    for k, pls in enumerate(sheets):
        numbered = []
        for p in sorted(pls, key=lambda p: (p.part_id, p.dx_mm, p.dy_mm, p.rotation_deg)):
            if p.rotation_deg not in job.rots[p.part_id]:
                raise GeometryError(f"{backend} turned part {p.part_id} by {p.rotation_deg} deg;"
                                    f" allowed are {job.rots[p.part_id]}")
            numbered.append(Placement(part_id=p.part_id, instance_index=counters[p.part_id],
                                      rotation_deg=p.rotation_deg, dx_mm=p.dx_mm, dy_mm=p.dy_mm))
            counters[p.part_id] += 1
        area = sum(job.by_id[p.part_id].area_mm2 for p in numbered)
        layout = SheetLayout(
            sheet_index=k, width_mm=job.sheet_w, height_mm=job.sheet_h, margin_mm=job.margin,
            spacing_mm=job.spacing, placements=tuple(numbered),
            utilisation=area / (job.sheet_w * job.sheet_h), backend=backend,
        )
        validate_layout(layout, job.by_id)
        out.append(layout)
    for pid, part in job.by_id.items():
        if counters[pid] != part.quantity:
            raise GeometryError(f"part {pid}: {counters[pid]} instances nested, quantity is {part.quantity}")
    return out


def _area_bound(pids: list[str], job: _Job) -> int:
    """Fewest sheets that the instances ``pids`` can take, by area [-]."""
    return math.ceil(_area(pids, job) / (job.usable_w * job.usable_h) - 1e-12)


def _bound(job: _Job) -> SheetBound:
    """:func:`sheet_bound` of a job."""
    area = sum(job.feet[pid].area * p.quantity for pid, p in job.by_id.items())
    by_area = max(1, math.ceil(area / (job.usable_w * job.usable_h) - 1e-12))
    s = job.spacing
    lines = []
    for k, (length, width) in enumerate(((job.usable_w, job.usable_h),
                                         (job.usable_h, job.usable_w))):
        ids = tuple(pid for pid in job.by_id if job.crossings[pid][k] > 0)
        need = sum(job.crossings[pid][k] * job.by_id[pid].quantity for pid in ids)
        lines.append(CrossingBound(
            sheets=math.ceil(need / (width + s) - 1e-9) if ids else 0, parts=ids,
            instances=sum(job.by_id[pid].quantity for pid in ids), section_mm=need,
            per_sheet_mm=width + s, length_mm=length))
    return SheetBound(sheets=max(by_area, lines[0].sheets, lines[1].sheets), by_area=by_area,
                      area_mm2=area, usable_mm2=job.usable_w * job.usable_h,
                      across=lines[0], along=lines[1])


def _instances(job: _Job) -> list[str]:
    """One entry per instance, largest footprint first (ties by id)."""
    items = [pid for pid, p in job.by_id.items() for _ in range(p.quantity)]
    return sorted(items, key=lambda pid: (-job.feet[pid].area, pid))


def _snap_rotation(r: float, rots: tuple[float, ...]) -> float:
    r = float(r) % 360.0
    best = min(rots, key=lambda a: min(abs(a - r), 360.0 - abs(a - r)))
    if min(abs(best - r), 360.0 - abs(best - r)) > 1e-3:
        raise GeometryError(f"nester returned rotation {r} deg, allowed are {rots}")
    return best


def _nest_spyrrow(job: _Job, *, seed: int, max_evaluations: int,
                  beat: int | None = None,
                  progress: Callable[[str], None] | None = None) -> list[list[Placement]] | None:
    """Sheets filled one by one (first-fit-decreasing by area, each re-solved until its strip
    fits, then grown). With ``beat`` (another layout's sheet count) it gives up, returning None,
    as soon as it cannot use fewer sheets than that: the sheets so far plus the remaining area's
    bound reach it, or every remaining instance failed to fit on this sheet and one more sheet
    would reach it. The same inputs give up at the same point on any machine."""
    import time

    import spyrrow

    shapes = {
        pid: [tuple(map(float, xy)) for xy in np.asarray(f.exterior.coords)[:-1]]
        for pid, f in job.feet.items()
    }

    solves = [0]

    def solve(pids: list[str]):
        if _strip_lower_bound(pids, job) > job.usable_w:
            return _Infeasible  # skip a solve that cannot fit
        counts = Counter(pids)
        solves[0] += 1
        if progress is not None:
            progress(f"nesting sheet {len(sheets) + 1}: irregular layout {solves[0]} (spyrrow,"
                     f" {len(pids)} parts of {len(counts)} types; {len(remaining)} parts left)")
        items = [
            spyrrow.Item(pid, shapes[pid], demand=n, allowed_orientations=list(job.rots[pid]))
            for pid, n in sorted(counts.items())
        ]
        inst = spyrrow.StripPackingInstance("sheet", strip_height=job.usable_h, items=items)
        cfg = spyrrow.StripPackingConfig(
            early_termination=True,
            total_computation_time=SPYRROW_TIME_LIMIT_S,
            num_workers=1,
            seed=int(seed),
            max_evaluations=int(max_evaluations),
            min_items_separation=job.spacing + SEPARATION_PAD_MM if job.spacing > 0 else None,
            iter_no_imprv_limit=SPYRROW_ITER_NO_IMPROVEMENT,
            strike_limit=SPYRROW_STRIKES,
            poly_simpl_tolerance=SPYRROW_SIMPLIFY,
        )
        t0 = time.perf_counter()
        sol = inst.solve(cfg)
        elapsed = time.perf_counter() - t0
        if elapsed > SPYRROW_TIME_GUARD * SPYRROW_TIME_LIMIT_S:
            raise GeometryError(
                f"spyrrow ran {elapsed:.0f} s on {len(pids)} instances, near its time limit of "
                f"{SPYRROW_TIME_LIMIT_S} s; a layout cut short by time would depend on machine speed"
            )
        return sol

    remaining = _instances(job)
    usable_area = job.usable_w * job.usable_h
    sheets: list[list[Placement]] = []
    while remaining:
        if beat is not None and len(sheets) + _area_bound(remaining, job) >= beat:
            return None
        budget = FILL_START
        prev: list[str] | None = None
        while True:  # shrink the area budget until the sheet's strip fits
            chosen = _first_fit(remaining, job, budget * usable_area)
            if prev is not None and _area(chosen, job) >= _area(prev, job):
                chosen = prev[:-1]
            sol = solve(chosen)
            if sol.width <= job.usable_w + 1e-9:
                break
            if beat is not None and len(chosen) == len(remaining) and len(sheets) + 2 >= beat:
                return None
            if len(chosen) == 1:
                raise GeometryError(
                    f"spyrrow could not fit part {chosen[0]} on an empty sheet "
                    f"(strip {sol.width:.1f} mm > usable {job.usable_w:.1f} mm)"
                )
            # the next try holds less area than this one did (not only than the budget: a
            # set far inside the budget would otherwise lose one part a solve), by as much as
            # the strip was too long
            over = job.usable_w / sol.width if math.isfinite(sol.width) else 1.0
            budget = min(budget, _area(chosen, job) / usable_area) * min(FILL_SHRINK, over)
            prev = chosen
        chosen, sol = _grow(chosen, sol, remaining, job, solve, usable_area)
        sheets.append([
            Placement(part_id=it.id, instance_index=0,
                      rotation_deg=_snap_rotation(it.rotation, job.rots[it.id]),
                      dx_mm=float(it.translation[0]) + job.margin, dy_mm=float(it.translation[1]) + job.margin)
            for it in sol.placed_items
        ])
        taken = Counter(chosen)
        rest: list[str] = []
        for pid in remaining:  # remove the chosen multiset, keep the order
            if taken[pid] > 0:
                taken[pid] -= 1
            else:
                rest.append(pid)
        remaining = rest
    return sheets


def _grow(chosen, sol, remaining, job: _Job, solve, usable_area: float):
    """Add more instances to a sheet that fits: per part type (largest first), as many as fit.

    Tries all left-over instances of a type, then halves; at most :data:`GROW_SOLVES` solves.
    """
    solves = 0
    taken = Counter(chosen)
    left = Counter(remaining)
    left.subtract(taken)
    for pid in dict.fromkeys(remaining):  # types in decreasing area order
        n = left[pid]
        while n > 0 and solves < GROW_SOLVES:
            while n > 0 and _area(chosen, job) + n * job.feet[pid].area > FILL_MAX * usable_area:
                n -= 1
            if n == 0:
                break
            more = chosen + [pid] * n
            solves += 1
            trial = solve(more)
            if trial.width <= job.usable_w + 1e-9:
                chosen, sol = more, trial
                left[pid] -= n
                n = left[pid]
            else:
                n //= 2
    return chosen, sol


class _Infeasible:
    """Stands in for a spyrrow solution that cannot fit the sheet."""

    width = math.inf


def _strip_lower_bound(pids: list[str], job: _Job) -> float:
    """A strip length no layout of ``pids`` can beat [mm]; ``inf`` when they cannot share a sheet.

    The area bound, and two bounds from the parts' cross-sections (:func:`_crossings`): every part
    taller than half the strip in each orientation that fits crosses the strip's middle line, so
    the widths they cut from that line (each at least its narrowest in-window cross-section, plus
    the spacing) add up along the strip; every part longer than half the sheet likewise crosses
    the sheet's middle line across the strip, so their cross-sections there must fit its height.
    Cross-sections, not bounding boxes: parts that interlock (a stringer's teeth, the end tabs of
    two stringers laid end to end) share a row that their boxes could not.
    """
    s = job.spacing
    bound = sum(job.feet[p].area for p in pids) / job.usable_h
    tall = 0.0  # summed cross-sections of the parts that all cross the strip's middle
    long_ = 0.0  # summed cross-sections of the parts that all cross the sheet's middle
    for pid in pids:
        across, along = job.crossings[pid]
        if not math.isfinite(across):
            return math.inf
        tall += along
        long_ += across
    if long_ - s > job.usable_h + 1e-9:
        return math.inf
    return max(bound, tall - s)


def _crossings(feet: dict[str, Polygon], rots: dict[str, tuple[float, ...]], usable_w: float,
               usable_h: float, spacing: float) -> dict[str, tuple[float, float]]:
    """Per part, what it must take of the sheet's middle lines wherever it lies [mm].

    ``(across, along)``: ``across`` is the length a part longer than half the usable width in
    every orientation that fits cuts from the vertical line through the sheet's middle (its
    narrowest vertical cross-section over the positions that line can take on the part, plus
    the spacing; 0 for other parts; ``inf`` when no orientation fits); ``along`` the same for a
    part taller than half the usable height and the horizontal middle line. Positions: a part
    of extent ``a`` > ``L / 2`` lying anywhere in ``[0, L]`` meets the middle line ``L / 2`` at
    ``[a - L / 2, L / 2]`` from its own start; a half turn mirrors the part and that window alike.
    """
    s = spacing
    out = {}
    for pid, foot in feet.items():
        x0, y0, x1, y1 = foot.bounds
        w, h = x1 - x0, y1 - y0
        across, along = [], []
        for turned in sorted({int(r) // 90 % 2 for r in rots[pid]}):
            a, b = (h, w) if turned else (w, h)  # extent along the sheet's x, and its y
            if a > usable_w + 1e-9 or b > usable_h + 1e-9:
                continue
            # vertical lines on the turned part are horizontal lines on the part as drawn
            across.append(_min_chord(foot, turned, a - usable_w / 2, usable_w / 2) + s
                          if 2.0 * a > usable_w else 0.0)
            along.append(_min_chord(foot, 1 - turned, b - usable_h / 2, usable_h / 2) + s
                         if 2.0 * b > usable_h else 0.0)
        out[pid] = (min(across), min(along)) if across else (math.inf, math.inf)
    return out


def _min_chord(poly: Polygon, axis: int, lo: float, hi: float) -> float:
    """Shortest cross-section of a hole-free polygon [mm]: the least total length of its
    intersection with the lines ``x = t`` (``axis`` 0) or ``y = t`` (``axis`` 1) for ``t`` from
    ``lo`` to ``hi`` after its lower bound along ``axis`` [mm] (0 where the window is empty).

    Exact: between two vertex coordinates the set of edges a line crosses is fixed, so the
    cross-section is linear there (the sum of the upper edges' heights minus the lower edges');
    its least value is at an end of one of those pieces, both ends evaluated on the piece's own
    edges (the one-sided limits beside a vertical edge), each height interpolated on its edge.
    """
    if hi < lo:
        return 0.0
    xy = np.asarray(poly.exterior.coords, dtype=np.float64)
    if axis == 1:
        xy = xy[:, ::-1]
    xy = xy - xy.min(axis=0)
    a, b = xy[:-1], xy[1:]
    turn = np.sign(np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]))  # +1 counter-clockwise
    keep = b[:, 0] != a[:, 0]  # a vertical edge is crossed by no line of its own x
    a, b = a[keep], b[keep]
    sign = -np.sign(b[:, 0] - a[:, 0]) * turn  # run in +x on a counter-clockwise ring: lower
    e0, e1 = np.minimum(a[:, 0], b[:, 0]), np.maximum(a[:, 0], b[:, 0])
    cuts = np.unique(np.concatenate([e0, e1, [lo, hi]]))
    i0, i1 = np.searchsorted(cuts, e0), np.searchsorted(cuts, e1)  # edge spans pieces i0 .. i1 - 1
    n = i1 - i0
    edge = np.repeat(np.arange(len(a)), n)
    piece = i0[edge] + np.arange(len(edge)) - np.repeat(np.cumsum(n) - n, n)
    t0, t1 = cuts[piece], cuts[piece + 1]
    inside = (t0 >= lo) & (t1 <= hi)
    if not inside.any():
        return 0.0
    edge, piece, t0, t1 = edge[inside], piece[inside], t0[inside], t1[inside]
    ea, eb = a[edge], b[edge]
    run = eb[:, 0] - ea[:, 0]
    ends = []
    for t in (t0, t1):
        y = ea[:, 1] + (t - ea[:, 0]) / run * (eb[:, 1] - ea[:, 1])
        ends.append(np.bincount(piece, weights=sign[edge] * y, minlength=len(cuts))[np.unique(piece)])
    return max(float(np.minimum(*ends).min()) - CHORD_TOL_MM, 0.0)


def _area(pids: list[str], job: _Job) -> float:
    return sum(job.feet[pid].area for pid in pids)


def _first_fit(remaining: list[str], job: _Job, area_budget: float) -> list[str]:
    """First-fit-decreasing by footprint area; always takes the first (largest) instance."""
    chosen, used = [], 0.0
    for pid in remaining:
        a = job.feet[pid].area
        if not chosen or used + a <= area_budget:
            chosen.append(pid)
            used += a
    return chosen


def _nest_rectpack(job: _Job) -> list[list[Placement]]:
    """Bounding boxes, MaxRects best-short-side-fit, each box into the open sheet that fits it
    best (rectpack's offline best-bin-fit, largest area first). A box turns only where its part
    may both lie and stand; one that may only stand (quarter turns only) goes in turned."""
    import rectpack

    scale = 1000.0  # integer µm: rectpack is exact on integers
    s = job.spacing
    bin_w = int(math.floor((job.usable_w + s) * scale))
    bin_h = int(math.floor((job.usable_h + s) * scale))
    insts = _instances(job)
    sizes, standing, free = {}, {}, {}
    for k, pid in enumerate(insts):
        x0, y0, x1, y1 = job.feet[pid].bounds
        w, h = int(math.ceil((x1 - x0 + s) * scale)), int(math.ceil((y1 - y0 + s) * scale))
        quarters = {int(r) // 90 % 2 for r in job.rots[pid]}
        standing[k], free[k] = quarters == {1}, len(quarters) == 2
        sizes[k] = (h, w) if standing[k] else (w, h)
    bins: list = []
    for k in sorted(sizes, key=lambda k: sizes[k][0] * sizes[k][1], reverse=True):  # stable
        w, h = sizes[k]
        best = None
        for b in bins:
            b.rot = free[k]
            fit = b.fitness(w, h)
            if fit is not None and (best is None or fit < best[0]):
                best = (fit, b)
        if best is None:
            best = (None, rectpack.MaxRectsBssf(bin_w, bin_h, rot=free[k]))
            bins.append(best[1])
        best[1].rot = free[k]
        if not best[1].add_rect(w, h, rid=k):
            raise GeometryError(f"rectpack could not place part {insts[k]} on an empty sheet")
    by_bin: list[list[Placement]] = []
    for b in bins:
        sheet = []
        for r in b:
            pid = insts[r.rid]
            quarter = ((r.width, r.height) != sizes[r.rid]) != standing[r.rid]
            rot = next(a for a in job.rots[pid] if int(a) // 90 % 2 == quarter)  # 0 or 90 first
            fx0, fy0, _, _ = affinity.rotate(job.feet[pid], rot, origin=(0.0, 0.0)).bounds
            sheet.append(Placement(
                part_id=pid, instance_index=0, rotation_deg=rot,
                dx_mm=job.margin + r.x / scale - fx0, dy_mm=job.margin + r.y / scale - fy0,
            ))
        by_bin.append(sheet)
    if sum(map(len, by_bin)) != len(insts):
        raise GeometryError(f"rectpack placed {sum(map(len, by_bin))} of {len(insts)} instances")
    return by_bin
