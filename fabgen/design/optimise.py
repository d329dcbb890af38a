"""The search of ``fabgen design``: the widths by SLSQP on exact gradients, inside an outer loop
that checks every iterate as the parts make it; the discrete choices around it.

For one discrete choice (pitch, torque tube, stringer form), :func:`optimise_widths`:

1. builds and checks the wing at the current widths as ``fabgen verify`` does
   (:func:`fabgen.pipeline.check_wing`: the parts, their fit, the as-built frame with its
   one-sided contacts solved, the flight cases, buckling). That check decides: an iterate is
   feasible when every requirement and physics check passes and its parts fit (no clash, one
   piece); one whose parts cannot be made is infeasible, never penalised into a pass;
2. linearises it (:mod:`fabgen.design.responses`: the contact states and the actuator's
   torque held, every response with its adjoint gradient) and takes an SLSQP step within a
   trust region of ``design.step_mm`` about it (scipy's SLSQP, a well-kept SQP);
3. repeats from the step, halving the trust region and stepping back towards the best
   iterate when one is worse or cannot be built (while nothing is feasible, towards the one
   that misses the requirements by least, :func:`violation`), until the step is below a
   width step, the miss has stalled, or ``design.outer_iterations`` run out.

The best feasible iterate is the choice's design. :func:`run_design` runs the choices in local
processes (or on a Dask cluster), in the order of the spec, and keeps every iterate's figures
for the report: what ran, not a fit of it.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

#: the relative constraint slack SLSQP aims for inside the trust region, so that the check
#: as built (with contact states and the torque as they fall there) still passes
INNER_MARGIN = 0.01
#: a choice with nothing feasible yet stops when its last STALLED_STEPS iterates cut the least
#: summed miss of the requirements (:func:`violation`) by less than this fraction: it is
#: stalled, not converging
STALLED_FRACTION = 0.05
STALLED_STEPS = 2


@dataclass(frozen=True, slots=True, kw_only=True)
class Iterate:
    """One checked design (figures SI; masses g; ``feasible``: every check passed)."""

    choice: str
    outer: int
    widths_mm: tuple[float, ...]
    objective: float | None
    lattice_g: float | None
    flexural_modulus_pa: float | None
    spring_constant_nm_per_rad: float | None
    drive_stiffness_nm_per_rad: float | None
    actuator_torque_nm: float | None
    first_frequency_hz: float | None
    buckling_factor: float | None
    max_stress_ratio: float | None
    feasible: bool
    failed: tuple[str, ...] = ()
    error: str = ""
    spec_data: dict = field(default_factory=dict, repr=False)  # the spec (TOML data) checked
    predicted: dict = field(default_factory=dict)  # the linearised prediction for this iterate
    constraints: dict = field(default_factory=dict)  # name -> (value, limit, kind)


def violation(it: "Iterate") -> float:
    """The summed relative miss of an iterate's failed requirements [-] (1 for a requirement
    without figures, e.g. the fit check)."""
    total = 0.0
    for name in it.failed:
        value, limit, kind = it.constraints.get(name, (None, None, None))
        if value is None or not limit:
            total += 1.0
            continue
        miss = (limit - value) if kind == "min" else (value - limit)
        total += max(0.0, miss / abs(limit))
    return total


def _stalled(iterates: list["Iterate"]) -> bool:
    """Nothing feasible, and the least miss so far (:func:`violation`) is not
    :data:`STALLED_FRACTION` less than it was :data:`STALLED_STEPS` iterates ago."""
    if any(it.feasible for it in iterates) or len(iterates) <= STALLED_STEPS:
        return False
    least = np.minimum.accumulate([violation(it) if not it.error else np.inf for it in iterates])
    return bool(least[-1] > (1.0 - STALLED_FRACTION) * least[-1 - STALLED_STEPS])


def objective_of(objective: str, figures: dict) -> float:
    """The objective's value (lower is better): the lattice's mass [g], or the actuator's torque
    at the target twist [N m] (least torque and most twist per N m are the same design)."""
    if objective == "mass":
        return figures["lattice_g"]
    return figures["actuator_torque_nm"]


def _figures(checked) -> dict:
    r = checked.verify
    fl = r.flight
    return {"lattice_g": float(r.lattice_g), "flexural_modulus_pa": r.bench.flexural_modulus_pa,
            "spring_constant_nm_per_rad": r.bench.spring_constant_nm_per_rad,
            "drive_stiffness_nm_per_rad": r.bench.drive_stiffness_nm_per_rad,
            "actuator_torque_nm": r.required_torque_nm,
            "first_frequency_hz": float(r.modes[0].frequency_hz) if r.modes else None,
            "buckling_factor": None if fl is None else float(fl.min_buckling_factor),
            "max_stress_ratio": None if fl is None else float(fl.max_stress_ratio)}


def check_iterate(data: dict, base_dir: str, variables, x_mm: np.ndarray, *, choice: str,
                  outer: int, objective: str, allow_large: bool = False):
    """Build and check the design at ``x_mm``; returns (Iterate, the CheckedWing or None)."""
    from fabgen.design.variables import rounded, spec_data_with
    from fabgen.errors import FabgenError
    from fabgen.pipeline import check_wing
    from fabgen.spec import parse_spec

    x_mm = rounded(x_mm)
    widths = tuple(float(f"{w:.4g}") for w in x_mm)
    empty = dict.fromkeys(("objective", "lattice_g", "flexural_modulus_pa",
                           "spring_constant_nm_per_rad", "drive_stiffness_nm_per_rad",
                           "actuator_torque_nm", "first_frequency_hz", "buckling_factor",
                           "max_stress_ratio"))
    spec_data = spec_data_with(data, variables, x_mm)
    try:
        spec = parse_spec(spec_data, base_dir=base_dir)
        checked = check_wing(spec, modes=1, allow_large=allow_large)
    except FabgenError as exc:
        return Iterate(choice=choice, outer=outer, widths_mm=widths, feasible=False,
                       spec_data=spec_data, error=f"{getattr(exc, 'label', type(exc).__name__)}: {exc}".splitlines()[0],
                       **empty), None
    r = checked.verify
    figures = _figures(checked)
    failed = [q.name for q in r.requirements if q.passed is False]
    if checked.fit is not None and not checked.fit.ok:
        failed.append(f"fit check: {checked.fit.summary()}")
    if checked.catalog is None:
        failed.append(f"parts: {checked.parts_note}")
    constraints = {q.name: (q.value, q.limit, q.kind) for q in r.requirements
                   if q.limit is not None}
    return Iterate(choice=choice, outer=outer, widths_mm=widths,
                   objective=objective_of(objective, figures), feasible=not failed,
                   failed=tuple(failed), constraints=constraints, spec_data=spec_data,
                   **figures), checked


@dataclass(frozen=True, slots=True, kw_only=True)
class Limits:
    """The requirements as the inner problem's constraints (SI; None: not constrained)."""

    max_mass_g: float | None
    min_flexural_modulus_pa: float | None
    max_spring_constant: float | None
    min_first_frequency_hz: float | None
    max_drive_stiffness: float  # from the actuator margin at the target twist
    max_stress_ratio: float
    min_buckling_factor: float

    @classmethod
    def of(cls, spec) -> "Limits":
        req = spec.requirements
        available = req.servo_torque_nm * req.mechanical_advantage
        margin = max(1.0, req.min_actuator_margin or 1.0)
        return cls(max_mass_g=req.max_mass_g,
                   min_flexural_modulus_pa=req.min_flexural_modulus_pa,
                   max_spring_constant=req.max_torsional_stiffness_nm_per_rad,
                   min_first_frequency_hz=req.min_first_frequency_hz,
                   max_drive_stiffness=available / (margin * math.radians(req.target_twist_deg)),
                   max_stress_ratio=min(1.0, req.max_stress_ratio or 1.0),
                   min_buckling_factor=max(req.factor_of_safety, req.min_buckling_factor or 0.0))


def constraint_vector(res, limits: Limits, margin: float = 0.0) -> tuple[np.ndarray, np.ndarray,
                                                                             list[str]]:
    """(values g >= 0 when met, their gradients (c, p) per mm, names) of the responses ``res``
    (:class:`fabgen.design.responses.Responses`), each relative to its limit, less ``margin``."""
    vals, grads, names = [], [], []

    def add(name, value, grad, limit, kind):
        value, grad = np.atleast_1d(value), np.atleast_2d(grad)
        if kind == "min":
            vals.append(value / limit - 1.0 - margin)
            grads.append(grad / limit)
        else:
            vals.append(1.0 - value / limit - margin)
            grads.append(-grad / limit)
        names.extend([name] * value.size)

    if limits.max_mass_g is not None:
        add("lattice mass", res.lattice_g.value, res.lattice_g.gradient, limits.max_mass_g, "max")
    if limits.min_flexural_modulus_pa is not None:
        add("flexural modulus", res.flexural_modulus_pa.value, res.flexural_modulus_pa.gradient,
            limits.min_flexural_modulus_pa, "min")
    if limits.max_spring_constant is not None:
        add("torsional spring constant", res.spring_constant_nm_per_rad.value,
            res.spring_constant_nm_per_rad.gradient, limits.max_spring_constant, "max")
    if limits.min_first_frequency_hz is not None and res.first_frequency_hz is not None:
        add("first natural frequency", res.first_frequency_hz.value,
            res.first_frequency_hz.gradient, limits.min_first_frequency_hz, "min")
    add("actuator margin", res.drive_stiffness_nm_per_rad.value,
        res.drive_stiffness_nm_per_rad.gradient, limits.max_drive_stiffness, "max")
    if res.strut_ratio.value.size:
        add("strut stress / allowable", res.strut_ratio.value, res.strut_ratio.gradient,
            limits.max_stress_ratio, "max")
    if res.tie_ratio.value.size:
        add("tie load / rating", res.tie_ratio.value, res.tie_ratio.gradient,
            limits.max_stress_ratio, "max")
    if res.buckling_factor is not None and res.buckling_factor.value.size:
        finite = np.isfinite(res.buckling_factor.value)
        add("buckling factor", res.buckling_factor.value[finite],
            res.buckling_factor.gradient[finite], limits.min_buckling_factor, "min")
    return np.concatenate(vals), np.concatenate(grads), names


def inner_step(lin, limits: Limits, objective: str, x0: np.ndarray, lower: np.ndarray,
               upper: np.ndarray, *, max_iterations: int = 30):
    """SLSQP on the linearised wing from ``x0`` within [lower, upper] [mm]; returns (x,
    predicted responses at x)."""
    from scipy.optimize import minimize

    from fabgen.design.responses import evaluate

    cache: dict = {}

    def at(x):
        key = np.asarray(x, float).tobytes()
        if key not in cache:
            res = evaluate(lin, np.asarray(x, float))
            g, dg, _ = constraint_vector(res, limits, INNER_MARGIN)
            obj = res.lattice_g if objective == "mass" else res.drive_stiffness_nm_per_rad
            cache.clear()
            cache[key] = (res, float(obj.value), obj.gradient[0], g, dg)
        return cache[key]

    f0 = at(x0)[1]
    out = minimize(lambda x: at(x)[1] / f0, x0, jac=lambda x: at(x)[2] / f0, method="SLSQP",
                   bounds=list(zip(lower, upper)),
                   constraints=[{"type": "ineq", "fun": lambda x: at(x)[3],
                                 "jac": lambda x: at(x)[4]}],
                   options={"maxiter": max_iterations, "ftol": 1e-6})
    x = np.clip(out.x, lower, upper)
    return x, at(x)[0]


def optimise_widths(data: dict, base_dir: str, variables, *, choice: str, objective: str,
                    step_mm: float, outer_iterations: int, inner_iterations: int,
                    progress=None, allow_large: bool = False,
                    sink: list | None = None) -> list[Iterate]:
    """The outer loop of one discrete choice (module docstring); returns every iterate, each
    also appended to ``sink`` as it is checked (what an interrupted caller keeps)."""
    from fabgen.design.responses import linearise
    from fabgen.design.variables import WIDTH_STEP_MM, rounded
    from fabgen.errors import FabgenError

    lower = np.array([v.lower_mm for v in variables])
    upper = np.array([v.upper_mm for v in variables])
    x = rounded(np.array([v.start_mm for v in variables]))
    iterates: list[Iterate] = [] if sink is None else sink
    best: tuple[Iterate, np.ndarray] | None = None
    closest: tuple[Iterate, np.ndarray] | None = None
    radius = step_mm
    prediction: dict = {}
    for outer in range(outer_iterations):
        it, checked = check_iterate(data, base_dir, variables, x, choice=choice, outer=outer,
                                    objective=objective, allow_large=allow_large)
        if prediction:
            it = _with_prediction(it, prediction)
        iterates.append(it)
        improved = it.feasible and (best is None or it.objective < best[0].objective)
        if improved:
            best = (it, x)
        if progress is not None:
            progress(_progress_line(it, best[0] if best else None))
        closer = (best is None and checked is not None
                  and (closest is None or violation(it) < violation(closest[0])))
        if closer:  # nothing feasible yet: the least miss is where to step from
            closest = (it, x)
        if best is None and _stalled(iterates):
            if progress is not None:
                progress(f"design {choice} #{outer}: stalled, infeasible (the requirements'"
                         f" least miss {violation(closest[0]):.3g})")
            break
        if checked is None or (outer > 0 and not (improved if best is not None else closer)):
            # it cannot be built, or it is no better (or misses by more): back towards the
            # best (or the closest), a smaller region
            anchor = best or closest
            radius /= 2.0
            if radius < WIDTH_STEP_MM or anchor is None:
                break
            x = rounded((x + anchor[1]) / 2.0)
            continue
        if outer == outer_iterations - 1:
            break  # no iterate left to check a step
        limits = Limits.of(checked.wing.spec)
        lo, hi = np.maximum(lower, x - radius), np.minimum(upper, x + radius)
        try:
            lin = linearise(checked, x, variables)
            x_new, predicted = inner_step(lin, limits, objective, x, lo, hi,
                                          max_iterations=inner_iterations)
        except FabgenError as exc:  # e.g. a width that leaves a case with nothing compressed
            if progress is not None:
                progress(f"design {choice} #{outer}: no step from here ({exc})"[:200])
            break
        x_new = rounded(x_new)
        prediction = {"lattice_g": float(predicted.lattice_g.value),
                      "flexural_modulus_pa": float(predicted.flexural_modulus_pa.value),
                      "drive_stiffness_nm_per_rad": float(predicted.drive_stiffness_nm_per_rad.value)}
        if np.max(np.abs(x_new - x)) < WIDTH_STEP_MM / 2:
            break
        x = x_new
    return iterates


def _with_prediction(it: Iterate, prediction: dict) -> Iterate:
    from dataclasses import replace

    return replace(it, predicted=prediction)


def _progress_line(it: Iterate, best: Iterate | None) -> str:
    if it.error:
        state = f"cannot be built ({it.error[:80]})"
    elif it.feasible:
        state = f"feasible, objective {it.objective:.4g}"
    else:
        state = f"fails {', '.join(it.failed)[:80]}"
    if best is not None:
        state += f"; best feasible {best.objective:.4g}"
    return f"design {it.choice} #{it.outer}: {state}"


def span_pitch(half_span_mm: float, pitch_mm: float) -> tuple[float, int]:
    """(pitch [mm], cells) nearest ``pitch_mm`` that divides the half span into whole cells:
    a pitch alternative keeps the wing's span."""
    cells = max(1, round(half_span_mm / pitch_mm))
    return round(half_span_mm / cells, 4), cells


def discrete_choices(data: dict, design, half_span_mm: float) -> list[tuple[str, dict]]:
    """(label, spec data) of every discrete choice: the spec's pitch, tube and stringer form,
    or each of the ``[design]`` table's alternatives (a pitch made the nearest that divides
    the half span, :func:`span_pitch`)."""
    import copy

    pitches = design.pitch_mm or (None,)
    widths = design.strut_width_mm or (None,)
    tubes = design.torque_tubes or (None,)
    forms = design.stringer_cells or (None,)
    out = []
    for p, w, t, s in itertools.product(pitches, widths, tubes, forms):
        d = copy.deepcopy(data)
        parts = []
        if w is not None:
            d.setdefault("structure", {})["strut_width_mm"] = w
        if p is not None:
            pitch, cells = span_pitch(half_span_mm, p)
            d.setdefault("lattice", {})["pitch_mm"] = pitch
            wing = d.setdefault("wing", {})
            wing.pop("half_span_mm", None)
            wing["half_span_cells"] = cells
            parts.append(f"P {pitch:g} mm x {cells}")
        if w is not None:
            parts.append(f"struts {w:g} mm")
        if t is not None:
            od, wall = tube_size(t)
            tt = d.setdefault("torque_tube", {})
            tt["outer_diameter_mm"], tt["wall_thickness_mm"] = od, wall
            parts.append(f"tube {t}")
        if s is not None:
            d.setdefault("joints", {})["stringer_cells"] = bool(s)
            parts.append("stringer cells" if s else "continuous stringers")
        out.append((", ".join(parts) or "as specified", d))
    return out


def tube_size(name: str) -> tuple[float, float]:
    """(outer diameter, wall) [mm] of a catalogue tube named ``"OD x wall"`` in mm
    (e.g. ``"12.7x2"``)."""
    od, wall = (float(v) for v in name.lower().split("x"))
    return od, wall
