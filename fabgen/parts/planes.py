"""Decompose the wing lattice into planar part instances (DESIGN.md "Parts = planes").

Every cuboct strut lies in one mid-plane of its cell, so the struts fall into three families of
flat parts: ribs (y = const), stringers (x = const) and the horizontal (spar) sheets (z = a
layer's mid-plane). Ribs and stringers are cut at every layer's mid-plane into *courses*: an
L-layer wing has L + 1 courses per plane, numbered from the bottom: course 0 and course L are the
lower and upper surface halves (a one-layer wing's lower and upper halves), the L - 1 interior
courses between them rows of X shapes (the upper half of layer c - 1's diamonds with the lower
half of layer c's), standing on the sheet of layer c - 1 and hanging from the one of layer c.
Each layer's mid-plane holds one level of sheet, cut into its connected pieces (the torque-tube
column separates a front and a rear sheet in the tube's layer).

Each part instance carries its struts, its plane and the map from its 2-D coordinates (u, v)
[mm] to the wing frame, so every later stage (outline, DXF, 3-D model, BOM) uses the same
geometry. Only lattices of mid-plane struts are decomposed here.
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
    RIB_INNER = "RI"
    STRINGER_INNER = "SI"

    @property
    def is_upper(self) -> bool:
        return self in (Kind.RIB_UPPER, Kind.STRINGER_UPPER)

    @property
    def is_lower(self) -> bool:
        return self in (Kind.RIB_LOWER, Kind.STRINGER_LOWER)

    @property
    def is_inner(self) -> bool:
        """An interior course of a wing more than one layer thick (between two sheets)."""
        return self in (Kind.RIB_INNER, Kind.STRINGER_INNER)

    @property
    def family(self) -> Family:
        """The lattice family whose plane the part lies in."""
        return {Kind.RIB_UPPER: Family.RIB, Kind.RIB_LOWER: Family.RIB,
                Kind.RIB_INNER: Family.RIB, Kind.STRINGER_UPPER: Family.STRINGER,
                Kind.STRINGER_LOWER: Family.STRINGER, Kind.STRINGER_INNER: Family.STRINGER,
                Kind.SPAR_SHEET: Family.SPAR}[self]


def course_kind(family: Family, course: int, n_layers: int) -> Kind:
    """The kind of a rib or stringer course (0 .. n_layers, from the bottom)."""
    rib = family == Family.RIB
    if course == n_layers:
        return Kind.RIB_UPPER if rib else Kind.STRINGER_UPPER
    if course == 0:
        return Kind.RIB_LOWER if rib else Kind.STRINGER_LOWER
    return Kind.RIB_INNER if rib else Kind.STRINGER_INNER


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
    course : a rib or stringer part's course (0 the lower surface half .. n_layers the upper),
        a sheet's level (the layer whose mid-plane it lies in)
    stacked : the wing is more than one layer thick (the course is part of the part's name)
    """

    kind: Kind
    index: int
    frame: PlaneFrame
    struts: np.ndarray
    piece: int = -1
    span_mm: tuple[float, float] | None = None
    course: int = 0
    stacked: bool = False


X, Y, Z = np.eye(3)


def _stringer_cells(lat, grid, kind: Kind, index: int, frame: PlaneFrame,
                    struts: np.ndarray, **more) -> list[PartInstance]:
    """A stringer half cut at the interior rib planes into one piece per cell: each strut goes
    to the piece its midpoint lies in (a strut never crosses a rib plane: the planes run through
    the crossing nodes)."""
    ribs = grid.rib_positions_mm()
    cuts = ribs[1:-1]
    mid_y = lat.nodes[lat.struts[struts]].mean(axis=1)[:, 1]
    piece = np.searchsorted(cuts, mid_y)
    edges = np.concatenate([[-np.inf], cuts, [np.inf]])
    return [PartInstance(kind=kind, index=index, frame=frame, struts=struts[piece == k],
                         piece=int(k), span_mm=(float(edges[k]), float(edges[k + 1])), **more)
            for k in np.unique(piece)]


def decompose(wing: WingGeometry) -> tuple[PartInstance, ...]:
    """All part instances of the wing lattice, in a stable order: the rib and stringer courses
    (by family, plane, then course from the top surface half down, as a one-layer wing's upper
    half before its lower), then the sheet pieces level by level from the bottom."""
    lat, grid = wing.lattice, wing.grid
    n_layers = grid.n_layers
    if np.any(lat.strut_family == Family.NONE):
        kinds = sorted({lat.cell_types[t] for t in np.unique(lat.strut_cell_type[lat.strut_family
                                                                                == Family.NONE])})
        raise GeometryError(f"cell type(s) {', '.join(kinds)}: struts outside the cell mid-planes"
                            " cannot be cut as flat parts")
    g = lat.node_grid
    a, b = lat.struts[:, 0], lat.struts[:, 1]
    # a rib or stringer strut runs between a layer's mid-plane and a node plane: its course is
    # the node plane's (w = GRID c), the lower end at w = GRID c - GRID/2 or at GRID c
    course = (np.minimum(g[a, 2], g[b, 2]) + GRID // 2) // GRID
    fam = lat.strut_family
    stacked = n_layers > 1
    parts: list[PartInstance] = []

    # group the rib and stringer struts by (family, plane, course) in one sort: no scan per plane
    plane = np.where(fam == Family.RIB, g[a, 1] // GRID, g[a, 0] // GRID)  # rib j / column i
    sel = np.flatnonzero((fam == Family.RIB) | (fam == Family.STRINGER))
    order = sel[np.lexsort((-course[sel], plane[sel], fam[sel] != Family.RIB))]
    key = np.column_stack([fam[order], plane[order], course[order]])
    starts = np.flatnonzero(np.r_[True, np.any(key[1:] != key[:-1], axis=1)])
    for group in np.split(order, starts[1:]):
        if len(group) == 0:
            continue
        s0 = group[0]
        kind = course_kind(Family(int(fam[s0])), int(course[s0]), n_layers)
        more = dict(course=int(course[s0]), stacked=stacked)
        if fam[s0] == Family.RIB:
            # (u, v) = (x, z)
            frame = PlaneFrame(origin=np.array([0.0, float(lat.nodes[a[s0], 1]), 0.0]), e_u=X,
                               e_v=Z)
        else:
            # (u, v) = (y, z), seen from the leading edge: e_u x e_v = -x (towards the nose)
            frame = PlaneFrame(origin=np.array([float(lat.nodes[a[s0], 0]), 0.0, 0.0]), e_u=Y,
                               e_v=Z)
        if fam[s0] == Family.STRINGER and wing.spec.joints.stringer_cells:
            parts += _stringer_cells(lat, grid, kind, int(plane[s0]), frame, np.sort(group),
                                     **more)
        else:
            parts.append(PartInstance(kind=kind, index=int(plane[s0]), frame=frame,
                                      struts=np.sort(group), **more))

    spar = np.nonzero(fam == Family.SPAR)[0]
    if len(spar):
        n = lat.n_nodes
        adj = coo_matrix((np.ones(len(spar)), (a[spar], b[spar])), shape=(n, n))
        _, label = connected_components(adj, directed=False)
        piece = label[a[spar]]
        level = g[a[spar], 2] // GRID  # the layer whose mid-plane the sheet lies in
        z_sheet = grid.layer_mid_planes_mm()
        for lev in np.unique(level):
            mine = level == lev
            # number the pieces from the leading edge
            order = sorted(np.unique(piece[mine]),
                           key=lambda k: lat.nodes[a[spar][piece == k], 0].min())
            frame = PlaneFrame(origin=np.array([0.0, 0.0, float(z_sheet[lev])]), e_u=X,
                               e_v=Y)  # (u, v) = (x, y)
            for number, k in enumerate(order):
                parts.append(PartInstance(kind=Kind.SPAR_SHEET, index=number, frame=frame,
                                          struts=spar[piece == k], course=int(lev),
                                          stacked=stacked))
    return tuple(parts)
