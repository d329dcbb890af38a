"""The frame model follows the parts as cut (issue 11, item 4): a slot crossing that does not seat
is no rigid node. The fit check names the crossing's lattice node; ``wing_frame`` gives the
stringer's elements there a node of their own; ``check_wing`` passes the fit check's nodes on."""

import dataclasses

import numpy as np
import pytest
import shapely

from conftest import short_template
from fabgen.analysis import verify_wing
from fabgen.analysis.cases import bench_cases
from fabgen.analysis.frame import ElementKind, wing_frame
from fabgen.part_mass import joint_node_mass_kg
from fabgen.errors import ModelError
from fabgen.joints import JointKind
from fabgen.lattice.caps import surface_caps
from fabgen.lattice.cells import Family
from fabgen.model3d import crossing_nodes, fit_check
from fabgen.parts.catalog import _flat_part, build_catalog
from fabgen.parts.outline import Outline
from fabgen.pipeline import check_wing, wing_from_spec
from fabgen.spec import load_spec
from fabgen.stages.verify_report import format_table


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    spec = load_spec(short_template("dmw-2017", tmp_path_factory.mktemp("unseated"), cells=3))
    wing = wing_from_spec(spec)
    return spec, wing, build_catalog(wing)


def _deepened(catalog, r: int, by_mm: float = 0.5):
    """The catalog with the rib slot of crossing row ``r`` cut ``by_mm`` deeper (in its type's
    outline, so every instance of that type gets it: as tests/test_model3d.py does)."""
    j = catalog.joints
    w = j.sizes.slot_width

    def deepen(outline, u, off):
        return outline.difference(shapely.box(u - w / 2, j.seat_z_mm[r] - 0.1 - off[1],
                                              u + w / 2, j.seat_z_mm[r] + by_mm - off[1]))

    return _edited(catalog, r, 0, deepen)


def _edited(catalog, r: int, col: int, change):
    """The catalog with the type outline of crossing row ``r``'s part ``col`` (0 rib, 1
    stringer) replaced by ``change(outline, u, offset)``: u the crossing's place along the
    type's outline [mm], offset the instance's place relative to the type's (every instance of
    the type gets the change)."""
    j = catalog.joints
    inst = j.instances[j.parts[r, col]]
    n, off = next((n, t.offsets_mm[m]) for n, t in enumerate(catalog.types)
                  for m, other in enumerate(t.instances) if other is inst)
    t = catalog.types[n]
    u = inst.frame.to_part(j.position_mm[r:r + 1])[0, 0] - off[0]
    flat = _flat_part(t.part_id, Outline(polygon=change(t.flat.outline, u, off),
                                         round_holes=t.flat.round_holes),
                      t.flat.inside_radius_mm, t.flat.quantity)
    types = list(catalog.types)
    types[n] = dataclasses.replace(t, flat=flat)
    return dataclasses.replace(catalog, types=tuple(types))


def _lattice_node(wing, position_mm) -> int:
    d = np.linalg.norm(wing.lattice.nodes - np.asarray(position_mm), axis=1)
    assert d.min() < 1e-9
    return int(np.argmin(d))


def test_fit_report_names_the_unseated_crossings_node(short):
    _, wing, catalog = short
    j = catalog.joints
    rows = j.of_kind(JointKind.SLOT_CROSSING)
    clean = fit_check(wing, catalog)
    assert clean.ok and clean.unseated_nodes == () and clean.record()["unseated_nodes"] == []
    r = int(rows[j.sign[rows] > 0][1])
    fit = fit_check(wing, _deepened(catalog, r))
    loose = [f for f in fit.findings if f.what == "not seated"]
    assert loose and not fit.ok
    node = _lattice_node(wing, j.position_mm[r])
    # every "not seated" finding's crossing, and only those, by its lattice node
    assert node in fit.unseated_nodes
    assert fit.unseated_nodes == tuple(sorted({_lattice_node(wing, f.position_mm) for f in loose}))
    assert len(loose) == fit.crossings - fit.crossings_seated  # (two stringer cells: two rows)
    assert fit.record()["unseated_nodes"] == list(fit.unseated_nodes)
    # the crossing's node is a node both its rib and its stringer half have struts at
    lat = wing.lattice
    for inst in (j.instances[j.parts[r, 0]], j.instances[j.parts[r, 1]]):
        assert node in lat.struts[inst.struts]
    assert crossing_nodes(wing, j, np.array([r])).tolist() == [node]


def test_released_node_moves_the_stringer_and_keeps_the_mass(short):
    _, wing, catalog = short
    rows = catalog.joints.of_kind(JointKind.SLOT_CROSSING)
    node = int(crossing_nodes(wing, catalog.joints, rows)[len(rows) // 2])
    lumped = joint_node_mass_kg(wing, catalog, *surface_caps(wing.lattice))
    base = wing_frame(wing, joint_node_mass_kg=lumped)
    same = wing_frame(wing, joint_node_mass_kg=lumped, released_nodes=())
    rel = wing_frame(wing, joint_node_mass_kg=lumped, released_nodes=[node, node])
    # empty: exactly the frame without the option
    for name in ("nodes", "elements", "node_mass", "node_radius", "roll_rad", "area"):
        assert np.array_equal(getattr(base.model, name), getattr(same.model, name))
    assert same.released_nodes.size == 0 and np.array_equal(base.tube_nodes, same.tube_nodes)

    n = base.n_lattice_nodes
    copy = n  # the copy follows the lattice's nodes; the tube's follow it
    assert rel.model.n_nodes == base.model.n_nodes + 1
    assert rel.released_nodes.tolist() == [node] and rel.released_copies.tolist() == [copy]
    assert np.array_equal(rel.model.nodes[copy], base.model.nodes[node])
    assert np.array_equal(rel.model.nodes[rel.tube_nodes], base.model.nodes[base.tube_nodes])
    assert rel.model.node_radius[copy] == base.model.node_radius[node]
    # the total mass is the same; the lumped mass stays on the original node
    assert rel.model.node_mass.sum() == pytest.approx(base.model.node_mass.sum(), rel=1e-14)
    assert rel.model.node_mass[copy] == 0.0
    assert rel.model.node_mass[node] == base.model.node_mass[node]
    assert np.array_equal(rel.model.density, base.model.density)
    # the stringer's struts and caps at the node moved to the copy, nothing else did
    lat_el = np.isin(base.kind, (ElementKind.STRUT, ElementKind.SURFACE_CAP))
    fam = np.full(base.model.n_elements, -1)
    fam[lat_el] = np.concatenate([wing.lattice.strut_family, surface_caps(wing.lattice)[1]])
    old, new = base.model.elements, rel.model.elements
    at = old == node
    stringer = (fam == Family.STRINGER)[:, None]
    assert (at & stringer).sum() >= 2 and (at & ~stringer).sum() >= 2
    assert np.all(new[at & stringer] == copy)
    assert np.all(new[at & ~stringer] == node)
    tube_shift = np.isin(old, base.tube_nodes)
    assert np.array_equal(new[~at & ~tube_shift], old[~at & ~tube_shift])
    assert np.array_equal(new[tube_shift], old[tube_shift] + 1)
    assert np.all(fam[np.any(new == node, axis=1)] != Family.STRINGER)
    # a joint released is no stiffer
    _, b0 = bench_cases(base)
    _, b1 = bench_cases(rel)
    assert b1.spring_constant_nm_per_rad <= b0.spring_constant_nm_per_rad
    assert b1.flexural_modulus_pa <= b0.flexural_modulus_pa * (1 + 1e-9)
    assert b1.drive_stiffness_nm_per_rad <= b0.drive_stiffness_nm_per_rad


def test_a_node_that_is_no_crossing_is_refused(short):
    _, wing, _ = short
    lat = wing.lattice
    with pytest.raises(ModelError, match="not lattice nodes"):
        wing_frame(wing, released_nodes=[lat.n_nodes])
    # a node no stringer strut meets: releasing it would leave its copy loose
    no_stringer = np.setdiff1d(np.arange(lat.n_nodes),
                               lat.struts[lat.strut_family == Family.STRINGER].ravel())
    with pytest.raises(ModelError, match="not crossings"):
        wing_frame(wing, released_nodes=no_stringer[:1])


def test_releasing_every_crossing_lowers_torsion(short):
    _, wing, catalog = short
    rows = catalog.joints.of_kind(JointKind.SLOT_CROSSING)
    every = crossing_nodes(wing, catalog.joints, rows)
    _, rigid = bench_cases(wing_frame(wing))
    _, loose = bench_cases(wing_frame(wing, released_nodes=every))
    assert loose.spring_constant_nm_per_rad < 0.5 * rigid.spring_constant_nm_per_rad
    assert loose.flexural_modulus_pa < 0.5 * rigid.flexural_modulus_pa


def test_check_wing_reports_the_released_crossings(short, monkeypatch):
    spec, wing, catalog = short
    import fabgen.model3d as model3d

    rows = catalog.joints.of_kind(JointKind.SLOT_CROSSING)
    node = int(crossing_nodes(wing, catalog.joints, rows)[0])
    real = model3d.fit_check
    seen = {}

    def one_loose(w, c, placed=None):  # the real check, then one crossing said not seated
        seen["clean"] = real(w, c, placed)
        return dataclasses.replace(seen["clean"], unseated_nodes=(node,))

    monkeypatch.setattr(model3d, "fit_check", one_loose)
    checked = check_wing(spec, modes=1)
    assert seen["clean"].unseated_nodes == ()  # the template's crossings all seat
    res = checked.verify
    assert res.released_crossings == 1 and res.frame.released_nodes.tolist() == [node]
    assert res.to_json()["model"]["released_crossings"] == 1
    assert "crossings not seated (released in the frame)" in format_table(res)
    conn = res.frame.connections  # as built: the unseated crossing's connection shares nothing
    assert conn.count().get("unseated_crossing") == int(np.sum(conn.node == node)) >= 1
    from fabgen.as_built import as_built

    plain = verify_wing(wing, as_built=as_built(wing, catalog), modes=1)
    assert "released_crossings" not in plain.to_json()["model"]
    assert "not seated" not in format_table(plain)
    assert res.bench.spring_constant_nm_per_rad <= plain.bench.spring_constant_nm_per_rad


def test_a_slot_narrower_than_its_clearance_is_unseated_as_the_review_says(short):
    """Issue 24: the fit check measures each crossing's slot as the review measures the file:
    a stringer slot left 1.6 mm wide (wider than the 1.524 mm rib, so nothing clashes, but
    below sheet + clearance 1.904 mm) is no seated crossing, and its node is listed."""
    _, wing, catalog = short
    j = catalog.joints
    rows = j.of_kind(JointKind.SLOT_CROSSING)
    r = int(rows[j.sign[rows] > 0][1])
    w = j.sizes.slot_width
    # just above the root's relief (the stringer's root the seat's cut gap below the rib's)
    lo = j.seat_z_mm[r] - j.sizes.seat_gap + j.sizes.relief_h + 0.05
    hi = j.surface_z_mm[r] + 5.0

    def narrow(outline, u, off):  # both walls 0.152 mm in: 1.6 mm left of the stringer's slot
        return outline.union(shapely.union_all([
            shapely.box(u + w / 2 - 0.152, lo - off[1], u + w / 2 + 0.01, hi - off[1]),
            shapely.box(u - w / 2 - 0.01, lo - off[1], u - w / 2 + 0.152, hi - off[1])]))

    fit = fit_check(wing, _edited(catalog, r, 1, narrow))
    narrow = [f for f in fit.findings if f.what == "slot too narrow"]
    assert narrow and not fit.clashes and not fit.ok
    assert all(1.55 < f.value < 1.65 for f in narrow)
    assert _lattice_node(wing, j.position_mm[r]) in fit.unseated_nodes
    assert fit.crossings_seated == fit.crossings - len(narrow)
