"""The wing specs bundled with fabgen (``fabgen/templates/*.toml``, shipped as package data)."""

from __future__ import annotations

import re
import tomllib
from importlib import resources
from pathlib import Path

#: where the bundled specs are (a folder of the installed package)
TEMPLATE_DIR = Path(str(resources.files("fabgen"))) / "templates"


def template_paths() -> list[Path]:
    """Every bundled spec, sorted by name."""
    return sorted(TEMPLATE_DIR.glob("*.toml"))


def template_summaries() -> list[tuple[str, str]]:
    """(name, the first sentence of its leading comment) of every bundled spec."""
    out = []
    for path in template_paths():
        lines = []
        for line in path.read_text(encoding="utf-8").splitlines():
            if not line.startswith("#"):
                break
            lines.append(line.lstrip("# ").strip())
        text = " ".join(lines)
        first = first_sentence(text)
        out.append((path.stem, first))
    return out


#: abbreviations a citation uses, after which a full stop does not end the sentence
_ABBREVIATIONS = {"al", "et", "vol", "no", "pp", "eq", "fig", "ref", "mater", "struct", "soc",
                  "j", "int", "proc", "conf", "trans", "eng", "sci", "vs", "e.g", "i.e", "cf"}


def first_sentence(text: str) -> str:
    """The text up to the first full stop that ends a sentence: not one after an abbreviation
    of a citation (``Smart Mater. Struct.``, ``et al.``), an initial or inside brackets."""
    depth = 0
    for i, ch in enumerate(text):
        depth += (ch in "([") - (ch in ")]")
        if ch != "." or depth > 0 or (i + 1 < len(text) and not text[i + 1].isspace()):
            continue
        word = re.findall(r"[A-Za-z.]+$", text[:i])
        w = word[0].strip(".") if word else ""
        if w.lower() in _ABBREVIATIONS or (len(w) == 1 and w.isupper()):  # J. Smith
            continue
        return text[:i + 1]
    return text


def copy_template(name: str, folder: Path) -> list[Path]:
    """Copy template ``name`` and the ``.dat`` file it names into ``folder``; returns the new
    files. FileExistsError (nothing written) if any of them exists already."""
    src = TEMPLATE_DIR / f"{name}.toml"
    text = src.read_text(encoding="utf-8")
    pairs = [(src, folder / src.name)]
    dat = tomllib.loads(text).get("airfoil", {}).get("dat_file")
    if dat:
        pairs.append((TEMPLATE_DIR / dat, folder / dat))
    for _, dst in pairs:
        if dst.exists() or dst.is_symlink():
            raise FileExistsError(0, "exists", str(dst))
    written: list[Path] = []
    made: list[Path] = []
    try:
        for s, dst in pairs:
            if not dst.parent.exists():
                dst.parent.mkdir(parents=True)
                made.append(dst.parent)
            with open(dst, "xb") as f:  # never overwrite, even in a race
                written.append(dst)
                f.write(s.read_bytes())
    except BaseException:  # all or nothing: what this call wrote goes again
        for dst in reversed(written):
            dst.unlink(missing_ok=True)
        for folder_made in reversed(made):
            try:
                folder_made.rmdir()
            except OSError:
                pass
        raise
    return [dst for _, dst in pairs]
