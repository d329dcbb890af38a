"""The joint close-ups (assembly/joint-*.png) and what the step pictures show of the joints: a
short dmw-2017 wing (three cells of half span), drawn by the BOM stage itself."""

from __future__ import annotations

import base64
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from fabgen.joints import KINDS, JointKind
from fabgen.stages import joint_pictures as jp

TEMPLATES = Path(__file__).resolve().parents[1] / "templates"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    import tomllib

    from fabgen.pipeline import check_wing
    from fabgen.spec import parse_spec
    from fabgen.stages.bom import write_bom
    from fabgen.stages.output import Stage
    from fabgen.stages.skin import write_skin

    data = tomllib.loads((TEMPLATES / "dmw-2017.toml").read_text())
    data["wing"]["half_span_cells"] = 3
    data["name"] = "closeups"
    checked = check_wing(parse_spec(data, base_dir=TEMPLATES), verify=False)
    root = tmp_path_factory.mktemp("closeups")
    skin = write_skin(Stage(root / "skin"), checked.wing, checked.catalog.joints, pictures=False)
    res = write_bom(Stage(root / "out"), checked.wing, checked.catalog, placed=checked.model,
                    skin=skin.skin, pictures=True)
    return checked, skin.skin, res, root / "out"


def _rgb(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB"), dtype=np.int64)


def _is(rgb: np.ndarray, colour: str) -> np.ndarray:
    """Pixels of exactly ``colour`` (a fill's inside; its edges are blended)."""
    want = [int(colour[i:i + 2], 16) for i in (1, 3, 5)]
    return np.all(rgb == want, axis=2)


def _first_step(steps, joints, kind: JointKind, tied: bool = False) -> int:
    k = KINDS.index(kind)
    return next(s.number for s in steps
                if np.any((joints.kind[s.joints] == k) & (joints.tied[s.joints] | (not tied))))


def test_closeups_are_written_and_linked_beside_their_first_step(built):
    checked, skin, res, out = built
    steps, joints = res.bom.steps, checked.catalog.joints
    expect = {"rib": _first_step(steps, joints, JointKind.SLOT_CROSSING),
              "tie": _first_step(steps, joints, JointKind.FOOT_ON_SHEET, tied=True),
              "pin": _first_step(steps, joints, JointKind.SKIN_PIN),
              "cap": next(s.number for s in steps if "tip_cap" in s.parts)}
    md = (out / "assembly.md").read_text()
    page = (out / "assembly.html").read_text()
    sections = {int(m.group(1)): m.group(2) for m in
                re.finditer(r"(?ms)^### Step (\d+): (.*?)(?=^### |\Z)", md)}
    for key, step in expect.items():
        rel = jp.CLOSEUP_FILES[key]
        assert rel in res.files and (out / rel).stat().st_size > 5000
        assert md.count(f"]({rel})") == 1, rel  # once: at the step type's first occurrence
        assert f"]({rel})" in sections[step], (rel, step)
        # after that step's own picture
        assert sections[step].index(f"step-{step:02d}.png") < sections[step].index(rel)
        assert base64.b64encode((out / rel).read_bytes()).decode() in page
    assert page.count("data:image/png;base64,") == len(steps) + len(expect)


def test_no_pictures_no_closeups(built, tmp_path):
    from fabgen.stages.bom import write_bom
    from fabgen.stages.output import Stage

    checked, skin, _, _ = built
    res = write_bom(Stage(tmp_path), checked.wing, checked.catalog, placed=checked.model,
                    skin=skin, pictures=False)
    assert not any("joint-" in f for f in res.files)
    assert "joint-" not in (tmp_path / "assembly.md").read_text()
    assert not (tmp_path / "assembly").exists()


def test_tie_closeup_shows_the_band_round_the_feet_and_the_sheet(built):
    out = built[3]
    rgb = _rgb(out / jp.CLOSEUP_FILES["tie"])
    left = rgb[:, : rgb.shape[1] // 2]  # the section across the halves
    band = _is(left, jp.TIE_COLOUR)
    assert band.sum() > 2000
    rows, cols = np.nonzero(band)
    inside = left[rows.min():rows.max() + 1, cols.min():cols.max() + 1]
    # inside the loop: both rib halves' feet (blue) and the sheet between its holes (green)
    assert _is(inside, jp.RIB_FILL).sum() > 500 and _is(inside, jp.SHEET_FILL).sum() > 200
    # the band loops round: it has material left and right of the feet and above and below
    r_mid, c_mid = (rows.min() + rows.max()) // 2, (cols.min() + cols.max()) // 2
    assert band[r_mid, : c_mid].any() and band[r_mid, c_mid:].any()
    assert band[: r_mid, c_mid].any() and band[r_mid:, c_mid].any()
    # from above: the band's run over the foot, the sheet round it, the rib across it
    right = rgb[:, rgb.shape[1] // 2:]
    assert all(_is(right, c).sum() > 1000 for c in (jp.TIE_COLOUR, jp.SHEET_FILL, jp.RIB_FILL))


def test_pin_closeup_shows_the_legs_either_side_of_the_rib(built):
    out = built[3]
    rgb = _rgb(out / jp.CLOSEUP_FILES["pin"])
    left = rgb[:, : rgb.shape[1] // 2]
    pin, rib = _is(left, jp.PIN_COLOUR), _is(left, jp.RIB_FILL)
    assert pin.sum() > 1000 and rib.sum() > 500 and _is(left, jp.FILM_FILL).sum() > 100
    # the pin's legs straddle the rib cap: pin pixels left and right of every rib column, on
    # the rib's rows
    r, c = np.nonzero(rib)
    band = pin[r.min():r.max() + 1]
    assert band[:, : c.min()].any() and band[:, c.max() + 1:].any()
    assert not band[:, c.min() + 2:c.max() - 1].any()  # no pin through the rib itself


def test_rib_closeup_shows_rib_and_stringer_in_each_panel(built):
    out = built[3]
    rgb = _rgb(out / jp.CLOSEUP_FILES["rib"])
    w = rgb.shape[1]
    for third in range(3):
        panel = rgb[:, third * w // 3:(third + 1) * w // 3]
        assert _is(panel, jp.RIB_FILL).sum() > 800, third
        assert _is(panel, jp.STRINGER_FILL).sum() > 300, third


def test_tip_cap_closeup_shows_the_cap_the_tube_and_a_tied_tab_pair(built):
    """From outboard: the cap round the tube and a tab pair in its slot, tied; in the section
    along the span: the cap either side of the slot, the two tabs through it, the tie's band."""
    rgb = _rgb(built[3] / jp.CLOSEUP_FILES["cap"])
    half = rgb.shape[1] // 2
    out, cut = rgb[:, :half], rgb[:, half:]
    assert _is(out, jp.CAP_FILL).sum() > 500 and _is(out, jp.TUBE_FILL).sum() > 500
    for panel in (out, cut):
        assert _is(panel, jp.STRINGER_FILL).sum() > 100 and _is(panel, jp.TIE_COLOUR).sum() > 50
    assert _is(cut, jp.CAP_FILL).sum() > 100 and _is(cut, jp.STRINGER_FILL).sum() > 1000


def test_closeups_are_deterministic_and_carry_no_metadata(built, tmp_path):
    checked, skin, res, out = built
    got = jp.draw_closeups(lambda rel: _mk(tmp_path / rel), res.bom.steps, checked.model,
                           checked.catalog.joints, checked.wing, skin)
    files = [f for pics in got.values() for f, _ in pics]
    assert sorted(files) == sorted(jp.CLOSEUP_FILES.values())
    for rel in files:
        png = (tmp_path / rel).read_bytes()
        assert png == (out / rel).read_bytes(), rel
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and b"tEXt" not in png and b"tIME" not in png


def _mk(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def test_step_pictures_mark_the_ties_the_step_makes(built):
    from fabgen.stages.pictures import tie_positions

    checked, _, res, out = built
    joints = checked.catalog.joints
    for s in res.bom.steps:
        marks = _is(_rgb(out / f"assembly/step-{s.number:02d}.png"), jp.TIE_COLOUR).sum()
        if len(tie_positions(joints, s.joints)):
            assert marks > 10, s.title
        else:
            assert marks == 0, s.title


def test_step_pictures_turn_with_the_wing(built, tmp_path):
    from fabgen.stages.bom import _view_basis, draw_steps, picture_lines
    from fabgen.stages.pictures import side_up, turned_view

    right, up = _view_basis()
    assert np.allclose(turned_view(right, up, (0, 0, 1)), (right, up))
    r2, u2 = turned_view(right, up, (0, 0, -1))
    assert np.sign(u2[2]) == -np.sign(up[2])  # the upper surface now faces down
    assert np.sign(r2[0]) == -np.sign(right[0])  # a half turn about the span: x flips too
    assert side_up((0, 0, 1)) == "upper side up" and "lower side up" in side_up((0, 0, -1))

    checked, skin, res, _ = built
    steps = res.bom.steps
    flip = replace(res.bom, steps=tuple(s if s.number < 3 else replace(s, wing_up=(0, 0, -1))
                                        for s in steps))
    lines = picture_lines(checked.model, checked.wing, skin)
    paths = {n: tmp_path / f"up-{n}.png" for n in (2, 4)}
    draw_steps(paths, res.bom, lines)
    turned = {n: tmp_path / f"down-{n}.png" for n in (2, 4)}
    draw_steps(turned, flip, lines)
    assert turned[2].read_bytes() == paths[2].read_bytes()  # before the turn: the same
    up4, down4 = (_rgb(p) for p in (paths[4], turned[4]))
    assert not np.array_equal(up4, down4)
    # the same parts drawn, turned over: about as much ink
    ink = [np.sum(np.any(a < 250, axis=2)) for a in (up4, down4)]
    assert abs(ink[0] - ink[1]) < 0.15 * ink[0]
