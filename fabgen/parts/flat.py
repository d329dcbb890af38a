"""The neutral flat part: what a waterjet cuts, independent of where it sits in the wing.

A :class:`FlatPart` holds the *nominal* cut geometry with sharp (mitred) corners. The tool path
that goes into a DXF is derived here, as closed "bulge rings": ``(n, 3) float64`` arrays of
``x [mm], y [mm], bulge`` (the DXF LWPOLYLINE convention: the bulge of vertex ``i`` describes the
segment from vertex ``i`` to vertex ``i + 1``; ``bulge = tan(sweep / 4)``, positive for a
counter-clockwise arc). Rings are oriented with the material on the left: exterior
counter-clockwise, holes clockwise. Every material-side concave corner (a right turn) is replaced
by a tangent arc of ``inside_radius_mm``.

With a kerf offset ``k`` (half the kerf) the tool path moves ``k`` away from the material: straight
edges shift by ``k``, convex material corners become arcs of radius ``k`` about the nominal corner
(the exact offset, the part corner stays sharp), concave fillets become concentric arcs of radius
``inside_radius_mm - k``, and round holes shrink to ``r - k``.

This module does geometry only; :mod:`fabgen.io.dxf` writes the rings.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np
import shapely
import shapely.ops
from shapely.geometry import Polygon

from fabgen.errors import GeometryError, SpecError
from fabgen.tolerance import tol

#: turns smaller than this are treated as straight (collinear vertex dropped) [rad]
COLLINEAR_RAD = tol.angle_rad
#: vertices closer than this are merged before filleting [mm]
MERGE_MM = tol.merge_mm
#: an arc that would move the contour less than this from the sharp corner is left out [mm]
#: (half the 1 µm output grid: below what the file can hold; e.g. turns under 5° at r = 0.5 mm)
NEGLIGIBLE_ARC_MM = 5e-4
#: a straight segment shorter than this between corners is dropped from a tool path [mm]
#: (ten steps of the 1 µm output grid: shorter ones have no direction once written)
SHORT_STRAIGHT_MM = 1e-2
#: relative slack on the inside radius before a shrunk fillet is an error [-]
RADIUS_RTOL = 1e-9


class CrampedCorner(GeometryError):
    """An inside corner too cramped for the minimum inside radius; ``point`` is where [mm]."""

    def __init__(self, message: str, point: tuple[float, float]) -> None:
        super().__init__(message)
        self.point = point

    def __reduce__(self):  # whole from a pickle (a forked child's error)
        return type(self), (str(self), self.point)


@dataclass(frozen=True, slots=True, kw_only=True)
class FlatPart:
    """One part type cut from flat sheet.

    part_id : short stable id, e.g. ``"RU03"``; used in every output
    outline : nominal material [mm] in part-local coordinates; cut-outs are interiors; corners sharp
    round_holes : (k, 3) float64 [mm] ``cx, cy, r`` of holes written as CIRCLE; inside the material
    inside_radius_mm : radius of the tangent arc put on every material-side concave corner [mm]
    quantity : number of instances to cut [-]
    label : text on the never-cut LABEL layer; empty means ``part_id``
    """

    part_id: str
    outline: Polygon
    round_holes: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    inside_radius_mm: float
    quantity: int
    label: str = ""
    #: derived geometry computed once per part (the part is immutable); not part of its identity
    _memo: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.part_id or not self.part_id.isprintable() or " " in self.part_id:
            raise SpecError(f"part id {self.part_id!r} must be a non-empty printable word")
        if not isinstance(self.outline, Polygon) or self.outline.is_empty:
            raise GeometryError(f"part {self.part_id}: outline must be a non-empty shapely Polygon")
        if not self.outline.is_valid:
            reason = shapely.is_valid_reason(self.outline)
            at = re.search(r"\[([-+0-9.eE]+) ([-+0-9.eE]+)\]", reason)
            if at is None:
                raise GeometryError(f"part {self.part_id}: outline is not valid ({reason})")
            # a self-intersection where features meet: cramped like a corner, and closed
            # around the point as one is (fabgen.parts.catalog)
            raise CrampedCorner(f"part {self.part_id}: outline is not valid ({reason})",
                                point=(float(at.group(1)), float(at.group(2))))
        if not (math.isfinite(self.inside_radius_mm) and self.inside_radius_mm > 0.0):
            raise SpecError(
                f"part {self.part_id}: inside_radius_mm must be > 0, got {self.inside_radius_mm}"
            )
        if not isinstance(self.quantity, (int, np.integer)) or self.quantity < 1:
            raise SpecError(f"part {self.part_id}: quantity must be an integer >= 1, got {self.quantity}")
        holes = np.array(self.round_holes, dtype=np.float64, copy=True).reshape(-1, 3)
        if not np.all(np.isfinite(holes)) or np.any(holes[:, 2] <= 0.0):
            raise GeometryError(f"part {self.part_id}: round holes need finite centres and r > 0")
        holes.setflags(write=False)
        object.__setattr__(self, "round_holes", holes)
        object.__setattr__(self, "outline", shapely.orient_polygons(self.outline, exterior_cw=False))
        self._check_round_holes()

    def _check_round_holes(self) -> None:
        holes = self.round_holes
        if len(holes) == 0:
            return
        inner = self.outline.buffer(-MERGE_MM, join_style="mitre")
        for i, (cx, cy, r) in enumerate(holes):
            disc = shapely.Point(cx, cy).buffer(r, quad_segs=32)
            if not inner.contains(disc):
                raise GeometryError(
                    f"part {self.part_id}: round hole {i} at ({cx:.3f}, {cy:.3f}) r={r:.3f} mm "
                    "does not lie inside the material"
                )
        d = np.hypot(holes[:, None, 0] - holes[None, :, 0], holes[:, None, 1] - holes[None, :, 1])
        rr = holes[:, None, 2] + holes[None, :, 2]
        np.fill_diagonal(d, np.inf)
        if np.any(d <= rr):
            i, j = np.argwhere(d <= rr)[0]
            raise GeometryError(f"part {self.part_id}: round holes {i} and {j} overlap or touch")

    # ------------------------------------------------------------------ derived geometry

    def id_mark(self):
        """Where this part's id is etched (:func:`fabgen.parts.marks.place_mark`, in the part's
        frame), or None where it has no room; computed once per part."""
        if "id_mark" not in self._memo:
            from fabgen.parts.marks import MARK_MARGIN_MM, place_mark

            self._memo["id_mark"] = place_mark(self.cut_polygon(tolerance_mm=0.01),
                                               self.label_text, MARK_MARGIN_MM)
        return self._memo["id_mark"]

    @property
    def label_text(self) -> str:
        """Text written on the LABEL layer: ``label`` or, when empty, ``part_id``."""
        return self.label or self.part_id

    @property
    def n_cutouts(self) -> int:
        """Number of inner contours: polygon interiors plus round holes [-]."""
        return len(self.outline.interiors) + len(self.round_holes)

    def bulge_rings(self, kerf_offset_mm: float = 0.0) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
        """Tool-path rings with fillets as arcs.

        kerf_offset_mm : distance the tool path moves away from the material (half kerf) [mm]

        Returns ``(exterior, interiors)``: each a read-only ``(n, 3) float64`` array of
        ``x [mm], y [mm], bulge`` (closed, no repeated end vertex); exterior counter-clockwise,
        interiors clockwise. Raises :class:`GeometryError` naming the part when a fillet of
        ``inside_radius_mm`` does not fit on its edges or the offset ring is not simple.
        """
        k = float(kerf_offset_mm)
        if not (math.isfinite(k) and k >= 0.0):
            raise SpecError(f"kerf_offset_mm must be >= 0, got {kerf_offset_mm}")
        key = ("bulge_rings", k)
        if key not in self._memo:
            self._memo[key] = self._bulge_rings(k)
        return self._memo[key]

    def _bulge_rings(self, k: float) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
        ext = fillet_ring(
            np.asarray(self.outline.exterior.coords), self.inside_radius_mm, k, f"{self.part_id} exterior"
        )
        ints = tuple(
            fillet_ring(np.asarray(r.coords), self.inside_radius_mm, k, f"{self.part_id} cut-out {i}")
            for i, r in enumerate(self.outline.interiors)
        )
        return ext, ints

    def tool_circles(self, kerf_offset_mm: float = 0.0) -> np.ndarray:
        """(k, 3) float64 [mm] round holes as cut: radius reduced by the kerf offset."""
        k = float(kerf_offset_mm)
        out = self.round_holes.copy()
        out[:, 2] -= k
        if np.any(out[:, 2] <= 0.0):
            raise GeometryError(
                f"part {self.part_id}: round hole radius {self.round_holes[:, 2].min():.3f} mm "
                f"is not larger than the kerf offset {k:.3f} mm"
            )
        out.setflags(write=False)
        return out

    def cut_polygon(self, tolerance_mm: float = 1e-3) -> Polygon:
        """The finished part [mm]: fillets applied, round holes removed, arcs flattened.

        tolerance_mm : largest distance between an arc and its chords [mm]
        """
        key = ("cut_polygon", float(tolerance_mm))
        if key in self._memo:
            return self._memo[key]
        ext, ints = self.bulge_rings()
        shell = flatten_bulge_ring(ext, tolerance_mm)
        holes = [flatten_bulge_ring(r, tolerance_mm) for r in ints]
        holes += [circle_points(cx, cy, r, tolerance_mm)[::-1] for cx, cy, r in self.round_holes]
        return self._memo.setdefault(key, Polygon(shell, holes))

    def label_spot(self, tolerance_mm: float = 0.05) -> tuple[float, float, float]:
        """A point well inside the material and its clearance: x, y, distance to the edge [mm].

        The pole of inaccessibility of :meth:`cut_polygon` (``tolerance_mm``), or a point on the
        surface where that falls outside; computed once per part.
        """
        key = ("label_spot", float(tolerance_mm))
        if key not in self._memo:
            poly = self.cut_polygon(tolerance_mm=tolerance_mm)
            pt = shapely.ops.polylabel(poly, tolerance=tolerance_mm)
            if not poly.contains(pt):
                pt = poly.representative_point()
            room = poly.boundary.distance(shapely.Point(pt))
            self._memo[key] = (float(pt.x), float(pt.y), float(room))
        return self._memo[key]

    @property
    def area_mm2(self) -> float:
        """Exact area of the finished part (fillets as true arcs, round holes removed) [mm²]."""
        if "area_mm2" not in self._memo:
            ext, ints = self.bulge_rings()
            area = bulge_ring_area(ext) + sum(bulge_ring_area(r) for r in ints)
            self._memo["area_mm2"] = float(area - math.pi * float(np.sum(self.round_holes[:, 2] ** 2)))
        return self._memo["area_mm2"]

    def footprint(self, tolerance_mm: float = 1e-2) -> Polygon:
        """The filleted exterior without cut-outs [mm]: what a nester must keep apart."""
        key = ("footprint", float(tolerance_mm))
        if key not in self._memo:
            ext, _ = self.bulge_rings()
            self._memo[key] = Polygon(flatten_bulge_ring(ext, tolerance_mm))
        return self._memo[key]


# ---------------------------------------------------------------------- ring kernels


def _next(a: np.ndarray) -> np.ndarray:
    """``a[i + 1]`` at ``i`` (cyclic along axis 0); ``np.roll(a, -1, axis=0)`` without its overhead."""
    return np.concatenate((a[1:], a[:1]))


def _prev(a: np.ndarray) -> np.ndarray:
    """``a[i - 1]`` at ``i`` (cyclic along axis 0)."""
    return np.concatenate((a[-1:], a[:-1]))


def _clean_ring(xy: np.ndarray) -> np.ndarray:
    """Drop the repeated end vertex, merged duplicates and collinear vertices."""
    pts = np.asarray(xy, dtype=np.float64)[:, :2]
    if len(pts) > 1 and np.allclose(pts[0], pts[-1], atol=MERGE_MM, rtol=0.0):
        pts = pts[:-1]
    changed = True
    while changed and len(pts) >= 3:
        changed = False
        nxt = _next(pts)
        keep = np.hypot(*(nxt - pts).T) > MERGE_MM
        if not keep.all():
            pts = pts[keep]
            changed = True
            continue
        d_in = pts - _prev(pts)
        d_out = _next(pts) - pts
        cross = d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0]
        dot = np.einsum("ij,ij->i", d_in, d_out)
        straight = (np.abs(np.arctan2(cross, dot)) < COLLINEAR_RAD)
        if straight.any():
            pts = pts[~straight]
            changed = True
    return pts


def fillet_ring(xy: np.ndarray, radius_mm: float, offset_mm: float, name: str) -> np.ndarray:
    """Bulge ring of a mitred ring with material on its left.

    xy : (n, 2) float64 [mm] ring vertices (a repeated end vertex is allowed)
    radius_mm : tangent-arc radius of every concave (right-turn) corner of the nominal ring [mm]
    offset_mm : tool-path offset to the right (away from the material) [mm], >= 0
    name : part and ring, for error messages

    Returns a read-only (m, 3) float64 array ``x [mm], y [mm], bulge``.
    """
    pts = _clean_ring(xy)
    while True:
        if len(pts) < 3:
            raise GeometryError(f"{name}: ring has fewer than 3 distinct vertices")
        geo = _corner_geometry(pts, radius_mm, name)
        collapsed = _collapse_blocking_edge(pts, geo, radius_mm)
        if collapsed is None:
            break
        pts = _clean_ring(collapsed)
    length, d, d_in, turn, concave, half_tan, r_vertex = geo
    bad = concave & (r_vertex < radius_mm * (1.0 - RADIUS_RTOL))
    if bad.any():
        i = int(np.flatnonzero(bad)[np.argmin(r_vertex[bad])])
        raise CrampedCorner(
            f"{name}: inside corner at ({pts[i, 0]:.3f}, {pts[i, 1]:.3f}) turns "
            f"{math.degrees(-turn[i]):.1f} deg between edges of {length[i - 1]:.3f} and "
            f"{length[i]:.3f} mm; the largest fillet that fits is {r_vertex[i]:.3f} mm, "
            f"below the minimum inside radius {radius_mm:.3f} mm",
            (float(pts[i, 0]), float(pts[i, 1])))
    ring = _merge_coincident(_corner_points(pts, geo, offset_mm))
    if offset_mm > 0.0 and not Polygon(flatten_bulge_ring(ring, 1e-3)).is_valid:
        raise GeometryError(f"{name}: tool path offset by {offset_mm:.3f} mm intersects itself")
    ring.setflags(write=False)
    return ring


def _corner_points(pts: np.ndarray, geo, k: float) -> np.ndarray:
    """The tool-path vertices of every corner, (m, 3) ``x, y, bulge`` (one or two per corner).

    Vectorised over the corners; the scalar trigonometry uses :mod:`math` per corner so that the
    result is bit-for-bit that of the corner-by-corner construction.
    """
    _, d, d_in, turn, concave, half_tan, r_vertex = geo
    n = len(pts)
    right = np.column_stack([d[:, 1], -d[:, 0]])
    right_in = _prev(right)
    a_turn = np.abs(turn)
    sec_m1 = np.array([1.0 / math.cos(a / 2.0) - 1.0 for a in a_turn.tolist()])
    first = pts.copy()  # the corner's first (or only) vertex
    second = np.zeros_like(pts)
    bulge = np.zeros(n)
    two = np.zeros(n, dtype=bool)  # the corner is an arc: a second vertex ends it
    if concave.any():
        rho = r_vertex - k
        q = pts + k * right_in - d_in * (k * half_tan)[:, None]  # offset lines meet here
        sharp = (rho <= MERGE_MM) | (rho * sec_m1 < NEGLIGIBLE_ARC_MM)
        arc = concave & ~sharp
        sel = concave & sharp
        first[sel] = q[sel]
        t = (rho * half_tan)[:, None]
        first[arc] = (q - d_in * t)[arc]
        second[arc] = (q + d * t)[arc]
        bulge[arc] = [-math.tan(a / 4.0) for a in a_turn[arc].tolist()]
        two |= arc
    if k > 0.0:
        convex = ~concave
        mitre = convex & (k * sec_m1 < NEGLIGIBLE_ARC_MM)
        arc = convex & ~mitre
        if mitre.any():
            cos_t = np.array([math.cos(a) for a in a_turn[mitre].tolist()])
            first[mitre] = pts[mitre] + k * (right_in[mitre] + right[mitre]) / (1.0 + cos_t)[:, None]
        first[arc] = (pts + k * right_in)[arc]
        second[arc] = (pts + k * right)[arc]
        bulge[arc] = [math.tan(a / 4.0) for a in turn[arc].tolist()]
        two |= arc
    count = np.where(two, 2, 1)
    out = np.zeros((int(count.sum()), 3))
    start = np.cumsum(count) - count
    out[start, :2] = first
    out[start, 2] = bulge
    out[start[two] + 1, :2] = second[two]
    return out


def _corner_geometry(pts: np.ndarray, radius_mm: float, name: str):
    """Edge lengths and directions, turns and the fillet radius that fits at each vertex."""
    seg = _next(pts) - pts  # edge i: pts[i] -> pts[i+1]
    length = np.hypot(seg[:, 0], seg[:, 1])
    d = seg / length[:, None]
    d_in = _prev(d)  # edge arriving at vertex i
    cross = d_in[:, 0] * d[:, 1] - d_in[:, 1] * d[:, 0]
    dot = np.einsum("ij,ij->i", d_in, d)
    turn = np.arctan2(cross, dot)  # > 0 left (convex material corner), < 0 right (concave)
    if np.any(np.abs(turn) > math.pi - 1e-6):
        i = int(np.argmax(np.abs(turn)))
        # a needle (of material or of void): no jet follows it; cramped like a corner, and
        # closed around the point as one is (fabgen.parts.catalog)
        raise CrampedCorner(f"{name}: ring reverses on itself at ({pts[i, 0]:.3f}, {pts[i, 1]:.3f})",
                            point=(float(pts[i, 0]), float(pts[i, 1])))
    concave = turn < 0.0
    half_tan = np.tan(np.abs(turn) / 2.0)
    # length of an edge one concave end may use: what the other end's full fillet leaves, but at
    # least half the edge (so two fillets on one edge never overlap)
    want = np.where(concave, radius_mm * half_tan, 0.0)  # trim of a full-radius fillet [mm]
    avail_out = length - np.minimum(_next(want), length / 2.0)  # on edge i, for vertex i
    avail_in = _prev(length - np.minimum(want, length / 2.0))  # on edge i-1, for vertex i
    with np.errstate(divide="ignore"):
        r_fit = np.minimum(avail_in, avail_out) / half_tan
    r_vertex = np.where(concave, np.minimum(radius_mm, r_fit), 0.0)
    return length, d, d_in, turn, concave, half_tan, r_vertex


def _collapse_blocking_edge(pts: np.ndarray, geo, radius_mm: float) -> np.ndarray | None:
    """Remove the shortest edge that keeps a fillet from fitting, if it is shorter than the radius.

    Such edges are artefacts of boolean operations (slivers next to a corner, flattened arcs of a
    radius close to ``radius_mm``); their two vertices become one corner at the intersection of
    the neighbouring edges (or their midpoint when that intersection is far away). Returns the new
    vertices, or None when nothing is to be collapsed.
    """
    length, d, _, _, concave, _, r_vertex = geo
    bad = concave & (r_vertex < radius_mm * (1.0 - RADIUS_RTOL))
    if not bad.any():
        return None
    n = len(pts)
    idx = np.flatnonzero(bad)
    cand = np.unique(np.concatenate([(idx - 1) % n, idx]))  # edges arriving at / leaving bad vertices
    cand = cand[length[cand] < radius_mm]
    if len(cand) == 0 or n <= 3:
        return None
    e = int(cand[np.argmin(length[cand])])  # edge pts[e] -> pts[e + 1]
    a, b = pts[e], pts[(e + 1) % n]
    u, v = d[(e - 1) % n], d[(e + 1) % n]  # directions of the neighbouring edges
    mid = (a + b) / 2.0
    den = u[0] * v[1] - u[1] * v[0]
    x = mid
    if abs(den) > 1e-12:
        t = ((b - a)[0] * v[1] - (b - a)[1] * v[0]) / den
        cand_x = a + t * u
        if np.hypot(*(cand_x - mid)) <= 2.0 * radius_mm:
            x = cand_x
    out = pts.copy()
    out[e] = x
    return np.delete(out, (e + 1) % n, axis=0)


def _merge_coincident(ring: np.ndarray) -> np.ndarray:
    """Drop straight segments too short to have a direction on the output grid (two fillets
    meeting almost exactly), keeping the later bulge: a 2 µm straight between two arcs, written
    on the 1 µm grid, would turn any way and read back as a sharp inside corner."""
    nxt = np.roll(ring[:, :2], -1, axis=0)
    length = np.hypot(nxt[:, 0] - ring[:, 0], nxt[:, 1] - ring[:, 1])
    keep = ~((length <= SHORT_STRAIGHT_MM) & (ring[:, 2] == 0.0))  # short straight i -> i + 1
    return ring[keep]


def bulge_arc_points(p0: np.ndarray, p1: np.ndarray, bulge: float, tolerance_mm: float) -> np.ndarray:
    """Points on the arc from ``p0`` to ``p1`` (excluding ``p1``), chord error <= tolerance [mm]."""
    chord = p1 - p0
    c = math.hypot(chord[0], chord[1])
    if bulge == 0.0 or c == 0.0:
        return p0[None, :]
    sweep = 4.0 * math.atan(bulge)  # signed
    r = c / (2.0 * abs(math.sin(sweep / 2.0)))
    # centre: from chord midpoint along the left normal for ccw arcs
    mid = (p0 + p1) / 2.0
    left = np.array([-chord[1], chord[0]]) / c
    h = r * math.cos(sweep / 2.0)  # signed distance midpoint -> centre along left (for ccw)
    centre = mid + left * h * math.copysign(1.0, sweep)
    step = 2.0 * math.acos(max(-1.0, 1.0 - tolerance_mm / r)) if r > tolerance_mm else math.pi / 2
    n = max(2, int(math.ceil(abs(sweep) / step)))
    a0 = math.atan2(p0[1] - centre[1], p0[0] - centre[0])
    ang = a0 + sweep * np.arange(n) / n
    pts = centre + r * np.column_stack([np.cos(ang), np.sin(ang)])
    pts[0] = p0
    return pts


def flatten_bulge_ring(ring: np.ndarray, tolerance_mm: float) -> np.ndarray:
    """(m, 2) float64 [mm] polyline of a bulge ring, arcs flattened to ``tolerance_mm``.

    :func:`bulge_arc_points` on every vertex, to the bit: each arc's few scalars by the same
    ``math`` calls, its points' angles and cosines for all arcs at once."""
    xy = np.asarray(ring[:, :2], dtype=np.float64)
    nxt = _next(xy)
    count = np.ones(len(ring), dtype=np.int64)
    arcs = []  # (vertex, centre x, centre y, radius, start angle, sweep, points)
    for i in np.flatnonzero(ring[:, 2] != 0.0).tolist():
        x0, y0 = float(xy[i, 0]), float(xy[i, 1])
        dx, dy = float(nxt[i, 0]) - x0, float(nxt[i, 1]) - y0
        c = math.hypot(dx, dy)
        if c == 0.0:
            continue
        sweep = 4.0 * math.atan(float(ring[i, 2]))
        r = c / (2.0 * abs(math.sin(sweep / 2.0)))
        h = r * math.cos(sweep / 2.0)
        s = math.copysign(1.0, sweep)
        cx = (x0 + float(nxt[i, 0])) / 2.0 + -dy / c * h * s
        cy = (y0 + float(nxt[i, 1])) / 2.0 + dx / c * h * s
        step = 2.0 * math.acos(max(-1.0, 1.0 - tolerance_mm / r)) if r > tolerance_mm else math.pi / 2
        n = max(2, int(math.ceil(abs(sweep) / step)))
        arcs.append((i, cx, cy, r, math.atan2(y0 - cy, x0 - cx), sweep, n))
        count[i] = n
    start = np.cumsum(count) - count
    out = np.empty((int(count.sum()), 2), dtype=np.float64)
    out[start] = xy  # every vertex starts its own piece (an arc's first point is its p0)
    if arcs:
        i, cx, cy, r, a0, sweep, n = (np.array(v) for v in zip(*arcs))
        k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)  # 0 .. n - 1 an arc
        ang = np.repeat(a0, n) + np.repeat(sweep, n) * k / np.repeat(n, n)
        rr = np.repeat(r, n)
        at = np.repeat(start[i], n) + k
        inner = k > 0
        out[at[inner], 0] = (np.repeat(cx, n) + rr * np.cos(ang))[inner]
        out[at[inner], 1] = (np.repeat(cy, n) + rr * np.sin(ang))[inner]
    return out


def bulge_ring_area(ring: np.ndarray) -> float:
    """Signed area of a bulge ring with true arcs [mm²] (positive counter-clockwise)."""
    xy = ring[:, :2]
    nxt = _next(xy)
    area = 0.5 * float(np.sum(xy[:, 0] * nxt[:, 1] - nxt[:, 0] * xy[:, 1]))
    b = ring[:, 2]
    arc = b != 0.0
    if arc.any():
        c = np.hypot(*(nxt[arc] - xy[arc]).T)
        sweep = 4.0 * np.arctan(b[arc])
        r = c / (2.0 * np.abs(np.sin(sweep / 2.0)))
        area += float(np.sum(np.sign(sweep) * 0.5 * r**2 * (np.abs(sweep) - np.sin(np.abs(sweep)))))
    return area


def circle_points(cx: float, cy: float, r: float, tolerance_mm: float) -> np.ndarray:
    """(m, 2) float64 [mm] counter-clockwise polygon inscribed in a circle, chord error <= tolerance."""
    step = 2.0 * math.acos(max(-1.0, 1.0 - tolerance_mm / r)) if r > tolerance_mm else math.pi / 2
    n = max(8, int(math.ceil(2.0 * math.pi / step)))
    ang = 2.0 * math.pi * np.arange(n) / n
    return np.column_stack([cx + r * np.cos(ang), cy + r * np.sin(ang)])
