"""Selig and Lednicer airfoil ``.dat`` files: read (format detected) and write.

Selig: a name line, then ``x z`` pairs from the trailing edge over the upper surface to the
leading edge and back along the lower surface. Lednicer: a name line, a line with the point
counts of each surface (``61. 61.``), then the upper surface from LE to TE and the lower surface
from LE to TE, usually separated by blank lines. Coordinates are normalised to unit chord.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from shapely.geometry import Polygon
from shapely.validation import explain_validity

from fabgen.airfoil import Airfoil
from fabgen.errors import GeometryError, InputFileError


def _numbers(line: str) -> list[float] | None:
    parts = line.replace(",", " ").split()
    try:
        return [float(p) for p in parts]
    except ValueError:
        return None


def _coordinate_block(path: Path, lines: list[str]) -> tuple[str, list[tuple[int, list[float]]]]:
    """(name, numbered coordinate rows) of a file's lines. Text lines before the first number
    line are the name (the first) and its description; text after the last coordinate line is a
    trailing comment (many published files end with one) and is left out; text between
    coordinate lines is an error. A file with no name line is named after its stem."""
    numbered = [(i, line, _numbers(line)) for i, line in enumerate(lines, start=1)
                if line.strip()]
    first = next((k for k, (_, _, nums) in enumerate(numbered) if nums), None)
    if first is None:
        raise InputFileError(f"{path.name}: no coordinate lines ('x z' numbers) found")
    head = [line.strip() for _, line, _ in numbered[:first]]
    name = head[0] if head else path.stem
    last = max(k for k, (_, _, nums) in enumerate(numbered) if nums)
    rows = []
    for lineno, _, nums in numbered[first:last + 1]:
        if nums is None or len(nums) != 2:  # the line itself is not echoed: it may be anything
            found = "text that is not a number" if nums is None else f"{len(nums)} numbers"
            raise InputFileError(f"{path.name} line {lineno}: expected two numbers 'x z', found"
                                 f" {found}")
        if not all(math.isfinite(v) for v in nums):
            raise InputFileError(f"{path.name} line {lineno}: coordinates must be finite numbers"
                                 " (found nan or inf)")
        rows.append((lineno, nums))
    return name, rows


def read_dat(path: str | Path) -> Airfoil:
    """Read a Selig or Lednicer file into a unit-chord :class:`Airfoil`: with or without a name
    line, LF or CRLF, blank lines anywhere, a trailing comment; a blunt or a sharp trailing
    edge."""
    path = Path(path)
    if path.exists() and not path.is_file():
        raise InputFileError(f"{path.name}: is not a regular file")
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise InputFileError(f"{path.name}: cannot read ({exc.strerror})") from None
    if not any(line.strip() for line in lines):
        raise InputFileError(f"{path.name}: empty file")
    name, rows = _coordinate_block(path, lines)
    if len(rows) < 6:
        raise InputFileError(f"{path.name}: expected at least 6 coordinate lines, got {len(rows)}")
    first = rows[0][1]
    try:
        if first[0] > 1.5 and first[1] > 1.5:  # Lednicer point counts
            n_up, n_lo = int(round(first[0])), int(round(first[1]))
            pts = np.array([r[1] for r in rows[1:]])
            if len(pts) != n_up + n_lo:
                raise InputFileError(f"{path.name} line {rows[0][0]}: Lednicer header announces"
                                     f" {n_up} + {n_lo} points, file has {len(pts)}")
            upper, lower = pts[:n_up], pts[n_up:]
            outline = np.vstack([upper[::-1], lower[1:] if np.allclose(lower[0], upper[0])
                                 else lower])
        else:
            outline = np.array([r[1] for r in rows])
        foil = Airfoil.from_outline(name, outline).scaled(1.0)
        if not Polygon(foil.outline).is_valid:  # unsorted points, crossings, no thickness
            raise GeometryError(f"the outline crosses itself or has no area"
                                f" ({explain_validity(Polygon(foil.outline))})")
        return foil
    except GeometryError as exc:
        raise InputFileError(f"{path.name}: not a valid airfoil outline ({exc})") from None


def write_dat(path: str | Path, airfoil: Airfoil, *, fmt: str = "selig") -> None:
    """Write ``airfoil`` normalised to unit chord as a Selig or Lednicer file."""
    foil = airfoil.scaled(1.0)
    out = [foil.name]
    if fmt == "selig":
        out += [f"{x:.8f} {z:.8f}" for x, z in foil.outline]
    elif fmt == "lednicer":
        out += [f"{len(foil.upper)}. {len(foil.lower)}.", ""]
        out += [f"{x:.8f} {z:.8f}" for x, z in foil.upper] + [""]
        out += [f"{x:.8f} {z:.8f}" for x, z in foil.lower]
    else:
        raise ValueError(f"fmt must be 'selig' or 'lednicer', not {fmt!r}")
    Path(path).write_text("\n".join(out) + "\n", encoding="utf-8")
