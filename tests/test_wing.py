"""The conformal wing lattice: inside the section, top/bottom nodes on the inset surfaces."""

from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import Point

from fabgen.airfoil import naca4
from fabgen.errors import SpecError
from fabgen.lattice import Family
from fabgen.spec import load_spec, parse_spec
from fabgen.pipeline import wing_from_spec

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"


@pytest.fixture(scope="module", params=sorted(TEMPLATES.glob("*.toml")), ids=lambda p: p.stem)
def wing(request):
    return wing_from_spec(load_spec(request.param))


def test_struts_stay_inside_the_section(wing):
    lat = wing.lattice
    section = wing.inset.polygon().buffer(1e-6)
    t = np.linspace(0, 1, 11)
    a, b = lat.nodes[lat.struts[:, 0]], lat.nodes[lat.struts[:, 1]]
    pts = a[:, None, :] + (b - a)[:, None, :] * t[None, :, None]  # (s, 11, 3)
    xz = pts[..., [0, 2]].reshape(-1, 2)
    inside = shapely.contains_xy(section, xz[:, 0], xz[:, 1])
    assert inside.all(), f"{(~inside).sum()} strut points outside the section"
    y = pts[..., 1]
    assert y.min() >= 0 and y.max() <= wing.grid.span_mm + 1e-9


def test_top_and_bottom_nodes_lie_on_the_inset_surfaces(wing):
    lat, grid = wing.lattice, wing.grid
    w = lat.node_grid[:, 2]
    n = wing.grid.n_layers
    top, bottom, mid = w == 4 * n, w == 0, w == 2 * n
    x = lat.nodes[:, 0]
    assert np.allclose(lat.nodes[top, 2], wing.inset.z_upper(x[top]), atol=1e-9)
    assert np.allclose(lat.nodes[bottom, 2], wing.inset.z_lower(x[bottom]), atol=1e-9)
    assert np.allclose(lat.nodes[mid, 2], grid.z_mid_mm)
    # the inset surface is the airfoil offset inward: distance to the outline = the inset
    outline = wing.airfoil.polygon().exterior
    d = shapely.distance(outline, shapely.points(lat.nodes[top | bottom][:, [0, 2]]))
    assert np.allclose(d, wing.spec.surface_inset_mm, atol=0.02)


def test_default_wing_counts_and_layout():
    wing = wing_from_spec(load_spec(TEMPLATES / "dmw-2017.toml"))
    g, lat = wing.grid, wing.lattice
    assert (g.n_chord, g.n_span) == (5, 22)
    assert g.tube_axis_x_mm == pytest.approx(0.3 * 304.8)
    # 12 struts per cell, minus the spar column's stringer (4) and spar (4) struts per cell
    assert lat.n_struts == 12 * 5 * 22 - 8 * 22
    # top nodes of the regular cells sit at the analytic NACA surface minus the inset
    foil = naca4("0012", chord_mm=304.8, points_per_side=2001)
    top = lat.node_grid[:, 2] == 4
    xs = lat.nodes[top, 0]
    z_exact = np.array([foil.polygon().buffer(-wing.spec.surface_inset_mm, quad_segs=64)
                        .exterior.intersection(shapely.LineString([(x, 0), (x, 50)])).y for x in xs[:5]])
    assert np.allclose(lat.nodes[top][:5, 2], z_exact, atol=0.01)


def test_torque_tube_axis_is_clear_of_lattice():
    wing = wing_from_spec(load_spec(TEMPLATES / "dmw-2017.toml"))
    lat, g, tube = wing.lattice, wing.grid, wing.spec.torque_tube
    r_clear = tube.outer_diameter_mm / 2 + tube.clearance_mm + wing.spec.structure.strut_width_mm / 2
    # distance from the axis (a spanwise line) to every strut, in 3D
    a, b = lat.nodes[lat.struts[:, 0]], lat.nodes[lat.struts[:, 1]]
    t = np.linspace(0, 1, 41)
    pts = a[:, None, :] + (b - a)[:, None, :] * t[None, :, None]
    d = np.hypot(pts[..., 0] - g.tube_axis_x_mm, pts[..., 2] - g.z_mid_mm)
    assert d.min() > r_clear
    assert not np.any((lat.strut_family == Family.STRINGER)
                      & (np.abs(a[:, 0] - g.tube_axis_x_mm) < 1e-6))


def test_regions_place_a_second_cell_type():
    spec = parse_spec({"wing": {"half_span_cells": 6},
                       "lattice": {"regions": [{"cell": "kelvin", "chord_cells": [3, 5],
                                                "span_cells": [2, 4]}]}})
    wing = wing_from_spec(spec)
    lat = wing.lattice
    kel = lat.cell_types.index("kelvin")
    cells = lat.cells[lat.cell_type == kel]
    assert sorted(map(tuple, cells[:, :2].tolist())) == [(3, 2), (3, 3), (4, 2), (4, 3)]
    # the Kelvin cells are joined to the cuboct ones (fabgen.lattice.interface): one piece
    from fabgen.lattice.interface import component_count

    assert component_count(lat) == 1
    assert np.any(lat.strut_family == Family.NONE)
    with pytest.raises(SpecError, match="chord_cells = \\[3, 9\\]: end must be <= 5"):
        wing_from_spec(parse_spec({"wing": {"half_span_cells": 6}, "lattice": {"regions": [
            {"cell": "kelvin", "chord_cells": [3, 9], "span_cells": [0, 1]}]}}))
    with pytest.raises(SpecError, match="must not include the torque-tube column"):
        wing_from_spec(parse_spec({"wing": {"half_span_cells": 6}, "lattice": {"regions": [
            {"cell": "kelvin", "chord_cells": [0, 3], "span_cells": [0, 1]}]}}))


def test_too_thin_section_is_a_spec_error():
    with pytest.raises(SpecError, match="too thin for 1 cell layer"):
        wing_from_spec(parse_spec({"wing": {"half_span_cells": 2, "chord_mm": 100},
                               "lattice": {"pitch_mm": 30}, "torque_tube": {"enabled": False}}))
