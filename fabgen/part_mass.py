"""Where the cut parts' extra material sits: their joint mass lumped at the nearest lattice node.

A part weighs more than its struts and caps (pads, nose and tail pieces, bearings). For the
modes that mass belongs where it is: the rib's nose at the leading-edge node, a pad at the node
it surrounds. Each part's material outside its struts and caps (the outline minus the struts and
caps buffered to their widths, minus the round holes) is sampled on a regular grid in the
part's own plane and every sample goes to the nearest of the part's nodes; the shares are then
scaled so that each instance's lumped mass is exactly its outline mass minus the mass of its
struts and caps in the frame model (never negative).

The hardware the joint records take (a cable tie per tied foot and per nose or tail tie, a
retaining pin per skin pin site; ``assembly.zip_tie_mass_g``, ``assembly.pin_mass_g``, the BOM's
items) sits at the lattice node nearest its joint (:func:`hardware_node_mass_kg`).
"""

from __future__ import annotations

import numpy as np
import shapely

from fabgen.mass import mass_kg
from fabgen.parts.marks import row_chords
from fabgen.wing import cap_widths_mm, strut_plan_area_mm2, strut_widths_mm
from scipy.spatial import cKDTree

#: sample spacing in the part plane [mm]; the nearest-node shares converge well below 1 %
SAMPLE_MM = 0.5
#: grid points over a part's box at most: a bigger part is sampled as much coarser as that
#: takes (madcat-2019-scale's 1.4 x 2.1 m sheet level: 1.7 mm against its 76 mm pitch; every
#: part of the one-layer templates is sampled at SAMPLE_MM)
MAX_SAMPLES = 1_000_000


def _excess_samples(outline, round_holes: np.ndarray, segments: np.ndarray,
                    width: np.ndarray) -> np.ndarray:
    """(k, 2) grid points [mm] in ``outline`` but outside the ``segments`` (s, 2, 2) buffered to
    their widths (s,) and the round holes (cx, cy, r); :data:`SAMPLE_MM` apart, or as far as
    keeps them within :data:`MAX_SAMPLES` over the outline's box."""
    x0, y0, x1, y1 = outline.bounds
    step = max(SAMPLE_MM, float(np.sqrt((x1 - x0) * (y1 - y0) / MAX_SAMPLES)))
    gx = np.arange(x0 + step / 2, x1, step)
    gy = np.arange(y0 + step / 2, y1, step)
    framed = shapely.union_all(shapely.buffer(shapely.linestrings(segments), np.asarray(width) / 2,
                                              cap_style="square", join_style="mitre"))
    excess = shapely.difference(outline, framed)
    if excess.is_empty:
        return np.zeros((0, 2))
    # the grid points inside, row by row between the edge crossings (the even-odd rule), in
    # the x-major order of the whole grid
    rows, lo, hi = row_chords(excess, gx, gy)
    count = hi - lo
    ix = np.repeat(lo - np.cumsum(count) + count, count) + np.arange(count.sum())
    iy = np.repeat(rows, count)
    order = np.lexsort((iy, ix))
    pts = np.column_stack([gx[ix[order]], gy[iy[order]]])
    shapely.prepare(excess)
    pts = pts[shapely.contains_xy(excess, pts[:, 0], pts[:, 1])]  # not on an edge
    return _outside_holes(pts, np.asarray(round_holes, dtype=np.float64).reshape(-1, 3))


def _outside_holes(pts: np.ndarray, holes: np.ndarray) -> np.ndarray:
    """The points (k, 2) farther than its radius from every hole's centre (cx, cy, r) [mm],
    in order: each hole's test, ``hypot(x - cx, y - cy) > r``, made only on the points a
    k-d tree finds near it (within the radius and a nanometre)."""
    if not len(holes) or not len(pts):
        return pts
    near = cKDTree(pts).query_ball_point(holes[:, :2], holes[:, 2] + 1e-6)
    count = np.array([len(i) for i in near], dtype=np.int64)
    if not count.sum():
        return pts
    idx = np.concatenate([np.asarray(i, dtype=np.int64) for i in near])
    hole = np.repeat(np.arange(len(holes)), count)
    inside = ~(np.hypot(pts[idx, 0] - holes[hole, 0], pts[idx, 1] - holes[hole, 1])
               > holes[hole, 2])
    keep = np.ones(len(pts), dtype=bool)
    keep[idx[inside]] = False
    return pts[keep]


def joint_node_mass_kg(wing, catalog, caps: np.ndarray, cap_family: np.ndarray) -> np.ndarray:
    """(n_lattice_nodes,) [kg]: every part instance's material beyond its struts and caps, at
    its nearest node (see the module docstring). ``caps`` (c, 2) / ``cap_family`` (c,) are the
    frame model's surface caps (:func:`fabgen.lattice.caps.surface_caps`)."""
    lat = wing.lattice
    st, mat = wing.spec.structure, wing.spec.material
    kg_per_mm2 = mass_kg(st.sheet_thickness_mm, mat.density_kg_m3)
    strut_len = lat.strut_lengths()
    strut_w = strut_widths_mm(wing.spec, lat)
    cap_len = np.linalg.norm(lat.nodes[caps[:, 1]] - lat.nodes[caps[:, 0]], axis=1)
    cap_w = cap_widths_mm(wing.spec, cap_family)
    out = np.zeros(lat.n_nodes)
    for ptype in catalog.types:
        flat = ptype.flat
        outline_kg = flat.area_mm2 * kg_per_mm2
        samples = None
        place = ptype.placements()
        for inst, m in zip(ptype.instances, place):  # same shape, moved or turned over
            nodes = np.unique(lat.struts[inst.struts].ravel())
            mine = np.isin(caps, nodes).all(axis=1) & (cap_family == inst.kind.family)
            framed_kg = (strut_plan_area_mm2(strut_len[inst.struts], strut_w[inst.struts])
                         + np.sum(cap_len[mine] * cap_w[mine])) * kg_per_mm2
            extra = outline_kg - framed_kg
            node_uv = inst.frame.to_part(lat.nodes[nodes])
            if samples is None:  # the type's outline is in its first instance's coordinates
                ends = np.concatenate([lat.struts[inst.struts], caps[mine]])
                seg = inst.frame.to_part(lat.nodes[ends].reshape(-1, 3)).reshape(-1, 2, 2)
                widths = np.concatenate([strut_w[inst.struts], cap_w[mine]])
                samples = _excess_samples(flat.outline, flat.round_holes, seg, widths)
            if extra <= 0:
                continue
            if len(samples) == 0:  # nothing outside the struts: spread evenly
                out[nodes] += extra / len(nodes)
                continue
            # the type's samples placed on this instance, in its own plane's coordinates
            wing_xyz = samples @ m[:3, :2].T + m[:3, 3]
            _, nearest = cKDTree(node_uv).query(inst.frame.to_part(wing_xyz))
            out[nodes] += extra * np.bincount(nearest, minlength=len(nodes)) / len(samples)
    return out


def hardware_each_g(spec) -> dict:
    """{JointKind: g} what one tied joint of each kind takes: a cable tie per tied foot, per
    nose or tail tie and per tip cap tab pair, a retaining pin per skin pin site. The BOM and
    the modes read this."""
    from fabgen.joints import JointKind

    a = spec.assembly
    return {JointKind.FOOT_ON_SHEET: a.zip_tie_mass_g, JointKind.ZIP_TIE: a.zip_tie_mass_g,
            JointKind.TIP_TAB: a.zip_tie_mass_g, JointKind.SKIN_PIN: a.pin_mass_g}


def hardware_node_mass_kg(wing, joints) -> np.ndarray:
    """(n_lattice_nodes,) [kg]: every cable tie and retaining pin the joint records take (the
    BOM's count), at the lattice node nearest its joint."""
    from fabgen.joints import KINDS

    each_g = np.zeros(len(KINDS))
    for kind, g in hardware_each_g(wing.spec).items():
        each_g[KINDS.index(kind)] = g
    row_g = np.where(joints.tied, each_g[joints.kind], 0.0)
    rows = np.flatnonzero(row_g > 0)
    out = np.zeros(wing.lattice.n_nodes)
    if rows.size:
        _, near = cKDTree(wing.lattice.nodes).query(joints.position_mm[rows])
        np.add.at(out, near, row_g[rows] * 1e-3)
    return out
