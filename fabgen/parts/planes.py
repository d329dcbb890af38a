"""Decompose the wing lattice into planar part instances (DESIGN.md "Parts = planes").

Every cuboct strut lies in one mid-plane of its cell, so the struts fall into three families of
flat parts: ribs (y = const), stringers (x = const) and the spar sheet (z = z_mid). Ribs and
stringers are split at the mid-plane into an upper and a lower half; the spar sheet is cut into
its connected pieces (the torque-tube column separates a front and a rear sheet).

Each part instance carries its struts, its plane and the map from its 2-D coordinates (u, v)
[mm] to the wing frame, so every later stage (outline, DXF, 3-D model, BOM) uses the same
geometry. Only one-layer lattices of mid-plane struts are decomposed here.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from fabgen.errors import GeometryError
from fabgen.lattice.cells import GRID, Family
from fabgen.wing import WingGeometry


class Kind(enum.Enum):
    """Part kinds; the value is the id prefix."""

    RIB_UPPER = "RU"
    RIB_LOWER = "RL"
    STRINGER_UPPER = "SU"
    STRINGER_LOWER = "SL"
    SPAR_SHEET = "SP"

    @property
    def is_upper(self) -> bool:
        return self in (Kind.RIB_UPPER, Kind.STRINGER_UPPER)

    @property
    def is_lower(self) -> bool:
        return self in (Kind.RIB_LOWER, Kind.STRINGER_LOWER)

    @property
    def family(self) -> Family:
        """The lattice family whose plane the part lies in."""
        return {Kind.RIB_UPPER: Family.RIB, Kind.RIB_LOWER: Family.RIB,
                Kind.STRINGER_UPPER: Family.STRINGER, Kind.STRINGER_LOWER: Family.STRINGER,
                Kind.SPAR_SHEET: Family.SPAR}[self]


@dataclass(frozen=True, slots=True, kw_only=True)
class PlaneFrame:
    """Maps part coordinates (u, v) [mm] to the wing frame: p = origin + u * e_u + v * e_v;
    the plate's thickness runs along e_n = e_u x e_v, centred on the plane."""

    origin: np.ndarray
    e_u: np.ndarray
    e_v: np.ndarray

    def to_wing(self, uv: np.ndarray) -> np.ndarray:
        """(k, 2) [mm] part coordinates -> (k, 3) [mm] wing coordinates."""
        uv = np.asarray(uv, dtype=np.float64)
        return self.origin + uv[:, :1] * self.e_u + uv[:, 1:2] * self.e_v

    def to_part(self, xyz: np.ndarray) -> np.ndarray:
        """(k, 3) wing coordinates -> (k, 2) part coordinates (projection onto the plane)."""
        d = np.asarray(xyz, dtype=np.float64) - self.origin
        return np.column_stack([d @ self.e_u, d @ self.e_v])

    @property
    def normal(self) -> np.ndarray:
        return np.cross(self.e_u, self.e_v)

    def matrix(self) -> np.ndarray:
        """4 x 4 homogeneous transform from (u, v, w, 1) to wing coordinates."""
        m = np.eye(4)
        m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = self.e_u, self.e_v, self.normal, self.origin
        return m


@dataclass(frozen=True, slots=True, kw_only=True)
class PartInstance:
    """One physical part in the wing.

    kind : what it is
    index : rib index j, stringer column i, or spar piece number
    frame : its plane
    struts : (s,) int64 indices into the lattice's struts
    piece : a stringer cell's number along its half (``joints.stringer_cells``), else -1
    span_mm : (lo, hi) [mm] along the part's u a piece is cut to (rib planes; +-inf at the
        half's ends); None for a whole part
    """

    kind: Kind
    index: int
    frame: PlaneFrame
    struts: np.ndarray
    piece: int = -1
    span_mm: tuple[float, float] | None = None


X, Y, Z = np.eye(3)


def _stringer_cells(lat, grid, kind: Kind, index: int, frame: PlaneFrame,
                    struts: np.ndarray) -> list[PartInstance]:
    """A stringer half cut at the interior rib planes into one piece per cell: each strut goes
    to the piece its midpoint lies in (a strut never crosses a rib plane: the planes run through
    the crossing nodes)."""
    ribs = grid.rib_positions_mm()
    cuts = ribs[1:-1]
    mid_y = lat.nodes[lat.struts[struts]].mean(axis=1)[:, 1]
    piece = np.searchsorted(cuts, mid_y)
    edges = np.concatenate([[-np.inf], cuts, [np.inf]])
    return [PartInstance(kind=kind, index=index, frame=frame, struts=struts[piece == k],
                         piece=int(k), span_mm=(float(edges[k]), float(edges[k + 1])))
            for k in np.unique(piece)]


def decompose(wing: WingGeometry) -> tuple[PartInstance, ...]:
    """All part instances of a one-layer wing lattice, in a stable order."""
    lat, grid = wing.lattice, wing.grid
    if grid.n_layers != 1:
        raise GeometryError(f"lattice.layers = {grid.n_layers}: flat parts are made for one-layer"
                            " lattices only (the frame model and checks work for any)")
    if np.any(lat.strut_family == Family.NONE):
        kinds = sorted({lat.cell_types[t] for t in np.unique(lat.strut_cell_type[lat.strut_family
                                                                                == Family.NONE])})
        raise GeometryError(f"cell type(s) {', '.join(kinds)}: struts outside the cell mid-planes"
                            " cannot be cut as flat parts")
    g = lat.node_grid
    a, b = lat.struts[:, 0], lat.struts[:, 1]
    w_hi = np.maximum(g[a, 2], g[b, 2])  # 4 for the upper half, 2 for the lower or mid-plane
    upper = w_hi == GRID
    fam = lat.strut_family
    parts: list[PartInstance] = []
    z_mid = grid.z_mid_mm

    # group the rib and stringer struts by (family, plane, half) in one sort: no scan per plane
    plane = np.where(fam == Family.RIB, g[a, 1] // GRID, g[a, 0] // GRID)  # rib j / column i
    sel = np.flatnonzero((fam == Family.RIB) | (fam == Family.STRINGER))
    order = sel[np.lexsort((~upper[sel], plane[sel], fam[sel] != Family.RIB))]
    key = np.column_stack([fam[order], plane[order], upper[order]])
    starts = np.flatnonzero(np.r_[True, np.any(key[1:] != key[:-1], axis=1)])
    for group in np.split(order, starts[1:]):
        if len(group) == 0:
            continue
        s0 = group[0]
        if fam[s0] == Family.RIB:
            # (u, v) = (x, z)
            frame = PlaneFrame(origin=np.array([0.0, float(lat.nodes[a[s0], 1]), 0.0]), e_u=X,
                               e_v=Z)
            kind = Kind.RIB_UPPER if upper[s0] else Kind.RIB_LOWER
        else:
            # (u, v) = (y, z), seen from the leading edge: e_u x e_v = -x (towards the nose)
            frame = PlaneFrame(origin=np.array([float(lat.nodes[a[s0], 0]), 0.0, 0.0]), e_u=Y,
                               e_v=Z)
            kind = Kind.STRINGER_UPPER if upper[s0] else Kind.STRINGER_LOWER
        if fam[s0] == Family.STRINGER and wing.spec.joints.stringer_cells:
            parts += _stringer_cells(lat, grid, kind, int(plane[s0]), frame, np.sort(group))
        else:
            parts.append(PartInstance(kind=kind, index=int(plane[s0]), frame=frame,
                                      struts=np.sort(group)))

    spar = np.nonzero(fam == Family.SPAR)[0]
    if len(spar):
        n = lat.n_nodes
        adj = coo_matrix((np.ones(len(spar)), (a[spar], b[spar])), shape=(n, n))
        _, label = connected_components(adj, directed=False)
        piece = label[a[spar]]
        # number the pieces from the leading edge
        order = sorted(np.unique(piece), key=lambda k: lat.nodes[a[spar][piece == k], 0].min())
        frame = PlaneFrame(origin=np.array([0.0, 0.0, z_mid]), e_u=X, e_v=Y)  # (u, v) = (x, y)
        for number, k in enumerate(order):
            parts.append(PartInstance(kind=Kind.SPAR_SHEET, index=number, frame=frame,
                                      struts=spar[piece == k]))
    return tuple(parts)
