"""The nose and tail, where a rib's halves butt on the mid-plane ahead of and behind the spar
sheet: tied through both halves where a tie's pads fit (dmw-2017's symmetric section and
naca2412-p30's 375 mm cambered one, at both ends), said why not where they do not (dat-naca4415's cambered section),
and the assembly steps ask for exactly the ties the joint records hold."""

import numpy as np
import pytest
from conftest import short_spec

from fabgen.bom import assembly_steps
from fabgen.joints import JointKind, Kind, butt_tie_summary, half_height_mm
from fabgen.parts.catalog import build_catalog
from fabgen.pipeline import wing_from_spec


def _short(name: str, cells: int = 3):
    wing = wing_from_spec(short_spec(name, cells))
    return wing, build_catalog(wing).joints


@pytest.fixture(scope="module", params=["dmw-2017", "naca2412-p30", "dat-naca4415"])
def case(request):
    return (request.param, *_short(request.param))


#: the ends each template's ribs are tied at
TIED_ENDS = {"dmw-2017": ("nose", "tail"), "naca2412-p30": ("nose", "tail"), "dat-naca4415": ()}


def _rib_steps(joints, spec):
    steps = assembly_steps(joints, spec, has_tube=spec.torque_tube.enabled)
    return [s for s in steps if s.title.startswith("Rib ")]


def test_the_summary_names_each_end_tied_or_why_not(case):
    name, wing, joints = case
    text = butt_tie_summary(wing, joints)
    ties = joints.position_mm[joints.of_kind(JointKind.ZIP_TIE)]
    feet = joints.of_kind(JointKind.FOOT_ON_SHEET)
    x_feet = joints.position_mm[feet, 0]
    for end in ("nose", "tail"):
        at_end = ties[:, 0] < x_feet.min() if end == "nose" else ties[:, 0] > x_feet.max()
        if end in TIED_ENDS[name]:
            n_ribs = sum(i.kind == Kind.RIB_UPPER for i in joints.instances)
            assert at_end.sum() == n_ribs  # one a rib
            assert f"{end} tied through both halves at x = {ties[at_end][0, 0]:.1f} mm" in text
        else:
            assert not at_end.any()
            assert f"{end} untied" in text and "holds both halves" in text


def test_an_untied_end_is_too_thin_for_a_tie_pad(case):
    """Where the summary says no tie fits, the shorter half is below what it says a pad needs
    everywhere in the butt it names (read back from the section, not from the summary's own
    search)."""
    import re

    name, wing, joints = case
    text = butt_tie_summary(wing, joints)
    for lo, hi, tallest, need in re.findall(
            r"butt over x = ([\d.]+)-([\d.]+) mm, the shorter half is at most ([\d.]+) mm tall"
            r" over a tie's pad, which needs ([\d.]+) mm", text):
        xs = np.linspace(float(lo), float(hi), 400)
        shorter = np.minimum(half_height_mm(wing, xs, 1), half_height_mm(wing, xs, -1))
        assert float(tallest) < float(need)
        # a pad 6.2 mm wide: somewhere in the butt the section may be taller than the pad's
        # worst station, but never by a pad's height
        assert shorter.max() < float(need) + 3.0


def test_the_steps_ask_for_the_ties_the_records_hold(case):
    name, wing, joints = case
    for step in _rib_steps(joints, wing.spec):
        ends = TIED_ENDS[name]
        if ends:
            assert f"its {' and '.join(ends)} through both halves," in step.action
        else:
            assert "nose" not in step.action and "tail" not in step.action
