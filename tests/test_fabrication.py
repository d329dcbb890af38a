"""The wing's waterjet parts, read back from the written DXF files (ezdxf and GDAL)."""

from pathlib import Path

import numpy as np
import pytest
import shapely
import shapely.affinity
from shapely.geometry import Polygon

from fabgen.io.dxf_read import assemble_parts, concave_corner_radii, read_dxf
from fabgen.stages.output import Stage
from fabgen.stages.waterjet import write_waterjet
from fabgen.parts.catalog import build_catalog
from fabgen.joints import JointSizes
from fabgen.parts.planes import Kind
from fabgen.spec import load_spec
from fabgen.pipeline import wing_from_spec

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"


@pytest.fixture(scope="module", params=["dmw-2017", "dat-naca4415"])
def made(request, generated):
    """(wing, catalog, waterjet result, output folder) of the shared run of the template."""
    result = generated(request.param)
    return result.checked.wing, result.checked.catalog, result.waterjet, result.output_dir


def test_every_part_dxf_reads_back_equal(made):
    wing, catalog, fab, root = made
    r_min = wing.spec.machine.min_inside_radius_mm
    for p in catalog.types:
        path = root / "parts" / f"{p.part_id}_mm.dxf"
        dxf = read_dxf(path)
        assert dxf.insunits == 4 and dxf.dxfversion == "AC1015" and dxf.audit_errors == 0
        assert all(c.closed for c in dxf.contours)
        n_inner = len(p.flat.outline.interiors) + len(p.flat.round_holes)
        assert len(dxf.contours) == n_inner + 1
        (poly,) = assemble_parts(dxf)
        source = p.flat.cut_polygon()
        assert abs(poly.area - source.area) / source.area < 5e-4
        assert len(poly.interiors) == n_inner
        for c in dxf.contours:
            if c.circle is None:
                # polyline turns under ~5 deg (curved caps) need no fillet (the writer skips them)
                radii = concave_corner_radii(c.xyb, angle_tol_rad=0.1)
                assert len(radii) == 0 or radii.min() >= r_min - 1e-6, p.part_id


def test_pyogrio_reads_the_same_parts(made):
    from pyogrio.raw import read

    wing, catalog, fab, root = made
    for p in catalog.types[:4]:
        meta, fids, wkb, (layers,) = read(root / "parts" / f"{p.part_id}_mm.dxf",
                                          columns=["Layer"])
        geoms = shapely.from_wkb(wkb)
        rings = [Polygon(g.coords) if g.geom_type == "LineString" else g for g, l in zip(geoms, layers)
                 if l in ("CUT_OUTER", "CUT_INNER")]
        outer = [r for r, l in zip(rings, [l for l in layers if l in ("CUT_OUTER", "CUT_INNER")])
                 if l == "CUT_OUTER"]
        inner = [r for r, l in zip(rings, [l for l in layers if l in ("CUT_OUTER", "CUT_INNER")])
                 if l == "CUT_INNER"]
        area = outer[0].area - sum(r.area for r in inner)
        assert abs(area - p.flat.area_mm2) / p.flat.area_mm2 < 5e-4


def test_sheets_hold_every_instance_without_overlap(made):
    wing, catalog, fab, root = made
    # the lattice's parts and the tip cap, cut with them
    total = sum(p.flat.quantity for p in catalog.types) + int(wing.spec.torque_tube.enabled)
    placed = 0
    for s in fab.sheets:
        dxf = read_dxf(root / "sheets" / f"sheet-{s.sheet_index + 1:02d}_mm.dxf")
        parts = assemble_parts(dxf)
        placed += len(parts)
        (sheet,) = dxf.sheet_outlines
        inner = sheet.buffer(-wing.spec.machine.sheet_margin_mm + 1e-3)
        assert shapely.contains(inner, parts).all()
        # every pair closer than the spacing (found by a tree, then measured exactly): none
        gap = wing.spec.machine.part_spacing_mm - 1e-3
        i, j = shapely.STRtree(parts).query(parts, predicate="dwithin", distance=gap)
        close = i < j
        assert not close.any(), [(int(a), int(b), parts[a].distance(parts[b]))
                                 for a, b in zip(i[close], j[close])][:5]
    assert placed == total


def test_decomposition_covers_every_strut_once(made):
    wing, catalog, fab, root = made
    assert np.all(catalog.strut_part >= 0)
    counts = np.zeros(wing.lattice.n_struts, dtype=int)
    for p in catalog.types:
        for inst in p.instances:
            counts[inst.struts] += 1
    assert np.all(counts == 1)
    # every strut of an instance lies in its plane and inside the cut material
    for p in catalog.types:
        inst = p.instances[0]
        ends = wing.lattice.nodes[wing.lattice.struts[inst.struts]].reshape(-1, 3)
        off = (ends - inst.frame.origin) @ inst.frame.normal
        assert np.abs(off).max() < 1e-9
        uv = inst.frame.to_part(ends).reshape(-1, 2, 2)
        mid = uv.mean(axis=1)
        assert shapely.contains_xy(p.flat.cut_polygon(), mid[:, 0], mid[:, 1]).all(), p.part_id


# The crossings' slots (width, roots, depths) and the material overlap at each crossing are
# measured on the written DXFs in tests/test_written_geometry.py.


def test_outline_mass_exceeds_strut_mass(made):
    wing, catalog, fab, root = made
    lat = wing.lattice
    s = wing.spec.structure
    struts_g = lat.strut_lengths().sum() * s.strut_width_mm * s.sheet_thickness_mm \
        * wing.spec.material.density_kg_m3 * 1e-6
    assert fab.outline_mass_g >= 0.95 * struts_g


def _etch(path):
    import ezdxf

    return [np.array(e.get_points("xy")) for e in ezdxf.readfile(path).modelspace()
            if e.dxf.layer == "ETCH"]


def test_every_part_carries_its_id_etched_inside_its_material(made, tmp_path):
    """Read back from parts/*.dxf: each type's id in single strokes on ETCH (ACI 3, open
    polylines), every stroke inside the part with the mark's margin; each sheet carries one mark
    per instance; `machine.etch_ids = false` leaves the layer out."""
    import json

    import ezdxf

    from fabgen.io.dxf import write_part_dxf
    from fabgen.parts.stroke_font import GLYPHS, text_size
    from fabgen.parts.marks import MARK_MARGIN_MM

    wing, catalog, fab, root = made
    rec = {t["id"]: t["mark"] for t in json.loads((root / "parts.json").read_text())["types"]}
    for p in catalog.types:
        path = root / "parts" / f"{p.part_id}_mm.dxf"
        doc = ezdxf.readfile(path)
        etch = [e for e in doc.modelspace() if e.dxf.layer == "ETCH"]
        assert rec[p.part_id]["etched"] is True, p.part_id  # every template part has room
        strokes = [np.array(e.get_points("xy")) for e in etch]
        assert len(strokes) == sum(len(GLYPHS[c]) for c in p.part_id)
        assert all(e.dxf.color == 3 and not e.closed for e in etch)
        assert doc.layers.get("ETCH").color == 3
        material = p.flat.cut_polygon(0.01)
        pts = np.vstack(strokes)
        d = shapely.distance(shapely.points(pts), material.boundary)
        assert shapely.contains_xy(material, pts[:, 0], pts[:, 1]).all(), p.part_id
        assert d.min() >= MARK_MARGIN_MM - 1e-3, p.part_id
        w, h = text_size(p.part_id, rec[p.part_id]["height_mm"])
        x, y = rec[p.part_id]["at_mm"]
        ink = np.sort(np.ptp(pts, axis=0))  # within the mark's box, its full height
        assert ink[0] == pytest.approx(h, abs=2e-3) and ink[1] <= w + 2e-3
        assert np.abs(pts - [x, y]).max() <= max(w, h) / 2 + 2e-3
    for s in fab.sheets:
        n = len(_etch(root / "sheets" / f"sheet-{s.sheet_index + 1:02d}_mm.dxf"))
        assert n == sum(sum(len(GLYPHS[c]) for c in pl.part_id) for pl in s.placements)
    p = catalog.types[0]
    write_part_dxf(tmp_path / "plain.dxf", p.flat, etch=False)
    assert _etch(tmp_path / "plain.dxf") == []
