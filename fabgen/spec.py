"""The wing spec: frozen dataclasses, TOML loading and validation.

A spec is one TOML file with the sections below. Every field has a unit in its name (``_mm``,
``_pa``, ``_kg_m3``, ``_deg`` ...) or in its docstring, a default, and a checked range. Loading
is strict: an unknown key, a wrong type, a non-finite number or a value out of range raises
:class:`~fabgen.errors.SpecError` whose message names the field, the value and what is allowed::

    spec error: lattice.pitch_mm = -3: must be > 0

The field metadata (unit, range, doc) is the single source for validation and for the README's
spec table (``python -m fabgen.spec`` prints it).
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, get_args, get_origin, get_type_hints

from fabgen.errors import SpecError


class CellType(enum.Enum):
    """Unit-cell types the lattice builder knows (see :mod:`fabgen.lattice.cells`)."""

    CUBOCT = "cuboct"  # vertex-connected octahedra, stretch dominated (the paper's wing)
    OCTET = "octet"
    KELVIN = "kelvin"  # truncated octahedron, bend dominated
    CUBIC = "cubic"


class TipCap(enum.Enum):
    """How the torque tube is joined to the wing tip in the frame model."""

    PLATE = "plate"  # a cap plate on the tip rib: the tube joined rigidly to every tip-rib node
    DIAMOND = "diamond"  # the tube joined to the tip rib's four bearing-diamond nodes only


class RootFixture(enum.Enum):
    """What holds the wing's root in the cantilever load cases and the modes."""

    RIB = "rib"  # the root face and the root rib clamped (the root rib tied to the fuselage)
    FACE = "face"  # the root face's nodes only (in a cuboct all at mid-height: a hinge line)


def _field(default: Any, *, doc: str, gt: float | None = None, ge: float | None = None,
           lt: float | None = None, le: float | None = None, unit: str = "",
           pattern: str | None = None, pattern_doc: str | None = None) -> Any:
    """A dataclass field with validation metadata (range, unit, doc; ``pattern_doc`` says in
    words what ``pattern`` admits, for the error message)."""
    meta = {"doc": doc, "gt": gt, "ge": ge, "lt": lt, "le": le, "unit": unit, "pattern": pattern,
            "pattern_doc": pattern_doc}
    if isinstance(default, (list, tuple)):
        return field(default_factory=lambda: tuple(default), metadata=meta)
    return field(default=default, metadata=meta)


SPEC = dict(frozen=True, slots=True, kw_only=True)

#: the longest half span, in cells, whichever way it is given
MAX_HALF_SPAN_CELLS = 2000


@dataclass(**SPEC)
class AirfoilSpec:
    """The section: a NACA 4-digit code or a Selig/Lednicer ``.dat`` file (not both)."""

    naca: str | None = _field("0012", doc="NACA 4-digit code, e.g. '0012' or '2412'",
                              pattern=r"^\d{4}$",
                              pattern_doc="a NACA 4-digit code of 4 digits, e.g. \"0012\" (other"
                                          " series: give their coordinates as dat_file)")
    dat_file: str | None = _field(None, doc="Selig or Lednicer .dat file, relative to the spec file")
    points_per_side: int = _field(121, ge=21, le=2001,
                                  doc="points per surface (cosine spacing) for NACA sections and"
                                      " for a coarse .dat file resampled by a spline")


@dataclass(**SPEC)
class WingSpec:
    """Planform: a straight, untwisted, constant-chord half wing (root at y = 0)."""

    chord_mm: float = _field(304.8, gt=0, le=20000, unit="mm", doc="chord length")
    half_span_cells: int | None = _field(None, ge=1, le=MAX_HALF_SPAN_CELLS,
                                         doc="half span in cells (span = cells x pitch)")
    half_span_mm: float | None = _field(None, gt=0, le=100000, unit="mm",
                                        doc="half span; rounded down to whole cells")


def _cell_range(axis: str) -> Any:
    """A block's [first, end) range of cell indices along ``axis`` ("chordwise", "spanwise"),
    checked by :func:`_check_cell_block`."""
    return _field((0, 0), doc=f"[first, end) {axis} cell index")


@dataclass(**SPEC)
class RegionSpec:
    """A block of cells of another type: chord cells [c0, c1) x span cells [s0, s1)."""

    cell: CellType = _field(CellType.KELVIN, doc="cell type in this region")
    chord_cells: tuple[int, ...] = _cell_range("chordwise")
    span_cells: tuple[int, ...] = _cell_range("spanwise")


@dataclass(**SPEC)
class LatticeSpec:
    """The conformal lattice filling the wing."""

    pitch_mm: float = _field(36.2, gt=0, le=1000, unit="mm", doc="cell pitch P, chord and span")
    cell: CellType = _field(CellType.CUBOCT, doc="default cell type")
    surface_inset_mm: float | None = _field(
        None, ge=0, le=100, unit="mm",
        doc="top/bottom nodes lie on the airfoil offset inward by this; default skin thickness"
            " + half the strut width (the strut's outer face then carries the skin)")
    min_cell_height_mm: float | None = _field(
        None, gt=0, le=1000, unit="mm",
        doc="a chordwise cell column is populated only where the inset section is at least this"
            " tall at the column's centre and faces; default 0.5 x pitch")
    layers: int = _field(1, ge=1, le=50,
                         doc="cell layers through the thickness; inner layers are regular cubes,"
                             " the outer half-layers follow the surfaces (odd with a torque tube)")
    regions: tuple[RegionSpec, ...] = _field((), doc="cells of another type ([[lattice.regions]]),"
                                                     " through all layers")


class StrutFamily(enum.Enum):
    """Which struts of its cells a strut region sets: the plane they lie in (the part family
    that cuts them; :class:`fabgen.lattice.cells.Family`)."""

    ALL = "all"  # every strut of the cells, in a mid-plane or not (Kelvin, octet face struts)
    RIB = "rib"  # the rib planes, y = const
    STRINGER = "stringer"  # the stringer planes, x = const
    SPAR = "spar"  # the spar sheet, z = const (the mid-plane)


@dataclass(**SPEC)
class StrutRegionSpec:
    """Struts of another width in a block of cells: chord cells [c0, c1) x span cells [s0, s1),
    through all layers (a strut belongs to the cell that owns it)."""

    chord_cells: tuple[int, ...] = _cell_range("chordwise")
    span_cells: tuple[int, ...] = _cell_range("spanwise")
    family: StrutFamily = _field(StrutFamily.ALL,
                                 doc="the struts it sets: all of the cells', or those in the rib,"
                                     " stringer or spar-sheet planes only")
    strut_width_mm: float | None = _field(
        None, gt=0, le=50, unit="mm",
        doc="in-plane width of these struts (required): at least the machine's narrowest web"
            " (machine.min_web_mm, at least the kerf), at most pitch/4")


@dataclass(**SPEC)
class StructureSpec:
    """Strut section and node zones, from the CFRP sheet the parts are cut from."""

    strut_width_mm: float = _field(
        1.524, ge=0.1, le=50, unit="mm",
        doc="in-plane strut width, the nominal: every strut outside the strut_regions; the"
            " joints (pads, slots, snap-fits, bearings) are sized by it wherever they are")
    strut_regions: tuple[StrutRegionSpec, ...] = _field(
        (), doc="struts of another width in chosen cells ([[structure.strut_regions]]); a later"
                " region overrides an earlier one where they overlap")
    sheet_thickness_mm: float = _field(1.524, ge=0.1, le=50, unit="mm",
                                       doc="CFRP sheet thickness = out-of-plane strut depth")
    sheet_thickness_tolerance_mm: float = _field(
        0.127, ge=0, le=5, unit="mm",
        doc="the sheet is this much thicker or thinner than sheet_thickness_mm anywhere"
            " (default CHOSEN: +-0.005 in, common for 0.06 in CFRP plate; a measured sheet"
            " is better): the snap-fits' worst case and the tolerance stacks use it")
    node_radius_mm: float = _field(0.5, ge=0, le=50, unit="mm",
                                   doc="rigid zone radius at each node (solver)")
    rib_cap_width_mm: float | None = _field(
        None, gt=0, le=50, unit="mm",
        doc="in-plane width of the rib halves' surface cap (the chordwise band under the skin,"
            " nose and tail included, and its beams in the frame model); default the narrowest"
            " band the outline keeps (the minimum feature, at least the kerf, + 0.1 mm), at"
            " most the strut width")
    stringer_cap_width_mm: float | None = _field(
        None, gt=0, le=50, unit="mm",
        doc="in-plane width of the stringer halves' surface cap (the spanwise band under the"
            " skin, the wing's flange, and its beams in the frame model); default the strut"
            " width (strut_width_mm)")


@dataclass(**SPEC)
class MaterialSpec:
    """Isotropic (quasi-isotropic laminate) strut material. Give either G or nu, not both."""

    name: str = _field("CFRP quasi-isotropic", doc="label for reports")
    youngs_modulus_pa: float = _field(27e9, ge=1e6, le=2e12, unit="Pa", doc="Young's modulus E")
    shear_modulus_pa: float | None = _field(None, gt=0, le=2e12, unit="Pa",
                                            doc="shear modulus G (default E / 2(1 + nu))")
    poisson_ratio: float | None = _field(None, gt=-1, lt=0.5,
                                         doc="Poisson's ratio nu (default 0.3 if G not given)")
    density_kg_m3: float = _field(1600.0, gt=0, le=25000, unit="kg/m^3", doc="density")
    tensile_strength_pa: float = _field(
        300e6, gt=0, le=1e11, unit="Pa",
        doc="allowable tensile stress of a cut strut (axial + bending, ultimate); default CHOSEN:"
            " a quasi-isotropic T300-class laminate's ~600 MPa scaled by the paper's coupon"
            " modulus (27 of ~47 GPa: 345 MPa) and 0.85 for waterjet-cut edges")
    compressive_strength_pa: float = _field(
        150e6, gt=0, le=1e11, unit="Pa",
        doc="allowable compressive stress of a cut strut (ultimate); default CHOSEN: the"
            " laminate's ~500 MPa scaled by the coupon modulus (27/47: 290 MPa) and 0.5 for"
            " fibre microbuckling at cut edges and the joints' notches (110-190 MPa likely)")

    @property
    def nu(self) -> float:
        if self.poisson_ratio is not None:
            return self.poisson_ratio
        if self.shear_modulus_pa is not None:
            return self.youngs_modulus_pa / (2 * self.shear_modulus_pa) - 1
        return 0.3

    @property
    def g_pa(self) -> float:
        """Shear modulus [Pa]."""
        if self.shear_modulus_pa is not None:
            return self.shear_modulus_pa
        return self.youngs_modulus_pa / (2 * (1 + self.nu))


@dataclass(**SPEC)
class MachineSpec:
    """Waterjet and stock settings (the DXF holds nominal geometry; CAM applies kerf)."""

    kerf_mm: float = _field(0.9, gt=0, le=10, unit="mm", doc="waterjet kerf (design-rule checks)")
    kerf_offset_in_dxf: bool = _field(False, doc="offset contours by half the kerf in the DXF")
    etch_ids: bool = _field(True, doc="each part's type id as single-stroke text on the ETCH"
                                      " layer (ACI 3), where the part holds it; leave the layer"
                                      " unassigned in CAM to skip it")
    min_inside_radius_mm: float = _field(0.5, gt=0, le=20, unit="mm",
                                         doc="smallest inside corner radius the jet can cut")
    slot_clearance_mm: float = _field(0.38, ge=0, le=5, unit="mm",
                                      doc="slot width = sheet thickness + this")
    min_hole_mm: float = _field(1.8, gt=0, le=50, unit="mm",
                                doc="smallest cut-out (inscribed diameter) allowed")
    min_web_mm: float = _field(1.0, gt=0, le=50, unit="mm",
                               doc="the machine's narrowest material between two cut edges (at"
                                   " least the kerf is used): the review's error limit; the"
                                   " outlines keep joints.min_feature_mm, and only a snap-fit"
                                   " arm, a flexure, is drawn this narrow")
    cut_tolerance_mm: float = _field(
        0.13, ge=0, le=5, unit="mm",
        doc="a cut feature's size (a hole's diameter, a slot's width, a barb's reach) is within"
            " +- this of the drawing (FABRICATION.md: +-0.005 in local); the tie holes, the"
            " snap-fits and the tolerance stacks are sized for it")
    sheet_width_mm: float = _field(610.0, gt=0, le=10000, unit="mm", doc="stock sheet width")
    sheet_length_mm: float = _field(1220.0, gt=0, le=20000, unit="mm", doc="stock sheet length")
    part_spacing_mm: float = _field(3.0, ge=0, le=100, unit="mm", doc="gap between nested parts")
    sheet_margin_mm: float = _field(10.0, ge=0, le=500, unit="mm", doc="edge margin on a sheet")
    cut_speed_mm_min: float = _field(
        1500.0, gt=0, le=1e5, unit="mm/min",
        doc="waterjet feed along a straight cut for the BOM's cut-time estimate; default"
            " CHOSEN: a quality-edge feed for 1.5 mm CFRP")
    slow_arc_radius_mm: float = _field(
        5.0, gt=0, le=1000, unit="mm",
        doc="arcs tighter than this are cut slower, at radius / this of the feed (at least"
            " 0.2 of it): fillets and tie holes; default CHOSEN")
    pierce_time_s: float = _field(3.0, ge=0, le=600, unit="s",
                                  doc="time per pierce (one per closed contour) in the cut-time"
                                      " estimate; default CHOSEN: low-pressure pierce of CFRP")
    bridge_width_mm: float = _field(
        0.0, ge=0, le=5, unit="mm",
        doc="bridges (tabs) that hold each small part in the skeleton while it is cut: the"
            " material left at each (its outer contour is drawn open by this plus the kerf), on"
            " the sheet files only (0 = none; FABRICATION.md: off by default, 0.5-1 mm); the"
            " shop snaps the part out and files the stubs flush")
    bridge_parts_under_mm: float = _field(
        100.0, gt=0, le=10000, unit="mm",
        doc="with bridges, the parts whose longer side is under this get them (they can tip"
            " into the jet or drop between the bed's slats); default CHOSEN: 4 in")
    bridges_per_part: int = _field(2, ge=1, le=8,
                                   doc="bridges on each such part, on the longest straight edges"
                                       " of its convex outline, spread round it")


@dataclass(**SPEC)
class SkinSpec:
    """Kapton skin strips, one per rib, in two overlapping layers."""

    thickness_mm: float = _field(0.127, gt=0, le=5, unit="mm", doc="film thickness")
    density_kg_m3: float = _field(1420.0, gt=0, le=5000, unit="kg/m^3", doc="film density")
    pin_diameter_mm: float = _field(0.7, gt=0, le=10, unit="mm", doc="retaining pin leg diameter")
    overlap_mm: float = _field(5.0, ge=0, le=500, unit="mm",
                               doc="spanwise overlap of neighbouring strips")
    youngs_modulus_pa: float = _field(2.5e9, gt=0, le=1e12, unit="Pa",
                                      doc="film Young's modulus (Kapton HN datasheet: 2.5 GPa)")
    poisson_ratio: float = _field(0.34, gt=-1, lt=0.5,
                                  doc="film Poisson's ratio (Kapton HN datasheet: 0.34)")
    pretension_n_per_m: float = _field(
        400.0, gt=0, le=1e5, unit="N/m", doc="tension a strip is wrapped with, per metre of its"
                                             " width; default CHOSEN: 3 MPa in 0.127 mm film"
                                             " (0.13 % strain), firm by hand")
    yield_strain: float = _field(0.03, gt=0, le=1, doc="film strain at yield, always checked"
                                                       " (Kapton HN datasheet: 3 % at 23 C)")
    pin_leg_spacing_mm: float | None = _field(
        None, gt=0, le=100, unit="mm", doc="centre distance of a pin's two leg holes, which"
                                           " straddle the rib; default rib sheet thickness +"
                                           " pin diameter + the sheet's thickness tolerance +"
                                           " laser_tolerance_mm (the legs clear the thickest"
                                           " rib)")
    laser_tolerance_mm: float = _field(
        0.05, ge=0, le=5, unit="mm",
        doc="a laser-cut film hole's size and place are within +- this; default CHOSEN:"
            " a CO2 laser on 0.127 mm polyimide")
    min_web_mm: float = _field(1.0, gt=0, le=50, unit="mm",
                               doc="laser rule: film left between two holes or a hole and an"
                                   " edge (FABRICATION.md: ~5 x kerf + heat-affected zone)")
    laser_kerf_mm: float = _field(0.15, gt=0, le=5, unit="mm",
                                  doc="CO2 laser kerf in film; no feature below it (a slot"
                                      " lengthening below it is drawn as a round hole)")
    sheet_width_mm: float = _field(304.8, gt=0, le=10000, unit="mm",
                                   doc="film sheet width (default a 12 in Kapton roll)")
    sheet_length_mm: float = _field(914.4, gt=0, le=20000, unit="mm",
                                    doc="film sheet length (default 36 in cut from the roll,"
                                        " a 36 x 24 in CO2 laser bed)")
    score_ids: bool = _field(True, doc="each strip's type id as single-stroke text on the"
                                       " SCORE layer (ACI 3), scored, not cut, before the holes")
    splice_lap_mm: float = _field(12.0, gt=0, le=200, unit="mm",
                                  doc="a strip longer than the film sheet is cut in pieces that"
                                      " lap this far over a pin site (one pin through both),"
                                      " on the lower surface where it can")


@dataclass(**SPEC)
class TorqueTubeSpec:
    """CFRP torque tube running spanwise through one column of cells in the spar area."""

    enabled: bool = _field(True, doc="include the tube (and leave out the lattice on its axis)")
    outer_diameter_mm: float = _field(12.7, gt=0, le=1000, unit="mm", doc="tube outer diameter")
    wall_thickness_mm: float = _field(1.0, gt=0, le=500, unit="mm", doc="tube wall thickness")
    x_fraction: float = _field(0.3, gt=0, lt=1,
                               doc="chordwise axis position / chord; the nearest cell column"
                                   " centre is used")
    clearance_mm: float = _field(0.3, ge=0, le=20, unit="mm",
                                 doc="radial clearance between the tube and its bearing holes")
    youngs_modulus_pa: float = _field(70e9, gt=0, le=2e12, unit="Pa", doc="tube axial modulus")
    shear_modulus_pa: float = _field(5e9, gt=0, le=2e12, unit="Pa", doc="tube shear modulus")
    density_kg_m3: float = _field(1550.0, gt=0, le=25000, unit="kg/m^3", doc="tube density")
    tip_cap: TipCap = _field(TipCap.PLATE, doc="tube-to-tip joint in the frame model: plate (the"
                             " cut plate on its tabs' nodes, where the stringers' last feet stand"
                             " on the spar sheet; where it has none, every tip-rib node) or"
                             " diamond (the tip rib's four bearing nodes, as if clamped to the"
                             " tube; as built, a plate with tabs is held by them)")
    collar_bolt_hole_mm: float = _field(3.4, gt=0, le=50, unit="mm",
                                        doc="the tip cap's two holes for the bolts of the shaft"
                                            " collar it is bolted to (CHOSEN: M3 clearance)")
    collar_bolt_circle_mm: float | None = _field(
        None, gt=0, le=1000, unit="mm",
        doc="centre distance of those two holes, either side of the tube along the chord;"
            " default the tube diameter + 4 x the hole: check it against your collar")


@dataclass(**SPEC)
class JointSpec:
    """The joints between the cut parts (:mod:`fabgen.joints`): cable ties, snap-fits, fit.

    Defaults CHOSEN: a common 2.5 x 1.0 mm miniature nylon cable tie; a snap-fit that latches
    at the worst case of the tolerances, within a strain quasi-isotropic CFRP takes at every
    assembly without its plies cracking (``allowable_strain``)."""

    zip_tie_width_mm: float = _field(2.5, gt=0, le=50, unit="mm", doc="cable-tie band width")
    zip_tie_thickness_mm: float = _field(1.0, gt=0, le=20, unit="mm",
                                         doc="cable-tie band thickness")
    zip_tie_bend_radius_mm: float = _field(1.0, ge=0, le=50, unit="mm",
                                           doc="smallest inside radius the tie band bends on")
    zip_tie_clearance_mm: float = _field(0.2, ge=0, le=5, unit="mm",
                                         doc="passage diameter over the band's diagonal, at"
                                             " the smallest hole machine.cut_tolerance_mm"
                                             " allows (the hole is drawn the tolerance larger)")
    tie_every: int = _field(2, ge=1, le=100,
                            doc="tie every n-th foot of a half to the spar sheet (and its last);"
                                " 1 ties every foot. Default CHOSEN: every other foot (the"
                                " paper ties the spar, the snap-fits hold the crossings)")
    stringer_cells: bool = _field(
        False, doc="stringer halves cut as one piece per cell between neighbouring ribs (the"
                    " paper's stringer cells), each piece butting on a rib face under the rib's"
                    " seat; default false: one piece per half, interlocked at every rib. A cell"
                    " only pushes on its ribs, so the caps carry no tension across them:"
                    " verify/README.md (as built)")
    share_mirror_types: bool = _field(
        True, doc="a lower half that is its upper half turned over (a symmetric section) is cut"
                  " from the upper half's type; right for a laminate that reads the same turned"
                  " over, as the quasi-isotropic 0/45/90/45/0/-45/-90/-45/0 does")
    snap_barb_depth_mm: float | None = _field(
        None, gt=0, le=10, unit="mm",
        doc="how far each of a snap-fit's two barbs (one each side of the slot) reaches into"
            " the stringer's plane; default the least with which one of them still holds 0.1 mm"
            " wherever the stringer sits in the slot's play at the worst case of the tolerances:"
            " (structure.sheet_thickness_tolerance_mm + machine.cut_tolerance_mm) / 2 + 0.1")
    snap_arm_length_mm: float | None = _field(
        None, gt=0, le=200, unit="mm", doc="free length of the snap-fit's leg, from its link"
                                           " along the cell's floor up to the latch face;"
                                           " default the shortest that bends within"
                                           " allowable_strain, up to the longest each"
                                           " crossing's cell holds (one web under its pad)")
    snap_arm_width_mm: float | None = _field(None, gt=0, le=50, unit="mm",
                                             doc="in-plane width of the snap-fit arm; default"
                                                 " the narrowest the outline keeps (the minimum"
                                                 " feature + 0.05 mm), at most the strut width")
    snap_fit_every: int = _field(
        1, ge=0, le=100, doc="a snap-fit at every n-th crossing of a rib half where its arm fits"
                             " in the cell below the node (counted from the leading edge);"
                             " 0: none. The arm is a J: a leg beside the slot on a link along"
                             " the cell's floor; its barb latches under the stringer's tongue")
    allowable_strain: float = _field(
        0.004, gt=0, le=0.2,
        doc="largest bending strain a snap-fit's leg and link may see going on, at the worst"
            " case of the tolerances [-]; a crossing whose cell cannot hold an arm within it"
            " takes none. Default CHOSEN: 0.4 %, under the ~0.43 % at which a quasi-isotropic"
            " laminate's plies crack across their fibres (the arm bends along its 0 and 90 deg"
            " plies alike), so a snap-fit flexed at every assembly and rebuild takes no damage:"
            " a third of the ~1.2 % failure strain")
    min_feature_mm: float = _field(1.5, gt=0, le=50, unit="mm",
                                   doc="narrowest material the outlines keep: ligaments round"
                                       " holes, caps, pads, webs (at least the kerf is used); the"
                                       " review warns below it. Default CHOSEN: 1.5 mm, the"
                                       " issue-25 shop rule (5 x kerf / 3 of the"
                                       " +-0.13 mm tolerance would leave 1.24 mm)")
    fit_gap_mm: float = _field(0.05, ge=0, le=5, unit="mm",
                               doc="fit check: largest gap between the parts of a joint, and"
                                   " the seating tolerance of a crossing")
    fit_overlap_mm3: float = _field(0.01, ge=0, le=100, unit="mm^3",
                                    doc="fit check: largest intersection volume of two parts")


@dataclass(**SPEC)
class AssemblySpec:
    """Hand times and hardware masses for the BOM and the assembly order (:mod:`fabgen.bom`).

    Defaults CHOSEN as plausible bench times for one person (not fitted to the paper's 8 h) and
    catalogue masses of the hardware."""

    part_place_s: float = _field(20.0, ge=0, le=3600, unit="s",
                                 doc="pick, orient and place one cut part")
    slot_crossing_s: float = _field(10.0, ge=0, le=3600, unit="s",
                                    doc="engage and seat one slot crossing")
    snap_fit_s: float = _field(5.0, ge=0, le=3600, unit="s", doc="press one snap-fit home")
    zip_tie_s: float = _field(45.0, ge=0, le=3600, unit="s",
                              doc="thread, tension and trim one cable tie")
    bearing_s: float = _field(10.0, ge=0, le=3600, unit="s",
                              doc="guide the torque tube through one rib's bearing")
    skin_strip_s: float = _field(60.0, ge=0, le=3600, unit="s",
                                 doc="wrap one skin strip and catch its hook end on the detent")
    skin_pin_s: float = _field(15.0, ge=0, le=3600, unit="s", doc="set one retaining pin")
    tip_cap_s: float = _field(300.0, ge=0, le=36000, unit="s",
                              doc="fit the tip cap plate and bolt it to its shaft collar")
    fuselage_s: float = _field(900.0, ge=0, le=36000, unit="s",
                               doc="tie the root to the fuselage and clamp the drive collar"
                                   " (the paper's step 5; the fuselage is not modelled)")
    zip_tie_mass_g: float = _field(0.3, ge=0, le=1000, unit="g",
                                   doc="one miniature cable tie (nylon, about 100 mm)")
    pin_mass_g: float = _field(0.05, ge=0, le=1000, unit="g",
                               doc="one two-leg steel retaining pin")
    shaft_collar_mass_g: float = _field(6.0, ge=0, le=10000, unit="g",
                                        doc="one clamping shaft collar for the torque tube")


@dataclass(**SPEC)
class BenchSpec:
    """Boundary conditions of ``fabgen verify``'s cantilever cases (torsion, drive, axial, modes)."""

    root_fixture: RootFixture = _field(RootFixture.RIB, doc="root support: rib (root face and root"
                                       " rib clamped) or face (root face nodes only)")


@dataclass(**SPEC)
class RequirementsSpec:
    """Pass/fail limits for ``fabgen verify`` (None = not checked) and the actuator."""

    max_mass_g: float | None = _field(None, gt=0, unit="g", doc="lattice mass limit: the cut parts (struts, caps and joints), or struts + caps where no parts are made")
    min_flexural_modulus_pa: float | None = _field(None, gt=0, unit="Pa",
                                                   doc="three-point-bend E_f lower limit")
    max_torsional_stiffness_nm_per_rad: float | None = _field(
        None, gt=0, unit="N m/rad", doc="torsional spring constant upper limit (actuator)")
    min_first_frequency_hz: float | None = _field(None, gt=0, unit="Hz",
                                                  doc="lowest natural frequency lower limit")
    servo_torque_nm: float = _field(2.844, gt=0, le=1e6, unit="N m",
                                    doc="servo torque (paper: 29 kg cm at 6 V)")
    mechanical_advantage: float = _field(5.17, gt=0, le=1e4,
                                         doc="tip torque / servo torque (paper: 150/29)")
    target_twist_deg: float = _field(10.0, gt=0, le=90, unit="deg", doc="tip twist to reach")
    min_actuator_margin: float | None = _field(
        None, gt=0, le=100, doc="a tighter limit on available / needed tip torque (1 is always"
                                " checked: an actuator that cannot reach the target twist fails)")
    max_skin_deflection_mm: float | None = _field(
        None, gt=0, unit="mm", doc="largest skin-panel deflection in flight (plate + membrane,"
                                   " the spec's pitch, the [aero] envelope's worst patch pressure)")
    factor_of_safety: float = _field(
        1.5, ge=1.0, le=10, doc="ultimate / limit load on struts, ties and buckling (FAR 23.2230,"
                                " 25.303: 1.5); always checked: a strut over its allowable, a tie"
                                " over its rating or a buckling factor below this fails")
    max_stress_ratio: float | None = _field(
        None, gt=0, le=1, doc="a tighter limit on factor_of_safety x strut stress / its"
                              " allowable (tension or compression) and x tie load / rating in"
                              " the flight and twist cases (1 is always checked)")
    min_buckling_factor: float | None = _field(
        None, gt=0, doc="a tighter limit on the lowest linear buckling load factor of the"
                        " flight and twist cases (factor_of_safety is always checked)")
    zip_tie_rating_n: float = _field(
        80.0, gt=0, le=1e6, unit="N", doc="loop tensile (breaking) strength of a joint's cable"
                                          " tie, checked with factor_of_safety; default CHOSEN:"
                                          " 18 lbf, a 2.5 mm miniature nylon tie")


@dataclass(**SPEC)
class AeroSpec:
    """The flight envelope for the air loads (defaults: the paper's NASA Langley 12-Foot tunnel
    runs of the flexible wing, q = 2-4 psf, angle of attack -4 to 16 deg). Sea-level air."""

    min_dynamic_pressure_pa: float = _field(95.76, gt=0, le=1e6, unit="Pa",
                                            doc="lowest dynamic pressure (paper: 2 psf)")
    max_dynamic_pressure_pa: float = _field(191.52, gt=0, le=1e6, unit="Pa",
                                            doc="highest dynamic pressure (paper: 4 psf); the"
                                                " flight load cases use it")
    min_alpha_deg: float = _field(-4.0, ge=-30, le=30, unit="deg",
                                  doc="lowest angle of attack (paper: -4 deg)")
    max_alpha_deg: float = _field(16.0, ge=-30, le=30, unit="deg",
                                  doc="highest angle of attack (paper: 16 deg, the flexible"
                                      " wing); the flight load cases use it")
    alpha_step_deg: float = _field(1.0, gt=0, le=10, unit="deg",
                                   doc="angle-of-attack step of the skin-patch sweep")
    air_density_kg_m3: float = _field(1.225, gt=0, le=100, unit="kg/m^3", doc="air density")
    kinematic_viscosity_m2_s: float = _field(1.46e-5, gt=0, le=1, unit="m^2/s",
                                             doc="air kinematic viscosity (Reynolds number"
                                                 " = speed x chord / this)")
    span_stations: int = _field(24, ge=4, le=400,
                                doc="lifting-line collocation points on the half span")


@dataclass(**SPEC)
class LumpedMassSpec:
    """Non-structural mass added in the modal analysis, spread over the surface nodes."""

    skin_g: float | None = _field(None, ge=0, unit="g",
                                  doc="skin mass (default: computed from the skin strips)")
    hardware_g: float = _field(0.0, ge=0, le=1e6, unit="g",
                               doc="hardware beyond the joints' cable ties and pins (those are"
                                   " counted from the joint records and sit at their joints)")


class DesignObjective(enum.Enum):
    """What ``fabgen design`` minimises."""

    MASS = "mass"  # the lattice's mass (the cut parts)
    ACTUATOR_TORQUE = "actuator_torque"  # the actuator's torque at the target twist
    TWIST_PER_TORQUE = "twist_per_torque"  # the most twist per N m at the tube (the same design)


#: the torque tubes ``design.torque_tubes`` may name: "outer diameter x wall" [mm], stock
#: pultruded CFRP sizes (metric 8-16 mm and the 1/2 in the paper's wing used)
TUBE_CATALOGUE = ("8x1", "10x1", "12x1", "12.7x1", "12.7x2", "14x1.5", "16x1.5", "16x2")


@dataclass(**SPEC)
class DesignSpec:
    """``fabgen design``: the objective and the free variables (the requirements are the
    constraints). Widths are bounded by the machine (the narrowest strut it builds) and the
    spec's strut width, unless given."""

    objective: DesignObjective = _field(DesignObjective.MASS,
                                        doc="mass, actuator_torque or twist_per_torque")
    span_bands: int = _field(3, ge=1, le=50, doc="spanwise bands of cells, each its own widths")
    chord_bands: int = _field(1, ge=1, le=50, doc="chordwise bands of cells, each its own widths")
    by_family: bool = _field(True, doc="a width per strut plane (rib, stringer, spar sheet) in"
                                       " each band; false: one width per band")
    stringer_cap: bool = _field(True, doc="the stringer caps' width is a variable too")
    min_strut_width_mm: float | None = _field(
        None, gt=0, le=50, unit="mm",
        doc="narrowest design width; default the narrowest strut the machine builds")
    max_strut_width_mm: float | None = _field(
        None, gt=0, le=50, unit="mm", doc="widest design width; default structure.strut_width_mm")
    pitch_mm: tuple[float, ...] = _field((), gt=0, le=1000, unit="mm",
                                         doc="pitches to try (default: the spec's)")
    strut_width_mm: tuple[float, ...] = _field(
        (), gt=0, le=50, unit="mm",
        doc="nominal strut widths to try (structure.strut_width_mm: the joints are sized by it"
            " and it bounds the regions' widths; default: the spec's)")
    torque_tubes: tuple[str, ...] = _field(
        (), doc="tubes to try, from the catalogue: " + ", ".join(TUBE_CATALOGUE)
                + " (outer diameter x wall, mm; default: the spec's)",
        pattern=r"^(" + "|".join(re.escape(t) for t in TUBE_CATALOGUE) + r")$",
        pattern_doc="one of " + ", ".join(TUBE_CATALOGUE))
    stringer_cells: tuple[bool, ...] = _field(
        (), doc="stringer forms to try: true cells, false continuous (default: the spec's)")
    step_mm: float = _field(0.3, gt=0, le=10, unit="mm",
                            doc="trust region: the most a width moves in one outer step")
    outer_iterations: int = _field(8, ge=1, le=100,
                                   doc="designs checked as built per discrete choice, at most")
    inner_iterations: int = _field(30, ge=1, le=1000,
                                   doc="SLSQP iterations on each linearised design, at most")


@dataclass(**SPEC)
class WingSpecFile:
    """A whole wing spec, as loaded from TOML."""

    name: str = _field("wing", doc="wing name; names the output folder out/<name>/",
                       pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$",
                       pattern_doc="1 to 64 letters, digits, '.', '_' or '-', starting with a"
                                   " letter or digit")
    airfoil: AirfoilSpec = field(default_factory=AirfoilSpec)
    wing: WingSpec = field(default_factory=WingSpec)
    lattice: LatticeSpec = field(default_factory=LatticeSpec)
    structure: StructureSpec = field(default_factory=StructureSpec)
    material: MaterialSpec = field(default_factory=MaterialSpec)
    machine: MachineSpec = field(default_factory=MachineSpec)
    skin: SkinSpec = field(default_factory=SkinSpec)
    torque_tube: TorqueTubeSpec = field(default_factory=TorqueTubeSpec)
    joints: JointSpec = field(default_factory=JointSpec)
    assembly: AssemblySpec = field(default_factory=AssemblySpec)
    bench: BenchSpec = field(default_factory=BenchSpec)
    requirements: RequirementsSpec = field(default_factory=RequirementsSpec)
    lumped_mass: LumpedMassSpec = field(default_factory=LumpedMassSpec)
    aero: AeroSpec = field(default_factory=AeroSpec)
    design: DesignSpec = field(default_factory=DesignSpec)
    base_dir: str = field(default=".", metadata={"internal": True})  # folder of the spec file

    @property
    def half_span_cells(self) -> int:
        """Number of spanwise cells (ribs)."""
        if self.wing.half_span_cells is not None:
            return self.wing.half_span_cells
        return int(math.floor(self.wing.half_span_mm / self.lattice.pitch_mm + 1e-9))

    @property
    def surface_inset_mm(self) -> float:
        """Inset of the top/bottom nodes from the airfoil surface [mm]."""
        if self.lattice.surface_inset_mm is not None:
            return self.lattice.surface_inset_mm
        return self.skin.thickness_mm + self.structure.strut_width_mm / 2

    @property
    def min_cell_height_mm(self) -> float:
        """Smallest inset section height a cell column may have [mm]."""
        if self.lattice.min_cell_height_mm is not None:
            return self.lattice.min_cell_height_mm
        return 0.5 * self.lattice.pitch_mm

    @property
    def dat_path(self) -> Path | None:
        if self.airfoil.dat_file is None:
            return None
        return Path(self.base_dir) / self.airfoil.dat_file


# ----------------------------------------------------------------------------------------------
# loading and validation


def _fmt(value: Any) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return repr(value) if abs(value) < 1e6 else f"{value:g}"
    return str(value) if not isinstance(value, (dict, list)) else json.dumps(value, default=str)[:60]


def _check_number(path: str, value: Any, meta: dict, want_int: bool) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "an integer" if want_int else "a number"
        raise SpecError(f"{path} = {_fmt(value)}: must be {kind}")
    if want_int and not isinstance(value, int):
        raise SpecError(f"{path} = {_fmt(value)}: must be an integer")
    if isinstance(value, float) and not math.isfinite(value):
        raise SpecError(f"{path} = {_fmt(value)}: must be a finite number")
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    for key, ok, words in (("gt", lambda v, b: v > b, "> "), ("ge", lambda v, b: v >= b, ">= "),
                           ("lt", lambda v, b: v < b, "< "), ("le", lambda v, b: v <= b, "<= ")):
        bound = meta.get(key)
        if bound is not None and not ok(value, bound):
            raise SpecError(f"{path} = {_fmt(value)}: must be {words}{_fmt(bound)}{unit}")
    return value if want_int else float(value)


def _check_value(path: str, value: Any, hint: Any, meta: dict) -> Any:
    """Check one TOML value against a field's type hint and metadata; return the typed value."""
    origin = get_origin(hint)
    args = get_args(hint)
    if origin is not None and type(None) in args:  # Optional[X]
        inner = [a for a in args if a is not type(None)][0]
        return _check_value(path, value, inner, meta)
    if dataclasses.is_dataclass(hint):
        return _load_section(hint, value, path)
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        allowed = ", ".join(repr(m.value) for m in hint)
        if not isinstance(value, str):
            raise SpecError(f"{path} = {_fmt(value)}: must be one of {allowed}")
        try:
            return hint(value.lower())
        except ValueError:
            raise SpecError(f"{path} = {_fmt(value)}: must be one of {allowed}") from None
    if hint is bool:
        if not isinstance(value, bool):
            raise SpecError(f"{path} = {_fmt(value)}: must be true or false")
        return value
    if hint is int:
        return _check_number(path, value, meta, want_int=True)
    if hint is float:
        return _check_number(path, value, meta, want_int=False)
    if hint is str:
        if not isinstance(value, str):
            quoted = f' (quote it: {path.rpartition(".")[2]} = "{value}")' \
                if isinstance(value, (int, float)) and not isinstance(value, bool) else ""
            raise SpecError(f"{path} = {_fmt(value)}: must be a string{quoted}")
        pattern = meta.get("pattern")
        if pattern is not None:
            if not re.fullmatch(pattern, value):
                raise SpecError(f"{path} = {_fmt(value)}: must be"
                                f" {meta.get('pattern_doc') or 'of the form ' + pattern}")
        return value
    if origin is tuple:
        item_hint = args[0]
        if not isinstance(value, list):
            raise SpecError(f"{path} = {_fmt(value)}: must be a list")
        return tuple(_check_value(f"{path}[{i}]", v, item_hint, meta) for i, v in enumerate(value))
    raise TypeError(f"unsupported spec type {hint!r} at {path}")  # a bug in this module


def _load_section(cls: type, table: Any, path: str) -> Any:
    """Build the frozen dataclass ``cls`` from a TOML table, strictly."""
    if not isinstance(table, dict):
        raise SpecError(f"{path} = {_fmt(table)}: must be a table")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if not f.metadata.get("internal")}
    unknown = sorted(set(table) - set(fields))
    if unknown:
        import difflib

        where = f"{path}." if path else ""
        near = difflib.get_close_matches(str(unknown[0]), list(fields), n=1, cutoff=0.6)
        hint = f"did you mean {where}{near[0]}? " if near else ""
        raise SpecError(f"{where}{unknown[0]}: unknown key ({hint}allowed: {', '.join(fields)})")
    values = {}
    for name, value in table.items():
        sub = f"{path}.{name}" if path else name
        values[name] = _check_value(sub, value, hints[name], dict(fields[name].metadata))
    return cls(**values)


def _check_cross_fields(spec: WingSpecFile) -> None:
    """Checks that involve more than one field."""
    w = spec.wing
    if (w.half_span_cells is None) == (w.half_span_mm is None):
        raise SpecError("wing: give exactly one of half_span_cells or half_span_mm")
    if w.half_span_mm is not None and w.half_span_mm < spec.lattice.pitch_mm:
        raise SpecError(f"wing.half_span_mm = {_fmt(w.half_span_mm)}: must be >= lattice.pitch_mm"
                        f" ({_fmt(spec.lattice.pitch_mm)} mm), at least one cell")
    p = spec.lattice.pitch_mm
    s = spec.structure
    if s.strut_width_mm > p / 4:
        raise SpecError(f"structure.strut_width_mm = {_fmt(s.strut_width_mm)}: must be <= pitch/4"
                        f" = {p / 4:.4g} mm")
    if s.node_radius_mm > p / 4:
        raise SpecError(f"structure.node_radius_mm = {_fmt(s.node_radius_mm)}: must be <= pitch/4"
                        f" = {p / 4:.4g} mm")
    if spec.surface_inset_mm > 0.1 * spec.wing.chord_mm:
        raise SpecError(f"lattice.surface_inset_mm = {_fmt(spec.surface_inset_mm)}: must be <= 10 %"
                        f" of the chord ({0.1 * spec.wing.chord_mm:.4g} mm)")
    m = spec.material
    if m.shear_modulus_pa is not None and m.poisson_ratio is not None:
        raise SpecError("material: give either shear_modulus_pa or poisson_ratio, not both")
    if m.shear_modulus_pa is not None and not -1 < m.nu < 0.5:
        raise SpecError(f"material.shear_modulus_pa = {_fmt(m.shear_modulus_pa)}: implies Poisson's"
                        f" ratio {m.nu:.3g}; must be > E/3 = {m.youngs_modulus_pa / 3:.4g} Pa")
    t = spec.torque_tube
    if t.enabled and spec.lattice.layers % 2 == 0:
        raise SpecError(f"lattice.layers = {spec.lattice.layers}: must be odd with the torque tube"
                        " enabled (the tube runs on the middle layer's mid-plane)")
    if t.wall_thickness_mm * 2 > t.outer_diameter_mm:
        raise SpecError(f"torque_tube.wall_thickness_mm = {_fmt(t.wall_thickness_mm)}: must be <="
                        f" outer_diameter_mm / 2 = {t.outer_diameter_mm / 2:.4g} mm")
    if t.enabled:
        # the tube must pass through the hole of a rib diamond: inradius of the diamond minus
        # half a strut width minus a bearing ring one strut wide
        bore = t.outer_diameter_mm / 2 + t.clearance_mm
        room = p / (2 * math.sqrt(2)) - 1.5 * s.strut_width_mm
        if bore > room:
            raise SpecError(f"torque_tube.outer_diameter_mm = {_fmt(t.outer_diameter_mm)}: with"
                            f" clearance it must be <= {2 * (room - t.clearance_mm):.4g} mm to pass"
                            f" a rib diamond of pitch {_fmt(p)} mm")
    mc = spec.machine
    if mc.sheet_margin_mm * 2 >= min(mc.sheet_width_mm, mc.sheet_length_mm):
        raise SpecError(f"machine.sheet_margin_mm = {_fmt(mc.sheet_margin_mm)}: leaves no usable"
                        " sheet area")
    ae = spec.aero
    if ae.max_dynamic_pressure_pa < ae.min_dynamic_pressure_pa:
        raise SpecError(f"aero.max_dynamic_pressure_pa = {_fmt(ae.max_dynamic_pressure_pa)}: must be"
                        f" >= aero.min_dynamic_pressure_pa ({_fmt(ae.min_dynamic_pressure_pa)} Pa)")
    if ae.max_alpha_deg < ae.min_alpha_deg:
        raise SpecError(f"aero.max_alpha_deg = {_fmt(ae.max_alpha_deg)}: must be >="
                        f" aero.min_alpha_deg ({_fmt(ae.min_alpha_deg)} deg)")
    n_span = spec.half_span_cells
    if w.half_span_mm is not None and n_span > MAX_HALF_SPAN_CELLS:
        raise SpecError(f"wing.half_span_mm = {_fmt(w.half_span_mm)}: gives {n_span} cells of"
                        f" pitch {_fmt(p)} mm; must be <= {MAX_HALF_SPAN_CELLS} cells"
                        f" ({MAX_HALF_SPAN_CELLS * p:.6g} mm)")
    if t.enabled and spec.lattice.cell == CellType.KELVIN:
        raise SpecError("lattice.cell = \"kelvin\": the torque tube's bearings need the rib"
                        " diamonds of cuboct cells in its column (set torque_tube.enabled = false,"
                        " or keep cuboct as the default cell and place Kelvin cells with"
                        " lattice.regions)")
    if n_span < 2 and spec.bench.root_fixture == RootFixture.RIB:
        raise SpecError(f"bench.root_fixture = \"rib\": needs a half span of at least 2 cells"
                        f" (this one has {n_span}: its root rib is its tip rib); use \"face\"")
    for k, r in enumerate(spec.lattice.regions):
        _check_cell_block(f"lattice.regions[{k}]", r, n_span)
    _check_strut_regions(spec)


def _check_cell_block(at: str, region, n_span: int) -> None:
    """A region's ``chord_cells`` and ``span_cells``: [first, end) ranges, the span's inside
    the half span (the chord's is checked against the cell grid when the wing is built)."""
    for key, rng in (("chord_cells", region.chord_cells), ("span_cells", region.span_cells)):
        if len(rng) != 2 or rng[0] < 0 or rng[1] <= rng[0]:
            raise SpecError(f"{at}.{key} = {list(rng)}: must be [first, end) with 0 <= first < end")
    if region.span_cells[1] > n_span:
        raise SpecError(f"{at}.span_cells = {list(region.span_cells)}: end must be <= {n_span}"
                        " (the half span in cells)")


def min_region_strut_width_mm(spec: WingSpecFile) -> tuple[float, str]:
    """(the narrowest width a ``structure.strut_regions`` entry may ask for [mm], what sets it):
    the machine's narrowest material (:func:`fabgen.wing.machine_web_mm`: ``machine.min_web_mm``,
    at least the kerf; the smoothing's opening follows the narrowest strut, 0.8 x as wide),
    below which the review rejects the parts' webs. dmw-2017's 1 mm builds clean (0.1 mm steps
    from 1.5 mm tried, and 0.9 mm with ``machine.min_web_mm = 0.9``)."""
    m = spec.machine
    return max(m.min_web_mm, m.kerf_mm), (f"the machine's narrowest web: machine.min_web_mm ="
                                          f" {m.min_web_mm:g} mm, at least machine.kerf_mm ="
                                          f" {m.kerf_mm:g} mm")


def _check_strut_regions(spec: WingSpecFile) -> None:
    """``structure.strut_regions``: ranges of cells in the half span, widths the machine cuts
    (the chordwise end is checked against the cell grid by :func:`fabgen.wing.build_wing`)."""
    n_span = spec.half_span_cells
    p = spec.lattice.pitch_mm
    for k, r in enumerate(spec.structure.strut_regions):
        at = f"structure.strut_regions[{k}]"
        _check_cell_block(at, r, n_span)
        if r.strut_width_mm is None:
            raise SpecError(f"{at}.strut_width_mm: missing (each strut region gives its width)")
        least, why = min_region_strut_width_mm(spec)
        if r.strut_width_mm < least - 1e-9:
            raise SpecError(f"{at}.strut_width_mm = {_fmt(r.strut_width_mm)}: must be >="
                            f" {least:.4g} mm ({why})")
        if r.strut_width_mm > p / 4:
            raise SpecError(f"{at}.strut_width_mm = {_fmt(r.strut_width_mm)}: must be <= pitch/4"
                            f" = {p / 4:.4g} mm")


def parse_spec(data: dict, *, base_dir: str | Path = ".") -> WingSpecFile:
    """Validate a parsed TOML mapping and return the frozen spec."""
    if not isinstance(data, dict):
        raise SpecError("spec must be a TOML table")
    airfoil = data.get("airfoil")
    if isinstance(airfoil, dict) and "dat_file" in airfoil and "naca" in airfoil:
        raise SpecError("airfoil: give either naca or dat_file, not both")
    spec = _load_section(WingSpecFile, data, "")
    spec = dataclasses.replace(spec, base_dir=str(base_dir))
    if spec.airfoil.dat_file is not None:  # the NACA default does not apply
        spec = dataclasses.replace(spec, airfoil=dataclasses.replace(spec.airfoil, naca=None))
    wing = spec.wing
    if wing.half_span_cells is None and wing.half_span_mm is None:
        raise SpecError("wing: give exactly one of half_span_cells or half_span_mm")
    _check_cross_fields(spec)
    if spec.dat_path is not None and not spec.dat_path.exists():
        raise SpecError(f"airfoil.dat_file = {spec.airfoil.dat_file!r}: no such file"
                        " (paths are relative to the spec file)")
    if spec.dat_path is not None and not spec.dat_path.is_file():
        raise SpecError(f"airfoil.dat_file = {spec.airfoil.dat_file!r}: is not a regular file")
    return spec


def _toml_hint(text: str) -> str:
    """A hint for the TOML slips a wing spec invites: a NACA code or a name without quotes."""
    m = re.search(r"^\s*(naca|name|cell|dat_file)\s*=\s*([^\"'\s#][^#\n]*?)\s*(#.*)?$", text,
                  re.MULTILINE)
    if m is None:
        return ""
    return f"; text values are quoted in TOML: {m.group(1)} = \"{m.group(2)}\""


def load_spec(path: str | Path) -> WingSpecFile:
    """Read and validate a TOML spec file. ``name`` defaults to the file stem."""
    path = Path(path)
    if path.exists() and not path.is_file():
        raise SpecError(f"{path}: is not a regular file")
    try:
        text = path.read_bytes().decode("utf-8-sig")  # a byte-order mark is not an error
    except FileNotFoundError:
        raise SpecError(f"{path}: no such spec file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"{path}: cannot read ({exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path.name}: not valid TOML ({exc}){_toml_hint(text)}") from None
    except RecursionError:
        raise SpecError(f"{path.name}: not a spec (arrays or tables nested too deep)") from None
    if "name" not in data:
        stem = re.sub(r"[^A-Za-z0-9._-]+", "-", path.stem).strip("-._")[:64]
        if not stem:
            raise SpecError(f"{path.name}: the file name gives no usable wing name; set name ="
                            " \"...\" in the spec")
        data["name"] = stem  # the file stem, with spaces and other characters made '-'
    return parse_spec(data, base_dir=path.parent)


def spec_to_dict(spec: Any) -> Any:
    """The spec as plain JSON-able data (enums as their values, no internal fields)."""
    if dataclasses.is_dataclass(spec):
        return {f.name: spec_to_dict(getattr(spec, f.name)) for f in dataclasses.fields(spec)
                if not f.metadata.get("internal")}
    if isinstance(spec, enum.Enum):
        return spec.value
    if isinstance(spec, tuple):
        return [spec_to_dict(v) for v in spec]
    return spec


def spec_used(spec: WingSpecFile) -> dict:
    """:func:`spec_to_dict` with the derived values filled in where the spec left them open:
    the half span in cells and in mm as used (``half_span_mm`` rounds down to whole cells),
    the node inset, the smallest cell height, the stringer caps' width, the shear modulus and
    Poisson's ratio."""
    data = spec_to_dict(spec)
    st = spec.structure
    if st.stringer_cap_width_mm is None:
        data["structure"]["stringer_cap_width_mm"] = st.strut_width_mm
    data["wing"]["half_span_cells"] = spec.half_span_cells
    data["wing"]["half_span_mm"] = spec.half_span_cells * spec.lattice.pitch_mm
    data["lattice"]["surface_inset_mm"] = spec.surface_inset_mm
    data["lattice"]["min_cell_height_mm"] = spec.min_cell_height_mm
    data["material"]["shear_modulus_pa"] = spec.material.g_pa
    data["material"]["poisson_ratio"] = spec.material.nu
    return data


def spec_hash(spec: WingSpecFile) -> str:
    """sha256 of the canonical spec (and of the airfoil file's bytes when one is used)."""
    h = hashlib.sha256(json.dumps(spec_to_dict(spec), sort_keys=True).encode())
    if spec.dat_path is not None:
        h.update(hashlib.sha256(spec.dat_path.read_bytes()).digest())
    return h.hexdigest()


def field_table() -> list[tuple[str, str, str, str, str]]:
    """(field, unit, default, range, doc) rows for every spec field, for the README."""
    rows = []

    def walk(cls: type, prefix: str) -> None:
        hints = get_type_hints(cls)
        for f in dataclasses.fields(cls):
            if f.metadata.get("internal"):
                continue
            name = f"{prefix}{f.name}"
            hint = hints[f.name]
            if dataclasses.is_dataclass(hint):
                walk(hint, f"{name}.")
                continue
            if name == "lattice.regions":
                walk(RegionSpec, "lattice.regions[].")
                continue
            if name == "structure.strut_regions":
                walk(StrutRegionSpec, "structure.strut_regions[].")
                continue
            meta = f.metadata
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            default = spec_to_dict(default)
            bounds = []
            for key, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
                if meta.get(key) is not None:
                    bounds.append(f"{sym} {meta[key]:g}")
            inner = hint
            if get_origin(hint) is not None and type(None) in get_args(hint):
                inner = [a for a in get_args(hint) if a is not type(None)][0]
            if isinstance(inner, type) and issubclass(inner, enum.Enum):
                bounds.append(" / ".join(m.value for m in inner))
            rows.append((name, meta.get("unit", ""), json.dumps(default),
                         ", ".join(bounds), meta.get("doc", "")))

    walk(WingSpecFile, "")
    return rows


if __name__ == "__main__":  # print the spec table for the README
    print("| field | unit | default | allowed | meaning |\n|---|---|---|---|---|")
    for row in field_table():
        print("| " + " | ".join(c.replace("|", "\\|") for c in row) + " |")
