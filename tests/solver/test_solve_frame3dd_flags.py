"""``fabgen solve`` as Frame3DD is run: its -i/-o flags, its spreadsheet (.csv) input, and the
``.out`` input echo of SI models (values Frame3DD's fixed formats would print as 0)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from fabgen.cli import main
from fabgen.io.frame3dd import read_3dd
from fabgen.io.frame3dd_out import read_out

DATA = Path(__file__).resolve().parents[1] / "data" / "frame3dd"
PORTAL = DATA / "portal_mixed.3dd"
LATTICE = DATA / "cuboct_cantilever_n2.3dd"  # SI: m, N, Pa


def test_frame3dd_flags_i_and_o(tmp_path, capsys):
    out = tmp_path / "portal.out"
    assert main(["solve", "-i", str(PORTAL), "-o", str(out)]) == 0
    assert read_out(out).n_load_cases == 2
    twin = tmp_path / "twin.out"
    assert main(["solve", str(PORTAL), "--out", str(twin)]) == 0
    body = lambda p: p.read_text().split("input: ", 1)[1].split("\n", 1)[1]  # noqa: E731
    assert body(out) == body(twin)


@pytest.mark.parametrize("argv, message", [
    (["-i", "a.3dd", "b.3dd"], "not allowed with"),
    ([], "one of the arguments model -i is required"),
])  # fmt: skip
def test_one_input_only(argv, message, capsys):
    assert main(["solve", *argv]) == 2
    assert message in capsys.readouterr().err


def _as_spreadsheet(text: str) -> str:
    """A .3dd as Frame3DD's .csv examples hold it: one number a cell, each comment in a quoted
    cell, every row padded to 13 cells, the title quoted."""
    lines = text.splitlines()
    rows = [f'"{lines[0]}"' + "," * 12]
    for line in lines[1:]:
        body, _, comment = line.partition("#")
        cells = body.split()
        if comment:
            cells.append(f'"#{comment.replace(chr(34), "")}"')
        rows.append(",".join(cells + [""] * max(0, 13 - len(cells))))
    return "\r\n".join(rows) + "\r\n"


def test_spreadsheet_csv_input_reads_as_the_3dd(tmp_path):
    """Frame3DD reads commas, semicolons and double quotes as blanks, so its .csv input is the
    .3dd's numbers: the same model, title and results."""
    csv = tmp_path / "portal.csv"
    csv.write_text(_as_spreadsheet(PORTAL.read_text()))
    a, b = read_3dd(csv), read_3dd(PORTAL)
    assert a.title == b.title and a.modal == b.modal and a.output == b.output
    np.testing.assert_array_equal(a.model.nodes, b.model.nodes)
    np.testing.assert_array_equal(a.model.area, b.model.area)
    for x, y in zip(a.cases, b.cases, strict=True):
        np.testing.assert_array_equal(x.point_loads, y.point_loads)
        np.testing.assert_array_equal(x.trapezoid_loads, y.trapezoid_loads)
    assert main(["solve", str(csv), "--json", str(tmp_path / "c.json")]) == 0
    assert main(["solve", str(PORTAL), "--json", str(tmp_path / "d.json")]) == 0
    got, want = (json.loads((tmp_path / n).read_text()) for n in ("c.json", "d.json"))
    assert got["load_cases"] == want["load_cases"] and got["modal"] == want["modal"]


def _si_model(tmp_path: Path) -> Path:
    """The shipped SI lattice with node 1's rigid radius 0.5 mm (0.0005 m)."""
    text = LATTICE.read_text()
    text, n = re.subn(r"(?m)^1 0 0\.0181 0\.0181 0$", "1 0 0.0181 0.0181 0.0005", text)
    assert n == 1
    path = tmp_path / "si.3dd"
    path.write_text(text)
    return path


def test_si_echo_keeps_small_values(tmp_path):
    """Frame3DD's %8.3f prints the 0.0005 m radius as 0.001 and %6.1f the 2.3e-6 m^2 area as
    0.0: fabgen's --out prints such values %.3e (values the fixed formats show keep them; E and
    G print as the 32-bit floats Frame3DD stores, as Frame3DD's echo does)."""
    model = _si_model(tmp_path)
    out = tmp_path / "si.out"
    assert main(["solve", str(model), "--out", str(out)]) == 0
    lines = out.read_text().splitlines()
    node1 = next(ln for ln in lines if ln.startswith("    1 ") and len(ln.split()) == 11)
    assert node1.split()[1:5] == ["0.000000", "0.018100", "0.018100", "5.000e-04"]
    el1 = lines[lines.index(next(ln for ln in lines if ln.startswith("  Elmnt  J1"))) + 1].split()
    assert el1[3:9] == ["2.323e-06", "2.013e-06", "2.013e-06", "7.552e-13", "4.495e-13", "4.495e-13"]
    assert el1[9:12] == ["30000001024.0", "11538461696.0", "0"]
    inp = read_3dd(model)
    for cell, value in zip(el1[3:9], (inp.model.area[0], inp.model.shear_area_y[0], inp.model.shear_area_z[0],
                                      inp.model.torsion_j[0], inp.model.inertia_y[0], inp.model.inertia_z[0])):
        assert float(cell) == pytest.approx(value, rel=1e-3)
    assert read_out(out).load_cases[0].displacements.shape == (36, 6)  # the parser still reads it


def test_si_echo_with_frame3dd_digits_is_frame3dds(tmp_path):
    """--frame3dd-digits: Frame3DD's own formats digit for digit, small values lost as Frame3DD loses them."""
    model = _si_model(tmp_path)
    out = tmp_path / "si.out"
    assert main(["solve", str(model), "--out", str(out), "--frame3dd-digits"]) == 0
    lines = out.read_text().splitlines()
    node1 = next(ln for ln in lines if ln.startswith("    1 ") and len(ln.split()) == 11)
    assert node1 == "    1       0.000000       0.018100       0.018100    0.001   1  1  1  1  1  1"
    el1 = lines[lines.index(next(ln for ln in lines if ln.startswith("  Elmnt  J1"))) + 1]
    assert el1 == "    1     1     5    0.0   0.0   0.0    0.0     0.0     0.0 30000001024.0 11538461696.0   0 " \
        "1.60e+03"
