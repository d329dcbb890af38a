"""``fabgen solve MODEL.3dd [--json FILE] [--modes N] [--backend ...]``: static (+ modal) analysis."""

from __future__ import annotations

import argparse

BACKENDS = ("auto", "pardiso", "splu", "amg")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "solve",
        help="solve a Frame3DD .3dd frame model (static load cases, optional modes)",
        description="Static analysis of every load case of a Frame3DD .3dd file, plus modes when asked "
        "for in the file or with --modes. Results are in the file's own units.",
    )
    p.add_argument("model", help="Frame3DD input file (.3dd)")
    p.add_argument("--json", metavar="FILE", help="write displacements, reactions and frequencies as JSON")
    p.add_argument("--modes", type=int, metavar="N", help="number of modes (overrides the file; 0 = none)")
    p.add_argument("--backend", choices=BACKENDS, default="auto", help="sparse solver backend (default: auto)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json
    import sys
    import time
    from pathlib import Path

    import numpy as np

    from fabgen.io.frame3dd import read_3dd
    from fabgen.solver import solve_modal, solve_static

    t0 = time.perf_counter()
    inp = read_3dd(args.model)
    model = inp.model
    results = solve_static(model, inp.cases, backend=args.backend) if inp.cases else []
    n_modes = inp.modal.n_modes if args.modes is None else args.modes
    modal = None
    if n_modes > 0:
        modal = solve_modal(
            model,
            n_modes,
            lumped=inp.modal.lumped,
            shift=inp.modal.shift,
            backend=args.backend,
            axial_force=results[-1].stiffness_axial_force if results else None,
        )
    elapsed = time.perf_counter() - t0
    restrained = np.flatnonzero(model.supports.any(axis=1))
    print(f"{inp.title}")
    print(f"  nodes {model.n_nodes}, elements {model.n_elements}, DOF {model.n_dof} "
          f"({int((~model.supports).sum())} free), load cases {len(results)}")  # fmt: skip
    for i, r in enumerate(results):
        mag = np.abs(r.displacements[:, :3])
        node = int(np.argmax(mag.max(axis=1)))
        print(f"  case {i + 1}: max |translation| {mag.max():.6g} at node {node + 1}, "
              f"residual {r.residual:.1e}, backend {r.backend}")  # fmt: skip
    if modal is not None:
        print("  frequencies [Hz]: " + ", ".join(f"{f:.6g}" for f in modal.frequencies_hz))
    print(f"  solve time {elapsed:.3f} s")
    if args.json:
        doc = {
            "title": inp.title,
            "load_cases": [
                {
                    "displacements": r.displacements.tolist(),
                    "reactions": [[int(j) + 1, *map(float, r.reactions[j])] for j in restrained],
                }
                for r in results
            ],
        }
        if modal is not None:
            doc["modal"] = {"frequencies_hz": modal.frequencies_hz.tolist()}
        Path(args.json).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
        print(f"  wrote {args.json}", file=sys.stderr)
    return 0
