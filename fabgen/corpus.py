"""Run fabgen over a corpus of real airfoil sections and sizes: does every case end clean?

Each :class:`Case` is one wing (a ``.dat`` section, chord, pitch, half span, with or without the
torque tube) built from a plain spec (:func:`case_spec`). :func:`run_case` generates it into a
scratch folder and says how it ended (:class:`Outcome`): ``built`` (0 clashes, every crossing
seated, every snap-fit engaged, the review of its own cut files 0 errors), ``refused`` (a spec
error before anything is cut, naming a field) or ``defect`` (anything else: clashing parts, cut
files the review rejects, an error that names no field). ``verify/airfoils.py`` runs the whole
corpus and writes ``verify/airfoils.md``; the tests run a fixed sample.
"""

from __future__ import annotations

import re
import tempfile
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

#: the chords, pitches and half spans the corpus is run at [mm], [mm], [cells]
CHORDS_MM = (200.0, 300.0, 400.0, 600.0)
PITCHES_MM = (25.0, 30.0, 36.2, 45.0)
SPAN_CELLS = (3, 8)
#: the torque tube a user would pick for a pitch: the largest stock size below a third of it
TUBE_SIZES_MM = ((8.0, 1.0), (10.0, 1.0), (12.7, 2.0))

#: a refusal names the field first: ``lattice.pitch_mm = 30: ...``
_FIELD = re.compile(r"^(?:spec error: )?([a-z_]+\.[a-z_.]+) = ")


@dataclass(frozen=True, slots=True, kw_only=True)
class Case:
    """One wing of the corpus: section file, chord [mm], pitch [mm], half span [cells], tube."""

    dat: Path
    chord_mm: float
    pitch_mm: float
    span_cells: int
    tube: bool

    @property
    def thickness(self) -> float | None:
        """The section's largest thickness / chord [-], None when the file does not read."""
        from fabgen.errors import FabgenError
        from fabgen.io.airfoil_dat import read_dat

        try:
            return read_dat(self.dat).max_thickness()[1]
        except FabgenError:
            return None

    @property
    def label(self) -> str:
        tube = "tube" if self.tube else "no tube"
        return (f"{self.dat.stem} c={self.chord_mm:g} P={self.pitch_mm:g} n={self.span_cells}"
                f" {tube}")


@dataclass(frozen=True, slots=True, kw_only=True)
class Outcome:
    """How a case ended: status ``built`` / ``refused`` / ``defect``, why (one line), the field a
    refusal names, the cut mass [g], E_f [MPa] (None when not verified), seconds."""

    case: Case
    status: str
    reason: str
    field: str = ""
    mass_g: float | None = None
    flexural_mpa: float | None = None
    seconds: float = 0.0


def tube_for(pitch_mm: float) -> tuple[float, float]:
    """(outer diameter, wall) [mm] of the stock tube a user would put through a spar diamond of
    this pitch: the largest of :data:`TUBE_SIZES_MM` no wider than a third of the pitch."""
    fit = [t for t in TUBE_SIZES_MM if t[0] <= pitch_mm / 3.0 + 1e-9]
    return fit[-1] if fit else TUBE_SIZES_MM[0]


def case_spec(case: Case) -> dict:
    """The spec of a case: fabgen's defaults (the paper's struts and sheet) with the section,
    the sizes and the tube; requirements left out (the corpus checks the parts)."""
    od, wall = tube_for(case.pitch_mm)
    return {
        "name": re.sub(r"[^A-Za-z0-9_-]", "-", f"{case.dat.stem}-c{case.chord_mm:g}"
                                                  f"-p{case.pitch_mm:g}"),
        "airfoil": {"dat_file": str(case.dat)},
        "wing": {"chord_mm": case.chord_mm, "half_span_cells": case.span_cells},
        "lattice": {"pitch_mm": case.pitch_mm},
        "torque_tube": {"enabled": case.tube, "outer_diameter_mm": od, "wall_thickness_mm": wall},
    }


def corpus_cases(corpus: Path) -> list[Case]:
    """Every section of ``corpus`` (its ``*.dat``, sorted) at six sizes each, chosen so that over
    the corpus every chord x pitch x tube combination comes up: section i takes combinations
    i*7 + 5j (mod 32), j = 0..5, and alternates the half span."""
    files = sorted(Path(corpus).glob("*.dat"))
    combos = [(c, p, t) for c in CHORDS_MM for p in PITCHES_MM for t in (True, False)]
    out = []
    for i, dat in enumerate(files):
        for j in range(6):
            c, p, t = combos[(i * 7 + j * 5) % len(combos)]
            out.append(Case(dat=dat, chord_mm=c, pitch_mm=p, span_cells=SPAN_CELLS[(i + j) % 2],
                            tube=t))
    return out


def issue_cases(corpus: Path) -> list[Case]:
    """The cases issue 24 reported: NACA 2412 at 250 mm chord, P = 30 mm, 10 cells; Clark Y at
    the paper's sizes (304.8 mm, P = 36.2 mm); S1223 at 250 mm chord (no name line)."""
    corpus = Path(corpus)
    return [Case(dat=corpus / "naca2412.dat", chord_mm=250.0, pitch_mm=30.0, span_cells=10,
                 tube=False),
            Case(dat=corpus / "clarky.dat", chord_mm=304.8, pitch_mm=36.2, span_cells=8,
                 tube=True),
            Case(dat=corpus / "clarky.dat", chord_mm=304.8, pitch_mm=36.2, span_cells=8,
                 tube=False),
            Case(dat=corpus / "s1223.dat", chord_mm=250.0, pitch_mm=30.0, span_cells=8,
                 tube=False)]


def run_case(case: Case, *, verify: bool = False) -> Outcome:
    """Generate ``case`` into a scratch folder and classify how it ended."""
    from fabgen.errors import FabgenError, InputFileError, SpecError
    from fabgen.pipeline import generate
    from fabgen.spec import parse_spec

    t0 = time.perf_counter()

    def done(status: str, reason: str, **kw) -> Outcome:
        return Outcome(case=case, status=status, reason=(reason.splitlines() or [""])[0][:240],
                       seconds=time.perf_counter() - t0, **kw)

    import warnings

    from fabgen.errors import FabgenWarning

    try:
        spec = parse_spec(case_spec(case), base_dir=case.dat.parent)
        with tempfile.TemporaryDirectory(prefix="fabgen-corpus-") as tmp, \
                warnings.catch_warnings(record=True) as said:
            warnings.simplefilter("always", FabgenWarning)
            result = generate(spec, Path(tmp) / "out", verify=verify, pictures=False)
        resampled = any(issubclass(w.category, FabgenWarning) for w in said)
    except (SpecError, InputFileError) as exc:
        m = _FIELD.match(str(exc))
        if m is None:
            return done("defect", f"refused without naming a field: {exc}")
        return done("refused", str(exc), field=m.group(1))
    except FabgenError as exc:
        return done("defect", f"{type(exc).__name__}: {exc}")
    except Exception as exc:  # a crash is a defect too: where it happened
        import traceback

        frame = traceback.extract_tb(exc.__traceback__)[-1]
        return done("defect", f"crash {type(exc).__name__}: {exc} ({Path(frame.filename).name}"
                              f":{frame.lineno} {frame.name})")
    fit, review = result.checked.fit, result.review
    problems = []
    if fit is not None and not fit.ok:
        problems.append(f"fit: {fit.summary()}")
    if fit is not None and fit.snap_fits_engaged < fit.snap_fits:
        problems.append(f"{fit.snap_fits - fit.snap_fits_engaged} snap-fits not engaged")
    if review is not None and review.errors:
        rules = Counter(f.rule for f in review.errors)
        problems.append("review: " + ", ".join(f"{n} {r}" for r, n in sorted(rules.items())))
    if result.bom is not None and result.bom.problems:
        problems.append(f"assembly: {len(result.bom.problems)} problem(s), the first:"
                        f" {result.bom.problems[0]}")
    catalog, st = result.checked.catalog, spec.structure
    mass = None if catalog is None else sum(catalog.mass_by_family_g(
        st.sheet_thickness_mm, spec.material.density_kg_m3).values())
    ver = result.checked.verify
    ef = None if ver is None else ver.bench.flexural_modulus_pa / 1e6
    if catalog is None:
        problems.append(f"no parts: {result.checked.parts_note}")
    if problems:
        return done("defect", "; ".join(problems), mass_g=mass, flexural_mpa=ef)
    return done("built", "resampled (a coarse file)" if resampled else "", mass_g=mass,
                flexural_mpa=ef)


def summary(outcomes: list[Outcome]) -> dict[str, int]:
    """{status: count}."""
    return dict(Counter(o.status for o in outcomes))


def write_report(outcomes: list[Outcome], path: Path) -> None:
    """``verify/airfoils.md``: the counts, the refusals by field, and one row per case."""
    Path(path).write_text(report(outcomes), encoding="utf-8")


def report(outcomes: list[Outcome]) -> str:
    """The corpus table as Markdown (see :func:`write_report`)."""
    counts = summary(outcomes)
    sensible = [o for o in outcomes if (o.case.thickness or 0) >= 0.10
                and (o.case.thickness or 1) <= 0.18]
    n_ref = sum(o.status == "refused" for o in sensible)
    fields = Counter(o.field for o in outcomes if o.status == "refused")
    lines = [
        "# fabgen over real airfoils (issue 24)",
        "",
        "Written by `python verify/airfoils.py --verify` (or `python -m pytest -m slow"
        " tests/test_airfoil_corpus.py`): every section of `tests/data/airfoils/` (53 UIUC"
        " files, see its SOURCE.md) at six of the 32 chord x pitch x tube combinations"
        f" ({', '.join(f'{c:g}' for c in CHORDS_MM)} mm chord; {', '.join(f'{p:g}' for p in PITCHES_MM)}"
        f" mm pitch; {' or '.join(str(n) for n in SPAN_CELLS)} cells of half span; the tube"
        " the largest stock size no wider than a third of the pitch), plus the cases the issue"
        " reported. `built`: 0 clashes, every crossing seated, every snap-fit engaged, the review"
        " of its own cut files 0 errors, and its assembly order replays on the 3-D parts"
        " (`fabgen.buildability`). `refused`: a spec error before anything is written,"
        " naming the field. `defect`: anything else. Mass: the cut lattice parts; E_f: the"
        " as-built flexural modulus (when run with --verify); s: wall time of the case on the"
        " machine that wrote the table.",
        "",
        f"**{len(outcomes)} cases: {counts.get('built', 0)} built, {counts.get('refused', 0)}"
        f" refused, {counts.get('defect', 0)} defects.** Sensible cases (10-18 % thick):"
        f" {len(sensible)}, {n_ref} refused ({100.0 * n_ref / max(len(sensible), 1):.1f} %).",
        "",
        "Refusals by field: " + (", ".join(f"`{f}` {n}" for f, n in fields.most_common())
                                 or "none") + ".",
        "",
        "| section | t/c | chord mm | P mm | cells | tube | result | mass g | E_f MPa | s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for o in outcomes:
        c = o.case
        res = f"{o.status}: {o.reason}" if o.reason else o.status
        mass = "" if o.mass_g is None else f"{o.mass_g:.1f}"
        ef = "" if o.flexural_mpa is None else f"{o.flexural_mpa:.1f}"
        t = "" if c.thickness is None else f"{100 * c.thickness:.1f} %"
        lines.append(f"| {c.dat.stem} | {t} | {c.chord_mm:g} | {c.pitch_mm:g} | {c.span_cells} |"
                     f" {'yes' if c.tube else 'no'} | {res.replace('|', '/')} | {mass} | {ef} |"
                     f" {o.seconds:.1f} |")
    return "\n".join(lines) + "\n"
