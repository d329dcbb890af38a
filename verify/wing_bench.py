"""The dmw-2017 template's bench figures, modes and masses beside the paper's (Jenett et al. 2017),
and the lattice densities with fabgen's counting convention. Prints tables; saves the sweep plot.

Run: python verify/wing_bench.py [OUTDIR]   (default out/verify-paper)
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace
from pathlib import Path

from fabgen.analysis import verify_wing
from fabgen.lattice import build_block
from fabgen.spec import load_spec
from fabgen.wing import build_wing

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/verify-paper")
    out.mkdir(parents=True, exist_ok=True)
    spec = load_spec(ROOT / "templates" / "dmw-2017.toml")
    bare = replace(spec, lumped_mass=replace(spec.lumped_mass, skin_g=0.0))
    r = verify_wing(build_wing(spec))
    rb = verify_wing(build_wing(bare))
    b = r.bench
    print("| figure | fabgen | paper |\n|---|---:|---:|")
    rows = [("flexural modulus E_f [MPa]", b.flexural_modulus_pa / 1e6, "184 (sim), 191 (test)"),
            ("torsional spring constant [N m/rad]", b.spring_constant_nm_per_rad, "14.9 (sim), 12 (test)"),
            ("drive stiffness, tip torque [N m/rad]", b.drive_stiffness_nm_per_rad, "-"),
            ("axial lattice [N/m]", b.lattice_axial_n_per_m, "0.3e7"),
            ("axial tube [N/m]", b.tube_axial_n_per_m, "1.2e7"),
            ("axial wing [N/m]", b.wing_axial_n_per_m, "1.5e7"),
            ("mass from struts [g]", r.struts_g, "110 (102 measured)"),
            ("mass from struts, l = P sqrt(2)/2 [g]", r.struts_paper_convention_g, "110")]
    for name, v, p in rows:
        print(f"| {name} | {v:.4g} | {p} |")
    paper = ["1.67 1st torsion", "3.76 1st bending-torsion", "4.63 1st in-plane bending",
             "6.29 2nd torsion", "-", "-"]
    print("\n| mode | fabgen (skin as lumped mass) | fabgen (no skin) | paper |\n|---|---|---|---|")
    for m, mb, p in zip(r.modes, rb.modes, paper):
        print(f"| {m.index} | {m.frequency_hz:.3g} Hz {m.label} | {mb.frequency_hz:.3g} Hz {mb.label} | {p} |")
    p, w, rho = 36.2, 1.524, 1600.0
    print("\n| lattice | struts per cell (fabgen, shared once) | density [kg/m^3] | paper |\n|---|---:|---:|---:|")
    for cell, ref in (("cuboct", 21.4), ("kelvin", 6.1)):
        lat = build_block(4, 4, 4, cell=cell, pitch_mm=p)
        dens = lat.strut_lengths().sum() * w * w * 1e-9 * rho / (64 * (p * 1e-3) ** 3) / 1e9 * 1e9
        print(f"| {cell} | {lat.n_struts / 64:.3g} | {dens:.3g} | {ref} |")
    print(f"\n(cuboct by the paper's own formula: 12 x P/sqrt(2) x w^2 x rho / P^3 ="
          f" {12 * p / math.sqrt(2) * w * w * rho / p**3:.3g} kg/m^3)")


if __name__ == "__main__":
    main()
