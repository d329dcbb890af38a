"""Pictures for people to look at: the lattice inside the wing (matplotlib, a 3-D view), and
previews of the cut parts and nested sheets (:mod:`fabgen.stages.raster`, Pillow).

The part and sheet previews are drawn from the geometry the DXF writer is given (the same bulge
rings, round holes and placements; arcs flattened to a fraction of a pixel): outer contours
black, cut-outs and round holes red, the sheet edge blue, its margin dashed. Each has a title
(part id, quantity, size in mm), a legend, a scale bar in mm and the overall size.
:func:`render_dxf_png` renders a written DXF itself through ezdxf's drawing add-on, for reviews
and tests; it is slow and not used by ``generate``. The previews are deterministic (the same
geometry gives the same bytes with the same Pillow) but are not golden files.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from fabgen.nest import SheetLayout
    from fabgen.parts.flat import FlatPart

FAMILY_COLOURS = {-1: "#7f7f7f", 0: "#1f77b4", 1: "#d62728", 2: "#2ca02c"}
FAMILY_NAMES = {-1: "other", 0: "stringer", 1: "rib", 2: "spar sheet"}

#: colours of the cut-file previews (the DXF layers' ACI colours on white)
OUTER_COLOUR = "#000000"
INNER_COLOUR = "#d62728"
SHEET_COLOUR = "#1f3fbf"
#: preview resolution [1/in] and width [in]
PREVIEW_DPI = 110
PREVIEW_WIDTH_IN = 12.0
#: a part longer than this many times its height also gets an enlarged detail view of one end
DETAIL_ASPECT = 8.0


def _figure(size: tuple[float, float], dpi: int = 110):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, plt.figure(figsize=size, dpi=dpi)


def _save(plt, fig, path: Path) -> None:
    # zlib level 3: a third of the default level's encoding time, files about 10 % larger
    fig.savefig(path, metadata={"Software": None}, pil_kwargs={"compress_level": 3})
    plt.close(fig)


def lattice_preview(path: str | Path, wing) -> None:
    """Two views of ``wing`` (a :class:`fabgen.wing.WingGeometry`): 3D and a rib-plane section."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection
    from matplotlib.collections import LineCollection

    lat, foil, grid = wing.lattice, wing.airfoil, wing.grid
    plt, fig = _figure((12, 7.5))
    ax = fig.add_subplot(2, 1, 1, projection="3d")
    seg = lat.nodes[lat.struts]
    for fam, colour in FAMILY_COLOURS.items():
        sel = lat.strut_family == fam
        if sel.any():
            ax.add_collection3d(Line3DCollection(seg[sel], colors=colour, linewidths=0.6,
                                                 label=f"{FAMILY_NAMES[fam]} ({sel.sum()})"))
    ring = foil.outline
    for y in (0.0, grid.span_mm):
        ax.plot(ring[:, 0], np.full(len(ring), y), ring[:, 1], color="k", linewidth=0.8)
    for k in (0, len(foil.upper) - 1):
        ax.plot([foil.upper[k, 0]] * 2, [0, grid.span_mm], [foil.upper[k, 1]] * 2, color="k",
                linewidth=0.5)
    if wing.spec.torque_tube.enabled:
        ax.plot([grid.tube_axis_x_mm] * 2, [0, grid.span_mm], [grid.tube_axis_z_mm] * 2, color="#9467bd",
                linewidth=2, label="torque tube axis")
    ax.set_xlim(0, foil.chord)
    ax.set_ylim(0, max(grid.span_mm, 1))
    ax.set_zlim(-foil.chord / 2, foil.chord / 2)
    ax.set_box_aspect((foil.chord, max(grid.span_mm, 1), foil.chord * 0.35))
    ax.view_init(elev=28, azim=-62)
    ax.set_xlabel("x chord [mm]")
    ax.set_ylabel("y span [mm]")
    ax.set_zlabel("z [mm]")
    ax.legend(loc="upper left", fontsize=8)
    n_cells = len(lat.cells)
    ax.set_title(f"{wing.spec.name}: {lat.n_nodes} nodes, {lat.n_struts} struts, {n_cells} cells"
                 f" ({grid.n_chord} x {grid.n_span}), pitch {grid.pitch_mm:g} mm", fontsize=10)

    ax2 = fig.add_subplot(2, 1, 2)
    shown = foil.name.replace("$", r"\$")  # a .dat title is text, never matplotlib's mathtext
    ax2.plot(ring[:, 0], ring[:, 1], color="k", linewidth=1, label=shown)
    inner = wing.inset.outline
    ax2.plot(inner[:, 0], inner[:, 1], color="k", linewidth=0.5, linestyle=":",
             label="node surface (inset)")
    y_rib = grid.rib_positions_mm()[0]
    in_rib = np.abs(seg[:, :, 1] - y_rib).max(axis=1) < 1e-6
    ax2.add_collection(LineCollection(seg[in_rib][:, :, [0, 2]], colors=FAMILY_COLOURS[1],
                                      linewidths=1.2, label="struts in rib plane y = "
                                      f"{y_rib:g} mm"))
    mid = np.abs(seg[:, :, 2] - grid.z_mid_mm).max(axis=1) < 1e-6
    ax2.axhline(grid.z_mid_mm, color=FAMILY_COLOURS[2], linewidth=0.6, linestyle="--",
                label="mid-plane (spar sheet)")
    for xc in grid.column_centres_mm():
        ax2.axvline(xc, color=FAMILY_COLOURS[0], linewidth=0.4, linestyle=":")
    if wing.spec.torque_tube.enabled:
        r = wing.spec.torque_tube.outer_diameter_mm / 2
        t = np.linspace(0, 2 * np.pi, 90)
        ax2.plot(grid.tube_axis_x_mm + r * np.cos(t), grid.tube_axis_z_mm + r * np.sin(t),
                 color="#9467bd", linewidth=1.2, label="torque tube")
    ax2.set_aspect("equal")
    ax2.set_xlim(-5, foil.chord + 5)
    ax2.set_xlabel("x [mm]")
    ax2.set_ylabel("z [mm]")
    ax2.legend(loc="upper right", fontsize=7, ncols=2)
    ax2.set_title(f"rib plane section; mid-plane struts: {int(mid.sum())}", fontsize=9)
    fig.tight_layout()
    _save(plt, fig, Path(path))


# ---------------------------------------------------------------------- cut-file previews


def flatten_bulge_ring_closed(ring: np.ndarray, tolerance_mm: float) -> np.ndarray:
    """(m, 2) float64 [mm] closed polyline (first point repeated) of a bulge ring, vectorised.

    ring : (n, 3) ``x [mm], y [mm], bulge``; arcs are flattened with chord error <= tolerance.
    For pictures only: the DXF and the nester use :func:`fabgen.parts.flat.flatten_bulge_ring`.
    """
    ring = np.asarray(ring, dtype=np.float64)
    xy = ring[:, :2]
    nxt = np.roll(xy, -1, axis=0)
    chord = nxt - xy
    c = np.hypot(chord[:, 0], chord[:, 1])
    arc = (ring[:, 2] != 0.0) & (c > 0.0)
    if not arc.any():
        return np.vstack([xy, xy[:1]])
    sweep = np.where(arc, 4.0 * np.arctan(ring[:, 2]), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(arc, c / (2.0 * np.abs(np.sin(sweep / 2.0))), 0.0)
        step = np.where(r > tolerance_mm,
                        2.0 * np.arccos(np.clip(1.0 - tolerance_mm / np.where(r > 0, r, 1.0), -1, 1)),
                        math.pi / 2)
        n = np.where(arc, np.maximum(2, np.ceil(np.abs(sweep) / step)), 1).astype(np.int64)
        left = np.column_stack([-chord[:, 1], chord[:, 0]]) / np.where(c > 0, c, 1.0)[:, None]
    centre = (xy + nxt) / 2.0 + left * (r * np.cos(sweep / 2.0) * np.sign(sweep))[:, None]
    a0 = np.arctan2(xy[:, 1] - centre[:, 1], xy[:, 0] - centre[:, 0])
    seg = np.repeat(np.arange(len(ring)), n)
    k = np.arange(len(seg)) - np.repeat(np.cumsum(n) - n, n)
    ang = a0[seg] + sweep[seg] * k / n[seg]
    on_arc = arc[seg] & (k > 0)
    pts = xy[seg].copy()
    pts[on_arc] = centre[seg[on_arc]] + r[seg[on_arc], None] * np.column_stack(
        [np.cos(ang[on_arc]), np.sin(ang[on_arc])])
    return np.vstack([pts, pts[:1]])


def _circle_loops(circles: np.ndarray, tolerance_mm: float) -> list[np.ndarray]:
    """Closed polylines of round holes ``(k, 3) cx, cy, r`` [mm]."""
    out = []
    for cx, cy, r in circles:
        step = 2.0 * math.acos(max(-1.0, 1.0 - tolerance_mm / r)) if r > tolerance_mm else math.pi / 2
        m = max(12, int(math.ceil(2.0 * math.pi / step)))
        t = np.linspace(0.0, 2.0 * math.pi, m + 1)
        out.append(np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)]))
    return out


def part_loops(part: FlatPart, *, kerf_offset_mm: float = 0.0,
               tolerance_mm: float = 0.05) -> tuple[np.ndarray, list[np.ndarray]]:
    """The tool path of ``part`` as closed polylines [mm]: (outer, inner loops incl. round holes)."""
    ext, ints = part.bulge_rings(kerf_offset_mm)
    inner = [flatten_bulge_ring_closed(r, tolerance_mm) for r in ints]
    inner += _circle_loops(part.tool_circles(kerf_offset_mm), tolerance_mm)
    return flatten_bulge_ring_closed(ext, tolerance_mm), inner


def _placed(loop: np.ndarray, rotation_deg: float, dx_mm: float, dy_mm: float) -> np.ndarray:
    """Rotate about the origin, then translate (the nester's convention)."""
    a = math.radians(rotation_deg)
    c, s = math.cos(a), math.sin(a)
    return np.column_stack([loop[:, 0] * c - loop[:, 1] * s + dx_mm, loop[:, 0] * s + loop[:, 1] * c + dy_mm])


def _pt(dpi: float) -> float:
    """Page pixels per typographic point at ``dpi``."""
    return dpi / 72.0


def _legend(*, sheet: bool = False) -> list[tuple[str, str, float, bool]]:
    entries = [("outer contour (CUT_OUTER)", OUTER_COLOUR, 1.0, False),
               ("cut-outs and holes (CUT_INNER)", INNER_COLOUR, 1.0, False)]
    if sheet:
        entries += [("sheet edge", SHEET_COLOUR, 1.0, False), ("margin", SHEET_COLOUR, 0.8, True)]
    return entries


def _draw_loops(pic, view, outer: Sequence[np.ndarray], inner: Sequence[np.ndarray],
                width_px: float) -> None:
    """Cut-outs red under the outer contours black, in one transform per colour."""
    pic.polylines(view.px_many(list(inner)), colour=INNER_COLOUR, width=width_px)
    pic.polylines(view.px_many(list(outer)), colour=OUTER_COLOUR, width=width_px)


def part_preview(png_path: str | os.PathLike, part: FlatPart, *, kerf_offset_mm: float = 0.0,
                 dpi: int = PREVIEW_DPI, width_in: float = PREVIEW_WIDTH_IN) -> None:
    """PNG of one part type as cut: title with id, quantity and size [mm], a scale bar in mm.

    A part taller than wide is drawn turned 90° clockwise (its y along the page). A part longer
    than :data:`DETAIL_ASPECT` times its height gets a second panel with one end enlarged (the
    window is marked in the full view).
    """
    from fabgen.stages.raster import Picture, View

    x0, y0, x1, y1 = part.outline.bounds
    w, h = x1 - x0, y1 - y0
    turned = h > w
    long_, short = max(w, h), max(min(w, h), 1e-9)
    pt = _pt(dpi)
    W = round(width_in * dpi)
    margin = 0.2 * dpi
    view_w = W - 2 * margin
    detail = long_ / short > DETAIL_ASPECT
    px_per_mm = view_w / long_
    if detail:  # the detail panel shows 1.2 x short across 3 in
        px_per_mm = max(px_per_mm, 3.0 * dpi / (1.2 * short))
    outer, inner = part_loops(part, kerf_offset_mm=kerf_offset_mm,
                              tolerance_mm=min(0.05, 0.3 / px_per_mm))
    if turned:  # clockwise: page x = part y, page y = -part x
        outer, inner = (np.column_stack([outer[:, 1], -outer[:, 0]]),
                        [np.column_stack([r[:, 1], -r[:, 0]]) for r in inner])
        lo, hi = (y0, -x1), (y1, -x0)
    else:
        lo, hi = (x0, y0), (x1, y1)
    pad = 0.02 * long_
    window = (lo[0] - pad, lo[1] - pad, hi[0] + pad, hi[1] + pad)
    view_h = max(0.3 * dpi, view_w * (window[3] - window[1]) / (window[2] - window[0]))
    top = 0.62 * dpi  # title and legend above
    line = 0.3 * dpi  # a scale bar line
    detail_h = 3.0 * dpi if detail else 0.0
    detail_top = top + view_h + line + 0.3 * dpi
    H = round(detail_top + detail_h + line if detail else top + view_h + line + 0.05 * dpi)
    pic = Picture(W, H)
    view = View.fit(window, (margin, top, W - margin, top + view_h))
    lw = (0.6 if long_ / short > 3 else 0.9) * pt
    _draw_loops(pic, view, [outer], inner, lw)
    title = (f"part {part.part_id}  x{part.quantity}   {w:.1f} x {h:.1f} mm   "
             f"{len(part.outline.interiors)} cut-outs, {len(part.round_holes)} round holes, "
             f"{part.area_mm2:.0f} mm²")
    if kerf_offset_mm:
        title += f", tool path offset {kerf_offset_mm:g} mm"
    if turned:
        title += "  (drawn turned 90° clockwise)"
    pic.text(W / 2, 0.1 * dpi, title, size=10 * pt, anchor="ma")
    pic.legend(W - margin, 0.42 * dpi, _legend(), size=7 * pt)
    along = "y" if turned else "x"
    pic.scale_and_size(view, view.box[3] + 0.55 * line, (w, h), left=margin, right=W - margin,
                       size=7.5 * pt, what="part")
    if detail:
        y_lo, y_hi = lo[1] - 0.1 * short, hi[1] + 0.1 * short
        span = (y_hi - y_lo) * view_w / detail_h  # a window of the detail panel's shape
        win = (lo[0] - 0.1 * short, y_lo, lo[0] - 0.1 * short + span, y_hi)
        box = (margin, detail_top, W - margin, detail_top + detail_h)
        zoom = View.fit(win, box)
        panel = pic.clip(box)
        _draw_loops(panel, zoom, [outer], inner, 1.0 * pt)
        pic.rectangle(box, colour="#bbbbbb", width=0.6 * pt)
        pic.text(W / 2, detail_top - 0.05 * dpi,
                 f"detail, enlarged: {along} from {win[0]:.0f} to {win[2]:.0f} mm", size=9 * pt,
                 anchor="md")
        a, b = view.px(np.array([[win[0], win[3]], [win[2], win[1]]]))
        pic.rectangle((a[0], a[1], b[0], b[1]), colour="#888888", width=0.8 * pt,
                      dash=(1.5 * pt, 1.5 * pt))
        pic.scale_bar(zoom, margin, box[3] + 0.55 * line, max_px=0.25 * view_w, size=7.5 * pt)
    pic.write_png(png_path)


def sheet_preview(png_path: str | os.PathLike, sheet: SheetLayout, parts_by_id: Mapping[str, FlatPart],
                  *, n_sheets: int | None = None, kerf_offset_mm: float = 0.0, dpi: int = PREVIEW_DPI,
                  width_in: float = PREVIEW_WIDTH_IN) -> None:
    """PNG of one nested sheet: every placed part labelled with its id, the sheet edge and margin,
    a title with the sheet size, the parts on it and the utilisation; a scale bar in mm."""
    from collections import Counter

    from fabgen.stages.raster import Picture, View

    w, h = sheet.width_mm, sheet.height_mm
    pt = _pt(dpi)
    W = round(width_in * dpi)
    margin = 0.2 * dpi
    view_w = W - 2 * margin
    pad = 0.01 * max(w, h)
    window = (-pad, -pad, w + pad, h + pad)
    px_per_mm = view_w / (w + 2 * pad)
    tolerance = min(0.1, 0.25 / px_per_mm)
    # each part type's loops as one array (outer first) and where each loop ends in it
    loops = {}
    for pid in sorted({p.part_id for p in sheet.placements}):
        o, ins = part_loops(parts_by_id[pid], kerf_offset_mm=kerf_offset_mm, tolerance_mm=tolerance)
        loops[pid] = (np.concatenate([o, *ins]), np.cumsum([len(o)] + [len(r) for r in ins])[:-1])
    outer, inner, labels = [], [], []
    for pl in sheet.placements:  # one transform per placement, its loops split after
        flat, cuts = loops[pl.part_id]
        po, *ins = np.split(_placed(flat, pl.rotation_deg, pl.dx_mm, pl.dy_mm), cuts)
        outer.append(po)
        inner += ins
        lo, hi = po.min(axis=0), po.max(axis=0)
        labels.append((pl.part_id, (lo + hi) / 2.0, hi - lo))
    top, line = 0.62 * dpi, 0.32 * dpi
    view_h = view_w * (h + 2 * pad) / (w + 2 * pad)
    pic = Picture(W, round(top + view_h + line))
    view = View.fit(window, (margin, top, W - margin, top + view_h))
    _draw_loops(pic, view, outer, inner, 0.6 * pt)
    m = sheet.margin_mm
    pic.rectangle(tuple(view.px(np.array([[0.0, h], [w, 0.0]])).ravel()), colour=SHEET_COLOUR,
                  width=1.0 * pt)
    if m > 0:
        pic.rectangle(tuple(view.px(np.array([[m, h - m], [w - m, m]])).ravel()),
                      colour=SHEET_COLOUR, width=0.6 * pt, dash=(3 * pt, 2 * pt))
    centres = view.px(np.array([c for _, c, _ in labels])) if labels else np.zeros((0, 2))
    for (pid, _, (bw, bh)), (cx, cy) in zip(labels, centres.tolist()):
        pic.text(cx, cy, pid, size=7 * pt, colour="#006d2c", anchor="mm",
                 vertical=bh > 2.5 * bw, halo="#ffffff")
    count = Counter(p.part_id for p in sheet.placements)
    of = f" of {n_sheets}" if n_sheets else ""
    pic.text(W / 2, 0.1 * dpi,
             f"sheet {sheet.sheet_index + 1}{of}: {w:g} x {h:g} mm, margin {m:g} mm, spacing "
             f"{sheet.spacing_mm:g} mm; {len(sheet.placements)} parts of {len(count)} types, "
             f"utilisation {100 * sheet.utilisation:.1f} %", size=10 * pt, anchor="ma")
    pic.legend(W - margin, 0.42 * dpi, _legend(sheet=True), size=7 * pt)
    pic.scale_and_size(view, view.box[3] + 0.5 * line, (w, h), left=margin, right=W - margin,
                       size=7.5 * pt, what="sheet")
    pic.write_png(png_path)


def render_dxf_png(dxf_path: str | os.PathLike, png_path: str | os.PathLike, *, dpi: int = 150,
                   max_size_in: float = 12.0) -> None:
    """Render the modelspace of a written DXF to a PNG (ezdxf's drawing add-on; slow).

    For reviews and tests of the file as written; ``generate`` draws :func:`part_preview` and
    :func:`sheet_preview` from the geometry instead.

    dpi : image resolution [1/in]
    max_size_in : length of the longer image side [in]; the other side follows the drawing extents
    """
    import ezdxf
    import matplotlib

    matplotlib.use("Agg", force=False)
    from ezdxf import bbox
    from ezdxf.addons.drawing import matplotlib as draw_mpl

    doc = ezdxf.readfile(os.fspath(dxf_path))
    msp = doc.modelspace()
    ext = bbox.extents(msp)
    w, h = (ext.size.x, ext.size.y) if ext.has_data else (1.0, 1.0)
    scale = max_size_in / max(w, h, 1e-9)
    size = (max(1.0, w * scale), max(1.0, h * scale))
    draw_mpl.qsave(msp, os.fspath(png_path), bg="#FFFFFF", dpi=dpi, size_inches=size)


# ------------------------------------------------------------------------- assembly steps


def turned_view(right: np.ndarray, up: np.ndarray, wing_up) -> tuple[np.ndarray, np.ndarray]:
    """The picture's (right, up) unit vectors in the wing frame when the wing is turned so that
    its ``wing_up`` (3,) points up in the room (the camera stays put): the shortest turn, a half
    turn about the span (y) when the wing is upside down."""
    w = np.asarray(wing_up, dtype=np.float64)
    w = w / np.linalg.norm(w)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(w, z)
    s, c = np.linalg.norm(axis), float(w @ z)
    if s < 1e-12:
        rot = np.eye(3) if c > 0 else np.diag([-1.0, 1.0, -1.0])
    else:
        k = axis / s
        kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        rot = np.eye(3) + s * kx + (1 - c) * (kx @ kx)  # Rodrigues: wing -> room
    # a wing point p shows at (rot p) . right = p . (rot^T right)
    return rot.T @ np.asarray(right, dtype=np.float64), rot.T @ np.asarray(up, dtype=np.float64)


def side_up(wing_up) -> str:
    """The orientation of a step in words."""
    w = np.asarray(wing_up, dtype=np.float64)
    if w[2] > 0.99 * np.linalg.norm(w):
        return "upper side up"
    if w[2] < -0.99 * np.linalg.norm(w):
        return "turned over, lower side up"
    return "turned, up = (" + ", ".join(f"{v:g}" for v in w) + ")"


def tie_positions(joints, rows) -> np.ndarray:
    """(k, 3) [mm] where the cable ties made by joint ``rows`` are (tied feet on the spar
    sheet, nose and tail ties, the tip cap's tab pairs): each tie's centre in the wing frame."""
    from fabgen.joints import KINDS, JointKind

    rows = np.asarray(rows, dtype=np.int64)
    if len(rows) == 0:
        return np.zeros((0, 3))
    foot, tie = KINDS.index(JointKind.FOOT_ON_SHEET), KINDS.index(JointKind.ZIP_TIE)
    tab = KINDS.index(JointKind.TIP_TAB)
    k = joints.kind[rows]
    made = rows[((k == foot) & joints.tied[rows]) | (k == tie) | (k == tab)]
    return np.asarray(joints.position_mm[made], dtype=np.float64).reshape(-1, 3)
