"""The review page's part cards and the review's findings table.

A card per reviewed file: its picture (linked to the SVG), the parts it holds measured (a sheet:
the parts on it, linked to their own cards), its findings with repeats folded into one line.
The findings table: every error and warning of the review, naturally sorted, each linked to its
file's and its part's card and to the part in the 3-D view.
"""

from __future__ import annotations

from pathlib import Path
from urllib.parse import quote

from fabgen.review import FileReview, Process, Review, Severity
from fabgen.stages.review_page_tables import MAX_ROWS, Links, count_span, esc, natural_key, table


def _rel(file: str, root: Path | None) -> str:
    """A reviewed file's name as the page shows it: relative to ``root`` where it lies below."""
    p = Path(file)
    if root is not None:
        try:
            return p.relative_to(root).as_posix()
        except ValueError:
            pass
    return p.as_posix()


def _card(fr: FileReview, pic: str, anchor: str, title: str, links: Links) -> str:
    """One reviewed file: its picture, its parts measured (a sheet: the parts on it, linked to
    their own cards), its findings (repeats of one finding folded into one line)."""
    rows = []
    by_id: dict[str, list] = {}
    for p in fr.parts:
        by_id.setdefault(p.part, []).append(p)
    ids = sorted(by_id, key=natural_key)
    if fr.is_sheet:
        rows.append("<tr><td>parts</td><td>" + ", ".join(
            f"{links.part(pid)}{' x ' + str(len(by_id[pid])) if len(by_id[pid]) > 1 else ''}"
            for pid in ids) + "</td></tr>")
    else:
        for pid in ids:
            ps = by_id[pid]
            p = next((q for q in ps if q.same_as is None), ps[0])

            def mm(v, nd=3):
                return "–" if v is None else f"{v:.{nd}f}"

            rows.append(
                f"<tr><td colspan=2><b>{esc(pid)}</b>{' x ' + str(len(ps)) if len(ps) > 1 else ''}"
                f"{' (measured in ' + esc(p.same_as.split('#')[0]) + ')' if p.same_as else ''}"
                f" {links.show([pid])}</td></tr>"
                f"<tr><td>size</td><td>{p.size_mm[0]:.1f} x {p.size_mm[1]:.1f} mm</td></tr>"
                f"<tr><td>area / cut length</td><td>{p.area_mm2:.1f} mm² / {p.cut_length_mm:.1f} mm"
                "</td></tr>"
                f"<tr><td>narrowest web</td><td>{mm(p.narrowest_web_mm)} mm</td></tr>"
                f"<tr><td>inside radius</td><td>{mm(p.inside_radius_mm)} mm</td></tr>"
                f"<tr><td>smallest hole / slot</td><td>{mm(p.smallest_hole_mm)} /"
                f" {mm(p.slot_width_mm)} mm</td></tr>")
    if fr.utilisation is not None:
        rows.append(f"<tr><td>sheet utilisation</td><td>{fr.utilisation:.1%}</td></tr>")
    groups: dict[tuple, list] = {}
    for f in fr.findings:
        if f.severity is not Severity.INFO:
            groups.setdefault((f.severity.value, f.rule, f.message), []).append(f)
    items = []
    for (sev, rule, message), fs in list(groups.items())[:40]:
        at = [f"({f.x_mm:.1f}, {f.y_mm:.1f})" for f in fs if f.x_mm is not None]
        where = (" at " + ", ".join(at[:6]) + (f" and {len(at) - 6} more" if len(at) > 6 else "")
                 if at else "")
        times = f" <b>x {len(fs)}</b>" if len(fs) > 1 else ""
        items.append(f"<li class='{sev}'>{esc(rule)}: {esc(message)}{times}{esc(where)}</li>")
    more = f"<li>… {len(groups) - 40} more</li>" if len(groups) > 40 else ""
    findings = (f"<ul class='findings'>{''.join(items)}{more}</ul>" if items
                else "<p class='ok'>no findings</p>")
    href = esc(quote(pic))
    return (f"<div class='card' id='{esc(anchor)}'><a href='{href}.svg'><img src='{href}.png'"
            f" alt='{esc(title)}' loading='lazy'></a><div><b>{esc(title)}</b>"
            f" ({fr.process.value}{', sheet' if fr.is_sheet else ''})</div>"
            f"<table>{''.join(rows)}</table>{findings}</div>")


def _review_section(review: Review, links: Links, root: Path | None) -> str:
    """The review's summary (counts, rules, extremes) and every finding in one table."""
    counts = {s: sum(f.severity is s for f in review.findings) for s in Severity}
    summary = []
    for process in Process:
        for attr, label in (("narrowest_web_mm", "narrowest web"),
                            ("inside_radius_mm", "inside radius"),
                            ("smallest_hole_mm", "smallest hole"),
                            ("slot_width_mm", "narrowest slot")):
            e = review.extreme(attr, process)
            if e is not None:
                summary.append(f"<li>{process.value}: {label} {e[0]:.3f} mm ({links.part(e[2])} in"
                               f" {links.part(_rel(e[1], root))})</li>")
    w = review.rules.waterjet
    rules = (f"waterjet: web ≥ {w.min_web_mm:g} mm, inside radius ≥ {w.min_inside_radius_mm:g} mm,"
             f" hole ≥ {w.min_hole_mm:g} mm, slot = {w.slot_width_mm:g} mm, kerf {w.kerf_mm:g} mm;"
             f" rules from {esc(review.rules.source)}")
    out = [f"<p>{count_span(counts[Severity.ERROR], 'error(s)')},"
           f" {count_span(counts[Severity.WARNING], 'warning(s)', bad='warning')}"
           f" and {counts[Severity.INFO]} note(s) in {len(review.files)} file(s). {rules}</p>"
           f"<ul>{''.join(summary)}</ul>"]
    order = {Severity.ERROR: 0, Severity.WARNING: 1}
    shown = sorted((f for f in review.findings if f.severity in order),
                   key=lambda f: (order[f.severity], natural_key(_rel(f.file, root)), f.rule,
                                  natural_key(f.part or ""), f.x_mm or 0.0, f.y_mm or 0.0))
    if shown:
        rows = [[f"<span class='{f.severity.value}'>{f.severity.value}</span>", esc(f.rule),
                 links.part(_rel(f.file, root)), links.part(f.part) if f.part else "",
                 links.text(f.message),
                 "" if f.x_mm is None else f"{f.x_mm:.1f}, {f.y_mm:.1f}",
                 links.show([f.part]) if f.part else ""] for f in shown[:MAX_ROWS]]
        out.append(table(["severity", "rule", "file", "part", "finding", "where (x, y) [mm]", ""],
                         rows, cls="data findings", tall=True))
        if len(shown) > MAX_ROWS:
            out.append(f"<p class='neutral'>… and {len(shown) - MAX_ROWS} more (review.json)</p>")
    return "".join(out)
