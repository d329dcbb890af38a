"""The BOM and assembly stage of ``fabgen generate``: bom.csv, bom.json, assembly.md,
assembly.html and the step pictures assembly/step-NN.png.

The numbers come from :mod:`fabgen.bom`; this module lays them out. assembly.md and
assembly.html are rendered from one list of blocks, so they hold the same text; the HTML embeds
the pictures (self-contained). A step picture is the sub-assembly after that step drawn from
the placed parts of the 3-D wing (each outline, cut-outs and holes through its placement; the
tube, tip cap and skin strips from their geometry) in one fixed view from behind the trailing
edge, above the root, the wing turned as the step has it (``wing_up``): parts already in place
grey, the step's new parts in their kind's colour, the cable ties the step makes marked in
orange. All segments are projected once per orientation (numpy) and each picture is a few lines
on one reused figure. The first step of each kind of joint also shows a close-up of that joint
drawn from the placed parts (assembly/joint-*.png, :mod:`fabgen.stages.joint_pictures`).
"""

from __future__ import annotations

import base64
import csv
import html
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely

from fabgen.bom import PAPER_STEPS, TIP_CAP, TUBE, Bom, build_bom
from fabgen.stages.output import Stage

#: picture size [in] and resolution [1/in]
PICTURE_IN = (7.0, 3.4)
PICTURE_DPI = 100
#: outlines simplified to this for the pictures [mm] (well under a pixel)
PICTURE_TOLERANCE_MM = 0.3
#: view direction (towards the eye) in the wing frame: behind the trailing edge, root side, above
VIEW_EYE = (0.60, -0.50, 0.35)
OLD_COLOUR = "#b8b8b8"
NEW_COLOURS = {"rib_upper": "#c83c32", "rib_lower": "#962823", "stringer_upper": "#326ec8",
               "stringer_lower": "#235096", "spar_sheet": "#3ca050", "torque_tube": "#303030",
               "tip_cap": "#be9628", "skin": "#9467bd", "rib_inner": "#e0786e",
               "stringer_inner": "#6e9be0"}


@dataclass(frozen=True, slots=True, kw_only=True)
class BomResult:
    """What the BOM stage produced: the BOM and the files written."""

    bom: Bom
    files: tuple[str, ...]
    #: waits for the step pictures and writes assembly.md / .html (once; see write_bom)
    finish: object = None


# ----------------------------------------------------------------------------- tables


def _r(v: float, nd: int = 3) -> float:
    return round(float(v), nd) + 0.0


def bom_record(bom: Bom) -> dict:
    """bom.json."""
    t = bom.totals
    return {
        "units": {"length": "mm", "area": "mm^2", "mass": "g", "time": "s"},
        "parts": [{"id": r.part_id, "kind": r.kind, "process": r.process, "material": r.material,
                   "thickness_mm": r.thickness_mm, "dxf": r.dxf, "quantity": r.quantity,
                   "area_mm2": _r(r.area_mm2), "cut_length_mm": _r(r.cut_length_mm),
                   "pierces": r.pierces, "mass_g": _r(r.mass_each_g, 4),
                   "mass_total_g": _r(r.mass_total_g, 4),
                   "looks_like": [{"id": t, "outline_distance_mm": _r(d, 3)}
                                  for t, d in r.looks_like]} for r in bom.parts],
        "hardware": [{"item": h.item, "quantity": h.quantity, "size": h.size,
                      "counted_from": h.counted_from, "mass_g": _r(h.mass_each_g, 4),
                      "mass_total_g": _r(h.mass_total_g, 4),
                      **({"length_mm": _r(h.length_mm)} if h.length_mm is not None else {})}
                     for h in bom.hardware],
        "sheets": [{"stock": s.stock, "dxf": s.dxf, "size_mm": list(s.size_mm),
                    "utilisation": _r(s.utilisation, 4), "parts": s.parts,
                    "cut_length_mm": _r(s.cut_length_mm), "pierces": s.pierces,
                    "cut_time_s": None if s.cut_time_s is None else _r(s.cut_time_s, 1)}
                   for s in bom.sheets],
        "totals": {k: (_r(v, 4) if isinstance(v, float) else v) for k, v in t.items()},
        "assembly": [{"step": s.number, "paper_steps": list(s.paper), "title": s.title,
                      "parts": list(s.parts), "joints": len(s.joints),
                      "hardware": [{"item": i, "quantity": q} for i, q in s.hardware],
                      "time_s": _r(s.time_s, 1)} for s in bom.steps],
    }


def rib_kits(bom: Bom) -> dict[str, dict[str, int]]:
    """Per rib step, the part types it takes and how many of each."""
    kits = {}
    for s in bom.steps:
        if s.title.startswith("Rib "):
            kit: dict[str, int] = {}
            for m in s.moves:
                kit[m.type_id] = kit.get(m.type_id, 0) + 1
            kits[s.title] = dict(sorted(kit.items()))
    return kits


def assembly_record(bom: Bom, joints) -> dict:
    """assembly.json: the order as moves a technician (or a robot) carries out, wing frame,
    with what each step makes and uses, and whether the replay on the solids passed."""
    from fabgen.joints import KINDS

    types: dict[str, str] = {}
    for s in bom.steps:
        types.update({m.part: m.type_id for m in s.moves})
    kits = rib_kits(bom)
    return {
        "units": "mm", "frame": "wing: x chordwise from the leading edge, y spanwise from the"
                                " root, z up",
        "buildable": not bom.problems, "problems": list(bom.problems),
        "checked": ["every part moves along its direction from clear air to its seat without"
                    " passing through a part in place (a snap-fit's barb by its depth only)",
                    "after every step every part is held (fixture, a joint made, or gravity"
                    " into a seat in the step's orientation)",
                    "every tie hole of a tie made in a step is in sight from open space",
                    "the tube goes in before the bearings that close round it"],
        "instance_types": dict(sorted(types.items())),
        "kits": kits,
        "steps": [{"number": s.number, "title": s.title, "paper_steps": list(s.paper),
                   "fixture": s.fixture, "wing_up": list(s.wing_up),
                   "moves": [{"part": m.part, "type": m.type_id,
                              "direction": None if m.direction is None else list(m.direction)}
                             for m in s.moves],
                   "joints": [{"row": int(r), "kind": KINDS[joints.kind[r]].value,
                               "at_mm": [_r(float(v), 3) for v in joints.position_mm[r]]}
                              for r in s.joints],
                   "hardware": {i: q for i, q in s.hardware}, "time_s": _r(s.time_s, 1)}
                  for s in bom.steps],
    }


def _alike(r) -> str:
    """A part row's look-alike warning ("" for none)."""
    if not r.looks_like:
        return ""
    return ("looks like " + ", ".join(f"{t} ({d:.2f} mm)" for t, d in r.looks_like)
            + ": tell them apart by the etched id")


CSV_HEADER = ("section", "id", "kind", "process", "material", "thickness_mm", "file", "quantity",
              "area_mm2", "cut_length_mm", "pierces", "mass_each_g", "mass_total_g", "note")


def bom_csv(bom: Bom) -> str:
    """bom.csv: parts, hardware, sheets and totals, one table."""
    from fabgen.stages.output import spreadsheet_safe

    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")

    def put(row) -> None:  # every cell, spec text included, reaches a spreadsheet as text
        writer.writerow([spreadsheet_safe(c) for c in row])

    put(CSV_HEADER)
    for r in bom.parts:
        put(("part", r.part_id, r.kind, r.process, r.material, f"{r.thickness_mm:g}",
                    r.dxf, r.quantity, f"{r.area_mm2:.2f}", f"{r.cut_length_mm:.1f}", r.pierces,
                    f"{r.mass_each_g:.3f}", f"{r.mass_total_g:.3f}", _alike(r)))
    for h in bom.hardware:
        note = h.size + (f", length {h.length_mm:.1f} mm" if h.length_mm is not None else "")
        put(("hardware", h.item, "", "", "", "", "", h.quantity, "", "", "",
                    f"{h.mass_each_g:.3f}", f"{h.mass_total_g:.3f}",
                    f"{note}; from {h.counted_from}"))
    for s in bom.sheets:
        note = f"{s.size_mm[0]:g} x {s.size_mm[1]:g} mm, {s.parts} parts, {s.utilisation:.1%} used"
        if s.cut_time_s is not None:
            note += f", cut {s.cut_time_s / 60:.1f} min"
        put(("sheet", Path(s.dxf).stem, s.stock, "", "", "", s.dxf, 1, "",
                    f"{s.cut_length_mm:.1f}", s.pierces, "", "", note))
    for k, v in bom.totals.items():
        put(("total", k, "", "", "", "", "", "", "", "", "", "", "",
                    f"{v:.3f}" if isinstance(v, float) else str(v)))
    return buf.getvalue()


def _hm(seconds: float) -> str:
    m = int(round(seconds / 60))
    return f"{m // 60} h {m % 60:02d} min"


def _doc(bom: Bom, name: str, pictures: dict[int, str],
         closeups: dict[int, list[tuple[str, str]]] | None = None) -> list[tuple]:
    """The assembly document as blocks: ("h", level, text), ("p", text),
    ("table", header, rows), ("img", file, alt), ("ul", items); ``closeups``: per step, the
    joint close-ups (file, caption) shown after its picture."""
    t = bom.totals
    out: list[tuple] = [("h", 1, f"{name}: bill of materials and assembly")]
    out.append(("p", f"{t['parts']} cut parts of {t['part_types']} types, {t['strips']} skin"
                     f" strips, {t['hardware_items']} hardware items. Mass: lattice"
                     f" {t['lattice_mass_g']:.1f} g (cut outlines) + tip cap"
                     f" {t['tip_cap_mass_g']:.1f} g + skin {t['skin_mass_g']:.1f} g"
                     f" (strips) + hardware {t['hardware_mass_g']:.1f} g = {t['mass_g']:.1f} g."
                     f" Waterjet: {t['waterjet_sheets']} sheet(s),"
                     f" {t['waterjet_cut_length_mm'] / 1000:.2f} m of cut,"
                     f" {t['waterjet_pierces']} pierces, about {_hm(t['waterjet_cut_time_s'])}."
                     f" Assembly: {t['steps']} steps, about {_hm(t['assembly_time_s'])}"
                     f" (the paper: {_hm(t['paper_assembly_time_s'])})."))
    out.append(("h", 2, "Parts"))
    out.append(("table", ("id", "kind", "process", "thickness mm", "file", "qty", "area mm²",
                          "cut mm", "pierces", "g each", "g total", "note"),
                [(r.part_id, r.kind, r.process, f"{r.thickness_mm:g}", r.dxf, str(r.quantity),
                  f"{r.area_mm2:.0f}", f"{r.cut_length_mm:.0f}", str(r.pierces),
                  f"{r.mass_each_g:.2f}", f"{r.mass_total_g:.2f}", _alike(r))
                 for r in bom.parts]))
    out.append(("h", 2, "Hardware"))
    out.append(("table", ("item", "qty", "size", "counted from", "g each", "g total"),
                [(h.item, str(h.quantity), h.size + (f", {h.length_mm:.1f} mm long"
                                                    if h.length_mm is not None else ""),
                  h.counted_from, f"{h.mass_each_g:.2f}", f"{h.mass_total_g:.2f}")
                 for h in bom.hardware]))
    out.append(("h", 2, "Sheets"))
    out.append(("table", ("file", "stock", "size mm", "parts", "used", "cut mm", "pierces",
                          "cut time"),
                [(s.dxf, s.stock, f"{s.size_mm[0]:g} x {s.size_mm[1]:g}", str(s.parts),
                  f"{s.utilisation:.0%}", f"{s.cut_length_mm:.0f}", str(s.pierces),
                  "" if s.cut_time_s is None else f"{s.cut_time_s / 60:.1f} min")
                 for s in bom.sheets]))
    out.append(("h", 2, "Assembly order"))
    out.append(("p", "The paper's sequence: " + "; ".join(f"({k}) {v}" for k, v in
                                                         PAPER_STEPS.items())
                + ". Times are estimates from the spec's [assembly] hand times."))
    out.append(("p", "Everything is built in a build stand: the spar sheet pieces clamped flat"
                     " by their root and tip ends and the torque tube held coaxial in the same"
                     " stand, nothing under the wing, so both faces stay open and the wing is"
                     " never turned over. Each rib goes on with its stringer cells and is tied"
                     " at once. "
                + ("The order is replayed on the 3-D parts (assembly.json): every part moves"
                   " in from clear air without passing through a placed part, every placed"
                   " part is held after every step, every tie hole is in sight when it is"
                   " tied, and the tube is the spine the bearings close round."
                   if not bom.problems else
                   f"The replay of this order on the 3-D parts FAILS ({len(bom.problems)}"
                   " problem(s)): " + "; ".join(bom.problems[:5]) + ".")))
    kits = rib_kits(bom)
    if kits:
        out.append(("h", 3, "Kits, rib by rib"))
        out.append(("table", ("step", "part types (quantity)"),
                    [(title, ", ".join(f"{t} x {q}" for t, q in sorted(kit.items())))
                     for title, kit in kits.items()]))
    for s in bom.steps:
        out.append(("h", 3, f"Step {s.number}: {s.title} ({_hm(s.time_s)})"))
        out.append(("p", s.action + " Paper step " + ", ".join(f"({p})" for p in s.paper)
                    + "."))
        items = []
        if s.moves:
            items.append(f"parts ({len(s.moves)}), in this order: "
                         + ", ".join(f"{m.part} ({m.type_id}{_way(m.direction)})"
                                     for m in s.moves))
        if len(s.joints):
            items.append(f"joints made: {len(s.joints)}")
        for item, q in s.hardware:
            items.append(f"{q} x {item}")
        out.append(("ul", items))
        if s.number in pictures:
            out.append(("img", pictures[s.number], f"step {s.number}: the sub-assembly after it,"
                                                   " new parts in colour"))
        for file, caption in (closeups or {}).get(s.number, ()):
            out.append(("img", file, caption))
    return out


def _way(direction) -> str:
    """A move's direction in words."""
    if direction is None:
        return ", wrapped"
    words = {(0, 0, -1): "down", (0, 0, 1): "up", (0, 1, 0): "in from the root",
             (0, -1, 0): "in from the tip", (1, 0, 0): "aft", (-1, 0, 0): "forward"}
    return ", " + words.get(tuple(int(round(v)) for v in direction), str(direction))


def _markdown(blocks) -> str:
    lines = []
    for b in blocks:
        if b[0] == "h":
            lines += ["#" * b[1] + " " + b[2], ""]
        elif b[0] == "p":
            lines += [b[1], ""]
        elif b[0] == "ul":
            lines += [f"* {i}" for i in b[1]] + [""]
        elif b[0] == "img":
            lines += [f"![{b[2]}]({b[1]})", ""]
        elif b[0] == "table":
            lines.append("| " + " | ".join(b[1]) + " |")
            lines.append("|" + "|".join("---" for _ in b[1]) + "|")
            lines += ["| " + " | ".join(row) + " |" for row in b[2]]
            lines.append("")
    return "\n".join(lines)


def _html(blocks, images: dict[str, bytes], title: str) -> str:
    e = html.escape
    body = []
    for b in blocks:
        if b[0] == "h":
            body.append(f"<h{b[1]}>{e(b[2])}</h{b[1]}>")
        elif b[0] == "p":
            body.append(f"<p>{e(b[1])}</p>")
        elif b[0] == "ul":
            body.append("<ul>" + "".join(f"<li>{e(i)}</li>" for i in b[1]) + "</ul>")
        elif b[0] == "img":
            data = base64.b64encode(images[b[1]]).decode("ascii")
            body.append(f'<img alt="{e(b[2])}" src="data:image/png;base64,{data}">')
        elif b[0] == "table":
            head = "".join(f"<th>{e(h)}</th>" for h in b[1])
            rows = "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>"
                           for row in b[2])
            body.append(f"<table><tr>{head}</tr>{rows}</table>")
    style = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em}"
             "table{border-collapse:collapse;font-size:90%}td,th{border:1px solid #ccc;"
             "padding:2px 6px;text-align:left}img{max-width:100%}")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{e(title)}</title><style>{style}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")


# --------------------------------------------------------------------------- pictures


def _view_basis() -> tuple[np.ndarray, np.ndarray]:
    """(right, up) unit vectors of the picture in the wing frame."""
    eye = np.array(VIEW_EYE, dtype=np.float64)
    eye /= np.linalg.norm(eye)
    right = np.cross(-eye, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return right, np.cross(right, -eye)


def _closed(ring: np.ndarray) -> np.ndarray:
    """A ring (n, d) with its first point repeated at the end."""
    return np.concatenate([ring, ring[:1]])


def picture_lines(placed, wing, skin=None) -> dict[str, tuple[list[np.ndarray], str]]:
    """{instance name: (polylines, each (m, 3) in the wing frame [mm]; colour key)}."""
    out = {}
    simple = {tid: shapely.simplify(poly, PICTURE_TOLERANCE_MM)
              for tid, poly in placed.type_polygons.items()}
    for k in range(placed.n_parts):
        poly = simple[placed.type_ids[k]]
        m = placed.matrices[k]
        lines = [np.asarray(ring.coords)[:, :2] @ m[:3, :2].T + m[:3, 3]
                 for ring in [poly.exterior, *poly.interiors]]
        out[placed.names[k]] = (lines, placed.kinds[k])
    xt, zt = wing.grid.tube_axis_x_mm, wing.grid.tube_axis_z_mm
    if TUBE in placed.names:
        bb = placed.solids[placed.names.index(TUBE)].bounding_box()
        r = wing.spec.torque_tube.outer_diameter_mm / 2
        a = np.linspace(0, 2 * np.pi, 25)
        lines = [np.column_stack([xt + r * np.cos(a), np.full_like(a, y), zt + r * np.sin(a)])
                 for y in (bb[1], bb[4])]
        lines += [np.array([[xt + dx, bb[1], zt + dz], [xt + dx, bb[4], zt + dz]])
                  for dx, dz in ((r, 0), (-r, 0), (0, r), (0, -r))]
        out[TUBE] = (lines, "torque_tube")
    if TIP_CAP in placed.names:
        bb = placed.solids[placed.names.index(TIP_CAP)].bounding_box()
        sec = shapely.simplify(wing.airfoil.inset(wing.spec.skin.thickness_mm).polygon(),
                               PICTURE_TOLERANCE_MM)
        xz = np.asarray(sec.exterior.coords)
        out[TIP_CAP] = ([np.column_stack([xz[:, 0], np.full(len(xz), y), xz[:, 1]])
                         for y in (bb[1], bb[4])], "tip_cap")
    if skin is not None:
        by = skin.by_id()
        for s in skin.strips:
            st = by[s.type_id]
            c = skin.curves[st.layer]
            u = c.s[(c.s > st.u_start_mm) & (c.s < st.u_start_mm + st.body_mm)]
            u = np.concatenate([[st.u_start_mm], u[np.linspace(0, len(u) - 1, min(len(u), 120))
                                                   .round().astype(int)] if len(u) else u,
                                [st.u_start_mm + st.body_mm]])
            xz, _ = c.at(u)

            edges = [s.y_rib_mm + (-v if s.mirrored else v) for v in (st.v_min_mm, st.v_max_mm)]
            ring = np.concatenate([np.column_stack([xz[:, 0], np.full(len(xz), edges[0]),
                                                    xz[:, 1]]),
                                   np.column_stack([xz[::-1, 0], np.full(len(xz), edges[1]),
                                                    xz[::-1, 1]])])
            out[s.name] = ([_closed(ring)], "skin")
    return out


def _flat(lines: list[np.ndarray], right: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Polylines projected to the picture plane, joined with NaN rows: (n, 2) [mm]."""
    gap = np.full((1, 2), np.nan)
    pts = []
    for p in lines:
        pts += [np.column_stack([p @ right, p @ up]), gap]
    return np.concatenate(pts)


def _palette():
    """A PIL palette image: white, the line colours and grey levels for the title's text."""
    from PIL import Image

    from fabgen.stages.joint_pictures import TIE_COLOUR

    hexes = ["#ffffff", "#000000", OLD_COLOUR, *NEW_COLOURS.values(), TIE_COLOUR]
    rgb = [tuple(int(h[i:i + 2], 16) for i in (1, 3, 5)) for h in hexes]
    rgb += [(g, g, g) for g in range(32, 255, 32)]
    flat = [c for col in rgb for c in col]
    pal = Image.new("P", (1, 1))
    pal.putpalette(flat + [0] * (768 - len(flat)))
    return pal


def _save_png(fig, path: Path, palette) -> None:
    """The figure's canvas as an indexed-colour PNG on ``palette`` (the lines are drawn without
    antialiasing, so a few colours hold the picture; small files, fast to write; no metadata)."""
    from PIL import Image

    rgb = np.asarray(fig.canvas.buffer_rgba())[:, :, :3]
    Image.fromarray(rgb).quantize(palette=palette, dither=Image.Dither.NONE).save(path, "png")


def draw_steps(paths: dict[int, Path], bom: Bom,
               lines: dict[str, tuple[list[np.ndarray], str]],
               ties: dict[int, np.ndarray] | None = None) -> None:
    """Write one PNG per step in ``paths`` (step number -> file): the sub-assembly after the
    step, its new parts in colour, the cable ties it makes (``ties``: step number -> (k, 3)
    [mm]) marked, the wing turned as the step has it (``wing_up``). The parts in place are kept
    as a raster background that each step adds its parts to in grey (blitting), so a picture
    costs only its new parts; a step that turns the wing redraws the background."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fabgen.stages.joint_pictures import TIE_COLOUR
    from fabgen.stages.pictures import side_up, turned_view

    palette = _palette()
    ties = ties or {}
    fig = plt.figure(figsize=PICTURE_IN, dpi=PICTURE_DPI)
    try:
        ax = fig.add_axes((0.01, 0.01, 0.98, 0.9))
        ax.set_aspect("equal")
        ax.set_axis_off()
        (old,) = ax.plot([], [], color=OLD_COLOUR, linewidth=0.5, antialiased=False)
        new = {key: ax.plot([], [], color=colour, linewidth=1.0, antialiased=False)[0]
               for key, colour in NEW_COLOURS.items()}
        (tie,) = ax.plot([], [], linestyle="none", marker="s", markersize=3.6, color=TIE_COLOUR,
                         markeredgecolor="#000000", markeredgewidth=0.6, antialiased=False)
        title = ax.set_title("", fontsize=9)
        side = fig.text(0.01, 0.02, "", fontsize=7, color="#606060")
        canvas = fig.canvas
        basis, flat, present, background = None, {}, [], None
        for step in bom.steps:
            turn = turned_view(*_view_basis(), step.wing_up)
            if basis is None or not np.allclose(np.ravel(turn), np.ravel(basis)):
                basis = turn  # (re)start the background in this orientation
                flat = {n: _flat(v[0], *basis) for n, v in lines.items()}
                allpts = np.concatenate(list(flat.values()))
                lo, hi = np.nanmin(allpts, axis=0), np.nanmax(allpts, axis=0)
                pad = 0.02 * (hi - lo).max()
                ax.set_xlim(lo[0] - pad, hi[0] + pad)
                ax.set_ylim(lo[1] - pad, hi[1] + pad)
                title.set_text("")
                side.set_text(side_up(step.wing_up))  # drawn once into the background
                canvas.draw()
                if present:
                    xy = np.concatenate([flat[p] for p in present])
                    old.set_data(xy[:, 0], xy[:, 1])
                    ax.draw_artist(old)
                background = canvas.copy_from_bbox(fig.bbox)
            fresh = [p for p in step.parts if p in flat]
            if step.number in paths:
                for key, line in new.items():
                    got = [flat[p] for p in fresh if lines[p][1] == key]
                    if got:
                        xy = np.concatenate(got)
                        line.set_data(xy[:, 0], xy[:, 1])
                        ax.draw_artist(line)
                at = ties.get(step.number, np.zeros((0, 3)))
                if len(at):
                    tie.set_data(at @ basis[0], at @ basis[1])
                    ax.draw_artist(tie)
                bits = ([f"+{len(fresh)} part(s)"] if fresh else []) + (
                    [f"{len(at)} ties"] if len(at) else [])
                title.set_text(f"step {step.number}: {step.title}"
                               + (f" ({', '.join(bits)})" if bits else ""))
                ax.draw_artist(title)
                _save_png(fig, paths[step.number], palette)
                canvas.restore_region(background)
            if fresh:
                xy = np.concatenate([flat[p] for p in fresh])
                old.set_data(xy[:, 0], xy[:, 1])
                ax.draw_artist(old)
                background = canvas.copy_from_bbox(fig.bbox)
                present += fresh
    finally:
        plt.close(fig)


# ------------------------------------------------------------------------------ stage


def write_bom(stage: Stage, wing, catalog, *, placed=None, skin=None, waterjet_sheets=(),
              film_sheets=(), pictures: bool = True, defer: bool = False) -> BomResult:
    """Write bom.csv, bom.json, assembly.md, assembly.html and assembly/step-NN.png.

    The step pictures are drawn in a forked child (the close-ups here meanwhile); with
    ``defer`` the call returns before they are done, and :meth:`BomResult.finish` (which the
    caller must call) waits for them and writes assembly.md and assembly.html, which show
    them. Without ``defer`` the files are all written on return."""
    bom = build_bom(wing.spec, catalog, placed=placed, skin=skin,
                    waterjet_sheets=waterjet_sheets, film_sheets=film_sheets, wing=wing)
    files = ["bom.csv", "bom.json", "assembly.json", "assembly.md", "assembly.html"]
    stage.write_text("bom.csv", bom_csv(bom))
    stage.write_json("bom.json", bom_record(bom))
    stage.write_json("assembly.json", assembly_record(bom, catalog.joints))
    pics: dict[int, str] = {}
    closeups: dict[int, list[tuple[str, str]]] = {}
    steps_job = None
    if pictures and placed is not None:
        pics = {s.number: f"assembly/step-{s.number:02d}.png" for s in bom.steps}
        from fabgen.isolated import start_isolated
        from fabgen.stages.joint_pictures import draw_closeups
        from fabgen.stages.pictures import tie_positions

        steps_job = start_isolated(
            draw_steps, {n: stage.path(rel) for n, rel in pics.items()}, bom,
            picture_lines(placed, wing, skin),
            {s.number: tie_positions(catalog.joints, s.joints) for s in bom.steps})
        closeups = draw_closeups(stage.path, bom.steps, placed, catalog.joints, wing, skin)
        files += list(pics.values()) + [f for c in closeups.values() for f, _ in c]

    def finish() -> None:
        if steps_job is not None:
            with steps_job:
                steps_job.result()
        shown = list(pics.values()) + [f for c in closeups.values() for f, _ in c]
        images = {rel: stage.path(rel).read_bytes() for rel in shown}
        blocks = _doc(bom, wing.spec.name, pics, closeups)
        stage.write_text("assembly.md", _markdown(blocks))
        stage.write_text("assembly.html", _html(blocks, images, f"{wing.spec.name}: assembly"))

    result = BomResult(bom=bom, files=tuple(files), finish=finish)
    if not defer:
        result.finish()
    return result
