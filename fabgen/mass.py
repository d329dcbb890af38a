"""Mass of material from its volume in millimetres: the one conversion every mass figure uses."""

from __future__ import annotations

import numpy as np

KG_PER_MM3_PER_KG_M3 = 1e-9  # 1 mm^3 of a 1 kg/m^3 material [kg]


def mass_kg(volume_mm3: float | np.ndarray, density_kg_m3: float) -> float | np.ndarray:
    """Mass [kg] of ``volume_mm3`` [mm^3] of a material of ``density_kg_m3`` [kg/m^3]."""
    return volume_mm3 * KG_PER_MM3_PER_KG_M3 * density_kg_m3


def sheet_mass_g(area_mm2: float | np.ndarray, thickness_mm: float,
                 density_kg_m3: float) -> float | np.ndarray:
    """Mass [g] of a flat part of ``area_mm2`` [mm^2] cut from a ``thickness_mm`` [mm] sheet."""
    return mass_kg(area_mm2 * thickness_mm, density_kg_m3) * 1e3
