"""The review page (review/index.html): the package's one page.

Its tables from the output's records (natural order, units in the headers, totals, counts red
only above zero), every finding linked to its part's card and to the 3-D view, the page of the
paper's wing rebuilt byte for byte, a clash of the fit check on the page, and the page in
headless Chromium (no console error, the 3-D view draws, selects and picks; screenshots in the
test's tmp folder). The generated wing is the session's (tests/conftest.py).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from fabgen.cli import main
from fabgen.stages.output import Stage
from fabgen.stages.review_page_bom import bom_hardware_table, bom_parts_table, bom_sheets_table
from fabgen.stages.review_page_tables import (Links, count_span, fit_section, header, natural_key,
                                              verify_section)

CLASH = "clash: RU@3 / SU@2 at (55.24, 126.70, 16.22) mm (0.42 mm^3)"


# ---------------------------------------------------------------------------------- tables


def test_natural_sort_puts_su2_before_su10():
    ids = ["SU10", "SU2", "RU1", "SU1", "su3", "SP2", "S01"]
    assert sorted(ids, key=natural_key) == ["RU1", "S01", "SP2", "SU1", "SU2", "su3", "SU10"]
    files = ["skin/strip-10_mm.dxf", "skin/strip-2_mm.dxf", "parts/SU10_mm.dxf",
             "parts/SU9_mm.dxf", "sheets/sheet-01_mm.dxf"]
    assert sorted(files, key=natural_key) == ["parts/SU9_mm.dxf", "parts/SU10_mm.dxf",
                                              "sheets/sheet-01_mm.dxf", "skin/strip-2_mm.dxf",
                                              "skin/strip-10_mm.dxf"]
    assert sorted(["RU@10", "RU@9", "RU@100"], key=natural_key) == ["RU@9", "RU@10", "RU@100"]
    assert natural_key("a01") != natural_key("a1")  # a total order: no two texts tie


def _row(pid, kind, qty, mass, process="waterjet", material="CFRP", **kw):
    return {"id": pid, "kind": kind, "process": process, "material": material,
            "thickness_mm": 1.524, "quantity": qty, "area_mm2": 1000.0, "cut_length_mm": 900.0,
            "pierces": 3, "mass_g": mass, "mass_total_g": mass * qty, "dxf": f"parts/{pid}_mm.dxf",
            "looks_like": [], **kw}


def test_bom_tables_read_as_tables():
    links = Links(cards={"SU2": "card-su2", "SU10": "card-su10", "parts/SU2_mm.dxf": "card-su2"})
    rows = [_row("SU10", "stringer_upper", 2, 1.5), _row("RU1", "rib_upper", 44, 2.5),
            _row("SU2", "stringer_upper", 2, 1.25,
                 looks_like=[{"id": "SU10", "outline_distance_mm": 0.339}]),
            _row("S01", "skin_strip", 1, 4.0, process="laser", material="Kapton")]
    html = bom_parts_table(rows, links)  # each kind's run where it first comes, sorted within
    assert html.index(">SU2<") < html.index(">SU10<") < html.index(">RU1<") < html.index(">S01<")
    head = re.search(r"<thead>(.*)</thead>", html)[1]
    assert "area [mm²]" in head and "mass each [g]" in head and "mass total [g]" in head
    assert "area_mm2" not in html and "mass_total_g" not in html  # no raw keys
    foot = re.search(r"<tfoot>(.*)</tfoot>", html)[1]
    assert ">49<" in foot and f">{2 * 1.5 + 44 * 2.5 + 2 * 1.25 + 4.0:.2f}<" in foot
    assert "waterjet: CFRP, 1.524 mm" in html and "laser: Kapton, 1.524 mm" in html
    assert "href='#card-su2'" in html and "looks like <a class='pname' href='#card-su10'" in html
    hw = bom_hardware_table([{"item": "cable tie", "quantity": 180, "mass_g": 0.3,
                              "mass_total_g": 54.0},
                             {"item": "pin", "quantity": 264, "mass_g": 0.05,
                              "mass_total_g": 13.2}])
    assert ">444<" in hw and ">67.20<" in hw
    sheets = bom_sheets_table([{"dxf": "sheets/sheet-10_mm.dxf", "stock": "waterjet",
                                "size_mm": [1220.0, 610.0], "parts": 5, "utilisation": 0.25,
                                "cut_length_mm": 2000.0, "pierces": 10, "cut_time_s": 600.0},
                               {"dxf": "sheets/sheet-2_mm.dxf", "stock": "waterjet",
                                "size_mm": [1220.0, 610.0], "parts": 3, "utilisation": 0.5,
                                "cut_length_mm": 1000.0, "pierces": 4, "cut_time_s": None}], links)
    assert sheets.index("sheet-2_mm") < sheets.index("sheet-10_mm")
    assert "cut length [m]" in sheets and ">3.00<" in sheets and ">10.0<" in sheets
    assert header("mass_total_g") == "mass total [g]" and header("area_mm2") == "area [mm²]"


def test_counts_are_red_only_above_zero():
    assert count_span(0, "error(s)") == "<span class='ok'>0 error(s)</span>"
    assert "class='error'" in count_span(2, "error(s)")
    assert "class='warning'" in count_span(1, "warning(s)", bad="warning")
    ok = verify_section({"requirements": [{"name": "mass", "kind": "max", "limit": 0.3,
                                           "value": 0.25, "unit": "kg", "passed": True}]}, Links())
    assert "class='error'" not in ok and "all 1 requirement(s) pass" in ok
    bad = verify_section({"requirements": [{"name": "E_f", "kind": "min", "limit": 1e8,
                                            "value": 5e7, "unit": "Pa", "passed": False}]}, Links())
    assert "1 of 1 requirement(s) FAIL" in bad and ">FAIL<" in bad and "MPa" in bad
    assert ">50<" in bad and "≥ 100" in bad  # shown in MPa


def test_fit_findings_link_both_parts_to_their_cards_and_the_3d_view():
    links = Links(cards={"RU1": "card-ru1", "SU2": "card-su2"},
                  instance_type={"RU@3": "RU1", "SU@2": "SU2"}, in_view=frozenset({"RU@3", "SU@2"}))
    html = fit_section({"ok": False, "clashes": 1, "findings": [CLASH, "a <b>strange</b> line"],
                        "crossings": 4, "crossings_seated": 4, "connected_pieces": 1}, links)
    assert "the fit check FAILS" in html and "clash: 1" in html
    assert "<a class='pname' href='#card-ru1' title='RU1'>RU@3</a>" in html
    assert "data-show='RU@3 SU@2'" in html and "0.42 mm³" in html
    assert "<b>strange</b>" not in html and "&lt;b&gt;strange" in html  # escaped
    assert links.text("the tube slides past RU@3") == (
        "the tube slides past <a class='pname' href='#card-ru1' title='RU1'>RU@3</a>")


# ------------------------------------------------------------------------ the generated page


def test_the_generated_page_holds_the_whole_output_and_rebuilds_byte_for_byte(generated,
                                                                              tmp_path):
    from fabgen.stages.review_page import write_review_index

    result = generated("dmw-2017")
    out = result.output_dir
    page = (out / "review" / "index.html").read_text(encoding="utf-8")
    verify = json.loads((out / "verify.json").read_text())
    for req in verify["requirements"]:
        assert f"<td>{req['name']}</td>" in page.replace("&#x27;", "'")
    n = len(verify["requirements"])
    assert f"<span class='ok'>all {n} requirement(s) pass</span>" in page
    assert "the fit check passes" in page and "176 / 176" in page
    assert "the order replays on the 3-D parts" in page and "href='../assembly.html'" in page
    assert "<span class='ok'>0 error(s)</span>" in page  # green at zero
    assert "mass total [g]" in page and "<tfoot>" in page and "href='../bom.csv'" in page
    cards = re.findall(r"<div class='card' id='card-([^']+)'", page)
    assert cards == sorted(cards, key=natural_key) and len(cards) == len(result.review.files)
    for anchor in set(re.findall(r"href='#(card-[^']+)'", page)):
        assert f"id='{anchor}'" in page  # every part link lands on a card
    assert "data-show='RL@0 RL@1 RL@2" in page  # the RU1 row: its 44 instances, lower halves too
    # the same records and review give the same bytes, written again elsewhere
    write_review_index(Stage(tmp_path), result.review, root=out, source=out)
    assert (tmp_path / "review" / "index.html").read_text(encoding="utf-8") == page


@pytest.fixture(scope="module")
def clashing(generated, tmp_path_factory):
    """A copy of the paper's wing whose fit.json holds a clash (RU@3 / SU@2), its page written
    by ``fabgen review COPY --page SITE``: (copy, site)."""
    out = generated("dmw-2017").output_dir
    base = tmp_path_factory.mktemp("clashing")
    copy, site = base / "wing", base / "site"
    shutil.copytree(out, copy, ignore=shutil.ignore_patterns("preview", "review"))
    fit = json.loads((copy / "fit.json").read_text())
    fit.update(ok=False, clashes=1, findings=[CLASH])
    (copy / "fit.json").write_text(json.dumps(fit))
    assert main(["review", str(copy), "--page", str(site), "-q"]) == 0
    return copy, site


def test_a_clash_of_the_fit_check_is_on_the_page(clashing):
    copy, site = clashing
    page = (site / "index.html").read_text(encoding="utf-8")
    badge = "<a class='bad' href='#fit'><b>fit check</b><span class='error'>1 clash(es)</span>"
    assert badge in page
    assert "the fit check FAILS" in page and "Fit findings (1)" in page
    ru1 = re.search(r"<div class='card' id='(card-parts__RU1_mm-[0-9a-f]+)'", page)[1]
    su2 = re.search(r"<div class='card' id='(card-parts__SU2_mm-[0-9a-f]+)'", page)[1]
    assert (f"<a class='pname' href='#{ru1}' title='RU1'>RU@3</a> /"
            f" <a class='pname' href='#{su2}' title='SU2'>SU@2</a>") in page
    assert "data-show='RU@3 SU@2'" in page
    assert "href='../wing/assembly.html'" in page  # the reviewed folder, relative to the page


# ------------------------------------------------------------------------------- in Chromium


def _chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    pytest.skip("needs Debian's chromium (apt-get install -y chromium) for the page tests")


# Chromium logs every console message at INFO; mark errors so the log tells them apart
_HOOK = ("<script>(function(){const e=console.error.bind(console);console.error=function()"
         "{e('PAGE-CONSOLE-ERROR',...arguments)};window.addEventListener('error',function(ev)"
         "{e('PAGE-CONSOLE-ERROR',ev.message)})})();</script>")


def _open(page: Path, shot: Path, home: Path, fragment: str = "", size="1300,1000") -> list[str]:
    """Load ``page`` (with the error hook) in headless Chromium, screenshot it into ``shot``;
    return its console lines (``fabgen-viewer: ...`` and errors). Fails on a console error."""
    hooked = page.with_name("hooked-" + page.name)
    hooked.write_text(page.read_text(encoding="utf-8").replace("<head>", "<head>" + _HOOK, 1),
                      encoding="utf-8")
    cmd = [_chromium(), "--headless=new", "--no-sandbox", "--disable-gpu-sandbox",
           "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
           "--enable-logging=stderr", "--v=0", f"--window-size={size}",
           "--virtual-time-budget=3000", f"--screenshot={shot}", hooked.as_uri() + fragment]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=180,
                         env={**os.environ, "HOME": str(home)})
    log = run.stderr
    shot.with_suffix(".log").write_text(log)
    hooked.unlink()
    assert shot.is_file(), log[-2000:]
    errors = [ln for ln in log.splitlines() if "PAGE-CONSOLE-ERROR" in ln or "Uncaught" in ln]
    assert not errors, "\n".join(errors)
    return re.findall(r'"(fabgen-viewer: [^"]*)"', log)


def test_the_clashing_wing_in_chromium_selects_the_clash(clashing, tmp_path):
    """The page of the clashing copy, opened with the clash's parts selected (as its 3-D button
    does): it loads with no console error, every kind in the legend, the two parts drawn in
    their two highlight colours, framed where they meet."""
    import matplotlib.image as mpimg

    _, site = clashing
    shot = tmp_path / "clash-page.png"
    lines = _open(site / "index.html", shot, tmp_path, "#show=RU@3,SU@2")
    assert "fabgen-viewer: loaded 57 meshes of 8 kinds" in lines, lines
    img = mpimg.imread(shot)[..., :3]
    r, g, b = np.moveaxis(img[180:800, 20:1000], 2, 0)
    first = (r > 0.8) & (g > 0.45) & (g < 0.8) & (b < 0.3)  # RU@3 orange, SU@2 cyan
    second = (r < 0.35) & (g > 0.55) & (b > 0.65)
    assert first.sum() > 500 and second.sum() > 500, "the clash's parts are not highlighted"


def test_a_small_page_draws_and_picks_in_chromium(tmp_path):
    """A one-part review with a hand-written box GLB: the 3-D view draws it, and a click at the
    view's centre (``#pick-at=0.5,0.5``) names the part."""
    import ezdxf
    import matplotlib.image as mpimg

    from fabgen.review import ReviewRules, review_paths
    from fabgen.stages.review_page import write_review_page

    glb = tmp_path / "wing.glb"
    glb.write_bytes(_box_glb("RU@0"))
    doc = ezdxf.new("R2000", units=ezdxf.units.MM)
    doc.layers.add("CUT_OUTER", color=7)
    doc.modelspace().add_lwpolyline([(0, 0), (40, 0), (40, 20), (20, 20), (20, 40), (0, 40)],
                                    close=True, dxfattribs={"layer": "CUT_OUTER"})
    part = tmp_path / "L_mm.dxf"
    doc.saveas(part)
    review = review_paths([part], ReviewRules.from_spec_dict({}, source="defaults"))
    site = tmp_path / "site"
    site.mkdir()
    files = write_review_page(Stage(site), review, root=tmp_path, glb=glb)
    pics = sorted((site / "review" / "files").glob("L_mm-*.png"))  # name + a hash of the path
    assert "review/index.html" in files and len(pics) == 1
    assert "mfg.inside-radius" in pics[0].with_suffix(".svg").read_text()
    shot = tmp_path / "small-page.png"
    lines = _open(site / "review" / "index.html", shot, tmp_path, "#pick-at=0.5,0.5")
    assert "fabgen-viewer: loaded 1 meshes of 1 kinds" in lines, lines
    assert "fabgen-viewer: picked RU@0" in lines, lines
    img = mpimg.imread(shot)[..., :3]
    # shaded pixels in the viewer that are neither the page's background nor the clear colour
    clear = np.array([0xF4, 0xF4, 0xF0]) / 255.0
    box = img[150:700, 20:1000]
    far_from_bg = (np.abs(box - clear).max(axis=2) > 0.08) & (box.min(axis=2) < 0.9)
    assert far_from_bg.mean() > 0.01, "the 3-D view drew nothing"


def _box_glb(name: str) -> bytes:
    """A 100 x 60 x 20 mm box named ``name`` as a minimal glTF 2.0 binary (positions, indices)."""
    import struct

    x, y, z = 100.0, 60.0, 20.0
    v = np.array([[0, 0, 0], [x, 0, 0], [x, y, 0], [0, y, 0],
                  [0, 0, z], [x, 0, z], [x, y, z], [0, y, z]], dtype=np.float32)
    f = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                  [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]],
                 dtype=np.uint16)
    bin_ = v.tobytes() + f.tobytes()
    bin_ += b"\x00" * (-len(bin_) % 4)
    gltf = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0, "name": name}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1,
                                        "material": 0}]}],
            "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.3, 0.8, 1.0],
                                                   "metallicFactor": 0.0}}],
            "buffers": [{"byteLength": len(bin_)}],
            "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": v.nbytes},
                            {"buffer": 0, "byteOffset": v.nbytes, "byteLength": f.nbytes}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3",
                           "min": v.min(axis=0).tolist(), "max": v.max(axis=0).tolist()},
                          {"bufferView": 1, "componentType": 5123, "count": f.size,
                           "type": "SCALAR"}]}
    js = json.dumps(gltf).encode()
    js += b" " * (-len(js) % 4)
    body = (struct.pack("<I4s", len(js), b"JSON") + js
            + struct.pack("<I4s", len(bin_), b"BIN\x00") + bin_)
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body
