"""Joint records (fabgen.joints) and the features cut from them, read back from written DXFs."""

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fabgen.errors import SpecError
from fabgen.io.dxf import write_part_dxf
from fabgen.io.dxf_read import assemble_parts, read_dxf
from fabgen.joints import JointKind, JointSizes, check_snap_fit, seat_gaps_mm
from fabgen.parts.catalog import build_catalog
from fabgen.pipeline import wing_from_spec
from fabgen.spec import parse_spec

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"


def small_spec(cells: int = 3, **joints):
    data = tomllib.loads((TEMPLATES / "dmw-2017.toml").read_text())
    data["wing"]["half_span_cells"] = cells
    data.setdefault("joints", {}).update(joints)
    return parse_spec(data, base_dir=TEMPLATES)


paper_spec = small_spec


@pytest.fixture(scope="module")
def cut(tmp_path_factory):
    spec = small_spec()
    wing = wing_from_spec(spec)
    catalog = build_catalog(wing)
    root = tmp_path_factory.mktemp("joints")
    files = {}
    for t in catalog.types:
        files[t.part_id] = root / f"{t.part_id}_mm.dxf"
        write_part_dxf(files[t.part_id], t.flat)
    return wing, catalog, files


def test_records_cover_every_crossing_foot_and_rib(cut):
    wing, catalog, _ = cut
    j = catalog.joints
    cross = j.of_kind(JointKind.SLOT_CROSSING)
    snaps = j.of_kind(JointKind.SNAP_FIT)
    # a snap-fit sits on a crossing's node and joins its rib with the cells crossing there
    assert 0 < len(snaps) < len(cross)
    at = {(int(j.parts[r, 0]), int(j.parts[r, 1]), *np.round(j.position_mm[r], 6)): r
          for r in cross}
    for r in snaps:
        for c in j.parts[r, 1:3][j.parts[r, 1:3] >= 0]:
            row = at[(int(j.parts[r, 0]), int(c), *np.round(j.position_mm[r], 6))]
            assert j.seat_z_mm[row] == j.seat_z_mm[r]
        # the latch face is below the crossing's pad, on the half's side of the mid-plane
        assert j.sign[r] * (j.pad_z_mm[row] - j.pad_z_mm[r]) > 0
    # the two slot depths sum to the interlocked height and the seat's gap: the stringer's
    # root twice the cut tolerance beyond the rib's (0 where a cell butts: its seat closed)
    recs = j.records()
    gaps = seat_gaps_mm(j, cross)
    assert np.all(np.isin(gaps, (0.0, 2 * wing.spec.machine.cut_tolerance_mm)))
    for r, g in zip(cross, gaps):
        sizes = dict(recs[r].sizes)
        assert sizes["seat_gap_mm"] == g
        assert sizes["rib_slot_depth_mm"] + sizes["stringer_slot_depth_mm"] == pytest.approx(
            abs(j.surface_z_mm[r] - j.pad_z_mm[r]) + g, abs=1e-9)
    # every rib's two halves are joined at the nose, the tail and the bearing
    n_ribs = wing.grid.n_span
    assert len(j.of_kind(JointKind.ZIP_TIE)) == 2 * n_ribs
    assert len(j.of_kind(JointKind.BEARING)) == n_ribs
    # one tie per tied joint: every nose and tail tie, every other foot and each half's last
    ties = sum(v for k, v in j.hardware_count().items() if k.startswith("cable tie"))
    feet = j.of_kind(JointKind.FOOT_ON_SHEET)
    assert ties == (j.tied[feet].sum() + len(j.of_kind(JointKind.ZIP_TIE))
                    + len(j.of_kind(JointKind.TIP_TAB)))
    assert 0.4 * len(feet) < j.tied[feet].sum() < len(feet)
    assert sum(1 for r in recs if r.hardware.startswith("cable tie")) == ties
    # each tied foot has its passage in the half and the hole pair in the sheet
    holes = {t.part_id: len(t.flat.round_holes) * t.flat.quantity for t in catalog.types}
    sheet_holes = sum(v for k, v in holes.items() if k.startswith("SP"))
    assert sheet_holes == 2 * j.tied[feet].sum()
    assert {r.kind for r in recs} == set(JointKind)


def test_zip_tie_passages_admit_the_tie(cut):
    wing, catalog, files = cut
    jt = wing.spec.joints
    band = math.hypot(jt.zip_tie_width_mm, jt.zip_tie_thickness_mm)  # the band on its diagonal
    n = 0
    for part_id, path in files.items():
        circles = [c.circle for c in read_dxf(path).contours if c.circle is not None]
        for cx, cy, r in circles:
            assert 2 * r >= band + jt.zip_tie_clearance_mm + wing.spec.machine.cut_tolerance_mm \
                - 2e-3, part_id  # 1 um grid
            assert 2 * r >= 3.0 - 2e-3  # the shop-safe default
            assert 2 * r >= wing.spec.machine.min_hole_mm
        n += len(circles)
    assert n > 0


def test_every_feature_is_at_least_the_minimum_feature_size(cut):
    """No material narrower than the design's web (joints.min_feature_mm, 1.5 mm), nor than the
    machine's minimum, in any written part but on the snap-fit arms, the flexures (the arm at
    the machine's width, its barb): what an opening of the read-back outline by half that size
    takes away (a web narrower than it vanishes) lies on an arm."""
    from shapely import affinity

    from fabgen.parts.catalog import _outlines
    from fabgen.wing import machine_web_mm

    wing, catalog, files = cut
    outlines, _ = _outlines(wing, catalog.joints)
    design = max(wing.spec.joints.min_feature_mm, wing.spec.machine.kerf_mm)
    assert design >= 1.5  # the shop-safe default
    arms = 0
    for part_id, path in files.items():
        (poly,) = assemble_parts(read_dxf(path))
        t = next(t for t in catalog.types if t.part_id == part_id)
        flex = outlines[catalog.joints.instances.index(t.instances[0])].flexures
        if t.flipped is not None and t.flipped[0]:
            flex = affinity.scale(flex, 1.0, -1.0, origin=(0, 0))
        for size in (machine_web_mm(wing.spec), design):
            r = 0.49 * size
            opened = poly.buffer(-r, join_style="mitre").buffer(r, join_style="mitre")
            for piece in getattr(poly.difference(opened), "geoms", [poly.difference(opened)]):
                if piece.area < 0.05:  # a corner's trim (a thin web loses ~1 mm² a mm of it)
                    continue
                on_arm = piece.intersection(flex.buffer(r)).area >= 0.95 * piece.area
                assert on_arm, (part_id, size, piece.representative_point())
                arms += size == design
    assert arms > 0  # the arms are the flexures found


def test_tail_runs_to_the_trailing_edge(cut):
    wing, catalog, files = cut
    rib = next(t for t in catalog.types if t.part_id.startswith("RU"))
    x_end = rib.flat.outline.bounds[2]
    sec = wing.airfoil.inset(wing.spec.skin.thickness_mm)
    # within the length over which the half is thinner than the minimum feature
    slope = abs(sec.z_upper(np.array([sec.x_max - 10.0]))[0] - sec.z_upper(np.array([sec.x_max]))[0]) / 10
    assert sec.x_max - x_end <= wing.spec.joints.min_feature_mm / slope + 1.0


def test_snap_fit_strain_is_checked():
    check_snap_fit(small_spec())
    with pytest.raises(SpecError, match=r"joints.snap_arm_length_mm = 2: .* >= 2.53"):
        check_snap_fit(small_spec(snap_arm_length_mm=2.0))
    # barbs that would not latch at the worst case of the tolerances are refused, with the least
    with pytest.raises(SpecError, match=r"joints.snap_barb_depth_mm = 0.1: .* hold -0.0285 mm"
                                        r".* must be > 0.129 mm \(default 0.229"):
        check_snap_fit(small_spec(snap_barb_depth_mm=0.1))


def test_default_snap_fit_latches_at_the_worst_case_within_the_strain():
    """The defaults: the narrowest arm the outline keeps; the least barbs (one each side of the
    slot) that still hold 0.1 mm at the worst case of the slot's play and the stock's and the
    cut's tolerances; each
    leg the shortest (to 0.1 mm) that takes the barb aside within the allowable strain on its
    link; and the strain model is the cantilever's 1.5 h d / L^2 without a link."""
    from fabgen.joints import snap_strain, snap_worst_case

    spec = small_spec()
    j = build_joints_of(spec)
    sz = j.sizes
    m, dt = spec.machine, spec.structure.sheet_thickness_tolerance_mm
    assert sz.snap_width == pytest.approx(1.05)
    assert sz.snap_barb == pytest.approx((dt + m.cut_tolerance_mm) / 2 + 0.1)
    rows = j.of_kind(JointKind.SNAP_FIT)
    leg, link = j.arm_mm[rows].T
    allowable = spec.joints.allowable_strain
    assert len(rows) and np.all(snap_strain(sz, leg, link) <= allowable)
    floor, raised = _links(spec, j)
    assert np.all(floor | raised)
    worst = snap_worst_case(spec, j)
    assert worst.latches and worst.engagement_min_mm == pytest.approx(0.1)
    assert worst.strain_max <= allowable and worst.deflection_max_mm == pytest.approx(
        m.slot_clearance_mm / 2 + sz.snap_barb)
    assert snap_strain(sz, 9.8 - sz.snap_width / 2 + sz.snap_flat + sz.radius,
                       sz.radius - sz.snap_width / 2) \
        == pytest.approx(1.5 * sz.snap_width_max * sz.snap_travel / 9.8 ** 2)
    records = {r.kind: dict(r.sizes) for r in j.records()}
    assert records[JointKind.SNAP_FIT]["worst_strain"] <= allowable


def _links(spec, j):
    """(on the floor, raised) per snap-fit row: each latch face is one web under its crossing's
    pad; each link on the cell's floor (the sheet's face), or raised as high as the strain
    allows, clear of the floor (a step higher strains more than the allowable)."""
    from fabgen.joints import LINK_STEP_MM, _free_link_mm, snap_strain

    sz, rows = j.sizes, j.of_kind(JointKind.SNAP_FIT)
    leg = j.arm_mm[rows, 0]
    cross = j.of_kind(JointKind.SLOT_CROSSING)
    key = {(int(j.parts[r, 0]), *np.round(j.position_mm[r], 6)): r for r in cross}
    pad = np.array([j.pad_z_mm[key[(int(j.parts[r, 0]), *np.round(j.position_mm[r], 6))]]
                    for r in rows])
    assert np.allclose(j.sign[rows] * (pad - j.pad_z_mm[rows]), sz.machine_web)
    grid = wing_from_spec(spec).grid
    v_latch = j.sign[rows] * (j.pad_z_mm[rows] - grid.z_mid_mm)
    v_lo = v_latch - leg - sz.snap_width
    v_node = j.sign[rows] * (j.position_mm[rows, 2] - grid.z_mid_mm)
    higher = _free_link_mm(sz, v_node, v_lo + sz.snap_width + LINK_STEP_MM, grid.pitch_mm)
    raised = (v_lo >= sz.snap_link_v + sz.machine_web + sz.radius - 1e-9) \
        & (snap_strain(sz, leg - LINK_STEP_MM, higher) > spec.joints.allowable_strain)
    return np.isclose(v_lo, sz.snap_link_v), raised


def test_a_deep_cell_raises_the_link_to_keep_the_j_short():
    """In a deep cell the J is no longer than the allowable strain needs: its link is raised
    off the floor (the tongue stays a stub under the pad)."""
    from fabgen.joints import snap_strain

    from conftest import short_spec

    spec = short_spec("naca2412-p30", 3, wing={"chord_mm": 600})
    j = build_joints_of(spec)
    floor, raised = _links(spec, j)
    rows = j.of_kind(JointKind.SNAP_FIT)
    assert np.all(floor | raised) and raised.sum() > 10
    assert np.all(snap_strain(j.sizes, *j.arm_mm[rows].T) <= spec.joints.allowable_strain)


def test_a_cell_too_small_for_a_latching_arm_takes_none_and_says_why():
    """At a 0.2 % allowable no cell of the paper's wing holds a pair of Js that take the barbs
    aside by their whole reach: no snap-fit, the ties hold the cells, and the summary says so,
    naming the allowable that would give some (and it does)."""
    from fabgen.joints import snap_fit_summary

    spec = paper_spec(allowable_strain=0.002)
    j = build_joints_of(spec)
    assert len(j.of_kind(JointKind.SNAP_FIT)) == 0
    text = snap_fit_summary(j, spec)
    assert text.startswith("none at") and "joints.allowable_strain = 0.002" in text
    # the roomiest cell's strain, and the allowable that would give some
    assert 0.002 < j.snap_least_strain < 0.004
    need = math.ceil(1e4 * j.snap_least_strain) / 1e4
    assert f"joints.allowable_strain >= {need:g} gives some" in text
    assert len(build_joints_of(paper_spec(allowable_strain=need)).of_kind(JointKind.SNAP_FIT)) > 0


@pytest.mark.parametrize("every", [0, 2])
def test_snap_fit_every(every):
    """0: no snap-fit; n: every n-th crossing of a rib half where the arm fits."""
    all_ = build_joints_of(small_spec())
    some = build_joints_of(small_spec(snap_fit_every=every))
    n_all, n_some = (len(j.of_kind(JointKind.SNAP_FIT)) for j in (all_, some))
    if every == 0:
        assert n_some == 0 < n_all
    else:
        per_half = lambda j: np.bincount(j.parts[j.of_kind(JointKind.SNAP_FIT), 0])  # noqa
        a, b = per_half(all_), per_half(some)
        b = np.pad(b, (0, len(a) - len(b)))
        assert np.array_equal(b, (a + 1) // 2)


def build_joints_of(spec):
    from fabgen.joints import build_joints
    from fabgen.parts.planes import decompose
    wing = wing_from_spec(spec)
    return build_joints(wing, decompose(wing))
