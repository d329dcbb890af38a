"""The waterjet cut-time estimate slows on tight arcs (issue 25: a tie hole is not cut at the
straight feed)."""

import math

import numpy as np
import pytest

from fabgen.bom import bulge_segments_mm, feed_time_s
from fabgen.spec import MachineSpec


def test_straights_at_the_feed_and_tight_arcs_slower():
    m = MachineSpec()
    assert feed_time_s(np.array([100.0]), np.array([np.inf]), m) == pytest.approx(
        100.0 / m.cut_speed_mm_min * 60.0)
    r = m.slow_arc_radius_mm / 2  # half the radius: half the feed
    arc = 2 * math.pi * r
    assert feed_time_s(np.array([arc]), np.array([r]), m) == pytest.approx(
        2 * arc / m.cut_speed_mm_min * 60.0)
    tiny = 0.01 * m.slow_arc_radius_mm  # never slower than the floor
    assert feed_time_s(np.array([1.0]), np.array([tiny]), m) == pytest.approx(
        5 * 1.0 / m.cut_speed_mm_min * 60.0)


def test_bulge_segments_are_true_arcs():
    # a 10 x 10 square with one side a half circle bulging out (bulge 1: 180 deg)
    ring = np.array([[0, 0, 0], [10, 0, 1], [10, 10, 0], [0, 10, 0]], dtype=float)
    length, radius = bulge_segments_mm(ring)
    assert length == pytest.approx([10, 5 * math.pi, 10, 10])
    assert radius[1] == pytest.approx(5.0) and np.isinf(radius[[0, 2, 3]]).all()


def test_the_paper_wing_takes_longer_than_its_length_at_the_feed(generated):
    import json

    out = generated("dmw-2017").output_dir
    totals = json.loads((out / "bom.json").read_text())["totals"]
    m = MachineSpec()
    straight = totals["waterjet_cut_length_mm"] / m.cut_speed_mm_min * 60.0
    feed = totals["waterjet_cut_time_s"] - totals["waterjet_pierces"] * m.pierce_time_s
    assert 1.2 * straight < feed < 5 * straight  # fillets and tie holes are slow
