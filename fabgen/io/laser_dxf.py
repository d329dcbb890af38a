"""Laser DXF codec (FABRICATION.md section 2): film parts for a CO2 laser.

Layers, in this order in the layer table and in the file: ``SCORE`` (ACI 3, green: open
single-stroke polylines, the strips' id marks, scored at low power, not cut through; only where
there are marks), ``PINHOLES`` (ACI 5, blue: every inner cut, so the laser cuts them next) then
``OUTLINE`` (ACI 1, red: the outer contours). Colours are
set on every entity as well, because laser software maps colour to operation. R2000, units mm
(``$INSUNITS = 4``), closed LWPOLYLINEs with bulges for arcs and CIRCLEs, coordinates on a 1 µm
grid, default lineweight (hairline). Deterministic: fixed meta data (set before ``ezdxf.new``),
CLASSES registered in sorted order, handles sequential, no time stamps.

Takes plain arrays and knows nothing of wings: rings are ``(n, 3) float64`` ``x [mm], y [mm],
bulge`` (closed, no repeated end vertex), circles ``(k, 3) float64`` ``cx, cy, r [mm]``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field

import ezdxf
import numpy as np

from fabgen.io.dxf import _fixed_meta, _FastSpace, write_document  # one way to write DXF

#: write the entities as text (:class:`fabgen.io.dxf._FastSpace`); False builds them in ezdxf
#: (the tests hold the two to the same bytes)
FAST_WRITER = True

#: (layer name, ACI colour) in cutting order
LAYERS = (("PINHOLES", 5), ("OUTLINE", 1))
#: the marks' layer, processed first (a score, not a cut)
SCORE_LAYER = ("SCORE", 3)
#: output grid [mm]
GRID_MM = 1e-3


@dataclass(frozen=True, slots=True, kw_only=True)
class LaserDrawing:
    """What one laser file holds.

    inner : closed bulge rings cut first (slots, detent holes, inner squares)
    circles : (k, 3) round holes cx, cy, r [mm], cut first
    outlines : closed bulge rings of the parts' outer contours, cut last
    marks : open (k, 2) polylines [mm] scored before anything is cut (id marks)
    """

    inner: tuple[np.ndarray, ...] = ()
    circles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    outlines: tuple[np.ndarray, ...] = ()
    marks: tuple[np.ndarray, ...] = ()


def _q(a: np.ndarray) -> np.ndarray:
    """Coordinates on the output grid (and no negative zero)."""
    return np.round(np.asarray(a, dtype=np.float64) / GRID_MM) * GRID_MM + 0.0


def _arc_extremes(ring: np.ndarray) -> np.ndarray:
    """(m, 2) vertices and arc apexes of a bulge ring [mm], for the drawing's extents."""
    p = ring[:, :2]
    nxt = np.roll(p, -1, axis=0)
    b = ring[:, 2]
    mid = 0.5 * (p + nxt)
    chord = nxt - p
    left = np.column_stack([-chord[:, 1], chord[:, 0]])  # sagitta b * c/2 to the right of CCW
    apex = mid - left * (b / 2)[:, None]
    return np.vstack([p, apex[b != 0]])


def write_laser_dxf(path: str | os.PathLike, drawing: LaserDrawing) -> None:
    """Write ``drawing`` to ``path``: marks (SCORE) first, inner cuts (PINHOLES), then outlines
    (OUTLINE)."""
    with _fixed_meta():
        doc = ezdxf.new("R2000", units=ezdxf.units.MM, setup=False)
        for name, colour in ((SCORE_LAYER,) if drawing.marks else ()) + LAYERS:
            doc.layers.add(name, color=colour)
        space = _FastSpace(doc) if FAST_WRITER else None
        msp = space or doc.modelspace()
        pts = []
        for line in drawing.marks:
            xy = _q(line)
            msp.add_lwpolyline(xy.tolist(), format="xy", close=False,
                               dxfattribs={"layer": SCORE_LAYER[0], "color": SCORE_LAYER[1]})
            pts.append(xy)
        (hole_layer, hole_colour), (out_layer, out_colour) = LAYERS
        for ring in drawing.inner:
            r = np.column_stack([_q(ring[:, :2]), ring[:, 2]])
            msp.add_lwpolyline(r.tolist(), format="xyb", close=True,
                               dxfattribs={"layer": hole_layer, "color": hole_colour})
            pts.append(_arc_extremes(r))
        for cx, cy, rad in _q(np.asarray(drawing.circles).reshape(-1, 3)):
            msp.add_circle((cx, cy), rad, dxfattribs={"layer": hole_layer, "color": hole_colour})
            pts.append(np.array([[cx - rad, cy - rad], [cx + rad, cy + rad]]))
        for ring in drawing.outlines:
            r = np.column_stack([_q(ring[:, :2]), ring[:, 2]])
            msp.add_lwpolyline(r.tolist(), format="xyb", close=True,
                               dxfattribs={"layer": out_layer, "color": out_colour})
            pts.append(_arc_extremes(r))
        if pts:
            allp = np.vstack(pts)
            lo, hi = allp.min(axis=0), allp.max(axis=0)
            doc.header["$EXTMIN"] = (float(lo[0]), float(lo[1]), 0.0)
            doc.header["$EXTMAX"] = (float(hi[0]), float(hi[1]), 0.0)
            size = hi - lo
            doc.set_modelspace_vport(height=float(max(size[1], size[0] / 1.5) * 1.1),
                                     center=(float(lo[0] + size[0] / 2),
                                             float(lo[1] + size[1] / 2)))
        types = set(doc.entitydb.dxf_types_in_use()) | (space.types if space else set())
        for name in sorted(types):
            doc.classes.add_class(name)  # hash-seed independent CLASSES order
        write_document(doc, path, space)


def transform_ring(ring: np.ndarray, rotation_deg: float, dx_mm: float,
                   dy_mm: float) -> np.ndarray:
    """A bulge ring rotated counter-clockwise about the origin, then translated [mm] (bulges
    keep their sign: a rotation keeps the orientation)."""
    a = np.radians(rotation_deg)
    c, s = np.cos(a), np.sin(a)
    x, y = ring[:, 0], ring[:, 1]
    return np.column_stack([c * x - s * y + dx_mm, s * x + c * y + dy_mm, ring[:, 2]])


def transform_circles(circles: np.ndarray, rotation_deg: float, dx_mm: float,
                      dy_mm: float) -> np.ndarray:
    """(k, 3) circles moved like :func:`transform_ring` [mm]."""
    c3 = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
    moved = transform_ring(np.column_stack([c3[:, :2], np.zeros(len(c3))]), rotation_deg,
                           dx_mm, dy_mm)
    return np.column_stack([moved[:, :2], c3[:, 2]])


def merge(drawings: Sequence[LaserDrawing]) -> LaserDrawing:
    """One drawing of several (every inner cut still before every outline)."""
    circles = [np.asarray(d.circles).reshape(-1, 3) for d in drawings]
    return LaserDrawing(inner=tuple(r for d in drawings for r in d.inner),
                        circles=np.vstack(circles) if circles else np.zeros((0, 3)),
                        outlines=tuple(r for d in drawings for r in d.outlines),
                        marks=tuple(m for d in drawings for m in d.marks))
