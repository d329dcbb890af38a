"""The Kapton skin: one strip per rib, unrolled from the surface it lies on, with its pin holes.

The paper (Manufacturing): strips parallel to the ribs, set halfway out of phase so each strip's
centre lands on a rib, layered one set below the other, held by two-leg retaining pins through
hole patterns and, at the tail, by the rib's detent through holes in the strip.

Choices made here (all lengths in mm, in the wing frame of :mod:`fabgen.wing`):

* **One strip per rib**, centred on it, ``pitch + skin.overlap_mm`` wide plus the small twist
  allowance below; the root and tip strips end flush with the wing (y = 0 and y = span).
  Strips alternate: even ribs (the root's first) in the **lower layer**, on the frame (the parts
  fill the airfoil less one film thickness), odd ribs in the **upper layer**, on the lower strips'
  outer faces (the airfoil). Each strip is unrolled on its *mid-surface* (the film's neutral
  surface): the airfoil offset by ``-t/2`` (lower layer) or ``+t/2`` (upper), mitred, trimmed at
  the trailing edge station x = chord.
* **Wrap and split**: a strip starts at the trailing edge on the lower surface, runs forward,
  round the leading edge and aft over the upper surface to the trailing edge: one piece, split
  at the trailing edge, because that is where the paper's detent and hook hold the ends (the
  rib's tail has a detent nub on each half, :class:`~fabgen.joints.JointKind.SKIN_DETENT`), and
  so that no seam sits at the leading edge, where the flow attaches. Each end has a detent hole
  over its half's nub; the upper end runs on past the trailing edge as the **hook end**, a
  tongue that folds round the trailing edge and reaches the lower nub with a hole of its own, so
  the nub holds the strip's small free end there with the lower end.
* **Splices**: a strip longer than the film sheet (less its margins) is cut in pieces that
  lap ``skin.splice_lap_mm`` over a pin site, the lap centred on it, so one pin goes through
  both pieces' hole pairs. The splice sites are the fewest that fit the sheet, on the lower
  surface and aft of the nose where they can (the pressure side presses a lap onto the frame;
  the suction side would lift it), the longest piece as short as it can be. Each piece laps
  over the piece before it along the wrap: the one nearer the leading edge lies outside, so on
  the lower surface its edge faces aft, downstream. A strip that cannot be pieced (pin sites
  further apart than the sheet) is a SpecError naming ``skin.sheet_length_mm``.
* **Pin holes**: at every pin site of the strip's rib (the rib's ``SKIN_PIN`` joint records), a
  hole pair whose legs straddle the rib: centre distance ``skin.pin_leg_spacing_mm`` (default
  rib sheet thickness + pin diameter: the legs grip the rib's faces), holes of the pin diameter
  (nominal; the laser's kerf gives the clearance).
* **Slide under twist.** The wing twists about the torque-tube axis, linearly from the root to
  ``requirements.target_twist_deg`` at the tip (rate theta' = twist / span). A section turns
  rigidly, so a strip pinned only on its own rib follows that rib: on the rib's line (v = 0) the
  slide is **zero**. Off it the twisted surface shears under the (unshearable) film: the film at
  spanwise offset v slides along the strip by ``theta' |p(u)| |v|``, p the distance from the
  twist axis to the surface's tangent line. A hole at offset v is slotted by that slide each way
  where the lengthening is at least the laser kerf, else drawn round (the leg holes reach
  1.46 mm off the rib where p is 10-20 mm: 0.008 mm on dmw-2017, all round). Neighbouring strips
  slide over each other by ``theta' P |p|`` at their seams (no holes there; 0.72 mm at the
  nose on dmw-2017), the strip edges over the frame by ``theta' |p| W / 2``.
* **Twist allowance**: on the twisted surface the spanwise line across a strip is longer by the
  factor ``k = sqrt(1 + (theta' q)^2)`` (q the distance along the tangent from the axis' foot),
  so the width gets ``(pitch + overlap) (k_max - 1)`` more, and the overlap holds at the target
  twist too.

Laser design rules (FABRICATION.md section 2): hole-to-hole and hole-to-edge at least
``skin.min_web_mm``, no feature below ``skin.laser_kerf_mm``; a spec that breaks them is a
:class:`~fabgen.errors.SpecError` naming the field. Geometry only: files are written by
:mod:`fabgen.stages.skin` through :mod:`fabgen.io.laser_dxf`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from fabgen.errors import GeometryError, SpecError
from fabgen.joints import JointKind, JointSet
from fabgen.parts.flat import bulge_ring_area, flatten_bulge_ring
from fabgen.stacks import detent_clearance_mm
from fabgen.wing import WingGeometry

LOWER, UPPER = 0, 1
LAYER_NAMES = ("lower", "upper")
#: fillet radius at the tongue's root, in units of the minimum web [-]
TONGUE_ROOT_FILLET = 1.0
#: quantum of the twist allowance added to a strip's width [mm]
ALLOWANCE_STEP_MM = 0.01
#: free band along the film sheet's edges (tape or vacuum hold-down) [mm]
FILM_MARGIN_MM = 5.0
#: most pieces one strip is cut in
MAX_PIECES = 4
#: splice sites ahead of this fraction of the chord from the leading edge are avoided [-]
SPLICE_NOSE_FRACTION = 0.15


# ------------------------------------------------------------------------------ layer curves


@dataclass(frozen=True, slots=True, kw_only=True)
class LayerCurve:
    """A layer's mid-surface section, as one path from the trailing edge along the lower surface,
    round the leading edge and along the upper surface back to the trailing edge.

    layer : LOWER or UPPER; offset_mm : signed offset from the airfoil (-t/2 or +t/2) [mm]
    xz : (n, 2) float64 [mm] path points; s : (n,) float64 [mm] cumulative arc length
    s_le : arc length at the leading edge (end of the lower branch) [mm]
    """

    layer: int
    offset_mm: float
    xz: np.ndarray
    s: np.ndarray
    s_le: float

    @property
    def length_mm(self) -> float:
        return float(self.s[-1])

    def at(self, u_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(k, 2) points and (k, 2) unit tangents at arc lengths u [mm] (clamped to the path)."""
        u = np.clip(np.asarray(u_mm, dtype=np.float64), 0.0, self.s[-1])
        i = np.clip(np.searchsorted(self.s, u, side="right") - 1, 0, len(self.s) - 2)
        seg = self.xz[i + 1] - self.xz[i]
        ds = self.s[i + 1] - self.s[i]
        f = ((u - self.s[i]) / ds)[:, None]
        return self.xz[i] + f * seg, seg / ds[:, None]

    def project(self, xz: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """(k,) arc length [mm] of the nearest path point to each (x, z) on its branch
        (``upper`` (k,) bool: the upper branch, else the lower)."""
        q = np.asarray(xz, dtype=np.float64).reshape(-1, 2)
        a, b = self.xz[:-1], self.xz[1:]
        d = b - a
        l2 = np.einsum("ij,ij->i", d, d)
        t = np.clip(np.einsum("kij,ij->ki", q[:, None, :] - a[None], d) / l2, 0.0, 1.0)
        foot = a[None] + t[..., None] * d[None]
        dist = np.linalg.norm(q[:, None, :] - foot, axis=2)
        mid = 0.5 * (self.s[:-1] + self.s[1:])
        on_upper = mid > self.s_le
        dist = np.where(on_upper[None, :] == np.asarray(upper)[:, None], dist, np.inf)
        j = np.argmin(dist, axis=1)
        return self.s[j] + t[np.arange(len(q)), j] * np.sqrt(l2[j])


def layer_curve(wing: WingGeometry, layer: int) -> LayerCurve:
    """The mid-surface path of ``layer``: the airfoil offset by -t/2 (lower) or +t/2 (upper),
    mitred (the film's two ends meet at the trailing edge, they do not wrap it) and trimmed at
    the airfoil's trailing-edge station."""
    t = wing.spec.skin.thickness_mm
    off = -t / 2 if layer == LOWER else t / 2
    poly = wing.airfoil.polygon().buffer(off, join_style="mitre", mitre_limit=1e3)
    if poly.geom_type != "Polygon" or poly.is_empty:
        raise GeometryError(f"skin: the {LAYER_NAMES[layer]} layer's surface is not one outline")
    x_te = wing.airfoil.x_max
    x0 = poly.bounds[0]
    poly = poly.intersection(shapely.box(x0 - 1.0, -1e5, x_te, 1e5))
    ring = np.asarray(shapely.orient_polygons(poly, exterior_cw=True).exterior.coords)[:-1]
    # clockwise in (x, z): from the leading edge over the top; start at the trailing edge's
    # lower corner so the path runs TE -> lower -> LE -> upper -> TE
    at_te = np.flatnonzero(ring[:, 0] >= x_te - 1e-9)
    if len(at_te) == 0:  # a sharp trailing edge ahead of x = chord: one corner
        at_te = np.array([int(np.argmax(ring[:, 0]))])
    i_le = int(np.argmin(ring[:, 0]))
    lower_te = int(at_te[np.argmin(ring[at_te, 1])])
    upper_te = int(at_te[np.argmax(ring[at_te, 1])])
    # clockwise in (x, z) with z up: from the lower TE corner forward along the lower
    # surface, round the leading edge and aft over the upper surface
    ring = np.roll(ring, -lower_te, axis=0)
    i_le = (i_le - lower_te) % len(ring)
    i_up = (upper_te - lower_te) % len(ring)
    if i_up == 0:
        i_up = len(ring)
    ring = np.vstack([ring, ring[:1]])
    if not 0 < i_le < i_up:
        raise GeometryError("skin: could not order the layer outline from the trailing edge")
    path = ring[: i_up + 1]
    seg = np.hypot(*np.diff(path, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-9])
    path = path[keep]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    s_le = float(s[np.argmin(path[:, 0])])
    for a in (path, s):
        a.setflags(write=False)
    return LayerCurve(layer=layer, offset_mm=off, xz=path, s=s, s_le=s_le)


# ------------------------------------------------------------------------------ strips


@dataclass(frozen=True, slots=True, kw_only=True)
class StripType:
    """One cut strip shape, in its own flat frame: u along the strip [mm] from its lower
    (trailing-edge) end, v across it [mm], v = 0 on the rib.

    type_id : ``"S01"`` ...; layer : LOWER / UPPER; quantity : strips (pieces) of this type
    v_min_mm, v_max_mm : the strip's edges; body_mm : the unrolled section it covers (its
    layer's arc length for a whole strip); tongue_mm : the hook end's length past the upper
    end (0 on a piece that does not reach it)
    u_start_mm : the section arc length of its u = 0 (0 for a whole strip or a first piece)
    piece, pieces : which piece of its strip it is (0-based) and how many there are
    shared_pins : pin sites it shares with the piece before it (the splice's: 0 or 1)
    outline : (n, 3) float64 closed ring x = u, y = v, bulge [mm] (counter-clockwise)
    holes : tuple of (k, 3) closed bulge rings, clockwise (slots and detent holes)
    circles : (m, 3) float64 [mm] round holes cx, cy, r
    pin_u_mm : (p,) u of each pin site's hole pair; detent_u_mm : (k,) u of its detent holes
        (a whole strip: the lower end's, the upper end's and the tongue's)
    area_mm2 : film area as cut (holes removed) [mm^2]
    """

    type_id: str
    layer: int
    quantity: int
    v_min_mm: float
    v_max_mm: float
    body_mm: float
    tongue_mm: float
    outline: np.ndarray
    holes: tuple[np.ndarray, ...]
    circles: np.ndarray
    pin_u_mm: np.ndarray
    detent_u_mm: np.ndarray
    area_mm2: float
    u_start_mm: float = 0.0
    piece: int = 0
    pieces: int = 1
    shared_pins: int = 0

    @property
    def length_mm(self) -> float:
        """Overall length: body + hook end [mm]."""
        return self.body_mm + self.tongue_mm

    @property
    def width_mm(self) -> float:
        return self.v_max_mm - self.v_min_mm

    @property
    def n_holes(self) -> int:
        return len(self.circles) + len(self.holes)

    def polygon(self, tolerance_mm: float = 0.01) -> Polygon:
        """The cut film as a shapely polygon [mm] (arcs flattened to ``tolerance_mm``)."""
        from fabgen.parts.flat import circle_points

        rings = [flatten_bulge_ring(h, tolerance_mm) for h in self.holes]
        rings += [circle_points(cx, cy, r, tolerance_mm)[::-1] for cx, cy, r in self.circles]
        return Polygon(flatten_bulge_ring(self.outline, tolerance_mm), rings)


@dataclass(frozen=True, slots=True, kw_only=True)
class Strip:
    """One strip (or one piece of a spliced strip) on the wing: its rib (index, y [mm]), its
    type, whether it is the type's mirror image (v -> -v, the film turned over) and which piece
    of how many it is."""

    rib: int
    y_rib_mm: float
    type_id: str
    mirrored: bool
    piece: int = 0
    pieces: int = 1

    @property
    def name(self) -> str:
        """Its instance name: ``skin@03``, or ``skin@03.1``, ``skin@03.2`` for the pieces of a
        spliced strip (from the lower trailing edge)."""
        return f"skin@{self.rib:02d}" + (f".{self.piece + 1}" if self.pieces > 1 else "")


@dataclass(frozen=True, slots=True, kw_only=True)
class Skin:
    """Every strip of a wing, its types and the numbers the checks and reports need.

    curves : the LOWER and UPPER layer curves; twist_rate_rad_mm : theta' at the target twist
    axis_xz_mm : the twist axis (torque-tube axis) in the section [mm]
    leg_spacing_mm : centre distance of a pin's leg holes; pin_diameter_mm
    width_mm : nominal strip width (pitch + overlap + twist allowance); allowance_mm
    pin_slide_max_mm : the largest slide at a hole at the target twist [mm]; slotted : whether
        any hole is slotted; edge_slide_max_mm : the slide at the strip edges [mm]
    seam_slide_max_mm : neighbouring strips' relative slide at their seams [mm]
    film_strain_max : the in-plane strain the film would need to follow the twisted surface at
        its edges without sliding (where the section curves) [-]
    """

    types: tuple[StripType, ...]
    strips: tuple[Strip, ...]
    curves: tuple[LayerCurve, LayerCurve]
    twist_rate_rad_mm: float
    axis_xz_mm: tuple[float, float]
    leg_spacing_mm: float
    pin_diameter_mm: float
    width_mm: float
    allowance_mm: float
    pin_slide_max_mm: float
    slotted: bool
    edge_slide_max_mm: float
    seam_slide_max_mm: float
    film_strain_max: float
    thickness_mm: float
    density_kg_m3: float
    span_mm: float
    target_twist_deg: float

    def by_id(self) -> dict[str, StripType]:
        return {t.type_id: t for t in self.types}

    @property
    def n_pin_holes(self) -> int:
        """Holes cut for pin legs (a splice's pin goes through two pieces: four holes)."""
        by = self.by_id()
        return int(sum(len(by[s.type_id].pin_u_mm) * 2 for s in self.strips))

    @property
    def n_pins(self) -> int:
        """Retaining pins: one per pin site."""
        by = self.by_id()
        return int(sum(len(by[s.type_id].pin_u_mm) - by[s.type_id].shared_pins
                       for s in self.strips))

    @property
    def spliced(self) -> bool:
        return any(s.pieces > 1 for s in self.strips)

    @property
    def area_mm2(self) -> float:
        by = self.by_id()
        return float(sum(by[s.type_id].area_mm2 for s in self.strips))

    @property
    def mass_kg(self) -> float:
        """Film mass as cut [kg]: area x thickness x density."""
        return self.area_mm2 * self.thickness_mm * 1e-9 * self.density_kg_m3


def _geometry_terms(curve: LayerCurve, u: np.ndarray, axis: np.ndarray):
    """(p, q) at arc lengths u [mm]: the twist axis' distance to the tangent line (signed) and
    along it [mm]."""
    c, tan = curve.at(u)
    r = c - axis
    return r[:, 0] * tan[:, 1] - r[:, 1] * tan[:, 0], np.einsum("ij,ij->i", r, tan)


def twist_rate_rad_mm(wing: WingGeometry, twist_deg: float | None = None) -> float:
    """theta' [rad/mm]: the (target) tip twist spread linearly over the half span."""
    deg = wing.spec.requirements.target_twist_deg if twist_deg is None else twist_deg
    return math.radians(deg) / wing.grid.span_mm


def default_leg_spacing_mm(spec) -> float:
    """A pin's leg spacing by default [mm]: the rib, the pin and the tolerances of both (the
    sheet's thickness, the laser's holes): the legs clear the thickest rib."""
    sk = spec.skin
    return (spec.structure.sheet_thickness_mm + sk.pin_diameter_mm
            + spec.structure.sheet_thickness_tolerance_mm + sk.laser_tolerance_mm)


def leg_spacing_mm(wing: WingGeometry) -> float:
    """Centre distance of a pin's two leg holes [mm] (checked: the legs straddle the rib)."""
    sk, t_rib = wing.spec.skin, wing.spec.structure.sheet_thickness_mm
    s = sk.pin_leg_spacing_mm if sk.pin_leg_spacing_mm is not None \
        else default_leg_spacing_mm(wing.spec)
    if s < t_rib + sk.pin_diameter_mm - 1e-9:
        raise SpecError(f"skin.pin_leg_spacing_mm = {s:g}: the pin's legs must straddle the"
                        f" {t_rib:g} mm rib; must be >= {t_rib + sk.pin_diameter_mm:g}"
                        " (structure.sheet_thickness_mm + skin.pin_diameter_mm)")
    return float(s)


def _stadia(u: np.ndarray, v: np.ndarray, length: np.ndarray, width: float) -> np.ndarray:
    """(k, 4, 3) slots along u, clockwise bulge rings [mm] (round ends of diameter ``width``)."""
    h, r = (np.asarray(length) - width) / 2, width / 2
    x = np.stack([u + h, u - h, u - h, u + h], axis=1)
    y = np.stack([v - r, v - r, v + r, v + r], axis=1)
    return np.stack([x, y, np.broadcast_to([0.0, -1.0, 0.0, -1.0], x.shape)], axis=2)


def _rects(u: np.ndarray, v: np.ndarray, length: np.ndarray, width: float) -> np.ndarray:
    """(k, 4, 3) rectangular holes, clockwise bulge rings [mm]."""
    a, b = np.asarray(length) / 2, width / 2
    x = np.stack([u - a, u - a, u + a, u + a], axis=1)
    y = np.stack([v - b, v + b, v + b, v - b], axis=1)
    return np.stack([x, y, np.zeros_like(x)], axis=2)


def _outline(body: float, v_min: float, v_max: float, tongue: float, w_t: float,
             r_f: float) -> np.ndarray:
    """The strip's counter-clockwise outline: the body [0, body] x [v_min, v_max] and the tongue
    (width w_t, round tip) past u = body, filleted (r_f) at its root [mm, bulge]; a piece
    without the tongue is the body's rectangle."""
    if tongue <= 0:
        return np.array([[0.0, v_min, 0.0], [body, v_min, 0.0], [body, v_max, 0.0],
                         [0.0, v_max, 0.0]])
    b90 = math.tan(math.pi / 8)
    h = w_t / 2
    tip = body + tongue - h
    return np.array([
        [0.0, v_min, 0.0], [body, v_min, 0.0], [body, -h - r_f, -b90],
        [body + r_f, -h, 0.0], [tip, -h, 1.0], [tip, h, 0.0], [body + r_f, h, -b90],
        [body, h + r_f, 0.0], [body, v_max, 0.0], [0.0, v_max, 0.0]])


def splice_sites(u_pin: np.ndarray, ok: np.ndarray, worse: np.ndarray, length_mm: float,
                 usable_mm: float, lap_mm: float) -> tuple[np.ndarray, float]:
    """Where to cut a strip ``length_mm`` long (body and hook end) into pieces no longer than
    ``usable_mm``, each splice a lap ``lap_mm`` long centred on a pin site.

    u_pin : (p,) the pin sites' arc lengths [mm]; ok : (p,) bool, the sites a lap may sit on
    (clear of the detents and of the other holes); worse : (p,) int, how much a site is to be
    avoided (2: the upper surface, 1: the nose, 0: neither). The fewest pieces win, then the
    least ``worse`` summed over the sites, then the shortest longest piece.
    Returns (the chosen sites' arc lengths [mm] (k,), sorted, empty for one piece; the longest
    piece [mm]); ``(None, shortest longest piece over MAX_PIECES pieces)`` when nothing fits.
    """
    if length_mm <= usable_mm:
        return np.empty(0), float(length_mm)
    sites = np.flatnonzero(ok)
    best_long = math.inf
    for k in range(1, MAX_PIECES):
        combos = np.array(list(itertools.combinations(sites, k)), dtype=np.int64).reshape(-1, k)
        if len(combos) == 0:
            break
        cut = u_pin[combos]
        edges = np.column_stack([np.zeros(len(cut)), cut, np.full(len(cut), length_mm)])
        pieces = np.diff(edges, axis=1) + lap_mm
        pieces[:, [0, -1]] -= lap_mm / 2
        longest = pieces.max(axis=1)
        best_long = min(best_long, float(longest.min()))
        fits = longest <= usable_mm
        if fits.any():
            score = worse[combos].sum(axis=1)
            i = np.flatnonzero(fits)
            i = i[np.lexsort((longest[i], score[i]))[0]]
            return np.sort(cut[i]), float(longest[i])
    return None, best_long


def _splices(c: LayerCurve, u_pin: np.ndarray, pin_xyz: np.ndarray, up_pin: np.ndarray,
             det_u: np.ndarray, det_l: np.ndarray, length_mm: float, wing: WingGeometry,
             rib: int, refuse: bool = True) -> np.ndarray:
    """The splice sites [mm] (arc lengths, sorted; empty when the strip fits the film sheet) of
    a strip ``length_mm`` long (body and hook end) with pin sites at ``u_pin`` (sorted) and
    detent holes at ``det_u`` (lengths ``det_l``): :func:`splice_sites` over the sites whose
    lap keeps the laser's web from every other hole; a SpecError when none fits (``refuse``;
    else one piece)."""
    sk = wing.spec.skin
    usable = sk.sheet_length_mm - 2 * FILM_MARGIN_MM
    lap, web, d = sk.splice_lap_mm, sk.min_web_mm, sk.pin_diameter_mm
    order = np.argsort(c.project(pin_xyz[:, [0, 2]], up_pin))
    x_pin = pin_xyz[order, 0]
    upper = np.asarray(up_pin)[order]
    # a lap's ends (u +- lap / 2) stay a web clear of the other pin holes and the detents
    ends = u_pin[:, None] + np.array([-lap / 2, lap / 2])[None, :]
    gap_pins = np.abs(ends[:, :, None] - u_pin[None, None, :]) - d / 2
    gap_dets = np.abs(ends[:, :, None] - det_u[None, None, :]) - det_l[None, None, :] / 2
    ok = (gap_pins.min(axis=(1, 2)) >= web) & (gap_dets.min(axis=(1, 2)) >= web)
    ok &= (ends[:, 0] > web) & (ends[:, 1] < c.length_mm - web)
    x_le, chord = wing.airfoil.x_min, wing.airfoil.x_max - wing.airfoil.x_min
    worse = np.where(upper, 2, np.where(x_pin < x_le + SPLICE_NOSE_FRACTION * chord, 1, 0))
    cuts, longest = splice_sites(u_pin, ok, worse, length_mm, usable, lap)
    if cuts is None and not refuse:
        return np.empty(0)
    if cuts is None:
        need = longest + 2 * FILM_MARGIN_MM
        raise SpecError(f"skin.sheet_length_mm = {sk.sheet_length_mm:g}: rib {rib}'s strip is"
                        f" {length_mm:.1f} mm long and cannot be spliced at its pin sites into"
                        f" {MAX_PIECES} pieces that fit; use sheet_length_mm >= {need:.1f}"
                        f" ({FILM_MARGIN_MM:g} mm margins) or a smaller chord")
    return cuts


def build_skin(wing: WingGeometry, joints: JointSet, *, check_rules: bool = True) -> Skin:
    """Every strip of the wing from its ribs' pin sites and detents (vectorised per rib).

    check_rules : apply the laser design rules (raise SpecError naming the field)
    """
    spec = wing.spec
    sk, grid = spec.skin, wing.grid
    P, n = grid.pitch_mm, grid.n_span
    t_rib = spec.structure.sheet_thickness_mm
    web, kerf, d_pin = sk.min_web_mm, sk.laser_kerf_mm, sk.pin_diameter_mm
    if check_rules and d_pin < kerf:
        raise SpecError(f"skin.pin_diameter_mm = {d_pin:g}: below the laser kerf"
                        f" (skin.laser_kerf_mm = {kerf:g})")
    s_leg = leg_spacing_mm(wing)
    lap = sk.splice_lap_mm
    if check_rules and lap < d_pin + 2 * web:
        raise SpecError(f"skin.splice_lap_mm = {lap:g}: the splice's pin holes need a web each"
                        f" side; must be >= {d_pin + 2 * web:g} (skin.pin_diameter_mm + 2 x"
                        " skin.min_web_mm)")
    curves = (layer_curve(wing, LOWER), layer_curve(wing, UPPER))
    axis = np.array([grid.tube_axis_x_mm, grid.tube_axis_z_mm])
    rate = twist_rate_rad_mm(wing)

    # twist allowance on the width, from the spanwise stretch of the twisted surface
    k_max = 1.0
    for c in curves:
        _, q = _geometry_terms(c, c.s, axis)
        k_max = max(k_max, float(np.sqrt(1 + (rate * q) ** 2).max()))
    w0 = P + sk.overlap_mm
    allowance = math.ceil(w0 * (k_max - 1) / ALLOWANCE_STEP_MM - 1e-9) * ALLOWANCE_STEP_MM
    width = w0 + allowance

    # pin sites and detents per rib (both halves), projected onto each layer
    pins = joints.of_kind(JointKind.SKIN_PIN)
    dets = joints.of_kind(JointKind.SKIN_DETENT)
    rib_of = np.array([inst.index for inst in joints.instances], dtype=np.int64)
    sz = joints.sizes
    d_clear = detent_clearance_mm(wing.spec)  # the detent hole round the nub, a side
    w_t = t_rib + 2 * d_clear + 2 * web  # the tongue: the detent hole and a web each side
    r_f = TONGUE_ROOT_FILLET * web
    groups: dict[tuple, list[tuple[int, bool]]] = {}
    shapes: dict[tuple, dict] = {}
    edge_slide = seam_slide = strain = pin_slide = 0.0
    slotted = False
    for j in range(n):
        layer = LOWER if j % 2 == 0 else UPPER
        c = curves[layer]
        v_min = -P / 2 if j == 0 else -width / 2
        v_max = P / 2 if j == n - 1 else width / 2
        rows = pins[rib_of[joints.parts[pins, 0]] == j]
        drows = dets[rib_of[joints.parts[dets, 0]] == j]
        if len(drows) != 2 or len(rows) == 0:
            raise GeometryError(f"skin: rib {j} has {len(drows)} detents and {len(rows)} pin"
                                " sites; a strip needs one detent on each half and pins")
        up_pin = joints.sign[rows] > 0
        u_pin = np.sort(c.project(joints.position_mm[rows][:, [0, 2]], up_pin))
        d_up = joints.sign[drows] > 0
        dpos = joints.position_mm[drows]
        x_d = dpos[:, 0]
        ends = np.concatenate([np.column_stack([x_d - sz.detent_w / 2, dpos[:, 2]]),
                               np.column_stack([x_d + sz.detent_w / 2, dpos[:, 2]])])
        u_ends = c.project(ends, np.concatenate([d_up, d_up])).reshape(2, -1)
        u_det = u_ends.mean(axis=0)
        l_det = np.abs(u_ends[1] - u_ends[0]) + 2 * d_clear
        lo, hi = int(np.flatnonzero(~d_up)[0]), int(np.flatnonzero(d_up)[0])
        body = c.length_mm
        # the tongue's hole meets the lower nub: folded back, it lies u_det[lo] from the TE
        det_u = np.array([u_det[lo], u_det[hi], body + u_det[lo]])
        det_l = np.array([l_det[lo], l_det[hi], l_det[lo]])
        # slides at the target twist: theta' |p| |v| (p at the hole's place on the section)
        u_geo = np.concatenate([u_pin, det_u[:2], [u_det[lo]]])
        p, _ = _geometry_terms(c, u_geo, axis)
        v_far = np.concatenate([np.full(len(u_pin), s_leg / 2 + d_pin / 2),
                                np.full(3, t_rib / 2)])
        slide = rate * np.abs(p) * v_far
        pin_slide = max(pin_slide, float(slide.max()))
        ps, _ = _geometry_terms(c, c.s, axis)
        edge_slide = max(edge_slide, float(rate * np.abs(ps).max() * width / 2))
        seam_slide = max(seam_slide, float(rate * P * np.abs(ps).max()))
        dp = np.abs(np.gradient(ps, c.s))
        strain = max(strain, float(rate * dp.max() * width / 2))
        grow = np.where(2 * slide >= kerf, 2 * slide, 0.0)
        slotted |= bool(np.any(grow > 0))
        g_pin, g_det = grow[:len(u_pin)], grow[len(u_pin):]
        tongue = u_det[lo] + (l_det[lo] + g_det[2]) / 2 + w_t / 2
        cuts = _splices(c, u_pin, joints.position_mm[rows], up_pin, det_u, det_l + g_det,
                        body + tongue, wing, rib=j, refuse=check_rules)
        key_m = (layer, round(-v_max, 6), round(-v_min, 6))
        key = (layer, round(v_min, 6), round(v_max, 6))
        mirrored = key_m < key and abs(v_min + v_max) > 1e-9
        key = key_m if mirrored else key
        bounds = np.concatenate([[0.0], cuts, [body]])
        n_pieces = len(cuts) + 1
        for k in range(n_pieces):
            a = bounds[k] - (lap / 2 if k > 0 else 0.0)
            b = bounds[k + 1] + (lap / 2 if k < n_pieces - 1 else 0.0)
            last = k == n_pieces - 1
            on = (u_pin >= a - 1e-9) & (u_pin <= b + 1e-9)
            on_det = (det_u >= a - 1e-9) & ((det_u <= b + 1e-9) | last)
            uu = np.repeat(u_pin[on] - a, 2)
            vv = np.tile([-s_leg / 2, s_leg / 2], int(on.sum()))
            gg = np.repeat(g_pin[on], 2)
            rnd = gg == 0
            circles = np.column_stack([uu[rnd], vv[rnd], np.full(int(rnd.sum()), d_pin / 2)])
            holes = list(_stadia(uu[~rnd], vv[~rnd], d_pin + gg[~rnd], d_pin)) \
                + list(_rects(det_u[on_det] - a, np.zeros(int(on_det.sum())),
                              (det_l + g_det)[on_det], t_rib + 2 * d_clear))
            pkey = (*key, k, n_pieces)
            shapes.setdefault(pkey, dict(layer=layer, v_min=key[1], v_max=key[2], body=b - a,
                                         tongue=tongue if last else 0.0, circles=circles,
                                         holes=holes, pin_u=u_pin[on] - a,
                                         det_u=det_u[on_det] - a, w_t=w_t, r_f=r_f,
                                         u_start=a, piece=k, pieces=n_pieces,
                                         shared=int(k > 0)))
            groups.setdefault(pkey, []).append((j, mirrored))

    types, strips = [], []
    for i, (key, members) in enumerate(sorted(groups.items(),
                                              key=lambda kv: (kv[1][0][0], kv[0][3]))):
        sh = shapes[key]
        outline = _outline(sh["body"], sh["v_min"], sh["v_max"], sh["tongue"], sh["w_t"],
                           sh["r_f"])
        circles = sh["circles"]
        area = bulge_ring_area(outline) + sum(bulge_ring_area(h) for h in sh["holes"]) \
            - math.pi * float(np.sum(circles[:, 2] ** 2))
        for a in (outline, circles, sh["pin_u"], sh["det_u"], *sh["holes"]):
            a.setflags(write=False)
        st = StripType(type_id=f"S{i + 1:02d}", layer=sh["layer"], quantity=len(members),
                       v_min_mm=sh["v_min"], v_max_mm=sh["v_max"], body_mm=sh["body"],
                       tongue_mm=sh["tongue"], outline=outline, holes=tuple(sh["holes"]),
                       circles=circles, pin_u_mm=sh["pin_u"], detent_u_mm=sh["det_u"],
                       area_mm2=float(area), u_start_mm=float(sh["u_start"]),
                       piece=sh["piece"], pieces=sh["pieces"], shared_pins=sh["shared"])
        if check_rules:
            check_laser_rules(st, wing)
        types.append(st)
        strips += [Strip(rib=j, y_rib_mm=float((j + 0.5) * P), type_id=st.type_id,
                         mirrored=m, piece=st.piece, pieces=st.pieces) for j, m in members]
    strips.sort(key=lambda s: (s.rib, s.piece))
    return Skin(types=tuple(types), strips=tuple(strips), curves=curves,
                twist_rate_rad_mm=rate, axis_xz_mm=(float(axis[0]), float(axis[1])),
                leg_spacing_mm=s_leg, pin_diameter_mm=d_pin, width_mm=width,
                allowance_mm=allowance, pin_slide_max_mm=pin_slide, slotted=slotted,
                edge_slide_max_mm=edge_slide, seam_slide_max_mm=seam_slide,
                film_strain_max=strain, thickness_mm=sk.thickness_mm,
                density_kg_m3=sk.density_kg_m3, span_mm=grid.span_mm,
                target_twist_deg=spec.requirements.target_twist_deg)


def check_laser_rules(st: StripType, wing: WingGeometry) -> None:
    """Hole-to-hole and hole-to-edge webs >= ``skin.min_web_mm``; a violation is a SpecError
    naming the field that sets the offending hole (pin holes: ``skin.pin_leg_spacing_mm``)."""
    sk = wing.spec.skin
    web = sk.min_web_mm
    tol = 0.01
    from fabgen.parts.flat import circle_points

    shell = Polygon(flatten_bulge_ring(st.outline, tol))
    geoms = [Polygon(circle_points(cx, cy, r, tol)) for cx, cy, r in st.circles]
    geoms += [Polygon(flatten_bulge_ring(h, tol)) for h in st.holes]
    kinds = ["pin"] * len(st.circles) + ["slot" if np.any(h[:, 2] != 0) else "detent"
                                         for h in st.holes]
    arr = np.array(geoms, dtype=object)
    to_edge = shapely.distance(arr, shell.exterior)
    inside = shapely.within(arr, shell)
    field = "skin.pin_leg_spacing_mm"
    for i in np.flatnonzero(~inside | (to_edge < web - tol)):  # chords sit inside arcs
        x, y = geoms[i].centroid.x, geoms[i].centroid.y
        name = field if kinds[i] != "detent" else "skin.min_web_mm"
        value = leg_spacing_mm(wing) if name == field else web
        raise SpecError(f"{name} = {value:g}: strip {st.type_id}'s {kinds[i]} hole at"
                        f" u = {x:.2f}, v = {y:.2f} mm is {max(float(to_edge[i]), 0):.3f} mm"
                        f" from the strip's edge; the laser rule needs >= skin.min_web_mm ="
                        f" {web:g} mm (a smaller leg spacing or a wider strip)")
    tree = shapely.STRtree(arr)
    a, b = tree.query(arr, predicate="dwithin", distance=web - tol)
    for i, k in zip(a, b):
        if i < k:
            gap = float(shapely.distance(arr[i], arr[k]))
            x, y = geoms[i].centroid.x, geoms[i].centroid.y
            pin_pair = kinds[i] != "detent" and kinds[k] != "detent" and abs(
                geoms[i].centroid.x - geoms[k].centroid.x) < 1e-6
            name = field if pin_pair else "skin.min_web_mm"
            value = leg_spacing_mm(wing) if pin_pair else web
            raise SpecError(f"{name} = {value:g}: strip {st.type_id}'s holes at u = {x:.2f},"
                            f" v = {y:.2f} mm leave {gap:.3f} mm of film between them; the"
                            f" laser rule needs >= skin.min_web_mm = {web:g} mm")


# ------------------------------------------------------------------------------ back on the wing


def wrap(skin: Skin, strip: Strip, u_mm: np.ndarray, v_mm: np.ndarray,
         twist_deg: float = 0.0) -> np.ndarray:
    """(k, 3) wing-frame points [mm] of strip points (u, v) (its type's flat frame) wrapped onto
    the wing twisted linearly to ``twist_deg`` at the tip.

    The film rides on its layer's mid-surface unsheared: a point at offset v sits at section
    arc length u_start + u - theta' p v (the slide) on the section at y_rib + v / k, turned by
    the twist there. The hook end (u > body on the piece that has it) lies folded back along
    the lower surface, one film thickness outside it.
    """
    st = skin.by_id()[strip.type_id]
    u = np.asarray(u_mm, dtype=np.float64).ravel()
    v = np.asarray(v_mm, dtype=np.float64).ravel() * (-1.0 if strip.mirrored else 1.0)
    tongue = (u > st.body_mm) & (st.tongue_mm > 0)
    return wrap_section(skin, st.layer, strip.y_rib_mm, np.where(tongue, u - st.body_mm,
                                                                  u + st.u_start_mm),
                        v, twist_deg, folded=tongue)


def wrap_section(skin: Skin, layer: int, y_rib_mm: float, sigma_mm: np.ndarray, v_mm: np.ndarray,
                 twist_deg: float = 0.0, folded: np.ndarray | bool = False) -> np.ndarray:
    """(k, 3) wing-frame points [mm] of film at section arc length sigma and wing-frame offset v
    from rib line y_rib on ``layer`` (:func:`wrap` without a strip's frame); ``folded``: the
    hook end, sigma measured back from the trailing edge, one film thickness outside."""
    c = skin.curves[layer]
    uu = np.asarray(sigma_mm, dtype=np.float64).ravel()
    v = np.asarray(v_mm, dtype=np.float64).ravel()
    tongue = np.broadcast_to(np.asarray(folded, dtype=bool), uu.shape)
    axis = np.asarray(skin.axis_xz_mm)
    rate = math.radians(twist_deg) / skin.span_mm
    p, q = _geometry_terms(c, uu, axis)
    sigma = uu - rate * p * v * np.where(tongue, -1.0, 1.0)
    pt, tan = c.at(sigma)
    normal = np.column_stack([-tan[:, 1], tan[:, 0]])  # outward: left of the clockwise path
    pt = pt + np.where(tongue, skin.thickness_mm, 0.0)[:, None] * normal
    y = y_rib_mm + v / np.sqrt(1 + (rate * q) ** 2)
    th = rate * y
    r = pt - axis
    cs, sn = np.cos(th), np.sin(th)
    x = axis[0] + cs * r[:, 0] - sn * r[:, 1]
    z = axis[1] + sn * r[:, 0] + cs * r[:, 1]
    return np.column_stack([x, y, z])


def rotate_sites(points_mm: np.ndarray, axis_xz: tuple[float, float], rate: float) -> np.ndarray:
    """(k, 3) wing-frame points turned with their sections by the twist rate x y [mm]."""
    pts = np.asarray(points_mm, dtype=np.float64)
    th = rate * pts[:, 1]
    rx, rz = pts[:, 0] - axis_xz[0], pts[:, 2] - axis_xz[1]
    return np.column_stack([axis_xz[0] + np.cos(th) * rx - np.sin(th) * rz, pts[:, 1],
                            axis_xz[1] + np.sin(th) * rx + np.cos(th) * rz])


def _hole_pairs(st: StripType) -> np.ndarray:
    """(p, 2) u, v-mid of each pin's hole pair in the type's frame [mm] (holes grouped by u)."""
    cen = [st.circles[:, :2]] + [np.array([[h[:, 0].mean(), h[:, 1].mean()]]) for h in st.holes
                                 if np.any(h[:, 2] != 0)]
    c = np.vstack(cen)
    u = np.round(c[:, 0], 6)
    keys, inv = np.unique(u, return_inverse=True)
    v_mid = np.bincount(inv, weights=c[:, 1]) / np.bincount(inv)
    return np.column_stack([keys, v_mid])


def _wing_edges(st: StripType, strip: Strip) -> tuple[float, float]:
    """The strip's edges as v offsets on the wing (towards the root, towards the tip) [mm]."""
    return (-st.v_max_mm, -st.v_min_mm) if strip.mirrored else (st.v_min_mm, st.v_max_mm)


def _normals(skin: Skin, strip: Strip, u: np.ndarray, v: np.ndarray, twist_deg: float,
             eps: float = 0.05) -> np.ndarray:
    """(k, 3) unit surface normals of the wrapped strip at (u, v) (type frame)."""
    sgn = -1.0 if strip.mirrored else 1.0
    du = wrap(skin, strip, u + eps, v, twist_deg) - wrap(skin, strip, u - eps, v, twist_deg)
    dv = wrap(skin, strip, u, v + sgn * eps, twist_deg) - wrap(skin, strip, u, v - sgn * eps,
                                                                 twist_deg)
    n = np.cross(du, dv)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def _to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """(k,) distance [mm] from each 3-D point to the polyline ``line`` (m, 3)."""
    a, d = line[:-1], np.diff(line, axis=0)
    l2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-30)
    t = np.clip(np.einsum("kij,ij->ki", points[:, None, :] - a[None], d) / l2, 0.0, 1.0)
    foot = a[None] + t[..., None] * d[None]
    return np.linalg.norm(points[:, None, :] - foot, axis=2).min(axis=1)


@dataclass(frozen=True, slots=True, kw_only=True)
class SkinCheck:
    """The strips wrapped back onto the wing at one twist.

    twist_deg : tip twist [deg]; pin_error_max_mm : largest distance, along the surface, from a
    pin hole pair's centre to its pin site [mm]; pin_sites / pin_pairs : counts matched;
    leg_clearance_min_mm : least room between a leg hole's edge and the rib's face [mm];
    overlap_min_mm : least spanwise overlap of neighbouring strips [mm]; step_max_mm /
    step_min_mm : height step between the layers' outer faces at the seams [mm]
    """

    twist_deg: float
    pin_error_max_mm: float
    pin_sites: int
    pin_pairs: int
    leg_clearance_min_mm: float
    overlap_min_mm: float
    step_max_mm: float
    step_min_mm: float


def check_skin(skin: Skin, joints: JointSet, wing: WingGeometry,
               twist_deg: float = 0.0) -> SkinCheck:
    """Wrap every strip back onto the wing twisted to ``twist_deg`` and measure: pin-hole pairs
    on their pin sites, leg holes beside the rib, overlap and step at every seam."""
    by = skin.by_id()
    rate = math.radians(twist_deg) / skin.span_mm
    pins = joints.of_kind(JointKind.SKIN_PIN)
    rib_of = np.array([inst.index for inst in joints.instances], dtype=np.int64)
    pin_rib = rib_of[joints.parts[pins, 0]]
    sites_all = rotate_sites(joints.position_mm[pins], skin.axis_xz_mm, rate)
    t_rib = wing.spec.structure.sheet_thickness_mm
    err = 0.0
    n_sites = n_pairs = 0
    leg_room = np.inf
    ribs = sorted({s.rib for s in skin.strips})
    for rib in ribs:
        sites = sites_all[pin_rib == rib]
        n_sites += len(sites)
        mids, normals = [], []
        for strip in (s for s in skin.strips if s.rib == rib):
            st = by[strip.type_id]
            pairs = _hole_pairs(st)
            sgn = -1.0 if strip.mirrored else 1.0
            n_pairs += len(pairs)
            mids.append(wrap(skin, strip, pairs[:, 0], pairs[:, 1], twist_deg))
            normals.append(_normals(skin, strip, pairs[:, 0], pairs[:, 1], twist_deg))
            for s in (-1.0, 1.0):
                legs = wrap(skin, strip, pairs[:, 0],
                            pairs[:, 1] + s * sgn * skin.leg_spacing_mm / 2, twist_deg)
                room = np.abs(legs[:, 1] - strip.y_rib_mm) - skin.pin_diameter_mm / 2 - t_rib / 2
                leg_room = min(leg_room, float(room.min()))
        mid, n = np.vstack(mids), np.vstack(normals)
        d = sites[:, None, :] - mid[None, :, :]
        dist = np.linalg.norm(d, axis=2)
        # every site has a pair over it, and every pair (a splice's two too) sits on a site
        for i_site, i_pair in ((np.arange(len(sites)), np.argmin(dist, axis=1)),
                               (np.argmin(dist, axis=0), np.arange(len(mid)))):
            dv = d[i_site, i_pair]
            tang = dv - np.einsum("ij,ij->i", dv, n[i_pair])[:, None] * n[i_pair]
            err = max(err, float(np.linalg.norm(tang, axis=1).max()))
    overlap, steps = np.inf, []
    # a spliced strip's pieces share their edges: the seams are the whole sections'
    whole = [next(s for s in skin.strips if s.rib == rib) for rib in ribs]
    for a, b in zip(whole[:-1], whole[1:]):
        sa, sb = by[a.type_id], by[b.type_id]
        ca, cb = skin.curves[sa.layer], skin.curves[sb.layer]
        # the surface on the layers' own points (dense round the nose), not the cut ends at
        # the trailing edge, which slide past each other by the slide there
        end = 2.0 + skin.seam_slide_max_mm
        u_a = ca.s[(ca.s > end) & (ca.s < ca.length_mm - end)]
        pa, _ = ca.at(u_a)
        u_b = cb.project(pa, u_a > ca.s_le)
        u_line = cb.s[(cb.s > end / 2) & (cb.s < cb.length_mm - end / 2)]
        edge_a = wrap_section(skin, sa.layer, a.y_rib_mm, u_a,
                              np.full_like(u_a, _wing_edges(sa, a)[1]), twist_deg)
        edge_b = wrap_section(skin, sb.layer, b.y_rib_mm, u_b,
                              np.full_like(u_b, _wing_edges(sb, b)[0]), twist_deg)
        overlap = min(overlap, float((edge_a[:, 1] - edge_b[:, 1]).min()))
        # the step: both films at the seam's middle station; each point of one to the other
        # film's section line there (the films slide along each other as the wing twists)
        half = (b.y_rib_mm - a.y_rib_mm) / 2
        pa3 = wrap_section(skin, sa.layer, a.y_rib_mm, u_a, np.full_like(u_a, half), twist_deg)
        pb3 = wrap_section(skin, sb.layer, b.y_rib_mm, u_line, np.full_like(u_line, -half),
                           twist_deg)
        steps.append(_to_polyline(pa3, pb3))
    st_all = np.concatenate(steps) if steps else np.zeros(1)
    return SkinCheck(twist_deg=float(twist_deg), pin_error_max_mm=err, pin_sites=n_sites,
                     pin_pairs=n_pairs, leg_clearance_min_mm=leg_room,
                     overlap_min_mm=float(overlap) if steps else float("nan"),
                     step_max_mm=float(st_all.max()), step_min_mm=float(st_all.min()))


def skin_meshes(skin: Skin, *, twist_deg: float = 0.0, columns: int = 5) -> list:
    """The strips as surface meshes on the wing (their mid-surfaces), one
    :class:`~fabgen.io.mesh.NamedMesh` per strip (piece) named as :attr:`Strip.name` (kind
 ``skin_lower`` /
    ``skin_upper``), for ``wing.glb``'s skin node."""
    from fabgen.io.mesh import NamedMesh

    by = skin.by_id()
    out = []
    for strip in skin.strips:
        st = by[strip.type_id]
        c = skin.curves[st.layer]
        inside = (c.s > st.u_start_mm) & (c.s < st.u_start_mm + st.body_mm)
        u = np.concatenate([[0.0], c.s[inside] - st.u_start_mm, [st.body_mm]])
        if st.tongue_mm > 0:
            u = np.concatenate([u, st.body_mm + np.linspace(0.0, st.tongue_mm, 6)[1:]])
        on_tongue = u > st.body_mm
        lo, hi = st.v_min_mm, st.v_max_mm
        vs = np.linspace(0.0, 1.0, columns)
        h = -float(st.outline[4, 1]) if st.tongue_mm > 0 else 0.0  # the tongue's half width
        v = np.where(on_tongue[:, None], (2 * vs[None, :] - 1) * h, lo + vs[None, :] * (hi - lo))
        uu = np.repeat(u[:, None], columns, axis=1)
        pts = wrap(skin, strip, uu.ravel(), v.ravel(), twist_deg)
        m = len(u)
        i = np.arange(m - 1)[:, None] * columns + np.arange(columns - 1)[None, :]
        i = i.ravel()
        faces = np.concatenate([np.column_stack([i, i + columns, i + 1]),
                                np.column_stack([i + 1, i + columns, i + columns + 1])])
        out.append(NamedMesh(name=strip.name, kind=f"skin_{LAYER_NAMES[st.layer]}",
                             vertices=pts, faces=faces.astype(np.int64)))
    return out


def skin_node(skin: Skin) -> tuple:
    """The whole skin as one :class:`~fabgen.io.mesh.NamedMesh` named ``skin`` (kind ``skin``):
    wing.glb's skin node (every strip's mid-surface, untwisted)."""
    from fabgen.io.mesh import NamedMesh

    parts = skin_meshes(skin)
    if not parts:
        return ()
    offsets = np.cumsum([0] + [len(m.vertices) for m in parts[:-1]])
    return (NamedMesh(name="skin", kind="skin",
                      vertices=np.vstack([m.vertices for m in parts]),
                      faces=np.vstack([m.faces + o for m, o in zip(parts, offsets)])),)


def cut_skin_mass_kg(wing: WingGeometry) -> float | None:
    """Mass of the skin as cut [kg] (the strips' film, holes removed), or None for a wing whose
    parts cannot be cut flat or whose ribs give no strips (a rib without both detents)."""
    from fabgen.parts.catalog import flat_parts_reason
    from fabgen.parts.planes import decompose
    from fabgen.joints import build_joints

    if flat_parts_reason(wing) is not None:
        return None
    try:
        return build_skin(wing, build_joints(wing, decompose(wing)), check_rules=False).mass_kg
    except GeometryError:
        return None
