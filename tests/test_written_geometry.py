"""The cut geometry as written, measured on the part DXFs (issue 17).

Every figure here is measured on the files ``generate`` wrote, read with ezdxf and flattened by
ezdxf's own path code (none of fabgen's DXF reader, writer or arc code), placed in the wing with
the 4 x 4 transforms of ``parts.json``, and compared with the spec:

* slots: the width of each rib and stringer slot is ``structure.sheet_thickness_mm +
  machine.slot_clearance_mm``; the rib's slot root is at the crossing's seat and the
  stringer's the seat's deliberate gap (twice ``machine.cut_tolerance_mm``) beyond it, so the
  two depths sum to the interlocked height (the rib pad's far end to the surface,
  :class:`fabgen.joints.JointSet` ``pad_z_mm`` / ``surface_z_mm``) and that gap;
* material overlap at every crossing: where the two plates cross (the box of one sheet thickness
  each way), the heights at which the rib has material and those at which the stringer has
  material must not overlap, and together they fill the interlocked height but for the seat's
  gap, exactly there (the loop of feet and seat never binds);
* kerf: with ``machine.kerf_offset_in_dxf = true`` every contour (outer contour with its slots,
  polygon cut-outs, round holes) is the nominal one offset by half the kerf away from the
  material, measured contour by contour against the file written with the default ``false``.

The wings are 3-cell cuts of the templates, and tests/test_layers.py's three-layer wing (its
interior courses' crossings, over the tube too, and bearings), generated in-process without
pictures or verify.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import ezdxf
import numpy as np
import pytest
import shapely
import shapely.affinity
from ezdxf import path as ezpath
from shapely.geometry import LineString, Polygon, box

from fabgen.joints import JointKind
from fabgen.pipeline import generate
from fabgen.spec import parse_spec

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"

#: chord error when ezdxf flattens the written arcs [mm] (straight edges are exact)
FLAT_MM = 1e-3
#: agreement asked of a measured length with the spec [mm]: the writer drops straights shorter
#: than 10 um between corners (fabgen.parts.flat.SHORT_STRAIGHT_MM), which can lean a slot wall
#: by that much; twice it, and still 1/20 of the 0.38 mm clearance and the 0.44 mm bug it catches
LENGTH_TOL_MM = 0.02
#: how far beside a slot wall the wall's extent is measured [mm] (less than the T-bone relief)
BESIDE_WALL_MM = 0.05
CUT_LAYERS = ("CUT_OUTER", "CUT_INNER")  # README: the cut layers of a part DXF


@dataclass(frozen=True)
class Contour:
    layer: str
    dxftype: str
    polygon: Polygon
    circle: tuple[float, float, float] | None  # (cx, cy, r) [mm] of a CIRCLE


def read_contours(path: Path) -> list[Contour]:
    """The cut contours of a DXF in file order, flattened by ezdxf [mm]."""
    doc = ezdxf.readfile(path)
    assert len(doc.audit().errors) == 0
    out = []
    for e in doc.modelspace():
        if e.dxf.layer not in CUT_LAYERS:
            continue
        pts = [(v.x, v.y) for v in ezpath.make_path(e).flattening(distance=FLAT_MM)]
        circle = None
        if e.dxftype() == "CIRCLE":
            circle = (e.dxf.center.x, e.dxf.center.y, e.dxf.radius)
        out.append(Contour(e.dxf.layer, e.dxftype(), Polygon(pts), circle))
    return out


def material(contours: list[Contour]) -> Polygon:
    """A part file's material: its one outer contour minus its inner contours [mm]."""
    (outer,) = [c.polygon for c in contours if c.layer == "CUT_OUTER"]
    inner = [c.polygon.exterior.coords for c in contours if c.layer == "CUT_INNER"]
    poly = Polygon(outer.exterior.coords, inner)
    assert poly.is_valid, shapely.is_valid_reason(poly)
    return poly


def small_spec(name: str, cells: int = 3, **machine):
    data = tomllib.loads((TEMPLATES / f"{name}.toml").read_text())
    data["wing"].pop("half_span_mm", None)
    data["wing"]["half_span_cells"] = cells
    data.setdefault("machine", {}).update(machine)
    return parse_spec(data, base_dir=TEMPLATES)


def write_wing(spec, folder: Path):
    """generate into ``folder``: (result, {instance name: (material in the DXF's (u, v), 4 x 4
    transform to the wing, (k, 3) round holes cx, cy, r)}) read from parts.json and the part
    files."""
    return read_wing(generate(spec, folder, pictures=False, verify=False), folder)


def read_wing(result, folder: Path):
    """:func:`write_wing`'s pair for a wing already generated into ``folder``."""
    record = json.loads((folder / "parts.json").read_text())
    placed = {}
    for t in record["types"]:
        contours = read_contours(folder / t["file"])
        poly = material(contours)
        circles = np.array([c.circle for c in contours if c.circle is not None]).reshape(-1, 3)
        for inst in t["instances"]:
            placed[inst["name"]] = (poly, np.array(inst["transform"], dtype=float), circles)
    return result, placed


@pytest.fixture(scope="module", params=["dmw-2017", "dat-naca4415", "dmw-3-layers"])
def written(request, tmp_path_factory):
    if request.param == "dmw-3-layers":  # tests/test_layers.py's thick wing: interior courses
        from test_layers import _spec_text

        spec = parse_spec(tomllib.loads(_spec_text(3)), base_dir=TEMPLATES)
    else:
        spec = small_spec(request.param)
    result, placed = write_wing(spec, tmp_path_factory.mktemp("written") / request.param)
    return spec, result, placed


# ------------------------------------------------------------------------ measuring on a line


def runs(poly: Polygon, line: LineString, axis: int) -> list[tuple[float, float]]:
    """Material of ``poly`` along ``line``: sorted (lo, hi) intervals of coordinate ``axis``."""
    cut = poly.intersection(line)
    parts = getattr(cut, "geoms", [cut])
    out = [(g.bounds[axis], g.bounds[axis + 2]) for g in parts
           if g.geom_type == "LineString" and g.length > 1e-9]
    return sorted(out)


def vertical_runs(poly: Polygon, h: float) -> list[tuple[float, float]]:
    return runs(poly, LineString([(h, -1e4), (h, 1e4)]), 1)


def gap_around(poly: Polygon, h: float, z: float) -> float:
    """Width of the gap in ``poly``'s material that contains (h, z), along the line at height z."""
    r = runs(poly, LineString([(-1e4, z), (1e4, z)]), 0)
    left = max(hi for lo, hi in r if hi <= h)
    right = min(lo for lo, hi in r if lo >= h)
    return right - left


def in_plane(poly: Polygon, transform: np.ndarray, h_row: int, sign: int) -> Polygon:
    """The part in its plane: (wing coordinate ``h_row``, sign * z) [mm]; sign = -1 turns a
    lower half over, so that every slot is measured with the surface up."""
    m = transform
    assert abs(m[h_row, 1]) < 1e-12 and abs(m[2, 0]) < 1e-12  # u along the plane, v along z
    return shapely.affinity.affine_transform(
        poly, [m[h_row, 0], m[h_row, 1], sign * m[2, 0], sign * m[2, 1], m[h_row, 3],
               sign * m[2, 3]])


@dataclass(frozen=True)
class Slot:
    """A slot measured in the plane with the surface up [mm]: its width, its root (closed end)
    and its open end (where the slot's walls end)."""

    width: float
    root: float
    open_end: float


def measure_slot(poly: Polygon, h: float, z_in: float, width: float, *, from_below: bool,
                 snap_arm: bool = False) -> Slot:
    """The slot of ``poly`` at h. from_below: a rib's slot, open towards the sheet, whose root is
    the lower end of the material the node ``z_in`` sits in; else a stringer's, open at the
    surface, whose root is the top of the material below z_in. The walls are read on lines
    ``BESIDE_WALL_MM`` outside the nominal ``width`` (inside the T-bone relief near the root).
    snap_arm: a rib slot whose +h wall runs on as a snap-fit arm: the slot's open end is the
    other wall's, and both widths are read where that wall is."""
    centre = vertical_runs(poly, h)
    if from_below:
        (root,) = [lo for lo, hi in centre if lo <= z_in <= hi]
    else:
        root = max(hi for lo, hi in centre if hi <= z_in)
    ends, mids = [], []
    for side in (-1, 1):
        wall = vertical_runs(poly, h + side * (width / 2 + BESIDE_WALL_MM))
        if from_below:  # the wall's run just below the root (or through it, without relief)
            run = max((r for r in wall if r[0] < root - 1e-6 and r[1] <= root + 1e-3),
                      key=lambda r: r[1], default=None)
            run = run or next(r for r in wall if r[0] < root < r[1])
            ends.append(run[0])
        else:
            run = min((r for r in wall if r[1] > root + 1e-6 and r[0] >= root - 1e-3),
                      key=lambda r: r[0], default=None)
            run = run or next(r for r in wall if r[0] < root < r[1])
            ends.append(run[1])
        mids.append(0.5 * (run[0] + run[1]))
    if snap_arm:
        ends, mids = [ends[0]] * 2, [mids[0]] * 2
    assert ends[0] == pytest.approx(ends[1], abs=LENGTH_TOL_MM), "the slot's walls end unevenly"
    widths = [gap_around(poly, h, z) for z in mids]
    assert widths[0] == pytest.approx(widths[1], abs=LENGTH_TOL_MM), "the slot is not straight"
    return Slot(width=widths[0], root=root, open_end=ends[0])


class Crossing(NamedTuple):
    """A slot crossing, both parts in their planes with the surface up; heights turned by the
    half's sign [mm] (the node, the seat, the surface over it, the rib pad's far end)."""

    name: str
    row: int
    rib: Polygon
    stringer: Polygon
    x: float
    y: float
    z_node: float
    seat: float
    surface: float
    pad: float


def crossings(result, placed) -> list[Crossing]:
    """Every slot crossing of the wing, from the in-process joint records, its parts placed by
    the transforms of parts.json."""
    j = result.checked.catalog.joints
    out = []
    rows = j.of_kind(JointKind.SLOT_CROSSING)
    # stringer cells meet at a rib plane: that crossing's slot is the two cells side by side
    # (their end faces touch on the rib's mid-plane), so both are placed and joined, the 1 µm
    # seam of the written files closed
    key = [(int(j.parts[r, 0]), *np.round(j.position_mm[r], 3)) for r in rows]
    groups: dict = {}
    for r, k in zip(rows, key):
        groups.setdefault(k, []).append(int(r))
    for members in groups.values():
        row = members[0]
        rib = j.names[j.parts[row, 0]]
        cells = [j.names[j.parts[r, 1]] for r in members]
        s = int(j.sign[row])
        r_poly, r_m, _ = placed[rib]
        s_in = shapely.union_all([in_plane(placed[c][0], placed[c][1], 1, s) for c in cells])
        if len(cells) > 1:
            s_in = s_in.buffer(2e-3, join_style="mitre").buffer(-2e-3, join_style="mitre")
        x, y, z = j.position_mm[row]
        out.append(Crossing(f"{rib} x {'+'.join(cells)} at ({x:.1f}, {y:.1f})", row,
                            in_plane(r_poly, r_m, 0, s), s_in, x, y,
                            s * z, s * j.seat_z_mm[row], s * j.surface_z_mm[row],
                            s * j.pad_z_mm[row]))
    kinds = {c.name[:2] for c in out}
    assert len(out) >= 8 and kinds >= {"RU", "RL"} and kinds <= {"RU", "RL", "RI"}
    return out


# ------------------------------------------------------------------------------------ slots


def test_slot_width_and_depths_measured_on_the_written_parts(written):
    """Each crossing's two slots, measured: width = sheet + clearance (the spec), the rib's root
    at the seat, the stringer's twice the cut tolerance beyond it, depths summing to the
    interlocked height (the rib pad's far end to the surface) and that gap."""
    spec, result, placed = written
    width = spec.structure.sheet_thickness_mm + spec.machine.slot_clearance_mm
    gap = 2 * spec.machine.cut_tolerance_mm
    j = result.checked.catalog.joints
    recs = j.records()
    snaps = snapped_crossings(j)
    for name, row, rib, stringer, x, y, z_node, seat, surface, pad in crossings(result, placed):
        arm = (int(j.parts[row, 0]), *np.round(j.position_mm[row], 3)) in snaps
        r = measure_slot(rib, x, z_node, width, from_below=True, snap_arm=arm)
        s = measure_slot(stringer, y, z_node, width, from_below=False)
        assert r.width == pytest.approx(width, abs=LENGTH_TOL_MM), f"rib slot width, {name}"
        assert s.width == pytest.approx(width, abs=LENGTH_TOL_MM), f"stringer slot width, {name}"
        assert r.root == pytest.approx(seat, abs=LENGTH_TOL_MM), f"rib slot root, {name}"
        beyond = gap * np.sign(surface - seat)  # from the seat, away from the slot's mouth
        assert s.root == pytest.approx(seat - beyond, abs=LENGTH_TOL_MM), \
            f"stringer slot root, {name}"
        assert s.open_end == pytest.approx(surface, abs=LENGTH_TOL_MM), f"stringer top, {name}"
        assert r.open_end == pytest.approx(pad, abs=LENGTH_TOL_MM), f"rib pad end, {name}"
        rib_depth, stringer_depth = r.root - r.open_end, s.open_end - s.root
        assert rib_depth + stringer_depth == pytest.approx(surface - pad + np.sign(
            surface - pad) * gap, abs=2 * LENGTH_TOL_MM), \
            f"slot depths do not sum to the interlocked height and the seat's gap, {name}"
        # and the joint records (joints.json, the BOM) say what was cut
        rec = dict(recs[row].sizes)
        assert rec["rib_slot_depth_mm"] == pytest.approx(rib_depth, abs=LENGTH_TOL_MM)
        assert rec["stringer_slot_depth_mm"] == pytest.approx(stringer_depth, abs=LENGTH_TOL_MM)
        assert rec["slot_width_mm"] == pytest.approx(r.width, abs=LENGTH_TOL_MM)


def snapped_crossings(j) -> set:
    """(rib instance, x, y, z) of every crossing that takes a snap-fit."""
    return {(int(j.parts[r, 0]), *np.round(j.position_mm[r], 3))
            for r in j.of_kind(JointKind.SNAP_FIT)}


def heights(poly: Polygon, h: float, half: float) -> shapely.Geometry:
    """The heights at which ``poly`` has material within ``half`` of h, as intervals on a line
    (the projection of the material in the band onto the height axis) [mm]."""
    band = poly.intersection(box(h - half, -1e4, h + half, 1e4))
    pieces = [g for g in getattr(band, "geoms", [band]) if g.geom_type == "Polygon"
              and g.area > 1e-9]
    return shapely.union_all([LineString([(0, g.bounds[1]), (0, g.bounds[3])])
                              for g in pieces])


def test_crossing_plates_share_no_material_and_seat(written):
    """Where a rib and a stringer cross, the two plates occupy the box of one sheet thickness
    each way; a point of it is in both parts when the rib has material at that height within
    the stringer's thickness and the stringer has material at that height within the rib's.
    So the two height sets must overlap by nothing and together fill the interlocked height
    but for the seat's gap (twice the cut tolerance), which lies just beyond the rib's root."""
    spec, result, placed = written
    half = spec.structure.sheet_thickness_mm / 2
    gap = 2 * spec.machine.cut_tolerance_mm
    for name, _, rib, stringer, x, y, z_node, seat, surface, pad in crossings(result, placed):
        zr = heights(rib, x, half)
        zs = heights(stringer, y, half)
        assert not zr.is_empty and not zs.is_empty, name
        overlap = zr.intersection(zs).length
        assert overlap < LENGTH_TOL_MM, f"rib and stringer overlap by {overlap:.3f} mm, {name}"
        interlocked = LineString([(0, pad), (0, surface)])
        empty = interlocked.difference(zr.union(zs))
        assert empty.length == pytest.approx(gap, abs=LENGTH_TOL_MM), \
            f"a gap of {empty.length:.3f} mm at the seat, {name}"
        (open_,) = [g for g in shapely.get_parts(empty) if g.length > LENGTH_TOL_MM]
        beyond = gap * np.sign(surface - seat)
        lo, hi = sorted((seat, seat - beyond))
        assert open_.bounds[1] == pytest.approx(lo, abs=LENGTH_TOL_MM), name
        assert open_.bounds[3] == pytest.approx(hi, abs=LENGTH_TOL_MM), name


# ------------------------------------------------------------------ other joint features


def test_written_parts_pass_the_shop_review(written):
    """The review of the written files (fabgen.review, reading them back) finds no error: webs,
    hole-to-edge distances, inside radii, smallest holes and slots by the machine's rules."""
    _, result, _ = written
    assert not result.review.errors, [f"{f.file} {f.part}: {f.message}" for f in
                                      result.review.errors[:5]]


def half_sign(name: str) -> int:
    return 1 if name[1] == "U" else -1  # RU, SU upper halves; RL, SL lower


def bearing_signs(j, row) -> tuple[int, int]:
    """The sides of a bearing row's two halves: +1 above the tube (a surface upper half, or the
    interior course over it), -1 below."""
    return tuple(half_sign(j.names[k]) if not j.instances[k].kind.is_inner else (1 - 2 * col)
                 for col, k in enumerate(j.parts[row, :2]))


def test_round_holes_are_the_tied_joints_tie_passages(written):
    """Every round hole written is a cable-tie passage of a tied joint and every tied joint has
    its passage: a rib or stringer half has one at each tied foot, nose/tail tie and tip cap tab
    (along the part, where the joint is), a spar sheet piece a pair beside each tied foot; the
    diameter is the records' tie passage."""
    _, result, placed = written
    j = result.checked.catalog.joints
    passage = {round(v, 9) for r in j.records() for k, v in r.sizes if k == "tie_passage_mm"}
    assert len(passage) == 1
    (d_tie,) = passage
    for k, name in enumerate(j.names):
        _, m, circles = placed[name]
        assert np.allclose(2 * circles[:, 2], d_tie, atol=1e-3), name  # on the 1 um grid
        feet = j.rows_of(k, JointKind.FOOT_ON_SHEET, tied_only=True)
        if name.startswith("SP"):
            assert len(circles) == 2 * len(feet), name
            continue
        rows = np.r_[feet, j.rows_of(k, JointKind.ZIP_TIE), j.rows_of(k, JointKind.TIP_TAB)]
        along = 0 if name[0] == "R" else 1  # ribs run along x, stringers along y
        h = m[along, 0] * circles[:, 0] + m[along, 1] * circles[:, 1] + m[along, 3]
        assert np.sort(h) == pytest.approx(np.sort(j.position_mm[rows, along]), abs=1e-3), name


def test_bearing_half_rings_are_cut_round_the_tube(written):
    """Each rib half with a bearing holds a half ring of one strut width round the tube's bore
    (tube diameter + 2 x clearance, empty), centred on the tube axis, and a spoke of one strut
    width from the ring up to the surface."""
    spec, result, placed = written
    j = result.checked.catalog.joints
    rows = j.of_kind(JointKind.BEARING)
    if not spec.torque_tube.enabled:
        assert len(rows) == 0
        return
    tube = spec.torque_tube
    r_in = tube.outer_diameter_mm / 2 + tube.clearance_mm
    w = spec.structure.strut_width_mm
    assert len(rows) > 0
    for row in rows:
        x, _, z = j.position_mm[row]
        for k, s in zip(j.parts[row, :2], bearing_signs(j, row)):
            name = j.names[k]
            poly, m, _ = placed[name]
            rib = in_plane(poly, m, 0, s)
            centre = shapely.Point(x, s * z)
            # the ring is cut as a 64-gon (chords 0.01 mm inside the circle): measured on the
            # ring less LENGTH_TOL_MM each side
            ring = centre.buffer(r_in + w - LENGTH_TOL_MM, quad_segs=64).difference(
                centre.buffer(r_in + LENGTH_TOL_MM, quad_segs=64))
            ring = ring.intersection(box(x - 1e3, s * z, x + 1e3, s * z + 1e3))  # its half
            missing = ring.difference(rib).area
            assert missing < 1e-3 * ring.area, f"{name}: {missing:.3f} mm2 of the ring missing"
            bore = centre.buffer(r_in - LENGTH_TOL_MM, quad_segs=64)
            assert rib.intersection(bore).area < 1e-6, f"{name}: material in the bore"
            if j.instances[k].kind.is_inner:  # two spokes square to the X's arms round it
                c = math.sqrt(0.5)
                reach = spec.lattice.pitch_mm / (2 * math.sqrt(2))  # the arms' centre lines
                for sx in (-1, 1):
                    for radius in (r_in + w + 1.0, reach - w):
                        at = shapely.Point(x + sx * c * radius, s * z + c * radius)
                        assert rib.contains(at), f"{name}: no spoke at {radius:.2f} mm"
                continue
            above = s * z + r_in + w + 1.0
            spoke = [r for r in runs(rib, LineString([(-1e4, above), (1e4, above)]), 0)
                     if r[0] <= x <= r[1]]
            assert len(spoke) == 1 and spoke[0][1] - spoke[0][0] == pytest.approx(
                w, abs=LENGTH_TOL_MM), f"{name}: spoke {spoke}"


def test_skin_detent_nubs_stand_on_the_rib_surface(written):
    """Each rib half's skin detent record has its nub cut: the rib's top at the record's x is
    the surface there plus the nub height, and the nub is the record's width across."""
    _, result, placed = written
    j = result.checked.catalog.joints
    rows = j.of_kind(JointKind.SKIN_DETENT)
    assert len(rows) == 2 * result.checked.wing.grid.n_span
    recs = j.records()
    for row in rows:
        name = j.names[j.parts[row, 0]]
        s = half_sign(name)
        poly, m, _ = placed[name]
        rib = in_plane(poly, m, 0, s)
        size = dict(recs[row].sizes)
        x, _, z = j.position_mm[row]
        top = max(hi for lo, hi in vertical_runs(rib, x))
        assert top == pytest.approx(s * z + size["height_mm"], abs=0.05), name
        (nub,) = [r for r in runs(rib, LineString([(-1e4, top - 0.05), (1e4, top - 0.05)]), 0)
                  if r[0] <= x <= r[1]]
        assert nub[1] - nub[0] == pytest.approx(size["width_mm"], abs=LENGTH_TOL_MM), name


# ------------------------------------------------------------------------------------- kerf


@pytest.fixture(scope="module", params=[
    # at the template's 0.9 mm a full kerf already breaks the writer (a self-crossing tool path);
    # 0.4 mm is the case only a measurement catches, so it is the one run by default
    pytest.param(None, id="template-kerf", marks=pytest.mark.slow),
    pytest.param(0.4, id="kerf-0.4")])
def kerf_pair(request, tmp_path_factory):
    """The 3-cell paper wing written twice: nominal (the default) and with the kerf offset; with
    the template's 0.9 mm kerf, and with 0.4 mm, where a full kerf (0.4 mm offset, under the
    0.5 mm inside radius) is still a valid tool path that only a measurement tells from half."""
    root = tmp_path_factory.mktemp("kerf")
    kerf = {} if request.param is None else {"kerf_mm": request.param}
    nominal = small_spec("dmw-2017", **kerf)
    offset = small_spec("dmw-2017", kerf_offset_in_dxf=True, **kerf)
    assert nominal.machine.kerf_offset_in_dxf is False  # the default
    r0, p0 = write_wing(nominal, root / "nominal")
    r1, p1 = write_wing(offset, root / "offset")
    return offset, (r0, p0, root / "nominal"), (r1, p1, root / "offset")


def offset_from_areas(nominal: Polygon, tool: Polygon, outward: bool) -> float:
    """The offset k [mm] of a contour from its nominal one, from areas and the perimeter:
    a closed curve offset outward by k (fillets of radius > k, total turning 2 pi) encloses
    A + P k + pi k^2, inward A - P k + pi k^2 (Steiner)."""
    a0, a1, p = nominal.area, tool.area, nominal.exterior.length
    if outward:
        return (-p + math.sqrt(p * p + 4 * math.pi * (a1 - a0))) / (2 * math.pi)
    return (p - math.sqrt(p * p - 4 * math.pi * (a0 - a1))) / (2 * math.pi)


def test_kerf_offset_moves_every_contour_half_a_kerf_off_the_material(kerf_pair):
    """Contour by contour, the offset file against the nominal file: the outer contour grows by
    kerf / 2, polygon cut-outs and round holes shrink by it; measured from area and perimeter,
    and as the Hausdorff distance to shapely's exact round-join buffer of the nominal material."""
    spec, (_, _, root0), (result, _, root1) = kerf_pair
    k = spec.machine.kerf_mm / 2
    kinds = set()
    for p in result.checked.catalog.types:
        nom = read_contours(root0 / "parts" / f"{p.part_id}_mm.dxf")
        cut = read_contours(root1 / "parts" / f"{p.part_id}_mm.dxf")
        assert [(c.layer, c.dxftype) for c in nom] == [(c.layer, c.dxftype) for c in cut]
        grown = material(nom).buffer(k, quad_segs=64)  # chord error 1.4e-4 mm
        expected = [grown.exterior] + list(grown.interiors)
        for i, (a, b) in enumerate(zip(nom, cut)):
            what = f"{p.part_id} contour {i} ({b.layer} {b.dxftype})"
            outward = b.layer == "CUT_OUTER"
            kinds.add((b.layer, b.dxftype))
            assert offset_from_areas(a.polygon, b.polygon, outward) == pytest.approx(
                k, abs=2e-3), what
            ring = b.polygon.exterior
            near = [e for e in expected if box(*e.bounds).intersects(box(*ring.bounds))]
            d = min(ring.hausdorff_distance(e) for e in near)
            assert d < LENGTH_TOL_MM, f"{what}: {d:.4f} mm from the nominal contour offset by {k} mm"
            if b.circle is not None:
                assert b.circle[:2] == pytest.approx(a.circle[:2], abs=1e-9), what
                assert a.circle[2] - b.circle[2] == pytest.approx(k, abs=1e-9), what
    assert kinds == {("CUT_OUTER", "LWPOLYLINE"), ("CUT_INNER", "LWPOLYLINE"),
                     ("CUT_INNER", "CIRCLE")}


def test_kerf_offset_narrows_each_slots_tool_path_by_a_kerf(kerf_pair):
    """The slots with the offset: the tool path runs half a kerf inside each wall, so the gap
    between the written walls is the slot width less one kerf (the jet takes it back)."""
    spec, _, (result, placed, _) = kerf_pair
    k = spec.machine.kerf_mm / 2
    width = spec.structure.sheet_thickness_mm + spec.machine.slot_clearance_mm
    snaps = snapped_crossings(result.checked.catalog.joints)
    j = result.checked.catalog.joints
    for name, row, rib, stringer, x, y, z_node, *_ in crossings(result, placed):
        arm = (int(j.parts[row, 0]), *np.round(j.position_mm[row], 3)) in snaps
        r = measure_slot(rib, x, z_node, width - 2 * k, from_below=True, snap_arm=arm)
        s = measure_slot(stringer, y, z_node, width - 2 * k, from_below=False)
        assert r.width == pytest.approx(width - 2 * k, abs=LENGTH_TOL_MM), name
        assert s.width == pytest.approx(width - 2 * k, abs=LENGTH_TOL_MM), name


# ------------------------------------------------------------------------------- snap-fits


@pytest.fixture(scope="module", params=["dmw-2017", "naca2412-p30"])
def written_snaps(request, tmp_path_factory):
    """Short wings with snap-fits: the paper's (its links run into the struts) and
    naca2412-p30 (deeper cells: its links run into the next feet's pads)."""
    spec = small_spec(request.param)
    result, placed = write_wing(spec, tmp_path_factory.mktemp("snaps") / request.param)
    return spec, result, placed


def test_snap_fit_barbs_latch_under_the_tongues_on_the_written_parts(written_snaps):
    """Every snap-fit, measured on the written files, on both sides of the slot: each barb
    reaches the spec's depth into the stringer's plane, its latch face (the leg's free end) is
    flat and sits the design gap below each retained cell's tongue end, and each J's measured
    leg width, free leg and free link take the barb aside by its whole reach within the
    allowable strain at the worst case."""
    from fabgen.joints import snap_strain

    spec, result, placed = written_snaps
    j = result.checked.catalog.joints
    sz = j.sizes
    t = spec.structure.sheet_thickness_mm
    z_mid = result.checked.wing.grid.z_mid_mm
    rows = j.of_kind(JointKind.SNAP_FIT)
    assert len(rows) > 0 and {int(s) for s in j.sign[rows]} == {-1, 1}
    for r in rows:
        s = int(j.sign[r])
        x, y, z = j.position_mm[r]
        name = j.names[j.parts[r, 0]]
        rib_poly, rib_m, _ = placed[name]
        latch = s * j.pad_z_mm[r]
        leg_rec, link_rec = j.arm_mm[r]
        for side in (1, -1):  # the +x J, and the -x one turned over onto it
            rib = in_plane(rib_poly, rib_m, 0, s)
            if side < 0:
                rib = shapely.affinity.scale(rib, -1.0, 1.0, origin=(x, 0.0))
            where = (name, round(float(x), 1), side)
            # the barb: the rib's material inside this half of the stringer's plane, under the
            # latch face
            barb = rib.intersection(box(x, latch - 3.0, x + t / 2, latch + sz.snap_gap))
            assert not barb.is_empty, f"no barb at {where}"
            assert barb.bounds[2] - barb.bounds[0] == pytest.approx(sz.snap_barb,
                                                                    abs=LENGTH_TOL_MM), where
            assert barb.bounds[2] == pytest.approx(x + t / 2, abs=LENGTH_TOL_MM), where
            top = barb.bounds[3]  # the latch face
            # square: flat across the whole stringer face it holds, no fillet under the tongue
            tops = []
            for u in np.linspace(barb.bounds[0] + 0.01, barb.bounds[2] - 0.01, 7):
                cut = barb.intersection(LineString([(u, latch - 3.0), (u, latch + sz.snap_gap)]))
                tops.append(cut.bounds[3])
            assert max(tops) - min(tops) <= 2e-3, (where, tops)
            for c in j.parts[r, 1:3]:
                if c < 0:
                    continue
                cell = in_plane(placed[j.names[c]][0], placed[j.names[c]][1], 1, s)
                # the tongue's end: the cell's lowest material in the rib's plane at the node
                runs_ = [lo for lo, hi in vertical_runs(cell, y + (t / 2 - 0.01) * (1 if
                         cell.centroid.x > y else -1)) if hi > latch]
                end = min(runs_)
                assert 0.0 < end - top <= sz.snap_gap + LENGTH_TOL_MM, (j.names[c], end, top)
            # the leg: its width half-way down; free from the latch face down to the link, on
            # the sheet's face or raised clear of it; the link free from the leg to its root
            u_in = x + sz.slot_width / 2
            width = gap_around_material(rib, latch - leg_rec / 2, u_in + 0.01)
            assert width == pytest.approx(sz.snap_width, abs=LENGTH_TOL_MM), where
            beside = u_in + width + sz.radius + 0.1  # past the jet's radius at the leg's foot
            outside = [(lo, hi) for lo, hi in vertical_runs(rib, beside) if hi < latch]
            link_lo, link_top = max(outside, key=lambda run: run[1])
            assert link_top - link_lo == pytest.approx(sz.snap_width, abs=LENGTH_TOL_MM), where
            free_leg = latch - link_top
            assert free_leg == pytest.approx(leg_rec, abs=LENGTH_TOL_MM), where
            roots = runs(rib, LineString([(beside, link_top + 0.05),
                                          (u_in + 1e3, link_top + 0.05)]), 0)
            free_link = min(lo for lo, hi in roots) - (u_in + width)  # to the root's fillet
            assert free_link >= link_rec - sz.radius - LENGTH_TOL_MM, where
            assert link_lo == pytest.approx(latch - leg_rec - sz.snap_width,
                                            abs=LENGTH_TOL_MM), where
            assert link_lo >= s * z_mid + t / 2 - LENGTH_TOL_MM, where
            strain = float(snap_strain(sz, free_leg, free_link + sz.radius))
            assert strain <= spec.joints.allowable_strain * 1.02, (where, strain)


def gap_around_material(poly: Polygon, h: float, u: float) -> float:
    """Width [mm] of the material run of ``poly`` along the horizontal line v = h through u."""
    cut = poly.intersection(LineString([(u - 50.0, h), (u + 50.0, h)]))
    for g in getattr(cut, "geoms", [cut]):
        if g.length > 0 and g.bounds[0] - 1e-9 <= u <= g.bounds[2] + 1e-9:
            return g.bounds[2] - g.bounds[0]
    raise AssertionError(f"no material at ({u}, {h})")


def test_rib_caps_are_cut_as_wide_as_the_frame_models_them(written):
    """Between two surface nodes a rib half is its cap alone: measured square to the surface on
    the written part, it is structure.rib_cap_width_mm (default the narrowest band the outline
    keeps), the width the frame model's rib-cap beams have."""
    from fabgen.wing import rib_cap_width_mm

    spec, result, placed = written
    wing = result.checked.wing
    want = rib_cap_width_mm(spec)
    assert want <= spec.structure.strut_width_mm
    sec = wing.airfoil.inset(spec.skin.thickness_mm)
    j = result.checked.catalog.joints
    cross = j.of_kind(JointKind.SLOT_CROSSING)
    measured = 0
    for name in ("RU@1", "RL@1"):
        poly, m, _ = placed[name]
        s = 1 if name.startswith("RU") else -1
        rib = in_plane(poly, m, 0, s)
        mine = cross[j.parts[cross, 0] == j.names.index(name)]
        xs = np.unique(np.round(j.position_mm[mine, 0], 6))
        for a, b in zip(xs[:-1], xs[1:]):  # half way between neighbouring crossings
            if b - a > 1.01 * wing.grid.pitch_mm:
                continue  # a node without a crossing between (the tube's bearing spoke)
            x = 0.5 * (a + b)
            z = sec.z_upper(np.array([x]))[0] if s > 0 else -sec.z_lower(np.array([x]))[0]
            top = max(hi for lo, hi in vertical_runs(rib, x))
            assert top == pytest.approx(z, abs=LENGTH_TOL_MM)
            (run,) = [(lo, hi) for lo, hi in vertical_runs(rib, x) if hi == top]
            f = sec.z_upper if s > 0 else sec.z_lower
            dz = s * (f(np.array([x + 0.5]))[0] - f(np.array([x - 0.5]))[0])
            square = (run[1] - run[0]) / math.hypot(1.0, dz)  # the band's width square to it
            assert square == pytest.approx(want, abs=0.015), (name, x)  # flattened arcs
            measured += 1
    assert measured >= 4
