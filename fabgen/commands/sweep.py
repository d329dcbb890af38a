"""``fabgen sweep SPEC --param PATH [--param PATH ...] --values V [V ...]``: verify over a parameter.

Each value is set on every ``--param`` (dotted spec paths, e.g. ``structure.strut_width_mm``;
give ``structure.sheet_thickness_mm`` too to vary a square tendon as in the paper's Fig. 21), the
wing is rebuilt and verified (no modes beyond the first unless ``--modes``), and one CSV row is
written per value. Writes ``sweep.csv`` and ``sweep.png`` (absolute and specific — per strut mass —
bending and torsional stiffness) into DIR (default ``out/<name>/sweep/``).

Runs in parallel on local cores (``--jobs``, default all) with concurrent.futures processes, or
on a Dask distributed cluster with ``--scheduler ADDRESS`` (needs ``pip install
"dask[distributed]"``).
"""

from __future__ import annotations

import argparse
import csv
import io
import os
import sys
from pathlib import Path

COLUMNS = ("value", "struts_g", "flexural_modulus_pa", "spring_constant_nm_per_rad",
           "drive_stiffness_nm_per_rad", "specific_flexural_modulus_pa_per_kg",
           "specific_spring_constant_nm_per_rad_per_kg", "first_frequency_hz", "first_mode",
           "passed")


def register(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="verify over a range of one spec parameter",
                              description=__doc__)
    p.add_argument("spec", help="wing spec (TOML)")
    p.add_argument("--param", action="append", required=True, metavar="PATH",
                   help="dotted spec field, e.g. structure.strut_width_mm (repeatable)")
    p.add_argument("--values", nargs="+", type=float, required=True, metavar="V")
    p.add_argument("-o", "--output", metavar="DIR", help="output folder (default out/<name>/sweep/)")
    p.add_argument("--jobs", type=int, default=None, help="local worker processes (default: cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask distributed scheduler address")
    p.add_argument("--modes", type=int, default=1, help="modes per point (default 1)")
    p.set_defaults(func=run)


def set_param(data: dict, path: str, value: float) -> None:
    """Set a dotted path in a spec dict; SpecError names an unknown table (unknown fields are
    rejected by the spec's own validation, which names them)."""
    from fabgen.errors import SpecError

    keys = path.split(".")
    node = data
    for k in keys[:-1]:
        if not isinstance(node.get(k), dict):
            raise SpecError(f"--param {path}: no spec table {k!r}")
        node = node[k]
    if keys[-1] not in node:  # an optional field left at its default; parse_spec rejects typos
        node[keys[-1]] = value
        return
    node[keys[-1]] = int(value) if isinstance(node[keys[-1]], int) and float(value).is_integer() \
        else value


def sweep_point(spec_data: dict, base_dir: str, params: tuple[str, ...], value: float,
                modes: int = 1) -> dict:
    """Verify one parameter value; returns a CSV row (SI). Picklable, for any executor."""
    import copy

    from fabgen.analysis import verify_wing
    from fabgen.spec import parse_spec
    from fabgen.wing import build_wing

    data = copy.deepcopy(spec_data)
    for p in params:
        set_param(data, p, value)
    spec = parse_spec(data, base_dir=base_dir)
    r = verify_wing(build_wing(spec), modes=modes)
    kg = r.struts_g * 1e-3
    b = r.bench
    return {"value": value, "struts_g": r.struts_g, "flexural_modulus_pa": b.flexural_modulus_pa,
            "spring_constant_nm_per_rad": b.spring_constant_nm_per_rad,
            "drive_stiffness_nm_per_rad": b.drive_stiffness_nm_per_rad,
            "specific_flexural_modulus_pa_per_kg": b.flexural_modulus_pa / kg,
            "specific_spring_constant_nm_per_rad_per_kg": b.spring_constant_nm_per_rad / kg,
            "first_frequency_hz": r.modes[0].frequency_hz, "first_mode": r.modes[0].label,
            "passed": r.passed}


def run_sweep(spec, params: list[str], values: list[float], *, jobs: int | None = None,
              scheduler: str | None = None, modes: int = 1) -> list[dict]:
    """All points, in the order of ``values``, locally (processes) or on a Dask cluster."""
    from fabgen.errors import SpecError
    from fabgen.spec import spec_to_dict

    data = _drop_none(spec_to_dict(spec))  # TOML has no null: None means "field not given"
    probe = __import__("copy").deepcopy(data)
    for p in params:  # fail fast on a bad path or value, before any worker starts
        set_param(probe, p, values[0])
    __import__("fabgen.spec", fromlist=["parse_spec"]).parse_spec(probe, base_dir=spec.base_dir)
    args = (data, str(spec.base_dir), tuple(params))
    if scheduler:
        try:
            from dask.distributed import Client
        except ImportError:
            raise SpecError("--scheduler needs Dask: pip install \"dask[distributed]\"") from None
        with Client(scheduler) as client:
            futures = [client.submit(sweep_point, *args, v, modes, pure=False) for v in values]
            return client.gather(futures)
    jobs = jobs or os.cpu_count() or 1
    if jobs == 1 or len(values) == 1:
        return [sweep_point(*args, v, modes) for v in values]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=min(jobs, len(values))) as pool:
        return list(pool.map(sweep_point, *zip(*[(*args, v, modes) for v in values])))


def _drop_none(data):
    if isinstance(data, dict):
        return {k: _drop_none(v) for k, v in data.items() if v is not None}
    if isinstance(data, list):
        return [_drop_none(v) for v in data]
    return data


def rows_csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def plot_sweep(path, rows: list[dict], param: str, marker: float | None = None) -> None:
    """Fig. 21: absolute (left) and specific (right) bending and torsional stiffness."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [r["value"] for r in rows]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), dpi=100)
    for ax, (ef, tau, unit_e, unit_t, title) in zip(axes, (
            ("flexural_modulus_pa", "spring_constant_nm_per_rad", "E_f [MPa]", "tau [N m/rad]",
             "absolute"),
            ("specific_flexural_modulus_pa_per_kg", "specific_spring_constant_nm_per_rad_per_kg",
             "E_f / mass [MPa/kg]", "tau / mass [N m/rad/kg]", "specific (per strut mass)"))):
        ax.plot(x, [r[ef] / 1e6 for r in rows], "o-", color="#1f77b4", label="bending")
        ax.set_ylabel(unit_e, color="#1f77b4")
        ax2 = ax.twinx()
        ax2.plot(x, [r[tau] for r in rows], "s--", color="#d62728", label="torsion")
        ax2.set_ylabel(unit_t, color="#d62728")
        if marker is not None:
            ax.axvline(marker, color="k", ls=":", lw=1)
        ax.set_xlabel(param)
        ax.set_title(title)
        ax.set_ylim(bottom=0)
        ax2.set_ylim(bottom=0)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    from fabgen.io.output import staged_output
    from fabgen.spec import load_spec

    spec = load_spec(args.spec)
    print(f"fabgen: sweeping {', '.join(args.param)} over {len(args.values)} values",
          file=sys.stderr)
    rows = run_sweep(spec, args.param, list(args.values), jobs=args.jobs,
                     scheduler=args.scheduler, modes=args.modes)
    out = Path(args.output) if args.output else Path("out") / spec.name / "sweep"
    current = spec_to_value(spec, args.param[0])
    with staged_output(out) as stage:
        text = rows_csv(rows)
        stage.write_text("sweep.csv", text)
        plot_sweep(stage.path("sweep.png"), rows, args.param[0], current)
    sys.stdout.write(text)
    print(f"output  {out}", file=sys.stderr)
    return 0


def spec_to_value(spec, path: str) -> float | None:
    node = spec
    for k in path.split("."):
        node = getattr(node, k, None)
    return node if isinstance(node, (int, float)) else None
