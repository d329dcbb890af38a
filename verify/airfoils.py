"""Run fabgen over the airfoil corpus (tests/data/airfoils) and write verify/airfoils.md.

    python verify/airfoils.py [--jobs 2] [--verify] [--only NAME ...]

Every case must end built clean or refused up front naming a field (issue 24); the table says
which, by which rule, with the cut mass, E_f (with --verify) and the time.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from fabgen.corpus import corpus_cases, issue_cases, run_case, write_report

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "data" / "airfoils"


def _run(args):
    case, verify = args
    return run_case(case, verify=verify)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--verify", action="store_true", help="also run the frame checks (E_f)")
    ap.add_argument("--only", nargs="*", default=None, help="section stems to run")
    ap.add_argument("--out", default=str(ROOT / "verify" / "airfoils.md"))
    a = ap.parse_args(argv)
    cases = issue_cases(CORPUS) + corpus_cases(CORPUS)
    if a.only:
        cases = [c for c in cases if c.dat.stem in a.only]
    with ProcessPoolExecutor(a.jobs) as pool:
        outcomes = []
        for o in pool.map(_run, [(c, a.verify) for c in cases]):
            outcomes.append(o)
            print(f"{o.status:8s} {o.seconds:5.1f}s {o.case.label}  {o.reason}", flush=True)
    counts = Counter(o.status for o in outcomes)
    print(dict(counts))
    if a.only is None:
        write_report(outcomes, Path(a.out))
    return 0 if counts.get("defect", 0) == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
