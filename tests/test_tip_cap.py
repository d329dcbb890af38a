"""The tip cap plate as a cut part (fabgen.parts.tip_cap), read back from the written DXF."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from fabgen.errors import SpecError
from fabgen.io.dxf_read import assemble_parts, read_dxf
from fabgen.parts.tip_cap import tip_cap_part
from fabgen.tip_tabs import collar_bolt_circle_mm, plate_layout
from fabgen.pipeline import wing_from_spec
from fabgen.spec import parse_spec

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"


def test_the_tip_cap_is_cut_with_its_bore_and_collar_holes(generated):
    result = generated("dmw-2017")
    wing, root = result.checked.wing, result.output_dir
    tt = wing.spec.torque_tube
    dxf = read_dxf(root / "parts" / "TC1_mm.dxf")
    (poly,) = assemble_parts(dxf)
    circles = sorted((c.circle for c in dxf.contours if c.circle is not None), key=lambda c: c[0])
    assert len(circles) == 2
    (x0, z0, r0), (x1, z1, r1) = circles
    xt, zt = wing.grid.tube_axis_x_mm, wing.grid.z_mid_mm
    assert r0 == r1 == pytest.approx(tt.collar_bolt_hole_mm / 2, abs=1e-3)
    assert (x0 + x1) / 2 == pytest.approx(xt, abs=1e-3) and z0 == z1 == pytest.approx(zt, abs=1e-3)
    assert x1 - x0 == pytest.approx(collar_bolt_circle_mm(wing), abs=1e-3)
    # the bore: the tube's diameter and its bearing clearance
    bore = [r for r in poly.interiors if abs(np.mean(np.asarray(r.coords)[:, 0]) - xt) < 0.5
            and np.ptp(np.asarray(r.coords)[:, 0]) > 5]
    (ring,) = bore
    d = np.ptp(np.asarray(ring.coords)[:, 0])
    assert d == pytest.approx(tt.outer_diameter_mm + 2 * tt.clearance_mm, abs=0.01)
    # inside the section, and the 3-D wing's plate is the same part
    section = wing.airfoil.inset(wing.spec.skin.thickness_mm).polygon()
    assert section.buffer(0.01).contains(poly)
    cap = result.checked.model.solids[result.checked.model.names.index("tip_cap")]
    area = tip_cap_part(wing, result.checked.catalog.joints).area_mm2
    assert cap.volume() == pytest.approx(area * wing.spec.structure.sheet_thickness_mm, rel=1e-3)


def test_collar_holes_that_do_not_fit_are_refused_naming_the_field():
    data = tomllib.loads((TEMPLATES / "dmw-2017.toml").read_text())
    data["torque_tube"]["collar_bolt_circle_mm"] = 15.0  # holes in the tube's bore
    wing = wing_from_spec(parse_spec(data, base_dir=TEMPLATES))
    with pytest.raises(SpecError, match=r"torque_tube\.collar_bolt_circle_mm = 15"):
        plate_layout(wing)


def test_the_cap_is_cut_with_a_slot_for_each_pair_of_stringer_tabs(generated):
    """Read back: TC1 has one rectangular slot per tip tab record (the sheet thickness + the slot
    clearance across, the two tabs and the sheet between them along z, centred on the stringer's
    plane and the sheet's centre plane); in 3-D each stringer half's tab runs through it and its
    tie hole clears the plate's outer face by the plate's thickness and cut tolerances."""
    from fabgen.joints import JointKind
    from fabgen.tip_tabs import TipTabs

    result = generated("dmw-2017")
    wing, root = result.checked.wing, result.output_dir
    joints = result.checked.catalog.joints
    rows = joints.of_kind(JointKind.TIP_TAB)
    assert len(rows) == 4  # the four stringers whose halves end on the sheet (not the tube's)
    tabs = TipTabs.from_sizes(joints.sizes)
    (poly,) = assemble_parts(read_dxf(root / "parts" / "TC1_mm.dxf"))
    slots = []
    for ring in poly.interiors:
        x0, z0, x1, z1 = ring.bounds
        if z1 - z0 > 3 * (x1 - x0):
            slots.append(((x0 + x1) / 2, (z0 + z1) / 2, x1 - x0, z1 - z0))
    assert len(slots) == len(rows)
    for (x, z, w, h), r in zip(sorted(slots), rows):
        assert x == pytest.approx(joints.position_mm[r, 0], abs=1e-3)
        assert z == pytest.approx(joints.position_mm[r, 2], abs=1e-3)
        assert w == pytest.approx(tabs.slot_width, abs=2e-3)
        assert h == pytest.approx(2 * tabs.slot_half, abs=2e-3)
    placed = result.checked.model
    cap = placed.solids[placed.names.index("tip_cap")].bounding_box()
    for r in rows:
        for k in joints.parts[r, :2]:
            bb = placed.solids[placed.names.index(joints.names[k])].bounding_box()
            assert bb[4] == pytest.approx(cap[1] + tabs.length, abs=1e-3)  # through the plate
            hole_in = joints.position_mm[r, 1] - tabs.hole_r
            # (the solids' bounds to 1e-4 mm: the shared run's solids are meshes read back)
            assert hole_in - cap[4] == pytest.approx(joints.sizes.tab_play, abs=1e-4)
    assert result.checked.fit.ok


def test_the_drive_torque_reaches_the_lattice_through_the_tabs_alone(generated):
    """As built, the cap joins the tube's end to the spar sheet's node under each tab pair,
    held in translation and free to turn (nothing joins it to the tip rib any more): in the drive
    case the tabs' forces on the cap balance the tube's torque about its axis."""
    from fabgen import load_paths as lp
    from fabgen.analysis.cases import DRIVE_TORQUE_NM
    from fabgen.joints import JointKind

    result = generated("dmw-2017")
    verify, joints = result.checked.verify, result.checked.catalog.joints
    frame = verify.frame
    conn = frame.connections
    tab = np.flatnonzero(conn.path == lp.path_index(lp.TIP_TAB))
    assert len(tab) == len(joints.of_kind(JointKind.TIP_TAB))
    assert (conn.law[tab, :3] == lp.Law.RIGID).all() and (conn.law[tab, 3:] == lp.Law.FREE).all()
    assert set(frame.part_names[j] for j in conn.joined[tab]) == {"tip_cap"}
    drive = next(c for c in verify.bench.cases if c.name == "drive")
    f = drive.contacts.forces[tab]  # on the cap, at each tab pair's node
    xyz = frame.model.nodes[conn.node[tab]]
    grid = result.checked.wing.grid
    x0, z0 = grid.tube_axis_x_mm * 1e-3, grid.tube_axis_z_mm * 1e-3
    torque = np.sum((xyz[:, 2] - z0) * f[:, 0] - (xyz[:, 0] - x0) * f[:, 2])  # about +y
    # all but what the bearings' spokes carry (pinned by a bending stiffness of
    # PIN_SPOKE_FACTOR x a strut's: 0.5 % of it on dmw-2017, against the tabs' way)
    assert abs(torque) == pytest.approx(DRIVE_TORQUE_NM, rel=1e-2)
    assert np.abs(f[:, 2]).min() > 0.05 * np.abs(f[:, 2]).max()  # every tab pair takes its share
    # each pair's tie holds the plate on where it is pulled outboard (checked with the feet's)
    from fabgen.analysis.flight import tie_forces_n

    band = tie_forces_n(frame, drive.contacts)[tab]
    np.testing.assert_allclose(band, np.maximum(-f[:, 1], 0.0))
    assert (band > 0).any() and (band == 0).any()
