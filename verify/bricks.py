"""Heterogeneous cuboct/Kelvin bricks (Jenett et al. 2017, Figs. 6-8): torsion and three-point
bend of a brick whose central strip of cuboct cells widens from none (all Kelvin) to all cuboct.

Axes: x along the brick (long axis), y across (the strip widens in y), z up; the strip runs the
full length and height. Cuboct and Kelvin cells are joined at their common faces by
:func:`fabgen.lattice.interface.join_kelvin` (four P/4 struts per face).

* Torsion: nodes on the x = 0 end fixed in Dx, Dy, Dz; every node of the x = L end loaded
  tangentially about the central axis with a force inversely proportional to its distance from
  it, so each carries T/n of the torque T. k_t = T / mean(twist of the loaded nodes) [N m/rad],
  G_eff = k_t L / J_rect.
* Three-point bend: all nodes of both ends fixed in Dz; on the x = 0 end the bottom node with the
  smallest y fixed in Dx, Dy and the one with the largest y in Dx (against rigid-body motion);
  equal -z loads on every node of the mid-section x = L/2. E_eff = F L^3 / (48 delta I),
  delta = mean deflection of the loaded nodes, I = w h^3 / 12.

Run: python verify/bricks.py [--long 24 --wide 8 --tall 8] [--node-radius-mm 0] [--out out/verify]
[--no-plot]. Writes OUT/bricks.png (the Fig. 8 analogue) and OUT/bricks_deformed.png (a 12 x 4 x 4
brick with a 2-cell strip, both load cases, for legibility).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fabgen.analysis.frame import rectangle_section, square_strut_model
from fabgen.lattice import Lattice, build_lattice
from fabgen.lattice.cells import GRID
from fabgen.lattice.interface import component_count, join_kelvin
from fabgen.solver import FrameModel, LoadCase, solve_static

MM = 1e-3
CUBOCT, KELVIN = 1, 2  # labels for build_lattice(labels, ["cuboct", "kelvin"], ...)


@dataclass(frozen=True, slots=True, kw_only=True)
class BrickSpec:
    """A brick of n_long x n_wide x n_tall cells (x, y, z) and its struts (SI unless noted)."""

    n_long: int = 24
    n_wide: int = 8
    n_tall: int = 8
    pitch_mm: float = 36.2
    strut_mm: float = 1.524  # square section side
    youngs_pa: float = 27e9
    poisson: float = 0.3
    density_kg_m3: float = 1600.0
    node_radius_mm: float = 0.0
    torque_nm: float = 1.0
    bend_force_n: float = 10.0

    @property
    def size_m(self) -> np.ndarray:
        """(3,) brick extent L, w, h [m]."""
        return np.array([self.n_long, self.n_wide, self.n_tall]) * self.pitch_mm * MM


@dataclass(frozen=True, slots=True, kw_only=True)
class BrickResult:
    """cuboct_fraction [-]; bend_modulus_pa [Pa]; torsion_stiffness_nm_per_rad [N m/rad];
    shear_modulus_pa [Pa]; mass_kg [kg]; seconds [s] (build, join and both solves)."""

    strip_cells: int
    cuboct_fraction: float
    bend_modulus_pa: float
    torsion_stiffness_nm_per_rad: float
    shear_modulus_pa: float
    n_nodes: int
    n_struts: int
    n_connectors: int
    mass_kg: float
    seconds: float


def strip_labels(n_long: int, n_wide: int, n_tall: int, strip_cells: int) -> np.ndarray:
    """(n_long, n_wide, n_tall) int8 labels: CUBOCT in the central ``strip_cells`` columns of y
    (full length and height), KELVIN elsewhere. n_wide - strip_cells must be even."""
    if (n_wide - strip_cells) % 2 or not 0 <= strip_cells <= n_wide:
        raise ValueError(f"strip of {strip_cells} cells cannot be centred in {n_wide}")
    j = np.arange(n_wide)
    lo = (n_wide - strip_cells) // 2
    column = np.where((j >= lo) & (j < lo + strip_cells), CUBOCT, KELVIN).astype(np.int8)
    return np.broadcast_to(column[None, :, None], (n_long, n_wide, n_tall)).copy()


def brick_lattice(spec: BrickSpec, strip_cells: int) -> Lattice:
    """The joined mixed brick [mm]."""
    labels = strip_labels(spec.n_long, spec.n_wide, spec.n_tall, strip_cells)
    return join_kelvin(build_lattice(labels, ["cuboct", "kelvin"], spec.pitch_mm))


def is_connector(lattice: Lattice) -> np.ndarray:
    """(s,) bool: the cuboct/Kelvin connectors (cuboct-owned struts off every mid-plane; the
    cuboct cell's own 12 struts each lie in one)."""
    return (lattice.strut_cell_type == CUBOCT - 1) & (lattice.strut_family < 0)


def frame_model(lattice: Lattice, spec: BrickSpec, supports: np.ndarray) -> FrameModel:
    """SI frame model of the lattice: square struts, Timoshenko shear, rigid node radius."""
    return square_strut_model(lattice, supports, strut_mm=spec.strut_mm,
                              youngs_modulus_pa=spec.youngs_pa, poisson_ratio=spec.poisson,
                              density_kg_m3=spec.density_kg_m3,
                              node_radius_mm=spec.node_radius_mm, shear_deformation=True)


def end_nodes(lattice: Lattice, at_far_end: bool) -> np.ndarray:
    """(k,) indices of the nodes on the x = 0 (or x = L) end face."""
    gx = lattice.node_grid[:, 0]
    return np.flatnonzero(gx == (gx.max() if at_far_end else gx.min()))


def axis_offsets(lattice: Lattice, spec: BrickSpec, nodes: np.ndarray) -> np.ndarray:
    """(k, 2) [m] (y, z) of ``nodes`` relative to the brick's central long axis."""
    centre = 0.5 * spec.size_m[1:]
    return lattice.nodes[nodes, 1:] * MM - centre


def torsion_case(lattice: Lattice, spec: BrickSpec) -> tuple[np.ndarray, LoadCase, np.ndarray]:
    """supports (n, 6), the load case, loaded node indices: torque T about the x axis at x = L,
    each loaded node carrying T/k (force (T/k)/r, tangential); nodes on the axis carry none."""
    n = lattice.n_nodes
    supports = np.zeros((n, 6), dtype=bool)
    supports[end_nodes(lattice, False), :3] = True
    loaded = end_nodes(lattice, True)
    d = axis_offsets(lattice, spec, loaded)
    r2 = (d**2).sum(axis=1)
    loaded = loaded[r2 > 1e-18]
    d, r2 = d[r2 > 1e-18], r2[r2 > 1e-18]
    per_node = spec.torque_nm / len(loaded)
    nodal = np.zeros((n, 6))
    nodal[loaded, 1] = -per_node * d[:, 1] / r2  # F = (T/k) (-dz, dy) / r^2: torque dy Fz - dz Fy
    nodal[loaded, 2] = per_node * d[:, 0] / r2
    return supports, LoadCase(nodal=nodal, name="torsion"), loaded


def twist_rad(lattice: Lattice, spec: BrickSpec, loaded: np.ndarray, disp: np.ndarray) -> float:
    """Mean rotation about the central axis of the loaded nodes [rad]: (d x u)_x / |d|^2."""
    d = axis_offsets(lattice, spec, loaded)
    u = disp[loaded, 1:3]
    return float(np.mean((d[:, 0] * u[:, 1] - d[:, 1] * u[:, 0]) / (d**2).sum(axis=1)))


def bend_case(lattice: Lattice, spec: BrickSpec) -> tuple[np.ndarray, LoadCase, np.ndarray]:
    """supports (n, 6), the load case, loaded node indices: three-point bend in z (module doc)."""
    if spec.n_long % 2:
        raise ValueError("three-point bend needs an even n_long (a node plane at x = L/2)")
    n = lattice.n_nodes
    supports = np.zeros((n, 6), dtype=bool)
    near, far = end_nodes(lattice, False), end_nodes(lattice, True)
    supports[np.concatenate([near, far]), 2] = True
    g = lattice.node_grid[near]
    bottom = near[g[:, 2] == g[:, 2].min()]
    y = lattice.node_grid[bottom, 1]
    supports[bottom[np.argmin(y)], 0:2] = True
    supports[bottom[np.argmax(y)], 0] = True
    loaded = np.flatnonzero(lattice.node_grid[:, 0] == GRID * spec.n_long // 2)
    nodal = np.zeros((n, 6))
    nodal[loaded, 2] = -spec.bend_force_n / len(loaded)
    return supports, LoadCase(nodal=nodal, name="bend"), loaded


def bend_modulus_pa(spec: BrickSpec, deflection_m: float) -> float:
    """E = F L^3 / (48 delta I), I = w h^3 / 12 of the brick [Pa]."""
    span, w, h = spec.size_m
    return float(spec.bend_force_n * span**3 / (48.0 * deflection_m * w * h**3 / 12.0))


def torsion_constant_m4(spec: BrickSpec) -> float:
    """St Venant J of the brick's w x h rectangle [m^4]."""
    return float(rectangle_section(spec.size_m[1], spec.size_m[2])["torsion_j"])


def run_brick(spec: BrickSpec, strip_cells: int) -> tuple[BrickResult, dict]:
    """Both load cases on one brick; returns the figures and the raw results (for pictures)."""
    t0 = time.perf_counter()
    lat = brick_lattice(spec, strip_cells)
    if component_count(lat) != 1:
        raise RuntimeError(f"strip {strip_cells}: the joined brick is not one piece")
    sup_t, case_t, loaded_t = torsion_case(lat, spec)
    res_t = solve_static(frame_model(lat, spec, sup_t), case_t)[0]
    sup_b, case_b, loaded_b = bend_case(lat, spec)
    res_b = solve_static(frame_model(lat, spec, sup_b), case_b)[0]
    seconds = time.perf_counter() - t0
    theta = twist_rad(lat, spec, loaded_t, res_t.displacements)
    delta = -float(np.mean(res_b.displacements[loaded_b, 2]))
    k_t = spec.torque_nm / theta
    is_cub = lat.cell_type == CUBOCT - 1
    connectors = int(np.count_nonzero(is_connector(lat)))
    mass = float(lat.strut_lengths().sum() * MM * (spec.strut_mm * MM) ** 2 * spec.density_kg_m3)
    result = BrickResult(
        strip_cells=strip_cells, cuboct_fraction=float(is_cub.mean()),
        bend_modulus_pa=bend_modulus_pa(spec, delta), torsion_stiffness_nm_per_rad=k_t,
        shear_modulus_pa=float(k_t * spec.size_m[0] / torsion_constant_m4(spec)),
        n_nodes=lat.n_nodes, n_struts=lat.n_struts, n_connectors=connectors, mass_kg=mass,
        seconds=seconds)
    raw = {"lattice": lat, "torsion": (sup_t, case_t, res_t), "bend": (sup_b, case_b, res_b)}
    return result, raw


def sweep(spec: BrickSpec) -> list[BrickResult]:
    """Strip widths 0, 2, 4, ... n_wide (or 1, 3, ... for an odd n_wide, plus 0)."""
    widths = sorted({0, *range(spec.n_wide % 2, spec.n_wide + 1, 2)})
    results = []
    for k in widths:
        results.append(run_brick(spec, k)[0])
        r = results[-1]
        print(f"strip {k}: {r.n_nodes} nodes, {r.seconds:.2f} s", file=sys.stderr)
    return results


def table(results: list[BrickResult]) -> str:
    """Markdown table, moduli normalised to the all-cuboct brick (the last result)."""
    e_ref, k_ref = results[-1].bend_modulus_pa, results[-1].torsion_stiffness_nm_per_rad
    rows = ["| strip [cells] | cuboct fraction | E_bend [Pa] | E/E_cub | k_t [N m/rad] "
            "| G_eff [Pa] | k_t/k_t,cub | struts (connectors) | mass [g] | time [s] |",
            "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in results:
        e, k = r.bend_modulus_pa, r.torsion_stiffness_nm_per_rad
        rows.append(
            f"| {r.strip_cells} | {r.cuboct_fraction:.3f} | {e:.4g} | {e / e_ref:.4f} | {k:.4g} "
            f"| {r.shear_modulus_pa:.4g} | {k / k_ref:.4f} | {r.n_struts} ({r.n_connectors}) "
            f"| {1e3 * r.mass_kg:.1f} | {r.seconds:.2f} |")
    return "\n".join(rows)


def plot_curves(results: list[BrickResult], path: Path, spec: BrickSpec) -> None:
    """Fig. 8 analogue: normalised bending and torsional stiffness vs cuboct fraction
    (all cuboct on the left, all Kelvin on the right, as the paper draws it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = np.array([r.cuboct_fraction for r in results])
    e = np.array([r.bend_modulus_pa for r in results])
    k = np.array([r.torsion_stiffness_nm_per_rad for r in results])
    e, k = e / e[-1], k / k[-1]
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    ax.plot(f, e, "o-", color="tab:red", label="bending (3-point, E_eff)")
    ax.plot(f, k, "s-", color="tab:blue", label="torsion (k_t = T / twist)")
    ax.set_xlim(1.02, -0.02)
    ax.set_ylim(0, 1.05)
    ax.set_xlabel("cuboct fraction (left: all cuboct, right: all Kelvin)")
    ax.set_ylabel("stiffness / all-cuboct stiffness")
    ax.set_title(f"cuboct strip in Kelvin brick, {spec.n_long}x{spec.n_wide}x{spec.n_tall} cells")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_deformed(raw: dict, spec: BrickSpec, path: Path) -> None:
    """Both load cases of one brick, displacements exaggerated: Kelvin struts blue, cuboct red,
    connectors black, supported nodes green, loaded nodes magenta."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    lat: Lattice = raw["lattice"]
    kel = lat.strut_cell_type == KELVIN - 1
    colour = np.where(kel[:, None], [[0.1, 0.3, 0.9, 0.8]],
                      np.where(is_connector(lat)[:, None], [[0.0, 0.0, 0.0, 1.0]],
                               [[0.85, 0.1, 0.1, 0.8]]))
    fig = plt.figure(figsize=(12, 5), dpi=120)
    views = {"torsion": (25, -35), "bend": (8, -80)}  # (elevation, azimuth) [deg]
    for i, name in enumerate(("torsion", "bend")):
        sup, case, res = raw[name]
        u = res.displacements[:, :3]
        scale = 0.12 * spec.size_m.max() / max(np.abs(u).max(), 1e-30)
        xyz = lat.nodes * MM + scale * u
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        ax.add_collection3d(Line3DCollection(xyz[lat.struts], colors=colour, linewidths=0.5))
        s, loaded = sup.any(axis=1), np.any(case.nodal != 0, axis=1)
        ax.scatter(*xyz[s].T, s=4, color="green", depthshade=False)
        ax.scatter(*xyz[loaded].T, s=4, color="magenta", depthshade=False)
        lo, hi = xyz.min(axis=0), xyz.max(axis=0)
        ax.set_xlim(lo[0], hi[0]), ax.set_ylim(lo[1], hi[1]), ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(hi - lo)
        ax.view_init(*views[name])
        ax.set_title(f"{name}, {spec.n_long}x{spec.n_wide}x{spec.n_tall} cells "
                     f"(displacement x{scale:.3g})")
        ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    d = BrickSpec()
    ap.add_argument("--long", type=int, default=d.n_long)
    ap.add_argument("--wide", type=int, default=d.n_wide)
    ap.add_argument("--tall", type=int, default=d.n_tall)
    ap.add_argument("--node-radius-mm", type=float, default=d.node_radius_mm)
    ap.add_argument("--out", type=Path, default=Path("out/verify"))
    ap.add_argument("--no-plot", action="store_true")
    a = ap.parse_args(argv)
    spec = BrickSpec(n_long=a.long, n_wide=a.wide, n_tall=a.tall, node_radius_mm=a.node_radius_mm)
    t0 = time.perf_counter()
    results = sweep(spec)
    print(f"brick {spec.n_long} long x {spec.n_wide} wide x {spec.n_tall} tall cells, "
          f"P = {spec.pitch_mm} mm, struts {spec.strut_mm} mm square, E = {spec.youngs_pa:.3g} Pa, "
          f"nu = {spec.poisson}, node radius {spec.node_radius_mm} mm")
    print(table(results))
    if not a.no_plot:
        a.out.mkdir(parents=True, exist_ok=True)
        plot_curves(results, a.out / "bricks.png", spec)
        small = replace(spec, n_long=12, n_wide=4, n_tall=4)
        plot_deformed(run_brick(small, 2)[1], small, a.out / "bricks_deformed.png")
        print(f"plots: {a.out / 'bricks.png'}, {a.out / 'bricks_deformed.png'}")
    print(f"total {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
