"""The review page's tables, built from an output folder's JSON records (pure: dicts in, HTML out).

* :func:`natural_key`: the sort key that puts ``SU2`` before ``SU10`` (cards, BOM rows, findings);
* :class:`Links`: part names to their cards and to the 3-D view (instance ``RU@3`` -> type
  ``RU1`` -> the card that draws ``parts/RU1_mm.dxf``), and part names found in prose;
* one function per section: :func:`verify_section` (``verify.json``: the requirements, pass or
  fail), :func:`fit_section` (``fit.json``: clashes, seating, snap-fits, connectivity),
  :func:`assembly_section` (``assembly.json``: the order replayed on the 3-D parts, its steps);
  the BOM's are in :mod:`fabgen.stages.review_page_bom`.

Every string from a file is escaped where it lands; numbers are formatted with fixed precision,
so the same records give the same bytes.
"""

from __future__ import annotations

import html
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

_DIGITS = re.compile(r"(\d+)")
#: rows a findings table shows before "... N more" (the JSON file has them all)
MAX_ROWS = 200


def natural_key(text: str) -> tuple:
    """Sort key comparing runs of digits as numbers: ``SU2 < SU10``, ``strip-2 < strip-10``.

    Case is folded (then the text itself breaks ties), so the order is total and the same on
    every machine."""
    text = str(text)
    parts = _DIGITS.split(text)
    return (tuple((0, int(p)) if k % 2 else (1, p.casefold()) for k, p in enumerate(parts)),
            text)


def esc(value) -> str:
    """``value`` as text for HTML, in attributes too: quotes escaped, and bytes that are no
    UTF-8 (a file name's) shown as U+FFFD instead of failing the page."""
    text = str(value).encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    return html.escape(text, quote=True)


def count_span(n: int, label: str, *, bad: str = "error") -> str:
    """``n label`` coloured by its count: ``bad`` (error red / warning amber) when n > 0, green
    ('ok') at 0."""
    return f"<span class='{bad if n else 'ok'}'>{n} {esc(label)}</span>"


def verdict(passed: bool | None, yes: str = "pass", no: str = "FAIL") -> str:
    if passed is None:
        return "<span class='neutral'>–</span>"
    return f"<span class='{'ok' if passed else 'error'}'>{yes if passed else no}</span>"


def num(value, fmt: str = ".4g", unit: str = "") -> str:
    """A number formatted with ``fmt`` (``–`` for None or text that is no number)."""
    if value is None or isinstance(value, bool) or not isinstance(value, (int, float)):
        return "–" if value is None else esc(value)
    return f"{value:{fmt}}{unit}"


# ------------------------------------------------------------------------------------ links


@dataclass(frozen=True, slots=True, kw_only=True)
class Links:
    """Where a part name points.

    cards : part type id or reviewed file (posix, relative to the output) -> card anchor id
    instance_type : part instance name (``RU@3``, ``tip_cap``) -> its part type id
    in_view : the node names of wing.glb (what the 3-D view can show)
    """

    cards: Mapping[str, str] = field(default_factory=dict)
    instance_type: Mapping[str, str] = field(default_factory=dict)
    in_view: frozenset[str] = frozenset()

    def type_of(self, name: str) -> str | None:
        return self.instance_type.get(name)

    def instances(self, name: str) -> list[str]:
        """The 3-D view's nodes a name stands for: itself, or a type's instances."""
        if name in self.in_view:
            return [name]
        return sorted((i for i, t in self.instance_type.items() if t == name and i in self.in_view),
                      key=natural_key)

    def part(self, name: str) -> str:
        """One part name (instance, type or file) as a link to its card, if it has one."""
        target = self.type_of(name) or name
        anchor = self.cards.get(target)
        title = f" title='{esc(target)}'" if target != name else ""
        if anchor is None:
            return f"<span class='pname'{title}>{esc(name)}</span>"
        return f"<a class='pname' href='#{esc(anchor)}'{title}>{esc(name)}</a>"

    def show(self, names: Iterable[str]) -> str:
        """A button selecting ``names`` (instances or types) in the 3-D view, or ''."""
        nodes: list[str] = []
        for n in names:
            nodes += [i for i in self.instances(n) if i not in nodes]
        if not nodes:
            return ""
        return (f"<button type='button' class='show3d' data-show='{esc(' '.join(nodes))}'"
                f" title='show in the 3-D view'>3-D</button>")

    def _pattern(self) -> re.Pattern | None:
        words = set(self.instance_type) | set(self.instance_type.values()) | {
            k for k in self.cards if "/" not in k and "." not in k}
        words = {w for w in words if w and w not in ("tube",)}  # "tube" is a word in prose
        if not words:
            return None
        alt = "|".join(re.escape(w) for w in sorted(words, key=lambda w: (-len(w), w)))
        return re.compile(rf"(?<![\w@])(?:{alt})(?![\w@])")

    def names_in(self, text: str) -> list[str]:
        pat = self._pattern()
        return [] if pat is None else list(dict.fromkeys(pat.findall(text)))

    def text(self, text: str) -> str:
        """Prose with every known part name in it linked to its card (the rest escaped)."""
        pat = self._pattern()
        if pat is None:
            return esc(text)
        out, at = [], 0
        for m in pat.finditer(text):
            out += [esc(text[at:m.start()]), self.part(m.group(0))]
            at = m.end()
        return "".join(out) + esc(text[at:])


# ---------------------------------------------------------------------------------- tables


def table(head: Sequence[str], rows: Iterable[Sequence[str] | str], *, cls: str = "data",
          foot: Sequence[str] | None = None, numeric: Sequence[bool] | None = None,
          tall: bool = False) -> str:
    """An HTML table from cells that are HTML already (a row given as one string is a whole
    ``<tr>`` already); ``numeric`` columns right-aligned."""
    def tr(cells, tag="td"):
        if isinstance(cells, str):
            return cells
        return "<tr>" + "".join(
            f"<{tag}{' class=n' if numeric and numeric[k] else ''}>{c}</{tag}>"
            for k, c in enumerate(cells)) + "</tr>"
    rows = list(rows)
    body = "".join(tr(r) for r in rows)
    tail = f"<tfoot>{tr(foot)}</tfoot>" if foot is not None else ""
    box = "scroll tall" if tall and len(rows) > 24 else "scroll"  # long: scrolls in its box
    return (f"<div class='{box}'><table class='{cls}'><thead>{tr(head, 'th')}</thead>"
            f"<tbody>{body}</tbody>{tail}</table></div>")


_UNIT_SUFFIXES = (("_mm2", "mm²"), ("_mm3", "mm³"), ("_mm", "mm"), ("_kg", "kg"), ("_g", "g"),
                  ("_s", "s"), ("_pa", "Pa"), ("_n", "N"), ("_hz", "Hz"))


def header(key: str) -> str:
    """A JSON key as a column header with its unit: ``mass_total_g`` -> ``mass total [g]``."""
    for suffix, unit in _UNIT_SUFFIXES:
        if key.endswith(suffix) and len(key) > len(suffix):
            return f"{key[:-len(suffix)].replace('_', ' ')} [{unit}]"
    return key.replace("_", " ")


def _cell(value) -> str:
    if isinstance(value, float):
        return num(value, ".4g")
    if isinstance(value, (list, tuple)) and all(isinstance(v, (int, float)) for v in value):
        return " x ".join(num(v, ".4g") for v in value)
    return esc("" if value is None else value)


def _sorted_rows(rows: list[dict], key: str, group: Sequence[str] = ()) -> list[dict]:
    """Rows in natural order of ``key`` within groups of ``group`` keys (groups keep the order
    they first appear in): the BOM's rib, stringer, spar, tip cap, skin runs stay together."""
    first: dict[tuple, int] = {}
    for r in rows:
        first.setdefault(tuple(str(r.get(g, "")) for g in group), len(first))
    return sorted(rows, key=lambda r: (first[tuple(str(r.get(g, "")) for g in group)],
                                       natural_key(str(r.get(key, "")))))


def _rows(value) -> list[dict]:
    return [r for r in value if isinstance(r, dict)] if isinstance(value, list) else []


def _sum(rows: list[dict], key: str) -> float | None:
    vals = [r[key] for r in rows if isinstance(r.get(key), (int, float))
            and not isinstance(r.get(key), bool)]
    return sum(vals) if vals else None


def _extra_keys(rows: list[dict], known: Iterable[str]) -> list[str]:
    known = set(known)
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in known and k not in keys
                 and not isinstance(r[k], (dict, list))]
    return keys


# ---------------------------------------------------------------------------------- verify


def _display(value, unit: str) -> tuple[float | None, str]:
    """An SI value in the unit a reader expects: Pa -> MPa, m -> mm."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return None, unit
    if unit == "Pa":
        return value / 1e6, "MPa"
    if unit == "m":
        return value * 1e3, "mm"
    return float(value), unit


def verify_counts(verify) -> tuple[int, int]:
    """(requirements failed, requirements checked) of a verify.json."""
    reqs = _rows(verify.get("requirements")) if isinstance(verify, dict) else []
    return sum(r.get("passed") is False for r in reqs), len(reqs)


def verify_section(verify, links: Links) -> str:
    """verify.json's requirements: value, limit, unit, pass or FAIL, what was checked."""
    if not isinstance(verify, dict):
        return "<p class='neutral'>verify.json holds no requirements.</p>"
    reqs = _rows(verify.get("requirements"))
    failed, n = verify_counts(verify)
    rows = []
    for r in reqs:
        value, unit = _display(r.get("value"), str(r.get("unit", "")))
        limit, _ = _display(r.get("limit"), str(r.get("unit", "")))
        rel = {"max": "≤", "min": "≥"}.get(str(r.get("kind", "")), esc(r.get("kind", "")))
        rows.append([esc(r.get("name", "")), num(value), f"{rel} {num(limit)}",
                     esc(unit if unit != "-" else ""), verdict(r.get("passed")),
                     links.text(str(r.get("detail", "")))])
    head = ["requirement", "value", "limit", "unit", "result", "detail"]
    summary = (f"<p><span class='error'>{failed} of {n} requirement(s) FAIL</span></p>" if failed
               else f"<p><span class='ok'>all {n} requirement(s) pass</span></p>")
    return summary + table(head, rows, numeric=[False, True, True, False, False, False],
                           cls="data verify")


# ------------------------------------------------------------------------------------- fit

_FIT_LINE = re.compile(r"^(?P<what>[^:]+): (?P<a>\S+) / (?P<b>\S+) at \((?P<x>[^,]+), (?P<y>[^,]+),"
                       r" (?P<z>[^)]+)\) mm \((?P<value>[^)]*)\)$")


def fit_problems(fit) -> int:
    """The fit check's failures counted: findings, extra pieces, unseated crossings."""
    if not isinstance(fit, dict):
        return 0
    findings = fit.get("findings") if isinstance(fit.get("findings"), list) else []
    pieces = fit.get("connected_pieces")
    return len(findings) + (pieces - 1 if isinstance(pieces, int) and pieces > 1 else 0)


def _of(done, total) -> tuple[str, bool | None]:
    if not isinstance(done, int) or not isinstance(total, int):
        return "–", None
    return f"{done} / {total}", done == total


def fit_section(fit, links: Links) -> str:
    """fit.json: the counts (clashes, crossings seated, snap-fits, pieces) and every finding
    with its two parts linked to their cards and to the 3-D view."""
    if not isinstance(fit, dict):
        return "<p class='neutral'>fit.json holds no fit check.</p>"
    seated, seated_ok = _of(fit.get("crossings_seated"), fit.get("crossings"))
    snaps, snaps_ok = _of(fit.get("snap_fits_engaged"), fit.get("snap_fits"))
    clashes = fit.get("clashes")
    pieces = fit.get("connected_pieces")
    unseated = fit.get("unseated_nodes") if isinstance(fit.get("unseated_nodes"), list) else []
    findings = [str(f) for f in fit.get("findings") or []]
    kinds: dict[str, int] = {}
    for f in findings:
        what = f.split(":", 1)[0]
        kinds[what] = kinds.get(what, 0) + 1
    rows = [
        ["clashes", f"{num(clashes, 'd')} in {num(fit.get('pairs_tested'), 'd')} pairs tested"
         f" (overlap > {num(fit.get('overlap_tolerance_mm3'), 'g')} mm³)",
         verdict(clashes == 0 if isinstance(clashes, int) else None, "none", "CLASH")],
        ["crossings seated", f"{seated} (gap ≤ {num(fit.get('gap_tolerance_mm'), 'g')} mm)",
         verdict(seated_ok)],
        ["unseated crossings (lattice nodes)",
         esc(", ".join(map(str, unseated[:30])) + (" …" if len(unseated) > 30 else "")) or "none",
         verdict(not unseated)],
        ["snap-fit latches engaged", snaps, verdict(snaps_ok)],
        ["joints checked", f"{num(fit.get('joints_checked'), 'd')}"
         f" ({num(fit.get('joint_pairs'), 'd')} part pairs)", verdict(None)],
        ["connected pieces", num(pieces, "d"),
         verdict(pieces == 1 if isinstance(pieces, int) else None, "one piece", "APART")],
        ["solid / outline volume", f"{num(fit.get('solid_volume_mm3'), '.0f')} /"
         f" {num(fit.get('outline_volume_mm3'), '.0f')} mm³", verdict(None)],
    ]
    ok = fit.get("ok")
    said = (verdict(ok, "the fit check passes", "the fit check FAILS") if isinstance(ok, bool)
            else "")
    out = [f"<p>The parts extruded and placed in 3-D: {said}"
           + (" — " + ", ".join(f"<span class='error'>{esc(k)}: {n}</span>"
                                    for k, n in sorted(kinds.items())) if kinds else "") + "</p>",
           table(["check", "found", "result"], ([esc(a), b, c] for a, b, c in rows), cls="data kv")]
    if findings:
        out.append(findings_table(findings, links))
    return "".join(out)


def findings_table(findings: Sequence[str], links: Links) -> str:
    """The fit check's findings, naturally sorted by kind and parts."""
    def parsed(f):
        return _FIT_LINE.match(f)

    order = sorted(findings, key=lambda f: (f.split(":", 1)[0], natural_key(f)))
    rows = []
    for f in order[:MAX_ROWS]:
        m = parsed(f)
        if m is None:
            rows.append([esc(f.split(":", 1)[0]), links.text(f), "", "",
                         links.show(links.names_in(f))])
            continue
        a, b = m["a"], m["b"]
        rows.append([f"<span class='error'>{esc(m['what'])}</span>",
                     f"{links.part(a)} / {links.part(b)}",
                     esc(f"{m['x']}, {m['y']}, {m['z']}"),
                     esc(m["value"].replace("mm^3", "mm³")), links.show([a, b])])
    more = (f"<p class='neutral'>… and {len(order) - MAX_ROWS} more (fit.json)</p>"
            if len(order) > MAX_ROWS else "")
    return (f"<h3 id='fit-findings'>Fit findings ({len(findings)})</h3>"
            + table(["finding", "parts", "where (x, y, z) [mm]", "measured", ""], rows,
                    cls="data findings", tall=True) + more)


# -------------------------------------------------------------------------------- assembly


def assembly_section(assembly, bom, links: Links, href: str | None) -> str:
    """assembly.json: whether the order replays on the 3-D parts (what was checked, every
    problem with its parts linked) and the numbered steps; ``href`` the assembly page."""
    out = []
    if href:
        out.append(f"<p>The illustrated order: <a href='{esc(href)}'>{esc(href.rsplit('/', 1)[-1])}"
                   "</a>.</p>")
    if isinstance(assembly, dict):
        problems = [str(p) for p in assembly.get("problems") or []]
        ok = assembly.get("buildable")
        said = verdict(ok if isinstance(ok, bool) else None, "the order replays on the 3-D parts",
                       "the order does NOT replay on the 3-D parts")
        out.append(f"<p>{said} — {count_span(len(problems), 'problem(s)')}</p>")
        checked = [str(c) for c in assembly.get("checked") or []]
        if checked:
            out.append("<ul class='checked'>" + "".join(f"<li>{esc(c)}</li>" for c in checked)
                       + "</ul>")
        if problems:
            out.append("<h3 id='build-problems'>Problems</h3>" + table(
                ["problem", ""], ([links.text(p), links.show(links.names_in(p))]
                                  for p in problems[:MAX_ROWS]), cls="data findings", tall=True))
    steps = _rows(assembly.get("steps")) if isinstance(assembly, dict) else []
    if steps:
        rows = []
        for s in steps:
            moves = _rows(s.get("moves"))
            names = [str(m.get("part", "")) for m in moves]
            hw = s.get("hardware") if isinstance(s.get("hardware"), dict) else {}
            rows.append([num(s.get("number"), "d"), esc(s.get("title", "")),
                         ", ".join(links.part(n) for n in names),
                         esc(", ".join(f"{v} {k}" for k, v in sorted(hw.items()))),
                         esc(s.get("fixture", "")), num(_minutes(s.get("time_s")), ".1f"),
                         links.show(names)])
        total = sum(s["time_s"] for s in steps if isinstance(s.get("time_s"), (int, float)))
        out.append(f"<details><summary>{len(steps)} steps, about {total / 3600.0:.1f} h</summary>"
                   + table(["step", "title", "parts", "hardware", "fixture", "time [min]", ""],
                           rows, numeric=[True, False, False, False, False, True, False],
                           foot=["", "total", "", "", "", num(total / 60.0, ".0f"), ""])
                   + "</details>")
    elif isinstance(bom, dict) and _rows(bom.get("assembly")):
        steps = _rows(bom["assembly"])
        rows = [[num(s.get("step"), "d"), esc(s.get("title", "")),
                 ", ".join(links.part(str(n)) for n in s.get("parts") or []),
                 num(_minutes(s.get("time_s")), ".1f")] for s in steps]
        out.append(table(["step", "title", "parts", "time [min]"], rows))
    return "".join(out) or "<p class='neutral'>no assembly order in this output.</p>"


def _minutes(seconds):
    return seconds / 60.0 if isinstance(seconds, (int, float)) else None
