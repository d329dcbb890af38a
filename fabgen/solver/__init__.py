"""Sparse 3D frame solver: Frame3DD's element formulation, sparse direct/iterative backends.

Public API::

    from fabgen.solver import FrameModel, LoadCase, solve_static, solve_modal, solve_buckling

The names are imported on first use (PEP 562), so that a reader of models
(``fabgen.solver.model``, ``fabgen.solver.loads``) or a static solve does not pay for SciPy's
eigensolvers and dense linear algebra at start-up (``fabgen solve`` without modes).
"""

from __future__ import annotations

import importlib

_WHERE = {
    "Backend": "backends", "Factorization": "backends", "factorize": "backends",
    "BucklingResult": "buckling", "solve_buckling": "buckling",
    "LoadCase": "loads",
    "ModalResult": "modal", "solve_modal": "modal",
    "DOF_NAMES": "model", "FrameModel": "model",
    "StaticResult": "static", "solve_static": "static",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(f"fabgen.solver.{_WHERE[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'fabgen.solver' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
