"""Any DXF read back as plain entity records, for the design-rule review (:mod:`fabgen.review`).

Unlike :mod:`fabgen.io.dxf_read` (which reads fabgen's own files), this reader takes whatever a
CAD program or another tool wrote: every model-space entity on every layer, with its geometry as
plain numbers in drawing units. Nothing is judged here; an unreadable file (truncated, junk,
binary, not DXF) is an :class:`~fabgen.errors.InputFileError` with a one-line message.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fabgen.errors import InputFileError

#: ACI "colour by layer" and "by block" (no colour on the entity itself)
BYLAYER = 256
BYBLOCK = 0
#: files larger than this are refused rather than parsed [bytes]
MAX_FILE_BYTES = 200 * 2**20
#: the review works on drawings within this of the origin [drawing units]: 100 m, beyond any
#: stock sheet; a coordinate, radius or bulge arc reaching further is refused
MAX_COORD = 1e5
#: the most drawn length (lines, arcs, polylines, circles) in one file [drawing units]: 1 km
#: of cut path (dmw-2017's whole sheet is 105 m); the review samples edges every 0.4 mm, so
#: this bounds its memory to about half a gigabyte
MAX_DRAWN_LENGTH = 1e6
#: the most entities in one file, and the deepest block nesting an INSERT may reach
MAX_ENTITIES = 200_000
MAX_TEXT_CHARS = 10_000
_BINARY_DXF_SENTINEL = b"AutoCAD Binary DXF"


@dataclass(frozen=True, slots=True, kw_only=True)
class EntityRecord:
    """One model-space entity, in file order.

    index : position in model space [-]
    layer, dxftype : e.g. ``CUT_OUTER``, ``LWPOLYLINE``
    color : the entity's own ACI colour (256 = by layer, 0 = by block)
    closed : closed flag (polylines), True for circles
    xyb : (n, 3) float64 polyline vertices and bulges [drawing units, -]; (0, 3) otherwise
    circle : (cx, cy, r) for a CIRCLE [drawing units]
    line : (x0, y0, x1, y1) for a LINE [drawing units]
    arc : (cx, cy, r, start_deg, end_deg) for an ARC, counter-clockwise [drawing units, deg]
    text : the text of TEXT / MTEXT
    where : a representative point (first vertex, centre, insert point) [drawing units]
    """

    index: int
    layer: str
    dxftype: str
    color: int
    closed: bool = False
    xyb: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    circle: tuple[float, float, float] | None = None
    line: tuple[float, float, float, float] | None = None
    arc: tuple[float, float, float, float, float] | None = None
    text: str = ""
    where: tuple[float, float] | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class DxfDrawing:
    """A DXF file as read: header facts and every model-space entity.

    insunits : ``$INSUNITS`` (4 = mm, 6 = m, 0 = unitless), None when the file has none (R12)
    layer_colors : ACI colour of each layer in the layer table
    audit_errors : errors ``doc.audit()`` found and fixed while reading [-]
    """

    path: str
    dxfversion: str
    insunits: int | None
    layer_colors: dict[str, int]
    audit_errors: int
    entities: tuple[EntityRecord, ...]


def _sniff(path: Path) -> None:
    """Refuse what is surely not a DXF before ezdxf parses it (fast, no hang)."""
    try:
        size = path.stat().st_size
        with path.open("rb") as f:
            head = f.read(4096)
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if size == 0:
        raise InputFileError(f"{path}: empty file, not a DXF")
    if size > MAX_FILE_BYTES:
        raise InputFileError(f"{path}: {size} bytes, larger than the {MAX_FILE_BYTES} byte limit")
    if head.startswith(_BINARY_DXF_SENTINEL):
        return
    if b"\x00" in head:
        raise InputFileError(f"{path}: binary data, not a DXF file")
    first = head.lstrip().split(b"\n", 1)[0].strip()
    if first not in (b"0", b"999") or b"SECTION" not in head:
        raise InputFileError(f"{path}: not a DXF file (it does not start with a SECTION)")


def _where_of(e) -> tuple[float, float] | None:
    from ezdxf import bbox

    try:
        box = bbox.extents([e], fast=True)
    except Exception:  # an entity ezdxf cannot measure has no place to mark
        return None
    if not box.has_data:
        return None
    c = box.center
    return float(c.x), float(c.y)


def _record(index: int, e) -> EntityRecord:
    kind = e.dxftype()
    common = dict(index=index, layer=str(e.dxf.get("layer", "0")), dxftype=kind,
                  color=int(e.dxf.get("color", BYLAYER)))
    if kind == "LWPOLYLINE":
        xyb = np.array([(x, y, b) for x, y, b in e.get_points("xyb")], dtype=np.float64).reshape(-1, 3)
        where = (float(xyb[0, 0]), float(xyb[0, 1])) if len(xyb) else None
        return EntityRecord(**common, closed=bool(e.closed), xyb=xyb, where=where)
    if kind == "POLYLINE" and e.is_2d_polyline:
        xyb = np.array([(v.dxf.location.x, v.dxf.location.y, v.dxf.get("bulge", 0.0))
                        for v in e.vertices], dtype=np.float64).reshape(-1, 3)
        where = (float(xyb[0, 0]), float(xyb[0, 1])) if len(xyb) else None
        return EntityRecord(**common, closed=bool(e.is_closed), xyb=xyb, where=where)
    if kind == "CIRCLE":
        c = e.dxf.center
        return EntityRecord(**common, closed=True, circle=(float(c.x), float(c.y), float(e.dxf.radius)),
                            where=(float(c.x), float(c.y)))
    if kind == "LINE":
        a, b = e.dxf.start, e.dxf.end
        return EntityRecord(**common, line=(float(a.x), float(a.y), float(b.x), float(b.y)),
                            where=(float(a.x), float(a.y)))
    if kind == "ARC":
        c = e.dxf.center
        return EntityRecord(**common, arc=(float(c.x), float(c.y), float(e.dxf.radius),
                                           float(e.dxf.start_angle), float(e.dxf.end_angle)),
                            where=(float(c.x), float(c.y)))
    if kind in ("TEXT", "MTEXT"):
        text = e.dxf.text if kind == "TEXT" else e.plain_text()
        a = e.dxf.align_point if kind == "TEXT" and e.dxf.hasattr("align_point") else e.dxf.insert
        text = str(text)
        if len(text) > MAX_TEXT_CHARS:
            text = text[:MAX_TEXT_CHARS] + f"... ({len(text)} characters)"
        return EntityRecord(**common, text=text, where=(float(a.x), float(a.y)))
    if kind == "INSERT":  # its block is not expanded (the review refuses blocks): no extents
        p = e.dxf.insert
        return EntityRecord(**common, where=(float(p.x), float(p.y)))
    return EntityRecord(**common, where=_where_of(e))


def _drawn_extent(r: EntityRecord) -> tuple[float, float]:
    """(the farthest reach from the origin, the drawn length) of one record [drawing units];
    NaN when a number is not finite."""
    if r.line is not None:
        x0, y0, x1, y1 = r.line
        return max(abs(x0), abs(y0), abs(x1), abs(y1)), math.hypot(x1 - x0, y1 - y0)
    if r.circle is not None:
        cx, cy, rad = r.circle
        return max(abs(cx), abs(cy)) + abs(rad), 2 * math.pi * abs(rad)
    if r.arc is not None:
        cx, cy, rad, a0, a1 = r.arc
        sweep = math.radians((a1 - a0) % 360.0 or 360.0)
        return max(abs(cx), abs(cy)) + abs(rad), abs(rad) * sweep
    if len(r.xyb):
        xy, b = r.xyb[:, :2], r.xyb[:, 2]
        nxt = np.roll(xy, -1, axis=0) if r.closed else np.vstack([xy[1:], xy[-1:]])
        c = np.hypot(*(nxt - xy).T)
        ab = np.abs(b)
        with np.errstate(divide="ignore", invalid="ignore"):
            radius = np.where(ab > 1e-12, c * (1 + ab * ab) / (4 * ab), 0.0)
            length = np.where(ab > 1e-12, radius * 4 * np.arctan(ab), c)
        reach = float(np.abs(xy).max()) + float(radius.max(initial=0.0))
        return reach, float(length.sum())
    return 0.0, 0.0


def _check_bounds(path: Path, entities: tuple[EntityRecord, ...]) -> None:
    """Refuse, before anything is measured, a drawing whose numbers are not finite, that
    reaches beyond :data:`MAX_COORD` or draws more than :data:`MAX_DRAWN_LENGTH`."""
    if len(entities) > MAX_ENTITIES:
        raise InputFileError(f"{path}: {len(entities)} entities; the review takes at most"
                             f" {MAX_ENTITIES}")
    total = 0.0
    for r in entities:
        reach, length = _drawn_extent(r)
        if not (math.isfinite(reach) and math.isfinite(length)):
            raise InputFileError(f"{path}: entity {r.index} ({r.dxftype} on {r.layer}) has a"
                                 " coordinate, radius, angle or bulge that is not a finite number")
        if reach > MAX_COORD:
            raise InputFileError(f"{path}: entity {r.index} ({r.dxftype} on {r.layer}) reaches"
                                 f" {reach:.3g} from the origin; the review takes drawings within"
                                 f" {MAX_COORD:g} (100 m in mm: larger than any stock sheet)")
        total += length
    if total > MAX_DRAWN_LENGTH:
        raise InputFileError(f"{path}: {total:.3g} of drawn length; the review takes at most"
                             f" {MAX_DRAWN_LENGTH:g} (1 km in mm) per file")


def read_entities(path: str | os.PathLike, *, fast: bool = False) -> DxfDrawing:
    """Read every model-space entity of a DXF file.

    fast : read a plain ASCII file with :func:`fabgen.io.dxf_fast.read_fast` (the same records,
        without ezdxf's document; its structural checks in place of ezdxf's audit), ezdxf where
        that declines; for the files ``generate`` has just written
    Raises InputFileError (exit 2) with one line for a file that is missing, empty, binary,
    truncated or otherwise not a DXF ezdxf can read.
    """
    path = Path(path)
    _sniff(path)
    if fast:
        from fabgen.io.dxf_fast import read_fast

        try:
            drawing = read_fast(path)
        except (ValueError, IndexError, KeyError):  # malformed: ezdxf says how
            drawing = None
        if drawing is not None:
            _check_bounds(path, drawing.entities)
            return drawing
    import ezdxf

    try:
        doc = ezdxf.readfile(os.fspath(path))
        auditor = doc.audit()
        msp = doc.modelspace()
        layer_colors = {str(layer.dxf.name): int(layer.dxf.get("color", 7)) for layer in doc.layers}
        entities = tuple(_record(i, e) for i, e in enumerate(msp))
        _check_bounds(path, entities)
        insunits = int(doc.header["$INSUNITS"]) if "$INSUNITS" in doc.header else None
        version = str(doc.dxfversion)
    except InputFileError:
        raise
    except Exception as exc:  # ezdxf raises DXFStructureError, OSError, StopIteration, ...
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        if "truncated" not in reason.lower() and isinstance(exc, StopIteration):
            reason = "the file ends early (truncated)"
        raise InputFileError(f"{path}: not a readable DXF ({reason[:120]})") from None
    return DxfDrawing(path=os.fspath(path), dxfversion=version, insunits=insunits,
                      layer_colors=layer_colors, audit_errors=len(auditor.errors), entities=entities)
