"""Flat parts cut from sheet: the neutral part type and (elsewhere) the wing decomposition."""
