"""``fabgen verify SPEC [-o DIR] [--json FILE]``: stiffness, mass and modes before cutting.

Prints the table (figure, value, unit, requirement, pass/fail) and writes verify.json, verify.md,
wing.3dd, wing-bend.3dd and preview/verify-*.png into DIR (default ``out/<name>/verify/``, written
atomically: a failed run leaves the previous folder intact). ``--json FILE`` also writes the JSON
record there (``-`` for stdout). Exit 1 when a requirement fails, 2 for a bad spec.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("verify", help="stiffness, mass and natural frequencies of the wing",
                              description=__doc__)
    p.add_argument("spec", help="wing spec (TOML), e.g. templates/dmw-2017.toml")
    p.add_argument("-o", "--output", metavar="DIR", help="output folder (default out/<name>/verify/)")
    p.add_argument("--json", metavar="FILE", help="also write verify.json to FILE ('-' = stdout)")
    p.add_argument("--modes", type=int, default=6, help="natural modes to compute (default 6)")
    p.add_argument("--no-pictures", action="store_true", help="skip the PNG pictures")
    p.add_argument("--allow-large", action="store_true",
                   help="lift the size limits (cells, DOF, memory) for big machines")
    p.set_defaults(func=run)


#: the most natural modes ``verify`` computes (shift-invert Lanczos on the lowest; beyond a few
#: dozen the eigenproblem grows towards a dense one of every DOF)
MAX_MODES = 50


def failure_line(q) -> str:
    """One line for a failed check: what, its value and limit, and where (the case, the member)."""
    what = "check failed" if q.physics else "requirement failed"
    where = f": {q.detail}" if q.detail else ""
    return (f"fabgen: {what}: {q.name} = {q.value:.4g} {q.unit}"
            f" ({'max' if q.kind == 'max' else 'min'} {q.limit:.4g}){where}")


def run(args: argparse.Namespace) -> int:
    from fabgen.startup import load_scipy

    load_scipy()  # before anything imports SciPy: without numpy's tools
    from fabgen.errors import SpecError
    from fabgen.stages.output import check_output_file, write_output_file
    from fabgen.pipeline import check_wing
    from fabgen.spec import load_spec
    from fabgen.spec import spec_hash
    from fabgen.stages.output import check_output_target, dumps_json, staged_output, write_manifest
    from fabgen.stages.verify_report import format_table, write_verify

    if not 1 <= args.modes <= MAX_MODES:
        raise SpecError(f"--modes = {args.modes}: must be 1 .. {MAX_MODES} (the lowest modes"
                        " are what a wing check needs; more is a job for fabgen solve)")
    start = time.perf_counter()
    spec = load_spec(args.spec)
    out = check_output_target(Path(args.output) if args.output
                              else Path("out") / spec.name / "verify")
    if args.json and args.json != "-":
        check_output_file(Path(args.json), inputs=(args.spec,))
    checked = check_wing(spec, modes=args.modes, allow_large=args.allow_large,
                         progress=args.say, alongside=True)
    result = checked.verify
    with staged_output(out) as stage:
        files = write_verify(stage, result, pictures=not args.no_pictures, processes=2)
        write_manifest(stage, spec_hash=spec_hash(spec))
    if args.json:
        text = dumps_json(result.to_json())
        if args.json == "-":
            sys.stdout.write(text)
        else:
            write_output_file(Path(args.json), text, inputs=(args.spec,))
    if args.json != "-":
        print(format_table(result))
        print(f"output  {out} ({len(files)} files, {time.perf_counter() - start:.2f} s)")
    for q in result.failed:
        print(failure_line(q), file=sys.stderr)
    if checked.fit is not None and not checked.fit.ok:
        from fabgen.stages.model3d import report_fit

        report_fit(checked.fit)
        return 1
    return 0 if result.passed else 1
