"""Unit cells, the voxel builder and node merging, checked against a naive reference."""

import itertools

import numpy as np
import pytest

from fabgen.lattice import CELLS, Family, build_block, build_lattice
from fabgen.lattice.cells import GRID


def naive_tile(labels: np.ndarray, cell: str) -> tuple[int, int]:
    """Tile-and-merge by coordinate with Python sets (a slow, obviously-correct oracle)."""
    uc = CELLS[cell]
    nodes, struts = set(), set()
    for i, j, k in itertools.product(*map(range, labels.shape)):
        if not labels[i, j, k]:
            continue
        pts = [tuple(int(c) for c in GRID * np.array([i, j, k]) + p) for p in uc.nodes]
        nodes.update(pts)
        struts.update(tuple(sorted((pts[a], pts[b]))) for a, b in uc.struts)
    return len(nodes), len(struts)


@pytest.mark.parametrize("n,nodes,struts", [(1, 6, 12), (2, 36, 96), (3, 108, 324)])
def test_cuboct_block_counts(n, nodes, struts):
    lat = build_block(n)
    assert (lat.n_nodes, lat.n_struts) == (nodes, struts)


@pytest.mark.parametrize("cell", sorted(CELLS))
@pytest.mark.parametrize("shape", [(2, 2, 2), (3, 2, 1), (3, 3, 3)])
def test_blocks_match_naive_merge(cell, shape):
    labels = np.ones(shape, dtype=int)
    lat = build_lattice(labels, [cell], 1.0)
    assert (lat.n_nodes, lat.n_struts) == naive_tile(labels, cell)


@pytest.mark.parametrize("cell", sorted(CELLS))
def test_block_with_a_voxel_removed_merges_correctly(cell):
    labels = np.ones((2, 2, 2), dtype=int)
    labels[1, 1, 1] = 0
    lat = build_lattice(labels, [cell], 1.0)
    assert (lat.n_nodes, lat.n_struts) == naive_tile(labels, cell)
    # no two nodes at one place, no duplicate struts
    assert len(np.unique(lat.node_grid, axis=0)) == lat.n_nodes
    assert len(np.unique(lat.struts, axis=0)) == lat.n_struts
    if cell == "cuboct":
        assert (lat.n_nodes, lat.n_struts) == (33, 84)


def test_unit_cell_rules():
    h = GRID // 2
    cub = CELLS["cuboct"]
    length2 = ((cub.nodes[cub.struts[:, 0]] - cub.nodes[cub.struts[:, 1]]) ** 2).sum(axis=1)
    assert np.all(length2 == 2 * h * h)  # P / sqrt(2)
    assert np.bincount(cub.families, minlength=3).tolist() == [4, 4, 4]  # 4 struts per mid-plane
    kel = CELLS["kelvin"]
    assert (len(kel.nodes), len(kel.struts)) == (24, 36)
    assert np.all(np.bincount(kel.struts.ravel()) == 3)  # degree 3 inside one cell
    oct_ = CELLS["octet"]
    assert (len(oct_.nodes), len(oct_.struts)) == (14, 36)


def test_mixed_cell_types_and_families():
    labels = np.ones((3, 1, 1), dtype=int)
    labels[1, 0, 0] = 2
    lat = build_lattice(labels, ["cuboct", "kelvin"], 10.0)
    types = lat.cell_types
    assert types == ("cuboct", "kelvin")
    assert set(np.unique(lat.strut_cell_type)) == {0, 1}
    cub = lat.strut_cell_type == 0
    assert set(np.unique(lat.strut_family[cub])) == {Family.STRINGER, Family.RIB, Family.SPAR}
    # every strut's family is really its plane: both ends share the coordinate of that axis
    fam = lat.strut_family
    a, b = lat.nodes[lat.struts[:, 0]], lat.nodes[lat.struts[:, 1]]
    for axis in range(3):
        sel = fam == axis
        assert np.allclose(a[sel, axis], b[sel, axis])


def test_lengths_and_keep_struts():
    lat = build_block(2, pitch_mm=36.2)
    assert np.allclose(lat.strut_lengths(), 36.2 / np.sqrt(2))
    keep = lat.strut_family != Family.SPAR
    sub = lat.keep_struts(keep)
    assert sub.n_struts == int(keep.sum())
    assert sub.struts.max() == sub.n_nodes - 1
    used = np.unique(sub.struts)
    assert len(used) == sub.n_nodes  # no orphan nodes


def test_arrays_are_read_only():
    lat = build_block(1)
    with pytest.raises(ValueError):
        lat.nodes[0, 0] = 1.0


def test_surface_caps_join_neighbouring_surface_nodes_of_each_part():
    from fabgen.lattice.caps import cap_lengths_mm, surface_caps

    nx, ny = 3, 4
    lat = build_block(nx, ny, 1, pitch_mm=10.0)
    caps, fam = surface_caps(lat)
    rib, stringer = caps[fam == Family.RIB], caps[fam == Family.STRINGER]
    assert len(rib) == 2 * ny * (nx - 1) and len(stringer) == 2 * nx * (ny - 1)
    assert np.allclose(cap_lengths_mm(lat, caps), 10.0)
    g = lat.node_grid
    assert np.all(g[rib[:, 0], 1] == g[rib[:, 1], 1])  # a rib cap stays in its rib plane
    assert np.all(g[stringer[:, 0], 0] == g[stringer[:, 1], 0])
    assert np.all(np.isin(g[caps.ravel(), 2], (0, GRID)))  # on the surface only
    # a column without stringer struts (the torque-tube column) has no stringer cap
    gone = (lat.strut_family == Family.STRINGER) & (lat.strut_cell[:, None] == np.flatnonzero(
        lat.cells[:, 0] == 1)[None, :]).any(axis=1)
    caps2, fam2 = surface_caps(lat.keep_struts(~gone))
    assert (fam2 == Family.STRINGER).sum() == 2 * (nx - 1) * (ny - 1)
    assert (fam2 == Family.RIB).sum() == len(rib)
