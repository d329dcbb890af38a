"""Line drawings of cut files, drawn with Pillow: contours in mm on a white page, as PNG and SVG.

A :class:`Picture` is a list of drawing items in page pixels (y down), written either as a PNG
(Pillow's ImageDraw at :data:`SUPERSAMPLE` times the size, each block of pixels averaged into one
for antialiasing) or as a plain SVG (one ``<polyline>`` per contour, ``<circle>``, ``<text>``;
numbers written with two decimals: 0.01 px). A :class:`View` maps a window in mm onto a box of
the page at one uniform scale (y up in mm, down on the page); :meth:`View.px_many` transforms
many loops in one pass. Items are drawn in the order they were added; :meth:`Picture.clip`
gives a layer shown only inside a box (an enlarged detail). :meth:`Picture.segments` draws many
separate lines (a frame's elements) as one item, :meth:`Picture.squares` square markers, and
:meth:`Picture.vertical_scale_bar` the scale of a view whose vertical is stretched.

Text is set in DejaVu Sans, the TrueType font matplotlib ships, so a picture renders the same on
every machine with the same Pillow. Both outputs are deterministic: the same drawing gives the
same bytes (no timestamps; a fixed zlib level).
"""

from __future__ import annotations

import importlib.util
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from html import escape
from pathlib import Path

import numpy as np

#: the PNG is drawn this many times larger, then reduced (antialiasing)
SUPERSAMPLE = 2
#: zlib level of the PNG: 3 encodes in a third of the default level's time, files ~10 % larger
PNG_COMPRESS_LEVEL = 3
FONT_FILE = "DejaVuSans.ttf"
FONT_FAMILY = "DejaVu Sans, Bitstream Vera Sans, sans-serif"


def font_path() -> Path:
    """DejaVu Sans from matplotlib's data folder (found without importing matplotlib)."""
    spec = importlib.util.find_spec("matplotlib")
    if spec is not None and spec.submodule_search_locations:
        p = Path(next(iter(spec.submodule_search_locations))) / "mpl-data/fonts/ttf" / FONT_FILE
        if p.is_file():
            return p
    import matplotlib

    return Path(matplotlib.get_data_path()) / "fonts" / "ttf" / FONT_FILE


@lru_cache(maxsize=64)
def _font(size_px: int):
    from PIL import ImageFont

    return ImageFont.truetype(os.fspath(font_path()), size_px)


def text_width(text: str, size_px: float) -> float:
    """Advance width of ``text`` at ``size_px`` [page px]."""
    big = _font(max(1, round(size_px * SUPERSAMPLE)))
    return big.getlength(text) / SUPERSAMPLE


def nice_length(max_mm: float) -> float:
    """The largest 1, 2 or 5 x 10^k not above ``max_mm`` [mm] (> 0)."""
    if not max_mm > 0:
        raise ValueError(f"nice_length needs a positive length, got {max_mm!r}")
    k = math.floor(math.log10(max_mm))
    for m in (5, 2, 1):
        v = float(f"{m}e{k}")
        if v <= max_mm * (1 + 1e-12):
            return v
    return float(f"1e{k - 1}")  # pragma: no cover - log10 rounding


@dataclass(frozen=True, slots=True)
class View:
    """A window ``(x0, y0, x1, y1)`` [mm] drawn at ``scale`` [px/mm] with its (x0, y1) corner at
    page pixel ``(left, top)``; ``box`` is the page box ``(left, top, right, bottom)`` [px]."""

    x0: float
    y0: float
    x1: float
    y1: float
    scale: float
    left: float
    top: float

    @classmethod
    def fit(cls, window_mm: Sequence[float], box_px: Sequence[float], *,
            grow: bool = False) -> View:
        """The largest uniform scale showing ``window_mm`` whole in ``box_px``, centred; with
        ``grow`` the window widens about its centre to fill the box (more of the drawing shows)."""
        x0, y0, x1, y1 = (float(v) for v in window_mm)
        bl, bt, br, bb = (float(v) for v in box_px)
        w, h = max(x1 - x0, 1e-9), max(y1 - y0, 1e-9)
        s = min((br - bl) / w, (bb - bt) / h)
        if grow:
            cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
            w, h = (br - bl) / s, (bb - bt) / s
            x0, x1, y0, y1 = cx - w / 2, cx + w / 2, cy - h / 2, cy + h / 2
        return cls(x0, y0, x1, y1, s, bl + ((br - bl) - w * s) / 2, bt + ((bb - bt) - h * s) / 2)

    @property
    def box(self) -> tuple[float, float, float, float]:
        return (self.left, self.top, self.left + (self.x1 - self.x0) * self.scale,
                self.top + (self.y1 - self.y0) * self.scale)

    def px(self, xy_mm: np.ndarray) -> np.ndarray:
        """(n, 2) [mm] -> (n, 2) float64 page pixels."""
        xy = np.asarray(xy_mm, dtype=np.float64).reshape(-1, 2)
        return np.column_stack([self.left + (xy[:, 0] - self.x0) * self.scale,
                                self.top + (self.y1 - xy[:, 1]) * self.scale])

    def px_many(self, loops_mm: Sequence[np.ndarray]) -> list[np.ndarray]:
        """Many (n_i, 2) [mm] loops transformed in one pass."""
        if not loops_mm:
            return []
        sizes = np.fromiter((len(r) for r in loops_mm), dtype=np.int64, count=len(loops_mm))
        flat = self.px(np.concatenate([np.asarray(r, dtype=np.float64).reshape(-1, 2)
                                       for r in loops_mm]))
        return np.split(flat, np.cumsum(sizes)[:-1])


@dataclass(frozen=True, slots=True)
class _Lines:
    loops: tuple[np.ndarray, ...]  # page px
    colour: str
    width: float
    fill: str | None


@dataclass(frozen=True, slots=True)
class _Segments:
    ends: np.ndarray  # (s, 2, 2) page px
    colour: str
    width: float


@dataclass(frozen=True, slots=True)
class _Circles:
    centres: np.ndarray  # (k, 2) page px
    radii: np.ndarray  # (k,) page px
    colour: str | None
    width: float
    fill: str | None


@dataclass(frozen=True, slots=True)
class _Text:
    x: float
    y: float
    text: str
    size: float
    colour: str
    anchor: str  # Pillow's: l/m/r + a/m/s/d
    vertical: bool
    halo: str | None


def dashed(loop_px: np.ndarray, on_px: float, off_px: float) -> list[np.ndarray]:
    """The dashes of a polyline: pieces ``on_px`` long every ``on_px + off_px`` of its length
    (a dash turns a corner with the line), found for all dashes at once."""
    p = np.asarray(loop_px, dtype=np.float64)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    if len(p) < 2 or s[-1] <= 0:
        return []
    period = on_px + off_px
    starts = np.arange(0.0, s[-1], period)
    ends = np.minimum(starts + on_px, s[-1])
    k = np.floor(s / period)
    phase = s - k * period
    corner = (phase > 0) & (phase < on_px) & (s < s[-1])  # vertices inside a dash
    t = np.concatenate([starts, s[corner], ends])
    dash = np.concatenate([np.arange(len(starts)), k[corner].astype(np.int64),
                           np.arange(len(starts))])
    order = np.lexsort((t, dash))
    t, dash = t[order], dash[order]
    xy = np.column_stack([np.interp(t, s, p[:, 0]), np.interp(t, s, p[:, 1])])
    return np.split(xy, np.flatnonzero(np.diff(dash)) + 1)


class Picture:
    """A page of ``width_px`` x ``height_px`` (white unless ``background``) and what is drawn on it,
    in drawing order; every coordinate is in page pixels (origin top left, y down)."""

    def __init__(self, width_px: int, height_px: int, *, background: str = "#ffffff"):
        self.width = int(width_px)
        self.height = int(height_px)
        self.background = background
        self.items: list = []  # _Lines, _Segments, _Circles, _Text, _Clip in drawing order

    # ---------------------------------------------------------------- drawing
    def polylines(self, loops_px: Sequence[np.ndarray], *, colour: str, width: float = 1.0,
                  dash: tuple[float, float] | None = None) -> None:
        """Polylines (a closed loop repeats its first point) of ``width`` [px]; ``dash`` (on, off)
        [px] cuts them into dashes."""
        loops = [np.asarray(r, dtype=np.float64) for r in loops_px if len(r) >= 2]
        if dash is not None:
            loops = [d for r in loops for d in dashed(r, *dash)]
        if loops:
            self.items.append(_Lines(tuple(loops), colour, float(width), None))

    def segments(self, ends_px: np.ndarray, *, colour: str, width: float = 1.0) -> None:
        """Many separate straight lines, (s, 2, 2) end points [px] (a frame's elements): one item,
        transformed for the page in one pass; drawn in order, each as one line."""
        ends = np.asarray(ends_px, dtype=np.float64).reshape(-1, 2, 2)
        if len(ends):
            self.items.append(_Segments(ends, colour, float(width)))

    def polygons(self, loops_px: Sequence[np.ndarray], *, fill: str, colour: str | None = None,
                 width: float = 1.0) -> None:
        """Filled polygons, outlined in ``colour`` when given."""
        loops = tuple(np.asarray(r, dtype=np.float64) for r in loops_px if len(r) >= 3)
        if loops:
            self.items.append(_Lines(loops, colour or "", float(width) if colour else 0.0, fill))

    def rectangle(self, box_px: Sequence[float], *, colour: str | None = None, width: float = 1.0,
                  fill: str | None = None, dash: tuple[float, float] | None = None) -> None:
        x0, y0, x1, y1 = box_px
        ring = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]], dtype=np.float64)
        if fill is not None:
            self.polygons([ring], fill=fill)
        if colour is not None:
            self.polylines([ring], colour=colour, width=width, dash=dash)

    def circles(self, centres_px: np.ndarray, radii_px, *, colour: str | None, width: float = 1.0,
                fill: str | None = None) -> None:
        c = np.asarray(centres_px, dtype=np.float64).reshape(-1, 2)
        if len(c):
            r = np.broadcast_to(np.asarray(radii_px, dtype=np.float64), (len(c),)).copy()
            self.items.append(_Circles(c, r, colour, float(width), fill))

    def squares(self, centres_px: np.ndarray, side_px: float, *, fill: str,
                colour: str | None = None, width: float = 1.0) -> None:
        """Filled squares of ``side_px`` [px] centred on (k, 2) points [px] (markers), built for all
        points in one pass."""
        c = np.asarray(centres_px, dtype=np.float64).reshape(-1, 2)
        corners = 0.5 * float(side_px) * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]],
                                                  dtype=np.float64)
        self.polygons(list(c[:, None, :] + corners), fill=fill, colour=colour, width=width)

    def text(self, x_px: float, y_px: float, text: str, *, size: float, colour: str = "#000000",
             anchor: str = "la", vertical: bool = False, halo: str | None = None) -> None:
        """``text`` at (x, y) [px], ``size`` [px], placed by Pillow's ``anchor`` (l/m/r then
        a/m/s/d: left/middle/right, ascender/middle/baseline/descender); ``vertical`` turns it
        90° counter-clockwise about the anchor; ``halo`` outlines the glyphs in that colour."""
        self.items.append(_Text(float(x_px), float(y_px), str(text), float(size), colour, anchor,
                                vertical, halo))

    def legend(self, right_px: float, y_px: float, entries: Sequence[tuple[str, str, float, bool]],
               *, size: float) -> None:
        """A row of (label, colour, width, dashed) line samples, ending at ``right_px``."""
        sample, gap = 2.2 * size, 1.6 * size
        x = right_px - sum(sample + 0.5 * size + text_width(lb, size) for lb, *_ in entries) \
            - gap * (len(entries) - 1)
        for label, colour, width, is_dashed in entries:
            line = np.array([[x, y_px], [x + sample, y_px]])
            self.polylines([line], colour=colour, width=width,
                           dash=(0.45 * size, 0.3 * size) if is_dashed else None)
            self.text(x + sample + 0.5 * size, y_px, label, size=size, anchor="lm")
            x += sample + 0.5 * size + text_width(label, size) + gap

    def scale_bar(self, view: View, x_px: float, y_px: float, *, max_px: float, size: float,
                  colour: str = "#000000") -> tuple[float, float]:
        """A bar of a nice length in mm (1, 2 or 5 x 10^k, at most ``max_px`` long) with its left
        end at (x, y) [px] and its length written beside it; returns (length [mm], [px])."""
        length_mm = nice_length(max_px / view.scale)
        length_px = length_mm * view.scale
        h = max(2.0, 0.22 * size)
        self.rectangle((x_px, y_px - h / 2, x_px + length_px, y_px + h / 2), fill=colour)
        for xe in (x_px, x_px + length_px):  # end ticks
            self.rectangle((xe - 0.5, y_px - 0.6 * size, xe + 0.5, y_px + h / 2), fill=colour)
        self.text(x_px + length_px + 0.5 * size, y_px, f"{length_mm:g} mm", size=size,
                  colour=colour, anchor="lm")
        return length_mm, length_px

    def vertical_scale_bar(self, x_px: float, y_px: float, *, px_per_mm: float, max_px: float,
                           size: float, colour: str = "#000000", label: str = "{} mm"
                           ) -> tuple[float, float]:
        """A vertical bar of a nice length (1, 2 or 5 x 10^k mm, at most ``max_px`` long) rising
        from (x, y) [px] at ``px_per_mm`` (a view whose vertical is stretched), ``label`` (its
        ``{}`` the length) written upright beside it; returns (length [mm], [px])."""
        length_mm = nice_length(max_px / px_per_mm)
        length_px = length_mm * px_per_mm
        h = max(2.0, 0.22 * size)
        self.rectangle((x_px - h / 2, y_px - length_px, x_px + h / 2, y_px), fill=colour)
        for ye in (y_px - length_px, y_px):  # end ticks
            self.rectangle((x_px - h / 2, ye - 0.5, x_px + 0.6 * size, ye + 0.5), fill=colour)
        self.text(x_px + 0.6 * size + 0.3 * size, y_px - length_px / 2,
                  label.format(f"{length_mm:g}"), size=size, colour=colour, anchor="ma",
                  vertical=True)
        return length_mm, length_px

    def scale_and_size(self, view: View, y_px: float, size_mm: tuple[float, float], *,
                       left: float, right: float, size: float, what: str = "overall"
                       ) -> tuple[float, float]:
        """One line under a view: a scale bar from ``left`` (at most a quarter of the width) and
        ``what`` W x H mm ending at ``right``; returns the bar's (length [mm], [px])."""
        bar = self.scale_bar(view, left, y_px, max_px=0.25 * (right - left), size=size)
        self.text(right, y_px, f"{what} {size_mm[0]:.1f} x {size_mm[1]:.1f} mm", size=size,
                  anchor="rm")
        return bar

    def clip(self, box_px: Sequence[float]) -> Picture:
        """A layer whose drawing shows only inside ``box_px`` (left, top, right, bottom) [px]; it
        takes the page's coordinates and is drawn where this call comes in the order."""
        layer = Picture(self.width, self.height, background=self.background)
        self.items.append(_Clip(tuple(float(v) for v in box_px), layer))
        return layer

    # ---------------------------------------------------------------- output
    def png_image(self, supersample: int = SUPERSAMPLE):
        """The drawing as a Pillow RGB image, drawn at ``supersample`` x and reduced by averaging
        each k x k block (a Lanczos resize looks no better on line art and costs 8 x the time)."""
        from PIL import Image

        k = int(supersample)
        img = Image.new("RGB", (self.width * k, self.height * k), self.background)
        _render(img, self.items, k, 0.0, 0.0, None)
        return img.reduce(k) if k > 1 else img

    def png_bytes(self, supersample: int = SUPERSAMPLE) -> bytes:
        import io

        buf = io.BytesIO()
        self.png_image(supersample).save(buf, format="PNG", compress_level=PNG_COMPRESS_LEVEL)
        return buf.getvalue()

    def write_png(self, path: str | os.PathLike, supersample: int = SUPERSAMPLE) -> None:
        Path(path).write_bytes(self.png_bytes(supersample))

    def svg_text(self) -> str:
        """The drawing as SVG 1.1 (page pixels; one element per polyline, circle and text)."""
        out = [f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{self.width}" '
               f'height="{self.height}" viewBox="0 0 {self.width} {self.height}">\n',
               f'<rect width="100%" height="100%" fill="{self.background}"/>\n']
        _svg_items(out, self.items)
        out.append("</svg>\n")
        return "".join(out)

    def write_svg(self, path: str | os.PathLike) -> None:
        Path(path).write_text(self.svg_text(), encoding="utf-8", newline="\n")


@dataclass(frozen=True, slots=True)
class _Clip:
    box: tuple[float, float, float, float]  # page px
    layer: Picture


def _render(img, items, k: int, ox: float, oy: float, box) -> None:
    """Draw ``items`` onto ``img`` at ``k`` x, page point (ox, oy) at the image's origin;
    ``box`` (page px) skips loops wholly outside it."""
    from PIL import Image, ImageDraw

    draw = ImageDraw.Draw(img)
    shift = np.array([ox, oy])
    for it in items:
        if isinstance(it, _Lines):
            w = max(1, round(it.width * k)) if it.width > 0 else 0
            for loop in it.loops:
                if box is not None and (loop[:, 0].max() < box[0] or loop[:, 0].min() > box[2]
                                        or loop[:, 1].max() < box[1] or loop[:, 1].min() > box[3]):
                    continue
                pts = ((loop - shift) * k).ravel().tolist()
                if it.fill is not None:
                    draw.polygon(pts, fill=it.fill)
                if w:
                    draw.line(pts, fill=it.colour, width=w, joint="curve" if w > 3 else None)
        elif isinstance(it, _Segments):
            from PIL import ImageColor

            w = max(1, round(it.width * k))
            ends = it.ends
            if box is not None:
                x, y = ends[:, :, 0], ends[:, :, 1]
                ends = ends[(x.max(axis=1) >= box[0]) & (x.min(axis=1) <= box[2])
                            & (y.max(axis=1) >= box[1]) & (y.min(axis=1) <= box[3])]
            ink = ImageColor.getrgb(it.colour)
            for pts in ((ends - shift) * k).reshape(-1, 4).tolist():
                draw.line(pts, fill=ink, width=w)
        elif isinstance(it, _Circles):
            w = max(1, round(it.width * k))
            for (cx, cy), r in zip(((it.centres - shift) * k).tolist(), (it.radii * k).tolist()):
                r = max(r, 0.5)
                draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=it.fill,
                             outline=it.colour, width=w if it.colour else 0)
        elif isinstance(it, _Clip):
            x0, y0, x1, y1 = (round(v * k) for v in it.box)
            sub = Image.new("RGB", (max(1, x1 - x0), max(1, y1 - y0)), it.layer.background)
            _render(sub, it.layer.items, k, x0 / k, y0 / k, it.box)
            img.paste(sub, (x0 - round(ox * k), y0 - round(oy * k)))
        else:
            _draw_text(img, draw, it, k, ox, oy)


def _svg_items(out: list[str], items) -> None:
    for it in items:
        if isinstance(it, _Lines):
            stroke = (f'stroke="{it.colour}" stroke-width="{it.width:.2f}" '
                      'stroke-linejoin="round" stroke-linecap="round"' if it.width > 0
                      else 'stroke="none"')
            tag = "polygon" if it.fill is not None else "polyline"
            out.append(f'<g fill="{it.fill or "none"}" {stroke}>\n')
            out += [f'<{tag} points="{_points(loop)}"/>\n' for loop in it.loops]
            out.append("</g>\n")
        elif isinstance(it, _Segments):
            q = np.round(it.ends.reshape(-1, 4), 2) + 0.0  # no "-0.00"
            d = " ".join(["M%.2f %.2fL%.2f %.2f"] * len(q)) % tuple(q.ravel().tolist())
            out.append(f'<path d="{d}" fill="none" stroke="{it.colour}" '
                       f'stroke-width="{it.width:.2f}" stroke-linecap="round"/>\n')
        elif isinstance(it, _Circles):
            stroke = (f'stroke="{it.colour}" stroke-width="{it.width:.2f}"' if it.colour
                      else 'stroke="none"')
            out.append(f'<g fill="{it.fill or "none"}" {stroke}>\n')
            out += [f'<circle cx="{cx:.2f}" cy="{cy:.2f}" r="{r:.2f}"/>\n'
                    for (cx, cy), r in zip(it.centres.tolist(), it.radii.tolist())]
            out.append("</g>\n")
        elif isinstance(it, _Clip):
            x0, y0, x1, y1 = it.box
            out.append(f'<svg x="{x0:.2f}" y="{y0:.2f}" width="{x1 - x0:.2f}" '
                       f'height="{y1 - y0:.2f}" viewBox="{x0:.2f} {y0:.2f} {x1 - x0:.2f} '
                       f'{y1 - y0:.2f}">\n')
            _svg_items(out, it.layer.items)
            out.append("</svg>\n")
        else:
            ta = {"l": "start", "m": "middle", "r": "end"}[it.anchor[0]]
            base = {"a": "hanging", "m": "central", "s": "alphabetic",
                    "d": "text-after-edge"}[it.anchor[1]]
            turn = f' transform="rotate(-90 {it.x:.2f} {it.y:.2f})"' if it.vertical else ""
            halo = (f' stroke="{it.halo}" stroke-width="{0.25 * it.size:.2f}" '
                    'paint-order="stroke"' if it.halo else "")
            out.append(f'<text x="{it.x:.2f}" y="{it.y:.2f}" font-family="{FONT_FAMILY}" '
                       f'font-size="{it.size:.2f}" fill="{it.colour}" text-anchor="{ta}" '
                       f'dominant-baseline="{base}"{turn}{halo}>{escape(it.text, quote=False)}'
                       "</text>\n")


def _points(loop: np.ndarray) -> str:
    """SVG points: two decimals, consecutive repeats (after rounding) dropped."""
    q = np.round(np.asarray(loop, dtype=np.float64), 2)
    keep = np.ones(len(q), dtype=bool)
    keep[1:] = np.any(q[1:] != q[:-1], axis=1)
    q = q[keep] + 0.0  # no "-0.00"
    return " ".join(["%.2f,%.2f"] * len(q)) % tuple(q.ravel().tolist())


def _draw_text(img, draw, it: _Text, k: int, ox: float, oy: float) -> None:
    font = _font(max(1, round(it.size * k)))
    halo = max(1, round(0.12 * it.size * k)) if it.halo else 0
    x, y = (it.x - ox) * k, (it.y - oy) * k
    if not it.vertical:
        draw.text((x, y), it.text, fill=it.colour, font=font, anchor=it.anchor,
                  stroke_width=halo, stroke_fill=it.halo)
        return
    from PIL import Image, ImageDraw

    # draw flat on a mask about the anchor, turn it and paste it: the anchor stays put
    left, top, right, bottom = font.getbbox(it.text, anchor=it.anchor, stroke_width=halo)
    pad = halo + 1
    w, h = int(right - left) + 2 * pad, int(bottom - top) + 2 * pad
    ox, oy = pad - left, pad - top  # the anchor inside the mask

    def mask(stroke: int):
        m = Image.new("L", (w, h), 0)
        ImageDraw.Draw(m).text((ox, oy), it.text, fill=255, font=font, anchor=it.anchor,
                               stroke_width=stroke, stroke_fill=255)
        return m.transpose(Image.Transpose.ROTATE_90)  # counter-clockwise: (u, v) -> (v, w - u)

    at = (round(x - oy), round(y - (w - ox)))
    if halo:
        img.paste(it.halo, at, mask(halo))
    img.paste(it.colour, at, mask(0))
