"""``fabgen generate SPEC [-o DIR]``: everything needed to build the wing, in one folder."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("generate", help="write cut files, BOM, model and checks for a spec",
                              description=__doc__)
    p.add_argument("spec", help="wing spec (TOML), e.g. templates/dmw-2017.toml")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="output folder (default: out/<spec name>/)")
    p.add_argument("--no-verify", action="store_true",
                   help="skip the stiffness / mass / modes checks")
    p.add_argument("--no-pictures", action="store_true", help="skip the preview PNGs")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from fabgen.pipeline import generate
    from fabgen.spec import load_spec

    spec = load_spec(args.spec)
    out = Path(args.output) if args.output else Path("out") / spec.name
    start = time.perf_counter()
    result = generate(spec, out, progress=lambda msg: print(f"fabgen: {msg}", file=sys.stderr),
                      verify=not args.no_verify, pictures=not args.no_pictures)
    width = max(len(k) for k, _ in result.summary)
    for key, value in result.summary:
        print(f"{key:<{width}}  {value}")
    print(f"{'output':<{width}}  {out} ({len(result.files)} files,"
          f" {time.perf_counter() - start:.2f} s)")
    if result.verify is not None:
        from fabgen.io.report import format_table

        print()
        print(format_table(result.verify))
        if not result.verify.passed:
            names = ", ".join(r.name for r in result.verify.failed)
            print(f"fabgen: requirement(s) failed: {names}", file=sys.stderr)
            return 1
    return 0
