"""Pictures of the flight load cases: the air loads on the wing and a strut stress map.

``preview/verify-air-loads.png``: the nodal forces of the flight case (arrows on the surface
nodes, coloured by size) over the frame; ``preview/verify-stress.png``: every lattice element
coloured by its stress over the material strength, in the case with the highest ratio.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np


def _axes(model):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(10, 5.2), dpi=100)
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    p = model.nodes * 1e3
    lo, hi = p.min(axis=0), p.max(axis=0)
    pad = 0.08 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_zlim(lo[2] - pad, hi[2] + pad)
    ax.set_box_aspect(np.maximum(hi - lo + 2 * pad, 1e-9))
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.view_init(elev=22, azim=-35)
    return plt, fig, ax


def draw_air_loads(path: str | Path, model, loads: np.ndarray, title: str) -> None:
    """Nodal forces (n, 6) [N] as arrows (the largest 8 % of the model's size) over ``model``."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    plt, fig, ax = _axes(model)
    seg = model.nodes[model.elements] * 1e3
    ax.add_collection3d(Line3DCollection(seg, colors="#c6dbef", linewidths=0.4))
    f = loads[:, :3]
    mag = np.linalg.norm(f, axis=1)
    on = np.flatnonzero(mag > 0)
    if on.size:
        p = model.nodes[on] * 1e3
        scale = 0.08 * float(np.ptp(model.nodes, axis=0).max()) * 1e3 / mag[on].max()
        colours = plt.get_cmap("plasma")(mag[on] / mag[on].max())
        ax.quiver(*p.T, *(f[on] * scale).T, colors=colours, linewidths=0.8, arrow_length_ratio=0.2)
        sm = plt.cm.ScalarMappable(cmap="plasma", norm=plt.Normalize(0, mag[on].max()))
        fig.colorbar(sm, ax=ax, shrink=0.6, label="nodal air load [N]")
    ax.set_title(f"{title}  (total {f[:, 2].sum():.3g} N up)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None}, pil_kwargs={"compress_level": 3})
    plt.close(fig)


def draw_stress_map(path: str | Path, model, ratio: np.ndarray, title: str) -> None:
    """Elements coloured by their stress ratio (the factor of safety x stress / the allowable in
    tension or compression; elements with none drawn light)."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    plt, fig, ax = _axes(model)
    seg = model.nodes[model.elements] * 1e3
    ratio = np.asarray(ratio)
    on = ratio > 0
    ax.add_collection3d(Line3DCollection(seg[~on], colors="#d9d9d9", linewidths=0.4))
    top = max(float(ratio.max()), 1e-12)
    norm = plt.Normalize(0.0, top)
    ax.add_collection3d(Line3DCollection(seg[on], colors=plt.get_cmap("inferno_r")(norm(ratio[on])),
                                         linewidths=1.1))
    sm = plt.cm.ScalarMappable(cmap="inferno_r", norm=norm)
    fig.colorbar(sm, ax=ax, shrink=0.6, label="safety factor x stress / allowable [-]")
    ax.set_title(f"{title}  (largest {top:.3g})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None}, pil_kwargs={"compress_level": 3})
    plt.close(fig)


def flight_jobs(stage, result) -> list[tuple[str, Callable[[], None]]]:
    """The two flight pictures of a :class:`fabgen.analysis.VerifyResult` as (relative path, a
    call that draws it); none without flight loads."""
    fl = result.flight
    if fl is None:
        return []
    model = result.frame.model
    air = fl.case("flight")
    worst = max(fl.cases, key=lambda c: c.stress_ratio)
    return [("preview/verify-air-loads.png",
             partial(draw_air_loads, stage.path("preview/verify-air-loads.png"), model,
                     air.nodal_loads, f"{result.name}: air loads, {air.dynamic_pressure_pa:.4g}"
                     f" Pa, {air.alpha_deg:g} deg")),
            ("preview/verify-stress.png",
             partial(draw_stress_map, stage.path("preview/verify-stress.png"), model,
                     worst.element_ratio,
                     f"{result.name}: {worst.name}, {fl.factor_of_safety:g} x stress /"
                     f" allowable"))]

