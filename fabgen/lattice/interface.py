"""Transition rules between cell types that share no node across a common face.

A cuboct cell has one node per face, at the face centre (1/2, 1/2, 0) (so have the octet and the
cubic cell: *face-centred* cells); a Kelvin cell has four per face, at (1/4, 1/2, 0),
(1/2, 1/4, 0), (3/4, 1/2, 0), (1/2, 3/4, 0) (the corners of its square face). Tiled side by side
the two share no node, so :func:`~fabgen.lattice.build.build_lattice` gives disconnected pieces.
The rule here (:func:`join_kelvin`): at every face shared by a face-centred cell and a Kelvin
cell, four *connector* struts of length P/4 run in the face plane from the face-centre node to
the Kelvin square's four nodes (a "spider" inside the square). No node is added or moved; the
connectors have the struts' section.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from fabgen.errors import GeometryError
from fabgen.lattice.build import Lattice, lookup_nodes
from fabgen.lattice.cells import CELLS, GRID, Family


def _type_mask(lattice: Lattice, names: tuple[str, ...]) -> np.ndarray:
    """(c,) bool: cells whose type is one of ``names``."""
    types = np.array(lattice.cell_types, dtype=object)
    return np.isin(lattice.cell_type, np.flatnonzero(np.isin(types, names)))


def _face_centred() -> tuple[str, ...]:
    """Cell types with a node at every face centre (cuboct, octet, cubic)."""
    h = GRID // 2
    centres = {(0, h, h), (h, 0, h), (h, h, 0), (GRID, h, h), (h, GRID, h), (h, h, GRID)}
    return tuple(name for name, cell in CELLS.items()
                 if centres <= {tuple(int(v) for v in p) for p in cell.nodes})


def _cell_index_grid(cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dense (nx+2, ny+2, nz+2) grid of cell indices (-1 empty) with a one-voxel empty margin,
    and the voxel offset that maps a cell's voxel index to the grid (``cells - lo + 1``)."""
    lo = cells.min(axis=0)
    grid = np.full(tuple(cells.max(axis=0) - lo + 3), -1, dtype=np.int64)
    grid[tuple((cells - lo + 1).T)] = np.arange(len(cells))
    return grid, lo - 1


def kelvin_faces(lattice: Lattice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Faces shared by a face-centred cell (cuboct, octet, cubic) and a Kelvin cell.

    Returns centre : (f, 3) int64 face-centre positions [quarter cell units], axis : (f,) int64
    the face normal (0 x, 1 y, 2 z), owner : (f,) int64 the face-centred cell (index into
    ``lattice.cells``).
    """
    is_cub, is_kel = _type_mask(lattice, _face_centred()), _type_mask(lattice, ("kelvin",))
    empty = np.zeros((0, 3), np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64)
    if not (is_cub.any() and is_kel.any()):
        return empty
    grid, origin = _cell_index_grid(lattice.cells)
    kind = np.where(grid < 0, 0, np.where(is_cub[grid], 1, np.where(is_kel[grid], 2, 0)))
    centres, axes, owners = [], [], []
    for axis in range(3):  # three face orientations, each fully vectorised
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[axis], hi[axis] = slice(0, -1), slice(1, None)
        a, b = kind[tuple(lo)], kind[tuple(hi)]  # the cell below / above each face
        pair = ((a == 1) & (b == 2)) | ((a == 2) & (b == 1))
        below = np.argwhere(pair)  # voxel index (in grid) of the lower cell of each face
        above = below.copy()
        above[:, axis] += 1
        cub_vox = np.where((a[pair] == 1)[:, None], below, above)
        centre = GRID * (below + origin) + GRID // 2
        centre[:, axis] += GRID // 2  # the face between the two cells
        centres.append(centre)
        axes.append(np.full(len(below), axis, dtype=np.int64))
        owners.append(grid[tuple(cub_vox.T)])
    return np.concatenate(centres), np.concatenate(axes), np.concatenate(owners)


def join_kelvin(lattice: Lattice) -> Lattice:
    """The lattice with connector struts at every face between a face-centred cell and a Kelvin
    cell (see the module docstring).

    Each such face gets 4 struts of length P/4 from the face-centre node to the Kelvin face
    nodes, with strut_family NONE, strut_cell the face-centred cell and strut_cell_type its type.
    Struts stay sorted by (first, second) node index with first < second, as
    :func:`~fabgen.lattice.build.build_lattice` leaves them; struts already present are kept
    (so joining twice changes nothing). Nodes are unchanged.
    """
    centre, axis, owner = kelvin_faces(lattice)
    if len(centre) == 0:
        return lattice
    # in-plane offsets (+-1 quarter unit along each of the two axes in the face plane)
    in_plane = np.array([[(a + 1) % 3, (a + 2) % 3] for a in range(3)])[axis]  # (f, 2)
    step = np.zeros((len(centre), 4, 3), dtype=np.int64)
    f = np.arange(len(centre))[:, None]
    step[f, [0, 1], in_plane[:, [0, 0]]] = [1, -1]
    step[f, [2, 3], in_plane[:, [1, 1]]] = [1, -1]
    ends = np.concatenate([centre[:, None, :].repeat(4, axis=1), centre[:, None, :] + step], axis=2)
    idx = lookup_nodes(lattice.node_grid, ends.reshape(-1, 3)).reshape(-1, 2)
    if np.any(idx < 0):
        bad = ends.reshape(-1, 3)[np.flatnonzero(idx.ravel() < 0)[0]]
        raise GeometryError(f"Kelvin transition face has no node at grid position {bad.tolist()}")
    new = np.sort(idx, axis=1)
    struts = np.concatenate([lattice.struts, new])
    key = struts[:, 0] * lattice.n_nodes + struts[:, 1]
    _, first = np.unique(key, return_index=True)  # sorted by (a, b); an existing strut wins
    owner4 = np.repeat(owner, 4)
    return replace(
        lattice, struts=struts[first],
        strut_cell=np.concatenate([lattice.strut_cell, owner4])[first],
        strut_family=np.concatenate([lattice.strut_family,
                                     np.full(len(new), Family.NONE, dtype=np.int8)])[first],
        strut_cell_type=np.concatenate([lattice.strut_cell_type,
                                        lattice.cell_type[owner4].astype(np.int8)])[first])


def component_count(lattice: Lattice) -> int:
    """Number of connected components of the strut graph (isolated nodes count as one each)."""
    n = lattice.n_nodes
    s = lattice.struts
    adj = sp.coo_matrix((np.ones(len(s)), (s[:, 0], s[:, 1])), shape=(n, n))
    return int(connected_components(adj, directed=False)[0])
