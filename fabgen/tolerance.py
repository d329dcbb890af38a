"""One tolerance object for the whole package (as trimesh's ``tol``)."""

from dataclasses import dataclass


@dataclass(frozen=True, slots=True, kw_only=True)
class Tolerance:
    """Geometric tolerances.

    merge_mm : nodes closer than this are one node [mm]
    snap_mm : coordinates written to files are rounded to this grid [mm]
    angle_rad : directions closer than this are parallel [rad]
    strict : turn on expensive self-checks (tests set it)
    """

    merge_mm: float = 1e-6
    snap_mm: float = 1e-6
    angle_rad: float = 1e-9
    strict: bool = False


tol = Tolerance()
