"""The tip cap plate as a cut part (fabgen.parts.tip_cap), read back from the written DXF."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from fabgen.errors import SpecError
from fabgen.io.dxf_read import assemble_parts, read_dxf
from fabgen.parts.tip_cap import collar_bolt_circle_mm, tip_cap_part
from fabgen.pipeline import wing_from_spec
from fabgen.spec import parse_spec

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"


def test_the_tip_cap_is_cut_with_its_bore_and_collar_holes(generated):
    result = generated("dmw-2017")
    wing, root = result.checked.wing, result.output_dir
    tt = wing.spec.torque_tube
    dxf = read_dxf(root / "parts" / "TC1_mm.dxf")
    (poly,) = assemble_parts(dxf)
    circles = sorted((c.circle for c in dxf.contours if c.circle is not None), key=lambda c: c[0])
    assert len(circles) == 2
    (x0, z0, r0), (x1, z1, r1) = circles
    xt, zt = wing.grid.tube_axis_x_mm, wing.grid.z_mid_mm
    assert r0 == r1 == pytest.approx(tt.collar_bolt_hole_mm / 2, abs=1e-3)
    assert (x0 + x1) / 2 == pytest.approx(xt, abs=1e-3) and z0 == z1 == pytest.approx(zt, abs=1e-3)
    assert x1 - x0 == pytest.approx(collar_bolt_circle_mm(wing), abs=1e-3)
    # the bore: the tube's diameter and its bearing clearance
    bore = [r for r in poly.interiors if abs(np.mean(np.asarray(r.coords)[:, 0]) - xt) < 0.5
            and np.ptp(np.asarray(r.coords)[:, 0]) > 5]
    (ring,) = bore
    d = np.ptp(np.asarray(ring.coords)[:, 0])
    assert d == pytest.approx(tt.outer_diameter_mm + 2 * tt.clearance_mm, abs=0.01)
    # inside the section, and the 3-D wing's plate is the same part
    section = wing.airfoil.inset(wing.spec.skin.thickness_mm).polygon()
    assert section.buffer(0.01).contains(poly)
    cap = result.checked.model.solids[result.checked.model.names.index("tip_cap")]
    area = tip_cap_part(wing).area_mm2
    assert cap.volume() == pytest.approx(area * wing.spec.structure.sheet_thickness_mm, rel=1e-3)


def test_collar_holes_that_do_not_fit_are_refused_naming_the_field():
    data = tomllib.loads((TEMPLATES / "dmw-2017.toml").read_text())
    data["torque_tube"]["collar_bolt_circle_mm"] = 15.0  # holes in the tube's bore
    wing = wing_from_spec(parse_spec(data, base_dir=TEMPLATES))
    with pytest.raises(SpecError, match=r"torque_tube\.collar_bolt_circle_mm = 15"):
        tip_cap_part(wing)
