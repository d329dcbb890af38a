"""Does every part fit the stock sheet? Checked as soon as the parts are outlined, so ``verify``
and ``generate`` both say so before the heavy stages, with what would make it fit."""

from __future__ import annotations

import math

from fabgen.errors import SpecError
from fabgen.parts.catalog import PartCatalog
from fabgen.wing import WingGeometry


def check_stock(wing: WingGeometry, catalog: PartCatalog) -> None:
    """SpecError naming the first part type that fits the sheet (less its margins) in neither
    orientation, with the sheet size it needs and, for parts as long as the span, the longest
    half span that fits."""
    m = wing.spec.machine
    usable = sorted((m.sheet_length_mm - 2 * m.sheet_margin_mm,
                     m.sheet_width_mm - 2 * m.sheet_margin_mm), reverse=True)
    for ptype in catalog.types:
        x0, y0, x1, y1 = ptype.flat.outline.bounds
        size = sorted((x1 - x0, y1 - y0), reverse=True)
        if size[0] <= usable[0] + 1e-9 and size[1] <= usable[1] + 1e-9:
            continue
        need = [s + 2 * m.sheet_margin_mm for s in size]
        hint = (f"use a sheet of at least {math.ceil(need[0])} x {math.ceil(need[1])} mm"
                if size[1] > usable[1] else f"use a sheet at least {math.ceil(need[0])} mm long")
        grid = wing.grid
        if size[0] > usable[0] and size[0] > 0.9 * grid.span_mm:  # grows with the span
            cells = grid.n_span - math.ceil((size[0] - usable[0]) / grid.pitch_mm)
            if cells >= 1:
                hint = (f"the longest half span that fits is {cells} cells"
                        f" ({cells * grid.pitch_mm:g} mm), or {hint}")
        raise SpecError(
            f"machine.sheet_length_mm x sheet_width_mm = {m.sheet_length_mm:g} x"
            f" {m.sheet_width_mm:g} mm: part {ptype.part_id} ({size[0]:.1f} x {size[1]:.1f} mm)"
            f" fits it in no orientation with {m.sheet_margin_mm:g} mm margins; {hint}")
