"""The fast paths of the DXF writer give ezdxf's own results: header extents from the written
geometry equal ezdxf's full bounding-box pass, and the vectorised fillets equal the corner-by-corner
construction."""

from __future__ import annotations

import math
from pathlib import Path

import ezdxf
import numpy as np
import pytest
from ezdxf import bbox
from fabrication_samples import all_sample_parts, bracket_part, rib_part, square_part
from shapely.geometry import Polygon

import fabgen.io.dxf as dxf
from fabgen.nest import nest_parts
from fabgen.parts.flat import FlatPart


def _header_extents(path: Path):
    doc = ezdxf.readfile(path)
    return doc.header["$EXTMIN"], doc.header["$EXTMAX"], doc.modelspace()


@pytest.mark.parametrize("kerf", [0.0, 0.45])
def test_part_extents_equal_ezdxf_full_pass(tmp_path: Path, monkeypatch, kerf: float) -> None:
    monkeypatch.setattr(dxf, "CHECK_EXTENTS", True)  # _save compares with bbox.extents(msp)
    for part in all_sample_parts():
        path = tmp_path / f"{part.part_id}_{kerf}.dxf"
        dxf.write_part_dxf(path, part, kerf_offset_mm=kerf)
        lo, hi, msp = _header_extents(path)
        full = bbox.extents(msp, fast=True)  # on the file as read back, too
        assert [*lo, *hi] == pytest.approx([*full.extmin, *full.extmax], abs=1e-9)


def test_extents_when_an_arc_or_label_is_outermost(tmp_path: Path, monkeypatch) -> None:
    """A circle-like outline (every extreme on an arc) and a tiny part whose label sticks out."""
    monkeypatch.setattr(dxf, "CHECK_EXTENTS", True)
    t = np.linspace(0, 2 * math.pi, 7)[:-1]
    hexagon = Polygon(np.column_stack([20 * np.cos(t), 20 * np.sin(t)]))
    parts = [FlatPart(part_id="HX01", outline=hexagon, inside_radius_mm=0.5, quantity=1),
             FlatPart(part_id="TINY-LABEL-PART", outline=Polygon([(0, 0), (3, 0), (3, 1), (0, 1)]),
                      inside_radius_mm=0.5, quantity=1)]
    for part in parts:
        for kerf in (0.0, 2.0):
            dxf.write_part_dxf(tmp_path / f"{part.part_id}_{kerf}.dxf", part, kerf_offset_mm=kerf)


@pytest.mark.parametrize("kerf", [0.0, 0.45])
def test_sheet_extents_equal_ezdxf_full_pass(tmp_path: Path, monkeypatch, kerf: float) -> None:
    monkeypatch.setattr(dxf, "CHECK_EXTENTS", True)
    parts = [rib_part(quantity=4), square_part(quantity=3), bracket_part(quantity=5)]
    by_id = {p.part_id: p for p in parts}
    for margin in (10.0, 0.0):  # with no margin, kerf arcs reach past the sheet edge
        sheets = nest_parts(parts, sheet_width_mm=600.0, sheet_height_mm=300.0, spacing_mm=3.0,
                            margin_mm=margin, backend="rectpack")
        for s in sheets:
            dxf.write_sheet_dxf(tmp_path / f"s{s.sheet_index}_{margin}.dxf", s, by_id, kerf_offset_mm=kerf)


def _fillet_reference(pts, geo, k):
    """The corner-by-corner construction the vectorised kernel replaced (test oracle)."""
    from fabgen.parts.flat import MERGE_MM, NEGLIGIBLE_ARC_MM

    _, d, d_in, turn, concave, half_tan, r_vertex = geo
    right = np.column_stack([d[:, 1], -d[:, 0]])
    right_in = np.roll(right, 1, axis=0)
    out = []
    for i in range(len(pts)):
        p = pts[i]
        a_turn = abs(turn[i])
        if concave[i]:
            rho = r_vertex[i] - k
            q = p + k * right_in[i] - d_in[i] * (k * half_tan[i])
            if rho <= MERGE_MM or rho * (1.0 / math.cos(a_turn / 2.0) - 1.0) < NEGLIGIBLE_ARC_MM:
                out.append((q[0], q[1], 0.0))
                continue
            a = q - d_in[i] * (rho * half_tan[i])
            b = q + d[i] * (rho * half_tan[i])
            out.append((a[0], a[1], -math.tan(abs(turn[i]) / 4.0)))
            out.append((b[0], b[1], 0.0))
        elif k > 0.0 and k * (1.0 / math.cos(a_turn / 2.0) - 1.0) < NEGLIGIBLE_ARC_MM:
            q = p + k * (right_in[i] + right[i]) / (1.0 + math.cos(a_turn))
            out.append((q[0], q[1], 0.0))
        elif k > 0.0:
            a = p + k * right_in[i]
            b = p + k * right[i]
            out.append((a[0], a[1], math.tan(turn[i] / 4.0)))
            out.append((b[0], b[1], 0.0))
        else:
            out.append((p[0], p[1], 0.0))
    return np.array(out, dtype=np.float64)


@pytest.mark.parametrize("kerf", [0.0, 0.3, 0.45])
def test_vectorised_corners_equal_the_loop_bit_for_bit(kerf: float) -> None:
    from fabgen.parts.flat import _clean_ring, _corner_geometry, _corner_points

    for part in all_sample_parts():
        for ring in [part.outline.exterior, *part.outline.interiors]:
            pts = _clean_ring(np.asarray(ring.coords))
            geo = _corner_geometry(pts, part.inside_radius_mm, part.part_id)
            fast = _corner_points(pts, geo, kerf)
            assert fast.tobytes() == _fillet_reference(pts, geo, kerf).tobytes()


def test_derived_geometry_is_computed_once() -> None:
    part = rib_part()
    assert part.bulge_rings() is part.bulge_rings()
    assert part.footprint(0.02) is part.footprint(0.02)
    assert part.area_mm2 == part.area_mm2
    assert "_memo" not in repr(part)
