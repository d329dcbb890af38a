"""Each output in its format's own convention (issue 27): a CAM sheet with nothing but the cuts,
read back with ezdxf and held against the annotated sheet it copies."""

from __future__ import annotations

from collections import Counter

import ezdxf
import re

import pytest


def _entities(path):
    doc = ezdxf.readfile(path)
    return [(e.dxftype(), e.dxf.layer) for e in doc.modelspace()]


def test_cam_sheet_holds_the_annotated_sheets_cuts_and_nothing_else(generated):
    run = generated("dmw-2017")
    sheets = sorted((run.output_dir / "sheets").glob("sheet-*_mm.dxf"))
    assert sheets, "generate wrote no nested sheet"
    for annotated in sheets:
        cam = run.output_dir / "sheets" / "cut" / annotated.name
        assert cam.is_file(), f"no CAM copy of {annotated.name}"
        full, cut = Counter(_entities(annotated)), Counter(_entities(cam))
        assert {layer for _, layer in cut} <= {"CUT_INNER", "CUT_OUTER", "ETCH"}
        processed = Counter({k: n for k, n in full.items() if k[1] in ("CUT_INNER", "CUT_OUTER",
                                                                       "ETCH")})
        assert cut == processed  # every cut, once, on its layer
        assert full[("LWPOLYLINE", "SHEET")] == 1 and full[("TEXT", "LABEL")] > 0
        # the same geometry: every cut entity's points equal, in the same order
        a = [e for e in ezdxf.readfile(annotated).modelspace() if e.dxf.layer.startswith("CUT")]
        b = [e for e in ezdxf.readfile(cam).modelspace() if e.dxf.layer.startswith("CUT")]
        for ea, eb in zip(a, b, strict=True):
            if ea.dxftype() == "LWPOLYLINE":
                assert list(ea.get_points("xyb")) == list(eb.get_points("xyb"))
            else:
                assert (ea.dxf.center, ea.dxf.radius) == (eb.dxf.center, eb.dxf.radius)


def test_review_knows_the_cam_sheets_parts_by_shape(generated):
    from fabgen.review import review_paths

    run = generated("dmw-2017")
    review = review_paths([run.output_dir])
    cam = [f for f in review.files if "/cut/" in f.file.replace("\\", "/")]
    assert cam and all(f.is_sheet for f in cam)
    # every part on the CAM sheet is one already measured in parts/ (no second set of findings)
    assert all(p.same_as for f in cam for p in f.parts)
    assert not [x for f in cam for x in f.findings if x.severity.name == "ERROR"]



def test_each_verify_md_says_which_command_wrote_it(generated, tmp_path):
    from fabgen.stages.output import Stage
    from fabgen.stages.verify_report import write_verify

    run = generated("dmw-2017")
    text = (run.output_dir / "verify.md").read_text()
    assert "Written by `fabgen generate`" in text.splitlines()[2]
    write_verify(Stage(tmp_path), run.checked.verify, pictures=False)  # as `fabgen verify` does
    mine = (tmp_path / "verify.md").read_text().splitlines()
    assert "Written by `fabgen verify`" in mine[2]
    # the rest is the same report: the same check
    assert mine[3:12] == text.splitlines()[3:12]


def test_every_commented_line_of_init_is_a_valid_spec_when_uncommented():
    """`# dat_file =   (not set)` was invalid TOML once uncommented."""
    import re
    import tomllib

    from fabgen.commands.init import starter_spec_text
    from fabgen.spec import parse_spec

    lines = starter_spec_text("w").splitlines()
    settable = [i for i, ln in enumerate(lines) if re.match(r"# [a-z_]+ = ", ln)]
    assert len(settable) > 80
    for i in settable:
        edited = list(lines)
        edited[i] = lines[i][2:]
        if "instead of half_span_cells" in lines[i]:
            edited = [ln for ln in edited if not ln.startswith("half_span_cells =")]
        data = tomllib.loads("\n".join(edited))  # valid TOML, every one
        if lines[i].startswith("# dat_file"):
            continue  # needs its file (and naca commented out): valid TOML is what it can be
        parse_spec(data)  # and a valid spec


def test_unquoted_text_values_get_a_hint(tmp_path):
    from fabgen.errors import SpecError
    from fabgen.spec import load_spec

    for text, hint in (('[airfoil]\nnaca = 0015\n', 'naca = "0015"'),
                       ('[airfoil]\nnaca = 2412\n', 'naca = "2412"'),
                       ('name = my wing\n', 'name = "my wing"')):
        (tmp_path / "s.toml").write_text(text)
        with pytest.raises(SpecError, match=re.escape(hint)):
            load_spec(tmp_path / "s.toml")


def test_help_has_examples_and_exit_codes_and_completion_scripts(capsys):
    import subprocess

    from fabgen.cli import EXAMPLES, build_parser, main
    from fabgen.commands.completion import script

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, p in sub.choices.items():
        text = p.format_help()
        assert "examples:" in text and "exit codes:" in text and "  0  " in text, name
        assert EXAMPLES[name], name
    assert main(["completion", "bash"]) == 0
    bash = capsys.readouterr().out
    assert "complete -o filenames" in bash and "lattice.pitch_mm" in bash
    probe = ('source /dev/stdin <<< "$S"; COMP_WORDS=(fabgen sweep s.toml --param lattice.pi);'
             ' COMP_CWORD=4; _fabgen; echo "${COMPREPLY[@]}"')
    got = subprocess.run(["bash", "-c", probe], env={"S": bash, "PATH": "/usr/bin:/bin"},
                         capture_output=True, text=True)
    assert got.stdout.split() == ["lattice.pitch_mm"]
    assert "bashcompinit" in script("zsh", parser)
    assert "__fish_seen_subcommand_from sweep" in script("fish", parser)


def test_the_readmes_figures_are_what_generate_writes(generated):
    """The README's paragraph on the default wing, held to the files generate writes for it."""
    import json
    from pathlib import Path

    from fabgen.joints import snap_barb_depth_mm, snap_worst_case
    from fabgen.spec import load_spec

    run = generated("dmw-2017")
    out = run.output_dir
    readme = " ".join((Path(__file__).resolve().parents[1] / "README.md").read_text().split())
    parts = json.loads((out / "parts.json").read_text())
    types = {t["id"]: t for t in parts["types"]}
    n = sum(t["quantity"] for t in types.values())
    util = round(100 * parts["sheets"][0]["utilisation"])
    mass = json.loads((out / "verify.json").read_text())["mass"]["lattice_g"]
    su = types["SU1"]["size_mm"][0]
    sp1, sp2 = types["SP1"]["size_mm"], types["SP2"]["size_mm"]
    expect = [f"RU1 x{types['RU1']['quantity']}", f"({su:.1f} mm stringer halves)",
              f"SP1 {sp1[0]:.1f} x {sp1[1]:.1f} mm", f"SP2 {sp2[0]:.1f} x {sp2[1]:.1f} mm",
              f"{n} parts of {len(types)} types on {len(parts['sheets'])}".replace(" 1", " one"),
              f"({util} % utilisation)", f"weighs {mass:.1f} g"]
    spec = load_spec(Path(__file__).resolve().parents[1] / "templates" / "dmw-2017.toml")
    joints = json.loads((out / "joints.json").read_text())
    holes = {round(j["sizes"]["tie_passage_mm"], 2) for j in joints["joints"]
             if j["kind"] == "zip_tie"}
    expect.append(f"through {min(holes):.2f} mm holes")
    worst = snap_worst_case(spec)
    expect.append(f"each barb ({snap_barb_depth_mm(spec):.2f} mm) latches under a tongue")
    expect.append(f"pushed aside {worst.deflection_max_mm:.2f} mm going on")
    expect.append(f"one of the two barbs holds {worst.engagement_min_mm:.2f} mm")
    expect.append(f"`joints.allowable_strain` {100 * spec.joints.allowable_strain:g} %")
    fit = json.loads((out / "fit.json").read_text())
    expect += [f"{fit['clashes']} clashes, {fit['crossings_seated']}/{fit['crossings']} crossings"
               f" seated, {fit['snap_fits_engaged']}/{fit['snap_fits']} snap-fit latches engaged"]
    skin = json.loads((out / "skin.json").read_text())
    lengths = " / ".join(f"{v:.1f}" for v in sorted({round(t["length_mm"], 1)
                                                    for t in skin["types"]}))
    expect += [f"{skin['strips'] if isinstance(skin['strips'], int) else len(skin['strips'])}"
               f" strips of {len(skin['types'])} types ({lengths} x {skin['width_mm']:.2f} mm)",
               f"{skin['pins']} pins ({skin['pin_holes']} holes)", f"{skin['mass_g']:.1f} g of film"]
    missing = [e for e in expect if e not in readme]
    assert not missing, f"README.md's default-wing figures are stale: {missing}"


def test_generate_into_a_pipe_that_closes_ends_quietly(tmp_path):
    """`fabgen generate spec.toml | head -1` once ended in a BrokenPipeError traceback."""
    import subprocess
    import sys

    from conftest import short_template

    spec = short_template("dmw-2017", tmp_path, cells=2)
    proc = subprocess.Popen([sys.executable, "-m", "fabgen", "generate", str(spec), "-o",
                             str(tmp_path / "o"), "--no-pictures", "--no-verify"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    first = proc.stdout.readline()
    proc.stdout.close()  # `| head -1`
    err = proc.stderr.read().decode()
    assert first and proc.wait(timeout=300) in (0, 1, 141), err[-2000:]
    assert "Traceback" not in err and "BrokenPipeError" not in err


def test_template_summaries_keep_their_citations_whole():
    from fabgen.templates import first_sentence, template_summaries

    assert first_sentence("A wing: Cramer et al., Smart Mater. Struct. 2019, 4.27 m. Next.") \
        == "A wing: Cramer et al., Smart Mater. Struct. 2019, 4.27 m."
    assert first_sentence("Big (Jenett et al. 2017). Then.") == "Big (Jenett et al. 2017)."
    summaries = dict(template_summaries())
    assert summaries["madcat-2019-scale"].endswith("per wing.")
    assert all(s.endswith(".") for s in summaries.values())


def test_a_dash_is_standard_output_for_every_json(tmp_path, capsys, generated):
    """`--json -` writes the record to stdout (and no file named '-') for verify, review and
    solve, the three commands with a --json."""
    import json

    from conftest import short_template

    from fabgen.cli import main

    run = generated("dmw-2017")
    spec = short_template("dmw-2017", tmp_path, cells=2)
    cases = (["verify", str(spec), "-o", str(tmp_path / "v"), "--no-pictures", "--modes", "1"],
             ["review", str(run.output_dir / "parts")],
             ["solve", str(run.output_dir / "wing-bend.3dd")])
    for argv in cases:
        rc = main([*argv, "--json", "-", "-q"])
        text = capsys.readouterr().out
        start = text.index("{")  # a command may print its table first
        record = json.JSONDecoder().raw_decode(text[start:])[0]
        assert isinstance(record, dict) and record, argv[0]
        assert rc in (0, 1), argv[0]
        assert not (tmp_path / "-").exists() and not __import__("pathlib").Path("-").exists()


def test_the_fast_dxf_writer_writes_ezdxfs_bytes(tmp_path, monkeypatch):
    """The part and sheet files are written as text by fabgen.io.dxf._FastSpace; ezdxf building
    every entity itself must give the very same bytes (parts with and without etch and kerf
    offset, an annotated and a cut-only sheet, with the full extents check on)."""
    import fabgen.io.dxf as dxf
    from fabrication_samples import rib_part, square_part

    from fabgen.nest import nest_parts

    monkeypatch.setattr(dxf, "CHECK_EXTENTS", True)
    parts = [rib_part("RU1", quantity=3), square_part("SU1", quantity=2)]  # the font's ids
    sheets = nest_parts(parts, sheet_width_mm=600, sheet_height_mm=400, spacing_mm=3,
                        margin_mm=10)
    by_id = {p.part_id: p for p in parts}

    def write_all(folder):
        folder.mkdir()
        for p in parts:
            dxf.write_part_dxf(folder / f"{p.part_id}.dxf", p, etch=True)
            dxf.write_part_dxf(folder / f"{p.part_id}-kerf.dxf", p, kerf_offset_mm=0.45)
        for s in sheets:
            dxf.write_sheet_dxf(folder / f"s{s.sheet_index}.dxf", s, by_id, etch=True)
            dxf.write_sheet_dxf(folder / f"s{s.sheet_index}-cut.dxf", s, by_id, etch=True,
                                cut_only=True)
        return {f.name: f.read_bytes() for f in folder.iterdir()}

    fast = write_all(tmp_path / "fast")
    monkeypatch.setattr(dxf, "FAST_WRITER", False)
    slow = write_all(tmp_path / "ezdxf")
    assert fast.keys() == slow.keys() and len(fast) >= 6
    assert [n for n in fast if fast[n] != slow[n]] == []


def test_the_fast_laser_writer_writes_ezdxfs_bytes(tmp_path, monkeypatch):
    """The laser files go through the same text writer: ezdxf building every entity itself
    gives the very same bytes (marks, bulged inner rings, round holes, outlines)."""
    import numpy as np

    import fabgen.io.laser_dxf as laser

    slot = np.array([[10.0, 2.0, 0.0], [14.0, 2.0, 1.0], [14.0, 4.0, 0.0], [10.0, 4.0, 1.0]])
    outline = np.array([[0.0, 0.0, 0.0], [80.0, 0.0, 0.4142135623730951], [80.0, 12.0, 0.0],
                        [0.0, 12.0, -0.2]])
    drawings = [laser.LaserDrawing(inner=(slot,), circles=np.array([[30.0, 6.0, 0.35]]),
                                   outlines=(outline,),
                                   marks=(np.array([[40.0, 5.0], [42.0, 7.5], [44.0, 5.0]]),)),
                laser.LaserDrawing(outlines=(outline,))]

    def write_all(folder):
        folder.mkdir()
        for k, d in enumerate(drawings):
            laser.write_laser_dxf(folder / f"d{k}.dxf", d)
        return {f.name: f.read_bytes() for f in folder.iterdir()}

    fast = write_all(tmp_path / "fast")
    monkeypatch.setattr(laser, "FAST_WRITER", False)
    slow = write_all(tmp_path / "ezdxf")
    assert fast.keys() == slow.keys() and len(fast) == 2
    assert [n for n in fast if fast[n] != slow[n]] == []


def test_the_cam_sheets_extents_are_its_cuts(tmp_path):
    """A cut-only sheet has no sheet outline, so its header extents are those of its cuts (they
    held the sheet's box, which nothing in the file draws)."""
    import ezdxf
    from ezdxf import bbox
    from fabrication_samples import rib_part

    import fabgen.io.dxf as dxf
    from fabgen.nest import nest_parts

    parts = [rib_part(quantity=2)]
    (sheet,) = nest_parts(parts, sheet_width_mm=600, sheet_height_mm=400, spacing_mm=3,
                          margin_mm=10)
    dxf.write_sheet_dxf(tmp_path / "c.dxf", sheet, {parts[0].part_id: parts[0]}, cut_only=True)
    doc = ezdxf.readfile(tmp_path / "c.dxf")
    ext = bbox.extents(doc.modelspace(), fast=True)
    assert tuple(doc.header["$EXTMIN"])[:2] == pytest.approx(tuple(ext.extmin)[:2], abs=1e-9)
    assert tuple(doc.header["$EXTMAX"])[:2] == pytest.approx(tuple(ext.extmax)[:2], abs=1e-9)
    assert doc.header["$EXTMIN"][0] > 5  # not the sheet's corner


def test_a_web_warning_on_a_recorded_flexure_is_information():
    """The snap-fit arms are drawn at the machine's web on purpose; parts.json records them,
    and the review reads that: a thin web there is information, elsewhere a warning, and below
    the machine's minimum an error wherever it is."""
    from fabgen.review import Finding, Severity, as_flexures

    def web(x, severity=Severity.WARNING):
        return Finding(rule="mfg.web", severity=severity, file="parts/RU1_mm.dxf",
                       message="web 1.050 mm < the design's 1.500 mm: fragile unless it is a"
                               " flexure", part="RU1", x_mm=x, y_mm=5.0)

    boxes = {"RU1": [[55.6, 1.1, 57.8, 18.5]]}
    on, off, error = as_flexures([web(56.7), web(90.0), web(56.7, Severity.ERROR)], boxes)
    assert on.severity is Severity.INFO and "a flexure by design" in on.message
    assert off.severity is Severity.WARNING and error.severity is Severity.ERROR
    assert as_flexures([web(56.7)], {})[0].severity is Severity.WARNING  # nothing recorded


def test_the_default_wings_review_has_its_arms_as_flexures(generated):
    """parts.json records each snap-fit arm's box, and the review reads a web below the
    design's inside one as a flexure by design, never a warning or an error."""
    import json

    run = generated("dmw-2017")
    record = json.loads((run.output_dir / "parts.json").read_text())
    arms = {t["id"]: t["flexures"] for t in record["types"] if t.get("flexures")}
    assert arms and all(len(b) == 4 for boxes in arms.values() for b in boxes)
    review = run.review
    flex = [f for f in review.findings if "a flexure by design" in f.message]
    assert flex and all(f.severity.name == "INFO" and f.part in arms for f in flex)
    assert not [f for f in review.findings if f.rule == "mfg.web" and f.severity.name != "INFO"]


def test_verify_without_pictures_loads_no_drawing_or_dxf_library(tmp_path):
    """`verify --no-pictures` checks the wing: ezdxf (0.5 s to import), matplotlib and Pillow
    are for the files and pictures it does not write."""
    import subprocess
    import sys

    from conftest import short_template

    spec = short_template("dmw-2017", tmp_path, cells=2)
    code = ("import sys; from fabgen.cli import main; rc = main(['verify', sys.argv[1], '-o',"
            " sys.argv[2], '--no-pictures', '-q', '--modes', '1']);"
            " print(sorted({m.split('.')[0] for m in sys.modules} & {'ezdxf', 'matplotlib',"
            " 'PIL', 'trimesh'}))")
    run = subprocess.run([sys.executable, "-c", code, str(spec), str(tmp_path / "v")],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip().splitlines()[-1] == "[]"
