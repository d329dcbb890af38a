"""Output stages: one module per output family, each writing into a :class:`~fabgen.stages.output.Stage`.

* :mod:`~fabgen.stages.output` — the atomic output folder and its manifest;
* :mod:`~fabgen.stages.waterjet` — part DXFs, nested sheets, parts.json;
* :mod:`~fabgen.stages.skin` — the laser skin strips, their film sheets, skin.json;
* :mod:`~fabgen.stages.model3d` — wing.glb, wing.stl, fit.json;
* :mod:`~fabgen.stages.bom` — the BOM and the assembly order;
* :mod:`~fabgen.stages.verify_report` — verify.json, verify.md, the .3dd models, shape pictures;
* :mod:`~fabgen.stages.flight_pictures` — the air-load and stress pictures (matplotlib 3-D);
* :mod:`~fabgen.stages.review_page` — the review of the written cut files and its page;
* :mod:`~fabgen.stages.pictures` — the lattice view (matplotlib) and the cut-file previews;
* :mod:`~fabgen.stages.raster` — the Pillow drawing that the cut-file and shape pictures use;
* :mod:`~fabgen.stages.sweep` — sweep.csv and its plot.

Stages decide file names and call the codecs in :mod:`fabgen.io`; geometry and analysis never
import them.
"""
