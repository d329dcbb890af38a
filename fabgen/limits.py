"""How big a spec's model will be, estimated from the spec alone, and the limits fabgen keeps.

The estimate is an upper bound made before anything is built: the chordwise cell columns are at
most chord / pitch (the section's thin ends hold fewer), spanwise the half span in cells, times
the layers. A cuboct cell owns about 3 nodes and 12 struts, so the frame has about 18 DOF per
cell; the sparse factorisation and the modes take about ``BYTES_PER_DOF`` of memory per DOF
(measured on the cuboct cantilevers of ``verify/solver_benchmark.py``: 8.7 kB per DOF at 151 000
DOF). The limits are fixed numbers, not read off the machine, so a spec behaves the same
everywhere; ``--allow-large`` lifts them for people with big machines and time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fabgen.errors import ProblemTooLarge
from fabgen.spec import WingSpecFile

NODES_PER_CELL = 3
STRUTS_PER_CELL = 12
DOF_PER_NODE = 6
BYTES_PER_DOF = 10_000
#: the default limits: about 2 minutes and 1 GB for verify on a 2-core machine
MAX_CELLS = 5_000
MAX_DOF = MAX_CELLS * NODES_PER_CELL * DOF_PER_NODE


@dataclass(frozen=True, slots=True, kw_only=True)
class SizeEstimate:
    """Upper bounds on the model a spec makes (counts; memory in bytes)."""

    chord_cells: int
    span_cells: int
    layers: int

    @property
    def cells(self) -> int:
        return self.chord_cells * self.span_cells * self.layers

    @property
    def struts(self) -> int:
        return self.cells * STRUTS_PER_CELL

    @property
    def dof(self) -> int:
        return self.cells * NODES_PER_CELL * DOF_PER_NODE

    @property
    def memory_bytes(self) -> int:
        return self.dof * BYTES_PER_DOF

    def describe(self) -> str:
        return (f"about {self.cells:,} cells ({self.chord_cells:,} chordwise x {self.span_cells:,}"
                f" spanwise x {self.layers} layer{'s' if self.layers > 1 else ''}),"
                f" {self.struts:,} struts, {self.dof:,} DOF and"
                f" {self.memory_bytes / 1e9:.2g} GB for the frame solve")


def estimate_size(spec: WingSpecFile) -> SizeEstimate:
    """The upper-bound size of ``spec``'s model, from the spec alone (nothing is built)."""
    chord_cells = max(1, math.ceil(spec.wing.chord_mm / spec.lattice.pitch_mm))
    return SizeEstimate(chord_cells=chord_cells, span_cells=spec.half_span_cells,
                        layers=spec.lattice.layers)


def check_size(spec: WingSpecFile, *, allow_large: bool = False) -> SizeEstimate:
    """The estimate; ProblemTooLarge (exit 2) beyond :data:`MAX_CELLS` unless ``allow_large``."""
    size = estimate_size(spec)
    if not allow_large and size.cells > MAX_CELLS:
        raise ProblemTooLarge(f"this spec makes {size.describe()}; the limit is {MAX_CELLS:,}"
                              " cells (a larger pitch or a shorter span, or --allow-large on a"
                              " machine with the memory and time)")
    return size
