"""Format codecs only: DXF read/write, airfoil .dat, Frame3DD .3dd (and later GLB/STL).

Codecs turn values into bytes and back; they never decide file names or folders (that is
:mod:`fabgen.stages`) and never import the stages or the analysis.
"""
