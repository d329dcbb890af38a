"""The wing's frame model: the lattice's own nodes and struts in SI units, plus the torque tube.

Conventions (DESIGN.md): x chordwise from the leading edge, y spanwise from the root, z up. The
geometry layer is in mm; everything here is SI (m, N, Pa, kg).

* Struts: rectangular section, each strut's width in the part's plane
  (:func:`fabgen.wing.strut_widths_mm`: ``strut_width_mm``, or its ``strut_regions`` entry's) by
  ``sheet_thickness_mm`` normal to it. The roll angle turns each strut's local z onto its part plane's normal, so
  ``inertia_y = w t^3 / 12`` is the out-of-plane bending inertia and ``inertia_z = t w^3 / 12`` the
  in-plane one; J by the rectangular-section series formula; shear areas 5/6 A.
* Surface caps (``caps=True``, the default): the cap strip every rib and stringer part is cut with
  along the skin, as beams between the part's consecutive surface nodes
  (:func:`fabgen.lattice.caps.surface_caps`), rolled into the part's plane like its struts; the
  stringer caps ``stringer_cap_width_mm`` (default strut-wide), the rib caps as narrow as cut
  (:func:`fabgen.wing.cap_widths_mm`).
  The paper's model has struts only (``caps=False``).
* Nodes: the spec's rigid node radius on every lattice node (the solver's rigid end zones).
* Released crossings (``released_nodes``, the slot crossings the fit check finds not seated,
  :attr:`fabgen.model3d.FitReport.unseated_nodes`): the model follows the parts as cut, so a
  crossing that does not seat is no rigid node. Each released lattice node gets a copy (same
  place, same rigid radius, numbered right after the lattice's nodes) and every stringer-family
  element meeting there (struts and surface caps) moves to the copy; the rib's elements, the
  spar sheet's and any other family stay on the original. The rib and the stringer then share
  nothing there (not even a pin: a seat gap carries no load until it closes, which a linear
  model cannot follow). Node masses stay where they are: the lumped masses of a released node
  go on its original, the copy has none, so the total is unchanged.
* Torque tube (when enabled): beam elements along its axis (x = tube_axis_x, z = tube_axis_z) with nodes
  at the root (y = 0) and at each rib station. At each rib except the tip a *bearing*: four pin-like
  spokes from the tube node to the rib diamond's four nodes (in the layer the tube runs through),
  stiff axially (they carry the radial bearing forces) with negligible bending and torsion
  stiffness, so the tube turns freely about its axis and slides along it. At the tip rib the cap
  plate joins the tube rigidly to every node of the tip rib off its axis
  (``torque_tube.tip_cap = "plate"``) or
  to the tip rib's four diamond nodes (``"diamond"``): spokes with the tube's full section.
* Lumped masses (modal only): the cut parts' material beyond struts and caps at its nearest
  node (``joint_node_mass_kg``); the cable ties and pins of the joints at their nearest nodes
  (``hardware_node_mass_kg``); the skin (``lumped_mass.skin_g``, or the skin area x thickness x
  density when None) and any other hardware (``lumped_mass.hardware_g``) spread evenly over the
  surface nodes (the lattice's top and bottom nodes).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from fabgen import load_paths as lp
from fabgen.solver import FrameModel
from fabgen.errors import GeometryError, ModelError
from fabgen.lattice.build import lookup_nodes
from fabgen.lattice.caps import cap_lengths_mm, surface_caps
from fabgen.wing import cap_widths_mm, strut_plan_area_mm2, strut_widths_mm
from fabgen.lattice.cells import GRID, Family
from fabgen.mass import mass_kg
from fabgen.spec import TipCap

MM = 1e-3
#: spoke bending/torsion stiffness relative to the strut's: "negligible" but not singular
PIN_SPOKE_FACTOR = 1e-6
#: density [kg/m^3] of the bearing and tip-cap spokes. They model joints whose mass is counted
#: elsewhere (tube, parts), so it is only a token: Frame3DD refuses a density <= 0 (its exit 59).
#: On the dmw-2017 wing (100 spokes, 8.9e-5 m^3) it adds 8.9e-8 g to 404 g (2e-10 of the mass).
SPOKE_DENSITY_KG_M3 = 1e-6


class ElementKind(enum.IntEnum):
    STRUT = 0
    TUBE = 1
    BEARING_SPOKE = 2
    CAP_SPOKE = 3
    SURFACE_CAP = 4


def rectangle_section(width: float, thickness: float) -> dict[str, float]:
    """Section properties of a ``width`` x ``thickness`` rectangle [m] -> SI.

    Local y along the width, local z along the thickness: A [m^2], shear areas 5/6 A,
    Iy = w t^3/12 (bending about local y, out of the part plane), Iz = t w^3/12 [m^4] and the
    St Venant constant J = a b^3 (1/3 - 0.21 (b/a)(1 - (b/a)^4 / 12)) with a >= b [m^4]
    (within 0.5 % of the exact series for every aspect ratio).
    """
    a, b = max(width, thickness), min(width, thickness)
    area = width * thickness
    j = a * b**3 * (1.0 / 3.0 - 0.21 * (b / a) * (1.0 - (b / a) ** 4 / 12.0))
    return {"area": area, "shear_area": 5.0 / 6.0 * area, "inertia_y": width * thickness**3 / 12.0,
            "inertia_z": thickness * width**3 / 12.0, "torsion_j": j}


def square_strut_model(lattice, supports: np.ndarray, *, strut_mm: float, youngs_modulus_pa: float,
                       poisson_ratio: float, density_kg_m3: float = 0.0,
                       node_radius_mm: float = 0.0, shear_deformation: bool = False) -> FrameModel:
    """SI frame model of a bare lattice [mm]: every strut a ``strut_mm`` square, one material,
    the same rigid node radius everywhere (for blocks and bricks; a wing uses :func:`wing_frame`)."""
    sec = rectangle_section(strut_mm * MM, strut_mm * MM)
    return FrameModel(
        nodes=lattice.nodes * MM, elements=lattice.struts, area=sec["area"],
        shear_area_y=sec["shear_area"], shear_area_z=sec["shear_area"], torsion_j=sec["torsion_j"],
        inertia_y=sec["inertia_y"], inertia_z=sec["inertia_z"], youngs_modulus=youngs_modulus_pa,
        shear_modulus=youngs_modulus_pa / (2.0 * (1.0 + poisson_ratio)), density=density_kg_m3,
        supports=supports, node_radius=node_radius_mm * MM, shear_deformation=shear_deformation)


def tube_section(outer_diameter: float, wall: float) -> dict[str, float]:
    """Thin-walled circular tube [m] -> A [m^2], I [m^4] (both axes), J = 2I, shear area A/2."""
    d_in = outer_diameter - 2.0 * wall
    area = np.pi / 4.0 * (outer_diameter**2 - d_in**2)
    inertia = np.pi / 64.0 * (outer_diameter**4 - d_in**4)
    return {"area": area, "shear_area": area / 2.0, "inertia_y": inertia, "inertia_z": inertia,
            "torsion_j": 2.0 * inertia}


def roll_to_normal(nodes: np.ndarray, elements: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(m,) roll angles [rad] that turn each element's local z onto ``normal`` (m, 3).

    Uses Frame3DD's unrolled axes (local y horizontal; for vertical members y = global Y), so the
    result is independent of the solver's internals only through that documented convention.
    A normal parallel to the element gives roll 0.
    """
    d = nodes[elements[:, 1]] - nodes[elements[:, 0]]
    x = d / np.linalg.norm(d, axis=1)[:, None]
    cx, cy, cz = x.T
    vertical = np.abs(cz) >= 1.0 - 1e-14
    den = np.sqrt(np.where(vertical, 1.0, 1.0 - cz * cz))
    y0 = np.stack([-cy / den, cx / den, np.zeros_like(cx)], axis=1)
    z0 = np.stack([-cx * cz / den, -cy * cz / den, den], axis=1)
    s = np.sign(cz)
    y0[vertical] = [0.0, 1.0, 0.0]
    z0[vertical] = np.stack([-s[vertical], 0 * s[vertical], 0 * s[vertical]], axis=1)
    n = normal - np.einsum("ij,ij->i", normal, x)[:, None] * x
    return np.arctan2(-np.einsum("ij,ij->i", n, y0), np.einsum("ij,ij->i", n, z0))


@dataclass(frozen=True, slots=True, kw_only=True)
class WingFrame:
    """The wing as a frame model (SI) with the node sets the load cases need.

    model : FrameModel, no supports (each load case sets its own)
    kind : (m,) int8 :class:`ElementKind` per element; lattice struts first, in the lattice's order,
        then the surface caps, then the tube and its spokes
    element_strut : (m,) int64 the lattice strut each STRUT element is (its index in
        ``lattice.struts``, so ``strut_widths_mm(spec, lattice)[element_strut[e]]`` is its width
        [mm]); -1 for every other element
    n_lattice_nodes : lattice nodes are 0..n-1 in the lattice's order; then the released nodes'
        copies (``released_copies``); tube nodes follow
    released_nodes : (r,) int64 ascending lattice nodes released (rib and stringer apart there)
    released_copies : (r,) int64 the node each one's stringer elements moved to (n + 0..r-1)
    tube_nodes : (k,) node indices along the tube, root first (empty without a tube)
    root_nodes, tip_nodes : lattice nodes on the root (y = 0) and tip (y = span) faces
    root_rib_nodes : the first rib's lattice nodes (clamped with the root face when
        ``root_fixture`` is RIB)
    root_fixture : the spec's ``bench.root_fixture``; tip_cap : ``torque_tube.tip_cap`` (None
        without a tube)
    centre_nodes : lattice nodes on the cell boundary nearest mid-span (3-point bend load)
    te_node : the aft-most node of the tip rib (torsion load)
    tip_section_nodes : the tip rib's lattice nodes (section twist fit)
    surface_nodes : lattice top/bottom nodes (lumped masses)
    axis_x_m, axis_z_m : torque-tube axis [m]; span_m : lattice span between the end faces [m]
    width_m, height_m : the wing's chord and its section's greatest thickness [m] (the paper's
        "chord-wise width of the wing" and "height of the wing" in E_f)
    lattice_width_m, lattice_height_m : the lattice's chordwise and vertical extents [m]
    strut_mass_kg, cap_mass_kg, joint_mass_kg, tube_mass_kg, skin_mass_kg, hardware_mass_kg :
        masses [kg]; joint_mass_kg is the cut parts' material beyond struts and caps (lumped)
    """

    model: FrameModel
    kind: np.ndarray
    n_lattice_nodes: int
    tube_nodes: np.ndarray
    root_nodes: np.ndarray
    root_rib_nodes: np.ndarray
    root_fixture: object
    tip_cap: object
    tip_nodes: np.ndarray
    centre_nodes: np.ndarray
    te_node: int
    tip_section_nodes: np.ndarray
    surface_nodes: np.ndarray
    axis_x_m: float
    axis_z_m: float
    span_m: float
    width_m: float
    height_m: float
    lattice_width_m: float
    lattice_height_m: float
    tube_length_m: float
    strut_mass_kg: float
    cap_mass_kg: float
    joint_mass_kg: float
    tube_mass_kg: float
    skin_mass_kg: float
    hardware_mass_kg: float
    released_nodes: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    released_copies: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    connections: object = None  # fabgen.as_built.Connections: copy k is node n_lattice_nodes + k
    part_names: tuple = ()  # as built: the part instances' names
    element_part: np.ndarray | None = None  # as built: (struts + caps,) part of each element
    element_strut: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    @property
    def n_copies(self) -> int:
        """Part nodes after the lattice's: released copies, or one per as-built connection."""
        return self.released_copies.size if self.connections is None else len(self.connections)

    @property
    def has_tube(self) -> bool:
        return self.tube_nodes.size > 0

    def lattice_only(self) -> FrameModel:
        """The lattice's struts and caps (nodes 0..n_lattice_nodes-1 and the released nodes'
        copies), no tube, no lumped mass."""
        m = self.model
        keep = np.isin(self.kind, (ElementKind.STRUT, ElementKind.SURFACE_CAP))
        n = self.n_lattice_nodes + self.n_copies
        per_el = {k: getattr(m, k)[keep] for k in (
            "area", "torsion_j", "inertia_y", "inertia_z", "youngs_modulus", "shear_modulus",
            "shear_area_y", "shear_area_z", "roll_rad", "density", "element_extra_mass")}
        supports = np.zeros((n, 6), bool)
        if self.connections is not None:  # the tip cap's tab nodes: held only by the plate's
            # spokes, turn free of everything without it (their springs hold no rotation)
            tab = np.flatnonzero(self.connections.path == lp.path_index(lp.TIP_TAB))
            supports[self.n_lattice_nodes + tab, 3:] = True
        return FrameModel(nodes=m.nodes[:n], elements=m.elements[keep], supports=supports,
                          node_radius=m.node_radius[:n], shear_deformation=m.shear_deformation,
                          spring_nodes=m.spring_nodes, spring_stiffness=m.spring_stiffness,
                          **per_el)


def strut_mass_kg(lattice, width_mm, thickness_mm: float, density_kg_m3: float) -> float:
    """Mass of a lattice's struts as the paper counts it: node-to-node length x section x density
    [kg] (every strut once; node pads, fillets and overlaps at the nodes are not counted).

    width_mm : in-plane width [mm], one for all struts or (s,) one per strut
    (:func:`fabgen.wing.strut_widths_mm`); thickness_mm : sheet thickness [mm]
    """
    area_mm2 = strut_plan_area_mm2(lattice.strut_lengths(), width_mm)
    return float(mass_kg(area_mm2 * thickness_mm, density_kg_m3))


def skin_mass_kg(wing, as_built=None) -> float:
    """Skin mass [kg]: the spec's ``lumped_mass.skin_g``, else the cut strips' (``as_built``'s,
    :func:`fabgen.skin.cut_skin_mass_kg`), else (no parts, or strips that cannot be made)
    wetted area x thickness x density with area = airfoil perimeter x (span + 2 x overlap
    per seam).
    """
    spec = wing.spec
    if spec.lumped_mass.skin_g is not None:
        return spec.lumped_mass.skin_g * 1e-3
    if as_built is not None and as_built.skin_mass_kg is not None:
        return as_built.skin_mass_kg
    seams = max(wing.grid.n_span - 1, 0)
    area_mm2 = wing.airfoil.perimeter() * (wing.grid.span_mm + 2.0 * spec.skin.overlap_mm * seams)
    return float(mass_kg(area_mm2 * spec.skin.thickness_mm, spec.skin.density_kg_m3))


def release_nodes(n_nodes: int, elements: np.ndarray, family: np.ndarray,
                  released_nodes) -> tuple[np.ndarray, np.ndarray]:
    """Separate the stringer from the rib at each released node (see the module docstring).

    n_nodes : lattice nodes; elements : (m, 2) int64 the lattice's struts and caps; family : (m,)
    their :class:`Family`; released_nodes : lattice node indices (any order, repeats ignored).
    Returns ((r,) int64 the released nodes ascending, (m, 2) int64 the elements with each
    stringer-family end at a released node moved to its copy ``n_nodes + k``).
    Raises ModelError for an index outside the lattice or a node that is not a crossing (no
    stringer element, or nothing else, meets it: its copy, or what is left, would be loose).
    """
    released = np.unique(np.asarray(released_nodes, dtype=np.int64).reshape(-1))
    if released.size == 0:
        return released, elements
    if released[0] < 0 or released[-1] >= n_nodes:
        bad = released[(released < 0) | (released >= n_nodes)]
        raise ModelError(f"released_nodes: {bad.tolist()} not lattice nodes (0..{n_nodes - 1})")
    copy_of = np.full(n_nodes, -1, np.int64)
    copy_of[released] = n_nodes + np.arange(released.size)
    stringer = (family == Family.STRINGER)[:, None]
    at = copy_of[elements] >= 0
    moved = stringer & at
    has_s = np.zeros(n_nodes, bool)
    has_o = np.zeros(n_nodes, bool)
    has_s[elements[moved]] = True
    has_o[elements[~stringer & at]] = True
    loose = released[~(has_s[released] & has_o[released])]
    if loose.size:
        raise ModelError(f"released_nodes: {loose.tolist()} are not crossings (a release needs a"
                         f" stringer element and another part's element at the node)")
    return released, np.where(moved, copy_of[elements], elements)


def rib_node(n_lat: int, conn, as_built, nodes: np.ndarray) -> np.ndarray:
    """``nodes`` (lattice indices, any shape) moved to the rib's own node where another part
    keeps the lattice node (the upper rib half's where both halves meet the spar sheet)."""
    kinds = np.array([name.split("@")[0] for name in as_built.part_names])
    rib = np.isin(kinds[conn.joined], ("RU", "RL"))
    upper = kinds[conn.joined] == "RU"
    mine = np.full(n_lat, -1, np.int64)
    for pick in (rib & ~upper, rib & upper):  # the upper half wins
        mine[conn.node[pick]] = n_lat + np.flatnonzero(pick)
    out = np.asarray(nodes)
    return np.where(mine[out] >= 0, mine[out], out)


def wing_frame(wing, *, shear_deformation: bool = False, caps: bool = True,
               joint_node_mass_kg: np.ndarray | None = None,
               hardware_node_mass_kg: np.ndarray | None = None,
               tip_mass_kg: float = 0.0, released_nodes=(), as_built=None) -> WingFrame:
    """Build the frame model of a :class:`fabgen.wing.WingGeometry` (see the module docstring).

    joint_node_mass_kg : (n_lattice_nodes,) [kg] the cut parts' material beyond their struts and
        caps (pads, snap-fits, nose, tail, bearings), lumped on the lattice nodes
        (:func:`fabgen.analysis.part_mass.joint_node_mass_kg`); None: struts and caps only.
    hardware_node_mass_kg : (n_lattice_nodes,) [kg] the cable ties and pins at their joints
        (:func:`fabgen.analysis.part_mass.hardware_node_mass_kg`), beside the spec's
        ``lumped_mass.hardware_g`` spread over the surface nodes; None: that only.
    tip_mass_kg : [kg] the tip cap plate and its shaft collar, on the tube's tip node (where the
        plate joins the tube to the tip rib); counted as hardware. 0 without a tube.
    released_nodes : lattice node indices of the crossings that do not seat
        (:attr:`fabgen.model3d.FitReport.unseated_nodes`): rib and stringer share no node there
        (:func:`release_nodes`); empty (the default): every crossing is a rigid node.
    as_built : the wing the parts make (:class:`fabgen.as_built.AsBuilt`): every part gets its
        own node where it meets another, joined to the part keeping the lattice node by
        springs from its load path (:mod:`fabgen.analysis.connections`; the unseated crossings
        are among them, so ``released_nodes`` must be empty); its masses replace
        ``joint_node_mass_kg``, ``hardware_node_mass_kg`` and ``tip_mass_kg``. None: the
        lattice's nodes are rigid joints of every part meeting there.
    """
    spec, lat, grid = wing.spec, wing.lattice, wing.grid
    if as_built is not None:
        if len(released_nodes):
            raise ModelError("released_nodes and as_built: the as-built connections release"
                             " the unseated crossings themselves")
        joint_node_mass_kg = as_built.joint_node_mass_kg
        hardware_node_mass_kg = as_built.hardware_node_mass_kg
        tip_mass_kg = as_built.tip_mass_kg
    st, mat = spec.structure, spec.material
    nodes = lat.nodes * MM
    n_lat = len(nodes)
    struts = lat.struts
    sec = rectangle_section(st.strut_width_mm * MM, st.sheet_thickness_mm * MM)
    fam = lat.strut_family
    widths = strut_widths_mm(spec, lat)  # (s,) [mm]; then the caps'
    kind = [np.full(len(struts), ElementKind.STRUT, np.int8)]
    cap_mass = 0.0
    if caps:
        cap_pairs, cap_family = surface_caps(lat)
        struts = np.concatenate([struts, cap_pairs])
        fam = np.concatenate([fam, cap_family])
        kind.append(np.full(len(cap_pairs), ElementKind.SURFACE_CAP, np.int8))
        cap_w = cap_widths_mm(spec, cap_family)
        widths = np.concatenate([widths, cap_w])
        cap_mass = float(mass_kg(np.sum(cap_lengths_mm(lat, cap_pairs) * cap_w)
                                 * st.sheet_thickness_mm, mat.density_kg_m3))
    normals = np.zeros((len(struts), 3))
    for f, axis in ((Family.STRINGER, 0), (Family.RIB, 1), (Family.SPAR, 2)):
        normals[fam == f, axis] = 1.0
    other = fam == Family.NONE
    roll = roll_to_normal(nodes, struts, normals)
    roll[other] = 0.0
    if as_built is None:
        released, struts = release_nodes(n_lat, struts, fam, released_nodes)
        conn = None
        n_rel = released.size
    else:
        from fabgen.analysis.connections import split_nodes

        conn = as_built.connections
        struts = split_nodes(n_lat, struts, as_built.element_part[:len(struts)], conn)
        released = np.asarray(as_built.unseated_nodes, np.int64)
        n_rel = len(conn)
    copy_of = conn.node if conn is not None else released  # the lattice node of each copy
    s = len(struts)
    cols = {"area": np.full(s, sec["area"]), "shear_area_y": np.full(s, sec["shear_area"]),
            "shear_area_z": np.full(s, sec["shear_area"]), "torsion_j": np.full(s, sec["torsion_j"]),
            "inertia_y": np.full(s, sec["inertia_y"]), "inertia_z": np.full(s, sec["inertia_z"]),
            "youngs_modulus": np.full(s, mat.youngs_modulus_pa),
            "shear_modulus": np.full(s, mat.g_pa), "density": np.full(s, mat.density_kg_m3),
            "roll_rad": roll}
    # the sections of the struts in strut_regions and of the caps not strut-wide (rib caps as
    # narrow as cut: fabgen.wing.rib_cap_width_mm)
    for width in np.unique(widths):
        if width == st.strut_width_mm:
            continue
        wsec = rectangle_section(width * MM, st.sheet_thickness_mm * MM)
        rows = np.flatnonzero(widths == width)
        for col, key in (("area", "area"), ("shear_area_y", "shear_area"),
                         ("shear_area_z", "shear_area"), ("torsion_j", "torsion_j"),
                         ("inertia_y", "inertia_y"), ("inertia_z", "inertia_z")):
            cols[col][rows] = wsec[key]
    elements = [struts]
    radius = [np.full(n_lat + n_rel, st.node_radius_mm * MM)]
    all_nodes = [nodes, nodes[copy_of]]
    strut_mass = strut_mass_kg(lat, widths[:lat.n_struts], st.sheet_thickness_mm,
                               mat.density_kg_m3)

    g = lat.node_grid
    y = nodes[:, 1]
    tol = 1e-6
    root = np.flatnonzero(y <= y.min() + tol)
    tip = np.flatnonzero(y >= y.max() - tol)
    span = float(y.max() - y.min())
    nz = int(g[:, 2].max())
    # mid-span: the central cell boundary (even cell count) or the central rib (odd)
    centre_gy = GRID * grid.n_span // 2 if grid.n_span % 2 == 0 else GRID * (grid.n_span // 2) + GRID // 2
    centre = np.flatnonzero(g[:, 1] == centre_gy)
    tip_rib_gy = GRID * (grid.n_span - 1) + GRID // 2
    tip_section = np.flatnonzero(g[:, 1] == tip_rib_gy)
    root_rib = np.flatnonzero(g[:, 1] == GRID // 2)
    if conn is not None:  # the fixture holds every part at the root, the axial load pulls all
        root, tip, root_rib = (np.r_[v, n_lat + np.flatnonzero(np.isin(copy_of, v))]
                               for v in (root, tip, root_rib))
    te = int(tip_section[np.argmax(nodes[tip_section, 0] - 1e-9 * nodes[tip_section, 2])])
    surface = np.flatnonzero((g[:, 2] == 0) | (g[:, 2] == nz))
    axis_x = grid.tube_axis_x_mm * MM
    axis_z = grid.tube_axis_z_mm * MM

    tube_nodes = np.zeros(0, np.int64)
    tube_mass = 0.0
    tube_length = 0.0
    tt = spec.torque_tube
    # the tip cap plate on the sheet's end nodes under its tabs, as built: the tube runs on to
    # them (the cap's node), every rib's bearing is a bearing (the tip rib's too)
    if conn is not None:  # each on its own node (pinned: fabgen.load_paths.TIP_TAB)
        tab_conn = np.flatnonzero(conn.path == lp.path_index(lp.TIP_TAB))
        tab_ends, tab_nodes = n_lat + tab_conn, conn.node[tab_conn]
    elif tt.enabled and tt.tip_cap == TipCap.PLATE:  # ideal: on the lattice's nodes, rigid
        from fabgen.tip_tabs import tab_sites

        tab_ends = tab_nodes = tab_sites(wing)
    else:
        tab_ends = tab_nodes = np.zeros(0, np.int64)
    tabs = tab_ends.size > 0
    if tt.enabled:
        ribs_y = grid.rib_positions_mm() * MM
        ty = np.concatenate([[y.min()], ribs_y] + ([nodes[tab_nodes[:1], 1]] if tabs else []))
        tn = np.column_stack([np.full(ty.size, axis_x), ty, np.full(ty.size, axis_z)])
        tube_nodes = n_lat + n_rel + np.arange(ty.size)
        all_nodes.append(tn)
        radius.append(np.zeros(ty.size))
        tsec = tube_section(tt.outer_diameter_mm * MM, tt.wall_thickness_mm * MM)
        tube_el = np.column_stack([tube_nodes[:-1], tube_nodes[1:]])
        c = grid.spar_column
        plate = tt.tip_cap == TipCap.PLATE
        # bearings (and a diamond cap)
        j = np.arange(grid.n_span - 1 if plate and not tabs else grid.n_span)
        gy = GRID * j + GRID // 2
        zc = GRID * (grid.n_layers // 2) + GRID // 2  # the tube runs through the middle layer
        col = lambda dx, dz: np.column_stack([np.full(j.size, GRID * c + dx), gy,  # noqa: E731
                                              np.full(j.size, zc + dz)])
        diamond = np.stack([lookup_nodes(g, col(0, 0)), lookup_nodes(g, col(GRID, 0)),
                            lookup_nodes(g, col(GRID // 2, -GRID // 2)),
                            lookup_nodes(g, col(GRID // 2, GRID // 2))], axis=1)  # (ribs, 4)
        if np.any(diamond < 0):
            bad = int(np.argwhere(diamond < 0)[0, 0])
            raise GeometryError(f"rib {bad}: the torque-tube bearing diamond is missing a node")
        if conn is not None:  # the bearing ring is the rib's: its spokes go to the rib's nodes
            diamond = rib_node(n_lat, conn, as_built, diamond)
        spokes = np.column_stack([np.repeat(tube_nodes[1:1 + j.size], 4), diamond.reshape(-1)])
        cap = np.zeros(len(spokes), bool)
        if tabs:  # the plate joins the tube's end to its tabs' nodes (pinned, as built)
            spokes = np.concatenate([spokes, np.column_stack(
                [np.full(tab_ends.size, tube_nodes[-1]), tab_ends])])
            cap = np.r_[cap, np.ones(tab_ends.size, bool)]
        elif plate:  # the tip cap plate joins the tube's end to every node of the tip rib
            off_axis = tip_section[np.hypot(nodes[tip_section, 0] - axis_x,
                                            nodes[tip_section, 2] - axis_z) > tol]
            if conn is not None:
                off_axis = rib_node(n_lat, conn, as_built, off_axis)
            spokes = np.concatenate([spokes, np.column_stack(
                [np.full(off_axis.size, tube_nodes[-1]), off_axis])])
            cap = np.r_[cap, np.ones(off_axis.size, bool)]
        else:  # the tip rib's own diamond, rigid
            cap[-4:] = True
        n_t, n_s = len(tube_el), len(spokes)
        pin = PIN_SPOKE_FACTOR * min(sec["inertia_y"], sec["inertia_z"])
        spoke_i = np.where(cap, tsec["inertia_y"], pin)
        spoke_j = np.where(cap, tsec["torsion_j"], pin)
        ext = {"area": np.r_[np.full(n_t, tsec["area"]), np.full(n_s, tsec["area"])],
               "shear_area_y": np.full(n_t + n_s, tsec["shear_area"]),
               "shear_area_z": np.full(n_t + n_s, tsec["shear_area"]),
               "torsion_j": np.r_[np.full(n_t, tsec["torsion_j"]), spoke_j],
               "inertia_y": np.r_[np.full(n_t, tsec["inertia_y"]), spoke_i],
               "inertia_z": np.r_[np.full(n_t, tsec["inertia_z"]), spoke_i],
               "youngs_modulus": np.full(n_t + n_s, tt.youngs_modulus_pa),
               "shear_modulus": np.full(n_t + n_s, tt.shear_modulus_pa),
               "density": np.r_[np.full(n_t, tt.density_kg_m3), np.full(n_s, SPOKE_DENSITY_KG_M3)],
               "roll_rad": np.zeros(n_t + n_s)}
        for k, v in ext.items():
            cols[k] = np.concatenate([cols[k], v])
        elements += [tube_el, spokes]
        kind += [np.full(n_t, ElementKind.TUBE, np.int8),
                 np.where(cap, ElementKind.CAP_SPOKE, ElementKind.BEARING_SPOKE).astype(np.int8)]
        tube_length = float(ty[-1] - ty[0])
        tube_mass = tube_length * tsec["area"] * tt.density_kg_m3

    all_nodes = np.concatenate(all_nodes)
    skin = skin_mass_kg(wing, as_built)
    hardware = spec.lumped_mass.hardware_g * 1e-3
    node_mass = np.zeros(len(all_nodes))
    if surface.size:
        node_mass[surface] = (skin + hardware) / surface.size
    joint_mass = 0.0
    if joint_node_mass_kg is not None:
        node_mass[:n_lat] += joint_node_mass_kg
        joint_mass = float(np.sum(joint_node_mass_kg))
    if hardware_node_mass_kg is not None:
        node_mass[:n_lat] += hardware_node_mass_kg
        hardware += float(np.sum(hardware_node_mass_kg))
    if tip_mass_kg and tt.enabled:
        node_mass[tube_nodes[-1]] += tip_mass_kg
        hardware += float(tip_mass_kg)
    springs = {}
    if conn is not None and len(conn):
        from fabgen.analysis.connections import closed_springs

        springs = closed_springs(conn, n_lat, struts, cols, sec)
    elements = np.concatenate(elements)
    element_strut = np.full(len(elements), -1, np.int64)
    element_strut[:lat.n_struts] = np.arange(lat.n_struts)  # the lattice's struts come first
    element_strut.setflags(write=False)
    model = FrameModel(nodes=all_nodes, elements=elements,
                       supports=np.zeros((len(all_nodes), 6), bool), **springs,
                       node_radius=np.concatenate(radius), node_mass=node_mass,
                       shear_deformation=shear_deformation, **cols)
    lat_nodes = nodes
    return WingFrame(
        model=model, kind=np.concatenate(kind), n_lattice_nodes=n_lat, tube_nodes=tube_nodes,
        root_nodes=root, root_rib_nodes=root_rib,
        root_fixture=spec.bench.root_fixture, tip_cap=tt.tip_cap if tt.enabled else None,
        tip_nodes=tip, centre_nodes=centre, te_node=te,
        tip_section_nodes=tip_section, surface_nodes=surface, axis_x_m=axis_x, axis_z_m=axis_z,
        span_m=span, width_m=float(wing.airfoil.x_max - wing.airfoil.x_min) * MM,
        height_m=wing.airfoil.max_thickness()[1] * MM,
        lattice_width_m=float(np.ptp(lat_nodes[:, 0])), lattice_height_m=float(np.ptp(lat_nodes[:, 2])),
        tube_length_m=tube_length, strut_mass_kg=strut_mass, cap_mass_kg=cap_mass, joint_mass_kg=joint_mass,
        tube_mass_kg=tube_mass,
        skin_mass_kg=skin, hardware_mass_kg=hardware, released_nodes=released,
        released_copies=n_lat + np.arange(released.size if conn is None else 0),
        connections=conn, part_names=() if as_built is None else tuple(as_built.part_names),
        element_part=None if as_built is None else as_built.element_part,
        element_strut=element_strut)
