"""Surface caps: the strips of part material that run along the skin between a part's surface nodes.

A rib or stringer part is cut with a continuous cap along its outer edge (fabgen.parts.outline),
so in the frame model each cap is a chain of beams between the part's consecutive surface nodes:

* a rib cap joins surface nodes of one rib plane (same y) that are one cell apart in x;
* a stringer cap joins surface nodes of one stringer plane (same x) that are one cell apart in y.

A node takes part in a cap only if a strut of that part's family ends at it, from a cell type
that flat parts can be cut from (all of its struts in the cell's mid-planes: the cuboct), so
a plane without a part (the torque-tube column's stringer, a Kelvin region) gets no cap. Surface nodes are those on the
lattice's lowest and highest grid level (the conformal map puts them on the inset airfoil).
"""

from __future__ import annotations

import numpy as np

from fabgen.lattice.build import Lattice, lookup_nodes
from fabgen.lattice.cells import CELLS, GRID, Family


def surface_caps(lattice: Lattice) -> tuple[np.ndarray, np.ndarray]:
    """Cap segments of a lattice: (c, 2) node pairs (first < second) and (c,) int8 Family
    (RIB or STRINGER: the plane the cap lies in), rib caps first, each sorted by node pair."""
    g = lattice.node_grid
    surface = (g[:, 2] == g[:, 2].min()) | (g[:, 2] == g[:, 2].max())
    flat = np.array([bool(np.all(CELLS[c].families != Family.NONE)) for c in lattice.cell_types])
    cut = flat[lattice.strut_cell_type]
    pairs, families = [], []
    for family, step_axis in ((Family.RIB, 0), (Family.STRINGER, 1)):
        on_part = np.zeros(lattice.n_nodes, bool)
        on_part[lattice.struts[cut & (lattice.strut_family == family)].ravel()] = True
        start = np.flatnonzero(surface & on_part)
        step = np.zeros(3, np.int64)
        step[step_axis] = GRID
        end = lookup_nodes(g, g[start] + step)
        ok = end >= 0
        ok[ok] = on_part[end[ok]]
        seg = np.sort(np.column_stack([start[ok], end[ok]]), axis=1)
        seg = seg[np.lexsort((seg[:, 1], seg[:, 0]))]
        pairs.append(seg)
        families.append(np.full(len(seg), family, np.int8))
    return np.concatenate(pairs).astype(np.int64), np.concatenate(families)


def cap_lengths_mm(lattice: Lattice, caps: np.ndarray) -> np.ndarray:
    """(c,) straight node-to-node lengths of cap segments [mm]."""
    return np.linalg.norm(lattice.nodes[caps[:, 1]] - lattice.nodes[caps[:, 0]], axis=1)
