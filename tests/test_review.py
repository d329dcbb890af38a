"""fabgen review: broken DXFs written with plain ezdxf are caught by the right rule at the right
place; unreadable files are one-line input errors; the default template's own files are clean.
The review page (index.html, its 3-D view in headless Chromium): tests/test_review_page.py."""

from __future__ import annotations

import math
import time
from pathlib import Path

import ezdxf
import numpy as np
import pytest

from fabgen.cli import main
from fabgen.review import ReviewRules, Severity, review_paths

RULES = ReviewRules.from_spec_dict({}, source="defaults")  # fabgen's default machine section


def new_doc(units=ezdxf.units.MM, version="R2000"):
    doc = ezdxf.new(version, units=units)
    for name, colour in (("CUT_INNER", 1), ("CUT_OUTER", 7), ("LABEL", 3), ("SHEET", 5)):
        doc.layers.add(name, color=colour)
    return doc


def _xyb(pts):
    return [(p[0], p[1], p[2] if len(p) > 2 else 0.0) for p in pts]


def outer(msp, pts, closed=True, **kw):
    return msp.add_lwpolyline(_xyb(pts), format="xyb", close=closed,
                              dxfattribs={"layer": "CUT_OUTER", "color": 7, **kw})


def inner(msp, pts, **kw):
    return msp.add_lwpolyline(_xyb(pts), format="xyb", close=True,
                              dxfattribs={"layer": "CUT_INNER", "color": 1, **kw})


def hole(msp, cx, cy, r):
    return msp.add_circle((cx, cy), r, dxfattribs={"layer": "CUT_INNER", "color": 1})


def rounded_rect(x0, y0, x1, y1, r=2.0):
    """A counter-clockwise rectangle with convex corner arcs of radius r (bulge tan(22.5°))."""
    b = math.tan(math.pi / 8)
    return [(x0 + r, y0, 0), (x1 - r, y0, b), (x1, y0 + r, 0), (x1, y1 - r, b),
            (x1 - r, y1, 0), (x0 + r, y1, b), (x0, y1 - r, 0), (x0, y0 + r, b)]


def reverse_ring(pts):
    """The same closed bulge ring run the other way (each bulge moves with its segment)."""
    rev = pts[::-1]
    bulges = [p[2] for p in pts][::-1]
    return [(x, y, -bulges[(i + 1) % len(rev)]) for i, (x, y, _) in enumerate(rev)]


def write(doc, tmp_path, name="part_mm.dxf") -> Path:
    path = tmp_path / name
    doc.saveas(path)
    return path


def findings(path, rule=None, rules=RULES):
    review = review_paths([path], rules)
    return [f for f in review.findings if rule is None or f.rule == rule], review


def near(f, x, y, tol=0.6):
    return f.x_mm is not None and math.hypot(f.x_mm - x, f.y_mm - y) <= tol


def test_a_clean_plain_ezdxf_part_passes(tmp_path):
    doc = new_doc()
    msp = doc.modelspace()
    hole(msp, 20, 3.5, 2.0)
    inner(msp, reverse_ring(rounded_rect(40, 10, 60, 30, 1.0)))  # any direction is fine
    outer(msp, rounded_rect(0, 0, 80, 40))
    msp.add_text("P1", dxfattribs={"layer": "LABEL", "height": 3}).set_placement((70, 20))
    found, review = findings(write(doc, tmp_path))
    assert [f for f in found if f.severity is not Severity.INFO] == []
    (part,) = review.files[0].parts
    assert part.part == "P1"
    assert part.area_mm2 == pytest.approx(80 * 40 - (4 - math.pi) * 4 - math.pi * 4
                                          - (400 - (4 - math.pi)), rel=1e-4)
    assert part.smallest_hole_mm == pytest.approx(4.0)
    assert part.hole_edge_mm == pytest.approx(1.5, abs=1e-3)  # the 2 mm hole to the bottom edge
    assert part.inside_radius_mm == pytest.approx(1.0)  # the cut-out's corners, seen from material


def test_open_contour_is_caught_at_its_gap(tmp_path):
    doc = new_doc()
    outer(doc.modelspace(), [(0, 0), (50, 0), (50, 30), (0, 30), (0, 5)], closed=False)
    found, _ = findings(write(doc, tmp_path), "contour.open")
    assert len(found) == 1 and found[0].severity is Severity.ERROR
    assert near(found[0], 0, 5) and found[0].measured == pytest.approx(5.0)


def test_thin_web_between_two_cut_outs(tmp_path):
    doc = new_doc()
    msp = doc.modelspace()
    inner(msp, rounded_rect(5, 5, 29.6, 35, 1.0))
    inner(msp, rounded_rect(30.4, 5, 55, 35, 1.0))  # 0.8 mm web at x = 30
    outer(msp, rounded_rect(0, 0, 60, 40))
    found, review = findings(write(doc, tmp_path), "mfg.web")
    assert found and all(f.severity is Severity.ERROR for f in found)
    assert found[0].measured == pytest.approx(0.8, abs=1e-6) and found[0].allowed == 1.0
    assert all(abs(f.x_mm - 30.0) < 1e-6 and 6 <= f.y_mm <= 34 for f in found)
    assert review.files[0].parts[0].narrowest_web_mm == pytest.approx(0.8, abs=1e-6)


def test_sharp_inside_corner(tmp_path):
    doc = new_doc()
    # an L: the reflex corner at (20, 20) is sharp
    outer(doc.modelspace(), [(0, 0), (40, 0), (40, 20), (20, 20), (20, 40), (0, 40)])
    found, _ = findings(write(doc, tmp_path), "mfg.inside-radius")
    assert len(found) == 1 and near(found[0], 20, 20, 1e-6)
    assert found[0].measured == 0.0 and found[0].allowed == 0.5


def test_small_fillet_is_measured(tmp_path):
    doc = new_doc()
    b = -math.tan(math.pi / 8)  # a clockwise (concave) quarter arc of r = 0.3 mm
    outer(doc.modelspace(), [(0, 0), (40, 0), (40, 20), (20.3, 20, b), (20, 20.3),
                             (20, 40), (0, 40)])
    found, _ = findings(write(doc, tmp_path), "mfg.inside-radius")
    assert len(found) == 1 and found[0].measured == pytest.approx(0.3, abs=1e-6)
    assert near(found[0], 20.3 - 0.3 * math.cos(math.pi / 4) + 0.0, 20.3 - 0.3 * math.sin(math.pi / 4) + 0.0, 0.5)


def test_hole_too_small_and_hole_too_close_to_an_edge(tmp_path):
    doc = new_doc()
    msp = doc.modelspace()
    hole(msp, 20, 20, 0.6)  # 1.2 mm < 1.8 mm
    hole(msp, 50, 1.9, 1.5)  # 0.4 mm from the bottom edge
    outer(msp, rounded_rect(0, 0, 80, 40))
    found, _ = findings(write(doc, tmp_path))
    small = [f for f in found if f.rule == "mfg.hole"]
    assert len(small) == 1 and near(small[0], 20, 20, 1e-6)
    assert small[0].measured == pytest.approx(1.2) and small[0].allowed == pytest.approx(1.8)
    edge = [f for f in found if f.rule == "mfg.hole-edge"]
    assert edge and near(edge[0], 50, 0.2, 0.1) and edge[0].measured == pytest.approx(0.4, abs=3e-3)
    assert not [f for f in found if f.rule == "mfg.web"]


def test_narrow_slot(tmp_path):
    doc = new_doc()
    # a 1.6 mm slot, 8 mm deep, from the top edge: narrower than 1.524 + 0.38 mm
    r = 0.5
    outer(doc.modelspace(), [(0, 0), (60, 0), (60, 20), (30.8, 20), (30.8, 12 + r, -1.0),
                             (29.2, 12 + r), (29.2, 20), (0, 20)])
    found, review = findings(write(doc, tmp_path), "mfg.slot")
    assert found and all(abs(f.x_mm - 30) < 1e-6 and 12 < f.y_mm < 20 for f in found)
    assert found[0].measured == pytest.approx(1.6, abs=1e-6)
    assert found[0].allowed == pytest.approx(1.904)


def sheet_doc(placements, size=(300, 200)):
    doc = new_doc()
    msp = doc.modelspace()
    w, h = size
    msp.add_lwpolyline([(0, 0), (w, 0), (w, h), (0, h)], close=True,
                       dxfattribs={"layer": "SHEET", "color": 5})
    for i, (x, y) in enumerate(placements):
        outer(msp, rounded_rect(x, y, x + 40, y + 30))
        msp.add_text(f"P{i + 1}", dxfattribs={"layer": "LABEL", "height": 3}).set_placement(
            (x + 20, y + 15))
    return doc


def test_part_off_the_sheet(tmp_path):
    found, _ = findings(write(sheet_doc([(20, 20), (280, 100)]), tmp_path, "sheet-01_mm.dxf"))
    off = [f for f in found if f.rule == "sheet.outside"]
    assert len(off) == 1 and off[0].part == "P2" and off[0].x_mm > 300
    assert off[0].measured == pytest.approx(20 * 30 - (4 - math.pi) * 2, rel=1e-3)


def test_overlapping_parts_and_spacing(tmp_path):
    found, _ = findings(write(sheet_doc([(20, 20), (50, 30), (100, 20), (141, 20)]), tmp_path,
                              "sheet-01_mm.dxf"))
    over = [f for f in found if f.rule == "sheet.overlap"]
    assert len(over) == 1 and {over[0].part} <= {"P1", "P2"}
    assert 50 <= over[0].x_mm <= 60 and 30 <= over[0].y_mm <= 50
    gap = [f for f in found if f.rule == "sheet.spacing"]
    assert len(gap) == 1 and gap[0].measured == pytest.approx(1.0, abs=1e-6)
    assert gap[0].x_mm == pytest.approx(140.5, abs=0.1) and 20 <= gap[0].y_mm <= 50
    util = [f for f in found if f.rule == "sheet.utilisation"]
    assert util and util[0].severity is Severity.INFO


def test_metres_instead_of_mm(tmp_path):
    doc = ezdxf.new("R2000")  # ezdxf's default units: metres
    outer(doc.modelspace(), rounded_rect(0, 0, 80, 40))
    found, _ = findings(write(doc, tmp_path), "file.units")
    assert len(found) == 1 and found[0].severity is Severity.ERROR
    assert found[0].measured == 6 and found[0].allowed == 4 and "metres" in found[0].message


def test_spline_on_a_cut_layer(tmp_path):
    doc = new_doc()
    msp = doc.modelspace()
    outer(msp, rounded_rect(0, 0, 80, 40))
    msp.add_spline([(10, 10), (20, 15), (30, 10), (40, 20)], dxfattribs={"layer": "CUT_INNER"})
    found, _ = findings(write(doc, tmp_path), "file.entity")
    assert len(found) == 1 and found[0].severity is Severity.ERROR and "SPLINE" in found[0].message
    assert 10 <= found[0].x_mm <= 40 and 10 <= found[0].y_mm <= 20


def test_file_rules_duplicates_zero_length_colour_order_version(tmp_path):
    doc = new_doc()
    msp = doc.modelspace()
    outer(msp, rounded_rect(0, 0, 80, 40))
    inner(msp, [(10, 10), (20, 10), (20, 10), (20, 20), (10, 20)])  # repeated vertex; after outer
    outer(msp, rounded_rect(0, 0, 80, 40))  # stacked on the first
    msp.add_circle((60, 20), 3, dxfattribs={"layer": "CUT_INNER"})  # colour by layer
    found, _ = findings(write(doc, tmp_path))
    rules = {f.rule for f in found}
    assert {"file.duplicate", "file.zero-length", "file.colour", "contour.order"} <= rules
    (zero,) = [f for f in found if f.rule == "file.zero-length"]
    assert near(zero, 20, 10, 1e-6)
    r12 = new_doc(version="R12")
    r12.modelspace().add_polyline2d([(0, 0), (10, 0), (10, 10), (0, 10)], close=True,
                                    dxfattribs={"layer": "CUT_OUTER", "color": 7})
    found, _ = findings(write(r12, tmp_path, "r12.dxf"), "file.version")
    assert found and found[0].severity is Severity.WARNING


def test_hole_outside_and_self_intersection(tmp_path):
    doc = new_doc()
    msp = doc.modelspace()
    inner(msp, [(100, 100), (110, 100), (110, 110), (100, 110)])
    outer(msp, [(0, 0), (40, 40), (40, 0), (0, 40)])  # a bow tie
    found, _ = findings(write(doc, tmp_path))
    out = [f for f in found if f.rule == "contour.hole-outside"]
    assert len(out) == 1 and near(out[0], 100, 100, 1e-6)
    cross = [f for f in found if f.rule == "contour.self-intersection"]
    assert len(cross) == 1 and near(cross[0], 20, 20, 1e-6)


def test_lines_and_arcs_are_chained_and_gaps_found(tmp_path):
    doc = ezdxf.new("R2000", units=ezdxf.units.MM)
    msp = doc.modelspace()  # another tool's style: LINEs and an ARC on layer 0
    msp.add_line((0, 0), (40, 0))
    msp.add_arc((40, 10), 10, 270, 90)
    msp.add_line((40, 20), (0, 20))
    msp.add_line((0, 20), (0, 0))
    msp.add_line((100, 0), (120, 0))  # an open piece
    found, review = findings(write(doc, tmp_path, "other.dxf"))
    rules = [f.rule for f in found]
    assert "file.layers" in rules and "file.entity" in rules  # warnings
    (gap,) = [f for f in found if f.rule == "contour.open"]
    assert gap.severity is Severity.ERROR and gap.measured == pytest.approx(20.0)
    parts = [p for p in review.files[0].parts]
    assert any(p.area_mm2 == pytest.approx(800 + math.pi * 50, rel=1e-4) for p in parts)


@pytest.mark.parametrize("content, words", [
    (None, "truncated"), (b"\x89PNG\r\n\x1a\n\x00\x00\x00binary", "binary"),
    (b"hello, not a drawing\n", "not a DXF"), (b"", "empty")])
def test_unreadable_input_is_one_line_exit_2(tmp_path, capsys, content, words):
    path = tmp_path / "bad.dxf"
    if content is None:
        doc = new_doc()
        outer(doc.modelspace(), rounded_rect(0, 0, 80, 40))
        doc.saveas(path)
        data = path.read_bytes()
        path.write_bytes(data[: len(data) * 2 // 3])
        words = ""
    else:
        path.write_bytes(content)
    start = time.perf_counter()
    assert main(["review", str(path)]) == 2
    assert time.perf_counter() - start < 5
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("input error:") and words in err
    assert "Traceback" not in err


def test_cli_exit_codes_and_json(tmp_path, capsys):
    doc = new_doc()
    outer(doc.modelspace(), rounded_rect(0, 0, 80, 40))
    good = write(doc, tmp_path, "good_mm.dxf")
    assert main(["review", str(good)]) == 0
    doc = new_doc()
    outer(doc.modelspace(), [(0, 0), (40, 0), (40, 20), (20, 20), (20, 40), (0, 40)])
    bad = write(doc, tmp_path, "bad_mm.dxf")
    assert main(["review", str(bad), "--json", str(tmp_path / "f.json")]) == 1
    import json

    data = json.loads((tmp_path / "f.json").read_text())
    assert data["findings"][0]["rule"] == "mfg.inside-radius"
    assert main(["review", str(tmp_path / "missing.dxf")]) == 2
    out = capsys.readouterr()
    assert "mfg.inside-radius" in out.out


def test_rules_from_a_spec(tmp_path):
    doc = new_doc()
    b = -math.tan(math.pi / 8)
    outer(doc.modelspace(), [(0, 0), (40, 0), (40, 20), (20.3, 20, b), (20, 20.3),
                             (20, 40), (0, 40)])
    path = write(doc, tmp_path)
    spec = tmp_path / "w.toml"
    spec.write_text('name = "w"\n[wing]\nhalf_span_cells = 2\n[machine]\nmin_inside_radius_mm = 0.25\n')
    assert main(["review", str(path)]) == 1
    assert main(["review", str(path), "--rules", str(spec)]) == 0


def test_consistency_with_parts_json_and_bom(tmp_path):
    import json

    folder = tmp_path / "out"
    (folder / "parts").mkdir(parents=True)
    (folder / "sheets").mkdir()
    doc = new_doc()
    outer(doc.modelspace(), rounded_rect(0, 0, 40, 30))
    doc.modelspace().add_text("P1", dxfattribs={"layer": "LABEL", "height": 3}).set_placement((20, 15))
    doc.saveas(folder / "parts" / "P1_mm.dxf")
    sheet_doc([(20, 20), (80, 20)]).saveas(folder / "sheets" / "sheet-01_mm.dxf")  # P1, P2
    (folder / "parts.json").write_text(json.dumps({
        "types": [{"id": "P1", "quantity": 3, "file": "parts/P1_mm.dxf"}],
        "sheets": [{"file": "sheets/sheet-01_mm.dxf", "placements": [["P1", 0, 0, 0, 0]] * 3}]}))
    (folder / "bom.json").write_text(json.dumps({"items": [{"part_id": "P1", "quantity": 2}]}))
    review = review_paths([folder], RULES, relative=True)
    rules = {(f.rule, f.part) for f in review.findings}
    assert ("consistency.sheet", "P1") in rules and ("consistency.sheet", "P2") in rules
    assert ("consistency.quantity", "P1") in rules and ("consistency.bom", "P1") in rules
    assert review.files[1].parts[0].same_as == "parts/P1_mm.dxf#P1"


def test_default_template_output_is_clean_and_fast(generated, capsys):
    """The paper's wing: no error findings; the narrowest web is joints.min_feature_mm and the
    smallest inside radius machine.min_inside_radius_mm; a slot is thickness + clearance."""
    from fabgen.joints import JointKind

    result = generated("dmw-2017")
    spec = result.checked.wing.spec
    assert result.review is not None and result.review.errors == ()
    out = result.output_dir
    assert (out / "review" / "index.html").is_file()
    start = time.perf_counter()
    assert main(["review", str(out)]) == 0
    elapsed = time.perf_counter() - start
    text = capsys.readouterr().out
    assert "0 error(s)" in text
    review = result.review  # generate's own review of the same files (its streaming reader)
    web = review.extreme("narrowest_web_mm")[0]
    assert len(result.checked.catalog.joints.of_kind(JointKind.SNAP_FIT))
    from fabgen.joints import snap_arm_width_mm

    assert web == pytest.approx(snap_arm_width_mm(spec), abs=2e-3)  # the arms, the flexures
    radius = review.extreme("inside_radius_mm")[0]
    assert radius == pytest.approx(spec.machine.min_inside_radius_mm, abs=1e-6)
    slot = review.extreme("slot_width_mm")[0]
    assert slot == pytest.approx(spec.structure.sheet_thickness_mm + spec.machine.slot_clearance_mm,
                                 abs=2e-3)
    assert elapsed < 60  # a few seconds on an idle machine; generous on a shared CI box


def test_generate_exits_1_and_keeps_files_when_its_files_break_a_rule(tmp_path, monkeypatch,
                                                                      capsys):
    """A rule the written files cannot meet: a shop that takes only DXF R2018 (AC1032)."""
    import fabgen.commands.generate
    import fabgen.review

    monkeypatch.setattr(fabgen.review, "MODERN_VERSIONS", ("AC1032",))
    monkeypatch.setattr(fabgen.commands.generate, "REVIEW_ERRORS_FAIL", True)
    spec = tmp_path / "w.toml"
    spec.write_text('name = "w"\n[wing]\nhalf_span_cells = 2\n')
    out = tmp_path / "out"
    rc = main(["generate", str(spec), "-o", str(out), "--no-verify", "--no-pictures"])
    err = capsys.readouterr().err
    assert rc == 1 and "file.version" in err and "design rule(s)" in err
    assert (out / "manifest.json").is_file() and list((out / "parts").glob("*_mm.dxf"))
    assert (out / "review" / "review.json").is_file()


def test_review_picture_png_and_svg(tmp_path):
    """One reviewed file drawn to PNG and SVG: the same bytes twice, one SVG polyline per
    contour, each finding circled with its rule id, the title and a scale bar."""
    import xml.etree.ElementTree as ET

    from PIL import Image

    from fabgen.stages.review_page import render_file

    doc = new_doc()
    msp = doc.modelspace()
    hole(msp, 10, 10, 0.6)  # mfg.hole
    outer(msp, [(0, 0), (40, 0), (40, 20), (20, 20), (20, 40), (0, 40)])  # mfg.inside-radius
    msp.add_text("P1", dxfattribs={"layer": "LABEL", "height": 3}).set_placement((10, 30))
    _, review = findings(write(doc, tmp_path, "L_mm.dxf"))
    (fr,) = review.files
    render_file(fr, tmp_path / "a.png", tmp_path / "a.svg")
    render_file(fr, tmp_path / "b.png", tmp_path / "b.svg")
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    assert (tmp_path / "a.svg").read_bytes() == (tmp_path / "b.svg").read_bytes()
    ns = "{http://www.w3.org/2000/svg}"
    root = ET.parse(tmp_path / "a.svg").getroot()
    assert len(list(root.iter(f"{ns}polyline"))) == len(fr.contours) == 2
    placed = [f for f in fr.findings if f.x_mm is not None]
    assert {"mfg.hole", "mfg.inside-radius"} <= {f.rule for f in placed}
    assert len(list(root.iter(f"{ns}circle"))) == len(placed)
    texts = [t.text for t in root.iter(f"{ns}text")]
    assert {"mfg.hole", "mfg.inside-radius", "P1"} <= set(texts)
    assert any(t.startswith(str(fr.file)) and "error(s)" in t for t in texts)
    assert any(t.endswith(" mm") and t.split()[0] in ("1", "2", "5", "10", "20") for t in texts)
    rgb = np.asarray(Image.open(tmp_path / "a.png").convert("RGB"), dtype=np.int64)
    assert rgb.shape[1] == 990  # 9 in at 110 dpi, as before
    err = (rgb[..., 0] > 180) & (rgb[..., 1] < 90) & (rgb[..., 2] < 90)  # the error circles
    assert err.sum() > 100


def test_facing_pairs_in_chunks_are_the_pairs_of_one_pass(monkeypatch):
    """The review's web and slot measure finds and measures its samples' candidates in chunks
    (FACING_CHUNK): a plate with two slots and a ring of holes gives the same pairs, distances
    and feet, bit for bit and in order, in chunks of 7 samples as in one."""
    import fabgen.contours as contours

    t = np.linspace(0.0, 2.0 * math.pi, 40, endpoint=False)
    shell = np.array([[0, 0], [60, 0], [60, 20], [41, 20], [41, 10], [39, 10], [39, 20],
                      [21, 20], [21, 8], [19.5, 8], [19.5, 20], [0, 20]], float)
    holes = [np.column_stack([c + 1.2 * np.cos(-t), 3.5 + 1.2 * np.sin(-t)])
             for c in (8.0, 30.0, 50.0)]
    pts, nrm, _, a, b, seg, seg_n, _ = contours.edge_samples([shell] + holes, 0.4)
    whole = contours.facing_pairs(pts, nrm, seg, a, b, seg_n, 3.0)
    monkeypatch.setattr(contours, "FACING_CHUNK", 7)
    chunked = contours.facing_pairs(pts, nrm, seg, a, b, seg_n, 3.0)
    assert len(whole[0]) > 100 and whole[4].any() and (~whole[4]).any()
    for x, y in zip(whole, chunked):
        assert x.dtype == y.dtype and np.array_equal(x, y)
