"""The continuous variables of ``fabgen design``: strut widths by region and the stringer caps'
width, how they set a spec (its TOML data) and which frame elements each one sizes.

A region is a band of cells, spanwise by ``design.span_bands`` and chordwise by
``design.chord_bands``; with ``design.by_family`` each of the three strut planes (rib,
stringer, spar sheet) of a band has its own width: thinner struts cut from the same sheet, the
buildable form of the paper's compliant strips. Widths are in mm, as the spec gives them.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from fabgen.lattice.cells import Family

#: a design width is rounded to this [mm] before it is written into a spec (the shop cuts to
#: +-0.13 mm; a round figure keeps the spec readable and every run of it the same)
WIDTH_STEP_MM = 0.01

_FAMILIES = {"rib": Family.RIB, "stringer": Family.STRINGER, "spar": Family.SPAR}


@dataclass(frozen=True, slots=True, kw_only=True)
class WidthVariable:
    """One design width [mm]: the struts of a block of cells (``kind`` "strut"; chord cells
    [c0, c1) x span cells [s0, s1), ``family`` "all" or one plane), or the stringer halves'
    surface cap (``kind`` "stringer_cap")."""

    name: str
    kind: str
    chord_cells: tuple[int, int]
    span_cells: tuple[int, int]
    family: str
    lower_mm: float
    upper_mm: float
    start_mm: float


def cell_bands(n_cells: int, n_bands: int) -> list[tuple[int, int]]:
    """[first, end) cell ranges of ``n_bands`` nearly equal bands over ``n_cells`` (at most one
    band per cell)."""
    k = max(1, min(n_bands, n_cells))
    edges = np.round(np.linspace(0, n_cells, k + 1)).astype(int)
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


def width_variables(spec, wing, lower_mm: float, upper_mm: float, *, span_bands: int,
                    chord_bands: int, by_family: bool, stringer_cap: bool,
                    cap_lower_mm: float, cap_upper_mm: float) -> tuple[WidthVariable, ...]:
    """The design's widths on ``wing``'s cells, each starting from what the spec has there."""
    from fabgen.wing import strut_widths_mm

    lat, grid = wing.lattice, wing.grid
    widths = strut_widths_mm(spec, lat)
    cells = lat.cells[lat.strut_cell]
    families = ("rib", "stringer", "spar") if by_family else ("all",)
    out = []
    for c0, c1 in cell_bands(grid.n_chord, chord_bands):
        for s0, s1 in cell_bands(grid.n_span, span_bands):
            for fam in families:
                mine = _strut_mask(cells, lat.strut_family, (c0, c1), (s0, s1), fam)
                if not mine.any():
                    continue
                start = float(np.clip(np.median(widths[mine]), lower_mm, upper_mm))
                where = f"span cells {s0}-{s1 - 1}"
                if chord_bands > 1:
                    where = f"chord cells {c0}-{c1 - 1}, {where}"
                name = f"{where}, {fam} struts" if fam != "all" else f"{where}, struts"
                out.append(WidthVariable(name=name, kind="strut", chord_cells=(c0, c1),
                                         span_cells=(s0, s1), family=fam, lower_mm=lower_mm,
                                         upper_mm=upper_mm, start_mm=start))
    if stringer_cap:
        from fabgen.wing import stringer_cap_width_mm

        start = float(np.clip(stringer_cap_width_mm(spec), cap_lower_mm, cap_upper_mm))
        out.append(WidthVariable(name="stringer caps", kind="stringer_cap",
                                 chord_cells=(0, grid.n_chord), span_cells=(0, grid.n_span),
                                 family="stringer", lower_mm=cap_lower_mm, upper_mm=cap_upper_mm,
                                 start_mm=start))
    return tuple(out)


def _strut_mask(cells: np.ndarray, strut_family: np.ndarray, chord: tuple[int, int],
                span: tuple[int, int], family: str) -> np.ndarray:
    """(s,) bool: the lattice struts whose cell lies in the block and whose plane is ``family``."""
    inside = ((cells[:, 0] >= chord[0]) & (cells[:, 0] < chord[1])
              & (cells[:, 1] >= span[0]) & (cells[:, 1] < span[1]))
    if family != "all":
        inside &= strut_family == _FAMILIES[family]
    return inside


def rounded(x: np.ndarray) -> np.ndarray:
    """Widths [mm] on the :data:`WIDTH_STEP_MM` grid."""
    return np.round(np.asarray(x, float) / WIDTH_STEP_MM) * WIDTH_STEP_MM


def spec_data_with(data: dict, variables: tuple[WidthVariable, ...], x: np.ndarray) -> dict:
    """A copy of the spec's TOML data with the widths ``x`` [mm] set: the strut variables as
    ``[[structure.strut_regions]]`` (replacing any the spec had), the cap as
    ``structure.stringer_cap_width_mm``."""
    out = copy.deepcopy(data)
    st = out.setdefault("structure", {})
    regions = []
    for v, w in zip(variables, rounded(x)):
        w = float(f"{w:.4g}")
        if v.kind == "stringer_cap":
            st["stringer_cap_width_mm"] = w
            continue
        regions.append({"chord_cells": list(v.chord_cells), "span_cells": list(v.span_cells),
                        "family": v.family, "strut_width_mm": w})
    if regions:
        st["strut_regions"] = regions
    return out


def element_groups(wing, frame, variables: tuple[WidthVariable, ...]) -> np.ndarray:
    """(m,) the variable sizing each element of ``frame`` (-1: none): the lattice struts by
    their cell and plane (later variables win where blocks overlap, as the spec's regions do),
    the stringer halves' surface caps by the cap variable."""
    from fabgen.analysis.flight import element_families
    from fabgen.analysis.frame import ElementKind

    lat = wing.lattice
    group = np.full(frame.model.n_elements, -1, np.int64)
    struts = np.flatnonzero(frame.kind == ElementKind.STRUT)
    if struts.size != lat.n_struts:
        raise ValueError(f"the frame has {struts.size} strut elements for {lat.n_struts} struts")
    cells = lat.cells[lat.strut_cell]
    fam = element_families(wing, frame)
    for k, v in enumerate(variables):
        if v.kind == "strut":
            group[struts[_strut_mask(cells, lat.strut_family, v.chord_cells, v.span_cells,
                                     v.family)]] = k
        else:
            group[(frame.kind == ElementKind.SURFACE_CAP) & (fam == Family.STRINGER)] = k
    return group
