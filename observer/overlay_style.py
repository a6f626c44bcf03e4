"""The overlay's classes and colours: what is drawn, in which colour and at which opacity.

Classes: every viz layer and symbol name a robot publishes, plus the built-in ``@ids`` (id labels
and heading ticks), ``@axes`` (the world frame's axes), ``@history`` (track history), ``@log``
(each robot's last log line). Each class has a visibility, an optional colour override and an
alpha (opacity) multiplied with each item's own style alpha. ``OverlaySettings`` holds them and may
be changed from any thread (the page does) while ``observer.overlay.draw_overlay`` reads a snapshot.
"""

from __future__ import annotations

import colorsys
import re
import threading
import zlib
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import Any

from swarm.core.errors import ConfigError

BGR = tuple[int, int, int]

IDS, AXES, HISTORY, LOG = "@ids", "@axes", "@history", "@log"
BUILTIN_CLASSES = (IDS, AXES, HISTORY, LOG)
CLASS_RE = re.compile(r"^@?[A-Za-z0-9_-]{1,64}$")
COLOUR_RE = re.compile(r"^#(?:[0-9a-fA-F]{3}|[0-9a-fA-F]{6})$")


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


@dataclass(frozen=True)
class ClassStyle:
    visible: bool = True
    color: str | None = None  # None: the item's own colour, else the robot's
    alpha: float = 1.0

    def as_map(self) -> dict[str, Any]:
        return {"visible": self.visible, "color": self.color, "alpha": self.alpha}

    def colour_or(self, default: BGR) -> BGR:
        """The class's colour override, else ``default``."""
        return parse_colour(self.color) if self.color else default


class OverlaySettings:
    """Per-class visibility, colour override and alpha; safe to change from any thread."""

    def __init__(self, *, history_length: int = 60) -> None:
        self._lock = threading.Lock()
        self._classes: dict[str, ClassStyle] = {name: ClassStyle() for name in BUILTIN_CLASSES}
        self.history_length = history_length

    MAX_CLASSES = 256  # class names kept (robots name their layers): the rest are drawn in their default style

    def register(self, name: str) -> None:
        """Make a class known (shown by default) without changing it if it is known; beyond
        ``MAX_CLASSES`` a new name is not kept (it still draws, as an unchanged class does)."""
        with self._lock:
            if name not in self._classes and len(self._classes) < self.MAX_CLASSES:
                self._classes[name] = ClassStyle()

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
            if name not in self._classes and len(self._classes) >= self.MAX_CLASSES:
                raise ConfigError(f"class {name!r}: already {self.MAX_CLASSES} classes, no room for another")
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


def class_names(viz_keys: Iterable[tuple[str, str]], symbol_keys: Iterable[tuple[str, str]]) -> list[str]:
    """The built-in classes, then every published layer and symbol name, sorted."""
    names = {layer for _, layer in viz_keys} | {name for _, name in symbol_keys}
    return [*BUILTIN_CLASSES, *sorted(names)]
