"""Spec loading and validation: every bad value gives a named, one-line SpecError."""

import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fabgen.errors import SpecError
from fabgen.spec import WingSpecFile, field_table, load_spec, parse_spec, spec_hash

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"
BASE = {"wing": {"half_span_cells": 4}}


def with_value(section: str, key: str, value) -> dict:
    data = {"wing": {"half_span_cells": 4}}
    data.setdefault(section, {})[key] = value
    return data


@pytest.mark.parametrize("template", sorted(TEMPLATES.glob("*.toml")), ids=lambda p: p.name)
def test_templates_load(template):
    spec = load_spec(template)
    assert isinstance(spec, WingSpecFile)
    assert spec.name == template.stem


@pytest.mark.parametrize(
    "section,key,value,message",
    [
        ("lattice", "pitch_mm", -3, "lattice.pitch_mm = -3: must be > 0"),
        ("lattice", "pitch_mm", "36", "lattice.pitch_mm = '36': must be a number"),
        ("lattice", "pitch_mm", math.inf, "lattice.pitch_mm = inf: must be a finite number"),
        ("lattice", "pitch_mm", math.nan, "lattice.pitch_mm = nan: must be a finite number"),
        ("wing", "half_span_cells", 2.5, "wing.half_span_cells = 2.5: must be an integer"),
        ("wing", "half_span_cells", True, "wing.half_span_cells = True: must be an integer"),
        ("wing", "half_span_cells", 0, "wing.half_span_cells = 0: must be >= 1"),
        ("lattice", "cell", "gyroid", "lattice.cell = 'gyroid': must be one of 'cuboct'"),
        ("torque_tube", "enabled", 1, "torque_tube.enabled = 1: must be true or false"),
        ("material", "poisson_ratio", 0.5, "material.poisson_ratio = 0.5: must be < 0.5"),
        ("airfoil", "naca", "12", "airfoil.naca = '12': must be a NACA 4-digit code"),
        ("torque_tube", "x_fraction", 1.0, "torque_tube.x_fraction = 1.0: must be < 1"),
        ("lattice", "pich_mm", 3, "lattice.pich_mm: unknown key"),
        ("machine", "kerf_mm", {"a": 1}, "machine.kerf_mm = "),
    ],
)
def test_bad_values_name_field_value_and_range(section, key, value, message):
    with pytest.raises(SpecError) as err:
        parse_spec(with_value(section, key, value))
    text = str(err.value)
    assert text.startswith(message)
    assert "\n" not in text


def test_unknown_section_rejected():
    with pytest.raises(SpecError, match="^wingg: unknown key"):
        parse_spec({"wing": {"half_span_cells": 2}, "wingg": {}})


def test_cross_field_checks():
    with pytest.raises(SpecError, match="exactly one of half_span_cells or half_span_mm"):
        parse_spec({"wing": {"half_span_cells": 2, "half_span_mm": 100}})
    with pytest.raises(SpecError, match="exactly one of"):
        parse_spec({})
    with pytest.raises(SpecError, match="strut_width_mm = 12.0: must be <= pitch/4"):
        parse_spec({**BASE, "structure": {"strut_width_mm": 12.0}})
    with pytest.raises(SpecError, match="torque_tube.outer_diameter_mm = 30"):
        parse_spec({**BASE, "torque_tube": {"outer_diameter_mm": 30}})
    with pytest.raises(SpecError, match="either shear_modulus_pa or poisson_ratio"):
        parse_spec({**BASE, "material": {"shear_modulus_pa": 1e10, "poisson_ratio": 0.3}})
    with pytest.raises(SpecError, match="either naca or dat_file"):
        parse_spec({**BASE, "airfoil": {"naca": "0012", "dat_file": "x.dat"}})
    with pytest.raises(SpecError, match="airfoil.dat_file = 'missing.dat': no such file"):
        parse_spec({**BASE, "airfoil": {"dat_file": "missing.dat"}})
    with pytest.raises(SpecError, match=r"lattice.regions\[0\].span_cells = \[0, 9\]: end must be <= 4"):
        parse_spec({**BASE, "lattice": {"regions": [{"cell": "kelvin", "chord_cells": [0, 1],
                                                     "span_cells": [0, 9]}]}})


def test_half_span_mm_rounds_down_to_cells():
    spec = parse_spec({"wing": {"half_span_mm": 100.0}, "lattice": {"pitch_mm": 30.0}})
    assert spec.half_span_cells == 3


def test_shear_modulus_or_poisson():
    spec = parse_spec({**BASE, "material": {"youngs_modulus_pa": 26e9, "poisson_ratio": 0.3}})
    assert spec.material.g_pa == pytest.approx(1e10)
    spec = parse_spec({**BASE, "material": {"youngs_modulus_pa": 26e9, "shear_modulus_pa": 1e10}})
    assert spec.material.nu == pytest.approx(0.3)


def test_spec_hash_ignores_comments_and_order(tmp_path):
    a = tmp_path / "a.toml"
    b = tmp_path / "b.toml"
    a.write_text('name = "w"\n[wing]\nhalf_span_cells = 3\n[lattice]\npitch_mm = 30\n')
    b.write_text('# comment\nname = "w"\n[lattice]\npitch_mm = 30.0\n[wing]\nhalf_span_cells = 3\n')
    assert spec_hash(load_spec(a)) == spec_hash(load_spec(b))


def test_bad_toml_is_a_spec_error(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[wing\nhalf_span_cells = 3\n")
    with pytest.raises(SpecError, match="not valid TOML"):
        load_spec(p)
    with pytest.raises(SpecError, match="no such spec file"):
        load_spec(tmp_path / "nope.toml")


def test_field_table_documents_every_field():
    rows = field_table()
    names = {r[0] for r in rows}
    assert {"lattice.pitch_mm", "material.youngs_modulus_pa", "torque_tube.x_fraction",
            "lattice.regions[].cell", "requirements.max_mass_g"} <= names
    assert all(r[4] for r in rows), "every field has a doc string"


# every leaf field, from the table, gets random values of random types
FIELDS = [r[0] for r in field_table() if "[]" not in r[0] and "." in r[0]]
ANY_VALUE = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True),
    st.text(max_size=8), st.lists(st.integers(-3, 30), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(FIELDS), ANY_VALUE), min_size=1, max_size=4))
def test_random_values_give_spec_error_or_valid_spec(assignments):
    data = {"wing": {"half_span_cells": 3}}
    for name, value in assignments:
        section, key = name.split(".")
        if value is None:  # TOML has no null: a missing key
            data.get(section, {}).pop(key, None)
            continue
        data.setdefault(section, {})[key] = value
    try:
        spec = parse_spec(data)
    except SpecError as exc:
        assert "\n" not in str(exc)
    else:
        assert isinstance(spec, WingSpecFile)
