"""Each output in its format's own convention (issue 27): a CAM sheet with nothing but the cuts,
read back with ezdxf and held against the annotated sheet it copies."""

from __future__ import annotations

from collections import Counter

import ezdxf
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
