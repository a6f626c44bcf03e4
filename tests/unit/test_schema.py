"""swarm.core.schema + swarm.core.messages: round trips of every message, and SchemaError on bad input."""

from __future__ import annotations

import inspect
import math
from typing import Any, get_args

import msgpack
import numpy as np
import pytest

import swarm.core.host_messages
import swarm.core.messages
import swarm.core.sim_messages
import swarm.core.site_messages
from swarm.core.errors import SchemaError
from swarm.core.host_messages import ChildStatus, HostStatus
from swarm.core.messages import (
    Beacon,
    Command,
    CommandAck,
    CommandKind,
    Log,
    NavigatorPlan,
    Odom,
    PoseBeacon,
    PoseGlobal,
    Projection,
    Recall,
    RobotState,
    Status,
    SwarmState,
    Symbol,
    TaskReport,
    Track,
    Viz,
    VizItem,
)
from swarm.core.schema import Schema, decode, encode, pack, to_map
from swarm.core.sim_messages import CameraFrame, Encoders, SimLighting, Truth, WheelCommand
from swarm.core.site_messages import PoseSite, SiteLearned, SiteRecognition

T = 1_700_000_000_123_456_789
KEY = "swarm/robot/r1/test"

EXAMPLES: list[Schema] = [
    PoseBeacon(t=T, beacon="b0", x=0.412, y=-0.173, theta=1.0472, q=0.93, seq=17, cov=[0.1 * i for i in range(9)]),
    PoseBeacon(t=T, beacon="b0", x=0.0, y=0.0, theta=-math.pi, q=0.0, seq=0),
    PoseGlobal(t=T, x=1.2, y=0.55, theta=math.pi, beacon="b0", navigator="nav1", seq=4),
    PoseGlobal(t=T, x=1.2, y=0.55, theta=0.0, beacon="b0", navigator="nav1", seq=5, epoch=2),
    Odom(t=T, x=0.5, y=-0.25, theta=-3.0, v=0.08, w=-0.3),
    Viz(
        t=T,
        frame="world",
        items=[
            VizItem("POINT (1 2)", style={"color": "#ff0000", "width": 2}, label="goal"),
            VizItem("LINESTRING (0 0, 1 1, 2 0)"),
        ],
    ),
    Viz(t=T),
    Log(t=T, level="warning", text="motor timeout"),
    CommandAck(t=T, id="page-1a2b3c4d5e6f", kind="trajectory", result="refused", reason="not localized"),
    TaskReport(t=T, task="goto-site", state="failed", reason="stop command"),
    Recall(t=T, beacon="b1", epoch=2, robots=["r1", "r4"]),
    Command(t=T, kind="stop", id="send-0f0f0f0f0f0f"),
    Symbol(t=T, kind="bars", values=[0.2, 0.8], labels=["A", "B"]),
    Symbol(t=T, kind="text", text="searching"),
    Command(t=T, kind="velocity", v=0.1, w=-0.5),
    Command(t=T, kind="waypoint", x=0.3, y=-0.2, frame="beacon"),
    Command(t=T, kind="stop"),
    Command(t=T, kind="resume"),
    Command(t=T, kind="trajectory", shape="square", size=0.5, frame="global", direction="right"),
    Status(
        t=T,
        id="r1",
        role="robot",
        uptime=12.5,
        config={"drive": {"v_max": 0.12}, "beacon": [0.45, 0.3, 0.04], "id": "r1"},
        last_fix={"x": 0.1, "y": 0.2, "theta": 0.3, "t": T},
        counters={"fixes": 10, "no_beacon": 2},
        mode="auto",
    ),
    Beacon(t=T, ceiling=2.7, a=0.45, b=0.3, r=0.04, pose=[1.5, 1.5, 0.5236]),
    Beacon(t=T, ceiling=2.7, a=0.45, b=0.3, r=0.04, pose=[2.5, 1.5, 0.0], epoch=3, since=T - 10**9, until=T + 10**9,
           navigator="n1"),
    Projection(t=T, on=True, a=0.6, b=0.4, r=0.05, brightness=0.8),
    Projection(t=T, on=False),
    NavigatorPlan(t=T, stops=[[1.5, 1.5, 0.5236, 20.0], [2.0, 1.5, 0.0, 30.0]], loop=True),
    Track(t=T, u=312.4, v=201.9, x=1.203, y=0.551, theta=None),
    Track(t=T, u=312.4, v=201.9, x=1.203, y=0.551, theta=0.25),
    Truth(t=T, x=1.0, y=2.0, theta=0.1),
    CameraFrame(t=T, seq=3, width=4, height=3, encoding="mono8", data=bytes(range(12))),
    CameraFrame(t=T, seq=4, width=2, height=2, encoding="bgr8", data=bytes(range(12))),
    WheelCommand(t=T, left=-0.05, right=0.07),
    Encoders(t=T, left=12.25, right=-3.5),
    SiteRecognition(t=T, site="hall-2", scores={"hall-1": None, "hall-2": 0.87}, method="S2", ms=3.1, lost=True),
    SiteRecognition(t=T, site=None, scores={"hall-1": 0.81, "hall-2": 0.79}, reason="ambiguous"),
    PoseSite(t=T, site="s8", x=2.7, y=1.5, theta=-1.5708, offset=[0.0011, -0.0002, -0.0054]),
    Command(t=T, kind="goto-site", id="c9", site="s8"),
    SiteLearned(t=T, site="hall-3", templates=[[10, 20, 64], [200, 100, 64]], references=2, rechosen=["hall-1"]),
    SimLighting(t=T, lighting="C3", description="eastern lamps only"),
    HostStatus(t=T, host="room1", pid=4242, uptime=30.5, children=[
        ChildStatus(name="robot r1", role="robot", id="r1", state="running", pid=4243, uptime=29.0, restarts=1,
                    last_exit=-9, alive=True, frozen=False, log="/tmp/logs/robot-r1.log"),
        ChildStatus(name="router main", role="router", id="main", state="backoff"),
    ]),
    SwarmState(
        t=T,
        navigator="nav1",
        beacon="b0",
        robots={
            "r1": RobotState(x=1.0, y=2.0, theta=0.5, t=T - 10**8, age=0.1, lost=False, alive=True, beacon="b0", seq=9),
            "r2": RobotState(lost=True),
        },
        dropped={"poses": 3},
    ),
]


MESSAGE_MODULES = (swarm.core.messages, swarm.core.sim_messages, swarm.core.site_messages, swarm.core.host_messages)


def test_examples_cover_every_schema_class() -> None:
    every = {cls for module in MESSAGE_MODULES for _, cls in inspect.getmembers(module, inspect.isclass)
             if issubclass(cls, Schema) and cls is not Schema}
    assert every - {type(m) for m in EXAMPLES} == set()
    assert {m.kind for m in EXAMPLES if isinstance(m, Command)} == set(get_args(CommandKind))


@pytest.mark.parametrize("msg", EXAMPLES, ids=lambda m: type(m).__name__)
def test_round_trip(msg: Schema) -> None:
    payload = encode(msg)
    assert isinstance(payload, bytes)
    back = decode(type(msg), payload, KEY)
    assert back == msg
    assert type(back) is type(msg)
    assert encode(back) == payload


def test_encoded_map_has_string_keys_t_and_version() -> None:
    data = msgpack.unpackb(encode(EXAMPLES[0]), raw=False)
    assert all(isinstance(k, str) for k in data)
    assert data["t"] == T
    assert data["_v"] == 1
    assert data["seq"] == 17


def valid_map(msg: Schema) -> dict[str, Any]:
    return to_map(msg)


ODOM = Odom(t=T, x=0.5, y=-0.25, theta=-3.0, v=0.08, w=-0.3)
POSE = PoseBeacon(t=T, beacon="b0", x=0.4, y=-0.1, theta=1.0, q=0.9, seq=3)


def expect_error(cls: type[Schema], data: Any, field: str, key: str = KEY) -> SchemaError:
    with pytest.raises(SchemaError) as info:
        decode(cls, data if isinstance(data, bytes) else pack(data), key)
    err = info.value
    assert err.key == key
    assert err.field == field
    assert key in str(err)
    assert f"{key}: {field}: " in str(err)
    assert err.reason
    return err


@pytest.mark.parametrize(
    ("cls", "field", "value"),
    [
        (Odom, "x", "1.0"),
        (Odom, "x", [1.0]),
        (Odom, "v", True),
        (PoseBeacon, "seq", 1.5),
        (PoseBeacon, "seq", True),
        (PoseBeacon, "t", True),
        (PoseBeacon, "t", 1.7e18),
        (PoseBeacon, "beacon", 7),
        (PoseBeacon, "x", None),
    ],
)
def test_wrong_type(cls: type[Schema], field: str, value: Any) -> None:
    data = valid_map(ODOM if cls is Odom else POSE)
    data[field] = value
    err = expect_error(cls, data, field)
    assert err.value == value


@pytest.mark.parametrize("field", ["t", "x", "y", "theta", "v", "w"])
def test_missing_required_field(field: str) -> None:
    data = valid_map(ODOM)
    del data[field]
    err = expect_error(Odom, data, field)
    assert err.value is None
    assert "missing" in err.reason


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf], ids=["nan", "+inf", "-inf"])
@pytest.mark.parametrize("field", ["x", "theta", "w"])
def test_non_finite_numbers(field: str, bad: float) -> None:
    data = valid_map(ODOM)
    data[field] = bad
    err = expect_error(Odom, data, field)
    assert isinstance(err.value, float)
    assert (math.isnan(err.value) and math.isnan(bad)) or err.value == bad
    assert "finite" in err.reason


@pytest.mark.parametrize(("field", "value"), [("q", 1.5), ("q", -0.01), ("theta", 4.0), ("seq", -1), ("t", -5)])
def test_out_of_bounds(field: str, value: float) -> None:
    data = valid_map(POSE)
    data[field] = value
    err = expect_error(PoseBeacon, data, field)
    assert err.value == value
    assert "within" in err.reason


@pytest.mark.parametrize("cls", [PoseBeacon, Odom, Command, Viz])
def test_oversized_payload(cls: type[Schema]) -> None:
    example = next(m for m in EXAMPLES if type(m) is cls)
    data = valid_map(example)
    data["pad"] = b"\0" * cls.MAX_BYTES
    payload = pack(data)
    assert len(payload) > cls.MAX_BYTES
    err = expect_error(cls, payload, "<payload>")
    assert err.value == f"<{len(payload)} bytes>"
    assert str(cls.MAX_BYTES) in err.reason
    # the same content just under the cap is fine (the extra field is ignored)
    data["pad"] = b""
    assert decode(cls, pack(data), KEY) == example


@pytest.mark.parametrize("version", [2, 0, -1, "1", True, 1.0, None])
def test_unknown_schema_version(version: Any) -> None:
    data = valid_map(ODOM)
    data["_v"] = version
    err = expect_error(Odom, data, "_v")
    assert err.value == version
    assert "version" in err.reason


def test_absent_version_accepted() -> None:
    data = valid_map(ODOM)
    del data["_v"]
    assert decode(Odom, pack(data), KEY) == ODOM


@pytest.mark.parametrize("seed", range(5))
def test_non_msgpack_bytes(seed: int) -> None:
    rng = np.random.default_rng(seed)
    payload = rng.integers(0, 256, size=200, dtype=np.uint8).tobytes()
    err = expect_error(Odom, payload, "<payload>")
    assert "not valid msgpack" in err.reason
    assert err.value == payload[:16]


def test_truncated_msgpack() -> None:
    payload = encode(ODOM)[:-3]
    err = expect_error(Odom, payload, "<payload>")
    assert err.value == payload[:16]
    assert "not valid msgpack" in err.reason


@pytest.mark.parametrize("data", [[1, 2, 3], "odom", 42, None, b"\x01"])
def test_payload_not_a_map(data: Any) -> None:
    err = expect_error(Odom, pack(data), "<payload>")
    assert err.value == data
    assert "map" in err.reason


def test_literal_violation() -> None:
    data = valid_map(Command(t=T, kind="stop"))
    data["kind"] = "fly"
    err = expect_error(Command, data, "kind")
    assert err.value == "fly"
    assert "one of velocity, waypoint" in err.reason


def test_literal_rejects_bool_equal_to_member() -> None:
    data = valid_map(Log(t=T))
    data["level"] = True
    expect_error(Log, data, "level")


def test_command_velocity_missing_w() -> None:
    data = {"t": T, "kind": "velocity", "v": 0.1}
    err = expect_error(Command, data, "w")
    assert err.value is None
    assert "velocity" in err.reason


def test_command_waypoint_missing_frame() -> None:
    data = {"t": T, "kind": "waypoint", "x": 0.1, "y": 0.2}
    err = expect_error(Command, data, "frame")
    assert "waypoint" in err.reason


def test_command_waypoint_bad_frame() -> None:
    data = {"t": T, "kind": "waypoint", "x": 0.1, "y": 0.2, "frame": "map"}
    err = expect_error(Command, data, "frame")
    assert err.value == "map"


@pytest.mark.parametrize(
    ("width", "height", "encoding", "n"), [(4, 3, "mono8", 11), (4, 3, "mono8", 36), (2, 2, "bgr8", 4)]
)
def test_camera_frame_data_length(width: int, height: int, encoding: str, n: int) -> None:
    data = {"t": T, "seq": 1, "width": width, "height": height, "encoding": encoding, "data": bytes(n)}
    err = expect_error(CameraFrame, data, "data")
    assert err.value == f"<{n} bytes>"
    assert f"{width}x{height}" in err.reason


def test_beacon_pose_too_long() -> None:
    data = valid_map(EXAMPLES[next(i for i, m in enumerate(EXAMPLES) if isinstance(m, Beacon))])
    data["pose"] = [1.0, 2.0, 0.5, 9.0]
    err = expect_error(Beacon, data, "pose")
    assert err.value == "<4 items>"
    assert "more than 3" in err.reason


def test_beacon_pose_too_short() -> None:
    data = valid_map(EXAMPLES[next(i for i, m in enumerate(EXAMPLES) if isinstance(m, Beacon))])
    data["pose"] = [1.0, 2.0]
    err = expect_error(Beacon, data, "pose")
    assert err.value == [1.0, 2.0]


def test_a_plan_must_have_stops_of_four_numbers_and_a_sane_dwell() -> None:
    plan = valid_map(next(m for m in EXAMPLES if isinstance(m, NavigatorPlan)))
    for stops, field, why in [([], "stops", "at least one stop"), ([[1.0, 2.0]], "stops[0]", "[X, Y, PHI, DWELL]"),
                              ([[1.0, 2.0, 0.0, -1.0]], "stops[0]", "dwell"),
                              ([[1e5, 2.0, 0.0, 1.0]], "stops[0]", "10 km")]:
        err = expect_error(NavigatorPlan, {**plan, "stops": stops}, field)
        assert why in err.reason


def test_a_beacon_epoch_ending_before_it_began_is_refused() -> None:
    data = valid_map(next(m for m in EXAMPLES if isinstance(m, Beacon) and m.until is not None))
    data["until"] = data["since"] - 1
    err = expect_error(Beacon, data, "until")
    assert "before since" in err.reason


def test_a_frame_is_of_an_epoch_only_inside_its_projection() -> None:
    beacon = Beacon(t=T, ceiling=2.7, a=0.45, b=0.3, r=0.04, pose=[0.0, 0.0, 0.0], epoch=1, since=100, until=200)
    assert [beacon.projected_at(t) for t in (99, 100, 199, 200)] == [False, True, True, False]
    assert Beacon(t=T, ceiling=2.7, a=0.45, b=0.3, r=0.04, pose=[0.0, 0.0, 0.0]).projected_at(0)


def test_nested_fields_are_named_by_dotted_path() -> None:
    data = valid_map(EXAMPLES[-1])
    data["robots"]["r1"]["x"] = "far"
    err = expect_error(SwarmState, data, "robots.r1.x")
    assert err.value == "far"

    viz = valid_map(next(m for m in EXAMPLES if isinstance(m, Viz) and m.items))
    del viz["items"][1]["wkt"]
    expect_error(Viz, viz, "items[1].wkt")

    pose = valid_map(EXAMPLES[0])
    pose["cov"][4] = math.nan
    expect_error(PoseBeacon, pose, "cov[4]")


def test_unknown_extra_fields_ignored() -> None:
    data = valid_map(ODOM)
    data["extra"] = {"anything": [1, 2, 3]}
    data["z"] = "not a number"
    assert decode(Odom, pack(data), KEY) == ODOM


def test_ints_accepted_for_float_fields() -> None:
    data = {"t": T, "x": 1, "y": -2, "theta": 0, "v": 0, "w": 1}
    msg = decode(Odom, pack(data), KEY)
    assert msg == Odom(t=T, x=1.0, y=-2.0, theta=0.0, v=0.0, w=1.0)
    assert all(isinstance(getattr(msg, f), float) for f in ("x", "y", "theta", "v", "w"))


def test_optional_fields_default_when_absent() -> None:
    msg = decode(PoseGlobal, pack({"t": T, "x": 1.0, "y": 2.0, "theta": 0.5}), KEY)
    assert (msg.beacon, msg.navigator, msg.seq) == ("", "", 0)
    track = decode(Track, pack({"t": T, "u": 1.0, "v": 2.0, "x": 0.0, "y": 0.0, "theta": None}), KEY)
    assert track.theta is None


def test_error_message_truncates_long_values() -> None:
    data = valid_map(ODOM)
    data["x"] = "y" * 500
    err = expect_error(Odom, data, "x")
    assert len(str(err)) < 250
    assert err.value == "y" * 500


def test_goto_site_needs_its_site() -> None:
    with pytest.raises(SchemaError, match="site"):
        Command(t=T, kind="goto-site").check(KEY)

