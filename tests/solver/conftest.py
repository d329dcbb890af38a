"""Shared helpers for the solver tests: reference-data location and small model builders."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fabgen.solver import FrameModel

REFERENCE = Path(__file__).resolve().parents[2].parent / "shared" / "reference"


def straight_beam(n_el: int = 10, length: float = 2.0, *, shear: bool = False, axis: int = 0, **kw) -> FrameModel:
    """A straight beam of n_el elements along a global axis, node 0 clamped (square-ish section)."""
    nodes = np.zeros((n_el + 1, 3))
    nodes[:, axis] = np.linspace(0.0, length, n_el + 1)
    elements = np.stack([np.arange(n_el), np.arange(1, n_el + 1)], axis=1)
    supports = np.zeros((n_el + 1, 6), dtype=bool)
    supports[0] = True
    props = dict(
        area=1e-3, shear_area_y=8e-4, shear_area_z=8e-4, torsion_j=2e-7, inertia_y=1e-7, inertia_z=1.2e-7,
        youngs_modulus=70e9, shear_modulus=26e9, density=2700.0,
    )
    props.update(kw)
    return FrameModel(nodes=nodes, elements=elements, supports=supports, shear_deformation=shear, **props)


def cuboct_block(n: int, pitch: float = 0.0362):
    """Cuboct n×n×n: nodes (k, 3), elements (m, 2) — each voxel an octahedron on its face centres."""
    from fabgen.lattice import build_block

    lattice = build_block(n, pitch_mm=pitch)  # unit-agnostic: pitch in metres gives metres
    return np.array(lattice.nodes), np.array(lattice.struts)


@pytest.fixture(scope="session")
def reference_dir() -> Path:
    if not REFERENCE.is_dir():
        pytest.skip(f"reference data not found at {REFERENCE}")
    return REFERENCE
