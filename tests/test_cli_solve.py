"""``fabgen solve`` end to end through cli.main, writing into tmp_path."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import cantilever_3dd

from fabgen.cli import main

REFERENCE = Path(__file__).resolve().parents[1].parent / "shared" / "reference"
needs_reference = pytest.mark.skipif(
    not REFERENCE.is_dir(), reason=f"../shared/reference not found at {REFERENCE}: Frame3DD reference cases not checked"
)


@needs_reference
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


@needs_reference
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


@needs_reference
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


# ---------------------------------------------------------------------------------------------
# issue 10 item 9 and 13, issue 18 item 6

DATA = Path(__file__).resolve().parent / "data" / "frame3dd"
PORTAL = DATA / "portal_mixed.3dd"

SMALL = cantilever_3dd("small cantilever, 2 modes", n_modes=2)


def _run(args, capsys):
    code = main(args)
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    return code, cap.out, cap.err


@pytest.mark.parametrize("count", ["1e300", "2000000000"])
def test_huge_node_count_is_one_line_error(tmp_path, capsys, count):
    f = tmp_path / "huge.3dd"
    f.write_text(SMALL.replace("2 # nodes", f"{count} # nodes"))
    code, _, err = _run(["solve", str(f)], capsys)
    assert code == 2
    assert err.count("\n") == 1 and f"number of nodes is {count}, but only" in err and "line 2" in err


def test_huge_element_and_load_counts(tmp_path, capsys):
    for old, new in (("\n1\n1 1 2 1", "\n2000000000\n1 1 2 1"), ("\n1\n2 0 0 -1", "\n99999999999\n2 0 0 -1")):
        f = tmp_path / "huge.3dd"
        f.write_text(SMALL.replace(old, new))
        code, _, err = _run(["solve", str(f)], capsys)
        assert code == 2 and err.startswith("input error:") and err.count("\n") == 1


def test_zero_mass_with_modes_is_named(tmp_path, capsys):
    f = tmp_path / "massless.3dd"
    f.write_text(SMALL.replace("100 40 0 1", "100 40 0 0"))
    code, _, err = _run(["solve", str(f)], capsys)
    assert code == 2
    assert "model error:" in err and "has no mass" in err and "LinAlgError" not in err
    assert main(["solve", str(f), "--modes", "0"]) == 0  # statics need no mass


def test_zero_mass_at_some_dofs_is_named(tmp_path, capsys):
    """Node masses without rotary inertia and no element density: the rotations have no mass."""
    text = SMALL.replace("100 40 0 1", "100 40 0 0").replace("1\n0\n0\n0\n0\n0\n", "1\n1\n2 0.5 0 0 0\n0\n0\n0\n0\n")
    f = tmp_path / "point_mass.3dd"
    f.write_text(text)
    code, _, err = _run(["solve", str(f)], capsys)
    assert code == 2 and "free DOFs have no mass: node 2 (Rx, Ry, Rz)" in err


@pytest.mark.parametrize("modes", ["-1", "7", "100000"])
def test_modes_option_outside_the_free_dofs_is_refused(tmp_path, capsys, modes):
    f = tmp_path / "small.3dd"
    f.write_text(SMALL)
    code, _, err = _run(["solve", str(f), "--modes", modes], capsys)
    assert code == 2 and err == f"input error: --modes {modes}: must be 0 .. 6 (the free DOFs of {f})\n"


def test_modes_in_file_above_the_free_dofs_is_refused(tmp_path, capsys):
    f = tmp_path / "small.3dd"
    f.write_text(SMALL.replace("2 # modes", "7 # modes"))
    code, _, err = _run(["solve", str(f)], capsys)
    assert code == 2 and "7 dynamic modes asked for, but the model has only 6 free DOFs" in err


def test_all_free_dofs_as_modes(tmp_path, capsys):
    f = tmp_path / "small.3dd"
    f.write_text(SMALL)
    out = tmp_path / "r.json"
    assert main(["solve", str(f), "--modes", "6", "--json", str(out)]) == 0
    assert len(json.loads(out.read_text())["modal"]["frequencies_hz"]) == 6


@pytest.mark.parametrize("option", ["--json", "--out"])
def test_output_into_a_missing_folder_is_one_line_exit_2(tmp_path, capsys, option):
    f = tmp_path / "small.3dd"
    f.write_text(SMALL)
    target = tmp_path / "no" / "such" / "r.txt"
    code, out, err = _run(["solve", str(f), option, str(target)], capsys)
    # the one output-file rule of every command (fabgen.stages.output.check_output_file)
    assert code == 2 and err == f"output error: {target}: the folder {target.parent} does not exist\n"
    assert out == ""  # refused before any work
    code, _, err = _run(["solve", str(f), option, str(tmp_path)], capsys)
    assert code == 2 and "is a folder; give a file name" in err


def test_frame3dd_refusals_are_warned(tmp_path, capsys):
    """Density 0 (Frame3DD exit 59) and a reaction row without reactions (exit 83): fabgen solves
    the file, and says on stderr that Frame3DD would not."""
    text = SMALL.replace("100 40 0 1", "100 40 0 0").replace("2 # modes", "0 # modes")
    text = text.replace("\n1\n1 1 1 1 1 1 1\n", "\n2\n1 1 1 1 1 1 1\n2 0 0 0 0 0 0\n")
    f = tmp_path / "zero_density.3dd"
    f.write_text(text)
    out = tmp_path / "r.json"
    code, _, err = _run(["solve", str(f), "--json", str(out)], capsys)
    assert code == 0
    lines = [ln for ln in err.splitlines() if ln.startswith("fabgen: warning:")]
    assert len(lines) == 2
    assert any("element 1: density 0" in ln and "exit 59" in ln for ln in lines)
    assert any("node 2 is listed with reactions but has none" in ln and "exit 83" in ln for ln in lines)
    assert len(json.loads(out.read_text())["frame3dd_refusals"]) == 2


def test_no_warning_for_a_file_frame3dd_runs(tmp_path, capsys):
    code, _, err = _run(["solve", str(PORTAL)], capsys)
    assert code == 0 and "warning" not in err


def test_json_has_end_forces_reactions_and_equilibrium(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["solve", str(PORTAL), "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["end_force_order"][0] == "Nx1" and len(doc["end_force_order"]) == 12
    assert doc["element_nodes"][8] == [5, 9]
    for lc in doc["load_cases"]:
        q = np.array(lc["element_end_forces"])
        assert q.shape == (13, 12)
        assert lc["residual"] < 1e-12 and lc["rms_equilibrium_error"] < 1e-9
        assert [r[0] for r in lc["reactions"]] == [1, 2, 3, 4]
    # case 1 global balance: the reactions carry the applied loads (gravity, 1 kN and -5 kN at the apex)
    r = np.array(doc["load_cases"][0]["reactions"])[:, 1:4].sum(axis=0)
    weight = doc["modal"]["total_mass"] - 0.05 - 0.01  # structural mass only: extra masses do not weigh
    np.testing.assert_allclose(r, [-1000.0, 0.0, 5000.0 + weight * 9806.33], rtol=0, atol=1e-6)


# ---------------------------------------------------------------------------------------------
# property test: mutated .3dd files never give a traceback

import contextlib  # noqa: E402
import io  # noqa: E402
import tempfile  # noqa: E402

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_BASE = SMALL.splitlines(keepends=True)
_NASTY = ["1e300", "-1e300", "2000000000", "-1", "0", "nan", "inf", "-inf", "1e-320", "x", "99999999999999999999", ""]


@st.composite
def _mutated(draw):
    text = "".join(_BASE)
    kind = draw(st.sampled_from(["truncate", "swap", "nasty", "lines"]))
    if kind == "truncate":
        return text[: draw(st.integers(0, len(text)))]
    words = text.replace("\n", " \n ").split(" ")
    idx = [i for i, w in enumerate(words) if w.strip() and w != "\n"]
    if kind == "swap":
        i, j = draw(st.sampled_from(idx)), draw(st.sampled_from(idx))
        words[i], words[j] = words[j], words[i]
    elif kind == "nasty":
        for _ in range(draw(st.integers(1, 3))):
            words[draw(st.sampled_from(idx))] = draw(st.sampled_from(_NASTY))
    else:
        lines = text.splitlines(keepends=True)
        i = draw(st.integers(1, len(lines) - 1))
        lines.insert(i, lines[i]) if draw(st.booleans()) else lines.pop(i)
        return "".join(lines)
    return " ".join(words).replace(" \n ", "\n")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=_mutated())
def test_mutated_3dd_never_tracebacks(text):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "m.3dd"
        path.write_text(text)
        err, out = io.StringIO(), io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            code = main(["solve", str(path), "--backend", "splu"])
        assert code in (0, 1, 2), (code, err.getvalue())
        assert "Traceback" not in err.getvalue()
        if code:
            assert err.getvalue().strip(), "a failure says why"
