"""The overlay's drawing primitives (OpenCV): a canvas that blends by opacity, sub-pixel geometry
from WKT, outlined text and the symbols' billboards. Pixels in, pixels out; ``observer.overlay``
decides what goes where."""

from __future__ import annotations

import math
from collections.abc import Callable

import cv2
import numpy as np
import numpy.typing as npt
import shapely
import shapely.wkt
from shapely.geometry.base import BaseGeometry

from observer.overlay_style import BGR
from swarm.core.messages import Symbol

FloatArray = npt.NDArray[np.float64]
U8Image = npt.NDArray[np.uint8]
ToImage = Callable[[FloatArray], FloatArray]  # (N, 2) points of some frame to (N, 2) pixels

SHIFT = 4  # sub-pixel bits for cv2 drawing
SCALE = 1 << SHIFT
FONT = cv2.FONT_HERSHEY_SIMPLEX
_WKT_CACHE: dict[str, BaseGeometry | None] = {}


class Canvas:
    """Draws into layers grouped by opacity, then blends each group once onto the frame."""

    def __init__(self, frame: U8Image) -> None:
        self.orig = frame
        self.out = frame.copy()
        self._groups: dict[int, U8Image] = {}

    def layer(self, alpha: float) -> U8Image | None:
        """The image to draw into at opacity ``alpha`` (None: invisible)."""
        a = round(max(0.0, min(1.0, alpha)) * 20)  # 5 % steps
        if a <= 0:
            return None
        if a >= 20:
            return self.out
        img = self._groups.get(a)
        if img is None:
            img = self._groups[a] = self.orig.copy()
        return img

    def finish(self) -> U8Image:
        """Blend each group onto the frame where it was drawn on, within its bounding box only."""
        base = self.out
        height, width = base.shape[:2]
        for a, img in sorted(self._groups.items()):
            diff = cv2.absdiff(img, self.orig)
            x, y, w3, h = cv2.boundingRect(diff.reshape(height, width * 3))  # over bytes: 3 per pixel
            if w3 == 0 or h == 0:
                continue
            box = (slice(y, y + h), slice(x // 3, (x + w3 + 2) // 3))
            drawn = cv2.transform(diff[box], np.ones((1, 3))) > 0  # any channel changed (saturating sum)
            w = a / 20.0
            blended = cv2.addWeighted(img[box], w, base[box], 1.0 - w, 0.0)
            np.copyto(base[box], blended, where=drawn[:, :, None])
        return base


def fixed(points: FloatArray) -> npt.NDArray[np.int32]:
    """Pixels (N, 2) as cv2's fixed-point (N, 1, 2) int32 at ``SHIFT`` sub-pixel bits."""
    return np.round(points * SCALE).astype(np.int32).reshape(-1, 1, 2)


def fixed_point(p: FloatArray) -> tuple[int, int]:
    """One pixel (2,) as a fixed-point cv2 point."""
    q = np.round(p * SCALE)
    return int(q[0]), int(q[1])


def draw_text(img: U8Image, text: str, org: tuple[float, float], colour: BGR, scale: float = 0.42) -> None:
    p = (round(org[0]), round(org[1]))
    cv2.putText(img, text, p, FONT, scale, (0, 0, 0), 3, cv2.LINE_AA)  # a dark rim: readable on any floor
    cv2.putText(img, text, p, FONT, scale, colour, 1, cv2.LINE_AA)


def finite(points: FloatArray) -> bool:
    """Pixels that can be drawn: some, all finite, none absurdly far off the frame."""
    return bool(points.size) and bool(np.all(np.isfinite(points))) and bool(np.all(np.abs(points) < 1e5))


def parse_item_wkt(wkt: str) -> BaseGeometry | None:
    """The geometry of ``wkt``, or None if it does not parse (cached: layers repeat every frame)."""
    if wkt in _WKT_CACHE:
        return _WKT_CACHE[wkt]
    try:
        geom: BaseGeometry | None = shapely.wkt.loads(wkt)
    except Exception:  # shapely raises GEOSException / ShapelyError subclasses
        geom = None
    if len(_WKT_CACHE) > 4096:
        _WKT_CACHE.clear()
    _WKT_CACHE[wkt] = geom
    return geom


def draw_geometry(img: U8Image, fill_img: U8Image | None, geom: BaseGeometry,
                  to_image: ToImage, colour: BGR, width: int) -> bool:
    """Draw one shapely geometry; ``to_image`` maps (N, 2) local points to pixels. False: nothing drawable."""
    kind = geom.geom_type
    if kind in ("MultiPoint", "MultiLineString", "MultiPolygon", "GeometryCollection"):
        drew = False
        for part in geom.geoms:  # type: ignore[attr-defined]
            drew = draw_geometry(img, fill_img, part, to_image, colour, width) or drew
        return drew
    if geom.is_empty:
        return False
    if kind == "Point":
        px = to_image(np.asarray(shapely.get_coordinates(geom)))
        if not finite(px):
            return False
        c = fixed(px)[0, 0]
        cv2.circle(img, (int(c[0]), int(c[1])), max(3, width + 1) * SCALE, colour, -1, cv2.LINE_AA, SHIFT)
        return True
    if kind == "LineString":
        px = to_image(np.asarray(shapely.get_coordinates(geom)))
        if not finite(px):
            return False
        cv2.polylines(img, [fixed(px)], False, colour, width, cv2.LINE_AA, SHIFT)
        return True
    if kind == "Polygon":
        rings = [geom.exterior, *geom.interiors]  # type: ignore[attr-defined]
        pts = [to_image(np.asarray(shapely.get_coordinates(r))) for r in rings]
        if not all(finite(p) for p in pts):
            return False
        polys = [fixed(p) for p in pts]
        if fill_img is not None:
            cv2.fillPoly(fill_img, polys, colour, cv2.LINE_AA, SHIFT)
        cv2.polylines(img, polys, True, colour, width, cv2.LINE_AA, SHIFT)
        return True
    return False


def geometry_anchor(geom: BaseGeometry, to_image: ToImage) -> FloatArray | None:
    """Where a geometry's label goes: the pixel (2,) of its last point (the end of a line, where a plan's
    label reads best); None if it has none on the frame."""
    coords = np.asarray(shapely.get_coordinates(geom))
    if not coords.size:
        return None
    px = to_image(coords[-1:])
    return px[0] if finite(px) else None


def text_width(text: str, scale: float) -> float:
    """The width (px) ``draw_text`` takes for ``text`` at ``scale``."""
    return float(cv2.getTextSize(text, FONT, scale, 1)[0][0])


def symbol_size(name: str, sym: Symbol) -> tuple[float, float]:
    """The (width, height) px ``draw_symbol`` takes for this symbol (its row included)."""
    if sym.kind == "text":
        return text_width(f"{name}: {(sym.text or '')[:40]}", 0.4), 15.0
    x0 = 6 + text_width(name, 0.36)
    if sym.kind == "gauge":
        return x0 + 50, 15.0
    return x0 + 7 * min(len(sym.values or []), 32), 23.0


def draw_symbol(img: U8Image, name: str, sym: Symbol, org: tuple[float, float], colour: BGR) -> float:
    """Draw one symbol at ``org`` (left, baseline); returns the next row's baseline."""
    x, y = org
    if sym.kind == "text":
        draw_text(img, f"{name}: {(sym.text or '')[:40]}", (x, y), colour, 0.4)
        return y + 15
    values = list(sym.values or [])
    span = sym.hi - sym.lo

    def frac(val: float) -> float:
        f = (val - sym.lo) / span if span > 0 and math.isfinite(val) else 0.0
        return max(0.0, min(1.0, f))

    h = 18
    if sym.kind == "bars":
        y += h - 11  # the bars stand on this row's baseline: leave them the room above it
    draw_text(img, name, (x, y), colour, 0.36)
    x0 = x + 6 + cv2.getTextSize(name, FONT, 0.36, 1)[0][0]
    if sym.kind == "gauge":
        f = frac(values[0]) if values else 0.0
        top = round(y - 9)
        cv2.rectangle(img, (int(x0), top), (int(x0) + 50, top + 9), (40, 40, 40), -1)
        cv2.rectangle(img, (int(x0), top), (int(x0 + 50 * f), top + 9), colour, -1)
        cv2.rectangle(img, (int(x0), top), (int(x0) + 50, top + 9), colour, 1)
        return y + 15
    for i, val in enumerate(values[:32]):
        bh = round(h * frac(val))
        bx = int(x0 + i * 7)
        cv2.rectangle(img, (bx, int(y) - h), (bx + 5, int(y)), (40, 40, 40), -1)
        if bh > 0:
            cv2.rectangle(img, (bx, int(y) - bh), (bx + 5, int(y)), colour, -1)
    return y + 16
