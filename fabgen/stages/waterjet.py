"""The waterjet stage of ``fabgen generate``: part DXFs, nested sheets, previews, parts.json.

Pure geometry comes from :mod:`fabgen.parts`; this module only decides file names and writes
through the DXF writer and the nester into an output stage.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from fabgen.isolated import call_isolated
from fabgen.joints import JointKind, instance_name
from fabgen.mass import sheet_mass_g
from fabgen.nest import FOOTPRINT_TOL_MM, SheetBound, SheetLayout, nest_parts, sheet_bound
from fabgen.parts.catalog import PartCatalog
from fabgen.stages.output import Stage
from fabgen.wing import WingGeometry


#: the rotations on the sheet of a part that carries snap-fit arms [deg]: a half turn keeps the
#: direction its arms run along the laminate, a quarter turn would not
ARM_ROTATIONS_DEG = (0.0, 180.0)
#: the direction a snap-fit arm runs in its part's drawing, from the drawing's x axis (the chord)
#: [deg]: the arm hangs from its crossing's pad along v, the rib's height
#: (:func:`fabgen.parts.outline._snap_arms`)
ARM_AXIS_DEG = 90.0


def snap_arm_parts(catalog: PartCatalog) -> tuple[str, ...]:
    """Ids of the part types that carry snap-fit arms (the rib half of a ``SNAP_FIT`` joint,
    ``parts[r, 0]``), in catalog order: every instance of a type has its outline, arms included."""
    joints = catalog.joints
    ribs = {joints.names[k] for k in joints.parts[joints.of_kind(JointKind.SNAP_FIT), 0].tolist()
            if k >= 0}
    return tuple(t.part_id for t in catalog.types
                 if any(instance_name(i) in ribs for i in t.instances))


def arm_rotations_deg(parts, machine) -> tuple[float, ...]:
    """The rotations the parts with snap-fit arms (``parts``) may take [deg]:
    :data:`ARM_ROTATIONS_DEG`, or those a quarter turn on where one of them fits the sheet only
    turned (a sheet longer across than along): one direction for all of them either way."""
    usable = (machine.sheet_length_mm - 2 * machine.sheet_margin_mm,
              machine.sheet_width_mm - 2 * machine.sheet_margin_mm)

    def fits(flat, turned: bool) -> bool:
        x0, y0, x1, y1 = flat.footprint(FOOTPRINT_TOL_MM).bounds
        size = (y1 - y0, x1 - x0) if turned else (x1 - x0, y1 - y0)
        return size[0] <= usable[0] + 1e-9 and size[1] <= usable[1] + 1e-9

    if not all(fits(f, False) for f in parts) and all(fits(f, True) for f in parts):
        return tuple((r + 90.0) % 360.0 for r in ARM_ROTATIONS_DEG)
    return ARM_ROTATIONS_DEG  # (the nester names a part that fits neither way)


def arm_direction_deg(rotations_deg=ARM_ROTATIONS_DEG) -> float:
    """The laminate direction the snap-fit arms run along on a sheet, from the sheet's length
    (its x axis, the nester's) [deg, 0 .. 180), for parts nested at ``rotations_deg`` (a half
    turn apart at most: the same direction at each)."""
    (direction,) = {(ARM_AXIS_DEG + r) % 180.0 for r in rotations_deg}
    return direction


@dataclass(frozen=True, slots=True, kw_only=True)
class WaterjetResult:
    """What the waterjet stage produced."""

    catalog: PartCatalog
    sheets: tuple[SheetLayout, ...]
    outline_mass_g: float
    files: tuple[str, ...]
    bound: SheetBound  # the fewest sheets any layout of these parts can use, and why


def outline_mass_g(catalog: PartCatalog, wing: WingGeometry) -> float:
    """Mass of every cut part: finished area x sheet thickness x density [g]."""
    st = wing.spec.structure
    return float(sum(catalog.mass_by_family_g(st.sheet_thickness_mm,
                                              wing.spec.material.density_kg_m3).values()))


def _mark_record(flat) -> dict:
    """Where the part's id is etched (ETCH layer), or why it is not."""
    m = flat.id_mark()
    if m is None:
        return {"text": flat.label_text, "etched": False,
                "why": "no room for a 1 mm mark with its margin: tell it by the BOM"}
    return {"text": m.text, "etched": True, "at_mm": [m.x_mm, m.y_mm],
            "height_mm": m.height_mm, "reads": "upwards" if m.vertical else "across"}


def flexure_boxes(flat) -> list[list[float]]:
    """[x0, y0, x1, y1] [mm] in the part's DXF coordinates of each of its flexures (the snap-fit
    arms with their barbs, drawn at the machine's web on purpose), sorted; [] for none."""
    import shapely

    flex = flat._memo.get("flexures")
    if flex is None or flex.is_empty:
        return []
    parts = shapely.get_parts(flex)
    return sorted([round(float(v), 3) for v in g.bounds] for g in parts if not g.is_empty)


def _bridges_record(flat, machine) -> dict:
    """{"bridges": {count, width_mm, gap_mm, centres_mm}} of a part type that has them (in its
    DXF coordinates: the sheet files' contours are open there), else {}."""
    from fabgen.bridges import bridges_for, gap_mm

    b = bridges_for(flat, machine, _kerf(machine))
    if b is None or not b.count:
        return {}
    return {"bridges": {"count": b.count, "width_mm": machine.bridge_width_mm,
                        "gap_mm": round(gap_mm(machine), 6),
                        "centres_mm": np.round(b.centres_mm, 4).tolist()}}


def _kerf(machine) -> float:
    """The tool-path offset the files carry [mm] (half the kerf, or 0: nominal)."""
    return machine.kerf_mm / 2 if machine.kerf_offset_in_dxf else 0.0


def parts_record(catalog: PartCatalog, wing: WingGeometry, sheets: Sequence[SheetLayout],
                 extra=(), bound: SheetBound | None = None) -> dict:
    """parts.json: every part type, its instances and where they sit in the wing (``extra``:
    (flat part, kind, instance name, 4 x 4 placement) of the parts outside the lattice's
    catalog: the tip cap); ``bound``: the fewest sheets any layout can use, and why."""
    t = wing.spec.structure.sheet_thickness_mm
    rho = wing.spec.material.density_kg_m3
    types = []
    for p in catalog.types:
        f = p.flat
        minx, miny, maxx, maxy = f.outline.bounds
        types.append({
            **_bridges_record(f, wing.spec.machine),
            "id": f.part_id, "kind": p.kind.name.lower(), "quantity": f.quantity,
            "size_mm": [round(maxx - minx, 3), round(maxy - miny, 3)],
            "area_mm2": round(f.area_mm2, 4), "mass_g": round(sheet_mass_g(f.area_mm2, t, rho), 5),
            "cutouts": len(f.outline.interiors), "round_holes": len(f.round_holes),
            "file": f"parts/{f.part_id}_mm.dxf",
            "mark": _mark_record(f) if wing.spec.machine.etch_ids else None,
            "flexures": flexure_boxes(f),
            "instances": [{"index": i.index, "name": instance_name(i),
                           **({} if i.piece < 0 else {"piece": i.piece}),
                           "transform": np.round(m, 9).tolist(),
                           "flipped": bool(p.flipped is not None and p.flipped[n]),
                           "n_struts": int(len(i.struts))}
                          for n, (i, m) in enumerate(zip(p.instances, p.placements()))],
        })
    for f, kind, name, m in extra:
        minx, miny, maxx, maxy = f.outline.bounds
        types.append({
            **_bridges_record(f, wing.spec.machine),
            "id": f.part_id, "kind": kind, "quantity": 1,
            "size_mm": [round(maxx - minx, 3), round(maxy - miny, 3)],
            "area_mm2": round(f.area_mm2, 4), "mass_g": round(sheet_mass_g(f.area_mm2, t, rho), 5),
            "cutouts": len(f.outline.interiors), "round_holes": len(f.round_holes),
            "file": f"parts/{f.part_id}_mm.dxf",
            "mark": _mark_record(f) if wing.spec.machine.etch_ids else None,
            "instances": [{"name": name, "transform": np.round(m, 9).tolist(), "flipped": False,
                           "n_struts": 0}]})
    return {
        "units": "mm", "sheet_thickness_mm": t,
        "transform": "4x4 matrix from the type's DXF coordinates (u, v, w) to the wing frame"
                     " (the instance's plane after its in-plane offset); w is the plate thickness"
                     " direction, centred on the plane",
        "types": types,
        "strut_part": [catalog.types[k].part_id if k >= 0 else None
                       for k in catalog.strut_part.tolist()],
        "sheets": [{"file": f"sheets/sheet-{s.sheet_index + 1:02d}_mm.dxf",
                    "utilisation": round(s.utilisation, 4), "backend": s.backend,
                    "placements": [[pl.part_id, pl.instance_index, pl.rotation_deg,
                                    round(pl.dx_mm, 4), round(pl.dy_mm, 4)]
                                   for pl in s.placements]} for s in sheets],
        **({} if bound is None else {"sheet_bound": {
            "sheets": bound.sheets, "by_area": bound.by_area,
            "by_long_parts": max(bound.across.sheets, bound.along.sheets),
            "why": bound.reason()}}),
    }


def write_waterjet(stage: Stage, wing: WingGeometry, catalog: PartCatalog, *,
                   progress: Callable[[str], None] | None = None,
                   pictures: bool = True, extra=()) -> WaterjetResult:
    """Write parts/<id>_mm.dxf, sheets/sheet-NN_mm.dxf (annotated: the sheet's outline and the
    part labels), sheets/cut/sheet-NN_mm.dxf (the same cuts alone, for CAM), their previews and
    parts.json;
    ``extra``: the parts outside the catalog, cut and nested with it (see
    :func:`parts_record`)."""
    from fabgen.io.dxf import write_part_dxf, write_sheet_dxf
    from fabgen.stages.pictures import part_preview, sheet_preview

    from fabgen.bridges import bridges_for

    say = progress or (lambda msg: None)
    m = wing.spec.machine
    kerf = _kerf(m)
    files = []
    by_id = catalog.by_id()
    by_id.update({f.part_id: f for f, *_ in extra})
    for part_id, flat in by_id.items():
        rel = f"parts/{part_id}_mm.dxf"
        write_part_dxf(stage.path(rel), flat, kerf_offset_mm=kerf, etch=m.etch_ids)
        files.append(rel)
        if pictures:
            part_preview(stage.path(f"preview/parts/{part_id}.png"), flat, kerf_offset_mm=kerf)
    say(f"nesting {catalog.n_instances} parts on {m.sheet_length_mm:g} x {m.sheet_width_mm:g} mm"
        " sheets")
    # the parts with snap-fit arms keep one fibre direction: a half turn at most
    arms = snap_arm_parts(catalog)
    turns = arm_rotations_deg([by_id[pid] for pid in arms], m)
    # in a child process: spyrrow's own Ctrl-C handler must not end the search early unseen
    job = dict(sheet_width_mm=m.sheet_length_mm, sheet_height_mm=m.sheet_width_mm,
               spacing_mm=m.part_spacing_mm, margin_mm=m.sheet_margin_mm,
               part_rotations_deg=dict.fromkeys(arms, turns))
    sheets = call_isolated(nest_parts, list(by_id.values()), **job, progress=progress)
    bound = sheet_bound(list(by_id.values()), **job)
    bridges = {pid: b for pid, f in by_id.items()
               if (b := bridges_for(f, m, kerf)) is not None and b.count}
    for s in sheets:
        rel = f"sheets/sheet-{s.sheet_index + 1:02d}_mm.dxf"
        write_sheet_dxf(stage.path(rel), s, by_id, kerf_offset_mm=kerf, etch=m.etch_ids,
                        bridges=bridges)
        cam = f"sheets/cut/sheet-{s.sheet_index + 1:02d}_mm.dxf"
        write_sheet_dxf(stage.path(cam), s, by_id, kerf_offset_mm=kerf, etch=m.etch_ids,
                        cut_only=True, bridges=bridges)
        files += [rel, cam]
        if pictures:
            sheet_preview(stage.path(f"preview/sheets/sheet-{s.sheet_index + 1:02d}.png"), s,
                          by_id, n_sheets=len(sheets), kerf_offset_mm=kerf)
    stage.write_json("parts.json", parts_record(catalog, wing, sheets, extra, bound))
    return WaterjetResult(catalog=catalog, sheets=tuple(sheets),
                          outline_mass_g=outline_mass_g(catalog, wing), files=tuple(files),
                          bound=bound)
