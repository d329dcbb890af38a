"""Parts for any reasonable wing (issue 24): real sections as users have their files, and a
fixed sample of the corpus (tests/data/airfoils, 53 UIUC sections) built clean; the whole corpus
under ``-m slow`` (it writes verify/airfoils.md)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from fabgen.airfoil import Airfoil
from fabgen.corpus import Case, case_spec, corpus_cases, issue_cases, run_case
from fabgen.errors import FabgenWarning, InputFileError
from fabgen.io.airfoil_dat import read_dat, write_dat

CORPUS = Path(__file__).resolve().parent / "data" / "airfoils"


@pytest.fixture(scope="module")
def corpus():
    if not CORPUS.is_dir() or not any(CORPUS.glob("*.dat")):
        pytest.skip(f"the airfoil corpus is missing: {CORPUS}")
    return CORPUS


def test_every_corpus_file_reads_as_a_section(corpus):
    files = sorted(corpus.glob("*.dat"))
    assert len(files) >= 40
    for p in files:
        f = read_dat(p)
        assert f.upper[0, 0] == pytest.approx(0.0, abs=1e-9) and f.chord == pytest.approx(1.0)
        x = np.linspace(0.05, 0.95, 19)
        assert np.all(f.z_upper(x) > f.z_lower(x)), p.name
        assert 0.05 < f.max_thickness()[1] < 0.25, p.name
    # files without a name line are named after their stem, not their first coordinates
    assert read_dat(corpus / "s1223.dat").name == "s1223"
    assert read_dat(corpus / "e387.dat").name == "e387"
    assert read_dat(corpus / "clarky.dat").name == "CLARK Y AIRFOIL"


def _forms(foil: Airfoil, tmp_path: Path) -> dict[str, Path]:
    """One section written the ways users have it."""
    sel = tmp_path / "sel.dat"
    write_dat(sel, foil)
    led = tmp_path / "led.dat"
    write_dat(led, foil, fmt="lednicer")
    text, ltext = sel.read_text(), led.read_text()
    body = "\n".join(text.splitlines()[1:]) + "\n"
    forms = {"selig": sel, "lednicer": led}
    for name, content in {
        "crlf": text.replace("\n", "\r\n"),
        "no-name": body,
        "trailing-blank": text + "\n\n",
        "trailing-comment": text + "\nsmoothed coordinates, UIUC\n",
        "description": "MY FOIL\nfrom a colleague, 2019\n" + body,
        "lednicer-crlf": ltext.replace("\n", "\r\n"),
        "lednicer-no-blank": "\n".join(l for l in ltext.splitlines() if l.strip()) + "\n",
    }.items():
        p = tmp_path / f"{name}.dat"
        p.write_bytes(content.encode())
        forms[name] = p
    return forms


def test_selig_lednicer_crlf_blank_and_comment_lines_read_the_same(corpus, tmp_path):
    for stem in ("clarky", "hs1712", "naca2412"):  # sharp and blunt trailing edges
        foil = read_dat(corpus / f"{stem}.dat")
        for form, path in _forms(foil, tmp_path).items():
            got = read_dat(path)
            assert np.allclose(got.upper, foil.upper, atol=1e-7), (stem, form)
            assert np.allclose(got.lower, foil.lower, atol=1e-7), (stem, form)
        assert read_dat(tmp_path / "no-name.dat").name == "no-name"


def test_text_between_coordinates_and_too_few_points_are_refused(tmp_path):
    p = tmp_path / "bad.dat"
    p.write_text("FOIL\n1 0\n0.5 0.05\nnot a number\n0 0\n0.5 -0.05\n1 0\n")
    with pytest.raises(InputFileError, match="line 4"):
        read_dat(p)
    from fabgen.pipeline import load_section
    from fabgen.spec import parse_spec

    coarse = tmp_path / "coarse.dat"  # 4 points a surface
    coarse.write_text("COARSE\n1 0\n0.6 0.06\n0.2 0.05\n0 0\n0.2 -0.04\n0.6 -0.03\n1 0\n")
    spec = parse_spec({"name": "c", "airfoil": {"dat_file": str(coarse)},
                       "wing": {"half_span_cells": 3}}, base_dir=tmp_path)
    with pytest.raises(InputFileError, match="at least 8 per surface"):
        load_section(spec)


def test_a_coarse_file_is_resampled_through_its_points_with_a_warning(corpus, tmp_path):
    from fabgen.pipeline import load_section
    from fabgen.spec import parse_spec

    spec = parse_spec({"name": "g", "airfoil": {"dat_file": str(corpus / "goe387.dat")},
                       "wing": {"chord_mm": 400, "half_span_cells": 3}}, base_dir=corpus)
    with pytest.warns(FabgenWarning, match="goe387.dat: 17 \\+ 17 points.*resampled"):
        foil = load_section(spec)
    given = read_dat(corpus / "goe387.dat").scaled(400.0)
    assert len(foil.upper) == spec.airfoil.points_per_side
    assert foil.largest_gap() < 10.0
    # a curve through every given point
    assert np.allclose(foil.z_upper(given.upper[:, 0]), given.upper[:, 1], atol=0.05)
    assert np.allclose(foil.z_lower(given.lower[:, 0]), given.lower[:, 1], atol=0.05)
    fine = parse_spec({"name": "f", "airfoil": {"dat_file": str(corpus / "s1223.dat")},
                       "wing": {"chord_mm": 200, "half_span_cells": 3}}, base_dir=corpus)
    with warnings.catch_warnings():
        warnings.simplefilter("error", FabgenWarning)  # 301 points: no warning
        load_section(fine)


def _sample(corpus: Path) -> list[Case]:
    """The issue's sections at their chords and pitches (2 cells of span: the sections are what
    matters), and a blunt trailing edge with the tube."""
    cases = issue_cases(corpus)
    out = [Case(dat=c.dat, chord_mm=c.chord_mm, pitch_mm=c.pitch_mm, span_cells=2,
                tube=c.tube) for c in (cases[0], cases[1], cases[3])]
    out += [Case(dat=corpus / "hs1712.dat", chord_mm=300.0, pitch_mm=30.0, span_cells=2,
                 tube=True)]
    return out


def test_a_sample_of_real_sections_builds_clean(corpus):
    """NACA 2412 at 250 mm chord (72 clashes before), Clark Y at the paper's sizes with the
    tube, S1223 without a name line, a blunt trailing edge: 0 clashes,
    every crossing seated, every snap-fit engaged, the review of the cut files 0 errors."""
    bad = [o for o in map(run_case, _sample(corpus)) if o.status != "built"]
    assert not bad, "\n".join(f"{o.case.label}: {o.status}: {o.reason}" for o in bad)


@pytest.mark.slow
def test_the_whole_corpus_builds_clean_or_is_refused_naming_a_field(corpus):
    from concurrent.futures import ProcessPoolExecutor
    from functools import partial

    from fabgen.corpus import write_report

    cases = issue_cases(corpus) + corpus_cases(corpus)
    with ProcessPoolExecutor(2) as pool:
        outcomes = list(pool.map(partial(run_case, verify=True), cases))
    write_report(outcomes, Path(__file__).resolve().parents[1] / "verify" / "airfoils.md")
    defects = [o for o in outcomes if o.status == "defect"]
    assert not defects, "\n".join(f"{o.case.label}: {o.reason}" for o in defects[:20])
    refused = [o for o in outcomes if o.status == "refused"]
    assert all(o.field for o in refused)
    # nothing built is a mechanism: 13 wings of the tube's column and one more were "built"
    # at E_f 0.0-0.7 MPa while the tip cap was modelled as a rigid plate; they are refused now,
    # naming lattice.pitch_mm (test_a_chord_holding_only_the_spar_column_...), which moved the
    # sensible cases' refusals from 9.6 % to 13.6 %. The bound is 0.3 MPa since the crossings'
    # seats are cut open: a 3-cell stub is bent on its central rib, which then reaches its
    # stringers only through the spar sheet (E_f 0.5-4.9 MPa, 0.06-0.29 of the closed seats')
    built = [o for o in outcomes if o.status == "built"]
    assert all(o.flexural_mpa is None or o.flexural_mpa >= 0.3 for o in built)
    sensible = [o for o in outcomes if o.case.thickness is not None
                and 0.10 <= o.case.thickness <= 0.18]
    assert sum(o.status == "refused" for o in sensible) <= 0.15 * len(sensible)


def test_a_chord_holding_only_the_spar_column_is_refused_with_a_pitch_that_works(corpus):
    """Clark YH at 200 mm chord and P = 36.2 mm holds one column of cells: with the tube, three
    loose parts and no crossing; without, a frame that is a mechanism. Refused up front, with
    a pitch that gives a second column."""
    import re

    from fabgen.errors import SpecError
    from fabgen.pipeline import wing_from_spec
    from fabgen.spec import parse_spec

    for tube in (True, False):
        data = {"name": "y", "airfoil": {"dat_file": str(corpus / "clarkyh.dat")},
                "wing": {"chord_mm": 200, "half_span_cells": 2},
                "lattice": {"pitch_mm": 36.2}, "torque_tube": {"enabled": tube}}
        with pytest.raises(SpecError, match=r"^lattice\.pitch_mm = 36\.2: ") as err:
            wing_from_spec(parse_spec(data, base_dir=corpus))
        works = float(re.search(r"use pitch_mm <= ([\d.]+)", str(err.value)).group(1))
        data["lattice"]["pitch_mm"] = works
        assert wing_from_spec(parse_spec(data, base_dir=corpus)).grid.n_chord >= 2


def test_two_columns_beside_the_tube_are_refused_with_a_pitch_that_works(corpus):
    """NACA 0012 at 200 mm chord and P = 36.2 mm with the tube holds the tube's column and one
    more: one line of stringers is the whole box (E_f 0.3 MPa as built while the tip cap was
    modelled as a rigid plate; a mechanism since the cap holds the tip by its tabs). Refused
    up front, with a pitch that gives a third column; without the tube it builds."""
    import re

    from fabgen.errors import SpecError
    from fabgen.pipeline import wing_from_spec
    from fabgen.spec import parse_spec

    data = {"name": "y", "airfoil": {"dat_file": str(corpus / "naca0012.dat")},
            "wing": {"chord_mm": 200, "half_span_cells": 3},
            "lattice": {"pitch_mm": 36.2}, "torque_tube": {"enabled": True}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FabgenWarning)
        with pytest.raises(SpecError, match=r"^lattice\.pitch_mm = 36\.2: .*spar column and one"
                                            r" more") as err:
            wing_from_spec(parse_spec(data, base_dir=corpus))
        works = float(re.search(r"use pitch_mm <= ([\d.]+)", str(err.value)).group(1))
        data["lattice"]["pitch_mm"] = works
        assert wing_from_spec(parse_spec(data, base_dir=corpus)).grid.n_chord >= 3
        data["lattice"]["pitch_mm"] = 36.2
        data["torque_tube"]["enabled"] = False
        assert wing_from_spec(parse_spec(data, base_dir=corpus)).grid.n_chord == 2


def _wing(corpus, stem: str, chord: float, pitch: float, tube: bool = False):
    from fabgen.parts.planes import decompose
    from fabgen.joints import build_joints
    from fabgen.pipeline import wing_from_spec
    from fabgen.spec import parse_spec

    case = Case(dat=corpus / f"{stem}.dat", chord_mm=chord, pitch_mm=pitch, span_cells=3,
                tube=tube)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FabgenWarning)
        wing = wing_from_spec(parse_spec(case_spec(case), base_dir=corpus))
    return wing, build_joints(wing, decompose(wing))


def test_a_cusped_tail_is_held_whole_by_the_half_that_reaches_it(corpus):
    """SC(2)-0714 at 300 mm: the lower half thins to a 0.1 mm neck at x = 266 mm and the tail
    then droops wholly below the mid-plane. The lower half ends ahead of the neck and the upper
    half holds the whole tail, across the mid-plane, to the trailing edge; NACA 23012's upper
    half, which thins to nothing and stays so, hands nothing over."""
    from fabgen.joints import half_material_mm, tail_end_x_mm, tail_takeover_x_mm

    wing, joints = _wing(corpus, "sc20714", 300.0, 25.0)
    sz = joints.sizes
    lower_end = tail_end_x_mm(wing, sz, -1)
    assert tail_takeover_x_mm(wing, sz, -1) is None
    assert tail_takeover_x_mm(wing, sz, 1) == pytest.approx(lower_end)
    xs = np.linspace(lower_end, 266.0, 50)
    assert half_material_mm(wing, xs, -1).min() < sz.min_feature  # the neck is behind it
    assert tail_end_x_mm(wing, sz, 1) > 295.0  # the upper half runs to the trailing edge
    assert half_material_mm(wing, np.array([295.0]), 1)[0] < 0  # where the tail is below
    wing, joints = _wing(corpus, "naca23012", 400.0, 45.0, tube=True)
    assert tail_takeover_x_mm(wing, joints.sizes, 1) is None
    assert tail_takeover_x_mm(wing, joints.sizes, -1) is None


def test_rib_feet_are_tied_only_where_the_tie_keeps_its_web_inside_the_section(corpus):
    """SC(2)-0714 at 300 mm, P = 25, a drooped, round nose: a foot is tied only where its tie
    hole keeps its web and a strut inside the section; a first column face without that room
    is passed over for the next one (with 1.5 mm webs the half now starts at the column that
    holds them)."""
    import shapely

    from fabgen.joints import JointKind

    wing, joints = _wing(corpus, "sc20714", 300.0, 25.0, tube=True)
    sz = joints.sizes
    feet = joints.of_kind(JointKind.FOOT_ON_SHEET)
    rib = np.array([joints.instances[joints.parts[r, 0]].kind.name.startswith("RIB")
                    for r in feet])
    x = joints.position_mm[feet[rib], 0]
    tied = joints.tied[feet[rib]]
    ring = wing.airfoil.inset(wing.spec.skin.thickness_mm).polygon().exterior
    z = wing.grid.z_mid_mm
    room = np.min([shapely.distance(shapely.points(np.column_stack(
        [x, np.full(len(x), z + s * sz.tie_v)])), ring) for s in (1, -1)], axis=0)
    assert np.all(room[tied] >= sz.tie_r + sz.web + sz.strut)
    first = np.unique(x)[:2]  # the first column face without room is passed over, not dropped
    assert tied[np.isin(x, first)].any()
    assert not (room[x == x.min()] >= sz.tie_r + sz.web + sz.strut).all() \
        or tied[x == x.min()].all()
