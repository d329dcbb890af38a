"""Wings more than one cell thick get flat parts (lattice.layers = 1, 2, 3): the rib and stringer
planes cut into courses at every layer's mid-plane (the surface halves on the top and bottom
sheets, interior X courses between two sheets), one level of sheet per layer, and every course
joined, fitted and assembled as a one-layer wing's halves are. Checked on the cut parts in 3-D
and on the files read back."""

import re

import numpy as np
import pytest

from fabgen.bom import assembly_steps, check_order
from fabgen.joints import JointKind
from fabgen.lattice.cells import GRID, Family
from fabgen.model3d import fit_check
from fabgen.parts.catalog import build_catalog
from fabgen.parts.planes import Kind, decompose
from fabgen.pipeline import wing_from_spec
from fabgen.spec import load_spec

#: (layers, section, chord [mm], tube): a dmw-2017 wing made thicker for each layer count (the
#: tube needs an odd count: it lies in the middle layer's sheet)
WINGS = {1: ("0012", 304.8, True), 2: ("0018", 406.4, False), 3: ("0018", 711.2, True)}


def _spec_text(layers: int, cells: int = 3, stringer_cells: bool = False) -> str:
    from conftest import TEMPLATES

    naca, chord, tube = WINGS[layers]
    text = (TEMPLATES / "dmw-2017.toml").read_text()
    text = text[:text.index("[design]")] if "[design]" in text else text
    for pattern, value in ((r'naca = "\d+"', f'naca = "{naca}"'),
                           (r"chord_mm = [\d.]+", f"chord_mm = {chord}"),
                           (r"half_span_cells = \d+", f"half_span_cells = {cells}"),
                           (r'cell = "cuboct"', f'cell = "cuboct"\nlayers = {layers}'),
                           (r"enabled = true", f"enabled = {'true' if tube else 'false'}")):
        text, n = re.subn(r"(?m)^" + pattern, value, text, count=1)
        assert n == 1, pattern
    if not tube:  # no tube: nothing twists the wing
        text = re.sub(r"(?m)^(servo_torque_nm|mechanical_advantage|target_twist_deg"
                      r"|min_actuator_margin)\s*=.*$", "", text)
    text += f"\n[joints]\nstringer_cells = {'true' if stringer_cells else 'false'}\n"
    return text


def _wing(folder, layers: int, **kw):
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"wing-{layers}.toml"
    path.write_text(_spec_text(layers, **kw))
    return wing_from_spec(load_spec(path))


@pytest.fixture(scope="module", params=[1, 2, 3])
def built(request, tmp_path_factory):
    wing = _wing(tmp_path_factory.mktemp(f"layers{request.param}"), request.param)
    catalog = build_catalog(wing)
    return wing, catalog, fit_check(wing, catalog)


def test_every_plane_is_cut_into_one_course_per_layer_boundary(built):
    wing, catalog, _ = built
    n = wing.grid.n_layers
    assert wing.grid.n_layers == wing.spec.lattice.layers
    inst = catalog.joints.instances
    z_sheet = wing.grid.layer_mid_planes_mm()
    lat = wing.lattice
    for family in (Family.RIB, Family.STRINGER):
        mine = [i for i in inst if i.kind.family == family]
        planes = {i.index for i in mine}
        for p in planes:
            courses = sorted(i.course for i in mine if i.index == p)
            assert courses == list(range(n + 1)), (family, p, courses)
        for i in mine:
            kind_ok = (i.kind.is_upper if i.course == n else i.kind.is_lower if i.course == 0
                       else i.kind.is_inner)
            assert kind_ok, (i.kind, i.course)
            if i.kind.is_inner:  # between the sheets of layers c - 1 and c
                z = lat.nodes[lat.struts[i.struts]][:, :, 2]
                assert z.min() >= z_sheet[i.course - 1] - 1e-9
                assert z.max() <= z_sheet[i.course] + 1e-9
    sheets = [i for i in inst if i.kind == Kind.SPAR_SHEET]
    assert sorted({i.course for i in sheets}) == list(range(n))
    for i in sheets:  # each level's pieces lie in its layer's mid-plane
        assert np.allclose(lat.nodes[lat.struts[i.struts]][:, :, 2], z_sheet[i.course])
    # every mid-plane strut is cut by exactly one part
    cut = np.concatenate([i.struts for i in inst])
    assert len(cut) == len(np.unique(cut)) == int(np.sum(lat.strut_family != Family.NONE))
    # names say the course where a plane has more than two
    names = catalog.joints.names
    assert len(set(names)) == len(names)
    if n > 1:
        assert any(re.fullmatch(r"RI1@\d+", m) for m in names)
        assert any(re.fullmatch(rf"SP{n - 1}@\d+", m) for m in names)


def test_every_course_is_joined_at_its_nodes(built):
    wing, catalog, _ = built
    joints = catalog.joints
    n = wing.grid.n_layers
    inst = joints.instances
    g = wing.lattice.node_grid
    cross = joints.of_kind(JointKind.SLOT_CROSSING)
    # a crossing at every node a rib course and a stringer course share: the surfaces and,
    # inside, the node planes between layers
    from scipy.spatial import cKDTree

    _, node = cKDTree(wing.lattice.nodes).query(joints.position_mm[cross])
    w = g[node, 2]
    assert set(np.unique(w).tolist()) == {GRID * c for c in range(n + 1)}
    for r, wn in zip(cross, w):
        rib, stringer = (inst[i] for i in joints.parts[r, :2])
        assert rib.kind.family == Family.RIB and stringer.kind.family == Family.STRINGER
        assert rib.course == stringer.course == wn // GRID
    # feet on every sheet level, the course above and the course below
    feet = joints.of_kind(JointKind.FOOT_ON_SHEET)
    levels = {inst[joints.parts[r, 1]].course for r in feet}
    assert levels == set(range(n))
    for r in feet:
        up, sheet, lo = joints.parts[r]
        for i, c in ((up, inst[sheet].course + 1), (lo, inst[sheet].course)):
            assert i < 0 or inst[i].course == c
    bearing = joints.of_kind(JointKind.BEARING)
    if wing.spec.torque_tube.enabled:
        assert len(bearing) == wing.grid.n_span
        k = wing.grid.tube_layer
        assert {(inst[a].course, inst[b].course) for a, b in joints.parts[bearing, :2]} \
            == {(k + 1, k)}
        assert np.allclose(joints.position_mm[bearing, 2], wing.grid.tube_axis_z_mm)
    else:
        assert len(bearing) == 0


def test_the_parts_fit_seat_and_hold_together(built):
    _, _, fit = built
    assert fit.ok, fit.summary()
    assert len(fit.clashes) == 0
    assert fit.crossings_seated == fit.crossings > 0
    assert fit.components == 1


def test_the_assembly_goes_layer_by_layer_and_can_be_carried_out(built):
    wing, catalog, _ = built
    joints = catalog.joints
    steps = assembly_steps(joints, wing.spec, None, wing.spec.torque_tube.enabled)
    assert check_order(steps, joints, None, wing.spec.torque_tube.enabled) == ()
    order = {p: n for n, s in enumerate(steps) for p in s.parts}
    inst = joints.instances
    n = wing.grid.n_layers
    course_step = {}
    for i, name in zip(inst, joints.names):
        course_step.setdefault((i.kind.family, i.course), []).append(order[name])
    for c in range(1, n):  # each interior course after the sheet it stands on, before the next
        sheet_below = max(course_step[(Family.SPAR, c - 1)])
        assert min(course_step[(Family.RIB, c)]) > sheet_below
        assert max(course_step[(Family.RIB, c)]) < min(course_step[(Family.SPAR, c)])


def test_the_assembly_replays_on_the_3d_parts(built):
    """Every part moves in from clear air past the parts in place, every placed part is held,
    every tie hole is in sight, the tube slides along the cradles under it (3 layers: the
    stringer over the tube goes on after the ribs, whose slots open upwards there)."""
    from fabgen.bom import _graph
    from fabgen.buildability import replay
    from fabgen.model3d import place_wing

    wing, catalog, _ = built
    joints = catalog.joints
    tube = wing.spec.torque_tube.enabled
    steps = assembly_steps(joints, wing.spec, None, tube)
    placed = place_wing(wing, catalog)
    assert replay(steps, placed, wing, joints, _graph(joints, None, tube).row_parts) == ()
    if wing.grid.n_layers == 3:
        over = [s for s in steps if s.title.endswith("over the tube")]
        assert len(over) == 1 and all(p.startswith("SI2@") for p in over[0].parts)


def test_interior_stringer_cells_are_cut_between_rib_planes(tmp_path):
    wing = _wing(tmp_path, 2, stringer_cells=True)
    catalog = build_catalog(wing)
    inner = [i for i in catalog.joints.instances if i.kind == Kind.STRINGER_INNER]
    assert inner and all(i.piece >= 0 for i in inner)
    assert fit_check(wing, catalog).ok


def test_an_even_layer_count_with_the_tube_is_refused_naming_the_field(tmp_path):
    from fabgen.errors import SpecError

    text = _spec_text(2).replace("enabled = false", "enabled = true")
    path = tmp_path / "even.toml"
    path.write_text(text)
    with pytest.raises(SpecError, match=r"lattice\.layers = 2"):
        load_spec(path)
