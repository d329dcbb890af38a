"""Read fabgen cut files back (tests and review): contours, arcs and labels from a DXF.

Uses ezdxf's own path flattening (``ezdxf.path.make_path``), not fabgen's arc code, so a
round trip checks the writer against an independent arc interpretation.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import ezdxf
import numpy as np
from ezdxf import path as ezpath
from shapely.geometry import Polygon

from fabgen.io.dxf import CUT_LAYERS, LAYER_CUT_INNER, LAYER_CUT_OUTER, LAYER_LABEL, LAYER_SHEET

#: largest chord error when flattening arcs read back [mm]
READ_TOLERANCE_MM = 1e-3


@dataclass(frozen=True, slots=True, kw_only=True)
class CutContour:
    """One closed contour on a cut layer.

    layer : ``CUT_INNER`` or ``CUT_OUTER``
    dxftype : ``LWPOLYLINE`` or ``CIRCLE``
    closed : the closed flag (always true for a circle)
    color : the entity's own ACI colour
    polygon : the contour flattened to :data:`READ_TOLERANCE_MM` [mm]
    xyb : (n, 3) float64 LWPOLYLINE vertices and bulges [mm, -]; (0, 3) for a circle
    circle : (cx, cy, r) [mm] for a circle, else None
    """

    layer: str
    dxftype: str
    closed: bool
    color: int
    polygon: Polygon
    xyb: np.ndarray
    circle: tuple[float, float, float] | None


@dataclass(frozen=True, slots=True, kw_only=True)
class DxfContents:
    """What a fabgen DXF holds, in file order.

    insunits : ``$INSUNITS`` header value (4 = mm)
    dxfversion : e.g. ``AC1015``
    n_entities : number of modelspace entities [-]
    audit_errors : number of errors ``doc.audit()`` reported [-]
    contours : cut-layer contours in file order
    labels : (text, x [mm], y [mm]) of TEXT on the LABEL layer
    sheet_outlines : polygons on the SHEET layer [mm]
    entity_types_by_layer : sorted (layer, dxftype) pairs present
    """

    insunits: int
    dxfversion: str
    n_entities: int
    audit_errors: int
    contours: tuple[CutContour, ...]
    labels: tuple[tuple[str, float, float], ...]
    sheet_outlines: tuple[Polygon, ...]
    entity_types_by_layer: tuple[tuple[str, str], ...]


def _flatten(entity) -> Polygon:
    p = ezpath.make_path(entity)
    pts = [(v.x, v.y) for v in p.flattening(distance=READ_TOLERANCE_MM)]
    return Polygon(pts)


def read_dxf(path: str | os.PathLike) -> DxfContents:
    """Read a fabgen DXF (part or sheet) with ezdxf."""
    doc = ezdxf.readfile(os.fspath(path))
    auditor = doc.audit()
    msp = doc.modelspace()
    contours: list[CutContour] = []
    labels: list[tuple[str, float, float]] = []
    sheets: list[Polygon] = []
    types: set[tuple[str, str]] = set()
    n = 0
    for e in msp:
        n += 1
        layer, kind = e.dxf.layer, e.dxftype()
        types.add((layer, kind))
        if layer in CUT_LAYERS and kind == "LWPOLYLINE":
            xyb = np.array([(x, y, b) for x, y, _, _, b in e.get_points("xyseb")], dtype=np.float64)
            contours.append(
                CutContour(layer=layer, dxftype=kind, closed=bool(e.closed), color=e.dxf.color,
                           polygon=_flatten(e), xyb=xyb, circle=None)
            )
        elif layer in CUT_LAYERS and kind == "CIRCLE":
            c = e.dxf.center
            contours.append(
                CutContour(layer=layer, dxftype=kind, closed=True, color=e.dxf.color,
                           polygon=_flatten(e), xyb=np.zeros((0, 3)),
                           circle=(float(c.x), float(c.y), float(e.dxf.radius)))
            )
        elif layer == LAYER_LABEL and kind == "TEXT":
            a = e.dxf.align_point if e.dxf.hasattr("align_point") else e.dxf.insert
            labels.append((e.dxf.text, float(a.x), float(a.y)))
        elif layer == LAYER_SHEET and kind == "LWPOLYLINE":
            sheets.append(_flatten(e))
    return DxfContents(
        insunits=int(doc.header.get("$INSUNITS", 0)),
        dxfversion=doc.dxfversion,
        n_entities=n,
        audit_errors=len(auditor.errors),
        contours=tuple(contours),
        labels=tuple(labels),
        sheet_outlines=tuple(sheets),
        entity_types_by_layer=tuple(sorted(types)),
    )


def read_cut_polygons(path: str | os.PathLike) -> dict[str, list[Polygon]]:
    """Flattened cut contours by layer: ``{"CUT_INNER": [...], "CUT_OUTER": [...]}`` [mm]."""
    out: dict[str, list[Polygon]] = {LAYER_CUT_INNER: [], LAYER_CUT_OUTER: []}
    for c in read_dxf(path).contours:
        out[c.layer].append(c.polygon)
    return out


def assemble_parts(contents: DxfContents) -> list[Polygon]:
    """Material polygons: each outer contour minus the inner contours it contains [mm].

    Contours are grouped by file order (a part's inner contours precede its outer one), which is
    also checked: an inner contour must lie inside the outer contour that follows it.
    """
    parts: list[Polygon] = []
    pending: list[Polygon] = []
    for c in contents.contours:
        if c.layer == LAYER_CUT_INNER:
            pending.append(c.polygon)
            continue
        shell = c.polygon
        for hole in pending:
            if not shell.contains(hole):
                raise ValueError("an inner contour is not inside the outer contour that follows it")
        parts.append(Polygon(shell.exterior.coords, [h.exterior.coords for h in pending]))
        pending = []
    if pending:
        raise ValueError(f"{len(pending)} inner contours after the last outer contour")
    return parts


def concave_corner_radii(xyb: np.ndarray, *, angle_tol_rad: float = 0.02) -> np.ndarray:
    """Radii of the material-side concave corners of a closed bulge ring [mm].

    The material is on the left (exterior counter-clockwise, holes clockwise). A clockwise arc
    is a concave fillet and gives its radius; a sharp right turn between two segments (tangent
    directions differing by more than ``angle_tol_rad``) gives 0.
    """
    xy = xyb[:, :2]
    b = xyb[:, 2]
    nxt = np.roll(xy, -1, axis=0)
    chord = nxt - xy
    c = np.hypot(chord[:, 0], chord[:, 1])
    sweep = 4.0 * np.arctan(b)
    heading = np.arctan2(chord[:, 1], chord[:, 0])
    start_dir = heading - sweep / 2.0  # tangent leaving vertex i
    end_dir = heading + sweep / 2.0  # tangent arriving at vertex i + 1
    turn = start_dir - np.roll(end_dir, 1)
    turn = (turn + math.pi) % (2.0 * math.pi) - math.pi
    radii = [0.0] * int(np.sum(turn < -angle_tol_rad))
    arcs = b < 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        r = c[arcs] / (2.0 * np.abs(np.sin(sweep[arcs] / 2.0)))
    return np.concatenate([np.array(radii), r])


def signed_area(xyb: np.ndarray) -> float:
    """Shoelace area of the vertices (ignoring bulges) [mm²]; positive counter-clockwise."""
    x, y = xyb[:, 0], xyb[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
