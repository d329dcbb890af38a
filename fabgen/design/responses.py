"""The wing's checked responses as functions of the design widths, with exact gradients.

One :class:`Linearised` holds an outer iterate's as-built check (:func:`fabgen.pipeline.check_wing`):
every load case's frame with its one-sided contacts as they converged there, and the flight
cases' loads (the actuator's torque at that iterate's drive stiffness). Within it each response
is a smooth function of the widths, and its gradient comes from the adjoint of the sparse solve
(:mod:`fabgen.solver.sensitivity`). A contact state is constant between the widths where a
contact opens or closes, so where the state holds these are the as-built responses and their
gradients exactly; the outer loop (:mod:`fabgen.design.optimise`) checks every iterate as built
again and linearises anew.

Widths are in mm, responses in SI, gradients per mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fabgen.solver.loads import LoadCase

MM = 1e-3

#: a strut's stress ratio (or a tie's) is a constraint of its own when it is at least this
#: fraction of the case's largest; the rest cannot become the largest within one outer step
ACTIVE_FRACTION = 0.6
#: at most this many elements (and ties) per flight case are constraints
MAX_ACTIVE = 24
#: ARPACK's relative accuracy of the buckling eigenpairs in the design loop (verify's own
#: factor is solved to 1e-3; this keeps the gradient exact to well below the FD test's 1e-4)
BUCKLING_TOL = 1e-10


@dataclass(frozen=True, slots=True, kw_only=True)
class Response:
    """A value [SI] and its gradient [SI per mm of each width]; ``values`` may be a vector."""

    value: np.ndarray
    gradient: np.ndarray


@dataclass(frozen=True, slots=True, kw_only=True)
class Linearised:
    """An outer iterate's as-built wing as the inner optimiser sees it (module docstring)."""

    x0_mm: np.ndarray
    smap: object  # fabgen.solver.sensitivity.SectionMap
    lattice_g0: float
    mass_slope_g_per_mm: np.ndarray
    bench: tuple  # (name, model, LoadCase, weights (n, 6)) of bending, torsion, drive
    bench_consts: dict
    modal_model: object
    flight: tuple  # (name, model, LoadCase, strut elements, tie weights (t, n, 6))
    fos: float
    tensile_pa: float
    compressive_pa: float
    tie_rating_n: float
    candidates: np.ndarray  # (m,) lattice elements that may buckle
    buckling: tuple = ()  # per flight case: (subdivided model, its load, its SectionMap)
    #: a factorisation cache per frame solved (:func:`_cache`), carried from call to call
    caches: dict = field(default_factory=dict, compare=False, repr=False)


#: frames from this many DOF are factorised afresh by every call (a cache refactorises on one
#: thread, where these would take MKL's threads; and holds its factor between calls)
CACHE_BELOW_DOF = 20_000


def _cache(lin: Linearised, slot: str, model) -> list | None:
    """The factorisation cache of one frame of ``lin`` (``slot`` names it): every call of
    :func:`evaluate` factorises that frame at new widths, the same sparsity, so the ordering
    and symbolic factorisation of the last call are kept (the same bits; on dmw-2017's 6.5 k
    DOF a factorisation takes 12 ms instead of 49). None for a large frame."""
    return lin.caches.setdefault(slot, []) if model.n_dof < CACHE_BELOW_DOF else None


def _weights(n: int, nodes: np.ndarray, dof: int, scale: float) -> np.ndarray:
    w = np.zeros((n, 6))
    w[nodes, dof] = scale / len(nodes)
    return w


def _twist_weights(frame, model) -> np.ndarray:
    """(n, 6) weights whose sum with the drive case's displacements is its twist [rad]: the
    tip rib's (:func:`fabgen.analysis.cases.bench_figures`)."""
    from fabgen.analysis.cases import section_twist

    n = model.n_nodes
    tip = frame.tip_section_nodes  # section_twist is linear in the displacements
    w = np.zeros((n, 6))
    for dof in range(6):
        for k, node in enumerate(tip):
            d = np.zeros((tip.size, 6))
            d[k, dof] = 1.0
            w[node, dof] = section_twist(model.nodes[tip], d)
    return w


def linearise(checked, x0_mm: np.ndarray, variables) -> Linearised:
    """The :class:`Linearised` wing of one as-built check at the widths ``x0_mm``."""
    from fabgen.analysis.connections import penalty_of, spring_stiffness
    from fabgen.analysis.cases import DRIVE_TORQUE_NM, cantilever_supports
    from fabgen.analysis.frame import ElementKind
    from fabgen.design.variables import element_groups
    from fabgen.solver.sensitivity import SectionMap

    r, wing = checked.verify, checked.wing
    frame = r.frame
    spec = wing.spec
    group = element_groups(wing, frame, variables)
    m = frame.model.n_elements
    smap = SectionMap(group=group, thickness=np.full(m, spec.structure.sheet_thickness_mm * MM))
    lengths = frame.model.lengths
    rho_t = spec.material.density_kg_m3 * spec.structure.sheet_thickness_mm * MM
    slope = np.bincount(group[group >= 0], weights=lengths[group >= 0] * rho_t * MM * 1e3,
                        minlength=len(variables))  # g per mm of width
    by = {c.name: c for c in r.bench.cases}
    n = frame.model.n_nodes
    bench = (("bending", by["bending"].model, by["bending"].load,
              _weights(n, frame.centre_nodes, 2, -1.0)),
             ("torsion", by["torsion"].model, by["torsion"].load,
              _weights(n, np.array([frame.te_node]), 2, 1.0)),
             ("drive", by["drive"].model, by["drive"].load, _twist_weights(frame, by["drive"].model)))
    b = r.bench
    consts = {"bend_force_n": b.bend_force_n, "span_m": b.span_m, "width_m": b.width_m,
              "height_m": b.height_m, "torsion_force_n": b.torsion_force_n, "lever_m": b.lever_m,
              "drive_torque_nm": DRIVE_TORQUE_NM}
    lattice = np.isin(frame.kind, (ElementKind.STRUT, ElementKind.SURFACE_CAP))
    flight, buckling = [], []
    if r.flight is not None:
        base = frame.model.replace(supports=cantilever_supports(frame, hold_tube=False))
        conn = frame.connections
        k_t, k_r = (penalty_of(frame.model, conn) if conn is not None else (0.0, 0.0))
        for c in r.flight.cases:
            model = base
            if c.contacts is not None:
                model = base.replace(spring_stiffness=spring_stiffness(
                    conn, c.contacts.closed, k_t, k_r))
            ratio = c.element_ratio
            order = np.argsort(-ratio)[:MAX_ACTIVE]
            strut_el = order[ratio[order] >= ACTIVE_FRACTION * ratio[order[0]]]
            ties = np.zeros((0, n, 6))
            if c.contacts is not None and conn.tied.any():
                from fabgen import load_paths as lp
                from fabgen.analysis.flight import tie_forces_n

                force = tie_forces_n(frame, c.contacts)
                top = np.argsort(-force)[:MAX_ACTIVE]
                top = top[force[top] >= ACTIVE_FRACTION * max(float(force[top[0]]), 1e-300)]
                top = top[force[top] > 0]
                # a foot's band pulls along z (its half's lift), a tip tab pair's along +y
                # (the plate pulled outboard): the band force = sign x k x (joined - keeper)
                tab = conn.path[top] == lp.path_index(lp.TIP_TAB)
                axis = np.where(tab, 1, 2)
                k = model.spring_stiffness[top, axis]
                sign = np.where(tab, 1.0, conn.lift[top].astype(float))
                ties = np.zeros((top.size, n, 6))
                rows = np.arange(top.size)
                ties[rows, frame.n_lattice_nodes + top, axis] = sign * k
                ties[rows, conn.node[top], axis] -= sign * k
            load = LoadCase(nodal=c.nodal_loads, name=c.name)
            flight.append((c.name, model, load, strut_el, ties))
            buckling.append(_buckling_model(model, load, smap, lattice))
    req = spec.requirements
    return Linearised(x0_mm=np.asarray(x0_mm, float), smap=smap, lattice_g0=float(r.lattice_g),
                      mass_slope_g_per_mm=slope, bench=bench, bench_consts=consts,
                      modal_model=r.modal_model, flight=tuple(flight),
                      fos=req.factor_of_safety, tensile_pa=spec.material.tensile_strength_pa,
                      compressive_pa=spec.material.compressive_strength_pa,
                      tie_rating_n=req.zip_tie_rating_n, candidates=lattice,
                      buckling=tuple(buckling))


def _buckling_model(model, load: LoadCase, smap, candidates: np.ndarray):
    """The flight case's frame split as verify splits it for buckling
    (:func:`fabgen.analysis.strength.buckling_factors`: the struts near the weakest divided, so
    they may bow between their nodes), its load on the split model, and the SectionMap that
    sizes every piece as its strut. None: nothing in compression."""
    from fabgen.analysis.strength import (SPLIT_WITHIN, axial_tension_n, euler_load_factors,
                                          subdivided)
    from fabgen.solver import solve_static
    from fabgen.solver.sensitivity import SectionMap

    (res,) = solve_static(model, [load])
    lam = euler_load_factors(model, axial_tension_n(res.element_end_forces))
    lam[~candidates] = np.inf
    if not np.isfinite(lam).any():
        return None
    sub, origin = subdivided(model, candidates & (lam <= SPLIT_WITHIN * lam.min()))
    nodal = np.zeros((sub.n_nodes, 6))
    nodal[:model.n_nodes] = load.nodal
    return (sub, LoadCase(nodal=nodal, name=load.name),
            SectionMap(group=smap.group[origin], thickness=smap.thickness[origin]))


@dataclass(frozen=True, slots=True, kw_only=True)
class Responses:
    """Every response at one set of widths (values SI, gradients per mm)."""

    lattice_g: Response
    flexural_modulus_pa: Response
    spring_constant_nm_per_rad: Response
    drive_stiffness_nm_per_rad: Response
    first_frequency_hz: Response | None
    strut_ratio: Response  # (k,) the active elements' stress ratios (x factor of safety)
    tie_ratio: Response  # (t,) the active ties' load ratios
    buckling_factor: Response | None  # (cases,)


def evaluate(lin: Linearised, x_mm: np.ndarray, *, modes: bool = True,
             buckling: bool = True) -> Responses:
    """The responses of ``lin`` at the widths ``x_mm`` [mm]."""
    from fabgen.solver import sensitivity as sens

    x = np.asarray(x_mm, float) * MM
    p = x.size
    mass = Response(value=np.array(lin.lattice_g0 + lin.mass_slope_g_per_mm @ (x_mm - lin.x0_mm)),
                    gradient=lin.mass_slope_g_per_mm[None, :])
    c = lin.bench_consts
    out = {}
    for name, model, load, weights in lin.bench:
        res = sens.static_gradients(model, load, lin.smap, x, weights[None],
                                    factor_cache=_cache(lin, name, model))
        out[name] = (float(res.values[0]), res.gradient[0] * MM)
    d, dd = out["bending"]
    ef = c["span_m"] ** 3 * c["bend_force_n"] / (4.0 * c["width_m"] * c["height_m"] ** 3 * d)
    flex = Response(value=np.array(ef), gradient=(-ef / d * dd)[None, :])
    d, dd = out["torsion"]
    f, b = c["torsion_force_n"], c["lever_m"]
    tau = f * b / math.atan(d / b)
    dtau = -f * b / math.atan(d / b) ** 2 / (b * (1.0 + (d / b) ** 2))
    spring = Response(value=np.array(tau), gradient=(dtau * dd)[None, :])
    tw, dtw = out["drive"]
    k = c["drive_torque_nm"] / tw
    drive = Response(value=np.array(k), gradient=(-k / tw * dtw)[None, :])
    freq = None
    if modes:
        res = sens.modal_gradients(lin.modal_model, lin.smap, x, 1,
                                   factor_cache=_cache(lin, "modes", lin.modal_model))
        freq = Response(value=np.array(res.values[0]), gradient=res.gradient[:1] * MM)
    s_val, s_grad, t_val, t_grad, b_val, b_grad = [], [], [], [], [], []
    for name, model, load, elements, ties in lin.flight:
        cache = _cache(lin, f"flight {name}", model)
        state = sens.static_state(model, load, lin.smap, x, factor_cache=cache)  # stresses
        # and ties share it
        if elements.size:
            ten_s, com_s = sens.fibre_stress_gradients(model, load, lin.smap, x, elements,
                                                       state=state)
            ten, dten, com, dcom = ten_s.values, ten_s.gradient, com_s.values, com_s.gradient
            rt, rc = ten / lin.tensile_pa, com / lin.compressive_pa
            use_c = rc >= rt
            s_val.append(lin.fos * np.where(use_c, rc, rt))
            s_grad.append(lin.fos * np.where(use_c[:, None], dcom / lin.compressive_pa,
                                             dten / lin.tensile_pa) * MM)
        if len(ties):
            res = sens.static_gradients(model, load, lin.smap, x, ties, state=state)
            t_val.append(lin.fos * res.values / lin.tie_rating_n)
            t_grad.append(lin.fos * res.gradient / lin.tie_rating_n * MM)
        if cache is None:
            state.factor.free()
    if buckling:
        for split in lin.buckling:
            if split is None:
                continue
            sub, load, smap = split
            res = sens.buckling_gradients(sub, load, smap, x, tol=BUCKLING_TOL,
                                          factor_cache=_cache(lin, f"buckling {load.name}", sub))
            b_val.append(float(np.ravel(res.values)[0]))
            b_grad.append(np.ravel(res.gradient) * MM)
    stack = lambda vals, grads: Response(  # noqa: E731
        value=np.concatenate(vals) if vals else np.zeros(0),
        gradient=np.concatenate(grads) if grads else np.zeros((0, p)))
    buck = None
    if buckling and b_val:
        buck = Response(value=np.array(b_val, float), gradient=np.array(b_grad, float))
    return Responses(lattice_g=mass, flexural_modulus_pa=flex, spring_constant_nm_per_rad=spring,
                     drive_stiffness_nm_per_rad=drive, first_frequency_hz=freq,
                     strut_ratio=stack(s_val, s_grad), tie_ratio=stack(t_val, t_grad),
                     buckling_factor=buck)
