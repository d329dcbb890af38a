"""Synthetic flat parts for the DXF, nesting and review tests (no wing geometry involved)."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon, box

from fabgen.parts.flat import FlatPart

STRUT_MM = 1.524
INSIDE_R_MM = 0.5


def naca00xx(chord_mm: float, thickness: float, n: int = 60) -> Polygon:
    """Symmetric NACA 4-digit airfoil with a sharp trailing edge [mm]."""
    beta = np.linspace(0.0, np.pi, n)
    x = 0.5 * (1.0 - np.cos(beta))
    yt = 5 * thickness * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1036 * x**4)
    upper = np.column_stack([x[::-1], yt[::-1]]) * chord_mm
    lower = np.column_stack([x[1:-1], -yt[1:-1]]) * chord_mm
    return Polygon(np.vstack([upper, lower]))


def rib_part(part_id: str = "RB01", chord_mm: float = 200.0, quantity: int = 3) -> FlatPart:
    """A rib: airfoil outline, Warren-truss triangular cut-outs, a solid nose with a round hole."""
    foil = naca00xx(chord_mm, 0.15)
    inner = foil.buffer(-2.0 * STRUT_MM, join_style="mitre")
    xs = np.linspace(0.32 * chord_mm, 0.92 * chord_mm, 9)
    struts = [LineString([(xs[i], -40.0 if i % 2 == 0 else 40.0), (xs[i + 1], 40.0 if i % 2 == 0 else -40.0)])
              for i in range(len(xs) - 1)]
    bands = shapely.union_all([s.buffer(STRUT_MM / 2, cap_style="flat", join_style="mitre") for s in struts])
    bands = bands.union(box(-1.0, -50.0, xs[0], 50.0))  # solid nose for the torque-tube hole
    cut = inner.difference(bands)
    cutouts = [g for g in getattr(cut, "geoms", [cut]) if not g.buffer(-2.0).is_empty]
    outline = foil.difference(shapely.union_all(cutouts))
    return FlatPart(part_id=part_id, outline=outline, round_holes=np.array([[0.2 * chord_mm, 0.0, 6.0]]),
                    inside_radius_mm=INSIDE_R_MM, quantity=quantity)


def square_part(part_id: str = "SQ01", quantity: int = 4) -> FlatPart:
    """A 60 mm square with one round hole (r = 10 mm) in the middle."""
    return FlatPart(part_id=part_id, outline=box(0, 0, 60, 60), round_holes=np.array([[30.0, 30.0, 10.0]]),
                    inside_radius_mm=INSIDE_R_MM, quantity=quantity)


def strip_part(part_id: str = "ST01", length_mm: float = 1000.0, height_mm: float = 40.0,
               quantity: int = 2) -> FlatPart:
    """A long strip with a row of diamond cut-outs (sharp corners, filleted at export)."""
    pitch = 40.0
    hw, hh = 16.0, height_mm / 2 - 2 * STRUT_MM
    diamonds = [Polygon([(cx - hw, height_mm / 2), (cx, height_mm / 2 - hh), (cx + hw, height_mm / 2),
                         (cx, height_mm / 2 + hh)])
                for cx in np.arange(pitch, length_mm - pitch / 2, pitch)]
    outline = box(0, 0, length_mm, height_mm).difference(shapely.union_all(diamonds))
    return FlatPart(part_id=part_id, outline=outline, round_holes=np.array([[10.0, height_mm / 2, 2.5],
                    [length_mm - 10.0, height_mm / 2, 2.5]]), inside_radius_mm=INSIDE_R_MM, quantity=quantity)


def spar_sheet_part(part_id: str = "SP01", quantity: int = 1) -> FlatPart:
    """A 300 × 900 mm perforated sheet: square cut-outs on a grid plus round holes."""
    holes = [box(x, y, x + 40, y + 40) for x in np.arange(15.0, 280.0, 56.0) for y in np.arange(15.0, 880.0, 56.0)
             if x + 40 < 290 and y + 40 < 890]
    outline = box(0, 0, 300, 900).difference(shapely.union_all(holes))
    rh = np.array([[x + 48.0, y + 48.0, 3.0] for x in np.arange(15.0, 230.0, 56.0) for y in np.arange(15.0, 820.0, 56.0)])
    return FlatPart(part_id=part_id, outline=outline, round_holes=rh, inside_radius_mm=INSIDE_R_MM, quantity=quantity)


def bracket_part(part_id: str = "LB01", quantity: int = 6) -> FlatPart:
    """An L bracket: one material-side concave corner on the exterior."""
    outline = Polygon([(0, 0), (50, 0), (50, 12), (12, 12), (12, 50), (0, 50)])
    return FlatPart(part_id=part_id, outline=outline, inside_radius_mm=1.0, quantity=quantity)


def all_sample_parts() -> list[FlatPart]:
    """The full synthetic set."""
    return [rib_part(), square_part(), strip_part(), spar_sheet_part(), bracket_part()]
