"""A streaming reader of plain ASCII DXF files, for the review of the files ``generate`` has just
written: the same :class:`~fabgen.io.dxf_entities.DxfDrawing` as
:func:`~fabgen.io.dxf_entities.read_entities` (ezdxf), read from the bytes on disk as arrays
of group codes and values, without building ezdxf's document (8 times faster on dmw-2017's
19 files: 0.14 against 1.07 s). It is a second reader, not the writer's geometry: every
number comes from the file.

It takes only what it can read exactly as ezdxf does: an ASCII file of the R2000 sections whose
model space holds LWPOLYLINE, CIRCLE, LINE, ARC and TEXT entities, in ASCII. Anything else (a
block reference, an MTEXT, paper-space entities, an extrusion other than +z, non-ASCII bytes,
a binary DXF) returns None and the caller reads the file with ezdxf. In place of ezdxf's audit
it counts the structural faults that matter to a CAM program reading the entities: a handle
that is not unique hexadecimal, an entity owned by anything but the model space, an entity on
a layer the LAYER table lacks (``audit_errors``).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from fabgen.io.dxf_entities import BYLAYER, MAX_TEXT_CHARS, DxfDrawing, EntityRecord

#: the model-space entities read here; any other entity type leaves the file to ezdxf
TYPES = frozenset({"LWPOLYLINE", "CIRCLE", "LINE", "ARC", "TEXT"})
#: the layers ezdxf adds to a drawing whose LAYER table lacks them (colour 7)
REQUIRED_LAYERS = ("0", "Defpoints")
#: bytes that leave a file to ezdxf: NUL (binary), line ends other than LF (ezdxf's universal
#: newlines would split them), and the backslash of DXF's unicode and control escapes
_NOT_PLAIN = (b"\x00", b"\r", b"\v", b"\f", b"\x1c", b"\x1d", b"\x1e", b"\\")


def read_fast(path: str | os.PathLike) -> DxfDrawing | None:
    """The drawing at ``path`` (see the module docstring), or None where ezdxf must read it."""
    raw = Path(path).read_bytes()
    if not raw.isascii() or any(b in raw for b in _NOT_PLAIN):
        return None
    lines = raw.decode("ascii").split("\n")
    if lines and lines[-1] == "":
        lines.pop()  # the last line's newline
    if len(lines) % 2:
        return None
    try:
        codes = np.array([int(c) for c in lines[0::2]], dtype=np.int64)
    except ValueError:
        return None
    values = lines[1::2]  # as ezdxf keeps them: strings with their spaces
    sections = _sections(codes, values)
    if sections is None or "ENTITIES" not in sections:
        return None
    version, insunits = _header(codes, values, sections.get("HEADER"))
    layers, owner = _tables(codes, values, sections.get("TABLES"))
    if layers is None:
        return None
    for name in REQUIRED_LAYERS:  # ezdxf makes the layers every drawing has where they lack
        layers.setdefault(name, 7)
    out = _entities(codes, values, sections["ENTITIES"], layers, owner)
    if out is None:
        return None
    entities, faults = out
    return DxfDrawing(path=os.fspath(path), dxfversion=version, insunits=insunits,
                      layer_colors=layers, audit_errors=faults, entities=entities)


def _sections(codes: np.ndarray, values: list[str]) -> dict[str, tuple[int, int]] | None:
    """{name: (first tag, past the last tag)} of each SECTION ... ENDSEC; None if malformed."""
    zero = np.flatnonzero(codes == 0)
    out: dict[str, tuple[int, int]] = {}
    start = None
    for k in zero.tolist():
        v = values[k]
        if v == "SECTION":
            if start is not None or k + 1 >= len(codes) or codes[k + 1] != 2:
                return None
            start = k
        elif v == "ENDSEC":
            if start is None:
                return None
            out[values[start + 1]] = (start + 2, k)
            start = None
        elif v == "EOF":
            break
    return None if start is not None else out


def _header(codes, values, span) -> tuple[str, int | None]:
    version, insunits = "AC1009", None  # R12's, as ezdxf takes a file without $ACADVER
    if span is None:
        return version, insunits
    lo, hi = span
    for k in np.flatnonzero(codes[lo:hi] == 9).tolist():
        name = values[lo + k]
        if name == "$ACADVER" and lo + k + 1 < hi:
            version = values[lo + k + 1]
        elif name == "$INSUNITS" and lo + k + 1 < hi:
            insunits = int(values[lo + k + 1])
    return version, insunits


def _tables(codes, values, span) -> tuple[dict[str, int] | None, str | None]:
    """({layer name: colour} of the LAYER table, the model space's block record handle)."""
    layers: dict[str, int] = {}
    owner = None
    if span is None:
        return layers, owner
    lo, hi = span
    zero = lo + np.flatnonzero(codes[lo:hi] == 0)
    bounds = np.append(zero, hi)
    for a, b in zip(bounds[:-1].tolist(), bounds[1:].tolist()):
        kind = values[a]
        if kind not in ("LAYER", "BLOCK_RECORD"):
            continue
        c = codes[a:b]
        name_at = np.flatnonzero(c == 2)
        if not name_at.size:
            return None, None
        name = values[a + int(name_at[0])]
        if kind == "LAYER":
            colour = np.flatnonzero(c == 62)
            layers[name] = int(values[a + int(colour[0])]) if colour.size else 7
        elif name.upper() == "*MODEL_SPACE":
            handle = np.flatnonzero(c == 5)
            owner = values[a + int(handle[0])] if handle.size else None
    return layers, owner


def _entities(codes, values, span, layers, owner):
    lo, hi = span
    c = codes[lo:hi]
    starts = np.flatnonzero(c == 0)
    if not starts.size:
        return (), 0
    kinds = [values[lo + k] for k in starts.tolist()]
    if any(k not in TYPES for k in kinds):
        return None
    ent = np.cumsum(c == 0) - 1  # the entity of each tag
    if np.any(c == 67) or np.any(c == 210) or np.any(c == 230):  # paper space, extrusions
        return None
    v = values[lo:hi]
    first = {}  # per entity: the first value of a code
    for code in (5, 8, 62, 70, 330, 1, 10, 20, 11, 21, 40, 50, 51):
        at = np.flatnonzero(c == code)
        e_at = ent[at]
        keep = np.r_[True, e_at[1:] != e_at[:-1]] if at.size else np.zeros(0, bool)
        first[code] = dict(zip(e_at[keep].tolist(), (v[k] for k in at[keep].tolist())))
    # LWPOLYLINE vertices: (10, 20) pairs, a 42 after a vertex its bulge
    at10 = np.flatnonzero(c == 10)
    poly = np.array([kinds[e] == "LWPOLYLINE" for e in range(len(kinds))])
    at10 = at10[poly[ent[at10]]]
    if at10.size and (np.any(at10 + 1 >= len(c)) or np.any(c[at10 + 1] != 20)):
        return None
    xs = np.array([float(v[k]) for k in at10.tolist()])
    ys = np.array([float(v[k + 1]) for k in at10.tolist()])
    bs = np.zeros(len(at10))
    at42 = np.flatnonzero(c == 42)
    at42 = at42[poly[ent[at42]]]
    if at42.size:
        vertex = np.searchsorted(at10, at42) - 1  # the vertex before it
        if np.any(vertex < 0) or np.any(ent[at10[vertex]] != ent[at42]):
            return None
        bs[vertex] = [float(v[k]) for k in at42.tolist()]
    v_ent = ent[at10]
    v_lo = np.searchsorted(v_ent, np.arange(len(kinds)), side="left")
    v_hi = np.searchsorted(v_ent, np.arange(len(kinds)), side="right")
    faults = 0
    seen: set[str] = set()
    records = []
    for i, kind in enumerate(kinds):
        handle = first[5].get(i)
        if handle is None or handle in seen or not _is_hex(handle):
            faults += 1
        seen.add(handle)
        if owner is not None and first[330].get(i) != owner:
            faults += 1
        layer = first[8].get(i, "0")
        if layer not in layers and layer != "0":
            faults += 1
        common = dict(index=i, layer=layer, dxftype=kind,
                      color=int(first[62].get(i, BYLAYER)))
        if kind == "LWPOLYLINE":
            s = slice(int(v_lo[i]), int(v_hi[i]))
            xyb = np.column_stack([xs[s], ys[s], bs[s]])
            where = (float(xyb[0, 0]), float(xyb[0, 1])) if len(xyb) else None
            records.append(EntityRecord(**common, closed=bool(int(first[70].get(i, 0)) & 1),
                                        xyb=xyb, where=where))
            continue
        x, y = float(first[10].get(i, 0.0)), float(first[20].get(i, 0.0))
        if kind == "CIRCLE":
            records.append(EntityRecord(**common, closed=True,
                                        circle=(x, y, float(first[40].get(i, 1.0))),
                                        where=(x, y)))
        elif kind == "LINE":
            records.append(EntityRecord(**common, line=(x, y, float(first[11].get(i, 0.0)),
                                                        float(first[21].get(i, 0.0))),
                                        where=(x, y)))
        elif kind == "ARC":
            records.append(EntityRecord(**common, arc=(x, y, float(first[40].get(i, 1.0)),
                                                       float(first[50].get(i, 0.0)),
                                                       float(first[51].get(i, 360.0))),
                                        where=(x, y)))
        else:  # TEXT: its alignment point where it has one (as ezdxf's align_point)
            text = first[1].get(i, "")
            if len(text) > MAX_TEXT_CHARS:
                text = text[:MAX_TEXT_CHARS] + f"... ({len(text)} characters)"
            if i in first[11]:
                x, y = float(first[11][i]), float(first[21].get(i, 0.0))
            records.append(EntityRecord(**common, text=text, where=(x, y)))
    return tuple(records), faults


def _is_hex(h: str) -> bool:
    try:
        int(h, 16)
    except ValueError:
        return False
    return True
