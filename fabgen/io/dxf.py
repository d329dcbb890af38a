"""Waterjet cut files: the only module that writes DXF with ezdxf.

Conventions (``../shared/FABRICATION.md`` §1, §4):

* DXF R2000 (AC1015), ``$INSUNITS = 4`` (mm); ezdxf's default would be metres.
* Cut geometry is closed LWPOLYLINEs with bulges (true arcs) and CIRCLEs, nothing else.
  ``CUT_INNER`` (ACI 1) holds cut-outs and round holes, ``CUT_OUTER`` (ACI 7) the outer contour;
  the colour is set on each entity too. Within a part the inner contours come first.
* The part id is TEXT on ``LABEL`` (never cut), and single-stroke polylines on ``ETCH`` (ACI 3,
  open; etched or scribed, not cut through; first in the part) where the part holds them; a
  nested sheet has its outline on ``SHEET``.
* Nominal geometry by default; ``kerf_offset_mm`` (half kerf) moves the tool path away from the
  material instead (see :mod:`fabgen.parts.flat`).
* Deterministic: coordinates rounded to :data:`QUANTUM_MM`, fixed header metadata, sorted CLASSES.
  The same input gives a byte-identical file under any ``PYTHONHASHSEED``.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING

import ezdxf
import numpy as np
from ezdxf import bbox, zoom
from ezdxf.enums import TextEntityAlignment

from fabgen.errors import GeometryError
from fabgen.tolerance import tol
from fabgen.parts.flat import FlatPart

if TYPE_CHECKING:
    from fabgen.nest import SheetLayout

from fabgen.io.dxf_grid import (  # noqa: F401 - the grid the written files hold
    _BULGE_DECIMALS, _DECIMALS, QUANTUM_MM, _quantised_xyb, _round_like_python, quantised_ring)

LAYER_CUT_INNER = "CUT_INNER"
LAYER_CUT_OUTER = "CUT_OUTER"
LAYER_LABEL = "LABEL"
LAYER_SHEET = "SHEET"
LAYER_ETCH = "ETCH"
CUT_LAYERS = (LAYER_CUT_INNER, LAYER_CUT_OUTER)
#: ACI colour of each layer (inner red, outer white/black, label and etch green, sheet blue)
LAYER_COLOURS = {LAYER_CUT_INNER: 1, LAYER_CUT_OUTER: 7, LAYER_LABEL: 3, LAYER_SHEET: 5,
                 LAYER_ETCH: 3}

#: check every file's extents against ezdxf's full bounding-box pass (slow; the tests set it)
CHECK_EXTENTS = False
#: write the entities as text (:class:`_FastSpace`); False builds them in ezdxf (the tests hold
#: the two to the same bytes)
FAST_WRITER = True

#: largest label text height [mm]
LABEL_MAX_HEIGHT_MM = 5.0
#: smallest label text height [mm]
LABEL_MIN_HEIGHT_MM = 0.5


@contextlib.contextmanager
def _fixed_meta() -> Iterator[None]:
    """Fixed time stamps, GUIDs and created-by marker; must wrap ``ezdxf.new()``."""
    old = ezdxf.options.write_fixed_meta_data_for_testing
    ezdxf.options.write_fixed_meta_data_for_testing = True
    try:
        yield
    finally:
        ezdxf.options.write_fixed_meta_data_for_testing = old


def _q(v: float) -> float:
    """Round a coordinate to the 1 µm grid (no negative zero)."""
    return round(float(v), _DECIMALS) + 0.0


def _new_doc() -> ezdxf.document.Drawing:
    doc = ezdxf.new("R2000", units=ezdxf.units.MM, setup=False)
    doc.header["$MEASUREMENT"] = 1
    for name in (LAYER_ETCH, LAYER_CUT_INNER, LAYER_CUT_OUTER, LAYER_LABEL, LAYER_SHEET):
        doc.layers.add(name, color=LAYER_COLOURS[name])
    return doc


class _Extents:
    """The drawing extents ezdxf's ``bbox.extents(msp, fast=True)`` would find, from the geometry
    as it is written, without ezdxf's pass over every entity.

    ``exact`` points are ones ezdxf's box is built from as they are (polyline vertices not at the
    end of an arc); every other entity is added with a box that surely holds ezdxf's box for it
    (arcs: their tangent triangle; circles: the square around them; text: a generous square). Only
    an entity whose box reaches past the exact points is measured by ezdxf itself, so the result
    is ezdxf's own, to the bit (tested against the full pass on every template part).
    """

    #: slack on the boxes that hold ezdxf's computed arc and circle points [mm]
    SLACK_MM = 1e-6

    def __init__(self) -> None:
        self.lo = np.array([math.inf, math.inf])
        self.hi = -self.lo
        self._maybe: list[tuple[object, np.ndarray, np.ndarray]] = []

    def exact(self, xy: np.ndarray) -> None:
        if len(xy):
            self.lo = np.minimum(self.lo, xy.min(axis=0))
            self.hi = np.maximum(self.hi, xy.max(axis=0))

    def maybe(self, entity, lo: np.ndarray, hi: np.ndarray, finer=None) -> None:
        """``entity``'s ezdxf box lies in ``lo .. hi``; ``finer()`` may give a tighter box."""
        self._maybe.append((entity, lo - self.SLACK_MM, hi + self.SLACK_MM, finer))

    def polyline(self, entity, xyb: list[tuple[float, float, float]]) -> None:
        a = np.array(xyb, dtype=np.float64)
        b = a[:, 2]
        straight_in = np.abs(np.roll(b, 1)) < 1e-6  # ezdxf draws |bulge| < 1e-6 as a line
        straight_in[0] = True  # the path's start point
        self.exact(a[straight_in, :2])
        arc = b != 0.0
        if not arc.any():
            return
        xy = a[:, :2]
        nxt = np.roll(xy, -1, axis=0)
        c = float(np.hypot(*(nxt[arc] - xy[arc]).T).max())
        # every point of an arc of up to 180 degrees lies within twice its chord of its start (the
        # tangent triangle up to 150 degrees, the circle's square beyond)
        pad = 2.0 * c if np.all(np.abs(b) <= 1.0) else math.inf
        self.maybe(entity, xy.min(axis=0) - pad, xy.max(axis=0) + pad,
                   finer=lambda: _arc_boxes(xy, nxt, b, arc))

    def box(self):
        """ezdxf's :class:`~ezdxf.math.BoundingBox` of everything added."""
        from ezdxf.math import BoundingBox, Vec3

        lo, hi = self.lo, self.hi
        far = []
        for e, a, b, finer in self._maybe:
            if np.all(a > lo) and np.all(b < hi):
                continue
            if finer is not None:
                a, b = finer()
                if np.all(a - self.SLACK_MM > lo) and np.all(b + self.SLACK_MM < hi):
                    continue
            far.append(e.entity() if isinstance(e, _Virtual) else e)
        out = BoundingBox([Vec3(float(lo[0]), float(lo[1]), 0.0), Vec3(float(hi[0]), float(hi[1]), 0.0)])
        if far:
            extra = bbox.extents(far, fast=True)
            if extra.has_data:
                out.extend([extra.extmin, extra.extmax])
        return out


def _arc_boxes(xy: np.ndarray, nxt: np.ndarray, b: np.ndarray, arc: np.ndarray):
    """A box around every arc segment of a ring and its Bézier control points [mm]."""
    p0, p1 = xy[arc], nxt[arc]
    chord = p1 - p0
    c = np.hypot(chord[:, 0], chord[:, 1])
    sweep = 4.0 * np.arctan(np.abs(b[arc]))
    half = sweep / 2.0
    sgn = np.sign(b[arc])
    # a counter-clockwise arc (bulge > 0) bulges to the right of its chord: its tangent at p0 is
    # the chord turned clockwise by half the sweep
    cos_h, sin_h = np.cos(half), -sgn * np.sin(half)
    t = np.column_stack([chord[:, 0] * cos_h - chord[:, 1] * sin_h,
                         chord[:, 0] * sin_h + chord[:, 1] * cos_h])  # tangent at p0
    with np.errstate(divide="ignore", invalid="ignore"):
        apex = p0 + t / (2.0 * np.cos(half))[:, None]  # where the end tangents meet
        r = c / (2.0 * np.sin(half))
    normal = np.column_stack([-chord[:, 1], chord[:, 0]]) / np.where(c > 0, c, 1.0)[:, None]
    centre = (p0 + p1) / 2.0 + normal * (sgn * r * np.cos(half))[:, None]
    lo = np.minimum(np.minimum(p0, p1), apex)
    hi = np.maximum(np.maximum(p0, p1), apex)
    wide = ~(sweep <= math.radians(150.0)) | ~np.isfinite(apex).all(axis=1)
    if wide.any():
        rr = 1.2 * r[wide, None]
        lo[wide] = np.minimum(np.minimum(p0, p1)[wide], centre[wide] - rr)
        hi[wide] = np.maximum(np.maximum(p0, p1)[wide], centre[wide] + rr)
    return lo.min(axis=0), hi.max(axis=0)


def _save(doc: ezdxf.document.Drawing, path: str | os.PathLike, extents: _Extents,
          space: "_FastSpace | None" = None) -> None:
    """Header extents and the model-space view (as ``appsettings.update_extents`` and
    ``zoom.extents(msp, 1.1)`` would set them), sorted CLASSES, then write."""
    msp = doc.modelspace()
    ext = extents.box()
    if CHECK_EXTENTS:  # the full, slow pass agrees
        full = bbox.extents(msp if space is None else space.entities(), fast=True)
        if (full.extmin, full.extmax) != (ext.extmin, ext.extmax):
            raise AssertionError(f"DXF extents {ext} differ from ezdxf's {full}")
    msp.dxf.extmin = ext.extmin
    msp.dxf.extmax = ext.extmax
    doc.header["$EXTMIN"] = ext.extmin
    doc.header["$EXTMAX"] = ext.extmax
    zoom.center(msp, ext.center, ext.size * 1.1)
    types = set(doc.entitydb.dxf_types_in_use()) | (space.types if space is not None else set())
    for name in sorted(types):
        doc.classes.add_class(name)  # hash-seed independent CLASSES order
    write_document(doc, path, space)


def write_document(doc: ezdxf.document.Drawing, path: str | os.PathLike,
                   space: "_FastSpace | None" = None) -> None:
    """Save ``doc`` to ``path`` with the entities of ``space`` (None: its own model space's)."""
    if space is None:
        doc.saveas(os.fspath(path))
        return
    from io import StringIO

    buf = StringIO()
    doc.write(buf)
    with open(os.fspath(path), "wt", encoding=doc.output_encoding, errors="dxfreplace") as f:
        f.write(_FastSpace.splice(buf.getvalue(), space.text()))  # as ezdxf's saveas opens it


def _transform(ring: np.ndarray, rotation_deg: float, dx_mm: float, dy_mm: float) -> np.ndarray:
    """Rotate a bulge ring about the origin, then translate; bulges are unchanged."""
    c, s = _cos_sin_deg(rotation_deg)
    x = ring[:, 0] * c - ring[:, 1] * s + dx_mm
    y = ring[:, 0] * s + ring[:, 1] * c + dy_mm
    return np.column_stack([x, y, ring[:, 2]])


def _cos_sin_deg(rotation_deg: float) -> tuple[float, float]:
    """cos and sin of an angle in degrees, exact for multiples of 90°."""
    r = float(rotation_deg) % 360.0
    exact = {0.0: (1.0, 0.0), 90.0: (0.0, 1.0), 180.0: (-1.0, 0.0), 270.0: (0.0, -1.0)}
    if r in exact:
        return exact[r]
    a = math.radians(r)
    return math.cos(a), math.sin(a)


def _add_ring(msp, ring: np.ndarray, layer: str, name: str, extents: _Extents,
              close: bool = True) -> None:
    xyb = _quantised_xyb(ring, name)
    e = msp.add_lwpolyline(
        xyb,
        format="xyb",
        close=close,
        dxfattribs={"layer": layer, "color": LAYER_COLOURS[layer]},
    )
    extents.polyline(e, xyb)


def _label_anchor(part: FlatPart) -> tuple[float, float, float]:
    """Label point inside the material and a text height that fits there: x, y [mm], h [mm]."""
    x, y, room = part.label_spot()
    h = min(LABEL_MAX_HEIGHT_MM, max(LABEL_MIN_HEIGHT_MM, 0.8 * room))
    return x, y, h


#: ezdxf's tag format: group code right-aligned in 3, then the value as ``str`` gives it
_TAG = "%3d\n%s\n"


class _FastSpace:
    """The model space of ``doc`` written as DXF text exactly as ezdxf writes it, to the byte
    (a test holds every template's parts and sheets to ezdxf's own files), without ezdxf's
    objects for the bulk: LWPOLYLINE and CIRCLE become text here; TEXT goes through ezdxf's own
    exporter. Handles come from the document's generator in the order the entities are added,
    as ezdxf would give them; :meth:`splice` puts the entities into the written document."""

    def __init__(self, doc) -> None:
        self.doc = doc
        self.owner = doc.modelspace().layout_key
        self.chunks: list = []
        self.types: set[str] = set()
        self.objects: list = []  # what each add_* returned, for the full extents check

    def entities(self) -> list:
        """Every entity as an ezdxf object (slow: for :data:`CHECK_EXTENTS`)."""
        return [o.entity() if isinstance(o, _Virtual) else o for o in self.objects]

    def _head(self, dxftype: str, dxfattribs: dict, subclass: str) -> str:
        self.types.add(dxftype)
        return (f"  0\n{dxftype}\n  5\n{self.doc.entitydb.handles.next()}\n330\n{self.owner}\n"
                f"100\nAcDbEntity\n  8\n{dxfattribs['layer']}\n 62\n{dxfattribs['color']}\n"
                f"100\n{subclass}\n")

    def add_lwpolyline(self, points, format: str = "xyb", close: bool = False,
                       dxfattribs=None):
        a = np.asarray(points, dtype=np.float64).reshape(len(points), -1)
        pts = np.zeros((len(a), 3))
        pts[:, :a.shape[1]] = a[:, :3]
        attribs = dict(dxfattribs)
        lines = [" 10", "", " 20", ""] * len(pts)
        lines[1::4] = map(repr, pts[:, 0].tolist())  # str(float), as ezdxf's "%s" writes it
        ys = list(map(repr, pts[:, 1].tolist()))
        for k in np.flatnonzero(pts[:, 2]).tolist():
            ys[k] += f"\n 42\n{float(pts[k, 2])!r}"
        lines[3::4] = ys
        self.chunks.append(self._head("LWPOLYLINE", attribs, "AcDbPolyline")
                           + _TAG % (90, len(pts)) + _TAG % (70, 1 if close else 0)
                           + ("\n".join(lines) + "\n" if len(pts) else ""))
        self.objects.append(_Virtual("LWPOLYLINE", attribs, pts.tolist(), close))
        return self.objects[-1]

    def add_circle(self, center, radius: float, dxfattribs=None):
        attribs = dict(dxfattribs)
        x, y = (float(v) for v in center[:2])
        r = float(radius)
        self.chunks.append(self._head("CIRCLE", attribs, "AcDbCircle")
                           + f" 10\n{x}\n 20\n{y}\n 30\n0.0\n 40\n{r}\n")
        self.objects.append(_Virtual("CIRCLE", {**attribs, "center": (x, y, 0.0), "radius": r},
                                     None, False))
        return self.objects[-1]

    def add_text(self, text: str, *, height=None, rotation=None, dxfattribs=None):
        from ezdxf.entities import factory
        from ezdxf.math import Vec3

        attribs = dict(dxfattribs or {})
        attribs["text"] = str(text)
        if height is not None:
            attribs["height"] = float(height)
        if rotation is not None:
            attribs["rotation"] = float(rotation)
        attribs.setdefault("insert", Vec3())
        e = factory.new("TEXT", dxfattribs=attribs)
        e.dxf.handle = self.doc.entitydb.handles.next()
        e.dxf.owner = self.owner
        self.types.add("TEXT")
        self.chunks.append(e)  # exported at the end: its placement is set after this call
        self.objects.append(e)
        return e

    def text(self) -> str:
        from io import StringIO

        from ezdxf.lldxf.tagwriter import TagWriter

        out = []
        for c in self.chunks:
            if isinstance(c, str):
                out.append(c)
            else:
                buf = StringIO()
                c.export_dxf(TagWriter(buf, dxfversion=self.doc.dxfversion))
                out.append(buf.getvalue())
        return "".join(out)

    @staticmethod
    def splice(written: str, entities: str) -> str:
        marker = "  2\nENTITIES\n"
        at = written.index(marker) + len(marker)
        return written[:at] + entities + written[at:]


class _Virtual:
    """What :class:`_Extents` needs of an entity written by :class:`_FastSpace`: the ezdxf
    entity, made only when its box must be measured (:meth:`entity`)."""

    def __init__(self, dxftype: str, attribs: dict, points, closed: bool) -> None:
        self.dxftype, self.attribs, self.points, self.closed = dxftype, attribs, points, closed

    def entity(self):
        from ezdxf.entities import factory

        if self.dxftype == "LWPOLYLINE":
            e = factory.new("LWPOLYLINE", dxfattribs=self.attribs)
            e.set_points(self.points, format="xyb")
            e.closed = self.closed
            return e
        return factory.new(self.dxftype, dxfattribs=self.attribs)


def _add_part(
    msp,
    part: FlatPart,
    extents: _Extents,
    *,
    kerf_offset_mm: float,
    rotation_deg: float = 0.0,
    dx_mm: float = 0.0,
    dy_mm: float = 0.0,
    label: tuple[float, float, float] | None = None,
    etch: bool = False,
    cut_only: bool = False,
    bridges=None,
) -> None:
    """Write one part instance: its id etched (``etch``), inner contours, round holes, outer
    contour (open at each of ``bridges``, a :class:`fabgen.bridges.Bridges` in the part's
    frame), label (none when ``cut_only``)."""
    mark = part.id_mark() if etch else None
    for i, stroke in enumerate(mark.strokes() if mark is not None else ()):
        pts = _transform(np.column_stack([stroke, np.zeros(len(stroke))]), rotation_deg, dx_mm,
                         dy_mm)
        xy = np.round(pts[:, :2], _DECIMALS) + 0.0
        e = msp.add_lwpolyline(xy.tolist(), format="xy", close=False,
                               dxfattribs={"layer": LAYER_ETCH,
                                           "color": LAYER_COLOURS[LAYER_ETCH]})
        extents.maybe(e, xy.min(axis=0), xy.max(axis=0))
    ext, ints = part.bulge_rings(kerf_offset_mm)
    circles = part.tool_circles(kerf_offset_mm)
    for i, ring in enumerate(ints):
        _add_ring(msp, _transform(ring, rotation_deg, dx_mm, dy_mm), LAYER_CUT_INNER,
                  f"part {part.part_id} cut-out {i}", extents)
    if len(circles):
        centres = _transform(
            np.column_stack([circles[:, :2], np.zeros(len(circles))]), rotation_deg, dx_mm, dy_mm
        )
        for (cx, cy, _), r in zip(centres, circles[:, 2]):
            c, rq = np.array([_q(cx), _q(cy)]), _q(r)
            e = msp.add_circle(
                (c[0], c[1]),
                rq,
                dxfattribs={"layer": LAYER_CUT_INNER, "color": LAYER_COLOURS[LAYER_CUT_INNER]},
            )
            extents.maybe(e, c - rq, c + rq)
    if bridges is not None and bridges.count:
        from fabgen.bridges import open_pieces

        for i, piece in enumerate(open_pieces(ext, bridges)):
            _add_ring(msp, _transform(piece, rotation_deg, dx_mm, dy_mm), LAYER_CUT_OUTER,
                      f"part {part.part_id} exterior piece {i}", extents, close=False)
    else:
        _add_ring(msp, _transform(ext, rotation_deg, dx_mm, dy_mm), LAYER_CUT_OUTER,
                  f"part {part.part_id} exterior", extents)
    if cut_only:
        return
    lx, ly, h = label if label is not None else _label_anchor(part)
    (tx, ty, _), = _transform(np.array([[lx, ly, 0.0]]), rotation_deg, dx_mm, dy_mm)
    text = msp.add_text(
        part.label_text,
        height=_q(h),
        rotation=_readable(rotation_deg),
        dxfattribs={"layer": LAYER_LABEL, "color": LAYER_COLOURS[LAYER_LABEL]},
    )
    text.set_placement((_q(tx), _q(ty)), align=TextEntityAlignment.MIDDLE_CENTER)
    reach = (len(part.label_text) + 2) * _q(h)  # far more than the text's box in any rotation
    extents.maybe(text, np.array([_q(tx), _q(ty)]) - reach, np.array([_q(tx), _q(ty)]) + reach)


def _readable(rotation_deg: float) -> float:
    """Text rotation that keeps a centred label upright: 180 -> 0, 270 -> 90 [deg]."""
    r = float(rotation_deg) % 360.0
    return r - 180.0 if 90.0 < r <= 270.0 else (r - 360.0 if r > 270.0 else r)


def write_part_dxf(path: str | os.PathLike, part: FlatPart, *, kerf_offset_mm: float = 0.0,
                   etch: bool = False) -> None:
    """Write one part type, 1:1 in part-local coordinates, to ``path`` (use a ``_mm.dxf`` name).

    kerf_offset_mm : tool-path offset away from the material (half the kerf) [mm]; 0 = nominal
    etch : its id as single-stroke text on ``ETCH`` (:meth:`FlatPart.id_mark`)
    """
    with _fixed_meta():
        doc = _new_doc()
        extents = _Extents()
        space = _FastSpace(doc) if FAST_WRITER else None
        _add_part(space or doc.modelspace(), part, extents, kerf_offset_mm=kerf_offset_mm,
                  etch=etch)
        _save(doc, path, extents, space)


def write_sheet_dxf(
    path: str | os.PathLike,
    sheet: SheetLayout,
    parts_by_id: Mapping[str, FlatPart],
    *,
    kerf_offset_mm: float = 0.0,
    etch: bool = False,
    cut_only: bool = False,
    bridges: Mapping | None = None,
) -> None:
    """Write one nested sheet: every placed instance, plus the sheet outline on ``SHEET``.

    sheet : placements from :func:`fabgen.nest.nest_parts` (sheet corner at the origin) [mm, deg]
    parts_by_id : part types by ``part_id``
    kerf_offset_mm : tool-path offset away from the material (half the kerf) [mm]; 0 = nominal
    cut_only : the file a CAM takes as it is: only the layers the machine processes
        (``CUT_INNER``, ``CUT_OUTER`` and ``ETCH`` when ``etch``), no sheet outline, no labels
    bridges : {part id: :class:`fabgen.bridges.Bridges`}: those parts' outer contours are
        drawn open at their bridges
    """
    missing = sorted({p.part_id for p in sheet.placements} - set(parts_by_id))
    if missing:
        raise GeometryError(f"sheet {sheet.sheet_index}: no part type for ids {missing}")
    labels = {pid: _label_anchor(parts_by_id[pid]) for pid in sorted({p.part_id for p in sheet.placements})}
    with _fixed_meta():
        doc = _new_doc()
        space = _FastSpace(doc) if FAST_WRITER else None
        msp = space or doc.modelspace()
        w, h = _q(sheet.width_mm), _q(sheet.height_mm)
        if not cut_only:
            msp.add_lwpolyline(
                [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)],
                format="xy",
                close=True,
                dxfattribs={"layer": LAYER_SHEET, "color": LAYER_COLOURS[LAYER_SHEET]},
            )
        extents = _Extents()
        if not cut_only:  # the sheet's outline is drawn: the extents hold it
            extents.exact(np.array([[0.0, 0.0], [w, h]]))
        for pl in sheet.placements:
            _add_part(
                msp,
                parts_by_id[pl.part_id],
                extents,
                kerf_offset_mm=kerf_offset_mm,
                rotation_deg=pl.rotation_deg,
                dx_mm=pl.dx_mm,
                dy_mm=pl.dy_mm,
                label=labels[pl.part_id],
                etch=etch,
                cut_only=cut_only,
                bridges=(bridges or {}).get(pl.part_id),
            )
        _save(doc, path, extents, space)
