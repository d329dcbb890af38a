"""Air loads: section pressures by a panel method, spanwise lift by Prandtl's lifting line.

The paper (Fig. 10) chained a vortex-lattice wing model to Xfoil: the wing's spanwise lift
coefficients, then Xfoil's pressure distribution for each section. fabgen does the same with two
small numpy models that need no dependency and run in milliseconds:

* **Section pressures**: a Hess-Smith panel method (constant-strength sources per panel and one
  vortex strength on every panel, Kutta condition of equal tangential velocity on the two
  trailing-edge panels; Moran, "An Introduction to Theoretical and Computational Aerodynamics",
  1984, ch. 4). It is the inviscid part of what Xfoil solves; like Xfoil in inviscid mode it has
  no stall, so near the top of the envelope (16 deg) it overstates the suction peak and the lift
  (NeuralFoil, the viscous surrogate, puts NACA 0012's CL_max near 1.16 at 15 deg, Re = 2.5e5;
  verify/README.md compares the two). The matrix does not depend on the angle of attack: one
  solve for the cos/sin parts serves every angle.
* **Spanwise lift**: Prandtl's lifting line by Glauert's sine series, over the whole wing (two half
  wings, the fuselage gap ignored), with each section's lift slope and zero-lift angle from the
  panel method. Its effective angle per station picks that station's pressure distribution.

Why not a library: NeuralFoil (pip, ships its weights) gives CL/CD/CM and boundary-layer data
(edge velocity at 32 stations per side, from which Cp = 1 - (u_e/V)^2) but pulls AeroSandbox,
CasADi and pandas (about 390 MB) and takes about 3 s to import, in every ``fabgen verify``; the
``xfoil`` package has no wheels for this Python. AeroSandbox's lifting line and VLM are not worth
that dependency for a straight constant-chord wing.

Units: SI at the interfaces (m, rad, Pa); section coordinates are in chord fractions where named.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fabgen.errors import GeometryError

#: 1 psf in Pa
PSF_PA = 47.880259


@dataclass(frozen=True, slots=True, kw_only=True)
class SectionPanels:
    """A section's panels and the panel method's solution, for any angle of attack.

    x, z : (k,) panel midpoints [chord fractions]; ds : (k,) panel lengths [chord fractions]
    normal : (k, 2) outward unit normals (x, z); upper : (k,) bool, the panel is on the upper surface
    s : (k,) arc length of the midpoint from the trailing edge along the lower surface, round the
        leading edge and back along the upper surface [chord fractions]
    vt_cos, vt_sin : (k,) tangential surface speed / V for the freestream's cos(alpha) and
        sin(alpha) parts (speed = vt_cos cos a + vt_sin sin a)
    lift_slope_per_rad, zero_lift_alpha_rad : the section's inviscid dCl/dalpha and alpha_L0
    """

    x: np.ndarray
    z: np.ndarray
    ds: np.ndarray
    normal: np.ndarray
    upper: np.ndarray
    s: np.ndarray
    vt_cos: np.ndarray
    vt_sin: np.ndarray
    lift_slope_per_rad: float
    zero_lift_alpha_rad: float

    def pressure_coefficients(self, alpha_rad: np.ndarray | float) -> np.ndarray:
        """(a, k) Cp = 1 - (v_t / V)^2 at the panel midpoints for angles of attack (a,) [rad]."""
        a = np.atleast_1d(np.asarray(alpha_rad, dtype=float))
        vt = np.cos(a)[:, None] * self.vt_cos + np.sin(a)[:, None] * self.vt_sin
        return 1.0 - vt**2

    def lift_coefficients(self, alpha_rad: np.ndarray | float) -> np.ndarray:
        """(a,) section Cl from the integrated pressures (normal to the freestream)."""
        a = np.atleast_1d(np.asarray(alpha_rad, dtype=float))
        cp = self.pressure_coefficients(a)
        fx = -(cp * self.normal[:, 0] * self.ds).sum(axis=1)
        fz = -(cp * self.normal[:, 1] * self.ds).sum(axis=1)
        return fz * np.cos(a) - fx * np.sin(a)


def section_panels(x: np.ndarray, z: np.ndarray) -> SectionPanels:
    """Solve the Hess-Smith panel method on a closed section.

    x, z : (k + 1,) panel end points [chord fractions], from the trailing edge along the lower
        surface to the leading edge and back along the upper surface to the trailing edge
        (clockwise); the first and last points are the trailing edge (equal for a closed one).
    """
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    if x.ndim != 1 or x.shape != z.shape or x.size < 9:
        raise GeometryError("panel method: need matching (k + 1,) x and z with k >= 8 panels")
    dx, dz = np.diff(x), np.diff(z)
    ds = np.hypot(dx, dz)
    if np.any(ds <= 0):
        raise GeometryError("panel method: the section has coincident points")
    theta = np.arctan2(dz, dx)
    xc, zc = 0.5 * (x[:-1] + x[1:]), 0.5 * (z[:-1] + z[1:])
    k = ds.size
    # control point i, panel j: distances to the panel's ends and the angle it subtends
    rx0, rz0 = x[None, :-1] - xc[:, None], z[None, :-1] - zc[:, None]
    rx1, rz1 = x[None, 1:] - xc[:, None], z[None, 1:] - zc[:, None]
    log_r = 0.5 * np.log((rx1**2 + rz1**2) / (rx0**2 + rz0**2))
    beta = np.arctan2(rx0 * rz1 - rz0 * rx1, rx0 * rx1 + rz0 * rz1)
    np.fill_diagonal(beta, np.pi)
    np.fill_diagonal(log_r, 0.0)
    d = theta[:, None] - theta[None, :]
    sin_d, cos_d = np.sin(d), np.cos(d)
    # normal and tangential speeds at i from unit source / unit vortex density on panel j (x 2 pi)
    src_n = sin_d * log_r + cos_d * beta
    src_t = sin_d * beta - cos_d * log_r
    vor_n = cos_d * log_r - sin_d * beta
    vor_t = cos_d * beta + sin_d * log_r
    a = np.zeros((k + 1, k + 1))
    a[:k, :k] = src_n
    a[:k, k] = vor_n.sum(axis=1)
    a[k, :k] = src_t[0] + src_t[-1]  # Kutta: v_t(first) + v_t(last) = 0
    a[k, k] = vor_t[0].sum() + vor_t[-1].sum()
    two_pi = 2.0 * np.pi
    # right-hand sides for the freestream's cos(alpha) and sin(alpha) parts
    rhs = np.zeros((k + 1, 2))
    rhs[:k, 0] = two_pi * np.sin(theta)
    rhs[:k, 1] = -two_pi * np.cos(theta)
    rhs[k, 0] = -two_pi * (np.cos(theta[0]) + np.cos(theta[-1]))
    rhs[k, 1] = -two_pi * (np.sin(theta[0]) + np.sin(theta[-1]))
    sol = np.linalg.solve(a, rhs)
    q, gam = sol[:k], sol[k]
    vt = np.stack([np.cos(theta), np.sin(theta)], axis=1) + (src_t @ q + vor_t.sum(axis=1)[:, None]
                                                             * gam[None, :]) / two_pi
    normal = np.stack([-np.sin(theta), np.cos(theta)], axis=1)
    s = np.cumsum(ds) - 0.5 * ds
    upper = np.arange(k) >= int(np.argmin(x))  # panel j runs from point j to point j + 1
    panels = SectionPanels(x=xc, z=zc, ds=ds, normal=normal, upper=upper, s=s,
                           vt_cos=vt[:, 0], vt_sin=vt[:, 1], lift_slope_per_rad=0.0,
                           zero_lift_alpha_rad=0.0)
    cl0, cl1 = panels.lift_coefficients(np.array([0.0, math.radians(2.0)]))
    slope = (cl1 - cl0) / math.radians(2.0)
    return SectionPanels(x=xc, z=zc, ds=ds, normal=normal, upper=upper, s=s, vt_cos=vt[:, 0],
                         vt_sin=vt[:, 1], lift_slope_per_rad=float(slope),
                         zero_lift_alpha_rad=float(-cl0 / slope))


def airfoil_panels(airfoil, n_per_side: int = 100) -> SectionPanels:
    """Panel a :class:`fabgen.airfoil.Airfoil` [mm] with cosine spacing (``n_per_side`` panels on
    each surface) in chord fractions; an open trailing edge is closed at its mid-point."""
    x0, c = airfoil.x_min, airfoil.chord
    xs = x0 + c * 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, n_per_side + 1)))
    zu, zl = airfoil.z_upper(xs), airfoil.z_lower(xs)
    te = 0.5 * (zu[-1] + zl[-1])
    zu, zl = zu.copy(), zl.copy()
    zu[-1] = zl[-1] = te
    zl[0] = zu[0] = 0.5 * (zu[0] + zl[0])
    px = np.concatenate([xs[::-1], xs[1:]])
    pz = np.concatenate([zl[::-1], zu[1:]])
    return section_panels((px - x0) / c, pz / c)


@dataclass(frozen=True, slots=True, kw_only=True)
class LiftingLine:
    """Prandtl's lifting line for one or more root angles of attack.

    y_m : (k,) collocation stations on the half span [m], root (y = 0) excluded, tip excluded
    cl : (a, k) section lift coefficient; alpha_effective_rad : (a, k) geometric - induced angle
    lift_coefficient : (a,) wing CL; induced_drag_coefficient : (a,) CDi; span_efficiency : (a,)
    aspect_ratio : b^2 / S of the whole wing
    """

    y_m: np.ndarray
    cl: np.ndarray
    alpha_effective_rad: np.ndarray
    lift_coefficient: np.ndarray
    induced_drag_coefficient: np.ndarray
    span_efficiency: np.ndarray
    aspect_ratio: float


def lifting_line(half_span_m: float, chord_m, alpha_rad, *, twist_rad=None,
                 lift_slope_per_rad: float = 2.0 * np.pi, zero_lift_alpha_rad: float = 0.0,
                 n_stations: int = 24) -> LiftingLine:
    """Glauert's solution of Prandtl's lifting-line equation for a symmetric wing.

    half_span_m : b/2 [m]; chord_m : callable chord(y) [m] of |y| in [0, b/2] (vectorised);
    alpha_rad : (a,) or scalar root angles of attack [rad]; twist_rad : callable twist(y) [rad]
    added to the geometric angle (positive nose up), or None; the lift slope [1/rad] and
    zero-lift angle [rad] of the sections. ``n_stations`` odd sine terms
    A_1, A_3, ... are fitted at as many stations on a half span (theta in (0, pi/2]).
    """
    alpha = np.atleast_1d(np.asarray(alpha_rad, dtype=float))
    n = int(n_stations)
    b = 2.0 * half_span_m
    theta = (np.arange(n) + 1.0) * (0.5 * np.pi / n)  # (0, pi/2], the tip excluded
    y = 0.5 * b * np.cos(theta)  # half span, tip to root
    c = np.asarray(chord_m(y), dtype=float) * np.ones(n)
    if np.any(c <= 0):
        raise GeometryError("lifting line: the chord must be positive on the span")
    odd = 2 * np.arange(n) + 1
    sin_nt = np.sin(np.outer(theta, odd))  # (k, n)
    mat = sin_nt * (4.0 * b / (lift_slope_per_rad * c))[:, None] + sin_nt * odd / np.sin(theta)[:, None]
    twist = np.zeros(n) if twist_rad is None else np.asarray(twist_rad(y), dtype=float) * np.ones(n)
    rhs = (alpha[None, :] + twist[:, None]) - zero_lift_alpha_rad  # (k, a)
    coef = np.linalg.solve(mat, rhs)  # (n, a)
    yy = np.linspace(0.0, half_span_m, 401)
    cc = np.asarray(chord_m(yy), dtype=float) * np.ones(yy.size)
    area = float(np.sum((cc[1:] + cc[:-1]) * np.diff(yy)))  # both halves, trapezoid rule
    ar = b * b / area
    cl_sec = (4.0 * b / c)[:, None] * (sin_nt @ coef)
    induced = (sin_nt * odd) @ coef / np.sin(theta)[:, None]
    geo = alpha[None, :] + twist[:, None]
    cl_w = np.pi * ar * coef[0]
    cdi = np.pi * ar * (odd[:, None] * coef**2).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        e = np.where(cdi > 0, cl_w**2 / (np.pi * ar * cdi), 1.0)
    order = np.argsort(y)
    return LiftingLine(y_m=y[order], cl=cl_sec[order].T, alpha_effective_rad=(geo - induced)[order].T,
                       lift_coefficient=cl_w, induced_drag_coefficient=cdi, span_efficiency=e,
                       aspect_ratio=float(ar))


def airspeed_m_s(dynamic_pressure_pa: float, air_density_kg_m3: float) -> float:
    """V = sqrt(2 q / rho) [m/s]."""
    return math.sqrt(2.0 * dynamic_pressure_pa / air_density_kg_m3)


def reynolds_number(dynamic_pressure_pa: float, chord_m: float, aero) -> float:
    """Re = V c / nu for the spec's ``[aero]`` air (``aero``: :class:`fabgen.spec.AeroSpec`)."""
    return airspeed_m_s(dynamic_pressure_pa, aero.air_density_kg_m3) * chord_m / \
        aero.kinematic_viscosity_m2_s


@dataclass(frozen=True, slots=True, kw_only=True)
class WingAero:
    """The wing's sections and lifting line at the spec's angles of attack.

    panels : the section's :class:`SectionPanels`; chord_m, half_span_m [m]
    alpha_rad : (a,) the envelope's angles [rad]; line : the untwisted lifting line at them
    """

    panels: SectionPanels
    chord_m: float
    half_span_m: float
    alpha_rad: np.ndarray
    line: LiftingLine

    def station_alpha(self, y_m: np.ndarray, alpha_index: int | None = None,
                      line: LiftingLine | None = None) -> np.ndarray:
        """Effective section angle [rad] at spanwise positions (k,) [m] (linear in y between the
        lifting line's stations, held at the outermost one to the tip): (a, k), or (k,) for one
        ``alpha_index``."""
        line = line or self.line
        ae = line.alpha_effective_rad
        out = np.stack([np.interp(y_m, line.y_m, row) for row in ae])
        return out if alpha_index is None else out[alpha_index]


def wing_aero(wing, alpha_deg: np.ndarray | None = None) -> WingAero:
    """Panels of the wing's section and its lifting line over the spec's ``[aero]`` angles."""
    spec = wing.spec
    ae = spec.aero
    if alpha_deg is None:
        n = int(math.floor((ae.max_alpha_deg - ae.min_alpha_deg) / ae.alpha_step_deg + 1e-9)) + 1
        alpha_deg = ae.min_alpha_deg + ae.alpha_step_deg * np.arange(n)
        if alpha_deg[-1] < ae.max_alpha_deg - 1e-9:
            alpha_deg = np.r_[alpha_deg, ae.max_alpha_deg]
    alpha = np.radians(np.asarray(alpha_deg, dtype=float))
    panels = airfoil_panels(wing.airfoil)
    chord = wing.airfoil.chord * 1e-3
    half = wing.grid.span_mm * 1e-3
    line = lifting_line(half, lambda y: np.full_like(y, chord), alpha,
                        lift_slope_per_rad=panels.lift_slope_per_rad,
                        zero_lift_alpha_rad=panels.zero_lift_alpha_rad, n_stations=ae.span_stations)
    return WingAero(panels=panels, chord_m=chord, half_span_m=half, alpha_rad=alpha, line=line)
