"""The dmw-2017 template beside the paper (Jenett et al. 2017): bench figures, modes and masses of
fabgen's frame model with and without the parts' surface caps (the modes with what `fabgen
verify` puts on the nodes: the parts' joint material, ties, pins, the tip cap and its collar),
and the lattice densities and effective moduli of cuboct and Kelvin blocks with fabgen's
counting convention. Prints Markdown tables (copied into verify/README.md).

Run: python verify/wing_bench.py
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from fabgen.analysis import verify_wing
from fabgen.analysis.frame import square_strut_model
from fabgen.lattice import build_block
from fabgen.parts.catalog import parts_catalog
from fabgen.solver import LoadCase, solve_static
from fabgen.spec import RootFixture, TipCap, load_spec
from fabgen.model3d import place_wing
from fabgen.as_built import as_built
from fabgen.pipeline import wing_from_spec

ROOT = Path(__file__).resolve().parents[1]
PAPER_MODES = ["1.67 1st torsion", "3.76 1st bending-torsion", "4.63 1st in-plane bending",
               "6.29 2nd torsion", "-", "-"]


def block_modulus(cell: str, n: int, *, pitch_mm: float = 36.2, width_mm: float = 1.524,
                  e_pa: float = 27e9, nu: float = 0.3) -> float:
    """Effective Young's modulus [Pa] of an n x n x n block in z: the bottom face held in z (one
    node pinned, one held in x against rigid motion), an even pressure on the top face's nodes,
    E = (F / A) / (mean top displacement / height). Edges are free, so this is a finite-block
    value (below the periodic one for bending-dominated cells)."""
    lat = build_block(n, n, n, cell=cell, pitch_mm=pitch_mm)
    nodes = lat.nodes * 1e-3
    z = nodes[:, 2]
    bottom, top = np.flatnonzero(z < 1e-9), np.flatnonzero(z > z.max() - 1e-9)
    sup = np.zeros((len(nodes), 6), bool)
    sup[bottom, 2] = True
    sup[bottom[0], :] = True
    sup[bottom[-1], 0] = True
    model = square_strut_model(lat, sup, strut_mm=width_mm, youngs_modulus_pa=e_pa,
                               poisson_ratio=nu)
    force = 1.0
    f = np.zeros((len(nodes), 6))
    f[top, 2] = -force / len(top)
    (r,) = solve_static(model, [LoadCase(nodal=f)])
    strain = -r.displacements[top, 2].mean() / (z.max() - z.min())
    side = n * pitch_mm * 1e-3
    return force / side**2 / strain


def block_density(cell: str, n: int = 4, pitch_mm: float = 36.2, width_mm: float = 1.524,
                  rho: float = 1600.0) -> float:
    """Struts (node-to-node length x section x density, each once) over the block volume [kg/m^3]."""
    lat = build_block(n, n, n, cell=cell, pitch_mm=pitch_mm)
    return lat.strut_lengths().sum() * width_mm**2 * 1e-9 * rho / (n * pitch_mm * 1e-3) ** 3


def _with(spec, **sections):
    return replace(spec, **{k: replace(getattr(spec, k), **v) for k, v in sections.items()})


def main() -> None:
    spec = load_spec(ROOT / "templates" / "dmw-2017.toml")
    wing = wing_from_spec(spec)
    catalog, _ = parts_catalog(wing)
    model = place_wing(wing, catalog)
    built = as_built(wing, catalog, None, model)  # as `fabgen verify`: the wing the parts make
    t0 = time.perf_counter()
    full = verify_wing(wing, as_built=built)
    seconds = time.perf_counter() - t0
    no_skin_spec = _with(spec, lumped_mass={"skin_g": 0.0})
    no_skin = verify_wing(wing_from_spec(no_skin_spec), as_built=built)
    struts = verify_wing(wing_from_spec(no_skin_spec), caps=False)
    print(f"verify of the full model: {seconds:.2f} s (parts already cut)\n")
    print("| figure | struts only (the paper's model) | struts + caps (fabgen) | paper |")
    print("|---|---:|---:|---:|")
    rows = [("flexural modulus E_f, w = chord, h = thickness [MPa]",
             lambda r: r.bench.flexural_modulus_pa / 1e6, "184 (sim), 191 (test)"),
            ("E_f with the lattice's extents (181 x 34.8 mm) [MPa]",
             lambda r: r.bench.flexural_modulus_lattice_pa / 1e6, "-"),
            ("torsional spring constant [N m/rad]", lambda r: r.bench.spring_constant_nm_per_rad,
             "14.9 (sim), 12 (test)"),
            ("drive stiffness, tip torque [N m/rad]", lambda r: r.bench.drive_stiffness_nm_per_rad,
             "-"),
            ("axial lattice [N/m]", lambda r: r.bench.lattice_axial_n_per_m, "0.3e7"),
            ("axial tube [N/m]", lambda r: r.bench.tube_axial_n_per_m, "1.2e7"),
            ("axial wing [N/m]", lambda r: r.bench.wing_axial_n_per_m, "1.5e7")]
    for name, get, paper in rows:
        print(f"| {name} | {get(struts):.3g} | {get(full):.3g} | {paper} |")
    print("\n| root fixture / tip cap | E_f [MPa] | tau [N m/rad] | drive [N m/rad] "
          "| modes 1-4 [Hz] |\n|---|---:|---:|---:|---|")
    for root, cap in (("rib", "plate"), ("rib", "diamond"), ("face", "plate"), ("face", "diamond")):
        variant = _with(spec, bench={"root_fixture": RootFixture(root)},
                        torque_tube={"tip_cap": TipCap(cap)})
        variant_wing = wing_from_spec(variant)
        variant_parts, _ = parts_catalog(variant_wing)
        r = verify_wing(variant_wing, modes=4, as_built=as_built(
            variant_wing, variant_parts, None, place_wing(variant_wing, variant_parts)))
        modes = ", ".join(f"{m.frequency_hz:.3g} {m.label}" for m in r.modes)
        print(f"| {root} / {cap}{' (default)' if (root, cap) == ('rib', 'plate') else ''} "
              f"| {r.bench.flexural_modulus_pa / 1e6:.3g} | {r.bench.spring_constant_nm_per_rad:.3g} "
              f"| {r.bench.drive_stiffness_nm_per_rad:.3g} | {modes} |")
    print("\n| mass [g] | fabgen | paper |\n|---|---:|---:|")
    for name, v, paper in (
            ("struts, node-to-node lengths", full.struts_g, "110 from struts"),
            ("struts, the paper's l = P sqrt(2)/2 each", full.struts_paper_convention_g, "110"),
            ("surface caps (stringer caps strut-wide, rib caps as cut)", full.caps_g, "-"),
            ("cut parts (outlines x thickness x density)", full.outlines_g, "102 measured"),
            ("  of which ribs / stringers / spar sheet", None, "-"),
            ("joint material beyond struts + caps", full.joints_g, "-"),
            ("torque tube (CHOSEN 12.7 x 2.0 mm, 120 GPa)", full.tube_g, "-"),
            ("skin (Kapton, lumped)", full.skin_g, "-")):
        if v is None:
            v_txt = " / ".join(f"{g:.1f}" for g in full.outlines_by_family_g.values())
        else:
            v_txt = f"{v:.1f}"
        print(f"| {name} | {v_txt} | {paper} |")
    print("\n| mode | struts only, no skin | fabgen (caps, parts, ties, pins, tip cap) no skin "
          "| fabgen with skin | paper |\n|---|---|---|---|---|")
    for a, b, c, p in zip(struts.modes, no_skin.modes, full.modes, PAPER_MODES):
        cell = lambda m: f"{m.frequency_hz:.3g} Hz {m.label} ({m.shares[m.kind]:.0%})" \
            if m.kind in m.shares else f"{m.frequency_hz:.3g} Hz {m.label}"  # noqa: E731
        print(f"| {a.index} | {cell(a)} | {cell(b)} | {cell(c)} | {p} |")
    es = spec.material.youngs_modulus_pa
    print("\n| lattice | struts per cell | density [kg/m^3] | E_eff, 6^3 block [MPa] | E_eff / E_s "
          "| paper density | paper E_eff |\n|---|---:|---:|---:|---:|---:|---:|")
    for cell, ref_rho, ref_e in (("cuboct", 21.4, "~1.0 GPa"), ("kelvin", 6.1, "~0.02 GPa")):
        lat = build_block(4, 4, 4, cell=cell)
        e = block_modulus(cell, 6, e_pa=es)
        print(f"| {cell} | {lat.n_struts / 64:.3g} | {block_density(cell):.3g} | {e / 1e6:.3g} "
              f"| {e / es:.2e} | {ref_rho} | {ref_e} |")
    p, w, rho = 36.2, 1.524, 1600.0
    rel = 12 * p / math.sqrt(2) * w * w / p**3
    print(f"\n(cuboct by the paper's own formula: 12 x P/sqrt(2) x w^2 x rho / P^3 ="
          f" {rel * rho:.3g} kg/m^3; the Voigt bound E_s x relative density = "
          f"{es * rel / 1e6:.0f} MPa)")


if __name__ == "__main__":
    main()
