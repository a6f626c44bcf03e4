"""What `swarm record` writes for each payload: JSON exactly when it gives the payload back, the
payload itself otherwise; every key kind's channel schema."""

from __future__ import annotations

import dataclasses
import json

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm.core.keys import KEY_PATTERNS, Keys
from swarm.core.message_kinds import SCHEMA_BY_KIND
from swarm.core.messages import Odom, PoseBeacon
from swarm.core.schema import encode, pack
from swarm.core.sim_messages import CameraFrame
from swarm.recording.channels import COMPRESSED_IMAGE, RAW_IMAGE, channel_spec, message_schema
from swarm.recording.wire_json import Restore, from_json, to_json

scalars = (st.none() | st.booleans() | st.integers(-2**63, 2**64 - 1)
           | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=8))
plain = st.recursive(scalars, lambda inner: st.lists(inner, max_size=4)
                     | st.dictionaries(st.text(max_size=5), inner, max_size=4), max_leaves=12)


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.text(max_size=6), plain | st.binary(max_size=8), max_size=6))
def test_json_when_given_is_exact(value: dict) -> None:
    payload = pack(value)
    converted = to_json(payload)
    assert converted is not None  # every such map has an exact JSON form
    text, restore, _ = converted
    json.loads(text)
    assert from_json(text, restore) == payload


@pytest.mark.parametrize("value", [{"x": float("nan")}, {"x": [1.0, float("inf")]}, {1: "int key"},
                                   {"deep": {"b": b"bytes below the top"}}, [b"bytes in a list"]])
def test_no_json_for_what_json_cannot_give_back(value: object) -> None:
    assert to_json(pack(value)) is None


def test_no_json_for_what_is_not_msgpack_or_packed_otherwise() -> None:
    assert to_json(b"\xc1") is None  # never used in msgpack
    assert to_json(msgpack.packb(1.5, use_single_float=True)) is None  # float32: JSON gives a float64 back
    assert to_json(pack({"a": 1}) + b"trailing") is None


@pytest.mark.parametrize("encoding,shape", [("mono8", (24, 32)), ("bgr8", (24, 32, 3))])
def test_camera_frames_go_through_a_lossless_png(encoding: str, shape: tuple[int, ...]) -> None:
    pixels = np.random.default_rng(1).integers(0, 256, shape, dtype=np.uint8)
    payload = encode(CameraFrame(t=5, seq=1, width=32, height=24, encoding=encoding, data=pixels.tobytes()))
    spec = channel_spec("swarm/sim/camera/r1", Keys(), images="png")
    assert spec.schema_name == COMPRESSED_IMAGE
    converted = to_json(payload, spec.image_field, spec.added)
    assert converted is not None
    text, restore, _ = converted
    doc = json.loads(text)
    assert doc["format"] == "png" and doc["frame_id"] == "swarm/sim/camera/r1" and restore.png == "data"
    assert from_json(text, restore) == payload
    assert Restore.from_metadata(restore.as_metadata()) == restore


def test_raw_images_keep_their_pixels_as_a_foxglove_raw_image() -> None:
    pixels = np.arange(24 * 32 * 3, dtype=np.uint32).astype(np.uint8)
    payload = encode(CameraFrame(t=3_000_000_007, seq=1, width=32, height=24, encoding="bgr8", data=pixels.tobytes()))
    spec = channel_spec("swarm/sim/overhead/o1", Keys())
    assert spec.schema_name == RAW_IMAGE
    converted = to_json(payload, spec.image_field, spec.added)
    assert converted is not None
    doc = json.loads(converted[0])
    assert doc["step"] == 96 and doc["timestamp"] == {"sec": 3, "nsec": 7} and doc["encoding"] == "bgr8"
    assert {"timestamp", "frame_id", "step", "width", "height", "encoding", "data"} <= set(
        json.loads(message_schema("sim_overhead", image="raw"))["properties"])
    assert from_json(converted[0], converted[1]) == payload


def test_a_frame_whose_size_does_not_match_stays_base64() -> None:
    payload = pack({"t": 1, "width": 4, "height": 4, "encoding": "mono8", "data": b"short"})
    converted = to_json(payload, "data")
    assert converted is not None and converted[1].png == "" and converted[1].base64 == ("data",)
    assert from_json(converted[0], converted[1]) == payload


def test_every_kind_has_a_json_schema_of_its_fields() -> None:
    keys = Keys()
    for kind, cls in SCHEMA_BY_KIND.items():
        schema = json.loads(message_schema(kind))
        assert schema["type"] == "object" and "_v" in schema["properties"], kind
        fields = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        assert fields <= set(schema["properties"]), kind
        slots = {name: "x1" for name in ("robot", "layer", "beacon", "observer", "id", "navigator")}
        template = KEY_PATTERNS[kind]
        key = keys.build(kind, **{k: v for k, v in slots.items() if "{" + k + "}" in template})
        assert channel_spec(key, keys).kind == kind
    assert channel_spec("swarm/not/a/contract/key", keys).schema == ""
    assert channel_spec("elsewhere/x", keys).kind is None


def test_messages_of_the_contract_convert() -> None:
    for msg in (PoseBeacon(t=1, beacon="b1", x=0.5, y=-0.25, theta=3.0, q=0.9, seq=4, cov=[0.0] * 9),
                Odom(t=2, x=1, y=2, theta=0.0, v=0.1, w=-0.2)):
        payload = encode(msg)
        converted = to_json(payload)
        assert converted is not None and from_json(converted[0], converted[1]) == payload
