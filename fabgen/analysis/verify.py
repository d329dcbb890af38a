"""``verify_wing``: mass, bench stiffness, axial stiffness, modes and the spec's requirements.

The one entry point the pipeline calls. Everything is SI; the result is a frozen dataclass whose
:meth:`VerifyResult.to_json` is what ``verify.json`` holds.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from fabgen.analysis.cases import BenchFigures, bench_cases, cantilever_supports
from fabgen.analysis.flight import FlightLoads, flight_loads
from fabgen.analysis.frame import ElementKind, WingFrame, wing_frame
from fabgen.mass import sheet_mass_g
from fabgen.analysis.modes import ModeShape, classify_modes, signed_mode_shapes
from fabgen.errors import UnstableStructureError
from fabgen.solver import FrameModel, solve_modal
from fabgen.wing import strut_widths_mm

#: outlines-vs-frame mass agreement: every strut and cap is cut, so the cut parts may weigh at most
#: this fraction less than the frame's struts + caps (fillets, slots and holes take a little).
#: They weigh more by the joint pads, nose and tail pieces and bearings, which are reported
#: (``joints_g``) and lumped on the frame's nodes for the modes, not limited here.
OUTLINE_MASS_TOLERANCE = 0.05

#: an eigenvalue below -this x the largest one is a mechanism, not round-off [-]
NEGATIVE_EIGENVALUE_RTOL = 1e-6


@dataclass(frozen=True, slots=True, kw_only=True)
class Requirement:
    """One pass/fail check: value and limit in SI (``unit``); ``kind`` "max" or "min";
    passed None when the spec sets no limit (not checked)."""

    name: str
    value: float | None
    limit: float | None
    kind: str
    unit: str
    passed: bool | None
    detail: str = ""  # where it is decided: the case and the member
    physics: bool = False  # checked whether or not the spec sets a limit


def describe_element(frame: WingFrame, element: int) -> str:
    """'a stringer cap of SU@4 at (x, y, z) mm': what a frame element is, for a failure line."""
    kind = ElementKind(int(frame.kind[element])).name.lower().replace("_", " ")
    what = {"surface cap": "cap", "strut": "strut", "tube": "torque tube",
            "bearing spoke": "bearing", "cap spoke": "tip cap"}.get(kind, kind)
    part = ""
    if frame.element_part is not None and element < frame.element_part.size:
        k = int(frame.element_part[element])
        part = f" of {frame.part_names[k]}" if k >= 0 else ""
    mid = frame.model.nodes[frame.model.elements[element]].mean(axis=0) * 1e3
    return f"element {element + 1}, a {what}{part} at ({mid[0]:.1f}, {mid[1]:.1f}, {mid[2]:.1f}) mm"


def _physics(name: str, value: float, limit: float, kind: str, unit: str, detail: str
             ) -> Requirement:
    ok = value <= limit if kind == "max" else value >= limit
    return Requirement(name=name, value=value, limit=limit, kind=kind, unit=unit,
                       passed=bool(ok), detail=detail, physics=True)


@dataclass(frozen=True, slots=True, kw_only=True)
class VerifyResult:
    """What ``fabgen verify`` found (SI units throughout; masses also in g where named so)."""

    name: str
    frame: WingFrame
    bench: BenchFigures
    modes: tuple[ModeShape, ...]
    mode_shapes: np.ndarray  # (k, n, 6) [m, rad], mass-normalised
    modal_model: FrameModel  # with the modal supports
    struts_g: float
    struts_paper_convention_g: float
    caps_g: float
    outlines_g: float | None
    outlines_by_family_g: dict | None  # Family name -> g
    tube_g: float
    skin_g: float
    hardware_g: float
    actuator_torque_nm: float
    required_torque_nm: float
    actuator_margin: float
    requirements: tuple[Requirement, ...]
    seconds: float
    flight: FlightLoads | None = None  # skin patch, flight and twist cases (None: not run)
    modal_contacts: object = None  # the contact state the modes were solved in (as built)
    #: as built: the same bench on the ideal lattice (its nodes rigid, struts and caps), beside it
    ideal_bench: BenchFigures | None = None

    @property
    def lattice_g(self) -> float:
        """What the lattice weighs: the cut parts, or struts + caps where no parts are made."""
        return self.outlines_g if self.outlines_g is not None else self.struts_g + self.caps_g

    @property
    def joints_g(self) -> float | None:
        """The cut parts' material beyond struts and caps (pads, snap-fits, nose, tail, bearings) [g]."""
        return None if self.outlines_g is None else self.outlines_g - self.struts_g - self.caps_g

    @property
    def modal_total_g(self) -> float:
        return self.lattice_g + self.tube_g + self.skin_g + self.hardware_g

    @property
    def released_crossings(self) -> int:
        """How many crossings the frame model released (not seated: rib and stringer apart)."""
        return int(self.frame.released_nodes.size)

    @property
    def passed(self) -> bool:
        return all(r.passed is not False for r in self.requirements)

    @property
    def failed(self) -> tuple[Requirement, ...]:
        return tuple(r for r in self.requirements if r.passed is False)

    def to_json(self) -> dict:
        """The ``verify.json`` record (SI; see the module docstring of fabgen.stages.verify_report).

        ``model.released_crossings`` (the crossings not seated, released in the frame) is there
        only when there are any, so a wing whose crossings all seat writes the same record as
        before releases existed.
        """
        b = self.bench
        r = lambda x: None if x is None else float(f"{x:.6g}")  # noqa: E731
        model = {"nodes": self.frame.model.n_nodes, "elements": self.frame.model.n_elements,
                 "lattice_struts": int((self.frame.kind == ElementKind.STRUT).sum()),
                 "surface_caps": int((self.frame.kind == ElementKind.SURFACE_CAP).sum()),
                 "root_fixture": self.frame.root_fixture.value,
                 "tip_cap": None if self.frame.tip_cap is None else self.frame.tip_cap.value,
                 "torque_tube": self.frame.has_tube}
        if self.released_crossings:
            model["released_crossings"] = self.released_crossings
        conn = self.frame.connections
        if conn is not None:
            model["as_built"] = {
                "connections": conn.count(),
                "contacts_opened": {c.name: c.contacts.opened_by_path
                                    for c in self.bench.cases if c.contacts is not None},
                "modes_in_contact_state_of": None if self.modal_contacts is None else "flight",
                "penalty": "rigid connections 1e3 x a strut's stiffness"}
            if self.ideal_bench is not None:
                i = self.ideal_bench
                model["as_built"]["ideal_lattice"] = {
                    "flexural_modulus_pa": r(i.flexural_modulus_pa),
                    "spring_constant_nm_per_rad": r(i.spring_constant_nm_per_rad),
                    "drive_stiffness_nm_per_rad": r(i.drive_stiffness_nm_per_rad)}
        return {
            "name": self.name,
            "units": "SI (m, N, Pa, kg, s); masses in g where the key says so",
            "model": model,
            "mass": {"struts_g": r(self.struts_g),
                     "struts_paper_convention_g": r(self.struts_paper_convention_g),
                     "caps_g": r(self.caps_g),
                     "outlines_g": r(self.outlines_g),
                     "outlines_by_part_g": None if self.outlines_by_family_g is None else
                     {k: r(v) for k, v in self.outlines_by_family_g.items()},
                     "joints_g": r(self.joints_g),
                     "outline_tolerance": OUTLINE_MASS_TOLERANCE,
                     "lattice_g": r(self.lattice_g),
                     "tube_g": r(self.tube_g), "skin_g": r(self.skin_g),
                     "hardware_g": r(self.hardware_g),
                     "modal_total_g": r(self.modal_total_g)},
            "bending": {"flexural_modulus_pa": r(b.flexural_modulus_pa), "force_n": b.bend_force_n,
                        "deflection_m": r(b.bend_deflection_m), "span_m": r(b.span_m),
                        "width_m": r(b.width_m), "height_m": r(b.height_m),
                        "flexural_modulus_lattice_pa": r(b.flexural_modulus_lattice_pa),
                        "lattice_width_m": r(b.lattice_width_m),
                        "lattice_height_m": r(b.lattice_height_m)},
            "torsion": {"spring_constant_nm_per_rad": r(b.spring_constant_nm_per_rad),
                        "force_n": b.torsion_force_n, "deflection_m": r(b.torsion_deflection_m),
                        "lever_m": r(b.lever_m), "angle_rad": r(b.torsion_angle_rad),
                        "drive_stiffness_nm_per_rad": r(b.drive_stiffness_nm_per_rad)},
            "axial": {"lattice_n_per_m": r(b.lattice_axial_n_per_m),
                      "tube_n_per_m": r(b.tube_axial_n_per_m), "wing_n_per_m": r(b.wing_axial_n_per_m)},
            "modes": [{"index": m.index, "frequency_hz": r(m.frequency_hz), "kind": m.kind,
                       "label": m.label, "shares": m.shares} for m in self.modes],
            "actuator": {"available_torque_nm": r(self.actuator_torque_nm),
                         "required_torque_nm": r(self.required_torque_nm),
                         "margin": r(self.actuator_margin)},
            "requirements": [{"name": q.name, "value": r(q.value), "limit": r(q.limit),
                              "kind": q.kind, "unit": q.unit, "passed": q.passed,
                              **({"detail": q.detail} if q.detail else {}),
                              **({"always_checked": True} if q.physics else {})}
                             for q in self.requirements],
            "flight_loads": None if self.flight is None else self.flight.to_json(),
            "passed": self.passed,
        }


def _check(name: str, value: float | None, limit: float | None, kind: str, unit: str) -> Requirement:
    if limit is None or value is None:
        return Requirement(name=name, value=value, limit=limit, kind=kind, unit=unit, passed=None)
    ok = value <= limit if kind == "max" else value >= limit
    return Requirement(name=name, value=value, limit=limit, kind=kind, unit=unit, passed=bool(ok))


def ideal_bench(wing, *, caps: bool = True, backend: str = "auto"):
    """The bench figures (:class:`~fabgen.analysis.cases.BenchFigures`) of the lattice the
    parts stand for, its nodes rigid: what an as-built verify reports beside its own."""
    return bench_cases(wing_frame(wing, caps=caps, as_built=None), backend=backend)[1]


def verify_wing(wing, *, as_built=None, modes: int = 6, backend: str = "auto",
                caps: bool = True, flight: bool = True, ideal=None) -> VerifyResult:
    """Check a :class:`fabgen.wing.WingGeometry` before cutting.

    as_built : the wing the parts make (:class:`fabgen.as_built.AsBuilt`) when parts are made:
        the frame joins the parts by their joints' load paths (one-sided contacts solved per
        case), the cut mass is reported and checked against the frame's struts + caps, and
        what the parts weigh beyond those, the hardware and the tip cap are lumped on their
        nodes for the modes; None: the lattice's nodes are rigid joints, struts and caps only
    modes : number of natural modes to compute
    caps : model the parts' surface caps as beams (False: struts only, the paper's model)
    flight : run the skin patch sizing and the flight/twist load cases (:mod:`fabgen.analysis.flight`)
    ideal : as built, :func:`ideal_bench` of the same wing and ``caps`` where it is already
        solved (``generate`` solves it beside the parts), or a callable that returns them,
        called once everything else is solved (another process may still be solving them);
        None: solved here
    Raises UnstableStructureError when a load case is a mechanism.
    """
    t0 = time.perf_counter()
    spec = wing.spec
    st, mat = spec.structure, spec.material
    by_family = None if as_built is None else as_built.cut_mass_by_family_g
    frame = wing_frame(wing, caps=caps, as_built=as_built)
    factors: list = []  # the drive case's factorisation, the flight cases' first
    cases, bench = bench_cases(frame, backend=backend, factor_cache=factors)
    fl = flight_loads(wing, frame, bench, backend=backend, as_built=as_built,
                      factor_cache=factors) if flight else None
    factors.clear()
    # the paper's "passive behaviour of the lattice": root clamped, the tube free in its bearing;
    # as built, the joints' contacts as the flight case leaves them (the air the wing flies in)
    modal_model = frame.model.replace(supports=cantilever_supports(frame, hold_tube=False))
    modal_state = None
    if fl is not None and fl.case("flight").contacts is not None:
        from fabgen.analysis.connections import penalty_of, spring_stiffness

        modal_state = fl.case("flight").contacts
        modal_model = modal_model.replace(spring_stiffness=spring_stiffness(
            frame.connections, modal_state.closed, *penalty_of(frame.model, frame.connections)))
    modal = solve_modal(modal_model, modes, backend=backend)
    if np.any(modal.eigenvalues < -NEGATIVE_EIGENVALUE_RTOL * max(np.abs(modal.eigenvalues).max(), 1.0)):
        raise UnstableStructureError("modal analysis found negative eigenvalues (a mechanism or"
                                     " missing support)")
    freqs, shapes = modal.frequencies_hz, signed_mode_shapes(modal.mode_shapes)
    shapes_lat = shapes[:, :frame.n_lattice_nodes]
    mode_list = classify_modes(modal_model.nodes[:frame.n_lattice_nodes], freqs, shapes_lat,
                               axis_xz=(frame.axis_x_m, frame.axis_z_m))
    struts_g = frame.strut_mass_kg * 1e3
    caps_g = frame.cap_mass_kg * 1e3
    outlines_g = None if by_family is None else float(sum(by_family.values()))
    paper_len = spec.lattice.pitch_mm * math.sqrt(2) / 2  # the paper's l = P sqrt(2)/2 per strut
    width, count = np.unique(strut_widths_mm(spec, wing.lattice), return_counts=True)
    struts_paper_g = sheet_mass_g(float(sum(n * paper_len * w for w, n in zip(width, count))),
                                  st.sheet_thickness_mm, mat.density_kg_m3)
    req = spec.requirements
    available = req.servo_torque_nm * req.mechanical_advantage
    needed = bench.drive_stiffness_nm_per_rad * math.radians(req.target_twist_deg)
    margin = available / needed
    lattice_g = outlines_g if outlines_g is not None else struts_g + caps_g
    checks = [
        _check("lattice mass", lattice_g, req.max_mass_g, "max", "g"),  # in the spec's unit
        _check("flexural modulus", bench.flexural_modulus_pa, req.min_flexural_modulus_pa, "min", "Pa"),
        _check("torsional spring constant", bench.spring_constant_nm_per_rad,
               req.max_torsional_stiffness_nm_per_rad, "max", "N m/rad"),
        _check("first natural frequency", float(freqs[0]), req.min_first_frequency_hz, "min", "Hz"),
        _physics("actuator margin", margin, max(1.0, req.min_actuator_margin or 1.0), "min", "-",
                 f"{available:.3g} N m available for {needed:.3g} N m at the"
                 f" {req.target_twist_deg:g} deg target twist"),
    ]
    if fl is not None:
        fos = req.factor_of_safety
        sc, tc, bc = fl.strut_case, fl.tie_case, fl.buckling_case
        checks += [
            _check("skin deflection", fl.strips.sag_mm * 1e-3,
                   None if req.max_skin_deflection_mm is None else req.max_skin_deflection_mm * 1e-3,
                   "max", "m"),
            _physics("skin film strain / yield", fl.strips.film_strain / fl.strips.yield_strain,
                     1.0, "max", "-",
                     f"pretension {fl.strips.pretension_strain:.3%}, sag"
                     f" {fl.strips.sag_strain:.3%}, twist {fl.strips.twist_strain:.3%} against"
                     f" {fl.strips.yield_strain:.3%}"),
            _physics(f"strut stress x {fos:g} / allowable", sc.stress_ratio,
                     min(1.0, req.max_stress_ratio or 1.0), "max", "-",
                     f"{sc.name} case, {describe_element(frame, sc.max_stress_element)},"
                     f" {sc.max_stress_pa / 1e6:.4g} MPa in"
                     f" {'compression' if sc.stress_in_compression else 'tension'}"),
            *([_physics(f"tie load x {fos:g} / rating", tc.joint_ratio,
                        min(1.0, req.max_stress_ratio or 1.0), "max", "-",
                        f"{tc.name} case, {tc.max_joint_force_n:.3g} N at lattice node"
                        f" {tc.max_joint_node + 1}")] if frame.connections is not None else
              [_check(f"tie load x {fos:g} / rating", tc.joint_ratio, req.max_stress_ratio,
                      "max", "-")]),  # no parts, no ties: the joint force is a figure
            _physics("buckling factor", bc.buckling_factor, max(fos, req.min_buckling_factor or 0.0),
                     "min", "-", f"{bc.name} case; its weakest member pinned:"
                     f" {describe_element(frame, bc.critical_member)},"
                     f" Euler factor {bc.critical_pinned_factor:.3g} pinned,"
                     f" {4 * bc.critical_pinned_factor:.3g} fixed"),
        ]
    if outlines_g is not None:
        ratio = outlines_g / (struts_g + caps_g)
        checks.append(Requirement(name="outline mass / (struts + caps)", value=ratio,
                                  limit=1.0 - OUTLINE_MASS_TOLERANCE, kind="min", unit="-",
                                  passed=bool(ratio >= 1.0 - OUTLINE_MASS_TOLERANCE)))
    if as_built is None:
        ideal = None
    elif ideal is None:  # the lattice the parts stand for, its nodes rigid: beside it
        ideal = ideal_bench(wing, caps=caps, backend=backend)
    elif callable(ideal):
        ideal = ideal()
    return VerifyResult(
        name=spec.name, frame=frame, bench=bench, modes=mode_list, mode_shapes=shapes,
        modal_model=modal_model, struts_g=struts_g, struts_paper_convention_g=struts_paper_g,
        caps_g=caps_g, outlines_g=outlines_g,
        outlines_by_family_g=None if by_family is None else dict(by_family),
        tube_g=frame.tube_mass_kg * 1e3, skin_g=frame.skin_mass_kg * 1e3,
        hardware_g=frame.hardware_mass_kg * 1e3, actuator_torque_nm=available,
        required_torque_nm=needed, actuator_margin=margin, requirements=tuple(checks),
        seconds=time.perf_counter() - t0, flight=fl, modal_contacts=modal_state,
        ideal_bench=ideal)
