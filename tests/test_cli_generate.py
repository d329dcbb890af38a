"""`fabgen generate` end to end: outputs, reproducibility, atomicity, exit codes."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fabgen import __version__
from fabgen.cli import main
from fabgen.joints import JointKind

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "templates" / "dmw-2017.toml"


def small_spec(tmp_path: Path, **wing) -> Path:
    p = tmp_path / "small.toml"
    extra = "".join(f"{k} = {v}\n" for k, v in wing.items())
    # a 3-cell stub cannot twist 10 deg (too stiff for the servo, its struts over their
    # allowables): it twists 0.2 deg with a bigger servo
    p.write_text(f'name = "small"\n[wing]\nhalf_span_cells = 3\n{extra}'
                 '[requirements]\ntarget_twist_deg = 0.2\nservo_torque_nm = 100\n')
    return p


def test_version(capsys):
    assert main(["--version"]) == 0
    assert __version__ in capsys.readouterr().out


def test_generate_writes_lattice_preview_and_manifest(generated, tmp_path):
    from fabgen.commands.generate import summary_rows

    result = generated("dmw-2017")
    out = result.output_dir
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["fabgen_version"] == __version__
    assert {"lattice.json", "preview/lattice.png", "spec.json"} <= set(manifest["files"])
    # a joint's picture where the wing has one: the paper's cells hold no snap-fit at 0.4 %
    assert ("preview/joints/snap-fit.png" in manifest["files"]) == bool(
        len(result.checked.catalog.joints.of_kind(JointKind.SNAP_FIT)))
    assert sorted(manifest["files"]) == sorted(f for f in result.files if f != "manifest.json")
    lattice = json.loads((out / "lattice.json").read_text())
    assert len(lattice["struts"]) == len(lattice["strut_family"]) > 0
    assert dict(summary_rows(result))["nodes / struts"] == "444 / 1144"
    text = "".join(p.read_text(errors="ignore") for p in out.rglob("*.json"))
    assert str(out.parent) not in text  # no absolute paths in outputs


def test_default_output_folder_is_out_name(tmp_path, monkeypatch, capsys):
    spec = small_spec(tmp_path)
    monkeypatch.chdir(tmp_path)
    assert main(["generate", str(spec), "--no-verify", "--no-pictures"]) == 0
    assert (tmp_path / "out" / "small" / "manifest.json").is_file()
    assert "nodes / struts" in capsys.readouterr().out


def _manifest_diff(a_dir: Path, b_dir: Path) -> list[str]:
    a, b = (json.loads((d / "manifest.json").read_text()) for d in (a_dir, b_dir))
    return sorted(k for k in a["files"].keys() | b["files"].keys()
                  if a["files"].get(k) != b["files"].get(k))


def _start_generate(spec: Path, out: Path, seed: str, cwd: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONHASHSEED": seed}
    return subprocess.Popen([sys.executable, "-m", "fabgen", "generate", str(spec), "-o", str(out)],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            cwd=cwd)


def _finished(proc: subprocess.Popen, out: Path) -> None:
    _, err = proc.communicate(timeout=600)
    assert proc.returncode in (0, 1), err  # 1: a requirement fails; files still written
    assert (out / "manifest.json").is_file(), err


def _generate_in_subprocess(spec: Path, out: Path, seed: str, cwd: Path) -> None:
    _finished(_start_generate(spec, out, seed, cwd), out)


def test_two_processes_write_byte_identical_files(tmp_path):
    """Two processes, two hash seeds, two folders: the same manifest (every file's sha256,
    pictures, review page, 3-D model and skin included), on a 2-cell cut of the paper's wing."""
    from conftest import short_template

    spec = short_template("dmw-2017", tmp_path, cells=2)
    runs = [(_start_generate(spec, tmp_path / f"run{k}", seed, tmp_path), tmp_path / f"run{k}")
            for k, seed in enumerate(("1", "12345"))]  # side by side: the same bytes regardless
    for proc, out in runs:
        _finished(proc, out)
    assert _manifest_diff(tmp_path / "run0", tmp_path / "run1") == []
    assert (tmp_path / "run0" / "manifest.json").read_bytes() \
        == (tmp_path / "run1" / "manifest.json").read_bytes()


@pytest.mark.slow
def test_rerun_of_the_default_template_is_byte_identical(generated, tmp_path):
    """The whole paper's wing in another process: the same manifest as the shared run."""
    shared = generated("dmw-2017").output_dir
    _generate_in_subprocess(DEFAULT, tmp_path / "again", "12345", tmp_path)
    assert _manifest_diff(shared, tmp_path / "again") == []


def test_failed_run_leaves_previous_output_intact(tmp_path, capsys):
    out = tmp_path / "run"
    spec = small_spec(tmp_path)
    assert main(["generate", str(spec), "-o", str(out), "--no-verify", "--no-pictures"]) == 0
    before = (out / "manifest.json").read_bytes()
    # a spec that validates but cannot be built (section too thin for the pitch)
    bad = tmp_path / "thin.toml"
    bad.write_text('[wing]\nhalf_span_cells = 2\nchord_mm = 100\n[lattice]\npitch_mm = 30\n'
                   '[torque_tube]\nenabled = false\n')
    assert main(["generate", str(bad), "-o", str(out)]) == 2
    assert (out / "manifest.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []
    # and nothing is created where there was nothing
    fresh = tmp_path / "a" / "b"
    assert main(["generate", str(bad), "-o", str(fresh)]) == 2
    assert not (tmp_path / "a").exists()


def test_bad_spec_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[wing]\nhalf_span_cells = 3\n[lattice]\npitch_mm = -3\n")
    proc = subprocess.run([sys.executable, "-m", "fabgen", "generate", str(bad)],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "spec error: lattice.pitch_mm = -3: must be > 0 mm"
    assert not (tmp_path / "out").exists()


def test_usage_errors_exit_2(capsys):
    assert main([]) == 2
    assert main(["generate"]) == 2


def test_generate_exits_1_on_a_failed_requirement_and_still_writes(tmp_path, capsys):
    spec = small_spec(tmp_path)
    spec.write_text(spec.read_text() + "min_first_frequency_hz = 1e6\n")
    out = tmp_path / "run"
    assert main(["generate", str(spec), "-o", str(out), "--no-pictures"]) == 1
    assert (out / "verify.json").is_file() and (out / "manifest.json").is_file()
    assert "first natural frequency" in capsys.readouterr().err


@pytest.mark.parametrize("variant", [
    {"airfoil": {"naca": "0009"}, "lattice": {"pitch_mm": 25},
     "structure": {"strut_width_mm": 1.0, "sheet_thickness_mm": 1.0},
     "torque_tube": {"outer_diameter_mm": 6.0}},
    {"airfoil": {"naca": "4415"}, "wing": {"chord_mm": 400}, "lattice": {"pitch_mm": 30},
     "structure": {"strut_width_mm": 2.0, "sheet_thickness_mm": 2.0},
     "torque_tube": {"enabled": False}},
])
def test_generate_cuts_parts_for_other_sections_and_struts(tmp_path, variant):
    """Off-default sections, pitches and strut sizes still make parts and checks (a grid of 144
    such variants ran clean by hand; these two are its corners)."""
    import tomllib

    data = tomllib.loads(DEFAULT.read_text())
    data["wing"]["half_span_cells"] = 2
    for section, values in variant.items():
        data.setdefault(section, {}).update(values)
    lines = []
    for key, value in data.items():
        if not isinstance(value, dict):
            lines.append(f"{key} = {json.dumps(value)}")
    for section, table in data.items():
        if isinstance(table, dict):
            lines.append(f"[{section}]")
            lines += [f"{k} = {str(v).lower() if isinstance(v, bool) else json.dumps(v)}"
                      for k, v in table.items()]
    spec = tmp_path / "variant.toml"
    spec.write_text("\n".join(lines) + "\n")
    out = tmp_path / "run"
    assert main(["generate", str(spec), "-o", str(out), "--no-pictures"]) in (0, 1)
    assert list((out / "parts").glob("*.dxf")) and (out / "verify.json").is_file()
