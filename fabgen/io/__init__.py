"""Readers and writers at the edges: DXF, airfoil .dat, Frame3DD .3dd, meshes, reports."""
