"""The review page: the package's one page, review/index.html, written from an output's records.

Writes, under ``review/`` of an output stage (or the folder ``fabgen review --page`` names):

* ``files/<file>.png`` and ``files/<file>.svg``: each DXF's cut contours (outer black, inner
  red), its labels, the sheet outline, and each finding marked by a circle and its rule id;
* ``index.html``: a status line (requirements, fit check, buildability, the cut files' review;
  red only where something fails), the wing in 3-D (:mod:`.review_page_viewer`), the verify
  requirements with pass/fail (verify.json), the fit check's counts and every finding
  (fit.json), the assembly order replayed on the 3-D parts and its steps (assembly.json, with a
  link to assembly.html), the review's findings, the BOM as tables (:mod:`.review_page_bom`)
  and a card per reviewed file in natural order (:mod:`.review_page_cards`). Every finding links
  its parts to their cards (instance ``RU@3`` -> type ``RU1`` from parts.json) and to the 3-D
  view. The same records and review give the same bytes.
* ``vendor/`` and ``wing-glb.js``: three.js r147 (vendored in ``fabgen/stages/vendor/three``,
  MIT) and wing.glb as base64 (a page opened from disk may not fetch files), so the page works
  offline from ``file://``.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
from pathlib import Path
from urllib.parse import quote

import numpy as np

from fabgen.review import FileReview, Review, Severity
from fabgen.stages.output import Stage
from fabgen.stages.review_page_bom import bom_section
from fabgen.stages.review_page_cards import _card, _rel, _review_section
from fabgen.stages.review_page_tables import (Links, assembly_section, count_span, esc,
                                              fit_problems, fit_section, natural_key,
                                              verify_counts, verify_section)
from fabgen.stages.review_page_viewer import CSS, KINDS, VIEWER_HTML, VIEWER_JS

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
    """``value`` as text for HTML, in attributes too (:func:`review_page_tables.esc`)."""
    return esc(value)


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


def _read_json(path: Path | None):
    """A JSON record of the output folder: the data, or None when absent or unreadable."""
    if path is None or not path.is_file():
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, OSError):
        return None


def glb_node_names(path: Path | None) -> frozenset[str]:
    """The node names of a binary glTF file (its JSON chunk only), or none."""
    import struct

    if path is None or not path.is_file():
        return frozenset()
    try:
        with path.open("rb") as f:
            head = f.read(20)
            magic, _, _, n, kind = struct.unpack("<4sIII4s", head)
            if magic != b"glTF" or kind != b"JSON":
                return frozenset()
            doc = json.loads(f.read(n))
    except (OSError, ValueError, struct.error):
        return frozenset()
    return frozenset(str(node["name"]) for node in doc.get("nodes", [])
                     if isinstance(node, dict) and "name" in node)


def _instance_types(parts_json) -> dict[str, str]:
    """parts.json: instance name -> part type id."""
    out = {}
    for t in parts_json.get("types", []) if isinstance(parts_json, dict) else []:
        if isinstance(t, dict):
            for inst in t.get("instances", []):
                if isinstance(inst, dict) and "name" in inst:
                    out[str(inst["name"])] = str(t.get("id", ""))
    return out


def _kind_of_types(parts_json) -> dict[str, str]:
    return {str(t.get("id")): str(t.get("kind")) for t in
            (parts_json.get("types", []) if isinstance(parts_json, dict) else [])
            if isinstance(t, dict) and "kind" in t}


def _badge(href: str, title: str, text: str, good: bool | None) -> str:
    cls = "neutral" if good is None else ("good" if good else "bad")
    return f"<a class='{cls}' href='{href}'><b>{esc(title)}</b>{text}</a>"


def render_pictures(stage: Stage, review: Review, *, root: Path | None = None,
                    folder: str = "review") -> list[str]:
    """Every reviewed file's PNG and SVG under ``folder/files/``; returns the files."""
    written = []
    for fr in review.files:
        pic = _picture_name(fr.file, root)
        render_file(fr, stage.path(f"{folder}/{pic}.png"), stage.path(f"{folder}/{pic}.svg"))
        written += [f"{folder}/{pic}.png", f"{folder}/{pic}.svg"]
    return written


def write_review_index(stage: Stage, review: Review, *, root: Path | None = None,
                       source: Path | None = None, source_href: str = "..",
                       glb: Path | None = None, bom: Path | None = None,
                       folder: str = "review") -> list[str]:
    """Write ``folder/index.html`` (and the 3-D view's scripts) for pictures already rendered
    (:func:`render_pictures`); returns the files.

    root : the folder the reviewed file names are relative to (picture names, titles)
    source : the output folder whose records the page shows (verify.json, fit.json,
        assembly.json, bom.json, parts.json, spec.json, wing.glb), or None
    source_href : ``source`` as a relative URL from the page (links to assembly.html, ...)
    glb, bom : wing.glb and bom.json, when not those of ``source``
    """
    def rec(name):
        return _read_json(source / name) if source is not None else None

    glb = glb if glb is not None else (source / "wing.glb" if source is not None else None)
    glb = glb if glb is not None and glb.is_file() else None
    bom_path = bom if bom is not None else (source / "bom.json" if source is not None else None)
    bom_data = _read_json(bom_path)
    verify, fit, assembly, parts_json, spec = (rec(n) for n in (
        "verify.json", "fit.json", "assembly.json", "parts.json", "spec.json"))
    files = sorted(review.files, key=lambda fr: natural_key(_rel(fr.file, root)))
    anchors = {fr.file: "card-" + _picture_name(fr.file, root)[len("files/"):] for fr in files}
    cards: dict[str, str] = {}
    for sheets in (False, True):  # a part's card is its own file's, else a sheet it is on
        for fr in files:
            if fr.is_sheet is sheets:
                cards.setdefault(_rel(fr.file, root), anchors[fr.file])
                for p in fr.parts:
                    cards.setdefault(p.part, anchors[fr.file])
    for r in [*(parts_json.get("types", []) if isinstance(parts_json, dict) else []),
              *(bom_data.get("parts", []) if isinstance(bom_data, dict) else [])]:
        if isinstance(r, dict) and str(r.get("file") or r.get("dxf")) in cards:  # a skin strip
            cards.setdefault(str(r.get("id")), cards[str(r.get("file") or r.get("dxf"))])
    instance_type = _instance_types(parts_json)
    links = Links(cards=cards, instance_type=instance_type, in_view=glb_node_names(glb))

    def href(name):
        return (f"{source_href}/{quote(name)}" if source is not None and (source / name).is_file()
                else None)

    name = spec.get("name") if isinstance(spec, dict) else None
    name = name if isinstance(name, str) else None
    counts = {s: sum(f.severity is s for f in review.findings) for s in Severity}
    sections, badges, nav = [], [], []

    def section(anchor, title, body, badge=None):
        sections.append(f"<section id='{anchor}'><h2>{esc(title)}</h2>{body}</section>")
        nav.append(f"<a href='#{anchor}'>{esc(title)}</a>")
        if badge is not None:
            badges.append(badge)

    written: list[str] = []
    if glb is not None:
        for vendor_file in VENDOR_FILES:
            shutil.copyfile(VENDOR / vendor_file, stage.path(f"{folder}/vendor/{vendor_file}"))
            written.append(f"{folder}/vendor/{vendor_file}")
        data = base64.b64encode(glb.read_bytes()).decode("ascii")
        stage.write_text(f"{folder}/wing-glb.js", f"window.FABGEN_WING_GLB = \"{data}\";\n")
        written.append(f"{folder}/wing-glb.js")
        section("view", "The wing in 3-D", VIEWER_HTML + "<p class='neutral'>three.js r147 (MIT,"
                " vendor/LICENSE), offline; the model is wing.glb.</p>")
    if source is not None:
        links_md = " ".join(f"<a href='{h}'>{n}</a>" for n in ("verify.md", "verify.json")
                            if (h := href(n)))
        if isinstance(verify, dict):
            failed, n = verify_counts(verify)
            section("verify", "Requirements (verify)", verify_section(verify, links)
                    + (f"<p>The full report: {links_md}.</p>" if links_md else ""),
                    _badge("#verify", "requirements",
                           f"<span class='error'>{failed} of {n} FAIL</span>" if failed
                           else f"<span class='ok'>{n} / {n} pass</span>", not failed))
        else:
            section("verify", "Requirements (verify)", "<p class='neutral'>not verified: this"
                    " output has no verify.json (generate --no-verify?).</p>",
                    _badge("#verify", "requirements", "not verified", None))
        if isinstance(fit, dict):
            bad = fit_problems(fit)
            clashes = fit.get("clashes") if isinstance(fit.get("clashes"), int) else 0
            text = (f"{count_span(clashes, 'clash(es)')},"
                    f" {count_span(bad - clashes, 'other finding(s)')}" if bad
                    else "<span class='ok'>0 clashes, all seated</span>")
            section("fit", "Fit check (3-D)", fit_section(fit, links),
                    _badge("#fit", "fit check", text, bad == 0 and fit.get("ok") is not False))
        if isinstance(assembly, dict) or isinstance(bom_data, dict):
            page = next((h for n in ("assembly.html", "assembly.md") if (h := href(n))), None)
            problems = (len(assembly.get("problems") or []) if isinstance(assembly, dict) else 0)
            ok = assembly.get("buildable") if isinstance(assembly, dict) else None
            section("assembly", "Assembly and buildability",
                    assembly_section(assembly, bom_data, links, page),
                    _badge("#assembly", "buildability", count_span(problems, "problem(s)"),
                           ok if isinstance(ok, bool) else None))
    section("review", "Review of the cut files", _review_section(review, links, root),
            _badge("#review", "cut-file review",
                   f"{count_span(counts[Severity.ERROR], 'error(s)')},"
                   f" {count_span(counts[Severity.WARNING], 'warning(s)', bad='warning')}",
                   counts[Severity.ERROR] == 0))
    if isinstance(bom_data, dict) or (bom_path is not None and bom_path.is_file()):
        csv_link = href("bom.csv")
        section("bom", "Bill of materials", bom_section(bom_data, links) + (
            f"<p>As a spreadsheet: <a href='{csv_link}'>bom.csv</a>.</p>" if csv_link else ""))
    groups: dict[str, list[str]] = {}
    for fr in files:
        rel = _rel(fr.file, root)
        group = rel.split("/", 1)[0] if "/" in rel else ""
        groups.setdefault(group, []).append(
            _card(fr, _picture_name(fr.file, root), anchors[fr.file], rel, links))
    section("parts", "Parts and sheets", "".join(
        (f"<h3>{esc(g)}/</h3>" if g else "") + "<div class='grid'>" + "".join(c) + "</div>"
        for g, c in groups.items()))
    kinds = _kind_of_types(parts_json)
    page_data = {"kinds": KINDS, "parts": {
        i: [t, kinds.get(t, ""), cards.get(t, "")] for i, t in sorted(instance_type.items())}}
    title = f"fabgen: {name}" if name else "fabgen review"
    parts = [f"<!doctype html><html lang='en'><head><meta charset='utf-8'>"
             f"<title>{esc(title)}</title><style>{CSS}</style></head><body><main>",
             f"<h1>{esc(title)}</h1>",
             f"<div class='status'>{''.join(badges)}</div>",
             f"<nav>{''.join(nav)}</nav>", *sections]
    if glb is not None:
        blob = json.dumps(page_data, sort_keys=True, ensure_ascii=True, separators=(",", ":"))
        parts.append("<script type='application/json' id='fabgen-data'>"
                     + blob.replace("</", "<\\/") + "</script>"
                     "<script src='vendor/three.min.js'></script>"
                     "<script src='vendor/GLTFLoader.js'></script>"
                     "<script src='vendor/OrbitControls.js'></script>"
                     "<script src='wing-glb.js'></script>"
                     f"<script>{VIEWER_JS}</script>")
    parts.append("</main></body></html>\n")
    stage.write_text(f"{folder}/index.html", "".join(parts))
    written.append(f"{folder}/index.html")
    return written


def write_review_page(stage: Stage, review: Review, *, root: Path | None = None,
                      source: Path | None = None, source_href: str = "..",
                      glb: Path | None = None, bom: Path | None = None,
                      folder: str = "review") -> list[str]:
    """Write ``folder/`` (pictures, review.json, index.html, the 3-D view) into ``stage``;
    returns the files. The arguments are :func:`write_review_index`'s."""
    written = render_pictures(stage, review, root=root, folder=folder)
    written += write_review_index(stage, review, root=root, source=source,
                                  source_href=source_href, glb=glb, bom=bom, folder=folder)
    stage.write_json(f"{folder}/review.json", review.to_json())
    return written + [f"{folder}/review.json"]


def review_stage(stage: Stage, *, pictures: bool = True, page: bool = True) -> Review:
    """Review the cut files just written into ``stage`` (with its spec.json) and write
    review/review.json; with ``pictures``, each file's pictures, and with ``page`` too the
    page (:func:`review_page_stage`, which ``generate`` calls once verify.json is written);
    returns the review."""
    from fabgen.review import review_paths

    review = review_paths([stage.root], relative=True, fast=True)
    stage.write_json("review/review.json", review.to_json())
    if pictures:
        render_pictures(stage, review, root=stage.root)
        if page:
            review_page_stage(stage, review)
    return review


def review_page_stage(stage: Stage, review: Review) -> list[str]:
    """review/index.html of an output being staged, from its records (verify.json, fit.json,
    assembly.json, bom.json, parts.json, wing.glb) and the pictures :func:`review_stage` drew."""
    return write_review_index(stage, review, root=stage.root, source=stage.root,
                              source_href="..")
