"""The paper's skin patch sizing (Figs. 11-12) on the dmw-2017 template, beside its statement.

    python verify/skin_patch.py            # tables on stdout, out/verify/skin_patch.png

Paper: "Figure 12 shows this [the largest patch before the normalized displacement values become
dependent on the angle of attack] to be around 30 mm. To fit a single cell of regular octahedra
in the spar area, the resulting lattice pitch is P = 36.2 mm." With NeuralFoil installed
(``pip install neuralfoil``, not a fabgen dependency) the panel method's lift and pressures are
compared with its viscous ones as well.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PATCHES_MM = (5, 10, 20, 30, 34.7, 50)
ANGLES_DEG = (-4, 0, 4, 8, 12, 16)


def table(head, rows) -> str:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def main() -> None:
    from fabgen.analysis.aero import wing_aero
    from fabgen.analysis.skin_patch import AOA_DEPENDENCE_TOLERANCE, skin_patch_sizing
    from fabgen.pipeline import wing_from_spec
    from fabgen.spec import load_spec

    spec = load_spec(ROOT / "templates" / "dmw-2017.toml")
    wing = wing_from_spec(spec)
    aero = wing_aero(wing)
    s = skin_patch_sizing(wing, aero=aero)
    ia = [int(np.argmin(np.abs(s.alpha_deg - a))) for a in ANGLES_DEG]
    ip = [int(np.argmin(np.abs(s.patch_mm - p))) for p in PATCHES_MM]
    print(f"q = {s.dynamic_pressure_pa:.4g} Pa (4 psf), Re = {s.reynolds_number:.3g}, "
          f"film D = {s.flexural_rigidity_nm:.3g} N m, wing CL(16 deg) = "
          f"{aero.line.lift_coefficient[-1]:.3f} (lifting line, AR {aero.line.aspect_ratio:.2f})\n")
    print("Fig. 11: average patch pressure [Pa] (rows: angle of attack, columns: patch size)\n")
    print(table(["alpha [deg]", "peak"] + [f"{s.patch_mm[j]:g} mm" for j in ip],
                [[f"{s.alpha_deg[i]:g}", f"{s.peak_pressure_pa[i]:.0f}"]
                 + [f"{s.patch_pressure_pa[i, j]:.0f}" for j in ip] for i in ia]))
    print("\nFig. 12: normalised deflection w D [N m x mm] and the film's deflection [mm] "
          "(Navier, linear plate)\n")
    print(table(["alpha [deg]"] + [f"{s.patch_mm[j]:g} mm" for j in ip],
                [[f"{s.alpha_deg[i]:g}"] + [f"{s.normalised_deflection_nm[i, j] * 1e3:.3g} / "
                                             f"{s.deflection_mm[i, j]:.3g}" for j in ip]
                 for i in ia]))
    ratio = s.patch_pressure_pa / s.peak_pressure_pa[:, None]
    print("\nAverage / peak pressure (the angle dependence), lowest over the envelope\n")
    print(table(["patch [mm]"] + [f"{s.patch_mm[j]:g}" for j in ip],
                [["min over alpha"] + [f"{ratio[:, j].min():.2f}" for j in ip],
                 ["max over alpha"] + [f"{ratio[:, j].max():.2f}" for j in ip]]))
    print("\n| figure | fabgen | paper |\n|---|---:|---:|")
    print(f"| criterion patch (average >= {1 - AOA_DEPENDENCE_TOLERANCE:.2f} x peak at every angle)"
          f" [mm] | {s.criterion_patch_mm:g} | ~30 |")
    print(f"| pitch for one regular octahedron in the spar (thickness less skin) [mm] | "
          f"{s.spar_fit_pitch_mm:.2f} | 36.2 |")
    print(f"| skin panel at P = {spec.lattice.pitch_mm:g} mm (P - strut width) [mm] | "
          f"{s.panel_mm:.1f} | - |")
    print(f"| its worst average pressure (alpha = {s.panel_alpha_deg:g} deg) [Pa] | "
          f"{s.panel_pressure_pa:.0f} | - |")
    print(f"| its deflection, Navier plate (Eq. 2) [mm] | {s.panel_navier_deflection_mm:.2f} | - |")
    print(f"| its deflection, plate + membrane [mm] | {s.panel_deflection_mm:.2f} | - |")
    plot(s, ROOT / "out" / "verify" / "skin_patch.png")
    compare_neuralfoil(aero)


def plot(s, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.6), dpi=100)
    for p in (5, 10, 20, 30, 40, 60):
        j = int(np.argmin(np.abs(s.patch_mm - p)))
        a1.plot(s.alpha_deg, s.patch_pressure_pa[:, j], label=f"{s.patch_mm[j]:g} mm")
    a1.set_xlabel("angle of attack [deg]")
    a1.set_ylabel("average patch pressure [Pa]")
    a1.set_title(f"Fig. 11: patch pressure at q = {s.dynamic_pressure_pa:.0f} Pa")
    a1.legend(title="patch", fontsize=8)
    cmap = plt.get_cmap("viridis")
    for k, a in enumerate(range(-4, 17, 4)):
        i = int(np.argmin(np.abs(s.alpha_deg - a)))
        a2.semilogy(s.patch_mm, s.normalised_deflection_nm[i] * 1e3, color=cmap(k / 5),
                    label=f"{a} deg")
    a2.axvline(30, color="k", ls=":", lw=1)
    a2.text(30.5, a2.get_ylim()[0] * 2, "paper: ~30 mm", fontsize=8)
    a2.axvline(s.panel_mm, color="r", ls="--", lw=1)
    a2.text(s.panel_mm + 0.5, a2.get_ylim()[0] * 8, f"P = 36.2 mm panel ({s.panel_mm:.1f})",
            fontsize=8, color="r")
    a2.set_xlabel("patch size [mm]")
    a2.set_ylabel("w D [N m mm] (Navier, simply supported)")
    a2.set_title("Fig. 12: normalised patch deflection")
    a2.legend(title="alpha", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)
    print(f"\nwrote {path.relative_to(ROOT)}", file=sys.stderr)


def compare_neuralfoil(aero) -> None:
    try:
        import neuralfoil as nf
    except ImportError:
        print("\n(NeuralFoil not installed: no viscous comparison)", file=sys.stderr)
        return
    from fabgen.airfoil import naca4

    af = naca4("0012", chord_mm=1.0)
    coords = np.vstack([af.upper[::-1], af.lower[1:]])
    alphas = np.array([0.0, 4.0, 8.0, 12.0, 14.0, 16.0])
    res = nf.get_aero_from_coordinates(coords, alpha=alphas, Re=3.69e5, model_size="xlarge")
    cl_panel = aero.panels.lift_coefficients(np.radians(alphas))
    x = np.asarray(nf.bl_x_points)
    p = aero.panels
    rows = []
    for k, a in enumerate(alphas):
        ue = np.array([res[f"upper_bl_ue/vinf_{i}"][k] for i in range(32)])
        cp_nf = 1 - ue**2
        up = p.upper
        cp_pm = np.interp(x, p.x[up], p.pressure_coefficients(math.radians(a))[0][up])
        rows.append([f"{a:g}", f"{cl_panel[k]:.3f}", f"{res['CL'][k]:.3f}",
                     f"{cp_pm[0]:.2f} / {cp_nf[0]:.2f}", f"{cp_pm[6]:.2f} / {cp_nf[6]:.2f}",
                     f"{res['analysis_confidence'][k]:.2f}"])
    print(f"\nSection (2-D) panel method vs NeuralFoil {nf.__version__ if hasattr(nf, '__version__') else ''}"
          " (xlarge, Re = 3.69e5)\n")
    print(table(["alpha [deg]", "Cl panel", "Cl NeuralFoil", f"Cp upper x/c={x[0]:.3f}",
                 f"Cp upper x/c={x[6]:.3f}", "NF confidence"], rows))


if __name__ == "__main__":
    main()
