"""Atomic, reproducible output folders that never touch what fabgen did not write.

A run stages every file in a hidden folder beside the target (``.NAME.tmp-PID``, marked by a
``.fabgen-staging`` file) and renames it into place only when everything succeeded, so a failed,
interrupted or killed run leaves earlier output untouched and creates nothing where there was
nothing. ``manifest.json`` lists every file with its sha256, the fabgen version and the spec
hash; no file holds a timestamp or an absolute path.

The rules for the target (:func:`check_output_target`, also run up front by the commands):

* a folder that does not exist, or an empty one, is used;
* an existing folder is replaced only when it is an earlier fabgen output: its ``manifest.json``
  lists every file in it, apart from nested fabgen outputs (e.g. ``verify/`` or ``sweep/`` under
  a ``generate`` folder), which are kept across the replace;
* anything else — a folder with other files, a file, a symbolic link, the working folder or one
  above it, a place below a regular file, a folder that is not writable — is refused with an
  :class:`~fabgen.errors.OutputError` (exit 2) before any work is done.

Staging folders of runs that died (their PID is gone) are removed the next time a run stages
beside them; only folders with the staging marker are ever removed.
"""

from __future__ import annotations

import contextlib
import errno
import glob
import hashlib
import json
import os
import stat
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from fabgen import __version__, signals
from fabgen.errors import OutputError
from fabgen.isolated import kill_children

MANIFEST = "manifest.json"
STAGING_MARKER = ".fabgen-staging"
_HOW = "choose a new or empty folder with -o, or move it away yourself"

#: the longest output name: 255 bytes (the usual NAME_MAX) less fabgen's staging and temporary
#: decorations (``.NAME.tmp-PID``, ``.NAME.fabgen-tmp-PID``, ``.NAME.old-PID``)
MAX_NAME_BYTES = 220

#: what fabgen names its temporary output files: ``.NAME`` + this + the writing process's PID
TEMP_MARK = ".fabgen-tmp-"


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
        """Every staged file, as sorted posix paths relative to the root (not the marker)."""
        return sorted(rel for rel in (p.relative_to(self.root).as_posix()
                                      for p in self.root.rglob("*") if p.is_file())
                      if rel != STAGING_MARKER)


#: a spreadsheet reads a cell starting with one of these as a formula
_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def spreadsheet_safe(value: Any) -> Any:
    """A CSV cell a spreadsheet shows as text: a string starting like a formula (``=``, ``+``,
    ``-``, ``@``, a tab or CR) gets a leading ``'``, unless it is a plain number (``-1.5``);
    anything else is returned as it is."""
    if not isinstance(value, str) or not value.startswith(_FORMULA_START):
        return value
    try:
        float(value)
        return value
    except ValueError:
        return "'" + value


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_manifest(stage: Stage, *, spec_hash: str, extra: dict | None = None) -> None:
    """manifest.json: version, spec hash and every other file with its size and sha256. Folders
    a stage made but left empty are removed first: an empty folder is in no manifest, so it
    would make the next run refuse the output as holding something fabgen did not write."""
    for folder in sorted((p for p in stage.root.rglob("*") if p.is_dir() and not p.is_symlink()),
                         key=lambda p: len(p.parts), reverse=True):
        if not any(folder.iterdir()):
            folder.rmdir()
    files = {name: {"sha256": _sha256(stage.root / name), "bytes": (stage.root / name).stat().st_size}
             for name in stage.files() if name != MANIFEST}
    stage.write_json(MANIFEST, {"fabgen_version": __version__, "spec_sha256": spec_hash,
                                "files": files, **(extra or {})})


def _manifest_files(folder: Path) -> dict | None:
    """{name: its manifest record} of ``folder``'s fabgen manifest, or None when it has none."""
    try:
        data = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or "fabgen_version" not in data \
            or not isinstance(data.get("files"), dict):
        return None
    return data["files"]


def _as_written(path: Path, record) -> bool:
    """Whether ``path`` is still what fabgen wrote: a regular file of the manifest's size and
    sha256 (a DXF adjusted in CAD or an annotated BOM is the user's now)."""
    if not isinstance(record, dict):
        return False
    try:
        if not path.is_file() or path.stat().st_size != record.get("bytes"):
            return False
        return _sha256(path) == record.get("sha256")
    except OSError:
        return False


def _own_leftover(entry: Path) -> bool:
    """Whether ``entry`` is what a dead fabgen run left: a staging folder ``.NAME.tmp-PID``
    holding the staging marker with that PID, or a temporary file ``.NAME.fabgen-tmp-PID``,
    the PID no longer running (a SIGKILLed verify inside a generate output must not block the
    next generate)."""
    name = entry.name
    if not name.startswith(".") or entry.is_symlink():
        return False
    head, sep, pid = name.rpartition(TEMP_MARK if TEMP_MARK in name else ".tmp-")
    if not sep or not pid.isdigit() or int(pid) == os.getpid() or _pid_alive(int(pid)):
        return False
    if sep == TEMP_MARK:
        return entry.is_file()
    try:
        return entry.is_dir() and (entry / STAGING_MARKER).read_text(
            encoding="ascii").strip() == pid
    except OSError:
        return False


def _live_staging(entry: Path) -> bool:
    """Whether ``entry`` is another running fabgen's staging folder (``.NAME.tmp-PID`` holding
    the marker with that PID, the PID alive): a ``verify -o OUT/verify`` while ``generate``
    replaces OUT. It moves across the replace with the nested outputs, so its run goes on."""
    name = entry.name
    head, sep, pid = name.rpartition(".tmp-")
    if not (name.startswith(".") and sep and pid.isdigit()) or entry.is_symlink():
        return False
    if int(pid) == os.getpid() or not _pid_alive(int(pid)):
        return False
    try:
        return entry.is_dir() and (entry / STAGING_MARKER).read_text(
            encoding="ascii").strip() == pid
    except OSError:
        return False


def foreign_entries(folder: Path) -> tuple[list[str], list[str]] | None:
    """(entries fabgen did not write, nested fabgen outputs) of ``folder``, relative posix paths;
    None when ``folder`` is no fabgen output at all. Symbolic links are always foreign."""
    listed = _manifest_files(folder)
    if listed is None:
        return None
    foreign, nested = [], []

    def walk(d: Path, prefix: str) -> None:
        for entry in sorted(d.iterdir(), key=lambda p: p.name):
            rel = f"{prefix}{entry.name}"
            if _own_leftover(entry):
                continue  # a dead fabgen run's staging folder or temporary file: fabgen's
            if _live_staging(entry):
                nested.append(rel)  # a fabgen run writing there now: moved across a replace
                continue
            if entry.is_symlink():
                foreign.append(rel)
            elif entry.is_dir():
                if any(f.startswith(rel + "/") for f in listed):
                    walk(entry, rel + "/")  # part of this output
                    continue
                inner = foreign_entries(entry)
                if inner is not None and not inner[0]:
                    nested.append(rel)  # another fabgen output, kept across a replace
                else:
                    foreign.append(rel)
            elif rel != MANIFEST and rel not in listed:
                foreign.append(rel)
            elif rel != MANIFEST and not _as_written(entry, listed[rel]):
                foreign.append(f"{rel} (changed since fabgen wrote it)")

    walk(folder, "")
    return foreign, nested


def check_output_target(target: str | Path) -> Path:
    """``target`` as a Path when fabgen may write there (see the module docstring); else
    OutputError naming the place and how to proceed. Runs before any work is done."""
    target = Path(target)
    shown = os.fspath(target)
    if len(os.fsencode(target.name)) > MAX_NAME_BYTES:
        raise OutputError(f"{shown[:60]}...: the folder name is {len(os.fsencode(target.name))}"
                          f" bytes; fabgen's staging name beside it must fit the file system's"
                          f" 255: use at most {MAX_NAME_BYTES} bytes")
    if target.is_symlink():
        raise OutputError(f"{shown}: is a symbolic link; fabgen does not replace links ({_HOW})")
    if target.exists() and not target.is_dir():
        raise OutputError(f"{shown}: is a file, not a folder; fabgen does not replace it ({_HOW})")
    if target.is_dir() and os.path.ismount(target):
        raise OutputError(f"{shown}: is a mount point; fabgen replaces its output by renaming,"
                          f" which a mount point refuses: use a folder inside it ({_HOW})")
    here = Path.cwd().resolve()
    resolved = target.resolve()
    if resolved == here or resolved in here.parents:
        raise OutputError(f"{shown}: is the working folder or one above it; fabgen writes into a"
                          " folder of its own (e.g. -o out/NAME)")
    if target.is_dir() and any(target.iterdir()):
        found = foreign_entries(target)
        if found is None:
            raise OutputError(f"{shown}: the folder exists and is not a fabgen output (no"
                              f" manifest.json of fabgen's); fabgen never replaces it ({_HOW})")
        if found[0]:
            more = f" and {len(found[0]) - 1} more" if len(found[0]) > 1 else ""
            raise OutputError(f"{shown}: holds {found[0][0]!r}{more}, which fabgen did not write"
                              f" as it is; fabgen never replaces it ({_HOW})")
    parent = resolved.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{shown}: {parent} is a file, so no folder can be made below it")
    _check_writable(shown, parent, parent)
    return target


def _check_writable(shown, folder: Path, named) -> None:
    """OutputError naming ``shown`` unless files can be made in ``folder`` (shown as ``named``)."""
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{shown}: cannot write in {named} (permission denied or read-only)")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def remove_stale_staging(parent: Path, name: str) -> list[Path]:
    """Remove ``.NAME.tmp-PID`` folders beside ``NAME`` whose run is dead; returns them.

    Only folders holding the staging marker are touched.
    """
    removed = []
    for folder in sorted(parent.glob(glob.escape(f".{name}") + ".tmp-*")):
        marker = folder / STAGING_MARKER
        try:
            pid = int(marker.read_text(encoding="ascii").strip())
        except (OSError, ValueError):
            continue
        if pid != os.getpid() and not _pid_alive(pid):
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
    return removed


def _as_output_error(exc: OSError, target: Path) -> OutputError:
    reason = {errno.ENOSPC: "the disk is full", errno.EROFS: "the file system is read-only",
              errno.EACCES: "permission denied", errno.EDQUOT: "the disk quota is exceeded"}.get(
        exc.errno, exc.strerror or type(exc).__name__)
    return OutputError(f"{target}: cannot write the output ({reason}); nothing was replaced")


@contextlib.contextmanager
def staged_output(target: str | Path) -> Iterator[Stage]:
    """Stage files for ``target``; on success replace ``target`` with them, on error discard.

    Raises OutputError (before staging) when the target may not be used, and when writing fails
    for lack of space or permission.
    """
    target = check_output_target(target)
    created = []
    parent = target.parent
    while not parent.exists():
        created.append(parent)
        parent = parent.parent
    tmp = target.parent / f".{target.name}.tmp-{os.getpid()}"
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_staging(target.parent, target.name)
        if (tmp / STAGING_MARKER).is_file():
            shutil.rmtree(tmp)
        tmp.mkdir()
        (tmp / STAGING_MARKER).write_text(f"{os.getpid()}\n", encoding="ascii")
    except BaseException as exc:  # a signal may land here too: leave nothing behind
        if tmp.is_dir() and not any(p.name != STAGING_MARKER for p in tmp.iterdir()):
            shutil.rmtree(tmp, ignore_errors=True)
        _remove_created(created)
        if isinstance(exc, OSError):
            raise _as_output_error(exc, target) from None
        raise
    try:
        yield Stage(tmp)
        signals.check()  # a termination that was swallowed somewhere still stops the rename
        with signals.blocked():  # a Ctrl-C now waits for the swap, and is reported after it
            (tmp / STAGING_MARKER).unlink()
            _replace(target, tmp)
            signals.committed.append(os.fspath(target))
    except BaseException as exc:
        kill_children()  # a child interrupted before its own cleanup could still write here
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_created(created)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError) and exc.errno in (
                errno.ENOSPC, errno.EROFS, errno.EACCES, errno.EDQUOT):
            raise _as_output_error(exc, target) from None
        raise


def _remove_created(created: list[Path]) -> None:
    for folder in created:  # innermost first
        with contextlib.suppress(OSError):
            folder.rmdir()


def _replace(target: Path, tmp: Path) -> None:
    """Swap the staged folder in; nested fabgen outputs of the old one move across."""
    if not target.exists():
        tmp.rename(target)
        return
    check_output_target(target)  # again: the user may have added files while fabgen ran
    found = foreign_entries(target)
    for rel in (found[1] if found else []):
        if not (tmp / rel).exists():
            (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
            (target / rel).rename(tmp / rel)
    old = target.parent / f".{target.name}.old-{os.getpid()}"
    n = 0
    while old.exists() or old.is_symlink():  # a dead run's leftover of the same PID: keep it
        n += 1
        old = target.parent / f".{target.name}.old-{os.getpid()}-{n}"
    target.rename(old)
    tmp.rename(target)
    shutil.rmtree(old, ignore_errors=True)


def _same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` are one file (device and inode, links followed)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False




def check_output_file(path: str | Path, *, inputs: tuple[str | Path, ...] = ()) -> Path:
    """``path`` as a Path when a single output file may be written there (``--json FILE``,
    ``--out FILE``): not a symbolic link (even a dangling one), not a folder, not anything that
    exists and is not a regular file (a FIFO, a device, a socket), not one of the command's
    ``inputs`` (compared as files: device and inode, links followed), in an existing writable
    folder; else OutputError. An existing regular file is replaced atomically. ``-`` (standard
    output) is the caller's."""
    path = Path(path)
    if len(os.fsencode(path.name)) > MAX_NAME_BYTES:
        raise OutputError(f"{os.fspath(path)[:60]}...: the file name is"
                          f" {len(os.fsencode(path.name))} bytes; with fabgen's temporary name"
                          f" beside it, use at most {MAX_NAME_BYTES} bytes")
    if path.is_symlink():
        raise OutputError(f"{path}: is a symbolic link; fabgen does not write through links")
    if path.is_dir():
        raise OutputError(f"{path}: is a folder; give a file name")
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        raise _as_output_error(exc, path) from None
    if mode is not None and not stat.S_ISREG(mode):
        raise OutputError(f"{path}: exists and is not a regular file (a FIFO, a device or a"
                          f" socket); fabgen writes only regular files")
    resolved = path.resolve()
    for i in inputs:
        i = Path(i)
        if resolved == i.resolve() or (mode is not None and _same_file(path, i)):
            raise OutputError(f"{path}: is an input of this command ({i}); give another file"
                              " name")
    folder = resolved.parent
    if not folder.is_dir():
        raise OutputError(f"{path}: the folder {path.parent} does not exist")
    _check_writable(path, folder, path.parent)
    return path


def write_output_file(path: str | Path, text: str, *, inputs: tuple[str | Path, ...] = ()) -> None:
    """Write ``text`` to ``path`` atomically: checked by :func:`check_output_file` (again, at
    the moment of writing), written to a temporary file beside it (``.NAME.fabgen-tmp-PID``,
    created exclusively), flushed to disk, renamed over it. A full disk or any other error
    leaves the old file whole and no temporary file behind."""
    path = check_output_file(path, inputs=inputs)
    tmp = path.parent / f".{path.name}{TEMP_MARK}{os.getpid()}"
    data = text.encode("utf-8")
    try:
        with contextlib.suppress(FileNotFoundError):
            if tmp.is_symlink() or tmp.is_file():
                tmp.unlink()  # this process's own leftover (the PID is ours)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0),
                     0o644)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)
        check_output_file(path, inputs=inputs)  # nothing swapped in while we wrote
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise _as_output_error(exc, path) from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def emit_output(path: str | Path, text: str, *, inputs: tuple[str | Path, ...] = ()) -> None:
    """:func:`write_output_file`, or standard output when ``path`` is ``-``."""
    if str(path) == "-":
        import sys

        sys.stdout.write(text)
        sys.stdout.flush()
        return
    write_output_file(path, text, inputs=inputs)
