"""Issue 10: a user's files are never lost, and every bad input is one line with exit 2.

Each test names the defect it guards. Runs use a 2-cell stub of the default wing without the
checks or pictures, so each takes a second or two.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fabgen.cli import main
from fabgen.errors import OutputError, ProblemTooLarge
from fabgen.isolated import call_isolated
from fabgen.limits import MAX_CELLS, check_size
from fabgen.spec import parse_spec
from fabgen.stages.output import STAGING_MARKER, check_output_target, staged_output

# twists its tip rib 0.05 deg: a 2-cell stub is stiff in torsion beside its tip cap's tabs, and
# 0.2 deg at the tip rib takes a torque that overloads a root-rib foot's tie (1.5 x 88 N) and the
# stringer caps
STUB = ('name = "stub"\n[wing]\nhalf_span_cells = 2\n[requirements]\n'
        'target_twist_deg = 0.05\nservo_torque_nm = 100\n')


def last_err(capsys) -> str:
    """The last line on stderr: the error, after any progress lines."""
    lines = capsys.readouterr().err.strip().splitlines()
    return lines[-1] if lines else ""


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file below ``folder`` with its bytes (the user's files, to compare before/after)."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


@pytest.fixture
def stub(tmp_path: Path) -> Path:
    spec = tmp_path / "stub.toml"
    spec.write_text(STUB)
    return spec


def generate(spec: Path, out: Path, *extra: str) -> int:
    return main(["generate", str(spec), "-o", str(out), "--no-verify", "--no-pictures", *extra])


# 1. -o DIR never deletes a folder's unrelated contents


def test_existing_folder_with_user_files_is_refused(tmp_path, stub, capsys):
    mine = tmp_path / "mywings"
    mine.mkdir()
    (mine / "thesis.docx").write_text("years of work")
    before = snapshot(tmp_path)
    assert generate(stub, mine) == 2
    err = capsys.readouterr().err
    assert "mywings" in err and "not a fabgen output" in err and "-o" in err
    assert snapshot(tmp_path) == before


def test_the_working_folder_is_refused(tmp_path, stub, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    assert generate(stub, Path(".")) == 2
    assert generate(stub, tmp_path) == 2
    assert "working folder" in capsys.readouterr().err
    assert snapshot(tmp_path) == before


def test_an_earlier_fabgen_output_is_replaced_but_not_with_a_stray_file(tmp_path, stub, capsys):
    out = tmp_path / "run"
    assert generate(stub, out) == 0
    assert generate(stub, out) == 0  # an earlier fabgen output is replaced
    (out / "parts" / "notes.txt").write_text("mine")
    before = snapshot(tmp_path)
    assert generate(stub, out) == 2
    assert "parts/notes.txt" in capsys.readouterr().err
    assert snapshot(tmp_path) == before


def test_an_empty_folder_is_used(tmp_path, stub):
    out = tmp_path / "empty"
    out.mkdir()
    assert generate(stub, out) == 0 and (out / "manifest.json").is_file()


# 2. -o naming a file or a link


def test_output_naming_a_file_or_the_spec_is_refused(tmp_path, stub, capsys):
    notes = tmp_path / "notes.txt"
    notes.write_text("mine")
    before = snapshot(tmp_path)
    assert generate(stub, notes) == 2
    assert main(["verify", str(stub), "-o", str(stub), "--no-pictures"]) == 2
    assert main(["verify", str(stub), "--json", str(stub), "-o", str(tmp_path / "v")]) == 2
    assert "is a file" in capsys.readouterr().err
    assert snapshot(tmp_path) == before
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())


def test_a_symlink_target_is_refused(tmp_path, stub, capsys):
    real = tmp_path / "real"
    assert generate(stub, real) == 0
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    before = snapshot(real)
    assert generate(stub, link) == 2
    assert "symbolic link" in capsys.readouterr().err
    assert link.is_symlink() and snapshot(real) == before


# 3. Ctrl-C reaches fabgen even when a native optimiser swallows SIGINT


def _swallows_sigint_then_returns(ready_fd: int) -> str:
    """Stands in for spyrrow: its own SIGINT handler ends the search early with a result. Says
    on ``ready_fd`` when the handler is in place; runs until stopped (60 s at most)."""
    stop = []
    signal.signal(signal.SIGINT, lambda *a: stop.append(1))
    os.write(ready_fd, b"x")
    for _ in range(6000):
        if stop:
            return "early result"
        time.sleep(0.01)
    return "full result"


def test_ctrl_c_aborts_an_isolated_call_and_its_result_is_never_used():
    """Deterministic: the Ctrl-C is sent once the child says its own handler is in place (a
    pipe, not a timer), and the child would run far longer than any scheduling delay."""
    import threading

    read_fd, write_fd = os.pipe()

    def interrupt_when_ready():
        os.read(read_fd, 1)
        os.kill(os.getpid(), signal.SIGINT)

    thread = threading.Thread(target=interrupt_when_ready, daemon=True)
    thread.start()
    try:
        start = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            call_isolated(_swallows_sigint_then_returns, write_fd)
        assert time.monotonic() - start < 50  # interrupted, not run to its end
        thread.join(10)
    finally:
        os.close(read_fd)
        os.close(write_fd)


def test_isolated_call_returns_and_raises_like_the_function():
    assert call_isolated(sorted, [3, 1, 2]) == [1, 2, 3]
    with pytest.raises(ZeroDivisionError):
        call_isolated(divmod, 1, 0)


def test_ctrl_c_in_a_stage_leaves_the_previous_output(tmp_path, stub, monkeypatch, capsys):
    out = tmp_path / "run"
    assert generate(stub, out) == 0
    before = snapshot(out)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("fabgen.stages.waterjet.nest_parts", interrupted)
    assert generate(stub, out) == 130
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run", "stub.toml"]


# 4. size limits before the heavy stages


def test_a_huge_spec_is_refused_up_front_with_its_estimate(tmp_path, capsys):
    spec = tmp_path / "huge.toml"
    spec.write_text("[wing]\nhalf_span_cells = 2000\n")
    start = time.perf_counter()
    assert main(["verify", str(spec), "-o", str(tmp_path / "v")]) == 2
    assert time.perf_counter() - start < 10  # refused before anything is built
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("size error:") and "18,000 cells" in err and "--allow-large" in err
    assert not (tmp_path / "v").exists()


def test_pitch_half_a_millimetre_on_a_20_m_chord_is_refused():
    spec = parse_spec({"wing": {"half_span_cells": 10, "chord_mm": 20000},
                       "lattice": {"pitch_mm": 0.5}, "structure": {"strut_width_mm": 0.1,
                                                                  "sheet_thickness_mm": 0.1,
                                                                  "node_radius_mm": 0.1},
                       "torque_tube": {"enabled": False}})
    with pytest.raises(ProblemTooLarge, match="400,000 cells"):
        check_size(spec)
    assert check_size(spec, allow_large=True).cells == 400_000


def test_the_default_templates_are_within_the_limits():
    from fabgen.spec import load_spec

    for t in sorted((Path(__file__).parents[1] / "templates").glob("*.toml")):
        assert check_size(load_spec(t)).cells <= MAX_CELLS, t.name


def test_half_span_in_mm_cannot_pass_the_cell_cap():
    from fabgen.errors import SpecError

    with pytest.raises(SpecError, match=r"wing.half_span_mm = 100000.*2762 cells.*<= 2000"):
        parse_spec({"wing": {"half_span_mm": 100000}})


# 5. SIGTERM / SIGHUP leave no staging folder; stale ones are cleared


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_a_killed_run_leaves_no_staging_folder(tmp_path, stub, signum):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "fabgen", "generate", str(stub), "-o", str(out),
                             "--no-pictures"], cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob(".run.tmp-*")) and proc.poll() is None \
            and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip("the run finished before the signal arrived")
    assert proc.returncode == 128 + signum, err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["stub.toml"]


def test_stale_staging_folders_of_dead_runs_are_cleared(tmp_path, stub):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    stale = tmp_path / f".run.tmp-{dead}"
    stale.mkdir()
    (stale / STAGING_MARKER).write_text(dead)
    (stale / "half.dxf").write_text("partial")
    unmarked = tmp_path / ".run.tmp-1"
    unmarked.mkdir()  # not fabgen's: no marker, kept
    assert generate(stub, tmp_path / "run") == 0
    assert not stale.exists() and unmarked.exists()


# 6. unwritable output places


def test_below_a_regular_file_is_refused_up_front(tmp_path, stub, capsys):
    (tmp_path / "afile").write_text("x")
    assert generate(stub, tmp_path / "afile" / "run") == 2
    assert "is a file" in capsys.readouterr().err


def test_a_full_disk_is_one_line_and_keeps_the_previous_output(tmp_path, stub, monkeypatch, capsys):
    out = tmp_path / "run"
    assert generate(stub, out) == 0
    before = snapshot(out)

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("fabgen.stages.output.Stage.write_text", full)
    assert generate(stub, out) == 2
    err = last_err(capsys)
    assert err.startswith("output error:") and "disk is full" in err
    assert snapshot(out) == before


def test_an_unwritable_parent_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "access", lambda *a, **k: False)  # root passes chmod; stand in
    with pytest.raises(OutputError, match="cannot write"):
        check_output_target(tmp_path / "run")


# 7. generate keeps the verify/ and sweep/ results stored under its folder


def test_generate_keeps_nested_verify_results(tmp_path, stub):
    out = tmp_path / "run"
    assert generate(stub, out) == 0
    assert main(["verify", str(stub), "-o", str(out / "verify"), "--no-pictures",
                 "--modes", "1"]) == 0
    kept = snapshot(out / "verify")
    assert generate(stub, out) == 0
    assert snapshot(out / "verify") == kept
    manifest = json.loads((out / "manifest.json").read_text())
    assert not any(f.startswith("verify/") for f in manifest["files"])


# 8 and 10. sweeps: one bad point is a row; options checked like verify's


def test_a_failing_sweep_point_is_a_row_and_the_rest_complete(tmp_path, stub, capsys):
    out = tmp_path / "sweep"
    # 80 mm passes validation but its section is too thin for a cell at the tube
    rc = main(["sweep", str(stub), "--param", "lattice.pitch_mm", "--values", "36.2", "80",
               "--jobs", "1", "-o", str(out)])
    assert rc == 1
    rows = (out / "sweep.csv").read_text().splitlines()
    assert len(rows) == 3
    assert rows[1].split(",")[-1] == "" and "too thin" in rows[2]
    assert "point 80 failed" in capsys.readouterr().err


@pytest.mark.parametrize("option", [["--jobs", "-1"], ["--jobs", "0"], ["--modes", "0"]])
def test_sweep_options_are_checked(tmp_path, stub, option, capsys):
    rc = main(["sweep", str(stub), "--param", "lattice.pitch_mm", "--values", "36.2", *option,
               "-o", str(tmp_path / "s")])
    assert rc == 2
    assert last_err(capsys).startswith("spec error: --")


def test_all_sweep_values_are_checked_before_any_point_runs(tmp_path, stub, capsys,
                                                            monkeypatch):
    """A value the wing cannot take is found before any point runs, and is a row with its
    reason (issue 27: it used to refuse the whole sweep); the others run; the sweep exits 1."""
    import fabgen.sweep as sweep

    ran = []
    real = sweep.sweep_point
    monkeypatch.setattr(sweep, "sweep_point", lambda *a, **k: ran.append(a[3]) or real(*a, **k))
    rc = main(["sweep", str(stub), "--param", "lattice.pitch_mm", "--values", "36.2", "-5",
               "--jobs", "1", "-o", str(tmp_path / "s")])
    assert rc == 1 and ran == [36.2]  # -5 never ran
    assert "point -5 failed: cannot be built: lattice.pitch_mm" in capsys.readouterr().err
    assert "cannot be built" in (tmp_path / "s" / "sweep.csv").read_text()


# 11 and 12. airfoil files and impossible combinations exit 2, naming the line or field


def _dat_spec(tmp_path: Path, rows: list[str]) -> Path:
    (tmp_path / "foil.dat").write_text("foil\n" + "\n".join(rows) + "\n")
    spec = tmp_path / "foil.toml"
    spec.write_text('[airfoil]\ndat_file = "foil.dat"\n[wing]\nhalf_span_cells = 2\n')
    return spec


def _selig(z_lower_factor: float = -1.0, swap: bool = False) -> list[str]:
    import numpy as np

    x = (1 - np.cos(np.linspace(0, np.pi, 30))) / 2
    z = 0.06 * np.sin(np.pi * x)
    pts = list(zip(x[::-1], z[::-1])) + list(zip(x[1:], z_lower_factor * z[1:]))
    if swap:  # shuffled rows: the outline crosses itself
        pts = [pts[i] for i in np.random.default_rng(0).permutation(len(pts))]
    return [f"{a:.6f} {b:.6f}" for a, b in pts]


@pytest.mark.parametrize("rows, message", [
    (_selig()[:6] + ["0.5 nan"] + _selig()[7:], "line 8: coordinates must be finite"),
    (_selig()[:6] + ["0.5 inf"] + _selig()[7:], "line 8: coordinates must be finite"),
    (_selig(z_lower_factor=1.0), "not a valid airfoil outline"),  # zero thickness
    (_selig(swap=True), "not a valid airfoil outline"),  # unsorted: the outline crosses itself
])
def test_bad_airfoil_files_exit_2_naming_the_problem(tmp_path, rows, message, capsys):
    spec = _dat_spec(tmp_path, rows)
    assert main(["verify", str(spec), "-o", str(tmp_path / "v"), "--no-pictures"]) == 2
    err = last_err(capsys)
    assert err.startswith("input error: foil.dat") and message in err


def test_a_dat_line_is_not_echoed_into_the_error(tmp_path, capsys):
    spec = _dat_spec(tmp_path, _selig()[:3] + ["secret: hunter2"] + _selig()[4:])
    assert main(["verify", str(spec), "-o", str(tmp_path / "v")]) == 2
    err = capsys.readouterr().err
    assert "line 5" in err and "hunter2" not in err


def test_kelvin_default_cell_with_the_tube_is_a_spec_error(tmp_path, capsys):
    spec = tmp_path / "k.toml"
    spec.write_text('[wing]\nhalf_span_cells = 2\n[lattice]\ncell = "kelvin"\n')
    assert main(["verify", str(spec), "-o", str(tmp_path / "v")]) == 2
    assert last_err(capsys).startswith('spec error: lattice.cell = "kelvin"')


# the misleading messages


def test_a_utf8_byte_order_mark_is_fine(tmp_path):
    from fabgen.spec import load_spec

    spec = tmp_path / "bom.toml"
    spec.write_bytes(b"\xef\xbb\xbf" + STUB.encode())
    assert load_spec(spec).name == "stub"


def test_a_file_stem_with_spaces_gives_a_usable_name(tmp_path):
    from fabgen.spec import load_spec

    spec = tmp_path / "my wing (v2).toml"
    spec.write_text("[wing]\nhalf_span_cells = 2\n")
    assert load_spec(spec).name == "my-wing-v2"


def test_a_device_file_is_not_reported_missing(tmp_path, capsys):
    assert main(["verify", "/dev/null", "-o", str(tmp_path / "v")]) == 2
    assert "not a regular file" in capsys.readouterr().err
    spec = tmp_path / "dev.toml"
    spec.write_text('[airfoil]\ndat_file = "/dev/zero"\n[wing]\nhalf_span_cells = 2\n')
    assert main(["verify", str(spec), "-o", str(tmp_path / "v")]) == 2
    assert "is not a regular file" in capsys.readouterr().err


def test_a_tiny_modulus_is_a_spec_error_not_a_missing_support(tmp_path, capsys):
    spec = tmp_path / "soft.toml"
    spec.write_text("[wing]\nhalf_span_cells = 2\n[material]\nyoungs_modulus_pa = 1\n")
    assert main(["verify", str(spec), "-o", str(tmp_path / "v")]) == 2
    assert "material.youngs_modulus_pa = 1" in capsys.readouterr().err


def test_naca_five_digit_is_answered_in_words(capsys):
    from fabgen.errors import SpecError

    with pytest.raises(SpecError) as exc:
        parse_spec({"airfoil": {"naca": "23012"}, "wing": {"half_span_cells": 2}})
    assert "4-digit" in str(exc.value) and "^" not in str(exc.value)


def test_staged_output_discards_on_error(tmp_path):
    target = tmp_path / "a" / "b"
    with pytest.raises(RuntimeError):
        with staged_output(target) as stage:
            stage.write_text("x.txt", "x")
            raise RuntimeError("stage failed")
    assert not (tmp_path / "a").exists()
