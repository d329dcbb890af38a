"""Natural modes and their classification from the modal displacements.

A mode shape is split, station by station along the span (nodes grouped by y), into the rigid
motion of each section — heave (z, "bending"), sway (x, "in-plane bending"), axial (y) and twist
about y ("torsion", as twist x the section's radius of gyration) — and what is left over
("local": the section's in-plane distortion, struts flexing between nodes; axial warping of
the section is not counted as local). The kind is the share that holds at least
``DOMINANT_SHARE`` of the section motion, else "coupled" (named after its two largest shares, e.g.
"coupled bending-torsion"); "local" when the leftover outweighs the section motion. The order
(1st, 2nd, ...) of a labelled mode counts the modes of its kind in frequency order; ``order``
keeps one more than the number of sign changes of the dominant component along the span.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DOMINANT_SHARE = 0.7
KINDS = ("bending", "in-plane bending", "axial", "torsion")


@dataclass(frozen=True, slots=True, kw_only=True)
class ModeShape:
    """frequency_hz [Hz]; kind: torsion | bending | in-plane bending | axial | coupled | local;
    label: e.g. "1st torsion"; shares: fraction of the squared section motion per component
    (bending, in-plane bending, axial, torsion) and local (leftover over everything)."""

    index: int
    frequency_hz: float
    kind: str
    label: str
    order: int
    shares: dict[str, float]


def signed_mode_shapes(shapes: np.ndarray) -> np.ndarray:
    """``shapes`` (k, n, 6) with each mode's largest component made positive.

    A mode's sign is arbitrary; fixing it makes pictures and files reproducible.
    """
    flat = shapes.reshape(len(shapes), -1)
    big = np.argmax(np.abs(flat), axis=1)
    return shapes * np.sign(flat[np.arange(len(flat)), big])[:, None, None]


def _ordinal(k: int) -> str:
    return f"{k}{'th' if 10 <= k % 100 <= 20 else {1: 'st', 2: 'nd', 3: 'rd'}.get(k % 10, 'th')}"


def classify_mode(nodes: np.ndarray, shape: np.ndarray, *, radius: float | None = None,
                  axis_xz: tuple[float, float] | None = None, station_tol: float = 1e-6) -> tuple[str, str, int, dict[str, float]]:
    """Classify one mode shape.

    nodes (n, 3) [m]; shape (n, 6) modal displacements [m, rad]; span along y.
    radius : [m] radius that turns twist into displacement for stations of a single node (a
        beam line), where the twist is the node's own rotation about y; default: the RMS
        distance of all nodes from their station's centre (or 1 when that is zero).
    axis_xz : (x, z) [m] of the twist axis (the torque tube's): heave and sway are measured
        there, so a pure twist about the tube has no bending share; default: each station's
        centroid.
    Returns (kind, label, order, shares).
    """
    y = np.round(nodes[:, 1] / station_tol).astype(np.int64)
    _, station, counts = np.unique(y, return_inverse=True, return_counts=True)
    ns = counts.size
    cnt = counts.astype(float)

    def per_station(v):
        return np.bincount(station, weights=v, minlength=ns) / cnt

    cx, cz = per_station(nodes[:, 0]), per_station(nodes[:, 2])
    rx, rz = nodes[:, 0] - cx[station], nodes[:, 2] - cz[station]
    ux, uy, uz = shape[:, 0], shape[:, 1], shape[:, 2]
    mx, my, mz = per_station(ux), per_station(uy), per_station(uz)
    den = np.bincount(station, weights=rx**2 + rz**2, minlength=ns)
    num = np.bincount(station, weights=(uz - mz[station]) * rx - (ux - mx[station]) * rz,
                      minlength=ns)
    spread = den > 1e-12 * max(float(np.abs(nodes).max()), 1.0) ** 2
    theta = np.where(spread, num / np.where(spread, den, 1.0), -per_station(shape[:, 4]))
    if axis_xz is not None:  # section motion referred to the twist axis
        mz = mz + theta * (axis_xz[0] - cx) * spread
        mx = mx - theta * (axis_xz[1] - cz) * spread
        fit_x = mx[station] - theta[station] * (nodes[:, 2] - axis_xz[1]) * spread[station]
        fit_z = mz[station] + theta[station] * (nodes[:, 0] - axis_xz[0]) * spread[station]
    else:
        fit_x = mx[station] - theta[station] * rz * spread[station]
        fit_z = mz[station] + theta[station] * rx * spread[station]
    r_all = float(np.sqrt((rx**2 + rz**2).mean()))
    r_single = radius if radius is not None else (r_all if r_all > 0 else 1.0)
    r_station = np.where(spread, np.sqrt(den / cnt), r_single)
    parts = {"bending": mz, "in-plane bending": mx, "axial": my, "torsion": theta * r_station}
    energy = {k: float((cnt * v**2).sum()) for k, v in parts.items()}
    local = float(((ux - fit_x) ** 2 + (uz - fit_z) ** 2).sum())  # axial warping is not local
    section = sum(energy.values())
    total = section + local
    shares = {k: (v / section if section > 0 else 0.0) for k, v in energy.items()}
    shares["local"] = local / total if total > 0 else 0.0
    ranked = sorted(KINDS, key=lambda k: -shares[k])
    top = ranked[0]
    series = parts[top][np.argsort(np.unique(y))]
    big = series[np.abs(series) > 0.05 * np.abs(series).max()] if series.size else series
    order = int(np.count_nonzero(np.diff(np.sign(big)) != 0)) + 1 if big.size else 1
    if shares["local"] > 0.5:
        return "local", "local", order, shares
    if shares[top] >= DOMINANT_SHARE:
        return top, f"{_ordinal(order)} {top}", order, shares
    pair = "-".join(sorted(ranked[:2], key=KINDS.index))
    return "coupled", f"coupled {pair}", order, shares


def classify_modes(nodes: np.ndarray, freqs: np.ndarray, shapes: np.ndarray, *,
                   radius: float | None = None, axis_xz: tuple[float, float] | None = None) -> tuple[ModeShape, ...]:
    """:func:`classify_mode` for every mode (k,) [Hz], (k, n, 6)."""
    out = []
    seen: dict[str, int] = {}
    for i, (f, s) in enumerate(zip(freqs, shapes)):
        kind, label, order, shares = classify_mode(nodes, s, radius=radius, axis_xz=axis_xz)
        if kind in KINDS:  # named in frequency order: the first torsion mode found is "1st"
            seen[kind] = seen.get(kind, 0) + 1
            label = f"{_ordinal(seen[kind])} {kind}"
        out.append(ModeShape(index=i + 1, frequency_hz=float(f), kind=kind, label=label,
                             order=order, shares={k: round(v, 4) for k, v in shares.items()}))
    return tuple(out)
