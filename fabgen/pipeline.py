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
from fabgen.lattice.cells import Family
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


def generate(spec: WingSpecFile, output_dir: str | Path, *, progress=None) -> GenerateResult:
    """Run every stage for ``spec`` and write the results atomically into ``output_dir``."""
    say = progress or (lambda msg: None)
    output_dir = Path(output_dir)
    say("building the lattice")
    wing = build_wing(spec)
    with staged_output(output_dir) as stage:
        stage.write_json("spec.json", spec_to_dict(spec))
        stage.write_json("lattice.json", lattice_record(wing))
        say("drawing the lattice preview")
        from fabgen.io.pictures import lattice_preview

        lattice_preview(stage.path("preview/lattice.png"), wing)
        write_manifest(stage, spec_hash=spec_hash(spec))
        files = tuple(stage.files())
    lat = wing.lattice
    summary = (
        ("airfoil", wing.airfoil.name),
        ("chord x half span", f"{spec.wing.chord_mm:g} x {wing.grid.span_mm:g} mm"),
        ("cells (chord x span)", f"{wing.grid.n_chord} x {wing.grid.n_span} = {len(lat.cells)}"),
        ("nodes / struts", f"{lat.n_nodes} / {lat.n_struts}"),
    )
    return GenerateResult(wing=wing, output_dir=output_dir, files=files, summary=summary)
