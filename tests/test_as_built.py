"""The check is of the wing the parts make (issue 23): the joints' load paths in the frame.

* the solver's zero-length springs against closed forms;
* the one-sided contacts (:func:`fabgen.analysis.connections.solve_as_built`) on a two-bar frame
  with a compression-only contact (and with a tie) and on a beam on one-sided supports;
* the as-built value of a wing (:func:`fabgen.as_built.as_built`): every shared node a recorded
  connection; a stringer cell's butt carries no tension, and E_f falls by as much as that
  path carried; adding the path back gives the rigid-node figure;
* a wing that breaks at its own target twist, with no requirements set, exits 1 naming the
  case and the member.
"""

from __future__ import annotations

import dataclasses
import json
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import short_template
from fabgen.as_built import Connections, as_built
from fabgen.analysis.connections import solve_as_built
from fabgen.analysis.cases import bench_cases
from fabgen.analysis.frame import wing_frame
from fabgen.load_paths import LOAD_PATHS, Law
from fabgen.solver import FrameModel, LoadCase, solve_static

E, A, I = 70e9, 1e-4, 1e-8  # a bar / beam [Pa, m^2, m^4]


def _connection(keeper: int, law, separates=(0,) * 6, spring=(0.0,) * 6) -> Connections:
    one = lambda v, dt: np.asarray([v], dt)  # noqa: E731
    return Connections(node=one(keeper, np.int64), keeper=one(0, np.int64),
                       joined=one(1, np.int64), path=one(0, np.int8),
                       law=one(law, np.int8), separates=one(separates, np.int8),
                       spring_n_per_m=one(spring, float), tied=one(False, bool),
                       lift=one(0, np.int8))


def _two_bars(law, separates, spring=(0.0,) * 6):
    """Bar 1 from node 0 (clamped) to node 1; bar 2 from node 2 (a copy of node 1, joined to it
    by the connection) to node 3; 1 m each along x, every DOF but Dx held."""
    nodes = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    n_lat = 2  # nodes 0, 1 are the 'lattice'; node 2 is the connection's copy of node 1
    nodes = nodes[[0, 1, 2, 3]]
    sup = np.ones((4, 6), bool)
    sup[1:, 0] = False
    conn = _connection(1, law, separates, spring)
    k_pen = 1e3 * E * A
    stiff = np.where(np.asarray(law) == Law.RIGID, k_pen, k_pen)[None, :]
    model = FrameModel(nodes=nodes, elements=[[0, 1], [2, 3]], area=A, torsion_j=I,
                       inertia_y=I, inertia_z=I, youngs_modulus=E, shear_modulus=E / 2.6,
                       supports=sup, spring_nodes=[[1, 2]], spring_stiffness=stiff)
    frame = SimpleNamespace(connections=conn, n_lattice_nodes=n_lat)
    return frame, model


def test_a_rigid_spring_joins_two_beams_as_one():
    """A cantilever cut in two and joined by a rigid spring bends as the whole one (1e-3)."""
    L, P = 1.0, 10.0
    nodes = np.array([[0.0, 0, 0], [L / 2, 0, 0], [L / 2, 0, 0], [L, 0, 0]])
    sup = np.zeros((4, 6), bool)
    sup[0] = True
    k = np.array([[1e3 * E * A / (L / 2)] * 3 + [1e3 * E * I / (L / 2)] * 3])
    model = FrameModel(nodes=nodes, elements=[[0, 1], [2, 3]], area=A, torsion_j=I, inertia_y=I,
                       inertia_z=I, youngs_modulus=E, shear_modulus=E / 2.6, supports=sup,
                       spring_nodes=[[1, 2]], spring_stiffness=k)
    f = np.zeros((4, 6))
    f[3, 2] = -P
    (res,) = solve_static(model, [LoadCase(nodal=f)])
    assert res.displacements[3, 2] == pytest.approx(-P * L**3 / (3 * E * I), rel=2e-3)
    # the spring's force is the shear and moment at the cut
    force = model.spring_forces(res.displacements)[0]
    assert force[2] == pytest.approx(P, rel=1e-6)  # it holds the tip half up
    # a hinge: no rotational stiffness about y, the tip beam is a mechanism about the hinge
    hinge = k.copy()
    hinge[0, 4] = 0.0
    with pytest.raises(Exception, match="mechanism|stiffness"):
        solve_static(model.replace(spring_stiffness=hinge), [LoadCase(nodal=f)])


@pytest.mark.parametrize("push", [True, False])
def test_a_compression_only_contact_pushes_and_never_pulls(push):
    """Two bars in line meeting at a butt: pushed, the contact closes and both bars carry the
    load (tip moves F 2L / EA); pulled, it opens: nothing but the solver's regularisation
    (1e-7 of the penalty) holds the outer bar, which flies off (a mechanism, as a pulled butt
    is)."""
    law = [Law.CONTACT, Law.RIGID, Law.RIGID, Law.RIGID, Law.RIGID, Law.RIGID]
    frame, model = _two_bars(law, (1, 0, 0, 0, 0, 0))  # bar 2 leaves bar 1 along +x
    F = -100.0 if push else 100.0
    f = np.zeros((4, 6))
    f[3, 0] = F
    (res,), (state,), _ = solve_as_built(frame, model, [LoadCase(nodal=f)])
    assert state.converged and state.closed[0, 0] == push
    n1 = -res.element_end_forces[0, 0]  # bar 1's tension
    if push:
        assert res.displacements[3, 0] == pytest.approx(F * 2.0 / (E * A), rel=2e-3)
        assert n1 == pytest.approx(F, rel=1e-6)
        assert state.opened_count == 0
    else:
        assert state.opened_count == 1
        assert res.displacements[3, 0] > 1e3 * F * 2.0 / (E * A)


def test_a_tie_holds_an_open_contact_with_its_stiffness():
    """The same butt with a tie of stiffness k: pulled, the tie stretches F / k."""
    k_tie = 1e6
    law = [Law.CONTACT_TIE, Law.RIGID, Law.RIGID, Law.RIGID, Law.RIGID, Law.RIGID]
    frame, model = _two_bars(law, (1, 0, 0, 0, 0, 0), (k_tie, 0, 0, 0, 0, 0))
    F = 100.0
    f = np.zeros((4, 6))
    f[3, 0] = F
    (res,), (state,), _ = solve_as_built(frame, model, [LoadCase(nodal=f)])
    assert not state.closed[0, 0]
    assert res.displacements[3, 0] == pytest.approx(2 * F / (E * A) + F / k_tie, rel=1e-4)
    assert state.forces[0, 0] == pytest.approx(-F, rel=1e-6)  # the tie pulls bar 2 back


def test_a_beam_on_one_sided_supports_lifts_off_the_far_one():
    """A beam on three supports that push but never pull (A at 0, B at L, C at L + a), a load P
    at the middle of AB: C would have to pull the beam down, so it lifts off: the reactions
    are P/2 at A and B, C carries nothing, mid-span sags P L^3 / 48 EI and the tip C rises
    theta_B a = P L^2 a / 16 EI. A two-sided C instead pulls."""
    L, a, P, n = 1.0, 0.5, 100.0, 30
    xs = np.linspace(0.0, L + a, n + 1)
    at = [0, int(round(n * L / (L + a))), n]  # beam nodes at A, B, C
    assert np.allclose(xs[at], [0.0, L, L + a])
    ground = np.column_stack([xs[at], np.zeros(3), np.zeros(3)])
    others = [i for i in range(n + 1) if i not in at]
    # keepers (the ground nodes) and the beam's own nodes first, the beam's support nodes last
    nodes = np.concatenate([ground, np.column_stack([xs[others], 0 * xs[others], 0 * xs[others]]),
                            np.column_stack([xs[at], np.zeros(3), np.zeros(3)])])
    n_lat = 3 + len(others)
    index = np.empty(n + 1, np.int64)
    index[others] = 3 + np.arange(len(others))
    index[at] = n_lat + np.arange(3)
    elements = np.column_stack([index[:-1], index[1:]])
    sup = np.zeros((len(nodes), 6), bool)
    sup[:3] = True  # the ground
    sup[3:, [1, 3, 5]] = True  # a plane frame in x-z
    sup[index[0], 0] = True  # the beam held along x at A
    law = [Law.RIGID, Law.RIGID, Law.CONTACT, Law.FREE, Law.FREE, Law.FREE]
    conn = Connections(node=np.arange(3), keeper=np.zeros(3, np.int64),
                       joined=np.ones(3, np.int64), path=np.zeros(3, np.int8),
                       law=np.array([law] * 3, np.int8),
                       separates=np.array([[0, 0, 1, 0, 0, 0]] * 3, np.int8),
                       spring_n_per_m=np.zeros((3, 6)), tied=np.zeros(3, bool),
                       lift=np.zeros(3, np.int8))
    k_pen = 1e3 * E * A / (L / n)
    k = np.tile([k_pen] * 3 + [1e3 * E * I / (L / n)] * 3, (3, 1))
    model = FrameModel(nodes=nodes, elements=elements, area=A, torsion_j=I, inertia_y=I,
                       inertia_z=I, youngs_modulus=E, shear_modulus=E / 2.6, supports=sup,
                       spring_nodes=np.column_stack([np.arange(3), n_lat + np.arange(3)]),
                       spring_stiffness=k)
    frame = SimpleNamespace(connections=conn, n_lattice_nodes=n_lat)
    mid = int(round(n * (L / 2) / (L + a)))
    f = np.zeros((len(nodes), 6))
    f[index[mid], 2] = -P
    (res,), (state,), (solved,) = solve_as_built(frame, model, [LoadCase(nodal=f)])
    assert state.converged and state.closed[:, 2].tolist() == [True, True, False]
    reaction = solved.spring_forces(res.displacements)[:, 2]  # what each support pushes up
    assert reaction == pytest.approx([P / 2, P / 2, 0.0], abs=2e-3 * P)
    d = res.displacements[:, 2]
    assert d[index[mid]] == pytest.approx(-P * L**3 / (48 * E * I), rel=3e-3)
    assert d[index[-1]] == pytest.approx(P * L**2 * a / (16 * E * I), rel=5e-3)
    two_sided = dataclasses.replace(conn, law=np.array([[Law.RIGID] * 3 + [Law.FREE] * 3] * 3,
                                                       np.int8))
    (r2,), _, (m2,) = solve_as_built(SimpleNamespace(connections=two_sided, n_lattice_nodes=n_lat),
                                     model, [LoadCase(nodal=f)])
    assert m2.spring_forces(r2.displacements)[2, 2] < -0.05 * P  # C pulls the tip down


# -- a wing --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A 4-cell dmw-2017, continuous stringers (the default) and stringer cells."""
    from fabgen.parts.catalog import parts_catalog
    from fabgen.pipeline import wing_from_spec
    from fabgen.spec import load_spec

    folder = tmp_path_factory.mktemp("as_built")
    out = {}
    for cells in (False, True):
        path = short_template("dmw-2017", folder, cells=4)
        text = path.read_text().replace("[machine]", f"[joints]\nstringer_cells = "
                                                      f"{'true' if cells else 'false'}\n\n[machine]")
        path.write_text(text)
        wing = wing_from_spec(load_spec(path))
        catalog, _ = parts_catalog(wing)
        out[cells] = (wing, catalog, as_built(wing, catalog))
    return out


def test_every_shared_node_is_a_recorded_joint(built):
    from fabgen.joints import JointKind

    for cells, (wing, catalog, ab) in built.items():
        conn = ab.connections
        names = {p.name for p in LOAD_PATHS}
        count = conn.count()
        assert set(count) <= names and "unrecorded" not in count, count
        j = catalog.joints
        crossings = len(j.of_kind(JointKind.SLOT_CROSSING))
        assert count.get("interlocked_crossing", 0) + count.get("butt_crossing", 0) == crossings
        feet = j.parts[j.of_kind(JointKind.FOOT_ON_SHEET)]
        assert count["foot_on_sheet"] == int(np.sum(feet[:, [0, 2]] >= 0))
        # a tied foot is held both ways, an untied one only stands on the sheet
        foot = conn.path == [p.name for p in LOAD_PATHS].index("foot_on_sheet")
        assert np.all(conn.law[foot & conn.tied, 2] == Law.RIGID)
        assert np.all(conn.law[foot & ~conn.tied, 2] == Law.CONTACT)
        # a snap-fit holds its stringer as it leaves the rib: across a seat cut open (a
        # continuous half: nothing the other way), or a cell's closed seat in tension
        snaps = len(j.of_kind(JointKind.SNAP_FIT))
        sprung = Law.CONTACT_TIE if cells else Law.TIE
        assert snaps > 0 and np.sum(conn.law[:, 2] == sprung) >= snaps
        inter = conn.path == [p.name for p in LOAD_PATHS].index("interlocked_crossing")
        assert np.all(np.isin(conn.law[inter, 2], (Law.FREE, Law.TIE)))
        # the butts: only with cells, and they push along y
        butt = conn.path == [p.name for p in LOAD_PATHS].index("butt_crossing")
        assert butt.any() == cells
        assert np.all(conn.law[butt, 1] == Law.CONTACT) and np.all(conn.separates[butt, 1] != 0)
        assert np.all(conn.law[butt, 3:] == Law.FREE)
        assert ab.element_part.min() >= 0  # every strut and cap is a part's


def test_the_butts_tension_path_is_what_stiffens_the_wing(built):
    """Stringer cells butt on their ribs: on the bending's tension side the contacts open in y
    and the caps carry nothing across the rib. Giving the butts a two-sided y path raises E_f;
    every connection rigid raises it to the rigid-node frame's, which the continuous halves
    approach with their seats cut open and the snap-fits' compliant latches."""
    wing, _, ab = built[True]
    conn = ab.connections

    def e_f(law, built_=ab, wing_=wing):
        value = dataclasses.replace(built_, connections=dataclasses.replace(
            built_.connections, law=law))
        _, bench = bench_cases(wing_frame(wing_, as_built=value))
        return bench

    cells = e_f(conn.law)
    bend = next(c for c in cells.cases if c.name == "bending")
    assert bend.contacts.converged and bend.contacts.opened_by_path.get("butt_crossing", 0) > 0
    law = conn.law.copy()
    law[:, 1] = np.where(law[:, 1] == Law.CONTACT, Law.RIGID, law[:, 1])
    pulled = e_f(law)
    rigid = e_f(np.zeros_like(law))
    wing_c, _, ab_c = built[False]
    cont = e_f(ab_c.connections.law, ab_c, wing_c)
    assert cells.flexural_modulus_pa < 0.9 * pulled.flexural_modulus_pa
    assert pulled.flexural_modulus_pa < 0.9 * rigid.flexural_modulus_pa
    # (within 6 %: a snap-fit holds a lifted seat only by its link's bending, 3 E I / G^3)
    # the continuous halves' seats are cut open (they carry nothing across the sheet; a
    # snap-fit's compliant latch holds one way): 82 % of the rigid frame on this 4-cell stub
    # (the full dmw-2017: 96 %), with the seats closed it was within 6 %
    assert 0.75 * rigid.flexural_modulus_pa < cont.flexural_modulus_pa \
        < rigid.flexural_modulus_pa
    assert cells.flexural_modulus_pa < 0.75 * cont.flexural_modulus_pa


def test_the_rigid_connections_reproduce_the_rigid_node_frame(built):
    """Every connection rigid: the frame with per-part nodes and penalty springs is the
    frame with one node per lattice node, to the penalty's 1e-3 of a strut (2e-4 here)."""
    wing, _, ab = built[False]
    conn = ab.connections
    rigid = dataclasses.replace(ab, connections=dataclasses.replace(
        conn, law=np.zeros_like(conn.law)))
    _, b_springs = bench_cases(wing_frame(wing, as_built=rigid))
    joints = dataclasses.replace  # the same masses, rigid nodes
    _, b_nodes = bench_cases(wing_frame(wing, joint_node_mass_kg=ab.joint_node_mass_kg,
                                        hardware_node_mass_kg=ab.hardware_node_mass_kg))
    del joints
    for key in ("flexural_modulus_pa", "spring_constant_nm_per_rad", "drive_stiffness_nm_per_rad"):
        assert getattr(b_springs, key) == pytest.approx(getattr(b_nodes, key), rel=1e-3), key


def test_a_wing_that_breaks_at_its_target_twist_exits_1(tmp_path, capsys):
    """NACA 0015, 250 mm chord, P = 30 mm, 10 cells, no requirements: at 10 deg its struts are
    over their allowable and it buckles; verify exits 1 naming the case and the member."""
    from fabgen.cli import main

    spec = tmp_path / "n0015.toml"
    spec.write_text('name = "n0015"\n[airfoil]\nnaca = "0015"\n[wing]\nchord_mm = 250\n'
                    'half_span_cells = 10\n[lattice]\npitch_mm = 30\n', encoding="utf-8")
    rc = main(["verify", str(spec), "-o", str(tmp_path / "out"), "--no-pictures", "--modes", "1"])
    assert rc == 1
    err = capsys.readouterr().err
    assert "check failed: strut stress x 1.5 / allowable" in err
    assert "twist case, element" in err and "in compression" in err
    assert "check failed: buckling factor" in err
    data = json.loads((tmp_path / "out" / "verify.json").read_text())
    by = {q["name"]: q for q in data["requirements"]}
    strut = by["strut stress x 1.5 / allowable"]
    assert strut["always_checked"] and strut["passed"] is False and strut["value"] > 1
    assert data["flight_loads"]["allowables"]["factor_of_safety"] == 1.5
    assert data["model"]["as_built"]["connections"]["interlocked_crossing"] > 0


def test_a_strip_sags_as_a_tensioned_membrane():
    """The membrane law: small loads sag as a string (q s^2 / 8 T), large ones as a stretched
    membrane (w^3 = 3 q s^4 / 64 E t), and the root solves its own equation."""
    from fabgen.analysis.skin_strip import membrane_deflection_m

    s, T, et = 0.035, 400.0, 2.5e9 * 127e-6
    q = 1.0
    assert membrane_deflection_m(q, s, T, et) == pytest.approx(q * s**2 / (8 * T), rel=1e-6)
    q = 1e6
    assert membrane_deflection_m(q, s, 1e-6, et) == pytest.approx(
        (3 * q * s**4 / (64 * et)) ** (1 / 3), rel=1e-6)
    q = 2000.0
    w = membrane_deflection_m(q, s, T, et)
    assert 8 * w / s**2 * (T + et * 8 * w**2 / (3 * s**2)) == pytest.approx(q, rel=1e-9)
    assert membrane_deflection_m(-5.0, s, T, et) == 0.0


def test_the_strips_as_held_on_the_paper_wing(tmp_path):
    """dmw-2017: pressed onto the caps the film sags a tenth of a millimetre; the wrap's
    tension (400 N/m over the section's curvature) holds it down against the suction; the
    film strains a few tenths of a per cent, well under Kapton's 3 % yield; slack film lifts."""
    import dataclasses as dc

    from fabgen.analysis.aero import wing_aero
    from fabgen.analysis.skin_strip import strip_hold
    from fabgen.pipeline import wing_from_spec
    from fabgen.spec import load_spec

    wing = wing_from_spec(load_spec(short_template("dmw-2017", tmp_path, cells=22)))
    aero = wing_aero(wing)
    held = strip_hold(wing, aero)
    assert 0 < held.pressure_sag_mm < 0.2 and held.suction_lift_mm == 0.0
    assert 0.001 < held.film_strain < 0.01 and held.yield_strain == 0.03
    spec = wing.spec
    slack = dc.replace(wing, spec=dc.replace(spec, skin=dc.replace(spec.skin,
                                                                   pretension_n_per_m=5.0)))
    loose = strip_hold(slack, aero)
    assert loose.suction_lift_mm > 0.5 and loose.pin_pull_n > 0.1


def test_the_samples_outside_the_holes_are_the_hole_by_hole_tests():
    """fabgen.part_mass._outside_holes (a k-d tree's candidates, then each hole's own test)
    keeps exactly the points, in order, that testing every point against every hole keeps:
    grid points at exactly a radius from a centre included."""
    from fabgen.part_mass import _outside_holes

    rng = np.random.default_rng(1)
    for _ in range(10):
        pts = np.round(rng.uniform(0, 50, (5000, 2)) * 2) / 2
        holes = np.column_stack([np.round(rng.uniform(0, 50, (30, 2)) * 2) / 2,
                                 rng.choice([0.5, 1.0, 0.7071067811865476, 2.5], 30)])
        kept = pts
        for cx, cy, r in holes:
            kept = kept[np.hypot(kept[:, 0] - cx, kept[:, 1] - cy) > r]
        assert np.array_equal(_outside_holes(pts, holes), kept)
    assert len(_outside_holes(pts, np.zeros((0, 3)))) == len(pts)
