"""Sparse 3D frame solver: Frame3DD's element formulation, sparse direct/iterative backends.

Public API::

    from fabgen.solver import FrameModel, LoadCase, solve_static, solve_modal, solve_buckling
"""

from fabgen.solver.backends import Backend, Factorization, factorize
from fabgen.solver.buckling import BucklingResult, solve_buckling
from fabgen.solver.loads import LoadCase
from fabgen.solver.modal import ModalResult, solve_modal
from fabgen.solver.model import DOF_NAMES, FrameModel
from fabgen.solver.static import StaticResult, solve_static

__all__ = [
    "DOF_NAMES",
    "Backend",
    "BucklingResult",
    "Factorization",
    "FrameModel",
    "LoadCase",
    "ModalResult",
    "StaticResult",
    "factorize",
    "solve_buckling",
    "solve_modal",
    "solve_static",
]
