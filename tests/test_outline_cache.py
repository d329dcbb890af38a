"""Instances that read the same joint inputs share one outline (parts.outline.outline_key): the
shared outline must be exactly what each instance's own computation gives."""

import pytest

from fabgen.joints import build_joints
from fabgen.parts.outline import outline_key, part_outline
from fabgen.parts.planes import decompose


@pytest.mark.parametrize("template", ["dmw-2017", "dat-naca4415"])
def test_every_instance_sharing_a_key_has_that_outline(template, tmp_path):
    from conftest import short_template

    from fabgen.pipeline import wing_from_spec
    from fabgen.spec import load_spec

    wing = wing_from_spec(load_spec(short_template(template, tmp_path, cells=3)))
    joints = build_joints(wing, decompose(wing))
    first: dict[bytes, int] = {}
    shared = 0
    for k in range(len(joints.instances)):
        key = outline_key(k, joints, wing)
        if key not in first:
            first[key] = k
            continue
        shared += 1
        mine = part_outline(k, joints, wing, joints.names[k])
        theirs = part_outline(first[key], joints, wing, joints.names[first[key]])
        assert mine.polygon.equals_exact(theirs.polygon, 0.0), joints.names[k]
        assert (mine.round_holes == theirs.round_holes).all(), joints.names[k]
    assert shared > 0  # the ribs of a rectangular wing share their outline
