"""The wing the parts make against the ideal lattice, one to three layers thick.

For each wing: E_f (three-point bend) and the torsional spring constant of the frame model, once
with the lattice's nodes rigid (the ideal lattice, ``verify_wing(as_built=None)``) and once as the
parts make it (``as_built``: every course joined at its nodes by its joint records' load paths,
the one-sided contacts solved per case). The difference is then split by joint kind: the as-built
frame is solved again with the connections of one kind made rigid (every other kind as built),
which says how much of the loss that kind's load path accounts for.

Wings: ``templates/madcat-2019-scale.toml`` (3 layers; ``--cells`` cuts its half span to keep the
run short) and the dmw-2017 wing made thicker for 2 and 3 layers (``tests/test_layers.py``'s).

Run: python verify/layers.py [--cells 8] [--out verify/layers.md]
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def _madcat_text(cells: int) -> str:
    text = (ROOT / "templates" / "madcat-2019-scale.toml").read_text()
    return re.sub(r"(?m)^half_span_mm\s*=.*$", f"half_span_cells = {cells}", text)


def _frames(wing, catalog):
    from fabgen.as_built import as_built
    from fabgen.model3d import fit_check

    fit = fit_check(wing, catalog)
    return fit, as_built(wing, catalog, fit)


def _stiffness(wing, built):
    from fabgen.analysis.frame import wing_frame
    from fabgen.analysis.cases import bench_cases

    frame = wing_frame(wing, caps=True, as_built=built)
    _, bench = bench_cases(frame)
    return bench.flexural_modulus_pa, bench.spring_constant_nm_per_rad


def _BY_NAME():
    from fabgen import load_paths as lp

    return {p.name: p for p in lp.LOAD_PATHS}


def _rigid(built, path_name: str):
    """``built`` with the connections of one load path made rigid."""
    from fabgen import load_paths as lp

    c = built.connections
    mine = c.path == lp.path_index(_BY_NAME()[path_name])
    law = c.law.copy()
    law[mine] = lp.Law.RIGID
    sep = c.separates.copy()
    sep[mine] = 0
    spring = c.spring_n_per_m.copy()
    spring[mine] = 0.0
    for a in (law, sep, spring):
        a.setflags(write=False)
    return replace(built, connections=replace(c, law=law, separates=sep, spring_n_per_m=spring))


def study(name: str, spec_text: str, folder: Path) -> list[str]:
    from fabgen import load_paths as lp
    from fabgen.parts.catalog import build_catalog
    from fabgen.pipeline import wing_from_spec
    from fabgen.spec import load_spec

    path = folder / f"{name}.toml"
    path.write_text(spec_text)
    wing = wing_from_spec(load_spec(path))
    t0 = time.perf_counter()
    catalog = build_catalog(wing)
    fit, built = _frames(wing, catalog)
    e_i, k_i = _stiffness(wing, None)
    e_b, k_b = _stiffness(wing, built)
    g = wing.grid
    lines = [f"### {name}: {g.n_chord} x {g.n_span} x {g.n_layers} cells, {catalog.n_instances}"
             f" parts, {fit.summary().split(', 1 connected')[0]}", "",
             "| frame | E_f [MPa] | torsion [N m/rad] |", "|---|---:|---:|",
             f"| ideal (rigid nodes) | {e_i / 1e6:.4g} | {k_i:.4g} |",
             f"| as built | {e_b / 1e6:.4g} ({e_b / e_i - 1:+.1%}) | {k_b:.4g}"
             f" ({k_b / k_i - 1:+.1%}) |"]
    counts = built.connections.count()
    for path_name, n in sorted(counts.items()):
        if n == 0 or all(r.law == lp.Law.RIGID for r in _BY_NAME()[path_name].dofs):
            continue  # already rigid
        e_r, k_r = _stiffness(wing, _rigid(built, path_name))
        lines.append(f"| as built, {path_name} ({n}) rigid | {e_r / 1e6:.4g}"
                     f" ({e_r / e_i - 1:+.1%}) | {k_r:.4g} ({k_r / k_i - 1:+.1%}) |")
    every = built
    for path_name in counts:
        every = _rigid(every, path_name)
    e_r, k_r = _stiffness(wing, every)
    lines.append(f"| as built, every connection rigid | {e_r / 1e6:.4g} ({e_r / e_i - 1:+.1%})"
                 f" | {k_r:.4g} ({k_r / k_i - 1:+.1%}) |")
    lines += ["", f"({time.perf_counter() - t0:.0f} s)", ""]
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=8, help="madcat's half span in cells")
    ap.add_argument("--out", default=str(ROOT / "verify" / "layers.md"))
    args = ap.parse_args(argv)
    import tempfile

    from test_layers import _spec_text

    out = ["# As built against the ideal lattice, 1-3 layers (`verify/layers.py`)", "",
           "E_f and the torsional spring constant of the frame with rigid nodes and as the parts"
           " make it; then with one joint kind's connections made rigid, the rest as built.", ""]
    with tempfile.TemporaryDirectory() as tmp:
        for name, text in ((f"madcat-2019-scale ({args.cells} cells)", _madcat_text(args.cells)),
                           ("dmw thick, 2 layers", _spec_text(2, cells=8)),
                           ("dmw thick, 3 layers", _spec_text(3, cells=8))):
            out += study(re.sub(r"\W+", "-", name).strip("-"), text, Path(tmp))
            print("\n".join(out[-12:]), flush=True)
    Path(args.out).write_text("\n".join(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
