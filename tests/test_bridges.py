"""Bridges (tabs) that hold small parts in the skeleton (machine.bridge_width_mm): placed on the
straight edges of a part's convex outline, drawn as gaps of the bridge plus the kerf in the
sheet files' outer contours, read back with ezdxf, counted as pierces, accepted by the review
only at their width."""

import json

import ezdxf
import numpy as np
import pytest
from conftest import short_spec

from fabgen.bridges import bridged_ring_area, open_pieces, place_bridges

BRIDGE_MM = 0.6


def _ring(xy):
    return np.column_stack([np.asarray(xy, dtype=float), np.zeros(len(xy))])


def test_a_rectangle_gets_one_bridge_on_each_long_edge():
    ring = _ring([(0, 0), (50, 0), (50, 20), (0, 20)])
    b = place_bridges(ring, 1.5, 2, 0.5)
    assert b.count == 2 and sorted(b.edges.tolist()) == [0, 2]
    assert np.allclose(sorted(b.centres_mm.tolist()), [[25, 0], [25, 20]])
    pieces = open_pieces(ring, b)
    assert len(pieces) == 2
    ends = [(p[0, :2], p[-1, :2]) for p in pieces]
    for i in range(2):  # each gap is the bridge's gap, along its edge
        gap = ends[(i + 1) % 2][0] - ends[i][1]
        assert np.hypot(*gap) == pytest.approx(1.5, abs=1e-12)
    assert bridged_ring_area(pieces) == pytest.approx(1000.0)


def test_a_bridge_never_lands_in_a_notch_or_on_a_short_edge():
    # a 60 x 20 part with a slot 10 mm deep cut into its top: the slot walls are long and
    # straight but not on the convex outline
    ring = _ring([(0, 0), (60, 0), (60, 20), (31, 20), (31, 10), (29, 10), (29, 20), (0, 20)])
    b = place_bridges(ring, 1.5, 4, 0.5)
    hull_edges = {0, 1, 2, 6, 7}
    assert set(b.edges.tolist()) <= hull_edges and b.count == 4
    # edges shorter than the gap and a corner and a gap's clearance each side take none
    tiny = _ring([(0, 0), (4, 0), (4, 4), (0, 4)])
    assert place_bridges(tiny, 1.5, 2, 0.5).count == 0


def _bridged_spec(**machine):
    """A 3-cell dmw-2017 of stringer cells (small parts between the ribs), bridged."""
    return short_spec("dmw-2017", 3, requirements={"target_twist_deg": 0.05},
                      joints={"stringer_cells": True},
                      machine={"bridge_width_mm": BRIDGE_MM, **machine})


@pytest.fixture(scope="module")
def bridged(tmp_path_factory):
    from fabgen.pipeline import generate

    out = tmp_path_factory.mktemp("bridges") / "bridged"
    return generate(_bridged_spec(), out, verify=False, pictures=False)


def _placed(centres, placement):
    _, _, rot, dx, dy = placement
    c, s = np.cos(np.radians(rot)), np.sin(np.radians(rot))
    x, y = np.asarray(centres, dtype=float).T
    return np.column_stack([x * c - y * s + dx, x * s + y * c + dy])


def test_the_sheet_files_hold_each_bridge_where_parts_json_says(bridged):
    out = bridged.output_dir
    record = json.loads((out / "parts.json").read_text())
    gap = BRIDGE_MM + bridged.checked.wing.spec.machine.kerf_mm
    types = {t["id"]: t for t in record["types"]}
    bridged_types = {k for k, t in types.items() if "bridges" in t}
    assert bridged_types and all(max(types[k]["size_mm"]) < 100 for k in bridged_types)
    assert all(max(t["size_mm"]) >= 100 for k, t in types.items() if k not in bridged_types)
    for sheet in record["sheets"]:
        for rel in (sheet["file"], sheet["file"].replace("sheets/", "sheets/cut/")):
            msp = ezdxf.readfile(out / rel).modelspace()
            open_ = [e for e in msp.query("LWPOLYLINE[layer=='CUT_OUTER']") if not e.closed]
            starts = np.array([e.get_points("xy")[0] for e in open_])
            ends = np.array([e.get_points("xy")[-1] for e in open_])
            expected = [c for pl in sheet["placements"] if pl[0] in bridged_types
                        for c in _placed(types[pl[0]]["bridges"]["centres_mm"], pl)]
            assert len(open_) == len(expected) > 0
            for centre in expected:  # an end and a start either side of it, a gap apart
                e = ends[np.argmin(np.hypot(*(ends - centre).T))]
                s = starts[np.argmin(np.hypot(*(starts - centre).T))]
                assert np.hypot(*(e - centre)) == pytest.approx(gap / 2, abs=2e-3)
                assert np.hypot(*(s - centre)) == pytest.approx(gap / 2, abs=2e-3)
                assert np.hypot(*(s - e)) == pytest.approx(gap, abs=2e-3)
    # the part's own file is the part: closed
    for k in bridged_types:
        msp = ezdxf.readfile(out / types[k]["file"]).modelspace()
        assert all(e.closed for e in msp.query("LWPOLYLINE[layer=='CUT_OUTER']"))


def test_a_bridged_part_reads_back_as_its_outline(bridged):
    """Across its gaps, each bridged contour on the cut sheet encloses the part's own area."""
    out = bridged.output_dir
    review = json.loads((out / "review" / "review.json").read_text())
    assert not [f for f in review["findings"] if f["severity"] == "error"]
    # the areas of the parts' own (closed) files, as the review read them
    areas = [p["area_mm2"] for p in review["parts"] if p["file"].startswith("parts/")]
    found = [p for p in review["parts"] if p.get("bridges")]
    assert found and all(p["bridges"] == 2 for p in found)
    assert all(p["file"].startswith("sheets/") for p in found)
    for p in found:  # to the 1 um grid a turned, shifted copy is rounded to again
        assert min(abs(p["area_mm2"] - a) for a in areas) < 0.02


def _pierces_match(out) -> None:
    bom = json.loads((out / "bom.json").read_text())
    for sheet in [s for s in bom["sheets"] if s["stock"] == "waterjet"]:
        msp = ezdxf.readfile(out / sheet["dxf"].replace("sheets/", "sheets/cut/")).modelspace()
        contours = len(msp.query("LWPOLYLINE[layer=='CUT_OUTER' | layer=='CUT_INNER']")) \
            + len(msp.query("CIRCLE"))
        assert sheet["pierces"] == contours


def test_bridges_on_a_kerf_offset_drawing_are_counted_as_drawn(tmp_path):
    """With the kerf offset drawn into the files the bridges sit on the offset contour, and
    the BOM counts the pieces the files hold."""
    from fabgen.pipeline import generate

    run = generate(_bridged_spec(kerf_offset_in_dxf=True), tmp_path / "offset", verify=False,
                   pictures=False)
    assert not [f for f in run.review.errors if f.rule == "contour.open"]  # gaps as drawn
    _pierces_match(run.output_dir)


def test_each_bridged_piece_is_a_pierce_in_the_bom_and_the_shop_sheet(bridged):
    out = bridged.output_dir
    _pierces_match(out)
    shop = (out / "shop.md").read_text()
    assert f"bridges of {BRIDGE_MM:g} mm" in shop and "file the stubs flush" in shop


def test_a_gap_that_is_not_a_bridge_is_an_error(bridged, tmp_path):
    from fabgen.review import ReviewRules, review_drawing
    from fabgen.io.dxf_entities import read_entities
    from fabgen.spec import spec_to_dict

    src = bridged.output_dir / "sheets" / "cut" / "sheet-01_mm.dxf"
    rules = ReviewRules.from_spec_dict(spec_to_dict(bridged.checked.wing.spec))
    fine = review_drawing(read_entities(src), rules)
    assert not [f for f in fine.findings if f.rule == "contour.open"]
    doc = ezdxf.readfile(src)
    piece = next(e for e in doc.modelspace().query("LWPOLYLINE[layer=='CUT_OUTER']")
                 if not e.closed)
    pts = piece.get_points("xyseb")
    x, y, *rest = pts[-1]
    x0, y0 = pts[-2][:2]
    d = np.array([x - x0, y - y0]) / np.hypot(x - x0, y - y0)
    pts[-1] = (x - 0.3 * d[0], y - 0.3 * d[1], *rest)  # the gap 0.3 mm wider
    piece.set_points(pts, format="xyseb")
    bad = tmp_path / "widened_mm.dxf"
    doc.saveas(bad)
    found = review_drawing(read_entities(bad), rules)
    assert [f for f in found.findings if f.rule == "contour.open" and f.severity.value == "error"]
    # and without bridges in the rules every gap is one
    data = spec_to_dict(bridged.checked.wing.spec)
    data["machine"]["bridge_width_mm"] = 0.0
    plain = review_drawing(read_entities(src), ReviewRules.from_spec_dict(data))
    assert len([f for f in plain.findings if f.rule == "contour.open"]) > 0


def test_bridges_are_off_by_default_and_checked():
    from fabgen.errors import SpecError

    assert short_spec("dmw-2017").machine.bridge_width_mm == 0
    with pytest.raises(SpecError, match="machine.bridge_width_mm"):
        short_spec("dmw-2017", machine={"bridge_width_mm": -0.5})
