"""``fabgen generate``: the whole pipeline from a spec to an output folder.

Each stage is a pure function of the previous one; this module only orders them and writes
their results into a staging folder (see :mod:`fabgen.io.output`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fabgen.io.output import Stage, staged_output, write_manifest
from fabgen.lattice.cells import CELLS, Family
from fabgen.spec import WingSpecFile, spec_hash, spec_to_dict
from fabgen.wing import WingGeometry, build_wing

log = logging.getLogger("fabgen")


@dataclass(frozen=True, slots=True, kw_only=True)
class GenerateResult:
    """What a run made, for the summary on stdout."""

    wing: WingGeometry
    output_dir: Path
    files: tuple[str, ...]
    summary: tuple[tuple[str, str], ...]
    verify: object = None  # fabgen.analysis.VerifyResult when the checks ran


def lattice_record(wing: WingGeometry) -> dict:
    """The lattice as JSON-able data (mm, 0-based indices)."""
    lat, grid = wing.lattice, wing.grid
    return {
        "units": "mm",
        "frame": "x chordwise from the leading edge, y spanwise from the root, z up",
        "airfoil": wing.airfoil.name,
        "grid": {"x0_mm": round(grid.x0_mm, 6), "pitch_mm": grid.pitch_mm,
                 "n_chord": grid.n_chord, "n_span": grid.n_span, "spar_column": grid.spar_column,
                 "z_mid_mm": round(grid.z_mid_mm, 6)},
        "cell_types": list(lat.cell_types),
        "cells": lat.cells[:, :2].tolist(),
        "cell_type": lat.cell_type.tolist(),
        "family_names": {str(int(f)): f.name.lower() for f in Family},
        "nodes": np.round(lat.nodes, 6).tolist(),
        "struts": lat.struts.tolist(),
        "strut_family": lat.strut_family.tolist(),
        "strut_cell": lat.strut_cell.tolist(),
    }


def parts_catalog(wing) -> tuple[object | None, str]:
    """The wing's part catalog, or None and the reason no flat parts are made."""
    if wing.grid.n_layers != 1:
        return None, ("not made: flat parts need lattice.layers = 1 (this spec has "
                      f"{wing.grid.n_layers})")
    if np.any(wing.lattice.strut_family == Family.NONE):
        kinds = [c for c in wing.lattice.cell_types if np.any(CELLS[c].families == Family.NONE)]
        return None, (f"not made: {', '.join(kinds) or 'transition'} struts lie outside the cell"
                      " mid-planes, which flat parts cannot hold")
    from fabgen.parts.catalog import build_catalog

    return build_catalog(wing), ""


def generate(spec: WingSpecFile, output_dir: str | Path, *, progress=None, verify: bool = True,
             pictures: bool = True) -> GenerateResult:
    """Run every stage for ``spec`` and write the results atomically into ``output_dir``.

    The lattice, the parts (one-layer lattices of mid-plane cells) and the frame checks are
    computed first; files are staged and renamed into place only when every stage succeeded.
    """
    say = progress or (lambda msg: None)
    output_dir = Path(output_dir)
    say("building the lattice")
    wing = build_wing(spec)
    say("outlining the parts")
    catalog, parts_note = parts_catalog(wing)
    summary = [
        ("airfoil", wing.airfoil.name),
        ("chord x half span", f"{spec.wing.chord_mm:g} x {wing.grid.span_mm:g} mm"),
        ("cells (chord x span x layers)", f"{wing.grid.n_chord} x {wing.grid.n_span} x"
                                          f" {wing.grid.n_layers} = {len(wing.lattice.cells)}"),
        ("nodes / struts", f"{wing.lattice.n_nodes} / {wing.lattice.n_struts}"),
    ]
    verify_result = None
    with staged_output(output_dir) as stage:
        stage.write_json("spec.json", spec_to_dict(spec))
        stage.write_json("lattice.json", lattice_record(wing))
        if pictures:
            say("drawing the lattice preview")
            from fabgen.io.pictures import lattice_preview

            lattice_preview(stage.path("preview/lattice.png"), wing)
        outline_mass = None
        if catalog is not None:
            say(f"writing {len(catalog.types)} part types")
            from fabgen.fabrication import write_fabrication

            fab = write_fabrication(stage, wing, catalog, progress=say, pictures=pictures)
            outline_mass = fab.outline_mass_g
            for p in catalog.types:
                f = p.flat
                w_mm, h_mm = f.outline.bounds[2] - f.outline.bounds[0], f.outline.bounds[3] - f.outline.bounds[1]
                summary.append((f"part {f.part_id}", f"x{f.quantity}  {w_mm:.1f} x {h_mm:.1f} mm,"
                                f" {len(f.outline.interiors)} cut-outs, {len(f.round_holes)} holes"))
            util = ", ".join(f"{s.utilisation:.0%}" for s in fab.sheets)
            summary.append(("sheets", f"{len(fab.sheets)} of {spec.machine.sheet_length_mm:g} x"
                            f" {spec.machine.sheet_width_mm:g} mm (utilisation {util})"))
            summary.append(("mass from outlines", f"{outline_mass:.1f} g"))
        else:
            summary.append(("parts", parts_note))
        if verify:
            say("verifying stiffness, mass and modes")
            from fabgen.analysis import verify_wing
            from fabgen.io.report import write_verify

            verify_result = verify_wing(wing, catalog=catalog)
            write_verify(stage, verify_result, pictures=pictures)
        write_manifest(stage, spec_hash=spec_hash(spec))
        files = tuple(stage.files())
    return GenerateResult(wing=wing, output_dir=output_dir, files=files, summary=tuple(summary),
                          verify=verify_result)
