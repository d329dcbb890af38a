"""Airfoil sections: NACA 4-digit generation and the surface queries the lattice needs.

Coordinates are in millimetres in the wing frame: x chordwise from the leading edge (x = 0) to
the trailing edge (x = chord), z up. Both surfaces are stored from leading to trailing edge and
queried by linear interpolation in x (cosine-spaced points make that accurate to microns).
Reading and writing ``.dat`` files lives in :mod:`fabgen.io.airfoil_dat`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import Polygon

from fabgen.errors import GeometryError, SpecError


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, slots=False, kw_only=True)
class Airfoil:
    """A closed section given by its two surfaces.

    upper, lower : (n, 2) float64 [mm] — (x, z) from the leading edge to the trailing edge,
        x strictly increasing, sharing the leading-edge point.
    """

    name: str
    upper: np.ndarray
    lower: np.ndarray

    def __post_init__(self) -> None:
        for side in ("upper", "lower"):
            pts = np.asarray(getattr(self, side), dtype=np.float64)
            if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
                raise GeometryError(f"airfoil {self.name}: {side} surface needs (n >= 3, 2) points")
            if not np.all(np.diff(pts[:, 0]) > 0):
                raise GeometryError(f"airfoil {self.name}: {side} surface x must increase from the"
                                    " leading to the trailing edge")
            object.__setattr__(self, side, _readonly(pts))

    # -- construction --------------------------------------------------------------------------

    @classmethod
    def from_outline(cls, name: str, outline: np.ndarray) -> "Airfoil":
        """Split a closed outline (any start, any direction) at its leftmost point."""
        pts = np.asarray(outline, dtype=np.float64)
        if np.allclose(pts[0], pts[-1]):
            pts = pts[:-1]
        i_le = int(np.argmin(pts[:, 0]))
        pts = np.roll(pts, -i_le, axis=0)
        i_te = int(np.argmax(pts[:, 0]))
        a = pts[: i_te + 1]
        b = np.vstack([pts[i_te:], pts[:1]])[::-1]
        if np.mean(a[:, 1]) < np.mean(b[:, 1]):
            a, b = b, a
        return cls(name=name, upper=_strictly_increasing(a), lower=_strictly_increasing(b))

    def scaled(self, chord_mm: float) -> "Airfoil":
        """This section translated to x_le = 0 and scaled to ``chord_mm``."""
        x0, s = self.x_min, chord_mm / self.chord

        def scale(pts: np.ndarray) -> np.ndarray:
            return np.column_stack([(pts[:, 0] - x0) * s, pts[:, 1] * s])

        return Airfoil(name=self.name, upper=scale(self.upper), lower=scale(self.lower))

    def resampled(self, points_per_side: int = 121) -> "Airfoil":
        """The section through the same points, resampled by an interpolating cubic spline
        along the outline (chord-length parameter) to ``points_per_side`` cosine-spaced points
        per surface: a coarse file's straight chords, which facet the surface by more than a
        strut, become a smooth curve through every given point."""
        from scipy.interpolate import CubicSpline

        out = []
        for pts in (self.upper, self.lower):
            s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
            spline = CubicSpline(s, pts, bc_type="not-a-knot")
            t = s[-1] * 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, points_per_side)))
            xy = spline(t)
            xy[0], xy[-1] = pts[0], pts[-1]
            out.append(xy)
        return Airfoil(name=self.name, upper=_strictly_increasing(out[0]),
                       lower=_strictly_increasing(out[1]))

    def largest_gap(self) -> float:
        """The longest straight chord between neighbouring points of the outline [mm]."""
        return float(max(np.hypot(*np.diff(p, axis=0).T).max() for p in (self.upper, self.lower)))

    # -- queries -------------------------------------------------------------------------------

    @property
    def chord(self) -> float:
        """Chord length [mm] (leading edge to the further trailing-edge point)."""
        return float(max(self.upper[-1, 0], self.lower[-1, 0]) - self.upper[0, 0])

    def z_upper(self, x: np.ndarray | float) -> np.ndarray:
        """Upper-surface z [mm] at chordwise x [mm] (clamped to the section)."""
        return np.interp(x, self.upper[:, 0], self.upper[:, 1])

    def z_lower(self, x: np.ndarray | float) -> np.ndarray:
        """Lower-surface z [mm] at chordwise x [mm]."""
        return np.interp(x, self.lower[:, 0], self.lower[:, 1])

    def thickness(self, x: np.ndarray | float) -> np.ndarray:
        """Local thickness z_upper - z_lower [mm] at x [mm] (0 outside the section)."""
        x = np.asarray(x, dtype=np.float64)
        t = self.z_upper(x) - self.z_lower(x)
        inside = (x >= self.x_min) & (x <= self.x_max)
        return np.where(inside, t, 0.0)

    def camber(self, x: np.ndarray | float) -> np.ndarray:
        """Mean line z [mm] at x [mm]: halfway between the surfaces at the same x."""
        return 0.5 * (self.z_upper(x) + self.z_lower(x))

    @property
    def x_min(self) -> float:
        return float(self.upper[0, 0])

    @property
    def x_max(self) -> float:
        return float(min(self.upper[-1, 0], self.lower[-1, 0]))

    def max_thickness(self) -> tuple[float, float]:
        """(x, thickness) of the thickest station [mm]."""
        x = np.linspace(self.x_min, self.x_max, 2001)
        t = self.thickness(x)
        i = int(np.argmax(t))
        return float(x[i]), float(t[i])

    @cached_property
    def outline(self) -> np.ndarray:
        """(k, 2) [mm] closed-ring coordinates, Selig order: TE, upper to LE, lower to TE."""
        return np.vstack([self.upper[::-1], self.lower[1:]])

    def polygon(self) -> Polygon:
        """The section as a valid shapely polygon [mm]."""
        poly = Polygon(self.outline)
        if not poly.is_valid:
            poly = shapely.make_valid(poly)
            if poly.geom_type != "Polygon":
                raise GeometryError(f"airfoil {self.name}: outline self-intersects")
        return poly

    def arc_length(self, side: str) -> np.ndarray:
        """Cumulative arc length [mm] along ``side`` ('upper'/'lower') from the LE, per point."""
        pts = self.upper if side == "upper" else self.lower
        seg = np.hypot(*np.diff(pts, axis=0).T)
        return np.concatenate([[0.0], np.cumsum(seg)])

    def arc_length_at(self, side: str, x: np.ndarray | float) -> np.ndarray:
        """Arc length [mm] from the leading edge to chordwise x along ``side``."""
        pts = self.upper if side == "upper" else self.lower
        return np.interp(x, pts[:, 0], self.arc_length(side))

    def perimeter(self) -> float:
        """Length of the whole outline [mm]."""
        return float(self.arc_length("upper")[-1] + self.arc_length("lower")[-1])

    def inset(self, distance_mm: float, *, name: str | None = None) -> "Airfoil":
        """The section offset inward by ``distance_mm`` (round joins), as a new Airfoil.

        Raises GeometryError when nothing is left.
        """
        if distance_mm == 0:
            return self
        inner = self.polygon().buffer(-distance_mm, quad_segs=32)
        if inner.is_empty:
            raise GeometryError(f"airfoil {self.name}: inset by {distance_mm} mm leaves nothing")
        if inner.geom_type == "MultiPolygon":
            inner = max(inner.geoms, key=lambda g: g.area)
        ring = np.asarray(inner.exterior.coords)
        return Airfoil.from_outline(name or f"{self.name} inset {distance_mm:g} mm", ring)


def _strictly_increasing(pts: np.ndarray) -> np.ndarray:
    """Keep the points whose x exceeds every x before them (drops duplicate LE/TE points and
    the backward loop an extreme cambered section's lower surface makes near the nose)."""
    x = pts[:, 0]
    before = np.concatenate([[-np.inf], np.maximum.accumulate(x)[:-1]])
    return pts[x > before + 1e-12]


def naca4(code: str, *, chord_mm: float = 1.0, points_per_side: int = 121,
          closed_te: bool = True) -> Airfoil:
    """NACA 4-digit section (Abbott & von Doenhoff), cosine spacing, scaled to ``chord_mm``.

    closed_te : use the closed trailing-edge coefficient (-0.1036 instead of -0.1015).
    The thickness is laid off perpendicular to the mean line, as the published tables do.
    """
    if len(code) != 4 or not code.isdigit():
        raise SpecError(f"airfoil.naca = {code!r}: must be 4 digits, e.g. '0012'")
    m = int(code[0]) / 100
    p = int(code[1]) / 10
    t = int(code[2:]) / 100
    if t <= 0:
        raise SpecError(f"airfoil.naca = {code!r}: thickness digits must be > 00")
    if m > 0 and p == 0:
        raise SpecError(f"airfoil.naca = {code!r}: cambered section needs a camber position digit")
    beta = np.linspace(0.0, np.pi, points_per_side)
    x = 0.5 * (1 - np.cos(beta))
    a4 = -0.1036 if closed_te else -0.1015
    yt = 5 * t * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 + a4 * x**4)
    if m > 0:
        fore = x < p
        yc = np.where(fore, m / p**2 * (2 * p * x - x**2), m / (1 - p) ** 2 * (1 - 2 * p + 2 * p * x - x**2))
        dyc = np.where(fore, 2 * m / p**2 * (p - x), 2 * m / (1 - p) ** 2 * (p - x))
    else:
        yc = np.zeros_like(x)
        dyc = np.zeros_like(x)
    theta = np.arctan(dyc)
    upper = np.column_stack([x - yt * np.sin(theta), yc + yt * np.cos(theta)])
    lower = np.column_stack([x + yt * np.sin(theta), yc - yt * np.cos(theta)])
    # a cambered section's true leading edge lies slightly ahead of x = 0: split it there
    outline = np.vstack([upper[::-1], lower[1:]]) * chord_mm
    return Airfoil.from_outline(f"NACA {code}", outline)
