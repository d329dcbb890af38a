"""``fabgen solve MODEL.3dd [--json FILE] [--out FILE] [--modes N] [--backend ...]``: static (+ modal)
analysis of a Frame3DD input file; ``fabgen solve -i MODEL.3dd -o FILE.out`` as Frame3DD's own flags.

``--json`` writes displacements, reactions, element end forces, the equilibrium residuals and the
frequencies (:mod:`fabgen.io.frame3dd_report`); ``--out`` writes Frame3DD's own text output format
(:mod:`fabgen.io.frame3dd_out`) and, when the input's ``dx`` is > 0, Frame3DD's internal-force
files beside it (:mod:`fabgen.io.frame3dd_internal`). Before solving, everything Frame3DD itself
would refuse in the file is printed as a ``fabgen: warning:`` line
(:func:`fabgen.io.frame3dd.frame3dd_refusals`): fabgen solves such files, Frame3DD does not.
"""

from __future__ import annotations

import argparse
import contextlib

BACKENDS = ("auto", "pardiso", "splu", "amg")

#: the thread counts OpenBLAS (numpy's and SciPy's copies) reads as it loads
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "solve",
        help="solve a Frame3DD .3dd frame model (static load cases, optional modes)",
        description="Static analysis of every load case of a Frame3DD .3dd file (or of Frame3DD's\n"
        "spreadsheet .csv input), plus modes when asked for in the file or with --modes. Results are\n"
        "in the file's own units. Anything Frame3DD would refuse in the file is reported as a warning.\n"
        "\n"
        "With --out, when the file's dx (the x-axis increment for internal forces) is > 0, the .out\n"
        "holds Frame3DD's peak internal forces, and Frame3DD's internal-force files are written\n"
        "beside it, one per load case: OUT.if01, OUT.if02, ... (OUT: the name up to its last '.';\n"
        "none when --out is -). Not written: Frame3DD's plot files (.plt and the mesh and mode-shape\n"
        "data its gnuplot scripts read), its spreadsheet (_out.CSV) and Matlab (.m) outputs.",
    )
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("model", nargs="?", help="Frame3DD input file (.3dd, or a spreadsheet .csv)")
    source.add_argument("-i", dest="input", metavar="IN", help="the input file, as Frame3DD's -i (same as MODEL)")
    p.add_argument("--json", metavar="FILE", help="write displacements, reactions, element end forces, "
                   "equilibrium residuals and frequencies as JSON")
    p.add_argument("-o", "--out", metavar="FILE", help="write Frame3DD's text output format (.out; -o as "
                   "Frame3DD's): the same sections and columns, results with 17 significant digits, input "
                   "values Frame3DD's fixed formats would lose (|v| < 0.001 in a %%.3f column, e.g. an SI "
                   "node radius) as %%.3e; and the internal-force files OUT.ifNN when dx > 0")
    p.add_argument("--frame3dd-digits", action="store_true", help="with --out: print everything with "
                   "Frame3DD's own fixed-point formats, digit for digit (6 decimals for displacements, 3 "
                   "for forces, even where a small SI value prints as 0.0), and %%14.6e in the .ifNN files")
    p.add_argument("--modes", type=int, metavar="N", help="number of modes (overrides the file; 0 = none)")
    p.add_argument("--backend", choices=BACKENDS, default="auto", help="sparse solver backend (default: auto)")
    p.set_defaults(func=run)


def _check_output_file(name: str | None, model: str) -> None:
    """A one-line error (exit 2) before any work when ``name`` cannot be written as a file:
    the one output-file rule of every command (:func:`fabgen.stages.output.check_output_file`:
    never the model itself, never through a link, never onto a FIFO or a device); ``-`` is
    standard output."""
    if name is None or name == "-":
        return
    from fabgen.stages.output import check_output_file

    check_output_file(name, inputs=(model,))


#: ``fabgen.solver.modal.DENSE_MAX_DOF``, needed before that module (and SciPy's OpenBLAS) loads:
#: at most this many free DOFs, the modes come from dense LAPACK, above from ARPACK
DENSE_MODAL_MAX_DOF = 400


@contextlib.contextmanager
def _one_blas_thread(fresh: bool):
    """While the command runs in a process that has not loaded numpy yet (``fresh``): OpenBLAS
    on one thread, unless the user set a thread count (:data:`BLAS_THREAD_VARIABLES`). Yields
    ``release()``, which lets libraries loaded after it (SciPy's own OpenBLAS) take their own
    threads again. The variable is set only while the command runs.

    Measured here (2 cores, cuboct cantilevers): 10 modes of n = 12 (34 k DOF) in 4.5-5.8 s with
    SciPy's OpenBLAS (ARPACK's) on one thread against 10.6-12.6 s with its threads, which spin
    against MKL's between ARPACK's solves; numpy's import about 50 ms sooner (no thread pool to
    start); static results byte for byte the same. Dense LAPACK's modes of a small model keep
    SciPy's threads (``release``): there one thread rounds the near-zero modes of a free-free
    frame differently (exD's, 1e-7 of themselves), and the output stays as it was.
    """
    import os

    set_here = fresh and not any(v in os.environ for v in BLAS_THREAD_VARIABLES)
    if set_here:
        os.environ["OPENBLAS_NUM_THREADS"] = "1"

    def release() -> None:
        if set_here:
            os.environ.pop("OPENBLAS_NUM_THREADS", None)

    try:
        yield release
    finally:
        release()


def run(args: argparse.Namespace) -> int:
    import sys

    fresh = "numpy" not in sys.modules
    with _one_blas_thread(fresh) as release_blas:
        if fresh:
            from fabgen.startup import load_scipy

            load_scipy()  # the solver's, loaded here once
        return _solve(args, fresh, release_blas)


def _solve(args: argparse.Namespace, fresh: bool, release_blas) -> int:
    """The command. fresh : this process had not loaded numpy (MKL's threads are chosen for it);
    release_blas : gives SciPy's OpenBLAS its own threads (see :func:`_one_blas_thread`)."""
    import builtins
    import dataclasses
    import functools
    import sys
    import time
    import warnings

    from fabgen.errors import InputFileError, OutputError
    from fabgen.io.frame3dd import Frame3DDWarning, frame3dd_refusals, read_3dd
    from fabgen.io.frame3dd_report import summary_lines
    from fabgen.solver import solve_static

    source = args.model if args.model is not None else args.input
    if args.json == "-" and args.out == "-":
        raise OutputError("--json - and --out -: only one of them can be standard output")
    _check_output_file(args.json, source)
    _check_output_file(args.out, source)
    # standard output carries the file: the summary goes aside
    say = functools.partial(builtins.print, file=sys.stderr) if "-" in (args.json, args.out) \
        else builtins.print
    note = functools.partial(builtins.print, file=sys.stderr)
    t0 = time.perf_counter()
    inp = read_3dd(source)
    model = inp.model
    n_free = int((~model.supports).sum())
    if args.modes is not None and not 0 <= args.modes <= n_free:
        raise InputFileError(f"--modes {args.modes}: must be 0 .. {n_free} (the free DOFs of {source})")
    n_modes = inp.modal.n_modes if args.modes is None else args.modes
    if not (n_modes > 0 and DENSE_MODAL_MAX_DOF < n_free and n_modes < n_free - 1):
        release_blas()  # no ARPACK: SciPy's OpenBLAS (LAPACK, SuperLU) as it was
    internal_files = []
    if args.out:
        from fabgen.io import frame3dd_internal as fi
        from fabgen.stages.output import emit_output
    if args.out and fi.wanted(inp.output.dx):
        if args.out == "-":
            note("  internal-force files (.ifNN) not written: --out is standard output")
        else:
            internal_files = [fi.internal_force_path(args.out, lc + 1) for lc in range(len(inp.cases))]
            for path in internal_files:
                _check_output_file(str(path), source)
    with warnings.catch_warnings():
        warnings.simplefilter("always", Frame3DDWarning)
        warnings.showwarning = lambda message, *a, **k: note(f"fabgen: warning: {message}")
        refusals = frame3dd_refusals(inp._replace(modal=dataclasses.replace(inp.modal, n_modes=n_modes)))
        for msg in refusals:
            warnings.warn(f"{source}: Frame3DD would refuse this file: {msg}", Frame3DDWarning, stacklevel=2)
    if fresh and args.backend in ("auto", "pardiso"):  # every system here has n_free equations
        from fabgen.solver.backends import prefer_sequential_mkl

        prefer_sequential_mkl(n_free)
    results = solve_static(model, inp.cases, backend=args.backend) if inp.cases else []
    axial = results[-1].stiffness_axial_force if results else None
    modal = None
    if n_modes > 0:
        from fabgen.solver.modal import solve_modes_checked  # SciPy's eigensolvers when asked

        modal = solve_modes_checked(model, n_modes, inp.modal, args.backend, axial, source)
    for line in summary_lines(inp, results, modal, time.perf_counter() - t0):
        say(line)
    if args.out:
        from fabgen.io.frame3dd_out import format_out

        full = not args.frame3dd_digits
        internal = None
        if fi.wanted(inp.output.dx):
            internal = [fi.internal_forces(model, c, r, inp.output.dx) for c, r in zip(inp.cases, results)]
        text = format_out(inp, results, modal, full_precision=full, axial_force=axial, source=source,
                          internal=internal)  # fmt: skip
        emit_output(args.out, text, inputs=(source,))
        if args.out != "-":
            note(f"  wrote {args.out}")
        for lc, path in enumerate(internal_files):
            emit_output(path, fi.format_internal_force_file(
                model, internal[lc], title=inp.title, name=str(path), load_case=lc + 1,
                n_cases=len(inp.cases), full_precision=full), inputs=(source,))  # fmt: skip
        if internal_files:
            more = f" .. {internal_files[-1].name}" if len(internal_files) > 1 else ""
            note(f"  wrote {internal_files[0]}{more} (internal forces)")
    if args.json:
        from fabgen.io.frame3dd_report import format_json
        from fabgen.stages.output import emit_output

        emit_output(args.json, format_json(inp, results, modal, refusals), inputs=(source,))
        if args.json != "-":
            note(f"  wrote {args.json}")
    return 0
