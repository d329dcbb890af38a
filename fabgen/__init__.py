"""fabgen: discretely assembled carbon-fibre lattice wings, from a short spec to cut files and checks."""

__version__ = "0.1.0"
