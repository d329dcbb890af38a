"""Strength and stability of a frame from a static result: strut stresses, joint forces, buckling.

Plain functions of a :class:`~fabgen.solver.FrameModel` and its arrays, so each can be checked on
a beam with a hand answer (tests/test_flight_loads.py):

* **Stress**: the largest normal stress of an element, at either end and at the section's
  extreme fibre: ``|N| / A + |M_y| / S_y + |M_z| / S_z`` (exact at a rectangle's corner; for a
  round tube use ``sqrt(M_y^2 + M_z^2) / S``, :func:`tube_stress_pa`). Without element loads the
  bending moment is linear along the element, so the ends bound it. Shear and torsion stresses
  are left out (struts are long and thin: l / w = 17 on the paper's wing).
* **Joint force**: at a node where parts of several families meet (rib, stringer, spar sheet),
  what one family passes to the others: per family the resultant of the forces the node applies
  to that family's element ends (global, translations only); the joint force is the second
  largest of these at the node (two families and no external load: both are equal, the force
  through the joint; a node held by one part only has none).
* **Buckling**: the linear buckling load factor with each lattice element split in two, so a
  strut can bow between its nodes (one cubic element per strut cannot: it misses the strut's own
  Euler mode between stiff joints).
"""

from __future__ import annotations

import numpy as np

from fabgen.solver import FrameModel, LoadCase
from fabgen.solver import elements as el

#: lattice elements are split into this many for the buckling solve
BUCKLING_SUBDIVISIONS = 2


def rectangle_section_moduli(model: FrameModel) -> tuple[np.ndarray, np.ndarray]:
    """(m,) elastic section moduli S_y = I_y / (t/2), S_z = I_z / (w/2) [m^3] of rectangular
    sections, the depths recovered from A and I (t = sqrt(12 I_y / A), w = sqrt(12 I_z / A))."""
    a = np.asarray(model.area)
    iy, iz = np.asarray(model.inertia_y), np.asarray(model.inertia_z)
    return iy / (0.5 * np.sqrt(12.0 * iy / a)), iz / (0.5 * np.sqrt(12.0 * iz / a))


def element_stress_pa(end_forces: np.ndarray, area: np.ndarray, section_modulus_y: np.ndarray,
                      section_modulus_z: np.ndarray) -> np.ndarray:
    """(m,) largest |N|/A + |My|/Sy + |Mz|/Sz over both ends [Pa].

    end_forces : (m, 12) local end forces (Frame3DD's Q: N, Vy, Vz, T, My, Mz at each end) [N, N m]
    """
    q = np.asarray(end_forces)
    ends = q.reshape(-1, 2, 6)
    s = (np.abs(ends[:, :, 0]) / area[:, None] + np.abs(ends[:, :, 4]) / section_modulus_y[:, None]
         + np.abs(ends[:, :, 5]) / section_modulus_z[:, None])
    return s.max(axis=1)


def fibre_stresses_pa(end_forces: np.ndarray, area: np.ndarray, section_modulus_y: np.ndarray,
                      section_modulus_z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(m,) largest tensile and (m,) largest compressive fibre stress over both ends [Pa], both
    >= 0: N/A + |My|/Sy + |Mz|/Sz and -N/A + |My|/Sy + |Mz|/Sz (N tension positive) at the
    section's extreme corners.

    end_forces : (m, 12) local end forces (Frame3DD's Q) [N, N m]
    """
    ends = np.asarray(end_forces).reshape(-1, 2, 6)
    n = np.stack([-ends[:, 0, 0], ends[:, 1, 0]], axis=1) / area[:, None]  # tension at each end
    bend = (np.abs(ends[:, :, 4]) / section_modulus_y[:, None]
            + np.abs(ends[:, :, 5]) / section_modulus_z[:, None])
    return np.maximum(n + bend, 0.0).max(axis=1), np.maximum(bend - n, 0.0).max(axis=1)


def pinned_euler_factors(model: FrameModel, tension_n: np.ndarray) -> np.ndarray:
    """(m,) pi^2 E I_min / (L^2 C) of each compressed element with its node-to-node length L,
    the ends pinned (C = compression [N]); inf else. The fixed-fixed bound is 4x this."""
    comp = np.maximum(-np.asarray(tension_n), 0.0)
    imin = np.minimum(model.inertia_y, model.inertia_z)
    with np.errstate(divide="ignore"):
        return np.where(comp > 0, np.pi**2 * model.youngs_modulus * imin
                        / (model.lengths**2 * np.where(comp > 0, comp, 1.0)), np.inf)


def tube_stress_pa(end_forces: np.ndarray, area: float, section_modulus: float) -> np.ndarray:
    """(m,) largest |N|/A + sqrt(My^2 + Mz^2)/S over both ends of round-tube elements [Pa]."""
    ends = np.asarray(end_forces).reshape(-1, 2, 6)
    s = np.abs(ends[:, :, 0]) / area + np.hypot(ends[:, :, 4], ends[:, :, 5]) / section_modulus
    return s.max(axis=1)


def axial_tension_n(end_forces: np.ndarray) -> np.ndarray:
    """(m,) axial tension [N] (Frame3DD's node-1 axial force is negative in tension)."""
    return -np.asarray(end_forces)[:, 0]


def joint_forces_n(model: FrameModel, end_forces: np.ndarray, element_family: np.ndarray) -> np.ndarray:
    """(n,) force a node's joint passes between part families [N] (see the module docstring).

    element_family : (m,) int, the part family of each element; negative = not a part (tube,
    spokes): left out, as a load from outside the parts.
    """
    rot = el.local_axes(model)  # (m, 3, 3): local = R @ global
    q = np.asarray(end_forces).reshape(-1, 2, 6)[:, :, :3]  # (m, 2, 3) local forces at the ends
    f_global = np.einsum("eap,eja->ejp", rot, q)  # (m, 2, 3)
    fam = np.asarray(element_family)
    part = fam >= 0
    families = np.unique(fam[part])
    if families.size < 2:
        return np.zeros(model.n_nodes)
    slot = np.searchsorted(families, fam[part])
    acc = np.zeros((model.n_nodes, families.size, 3))
    nodes = model.elements[part]
    for end in (0, 1):
        np.add.at(acc, (nodes[:, end], slot), f_global[part, end])
    mag = np.sort(np.linalg.norm(acc, axis=2), axis=1)
    return mag[:, -2]


def subdivided(model: FrameModel, split: np.ndarray, parts: int = BUCKLING_SUBDIVISIONS
               ) -> tuple[FrameModel, np.ndarray]:
    """Split the elements where ``split`` (m,) bool into ``parts`` collinear elements each.

    The new nodes (appended after the model's, no rigid zone, no supports, no mass) lie evenly
    along each element; a rigid zone at an original end stays on the piece at that end. Returns
    (model, (m',) index of the original element of each new element).
    """
    split = np.asarray(split, bool)
    keep = np.flatnonzero(~split)
    cut = np.flatnonzero(split)
    if parts < 2 or cut.size == 0:
        return model, np.arange(model.n_elements)
    n0 = model.n_nodes
    ends = model.elements[cut]
    p0, p1 = model.nodes[ends[:, 0]], model.nodes[ends[:, 1]]
    frac = np.arange(1, parts) / parts
    new_nodes = (p0[:, None, :] + frac[None, :, None] * (p1 - p0)[:, None, :]).reshape(-1, 3)
    ids = n0 + np.arange(cut.size * (parts - 1)).reshape(cut.size, parts - 1)
    chain = np.concatenate([ends[:, :1], ids, ends[:, 1:]], axis=1)  # (c, parts + 1)
    pieces = np.stack([chain[:, :-1], chain[:, 1:]], axis=2).reshape(-1, 2)
    origin = np.concatenate([keep, np.repeat(cut, parts)])
    per_el = {}
    for name in ("area", "shear_area_y", "shear_area_z", "torsion_j", "inertia_y", "inertia_z",
                 "roll_rad", "youngs_modulus", "shear_modulus", "density", "element_extra_mass"):
        per_el[name] = np.asarray(getattr(model, name))[origin]
    n_new = new_nodes.shape[0]
    out = FrameModel(
        nodes=np.concatenate([model.nodes, new_nodes]),
        elements=np.concatenate([model.elements[keep], pieces]),
        supports=np.concatenate([model.supports, np.zeros((n_new, 6), bool)]),
        node_radius=np.concatenate([model.node_radius, np.zeros(n_new)]),
        node_mass=np.concatenate([model.node_mass, np.zeros(n_new)]),
        node_inertia=np.concatenate([model.node_inertia, np.zeros((n_new, 3))]),
        spring_nodes=model.spring_nodes, spring_stiffness=model.spring_stiffness,
        shear_deformation=model.shear_deformation, **per_el)
    return out, origin


#: a lattice element is split for the buckling solve where its pinned Euler load factor is
#: within this multiple of the lowest one (a strut with fixed ends buckles at 4x its pinned load,
#: so a strut above 4x the weakest cannot buckle on its own before the weakest does)
SPLIT_WITHIN = 4.0


def euler_load_factors(model: FrameModel, tension_n: np.ndarray) -> np.ndarray:
    """(m,) pi^2 E I_min / (Le^2 C) of each compressed element (C = compression [N]); inf else."""
    comp = np.maximum(-np.asarray(tension_n), 0.0)
    imin = np.minimum(model.inertia_y, model.inertia_z)
    with np.errstate(divide="ignore"):
        return np.where(comp > 0, np.pi**2 * model.youngs_modulus * imin
                        / (model.effective_lengths**2 * np.where(comp > 0, comp, 1.0)), np.inf)


def buckling_factors(model: FrameModel, tension_n: np.ndarray, candidates: np.ndarray,
                     backend: str = "auto") -> np.ndarray:
    """Lowest positive linear buckling load factor of each of c static states [-].

    model : the frame with its supports; tension_n : (c, m) element axial tension of each state
    [N] (from :func:`axial_tension_n` of a linear static result); candidates : (m,) bool, the
    elements that may bow between their nodes (lattice struts): those whose pinned Euler factor
    is within ``SPLIT_WITHIN`` x the lowest are split in ``BUCKLING_SUBDIVISIONS``. The split
    model has the same linear static state (cubic elements are exact for end loads), so the
    states' axial forces carry over and one factorization of K serves every state.
    Returns (c,) factors; inf where nothing is in compression.
    """
    import scipy.sparse.linalg as spla

    from fabgen.solver.assemble import DofMap, assemble
    from fabgen.solver.static import checked_factorize

    tension = np.atleast_2d(np.asarray(tension_n, dtype=float))
    cand = np.asarray(candidates, bool)
    lam_e = np.stack([euler_load_factors(model, t) for t in tension])  # (c, m)
    lam_e[:, ~cand] = np.inf
    low = lam_e.min(axis=1, keepdims=True)
    split = cand & np.any(np.isfinite(low) & (lam_e <= SPLIT_WITHIN * low), axis=0)
    sub, origin = subdivided(model, split)
    dofs = DofMap.of(sub)
    rot = el.local_axes(sub)
    k_ff, _ = assemble(sub, dofs, "stiffness", rot=rot, reaction_rows=False)
    fac = checked_factorize(k_ff, dofs, sub, backend)
    kinv = spla.LinearOperator(k_ff.shape, matvec=fac.solve, dtype=np.float64)
    out = np.full(tension.shape[0], np.inf)
    for i, t in enumerate(tension):
        if not np.any(t < 0):
            continue
        g_ff, _ = assemble(sub, dofs, "geometric", rot=rot, axial_force=t[origin],
                           reaction_rows=False)
        mu = spla.eigsh((-g_ff).tocsr(), k=1, M=k_ff, Minv=kinv, which="LA", ncv=20, tol=1e-3,
                        v0=np.ones(k_ff.shape[0]), return_eigenvectors=False)  # fixed start
        if mu[0] > 0:
            out[i] = 1.0 / float(mu[0])
    return out


def buckling_factor(model: FrameModel, nodal_loads: np.ndarray, candidates: np.ndarray,
                    backend: str = "auto") -> float:
    """Lowest positive linear buckling load factor of nodal loads (n, 6) [N, N m] on ``model``
    (with its supports); see :func:`buckling_factors`."""
    from fabgen.solver import solve_static

    (res,) = solve_static(model, [LoadCase(nodal=nodal_loads, name="buckling")], backend=backend)
    return float(buckling_factors(model, axial_tension_n(res.element_end_forces)[None, :],
                                  candidates, backend=backend)[0])
