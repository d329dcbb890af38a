"""Pictures for people to look at, drawn with matplotlib (Agg): the lattice inside the wing, and
previews of the cut parts and nested sheets.

The part and sheet previews are drawn from the geometry the DXF writer is given (the same bulge
rings, round holes and placements; arcs flattened to a fraction of a pixel), as one
:class:`~matplotlib.collections.LineCollection` per view: outer contours black, cut-outs and round
holes red, the sheet edge blue, its margin dashed. Each has a title (part id, quantity, size in
mm) and axes in mm. :func:`render_dxf_png` renders a written DXF itself through ezdxf's drawing
add-on, for reviews and tests; it is slow and not used by ``generate``. Pictures are reproducible
within one environment but are not golden files.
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
        ax.plot([grid.tube_axis_x_mm] * 2, [0, grid.span_mm], [grid.z_mid_mm] * 2, color="#9467bd",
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
    ax2.plot(ring[:, 0], ring[:, 1], color="k", linewidth=1, label=foil.name)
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
        ax2.plot(grid.tube_axis_x_mm + r * np.cos(t), grid.z_mid_mm + r * np.sin(t),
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


def _style_axes(ax, *, xlabel: str = "x [mm]", ylabel: str = "y [mm]") -> None:
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(xlabel, fontsize=9)
    ax.set_ylabel(ylabel, fontsize=9)
    ax.tick_params(labelsize=8)
    ax.grid(True, color="#dddddd", linewidth=0.5)
    ax.set_axisbelow(True)


def _legend_handles(*, sheet: bool = False):
    from matplotlib.lines import Line2D

    h = [Line2D([], [], color=OUTER_COLOUR, linewidth=1.0, label="outer contour (CUT_OUTER)"),
         Line2D([], [], color=INNER_COLOUR, linewidth=1.0, label="cut-outs and holes (CUT_INNER)")]
    if sheet:
        h += [Line2D([], [], color=SHEET_COLOUR, linewidth=1.0, label="sheet edge"),
              Line2D([], [], color=SHEET_COLOUR, linewidth=0.7, linestyle="--", label="margin")]
    return h


def _draw_loops(ax, outer: Sequence[np.ndarray], inner: Sequence[np.ndarray], width: float) -> None:
    from matplotlib.collections import LineCollection

    loops = list(inner) + list(outer)
    colours = [INNER_COLOUR] * len(inner) + [OUTER_COLOUR] * len(outer)
    ax.add_collection(LineCollection(loops, colors=colours, linewidths=width, capstyle="round",
                                     joinstyle="round"))


def part_preview(png_path: str | os.PathLike, part: FlatPart, *, kerf_offset_mm: float = 0.0,
                 dpi: int = PREVIEW_DPI, width_in: float = PREVIEW_WIDTH_IN) -> None:
    """PNG of one part type as cut: title with id, quantity and size [mm], axes in mm.

    A part taller than wide is drawn turned 90° clockwise (its y along the page; the vertical
    axis reads its x). A part longer than :data:`DETAIL_ASPECT` times its height gets a second
    panel with one end enlarged (the window is marked in the full view).
    """
    from matplotlib.patches import Rectangle
    from matplotlib.ticker import FuncFormatter

    x0, y0, x1, y1 = part.outline.bounds
    w, h = x1 - x0, y1 - y0
    turned = h > w
    long_, short = max(w, h), max(min(w, h), 1e-9)
    ax_w = width_in - 1.2  # axes width [in]
    px_per_mm = ax_w * dpi / long_
    if long_ / short > DETAIL_ASPECT:  # the detail panel shows 1.2 x short across 3 in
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
    lo = (lo[0] - pad, lo[1] - pad)
    hi = (hi[0] + pad, hi[1] + pad)
    view_h = max(0.3, ax_w * (hi[1] - lo[1]) / (hi[0] - lo[0]))  # full view height [in]
    detail = long_ / short > DETAIL_ASPECT
    detail_h = 3.0 if detail else 0.0
    top, gap, bottom = 0.75, (0.85 if detail else 0.0), 0.55
    fig_h = top + view_h + gap + detail_h + bottom
    plt, fig = _figure((width_in, fig_h), dpi)

    def axes(y_in: float, height_in: float):
        return fig.add_axes((0.8 / width_in, y_in / fig_h, ax_w / width_in, height_in / fig_h))

    ax = axes(bottom + detail_h + gap, view_h)
    xlabel, ylabel = ("y [mm]", "x [mm]") if turned else ("x [mm]", "y [mm]")
    lw = 0.6 if long_ / short > 3 else 0.9
    _draw_loops(ax, [outer], inner, lw)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    _style_axes(ax, xlabel=xlabel, ylabel=ylabel)
    negate = FuncFormatter(lambda v, _pos: f"{-v:g}")
    if turned:
        ax.yaxis.set_major_formatter(negate)
    title = (f"part {part.part_id}  x{part.quantity}   {w:.1f} x {h:.1f} mm   "
             f"{len(part.outline.interiors)} cut-outs, {len(part.round_holes)} round holes, "
             f"{part.area_mm2:.0f} mm²")
    if kerf_offset_mm:
        title += f", tool path offset {kerf_offset_mm:g} mm"
    if turned:
        title += "  (drawn turned 90° clockwise)"
    fig.suptitle(title, fontsize=10, y=1.0 - 0.12 / fig_h, va="top")
    fig.legend(handles=_legend_handles(), loc="upper right", fontsize=7, ncols=2, frameon=False,
               bbox_to_anchor=(1.0 - 0.4 / width_in, 1.0 - 0.38 / fig_h))
    if detail:
        axd = axes(bottom, detail_h)
        y_lo, y_hi = lo[1] + pad - 0.1 * short, hi[1] - pad + 0.1 * short
        span = (y_hi - y_lo) * ax_w / detail_h  # a window of the detail axes' shape
        win = (lo[0] + pad - 0.1 * short, y_lo, lo[0] + pad - 0.1 * short + span, y_hi)
        _draw_loops(axd, [outer], inner, 1.0)
        axd.set_xlim(win[0], win[2])
        axd.set_ylim(win[1], win[3])
        _style_axes(axd, xlabel=xlabel, ylabel=ylabel)
        if turned:
            axd.yaxis.set_major_formatter(negate)
        axd.set_title(f"detail, enlarged: {xlabel[0]} from {win[0]:.0f} to {win[2]:.0f} mm",
                      fontsize=9)
        ax.add_patch(Rectangle((win[0], win[1]), win[2] - win[0], win[3] - win[1], fill=False,
                               edgecolor="#888888", linewidth=0.8, linestyle=":"))
    _save(plt, fig, Path(png_path))


def sheet_preview(png_path: str | os.PathLike, sheet: SheetLayout, parts_by_id: Mapping[str, FlatPart],
                  *, n_sheets: int | None = None, kerf_offset_mm: float = 0.0, dpi: int = PREVIEW_DPI,
                  width_in: float = PREVIEW_WIDTH_IN) -> None:
    """PNG of one nested sheet: every placed part labelled with its id, the sheet edge and margin,
    a title with the sheet size, the parts on it and the utilisation; axes in mm."""
    from collections import Counter

    from matplotlib.patches import Rectangle

    w, h = sheet.width_mm, sheet.height_mm
    px_per_mm = width_in * dpi / max(w, h)
    tolerance = min(0.1, 0.25 / px_per_mm)
    loops = {pid: part_loops(parts_by_id[pid], kerf_offset_mm=kerf_offset_mm, tolerance_mm=tolerance)
             for pid in sorted({p.part_id for p in sheet.placements})}
    outer, inner, labels = [], [], []
    for pl in sheet.placements:
        o, ins = loops[pl.part_id]
        po = _placed(o, pl.rotation_deg, pl.dx_mm, pl.dy_mm)
        outer.append(po)
        inner += [_placed(r, pl.rotation_deg, pl.dx_mm, pl.dy_mm) for r in ins]
        lo, hi = po.min(axis=0), po.max(axis=0)
        labels.append((pl.part_id, (lo + hi) / 2.0, hi - lo))
    ax_w = width_in - 1.2
    ax_h = ax_w * (h + 2 * 0.01 * max(w, h)) / (w + 2 * 0.01 * max(w, h))
    fig_h = ax_h + 1.3
    plt, fig = _figure((width_in, fig_h), dpi)
    ax = fig.add_axes((0.8 / width_in, 0.55 / fig_h, ax_w / width_in, ax_h / fig_h))
    _draw_loops(ax, outer, inner, 0.6)
    ax.add_patch(Rectangle((0, 0), w, h, fill=False, edgecolor=SHEET_COLOUR, linewidth=1.0))
    m = sheet.margin_mm
    if m > 0:
        ax.add_patch(Rectangle((m, m), w - 2 * m, h - 2 * m, fill=False, edgecolor=SHEET_COLOUR,
                               linewidth=0.6, linestyle="--"))
    for pid, (cx, cy), (bw, bh) in labels:
        ax.text(cx, cy, pid, fontsize=7, ha="center", va="center", color="#006d2c",
                rotation=90 if bh > 2.5 * bw else 0,
                bbox=dict(boxstyle="round,pad=0.15", facecolor="white", edgecolor="none", alpha=0.75))
    pad = 0.01 * max(w, h)
    ax.set_xlim(-pad, w + pad)
    ax.set_ylim(-pad, h + pad)
    _style_axes(ax)
    count = Counter(p.part_id for p in sheet.placements)
    of = f" of {n_sheets}" if n_sheets else ""
    fig.suptitle(f"sheet {sheet.sheet_index + 1}{of}: {w:g} x {h:g} mm, margin {m:g} mm, spacing "
                 f"{sheet.spacing_mm:g} mm; {len(sheet.placements)} parts of {len(count)} types, "
                 f"utilisation {100 * sheet.utilisation:.1f} %", fontsize=10, y=1.0 - 0.12 / fig_h,
                 va="top")
    fig.legend(handles=_legend_handles(sheet=True), loc="upper right", fontsize=7, ncols=4,
               frameon=False, bbox_to_anchor=(1.0 - 0.4 / width_in, 1.0 - 0.38 / fig_h))
    _save(plt, fig, Path(png_path))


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
