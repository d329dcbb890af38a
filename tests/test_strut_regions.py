"""Strut widths per region (``[[structure.strut_regions]]``, issue 30): the spec's checks, the
width of every lattice strut, and what a band of thinner struts does to the frame model, the
strut mass and the cut parts of the paper's wing."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fabgen.errors import SpecError
from fabgen.spec import parse_spec

TEMPLATE = Path(__file__).resolve().parents[1] / "templates" / "dmw-2017.toml"
#: the thin band of the tests: the outer half of dmw-2017's 22 cells, every strut 1.2 mm
THIN_MM = 1.2
BAND = {"chord_cells": [0, 5], "span_cells": [11, 22], "family": "all", "strut_width_mm": THIN_MM}


def dmw(regions=(), *, cells: int | None = None, **structure):
    """dmw-2017's spec with these strut regions (and half span in cells, structure fields)."""
    data = tomllib.loads(TEMPLATE.read_text())
    data["structure"].update(structure, strut_regions=list(regions))
    if cells is not None:
        data["wing"]["half_span_cells"] = cells
    return parse_spec(data, base_dir=TEMPLATE.parent)


def strut_cells(wing) -> tuple[np.ndarray, np.ndarray]:
    """(s,) chordwise column and spanwise cell of each strut, from its midpoint (independent of
    the lattice's owner records: a cuboct strut's midpoint lies inside its cell)."""
    lat, grid = wing.lattice, wing.grid
    mid = lat.nodes[lat.struts].mean(axis=1)
    return (np.floor((mid[:, 0] - grid.x0_mm) / grid.pitch_mm).astype(int),
            np.floor(mid[:, 1] / grid.pitch_mm).astype(int))


# ---------------------------------------------------------------------------------- the spec

@pytest.mark.parametrize("region,message", [
    ({**BAND, "chord_cells": [2, 1]},
     "structure.strut_regions[0].chord_cells = [2, 1]: must be [first, end) with 0 <= first < end"),
    ({**BAND, "span_cells": [3]},
     "structure.strut_regions[0].span_cells = [3]: must be [first, end) with 0 <= first < end"),
    ({**BAND, "span_cells": [11, 23]},
     "structure.strut_regions[0].span_cells = [11, 23]: end must be <= 22 (the half span in"
     " cells)"),
    ({k: v for k, v in BAND.items() if k != "strut_width_mm"},
     "structure.strut_regions[0].strut_width_mm: missing"),
    ({**BAND, "strut_width_mm": 0.8},
     "structure.strut_regions[0].strut_width_mm = 0.8: must be >= 1 mm (the machine's narrowest"
     " web: machine.min_web_mm = 1 mm, at least machine.kerf_mm = 0.9 mm)"),
    ({**BAND, "strut_width_mm": 0}, "structure.strut_regions[0].strut_width_mm = 0: must be > 0"),
    ({**BAND, "strut_width_mm": 60},
     "structure.strut_regions[0].strut_width_mm = 60: must be <= 50 mm"),
    ({**BAND, "strut_width_mm": 12},
     "structure.strut_regions[0].strut_width_mm = 12.0: must be <= pitch/4 = 9.05 mm"),
    ({**BAND, "family": "wing"},
     "structure.strut_regions[0].family = 'wing': must be one of 'all', 'rib', 'stringer',"
     " 'spar'"),
    ({**BAND, "width_mm": 1.2}, "structure.strut_regions[0].width_mm: unknown key"),
])
def test_a_bad_region_names_the_field_the_value_and_what_is_allowed(region, message):
    with pytest.raises(SpecError) as err:
        dmw([region])
    assert str(err.value).startswith(message)
    assert "\n" not in str(err.value)


def test_the_error_names_the_region_and_the_floor_follows_the_machine():
    with pytest.raises(SpecError, match=r"^structure.strut_regions\[1\].strut_width_mm = 1.2:"
                                        r" must be >= 1.3 mm \(.*machine.min_web_mm = 1.3 mm"):
        data = tomllib.loads(TEMPLATE.read_text())
        data["machine"]["min_web_mm"] = 1.3
        data["structure"]["strut_regions"] = [{**BAND, "strut_width_mm": 1.4}, BAND]
        parse_spec(data, base_dir=TEMPLATE.parent)


def test_a_region_past_the_chordwise_columns_is_refused_when_the_grid_is_known():
    from fabgen.pipeline import wing_from_spec

    with pytest.raises(SpecError, match=r"^structure.strut_regions\[0\].chord_cells = \[0, 6\]:"
                                        r" end must be <= 5 \(this section has 5 chordwise"):
        wing_from_spec(dmw([{**BAND, "span_cells": [1, 3], "chord_cells": [0, 6]}], cells=4))


def test_stringer_cap_width_is_checked_and_defaults_to_the_strut_width():
    from fabgen.lattice.cells import Family
    from fabgen.wing import cap_widths_mm, stringer_cap_width_mm

    with pytest.raises(SpecError, match=r"^structure.stringer_cap_width_mm = 0: must be > 0"):
        dmw(stringer_cap_width_mm=0)
    assert stringer_cap_width_mm(dmw()) == 1.524
    spec = dmw(stringer_cap_width_mm=1.1)
    family = np.array([Family.RIB, Family.STRINGER])
    assert cap_widths_mm(spec, family)[1] == 1.1


# ------------------------------------------------------------------ every strut's width

def test_strut_widths_follow_the_regions_cells_family_and_order():
    """Two overlapping regions on a 4-cell wing, against an oracle from the struts' own
    positions: the later region wins, a rib-family region sets the rib planes' struts only."""
    from fabgen.lattice.cells import Family
    from fabgen.pipeline import wing_from_spec
    from fabgen.wing import strut_widths_mm

    first = {"chord_cells": [0, 5], "span_cells": [1, 3], "strut_width_mm": 1.3}
    ribs = {"chord_cells": [1, 3], "span_cells": [2, 4], "family": "rib", "strut_width_mm": 1.1}
    spec = dmw([first, ribs], cells=4)
    wing = wing_from_spec(spec)
    lat, p = wing.lattice, wing.grid.pitch_mm
    col, cell = strut_cells(wing)
    y = lat.nodes[lat.struts][:, :, 1]
    in_rib_plane = np.all(np.abs(y - (cell[:, None] + 0.5) * p) < 1e-9, axis=1)
    want = np.full(lat.n_struts, 1.524)
    want[(cell >= 1) & (cell < 3)] = 1.3
    want[(col >= 1) & (col < 3) & (cell >= 2) & (cell < 4) & in_rib_plane] = 1.1
    got = strut_widths_mm(spec, lat)
    np.testing.assert_array_equal(got, want)
    assert not got.flags.writeable
    assert {1.524, 1.3, 1.1} == set(got.tolist())
    assert np.all(lat.strut_family[got == 1.1] == Family.RIB)
    np.testing.assert_array_equal(strut_widths_mm(dmw(cells=4), lat), 1.524)
    spar = dmw([{**first, "family": "spar"}], cells=4)
    thin = strut_widths_mm(spar, lat) == 1.3
    assert thin.any() and np.all(lat.strut_family[thin] == Family.SPAR)


# ------------------------------------------------- the paper's wing with a thin outer band

@pytest.fixture(scope="module")
def wings():
    """(nominal, thin band) dmw-2017 wings."""
    from fabgen.pipeline import wing_from_spec

    return wing_from_spec(dmw()), wing_from_spec(dmw([BAND]))


def test_frame_sections_and_strut_mass_follow_the_band(wings):
    """The band's struts are 1.2 mm wide in the frame (area, in-plane inertia), the rest and
    the caps as before; the strut mass drops by the band's length x 0.324 mm x t x rho
    (572 struts, 10.93 g of 102.79 g)."""
    from fabgen.analysis.frame import ElementKind, wing_frame

    nominal, thin = wings
    fn, ft = wing_frame(nominal), wing_frame(thin)
    lat = thin.lattice
    _, cell = strut_cells(thin)
    band = (cell >= 11) & (cell < 22)
    assert band.sum() == 572
    struts = np.flatnonzero(ft.kind == ElementKind.STRUT)
    np.testing.assert_array_equal(ft.element_strut[struts], np.arange(lat.n_struts))
    assert np.all(ft.element_strut[ft.kind != ElementKind.STRUT] == -1)
    t, w = 1.524e-3, 1.524e-3
    area = ft.model.area[struts]
    np.testing.assert_allclose(area[band], THIN_MM * 1e-3 * t, rtol=1e-12)
    np.testing.assert_allclose(area[~band], w * t, rtol=1e-12)
    np.testing.assert_allclose(ft.model.inertia_z[struts][band], t * (THIN_MM * 1e-3) ** 3 / 12,
                               rtol=1e-12)
    rest = ft.kind != ElementKind.STRUT
    np.testing.assert_array_equal(ft.model.area[rest], fn.model.area[rest])
    ends = lat.nodes[lat.struts]
    length = np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1)  # [mm]
    drop_kg = length[band].sum() * (1.524 - THIN_MM) * 1.524 * 1600.0 * 1e-9
    assert fn.strut_mass_kg - ft.strut_mass_kg == pytest.approx(drop_kg, rel=1e-9)
    assert drop_kg * 1e3 == pytest.approx(10.93, abs=0.01)


def test_the_review_takes_the_narrowest_strut_as_the_design_web():
    from fabgen.review import ReviewRules
    from fabgen.spec import spec_to_dict

    rules = ReviewRules.from_spec_dict(spec_to_dict(dmw([BAND]))).waterjet
    assert rules.design_web_mm == THIN_MM
    assert ReviewRules.from_spec_dict(spec_to_dict(dmw())).waterjet.design_web_mm == 1.5


@pytest.fixture(scope="module")
def thin_run(tmp_path_factory):
    """``fabgen generate`` (no pictures; about 15 s) on dmw-2017 with the thin band, in-process:
    (exit code, output folder)."""
    from fabgen.cli import main

    folder = tmp_path_factory.mktemp("strut-band")
    spec = folder / "dmw-2017-band.toml"
    spec.write_text(TEMPLATE.read_text() + "\n[[structure.strut_regions]]\nchord_cells = [0, 5]\n"
                    f"span_cells = [11, 22]\nfamily = \"all\"\nstrut_width_mm = {THIN_MM}\n")
    out = folder / "out"
    return main(["generate", str(spec), "-o", str(out), "--no-pictures", "--quiet"]), out


def _part_areas(folder: Path) -> dict[str, float]:
    """{part type id: area [mm^2]} of the written part DXF files, read back."""
    from fabgen.io.dxf_read import assemble_parts, read_dxf

    record = json.loads((folder / "parts.json").read_text())
    out = {}
    for t in record["types"]:
        (poly,) = assemble_parts(read_dxf(folder / t["file"]))
        out[t["id"]] = poly.area
    return out


def _type_of(folder: Path) -> dict[str, str]:
    """{part instance name: its type id} from parts.json."""
    record = json.loads((folder / "parts.json").read_text())
    return {i["name"]: t["id"] for t in record["types"] for i in t["instances"]}


def test_generate_on_the_band_exits_0_with_no_clash_and_no_review_error(thin_run):
    rc, out = thin_run
    assert rc == 0
    fit = json.loads((out / "fit.json").read_text())
    assert fit["ok"] and fit["clashes"] == 0 and fit["unseated_nodes"] == []
    review = json.loads((out / "review" / "review.json").read_text())
    assert [f for f in review["findings"] if f["severity"] == "error"] == []
    verify = json.loads((out / "verify.json").read_text())
    assert verify["passed"]
    assert verify["mass"]["struts_g"] == pytest.approx(102.79 - 10.93, abs=0.01)


def test_the_written_ribs_and_stringers_in_the_band_have_less_area(thin_run, generated):
    out, nominal = thin_run[1], generated("dmw-2017").output_dir
    thin, base = _part_areas(out), _part_areas(nominal)
    kind_thin, kind_base = _type_of(out), _type_of(nominal)
    for rib in ("RU@0", "RU@10"):  # outside the band: as before
        assert thin[kind_thin[rib]] == pytest.approx(base[kind_base[rib]], abs=0.05)
    plan = 10 * 25.6 * (1.524 - THIN_MM)  # a rib half's 10 struts, each 25.6 mm, narrower
    for rib in ("RU@11", "RU@21"):  # inside: less by most of that (the nodes' pads overlap)
        assert 0.3 * plan < base[kind_base[rib]] - thin[kind_thin[rib]] < plan
    for stringer in ("SU@0", "SU@2", "SU@3", "SU@4"):  # every stringer crosses the band
        assert thin[kind_thin[stringer]] < base[kind_base[stringer]] - 20.0


def test_the_narrowest_width_a_region_accepts_builds(tmp_path):
    """At the floor the spec allows (the machine's narrowest web, 1 mm for dmw-2017's sheet)
    the parts are made and the written files break no design rule."""
    from fabgen.pipeline import generate
    from fabgen.spec import min_region_strut_width_mm

    floor, _ = min_region_strut_width_mm(dmw())
    assert floor == 1.0
    # the outer half of a 4-cell cut: ribs, stringers and spar sheet in and out of the band
    band = {**BAND, "span_cells": [2, 4], "strut_width_mm": floor}
    result = generate(dmw([band], cells=4), tmp_path / "out", pictures=False, verify=False)
    assert result.checked.catalog is not None
    assert result.review.errors == ()
    assert result.checked.fit.ok
