"""Pictures for people to look at, drawn with matplotlib (Agg): the lattice inside the wing, and
previews of the written cut files.

The cut-file previews render the DXF as written (not the in-memory geometry) with ezdxf's drawing
add-on on a white background; ACI 7 (``CUT_OUTER``) shows black, ``CUT_INNER`` red, ``LABEL``
green, ``SHEET`` blue. Pictures are reproducible within one environment but are not golden files.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

FAMILY_COLOURS = {-1: "#7f7f7f", 0: "#1f77b4", 1: "#d62728", 2: "#2ca02c"}
FAMILY_NAMES = {-1: "other", 0: "stringer", 1: "rib", 2: "spar sheet"}


def _figure(size: tuple[float, float]):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, plt.figure(figsize=size, dpi=110)


def _save(plt, fig, path: Path) -> None:
    fig.savefig(path, metadata={"Software": None})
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
    lo, hi = lat.nodes.min(axis=0), lat.nodes.max(axis=0)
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


def render_dxf_png(dxf_path: str | os.PathLike, png_path: str | os.PathLike, *, dpi: int = 150,
                   max_size_in: float = 12.0) -> None:
    """Render the modelspace of ``dxf_path`` to a PNG at ``png_path``.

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
