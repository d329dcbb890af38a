"""Spec -> wing geometry: the section, the cell grid and the conformal lattice.

Frame (DESIGN.md): x chordwise from the leading edge, y spanwise from the root, z up, in mm.

The cell grid is anchored on the *spar column*: the column of cells whose centre lies at
``torque_tube.x_fraction`` x chord (the tube's axis when the tube is enabled). Columns repeat
forward and aft at the pitch for as long as the inset section is tall enough
(``lattice.min_cell_height_mm`` at the column centre, a strut width at its faces); the nose ahead
of the first column and the tail behind the last become the ribs' nose and tail pieces. The
spanwise grid starts at the root (y = 0) and has ``half_span_cells`` cells, so ribs lie at
y = (j + 1/2) P.

One layer of cells (``lattice.layers`` for more) fills the thickness. A cell's top and bottom
nodes lie on the airfoil offset inward by ``surface_inset_mm`` (the top and bottom node of its
octahedron), its four side nodes on the mid-plane z = z_mid, the camber height at the spar
column (z = 0 for a symmetric section). With several layers the inner layers are regular cubes
stacked about z_mid and only the outer half-layers stretch to the surfaces.
With the torque tube enabled, the spar column's stringer and its spar-sheet struts, which all
meet on the tube axis, are left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fabgen.tolerance import tol

from fabgen.airfoil import Airfoil, naca4
from fabgen.errors import SpecError
from fabgen.lattice import Family, Lattice, build_lattice, conformal_map
from fabgen.lattice.interface import join_kelvin
from fabgen.spec import StrutFamily, WingSpecFile
from fabgen.spec import min_region_strut_width_mm  # noqa: F401  (its old home; the spec's own check)


@dataclass(frozen=True, slots=True, kw_only=True)
class CellGrid:
    """Where the cells are.

    x0_mm : x of the forward face of chordwise column 0 [mm]
    pitch_mm : cell pitch [mm]
    n_chord, n_span : populated columns (chordwise) and cells (spanwise)
    spar_column : chordwise index of the spar column (torque-tube axis at its centre)
    z_mid_mm : height of the lattice's centre plane [mm]; with one layer (or an odd number)
        the mid-plane of the (middle) layer, where the spar sheet and the torque tube lie
    n_layers : cell layers through the thickness
    """

    x0_mm: float
    pitch_mm: float
    n_chord: int
    n_span: int
    spar_column: int
    z_mid_mm: float
    n_layers: int = 1

    def layer_mid_planes_mm(self) -> np.ndarray:
        """z of each layer's mid-plane (spar sheets) [mm], bottom to top."""
        return self.z_mid_mm + (np.arange(self.n_layers) + 0.5 - self.n_layers / 2) * self.pitch_mm

    def column_centres_mm(self) -> np.ndarray:
        return self.x0_mm + (np.arange(self.n_chord) + 0.5) * self.pitch_mm

    def rib_positions_mm(self) -> np.ndarray:
        """y of each rib plane [mm] (cell centres)."""
        return (np.arange(self.n_span) + 0.5) * self.pitch_mm

    @property
    def x_end_mm(self) -> float:
        return self.x0_mm + self.n_chord * self.pitch_mm

    @property
    def span_mm(self) -> float:
        return self.n_span * self.pitch_mm

    @property
    def tube_axis_x_mm(self) -> float:
        return self.x0_mm + (self.spar_column + 0.5) * self.pitch_mm

    @property
    def tube_layer(self) -> int:
        """The layer whose mid-plane (sheet level) the torque tube lies in: the middle one (of
        an even count, the upper of the two middle layers)."""
        return self.n_layers // 2

    @property
    def tube_axis_z_mm(self) -> float:
        """z of the torque tube's axis [mm]: the tube layer's mid-plane (z_mid for an odd layer
        count)."""
        return float(self.layer_mid_planes_mm()[self.tube_layer])


@dataclass(frozen=True, slots=True, kw_only=True)
class WingGeometry:
    """The section, its inset (node surface), the cell grid and the lattice [mm]."""

    spec: WingSpecFile
    airfoil: Airfoil
    inset: Airfoil
    grid: CellGrid
    lattice: Lattice


def zip_tie_radius_mm(spec: WingSpecFile) -> float:
    """Radius of a cable-tie passage (a round hole) [mm]: the tie's band (``joints.zip_tie_width_mm``
    x ``zip_tie_thickness_mm``) passes on its diagonal with ``zip_tie_clearance_mm`` in the
    smallest hole the cut tolerance allows (drawn ``machine.cut_tolerance_mm`` larger), and
    never below the machine's smallest hole. The defaults give 2.69 + 0.2 + 0.13 = 3.02 mm."""
    jt, m = spec.joints, spec.machine
    diagonal = math.hypot(jt.zip_tie_width_mm, jt.zip_tie_thickness_mm)
    return max(m.min_hole_mm, diagonal + jt.zip_tie_clearance_mm + m.cut_tolerance_mm) / 2


def _tie_web_mm(spec: WingSpecFile) -> float:
    """Material left around a tie passage [mm]: the minimum feature size, at least the kerf."""
    return max(spec.joints.min_feature_mm, spec.machine.kerf_mm)


def machine_web_mm(spec: WingSpecFile) -> float:
    """The machine's narrowest material [mm] (``machine.min_web_mm``, at least the kerf and
    what the smoothing's opening removes): the review's error limit, and a snap-fit arm's
    width, the one flexure drawn narrower than ``joints.min_feature_mm``."""
    return max(spec.machine.min_web_mm, spec.machine.kerf_mm, 2 * smoothing_radius_mm(spec))


def smoothing_radius_mm(spec: WingSpecFile) -> float:
    """Radius [mm] of the opening that smooths a part's outline (removes slivers): the inside
    radius, at most 0.4 x the narrowest strut width (:func:`narrowest_strut_width_mm`)."""
    return min(spec.machine.min_inside_radius_mm, 0.4 * narrowest_strut_width_mm(spec))


def narrowest_strut_width_mm(spec: WingSpecFile) -> float:
    """The narrowest strut the spec asks for [mm]: ``structure.strut_width_mm`` and every
    ``structure.strut_regions`` width."""
    st = spec.structure
    return min([st.strut_width_mm] + [r.strut_width_mm for r in st.strut_regions
                                      if r.strut_width_mm is not None])


def narrowest_kept_mm(spec: WingSpecFile) -> float:
    """The narrowest material a part's outline keeps [mm]: the minimum feature, at least the
    kerf and what the smoothing's opening removes (twice its radius)."""
    return max(_tie_web_mm(spec), 2 * smoothing_radius_mm(spec))


def rib_cap_width_mm(spec: WingSpecFile) -> float:
    """In-plane width of the rib halves' surface cap [mm]: the spec's, else the narrowest band
    the outline keeps (:func:`narrowest_kept_mm`, plus the web margin: a curved band, its arcs
    flattened), at most the strut width. The rib caps carry the skin (a
    few MPa); the stringer caps carry the wing's bending and stay strut-wide unless the spec
    says (:func:`stringer_cap_width_mm`): the frame model's E_f moves 0.1 % and its torsion
    0.7 % with the rib caps 0.72 x as wide, 22 % and 17 % with the stringer caps."""
    st = spec.structure
    if st.rib_cap_width_mm is not None:
        return st.rib_cap_width_mm
    return min(st.strut_width_mm, narrowest_kept_mm(spec) + tol.web_margin_mm)


def stringer_cap_width_mm(spec: WingSpecFile) -> float:
    """In-plane width of the stringer halves' surface cap [mm]: the spec's
    ``structure.stringer_cap_width_mm``, else the (nominal) strut width."""
    st = spec.structure
    return st.strut_width_mm if st.stringer_cap_width_mm is None else st.stringer_cap_width_mm


def cap_widths_mm(spec: WingSpecFile, cap_family: np.ndarray) -> np.ndarray:
    """(c,) in-plane width [mm] of each surface cap by the plane it lies in: rib caps
    :func:`rib_cap_width_mm`, stringer caps :func:`stringer_cap_width_mm`."""
    return np.where(np.asarray(cap_family) == Family.RIB, rib_cap_width_mm(spec),
                    stringer_cap_width_mm(spec))


#: the lattice's strut family each ``structure.strut_regions`` family names (None: every strut)
_REGION_FAMILY = {StrutFamily.ALL: None, StrutFamily.RIB: Family.RIB,
                  StrutFamily.STRINGER: Family.STRINGER, StrutFamily.SPAR: Family.SPAR}


def strut_widths_mm(spec: WingSpecFile, lattice: Lattice) -> np.ndarray:
    """(s,) float64 in-plane width [mm] of every strut of ``lattice`` (read-only):
    ``structure.strut_width_mm``, or that of the last ``structure.strut_regions`` entry whose
    cells hold the strut's owning cell (``lattice.cells[lattice.strut_cell]``: chord column,
    spanwise cell, layer; every layer) and whose family takes its plane."""
    widths = np.full(lattice.n_struts, spec.structure.strut_width_mm)
    regions = spec.structure.strut_regions
    if regions:
        owner = lattice.cells[lattice.strut_cell]  # (s, 3) chord, span, layer indices
        for region in regions:  # later regions win
            (c0, c1), (s0, s1) = region.chord_cells, region.span_cells
            inside = ((owner[:, 0] >= c0) & (owner[:, 0] < c1)
                      & (owner[:, 1] >= s0) & (owner[:, 1] < s1))
            family = _REGION_FAMILY[region.family]
            if family is not None:
                inside &= lattice.strut_family == family
            widths[inside] = region.strut_width_mm
    widths.setflags(write=False)
    return widths


def strut_plan_area_mm2(lengths_mm: np.ndarray, widths_mm: np.ndarray) -> float:
    """Sum of length x width [mm^2] of struts (s,) [mm], (s,) [mm]: summed width by width, so
    that struts of one width give exactly ``lengths.sum() * width``."""
    lengths_mm, widths_mm = np.asarray(lengths_mm), np.asarray(widths_mm)
    if widths_mm.ndim == 0:
        return float(lengths_mm.sum() * widths_mm)
    return float(sum(lengths_mm[widths_mm == w].sum() * w for w in np.unique(widths_mm)))


def check_strut_regions(spec: WingSpecFile, grid: CellGrid) -> None:
    """Raise SpecError for a ``structure.strut_regions`` entry that reaches past the cell
    grid's chordwise columns (the spec checks the rest when it loads)."""
    for k, region in enumerate(spec.structure.strut_regions):
        if region.chord_cells[1] > grid.n_chord:
            raise SpecError(f"structure.strut_regions[{k}].chord_cells ="
                            f" {list(region.chord_cells)}: end must be <= {grid.n_chord} (this"
                            f" section has {grid.n_chord} chordwise cell columns)")


def tie_hole_height_mm(spec: WingSpecFile) -> float:
    """Centre of a foot's tie passage above the spar sheet's mid-plane [mm]: a web below the
    hole, and room for the band to bend down to the sheet's holes on its bend radius."""
    jt = spec.joints
    t = spec.structure.sheet_thickness_mm
    r = zip_tie_radius_mm(spec)
    bend_c = jt.zip_tie_bend_radius_mm + jt.zip_tie_thickness_mm / 2  # band centreline radius
    return t / 2 + max(_tie_web_mm(spec) + tol.web_margin_mm + r, bend_c,
                       r + spec.machine.slot_clearance_mm)


def foot_pad_height_mm(spec: WingSpecFile) -> float:
    """How far a rib or stringer half's foot pad reaches above the spar sheet's mid-plane [mm]:
    the tie passage (:func:`tie_hole_height_mm`) and a web above it."""
    return (tie_hole_height_mm(spec) + zip_tie_radius_mm(spec) + _tie_web_mm(spec)
            + tol.web_margin_mm)


def cell_grid(spec: WingSpecFile, inset: Airfoil, section: Airfoil | None = None, *,
              _probe: bool = False) -> CellGrid:
    """Choose the populated chordwise columns (a contiguous run around the spar column).

    inset : the airfoil the nodes lie on; section : the one the parts fill (the airfoil less the
    skin; default ``inset``). A column is populated where its centre leaves room for a cell
    (``min_cell_height_mm``), its faces for the struts above the node line and, on a one-layer
    wing, for the parts' foot pads above the spar sheet (:func:`foot_pad_height_mm`).
    """
    section = section or inset
    p = spec.lattice.pitch_mm
    x_spar = spec.torque_tube.x_fraction * spec.wing.chord_mm
    z_mid = float(inset.camber(x_spar))
    half_min = spec.min_cell_height_mm / 2
    w = spec.structure.strut_width_mm
    n = spec.lattice.layers
    foot = foot_pad_height_mm(spec) if n == 1 else 0.0
    z_top_mid = z_mid + (n / 2 - 0.5) * p  # mid-plane of the top layer
    z_bot_mid = z_mid - (n / 2 - 0.5) * p

    def room(k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(inside the chord, centre tall enough, faces with room) per column offset k."""
        xc = x_spar + k * p
        inside = (xc - p / 2 >= inset.x_min) & (xc + p / 2 <= inset.x_max)
        centre = (inset.z_upper(xc) - z_top_mid >= half_min) & (z_bot_mid - inset.z_lower(xc) >= half_min)
        faces = np.ones_like(inside)
        for xf in (xc - p / 2, xc + p / 2):
            faces &= (inset.z_upper(xf) - z_top_mid >= w) & (z_bot_mid - inset.z_lower(xf) >= w)
            faces &= (section.z_upper(xf) - z_top_mid >= foot) & (z_bot_mid - section.z_lower(xf) >= foot)
        return inside, centre, faces

    reach = int(np.ceil(spec.wing.chord_mm / p)) + 1
    ks = np.arange(-reach, reach + 1)
    inside, tall, faces = room(ks)
    ok = inside & tall & faces
    centre = reach  # index of k = 0
    if not (inside[centre] and tall[centre]):
        raise SpecError(
            f"torque_tube.x_fraction = {spec.torque_tube.x_fraction:g}: the section there is too"
            f" thin for {n} cell layer(s) of pitch {p:g} mm (needs"
            f" {(n - 1) * p + spec.min_cell_height_mm:g} mm of inset height, has {float(inset.thickness(x_spar)):.4g} mm); use a smaller"
            " lattice.pitch_mm or a thicker section")
    if not faces[centre]:
        xf = np.array([x_spar - p / 2, x_spar + p / 2])
        have = float(min(np.min(section.z_upper(xf) - z_top_mid), np.min(z_bot_mid - section.z_lower(xf))))
        raise SpecError(
            f"torque_tube.x_fraction = {spec.torque_tube.x_fraction:g}: the faces of the cell column"
            f" there (x = {xf[0]:.4g}, {xf[1]:.4g} mm) leave {have:.3g} mm above the mid-plane;"
            f" the struts need {w:g} mm and the parts' foot pads {foot:.3g} mm (half the sheet,"
            " the zip-tie hole and two strut widths); use a smaller lattice.pitch_mm, a thicker"
            " section or thinner struts")
    lo = centre
    while lo - 1 >= 0 and ok[lo - 1]:
        lo -= 1
    hi = centre
    while hi + 1 < len(ks) and ok[hi + 1]:
        hi += 1
    if hi == lo and n == 1 and not _probe:
        why = (" (the one the torque tube runs through), so no stringer or spar sheet joins the"
               " ribs" if spec.torque_tube.enabled else
               ": one cell deep, its frame is a mechanism, not a wing box")
        raise SpecError(
            f"lattice.pitch_mm = {p:g}: the section holds only the spar column of cells here"
            f"{why}; use pitch_mm <="
            f" {_pitch_for_columns(spec, inset, section, 3 if spec.torque_tube.enabled else 2):.3g}")
    if hi == lo + 1 and n == 1 and spec.torque_tube.enabled and not _probe:
        raise SpecError(
            f"lattice.pitch_mm = {p:g}: the section holds only the spar column and one more"
            " column of cells here; the tube's column has no stringer or spar strut on its axis,"
            " so one line of stringers is the whole wing box: a mechanism in bending (E_f under"
            " 1 MPa in the airfoil corpus); use pitch_mm <="
            f" {_pitch_for_columns(spec, inset, section, 3):.3g}")
    k_first = ks[lo]
    return CellGrid(x0_mm=float(x_spar + (k_first - 0.5) * p), pitch_mm=p,
                    n_chord=int(hi - lo + 1), n_span=spec.half_span_cells,
                    spar_column=int(-k_first), z_mid_mm=z_mid, n_layers=n)


def _pitch_for_columns(spec: WingSpecFile, inset: Airfoil, section: Airfoil,
                       columns: int) -> float:
    """The largest pitch [mm] (on a 0.1 mm step, down to a third of the spec's) at which the
    section holds ``columns`` columns of cells, the spar column among them."""
    from dataclasses import replace

    p = spec.lattice.pitch_mm
    for q in np.arange(np.floor(10 * p) / 10 - 0.1, p / 3, -0.1):
        trial = replace(spec, lattice=replace(spec.lattice, pitch_mm=float(q)))
        try:
            if cell_grid(trial, inset, section, _probe=True).n_chord >= columns:
                return float(q)
        except SpecError:
            continue
    return p / 3


def cell_labels(spec: WingSpecFile, grid: CellGrid) -> tuple[np.ndarray, list[str]]:
    """(n_chord, n_span, 1) labels (1-based into the returned cell-type names) from the regions."""
    names = [spec.lattice.cell.value]
    labels = np.ones((grid.n_chord, grid.n_span, grid.n_layers), dtype=np.int8)
    for k, region in enumerate(spec.lattice.regions):
        c0, c1 = region.chord_cells
        if c1 > grid.n_chord:
            raise SpecError(f"lattice.regions[{k}].chord_cells = {list(region.chord_cells)}: end"
                            f" must be <= {grid.n_chord} (this section has {grid.n_chord}"
                            " chordwise cell columns)")
        if spec.torque_tube.enabled and c0 <= grid.spar_column < c1 \
                and region.cell.value != "cuboct":
            raise SpecError(f"lattice.regions[{k}].chord_cells = {list(region.chord_cells)}: must"
                            f" not include the torque-tube column {grid.spar_column} (its cells"
                            " carry the tube bearings and must be cuboct)")
        if region.cell.value not in names:
            names.append(region.cell.value)
        s0, s1 = region.span_cells
        labels[c0:c1, s0:s1, :] = names.index(region.cell.value) + 1
    return labels, names


def naca_section(spec: WingSpecFile) -> Airfoil:
    """The spec's NACA 4-digit section at its chord [mm] (a spec without a ``.dat`` file)."""
    return naca4(spec.airfoil.naca, chord_mm=spec.wing.chord_mm,
                 points_per_side=spec.airfoil.points_per_side)


def build_wing(spec: WingSpecFile, airfoil: Airfoil) -> WingGeometry:
    """The wing's grid and conformal lattice from a validated spec and its section.

    airfoil : the section at the spec's chord [mm] (:func:`naca_section`, or a ``.dat`` file read
        by :func:`fabgen.io.airfoil_dat.read_dat` and scaled; :func:`fabgen.pipeline.load_section`
        chooses)
    """
    inset = airfoil.inset(spec.surface_inset_mm)
    grid = cell_grid(spec, inset, airfoil.inset(spec.skin.thickness_mm))
    labels, names = cell_labels(spec, grid)
    check_strut_regions(spec, grid)
    regular = join_kelvin(build_lattice(labels, names, grid.pitch_mm))  # Kelvin regions joined
    z_mid = grid.z_mid_mm

    n, p = grid.n_layers, grid.pitch_mm
    inner = n / 2 - 0.5  # |s| up to here is regular (cell units from the centre plane)

    def z_of(x: np.ndarray, w: np.ndarray) -> np.ndarray:
        s = w - n / 2
        up = inset.z_upper(x) - (z_mid + inner * p)  # top mid-plane to the upper node surface
        down = (z_mid - inner * p) - inset.z_lower(x)
        outer = 2 * (np.abs(s) - inner)  # 0 on the outer mid-planes, 1 on the surfaces
        return np.where(s > inner, z_mid + inner * p + outer * up,
                        np.where(s < -inner, z_mid - inner * p - outer * down, z_mid + s * p))

    lattice = conformal_map(regular, z_of, pitch_mm=grid.pitch_mm, x0_mm=grid.x0_mm)
    if spec.torque_tube.enabled:
        owner = lattice.cells[lattice.strut_cell]
        column = (owner[:, 0] == grid.spar_column) & (owner[:, 2] == grid.n_layers // 2)
        on_axis = column & np.isin(lattice.strut_family, (Family.STRINGER, Family.SPAR))
        lattice = lattice.keep_struts(~on_axis)
    return WingGeometry(spec=spec, airfoil=airfoil, inset=inset, grid=grid, lattice=lattice)
