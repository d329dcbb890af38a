"""The BOM and the assembly order (fabgen.bom, fabgen.stages.bom) on a 3-cell cut of dmw-2017:
quantities held against parts.json, the nested sheets and wing.glb; hardware against the joint
records; the order against the joint graph; outputs byte for byte."""

import json
import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fabgen.bom import TIP_CAP, TUBE, bulge_ring_length_mm, check_order, renumbered
from fabgen.joints import JointKind
from fabgen.spec import parse_spec

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"


def small_spec(cells: int = 3):
    data = tomllib.loads((TEMPLATES / "dmw-2017.toml").read_text())
    data["wing"]["half_span_cells"] = cells
    data["name"] = "bom-small"
    return parse_spec(data, base_dir=TEMPLATES)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from fabgen.pipeline import generate

    out = tmp_path_factory.mktemp("bom") / "small"
    return generate(small_spec(), out, verify=False, pictures=True)


def _json(run, name):
    return json.loads((run.output_dir / name).read_text())


def test_bulge_ring_length_is_exact():
    square = np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0]], dtype=float)
    assert bulge_ring_length_mm(square) == pytest.approx(8.0)
    circle = np.array([[-1, 0, 1.0], [1, 0, 1.0]])  # two half circles of r = 1
    assert bulge_ring_length_mm(circle) == pytest.approx(2 * math.pi)


def test_part_quantities_equal_parts_json_sheets_and_glb(run):
    from fabgen.io.mesh import read_glb

    bom = _json(run, "bom.json")
    parts = _json(run, "parts.json")
    skin = _json(run, "skin.json")
    q_bom = {p["id"]: p["quantity"] for p in bom["parts"] if p["process"] == "waterjet"}
    q_parts = {t["id"]: len(t["instances"]) for t in parts["types"]}
    assert q_bom == q_parts == {t["id"]: t["quantity"] for t in parts["types"]}
    on_sheets: dict[str, int] = {}
    for s in parts["sheets"]:
        for pid, *_ in s["placements"]:
            on_sheets[pid] = on_sheets.get(pid, 0) + 1
    assert on_sheets == q_bom
    glb = read_glb(run.output_dir / "wing.glb")
    in_glb: dict[str, int] = {}
    for t in parts["types"]:
        in_glb[t["id"]] = sum(i["name"] in glb for i in t["instances"])
    assert in_glb == q_bom
    assert {TUBE, TIP_CAP} <= set(glb)
    strips = {p["id"]: p["quantity"] for p in bom["parts"] if p["process"] == "laser"}
    assert strips == {t["id"]: t["quantity"] for t in skin["types"]}
    assert sum(strips.values()) == len(skin["strips"])
    wj = [s for s in bom["sheets"] if s["stock"] == "waterjet"]
    assert [s["parts"] for s in wj] == [len(s["placements"]) for s in parts["sheets"]]
    assert bom["totals"]["parts"] == sum(q_bom.values())
    # mass: the lattice from the outlines, as the waterjet stage has it
    assert bom["totals"]["lattice_mass_g"] == pytest.approx(run.waterjet.outline_mass_g, abs=5e-5)  # bom.json: 4 decimals


def test_hardware_is_counted_from_the_joint_records(run):
    joints = run.checked.catalog.joints
    hw = {h["item"]: h for h in _json(run, "bom.json")["hardware"]}
    tied = {k: int(np.sum((joints.kind == i) & joints.tied))
            for i, k in enumerate(JointKind)}
    tie = joints.hardware[JointKind.FOOT_ON_SHEET]
    assert hw[tie]["quantity"] == (tied[JointKind.FOOT_ON_SHEET] + tied[JointKind.ZIP_TIE]
                                   + tied[JointKind.TIP_TAB])
    for item, q in joints.hardware_count().items():
        assert hw[item]["quantity"] == q
    pins = len(joints.of_kind(JointKind.SKIN_PIN))
    assert hw[joints.hardware[JointKind.SKIN_PIN]]["quantity"] == pins
    assert _json(run, "skin.json")["pin_holes"] == 2 * pins  # two legs, two holes per pin
    assert hw["shaft collar"]["quantity"] == 2 and "tip cap plate" not in hw
    # the tip cap is a cut part now, nested and filed with the rest
    (cap,) = [p for p in _json(run, "bom.json")["parts"] if p["kind"] == "tip_cap"]
    assert cap["quantity"] == 1 and cap["dxf"] == "parts/TC1_mm.dxf"
    assert (run.output_dir / cap["dxf"]).is_file()
    placed = run.checked.model
    bb = placed.solids[placed.names.index(TUBE)].bounding_box()
    assert hw["torque tube"]["length_mm"] == pytest.approx(bb[4] - bb[1], abs=1e-3)
    steps = run.bom.steps
    used: dict[str, int] = {}
    for s in steps:
        for item, q in s.hardware:
            used[item] = used.get(item, 0) + q
    assert used == {h: v["quantity"] for h, v in hw.items() if h != "torque tube"}


def test_the_modes_carry_the_bom_s_cable_ties_and_pins_at_their_joints(run):
    """The frame's lumped hardware is the BOM's ties and pins, each at its joint's node (the
    modes ignored 67 g of them on the paper's wing before)."""
    from fabgen.part_mass import hardware_node_mass_kg

    wing, joints = run.checked.wing, run.checked.catalog.joints
    hw = {h["item"]: h for h in _json(run, "bom.json")["hardware"]}
    items = (joints.hardware[JointKind.FOOT_ON_SHEET], joints.hardware[JointKind.SKIN_PIN])
    at_nodes = hardware_node_mass_kg(wing, joints)
    assert at_nodes.sum() * 1e3 == pytest.approx(sum(hw[i]["mass_total_g"] for i in items))
    # every tied joint's mass is on the node nearest it, none elsewhere
    tied = np.flatnonzero(joints.tied & np.isin(joints.kind, [
        list(JointKind).index(k) for k in (JointKind.FOOT_ON_SHEET, JointKind.ZIP_TIE,
                                          JointKind.SKIN_PIN)]))
    d = np.linalg.norm(wing.lattice.nodes[:, None, :] - joints.position_mm[tied][None], axis=2)
    assert set(np.flatnonzero(at_nodes)) == set(np.argmin(d, axis=0).tolist())
    from fabgen.analysis.frame import wing_frame

    bare = wing_frame(wing)
    loaded = wing_frame(wing, hardware_node_mass_kg=at_nodes)
    assert loaded.model.node_mass.sum() - bare.model.node_mass.sum() == pytest.approx(at_nodes.sum())
    assert loaded.hardware_mass_kg - bare.hardware_mass_kg == pytest.approx(at_nodes.sum())
    # the tip cap plate (the BOM's cut part, the solid's volume) and its collar sit on the
    # tube's tip node
    from fabgen.model3d import tip_cap_mass_g

    cap_g = tip_cap_mass_g(run.checked.model, wing.spec)
    (cap,) = [p for p in _json(run, "bom.json")["parts"] if p["kind"] == "tip_cap"]
    assert cap_g == pytest.approx(cap["mass_total_g"], rel=1e-3)  # the solid's arcs flattened
    tipped = wing_frame(wing, tip_mass_kg=cap_g * 1e-3)
    extra = tipped.model.node_mass - bare.model.node_mass
    assert np.flatnonzero(extra).tolist() == [int(tipped.tube_nodes[-1])]
    assert extra.sum() == pytest.approx(cap_g * 1e-3)


def test_every_instance_is_placed_in_exactly_one_step(run):
    from fabgen.io.mesh import read_glb

    steps = run.bom.steps
    placed = [p for s in steps for p in s.parts]
    assert len(placed) == len(set(placed))
    glb = set(read_glb(run.output_dir / "wing.glb")) - {"skin"}
    strips = {s["name"] for s in _json(run, "skin.json")["strips"]}
    assert set(placed) == glb | strips
    joints = run.checked.catalog.joints
    made = np.sort(np.concatenate([s.joints for s in steps]))
    assert np.array_equal(made, np.arange(len(joints)))  # each joint made once
    assert check_order(steps, joints, _skin(run), True) == ()
    assert [s["step"] for s in _json(run, "bom.json")["assembly"]] == list(range(1, len(steps) + 1))


def _skin(run):
    from fabgen.skin import build_skin

    return build_skin(run.checked.wing, run.checked.catalog.joints)


def test_reordering_dependent_steps_is_caught(run):
    joints = run.checked.catalog.joints
    skin = _skin(run)
    steps = list(run.bom.steps)
    title = {s.title: k for k, s in enumerate(steps)}

    def swapped(a, b):
        s = list(steps)
        s[a], s[b] = s[b], s[a]
        return check_order(renumbered(s), joints, skin, True)

    # the second rib before the first, which brings in the stringer halves it slots onto
    rib1, rib2 = title["Rib 1"], title["Rib 2"]
    problems = swapped(rib1, rib2)
    assert any("needs SU@" in p for p in problems)
    assert any("RU@1 before SU@" in p and "slide through" in p for p in problems)
    # the first rib and its stringers before the spar sheet they stand on
    assert any("before SP@" in p for p in swapped(title["Spar sheet"], rib1))
    # the tip cap before the tube its collar grips
    assert any("tip_cap before tube" in p
               for p in swapped(title["Torque tube"], title["Tip cap"]))
    # the upper skin layer before the lower strips it laps over
    assert any("laps over" in p for p in swapped(title["Skin, lower layer"],
                                                title["Skin, upper layer"]))
    # within one step: the rib pushed on before its stringers stand (a closed slot)
    first = steps[rib1]
    s = list(steps)
    s[rib1] = replace(first, parts=first.parts[-1:] + first.parts[:-1])
    problems = check_order(s, joints, skin, True)
    assert problems and all("slide through" in p for p in problems)
    # a part left out, and one placed twice
    s = list(steps)
    s[rib2] = replace(steps[rib2], parts=())
    assert any("RU@1 is placed in no step" in p for p in check_order(s, joints, skin, True))
    s[rib2] = replace(steps[rib2], parts=steps[rib2].parts + ("RU@0",))
    assert any("RU@0 is placed twice" in p for p in check_order(s, joints, skin, True))


def test_assembly_documents_and_pictures(run):
    out = run.output_dir
    md = (out / "assembly.md").read_text()
    page = (out / "assembly.html").read_text()
    steps = run.bom.steps
    for s in steps:
        assert f"Step {s.number}: {s.title}" in md and f"Step {s.number}: {s.title}" in page
        assert (out / f"assembly/step-{s.number:02d}.png").is_file()
        assert f"](assembly/step-{s.number:02d}.png)" in md
    assert page.count("data:image/png;base64,") == len(steps) + len(list(
        (out / "assembly").glob("joint-*.png")))  # the joint close-ups (tests/test_closeups.py)
    assert "src=\"http" not in page and "assembly/step-" not in page.split("<body>")[1]
    png = (out / "assembly/step-02.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and b"tEXt" not in png and b"tIME" not in png
    assert len(png) < 100_000
    csv = (out / "bom.csv").read_text().splitlines()
    assert csv[0].startswith("section,id,kind,process,material,thickness_mm,file,quantity")
    assert sum(line.startswith("part,") for line in csv) == len(run.bom.parts)
    t = run.bom.totals
    assert t["steps"] == len(steps) and t["assembly_time_s"] == pytest.approx(
        sum(s.time_s for s in steps))
    assert t["mass_g"] == pytest.approx(t["lattice_mass_g"] + t["tip_cap_mass_g"]
                                        + t["skin_mass_g"] + t["hardware_mass_g"])
    assert t["waterjet_cut_time_s"] > 0


def test_summary_gives_bom_totals_and_assembly_time(run):
    from fabgen.commands.generate import summary_rows

    rows = dict(summary_rows(run))
    assert "cut parts" in rows["BOM"] and "g" in rows["BOM mass"]
    assert "steps" in rows["assembly"] and "the paper: 8 h" in rows["assembly"]


def test_bom_outputs_are_reproducible(run, tmp_path):
    """Fresh geometry from the spec, the stage again: the same bytes (PNG pictures included)."""
    from fabgen.pipeline import check_wing
    from fabgen.stages.bom import write_bom
    from fabgen.stages.output import Stage
    from fabgen.stages.skin import write_skin

    checked = check_wing(small_spec(), verify=False)
    skin = write_skin(Stage(tmp_path / "skin"), checked.wing, checked.catalog.joints,
                      pictures=False)
    res = write_bom(Stage(tmp_path / "bom"), checked.wing, checked.catalog,
                    placed=checked.model, skin=skin.skin, waterjet_sheets=run.waterjet.sheets,
                    film_sheets=skin.sheets, pictures=True)
    assert len([f for f in res.files if "/joint-" not in f]) == 5 + len(run.bom.steps)
    for rel in res.files:
        assert (tmp_path / "bom" / rel).read_bytes() == (run.output_dir / rel).read_bytes(), rel


def _replay(run, steps):
    from fabgen.bom import _graph
    from fabgen.buildability import replay

    joints = run.checked.catalog.joints
    skin = _skin(run)
    return replay(renumbered(steps), run.checked.model, run.checked.wing, joints,
                  _graph(joints, skin, True).row_parts, skin)


def test_assembly_json_moves_every_part_and_the_replay_passes(run):
    rec = _json(run, "assembly.json")
    assert rec["buildable"] is True and rec["problems"] == [] and run.bom.problems == ()
    assert [s["number"] for s in rec["steps"]] == [s.number for s in run.bom.steps]
    for step, s in zip(rec["steps"], run.bom.steps):
        assert [m["part"] for m in step["moves"]] == list(s.parts)  # one move per part, in order
        assert step["fixture"] == "build stand" and step["wing_up"] == [0.0, 0.0, 1.0]
        assert [j["row"] for j in step["joints"]] == [int(r) for r in s.joints]
        for m in step["moves"]:
            d = m["direction"]
            assert (d is None) == m["part"].startswith("skin@")
            assert d is None or sorted(map(abs, d)) == [0.0, 0.0, 1.0]
            assert m["type"] == rec["instance_types"][m["part"]]
    types = {r["id"] for r in _json(run, "bom.json")["parts"]} | {"tube", "tip_cap"}
    assert {t for kit in rec["kits"].values() for t in kit} <= types
    assert set(rec["kits"]) == {f"Rib {j + 1}" for j in range(3)}
    # the tube goes in first, as the spine, and every rib is tied in its own step
    titles = [s.title for s in run.bom.steps]
    assert titles.index("Torque tube") < titles.index("Rib 1")
    joints = run.checked.catalog.joints
    ties = joints.of_kind(JointKind.ZIP_TIE)
    for s in run.bom.steps:
        if s.title.startswith("Rib "):
            rib = int(s.title.split()[1]) - 1
            mine = [r for r in ties if joints.instances[joints.parts[r, 0]].index == rib]
            assert set(mine) <= set(s.joints.tolist())
    md = (run.output_dir / "assembly.md").read_text()
    assert "Kits, rib by rib" in md and "never turned over" in md and "(RU1, down)" in md


def test_breaking_the_order_is_caught_on_the_solids(run):
    """Each way the issue found the old order could not be carried out is caught, by name."""
    steps = list(run.bom.steps)
    title = {s.title: k for k, s in enumerate(steps)}
    k = title["Rib 1"]
    mv = steps[k].moves
    rib = next(q for q, m in enumerate(mv) if m.part == "RU@0")
    # a part inserted through another: the upper rib half pushed up from below the sheet
    bad = list(mv)
    bad[rib] = replace(mv[rib], direction=(0.0, 0.0, 1.0))
    s = list(steps)
    s[k] = replace(steps[k], moves=tuple(bad))
    problems = _replay(run, s)
    assert any("RU@0 (RU1) moving along (0, 0, 1) passes through SP@" in p for p in problems)
    # a stringer half stood after the rib whose closed slot it would pass
    cell = next(q for q, m in enumerate(mv) if m.part.startswith("SU@"))
    order = list(mv)
    su = order.pop(cell)
    order.insert(rib, su)
    s = list(steps)
    s[k] = replace(steps[k], moves=tuple(order))
    assert any(f"{su.part} ({su.type_id}) moving along (0, 0, -1) passes through RU@0" in p
               for p in _replay(run, s))
    # the old order: on a board, the upper halves loose on the sheet, the wing turned over,
    # the lower halves and every tie, then the tube slid through the bearings (its ties that
    # face the board are still in sight through the sheet's tube gap: line of sight only)
    ribs = [x for x in steps if x.title.startswith("Rib ")]
    first = steps.index(ribs[0])
    down = (0.0, 0.0, -1.0)
    tube = [x for x in steps if x.title == "Torque tube"]
    old = [replace(x, fixture="board") for x in steps[:first] if x.title != "Torque tube"]
    old += [replace(x, moves=tuple(m for m in x.moves if m.direction[2] < 0),
                    joints=x.joints[:0], fixture="board") for x in ribs]
    old += [replace(x, moves=tuple(m for m in x.moves if m.direction[2] > 0), wing_up=down,
                    fixture="board") for x in ribs]
    old += [replace(x, wing_up=down, fixture="board") for x in tube + steps[first + len(ribs):]]
    problems = _replay(run, old)
    assert any("turns the wing over with" in p and "held by nothing but gravity" in p
               for p in problems)
    assert any("the tube slides through 6 bearing half(s) already in place" in p
               for p in problems)
    # the middle rib's ties left until the skin is on: its holes are out of sight
    skin_steps = [x for x in steps if x.title.startswith("Skin")]
    mid = steps[title["Rib 2"]]
    late = replace(mid, title="Tie rib 2", moves=(), joints=mid.joints)
    s = [replace(x, joints=x.joints[:0]) if x is mid else x for x in steps
         if not x.title.startswith("Skin")] + skin_steps + [late]
    assert any("Tie rib 2" in p and "cannot be reached" in p for p in _replay(run, s))


def test_the_tip_cap_goes_on_last_over_its_tabs_and_is_tied_there(run):
    """The cap's step slides TC1 along -y over the stringers' tabs and makes their ties (in sight
    from outboard); put on before the stringer halves, the halves' tabs pass through the
    plate, and the replay says so by name."""
    joints = run.checked.catalog.joints
    tabs = joints.of_kind(JointKind.TIP_TAB)
    assert len(tabs) > 0
    steps = list(run.bom.steps)
    cap = next(k for k, x in enumerate(steps) if TIP_CAP in x.parts)
    assert set(tabs.tolist()) <= set(steps[cap].joints.tolist())
    tie = joints.hardware[JointKind.TIP_TAB]
    assert dict(steps[cap].hardware)[tie] == len(tabs)
    # the cap first, straight after the tube, before any rib and its stringer halves
    tube = next(k for k, x in enumerate(steps) if x.title == "Torque tube")
    early = steps[:tube + 1] + [replace(steps[cap], joints=steps[cap].joints[:0])]
    early += [x for k, x in enumerate(steps) if k > tube and k != cap]
    early[-1] = replace(early[-1], joints=np.r_[early[-1].joints, steps[cap].joints])
    problems = _replay(run, early)
    first = joints.names[joints.parts[tabs[0], 0]]
    assert any(f"{first} (" in p and "passes through tip_cap" in p for p in problems), problems


def test_shop_sheet_counts_the_pierces_the_sheets_have(run):
    """shop.md: the sheets and layers named, the pierces split by where they are, and their sum
    the BOM's count over the waterjet sheets."""
    import re

    text = (run.output_dir / "shop.md").read_text()
    wj = [s for s in run.bom.sheets if s.stock == "waterjet"]
    for s in run.bom.sheets:
        assert f"`{s.dxf}`" in text
    for layer in ("ETCH", "CUT_INNER", "CUT_OUTER", "SCORE", "PINHOLES", "OUTLINE"):
        assert f"`{layer}`" in text
    m = re.search(r"Pierces: (\d+) on (\d+) parts: (\d+) for the outer contours .*?, (\d+) inside"
                  r" cut-outs with room .*?, (\d+) inside cut-outs narrower than that, and (\d+)"
                  r" inside round holes of ([\d., ]+) mm", text)
    total, parts, outer, roomy, narrow, round_ = (int(g) for g in m.groups()[:6])
    assert total == sum(s.pierces for s in wj) == outer + roomy + narrow + round_
    assert parts == outer == sum(s.parts for s in wj)
    tie_d = 2 * run.checked.catalog.joints.sizes.tie_r
    sizes = [float(v) for v in m.group(7).split(",")]
    assert any(d == pytest.approx(tie_d, abs=1e-3) for d in sizes)  # the tie holes
    hole = run.checked.wing.spec.torque_tube.collar_bolt_hole_mm
    assert any(d == pytest.approx(hole) for d in sizes)  # the tip cap's collar bolt holes
    assert "backing board" in text and "drilled after cutting" in text
    # the count against the fewest sheets any layout can use (one: by area), in parts.json too
    bound = json.loads((run.output_dir / "parts.json").read_text())["sheet_bound"]
    assert bound["sheets"] == len(wj) == 1 and bound["by_area"] == 1
    assert (f"No layout can use fewer sheets: {bound['why']}." in text
            and "of one sheet's usable area" in bound["why"])


def test_snap_fit_retention_is_counted_by_distinct_parts(run):
    import re

    from fabgen.joints import snap_fit_summary

    joints = run.checked.catalog.joints
    text = snap_fit_summary(joints, run.checked.wing.spec)
    m = re.search(r"they latch (\d+) of the (\d+) stringer parts; (\d+) stringer part", text)
    snap = joints.of_kind(JointKind.SNAP_FIT)
    assert int(m.group(1)) == len(set(joints.parts[snap, 1].tolist()))
    n_str = sum(i.kind.name.startswith("STRINGER") for i in joints.instances)
    assert int(m.group(2)) == n_str and 0 <= int(m.group(3)) <= n_str


def test_look_alike_types_are_flagged_at_geos_hausdorff_distance(run):
    """The look-alike pairs (same kind and size within 0.5 mm, outlines within 0.5 mm) with the
    distance GEOS's discrete Hausdorff gives, from the indexed vertex distances; a part moved
    0.3 mm within its frame is 0.3 mm off, one moved 0.7 mm is beyond the limit."""
    import shapely
    from shapely.geometry import Polygon, box

    from fabgen.bom import LOOK_ALIKE_MM, _vertex_distance, look_alikes

    catalog = run.checked.catalog
    alike = look_alikes(catalog)
    polys = {t.part_id: t.flat.cut_polygon(0.05) for t in catalog.types}
    assert alike  # dmw-2017's SU1 and SU2 differ by 0.34 mm in height
    for a, pairs in alike.items():
        for b, d in pairs:
            pa, pb = (shapely.affinity.translate(polys[k], *(-np.array(polys[k].bounds[:2])))
                      for k in (a, b))
            assert d == shapely.hausdorff_distance(pa, pb) <= LOOK_ALIKE_MM
    frame = box(0, 0, 40, 20)
    for shift, expect in ((0.3, 0.3), (0.7, 0.7)):
        a = Polygon(frame.exterior.coords, [box(10, 5, 20, 15).exterior.coords[::-1]])
        b = Polygon(frame.exterior.coords, [box(10 + shift, 5, 20 + shift, 15).exterior.coords[::-1]])
        d = max(_vertex_distance(a, b), _vertex_distance(b, a))
        assert d == pytest.approx(expect) and d == shapely.hausdorff_distance(a, b)
