"""``fabgen verify`` end to end: exit codes, files, and wing.3dd re-solved from the file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fabgen.analysis.modes import DOMINANT_SHARE
from fabgen.cli import main

ROOT = Path(__file__).resolve().parents[1]
TEMPLATE = ROOT / "templates" / "dmw-2017.toml"


def _spec(tmp_path: Path, **replace: str) -> Path:
    text = TEMPLATE.read_text()
    for key, value in replace.items():
        lines = [ln for ln in text.splitlines() if not ln.startswith(f"{key} =")]
        i = lines.index("[requirements]")
        lines.insert(i + 1, f"{key} = {value}")
        text = "\n".join(lines) + "\n"
    p = tmp_path / "wing.toml"
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def verified(generated):
    """(exit code, output folder, verify.json) of the shared generate run of the template."""
    result = generated("dmw-2017")
    out = result.output_dir
    return (0 if result.checked.verify.passed else 1), out, json.loads((out / "verify.json").read_text())


def test_verify_passes_and_writes_its_files(verified, capsys):
    rc, out, data = verified
    assert rc == 0
    for name in ("verify.json", "verify.md", "wing.3dd", "wing-torsion.3dd", "wing-bend.3dd",
                 "preview/verify-bending.png",
                 "preview/verify-mode-1.png"):
        assert (out / name).is_file(), name
    assert json.loads((out / "verify.json").read_text()) == data
    mass = data["mass"]
    for key in ("struts_g", "caps_g", "outlines_g", "joints_g", "lattice_g"):
        assert key in mass
    # verify cuts the parts too: the outlines hold every strut and cap, and their breakdown adds up
    assert mass["outlines_g"] >= (1 - mass["outline_tolerance"]) * (mass["struts_g"] + mass["caps_g"])
    assert mass["outlines_g"] == pytest.approx(sum(mass["outlines_by_part_g"].values()), rel=1e-5)
    assert mass["joints_g"] == pytest.approx(
        mass["outlines_g"] - mass["struts_g"] - mass["caps_g"], abs=1e-3)
    assert mass["lattice_g"] == mass["outlines_g"]
    for key in ("flexural_modulus_pa", "force_n", "deflection_m"):
        assert data["bending"][key] is not None
    assert data["torsion"]["spring_constant_nm_per_rad"] > 0
    assert set(data["axial"]) >= {"lattice_n_per_m", "tube_n_per_m", "wing_n_per_m"}
    assert len(data["modes"]) == 6
    # default fixture (root rib clamped, the tip cap on its tabs): torsion first (the cap
    # holds the lattice only at the stringers' last feet, on the mid-plane), then bending, then
    # in-plane bending
    kinds = [m["kind"] for m in data["modes"][:3]]
    assert kinds[0] in ("torsion", "coupled") and kinds[1] == "bending"
    assert kinds[2] == "in-plane bending"
    assert data["modes"][0]["shares"]["torsion"] > 0.4
    for m in data["modes"]:  # each kind is the dominant share, or coupled when none dominates
        top = max(m["shares"], key=m["shares"].get)
        assert m["kind"] == top or (m["kind"] == "coupled"
                                    and m["shares"][top] < DOMINANT_SHARE)
    assert all({"name", "value", "limit", "passed"} <= set(r) for r in data["requirements"])
    assert 90 < data["mass"]["struts_g"] < 120


def test_failed_requirement_exits_1(tmp_path, capsys):
    spec = _spec(tmp_path, min_first_frequency_hz="1e5")
    spec.write_text(spec.read_text().replace("half_span_cells = 22", "half_span_cells = 4"))
    rc = main(["verify", str(spec), "-o", str(tmp_path / "out"), "--no-pictures",
               "--json", str(tmp_path / "v.json")])
    assert rc == 1
    captured = capsys.readouterr()
    assert "FAIL" in captured.out and "first natural frequency" in captured.err
    data = json.loads((tmp_path / "v.json").read_text())
    assert data == json.loads((tmp_path / "out" / "verify.json").read_text())
    assert not data["passed"] and (tmp_path / "out" / "manifest.json").is_file()


def test_bad_spec_exits_2(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(TEMPLATE.read_text().replace("strut_width_mm = 1.524", "strut_width_mm = -1"))
    assert main(["verify", str(p), "-o", str(tmp_path / "out")]) == 2


def test_wing_3dd_read_back_gives_the_same_results(verified, generated):
    """The .3dd files are the as-built frame in the contact state they name, with each
    connection that holds its translations merged into a node (Frame3DD has no springs and no
    end releases): read back, they solve as that exported model does, to round-off, and within
    a few per cent of the as-built figures (the merged pins' rotations are held there)."""
    from fabgen.analysis.connections import frame3dd_case
    from fabgen.io.frame3dd import read_3dd
    from fabgen.solver import solve_modal, solve_static

    _, out, data = verified
    result = generated("dmw-2017").checked.verify
    by = {c.name: c for c in result.bench.cases}

    def same(file, names, model, state):
        read, cases, modal, title, *_ = read_3dd(out / file)
        exported, loads, note = frame3dd_case(model, result.frame, state,
                                              [by[n].load for n in names])
        assert note and "converged for the" in (out / file).read_text().splitlines()[0]
        assert read.n_nodes == exported.n_nodes < model.n_nodes
        for res, ref in zip(solve_static(read, cases), solve_static(exported, loads), strict=True):
            assert np.allclose(res.displacements, ref.displacements, rtol=1e-9,
                               atol=1e-12 * np.abs(ref.displacements).max())
        return read, modal

    model, modal = same("wing.3dd", ("drive", "axial"), result.modal_model,
                        result.modal_contacts)
    assert modal.n_modes == 6
    freqs = solve_modal(model, modal.n_modes).frequencies_hz
    built = np.array([m["frequency_hz"] for m in data["modes"]])
    # torsion and bending: the tip cap's pinned tabs and the crossings' open seats held in the
    # file make torsion 6 % stiffer, in-plane bending 16 %
    assert np.allclose(freqs[:2], built[:2], rtol=0.07)
    assert np.all(freqs >= built * 0.99) and np.all(freqs <= built * 1.2)  # held pins: stiffer
    same("wing-torsion.3dd", ("torsion",), by["torsion"].model, by["torsion"].contacts)
    same("wing-bend.3dd", ("bending",), by["bending"].model, by["bending"].contacts)


def test_fabgen_solve_reads_wing_3dd(verified, tmp_path, capsys):
    pytest.importorskip("fabgen.commands.solve", reason="fabgen solve (issue 4) not merged yet")
    _, out, data = verified
    assert main(["solve", str(out / "wing.3dd"), "--json", str(tmp_path / "s.json")]) in (0, None)
    solved = json.loads((tmp_path / "s.json").read_text())
    assert solved["modal"]["frequencies_hz"][:2] == pytest.approx(  # the merged pins: see above
        [m["frequency_hz"] for m in data["modes"]][:2], rel=0.07)
    assert main(["solve", str(out / "wing-torsion.3dd"), "--json", str(tmp_path / "t.json")]) in (0, None)
    d = json.loads((tmp_path / "t.json").read_text())["load_cases"][0]["displacements"]
    te = np.argmax(np.asarray(d)[:, 2])  # the loaded trailing-edge node moves most
    # the open seats held in the file: 5 % stiffer than as built
    assert np.asarray(d)[te, 2] == pytest.approx(data["torsion"]["deflection_m"], rel=0.07)
