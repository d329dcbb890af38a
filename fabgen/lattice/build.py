"""Populate a labelled voxel grid with unit cells, merge shared nodes and struts, map conformally.

Everything is vectorised: node positions of all voxels of one cell type are generated at once in
integer quarter units, merged with ``np.unique`` on a single int64 key, and struts are
deduplicated the same way. The result is sorted lexicographically by (x, y, z) grid position, so
node numbering is the same as the reference models' (1-based there).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, Sequence

import numpy as np

from fabgen.errors import GeometryError
from fabgen.lattice.cells import CELLS, GRID


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, slots=True, kw_only=True)
class Lattice:
    """A strut graph.

    nodes : (n, 3) float64 [mm]
    struts : (s, 2) int64, node indices, first < second
    node_grid : (n, 3) int64 — lattice position in quarter cell units (cell (i, j, k) spans
        [4i, 4i + 4] x ...); the key nodes were merged on
    strut_cell : (s,) int64 — index into ``cells`` of the cell that owns the strut
    strut_family : (s,) int8 — :class:`~fabgen.lattice.cells.Family` (mid-plane of its cell)
    strut_cell_type : (s,) int8 — index into ``cell_types``
    cells : (c, 3) int64 — voxel indices of the populated cells
    cell_type : (c,) int8 — index into ``cell_types`` per cell
    cell_types : names of the cell types
    """

    nodes: np.ndarray
    struts: np.ndarray
    node_grid: np.ndarray
    strut_cell: np.ndarray
    strut_family: np.ndarray
    strut_cell_type: np.ndarray
    cells: np.ndarray
    cell_type: np.ndarray
    cell_types: tuple[str, ...]

    def __post_init__(self) -> None:
        for name in ("nodes", "struts", "node_grid", "strut_cell", "strut_family",
                     "strut_cell_type", "cells", "cell_type"):
            object.__setattr__(self, name, _ro(getattr(self, name)))

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    @property
    def n_struts(self) -> int:
        return len(self.struts)

    def strut_lengths(self) -> np.ndarray:
        """(s,) float64 [mm]."""
        return np.linalg.norm(self.nodes[self.struts[:, 1]] - self.nodes[self.struts[:, 0]], axis=1)

    def keep_struts(self, keep: np.ndarray) -> "Lattice":
        """A new lattice with only the struts where ``keep`` is True; unused nodes are dropped
        (the remaining nodes keep their relative order)."""
        keep = np.asarray(keep, dtype=bool)
        struts = self.struts[keep]
        used = np.zeros(self.n_nodes, dtype=bool)
        used[struts.ravel()] = True
        new_index = np.cumsum(used) - 1
        return replace(self, nodes=self.nodes[used], node_grid=self.node_grid[used],
                       struts=new_index[struts], strut_cell=self.strut_cell[keep],
                       strut_family=self.strut_family[keep],
                       strut_cell_type=self.strut_cell_type[keep])

    def with_nodes(self, nodes: np.ndarray) -> "Lattice":
        """The same graph with moved nodes (n, 3) [mm]."""
        nodes = np.asarray(nodes, dtype=np.float64)
        if nodes.shape != self.nodes.shape:
            raise ValueError(f"nodes must have shape {self.nodes.shape}, not {nodes.shape}")
        return replace(self, nodes=nodes)


def _grid_key(grid: np.ndarray, base: int) -> np.ndarray:
    """One int64 per (x, y, z) quarter-unit position, ordered lexicographically."""
    g = grid.astype(np.int64) + 1
    return (g[:, 0] * base + g[:, 1]) * base + g[:, 2]


def lookup_nodes(node_grid: np.ndarray, want: np.ndarray) -> np.ndarray:
    """Indices of the nodes at quarter-unit grid positions ``want`` (k, 3); -1 where absent."""
    node_grid = np.asarray(node_grid, dtype=np.int64)
    want = np.asarray(want, dtype=np.int64).reshape(-1, 3)
    if len(want) == 0:
        return np.zeros(0, np.int64)
    lo = np.minimum(node_grid.min(axis=0), want.min(axis=0))
    base = int(max((node_grid - lo).max(), (want - lo).max())) + 1

    def key(g: np.ndarray) -> np.ndarray:
        g = g - lo
        return (g[:, 0] * base + g[:, 1]) * base + g[:, 2]

    k = key(node_grid)
    order = np.argsort(k)
    kw = key(want)
    pos = np.clip(np.searchsorted(k[order], kw), 0, len(k) - 1)
    return np.where(k[order][pos] == kw, order[pos], -1)


def build_lattice(labels: np.ndarray, cell_types: Sequence[str], pitch_mm: float) -> Lattice:
    """Fill the voxels of ``labels`` with unit cells.

    labels : (nx, ny, nz) int — 0 empty, k >= 1 a cell of type ``cell_types[k - 1]``
    cell_types : names from :data:`fabgen.lattice.cells.CELLS`
    pitch_mm : cell edge [mm]; nodes are placed on the regular grid (see :func:`conformal_map`)
    """
    labels = np.asarray(labels)
    if labels.ndim != 3:
        raise ValueError("labels must be a 3-D array (nx, ny, nz)")
    unknown = [c for c in cell_types if c not in CELLS]
    if unknown:
        raise GeometryError(f"unknown cell type {unknown[0]!r} (known: {', '.join(CELLS)})")
    cells = np.argwhere(labels > 0).astype(np.int64)  # lexicographic voxel order
    if len(cells) == 0:
        raise GeometryError("the lattice has no populated cells")
    cell_type = (labels[tuple(cells.T)] - 1).astype(np.int8)
    if cell_type.max() >= len(cell_types):
        raise GeometryError(f"label {cell_type.max() + 1} has no cell type")
    node_pos, strut_ends, strut_owner, strut_fam, strut_type = [], [], [], [], []
    offset = 0
    for t, name in enumerate(cell_types):
        members = np.nonzero(cell_type == t)[0]
        if len(members) == 0:
            continue
        uc = CELLS[name]
        k = len(uc.nodes)
        pos = (GRID * cells[members])[:, None, :] + uc.nodes[None, :, :]  # (m, k, 3)
        node_pos.append(pos.reshape(-1, 3))
        local = offset + np.arange(len(members))[:, None, None] * k + uc.struts[None, :, :]
        strut_ends.append(local.reshape(-1, 2))
        strut_owner.append(np.repeat(members, len(uc.struts)))
        strut_fam.append(np.tile(uc.families, len(members)))
        strut_type.append(np.full(len(members) * len(uc.struts), t, dtype=np.int8))
        offset += len(members) * k
    pos = np.concatenate(node_pos)
    base = int(pos.max()) + 3
    keys, first, inverse = np.unique(_grid_key(pos, base), return_index=True, return_inverse=True)
    node_grid = pos[first]
    ends = np.sort(inverse[np.concatenate(strut_ends)], axis=1)
    if np.any(ends[:, 0] == ends[:, 1]):
        raise GeometryError("a unit cell produced a zero-length strut")
    skey = ends[:, 0] * len(keys) + ends[:, 1]
    _, sfirst = np.unique(skey, return_index=True)  # sorted by (a, b); first owner wins
    owner = np.concatenate(strut_owner)
    return Lattice(
        nodes=node_grid * (pitch_mm / GRID), struts=ends[sfirst], node_grid=node_grid,
        strut_cell=owner[sfirst], strut_family=np.concatenate(strut_fam)[sfirst],
        strut_cell_type=np.concatenate(strut_type)[sfirst], cells=cells, cell_type=cell_type,
        cell_types=tuple(cell_types))


def build_block(nx: int, ny: int | None = None, nz: int | None = None, *, cell: str = "cuboct",
                pitch_mm: float = 36.2) -> Lattice:
    """A full nx x ny x nz block of one cell type (ny, nz default to nx)."""
    labels = np.ones((nx, ny or nx, nz or nx), dtype=np.int8)
    return build_lattice(labels, [cell], pitch_mm)


def conformal_map(lattice: Lattice, z_of: Callable[[np.ndarray, np.ndarray], np.ndarray], *,
                  pitch_mm: float, x0_mm: float = 0.0, y0_mm: float = 0.0) -> Lattice:
    """Place nodes with x, y on the regular grid and z from a through-thickness map.

    z_of(x_mm, w) -> z_mm maps the thickness coordinate w in [0, nz] (cell units) at chordwise
    x to height; e.g. a one-layer wing maps w = 0, 1/2, 1 to the lower surface, the mid-plane
    and the upper surface. x = x0 + gx * P / 4, y = y0 + gy * P / 4.
    """
    g = lattice.node_grid.astype(np.float64) / GRID
    x = x0_mm + g[:, 0] * pitch_mm
    y = y0_mm + g[:, 1] * pitch_mm
    z = np.asarray(z_of(x, g[:, 2]), dtype=np.float64)
    return lattice.with_nodes(np.column_stack([x, y, z]))
