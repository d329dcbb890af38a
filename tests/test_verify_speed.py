"""The structural inner loop of one verify (issue 26): what its speed-ups must keep.

* the flight twist case (the bench drive case's tip torque scaled, on the drive case's model)
  starts from the drive case's converged contact state: the state its own passes from every
  contact closed reach, in one pass, with no factorisation of its own (the drive case's last
  one, carried from the bench, serves);
* every case of a verify ends in the contact state, displacements and forces that cold-started
  passes give it, case by case;
* the factorisations of a verify, counted (never timed);
* :func:`~fabgen.analysis.connections.positive_multiple`, the cold restart of a warm start that
  does not converge, :func:`~fabgen.solver.static.cached_factorize` and
  :func:`~fabgen.solver.static.with_end_forces` on small frames.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import fabgen.analysis.connections as connections
import fabgen.isolated as isolated
import fabgen.analysis.flight as flight_module
import fabgen.solver.static as static
from conftest import short_template
from fabgen.analysis.cases import bend_supports, cantilever_supports
from fabgen.analysis.connections import positive_multiple, solve_as_built
from fabgen.load_paths import Law
from fabgen.solver import FrameModel, LoadCase, solve_static
from fabgen.solver.assemble import DofMap, assemble

E, A, I = 70e9, 1e-4, 1e-8  # a bar [Pa, m^2, m^4]


@pytest.fixture(autouse=True)
def _in_this_process(monkeypatch):
    """Every solve in this process, where the counts and phases below see it (the work
    shared with a child is held to the same bits by its own test)."""
    monkeypatch.setattr(isolated, "may_split", lambda: False)


@pytest.fixture(scope="module")
def wing4(tmp_path_factory):
    """A 4-cell dmw-2017."""
    from fabgen.pipeline import wing_from_spec
    from fabgen.spec import load_spec

    return wing_from_spec(load_spec(short_template("dmw-2017", tmp_path_factory.mktemp("speed"))))


@pytest.fixture(scope="module")
def verified(wing4):
    """A 4-cell dmw-2017 as built, verified once with every solve_contact_jobs call recorded
    (each job's case names, the factorisations the call made, each job's states), the
    factorisations of the whole verify but the modes' and the buckling solves (one
    factorisation each)."""
    from fabgen.analysis.verify import verify_wing
    from fabgen.as_built import as_built
    from fabgen.parts.catalog import parts_catalog

    wing = wing4
    catalog, _ = parts_catalog(wing)
    ab = as_built(wing, catalog)
    made, calls = [0], []
    factorize, solve = static.checked_factorize, connections.solve_contact_jobs

    def counted_factorize(*args, **kwargs):
        made[0] += 1
        return factorize(*args, **kwargs)

    def recorded_solve(frame, jobs, *args, **kwargs):
        before = made[0]
        out = solve(frame, jobs, *args, **kwargs)
        calls.append(([[c.name for c in job.cases] for job in jobs], made[0] - before,
                      [states for _, states, _ in out]))
        return out

    buckling, buckled = flight_module.buckling_factors, [0]

    def counted_buckling(*args, **kwargs):
        buckled[0] += 1
        return buckling(*args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(isolated, "may_split", lambda: False)  # every factorisation here, counted
        mp.setattr(static, "checked_factorize", counted_factorize)
        mp.setattr(connections, "solve_contact_jobs", recorded_solve)
        mp.setattr(flight_module, "buckling_factors", counted_buckling)
        result = verify_wing(wing, as_built=ab)
    return result, calls, made[0], buckled[0]


def _cold(frame, model, loads):
    """Each case alone, every contact closed at the start, nothing carried in."""
    out = []
    for load in loads:
        (res,), (state,), _ = solve_as_built(frame, model, [load])
        out.append((res, state))
    return out


def test_every_case_ends_as_cold_started_passes_leave_it(verified):
    """The contact states identical (np.array_equal), the displacements and connection forces
    the same to round-off, bench and flight cases alike."""
    r, *_ = verified
    frame = r.frame
    for case in r.bench.cases:
        ((res, state),) = _cold(frame, case.model, [case.load])
        assert np.array_equal(state.closed, case.contacts.closed), case.name
        assert state.passes == case.contacts.passes, case.name
        scale = np.abs(res.displacements).max()
        assert np.abs(res.displacements - case.displacements).max() <= 1e-12 * scale, case.name
    driven = frame.model.replace(supports=cantilever_supports(frame, hold_tube=False))
    flight = r.flight.cases
    cold = _cold(frame, driven, [LoadCase(nodal=c.nodal_loads, name=c.name) for c in flight])
    for c, (res, state) in zip(flight, cold):
        assert np.array_equal(state.closed, c.contacts.closed), c.name
        f_scale = np.abs(state.forces).max()
        assert np.abs(state.forces - c.contacts.forces).max() <= 1e-12 * f_scale, c.name
        tip = frame.tip_section_nodes
        assert res.displacements[tip, 2].mean() == pytest.approx(c.tip_deflection_m, rel=1e-12)
    by = {c.name: c for c in flight}
    drive = next(c for c in r.bench.cases if c.name == "drive")
    # the twist case's own passes from every contact closed are the drive case's, scaled
    assert cold[0][1].passes == drive.contacts.passes > 1
    assert np.array_equal(by["twist"].contacts.closed, drive.contacts.closed)
    assert by["twist"].contacts.passes == 1 and by["twist"].contacts.converged


def _factorisations(call):
    """What ``call()`` returns and the factorisations it made."""
    count = [0]
    factorize = static.checked_factorize

    def counted(*args, **kwargs):
        count[0] += 1
        return factorize(*args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(static, "checked_factorize", counted)
        out = call()
    return out, count[0]


def test_the_twist_case_makes_no_factorisation_of_its_own(verified):
    """The verify's flight call makes the factorisations of its flight and flight + twist
    cases alone; the three cases solved cold make as many or more (the twist case's passes
    after the first, where it does not share them: here it shares them with the flight + twist
    case, on the whole dmw-2017 it does not, 5 more)."""
    r, calls, *_ = verified
    (names,), made, (states,) = next(c for c in calls if c[0][0][0] == "twist")
    assert names == ["twist", "flight", "flight + twist"]
    assert states[0].passes == 1
    frame = r.frame
    driven = frame.model.replace(supports=cantilever_supports(frame, hold_tube=False))
    loads = [LoadCase(nodal=c.nodal_loads, name=c.name) for c in r.flight.cases]
    _, alone = _factorisations(lambda: solve_as_built(frame, driven, loads[1:]))
    assert made == alone
    (_, cold, _), all_cold = _factorisations(lambda: solve_as_built(frame, driven, loads))
    assert all_cold >= made and cold[0].passes > 1


def test_a_verify_factorises_in_the_flight_call_only_what_it_cannot_share(verified):
    """The whole verify's count: the bench's calls, the flight call, one buckling
    factorisation per distinct flight state (the modes' own is not counted here); the drive
    and axial cases solved last in the bench, so their factorisation goes on to the flight.
    Then the ideal lattice's bench (its nodes rigid: no contacts, one factorisation a model),
    reported beside the wing's as built."""
    r, calls, total, buckled = verified
    assert total == sum(made for _, made, _ in calls) + buckled
    bench = [["three-point bend"], ["torsion (trailing-edge force)"], ["axial (lattice)"],
             ["drive torque at the tip cap", "axial (wing)"]]
    assert [names for names, _, _ in calls] == [bench, [["twist", "flight", "flight + twist"]],
                                                 bench]
    assert calls[-1][1] == 4  # one factorisation a model
    assert r.ideal_bench is not None
    assert r.ideal_bench.flexural_modulus_pa > r.bench.flexural_modulus_pa


# -- small frames ------------------------------------------------------------------------------


def _nodal(n: int, node: int, dof: int, value: float) -> np.ndarray:
    f = np.zeros((n, 6))
    f[node, dof] = value
    return f


def test_positive_multiple():
    f = _nodal(3, 2, 4, -1.0)
    assert positive_multiple(LoadCase(nodal=2.5 * f), LoadCase(nodal=f))
    assert positive_multiple(LoadCase(nodal=f / 3.0), LoadCase(nodal=f))
    g = f.copy()
    g[1, 2] = 0.25  # a couple: scaled with rounding in each term
    assert positive_multiple(LoadCase(nodal=g / 3.0 * 7.0), LoadCase(nodal=g))
    assert not positive_multiple(LoadCase(nodal=-2.0 * f), LoadCase(nodal=f))
    assert not positive_multiple(LoadCase(nodal=0.0 * f), LoadCase(nodal=f))
    assert not positive_multiple(LoadCase(nodal=f), LoadCase(nodal=np.zeros((3, 6))))
    bent = 2.0 * g
    bent[1, 2] *= 1 + 1e-9
    assert not positive_multiple(LoadCase(nodal=bent), LoadCase(nodal=g))
    assert not positive_multiple(LoadCase(nodal=np.zeros((4, 6))), LoadCase(nodal=f))
    assert not positive_multiple(LoadCase(nodal=f, gravity=(0, 0, -9.81)), LoadCase(nodal=f))


def _two_bars():
    """A clamped bar and a second one butting on its tip (a compression-only contact along x,
    the part leaving along +x), every DOF but Dx held."""
    from types import SimpleNamespace

    from fabgen.as_built import Connections

    one = lambda v, dt: np.asarray([v], dt)  # noqa: E731
    law = [Law.CONTACT] + [Law.RIGID] * 5
    conn = Connections(node=one(1, np.int64), keeper=one(0, np.int64), joined=one(1, np.int64),
                       path=one(0, np.int8), law=one(law, np.int8),
                       separates=one((1, 0, 0, 0, 0, 0), np.int8),
                       spring_n_per_m=one((0.0,) * 6, float), tied=one(False, bool),
                       lift=one(0, np.int8))
    sup = np.ones((4, 6), bool)
    sup[1:, 0] = False
    model = FrameModel(nodes=[[0.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]],
                       elements=[[0, 1], [2, 3]], area=A, torsion_j=I, inertia_y=I,
                       inertia_z=I, youngs_modulus=E, shear_modulus=E / 2.6, supports=sup,
                       spring_nodes=[[1, 2]], spring_stiffness=np.full((1, 6), 1e3 * E * A))
    return SimpleNamespace(connections=conn, n_lattice_nodes=2), model


def test_a_scaled_load_started_from_its_state_takes_one_pass():
    frame, model = _two_bars()
    pull = LoadCase(nodal=_nodal(4, 3, 0, 100.0))
    (cold,), (state,), _ = solve_as_built(frame, model, [pull])
    assert state.passes == 2 and not state.closed[0, 0]
    twice = LoadCase(nodal=_nodal(4, 3, 0, 200.0))
    (warm,), (again,), _ = solve_as_built(frame, model, [twice], initial=[state.closed])
    assert again.passes == 1 and again.converged
    assert np.array_equal(again.closed, state.closed)
    assert warm.displacements == pytest.approx(2 * cold.displacements, rel=1e-9)
    assert warm.element_end_forces == pytest.approx(2 * cold.element_end_forces, rel=1e-9,
                                                    abs=1e-9)


def test_a_warm_start_that_does_not_converge_starts_again_closed(monkeypatch):
    """Pushed from an open start the contact needs two passes; with one allowed, the case is
    solved again from every contact closed, as a cold start is."""
    frame, model = _two_bars()
    push = LoadCase(nodal=_nodal(4, 3, 0, -100.0))
    opened = np.ones((1, 6), bool)
    opened[0, 0] = False
    (_,), (two,), _ = solve_as_built(frame, model, [push], initial=[opened])
    assert two.passes == 2 and two.closed[0, 0]
    monkeypatch.setattr(connections, "MAX_PASSES", 1)
    (res,), (state,), _ = solve_as_built(frame, model, [push], initial=[opened])
    (cold,), (cold_state,), _ = solve_as_built(frame, model, [push])
    assert state.converged and state.passes == 1 and state.closed[0, 0]
    assert np.array_equal(res.displacements, cold.displacements)


def _cantilever():
    n = 5
    nodes = np.column_stack([np.linspace(0.0, 1.0, n), np.zeros(n), np.zeros(n)])
    sup = np.zeros((n, 6), bool)
    sup[0] = True
    return FrameModel(nodes=nodes, elements=np.column_stack([np.arange(n - 1), np.arange(1, n)]),
                      area=A, torsion_j=I, inertia_y=I, inertia_z=I, youngs_modulus=E,
                      shear_modulus=E / 2.6, supports=sup)


def test_cached_factorize_solves_the_same_matrix_with_the_same_factorisation():
    model = _cantilever()
    dofs = DofMap.of(model)
    k, _ = assemble(model, dofs)
    cache: list = []
    first = static.cached_factorize(k, dofs, model, "splu", cache)
    again = static.cached_factorize(k.copy(), dofs, model, "splu", cache)
    assert again is first
    stiffer = k.copy()
    stiffer.data = 2.0 * stiffer.data
    other = static.cached_factorize(stiffer, dofs, model, "splu", cache)
    assert other is not first and cache[1] is other
    b = np.ones(k.shape[0])
    assert other.solve(b) == pytest.approx(0.5 * first.solve(b), rel=1e-12)


def test_end_forces_added_afterwards_are_the_solves_own():
    model = _cantilever()
    case = LoadCase(nodal=_nodal(5, 4, 2, -10.0), uniform_elements=[1],
                    uniform_loads=[[0.0, 0.0, -3.0]])
    (full,) = solve_static(model, [case])
    (bare,) = solve_static(model, [case], end_forces=False)
    assert bare.element_end_forces is None
    added = static.with_end_forces(model, case, bare)
    assert np.array_equal(added.element_end_forces, full.element_end_forces)
    assert np.array_equal(added.displacements, full.displacements)


def test_bench_supports_of_the_twist_and_drive_cases_agree(verified):
    """The warm start needs the twist case on the drive case's supports (the tube free to turn
    in its bearing) and not on the torsion or bending case's."""
    r, *_ = verified
    frame = r.frame
    drive = next(c for c in r.bench.cases if c.name == "drive")
    assert np.array_equal(drive.model.supports, cantilever_supports(frame, hold_tube=False))
    assert not np.array_equal(drive.model.supports, cantilever_supports(frame))
    assert not np.array_equal(drive.model.supports, bend_supports(frame))


def test_the_bench_on_worker_threads_is_the_same_bits_as_on_one(verified, monkeypatch):
    """solve_contact_jobs on the 4-cell dmw-2017's bench with every round's groups on worker
    threads (as a frame of 20 k DOF and more is solved) against one thread: the same contact
    states, passes and displacements, bit for bit; on PARDISO each support set's sparsity
    analysed once there too (a chain per support set, whichever thread runs it)."""
    from fabgen.analysis.cases import bench_cases
    from fabgen.solver import backends

    r, *_ = verified
    monkeypatch.setattr(connections, "THREADED_FROM_DOF", 10**9)
    one, _ = bench_cases(r.frame, backend="pardiso" if _pardiso() else "splu")
    monkeypatch.setattr(connections, "THREADED_FROM_DOF", 0)
    monkeypatch.setattr(connections, "_workers", lambda model: 3)
    phases = []
    call = backends._PardisoFactorization._call
    monkeypatch.setattr(backends._PardisoFactorization, "_call",
                        lambda self, phase, b: (phases.append(phase), call(self, phase, b))[1])
    threaded, _ = bench_cases(r.frame, backend="pardiso" if _pardiso() else "splu")
    if _pardiso():
        assert phases.count(12) == len({c.model.supports.tobytes() for c in threaded})
    for a, b in zip(one, threaded):
        assert a.name == b.name
        assert np.array_equal(a.contacts.closed, b.contacts.closed), a.name
        assert a.contacts.passes == b.contacts.passes, a.name
        assert np.array_equal(a.displacements, b.displacements), a.name


def test_the_bench_shared_with_a_child_is_the_same_bits_as_in_one_process(verified, wing4,
                                                                          monkeypatch):
    """The bench's bending and torsion models solved in a forked child beside the rest, and
    the flight cases' buckling factors shared the same way: the contact states, passes,
    displacements and factors of one process, bit for bit (and the drive case's factorisation
    still goes on to the flight call)."""
    from fabgen.analysis.cases import bench_cases
    from fabgen.analysis.flight import flight_loads

    r, *_ = verified
    frame = r.frame
    runs = []
    for split in (False, True):
        monkeypatch.setattr(isolated, "may_split", lambda split=split: split)
        factors: list = []
        cases, figures = bench_cases(frame, factor_cache=factors)
        fl = flight_loads(wing4, frame, figures, factor_cache=factors)
        runs.append((cases, fl))
    (one, fl_one), (shared, fl_shared) = runs
    for a, b in zip(one, shared):
        assert a.name == b.name
        assert np.array_equal(a.contacts.closed, b.contacts.closed), a.name
        assert a.contacts.passes == b.contacts.passes, a.name
        assert np.array_equal(a.displacements, b.displacements), a.name
    for a, b in zip(fl_one.cases, fl_shared.cases):
        assert a.buckling_factor == b.buckling_factor, a.name
        assert np.array_equal(a.contacts.forces, b.contacts.forces), a.name


def _pardiso() -> bool:
    from fabgen.solver.backends import pardiso_available

    return pardiso_available()


def _scalar_then_blocks(monkeypatch):
    """A small cantilever's K, a load and its solution factorised in PARDISO's scalar format;
    then every later factorisation in blocks (BLOCKS_FROM_DOF = 0). Skips without pypardiso."""
    import fabgen.solver.backends as backends

    if not _pardiso():
        pytest.skip("pypardiso is not installed: the block format is PARDISO's")
    model = _cantilever()
    k, _ = assemble(model, DofMap.of(model))
    b = np.linspace(1.0, 2.0, k.shape[0])
    scalar = backends.factorize(k, "pardiso", chain=True).solve(b)
    monkeypatch.setattr(backends, "BLOCKS_FROM_DOF", 0)
    return backends, k, b, scalar


def test_block_factorisation_solves_as_the_scalar_one(monkeypatch):
    """PARDISO's variable-block format (what systems of BLOCKS_FROM_DOF equations and more are
    factorised in) on a small cantilever forced into it: the same solution to
    1e-12 of the largest, and a refactorisation in place the same bits as a new one."""
    backends, k, b, scalar = _scalar_then_blocks(monkeypatch)
    block = backends.factorize(k, "pardiso", chain=True)
    assert block._solver.iparm[36] == backends.BLOCK_DETECTION
    x = block.solve(b)
    assert np.abs(x - scalar).max() <= 1e-12 * np.abs(scalar).max()
    stiffer = k.copy()
    stiffer.data = 2.0 * stiffer.data
    refactorised = backends.factorize(stiffer, "pardiso", chain=True, reuse=block)
    fresh = backends.factorize(stiffer, "pardiso", chain=True)
    assert np.array_equal(refactorised.solve(b), fresh.solve(b))
    assert refactorised.solve(b) == pytest.approx(0.5 * x, rel=1e-12)


def test_a_block_factorisation_that_fails_is_made_again_in_the_scalar_format(monkeypatch):
    """Where PARDISO's block format fails on a matrix the scalar format factorises, the
    factorisation is made again as before the blocks: the same solution."""
    backends, k, b, scalar = _scalar_then_blocks(monkeypatch)
    monkeypatch.setattr(backends, "BLOCK_DETECTION", 6)  # a block size: the input is not BSR
    again = backends.factorize(k, "pardiso", chain=True)
    assert not again._solver.iparm[36]
    assert np.array_equal(again.solve(b), scalar)


def test_each_bench_model_keeps_its_own_ordering_and_the_same_bits(verified, monkeypatch):
    """On one thread the bench's models (three support sets) each keep a chain: PARDISO
    analyses each sparsity once and refactorises every later pass in place, and the result is
    bit for bit that of a fresh factorisation at every pass."""
    from fabgen.analysis.cases import bench_cases
    from fabgen.solver import backends

    if not _pardiso():
        pytest.skip("needs pypardiso (MKL PARDISO): the chains are PARDISO's")
    r, *_ = verified
    phases = []
    call = backends._PardisoFactorization._call
    monkeypatch.setattr(backends._PardisoFactorization, "_call",
                        lambda self, phase, b: (phases.append(phase), call(self, phase, b))[1])
    chained, _ = bench_cases(r.frame, backend="pardiso")
    supports = {c.model.supports.tobytes() for c in chained}
    assert phases.count(12) == len(supports) and phases.count(22) > 0
    monkeypatch.setattr(static, "cached_factorize",
                        lambda kff, dofs, model, backend, cache: static.checked_factorize(
                            kff, dofs, model, backend))
    fresh, _ = bench_cases(r.frame, backend="pardiso")
    for a, b in zip(chained, fresh):
        assert a.contacts.passes == b.contacts.passes, a.name
        assert np.array_equal(a.displacements, b.displacements), a.name


def test_the_ideal_bench_beside_the_parts_is_the_one_solved_after_them():
    """``fabgen verify`` solves the ideal lattice's bench in a forked child while the parts are
    cut (``check_wing(alongside=True)``): the same figures, and the same verify, bit for bit."""
    from conftest import short_spec

    from fabgen.pipeline import check_wing

    spec = short_spec("dmw-2017", 3)
    here_wing, beside_wing = (check_wing(spec, modes=2, alongside=a) for a in (False, True))
    here, beside = here_wing.verify, beside_wing.verify
    assert beside.ideal_bench is not None
    _same_bits(here.ideal_bench, beside.ideal_bench, "ideal_bench")
    assert [(r.name, r.value) for r in beside.requirements] == \
        [(r.name, r.value) for r in here.requirements]
    # the fit check, in its own child beside the verify (which took the unseated crossings
    # alone): the same report, but for its own clock
    _same_bits(dataclasses.replace(here_wing.fit, seconds=0.0),
               dataclasses.replace(beside_wing.fit, seconds=0.0), "fit")
    _same_bits(here.bench, beside.bench, "bench")


def _same_bits(a, b, where: str) -> None:
    """``a`` and ``b`` equal field by field, arrays bit for bit, into nested dataclasses."""
    import dataclasses

    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            _same_bits(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), where
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b)):
            _same_bits(x, y, f"{where}[{k}]")
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _same_bits(a[k], b[k], f"{where}[{k!r}]")
    else:
        assert a == b or (a != a and b != b), where
