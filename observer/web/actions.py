"""The page's actions: a POST body (JSON) parsed and validated into a typed action. Pure: no I/O,
no state; ``observer.web.app`` applies them.

    action = parse_action("/command", b'{"id": "r1", "kind": "stop"}')   # SendCommand("r1", "stop")

Every refusal is a ``RequestError`` (HTTP 400) naming the field, the bad value and what is allowed.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from observer.overlay_style import CLASS_RE, COLOUR_RE
from observer.web.errors import NotFoundError, RequestError
from swarm.core.errors import KeyExprError
from swarm.core.keys import check_id

FloatArray = npt.NDArray[np.float64]
Body = Mapping[str, Any]
MAX_POINTS = 1000  # a calibration from more clicks than this is not a person clicking


@dataclass(frozen=True)
class SetClass:
    """``POST /classes``: change a class's visibility, colour override or opacity (None: unchanged)."""

    layer: str
    visible: bool | None = None
    color: str | None = None
    clear_color: bool = False  # the page sent color "": back to the items' own colours
    alpha: float | None = None


@dataclass(frozen=True)
class SendCommand:
    """``POST /command``: stop or resume a robot."""

    robot: str
    kind: Literal["stop", "resume"]


@dataclass(frozen=True)
class SendWaypoint:
    """``POST /waypoint``: send a robot to the floor point under pixel (u, v) of the frames as seen."""

    robot: str
    u: float
    v: float


@dataclass(frozen=True, eq=False)
class Calibrate:
    """``POST /calibrate``: clicked pixels (N, 2) of the frames as seen and the world points (N, 2), m,
    typed for them; N >= 4."""

    image_px: FloatArray
    world_m: FloatArray


@dataclass(frozen=True)
class AdjustFrame:
    """``POST /adjust``: the clicked pixel becomes the world origin, the drag direction (if any) +x."""

    origin_px: tuple[float, float]
    direction_px: tuple[float, float] | None = None


Action = SetClass | SendCommand | SendWaypoint | Calibrate | AdjustFrame


def parse_body(raw: bytes) -> Body:
    """The JSON object of a POST body (an empty body is ``{}``); RequestError if it is not one."""
    try:
        body = json.loads(raw or b"{}")
    except ValueError as exc:  # json.JSONDecodeError, UnicodeDecodeError, an integer of over 4300 digits
        raise RequestError(f"the body is not JSON: {exc}") from None
    except RecursionError:
        raise RequestError("the body is nested too deeply to be an action") from None
    if not isinstance(body, dict):
        raise RequestError(f"the body must be a JSON object, got {type(body).__name__}")
    return body


def number(body: Body, name: str) -> float:
    """Field ``name`` as a finite float; RequestError otherwise (true and false are not numbers)."""
    value = body.get(name)
    shown = repr(value)
    as_float = math.nan
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        try:
            as_float = float(value)
        except OverflowError:  # an integer beyond any float (10**400)
            shown = f"an integer of {len(str(value))} digits"
    if not math.isfinite(as_float):
        raise RequestError(f"{name} must be a finite number, got {shown}")
    return as_float


def robot_id(body: Body) -> str:
    """Field ``id`` as a robot id of the key contract; RequestError otherwise."""
    try:
        return check_id(body.get("id"), "robot id")  # type: ignore[arg-type]
    except KeyExprError as exc:
        raise RequestError(exc) from None


def _pixel(body: Body, name: str) -> tuple[float, float]:
    value = body.get(name)
    if not isinstance(value, dict):
        raise RequestError(f"{name} must be {{u, v}} (pixels), got {value!r}")
    return number(value, "u"), number(value, "v")


def parse_set_class(body: Body) -> SetClass:
    layer, visible, color, alpha = (body.get(k) for k in ("layer", "visible", "color", "alpha"))
    if not isinstance(layer, str) or not CLASS_RE.fullmatch(layer):
        raise RequestError(f"layer must be a class name (up to 64 letters, digits, _ or -), got {layer!r}")
    if visible is not None and not isinstance(visible, bool):
        raise RequestError(f"visible must be true or false, got {visible!r}")
    if color is not None and not (isinstance(color, str) and (color == "" or COLOUR_RE.match(color))):
        raise RequestError(f"color must be #rgb, #rrggbb or \"\" (the items' own), got {color!r}")
    if alpha is not None and (isinstance(alpha, bool) or not isinstance(alpha, (int, float))
                              or not 0.0 <= alpha <= 1.0):
        raise RequestError(f"alpha must be a number within [0, 1], got {alpha!r}")
    return SetClass(layer=layer, visible=visible, color=color or None, clear_color=color == "",
                    alpha=None if alpha is None else float(alpha))


def parse_command(body: Body) -> SendCommand:
    robot, kind = robot_id(body), body.get("kind")
    if kind == "stop" or kind == "resume":  # spelt out for the type checker's Literal
        return SendCommand(robot=robot, kind=kind)
    raise RequestError(f"kind must be stop or resume, got {kind!r}")


def parse_waypoint(body: Body) -> SendWaypoint:
    return SendWaypoint(robot=robot_id(body), u=number(body, "u"), v=number(body, "v"))


def parse_calibrate(body: Body) -> Calibrate:
    points = body.get("points")
    if not isinstance(points, list) or not all(isinstance(p, dict) for p in points):
        raise RequestError("points must be a list of {u, v, x, y} (pixels and metres)")
    if not 4 <= len(points) <= MAX_POINTS:
        raise RequestError(f"calibrate: 4 to {MAX_POINTS} points are needed, got {len(points)}")
    image_px = np.array([[number(p, "u"), number(p, "v")] for p in points], dtype=np.float64)
    world_m = np.array([[number(p, "x"), number(p, "y")] for p in points], dtype=np.float64)
    return Calibrate(image_px=image_px, world_m=world_m)


def parse_adjust(body: Body) -> AdjustFrame:
    origin = _pixel(body, "origin")
    direction = None if body.get("direction") is None else _pixel(body, "direction")
    return AdjustFrame(origin_px=origin, direction_px=direction)


PARSERS: Mapping[str, Callable[[Body], Action]] = MappingProxyType({
    "/classes": parse_set_class, "/command": parse_command, "/waypoint": parse_waypoint,
    "/calibrate": parse_calibrate, "/adjust": parse_adjust,
})


def parse_action(path: str, raw: bytes) -> Action:
    """The action a POST to ``path`` with body ``raw`` asks for; NotFoundError for an unknown path."""
    parser = PARSERS.get(path)
    if parser is None:
        raise NotFoundError(f"no such action {path}")
    return parser(parse_body(raw))
