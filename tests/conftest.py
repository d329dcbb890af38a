"""Shared fixtures: each template is generated once per test run and shared by every test.

``generated("dmw-2017")`` runs :func:`fabgen.pipeline.generate` on the template (with pictures
and the checks) into a session folder the first time it is asked for, and returns the
:class:`~fabgen.pipeline.GenerateResult`; later calls return the same run. Tests read the
written files under ``result.output_dir`` and never write into it.
"""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TEMPLATES = ROOT / "templates"
SHARED = ROOT.parent / "shared"


@pytest.fixture(scope="session")
def generated(tmp_path_factory):
    from fabgen.pipeline import generate
    from fabgen.spec import load_spec

    runs = {}

    def run(name: str):
        if name not in runs:
            out = tmp_path_factory.mktemp(f"generated-{name}") / name
            runs[name] = generate(load_spec(TEMPLATES / f"{name}.toml"), out)
        return runs[name]

    return run


@pytest.fixture(scope="session")
def shared_reference() -> Path:
    """``../shared/reference``, or a visible skip when this checkout has none beside it."""
    ref = SHARED / "reference"
    if not ref.is_dir():
        pytest.skip(f"needs the Frame3DD reference set at {ref} (not in this checkout)")
    return ref
