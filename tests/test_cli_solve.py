"""``fabgen solve`` end to end through cli.main, writing into tmp_path."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fabgen.cli import main

REFERENCE = Path(__file__).resolve().parents[1].parent / "shared" / "reference"


def test_solve_writes_expected_layout(tmp_path, capsys):
    case = REFERENCE / "cuboct_cantilever_n3_modal"
    out = tmp_path / "r.json"
    assert main(["solve", str(case / "cuboct_cantilever_n3_modal.3dd"), "--json", str(out)]) == 0
    got = json.loads(out.read_text())
    exp = json.loads((case / "expected.json").read_text())
    d_exp = np.array(exp["load_cases"][0]["displacements"])
    np.testing.assert_allclose(got["load_cases"][0]["displacements"], d_exp, rtol=1e-6, atol=1e-6 * np.abs(d_exp).max())
    r_exp = np.array(exp["load_cases"][0]["reactions"])
    r_got = np.array(got["load_cases"][0]["reactions"])
    np.testing.assert_array_equal(r_got[:, 0], r_exp[:, 0])
    np.testing.assert_allclose(r_got[:, 1:], r_exp[:, 1:], rtol=1e-6, atol=1e-6 * np.abs(r_exp[:, 1:]).max())
    np.testing.assert_allclose(got["modal"]["frequencies_hz"], exp["modal"]["frequencies_hz"], rtol=1e-6)
    text = capsys.readouterr().out
    assert "DOF 648" in text and "frequencies" in text


def test_modes_option_and_backend(tmp_path):
    out = tmp_path / "r.json"
    args = ["solve", str(REFERENCE / "exA" / "exA.3dd"), "--modes", "2", "--backend", "splu", "--json", str(out)]
    assert main(args) == 0
    assert len(json.loads(out.read_text())["modal"]["frequencies_hz"]) == 2


def test_bad_file_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.3dd"
    bad.write_text("title\n2\n1 0 0 0 0\n2 1 0 zero 0\n")
    assert main(["solve", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("input error:") and "line 4" in err


def test_unstable_exit_1(tmp_path, capsys):
    text = (REFERENCE / "cuboct_cantilever_n2" / "cuboct_cantilever_n2.3dd").read_text()
    lines = text.splitlines()
    i = next(k for k, ln in enumerate(lines) if "number of nodes with reactions" in ln)
    lines[i] = "0\t# number of nodes with reactions"
    del lines[i + 1 : i + 5]
    f = tmp_path / "free.3dd"
    f.write_text("\n".join(lines) + "\n")
    assert main(["solve", str(f)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("unstable structure:") and "free DOFs: node 1" in err


def test_missing_file_exit_2(tmp_path, capsys):
    assert main(["solve", str(tmp_path / "nope.3dd")]) == 2
