"""``fabgen sweep SPEC --param PATH [--param PATH ...] --values V [V ...]``: verify over a parameter.

Each value is set on every ``--param`` (dotted spec paths, e.g. ``structure.strut_width_mm``;
give ``structure.sheet_thickness_mm`` too to vary a square tendon as in the paper's Fig. 21), the
wing is rebuilt, its parts cut where it has them, and verified exactly as ``fabgen verify`` does
(no modes beyond the first unless ``--modes``; the first mode is the same), and one CSV row is
written per value. Writes ``sweep.csv`` and ``sweep.png`` (absolute and specific — per strut mass —
bending and torsional stiffness) into DIR (default ``out/<name>/sweep/``).

Runs in parallel on local cores (``--jobs``, default all) with concurrent.futures processes, or
on a Dask distributed cluster with ``--scheduler ADDRESS`` (e.g. ``tcp://host:8786``; needs
``pip install "dask[distributed]"``, the ``fabgen[dask]`` extra). Workers need fabgen installed,
not the spec's folder: the airfoil ``.dat`` file's bytes travel with each task. Rows come back in
the order of ``--values`` either way. An address that is malformed, or where no Dask scheduler
answers within 10 s, is an input error (exit 2).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="verify over a range of one spec parameter",
                              description=__doc__)
    p.add_argument("spec", help="wing spec (TOML)")
    p.add_argument("--param", action="append", required=True, metavar="PATH",
                   help="dotted spec field, e.g. structure.strut_width_mm (repeatable)")
    p.add_argument("--values", nargs="+", required=True, metavar="V",
                   help="values, or ranges START:STOP:STEP (STOP included), e.g. 25 30:40:2")
    p.add_argument("-o", "--output", metavar="DIR", help="output folder (default out/<name>/sweep/)")
    p.add_argument("--jobs", type=int, default=None, help="local worker processes (default: cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask distributed scheduler address")
    p.add_argument("--modes", type=int, default=1, help="modes per point (default 1)")
    p.add_argument("--allow-large", action="store_true",
                   help="lift the size limits (cells, DOF, memory) for big machines")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from fabgen.startup import load_scipy

    load_scipy()  # before anything imports SciPy: without numpy's tools
    from fabgen.spec import load_spec
    from fabgen.stages.output import check_output_target
    from fabgen.sweep import run_sweep

    args.values = parse_values(args.values)
    spec = load_spec(args.spec)
    out = check_output_target(Path(args.output) if args.output
                              else Path("out") / spec.name / "sweep")
    args.say(f"sweeping {', '.join(args.param)} over {len(args.values)} values")
    try:
        rows = run_sweep(spec, args.param, list(args.values), jobs=args.jobs,
                         scheduler=args.scheduler, modes=args.modes,
                         allow_large=args.allow_large, progress=args.say)
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM (Terminated): keep the points done
        done = getattr(exc, "sweep_done", None)
        if not done:
            raise
        from fabgen import signals

        signals.received.clear()  # handled here: the points done are written, then it stops
        rows = [done.get(i) or {"value": v, "error": "interrupted before it ran", "passed": False}
                for i, v in enumerate(args.values)]
        _write(out, spec, args, rows)
        print(f"fabgen: {len(done)} of {len(rows)} points done before the interrupt, in {out}",
              file=sys.stderr)
        raise
    columns = sorted({r["cell_columns"] for r in rows if "cell_columns" in r})
    if len(columns) > 1:  # the lattice itself changes, not only the swept field
        print(f"fabgen: warning: the wing has {' / '.join(map(str, columns))} chordwise cell columns"
              " across the sweep (see the cell_columns column)", file=sys.stderr)
    text = _write(out, spec, args, rows)
    sys.stdout.write(text)
    print(f"output  {out}", file=sys.stderr)
    errors = [r for r in rows if r.get("error")]
    failed = [r for r in rows if not r.get("error") and not r["passed"]]
    for r in errors:
        print(f"fabgen: point {r['value']:g} failed: {r['error']}", file=sys.stderr)
    for r in failed:
        print(f"fabgen: point {r['value']:g}: requirement(s) failed: {r['failed_requirements']}",
              file=sys.stderr)
    return 1 if errors or failed else 0  # a point that fails a check fails the sweep


def _write(out: Path, spec, args, rows: list[dict]) -> str:
    """sweep.csv and sweep.png into ``out`` (staged); returns the CSV text."""
    from fabgen.spec import spec_hash
    from fabgen.stages.output import staged_output, write_manifest
    from fabgen.stages.sweep import plot_sweep, rows_csv

    current = spec_to_value(spec, args.param[0])
    with staged_output(out) as stage:
        text = rows_csv(rows, args.param)
        stage.write_text("sweep.csv", text)
        plot_sweep(stage.path("sweep.png"), rows, args.param[0], current)
        write_manifest(stage, spec_hash=spec_hash(spec))
    return text


def parse_values(tokens: list[str]) -> list[float]:
    """``--values`` as numbers: each token a number or a range START:STOP:STEP, STOP included
    where the steps reach it (to 1e-9 of a step); SpecError names a token that is neither."""
    import math

    from fabgen.errors import SpecError

    out: list[float] = []
    for tok in tokens:
        parts = tok.split(":")
        try:
            nums = [float(p) for p in parts]
        except ValueError:
            raise SpecError(f"--values {tok}: not a number or a range START:STOP:STEP") from None
        if not all(math.isfinite(v) for v in nums):
            raise SpecError(f"--values {tok}: values must be finite")
        if len(nums) == 1:
            out.append(nums[0])
            continue
        if len(nums) != 3:
            raise SpecError(f"--values {tok}: a range is START:STOP:STEP")
        start, stop, step = nums
        if step <= 0 or stop < start:
            raise SpecError(f"--values {tok}: a range needs STEP > 0 and STOP >= START")
        n = math.floor((stop - start) / step + 1e-9)
        if n > 10_000:
            raise SpecError(f"--values {tok}: {n + 1} points; at most 10001 in one range")
        out += [round(start + k * step, 12) for k in range(n + 1)]
    return out


def spec_to_value(spec, path: str) -> float | None:
    node = spec
    for k in path.split("."):
        node = getattr(node, k, None)
    return node if isinstance(node, (int, float)) else None
