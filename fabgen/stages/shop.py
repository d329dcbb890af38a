"""``shop.md``: the job sheet that goes to the waterjet and laser operators with the files.

Everything on it is counted from the package: the sheets and their files, the layers and what
each is for, the kerf to apply, the pierces and where they are (inside a cut-out with room for a
lead-in, or inside a small round hole that has none), the smallest parts on the bed, and the cut
times of the BOM's model. The pierce advice follows FABRICATION.md (piercing is where an abrasive
jet delaminates CFRP: a backing board, a low-pressure or dynamic pierce, pierce in the scrap of a
cut-out and lead in; drill the small holes after cutting where the jet has no room).
"""

from __future__ import annotations

import numpy as np
import shapely

from fabgen.stages.output import Stage

#: a cut-out whose inscribed circle is at least this wide holds a pierce and a lead-in [mm]
#: (FABRICATION.md, piercing CFRP: about 3 mm, a judgement)
LEAD_IN_ROOM_MM = 3.0
#: a part smaller than this both ways may tip into the slats when cut free [mm]
SMALL_PART_MM = 30.0


def _cutout_room_mm(flat) -> np.ndarray:
    """(k,) inscribed-circle diameter of each polygon cut-out of a part [mm]."""
    holes = [shapely.Polygon(r) for r in flat.outline.interiors]  # the round holes apart
    return np.array([2.0 * h.exterior.distance(shapely.ops.polylabel(h, tolerance=0.02))
                     for h in holes], dtype=np.float64)


def _fibre_direction_line(catalog, machine) -> str:
    """Which parts keep one fibre direction on the sheets (those with snap-fit arms, nested at a
    half turn at most: :func:`~fabgen.stages.waterjet.arm_rotations_deg`) and the laminate
    direction their arms run along there."""
    from fabgen.stages.waterjet import arm_direction_deg, arm_rotations_deg, snap_arm_parts

    fixed = snap_arm_parts(catalog)
    if not fixed:
        return ("* Fibre direction: no part carries snap-fit arms; every part may be turned by a"
                " quarter turn (`parts.json`: each placement's rotation).")
    count = {t.part_id: len(t.instances) for t in catalog.types}
    by_id = catalog.by_id()
    turns = arm_rotations_deg([by_id[pid] for pid in fixed], machine)
    along = arm_direction_deg(turns)
    length = f"{machine.sheet_length_mm:g} mm length (the DXF's x axis)"
    edge = {0.0: f"along the sheet's {length}",
            90.0: f"across the sheet, along its {machine.sheet_width_mm:g} mm width, at 90 deg to"
                  f" its {length}"}.get(along, f"at {along:g} deg to the sheet's {length}")
    return (f"* Fibre direction: the {sum(count[p] for p in fixed)} parts with snap-fit arms"
            f" ({', '.join(fixed)}) are nested at {' or '.join(f'{r:g}' for r in turns)}"
            f" deg only, so every arm runs {edge}: lay each sheet with the laminate's 0 deg along"
            " its length. The other parts may be turned by a quarter turn (`parts.json`: each"
            " placement's rotation).")


def shop_sheet(wing, catalog, bom, waterjet_sheets, skin=None, bound=None) -> str:
    """The job sheet as Markdown; ``bound``: the fewest sheets any layout can use
    (:class:`fabgen.nest.SheetBound`), stated beside the count."""
    spec = wing.spec
    from fabgen.bridges import bridges_for, gap_mm

    m, sk = spec.machine, spec.skin
    by_id = catalog.by_id()
    if any(r.kind == "tip_cap" for r in bom.parts):  # cut and nested with the lattice's parts
        from fabgen.parts.tip_cap import tip_cap_part

        cap = tip_cap_part(wing, catalog.joints)
        by_id[cap.part_id] = cap
    wj = [s for s in bom.sheets if s.stock == "waterjet"]
    film = [s for s in bom.sheets if s.stock == "film"]
    count = {t.part_id: len(t.instances) for t in catalog.types}
    count.update({pid: 1 for pid in by_id if pid not in count})
    round_d = sorted({round(2 * float(r), 3) for f in by_id.values() for r in f.round_holes[:, 2]})
    n_round = sum(len(f.round_holes) * count[pid] for pid, f in by_id.items())
    small_cut, roomy_cut = 0, 0
    for pid, f in by_id.items():
        room = _cutout_room_mm(f)
        small_cut += int(np.sum(room < LEAD_IN_ROOM_MM)) * count[pid]
        roomy_cut += int(np.sum(room >= LEAD_IN_ROOM_MM)) * count[pid]
    n_parts = sum(count.values())
    bridges = {pid: b for pid, f in by_id.items()
               if (b := bridges_for(f, m)) is not None and b.count}
    n_outer = n_parts + sum((b.count - 1) * count[pid] for pid, b in bridges.items())
    pierces = n_outer + n_round + small_cut + roomy_cut
    sizes = {pid: np.subtract(f.outline.bounds[2:], f.outline.bounds[:2])
             for pid, f in by_id.items()}
    small = sum(count[pid] for pid, s in sizes.items() if max(s) < SMALL_PART_MM)
    if bridges:
        n_br = sum(b.count * count[pid] for pid, b in bridges.items())
        few = sum(count[pid] for pid, b in bridges.items() if b.count < m.bridges_per_part)
        bare = sum(count[pid] for pid, s in sizes.items()
                   if max(s) < SMALL_PART_MM and pid not in bridges)
        small_line = (
            f"* Small parts: {sum(count[pid] for pid in bridges)} of {n_parts} parts (longer"
            f" side under {m.bridge_parts_under_mm:g} mm) are held in the skeleton by {n_br}"
            f" bridges of {m.bridge_width_mm:g} mm: the sheet files draw their outer contours"
            f" open by {gap_mm(m):g} mm (the bridge and the kerf) at each, on the straight"
            " edges of the part's convex outline"
            + (f" ({few} parts have fewer than {m.bridges_per_part}: no more edges fit)"
               if few else "")
            + ". Cut each such contour in one piece a bridge, each pierced in the scrap beside"
            " its gap and led in; snap the parts out once the sheet is cut and file the stubs"
            " flush."
            + (f" {bare} parts under {SMALL_PART_MM:g} mm both ways have no bridge: cut them on"
               " a fine slat bed or a sacrificial board." if bare else ""))
    else:
        small_line = (f"* Small parts: {small} of {n_parts} parts are under {SMALL_PART_MM:g} mm"
                      " both ways and fabgen draws no tabs (machine.bridge_width_mm = 0): cut on"
                      " a fine slat bed or a sacrificial board, or tab them in CAM.")
    grain = _fibre_direction_line(catalog, m)
    kerf = ("the DXF is already offset by half the kerf: cut on the line" if m.kerf_offset_in_dxf
            else f"the DXF is nominal: apply the kerf in CAM ({m.kerf_mm:g} mm,"
                 " outside the outer contours, inside the cut-outs)")
    lines = [f"# {spec.name}: shop job sheet", "",
             "Written by fabgen from this package; the DXF files are the drawing, this sheet the"
             " instructions that go with them.", "",
             "## Waterjet", "",
             f"* Stock: {spec.material.name}, {spec.structure.sheet_thickness_mm:g} mm, "
             f"{len(wj)} sheet(s) of {m.sheet_length_mm:g} x {m.sheet_width_mm:g} mm"
             f" ({m.sheet_margin_mm:g} mm margin, {m.part_spacing_mm:g} mm between parts)."
             + _fewest_line(bound, len(wj)),
             f"* Files: {', '.join(f'`{s.dxf}`' for s in wj)} (one DXF per part type in"
             " `parts/` for recuts). R2000, millimetres.",
             "* Layers, in this order: `ETCH` (ACI 3): the part's id as single-stroke text, an"
             " etch or scribe pass, never through; leave it unassigned to skip it. `CUT_INNER`"
             " (ACI 1): cut-outs and holes, cut before the outer contour. `CUT_OUTER` (ACI 7): the"
             " outer contours, last. `LABEL` and `SHEET`: annotation, never cut.",
             f"* Kerf: {kerf}.",
             grain,
             f"* Pierces: {pierces} on {n_parts} parts: {n_outer} for the outer contours (start in"
             f" the sheet's scrap and lead in), {roomy_cut} inside cut-outs with room for a"
             f" {LEAD_IN_ROOM_MM:g} mm pierce and lead-in (pierce in the cut-out's scrap),"
             f" {small_cut} inside cut-outs narrower than that, and {n_round} inside round"
             f" holes of {', '.join(f'{d:g}' for d in round_d) or '-'} mm. Piercing is where an"
             " abrasive jet delaminates CFRP: cut on a backing board (MDF or plywood) with a"
             " low-pressure or dynamic pierce; the round holes, too small for a lead-in, may"
             f" instead be drilled after cutting ({', '.join(f'{d:g}' for d in round_d) or '-'}"
             " mm drills).",
             small_line,
             f"* Time (the BOM's estimate: {m.cut_speed_mm_min:g} mm/min on straights,"
             f" slowed on arcs under {m.slow_arc_radius_mm:g} mm radius to radius /"
             f" {m.slow_arc_radius_mm:g} of it, and {m.pierce_time_s:g} s a pierce): "
             + "; ".join(f"`{s.dxf}` {s.cut_length_mm / 1000:.2f} m, {s.pierces} pierces,"
                         f" {s.cut_time_s / 60:.0f} min" for s in wj) + ".",
             "* The review (`review/index.html`) lists the narrowest webs and smallest holes"
             " against the machine rules the package was checked with.", ""]
    if film:
        lines += ["## Laser (skin film)", "",
                  f"* Stock: Kapton film {sk.thickness_mm:g} mm, {len(film)} sheet(s) of"
                  f" {sk.sheet_length_mm:g} x {sk.sheet_width_mm:g} mm.",
                  f"* Files: {', '.join(f'`{s.dxf}`' for s in film)}; `skin/coupon_mm.dxf`"
                  " first: cut it and check the pin holes take the pins and the square measures"
                  " 10 mm before the strips.",
                  "* Layers, in this order: `SCORE` (ACI 3): the strip's id, a low-power score,"
                  " not through. `PINHOLES` (ACI 5): pin holes, slots and detent holes, cut"
                  " before the outline. `OUTLINE` (ACI 1): the strips' outlines, last.",
                  f"* Kerf: drawn nominal; the rules assume a {sk.laser_kerf_mm:g} mm kerf and"
                  f" {sk.min_web_mm:g} mm of film between cuts.", ""]
    return "\n".join(lines)


def _fewest_line(bound, n_sheets: int) -> str:
    """What the sheet count is against the fewest any layout can use, and why ('' without)."""
    if bound is None:
        return ""
    if n_sheets <= bound.sheets:
        return f" No layout can use fewer sheets: {bound.reason()}."
    return (f" A lower bound is {bound.sheets} ({bound.reason()}); the nester found no layout on"
            f" fewer than {n_sheets}.")


def write_shop(stage: Stage, wing, catalog, bom, waterjet_sheets, skin=None, bound=None) -> str:
    """Write shop.md; returns its name."""
    stage.write_text("shop.md", shop_sheet(wing, catalog, bom, waterjet_sheets, skin, bound)
                     + "\n")
    return "shop.md"
