"""Write and read Frame3DD's plain-text output format (the ``.out`` file Frame3DD 20140514+ writes).

:func:`format_out` lays out fabgen's results in the sections, row order and columns of
Frame3DD's ``write_input_data``, ``write_static_results`` and ``write_modal_results``, so that a
script that reads Frame3DD's ``.out`` reads fabgen's:

* the input echo (node data and restraints, element data, each load case's counts, nodal plus
  equivalent nodal loads, uniform, trapezoidal, point and temperature loads, prescribed
  displacements) in Frame3DD's own formats (``%14.6f`` coordinates, ``%6.1f`` areas, ...; but see
  *Precision*);
* per load case: node displacements (nodes with any non-zero displacement), element end forces
  (two rows per element, local axes, ``c``/``t`` after the axial force), reactions (restrained
  nodes), the RMS relative equilibrium error and, when the input's ``dx`` is > 0, the peak
  internal forces along each element (:mod:`fabgen.io.frame3dd_internal`);
* the modal results: total and structural mass, the diagonal of the mass matrix (restrained DOFs
  show the trace of the free-DOF mass, as Frame3DD writes), the frequencies and periods, the
  participation factors, the mass-normalised mode shapes and the Sturm check line.

**Precision.** With ``full_precision=True`` (``fabgen solve --out``) every *result* number is
written with 17 significant digits (``%24.16e``) where Frame3DD prints fixed point: displacements
(Frame3DD ``%11.6f``), end forces (``%10.3f``), reactions (``%11.3f``), peak internal forces
(``%10.3f``), frequencies and periods (``%f``), the equilibrium error, masses and mode shapes; and
Frame3DD's "0.0" for ``|D| < 1e-8`` and ``|Q| < 1e-4`` is not applied. Whitespace-separated readers
see the same columns; fixed-column readers need ``full_precision=False`` (``--frame3dd-digits``),
which prints Frame3DD's own formats digit for digit. The input echo uses Frame3DD's formats in
both modes (the ``.3dd`` holds the full values), except that with ``full_precision=True`` a
non-zero input value the fixed format would print as 0 or without a single significant digit
(``|v| < 10^-decimals``: an SI node radius 0.0005 m that ``%8.3f`` shows as ``0.001``, an area
2.3e-6 m^2 that ``%6.1f`` shows as ``0.0``) is printed ``%.3e``.

Not written here: the internal-force files (``.if01`` ...; :mod:`fabgen.io.frame3dd_internal`
formats them, ``fabgen solve`` writes them beside the ``.out``), the matrix condensation results
and the plot files (``.plt``, the mesh and mode-shape data for Frame3DD's gnuplot scripts).
Frame3DD's "M A T R I X  I T E R A T I O N S" line holds 0: fabgen's eigen-solvers (dense LAPACK,
shift-invert Lanczos) do not iterate a subspace.

:func:`parse_out` reads either file (Frame3DD's or fabgen's) into plain arrays.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fabgen.errors import InputFileError

FRAME3DD_VERSION = "20140514+"
_RULE = "_" * 80


# ----------------------------------------------------------------------------------------------
# writing


def _cells(values, fmt: str) -> np.ndarray:
    """Object array of ``values``' shape: ``fmt % v`` for each value (one C loop of ``%``)."""
    v = np.asarray(values)
    return np.array(list(map(fmt.__mod__, v.ravel().tolist())), dtype=object).reshape(v.shape)


def _distinct_cells(values, fmt: str) -> np.ndarray:
    """:func:`_cells` formatting each distinct value (bit pattern) once: for the input echo,
    where a lattice repeats its few section properties over every element."""
    v = np.ascontiguousarray(values, dtype=np.float64)
    distinct, where = np.unique(v.view(np.int64).ravel(), return_inverse=True)
    return _cells(distinct.view(np.float64), fmt)[where].reshape(v.shape)


def _lines_of(*columns) -> list[str]:
    """One line per row of the (n, k) cells of ``columns`` side by side, joined as they are."""
    return list(map("".join, np.concatenate(columns, axis=1).tolist()))


def _ids(ids, fmt: str) -> np.ndarray:
    """(n, 1) cells of ``fmt % id`` (ids as Python ints)."""
    return _cells(np.asarray(ids, dtype=np.int64), fmt).reshape(-1, 1)


def _where(mask: np.ndarray, text: str, cells: np.ndarray) -> np.ndarray:
    """``cells`` with ``text`` where ``mask``."""
    out = cells.copy()
    out[mask] = text
    return out


class _Numbers:
    """Result formats, cell by cell of an array: Frame3DD's fixed point, or 17 significant digits."""

    def __init__(self, full: bool):
        self.full = full

    def disp(self, v: np.ndarray) -> np.ndarray:
        if self.full:
            return _cells(v, " %24.16e")
        return _where(np.abs(v) < 1e-8, "    0.0     ", _cells(v, " %11.6f"))

    def force(self, v: np.ndarray) -> np.ndarray:
        if self.full:
            return _cells(v, " %24.16e")
        return _where(np.abs(v) < 1e-4, "      0.0  ", _cells(v, " %10.3f"))

    def axial(self, v: np.ndarray, first_end: bool) -> np.ndarray:
        """(n, 1) cells: the axial force and ``c`` (compression) or ``t`` (tension), as Frame3DD
        marks each end (the second end's letter swapped)."""
        v = np.asarray(v, dtype=np.float64)
        if self.full:
            text, tol, none = _cells(v, " %24.16e"), 0.0, " "
            compression, tension = v > tol, v < -tol
        else:
            text, none = _where(np.abs(v) < 1e-4, "      0.0   ", _cells(v, " %10.3f")), ""
            compression, tension = v >= 1e-4, v <= -1e-4
        if not first_end:
            compression, tension = tension, compression
        sign = np.where(compression, "c", np.where(tension, "t", none)).astype(object)
        return (text + sign).reshape(-1, 1)

    def reaction(self, v: np.ndarray, restrained: np.ndarray) -> np.ndarray:
        """Cells of the reactions, a zero where the DOF is free."""
        if self.full:
            return _cells(np.where(restrained, v, 0.0), " %24.16e")
        return _where(~restrained, "       0.0  ", _cells(v, " %11.3f"))

    def small(self, v: np.ndarray, width: int, prec: int) -> np.ndarray:
        return _cells(v, " %24.16e" if self.full else f" %{width}.{prec}e")

    def freq(self, v: float) -> str:
        return f"{v:.16e}" if self.full else f"{v:f}"


class _Echo:
    """Input-echo formats: Frame3DD's fixed point; with ``keep_small`` a non-zero value that the
    fixed format would print as 0 or without one significant digit (|v| < 10^-decimals: an SI
    radius 0.0005 as ``0.001``, an area 2.3e-6 m^2 as ``0.0``) is printed ``%.3e`` instead."""

    def __init__(self, keep_small: bool):
        self.keep_small = keep_small

    def __call__(self, v: float, width: int, decimals: int) -> str:
        return str(self.cells(np.array([v]), width, decimals, sep="")[0])

    def cells(self, values, width: int, decimals: int, sep: str = " ") -> np.ndarray:
        """Cells of an array of input values, each after ``sep``."""
        v = np.asarray(values, dtype=np.float64)
        out = _distinct_cells(v, f"{sep}%{width}.{decimals}f")
        if self.keep_small:
            small = (v != 0.0) & (np.abs(v) < 10.0**-decimals)
            if small.any():
                out[small] = _cells(v[small], f"{sep}%{width}.3e")
        return out


def _echo_input(out: list[str], inp, n_restrained: int, nodal_mech: list[np.ndarray], fx: _Echo) -> None:
    model, cases = inp.model, inp.cases
    f32 = lambda a: np.asarray(a, dtype=np.float64).astype(np.float32).astype(np.float64)  # noqa: E731
    out.append(f"{model.n_nodes:5d} NODES          {n_restrained:5d} FIXED NODES    "
               f"{model.n_elements:5d} FRAME ELEMENTS {len(cases):3d} LOAD CASES   ")  # fmt: skip
    out.append(_RULE)
    out.append("N O D E   D A T A                                           R E S T R A I N T S")
    out.append("  Node       X              Y              Z         radius  Fx Fy Fz Mx My Mz")
    n, m = model.n_nodes, model.n_elements
    flags = _cells(model.supports.astype(np.int64), " %2d")
    flags[:, 0] = " " + flags[:, 0]
    out += _lines_of(_ids(np.arange(1, n + 1), "%5d"), fx.cells(model.nodes, 14, 6),
                 fx.cells(f32(model.node_radius)[:, None], 8, 3), flags)
    out.append("F R A M E   E L E M E N T   D A T A\t\t\t\t\t(local)")
    out.append("  Elmnt  J1    J2     Ax   Asy   Asz    Jxx     Iyy     Izz       E       G roll  density")
    props = [f32(getattr(model, name)) for name in ("area", "shear_area_y", "shear_area_z", "torsion_j",
                                                    "inertia_y", "inertia_z", "youngs_modulus", "shear_modulus")]
    widths = ((6, 1), (5, 1), (5, 1), (6, 1), (7, 1), (7, 1), (8, 1), (7, 1))
    out += _lines_of(_ids(np.arange(1, m + 1), "%5d"), _cells(model.elements + 1, " %5d"),
                 *(fx.cells(p[:, None], w, d) for p, (w, d) in zip(props, widths)),
                 fx.cells(np.degrees(model.roll_rad)[:, None], 3, 0),
                 _distinct_cells(f32(model.density)[:, None], " %8.2e"))
    out.append(f"  {'Include' if model.shear_deformation else 'Neglect'} shear deformations.")
    out.append(f"  {'Include' if model.geometric_stiffness else 'Neglect'} geometric stiffness.")
    for lc, case in enumerate(cases):
        out += ["", f"L O A D   C A S E   {lc + 1}   O F   {len(cases)}  ... ", ""]
        gs = [" 0.0 " if v == 0 else f" {fx(v, 0, 3)} " for v in case.gravity]
        out.append(f"   Gravity X = {gs[0]}   Gravity Y = {gs[1]}   Gravity Z = {gs[2]}")
        n_f = int(np.count_nonzero(np.any(case.nodal != 0, axis=1))) if case.nodal is not None else 0
        n_d = int(np.count_nonzero(np.any(case.prescribed != 0, axis=1))) if case.prescribed is not None else 0
        n_u, n_w = case.uniform_elements.size, case.trapezoid_elements.size
        n_p, n_t = case.point_elements.size, case.temperature_elements.size
        out += [f" {n_f:3d} concentrated loads", f" {n_u:3d} uniformly distributed loads",
                f" {n_w:3d} trapezoidally distributed loads", f" {n_p:3d} concentrated point loads",
                f" {n_t:3d} temperature loads", f" {n_d:3d} prescribed displacements"]  # fmt: skip
        if n_f or n_u or n_w or n_p or n_t:
            out.append(" N O D A L   L O A D S  +  E Q U I V A L E N T   N O D A L   L O A D S  (global)")
            out.append("  Node        Fx          Fy          Fz          Mxx         Myy         Mzz")
            fm = nodal_mech[lc]
            loaded = np.flatnonzero(np.any(fm != 0, axis=1))
            out += _lines_of(_ids(loaded + 1, " %5d"), fx.cells(fm[loaded], 11, 3))
        if n_u:
            out.append(" U N I F O R M   L O A D S\t\t\t\t\t\t(local)")
            out.append("  Elmnt       Ux               Uy               Uz")
            out += _lines_of(_ids(case.uniform_elements + 1, " %5d"), fx.cells(f32(case.uniform_loads), 16, 8))
        if n_w:
            out.append(" T R A P E Z O I D A L   L O A D S\t\t\t\t\t(local)")
            out.append("  Elmnt       x1               x2               W1               W2")
            axis = np.tile(np.array(["  (x)", "  (y)", "  (z)"], dtype=object), n_w).reshape(-1, 1)
            out += _lines_of(_ids(np.repeat(case.trapezoid_elements + 1, 3), " %5d"),
                         fx.cells(f32(case.trapezoid_loads).reshape(-1, 4), 16, 8), axis)
        if n_p:
            out.append(" C O N C E N T R A T E D   P O I N T   L O A D S\t\t\t\t(local)")
            out.append("  Elmnt       Px          Py          Pz          x")
            out += _lines_of(_ids(case.point_elements + 1, " %5d"), fx.cells(f32(case.point_loads), 11, 3))
        if n_t:
            out.append(" T E M P E R A T U R E   C H A N G E S\t\t\t\t\t(local)")
            out.append("  Elmnt     coef      hy        hz        Ty+       Ty-       Tz+       Tz-")
            t = f32(case.temperature_loads)
            out += _lines_of(_ids(case.temperature_elements + 1, " %5d"), _cells(t[:, :1], " %9.2e"),
                         fx.cells(t[:, 1:], 9, 3))
        if n_d:
            out.append("")
            out.append(" P R E S C R I B E D   D I S P L A C E M E N T S                        (global)")
            out.append("  Node        Dx          Dy          Dz          Dxx         Dyy         Dzz")
            dp = f32(case.prescribed)
            moved = np.flatnonzero(np.any(dp != 0, axis=1))
            out += _lines_of(_ids(moved + 1, " %5d"), fx.cells(dp[moved], 11, 3))
    out += ["", "E L A S T I C   S T I F F N E S S   A N A L Y S I S   via  L D L'  decomposition", ""]


def _static(out: list[str], model, lc: int, n_cases: int, res, num: _Numbers) -> None:
    out += ["", f"L O A D   C A S E   {lc + 1}   O F   {n_cases}  ... ", ""]
    out.append("N O D E   D I S P L A C E M E N T S  \t\t\t\t\t(global)")
    out.append("  Node    X-dsp       Y-dsp       Z-dsp       X-rot       Y-rot       Z-rot")
    d = res.displacements
    moved = np.flatnonzero(np.abs(d).sum(axis=1) > 0)
    out += _lines_of(_ids(moved + 1, " %5d"), num.disp(d[moved]))
    out.append("F R A M E   E L E M E N T   E N D   F O R C E S\t\t\t\t(local)")
    out.append("  Elmnt  Node       Nx          Vy         Vz        Txx        Myy        Mzz")
    q = res.element_end_forces
    m = model.n_elements
    ends = [_lines_of(_ids(np.arange(1, m + 1), " %5d"), _ids(model.elements[:, end] + 1, "  %5d"),
                  num.axial(q[:, 6 * end], end == 0), num.force(q[:, 6 * end + 1: 6 * end + 6]))
            for end in (0, 1)]
    rows = [None] * (2 * m)
    rows[0::2], rows[1::2] = ends
    out += rows
    out.append("R E A C T I O N S\t\t\t\t\t\t\t(global)")
    out.append("  Node        Fx          Fy          Fz         Mxx         Myy         Mzz")
    fixed = np.flatnonzero(model.supports.any(axis=1))
    out += _lines_of(_ids(fixed + 1, " %5d"), num.reaction(res.reactions[fixed], model.supports[fixed]))
    err = f"{res.equilibrium_error:.16e}" if num.full else f"{res.equilibrium_error:9.3e}"
    out.append(f"R M S    R E L A T I V E    E Q U I L I B R I U M    E R R O R: {err}")


def _sturm_count(k_ff, m_ff, sigma: float) -> int | None:
    """Eigenvalues of (K, M) below ``sigma``: the negative pivots of K - sigma M (Sylvester's law
    of inertia), from a sparse LU without row pivoting; a dense LDL^T for small problems when the
    sparse one pivoted; None when neither applies."""
    import scipy.linalg as sla
    import scipy.sparse.linalg as spla

    a = (k_ff - sigma * m_ff).tocsc()
    n = a.shape[0]
    try:
        lu = spla.splu(a, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        if np.array_equal(lu.perm_r, lu.perm_c):
            return int(np.sum(lu.U.diagonal() < 0))
    except RuntimeError:
        pass
    if n > 1000:
        return None
    _l, d, _perm = sla.ldl(a.toarray(), lower=True)
    off = np.abs(np.diag(d, -1)) > 0  # 2x2 pivot blocks
    count, i = 0, 0
    while i < n:
        if i + 1 < n and off[i]:
            count += int(np.sum(np.linalg.eigvalsh(d[i:i + 2, i:i + 2]) < 0))
            i += 2
        else:
            count += int(d[i, i] < 0)
            i += 1
    return count


def _modal(out: list[str], inp, modal, axial_force, num: _Numbers) -> None:
    from fabgen.solver import elements as el
    from fabgen.solver.assemble import DofMap, assemble
    from fabgen.solver.modal import mass_matrix

    model = inp.model
    dofs = DofMap.of(model)
    rot = el.local_axes(model)
    m_ff = mass_matrix(model, dofs, rot, inp.modal.lumped)
    m_diag_free = m_ff.diagonal()
    diag = np.full(model.n_dof, m_diag_free.sum())  # Frame3DD: M[i][i] = trace M at restrained DOFs
    diag[dofs.free] = m_diag_free
    structural = float(np.sum(model.density * model.area * model.lengths))
    out += ["", "M O D A L   A N A L Y S I S   R E S U L T S"]
    if num.full:
        out.append(f"  Total Mass:  {modal.total_mass:.16e}     Structural Mass:  {structural:.16e} ")
    else:
        out.append(f"  Total Mass:  {modal.total_mass:e}     Structural Mass:  {structural:e} ")
    out.append("N O D A L   M A S S E S\t(diagonal of the mass matrix)\t\t\t(global)")
    out.append("  Node  X-mass      Y-mass      Z-mass      X-inrta     Y-inrta     Z-inrta")
    node_ids = _ids(np.arange(1, model.n_nodes + 1), " %5d")
    out += _lines_of(node_ids, num.small(diag.reshape(-1, 6), 11, 5))
    out.append("  Lump masses at nodes." if inp.modal.lumped else "  Use consistent mass matrix.")
    out.append("N A T U R A L   F R E Q U E N C I E S   & ")
    out.append("M A S S   N O R M A L I Z E D   M O D E   S H A P E S ")
    out.append(f" convergence tolerance: {inp.modal.tol:.3e} ")
    shapes = modal.mode_shapes.reshape(len(modal.frequencies_hz), -1)
    free_shapes = shapes[:, dofs.free]
    # participation factors phi^T M r for a unit ground translation r: the free DOFs and the supports
    # move together, so the free-to-support mass coupling M_fs counts (Frame3DD's msX, msY, msZ)
    kind = "lumped_mass" if inp.modal.lumped else "consistent_mass"
    _, m_sr = assemble(model, dofs, kind, rot=rot, reaction_rows=True)
    r_all = np.zeros((model.n_dof, 3))
    for a in range(3):
        r_all[dofs.equation[a::6], a] = 1.0
    coupled = m_ff @ r_all[: dofs.n_free] + m_sr[:, : dofs.n_free].T @ r_all[dofs.n_free:]
    participation = free_shapes @ coupled  # (k, 3)
    for k, f in enumerate(modal.frequencies_hz):
        period = 1.0 / f if f > 0 else float("inf")
        out.append(f"  MODE {k + 1:5d}:   f= {num.freq(f)} Hz,  T= {num.freq(period)} sec")
        for a, name in enumerate("XYZ"):
            val = f"{participation[k, a]:24.16e}" if num.full else f"{participation[k, a]:12.4e}"
            out.append(f"\t\t{name}- modal participation factor = {val} ")
        out.append("  Node    X-dsp       Y-dsp       Z-dsp       X-rot       Y-rot       Z-rot")
        out += _lines_of(node_ids, num.small(modal.mode_shapes[k], 11, 3))
    out.append("M A T R I X    I T E R A T I O N S: 0")
    n_modes = len(modal.frequencies_hz)
    f_last = float(modal.frequencies_hz[-1]) if n_modes else 0.0
    tol = inp.modal.tol
    fs = np.sqrt(4.0 * np.pi**2 * f_last**2 + tol) / (2.0 * np.pi)
    af = axial_force if (axial_force is not None and model.geometric_stiffness) else None
    k_ff, _ = assemble(model, dofs, "stiffness", rot=rot, axial_force=af, reaction_rows=False)
    count = _sturm_count(k_ff, m_ff, 4.0 * np.pi**2 * fs**2) if n_modes else 0
    if count is None:
        count = n_modes
    fs_text = f"{fs:.16e}" if num.full else f"{fs:f}"
    line = f"There are {count} modes below {fs_text} Hz."
    if count > n_modes:
        line += (f" ... {count - n_modes} modes were not found.\n Try increasing the number of modes in \n"
                 f" order to get the missing modes below {fs_text} Hz.")
    else:
        line += f" ... All {n_modes} modes were found."
    out.append(line)


def format_out(inp, results, modal=None, *, full_precision: bool = True, axial_force=None,
               source: str = "", internal=None) -> str:  # fmt: skip
    """The text of a Frame3DD ``.out`` file for ``inp`` (a :class:`~fabgen.io.frame3dd.Frame3DDInput`),
    its static results (one per load case) and an optional :class:`~fabgen.solver.ModalResult`.

    full_precision : results with 17 significant digits (see the module docstring) instead of
        Frame3DD's fixed-point formats; it also prints ``%.3e`` the input values that Frame3DD's
        fixed formats would lose (an SI node radius 0.0005, a section area 2.3e-6)
    axial_force : (m,) [force] the tension in the stiffness the modes used (for the Sturm check)
    internal : one :class:`~fabgen.io.frame3dd_internal.InternalForces` per load case, for the
        peak internal-force sections; computed here when None and the input's ``dx`` asks for them
    """
    from fabgen import __version__
    from fabgen.io import frame3dd_internal as fi
    from fabgen.solver import elements as el
    from fabgen.solver.loads import equivalent_loads, scatter_element_loads

    model = inp.model
    num = _Numbers(full_precision)
    rot = el.local_axes(model)
    if internal is None and fi.wanted(inp.output.dx):
        internal = [fi.internal_forces(model, c, r, inp.output.dx, rot) for c, r in zip(inp.cases, results)]
    nodal_mech = []
    for case in inp.cases:
        mech, _temp = equivalent_loads(model, case, rot)
        f = scatter_element_loads(model, mech).reshape(-1, 6)
        if case.nodal is not None:
            f = f + case.nodal
        nodal_mech.append(f)
    digits = "17 significant digits" if full_precision else "Frame3DD's own fixed-point digits"
    out = [
        _RULE,
        f"Frame3DD version: {FRAME3DD_VERSION} format, written by fabgen {__version__} ({digits})",
        "fabgen solve: Frame3DD's element formulation on a sparse solver; exact free-DOF modes",
        "Frame3DD is distributed in the hope that it will be useful but with no warranty.",
        "This file follows the layout of Frame3DD's .out; no Frame3DD code was run to write it.",
        _RULE,
        "",
        inp.title,
        f"input: {source}" if source else "input: (not named)",
        _RULE,
        "In 2D problems the Y-axis is vertical.  In 3D problems the Z-axis is vertical.",
        _RULE,
    ]
    n_restrained = int(np.count_nonzero(model.supports.any(axis=1)))
    _echo_input(out, inp, n_restrained, nodal_mech, _Echo(keep_small=full_precision))
    for lc, res in enumerate(results):
        _static(out, model, lc, len(results), res, num)
        if internal is not None:
            out += fi.peak_section(internal[lc], full_precision)
    if modal is not None:
        _modal(out, inp, modal, axial_force, num)
    out.append("\f")  # Frame3DD ends its .out with a form feed line
    return "\n".join(out) + "\n"


def write_out(path: str | Path, inp, results, modal=None, **kw) -> None:
    """Write :func:`format_out` to ``path``."""
    Path(path).write_text(format_out(inp, results, modal, **kw), encoding="utf-8")


# ----------------------------------------------------------------------------------------------
# reading


@dataclass(frozen=True, slots=True, kw_only=True)
class OutLoadCase:
    """One load case of a ``.out`` file.

    displacements : (n, 6) global Dx Dy Dz Rx Ry Rz; nodes the file does not list are 0
    end_forces : (m, 12) local Nx Vy Vz Txx Myy Mzz at node 1, then at node 2 (the printed values)
    end_nodes : (m, 2) int, the 1-based node of each printed end
    reactions : (k, 7) rows of 1-based node id and Fx Fy Fz Mxx Myy Mzz (restrained nodes)
    rms_equilibrium_error : the printed RMS relative equilibrium error
    peak_max, peak_min : (m, 6) the peak internal forces Nx Vy Vz Txx Myy Mzz along each element
        (local), or None where the file has no peak-force section (``dx`` = -1)
    """

    displacements: np.ndarray
    end_forces: np.ndarray
    end_nodes: np.ndarray
    reactions: np.ndarray
    rms_equilibrium_error: float
    peak_max: np.ndarray | None = None
    peak_min: np.ndarray | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class OutModal:
    """The modal section: masses, frequencies [Hz], periods [s], participation (k, 3), shapes (k, n, 6)."""

    total_mass: float
    structural_mass: float
    nodal_masses: np.ndarray
    frequencies_hz: np.ndarray
    periods_s: np.ndarray
    participation: np.ndarray
    mode_shapes: np.ndarray
    sturm_check: str


@dataclass(frozen=True, slots=True, kw_only=True)
class Frame3DDOutput:
    """A parsed ``.out`` file (Frame3DD's or fabgen's)."""

    title: str
    n_nodes: int
    n_elements: int
    n_load_cases: int
    load_cases: list[OutLoadCase] = field(default_factory=list)
    modal: OutModal | None = None


_COUNTS = re.compile(r"^\s*(\d+)\s+NODES\s+(\d+)\s+FIXED NODES\s+(\d+)\s+FRAME ELEMENTS\s+(\d+)\s+LOAD CASES")
_MODE = re.compile(r"^\s*MODE\s+(\d+):\s+f=\s*(\S+)\s+Hz,\s+T=\s*(\S+)\s+sec")


def _floats(tokens: list[str], source: str, lineno: int) -> list[float]:
    try:
        return [float(t.rstrip("ct")) for t in tokens]
    except ValueError:
        raise InputFileError(f"{source}: line {lineno}: expected numbers, found {' '.join(tokens)!r}") from None


def _rows(lines: list[str], i: int, width: int, source: str) -> tuple[list[list[float]], int]:
    """Numeric rows of ``width`` tokens starting at line ``i`` (after a header); returns (rows, next i)."""
    rows = []
    while i < len(lines):
        tok = lines[i].split()
        if len(tok) != width or not tok[0].isdigit():
            break
        rows.append(_floats(tok, source, i + 1))
        i += 1
    return rows, i


def _peaks(lines: list[str], i: int, n_el: int, source: str) -> tuple[np.ndarray, np.ndarray, int]:
    """The rows ``elmnt max|min Nx Vy Vz Txx Myy Mzz`` from line ``i``: (max (m, 6), min (m, 6), next i)."""
    peak = {"max": np.zeros((n_el, 6)), "min": np.zeros((n_el, 6))}
    while i < len(lines):
        tok = lines[i].split()
        if len(tok) != 8 or not tok[0].isdigit() or tok[1] not in peak or not 1 <= int(tok[0]) <= n_el:
            break
        peak[tok[1]][int(tok[0]) - 1] = _floats(tok[2:], source, i + 1)
        i += 1
    return peak["max"], peak["min"], i


def parse_out(text: str, *, source: str = "<string>") -> Frame3DDOutput:
    """Parse the text of a Frame3DD ``.out`` file (or fabgen's, :func:`format_out`)."""
    lines = text.splitlines()
    counts = next((m for m in map(_COUNTS.match, lines) if m), None)
    if counts is None:
        raise InputFileError(f"{source}: not a Frame3DD output file (no 'NODES ... LOAD CASES' line)")
    n_nodes, _n_fixed, n_el, n_lc = (int(g) for g in counts.groups())
    blank = next((k for k, ln in enumerate(lines) if not ln.strip()), None)
    title = lines[blank + 1].strip() if blank is not None and blank + 1 < len(lines) else ""
    start = next((k for k, ln in enumerate(lines) if ln.startswith(("E L A S T I C", "D A T A   C H E C K"))), None)
    if start is None:
        raise InputFileError(f"{source}: no 'E L A S T I C   S T I F F N E S S   A N A L Y S I S' line")
    cases: list[OutLoadCase] = []
    modal = None
    cur: dict = {}

    def finish():
        if cur:
            cases.append(OutLoadCase(**cur))
            cur.clear()

    i = start + 1
    while i < len(lines):
        ln = lines[i]
        if ln.startswith("L O A D   C A S E"):
            finish()
            cur.update(displacements=np.zeros((n_nodes, 6)), end_forces=np.zeros((n_el, 12)),
                       end_nodes=np.zeros((n_el, 2), np.int64), reactions=np.zeros((0, 7)),
                       rms_equilibrium_error=float("nan"))  # fmt: skip
            i += 1
        elif ln.startswith("N O D E   D I S P L A C E M E N T S"):
            rows, i = _rows(lines, i + 2, 7, source)
            for r in rows:
                cur["displacements"][int(r[0]) - 1] = r[1:]
        elif ln.startswith("F R A M E   E L E M E N T   E N D   F O R C E S"):
            rows, i = _rows(lines, i + 2, 8, source)
            for k, r in enumerate(rows):
                e, end = int(r[0]) - 1, k % 2
                cur["end_forces"][e, 6 * end: 6 * end + 6] = r[2:]
                cur["end_nodes"][e, end] = int(r[1])
        elif ln.startswith("R E A C T I O N S"):
            rows, i = _rows(lines, i + 2, 7, source)
            cur["reactions"] = np.array(rows, dtype=np.float64).reshape(-1, 7)
        elif ln.startswith("R M S    R E L A T I V E"):
            cur["rms_equilibrium_error"] = _floats([ln.rsplit(":", 1)[1].strip()], source, i + 1)[0]
            i += 1
        elif ln.startswith("P E A K   F R A M E   E L E M E N T   I N T E R N A L   F O R C E S"):
            cur["peak_max"], cur["peak_min"], i = _peaks(lines, i + 2, n_el, source)
        elif ln.startswith("M O D A L   A N A L Y S I S"):
            finish()
            modal = _parse_modal(lines, i + 1, n_nodes, source)
            break
        else:
            i += 1
    finish()
    return Frame3DDOutput(title=title, n_nodes=n_nodes, n_elements=n_el, n_load_cases=n_lc,
                          load_cases=cases, modal=modal)  # fmt: skip


def _parse_modal(lines: list[str], i: int, n_nodes: int, source: str) -> OutModal:
    m = re.search(r"Total Mass:\s*(\S+)\s+Structural Mass:\s*(\S+)", lines[i])
    if m is None:
        raise InputFileError(f"{source}: line {i + 1}: expected 'Total Mass: ... Structural Mass: ...'")
    total, structural = _floats(list(m.groups()), source, i + 1)
    i += 1
    masses = np.zeros((n_nodes, 6))
    freqs, periods, part, shapes = [], [], [], []
    sturm = ""
    while i < len(lines):
        ln = lines[i]
        mode = _MODE.match(ln)
        if ln.startswith("N O D A L   M A S S E S"):
            rows, i = _rows(lines, i + 2, 7, source)
            for r in rows:
                masses[int(r[0]) - 1] = r[1:]
            continue
        if mode:
            f, t = _floats([mode.group(2), mode.group(3)], source, i + 1)
            freqs.append(f)
            periods.append(t)
            pf = []
            for a in range(3):
                pf.append(_floats([lines[i + 1 + a].split("=")[1].strip()], source, i + 2 + a)[0])
            part.append(pf)
            rows, i = _rows(lines, i + 5, 7, source)
            shape = np.zeros((n_nodes, 6))
            for r in rows:
                shape[int(r[0]) - 1] = r[1:]
            shapes.append(shape)
            continue
        if ln.startswith("There are"):
            sturm = ln.strip()
        i += 1
    return OutModal(
        total_mass=total, structural_mass=structural, nodal_masses=masses,
        frequencies_hz=np.array(freqs), periods_s=np.array(periods),
        participation=np.array(part).reshape(-1, 3), mode_shapes=np.array(shapes).reshape(-1, n_nodes, 6),
        sturm_check=sturm,
    )  # fmt: skip


def read_out(path: str | Path) -> Frame3DDOutput:
    """Read a ``.out`` file (see :func:`parse_out`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read ({exc.strerror})") from None
    return parse_out(text, source=str(path))
