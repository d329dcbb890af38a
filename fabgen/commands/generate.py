"""``fabgen generate SPEC [-o DIR]``: everything needed to build the wing, in one folder."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from fabgen.pipeline import GenerateResult


#: a design-rule error in the written files makes generate exit 1 (the files are kept)
REVIEW_ERRORS_FAIL = True


def register(subparsers) -> None:
    p = subparsers.add_parser("generate", help="write cut files, BOM, model and checks for a spec",
                              description=__doc__)
    p.add_argument("spec", help="wing spec (TOML), e.g. templates/dmw-2017.toml")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="output folder (default: out/<spec name>/)")
    p.add_argument("--no-verify", action="store_true",
                   help="skip the stiffness / mass / modes checks")
    p.add_argument("--no-pictures", action="store_true", help="skip the preview PNGs")
    p.add_argument("--allow-large", action="store_true",
                   help="lift the size limits (cells, DOF, memory) for big machines")
    p.set_defaults(func=run)


def summary_rows(result: GenerateResult) -> list[tuple[str, str]]:
    """The stdout summary: the lattice, every part type, the sheets and the outline mass."""
    wing = result.checked.wing
    spec, grid, lat = wing.spec, wing.grid, wing.lattice
    rows = [
        ("airfoil", wing.airfoil.name),
        ("chord x half span", f"{spec.wing.chord_mm:g} x {grid.span_mm:g} mm" + (
            f" (half_span_mm = {spec.wing.half_span_mm:g} rounded down to {grid.n_span} cells of"
            f" {grid.pitch_mm:g} mm)" if spec.wing.half_span_mm is not None
            and abs(spec.wing.half_span_mm - grid.span_mm) > 1e-9 else "")),
        ("strut section (width x depth)", f"{spec.structure.strut_width_mm:g} x"
                                          f" {spec.structure.sheet_thickness_mm:g} mm"),
        ("cells (chord x span x layers)", f"{grid.n_chord} x {grid.n_span} x {grid.n_layers}"
                                          f" = {len(lat.cells)}"),
        ("nodes / struts", f"{lat.n_nodes} / {lat.n_struts}"),
    ]
    fab = result.waterjet
    if fab is None:
        rows.append(("parts", result.checked.parts_note))
        return rows
    for p in fab.catalog.types:
        f = p.flat
        minx, miny, maxx, maxy = f.outline.bounds
        rows.append((f"part {f.part_id}", f"x{f.quantity}  {maxx - minx:.1f} x {maxy - miny:.1f} mm,"
                     f" {len(f.outline.interiors)} cut-outs, {len(f.round_holes)} holes"))
    util = ", ".join(f"{s.utilisation:.0%}" for s in fab.sheets)
    rows.append(("sheets", f"{len(fab.sheets)} of {spec.machine.sheet_length_mm:g} x"
                 f" {spec.machine.sheet_width_mm:g} mm (utilisation {util}; no layout can use"
                 f" fewer than {fab.bound.sheets})"))
    rows.append(("mass from outlines", f"{fab.outline_mass_g:.1f} g"))
    if result.checked.fit is not None:
        rows.append(("fit check", result.checked.fit.summary()))
    from fabgen.joints import butt_tie_summary, snap_fit_summary

    rows.append(("snap-fits", snap_fit_summary(fab.catalog.joints, spec)))
    rows.append(("nose and tail", butt_tie_summary(result.checked.wing, fab.catalog.joints)))
    from fabgen.stacks import stacks_summary

    rows.append(("tolerance stacks", stacks_summary(spec) + " (clearance, nominal (worst"
                                                          " least to most))"))
    bom = getattr(result, "bom", None)
    if bom is not None:
        t = bom.totals
        rows.append(("BOM", f"{t['parts']} cut parts, {t['strips']} skin strips; "
                     + ", ".join(f"{h.quantity} {h.item}" for h in bom.hardware)))
        rows.append(("BOM mass", f"lattice {t['lattice_mass_g']:.1f} g + tip cap"
                     f" {t['tip_cap_mass_g']:.1f} g + skin {t['skin_mass_g']:.1f} g + hardware"
                     f" {t['hardware_mass_g']:.1f} g = {t['mass_g']:.1f} g"))
        rows.append(("waterjet cut", f"{t['waterjet_cut_length_mm'] / 1000:.1f} m,"
                     f" {t['waterjet_pierces']} pierces, about"
                     f" {t['waterjet_cut_time_s'] / 3600:.1f} h"))
        rows.append(("assembly", f"{t['steps']} steps, about {t['assembly_time_s'] / 3600:.1f} h"
                     f" (the paper: {t['paper_assembly_time_s'] / 3600:g} h); assembly.md"))
    return rows


def run(args: argparse.Namespace) -> int:
    from fabgen.startup import load_scipy

    load_scipy()  # before anything imports SciPy: without numpy's tools
    from fabgen.pipeline import generate
    from fabgen.spec import load_spec
    from fabgen.stages.output import check_output_target

    spec = load_spec(args.spec)
    out = check_output_target(Path(args.output) if args.output else Path("out") / spec.name)
    start = time.perf_counter()
    result = generate(spec, out, progress=args.say,
                      verify=not args.no_verify, pictures=not args.no_pictures,
                      allow_large=args.allow_large)
    rows = summary_rows(result)
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")
    print(f"{'output':<{width}}  {out} ({len(result.files)} files,"
          f" {time.perf_counter() - start:.2f} s)")
    review_failed = bool(result.review is not None and result.review.errors)
    if review_failed:  # the files are kept: the review page shows where
        for f in result.review.errors[:20]:
            print(f"fabgen: {f.line()}", file=sys.stderr)
        print(f"fabgen: the written cut files break {len(result.review.errors)} design rule(s);"
              f" see {out / 'review' / 'index.html'}", file=sys.stderr)
        review_failed = REVIEW_ERRORS_FAIL
    rc = _checks_rc(result, out, review_failed)
    opened = [(out / "review" / "index.html", "the results, every part and the 3-D view"),
              (out / "assembly.html", "the build, step by step")]
    shown = [f"{path} ({what})" for path, what in opened if path.is_file()]
    if shown and not args.quiet:
        print(f"open next: {'; '.join(shown)}", file=sys.stderr)
    return rc


def _checks_rc(result, out: Path, review_failed: bool) -> int:
    """Print the verify table and every failed check; 1 when one failed, else 0."""
    verify = result.checked.verify
    if verify is not None:
        from fabgen.stages.verify_report import format_table

        print()
        print(format_table(verify))
        if not verify.passed:
            from fabgen.commands.verify import failure_line

            for q in verify.failed:
                print(failure_line(q), file=sys.stderr)
            return 1
    fit = result.checked.fit
    if fit is not None and not fit.ok:
        from fabgen.stages.model3d import report_fit

        report_fit(fit)
        return 1
    if result.bom is not None and result.bom.problems:
        for p in result.bom.problems[:20]:
            print(f"fabgen: assembly order: {p}", file=sys.stderr)
        print(f"fabgen: the assembly order cannot be carried out ({len(result.bom.problems)}"
              f" problem(s)); see {out / 'assembly.json'}", file=sys.stderr)
        return 1
    return 1 if review_failed else 0
