"""What a fresh fabgen process loads first, and how: SciPy without numpy's tools.

SciPy 1.17 clones numpy's namespace (``dir(numpy)``, ``from numpy import *``) for its array-API
layer as it loads, which imports numpy's f2py, testing, ma, polynomial and ctypeslib: about
0.1 s of every process that imports SciPy, for modules fabgen never uses there.
:func:`load_scipy` loads ``scipy.sparse`` (every heavy command's solver) with those left out of
numpy's namespace while it loads; they stay importable, and numpy's namespace is whole again
once SciPy has loaded.
"""

from __future__ import annotations

import contextlib
import sys

#: numpy's submodules SciPy imports as it clones numpy's namespace, which fabgen never uses
#: there (they stay importable: an import of them works)
UNUSED_NUMPY_TOOLS = ("f2py", "testing", "ma", "polynomial", "ctypeslib")


@contextlib.contextmanager
def numpy_namespace_without_tools():
    """While SciPy loads in a fresh process: ``numpy.__all__`` and ``dir(numpy)`` without
    :data:`UNUSED_NUMPY_TOOLS`, so that cloning numpy's namespace does not import them."""
    import numpy

    old_all, old_dir = numpy.__all__, numpy.__dict__.get("__dir__")
    numpy.__all__ = [n for n in old_all if n not in UNUSED_NUMPY_TOOLS]
    if old_dir is not None:
        numpy.__dir__ = lambda: [n for n in old_dir() if n not in UNUSED_NUMPY_TOOLS]
    try:
        yield
    finally:
        numpy.__all__ = old_all
        if old_dir is not None:
            numpy.__dir__ = old_dir


def load_scipy() -> None:
    """Import ``scipy.sparse`` without numpy's tools where SciPy is not loaded yet (a fresh
    process); nothing where it is."""
    if "scipy" in sys.modules:
        return
    with numpy_namespace_without_tools():
        import scipy.sparse  # noqa: F401
