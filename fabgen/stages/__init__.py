"""Output stages: one module per output family, each writing into a :class:`~fabgen.stages.output.Stage`.

* :mod:`~fabgen.stages.output` — the atomic output folder and its manifest;
* :mod:`~fabgen.stages.waterjet` — part DXFs, nested sheets, parts.json;
* :mod:`~fabgen.stages.verify_report` — verify.json, verify.md, the .3dd models;
* :mod:`~fabgen.stages.pictures` — lattice and cut-file previews;
* :mod:`~fabgen.stages.sweep` — sweep.csv and its plot.

Stages decide file names and call the codecs in :mod:`fabgen.io`; geometry and analysis never
import them.
"""
