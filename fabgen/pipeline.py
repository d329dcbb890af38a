"""The one checked-wing path: spec -> section -> wing -> parts -> checks, used by every command.

:func:`check_wing` is what ``fabgen verify``, ``fabgen sweep`` (per point) and ``fabgen generate``
compute; :func:`generate` adds the output stages (:mod:`fabgen.stages`) and writes them
atomically. Nothing here prints: progress goes through a callback and the commands build their
own summaries from the returned values.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fabgen.airfoil import Airfoil
from fabgen.lattice.cells import Family
from fabgen.limits import check_size
from fabgen.spec import WingSpecFile, spec_hash, spec_used
from fabgen.stages.output import staged_output, write_manifest
from fabgen.wing import WingGeometry, build_wing, naca_section

if TYPE_CHECKING:
    from fabgen.bom import Bom
    from fabgen.analysis import VerifyResult
    from fabgen.model3d import FitReport, PlacedWing
    from fabgen.parts.catalog import PartCatalog
    from fabgen.review import Review
    from fabgen.stages.waterjet import WaterjetResult

Progress = Callable[[str], None]


def _quiet(message: str) -> None:
    """The default progress callback: says nothing."""


@dataclass(frozen=True, slots=True, kw_only=True)
class CheckedWing:
    """A wing, its parts and its checks.

    catalog : the cut parts, or None when the lattice cannot be cut flat (``parts_note`` says why)
    verify : the stiffness / mass / modes checks, or None when they were not asked for
    """

    wing: WingGeometry
    catalog: PartCatalog | None
    parts_note: str
    verify: VerifyResult | None
    model: PlacedWing | None = None  # the parts as 3-D solids (fabgen.model3d)
    fit: FitReport | None = None  # their fit check; None where no parts are made


@dataclass(frozen=True, slots=True, kw_only=True)
class GenerateResult:
    """What a ``generate`` run made: the checked wing, the waterjet stage and the files written."""

    checked: CheckedWing
    waterjet: WaterjetResult | None
    output_dir: Path
    files: tuple[str, ...]
    review: Review | None = None  # the written cut files read back (fabgen.review)
    bom: Bom | None = None  # the BOM and assembly order (fabgen.bom)


def load_section(spec: WingSpecFile) -> Airfoil:
    """The spec's section at its chord [mm]: its ``.dat`` file when it names one, else NACA."""
    if spec.dat_path is not None:
        from fabgen.errors import GeometryError, InputFileError
        from fabgen.io.airfoil_dat import read_dat

        try:
            foil = read_dat(spec.dat_path).scaled(spec.wing.chord_mm)
        except GeometryError as exc:
            raise InputFileError(f"{spec.dat_path.name}: not a valid airfoil outline ({exc})"
                                 ) from None
        return _fine_enough(foil, spec)
    return naca_section(spec)


#: fewer points per surface than this do not describe a section [-]
MIN_POINTS_PER_SIDE = 8
#: a file's straight chords may lie this far off the smooth curve through its points before
#: the section is resampled (the fit check's gap tolerance) [mm]
FACET_MM = 0.05


def _fine_enough(foil: Airfoil, spec: WingSpecFile) -> Airfoil:
    """A ``.dat`` section as the parts can follow it: refused with fewer than
    :data:`MIN_POINTS_PER_SIDE` points a surface; resampled (a spline through its points, with a
    warning saying so) where its straight chords are longer than a strut is wide and lie more
    than :data:`FACET_MM` off that spline, so that the caps follow a curve, not facets."""
    import warnings

    from fabgen.errors import FabgenWarning, InputFileError

    name = spec.dat_path.name
    n = min(len(foil.upper), len(foil.lower))
    if n < MIN_POINTS_PER_SIDE:
        raise InputFileError(f"{name}: {n} points on a surface; a section needs at least"
                             f" {MIN_POINTS_PER_SIDE} per surface (use a finer file, e.g. from"
                             " the UIUC database)")
    gap, strut = foil.largest_gap(), spec.structure.strut_width_mm
    if gap <= strut:
        return foil
    fine = foil.resampled(spec.airfoil.points_per_side)
    x = np.linspace(foil.x_min, foil.x_max, 4001)
    facet = float(max(np.abs(fine.z_upper(x) - foil.z_upper(x)).max(),
                      np.abs(fine.z_lower(x) - foil.z_lower(x)).max()))
    if facet <= FACET_MM:
        return foil
    warnings.warn(f"{name}: {len(foil.upper)} + {len(foil.lower)} points, chords up to"
                  f" {gap:.1f} mm at {spec.wing.chord_mm:g} mm chord (> the {strut:g} mm strut),"
                  f" its straight chords {facet:.2f} mm off the curve through them: resampled"
                  f" by a cubic spline through its points to {spec.airfoil.points_per_side} per"
                  " surface", FabgenWarning, stacklevel=2)
    return fine


def wing_from_spec(spec: WingSpecFile) -> WingGeometry:
    """:func:`fabgen.wing.build_wing` on the spec's own section."""
    return build_wing(spec, load_section(spec))


def check_wing(spec: WingSpecFile, *, verify: bool = True, modes: int = 6,
               allow_large: bool = False, progress: Progress = _quiet,
               alongside: bool = False) -> CheckedWing:
    """Build the wing, cut its parts where it has them and run the checks.

    modes : natural modes to compute; verify : False skips the frame checks (parts only)
    allow_large : lift the size limits of :mod:`fabgen.limits` (checked before anything is built)
    alongside : the ideal lattice's bench, which an as-built verify reports, in a forked child
        while the parts are cut and fitted (``fabgen verify``: a core idle there); the same
        figures, as ``generate`` does (a process that runs many checks keeps it False)
    """
    check_size(spec, allow_large=allow_large)
    progress("building the lattice")
    wing = wing_from_spec(spec)
    ideal = None
    if verify and alongside and _has_parts(wing):
        return _checked_alongside(wing, modes, progress)
    checked = cut_and_fit(wing, progress=progress)
    if verify:
        progress("verifying stiffness, mass and modes")
        checked = replace(checked, verify=verify_checked(checked, modes=modes, ideal=ideal))
    return checked


def _checked_alongside(wing: WingGeometry, modes: int, progress: Progress) -> CheckedWing:
    """:func:`check_wing` of a wing with parts on the cores there are: the ideal lattice's
    bench in a forked child while the parts are cut, the fit check in another while the parts
    are verified (from the unseated crossings alone, which is all the verify takes of it):
    the same figures as one after the other."""
    from fabgen.isolated import start_isolated
    from fabgen.model3d import fit_check, place_wing, unseated_nodes
    from fabgen.parts.catalog import parts_catalog
    from fabgen.stock import check_stock

    with start_isolated(_early_work, wing, True, False) as early:
        progress("outlining the parts")
        catalog, note = parts_catalog(wing)
        check_stock(wing, catalog)  # before the heavy stages: a part that no sheet holds
        progress("placing the parts in 3-D and checking their fit")
        model = place_wing(wing, catalog)
        with start_isolated(fit_check, wing, catalog, model) as fit_job:
            unseated = unseated_nodes(wing, catalog, model)
            checked = CheckedWing(wing=wing, catalog=catalog, parts_note=note, verify=None,
                                  model=model, fit=None)
            progress("verifying stiffness, mass and modes")
            result = verify_checked(checked, modes=modes, ideal=lambda: early.result()[0],
                                    unseated=unseated)
            fit = fit_job.result()
    return replace(checked, fit=fit, verify=result)


def _has_parts(wing: WingGeometry) -> bool:
    from fabgen.parts.catalog import flat_parts_reason

    return flat_parts_reason(wing) is None


def cut_and_fit(wing: WingGeometry, *, progress: Progress = _quiet) -> CheckedWing:
    """The wing's parts where it has them (:func:`fabgen.parts.catalog.parts_catalog`), placed in
    3-D and their fit checked; not verified."""
    from fabgen.parts.catalog import parts_catalog

    progress("outlining the parts")
    catalog, note = parts_catalog(wing)
    model = fit = None
    if catalog is not None:
        from fabgen.model3d import fit_check, place_wing
        from fabgen.stock import check_stock

        check_stock(wing, catalog)  # before the heavy stages: a part that no sheet holds

        progress("placing the parts in 3-D and checking their fit")
        model = place_wing(wing, catalog)
        fit = fit_check(wing, catalog, model)
    return CheckedWing(wing=wing, catalog=catalog, parts_note=note, verify=None, model=model,
                       fit=fit)


def verify_checked(checked: CheckedWing, *, modes: int = 6, ideal=None,
                   unseated=None) -> VerifyResult:
    """:func:`fabgen.analysis.verify_wing` of a checked wing: as its parts make it (their
    joints' load paths, :func:`fabgen.as_built.as_built`) where it has parts (``ideal``: the
    ideal lattice's bench, where already solved; ``unseated``: the unseated crossings' nodes
    where the fit check is not there yet)."""
    from fabgen.analysis import verify_wing

    built = None
    if checked.catalog is not None:
        from fabgen.as_built import as_built

        built = as_built(checked.wing, checked.catalog, checked.fit, checked.model,
                         unseated_nodes=unseated)
    return verify_wing(checked.wing, as_built=built, modes=modes, ideal=ideal)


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


def _early_work(wing: WingGeometry, ideal: bool, pictures: bool) -> tuple:
    """What a forked child does while the parent cuts and fits the parts (one core was idle
    there): the ideal lattice's bench an as-built verify reports beside its own, and the
    lattice picture. Returns (the bench figures or None, the picture's PNG bytes or None)."""
    bench = png = None
    if ideal:
        from fabgen.analysis.verify import ideal_bench

        bench = ideal_bench(wing)
    if pictures:
        import tempfile

        from fabgen.stages.pictures import lattice_preview

        with tempfile.TemporaryDirectory(prefix="fabgen-lattice-") as tmp:
            path = Path(tmp) / "lattice.png"
            lattice_preview(path, wing)
            png = path.read_bytes()
    return bench, png


def _alongside_work(stage, checked: CheckedWing, ideal, pictures: bool) -> VerifyResult:
    """What a forked child does while the parent writes the cut files: the verify (the parts as
    built: it needs nothing the other stages make, and they nothing of it but its report) and
    its report. Returns the verify's result."""
    from fabgen.analysis import connections
    from fabgen.stages.verify_report import write_verify

    # this process only: its factorisations one at a time, the parent working beside it (two
    # worker threads here and the parent on 2 cores slowed the parent's stages more than they
    # gained; the results are the same bits on any number of workers)
    connections.MAX_WORKERS = 1
    result = verify_checked(checked, ideal=ideal)
    write_verify(stage, result, pictures=pictures, command="generate")
    return result


@contextmanager
def _alongside(stage, checked: CheckedWing, verify: bool, ideal, pictures: bool,
               progress: Progress):
    """:func:`_alongside_work` in a forked child; killed if the block fails, so that nothing
    writes into a staging folder being removed. Yields the job, or None with nothing to do."""
    from fabgen.isolated import start_isolated

    if not verify:
        yield None
        return
    progress("verifying stiffness, mass and modes and writing its report (alongside)")
    with start_isolated(_alongside_work, stage, checked, ideal, pictures) as job:
        yield job


def tip_cap_extra(wing, model) -> tuple:
    """The tip cap as a part outside the catalog, placed as in the 3-D wing: ((flat, kind,
    instance name, 4 x 4 from its (u, v, w centred) to the wing frame),) or ()."""
    if model is None or "tip_cap" not in model.names:
        return ()
    bb = model.solids[model.names.index("tip_cap")].bounding_box()
    # (u, v, w) -> (x, y, z) = (u, y_mid - w, v), as the solid lies (a rotation)
    m = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, (bb[1] + bb[4]) / 2], [0, 1.0, 0, 0],
                  [0, 0, 0, 1.0]])
    return ((model.cap_part, "tip_cap", "tip_cap", m),)


def _waterjet_work(stage, wing: WingGeometry, catalog, pictures: bool, extra: tuple):
    """What a forked child does while the parent checks the fit, writes the skin and starts
    the verify: the cut files (:func:`fabgen.stages.waterjet.write_waterjet`; nothing the parent
    writes before the review reads them). Returns its result less the catalog (the parent's
    own)."""
    from fabgen.stages.waterjet import write_waterjet

    return replace(write_waterjet(stage, wing, catalog, pictures=pictures, extra=extra),
                   catalog=None)


def _cut_write_and_fit(stage, wing: WingGeometry, pictures: bool, progress: Progress):
    """:func:`cut_and_fit` with the cut files written beside the fit check, from the parts
    placed in 3-D (the tip cap's place is a cut part's): (the checked wing, the waterjet job or
    None without parts)."""
    from fabgen.isolated import start_isolated
    from fabgen.parts.catalog import parts_catalog

    progress("outlining the parts")
    catalog, note = parts_catalog(wing)
    model = fit = job = None
    if catalog is not None:
        from fabgen.model3d import fit_check, place_wing
        from fabgen.stock import check_stock

        check_stock(wing, catalog)  # before the heavy stages: a part that no sheet holds
        progress("placing the parts in 3-D")
        model = place_wing(wing, catalog)
        progress(f"writing {len(catalog.types)} part types, nesting {catalog.n_instances} parts"
                 f" on {wing.spec.machine.sheet_length_mm:g} x"
                 f" {wing.spec.machine.sheet_width_mm:g} mm sheets (alongside)")
        import fabgen.stages.skin  # noqa: F401 - ezdxf and the writers, loaded once for both
        import fabgen.stages.waterjet  # noqa: F401

        job = start_isolated(_waterjet_work, stage, wing, catalog, pictures,
                             tip_cap_extra(wing, model))
        try:
            progress("checking the parts' fit")
            fit = fit_check(wing, catalog, model)
        except BaseException:
            job.cancel()
            raise
    return CheckedWing(wing=wing, catalog=catalog, parts_note=note, verify=None, model=model,
                       fit=fit), job


def generate(spec: WingSpecFile, output_dir: str | Path, *, progress: Progress = _quiet,
             verify: bool = True, pictures: bool = True, allow_large: bool = False) -> GenerateResult:
    """Run :func:`check_wing` and every output stage for ``spec``, atomically into ``output_dir``.

    Files are staged and renamed into place only when every stage succeeded.
    """
    from fabgen.isolated import start_isolated

    output_dir = Path(output_dir)
    check_size(spec, allow_large=allow_large)
    progress("building the lattice")
    wing = wing_from_spec(spec)
    ideal = verify and _has_parts(wing)  # an as-built verify will report it
    waterjet = bom = None
    with staged_output(output_dir) as stage, contextlib.ExitStack() as jobs:
        with start_isolated(_early_work, wing, ideal, pictures) as early:
            checked, waterjet_job = _cut_write_and_fit(stage, wing, pictures, progress)
            ideal_figures, lattice_png = early.result()
        if waterjet_job is not None:
            jobs.enter_context(waterjet_job)
        catalog = checked.catalog
        alongside = jobs.enter_context(_alongside(
            stage, checked, verify, ideal_figures if checked.catalog is not None else None,
            pictures, progress))
        if lattice_png is not None:
            stage.path("preview/lattice.png").write_bytes(lattice_png)
        stage.write_json("spec.json", spec_used(spec))
        stage.write_json("lattice.json", lattice_record(wing))
        if catalog is not None:
            from fabgen.stages.skin import write_skin

            progress("writing the skin strips")
            skin = write_skin(stage, wing, catalog.joints, pictures=pictures, progress=progress)
        model_job = None
        if checked.model is not None:  # in a forked child: nothing later reads what it writes
            from fabgen.isolated import start_isolated
            from fabgen.skin import skin_node
            from fabgen.stages.model3d import write_model3d

            progress("writing wing.glb and wing.stl (alongside)")
            model_job = start_isolated(
                write_model3d, stage, checked.model, checked.fit, extra=skin_node(skin.skin),
                joints=catalog.joints, pictures=pictures,
                thickness_mm=spec.structure.sheet_thickness_mm)
        bom_result = None
        if catalog is not None:
            from fabgen.stages.bom import write_bom

            waterjet = replace(waterjet_job.result(), catalog=catalog)

            progress("writing the BOM and the assembly order")
            bom_result = write_bom(stage, wing, catalog, placed=checked.model, skin=skin.skin,
                                   waterjet_sheets=waterjet.sheets, film_sheets=skin.sheets,
                                   pictures=pictures, defer=True)
            bom = bom_result.bom
            from fabgen.stages.shop import write_shop

            write_shop(stage, wing, catalog, bom, waterjet.sheets, skin.skin, waterjet.bound)
        from fabgen.stages.review_page import review_page_stage, review_stage

        progress("reviewing the written cut files")
        review = review_stage(stage, pictures=pictures, page=False)
        if bom_result is not None:  # the step pictures, then the pages that show them
            bom_result.finish()
        if model_job is not None:
            with model_job:
                model_job.result()
        if alongside is not None:
            progress("finishing the verify")
            checked = replace(checked, verify=alongside.result())
        if pictures:  # the page shows verify.json, which the child has now written
            review_page_stage(stage, review)
        write_manifest(stage, spec_hash=spec_hash(spec))
        files = tuple(stage.files())
    return GenerateResult(checked=checked, waterjet=waterjet, output_dir=output_dir, files=files,
                          review=review, bom=bom)
