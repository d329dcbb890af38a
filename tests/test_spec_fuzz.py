"""Property test (issue 10): any mutation of a spec exits 0, 1 or 2 with no traceback, and no
file outside the chosen output folder appears, changes or disappears."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fabgen.cli import main

BASE = {
    "name": "fuzz",
    "wing": {"half_span_cells": 2},
    "lattice": {"pitch_mm": 36.2},
    "structure": {"strut_width_mm": 1.524, "sheet_thickness_mm": 1.524},
    "torque_tube": {"enabled": True},
    "requirements": {"target_twist_deg": 0.2, "servo_torque_nm": 100.0},
}
FIELDS = [("wing", "half_span_cells"), ("wing", "chord_mm"), ("wing", "half_span_mm"),
          ("lattice", "pitch_mm"), ("lattice", "cell"), ("lattice", "layers"),
          ("structure", "strut_width_mm"), ("structure", "sheet_thickness_mm"),
          ("structure", "node_radius_mm"), ("material", "youngs_modulus_pa"),
          ("material", "density_kg_m3"), ("machine", "sheet_width_mm"), ("machine", "kerf_mm"),
          ("torque_tube", "enabled"), ("torque_tube", "outer_diameter_mm"),
          ("torque_tube", "x_fraction"), ("airfoil", "naca"), ("airfoil", "dat_file"),
          ("skin", "overlap_mm"), ("requirements", "max_mass_g"), ("nope", "x"),
          ("wing", "typo_mm"), ("", "name")]

values = st.one_of(
    st.integers(-10**12, 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, 2, 3, 0.0, 1e-300, 1e300, -1.0, 0.3, 36.2, 5000, 2001]),
    st.text(max_size=12),
    st.sampled_from(["cuboct", "kelvin", "octet", "cubic", "0012", "23012", "../../etc/passwd",
                     "/dev/zero", "a b", ""]),
    st.booleans(),
    st.lists(st.integers(-3, 30), max_size=3),
)


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    return "[" + ", ".join(toml_value(x) for x in v) + "]"


def toml_text(data: dict) -> str:
    lines = [f"{k} = {toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for section, table in data.items():
        if isinstance(table, dict):
            lines.append(f"[{section}]")
            lines += [f"{k} = {toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def snapshot(folder: Path, skip: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and skip not in p.parents}


def mutate(mutations) -> dict:
    data = json.loads(json.dumps(BASE))
    for (section, key), value, drop in mutations:
        table = data if section == "" else data.setdefault(section, {})
        if drop:
            table.pop(key, None)
        else:
            table[key] = value
    return data


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.sampled_from(FIELDS), values, st.booleans()), min_size=1,
                max_size=3))
def test_any_spec_mutation_exits_cleanly_and_touches_nothing_else(tmp_path_factory, mutations):
    root = tmp_path_factory.mktemp("fuzz")
    (root / "keep.txt").write_text("the user's file")
    spec = root / "wing.toml"
    spec.write_text(toml_text(mutate(mutations)))
    out = root / "out"
    before = snapshot(root, out)
    rc = main(["generate", str(spec), "-o", str(out), "--no-pictures"])
    assert rc in (0, 1, 2)
    assert snapshot(root, out) == before
    assert sorted(p.name for p in root.iterdir()) in (["keep.txt", "wing.toml"],
                                                      ["keep.txt", "out", "wing.toml"])


@pytest.mark.slow
@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.sampled_from(FIELDS), values, st.booleans()), min_size=1,
                max_size=4))
def test_many_spec_mutations(tmp_path_factory, mutations):
    test_any_spec_mutation_exits_cleanly_and_touches_nothing_else.hypothesis.inner_test(
        tmp_path_factory, mutations)
