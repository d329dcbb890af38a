"""The unit-cell library, as data.

A unit cell is a set of node positions in cell units (the cell is [0, 1]^3) and a list of struts
between them. Positions are multiples of 1/4, stored as integers in quarter units (``GRID`` = 4)
so that neighbouring cells share nodes exactly and the builder can merge them with integer keys.
Definitions follow pfea's (PRIOR_ART.md section 1.4); each is re-derived here from a rule and the
rule is what the tests check.
"""

from __future__ import annotations

import enum
import itertools
from dataclasses import dataclass

import numpy as np

GRID = 4  # quarter units per cell edge


class Family(enum.IntEnum):
    """The mid-plane of its cell a strut lies in (the part family that cuts it)."""

    NONE = -1  # not in a mid-plane (e.g. Kelvin, octet face struts)
    STRINGER = 0  # x = const (spanwise-vertical plane)
    RIB = 1  # y = const (chordwise-vertical plane)
    SPAR = 2  # z = const (the mid-plane sheet)


@dataclass(frozen=True, slots=True)
class UnitCell:
    """nodes : (k, 3) int64 [quarter cell units]; struts : (s, 2) int64 local node indices."""

    name: str
    nodes: np.ndarray
    struts: np.ndarray

    def __post_init__(self) -> None:
        for a in (self.nodes, self.struts):
            a.setflags(write=False)

    @property
    def families(self) -> np.ndarray:
        """(s,) int8 :class:`Family` of each strut: the axis along which both ends sit on the
        cell's mid-plane (coordinate 2 in quarter units); NONE when not in exactly one."""
        a, b = self.nodes[self.struts[:, 0]], self.nodes[self.struts[:, 1]]
        on_mid = (a == GRID // 2) & (b == GRID // 2)
        fam = np.full(len(self.struts), Family.NONE, dtype=np.int8)
        one = on_mid.sum(axis=1) == 1
        fam[one] = np.argmax(on_mid[one], axis=1)
        return fam


def _pairs_at_distance(nodes: np.ndarray, dist2: int) -> np.ndarray:
    """All node pairs (i < j, lexicographic) at squared distance ``dist2`` [quarter units^2]."""
    d2 = ((nodes[:, None, :] - nodes[None, :, :]) ** 2).sum(axis=2)
    i, j = np.nonzero(np.triu(d2 == dist2, k=1))
    return np.column_stack([i, j]).astype(np.int64)


def _sorted_nodes(points: list[tuple[int, int, int]]) -> np.ndarray:
    return np.array(sorted(set(points)), dtype=np.int64)


def cuboct() -> UnitCell:
    """Vertex-connected octahedra: 6 face-centre nodes, 12 struts of length P/sqrt(2).

    Node order as pfea: -x, -y, -z, +x, +y, +z; struts = every pair except opposite ones.
    """
    h = GRID // 2
    nodes = np.array([(0, h, h), (h, 0, h), (h, h, 0), (GRID, h, h), (h, GRID, h), (h, h, GRID)],
                     dtype=np.int64)
    struts = _pairs_at_distance(nodes, 2 * h * h)
    return UnitCell("cuboct", nodes, struts)


def octet() -> UnitCell:
    """FCC octet truss: 8 corners + 6 face centres, 36 struts of length P/sqrt(2)."""
    h = GRID // 2
    corners = [(x, y, z) for x, y, z in itertools.product((0, GRID), repeat=3)]
    faces = [(0, h, h), (GRID, h, h), (h, 0, h), (h, GRID, h), (h, h, 0), (h, h, GRID)]
    nodes = _sorted_nodes(corners + faces)
    return UnitCell("octet", nodes, _pairs_at_distance(nodes, 2 * h * h))


def kelvin() -> UnitCell:
    """Truncated octahedron: 24 nodes (one coordinate on a face, one at 1/4 or 3/4, one at 1/2),
    36 struts of length P/(2 sqrt(2))."""
    q, h = GRID // 4, GRID // 2
    pts = []
    for face_axis, quarter_axis in itertools.permutations(range(3), 2):
        half_axis = 3 - face_axis - quarter_axis
        for f in (0, GRID):
            for s in (q, GRID - q):
                p = [0, 0, 0]
                p[face_axis], p[quarter_axis], p[half_axis] = f, s, h
                pts.append(tuple(p))
    nodes = _sorted_nodes(pts)
    return UnitCell("kelvin", nodes, _pairs_at_distance(nodes, 2 * q * q))


def cubic() -> UnitCell:
    """Body centre joined to the 6 face centres: 7 nodes, 6 struts of length P/2."""
    h = GRID // 2
    nodes = _sorted_nodes([(h, h, h), (0, h, h), (GRID, h, h), (h, 0, h), (h, GRID, h),
                           (h, h, 0), (h, h, GRID)])
    centre = int(np.nonzero((nodes == h).all(axis=1))[0][0])
    struts = np.array([(min(centre, k), max(centre, k)) for k in range(len(nodes)) if k != centre],
                      dtype=np.int64)
    return UnitCell("cubic", nodes, struts)


CELLS: dict[str, UnitCell] = {c.name: c for c in (cuboct(), octet(), kelvin(), cubic())}
