"""The assembly order replayed on the placed solids: can a technician carry it out?

:func:`fabgen.bom.check_order` checks the order on the joint graph (every part in before the
joints it makes). This module checks it on the geometry (:class:`~fabgen.model3d.PlacedWing`),
step by step, in the order the parts go in (:attr:`fabgen.bom.Step.moves`):

* **Moves.** Every rigid part travels along its move's direction, from clear air (outside the
  whole wing's box) to its seat, without passing through a part already in place. The parts are
  prisms (:func:`fabgen.model3d._prisms`), the moves axis-aligned, so the test is exact in 2-D:
  a part moving in its own plane sweeps its outline along the move, and meets a crossing plate
  B where B's footprint in its plane (B's thickness x B's material within the part's slab),
  swept back along the move, overlaps the outline; a part moving along its normal sweeps its
  extent. Parallel plates use the exact sum of the obstacle's outline and the travel segment.
  Only a snap-fit's own barb may interfere: with a part it latches onto, the footprint is
  narrowed by the barb's depth on each face.
* **Held.** After every step each part in place is held: by the fixture (the spar sheet and the
  tube in the build stand), by a joint made that resists a pull (a tie, a snap-fit, a skin pin
  or detent, the tip cap's collar) with a held part, or by gravity into a seat on a held part in
  the step's orientation (``wing_up``): at a slot crossing the part above the seat rests on the
  one below, an untied half on the sheet it stands on, an upper bearing half on the tube. A
  step that turns the wing over first needs every part held by joints alone, as one piece.
* **Ties.** Both faces of every tie hole of a tie made in the step can be reached by a straight
  tool path from outside: from a point just beyond each face, one of the 26 lattice directions
  runs out of the wing through free space (the placed solids and skin strips voxelised at
  :data:`VOXEL_MM`, grown in their planes by half a voxel's diagonal, so a gap narrower than
  about two voxels is closed). On a ``"board"`` the board closes everything beyond it and the
  work is reached from above only; in the build stand from both sides. A porous truss connects
  every cell to the outside somewhere; a tie is made with a tool and an eye on it. This is
  line of sight, not hand room: a hole seen only through a gap (the sheet's tube gap, past the
  sheet's edge) counts as reachable.
* **Tube.** The tube goes in before any bearing half is placed (the halves then close round it);
  a tube slid in later would pass bearings whose halves are located only by their ties. On a
  wing more than one layer thick the lower halves are interior courses standing on the sheet
  below, interlocked with their stringers: cradles the tube slides along before the course above
  closes them.

A problem names the step, the part and where [mm]. Units: mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from fabgen.joints import KINDS, JointKind, JointSet
from fabgen.parts.features import swept

#: voxel edge of the free-space model for the tie check [mm]
VOXEL_MM = 2.0
#: where a tie's end is looked for beyond a tie hole's face: clear of the face's grown voxels
#: (half a voxel's diagonal and half a voxel) by half a millimetre [mm]
TIE_REACH_MM = VOXEL_MM * (0.5 + 0.5 * 2 ** 0.5) + 0.5
#: material of a crossing plate within this of a moving plate's faces is contact, not a clash:
#: the outlines are written on the 1 um grid (a plate bearing on another's end, the tip cap on
#: the spar sheet's end pads) [mm]
FACE_CONTACT_MM = 1e-3
#: slack on a barb's stated depth [mm]
BARB_SLACK_MM = 0.02

HOLDING = (JointKind.ZIP_TIE, JointKind.SNAP_FIT, JointKind.SKIN_PIN, JointKind.SKIN_DETENT,
           JointKind.TIP_TAB)


# ------------------------------------------------------------------------------ moves


def _axis_of(direction) -> tuple[int, float]:
    d = np.asarray(direction, dtype=np.float64)
    a = int(np.argmax(np.abs(d)))
    if abs(abs(d[a]) - 1.0) > 1e-9 or np.sum(np.abs(d)) - abs(d[a]) > 1e-9:
        raise ValueError(f"move direction {tuple(d)} is not along a wing axis")
    return a, float(np.sign(d[a]))


def _footprint(pr, b: int, na: int, slab, plane_a: tuple[int, int], narrow: float,
               shift: np.ndarray):
    """Prism B's material within a slab ``slab`` (lo, hi) [mm] along wing axis ``na`` (B's
    normal is not ``na``), seen in the plane ``plane_a`` (the other two axes) and swept by
    ``shift`` (2,) in that plane: B's thickness (narrowed by ``narrow`` on each face) x the
    intervals of B's section inside the slab along their common axis, each a box that a
    shift along an axis makes a longer box, merged where they meet (disjoint boxes: their
    union); None where B has none there."""
    nb = int(pr.normal[b])
    common = 3 - na - nb
    bx = tuple(int(v) for v in pr.axes[b])  # B's polygon axes: na and common, in some order
    big = 1e6
    s0, s1 = slab[0] + FACE_CONTACT_MM, slab[1] - FACE_CONTACT_MM  # a face touching is contact
    if bx[0] == na:
        clip, k = shapely.clip_by_rect(pr.polys[b], s0, -big, s1, big), 1
    else:
        clip, k = shapely.clip_by_rect(pr.polys[b], -big, s0, big, s1), 0
    parts = [g for g in shapely.get_parts(clip) if g.area > 1e-9]
    e0, e1 = pr.extent[b][0] + narrow, pr.extent[b][1] - narrow
    if not parts or e1 <= e0:
        return None
    bounds = shapely.bounds(np.array(parts, dtype=object))
    lo, hi = bounds[:, k], bounds[:, k + 2]
    s_c, s_n = shift[plane_a.index(common)], shift[plane_a.index(nb)]
    lo, hi = np.minimum(lo, lo + s_c), np.maximum(hi, hi + s_c)
    n0, n1 = min(e0, e0 + s_n), max(e1, e1 + s_n)
    order = np.argsort(lo, kind="stable")
    lo, hi = lo[order], np.maximum.accumulate(hi[order])
    start = np.r_[True, lo[1:] > hi[:-1]]  # a gap before it: a new box
    lo_m = lo[start]
    hi_m = np.maximum.reduceat(hi, np.flatnonzero(start))
    ranges = {nb: (np.full(len(lo_m), n0), np.full(len(lo_m), n1)), common: (lo_m, hi_m)}
    (x0, x1), (y0, y1) = ranges[plane_a[0]], ranges[plane_a[1]]
    boxes = shapely.box(x0, y0, x1, y1)
    return boxes[0] if len(boxes) == 1 else shapely.multipolygons(boxes)


def move_clashes(pr, boxes: np.ndarray, a: int, placed: list[int], direction,
                 travel_mm: float, barb: dict[int, float],
                 area_tol_mm2: float) -> list[tuple[int, np.ndarray]]:
    """The placed prisms that part ``a`` passes through as it travels ``travel_mm`` along
    ``direction`` into its seat, with where [mm]; ``barb``: obstacle -> barb depth allowed;
    an interference of less than ``area_tol_mm2`` in A's plane is contact (the fit check's
    overlap tolerance over the plate's thickness: what the seated parts may share)."""
    axis, sign = _axis_of(direction)
    lo, hi = boxes[a, :3].copy(), boxes[a, 3:].copy()  # A's box over its travel
    if sign > 0:
        lo[axis] -= travel_mm
    else:
        hi[axis] += travel_mm
    na = int(pr.normal[a])
    plane_a = tuple(int(v) for v in pr.axes[a])
    slab = pr.extent[a].copy()
    shift = np.zeros(2)
    if axis == na:  # along A's normal: A's outline through its swept slab
        slab = np.array([lo[na], hi[na]])
    else:  # in A's plane: the obstacles, seen from A, sweep along +direction
        shift[plane_a.index(axis)] = sign * travel_mm
    out = []
    for b in placed:
        if not (np.all(boxes[b, :3] < hi) and np.all(lo < boxes[b, 3:])):
            continue
        nb = int(pr.normal[b])
        box_a = pr.polys[a].bounds
        if nb == na:
            if min(slab[1], pr.extent[b][1]) - max(slab[0], pr.extent[b][0]) <= 1e-6:
                continue
            obstacle = pr.polys[b]
            if shift.any():
                # only what can reach A's box as it sweeps: clipped, then swept (exact)
                x0, y0, x1, y1 = box_a
                reach = (min(x0, x0 - shift[0]), min(y0, y0 - shift[1]),
                         max(x1, x1 - shift[0]), max(y1, y1 - shift[1]))
                obstacle = shapely.clip_by_rect(obstacle, *reach)
                if obstacle.is_empty:
                    continue
                obstacle = swept(obstacle, shift)
        else:
            obstacle = _footprint(pr, b, na, slab, plane_a, barb.get(b, 0.0), shift)
            if obstacle is None:
                continue
            if not shapely.intersects(shapely.box(*box_a), obstacle):
                continue
        inter = shapely.intersection(pr.polys[a], obstacle)
        if not inter.is_empty and inter.area > area_tol_mm2:
            c = inter.centroid
            where = np.full(3, np.nan)
            where[plane_a[0]], where[plane_a[1]] = c.x, c.y
            where[na] = pr.extent[a].mean()
            out.append((b, where))
    return out


# ------------------------------------------------------------------------------ held


@dataclass(frozen=True, slots=True)
class Contacts:
    """What each joint row does for holding, as solid/strip index pairs: ``hold`` (h, 2) with
    ``hold_row`` (h,): a tie, snap-fit, pin or detent, holding once its row is made;
    ``rest_up`` / ``rest_down`` (m, 2) (resting part, support) with the wing up or turned over:
    a resting contact acts once both parts are in."""

    hold: np.ndarray
    hold_row: np.ndarray
    rest_up: np.ndarray
    rest_down: np.ndarray

    def holding(self, made: np.ndarray) -> np.ndarray:
        return self.hold[made[self.hold_row]]

    def resting(self, up_z: float) -> np.ndarray:
        return self.rest_up if up_z > 0 else self.rest_down


def contacts(joints: JointSet, row_parts, index: dict[str, int]) -> Contacts:
    """The :class:`Contacts` of every joint row (once per replay)."""
    k = {kind: KINDS.index(kind) for kind in KINDS}
    holding = {k[j] for j in HOLDING}
    hold, hold_row, up, down = [], [], [], []
    name = joints.names
    for row in range(len(joints)):
        kind = int(joints.kind[row])
        ids = [index[n] for n in row_parts[row] if n in index]
        if kind in holding or (kind == k[JointKind.FOOT_ON_SHEET] and joints.tied[row]):
            hold += [(ids[0], i) for i in ids[1:]]
            hold_row += [row] * (len(ids) - 1)
        if kind == k[JointKind.SLOT_CROSSING] and len(ids) == 2:
            rib, cell = ids  # the part above the seat rests on the one below
            above = joints.sign[row] > 0
            up.append((rib, cell) if above else (cell, rib))
            down.append((cell, rib) if above else (rib, cell))
        elif kind == k[JointKind.FOOT_ON_SHEET]:
            hi, sheet, lo = joints.parts[row]
            if hi >= 0 and sheet >= 0:
                up.append((index[name[hi]], index[name[sheet]]))
            if lo >= 0 and sheet >= 0:
                down.append((index[name[lo]], index[name[sheet]]))
        elif kind == k[JointKind.BEARING] and len(ids) == 3:
            up.append((ids[0], ids[2]))
            down.append((ids[1], ids[2]))
    arr = lambda v: np.array(v, dtype=np.int64).reshape(-1, 2)  # noqa: E731
    return Contacts(hold=arr(hold), hold_row=np.array(hold_row, dtype=np.int64),
                    rest_up=arr(up), rest_down=arr(down))


def held_parts(n: int, present: np.ndarray, fixed: np.ndarray, hold: np.ndarray,
               rest: np.ndarray) -> np.ndarray:
    """(n,) bool: the parts held, from the ``fixed`` ones (bool (n,)) along holding joints
    (both ways) and resting contacts (support -> resting part), among the ``present``."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order

    root = n
    src = np.concatenate([hold[:, 0], hold[:, 1], rest[:, 1],
                          np.full(int(fixed.sum()), root)])
    dst = np.concatenate([hold[:, 1], hold[:, 0], rest[:, 0], np.flatnonzero(fixed)])
    keep = (src == root) | present[np.minimum(src, n - 1)] & (src < n)
    keep &= present[dst]
    g = coo_matrix((np.ones(int(keep.sum())), (src[keep], dst[keep])), shape=(n + 1, n + 1))
    order = breadth_first_order(g.tocsr(), root, directed=True, return_predecessors=False)
    out = np.zeros(n + 1, dtype=bool)
    out[order] = True
    return out[:n] & present


def one_piece(n: int, present: np.ndarray, hold: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """(n,) bool: the present parts not joined to the fixture (or, with none fixed, to the
    largest piece) by holding joints alone."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    keep = present[hold[:, 0]] & present[hold[:, 1]]
    g = coo_matrix((np.ones(int(keep.sum())), (hold[keep, 0], hold[keep, 1])), shape=(n, n))
    _, label = connected_components(g, directed=False)
    anchor = fixed & present
    if anchor.any():
        good = np.isin(label, label[anchor])
    else:
        counts = np.bincount(label[present], minlength=label.max() + 1)
        good = label == np.argmax(counts)
    return present & ~good


# ------------------------------------------------------------------------------ ties


def _grid_inside(polygon, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(i, j) of the grid points (xs[i], ys[j]) inside ``polygon`` (the even-odd rule between
    each row's edge crossings, :func:`fabgen.parts.marks.row_chords`), i-major as
    ``np.nonzero`` of the (len(xs), len(ys)) mask gives them."""
    from fabgen.parts.marks import row_chords

    if polygon.is_empty or not len(xs) or not len(ys):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    rows, lo, hi = row_chords(polygon, xs, ys)
    count = hi - lo
    i = np.repeat(lo - np.cumsum(count) + count, count) + np.arange(count.sum())
    j = np.repeat(rows, count)
    order = np.lexsort((j, i))
    return i[order], j[order]


class FreeSpace:
    """The placed solids voxelised at :data:`VOXEL_MM` (grown by half a voxel's diagonal), to
    find what free space reaches the outside."""

    def __init__(self, pr, boxes: np.ndarray, margin_voxels: int = 3):
        self.pr, self.boxes = pr, boxes
        h = VOXEL_MM
        self.origin = boxes[:, :3].min(axis=0) - margin_voxels * h
        top = boxes[:, 3:].max(axis=0) + margin_voxels * h
        self.shape = tuple(int(v) for v in np.ceil((top - self.origin) / h))
        self.occupied = np.zeros(self.shape, dtype=bool)
        self._cells: dict[int, np.ndarray] = {}

    def centre(self, i: np.ndarray, axis: int) -> np.ndarray:
        return self.origin[axis] + (np.asarray(i) + 0.5) * VOXEL_MM

    def cells(self, a: int) -> tuple[np.ndarray, ...]:
        """The voxel indices prism ``a`` occupies (grown)."""
        if a in self._cells:
            return self._cells[a]
        pr, h = self.pr, VOXEL_MM
        grow = h / 2 * np.sqrt(2.0)
        lo = np.floor((self.boxes[a, :3] - grow - self.origin) / h).astype(int)
        hi = np.ceil((self.boxes[a, 3:] + grow - self.origin) / h).astype(int)
        lo, hi = np.maximum(lo, 0), np.minimum(hi, self.shape)
        n_ax = int(pr.normal[a])
        u, v = (int(x) for x in pr.axes[a])
        iu, iv = np.arange(lo[u], hi[u]), np.arange(lo[v], hi[v])
        # (simplified first: the voxels are 2 mm; the fillets' fine polylines are not needed)
        grown = pr.polys[a].simplify(0.1 * h, preserve_topology=False).buffer(grow, quad_segs=2)
        gu, gv = _grid_inside(grown, self.centre(iu, u), self.centre(iv, v))
        e0, e1 = pr.extent[a]
        jn = np.arange(lo[n_ax], hi[n_ax])
        cn = self.centre(jn, n_ax)
        jn = jn[(cn > e0 - h / 2) & (cn < e1 + h / 2)]  # every voxel the plate reaches into
        idx = [None, None, None]
        idx[u] = np.repeat(iu[gu], len(jn))
        idx[v] = np.repeat(iv[gv], len(jn))
        idx[n_ax] = np.tile(jn, len(gu))
        self._cells[a] = tuple(idx)
        return self._cells[a]

    def place(self, a: int) -> None:
        self.occupied[self.cells(a)] = True

    def place_band(self, ring_xz: np.ndarray, y0: float, y1: float) -> None:
        """A film on the section ring (x, z) [mm] over y0..y1 (a skin strip), grown likewise."""
        h = VOXEL_MM
        grow = h / 2 * np.sqrt(2.0)
        band = shapely.LineString(ring_xz).simplify(0.1 * h, preserve_topology=False).buffer(
            grow, quad_segs=2)
        x0, z0, x1, z1 = band.bounds
        lo = np.maximum(np.floor((np.array([x0, y0, z0]) - self.origin) / h).astype(int), 0)
        hi = np.minimum(np.ceil((np.array([x1, y1, z1]) - self.origin) / h).astype(int) + 1,
                        self.shape)
        ix, iz = np.arange(lo[0], hi[0]), np.arange(lo[2], hi[2])
        gx, gz = _grid_inside(band, self.centre(ix, 0), self.centre(iz, 2))
        jy = np.arange(lo[1], hi[1])
        self.occupied[np.repeat(ix[gx], len(jy)), np.tile(jy, len(gx)),
                      np.repeat(iz[gz], len(jy))] = True

    def in_sight(self, points: np.ndarray, board: tuple[int, float, bool] | None = None,
                 up=(0.0, 0.0, 1.0), away: np.ndarray | None = None) -> np.ndarray:
        """(k,) bool: each point [mm] sees out of the grid along one of the 26 lattice
        directions through free voxels (a straight tool path from outside); ``board`` (axis,
        where, below): a board there, beyond which nothing is open, and the work reached from
        above it only (directions with a part along ``up``, the wing's up); ``away`` (k, 3):
        a unit vector per point, off the face it is beside (a point whose voxel the grown solids
        cover starts a voxel further along it)."""
        h = VOXEL_MM
        dirs = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
                         if (i, j, k) != (0, 0, 0)], dtype=np.float64)
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        if board is not None:
            dirs = dirs[dirs @ np.asarray(up, dtype=np.float64) > 1e-9]
        shape = np.array(self.shape)
        # the shortest ways out first (across the grid's thinnest extent): a point that sees out
        # along any direction is done, so the order changes nothing but the work
        dirs = dirs[np.argsort(np.abs(dirs) @ -(1.0 / shape), kind="stable")]
        q0 = np.asarray(points, dtype=np.float64)
        step = np.zeros_like(q0) if away is None else np.asarray(away, dtype=np.float64) * h
        p = np.concatenate([q0, q0 + step])
        owner = np.tile(np.arange(len(q0)), 2)
        start = np.clip(np.floor((p - self.origin) / h).astype(int), 0, shape - 1)
        free = ~self.occupied[tuple(start.T)]
        ok = np.zeros(len(p), dtype=bool)
        far = self.origin + shape * h
        for d in dirs:  # each direction vectorised over the points still unseen and the samples
            todo = np.flatnonzero(free & ~ok)
            if len(todo) == 0:
                break
            # samples every 0.8 voxel, as far as the first one out of the grid (beyond it
            # nothing is occupied, and the board, behind the work, is only farther away)
            moving = np.abs(d) > 1e-12
            exit_mm = np.min(np.where(d[moving] > 0, far[moving] - p[todo][:, moving],
                                      self.origin[moving] - p[todo][:, moving]) / d[moving],
                             axis=1)
            n_steps = int(np.ceil(max(float(exit_mm.max()), 0.0) / (0.8 * h))) + 1
            steps = np.arange(1, n_steps + 1) * (0.8 * h)
            for chunk in np.array_split(todo, max(1, len(todo) * n_steps // 4_000_000 + 1)):
                q = p[chunk, None, :] + steps[None, :, None] * d  # (k, s, 3)
                i = np.floor((q - self.origin) / h).astype(int)
                inside = np.all((i >= 0) & (i < shape), axis=2)
                ic = np.clip(i, 0, shape - 1)
                hit = self.occupied[ic[..., 0], ic[..., 1], ic[..., 2]] & inside
                if board is not None:
                    ax, at, below = board
                    hit |= (q[..., ax] <= at) if below else (q[..., ax] >= at)
                ok[chunk] = ~np.any(hit, axis=1)
            ok[np.isin(owner, owner[ok])] = True  # one start that sees out is enough
        return np.bincount(owner, weights=ok, minlength=len(q0)) > 0


def tie_exits(joints: JointSet, rows: np.ndarray, pr, index: dict[str, int],
              reach_mm: float) -> tuple[np.ndarray, list[tuple[int, str]], np.ndarray]:
    """The points [mm] just beyond both faces of every tie hole of the tie rows ``rows`` (feet
    tied on the sheet, nose and tail ties, the tip cap's tab pairs), with (row, part) for each,
    and the unit vector off the face for each."""
    sz = joints.sizes
    k_foot, k_tie = KINDS.index(JointKind.FOOT_ON_SHEET), KINDS.index(JointKind.ZIP_TIE)
    k_tab = KINDS.index(JointKind.TIP_TAB)
    z_mid = None
    pts, who, off = [], [], []
    tie_v = {k_foot: sz.tie_v, k_tie: sz.tie_v}
    if np.any(joints.kind[np.asarray(rows, dtype=np.int64)] == k_tab):
        from fabgen.tip_tabs import TipTabs

        tie_v[k_tab] = TipTabs.from_sizes(joints.sizes).hole_v
    for row in rows:
        kind = int(joints.kind[row])
        if not ((kind == k_foot and joints.tied[row]) or kind in (k_tie, k_tab)):
            continue
        halves = (joints.parts[row, 0], joints.parts[row, 2]) if kind == k_foot \
            else (joints.parts[row, 0], joints.parts[row, 1])
        for sign, half in zip((1.0, -1.0), halves):
            if half < 0:
                continue
            name = joints.names[half]
            a = index[name]
            n_ax = int(pr.normal[a])
            z_mid = joints.position_mm[row, 2] if z_mid is None else z_mid
            c = joints.position_mm[row].copy()
            c[2] = joints.position_mm[row, 2] + sign * tie_v[kind]
            c[n_ax] = pr.extent[a].mean()
            for s in (-1.0, 1.0):
                p = c.copy()
                p[n_ax] += s * (sz.sheet / 2 + reach_mm)
                pts.append(p)
                who.append((int(row), name))
                away = np.eye(3)[n_ax] * s
                if kind == k_tab:  # outboard of the plate: the tie comes in from the tip
                    away = (away + np.eye(3)[1]) / np.sqrt(2.0)
                off.append(away)
    return (np.array(pts, dtype=np.float64).reshape(-1, 3), who,
            np.array(off, dtype=np.float64).reshape(-1, 3))


# ------------------------------------------------------------------------------ replay


def replay(steps, placed, wing, joints: JointSet, row_parts, skin=None) -> tuple[str, ...]:
    """Why the order ``steps`` cannot be carried out on the placed solids (empty when it can);
    ``row_parts``: per joint row, the names it joins (:func:`fabgen.bom._graph`)."""
    from fabgen.model3d import _boxes, _prisms

    pr = _prisms(wing, placed)
    boxes = _boxes(pr)
    names = list(placed.names) + ([s.name for s in skin.strips] if skin is not None else [])
    index = {nm: i for i, nm in enumerate(names)}
    n = len(names)
    n_solid = len(placed.names)
    size = boxes[:, 3:].max(axis=0) - boxes[:, :3].min(axis=0)
    k_snap = KINDS.index(JointKind.SNAP_FIT)
    barbs: dict[tuple[int, int], float] = {}
    depth = joints.sizes.snap_barb + BARB_SLACK_MM
    for row in np.flatnonzero(joints.kind == k_snap):  # both cells where two butt under it
        rib = index[joints.names[joints.parts[row, 0]]]
        for i in joints.parts[row, 1:]:
            if i >= 0:
                cell = index[joints.names[i]]
                barbs[(rib, cell)] = barbs[(cell, rib)] = depth
    bearing = {index[joints.names[i]] for r in joints.of_kind(JointKind.BEARING)
               for i in joints.parts[r, :2] if i >= 0}
    # a lower bearing half on an interior course stands on the sheet below it, interlocked with
    # its stringers: a cradle the tube slides along, not a half located only by its ties
    cradles = {index[joints.names[joints.parts[r, 1]]] for r in joints.of_kind(JointKind.BEARING)
               if joints.instances[joints.parts[r, 1]].kind.is_inner}
    fixture_kinds = {"spar_sheet", "torque_tube"}
    fixed_kind = np.array([k in fixture_kinds for k in placed.kinds] + [False] * (n - n_solid))
    space = FreeSpace(pr, boxes)
    area_tol = wing.spec.joints.fit_overlap_mm3 / wing.spec.structure.sheet_thickness_mm
    present = np.zeros(n, dtype=bool)
    touch = contacts(joints, row_parts, index)
    made = np.zeros(len(joints), dtype=bool)
    problems: list[str] = []
    up_prev = None
    sz = joints.sizes
    for step in steps:
        label = f"step {step.number} ({step.title})"
        up = np.asarray(step.wing_up, dtype=np.float64)
        if up_prev is not None and not np.allclose(up, up_prev):
            hold = touch.holding(made)
            fixed = fixed_kind & (step.fixture == "build stand")
            loose = one_piece(n, present, hold, fixed)
            if loose.any():
                problems.append(f"{label} turns the wing over with {int(loose.sum())} part(s)"
                                f" held by nothing but gravity: {_few(names, loose)}")
        for mv in step.moves:
            if mv.part not in index:
                problems.append(f"{label}: {mv.part} is not a part of this wing")
                continue
            a = index[mv.part]
            if mv.direction is not None and a < n_solid:
                if mv.part == "tube":
                    early = sorted(b for b in bearing if present[b] and b not in cradles)
                    if early:
                        problems.append(f"{label}: the tube slides through {len(early)}"
                                        " bearing half(s) already in place"
                                        f" ({names[early[0]]}, ...), located only by their"
                                        " ties; put the tube in first, as the spine")
                axis, _ = _axis_of(mv.direction)
                travel = float(size[axis] + boxes[a, 3 + axis] - boxes[a, axis] + 1.0)
                placed_ids = [int(b) for b in np.flatnonzero(present[:n_solid])]
                barb = {b: d for (x, b), d in barbs.items() if x == a}
                for b, where in move_clashes(pr, boxes, a, placed_ids, mv.direction, travel,
                                             barb, area_tol):
                    problems.append(f"{label}: {mv.part} ({mv.type_id}) moving along"
                                    f" {_vec(mv.direction)} passes through {names[b]} at"
                                    f" ({where[0]:.1f}, {where[1]:.1f}, {where[2]:.1f}) mm")
                space.place(a)
            elif skin is not None and a >= n_solid:  # a film strip closes the cells it covers
                space.place_band(*_strip_band(skin, mv.part))
            present[a] = True
        made[np.asarray(step.joints, dtype=np.int64)] = True
        hold, rest = touch.holding(made), touch.resting(float(up[2]))
        if "tip_cap" in index and "tube" in index:  # the collar bolted to the cap grips the tube
            hold = np.vstack([hold, [[index["tip_cap"], index["tube"]]]])
        fixed = fixed_kind & present & (step.fixture == "build stand")
        if step.fixture == "board":  # what lies on the board is held by it
            low = boxes[:n_solid, 2] if up[2] > 0 else -boxes[:n_solid, 5]
            on = present[:n_solid] & (low <= low[present[:n_solid]].min() + 0.5)
            fixed = fixed | np.concatenate([on, np.zeros(n - n_solid, bool)])
        held = held_parts(n, present, fixed, hold, rest)
        if (present & ~held).any():
            problems.append(f"{label}: {int((present & ~held).sum())} part(s) held by nothing"
                            f" after it: {_few(names, present & ~held)}")
        pts, who, away = tie_exits(joints, np.asarray(step.joints), pr, index, TIE_REACH_MM)
        if len(pts):
            board = None
            if step.fixture == "board":
                solid_present = present[:n_solid]
                board = ((2, float(boxes[solid_present, 2].min()), True) if up[2] > 0
                         else (2, float(boxes[solid_present, 5].max()), False))
            ok = space.in_sight(pts, board, up, away)
            bad = sorted({w for w, good in zip(who, ok) if not good})
            if bad:
                row, part = bad[0]
                x, y, z = joints.position_mm[row]
                problems.append(f"{label}: {len(bad)} tie hole(s) cannot be reached from open"
                                f" space, the first in {part} at ({x:.1f}, {y:.1f}, {z:.1f})"
                                " mm")
        up_prev = up
    return tuple(problems)


def _strip_band(skin, name: str) -> tuple[np.ndarray, float, float]:
    """A strip (piece)'s section path (x, z) [mm] and its y range [mm] on the wing."""
    strip = next(s for s in skin.strips if s.name == name)
    st = skin.by_id()[strip.type_id]
    c = skin.curves[st.layer]
    u = c.s[(c.s >= st.u_start_mm) & (c.s <= st.u_start_mm + st.body_mm)]
    xz, _ = c.at(np.concatenate([[st.u_start_mm], u, [st.u_start_mm + st.body_mm]]))
    v = (-st.v_max_mm, -st.v_min_mm) if strip.mirrored else (st.v_min_mm, st.v_max_mm)
    return xz, strip.y_rib_mm + v[0], strip.y_rib_mm + v[1]


def _vec(d) -> str:
    return "(" + ", ".join(f"{v:g}" for v in d) + ")"


def _few(names, mask: np.ndarray) -> str:
    got = [names[i] for i in np.flatnonzero(mask)]
    return ", ".join(got[:5]) + (f", ... ({len(got)})" if len(got) > 5 else "")
