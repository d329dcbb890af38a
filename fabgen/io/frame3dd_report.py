"""What ``fabgen solve`` reports of a solved Frame3DD input besides the ``.out``: the summary
lines it prints and the ``--json`` document.

Results are in the ``.3dd`` file's own units; element end forces in local axes, in Frame3DD's
convention (the forces the nodes apply to the element ends: Nx1 > 0 is compression, Nx2 > 0
tension).
"""

from __future__ import annotations

import json

import numpy as np

END_FORCE_ORDER = ("Nx1", "Vy1", "Vz1", "Txx1", "Myy1", "Mzz1", "Nx2", "Vy2", "Vz2", "Txx2", "Myy2", "Mzz2")


def summary_lines(inp, results, modal, elapsed_s: float) -> list[str]:
    """The short table ``fabgen solve`` prints: counts, each case's largest translation, residual
    and equilibrium error, the frequencies [Hz] and the solve time [s]."""
    model = inp.model
    n_free = int((~model.supports).sum())
    lines = [f"{inp.title}",
             f"  nodes {model.n_nodes}, elements {model.n_elements}, DOF {model.n_dof} "
             f"({n_free} free), load cases {len(results)}"]  # fmt: skip
    for i, r in enumerate(results):
        mag = np.abs(r.displacements[:, :3])
        node = int(np.argmax(mag.max(axis=1)))
        lines.append(f"  case {i + 1}: max |translation| {mag.max():.6g} at node {node + 1}, "
                     f"residual {r.residual:.1e}, equilibrium error {r.equilibrium_error:.1e}, "
                     f"backend {r.backend}")  # fmt: skip
    if modal is not None:
        lines.append("  frequencies [Hz]: " + ", ".join(f"{f:.6g}" for f in modal.frequencies_hz))
    lines.append(f"  solve time {elapsed_s:.3f} s")
    return lines


def format_json(inp, results, modal, refusals: list[str]) -> str:
    """The ``--json`` document: displacements, reactions (restrained nodes, 1-based id first),
    element end forces, the equilibrium residuals, the frequencies and what Frame3DD would refuse."""
    model = inp.model
    restrained = np.flatnonzero(model.supports.any(axis=1))
    doc = {
        "title": inp.title,
        "units": "the .3dd file's own (force, length, mass, time consistent)",
        "element_nodes": (model.elements + 1).tolist(),
        "end_force_order": list(END_FORCE_ORDER),
        "end_forces_note": "local axes; the forces the nodes apply to the element ends (Frame3DD's "
        "convention: Nx1 > 0 is compression, Nx2 > 0 tension)",
        "load_cases": [
            {
                "displacements": r.displacements.tolist(),
                "reactions": [[int(j) + 1, *map(float, r.reactions[j])] for j in restrained],
                "element_end_forces": r.element_end_forces.tolist(),
                "residual": float(r.residual),
                "rms_equilibrium_error": float(r.equilibrium_error),
                "geometric_iterations": int(r.iterations),
            }
            for r in results
        ],
    }
    if modal is not None:
        doc["modal"] = {"frequencies_hz": modal.frequencies_hz.tolist(), "total_mass": modal.total_mass}
    if refusals:
        doc["frame3dd_refusals"] = refusals
    return json.dumps(doc, indent=1) + "\n"
