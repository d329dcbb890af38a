"""Airfoil generation, queries and .dat round trips."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fabgen.airfoil import naca4
from fabgen.errors import InputFileError
from fabgen.io.airfoil_dat import read_dat, write_dat

# Abbott & von Doenhoff, "Theory of Wing Sections", App. I: NACA 0012 ordinates [% chord]
NACA0012_X = np.array([0, 1.25, 2.5, 5, 7.5, 10, 15, 20, 25, 30, 40, 50, 60, 70, 80, 90, 95, 100])
NACA0012_Y = np.array([0, 1.894, 2.615, 3.555, 4.200, 4.683, 5.345, 5.737, 5.941, 6.002, 5.803,
                       5.294, 4.563, 3.664, 2.623, 1.448, 0.807, 0.126])
# NACA 2412 upper/lower ordinates at the same stations (2 decimals in the table)
NACA2412_X = np.array([1.25, 2.5, 5, 7.5, 10, 15, 20, 25, 30, 40, 50, 60, 70, 80, 90, 95])
NACA2412_YU = np.array([2.15, 2.99, 4.13, 4.96, 5.63, 6.61, 7.26, 7.67, 7.88, 7.80, 7.24, 6.36,
                        5.18, 3.75, 2.08, 1.14])
NACA2412_YL = np.array([-1.65, -2.27, -3.01, -3.46, -3.75, -4.10, -4.23, -4.22, -4.12, -3.80,
                        -3.34, -2.76, -2.14, -1.50, -0.82, -0.48])


def test_naca0012_against_published_ordinates():
    foil = naca4("0012", points_per_side=801, closed_te=False)
    x = NACA0012_X / 100
    assert np.abs(foil.z_upper(x) - NACA0012_Y / 100).max() < 1e-5  # table has 3 decimals in %
    assert np.abs(foil.z_lower(x) + NACA0012_Y / 100).max() < 1e-5


def test_naca2412_against_published_ordinates():
    foil = naca4("2412", points_per_side=801, closed_te=False)
    x = NACA2412_X / 100
    assert np.abs(foil.z_upper(x) - NACA2412_YU / 100).max() < 2e-4
    assert np.abs(foil.z_lower(x) - NACA2412_YL / 100).max() < 2e-4
    assert foil.camber(0.4) == pytest.approx(0.02, abs=1e-4)


def test_closed_trailing_edge_and_queries():
    foil = naca4("0012", chord_mm=304.8)
    assert foil.z_upper(304.8) == pytest.approx(0, abs=1e-9)
    x, t = foil.max_thickness()
    assert t == pytest.approx(0.12 * 304.8, rel=2e-3)  # 36.6 mm: the paper's spar area
    assert x == pytest.approx(0.3 * 304.8, abs=2.0)
    assert foil.thickness(-1.0) == 0.0
    # arc length of the upper surface exceeds the chord but not by much for a thin section
    assert 304.8 < foil.arc_length_at("upper", 304.8) < 304.8 * 1.02


def test_inset_is_inside_and_offset_by_distance():
    foil = naca4("0012", chord_mm=300)
    inner = foil.inset(1.0)
    poly, ipoly = foil.polygon(), inner.polygon()
    assert poly.contains(ipoly)
    assert poly.exterior.distance(ipoly.exterior) == pytest.approx(1.0, abs=0.02)
    xs = np.linspace(50, 250, 9)
    assert np.all(inner.thickness(xs) < foil.thickness(xs) - 1.9)


@settings(max_examples=40, deadline=None)
@given(m=st.integers(0, 9), p=st.integers(1, 9), t=st.integers(6, 30))
def test_naca_sections_are_closed_valid_polygons(m, p, t):
    foil = naca4(f"{m}{p}{t:02d}", chord_mm=100, points_per_side=61)
    poly = foil.polygon()
    assert poly.is_valid and poly.area > 0
    assert np.allclose(foil.outline[0], foil.outline[-1], atol=1e-9)  # closed TE
    assert np.all(foil.thickness(np.linspace(1, 99, 50)) > 0)


@pytest.mark.parametrize("fmt", ["selig", "lednicer"])
def test_dat_round_trip(tmp_path, fmt):
    foil = naca4("4415", points_per_side=81)
    path = tmp_path / f"foil-{fmt}.dat"
    write_dat(path, foil, fmt=fmt)
    back = read_dat(path)
    assert back.name == "NACA 4415"
    xs = np.linspace(0.01, 0.99, 40)
    # read_dat rescales to the true leading edge; compare the shapes at unit chord
    ref = foil.scaled(1.0)
    assert np.abs(back.z_upper(xs) - ref.z_upper(xs)).max() < 1e-7
    assert np.abs(back.z_lower(xs) - ref.z_lower(xs)).max() < 1e-7


def test_malformed_dat_names_the_line(tmp_path):
    path = tmp_path / "bad.dat"
    path.write_text("BAD\n1.0 0.0\n0.5 0.06\n0.0 zero\n0.5 -0.06\n1.0 0.0\n")
    with pytest.raises(InputFileError, match="bad.dat line 4: expected two numbers"):
        read_dat(path)
