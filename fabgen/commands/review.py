"""``fabgen review DIR_OR_DXF... [--rules SPEC]``: design rules on cut files read back from disk.

Reads every DXF given, or every DXF of an output folder (and checks its parts.json and bom.json
against the sheets), with the machine rules of the spec the folder was made from (its
spec.json) or of ``--rules SPEC``. Prints one line per finding and a summary. Exit 0 when no
error-level finding, 1 when there is one, 2 for unreadable input (a truncated, junk or binary
file is a one-line error).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("review", help="check cut files (DXF) against the shop's rules",
                              description=__doc__)
    p.add_argument("targets", nargs="+", metavar="DIR_OR_DXF",
                   help="fabgen output folders or DXF files")
    p.add_argument("--rules", metavar="SPEC",
                   help="wing spec (TOML) whose machine and skin rules apply (default: the"
                        " folder's spec.json, else fabgen's defaults)")
    p.add_argument("--json", metavar="FILE", help="also write the findings as JSON ('-' = stdout)")
    p.add_argument("--page", metavar="DIR",
                   help="also write the review page (pictures, index.html) into DIR")
    p.add_argument("--all", action="store_true", help="print info-level findings too")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from fabgen.review import ReviewRules, Severity, review_paths
    from fabgen.stages.output import check_output_file, check_output_target, dumps_json

    start = time.perf_counter()
    rules = None
    if args.rules:
        from fabgen.spec import load_spec, spec_to_dict

        rules = ReviewRules.from_spec_dict(spec_to_dict(load_spec(args.rules)), source=args.rules)
    page = check_output_target(Path(args.page)) if args.page else None
    if page is not None:
        from fabgen.errors import OutputError

        where = page.resolve()
        for t in args.targets:
            t = Path(t).resolve()
            if t == where or where in t.parents:
                raise OutputError(f"--page {args.page}: holds what is being reviewed ({t}); the"
                                  " page would replace it: give another folder")
    if args.json and args.json != "-":
        check_output_file(Path(args.json), inputs=tuple(_input_files(args.targets)))
    review = review_paths(args.targets, rules)
    elapsed = time.perf_counter() - start
    if args.json == "-":
        sys.stdout.write(dumps_json(review.to_json()))
    else:
        for f in review.findings:
            if args.all or f.severity is not Severity.INFO:
                print(f.line())
        print(summary(review, elapsed))
    if args.json and args.json != "-":
        from fabgen.stages.output import write_output_file

        write_output_file(Path(args.json), dumps_json(review.to_json()),
                          inputs=tuple(_input_files(args.targets)))
    if page is not None:
        from fabgen.stages.output import staged_output, write_manifest
        from fabgen.stages.review_page import write_review_page

        folder = next((Path(t) for t in args.targets if Path(t).is_dir()), None)
        with staged_output(page) as stage:
            write_review_page(stage, review, folder=".", root=folder, source=folder,
                              source_href=_href(folder, page))
            write_manifest(stage, spec_hash="")
    return 1 if review.errors else 0


def _href(folder: Path | None, page: Path) -> str:
    """The reviewed output folder as a relative URL from the page folder (its links to
    assembly.html, verify.md, ...)."""
    import os
    from urllib.parse import quote

    if folder is None:
        return "."
    return quote(Path(os.path.relpath(folder.resolve(), page.resolve())).as_posix())


def _input_files(targets) -> list[Path]:
    """The files the review reads: each target file, and every DXF and spec.json in each
    target folder (a ``--json`` file must be none of them)."""
    out = []
    for t in map(Path, targets):
        if t.is_dir():
            out += [p for p in t.rglob("*") if p.suffix.lower() == ".dxf" or p.name == "spec.json"]
        else:
            out.append(t)
    return out


def summary(review, elapsed_s: float) -> str:
    """The closing lines: counts, the measured extremes against the rules, the time."""
    n_parts = sum(len(fr.parts) for fr in review.files)
    lines = [f"reviewed {len(review.files)} file(s), {n_parts} part(s) in {elapsed_s:.2f} s:"
             f" {len(review.errors)} error(s), {len(review.warnings)} warning(s)"
             f" (rules from {review.rules.source})"]
    from fabgen.review import Process

    for process in Process:
        r = review.rules.for_process(process)
        for attr, label, allowed in (
                ("narrowest_web_mm", "narrowest web", f">= {r.min_web_mm:g}"),
                ("inside_radius_mm", "inside radius", f">= {r.min_inside_radius_mm:g}"),
                ("smallest_hole_mm", "smallest hole", f">= {r.min_hole_mm:g}"),
                ("slot_width_mm", "narrowest slot", f">= {r.slot_width_mm or 0:g}")):
            e = review.extreme(attr, process)
            if e is not None:
                lines.append(f"  {process.value:<8} {label:<15} {e[0]:.3f} mm  (rule {allowed} mm;"
                             f" {e[2]} in {e[1]})")
    return "\n".join(lines)
