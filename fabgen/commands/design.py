"""``fabgen design SPEC``: the spec's requirements in, the best buildable wing out.

The spec's ``[requirements]`` are the constraints (with the physics checks: strength and
buckling with the factor of safety, the actuator margin at the target twist); its ``[design]``
table names the objective (least lattice mass by default, or least actuator torque at the
target twist, or most twist per N m) and the free variables: strut widths by spanwise and
chordwise bands (each strut plane its own, by default), the stringer caps' width, and
alternatives for the pitch, the torque tube (from a catalogue) and the stringer form. Every
candidate is built and checked as ``fabgen verify`` checks a wing (the parts, their fit, the
as-built frame); the widths move by SLSQP on the adjoint gradients of the frame's responses
(:mod:`fabgen.design.optimise`). The winner is built again by the whole ``generate`` pipeline.

Writes into DIR (default ``out/<name>/design/``): ``<name>-design.toml`` (the winning spec,
commented: what changed and why), ``package/`` (its whole fabrication package), ``design.json``
and ``design.md`` (every iterate, the active constraints, the runners-up) and ``tradeoff.png``.
Progress goes to stderr with the best feasible value so far; Ctrl-C stops and writes the best
design found so far (without the package).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("design", help="the lightest (or softest in twist) wing that meets"
                                             " the requirements", description=__doc__)
    p.add_argument("spec", help="wing spec (TOML) with [requirements] and an optional [design]")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="output folder (default out/<name>/design/)")
    p.add_argument("--jobs", type=int, default=None,
                   help="local worker processes for the discrete choices (default: cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask distributed scheduler address")
    p.add_argument("--no-package", action="store_true",
                   help="write the winning spec and the report, not its fabrication package")
    p.add_argument("--allow-large", action="store_true",
                   help="lift the size limits (cells, DOF, memory) for big machines")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from fabgen.startup import load_scipy

    load_scipy()  # before anything imports SciPy: without numpy's tools
    from fabgen.design.run import run_design
    from fabgen.spec import load_spec
    from fabgen.stages.output import check_output_target

    spec = load_spec(args.spec)
    out = check_output_target(Path(args.output) if args.output
                              else Path("out") / spec.name / "design")
    args.say(f"designing {spec.name}: {spec.design.objective.value}")
    result = run_design(spec, jobs=args.jobs, scheduler=args.scheduler, progress=args.say,
                        allow_large=args.allow_large)
    passed, note = _write(out, spec, result, package=not (args.no_package or result.interrupted),
                          progress=args.say)
    _say_result(result, out, passed, note)
    if result.interrupted:
        from fabgen import signals

        signals.received.clear()
        raise KeyboardInterrupt
    if result.winner is None:
        return 1
    return 0 if passed is not False else 1


def _say_result(result, out: Path, passed, note: str) -> None:
    from fabgen.design.report import active_constraints

    win = result.winner
    if win is None:
        close = result.closest()
        print("fabgen: no design meets every requirement", file=sys.stderr)
        if close is not None:
            c, it = close
            print(f"fabgen: closest: {c.label}, widths {list(it.widths_mm)} mm; binding:"
                  f" {', '.join(it.failed)}", file=sys.stderr)
        print(f"output  {out}", file=sys.stderr)
        return
    c, it = win
    base = result.baseline
    print(f"design      {c.label}: objective {it.objective:.4g}"
          + (f" (as specified {base.objective:.4g}, {(it.objective / base.objective - 1):+.1%})"
             if base.objective else ""))
    print(f"lattice     {it.lattice_g:.1f} g, E_f {it.flexural_modulus_pa / 1e6:.1f} MPa,"
          f" torsion {it.spring_constant_nm_per_rad:.3g} N m/rad, actuator torque"
          f" {it.actuator_torque_nm:.3g} N m")
    act = ", ".join(n for n, _ in active_constraints(it)) or "none"
    print(f"active      {act}")
    if passed is not None:
        print(f"package     {'generate passed' if passed else 'generate FAILED: ' + note}")
    print(f"output  {out}")


def _write(out: Path, spec, result, *, package: bool, progress) -> tuple[bool | None, str]:
    """The report, the winning spec and (``package``) its fabrication package, staged."""
    from fabgen.design.report import (design_markdown, design_record, plot_tradeoff,
                                      variable_reasons, winning_spec_text)
    from fabgen.spec import parse_spec, spec_hash
    from fabgen.stages.output import staged_output, write_manifest

    passed, note = None, ""
    with staged_output(out) as stage:
        win = result.winner
        if win is not None:
            choice, it = win
            from dataclasses import replace

            data = _relocated(it.spec_data, spec, out)
            data["name"] = f"{spec.name}-design"
            text = winning_spec_text(_with_winner(result, choice, replace(it, spec_data=data)),
                                     spec, variable_reasons(choice, it))
            spec_file = f"{spec.name}-design.toml"
            stage.write_text(spec_file, text)
            if package:
                from fabgen.pipeline import generate

                progress("building the winning design's package")
                won = parse_spec(_tomllib_loads(text), base_dir=str(stage.root))
                gen = generate(won, stage.path("package"), progress=progress)
                passed, note = package_passed(gen, it)
        stage.write_json("design.json", design_record(result, spec))
        stage.write_text("design.md", design_markdown(result, spec, package_passed=passed,
                                                      package_note=note))
        plot_tradeoff(stage.path("tradeoff.png"), result)
        write_manifest(stage, spec_hash=spec_hash(spec))
    return passed, note


def _tomllib_loads(text: str) -> dict:
    import tomllib

    return tomllib.loads(text)


def _with_winner(run, choice, it):
    """``run`` with the winning iterate replaced by ``it`` (its spec data as written)."""
    from dataclasses import replace

    choices = tuple(replace(c, iterates=tuple(it if x is choice.best else x for x in c.iterates))
                    if c is choice else c for c in run.choices)
    return replace(run, choices=choices)


def _relocated(data: dict, spec, out: Path) -> dict:
    """``data`` with a relative ``airfoil.dat_file`` made relative to ``out``, where the
    winning spec is written."""
    import copy

    data = copy.deepcopy(data)
    dat = data.get("airfoil", {}).get("dat_file")
    if dat:
        full = (Path(spec.base_dir) / dat).resolve()
        data["airfoil"]["dat_file"] = os.path.relpath(full, out.resolve())
    return data


def package_passed(gen, it) -> tuple[bool, str]:
    """Whether the package passes as ``fabgen generate`` judges it (exit 0), and whether it
    reproduces the design's figures; (passed, what failed)."""
    problems = []
    v = gen.checked.verify
    if v is not None and not v.passed:
        problems.append("requirements: " + ", ".join(q.name for q in v.failed))
    fit = gen.checked.fit
    if fit is not None and not fit.ok:
        problems.append(f"fit check: {fit.summary()}")
    if gen.bom is not None and gen.bom.problems:
        problems.append(f"assembly order: {len(gen.bom.problems)} problem(s)")
    if gen.review is not None and gen.review.errors:
        problems.append(f"review: {len(gen.review.errors)} design-rule error(s)")
    if v is not None and it.lattice_g is not None:
        for key, value in (("lattice_g", v.lattice_g),
                           ("flexural_modulus_pa", v.bench.flexural_modulus_pa),
                           ("drive_stiffness_nm_per_rad", v.bench.drive_stiffness_nm_per_rad)):
            want = getattr(it, key)
            if abs(value - want) > 1e-6 * abs(want):
                problems.append(f"{key} {value:.6g} where the design found {want:.6g}")
    return not problems, "; ".join(problems)
