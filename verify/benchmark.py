"""Where ``fabgen generate`` spends its time, per template, plus the frame-solver rows (not a
timed test; issue 16's targets are checked by reading its table).

    python verify/benchmark.py                          # every template, writes verify/benchmark.md
    python verify/benchmark.py --templates dmw-2017     # a subset
    python verify/benchmark.py --no-solver              # skip the solver rows

Stage rows come from one in-process ``generate`` (with pictures) per template: each stage
function is wrapped with a timer (lattice = ``wing_from_spec``, parts = ``parts_catalog``,
3-D and fit = ``place_wing`` + ``fit_check``, verify = ``verify_wing``, DXF = the part and sheet
writers, nesting = the nester's child process, skin = ``write_skin``, BOM = ``write_bom``,
review = the cut-file review, pictures = every PNG drawn outside those stages (lattice, parts,
sheets, verify shapes), output = the rest: JSON, .3dd, glb/stl, manifest). A stage that a
template does not run shows 0. The stages run one after the other in this process, so their sum
is the work; the CLI draws the verify report and the lattice picture in a forked child beside
the other stages, and adds the interpreter's start and imports. The whole-process rows run the
CLI in a fresh interpreter (best of ``--repeat``): ``generate``, ``generate --no-pictures``,
``verify``, ``verify --no-pictures``. Solver rows: the whole ``fabgen solve`` process on the
cuboct n = 8 cantilever (best of 3) and 10 modes of the n = 16 cantilever (``solve_modal``, in process).

Times are wall seconds; the machine's load average is printed with the table, because a shared
2-core machine can easily double them.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEMPLATES = ("dmw-2017", "dat-naca4415", "naca2412-p30", "madcat-2019-scale")
STAGES = ("lattice", "parts", "3-D and fit", "verify", "DXF", "nesting", "skin", "BOM", "review",
          "pictures", "output")


@contextlib.contextmanager
def _timed(totals: dict, targets: list[tuple[object, str, str]]):
    """Wrap ``getattr(owner, name)`` with a timer adding to ``totals[label]`` (outermost call only)."""
    saved = []
    depth = defaultdict(int)
    for owner, name, label in targets:
        fn = getattr(owner, name, None)
        if fn is None:
            continue

        def wrapper(*args, _fn=fn, _label=label, **kwargs):
            depth[_label] += 1
            t0 = time.perf_counter()
            try:
                return _fn(*args, **kwargs)
            finally:
                depth[_label] -= 1
                if depth[_label] == 0:
                    totals[_label] += time.perf_counter() - t0

        saved.append((owner, name, fn))
        setattr(owner, name, wrapper)
    try:
        yield
    finally:
        for owner, name, fn in reversed(saved):
            setattr(owner, name, fn)


def stage_times(template: str) -> dict[str, float]:
    """Seconds per stage of one in-process ``generate`` with pictures, every stage in this
    process one after the other (the sum of the work, not the CLI's wall time)."""
    import importlib

    import fabgen.analysis as analysis
    import fabgen.io.dxf as dxf
    import fabgen.parts.catalog as catalog
    import fabgen.pipeline as pipeline
    import fabgen.stages.pictures as pictures
    import fabgen.stages.verify_report as verify_report
    import fabgen.stages.waterjet as waterjet
    from fabgen.spec import load_spec

    spec = load_spec(ROOT / "templates" / f"{template}.toml")
    totals: dict[str, float] = defaultdict(float)
    targets = [
        (pipeline, "wing_from_spec", "lattice"), (catalog, "parts_catalog", "parts"),
        (analysis, "verify_wing", "verify"),
        (dxf, "write_part_dxf", "DXF"), (dxf, "write_sheet_dxf", "DXF"),
        (waterjet, "call_isolated", "nesting"),
        (pictures, "lattice_preview", "pictures"), (pictures, "part_preview", "pictures"),
        (pictures, "sheet_preview", "pictures"), (verify_report, "draw_shape", "pictures"),
    ]
    for module, name, label in (("fabgen.model3d", "place_wing", "3-D and fit"),
                                ("fabgen.model3d", "fit_check", "3-D and fit"),
                                ("fabgen.stages.skin", "write_skin", "skin"),
                                ("fabgen.stages.bom", "write_bom", "BOM"),
                                ("fabgen.stages.review_page", "review_stage", "review")):
        try:  # stages other sessions add; absent ones are skipped
            targets.append((importlib.import_module(module), name, label))
        except ImportError:
            pass
    import fabgen.isolated as isolated

    class _Here:
        """start_isolated run in this process, so every stage's time is counted (the CLI runs
        the verify report and the lattice picture in a child beside the other stages)."""

        def __init__(self, fn, *args, **kwargs):
            self._value = fn(*args, **kwargs)

        def result(self):
            return self._value

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return None

    saved = isolated.start_isolated
    isolated.start_isolated = _Here
    try:
        with tempfile.TemporaryDirectory() as tmp, _timed(totals, targets):
            t0 = time.perf_counter()
            pipeline.generate(spec, Path(tmp) / "out", pictures=True)
            total = time.perf_counter() - t0
    finally:
        isolated.start_isolated = saved
    out = {s: totals.get(s, 0.0) for s in STAGES if s != "output"}
    out["output"] = max(0.0, total - sum(out.values()))
    out["total"] = total
    return out


def cli_seconds(args: list[str], repeat: int) -> float:
    """Best wall time of ``python -m fabgen ARGS`` in a fresh interpreter [s]; nan when it fails."""
    best = float("inf")
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [sys.executable, "-m", "fabgen", *[a.replace("{out}", str(Path(tmp) / "o")) for a in args]]
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
            dt = time.perf_counter() - t0
        if proc.returncode not in (0, 1):  # 1: a requirement failed, the work was done
            print(proc.stderr[-2000:], file=sys.stderr)
            return float("nan")
        best = min(best, dt)
    return best


def solver_rows(repeat: int) -> list[tuple[str, float, str]]:
    sys.path.insert(0, str(ROOT / "verify"))
    import numpy as np
    import solver_benchmark as sb

    from fabgen.io.frame3dd import write_3dd
    from fabgen.solver import solve_modal

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        model, case = sb.cantilever(8)
        path = Path(tmp) / "cuboct_8.3dd"
        write_3dd(path, model, [case], title="cuboct 8^3 cantilever (SI)")
        rows.append(("`fabgen solve` whole process, cuboct n = 8 (10 k DOF, static)",
                     cli_seconds(["solve", str(path)], max(3, repeat)), "< 0.5 s"))
    model, _ = sb.cantilever(16)
    t0 = time.perf_counter()
    m = solve_modal(model, 10)
    dt = time.perf_counter() - t0
    f = np.round(m.frequencies_hz, 3).tolist()
    rows.append((f"10 modes, cuboct n = 16 (77 k DOF, {m.backend}; f1 = {f[0]} Hz, f10 = {f[-1]} Hz)",
                 dt, "< 5 s"))
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--templates", nargs="*", default=list(TEMPLATES))
    ap.add_argument("--repeat", type=int, default=1, help="runs of each whole-process row (best)")
    ap.add_argument("--no-solver", action="store_true")
    ap.add_argument("--no-cli", action="store_true", help="skip the whole-process rows")
    ap.add_argument("--out", default=str(Path(__file__).with_name("benchmark.md")))
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    lines = ["| template | " + " | ".join(STAGES) + " | in-process total |", "|---|" + "---|" * (len(STAGES) + 1)]
    whole = ["| template | `generate` | `generate --no-pictures` | `verify` | `verify --no-pictures` |",
             "|---|---|---|---|---|"]
    for t in args.templates:
        st = stage_times(t)
        lines.append(f"| {t} | " + " | ".join(f"{st[s]:.2f}" for s in STAGES) + f" | {st['total']:.2f} |")
        print(lines[-1], file=sys.stderr, flush=True)
        if not args.no_cli:
            spec = str(ROOT / "templates" / f"{t}.toml")
            g = cli_seconds(["generate", spec, "-o", "{out}"], args.repeat)
            gn = cli_seconds(["generate", spec, "-o", "{out}", "--no-pictures"], args.repeat)
            vp = cli_seconds(["verify", spec, "-o", "{out}"], args.repeat)
            v = cli_seconds(["verify", spec, "-o", "{out}", "--no-pictures"], args.repeat)
            whole.append(f"| {t} | {g:.2f} | {gn:.2f} | {vp:.2f} | {v:.2f} |")
            print(whole[-1], file=sys.stderr, flush=True)
    solver = [] if args.no_solver else solver_rows(args.repeat)
    load1 = os.getloadavg()[0]
    text = [
        "# fabgen benchmark", "",
        "Generated by `python verify/benchmark.py`. Wall seconds on this machine "
        f"({os.cpu_count()} cores; load average {load0:.1f} at the start, {load1:.1f} at the end).", "",
        "Stages of one in-process `generate` with pictures, one after the other (the work; the CLI"
        " runs the verify report and the lattice picture beside the rest):", "", *lines, "",
    ]
    if len(whole) > 2:
        text += [f"Whole processes (fresh interpreter, best of {args.repeat}):", "", *whole, ""]
    if solver:
        text += ["Frame solver:", "", "| job | s | target |", "|---|---|---|",
                 *[f"| {name} | {s:.2f} | {target} |" for name, s, target in solver], ""]
    Path(args.out).write_text("\n".join(text), encoding="utf-8")
    print("\n".join(text))
    return 0


if __name__ == "__main__":
    sys.exit(main())
