"""Stringer cells (``joints.stringer_cells``, the default): every stringer half is cut at the
interior rib planes into one building block per cell, as the paper builds rib by rib; each cell
ends under a rib's seat, the two cells meeting there share the crossing, and the wing still fits."""

import numpy as np
import pytest

from fabgen.joints import JointKind
from fabgen.model3d import fit_check
from fabgen.parts.catalog import build_catalog
from fabgen.parts.planes import Kind
from fabgen.pipeline import wing_from_spec


def _wing(tmp_path, cells: bool, n: int = 8):
    from conftest import short_template

    from fabgen.spec import load_spec

    tmp_path.mkdir(parents=True, exist_ok=True)
    path = short_template("dmw-2017", tmp_path, cells=n)
    text = path.read_text()
    line = f"stringer_cells = {'true' if cells else 'false'}"
    text = text.replace("[joints]", f"[joints]\n{line}", 1) if "[joints]" in text \
        else text + f"\n[joints]\n{line}\n"
    path.write_text(text)
    spec = load_spec(path)
    assert spec.joints.stringer_cells is cells
    return wing_from_spec(spec)


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cells")
    cells, whole = _wing(tmp / "a", True), _wing(tmp / "b", False)
    return (cells, build_catalog(cells)), (whole, build_catalog(whole))


STRINGERS = (Kind.STRINGER_UPPER, Kind.STRINGER_LOWER)


def test_each_half_is_cut_into_one_cell_per_rib_gap(both):
    (wing, catalog), (_, whole) = both
    ribs = wing.grid.rib_positions_mm()
    halves = {(i.kind, i.index) for i in whole.joints.instances if i.kind in STRINGERS}
    cells = [i for i in catalog.joints.instances if i.kind in STRINGERS]
    assert len(cells) == len(halves) * (len(ribs) - 1)
    # every strut of a half in exactly one of its cells, inside the cell's span
    lat = wing.lattice
    for kind, index in halves:
        mine = [c for c in cells if (c.kind, c.index) == (kind, index)]
        assert [c.piece for c in mine] == list(range(len(ribs) - 1))
        struts = np.concatenate([c.struts for c in mine])
        assert len(struts) == len(np.unique(struts))
        ref = next(i for i in whole.joints.instances if (i.kind, i.index) == (kind, index))
        assert set(struts.tolist()) == set(ref.struts.tolist())
        for c in mine:
            y = lat.nodes[lat.struts[c.struts]][:, :, 1]
            assert (y >= c.span_mm[0] - 1e-9).all() and (y <= c.span_mm[1] + 1e-9).all()
            assert c.span_mm[0] in (-np.inf, *ribs) and c.span_mm[1] in (*ribs, np.inf)


def test_cells_end_on_rib_planes_and_meet_under_the_rib(both):
    (wing, catalog), _ = both
    j = catalog.joints
    cross = j.of_kind(JointKind.SLOT_CROSSING)
    by_place: dict = {}
    for r in cross:
        by_place.setdefault(tuple(np.round(j.position_mm[r], 6)), []).append(int(j.parts[r, 1]))
    ribs = wing.grid.rib_positions_mm()
    for (x, y, z), cells in by_place.items():
        inner = ribs[0] + 1e-6 < y < ribs[-1] - 1e-6
        assert len(cells) == (2 if inner else 1), (x, y)
        if inner:  # one cell ends here, the next begins
            a, b = sorted(j.instances[c].piece for c in cells)
            assert b == a + 1
    # each cell's outline (in its plane, u = y) stays within its span
    for ptype in catalog.types:
        if ptype.kind not in STRINGERS:
            continue
        for inst, m in zip(ptype.instances, ptype.placements()):
            lo, hi = inst.span_mm
            u0, u1 = ptype.flat.outline.bounds[0::2]
            u = m[1, 0] * np.array([u0, u1]) + m[1, 3]  # the type's u -> the wing's y
            assert u.min() >= lo - 1e-6 and u.max() <= hi + 1e-6, inst


def test_the_cells_fit_and_the_interior_cells_share_types(both):
    (wing, catalog), (whole_wing, whole) = both
    fit = fit_check(wing, catalog)
    assert fit.ok, [f.message() for f in fit.findings[:5]]
    assert fit.crossings == fit.crossings_seated > whole.joints.count()["slot_crossing"]
    # the same material either way (the cuts are on the rib planes, inside the slots' pads)
    area = lambda c: sum(p.flat.area_mm2 * p.flat.quantity for p in c.types)  # noqa: E731
    assert area(catalog) == pytest.approx(area(whole), rel=1e-3)
    # the cells between the end ones repeat: far fewer types than cells
    n_cells = sum(p.flat.quantity for p in catalog.types if p.kind in STRINGERS)
    n_types = sum(1 for p in catalog.types if p.kind in STRINGERS)
    assert n_types < n_cells / 2


def test_one_piece_stringers_remain_an_option(both):
    _, (wing, whole) = both
    halves = [i for i in whole.joints.instances if i.kind in STRINGERS]
    assert halves and all(i.piece == -1 and i.span_mm is None for i in halves)
    assert fit_check(wing, whole).ok


def test_the_assembly_order_replays_with_cells(both):
    """Rib by rib, each rib's new cells stood on the sheet first: the rib's two Js pass over
    the tongues of both cells that butt under its seat (the snap-fit latches both), so the
    replay on the 3-D parts finds nothing (it once flagged the barb against the second cell)."""
    from fabgen.bom import _graph, assembly_steps
    from fabgen.buildability import replay
    from fabgen.model3d import place_wing

    (wing, catalog), _ = both
    joints = catalog.joints
    snaps = joints.of_kind(JointKind.SNAP_FIT)
    assert (joints.parts[snaps, 2] >= 0).any()  # some snap-fit latches two cells
    tube = wing.spec.torque_tube.enabled
    steps = assembly_steps(joints, wing.spec, None, tube)
    placed = place_wing(wing, catalog)
    assert replay(steps, placed, wing, joints, _graph(joints, None, tube).row_parts) == ()
