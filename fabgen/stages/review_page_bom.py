"""The review page's bill of materials: bom.json as readable tables (pure: dicts in, HTML out).

Parts (one row per type, natural order within each process, material and thickness, which head
their run), hardware, sheets and the totals; every column's unit in its header, a totals row
under each table, part ids linked to their cards and to the 3-D view.
"""

from __future__ import annotations

from collections.abc import Mapping

from fabgen.stages.review_page_tables import (Links, _cell, _extra_keys, _rows, _sorted_rows, _sum,
                                              esc, header, natural_key, num, table)


def bom_parts_table(rows: list[dict], links: Links) -> str:
    """The cut parts: one row per type in natural order, under a row per process, material and
    thickness (they are long and shared); units in the header; a totals row (quantity, mass)."""
    group = ("process", "material", "thickness_mm")
    rows = _sorted_rows(rows, "id", group + ("kind",))
    known = ("id", "kind", "quantity", "area_mm2", "cut_length_mm", "pierces", "mass_g",
             "mass_total_g", "looks_like", "dxf", *group)
    extra = _extra_keys(rows, known)
    head = ["id", "kind", "qty", "area [mm²]", "cut length [mm]", "pierces", "mass each [g]",
            "mass total [g]", *(header(k) for k in extra), "note", ""]
    numeric = [False, False] + [True] * 6 + [True] * len(extra) + [False, False]

    def note(r):
        like = [x for x in r.get("looks_like") or [] if isinstance(x, dict)]
        return "; ".join(f"looks like {links.part(str(x.get('id', '')))}"
                         f" ({num(x.get('outline_distance_mm'), '.2f')} mm)" for x in like)
    body: list = []
    last = None
    for r in rows:
        g = tuple(str(r.get(k)) for k in group)
        if g != last:  # a full-width row naming what the rows below share
            last = g
            body.append(f"<tr class='group'><td colspan={len(head)}>{esc(r.get('process', ''))}:"
                        f" {esc(r.get('material', ''))}, {num(r.get('thickness_mm'), 'g')} mm"
                        "</td></tr>")
        body.append([links.part(str(r.get("id", ""))),
                     esc(str(r.get("kind", "")).replace("_", " ")), num(r.get("quantity"), "d"),
                     num(r.get("area_mm2"), ".0f"), num(r.get("cut_length_mm"), ".0f"),
                     num(r.get("pierces"), "d"), num(r.get("mass_g"), ".2f"),
                     num(r.get("mass_total_g"), ".2f"), *(_cell(r.get(k)) for k in extra),
                     note(r), links.show([str(r.get("id", ""))])])
    foot = ["total", f"{len(rows)} types", num(_sum(rows, "quantity"), "d"), "", "", "", "",
            num(_sum(rows, "mass_total_g"), ".2f"), *([""] * len(extra)), "", ""]
    return table(head, body, foot=foot, numeric=numeric, cls="data bom")


def bom_hardware_table(rows: list[dict]) -> str:
    rows = _sorted_rows(rows, "item")
    known = ("item", "size", "quantity", "mass_g", "mass_total_g", "counted_from")
    extra = _extra_keys(rows, known)
    head = ["item", "size", "qty", "mass each [g]", "mass total [g]", *(header(k) for k in extra),
            "counted from"]
    numeric = [False, False, True, True, True, *([True] * len(extra)), False]
    body = [[esc(r.get("item", "")), esc(r.get("size", "")), num(r.get("quantity"), "d"),
             num(r.get("mass_g"), ".3g"), num(r.get("mass_total_g"), ".2f"),
             *(_cell(r.get(k)) for k in extra), esc(r.get("counted_from", ""))] for r in rows]
    foot = ["total", "", num(_sum(rows, "quantity"), "d"), "",
            num(_sum(rows, "mass_total_g"), ".2f"), *([""] * len(extra)), ""]
    return table(head, body, foot=foot, numeric=numeric, cls="data bom")


def bom_sheets_table(rows: list[dict], links: Links) -> str:
    rows = _sorted_rows(rows, "dxf", ("stock",))
    head = ["file", "stock", "size [mm]", "parts", "utilisation [%]", "cut length [m]",
            "pierces", "cut time [min]"]
    numeric = [False, False, False, True, True, True, True, True]

    def minutes(v):
        return num(v / 60.0, ".1f") if isinstance(v, (int, float)) else "–"

    def metres(v):
        return num(v / 1000.0, ".2f") if isinstance(v, (int, float)) else "–"

    body = [[links.part(str(r.get("dxf", ""))), esc(r.get("stock", "")), _cell(r.get("size_mm")),
             num(r.get("parts"), "d"),
             num(100.0 * r["utilisation"], ".1f") if isinstance(r.get("utilisation"), (int, float))
             else "–", metres(r.get("cut_length_mm")), num(r.get("pierces"), "d"),
             minutes(r.get("cut_time_s"))] for r in rows]
    foot = ["total", f"{len(rows)} sheets", "", num(_sum(rows, "parts"), "d"), "",
            metres(_sum(rows, "cut_length_mm")), num(_sum(rows, "pierces"), "d"),
            minutes(_sum(rows, "cut_time_s"))]
    return table(head, body, foot=foot, numeric=numeric, cls="data bom")


#: the order totals are listed in (others follow, in natural order)
_TOTALS_ORDER = ("lattice_mass_g", "tip_cap_mass_g", "skin_mass_g", "hardware_mass_g", "mass_g",
                 "part_types", "parts", "strip_types", "strips", "hardware_items",
                 "waterjet_sheets", "waterjet_cut_length_mm", "waterjet_pierces",
                 "waterjet_cut_time_s", "film_sheets", "film_cut_length_mm", "steps",
                 "assembly_time_s", "paper_assembly_time_s")


def totals_table(totals: Mapping) -> str:
    """bom.json's totals, each with its unit (cut lengths in m, times in h)."""
    rows = []
    first = {k: n for n, k in enumerate(_TOTALS_ORDER)}
    for key in sorted(totals, key=lambda k: (first.get(k, len(first)), natural_key(k))):
        v = totals[key]
        if isinstance(v, (dict, list)):
            continue
        label, value, unit = key.replace("_", " "), _cell(v), ""
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            if key.endswith("_length_mm"):
                label, value, unit = key[:-3].replace("_", " "), num(v / 1000.0, ".2f"), "m"
            elif key.endswith("_time_s"):
                label, value, unit = key[:-2].replace("_", " "), num(v / 3600.0, ".2f"), "h"
            elif key.endswith("_g"):
                label, value, unit = key[:-2].replace("_", " "), num(v, ".1f"), "g"
            else:
                value = num(v, "d" if isinstance(v, int) else ".4g")
        rows.append([esc(label), value, unit])
    return table(["total", "value", "unit"], rows, numeric=[False, True, False], cls="data kv")


def bom_section(bom, links: Links) -> str:
    """The bill of materials as readable tables: parts, hardware, sheets, totals."""
    if not isinstance(bom, dict):
        return "<p class='neutral'>bom.json holds no table of items.</p>"
    out = []
    parts, hardware, sheets = (_rows(bom.get(k)) for k in ("parts", "hardware", "sheets"))
    if parts:
        out.append("<h3>Cut parts</h3>" + bom_parts_table(parts, links))
    if hardware:
        out.append("<h3>Hardware</h3>" + bom_hardware_table(hardware))
    if sheets:
        out.append("<h3>Sheets</h3>" + bom_sheets_table(sheets, links))
    if isinstance(bom.get("totals"), dict):
        out.append("<h3>Totals</h3>" + totals_table(bom["totals"]))
    if not out:  # an older or foreign bom.json: its first list of records, as it is
        rows = next((_rows(v) for v in bom.values() if _rows(v)), [])
        if not rows:
            return "<p class='neutral'>bom.json holds no table of items.</p>"
        keys = _extra_keys(rows, ())
        out.append(table([header(k) for k in keys], [[_cell(r.get(k)) for k in keys]
                                                      for r in rows], cls="data bom"))
    return "".join(out)
