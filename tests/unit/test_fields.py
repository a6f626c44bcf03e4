"""swarm.core.fields: one declaration per field; bounds, defaults and the path, value and reason of every error."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Annotated, Literal

import msgpack
import pytest

from swarm.core.fields import (
    FINITE,
    MISSING,
    FieldError,
    MsgpackDecoder,
    Problem,
    at_least,
    convert,
    length,
    positive,
    within,
)


@dataclass(frozen=True)
class Wheel:
    radius: Annotated[float, positive("m")] = 0.02
    ticks: Annotated[int, at_least(1)] = 360


@dataclass(frozen=True)
class Rover:
    name: Annotated[str, length(8)] = "rover"
    speed: Annotated[float, within(0.0, 2.0, "m/s")] = 0.5
    mode: Literal["drive", "park"] = "drive"
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wheels: Annotated[list[Wheel], length(4)] = field(default_factory=list)
    spares: dict[str, Wheel] = field(default_factory=dict)
    note: str | None = None


def problem(data: object, cls: type = Rover) -> Problem:
    with pytest.raises(FieldError) as info:
        convert(data, cls)
    return info.value.problem


def test_defaults_fill_what_is_absent() -> None:
    assert convert({}, Rover) == Rover()
    assert convert({"wheels": [{}]}, Rover).wheels == [Wheel()]


def test_values_convert_to_the_declared_types() -> None:
    out = convert({"speed": 1, "pose": [1, 2, 3], "name": 7, "wheels": [{"radius": 1}]}, Rover, numbers_as_str=True)
    assert out.speed == 1.0 and isinstance(out.speed, float)
    assert out.pose == (1.0, 2.0, 3.0)
    assert out.name == "7"  # a YAML number given for a string field
    assert problem({"name": 7}).reason == "expected a string"  # unless asked for
    assert out.wheels[0].radius == 1.0


@pytest.mark.parametrize(("data", "path", "value", "reason"), [
    ({"speed": 2.5}, "speed", 2.5, "must be within [0.0, 2.0]"),
    ({"speed": -1}, "speed", -1.0, "must be within [0.0, 2.0]"),
    ({"speed": "fast"}, "speed", "fast", "expected a number"),
    ({"speed": True}, "speed", True, "expected a number"),
    ({"speed": math.inf}, "speed", math.inf, "expected a finite number"),
    ({"wheels": [{}, {"radius": 0}]}, "wheels[1].radius", 0.0, "must be positive"),
    ({"wheels": [{"ticks": 0}]}, "wheels[0].ticks", 0, "must be >= 1"),
    ({"wheels": [{"ticks": 1.5}]}, "wheels[0].ticks", 1.5, "expected an integer"),
    ({"wheels": [{}] * 5}, "wheels", "<5 items>", "more than 4 items"),
    ({"spares": {"left": {"radius": -2}}}, "spares.left.radius", -2.0, "must be positive"),
    ({"mode": "fly"}, "mode", "fly", "expected one of drive, park"),
    ({"name": "a" * 9}, "name", "a" * 9, "longer than 8 characters"),
    ({"pose": [1, 2]}, "pose", [1, 2], "expected a list of 3 values"),
    ({"pose": [1, 2, "x"]}, "pose[2]", "x", "expected a number"),
    ({"wheels": 3}, "wheels", 3, "expected a list"),
    ({"wheels": [3]}, "wheels[0]", 3, "expected a map"),
])
def test_a_failure_names_the_path_the_value_and_the_reason(data: dict[str, object], path: str, value: object,
                                                           reason: str) -> None:
    p = problem(data)
    assert (p.path, p.reason) == (path, reason)
    assert p.value == value


def test_unknown_fields_are_errors_in_maps_naming_what_is_allowed() -> None:
    p = problem({"wheels": [{"radius": 0.1, "spokes": 12}]})
    assert p.path == "wheels[0].spokes"
    assert p.value is MISSING
    assert p.reason == "unknown field (allowed here: radius, ticks)"


def test_one_message_format() -> None:
    assert problem({"speed": 3}).message("rover.yaml") == "rover.yaml: speed: must be within [0.0, 2.0], got 3.0"
    assert Problem("a.b", MISSING, "missing (required)").message("f") == "f: a.b: missing (required)"


@dataclass(frozen=True)
class Reading:
    t: Annotated[int, within(0, 2**63 - 1)]
    value: Annotated[float, FINITE]
    unit: Annotated[str, length(4)] = "m"


def test_msgpack_decoder_checks_the_declarations_and_ignores_unknown_keys() -> None:
    dec = MsgpackDecoder(Reading)
    assert dec.decode(msgpack.packb({"t": 1, "value": 2, "extra": [1]})) == Reading(1, 2.0)
    for data, path, reason in [({"t": 1, "value": math.nan}, "value", "expected a finite number"),
                               ({"t": -1, "value": 0.0}, "t", f"must be within [0, {2**63 - 1}]"),
                               ({"value": 0.0}, "t", "missing (required)")]:
        with pytest.raises(FieldError) as info:
            dec.decode(msgpack.packb(data))
        assert (info.value.problem.path, info.value.problem.reason) == (path, reason)


def test_msgpack_decoder_refuses_a_declaration_that_lets_nan_through() -> None:
    @dataclass(frozen=True)
    class Loose:
        ok: Annotated[float, FINITE]
        bad: float | None = None

    with pytest.raises(TypeError, match=r"bad"):
        MsgpackDecoder(Loose)
