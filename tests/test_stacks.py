"""Tolerance stacks (issue 25): every fit at the extremes of the stock, the waterjet and the
laser; a spec whose parts would bind is refused naming the field; the skin's pin legs and detent
holes are drawn to clear at those extremes (read back from the written strips)."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from fabgen.errors import SpecError
from fabgen.spec import load_spec, parse_spec
from fabgen.stacks import check_stacks, tolerance_stacks

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"


def _spec(**sections):
    data = tomllib.loads((TEMPLATES / "dmw-2017.toml").read_text())
    for name, values in sections.items():
        data.setdefault(name, {}).update(values)
    return parse_spec(data, base_dir=TEMPLATES)


def test_default_stacks_clear_at_the_extremes():
    spec = load_spec(TEMPLATES / "dmw-2017.toml")
    by = {s.name: s for s in tolerance_stacks(spec)}
    tau = spec.machine.cut_tolerance_mm
    dt = spec.structure.sheet_thickness_tolerance_mm
    assert by["slot"].least_mm == pytest.approx(0.38 - dt - tau)  # 0.123 mm: slides
    assert by["pin legs"].least_mm >= -1e-9 and by["detent"].least_mm > 0
    # the seat cut open by 2 tau: the loop's clearance runs 0 .. 4 tau, never binding
    assert by["crossing loop"].least_mm == pytest.approx(0.0, abs=1e-12)
    assert by["crossing loop"].most_mm == pytest.approx(4 * tau) and by["crossing loop"].must_clear
    assert not any(s.binds for s in tolerance_stacks(spec))
    check_stacks(spec)


def test_a_slot_that_binds_at_the_extremes_is_refused_naming_the_field():
    with pytest.raises(SpecError, match=r"machine\.slot_clearance_mm = 0\.2.*binds"):
        check_stacks(_spec(machine={"slot_clearance_mm": 0.2}))
    with pytest.raises(SpecError, match=r"skin\.pin_leg_spacing_mm = 2\.3.*binds"):
        check_stacks(_spec(skin={"pin_leg_spacing_mm": 2.3}))


def test_written_strips_clear_the_thickest_rib(generated):
    """The leg holes of every pin site, read back from the strip files, leave the legs clear of
    a rib at the thick end of the stock with the holes at the laser's worst."""
    import ezdxf

    result = generated("dmw-2017")
    spec = result.checked.wing.spec
    t = spec.structure.sheet_thickness_mm
    dt = spec.structure.sheet_thickness_tolerance_mm
    d = spec.skin.pin_diameter_mm
    lt = spec.skin.laser_tolerance_mm
    out = result.output_dir
    pins = detents = 0
    for path in sorted((out / "skin").glob("strip-*_mm.dxf")):
        msp = ezdxf.readfile(path).modelspace()
        mid, across = [], []  # each hole's centre and size across the rib [mm]
        for e in msp.query('CIRCLE[layer=="PINHOLES"]'):
            mid.append((e.dxf.center.x, e.dxf.center.y))
            across.append(2 * e.dxf.radius)
        for e in msp.query('LWPOLYLINE[layer=="PINHOLES"]'):
            xy = np.array([p[:2] for p in e.get_points("xy")])
            mid.append(((xy[:, 0].min() + xy[:, 0].max()) / 2,
                        (xy[:, 1].min() + xy[:, 1].max()) / 2))
            across.append(np.ptp(xy[:, 1]))  # (a slot's round ends add nothing across)
        mid, across = np.array(mid).reshape(-1, 2), np.array(across)
        pin = across < 1.2 * d
        # pin holes in pairs across the rib (the same u): the legs' inner faces
        u = np.round(mid[pin, 0], 1)
        for uu in np.unique(u):
            v = np.sort(mid[pin][u == uu, 1])
            assert len(v) == 2, (path.name, uu)
            assert (v[1] - v[0]) - d - lt >= t + dt - 2e-3, (path.name, uu)  # 1 µm grid
            pins += 1
        # detent holes: the nub, at its thickest, and the laser's worst, clear all round
        for a in across[~pin]:
            assert a - lt >= t + dt - 1e-3, path.name
            detents += 1
    assert pins > 0 and detents > 0
