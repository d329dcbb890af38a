"""Wing load cases on the wing's own lattice: frame model, bench figures, modes, requirements.

``verify_wing(wing, *, catalog=None, modes=6) -> VerifyResult`` is the entry point;
:mod:`fabgen.stages.verify_report` writes its files.
"""

from fabgen.analysis.verify import Requirement, VerifyResult, verify_wing

__all__ = ["Requirement", "VerifyResult", "verify_wing"]
