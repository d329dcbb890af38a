"""Frame3DD's frame-element internal forces: the peak-force section of the ``.out`` and the
internal-force files (``<out>.if01``, ``<out>.if02``, ... one per load case).

When the ``.3dd`` asks for them (the ``dx`` increment after ``exagg_static`` and ``scale`` is
> 0; Frame3DD's -1 skips them), Frame3DD samples every element at stations ``x = 0, dx, 2 dx,
..., L`` from node N1 (``nx = floor(L / dx)`` increments, at least 1; the last one runs to the
node-to-node length ``L`` and is between ``dx`` and ``2 dx`` long) and, in local axes:

* starts at node N1 from the element end forces ``Q`` (the forces the nodes apply to the ends):
  ``Nx = -Q1`` (tension positive), ``Vy = -Q2``, ``Vz = -Q3``, ``Tx = -Q4``, ``My = Q5``,
  ``Mz = -Q6``;
* integrates the distributed loads (self-weight ``rho A g`` turned to local axes, uniform loads,
  and trapezoidal loads evaluated at each station ``x`` with ``x1 < x <= x2``) by the trapezoidal
  rule into Nx, Vy, Vz (there is no distributed torque), and subtracts each interior point load
  shared between the two stations either side of it (as Frame3DD does, the share of station 0
  is dropped and the end correction below restores it);
* corrects the drift linearly so that the far end equals node N2's end forces
  (``F[i] -= (F[nx] - Q_end) i / nx``), integrates the shears into the moments
  (``dMy = -Vz dx``, ``dMz = -Vy dx``) and corrects those the same way;
* integrates the local displacements: ``Dx`` from ``Nx / (E A)``, the twist ``Rx`` from
  ``Tx / (G J)``, the slopes from ``Mz / (E Iz)`` and ``My / (E Iy)`` (plus ``V / (G As)`` with shear
  deformation) and ``Dy``, ``Dz`` from the slopes, each corrected to the nodes' displacements.

The peaks are the largest and smallest of each force over the stations. Frame3DD stores ``dx`` as
a 32-bit float and places station ``i`` at ``i * dx`` in 32-bit arithmetic: so does this module, so
that ``nx`` and the stations are Frame3DD's (``L / 0.1`` is 9.99999985 for ``L = 1``, ``nx = 9``).
Every other number is fabgen's float64.

All elements are computed together: elements are grouped by their number of stations (powers of
two), each group is one padded ``(elements, stations)`` array; the results are flat, per-station
arrays with element offsets.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: stations per padded block: bounds the working memory of one block to a few tens of MB
_BLOCK_STATIONS = 1 << 18

FORCE_NAMES = ("Nx", "Vy", "Vz", "Txx", "Myy", "Mzz")


@dataclass(frozen=True, slots=True, kw_only=True)
class InternalForces:
    """Internal forces and local displacements along every element, for one load case.

    offsets : (m + 1,) int64; element e's stations are ``offsets[e]:offsets[e + 1]`` (nx + 1 of them)
    x : (T,) [length] distance of each station from node N1
    forces : (T, 6) [force, force·length] Nx Vy Vz Tx My Mz, local axes (Nx > 0 is tension; Frame3DD's
        signs: My > 0 is positive x-z curvature, Mz > 0 positive x-y curvature)
    displacements : (T, 4) [length, rad] Dx Dy Dz (local translations) and Rx (twist)
    peak_max, peak_min : (m, 6) the largest and smallest forces along each element
    displacement_max, displacement_min : (m, 4) the same for the displacements
    """

    offsets: np.ndarray
    x: np.ndarray
    forces: np.ndarray
    displacements: np.ndarray
    peak_max: np.ndarray
    peak_min: np.ndarray
    displacement_max: np.ndarray
    displacement_min: np.ndarray


def wanted(dx: float) -> bool:
    """Whether a ``.3dd``'s ``dx`` asks for internal forces (Frame3DD: -1 skips them; Frame3DD
    refuses other values <= 0, fabgen skips those too)."""
    return bool(np.isfinite(dx) and dx > 0)


def station_counts(lengths: np.ndarray, dx: float) -> np.ndarray:
    """Increments per element, Frame3DD's ``nx = max(floor(L / dx), 1)`` with dx as a 32-bit float.

    lengths : (m,) [length] node-to-node lengths; returns (m,) int64
    """
    dx64 = float(np.float32(dx))
    with np.errstate(over="ignore", invalid="ignore"):
        nx = np.floor(np.asarray(lengths, dtype=np.float64) / dx64)
    return np.maximum(np.nan_to_num(nx, nan=1.0, posinf=2**40), 1).astype(np.int64)


def _groups(nx: np.ndarray):
    """Element index arrays of similar station counts, each at most _BLOCK_STATIONS padded stations."""
    bucket = np.floor(np.log2(nx + 1)).astype(np.int64)
    order = np.lexsort((nx, bucket))
    cuts = np.flatnonzero(np.diff(bucket[order])) + 1
    for part in np.split(order, cuts):
        width = int(nx[part].max()) + 1
        per = max(1, _BLOCK_STATIONS // width)
        for start in range(0, part.size, per):
            yield part[start:start + per], width


def _rows_of(load_elements: np.ndarray, members: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """The load rows on elements of this group and their row in the group (both (k,) int)."""
    where = np.full(m, -1, dtype=np.int64)
    where[members] = np.arange(members.size)
    pos = where[load_elements] if load_elements.size else np.zeros(0, np.int64)
    rows = np.flatnonzero(pos >= 0)
    return rows, pos[rows]


def _integrate(start: np.ndarray, rate: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Trapezoidal running integral: ``f[0] = start``, ``f[i] = f[i-1] + (rate[i-1] + rate[i]) / 2 step[i]``.

    start : (k, ...) ; rate : (k, S, ...) ; step : (k, S) with step[:, 0] unused; returns (k, S, ...)
    """
    inc = 0.5 * (rate[:, 1:] + rate[:, :-1]) * step[:, 1:].reshape(step.shape[0], -1, *([1] * (rate.ndim - 2)))
    out = np.empty_like(rate)
    out[:, 0] = start
    out[:, 1:] = start[:, None] + np.cumsum(inc, axis=1)
    return out


def _correct(f: np.ndarray, end: np.ndarray, frac: np.ndarray, nx: np.ndarray) -> np.ndarray:
    """Frame3DD's linear drift correction ``f[i] -= (f[nx] - end) * i / nx`` so that f[nx] = end.

    f : (k, S, c) ; end : (k, c) ; frac : (k, S) the factor i (i <= nx) ; nx : (k,)
    """
    last = np.take_along_axis(f, nx[:, None, None].repeat(f.shape[2], axis=2), axis=1)[:, 0]
    return f - (last - end)[:, None, :] * frac[..., None] / nx[:, None, None]


def internal_forces(model, case, result, dx: float, rot: np.ndarray | None = None) -> InternalForces:
    """Frame3DD's internal forces and local displacements of one load case (see the module docstring).

    model : :class:`~fabgen.solver.FrameModel`; case : its :class:`~fabgen.solver.LoadCase`;
    result : the case's :class:`~fabgen.solver.StaticResult` (element_end_forces, displacements);
    dx : [length] the ``.3dd``'s increment (> 0); rot : (m, 3, 3) local axes (computed if None)
    """
    from fabgen.solver import elements as el

    m = model.n_elements
    rot = el.local_axes(model) if rot is None else rot
    lengths = model.lengths
    nx_all = station_counts(lengths, dx)
    dx32 = np.float32(dx)
    dx64 = float(dx32)
    q_all = np.asarray(result.element_end_forces, dtype=np.float64)
    d_all = np.asarray(result.displacements, dtype=np.float64)
    # distributed load per element, local axes: self-weight plus the uniform loads (Frame3DD adds
    # the uniform load over the whole element, its fixed-end forces use Le)
    w_const = (model.density * model.area)[:, None] * np.einsum("mij,j->mi", rot, np.asarray(case.gravity))
    if case.uniform_elements.size:
        np.add.at(w_const, case.uniform_elements, case.uniform_loads)

    offsets = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(nx_all + 1, out=offsets[1:])
    total = int(offsets[-1])
    x_flat = np.empty(total)
    f_flat = np.empty((total, 6))
    u_flat = np.empty((total, 4))
    ea, gj = model.youngs_modulus * model.area, model.shear_modulus * model.torsion_j
    eiy, eiz = model.youngs_modulus * model.inertia_y, model.youngs_modulus * model.inertia_z
    with np.errstate(divide="ignore", invalid="ignore"):
        gasy = 1.0 / (model.shear_modulus * model.shear_area_y)
        gasz = 1.0 / (model.shear_modulus * model.shear_area_z)

    for members, width in _groups(nx_all):
        k = members.size
        nx = nx_all[members]
        length = lengths[members]
        i = np.arange(width)[None, :]
        inside = i <= nx[:, None]
        frac = np.where(inside, i, nx[:, None]).astype(np.float64)  # i, held at nx past the end
        x = (np.arange(width, dtype=np.float32) * dx32).astype(np.float64)[None, :].repeat(k, axis=0)
        x = np.where(i < nx[:, None], x, length[:, None])
        before_last = ((nx - 1).astype(np.float32) * dx32).astype(np.float64)  # x[nx - 1]
        step = np.where(i < nx[:, None], dx64, 0.0)  # Frame3DD integrates with dx, not x[i] - x[i-1]
        step = np.where(i == nx[:, None], (length - before_last)[:, None], step)
        step[:, 0] = 0.0

        # distributed loads at each station: the constant part everywhere, trapezoidal loads at
        # stations 1..nx only (Frame3DD starts the first increment from the constant part)
        w = np.repeat(w_const[members][:, None, :], width, axis=1)
        rows, pos = _rows_of(case.trapezoid_elements, members, m)
        if rows.size:
            xs = x[pos]  # (r, S)
            tr = case.trapezoid_loads[rows]  # (r, 3, 4): x1 x2 w1 w2 per local axis
            x1, x2, w1, w2 = (tr[:, :, c][:, None, :] for c in range(4))
            with np.errstate(divide="ignore", invalid="ignore"):
                val = w1 + (w2 - w1) * (xs[..., None] - x1) / (x2 - x1)
            on = (xs[..., None] > x1) & (xs[..., None] <= x2)
            on[:, 0] = False
            np.add.at(w, pos, np.where(on, val, 0.0))

        # interior point loads, shared between the stations either side (Frame3DD's weights)
        point = np.zeros((k, width, 3))
        rows, pos = _rows_of(case.point_elements, members, m)
        if rows.size:
            xs = x[pos]
            p = case.point_loads[rows]
            xp = p[:, 3][:, None]
            ahead = (xs <= xp) & (xp < xs + dx64)
            behind = (xs - dx64 <= xp) & (xp < xs)
            share = np.where(ahead, 0.5 * (1.0 - (xp - xs) / dx64), 0.0)
            share += np.where(behind, 0.5 * (1.0 - (xs - dx64 - xp) / dx64), 0.0)
            share[:, 0] = 0.0
            share[~inside[pos]] = 0.0
            np.add.at(point, pos, share[..., None] * p[:, None, :3])

        q = q_all[members]
        # Nx, Vy, Vz, Tx: loads integrated (no distributed torque), point loads subtracted at the
        # station they reach, then the far end set to node N2's end forces
        rate = -np.concatenate([w, np.zeros((k, width, 1))], axis=2)
        nvt = _integrate(-q[:, 0:4], rate, step)
        nvt[:, :, :3] -= np.cumsum(point, axis=1)
        nvt = _correct(nvt, q[:, 6:10], frac, nx)
        # My, Mz from the shears, far end -Q11 and Q12
        mom = _integrate(np.stack([q[:, 4], -q[:, 5]], axis=1), -nvt[:, :, [2, 1]], step)
        mom = _correct(mom, np.stack([-q[:, 10], q[:, 11]], axis=1), frac, nx)

        # local end displacements (translations, rotations) at N1 and N2
        n1, n2 = model.elements[members, 0], model.elements[members, 1]
        r = rot[members]
        u = [np.einsum("kij,kj->ki", r, d_all[n, s:s + 3]) for n in (n1, n2) for s in (0, 3)]
        (u1, u2, u3), (u4, u5, u6), (u7, u8, u9), (u10, u11, u12) = ([a[:, c] for c in range(3)] for a in u)
        axial = _integrate(u1[:, None], (nvt[:, :, 0] / ea[members][:, None])[..., None], step)
        axial = _correct(axial, u7[:, None], frac, nx)[..., 0]
        twist = _integrate(u4[:, None], (nvt[:, :, 3] / gj[members][:, None])[..., None], step)
        twist = _correct(twist, u10[:, None], frac, nx)[..., 0]
        curv = np.stack([mom[:, :, 1] / eiz[members][:, None], mom[:, :, 0] / eiy[members][:, None]], axis=2)
        slope = _integrate(np.stack([u6, -u5], axis=1), curv, step)
        slope = _correct(slope, np.stack([u12, -u11], axis=1), frac, nx)
        if model.shear_deformation:
            slope = slope + nvt[:, :, 1:3] * np.stack([gasy[members], gasz[members]], axis=1)[:, None, :]
        trans = _integrate(np.stack([u2, u3], axis=1), slope, step)
        trans = _correct(trans, np.stack([u8, u9], axis=1), frac, nx)

        flat = (offsets[members][:, None] + i)[inside]
        x_flat[flat] = x[inside]
        f_flat[flat] = np.concatenate([nvt, mom], axis=2)[inside]
        u_flat[flat] = np.stack([axial, trans[:, :, 0], trans[:, :, 1], twist], axis=2)[inside]

    first = offsets[:-1]
    for a in (x_flat, f_flat, u_flat, offsets):
        a.setflags(write=False)
    peaks = [np.maximum.reduceat(f_flat, first, axis=0), np.minimum.reduceat(f_flat, first, axis=0),
             np.maximum.reduceat(u_flat, first, axis=0), np.minimum.reduceat(u_flat, first, axis=0)]
    for a in peaks:
        a.setflags(write=False)
    return InternalForces(offsets=offsets, x=x_flat, forces=f_flat, displacements=u_flat, peak_max=peaks[0],
                          peak_min=peaks[1], displacement_max=peaks[2], displacement_min=peaks[3])  # fmt: skip


# ----------------------------------------------------------------------------------------------
# text


def peak_section(forces: InternalForces, full_precision: bool) -> list[str]:
    """The ``.out`` lines of Frame3DD's peak-force section for one load case (after the RMS error
    line; Frame3DD's header, with its stray ``",``). Frame3DD prints ``%10.3f``; full precision
    ``%24.16e`` in the same places."""
    lines = ["", 'P E A K   F R A M E   E L E M E N T   I N T E R N A L   F O R C E S(local)", ',
             "  Elmnt   .         Nx          Vy         Vz        Txx        Myy        Mzz"]  # fmt: skip
    if full_precision:
        row = " %5d   %s  %24.16e  %24.16e %24.16e %24.16e %24.16e %24.16e"
    else:
        row = " %5d   %s  %10.3f  %10.3f %10.3f %10.3f %10.3f %10.3f"
    for e in range(forces.peak_max.shape[0]):
        lines.append(row % (e + 1, "max", *forces.peak_max[e]))
        lines.append(row % (e + 1, "min", *forces.peak_min[e]))
    return lines


def internal_force_path(out_path: str | Path, load_case: int) -> Path:
    """Frame3DD's internal-force file of 1-based ``load_case`` beside the ``.out``: the name up to
    its last ``.`` (all of it when there is none) plus ``.if01``, ``.if02``, ..."""
    p = Path(out_path)
    stem = p.name[: p.name.rfind(".")] if "." in p.name.lstrip(".") else p.name
    return p.with_name(f"{stem}.if{load_case:02d}")


def format_internal_force_file(model, forces: InternalForces, *, title: str, name: str, load_case: int,
                               n_cases: int, full_precision: bool) -> str:  # fmt: skip
    """The text of Frame3DD's internal-force file of one load case (``write_internal_forces``):
    a header, then per element a ``# @`` line (element, nodes, their coordinates, the number of
    stations), the maxima and minima, and one row per station of x, Nx, Vy, Vz, Tx, My, Mz, Dx,
    Dy, Dz, Rx, tab-separated; two blank lines between elements (gnuplot's ``index``). Frame3DD
    prints ``%14.6e``; full precision ``%24.16e``. Frame3DD's fourth line is the time of the run;
    fabgen writes who wrote the file there, so the same input gives the same file."""
    from fabgen import __version__
    from fabgen.io.frame3dd_out import FRAME3DD_VERSION

    v = "%24.16e" if full_precision else "%14.6e"
    lines = [
        f"# FRAME3DD ANALYSIS RESULTS  http://frame3dd.sf.net/ VERSION {FRAME3DD_VERSION} ",
        f"# {title}",
        f"# {name}",
        f"# written by fabgen {__version__} (no Frame3DD code was run)",
        f"# L O A D  C A S E   {load_case}  of   {n_cases} ",
        "# F R A M E   E L E M E N T   I N T E R N A L   F O R C E S (local)",
        "# F R A M E   E L E M E N T   T R A N S V E R S E   D I S P L A C E M E N T S (local)",
        "",
    ]
    at = "# @\t%5d\t%5d\t%5d" + f"\t{v}" * 6 + "\t%5d"
    peak = "\t".join([v] * 10)
    row = "\t".join([v] * 11)
    table = np.concatenate([forces.x[:, None], forces.forces, forces.displacements], axis=1)
    off = forces.offsets
    for e in range(model.n_elements):
        n1, n2 = model.elements[e]
        lines.append("#\tElmnt\tN1\tN2        \tX1        \tY1        \tZ1        \tX2        \tY2        \tZ2\tnx")
        lines.append(at % (e + 1, n1 + 1, n2 + 1, *model.nodes[n1], *model.nodes[n2], off[e + 1] - off[e]))
        lines.append("#                \tNx        \tVy        \tVz        \tTx        \tMy        \tMz        "
                     "\tDx        \tDy        \tDz         \tRx\t*")  # fmt: skip
        lines.append("# MAXIMUM\t" + peak % (*forces.peak_max[e], *forces.displacement_max[e]))
        lines.append("# MINIMUM\t" + peak % (*forces.peak_min[e], *forces.displacement_min[e]))
        lines.append("#.x                \tNx        \tVy        \tVz        \tTx       \tMy        \tMz        "
                     "\tDx        \tDy        \tDz        \tRx\t~")  # fmt: skip
        lines.extend(row % tuple(r) for r in table[off[e]:off[e + 1]])
        lines += ["#---------------------------------------", "", ""]
    return "\n".join(lines) + "\n"


def parse_internal_force_file(text: str) -> list[np.ndarray]:
    """The station tables of an internal-force file (Frame3DD's or fabgen's): one (nx + 1, 11)
    array per element, columns x Nx Vy Vz Tx My Mz Dx Dy Dz Rx."""
    tables: list[list[list[float]]] = []
    for line in text.splitlines():
        if line.startswith("# @"):
            tables.append([])
        elif line.strip() and not line.startswith("#") and tables:
            tables[-1].append([float(t) for t in line.split()])
    return [np.array(t, dtype=np.float64).reshape(-1, 11) for t in tables]
