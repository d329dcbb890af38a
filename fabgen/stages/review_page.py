"""The review page: every reviewed DXF drawn with its findings, one HTML page, the 3-D wing.

Writes, under ``review/`` of an output stage:

* ``files/<file>.png`` and ``files/<file>.svg``: each DXF's cut contours (outer black, inner
  red), its labels, the sheet outline, and each finding marked by a circle and its rule id;
* ``index.html``: a thumbnail of every part and sheet with its size, area, cut length, measured
  web / inside radius / hole / slot and findings; the BOM table when ``bom.json`` exists; the
  wing from ``wing.glb`` in an interactive 3-D view that works offline (three.js r147 vendored
  in ``fabgen/stages/vendor/three``, MIT; the model is embedded as base64 in ``wing-glb.js``,
  since a page opened from disk may not fetch files).
"""

from __future__ import annotations

import base64
import html
import json
import os
import shutil
from pathlib import Path
from urllib.parse import quote

import numpy as np

from fabgen.review import FileReview, Process, Review, Severity
from fabgen.stages.output import Stage

VENDOR = Path(__file__).parent / "vendor" / "three"
VENDOR_FILES = ("three.min.js", "GLTFLoader.js", "OrbitControls.js", "LICENSE")
_COLOURS = {Severity.ERROR: "#d62728", Severity.WARNING: "#ff7f0e", Severity.INFO: "#1f77b4"}


def render_file(fr: FileReview, png: Path, svg: Path, *, dpi: float = 110.0) -> None:
    """Draw one reviewed file with its findings marked, to PNG and SVG (the same drawing, by
    :mod:`fabgen.stages.raster`): cut contours (outer black, inner red), the sheet outline
    blue, labels green, each finding circled in its severity's colour with its rule id; a
    title, a scale bar in mm and the drawing's overall size."""
    from fabgen.stages.raster import Picture, View

    inner = {"CUT_INNER", "PINHOLES", "INNER"}
    segs_in = [np.vstack([c.xy, c.xy[:1]]) if c.closed else c.xy for c in fr.contours
               if c.layer in inner]
    segs_out = [np.vstack([c.xy, c.xy[:1]]) if c.closed else c.xy for c in fr.contours
                if c.layer not in inner]
    pts = np.vstack([c.xy for c in fr.contours]) if fr.contours else np.zeros((1, 2))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    if fr.sheet is not None:
        lo = np.minimum(lo, fr.sheet[:2])
        hi = np.maximum(hi, fr.sheet[2:])
    span = np.maximum(hi - lo, 1.0)
    pad = 0.03 * span.max()
    window = (lo[0] - pad, lo[1] - pad, lo[0] + span[0] + pad, lo[1] + span[1] + pad)
    pt = dpi / 72.0
    W = round(9.0 * dpi)
    margin, top, line = 0.15 * dpi, 0.3 * dpi, 0.3 * dpi
    view_w = W - 2 * margin
    view_h = float(np.clip(view_w * (window[3] - window[1]) / (window[2] - window[0]),
                           0.5 * dpi, 13.0 * dpi))
    pic = Picture(W, round(top + view_h + line))
    view = View.fit(window, (margin, top, W - margin, top + view_h))
    if fr.sheet is not None:
        x0, y0, x1, y1 = fr.sheet
        pic.rectangle(tuple(view.px(np.array([[x0, y1], [x1, y0]])).ravel()), colour="#4a7bd0",
                      width=0.8 * pt)
    pic.polylines(view.px_many(segs_out), colour="#000000", width=0.5 * pt)
    pic.polylines(view.px_many(segs_in), colour="#c03030", width=0.4 * pt)
    if fr.labels:
        at = view.px(np.array([(x, y) for _, x, y in fr.labels], dtype=np.float64))
        for (text, _, _), (x, y) in zip(fr.labels, at.tolist()):
            pic.text(x, y, text, size=5 * pt, colour="#008000", anchor="mm", halo="#ffffff")
    mark = max(2.0, 0.015 * span.max())  # [mm]
    placed = [f for f in fr.findings if f.x_mm is not None]
    if placed:
        at = view.px(np.array([(f.x_mm, f.y_mm) for f in placed], dtype=np.float64))
        r_px = max(mark * view.scale, 4.0)
        size = 6 * pt
        named: dict[str, list[tuple[float, float]]] = {}  # rule ids written, where [px]
        for f, (x, y) in zip(placed, at.tolist()):
            c = _COLOURS[f.severity]
            pic.circles(np.array([[x, y]]), r_px, colour=c, width=1.2 * pt)
            tx, ty = x + 0.8 * r_px, y - 0.8 * r_px
            near = named.setdefault(f.rule, [])
            if any(abs(tx - u) < 3 * size and abs(ty - v) < 1.2 * size for u, v in near):
                continue  # it would overprint the same id: written once
            near.append((tx, ty))
            pic.text(tx, ty, f.rule, size=size, colour=c, anchor="ld", halo="#ffffff")
    errors = sum(f.severity is Severity.ERROR for f in fr.findings)
    pic.text(W / 2, 0.08 * dpi, f"{fr.file}  ({errors} error(s), {len(fr.findings) - errors}"
             " other)", size=8 * pt, anchor="ma")
    pic.scale_and_size(view, view.box[3] + 0.5 * line, (hi[0] - lo[0], hi[1] - lo[1]),
                       left=margin, right=W - margin, size=6.5 * pt)
    png.parent.mkdir(parents=True, exist_ok=True)
    pic.write_png(png)
    pic.write_svg(svg)


def _esc(value) -> str:
    """``value`` as text for HTML, in attributes too: quotes escaped, and bytes that are no
    UTF-8 (a file name's) shown as U+FFFD instead of failing the page."""
    text = str(value).encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    return html.escape(text, quote=True)


def _picture_name(file: str, root: Path | None) -> str:
    """``files/<name>`` of a reviewed file's pictures: its path's parts joined by ``__`` with
    every character but letters, digits, ``.``, ``_`` and ``-`` made ``_`` (a quote, a space,
    non-UTF-8 bytes can never reach the page's attributes), cut to 120 characters, then a short
    hash of the whole path so that two files never share a picture."""
    import hashlib
    import re

    p = Path(file)
    if root is not None:
        try:
            p = p.relative_to(root)
        except ValueError:
            pass
    text = "__".join(p.with_suffix("").parts)
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", text)[:120]
    digest = hashlib.sha256(os.fsencode(str(p))).hexdigest()[:8]
    return f"files/{safe}-{digest}"


def _bom_table(bom) -> str:
    rows = bom
    if isinstance(bom, dict) and isinstance(bom.get("parts"), list):
        rows = bom["parts"] + [dict(r, id=r.get("item", "")) for r in bom.get("hardware", [])
                               if isinstance(r, dict)]
    elif isinstance(bom, dict):
        rows = next((v for k, v in bom.items() if isinstance(v, list) and v
                     and all(isinstance(r, dict) for r in v)), [])
    if not isinstance(rows, list) or not rows or not all(isinstance(r, dict) for r in rows):
        return "<p>bom.json has no table of items.</p>"
    keys = []
    for r in rows:
        keys.extend(k for k in r if k not in keys and not isinstance(r[k], (dict, list)))
    head = "".join(f"<th>{html.escape(str(k))}</th>" for k in keys)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(r.get(k, '')))}</td>" for k in keys)
                   + "</tr>" for r in rows)
    return f"<table class='bom'><tr>{head}</tr>{body}</table>"


_VIEWER_JS = """
(function () {
  const box = document.getElementById('viewer');
  const renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setSize(box.clientWidth, box.clientHeight);
  renderer.setClearColor(0xf4f4f0);
  renderer.outputEncoding = THREE.sRGBEncoding;
  box.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x606070, 1.0));
  scene.add(new THREE.AmbientLight(0xffffff, 0.35));
  const sun = new THREE.DirectionalLight(0xffffff, 0.8);
  sun.position.set(1, 2, 3);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(35, box.clientWidth / box.clientHeight, 0.1, 1e6);
  const controls = new THREE.OrbitControls(camera, renderer.domElement);
  const raw = atob(window.FABGEN_WING_GLB);
  const bytes = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
  new THREE.GLTFLoader().parse(bytes.buffer, '', function (gltf) {
    const model = gltf.scene;
    model.traverse(function (o) {  // no environment map here: show metals as matt colours
      if (o.material && o.material.metalness !== undefined) o.material.metalness = 0.0;
    });
    scene.add(model);
    const bb = new THREE.Box3().setFromObject(model);
    const c = bb.getCenter(new THREE.Vector3());
    const r = bb.getSize(new THREE.Vector3()).length() / 2;
    camera.position.set(c.x + 1.2 * r, c.y - 1.6 * r, c.z + 1.1 * r);
    camera.up.set(0, 0, 1);
    camera.near = r / 100; camera.far = r * 100; camera.updateProjectionMatrix();
    controls.target.copy(c);
    controls.update();
    document.getElementById('viewer-note').textContent =
      'drag to turn, wheel to zoom, right-drag to pan';
    box.dataset.loaded = 'yes';
  }, function (err) {
    document.getElementById('viewer-note').textContent = 'wing.glb could not be read: ' + err;
  });
  (function loop() { requestAnimationFrame(loop); controls.update(); renderer.render(scene, camera); })();
})();
"""

_CSS = """
body{font:14px/1.4 system-ui,sans-serif;margin:1.5em;color:#222}
h1{font-size:1.4em} h2{font-size:1.15em;margin-top:1.6em}
.grid{display:flex;flex-wrap:wrap;gap:14px}
.card{border:1px solid #ccc;border-radius:6px;padding:8px;width:360px;background:#fff}
.card img{width:100%;background:#fafafa;border:1px solid #eee}
.card table{font-size:12px;border-collapse:collapse;width:100%}
.card td{padding:1px 4px;border-bottom:1px solid #f0f0f0}
.error{color:#d62728}.warning{color:#b85c00}.info{color:#1f77b4}
ul.findings{font-size:12px;padding-left:1.2em;margin:4px 0}
table.bom{border-collapse:collapse;font-size:13px} table.bom td,table.bom th{border:1px solid #ccc;padding:2px 6px}
#viewer{width:100%;max-width:1000px;height:520px;border:1px solid #ccc;background:#f4f4f0}
"""


def _card(fr: FileReview, pic: str) -> str:
    esc = _esc
    rows = []
    by_id: dict[str, list] = {}
    for p in fr.parts:
        by_id.setdefault(p.part, []).append(p)
    for pid, ps in by_id.items():
        p = next((q for q in ps if q.same_as is None), ps[0])

        def mm(v, nd=3):
            return "–" if v is None else f"{v:.{nd}f}"

        rows.append(
            f"<tr><td colspan=2><b>{esc(pid)}</b>{' x ' + str(len(ps)) if len(ps) > 1 else ''}"
            f"{' (measured in ' + esc(p.same_as.split('#')[0]) + ')' if p.same_as else ''}</td></tr>"
            f"<tr><td>size</td><td>{p.size_mm[0]:.1f} x {p.size_mm[1]:.1f} mm</td></tr>"
            f"<tr><td>area / cut length</td><td>{p.area_mm2:.1f} mm² / {p.cut_length_mm:.1f} mm"
            "</td></tr>"
            f"<tr><td>narrowest web</td><td>{mm(p.narrowest_web_mm)} mm</td></tr>"
            f"<tr><td>inside radius</td><td>{mm(p.inside_radius_mm)} mm</td></tr>"
            f"<tr><td>smallest hole / slot</td><td>{mm(p.smallest_hole_mm)} /"
            f" {mm(p.slot_width_mm)} mm</td></tr>")
    if fr.utilisation is not None:
        rows.append(f"<tr><td>sheet utilisation</td><td>{fr.utilisation:.1%}</td></tr>")
    shown = [f for f in fr.findings if f.severity is not Severity.INFO]
    items = "".join(f"<li class='{f.severity.value}'>{esc(f.rule)}: {esc(f.message)}"
                    f"{'' if f.x_mm is None else f' at ({f.x_mm:.1f}, {f.y_mm:.1f})'}</li>"
                    for f in shown[:40])
    more = f"<li>… {len(shown) - 40} more</li>" if len(shown) > 40 else ""
    findings = f"<ul class='findings'>{items}{more}</ul>" if shown else "<p class='info'>no findings</p>"
    href = esc(quote(pic))
    return (f"<div class='card'><a href='{href}.svg'><img src='{href}.png'"
            f" alt='{esc(fr.file)}'>"
            f"</a><div><b>{esc(fr.file)}</b> ({fr.process.value}"
            f"{', sheet' if fr.is_sheet else ''})</div><table>{''.join(rows)}</table>{findings}"
            "</div>")


def write_review_page(stage: Stage, review: Review, *, root: Path | None = None,
                      glb: Path | None = None, bom: Path | None = None,
                      folder: str = "review") -> list[str]:
    """Write ``folder/`` (pictures, index.html, the 3-D view) into ``stage``; returns the files.

    root : the folder the reviewed file names are relative to (for picture names and titles)
    glb, bom : wing.glb and bom.json to show, when they exist
    """
    written: list[str] = []
    cards = []
    for fr in review.files:
        pic = _picture_name(fr.file, root)
        render_file(fr, stage.path(f"{folder}/{pic}.png"), stage.path(f"{folder}/{pic}.svg"))
        written += [f"{folder}/{pic}.png", f"{folder}/{pic}.svg"]
        cards.append(_card(fr, pic))
    esc = _esc
    counts = {s: sum(f.severity is s for f in review.findings) for s in Severity}
    folder_findings = [f for f in review.findings if f.rule.startswith("consistency.")]
    summary = []
    for process in Process:
        for attr, label in (("narrowest_web_mm", "narrowest web"),
                            ("inside_radius_mm", "inside radius"),
                            ("smallest_hole_mm", "smallest hole"),
                            ("slot_width_mm", "narrowest slot")):
            e = review.extreme(attr, process)
            if e is not None:
                summary.append(f"<li>{process.value}: {label} {e[0]:.3f} mm ({esc(e[2])} in"
                               f" {esc(e[1])})</li>")
    w = review.rules.waterjet
    rules = (f"waterjet: web ≥ {w.min_web_mm:g} mm, inside radius ≥ {w.min_inside_radius_mm:g} mm,"
             f" hole ≥ {w.min_hole_mm:g} mm, slot = {w.slot_width_mm:g} mm, kerf {w.kerf_mm:g} mm;"
             f" rules from {esc(review.rules.source)}")
    parts = [f"<!doctype html><html lang='en'><head><meta charset='utf-8'>"
             f"<title>fabgen review</title><style>{_CSS}</style></head><body>",
             "<h1>fabgen review</h1>",
             f"<p><b class='error'>{counts[Severity.ERROR]} error(s)</b>, "
             f"<span class='warning'>{counts[Severity.WARNING]} warning(s)</span> in"
             f" {len(review.files)} file(s). {rules}</p><ul>{''.join(summary)}</ul>"]
    if folder_findings:
        parts.append("<h2>Consistency</h2><ul class='findings'>" + "".join(
            f"<li class='{f.severity.value}'>{esc(f.rule)}: {esc(f.file)}: {esc(f.message)}</li>"
            for f in folder_findings) + "</ul>")
    if glb is not None and glb.is_file():
        for name in VENDOR_FILES:
            shutil.copyfile(VENDOR / name, stage.path(f"{folder}/vendor/{name}"))
            written.append(f"{folder}/vendor/{name}")
        data = base64.b64encode(glb.read_bytes()).decode("ascii")
        stage.write_text(f"{folder}/wing-glb.js", f"window.FABGEN_WING_GLB = \"{data}\";\n")
        written.append(f"{folder}/wing-glb.js")
        parts.append("<h2>The wing in 3-D</h2><div id='viewer'></div>"
                     "<p id='viewer-note'>loading wing.glb …</p>"
                     "<p>three.js r147 (MIT, vendor/LICENSE), offline.</p>")
    parts.append("<h2>Parts and sheets</h2><div class='grid'>" + "".join(cards) + "</div>")
    if bom is not None and bom.is_file():
        try:
            table = _bom_table(json.loads(bom.read_text(encoding="utf-8")))
        except ValueError:
            table = "<p class='error'>bom.json is not valid JSON.</p>"
        parts.append("<h2>Bill of materials</h2>" + table)
    if glb is not None and glb.is_file():
        parts.append("<script src='vendor/three.min.js'></script>"
                     "<script src='vendor/GLTFLoader.js'></script>"
                     "<script src='vendor/OrbitControls.js'></script>"
                     "<script src='wing-glb.js'></script>"
                     f"<script>{_VIEWER_JS}</script>")
    parts.append("</body></html>\n")
    stage.write_text(f"{folder}/index.html", "".join(parts))
    written.append(f"{folder}/index.html")
    stage.write_json(f"{folder}/review.json", review.to_json())
    written.append(f"{folder}/review.json")
    return written


def review_stage(stage: Stage, *, pictures: bool = True) -> Review:
    """Review the cut files just written into ``stage`` (with its spec.json) and, with
    ``pictures``, write the review page beside them; returns the review."""
    from fabgen.review import review_paths

    review = review_paths([stage.root], relative=True)
    if pictures:
        write_review_page(stage, review, root=stage.root, glb=stage.root / "wing.glb",
                          bom=stage.root / "bom.json")
    else:
        stage.write_json("review/review.json", review.to_json())
    return review
