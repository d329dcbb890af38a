"""The wing the parts make, as one frozen value for the structural check.

:func:`as_built` reads the cut parts (:class:`~fabgen.parts.catalog.PartCatalog`), their joint
records (:class:`~fabgen.joints.JointSet`) and the fit check
(:class:`~fabgen.model3d.FitReport`) once and gives :class:`AsBuilt`: which part every frame
element belongs to, every connection between two parts at a lattice node with its load path
(:mod:`fabgen.load_paths`), the node masses (the parts' material beyond struts and caps, the
hardware, the tip cap), the unseated crossings and the cut mass. ``verify``
(:mod:`fabgen.analysis`) takes the wing and this value and imports nothing from the
fabrication side.

Connections: at a lattice node where elements of several parts end, one part keeps the node
(the spar sheet, else the rib, else the first stringer) and each other part gets a connection
to it. Its kind comes from the joint record that joins the two parts there:

* a slot crossing of a rib half and a continuous stringer half: ``interlocked_crossing``;
* a slot crossing where the stringer is a cell cut at this rib plane: ``butt_crossing`` (the
  cell's side of the rib is the direction it leaves in);
* a snap-fit at the crossing: its barb holds the seat in tension (its link's bending);
* a foot on the spar sheet: ``foot_on_sheet``, with the tie's band in tension where tied;
* a crossing the fit check finds unseated: ``unseated_crossing`` (nothing is shared);
* no record at all: ``unrecorded`` (held rigid, counted);
* the tip cap plate on the spar sheet's end node under each pair of stringer tabs through its
  slots: ``tip_tab`` (held in translation, free to turn; the plate is the part after the last
  lattice instance, :data:`TIP_CAP_NAME`).

A tied foot is held both ways (the tie is pulled tight; the force it carries is the tie's load,
checked against its rating); a snap-fit holds a lifted seat by its link's bending (the tongue
pushes the barb along the leg onto the link's free end: 3 E I / G^3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabgen import load_paths as lp
from fabgen.errors import GeometryError
from fabgen.joints import KINDS, JointKind, JointSet
from fabgen.lattice.caps import surface_caps
from fabgen.lattice.cells import Family
from fabgen.parts.planes import Kind

_CODE = {name: i for i, name in enumerate(lp.SEPARATES)}


@dataclass(frozen=True, slots=True, kw_only=True)
class Connections:
    """Every connection between two parts at a lattice node (one row each).

    node : (k,) lattice node; keeper, joined : (k,) part instances (the one keeping the node,
    the one joined to it); path : (k,) int8 index into :data:`fabgen.load_paths.LOAD_PATHS`;
    law : (k, 6) int8 :class:`~fabgen.load_paths.Law` per global DOF; separates : (k, 6) int8
    +1 / -1 the direction along the DOF's axis in which ``joined`` leaves ``keeper`` (0 where
    the law is two-sided); spring_n_per_m : (k, 6) the spring that holds a lifted
    ``CONTACT_TIE`` or ``TIE`` [N/m] (0 elsewhere); tied : (k,) a foot a cable tie holds to the sheet
    """

    node: np.ndarray
    keeper: np.ndarray
    joined: np.ndarray
    path: np.ndarray
    law: np.ndarray
    separates: np.ndarray
    spring_n_per_m: np.ndarray
    tied: np.ndarray  # (k,) bool: a foot held by a cable tie (its z force is the tie's load)
    lift: np.ndarray  # (k,) int8: +1 / -1 the way a foot's half lifts off the sheet, 0 else

    def __len__(self) -> int:
        return int(self.node.size)

    def count(self) -> dict[str, int]:
        """Connections per load-path name."""
        return {p.name: int(np.sum(self.path == i)) for i, p in enumerate(lp.LOAD_PATHS)
                if np.any(self.path == i)}

    @classmethod
    def empty(cls) -> "Connections":
        z = np.zeros(0, np.int64)
        return cls(node=z, keeper=z, joined=z, path=np.zeros(0, np.int8),
                   law=np.zeros((0, 6), np.int8), separates=np.zeros((0, 6), np.int8),
                   spring_n_per_m=np.zeros((0, 6)), tied=np.zeros(0, bool), lift=np.zeros(0, np.int8))


@dataclass(frozen=True, slots=True, kw_only=True)
class AsBuilt:
    """What the cut parts make, for the frame model (:mod:`fabgen.analysis.frame`).

    element_part : (m,) part instance of each lattice strut, then of each surface cap (in
    :func:`fabgen.lattice.caps.surface_caps` order); -1 where no part has it
    part_names : instance names (``"RU@3"``)
    connections : the joints as the frame makes them
    joint_node_mass_kg, hardware_node_mass_kg : (n_lattice_nodes,) [kg]
    tip_mass_kg : the tip cap plate and its shaft collar [kg]
    unseated_nodes : (u,) lattice nodes of the crossings that do not seat
    cut_mass_by_family_g : the cut parts' mass per family name ("rib", "stringer", "spar") [g]
    skin_mass_kg : the skin strips as cut (None: no strips can be made)
    """

    element_part: np.ndarray
    part_names: tuple[str, ...]
    connections: Connections
    joint_node_mass_kg: np.ndarray
    hardware_node_mass_kg: np.ndarray
    tip_mass_kg: float
    unseated_nodes: np.ndarray
    cut_mass_by_family_g: dict
    skin_mass_kg: float | None = None
    skin_width_mm: float | None = None  # a strip's width, twist allowance included
    skin_bonded_strain: float | None = None  # fabgen.skin.Skin.film_strain_max

    @property
    def cut_mass_g(self) -> float:
        return float(sum(self.cut_mass_by_family_g.values()))


def snap_stiffness_n_per_m(spec, joints: JointSet, rows: np.ndarray) -> np.ndarray:
    """(k,) snap-fit rows' stiffness holding a lifted seat [N/m]: the tongue pushes each barb
    along its leg, which stands on its link's free end, so the link bends as a cantilever
    from its root: 3 E I / G^3, I = t h^3 / 12 for the link h wide in the part's plane, G from
    the leg's centre line to the root (the leg's shortening is 1e-4 of it); two Js a snap-fit
    (the barb that holds least still holds: both are counted)."""
    sz = joints.sizes
    h, t = sz.snap_width * 1e-3, sz.sheet * 1e-3
    g = (joints.arm_mm[rows, 1] + sz.snap_width / 2) * 1e-3
    return 2 * 3.0 * spec.material.youngs_modulus_pa * (t * h ** 3 / 12.0) / g ** 3


def element_parts(wing, joints: JointSet) -> np.ndarray:
    """(struts + caps,) the part instance of each lattice strut and surface cap (-1: none).

    A strut is its instance's; a cap belongs to the instance of its family that has a strut at
    both of its nodes (a stringer cell: the cell between the two ribs)."""
    lat = wing.lattice
    inst = joints.instances
    strut_part = np.full(lat.n_struts, -1, np.int64)
    for k, i in enumerate(inst):
        strut_part[i.struts] = k
    caps, cap_family = surface_caps(lat)
    fam_of = np.array([i.kind.family for i in inst], np.int64)
    has = strut_part >= 0
    pair_node = lat.struts[has].ravel()
    pair_part = np.repeat(strut_part[has], 2)
    n_inst = len(inst)
    keys = np.unique(pair_node * n_inst + pair_part)
    node_of, part_of = keys // n_inst, keys % n_inst
    # every (cap, instance at its first node) candidate; keep those at its second node too
    start = np.searchsorted(node_of, caps[:, 0])
    stop = np.searchsorted(node_of, caps[:, 0], side="right")
    count = stop - start
    cap_idx = np.repeat(np.arange(len(caps)), count)
    cand = part_of[np.repeat(start, count) + (np.arange(count.sum())
                                              - np.repeat(np.cumsum(count) - count, count))]
    ok = np.isin(caps[cap_idx, 1] * n_inst + cand, keys) & (fam_of[cand] == cap_family[cap_idx])
    cap_part = np.full(len(caps), -1, np.int64)
    cap_part[cap_idx[ok][::-1]] = cand[ok][::-1]  # the first candidate wins
    return np.concatenate([strut_part, cap_part])


def _keeper_rank(kinds: np.ndarray) -> np.ndarray:
    """Which part keeps a shared node: the sheet, then a rib course, then a stringer."""
    rank = {Kind.SPAR_SHEET: 0, Kind.RIB_UPPER: 1, Kind.RIB_LOWER: 1, Kind.RIB_INNER: 1,
            Kind.STRINGER_UPPER: 2, Kind.STRINGER_LOWER: 2, Kind.STRINGER_INNER: 2}
    return np.array([rank[k] for k in kinds], np.int64)


def connections(wing, joints: JointSet, element_part: np.ndarray,
                unseated_nodes=()) -> Connections:
    """The connections of every node shared by several parts (see the module docstring)."""
    lat = wing.lattice
    inst = joints.instances
    n_inst = len(inst)
    caps, _ = surface_caps(lat)
    ends = np.concatenate([lat.struts, caps])
    has = element_part >= 0
    keys = np.unique(ends[has].ravel() * n_inst + np.repeat(element_part[has], 2))
    node, part = keys // n_inst, keys % n_inst
    kinds = [i.kind for i in inst]
    rank = _keeper_rank(kinds)
    # keeper per node: the lowest rank, then the lowest instance index
    order = np.lexsort((part, rank[part], node))
    node, part = node[order], part[order]
    first = np.r_[True, node[1:] != node[:-1]]
    keeper_of = np.full(lat.n_nodes, -1, np.int64)
    keeper_of[node[first]] = part[first]
    joined = ~first
    c_node, c_part = node[joined], part[joined]
    c_keep = keeper_of[c_node]
    k = c_node.size
    path = np.full(k, lp.path_index(lp.UNRECORDED), np.int8)
    law = np.zeros((k, 6), np.int8)
    sep = np.zeros((k, 6), np.int8)
    spring = np.zeros((k, 6))
    if k == 0:
        return Connections.empty()

    # the joint rows at lattice nodes, keyed by (node, part a, part b) both ways
    from scipy.spatial import cKDTree

    dist, at = cKDTree(lat.nodes).query(joints.position_mm)
    on_node = dist < 1e-6
    conn_key = (c_node * n_inst + c_keep) * n_inst + c_part

    def rows_matching(kind: JointKind, a_col: int, b_col: int) -> tuple[np.ndarray, np.ndarray]:
        """(connection index, joint row) pairs where a row of ``kind`` joins keeper (column
        ``a_col``) and joined (``b_col``) at the connection's node."""
        rows = np.flatnonzero((joints.kind == KINDS.index(kind)) & on_node
                              & (joints.parts[:, a_col] >= 0) & (joints.parts[:, b_col] >= 0))
        out_c, out_r = [], []
        for ac, bc in ((a_col, b_col), (b_col, a_col)):
            key = (at[rows] * n_inst + joints.parts[rows, ac]) * n_inst + joints.parts[rows, bc]
            srt = np.argsort(conn_key, kind="stable")
            pos = np.searchsorted(conn_key[srt], key)
            pos = np.minimum(pos, k - 1)
            hit = conn_key[srt][pos] == key
            out_c.append(srt[pos[hit]])
            out_r.append(rows[hit])
        return np.concatenate(out_c), np.concatenate(out_r)

    def put(ci: np.ndarray, path_: lp.LoadPath) -> None:
        path[ci] = lp.path_index(path_)
        law[ci] = [r.law for r in path_.dofs]

    # slot crossings: interlocked, or a butt where the stringer is a cell cut at this rib plane
    ci, ri = rows_matching(JointKind.SLOT_CROSSING, 0, 1)
    stringer = joints.parts[ri, 1]
    lo = np.array([(i.span_mm or (-np.inf, np.inf))[0] for i in inst])
    hi = np.array([(i.span_mm or (-np.inf, np.inf))[1] for i in inst])
    y = lat.nodes[c_node[ci], 1]
    at_lo = np.isclose(y, lo[stringer], atol=1e-6)
    at_hi = np.isclose(y, hi[stringer], atol=1e-6)
    butt = at_lo | at_hi
    put(ci[~butt], lp.INTERLOCKED_CROSSING)
    put(ci[butt], lp.BUTT_CROSSING)
    butt_conn = np.zeros(k, bool)
    butt_conn[ci[butt]] = True
    sep[ci[butt], 1] = np.where(at_lo[butt], 1, -1)
    # the stringer leaves the seat toward its sheet: down under an upper half or an interior
    # course's rib (the row's side, +1), up above a lower half's (-1)
    sep[ci, 2] = -joints.sign[ri]
    # snap-fits: the barb holds the stringer as it leaves the rib (the seat is cut open)
    for col in (1, 2):
        si, sr = rows_matching(JointKind.SNAP_FIT, 0, col)
        law[si, 2] = np.where(butt_conn[si], lp.SNAPPED_BUTT.law, lp.SNAPPED.law)
        spring[si, 2] = snap_stiffness_n_per_m(wing.spec, joints, sr)
    # feet on the spar sheet (keeper: the sheet)
    tie_foot = np.zeros(k, bool)
    lift = np.zeros(k, np.int8)
    for col in (0, 2):
        fi, fr = rows_matching(JointKind.FOOT_ON_SHEET, 1, col)
        put(fi, lp.FOOT)
        sep[fi, 2] = 1 if col == 0 else -1  # the upper half lifts up, the lower down
        lift[fi] = sep[fi, 2]
        tied = joints.tied[fr]
        law[fi[tied], 2] = lp.TIED.law
        tie_foot[fi[tied]] = True
    # crossings the fit check finds not seated share nothing
    unseated = np.isin(c_node, np.asarray(unseated_nodes, np.int64))
    fam = np.array([i.kind.family for i in inst])
    pair_rs = unseated & (fam[c_keep] == Family.RIB) & (fam[c_part] == Family.STRINGER)
    put(np.flatnonzero(pair_rs), lp.UNSEATED)
    sep[pair_rs] = 0
    unrecorded = path == lp.path_index(lp.UNRECORDED)
    law[unrecorded] = lp.Law.RIGID
    # the tip cap plate (the instance after the last, :data:`TIP_CAP_NAME`) on the sheet's end
    # node under each pair of tabs through its slots: the node's keeper keeps it
    tabs = joints.of_kind(JointKind.TIP_TAB)
    if len(tabs):
        d_tab, t_node = cKDTree(lat.nodes).query(tip_tab_nodes_mm(joints, tabs))
        if np.any(d_tab > 0.05):
            raise GeometryError(f"a tip tab's node is {d_tab.max():.3f} mm off the lattice")
        m = len(tabs)
        c_node, c_keep = np.r_[c_node, t_node], np.r_[c_keep, keeper_of[t_node]]
        c_part = np.r_[c_part, np.full(m, n_inst)]
        path = np.r_[path, np.full(m, lp.path_index(lp.TIP_TAB), np.int8)]
        law = np.vstack([law, np.tile([r.law for r in lp.TIP_TAB.dofs], (m, 1))]).astype(np.int8)
        sep, spring = np.vstack([sep, np.zeros((m, 6), np.int8)]), np.vstack([spring,
                                                                           np.zeros((m, 6))])
        tie_foot, lift = np.r_[tie_foot, np.zeros(m, bool)], np.r_[lift, np.zeros(m, np.int8)]
    one_sided = np.isin(law, lp.ONE_SIDED)
    sep[~one_sided] = 0
    spring[~np.isin(law, lp.SPRUNG)] = 0.0
    for a in (law, sep, spring, c_node, c_keep, c_part, path):
        a.setflags(write=False)
    tie_foot.setflags(write=False)
    lift.setflags(write=False)
    return Connections(node=c_node, keeper=c_keep, joined=c_part, path=path, law=law,
                       separates=sep, spring_n_per_m=spring, tied=tie_foot, lift=lift)


#: the name of the tip cap plate among the as-built parts (after the lattice's instances)
TIP_CAP_NAME = "tip_cap"


def tip_tab_nodes_mm(joints: JointSet, rows: np.ndarray) -> np.ndarray:
    """(k, 3) [mm] the lattice node under each tip tab row (its tie, outboard of the plate):
    the stringer's last foot on the sheet."""
    from fabgen.tip_tabs import TipTabs

    tabs = TipTabs.from_sizes(joints.sizes)
    return joints.position_mm[rows] - np.array([0.0, tabs.pad_end + tabs.hole_y, 0.0])


def tip_mass_g(model, spec) -> float:
    """What sits on the torque tube's tip node [g]: the tip cap plate (its solid's mass, as the
    BOM counts it) and its shaft collar; 0 without a tube or without parts."""
    if model is None or not spec.torque_tube.enabled:
        return 0.0
    from fabgen.model3d import tip_cap_mass_g

    return tip_cap_mass_g(model, spec) + spec.assembly.shaft_collar_mass_g


def as_built(wing, catalog, fit=None, model=None, *, unseated_nodes=None) -> AsBuilt:
    """The :class:`AsBuilt` of ``wing`` cut as ``catalog``, fitted as ``fit`` (its unseated
    crossings), placed as ``model`` (:class:`~fabgen.model3d.PlacedWing`, for the tip cap);
    ``unseated_nodes``: the fit check's unseated crossings' nodes without the rest of it
    (:func:`fabgen.model3d.unseated_nodes`), in place of ``fit``."""
    from fabgen.part_mass import hardware_node_mass_kg, joint_node_mass_kg

    spec = wing.spec
    joints = catalog.joints
    parts = element_parts(wing, joints)
    if unseated_nodes is None:
        unseated_nodes = () if fit is None else fit.unseated_nodes
    unseated = np.array(unseated_nodes, dtype=np.int64)
    st, mat = spec.structure, spec.material
    by_family = catalog.mass_by_family_g(st.sheet_thickness_mm, mat.density_kg_m3)
    joint_kg = joint_node_mass_kg(wing, catalog, *surface_caps(wing.lattice))
    hardware_kg = hardware_node_mass_kg(wing, joints)
    for a in (parts, unseated, joint_kg, hardware_kg):
        a.setflags(write=False)
    from fabgen.errors import GeometryError
    from fabgen.skin import build_skin

    try:
        skin = build_skin(wing, joints, check_rules=False)
    except GeometryError:
        skin = None
    tip_cap = (TIP_CAP_NAME,) if len(joints.of_kind(JointKind.TIP_TAB)) else ()
    return AsBuilt(element_part=parts, part_names=joints.names + tip_cap,
                   connections=connections(wing, joints, parts, unseated),
                   joint_node_mass_kg=joint_kg, hardware_node_mass_kg=hardware_kg,
                   tip_mass_kg=tip_mass_g(model, spec) * 1e-3, unseated_nodes=unseated,
                   cut_mass_by_family_g={f.name.lower(): g for f, g in by_family.items()},
                   skin_mass_kg=None if skin is None else skin.mass_kg,
                   skin_width_mm=None if skin is None else skin.width_mm,
                   skin_bonded_strain=None if skin is None else skin.film_strain_max)
