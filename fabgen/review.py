"""Design-rule review of cut files read back from disk (DXF), for fabgen's files and anyone's.

Everything here works on what the files hold (:mod:`fabgen.io.dxf_entities`), not on fabgen's
memory, so a file edited in CAD or written by another tool is reviewed the same way. Each check
returns frozen :class:`Finding` records: rule id, severity, file, part id, location [mm] and the
measured value against the allowed one.

Rules (ids as reported):

* file: ``file.version`` (R2000 or later; R12 warns), ``file.units`` ($INSUNITS = 4, mm),
  ``file.entity`` (only LWPOLYLINE and CIRCLE on cut layers; LINE / ARC / POLYLINE warn),
  ``file.colour`` (colour set on the entity, the layer's convention), ``file.duplicate``
  (stacked contours), ``file.zero-length`` (repeated vertices), ``file.layers`` (no known cut
  layer: every drawing layer is cut), ``file.audit`` (ezdxf repaired the structure).
* contours: ``contour.open``, ``contour.self-intersection``, ``contour.hole-outside`` (an inner
  contour inside no outer one), ``contour.order`` (inner before outer in file order),
  ``contour.layer`` (an inner contour on the outer layer or the reverse).
* manufacturability, per part, from the process's own section of the spec (waterjet: machine,
  laser: skin): ``mfg.web`` (narrowest material between two cut edges), ``mfg.hole-edge``,
  ``mfg.inside-radius``, ``mfg.hole`` (smallest cut-out, inscribed diameter), ``mfg.slot``
  (slot width vs sheet thickness + clearance), ``mfg.below-kerf`` (a void narrower than the
  kerf cannot be cut).
* sheets: ``sheet.outside``, ``sheet.margin``, ``sheet.spacing``, ``sheet.overlap``,
  ``sheet.utilisation`` (info).
* consistency (an output folder): ``consistency.part-file``, ``consistency.quantity``,
  ``consistency.sheet``, ``consistency.bom``, ``consistency.area``.

Geometry is in the drawing's own numbers, taken as mm (a file whose header says otherwise gets a
``file.units`` error, not a rescale). The measuring is vectorised: contours are flattened with
numpy, containment and spacing use shapely 2's STRtree and array functions, and the webs and
slot widths come from edge samples paired with a k-d tree.
"""

from __future__ import annotations

import enum
import math
import re
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Polygon

from fabgen.contours import (arc_xyb, bulge_arcs, circle_xyb, edge_samples,
                             facing_pairs, flatten_bulges, flatten_many, inside_radii,
                             polygons_of, reverse_xyb, ring_links, signed_areas)
from fabgen.io.dxf_entities import BYBLOCK, BYLAYER, DxfDrawing, EntityRecord
from fabgen.tolerance import tol

#: spacing of the edge samples that measure webs and slots [mm]
SAMPLE_MM = 0.4
#: largest angle between a slot's two walls (lead-in taper) [rad]
SLOT_TAPER_RAD = math.radians(10.0)
#: slack on every comparison with an allowed value: two steps of the files' 1 µm grid [mm]
SLACK_MM = tol.check_slack_mm
#: a web warns only this far below the design's width: a strut drawn at it measures a few
#: 10 µm under it across a flattened arc or a fillet's tangent [mm]
DESIGN_WEB_SLACK_MM = 0.05
#: at most this many findings of one rule per part [-]
MAX_PER_RULE = 20

WATERJET_INNER = ("CUT_INNER",)
WATERJET_OUTER = ("CUT_OUTER",)
LASER_INNER = ("PINHOLES", "INNER")
LASER_OUTER = ("OUTLINE",)
#: never cut: labels, the sheet outline, notes, etch and score marks, CAD's own layer
ANNOTATION_LAYERS = ("LABEL", "SHEET", "NOTES", "ETCH", "SCORE", "DEFPOINTS")
#: free band along a film sheet's edges (as fabgen's skin stage nests) [mm]
FILM_MARGIN_MM = 5.0
#: ACI colour each cut layer's entities must carry (FABRICATION.md R6)
LAYER_ACI = {"CUT_INNER": 1, "CUT_OUTER": 7, "PINHOLES": 5, "INNER": 5, "OUTLINE": 1}
ALLOWED_ENTITIES = ("LWPOLYLINE", "CIRCLE")
TOLERATED_ENTITIES = ("LINE", "ARC", "POLYLINE")
#: DXF versions from R2000 on (ezdxf's names)
MODERN_VERSIONS = ("AC1015", "AC1018", "AC1021", "AC1024", "AC1027", "AC1032")
_UNIT_NAMES = {0: "unitless", 1: "inches", 2: "feet", 4: "mm", 5: "cm", 6: "metres"}


class Severity(enum.Enum):
    ERROR = "error"
    WARNING = "warning"
    INFO = "info"


class Process(enum.Enum):
    WATERJET = "waterjet"
    LASER = "laser"


@dataclass(frozen=True, slots=True, kw_only=True)
class Finding:
    """One rule result.

    rule : e.g. ``mfg.web``; severity : error / warning / info
    file : the file as given (posix); part : part id (label text), or None for the whole file
    x_mm, y_mm : where, in the file's coordinates [mm]; None for a file-level finding
    measured, allowed : the value found and the limit [``unit``]
    """

    rule: str
    severity: Severity
    file: str
    message: str
    part: str | None = None
    x_mm: float | None = None
    y_mm: float | None = None
    measured: float | None = None
    allowed: float | None = None
    unit: str = "mm"

    def to_json(self) -> dict:
        return {"rule": self.rule, "severity": self.severity.value, "file": self.file,
                "part": self.part, "message": self.message,
                "x_mm": _r(self.x_mm), "y_mm": _r(self.y_mm), "measured": _r(self.measured),
                "allowed": _r(self.allowed), "unit": self.unit}

    def line(self) -> str:
        """One line for the terminal."""
        where = f" at ({self.x_mm:.2f}, {self.y_mm:.2f}) mm" if self.x_mm is not None else ""
        part = f" part {self.part}" if self.part else ""
        return f"{self.severity.value:<7} {self.rule:<24} {self.file}{part}{where}: {self.message}"


def _r(v: float | None, nd: int = 4) -> float | None:
    return None if v is None else round(float(v), nd)


@dataclass(frozen=True, slots=True, kw_only=True)
class ProcessRules:
    """The limits of one process [mm].

    min_web_mm : narrowest material between two cut edges (an error below it: the machine's)
    min_hole_edge_mm : narrowest material between a cut-out and the outer contour
    design_web_mm : the webs and ligaments the design keeps; a warning below it (a flexure
        such as a snap-fit arm is drawn narrower on purpose)
    min_inside_radius_mm : smallest material-side concave radius (0: any)
    min_hole_mm : smallest cut-out, as the diameter of its inscribed circle
    kerf_mm : cut width; a void narrower than this cannot be cut
    slot_width_mm : a slot's nominal width (sheet thickness + clearance); None: no slot check
    sheet_width_mm, sheet_length_mm, spacing_mm, margin_mm : stock and nesting
    bridge_gap_mm : the gap an outer contour is drawn open by at each bridge (a tab left
        uncut: ``machine.bridge_width_mm`` + the kerf); 0: no bridges, every gap is an error
    """

    process: Process
    min_web_mm: float
    min_hole_edge_mm: float
    design_web_mm: float
    min_inside_radius_mm: float
    min_hole_mm: float
    kerf_mm: float
    slot_width_mm: float | None
    thickness_mm: float
    sheet_width_mm: float
    sheet_length_mm: float
    spacing_mm: float
    margin_mm: float
    bridge_gap_mm: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class ReviewRules:
    """Waterjet and laser rules, each from its own spec section."""

    waterjet: ProcessRules
    laser: ProcessRules
    source: str = "defaults"

    @classmethod
    def from_spec_dict(cls, spec: Mapping, *, source: str = "spec") -> ReviewRules:
        """Rules from a spec as plain data (``spec.json`` or :func:`fabgen.spec.spec_to_dict`).

        Waterjet: ``machine.*``, ``structure.sheet_thickness_mm``, ``joints.min_feature_mm``
        (narrowest material; at least the kerf; the design's web at most the narrowest strut,
        ``structure.strut_width_mm`` or a ``structure.strut_regions`` width). Laser (FABRICATION.md §2): ``skin.min_web_mm``
        (web, hole-to-edge and nesting gap), ``skin.laser_kerf_mm``, ``skin.sheet_*_mm``; holes
        of at least max(0.8 x pin diameter, 2 x kerf); no inside-radius limit (the spot is
        ~0.13 mm); a :data:`FILM_MARGIN_MM` free band on the film sheet.
        """
        from fabgen.errors import InputFileError

        def section(name: str) -> dict:
            value = spec.get(name) or {}
            if not isinstance(value, Mapping):
                raise InputFileError(f"{source}: {name} is not a table")
            out = dict(value)
            for key, v in out.items():  # a rule must be a positive finite number
                if key.endswith("_mm") and v is not None and not (
                        isinstance(v, (int, float)) and not isinstance(v, bool)
                        and math.isfinite(v) and v >= 0):
                    raise InputFileError(f"{source}: {name}.{key} = {v!r}: a rule must be a"
                                         " finite number >= 0 (it would switch a check off)")
            return out

        m, st, jt, sk = (section(k) for k in ("machine", "structure", "joints", "skin"))
        kerf = float(m.get("kerf_mm", 0.9))
        t = float(st.get("sheet_thickness_mm", 1.524))
        web = max(float(m.get("min_web_mm", jt.get("min_feature_mm", 1.0))), kerf)
        # the design's web, at most the narrowest strut the spec asks for (a 1.3 mm strut is
        # chosen), strut_regions' included
        regions = st.get("strut_regions") or []
        if not isinstance(regions, list) or not all(isinstance(r, Mapping) for r in regions):
            raise InputFileError(f"{source}: structure.strut_regions is not a list of tables")
        struts = [float(st.get("strut_width_mm", 1.524))]
        for k, r in enumerate(regions):
            v = r.get("strut_width_mm")
            if v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v <= 0:
                raise InputFileError(f"{source}: structure.strut_regions[{k}].strut_width_mm ="
                                     f" {v!r}: a rule must be a finite number > 0")
            struts.append(float(v))
        design = max(min(float(jt.get("min_feature_mm", 1.5)), min(struts)), web)
        waterjet = ProcessRules(
            process=Process.WATERJET, min_web_mm=web, min_hole_edge_mm=web, design_web_mm=design,
            min_inside_radius_mm=float(m.get("min_inside_radius_mm", 0.5)),
            min_hole_mm=max(float(m.get("min_hole_mm", 1.8)), 2.0 * kerf), kerf_mm=kerf,
            slot_width_mm=t + float(m.get("slot_clearance_mm", 0.38)), thickness_mm=t,
            sheet_width_mm=float(m.get("sheet_width_mm", 610.0)),
            sheet_length_mm=float(m.get("sheet_length_mm", 1220.0)),
            spacing_mm=float(m.get("part_spacing_mm", 3.0)),
            margin_mm=float(m.get("sheet_margin_mm", 10.0)),
            bridge_gap_mm=(float(m["bridge_width_mm"]) + kerf
                           if float(m.get("bridge_width_mm") or 0.0) > 0 else 0.0))
        lkerf = float(sk.get("laser_kerf_mm", 0.15))
        lweb = float(sk.get("min_web_mm", 1.0))
        pin = float(sk.get("pin_diameter_mm", 0.7))
        laser = ProcessRules(
            process=Process.LASER, min_web_mm=lweb, min_hole_edge_mm=lweb, design_web_mm=lweb,
            min_inside_radius_mm=0.0, min_hole_mm=max(0.8 * pin, 2.0 * lkerf), kerf_mm=lkerf,
            slot_width_mm=None, thickness_mm=float(sk.get("thickness_mm", 0.127)),
            sheet_width_mm=float(sk.get("sheet_width_mm", 304.8)),
            sheet_length_mm=float(sk.get("sheet_length_mm", 914.4)),
            spacing_mm=lweb, margin_mm=FILM_MARGIN_MM)
        return cls(waterjet=waterjet, laser=laser, source=source)

    def for_process(self, process: Process) -> ProcessRules:
        return self.waterjet if process is Process.WATERJET else self.laser


# ----------------------------------------------------------------------------------------------
# geometry of what was read


@dataclass(frozen=True, slots=True, kw_only=True)
class Contour:
    """One closed cut contour (or an open chain that did not close).

    index : file order of its first entity; entities : the entity indices it was built from
    xy : (n, 2) float64 flattened ring, no repeated end point [mm]
    xyb : (n, 3) float64 the polyline with bulges it came from [mm, -]; (0, 3) for a circle
    radius_mm : for a CIRCLE, its radius; else None
    bridges : the bridges (gaps of the rules' bridge gap) it was closed across
    """

    index: int
    entities: tuple[int, ...]
    layer: str
    closed: bool
    xy: np.ndarray
    xyb: np.ndarray
    radius_mm: float | None = None
    bridges: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class PartReview:
    """One part found in a file, with what was measured [mm, mm²].

    shell : index of its outer contour; holes : indices of its inner contours
    narrowest_web_mm : least material between two cut edges (None: nothing within reach)
    hole_edge_mm : least material between a cut-out and the outer contour
    inside_radius_mm : smallest material-side concave radius (sharp corner = 0)
    smallest_hole_mm : smallest inscribed diameter of a cut-out
    slot_width_mm : narrowest slot (parallel walls across a void)
    """

    part: str
    shell: int
    holes: tuple[int, ...]
    size_mm: tuple[float, float]
    area_mm2: float
    cut_length_mm: float
    narrowest_web_mm: float | None = None
    narrowest_web_at: tuple[float, float] | None = None
    hole_edge_mm: float | None = None
    inside_radius_mm: float | None = None
    inside_radius_at: tuple[float, float] | None = None
    smallest_hole_mm: float | None = None
    slot_width_mm: float | None = None
    same_as: str | None = None  # a part reviewed earlier with the same geometry (file#part)
    bridges: int = 0  # the bridges its outer contour is drawn open at


@dataclass(frozen=True, slots=True, kw_only=True)
class FileReview:
    """One file: its process, contours, parts, sheet outline and findings."""

    file: str
    process: Process
    is_sheet: bool
    contours: tuple[Contour, ...]
    parts: tuple[PartReview, ...]
    labels: tuple[tuple[str, float, float], ...]
    sheet: tuple[float, float, float, float] | None  # minx, miny, maxx, maxy [mm]
    utilisation: float | None
    findings: tuple[Finding, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class Review:
    """Every file reviewed plus the folder-level findings."""

    files: tuple[FileReview, ...]
    findings: tuple[Finding, ...]
    rules: ReviewRules

    @property
    def errors(self) -> tuple[Finding, ...]:
        return tuple(f for f in self.findings if f.severity is Severity.ERROR)

    @property
    def warnings(self) -> tuple[Finding, ...]:
        return tuple(f for f in self.findings if f.severity is Severity.WARNING)

    def extreme(self, attr: str, process: Process | None = Process.WATERJET
                ) -> tuple[float, str, str] | None:
        """(smallest value of a PartReview field, file, part) over the parts of one process's
        files (None: all), or None when no part has it."""
        best = None
        for fr in self.files:
            if process is not None and fr.process is not process:
                continue
            for p in fr.parts:
                v = getattr(p, attr)
                if v is not None and (best is None or v < best[0]):
                    best = (v, fr.file, p.part)
        return best

    def to_json(self) -> dict:
        parts = [{"file": fr.file, "part": p.part, "process": fr.process.value,
                  "size_mm": [_r(p.size_mm[0], 3), _r(p.size_mm[1], 3)],
                  "area_mm2": _r(p.area_mm2, 3), "cut_length_mm": _r(p.cut_length_mm, 3),
                  "narrowest_web_mm": _r(p.narrowest_web_mm), "hole_edge_mm": _r(p.hole_edge_mm),
                  "inside_radius_mm": _r(p.inside_radius_mm),
                  "smallest_hole_mm": _r(p.smallest_hole_mm), "slot_width_mm": _r(p.slot_width_mm),
                  "same_as": p.same_as, **({"bridges": p.bridges} if p.bridges else {})}
                 for fr in self.files for p in fr.parts]
        return {"rules_from": self.rules.source,
                "counts": dict(Counter(f.severity.value for f in self.findings)),
                "findings": [f.to_json() for f in self.findings], "parts": parts}


# ----------------------------------------------------------------------------------------------
# one file


class _FileCheck:
    """Findings of one drawing are collected here, then frozen into a FileReview."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.findings: list[Finding] = []

    def add(self, rule: str, severity: Severity, message: str, *, part: str | None = None,
            at: tuple[float, float] | None = None, measured: float | None = None,
            allowed: float | None = None, unit: str = "mm") -> None:
        x, y = (float(at[0]), float(at[1])) if at is not None else (None, None)
        self.findings.append(Finding(rule=rule, severity=severity, file=self.name, message=message,
                                     part=part, x_mm=x, y_mm=y, measured=measured,
                                     allowed=allowed, unit=unit))


def _process_and_layers(drawing: DxfDrawing, fc: _FileCheck):
    layers = {e.layer.upper() for e in drawing.entities}
    if layers & set(LASER_INNER + LASER_OUTER) and not layers & set(WATERJET_INNER + WATERJET_OUTER):
        return Process.LASER, set(LASER_INNER), set(LASER_OUTER)
    if layers & set(WATERJET_INNER + WATERJET_OUTER):
        return Process.WATERJET, set(WATERJET_INNER), set(WATERJET_OUTER)
    drawn = {lay for lay in layers if lay not in ANNOTATION_LAYERS}
    if drawn:
        fc.add("file.layers", Severity.WARNING,
               f"no CUT_INNER/CUT_OUTER (or laser PINHOLES/OUTLINE) layer; every drawing layer is"
               f" taken as cut ({', '.join(sorted(drawn))})")
    return Process.WATERJET, set(), drawn


def _check_header(drawing: DxfDrawing, fc: _FileCheck) -> None:
    v = drawing.dxfversion
    if v == "AC1009":
        fc.add("file.version", Severity.WARNING, "DXF R12: no $INSUNITS; shops read it, but R2000"
               " (AC1015) or later is the convention")
    elif v not in MODERN_VERSIONS:
        fc.add("file.version", Severity.ERROR, f"DXF version {v}: R2000 (AC1015) or later wanted")
    u = drawing.insunits
    if u is None:
        if v != "AC1009":
            fc.add("file.units", Severity.ERROR, "no $INSUNITS in the header; must be 4 (mm)")
    elif u != 4:
        fc.add("file.units", Severity.ERROR,
               f"$INSUNITS = {u} ({_UNIT_NAMES.get(u, 'unknown')}); must be 4 (mm). ezdxf's"
               " default is metres: ezdxf.new(..., units=ezdxf.units.MM)",
               measured=float(u), allowed=4.0, unit="$INSUNITS")
    if drawing.audit_errors:
        fc.add("file.audit", Severity.WARNING,
               f"ezdxf's audit fixed {drawing.audit_errors} structural error(s) while reading")


def _check_entities(drawing: DxfDrawing, cut: set[str], process: Process, fc: _FileCheck):
    """Entity type and colour rules; returns the cut entities."""
    cut_entities = []
    for e in drawing.entities:
        lay = e.layer.upper()
        if lay not in cut:
            continue
        if e.dxftype in ALLOWED_ENTITIES:
            cut_entities.append(e)
        elif e.dxftype in TOLERATED_ENTITIES:
            cut_entities.append(e)
            fc.add("file.entity", Severity.WARNING, f"{e.dxftype} on cut layer {e.layer}: write"
                   " closed LWPOLYLINEs with bulges and CIRCLEs", at=e.where)
        else:
            fc.add("file.entity", Severity.ERROR, f"{e.dxftype} on cut layer {e.layer}: not"
                   " allowed (only LWPOLYLINE and CIRCLE; CAM approximates or drops it)",
                   at=e.where)
            continue
        want = LAYER_ACI.get(lay)
        if e.color in (BYLAYER, BYBLOCK):
            sev = Severity.ERROR if process is Process.LASER else Severity.WARNING
            fc.add("file.colour", sev, f"{e.dxftype} on {e.layer} has no colour of its own"
                   " (by layer); laser and CAM software map entity colour to the operation",
                   at=e.where)
        elif want is not None and e.color != want:
            fc.add("file.colour", Severity.WARNING,
                   f"{e.dxftype} on {e.layer} has colour {e.color}; the convention is {want}",
                   at=e.where, measured=float(e.color), allowed=float(want), unit="ACI")
    return cut_entities


def _chain(pieces: list[tuple[int, str, np.ndarray]], gap_mm: float = 0.05):
    """Join open pieces (LINE, ARC, open polylines) end to end; (closed chains, open chains).

    pieces : (entity index, layer, (n, 3) xyb with the last bulge 0)
    Each chain grows from the first piece not yet used by the earliest unused piece whose start
    (else its end, turned round) lies within ``gap_mm`` of the chain's end, found through a
    k-d tree of the pieces' ends: O(n log n), not a scan of every piece per step.
    """
    from scipy.spatial import cKDTree

    closed, open_ = [], []
    n = len(pieces)
    if n == 0:
        return closed, open_
    starts = np.array([p[2][0, :2] for p in pieces])
    ends = np.array([p[2][-1, :2] for p in pieces])
    tree = cKDTree(np.vstack([starts, ends]))  # point k: piece k % n, its end if k >= n
    used = np.zeros(n, bool)
    for first in range(n):
        if used[first]:
            continue
        used[first] = True
        idx, layer, xyb = pieces[first]
        segs, ids = [xyb], [idx]  # joined at the end: each but the last loses its end vertex
        head, tail = xyb[0, :2], xyb[-1, :2]
        while np.hypot(*(tail - head)) > gap_mm:
            near = np.asarray(tree.query_ball_point(tail, gap_mm), dtype=np.int64)
            cand = near % n
            ok = ~used[cand]
            if not ok.any():
                break
            k = int(cand[ok].min())
            pts = near[ok & (cand == k)]
            other = pieces[k][2]
            if not np.any(pts < n):  # only its end meets the chain's end: turned round
                rev = other[::-1].copy()
                rev[:, 2] = -np.roll(other[::-1, 2], -1)
                rev[-1, 2] = 0.0
                other = rev
            segs.append(other)
            tail = other[-1, :2]
            used[k] = True
            ids.append(pieces[k][0])
        chain = np.vstack([seg[:-1] for seg in segs[:-1]] + [segs[-1]])
        ring = chain[:-1]  # a closed chain encloses something: 3 vertices, or 2 with an arc
        encloses = len(ring) >= 3 or (len(ring) == 2 and bool(np.any(ring[:, 2] != 0)))
        if encloses and np.hypot(*(chain[-1, :2] - chain[0, :2])) <= gap_mm:
            closed.append((tuple(ids), layer, chain[:-1]))
        else:
            open_.append((tuple(ids), layer, chain))
    return closed, open_


#: how far a bridge's gap may differ from the one the rules draw, and its far end lie off the
#: line of the edge it breaks [mm]: a few steps of the output grid
BRIDGE_SLACK_MM = 0.005


def _bridged(open_, gap_mm: float, layers: frozenset):
    """The open chains on ``layers`` joined end to start across bridges: a gap of ``gap_mm``
    (+- :data:`BRIDGE_SLACK_MM`) along the straight edge the chain ends on. Returns (closed:
    (entity ids, layer, ring, bridges), the chains left open)."""
    from scipy.spatial import cKDTree

    cand = [k for k, c in enumerate(open_) if c[1] in layers and len(c[2]) >= 2]
    if gap_mm <= 0 or not cand:
        return [], open_
    starts = np.array([open_[k][2][0, :2] for k in cand])
    nxt = {}
    tree = cKDTree(starts)
    for a, k in enumerate(cand):
        xyb = open_[k][2]
        end, before = xyb[-1, :2], xyb[-2, :2]
        if xyb[-2, 2] != 0:  # a bridge breaks a straight edge
            continue
        along = (end - before) / max(np.hypot(*(end - before)), 1e-12)
        hits = []
        for b in tree.query_ball_point(end, gap_mm + BRIDGE_SLACK_MM):
            gap = starts[b] - end
            off = abs(along[0] * gap[1] - along[1] * gap[0])
            if (b != a and open_[cand[b]][1] == open_[k][1] and off <= BRIDGE_SLACK_MM
                    and abs(float(np.dot(gap, along)) - gap_mm) <= BRIDGE_SLACK_MM):
                hits.append(b)
        if len(hits) == 1:
            nxt[a] = hits[0]
    closed, used = [], set()
    for first in range(len(cand)):
        if first in used or first not in nxt:
            continue
        cycle, at = [first], nxt[first]
        while at != first and at in nxt and at not in used and at not in cycle:
            cycle.append(at)
            at = nxt[at]
        if at != first:
            continue
        used.update(cycle)
        ids = tuple(i for a in cycle for i in open_[cand[a]][0])
        ring = np.vstack([open_[cand[a]][2] for a in cycle])
        closed.append((ids, open_[cand[first]][1], ring, len(cycle)))
    rest = [c for k, c in enumerate(open_) if k not in {cand[a] for a in used}]
    return closed, rest


def _contours(cut_entities: list[EntityRecord], fc: _FileCheck, bridge_gap_mm: float = 0.0,
              outer_layers: frozenset = frozenset()) -> list[Contour]:
    contours: list[Contour] = []
    pending: list[dict] = []
    pieces = []
    for e in cut_entities:
        if e.circle is not None:
            cx, cy, r = e.circle
            if not r > 0:
                fc.add("file.zero-length", Severity.ERROR, f"CIRCLE of radius {r:g}", at=e.where,
                       measured=r, allowed=0.0)
                continue
            pending.append(dict(index=e.index, entities=(e.index,), layer=e.layer.upper(),
                                closed=True, xyb=circle_xyb(cx, cy, r), radius_mm=r))
        elif e.line is not None:
            x0, y0, x1, y1 = e.line
            if math.hypot(x1 - x0, y1 - y0) < 1e-6:
                fc.add("file.zero-length", Severity.ERROR, "LINE of zero length", at=e.where,
                       measured=0.0)
                continue
            pieces.append((e.index, e.layer.upper(), np.array([[x0, y0, 0.0], [x1, y1, 0.0]])))
        elif e.arc is not None:
            pieces.append((e.index, e.layer.upper(), arc_xyb(*e.arc)))
        elif len(e.xyb):
            xyb = e.xyb
            step = np.hypot(*(np.diff(xyb[:, :2], axis=0)).T)
            for k in np.flatnonzero(step < 1e-6)[:MAX_PER_RULE]:
                fc.add("file.zero-length", Severity.ERROR, f"{e.dxftype} repeats vertex {k + 1}"
                       " (a zero-length segment)", at=tuple(xyb[k, :2]), measured=float(step[k]))
            keep = np.concatenate([[True], step >= 1e-6])
            xyb = xyb[keep]
            ends_meet = len(xyb) > 2 and np.hypot(*(xyb[-1, :2] - xyb[0, :2])) < 1e-6
            if e.closed and ends_meet:
                fc.add("file.zero-length", Severity.ERROR, f"closed {e.dxftype} repeats its first"
                       " vertex at the end (a zero-length closing segment)", at=tuple(xyb[0, :2]))
                xyb = xyb[:-1]
            if not e.closed:
                if ends_meet:
                    fc.add("contour.open", Severity.WARNING, f"{e.dxftype} ends where it starts"
                           " but its closed flag is not set", at=tuple(xyb[0, :2]))
                    xyb = xyb[:-1]
                else:
                    last = xyb.copy()
                    last[-1, 2] = 0.0
                    pieces.append((e.index, e.layer.upper(), last))
                    continue
            if len(xyb) < 2 or (len(xyb) == 2 and not np.any(xyb[:, 2])):
                fc.add("file.zero-length", Severity.ERROR, f"{e.dxftype} with fewer than three"
                       " distinct vertices encloses nothing", at=e.where)
                continue
            pending.append(dict(index=e.index, entities=(e.index,), layer=e.layer.upper(),
                                closed=True, xyb=xyb))
    closed, open_ = _chain(pieces)
    for ids, layer, xyb in closed:
        pending.append(dict(index=min(ids), entities=ids, layer=layer, closed=True, xyb=xyb))
    bridged, open_ = _bridged(open_, bridge_gap_mm, outer_layers)
    for ids, layer, xyb, n in bridged:
        pending.append(dict(index=min(ids), entities=ids, layer=layer, closed=True, xyb=xyb,
                            bridges=n))
    flat = flatten_many([c["xyb"] for c in pending])
    contours.extend(Contour(**c, xy=xy) for c, xy in zip(pending, flat))
    for ids, layer, xyb in open_:
        gap = float(np.hypot(*(xyb[-1, :2] - xyb[0, :2])))
        fc.add("contour.open", Severity.ERROR, f"open contour (entities {list(ids)[:5]}): its ends"
               f" are {gap:.3f} mm apart; the jet needs one closed loop", at=tuple(xyb[-1, :2]),
               measured=gap, allowed=0.0)
        contours.append(Contour(index=min(ids), entities=ids, layer=layer, closed=False,
                                xy=flatten_bulges(xyb, closed=False), xyb=xyb))
    contours.sort(key=lambda c: c.index)
    return contours


def _reason_point(reason: str) -> tuple[float, float] | None:
    m = re.search(r"\[\s*(-?[\d.eE+-]+)\s+(-?[\d.eE+-]+)", reason)
    return (float(m.group(1)), float(m.group(2))) if m else None


@dataclass(slots=True)
class _Topology:
    polys: np.ndarray  # shapely Polygons of the closed contours (filled)
    depth: np.ndarray
    parent: np.ndarray  # -1 for none
    valid: np.ndarray
    dup: np.ndarray  # a stacked copy of an earlier contour (left out of the parts)


def _topology(closed: list[Contour], fc: _FileCheck) -> _Topology:
    polys = polygons_of([c.xy for c in closed])
    valid = shapely.is_valid(polys) if len(closed) else np.zeros(0, bool)
    for k in np.flatnonzero(~valid):
        reason = shapely.is_valid_reason(polys[k])
        fc.add("contour.self-intersection", Severity.ERROR,
               f"contour on {closed[k].layer} crosses itself ({reason.split('[')[0]})",
               at=_reason_point(reason) or tuple(closed[k].xy[0]))
    fixed = polys.copy()
    if (~valid).any():
        fixed[~valid] = shapely.buffer(polys[~valid], 0)
    n = len(closed)
    depth = np.zeros(n, np.int64)
    parent = np.full(n, -1, np.int64)
    dup = np.zeros(n, bool)
    if n > 1:  # stacked duplicates: same place, same size, same shape
        key = np.column_stack([np.round(shapely.area(fixed), 3),
                               np.round(shapely.get_coordinates(shapely.centroid(fixed)), 3),
                               np.round(shapely.length(fixed), 3)])
        _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
        for k in np.flatnonzero(np.arange(n) != first[inv.ravel()]):
            j = first[inv.ravel()[k]]
            if shapely.equals(fixed[k], fixed[j]):
                dup[k] = True
                fc.add("file.duplicate", Severity.ERROR, f"contour lies on top of another"
                       f" (entities {closed[j].index} and {closed[k].index}); the jet would cut"
                       " it twice", at=tuple(closed[k].xy[0]))
    if n:
        tree = shapely.STRtree(fixed)
        outer_i, inner_j = tree.query(fixed, predicate="contains_properly")
        keep = ~dup[outer_i] & ~dup[inner_j]
        outer_i, inner_j = outer_i[keep], inner_j[keep]
        np.add.at(depth, inner_j, 1)
        area = shapely.area(fixed)
        order = np.lexsort((area[outer_i], inner_j))  # per inner contour, smallest container first
        oi, ij = outer_i[order], inner_j[order]
        first = np.concatenate([[True], ij[1:] != ij[:-1]]) if len(ij) else np.zeros(0, bool)
        parent[ij[first]] = oi[first]
    return _Topology(polys=fixed, depth=depth, parent=parent, valid=valid, dup=dup)


def _spread(values: np.ndarray, points: np.ndarray, radius_mm: float = 3.0) -> list[int]:
    """Indices of the smallest values, at most one per ``radius_mm``, at most MAX_PER_RULE."""
    order = np.argsort(values, kind="stable")
    pts = np.asarray(points, dtype=np.float64)[order]
    free = np.ones(len(order), dtype=bool)  # farther than radius_mm from every point chosen
    chosen: list[int] = []
    while len(chosen) < MAX_PER_RULE:
        left = np.flatnonzero(free)
        if not len(left):
            break
        j = left[0]
        chosen.append(int(order[j]))
        free &= np.hypot(*(pts - pts[j]).T) > radius_mm
    return chosen


def _measure_part(pid: str, shell: Contour, holes: list[Contour], rules: ProcessRules,
                  fc: _FileCheck, material: Polygon) -> PartReview:
    """Manufacturability of one part: webs, hole-to-edge, inside radii, holes, slots."""
    contours = [shell] + list(holes)
    area = signed_areas([c.xy for c in contours])
    flip = (area > 0) != np.array([True] + [False] * len(holes))  # shell ccw, holes cw
    rings = [c.xy[::-1] if f else c.xy for c, f in zip(contours, flip)]
    rings_xyb = [reverse_xyb(c.xyb) if f else c.xyb for c, f in zip(contours, flip)]
    minx, miny, maxx, maxy = material.bounds
    review = dict(part=pid, shell=shell.index, holes=tuple(h.index for h in holes),
                  size_mm=(maxx - minx, maxy - miny), area_mm2=float(material.area),
                  cut_length_mm=float(shapely.length(material)))
    # webs and hole-to-edge: material between two cut edges facing each other
    pts, nrm, ring, a, b, seg, seg_n, seg_ring = edge_samples(rings, SAMPLE_MM)
    reach = 1.15 * max(rules.min_web_mm, rules.slot_width_mm or 0.0, rules.kerf_mm) + SAMPLE_MM
    i_all, s_all, dist_all, foot_all, void_all = facing_pairs(pts, nrm, seg, a, b, seg_n, reach)
    i, s, dist, foot = i_all[~void_all], s_all[~void_all], dist_all[~void_all], foot_all[~void_all]
    other = seg_ring[s]
    hole_edge = ((ring[i] == 0) != (other == 0))
    for kind, mask, allowed, rule in (("web", ~hole_edge, rules.min_web_mm, "mfg.web"),
                                      ("hole-to-edge", hole_edge, rules.min_hole_edge_mm,
                                       "mfg.hole-edge")):
        if not mask.any():
            continue
        d, mid = dist[mask], (pts[i[mask]] + foot[mask]) / 2.0
        k = int(np.argmin(d))
        if kind == "web":
            review["narrowest_web_mm"], review["narrowest_web_at"] = float(d[k]), tuple(mid[k])
        else:
            review["hole_edge_mm"], hole_edge_at = float(d[k]), tuple(mid[k])
        bad = np.flatnonzero(d < allowed - SLACK_MM)
        for c in _spread(d[bad], mid[bad]):
            j = bad[c]
            fc.add(rule, Severity.ERROR, f"{kind} {d[j]:.3f} mm < {allowed:.3f} mm", part=pid,
                   at=tuple(mid[j]), measured=float(d[j]), allowed=allowed)
        thin = np.flatnonzero((d >= allowed - SLACK_MM)
                              & (d < rules.design_web_mm - DESIGN_WEB_SLACK_MM))
        for c in _spread(d[thin], mid[thin]):
            j = thin[c]
            fc.add(rule, Severity.WARNING, f"{kind} {d[j]:.3f} mm < the design's"
                   f" {rules.design_web_mm:.3f} mm (joints.min_feature_mm; the machine's"
                   f" {allowed:.3f} mm holds): fragile unless it is a flexure", part=pid,
                   at=tuple(mid[j]), measured=float(d[j]), allowed=rules.design_web_mm)
    if review.get("hole_edge_mm") is not None and (review.get("narrowest_web_mm") is None
                                                   or review["hole_edge_mm"] < review["narrowest_web_mm"]):
        review["narrowest_web_mm"], review["narrowest_web_at"] = review["hole_edge_mm"], hole_edge_at
    # slots and narrow voids: parallel walls facing each other across a void, on one ring
    i, s, dist, foot = i_all[void_all], s_all[void_all], dist_all[void_all], foot_all[void_all]
    if len(i):
        same = seg_ring[s] == ring[i]
        mid = (pts[i] + foot) / 2.0
        narrow = dist < rules.kerf_mm - SLACK_MM
        for c in _spread(dist[narrow], mid[narrow]):
            j = np.flatnonzero(narrow)[c]
            fc.add("mfg.below-kerf", Severity.ERROR, f"gap {dist[j]:.3f} mm is narrower than the"
                   f" kerf {rules.kerf_mm:.3f} mm and cannot be cut", part=pid, at=tuple(mid[j]),
                   measured=float(dist[j]), allowed=rules.kerf_mm)
        if rules.slot_width_mm is not None:
            # a slot: walls of the outer contour facing across the void, nearly parallel (a
            # lead-in taper is fine), about as wide as a mating sheet; cut-outs narrowing to a
            # corner are the hole and kerf rules' business
            w = rules.slot_width_mm
            parallel = np.einsum("ij,ij->i", nrm[i], seg_n[s]) <= -math.cos(SLOT_TAPER_RAD)
            cand = same & (ring[i] == 0) & parallel & (dist >= 0.9 * rules.thickness_mm) \
                & (dist <= 1.15 * w)
            if cand.any():
                d, m = dist[cand], mid[cand]
                review["slot_width_mm"] = float(d.min())
                bad = np.flatnonzero(d < w - SLACK_MM)
                for c in _spread(d[bad], m[bad]):
                    j = bad[c]
                    fc.add("mfg.slot", Severity.ERROR, f"slot {d[j]:.3f} mm wide < sheet"
                           f" thickness + clearance {w:.3f} mm", part=pid, at=tuple(m[j]),
                           measured=float(d[j]), allowed=w)
    # inside radii
    nxt, prv = ring_links([len(r) for r in rings_xyb])
    radii, where = inside_radii(np.vstack(rings_xyb), nxt, prv)
    if len(radii):
        k = int(np.argmin(radii))
        review["inside_radius_mm"], review["inside_radius_at"] = float(radii[k]), tuple(where[k])
        if rules.min_inside_radius_mm > 0:
            bad = np.flatnonzero(radii < rules.min_inside_radius_mm - SLACK_MM)
            for c in _spread(radii[bad], where[bad], 1.0):
                j = bad[c]
                what = "sharp inside corner" if radii[j] == 0 else f"inside radius {radii[j]:.3f} mm"
                fc.add("mfg.inside-radius", Severity.ERROR, f"{what} < {rules.min_inside_radius_mm:.3f}"
                       " mm (the jet's radius)", part=pid, at=tuple(where[j]),
                       measured=float(radii[j]), allowed=rules.min_inside_radius_mm)
    # holes: inscribed diameter
    if holes:
        diam = np.empty(len(holes))
        round_ = np.array([h.radius_mm is not None for h in holes])
        diam[round_] = [2.0 * h.radius_mm for h in holes if h.radius_mm is not None]
        centre = np.array([h.xy.mean(axis=0) for h in holes])
        if (~round_).any():
            polys = polygons_of([h.xy for h, r in zip(holes, round_) if not r])
            mic = shapely.maximum_inscribed_circle(polys, 0.005)
            diam[~round_] = 2.0 * shapely.length(mic)
            centre[~round_] = shapely.get_coordinates(shapely.get_point(mic, 0))
        review["smallest_hole_mm"] = float(diam.min())
        bad = np.flatnonzero(diam < rules.min_hole_mm - SLACK_MM)
        for j in bad[np.argsort(diam[bad])][:MAX_PER_RULE]:
            fc.add("mfg.hole", Severity.ERROR, f"cut-out {diam[j]:.3f} mm across (inscribed) <"
                   f" {rules.min_hole_mm:.3f} mm", part=pid, at=tuple(centre[j]),
                   measured=float(diam[j]), allowed=rules.min_hole_mm)
            if diam[j] < rules.kerf_mm - SLACK_MM:
                fc.add("mfg.below-kerf", Severity.ERROR, f"cut-out {diam[j]:.3f} mm across is"
                       f" narrower than the kerf {rules.kerf_mm:.3f} mm", part=pid,
                       at=tuple(centre[j]), measured=float(diam[j]), allowed=rules.kerf_mm)
    return PartReview(**review)


def part_findings(flat, rules: ProcessRules, *, kerf_offset_mm: float = 0.0) -> list[Finding]:
    """The part rules (webs, hole-to-edge, inside radii, holes, slots) on one
    :class:`~fabgen.parts.flat.FlatPart` as it would be written (its tool-path rings with
    ``kerf_offset_mm``, on the files' 1 µm grid as the writer puts it), without a file: the
    same kernel as
    :func:`review_drawing`, for the part builder to check what it makes."""
    from fabgen.io.dxf_grid import quantised_ring

    ext, ints = flat.bulge_rings(kerf_offset_mm)
    ext, ints = quantised_ring(ext, flat.part_id), [quantised_ring(r, flat.part_id) for r in ints]
    circles = np.round(flat.tool_circles(kerf_offset_mm), 3)

    def contour(i: int, xyb: np.ndarray, radius=None) -> Contour:
        return Contour(index=i, entities=(i,), layer="CUT", closed=True,
                       xy=flatten_many([xyb])[0], xyb=xyb, radius_mm=radius)

    shell = contour(0, ext)
    holes = [contour(1 + i, r) for i, r in enumerate(ints)]
    holes += [contour(1 + len(ints) + i, circle_xyb(cx, cy, r), radius=r)
              for i, (cx, cy, r) in enumerate(circles)]
    material = Polygon(shell.xy, [h.xy for h in holes])
    fc = _FileCheck(flat.part_id)
    polys = polygons_of([c.xy for c in [shell, *holes]])  # as the review's topology sees them
    for k in np.flatnonzero(~shapely.is_valid(polys)):
        reason = shapely.is_valid_reason(polys[k])
        fc.add("contour.self-intersection", Severity.ERROR,
               f"contour {k} crosses itself ({reason.split('[')[0]})",
               at=_reason_point(reason) or tuple(polys[k].exterior.coords[0]))
    _measure_part(flat.part_id, shell, holes, rules, fc, material)
    return fc.findings


def _signature(pid: str, shell: Contour, holes: list[Contour]) -> tuple:
    """What must match exactly for two parts to count as the same geometry (rotation-free):
    id, hole count, vertex and arc counts and the histogram of arc radii (0.01 mm)."""
    rings = [shell.xyb] + [h.xyb for h in holes]
    xyb = np.vstack(rings)
    radii = bulge_arcs(xyb, ring_links([len(r) for r in rings])[0])[3]
    radii = np.round(radii[np.isfinite(radii)], 2)
    vals, counts = np.unique(radii, return_counts=True)
    return (pid, len(holes), len(xyb), int(np.count_nonzero(xyb[:, 2])),
            tuple(zip(vals.tolist(), counts.tolist())))


def _same_as(known: dict, sig: tuple, material) -> str | None:
    """A part measured before whose signature matches and whose area and cut length agree as
    far as rounding every vertex to the file's 1 µm grid can move them (a part rotated onto a
    sheet): area within 0.4 µm x the cut length, length within 1e-4 of it."""
    area, length = float(material.area), float(shapely.length(material))
    for a, l, ref in known.get(sig, ()):
        if abs(a - area) <= 0.05 + 4e-4 * length and abs(l - length) <= 0.02 + 1e-4 * length:
            return ref
    return None


def review_drawing(drawing: DxfDrawing, rules: ReviewRules, *, name: str | None = None,
                   known: dict | None = None, flexures: dict | None = None) -> FileReview:
    """Every per-file rule on one drawing.

    name : the file as reported (default: the drawing's path)
    flexures : {part id: [[x0, y0, x1, y1], ...]} [mm] of the flexures the design records
        (parts.json): a web warning inside one is information (:func:`as_flexures`)
    known : parts measured already (see :func:`_signature`); a part with the same id and
        geometry is not measured again (a nested sheet repeats its part files); updated in place
    """
    name = name or drawing.path
    fc = _FileCheck(name)
    _check_header(drawing, fc)
    process, inner_layers, outer_layers = _process_and_layers(drawing, fc)
    cut = inner_layers | outer_layers
    prules = rules.for_process(process)
    cut_entities = _check_entities(drawing, cut, process, fc)
    contours = _contours(cut_entities, fc, prules.bridge_gap_mm, frozenset(outer_layers))
    closed = [c for c in contours if c.closed]
    topo = _topology(closed, fc)
    is_hole = topo.depth % 2 == 1
    for k, c in enumerate(closed):
        if topo.dup[k]:
            continue
        if c.layer in outer_layers and is_hole[k] and inner_layers:
            fc.add("contour.layer", Severity.WARNING, f"a cut-out on the outer layer {c.layer}",
                   at=tuple(c.xy[0]))
        elif c.layer in inner_layers and not is_hole[k]:
            fc.add("contour.hole-outside", Severity.ERROR, f"contour on {c.layer} lies inside no"
                   " outer contour", at=tuple(c.xy[0]))
        if is_hole[k] and topo.parent[k] >= 0 and c.index > closed[topo.parent[k]].index:
            fc.add("contour.order", Severity.ERROR, "inner contour comes after its outer contour in"
                   " the file; write inner contours first (drivers cut in drawing order)",
                   at=tuple(c.xy[0]))
    # labels and parts
    labels = tuple((e.text, e.where[0], e.where[1]) for e in drawing.entities
                   if e.dxftype in ("TEXT", "MTEXT") and e.where is not None
                   and e.layer.upper() not in cut and e.text.strip())
    shells = np.flatnonzero(~is_hole & ~topo.dup)
    holes_of = {int(s): [] for s in shells}
    for k in np.flatnonzero(is_hole & ~topo.dup):
        if topo.parent[k] in holes_of:
            holes_of[int(topo.parent[k])].append(k)
    materials = [Polygon(closed[s].xy, [closed[h].xy for h in holes_of[int(s)]]) for s in shells]
    materials = [m if m.is_valid else shapely.make_valid(m) for m in materials]
    materials = np.array(materials, dtype=object)
    part_ids = [None] * len(shells)
    if len(shells) and labels:
        pts = shapely.points([(x, y) for _, x, y in labels])
        shell_polys = topo.polys[shells]
        li, si = shapely.STRtree(shell_polys).query(pts, predicate="within")
        area = shapely.area(shell_polys)
        for lab in np.unique(li):
            cands = si[li == lab]
            best = cands[np.argmin(area[cands])]
            if part_ids[best] is None:
                part_ids[best] = labels[lab][0]
    stem = re.sub(r"_mm$", "", Path(name).stem)
    labelled = [pid is not None for pid in part_ids]
    for k in range(len(shells)):
        if part_ids[k] is None:
            part_ids[k] = stem if len(shells) == 1 else f"{stem}#{k + 1}"
    known = {} if known is None else known
    parts = []
    for k, s in enumerate(shells):
        holes = [closed[h] for h in holes_of[int(s)]]
        sig = _signature(part_ids[k], closed[s], holes)
        # an unlabelled part (a cut-only CAM sheet) is known by its shape alone
        ref = _same_as(known, sig if labelled[k] else (None, *sig[1:]), materials[k])
        if ref is not None:
            m = materials[k]
            minx, miny, maxx, maxy = m.bounds
            parts.append(PartReview(part=part_ids[k], shell=closed[s].index,
                                    holes=tuple(h.index for h in holes),
                                    size_mm=(maxx - minx, maxy - miny), area_mm2=float(m.area),
                                    cut_length_mm=float(shapely.length(m)), same_as=ref,
                                    bridges=closed[s].bridges))
            continue
        measured = _measure_part(part_ids[k], closed[s], holes, prules, fc, materials[k])
        parts.append(replace(measured, bridges=closed[s].bridges) if closed[s].bridges
                     else measured)
        seen = (float(materials[k].area), float(shapely.length(materials[k])),
                f"{name}#{part_ids[k]}")
        known.setdefault(sig, []).append(seen)
        known.setdefault((None, *sig[1:]), []).append(seen)
    # sheets
    sheet_box = None
    for e in drawing.entities:
        if e.layer.upper() == "SHEET" and len(e.xyb):
            xy = e.xyb[:, :2]
            sheet_box = (*xy.min(axis=0), *xy.max(axis=0))
            break
    is_sheet = sheet_box is not None or Path(name).stem.lower().startswith("sheet")
    utilisation = None
    if is_sheet and len(shells):
        if sheet_box is None:
            sheet_box = (0.0, 0.0, prules.sheet_length_mm, prules.sheet_width_mm)
        utilisation = _check_sheet(materials, part_ids, sheet_box, prules, fc)
    return FileReview(file=name, process=process, is_sheet=is_sheet, contours=tuple(contours),
                      parts=tuple(parts), labels=labels, sheet=sheet_box,
                      utilisation=utilisation,
                      findings=tuple(as_flexures(fc.findings, flexures or {})))


#: how far beyond a recorded flexure's box a web finding still belongs to it [mm]
FLEXURE_SLACK_MM = 0.5


def as_flexures(findings, flexures: dict) -> list:
    """The findings, with each web warning that lies on a flexure the design records (a
    snap-fit arm, drawn at the machine's web on purpose: ``flexures`` {part id: boxes [mm]})
    turned into information. Errors stay errors: a flexure below the machine's minimum web
    is still one."""
    import dataclasses

    out = []
    slack = FLEXURE_SLACK_MM
    for f in findings:
        boxes = flexures.get(f.part, ()) if f.part is not None else ()
        if (boxes and f.rule == "mfg.web" and f.severity is Severity.WARNING
                and f.x_mm is not None
                and any(x0 - slack <= f.x_mm <= x1 + slack and y0 - slack <= f.y_mm <= y1 + slack
                        for x0, y0, x1, y1 in boxes)):
            f = dataclasses.replace(f, severity=Severity.INFO, message=f.message.replace(
                "fragile unless it is a flexure", "a flexure by design (a snap-fit arm in"
                " parts.json)"))
        out.append(f)
    return out


def _check_sheet(materials: np.ndarray, part_ids: list[str], box, rules: ProcessRules,
                 fc: _FileCheck) -> float:
    """Parts inside the sheet and its margin, spacing, overlap; returns the utilisation [-]."""
    sheet = shapely.box(*box)
    usable = shapely.box(box[0] + rules.margin_mm, box[1] + rules.margin_mm,
                         box[2] - rules.margin_mm, box[3] - rules.margin_mm)
    inside = shapely.covered_by(materials, sheet)
    in_margin = shapely.covered_by(materials, usable)
    for k in np.flatnonzero(~inside):
        out = shapely.difference(materials[k], sheet)
        p = shapely.get_coordinates(shapely.point_on_surface(out))[0]
        fc.add("sheet.outside", Severity.ERROR, f"part reaches {shapely.area(out):.1f} mm² past the"
               " sheet edge", part=part_ids[k], at=tuple(p),
               measured=float(shapely.area(out)), allowed=0.0, unit="mm²")
    for k in np.flatnonzero(inside & ~in_margin):
        out = shapely.difference(materials[k], usable)
        p = shapely.get_coordinates(shapely.point_on_surface(out))[0]
        d = float(shapely.distance(shapely.boundary(sheet), materials[k]))
        fc.add("sheet.margin", Severity.ERROR, f"part is {d:.2f} mm from the sheet edge <"
               f" margin {rules.margin_mm:.2f} mm", part=part_ids[k], at=tuple(p), measured=d,
               allowed=rules.margin_mm)
    tree = shapely.STRtree(materials)
    a, b = tree.query(materials, predicate="dwithin", distance=max(rules.spacing_mm - SLACK_MM, 0.0))
    keep = a < b
    a, b = a[keep], b[keep]
    if len(a):
        inter = shapely.intersection(materials[a], materials[b])
        overlap = shapely.area(inter)
        dist = shapely.distance(materials[a], materials[b])
        for k in np.flatnonzero(overlap > 1e-6):
            p = shapely.get_coordinates(shapely.point_on_surface(inter[k]))[0]
            fc.add("sheet.overlap", Severity.ERROR, f"parts {part_ids[a[k]]} and {part_ids[b[k]]}"
                   f" overlap by {overlap[k]:.2f} mm²", part=part_ids[a[k]], at=tuple(p),
                   measured=float(overlap[k]), allowed=0.0, unit="mm²")
        near = np.flatnonzero((overlap <= 1e-6) & (dist < rules.spacing_mm - SLACK_MM))
        if len(near):
            lines = shapely.shortest_line(materials[a[near]], materials[b[near]])
            mids = shapely.get_coordinates(shapely.line_interpolate_point(lines, 0.5,
                                                                           normalized=True))
            for k, p in zip(near, mids):
                fc.add("sheet.spacing", Severity.ERROR, f"parts {part_ids[a[k]]} and"
                       f" {part_ids[b[k]]} are {dist[k]:.3f} mm apart < {rules.spacing_mm:.3f} mm",
                       part=part_ids[a[k]], at=tuple(p), measured=float(dist[k]),
                       allowed=rules.spacing_mm)
    util = float(np.sum(shapely.area(materials)) / shapely.area(sheet))
    fc.add("sheet.utilisation", Severity.INFO, f"{util:.1%} of the sheet is parts",
           measured=util, unit="-")
    return util


# ----------------------------------------------------------------------------------------------
# a folder


def _bom_quantities(bom) -> dict[str, int]:
    """part id -> quantity from bom.json: its ``parts`` list (fabgen's), else any records with
    an id and a quantity ({} when none is found)."""
    found: dict[str, int] = {}

    def walk(node) -> None:
        if isinstance(node, dict):
            pid = node.get("part_id", node.get("id"))
            qty = node.get("quantity", node.get("qty"))
            if isinstance(pid, str) and isinstance(qty, int) and not isinstance(qty, bool):
                found[pid] = found.get(pid, 0) + qty
                return
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    walk(bom["parts"] if isinstance(bom, dict) and isinstance(bom.get("parts"), list) else bom)
    return found


def check_consistency(root: Path, files: Iterable[FileReview], *, rel=lambda p: p) -> list[Finding]:
    """Part ids and quantities on the sheets, in parts.json and in bom.json agree; a parts.json
    or bom.json that is not shaped as fabgen writes it is one finding, not a traceback."""
    try:
        return _check_consistency(root, files, rel=rel)
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        return [Finding(rule="consistency.parts-json", severity=Severity.ERROR,
                        file=rel(root / "parts.json"),
                        message=f"parts.json or bom.json is not as fabgen writes it"
                                f" ({type(exc).__name__}: {str(exc)[:80]})")]


def _check_consistency(root: Path, files: Iterable[FileReview], *, rel=lambda p: p) -> list[Finding]:
    import json

    out: list[Finding] = []
    files = list(files)

    def add(rule, sev, msg, file, part=None, measured=None, allowed=None, unit="-"):
        out.append(Finding(rule=rule, severity=sev, file=file, message=msg, part=part,
                           measured=measured, allowed=allowed, unit=unit))

    try:
        parts = json.loads((root / "parts.json").read_text(encoding="utf-8"))
        types = {t["id"]: t for t in parts["types"]}
    except (OSError, ValueError, KeyError, TypeError):
        return out
    by_file = {fr.file: fr for fr in files}
    kerf_offset = False
    try:
        spec = json.loads((root / "spec.json").read_text(encoding="utf-8"))
        kerf_offset = bool(spec.get("machine", {}).get("kerf_offset_in_dxf", False))
    except (OSError, ValueError, AttributeError):
        pass
    for pid, t in sorted(types.items()):
        f = rel(root / t.get("file", f"parts/{pid}_mm.dxf"))
        fr = by_file.get(f)
        if fr is None:
            add("consistency.part-file", Severity.ERROR, f"parts.json lists {pid} in {f}, which"
                " was not found or not reviewed", f, pid)
            continue
        ids = [p.part for p in fr.parts]
        if ids != [pid]:
            add("consistency.part-file", Severity.ERROR, f"{f} holds parts {ids}; parts.json says"
                f" one part {pid}", f, pid)
        elif not kerf_offset and "area_mm2" in t:
            area = fr.parts[0].area_mm2
            if abs(area - t["area_mm2"]) > max(0.5, 1e-3 * t["area_mm2"]):
                add("consistency.area", Severity.WARNING, f"area {area:.2f} mm² in the file,"
                    f" {t['area_mm2']:.2f} mm² in parts.json", f, pid, area, t["area_mm2"], "mm²")
    sheets = parts.get("sheets") or []
    if sheets:
        on_sheets: Counter = Counter()
        for s in sheets:
            f = rel(root / s["file"])
            fr = by_file.get(f)
            want = Counter(p[0] for p in s.get("placements", []))
            if fr is None:
                add("consistency.sheet", Severity.ERROR, f"parts.json lists sheet {f}, which was"
                    " not found", f)
                continue
            got = Counter(p.part for p in fr.parts)
            on_sheets += got
            for pid in sorted(set(want) | set(got)):
                if want[pid] != got[pid]:
                    add("consistency.sheet", Severity.ERROR, f"{got[pid]} x {pid} on the sheet,"
                        f" {want[pid]} in parts.json", f, pid, got[pid], want[pid])
        for pid in sorted(set(types) | set(on_sheets)):
            q = types[pid]["quantity"] if pid in types else 0
            if on_sheets[pid] != q:
                add("consistency.quantity", Severity.ERROR, f"{on_sheets[pid]} x {pid} on the"
                    f" sheets, quantity {q} in parts.json", rel(root / "parts.json"), pid,
                    on_sheets[pid], q)
    bom_path = root / "bom.json"
    if bom_path.is_file():
        try:
            bom = _bom_quantities(json.loads(bom_path.read_text(encoding="utf-8")))
        except (OSError, ValueError):
            add("consistency.bom", Severity.ERROR, "bom.json is not valid JSON", rel(bom_path))
            bom = {}
        for pid in sorted(set(types) & set(bom) | (set(types) - set(bom) if bom else set())):
            q = types[pid]["quantity"]
            if bom.get(pid) != q:
                add("consistency.bom", Severity.ERROR, f"bom.json has {bom.get(pid, 0)} x {pid},"
                    f" parts.json {q}", rel(bom_path), pid, bom.get(pid, 0), q)
    return out


REVIEW_SKIP_DIRS = ("review", "preview")


def find_dxf(target: Path) -> list[Path]:
    """The DXF files of a folder (not its review/ or preview/ pictures), sorted; or the file."""
    if target.is_dir():
        return sorted(p for p in target.rglob("*") if p.suffix.lower() == ".dxf" and p.is_file()
                      and not set(p.relative_to(target).parts[:-1]) & set(REVIEW_SKIP_DIRS))
    return [target]


def _output_spec(target: Path) -> Path | None:
    """The ``spec.json`` of the fabgen output holding ``target`` (a file or a folder in it, at
    any depth up to four levels: ``out/x/sheets`` finds ``out/x/spec.json``), or None."""
    here = target if target.is_dir() else target.parent
    for folder in [here, *list(here.parents)[:4]]:
        spec = folder / "spec.json"
        if spec.is_file():
            return spec
    return None


def review_paths(targets: Iterable[str | Path], rules: ReviewRules | None = None, *,
                 relative: bool = False, fast: bool = False) -> Review:
    """Review files and output folders. Folders: every DXF in them and the consistency checks.

    rules : None reads ``spec.json`` of the (first) folder given, else the defaults
    relative : name the files of a folder relative to it (``parts/RU1_mm.dxf``)
    fast : read plain ASCII files with the streaming reader (:func:`fabgen.io.dxf_entities.
        read_entities`), for the files ``generate`` has just written
    Raises InputFileError for a missing or unreadable file (exit 2).
    """
    import json

    from fabgen.errors import InputFileError

    targets = [Path(t) for t in targets]
    for t in targets:
        if not t.exists():
            raise InputFileError(f"{t}: no such file or folder")
        if not (t.is_dir() or t.is_file()):  # a FIFO or a device would block or never end
            raise InputFileError(f"{t}: not a regular file or a folder")
    if rules is None:
        rules = ReviewRules.from_spec_dict({}, source="defaults")
        for t in targets:
            spec = _output_spec(t)
            if spec is not None:
                shown = spec.as_posix()
                if relative and t.is_dir() and spec.is_relative_to(t):
                    shown = spec.relative_to(t).as_posix()
                try:
                    data = json.loads(spec.read_text("utf-8"))
                    rules = ReviewRules.from_spec_dict(data, source=shown)
                except (ValueError, AttributeError, TypeError):
                    raise InputFileError(f"{spec}: not a fabgen spec.json") from None
                break
    found = [(t, find_dxf(t)) for t in targets]
    for _, paths in found:
        for path in paths:
            if not path.is_file():
                raise InputFileError(f"{path}: not a regular file (a FIFO or a device named"
                                     " .dxf); fabgen reads only regular files")
    drawings = iter(read_all([p for _, paths in found for p in paths], fast=fast))
    files: list[FileReview] = []
    findings: list[Finding] = []
    known: dict = {}
    for t, paths in found:
        def rel(p: Path, t=t) -> str:
            return p.relative_to(t).as_posix() if relative and t.is_dir() else p.as_posix()

        flexures = _recorded_flexures(t)
        for path in paths:
            fr = review_drawing(next(drawings), rules, name=rel(path), known=known,
                                flexures=flexures)
            files.append(fr)
            findings.extend(fr.findings)
        if t.is_dir():
            findings.extend(check_consistency(t, files, rel=rel))
    return Review(files=tuple(files), findings=tuple(findings), rules=rules)


def _recorded_flexures(target: Path) -> dict:
    """{part id: flexure boxes} from the parts.json of an output folder (of ``target``'s own
    output when it is a folder inside one); {} where there is none or it is not fabgen's."""
    import json

    folder = target if target.is_dir() else target.parent
    for f in (folder, *folder.parents[:3]):
        record = f / "parts.json"
        if record.is_file():
            try:
                types = json.loads(record.read_text("utf-8")).get("types", [])
                return {str(t["id"]): [list(map(float, b)) for b in t.get("flexures", [])]
                        for t in types if t.get("flexures")}
            except (ValueError, AttributeError, TypeError, KeyError):
                return {}  # the consistency check names a parts.json that is not fabgen's
    return {}


#: files read in one process below this count (a child's start costs more than it saves)
PARALLEL_READ_FILES = 6


def _read_each(paths: list[Path], fast: bool = False) -> list[tuple[bool, object]]:
    """(True, drawing) or (False, the error) per path, in order."""
    from fabgen.io.dxf_entities import read_entities

    out = []
    for path in paths:
        try:
            out.append((True, read_entities(path, fast=fast)))
        except Exception as exc:  # noqa: BLE001 - raised by the caller, in the files' order
            out.append((False, exc))
    return out


def read_all(paths: list[Path], fast: bool = False) -> list:
    """Every file read back (:func:`fabgen.io.dxf_entities.read_entities`), in order: half of
    them in a forked child where there are enough files and cores (with ezdxf: the streaming
    reader, ``fast``, reads them in this process faster than a child starts). The first file
    that cannot be read (in this order) raises its error, whichever process read it."""
    import os

    if fast or len(paths) < PARALLEL_READ_FILES or (os.cpu_count() or 1) < 2:
        results = _read_each(paths, fast)
    else:
        import ezdxf  # noqa: F401 - imported once, before the fork, not in both processes

        from fabgen.isolated import start_isolated

        with start_isolated(_read_each, paths[1::2]) as other:
            mine = _read_each(paths[::2])
            theirs = other.result()
        results = [None] * len(paths)
        results[::2], results[1::2] = mine, theirs
    for ok, value in results:
        if not ok:
            raise value
    return [value for _, value in results]
