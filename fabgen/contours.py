"""Closed cut contours as arrays: bulge arcs, flattening, inside radii and facing edges.

The geometry under :mod:`fabgen.review`, vectorised over every ring of a file or part at once:
rings are (n, 3) arrays of vertices and DXF bulges [mm, -] (a bulge is tan(sweep / 4), positive
counter-clockwise), stacked end to end with :func:`ring_links` giving each vertex's neighbours.
Webs and slot widths come from edge samples paired in a k-d tree (:func:`facing_pairs`).
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from scipy.spatial import cKDTree

#: chord error of the flattened arcs [mm]
FLATTEN_MM = 2e-3
#: largest angle between a pairing chord and the two edge normals for a web or gap [rad]
FACING_RAD = math.radians(15.0)
#: candidate partners per edge sample [-]
NEAREST = 6
#: threads of the facing-pairs neighbour query (-1: every core; the same pairs on any number)
QUERY_WORKERS = -1
#: a vertex turning more than this is a sharp corner (radius 0) [rad]
SHARP_TURN_RAD = math.radians(25.0)
#: smaller turns are tangent joins (rounding on the 1 µm grid) [rad]
TANGENT_TURN_RAD = 0.02


def ring_links(lengths) -> tuple[np.ndarray, np.ndarray]:
    """Next and previous vertex of every vertex of rings stacked end to end (closed rings)."""
    lengths = np.asarray(lengths, dtype=np.int64)
    start = np.repeat(np.cumsum(lengths) - lengths, lengths)
    end = np.repeat(np.cumsum(lengths) - 1, lengths)
    idx = np.arange(int(lengths.sum()))
    nxt = np.where(idx == end, start, idx + 1)
    prv = np.where(idx == start, end, idx - 1)
    return nxt, prv


def bulge_arcs(xyb: np.ndarray, nxt: np.ndarray | None = None):
    """Per segment of closed bulge rings: start, end, centre, radius and signed sweep.

    xyb : (n, 3) vertices and bulges [mm, -], one ring or several stacked
    nxt : (n,) index of each vertex's successor (:func:`ring_links`); None: one ring
    Returns p0, p1 (n, 2) [mm], centre (n, 2) [mm] (NaN for a line), radius (n,) [mm] (inf for a
    line), sweep (n,) [rad], positive counter-clockwise.
    """
    p0 = xyb[:, :2]
    p1 = p0[nxt] if nxt is not None else np.roll(p0, -1, axis=0)
    b = xyb[:, 2]
    sweep = 4.0 * np.arctan(b)
    chord = p1 - p0
    c = np.hypot(chord[:, 0], chord[:, 1])
    arc = (np.abs(b) > 1e-12) & (c > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        radius = np.where(arc, c / (2.0 * np.abs(np.sin(sweep / 2.0))), np.inf)
        left = np.column_stack([-chord[:, 1], chord[:, 0]]) / np.where(c > 0, c, 1.0)[:, None]
        offset = np.where(arc, (c / 2.0) / np.tan(sweep / 2.0), np.nan)
    centre = (p0 + p1) / 2.0 + left * offset[:, None]
    return p0, p1, centre, radius, np.where(arc, sweep, 0.0)


def flatten_many(xybs: list[np.ndarray], tol_mm: float = FLATTEN_MM) -> list[np.ndarray]:
    """Closed bulge rings as points, arcs split to a chord error of ``tol_mm``, in one pass.

    xybs : (n_i, 3) rings [mm, -]; returns (m_i, 2) rings, no repeated end point [mm]
    """
    if not xybs:
        return []
    lengths = [len(x) for x in xybs]
    xyb = np.vstack(xybs)
    nxt, _ = ring_links(lengths)
    p0, _, centre, radius, sweep = bulge_arcs(xyb, nxt)
    with np.errstate(invalid="ignore", divide="ignore"):
        step = 2.0 * np.arccos(np.clip(1.0 - tol_mm / radius, -1.0, 1.0))
    n = np.where(sweep != 0.0, np.maximum(1, np.ceil(np.abs(sweep) / np.maximum(step, 1e-3))), 1)
    n = np.minimum(n, 4096).astype(np.int64)
    seg = np.repeat(np.arange(len(xyb)), n)
    k = np.arange(len(seg)) - np.repeat(np.cumsum(n) - n, n)
    t = k / n[seg]
    out = p0[seg].copy()
    arc = sweep[seg] != 0.0
    sa = seg[arc]
    a0 = np.arctan2(p0[sa, 1] - centre[sa, 1], p0[sa, 0] - centre[sa, 0])
    ang = a0 + t[arc] * sweep[sa]
    out[arc] = centre[sa] + radius[sa, None] * np.column_stack([np.cos(ang), np.sin(ang)])
    per_ring = np.add.reduceat(n, np.cumsum(lengths) - np.asarray(lengths))
    return np.split(out, np.cumsum(per_ring)[:-1])


def flatten_bulges(xyb: np.ndarray, closed: bool = True, tol_mm: float = FLATTEN_MM) -> np.ndarray:
    """One bulge polyline as points (an open one ends at its last vertex) [mm]; (n, 2)."""
    if len(xyb) == 0:
        return np.zeros((0, 2))
    if not closed:  # no closing arc: the points end at the last vertex
        xyb = xyb.copy()
        xyb[-1, 2] = 0.0
    return flatten_many([xyb], tol_mm)[0]


def circle_xyb(cx: float, cy: float, r: float) -> np.ndarray:
    """A circle as a two-arc bulge ring, counter-clockwise [mm]."""
    return np.array([[cx - r, cy, 1.0], [cx + r, cy, 1.0]])


def arc_xyb(cx, cy, r, a0_deg, a1_deg) -> np.ndarray:
    a0 = math.radians(a0_deg)
    sweep = (math.radians(a1_deg) - a0) % (2 * math.pi) or 2 * math.pi
    p = [(cx + r * math.cos(a0), cy + r * math.sin(a0)),
         (cx + r * math.cos(a0 + sweep), cy + r * math.sin(a0 + sweep))]
    return np.array([[p[0][0], p[0][1], math.tan(sweep / 4)], [p[1][0], p[1][1], 0.0]])


def polygons_of(rings: list[np.ndarray]) -> np.ndarray:
    """Filled shapely polygons of ragged (n_i, 2) rings, in one vectorised call [mm]."""
    if not rings:
        return np.array([], dtype=object)
    closed = [np.vstack([r, r[:1]]) for r in rings]
    idx = np.repeat(np.arange(len(closed)), [len(r) for r in closed])
    return shapely.polygons(shapely.linearrings(np.vstack(closed), indices=idx))


def signed_areas(rings: list[np.ndarray]) -> np.ndarray:
    """Shoelace areas of stacked (n_i, 2) rings, positive counter-clockwise [mm²]."""
    lengths = [len(r) for r in rings]
    xy = np.vstack(rings)
    nxt, _ = ring_links(lengths)
    cross = xy[:, 0] * xy[nxt, 1] - xy[nxt, 0] * xy[:, 1]
    return 0.5 * np.add.reduceat(cross, np.cumsum(lengths) - np.asarray(lengths))


def reverse_xyb(xyb: np.ndarray) -> np.ndarray:
    """The bulge ring run the other way; each bulge moves to its segment's new start."""
    rev = xyb[::-1].copy()
    rev[:, 2] = -np.roll(xyb[::-1, 2], -1)
    return rev


def inside_radii(xyb: np.ndarray, nxt: np.ndarray, prv: np.ndarray):
    """Material-side concave radii of stacked rings oriented with the material on their left.

    Returns (radii (k,) [mm], points (k, 2) [mm]): sharp corners give 0 at the vertex, concave
    arcs their radius at the arc's middle, corners of a flattened curve the radius of the circle
    tangent to both segments at their middles.
    """
    p0, p1, centre, radius, sweep = bulge_arcs(xyb, nxt)
    chord = p1 - p0
    length = np.hypot(chord[:, 0], chord[:, 1])
    heading = np.arctan2(chord[:, 1], chord[:, 0])
    start_dir, end_dir = heading - sweep / 2.0, heading + sweep / 2.0
    turn = (start_dir - end_dir[prv] + math.pi) % (2.0 * math.pi) - math.pi
    radii, pts = [], []
    right = turn < -TANGENT_TURN_RAD
    sharp = right & (-turn > SHARP_TURN_RAD)
    radii.append(np.zeros(int(sharp.sum())))
    pts.append(p0[sharp])
    soft = right & ~sharp
    both = np.minimum(length, length[prv])[soft] / 2.0
    radii.append(both / np.tan(-turn[soft] / 2.0))
    pts.append(p0[soft])
    arcs = sweep < 0.0
    if arcs.any():
        mid_ang = np.arctan2(p0[arcs, 1] - centre[arcs, 1], p0[arcs, 0] - centre[arcs, 0]) \
            + sweep[arcs] / 2.0
        radii.append(radius[arcs])
        pts.append(centre[arcs] + radius[arcs, None] * np.column_stack([np.cos(mid_ang),
                                                                        np.sin(mid_ang)]))
    return np.concatenate(radii), np.vstack(pts)


def edge_samples(rings: list[np.ndarray], step_mm: float):
    """Edge samples every ~``step_mm`` of arc length on rings oriented with the material on
    their left.

    Returns points (k, 2) [mm], inward unit normals (k, 2), ring index (k,), segment starts
    (m, 2), segment ends (m, 2) [mm], each sample's segment (k,), segment normals (m, 2) and
    each segment's ring (m,).
    """
    a = np.vstack(rings)
    b = np.vstack([np.roll(r, -1, axis=0) for r in rings])
    seg_ring = np.repeat(np.arange(len(rings)), [len(r) for r in rings])
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    ok = length > 1e-9
    a, b, d, length, seg_ring = a[ok], b[ok], d[ok], length[ok], seg_ring[ok]
    normal = np.column_stack([-d[:, 1], d[:, 0]]) / length[:, None]
    ring_len = np.bincount(seg_ring, weights=length, minlength=len(rings))
    n_ring = np.maximum(3, np.ceil(ring_len / step_mm)).astype(np.int64)
    ring_start = np.concatenate([[0.0], np.cumsum(ring_len)[:-1]])
    sample_ring = np.repeat(np.arange(len(rings)), n_ring)
    k = np.arange(len(sample_ring)) - np.repeat(np.cumsum(n_ring) - n_ring, n_ring)
    s = ring_start[sample_ring] + (k + 0.5) * (ring_len / n_ring)[sample_ring]
    cum = np.cumsum(length)
    seg = np.minimum(np.searchsorted(cum, s, side="right"), len(a) - 1)
    t = (s - (cum[seg] - length[seg])) / length[seg]
    pts = a[seg] + d[seg] * np.clip(t, 0.0, 1.0)[:, None]
    return pts, normal[seg], seg_ring[seg], a, b, seg, normal, seg_ring


def facing_pairs(pts, nrm, seg, a, b, seg_normal, reach_mm: float):
    """Each sample paired with segments within ``reach_mm`` that it faces, across material and
    across a void.

    Samples that face each other have nearly opposite normals, so the candidates are each
    sample's :data:`NEAREST` neighbours in (x, y, lam * normal) space, which keeps neighbours on
    the same edge out; the distance is then exact, point to segment.
    Returns i (q,), segment (q,), distance (q,) [mm], foot points (q, 2) [mm] and void (q,) bool
    (True: the two edges face across a void; False: across material).
    """
    lam = 1.5 * reach_mm
    radius = math.hypot(reach_mm, lam * 2.0 * math.sin(FACING_RAD + 1e-3))
    tree = cKDTree(np.column_stack([pts, -lam * nrm]))
    query = np.column_stack([pts, lam * nrm])
    parts = []
    for start in range(0, max(len(pts), 1), FACING_CHUNK):
        stop = min(len(pts), start + FACING_CHUNK)
        _, j = tree.query(query[start:stop], k=NEAREST, distance_upper_bound=radius,
                          workers=QUERY_WORKERS)
        parts.append(_facing_chunk(pts, nrm, seg, a, b, seg_normal, reach_mm, j, start, stop))
    return tuple(np.concatenate(p) for p in zip(*parts))


#: samples whose candidates are found and measured together in :func:`facing_pairs`: a chunk's
#: arrays (NEAREST candidates each) stay in the cache; one array per candidate of a large part
#: (madcat-2019-scale's spar sheet: 540 k samples, 3.2 M candidates) cost more in first
#: touches of fresh memory than in arithmetic (2.5 s against 0.8 s chunked, here)
FACING_CHUNK = 16_384


def _facing_chunk(pts, nrm, seg, a, b, seg_normal, reach_mm: float, j: np.ndarray,
                  start: int, stop: int):
    """:func:`facing_pairs` for samples [start, stop) (``j``: their candidates, (stop - start,
    NEAREST))."""
    i = np.repeat(np.arange(start, stop), NEAREST)
    j = j.ravel()
    found = j < len(pts)
    i, j = i[found], j[found]
    keep = seg[i] != seg[j]
    i, s = i[keep], seg[j[keep]]
    # by components (x, y): a sample's foot on the segment, its distance and direction
    px, py = pts[i, 0], pts[i, 1]
    ax, ay = a[s, 0], a[s, 1]
    abx, aby = b[s, 0] - ax, b[s, 1] - ay
    t = np.clip(((px - ax) * abx + (py - ay) * aby) / (abx * abx + aby * aby), 0.0, 1.0)
    fx, fy = ax + abx * t, ay + aby * t
    vx, vy = fx - px, fy - py
    dist = np.hypot(vx, vy)
    with np.errstate(invalid="ignore", divide="ignore"):
        ux, uy = vx / dist, vy / dist
    cos_f = math.cos(FACING_RAD)
    along_i = ux * nrm[i, 0] + uy * nrm[i, 1]
    along_s = ux * seg_normal[s, 0] + uy * seg_normal[s, 1]
    material = (along_i >= cos_f) & (-along_s >= cos_f)
    void = (-along_i >= cos_f) & (along_s >= cos_f)
    ok = np.flatnonzero((dist > 1e-9) & (dist <= reach_mm) & (material | void))
    return i[ok], s[ok], dist[ok], np.column_stack([fx[ok], fy[ok]]), void[ok]
