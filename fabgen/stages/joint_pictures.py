"""Pictures of the joints as the placed parts make them.

* ``preview/joints/snap-fit.png`` (:func:`snap_fit_picture`): one snap-fit crossing in two
  sections, drawn from the part solids' outlines placed by their 4 x 4 transforms (what the fit
  check tests): in the rib's plane (x, z) the rib half and the stringer cells' material where
  they pass through the rib's thickness (the tongue in the rib's slot, the barb latching under
  its end); in the stringer's plane (y, z) the stringer cells and the rib's material where it
  passes through theirs. The title gives the arm, the barb and the latch as measured
  (:func:`fabgen.model3d.snap_engagement`).
* ``assembly/joint-*.png`` (:func:`draw_closeups`): one close-up per kind of step, linked from
  assembly.md / .html beside the first step that makes that joint: a rib half going onto its
  stringer (:func:`rib_closeup`), a foot's cable tie (:func:`tie_closeup`), a skin pin
  (:func:`pin_closeup`) and the tip cap on the tube (:func:`tip_cap_closeup`). See the section
  "close-ups" below for how they are drawn.

Every picture is drawn by :mod:`fabgen.stages.raster` (Pillow, no matplotlib): the same input
gives the same bytes, with no timestamp or other metadata in the PNG.
"""

from __future__ import annotations

import os

import numpy as np
import shapely
from shapely.geometry import LineString, box

from fabgen.joints import KINDS, JointKind, JointSet, snap_strain
from fabgen.model3d import PlacedWing, _boxes, snap_engagement

RIB_FILL, STRINGER_FILL, EDGE = "#9fb8d6", "#e8a0a0", "#333333"
#: the window around the node [mm]: half its width, and below the latch / above the surface
HALF_WIDTH_MM, BELOW_MM, ABOVE_MM = 8.0, 2.0, 1.5


def _in_plane(placed: PlacedWing, k: int, h_row: int) -> shapely.Geometry:
    """Instance ``k``'s material in its own plane as (wing coordinate ``h_row``, z) [mm]."""
    m = placed.matrices[k]
    poly = placed.type_polygons[placed.type_ids[k]]
    return shapely.affinity.affine_transform(poly, [m[h_row, 0], m[h_row, 1], m[2, 0], m[2, 1],
                                                    m[h_row, 3], m[2, 3]])


def _through(poly: shapely.Geometry, at: float, half: float, window) -> list[np.ndarray]:
    """Where ``poly`` (another part, in its own plane) passes through a plate of thickness 2 half
    centred on ``at``: its material along the two faces, as rectangles in the viewed plane
    (across the plate: at +- half) [mm]."""
    out = []
    for face in (at - half + 1e-3, at + half - 1e-3):
        cut = poly.intersection(LineString([(face, window[1]), (face, window[3])]))
        for g in getattr(cut, "geoms", [cut]):
            if g.length > 0:
                lo, hi = g.bounds[1], g.bounds[3]
                out.append((lo, hi))
    merged = shapely.union_all([box(-half, lo, half, hi) for lo, hi in out]) if out else None
    if merged is None or merged.is_empty:
        return []
    return [np.asarray(g.exterior.coords) for g in getattr(merged, "geoms", [merged])]


def _loops(geom) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(exteriors, holes) of a (multi)polygon as coordinate arrays."""
    ext, holes = [], []
    for g in getattr(geom, "geoms", [geom]):
        if g.geom_type != "Polygon" or g.is_empty:
            continue
        ext.append(np.asarray(g.exterior.coords))
        holes += [np.asarray(r.coords) for r in g.interiors]
    return ext, holes


def snap_fit_picture(path: str | os.PathLike, placed: PlacedWing, joints: JointSet,
                     thickness_mm: float, dpi: int = 150) -> bool:
    """Draw the first upper snap-fit crossing, one at an interior rib where there is one (see
    the module docstring); False when the wing has none."""
    from fabgen.stages.raster import Picture, View

    rows, reach, gap = snap_engagement(placed, joints, thickness_mm)
    upper = [i for i, r in enumerate(rows) if joints.sign[r] > 0]
    if not upper:
        return False
    both = [i for i in upper if joints.parts[rows[i], 2] >= 0]  # an interior rib: two cells
    i = (both or upper)[0]
    r = int(rows[i])
    rib, cells = int(joints.parts[r, 0]), [int(c) for c in joints.parts[r, 1:3] if c >= 0]
    x, y, _ = joints.position_mm[r]
    sz = joints.sizes
    t = thickness_mm
    leg, link = (float(v) for v in joints.arm_mm[r])
    z_lo = joints.pad_z_mm[r] - leg - sz.snap_width - BELOW_MM  # under the link
    z_hi = joints.surface_z_mm[r] + ABOVE_MM
    pt = dpi / 72.0
    W, H = round(8.0 * dpi), round(4.9 * dpi)
    top, bottom, margin = 1.0 * dpi, H - 0.45 * dpi, 0.25 * dpi
    pic = Picture(W, H)
    panels = (("in the rib's plane", 0, x, [rib], cells, 1),
              ("in the stringers' plane", 1, y, cells, [rib], 0))
    for n, (what, h_row, centre, mine, others, o_row) in enumerate(panels):
        window = (centre - HALF_WIDTH_MM, z_lo, centre + HALF_WIDTH_MM, z_hi)
        left = margin + n * W / 2
        view = View.fit(window, (left, top, left + W / 2 - 2 * margin, bottom))
        clip = box(*window)
        own = shapely.union_all([_in_plane(placed, k, h_row) for k in mine]).intersection(clip)
        ext, holes = _loops(own)
        pic.polygons(view.px_many(ext), fill=RIB_FILL if h_row == 0 else STRINGER_FILL,
                     colour=EDGE, width=0.6 * pt)
        pic.polygons(view.px_many(holes), fill="#ffffff", colour=EDGE, width=0.6 * pt)
        # the other parts' material where it passes through this part's thickness
        at = joints.position_mm[r, o_row]
        for k in others:
            seen = _in_plane(placed, k, o_row)
            loops = _through(seen, at, t / 2, (0, window[1], 0, window[3]))
            loops = [lp + [centre, 0.0] for lp in loops]
            pic.polygons(view.px_many(loops), fill=STRINGER_FILL if h_row == 0 else RIB_FILL,
                         colour=EDGE, width=0.6 * pt)
        pic.text(left + (W / 2 - 2 * margin) / 2, top - 0.08 * dpi, what, size=8 * pt,
                 anchor="md")
        pic.scale_bar(view, left, bottom + 0.2 * dpi, max_px=0.3 * (W / 2), size=7 * pt)
    names = joints.names
    title = (f"snap-fit: {names[rib]} on {' + '.join(names[c] for c in cells)} at"
             f" x = {x:.1f}, y = {y:.1f} mm")
    sub = (f"two Js: {sz.snap_width:g} x {leg:.1f} mm legs, {link:.1f} mm links; barbs"
           f" {reach[i]:.2f} mm in, {gap[i]:.2f} mm under the tongue (measured); worst-case strain"
           f" {100 * float(snap_strain(sz, leg, link)):.2f} %")
    pic.text(W / 2, 0.08 * dpi, title, size=9.5 * pt, anchor="ma")
    pic.text(W / 2, 0.33 * dpi, sub, size=7.5 * pt, anchor="ma")
    pic.legend(W - margin, 0.58 * dpi, [("rib half", RIB_FILL, 6 * pt, False),
                                        ("stringer cells", STRINGER_FILL, 6 * pt, False)],
               size=7 * pt)
    pic.write_png(path)
    return True


# ------------------------------------------------------------------------------ close-ups
#
# One close-up per kind of step, written as assembly/joint-*.png and shown in assembly.md /
# .html beside the first step that makes that joint. Each is drawn from the prisms the fit
# check tests (:func:`fabgen.model3d._prisms`: every placed part an outline extruded through its
# thickness, the tube an annulus, the tip cap its cut outline): a view is a slab of the wing
# between two depths, each prism's material inside the slab seen along the depth axis (a part
# lying across the view: its outline; a part standing in the view's axes: its extent through its
# thickness times its material inside the slab). A thin slab is a true section. The hardware
# (the cable tie's band, the skin pin) is drawn where the joint records and the skin put it: the
# tie through the foot holes at ``tie_v`` and the sheet's hole pair at ``tie_off``, the pin's legs
# through the strip's hole pair as :func:`fabgen.skin.wrap` puts it on the wing.

#: close-up page [in] and resolution [1/in]
CLOSEUP_IN = (9.6, 5.0)
#: half the width of a close-up's window [mm]
CLOSEUP_HALF_MM = 6.0
CLOSEUP_DPI = 125
SHEET_FILL, TUBE_FILL, CAP_FILL = "#a9d3a0", "#9a9a9a", "#e6c86e"
FILM_FILL, FILM_EDGE = "#cdb8e8", "#6a3d9a"
TIE_COLOUR, TIE_EDGE = "#f28e1c", "#8a4a00"
PIN_COLOUR = "#3a3a3a"
LABEL_COLOUR = "#202020"
KIND_FILL = {"rib_upper": RIB_FILL, "rib_lower": RIB_FILL, "stringer_upper": STRINGER_FILL,
             "stringer_lower": STRINGER_FILL, "spar_sheet": SHEET_FILL,
             "rib_inner": RIB_FILL, "stringer_inner": STRINGER_FILL,
             "torque_tube": TUBE_FILL, "tip_cap": CAP_FILL}
#: a section's slab: this thick [mm]
SECTION_MM = 0.01

#: the close-ups: file (under the output), what it shows (the caption's start)
CLOSEUP_FILES = {"rib": "assembly/joint-rib.png", "tie": "assembly/joint-tie.png",
                 "pin": "assembly/joint-skin-pin.png", "cap": "assembly/joint-tip-cap.png"}


def _swap(geom):
    return shapely.affinity.affine_transform(geom, [0, 1, 1, 0, 0, 0])


def _seen(pr, k: int, view: tuple[int, int], depth: int, lo: float, hi: float,
          offset=None):
    """Prism ``k``'s material between depths ``lo`` and ``hi`` [mm] along wing axis ``depth``,
    seen along it, in the view's wing axes ``view`` (h, v) [mm]; None where it has none there.
    ``offset`` (3,) [mm] moves the prism first (a part not yet in its seat)."""
    h, v = view
    a0, a1 = (int(a) for a in pr.axes[k])
    n = int(pr.normal[k])
    poly = pr.polys[k]
    e0, e1 = (float(e) for e in pr.extent[k])
    if offset is not None:
        off = np.asarray(offset, dtype=np.float64)
        poly = shapely.affinity.translate(poly, off[a0], off[a1])
        e0, e1 = e0 + off[n], e1 + off[n]
    if n == depth:  # lying across the view: its outline, where the slab holds it
        if e1 <= lo or e0 >= hi:
            return None
        return poly if (a0, a1) == (h, v) else _swap(poly)
    i_d = 0 if a0 == depth else 1  # the polygon's coordinate along the depth
    big = 1e6
    strip = box(lo, -big, hi, big) if i_d == 0 else box(-big, lo, big, hi)
    cut = poly.intersection(strip)
    rects = []
    for g in getattr(cut, "geoms", [cut]):
        if g.is_empty or g.area <= 0:
            continue
        b = g.bounds
        o0, o1 = b[1 - i_d], b[3 - i_d]
        rects.append(box(e0, o0, e1, o1) if n == h else box(o0, e0, o1, e1))
    return shapely.union_all(rects) if rects else None


def _near(boxes: np.ndarray, lo, hi) -> np.ndarray:
    """(k,) indices of the (n, 6) boxes that reach into the box lo..hi (3,) [mm]."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    return np.flatnonzero(np.all((boxes[:, :3] < hi) & (boxes[:, 3:] > lo), axis=1))


def _fill(pic, view, geom, fill: str, pt: float, edge: str = EDGE) -> None:
    """A (multi)polygon [mm] filled, its holes white, clipped to the view's window."""
    if geom is None:
        return
    geom = geom.intersection(box(view.x0, view.y0, view.x1, view.y1))
    ext, holes = _loops(geom)
    pic.polygons(view.px_many(ext), fill=fill, colour=edge, width=0.6 * pt)
    pic.polygons(view.px_many(holes), fill="#ffffff", colour=edge, width=0.6 * pt)


def _layout(windows, labels, W: int, top: float, bottom: float, gap: float, pt: float) -> list:
    """One :class:`~fabgen.stages.raster.View` per window [mm], side by side on a page ``W`` px
    wide between heights ``top`` and ``bottom`` [px], each followed by room for its labels
    (``labels``: per window, the texts :func:`_annotate` writes right of it), all at the one
    largest scale that shows every window whole."""
    from fabgen.stages.raster import View, text_width

    room = [max([text_width(t, LABEL_PT * pt) for t in texts], default=-LEADER_PX) + LEADER_PX
            for texts in labels]
    n = len(windows)
    widths = [w[2] - w[0] for w in windows]
    s = min((W - gap * (n + 1) - sum(room)) / sum(widths),
            min((bottom - top) / (w[3] - w[1]) for w in windows))
    x = (W - (s * sum(widths) + sum(room) + gap * (n - 1))) / 2
    views = []
    for w, r in zip(windows, room):
        views.append(View(*w, s, x, top))
        x += (w[2] - w[0]) * s + r + gap
    return views


#: label text size [pt] and the shortest leader [px]
LABEL_PT, LEADER_PX = 7.5, 22.0


def _annotate(pic, view, labels, pt: float, y_min: float = -1e9) -> None:
    """Labels with leaders: ``labels`` ((text, (h, v) [mm] the point it names), ...), written
    right of the view in the order of their points' heights, stacked so they do not overlap,
    none above page height ``y_min`` [px]."""
    size = LABEL_PT * pt
    right = view.box[2]
    at = view.px(np.array([p for _, p in labels])) if labels else np.zeros((0, 2))
    y_prev = y_min - 1.45 * size
    for i in np.argsort(at[:, 1], kind="stable"):
        y = max(at[i, 1], y_prev + 1.45 * size)
        y_prev = y
        x_text = right + LEADER_PX
        pic.segments(np.array([[[x_text - 3.0, y], at[i]]]), colour=LABEL_COLOUR, width=0.5 * pt)
        pic.circles(at[i], 1.3 * pt, colour=None, fill=LABEL_COLOUR)
        pic.text(x_text, y, labels[i][0], size=size, anchor="lm", colour=LABEL_COLOUR)


def _arrow(pic, start_px, end_px, pt: float, colour: str = LABEL_COLOUR) -> None:
    a, b = np.asarray(start_px, dtype=np.float64), np.asarray(end_px, dtype=np.float64)
    d = b - a
    d /= max(np.hypot(*d), 1e-9)
    n = np.array([-d[1], d[0]])
    head = 5.0 * pt
    pic.segments(np.array([[a, b - d * head * 0.8]]), colour=colour, width=1.2 * pt)
    pic.polygons([np.array([b, b - d * head + n * head * 0.45, b - d * head - n * head * 0.45])],
                 fill=colour)


def _page(dpi: int):
    from fabgen.stages.raster import Picture

    W, H = round(CLOSEUP_IN[0] * dpi), round(CLOSEUP_IN[1] * dpi)
    return Picture(W, H), W, H, dpi / 72.0


def _captions(pic, views, captions, H: int, dpi: int, pt: float) -> None:
    """Each view's caption above it, and a scale bar under the first view [px]."""
    for view, what in zip(views, captions):
        pic.text((view.box[0] + view.box[2]) / 2, view.box[1] - 0.06 * dpi, what, size=8 * pt,
                 anchor="md")
    pic.scale_bar(views[0], views[0].box[0], H - 0.22 * dpi,
                  max_px=views[0].box[2] - views[0].box[0], size=7 * pt)


def _titles(pic, W: int, dpi: int, pt: float, title: str, sub: str, legend) -> None:
    pic.text(W / 2, 0.07 * dpi, title, size=9.5 * pt, anchor="ma")
    pic.text(W / 2, 0.3 * dpi, sub, size=7.5 * pt, anchor="ma")
    pic.legend(W - 0.2 * dpi, 0.55 * dpi, [(lb, c, 6 * pt, False) for lb, c in legend],
               size=7 * pt)


def _draw_slab(pic, view, pr, kinds, idx, plane, depth, lo, hi, pt, offsets=None) -> None:
    """Every prism of ``idx`` seen in the slab, parts lying across the view first (their
    outlines, holes white), then those standing in it (their sections) on top."""
    offsets = offsets or {}
    seen = [(k, _seen(pr, k, plane, depth, lo, hi, offsets.get(k))) for k in idx]
    across = [(k, g) for k, g in seen if g is not None and int(pr.normal[k]) == depth]
    along = [(k, g) for k, g in seen if g is not None and int(pr.normal[k]) != depth]
    for k, g in across + along:
        _fill(pic, view, g, KIND_FILL.get(kinds[k], "#dddddd"), pt)


# ----------------------------------------------------------------------- (a) rib on stringers


def _rib_row(joints: JointSet, rows: np.ndarray) -> int | None:
    """The crossing to show among a step's joint rows: its first upper snap-fit (the rib's barb
    under the tongue), else its first upper slot crossing, else any crossing."""
    k_snap, k_cross = (KINDS.index(k) for k in (JointKind.SNAP_FIT, JointKind.SLOT_CROSSING))
    for want in ((k_snap, 1), (k_cross, 1), (k_snap, -1), (k_cross, -1)):
        got = [int(r) for r in rows if joints.kind[r] == want[0] and joints.sign[r] == want[1]]
        if got:
            return got[0]
    return None


def _way(d) -> str:
    """A move's direction in words (as the assembly text puts it)."""
    words = {(0, 0, -1): "down", (0, 0, 1): "up", (0, 1, 0): "along +y", (0, -1, 0): "along -y",
             (1, 0, 0): "aft", (-1, 0, 0): "forward"}
    return words.get(tuple(int(round(v)) for v in d), "in")


def _move_arrow(pic, view, d, length_mm: float, pt: float) -> float:
    """An arrow at the top right of ``view`` along the move ``d`` (its (x, z) in the view's
    axes), with the move in words; returns the page height below it [px]."""
    x = view.box[2] + 0.5 * LEADER_PX
    dv = np.array([d[0], -d[2]]) * length_mm * view.scale
    y0 = view.box[1] + max(0.0, -dv[1])
    _arrow(pic, (x - min(dv[0], 0.0), y0), (x - min(dv[0], 0.0) + dv[0], y0 + dv[1]), pt)
    pic.text(x + 0.4 * LEADER_PX, y0 + dv[1] / 2, f"push {_way(d)}", size=LABEL_PT * pt,
             anchor="lm", colour=LABEL_COLOUR)
    return y0 + max(dv[1], 0.0) + LABEL_PT * pt


def rib_closeup(path, pr, placed: PlacedWing, joints: JointSet, row: int,
                direction, dpi: int = CLOSEUP_DPI) -> None:
    """A rib half going onto its stringer at crossing ``row`` (a slot crossing or snap-fit):
    in the rib's plane before (lifted clear, against ``direction`` (3,), its move; its seat
    dashed) and seated, and in the stringer's plane seated; the slot, the seat, the tongue, the
    arm and the barb named where the parts have them."""
    sz = joints.sizes
    t = sz.sheet
    snap = joints.kind[row] == KINDS.index(JointKind.SNAP_FIT)
    rib = int(joints.parts[row, 0])
    cells = [int(c) for c in joints.parts[row, 1:3] if c >= 0]
    x, y, _ = joints.position_mm[row]
    s = float(joints.sign[row])
    seat, surf, pad = joints.seat_z_mm[row], joints.surface_z_mm[row], joints.pad_z_mm[row]
    leg, link = (float(v) for v in joints.arm_mm[row]) if snap else (0.0, 0.0)
    low = pad - s * ((leg + sz.snap_width) if snap else 0.0)  # the rib's lowest point
    z_far, z_out = low - s * BELOW_MM, surf + s * ABOVE_MM
    d = np.asarray(direction if direction is not None else (0.0, 0.0, -s), dtype=np.float64)
    lift = abs(seat - low) + 1.5  # the rib's lowest point clear of the tongue's top (the seat)
    offset = -d * lift
    half = CLOSEUP_HALF_MM
    win_rib = (x - half, min(z_far, z_out), x + half, max(z_far, z_out))
    z_lift = z_out + offset[2]
    win_go = (win_rib[0], min(win_rib[1], z_lift), win_rib[2], max(win_rib[3], z_lift))
    win_str = (y - half, win_rib[1], y + half, win_rib[3])
    r_lo, r_hi = (float(e) for e in pr.extent[rib])
    c_lo, c_hi = (float(e) for e in pr.extent[cells[0]])
    near = [rib] + cells
    # what is where, from the seated parts
    rib_poly = _seen(pr, rib, (0, 2), 1, r_lo, r_hi)
    in_slab = [g for g in (_seen(pr, c, (0, 2), 1, r_lo, r_hi) for c in cells) if g is not None]
    tongue = shapely.union_all(in_slab).intersection(
        box(x - t, min(seat, low) - 1, x + t, max(seat, low) + 1)) if in_slab else None
    end = seat if tongue is None or tongue.is_empty else (
        tongue.bounds[1] if s > 0 else tongue.bounds[3])  # the tongue's end, nearest the sheet
    labels_go = [("the rib's slot", (x, (seat + pad) / 2 + offset[2])),
                 ("the stringer's tongue", (x, (seat + end) / 2))]
    labels_rib = [("seat", (x, seat)), ("tongue in the rib's slot", (x, (seat + end) / 2))]
    labels_str = [("rib in the stringer's slot", (y, (seat + surf) / 2)), ("seat", (y, seat))]
    if snap:
        reach = 3.0 * (sz.snap_flat + sz.snap_ramp + sz.snap_gap)
        barb = rib_poly.intersection(box(x - t / 2, min(end, end - s * reach), x + t / 2,
                                         max(end, end - s * reach)))
        if not barb.is_empty:
            bx, bz = barb.centroid.x, barb.centroid.y
            side = 1.0 if bx >= x else -1.0
            labels_rib.append(("barb under the tongue's end", (bx, bz)))
            labels_rib.append(("snap-fit arm", (x + side * (sz.slot_width / 2 + sz.snap_width / 2),
                                                pad - s * leg / 2)))
            labels_str.append(("barb under the tongue", (y, bz)))
    pic, W, H, pt = _page(dpi)
    views = _layout([win_go, win_rib, win_str], [[f"push {_way(d)}"] + [lb for lb, _ in labels_go],
                                                 [lb for lb, _ in labels_rib],
                                                 [lb for lb, _ in labels_str]],
                    W, 0.85 * dpi, H - 0.45 * dpi, 0.15 * dpi, pt)
    # in the rib's plane (x, z): its outline, the stringer's material inside its slab
    _draw_slab(pic, views[0], pr, placed.kinds, near, (0, 2), 1, r_lo + offset[1],
               r_hi + offset[1], pt, {rib: offset})
    ext, _ = _loops(rib_poly.intersection(box(*win_go)))
    pic.polylines([np.vstack([r, r[:1]]) for r in views[0].px_many(ext)], colour="#777777",
                  width=0.6 * pt, dash=(2 * pt, 1.5 * pt))
    below = _move_arrow(pic, views[0], d, 0.6 * lift, pt)
    _annotate(pic, views[0], labels_go, pt, below)
    _draw_slab(pic, views[1], pr, placed.kinds, near, (0, 2), 1, r_lo, r_hi, pt)
    # in the stringer's plane (y, z): its outline, the rib's material inside its slab
    _draw_slab(pic, views[2], pr, placed.kinds, near, (1, 2), 0, c_lo, c_hi, pt)
    _annotate(pic, views[1], labels_rib, pt)
    _annotate(pic, views[2], labels_str, pt)
    _captions(pic, views, ("going on (seat dashed)", "seated: in the rib's plane",
                           "in the stringer's plane"), H, dpi, pt)
    names = joints.names
    title = (f"rib half onto its stringer: {names[rib]} onto {' + '.join(names[c] for c in cells)}"
             f" at x = {x:.1f}, y = {y:.1f} mm")
    sub = (f"slot {sz.slot_width:.2f} mm wide for the {t:g} mm plate, seat at z = {seat:.2f} mm"
           f" cut {sz.seat_gap:.2f} mm open"
           + (f"; snap-fit leg {sz.snap_width:g} x {leg:.1f} mm on a {link:.1f} mm link, barb"
              f" {sz.snap_barb:.2f} mm" if snap else "; no snap-fit at this crossing"))
    _titles(pic, W, dpi, pt, title, sub, [("rib half", RIB_FILL), ("stringer", STRINGER_FILL)])
    pic.write_png(path)


# ----------------------------------------------------------------------------- (b) a foot tie


def _tie_row(joints: JointSet, rows: np.ndarray) -> int | None:
    """The tie to show among a step's joint rows: its first tied rib foot with both halves on
    the sheet, else its first tied foot."""
    k_foot = KINDS.index(JointKind.FOOT_ON_SHEET)
    feet = [int(r) for r in rows if joints.kind[r] == k_foot and joints.tied[r]]
    rib = [r for r in feet if joints.parts[r, 0] >= 0 and joints.parts[r, 2] >= 0
           and joints.instances[joints.parts[r, 0]].kind.family.name == "RIB"]
    return (rib or feet or [None])[0]


def tie_loop_mm(centre_mm: float, z_mid_mm: float, sizes, bend_radius_mm: float,
                thickness_mm: float, n_arc: int = 12) -> np.ndarray:
    """(m, 2) closed centreline [mm] of a foot's cable tie in the section across the halves:
    through the upper half's foot hole (``tie_v`` above the sheet's centre plane), down through
    the sheet's hole beside the half (``tie_off`` from its centre plane), through the lower
    half's hole and up through the other sheet hole; its corners on the band's bend radius.
    Coordinates (across the halves, z); it starts in the upper foot hole."""
    a, b = sizes.tie_off, sizes.tie_v
    rc = min(bend_radius_mm + thickness_mm / 2, a, b)
    corners = [(a - rc, b - rc, 0.0), (a - rc, -(b - rc), -0.5), (-(a - rc), -(b - rc), -1.0),
               (-(a - rc), b - rc, 0.5)]
    pts = [np.array([[0.0, b]])]
    for cx, cz, start in corners:  # clockwise from the top run
        ang = np.pi * (0.5 + start) - np.linspace(0.0, np.pi / 2, n_arc)
        pts.append(np.column_stack([cx + rc * np.cos(ang), cz + rc * np.sin(ang)]))
    pts.append(np.array([[0.0, b]]))
    return np.vstack(pts) + [centre_mm, z_mid_mm]


def _spot(geom, region, default) -> tuple[float, float]:
    """A point of ``geom``'s material inside ``region`` (else anywhere, else ``default``)."""
    for where in (region, None):
        if geom is None:
            break
        g = geom if where is None else geom.intersection(where)
        if not g.is_empty and g.area > 0:
            q = g.representative_point()
            return (q.x, q.y)
    return (float(default[0]), float(default[1]))


def _band(pic, view, line_mm: np.ndarray, width_mm: float, pt: float, colour=TIE_COLOUR,
          edge=TIE_EDGE) -> None:
    """A band of ``width_mm`` along a centreline [mm], outlined."""
    w = width_mm * view.scale
    loop = view.px(line_mm)
    pic.polylines([loop], colour=edge, width=w + 1.6 * pt)
    pic.polylines([loop], colour=colour, width=max(w, 1.0))


def tie_closeup(path, pr, placed: PlacedWing, joints: JointSet, row: int, wing,
                dpi: int = CLOSEUP_DPI) -> None:
    """The cable tie of foot ``row``: a section across the halves through the tie (the band
    through both halves' foot holes and the sheet's hole pair) and the foot from above."""
    sz = joints.sizes
    jt = wing.spec.joints
    t = sz.sheet
    upper, sheet, lower = (int(k) for k in joints.parts[row])
    half = upper if upper >= 0 else lower
    across = int(pr.normal[half])  # the halves' normal: y for a rib, x for a stringer
    along = 1 - across
    p = joints.position_mm[row]
    c = float(pr.extent[half].mean())
    z_mid = float(p[2])
    f = float(p[along])
    loop = tie_loop_mm(c, z_mid, sz, jt.zip_tie_bend_radius_mm, jt.zip_tie_thickness_mm)
    th, bw = jt.zip_tie_thickness_mm, jt.zip_tie_width_mm
    reach = sz.tie_off + th + 3.0
    win_cut = (c - reach, z_mid - sz.tie_v - 3.0, c + reach, z_mid + sz.tie_v + 3.0)
    win_top = (f - CLOSEUP_HALF_MM, c - reach, f + CLOSEUP_HALF_MM, c + reach)
    lo3, hi3 = p - 2 * CLOSEUP_HALF_MM, p + 2 * CLOSEUP_HALF_MM
    near = _near(_boxes(pr), lo3, hi3)
    near = [int(k) for k in near if k < placed.n_parts]
    head = box(c + sz.tie_off + th / 2, z_mid + t / 2 + 0.3, c + sz.tie_off + th / 2 + 1.5 * th,
               z_mid + t / 2 + 0.3 + 1.6 * bw)
    who = joints.names[upper] if upper >= 0 else joints.names[lower]
    kind = "rib" if across == 1 else "stringer"
    labels_cut = [("through the upper half's foot hole", (c, z_mid + sz.tie_v)),
                  ("tie head", (head.centroid.x, head.centroid.y)),
                  ("through the spar sheet's hole pair", (c + sz.tie_off, z_mid)),
                  ("cable tie band", (c + sz.tie_off, z_mid - 0.5 * (sz.tie_v + t / 2))),
                  ("through the lower half's foot hole", (c, z_mid - sz.tie_v))]
    labels_top = [("band over the foot", (f - 0.3 * bw, c + 0.5 * (sz.tie_off + sz.sheet / 2))),
                  (f"{kind} half ({who})", (f + 0.6 * CLOSEUP_HALF_MM, c)),
                  ("down through the sheet", (f, c - sz.tie_off)),
                  ("spar sheet", _spot(_seen(pr, sheet, (along, across), 2, z_mid - t / 2,
                                             z_mid + t / 2),
                                       box(f + bw, win_top[1], win_top[2], c - t / 2 - th),
                                       (f, c - sz.tie_off - sz.tie_r)))]
    pic, W, H, pt = _page(dpi)
    views = _layout([win_cut, win_top], [[lb for lb, _ in labels_cut],
                                         [lb for lb, _ in labels_top]],
                    W, 0.85 * dpi, H - 0.45 * dpi, 0.3 * dpi, pt)
    # the section across the halves through the tie's plane
    _draw_slab(pic, views[0], pr, placed.kinds, near, (across, 2), along, f - SECTION_MM / 2,
               f + SECTION_MM / 2, pt)
    _band(pic, views[0], loop, th, pt)
    _fill(pic, views[0], head, TIE_COLOUR, pt, TIE_EDGE)
    # from above: the sheet, the band's top run, the half standing on it
    top = (along, across)
    z_lo = z_mid - t / 2 + 1e-3
    _draw_slab(pic, views[1], pr, placed.kinds, [k for k in near if int(pr.normal[k]) == 2],
               top, 2, z_lo, z_mid + 1e3, pt)
    run = box(f - bw / 2, c - sz.tie_off - th / 2, f + bw / 2, c + sz.tie_off + th / 2)
    _fill(pic, views[1], run, TIE_COLOUR, pt, TIE_EDGE)
    _draw_slab(pic, views[1], pr, placed.kinds, [k for k in near if int(pr.normal[k]) != 2],
               top, 2, z_lo, z_mid + 1e3, pt)
    _annotate(pic, views[0], labels_cut, pt)
    _annotate(pic, views[1], labels_top, pt)
    axis = "xy"[along]
    _captions(pic, views, (f"section across the halves at {axis} = {f:.1f} mm",
                           "from above (the lower half hidden)"), H, dpi, pt)
    names = joints.names
    halves = " and ".join(names[k] for k in (upper, lower) if k >= 0)
    title = (f"foot tie: {halves} on {names[sheet]} at x = {p[0]:.1f}, y = {p[1]:.1f} mm")
    sub = (f"{jt.zip_tie_width_mm:g} x {th:g} mm cable tie through holes of {2 * sz.tie_r:.2f} mm:"
           f" the feet's at {sz.tie_v:.2f} mm either side of the sheet's centre plane, the"
           f" sheet's at {sz.tie_off:.2f} mm either side of the half")
    _titles(pic, W, dpi, pt, title, sub, [(f"{kind} halves", KIND_FILL[placed.kinds[half]]),
                                          ("spar sheet", SHEET_FILL), ("cable tie", TIE_COLOUR)])
    pic.write_png(path)


# ------------------------------------------------------------------------------ (c) a skin pin


def _pin_row(joints: JointSet, rows: np.ndarray) -> int | None:
    """The pin site to show among a step's joint rows: on the upper surface where it is highest
    (the flattest, near the thickest station), else the first."""
    pins = [int(r) for r in rows if joints.kind[r] == KINDS.index(JointKind.SKIN_PIN)]
    up = [r for r in pins if joints.sign[r] > 0]
    if up:
        return max(up, key=lambda r: (joints.position_mm[r, 2], -r))
    return (pins or [None])[0]


def _strip_holes(skin, strip) -> np.ndarray:
    """(k, 4) a strip's holes on the wing: centre x, y, z [mm] (:func:`fabgen.skin.wrap`, no
    twist) and radius [mm] (a slot: half its width)."""
    from fabgen.skin import wrap

    st = skin.by_id()[strip.type_id]
    cen = [st.circles[:, :3]] + [np.array([[h[:, 0].mean(), h[:, 1].mean(),
                                            skin.pin_diameter_mm / 2]])
                                 for h in st.holes if np.any(h[:, 2] != 0)]
    c = np.vstack(cen) if cen else np.zeros((0, 3))
    return np.column_stack([wrap(skin, strip, c[:, 0], c[:, 1]), c[:, 2]])


def pin_closeup(path, pr, placed: PlacedWing, joints: JointSet, row: int, skin, wing,
                dpi: int = CLOSEUP_DPI) -> None:
    """A skin pin at pin site ``row``: a section across the rib (the film on the rib's cap, the
    pin's legs through the strip's hole pair either side of the rib) and the site from above."""
    p = joints.position_mm[row]
    rib = int(joints.parts[row, 0])
    t = joints.sizes.sheet
    tf, d = skin.thickness_mm, skin.pin_diameter_mm
    by = skin.by_id()
    upper = joints.sign[row] > 0
    near_strips = [st for st in skin.strips
                   if abs(st.y_rib_mm - p[1]) < by[st.type_id].width_mm]
    # each strip's film at the site: its layer's mid-surface height there, its edges and holes
    films, holes = [], []
    for st in near_strips:
        ty = by[st.type_id]
        c = skin.curves[ty.layer]
        sigma = c.project(np.array([[p[0], p[2]]]), np.array([upper]))
        z_f = float(c.at(sigma)[0][0, 1])
        v0, v1 = (-ty.v_max_mm, -ty.v_min_mm) if st.mirrored else (ty.v_min_mm, ty.v_max_mm)
        hs = _strip_holes(skin, st)
        films.append((st, ty.layer, z_f, st.y_rib_mm + v0, st.y_rib_mm + v1, hs))
        holes.append(hs)
    hs = np.vstack(holes) if holes else np.zeros((0, 4))
    # the pin's two legs: the two holes nearest the site
    legs = hs[np.argsort(np.hypot(hs[:, 0] - p[0], hs[:, 1] - p[1]))[:2]] if len(hs) >= 2 \
        else np.array([[p[0], p[1] - t / 2 - d / 2, p[2], d / 2], [p[0], p[1] + t / 2 + d / 2,
                                                                   p[2], d / 2]])
    legs = legs[np.argsort(legs[:, 1])]
    own = min(films, key=lambda f: abs(f[0].y_rib_mm - p[1])) if films else None
    z_top = max([f[2] for f in films], default=float(p[2])) + tf / 2
    s = 1.0 if upper else -1.0
    leg_len = 4 * tf + joints.sizes.rib_cap + 1.0  # the BOM's least leg length
    z_crown = z_top + s * d / 2
    pin = np.array([[legs[0, 1], z_crown - s * leg_len], [legs[0, 1], z_crown],
                    [legs[1, 1], z_crown], [legs[1, 1], z_crown - s * leg_len]])
    half = 0.5 * CLOSEUP_HALF_MM
    z_far = z_crown - s * (leg_len + 1.5)
    win_cut = (p[1] - half, min(z_far, z_crown + s * 1.5), p[1] + half,
               max(z_far, z_crown + s * 1.5))
    win_top = (p[0] - half, p[1] - half, p[0] + half, p[1] + half)
    near = [int(k) for k in _near(_boxes(pr), p - 2 * CLOSEUP_HALF_MM, p + 2 * CLOSEUP_HALF_MM)
            if k < placed.n_parts]
    y_mid = float(legs[:, 1].mean())
    strip_name = own[0].name if own else "strip"
    layer = ("lower", "upper")[own[1]] if own else ""
    labels_cut = [("pin crown", (y_mid, z_crown)),
                  (f"{strip_name} ({layer} layer) on the rib cap",
                   (legs[1, 1] + 1.2, own[2] if own else p[2])),
                  ("legs through the strip's hole pair", (legs[1, 1], z_top - s * 0.4)),
                  ("either side of the rib", (legs[1, 1], z_crown - s * 0.8 * leg_len)),
                  (f"rib half's cap ({joints.names[rib]})",
                   (p[1], p[2] - s * 0.5 * joints.sizes.rib_cap))]
    labels_top = [("strip's hole pair, the pin's legs", (legs[1, 0], legs[1, 1])),
                  ("pin crown", (p[0], y_mid)),
                  ("rib under the strip (dashed)", (p[0] + 0.7 * half, p[1] - t / 2))]
    pic, W, H, pt = _page(dpi)
    views = _layout([win_cut, win_top], [[lb for lb, _ in labels_cut],
                                         [lb for lb, _ in labels_top]],
                    W, 0.85 * dpi, H - 0.45 * dpi, 0.3 * dpi, pt)
    # the section across the rib at the site
    _draw_slab(pic, views[0], pr, placed.kinds, near, (1, 2), 0, p[0] - SECTION_MM / 2,
               p[0] + SECTION_MM / 2, pt)
    for _, _, z_f, y0, y1, h in films:
        film = box(y0, z_f - tf / 2, y1, z_f + tf / 2)
        at = h[np.abs(h[:, 0] - p[0]) < h[:, 3]]
        if len(at):
            film = film.difference(shapely.union_all([box(y - r, z_f - tf, y + r, z_f + tf)
                                                      for _, y, _, r in at]))
        _fill(pic, views[0], film, FILM_FILL, pt, FILM_EDGE)
    pic.polylines([views[0].px(pin)], colour=PIN_COLOUR, width=d * views[0].scale)
    # from above: the film, its holes, the rib under it dashed, the pin's crown
    view = views[1]
    for _, _, _, y0, y1, _ in films:
        _fill(pic, view, box(win_top[0], y0, win_top[2], y1), FILM_FILL, pt, FILM_EDGE)
    shown = hs[(np.abs(hs[:, 0] - p[0]) < half + 1) & (np.abs(hs[:, 1] - p[1]) < half + 1)]
    clear = wing.spec.skin.laser_kerf_mm / 2  # the kerf's clearance round a leg
    pic.circles(view.px(shown[:, :2]), (shown[:, 3] + clear) * view.scale, colour=FILM_EDGE,
                width=0.6 * pt, fill="#ffffff")
    cap = _seen(pr, rib, (0, 1), 2, p[2] - s * 1.0 - 1e-3, p[2] + 1e-3) if upper else \
        _seen(pr, rib, (0, 1), 2, p[2] - 1e-3, p[2] + 1.0 + 1e-3)
    if cap is not None:
        ext, _ = _loops(cap.intersection(box(*win_top)))
        pic.polylines([np.vstack([r, r[:1]]) for r in view.px_many(ext)], colour=EDGE,
                      width=0.8 * pt, dash=(3 * pt, 2 * pt))
    crown = np.array([[legs[0, 0], legs[0, 1]], [legs[1, 0], legs[1, 1]]])
    pic.polylines([view.px(crown)], colour=PIN_COLOUR, width=d * view.scale)
    pic.circles(view.px(crown), d / 2 * view.scale, colour=None, fill=PIN_COLOUR)
    _annotate(pic, views[0], labels_cut, pt)
    _annotate(pic, views[1], labels_top, pt)
    _captions(pic, views, (f"section across the rib at x = {p[0]:.1f} mm", "from above"),
              H, dpi, pt)
    title = (f"skin pin: {strip_name} pinned to {joints.names[rib]} at x = {p[0]:.1f},"
             f" y = {p[1]:.1f} mm")
    sub = (f"{d:g} mm two-leg pin, legs at {skin.leg_spacing_mm:.2f} mm centres either side of the"
           f" {t:g} mm rib, through the strip's holes ({skin.thickness_mm:g} mm film, drawn to"
           " scale)")
    _titles(pic, W, dpi, pt, title, sub, [("rib half", RIB_FILL), ("skin strip", FILM_FILL),
                                          ("retaining pin", PIN_COLOUR)])
    pic.write_png(path)


# ------------------------------------------------------------------------ (d) the tip cap


def _cap_page(pr, cap: int, tube: int, slab: tuple[float, float], windows, labels, dpi: int):
    """The tip cap close-up's page and its two views (from outboard, a section), the cap and
    the tube drawn in the first as seen from outboard through the plate's ``slab`` (y) [mm]."""
    pic, W, H, pt = _page(dpi)
    views = _layout(list(windows), [[lb for lb, _ in group] for group in labels],
                    W, 0.85 * dpi, H - 0.45 * dpi, 0.3 * dpi, pt)
    _fill(pic, views[0], _seen(pr, cap, (0, 2), 1, *slab), CAP_FILL, pt)
    _fill(pic, views[0], _seen(pr, tube, (0, 2), 1, *slab), TUBE_FILL, pt)
    return pic, W, H, pt, views


def tip_cap_closeup(path, pr, placed: PlacedWing, wing, dpi: int = CLOSEUP_DPI,
                    joints: JointSet | None = None) -> bool:
    """The tip cap on the tube: the cap from outboard (its bore round the tube, the collar's
    bolt holes; where it has tabs, the nearest tab pair in its slot with its tie) and a section
    through the tube's axis (the cap on the tube's end, the tip rib), or where it has tabs one
    through that tab pair (the tabs through the slot, the tie's band outboard of the plate).
    False without a tip cap."""
    from fabgen.bom import TIP_CAP, TUBE
    from fabgen.tip_tabs import collar_bolt_circle_mm

    if TIP_CAP not in placed.names or TUBE not in placed.names:
        return False
    if joints is not None and len(joints.of_kind(JointKind.TIP_TAB)):
        _tab_closeup(path, pr, placed, wing, joints, dpi)
        return True
    cap, tube = placed.names.index(TIP_CAP), placed.names.index(TUBE)
    tt = wing.spec.torque_tube
    xt, zt = wing.grid.tube_axis_x_mm, wing.grid.tube_axis_z_mm
    c = collar_bolt_circle_mm(wing) / 2
    r_b = tt.collar_bolt_hole_mm / 2
    y0, y1 = (float(e) for e in pr.extent[cap])
    half_x = c + r_b + 4.0
    sec = pr.polys[cap].bounds
    win_out = (xt - half_x, max(sec[1], zt - half_x) - 1.0, xt + half_x,
               min(sec[3], zt + half_x) + 1.0)
    z_cut = zt + 0.25 * r_b  # just off the mid-plane, where the rib halves butt
    boxes = _boxes(pr)
    ribs = [k for k in range(placed.n_parts) if placed.kinds[k].startswith("rib")]
    y_rib = max((float(pr.extent[k, 0]) for k in ribs), default=y0 - 10.0)
    win_cut = (xt - half_x, min(y_rib, y0) - 4.0, xt + half_x, y1 + 4.0)
    near = [int(k) for k in _near(boxes, (win_cut[0], win_cut[1], z_cut - 1.0),
                                  (win_cut[2], win_cut[3], z_cut + 1.0))]
    labels_out = [("tube in the cap's bore", (xt + tt.outer_diameter_mm / 2 - 0.5 *
                                              tt.wall_thickness_mm, zt)),
                  ("collar bolt hole", (xt + c, zt + r_b * 0.7)),
                  ("tip cap", (xt + c, win_out[3] - 1.5))]
    labels_cut = [("tip cap", (xt + c + r_b + 1.0, (y0 + y1) / 2)),
                  ("collar bolt hole", (xt + c, (y0 + y1) / 2)),
                  ("tube", (xt + tt.outer_diameter_mm / 2 - 0.5 * tt.wall_thickness_mm,
                            (y0 + y_rib) / 2)),
                  ("tip rib's bearing", (xt + tt.outer_diameter_mm / 2 + 1.0, y_rib))]
    pic, W, H, pt, views = _cap_page(pr, cap, tube, (y0, y1), (win_out, win_cut),
                                     (labels_out, labels_cut), dpi)
    _draw_slab(pic, views[1], pr, placed.kinds, near, (0, 1), 2, z_cut - SECTION_MM / 2,
               z_cut + SECTION_MM / 2, pt)
    _annotate(pic, views[0], labels_out, pt)
    _annotate(pic, views[1], labels_cut, pt)
    _captions(pic, views, (f"from outboard (y = {y1:.1f} mm)",
                           f"section through the tube at z = {z_cut:.1f} mm"), H, dpi, pt)
    title = f"tip cap on the tube at y = {y0:.1f} to {y1:.1f} mm"
    sub = (f"{tt.outer_diameter_mm:g} mm tube through the cap's bore ({tt.clearance_mm:g} mm"
           f" clearance); the shaft collar clamped on the tube bolts through the two"
           f" {tt.collar_bolt_hole_mm:g} mm holes at {2 * c:g} mm centres")
    drawn = {placed.kinds[k].split("_")[0] for k in near}
    legend = [(name, fill) for name, key, fill in (
        ("tip cap", "tip", CAP_FILL), ("tube", "torque", TUBE_FILL), ("rib half", "rib", RIB_FILL),
        ("stringer", "stringer", STRINGER_FILL), ("spar sheet", "spar", SHEET_FILL))
        if key in drawn]
    _titles(pic, W, dpi, pt, title, sub, legend)
    pic.write_png(path)
    return True


def _tab_closeup(path, pr, placed: PlacedWing, wing, joints: JointSet, dpi: int) -> None:
    """The tip cap held by its tabs (:mod:`fabgen.tip_tabs`): from outboard, the tube and the
    tab pair nearest it; a section along the span through that pair."""
    from fabgen.bom import TIP_CAP, TUBE
    from fabgen.tip_tabs import TipTabs, collar_bolt_circle_mm

    cap, tube = placed.names.index(TIP_CAP), placed.names.index(TUBE)
    tt = wing.spec.torque_tube
    jt, sz = wing.spec.joints, joints.sizes
    tabs = TipTabs.from_sizes(sz)
    xt, zt = wing.grid.tube_axis_x_mm, wing.grid.tube_axis_z_mm
    rows = joints.of_kind(JointKind.TIP_TAB)
    # the pair nearest the tube: on its sheet level first, then along the chord
    pos = joints.position_mm[rows]
    row = int(rows[np.lexsort((np.abs(pos[:, 0] - xt), np.round(np.abs(pos[:, 2] - zt), 6)))[0]])
    xs, y_hole, z_mid = (float(v) for v in joints.position_mm[row])
    halves = [int(k) for k in joints.parts[row, :2]]
    y0, y1 = (float(e) for e in pr.extent[cap])
    t, th = sz.sheet, jt.zip_tie_thickness_mm
    c = collar_bolt_circle_mm(wing) / 2
    r_b = tt.collar_bolt_hole_mm / 2
    sec = pr.polys[cap].bounds
    lo_x, hi_x = min(xs, xt - c - r_b) - 5.0, max(xs, xt + c + r_b) + 5.0
    win_out = (lo_x, max(sec[1], min(zt - 0.6 * (hi_x - lo_x), z_mid - tabs.top - 3.0)) - 1.0,
               hi_x, min(sec[3], max(zt + 0.6 * (hi_x - lo_x), z_mid + tabs.top + 3.0)) + 1.0)
    y_face = y_hole - tabs.hole_y
    win_cut = (y_face - 10.0, z_mid - tabs.top - 5.0, y_face + tabs.length + 3.0,
               z_mid + tabs.top + 5.0)
    boxes = _boxes(pr)
    near = [int(k) for k in _near(boxes, (xs - 0.1, win_cut[0], win_cut[1]),
                                  (xs + 0.1, win_cut[2], win_cut[3]))]
    # the band, pulled against the holes' inboard edges: over the tabs' faces between the two
    # holes (seen from outboard), in front of the plate's outer face (in the section)
    y_band = y_hole - tabs.hole_r + th / 2
    v = tabs.hole_v
    labels_out = [("tube in the cap's bore", (xt + tt.outer_diameter_mm / 2 - 0.5 *
                                              tt.wall_thickness_mm, zt)),
                  ("collar bolt hole", (xt + c, zt + r_b * 0.7)),
                  ("stringer tabs through the slot", (xs, z_mid + 0.8 * tabs.top)),
                  ("cable tie over the tabs", (xs + t / 2 + th / 2, z_mid - 0.3 * v)),
                  ("tip cap", (xt + c, win_out[3] - 1.5))]
    labels_cut = [("tab (the half's end pad on)", (y_face + tabs.length - 1.0, z_mid + v + 2.0)),
                  ("tip cap", ((y0 + y1) / 2, z_mid + tabs.slot_half + 1.5)),
                  ("tie's band: the key", (y_band, z_mid)),
                  ("tie hole", (y_hole, z_mid - v)),
                  ("spar sheet's end", (y_face - 3.0, z_mid))]
    pic, W, H, pt, views = _cap_page(pr, cap, tube, (y0, y1), (win_out, win_cut),
                                     (labels_out, labels_cut), dpi)
    for k in halves:  # the tabs outboard of the plate, cut just beyond it
        _fill(pic, views[0], _seen(pr, k, (0, 2), 1, y1 + 0.2, y1 + 0.3), STRINGER_FILL, pt)
    for side in (-1.0, 1.0):
        xb = xs + side * (t / 2 + th / 2)
        _band(pic, views[0], np.array([[xb, z_mid - v], [xb, z_mid + v]]), th, pt)
    _draw_slab(pic, views[1], pr, placed.kinds, near, (1, 2), 0, xs - SECTION_MM / 2,
               xs + SECTION_MM / 2, pt)
    _band(pic, views[1], np.array([[y_band, z_mid - v], [y_band, z_mid + v]]), th, pt)
    _annotate(pic, views[0], labels_out, pt)
    _annotate(pic, views[1], labels_cut, pt)
    _captions(pic, views, (f"from outboard (y = {y1:.1f} mm)",
                           f"section along the span through the tabs at x = {xs:.1f} mm"),
              H, dpi, pt)
    title = (f"tip cap on the tube and its {2 * len(rows)} stringer tabs at y = {y0:.1f} to"
             f" {y1:.1f} mm")
    sub = (f"tab pairs through {tabs.slot_width:.2f} x {2 * tabs.slot_half:.2f} mm slots, one"
           f" cable tie each through both tabs' {2 * tabs.hole_r:.2f} mm holes outboard of the"
           f" plate; the collar bolts through the {tt.collar_bolt_hole_mm:g} mm holes")
    legend = [("tip cap", CAP_FILL), ("tube", TUBE_FILL), ("stringer", STRINGER_FILL),
              ("spar sheet", SHEET_FILL), ("cable tie", TIE_COLOUR)]
    _titles(pic, W, dpi, pt, title, sub, legend)
    pic.write_png(path)


# ------------------------------------------------------------------------------ the close-ups


def _first_step(steps, has) -> tuple | None:
    """(step, its rows) of the first step whose joint rows satisfy ``has(rows)``."""
    for step in steps:
        rows = np.asarray(step.joints, dtype=np.int64)
        if len(rows) and has(rows):
            return step, rows
    return None


def draw_closeups(path_of, steps, placed: PlacedWing, joints: JointSet, wing, skin=None,
                  dpi: int = CLOSEUP_DPI) -> dict[int, list[tuple[str, str]]]:
    """Draw one close-up per kind of step, each from the first step that makes that joint (a
    rib on its stringers, a foot's cable tie, a skin pin, the tip cap on the tube), into
    ``path_of(name)`` for the names of :data:`CLOSEUP_FILES`. Returns {step number: [(file,
    caption), ...]} for the pictures drawn (none for a joint the wing does not have)."""
    from fabgen.bom import TIP_CAP
    from fabgen.model3d import _prisms

    pr = _prisms(wing, placed)
    out: dict[int, list[tuple[str, str]]] = {}

    def add(step, key: str, caption: str) -> None:
        out.setdefault(step.number, []).append((CLOSEUP_FILES[key], caption))

    kind = joints.kind
    cross = {KINDS.index(JointKind.SLOT_CROSSING), KINDS.index(JointKind.SNAP_FIT)}
    got = _first_step(steps, lambda r: np.isin(kind[r], list(cross)).any())
    if got is not None:
        step, rows = got
        row = _rib_row(joints, rows)
        rib = joints.names[joints.parts[row, 0]]
        move = next((m.direction for m in step.moves if m.part == rib), None)
        rib_closeup(path_of(CLOSEUP_FILES["rib"]), pr, placed, joints, row, move, dpi)
        add(step, "rib", f"close-up: {rib} going onto its stringer, the slot, the seat"
                         + (" and the snap-fit" if kind[row] == KINDS.index(JointKind.SNAP_FIT)
                            else ""))
    k_foot = KINDS.index(JointKind.FOOT_ON_SHEET)
    got = _first_step(steps, lambda r: ((kind[r] == k_foot) & joints.tied[r]).any())
    if got is not None:
        step, rows = got
        row = _tie_row(joints, rows)
        tie_closeup(path_of(CLOSEUP_FILES["tie"]), pr, placed, joints, row, wing, dpi)
        add(step, "tie", "close-up: a foot's cable tie through both halves and the spar sheet")
    k_pin = KINDS.index(JointKind.SKIN_PIN)
    got = _first_step(steps, lambda r: (kind[r] == k_pin).any()) if skin is not None else None
    if got is not None:
        step, rows = got
        pin_closeup(path_of(CLOSEUP_FILES["pin"]), pr, placed, joints, _pin_row(joints, rows),
                    skin, wing, dpi)
        add(step, "pin", "close-up: a skin pin straddling the rib through the strip's holes")
    step = next((s for s in steps if TIP_CAP in s.parts), None)
    if step is not None and tip_cap_closeup(path_of(CLOSEUP_FILES["cap"]), pr, placed, wing,
                                            dpi, joints):
        add(step, "cap", "close-up: the tip cap on the tube and its stringer tabs, tied"
            if len(joints.of_kind(JointKind.TIP_TAB)) else
            "close-up: the tip cap on the tube, the collar's bolt holes")
    return out
