"""Element matrices for all elements at once (no Python loop over elements).

Local DOF order per element: node 1 (ux uy uz rx ry rz), node 2 (same), in the element's local
axes. The formulas follow Frame3DD (H. Gavin) so that results match it digit for digit; see
``shared/reference/FRAME3DD_NOTES.md``.
"""

from __future__ import annotations

import numpy as np

from fabgen.solver.model import FrameModel


def local_axes(model: FrameModel) -> np.ndarray:
    """Rotation matrices, (m, 3, 3): row 0 = local x, row 1 = local y, row 2 = local z (global components).

    Frame3DD's "global Z vertical" convention: for an element not parallel to Z the unrolled local
    y is horizontal; the roll angle turns y and z about local x.
    """
    nodes, el = model.nodes, model.elements
    d = nodes[el[:, 1]] - nodes[el[:, 0]]
    x = d / model.lengths[:, None]
    cx, cy, cz = x[:, 0], x[:, 1], x[:, 2]
    cp, sp = np.cos(model.roll_rad), np.sin(model.roll_rad)
    vertical = np.abs(cz) >= 1.0 - 1e-14
    den = np.sqrt(np.where(vertical, 1.0, 1.0 - cz * cz))
    y0 = np.stack([-cy / den, cx / den, np.zeros_like(cx)], axis=1)
    z0 = np.stack([-cx * cz / den, -cy * cz / den, den], axis=1)
    y = cp[:, None] * y0 + sp[:, None] * z0
    z = cp[:, None] * z0 - sp[:, None] * y0
    if vertical.any():
        s = np.sign(cz[vertical])
        x[vertical] = np.stack([np.zeros_like(s), np.zeros_like(s), s], axis=1)
        cpv, spv = cp[vertical], sp[vertical]
        y[vertical] = np.stack([-s * spv, cpv, np.zeros_like(s)], axis=1)
        z[vertical] = np.stack([-s * cpv, -spv, np.zeros_like(s)], axis=1)
    return np.stack([x, y, z], axis=1)


def transformation(rot: np.ndarray) -> np.ndarray:
    """Block-diagonal 12x12 transformations T, (m, 12, 12), with u_local = T u_global."""
    m = rot.shape[0]
    t = np.zeros((m, 4, 3, 4, 3))
    for b in range(4):
        t[:, b, :, b, :] = rot
    return t.reshape(m, 12, 12)


def to_global(k_local: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Tᵀ k T for all elements, (m, 12, 12) -> (m, 12, 12) (batched matmul, the fastest variant)."""
    t = transformation(rot)
    return np.matmul(np.swapaxes(t, 1, 2), np.matmul(k_local, t))


def shear_factors(model: FrameModel, sel=slice(None)) -> tuple[np.ndarray, np.ndarray]:
    """Ksy = 12 E Iz / (G Asy Le²), Ksz = 12 E Iy / (G Asz Le²); zeros without shear deformation."""
    le = model.effective_lengths[sel]
    if not model.shear_deformation:
        z = np.zeros_like(le)
        return z, z
    e, g = model.youngs_modulus[sel], model.shear_modulus[sel]
    ksy = 12.0 * e * model.inertia_z[sel] / (g * model.shear_area_y[sel] * le * le)
    ksz = 12.0 * e * model.inertia_y[sel] / (g * model.shear_area_z[sel] * le * le)
    return ksy, ksz


def _fill(k: np.ndarray, pairs: dict[tuple[int, int], np.ndarray]) -> None:
    for (i, j), v in pairs.items():
        k[:, i, j] = v
        k[:, j, i] = v


def _frame_pattern(m: int, *, axial, shear_y, shear_z, torsion, rot_y, rot_y_far, rot_z, rot_z_far,
                   couple_y, couple_z) -> np.ndarray:
    """(m, 12, 12) symmetric matrix with the two-node frame element's sparsity and signs.

    DOFs (u, v, w, rx, ry, rz) at node 1 then node 2. ``shear_y``/``shear_z``: the lateral
    v/w terms; ``rot_y``/``rot_z``: the ry/rz diagonal at each end, ``*_far`` their end-to-end
    term; ``couple_y``: w-ry coupling (bending in the x-z plane), ``couple_z``: v-rz coupling.
    ``axial`` None leaves the axial terms zero (the geometric stiffness has none).
    """
    k = np.zeros((m, 12, 12))
    pairs = {
        (1, 1): shear_y, (7, 7): shear_y, (1, 7): -shear_y,
        (2, 2): shear_z, (8, 8): shear_z, (2, 8): -shear_z,
        (3, 3): torsion, (9, 9): torsion, (3, 9): -torsion,
        (4, 4): rot_y, (10, 10): rot_y, (4, 10): rot_y_far,
        (5, 5): rot_z, (11, 11): rot_z, (5, 11): rot_z_far,
        (2, 4): -couple_y, (2, 10): -couple_y, (4, 8): couple_y, (8, 10): couple_y,
        (1, 5): couple_z, (1, 11): couple_z, (5, 7): -couple_z, (7, 11): -couple_z,
    }  # fmt: skip
    if axial is not None:
        pairs.update({(0, 0): axial, (6, 6): axial, (0, 6): -axial})
    _fill(k, pairs)
    return k


def local_stiffness(
    model: FrameModel, axial_force: np.ndarray | None = None, sel=slice(None), torsion_geometric: bool = True
) -> np.ndarray:
    """Local elastic (+ geometric when ``axial_force`` is given) stiffness, (m, 12, 12).

    axial_force : (m,) [force], tension positive (Frame3DD's T = -Q[1]).
    Elastic terms use Le; geometric terms use L (with the shear factors on Le, as Frame3DD does).
    """
    le = model.effective_lengths[sel]
    e, g = model.youngs_modulus[sel], model.shear_modulus[sel]
    a, j = model.area[sel], model.torsion_j[sel]
    iy, iz = model.inertia_y[sel], model.inertia_z[sel]
    ksy, ksz = shear_factors(model, sel)
    ea = e * a / le
    gj = g * j / le
    bz = 12.0 * e * iz / (le**3 * (1.0 + ksy))
    by = 12.0 * e * iy / (le**3 * (1.0 + ksz))
    cz = 6.0 * e * iz / (le**2 * (1.0 + ksy))
    cy = 6.0 * e * iy / (le**2 * (1.0 + ksz))
    dy4 = (4.0 + ksz) * e * iy / (le * (1.0 + ksz))
    dz4 = (4.0 + ksy) * e * iz / (le * (1.0 + ksy))
    dy2 = (2.0 - ksz) * e * iy / (le * (1.0 + ksz))
    dz2 = (2.0 - ksy) * e * iz / (le * (1.0 + ksy))
    k = _frame_pattern(le.shape[0], axial=ea, shear_y=bz, shear_z=by, torsion=gj, rot_y=dy4,
                       rot_y_far=dy2, rot_z=dz4, rot_z_far=dz2, couple_y=cy, couple_z=cz)
    if axial_force is not None:
        k += local_geometric_stiffness(model, axial_force, sel, torsion=torsion_geometric)
    return k


def local_geometric_stiffness(model: FrameModel, axial_force: np.ndarray, sel=slice(None), torsion=True) -> np.ndarray:
    """Local geometric stiffness for axial force T (tension positive), (m, 12, 12), Frame3DD's form."""
    L = model.lengths[sel]
    t = np.asarray(axial_force, dtype=np.float64)
    ksy, ksz = shear_factors(model, sel)
    dsy, dsz = (1.0 + ksy) ** 2, (1.0 + ksz) ** 2
    lat_y = t / L * (1.2 + 2.0 * ksy + ksy * ksy) / dsy
    lat_z = t / L * (1.2 + 2.0 * ksz + ksz * ksz) / dsz
    tor = t / L * model.torsion_j[sel] / model.area[sel] if torsion else np.zeros_like(t)
    ry4 = t * L * (2.0 / 15.0 + ksz / 6.0 + ksz * ksz / 12.0) / dsz
    rz4 = t * L * (2.0 / 15.0 + ksy / 6.0 + ksy * ksy / 12.0) / dsy
    ry2 = -t * L * (1.0 / 30.0 + ksz / 6.0 + ksz * ksz / 12.0) / dsz
    rz2 = -t * L * (1.0 / 30.0 + ksy / 6.0 + ksy * ksy / 12.0) / dsy
    cpy = t / 10.0 / dsz
    cpz = t / 10.0 / dsy
    return _frame_pattern(L.shape[0], axial=None, shear_y=lat_y, shear_z=lat_z, torsion=tor,
                          rot_y=ry4, rot_y_far=ry2, rot_z=rz4, rot_z_far=rz2, couple_y=cpy,
                          couple_z=cpz)


def local_consistent_mass(model: FrameModel, sel=slice(None)) -> np.ndarray:
    """Consistent mass with rotatory inertia (Frame3DD's consistent_M, on L), local, (m, 12, 12)."""
    L = model.lengths[sel]
    d = model.density[sel]
    t = d * model.area[sel] * L
    ry = d * model.inertia_y[sel]
    rz = d * model.inertia_z[sel]
    po = d * model.torsion_j[sel] * L
    m = L.shape[0]
    mm = np.zeros((m, 12, 12))
    _fill(
        mm,
        {
            (0, 0): t / 3.0, (6, 6): t / 3.0, (0, 6): t / 6.0,
            (1, 1): 13.0 * t / 35.0 + 6.0 * rz / (5.0 * L), (7, 7): 13.0 * t / 35.0 + 6.0 * rz / (5.0 * L),
            (2, 2): 13.0 * t / 35.0 + 6.0 * ry / (5.0 * L), (8, 8): 13.0 * t / 35.0 + 6.0 * ry / (5.0 * L),
            (3, 3): po / 3.0, (9, 9): po / 3.0, (3, 9): po / 6.0,
            (4, 4): t * L * L / 105.0 + 2.0 * L * ry / 15.0, (10, 10): t * L * L / 105.0 + 2.0 * L * ry / 15.0,
            (5, 5): t * L * L / 105.0 + 2.0 * L * rz / 15.0, (11, 11): t * L * L / 105.0 + 2.0 * L * rz / 15.0,
            (2, 4): -11.0 * t * L / 210.0 - ry / 10.0,
            (1, 5): 11.0 * t * L / 210.0 + rz / 10.0,
            (5, 7): 13.0 * t * L / 420.0 - rz / 10.0,
            (4, 8): -13.0 * t * L / 420.0 + ry / 10.0,
            (2, 10): 13.0 * t * L / 420.0 - ry / 10.0,
            (1, 11): -13.0 * t * L / 420.0 + rz / 10.0,
            (8, 10): 11.0 * t * L / 210.0 + ry / 10.0,
            (7, 11): -11.0 * t * L / 210.0 - rz / 10.0,
            (1, 7): 9.0 * t / 70.0 - 6.0 * rz / (5.0 * L),
            (2, 8): 9.0 * t / 70.0 - 6.0 * ry / (5.0 * L),
            (4, 10): -L * L * t / 140.0 - ry * L / 30.0,
            (5, 11): -L * L * t / 140.0 - rz * L / 30.0,
        },
    )  # fmt: skip
    half = 0.5 * model.element_extra_mass[sel]
    for i in (0, 1, 2, 6, 7, 8):
        mm[:, i, i] += half
    return mm


def global_lumped_mass(model: FrameModel, rot: np.ndarray, sel=slice(None)) -> np.ndarray:
    """Lumped mass in global axes, (m, 12, 12): half the mass at each end, rotatory ρL/2·(J, Iy, Iz)."""
    L = model.lengths[sel]
    d = model.density[sel]
    t = (d * model.area[sel] * L + model.element_extra_mass[sel]) / 2.0
    inertia = np.stack([model.torsion_j[sel], model.inertia_y[sel], model.inertia_z[sel]], axis=1)
    inertia = inertia * (d * L / 2.0)[:, None]
    rot_block = np.einsum("eap,ea,eaq->epq", rot, inertia, rot)
    m = L.shape[0]
    mm = np.zeros((m, 12, 12))
    for i in (0, 1, 2, 6, 7, 8):
        mm[:, i, i] = t
    mm[:, 3:6, 3:6] = rot_block
    mm[:, 9:12, 9:12] = rot_block
    return mm
