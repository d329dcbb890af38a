"""Bench load cases on a :class:`~fabgen.analysis.frame.WingFrame` and the figures derived from them.

All in SI. The figure formulas are plain functions so that they can be checked on beams with a
known answer (tests/test_analysis.py):

* three-point bend: ``E_f = L^3 F / (4 w h^3 d)`` (paper, "Bench testing": w the chord-wise width
  and h the height of the wing, i.e. the chord and the section's greatest thickness; also reported
  with the lattice's own extents);
* torsion: ``tau = F b / theta`` with ``theta = arctan(d / b)`` (the paper's bench definition: d is
  the trailing edge's deflection, so it includes the wing's bending under the same force); the
  root is clamped, the torque tube's root too (the servo holds it), so the tube twists in
  parallel with the lattice through the tip cap;
* drive stiffness: a pure torque about the tube axis at the tip over the tip's twist, the tube
  free to turn at the root — what the actuator works against when it drives the tube;
* axial stiffness: force over the mean axial displacement of the loaded face.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabgen.solver import FrameModel, LoadCase, solve_static
from fabgen.analysis.frame import ElementKind, WingFrame
from fabgen.spec import RootFixture

#: test loads [N] and [N m]; the analysis is linear, so only the plots' exaggeration sees them
BEND_FORCE_N = 1.0
TORSION_FORCE_N = 1.0
DRIVE_TORQUE_NM = 1.0
AXIAL_FORCE_N = 1.0


def flexural_modulus(force_n: float, deflection_m: float, span_m: float, width_m: float,
                     height_m: float) -> float:
    """Three-point-bend flexural modulus E_f = L^3 F / (4 w h^3 d) [Pa] (rectangular section)."""
    return span_m**3 * force_n / (4.0 * width_m * height_m**3 * deflection_m)


def torsional_spring_constant(force_n: float, deflection_m: float, lever_m: float) -> float:
    """The paper's bench torsion figure tau = F b / arctan(d / b) [N m/rad]."""
    return force_n * lever_m / np.arctan(deflection_m / lever_m)


def section_twist(nodes: np.ndarray, disp: np.ndarray) -> float:
    """Least-squares rotation about the spanwise (y) axis of a section's nodes [rad].

    nodes (k, 3) [m], disp (k, 6) [m, rad]; a rigid rotation theta about y moves a point by
    (dx, dz) = theta (z - z0, -(x - x0)); the sign is chosen so positive theta = trailing edge up
    (nose down) for x aft, i.e. theta = -Ry.
    """
    r = nodes - nodes.mean(axis=0)
    num = (disp[:, 2] * r[:, 0] - disp[:, 0] * r[:, 2]).sum()
    den = (r[:, 0] ** 2 + r[:, 2] ** 2).sum()
    return float(num / den) if den > 0 else float(-disp[:, 4].mean())


@dataclass(frozen=True, slots=True, kw_only=True)
class StaticCase:
    """One solved load case: its model (with supports and, on an as-built frame, the springs of
    its converged contacts), load, displacements (n, 6) [m, rad] and contact state."""

    name: str
    model: FrameModel
    load: LoadCase
    displacements: np.ndarray
    loaded_nodes: np.ndarray
    contacts: object = None  # fabgen.analysis.connections.ContactState (as-built frames)


def bend_supports(frame: WingFrame) -> np.ndarray:
    """Both span ends held vertically; one root node in x and y and one tip node in x."""
    sup = np.zeros((frame.model.n_nodes, 6), bool)
    sup[frame.root_nodes, 2] = True
    sup[frame.tip_nodes, 2] = True
    sup[frame.root_nodes[0], :2] = True
    sup[frame.tip_nodes[0], 0] = True
    return sup


def cantilever_supports(frame: WingFrame, *, hold_tube: bool = True) -> np.ndarray:
    """Root face and (``bench.root_fixture = "rib"``) root rib clamped, all six DOFs: a cuboct's
    root face has nodes only at mid-height, so clamping it alone (``"face"``) is a hinge line; the
    root rib is what is tied to the fixture or fuselage. The tube's root node is clamped too when
    ``hold_tube``
    (the wing mounted, the servo holding its position), else held in a bearing that lets it turn
    about its axis (what the actuator works against when it drives the tube)."""
    sup = np.zeros((frame.model.n_nodes, 6), bool)
    sup[frame.root_nodes] = True
    if frame.root_fixture == RootFixture.RIB:  # the root rib is tied to the fixture (fuselage)
        sup[frame.root_rib_nodes] = True
    if frame.has_tube:
        sup[frame.tube_nodes[0]] = (True, True, True, True, hold_tube, True)
    return sup


def _nodal(n: int, nodes: np.ndarray, dof: int, total: float) -> np.ndarray:
    f = np.zeros((n, 6))
    f[nodes, dof] = total / len(nodes)
    return f


@dataclass(frozen=True, slots=True, kw_only=True)
class BenchFigures:
    """Figures of the static load cases (SI)."""

    bend_force_n: float
    bend_deflection_m: float
    flexural_modulus_pa: float
    flexural_modulus_lattice_pa: float
    span_m: float
    width_m: float
    height_m: float
    lattice_width_m: float
    lattice_height_m: float
    torsion_force_n: float
    torsion_deflection_m: float
    lever_m: float
    torsion_angle_rad: float
    spring_constant_nm_per_rad: float
    tip_twist_per_torque_rad_per_nm: float
    drive_stiffness_nm_per_rad: float
    lattice_axial_n_per_m: float
    tube_axial_n_per_m: float | None
    wing_axial_n_per_m: float
    cases: tuple[StaticCase, ...]


def bench_cases(frame: WingFrame, backend: str = "auto", *, factor_cache: list | None = None
                ) -> tuple[list[StaticCase], dict]:
    """Build and solve the bend, torsion, drive-torque and axial cases; returns cases and raw figures.

    factor_cache : a list to carry on to :func:`fabgen.analysis.flight.flight_loads` (see
        :func:`fabgen.analysis.connections.solve_contact_jobs`): the drive and axial cases are
        solved last, on the flight cases' model, and leave their last factorisation in it
    """
    n = frame.model.n_nodes
    bend_model = frame.model.replace(supports=bend_supports(frame))
    bend = LoadCase(nodal=_nodal(n, frame.centre_nodes, 2, -BEND_FORCE_N), name="three-point bend")
    cant = frame.model.replace(supports=cantilever_supports(frame))
    driven = frame.model.replace(supports=cantilever_supports(frame, hold_tube=False))
    te = np.array([frame.te_node])
    torsion = LoadCase(nodal=_nodal(n, te, 2, TORSION_FORCE_N), name="torsion (trailing-edge force)")
    if frame.has_tube:
        drive = LoadCase(nodal=_nodal(n, frame.tube_nodes[-1:], 4, -DRIVE_TORQUE_NM),
                         name="drive torque at the tip cap")
        drive_nodes = frame.tube_nodes[-1:]
    else:  # a couple on the tip rib's fore- and aft-most nodes
        tip = frame.tip_section_nodes
        x = frame.model.nodes[tip, 0]
        le, te_ = tip[np.argmin(x)], tip[np.argmax(x)]
        arm = frame.model.nodes[te_, 0] - frame.model.nodes[le, 0]
        f = np.zeros((n, 6))
        f[te_, 2] += DRIVE_TORQUE_NM / arm
        f[le, 2] -= DRIVE_TORQUE_NM / arm
        drive = LoadCase(nodal=f, name="drive torque at the tip (couple)")
        drive_nodes = np.array([le, te_])
    axial = LoadCase(nodal=_nodal(n, frame.tip_nodes, 1, AXIAL_FORCE_N), name="axial (wing)")
    from fabgen.analysis.connections import ContactJob

    lat = frame.lattice_only()
    root = frame.root_nodes if frame.root_fixture == RootFixture.FACE else \
        np.r_[frame.root_nodes, frame.root_rib_nodes]
    held = np.isin(np.arange(lat.n_nodes), root)
    lat = lat.replace(supports=lat.supports | held[:, None])
    nl = lat.n_nodes
    lat_case = LoadCase(nodal=_nodal(nl, frame.tip_nodes, 1, AXIAL_FORCE_N), name="axial (lattice)")
    # the drive and axial cases last: their model is the flight cases'
    jobs = [ContactJob(bend_model, (bend,)), ContactJob(cant, (torsion,)),
            ContactJob(lat, (lat_case,)), ContactJob(driven, (drive, axial))]
    solved = _solve_bench_jobs(frame, jobs, backend, factor_cache)
    ((r_bend,), st_bend, (bend_model,)), ((r_tor,), st_tor, (cant,)), \
        ((r_lat,), st_lat, (lat,)), ((r_drive, r_ax), st_dr, (driven, driven_ax)) = solved
    states = dict(zip(("bending", "torsion", "drive", "axial", "axial-lattice"),
                      st_bend + st_tor + st_dr + st_lat))
    cases = [
        StaticCase(name="bending", model=bend_model, load=bend, displacements=r_bend.displacements,
                   loaded_nodes=frame.centre_nodes, contacts=states.get("bending")),
        StaticCase(name="torsion", model=cant, load=torsion, displacements=r_tor.displacements,
                   loaded_nodes=te, contacts=states.get("torsion")),
        StaticCase(name="drive", model=driven, load=drive, displacements=r_drive.displacements,
                   loaded_nodes=drive_nodes, contacts=states.get("drive")),
        StaticCase(name="axial", model=driven_ax, load=axial, displacements=r_ax.displacements,
                   loaded_nodes=frame.tip_nodes, contacts=states.get("axial")),
        StaticCase(name="axial-lattice", model=lat, load=lat_case, displacements=r_lat.displacements,
                   loaded_nodes=frame.tip_nodes, contacts=states.get("axial-lattice")),
    ]
    return cases, bench_figures(frame, cases)


def _solve_bench_jobs(frame: WingFrame, jobs: list, backend: str, factor_cache: list | None
                      ) -> list:
    """:func:`~fabgen.analysis.connections.solve_contact_jobs` of the bench's jobs; where this
    process shares its work (:func:`fabgen.isolated.may_split`), the first :data:`BESIDE` in a
    forked child while this one solves the rest (the last: the flight cases' model, whose
    factorisation they take on): the same bits (a factorisation does not depend on the chain
    that makes it)."""
    from fabgen.analysis.connections import solve_contact_jobs
    from fabgen.isolated import may_split, start_isolated

    if not may_split():
        return solve_contact_jobs(frame, jobs, backend, factor_cache=factor_cache)
    with start_isolated(solve_contact_jobs, frame, jobs[:BESIDE], backend) as job:
        rest = solve_contact_jobs(frame, jobs[BESIDE:], backend, factor_cache=factor_cache)
        return job.result() + rest


#: the bench's jobs solved in a child beside the rest (the bending and torsion models: about
#: as many factorisations as the axial and drive models', dmw-2017: 12 and 14)
BESIDE = 2


def bench_figures(frame: WingFrame, cases: list[StaticCase]) -> BenchFigures:
    """The figures from solved cases (as returned by :func:`bench_cases`, or re-solved elsewhere)."""
    by = {c.name: c for c in cases}
    d_bend = -float(by["bending"].displacements[frame.centre_nodes, 2].mean())
    ef = flexural_modulus(BEND_FORCE_N, d_bend, frame.span_m, frame.width_m, frame.height_m)
    ef_lattice = flexural_modulus(BEND_FORCE_N, d_bend, frame.span_m, frame.lattice_width_m,
                                  frame.lattice_height_m)
    lever = float(frame.model.nodes[frame.te_node, 0] - frame.axis_x_m)
    d_tor = float(by["torsion"].displacements[frame.te_node, 2])
    tau = torsional_spring_constant(TORSION_FORCE_N, d_tor, lever)
    dd = by["drive"].displacements
    # the wing's twist: the tip rib's, not the tube's end (with a tube the cap's tabs and the
    # last half cell give between them: the tube turns further than the wing)
    tip = frame.tip_section_nodes
    twist = section_twist(frame.model.nodes[tip], dd[tip])
    d_ax = float(by["axial"].displacements[frame.tip_nodes, 1].mean())
    d_lat = float(by["axial-lattice"].displacements[frame.tip_nodes, 1].mean())
    tube_k = None
    if frame.has_tube:
        tube = frame.kind == ElementKind.TUBE
        tube_k = float(frame.model.youngs_modulus[tube][0] * frame.model.area[tube][0]
                       / frame.tube_length_m)
    return BenchFigures(
        bend_force_n=BEND_FORCE_N, bend_deflection_m=d_bend, flexural_modulus_pa=ef,
        flexural_modulus_lattice_pa=ef_lattice, span_m=frame.span_m, width_m=frame.width_m,
        height_m=frame.height_m, lattice_width_m=frame.lattice_width_m,
        lattice_height_m=frame.lattice_height_m,
        torsion_force_n=TORSION_FORCE_N, torsion_deflection_m=d_tor, lever_m=lever,
        torsion_angle_rad=float(np.arctan(d_tor / lever)), spring_constant_nm_per_rad=tau,
        tip_twist_per_torque_rad_per_nm=twist / DRIVE_TORQUE_NM,
        drive_stiffness_nm_per_rad=DRIVE_TORQUE_NM / twist,
        lattice_axial_n_per_m=AXIAL_FORCE_N / d_lat, tube_axial_n_per_m=tube_k,
        wing_axial_n_per_m=AXIAL_FORCE_N / d_ax, cases=tuple(cases))
