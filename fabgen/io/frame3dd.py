"""Read and write Frame3DD's plain-text ``.3dd`` input format.

The layout is Frame3DD's ``template.3dd``: a title line, then numbers read in order, section by
section; ``#`` starts a comment, commas, semicolons and double quotes are blanks, as in Frame3DD,
so that Frame3DD's spreadsheet input (``.csv``: the same rows, one number a cell, comments in
quoted cells) reads as well. Units are whatever the file uses (the solver is unit-agnostic). Node
and element ids in the file are 1-based; the model is 0-based.

``read_3dd(path)`` returns a :class:`Frame3DDInput` (model, cases, modal, title, output), which
also unpacks as a tuple. ``frame3dd_precision=True`` rounds the values Frame3DD stores as 32-bit
floats (section properties, moduli, roll, density, element loads, gravity, radii, masses) to
float32 first, for digit-for-digit comparisons with Frame3DD's output.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from fabgen.errors import InputFileError, ModelError
from fabgen.solver.loads import LoadCase
from fabgen.solver.model import FrameModel


@dataclass(frozen=True, slots=True, kw_only=True)
class ModalSettings:
    """The modal block of a ``.3dd`` file.

    n_modes : modes wanted (0 = no modal analysis); method : 1 subspace-Jacobi, 2 Stodola
    lumped : lumped mass matrix instead of consistent; tol : convergence tolerance (also the
        geometric-stiffness iteration tolerance); shift : [rad²/s²] shift for unrestrained structures
    animate, pan, exaggeration : plotting data (kept for writing back)
    condensation_method : 0 none, 1 static, 2 Guyan, 3 dynamic; condensed : (k, 7) int rows
        (node, 6 flags); matched_modes : modes matched by dynamic condensation
    """

    n_modes: int = 0
    method: int = 1
    lumped: bool = False
    tol: float = 1e-9
    shift: float = 0.0
    exaggeration: float = 1.0
    animate: tuple[int, ...] = ()
    pan: float = 0.0
    condensation_method: int = 0
    condensed: tuple[tuple[int, ...], ...] = ()
    matched_modes: tuple[int, ...] = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class OutputSettings:
    """Plot/output numbers of the static block: exaggeration, zoom scale, dx (-1 = no internal forces)."""

    exaggeration: float = 1.0
    scale: float = 1.0
    dx: float = -1.0


class Frame3DDInput(NamedTuple):
    """A parsed ``.3dd`` file. ``frame3dd_notes``: what the reader saw in the text that Frame3DD
    itself refuses but fabgen accepts (see :func:`frame3dd_refusals`)."""

    model: FrameModel
    cases: list[LoadCase]
    modal: ModalSettings
    title: str
    output: OutputSettings = OutputSettings()
    frame3dd_notes: tuple[str, ...] = ()


class Frame3DDWarning(UserWarning):
    """The input is one fabgen solves but Frame3DD refuses (see :func:`frame3dd_refusals`)."""


#: a number: Frame3DD reads commas, semicolons and double quotes as blanks (``getline_no_comment``),
#: which is also how it reads its spreadsheet (.csv) input: the cells of a .csv export
_NUMBER = re.compile(r'[^\s,;"]+')


class _Tokens:
    def __init__(self, text: str, source: str):
        self.source = source
        self.items: list[tuple[str, int]] = []
        lines = text.splitlines()
        for lineno, line in enumerate(lines[1:], start=2):
            body = line.split("#", 1)[0]
            self.items.extend((tok, lineno) for tok in _NUMBER.findall(body))
        self.pos = 0
        self.last_line = len(lines)

    def _next(self, what: str) -> tuple[str, int]:
        if self.pos >= len(self.items):
            raise InputFileError(f"{self.source}: line {self.last_line}: unexpected end of file, expected {what}")
        tok = self.items[self.pos]
        self.pos += 1
        return tok

    def at_end(self) -> bool:
        return self.pos >= len(self.items)

    def remaining(self) -> int:
        return len(self.items) - self.pos

    def count(self, what: str, per_row: int, lo: int = 0, hi: int | None = None) -> int:
        """A row count, checked against the numbers left in the file before anything is allocated
        (a count of 1e300 or 2000000000 is a one-line error, not a MemoryError)."""
        text, lineno = self.items[self.pos] if self.pos < len(self.items) else ("", self.last_line)
        value = self.integer(what, lo, hi)
        room = self.remaining() // per_row
        if value > room:
            raise self.error(
                lineno, f"{what} is {text}, but only {self.remaining()} numbers follow "
                f"(room for at most {room} rows of {per_row})"
            )
        return value

    def line(self) -> int:
        return self.items[min(self.pos, len(self.items) - 1)][1] if self.items else 1

    def error(self, lineno: int, msg: str) -> InputFileError:
        return InputFileError(f"{self.source}: line {lineno}: {msg}")

    def real(self, what: str) -> float:
        tok, lineno = self._next(what)
        try:
            value = float(tok)
        except ValueError:
            raise self.error(lineno, f"expected {what} (a number), found {tok!r}") from None
        if not math.isfinite(value):
            raise self.error(lineno, f"expected {what} (a finite number), found {tok!r}")
        return value

    def integer(self, what: str, lo: int | None = None, hi: int | None = None) -> int:
        tok, lineno = self._next(what)
        try:
            value = int(tok)
        except ValueError:
            try:
                f = float(tok)
            except ValueError:
                f = math.nan
            if not (math.isfinite(f) and f == int(f)):
                raise self.error(lineno, f"expected {what} (an integer), found {tok!r}") from None
            value = int(f)
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            rng = f"{lo}..{hi}" if hi is not None else f">= {lo}"
            raise self.error(lineno, f"expected {what} in {rng}, found {value}")
        return value

    def index(self, what: str, count: int) -> tuple[int, int]:
        lineno = self.items[self.pos][1] if self.pos < len(self.items) else self.last_line
        return self.integer(what, 1, count) - 1, lineno


def _f32(a, on: bool):
    a = np.asarray(a, dtype=np.float64)
    return a.astype(np.float32).astype(np.float64) if on else a


def read_3dd(path: str | Path, *, frame3dd_precision: bool = False) -> Frame3DDInput:
    """Read a Frame3DD ``.3dd`` file. Raises InputFileError with the line number on malformed input."""
    path = Path(path)
    if path.exists() and not path.is_file():  # a FIFO would block, a device never end
        raise InputFileError(f"{path}: not a regular file; fabgen reads only regular files")
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read ({exc.strerror})") from None
    return parse_3dd(text, source=str(path), frame3dd_precision=frame3dd_precision)



def _element_loads(tk, what: str, name: str, max_count: int, n_el: int, width: int):
    """A count, then that many rows of an element number and ``width`` numbers."""
    count = tk.count(f"number of {name}s in {what}", 1 + width, 0, max_count)
    elements = np.zeros(count, dtype=np.int64)
    values = np.zeros((count, width))
    for i in range(count):
        elements[i], _line = tk.index(f"element number of {name} in {what}", n_el)
        values[i] = [tk.real(f"{name} data in {what}") for _ in range(width)]
    return elements, values

def parse_3dd(text: str, *, source: str = "<string>", frame3dd_precision: bool = False) -> Frame3DDInput:
    """Parse the text of a ``.3dd`` file (see :func:`read_3dd`)."""
    p32 = frame3dd_precision
    # the title line as a spreadsheet exports it ("title",,,,) reads as the title
    title = text.splitlines()[0].strip().rstrip(",; \t").replace('"', "").strip() if text.strip() else ""
    tk = _Tokens(text, source)

    notes: list[str] = []
    n_nodes = tk.count("number of nodes", 5, 1)
    nodes = np.full((n_nodes, 3), np.nan)
    radius = np.zeros(n_nodes)
    for _ in range(n_nodes):
        j, lineno = tk.index("node number", n_nodes)
        if not np.isnan(nodes[j, 0]):
            raise tk.error(lineno, f"node {j + 1} is defined twice")
        nodes[j] = [tk.real(f"x of node {j + 1}"), tk.real(f"y of node {j + 1}"), tk.real(f"z of node {j + 1}")]
        radius[j] = tk.real(f"rigid radius of node {j + 1}")

    n_react = tk.count("number of nodes with reactions", 7, 0, n_nodes)
    supports = np.zeros((n_nodes, 6), dtype=bool)
    for _ in range(n_react):
        j, lineno = tk.index("reaction node number", n_nodes)
        flags = [bool(tk.integer(f"reaction flag {c + 1} of node {j + 1} (0 or 1)", 0, 1)) for c in range(6)]
        supports[j] |= flags
        if not any(flags):
            notes.append(f"line {lineno}: node {j + 1} is listed with reactions but has none (Frame3DD exit 83)")

    n_el = tk.count("number of frame elements", 13, 1)
    conn = np.full((n_el, 2), -1, dtype=np.int64)
    props = np.zeros((n_el, 10))
    names = ("Ax", "Asy", "Asz", "Jx", "Iy", "Iz", "E", "G", "roll", "density")
    for _ in range(n_el):
        e, lineno = tk.index("element number", n_el)
        if conn[e, 0] >= 0:
            raise tk.error(lineno, f"element {e + 1} is defined twice")
        conn[e, 0], _l = tk.index(f"node N1 of element {e + 1}", n_nodes)
        conn[e, 1], _l = tk.index(f"node N2 of element {e + 1}", n_nodes)
        props[e] = [tk.real(f"{name} of element {e + 1}") for name in names]

    shear = bool(tk.integer("shear flag (0 or 1)", 0, 1))
    geom = bool(tk.integer("geometric stiffness flag (0 or 1)", 0, 1))
    output = OutputSettings(
        exaggeration=tk.real("static exaggeration"), scale=tk.real("plot scale"), dx=tk.real("dx increment")
    )

    n_cases = tk.integer("number of static load cases", 0, 30)
    if n_cases == 0:
        notes.append("no static load cases (Frame3DD needs at least 1: its exit 101)")
    raw_cases = []
    for lc in range(n_cases):
        what = f"load case {lc + 1}"
        g = [tk.real(f"gravity {a} of {what}") for a in "XYZ"]
        nf = tk.count(f"number of loaded nodes in {what}", 7, 0, n_nodes)
        nodal = np.zeros((n_nodes, 6))
        for _ in range(nf):
            j, _l = tk.index(f"loaded node number in {what}", n_nodes)
            nodal[j] += [tk.real(f"nodal load in {what}") for _ in range(6)]
        u_el, u_val = _element_loads(tk, what, "uniform load", n_el, n_el, 3)
        w_el, w_val = _element_loads(tk, what, "trapezoidal load", 10 * n_el, n_el, 12)
        w_val = w_val.reshape(-1, 3, 4)
        p_el, p_val = _element_loads(tk, what, "point load", 10 * n_el, n_el, 4)
        t_el, t_val = _element_loads(tk, what, "temperature load", n_el, n_el, 7)
        nd = tk.count(f"number of prescribed displacements in {what}", 7, 0, n_nodes)
        presc = np.zeros((n_nodes, 6))
        for _ in range(nd):
            j, lineno = tk.index(f"node number of prescribed displacement in {what}", n_nodes)
            presc[j] = [tk.real(f"prescribed displacement in {what}") for _ in range(6)]
            bad = np.flatnonzero((presc[j] != 0) & ~supports[j])
            if bad.size:
                raise tk.error(lineno, f"node {j + 1} DOF {bad[0] + 1}: displacements can be prescribed only at restrained DOFs")
        raw_cases.append((g, nodal, u_el, u_val, w_el, w_val, p_el, p_val, t_el, t_val, presc))

    modal = ModalSettings()
    node_mass = np.zeros(n_nodes)
    node_inertia = np.zeros((n_nodes, 3))
    extra_mass = np.zeros(n_el)
    n_free = int((~supports).sum())
    n_modes = 0
    if not tk.at_end():
        lineno = tk.line()
        n_modes = tk.integer("number of dynamic modes", 0)
        if n_modes > n_free:
            raise tk.error(lineno, f"{n_modes} dynamic modes asked for, but the model has only {n_free} free DOFs")
    if n_modes > 0:
        method = tk.integer("modal method (1 or 2)", 1, 2)
        lump = bool(tk.integer("lumped mass flag (0 or 1)", 0, 1))
        tol = tk.real("modal tolerance")
        shift = tk.real("modal shift")
        exagg = tk.real("modal exaggeration")
        ni = tk.count("number of nodes with extra inertia", 5, 0, n_nodes)
        for _ in range(ni):
            j, _l = tk.index("node number of extra inertia", n_nodes)
            node_mass[j] = tk.real(f"extra mass of node {j + 1}")
            node_inertia[j] = [tk.real(f"extra inertia of node {j + 1}") for _ in range(3)]
        nx = tk.count("number of elements with extra mass", 2, 0, n_el)
        for _ in range(nx):
            e, _l = tk.index("element number of extra mass", n_el)
            extra_mass[e] = tk.real(f"extra mass of element {e + 1}")
        na = tk.count("number of modes to animate", 1, 0)
        animate = tuple(tk.integer("mode number to animate", 1) for _ in range(na))
        pan = tk.real("pan rate")
        cmethod, condensed, matched = 0, (), ()
        if not tk.at_end():
            cmethod = tk.integer("condensation method (0..3)", 0, 3)
            if cmethod > 0:
                nc = tk.count("number of condensed nodes", 7, 0, n_nodes)
                rows = []
                for _ in range(nc):
                    j, _l = tk.index("condensed node number", n_nodes)
                    rows.append((j + 1, *(tk.integer("condensation flag (0 or 1)", 0, 1) for _ in range(6))))
                condensed = tuple(rows)
                n_match = sum(sum(r[1:]) for r in rows)
                matched = tuple(tk.integer("mode to match", 1) for _ in range(n_match) if not tk.at_end())
        modal = ModalSettings(
            n_modes=n_modes, method=method, lumped=lump, tol=tol, shift=shift, exaggeration=exagg,
            animate=animate, pan=pan, condensation_method=cmethod, condensed=condensed, matched_modes=matched,
        )  # fmt: skip

    p = props
    try:
        model = FrameModel(
            nodes=nodes,
            elements=conn,
            area=_f32(p[:, 0], p32),
            shear_area_y=_f32(p[:, 1], p32),
            shear_area_z=_f32(p[:, 2], p32),
            torsion_j=_f32(p[:, 3], p32),
            inertia_y=_f32(p[:, 4], p32),
            inertia_z=_f32(p[:, 5], p32),
            youngs_modulus=_f32(p[:, 6], p32),
            shear_modulus=_f32(p[:, 7], p32),
            roll_rad=_f32(_f32(p[:, 8], p32) * np.pi / 180.0, p32),
            density=_f32(p[:, 9], p32),
            element_extra_mass=_f32(extra_mass, p32),
            supports=supports,
            node_radius=_f32(radius, p32),
            node_mass=_f32(node_mass, p32),
            node_inertia=_f32(node_inertia, p32),
            shear_deformation=shear,
            geometric_stiffness=geom,
            geometric_tol=modal.tol,
        )
    except ModelError as exc:
        raise InputFileError(f"{source}: {exc}") from None
    cases = [
        LoadCase(
            gravity=_f32(g, p32), nodal=nodal,
            uniform_elements=ue, uniform_loads=_f32(uv, p32),
            trapezoid_elements=we, trapezoid_loads=_f32(wv, p32),
            point_elements=pe, point_loads=_f32(pv, p32),
            temperature_elements=te, temperature_loads=_f32(tv, p32),
            prescribed=_f32(dp, p32) if np.any(dp) else None,
            name=f"load case {i + 1}",
        )  # fmt: skip
        for i, (g, nodal, ue, uv, we, wv, pe, pv, te, tv, dp) in enumerate(raw_cases)
    ]
    try:
        for c in cases:
            c.check(model)
    except ModelError as exc:
        raise InputFileError(f"{source}: {exc}") from None
    return Frame3DDInput(model=model, cases=cases, modal=modal, title=title, output=output,
                         frame3dd_notes=tuple(notes))


def _which(mask: np.ndarray, noun: str) -> str:
    """'element 7' or '3 elements (first: element 7)' for a boolean mask over 0-based items."""
    idx = np.flatnonzero(mask)
    return f"{noun} {idx[0] + 1}" if idx.size == 1 else f"{idx.size} {noun}s (first: {noun} {idx[0] + 1})"


def frame3dd_refusals(inp: Frame3DDInput) -> list[str]:
    """What Frame3DD (20140514+, ``frame3dd_io.c``, ``main.c``, ``eig.c``) refuses in this input
    although fabgen solves it: one sentence per problem, naming its items and Frame3DD's exit code.

    The checks follow Frame3DD's input checks: section property < 0 (exit 53), zero area, J or I
    and non-positive E, G after Frame3DD's 32-bit float conversion (54, 56, 57, 58), density <= 0
    (59; Frame3DD checks it with or without modes), unconnected nodes (42), a reaction node with
    no reaction (83), a fully restrained model (85), no load case (101), a negative static
    exaggeration (73), dx <= 0 other than -1 (74), a negative temperature-load section depth
    (162), and for modes: more modes than its subspace iteration can compute (32), a zero mass
    diagonal (32) and an unsupported model without a shift (32, "zero frequency").
    """
    model, cases, modal = inp.model, inp.cases, inp.modal
    out = list(inp.frame3dd_notes)
    f32 = lambda a: np.asarray(a, dtype=np.float64).astype(np.float32)  # noqa: E731
    with np.errstate(over="ignore", under="ignore"):
        shear = np.stack([f32(model.shear_area_y), f32(model.shear_area_z)])
        if np.any(shear < 0):
            out.append(f"{_which(np.any(shear < 0, axis=0), 'element')}: a shear area < 0 (Frame3DD exit 53)")
        for name, label, code in (("area", "Ax", 54), ("torsion_j", "Jx", 56), ("inertia_y", "Iy", 57),
                                  ("inertia_z", "Iz", 57), ("youngs_modulus", "E", 58),
                                  ("shear_modulus", "G", 58)):  # fmt: skip
            v = f32(getattr(model, name))
            bad = (v <= 0) | ~np.isfinite(v)
            if np.any(bad):
                out.append(f"{_which(bad, 'element')}: {label} is 0 or infinite as a 32-bit float, "
                           f"as Frame3DD stores it (Frame3DD exit {code})")
        d = f32(model.density)
    bad = d <= 0
    if np.any(bad):
        out.append(f"{_which(bad, 'element')}: density {float(model.density[np.argmax(bad)]):g} "
                   "(Frame3DD needs a positive density: exit 59)")
    used = np.zeros(model.n_nodes, dtype=bool)
    used[model.elements.reshape(-1)] = True
    if not used.all():
        out.append(f"{_which(~used, 'node')}: not connected to any element (Frame3DD exit 42)")
    if model.supports.all():
        out.append("every DOF is restrained (Frame3DD exit 85)")
    if inp.output.exaggeration < 0:
        out.append(f"static exaggeration {inp.output.exaggeration:g} < 0 (Frame3DD exit 73)")
    if inp.output.dx <= 0 and inp.output.dx != -1:
        out.append(f"dx = {inp.output.dx:g}: Frame3DD needs dx > 0 or -1 (exit 74)")
    for i, c in enumerate(cases):
        t = c.temperature_loads
        if t.size and np.any(t[:, 1:3] < 0):
            e = c.temperature_elements[np.flatnonzero(np.any(t[:, 1:3] < 0, axis=1))[0]]
            out.append(f"load case {i + 1}: temperature load on element {e + 1} has hy or hz < 0 (Frame3DD exit 162)")
    if modal.n_modes > 0:
        n_calc = min(modal.n_modes + 8, 2 * modal.n_modes)
        if n_calc > model.n_dof:
            out.append(f"{modal.n_modes} modes: Frame3DD's subspace iteration computes {n_calc}, more than the "
                       f"{model.n_dof} DOFs (exit 32)")
        if not model.supports.any() and modal.shift == 0:
            out.append("no supports and modal shift 0: Frame3DD stops at the zero frequency (exit 32); set a shift")
    return out


def _g(x: float) -> str:
    return repr(float(x)) if x != int(x) or abs(x) >= 1e15 else str(int(x)) if abs(x) < 1e15 else repr(float(x))


def _row(values) -> str:
    return " ".join(_fmt(v) for v in values)


def _fmt(v) -> str:
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return repr(float(v))


def write_3dd(
    path: str | Path,
    model: FrameModel,
    cases: list[LoadCase],
    modal: ModalSettings | None = None,
    title: str = "fabgen frame model",
    output: OutputSettings | None = None,
) -> None:
    """Write a model and its load cases as a Frame3DD ``.3dd`` file (full float64 precision)."""
    if model.n_springs:
        raise ModelError("Frame3DD has no zero-length springs: write the model with its"
                         " connections resolved (fabgen.analysis.connections.frame3dd_model)")
    modal = modal or ModalSettings()
    output = output or OutputSettings()
    n, m = model.n_nodes, model.n_elements
    out: list[str] = [title.replace("\n", " "), "", "# node data ...", f"{n}\t# number of nodes", "#.node x y z r"]
    for j in range(n):
        out.append(_row((j + 1, *model.nodes[j], model.node_radius[j])))
    restrained = np.flatnonzero(model.supports.any(axis=1))
    out += ["", f"{restrained.size}\t# number of nodes with reactions", "#.n x y z xx yy zz  1=fixed, 0=free"]
    for j in restrained:
        out.append(_row((int(j) + 1, *(int(v) for v in model.supports[j]))))
    out += ["", f"{m}\t# number of frame elements", "#.e n1 n2 Ax Asy Asz Jx Iy Iz E G roll density"]
    roll_deg = np.degrees(model.roll_rad)
    for e in range(m):
        out.append(
            _row((
                e + 1, int(model.elements[e, 0]) + 1, int(model.elements[e, 1]) + 1,
                model.area[e], model.shear_area_y[e], model.shear_area_z[e], model.torsion_j[e],
                model.inertia_y[e], model.inertia_z[e], model.youngs_modulus[e], model.shear_modulus[e],
                roll_deg[e], model.density[e],
            ))
        )  # fmt: skip
    out += [
        "",
        f"{int(model.shear_deformation)}\t# 1: include shear deformation",
        f"{int(model.geometric_stiffness)}\t# 1: include geometric stiffness",
        f"{_fmt(output.exaggeration)}\t# exaggerate static mesh deformations",
        f"{_fmt(output.scale)}\t# zoom scale for 3D plotting",
        f"{_fmt(output.dx)}\t# x-axis increment for internal forces; -1 skips them",
        "",
        f"{len(cases)}\t# number of static load cases",
    ]
    for i, c in enumerate(cases):
        out += ["", f"# Begin Static Load Case {i + 1} of {len(cases)}", _row(c.gravity) + "\t# gravity gX gY gZ"]
        loaded = np.flatnonzero(np.any(c.nodal != 0, axis=1)) if c.nodal is not None else np.zeros(0, int)
        out.append(f"{loaded.size}\t# number of loaded nodes")
        out += [_row((int(j) + 1, *c.nodal[j])) for j in loaded]
        out.append(f"{c.uniform_elements.size}\t# number of uniform loads")
        out += [_row((int(e) + 1, *v)) for e, v in zip(c.uniform_elements, c.uniform_loads)]
        out.append(f"{c.trapezoid_elements.size}\t# number of trapezoidal loads")
        for e, v in zip(c.trapezoid_elements, c.trapezoid_loads):
            out += [_row((int(e) + 1, *v[0])), "  " + _row(v[1]), "  " + _row(v[2])]
        out.append(f"{c.point_elements.size}\t# number of internal point loads")
        out += [_row((int(e) + 1, *v)) for e, v in zip(c.point_elements, c.point_loads)]
        out.append(f"{c.temperature_elements.size}\t# number of temperature loads")
        out += [_row((int(e) + 1, *v)) for e, v in zip(c.temperature_elements, c.temperature_loads)]
        pres = np.flatnonzero(np.any(c.prescribed != 0, axis=1)) if c.prescribed is not None else np.zeros(0, int)
        out.append(f"{pres.size}\t# number of nodes with prescribed displacements")
        out += [_row((int(j) + 1, *c.prescribed[j])) for j in pres]
        out.append(f"# End Static Load Case {i + 1} of {len(cases)}")
    out += ["", f"{modal.n_modes}\t# number of desired dynamic modes"]
    if modal.n_modes > 0:
        out += [
            f"{modal.method}\t# 1: subspace Jacobi, 2: Stodola",
            f"{int(modal.lumped)}\t# 0: consistent mass, 1: lumped mass",
            f"{_fmt(modal.tol)}\t# mode shape tolerance",
            f"{_fmt(modal.shift)}\t# shift value for unrestrained structures",
            f"{_fmt(modal.exaggeration)}\t# exaggerate modal mesh deformations",
        ]
        heavy = np.flatnonzero((model.node_mass != 0) | np.any(model.node_inertia != 0, axis=1))
        out.append(f"{heavy.size}\t# number of nodes with extra mass or inertia")
        out += [_row((int(j) + 1, model.node_mass[j], *model.node_inertia[j])) for j in heavy]
        extra = np.flatnonzero(model.element_extra_mass != 0)
        out.append(f"{extra.size}\t# number of elements with extra mass")
        out += [_row((int(e) + 1, model.element_extra_mass[e])) for e in extra]
        out.append(f"{len(modal.animate)}\t# number of modes to animate")
        if modal.animate:
            out.append(_row(modal.animate))
        out.append(f"{_fmt(modal.pan)}\t# pan rate")
        out.append(f"{modal.condensation_method}\t# condensation method")
        if modal.condensation_method > 0:
            out.append(f"{len(modal.condensed)}\t# number of condensed nodes")
            out += [_row(r) for r in modal.condensed]
            if modal.matched_modes:
                out.append(_row(modal.matched_modes))
    out.append("")
    Path(path).write_text("\n".join(out), encoding="utf-8")
