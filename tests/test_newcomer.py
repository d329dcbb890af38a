"""Issue 18: what a newcomer meets first: progress, templates, init, the stock precheck, help."""

from __future__ import annotations

import io
import json
import tomllib
from pathlib import Path

import pytest

from fabgen.cli import build_parser, main
from fabgen.progress import Progress


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_shows_on_a_terminal_with_elapsed_time_and_counts():
    out = Tty()
    say = Progress(stream=out)
    say("outlining the parts")
    say.count("sweep points", 3, 8)
    say("fillet detail", detail=True)
    lines = out.getvalue().splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("fabgen [") and " s] outlining the parts" in lines[0]
    assert lines[1].endswith("sweep points 3/8")


def test_progress_is_quiet_with_q_and_off_a_terminal_unless_asked():
    for kwargs, stream in (({"quiet": True}, Tty()), ({}, io.StringIO()),
                           ({"quiet": True, "force": True}, Tty())):
        Progress(stream=stream, **kwargs)("x")
        assert stream.getvalue() == "", kwargs
    forced = io.StringIO()
    Progress(stream=forced, force=True)("x")
    verbose = Tty()
    Progress(stream=verbose, verbose=True)("detail", detail=True)
    assert forced.getvalue() and verbose.getvalue()


def test_generate_prints_progress_when_asked_and_not_with_q(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text("[wing]\nhalf_span_cells = 2\n")
    assert main(["generate", str(spec), "-o", str(tmp_path / "a"), "--no-verify",
                 "--no-pictures", "--progress"]) == 0
    err = capsys.readouterr().err
    assert "] building the lattice" in err and "] outlining the parts" in err
    assert main(["generate", str(spec), "-o", str(tmp_path / "b"), "--no-verify",
                 "--no-pictures", "-q"]) == 0
    assert capsys.readouterr().err == ""


def test_templates_lists_and_copies_without_overwriting(tmp_path, capsys):
    assert main(["templates"]) == 0
    listed = capsys.readouterr().out
    for name in ("dmw-2017", "dat-naca4415", "naca2412-p30", "madcat-2019-scale"):
        assert name in listed
    assert main(["templates", "dat-naca4415", "--to", str(tmp_path)]) == 0
    copied = tmp_path / "dat-naca4415.toml"
    dat = tmp_path / tomllib.loads(copied.read_text())["airfoil"]["dat_file"]
    assert copied.is_file() and dat.is_file()
    copied.write_text("# mine\n" + copied.read_text())
    mine = copied.read_bytes()
    assert main(["templates", "dat-naca4415", "--to", str(tmp_path)]) == 2
    assert copied.read_bytes() == mine
    assert main(["templates", "nope"]) == 2


def test_the_templates_ship_inside_the_package():
    from fabgen.templates import TEMPLATE_DIR, template_paths

    assert TEMPLATE_DIR.parent.name == "fabgen"
    assert len(template_paths()) >= 4


def test_init_writes_a_commented_spec_that_generates_clean(tmp_path, capsys):
    spec = tmp_path / "wing.toml"
    assert main(["init", str(spec)]) == 0
    text = spec.read_text()
    assert text.count("\n# ") > 50 and "[structure]" in text and "strut_width_mm" in text
    assert main(["init", str(spec)]) == 2  # never overwritten
    # the starter less most of its span: the same parts, joints, fit and review, in a fifth of
    # the time (its physics at full span: the slow test below; a 3-cell wing twisted 10 deg
    # breaks, as it should)
    short = tmp_path / "short.toml"
    short.write_text(text.replace("half_span_cells = 22", "half_span_cells = 3"))
    assert "half_span_cells = 3" in short.read_text()
    assert main(["generate", str(short), "-o", str(tmp_path / "out"), "--no-pictures",
                 "--no-verify"]) == 0


@pytest.mark.slow
def test_the_full_starter_spec_generates_and_verifies_clean(tmp_path):
    spec = tmp_path / "wing.toml"
    assert main(["init", str(spec), "-q"]) == 0
    assert main(["generate", str(spec), "-o", str(tmp_path / "out"), "--no-pictures"]) == 0


def test_a_part_too_long_for_the_sheet_is_caught_by_verify_with_a_suggestion(tmp_path, capsys):
    spec = tmp_path / "newbie.toml"
    spec.write_text('[airfoil]\nnaca = "4412"\n[wing]\nchord_mm = 400\nhalf_span_mm = 600\n'
                    "[lattice]\npitch_mm = 40\n[torque_tube]\nenabled = false\n"
                    "[machine]\nsheet_width_mm = 600\nsheet_length_mm = 600\n")
    assert main(["verify", str(spec), "-o", str(tmp_path / "v"), "--no-pictures"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("spec error: machine.sheet_length_mm")
    assert "fits it in no orientation" in err and "longest half span that fits is 14 cells" in err
    assert not (tmp_path / "v").exists()


def test_spec_json_holds_the_values_used(generated):
    out = generated("dmw-2017").output_dir
    data = json.loads((out / "spec.json").read_text())
    assert data["wing"]["half_span_cells"] == 22
    assert data["wing"]["half_span_mm"] == pytest.approx(22 * 36.2)
    assert data["lattice"]["surface_inset_mm"] == pytest.approx(0.127 + 1.524 / 2)
    assert data["material"]["shear_modulus_pa"] == pytest.approx(27e9 / 2.6)


def test_help_has_no_markup():
    parser = build_parser()
    subs = next(a for a in parser._actions if a.dest == "command").choices
    for name, sub in subs.items():
        text = sub.format_help()
        assert "``" not in text and ":func:" not in text, name


def test_sweep_csv_is_headed_by_the_parameter():
    from fabgen.stages.sweep import rows_csv

    text = rows_csv([{"value": 36.2, "passed": True}], ["lattice.pitch_mm"])
    assert text.splitlines()[0].startswith("lattice.pitch_mm,")
    assert text.splitlines()[1].startswith("36.2,")


def test_the_readme_spec_table_is_the_one_the_code_generates():
    """Every field row of `python -m fabgen.spec` is in README.md, so the table a newcomer
    writes a spec from never lags the code (it lacked 24 fields once)."""
    import subprocess
    import sys

    table = subprocess.run([sys.executable, "-m", "fabgen.spec"], capture_output=True,
                           text=True, check=True).stdout
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    missing = [row for row in table.splitlines() if row.startswith("|") and row not in readme]
    assert missing == [], f"README.md lacks {len(missing)} rows; regenerate: python -m fabgen.spec"
