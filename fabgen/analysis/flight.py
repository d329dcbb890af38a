"""Flight and actuation load cases on the wing's frame: deflection, strength, joints, buckling.

``flight_loads(wing, frame, bench)`` is the one entry point ``verify_wing`` calls. Three cases
on one model (the root fixture clamped, the torque tube's root free to turn about its axis in
the servo's bearing, as in the bench's drive case), all in SI:

* ``twist``: the actuator's tip torque for the target twist (``requirements.target_twist_deg``
  x the drive stiffness: the torque of the actuator check), nose down, no air;
* ``flight``: the air loads at the envelope's highest dynamic pressure and angle of attack
  (``aero.max_dynamic_pressure_pa``, ``aero.max_alpha_deg``), untwisted;
* ``flight + twist``: the same air on the wing twisted nose down by the target twist (linear
  from the root to the tip, the lifting line sees it) plus the actuator's torque: the tunnel's
  high-angle runs with twist (the paper's stall mitigation by twisting down).

Air loads: the lifting line's effective angle at span samples (four per cell) picks each
sample's panel-method pressures; each panel's pressure force -q Cp n ds (the inside of the wing
at freestream static pressure) goes to the nearest surface node (the lattice's top or bottom
nodes, where the skin's pins hold it to the ribs) on its own side of the section.

For each case: tip deflection (mean vertical displacement of the tip rib) and twist (its
least-squares rotation, nose down positive), the largest lattice strut stress (axial + bending,
:mod:`fabgen.analysis.strength`) over ``material.strength_pa``, the largest joint force over the
zip-tie rating, and the linear buckling load factor.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from fabgen.analysis.aero import WingAero, lifting_line, wing_aero
from fabgen.analysis.cases import BenchFigures, cantilever_supports, section_twist
from fabgen.analysis.frame import ElementKind, WingFrame, tube_section
from fabgen.analysis.skin_patch import SkinPatchSizing, skin_patch_sizing
from fabgen.analysis.strength import (axial_tension_n, buckling_factors, element_stress_pa,
                                      fibre_stresses_pa, joint_forces_n, pinned_euler_factors,
                                      rectangle_section_moduli, tube_stress_pa)
from fabgen.lattice.caps import surface_caps
from fabgen.solver import LoadCase, solve_static

#: span samples per cell for the air loads
SPAN_SAMPLES_PER_CELL = 4


@dataclass(frozen=True, slots=True, kw_only=True)
class LoadCaseFigures:
    """One flight or actuation case (SI; twist nose down positive).

    dynamic_pressure_pa, alpha_deg : the air (0 and None for no air); twist_deg : the twist the
    air loads were computed for; torque_nm : the actuator's tip torque (nose down)
    lift_n : resultant vertical load on the half wing [N]
    tip_deflection_m, tip_twist_rad : of the tip rib
    max_stress_pa, stress_ratio : the governing lattice element's fibre stress and
    factor_of_safety x it / its allowable (tension or compression: ``stress_in_compression``);
    max_stress_element : its element index; element_ratio : (m,) every element's ratio
    tube_stress_pa : the torque tube's largest stress (None without one)
    max_joint_force_n, joint_ratio, max_joint_node : the largest tie load (as built: a tied
    foot's band; else the joint force between families), factor_of_safety x it / the tie's
    rating, its lattice node
    buckling_factor : lowest positive linear buckling load factor of the frame as built (each
    joint's rotations as its load path holds them; inf: nothing in compression)
    critical_member, critical_pinned_factor : the lattice element with the lowest Euler factor
    with its ends pinned, and that factor (the bound for joints that give no moment
    continuity; 4x it with both ends fixed)
    element_stress_pa : (m,) every element's stress (lattice elements; 0 for the others)
    nodal_loads : (n, 6) the applied loads [N, N m]
    """

    name: str
    dynamic_pressure_pa: float
    alpha_deg: float | None
    twist_deg: float
    torque_nm: float
    lift_n: float
    tip_deflection_m: float
    tip_twist_rad: float
    max_stress_pa: float
    stress_ratio: float
    stress_in_compression: bool
    max_stress_element: int
    tube_stress_pa: float | None
    max_joint_force_n: float
    joint_ratio: float
    max_joint_node: int
    buckling_factor: float
    critical_member: int
    critical_pinned_factor: float
    element_ratio: np.ndarray
    element_stress_pa: np.ndarray
    nodal_loads: np.ndarray
    contacts: object = None  # fabgen.analysis.connections.ContactState (as-built frames)


@dataclass(frozen=True, slots=True, kw_only=True)
class FlightLoads:
    """The skin patch sizing and the flight/actuation cases of one wing.

    tensile_strength_pa, compressive_strength_pa, zip_tie_rating_n : the allowables used (ultimate);
    factor_of_safety : the factor on the loads; reynolds_number at the highest q;
    wing_lift_coefficient : the lifting line's CL at the highest angle; seconds : run time
    """

    skin: SkinPatchSizing
    strips: object  # fabgen.analysis.skin_strip.StripHold: the skin as the strips are held
    cases: tuple[LoadCaseFigures, ...]
    tensile_strength_pa: float
    compressive_strength_pa: float
    factor_of_safety: float
    zip_tie_rating_n: float
    reynolds_number: float
    wing_lift_coefficient: float
    seconds: float

    @property
    def max_stress_ratio(self) -> float:
        """Largest of the struts' and the ties' ratios (with the factor of safety) over the cases."""
        return max(max(c.stress_ratio, c.joint_ratio) for c in self.cases)

    @property
    def strut_case(self) -> "LoadCaseFigures":
        """The case with the highest strut stress ratio."""
        return max(self.cases, key=lambda c: c.stress_ratio)

    @property
    def tie_case(self) -> "LoadCaseFigures":
        """The case with the highest tie load ratio."""
        return max(self.cases, key=lambda c: c.joint_ratio)

    @property
    def buckling_case(self) -> "LoadCaseFigures":
        return min(self.cases, key=lambda c: c.buckling_factor)

    @property
    def min_buckling_factor(self) -> float:
        return min(c.buckling_factor for c in self.cases)

    def case(self, name: str) -> LoadCaseFigures:
        return next(c for c in self.cases if c.name == name)

    def to_json(self) -> dict:
        """The ``flight_loads`` record of verify.json (SI)."""
        r = lambda x: None if x is None else (None if not math.isfinite(x) else  # noqa: E731
                                               float(f"{x:.6g}"))
        s = self.skin
        return {
            "skin": {"panel_mm": r(s.panel_mm), "pressure_pa": r(s.panel_pressure_pa),
                     "alpha_deg": r(s.panel_alpha_deg),
                     "deflection_mm": r(s.panel_deflection_mm),
                     "navier_deflection_mm": r(s.panel_navier_deflection_mm),
                     "flexural_rigidity_nm": r(s.flexural_rigidity_nm),
                     "criterion_patch_mm": r(s.criterion_patch_mm),
                     "spar_fit_pitch_mm": r(s.spar_fit_pitch_mm),
                     "recommended_pitch_mm": r(s.recommended_pitch_mm)},
            "strips": self.strips.to_json(),
            "reynolds_number": r(self.reynolds_number),
            "wing_lift_coefficient": r(self.wing_lift_coefficient),
            "allowables": {
                "tensile_strength_pa": r(self.tensile_strength_pa),
                "compressive_strength_pa": r(self.compressive_strength_pa),
                "zip_tie_rating_n": r(self.zip_tie_rating_n),
                "factor_of_safety": r(self.factor_of_safety),
                "source": "material.tensile_strength_pa / compressive_strength_pa (ultimate,"
                          " the spec's comment gives the derivation), requirements."
                          "zip_tie_rating_n (breaking strength), requirements.factor_of_safety"
                          " (FAR 23.2230 / 25.303: 1.5) on every load"},
            "cases": [{"name": c.name, "dynamic_pressure_pa": r(c.dynamic_pressure_pa),
                       "alpha_deg": r(c.alpha_deg), "twist_deg": r(c.twist_deg),
                       "torque_nm": r(c.torque_nm), "lift_n": r(c.lift_n),
                       "tip_deflection_m": r(c.tip_deflection_m),
                       "tip_twist_rad": r(c.tip_twist_rad),
                       "max_stress_pa": r(c.max_stress_pa), "stress_ratio": r(c.stress_ratio),
                       "stress_in_compression": c.stress_in_compression,
                       "max_stress_element": c.max_stress_element,
                       "critical_member": c.critical_member,
                       "critical_member_pinned_factor": r(c.critical_pinned_factor),
                       "critical_member_fixed_factor": r(4 * c.critical_pinned_factor),
                       "opened_connections": None if c.contacts is None else
                       int(c.contacts.opened_count),
                       "tube_stress_pa": r(c.tube_stress_pa),
                       "max_joint_force_n": r(c.max_joint_force_n),
                       "joint_ratio": r(c.joint_ratio),
                       "buckling_factor": r(c.buckling_factor)} for c in self.cases],
        }


def element_families(wing, frame: WingFrame) -> np.ndarray:
    """(m,) part family of each frame element (lattice struts and surface caps); -2 otherwise."""
    fam = np.full(frame.model.n_elements, -2, np.int64)
    struts = np.flatnonzero(frame.kind == ElementKind.STRUT)
    fam[struts] = wing.lattice.strut_family
    caps = np.flatnonzero(frame.kind == ElementKind.SURFACE_CAP)
    if caps.size:
        fam[caps] = surface_caps(wing.lattice)[1]
    return fam


def air_nodal_loads(wing, frame: WingFrame, aero: WingAero, alpha_rad: float,
                    dynamic_pressure_pa: float, twist_tip_rad: float = 0.0) -> np.ndarray:
    """(n, 6) panel pressure forces lumped on the surface nodes [N] (see the module docstring).

    twist_tip_rad : nose-up twist at the tip, linear from 0 at the root (the lifting line's).
    """
    half = aero.half_span_m
    p = aero.panels
    twist = None if twist_tip_rad == 0.0 else (lambda y: twist_tip_rad * np.abs(y) / half)
    line = lifting_line(half, lambda y: np.full_like(y, aero.chord_m), alpha_rad, twist_rad=twist,
                        lift_slope_per_rad=p.lift_slope_per_rad,
                        zero_lift_alpha_rad=p.zero_lift_alpha_rad,
                        n_stations=wing.spec.aero.span_stations)
    ns = SPAN_SAMPLES_PER_CELL * wing.grid.n_span
    y0 = float(frame.model.nodes[frame.root_nodes, 1].min())
    width = frame.span_m / ns
    ys = y0 + (np.arange(ns) + 0.5) * width
    alpha_eff = np.interp(ys - y0, line.y_m, line.alpha_effective_rad[0])
    cp = p.pressure_coefficients(alpha_eff)  # (ns, k)
    chord = aero.chord_m
    # force per panel and sample (body axes x, z) [N]
    f = -dynamic_pressure_pa * cp[:, :, None] * p.normal[None, :, :] * (p.ds * chord)[None, :, None] * width
    x_le = wing.airfoil.x_min * 1e-3
    px = x_le + p.x * chord
    loads = np.zeros((frame.model.n_nodes, 6))
    g = wing.lattice.node_grid
    surf = frame.surface_nodes
    top = g[surf, 2] == g[:, 2].max()
    nodes = frame.model.nodes
    for side, on in ((True, top), (False, ~top)):
        cand = surf[on]
        cols = np.flatnonzero(p.upper == side)
        if cand.size == 0 or cols.size == 0:
            continue
        tree = cKDTree(nodes[cand][:, :2])
        pts = np.stack(np.broadcast_arrays(px[None, cols], ys[:, None]), axis=-1).reshape(-1, 2)
        _, nearest = tree.query(pts)
        fx = f[:, cols, 0].reshape(-1)
        fz = f[:, cols, 1].reshape(-1)
        np.add.at(loads[:, 0], cand[nearest], fx)
        np.add.at(loads[:, 2], cand[nearest], fz)
    return loads


def tie_forces_n(frame: WingFrame, state) -> np.ndarray:
    """(k,) the band force of each tied foot (what pulls the half off the sheet; 0 while the
    sheet pushes) and of each tie through a tip cap's tab pair (what pulls the plate outboard;
    0 while it bears on the sheet's end); 0 for any other connection [N]."""
    from fabgen import load_paths as lp

    conn = frame.connections
    pull = -conn.lift * state.forces[:, 2]  # the tie pulls the half back to the sheet
    out = np.where(conn.tied, np.maximum(pull, 0.0), 0.0)
    tab = conn.path == lp.path_index(lp.TIP_TAB)  # the band keeps the plate on: -y on it
    return np.where(tab, np.maximum(-state.forces[:, 1], 0.0), out)


def tip_torque_loads(frame: WingFrame, torque_nm: float) -> np.ndarray:
    """(n, 6) the actuator's nose-down tip torque [N m]: on the tube's tip node, or as a couple of
    vertical forces on the tip rib's fore- and aft-most nodes without a tube."""
    f = np.zeros((frame.model.n_nodes, 6))
    if frame.has_tube:
        f[frame.tube_nodes[-1], 4] = -torque_nm
        return f
    tip = frame.tip_section_nodes
    x = frame.model.nodes[tip, 0]
    le, te = tip[np.argmin(x)], tip[np.argmax(x)]
    arm = frame.model.nodes[te, 0] - frame.model.nodes[le, 0]
    f[te, 2] += torque_nm / arm
    f[le, 2] -= torque_nm / arm
    return f


def _scaled_drive_state(bench: BenchFigures, model, twist: LoadCase):
    """The bench drive case's contact state where the twist case is its load scaled on the
    same supports (its own cold passes would end there too), else None."""
    from fabgen.analysis.connections import positive_multiple

    drive = next((c for c in bench.cases if c.name == "drive"), None)
    if (drive is None or drive.contacts is None
            or not np.array_equal(drive.model.supports, model.supports)
            or not positive_multiple(twist, drive.load)):
        return None
    return drive.contacts.closed


def flight_loads(wing, frame: WingFrame, bench: BenchFigures, *, backend: str = "auto",
                 buckling: bool = True, as_built=None, factor_cache: list | None = None
                 ) -> FlightLoads:
    """Skin patch sizing and the flight/actuation cases of ``wing`` on its ``frame``.

    bench : the bench figures (the drive stiffness gives the actuator's torque; the twist
        case, the drive case's load scaled, starts from its contact state)
    buckling : solve the buckling load factors (False: inf, for quick sweeps)
    factor_cache : the list :func:`fabgen.analysis.cases.bench_cases` filled (its drive case's
        factorisation), or None
    """
    t0 = time.perf_counter()
    spec = wing.spec
    ae, req = spec.aero, spec.requirements
    aero = wing_aero(wing)
    skin = skin_patch_sizing(wing, aero=aero)
    from fabgen.analysis.skin_strip import strip_hold

    strips = strip_hold(wing, aero, None if as_built is None else as_built.skin_width_mm,
                        None if as_built is None else as_built.skin_bonded_strain)
    q = ae.max_dynamic_pressure_pa
    alpha = math.radians(ae.max_alpha_deg)
    twist = math.radians(req.target_twist_deg)
    torque = bench.drive_stiffness_nm_per_rad * twist
    model = frame.model.replace(supports=cantilever_supports(frame, hold_tube=False))
    air = air_nodal_loads(wing, frame, aero, alpha, q)
    air_twisted = air_nodal_loads(wing, frame, aero, alpha, q, twist_tip_rad=-twist)
    torque_f = tip_torque_loads(frame, torque)
    specs = (("twist", 0.0, None, req.target_twist_deg, torque, torque_f),
             ("flight", q, ae.max_alpha_deg, 0.0, 0.0, air),
             ("flight + twist", q, ae.max_alpha_deg, req.target_twist_deg, torque,
              air_twisted + torque_f))
    from fabgen.analysis.connections import solve_as_built

    loads = [LoadCase(nodal=s[5], name=s[0]) for s in specs]
    results, contacts, case_models = solve_as_built(
        frame, model, loads, backend, initial=[_scaled_drive_state(bench, model, loads[0]),
                                               None, None],
        factor_cache=factor_cache)
    kind = frame.kind
    lattice = np.isin(kind, (ElementKind.STRUT, ElementKind.SURFACE_CAP))
    tube = kind == ElementKind.TUBE
    sy, sz = rectangle_section_moduli(model)
    fam = element_families(wing, frame)
    tt = spec.torque_tube
    tsec = tube_section(tt.outer_diameter_mm * 1e-3, tt.wall_thickness_mm * 1e-3)
    tip = frame.tip_section_nodes
    mat = spec.material
    fos = req.factor_of_safety
    rating = req.zip_tie_rating_n
    lams = np.full(len(specs), np.inf)
    if buckling:  # each case on its own contact state; cases in the same state share K
        groups: dict[int, list[int]] = {}
        for i, m in enumerate(case_models):
            groups.setdefault(id(m), []).append(i)
        from fabgen.isolated import split_map

        def factors(members: list[int]) -> np.ndarray:
            return buckling_factors(
                case_models[members[0]],
                np.stack([axial_tension_n(results[i].element_end_forces) for i in members]),
                lattice)

        for members, lam in zip(groups.values(), split_map(factors, list(groups.values()))):
            lams[members] = lam
    cases = []
    for ci, ((name, qq, a_deg, tw_deg, tq, loads), res, lam) in enumerate(
            zip(specs, results, lams)):
        qf = res.element_end_forces
        stress = np.zeros(model.n_elements)
        stress[lattice] = element_stress_pa(qf[lattice], model.area[lattice], sy[lattice], sz[lattice])
        ten, com = (np.zeros(model.n_elements) for _ in range(2))
        ten[lattice], com[lattice] = fibre_stresses_pa(qf[lattice], model.area[lattice],
                                                       sy[lattice], sz[lattice])
        ratio = fos * np.maximum(ten / mat.tensile_strength_pa, com / mat.compressive_strength_pa)
        worst = int(np.argmax(ratio))
        compressive = bool(com[worst] / mat.compressive_strength_pa
                           >= ten[worst] / mat.tensile_strength_pa)
        pinned = pinned_euler_factors(model, axial_tension_n(qf))
        pinned[~lattice] = np.inf
        critical = int(np.argmin(pinned))
        tube_s = None
        if tube.any():
            tube_s = float(tube_stress_pa(qf[tube], tsec["area"],
                                          tsec["inertia_y"] / (tt.outer_diameter_mm * 5e-4)).max())
        if contacts:  # the ties' bands, as the connections carry them
            joints = tie_forces_n(frame, contacts[ci])
        else:
            joints = joint_forces_n(model, qf, fam)
        jn = int(np.argmax(joints)) if joints.size else 0
        d = res.displacements
        cases.append(LoadCaseFigures(
            name=name, dynamic_pressure_pa=qq, alpha_deg=a_deg, twist_deg=tw_deg, torque_nm=tq,
            lift_n=float(loads[:, 2].sum()),
            tip_deflection_m=float(d[tip, 2].mean()),
            tip_twist_rad=section_twist(model.nodes[tip], d[tip]),
            max_stress_pa=float(com[worst] if compressive else ten[worst]),
            stress_ratio=float(ratio[worst]), stress_in_compression=compressive,
            max_stress_element=worst, tube_stress_pa=tube_s,
            max_joint_force_n=float(joints[jn]) if joints.size else 0.0,
            joint_ratio=float(fos * joints[jn] / rating) if joints.size else 0.0,
            critical_member=critical, critical_pinned_factor=float(pinned[critical]),
            element_ratio=ratio,
            max_joint_node=jn if not contacts or not joints.size else
            int(frame.connections.node[jn]), buckling_factor=float(lam),
            element_stress_pa=stress, nodal_loads=loads,
            contacts=contacts[ci] if contacts else None))
    cl = float(aero.line.lift_coefficient[np.argmin(np.abs(aero.alpha_rad - alpha))])
    return FlightLoads(skin=skin, strips=strips, cases=tuple(cases), tensile_strength_pa=mat.tensile_strength_pa,
                       compressive_strength_pa=mat.compressive_strength_pa,
                       factor_of_safety=fos, zip_tie_rating_n=rating,
                       reynolds_number=skin.reynolds_number, wing_lift_coefficient=cl,
                       seconds=time.perf_counter() - t0)
