"""Lattices: unit cells as data (:mod:`.cells`) and the vectorised builder (:mod:`.build`)."""

from fabgen.lattice.build import Lattice, build_block, build_lattice, conformal_map
from fabgen.lattice.cells import CELLS, UnitCell, Family

__all__ = ["CELLS", "Family", "Lattice", "UnitCell", "build_block", "build_lattice", "conformal_map"]
