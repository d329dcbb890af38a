"""The Kapton skin (fabgen.skin, fabgen.stages.skin, fabgen.io.laser_dxf), on a 3-cell cut of
dmw-2017: strips read back from the written laser DXFs and wrapped back onto the wing."""

import json
import math
import tomllib
from pathlib import Path

import ezdxf
import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Polygon

from fabgen.analysis.frame import skin_mass_kg
from fabgen.errors import SpecError
from fabgen.joints import JointKind
from fabgen.joints import build_joints
from fabgen.parts.planes import decompose
from fabgen.pipeline import wing_from_spec
from fabgen.skin import LOWER, build_skin, check_skin, cut_skin_mass_kg, skin_node, wrap
from fabgen.spec import parse_spec
from fabgen.stages.output import Stage
from fabgen.stages.skin import write_skin

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"


def small_spec(cells: int = 3, **skin):
    """dmw-2017 cut to ``cells`` ribs, twisted at dmw-2017's twist rate (its 10 deg over 22
    cells: the twist its first ``cells`` cells see)."""
    data = tomllib.loads((TEMPLATES / "dmw-2017.toml").read_text())
    data["wing"]["half_span_cells"] = cells
    data["requirements"]["target_twist_deg"] = 10.0 * cells / 22
    data["skin"].update(skin)
    return parse_spec(data, base_dir=TEMPLATES)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    wing = wing_from_spec(small_spec())
    joints = build_joints(wing, decompose(wing))
    root = tmp_path_factory.mktemp("skin")
    result = write_skin(Stage(root), wing, joints, pictures=True)
    return wing, joints, result, root


def _entities(path):
    doc = ezdxf.readfile(path)
    return doc, list(doc.modelspace())


def test_strip_types_and_layers(made):
    wing, joints, result, _ = made
    skin = result.skin
    assert [s.rib for s in skin.strips] == [0, 1, 2]
    by = skin.by_id()
    layers = [by[s.type_id].layer for s in skin.strips]
    assert layers == [0, 1, 0]  # alternating, the root's strip below
    # root and tip strips end flush with the wing; interior ones are pitch + overlap (+ twist)
    p, o = wing.grid.pitch_mm, wing.spec.skin.overlap_mm
    lo = [s.y_rib_mm + (by[s.type_id].v_min_mm if not s.mirrored else -by[s.type_id].v_max_mm)
          for s in skin.strips]
    hi = [s.y_rib_mm + (by[s.type_id].v_max_mm if not s.mirrored else -by[s.type_id].v_min_mm)
          for s in skin.strips]
    assert lo[0] == pytest.approx(0.0, abs=1e-9) and hi[-1] == pytest.approx(3 * p, abs=1e-9)
    assert by[skin.strips[1].type_id].width_mm == pytest.approx(p + o + skin.allowance_mm)
    assert skin.allowance_mm >= 0
    # root and tip strips are mirror images: one type, cut twice
    assert skin.strips[0].type_id == skin.strips[2].type_id
    assert by[skin.strips[0].type_id].quantity == 2


def _layer_arc_mm(wing, layer):
    """Arc length of a layer's mid-surface, TE to TE, from shapely (independent of fabgen)."""
    t = wing.spec.skin.thickness_mm
    poly = wing.airfoil.polygon().buffer(-t / 2 if layer == LOWER else t / 2,
                                         join_style="mitre", mitre_limit=1e3)
    x_te = wing.airfoil.x_max
    clipped = poly.intersection(shapely.box(-10, -100, x_te, 100))
    cut = clipped.exterior.intersection(LineString([(x_te, -100), (x_te, 100)]))
    return clipped.exterior.length - cut.length


def test_strip_length_is_the_layer_arc_plus_the_hook_end(made):
    wing, joints, result, root = made
    skin = result.skin
    sz = joints.sizes
    web = wing.spec.skin.min_web_mm
    t_rib = wing.spec.structure.sheet_thickness_mm
    det = joints.position_mm[joints.of_kind(JointKind.SKIN_DETENT)]
    x_d = det[det[:, 2] < 0][0, 0]
    for i, st in enumerate(skin.types):
        doc, ents = _entities(root / f"skin/strip-{i + 1:02d}_mm.dxf")
        outline = [e for e in ents if e.dxf.layer == "OUTLINE"]
        assert len(outline) == 1
        ring = np.array(outline[0].get_points("xyb"))
        # x extent of the cut outline, the tongue's round tip included (bulge apex)
        from fabgen.stacks import detent_clearance_mm

        d_clear = detent_clearance_mm(wing.spec)  # the detent hole's clearance round the nub
        tip = t_rib / 2 + d_clear + web  # the tongue's round tip
        length = ring[:, 0].max() - ring[:, 0].min() + tip
        arc = _layer_arc_mm(wing, st.layer)
        # the hook end: from the TE back to the lower detent, half the nub, the tip's web
        t = wing.spec.skin.thickness_mm
        lower = wing.airfoil.polygon().buffer(-t / 2 if st.layer == LOWER else t / 2,
                                              join_style="mitre", mitre_limit=1e3)
        tail = lower.exterior.intersection(shapely.box(x_d, -100, wing.airfoil.x_max, -1e-9))
        hook = tail.length + sz.detent_w / 2 + d_clear + tip
        assert length == pytest.approx(arc + hook, abs=0.1)
        assert st.body_mm == pytest.approx(arc, abs=0.1)


def test_pin_holes_two_per_site_and_on_their_sites(made):
    wing, joints, result, root = made
    skin = result.skin
    pins = joints.of_kind(JointKind.SKIN_PIN)
    assert skin.n_pin_holes == 2 * len(pins)
    t = wing.spec.skin.thickness_mm
    by = skin.by_id()
    for i, st in enumerate(skin.types):
        _, ents = _entities(root / f"skin/strip-{i + 1:02d}_mm.dxf")
        circles = np.array([[e.dxf.center.x, e.dxf.center.y, e.dxf.radius] for e in ents
                            if e.dxftype() == "CIRCLE"])
        assert len(circles) == 2 * len(st.pin_u_mm)
        assert np.allclose(circles[:, 2], wing.spec.skin.pin_diameter_mm / 2)
        # wrap the read-back hole pairs onto the wing: the pair's centre sits on its rib's pin
        # site, one film stack (the layer's mid-surface) off the frame
        order = np.lexsort((circles[:, 1], circles[:, 0]))
        pairs = circles[order].reshape(-1, 2, 3)
        centre = pairs[:, :, :2].mean(axis=1)
        assert np.allclose(np.diff(pairs[:, :, 1], axis=1), skin.leg_spacing_mm, atol=1e-3)
        offset = t / 2 if st.layer == LOWER else 1.5 * t
        for strip in (s for s in skin.strips if s.type_id == st.type_id):
            xyz = wrap(skin, strip, centre[:, 0], centre[:, 1])
            rib = [k for k in pins if joints.instances[joints.parts[k, 0]].index == strip.rib]
            sites = joints.position_mm[rib]
            d = np.linalg.norm(sites[:, None, :] - xyz[None, :, :], axis=2)
            near = d.min(axis=1)
            assert len(sites) == len(xyz)
            assert np.all(np.abs(near - offset) < 0.1)
            assert len(set(d.argmin(axis=1))) == len(sites)  # one pair per site
    for twist in (0.0, wing.spec.requirements.target_twist_deg):
        c = check_skin(skin, joints, wing, twist)
        assert c.pin_sites == c.pin_pairs == len(pins)
        assert c.pin_error_max_mm < 0.1
        assert c.leg_clearance_min_mm > -0.01  # the legs grip the rib's faces (0 clearance)


def test_overlap_and_step_at_zero_and_target_twist(made):
    wing, joints, result, _ = made
    o = wing.spec.skin.overlap_mm
    t = wing.spec.skin.thickness_mm
    zero, target = result.checks
    assert target.twist_deg == wing.spec.requirements.target_twist_deg
    for c in (zero, target):
        assert c.overlap_min_mm >= o - 1e-9
        assert c.step_max_mm < 0.25
    assert zero.step_max_mm == pytest.approx(t, abs=0.005)
    # untwisted the overlap is the allowance too; twisted the surface takes some of it
    assert zero.overlap_min_mm == pytest.approx(o + result.skin.allowance_mm, abs=1e-6)
    assert target.overlap_min_mm < zero.overlap_min_mm


def test_slide_is_zero_on_the_rib_and_small_at_the_holes(made):
    wing, joints, result, _ = made
    skin = result.skin
    strip = skin.strips[1]
    u = np.linspace(1.0, 600.0, 50)
    # at the target twist a point on the rib's line lands on its untwisted place turned rigidly
    a = wrap(skin, strip, u, np.zeros_like(u), wing.spec.requirements.target_twist_deg)
    b = wrap(skin, strip, u, np.zeros_like(u), 0.0)
    th = math.radians(wing.spec.requirements.target_twist_deg) * strip.y_rib_mm \
        / wing.grid.span_mm
    ax, az = skin.axis_xz_mm
    rx, rz = b[:, 0] - ax, b[:, 2] - az
    turned = np.column_stack([ax + np.cos(th) * rx - np.sin(th) * rz, b[:, 1],
                              az + np.sin(th) * rx + np.cos(th) * rz])
    assert np.allclose(a, turned, atol=1e-9)
    assert skin.pin_slide_max_mm < wing.spec.skin.laser_kerf_mm / 2
    assert not skin.slotted
    assert skin.edge_slide_max_mm > skin.pin_slide_max_mm


def test_pin_spacing_too_close_to_an_edge_is_a_spec_error():
    wing = wing_from_spec(small_spec(pin_leg_spacing_mm=40.0))
    joints = build_joints(wing, decompose(wing))
    with pytest.raises(SpecError, match=r"skin\.pin_leg_spacing_mm = 40.*edge"):
        build_skin(wing, joints)
    wing = wing_from_spec(small_spec(pin_leg_spacing_mm=1.6))
    with pytest.raises(SpecError, match=r"skin\.pin_leg_spacing_mm = 1\.6.*straddle"):
        build_skin(wing, joints)
    wing = wing_from_spec(small_spec(min_web_mm=2.0))
    with pytest.raises(SpecError, match=r"skin\.pin_leg_spacing_mm.*between them"):
        build_skin(wing, joints)


def test_laser_dxf_layers_colours_and_order_in_ezdxf_and_gdal(made):
    from pyogrio.raw import read

    _, _, result, root = made
    files = [root / f for f in result.files]
    assert {f.name for f in files} >= {"strip-01_mm.dxf", "sheet-01_mm.dxf", "coupon_mm.dxf"}
    for path in files:
        doc, ents = _entities(path)
        assert doc.dxfversion == "AC1015" and doc.header["$INSUNITS"] == 4
        names = [layer.dxf.name for layer in doc.layers if layer.dxf.name not in ("0", "Defpoints")]
        order = ["SCORE", "PINHOLES", "OUTLINE"]
        # the strips carry their id, scored first; the coupon has none
        assert names == (order[1:] if path.name == "coupon_mm.dxf" else order)
        assert doc.layers.get("PINHOLES").color == 5 and doc.layers.get("OUTLINE").color == 1
        layers = [e.dxf.layer for e in ents]
        assert layers == sorted(layers, key=order.index)  # marks, then holes, then outlines
        colour = {"SCORE": 3, "PINHOLES": 5, "OUTLINE": 1}
        assert all(e.dxf.color == colour[e.dxf.layer] for e in ents)
        assert all(e.closed == (e.dxf.layer != "SCORE") for e in ents
                   if e.dxftype() == "LWPOLYLINE")
        assert doc.audit().has_errors is False
        # GDAL's DXF driver reads the same entities in the same order
        _, _, wkb, (gdal_layers, styles) = read(path, sql="SELECT Layer, OGR_STYLE FROM"
                                                " entities", sql_dialect="OGRSQL")
        assert list(gdal_layers) == layers
        assert set(zip(gdal_layers, styles)) - {("SCORE", "PEN(c:#00ff00)")} == {
            ("PINHOLES", "PEN(c:#0000ff)"), ("OUTLINE", "PEN(c:#ff0000)")}
        geoms = shapely.from_wkb(wkb)
        outline = [g for g, lay in zip(geoms, gdal_layers) if lay == "OUTLINE"]
        ring = outline[0]
        assert ring.coords[0] == pytest.approx(ring.coords[-1], abs=1e-9)
    # the strip's film area read by GDAL matches the strip type's (arcs tessellated)
    st = result.skin.types[0]
    _, _, wkb, (gdal_layers,) = read(root / "skin/strip-01_mm.dxf", columns=["Layer"])
    geoms = shapely.from_wkb(wkb)
    shell = Polygon([g for g, lay in zip(geoms, gdal_layers) if lay == "OUTLINE"][0].coords)
    holes = sum(Polygon(g.coords).area for g, lay in zip(geoms, gdal_layers)
                if lay == "PINHOLES")
    assert shell.area - holes == pytest.approx(st.area_mm2, rel=2e-3)


def test_files_are_deterministic(made, tmp_path):
    wing, joints, result, root = made
    again = write_skin(Stage(tmp_path), wing, joints, pictures=False)
    for f in again.files + ("skin.json",):
        assert (tmp_path / f).read_bytes() == (root / f).read_bytes(), f


def test_previews_and_record(made):
    import json

    _, _, result, root = made
    pngs = sorted((root / "preview/skin").glob("*.png"))
    assert [p.name for p in pngs] == ["sheet-01.png", "strip-01.png", "strip-02.png"]
    assert all(p.stat().st_size > 5000 for p in pngs)
    from PIL import Image

    for p in pngs:  # the film yellow, its outline red, on white
        rgb = np.asarray(Image.open(p).convert("RGB"), dtype=np.int64)
        film = (np.abs(rgb - [0xF3, 0xD2, 0x7A]).max(axis=2) < 8).mean()
        red = ((rgb[..., 0] > 180) & (rgb[..., 1] < 90) & (rgb[..., 2] < 90)).sum()
        assert film > 0.05 and red > 200 and (rgb.min(axis=2) > 250).mean() > 0.2, p.name
    rec = json.loads((root / "skin.json").read_text())
    assert rec["pins"] * 2 == rec["pin_holes"] == result.skin.n_pin_holes
    assert len(rec["strips"]) == 3 and len(rec["sheets"]) == len(result.sheets) == 1
    assert rec["mass_g"] == pytest.approx(result.skin.mass_kg * 1e3, abs=1e-4)


def test_skin_mass_feeds_the_lumped_mass(made):
    wing, _, result, _ = made
    from fabgen.as_built import as_built
    from fabgen.parts.catalog import parts_catalog

    built = as_built(wing, parts_catalog(wing)[0])  # the as-built value carries the cut strips
    assert skin_mass_kg(wing, built) == pytest.approx(cut_skin_mass_kg(wing), rel=1e-12)
    assert skin_mass_kg(wing) > skin_mass_kg(wing, built)  # no parts: the film, seams and all
    # the cut strips, holes and all: within the holes' share of the film
    assert cut_skin_mass_kg(wing) == pytest.approx(result.skin.mass_kg, rel=1e-3)
    given = wing_from_spec(parse_spec({**tomllib.loads((TEMPLATES / "dmw-2017.toml")
                                                       .read_text()),
                                       "lumped_mass": {"skin_g": 42.0}}, base_dir=TEMPLATES))
    assert skin_mass_kg(given) == pytest.approx(0.042)


def test_skin_node_mesh(made):
    wing, _, result, _ = made
    (node,) = skin_node(result.skin)
    assert node.name == "skin" and node.faces.max() < len(node.vertices)
    lo, hi = node.vertices.min(axis=0), node.vertices.max(axis=0)
    assert lo[1] == pytest.approx(0.0, abs=1e-6)
    assert hi[1] == pytest.approx(wing.grid.span_mm, abs=1e-6)
    assert hi[0] == pytest.approx(wing.airfoil.x_max, abs=0.01)


def test_holes_are_slotted_where_the_twist_slides_them(tmp_path):
    """A steep twist (60 deg over 3 cells) slides the leg holes by more than half the kerf:
    they become slots along the strip, d + 2 x slide long; the rule checks still hold."""
    data = tomllib.loads((TEMPLATES / "dmw-2017.toml").read_text())
    data["wing"]["half_span_cells"] = 3
    data["requirements"]["target_twist_deg"] = 60.0
    wing = wing_from_spec(parse_spec(data, base_dir=TEMPLATES))
    joints = build_joints(wing, decompose(wing))
    skin = build_skin(wing, joints)
    assert skin.slotted
    st = skin.types[0]
    slots = [h for h in st.holes if np.any(h[:, 2] != 0)]
    assert slots and len(st.circles) + 2 * 0 < 2 * len(st.pin_u_mm)
    d = wing.spec.skin.pin_diameter_mm
    lengths = [h[:, 0].max() - h[:, 0].min() + d for h in slots]
    assert all(d + wing.spec.skin.laser_kerf_mm - 1e-9 <= L <= d + 2 * skin.pin_slide_max_mm
               + 1e-9 for L in lengths)
    from fabgen.io.laser_dxf import write_laser_dxf
    from fabgen.stages.skin import strip_drawing

    write_laser_dxf(tmp_path / "s.dxf", strip_drawing(st))
    _, ents = _entities(tmp_path / "s.dxf")
    assert sum(e.dxftype() == "LWPOLYLINE" and e.dxf.layer == "PINHOLES" for e in ents) \
        == len(st.holes)


def test_a_strip_longer_than_the_film_sheet_is_spliced_at_a_pin_site(tmp_path, made):
    """dmw-2017's strips (about 640 mm) on a 400 mm film sheet: each strip is cut in pieces that
    fit, read back from their DXFs; they lap over a lower-surface pin site, one pin through
    both pieces' hole pairs, and wrapped back the pieces cover the section end to end."""
    whole_wing, _, whole, _ = made
    sheet = 400.0
    wing = wing_from_spec(small_spec(sheet_length_mm=sheet))
    joints = build_joints(wing, decompose(wing))
    result = write_skin(Stage(tmp_path), wing, joints, pictures=False)
    skin = result.skin
    lap = wing.spec.skin.splice_lap_mm
    pins = joints.of_kind(JointKind.SKIN_PIN)
    assert skin.spliced and skin.n_pins == len(pins) == whole.skin.n_pins
    by = skin.by_id()
    for i, st in enumerate(skin.types):
        _, ents = _entities(tmp_path / f"skin/strip-{i + 1:02d}_mm.dxf")
        ring = np.array([e for e in ents if e.dxf.layer == "OUTLINE"][0].get_points("xyb"))
        length = ring[:, 0].max() - ring[:, 0].min()
        assert length <= sheet - 10.0 + 1e-6
        assert st.pieces >= 2
    for rib in range(3):
        pieces = [s for s in skin.strips if s.rib == rib]
        assert [p.piece for p in pieces] == list(range(len(pieces))) and len(pieces) >= 2
        types = [by[p.type_id] for p in pieces]
        assert types[0].u_start_mm == 0.0 and types[-1].tongue_mm > 0
        assert all(t.tongue_mm == 0 for t in types[:-1])
        c = skin.curves[types[0].layer]
        for a, b in zip(types[:-1], types[1:]):
            # the lap: lap_mm long, centred on a pin site both pieces hold, on the lower surface
            assert a.u_start_mm + a.body_mm - b.u_start_mm == pytest.approx(lap)
            splice = b.u_start_mm + lap / 2
            assert np.min(np.abs(a.pin_u_mm + a.u_start_mm - splice)) < 1e-6
            assert np.min(np.abs(b.pin_u_mm + b.u_start_mm - splice)) < 1e-6
            assert splice < c.s_le
        assert types[-1].u_start_mm + types[-1].body_mm == pytest.approx(c.length_mm)
        assert {p.name for p in pieces} == {f"skin@{rib:02d}.{k + 1}" for k in range(len(pieces))}
    for twist in (0.0, wing.spec.requirements.target_twist_deg):
        c = check_skin(skin, joints, wing, twist)
        assert c.pin_sites == len(pins) and c.pin_pairs == len(pins) + sum(
            p.piece > 0 for p in skin.strips)
        assert c.pin_error_max_mm < 0.1
    assert result.checks[0].overlap_min_mm == pytest.approx(whole.checks[0].overlap_min_mm)
    # the film: the whole strips' plus the laps (and the splice pins' extra holes)
    n_laps = sum(p.piece > 0 for p in skin.strips)
    hole = math.pi * (wing.spec.skin.pin_diameter_mm / 2) ** 2
    lap_area = sum(lap * by[p.type_id].width_mm - 2 * hole for p in skin.strips if p.piece > 0)
    assert skin.area_mm2 == pytest.approx(whole.skin.area_mm2 + lap_area, rel=1e-6)
    assert n_laps == 3 * (len(skin.strips) // 3 - 1)
    rec = json.loads((tmp_path / "skin.json").read_text())
    assert rec["pins"] == len(pins) and rec["splice"]["spliced"] is True


def test_a_sheet_too_short_for_any_splice_is_a_spec_error(tmp_path):
    wing = wing_from_spec(small_spec(sheet_length_mm=60.0))
    joints = build_joints(wing, decompose(wing))
    with pytest.raises(SpecError, match=r"skin\.sheet_length_mm = 60: rib 0's strip is 6\d\d\.\d mm"
                                        r".*use sheet_length_mm >= \d+"):
        write_skin(Stage(tmp_path), wing, joints, pictures=False)
    wing = wing_from_spec(small_spec(sheet_length_mm=400.0, splice_lap_mm=2.0))
    with pytest.raises(SpecError, match=r"skin\.splice_lap_mm = 2: .* must be >= 2\.7"):
        build_skin(wing, joints)


def test_every_strip_carries_its_id_scored_inside_the_film(made):
    """Read back: each strip type's id in single strokes on SCORE, inside the film as cut with
    the mark's margin, and once per strip on the film sheets."""
    from fabgen.parts.stroke_font import GLYPHS
    from fabgen.parts.marks import MARK_MARGIN_MM

    _, _, result, root = made
    for i, st in enumerate(result.skin.types):
        _, ents = _entities(root / f"skin/strip-{i + 1:02d}_mm.dxf")
        strokes = [np.array(e.get_points("xy")) for e in ents if e.dxf.layer == "SCORE"]
        assert len(strokes) == sum(len(GLYPHS[c]) for c in st.type_id)
        pts = np.vstack(strokes)
        film = st.polygon()
        assert shapely.contains_xy(film, pts[:, 0], pts[:, 1]).all()
        assert shapely.distance(shapely.points(pts), film.boundary).min() >= MARK_MARGIN_MM - 1e-3
    by = result.skin.by_id()
    for s in result.sheets:
        _, ents = _entities(root / f"skin/sheet-{s.sheet_index + 1:02d}_mm.dxf")
        n = sum(e.dxf.layer == "SCORE" for e in ents)
        assert n == sum(sum(len(GLYPHS[c]) for c in by[p.part_id].type_id) for p in s.placements)


def test_the_coupon_holds_the_leg_pairs_and_the_detent_hole_as_drawn(made):
    _, _, result, root = made
    _, ents = _entities(root / "skin/coupon_mm.dxf")
    rects = [np.array(e.get_points("xyb")) for e in ents
             if e.dxftype() == "LWPOLYLINE" and e.dxf.layer == "PINHOLES"]
    sizes = sorted(tuple(np.round(np.ptp(r[:, :2], axis=0), 3)) for r in rects)
    det = next(h for st in result.skin.types for h in st.holes if not np.any(h[:, 2]))
    assert tuple(np.round(np.ptp(det[:, :2], axis=0), 3)) in sizes  # the strips' detent hole
    assert (10.0, 10.0) in sizes
    circles = [e for e in ents if e.dxftype() == "CIRCLE"]
    assert len(circles) == 9  # a leg pair and a single hole of each of 3 diameters
