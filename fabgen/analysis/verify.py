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
from fabgen.analysis.part_mass import hardware_node_mass_kg, joint_node_mass_kg
from fabgen.lattice.caps import surface_caps
from fabgen.mass import sheet_mass_g
from fabgen.analysis.modes import ModeShape, classify_modes, signed_mode_shapes
from fabgen.errors import UnstableStructureError
from fabgen.solver import FrameModel, solve_modal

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
                              "kind": q.kind, "unit": q.unit, "passed": q.passed}
                             for q in self.requirements],
            "flight_loads": None if self.flight is None else self.flight.to_json(),
            "passed": self.passed,
        }


def _check(name: str, value: float | None, limit: float | None, kind: str, unit: str) -> Requirement:
    if limit is None or value is None:
        return Requirement(name=name, value=value, limit=limit, kind=kind, unit=unit, passed=None)
    ok = value <= limit if kind == "max" else value >= limit
    return Requirement(name=name, value=value, limit=limit, kind=kind, unit=unit, passed=bool(ok))


def verify_wing(wing, *, catalog=None, modes: int = 6, backend: str = "auto",
                caps: bool = True, flight: bool = True, released_nodes=(),
                tip_mass_g: float = 0.0) -> VerifyResult:
    """Check a :class:`fabgen.wing.WingGeometry` before cutting.

    catalog : the wing's :class:`~fabgen.parts.catalog.PartCatalog` when parts are made: their
        mass is reported, checked against the frame's struts + caps, and what they weigh beyond
        those is lumped at the nearest nodes for the modes; None: struts and caps only
    modes : number of natural modes to compute
    caps : model the parts' surface caps as beams (False: struts only, the paper's model)
    flight : run the skin patch sizing and the flight/twist load cases (:mod:`fabgen.analysis.flight`)
    released_nodes : lattice nodes of the crossings that do not seat
        (:attr:`fabgen.model3d.FitReport.unseated_nodes`): the frame model separates rib and
        stringer there (:func:`fabgen.analysis.frame.wing_frame`); empty: all crossings rigid
    tip_mass_g : the tip cap plate and its shaft collar [g], on the tube's tip node for the modes
    Raises UnstableStructureError when a load case is a mechanism.
    """
    t0 = time.perf_counter()
    spec = wing.spec
    st, mat = spec.structure, spec.material
    by_family = None if catalog is None else catalog.mass_by_family_g(st.sheet_thickness_mm,
                                                                      mat.density_kg_m3)
    joints = hardware = None
    if catalog is not None:
        joints = joint_node_mass_kg(wing, catalog, *surface_caps(wing.lattice))
        hardware = hardware_node_mass_kg(wing, catalog.joints)
    frame = wing_frame(wing, joint_node_mass_kg=joints, hardware_node_mass_kg=hardware,
                       tip_mass_kg=tip_mass_g * 1e-3, caps=caps, released_nodes=released_nodes)
    cases, bench = bench_cases(frame, backend=backend)
    # the paper's "passive behaviour of the lattice": root clamped, the tube free in its bearing
    modal_model = frame.model.replace(supports=cantilever_supports(frame, hold_tube=False))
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
    struts_paper_g = sheet_mass_g(wing.lattice.n_struts * paper_len * st.strut_width_mm,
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
        _check("actuator margin", margin, req.min_actuator_margin, "min", "-"),
    ]
    fl = flight_loads(wing, frame, bench, backend=backend) if flight else None
    if fl is not None:
        checks += [
            _check("skin deflection", fl.skin.panel_deflection_mm * 1e-3,
                   None if req.max_skin_deflection_mm is None else req.max_skin_deflection_mm * 1e-3,
                   "max", "m"),
            _check("stress ratio", fl.max_stress_ratio, req.max_stress_ratio, "max", "-"),
            _check("buckling factor", fl.min_buckling_factor, req.min_buckling_factor, "min", "-"),
        ]
    if outlines_g is not None:
        ratio = outlines_g / (struts_g + caps_g)
        checks.append(Requirement(name="outline mass / (struts + caps)", value=ratio,
                                  limit=1.0 - OUTLINE_MASS_TOLERANCE, kind="min", unit="-",
                                  passed=bool(ratio >= 1.0 - OUTLINE_MASS_TOLERANCE)))
    return VerifyResult(
        name=spec.name, frame=frame, bench=bench, modes=mode_list, mode_shapes=shapes,
        modal_model=modal_model, struts_g=struts_g, struts_paper_convention_g=struts_paper_g,
        caps_g=caps_g, outlines_g=outlines_g,
        outlines_by_family_g=None if by_family is None else
        {f.name.lower(): g for f, g in by_family.items()},
        tube_g=frame.tube_mass_kg * 1e3, skin_g=frame.skin_mass_kg * 1e3,
        hardware_g=frame.hardware_mass_kg * 1e3, actuator_torque_nm=available,
        required_torque_nm=needed, actuator_margin=margin, requirements=tuple(checks),
        seconds=time.perf_counter() - t0, flight=fl)
