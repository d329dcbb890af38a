"""The skin as the strips are held: sag between their supports, the pull on the pins, the strain.

A strip (:mod:`fabgen.skin`) wraps the section chordwise, centred on its rib, pinned to the
rib's cap every pitch along the chord, tensioned round the section by ``skin.pretension_n_per_m``
(T, N per metre of strip width) and resting on the stringer caps, which cross under it every
pitch. The two sides of the section load it differently:

* **pressure** (Cp > 0, the air pushes the film onto the lattice): the film spans between two
  stringer caps, the clear span ``P - w``; it sags in as a membrane of tension T that stiffens
  as it stretches (q = 8 w / s^2 (T + E t 8 w^2 / (3 s^2)), the parabolic membrane);
* **suction** (Cp < 0, the air pulls the film off): the caps cannot hold it; the film is held
  down by its own tension where the surface curves (T kappa, the wrap round the nose) and
  between the pins by its span ``P`` along the chord: it lifts where q (-Cp) > T kappa, by the
  same membrane law under the net pull;
* **pins**: each pin holds the suction on its share of the strip, (pitch along the chord) x
  (strip width), at the worst net suction;
* **film strain**: the pretension's T / (E t), the sag's 8 w^2 / (3 s^2), and what the twist
  asks of a film that slides on the frame (it is pinned on its rib line only): the spanwise
  lines across it lengthen by sqrt(1 + (theta' r)^2) - 1 where the surface is r from the twist
  axis (:mod:`fabgen.skin`'s twist allowance widens the strip by this, the film itself must
  still stretch between its centre and its edges). The strain a film bonded to the surface
  would need (``fabgen.skin``'s ``film_strain_max``) is reported beside it.

The pressures are the panel method's at the envelope's highest dynamic pressure and every
angle of the envelope at the root station's effective angle (the largest), peak values (not
averaged over the span): an upper bound. Verify checks the sag against
``requirements.max_skin_deflection_mm`` and, always, the film strain against
``skin.yield_strain``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True, kw_only=True)
class StripHold:
    """The skin strips as held (SI unless named in mm).

    pretension_n_per_m : T; pressure_pa, suction_pa : the worst push on and net pull off the
    film (suction less T kappa where it lifts; 0 where the wrap holds it everywhere);
    pressure_span_mm, suction_span_mm : the membrane spans (between stringer caps, between pins)
    pressure_sag_mm, suction_lift_mm : the membrane's deflection under them; sag_mm : the larger
    pin_pull_n : the worst pull on one pin; pretension_strain, sag_strain, twist_strain,
    film_strain : the film's strains [-] (film_strain their sum); yield_strain : the film's
    bonded_strain : what a film bonded to the twisting surface would need (reference)
    lift_alpha_deg : the angle the worst suction is at
    """

    pretension_n_per_m: float
    pressure_pa: float
    suction_pa: float
    pressure_span_mm: float
    suction_span_mm: float
    pressure_sag_mm: float
    suction_lift_mm: float
    pin_pull_n: float
    pretension_strain: float
    sag_strain: float
    twist_strain: float
    yield_strain: float
    bonded_strain: float | None
    lift_alpha_deg: float

    @property
    def sag_mm(self) -> float:
        return max(self.pressure_sag_mm, self.suction_lift_mm)

    @property
    def film_strain(self) -> float:
        return self.pretension_strain + self.sag_strain + self.twist_strain

    def to_json(self) -> dict:
        r = lambda x: None if x is None else float(f"{x:.6g}")  # noqa: E731
        return {"pretension_n_per_m": r(self.pretension_n_per_m),
                "pressure_pa": r(self.pressure_pa), "suction_net_pa": r(self.suction_pa),
                "pressure_span_mm": r(self.pressure_span_mm),
                "suction_span_mm": r(self.suction_span_mm),
                "pressure_sag_mm": r(self.pressure_sag_mm),
                "suction_lift_mm": r(self.suction_lift_mm), "pin_pull_n": r(self.pin_pull_n),
                "strain": {"pretension": r(self.pretension_strain), "sag": r(self.sag_strain),
                           "twist": r(self.twist_strain), "total": r(self.film_strain),
                           "yield": r(self.yield_strain),
                           "if_bonded_to_the_surface": r(self.bonded_strain)},
                "lift_alpha_deg": r(self.lift_alpha_deg)}


def membrane_deflection_m(pressure_pa: float, span_m: float, tension_n_per_m: float,
                          stretch_stiffness_n_per_m: float) -> float:
    """Mid-span deflection w [m] of a membrane strip of span s under a uniform pressure q with
    pretension T and in-plane stiffness E t: the positive root of
    q = 8 w / s^2 (T + E t 8 w^2 / (3 s^2)) (parabolic profile; 0 for q <= 0)."""
    if pressure_pa <= 0:
        return 0.0
    s2 = span_m * span_m
    a = 64.0 * stretch_stiffness_n_per_m / (3.0 * s2 * s2)
    b = 8.0 * tension_n_per_m / s2
    # Cardano for a w^3 + b w - q = 0 (one real root, a, b > 0)
    p, q = b / a, -pressure_pa / a
    d = math.sqrt(q * q / 4.0 + p**3 / 27.0)
    return float(np.cbrt(-q / 2.0 + d) + np.cbrt(-q / 2.0 - d))


def _curvature_per_m(panels, chord_m: float) -> np.ndarray:
    """(k,) the section's curvature at each panel [1/m], > 0 where convex."""
    ang = np.unwrap(np.arctan2(panels.normal[:, 1], panels.normal[:, 0]))
    s = panels.s * chord_m
    return np.abs(np.gradient(ang, s))


def strip_hold(wing, aero, skin_width_mm: float | None = None,
               bonded_strain: float | None = None) -> StripHold:
    """:class:`StripHold` of ``wing``'s strips in the air of ``aero``
    (:class:`fabgen.analysis.aero.WingAero`); skin_width_mm : the strip width (default pitch +
    overlap); bonded_strain : :attr:`fabgen.skin.Skin.film_strain_max`, reported beside."""
    spec = wing.spec
    sk, ae = spec.skin, spec.aero
    P = spec.lattice.pitch_mm
    w = spec.structure.strut_width_mm
    width_mm = skin_width_mm if skin_width_mm is not None else P + sk.overlap_mm
    T = sk.pretension_n_per_m
    et = sk.youngs_modulus_pa * sk.thickness_mm * 1e-3
    q = ae.max_dynamic_pressure_pa
    panels = aero.panels
    alpha = aero.station_alpha(np.zeros(1))[:, 0]  # the root station, every envelope angle
    cp = panels.pressure_coefficients(alpha)  # (a, k)
    kappa = _curvature_per_m(panels, aero.chord_m)
    push = float(max(q * cp.max(), 0.0))
    net = q * (-cp) - T * kappa[None, :]
    worst = np.unravel_index(int(np.argmax(net)), net.shape)
    pull = float(max(net[worst], 0.0))
    s_in, s_out = (P - w) * 1e-3, P * 1e-3
    w_in = membrane_deflection_m(push, s_in, T, et)
    w_out = membrane_deflection_m(pull, s_out, T, et)
    sag_strain = max(8 * w_in**2 / (3 * s_in**2), 8 * w_out**2 / (3 * s_out**2))
    # the twist: spanwise lines across the strip lengthen by sqrt(1 + (theta' r)^2) - 1
    rate = math.radians(spec.requirements.target_twist_deg) / (wing.grid.span_mm * 1e-3)
    axis = np.array([wing.grid.tube_axis_x_mm, wing.grid.tube_axis_z_mm])
    xz = np.concatenate([wing.airfoil.upper, wing.airfoil.lower])  # [mm]
    r_max = float(np.hypot(*(xz - axis).T).max()) * 1e-3
    twist_strain = math.sqrt(1.0 + (rate * r_max) ** 2) - 1.0
    return StripHold(pretension_n_per_m=T, pressure_pa=push, suction_pa=pull,
                     pressure_span_mm=s_in * 1e3, suction_span_mm=s_out * 1e3,
                     pressure_sag_mm=w_in * 1e3, suction_lift_mm=w_out * 1e3,
                     pin_pull_n=pull * s_out * width_mm * 1e-3,
                     pretension_strain=T / et, sag_strain=float(sag_strain),
                     twist_strain=twist_strain, yield_strain=sk.yield_strain,
                     bonded_strain=bonded_strain,
                     lift_alpha_deg=float(np.degrees(alpha[worst[0]])))
