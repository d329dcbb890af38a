"""Issue 28: one output-file rule for every option, reruns that replace only what fabgen wrote,
strings escaped for where they go, inputs that cannot block. Each test failed before the change.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
from pathlib import Path

import pytest

from fabgen.cli import main
from fabgen.stages.output import TEMP_MARK, spreadsheet_safe, write_output_file

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "tests" / "data" / "frame3dd" / "cuboct_cantilever_n2.3dd"
STUB = ('name = "stub"\n[wing]\nhalf_span_cells = 2\n[requirements]\n'
        'target_twist_deg = 0.2\nservo_torque_nm = 100\n')


@pytest.fixture
def model(tmp_path: Path) -> Path:
    if not MODEL.is_file():
        pytest.skip(f"{MODEL} missing")
    dst = tmp_path / "model.3dd"
    shutil.copy(MODEL, dst)
    return dst


def _err(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    return lines[-1] if lines else ""


# 1. one output-file rule: never an input, never through a link, never onto a FIFO or a device


@pytest.mark.parametrize("option", ["--json", "--out"])
def test_solve_never_overwrites_its_own_model(model, option, capsys):
    before = model.read_bytes()
    assert main(["solve", str(model), option, str(model)]) == 2
    assert "is an input of this command" in _err(capsys)
    assert model.read_bytes() == before
    # the same file by another name (a hard link) is still the model
    twin = model.parent / "twin.json"
    os.link(model, twin)
    assert main(["solve", str(model), option, str(twin)]) == 2
    assert model.read_bytes() == before


@pytest.mark.parametrize("option", ["--json", "--out"])
def test_solve_never_writes_through_a_link(model, option, tmp_path, capsys):
    victim = tmp_path / "precious.txt"
    victim.write_text("keep me")
    link = tmp_path / "out.json"
    link.symlink_to(victim)
    assert main(["solve", str(model), option, str(link)]) == 2
    assert "symbolic link" in _err(capsys) and victim.read_text() == "keep me"
    dangling = tmp_path / "dangling.json"
    dangling.symlink_to(tmp_path / "nowhere")
    assert main(["solve", str(model), option, str(dangling)]) == 2
    assert not (tmp_path / "nowhere").exists()


def test_fifos_are_refused_never_waited_on(model, tmp_path, capsys):
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    assert main(["solve", str(model), "--json", str(fifo)]) == 2  # would block if opened
    assert "not a regular file" in _err(capsys)
    spec = tmp_path / "stub.toml"
    spec.write_text(STUB)
    assert main(["verify", str(spec), "--json", str(fifo), "-o", str(tmp_path / "v")]) == 2
    assert main(["solve", str(fifo)]) == 2  # a FIFO model
    dxf = tmp_path / "drawing.dxf"
    os.mkfifo(dxf)
    assert main(["review", str(dxf)]) == 2
    assert "not a regular file" in _err(capsys)
    # a FIFO named .dxf inside a folder is not a drawing: passed over, never opened
    assert main(["review", str(tmp_path)]) in (0, 2)


def test_a_dash_is_standard_output(model, capsys):
    assert main(["solve", str(model), "--json", "-"]) == 0
    out = capsys.readouterr().out
    assert json.loads(out)["load_cases"]  # only the JSON on stdout: the summary went to stderr
    assert not (model.parent / "-").exists()


def test_a_full_disk_leaves_the_old_file_whole(tmp_path, monkeypatch):
    target = tmp_path / "result.json"
    target.write_text("the old result")
    real_write = os.write

    def full(fd, data):
        real_write(fd, bytes(data[: len(data) // 2]))
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "write", full)
    with pytest.raises(OSError, match="disk is full|No space"):
        write_output_file(target, "x" * 10_000)
    monkeypatch.undo()
    assert target.read_text() == "the old result"
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]  # no temporary file left
    assert TEMP_MARK  # the marker the temporary files carry


# 2. a rerun replaces only what fabgen wrote


def _generate(spec: Path, out: Path) -> int:
    return main(["generate", str(spec), "-o", str(out), "--no-verify", "--no-pictures", "-q"])


@pytest.fixture(scope="module")
def _made(tmp_path_factory) -> Path:
    """One stub output for the module (generating takes seconds; copying it, milliseconds)."""
    folder = tmp_path_factory.mktemp("made")
    spec = folder / "stub.toml"
    spec.write_text(STUB)
    assert _generate(spec, folder / "run") == 0
    return folder / "run"


@pytest.fixture
def made(_made, tmp_path) -> tuple[Path, Path]:
    """(the spec, a fresh copy of the stub's output) in this test's folder."""
    spec = tmp_path / "stub.toml"
    spec.write_text(STUB)
    out = tmp_path / "run"
    shutil.copytree(_made, out)
    return spec, out


def test_a_rerun_keeps_a_file_the_user_changed(tmp_path, capsys, made):
    spec, out = made
    dxf = sorted((out / "parts").glob("*.dxf"))[0]
    dxf.write_bytes(dxf.read_bytes().replace(b"CUT_OUTER", b"CUT_OUTER", 1) + b"999\nmine\n")
    edited = dxf.read_bytes()
    bom = out / "bom.csv"
    bom.write_text(bom.read_text() + "my note\n")
    assert _generate(spec, out) == 2
    err = _err(capsys)
    assert "changed since fabgen wrote it" in err
    assert dxf.read_bytes() == edited and bom.read_text().endswith("my note\n")


def test_the_review_page_never_replaces_what_it_reviews(tmp_path, capsys, made):
    spec, out = made
    before = sorted(p.relative_to(out).as_posix() for p in out.rglob("*"))
    assert main(["review", str(out), "--page", str(out)]) == 2
    assert "holds what is being reviewed" in _err(capsys)
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == before


def test_stale_staging_is_found_whatever_the_name_holds(tmp_path):
    """Glob characters in the output's name: its own stale staging folder is cleared, another
    output's is not."""
    from fabgen.stages.output import STAGING_MARKER, remove_stale_staging

    dead = "999999"
    mine = tmp_path / f".run[1].tmp-{dead}"
    other = tmp_path / f".run1.tmp-{dead}"
    for folder in (mine, other):
        folder.mkdir()
        (folder / STAGING_MARKER).write_text(dead)
    removed = remove_stale_staging(tmp_path, "run[1]")
    assert removed == [mine] and not mine.exists() and other.exists()


# 3. every string escaped for where it goes


def test_file_names_cannot_run_a_script_in_the_review_page(tmp_path):
    from fabgen.stages.review_page import _esc, _picture_name

    name = "parts/a' onerror='alert(1).dxf"
    pic = _picture_name(name, None)
    assert "'" not in pic and " " not in pic and pic.startswith("files/")
    assert _picture_name("parts/a b.dxf", None) != _picture_name("parts/a_b.dxf", None)
    assert "'" not in _esc(name) and "&#x27;" in _esc(name)
    assert _esc(os.fsdecode(b"bad\xff.dxf")) == "bad\ufffd.dxf"  # non-UTF-8 bytes


def test_spreadsheet_formulas_are_neutralised_in_csv():
    assert spreadsheet_safe("=HYPERLINK(\"x\")") == "'=HYPERLINK(\"x\")"
    assert spreadsheet_safe("+1+1") == "'+1+1" and spreadsheet_safe("@SUM(A1)") == "'@SUM(A1)"
    assert spreadsheet_safe("-1.5") == "-1.5" and spreadsheet_safe("-") == "'-"
    assert spreadsheet_safe(3) == 3 and spreadsheet_safe("CFRP") == "CFRP"


def test_spec_text_reaches_the_bom_as_text(tmp_path):
    import csv

    spec = tmp_path / "stub.toml"
    spec.write_text(STUB + '[material]\nname = "=cmd|\' /C calc\'!A0"\n')
    out = tmp_path / "run"
    assert _generate(spec, out) == 0
    rows = list(csv.reader((out / "bom.csv").read_text().splitlines()))
    materials = {r[4] for r in rows[1:] if r[0] == "part" and r[3] == "waterjet"}
    assert materials == {"'=cmd|' /C calc'!A0"}


# 4. one line, never a traceback


def test_inputs_that_deserve_one_line(tmp_path, capsys):
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 900 + "]" * 900 + "\n")
    assert main(["verify", str(deep)]) == 2
    assert "nested too deep" in _err(capsys)
    spec = tmp_path / "stub.toml"
    spec.write_text(STUB)
    assert main(["verify", str(spec), "--modes", "100000"]) == 2
    assert "--modes = 100000: must be 1 .. 50" in _err(capsys)
    long = tmp_path / ("x" * 300)
    assert main(["generate", str(spec), "-o", str(long), "--no-verify", "--no-pictures"]) == 2
    assert "at most 220 bytes" in _err(capsys)
    assert main(["solve", str(MODEL), "--json", str(tmp_path / ("y" * 300))]) == 2
    assert "at most 220 bytes" in _err(capsys)
    assert main(["init", str(tmp_path / "q.toml"), "--name", 'my "wing"']) == 2
    assert _err(capsys).startswith("spec error: name = 'my \"wing\"'")


def test_a_part_outline_touching_itself_is_measured_not_a_crash(tmp_path, capsys):
    """structure.strut_width_mm = 1.26 (in range) made an outline GEOS calls invalid; the
    fit check's seat measure took it down with a TopologyException."""
    spec = tmp_path / "w.toml"
    spec.write_text('name = "w"\n[wing]\nhalf_span_cells = 3\n[structure]\nstrut_width_mm = 1.26\n')
    rc = main(["generate", str(spec), "-o", str(tmp_path / "o"), "--no-verify", "--no-pictures"])
    assert rc in (0, 1)
    assert "Traceback" not in capsys.readouterr().err


def test_a_dead_runs_leftovers_inside_an_output_do_not_block_the_next_run(tmp_path, made):
    """A SIGKILLed verify inside a generate output leaves its staging folder there (and a
    --json write its temporary file): fabgen's own, so the next generate replaces the output."""
    import subprocess
    import sys

    from fabgen.stages.output import STAGING_MARKER

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    spec, out = made
    staging = out / f".verify.tmp-{dead}"
    staging.mkdir()
    (staging / STAGING_MARKER).write_text(dead)
    (out / f".v.json{TEMP_MARK}{dead}").write_text("{")
    mine = out / f".notes.tmp-{dead}"  # no marker: not fabgen's
    assert _generate(spec, out) == 0
    assert not staging.exists()
    mine.mkdir()
    assert _generate(spec, out) == 2 and mine.exists()


def test_a_closed_pipe_ends_quietly(made):
    import subprocess
    import sys

    _, out = made
    proc = subprocess.Popen([sys.executable, "-m", "fabgen", "review", str(out), "--all"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=out.parent)
    proc.stdout.readline()
    proc.stdout.close()  # `| head -1`
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) in (0, 141) and "Traceback" not in err
    assert "BrokenPipeError" not in err


def test_a_dat_title_with_dollars_is_text_in_the_lattice_picture(tmp_path):
    dat = ROOT / "fabgen" / "templates" / "airfoils" / "naca4415-selig.dat"
    lines = dat.read_text().splitlines()
    lines[0] = "NACA $4415$ $\\frac{1"  # unbalanced mathtext made matplotlib raise
    (tmp_path / "d.dat").write_text("\n".join(lines) + "\n")
    spec = tmp_path / "d.toml"
    spec.write_text('name = "d"\n[airfoil]\ndat_file = "d.dat"\n[wing]\nchord_mm = 250\n'
                    'half_span_cells = 2\n[torque_tube]\nenabled = false\n')
    from fabgen.pipeline import wing_from_spec
    from fabgen.spec import load_spec
    from fabgen.stages.pictures import lattice_preview

    lattice_preview(tmp_path / "lattice.png", wing_from_spec(load_spec(spec)))
    assert (tmp_path / "lattice.png").stat().st_size > 1000


def test_nan_rules_in_a_reviewed_spec_json_do_not_switch_checks_off(tmp_path, capsys, made):
    spec, out = made
    data = json.loads((out / "spec.json").read_text())
    data["machine"]["kerf_mm"] = float("nan")
    (out / "spec.json").write_text(json.dumps(data))
    assert main(["review", str(out)]) == 2
    assert "spec.json" in _err(capsys)


def test_a_parts_json_not_as_fabgen_writes_it_is_a_finding(tmp_path, capsys, made):
    spec, out = made
    parts = json.loads((out / "parts.json").read_text())
    parts["types"] = [{"id": t["id"]} for t in parts["types"]]  # keys missing
    (out / "parts.json").write_text(json.dumps(parts))
    assert main(["review", str(out)]) == 1
    assert "consistency.parts-json" in capsys.readouterr().out


def test_templates_to_writes_all_or_nothing(tmp_path, monkeypatch):
    from fabgen import templates

    real = Path.read_bytes
    calls = []

    def second_fails(self):
        calls.append(self)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(self)

    monkeypatch.setattr(Path, "read_bytes", second_fails)
    with pytest.raises(OSError):
        templates.copy_template("dat-naca4415", tmp_path / "here")
    monkeypatch.undo()
    assert not any((tmp_path / "here").rglob("*"))  # the spec written first went again


def test_a_leftover_old_folder_does_not_fail_the_swap(tmp_path, made):
    """A dead run of the same PID left ``.NAME.old-PID``: the rename of the previous output onto
    it failed after the whole run."""
    spec, out = made
    left = tmp_path / f".run.old-{os.getpid()}"
    left.mkdir()
    (left / "x").write_text("old")
    assert _generate(spec, out) == 0
    assert (left / "x").read_text() == "old"




def test_ctrl_c_during_the_swap_waits_for_it_and_says_so(tmp_path, monkeypatch, capsys, made):
    """A Ctrl-C in the last moment replaced the output and still said "nothing was replaced"."""
    import signal

    import fabgen.stages.output as output

    spec, out = made
    real = output._replace

    def interrupted_swap(target, tmp):
        os.kill(os.getpid(), signal.SIGINT)  # arrives mid-swap: held until the swap is done
        real(target, tmp)

    monkeypatch.setattr(output, "_replace", interrupted_swap)
    (out / "bom.csv").unlink()  # the old output lacks a file the new one has
    manifest = json.loads((out / "manifest.json").read_text())
    del manifest["files"]["bom.csv"]
    (out / "manifest.json").write_text(json.dumps(manifest))
    assert _generate(spec, out) == 130
    err = _err(capsys)
    assert "had been written in full" in err and str(out) in err
    assert (out / "bom.csv").is_file()  # the new output, whole
    assert not list(tmp_path.glob(".run.*"))


def test_a_verify_running_inside_an_output_survives_its_replace(tmp_path, made):
    """``verify -o OUT/verify`` while ``generate`` replaces OUT: the generate failed after all its
    work (the verify's staging folder counted as a stranger's). Its staging folder now moves
    across the replace, so both runs finish."""
    import subprocess
    import sys

    from fabgen.stages.output import STAGING_MARKER

    spec, out = made
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        staging = out / f".verify.tmp-{sleeper.pid}"
        staging.mkdir()
        (staging / STAGING_MARKER).write_text(f"{sleeper.pid}\n")
        (staging / "verify.json").write_text("{}")
        assert _generate(spec, out) == 0
        assert (staging / "verify.json").read_text() == "{}"  # the same place, the new output
    finally:
        sleeper.kill()
        sleeper.wait()


def test_a_full_standard_output_is_one_line(model):
    import subprocess
    import sys

    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full here")
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "fabgen", "solve", str(model), "--json", "-"],
                              stdout=full, stderr=subprocess.PIPE, text=True, timeout=60)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "standard output: No space left on device" in proc.stderr


def test_hostile_output_names_follow_the_rule(tmp_path):
    """Generated names (quotes, glob characters, spaces, non-UTF-8 bytes, 300 bytes) and what
    may already be there (nothing, a file, a folder, a link, a FIFO): solve --json ends 0 or 2,
    writes only that name, and touches nothing else (hypothesis, derandomised)."""
    pytest.importorskip("hypothesis")
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    if not MODEL.is_file():
        pytest.skip(f"{MODEL} missing")
    alphabet = st.sampled_from(list("ab'\" *?[]{}$;&|<>-=@\n") + ["\udcff", "é"])
    names = st.one_of(st.text(alphabet, min_size=1, max_size=12), st.just("x" * 300))
    there = st.sampled_from(["nothing", "file", "folder", "link", "fifo"])
    count = [0]

    @settings(max_examples=30, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(names, there)
    def check(name, what):
        import os

        count[0] += 1
        if name in (".", "..") or "/" in name or "\x00" in name:
            return
        folder = tmp_path / f"case{count[0]}"
        folder.mkdir()
        victim = folder / "victim.txt"
        victim.write_text("keep")
        target = folder / name
        try:
            if what == "file":
                target.write_text("old")
            elif what == "folder":
                target.mkdir()
            elif what == "link":
                target.symlink_to(victim)
            elif what == "fifo":
                os.mkfifo(target)
        except OSError:
            return  # the file system refuses the name itself
        rc = main(["solve", str(MODEL), "--json", str(target)])
        assert rc in (0, 2)
        assert victim.read_text() == "keep"
        if rc == 0:
            assert what in ("nothing", "file") and json.loads(target.read_text())["load_cases"]
        left = sorted(p.name for p in folder.iterdir())
        assert all(TEMP_MARK not in n for n in left)

    check()
    assert count[0] > 0


# issue 27's first-contact items that sit beside these


def test_did_you_mean_for_commands_and_spec_keys(tmp_path, capsys):
    assert main(["gen", "x"]) == 2
    assert "did you mean generate?" in _err(capsys)
    spec = tmp_path / "typo.toml"
    spec.write_text("[lattice]\nptich_mm = 30\n")
    assert main(["verify", str(spec)]) == 2
    assert "did you mean lattice.pitch_mm?" in _err(capsys)


def test_review_of_a_subfolder_reads_the_outputs_rules(made, capsys):
    """`review out/x/sheets` checked with the default rules while a file below it read
    out/x/spec.json: a lab with its own kerf got a wrong 0 errors."""
    _, out = made
    data = json.loads((out / "spec.json").read_text())
    data["machine"]["kerf_mm"] = 0.77
    (out / "spec.json").write_text(json.dumps(data))
    main(["review", str(out / "sheets")])
    text = capsys.readouterr().out
    assert f"rules from {(out / 'spec.json').as_posix()}" in text


def test_a_folder_a_stage_left_empty_is_not_left_to_block_the_next_run(tmp_path):
    """A picture not drawn (no snap-fit crossing to show) left an empty preview/joints/ that
    the manifest did not list, and the next generate refused the output as holding it."""
    from fabgen.stages.output import Stage, foreign_entries, write_manifest

    stage = Stage(tmp_path)
    stage.write_text("a/b.txt", "x")
    stage.path("preview/joints/snap-fit.png")  # the folder made, the file never written
    write_manifest(stage, spec_hash="")
    assert not (tmp_path / "preview").exists()
    assert foreign_entries(tmp_path) == ([], [])
