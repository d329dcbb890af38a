"""The skin stage of ``fabgen generate``: laser DXFs of the Kapton strips, their film sheets, a
hole-size coupon, previews and ``skin.json``.

Geometry comes from :mod:`fabgen.skin`; this module decides file names, nests the strips on the
film sheets (:func:`fabgen.nest.nest_parts`, rectpack backend: the strips are rectangles but for
their short tongue, and the bounding-box packer is exact enough, fast and deterministic) and
writes through :mod:`fabgen.io.laser_dxf`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from shapely.geometry import box

from fabgen.errors import SpecError
from fabgen.io.laser_dxf import LaserDrawing, merge, transform_circles, transform_ring, \
    write_laser_dxf
from fabgen.joints import JointSet
from fabgen.nest import SheetLayout, nest_parts
from fabgen.parts.flat import FlatPart, flatten_bulge_ring
from fabgen.skin import FILM_MARGIN_MM, LAYER_NAMES, TONGUE_ROOT_FILLET, Skin, SkinCheck, \
    StripType, build_skin, check_skin
from fabgen.stages.output import Stage
from fabgen.wing import WingGeometry

#: the coupon's hole diameters [mm] (FABRICATION.md: 0.6 / 0.7 / 0.8 mm and a 10 mm square)
COUPON_HOLES_MM = (0.6, 0.7, 0.8)
COUPON_SQUARE_MM = 10.0


@dataclass(frozen=True, slots=True, kw_only=True)
class SkinResult:
    """What the skin stage produced: the strips, their checks at zero and target twist, the film
    sheets and the files written."""

    skin: Skin
    checks: tuple[SkinCheck, SkinCheck]
    sheets: tuple[SheetLayout, ...]
    files: tuple[str, ...]


def strip_mark(st: StripType):
    """Where a strip type's id is scored (:func:`fabgen.parts.marks.place_mark` on the film as
    cut), or None."""
    from fabgen.parts.marks import MARK_MARGIN_MM, place_mark

    return place_mark(st.polygon(), st.type_id, MARK_MARGIN_MM)


def strip_drawing(st: StripType, rotation_deg: float = 0.0, dx_mm: float = 0.0,
                  dy_mm: float = 0.0, mark=None) -> LaserDrawing:
    """A strip type's cuts, placed [mm], with its id ``mark`` scored (a :class:`Mark`)."""
    strokes = mark.strokes() if mark is not None else []
    marks = tuple(transform_ring(np.column_stack([s, np.zeros(len(s))]), rotation_deg, dx_mm,
                                 dy_mm)[:, :2] for s in strokes)
    return LaserDrawing(inner=tuple(transform_ring(h, rotation_deg, dx_mm, dy_mm)
                                    for h in st.holes),
                        circles=transform_circles(st.circles, rotation_deg, dx_mm, dy_mm),
                        outlines=(transform_ring(st.outline, rotation_deg, dx_mm, dy_mm),),
                        marks=marks)


def nest_part(st: StripType, radius_mm: float) -> FlatPart:
    """The strip's footprint for the nester (body and tongue, sharp tip) [mm]."""
    shape = box(0.0, st.v_min_mm, st.body_mm, st.v_max_mm)
    if st.tongue_mm > 0:
        h = -float(st.outline[4, 1])
        shape = shape.union(box(st.body_mm - 1.0, -h, st.length_mm, h))
    return FlatPart(part_id=st.type_id, outline=shape, inside_radius_mm=radius_mm,
                    quantity=st.quantity)


def coupon_drawing(skin: Skin, web_mm: float) -> LaserDrawing:
    """A test coupon: a leg-hole pair of each coupon diameter at the design leg spacing, a
    single hole of each, a 10 mm square, and the strips' detent hole as drawn (to try on a
    rib's nub), in one film rectangle [mm]."""
    s = skin.leg_spacing_mm
    pitch = max(s + 1.0, 4.0) + 2 * web_mm
    circles = []
    for i, d in enumerate(COUPON_HOLES_MM):
        x = web_mm + 2.0 + i * pitch
        circles += [(x, 3.0, d / 2), (x, 3.0 + s, d / 2), (x + s, 3.0 + s / 2, d / 2)]
    x_sq = web_mm + 2.0 + len(COUPON_HOLES_MM) * pitch
    a = COUPON_SQUARE_MM
    y_sq = 2.0
    square = np.array([[x_sq, y_sq, 0.0], [x_sq, y_sq + a, 0.0], [x_sq + a, y_sq + a, 0.0],
                       [x_sq + a, y_sq, 0.0]])  # clockwise: an inner cut
    inner = [square]
    x_end = x_sq + a
    detent = next((h for st in skin.types for h in st.holes if not np.any(h[:, 2])), None)
    if detent is not None:  # the first detent hole of the strips, moved beside the square
        lo, hi = detent[:, :2].min(axis=0), detent[:, :2].max(axis=0)
        shift = np.array([x_end + 2 * web_mm + 1.0, y_sq + a / 2]) - [lo[0], (lo[1] + hi[1]) / 2]
        inner.append(np.column_stack([detent[:, :2] + shift, detent[:, 2]]))
        x_end = x_end + 2 * web_mm + 1.0 + (hi[0] - lo[0])
    w, h = x_end + 2 * web_mm + 2.0, y_sq + a + 2.0
    outline = np.array([[0.0, 0.0, 0.0], [w, 0.0, 0.0], [w, h, 0.0], [0.0, h, 0.0]])
    return LaserDrawing(inner=tuple(inner), circles=np.array(circles), outlines=(outline,))


def _draw(path: Path, drawing: LaserDrawing, title: str, size_mm: tuple[float, float],
          sheet: tuple[float, float] | None = None,
          detail: tuple[float, float, float, float] | None = None) -> None:
    """A preview PNG of a laser drawing: the film yellow, inner cuts blue, outlines red, size in
    the title and a scale bar (:mod:`fabgen.stages.raster`); ``detail`` (x0, x1, y0, y1) [mm]
    adds an enlarged view of that window below."""
    from fabgen.stages.raster import Picture, View

    dpi = 110.0
    pt = dpi / 72.0
    W = round(12.0 * dpi)
    margin = 0.2 * dpi
    outer = [flatten_bulge_ring(r, 0.05) for r in drawing.outlines]
    inner = [flatten_bulge_ring(r, 0.01) for r in drawing.inner]
    circles = np.asarray(drawing.circles, dtype=np.float64).reshape(-1, 3)
    lo = np.min([r.min(axis=0) for r in outer], axis=0)
    hi = np.max([r.max(axis=0) for r in outer], axis=0)
    if sheet is not None:
        lo, hi = np.minimum(lo, 0.0), np.maximum(hi, sheet)
    pad = 0.02 * (hi - lo).max()
    window = (lo[0] - pad, lo[1] - pad, hi[0] + pad, hi[1] + pad)
    view_w = W - 2 * margin
    view_h = float(np.clip(view_w * (window[3] - window[1]) / (window[2] - window[0]),
                           0.3 * dpi, 8.0 * dpi))
    top, line = 0.42 * dpi, 0.32 * dpi
    detail_top = top + view_h + line + 0.3 * dpi
    detail_h = 2.8 * dpi
    H = round(detail_top + detail_h + line if detail else top + view_h + line)
    pic = Picture(W, H)
    view = View.fit(window, (margin, top, W - margin, top + view_h))

    def film(layer, v) -> None:
        closed = [np.vstack([r, r[:1]]) for r in outer]
        holes = [np.vstack([r, r[:1]]) for r in inner]
        layer.polygons(v.px_many(closed), fill="#f3d27a", colour="#ff0000", width=0.6 * pt)
        layer.polygons(v.px_many(holes), fill="#ffffff", colour="#0000ff", width=0.4 * pt)
        layer.circles(v.px(circles[:, :2]), circles[:, 2] * v.scale, colour="#0000ff",
                      width=0.4 * pt, fill="#ffffff")

    film(pic, view)
    if sheet is not None:
        pic.rectangle(tuple(view.px(np.array([[0.0, sheet[1]], [sheet[0], 0.0]])).ravel()),
                      colour="#808080", width=0.8 * pt)
    pic.text(W / 2, 0.1 * dpi, title, size=10 * pt, anchor="ma")
    pic.scale_and_size(view, view.box[3] + 0.5 * line, size_mm, left=margin, right=W - margin,
                       size=7.5 * pt, what="sheet" if sheet is not None else "strip")
    if detail:
        box = (margin, detail_top, W - margin, detail_top + detail_h)
        zoom = View.fit((detail[0], detail[2], detail[1], detail[3]), box, grow=True)
        film(pic.clip(box), zoom)
        pic.rectangle(box, colour="#bbbbbb", width=0.6 * pt)
        pic.text(W / 2, detail_top - 0.05 * dpi, "detail: the upper end, its detent hole and"
                 " the hook end (tongue)", size=9 * pt, anchor="md")
        pic.scale_bar(zoom, margin, box[3] + 0.5 * line, max_px=0.25 * view_w, size=7.5 * pt)
    pic.write_png(path)


def _check_record(c: SkinCheck) -> dict:
    return {"twist_deg": c.twist_deg, "pin_error_max_mm": round(c.pin_error_max_mm, 6),
            "pin_sites": c.pin_sites, "pin_hole_pairs": c.pin_pairs,
            "leg_clearance_min_mm": round(c.leg_clearance_min_mm, 6),
            "overlap_min_mm": round(c.overlap_min_mm, 6),
            "step_max_mm": round(c.step_max_mm, 6), "step_min_mm": round(c.step_min_mm, 6)}


def skin_record(skin: Skin, checks, sheets, wing: WingGeometry) -> dict:
    """skin.json: strip types, strips, pins, slides, film sheets, mass and the checks."""
    sk = wing.spec.skin
    return {
        "units": "mm", "film": {"thickness_mm": sk.thickness_mm,
                                "density_kg_m3": sk.density_kg_m3},
        "wrap": "one strip per rib from the trailing edge along the lower surface, round the"
                " leading edge, over the upper surface to the trailing edge; the upper end's"
                " tongue (hook end) folds round the trailing edge onto the lower detent",
        "splice": {"lap_mm": sk.splice_lap_mm, "spliced": skin.spliced,
                   "how": "a strip longer than the film sheet is cut in pieces that lap over a"
                          " pin site, one pin through both; the piece nearer the leading edge"
                          " (along the wrap) lies outside"},
        "layers": {"lower": "even ribs, on the frame (mid-surface airfoil - t/2)",
                   "upper": "odd ribs, on the lower strips (mid-surface airfoil + t/2)"},
        "width_mm": round(skin.width_mm, 6), "twist_allowance_mm": skin.allowance_mm,
        "pin_leg_spacing_mm": skin.leg_spacing_mm, "pin_diameter_mm": skin.pin_diameter_mm,
        "pin_holes": skin.n_pin_holes, "pins": skin.n_pins,
        "slide": {"twist_rate_deg_per_m": round(np.degrees(skin.twist_rate_rad_mm) * 1e3, 6),
                  "at_holes_max_mm": round(skin.pin_slide_max_mm, 6),
                  "slotted": skin.slotted, "zero": "on each rib's line (v = 0): a section"
                  " turns rigidly and the strip follows its rib",
                  "strip_edges_max_mm": round(skin.edge_slide_max_mm, 6),
                  "between_neighbours_max_mm": round(skin.seam_slide_max_mm, 6),
                  "film_strain_to_follow_max": round(skin.film_strain_max, 6)},
        "types": [{"id": t.type_id, "file": f"skin/strip-{i + 1:02d}_mm.dxf",
                   "layer": LAYER_NAMES[t.layer], "quantity": t.quantity,
                   "piece": [t.piece + 1, t.pieces], "u_start_mm": round(t.u_start_mm, 4),
                   "length_mm": round(t.length_mm, 4), "body_mm": round(t.body_mm, 4),
                   "tongue_mm": round(t.tongue_mm, 4),
                   "v_mm": [round(t.v_min_mm, 4), round(t.v_max_mm, 4)],
                   "pin_sites": len(t.pin_u_mm), "holes": t.n_holes,
                   "area_mm2": round(t.area_mm2, 3),
                   "mass_g": round(t.area_mm2 * sk.thickness_mm * sk.density_kg_m3 * 1e-6, 5)}
                  for i, t in enumerate(skin.types)],
        "strips": [{"name": s.name, "rib": s.rib, "y_mm": round(s.y_rib_mm, 6),
                    "type": s.type_id, "mirrored": s.mirrored} for s in skin.strips],
        "mass_g": round(skin.mass_kg * 1e3, 4), "area_mm2": round(skin.area_mm2, 2),
        "checks": [_check_record(c) for c in checks],
        "sheets": [{"file": f"skin/sheet-{s.sheet_index + 1:02d}_mm.dxf",
                    "size_mm": [s.width_mm, s.height_mm],
                    "utilisation": round(s.utilisation, 4),
                    "placements": [[p.part_id, p.instance_index, p.rotation_deg,
                                    round(p.dx_mm, 4), round(p.dy_mm, 4)]
                                   for p in s.placements]} for s in sheets],
        "coupon": "skin/coupon_mm.dxf",
    }


def write_skin(stage: Stage, wing: WingGeometry, joints: JointSet, *, pictures: bool = True,
               progress: Callable[[str], None] | None = None) -> SkinResult:
    """Write skin/strip-NN_mm.dxf, skin/sheet-NN_mm.dxf, skin/coupon_mm.dxf, their previews
    and skin.json."""
    say = progress or (lambda msg: None)
    sk = wing.spec.skin
    skin = build_skin(wing, joints)
    checks = (check_skin(skin, joints, wing, 0.0),
              check_skin(skin, joints, wing, wing.spec.requirements.target_twist_deg))
    files = []
    marks = {st.type_id: strip_mark(st) if sk.score_ids else None for st in skin.types}
    for i, st in enumerate(skin.types):
        rel = f"skin/strip-{i + 1:02d}_mm.dxf"
        drawing = strip_drawing(st, mark=marks[st.type_id])
        write_laser_dxf(stage.path(rel), drawing)
        files.append(rel)
        if pictures:
            piece = f", piece {st.piece + 1} of {st.pieces}" if st.pieces > 1 else ""
            _draw(stage.path(f"preview/skin/strip-{i + 1:02d}.png"), drawing,
                  f"strip type {st.type_id} ({LAYER_NAMES[st.layer]} layer{piece}) x"
                  f" {st.quantity}: {st.length_mm:.2f} x {st.width_mm:.2f} mm,"
                  f" {len(st.pin_u_mm)} pin sites, {st.n_holes} holes",
                  (st.length_mm, st.width_mm),
                  detail=(st.body_mm - 40.0, st.length_mm + 2.0, -7.0, 7.0)
                  if st.tongue_mm > 0 else None)

    say(f"nesting {len(skin.strips)} skin strips on {sk.sheet_length_mm:g} x"
        f" {sk.sheet_width_mm:g} mm film sheets")
    radius = TONGUE_ROOT_FILLET * sk.min_web_mm
    for st in skin.types:
        for name, have, need in (("sheet_length_mm", sk.sheet_length_mm, st.length_mm),
                                 ("sheet_width_mm", sk.sheet_width_mm, st.width_mm)):
            if need + 2 * FILM_MARGIN_MM > have:
                raise SpecError(f"skin.{name} = {have:g}: strip {st.type_id} is"
                                f" {st.length_mm:.1f} x {st.width_mm:.1f} mm; the film sheet"
                                f" must be >= {need + 2 * FILM_MARGIN_MM:.1f} mm"
                                f" ({FILM_MARGIN_MM:g} mm margins)")
    by = skin.by_id()
    sheets = nest_parts([nest_part(st, radius) for st in skin.types],
                        sheet_width_mm=sk.sheet_length_mm, sheet_height_mm=sk.sheet_width_mm,
                        spacing_mm=sk.min_web_mm, margin_mm=FILM_MARGIN_MM, backend="rectpack",
                        rotations_deg=(0.0, 180.0))
    for s in sheets:
        rel = f"skin/sheet-{s.sheet_index + 1:02d}_mm.dxf"
        drawing = merge([strip_drawing(by[p.part_id], p.rotation_deg, p.dx_mm, p.dy_mm,
                                       marks[p.part_id]) for p in s.placements])
        write_laser_dxf(stage.path(rel), drawing)
        files.append(rel)
        if pictures:
            _draw(stage.path(f"preview/skin/sheet-{s.sheet_index + 1:02d}.png"), drawing,
                  f"film sheet {s.sheet_index + 1} of {len(sheets)}: {s.width_mm:g} x"
                  f" {s.height_mm:g} mm, {len(s.placements)} strips,"
                  f" {100 * s.utilisation:.0f} % used", (s.width_mm, s.height_mm),
                  sheet=(s.width_mm, s.height_mm))
    coupon = coupon_drawing(skin, sk.min_web_mm)
    write_laser_dxf(stage.path("skin/coupon_mm.dxf"), coupon)
    files.append("skin/coupon_mm.dxf")
    stage.write_json("skin.json", skin_record(skin, checks, sheets, wing))
    return SkinResult(skin=skin, checks=checks, sheets=tuple(sheets), files=tuple(files))
