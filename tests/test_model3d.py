"""The 3-D wing and its fit check (fabgen.model3d): a clean wing fits; a narrowed slot clashes at
its crossing, a deepened slot does not seat, parts moved apart do not touch; the GLB reads back."""

import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest
import shapely

from fabgen.joints import JointKind
from fabgen.model3d import fit_check, manifold_clash_volumes, place_wing
from fabgen.parts.catalog import _flat_part, build_catalog
from fabgen.parts.outline import Outline
from fabgen.pipeline import wing_from_spec
from fabgen.spec import parse_spec

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"


def small_spec(cells: int = 3):
    data = tomllib.loads((TEMPLATES / "dmw-2017.toml").read_text())
    data["wing"]["half_span_cells"] = cells
    return parse_spec(data, base_dir=TEMPLATES)


@pytest.fixture(scope="module")
def small():
    wing = wing_from_spec(small_spec())
    catalog = build_catalog(wing)
    return wing, catalog, place_wing(wing, catalog)


def _type_of(catalog, k):
    """(type index, offset) of joint-set instance k."""
    inst = catalog.joints.instances[k]
    for n, t in enumerate(catalog.types):
        for m, other in enumerate(t.instances):
            if other is inst:
                return n, t.offsets_mm[m]
    raise AssertionError(k)


def _with_outline(catalog, n, poly):
    t = catalog.types[n]
    flat = _flat_part(t.part_id, Outline(polygon=poly, round_holes=t.flat.round_holes),
                      t.flat.inside_radius_mm, t.flat.quantity)
    types = list(catalog.types)
    types[n] = dataclasses.replace(t, flat=flat)
    return dataclasses.replace(catalog, types=tuple(types))


def _upper_row(catalog, kind=JointKind.SLOT_CROSSING, nth=1):
    """The nth joint row of ``kind`` on the upper side."""
    rows = catalog.joints.of_kind(kind)
    return int(rows[catalog.joints.sign[rows] > 0][nth])


def test_clean_wing_fits(small):
    wing, catalog, placed = small
    fit = fit_check(wing, catalog, placed)
    assert fit.ok, [f.message() for f in fit.findings]
    assert fit.crossings == fit.crossings_seated == len(
        catalog.joints.of_kind(JointKind.SLOT_CROSSING)) > 0
    assert fit.components == 1 and fit.pairs_tested > 0
    # NACA 0012: each lower half is its upper half turned over, cut from the same type
    assert {t.kind.name for t in catalog.types} == {"RIB_UPPER", "STRINGER_UPPER", "SPAR_SHEET"}
    assert sum(int(t.flipped.sum()) for t in catalog.types) == sum(
        1 for n in catalog.joints.names if n[:2] in ("RL", "SL"))
    # the solids' volume is the outline area x thickness (arcs flattened to 0.01 mm)
    assert fit.solid_volume_mm3 == pytest.approx(fit.outline_volume_mm3, rel=3e-3)


def test_narrowed_slot_is_a_clash_at_its_crossing(small):
    wing, catalog, _ = small
    j = catalog.joints
    r = _upper_row(catalog)
    k = j.parts[r, 1]  # the stringer half
    n, off = _type_of(catalog, k)
    u = j.instances[k].frame.to_part(j.position_mm[r:r + 1])[0, 0] - off[0]
    w = j.sizes.slot_width
    tooth = shapely.box(u + w / 2 - 0.4, j.seat_z_mm[r] + j.sizes.relief_h + 0.1 - off[1],
                        u + w / 2 + 0.01, j.surface_z_mm[r] - 0.3 - off[1])
    narrowed = _with_outline(catalog, n, catalog.types[n].flat.outline.union(tooth))
    fit = fit_check(wing, narrowed)
    clashes = fit.clashes
    assert clashes, "a slot narrower than the sheet must clash"
    names = {j.names[j.parts[r, 0]], j.names[k]}
    hit = [c for c in clashes if set(c.parts) == names]
    assert hit and np.allclose(hit[0].position_mm, j.position_mm[r], atol=1e-6)
    # manifold3d's boolean agrees with the prism formula on that pair
    placed = place_wing(wing, narrowed)
    a, b = (placed.names.index(p) for p in hit[0].parts)
    assert manifold_clash_volumes(placed, np.array([[a, b]]))[0] == pytest.approx(
        hit[0].value, rel=0.1)


def test_deepened_slot_is_not_seated(small):
    wing, catalog, _ = small
    j = catalog.joints
    r = _upper_row(catalog)
    k = j.parts[r, 0]  # the rib half
    n, off = _type_of(catalog, k)
    u = j.instances[k].frame.to_part(j.position_mm[r:r + 1])[0, 0] - off[0]
    w = j.sizes.slot_width
    deeper = shapely.box(u - w / 2, j.seat_z_mm[r] - 0.1 - off[1], u + w / 2,
                         j.seat_z_mm[r] + 0.5 - off[1])
    changed = _with_outline(catalog, n, catalog.types[n].flat.outline.difference(deeper))
    fit = fit_check(wing, changed)
    loose = [f for f in fit.findings if f.what == "not seated"]
    # 0.5 mm deeper than the seat's cut gap; the new root's fillets hold the mating plate's
    # edges a little higher
    g = j.sizes.seat_gap
    assert any(np.allclose(f.position_mm, j.position_mm[r]) and 0.3 + g < f.value <= 0.5 + g
               + 1e-6 for f in loose), [f.message() for f in loose]
    assert fit.crossings_seated == fit.crossings - len(loose) and not fit.ok
    assert not fit.clashes


def test_parts_moved_apart_do_not_touch(small):
    wing, catalog, placed = small
    moved = placed.moved("SP@0", (0.0, 0.0, -0.5))  # the front sheet drops 0.5 mm
    fit = fit_check(wing, catalog, moved)
    apart = [f for f in fit.findings if f.what == "not touching"]
    upper = {n for n in catalog.joints.names if n[:2] in ("RU", "SU")}
    # every upper half standing on that sheet is named, with the true gap (<= the drop)
    assert apart and all("SP@0" in f.parts and set(f.parts) - {"SP@0"} <= upper for f in apart)
    assert all(wing.spec.joints.fit_gap_mm < f.value <= 0.5 + 1e-6 for f in apart)
    assert any(f.value == pytest.approx(0.5, abs=1e-3) for f in apart)
    # and the lower halves it now cuts into are clashes
    assert any("SP@0" in c.parts and c.parts[0][:2] in ("RL", "SL") for c in fit.clashes)
    assert not fit.ok


def test_glb_has_one_named_mesh_per_instance(small, tmp_path):
    import trimesh

    from fabgen.stages.model3d import write_model3d
    from fabgen.stages.output import Stage

    wing, catalog, placed = small
    fit = fit_check(wing, catalog, placed)
    write_model3d(Stage(tmp_path), placed, fit, joints=catalog.joints)
    import json

    record = json.loads((tmp_path / "joints.json").read_text())
    assert len(record["joints"]) == len(catalog.joints)
    assert record["counts"] == catalog.joints.count()
    scene = trimesh.load(tmp_path / "wing.glb", force="scene")
    names = sorted(scene.graph.nodes_geometry)
    assert names == sorted(catalog.joints.names + ("tube", "tip_cap"))
    assert len(scene.geometry) == len(names)
    # glTF's convention: metres, +Y up; the wing's x stays x, its span runs along -Z
    lo, hi = scene.bounds
    span_m = max(s.bounding_box()[4] for s in placed.solids) * 1e-3  # the tip tabs' ends
    assert hi[1] - lo[1] < 0.1 and -lo[2] == pytest.approx(span_m, rel=1e-4)
    # every instance mesh sits where its solid is, with the same volume
    for name in catalog.joints.names[:5]:
        transform, geom = scene.graph[name]
        mesh = scene.geometry[geom].copy()
        mesh.apply_transform(transform)
        solid = placed.solids[placed.names.index(name)]
        assert mesh.is_watertight
        assert mesh.volume * 1e9 == pytest.approx(solid.volume(), rel=1e-5)  # m^3, float32
        x0, y0, z0, x1, y1, z1 = solid.bounding_box()
        wing_box = np.array([[x0, z0, -y1], [x1, z1, -y0]]) * 1e-3  # (x, z, -y) in m
        assert np.allclose(mesh.bounds, wing_box, atol=1e-7)
    # one root node records the wing's own axes and the way back to them
    import struct

    blob = (tmp_path / "wing.glb").read_bytes()
    tree = json.loads(blob[20:20 + struct.unpack("<I", blob[12:16])[0]])
    root = tree["nodes"][tree["scenes"][0]["nodes"][0]]
    assert root["name"] == "wing" and len(root["children"]) == len(names)
    assert root["extras"]["units"] == "m" and root["extras"]["up"] == "+Y"
    back = np.array(root["extras"]["wing_mm_from_gltf_m"])
    assert np.allclose(back[:3, :3] @ [0.0, 0.0, -1.0], [0.0, 1000.0, 0.0])  # -Z is span
    stl = trimesh.load(tmp_path / "wing.stl")
    assert stl.volume == pytest.approx(sum(s.volume() for s in placed.solids), rel=1e-6)


def test_clean_wing_has_every_snap_fit_engaged(small):
    wing, catalog, placed = small
    fit = fit_check(wing, catalog, placed)
    j = catalog.joints
    rows = j.of_kind(JointKind.SNAP_FIT)
    cells = int((j.parts[rows, 1:3] >= 0).sum())
    assert fit.snap_fits == fit.snap_fits_engaged == cells > 0
    assert "snap-fit latches engaged" in fit.summary()


def test_filed_off_barb_is_not_engaged(small):
    wing, catalog, _ = small
    j = catalog.joints
    r = _upper_row(catalog, JointKind.SNAP_FIT, 0)
    k = j.parts[r, 0]  # the rib half
    n, off = _type_of(catalog, k)
    u = j.instances[k].frame.to_part(j.position_mm[r:r + 1])[0, 0] - off[0]
    t = wing.spec.structure.sheet_thickness_mm
    latch = j.pad_z_mm[r] - off[1]
    # the +x J's barb alone: the -x one still reaches under the tongue, but one barb is not
    # the snap-fit (the other holds only where the stringer sits its way)
    file = shapely.box(u, latch - 3.0, u + j.sizes.slot_width / 2, latch + 0.05)
    changed = _with_outline(catalog, n, catalog.types[n].flat.outline.difference(file))
    fit = fit_check(wing, changed)
    loose = [f for f in fit.findings if f.what == "snap-fit not engaged"]
    # every instance of that rib type loses the barb: its cells are named at its node
    assert any(f.parts[0] == j.names[k] and np.allclose(f.position_mm, j.position_mm[r])
               for f in loose), [f.message() for f in loose]
    assert fit.snap_fits_engaged == fit.snap_fits - len(loose) and not fit.ok


def test_a_sloped_latch_face_is_a_cam_not_a_latch(small):
    """The barbs still reach under the tongue and their highest points still meet it, but their
    faces slope away (roofs across the stringer's thickness): a pull would cam the arms open.
    The fit check measures the flat face and finds it too short."""
    from shapely.geometry import Polygon

    wing, catalog, placed = small
    clean = fit_check(wing, catalog, placed)
    assert clean.latch_face_min_mm == pytest.approx(2 * joints_barb(catalog), abs=0.05)  # two
    j = catalog.joints
    r = _upper_row(catalog, JointKind.SNAP_FIT, 0)
    k = j.parts[r, 0]
    n, off = _type_of(catalog, k)
    u = j.instances[k].frame.to_part(j.position_mm[r:r + 1])[0, 0] - off[0]
    t = wing.spec.structure.sheet_thickness_mm
    latch = j.pad_z_mm[r] - off[1]
    outline = catalog.types[n].flat.outline
    # a barb each side of the stringer's plane, reaching from its edge across the plane: both
    # faces sloped, from the tip 0.3 mm down up to the plane's edge at the latch (cams)
    cams = []
    for side in (1.0, -1.0):
        assert outline.contains(shapely.Point(u + side * (t / 2 - 0.05), latch - 0.05))
        edge, tip = u + side * t / 2, u + side * (t / 2 - joints_barb(catalog))
        cams.append(Polygon([(tip - side * 0.2, latch - 0.35), (tip, latch - 0.3), (edge, latch),
                             (edge, latch + 0.01), (tip - side * 0.2, latch + 0.01)]))
    changed = _with_outline(catalog, n, outline.difference(shapely.union_all(cams)))
    fit = fit_check(wing, changed)
    loose = [f for f in fit.findings if f.what == "snap-fit not engaged"]
    assert any(f.parts[0] == j.names[k] for f in loose), [f.message() for f in loose]
    assert fit.latch_face_min_mm < 0.5 * joints_barb(catalog) and not fit.ok
    assert fit.record()["latch_face_min_mm"] == round(fit.latch_face_min_mm, 3)


def joints_barb(catalog) -> float:
    return catalog.joints.sizes.snap_barb


def test_short_tongue_leaves_the_barb_loose(small):
    wing, catalog, _ = small
    j = catalog.joints
    r = _upper_row(catalog, JointKind.SNAP_FIT, 0)
    k = j.parts[r, 1]  # a stringer cell it retains
    n, off = _type_of(catalog, k)
    u = j.instances[k].frame.to_part(j.position_mm[r:r + 1])[0, 0] - off[0]
    end = j.pad_z_mm[r] + j.sizes.snap_gap - off[1]
    cut = 0.25  # off the tongue (the J's tongue is short: it ends a web under the pad)
    shorter = shapely.box(u - 5.0, end - 1.0, u + 5.0, end + cut)
    changed = _with_outline(catalog, n, catalog.types[n].flat.outline.difference(shorter))
    fit = fit_check(wing, changed)
    loose = [f for f in fit.findings if f.what == "snap-fit not engaged"
             and j.names[k] in f.parts]
    assert loose and all(cut < f.value < cut + j.sizes.snap_gap + 0.01 for f in loose), \
        [f.message() for f in loose]


def test_a_lifted_rib_is_held_by_its_barbs(small):
    """The retention itself: lifting a seated rib half by more than the latch gap drives its
    barbs into the stringer tongues (a clash at the snap-fit), where a rib without snap-fits
    would lift free."""
    wing, catalog, placed = small
    j = catalog.joints
    r = _upper_row(catalog, JointKind.SNAP_FIT, 0)
    rib = j.names[j.parts[r, 0]]
    lift = j.sizes.snap_gap + 0.3
    fit = fit_check(wing, catalog, placed.moved(rib, (0.0, 0.0, lift)))
    cells = {j.names[c] for c in j.parts[r, 1:3] if c >= 0}
    hit = [c for c in fit.clashes if rib in c.parts and set(c.parts) - {rib} <= cells]
    assert hit, [c.message() for c in fit.clashes]


def test_snap_fit_picture_shows_both_parts_and_is_deterministic(small, tmp_path):
    from PIL import Image

    from fabgen.stages.joint_pictures import RIB_FILL, STRINGER_FILL, snap_fit_picture

    wing, catalog, placed = small
    t = wing.spec.structure.sheet_thickness_mm
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert snap_fit_picture(a, placed, catalog.joints, t)
    assert snap_fit_picture(b, placed, catalog.joints, t)
    assert a.read_bytes() == b.read_bytes()
    pixels = np.asarray(Image.open(a).convert("RGB")).reshape(-1, 3)
    for fill in (RIB_FILL, STRINGER_FILL):  # both parts are drawn, each over many pixels
        rgb = np.array([int(fill[i:i + 2], 16) for i in (1, 3, 5)])
        assert (np.abs(pixels - rgb).sum(axis=1) < 6).sum() > 2000
    none = dataclasses.replace(catalog.joints, kind=np.where(
        catalog.joints.kind == list(JointKind).index(JointKind.SNAP_FIT), 0,
        catalog.joints.kind).astype(np.int8))
    assert not snap_fit_picture(tmp_path / "c.png", placed, none, t)
