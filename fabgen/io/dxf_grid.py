"""The 1 µm grid every written DXF coordinate sits on, without ezdxf: what the part files hold
(:func:`quantised_ring`), for the writer (:mod:`fabgen.io.dxf`) and for the part repair's
review, which must see the part as it will be written but need not load ezdxf to do so."""

from __future__ import annotations

import math

import numpy as np

from fabgen.errors import GeometryError
from fabgen.tolerance import tol

#: grid every written coordinate is rounded to [mm] (1 µm)
QUANTUM_MM = tol.snap_mm
#: decimals matching :data:`QUANTUM_MM`
_DECIMALS = round(-math.log10(QUANTUM_MM))
#: decimals of written bulges [-]
_BULGE_DECIMALS = 12


def quantised_ring(ring: np.ndarray, name: str) -> np.ndarray:
    """(m, 3) ``x, y, bulge`` of ``ring`` exactly as a part file holds it (1 µm grid, arcs
    keeping their radius, collapsed segments dropped): what the review reads back."""
    return np.array(_quantised_xyb(ring, name), dtype=np.float64).reshape(-1, 3)


def _round_like_python(v: np.ndarray, decimals: int) -> np.ndarray:
    """``round(x, decimals) + 0.0`` of every element, as Python's correctly rounded ``round``
    gives it (NumPy's scaled rounding can differ where x * 10**decimals lies within a few ulps
    of a half: those few are rounded by Python)."""
    scale = 10.0 ** decimals
    scaled = v * scale
    out = np.round(scaled) / scale + 0.0
    frac = np.abs(scaled - np.floor(scaled) - 0.5)  # exact: of the product as computed
    near = np.flatnonzero(~(frac > 8.0 * np.spacing(np.abs(scaled)) + 1e-12))
    for k in near.tolist():
        out[k] = round(float(v[k]), decimals) + 0.0
    return out


def _quantised_xyb(ring: np.ndarray, name: str) -> np.ndarray:
    """(m, 3) ring vertices on the 1 µm grid (arcs keeping their radius); segments that
    collapse are dropped (a run of equal points keeps its last bulge)."""
    ring = np.asarray(ring, dtype=np.float64)
    n = len(ring)
    qx = _round_like_python(ring[:, 0], _DECIMALS)
    qy = _round_like_python(ring[:, 1], _DECIMALS)
    bq = ring[:, 2].copy()
    xs, ys, bs = ring[:, 0], ring[:, 1], ring[:, 2]
    for i in np.flatnonzero(bs != 0.0).tolist():  # the arcs: keep each one's radius
        b = float(bs[i])
        j = (i + 1) % n
        c = math.hypot(float(xs[j] - xs[i]), float(ys[j] - ys[i]))
        cq = math.hypot(float(qx[j] - qx[i]), float(qy[j] - qy[i]))
        sweep = 4.0 * math.atan(abs(b))
        r = c / (2.0 * math.sin(sweep / 2.0))
        if sweep < math.pi and cq > 0.0:
            b = math.copysign(math.tan(math.asin(min(1.0, cq / (2.0 * r))) / 2.0), b)
        bq[i] = b
    bq = _round_like_python(bq, _BULGE_DECIMALS)
    pts = np.column_stack([qx, qy, bq])
    same_next = np.r_[(qx[:-1] == qx[1:]) & (qy[:-1] == qy[1:]), False]
    out = pts[~same_next]  # of a run of equal points, the last (its bulge) stays
    while len(out) > 1 and out[0, 0] == out[-1, 0] and out[0, 1] == out[-1, 1]:
        out = out[:-1]
    if len(out) < 2 or (len(out) == 2 and out[0, 2] == 0.0 and out[1, 2] == 0.0):
        raise GeometryError(f"{name}: contour collapses on the {QUANTUM_MM} mm grid")
    return out
