"""Nesting: every instance placed once, inside the margin, spacing kept, deterministic, clear errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from fabrication_samples import bracket_part, rib_part, spar_sheet_part, square_part, strip_part
from shapely.geometry import box

from fabgen.errors import GeometryError, SpecError
from fabgen.io.dxf import write_sheet_dxf
from fabgen.io.dxf_read import assemble_parts, read_dxf
from fabgen.nest import nest_parts, placed_footprint, sheet_bound, validate_layout
from fabgen.parts.flat import FlatPart

SHEET = dict(sheet_width_mm=1220.0, sheet_height_mm=610.0, spacing_mm=3.0, margin_mm=10.0)


def mixed_parts():
    return [rib_part(quantity=6), square_part(quantity=6), strip_part(quantity=3),
            spar_sheet_part(quantity=1), bracket_part(quantity=8)]


def check_layouts(sheets, parts):
    by_id = {p.part_id: p for p in parts}
    seen = sorted((pl.part_id, pl.instance_index) for s in sheets for pl in s.placements)
    assert seen == sorted((p.part_id, i) for p in parts for i in range(p.quantity))
    for s in sheets:
        feet = [placed_footprint(by_id[pl.part_id].footprint(), pl) for pl in s.placements]
        usable = box(s.margin_mm, s.margin_mm, s.width_mm - s.margin_mm, s.height_mm - s.margin_mm)
        assert all(usable.buffer(1e-3).contains(f) for f in feet)
        for i in range(len(feet)):
            for j in range(i + 1, len(feet)):
                assert feet[i].distance(feet[j]) >= s.spacing_mm - 1e-3
        area = sum(by_id[pl.part_id].area_mm2 for pl in s.placements)
        assert s.utilisation == pytest.approx(area / (s.width_mm * s.height_mm))


@pytest.mark.parametrize("backend", ["spyrrow", "rectpack"])
def test_nest_mixed_set(backend):
    parts = mixed_parts()
    sheets = nest_parts(parts, backend=backend, **SHEET)
    assert all(s.backend == backend for s in sheets)
    check_layouts(sheets, parts)


def test_each_irregular_solve_is_told_before_it_starts():
    """The progress hook hears of every spyrrow solve (they take seconds each), naming the
    sheet, the solve and the parts; the layout is the one nested without it."""
    parts = [spar_sheet_part(quantity=3), strip_part(quantity=4), square_part(quantity=10)]
    told: list[str] = []
    sheets = nest_parts(parts, backend="spyrrow", progress=told.append, **SHEET)
    assert sheets == nest_parts(parts, backend="spyrrow", **SHEET)
    assert len(told) >= len(sheets)
    assert told[0].startswith("nesting sheet 1: irregular layout 1 (spyrrow, ")
    assert any(t.startswith(f"nesting sheet {len(sheets)}:") for t in told)
    assert all("parts left)" in t for t in told)


def test_nest_is_deterministic():
    parts = mixed_parts()
    a = nest_parts(parts, seed=3, **SHEET)
    b = nest_parts(parts, seed=3, **SHEET)
    assert a == b


def test_multi_sheet_split():
    parts = [spar_sheet_part(quantity=3), strip_part(quantity=4), square_part(quantity=10)]
    sheets = nest_parts(parts, backend="spyrrow", **SHEET)
    assert len(sheets) >= 3  # two 300 × 900 sheets cannot share a 1200 × 590 area
    check_layouts(sheets, parts)


def test_sheet_dxf_from_nest(tmp_path: Path):
    parts = mixed_parts()
    by_id = {p.part_id: p for p in parts}
    (sheet, *rest) = nest_parts(parts, **SHEET)
    path = tmp_path / "sheet-01_mm.dxf"
    write_sheet_dxf(path, sheet, by_id)
    c = read_dxf(path)
    assert c.audit_errors == 0 and c.insunits == 4
    polys = assemble_parts(c)
    assert len(polys) == len(sheet.placements)
    assert shapely.union_all(polys).area == pytest.approx(sum(p.area for p in polys), rel=1e-9)  # no overlap
    assert sum(p.area for p in polys) == pytest.approx(
        sum(by_id[pl.part_id].area_mm2 for pl in sheet.placements), rel=5e-4)


def test_part_larger_than_sheet_is_named():
    with pytest.raises(GeometryError, match=r"ST09.*1300\.0 × 40\.0"):
        nest_parts([strip_part("ST09", length_mm=1300.0, quantity=1)], **SHEET)


def test_long_part_only_fits_rotated():
    sheet = dict(SHEET, sheet_width_mm=300.0, sheet_height_mm=1100.0)
    (s,) = nest_parts([strip_part(quantity=2)], **sheet)
    assert {pl.rotation_deg % 180 for pl in s.placements} == {90.0}
    with pytest.raises(GeometryError, match="ST01"):
        nest_parts([strip_part(quantity=1)], rotations_deg=(0.0,), **sheet)


def test_validation_catches_overlap():
    parts = [square_part(quantity=2)]
    (s,) = nest_parts(parts, backend="rectpack", **SHEET)
    moved = s.placements[1].__class__(part_id="SQ01", instance_index=1, rotation_deg=0.0,
                                       dx_mm=s.placements[0].dx_mm + 1.0, dy_mm=s.placements[0].dy_mm)
    bad = s.__class__(sheet_index=0, width_mm=s.width_mm, height_mm=s.height_mm, margin_mm=s.margin_mm,
                      spacing_mm=s.spacing_mm, placements=(s.placements[0], moved), utilisation=0.0,
                      backend="test")
    with pytest.raises(GeometryError, match="SQ01"):
        validate_layout(bad, {"SQ01": parts[0]})


def test_bad_arguments():
    with pytest.raises(SpecError, match="backend"):
        nest_parts([square_part()], backend="nfp", **SHEET)
    with pytest.raises(SpecError, match="unique"):
        nest_parts([square_part(), square_part()], **SHEET)
    assert nest_parts([], **SHEET) == []
    assert math.isfinite(SHEET["sheet_width_mm"])


def test_auto_takes_rectpack_when_it_already_uses_the_fewest_sheets():
    parts = [rib_part(quantity=4), square_part(quantity=3)]  # far less than one sheet
    (s,) = nest_parts(parts, **SHEET)
    assert s.backend == "rectpack"
    check_layouts([s], parts)


def test_the_sheet_bound_counts_the_parts_that_cross_the_sheets_middle():
    """Six 700 x 100 mm strips cover 0.6 of a sheet, but each is longer than half the usable
    1200 mm in any way it lies, so each crosses the middle line, where 590 mm holds five of
    their 103 mm: two sheets, whatever the nester; auto sees its boxes reach that and stops."""
    parts = [strip_part(length_mm=700.0, height_mm=100.0, quantity=6)]
    bound = sheet_bound(parts, **SHEET)
    assert (bound.by_area, bound.across.sheets, bound.along.sheets, bound.sheets) == (1, 2, 0, 2)
    assert bound.across.parts == ("ST01",) and bound.across.instances == 6
    assert bound.across.section_mm == pytest.approx(6 * 103.0, abs=0.01)
    assert bound.across.per_sheet_mm == pytest.approx(593.0)
    assert "6 parts (ST01) are longer than half the sheet's usable 1200 mm" in bound.reason()
    sheets = nest_parts(parts, **SHEET)
    assert len(sheets) == 2 and {s.backend for s in sheets} == {"rectpack"}
    five = sheet_bound([strip_part(length_mm=700.0, height_mm=100.0, quantity=5)], **SHEET)
    assert five.sheets == 1 and "cover 0.49 of one sheet's usable area" in five.reason()


def test_the_sheet_bound_never_exceeds_a_layout():
    for parts in (mixed_parts(), [rib_part(quantity=4), square_part(quantity=3)],
                  [strip_part(quantity=7)]):
        assert sheet_bound(parts, **SHEET).sheets <= len(nest_parts(parts, backend="rectpack",
                                                                     **SHEET))


def _slow_spyrrow(monkeypatch, delay_s: float, seen: list):
    """Put a spyrrow in place whose solves start ``delay_s`` late and record their configs."""
    import sys
    import time
    import types

    import spyrrow as real

    class SlowInstance:
        def __init__(self, *args, **kwargs):
            self._inst = real.StripPackingInstance(*args, **kwargs)

        def solve(self, cfg, **kwargs):
            seen.append(cfg)
            time.sleep(delay_s)
            return self._inst.solve(cfg, **kwargs)

    fake = types.SimpleNamespace(**{n: getattr(real, n) for n in dir(real) if not n.startswith("__")})
    fake.StripPackingInstance = SlowInstance
    monkeypatch.setitem(sys.modules, "spyrrow", fake)


def test_a_slowed_down_run_gives_the_same_bytes(tmp_path: Path, monkeypatch):
    """spyrrow's work is bounded by evaluations, not time: a run starved of CPU (two busy
    processes beside it) and with every solve started late writes the same sheet files."""
    import subprocess
    import sys

    parts = mixed_parts()
    by_id = {p.part_id: p for p in parts}

    def run(tag: str) -> list[bytes]:
        out = []
        for s in nest_parts(parts, backend="spyrrow", **SHEET):
            path = tmp_path / f"{tag}-{s.sheet_index}.dxf"
            write_sheet_dxf(path, s, by_id)
            out.append(path.read_bytes())
        return out

    quick = run("quick")
    seen: list = []
    _slow_spyrrow(monkeypatch, 0.2, seen)
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        slow = run("slow")
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert seen and slow == quick
    from fabgen.nest import SPYRROW_TIME_LIMIT_S

    assert all((c.exploration_time + c.compression_time).total_seconds() >= SPYRROW_TIME_LIMIT_S - 1
               for c in seen)


def test_a_solve_that_nears_the_time_limit_is_an_error(monkeypatch):
    import fabgen.nest as nest

    monkeypatch.setattr(nest, "SPYRROW_TIME_LIMIT_S", 5)  # guard at 1 s
    _slow_spyrrow(monkeypatch, 1.2, [])
    with pytest.raises(GeometryError, match="time limit"):
        nest_parts([square_part(quantity=2)], backend="spyrrow", **SHEET)


def test_auto_stops_the_irregular_nester_once_it_cannot_use_fewer_sheets(monkeypatch):
    """Two 70 mm squares on a 100 mm sheet: by area one sheet, in fact two. rectpack's two
    sheets stand after at most one failed spyrrow solve (naca2412-p30's nesting took 73 s of such
    solves for the same two sheets)."""
    seen: list = []
    _slow_spyrrow(monkeypatch, 0.0, seen)
    parts = [FlatPart(part_id="SQ70", outline=box(0, 0, 70, 70), round_holes=np.zeros((0, 3)),
                      inside_radius_mm=0.5, quantity=2)]
    sheets = nest_parts(parts, sheet_width_mm=100, sheet_height_mm=100, spacing_mm=2,
                        margin_mm=5)
    assert [s.backend for s in sheets] == ["rectpack", "rectpack"]
    assert len(seen) <= 1  # (the strip bound may rule the solve out without spyrrow)
    check_layouts(sheets, parts)
    # asked for by name, spyrrow still fills every sheet itself
    seen.clear()
    sheets = nest_parts(parts, sheet_width_mm=100, sheet_height_mm=100, spacing_mm=2,
                        margin_mm=5, backend="spyrrow")
    assert len(sheets) == 2 and sheets[0].backend == "spyrrow" and len(seen) >= 2
