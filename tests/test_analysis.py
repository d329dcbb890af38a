"""Load-case figures on cases with a known answer, brick mass by hand, mode classification."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fabgen.solver import FrameModel, LoadCase, solve_modal, solve_static
from fabgen.analysis.cases import flexural_modulus, section_twist, torsional_spring_constant
from fabgen.analysis.frame import rectangle_section, roll_to_normal, strut_mass_kg
from fabgen.analysis.modes import classify_modes
from fabgen.lattice import build_block

E, G, RHO = 27e9, 10e9, 1600.0


def beam(n: int, length: float, w: float, h: float, *, arm: float | None = None):
    """A prismatic beam along y (n elements), width w along x, height h along z; optionally a
    stiff arm at the tip from the axis to x = arm (the 'trailing edge')."""
    y = np.linspace(0.0, length, n + 1)
    nodes = np.column_stack([np.zeros_like(y), y, np.zeros_like(y)])
    el = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    s = rectangle_section(w, h)  # local y = x (width), local z = z (height) for a beam along y
    props = dict(area=[s["area"]] * n, torsion_j=[s["torsion_j"]] * n, inertia_y=[s["inertia_y"]] * n,
                 inertia_z=[s["inertia_z"]] * n, density=[RHO] * n)
    if arm is not None:
        nodes = np.vstack([nodes, [arm, length, 0.0]])
        el = np.vstack([el, [n, n + 1]])
        for k in ("area", "torsion_j", "inertia_y", "inertia_z"):
            props[k].append(props[k][0] * 1e4)
        props["density"].append(0.0)
    m = len(el)
    model = FrameModel(nodes=nodes, elements=el, youngs_modulus=E, shear_modulus=G,
                       supports=np.zeros((len(nodes), 6), bool), **{k: np.array(v) for k, v in props.items()})
    return model, s


def test_rectangle_torsion_constant_matches_series():
    # square: J = 0.1406 a^4; 2:1 -> 0.229 a b^3 (Roark)
    assert rectangle_section(1.0, 1.0)["torsion_j"] == pytest.approx(0.1406, rel=3e-3)
    assert rectangle_section(2.0, 1.0)["torsion_j"] == pytest.approx(0.229 * 2.0, rel=5e-3)


def test_three_point_bend_of_a_prismatic_beam_gives_e():
    L, w, h = 1.0, 0.05, 0.02
    model, s = beam(40, L, w, h)
    sup = np.zeros((model.n_nodes, 6), bool)
    sup[0, [0, 1, 2, 4, 5]] = True  # pin (its twist and in-plane rotation held too)
    sup[-1, [0, 2]] = True  # roller
    model = model.replace(supports=sup)
    f = np.zeros((model.n_nodes, 6))
    f[20, 2] = -10.0
    (r,) = solve_static(model, [LoadCase(nodal=f)])
    d = -r.displacements[20, 2]
    assert flexural_modulus(10.0, d, L, w, h) == pytest.approx(E, rel=0.01)


def test_torsion_of_a_prismatic_beam_gives_gj_over_l():
    L, w, h, b = 1.0, 0.04, 0.02, 0.2
    model, s = beam(40, L, w, h, arm=b)
    sup = np.zeros((model.n_nodes, 6), bool)
    sup[0] = True
    model = model.replace(supports=sup)
    f = np.zeros((model.n_nodes, 6))
    f[-1, 2] = 1.0  # vertical force at the 'trailing edge'
    t = np.zeros((model.n_nodes, 6))
    t[40, 4] = -1.0  # pure torque at the tip (TE up)
    r_f, r_t = solve_static(model, [LoadCase(nodal=f), LoadCase(nodal=t)])
    gj_l = G * s["torsion_j"] / L
    d_te, d_axis = r_f.displacements[-1, 2], r_f.displacements[40, 2]
    # the paper's tau with the deflection measured from the axis is GJ/L
    assert torsional_spring_constant(1.0, d_te - d_axis, b) == pytest.approx(gj_l, rel=0.01)
    # the bench figure with the raw deflection includes the bending under the same force
    d_expected = b * math.tan(b / gj_l) + L**3 / (3 * E * s["inertia_y"])
    assert d_te == pytest.approx(d_expected, rel=0.01)
    tip = np.array([40, model.n_nodes - 1])
    assert 1.0 / section_twist(model.nodes[tip], r_t.displacements[tip]) == pytest.approx(gj_l, rel=0.01)


def test_cuboct_brick_mass_is_the_hand_count():
    p = 36.2
    lat = build_block(2, 2, 2, cell="cuboct", pitch_mm=p)
    assert lat.n_struts == 8 * 12  # cuboct cells share nodes, never struts
    w, t = 1.524, 1.524
    hand_g = 96 * (p / math.sqrt(2)) * w * t * 1e-9 * RHO * 1e3
    assert strut_mass_kg(lat, w, t, RHO) * 1e3 == pytest.approx(hand_g, rel=1e-12)


def test_kelvin_brick_mass_is_the_hand_count():
    # 36 struts of P/(2 sqrt 2) per Kelvin cell; the 4 struts of a square face are shared by the
    # two cells that meet there: 36 n^3 - 4 x (3 n^2 (n - 1)) interior faces
    p, n = 36.2, 3
    lat = build_block(n, n, n, cell="kelvin", pitch_mm=p)
    count = 36 * n**3 - 4 * 3 * n**2 * (n - 1)
    assert lat.n_struts == count
    w, t = 1.524, 2.0
    hand_g = count * p / (2 * math.sqrt(2)) * w * t * 1e-9 * RHO * 1e3
    assert strut_mass_kg(lat, w, t, RHO) * 1e3 == pytest.approx(hand_g, rel=1e-12)


def test_roll_puts_local_z_on_the_normal():
    from fabgen.solver.elements import local_axes

    rng = np.random.default_rng(1)
    nodes = rng.standard_normal((8, 3))
    el = np.array([[0, 1], [2, 3], [4, 5], [6, 7]])
    nodes[7] = nodes[6] + [0, 0, 1.0]  # a vertical member
    d = nodes[el[:, 1]] - nodes[el[:, 0]]
    normal = np.cross(d, rng.standard_normal((4, 3)))
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    roll = roll_to_normal(nodes, el, normal)
    m = FrameModel(nodes=nodes, elements=el, area=1, torsion_j=1, inertia_y=1, inertia_z=1,
                   youngs_modulus=1, shear_modulus=1, supports=False, roll_rad=roll)
    z = local_axes(m)[:, 2]
    assert np.allclose(np.abs(np.einsum("ij,ij->i", z, normal)), 1.0)


def cantilever_modes(L: float, w: float, h: float, n_modes: int):
    """The classified lowest modes of a beam (30 elements) clamped at y = 0, and its section."""
    model, s = beam(30, L, w, h)
    sup = np.zeros((model.n_nodes, 6), bool)
    sup[0] = True
    modal = solve_modal(model.replace(supports=sup), n_modes)
    freqs, shapes = modal.frequencies_hz, modal.mode_shapes
    return classify_modes(model.nodes, freqs, shapes, radius=math.sqrt((w * w + h * h) / 12)), s


def test_mode_classification_of_a_cantilever_beam():
    L, w, h = 1.0, 0.03, 0.01  # weak axis z: first bending is out of plane (z)
    modes, s = cantilever_modes(L, w, h, 6)
    mass_per_length = RHO * s["area"]
    f_bend = lambda beta, inertia: beta**2 / (2 * math.pi) * math.sqrt(E * inertia / (mass_per_length * L**4))  # noqa: E731
    assert modes[0].label == "1st bending"
    assert modes[0].frequency_hz == pytest.approx(f_bend(1.875104, s["inertia_y"]), rel=0.01)
    labels = [m.label for m in modes]
    assert "1st in-plane bending" in labels and "2nd bending" in labels
    k = labels.index("1st in-plane bending")
    assert modes[k].frequency_hz == pytest.approx(f_bend(1.875104, s["inertia_z"]), rel=0.01)
    assert modes[labels.index("2nd bending")].frequency_hz == pytest.approx(
        f_bend(4.694091, s["inertia_y"]), rel=0.01)
    for m in modes:
        assert m.kind in ("bending", "in-plane bending", "torsion", "axial")


def test_mode_classification_finds_the_cantilever_torsion_mode():
    # a squarer section brings torsion down among the first modes; its frequency is
    # f = (1/4L) sqrt(GJ / (rho J)): the solver (like Frame3DD) gives an element the rotatory
    # inertia rho J L about its axis
    modes, s = cantilever_modes(1.0, 0.02, 0.015, 10)
    L = 1.0
    torsion = [m for m in modes if m.kind == "torsion"]
    assert torsion and torsion[0].label == "1st torsion"
    f_tor = 1 / (4 * L) * math.sqrt(G * s["torsion_j"] / (RHO * s["torsion_j"]))
    assert torsion[0].frequency_hz == pytest.approx(f_tor, rel=0.01)


def test_twisting_wing_section_has_no_bending_share():
    # a rigid twist about an axis off the section's centroid is pure torsion when referred to it
    x = np.linspace(0.0, 0.2, 5)
    y = np.repeat(np.linspace(0.1, 1.0, 10), 5)
    nodes = np.column_stack([np.tile(x, 10), y, np.zeros_like(y)])
    theta = y / y.max()
    shape = np.zeros((len(y), 6))
    shape[:, 2] = theta * (nodes[:, 0] - 0.06)
    (m,) = classify_modes(nodes, np.array([1.0]), shape[None], axis_xz=(0.06, 0.0))
    assert m.label == "1st torsion" and m.shares["bending"] < 1e-9


def test_wing_frame_caps_and_lumped_joint_mass_add_up():
    from fabgen.analysis.frame import ElementKind, wing_frame
    from fabgen.part_mass import joint_node_mass_kg
    from fabgen.lattice.caps import surface_caps
    from fabgen.parts.catalog import build_catalog
    from fabgen.spec import load_spec
    from fabgen.pipeline import wing_from_spec

    wing = wing_from_spec(load_spec("templates/dmw-2017.toml"))
    bare = wing_frame(wing, caps=False)
    framed = wing_frame(wing)
    n_caps = int((framed.kind == ElementKind.SURFACE_CAP).sum())
    assert n_caps > 0 and framed.model.n_elements == bare.model.n_elements + n_caps
    caps = framed.kind == ElementKind.SURFACE_CAP
    m = framed.model
    length = np.linalg.norm(m.nodes[m.elements[caps, 1]] - m.nodes[m.elements[caps, 0]], axis=1)
    assert framed.cap_mass_kg == pytest.approx((length * m.area[caps] * m.density[caps]).sum())
    # the caps' sections are the parts' as cut: rib caps the 1.5 mm design web + 0.1 mm, at
    # most the strut (1.524 mm), stringer caps strut-wide
    from fabgen.lattice.cells import Family
    from fabgen.wing import rib_cap_width_mm
    w_rib = rib_cap_width_mm(wing.spec)
    assert w_rib == pytest.approx(1.524)
    t = wing.spec.structure.sheet_thickness_mm
    _, fam = surface_caps(wing.lattice)  # the caps follow the struts in this order
    assert np.allclose(m.area[caps][fam == Family.RIB], w_rib * t * 1e-6)
    assert np.allclose(m.area[caps][fam == Family.STRINGER], 1.524 * t * 1e-6)
    # the cut parts' mass beyond struts + caps is lumped on the nodes, and nothing is lost
    catalog = build_catalog(wing)
    joints = joint_node_mass_kg(wing, catalog, *surface_caps(wing.lattice))
    lumped = wing_frame(wing, joint_node_mass_kg=joints)
    extra = lumped.model.node_mass.sum() - framed.model.node_mass.sum()
    assert extra == pytest.approx(lumped.joint_mass_kg)
    cut_kg = sum(catalog.mass_by_family_g(1.524, 1600.0).values()) * 1e-3
    assert lumped.strut_mass_kg + lumped.cap_mass_kg + lumped.joint_mass_kg == pytest.approx(cut_kg)
    # ... where it is: the rib tails (the longest piece beyond the lattice) sit on the aft nodes
    x = wing.lattice.nodes[:, 0]
    aft, fore = x > x.max() - 1.0, x < x.min() + 1.0
    assert joints[aft].sum() > joints[fore].sum() > 0
    assert joints[aft].sum() > 3 * joints[~aft & ~fore].sum() / (len(np.unique(np.round(x))) - 2)


def test_wing_with_a_kelvin_region_verifies_and_makes_no_parts():
    """A Kelvin region (the paper's second voxel type) is joined, so the wing is no mechanism;
    it makes no flat parts (its struts leave the mid-planes), has no caps there, and its
    spanwise string of soft cells costs bending stiffness."""
    from fabgen.analysis import verify_wing
    from fabgen.analysis.frame import ElementKind
    from fabgen.parts.catalog import parts_catalog
    from fabgen.spec import parse_spec
    from fabgen.pipeline import wing_from_spec

    def wing(regions):
        return wing_from_spec(parse_spec({"wing": {"half_span_cells": 8},
                                      "lattice": {"regions": regions}}))

    plain = wing([])
    mixed = wing([{"cell": "kelvin", "chord_cells": [3, 5], "span_cells": [2, 6]}])
    catalog, note = parts_catalog(mixed)
    assert catalog is None and "kelvin" in note
    a, b = verify_wing(plain, modes=1), verify_wing(mixed, modes=1)
    assert np.isfinite(b.bench.flexural_modulus_pa) and b.modes[0].frequency_hz > 0
    assert b.bench.flexural_modulus_pa < a.bench.flexural_modulus_pa
    caps = b.frame.model.elements[b.frame.kind == ElementKind.SURFACE_CAP]
    kelvin = mixed.lattice.cell_types.index("kelvin")
    kelvin_nodes = np.unique(mixed.lattice.struts[mixed.lattice.strut_cell_type == kelvin])
    assert not np.isin(caps, kelvin_nodes).all(axis=1).any()


def _template(name: str, **sections):
    from dataclasses import replace

    from fabgen.spec import load_spec

    spec = load_spec(f"templates/{name}.toml")
    return replace(spec, **{k: replace(getattr(spec, k), **v) for k, v in sections.items()})


def test_bearing_spokes_reach_the_diamond_of_the_tube_layer():
    """On a three-layer wing the bearings join the tube to the diamond of the middle layer:
    every bearing spoke is half a pitch long (P/2 from the axis to the diamond's nodes); the
    tip cap's spokes reach its tab pairs' nodes on all three sheet levels."""
    from fabgen.analysis.frame import ElementKind, wing_frame
    from fabgen.pipeline import wing_from_spec

    spec = _template("madcat-2019-scale", wing={"half_span_mm": None, "half_span_cells": 3})
    frame_wing = wing_from_spec(spec)
    frame = wing_frame(frame_wing)
    m = frame.model
    for kind in (ElementKind.BEARING_SPOKE, ElementKind.CAP_SPOKE):
        el = m.elements[frame.kind == kind]
        length = np.linalg.norm(m.nodes[el[:, 1]] - m.nodes[el[:, 0]], axis=1)
        if kind == ElementKind.BEARING_SPOKE:
            assert np.allclose(length, spec.lattice.pitch_mm * 1e-3 / 2)
        else:  # the tip plate reaches the node of every tab pair through it, each once, on
            # the tip face where the tube now ends (fabgen.tip_tabs)
            from fabgen.tip_tabs import tab_sites

            sites = tab_sites(frame_wing)
            assert len(sites) > 0 and sorted(el[:, 1].tolist()) == sorted(sites.tolist())
            assert np.allclose(m.nodes[el[:, 1], 1], m.nodes[el[:, 0], 1])  # in its plane
            assert length.min() >= spec.lattice.pitch_mm * 1e-3 / 2 - 1e-12


def test_root_fixture_and_tip_cap_are_boundary_conditions_the_spec_chooses():
    """A cuboct root face has nodes only at mid-height: held alone it is a hinge line, softer in
    torsion than the root rib clamped with it, whichever way the tube meets the tip (the cap
    plate on its tabs at the stringers' last feet, or the tip rib's four diamond nodes). With the
    face alone the first mode is the paper's pure torsion."""
    from fabgen.analysis import verify_wing
    from fabgen.spec import RootFixture, TipCap
    from fabgen.pipeline import wing_from_spec

    def run(root, cap):
        spec = _template("dmw-2017", wing={"half_span_cells": 10},
                         bench={"root_fixture": RootFixture(root)},
                         torque_tube={"tip_cap": TipCap(cap)})
        return verify_wing(wing_from_spec(spec), modes=2)

    stiff, hinge, diamond, loose = (run("rib", "plate"), run("face", "plate"),
                                    run("rib", "diamond"), run("face", "diamond"))
    k = lambda r: r.bench.drive_stiffness_nm_per_rad  # noqa: E731
    assert k(stiff) > k(hinge) and k(diamond) > k(loose)
    assert loose.modes[0].kind == hinge.modes[0].kind == "torsion"
    # the three-point bend has no root fixture: only the tip cap changes it
    assert stiff.bench.flexural_modulus_pa == pytest.approx(hinge.bench.flexural_modulus_pa)


def test_bench_cases_on_a_prismatic_beam_give_beam_theory():
    """The wing's own load-case code (supports, loads, figures) run on a beam dressed as a
    WingFrame: a beam along y with a stiff arm to the 'trailing edge' at both ends. E_f comes back
    as E, the bench tau as F b / arctan(d / b) with d from beam theory, the drive stiffness GJ/L."""
    from fabgen.analysis.cases import bench_cases
    from fabgen.analysis.frame import ElementKind, WingFrame
    from fabgen.spec import RootFixture

    L, w, h, b, n = 1.0, 0.04, 0.02, 0.2, 40
    line, s = beam(n, L, w, h, arm=b)  # nodes 0..n on the axis, n + 1 the tip arm's end
    nodes = np.vstack([line.nodes, [b, 0.0, 0.0]])  # and a root arm, node n + 2
    el = np.vstack([line.elements, [0, n + 2]])
    cols = {k: np.r_[getattr(line, k), getattr(line, k)[-1]] for k in (
        "area", "torsion_j", "inertia_y", "inertia_z", "density")}
    model = FrameModel(nodes=nodes, elements=el, youngs_modulus=E, shear_modulus=G,
                       supports=np.zeros((len(nodes), 6), bool), **cols)
    none = np.zeros(0, np.int64)
    frame = WingFrame(
        model=model, kind=np.full(len(el), ElementKind.STRUT, np.int8), n_lattice_nodes=len(nodes),
        tube_nodes=none, root_nodes=np.array([0, n + 2]), root_rib_nodes=none,
        root_fixture=RootFixture.FACE, tip_cap=None, tip_nodes=np.array([n, n + 1]),
        centre_nodes=np.array([n // 2]), te_node=n + 1, tip_section_nodes=np.array([n, n + 1]),
        surface_nodes=none, axis_x_m=0.0, axis_z_m=0.0, span_m=L, width_m=w, height_m=h,
        lattice_width_m=w, lattice_height_m=h, tube_length_m=0.0, strut_mass_kg=0.0,
        cap_mass_kg=0.0, joint_mass_kg=0.0, tube_mass_kg=0.0, skin_mass_kg=0.0,
        hardware_mass_kg=0.0)
    _, fig = bench_cases(frame)
    assert fig.flexural_modulus_pa == pytest.approx(E, rel=0.01)
    gj_l = G * s["torsion_j"] / L
    d = b * b / gj_l + L**3 / (3 * E * s["inertia_y"])
    assert fig.spring_constant_nm_per_rad == pytest.approx(1.0 * b / math.atan(d / b), rel=0.01)
    assert fig.drive_stiffness_nm_per_rad == pytest.approx(gj_l, rel=0.01)


def test_tip_plate_skips_a_node_on_the_tube_axis():
    """A cubic cell's body-centre node lies on the tube axis: the plate must not join it by a
    zero-length spoke (it is part of the tip rib's lattice anyway)."""
    from fabgen.analysis import verify_wing
    from fabgen.spec import CellType
    from fabgen.pipeline import wing_from_spec

    spec = _template("naca2412-p30", lattice={"cell": CellType.CUBIC},
                     wing={"half_span_mm": None, "half_span_cells": 4})
    r = verify_wing(wing_from_spec(spec), modes=1)
    assert np.isfinite(r.bench.drive_stiffness_nm_per_rad) and r.modes[0].frequency_hz > 0


def test_odd_span_loads_the_central_rib():
    from fabgen.analysis.frame import wing_frame
    from fabgen.pipeline import wing_from_spec

    for n in (5, 6):
        frame = wing_frame(wing_from_spec(_template("dmw-2017", wing={"half_span_cells": n})))
        y = frame.model.nodes[frame.centre_nodes, 1]
        assert np.allclose(y, frame.span_m / 2) and len(y) > 1
