"""The joints as the frame makes them: part nodes, springs from the load paths, one-sided contacts.

With an as-built value (:class:`fabgen.as_built.AsBuilt`) every part meeting another at a
lattice node has its own node there (:func:`split_nodes`), joined to the part keeping the node by
a zero-length spring per global DOF (:class:`fabgen.solver.FrameModel` ``spring_*``) whose
stiffness is its load path's (:mod:`fabgen.load_paths`):

* ``RIGID`` and a closed contact: a penalty (:data:`PENALTY_FACTOR` x a strut's axial or
  rotational stiffness: rigid to about 1e-3 of a strut's compliance: dmw-2017's E_f within 2e-4 of merged nodes);
* ``FREE`` and an open contact: :data:`OPEN_FRACTION` of the penalty (nothing, regularised so
  that a part held only by contacts is never singular while the contacts are sorted out);
* an open ``CONTACT_TIE``, and an open ``TIE`` (its part leaving the keeper): its tie or
  snap-fit spring; a closed ``TIE`` (pushing in) holds nothing.

One-sided contacts are solved, not linearised away (:func:`solve_as_built`): every contact
starts closed; each pass solves the linear frame, opens every closed contact that pulls
(its part moves away from the keeper: ``separates`` x (u_joined - u_keeper) > 0) and closes
every open one that overlaps (< 0), until nothing changes. Zero-gap contacts make the solution
positively homogeneous in the load, so the bench's unit loads keep their meaning, and a case
whose load is a positive multiple of a solved one's on the same model starts from that one's
converged state (its own passes would be the same, scaled; one pass checks it: the flight
twist case from the bench's drive case). Cases that reach the same contact state share a
factorisation, also across calls (``factor_cache``).

Other cases start with every contact closed: the passes' fixed point is not unique where a
contact carries next to nothing (dmw-2017's axial case: one foot closed with a gap of 4e-13 of
the largest displacement from every contact closed, open from the torsion, drive or bending
state, both consistent), so a start from another case's state could end elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabgen.load_paths import LOAD_PATHS, ONE_SIDED, SPRUNG, Law
from fabgen.solver import FrameModel, LoadCase, solve_static
from fabgen.solver.static import with_end_forces

#: the penalty stiffness of a rigid connection over the lattice elements' median stiffness
PENALTY_FACTOR = 1e3
#: what a FREE DOF or an open contact keeps of the penalty (regularisation, not a load path)
OPEN_FRACTION = 1e-10
#: passes of the contact iteration before it is reported as not converged
MAX_PASSES = 40


def split_nodes(n_lat: int, elements: np.ndarray, element_part: np.ndarray,
                conn) -> np.ndarray:
    """(m, 2) ``elements`` with every end of a part that is joined at a node (a connection's
    ``joined``) moved to that connection's own node ``n_lat + k``."""
    n_inst = int(max(element_part.max(initial=-1), conn.joined.max(initial=-1))) + 1
    key = conn.node * n_inst + conn.joined
    order = np.argsort(key)
    part = np.repeat(element_part[:, None], 2, axis=1)
    end_key = elements * n_inst + part
    pos = np.minimum(np.searchsorted(key[order], end_key), len(key) - 1)
    hit = (part >= 0) & (key[order][pos] == end_key)
    return np.where(hit, n_lat + order[pos], elements)


def spring_stiffness(conn, closed: np.ndarray, k_t: float, k_r: float) -> np.ndarray:
    """(k, 6) spring stiffness of the connections in the contact state ``closed`` (k, 6)."""
    rigid = np.array([k_t] * 3 + [k_r] * 3)[None, :]
    law = conn.law
    held = (law == Law.RIGID) | (((law == Law.CONTACT) | (law == Law.CONTACT_TIE)) & closed)
    out = np.where(held, rigid, OPEN_FRACTION * rigid)
    tie = np.isin(law, SPRUNG) & ~closed
    return np.where(tie, np.maximum(conn.spring_n_per_m, OPEN_FRACTION * rigid), out)


def closed_springs(conn, n_lat: int, elements: np.ndarray, cols: dict, sec: dict) -> dict:
    """The FrameModel spring fields of ``conn`` with every contact closed (``wing_frame``)."""
    k_t, k_r = _penalty_from_section(cols, sec)
    closed = np.ones((len(conn), 6), bool)
    return {"spring_nodes": np.column_stack([conn.node, n_lat + np.arange(len(conn))]),
            "spring_stiffness": spring_stiffness(conn, closed, k_t, k_r)}


def _penalty_from_section(cols: dict, sec: dict) -> tuple[float, float]:
    """The penalty from the strut section over a nominal strut length (the frame's elements
    are not yet placed when the springs are made): the median lattice element."""
    e = float(np.median(cols["youngs_modulus"]))
    # a strut of the lattice's typical length: sqrt(area) x 17 (the paper's l / w) is only a
    # scale; the penalty is 1e3 x it, so its exact value does not matter to 1e-3
    length = 17.0 * float(np.sqrt(sec["area"]))
    return (PENALTY_FACTOR * e * sec["area"] / length,
            PENALTY_FACTOR * 4 * e * min(sec["inertia_y"], sec["inertia_z"]) / length)


def penalty_of(model: FrameModel, conn) -> tuple[float, float]:
    """The (k_t, k_r) a frame's rigid connections were made with (read back from its springs)."""
    law = conn.law
    k = model.spring_stiffness
    rigid = law == Law.RIGID
    k_t = float(k[:, :3][rigid[:, :3]].max(initial=0.0)) or float(k[:, :3].max(initial=0.0))
    k_r = float(k[:, 3:][rigid[:, 3:]].max(initial=0.0)) or float(k[:, 3:].max(initial=0.0))
    return k_t, k_r


def relative_motion(conn, n_lat: int, displacements: np.ndarray) -> np.ndarray:
    """(k, 6) the joined part's motion relative to the keeper's at each connection."""
    d = np.asarray(displacements)
    return d[n_lat + np.arange(len(conn))] - d[conn.node]


@dataclass(frozen=True, slots=True, kw_only=True)
class ContactState:
    """Where a case's one-sided contacts ended: ``closed`` (k, 6) bool, the passes it took,
    whether it converged, and the connection forces (k, 6) on the joined parts [N, N m]."""

    closed: np.ndarray
    passes: int
    converged: bool
    forces: np.ndarray
    opened_count: int = 0
    opened_by_path: dict | None = None  # load-path name -> connections with a contact open

    def opened(self, conn) -> np.ndarray:
        """(k,) bool: connections with a one-sided DOF open."""
        one = np.isin(conn.law, ONE_SIDED)
        return np.any(one & ~self.closed, axis=1)


def positive_multiple(case: LoadCase, reference: LoadCase) -> bool:
    """Whether ``case`` is ``reference`` times a positive factor (nodal loads only, to 1e-12 of
    the largest): on the same model both then end in the same contact state, the solution
    being positively homogeneous in the load (the module docstring)."""
    loads = []
    for c in (case, reference):
        if (c.nodal is None or np.any(c.gravity) or c.prescribed is not None
                or c.uniform_elements.size or c.trapezoid_elements.size
                or c.point_elements.size or c.has_temperature):
            return False
        loads.append(c.nodal)
    f, ref = loads
    if f.shape != ref.shape:
        return False
    at = np.unravel_index(np.argmax(np.abs(ref)), ref.shape)
    if ref[at] == 0.0:
        return False
    factor = f[at] / ref[at]
    return bool(factor > 0 and np.abs(f - factor * ref).max() <= 1e-12 * np.abs(f).max())


@dataclass(frozen=True, slots=True)
class ContactJob:
    """One model's load cases for :func:`solve_contact_jobs`: ``model`` (the frame's, with its
    supports), ``cases`` and, per case, the contact state to start from (None: every contact
    closed; see :func:`solve_as_built`)."""

    model: FrameModel
    cases: tuple
    initial: tuple | None = None


#: from this many nodes x 6 an as-built round solves its groups (a model in one contact
#: state) on worker threads, one PARDISO factorisation each on one MKL thread: the results
#: are the same bits whichever thread factorises what (a refactorisation of a kept analysis
#: gives the same factor as a new one: checked on madcat's 78 k DOF frame). Below it the
#: factorisations take milliseconds and the interpreter is the cost: one thread.
THREADED_FROM_DOF = 20_000
#: worker threads at most (each chain, one per support set, holds its factor: about 0.3 GB on
#: madcat)
MAX_WORKERS = 4


def _workers(model: FrameModel) -> int:
    import os

    if 6 * model.n_nodes < THREADED_FROM_DOF:
        return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(MAX_WORKERS, cores))


def solve_as_built(frame, model: FrameModel, cases: list[LoadCase], backend: str = "auto", *,
                   initial: list | None = None, factor_cache: list | None = None
                   ) -> tuple[list, list[ContactState], list[FrameModel]]:
    """Solve ``cases`` on ``model`` (the frame's, with its supports) with the one-sided
    contacts of ``frame.connections`` resolved per case (see the module docstring).

    initial : per case, None (every contact closed) or the (k, 6) bool contact state to start
        from: the converged state of a case on the same model whose load this one's is a
        positive multiple of (:func:`positive_multiple`), which this case's own passes from
        every contact closed would reach too (the same passes, scaled); one pass checks it. A
        start that does not converge in ``MAX_PASSES`` is started again with every contact closed.
    factor_cache : a list carried from call to call (see :func:`solve_contact_jobs`)
    Returns (results, states, models): the :class:`~fabgen.solver.StaticResult` of each case
    in its converged state, the states, and the model with that state's springs.
    A frame without connections is solved as it is (states empty).
    """
    job = ContactJob(model, tuple(cases), None if initial is None else tuple(initial))
    return solve_contact_jobs(frame, [job], backend, factor_cache=factor_cache)[0]


def solve_contact_jobs(frame, jobs: list[ContactJob], backend: str = "auto", *,
                       factor_cache: list | None = None) -> list[tuple[list, list, list]]:
    """:func:`solve_as_built` of several models' cases at once: each pass of the contact
    iteration factorises every (model, contact state) still open, on worker threads where the
    frame is large (:data:`THREADED_FROM_DOF`), the same bits as one after the other.

    factor_cache : a list carried from call to call: one chain per worker (per support set
        on a small frame, solved on this thread) of the last factorisation it made
        (:func:`fabgen.solver.static.cached_factorize`), which serves
        the next solve of the same K (the bench's drive case's converged state is the flight
        twist case's) and lends its ordering to the next of the same sparsity; None: this
        call's own. Returns, per job, (results, states, models) as :func:`solve_as_built`.
    """
    conn = frame.connections
    if conn is None or not len(conn):
        return [(solve_static(j.model, list(j.cases), backend=backend), [], [j.model] * len(j.cases))
                for j in jobs]
    n_lat = frame.n_lattice_nodes
    one_sided = np.isin(conn.law, ONE_SIDED)
    sep = conn.separates.astype(np.float64)
    all_closed = np.ones((len(conn), 6), bool)
    work = [(j, c) for j, job in enumerate(jobs) for c in range(len(job.cases))]
    penalty = [penalty_of(job.model, conn) for job in jobs]
    start = [None if jobs[j].initial is None else jobs[j].initial[c] for j, c in work]
    closed = [all_closed if s0 is None else np.asarray(s0, bool) for s0 in start]
    done = [False] * len(work)
    passes = [0] * len(work)
    results: list = [None] * len(work)
    models: list = [None] * len(work)
    workers = max(_workers(job.model) for job in jobs)
    # a chain per support set (at least one per worker thread): each job's passes then keep its
    # own ordering and symbolic factorisation (the jobs' K differ in sparsity); a large frame's
    # chains run on the worker threads, a small frame's on this thread
    chains = max(workers, len({job.model.supports.tobytes() for job in jobs}))
    slots: list = [] if factor_cache is None else factor_cache
    slots.extend([] for _ in range(chains - len(slots)))
    while not all(done):
        groups: dict[tuple, list[int]] = {}
        for i in (i for i in range(len(work)) if not done[i]):
            groups.setdefault((work[i][0], np.packbits(closed[i]).tobytes()), []).append(i)
        solved = _solve_groups(jobs, work, groups, closed, penalty, conn, backend, slots,
                               threads=workers)
        for members, (m, group_results) in zip(groups.values(), solved):
            state = closed[members[0]]
            for i, res in zip(members, group_results):
                passes[i] += 1
                results[i], models[i] = res, m
                new = _closed_after(conn, n_lat, one_sided, sep, res.displacements)
                if np.array_equal(new, state):
                    done[i] = True
                elif passes[i] >= MAX_PASSES and start[i] is not None:
                    closed[i], passes[i], start[i] = all_closed, 0, None  # start again, cold
                elif passes[i] >= MAX_PASSES:
                    done[i] = True
                else:
                    closed[i] = new
    out = [([], [], []) for _ in jobs]
    for i, (j, c) in enumerate(work):
        case = jobs[j].cases[c]
        result = with_end_forces(models[i], case, results[i])
        f = models[i].spring_forces(result.displacements)
        f = f[:len(conn)] if models[i].n_springs >= len(conn) else f
        new = _closed_after(conn, n_lat, one_sided, sep, result.displacements)
        opened = np.any(one_sided & ~closed[i], axis=1)
        by_path = {p.name: int(np.sum(opened & (conn.path == k)))
                   for k, p in enumerate(LOAD_PATHS) if np.any(opened & (conn.path == k))}
        out[j][0].append(result)
        out[j][1].append(ContactState(closed=np.array(closed[i]), passes=passes[i],
                                      converged=bool(np.array_equal(new, closed[i])), forces=f,
                                      opened_count=int(opened.sum()), opened_by_path=by_path))
        out[j][2].append(models[i])
    return out


def _solve_groups(jobs, work: list, groups: dict, closed: list, penalty: list, conn,
                  backend: str, slots: list, threads: int) -> list[tuple[FrameModel, list]]:
    """One pass: each group (job, contact state) -> (its model, its cases' results), in the
    groups' order. A group goes to the chain (``slots``) whose last solve was of the same
    supports and contact state (its K may be that one: the cached factorisation serves it),
    else to the least loaded of those whose last solve was of the same supports (the same
    sparsity: the ordering is kept), else to the least loaded; the chains run on ``threads``
    worker threads when more than one. The results do not depend on which chain solves a
    group."""
    items = []
    for (j, state), members in groups.items():
        model = jobs[j].model
        m = model.replace(spring_stiffness=spring_stiffness(conn, closed[members[0]], *penalty[j]))
        supports = hash(model.supports.tobytes())
        tag = hash((state, model.supports.tobytes()))
        items.append((tag, supports, m, [jobs[j].cases[work[i][1]] for i in members]))
    queues: list[list[int]] = [[] for _ in slots]
    for g, (tag, supports, _, _) in enumerate(items):
        same = [w for w, chain in enumerate(slots) if len(chain) > 2 and chain[2] == tag]
        alike = [w for w, chain in enumerate(slots) if len(chain) > 3 and chain[3] == supports]
        w = same[0] if same else min(alike or range(len(slots)),
                                     key=lambda w: (len(queues[w]), w))
        queues[w].append(g)
    out: list = [None] * len(items)

    def run(w: int) -> None:
        chain = slots[w]
        for g in queues[w]:
            tag, supports, m, cases = items[g]
            cache = chain[:2]
            res = solve_static(m, cases, backend=backend, factor_cache=cache, end_forces=False)
            chain[:] = cache + [tag, supports]
            out[g] = (m, res)

    busy = [w for w in range(len(slots)) if queues[w]]
    if len(busy) == 1 or threads < 2:
        for w in busy:
            run(w)
    else:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=min(len(busy), threads)) as pool:
            for f in [pool.submit(run, w) for w in busy]:
                f.result()
    return out


def _closed_after(conn, n_lat: int, one_sided: np.ndarray, sep: np.ndarray,
                  displacements: np.ndarray) -> np.ndarray:
    """(k, 6) the contact state a solve's displacements (n, 6) call for: a one-sided DOF closed
    where its part does not move away from the keeper (to 1e-12 of the largest translation)."""
    rel = relative_motion(conn, n_lat, displacements)
    scale = max(float(np.abs(displacements[:, :3]).max()), 1e-300)
    return np.where(one_sided, sep * rel <= 1e-12 * scale, True)


def frame3dd_case(model: FrameModel, frame, state: ContactState | None, loads: list[LoadCase]
                  ) -> tuple[FrameModel, list[LoadCase], str]:
    """:func:`frame3dd_model` with the nodal loads of ``loads`` moved onto the merged nodes."""
    merged, remap, note = frame3dd_model(model, frame, state)
    if remap is None:
        return merged, loads, note
    out = []
    for case in loads:
        nodal = np.zeros((merged.n_nodes, 6))
        if case.nodal is not None:
            np.add.at(nodal, remap, case.nodal)
        out.append(LoadCase(nodal=nodal, name=case.name))
    return merged, out, note


def frame3dd_model(model: FrameModel, frame, state: ContactState | None
                   ) -> tuple[FrameModel, np.ndarray | None, str]:
    """``model`` as Frame3DD can read it (no springs, no contacts, no end releases) in a
    converged contact ``state``: a part node whose connection holds any translation (rigid or
    a closed contact) is merged into the keeper's node, so the file is the rigid-node frame
    less the connections that hold nothing (unseated crossings, contacts open in every
    translation), which keep their own node and carry nothing. Pinned joints are rigid there,
    lifted seats closed and the seats cut open held (the tip cap's tabs too): the file is
    stiffer than the as-built frame (dmw-2017: the first torsion mode 6 % higher, the first
    bending within 3 %, in-plane bending 16 % higher, the bench's torsion deflection 5 %
    smaller). Returns (model, (n,) the new index of
    each old node or None when nothing changed, a note for the header)."""
    conn = frame.connections
    if conn is None or not model.n_springs:
        return model, None, ""
    n_lat = frame.n_lattice_nodes
    closed = np.ones((len(conn), 6), bool) if state is None else state.closed
    law = conn.law
    held = (law == Law.RIGID) | (((law == Law.CONTACT) | (law == Law.CONTACT_TIE)) & closed)
    merge = np.any(held[:, :3], axis=1)
    n = model.n_nodes
    target = np.arange(n)
    copies = n_lat + np.arange(len(conn))
    target[copies[merge]] = conn.node[merge]
    keep = np.ones(n, bool)
    keep[copies[merge]] = False
    new_index = np.cumsum(keep) - 1
    remap = new_index[target]
    el = remap[model.elements]
    sup = model.supports[keep]
    merged = model.replace(
        nodes=model.nodes[keep], elements=el, supports=sup, node_radius=model.node_radius[keep],
        node_mass=np.bincount(remap, weights=model.node_mass, minlength=int(keep.sum())),
        node_inertia=np.stack([np.bincount(remap, weights=model.node_inertia[:, i],
                                           minlength=int(keep.sum())) for i in range(3)], axis=1),
        spring_nodes=None, spring_stiffness=None)
    note = (f"parts' connections: {int(merge.sum())} merged into rigid nodes (Frame3DD has no"
            f" contacts or releases: stiffer than as built), {int((~merge).sum())} left apart"
            f" (holding nothing)")
    return merged, remap, note
