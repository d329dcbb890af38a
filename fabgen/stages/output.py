"""Atomic, reproducible output folders.

A run stages every file in a hidden temporary folder beside the target and only renames it into
place when everything succeeded, so a failed run leaves earlier output untouched (and creates
nothing where there was nothing). ``manifest.json`` lists every file with its sha256, the fabgen
version and the spec hash; no file holds a timestamp or an absolute path.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
from pathlib import Path
from typing import Any, Iterator

from fabgen import __version__


def dumps_json(data: Any) -> str:
    """Canonical JSON text (sorted keys, compact floats as repr, trailing newline)."""
    return json.dumps(data, sort_keys=True, indent=1, ensure_ascii=True, allow_nan=False) + "\n"


class Stage:
    """A temporary folder that files are written into; paths are relative to the output root."""

    def __init__(self, root: Path) -> None:
        self.root = root

    def path(self, relative: str) -> Path:
        """Absolute staging path for ``relative`` (parent folders created)."""
        p = self.root / relative
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def write_text(self, relative: str, text: str) -> Path:
        p = self.path(relative)
        p.write_text(text, encoding="utf-8", newline="\n")
        return p

    def write_json(self, relative: str, data: Any) -> Path:
        return self.write_text(relative, dumps_json(data))

    def files(self) -> list[str]:
        """Every staged file, as sorted posix paths relative to the root."""
        return sorted(p.relative_to(self.root).as_posix() for p in self.root.rglob("*")
                      if p.is_file())


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_manifest(stage: Stage, *, spec_hash: str, extra: dict | None = None) -> None:
    """manifest.json: version, spec hash and every other file with its size and sha256."""
    files = {name: {"sha256": _sha256(stage.root / name), "bytes": (stage.root / name).stat().st_size}
             for name in stage.files() if name != "manifest.json"}
    stage.write_json("manifest.json", {"fabgen_version": __version__, "spec_sha256": spec_hash,
                                       "files": files, **(extra or {})})


@contextlib.contextmanager
def staged_output(target: str | Path) -> Iterator[Stage]:
    """Stage files for ``target``; on success replace ``target`` with them, on error discard."""
    target = Path(target)
    created = []
    parent = target.parent
    while not parent.exists():
        created.append(parent)
        parent = parent.parent
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.parent / f".{target.name}.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        yield Stage(tmp)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        for folder in created:  # innermost first
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    old = target.parent / f".{target.name}.old-{os.getpid()}"
    if target.exists():
        target.rename(old)
    tmp.rename(target)
    shutil.rmtree(old, ignore_errors=True)
