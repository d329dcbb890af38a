"""A single-stroke font for part ids that a machine marks: open polylines a waterjet's etch (or
scribe) pass or a laser's score pass follows once, no filled glyphs (FABRICATION.md: etch with
single-stroke text converted to polylines).

Glyphs are drawn on a 4 x 6 grid (x right, y up, the baseline at y = 0) and cover what part and
strip ids are made of: the kinds' letters, digits and a few signs. Zeros are slashed so that they
do not read as O; an S is rounded so that it does not read as 5; an I has serifs at both ends
so that it does not read as 1.
"""

from __future__ import annotations

import numpy as np

#: glyph cell: width and height in grid units; the advance adds one unit of space
WIDTH, HEIGHT, ADVANCE = 4.0, 6.0, 5.0

GLYPHS: dict[str, tuple[tuple[tuple[float, float], ...], ...]] = {
    "0": (((0, 0), (4, 0), (4, 6), (0, 6), (0, 0)), ((0, 0), (4, 6))),
    "1": (((1, 5), (2, 6), (2, 0)), ((1, 0), (3, 0))),
    "2": (((0, 6), (4, 6), (4, 3), (0, 3), (0, 0), (4, 0)),),
    "3": (((0, 6), (4, 6), (4, 0), (0, 0)), ((1, 3), (4, 3))),
    "4": (((0, 6), (0, 3), (4, 3)), ((3, 6), (3, 0))),
    "5": (((4, 6), (0, 6), (0, 3), (4, 3), (4, 0), (0, 0)),),
    "6": (((4, 6), (0, 6), (0, 0), (4, 0), (4, 3), (0, 3)),),
    "7": (((0, 6), (4, 6), (1, 0)),),
    "8": (((0, 0), (4, 0), (4, 6), (0, 6), (0, 0)), ((0, 3), (4, 3))),
    "9": (((4, 3), (0, 3), (0, 6), (4, 6), (4, 0), (0, 0)),),
    "C": (((4, 6), (0, 6), (0, 0), (4, 0)),),
    "I": (((0, 6), (4, 6)), ((2, 6), (2, 0)), ((0, 0), (4, 0))),  # serifs both ends: not a 1
    "L": (((0, 6), (0, 0), (4, 0)),),
    "P": (((0, 0), (0, 6), (4, 6), (4, 3), (0, 3)),),
    "R": (((0, 0), (0, 6), (4, 6), (4, 3), (0, 3), (4, 0)),),
    "S": (((4, 5), (3, 6), (1, 6), (0, 5), (0, 4), (1, 3), (3, 3), (4, 2), (4, 1), (3, 0),
           (1, 0), (0, 1)),),
    "T": (((0, 6), (4, 6)), ((2, 6), (2, 0))),
    "U": (((0, 6), (0, 0), (4, 0), (4, 6)),),
    "-": (((1, 3), (3, 3)),),
    ".": (((2, 0), (2, 0.6)),),
}


def text_size(text: str, height_mm: float) -> tuple[float, float]:
    """(width, height) [mm] of ``text`` set at ``height_mm`` (cap height)."""
    return (ADVANCE * len(text) - (ADVANCE - WIDTH)) * height_mm / HEIGHT, height_mm


def stroke_text(text: str, height_mm: float, centre: tuple[float, float] = (0.0, 0.0),
                vertical: bool = False) -> list[np.ndarray]:
    """The strokes of ``text`` as open polylines, each (k, 2) [mm], centred on ``centre``;
    ``vertical``: turned 90 deg counter-clockwise (reading upwards). Raises ValueError for a
    character the font does not have."""
    missing = sorted(set(text) - set(GLYPHS))
    if missing:
        raise ValueError(f"the stroke font has no {''.join(missing)!r}")
    s = height_mm / HEIGHT
    w, h = text_size(text, height_mm)
    out = []
    for i, ch in enumerate(text):
        for stroke in GLYPHS[ch]:
            p = (np.asarray(stroke, dtype=np.float64) + [ADVANCE * i, 0.0]) * s - [w / 2, h / 2]
            if vertical:
                p = np.column_stack([-p[:, 1], p[:, 0]])
            out.append(p + np.asarray(centre, dtype=np.float64))
    return out
