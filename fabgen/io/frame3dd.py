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

Both directions work on whole tables: the reader splits the numbers out of the text once,
parses them in one pass and takes each table as a slice (an error still names the line and the
field of the first bad number, as reading one number at a time would); the writer formats each
table as one block, every distinct value once (``repr``: the shortest text that reads back to
the same float64).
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


#: Frame3DD reads commas, semicolons and double quotes as blanks (``getline_no_comment``), which
#: is also how it reads its spreadsheet (.csv) input: the cells of a .csv export
_BLANKS = str.maketrans(',;"', "   ")
#: the line breaks of ``str.splitlines`` ("\r\n" is one)
_LINE_BREAK = re.compile("\r\n|[\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029]")
#: a comment: from ``#`` to the end of its line
_COMMENT = re.compile("#[^\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029]*")


def _numbers(tokens: list[str]) -> np.ndarray:
    """(len(tokens),) float64: Python's ``float`` of every token, NaN where it is not a number."""
    try:
        return np.fromiter(map(float, tokens), dtype=np.float64, count=len(tokens))
    except ValueError:  # a word somewhere: the slow way, once, for a file that has one
        out = np.full(len(tokens), np.nan)
        for i, tok in enumerate(tokens):
            try:
                out[i] = float(tok)
            except ValueError:
                pass
        return out


class _Column(NamedTuple):
    """One column of a table: ``what`` names it in errors (``{id}``: the row's first number);
    an integer column holds whole numbers in ``lo .. hi``, a real one finite numbers."""

    what: str
    integer: bool = False
    lo: float = -math.inf
    hi: float = math.inf


def _real(what: str) -> _Column:
    return _Column(what)


def _int(what: str, lo: int, hi: int) -> _Column:
    return _Column(what, integer=True, lo=lo, hi=hi)


class _Tokens:
    """The numbers after the title line, in order from ``pos``: ``items`` the strings, ``values``
    the same parsed once in bulk (float64). Line numbers are worked out only for a message."""

    def __init__(self, text: str, source: str):
        self.source = source
        self._text = text
        first = _LINE_BREAK.search(text)
        body = text[first.end():] if first else ""
        self.items: list[str] = _COMMENT.sub("", body).translate(_BLANKS).split()
        self.values = _numbers(self.items)
        self.pos = 0
        self._token_lines: np.ndarray | None = None
        self._n_lines = 0

    def _lines(self) -> np.ndarray:
        """(len(items),) int: the 1-based line of each token (the first call reads the text by line)."""
        if self._token_lines is None:
            lines = self._text.splitlines()
            per_line = [len(ln.split("#", 1)[0].translate(_BLANKS).split()) for ln in lines[1:]]
            self._token_lines = np.repeat(np.arange(2, len(lines) + 1), per_line)
            self._n_lines = len(lines)
        return self._token_lines

    @property
    def last_line(self) -> int:
        self._lines()
        return self._n_lines

    def line_of(self, pos: int) -> int:
        """The line of token ``pos`` (the last line past the end)."""
        lines = self._lines()
        return int(lines[pos]) if pos < lines.size else self._n_lines

    def _next(self, what: str) -> tuple[str, int]:
        if self.pos >= len(self.items):
            raise InputFileError(f"{self.source}: line {self.last_line}: unexpected end of file, expected {what}")
        self.pos += 1
        return self.items[self.pos - 1], self.pos - 1

    def at_end(self) -> bool:
        return self.pos >= len(self.items)

    def remaining(self) -> int:
        return len(self.items) - self.pos

    def count(self, what: str, per_row: int, lo: int = 0, hi: int | None = None) -> int:
        """A row count, checked against the numbers left in the file before anything is allocated
        (a count of 1e300 or 2000000000 is a one-line error, not a MemoryError)."""
        at = self.pos
        value = self.integer(what, lo, hi)
        room = self.remaining() // per_row
        if value > room:
            raise self.error(
                self.line_of(at), f"{what} is {self.items[at]}, but only {self.remaining()} numbers follow "
                f"(room for at most {room} rows of {per_row})"
            )
        return value

    def error(self, lineno: int, msg: str) -> InputFileError:
        return InputFileError(f"{self.source}: line {lineno}: {msg}")

    def real(self, what: str) -> float:
        tok, at = self._next(what)
        try:
            value = float(tok)
        except ValueError:
            raise self.error(self.line_of(at), f"expected {what} (a number), found {tok!r}") from None
        if not math.isfinite(value):
            raise self.error(self.line_of(at), f"expected {what} (a finite number), found {tok!r}")
        return value

    def integer(self, what: str, lo: int | None = None, hi: int | None = None) -> int:
        tok, at = self._next(what)
        try:
            value = int(tok)
        except ValueError:
            try:
                f = float(tok)
            except ValueError:
                f = math.nan
            if not (math.isfinite(f) and f == int(f)):
                raise self.error(self.line_of(at), f"expected {what} (an integer), found {tok!r}") from None
            value = int(f)
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            rng = f"{lo}..{hi}" if hi is not None else f">= {lo}"
            raise self.error(self.line_of(at), f"expected {what} in {rng}, found {value}")
        return value

    def rows(self, n: int, columns: tuple[_Column, ...], check=None) -> np.ndarray:
        """(n, len(columns)) float64: the next ``n`` rows of ``columns``, read in one slice.

        check : None, or ``check(block) -> (flat index, message) | None``, the first row that
            breaks a rule across rows (a node defined twice), with the index of the number after
            which a reader going one number at a time would see it. The error raised is the one
            such a reader raises first: the bad number's (its line, its column's name) or the
            rule's (on the line of the row's first number).
        """
        w, start = len(columns), self.pos
        block = self.values[start:start + n * w]
        if block.size < n * w:  # the file ends inside the table: NaN, read as bad below
            block = np.concatenate([block, np.full(n * w - block.size, np.nan)])
        block = block.reshape(n, w)
        lo = np.array([c.lo for c in columns])
        hi = np.array([c.hi for c in columns])
        whole = np.array([c.integer for c in columns])
        with np.errstate(invalid="ignore"):
            ok = np.isfinite(block) & (block >= lo) & (block <= hi) & (~whole | (block == np.floor(block)))
        bad = np.flatnonzero(~ok.ravel())
        first_bad = int(bad[0]) if bad.size else n * w
        broken = check(block) if check is not None and n else None
        if broken is not None and broken[0] < first_bad:
            raise self.error(self.line_of(start + broken[0] // w * w), broken[1])
        if first_bad < n * w:
            row, col = divmod(first_bad, w)
            c = columns[col]
            what = c.what.format(id=int(block[row, 0])) if col else c.what
            self.pos = min(start + first_bad, len(self.items))  # past the end: end of file
            if c.integer:
                self.integer(what, int(c.lo), int(c.hi))
            else:
                self.real(what)
            raise AssertionError(f"token {first_bad} of a table read as bad but not by itself")  # pragma: no cover
        self.pos = start + n * w
        return block


def _valid_index(ids: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """(k,) bool, (k,) int64: which ids are whole numbers in 1..count, and id - 1 (0 where not)."""
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(ids) & (ids >= 1) & (ids <= count) & (ids == np.floor(ids))
    return valid, np.where(valid, ids, 1).astype(np.int64) - 1


def _defined_twice(noun: str, count: int):
    """A :meth:`_Tokens.rows` check: the first row whose id (column 0) an earlier row had."""

    def check(block: np.ndarray):
        valid, idx = _valid_index(block[:, 0], count)
        idx = np.where(valid, idx, -1 - np.arange(idx.size))  # invalid ids never repeat
        order = np.argsort(idx, kind="stable")
        repeat = order[1:][idx[order][1:] == idx[order][:-1]]
        if not repeat.size:
            return None
        r = int(repeat.min())
        return r * block.shape[1], f"{noun} {idx[r] + 1} is defined twice"

    return check


def _last_of_each(idx: np.ndarray) -> np.ndarray:
    """(k,) int: the rows that set each index last (a later row replaces an earlier one)."""
    _, last = np.unique(idx[::-1], return_index=True)
    return idx.size - 1 - last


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
    """A count, then that many rows of an element number and ``width`` numbers:
    (k,) int64 0-based elements, (k, width) float64 values."""
    count = tk.count(f"number of {name}s in {what}", 1 + width, 0, max_count)
    block = tk.rows(count, (_int(f"element number of {name} in {what}", 1, n_el),
                            *[_real(f"{name} data in {what}")] * width))
    return block[:, 0].astype(np.int64) - 1, block[:, 1:].copy()


def _prescribed_at_free_dofs(supports: np.ndarray):
    """A :meth:`_Tokens.rows` check: the first prescribed-displacement row with a nonzero value
    at a DOF its node does not restrain (seen after the row's last number)."""

    def check(block: np.ndarray):
        valid, idx = _valid_index(block[:, 0], supports.shape[0])
        with np.errstate(invalid="ignore"):
            wrong = valid[:, None] & (block[:, 1:] != 0) & ~supports[idx]
        rows = np.flatnonzero(wrong.any(axis=1))
        if not rows.size:
            return None
        r = int(rows[0])
        dof = int(np.flatnonzero(wrong[r])[0])
        return (r * block.shape[1] + block.shape[1] - 1,
                f"node {idx[r] + 1} DOF {dof + 1}: displacements can be prescribed only at restrained DOFs")

    return check


def parse_3dd(text: str, *, source: str = "<string>", frame3dd_precision: bool = False) -> Frame3DDInput:
    """Parse the text of a ``.3dd`` file (see :func:`read_3dd`)."""
    p32 = frame3dd_precision
    # the title line as a spreadsheet exports it ("title",,,,) reads as the title
    first_break = _LINE_BREAK.search(text)
    title_line = text[:first_break.start()] if first_break else text
    title = title_line.strip().rstrip(",; \t").replace('"', "").strip() if text.strip() else ""
    tk = _Tokens(text, source)

    notes: list[str] = []
    n_nodes = tk.count("number of nodes", 5, 1)
    block = tk.rows(n_nodes, (_int("node number", 1, n_nodes), *(_real(f"{c} of node {{id}}") for c in "xyz"),
                              _real("rigid radius of node {id}")), check=_defined_twice("node", n_nodes))
    j = block[:, 0].astype(np.int64) - 1
    nodes = np.full((n_nodes, 3), np.nan)
    nodes[j] = block[:, 1:4]
    radius = np.zeros(n_nodes)
    radius[j] = block[:, 4]

    n_react = tk.count("number of nodes with reactions", 7, 0, n_nodes)
    first = tk.pos
    block = tk.rows(n_react, (_int("reaction node number", 1, n_nodes),
                              *(_int(f"reaction flag {c + 1} of node {{id}} (0 or 1)", 0, 1) for c in range(6))))
    j = block[:, 0].astype(np.int64) - 1
    flags = block[:, 1:] != 0
    supports = np.zeros((n_nodes, 6), dtype=bool)
    supports.reshape(-1)[(6 * j[:, None] + np.arange(6))[flags]] = True  # a node listed twice: either's
    for r in np.flatnonzero(~flags.any(axis=1)):
        notes.append(f"line {tk.line_of(first + 7 * int(r))}: node {j[r] + 1} is listed with reactions but has"
                     " none (Frame3DD exit 83)")

    n_el = tk.count("number of frame elements", 13, 1)
    names = ("Ax", "Asy", "Asz", "Jx", "Iy", "Iz", "E", "G", "roll", "density")
    block = tk.rows(n_el, (_int("element number", 1, n_el), _int("node N1 of element {id}", 1, n_nodes),
                           _int("node N2 of element {id}", 1, n_nodes),
                           *(_real(f"{name} of element {{id}}") for name in names)),
                    check=_defined_twice("element", n_el))
    e = block[:, 0].astype(np.int64) - 1
    conn = np.full((n_el, 2), -1, dtype=np.int64)
    conn[e] = block[:, 1:3].astype(np.int64) - 1
    props = np.zeros((n_el, 10))
    props[e] = block[:, 3:]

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
        block = tk.rows(nf, (_int(f"loaded node number in {what}", 1, n_nodes), *[_real(f"nodal load in {what}")] * 6))
        nodal = np.zeros((n_nodes, 6))
        np.add.at(nodal, block[:, 0].astype(np.int64) - 1, block[:, 1:])  # a node listed twice: the sum
        u_el, u_val = _element_loads(tk, what, "uniform load", n_el, n_el, 3)
        w_el, w_val = _element_loads(tk, what, "trapezoidal load", 10 * n_el, n_el, 12)
        w_val = w_val.reshape(-1, 3, 4)
        p_el, p_val = _element_loads(tk, what, "point load", 10 * n_el, n_el, 4)
        t_el, t_val = _element_loads(tk, what, "temperature load", n_el, n_el, 7)
        nd = tk.count(f"number of prescribed displacements in {what}", 7, 0, n_nodes)
        block = tk.rows(nd, (_int(f"node number of prescribed displacement in {what}", 1, n_nodes),
                             *[_real(f"prescribed displacement in {what}")] * 6),
                        check=_prescribed_at_free_dofs(supports))
        j = block[:, 0].astype(np.int64) - 1
        last = _last_of_each(j)  # a node listed twice: the later row
        presc = np.zeros((n_nodes, 6))
        presc[j[last]] = block[last, 1:]
        raw_cases.append((g, nodal, u_el, u_val, w_el, w_val, p_el, p_val, t_el, t_val, presc))

    modal = ModalSettings()
    node_mass = np.zeros(n_nodes)
    node_inertia = np.zeros((n_nodes, 3))
    extra_mass = np.zeros(n_el)
    n_free = int((~supports).sum())
    n_modes = 0
    if not tk.at_end():
        at = tk.pos
        n_modes = tk.integer("number of dynamic modes", 0)
        if n_modes > n_free:
            raise tk.error(tk.line_of(at), f"{n_modes} dynamic modes asked for, but the model has only"
                                           f" {n_free} free DOFs")
    if n_modes > 0:
        method = tk.integer("modal method (1 or 2)", 1, 2)
        lump = bool(tk.integer("lumped mass flag (0 or 1)", 0, 1))
        tol = tk.real("modal tolerance")
        shift = tk.real("modal shift")
        exagg = tk.real("modal exaggeration")
        ni = tk.count("number of nodes with extra inertia", 5, 0, n_nodes)
        block = tk.rows(ni, (_int("node number of extra inertia", 1, n_nodes), _real("extra mass of node {id}"),
                             *[_real("extra inertia of node {id}")] * 3))
        j = block[:, 0].astype(np.int64) - 1
        last = _last_of_each(j)
        node_mass[j[last]] = block[last, 1]
        node_inertia[j[last]] = block[last, 2:]
        nx = tk.count("number of elements with extra mass", 2, 0, n_el)
        block = tk.rows(nx, (_int("element number of extra mass", 1, n_el), _real("extra mass of element {id}")))
        e = block[:, 0].astype(np.int64) - 1
        last = _last_of_each(e)
        extra_mass[e[last]] = block[last, 1]
        na = tk.count("number of modes to animate", 1, 0)
        animate = tuple(tk.integer("mode number to animate", 1) for _ in range(na))
        pan = tk.real("pan rate")
        cmethod, condensed, matched = 0, (), ()
        if not tk.at_end():
            cmethod = tk.integer("condensation method (0..3)", 0, 3)
            if cmethod > 0:
                nc = tk.count("number of condensed nodes", 7, 0, n_nodes)
                block = tk.rows(nc, (_int("condensed node number", 1, n_nodes),
                                     *[_int("condensation flag (0 or 1)", 0, 1)] * 6))
                condensed = tuple(map(tuple, block.astype(np.int64).tolist()))
                n_match = int(block[:, 1:].sum())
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


def _row(values) -> str:
    return " ".join(_fmt(v) for v in values)


def _fmt(v) -> str:
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return repr(float(v))


def _table(whole, real, row_format: str | None = None) -> list[str]:
    """A table's rows as one block of text ([] when it has none), as :func:`_row` writes each.

    whole : (n, a) int, written as integers; real : (n, b) float64, written after them as
        Python's ``repr`` (the shortest text that reads back to the same float64); each distinct
        value (bit pattern: -0.0 stays -0.0) is formatted once.
    row_format : one ``%s`` per column (default: the columns joined by one space).
    """
    whole = np.asarray(whole, dtype=np.int64)
    n = whole.shape[0]
    if n == 0:
        return []
    whole = whole.reshape(n, -1)
    real = np.ascontiguousarray(real, dtype=np.float64).reshape(n, -1)
    a, b = whole.shape[1], real.shape[1]
    cells = np.empty((n, a + b), dtype=object)
    cells[:, :a] = np.array(list(map(str, whole.ravel().tolist())), dtype=object).reshape(n, a)
    distinct, where = np.unique(real.view(np.int64).ravel(), return_inverse=True)
    text = np.array(list(map(repr, distinct.view(np.float64).tolist())), dtype=object)
    cells[:, a:] = text[where.reshape(n, b)]
    row_format = row_format or " ".join(["%s"] * (a + b))
    return ["\n".join([row_format] * n) % tuple(cells.ravel().tolist())]


#: a trapezoidal load: element and local x's numbers, then local y's and z's on indented lines
_TRAPEZOID_ROW = "%s %s %s %s %s\n  %s %s %s %s\n  %s %s %s %s"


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
    out += _table(np.arange(1, n + 1), np.column_stack([model.nodes, model.node_radius]))
    restrained = np.flatnonzero(model.supports.any(axis=1))
    out += ["", f"{restrained.size}\t# number of nodes with reactions", "#.n x y z xx yy zz  1=fixed, 0=free"]
    out += _table(np.column_stack([restrained + 1, model.supports[restrained]]), np.zeros((restrained.size, 0)))
    out += ["", f"{m}\t# number of frame elements", "#.e n1 n2 Ax Asy Asz Jx Iy Iz E G roll density"]
    out += _table(np.column_stack([np.arange(1, m + 1), model.elements + 1]),
                  np.column_stack([model.area, model.shear_area_y, model.shear_area_z, model.torsion_j,
                                   model.inertia_y, model.inertia_z, model.youngs_modulus, model.shear_modulus,
                                   np.degrees(model.roll_rad), model.density]))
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
        out += _table(loaded + 1, c.nodal[loaded] if c.nodal is not None else np.zeros((0, 6)))
        out.append(f"{c.uniform_elements.size}\t# number of uniform loads")
        out += _table(c.uniform_elements + 1, c.uniform_loads)
        out.append(f"{c.trapezoid_elements.size}\t# number of trapezoidal loads")
        out += _table(c.trapezoid_elements + 1, c.trapezoid_loads.reshape(-1, 12), _TRAPEZOID_ROW)
        out.append(f"{c.point_elements.size}\t# number of internal point loads")
        out += _table(c.point_elements + 1, c.point_loads)
        out.append(f"{c.temperature_elements.size}\t# number of temperature loads")
        out += _table(c.temperature_elements + 1, c.temperature_loads)
        pres = np.flatnonzero(np.any(c.prescribed != 0, axis=1)) if c.prescribed is not None else np.zeros(0, int)
        out.append(f"{pres.size}\t# number of nodes with prescribed displacements")
        out += _table(pres + 1, c.prescribed[pres] if c.prescribed is not None else np.zeros((0, 6)))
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
        out += _table(heavy + 1, np.column_stack([model.node_mass[heavy], model.node_inertia[heavy]]))
        extra = np.flatnonzero(model.element_extra_mass != 0)
        out.append(f"{extra.size}\t# number of elements with extra mass")
        out += _table(extra + 1, model.element_extra_mass[extra])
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
