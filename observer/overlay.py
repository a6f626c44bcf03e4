"""The augmented view: each robot's published state drawn over the observer camera's frame.

Pure apart from OpenCV drawing. The chain of conventions.md: a point in a robot's frame R goes to
the world G through that robot's tracked pose (x, y, theta), then to the image through the inverse
of H_image_to_world. Geometry published in frame "world" skips the first step.

    settings = OverlaySettings()
    settings.set("plan", visible=False)                 # any thread, takes effect on the next frame
    out = draw_overlay(frame, H_image_to_world=H, robots=reports, viz=viz, symbols=symbols,
                       logs=logs, settings=settings, history=history)

``draw_overlay`` runs one pass per kind of thing, in this order (later ones draw on top): the world
axes, track histories, the viz layers' geometry, then each robot's billboard (its id ring and
heading tick, its symbols, its last log line). The classes, colours and opacities are in
``observer.overlay_style``; the OpenCV primitives in ``observer.overlay_canvas``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import cv2
import numpy as np
import numpy.typing as npt

from observer.declutter import Label, place_labels
from observer.homography import apply_homography, check_homography
from observer.image_plane import ImagePlane
from observer.overlay_canvas import (
    SCALE,
    SHIFT,
    Canvas,
    ToImage,
    draw_geometry,
    draw_symbol,
    draw_text,
    finite,
    fixed,
    fixed_point,
    geometry_anchor,
    parse_item_wkt,
    symbol_size,
    text_width,
)
from observer.overlay_style import (
    AXES,
    BGR,
    BUILTIN_CLASSES,
    HISTORY,
    IDS,
    LOG,
    ClassStyle,
    OverlaySettings,
    class_names,
    parse_colour,
    robot_colour,
)
from swarm.core.camera import CameraInfo
from swarm.core.errors import ConfigError
from swarm.core.messages import Log, Symbol, Viz, VizItem

__all__ = [
    "AXES", "BUILTIN_CLASSES", "HISTORY", "IDS", "LOG", "ClassStyle", "DrawStats", "OverlaySettings", "Tracked",
    "class_names", "draw_overlay", "image_to_world", "parse_colour", "parse_item_wkt", "robot_colour",
    "robot_to_world", "world_to_image", "world_to_robot",
]

FloatArray = npt.NDArray[np.float64]
U8Image = npt.NDArray[np.uint8]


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


def image_to_world(H_image_to_world: npt.ArrayLike, points: npt.ArrayLike) -> FloatArray:
    return apply_homography(H_image_to_world, points)


def _robot_px(plane: ImagePlane, pose: tuple[float, float, float], points: FloatArray) -> FloatArray:
    return plane.to_image(robot_to_world(points, pose))


# --- the passes ---------------------------------------------------------------------------------


@dataclass
class DrawStats:
    items: int = 0
    skipped: int = 0  # unparseable WKT, robot-frame geometry of a robot with no heading, off-plane points
    labels_hidden: int = 0  # robots crowded so that their label had no free place (observer.declutter)


@dataclass
class _Pass:
    """What every pass draws with: the canvas, the image plane, the class styles and the tracked robots."""

    canvas: Canvas
    plane: ImagePlane
    classes: Mapping[str, ClassStyle]
    tracked: Mapping[str, Tracked]
    stats: DrawStats

    def style(self, name: str) -> ClassStyle:
        return self.classes.get(name, ClassStyle())

    def layer(self, style: ClassStyle) -> U8Image | None:
        """The image to draw a class into, None if it is hidden."""
        return self.canvas.layer(style.alpha) if style.visible else None


def _draw_axes(p: _Pass, axis_length: float) -> None:
    """The world frame G: red +x, green +y arrows from its origin."""
    st = p.style(AXES)
    img = p.layer(st)
    if img is None:
        return
    px = p.plane.to_image(np.array([[0.0, 0.0], [axis_length, 0.0], [0.0, axis_length]]))
    if not finite(px):
        return
    o, ex, ey = (fixed_point(q) for q in px)
    cx, cy = st.colour_or((0, 0, 255)), st.colour_or((0, 200, 0))
    cv2.arrowedLine(img, o, ex, cx, 2, cv2.LINE_AA, SHIFT, 0.1)
    cv2.arrowedLine(img, o, ey, cy, 2, cv2.LINE_AA, SHIFT, 0.1)
    draw_text(img, "x", (px[1][0] + 4, px[1][1] + 4), cx)
    draw_text(img, "y", (px[2][0] + 4, px[2][1] + 4), cy)
    draw_text(img, "G", (px[0][0] - 14, px[0][1] + 14), (255, 255, 255))


def _draw_history(p: _Pass, history: Mapping[str, Sequence[tuple[float, float]]]) -> None:
    """Each robot's recent pixels as a thin line in its colour."""
    st = p.style(HISTORY)
    img = p.layer(st) if history else None
    if img is None:
        return
    for rid, pts in history.items():
        if len(pts) >= 2:
            colour = st.colour_or(robot_colour(rid))
            cv2.polylines(img, [fixed(np.asarray(pts, dtype=np.float64))], False, colour, 1, cv2.LINE_AA, SHIFT)


def _item_style(style: Mapping[str, Any] | None) -> tuple[BGR | None, float, int, bool]:
    """A viz item's own (colour or None, alpha, line width in px, filled), bad values replaced by defaults."""
    s = style or {}
    try:
        own = parse_colour(s["color"]) if isinstance(s.get("color"), str) else None
    except ConfigError:
        own = None
    a = s.get("alpha", 1.0)
    alpha = float(a) if isinstance(a, (int, float)) and not isinstance(a, bool) and 0 <= a <= 1 else 1.0
    w = s.get("width", 2.0)
    width = max(1, min(20, round(w))) if isinstance(w, (int, float)) and math.isfinite(w) else 2
    return own, alpha, width, s.get("fill") is True


def _draw_item(p: _Pass, item: VizItem, st: ClassStyle, rid: str, to_image: ToImage) -> None:
    """One WKT item of a layer, with its label at its end; counted in the stats."""
    geom = parse_item_wkt(item.wkt)
    if geom is None:
        p.stats.skipped += 1
        return
    own, alpha, width, fill = _item_style(item.style)
    colour = st.colour_or(own or robot_colour(rid))
    target = p.canvas.layer(st.alpha * alpha)
    if target is None:
        return
    fill_img = p.canvas.layer(st.alpha * alpha / 3.0) if fill else None
    if not draw_geometry(target, fill_img, geom, to_image, colour, width):
        p.stats.skipped += 1
        return
    p.stats.items += 1
    if item.label:
        anchor = geometry_anchor(geom, to_image)
        if anchor is not None:
            draw_text(target, item.label, (anchor[0] + 5, anchor[1] - 5), colour, 0.38)


def _draw_layers(p: _Pass, viz: Mapping[tuple[str, str], Viz]) -> None:
    """Every shown layer of every tracked robot, robot-frame geometry through the robot's pose; and
    the world-frame layers of what is no robot (a source keyed "navigator/ID": its beacon's area)."""
    for (rid, layer), msg in sorted(viz.items()):
        r = p.tracked.get(rid)
        st = p.style(layer)
        untracked_ok = "/" in rid and msg.frame == "world"
        if (r is None and not untracked_ok) or not st.visible or not msg.items:
            continue
        to_image: ToImage = p.plane.to_image
        if msg.frame == "robot" and r is not None:
            if r.theta is None:
                p.stats.skipped += len(msg.items)
                continue
            to_image = functools.partial(_robot_px, p.plane, (float(r.x), float(r.y), float(r.theta)))
        for item in msg.items:
            _draw_item(p, item, st, rid, to_image)


def _draw_id(p: _Pass, rid: str, r: Tracked, row: float, left: float | None) -> float:
    """The robot's ring, heading tick and (``left``: where its label goes; None: hidden) id;
    returns the next row's baseline."""
    st = p.style(IDS)
    img = p.layer(st)
    if img is None:
        return row
    c = st.colour_or(robot_colour(rid))
    u, v = float(r.u), float(r.v)
    centre = (round(u * SCALE), round(v * SCALE))
    cv2.circle(img, centre, 12 * SCALE, c, 2, cv2.LINE_AA, SHIFT)
    if r.theta is not None:
        tip = p.plane.to_image(robot_to_world(np.array([[0.12, 0.0]]), (r.x, r.y, r.theta)))
        if finite(tip):
            cv2.line(img, centre, fixed_point(tip[0]), c, 2, cv2.LINE_AA, SHIFT)
    if left is not None:
        draw_text(img, rid, (left, row), c, 0.5)
    return row + 16


def _draw_symbols(p: _Pass, rid: str, left: float, row: float, symbols: Sequence[tuple[str, Symbol]]) -> float:
    """The robot's shown symbols, one row each; returns the next row's baseline."""
    for name, sym in symbols:
        st = p.style(name)
        img = p.layer(st)
        if img is not None:
            row = draw_symbol(img, name, sym, (left, row), st.colour_or(robot_colour(rid)))
    return row


def _draw_last_log(p: _Pass, left: float, row: float, lines: Sequence[Log] | None) -> None:
    st = p.style(LOG)
    img = p.layer(st)
    if img is not None and lines:
        draw_text(img, lines[-1].text[:48], (left, row), st.colour_or((230, 230, 230)), 0.38)


def _draw_billboards(p: _Pass, symbols: Mapping[tuple[str, str], Symbol], logs: Mapping[str, Sequence[Log]]) -> None:
    """Id, symbols and last log line, stacked to the right of each tracked robot."""
    by_robot: dict[str, list[tuple[str, Symbol]]] = {}
    for (rid, name), sym in sorted(symbols.items()):
        by_robot.setdefault(rid, []).append((name, sym))
    shown = {rid: r for rid, r in p.tracked.items() if math.isfinite(float(r.u)) and math.isfinite(float(r.v))}
    labels = []
    for rid, r in shown.items():
        sizes = [(text_width(rid, 0.5), 16.0), *(symbol_size(n, s) for n, s in by_robot.get(rid, []))]
        if logs.get(rid):
            sizes.append((text_width(logs[rid][-1].text[:48], 0.38), 12.0))
        labels.append(Label(rid, float(r.u), float(r.v), max(w for w, _ in sizes), sum(h for _, h in sizes),
                            priority=len(sizes)))
    height, width = p.canvas.orig.shape[:2]
    places = place_labels(labels, width, height)
    for rid, r in sorted(shown.items()):
        box = places.get(rid)
        left = None if box is None else box[0]
        p.stats.labels_hidden += box is None
        top = float(r.v) - 10.0 if box is None else box[1] + 12.0  # the id's baseline
        row = _draw_id(p, rid, r, top, left)
        if left is not None:
            row = _draw_symbols(p, rid, left, row, by_robot.get(rid, []))
            _draw_last_log(p, left, row, logs.get(rid))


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
    p = _Pass(canvas=Canvas(frame),
              plane=ImagePlane(H_image_to_world=check_homography(H_image_to_world), lens=lens),
              classes=(settings or OverlaySettings()).snapshot(),
              tracked={r.id: r for r in robots if r.id is not None},
              stats=stats if stats is not None else DrawStats())
    _draw_axes(p, axis_length)
    _draw_history(p, history or {})
    _draw_layers(p, viz or {})
    _draw_billboards(p, symbols or {}, logs or {})
    return p.canvas.finish()
