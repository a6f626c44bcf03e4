"""The page's POST bodies parsed into typed actions (observer.web.actions): what is taken, and each
refusal a RequestError with a one-line reason naming the field."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from observer.web.actions import (
    MAX_POINTS,
    AdjustFrame,
    Calibrate,
    SendCommand,
    SendWaypoint,
    SetClass,
    parse_action,
    parse_body,
)
from observer.web.errors import ConflictError, NotFoundError, PageError, RequestError
from swarm.core.errors import ConfigError, SwarmError


def act(path: str, body: Any) -> Any:
    return parse_action(path, json.dumps(body).encode())


def refused(path: str, body: Any) -> str:
    with pytest.raises(RequestError) as info:
        act(path, body)
    reason = str(info.value)
    assert reason and "\n" not in reason
    return reason


def test_the_error_tree() -> None:
    assert issubclass(RequestError, PageError) and issubclass(PageError, SwarmError)
    assert not issubclass(RequestError, ConfigError)
    assert (RequestError.status, NotFoundError.status, ConflictError.status, PageError.status) == (400, 404, 409, 500)
    assert str(RequestError("two\nlines  and   spaces")) == "two lines and spaces"


def test_bodies_that_are_not_json_objects() -> None:
    assert parse_body(b"") == {}
    for raw in (b"{", b"[1, 2]", b'"text"', b"\xff\xfe"):
        with pytest.raises(RequestError):
            parse_body(raw)
    with pytest.raises(NotFoundError):
        parse_action("/nowhere", b"{}")


def test_bodies_built_to_break_a_parser_are_refused_in_one_line() -> None:
    """A 60,000-deep array and numbers beyond any float were exceptions that escaped the handler."""
    deep = b"[" * 60000 + b"]" * 60000
    for raw, needle in ((deep, "nested too deeply"),
                        (b'{"id": "r1", "u": ' + b"1" * 401 + b', "v": 1}', "an integer of 401 digits"),
                        (b'{"id": "r1", "u": ' + b"9" * 5000 + b', "v": 1}', "not JSON"),
                        (b'{"id": "r1", "u": 1e400, "v": 1}', "got inf")):
        with pytest.raises(RequestError, match=needle) as info:
            parse_action("/waypoint", raw)
        assert "\n" not in str(info.value)


def test_set_class() -> None:
    assert act("/classes", {"layer": "plan", "visible": False}) == SetClass(layer="plan", visible=False)
    assert act("/classes", {"layer": "@axes", "color": "#f80", "alpha": 1}) == SetClass(
        layer="@axes", color="#f80", alpha=1.0)
    assert act("/classes", {"layer": "plan", "color": ""}) == SetClass(layer="plan", clear_color=True)
    assert "layer" in refused("/classes", {"visible": True})
    assert "layer" in refused("/classes", {"layer": "../etc"})
    assert "visible" in refused("/classes", {"layer": "plan", "visible": "yes"})
    assert "color" in refused("/classes", {"layer": "plan", "color": "red"})
    for alpha in (3, -0.1, True, "0.5", float("nan")):
        assert "alpha" in refused("/classes", {"layer": "plan", "alpha": alpha})


def test_command() -> None:
    assert act("/command", {"id": "r1", "kind": "stop"}) == SendCommand(robot="r1", kind="stop")
    assert act("/command", {"id": "r1", "kind": "resume"}) == SendCommand(robot="r1", kind="resume")
    assert "dance" in refused("/command", {"id": "r1", "kind": "dance"})
    for robot in ("../x", "", None, 7, "a/b"):
        refused("/command", {"id": robot, "kind": "stop"})


def test_waypoint() -> None:
    assert act("/waypoint", {"id": "r2", "u": 10, "v": 20.5}) == SendWaypoint(robot="r2", u=10.0, v=20.5)
    for bad in ("1", None, True, float("inf")):
        assert "u must be a finite number" in refused("/waypoint", {"id": "r2", "u": bad, "v": 1.0})
    # json.dumps writes NaN: a body the browser could send
    with pytest.raises(RequestError, match="v must be a finite number"):
        parse_action("/waypoint", b'{"id": "r2", "u": 1, "v": NaN}')


def test_calibrate() -> None:
    points = [{"u": 10.0 * i, "v": 5.0 * i * i, "x": 0.1 * i, "y": 0.2} for i in range(5)]
    action = act("/calibrate", {"points": points})
    assert isinstance(action, Calibrate)
    assert action.image_px.shape == action.world_m.shape == (5, 2) and action.image_px.dtype == np.float64
    assert np.allclose(action.image_px[3], [30.0, 45.0]) and np.allclose(action.world_m[3], [0.3, 0.2])
    assert "points" in refused("/calibrate", {"points": "all"})
    assert "points" in refused("/calibrate", {"points": [1, 2, 3, 4]})
    assert "got 3" in refused("/calibrate", {"points": points[:3]})
    assert "got 1001" in refused("/calibrate", {"points": points[:1] * (MAX_POINTS + 1)})
    assert "x must be" in refused("/calibrate", {"points": [dict(p, x="nan") for p in points]})


def test_adjust() -> None:
    assert act("/adjust", {"origin": {"u": 1, "v": 2}}) == AdjustFrame(origin_px=(1.0, 2.0))
    assert act("/adjust", {"origin": {"u": 1, "v": 2}, "direction": {"u": 3, "v": 4}}) == AdjustFrame(
        origin_px=(1.0, 2.0), direction_px=(3.0, 4.0))
    assert "origin" in refused("/adjust", {"origin": [1, 2]})
    assert "direction" in refused("/adjust", {"origin": {"u": 1, "v": 2}, "direction": "east"})
    assert "v must be" in refused("/adjust", {"origin": {"u": 1}})
