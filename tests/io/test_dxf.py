"""DXF writer: read every file back with ezdxf and with pyogrio (GDAL), compare with the source."""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, box

from fabrication_samples import all_sample_parts, bracket_part, rib_part, square_part

from fabgen.errors import GeometryError
from fabgen.io.dxf import CUT_LAYERS, write_part_dxf, write_sheet_dxf
from fabgen.io.dxf_read import (
    assemble_parts,
    concave_corner_radii,
    read_cut_polygons,
    read_dxf,
    signed_area,
)
from fabgen.nest import Placement, SheetLayout
from fabgen.parts.flat import FlatPart

pyogrio_raw = pytest.importorskip("pyogrio.raw")

AREA_RTOL = 5e-4  # 0.05 %
ALLOWED = {("CUT_INNER", "LWPOLYLINE"), ("CUT_INNER", "CIRCLE"), ("CUT_OUTER", "LWPOLYLINE"),
           ("LABEL", "TEXT"), ("SHEET", "LWPOLYLINE")}


def check_ezdxf(path: Path, parts: list[FlatPart], *, min_radius_mm: float) -> list[Polygon]:
    """Structural checks common to part and sheet files; returns the material polygons."""
    c = read_dxf(path)
    assert c.dxfversion == "AC1015"
    assert c.insunits == 4  # mm
    assert c.audit_errors == 0
    n_cut = sum(len(p.outline.interiors) + len(p.round_holes) + 1 for p in parts)
    assert len(c.contours) == n_cut
    assert c.n_entities == n_cut + len(parts) + len(c.sheet_outlines)  # + one label per instance
    assert set(c.entity_types_by_layer) <= ALLOWED
    for k in c.contours:
        assert k.closed
        assert k.color == (1 if k.layer == "CUT_INNER" else 7)
        assert k.polygon.is_valid
        if k.dxftype == "LWPOLYLINE":
            # material on the left: outer counter-clockwise, cut-outs clockwise
            assert (signed_area(k.xyb) > 0) == (k.layer == "CUT_OUTER")
            radii = concave_corner_radii(k.xyb, angle_tol_rad=0.1)  # < 1 µm off a fillet
            assert np.all(radii >= min_radius_mm * 0.99), radii.min()
    return assemble_parts(c)  # also checks inner-before-outer grouping


def check_pyogrio(path: Path, material_area_mm2: float, n_cut: int) -> None:
    """Independent GDAL reader: entity count, closed rings, material area."""
    _, _, wkb, (layers,) = pyogrio_raw.read(path, columns=["Layer"])
    geoms = shapely.from_wkb(wkb)
    cut = [(g, lay) for g, lay in zip(geoms, layers) if lay in CUT_LAYERS]
    assert len(cut) == n_cut
    for g, _ in cut:
        assert g.geom_type == "LineString"
        xy = np.asarray(g.coords)[:, :2]
        assert np.hypot(*(xy[0] - xy[-1])) < 1e-9
    outer = sum(Polygon(np.asarray(g.coords)[:, :2]).area for g, lay in cut if lay == "CUT_OUTER")
    inner = sum(Polygon(np.asarray(g.coords)[:, :2]).area for g, lay in cut if lay == "CUT_INNER")
    assert math.isclose(outer - inner, material_area_mm2, rel_tol=AREA_RTOL)


@pytest.mark.parametrize("part", all_sample_parts(), ids=lambda p: p.part_id)
def test_part_round_trip(tmp_path: Path, part: FlatPart) -> None:
    path = tmp_path / f"{part.part_id}_mm.dxf"
    write_part_dxf(path, part)
    (poly,) = check_ezdxf(path, [part], min_radius_mm=part.inside_radius_mm)
    source = part.cut_polygon()
    assert len(poly.interiors) == part.n_cutouts
    assert math.isclose(poly.area, source.area, rel_tol=AREA_RTOL)
    assert math.isclose(poly.area, part.area_mm2, rel_tol=AREA_RTOL)
    assert poly.symmetric_difference(source).area < AREA_RTOL * source.area
    check_pyogrio(path, part.area_mm2, part.n_cutouts + 1)
    c = read_dxf(path)
    assert [lab[0] for lab in c.labels] == [part.part_id]
    assert source.contains(shapely.Point(c.labels[0][1:]))  # the label sits on material
    layers = [k.layer for k in c.contours]
    assert layers == ["CUT_INNER"] * part.n_cutouts + ["CUT_OUTER"]


def test_fillets_are_arcs_not_segments(tmp_path: Path) -> None:
    part = rib_part()
    path = tmp_path / "rib_mm.dxf"
    write_part_dxf(path, part)
    c = read_dxf(path)
    n_vertices = sum(len(k.xyb) for k in c.contours)
    n_arcs = sum(int(np.sum(k.xyb[:, 2] != 0)) for k in c.contours if len(k.xyb))
    r = part.inside_radius_mm
    closing = part.outline.buffer(r, quad_segs=8).buffer(-r, quad_segs=8)  # shapely-rounded corners
    n_closing = sum(len(x.coords) - 1 for x in [closing.exterior, *closing.interiors])
    assert n_arcs >= 3 * len(part.outline.interiors)  # every cut-out corner is an arc
    assert n_vertices < 0.6 * n_closing  # 222 vs 537 for this rib


def test_exterior_concave_corner_gets_fillet(tmp_path: Path) -> None:
    part = bracket_part()
    path = tmp_path / "lb_mm.dxf"
    write_part_dxf(path, part)
    (outer,) = [k for k in read_dxf(path).contours if k.layer == "CUT_OUTER"]
    radii = concave_corner_radii(outer.xyb)
    assert radii == pytest.approx([1.0], rel=1e-3)
    expected = 50 * 12 + 38 * 12 + (1 - math.pi / 4) * 1.0
    assert part.area_mm2 == pytest.approx(expected, rel=1e-12)


def test_read_cut_polygons_by_layer(tmp_path: Path) -> None:
    part = square_part()
    path = tmp_path / "sq_mm.dxf"
    write_part_dxf(path, part)
    got = read_cut_polygons(path)
    assert len(got["CUT_OUTER"]) == 1 and len(got["CUT_INNER"]) == 1
    assert got["CUT_INNER"][0].area == pytest.approx(math.pi * 100, rel=1e-3)  # ezdxf flattens via Béziers


def test_kerf_offset_moves_tool_path_away_from_material(tmp_path: Path) -> None:
    part = square_part()
    k = 0.45
    path = tmp_path / "sq_kerf_mm.dxf"
    write_part_dxf(path, part, kerf_offset_mm=k)
    c = read_dxf(path)
    (outer,) = [x for x in c.contours if x.layer == "CUT_OUTER"]
    (hole,) = [x for x in c.contours if x.layer == "CUT_INNER"]
    assert hole.circle[2] == pytest.approx(10.0 - k)
    # exact offset of a square: edges out by k, corners rounded with radius k
    assert outer.polygon.area == pytest.approx(60 * 60 + 4 * 60 * k + math.pi * k**2, rel=1e-5)
    # an L bracket: the concave fillet shrinks to r - k, the cut-out part stays nominal
    lb = bracket_part()
    write_part_dxf(tmp_path / "lb_kerf_mm.dxf", lb, kerf_offset_mm=0.3)
    (o,) = read_dxf(tmp_path / "lb_kerf_mm.dxf").contours
    assert concave_corner_radii(o.xyb) == pytest.approx([0.7], rel=1e-3)
    nominal = o.polygon.buffer(-0.3, quad_segs=64)
    assert nominal.area == pytest.approx(lb.area_mm2, rel=1e-3)


def test_fillet_that_does_not_fit_names_the_part() -> None:
    notch = box(0, 0, 20, 10).difference(Polygon([(9.8, 10), (10.2, 10), (10, 5)]))  # 0.4 mm wide V
    part = FlatPart(part_id="BAD1", outline=notch, inside_radius_mm=0.5, quantity=1)
    with pytest.raises(GeometryError, match="BAD1"):
        part.bulge_rings()


def test_round_hole_outside_material_is_rejected() -> None:
    with pytest.raises(GeometryError, match="RH01"):
        FlatPart(part_id="RH01", outline=box(0, 0, 10, 10), round_holes=np.array([[9.0, 5.0, 2.0]]),
                 inside_radius_mm=0.5, quantity=1)


def test_sheet_file(tmp_path: Path) -> None:
    rib, sq = rib_part(quantity=2), square_part(quantity=2)
    sheet = SheetLayout(
        sheet_index=0, width_mm=400, height_mm=300, margin_mm=10, spacing_mm=3, backend="manual",
        utilisation=0.0,
        placements=(
            Placement(part_id="RB01", instance_index=0, rotation_deg=0.0, dx_mm=20, dy_mm=60),
            Placement(part_id="RB01", instance_index=1, rotation_deg=180.0, dx_mm=230, dy_mm=120),
            Placement(part_id="SQ01", instance_index=0, rotation_deg=90.0, dx_mm=300, dy_mm=150),
            Placement(part_id="SQ01", instance_index=1, rotation_deg=0.0, dx_mm=320, dy_mm=200),
        ),
    )
    path = tmp_path / "sheet-01_mm.dxf"
    write_sheet_dxf(path, sheet, {"RB01": rib, "SQ01": sq})
    instances = [rib, rib, sq, sq]
    polys = check_ezdxf(path, instances, min_radius_mm=0.5)
    assert len(polys) == 4  # outline count = total quantity
    for i in range(4):
        for j in range(i + 1, 4):
            assert not polys[i].intersects(polys[j])
    c = read_dxf(path)
    assert len(c.sheet_outlines) == 1 and c.sheet_outlines[0].area == pytest.approx(400 * 300)
    assert all(c.sheet_outlines[0].contains(p) for p in polys)
    assert sorted(lab[0] for lab in c.labels) == ["RB01", "RB01", "SQ01", "SQ01"]
    total = 2 * rib.area_mm2 + 2 * sq.area_mm2
    assert sum(p.area for p in polys) == pytest.approx(total, rel=AREA_RTOL)
    check_pyogrio(path, total, sum(p.n_cutouts + 1 for p in instances))


_DETERMINISM_SCRIPT = """
import sys
from fabrication_samples import rib_part, square_part
from fabgen.io.dxf import write_part_dxf, write_sheet_dxf
from fabgen.nest import nest_parts
parts = [rib_part(quantity=2), square_part(quantity=3)]
write_part_dxf(sys.argv[1] + "/rib_mm.dxf", parts[0], kerf_offset_mm=0.45)
(sheet,) = nest_parts(parts, sheet_width_mm=500, sheet_height_mm=300, spacing_mm=3, margin_mm=10)
write_sheet_dxf(sys.argv[1] + "/sheet_mm.dxf", sheet, {{p.part_id: p for p in parts}})
"""


def test_byte_identical_across_hash_seeds(tmp_path: Path) -> None:
    script = _DETERMINISM_SCRIPT.replace("{{", "{").replace("}}", "}")
    tests = str(Path(__file__).resolve().parents[1])
    digests = []
    for seed in ("1", "4242"):
        out = tmp_path / seed
        out.mkdir()
        env = dict(os.environ, PYTHONHASHSEED=seed, PYTHONPATH=tests)
        subprocess.run([sys.executable, "-c", script, str(out)], check=True, env=env, cwd=tmp_path)
        digests.append({f: hashlib.sha256((out / f).read_bytes()).hexdigest() for f in ("rib_mm.dxf", "sheet_mm.dxf")})
    assert digests[0] == digests[1]
