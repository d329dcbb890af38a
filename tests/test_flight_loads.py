"""Flight loads (issue 15): the Navier plate, the panel method, the lifting line, stress recovery,
joint forces and buckling against hand results; the skin sizing and the flight cases on the
paper's wing; a strut that buckles fails ``fabgen verify``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fabgen.airfoil import naca4
from fabgen.analysis.aero import airfoil_panels, lifting_line
from fabgen.analysis.frame import rectangle_section
from fabgen.analysis.skin_patch import (large_deflection_m, navier_deflection_m,
                                        square_plate_coefficient)
from fabgen.analysis.strength import (axial_tension_n, buckling_factors, element_stress_pa,
                                      joint_forces_n, rectangle_section_moduli, subdivided)
from fabgen.errors import SpecError
from fabgen.solver import FrameModel, LoadCase, solve_static
from fabgen.spec import parse_spec

E = 27e9
NU = 0.3


# -- plate --------------------------------------------------------------------------------------


def test_navier_square_plate_matches_timoshenko():
    # Timoshenko & Woinowsky-Krieger, Table 8: w_max = 0.00406 q a^4 / D (simply supported)
    assert square_plate_coefficient() == pytest.approx(0.00406, rel=5e-3)
    q, a, d = 250.0, 0.03, 4.8e-4
    assert float(navier_deflection_m(q, a, a, d)) == pytest.approx(0.00406 * q * a**4 / d, rel=5e-3)


def test_navier_rectangular_plate_and_symmetry():
    # Table 8, b/a = 2: alpha = 0.01013
    assert float(navier_deflection_m(1.0, 1.0, 2.0, 1.0)) == pytest.approx(0.01013, rel=5e-3)
    # the centre is the largest and the deflection is symmetric
    w = navier_deflection_m(1.0, 1.0, 1.0, 1.0, x_m=np.array([0.25, 0.75, 0.5]),
                            y_m=np.array([0.5, 0.5, 0.5]))
    assert w[0] == pytest.approx(w[1], rel=1e-12) and w[2] > w[0]


def test_large_deflection_limits():
    s, t, e = 0.0347, 0.127e-3, 2.5e9
    d = e * t**3 / (12 * (1 - 0.34**2))
    small = large_deflection_m(0.01, s, e, t, 0.34)
    assert small == pytest.approx(0.00406 * 0.01 * s**4 / d, rel=1e-3)  # plate for w << t
    r = s / 2
    q = 1e5
    big = large_deflection_m(q, s, e, t, 0.34)
    assert big == pytest.approx(0.662 * r * (q * r / (e * t)) ** (1 / 3), rel=0.02)  # membrane


# -- aerodynamics -------------------------------------------------------------------------------


def test_panel_method_naca0012_lift_slope_and_symmetry():
    p = airfoil_panels(naca4("0012", chord_mm=304.8))
    # thin-airfoil 2 pi, raised by thickness: 2 pi (1 + 0.77 t/c) for NACA 00xx
    assert p.lift_slope_per_rad == pytest.approx(2 * np.pi * (1 + 0.77 * 0.12), rel=0.02)
    assert abs(p.zero_lift_alpha_rad) < 1e-9
    cl = p.lift_coefficients(np.radians([-5.0, 5.0]))
    assert cl[0] == pytest.approx(-cl[1], rel=1e-9)
    assert cl[1] == pytest.approx(0.60, abs=0.015)  # Xfoil inviscid, alpha = 5 deg


def test_panel_method_cambered_zero_lift_angle():
    p = airfoil_panels(naca4("2412", chord_mm=1.0))
    # thin-airfoil theory for a NACA 24xx mean line: alpha_L0 = -2.08 deg
    assert math.degrees(p.zero_lift_alpha_rad) == pytest.approx(-2.08, abs=0.15)


@pytest.mark.parametrize("aspect_ratio", [4.0, 8.0])
def test_lifting_line_elliptic_wing(aspect_ratio):
    span = 1.0
    c0 = 4 * span / (np.pi * aspect_ratio)
    alpha = math.radians(5.0)
    line = lifting_line(span / 2, lambda y: c0 * np.sqrt(np.clip(1 - (2 * y / span) ** 2, 0, None)),
                        alpha, n_stations=20)
    assert line.aspect_ratio == pytest.approx(aspect_ratio, rel=1e-3)
    assert line.lift_coefficient[0] == pytest.approx(2 * np.pi * alpha / (1 + 2 / aspect_ratio),
                                                     rel=1e-3)
    assert line.span_efficiency[0] == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(line.cl[0], line.lift_coefficient[0], rtol=1e-3)  # uniform cl


def test_lifting_line_rectangular_wing_is_less_efficient():
    line = lifting_line(0.8, lambda y: np.full_like(y, 0.3048), math.radians(5.0))
    assert 0.9 < line.span_efficiency[0] < 1.0
    assert np.all(np.diff(line.cl[0]) <= 1e-12)  # cl falls towards the tip


# -- stress, joints, buckling ------------------------------------------------------------------


def _cantilever(n_el: int, length: float, w: float, t: float) -> FrameModel:
    sec = rectangle_section(w, t)
    x = np.linspace(0.0, length, n_el + 1)
    sup = np.zeros((n_el + 1, 6), bool)
    sup[0] = True
    return FrameModel(nodes=np.column_stack([x, 0 * x, 0 * x]),
                      elements=np.column_stack([np.arange(n_el), np.arange(1, n_el + 1)]),
                      area=sec["area"], torsion_j=sec["torsion_j"], inertia_y=sec["inertia_y"],
                      inertia_z=sec["inertia_z"], youngs_modulus=E,
                      shear_modulus=E / (2 * (1 + NU)), supports=sup)


def test_stress_recovery_matches_a_hand_cantilever():
    length, w, t = 0.2, 0.004, 0.0015
    model = _cantilever(1, length, w, t)
    p_z, p_y, n_x = 2.0, 0.5, 30.0
    f = np.zeros((2, 6))
    f[1] = (n_x, p_y, p_z, 0, 0, 0)
    (res,) = solve_static(model, [LoadCase(nodal=f)])
    sy, sz = rectangle_section_moduli(model)
    stress = element_stress_pa(res.element_end_forces, model.area, sy, sz)
    iy, iz = w * t**3 / 12, t * w**3 / 12
    hand = p_z * length * (t / 2) / iy + p_y * length * (w / 2) / iz + n_x / (w * t)
    assert stress[0] == pytest.approx(hand, rel=1e-9)
    assert axial_tension_n(res.element_end_forces)[0] == pytest.approx(n_x, rel=1e-9)


def test_joint_force_between_two_families():
    model = _cantilever(2, 0.2, 0.004, 0.0015)
    f = np.zeros((3, 6))
    f[2, 0] = 12.0
    f[2, 2] = -5.0
    (res,) = solve_static(model, [LoadCase(nodal=f)])
    joints = joint_forces_n(model, res.element_end_forces, np.array([0, 1]))
    assert joints[1] == pytest.approx(math.hypot(12.0, 5.0), rel=1e-9)  # all of it crosses
    assert joints[2] == 0.0  # one part only


def test_buckling_of_a_fixed_free_column():
    length, w = 0.2, 0.0015
    model = _cantilever(1, length, w, w)
    p = 1.0
    f = np.zeros((2, 6))
    f[1, 0] = -p
    (res,) = solve_static(model, [LoadCase(nodal=f)])
    lam = buckling_factors(model, axial_tension_n(res.element_end_forces)[None, :],
                           np.ones(1, bool))
    euler = np.pi**2 * E * w**4 / 12 / (4 * length**2 * p)
    assert lam[0] == pytest.approx(euler, rel=0.01)
    assert np.isinf(buckling_factors(model, -axial_tension_n(res.element_end_forces)[None, :],
                                     np.ones(1, bool))[0])  # in tension nothing buckles


def test_subdivision_keeps_the_static_solution():
    model = _cantilever(2, 0.2, 0.004, 0.0015)
    sub, origin = subdivided(model, np.array([True, False]), parts=3)
    assert sub.n_nodes == 5 and sub.n_elements == 4 and list(origin) == [1, 0, 0, 0]
    f = np.zeros((3, 6))
    f[2] = (3.0, 0.2, -1.0, 0.01, 0, 0)
    fs = np.zeros((5, 6))
    fs[:3] = f
    (a,) = solve_static(model, [LoadCase(nodal=f)])
    (b,) = solve_static(sub, [LoadCase(nodal=fs)])
    np.testing.assert_allclose(b.displacements[:3], a.displacements, rtol=1e-9, atol=1e-15)


# -- the spec -----------------------------------------------------------------------------------


def _template_data() -> dict:
    import tomllib
    from pathlib import Path

    return tomllib.loads((Path(__file__).parents[1] / "templates" / "dmw-2017.toml").read_text())


def test_aero_spec_defaults_and_errors():
    spec = parse_spec(_template_data())
    assert spec.aero.max_dynamic_pressure_pa == pytest.approx(4 * 47.88, rel=1e-3)
    assert (spec.aero.min_alpha_deg, spec.aero.max_alpha_deg) == (-4.0, 16.0)
    bad = _template_data()
    bad["aero"] = {"min_alpha_deg": 10.0, "max_alpha_deg": 5.0}
    with pytest.raises(SpecError, match="aero.max_alpha_deg"):
        parse_spec(bad)
    bad["aero"] = {"max_dynamic_pressure_pa": -1.0}
    with pytest.raises(SpecError, match="aero.max_dynamic_pressure_pa = -1"):
        parse_spec(bad)


# -- the paper's wing ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def dmw():
    from fabgen.analysis.cases import bench_cases
    from fabgen.analysis.flight import flight_loads
    from fabgen.analysis.frame import wing_frame
    from fabgen.pipeline import wing_from_spec

    wing = wing_from_spec(parse_spec(_template_data()))
    frame = wing_frame(wing)
    _, bench = bench_cases(frame)
    return wing, frame, flight_loads(wing, frame, bench)


def test_skin_patch_sizing_on_the_paper_wing(dmw):
    wing, _, fl = dmw
    s = fl.skin
    assert s.recommended_pitch_mm == pytest.approx(36.2, abs=0.3)  # paper: P = 36.2 mm
    assert s.panel_mm == pytest.approx(36.2 - 1.524)
    d = s.flexural_rigidity_nm
    assert s.panel_navier_deflection_mm == pytest.approx(
        0.00406e3 * s.panel_pressure_pa * (s.panel_mm * 1e-3) ** 4 / d, rel=5e-3)
    assert s.panel_deflection_mm < s.panel_navier_deflection_mm
    # a patch averages at most its peak, a small one nearly its peak, a large one much less
    assert np.all(s.patch_pressure_pa <= s.peak_pressure_pa[:, None] * (1 + 1e-9))
    np.testing.assert_allclose(s.patch_pressure_pa[:, 0], s.peak_pressure_pa, rtol=0.25)
    assert np.all(s.patch_pressure_pa[:, -1] < 0.6 * s.peak_pressure_pa)
    assert s.reynolds_number == pytest.approx(3.69e5, rel=0.01)


def test_flight_cases_on_the_paper_wing(dmw):
    wing, frame, fl = dmw
    by = {c.name: c for c in fl.cases}
    assert set(by) == {"twist", "flight", "flight + twist"}
    # the actuator's torque (drive stiffness x twist) twists the tip rib the target (the drive
    # stiffness is over the tip rib's twist: the tube's end turns further, 10.4 deg)
    assert math.degrees(by["twist"].tip_twist_rad) == pytest.approx(10.0, rel=0.03)
    assert by["twist"].lift_n == 0.0
    # the air loads are the lifting line's lift in body axes: N = L cos(alpha) (inviscid)
    alpha = math.radians(16.0)
    area = frame.span_m * 0.3048
    flight = by["flight"]
    lift = 191.52 * area * fl.wing_lift_coefficient
    assert flight.lift_n == pytest.approx(lift * math.cos(alpha), rel=0.02)
    # each section's force is normal to its effective flow (alpha less the induced angle): it
    # leans forward, by less than the geometric angle
    fx = flight.nodal_loads[:, 0].sum()
    assert -lift * math.sin(alpha) < fx < -lift * math.sin(alpha - math.radians(6.0))
    assert flight.tip_deflection_m > 0
    fos = wing.spec.requirements.factor_of_safety
    mat = wing.spec.material
    for c in fl.cases:  # ratios carry the factor of safety (the fixture is a short wing)
        assert 0 < c.stress_ratio < fos and 0 < c.joint_ratio < fos
        assert 1 < c.buckling_factor < 100
        e = c.max_stress_element
        allow = mat.compressive_strength_pa if c.stress_in_compression else mat.tensile_strength_pa
        assert c.stress_ratio == pytest.approx(fos * c.max_stress_pa / allow, rel=1e-12)
        assert c.element_ratio[e] == pytest.approx(c.stress_ratio, rel=1e-12)
    assert fl.max_stress_ratio == max(max(c.stress_ratio, c.joint_ratio) for c in fl.cases)


def test_a_strut_that_buckles_fails_verify(tmp_path, capsys):
    from fabgen import cli

    spec = tmp_path / "buckles.toml"
    # the default struts on a 3-cell stub at a dynamic pressure far past the default 191.5 Pa,
    # twisted only 0.2 deg: the flight case itself buckles (1.0 mm struts at 2 kPa did too, but
    # their parts take 10 s of repairs to cut)
    spec.write_text(
        'name = "buckles"\n'
        "[wing]\nchord_mm = 304.8\nhalf_span_cells = 3\n"
        "[aero]\nmax_dynamic_pressure_pa = 200000.0\n"
        "[requirements]\ntarget_twist_deg = 0.2\nservo_torque_nm = 100\n"
        "min_buckling_factor = 1.0\n", encoding="utf-8")
    out = tmp_path / "out"
    rc = cli.main(["verify", str(spec), "-o", str(out), "--no-pictures", "--modes", "1"])
    assert rc == 1
    record = json.loads((out / "verify.json").read_text())
    req = {q["name"]: q for q in record["requirements"]}
    assert req["buckling factor"]["passed"] is False
    assert req["buckling factor"]["value"] < 1.0
    assert min(c["buckling_factor"] for c in record["flight_loads"]["cases"]) < 1.0
    assert "check failed: buckling factor" in capsys.readouterr().err  # always checked
