"""The augmented view: each robot's published state drawn over the observer camera's frame.

Pure apart from OpenCV drawing. The chain of conventions.md: a point in a robot's frame R goes to
the world G through that robot's tracked pose (x, y, theta), then to the image through the inverse
of H_image_to_world. Geometry published in frame "world" skips the first step.

    settings = OverlaySettings()
    settings.set("plan", visible=False)                 # any thread, takes effect on the next frame
    out = draw_overlay(frame, H_image_to_world=H, robots=reports, viz=viz, symbols=symbols,
                       logs=logs, settings=settings, history=history)

Classes: every viz layer and symbol name a robot publishes, plus the built-in ``@ids`` (id labels
and heading ticks), ``@axes`` (the world frame's axes), ``@history`` (track history), ``@log``
(each robot's last log line). Each class has a visibility, an optional colour override and an
alpha (opacity) multiplied with each item's own style alpha.
"""

from __future__ import annotations

import colorsys
import functools
import math
import re
import threading
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol

import cv2
import numpy as np
import numpy.typing as npt
import shapely
import shapely.wkt
from shapely.geometry.base import BaseGeometry

from observer.homography import apply_homography, check_homography
from observer.image_plane import ImagePlane
from swarm.camera import CameraInfo
from swarm.errors import ConfigError
from swarm.messages import Log, Symbol, Viz

FloatArray = npt.NDArray[np.float64]
U8Image = npt.NDArray[np.uint8]
BGR = tuple[int, int, int]

IDS, AXES, HISTORY, LOG = "@ids", "@axes", "@history", "@log"
BUILTIN_CLASSES = (IDS, AXES, HISTORY, LOG)
CLASS_RE = re.compile(r"^@?[A-Za-z0-9_-]{1,64}$")
COLOUR_RE = re.compile(r"^#(?:[0-9a-fA-F]{3}|[0-9a-fA-F]{6})$")
SHIFT = 4  # sub-pixel bits for cv2 drawing
SCALE = 1 << SHIFT
FONT = cv2.FONT_HERSHEY_SIMPLEX


class Tracked(Protocol):
    """What the overlay needs of a tracked robot (observer.observer.TrackReport has it)."""

    @property
    def id(self) -> str | None: ...
    @property
    def u(self) -> float: ...
    @property
    def v(self) -> float: ...
    @property
    def x(self) -> float: ...
    @property
    def y(self) -> float: ...
    @property
    def theta(self) -> float | None: ...


# --- transforms ---------------------------------------------------------------------------------


def robot_to_world(points: npt.ArrayLike, pose: tuple[float, float, float]) -> FloatArray:
    """Points (N, 2) in a robot's frame R to the world G, given the pose (x, y, theta) of R in G."""
    x, y, theta = pose
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    c, s = math.cos(theta), math.sin(theta)
    return np.column_stack((x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]))


def world_to_robot(points: npt.ArrayLike, pose: tuple[float, float, float]) -> FloatArray:
    """Points (N, 2) in the world G to the frame R of a robot at pose (x, y, theta) in G."""
    x, y, theta = pose
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    dx, dy = p[:, 0] - x, p[:, 1] - y
    c, s = math.cos(theta), math.sin(theta)
    return np.column_stack((c * dx + s * dy, -s * dx + c * dy))


def world_to_image(H_image_to_world: npt.ArrayLike, points: npt.ArrayLike) -> FloatArray:
    """World points (N, 2) to pixels through the inverse of H_image_to_world."""
    return apply_homography(np.linalg.inv(check_homography(H_image_to_world)), points)


def _robot_px(plane: ImagePlane, pose: tuple[float, float, float], points: FloatArray) -> FloatArray:
    return plane.to_image(robot_to_world(points, pose))


def image_to_world(H_image_to_world: npt.ArrayLike, points: npt.ArrayLike) -> FloatArray:
    return apply_homography(H_image_to_world, points)


# --- colours ------------------------------------------------------------------------------------


def parse_colour(text: str) -> BGR:
    """``#rgb`` or ``#rrggbb`` to a BGR triple; ConfigError otherwise."""
    if not isinstance(text, str) or not COLOUR_RE.match(text):
        raise ConfigError(f"colour {text!r} must be #rgb or #rrggbb")
    h = text[1:]
    if len(h) == 3:
        h = "".join(ch * 2 for ch in h)
    r, g, b = int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)
    return (b, g, r)


def robot_colour(robot_id: str) -> BGR:
    """A stable, saturated colour per robot id (hashed hue)."""
    hue = (zlib.crc32(robot_id.encode()) % 360) / 360.0
    r, g, b = colorsys.hsv_to_rgb(hue, 0.85, 1.0)
    return (int(b * 255), int(g * 255), int(r * 255))


# --- live settings ------------------------------------------------------------------------------


@dataclass(frozen=True)
class ClassStyle:
    visible: bool = True
    color: str | None = None  # None: the item's own colour, else the robot's
    alpha: float = 1.0

    def as_map(self) -> dict[str, Any]:
        return {"visible": self.visible, "color": self.color, "alpha": self.alpha}


class OverlaySettings:
    """Per-class visibility, colour override and alpha; safe to change from any thread."""

    def __init__(self, *, history_length: int = 60) -> None:
        self._lock = threading.Lock()
        self._classes: dict[str, ClassStyle] = {name: ClassStyle() for name in BUILTIN_CLASSES}
        self.history_length = history_length

    def register(self, name: str) -> None:
        """Make a class known (shown by default) without changing it if it is known."""
        with self._lock:
            self._classes.setdefault(name, ClassStyle())

    def set(self, name: str, *, visible: bool | None = None, color: str | None = None,
            alpha: float | None = None, clear_color: bool = False) -> ClassStyle:
        """Change class ``name`` (registering it); ConfigError on a bad name, colour or alpha."""
        if not isinstance(name, str) or not CLASS_RE.fullmatch(name):
            raise ConfigError(f"invalid class name {name!r}")
        if visible is not None and not isinstance(visible, bool):
            raise ConfigError(f"visible must be true or false, got {visible!r}")
        if color is not None:
            parse_colour(color)
        if alpha is not None:
            if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not 0.0 <= alpha <= 1.0:
                raise ConfigError(f"alpha must be a number within [0, 1], got {alpha!r}")
            alpha = float(alpha)
        with self._lock:
            style = self._classes.get(name, ClassStyle())
            if visible is not None:
                style = replace(style, visible=visible)
            if color is not None:
                style = replace(style, color=color)
            elif clear_color:
                style = replace(style, color=None)
            if alpha is not None:
                style = replace(style, alpha=alpha)
            self._classes[name] = style
            return style

    def get(self, name: str) -> ClassStyle:
        with self._lock:
            return self._classes.get(name, ClassStyle())

    def snapshot(self) -> dict[str, ClassStyle]:
        with self._lock:
            return dict(self._classes)


# --- drawing ------------------------------------------------------------------------------------


class _Canvas:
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


def _fixed(points: FloatArray) -> npt.NDArray[np.int32]:
    return np.round(points * SCALE).astype(np.int32).reshape(-1, 1, 2)


def _text(img: U8Image, text: str, org: tuple[float, float], colour: BGR, scale: float = 0.42) -> None:
    p = (round(org[0]), round(org[1]))
    cv2.putText(img, text, p, FONT, scale, (0, 0, 0), 3, cv2.LINE_AA)  # a dark rim: readable on any floor
    cv2.putText(img, text, p, FONT, scale, colour, 1, cv2.LINE_AA)


def _finite(points: FloatArray) -> bool:
    return bool(points.size) and bool(np.all(np.isfinite(points))) and bool(np.all(np.abs(points) < 1e5))


_WKT_CACHE: dict[str, BaseGeometry | None] = {}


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


def _draw_geometry(img: U8Image, fill_img: U8Image | None, geom: BaseGeometry,
                   to_image: Any, colour: BGR, width: int) -> bool:
    """Draw one shapely geometry; ``to_image`` maps (N, 2) local points to pixels. False: nothing drawable."""
    kind = geom.geom_type
    if kind in ("MultiPoint", "MultiLineString", "MultiPolygon", "GeometryCollection"):
        drew = False
        for part in geom.geoms:  # type: ignore[attr-defined]
            drew = _draw_geometry(img, fill_img, part, to_image, colour, width) or drew
        return drew
    if geom.is_empty:
        return False
    if kind == "Point":
        px = to_image(np.asarray(shapely.get_coordinates(geom)))
        if not _finite(px):
            return False
        c = _fixed(px)[0, 0]
        cv2.circle(img, (int(c[0]), int(c[1])), max(3, width + 1) * SCALE, colour, -1, cv2.LINE_AA, SHIFT)
        return True
    if kind == "LineString":
        px = to_image(np.asarray(shapely.get_coordinates(geom)))
        if not _finite(px):
            return False
        cv2.polylines(img, [_fixed(px)], False, colour, width, cv2.LINE_AA, SHIFT)
        return True
    if kind == "Polygon":
        rings = [geom.exterior, *geom.interiors]  # type: ignore[attr-defined]
        pts = [to_image(np.asarray(shapely.get_coordinates(r))) for r in rings]
        if not all(_finite(p) for p in pts):
            return False
        fixed = [_fixed(p) for p in pts]
        if fill_img is not None:
            cv2.fillPoly(fill_img, fixed, colour, cv2.LINE_AA, SHIFT)
        cv2.polylines(img, fixed, True, colour, width, cv2.LINE_AA, SHIFT)
        return True
    return False


def _anchor(geom: BaseGeometry, to_image: Any) -> FloatArray | None:
    coords = np.asarray(shapely.get_coordinates(geom))
    if not coords.size:
        return None
    px = to_image(coords[-1:])  # the end of a line, where a plan's label reads best
    return px[0] if _finite(px) else None


@dataclass
class DrawStats:
    items: int = 0
    skipped: int = 0  # unparseable WKT, robot-frame geometry of a robot with no heading, off-plane points


def draw_overlay(frame: U8Image, *, H_image_to_world: npt.ArrayLike, robots: Sequence[Tracked],
                 viz: Mapping[tuple[str, str], Viz] | None = None,
                 symbols: Mapping[tuple[str, str], Symbol] | None = None,
                 logs: Mapping[str, Sequence[Log]] | None = None,
                 settings: OverlaySettings | None = None,
                 history: Mapping[str, Sequence[tuple[float, float]]] | None = None,
                 axis_length: float = 0.5, stats: DrawStats | None = None, lens: CameraInfo | None = None) -> U8Image:
    """A copy of ``frame`` (BGR) with the swarm's state drawn on it (see the module docstring).
    ``lens``: the camera's distortion, when H_image_to_world is on undistorted pixels.

    ``viz`` and ``symbols`` are keyed by (robot id, layer name); only robots in ``robots`` with an
    id are drawn (robot-frame geometry also needs a heading; world-frame geometry only an id).
    """
    settings = settings or OverlaySettings()
    stats = stats if stats is not None else DrawStats()
    classes = settings.snapshot()
    plane = ImagePlane(H_image_to_world=check_homography(H_image_to_world), lens=lens)
    canvas = _Canvas(frame)
    tracked = {r.id: r for r in robots if r.id is not None}

    def style_of(name: str) -> ClassStyle:
        return classes.get(name, ClassStyle())

    def world_px(p: FloatArray) -> FloatArray:
        return plane.to_image(p)

    # world axes
    st = style_of(AXES)
    img = canvas.layer(st.alpha) if st.visible else None
    if img is not None:
        px = world_px(np.array([[0.0, 0.0], [axis_length, 0.0], [0.0, axis_length]]))
        if _finite(px):
            o, ex, ey = (tuple(int(c) for c in np.round(p * SCALE)) for p in px)
            cx = parse_colour(st.color) if st.color else (0, 0, 255)
            cy = parse_colour(st.color) if st.color else (0, 200, 0)
            cv2.arrowedLine(img, o, ex, cx, 2, cv2.LINE_AA, SHIFT, 0.1)
            cv2.arrowedLine(img, o, ey, cy, 2, cv2.LINE_AA, SHIFT, 0.1)
            _text(img, "x", (px[1][0] + 4, px[1][1] + 4), cx)
            _text(img, "y", (px[2][0] + 4, px[2][1] + 4), cy)
            _text(img, "G", (px[0][0] - 14, px[0][1] + 14), (255, 255, 255))

    # track history
    st = style_of(HISTORY)
    img = canvas.layer(st.alpha) if st.visible and history else None
    if img is not None and history:
        for rid, pts in history.items():
            if len(pts) >= 2:
                colour = parse_colour(st.color) if st.color else robot_colour(rid)
                cv2.polylines(img, [_fixed(np.asarray(pts, dtype=np.float64))], False, colour, 1, cv2.LINE_AA, SHIFT)

    # geometry layers
    for (rid, layer), msg in sorted((viz or {}).items()):
        r = tracked.get(rid)
        st = style_of(layer)
        if r is None or not st.visible or not msg.items:
            continue
        to_image: Callable[[FloatArray], FloatArray] = world_px
        if msg.frame == "robot":
            if r.theta is None:
                stats.skipped += len(msg.items)
                continue
            to_image = functools.partial(_robot_px, plane, (float(r.x), float(r.y), float(r.theta)))
        for it in msg.items:
            geom = parse_item_wkt(it.wkt)
            if geom is None:
                stats.skipped += 1
                continue
            s = it.style or {}
            try:
                own = parse_colour(s["color"]) if isinstance(s.get("color"), str) else None
            except ConfigError:
                own = None
            colour = parse_colour(st.color) if st.color else (own or robot_colour(rid))
            a = s.get("alpha", 1.0)
            a = float(a) if isinstance(a, (int, float)) and not isinstance(a, bool) and 0 <= a <= 1 else 1.0
            w = s.get("width", 2.0)
            width = max(1, min(20, round(w))) if isinstance(w, (int, float)) and math.isfinite(w) else 2
            target = canvas.layer(st.alpha * a)
            if target is None:
                continue
            fill = canvas.layer(st.alpha * a / 3.0) if s.get("fill") is True else None
            if _draw_geometry(target, fill, geom, to_image, colour, width):
                stats.items += 1
                if it.label:
                    anchor = _anchor(geom, to_image)
                    if anchor is not None:
                        _text(target, it.label, (anchor[0] + 5, anchor[1] - 5), colour, 0.38)
            else:
                stats.skipped += 1

    # billboards: id, symbols, last log line, stacked to the right of each robot
    by_robot: dict[str, list[tuple[str, Symbol]]] = {}
    for (rid, name), sym in sorted((symbols or {}).items()):
        by_robot.setdefault(rid, []).append((name, sym))
    for rid, r in sorted(tracked.items()):
        colour = robot_colour(rid)
        u, v = float(r.u), float(r.v)
        if not (math.isfinite(u) and math.isfinite(v)):
            continue
        row = v - 10.0
        st = style_of(IDS)
        img = canvas.layer(st.alpha) if st.visible else None
        if img is not None:
            c = parse_colour(st.color) if st.color else colour
            centre = (round(u * SCALE), round(v * SCALE))
            cv2.circle(img, centre, 12 * SCALE, c, 2, cv2.LINE_AA, SHIFT)
            if r.theta is not None:
                tip = world_px(robot_to_world(np.array([[0.12, 0.0]]), (r.x, r.y, r.theta)))
                if _finite(tip):
                    cv2.line(img, centre, tuple(int(q) for q in np.round(tip[0] * SCALE)),
                             c, 2, cv2.LINE_AA, SHIFT)
            _text(img, rid, (u + 15, row), c, 0.5)
            row += 16
        for name, sym in by_robot.get(rid, []):
            st = style_of(name)
            img = canvas.layer(st.alpha) if st.visible else None
            if img is None:
                continue
            c = parse_colour(st.color) if st.color else colour
            row = _draw_symbol(img, name, sym, (u + 15, row), c)
        st = style_of(LOG)
        img = canvas.layer(st.alpha) if st.visible else None
        lines = (logs or {}).get(rid)
        if img is not None and lines:
            last = lines[-1]
            c = parse_colour(st.color) if st.color else (230, 230, 230)
            _text(img, last.text[:48], (u + 15, row), c, 0.38)
    return canvas.finish()


def _draw_symbol(img: U8Image, name: str, sym: Symbol, org: tuple[float, float], colour: BGR) -> float:
    """Draw one symbol at ``org`` (left, baseline); returns the next row's baseline."""
    x, y = org
    if sym.kind == "text":
        _text(img, f"{name}: {(sym.text or '')[:40]}", (x, y), colour, 0.4)
        return y + 15
    values = list(sym.values or [])
    span = sym.hi - sym.lo

    def frac(val: float) -> float:
        f = (val - sym.lo) / span if span > 0 and math.isfinite(val) else 0.0
        return max(0.0, min(1.0, f))

    h = 18
    if sym.kind == "bars":
        y += h - 11  # the bars stand on this row's baseline: leave them the room above it
    _text(img, name, (x, y), colour, 0.36)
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


def class_names(viz_keys: Iterable[tuple[str, str]], symbol_keys: Iterable[tuple[str, str]]) -> list[str]:
    """The built-in classes, then every published layer and symbol name, sorted."""
    names = {layer for _, layer in viz_keys} | {name for _, name in symbol_keys}
    return [*BUILTIN_CLASSES, *sorted(names)]
