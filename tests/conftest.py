"""Shared fixtures: each template is generated once per test run and shared by every test.

``generated("dmw-2017")`` runs :func:`fabgen.pipeline.generate` on the template (with the checks;
pictures for dmw-2017 only) into a session folder the first time it is asked for, and returns the
:class:`~fabgen.pipeline.GenerateResult`; later calls return the same run. Tests read the
written files under ``result.output_dir`` and never write into it.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TEMPLATES = ROOT / "templates"
SHARED = ROOT.parent / "shared"


def _manifold_from_mesh(vert_properties, tri_verts):
    import manifold3d

    return manifold3d.Manifold(manifold3d.Mesh(vert_properties=vert_properties,
                                               tri_verts=tri_verts))


def _pickle_manifold(solid):
    """A placed solid as its mesh (manifold3d's objects do not pickle themselves)."""
    import numpy as np

    mesh = solid.to_mesh()
    return _manifold_from_mesh, (np.asarray(mesh.vert_properties), np.asarray(mesh.tri_verts))


@contextlib.contextmanager
def _locked(path: Path):
    """An exclusive lock on ``path`` across the test processes (fcntl, held while inside)."""
    import fcntl

    with open(path, "a+b") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


@pytest.fixture(scope="session")
def generated(tmp_path_factory):
    """Each template generated once per test run, whatever the number of xdist workers: the
    first worker to ask generates it under a lock and leaves the result pickled beside the
    output; the others load that."""
    import copyreg
    import os
    import pickle

    import manifold3d

    from fabgen.pipeline import generate
    from fabgen.spec import load_spec

    copyreg.pickle(manifold3d.Manifold, _pickle_manifold)
    shared = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        shared = shared.parent  # the run's folder, above every worker's own
    runs = {}

    def run(name: str):
        if name not in runs:
            folder = shared / f"generated-{name}"
            with _locked(shared / f"generated-{name}.lock"):
                record = folder / "result.pickle"
                if record.is_file():
                    runs[name] = pickle.loads(record.read_bytes())
                else:
                    folder.mkdir(parents=True, exist_ok=True)
                    # pictures for the paper's wing only: the picture tests read those
                    result = generate(load_spec(TEMPLATES / f"{name}.toml"), folder / name,
                                      pictures=name == "dmw-2017")
                    record.write_bytes(pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL))
                    runs[name] = result
        return runs[name]

    return run


@pytest.fixture(scope="session")
def shared_reference() -> Path:
    """``../shared/reference``, or a visible skip when this checkout has none beside it."""
    ref = SHARED / "reference"
    if not ref.is_dir():
        pytest.skip(f"needs the Frame3DD reference set at {ref} (not in this checkout)")
    return ref


def short_template(name: str, folder: Path, cells: int = 4) -> Path:
    """The template ``name`` cut to ``cells`` cells of half span, written into ``folder`` (its
    ``.dat`` file, if any, named by absolute path): the same features, a fraction of the work."""
    import re

    text = (TEMPLATES / f"{name}.toml").read_text()
    text, n = re.subn(r"(?m)^half_span_cells\s*=\s*\d+", f"half_span_cells = {cells}", text)
    assert n == 1, f"{name}: no half_span_cells line"
    text = re.sub(r'(?m)^dat_file\s*=\s*"([^"]+)"',
                  lambda m: f'dat_file = "{(TEMPLATES / m.group(1)).as_posix()}"', text)
    path = folder / f"{name}.toml"
    path.write_text(text)
    return path


#: a two-node cantilever in Frame3DD's input format: one load case, no modes (its last line)
CANTILEVER_3DD = """title
2 # nodes
1 0 0 0 0
2 1 0 0 0
1
1 1 1 1 1 1 1
1
1 1 2 1 1 1 1 1 1 100 40 0 1
0 0 1 1 -1
1
0 0 0
1
2 0 0 -1 0 0 0
0
0
0
0
0
0
"""


def cantilever_3dd(title: str, n_modes: int = 0) -> str:
    """:data:`CANTILEVER_3DD` with another title and, with ``n_modes``, a modal block
    (subspace Jacobi, consistent mass, tolerance 1e-9)."""
    text = title + "\n" + CANTILEVER_3DD.split("\n", 1)[1]
    if n_modes:
        text = text[:-len("0\n")] + f"{n_modes} # modes\n1\n0\n1e-9\n0\n1\n0\n0\n0\n0\n0\n"
    return text


def short_spec(name: str, cells: int = 3, **tables):
    """The template ``name`` cut to ``cells`` cells of half span, ``tables`` merged into its
    tables (``joints={...}``), parsed."""
    import tomllib

    from fabgen.spec import parse_spec

    data = tomllib.loads((TEMPLATES / f"{name}.toml").read_text())
    data["wing"].pop("half_span_mm", None)
    data["wing"]["half_span_cells"] = cells
    for table, values in tables.items():
        data.setdefault(table, {}).update(values)
    return parse_spec(data, base_dir=TEMPLATES)
