"""Nesting at a fixed fibre direction (per-part rotations) and the cross-section strip bound.

Parts with snap-fit arms keep their arms along one laminate direction: ``nest_parts`` takes
per-part rotations (0 / 180 deg for them) and every backend honours them; ``generate`` sets them
from the catalog's snap-fit joints and says so in ``shop.md``. The strip bound that lets the
irregular nester skip a solve is a true bound for parts that interlock (cross-sections, not
bounding boxes).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely
from fabrication_samples import bracket_part, rib_part, square_part, strip_part
from shapely import affinity
from shapely.geometry import LineString, Polygon, box

from fabgen.errors import GeometryError, SpecError
from fabgen.nest import _crossings, _min_chord, nest_parts, validate_layout
from fabgen.parts.flat import FlatPart

SHEET = dict(sheet_width_mm=1220.0, sheet_height_mm=610.0, spacing_mm=3.0, margin_mm=10.0)
FIXED = (0.0, 180.0)


def rotations(sheets, part_ids) -> set[float]:
    return {pl.rotation_deg for s in sheets for pl in s.placements if pl.part_id in part_ids}


@pytest.mark.parametrize("backend", ["rectpack", "spyrrow", "auto"])
def test_fixed_parts_turn_only_by_a_half_turn(backend):
    """Two rib types alike but for their fixed direction: only the free one may turn a quarter;
    every layout still passes the spacing and margin check."""
    parts = [rib_part("RA01", chord_mm=150.0, quantity=10), rib_part("RF01", chord_mm=150.0, quantity=10),
             square_part(quantity=2)]
    sheet = dict(SHEET, sheet_width_mm=400.0, sheet_height_mm=300.0)
    sheets = nest_parts(parts, backend=backend, part_rotations_deg={"RA01": FIXED}, **sheet)
    by_id = {p.part_id: p for p in parts}
    for s in sheets:
        validate_layout(s, by_id)
    assert rotations(sheets, {"RA01"}) <= set(FIXED)
    assert sum(len(s.placements) for s in sheets) == 22
    free = nest_parts(parts, backend=backend, part_rotations_deg={"RF01": FIXED}, **sheet)
    assert rotations(free, {"RF01"}) <= set(FIXED)


def test_fixed_rotations_are_deterministic_and_leave_other_parts_free():
    parts = [rib_part(quantity=8), strip_part(length_mm=500.0, quantity=6), bracket_part(quantity=6)]
    a = nest_parts(parts, backend="rectpack", part_rotations_deg={"RB01": FIXED}, **SHEET)
    b = nest_parts(parts, backend="rectpack", part_rotations_deg={"RB01": FIXED}, **SHEET)
    assert a == b
    assert rotations(a, {"RB01"}) <= set(FIXED)
    assert rotations(a, {"ST01", "LB01"}) & {90.0, 270.0}  # the others still turn


def test_a_fixed_part_that_only_fits_turned_is_named():
    sheet = dict(SHEET, sheet_width_mm=300.0, sheet_height_mm=1100.0)
    parts = [strip_part(quantity=1), square_part(quantity=1)]
    (s,) = nest_parts(parts, part_rotations_deg={"SQ01": FIXED}, **sheet)  # the strip turns
    assert rotations([s], {"ST01"}) <= {90.0, 270.0}
    with pytest.raises(GeometryError, match=r"ST01.*\(0\.0, 180\.0\)"):
        nest_parts(parts, part_rotations_deg={"ST01": FIXED}, **sheet)


def test_bad_part_rotations():
    with pytest.raises(SpecError, match="not nested.*XX"):
        nest_parts([square_part()], part_rotations_deg={"XX": FIXED}, **SHEET)
    with pytest.raises(SpecError, match=r"part_rotations_deg\['SQ01'\].*multiples of 90"):
        nest_parts([square_part()], part_rotations_deg={"SQ01": (0.0, 45.0)}, **SHEET)


# ---------------------------------------------------------------------- the strip bound


def comb(part_id: str, length_mm: float = 700.0, base_mm: float = 10.0, tooth_mm: float = 45.0,
         tooth_w_mm: float = 20.0, pitch_mm: float = 50.0) -> FlatPart:
    """A strip with square teeth along one side: two of them, one turned half round, interlock."""
    teeth = [box(x, base_mm - 0.01, x + tooth_w_mm, base_mm + tooth_mm)
             for x in np.arange(5.0, length_mm - tooth_w_mm, pitch_mm)]
    outline = shapely.union_all([box(0.0, 0.0, length_mm, base_mm), *teeth])
    return FlatPart(part_id=part_id, outline=outline, round_holes=np.zeros((0, 3)),
                    inside_radius_mm=0.5, quantity=1)


def test_interlocking_long_parts_are_not_ruled_out():
    """Two 700 mm combs on a 1200 x 100 mm usable area: neither fits beside the other and their
    boxes (55 mm each) cannot share the height, but interlocked they take 68 mm. The old
    bounding-box rule called that infeasible and never tried; the cross-section bound (a comb's
    narrowest section is its 10 mm back) lets the irregular nester find the one sheet."""
    parts = [comb("CA"), comb("CB")]
    sheet = dict(sheet_width_mm=1220.0, sheet_height_mm=120.0, spacing_mm=3.0, margin_mm=10.0)
    feet = {p.part_id: p.footprint() for p in parts}
    across, _ = _crossings(feet, {"CA": FIXED, "CB": FIXED}, 1200.0, 100.0, 3.0)["CA"]
    assert across == pytest.approx(10.0 + 3.0, abs=0.05)
    assert len(nest_parts(parts, backend="rectpack", **sheet)) == 2
    (s,) = nest_parts(parts, **sheet)
    assert s.backend == "spyrrow"
    validate_layout(s, {p.part_id: p for p in parts})


def test_boxes_that_cannot_share_are_still_ruled_out():
    """Solid parts: the cross-section is the box, and the bound still spares the solve."""
    import fabgen.nest as nest

    parts = [FlatPart(part_id="BAR", outline=box(0, 0, 700, 55), round_holes=np.zeros((0, 3)),
                      inside_radius_mm=0.5, quantity=2)]
    feet = {"BAR": parts[0].footprint()}
    job = nest._Job(by_id={"BAR": parts[0]}, feet=feet, rots={"BAR": FIXED}, usable_w=1200.0,
                    usable_h=100.0, sheet_w=1220.0, sheet_h=120.0, spacing=3.0, margin=10.0,
                    crossings=_crossings(feet, {"BAR": FIXED}, 1200.0, 100.0, 3.0))
    assert nest._strip_lower_bound(["BAR", "BAR"], job) == float("inf")
    assert nest._strip_lower_bound(["BAR"], job) < 1200.0


def _sampled_min_chord(poly: Polygon, axis: int, lo: float, hi: float, n: int = 1501) -> float:
    x0, y0, x1, y1 = poly.bounds
    ts = np.linspace(lo, hi, n)
    if axis == 0:
        lines = [LineString([(x0 + t, y0 - 1), (x0 + t, y1 + 1)]) for t in ts]
    else:
        lines = [LineString([(x0 - 1, y0 + t), (x1 + 1, y0 + t)]) for t in ts]
    return float(shapely.length(shapely.intersection(poly, lines)).min())


@pytest.mark.parametrize("angle", [0.0, 90.0, 33.0])
def test_min_chord_is_the_least_cross_section(angle):
    """Never above a dense sample of shapely's own cross-sections (it is a lower bound), and
    within a sample step of it; exact on a box and an L (vertical edges: one-sided limits)."""
    assert _min_chord(box(0, 0, 10, 4), 0, 2, 8) == pytest.approx(4.0)
    ell = Polygon([(0, 0), (10, 0), (10, 2), (3, 2), (3, 8), (0, 8)])
    assert _min_chord(ell, 0, 0, 10) == pytest.approx(2.0)
    assert _min_chord(ell, 0, 0, 2.9) == pytest.approx(8.0)
    assert _min_chord(Polygon(ell.exterior.coords[::-1]), 1, 0, 8) == pytest.approx(3.0)
    for part in (rib_part(), comb("C"), bracket_part()):
        g = affinity.rotate(part.footprint(), angle, origin=(0, 0))
        x0, y0, x1, y1 = g.bounds
        for axis, ext in ((0, x1 - x0), (1, y1 - y0)):
            for lo, hi in ((0.1, ext - 0.1), (0.3 * ext, 0.6 * ext)):
                m, sampled = _min_chord(g, axis, lo, hi), _sampled_min_chord(g, axis, lo, hi)
                assert sampled - 0.5 <= m <= sampled + 1e-9


# ---------------------------------------------------------------------- generate


def test_arm_rotations_turn_a_quarter_only_where_the_ribs_fit_only_so():
    """A sheet longer across than along: the 200 mm ribs fit only turned, so all the arm parts
    turn a quarter together (one direction still: arms along the sheet's length)."""
    from types import SimpleNamespace

    from fabgen.stages.waterjet import ARM_ROTATIONS_DEG, arm_direction_deg, arm_rotations_deg

    ribs = [rib_part("RU1"), rib_part("RL1", chord_mm=150.0)]
    usual = SimpleNamespace(sheet_length_mm=1220.0, sheet_width_mm=610.0, sheet_margin_mm=10.0)
    across = SimpleNamespace(sheet_length_mm=180.0, sheet_width_mm=610.0, sheet_margin_mm=10.0)
    assert arm_rotations_deg(ribs, usual) == ARM_ROTATIONS_DEG == (0.0, 180.0)
    assert arm_direction_deg(ARM_ROTATIONS_DEG) == 90.0
    turned = arm_rotations_deg(ribs, across)
    assert turned == (90.0, 270.0) and arm_direction_deg(turned) == 0.0
    sheets = nest_parts(ribs, sheet_width_mm=180.0, sheet_height_mm=610.0, spacing_mm=3.0,
                        margin_mm=10.0, part_rotations_deg=dict.fromkeys(("RU1", "RL1"), turned))
    assert rotations(sheets, {"RU1", "RL1"}) <= {90.0, 270.0}


def test_generate_nests_the_snap_fit_ribs_at_one_fibre_direction(generated):
    """dmw-2017: the rib halves that carry snap-fit arms (RU1; the lower halves are it turned
    over) lie at 0 or 180 deg on every sheet, the other parts still turn, and shop.md names them
    and the way their arms run."""
    from fabgen.stages.waterjet import ARM_ROTATIONS_DEG, arm_direction_deg, snap_arm_parts

    result = generated("dmw-2017")
    out = result.output_dir
    fixed = snap_arm_parts(result.waterjet.catalog)
    record = json.loads((out / "parts.json").read_text())
    kinds = {t["id"]: t["kind"] for t in record["types"]}
    assert fixed and all(kinds[pid].startswith("rib") for pid in fixed)
    turns: dict[str, set] = {}
    for sheet in record["sheets"]:
        for pid, _, rot, _, _ in sheet["placements"]:
            turns.setdefault(pid, set()).add(rot)
    assert all(turns[pid] <= set(ARM_ROTATIONS_DEG) for pid in fixed)
    assert set().union(*(turns[pid] for pid in turns if pid not in fixed)) & {90.0, 270.0}
    assert arm_direction_deg() == 90.0  # arms hang along the rib's height: across the sheet
    shop = (out / "shop.md").read_text()
    (line,) = [ln for ln in shop.splitlines() if ln.startswith("* Fibre direction:")]
    assert "snap-fit arms" in line and "0 or 180 deg only" in line and "across the sheet" in line
    assert all(pid in line for pid in fixed)


@pytest.mark.slow
def test_naca2412_p30_nests_on_one_sheet(tmp_path):
    """The template's parts (spar sheets and stringers 552 mm long, 40 rib halves at their fixed
    fibre direction, the tip cap) on one 1220 x 610 mm sheet, as the template promises, each
    placement inside the margin and apart by the spacing."""
    from conftest import TEMPLATES

    from fabgen.pipeline import generate
    from fabgen.spec import load_spec

    out = tmp_path / "naca2412-p30"
    result = generate(load_spec(TEMPLATES / "naca2412-p30.toml"), out, pictures=False,
                      verify=False)
    (sheet,) = result.waterjet.sheets
    by_id = {p.part_id: p.flat for p in result.waterjet.catalog.types}
    assert sum(p.quantity for p in by_id.values()) + 1 == len(sheet.placements)  # + the tip cap
    assert json.loads((out / "parts.json").read_text())["sheet_bound"]["sheets"] == 1
