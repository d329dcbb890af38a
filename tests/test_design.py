"""``fabgen design``: the variables, the gradients of every constrained response against finite
differences on the as-built dmw-2017 frame, and whole runs on a short wing (a feasible one, an
infeasible one, an interrupted one)."""

from __future__ import annotations

import json
import tomllib
import warnings

import numpy as np
import pytest

from conftest import TEMPLATES, short_template
from fabgen.cli import main
from fabgen.design.report import spec_toml
from fabgen.design.responses import evaluate, linearise
from fabgen.design.run import choice_variables, design_settings
from fabgen.design.variables import element_groups, spec_data_with
from fabgen.spec import load_spec, parse_spec, spec_to_dict
from fabgen.sweep import _drop_none

RESPONSES = ("lattice_g", "flexural_modulus_pa", "spring_constant_nm_per_rad",
             "drive_stiffness_nm_per_rad", "first_frequency_hz", "strut_ratio", "tie_ratio",
             "buckling_factor")


def _dmw_variables():
    spec = load_spec(TEMPLATES / "dmw-2017.toml")
    data = _drop_none(spec_to_dict(spec))
    return spec, data, choice_variables(data, spec.base_dir, design_settings(spec))


@pytest.fixture(scope="module")
def linearised(generated):
    spec, data, variables = _dmw_variables()
    checked = generated("dmw-2017").checked
    x0 = np.array([v.start_mm for v in variables])
    return linearise(checked, x0, variables), x0, checked


def test_the_linearised_wing_reproduces_the_as_built_check(linearised):
    lin, x0, checked = linearised
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = evaluate(lin, x0)
    r = checked.verify
    assert float(res.lattice_g.value) == pytest.approx(r.lattice_g, rel=1e-12)
    assert float(res.flexural_modulus_pa.value) == pytest.approx(r.bench.flexural_modulus_pa, rel=1e-9)
    assert float(res.spring_constant_nm_per_rad.value) == pytest.approx(
        r.bench.spring_constant_nm_per_rad, rel=1e-9)
    assert float(res.drive_stiffness_nm_per_rad.value) == pytest.approx(
        r.bench.drive_stiffness_nm_per_rad, rel=1e-9)
    assert float(res.first_frequency_hz.value) == pytest.approx(r.modes[0].frequency_hz, rel=1e-6)
    assert res.strut_ratio.value.max() == pytest.approx(r.flight.strut_case.stress_ratio, rel=1e-9)
    assert res.tie_ratio.value.max() == pytest.approx(r.flight.tie_case.joint_ratio, rel=1e-6)
    # verify's eigsh stops at 1e-3; the design's buckling factor is solved to convergence
    assert res.buckling_factor.value.min() == pytest.approx(r.flight.min_buckling_factor, rel=1e-3)


def test_every_constrained_response_gradient_matches_finite_differences(linearised):
    """Central differences along two random directions in the ten widths, 0.1 mm below the
    template's (off the kink of J at a square strut): relative error < 1e-4 of each response's
    directional derivative."""
    lin, x0, _ = linearised
    x = x0 - 0.1
    x[-1] = x0[-1] - 0.01  # the cap between its bounds
    rng = np.random.default_rng(1)
    h = 2e-3  # mm: the penalty springs' conditioning leaves ~1e-9 noise in a solve, which a
    # smaller step amplifies (the error grows from 4e-6 at 1e-2 mm to 1e-4 at 1e-3 mm); a larger
    # one leaves the curvature's h^2 error (the flight + twist buckling factor: 1.0e-4 at
    # 1e-2 mm, 2.5e-5 at 5e-3 mm, since the tip cap holds the tip by its tabs) and, since the
    # crossings' seats are cut open, steps over a kink: one band's most stressed strut changes
    # within 5e-3 mm of x (its strut ratio 1.3e-3 off there; 3e-5 at 2e-3 mm)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r0 = evaluate(lin, x)
        for _ in range(2):
            d = rng.normal(size=x.size)
            d /= np.linalg.norm(d)
            rp, rm = evaluate(lin, x + h * d), evaluate(lin, x - h * d)
            for name in RESPONSES:
                fd = (np.atleast_1d(getattr(rp, name).value)
                      - np.atleast_1d(getattr(rm, name).value)) / (2 * h)
                exact = np.atleast_2d(getattr(r0, name).gradient) @ d
                scale = np.abs(fd).max()
                assert scale > 0, name
                assert np.abs(exact - fd).max() <= 1e-4 * scale, (name, exact, fd)


def test_variables_set_the_spec_and_the_frame_element_by_element(linearised):
    spec, data, variables = _dmw_variables()
    lin, x0, checked = linearised
    x = np.linspace(1.0, 1.5, len(variables))
    x[-1] = 2.0
    wide = parse_spec(spec_data_with(data, variables, x), base_dir=spec.base_dir)
    from fabgen.pipeline import wing_from_spec
    from fabgen.analysis.frame import ElementKind, wing_frame

    wing = wing_from_spec(wide)
    frame = wing_frame(wing)
    group = element_groups(wing, frame, variables)
    sized = group >= 0
    t = wide.structure.sheet_thickness_mm * 1e-3
    np.testing.assert_allclose(frame.model.area[sized], np.round(x, 2)[group[sized]] * 1e-3 * t,
                               rtol=1e-12)
    assert np.all(group[frame.kind == ElementKind.STRUT] >= 0)  # every strut is in a band
    assert set(np.unique(group[frame.kind == ElementKind.TUBE])) == {-1}


def test_the_winning_spec_toml_reads_back_as_written():
    spec = load_spec(TEMPLATES / "dmw-2017.toml")
    data = _drop_none(spec_to_dict(spec))
    data["structure"]["strut_regions"] = [{"chord_cells": [0, 5], "span_cells": [0, 7],
                                           "family": "rib", "strut_width_mm": 1.25}]
    text = spec_toml(data, header=["a header"], notes={"structure.strut_width_mm": "why"})
    assert tomllib.loads(text) == data
    assert "strut_width_mm = 1.524  # why" in text


def _short(tmp_path, outer: int = 3) -> str:
    """dmw-2017 cut to 4 cells, its requirements made those of so short a wing (it is 100 x
    as stiff in torsion: 0.5 deg of target twist), two width variables."""
    path = short_template("dmw-2017", tmp_path, cells=4)
    text = path.read_text()
    for old, new in (("target_twist_deg = 10", "target_twist_deg = 0.5"),
                     ("min_flexural_modulus_pa = 100e6", "min_flexural_modulus_pa = 50e6"),
                     ("max_torsional_stiffness_nm_per_rad = 40",
                      "max_torsional_stiffness_nm_per_rad = 2000")):
        assert old in text, old
        text = text.replace(old, new)
    text = text[:text.index("\n[design]")]  # the template's own design table is its last
    path.write_text(text + f"\n[design]\nspan_bands = 1\nby_family = false\n"
                           f"outer_iterations = {outer}\n")
    return str(path)


@pytest.mark.slow
def test_design_of_a_short_wing_is_lighter_and_its_package_passes(tmp_path, capsys):
    spec = _short(tmp_path)
    out = tmp_path / "design"
    rc = main(["design", spec, "-o", str(out), "--jobs", "1"])
    assert rc == 0, capsys.readouterr().err
    record = json.loads((out / "design.json").read_text())
    win, base = record["winner"], record["baseline"]
    assert win["feasible"] and win["objective"] < base["objective"]
    assert (out / "tradeoff.png").is_file() and (out / "design.md").is_file()
    # the winning spec, on its own, is the wing the design checked
    winning = load_spec(out / "dmw-2017-design.toml")
    assert winning.structure.strut_regions
    package = json.loads((out / "package" / "verify.json").read_text())
    assert package["passed"]
    assert package["mass"]["lattice_g"] == pytest.approx(win["lattice_g"], rel=1e-5)


def test_infeasible_requirements_exit_1_naming_the_binding_one(tmp_path, capsys):
    spec = _short(tmp_path, outer=1)
    text = open(spec).read().replace("min_flexural_modulus_pa = 50e6",
                                     "min_flexural_modulus_pa = 100e9")
    open(spec, "w").write(text)
    out = tmp_path / "design"
    rc = main(["design", spec, "-o", str(out), "--jobs", "1"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "no design meets every requirement" in err
    assert "binding: flexural modulus" in err
    record = json.loads((out / "design.json").read_text())
    assert record["winner"] is None
    assert not (out / "package").exists()


def test_ctrl_c_writes_the_best_design_so_far(tmp_path, monkeypatch, capsys):
    import fabgen.design.optimise as opt

    real = opt.check_iterate
    calls = []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) > 2:  # the spec as written and the first iterate are checked
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(opt, "check_iterate", interrupted)
    out = tmp_path / "design"
    rc = main(["design", _short(tmp_path), "-o", str(out), "--jobs", "1"])
    assert rc == 130
    record = json.loads((out / "design.json").read_text())
    assert record["interrupted"] and record["winner"] is not None
    assert (out / "dmw-2017-design.toml").is_file() and not (out / "package").exists()


@pytest.mark.slow
def test_dask_scheduler_gives_the_local_run(tmp_path):
    """Two pitch choices on a Dask cluster give the iterates the local processes give."""
    distributed = pytest.importorskip("dask.distributed")
    from fabgen.design.run import run_design

    spec_path = _short(tmp_path, outer=1)
    open(spec_path, "a").write("pitch_mm = [36.2, 48]\n")
    spec = load_spec(spec_path)
    local = run_design(spec, jobs=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote = run_design(spec, scheduler=cluster.scheduler_address)
    assert [c.label for c in remote.choices] == [c.label for c in local.choices]
    for a, b in zip(remote.choices, local.choices):
        assert [it.objective for it in a.iterates] == [it.objective for it in b.iterates]


def test_discrete_choices_keep_the_span_and_set_tube_and_stringer_form():
    import dataclasses

    from fabgen.design.optimise import discrete_choices

    spec = load_spec(TEMPLATES / "dmw-2017.toml")
    design = dataclasses.replace(spec.design, pitch_mm=(36.2, 44.0), torque_tubes=("10x1",),
                                 stringer_cells=(True, False))
    data = _drop_none(spec_to_dict(spec))
    choices = discrete_choices(data, design, spec.half_span_cells * spec.lattice.pitch_mm)
    assert len(choices) == 4
    for label, d in choices:
        s = parse_spec(d, base_dir=spec.base_dir)
        assert s.half_span_cells * s.lattice.pitch_mm == pytest.approx(796.4, abs=1e-3)
        assert (s.torque_tube.outer_diameter_mm, s.torque_tube.wall_thickness_mm) == (10.0, 1.0)
        assert s.joints.stringer_cells == ("stringer cells" in label)
    assert {parse_spec(d).half_span_cells for _, d in choices} == {22, 18}


def test_a_tube_not_in_the_catalogue_is_refused(tmp_path):
    from fabgen.errors import SpecError

    data = _drop_none(spec_to_dict(load_spec(TEMPLATES / "dmw-2017.toml")))
    data["design"]["torque_tubes"] = ["11x3"]
    with pytest.raises(SpecError, match=r"design.torque_tubes\[0\] = '11x3': must be one of 8x1"):
        parse_spec(data)


def test_an_infeasible_choice_stops_when_its_least_miss_stalls():
    from fabgen.design.optimise import Iterate, _stalled, violation

    def it(buckling: float) -> Iterate:
        empty = dict.fromkeys(("objective", "lattice_g", "flexural_modulus_pa",
                               "spring_constant_nm_per_rad", "drive_stiffness_nm_per_rad",
                               "actuator_torque_nm", "first_frequency_hz", "buckling_factor",
                               "max_stress_ratio"))
        return Iterate(choice="c", outer=0, widths_mm=(), feasible=False,
                       failed=("buckling factor",),
                       constraints={"buckling factor": (buckling, 1.5, "min")}, **empty)

    assert violation(it(1.2)) == pytest.approx(0.2)
    assert not _stalled([it(1.2), it(1.3), it(1.4)])  # each step cuts the miss
    assert _stalled([it(1.2), it(1.36), it(1.35), it(1.36)])  # 1.36 twice: no 5 % better
