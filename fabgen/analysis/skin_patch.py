"""Skin patch sizing (the paper's Figs. 10-12): patch pressure, Navier plate deflection, the pitch.

The paper sized the lattice pitch from the skin: the average pressure on a square skin patch
centred on the section's pressure peak (Fig. 11, over angle of attack and patch size), the
deflection of that patch as a simply supported Kirchhoff-Love plate under the average pressure by
Navier's double series (its Eq. 2; Fig. 12), and "the largest possible patch size before the
normalized displacement values become dependent on the angle of attack" (about 30 mm), then the
pitch that fits one regular octahedron in the spar area (P = 36.2 mm).

fabgen's reading, stated where the paper is not explicit:

* **Patch pressure**: |mean Cp| over a window of the patch's size along the section's contour
  (arc length, so it wraps round the leading edge), centred on the panel of largest |Cp|, times
  the dynamic pressure; the inside of the wing at freestream static pressure. Over the span, the
  station with the largest value (the lifting line's effective angle picks each station's Cp).
* **AoA dependence**: the patch's average over its peak pressure, ``p_avg / p_peak``; for a small
  patch it is 1 at every angle, and it falls off once the patch is wider than the suction peak,
  first at high angles where the peak is sharp. The criterion patch is the largest for which it
  stays above ``1 - AOA_DEPENDENCE_TOLERANCE`` at every angle of the envelope, i.e. for which
  the normalised displacement w D / (p_peak s^4) is the same at every angle within that
  tolerance.
* **Plate**: D = E t^3 / (12 (1 - nu^2)) (the paper's Eq. 3, 2 h^3 E / (3 (1 - nu)), is this with
  h the half depth and 1 - nu for 1 - nu^2); Eq. 2 as Timoshenko & Woinowsky-Krieger's eq. 137
  (the printed one has lost the 1/(m n) and the x/a, y/b placement). A 0.127 mm film deflecting
  by more than its thickness carries the pressure as a membrane as well, so the plate figure is
  an upper bound.
* **Panel**: the skin rests on the rib and stringer surface caps, P apart both ways: a square
  panel of clear span P - strut width.
* **The pitch**: on this reading the sharp pressure peaks (the stagnation point at low angles,
  the suction peak at high ones) make the patch average angle-dependent from a few millimetres
  on, so the criterion patch comes out far below the paper's 30 mm (verify/README.md); the
  recommended pitch is therefore the paper's last step alone, the largest regular octahedron in
  the thickest section less the skin (NACA 0012 at 12 in: 36.3 mm, the paper's 36.2 mm).
* **Large deflection**: the plate and membrane actions in parallel, q = q_plate(w) + q_membrane(w)
  with q_plate from the Navier series and q_membrane from Hencky's uniformly loaded circular
  membrane (w = 0.662 r (q r / (E t))^(1/3), nu = 0.3; r = half the panel) -- the form of
  Roark's large-deflection plate formulas. It equals the Navier figure while w << t and is what
  ``verify`` checks against ``max_skin_deflection_mm``; the Navier figure is reported beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabgen.analysis.aero import SectionPanels, WingAero, wing_aero

#: the patch's average may fall this far below its peak pressure at any angle before the
#: normalised deflection counts as angle-of-attack dependent
AOA_DEPENDENCE_TOLERANCE = 0.25
#: odd terms per direction in the Navier series (the centre deflection converges as 1/m^5)
NAVIER_TERMS = 25


def flexural_rigidity_nm(youngs_modulus_pa: float, thickness_m: float, poisson_ratio: float) -> float:
    """Plate flexural rigidity D = E t^3 / (12 (1 - nu^2)) [N m]."""
    return youngs_modulus_pa * thickness_m**3 / (12.0 * (1.0 - poisson_ratio**2))


def navier_deflection_m(pressure_pa, a_m, b_m, flexural_rigidity: float, x_m=None, y_m=None,
                        terms: int = NAVIER_TERMS) -> np.ndarray:
    """Deflection [m] of a simply supported a x b plate under uniform pressure (Navier series).

    w(x, y) = 16 q / (pi^6 D) sum_{m, n odd} sin(m pi x / a) sin(n pi y / b)
              / (m n (m^2/a^2 + n^2/b^2)^2)

    pressure_pa, a_m, b_m : broadcastable arrays [Pa], [m]; x_m, y_m : the point [m] (default the
    centre, where the deflection is largest); ``terms`` odd terms in each direction.
    """
    q = np.asarray(pressure_pa, dtype=float)
    a = np.asarray(a_m, dtype=float)
    b = np.asarray(b_m, dtype=float)
    x = a / 2 if x_m is None else np.asarray(x_m, dtype=float)
    y = b / 2 if y_m is None else np.asarray(y_m, dtype=float)
    k = 2 * np.arange(terms) + 1.0
    m = k[:, None]
    n = k[None, :]
    shape = np.broadcast(q, a, b, x, y).shape
    a, b, x, y = (np.broadcast_to(v, shape)[..., None, None] for v in (a, b, x, y))
    terms_mn = (np.sin(m * np.pi * x / a) * np.sin(n * np.pi * y / b)
                / (m * n * (m**2 / a**2 + n**2 / b**2) ** 2))
    return 16.0 * q / (np.pi**6 * flexural_rigidity) * terms_mn.sum(axis=(-2, -1))


#: Hencky's circular membrane under uniform pressure: w0 = HENCKY r (q r / (E t))^(1/3), nu = 0.3
HENCKY = 0.662


def large_deflection_m(pressure_pa: float, side_m: float, youngs_modulus_pa: float,
                       thickness_m: float, poisson_ratio: float) -> float:
    """Centre deflection [m] of a square film panel of ``side_m`` acting as plate and membrane.

    Solves q = w D / (c_p s^4) + E t (w / (HENCKY r))^3 / r for w (r = s / 2, c_p = the Navier
    square-plate coefficient 0.00406): the linear plate for w << t, Hencky's membrane for w >> t.
    """
    d = flexural_rigidity_nm(youngs_modulus_pa, thickness_m, poisson_ratio)
    k_plate = d / (square_plate_coefficient() * side_m**4)  # [Pa/m]
    r = side_m / 2
    k_mem = youngs_modulus_pa * thickness_m / (r * (HENCKY * r) ** 3)  # [Pa/m^3]
    q = abs(float(pressure_pa))
    if q == 0.0:
        return 0.0
    w = min(q / k_plate, (q / k_mem) ** (1.0 / 3.0))
    for _ in range(60):  # Newton on the monotone cubic k_mem w^3 + k_plate w - q
        f = k_mem * w**3 + k_plate * w - q
        w -= f / (3.0 * k_mem * w**2 + k_plate)
    return float(w)


def patch_pressure_coefficients(panels: SectionPanels, cp: np.ndarray,
                                patch_chords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean |Cp| over a patch centred on each row's largest |Cp|, and that peak |Cp|.

    cp : (a, k) pressure coefficients on ``panels``; patch_chords : (p,) patch sizes [chord
    fractions]. Returns ((a, p) |mean Cp| over the window, (a,) peak |Cp|).
    """
    cp = np.atleast_2d(cp)
    ds = panels.ds
    edges = np.r_[0.0, np.cumsum(ds)]
    total = edges[-1]
    peak_i = np.argmax(np.abs(cp), axis=1)
    centre = panels.s[peak_i]
    half = 0.5 * np.asarray(patch_chords, dtype=float)
    lo = np.clip(centre[:, None] - half[None, :], 0.0, total)
    hi = np.clip(centre[:, None] + half[None, :], 0.0, total)
    # cumulative integral of Cp along the contour, per row; linear inside each panel
    cum = np.concatenate([np.zeros((cp.shape[0], 1)), np.cumsum(cp * ds, axis=1)], axis=1)
    rows = np.arange(cp.shape[0])[:, None]

    def integral(s):
        j = np.clip(np.searchsorted(edges, s, side="right") - 1, 0, ds.size - 1)
        return cum[rows, j] + cp[rows, j] * (s - edges[j])

    mean = (integral(hi) - integral(lo)) / np.maximum(hi - lo, 1e-300)
    return np.abs(mean), np.abs(cp[np.arange(cp.shape[0]), peak_i])


@dataclass(frozen=True, slots=True, kw_only=True)
class SkinPatchSizing:
    """The paper's Figs. 11-12 and the pitch they give, for one spec.

    alpha_deg : (a,) root angles of attack; patch_mm : (p,) patch sizes [mm]
    dynamic_pressure_pa : the envelope's highest q [Pa]
    patch_pressure_pa : (a, p) average patch pressure (Fig. 11), the worst span station [Pa]
    peak_pressure_pa : (a,) the peak |Cp| q at that station [Pa]
    normalised_deflection_nm : (a, p) w D, deflection x flexural rigidity [m x N m] (Fig. 12)
    deflection_mm : (a, p) the skin film's centre deflection [mm]
    flexural_rigidity_nm : D of the film [N m]
    criterion_patch_mm : the largest patch whose normalised deflection is angle-independent
    spar_fit_pitch_mm : the largest pitch of a regular octahedron in the thickest section less
        the skin [mm]; recommended_pitch_mm : the spar fit (see the module docstring) [mm]
    panel_mm : the spec pitch's skin panel (pitch - strut width) [mm]
    panel_pressure_pa : its worst average pressure over the envelope [Pa], at panel_alpha_deg
    panel_navier_deflection_mm : its Navier (linear plate) deflection [mm], the paper's figure
    panel_deflection_mm : its plate + membrane (large-deflection) deflection [mm]
    reynolds_number : at the highest q and the chord
    """

    alpha_deg: np.ndarray
    patch_mm: np.ndarray
    dynamic_pressure_pa: float
    patch_pressure_pa: np.ndarray
    peak_pressure_pa: np.ndarray
    normalised_deflection_nm: np.ndarray
    deflection_mm: np.ndarray
    flexural_rigidity_nm: float
    criterion_patch_mm: float
    spar_fit_pitch_mm: float
    recommended_pitch_mm: float
    panel_mm: float
    panel_pressure_pa: float
    panel_navier_deflection_mm: float
    panel_deflection_mm: float
    panel_alpha_deg: float
    reynolds_number: float


def _station_patch_pressure(aero: WingAero, patch_chords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(a, p) worst-station |mean Cp| over patches and (a,) that station's peak |Cp|."""
    ae = aero.line.alpha_effective_rad  # (a, k)
    a, k = ae.shape
    cp = aero.panels.pressure_coefficients(ae.reshape(-1))
    mean, peak = patch_pressure_coefficients(aero.panels, cp, patch_chords)
    mean = mean.reshape(a, k, -1)
    peak = peak.reshape(a, k)
    worst = np.argmax(peak, axis=1)
    rows = np.arange(a)
    return mean[rows, worst], peak[rows, worst]


def skin_patch_sizing(wing, patch_mm: np.ndarray | None = None,
                      aero: WingAero | None = None) -> SkinPatchSizing:
    """Figs. 11-12 for ``wing`` (:class:`fabgen.wing.WingGeometry`) over the spec's envelope."""
    from fabgen.analysis.aero import reynolds_number

    spec = wing.spec
    aero = aero or wing_aero(wing)
    chord_mm = aero.chord_m * 1e3
    panel_mm = spec.lattice.pitch_mm - spec.structure.strut_width_mm
    if patch_mm is None:
        patch_mm = np.arange(2.0, 80.0 + 1e-9, 1.0)
    patch_mm = np.asarray(patch_mm, dtype=float)
    q = spec.aero.max_dynamic_pressure_pa
    sk = spec.skin
    d = flexural_rigidity_nm(sk.youngs_modulus_pa, sk.thickness_mm * 1e-3, sk.poisson_ratio)
    mean, peak = _station_patch_pressure(aero, np.r_[patch_mm, panel_mm] / chord_mm)
    pressure = mean * q
    s_m = np.r_[patch_mm, panel_mm] * 1e-3
    w = square_plate_coefficient() * pressure * s_m[None, :] ** 4 / d  # square: centre of Eq. 2
    ratio = mean[:, :-1] / peak[:, None]
    ok = np.all(ratio >= 1.0 - AOA_DEPENDENCE_TOLERANCE, axis=0)
    bad = np.flatnonzero(~ok)
    criterion = float(patch_mm[bad[0] - 1]) if bad.size and bad[0] > 0 else \
        float(patch_mm[0] if bad.size else patch_mm[-1])
    spar_fit = float(wing.airfoil.max_thickness()[1] - 2.0 * sk.thickness_mm)
    worst = int(np.argmax(pressure[:, -1]))
    w_large = large_deflection_m(pressure[worst, -1], panel_mm * 1e-3, sk.youngs_modulus_pa,
                                 sk.thickness_mm * 1e-3, sk.poisson_ratio)
    return SkinPatchSizing(
        alpha_deg=np.degrees(aero.alpha_rad), patch_mm=patch_mm, dynamic_pressure_pa=q,
        patch_pressure_pa=pressure[:, :-1], peak_pressure_pa=peak * q,
        normalised_deflection_nm=w[:, :-1] * d, deflection_mm=w[:, :-1] * 1e3,
        flexural_rigidity_nm=d, criterion_patch_mm=criterion, spar_fit_pitch_mm=spar_fit,
        recommended_pitch_mm=spar_fit,
        panel_mm=panel_mm, panel_pressure_pa=float(pressure[worst, -1]),
        panel_navier_deflection_mm=float(w[worst, -1] * 1e3),
        panel_deflection_mm=float(w_large * 1e3),
        panel_alpha_deg=float(np.degrees(aero.alpha_rad[worst])),
        reynolds_number=reynolds_number(q, aero.chord_m, spec.aero))


def square_plate_coefficient(terms: int = NAVIER_TERMS) -> float:
    """w_max D / (q a^4) of a simply supported square plate (Timoshenko: 0.00406)."""
    return float(navier_deflection_m(1.0, 1.0, 1.0, 1.0, terms=terms))


__all__ = ["AOA_DEPENDENCE_TOLERANCE", "SkinPatchSizing", "flexural_rigidity_nm",
           "large_deflection_m", "navier_deflection_m", "patch_pressure_coefficients", "skin_patch_sizing",
           "square_plate_coefficient"]
