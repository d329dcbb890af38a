"""``fabgen solve MODEL.3dd [--json FILE] [--out FILE] [--modes N] [--backend ...]``: static (+ modal)
analysis of a Frame3DD input file.

``--json`` writes displacements, reactions, element end forces, the equilibrium residuals and the
frequencies; ``--out`` writes Frame3DD's own text output format (:mod:`fabgen.io.frame3dd_out`).
Before solving, everything Frame3DD itself would refuse in the file is printed as a
``fabgen: warning:`` line (:func:`fabgen.io.frame3dd.frame3dd_refusals`): fabgen solves such files,
Frame3DD does not.
"""

from __future__ import annotations

import argparse

BACKENDS = ("auto", "pardiso", "splu", "amg")
END_FORCE_ORDER = ("Nx1", "Vy1", "Vz1", "Txx1", "Myy1", "Mzz1", "Nx2", "Vy2", "Vz2", "Txx2", "Myy2", "Mzz2")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "solve",
        help="solve a Frame3DD .3dd frame model (static load cases, optional modes)",
        description="Static analysis of every load case of a Frame3DD .3dd file, plus modes when asked "
        "for in the file or with --modes. Results are in the file's own units. Anything Frame3DD would "
        "refuse in the file is reported as a warning.",
    )
    p.add_argument("model", help="Frame3DD input file (.3dd)")
    p.add_argument("--json", metavar="FILE", help="write displacements, reactions, element end forces, "
                   "equilibrium residuals and frequencies as JSON")
    p.add_argument("--out", metavar="FILE", help="write Frame3DD's text output format (.out): the same "
                   "sections and columns, results with 17 significant digits")
    p.add_argument("--frame3dd-digits", action="store_true", help="with --out: print results with "
                   "Frame3DD's own fixed-point formats (6 decimals for displacements, 3 for forces)")
    p.add_argument("--modes", type=int, metavar="N", help="number of modes (overrides the file; 0 = none)")
    p.add_argument("--backend", choices=BACKENDS, default="auto", help="sparse solver backend (default: auto)")
    p.set_defaults(func=run)


def _check_output_file(option: str, name: str | None, model: str) -> None:
    """A one-line error (exit 2) before any work when ``name`` cannot be written as a file:
    the one output-file rule of every command (:func:`fabgen.stages.output.check_output_file`:
    never the model itself, never through a link, never onto a FIFO or a device); ``-`` is
    standard output."""
    from fabgen.stages.output import check_output_file

    if name is None or name == "-":
        return
    check_output_file(name, inputs=(model,))


def _write_text(option: str, name: str, text: str, model: str) -> None:
    from fabgen.stages.output import emit_output

    emit_output(name, text, inputs=(model,))


def _check_mass(model, lumped: bool, source: str) -> None:
    """Modal analysis needs mass at every free DOF: a named error instead of a LinAlgError."""
    import numpy as np

    from fabgen.errors import ModelError
    from fabgen.solver import elements as el
    from fabgen.solver.assemble import DofMap
    from fabgen.solver.modal import mass_matrix
    from fabgen.solver.static import describe_dofs

    dofs = DofMap.of(model)
    if dofs.n_free == 0:
        return
    if not (np.any(model.density > 0) or np.any(model.element_extra_mass > 0) or np.any(model.node_mass > 0)
            or np.any(model.node_inertia > 0)):  # fmt: skip
        raise ModelError(f"{source}: modes asked for, but the model has no mass (every density, extra "
                         "element mass and node mass is 0)")
    diag = mass_matrix(model, dofs, el.local_axes(model), lumped).diagonal()
    zero = np.flatnonzero(diag <= 1e-300)
    if zero.size:
        raise ModelError(f"{source}: modes asked for, but {zero.size} free DOFs have no mass: "
                         f"{describe_dofs(dofs.free[zero], limit=4)}")


def run(args: argparse.Namespace) -> int:
    import builtins
    import functools
    import dataclasses
    import json
    import sys
    import time
    import warnings

    import numpy as np

    from fabgen.errors import InputFileError, UnstableStructureError
    from fabgen.io.frame3dd import Frame3DDWarning, frame3dd_refusals, read_3dd
    from fabgen.solver import solve_static  # solve_modal (SciPy's eigensolvers) only when asked

    from fabgen.errors import OutputError

    if args.json == "-" and args.out == "-":
        raise OutputError("--json - and --out -: only one of them can be standard output")
    _check_output_file("--json", args.json, args.model)
    _check_output_file("--out", args.out, args.model)
    # standard output carries the file: the summary goes aside
    say = functools.partial(builtins.print, file=sys.stderr) if "-" in (args.json, args.out) \
        else builtins.print
    t0 = time.perf_counter()
    inp = read_3dd(args.model)
    model = inp.model
    n_free = int((~model.supports).sum())
    if args.modes is not None and not 0 <= args.modes <= n_free:
        raise InputFileError(f"--modes {args.modes}: must be 0 .. {n_free} (the free DOFs of {args.model})")
    n_modes = inp.modal.n_modes if args.modes is None else args.modes
    with warnings.catch_warnings():
        warnings.simplefilter("always", Frame3DDWarning)
        warnings.showwarning = lambda message, *a, **k: builtins.print(f"fabgen: warning: {message}", file=sys.stderr)
        refusals = frame3dd_refusals(inp._replace(modal=dataclasses.replace(inp.modal, n_modes=n_modes)))
        for msg in refusals:
            warnings.warn(f"{args.model}: Frame3DD would refuse this file: {msg}", Frame3DDWarning, stacklevel=2)
    results = solve_static(model, inp.cases, backend=args.backend) if inp.cases else []
    modal = None
    axial = results[-1].stiffness_axial_force if results else None
    if n_modes > 0:
        from fabgen.solver import solve_modal

        _check_mass(model, inp.modal.lumped, args.model)
        try:
            modal = solve_modal(model, n_modes, lumped=inp.modal.lumped, shift=inp.modal.shift,
                                backend=args.backend, axial_force=axial)  # fmt: skip
        except (np.linalg.LinAlgError, ArithmeticError, RuntimeError) as exc:
            if isinstance(exc, UnstableStructureError):
                raise
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise UnstableStructureError(f"{args.model}: the modal analysis failed ({first})") from None
        if not np.all(np.isfinite(modal.frequencies_hz)):
            raise UnstableStructureError(f"{args.model}: the modal analysis returned non-finite frequencies")
    elapsed = time.perf_counter() - t0
    restrained = np.flatnonzero(model.supports.any(axis=1))
    say(f"{inp.title}")
    say(f"  nodes {model.n_nodes}, elements {model.n_elements}, DOF {model.n_dof} "
          f"({n_free} free), load cases {len(results)}")  # fmt: skip
    for i, r in enumerate(results):
        mag = np.abs(r.displacements[:, :3])
        node = int(np.argmax(mag.max(axis=1)))
        say(f"  case {i + 1}: max |translation| {mag.max():.6g} at node {node + 1}, "
              f"residual {r.residual:.1e}, equilibrium error {r.equilibrium_error:.1e}, "
              f"backend {r.backend}")  # fmt: skip
    if modal is not None:
        say("  frequencies [Hz]: " + ", ".join(f"{f:.6g}" for f in modal.frequencies_hz))
    say(f"  solve time {elapsed:.3f} s")
    if args.out:
        from fabgen.io.frame3dd_out import format_out

        text = format_out(inp, results, modal, full_precision=not args.frame3dd_digits,
                          axial_force=axial, source=args.model)  # fmt: skip
        _write_text("--out", args.out, text, args.model)
        if args.out != "-":
            builtins.print(f"  wrote {args.out}", file=sys.stderr)
    if args.json:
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
        _write_text("--json", args.json, json.dumps(doc, indent=1) + "\n", args.model)
        if args.json != "-":
            builtins.print(f"  wrote {args.json}", file=sys.stderr)
    return 0
