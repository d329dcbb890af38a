"""Surface caps: the strips of part material that run along the skin between a part's surface nodes.

A rib or stringer part is cut with a continuous cap along its outer edge (fabgen.parts.outline),
so in the frame model each cap is a chain of beams between the part's consecutive surface nodes:

* a rib cap joins surface nodes of one rib plane (same y) that are one cell apart in x;
* a stringer cap joins surface nodes of one stringer plane (same x) that are one cell apart in y.

A node takes part in a cap only if a strut of that part's family ends at it, so a plane without
a part (the torque-tube column's stringer, say) gets no cap. Surface nodes are those on the
lattice's lowest and highest grid level (the conformal map puts them on the inset airfoil).
"""

from __future__ import annotations

import numpy as np

from fabgen.lattice.build import Lattice
from fabgen.lattice.cells import GRID, Family


def lookup_nodes(node_grid: np.ndarray, want: np.ndarray) -> np.ndarray:
    """Indices of the nodes at quarter-unit grid positions ``want`` (k, 3); -1 where absent."""
    want = np.asarray(want, dtype=np.int64).reshape(-1, 3)
    if len(want) == 0:
        return np.zeros(0, np.int64)
    base = int(max(node_grid.max(), want.max())) + 3

    def key(g: np.ndarray) -> np.ndarray:
        g = g.astype(np.int64) + 1
        return (g[:, 0] * base + g[:, 1]) * base + g[:, 2]

    k = key(node_grid)
    order = np.argsort(k)
    kw = key(want)
    pos = np.clip(np.searchsorted(k[order], kw), 0, len(k) - 1)
    return np.where(k[order][pos] == kw, order[pos], -1)


def surface_caps(lattice: Lattice) -> tuple[np.ndarray, np.ndarray]:
    """Cap segments of a lattice: (c, 2) node pairs (first < second) and (c,) int8 Family
    (RIB or STRINGER: the plane the cap lies in), rib caps first, each sorted by node pair."""
    g = lattice.node_grid
    surface = (g[:, 2] == g[:, 2].min()) | (g[:, 2] == g[:, 2].max())
    pairs, families = [], []
    for family, step_axis in ((Family.RIB, 0), (Family.STRINGER, 1)):
        on_part = np.zeros(lattice.n_nodes, bool)
        on_part[lattice.struts[lattice.strut_family == family].ravel()] = True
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
