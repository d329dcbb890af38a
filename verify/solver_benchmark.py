"""Benchmark of the sparse frame solver on cuboct n×n×n cantilevers (not a timed test).

Cuboct voxel = octahedron with its 6 vertices at the voxel face centres, 12 struts; shared face
nodes merged. Pitch 36.2 mm, 1.524 mm square struts, E = 30 GPa, nu = 0.3, 1600 kg/m^3 (SI units);
face x = 0 clamped, Fz = -1 N spread over the far face x = n P.

    python verify/solver_benchmark.py                 # n = 4 8 12 16 20 30 40, writes solver_benchmark.md
    python verify/solver_benchmark.py --sizes 4 8     # a subset
    python verify/solver_benchmark.py --case 8        # one size in this process, JSON on stdout

Each size runs in its own process so that the peak RSS is that case's own.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

PITCH = 0.0362
B = 1.524e-3
E = 30e9
NU = 0.3
RHO = 1600.0
MODAL_MAX_N = 20


def cuboct_block(n: int, pitch: float = PITCH) -> tuple[np.ndarray, np.ndarray]:
    """nodes (k, 3) [m] sorted lexicographically, elements (12 n³, 2) int64 (smaller node first)."""
    from fabgen.lattice import build_block

    lattice = build_block(n, pitch_mm=pitch)  # unit-agnostic: pitch in metres gives metres
    return np.array(lattice.nodes), np.array(lattice.struts)


def cantilever(n: int):
    from fabgen.solver import FrameModel, LoadCase

    nodes, el = cuboct_block(n)
    a = B * B
    q = 1.0 / 3.0 - 0.2244 / (1.0 + 0.1607)
    sup = np.zeros((nodes.shape[0], 6), dtype=bool)
    sup[np.isclose(nodes[:, 0], 0.0)] = True
    model = FrameModel(
        nodes=nodes, elements=el, area=a, shear_area_y=a * (5 + 5 * NU) / (6 + 5 * NU),
        shear_area_z=a * (5 + 5 * NU) / (6 + 5 * NU), torsion_j=q * B**4, inertia_y=B**4 / 12,
        inertia_z=B**4 / 12, youngs_modulus=E, shear_modulus=E / (2 * (1 + NU)), density=RHO, supports=sup,
    )  # fmt: skip
    far = np.isclose(nodes[:, 0], n * PITCH)
    f = np.zeros((nodes.shape[0], 6))
    f[far, 2] = -1.0 / far.sum()
    return model, LoadCase(nodal=f)


def run_case(n: int, modal: bool) -> dict:
    from fabgen.solver import solve_modal, solve_static
    from fabgen.solver.assemble import DofMap, assemble
    from fabgen.solver.elements import local_axes

    t = time.perf_counter()
    model, case = cantilever(n)
    build = time.perf_counter() - t
    dofs = DofMap.of(model)
    t = time.perf_counter()
    k_ff, _ = assemble(model, dofs, "stiffness", rot=local_axes(model))
    assembly = time.perf_counter() - t
    nnz = int(k_ff.nnz)
    del k_ff
    t = time.perf_counter()
    res = solve_static(model, [case])[0]
    static = time.perf_counter() - t
    out = dict(n=n, nodes=model.n_nodes, elements=model.n_elements, dof=model.n_dof, free_dof=dofs.n_free, nnz=nnz,
               build_s=build, assembly_s=assembly, static_s=static, backend=res.backend, residual=res.residual,
               tip_dz=float(res.displacements[np.isclose(model.nodes[:, 0], n * PITCH), 2].mean()))  # fmt: skip
    if modal:
        t = time.perf_counter()
        m = solve_modal(model, 10)
        out["modal_s"] = time.perf_counter() - t
        out["frequencies_hz"] = m.frequencies_hz.tolist()
    out["peak_rss_gb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2
    return out


def cli_time(n: int, workdir: Path) -> float:
    """Wall time of a whole `fabgen solve` process on the n-cantilever written as .3dd."""
    from fabgen.io.frame3dd import write_3dd

    model, case = cantilever(n)
    path = workdir / f"cuboct_{n}.3dd"
    write_3dd(path, model, [case], title=f"cuboct {n}^3 cantilever (SI)")
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "fabgen", "solve", str(path)], check=True, capture_output=True)
        best = min(best, time.perf_counter() - t)
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[4, 8, 12, 16, 20, 30, 40])
    ap.add_argument("--case", type=int)
    ap.add_argument("--out", default=str(Path(__file__).with_name("solver_benchmark.md")))
    ap.add_argument("--reuse", help="JSON lines of earlier --case rows; sizes found there are not rerun")
    args = ap.parse_args()
    if args.case is not None:
        print(json.dumps(run_case(args.case, args.case <= MODAL_MAX_N)))
        return 0
    rows = []
    earlier = {}
    if args.reuse:
        for line in Path(args.reuse).read_text().splitlines():
            if line.startswith("{"):
                row = json.loads(line)
                earlier[row["n"]] = row
    for n in args.sizes:
        if n in earlier:
            rows.append(earlier[n])
            continue
        proc = subprocess.run([sys.executable, __file__, "--case", str(n)], capture_output=True, text=True)
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            return proc.returncode
        row = json.loads(proc.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        cli8 = cli_time(8, Path(tmp)) if 8 in args.sizes else None
    load = os.getloadavg()[0]
    lines = [
        "# Sparse frame solver benchmark: cuboct n×n×n cantilevers",
        "",
        "Generated by `python verify/solver_benchmark.py`. Pitch 36.2 mm, 1.524 mm square struts, E = 30 GPa,",
        "ν = 0.3, 1600 kg/m³; face x = 0 clamped, Fz = −1 N on the far face. Backend `auto`. Times are wall",
        f"seconds on this 2-core machine (load average {load:.1f} when written); peak memory is the case",
        "process's peak RSS (model build, assembly, static and modal solves together).",
        "",
        "| n | DOF | free DOF | elements | nnz(K_ff) | assembly s | static solve s | backend | modal 10 modes s | peak RSS GB | tip Dz m |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        modal = f"{r['modal_s']:.2f}" if "modal_s" in r else "–"
        lines.append(
            f"| {r['n']} | {r['dof']:,} | {r['free_dof']:,} | {r['elements']:,} | {r['nnz']:,} | {r['assembly_s']:.2f} | "
            f"{r['static_s']:.2f} | {r['backend']} | {modal} | {r['peak_rss_gb']:.2f} | {r['tip_dz']:.6e} |"
        )
    lines += ["", "Static solve = `solve_static` (assembly, factorization or AMG-CG, residual check, reactions, element forces)."]
    if cli8 is not None:
        lines += ["", f"Whole `fabgen solve` process on the n = 8 model (written as .3dd): {cli8:.2f} s (best of 3)."]
    Path(args.out).write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
