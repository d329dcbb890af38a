"""One tolerance object for the whole package (as trimesh's ``tol``)."""

from dataclasses import dataclass


@dataclass(frozen=True, slots=True, kw_only=True)
class Tolerance:
    """Geometric tolerances, used by the part outlines and the DXF writer.

    merge_mm : vertices closer than this are one vertex [mm]
    snap_mm : coordinates written to files are rounded to this grid [mm] (1 µm)
    angle_rad : turns smaller than this are straight (collinear) [rad]
    web_margin_mm : material kept beyond a minimum web where a feature would otherwise sit
        exactly on it (the rounding to ``snap_mm`` and the fillets take a few µm) [mm]
    check_slack_mm : what the review and the fit check forgive of a rule's limit (two steps
        of the output grid) [mm]
    """

    merge_mm: float = 1e-6
    snap_mm: float = 1e-3
    angle_rad: float = 1e-9
    web_margin_mm: float = 0.1
    check_slack_mm: float = 2e-3


tol = Tolerance()
